-- Which estimator an artifact holds (core `estimator::Method`): the thesis's PCA estimator, the
-- model fit or the plateau baseline (the twin of SQLite's 0008_estimator_method). Every
-- estimator stored before this was a PCA one.
ALTER TABLE estimators ADD COLUMN method TEXT NOT NULL DEFAULT 'pca'
    CHECK (method IN ('pca', 'model_fit', 'plateau'));
