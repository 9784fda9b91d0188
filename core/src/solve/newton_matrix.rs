//! diffsol's Newton solves for the model's 7 × 7 matrix, on nalgebra's fixed-size LU.
//!
//! diffsol's own nalgebra LU works on run-time-sized matrices: for the 7 × 7 Newton matrix its
//! triangular solves spent more time on loop bookkeeping than on arithmetic — 23 % of a whole
//! transient, measured with `perf`. A transient makes ~20 solves per factorisation (2902 RHS
//! evaluations against 142 factorisations), so this solver inverts the matrix once per
//! factorisation, with nalgebra's LU on `SMatrix<f64, 7, 7>`, and each solve is one fixed-size
//! matrix–vector product. `BENCHMARKS.md` has the figures (diffsol's LU, the fixed-size LU
//! solves, and this).
//!
//! The inverse is taken of the matrix scaled by each state's typical magnitude
//! ([`typical_scale`]: S⁻¹·A·S, entries of order one, where A's own span twelve decades between
//! the spool position in metres and the pressures in pascals), so its rounding error is relative
//! to each state's own scale. Newton's iteration corrects what is left: BDF's steps, rejections
//! and factorisations, and its transient, are those with diffsol's LU (`pumpwatch bench simulate`
//! prints the same row to the digits shown).

use crate::model::{N_STATES, typical_scale};
use diffsol::{
    Context, LaError, LaLinearOp, Matrix, NalgebraContext, NalgebraMat, NalgebraVec, Vector,
};
// diffsol's ODE solvers take any solver of this trait (diffsol implements its own on top).
use diffsol_la::LinearSolver;
use nalgebra::{SMatrix, SVector};

type Square = SMatrix<f64, N_STATES, N_STATES>;
type Column = SVector<f64, N_STATES>;

/// A [`LinearSolver`] for diffsol problems of exactly [`N_STATES`] unknowns and one batch.
#[derive(Debug, Default)]
pub(super) struct NewtonMatrix {
    /// Where diffsol writes the Newton matrix.
    matrix: Option<NalgebraMat<f64>>,
    /// Its inverse, or `None` before the first factorisation or when the matrix is singular.
    inverse: Option<Square>,
}

impl NewtonMatrix {
    fn inverse(&self) -> Result<&Square, LaError> {
        match (&self.matrix, &self.inverse) {
            (None, _) => Err(LaError::Other(
                "the Newton matrix was solved before it was set".into(),
            )),
            (Some(_), None) => Err(LaError::Other("the Newton matrix is singular".into())),
            (Some(_), Some(inverse)) => Ok(inverse),
        }
    }
}

/// A⁻¹ = S·(S⁻¹·A·S)⁻¹·S⁻¹, the middle inverse by partial-pivoting LU.
fn scaled_inverse(a: &NalgebraMat<f64>) -> Option<Square> {
    let s: [f64; N_STATES] = std::array::from_fn(typical_scale);
    let scaled = Square::from_fn(|r, c| a[(r, c)] * s[c] / s[r]);
    let inverse = scaled.lu().try_inverse()?;
    let unscaled = Square::from_fn(|r, c| s[r] * inverse[(r, c)] / s[c]);
    unscaled.iter().all(|v| v.is_finite()).then_some(unscaled)
}

fn apply(b: &mut NalgebraVec<f64>, map: impl FnOnce(Column) -> Column) -> Result<(), LaError> {
    if b.context().nbatch() != 1 || b.len() != N_STATES {
        return Err(LaError::Other(format!(
            "the Newton matrix solves one vector of {N_STATES} entries, got {} × {}",
            b.len(),
            b.context().nbatch()
        )));
    }
    let entries = b.batch_as_mut_slice(0);
    let x = map(Column::from_column_slice(entries));
    entries.copy_from_slice(x.as_slice());
    Ok(())
}

impl LinearSolver<NalgebraMat<f64>> for NewtonMatrix {
    fn set_sparsity<
        C: LaLinearOp<V = NalgebraVec<f64>, T = f64, M = NalgebraMat<f64>, C = NalgebraContext>,
    >(
        &mut self,
        op: &C,
    ) {
        // A wrong size is a programming error of this module's one caller, not bad input.
        assert_eq!(
            (op.nrows(), op.ncols(), op.context().nbatch()),
            (N_STATES, N_STATES, 1),
            "NewtonMatrix is for the pump model's {N_STATES} × {N_STATES} Newton matrix"
        );
        self.matrix = Some(NalgebraMat::new_from_sparsity(
            N_STATES,
            N_STATES,
            op.sparsity(),
            *op.context(),
        ));
        self.inverse = None;
    }

    fn set_linearisation<
        C: LaLinearOp<V = NalgebraVec<f64>, T = f64, M = NalgebraMat<f64>, C = NalgebraContext>,
    >(
        &mut self,
        op: &C,
    ) {
        let a = self
            .matrix
            .as_mut()
            .expect("set_sparsity before set_linearisation");
        op.matrix_inplace(a);
        self.inverse = scaled_inverse(a);
    }

    fn solve_in_place(&self, b: &mut NalgebraVec<f64>) -> Result<(), LaError> {
        let inverse = self.inverse()?;
        apply(b, |x| inverse * x)
    }

