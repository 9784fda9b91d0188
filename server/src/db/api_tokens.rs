//! `api_tokens`: bearer tokens of REST clients, by the SHA-256 of the token.

use serde::Serialize;

use super::{
    Db,
    users::{User, parse_role},
};

/// A token as its owner sees it in the list (never the token itself).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct ApiToken {
    pub id: i64,
    pub name: String,
    pub created_at: String,
    pub last_used_at: Option<String>,
    pub revoked_at: Option<String>,
}

/// The user behind a live token.
#[derive(Debug)]
pub struct TokenUser {
    pub token_id: i64,
    pub last_used_at: Option<String>,
    pub user: User,
}

pub async fn insert(
    db: &Db,
    user_id: i64,
    name: &str,
    token_hash: &str,
) -> Result<ApiToken, sqlx::Error> {
    both!(db, |c| query_as!(
        ApiToken,
        r#"INSERT INTO api_tokens (user_id, name, token_hash) VALUES ($1, $2, $3)
         RETURNING id AS "id!", name, created_at AS "created_at!", last_used_at, revoked_at"#,
        user_id,
        name,
        token_hash
    )
    .fetch_one(c)
    .await)
}

pub async fn list_for_user(db: &Db, user_id: i64) -> Result<Vec<ApiToken>, sqlx::Error> {
    both!(db, |c| query_as!(
        ApiToken,
        "SELECT id, name, created_at, last_used_at, revoked_at FROM api_tokens
         WHERE user_id = $1 ORDER BY id",
        user_id
    )
    .fetch_all(c)
    .await)
}

/// Revoke a user's own token; `Ok(false)` when it is not theirs or does not exist.
pub async fn revoke(db: &Db, user_id: i64, token_id: i64, now: &str) -> Result<bool, sqlx::Error> {
    let affected = both!(db, |c| query!(
        "UPDATE api_tokens SET revoked_at = coalesce(revoked_at, $3)
         WHERE id = $1 AND user_id = $2",
        token_id,
        user_id,
        now
    )
    .execute(c)
    .await?
    .rows_affected());
    Ok(affected == 1)
}

#[derive(Debug)]
struct Row {
    token_id: i64,
    last_used_at: Option<String>,
    user_id: i64,
    username: String,
    role: String,
    created_at: String,
    disabled_at: Option<String>,
}

/// The live (not revoked, account enabled) token with this hash.
pub async fn find_live(db: &Db, token_hash: &str) -> Result<Option<TokenUser>, sqlx::Error> {
    let row = both!(db, |c| query_as!(
        Row,
        r#"SELECT t.id AS "token_id!", t.last_used_at, u.id AS "user_id!", u.username, u.role,
                  u.created_at, u.disabled_at
           FROM api_tokens t JOIN users u ON u.id = t.user_id
           WHERE t.token_hash = $1 AND t.revoked_at IS NULL AND u.disabled_at IS NULL"#,
        token_hash
    )
    .fetch_optional(c)
    .await?);
    row.map(|r| {
        Ok(TokenUser {
            token_id: r.token_id,
            last_used_at: r.last_used_at,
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

pub async fn touch(db: &Db, token_id: i64, now: &str) -> Result<(), sqlx::Error> {
    both!(db, |c| query!(
        "UPDATE api_tokens SET last_used_at = $2 WHERE id = $1",
        token_id,
        now
    )
    .execute(c)
    .await
    .map(drop))
}
