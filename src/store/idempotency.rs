//! Idempotency records: the stored answer to a creating call, replayed when the same key comes again.

use super::{Store, StoreError};
use sqlx::Row;

/// A stored answer.
#[derive(Debug, Clone, PartialEq)]
pub struct IdempotencyRow {
    /// Fingerprint of the request (method, path, body hash).
    pub fingerprint: String,
    /// Status code, once the first call finished.
    pub status: Option<i64>,
    /// Content type of the answer.
    pub content_type: Option<String>,
    /// The answer body.
    pub body: Option<Vec<u8>>,
}

/// The outcome of claiming an idempotency key.
#[derive(Debug, Clone, PartialEq)]
pub enum IdempotencyClaim {
    /// The key is new: the caller runs the request and then records the answer.
    Claimed,
    /// The key was used before.
    Existing(IdempotencyRow),
}

impl Store {
    /// Claims `(scope, key)` for a request with `fingerprint`.
    pub async fn claim_idempotency(
        &self,
        scope: &str,
        key: &str,
        fingerprint: &str,
        now: i64,
    ) -> Result<IdempotencyClaim, StoreError> {
        let inserted = sqlx::query(
            "INSERT INTO idempotency (scope, idem_key, fingerprint, created_at) VALUES ($1, $2, $3, $4)",
        )
        .bind(scope)
        .bind(key)
        .bind(fingerprint)
        .bind(now)
        .execute(self.pool())
        .await;
        match inserted.map_err(StoreError::from) {
            Ok(_) => Ok(IdempotencyClaim::Claimed),
            Err(StoreError::Conflict) => {
                let row = sqlx::query(
                    "SELECT fingerprint, status, content_type, body FROM idempotency \
                     WHERE scope = $1 AND idem_key = $2",
                )
                .bind(scope)
                .bind(key)
                .fetch_one(self.pool())
                .await?;
                Ok(IdempotencyClaim::Existing(IdempotencyRow {
                    fingerprint: row.try_get("fingerprint")?,
                    status: row.try_get("status")?,
                    content_type: row.try_get("content_type")?,
                    body: row.try_get("body")?,
                }))
            }
            Err(other) => Err(other),
        }
    }

    /// Records the answer of a claimed key.
    pub async fn complete_idempotency(
        &self,
        scope: &str,
        key: &str,
        status: i64,
        content_type: &str,
        body: &[u8],
    ) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE idempotency SET status = $1, content_type = $2, body = $3 \
             WHERE scope = $4 AND idem_key = $5",
        )
        .bind(status)
        .bind(content_type)
        .bind(body)
        .bind(scope)
        .bind(key)
        .execute(self.pool())
        .await?;
        Ok(())
    }

    /// Forgets a claimed key whose request failed, so the caller may retry.
    pub async fn release_idempotency(&self, scope: &str, key: &str) -> Result<(), StoreError> {
        sqlx::query("DELETE FROM idempotency WHERE scope = $1 AND idem_key = $2")
            .bind(scope)
            .bind(key)
            .execute(self.pool())
            .await?;
        Ok(())
    }

    /// Deletes records older than `before`.
    pub async fn prune_idempotency(&self, before: i64) -> Result<u64, StoreError> {
        let done = sqlx::query("DELETE FROM idempotency WHERE created_at < $1")
            .bind(before)
            .execute(self.pool())
            .await?;
        Ok(done.rows_affected())
    }
}
