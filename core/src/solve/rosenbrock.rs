//! RODAS4 (Hairer and Wanner, *Solving ODEs II*, §IV.7, the coefficients of their `rodas.f`)
//! written for the model: 7 states on the stack, the analytic Jacobian, and the method's own
//! continuous output.
//!
//! Per attempted step: one Jacobian (which yields the first stage's right-hand side with it),
//! one LU of the 7 × 7 matrix `I/(hγ) − J` and six stage solves, five more right-hand sides; no
//! Newton iteration. A rejected step keeps its Jacobian (the state and time are the same) and
//! only refactorises. L-stable and stiffly accurate, so the settled tail, where BDF's steps are
//! stability-limited, takes long steps.
//!
//! **Output by interpolation.** The integration steps as its error control allows and evaluates
//! each output time inside a step by `rodas.f`'s continuous extension (order 3, exact at both
//! ends of the step). Stepping to every output time instead caps the step at the output
//! spacing: 1.34 ms in the standard transient's settled tail, 50 µs over the onset probe of
//! training sets, 200 µs over a virtual-rig log — most of the steps those runs took.
//!
//! **One absolute tolerance for all states.** The integration runs on the states divided by
//! their typical magnitudes ([`typical_scale`]): z = S⁻¹·x, dz/dt = S⁻¹·f(S·z), ∂(dz/dt)/∂z =
//! S⁻¹·J·S. A uniform absolute tolerance on z is the per-state one on x, and the matrices have
//! entries of order one instead of spanning twelve decades.
//!
//! The end stops are penalty springs whose force starts with a kink at the stop: the error
//! control resolves the kink with short steps (`scenario`'s swash-stop test and the fixtures
//! check it).

// The LU, its solves and the tests' matrices are written with row and column indices, as the
// algorithm is; iterator chains over `a[r][c]` would hide which element each step touches.
#![allow(clippy::needless_range_loop)]

use super::{Method, SolveError, SolverConfig, SolverStats};
use crate::model::{N_STATES, PumpModel, State, typical_scale};

const N: usize = N_STATES;
type Vector = [f64; N];
type Square = [[f64; N]; N];

/// RODAS4 runs at the configured tolerances times this factor. Its error estimate is that of
/// the embedded order-3 solution while it advances the order-4 one, so at equal tolerances its
/// transient is far more accurate than BDF's. At 10× its largest error against the tight BDF
/// reference, P_cp's, is BDF's at the configured tolerances (3.3e-5 against 3.4e-5 of the step
/// height; P_s 1.5e-6 and φ 6.5e-7 rad, against BDF's 4.3e-7 and 2.1e-7), a third of the 1e-4
/// bar, in 379 steps; at 30× (the factor while the integration stepped to each output time)
/// P_cp's error is 1.2e-4, over the bar (`pumpwatch bench simulate --method all`,
/// `BENCHMARKS.md`).
pub(super) const TOLERANCE_FACTOR: f64 = 10.0;

/// The first step after a start (each start is a discontinuity: a load step), s. The step's
/// first microseconds move the spool by nanometres; the controller grows the step by up to 6×
/// per step from here.
const FIRST_STEP_S: f64 = 1e-8;

/// Step-size change per step: at most this growth …
const GROW_MAX: f64 = 6.0;
/// … and at most this shrink.
const SHRINK_MAX: f64 = 0.2;
/// Safety factor of the step-size rule.
const SAFETY: f64 = 0.9;

