//! `users`: accounts and their password hashes.

use super::{Conn, Db};
use crate::domain::Role;

pub use pumpwatch_wire::auth::User;

/// An account with its hash, for signing in.
#[derive(Debug)]
pub struct Credentials {
    pub user: User,
    pub password_hash: String,
}

#[derive(Debug)]
struct Row {
    id: i64,
    username: String,
    role: String,
    created_at: String,
    disabled_at: Option<String>,
}

impl Row {
    fn into_user(self) -> Result<User, sqlx::Error> {
        Ok(User {
            id: self.id,
            username: self.username,
            role: parse_role(&self.role)?,
            created_at: self.created_at,
            disabled_at: self.disabled_at,
        })
    }
}

/// A stored role the code does not know is a damaged database.
pub fn parse_role(text: &str) -> Result<Role, sqlx::Error> {
    text.parse::<Role>()
        .map_err(|e| sqlx::Error::Decode(e.into()))
}

pub async fn count(db: &Db) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"SELECT count(*) AS "n!: i64" FROM users"#
    )
    .fetch_one(c)
    .await)
}

/// Insert an account; `Ok(None)` when the username is taken (whatever its case).
pub async fn insert(
    db: impl Into<Conn<'_>>,
    username: &str,
    role: Role,
    password_hash: &str,
) -> Result<Option<i64>, sqlx::Error> {
    let role = role.as_str();
    // Dialect: a username is unique whatever its case through SQLite's `COLLATE NOCASE` column
    // but PostgreSQL's index on `lower(username)`, and the conflict target names either.
    on!(
        db,
        |c| lite_query_scalar!(
            r#"INSERT INTO users (username, role, password_hash) VALUES ($1, $2, $3)
               ON CONFLICT (username) DO NOTHING RETURNING id AS "id!""#,
            username,
            role,
            password_hash
        )
        .fetch_optional(c)
        .await,
        |c| pg_query_scalar!(
            r#"INSERT INTO users (username, role, password_hash) VALUES ($1, $2, $3)
               ON CONFLICT ((lower(username))) DO NOTHING RETURNING id AS "id!""#,
            username,
            role,
            password_hash
        )
        .fetch_optional(c)
        .await,
    )
}

pub async fn find(db: &Db, id: i64) -> Result<Option<User>, sqlx::Error> {
    let row = both!(db, |c| query_as!(
        Row,
        "SELECT id, username, role, created_at, disabled_at FROM users WHERE id = $1",
        id
    )
    .fetch_optional(c)
    .await?);
    row.map(Row::into_user).transpose()
}

#[derive(Debug)]
struct CredentialsRow {
    id: i64,
    username: String,
    role: String,
    created_at: String,
    disabled_at: Option<String>,
    password_hash: String,
}

/// The account named `username` (whatever its case) and its hash.
pub async fn credentials(db: &Db, username: &str) -> Result<Option<Credentials>, sqlx::Error> {
    // Dialect: SQLite's `username` compares without case (`COLLATE NOCASE`, its unique index);
    // PostgreSQL's index is on `lower(username)`.
    let row = on!(
        db,
        |c| lite_query_as!(
            CredentialsRow,
            "SELECT id, username, role, created_at, disabled_at, password_hash
             FROM users WHERE username = $1",
            username
        )
        .fetch_optional(c)
        .await?,
        |c| pg_query_as!(
            CredentialsRow,
            "SELECT id, username, role, created_at, disabled_at, password_hash
             FROM users WHERE lower(username) = lower($1)",
            username
        )
        .fetch_optional(c)
        .await?,
    );
    row.map(|r| {
        Ok(Credentials {
            user: Row {
                id: r.id,
                username: r.username,
                role: r.role,
                created_at: r.created_at,
                disabled_at: r.disabled_at,
            }
            .into_user()?,
            password_hash: r.password_hash,
        })
    })
    .transpose()
}

pub async fn list(db: &Db) -> Result<Vec<User>, sqlx::Error> {
    let rows = both!(db, |c| query_as!(
        Row,
        "SELECT id, username, role, created_at, disabled_at FROM users ORDER BY id"
    )
    .fetch_all(c)
    .await?);
    rows.into_iter().map(Row::into_user).collect()
}

/// Change what is given; `Ok(false)` when there is no such account.
pub async fn update(
    db: &Db,
    id: i64,
    role: Option<Role>,
    password_hash: Option<&str>,
    disabled: Option<bool>,
) -> Result<bool, sqlx::Error> {
    let role = role.map(Role::as_str);
    let now = crate::domain::time::now_text();
    let affected = both!(db, |c| query!(
        "UPDATE users SET
            role = coalesce($2, role),
            password_hash = coalesce($3, password_hash),
            disabled_at = CASE WHEN CAST($4 AS BOOLEAN) IS NULL THEN disabled_at
                               WHEN $4 THEN coalesce(disabled_at, $5) ELSE NULL END
         WHERE id = $1",
        id,
        role,
        password_hash,
        disabled,
        now
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}
