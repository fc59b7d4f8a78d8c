//! Idempotency keys on creating calls, after authentication and per API key: the first request
//! claims the key (under a lease, so a retry after a crash can run again), a retry with the same
//! content replays the stored answer, the same key with other content is refused.
//!
//! Records hold a fingerprint of the request's meaningful content (never its bytes), the status,
//! the `Location` and a JSON answer with secrets removed, and the subject they concern, so an
//! erasure removes them.

use super::Service;
use super::error::ServiceError;
use super::time::{hex, now_ms};
use crate::store::{IdempotencyClaim, NewClaim};
use sha2::{Digest, Sha256};

/// How long records are kept, in milliseconds (24 h).
pub(super) const RETENTION_MS: i64 = 24 * 3600 * 1000;

/// A hash of what a creating request means: its route, path parameters and content, each field
/// length-prefixed so no two different requests hash alike.
#[derive(Debug, Clone)]
pub struct Fingerprint {
    route: &'static str,
    hasher: Sha256,
}

impl Fingerprint {
    /// A fingerprint of a request to `route` (e.g. `POST /v1/subjects`).
    pub fn new(route: &'static str) -> Fingerprint {
        let mut hasher = Sha256::new();
        hasher.update(route.as_bytes());
        Fingerprint { route, hasher }
    }

    /// Adds a named field.
    pub fn field(mut self, name: &str, value: &[u8]) -> Fingerprint {
        for part in [name.as_bytes(), value] {
            self.hasher.update((part.len() as u64).to_le_bytes());
            self.hasher.update(part);
        }
        self
    }

    /// Adds an optional named field (absent and empty differ).
    pub fn optional(self, name: &str, value: Option<&[u8]>) -> Fingerprint {
        match value {
            Some(value) => self.field(name, value).field("present", b"1"),
            None => self.field(name, b"").field("present", b"0"),
        }
    }

    /// The route.
    pub fn route(&self) -> &'static str {
        self.route
    }

    fn finish(self) -> String {
        hex(&self.hasher.finalize())
    }
}

/// A stored answer to replay.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredAnswer {
    /// Status code.
    pub status: u16,
    /// The `Location` header, when the answer had one.
    pub location: Option<String>,
    /// JSON body (secrets removed).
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

fn check_key(key: &str) -> Result<(), ServiceError> {
    if key.is_empty() || key.len() > 200 || !key.bytes().all(|b| b.is_ascii_graphic() || b == b' ')
    {
        return Err(ServiceError::invalid(
            "Idempotency-Key",
            "1 to 200 printable ASCII characters",
        ));
    }
    Ok(())
}

impl Service {
    /// Claims `key` of API key `key_id` for a request; `subject_id` is the subject it concerns
    /// when known beforehand.
    pub async fn idempotency_claim(
        &self,
        key_id: &str,
        key: &str,
        fingerprint: Fingerprint,
        subject_id: Option<&str>,
    ) -> Result<IdempotencyOutcome, ServiceError> {
        check_key(key)?;
        let route = fingerprint.route();
        let fingerprint = fingerprint.finish();
        let now = now_ms();
        let claim = NewClaim {
            key_id,
            idem_key: key,
            route,
            fingerprint: &fingerprint,
            subject_id,
            now,
            lease_until: now + self.config().idempotency_lease_ms,
        };
        match self.store().claim_idempotency(&claim).await? {
            IdempotencyClaim::Claimed => Ok(IdempotencyOutcome::Proceed),
            IdempotencyClaim::Existing(row)
                if row.route != route || row.fingerprint != fingerprint =>
            {
                Err(ServiceError::IdempotencyMismatch)
            }
            IdempotencyClaim::Existing(row) => match (row.status, row.body) {
                (Some(status), Some(body)) => Ok(IdempotencyOutcome::Replay(StoredAnswer {
                    status: u16::try_from(status).unwrap_or(200),
                    location: row.location,
                    body,
                })),
                _ => Err(ServiceError::IdempotencyInFlight),
            },
        }
    }

    /// Stores the answer of a claimed key; `subject_id` is the subject the request concerned.
    pub async fn idempotency_complete(
        &self,
        key_id: &str,
        key: &str,
        subject_id: Option<&str>,
        answer: &StoredAnswer,
    ) -> Result<(), ServiceError> {
        Ok(self
            .store()
            .complete_idempotency(
                key_id,
                key,
                subject_id,
                i64::from(answer.status),
                answer.location.as_deref(),
                &answer.body,
            )
            .await?)
    }

    /// Frees a claimed key whose request did not succeed.
    pub async fn idempotency_release(&self, key_id: &str, key: &str) -> Result<(), ServiceError> {
        Ok(self.store().release_idempotency(key_id, key).await?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fingerprints_separate_fields() {
        let a = Fingerprint::new("r").field("a", b"bc").finish();
        let b = Fingerprint::new("r").field("ab", b"c").finish();
        let c = Fingerprint::new("r").optional("x", None).finish();
        let d = Fingerprint::new("r").optional("x", Some(b"")).finish();
        assert_ne!(a, b);
        assert_ne!(c, d);
        assert_eq!(a, Fingerprint::new("r").field("a", b"bc").finish());
        assert!(check_key("k-1").is_ok() && check_key("").is_err() && check_key("a\nb").is_err());
    }
}