/// `rodas.f`'s coefficients (METH = 1), in its transformed-stage form.
mod coefficients {
    pub const GAMMA: f64 = 0.25;
    pub const A21: f64 = 1.544;
    pub const A31: f64 = 0.946_678_528_081_582_6;
    pub const A32: f64 = 0.255_701_169_898_328_4;
    pub const A41: f64 = 3.314_825_187_068_521;
    pub const A42: f64 = 2.896_124_015_972_201;
    pub const A43: f64 = 0.998_641_913_997_781_7;
    pub const A51: f64 = 1.221_224_509_226_641;
    pub const A52: f64 = 6.019_134_481_288_629;
    pub const A53: f64 = 12.537_083_329_320_87;
    pub const A54: f64 = -0.687_886_036_105_895;
    pub const C21: f64 = -5.6688;
    pub const C31: f64 = -2.430_093_356_833_875;
    pub const C32: f64 = -0.206_359_915_709_191_5;
    pub const C41: f64 = -0.107_352_905_815_137_5;
    pub const C42: f64 = -9.594_562_251_023_355;
    pub const C43: f64 = -20.470_286_148_096_16;
    pub const C51: f64 = 7.496_443_313_967_647;
    pub const C52: f64 = -10.246_804_314_643_52;
    pub const C53: f64 = -33.999_903_528_199_05;
    pub const C54: f64 = 11.708_908_932_061_6;
    pub const C61: f64 = 8.083_246_795_921_522;
    pub const C62: f64 = -7.981_132_988_064_893;
    pub const C63: f64 = -31.521_594_328_743_71;
    pub const C64: f64 = 16.319_305_431_231_36;
    pub const C65: f64 = -6.058_818_238_834_054;
    /// The continuous extension.
    pub const H2: [f64; 5] = [
        10.126_235_083_445_86,
        -7.487_995_877_610_167,
        -34.800_918_615_557_47,
        -7.992_771_707_568_823,
        1.025_137_723_295_662,
    ];
    pub const H3: [f64; 5] = [
        -0.676_280_339_280_125_3,
        6.087_714_651_680_015,
        16.430_843_208_924_78,
        24.767_225_114_183_86,
        -6.594_389_125_716_872,
    ];
}
use coefficients::*;

/// The model in scaled states z = S⁻¹·x, counting its evaluations.
struct Scaled<'m> {
    model: &'m PumpModel,
    scale: Vector,
    /// 1 / `scale`: products, not divisions, in the hot loop.
    inverse: Vector,
    rhs_evals: usize,
    jacobian_evals: usize,
}

impl Scaled<'_> {
    fn unscaled(&self, z: &Vector) -> State {
        std::array::from_fn(|i| z[i] * self.scale[i])
    }

    fn rhs(&mut self, z: &Vector) -> Vector {
        self.rhs_evals += 1;
        let mut dx = [0.0; N];
        self.model.rhs(&self.unscaled(z), &mut dx);
        std::array::from_fn(|i| dx[i] * self.inverse[i])
    }

    /// The right-hand side and the Jacobian at z (one evaluation of the model gives both).
    fn rhs_and_jacobian(&mut self, z: &Vector) -> (Vector, Square) {
        self.rhs_evals += 1;
        self.jacobian_evals += 1;
        let mut dx = [0.0; N];
        let mut j = [[0.0; N]; N];
        self.model
            .rhs_and_jacobian(&self.unscaled(z), &mut dx, &mut j);
        let (s, inv) = (&self.scale, &self.inverse);
        (
            std::array::from_fn(|i| dx[i] * inv[i]),
            std::array::from_fn(|r| std::array::from_fn(|c| j[r][c] * s[c] * inv[r])),
        )
    }
}

/// LU factorisation with partial pivoting, in place; `None` when the matrix is singular.
///
/// Laid out for the six stage solves each factorisation serves, whose cost is their serial
/// dependency chains, not their 49 multiply-adds: the diagonal holds U's reciprocal pivots
/// (a multiply where a divide would sit on the chain, seven times per solve), and the row swaps
/// come composed into one row order (`order[i]` is the original row that ends up as row i), so
/// a solve gathers its right-hand side in one step instead of seven dependent swaps.
fn lu(mut a: Square) -> Option<(Square, [usize; N])> {
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    for k in 0..N {
        let mut p = k;
        for r in k + 1..N {
            if a[r][k].abs() > a[p][k].abs() {
                p = r;
            }
        }
        order.swap(k, p);
        a.swap(k, p);
        let pivot = a[k][k];
        if pivot == 0.0 || !pivot.is_finite() {
            return None;
        }
        let inv = 1.0 / pivot;
        a[k][k] = inv;
        for r in k + 1..N {
            let m = a[r][k] * inv;
            a[r][k] = m;
            if m != 0.0 {
                for c in k + 1..N {
                    a[r][c] -= m * a[k][c];
                }
            }
        }
    }
    Some((a, order))
}

