-- The narrowest half-width of a test's interval an estimator states, beside the widest in
-- `interval_half_width`: a PCA estimator with local experts gives a tight pump a narrower
-- interval than a worn one. NULL: one width (every estimator stored before this, and every one
-- without experts or calibrated on logs).
ALTER TABLE estimators ADD COLUMN interval_half_width_narrowest DOUBLE PRECISION;
