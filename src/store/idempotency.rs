//! Idempotency records: one per (API key, Idempotency-Key), holding the request's fingerprint, a
//! lease while the first request runs, and then its status and answer (never a secret).

use super::{Store, StoreError};
use sqlx::Row;

/// A record as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct IdempotencyRow {
    /// The creating route (`POST /v1/subjects`, ...).
    pub route: String,
    /// Fingerprint of the request's meaningful content.
    pub fingerprint: String,
    /// While the first request runs: when its claim lapses (Unix ms).
    pub lease_until: Option<i64>,
    /// Status code, once the first request finished.
    pub status: Option<i64>,
    /// The `Location` of the answer, when it had one.
    pub location: Option<String>,
    /// The answer body (JSON, secrets removed).
    pub body: Option<Vec<u8>>,
}

/// The outcome of claiming an idempotency key.
#[derive(Debug, Clone, PartialEq)]
pub enum IdempotencyClaim {
    /// The key is new, or its earlier claim lapsed: the caller runs the request.
    Claimed,
    /// The key is held or was used: the record as it stands.
    Existing(IdempotencyRow),
}

/// A new claim.
#[derive(Debug, Clone)]
pub struct NewClaim<'a> {
    /// The API key's id.
    pub key_id: &'a str,
    /// The Idempotency-Key header.
    pub idem_key: &'a str,
    /// The creating route.
    pub route: &'a str,
    /// Fingerprint of the request.
    pub fingerprint: &'a str,
    /// The subject concerned, when known before the request runs.
    pub subject_id: Option<&'a str>,
    /// Now, Unix ms.
    pub now: i64,
    /// When the claim lapses if the request never finishes, Unix ms.
    pub lease_until: i64,
}

impl Store {
    /// Claims a key: inserts a record, or takes over one whose lease lapsed (its request died
    /// with its server) when the fingerprint is the same; otherwise returns the record.
    pub async fn claim_idempotency(
        &self,
        claim: &NewClaim<'_>,
    ) -> Result<IdempotencyClaim, StoreError> {
        let inserted = sqlx::query(
            "INSERT INTO idempotency_records \
             (key_id, idem_key, route, fingerprint, subject_id, created_at, lease_until) \
             VALUES ($1, $2, $3, $4, $5, $6, $7)",
        )
        .bind(claim.key_id)
        .bind(claim.idem_key)
        .bind(claim.route)
        .bind(claim.fingerprint)
        .bind(claim.subject_id)
        .bind(claim.now)
        .bind(claim.lease_until)
        .execute(self.pool())
        .await;
        match inserted.map_err(StoreError::from) {
            Ok(_) => return Ok(IdempotencyClaim::Claimed),
            Err(StoreError::Conflict) => {}
            Err(other) => return Err(other),
        }
        let taken = sqlx::query(
            "UPDATE idempotency_records SET lease_until = $1, created_at = $2 \
             WHERE key_id = $3 AND idem_key = $4 AND route = $5 AND fingerprint = $6 \
             AND status IS NULL AND lease_until < $2",
        )
        .bind(claim.lease_until)
        .bind(claim.now)
        .bind(claim.key_id)
        .bind(claim.idem_key)
        .bind(claim.route)
        .bind(claim.fingerprint)
        .execute(self.pool())
        .await?;
        if taken.rows_affected() == 1 {
            return Ok(IdempotencyClaim::Claimed);
        }
        let row = sqlx::query(
            "SELECT route, fingerprint, lease_until, status, location, body \
             FROM idempotency_records WHERE key_id = $1 AND idem_key = $2",
        )
        .bind(claim.key_id)
        .bind(claim.idem_key)
        .fetch_optional(self.pool())
        .await?;
        let Some(row) = row else {
            // Released meanwhile: the caller may retry at once.
            return Ok(IdempotencyClaim::Existing(IdempotencyRow {
                route: claim.route.to_string(),
                fingerprint: claim.fingerprint.to_string(),
                lease_until: Some(claim.now),
                status: None,
                location: None,
                body: None,
            }));
        };
        Ok(IdempotencyClaim::Existing(IdempotencyRow {
            route: row.try_get("route")?,
            fingerprint: row.try_get("fingerprint")?,
            lease_until: row.try_get("lease_until")?,
            status: row.try_get("status")?,
            location: row.try_get("location")?,
            body: row.try_get("body")?,
        }))
    }

    /// Records the answer of a claimed key (and the subject it concerns, for erasure).
    pub async fn complete_idempotency(
        &self,
        key_id: &str,
        idem_key: &str,
        subject_id: Option<&str>,
        status: i64,
        location: Option<&str>,
        body: &[u8],
    ) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE idempotency_records SET status = $1, location = $2, body = $3, \
             subject_id = COALESCE($4, subject_id), lease_until = NULL \
             WHERE key_id = $5 AND idem_key = $6",
        )
        .bind(status)
        .bind(location)
        .bind(body)
        .bind(subject_id)
        .bind(key_id)
        .bind(idem_key)
        .execute(self.pool())
        .await?;
        Ok(())
    }

    /// Forgets a claimed key whose request failed, so the caller may retry.
    pub async fn release_idempotency(
        &self,
        key_id: &str,
        idem_key: &str,
    ) -> Result<(), StoreError> {
        sqlx::query(
            "DELETE FROM idempotency_records WHERE key_id = $1 AND idem_key = $2 AND status IS NULL",
        )
        .bind(key_id)
        .bind(idem_key)
        .execute(self.pool())
        .await?;
        Ok(())
    }

    /// Deletes records created before `before`.
    pub async fn prune_idempotency(&self, before: i64) -> Result<u64, StoreError> {
        let done = sqlx::query("DELETE FROM idempotency_records WHERE created_at < $1")
            .bind(before)
            .execute(self.pool())
            .await?;
        Ok(done.rows_affected())
    }
}
