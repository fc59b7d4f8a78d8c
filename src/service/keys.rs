//! API keys: generation (shown once), SHA-256 hashes, constant-time checks, scopes, rotation.

use super::error::ServiceError;
pub use super::scopes::{Principal, Scope};
use super::time::{hex, now_ms, random_hex};
use crate::store::{KeyRow, Store};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::sync::{Mutex, RwLock};
use std::time::{Duration, Instant};
use subtle::ConstantTimeEq;

/// How long a key id the database does not know is answered from memory.
const UNKNOWN_KEY_TTL: Duration = Duration::from_secs(30);
/// Most unknown key ids remembered.
const MAX_UNKNOWN_KEYS: usize = 10_000;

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

/// Whether a key text is strong enough to register as a bootstrap key: `gk_<id>_<secret>` with
/// a secret of at least 64 hexadecimal digits (256 bits) that is not a trivial pattern.
fn is_strong(text: &str) -> bool {
    let Some(secret) = text
        .strip_prefix("gk_")
        .and_then(|rest| rest.split_once('_'))
        .map(|(_, secret)| secret)
    else {
        return false;
    };
    let distinct = secret
        .to_ascii_lowercase()
        .bytes()
        .collect::<std::collections::BTreeSet<u8>>()
        .len();
    secret.len() >= 64 && secret.bytes().all(|b| b.is_ascii_hexdigit()) && distinct >= 10
}

/// The keys, cached in memory so checking a request costs one hash and no database call; ids the
/// database does not know are remembered for a while, so a flood of made-up keys costs no query.
#[derive(Debug, Default)]
pub struct KeyRing {
    by_id: RwLock<HashMap<String, KeyRow>>,
    unknown: Mutex<HashMap<String, Instant>>,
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

    /// Checks a presented key text. A key id not in the cache (a key made by the CLI or another
    /// replica) is looked up in the store once when `may_look_up`; ids the store did not know
    /// are refused from memory for 30 s (`UNKNOWN_KEY_TTL`).
    pub async fn authenticate(
        &self,
        store: &Store,
        text: &str,
        may_look_up: bool,
    ) -> Result<Principal, ServiceError> {
        let id = key_id(text).ok_or(ServiceError::Unauthenticated)?;
        let cached = self
            .by_id
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .contains_key(id);
        if !cached {
            if self.recently_unknown(id) {
                return Err(ServiceError::Unauthenticated);
            }
            if !may_look_up {
                return Err(ServiceError::RateLimited { retry_after_s: 1 });
            }
            match store.key(id).await? {
                Some(row) => {
                    self.by_id
                        .write()
                        .unwrap_or_else(|e| e.into_inner())
                        .insert(row.id.clone(), row);
                }
                None => {
                    self.remember_unknown(id);
                    return Err(ServiceError::Unauthenticated);
                }
            }
        }
        self.check(id, text)
    }

    fn recently_unknown(&self, id: &str) -> bool {
        let unknown = self.unknown.lock().unwrap_or_else(|e| e.into_inner());
        unknown
            .get(id)
            .is_some_and(|at| at.elapsed() < UNKNOWN_KEY_TTL)
    }

    fn remember_unknown(&self, id: &str) {
        let mut unknown = self.unknown.lock().unwrap_or_else(|e| e.into_inner());
        if unknown.len() >= MAX_UNKNOWN_KEYS {
            unknown.retain(|_, at| at.elapsed() < UNKNOWN_KEY_TTL);
            if unknown.len() >= MAX_UNKNOWN_KEYS {
                unknown.clear();
            }
        }
        unknown.insert(id.to_string(), Instant::now());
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

    /// Registers a caller-supplied key text (the bootstrap admin key from the environment). It
    /// must be as strong as a generated key (`gk_<id>_<64 hex digits>`). Several replicas may
    /// register the same key at once: the one that loses the race finds it stored.
    pub async fn adopt(
        &self,
        store: &Store,
        name: &str,
        scopes: &[Scope],
        text: &str,
    ) -> Result<KeyInfo, ServiceError> {
        if key_id(text).is_none() || !is_strong(text) {
            return Err(ServiceError::invalid(
                "GAITKEEPER_ADMIN_KEY",
                "a key must look like gk_<id>_<64 random hex digits> (256 bits)",
            ));
        }
        match self.insert(store, name, scopes, text.to_string()).await {
            Ok(key) => Ok(key.info),
            Err(ServiceError::Conflict(_)) => {
                let id = key_id(text).unwrap_or_default();
                let row = store
                    .key(id)
                    .await?
                    .ok_or_else(|| ServiceError::Internal("bootstrap key vanished".into()))?;
                let same: bool = row
                    .key_hash
                    .as_bytes()
                    .ct_eq(hash_key(text).as_bytes())
                    .into();
                if !same {
                    return Err(ServiceError::Conflict(format!(
                        "a key with id `{id}` exists with another secret"
                    )));
                }
                let info = info(&row);
                self.by_id
                    .write()
                    .unwrap_or_else(|e| e.into_inner())
                    .insert(row.id.clone(), row);
                Ok(info)
            }
            Err(other) => Err(other),
        }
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

    /// Rotates a live key: a new key with the same name and scopes; the old one keeps working
    /// for `grace_s` seconds so both are valid while clients switch. A rotation never extends
    /// the old key's life: an expiry already set earlier stays, and an expired or revoked key
    /// cannot be rotated.
    pub async fn rotate(
        &self,
        store: &Store,
        id: &str,
        grace_s: u64,
    ) -> Result<NewKey, ServiceError> {
        let now = now_ms();
        let live =
            |row: &KeyRow| row.revoked_at.is_none() && row.expires_at.is_none_or(|at| at > now);
        let old = self
            .by_id
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .filter(|row| live(row))
            .cloned()
            .ok_or_else(|| ServiceError::not_found("live key", id))?;
        let at =
            now.saturating_add((grace_s.min(i64::MAX as u64 / 1000) as i64).saturating_mul(1000));
        store
            .expire_key(id, at, now)
            .await
            .map_err(|e| ServiceError::from_store(e, "live key", id))?;
        let fresh = self
            .create(store, &old.name, &parse_scopes(&old.scopes))
            .await?;
        let stored = store.key(id).await?;
        if let Some(row) = self
            .by_id
            .write()
            .unwrap_or_else(|e| e.into_inner())
            .get_mut(id)
        {
            row.expires_at = stored.and_then(|r| r.expires_at).or(Some(at));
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
    fn bootstrap_keys_must_be_strong() {
        let good = format!("gk_ops_{}", "0123456789abcdef".repeat(4));
        assert!(is_strong(&good));
        assert!(!is_strong(&format!("gk_ops_{}", "0".repeat(64))));
        assert!(!is_strong("gk_ops_0123456789abcdef0123456789abcdef"));
        assert!(!is_strong(&format!("gk_ops_{}", "z".repeat(70))));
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
