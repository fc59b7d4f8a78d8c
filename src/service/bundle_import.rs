//! Importing a bundle: the signature first, then every check that creating the subject, uploading
//! its skeleton and training its models would have applied, all before anything is stored.

use super::bundle::{BUNDLE_FORMAT, Bundle, Payload, checksum};
use super::error::ServiceError;
use super::subjects::check_subject;
use super::time::now_ms;
use super::{BundleKeys, CreateSubject, Principal, Scope, Service, Signer, walks};
use crate::features::FeatureLayout;
use crate::model::SubjectModel;
use crate::recognition::{CompactModel, Layouts};
use crate::store::{ImportedSubject, ModelRow, NewSubject, StoreError};
use std::collections::HashSet;

/// Most model versions a bundle may carry.
const MAX_VERSIONS: usize = 100;
/// Highest model version number.
const MAX_VERSION: i64 = 1_000_000;
/// Earliest creation time a model version may have (2000-01-01, Unix ms).
const EARLIEST_MS: i64 = 946_684_800_000;
/// How far in the future a creation time may lie (clock skew between deployments), ms.
const CLOCK_SKEW_MS: i64 = 24 * 3600 * 1000;
/// Longest pipeline identifier.
const MAX_PIPELINE_CHARS: usize = 500;
/// Most sample ids a model version may name.
const MAX_SAMPLE_IDS: usize = 10_000;

/// How an import was trusted, for the audit trail.
pub(super) fn trust_label(signer: &Result<Signer, String>) -> String {
    match signer {
        Ok(Signer::Local) => "signed".into(),
        Ok(Signer::Trusted(id)) => format!("trusted:{id}"),
        Err(_) => "unsigned, allowed by an admin".into(),
    }
}

/// A bundle checked and turned into rows.
pub(super) struct Checked {
    pub(super) imported: ImportedSubject,
    /// The active version, its pipeline and model (for the registry).
    pub(super) active: Option<(i64, String, SubjectModel)>,
    /// How the bundle was trusted.
    pub(super) signer: Result<Signer, String>,
}

fn check_version(model: &super::bundle::PayloadModel, now: i64) -> Result<(), ServiceError> {
    let field = |name: &str| format!("payload.models[version {}].{name}", model.version);
    if !(1..=MAX_VERSION).contains(&model.version) {
        return Err(ServiceError::invalid(
            "payload.models.version",
            format!("{} is not a version from 1 to {MAX_VERSION}", model.version),
        ));
    }
    if !(EARLIEST_MS..=now + CLOCK_SKEW_MS).contains(&model.created_at) {
        return Err(ServiceError::invalid(
            &field("created_at"),
            "must be a time between 2000-01-01 and now",
        ));
    }
    if model.pipeline.is_empty()
        || model.pipeline.chars().count() > MAX_PIPELINE_CHARS
        || model.pipeline.chars().any(char::is_control)
    {
        return Err(ServiceError::invalid(
            &field("pipeline"),
            format!("1 to {MAX_PIPELINE_CHARS} printable characters"),
        ));
    }
    let ids_ok = model.sample_ids.as_array().is_some_and(|ids| {
        ids.len() <= MAX_SAMPLE_IDS
            && ids.iter().all(|id| {
                id.as_str().is_some_and(|s| {
                    (1..=64).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_alphanumeric())
                })
            })
    });
    if !ids_ok {
        return Err(ServiceError::invalid(
            &field("sample_ids"),
            format!("an array of at most {MAX_SAMPLE_IDS} sample ids"),
        ));
    }
    Ok(())
}

/// Checks a bundle in full: format, checksum and signature, then its payload (CPU work: run it
/// on the pool). The signature must be this deployment's or a trusted one's unless
/// `allow_unsigned` (the caller checked that it is an admin's).
pub(super) fn check_bundle(
    bundle: &Bundle,
    allow_unsigned: bool,
    keys: &BundleKeys,
    limits: &walks::WalkLimits,
    layouts: &Layouts,
) -> Result<Checked, ServiceError> {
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
    let signer = match &bundle.signature {
        Some(signature) => keys.verify(&bundle.format, &bundle.payload, signature),
        None => Err("the bundle is not signed".to_string()),
    };
    if let Err(reason) = &signer
        && !allow_unsigned
    {
        return Err(ServiceError::invalid(
            "signature",
            format!(
                "{reason}; only bundles signed by this deployment or one it trusts are \
                 imported (an admin may pass allow_unsigned=true)"
            ),
        ));
    }
    let (imported, active) = check_payload(&bundle.payload, limits, layouts)?;
    Ok(Checked {
        imported,
        active,
        signer,
    })
}

/// The active version of a bundle, its pipeline and model.
type Active = Option<(i64, String, SubjectModel)>;

