-- Which estimator an artifact holds (core `estimator::Method`): the thesis's PCA estimator, the
-- model fit or the plateau baseline. Every estimator stored before this was a PCA one. For a
-- plateau baseline `k` is 0 and `cv_rmse` the RMSE on its training set.
ALTER TABLE estimators ADD COLUMN method TEXT NOT NULL DEFAULT 'pca'
    CHECK (method IN ('pca', 'model_fit', 'plateau'));
