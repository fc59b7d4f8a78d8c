//! API keys: generation (shown once), SHA-256 hashes, constant-time checks, scopes, rotation.

use super::error::ServiceError;
use super::time::{hex, now_ms, random_hex};
use crate::store::{KeyRow, Store};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::fmt;
use std::sync::RwLock;
use subtle::ConstantTimeEq;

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

/// A key's public description (never its secret).
#[derive(Debug, Clone, PartialEq)]
pub struct KeyInfo {
    /// Key id.
    pub id: String,
    /// Label.
    pub name: String,
    /// Scopes.
    pub scopes: Vec<Scope>,
    /// Creation time, Unix ms.
    pub created_at: i64,
    /// Expiry (after a rotation), Unix ms.
    pub expires_at: Option<i64>,
    /// Revocation time, Unix ms.
    pub revoked_at: Option<i64>,
}

/// A newly created key: the secret text is only ever available here.
#[derive(Debug, Clone)]
pub struct NewKey {
    /// Its description.
    pub info: KeyInfo,
    /// The full key text, `gk_<id>_<secret>`.
    pub secret: String,
}

/// Hex SHA-256 of a key text.
pub fn hash_key(text: &str) -> String {
    hex(&Sha256::digest(text.as_bytes()))
}

/// The id part of a key text `gk_<id>_<secret>`.
fn key_id(text: &str) -> Option<&str> {
    let rest = text.strip_prefix("gk_")?;
    let (id, secret) = rest.split_once('_')?;
    (!id.is_empty() && secret.len() >= 32).then_some(id)
}

fn parse_scopes(text: &str) -> Vec<Scope> {
    text.split_whitespace().filter_map(Scope::parse).collect()
}

fn join_scopes(scopes: &[Scope]) -> String {
    let mut sorted = scopes.to_vec();
    sorted.sort();
    sorted.dedup();
    sorted
        .iter()
        .map(|s| s.as_str())
        .collect::<Vec<_>>()
        .join(" ")
}

fn info(row: &KeyRow) -> KeyInfo {
    KeyInfo {
        id: row.id.clone(),
        name: row.name.clone(),
        scopes: parse_scopes(&row.scopes),
        created_at: row.created_at,
        expires_at: row.expires_at,
        revoked_at: row.revoked_at,
    }
}

/// The keys, cached in memory so checking a request costs one hash and no database call.
#[derive(Debug, Default)]
pub struct KeyRing {
    by_id: RwLock<HashMap<String, KeyRow>>,
}

impl KeyRing {
    /// Loads every key from the store.
    pub async fn load(&self, store: &Store) -> Result<(), ServiceError> {
        let rows = store.keys().await?;
        let mut map = self.by_id.write().unwrap_or_else(|e| e.into_inner());
        map.clear();
        map.extend(rows.into_iter().map(|row| (row.id.clone(), row)));
        Ok(())
    }

    /// Whether any key exists (revoked ones included).
    pub fn is_empty(&self) -> bool {
        self.by_id
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .is_empty()
    }

    /// Checks a presented key text; a key id not in the cache is looked up in the store once (a
    /// key made by the CLI while the server runs).
    pub async fn authenticate(&self, store: &Store, text: &str) -> Result<Principal, ServiceError> {
        let id = key_id(text).ok_or(ServiceError::Unauthenticated)?;
        let cached = self
            .by_id
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .contains_key(id);
        if !cached && let Some(row) = store.key(id).await? {
            self.by_id
                .write()
                .unwrap_or_else(|e| e.into_inner())
                .insert(row.id.clone(), row);
        }
        self.check(id, text)
    }

    fn check(&self, id: &str, text: &str) -> Result<Principal, ServiceError> {
        let presented = hash_key(text);
        let map = self.by_id.read().unwrap_or_else(|e| e.into_inner());
        let row = map.get(id).ok_or(ServiceError::Unauthenticated)?;
        let equal: bool = row.key_hash.as_bytes().ct_eq(presented.as_bytes()).into();
        let now = now_ms();
        let live = row.revoked_at.is_none() && row.expires_at.is_none_or(|at| at > now);
        if !(equal && live) {
            return Err(ServiceError::Unauthenticated);
        }
        Ok(Principal {
            key_id: row.id.clone(),
            scopes: parse_scopes(&row.scopes),
        })
    }

