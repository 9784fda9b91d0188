//! Column standardisation and principal components analysis (thin SVD with faer).

use faer::{ColRef, Mat, MatRef};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Per-column centring and scaling learnt from training data (z-score).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Standardiser {
    /// Column means, in the column's unit.
    pub mean: Vec<f64>,
    /// Column standard deviations (n − 1); 1 for a constant column, which then centres to zero
    /// and contributes nothing.
    pub scale: Vec<f64>,
}

impl Standardiser {
    /// Learn means and standard deviations of the columns of `x` (rows are samples).
    pub fn fit(x: MatRef<'_, f64>) -> Self {
        let (n, p) = (x.nrows(), x.ncols());
        let mut mean = vec![0.0; p];
        let mut scale = vec![1.0; p];
        for j in 0..p {
            let col = x.col(j);
            let m = col.iter().sum::<f64>() / n as f64;
            let var = col.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64;
            mean[j] = m;
            // A column whose spread is at rounding level of its mean is constant: dividing by
            // its spread would only amplify rounding noise.
            let sd = var.sqrt();
            scale[j] = if sd > 1e-12 * m.abs().max(f64::MIN_POSITIVE) && sd > 0.0 {
                sd
            } else {
                1.0
            };
        }
        Self { mean, scale }
    }

    /// Standardise one value of column `j`.
    #[inline]
    pub fn apply(&self, j: usize, v: f64) -> f64 {
        (v - self.mean[j]) / self.scale[j]
    }

    /// Standardise the rows of `x`.
    pub fn transform(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        Mat::from_fn(x.nrows(), x.ncols(), |i, j| self.apply(j, x[(i, j)]))
    }
}

/// Principal components of a centred data matrix.
#[derive(Debug, Clone)]
pub struct Pca {
    /// Principal directions as columns (p × r), orthonormal, by decreasing variance.
    pub directions: Mat<f64>,
    /// Singular values of the centred matrix (r), non-increasing.
    pub singular_values: Vec<f64>,
    /// Scores of the training rows (n × r): `X·directions`.
    pub scores: Mat<f64>,
    /// Number of samples.
    pub n_samples: usize,
    /// Total variance of the data (sum over columns), for explained-variance ratios.
    pub total_variance: f64,
}

/// Oversampling and power iterations of the randomised range finder (Halko, Martinsson & Tropp
/// 2011, Alg. 4.4): with the fast-decaying spectra of step responses, 10 extra columns and two
/// power iterations give the leading components to rounding accuracy.
const OVERSAMPLING: usize = 10;
const POWER_ITERATIONS: usize = 2;

/// PCA failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PcaError {
    /// The SVD did not converge.
    #[error("the singular value decomposition did not converge")]
    NoConvergence,
    /// Fewer than two samples.
    #[error("PCA needs at least 2 samples (got {0})")]
    TooFewSamples(usize),
}

impl Pca {
    /// PCA of `x`, whose columns must already be centred (e.g. by a [`Standardiser`]). Keeps the
    /// components with a singular value above `1e-10 ×` the largest (the numerical rank).
    pub fn fit(x: MatRef<'_, f64>) -> Result<Self, PcaError> {
        let n = x.nrows();
        if n < 2 {
            return Err(PcaError::TooFewSamples(n));
        }
        let svd = x.thin_svd().map_err(|_| PcaError::NoConvergence)?;
        let s = svd.S().column_vector();
        let rank = numerical_rank(s, s.nrows());
        let u = svd.U();
        let v = svd.V();
        let directions = Mat::from_fn(x.ncols(), rank, |i, j| v[(i, j)]);
        let scores = Mat::from_fn(n, rank, |i, j| u[(i, j)] * s[j]);
        Ok(Self::assemble(x, directions, s, scores))
    }

    fn assemble(
        x: MatRef<'_, f64>,
        directions: Mat<f64>,
        s: ColRef<'_, f64>,
        scores: Mat<f64>,
    ) -> Self {
        let n = x.nrows();
        Self {
            singular_values: (0..directions.ncols()).map(|j| s[j]).collect(),
            directions,
            scores,
            n_samples: n,
            total_variance: frobenius_sq(x) / (n - 1) as f64,
        }
    }

