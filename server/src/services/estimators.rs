//! Estimators: storing a trained or imported artifact (its blob and its row). The function is
//! `pipeline`'s, below `jobs`, so that the training and calibration jobs store through it too;
//! this path keeps it where the service's other stores are (the `seed_fleet` example uses it).

pub use crate::pipeline::store_estimator as store;