/// Solve with [`lu`]'s factors, in place.
fn lu_solve((a, order): &(Square, [usize; N]), b: &mut Vector) {
    // The row swaps moved whole rows, multipliers included: the right-hand side in their order.
    let mut y: Vector = std::array::from_fn(|i| b[order[i]]);
    // Both substitutions by columns: once an unknown is final it updates every row below (above)
    // it independently, so each level of the chain is one multiply-add, not a row's whole sum.
    for k in 0..N {
        for r in k + 1..N {
            y[r] -= a[r][k] * y[k];
        }
    }
    for k in (0..N).rev() {
        y[k] *= a[k][k];
        for r in 0..k {
            y[r] -= a[r][k] * y[k];
        }
    }
    *b = y;
}

/// z + Σ cᵢ·uᵢ.
#[inline]
fn combine<const K: usize>(z: &Vector, c: [f64; K], u: [&Vector; K]) -> Vector {
    std::array::from_fn(|i| {
        let mut v = z[i];
        for k in 0..K {
            v += c[k] * u[k][i];
        }
        v
    })
}

/// One attempted step of size h from z (`f0` = f(z), `jac` = ∂f/∂z there): the new state, the
/// error estimate and the continuous extension's two vectors, or `None` when `I/(hγ) − J` is
/// singular.
fn step(
    rhs: &mut impl FnMut(&Vector) -> Vector,
    z: &Vector,
    f0: &Vector,
    jac: &Square,
    h: f64,
) -> Option<(Vector, Vector, Vector, Vector)> {
    let d = 1.0 / (h * GAMMA);
    let matrix: Square =
        std::array::from_fn(|r| std::array::from_fn(|c| f64::from(r == c) * d - jac[r][c]));
    let factors = lu(matrix)?;
    let solve = |mut b: Vector| {
        lu_solve(&factors, &mut b);
        b
    };
    let hi = 1.0 / h;
    let u1 = solve(*f0);
    let f = rhs(&combine(z, [A21], [&u1]));
    let u2 = solve(combine(&f, [C21 * hi], [&u1]));
    let f = rhs(&combine(z, [A31, A32], [&u1, &u2]));
    let u3 = solve(combine(&f, [C31 * hi, C32 * hi], [&u1, &u2]));
    let f = rhs(&combine(z, [A41, A42, A43], [&u1, &u2, &u3]));
    let u4 = solve(combine(&f, [C41 * hi, C42 * hi, C43 * hi], [&u1, &u2, &u3]));
    let y5 = combine(z, [A51, A52, A53, A54], [&u1, &u2, &u3, &u4]);
    let f = rhs(&y5);
    let u5 = solve(combine(
        &f,
        [C51 * hi, C52 * hi, C53 * hi, C54 * hi],
        [&u1, &u2, &u3, &u4],
    ));
    // Stiffly accurate: the embedded solution is the sixth stage's argument.
    let y6 = combine(&y5, [1.0], [&u5]);
    let f = rhs(&y6);
    let u6 = solve(combine(
        &f,
        [C61 * hi, C62 * hi, C63 * hi, C64 * hi, C65 * hi],
        [&u1, &u2, &u3, &u4, &u5],
    ));
    let z_new = combine(&y6, [1.0], [&u6]);
    let stages = [&u1, &u2, &u3, &u4, &u5];
    let zero = [0.0; N];
    let k2 = combine(&zero, H2, stages);
    let k3 = combine(&zero, H3, stages);
    Some((z_new, u6, k2, k3))
}

fn failed(time_s: f64, message: impl Into<String>) -> SolveError {
    SolveError::Failed {
        method: Method::Rodas4,
        time_s,
        message: message.into(),
    }
}

