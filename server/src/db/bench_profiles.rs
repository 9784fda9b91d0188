//! `bench_profiles` and `bench_profile_versions`: how a bench's exports are read. A profile's
//! row holds what it is filed under (name, site, pump type) and its newest version; every
//! version's content (the profile JSON as the API takes it) is kept, and `step_tests` records
//! the profile and version a test was read with.

use super::{Conn, Db};

/// A profile at its newest version.
#[derive(Debug, Clone)]
pub struct ProfileRow {
    pub id: i64,
    pub version: i64,
    pub archived_at: Option<String>,
    pub created_at: String,
    pub profile_json: String,
    pub updated_at: String,
    pub updated_by: Option<i64>,
}

/// One saved version.
#[derive(Debug, Clone)]
pub struct VersionRow {
    pub version: i64,
    pub profile_json: String,
    pub created_by: Option<i64>,
    pub created_at: String,
}

/// What a profile is filed under (validated by the caller).
#[derive(Debug)]
pub struct Filing<'a> {
    pub name: &'a str,
    pub site: Option<&'a str>,
    pub pump_type_id: Option<i64>,
}

/// A new profile at version 1; `Ok(None)` when the name is taken.
pub async fn insert(db: impl Into<Conn<'_>>, f: &Filing<'_>) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO bench_profiles (name, site, pump_type_id) VALUES ($1, $2, $3)
           ON CONFLICT (name) DO NOTHING RETURNING id AS "id!""#,
        f.name,
        f.site,
        f.pump_type_id
    )
    .fetch_optional(c)
    .await)
}

/// The next version of a profile: its filing changed and its version counted up. Returns the
/// new version, `None` when there is no such profile. A taken name is a unique violation.
pub async fn bump(
    db: impl Into<Conn<'_>>,
    id: i64,
    f: &Filing<'_>,
) -> Result<Option<i64>, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"UPDATE bench_profiles SET name = $2, site = $3, pump_type_id = $4,
               version = version + 1
           WHERE id = $1 RETURNING version AS "version!""#,
        id,
        f.name,
        f.site,
        f.pump_type_id
    )
    .fetch_optional(c)
    .await)
}

/// Save a version's content.
pub async fn insert_version(
    db: impl Into<Conn<'_>>,
    profile_id: i64,
    version: i64,
    profile_json: &str,
    created_by: Option<i64>,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "INSERT INTO bench_profile_versions (profile_id, version, profile_json, created_by)
         VALUES ($1, $2, $3, $4)",
        profile_id,
        version,
        profile_json,
        created_by
    )
    .execute(c)
    .await
    .map(|_| ()))
}

pub async fn find(db: impl Into<Conn<'_>>, id: i64) -> Result<Option<ProfileRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        ProfileRow,
        r#"SELECT p.id AS "id!", p.version AS "version!", p.archived_at,
                  p.created_at AS "created_at!", v.profile_json AS "profile_json!",
                  v.created_at AS "updated_at!", v.created_by AS "updated_by?"
           FROM bench_profiles p
           JOIN bench_profile_versions v ON v.profile_id = p.id AND v.version = p.version
           WHERE p.id = $1"#,
        id
    )
    .fetch_optional(c)
    .await)
}

/// Every profile by name; the archived ones only when asked.
pub async fn list(db: &Db, archived_too: bool) -> Result<Vec<ProfileRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        ProfileRow,
        r#"SELECT p.id AS "id!", p.version AS "version!", p.archived_at,
                  p.created_at AS "created_at!", v.profile_json AS "profile_json!",
                  v.created_at AS "updated_at!", v.created_by AS "updated_by?"
           FROM bench_profiles p
           JOIN bench_profile_versions v ON v.profile_id = p.id AND v.version = p.version
           WHERE $1 OR p.archived_at IS NULL
           ORDER BY p.name"#,
        archived_too
    )
    .fetch_all(c)
    .await)
}

/// A profile's versions, oldest first.
pub async fn versions(db: &Db, id: i64) -> Result<Vec<VersionRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        VersionRow,
        "SELECT version, profile_json, created_by, created_at
         FROM bench_profile_versions WHERE profile_id = $1 ORDER BY version",
        id
    )
    .fetch_all(c)
    .await)
}

/// Archive (`Some(now)`) or restore (`None`) a profile; false when there is none.
pub async fn set_archived(db: &Db, id: i64, at: Option<&str>) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE bench_profiles SET archived_at = $2 WHERE id = $1",
        id,
        at
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

/// Record on a test the profile and version it was read with.
pub async fn record_on_test(
    db: impl Into<Conn<'_>>,
    test_id: i64,
    profile_id: i64,
    version: i64,
) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE step_tests SET profile_id = $2, profile_version = $3 WHERE id = $1",
        test_id,
        profile_id,
        version
    )
    .execute(c)
    .await
    .map(|_| ()))
}

/// The profile a test was read with: its id, the version, and the name (the profile's now).
#[derive(Debug, Clone)]
pub struct UsedRow {
    pub id: i64,
    pub version: i64,
    pub name: String,
}

pub async fn used_by_test(db: &Db, test_id: i64) -> Result<Option<UsedRow>, sqlx::Error> {
    both!(db, |c| query_as!(
        UsedRow,
        r#"SELECT p.id AS "id!", s.profile_version AS "version!", p.name AS "name!"
           FROM step_tests s JOIN bench_profiles p ON p.id = s.profile_id
           WHERE s.id = $1 AND s.profile_version IS NOT NULL"#,
        test_id
    )
    .fetch_optional(c)
    .await)
}
