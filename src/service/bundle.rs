//! Portable bundles: a subject and all its model versions, with a SHA-256 checksum.
//!
//! The bundle is `{format, checksum, payload}` where `payload` is JSON text and `checksum` is
//! `sha256:<hex>` of its UTF-8 bytes, so the check never depends on re-serialisation.

use super::error::ServiceError;
use super::subjects::check_subject_id;
use super::time::{hex, now_ms};
use super::{Principal, Scope, Service};
use crate::model::SubjectModel;
use crate::store::{ModelRow, NewSubject, StoreError};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The bundle format name.
pub const BUNDLE_FORMAT: &str = "gaitkeeper-bundle/1";

/// A bundle as exchanged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Bundle {
    /// Always `gaitkeeper-bundle/1`.
    pub format: String,
    /// `sha256:` and the hex digest of `payload`.
    pub checksum: String,
    /// JSON text of the subject and its model versions.
    pub payload: String,
}

#[derive(Debug, Serialize, Deserialize)]
struct Payload {
    subject: PayloadSubject,
    active_version: Option<i64>,
    models: Vec<PayloadModel>,
}

#[derive(Debug, Serialize, Deserialize)]
struct PayloadSubject {
    id: String,
    display_name: String,
    consent_ref: String,
    retain_until: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
struct PayloadModel {
    version: i64,
    created_at: i64,
    pipeline: String,
    sample_ids: serde_json::Value,
    model: serde_json::Value,
}

fn checksum(payload: &str) -> String {
    format!("sha256:{}", hex(&Sha256::digest(payload.as_bytes())))
}

impl Service {
    /// Exports a subject's models (no samples) as a bundle.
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
        let rows = self.store().models_of(subject_id).await?;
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
            models,
        };
        let text =
            serde_json::to_string(&payload).map_err(|e| ServiceError::Internal(e.to_string()))?;
        self.audit(
            &who.key_id,
            "subject.export",
            Some(subject_id),
            request_id,
            &format!("models={}", payload.models.len()),
        )
        .await;
        Ok(Bundle {
            format: BUNDLE_FORMAT.into(),
            checksum: checksum(&text),
            payload: text,
        })
    }

    /// Imports a bundle as a new subject; its active version joins the registry.
    pub async fn import_bundle(
        &self,
        who: &Principal,
        bundle: &Bundle,
        request_id: Option<&str>,
    ) -> Result<String, ServiceError> {
        who.require(Scope::Enroll)?;
        if bundle.format != BUNDLE_FORMAT {
            return Err(ServiceError::invalid(
                "format",
                format!("expected `{BUNDLE_FORMAT}`"),
            ));
        }
        if checksum(&bundle.payload) != bundle.checksum.to_ascii_lowercase() {
            return Err(ServiceError::invalid(
                "checksum",
                "does not match the payload: the bundle is damaged or was altered",
            ));
        }
        let payload: Payload = serde_json::from_str(&bundle.payload)
            .map_err(|e| ServiceError::invalid("payload", e.to_string()))?;
        let subject = payload.subject;
        check_subject_id(&subject.id)?;
        let mut rows = Vec::with_capacity(payload.models.len());
        let mut active = None;
        for model in payload.models {
            let text = model.model.to_string();
            let mut parsed = SubjectModel::from_json(&text).map_err(|e| {
                ServiceError::invalid("payload", format!("model version {}: {e}", model.version))
            })?;
            parsed.subject = subject.id.clone();
            if Some(model.version) == payload.active_version {
                active = Some((model.version, model.pipeline.clone(), parsed.clone()));
            }
            rows.push(ModelRow {
                subject_id: subject.id.clone(),
                version: model.version,
                created_at: model.created_at,
                pipeline: model.pipeline,
                sample_ids: model.sample_ids.to_string(),
                fit_report_json: serde_json::to_string(&parsed.fit_report).unwrap_or_default(),
                compact: self.compact_bytes(&parsed),
                model_json: text,
            });
        }
        if payload.active_version.is_some() && active.is_none() {
            return Err(ServiceError::invalid(
                "payload",
                "the active version is not among the models",
            ));
        }
        let new = NewSubject {
            id: subject.id.clone(),
            display_name: subject.display_name,
            consent_ref: subject.consent_ref,
            retain_until: subject.retain_until,
            created_at: now_ms(),
        };
        let _writes = self.registry_writes.lock().await;
        match self
            .store()
            .import_subject(&new, &rows, payload.active_version)
            .await
        {
            Err(StoreError::Conflict) => {
                return Err(ServiceError::Conflict(format!(
                    "subject `{}` exists already",
                    new.id
                )));
            }
            other => other?,
        }
        if let Some((version, pipeline, model)) = active {
            self.register(&new.id, version, pipeline, model);
        }
        self.audit(
            &who.key_id,
            "subject.import",
            Some(&new.id),
            request_id,
            &format!("models={}", rows.len()),
        )
        .await;
        Ok(new.id)
    }
}
