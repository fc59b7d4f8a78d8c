//! Errors of the service layer: what went wrong in terms of the domain, never of HTTP.

use crate::mocap::ParseError;
use crate::store::StoreError;

/// Why a service call failed.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// A resource does not exist.
    #[error("{what} `{id}` does not exist")]
    NotFound {
        /// `subject`, `job`, `model version`, `key`, `sample`.
        what: &'static str,
        /// Its id.
        id: String,
    },
    /// The resource exists already.
    #[error("{0}")]
    Conflict(String),
    /// A request field is invalid.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field at fault.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An uploaded file does not parse.
    #[error("{part}: {error}")]
    Upload {
        /// The multipart part (`asf`, `amc`).
        part: String,
        /// The positioned parse error.
        error: Box<ParseError>,
    },
    /// The subject holds this walk already (the same motion values).
    #[error("the subject already holds this walk as sample {sample_id}")]
    DuplicateWalk {
        /// The stored sample with the same content.
        sample_id: String,
    },
    /// The walk does not have the channels the model needs.
    #[error("{0}")]
    LayoutMismatch(String),
    /// The walk is unusable (too short, ...), independently of any match.
    #[error("{reason}")]
    QualityGate {
        /// Stable reason code.
        code: &'static str,
        /// Explanation.
        reason: String,
    },
    /// The operation needs something the subject does not have yet (a model, samples, a skeleton).
    #[error("{0}")]
    NotReady(String),
    /// No valid API key was presented.
    #[error("a valid API key is required")]
    Unauthenticated,
    /// The key lacks the scope.
    #[error("this key lacks the `{0}` scope")]
    Forbidden(&'static str),
    /// The key made too many requests.
    #[error("rate limit exceeded")]
    RateLimited {
        /// Seconds until a request will be accepted.
        retry_after_s: u64,
    },
    /// The CPU pool is full.
    #[error("the server is busy")]
    Saturated {
        /// Seconds to wait before retrying.
        retry_after_s: u64,
    },
    /// An Idempotency-Key reused with a different request.
    #[error("Idempotency-Key was used with a different request")]
    IdempotencyMismatch,
    /// An Idempotency-Key whose first request is still running.
    #[error("a request with this Idempotency-Key is still in progress")]
    IdempotencyInFlight,
    /// The request (or what its files decompress to) exceeds a size limit.
    #[error("{0}")]
    PayloadTooLarge(String),
    /// The capability is not available in this build.
    #[error("{0}")]
    Unavailable(String),
    /// A bulk import stopped at one item: the batches before it are stored, nothing of its
    /// batch is.
    #[error("item {item}{}: {source}; the {imported} bundles before its batch were imported, none of its batch",
        subject_id.as_ref().map(|id| format!(" (subject `{id}`)")).unwrap_or_default())]
    ImportStopped {
        /// The failing item's 0-based position in the request.
        item: usize,
        /// Its subject, when the bundle says.
        subject_id: Option<String>,
        /// Bundles stored by earlier batches of the request.
        imported: usize,
        /// Why the item failed.
        source: Box<ServiceError>,
    },
    /// Anything else: logged, not shown.
    #[error("internal error: {0}")]
    Internal(String),
}

impl From<StoreError> for ServiceError {
    fn from(error: StoreError) -> Self {
        match error {
            StoreError::Conflict => ServiceError::Conflict("the resource exists already".into()),
            StoreError::NotFound => ServiceError::NotFound {
                what: "resource",
                id: String::new(),
            },
            other => ServiceError::Internal(other.to_string()),
        }
    }
}

impl ServiceError {
    /// A [`ServiceError::NotFound`].
    pub fn not_found(what: &'static str, id: &str) -> ServiceError {
        ServiceError::NotFound {
            what,
            id: id.to_string(),
        }
    }

    /// A [`ServiceError::Invalid`].
    pub fn invalid(field: &str, reason: impl Into<String>) -> ServiceError {
        ServiceError::Invalid {
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    /// Maps a store "not found" to a named resource.
    pub fn from_store(error: StoreError, what: &'static str, id: &str) -> ServiceError {
        match error {
            StoreError::NotFound => ServiceError::not_found(what, id),
            other => other.into(),
        }
    }
}
