//! API tokens: a bearer token is 32 random bytes shown once at creation; only its SHA-256 is
//! stored, so a leaked database does not leak working tokens.

use rand::RngCore;
use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::{Result, now_ms};

/// Prefix of every token, so one is recognisable in logs and secret scanners.
pub const TOKEN_PREFIX: &str = "dfw_";

#[derive(Debug, Clone, PartialEq, Eq, Serialize, sqlx::FromRow, utoipa::ToSchema)]
pub struct ApiToken {
    pub id: i64,
    pub name: String,
    pub created_at: i64,
    pub last_used_at: Option<i64>,
    pub revoked_at: Option<i64>,
}

/// Repository of `api_tokens`.
#[derive(Debug, Clone, Copy)]
pub struct Tokens<'a> {
    pub(crate) db: crate::Db<'a>,
}

/// Lowercase hex SHA-256 of a token, the stored form.
pub fn token_hash(token: &str) -> String {
    hex::encode(Sha256::digest(token.as_bytes()))
}

impl Tokens<'_> {
    /// Creates a token; returns its record and the token itself (the only time it is known).
    pub async fn create(&self, name: &str) -> Result<(ApiToken, String)> {
        let mut bytes = [0u8; 32];
        rand::rng().fill_bytes(&mut bytes);
        let token = format!("{TOKEN_PREFIX}{}", hex::encode(bytes));
        let rec = sqlx::query_as::<_, ApiToken>(
            "INSERT INTO api_tokens (name, token_sha256, created_at) VALUES ($1, $2, $3) \
             RETURNING id, name, created_at, last_used_at, revoked_at",
        )
        .bind(name)
        .bind(token_hash(&token))
        .bind(now_ms())
        .fetch_one(self.db.pool)
        .await?;
        Ok((rec, token))
    }

    /// Marks a token revoked; false when no live token has that id.
    pub async fn revoke(&self, id: i64) -> Result<bool> {
        let r = sqlx::query(
            "UPDATE api_tokens SET revoked_at = $2 WHERE id = $1 AND revoked_at IS NULL",
        )
        .bind(id)
        .bind(now_ms())
        .execute(self.db.pool)
        .await?;
        Ok(r.rows_affected() == 1)
    }

    /// The live token matching `token`, if any.
    pub async fn verify(&self, token: &str) -> Result<Option<ApiToken>> {
        Ok(sqlx::query_as::<_, ApiToken>(
            "SELECT id, name, created_at, last_used_at, revoked_at FROM api_tokens \
             WHERE token_sha256 = $1 AND revoked_at IS NULL",
        )
        .bind(token_hash(token))
        .fetch_optional(self.db.pool)
        .await?)
    }

    pub async fn list(&self) -> Result<Vec<ApiToken>> {
        Ok(sqlx::query_as::<_, ApiToken>(
            "SELECT id, name, created_at, last_used_at, revoked_at FROM api_tokens ORDER BY id",
        )
        .fetch_all(self.db.pool)
        .await?)
    }
}
