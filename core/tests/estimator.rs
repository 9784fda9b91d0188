//! The estimator against the thesis's Chapter 4 findings (issue "the leakage estimator").
//! One 1000-sample clean training set (seed 1) is shared by all tests of this binary.

use pumpwatch_core::dataset::{Dataset, DatasetConfig, generate};
use pumpwatch_core::estimator::{
    ArtifactError, Domain, Estimator, EstimatorError, GridSample, LogCalibration, NoiseConfig,
    PredictError, Ranking, TrainConfig, evaluate, train,
};
use pumpwatch_core::grid::Signal;
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;

fn dataset() -> &'static Dataset {
    static DS: OnceLock<Dataset> = OnceLock::new();
    DS.get_or_init(|| {
        let ds = generate(
            &DatasetConfig {
                samples: 1000,
                seed: 1,
                ..Default::default()
            },
            &|_| {},
            &AtomicBool::new(false),
        )
        .unwrap();
        assert!(ds.failures.is_empty(), "{:?}", ds.failures);
        ds
    })
}

fn fit(ds: &Dataset, config: TrainConfig) -> Estimator {
    train(ds, &config, &|_| {}, &AtomicBool::new(false)).unwrap()
}

fn min_rmse(e: &Estimator) -> f64 {
    e.cv.points
        .iter()
        .map(|p| p.rmse)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn clean_three_signal_rmse_is_below_one_percent_at_some_k_up_to_20() {
    let e = fit(dataset(), TrainConfig::default());
    let curve: Vec<String> =
        e.cv.points
            .iter()
            .take(12)
            .map(|p| format!("k={} {:.4}", p.k, p.rmse))
            .collect();
    println!("all three, clean: {}", curve.join(", "));
    let best_to_20 =
        e.cv.points
            .iter()
            .take(20)
            .map(|p| p.rmse)
            .fold(f64::INFINITY, f64::min);
    assert!(best_to_20 < 0.01, "best RMSE for k ≤ 20 is {best_to_20}");
    // Thesis Fig. 4.14: PC 1 carries most variance and is the most leakage-correlated.
    assert!(
        e.cv.correlations[0] > 0.95,
        "|r| of PC1 = {}",
        e.cv.correlations[0]
    );
}

#[test]
fn correlation_ranking_beats_variance_ranking_at_small_k() {
    let ds = dataset();
    let corr = fit(ds, TrainConfig::default());
    let var = fit(
        ds,
        TrainConfig {
            ranking: Ranking::Variance,
            ..TrainConfig::default()
        },
    );
    for k in 1..=3 {
        let (c, v) = (corr.cv.at(k).unwrap().rmse, var.cv.at(k).unwrap().rmse);
        println!("k={k}: correlation-ranked {c:.4}, variance-ranked {v:.4}");
        assert!(c <= v * 1.0001, "k={k}: correlation {c} vs variance {v}");
    }
    let sum_c: f64 = (1..=5).map(|k| corr.cv.at(k).unwrap().rmse).sum();
    let sum_v: f64 = (1..=5).map(|k| var.cv.at(k).unwrap().rmse).sum();
    assert!(sum_c < sum_v, "over k = 1…5: {sum_c} vs {sum_v}");
}

/// Smallest k whose CV RMSE is below `level`.
fn first_k_below(e: &Estimator, level: f64) -> Option<usize> {
    e.cv.points.iter().find(|p| p.rmse < level).map(|p| p.k)
}

#[test]
fn signal_sets_on_clean_data_reach_one_percent_where_model_md_says() {
    // MODEL.md's independent implementation: all three from k = 4, {Ps, Pcp} from 5, {φ} from 2,
    // {Ps} from 7. (On clean data φ alone is as informative as all three; the thesis's
    // "three signals are best" holds for noisy data, tested below.)
    let ds = dataset();
    for (set, expected) in [
        (Signal::ALL.to_vec(), 4),
        (vec![Signal::Ps, Signal::Pcp], 5),
        (vec![Signal::Phi], 2),
        (vec![Signal::Ps], 7),
    ] {
        let k = first_k_below(
            &fit(
                ds,
                TrainConfig {
                    signals: set.clone(),
                    ..TrainConfig::default()
                },
            ),
            0.01,
        );
        println!("{set:?}: RMSE < 0.01 from k = {k:?} (MODEL.md: {expected})");
        let k = k.expect("reaches 1 %");
        assert!(
            k.abs_diff(expected) <= 1,
            "{set:?}: from k = {k}, expected about {expected}"
        );
    }
    let freq = fit(
        ds,
        TrainConfig {
            domain: Domain::Frequency,
            ..TrainConfig::default()
        },
    );
    println!(
        "frequency domain, all three: best RMSE {:.5}, < 0.01 from k = {:?}",
        min_rmse(&freq),
        first_k_below(&freq, 0.01)
    );
    // The thesis (Fig. 4.15) found the frequency domain no better than the time domain; so here.
    let time = fit(ds, TrainConfig::default());
    assert!(
        min_rmse(&freq) < 0.05 && min_rmse(&freq) > min_rmse(&time),
        "frequency {} vs time {}",
        min_rmse(&freq),
        min_rmse(&time)
    );
}

#[test]
fn with_noise_augmentation_three_signals_are_best_or_tied() {
    let ds = dataset();
    let noisy = |signals: Vec<Signal>| TrainConfig {
        signals,
        noise: Some(NoiseConfig::default()),
        ..TrainConfig::default()
    };
    let all = min_rmse(&fit(ds, noisy(Signal::ALL.to_vec())));
    println!("noise-augmented, all three: best RMSE {all:.4} (MODEL.md ≈ 0.03)");
    for set in [
        vec![Signal::Ps, Signal::Pcp],
        vec![Signal::Phi],
        vec![Signal::Ps],
    ] {
        let r = min_rmse(&fit(ds, noisy(set.clone())));
        println!("noise-augmented, {set:?}: best RMSE {r:.4}");
        assert!(all <= r * 1.02, "{set:?} {r} beats all three {all}");
    }
}

#[test]
fn more_training_data_helps_up_to_several_hundred_samples() {
    let ds = dataset();
    let r: Vec<f64> = [100, 300, 1000]
        .iter()
        .map(|&n| min_rmse(&fit(&ds.truncated(n), TrainConfig::default())))
        .collect();
    println!("best RMSE at 100 / 300 / 1000 samples: {r:?}");
    assert!(r[0] > r[1], "{r:?}");
}

#[test]
fn noise_trained_estimator_beats_clean_trained_on_noisy_samples() {
    let ds = dataset();
    let (train_ds, test_ds) = ds.split_at(800);
    let clean = fit(&train_ds, TrainConfig::default());
    let noisy = fit(
        &train_ds,
        TrainConfig {
            noise: Some(NoiseConfig::default()),
            ..TrainConfig::default()
        },
    );
    // Held-out samples with the same kind of noise, another seed.
    let test_noise = Some(NoiseConfig {
        seed: 999,
        ..NoiseConfig::default()
    });
    let rmse = |e: &Estimator| evaluate(e, &test_ds, test_noise);
    let (rc, rn) = (rmse(&clean), rmse(&noisy));
    println!(
        "on noisy held-out samples: clean-trained {rc:.4}, noise-trained {rn:.4} (k {} / {})",
        clean.k, noisy.k
    );
    assert!(rn * 3.0 < rc, "noise-trained {rn} vs clean-trained {rc}");
}

#[test]
fn interval_coverage_is_within_five_points_of_nominal() {
    for noise in [None, Some(NoiseConfig::default())] {
        let e = fit(
            dataset(),
            TrainConfig {
                noise,
                ..TrainConfig::default()
            },
        );
        let p = e.cv.at(e.k).unwrap();
        println!(
            "noise {}: k {}, RMSE {:.4}, 90 % half-width {:.4}, CV coverage {:.3}",
            noise.is_some(),
            e.k,
            p.rmse,
            p.interval_half_width,
            p.interval_coverage
        );
        assert!(
            (p.interval_coverage - 0.9).abs() <= 0.05,
            "coverage {}",
            p.interval_coverage
        );
    }
}

#[test]
fn artifact_round_trips_and_rejects_corruption_and_mismatched_samples() {
    let ds = dataset();
    let e = fit(
        &ds.truncated(200),
        TrainConfig {
            max_pcs: 20,
            ..TrainConfig::default()
        },
    );
    let json = e.to_json();
    let back = Estimator::from_json(&json).unwrap();
    assert_eq!(back, e);
    let sample = GridSample::from_dataset(ds, 900);
    let p = back.predict(&sample).unwrap();
    assert!(
        (p.value - ds.factors[900].r_slope).abs() < 0.1,
        "{p:?} vs {:?}",
        ds.factors[900]
    );
    assert!(p.lower < p.value && p.value < p.upper);

    let tampered = json
        .replacen("\"intercept\":", "\"intercept\":1e-3+", 1)
        .replace("1e-3+", "");
    let tampered = if tampered == json {
        json.replacen("\"k\":", "\"k\":1", 1)
    } else {
        tampered
    };
    assert!(Estimator::from_json(&tampered).is_err());
    let edited = json.replacen(
        &format!(
            "\"intercept\":{}",
            serde_json::to_string(&e.intercept).unwrap()
        ),
        "\"intercept\":0.5",
        1,
    );
    assert!(
        matches!(
            Estimator::from_json(&edited),
            Err(ArtifactError::HashMismatch { .. })
        ),
        "edited intercept"
    );
    assert!(matches!(
        Estimator::from_json("{\"format_version\": 99}"),
        Err(ArtifactError::Version { got: 99, .. })
    ));
    assert!(matches!(
        Estimator::from_json("not json"),
        Err(ArtifactError::Malformed(_))
    ));

    let mut missing = sample.clone();
    missing.phi_rad = None;
    assert_eq!(
        back.predict(&missing),
        Err(PredictError::MissingSignal(Signal::Phi))
    );
    let mut short = sample.clone();
    short.ps_pa.as_mut().unwrap().pop();
    assert!(matches!(
        back.predict(&short),
        Err(PredictError::LengthMismatch {
            signal: Signal::Ps,
            expected: 299,
            got: 298
        })
    ));
    let mut other_grid = sample;
    other_grid.grid.points = 301;
    assert!(matches!(
        back.predict(&other_grid),
        Err(PredictError::GridMismatch { .. })
    ));
}

/// The hash only proves the file was not damaged by accident: anyone can recompute it. So an
/// artifact edited and re-hashed must still fit together before it is used.
#[test]
fn re_hashed_artifacts_that_do_not_fit_together_are_refused_by_field() {
    let e = fit(
        &dataset().truncated(100),
        TrainConfig {
            max_pcs: 10,
            ..TrainConfig::default()
        },
    );
    let calibration = LogCalibration::from_errors(&[0.1; 20], 0.9, "test".into()).unwrap();
    // `with_log_calibration` re-hashes whatever the fields hold.
    let rehashed = |edit: &dyn Fn(&mut Estimator)| {
        let mut bad = e.clone();
        edit(&mut bad);
        Estimator::from_json(&bad.with_log_calibration(calibration.clone()).to_json())
    };
    assert!(rehashed(&|_| {}).is_ok());
    type Edit<'a> = &'a dyn Fn(&mut Estimator);
    let cases: [(&str, Edit); 6] = [
        ("grid", &|b| b.grid.points = 2),
        ("standardiser.mean", &|b| b.grid.points = 301),
        ("standardiser.scale", &|b| b.standardiser.scale[3] = 0.0),
        ("training.interval_level", &|b| {
            b.training.interval_level = 7.0
        }),
        ("k", &|b| {
            b.k = 0;
            b.basis.clear();
            b.weights.clear();
        }),
        ("weights", &|b| {
            b.weights.pop();
        }),
    ];
    for (field, edit) in cases {
        match rehashed(edit) {
            Err(ArtifactError::Inconsistent { field: f, reason }) => {
                assert_eq!(f, field, "{reason}")
            }
            other => panic!("{field}: {other:?}"),
        }
    }
    assert_eq!(
        e.predict_features(&[0.0; 10]),
        Err(PredictError::FeatureCount {
            expected: e.n_features(),
            got: 10
        })
    );
}

#[test]
fn a_damaged_training_set_is_refused_before_fitting() {
    let mut ds = dataset().truncated(40);
    ds.signals[5] = f64::NAN;
    let err = train(
        &ds,
        &TrainConfig::default(),
        &|_| {},
        &AtomicBool::new(false),
    )
    .unwrap_err();
    assert!(matches!(err, EstimatorError::Dataset(_)), "{err}");
    assert!(err.to_string().contains("sample 0: `ps_pa@"), "{err}");
}

#[test]
fn a_calibration_needs_enough_finite_errors_for_its_level() {
    use pumpwatch_core::estimator::CalibrationError;
    assert_eq!(LogCalibration::min_tests(0.9), Ok(9));
    assert_eq!(LogCalibration::min_tests(0.5), Ok(1));
    assert_eq!(LogCalibration::min_tests(0.95), Ok(19));
    let err = LogCalibration::from_errors(&[0.1; 8], 0.9, String::new()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "8 labelled tests cannot calibrate a 90 % interval: split-conformal needs at least 9"
    );
    assert!(matches!(
        LogCalibration::from_errors(&[], 1.0, String::new()),
        Err(CalibrationError::Level { .. })
    ));
    let mut errors = [0.1; 9];
    errors[4] = f64::NAN;
    assert!(matches!(
        LogCalibration::from_errors(&errors, 0.9, String::new()),
        Err(CalibrationError::NonFinite { index: 4, .. })
    ));
    // With exactly the minimum, the half-width is the largest error: rank ⌈10 · 0.9⌉ = 9 of 9.
    let errors: Vec<f64> = (1..=9).map(|i| f64::from(i) * 0.01).collect();
    let c = LogCalibration::from_errors(&errors, 0.9, String::new()).unwrap();
    assert!((c.half_width - 0.09).abs() < 1e-15, "{}", c.half_width);
}
