//! Training: K-fold cross-validation over k (one PCA per fold gives every k), the choice of k,
//! the refit on all samples, the split-conformal half-width, and scoring on held-out data.

use super::config::{Domain, NoiseConfig, Ranking, TrainConfig};
use super::design::design_matrix;
use super::model::{Estimator, FORMAT_VERSION};
use crate::dataset::{Dataset, Progress};
use crate::estimator::plateau::{PlateauBlend, PlateauEstimator};
use crate::estimator::{EstimatorError, NominalBranch, local};
use crate::grid::Signal;
use crate::pca::{Pca, Standardiser, pearson};
use faer::Mat;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Cross-validation result for one k.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CvPoint {
    /// Number of ranked components used.
    pub k: usize,
    /// Root-mean-square error of the target factor over all held-out samples.
    pub rmse: f64,
    /// Standard error of the per-fold RMSE.
    pub rmse_se: f64,
    /// Split-conformal half-width at the configured level from all out-of-fold residuals.
    pub interval_half_width: f64,
    /// Fraction of held-out samples inside an interval calibrated on the other folds.
    pub interval_coverage: f64,
}

/// The cross-validation curve and the choice of k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// One point per k = 1 … max.
    pub points: Vec<CvPoint>,
    /// k with the lowest RMSE.
    pub best_k: usize,
    /// The chosen k: the smallest whose RMSE is within one standard error of the best.
    pub chosen_k: usize,
    /// The rule that chose it.
    pub rule: String,
    /// Fraction of variance per component of the final PCA (up to max_pcs).
    pub explained_variance_ratio: Vec<f64>,
    /// |correlation| with the target of each component of the final PCA, in variance order.
    pub correlations: Vec<f64>,
    /// Samples used.
    pub samples: usize,
}

impl CvReport {
    /// The CV point for `k`.
    pub fn at(&self, k: usize) -> Option<&CvPoint> {
        self.points.get(k.checked_sub(1)?)
    }
}
/// RMSE of an estimator's target on every sample of `ds`, each with `noise` added (seeded per
/// sample) — for scoring on held-out data. NaN when `ds` is on another grid than the estimator.
pub fn evaluate(est: &Estimator, ds: &Dataset, noise: Option<NoiseConfig>) -> f64 {
    let config = TrainConfig {
        signals: est.signals.clone(),
        domain: est.domain,
        target: est.target,
        noise,
        ..TrainConfig::default()
    };
    let (x, y) = design_matrix(ds, &config);
    let mut row = vec![0.0; x.ncols()];
    let se: f64 = (0..y.len())
        .map(|i| {
            for (j, r) in row.iter_mut().enumerate() {
                *r = x[(i, j)];
            }
            // NaN when the dataset's grid does not fit the estimator.
            est.predict_features(&row)
                .map_or(f64::NAN, |p| (p.value - y[i]).powi(2))
        })
        .sum();
    (se / y.len().max(1) as f64).sqrt()
}

/// A fitted pipeline for all k at once: normalisation, PCA, ranking, decoupled weights.
struct Fit {
    standardiser: Standardiser,
    pca: Pca,
    /// Component indices in ranked order.
    order: Vec<usize>,
    /// Weight of each component (variance order).
    weights: Vec<f64>,
    intercept: f64,
    correlations: Vec<f64>,
}

/// `f(0)`, …, `f(n − 1)` in order; on the rayon pool when the core is built with its solvers
/// (natively), one after the other in the browser build.
pub(in crate::estimator) fn in_parallel<T: Send>(
    n: usize,
    f: impl Fn(usize) -> T + Sync + Send,
) -> Vec<T> {
    #[cfg(feature = "solver")]
    {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(f).collect()
    }
    #[cfg(not(feature = "solver"))]
    {
        (0..n).map(f).collect()
    }
}

