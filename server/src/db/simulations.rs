//! `simulations`: one row per step-test simulation run through the API.

use sqlx::SqlitePool;

/// A run to record: the request as the service understood it (defaults filled in) and the
/// solver statistics of the result, both as JSON text.
#[derive(Debug)]
pub struct NewSimulation<'a> {
    pub request_json: &'a str,
    pub stats_json: &'a str,
}

/// Insert one run and return its id.
pub async fn insert(pool: &SqlitePool, run: &NewSimulation<'_>) -> Result<i64, sqlx::Error> {
    let done = sqlx::query!(
        "INSERT INTO simulations (request_json, stats_json) VALUES (?1, ?2)",
        run.request_json,
        run.stats_json,
    )
    .execute(pool)
    .await?;
    Ok(done.last_insert_rowid())
}
