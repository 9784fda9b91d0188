//! Linearisation at a state: the analytic Jacobian as a matrix and its eigenvalues (the poles).

use crate::model::{N_STATES, PumpModel, State, typical_scale};
use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

/// A pole of the linearised model, 1/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pole {
    /// Real part, 1/s.
    pub re_per_s: f64,
    /// Imaginary part, rad/s.
    pub im_rad_s: f64,
}

/// The Jacobian `∂f/∂x` at `x` as a matrix.
pub fn state_matrix(model: &PumpModel, x: &State) -> SMatrix<f64, N_STATES, N_STATES> {
    let mut jac = [[0.0; N_STATES]; N_STATES];
    model.jacobian(x, &mut jac);
    SMatrix::from_fn(|i, j| jac[i][j])
}

/// Eigenvalues of the linearised model at `x`, sorted from the slowest (closest to the
/// imaginary axis) to the fastest; conjugate pairs adjacent, positive imaginary part first.
pub fn poles(model: &PumpModel, x: &State) -> Vec<Pole> {
    // The states span twelve decades (µm to MPa): balance by the typical scales first, a
    // similarity transform that leaves the eigenvalues unchanged but keeps the QR iteration accurate.
    let d = SMatrix::<f64, N_STATES, 1>::from_fn(|i, _| typical_scale(i));
    let a = state_matrix(model, x);
    let balanced = SMatrix::<f64, N_STATES, N_STATES>::from_fn(|i, j| a[(i, j)] * d[j] / d[i]);
    let mut p: Vec<Pole> = balanced
        .complex_eigenvalues()
        .iter()
        .map(|c| Pole {
            re_per_s: c.re,
            im_rad_s: c.im,
        })
        .collect();
    p.sort_by(|a, b| {
        b.re_per_s
            .total_cmp(&a.re_per_s)
            .then(b.im_rad_s.total_cmp(&a.im_rad_s))
    });
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::PumpParams;
    use crate::steady::steady_state;

    #[test]
    fn median_after_step_poles_are_stable_with_a_slow_dominant_pair() {
        let model = PumpModel::new(&PumpParams::default(), 1.598e-6);
        let ss = steady_state(&model).unwrap();
        let p = poles(&model, &ss.state);
        assert_eq!(p.len(), N_STATES);
        assert!(p.iter().all(|p| p.re_per_s < 0.0), "{p:?}");
        // MODEL.md's independent implementation: dominant pair −22 ± 36j 1/s.
        assert!(
            (p[0].re_per_s + 22.0).abs() < 2.0 && (p[0].im_rad_s.abs() - 36.0).abs() < 3.0,
            "{:?}",
            p[0]
        );
    }
}