    /// Creates a key with a fresh 256-bit secret.
    pub async fn create(
        &self,
        store: &Store,
        name: &str,
        scopes: &[Scope],
    ) -> Result<NewKey, ServiceError> {
        let secret = format!("gk_{}_{}", random_hex(8), random_hex(32));
        self.insert(store, name, scopes, secret).await
    }

    /// Registers a caller-supplied key text (the bootstrap admin key from the environment).
    pub async fn adopt(
        &self,
        store: &Store,
        name: &str,
        scopes: &[Scope],
        text: &str,
    ) -> Result<KeyInfo, ServiceError> {
        if key_id(text).is_none() {
            return Err(ServiceError::invalid(
                "key",
                "a key must look like gk_<id>_<at least 32 random characters>",
            ));
        }
        Ok(self
            .insert(store, name, scopes, text.to_string())
            .await?
            .info)
    }

    async fn insert(
        &self,
        store: &Store,
        name: &str,
        scopes: &[Scope],
        secret: String,
    ) -> Result<NewKey, ServiceError> {
        if scopes.is_empty() {
            return Err(ServiceError::invalid(
                "scopes",
                "at least one scope is needed",
            ));
        }
        let id = key_id(&secret).unwrap_or_default().to_string();
        let row = KeyRow {
            id: id.clone(),
            name: name.to_string(),
            scopes: join_scopes(scopes),
            key_hash: hash_key(&secret),
            created_at: now_ms(),
            expires_at: None,
            revoked_at: None,
        };
        store.insert_key(&row).await?;
        let info = info(&row);
        self.by_id
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .insert(id, row);
        Ok(NewKey { info, secret })
    }

    /// Every key's description.
    pub fn list(&self) -> Vec<KeyInfo> {
        let map = self.by_id.read().unwrap_or_else(|e| e.into_inner());
        let mut keys: Vec<KeyInfo> = map.values().map(info).collect();
        keys.sort_by(|a, b| (a.created_at, &a.id).cmp(&(b.created_at, &b.id)));
        keys
    }

    /// Revokes a key now.
    pub async fn revoke(&self, store: &Store, id: &str) -> Result<(), ServiceError> {
        let now = now_ms();
        store
            .revoke_key(id, now)
            .await
            .map_err(|e| ServiceError::from_store(e, "key", id))?;
        if let Some(row) = self
            .by_id
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .get_mut(id)
        {
            row.revoked_at = Some(now);
        }
        Ok(())
    }

    /// Rotates a key: a new key with the same name and scopes; the old one keeps working for
    /// `grace_s` seconds so both are valid while clients switch.
    pub async fn rotate(
        &self,
        store: &Store,
        id: &str,
        grace_s: u64,
    ) -> Result<NewKey, ServiceError> {
        let old = self
            .by_id
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .filter(|row| row.revoked_at.is_none())
            .cloned()
            .ok_or_else(|| ServiceError::not_found("key", id))?;
        let fresh = self
            .create(store, &old.name, &parse_scopes(&old.scopes))
            .await?;
        let at = now_ms().saturating_add((grace_s as i64).saturating_mul(1000));
        store.expire_key(id, at).await?;
        if let Some(row) = self
            .by_id
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .get_mut(id)
        {
            row.expires_at = Some(at);
        }
        Ok(fresh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_ids_need_a_long_secret() {
        assert_eq!(
            key_id("gk_ab12_0123456789abcdef0123456789abcdef"),
            Some("ab12")
        );
        assert_eq!(key_id("gk_ab12_short"), None);
        assert_eq!(key_id("Bearer x"), None);
    }

    #[test]
    fn admin_implies_every_scope() {
        let admin = Principal {
            key_id: "a".into(),
            scopes: vec![Scope::Admin],
        };
        assert!(admin.require(Scope::Generate).is_ok());
        let reader = Principal {
            key_id: "r".into(),
            scopes: vec![Scope::Read],
        };
        assert!(reader.require(Scope::Enroll).is_err());
    }
}
