//! `sessions`: browser sign-ins, by the SHA-256 of the cookie's token. They live in the store, so
//! any process on it answers any request.

use super::{
    Db,
    users::{User, parse_role},
};

/// The user behind a live session, and the session's CSRF token.
#[derive(Debug)]
pub struct SessionUser {
    pub session_id: i64,
    pub csrf_token: String,
    pub user: User,
}

pub async fn insert(
    db: &Db,
    token_hash: &str,
    csrf_token: &str,
    user_id: i64,
    expires_at: &str,
) -> Result<i64, sqlx::Error> {
    both!(db, |c| query_scalar!(
        r#"INSERT INTO sessions (token_hash, csrf_token, user_id, expires_at)
           VALUES ($1, $2, $3, $4) RETURNING id AS "id!""#,
        token_hash,
        csrf_token,
        user_id,
        expires_at
    )
    .fetch_one(c)
    .await)
}

#[derive(Debug)]
struct Row {
    session_id: i64,
    csrf_token: String,
    user_id: i64,
    username: String,
    role: String,
    created_at: String,
    disabled_at: Option<String>,
}

/// The live (unexpired, account enabled) session with this token hash.
pub async fn find_live(
    db: &Db,
    token_hash: &str,
    now: &str,
) -> Result<Option<SessionUser>, sqlx::Error> {
    let row = both!(db, |c| query_as!(
        Row,
        r#"SELECT s.id AS "session_id!", s.csrf_token, u.id AS "user_id!", u.username, u.role,
                  u.created_at, u.disabled_at
           FROM sessions s JOIN users u ON u.id = s.user_id
           WHERE s.token_hash = $1 AND s.expires_at > $2 AND u.disabled_at IS NULL"#,
        token_hash,
        now
    )
    .fetch_optional(c)
    .await?);
    row.map(|r| {
        Ok(SessionUser {
            session_id: r.session_id,
            csrf_token: r.csrf_token,
            user: User {
                id: r.user_id,
                username: r.username,
                role: parse_role(&r.role)?,
                created_at: r.created_at,
                disabled_at: r.disabled_at,
            },
        })
    })
    .transpose()
}

pub async fn delete(db: &Db, session_id: i64) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "DELETE FROM sessions WHERE id = $1",
        session_id
    )
    .execute(c)
    .await
    .map(drop))
}

/// Sign a user out everywhere (after a password change or when disabled).
pub async fn delete_for_user(db: &Db, user_id: i64) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "DELETE FROM sessions WHERE user_id = $1",
        user_id
    )
    .execute(c)
    .await
    .map(drop))
}

/// Forget expired sessions.
pub async fn delete_expired(db: &Db, now: &str) -> Result<u64, sqlx::Error> {
    both!(db, |c| query!(
        "DELETE FROM sessions WHERE expires_at <= $1",
        now
    )
    .execute(c)
    .await
    .map(|d| d.rows_affected()))
}