fn fit_all(
    x: &Mat<f64>,
    y: &[f64],
    ranking: Ranking,
    max_pcs: usize,
) -> Result<Fit, EstimatorError> {
    let standardiser = Standardiser::fit(x.as_ref());
    let z = standardiser.transform(x.as_ref());
    let pca = Pca::fit_leading(z.as_ref(), max_pcs, 0x5eed)?;
    let r = pca.singular_values.len();
    let n = y.len();
    let intercept = y.iter().sum::<f64>() / n as f64;
    let mut correlations = Vec::with_capacity(r);
    let mut weights = Vec::with_capacity(r);
    for j in 0..r {
        let t: Vec<f64> = (0..n).map(|i| pca.scores[(i, j)]).collect();
        correlations.push(pearson(&t, y).abs());
        let s2 = pca.singular_values[j].powi(2);
        weights.push(
            t.iter()
                .zip(y)
                .map(|(a, b)| a * (b - intercept))
                .sum::<f64>()
                / s2,
        );
    }
    let mut order: Vec<usize> = (0..r).collect();
    if ranking == Ranking::Correlation {
        order.sort_by(|&a, &b| correlations[b].total_cmp(&correlations[a]));
    }
    order.truncate(max_pcs.min(r));
    Ok(Fit {
        standardiser,
        pca,
        order,
        weights,
        intercept,
        correlations,
    })
}

impl Fit {
    /// Predictions of one feature row for every k = 1 … order.len().
    fn predict_all_k(&self, row: &[f64]) -> Vec<f64> {
        let z: Vec<f64> = row
            .iter()
            .enumerate()
            .map(|(j, v)| self.standardiser.apply(j, *v))
            .collect();
        let mut acc = self.intercept;
        self.order
            .iter()
            .map(|&c| {
                let dir = self.pca.directions.col(c);
                let score: f64 = z.iter().zip(dir.iter()).map(|(zi, d)| zi * d).sum();
                acc += self.weights[c] * score;
                acc
            })
            .collect()
    }
}

/// Split-conformal half-width: the ⌈(n+1)·level⌉-th smallest absolute residual (the largest
/// when there are too few residuals for the level; training requires ≥ 2 per fold anyway).
pub fn conformal_half_width(abs_residuals: &mut [f64], level: f64) -> f64 {
    abs_residuals.sort_by(f64::total_cmp);
    let n = abs_residuals.len();
    let rank = (((n + 1) as f64) * level).ceil() as usize;
    abs_residuals
        .get(rank.clamp(1, n.max(1)) - 1)
        .copied()
        .unwrap_or(0.0)
}

