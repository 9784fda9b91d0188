//! A test's signals on the estimator's grid, the feature row they become (samples or spectra),
//! and the design matrix of a training set.

use super::config::{Domain, TrainConfig};
use crate::dataset::Dataset;
use crate::grid::{Grid, Signal};
use faer::Mat;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};

/// The signals of one test on the estimator's grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridSample {
    /// The grid the signals are on.
    pub grid: Grid,
    /// P_s on the grid, Pa.
    pub ps_pa: Option<Vec<f64>>,
    /// P_cp on the grid, Pa.
    pub pcp_pa: Option<Vec<f64>>,
    /// φ on the grid, rad.
    pub phi_rad: Option<Vec<f64>>,
}

impl GridSample {
    /// Sample `i` of a dataset.
    pub fn from_dataset(ds: &Dataset, i: usize) -> Self {
        Self {
            grid: ds.config.grid,
            ps_pa: Some(ds.signal(i, Signal::Ps).to_vec()),
            pcp_pa: Some(ds.signal(i, Signal::Pcp).to_vec()),
            phi_rad: Some(ds.signal(i, Signal::Phi).to_vec()),
        }
    }

    /// The values of one signal, if present.
    pub fn get(&self, s: Signal) -> Option<&[f64]> {
        match s {
            Signal::Ps => self.ps_pa.as_deref(),
            Signal::Pcp => self.pcp_pa.as_deref(),
            Signal::Phi => self.phi_rad.as_deref(),
        }
    }
}

/// Feature vector of one sample: its signals in order, as samples or spectra.
pub fn features(
    mut get: impl FnMut(Signal) -> Vec<f64>,
    signals: &[Signal],
    domain: Domain,
) -> Vec<f64> {
    let mut out = Vec::new();
    for &s in signals {
        let v = get(s);
        match domain {
            Domain::Time => out.extend_from_slice(&v),
            Domain::Frequency => out.extend(windowed_magnitude(&v)),
        }
    }
    out
}

/// One-sided magnitude of the real FFT of the Hann-windowed, mean-removed signal.
fn windowed_magnitude(v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut input: Vec<f64> = v
        .iter()
        .enumerate()
        .map(|(i, x)| {
            (x - mean) * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        })
        .collect();
    let mut spectrum = fft.make_output_vec();
    fft.process(&mut input, &mut spectrum)
        .expect("buffer sizes come from the plan");
    spectrum.iter().map(|c| c.norm() / n as f64).collect()
}

/// Feature matrix and target of a dataset, with optional noise (seeded per sample).
pub fn design_matrix(ds: &Dataset, config: &TrainConfig) -> (Mat<f64>, Vec<f64>) {
    let rows: Vec<Vec<f64>> = (0..ds.len())
        .map(|i| {
            let mut rng = config.noise.map(|n| {
                let mut r = ChaCha8Rng::seed_from_u64(n.seed);
                r.set_stream(i as u64);
                r
            });
            features(
                |s| {
                    let mut v = ds.signal(i, s).to_vec();
                    if let (Some(noise), Some(rng)) = (config.noise.as_ref(), rng.as_mut()) {
                        noise.apply(s, &mut v, rng);
                    }
                    v
                },
                &config.signals,
                config.domain,
            )
        })
        .collect();
    let p = rows.first().map_or(0, Vec::len);
    let x = Mat::from_fn(rows.len(), p, |i, j| rows[i][j]);
    let y = ds.factors.iter().map(|f| config.target.of(f)).collect();
    (x, y)
}
