//! PumpWatch's pure computation: the 7-state model of a pressure-compensated load-sensing axial
//! piston pump and its test circuit, its steady states and step tests, and (in later modules) the
//! signal processing and the leakage estimator.
//!
//! No I/O, no async, no globals: bytes and numbers in, typed values or typed errors out. All
//! quantities are SI (pressures gauge, tank at 0 Pa); names carry units where it helps.
//!
//! The default feature `solver` brings the stiff integrators and rayon; without it (the browser
//! build) all the data types and the functions that do not simulate remain.
//!
//! | module | room |
//! |---|---|
//! | [`params`] | parameters and their defaults (`MODEL.md`), validation |
//! | [`model`] | right-hand side, analytic Jacobian, flows |
//! | [`steady`] | equilibria |
//! | [`linear`] | linearisation and poles |
//! | [`operating_point`] | orifice settings for target pressures and flows |
//! | [`solve`] | stiff integrators behind one trait (the integrators: feature `solver`) |
//! | [`scenario`] | the load step test (simulating it: feature `solver`) |
//! | [`features`] | overshoot and rise time |
//! | [`signal`] | Butterworth filters, zero-phase filtering, spectra |
//! | [`log`] | reading DAQ test logs into SI channels |
//! | [`leakage`] | the steady-state leakage fit (Appendix C.1) |
//! | [`oil`] | oil viscosity against temperature (ASTM D341, D2270, ISO 3448), leakage normalisation |
//! | [`grid`] | the estimator's signals and grid |
//! | [`steps`] | load steps in a log: detection, the onset rule, windows |
//! | [`rig`] | the virtual test rig: labelled logs (running it: feature `solver`) |
//! | [`second_rig`] | a second virtual rig written apart from `rig`, for validation only (feature `solver`) |
//! | [`trial`] | scoring the whole path on rig logs; test-level interval calibration (running: feature `solver`) |
//! | [`pca`] | standardisation and principal components |
//! | [`dataset`] | Monte Carlo training sets (generating them: feature `solver`) |
//! | [`analysis`] | sensitivities, linearity, pole movement (sensitivities and linearity: feature `solver`) |
//! | [`assessment`] | a log's filter, spectra, steps, and the test's leakage estimate |
//! | [`estimator`] | PCA + correlation-ranked regression, CV, intervals, the artifact |
//! | [`reproduction`] | the thesis's numbers next to the model's (the step responses: feature `solver`) |
//! | [`fleet`] | one pump's health from its estimates: status, Theil–Sen trend, projected limit times |

pub mod analysis;
pub mod assessment;
pub mod dataset;
pub mod estimator;
pub mod features;
pub mod fleet;
pub mod grid;
pub mod leakage;
pub mod linear;
pub use pumpwatch_log as log;
pub mod model;
pub mod oil;
pub mod operating_point;
pub mod params;
pub mod pca;
pub mod reproduction;
pub mod rig;
pub mod scenario;
#[cfg(feature = "solver")]
pub mod second_rig;
pub mod signal;
pub mod solve;
pub mod steady;
pub mod steps;
pub mod trial;