/// Train with K-fold CV over k, then refit on all samples at the chosen k. A set with nominal
/// samples ([`crate::dataset::DatasetConfig::nominal_samples`]) trains on its nuisance draws
/// and gives the nominal pump's samples to the estimator's [`NominalBranch`].
pub fn train(
    ds: &Dataset,
    config: &TrainConfig,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Estimator, EstimatorError> {
    check_plateau_weight(config)?;
    if ds.config.nominal_samples == 0 {
        let est = train_one(ds, config, progress, cancel)?;
        return with_plateau(est, ds, config);
    }
    // The nuisance draws train this estimator, the nominal pump's samples its nominal branch.
    ds.validate()?;
    let (drawn, nominal) = ds.split_nominal();
    let mut est = train_one(&drawn, config, progress, cancel)?;
    est.nominal = Some(Box::new(NominalBranch::train(
        &nominal,
        config,
        &|_| {},
        cancel,
    )?));
    with_plateau(est, &drawn, config)
}

fn check_plateau_weight(config: &TrainConfig) -> Result<(), EstimatorError> {
    let Some(w) = config.plateau_weight else {
        return Ok(());
    };
    let reason = if !(w > 0.0 && w <= 1.0) {
        format!("must be in (0, 1] (got {w})")
    } else if !(config.signals.contains(&Signal::Ps) && config.signals.contains(&Signal::Phi)) {
        "needs the signals `ps` and `phi`, which the plateau baseline reads".to_owned()
    } else if config.domain != Domain::Time {
        "needs the time domain: the plateau baseline reads the steady levels".to_owned()
    } else {
        return Ok(());
    };
    Err(EstimatorError::InvalidConfig {
        field: "plateau_weight",
        reason,
    })
}

/// `est` with the plateau baseline fitted on `ds` blended in at the config's weight, re-hashed.
fn with_plateau(
    mut est: Estimator,
    ds: &Dataset,
    config: &TrainConfig,
) -> Result<Estimator, EstimatorError> {
    if let Some(weight) = config.plateau_weight {
        let baseline = PlateauEstimator::calibrated(&ds.config.params, ds, config.interval_level)
            .map_err(|e| EstimatorError::InvalidConfig {
            field: "plateau_weight",
            reason: format!("the plateau baseline cannot be fitted on this set: {e}"),
        })?;
        est.plateau = Some(Box::new(PlateauBlend { weight, baseline }));
    }
    est.content_hash = est.compute_hash();
    Ok(est)
}

fn train_one(
    ds: &Dataset,
    config: &TrainConfig,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Estimator, EstimatorError> {
    let bad = |field, reason: String| Err(EstimatorError::InvalidConfig { field, reason });
    ds.validate()?;
    if config.signals.is_empty() {
        return bad("signals", "must name at least one signal".into());
    }
    if config.folds < 2 {
        return bad(
            "folds",
            format!("must be at least 2 (got {})", config.folds),
        );
    }
    if config.max_pcs == 0 {
        return bad("max_pcs", "must be at least 1".into());
    }
    if let Some(local) = &config.local {
        local.validate()?;
    }
    if !(config.interval_level > 0.0 && config.interval_level < 1.0) {
        return bad(
            "interval_level",
            format!("must be in (0, 1) (got {})", config.interval_level),
        );
    }
    let needed = 2 * config.folds;
    if ds.len() < needed {
        return Err(EstimatorError::TooFewSamples {
            needed,
            got: ds.len(),
            folds: config.folds,
        });
    }
    let (x, y) = design_matrix(ds, config);
    let n = y.len();
    // Progress counts the folds, the final fit and each local expert.
    let total = config.folds + 1 + config.local.map_or(0, |l| l.experts);

    let mut perm: Vec<usize> = (0..n).collect();
    perm.shuffle(&mut ChaCha8Rng::seed_from_u64(config.seed));
    let mut fold_of = vec![0usize; n];
    for (pos, &i) in perm.iter().enumerate() {
        fold_of[i] = pos % config.folds;
    }

    // Out-of-fold residuals per sample and k (k limited by the smallest fold's rank). The folds
    // are independent, so they run in parallel; each one's result does not depend on the order.
    let folds_done = AtomicUsize::new(0);
    let per_fold = in_parallel(config.folds, |f| {
        if cancel.load(Ordering::Relaxed) {
            return Err(EstimatorError::Cancelled);
        }
        let train_idx: Vec<usize> = (0..n).filter(|&i| fold_of[i] != f).collect();
        let xt = Mat::from_fn(train_idx.len(), x.ncols(), |i, j| x[(train_idx[i], j)]);
        let yt: Vec<f64> = train_idx.iter().map(|&i| y[i]).collect();
        let fit = fit_all(&xt, &yt, config.ranking, config.max_pcs)?;
        let held_out: Vec<(usize, Vec<f64>)> = (0..n)
            .filter(|&i| fold_of[i] == f)
            .map(|i| {
                let row: Vec<f64> = (0..x.ncols()).map(|j| x[(i, j)]).collect();
                let r = fit
                    .predict_all_k(&row)
                    .into_iter()
                    .map(|p| p - y[i])
                    .collect();
                (i, r)
            })
            .collect();
        let done = folds_done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(Progress { done, total });
        Ok(held_out)
    });
    let mut residuals: Vec<Vec<f64>> = vec![Vec::new(); n];
    for fold in per_fold {
        for (i, r) in fold? {
            residuals[i] = r;
        }
    }
    let k_max = residuals.iter().map(Vec::len).min().unwrap_or(0);
    let mut points = Vec::with_capacity(k_max);
    for k in 0..k_max {
        let mut fold_sq = vec![(0.0, 0usize); config.folds];
        for i in 0..n {
            let e = &mut fold_sq[fold_of[i]];
            e.0 += residuals[i][k].powi(2);
            e.1 += 1;
        }
        let total_sq: f64 = fold_sq.iter().map(|e| e.0).sum();
        let rmse = (total_sq / n as f64).sqrt();
        let fold_rmse: Vec<f64> = fold_sq
            .iter()
            .map(|(s, c)| (s / *c as f64).sqrt())
            .collect();
        let mean = fold_rmse.iter().sum::<f64>() / config.folds as f64;
        let var =
            fold_rmse.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (config.folds - 1) as f64;
        let mut all_abs: Vec<f64> = residuals.iter().map(|r| r[k].abs()).collect();
        let half_width = conformal_half_width(&mut all_abs, config.interval_level);
        let mut covered = 0usize;
        for f in 0..config.folds {
            let mut others: Vec<f64> = (0..n)
                .filter(|&i| fold_of[i] != f)
                .map(|i| residuals[i][k].abs())
                .collect();
            let q = conformal_half_width(&mut others, config.interval_level);
            covered += (0..n)
                .filter(|&i| fold_of[i] == f && residuals[i][k].abs() <= q)
                .count();
        }
        points.push(CvPoint {
            k: k + 1,
            rmse,
            rmse_se: (var / config.folds as f64).sqrt(),
            interval_half_width: half_width,
            interval_coverage: covered as f64 / n as f64,
        });
    }
    let best = points
        .iter()
        .min_by(|a, b| a.rmse.total_cmp(&b.rmse))
        .copied()
        .ok_or(EstimatorError::TooFewSamples {
            needed,
            got: n,
            folds: config.folds,
        })?;
    let chosen = points
        .iter()
        .find(|p| p.rmse <= best.rmse + best.rmse_se)
        .copied()
        .unwrap_or(best);

    if cancel.load(Ordering::Relaxed) {
        return Err(EstimatorError::Cancelled);
    }
    let fit = fit_all(&x, &y, config.ranking, config.max_pcs)?;
    progress(Progress {
        done: config.folds + 1,
        total,
    });
    let k = chosen.k.min(fit.order.len());
    let p = x.ncols();
    let used = &fit.order[..k];
    let mut basis = Vec::with_capacity(k * p);
    for &c in used {
        basis.extend((0..p).map(|i| fit.pca.directions[(i, c)]));
    }
    let ratio = fit.pca.explained_variance_ratio();
    let mut est = Estimator {
        format_version: FORMAT_VERSION,
        grid: ds.config.grid,
        signals: config.signals.clone(),
        domain: config.domain,
        target: config.target,
        standardiser: fit.standardiser.clone(),
        basis,
        weights: used.iter().map(|&c| fit.weights[c]).collect(),
        intercept: fit.intercept,
        k,
        interval_half_width: chosen.interval_half_width,
        training: config.clone(),
        target_range: Some(
            y.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                }),
        ),
        cv: CvReport {
            points,
            best_k: best.k,
            chosen_k: k,
            rule: "smallest k whose CV RMSE is within one standard error of the minimum".into(),
            explained_variance_ratio: ratio.into_iter().take(config.max_pcs).collect(),
            correlations: fit
                .correlations
                .iter()
                .copied()
                .take(config.max_pcs)
                .collect(),
            samples: n,
        },
        log_calibration: None,
        spread_calibration: None,
        experts: Vec::new(),
        nominal: None,
        plateau: None,
        content_hash: String::new(),
        folded: Default::default(),
    };
    if let (Some(local), Some(range)) = (&config.local, est.target_range) {
        let report = |p: Progress| {
            progress(Progress {
                done: config.folds + 1 + p.done,
                total,
            })
        };
        est.experts = local::train_experts(ds, config, local, range, &report, cancel)?;
    }
    est.content_hash = est.compute_hash();
    Ok(est)
}