    /// The leading `components` principal components of the centred `x` only, by a randomised
    /// range finder and an exact SVD of the projected matrix (seeded, so deterministic). Falls
    /// back to [`Pca::fit`] when the matrix is not much larger than the request.
    pub fn fit_leading(x: MatRef<'_, f64>, components: usize, seed: u64) -> Result<Self, PcaError> {
        let (n, p) = (x.nrows(), x.ncols());
        if n < 2 {
            return Err(PcaError::TooFewSamples(n));
        }
        let l = components + OVERSAMPLING;
        if 2 * l >= n.min(p) {
            let mut full = Self::fit(x)?;
            full.truncate(components);
            return Ok(full);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, 1.0).expect("unit normal");
        let omega = Mat::from_fn(p, l, |_, _| normal.sample(&mut rng));
        let mut q = (x * &omega).qr().compute_thin_Q();
        for _ in 0..POWER_ITERATIONS {
            let w = (x.transpose() * &q).qr().compute_thin_Q();
            q = (x * &w).qr().compute_thin_Q();
        }
        let b = q.transpose() * x;
        let svd = b.thin_svd().map_err(|_| PcaError::NoConvergence)?;
        let s = svd.S().column_vector();
        let rank = numerical_rank(s, components);
        let v = svd.V();
        let directions = Mat::from_fn(p, rank, |i, j| v[(i, j)]);
        let scores = x * &directions;
        Ok(Self::assemble(x, directions, s, scores))
    }

    /// Keep only the leading `components`.
    pub fn truncate(&mut self, components: usize) {
        let r = components.min(self.singular_values.len());
        self.singular_values.truncate(r);
        self.directions = Mat::from_fn(self.directions.nrows(), r, |i, j| self.directions[(i, j)]);
        self.scores = Mat::from_fn(self.scores.nrows(), r, |i, j| self.scores[(i, j)]);
    }

    /// Variance along each component (s²/(n − 1)), in the data's units squared.
    pub fn explained_variance(&self) -> Vec<f64> {
        let d = (self.n_samples - 1) as f64;
        self.singular_values.iter().map(|s| s * s / d).collect()
    }

    /// Fraction of the data's total variance along each component.
    pub fn explained_variance_ratio(&self) -> Vec<f64> {
        self.explained_variance()
            .iter()
            .map(|x| x / self.total_variance)
            .collect()
    }
}

/// Leading singular values (at most `limit`) above `1e-10 ×` the largest: the numerical rank.
fn numerical_rank(s: ColRef<'_, f64>, limit: usize) -> usize {
    let s_max = if s.nrows() > 0 { s[0] } else { 0.0 };
    (0..s.nrows().min(limit))
        .take_while(|&j| s[j] > 1e-10 * s_max && s[j] > 0.0)
        .count()
}

fn frobenius_sq(x: MatRef<'_, f64>) -> f64 {
    (0..x.ncols())
        .map(|j| (0..x.nrows()).map(|i| x[(i, j)].powi(2)).sum::<f64>())
        .sum()
}

