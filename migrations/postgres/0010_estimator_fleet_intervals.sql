-- The fewest pumps of a type whose tests set an estimator's test intervals, when it has intervals
-- by the fleet (core `estimator::SpreadCalibration::min_pumps`); NULL: it has none.
ALTER TABLE estimators ADD COLUMN spread_min_pumps BIGINT;
