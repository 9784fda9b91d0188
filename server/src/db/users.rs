//! `users`: accounts and their password hashes.

use sqlx::{SqliteExecutor, SqlitePool};

use crate::domain::Role;

pub use pumpwatch_wire::auth::User;

/// An account with its hash, for signing in.
#[derive(Debug)]
pub struct Credentials {
    pub user: User,
    pub password_hash: String,
}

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

pub async fn count(pool: &SqlitePool) -> Result<i64, sqlx::Error> {
    sqlx::query_scalar!(r#"SELECT count(*) AS "n!: i64" FROM users"#)
        .fetch_one(pool)
        .await
}

/// Insert an account; `Ok(None)` when the username is taken.
pub async fn insert(
    db: impl SqliteExecutor<'_>,
    username: &str,
    role: Role,
    password_hash: &str,
) -> Result<Option<i64>, sqlx::Error> {
    let role = role.as_str();
    let done = sqlx::query!(
        "INSERT INTO users (username, role, password_hash) VALUES (?1, ?2, ?3)
         ON CONFLICT (username) DO NOTHING",
        username,
        role,
        password_hash
    )
    .execute(db)
    .await?;
    Ok((done.rows_affected() == 1).then(|| done.last_insert_rowid()))
}

pub async fn find(pool: &SqlitePool, id: i64) -> Result<Option<User>, sqlx::Error> {
    let row = sqlx::query_as!(
        Row,
        "SELECT id, username, role, created_at, disabled_at FROM users WHERE id = ?1",
        id
    )
    .fetch_optional(pool)
    .await?;
    row.map(Row::into_user).transpose()
}

pub async fn credentials(
    pool: &SqlitePool,
    username: &str,
) -> Result<Option<Credentials>, sqlx::Error> {
    let row = sqlx::query!(
        "SELECT id, username, role, created_at, disabled_at, password_hash
         FROM users WHERE username = ?1",
        username
    )
    .fetch_optional(pool)
    .await?;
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

pub async fn list(pool: &SqlitePool) -> Result<Vec<User>, sqlx::Error> {
    let rows = sqlx::query_as!(
        Row,
        "SELECT id, username, role, created_at, disabled_at FROM users ORDER BY id"
    )
    .fetch_all(pool)
    .await?;
    rows.into_iter().map(Row::into_user).collect()
}

/// Change what is given; `Ok(false)` when there is no such account.
pub async fn update(
    pool: &SqlitePool,
    id: i64,
    role: Option<Role>,
    password_hash: Option<&str>,
    disabled: Option<bool>,
) -> Result<bool, sqlx::Error> {
    let role = role.map(Role::as_str);
    let now = crate::domain::time::now_text();
    let done = sqlx::query!(
        "UPDATE users SET
            role = coalesce(?2, role),
            password_hash = coalesce(?3, password_hash),
            disabled_at = CASE WHEN ?4 IS NULL THEN disabled_at
                               WHEN ?4 THEN coalesce(disabled_at, ?5) ELSE NULL END
         WHERE id = ?1",
        id,
        role,
        password_hash,
        disabled,
        now
    )
    .execute(pool)
    .await?;
    Ok(done.rows_affected() == 1)
}