/// Parses and checks a bundle's payload.
fn check_payload(
    text: &str,
    limits: &walks::WalkLimits,
    layouts: &Layouts,
) -> Result<(ImportedSubject, Active), ServiceError> {
    let payload: Payload =
        serde_json::from_str(text).map_err(|e| ServiceError::invalid("payload", e.to_string()))?;
    let subject = payload.subject;
    let request = CreateSubject {
        id: subject.id,
        display_name: subject.display_name,
        consent_ref: subject.consent_ref,
        retain_until: subject.retain_until,
    };
    check_subject(&request)?;
    let skeleton_layout = match &payload.skeleton_asf {
        Some(asf) => {
            let skeleton =
                walks::read_skeleton(asf.as_bytes(), limits, &mut walks::Budget::new(limits))?;
            Some(FeatureLayout::joint_angles(&skeleton))
        }
        None => None,
    };
    if payload.models.len() > MAX_VERSIONS {
        return Err(ServiceError::invalid(
            "payload.models",
            format!("at most {MAX_VERSIONS} model versions"),
        ));
    }
    let now = now_ms();
    let mut versions = HashSet::new();
    let mut rows = Vec::with_capacity(payload.models.len());
    let mut active = None;
    for model in payload.models {
        check_version(&model, now)?;
        if !versions.insert(model.version) {
            return Err(ServiceError::invalid(
                "payload.models",
                format!("version {} appears twice", model.version),
            ));
        }
        let text = model.model.to_string();
        let mut parsed = SubjectModel::from_json(&text).map_err(|e| {
            ServiceError::invalid("payload", format!("model version {}: {e}", model.version))
        })?;
        if let Some(layout) = &skeleton_layout
            && *layout != parsed.layout
        {
            let (missing, extra) = parsed.layout.difference(layout);
            return Err(ServiceError::LayoutMismatch(format!(
                "model version {}: {} (compared with the bundle's skeleton)",
                model.version,
                crate::features::FeatureError::LayoutMismatch { missing, extra }
            )));
        }
        parsed.rename(&request.id);
        if Some(model.version) == payload.active_version {
            active = Some((model.version, model.pipeline.clone(), parsed.clone()));
        }
        rows.push(ModelRow {
            subject_id: request.id.clone(),
            version: model.version,
            created_at: model.created_at,
            pipeline: model.pipeline,
            sample_ids: model.sample_ids.to_string(),
            fit_report_json: serde_json::to_string(&parsed.fit_report).unwrap_or_default(),
            compact: CompactModel::of_model(&parsed, layouts).map(|compact| compact.to_bytes()),
            // The model as this build reads it (validated), not the bundle's text.
            model_json: serde_json::to_string(&parsed)
                .map_err(|e| ServiceError::Internal(e.to_string()))?,
        });
    }
    if payload.active_version.is_some() && active.is_none() {
        return Err(ServiceError::invalid(
            "payload.active_version",
            "the active version is not among the models",
        ));
    }
    let imported = ImportedSubject {
        subject: NewSubject {
            id: request.id,
            display_name: request.display_name,
            consent_ref: request.consent_ref,
            retain_until: request.retain_until,
            created_at: now,
        },
        skeleton_asf: payload.skeleton_asf.map(String::into_bytes),
        models: rows,
        active_version: payload.active_version,
    };
    Ok((imported, active))
}

impl Service {
    /// Imports a bundle as a new subject; its active version joins the registry. The bundle must
    /// be signed by this deployment or one it trusts, unless `allow_unsigned` (admin keys only).
    pub async fn import_bundle(
        &self,
        who: &Principal,
        bundle: Bundle,
        allow_unsigned: bool,
        request_id: Option<&str>,
    ) -> Result<String, ServiceError> {
        who.require(Scope::Enroll)?;
        if allow_unsigned {
            who.require(Scope::Admin)?;
        }
        let limits = self.config().walks.clone();
        let layouts = std::sync::Arc::clone(self.registry().layouts());
        let keys = self.bundle_keys().clone();
        let checked = self
            .cpu
            .run(move || check_bundle(&bundle, allow_unsigned, &keys, &limits, &layouts))
            .await??;
        let _writes = self.registry_writes.lock().await;
        match self.store().import_subject(&checked.imported).await {
            Err(StoreError::Conflict) => {
                return Err(ServiceError::Conflict(format!(
                    "subject `{}` exists already",
                    checked.imported.subject.id
                )));
            }
            other => other?,
        }
        let id = checked.imported.subject.id;
        if let Some((version, pipeline, model)) = checked.active {
            self.register(&id, version, pipeline, model);
        }
        self.audit(
            &who.key_id,
            "subject.import",
            Some(&id),
            request_id,
            &format!(
                "models={} {}",
                checked.imported.models.len(),
                trust_label(&checked.signer)
            ),
        )
        .await;
        Ok(id)
    }
}
