//! Stiff integration of the pump model behind one small trait, [`StiffSolver`].
//!
//! Two well-kept crates sit behind it, diffsol (BDF — the reference method —, TR-BDF2, the
//! thesis's `ode23tb`, and ESDIRK34) and `differential-equations` (Radau IIA order 5), and one
//! method written for the model, RODAS4 (`solve/rosenbrock.rs`: Hairer's Rosenbrock method on
//! the analytic Jacobian with its continuous output; no crate has a Rosenbrock method with
//! continuous output on fixed-size matrices). Which one is the default was chosen by
//! measurement (`pumpwatch bench simulate --method …`, see `BENCHMARKS.md`): RODAS4, the
//! fastest at the accuracy of the others. All of them are available for cross-checks. The
//! diffsol methods solve their Newton systems with the fixed-size solver of
//! `solve/newton_matrix.rs` (17 % faster per transient than diffsol's own).
//! Without the feature `solver` only the configuration and counter types and the trait remain.

#[cfg(feature = "solver")]
use crate::model::{N_STATES, typical_scale};
use crate::model::{PumpModel, State};
use serde::{Deserialize, Serialize};
#[cfg(feature = "solver")]
use std::cell::Cell;

#[cfg(feature = "solver")]
mod newton_matrix;
#[cfg(feature = "solver")]
mod rosenbrock;

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (error-test failures).
    pub rejected_steps: usize,
    /// Right-hand-side evaluations (the model's `rhs`).
    pub rhs_evals: usize,
    /// Jacobian evaluations.
    pub jacobian_evals: usize,
    /// LU factorisations of the Newton matrix.
    pub lu_factorisations: usize,
    /// Newton iterations.
    pub newton_iterations: usize,
}

impl std::ops::AddAssign for SolverStats {
    fn add_assign(&mut self, o: Self) {
        self.steps += o.steps;
        self.rejected_steps += o.rejected_steps;
        self.rhs_evals += o.rhs_evals;
        self.jacobian_evals += o.jacobian_evals;
        self.lu_factorisations += o.lu_factorisations;
        self.newton_iterations += o.newton_iterations;
    }
}

/// Integration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// The output times are not increasing from the start time.
    #[error(
        "output times must be increasing and not before t0 = {t0} s (bad time {time} s at index {index})"
    )]
    BadOutputTimes { t0: f64, time: f64, index: usize },
    /// The solver gave up (step size too small, too many steps, Newton failures …).
    #[error("{method} failed near t = {time_s:.6} s: {message}")]
    Failed {
        method: Method,
        time_s: f64,
        message: String,
    },
    /// The solution became NaN or infinite.
    #[error("{method}: the solution became non-finite near t = {time_s:.6} s")]
    NonFinite { method: Method, time_s: f64 },
}

/// The integration methods on offer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// diffsol's variable-order BDF (orders 1–5): the reference method (high-accuracy runs).
    Bdf,
    /// diffsol's TR-BDF2 (the method of MATLAB's `ode23tb`, which the thesis used).
    TrBdf2,
    /// diffsol's ESDIRK34.
    Esdirk34,
    /// Radau IIA order 5 from `differential-equations`.
    Radau5,
    /// RODAS4 (Hairer's L-stable Rosenbrock method of order 4, `solve/rosenbrock.rs`), on the
    /// model's analytic Jacobian with its continuous output: the default, the fastest at the
    /// accuracy of the others.
    #[default]
    Rodas4,
}

impl Method {
    /// Every method, for studies and benchmarks.
    pub const ALL: [Method; 5] = [
        Method::Bdf,
        Method::TrBdf2,
        Method::Esdirk34,
        Method::Radau5,
        Method::Rodas4,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Bdf => "bdf",
            Method::TrBdf2 => "tr-bdf2",
            Method::Esdirk34 => "esdirk34",
            Method::Radau5 => "radau5",
            Method::Rodas4 => "rodas4",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                format!(
                    "unknown method `{s}` (expected one of {})",
                    names.join(", ")
                )
            })
    }
}

/// Integrate `dx/dt = f(x)` of a [`PumpModel`] from `x0` at `t0`, writing the state at each
/// output time.
pub trait StiffSolver {
    /// Integrate and push one state per entry of `t_out_s` (increasing, all ≥ `t0_s`) into `out`.
    fn integrate(
        &self,
        model: &PumpModel,
        x0: &State,
        t0_s: f64,
        t_out_s: &[f64],
        out: &mut Vec<State>,
    ) -> Result<SolverStats, SolveError>;
}

/// Solver choice and tolerances: a serialisable value that implements [`StiffSolver`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverConfig {
    /// The method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance per state, as a fraction of the state's typical magnitude
    /// ([`typical_scale`]: 10 µm, 2 cm/s, 1 MPa, 10 mm, 0.2 m/s, 10 MPa, 10 MPa). The default
    /// 1e-5 was chosen by measurement (`pumpwatch bench simulate --rtol … --atol …`): it keeps
    /// the transient within 4e-5 of the step height of a 10⁴× tighter run at the fewest steps.
    pub atol_relative_to_scale: f64,
    /// Step limit per integration.
    pub max_steps: usize,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            method: Method::default(),
            rtol: 1e-6,
            atol_relative_to_scale: 1e-5,
            max_steps: 100_000,
        }
    }
}

