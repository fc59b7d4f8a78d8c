//! The deployment's bundle signing key, shared by every replica through the database.

use super::{Store, StoreError};
use sqlx::Row;

/// A stored signing key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BundleKeyRow {
    /// Public id, named in every signature.
    pub key_id: String,
    /// The HMAC secret.
    pub secret: Vec<u8>,
}

/// The slot of the key this deployment signs with.
const SIGNING_SLOT: &str = "signing";

impl Store {
    /// The stored signing key, when one was made.
    pub async fn signing_key(&self) -> Result<Option<BundleKeyRow>, StoreError> {
        let row = sqlx::query("SELECT key_id, secret FROM bundle_keys WHERE slot = $1")
            .bind(SIGNING_SLOT)
            .fetch_optional(self.pool())
            .await?;
        row.map(|row| {
            Ok(BundleKeyRow {
                key_id: row.try_get("key_id")?,
                secret: row.try_get("secret")?,
            })
        })
        .transpose()
        .map_err(|e: sqlx::Error| StoreError::from(e))
    }

    /// Stores `key` as the signing key unless one exists; returns the key that is stored (the
    /// other one when two replicas start at once).
    pub async fn adopt_signing_key(
        &self,
        key: &BundleKeyRow,
        now: i64,
    ) -> Result<BundleKeyRow, StoreError> {
        let inserted = sqlx::query(
            "INSERT INTO bundle_keys (slot, key_id, secret, created_at) VALUES ($1, $2, $3, $4)",
        )
        .bind(SIGNING_SLOT)
        .bind(&key.key_id)
        .bind(&key.secret)
        .bind(now)
        .execute(self.pool())
        .await;
        match inserted.map_err(StoreError::from) {
            Ok(_) | Err(StoreError::Conflict) => {}
            Err(other) => return Err(other),
        }
        self.signing_key().await?.ok_or(StoreError::NotFound)
    }
}
