//! PumpWatch's pure computation: the 7-state model of a pressure-compensated load-sensing axial
//! piston pump and its test circuit, its steady states and step tests, and (in later modules) the
//! signal processing and the leakage estimator.
//!
//! No I/O, no async, no globals: bytes and numbers in, typed values or typed errors out. All
//! quantities are SI (pressures gauge, tank at 0 Pa); names carry units where it helps.
//!
//! | module | room |
//! |---|---|
//! | [`params`] | parameters and their defaults (`MODEL.md`), validation |
//! | [`model`] | right-hand side, analytic Jacobian, flows |
//! | [`steady`] | equilibria |
//! | [`linear`] | linearisation and poles |
//! | [`operating_point`] | orifice settings for target pressures and flows |
//! | [`solve`] | stiff integrators behind one trait (feature `solver`) |
//! | [`scenario`] | the load step test (feature `solver`) |
//! | [`features`] | overshoot and rise time |
//! | [`signal`] | Butterworth filters, zero-phase filtering, spectra |
//! | [`log`] | reading DAQ test logs into SI channels |
//! | [`leakage`] | the steady-state leakage fit (Appendix C.1) |
//! | [`grid`] | the estimator's signals and grid |
//! | [`steps`] | load steps in a log: detection, the onset rule, windows |
//! | [`rig`] | the virtual test rig: labelled logs (feature `solver`) |
//! | [`trial`] | scoring the whole path on rig logs; test-level interval calibration (feature `solver`) |
//! | [`pca`] | standardisation and principal components |
//! | [`dataset`] | Monte Carlo training sets (feature `solver`) |
//! | [`analysis`] | sensitivities, linearity, pole movement (feature `solver`) |
//! | [`assessment`] | a log's filter, spectra, steps, and the test's leakage estimate (feature `solver`) |
//! | [`estimator`] | PCA + correlation-ranked regression, CV, intervals, the artifact |
//! | [`reproduction`] | the thesis's numbers next to the model's (feature `solver`) |
//! | [`fleet`] | one pump's health from its estimates: status, Theil–Sen trend, projected limit times |

#[cfg(feature = "solver")]
pub mod analysis;
#[cfg(feature = "solver")]
pub mod assessment;
#[cfg(feature = "solver")]
pub mod dataset;
#[cfg(feature = "solver")]
pub mod estimator;
pub mod features;
pub mod fleet;
pub mod grid;
pub mod leakage;
pub mod linear;
pub mod log;
pub mod model;
pub mod operating_point;
pub mod params;
pub mod pca;
#[cfg(feature = "solver")]
pub mod reproduction;
#[cfg(feature = "solver")]
pub mod rig;
#[cfg(feature = "solver")]
pub mod scenario;
pub mod signal;
#[cfg(feature = "solver")]
pub mod solve;
pub mod steady;
pub mod steps;
#[cfg(feature = "solver")]
pub mod trial;
