//! Bundle signatures: HMAC-SHA256 (RFC 2104) of a bundle's format and payload under a key held by
//! the server. Exports are signed with this deployment's key; imports accept that key and the
//! keys of deployments the operator trusts, so a bundle edited by a client (even with a
//! recomputed checksum) is refused.

use super::error::ServiceError;
use super::time::{hex, random_hex};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

/// How a signature starts: `hmac-sha256:<key id>:<hex>`.
const SCHEME: &str = "hmac-sha256";
/// SHA-256's block size.
const BLOCK: usize = 64;

/// HMAC-SHA256 of `message` under `key`.
pub fn hmac_sha256(key: &[u8], message: &[u8]) -> [u8; 32] {
    let mut block = [0u8; BLOCK];
    if key.len() > BLOCK {
        block[..32].copy_from_slice(&Sha256::digest(key));
    } else {
        block[..key.len()].copy_from_slice(key);
    }
    let pad = |byte: u8| block.map(|b| b ^ byte);
    let inner = Sha256::new()
        .chain_update(pad(0x36))
        .chain_update(message)
        .finalize();
    Sha256::new()
        .chain_update(pad(0x5c))
        .chain_update(inner)
        .finalize()
        .into()
}

/// One named HMAC key.
#[derive(Clone)]
pub struct BundleKey {
    /// Public id, named in signatures.
    pub id: String,
    secret: Vec<u8>,
}

impl std::fmt::Debug for BundleKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BundleKey")
            .field("id", &self.id)
            .finish_non_exhaustive()
    }
}

fn parse_hex(text: &str) -> Option<Vec<u8>> {
    if !text.len().is_multiple_of(2) {
        return None;
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(text.get(i..i + 2)?, 16).ok())
        .collect()
}

fn check_id(id: &str) -> bool {
    (1..=64).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
}

impl BundleKey {
    /// A key from its id and secret bytes (at least 32).
    pub fn new(id: &str, secret: Vec<u8>) -> Result<BundleKey, ServiceError> {
        if !check_id(id) || secret.len() < 32 {
            return Err(ServiceError::invalid(
                "bundle key",
                "an id of 1 to 64 characters from A-Z a-z 0-9 . _ - and at least 32 secret bytes",
            ));
        }
        Ok(BundleKey {
            id: id.to_string(),
            secret,
        })
    }

    /// A fresh key with a random id and 256 random bits.
    pub fn generate() -> BundleKey {
        BundleKey {
            id: format!("bk-{}", random_hex(6)),
            secret: parse_hex(&random_hex(32)).unwrap_or_default(),
        }
    }

    /// Parses `<id>:<hex secret>` (as `GAITKEEPER_BUNDLE_KEY` and the trusted list hold it).
    pub fn parse(text: &str) -> Result<BundleKey, ServiceError> {
        let (id, secret) = text.trim().split_once(':').ok_or_else(|| {
            ServiceError::invalid("bundle key", "expected <id>:<64 or more hex characters>")
        })?;
        let secret = parse_hex(secret)
            .ok_or_else(|| ServiceError::invalid("bundle key", "the secret must be hexadecimal"))?;
        BundleKey::new(id, secret)
    }

    /// `<id>:<hex secret>`, the form [`BundleKey::parse`] reads.
    pub fn to_text(&self) -> String {
        format!("{}:{}", self.id, hex(&self.secret))
    }

    /// The secret bytes.
    pub fn secret(&self) -> &[u8] {
        &self.secret
    }

    fn mac(&self, format: &str, payload: &str) -> [u8; 32] {
        let mut message = Vec::with_capacity(format.len() + 1 + payload.len());
        message.extend_from_slice(format.as_bytes());
        message.push(b'\n');
        message.extend_from_slice(payload.as_bytes());
        hmac_sha256(&self.secret, &message)
    }

    /// The signature of a bundle's format and payload.
    pub fn sign(&self, format: &str, payload: &str) -> String {
        format!("{SCHEME}:{}:{}", self.id, hex(&self.mac(format, payload)))
    }
}

/// Who signed a bundle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Signer {
    /// This deployment.
    Local,
    /// A deployment the operator trusts (its key id).
    Trusted(String),
}

/// The keys of this deployment: one to sign with, others trusted for imports.
#[derive(Debug, Clone)]
pub struct BundleKeys {
    signing: BundleKey,
    trusted: Vec<BundleKey>,
}

impl BundleKeys {
    /// Signs with `signing`; accepts it and `trusted`.
    pub fn new(signing: BundleKey, trusted: Vec<BundleKey>) -> BundleKeys {
        BundleKeys { signing, trusted }
    }

    /// The key exports are signed with.
    pub fn signing(&self) -> &BundleKey {
        &self.signing
    }

    /// Signs a bundle's format and payload.
    pub fn sign(&self, format: &str, payload: &str) -> String {
        self.signing.sign(format, payload)
    }

    /// Who signed a bundle, or why the signature is not one this deployment accepts.
    pub fn verify(&self, format: &str, payload: &str, signature: &str) -> Result<Signer, String> {
        let mut parts = signature.splitn(3, ':');
        let (Some(SCHEME), Some(id), Some(mac)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(format!("expected `{SCHEME}:<key id>:<hex>`"));
        };
        let (key, signer) = if id == self.signing.id {
            (&self.signing, Signer::Local)
        } else if let Some(key) = self.trusted.iter().find(|k| k.id == id) {
            (key, Signer::Trusted(id.to_string()))
        } else {
            return Err(format!(
                "signed with key `{id}`, which this deployment does not trust"
            ));
        };
        let presented = parse_hex(mac).unwrap_or_default();
        let expected = key.mac(format, payload);
        if presented.len() == expected.len() && bool::from(presented.ct_eq(&expected)) {
            Ok(signer)
        } else {
            Err("the signature does not match the bundle: it was altered".into())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hmac_matches_rfc_4231() {
        // Test cases 1, 2 and 6 (a key longer than the block).
        let case1 = hmac_sha256(&[0x0b; 20], b"Hi There");
        assert_eq!(
            hex(&case1),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7"
        );
        let case2 = hmac_sha256(b"Jefe", b"what do ya want for nothing?");
        assert_eq!(
            hex(&case2),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
        let case6 = hmac_sha256(
            &[0xaa; 131],
            b"Test Using Larger Than Block-Size Key - Hash Key First",
        );
        assert_eq!(
            hex(&case6),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54"
        );
    }

    #[test]
    fn signatures_name_their_key_and_refuse_changes() {
        let local = BundleKey::generate();
        let other = BundleKey::generate();
        let keys = BundleKeys::new(local.clone(), vec![other.clone()]);
        let signed = keys.sign("f", "payload");
        assert_eq!(keys.verify("f", "payload", &signed), Ok(Signer::Local));
        assert!(keys.verify("f", "payload!", &signed).is_err());
        assert!(keys.verify("g", "payload", &signed).is_err());
        let foreign = other.sign("f", "payload");
        assert_eq!(
            keys.verify("f", "payload", &foreign),
            Ok(Signer::Trusted(other.id.clone()))
        );
        let stranger = BundleKey::generate().sign("f", "payload");
        assert!(keys.verify("f", "payload", &stranger).is_err());
        assert!(keys.verify("f", "payload", "sha256:abc").is_err());
        let parsed = BundleKey::parse(&local.to_text()).expect("round trip");
        assert_eq!(parsed.sign("f", "p"), local.sign("f", "p"));
        assert!(BundleKey::parse("id:abcd").is_err(), "too short a secret");
    }
}