    fn solve_transpose_in_place(&self, b: &mut NalgebraVec<f64>) -> Result<(), LaError> {
        let inverse = self.inverse()?;
        apply(b, |x| inverse.tr_mul(&x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use diffsol::MatrixCommon;

    /// A constant matrix as a diffsol linear operator.
    struct Constant(NalgebraMat<f64>);

    impl LaLinearOp for Constant {
        type T = f64;
        type V = NalgebraVec<f64>;
        type M = NalgebraMat<f64>;
        type C = NalgebraContext;
        fn nrows(&self) -> usize {
            self.0.nrows()
        }
        fn ncols(&self) -> usize {
            self.0.ncols()
        }
        fn context(&self) -> &NalgebraContext {
            self.0.context()
        }
        fn matrix_inplace(&self, y: &mut NalgebraMat<f64>) {
            y.copy_from(&self.0);
        }
    }

    /// A matrix that needs row pivoting (zero leading entry), with its product against `x`.
    fn case() -> (Constant, [f64; N_STATES], [f64; N_STATES]) {
        let mut a = NalgebraMat::<f64>::zeros(N_STATES, N_STATES, Default::default());
        for r in 0..N_STATES {
            for c in 0..N_STATES {
                a[(r, c)] = if r == 0 && c == 0 {
                    0.0
                } else {
                    ((r * 7 + c * 3) % 11) as f64 - 4.0 + if r == c { 12.0 } else { 0.0 }
                };
            }
        }
        let x: [f64; N_STATES] = std::array::from_fn(|i| i as f64 - 2.5);
        let ax = std::array::from_fn(|r| (0..N_STATES).map(|c| a[(r, c)] * x[c]).sum());
        let atx = std::array::from_fn(|c| (0..N_STATES).map(|r| a[(r, c)] * x[r]).sum());
        (Constant(a), ax, atx)
    }

    fn vector(v: &[f64; N_STATES]) -> NalgebraVec<f64> {
        NalgebraVec::from_vec(v.to_vec(), Default::default())
    }

    #[test]
    fn solves_and_transposed_solves_recover_the_vector() {
        let (op, ax, atx) = case();
        let mut lu = NewtonMatrix::default();
        lu.set_sparsity(&op);
        lu.set_linearisation(&op);
        for (rhs, transpose) in [(ax, false), (atx, true)] {
            let mut b = vector(&rhs);
            if transpose {
                lu.solve_transpose_in_place(&mut b).unwrap();
            } else {
                lu.solve_in_place(&mut b).unwrap();
            }
            for i in 0..N_STATES {
                let want = i as f64 - 2.5;
                assert!(
                    (b.get_index(i) - want).abs() < 1e-12,
                    "transpose {transpose}, entry {i}: {} vs {want}",
                    b.get_index(i)
                );
            }
        }
    }

    /// On the model's own Newton matrices I − h·J — entries spanning twelve decades — the
    /// scaled inverse solves to near rounding level, state by state. (Unscaled, a pivoted LU
    /// like diffsol's left a residual of 6e-8 of the spool's scale at h = 10 ns; this leaves 0.)
    #[test]
    fn model_newton_matrices_are_solved_to_rounding_in_each_states_scale() {
        use crate::model::PumpModel;
        use crate::params::PumpParams;
        let model = PumpModel::new(&PumpParams::default(), 1.598e-6);
        let x = crate::steady::steady_state(&model.with_k_load(3.939e-6))
            .unwrap()
            .state;
        let mut jac = [[0.0; N_STATES]; N_STATES];
        model.jacobian(&x, &mut jac);
        for h in [1e-8, 1e-6, 1e-4, 1e-2] {
            let newton = |r: usize, c: usize| f64::from(u8::from(r == c)) - h * jac[r][c];
            let mut a = NalgebraMat::<f64>::zeros(N_STATES, N_STATES, Default::default());
            for r in 0..N_STATES {
                for c in 0..N_STATES {
                    a[(r, c)] = newton(r, c);
                }
            }
            let op = Constant(a);
            let mut solver = NewtonMatrix::default();
            solver.set_sparsity(&op);
            solver.set_linearisation(&op);
            // A right-hand side of each state's typical size, alternating in sign.
            let rhs: [f64; N_STATES] =
                std::array::from_fn(|i| typical_scale(i) * if i % 2 == 0 { 1.0 } else { -0.7 });
            let mut x = vector(&rhs);
            solver.solve_in_place(&mut x).unwrap();
            for (r, b) in rhs.iter().enumerate() {
                let terms = (0..N_STATES).map(|c| newton(r, c) * x.get_index(c));
                let ax: f64 = terms.clone().sum();
                let size: f64 = terms.map(f64::abs).sum::<f64>() + b.abs();
                // The componentwise backward error. An inverse is not backward stable: measured
                // ≤ 2e-16 up to h = 100 µs, 4e-14 at 10 ms (a pivoted LU: ~1e-16). Newton's
                // iteration resolves ~1e-7 of the tolerance, so 1e-12 is harmless by far.
                let backward_error = (ax - b).abs() / size;
                assert!(
                    backward_error < 1e-12,
                    "h {h} s, state {r}: backward error {backward_error:.1e}"
                );
            }
        }
    }

    #[test]
    fn a_singular_matrix_is_an_error_not_a_nan() {
        let mut op = case().0;
        for c in 0..N_STATES {
            op.0[(3, c)] = 0.0;
        }
        let mut lu = NewtonMatrix::default();
        lu.set_sparsity(&op);
        lu.set_linearisation(&op);
        let mut b = vector(&[1.0; N_STATES]);
        let err = lu.solve_in_place(&mut b).unwrap_err();
        assert!(err.to_string().contains("singular"), "{err}");
    }

    #[test]
    fn solving_before_the_matrix_is_set_is_an_error() {
        let lu = NewtonMatrix::default();
        let mut b = vector(&[1.0; N_STATES]);
        assert!(lu.solve_in_place(&mut b).is_err());
    }
}