pub(super) fn integrate(
    config: &SolverConfig,
    model: &PumpModel,
    x0: &State,
    t0_s: f64,
    t_out_s: &[f64],
    out: &mut Vec<State>,
) -> Result<SolverStats, SolveError> {
    let scale: Vector = std::array::from_fn(typical_scale);
    let mut m = Scaled {
        model,
        scale,
        inverse: scale.map(|s| 1.0 / s),
        rhs_evals: 0,
        jacobian_evals: 0,
    };
    let atol = config.atol_relative_to_scale * TOLERANCE_FACTOR;
    let rtol = config.rtol * TOLERANCE_FACTOR;
    let t_end = *t_out_s.last().expect("caller passes a non-empty slice");
    let mut z: Vector = std::array::from_fn(|i| x0[i] * m.inverse[i]);
    let mut t = t0_s;
    let mut h = FIRST_STEP_S.min(t_end - t0_s);
    let mut stats = SolverStats::default();
    let mut next = 0;
    // Gustafsson's predictive controller: the last accepted step and its error.
    let mut last_accepted: Option<(f64, f64)> = None;
    let mut rejected = false;
    // The Jacobian (and the right-hand side) at (t, z), kept over rejections.
    let mut at_z: Option<(Vector, Square)> = None;
    while next < t_out_s.len() {
        if stats.steps + stats.rejected_steps >= config.max_steps {
            return Err(failed(
                t,
                format!(
                    "the maximum number of steps ({}) was reached",
                    config.max_steps
                ),
            ));
        }
        // The last step lands on the end exactly; one that would leave a sliver stretches.
        let last = t + h >= t_end - 1e-3 * h;
        if last {
            h = t_end - t;
        }
        let (f0, jac) = at_z.get_or_insert_with(|| m.rhs_and_jacobian(&z));
        stats.lu_factorisations += 1;
        let attempt = step(&mut |y| m.rhs(y), &z, f0, jac, h);
        let (error, result) = match attempt {
            Some((z_new, e, k2, k3)) => {
                let mut sum = 0.0;
                for i in 0..N {
                    let sk = atol + rtol * z[i].abs().max(z_new[i].abs());
                    sum += (e[i] / sk).powi(2);
                }
                let error = (sum / N as f64).sqrt();
                (error, Some((z_new, k2, k3)))
            }
            None => (f64::INFINITY, None),
        };
        // NaN (a non-finite stage) counts as a failed step.
        let error = if error.is_nan() { f64::INFINITY } else { error };
        let mut fac = (error.sqrt().sqrt() / SAFETY).clamp(1.0 / GROW_MAX, 1.0 / SHRINK_MAX);
        if let (true, Some((z_new, k2, k3))) = (error <= 1.0, result) {
            stats.steps += 1;
            if let Some((h_acc, err_acc)) = last_accepted {
                let gus = (h_acc / h * (error * error / err_acc).sqrt().sqrt() / SAFETY)
                    .clamp(1.0 / GROW_MAX, 1.0 / SHRINK_MAX);
                fac = fac.max(gus);
            }
            last_accepted = Some((h, error.max(1e-2)));
            let t_new = if last { t_end } else { t + h };
            while next < t_out_s.len() && t_out_s[next] <= t_new {
                let t_o = t_out_s[next];
                let zo = if t_o == t_new {
                    z_new
                } else {
                    let s = (t_o - t) / h;
                    let s1 = 1.0 - s;
                    std::array::from_fn(|i| z[i] * s1 + s * (z_new[i] + s1 * (k2[i] + s * k3[i])))
                };
                out.push(m.unscaled(&zo));
                next += 1;
            }
            z = z_new;
            t = t_new;
            at_z = None;
            let mut h_new = h / fac;
            if rejected {
                h_new = h_new.min(h);
            }
            rejected = false;
            h = h_new;
        } else {
            stats.rejected_steps += 1;
            rejected = true;
            h /= fac;
            if !(h > 1e-14 * t.abs().max(1e-3)) {
                return Err(failed(t, format!("the step size fell to {h:e} s")));
            }
        }
    }
    stats.rhs_evals = m.rhs_evals;
    stats.jacobian_evals = m.jacobian_evals;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The LU solves a pivoting-needing system to rounding.
    #[test]
    fn lu_solves_with_pivoting() {
        let a: Square = std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                if r == c {
                    1e-3 * (r as f64 + 1.0)
                } else {
                    ((r * 7 + c * 3) % 11) as f64 - 5.0
                }
            })
        });
        let x: Vector = std::array::from_fn(|i| i as f64 - 2.5);
        let b: Vector = std::array::from_fn(|r| (0..N).map(|c| a[r][c] * x[c]).sum());
        let f = lu(a).expect("regular");
        let mut y = b;
        lu_solve(&f, &mut y);
        for i in 0..N {
            assert!((y[i] - x[i]).abs() < 1e-12, "{i}: {} vs {}", y[i], x[i]);
        }
        assert!(lu([[0.0; N]; N]).is_none());
    }

    /// A stiff linear test system dz/dt = A·z (eigenvalues −1 … −1000).
    fn linear() -> Square {
        std::array::from_fn(|r| {
            std::array::from_fn(|c| match (r, c) {
                _ if r == c => -(10f64.powf(r as f64 / 2.0)),
                _ if c == r + 1 => 0.5,
                _ => 0.0,
            })
        })
    }

    fn times(a: &Square, y: &Vector) -> Vector {
        std::array::from_fn(|r| (0..N).map(|c| a[r][c] * y[c]).sum())
    }

    /// `n` fixed steps of `h` with [`step`] itself, no error control; the state at each step
    /// end and at each step's middle by the continuous extension.
    fn run(a: &Square, h: f64, n: usize) -> (Vector, Vec<Vector>) {
        let mut z: Vector = [1.0; N];
        let mut middles = Vec::new();
        for _ in 0..n {
            let f0 = times(a, &z);
            let (z_new, _, k2, k3) = step(&mut |y| times(a, y), &z, &f0, a, h).unwrap();
            let (s, s1) = (0.5, 0.5);
            middles.push(std::array::from_fn(|i| {
                z[i] * s1 + s * (z_new[i] + s1 * (k2[i] + s * k3[i]))
            }));
            z = z_new;
        }
        (z, middles)
    }

    fn err(a: &Vector, b: &Vector) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// The step is of order 4 and the continuous extension of order 3 in the non-stiff
    /// components: halving the step cuts the error at t = 1 about 16× and the first step's
    /// middle-point error (local, O(h⁴)) about 16×.
    #[test]
    fn step_and_continuous_output_have_their_orders() {
        let mut a = linear();
        // Only the non-stiff block, where the classical orders show.
        for r in 0..N {
            for c in 0..N {
                if r >= 3 || c >= 3 {
                    a[r][c] = if r == c { -1.0 } else { 0.0 };
                }
            }
        }
        let exact = run(&a, 1e-4, 10_000).0;
        let (e1, e2) = (
            err(&run(&a, 0.1, 10).0, &exact),
            err(&run(&a, 0.05, 20).0, &exact),
        );
        assert!((12.0..24.0).contains(&(e1 / e2)), "global {e1:e} / {e2:e}");
        let mid = |h: f64| {
            let fine = run(&a, h / 2e3, 1000).0;
            err(&run(&a, h, 1).1[0], &fine)
        };
        let (m1, m2) = (mid(0.2), mid(0.1));
        assert!((12.0..24.0).contains(&(m1 / m2)), "middle {m1:e} / {m2:e}");
    }

    /// L-stable: a very stiff decay (hλ = −10⁶) is damped to nothing in one step, and its
    /// error estimate is small (no rejection loop on the settled stiff modes).
    #[test]
    fn stiff_modes_are_damped_in_one_step() {
        let a: Square =
            std::array::from_fn(|r| std::array::from_fn(|c| if r == c { -1e6 } else { 0.0 }));
        let z = [1.0; N];
        let (z_new, e, _, _) = step(&mut |y| times(&a, y), &z, &times(&a, &z), &a, 1.0).unwrap();
        assert!(z_new.iter().all(|v| v.abs() < 1e-5), "{z_new:?}");
        assert!(e.iter().all(|v| v.abs() < 1e-5), "{e:?}");
    }
}
