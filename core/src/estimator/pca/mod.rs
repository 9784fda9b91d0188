//! The thesis's estimator (Ch. 4): the training config (`config`), a sample's feature row and
//! the design matrix (`design`), cross-validation over k and the fit (`training`), and the
//! trained [`Estimator`] (`model`).

mod config;
mod design;
mod model;
mod training;

pub use config::{Domain, NoiseConfig, PerSignal, Ranking, Target, TrainConfig};
pub use design::{GridSample, design_matrix, features};
pub use model::{Estimator, FORMAT_VERSION};
pub(in crate::estimator) use training::in_parallel;
pub use training::{CvPoint, CvReport, conformal_half_width, evaluate, train};
