-- A test's prior distance from its type's model (the model fit's Σ((θ − μ)/σ)² over its
-- nuisance parameters, –), kept when the estimator has a spread calibration: the type's fleet
-- median of it sets the test intervals (core `estimator::spread`). NULL: not measured.
ALTER TABLE assessments ADD COLUMN spread_distance DOUBLE PRECISION;