impl SolverConfig {
    /// The same configuration with both tolerances scaled by `factor` (e.g. 1e-4 for a reference run).
    pub fn tightened(self, factor: f64) -> Self {
        Self {
            rtol: self.rtol * factor,
            atol_relative_to_scale: self.atol_relative_to_scale * factor,
            ..self
        }
    }

    /// The same configuration with another method.
    pub fn with_method(self, method: Method) -> Self {
        Self { method, ..self }
    }

    #[cfg(feature = "solver")]
    fn atol(&self) -> [f64; N_STATES] {
        std::array::from_fn(|i| self.atol_relative_to_scale * typical_scale(i))
    }
}

#[cfg(feature = "solver")]
impl StiffSolver for SolverConfig {
    fn integrate(
        &self,
        model: &PumpModel,
        x0: &State,
        t0_s: f64,
        t_out_s: &[f64],
        out: &mut Vec<State>,
    ) -> Result<SolverStats, SolveError> {
        let mut last = t0_s;
        for (index, &time) in t_out_s.iter().enumerate() {
            if !(time >= last) {
                return Err(SolveError::BadOutputTimes {
                    t0: t0_s,
                    time,
                    index,
                });
            }
            last = time;
        }
        // Output times at t0 are the initial state itself.
        let n_at_start = t_out_s.iter().take_while(|&&t| t == t0_s).count();
        out.extend(std::iter::repeat_n(*x0, n_at_start));
        let rest = &t_out_s[n_at_start..];
        if rest.is_empty() {
            return Ok(SolverStats::default());
        }
        let start = out.len();
        let stats = match self.method {
            Method::Radau5 => radau::integrate(self, model, x0, t0_s, rest, out),
            Method::Rodas4 => rosenbrock::integrate(self, model, x0, t0_s, rest, out),
            m => diffsol_glue::integrate(m, self, model, x0, t0_s, rest, out),
        }?;
        if let Some(k) = out[start..]
            .iter()
            .position(|x| x.iter().any(|v| !v.is_finite()))
        {
            return Err(SolveError::NonFinite {
                method: self.method,
                time_s: rest[k],
            });
        }
        Ok(stats)
    }
}

#[cfg(feature = "solver")]
fn to_state(x: &[f64]) -> State {
    let mut s = [0.0; N_STATES];
    s.copy_from_slice(x);
    s
}

#[cfg(feature = "solver")]
mod diffsol_glue {
    use super::*;
    use diffsol::{
        NalgebraMat, NalgebraVec, OdeBuilder, OdeEquations, OdeSolverConfig, OdeSolverMethod,
        OdeSolverStopReason, Vector,
    };

    type M = NalgebraMat<f64>;
    type LS = super::newton_matrix::NewtonMatrix;

    pub(super) fn integrate(
        method: Method,
        config: &SolverConfig,
        model: &PumpModel,
        x0: &State,
        t0_s: f64,
        t_out_s: &[f64],
        out: &mut Vec<State>,
    ) -> Result<SolverStats, SolveError> {
        let rhs_calls = Cell::new(0usize);
        let jv_calls = Cell::new(0usize);
        let jacobian_cache =
            std::cell::RefCell::new(([f64::NAN; N_STATES], [[0.0; N_STATES]; N_STATES]));
        let fail = |time_s: f64, e: diffsol::DiffsolError| SolveError::Failed {
            method,
            time_s,
            message: e.to_string(),
        };
        let problem = OdeBuilder::<M>::new()
            .t0(t0_s)
            .rtol(config.rtol)
            .atol(config.atol())
            .rhs_implicit(
                |x: &[f64], _p: &[f64], _t: f64, y: &mut [f64]| {
                    rhs_calls.set(rhs_calls.get() + 1);
                    let mut dx = [0.0; N_STATES];
                    model.rhs(&to_state(x), &mut dx);
                    y.copy_from_slice(&dx);
                },
                |x: &[f64], _p: &[f64], _t: f64, v: &[f64], y: &mut [f64]| {
                    jv_calls.set(jv_calls.get() + 1);
                    // diffsol assembles the Jacobian from N_STATES products at one state:
                    // evaluate the analytic Jacobian once per state, not once per product.
                    let mut cache = jacobian_cache.borrow_mut();
                    let x = to_state(x);
                    if cache.0 != x {
                        model.jacobian(&x, &mut cache.1);
                        cache.0 = x;
                    }
                    for (yi, row) in y.iter_mut().zip(cache.1.iter()) {
                        *yi = row.iter().zip(v).map(|(a, b)| a * b).sum();
                    }
                },
            )
            .init(
                |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(x0),
                N_STATES,
            )
            .build()
            .map_err(|e| fail(t0_s, e))?;
        let t_end = *t_out_s.last().expect("caller passes a non-empty slice");
        // The three diffsol methods are distinct solver types: one call site per type.
        macro_rules! run_method {
            ($solver:expr) => {
                run(
                    $solver.map_err(|e| fail(t0_s, e))?,
                    config,
                    t_end,
                    t_out_s,
                    out,
                )
            };
        }
        let mut stats = match method {
            Method::Bdf => run_method!(problem.bdf::<LS>()),
            Method::TrBdf2 => run_method!(problem.tr_bdf2::<LS>()),
            Method::Esdirk34 => run_method!(problem.esdirk34::<LS>()),
            Method::Radau5 | Method::Rodas4 => {
                unreachable!("not a diffsol method")
            }
        }
        .map_err(|(t, e)| fail(t, e))?;
        stats.rhs_evals = rhs_calls.get();
        // diffsol assembles the dense Jacobian column by column from N_STATES products.
        stats.jacobian_evals = jv_calls.get() / N_STATES;
        Ok(stats)
    }

