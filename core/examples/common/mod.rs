//! What the model-fit examples share: their settings from the environment, and a quick PCA
//! estimator to start the fit from.

#![allow(dead_code)] // each example uses what it needs

use pumpwatch_core::dataset::{Dataset, DatasetConfig, generate};
use pumpwatch_core::estimator::{Estimator, Recipe, TrainConfig, train};
use pumpwatch_core::grid::Signal;
use std::sync::atomic::AtomicBool;

/// The environment variable `name` parsed, else `default`.
pub fn env<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The thesis's setup with `samples` samples, and a clean PCA estimator trained on it: a start
/// for the fit that costs a second, where the start does not matter.
pub fn quick_inner(samples: usize) -> (DatasetConfig, Estimator) {
    let setup = DatasetConfig {
        samples,
        ..DatasetConfig::default()
    };
    let no = AtomicBool::new(false);
    let ds = generate(&setup, &|_| {}, &no).expect("the thesis's training set");
    let inner = train(&ds, &TrainConfig::default(), &|_| {}, &no).expect("a clean estimator");
    (setup, inner)
}

/// The default estimator for three signals as `Recipe::recommended` makes it (3000 samples with
/// the `harsh` nuisance, 3000 of the nominal pump; about 10 s), and its training set.
pub fn default_estimator() -> (Dataset, Estimator) {
    let no = AtomicBool::new(false);
    let recipe = Recipe::recommended(&Signal::ALL);
    let setup = recipe.dataset(3000, DatasetConfig::default().seed);
    let ds = generate(&setup, &|_| {}, &no).expect("the default's training set");
    let est = train(&ds, &recipe.train_config(), &|_| {}, &no).expect("the default estimator");
    (ds, est)
}
