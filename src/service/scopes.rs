//! What a key may do ([`Scope`]) and the authenticated caller ([`Principal`]).

use super::error::ServiceError;
use std::fmt;

/// What a key may do.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
    utoipa::ToSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Scope {
    /// Everything, including keys and the audit trail.
    Admin,
    /// Create subjects, upload samples, train, import.
    Enroll,
    /// Identify and verify.
    Identify,
    /// Generate walks.
    Generate,
    /// Read subjects, models, jobs; export.
    Read,
}

impl Scope {
    /// Every scope.
    pub const ALL: [Scope; 5] = [
        Scope::Admin,
        Scope::Enroll,
        Scope::Identify,
        Scope::Generate,
        Scope::Read,
    ];

    /// The lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Scope::Admin => "admin",
            Scope::Enroll => "enroll",
            Scope::Identify => "identify",
            Scope::Generate => "generate",
            Scope::Read => "read",
        }
    }

    /// Parses a lower-case name.
    pub fn parse(text: &str) -> Option<Scope> {
        Scope::ALL.into_iter().find(|s| s.as_str() == text)
    }
}

impl fmt::Display for Scope {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The authenticated caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Principal {
    /// Key id (safe to log and audit).
    pub key_id: String,
    /// Its scopes.
    pub scopes: Vec<Scope>,
}

impl Principal {
    /// Fails unless the key has `scope` (or `admin`).
    pub fn require(&self, scope: Scope) -> Result<(), ServiceError> {
        if self.scopes.contains(&Scope::Admin) || self.scopes.contains(&scope) {
            Ok(())
        } else {
            Err(ServiceError::Forbidden(scope.as_str()))
        }
    }
}
