//! Portable bundles: a subject, its skeleton and all its model versions, with a SHA-256 checksum
//! and an HMAC signature of this deployment ([`super::signing`]).
//!
//! The bundle is `{format, checksum, signature, payload}` where `payload` is JSON text, `checksum`
//! is `sha256:<hex>` of its UTF-8 bytes and `signature` is `hmac-sha256:<key id>:<hex>` of the
//! format and payload, so neither check depends on re-serialisation.

use super::error::ServiceError;
use super::time::hex;
use super::{Principal, Scope, Service};
use crate::mocap::maybe_decompress;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;

/// The bundle format name.
pub const BUNDLE_FORMAT: &str = "gaitkeeper-bundle/1";

/// A bundle as exchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Bundle {
    /// Always `gaitkeeper-bundle/1`.
    pub format: String,
    /// `sha256:` and the hex digest of `payload`.
    pub checksum: String,
    /// `hmac-sha256:<key id>:<hex>` of the format and payload, by the exporting deployment's
    /// key. Imports accept this deployment's and trusted deployments' signatures; an admin may
    /// import an unsigned or foreign bundle explicitly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signature: Option<String>,
    /// JSON text of the subject, its skeleton and its model versions.
    pub payload: String,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Payload {
    pub(super) subject: PayloadSubject,
    pub(super) active_version: Option<i64>,
    /// The subject's ASF skeleton as text, when one is stored.
    #[serde(default)]
    pub(super) skeleton_asf: Option<String>,
    pub(super) models: Vec<PayloadModel>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PayloadSubject {
    pub(super) id: String,
    pub(super) display_name: String,
    pub(super) consent_ref: String,
    pub(super) retain_until: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PayloadModel {
    pub(super) version: i64,
    pub(super) created_at: i64,
    pub(super) pipeline: String,
    pub(super) sample_ids: serde_json::Value,
    pub(super) model: serde_json::Value,
}

/// `sha256:<hex>` of a payload.
pub(super) fn checksum(payload: &str) -> String {
    format!("sha256:{}", hex(&Sha256::digest(payload.as_bytes())))
}

/// A stored skeleton (plain or gzip) as text, at most `limit` bytes.
fn skeleton_text(bytes: &[u8], limit: u64) -> Result<String, ServiceError> {
    let mut text = String::new();
    maybe_decompress(bytes)
        .and_then(|reader| reader.take(limit).read_to_string(&mut text))
        .map_err(|e| ServiceError::Internal(format!("stored skeleton unreadable: {e}")))?;
    Ok(text)
}

impl Service {
    /// Exports a subject's skeleton and models (no samples) as a signed bundle.
    pub async fn export_subject(
        &self,
        who: &Principal,
        subject_id: &str,
        request_id: Option<&str>,
    ) -> Result<Bundle, ServiceError> {
        who.require(Scope::Read)?;
        let subject = self
            .store()
            .subject(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        let skeleton = self.store().subject_skeleton(subject_id).await?;
        let rows = self.store().models_of(subject_id).await?;
        let limit = self.config().walks.read.max_input_bytes;
        let (text, count) = self
            .cpu
            .run(move || -> Result<(String, usize), ServiceError> {
                let models = rows
                    .into_iter()
                    .map(|row| {
                        Ok(PayloadModel {
                            version: row.version,
                            created_at: row.created_at,
                            pipeline: row.pipeline,
                            sample_ids: serde_json::from_str(&row.sample_ids)
                                .unwrap_or(serde_json::Value::Null),
                            model: serde_json::from_str(&row.model_json)
                                .map_err(|e| ServiceError::Internal(e.to_string()))?,
                        })
                    })
                    .collect::<Result<Vec<_>, ServiceError>>()?;
                let payload = Payload {
                    subject: PayloadSubject {
                        id: subject.id,
                        display_name: subject.display_name,
                        consent_ref: subject.consent_ref,
                        retain_until: subject.retain_until,
                    },
                    active_version: subject.active_version,
                    skeleton_asf: skeleton
                        .map(|bytes| skeleton_text(&bytes, limit))
                        .transpose()?,
                    models,
                };
                let count = payload.models.len();
                serde_json::to_string(&payload)
                    .map(|text| (text, count))
                    .map_err(|e| ServiceError::Internal(e.to_string()))
            })
            .await??;
        self.audit(
            &who.key_id,
            "subject.export",
            Some(subject_id),
            request_id,
            &format!("models={count}"),
        )
        .await;
        Ok(Bundle {
            format: BUNDLE_FORMAT.into(),
            checksum: checksum(&text),
            signature: Some(self.bundle_keys().sign(BUNDLE_FORMAT, &text)),
            payload: text,
        })
    }
}