/// Pearson correlation of two equally long slices (0 when either is constant).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa == 0.0 || sbb == 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn centred(x: &Mat<f64>) -> Mat<f64> {
        let st = Standardiser {
            mean: Standardiser::fit(x.as_ref()).mean,
            scale: vec![1.0; x.ncols()],
        };
        st.transform(x.as_ref())
    }

    #[test]
    fn appendix_e_two_variable_example() {
        // X1 = 3y, X2 = 2y: one direction ±(3, 2)/√13 = (0.8321, 0.5547), the other variance ≈ 0.
        let y: Vec<f64> = (0..50).map(|i| (i as f64 * 0.37).sin() * 0.05).collect();
        let x = Mat::from_fn(50, 2, |i, j| if j == 0 { 3.0 * y[i] } else { 2.0 * y[i] });
        let pca = Pca::fit(centred(&x).as_ref()).unwrap();
        assert_eq!(pca.singular_values.len(), 1, "rank one");
        let d = (pca.directions[(0, 0)], pca.directions[(1, 0)]);
        assert!(
            (d.0.abs() - 0.8321).abs() < 1e-4
                && (d.1.abs() - 0.5547).abs() < 1e-4
                && d.0 * d.1 > 0.0,
            "{d:?}"
        );
        let scores: Vec<f64> = (0..50).map(|i| pca.scores[(i, 0)]).collect();
        assert!(pearson(&scores, &y).abs() > 0.999999);
    }

    #[test]
    fn identities_orthonormality_reconstruction_and_variance() {
        // A deterministic, full-rank but strongly correlated 40 × 6 matrix.
        let x = Mat::from_fn(40, 6, |i, j| {
            let t = i as f64 * 0.1;
            (t * (j + 1) as f64).sin()
                + 0.3 * (t * 7.0).cos() * j as f64
                + 0.01 * ((i * 31 + j * 17) % 13) as f64
        });
        let xc = centred(&x);
        let pca = Pca::fit(xc.as_ref()).unwrap();
        let r = pca.singular_values.len();
        assert_eq!(r, 6);
        let vtv = pca.directions.transpose() * &pca.directions;
        for i in 0..r {
            for j in 0..r {
                let expect = if i == j { 1.0 } else { 0.0 };
                assert!((vtv[(i, j)] - expect).abs() < 1e-12);
            }
        }
        let total_sq: f64 = (0..40)
            .flat_map(|i| (0..6).map(move |j| (i, j)))
            .map(|(i, j)| xc[(i, j)].powi(2))
            .sum();
        for k in 0..=r {
            // ‖X − T_k V_kᵀ‖²_F equals the discarded spectrum Σ_{j ≥ k} s_j².
            let mut err = 0.0;
            for i in 0..40 {
                for c in 0..6 {
                    let approx: f64 = (0..k)
                        .map(|j| pca.scores[(i, j)] * pca.directions[(c, j)])
                        .sum();
                    err += (xc[(i, c)] - approx).powi(2);
                }
            }
            let discarded: f64 = pca.singular_values[k..].iter().map(|s| s * s).sum();
            assert!(
                (err - discarded).abs() < 1e-9 * total_sq,
                "k = {k}: {err} vs {discarded}"
            );
        }
        let var_sum: f64 = pca.explained_variance().iter().sum();
        assert!((var_sum - total_sq / 39.0).abs() < 1e-10 * var_sum);
        assert!((pca.explained_variance_ratio().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn leading_components_match_the_full_decomposition() {
        // 300 × 200 with a geometrically decaying spectrum, like the step-response data.
        let (n, p) = (300, 200);
        let x = Mat::from_fn(n, p, |i, j| {
            (1..=40usize)
                .map(|m| {
                    0.6f64.powi(m as i32)
                        * ((i * m) as f64 * 0.013 + m as f64).sin()
                        * ((j * m) as f64 * 0.029).cos()
                })
                .sum::<f64>()
        });
        let xc = centred(&x);
        let full = Pca::fit(xc.as_ref()).unwrap();
        let lead = Pca::fit_leading(xc.as_ref(), 30, 5).unwrap();
        assert_eq!(lead.singular_values.len(), 30);
        for j in 0..20 {
            let (a, b) = (full.singular_values[j], lead.singular_values[j]);
            assert!(
                (a - b).abs() < 1e-8 * full.singular_values[0],
                "σ_{j}: {a} vs {b}"
            );
            let dot: f64 = (0..p)
                .map(|i| full.directions[(i, j)] * lead.directions[(i, j)])
                .sum();
            assert!(
                dot.abs() > 1.0 - 1e-8,
                "direction {j}: |cos| = {}",
                dot.abs()
            );
        }
        assert!((full.total_variance - lead.total_variance).abs() < 1e-12 * full.total_variance);
    }

    #[test]
    fn constant_columns_are_not_divided_by_zero() {
        let x = Mat::from_fn(5, 2, |i, j| if j == 0 { 7.5 } else { i as f64 });
        let st = Standardiser::fit(x.as_ref());
        assert_eq!(st.scale[0], 1.0);
        let z = st.transform(x.as_ref());
        assert!((0..5).all(|i| z[(i, 0)] == 0.0 && z[(i, 1)].is_finite()));
    }
}
