//! `simulations`: one row per step-test simulation run through the API.

use super::Db;

/// A run to record: the request as the service understood it (defaults filled in) and the
/// solver statistics of the result, both as JSON text.
#[derive(Debug)]
pub struct NewSimulation<'a> {
    pub request_json: &'a str,
    pub stats_json: &'a str,
}

/// Insert one run and return its id.
pub async fn insert(db: &Db, run: &NewSimulation<'_>) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO simulations (request_json, stats_json) VALUES ($1, $2)
           RETURNING id AS "id!""#,
        run.request_json,
        run.stats_json,
    )
    .fetch_one(c)
    .await)
}
