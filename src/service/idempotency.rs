//! Idempotency keys on creating calls: claim, replay, or refuse a reuse with another request.

use super::Service;
use super::error::ServiceError;
use super::time::now_ms;
use crate::store::IdempotencyClaim;

/// A stored answer to replay.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredAnswer {
    /// Status code.
    pub status: u16,
    /// Content type.
    pub content_type: String,
    /// Body.
    pub body: Vec<u8>,
}

/// What to do with a request carrying an Idempotency-Key.
#[derive(Debug, Clone, PartialEq)]
pub enum IdempotencyOutcome {
    /// Run it, then [`Service::idempotency_complete`] or [`Service::idempotency_release`].
    Proceed,
    /// Answer with the stored response.
    Replay(StoredAnswer),
}

/// How long answers are kept, in milliseconds (24 h).
const RETENTION_MS: i64 = 24 * 3600 * 1000;

impl Service {
    /// Claims `key` within `scope` (a hash of the caller's credentials) for `fingerprint`.
    pub async fn idempotency_claim(
        &self,
        scope: &str,
        key: &str,
        fingerprint: &str,
    ) -> Result<IdempotencyOutcome, ServiceError> {
        if key.is_empty() || key.len() > 200 || !key.is_ascii() {
            return Err(ServiceError::invalid(
                "Idempotency-Key",
                "1 to 200 ASCII characters",
            ));
        }
        let now = now_ms();
        self.store().prune_idempotency(now - RETENTION_MS).await?;
        match self
            .store()
            .claim_idempotency(scope, key, fingerprint, now)
            .await?
        {
            IdempotencyClaim::Claimed => Ok(IdempotencyOutcome::Proceed),
            IdempotencyClaim::Existing(row) if row.fingerprint != fingerprint => {
                Err(ServiceError::IdempotencyMismatch)
            }
            IdempotencyClaim::Existing(row) => match (row.status, row.content_type, row.body) {
                (Some(status), Some(content_type), Some(body)) => {
                    Ok(IdempotencyOutcome::Replay(StoredAnswer {
                        status: status as u16,
                        content_type,
                        body,
                    }))
                }
                _ => Err(ServiceError::IdempotencyInFlight),
            },
        }
    }

    /// Stores the answer of a claimed key.
    pub async fn idempotency_complete(
        &self,
        scope: &str,
        key: &str,
        answer: &StoredAnswer,
    ) -> Result<(), ServiceError> {
        Ok(self
            .store()
            .complete_idempotency(
                scope,
                key,
                i64::from(answer.status),
                &answer.content_type,
                &answer.body,
            )
            .await?)
    }

    /// Frees a claimed key whose request did not succeed.
    pub async fn idempotency_release(&self, scope: &str, key: &str) -> Result<(), ServiceError> {
        Ok(self.store().release_idempotency(scope, key).await?)
    }
}