    fn run<'a, Eqn, S>(
        mut solver: S,
        config: &SolverConfig,
        t_end: f64,
        t_out_s: &[f64],
        out: &mut Vec<State>,
    ) -> Result<SolverStats, (f64, diffsol::DiffsolError)>
    where
        Eqn: OdeEquations<T = f64, V = NalgebraVec<f64>> + 'a,
        S: OdeSolverMethod<'a, Eqn>,
    {
        *solver.config_mut().as_base_mut().maximum_number_timesteps = config.max_steps;
        solver
            .set_stop_time(t_end)
            .map_err(|e| (solver.state().t, e))?;
        let mut y = NalgebraVec::<f64>::zeros(N_STATES, Default::default());
        let mut next = 0;
        loop {
            let reason = solver.step().map_err(|e| (solver.state().t, e))?;
            let t_now = solver.state().t;
            while next < t_out_s.len() && (t_out_s[next] <= t_now) {
                if matches!(reason, OdeSolverStopReason::TstopReached) && t_out_s[next] >= t_now {
                    out.push(std::array::from_fn(|i| solver.state().y.get_index(i)));
                } else {
                    solver
                        .interpolate_inplace(t_out_s[next], &mut y)
                        .map_err(|e| (t_now, e))?;
                    out.push(std::array::from_fn(|i| y.get_index(i)));
                }
                next += 1;
            }
            if next == t_out_s.len() || matches!(reason, OdeSolverStopReason::TstopReached) {
                break;
            }
        }
        let s = solver.get_statistics();
        Ok(SolverStats {
            steps: s.number_of_steps,
            rejected_steps: s.number_of_error_test_failures,
            rhs_evals: 0,
            jacobian_evals: 0,
            lu_factorisations: s.number_of_linear_solver_setups,
            newton_iterations: s.number_of_nonlinear_solver_iterations,
        })
    }
}

#[cfg(feature = "solver")]
mod radau {
    use super::*;
    use differential_equations::prelude::{IVP, ImplicitRungeKutta, Matrix, ODE};

    struct Equations<'m> {
        model: &'m PumpModel,
    }

    impl ODE<f64, [f64; N_STATES]> for Equations<'_> {
        fn diff(&self, _t: f64, y: &[f64; N_STATES], dydt: &mut [f64; N_STATES]) {
            self.model.rhs(y, dydt);
        }

        fn jacobian(&self, _t: f64, y: &[f64; N_STATES], j: &mut Matrix<f64>) {
            let mut jac = [[0.0; N_STATES]; N_STATES];
            self.model.jacobian(y, &mut jac);
            for (r, row) in jac.iter().enumerate() {
                for (c, v) in row.iter().enumerate() {
                    j[(r, c)] = *v;
                }
            }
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
        let eq = Equations { model };
        let t_end = *t_out_s.last().expect("caller passes a non-empty slice");
        let method = ImplicitRungeKutta::radau5()
            .rtol(config.rtol)
            .atol(config.atol())
            .max_steps(config.max_steps);
        let solution = IVP::ode(&eq, t0_s, t_end, *x0)
            .t_eval(t_out_s)
            .method(method)
            .solve()
            .map_err(|e| SolveError::Failed {
                method: Method::Radau5,
                time_s: t0_s,
                message: format!("{e:?}"),
            })?;
        // t_eval may include t0 itself; keep exactly the requested times.
        let mut it = solution.t.iter().zip(solution.y.iter()).peekable();
        for &t in t_out_s {
            while let Some(&(ts, _)) = it.peek() {
                if *ts < t - 1e-12 * t.abs().max(1.0) {
                    it.next();
                } else {
                    break;
                }
            }
            match it.next() {
                Some((_, y)) => out.push(*y),
                None => {
                    return Err(SolveError::Failed {
                        method: Method::Radau5,
                        time_s: t,
                        message: "no output at this time".into(),
                    });
                }
            }
        }
        Ok(SolverStats {
            steps: solution.steps.accepted,
            rejected_steps: solution.steps.rejected,
            rhs_evals: solution.evals.function,
            jacobian_evals: solution.evals.jacobian,
            lu_factorisations: solution.evals.decompositions,
            newton_iterations: solution.evals.newton,
        })
    }
}
