//! The model-based estimate (issue 13): each step's windows fitted by nonlinear least squares on
//! the 7-state model — the leakage factor and the few nuisance parameters the data identify —
//! started from the PCA estimate of an inner [`Estimator`](crate::estimator::Estimator), with the parameter covariance.
//!
//! The simulated window is made exactly as the training set's ([`crate::dataset`]): the nominal
//! pump with the factors, the nuisance deviations applied in the order of
//! [`crate::dataset::NuisanceRanges::draw`], the step test of [`DatasetConfig::step_test`](crate::dataset::DatasetConfig::step_test) and the
//! grid's alignment rule (`scenario::simulate_onset_aligned`), the first point dropped.
//!
//! The residual of one signal is `(measured − (g·simulated + o)) / σ`, with σ the signal's noise
//! scale and the transducer gain `g` and offset `o` of each channel solved in closed form at every
//! evaluation (a variable projection, ridge-penalised towards 1 and 0 by their prior spreads), so
//! they cost no simulations. The nonlinear parameters carry Gaussian priors (prior residuals
//! `(θ − μ)/σ_θ`), except the leakage factor's, which is flat. Levenberg–Marquardt with
//! forward-difference sensitivities (one simulation per fitted parameter per iteration) and
//! Marquardt's diagonal scaling; the covariance is `s²·(JᵀJ)⁻¹` at the solution, `s²` the
//! reduced χ² of the data residuals (at least 1).
//!
//! Measured (`examples/model_fit_trial.rs`, 50 rig logs per level, seeds 40000–40049, inner PCA
//! on the 3000-sample nuisance set; settings chosen on seeds 10000–10119): RMSE / bias / 90 %
//! coverage none 0.028 / +0.027 / 98 %, typical 0.030 / −0.004 / 88 %, harsh 0.073 / −0.019 /
//! 59 % (its PCA start: 0.044, 0.033, 0.082); 4 of 596 steps fell back to the start. The none
//! bias is the margin prior's (−2 %, the typical spread): the margin after the step is hardly
//! seen, and centring its prior on 0 trades none (0.016) for typical (0.037) on the choosing
//! seeds. About 65 ms per step (45–100 simulations) on one thread.
//!
//! Hand-written over nalgebra rather than the `levenberg-marquardt` crate: that crate (0.15)
//! builds on nalgebra 0.34 where the workspace has 0.35 (a second copy, and its matrices are not
//! ours), and its problem trait asks for residuals and Jacobian separately, where here a
//! Jacobian is the expensive part (p simulations) and its columns are made from the residual
//! already at hand.
//!
//! `config` (the freed parameters, their priors and bounds; built without the solver too, so
//! that an artifact naming a fit loads everywhere) and `fit` (the fit, with the solver).

mod config;
#[cfg(feature = "solver")]
mod fit;

pub use config::{FitParameter, ModelFitConfig, Parameter};
#[cfg(feature = "solver")]
pub use fit::*;
