//! A subject's model versions (list, fetch, activate) and its skeleton set on its own.

use super::error::ServiceError;
use super::walks;
use super::{Principal, Scope, Service};
use crate::features::FeatureLayout;
use crate::store::{ModelRow, SubjectRow};

/// What [`same_layout`] compares an ASF with.
pub(super) const STORED_SKELETON: &str = "the subject's stored skeleton";
/// What [`same_layout`] compares a BVH rig with.
pub(super) const STORED_RIG: &str = "the rig of the subject's stored walks";

/// Fails unless two skeletons have the same joint-angle channels; `stored_is` names the first.
pub(super) fn same_layout(
    stored: &crate::mocap::Skeleton,
    new: &crate::mocap::Skeleton,
    stored_is: &str,
) -> Result<(), ServiceError> {
    let (old, new) = (
        FeatureLayout::joint_angles(stored),
        FeatureLayout::joint_angles(new),
    );
    if old != new {
        let (missing, extra) = old.difference(&new);
        return Err(ServiceError::LayoutMismatch(
            crate::features::FeatureError::LayoutMismatch { missing, extra }.to_string()
                + &format!(" (compared with {stored_is})"),
        ));
    }
    Ok(())
}

impl Service {
    /// Every model version of a subject.
    pub async fn models(
        &self,
        who: &Principal,
        subject_id: &str,
    ) -> Result<(SubjectRow, Vec<ModelRow>), ServiceError> {
        let subject = self.subject(who, subject_id).await?;
        Ok((subject, self.store().models_of(subject_id).await?))
    }

    /// One model version.
    pub async fn model(
        &self,
        who: &Principal,
        subject_id: &str,
        version: i64,
    ) -> Result<(SubjectRow, ModelRow), ServiceError> {
        let subject = self.subject(who, subject_id).await?;
        let row = self
            .store()
            .model(subject_id, version)
            .await
            .map_err(|e| ServiceError::from_store(e, "model version", &version.to_string()))?;
        Ok((subject, row))
    }

    /// Makes an older (or newer) version the active one; answers the subject and the version.
    pub async fn activate_model(
        &self,
        who: &Principal,
        subject_id: &str,
        version: i64,
        request_id: Option<&str>,
    ) -> Result<(SubjectRow, ModelRow), ServiceError> {
        who.require(Scope::Enroll)?;
        let _writes = self.registry_writes.lock().await;
        let row = self
            .store()
            .model(subject_id, version)
            .await
            .map_err(|e| ServiceError::from_store(e, "model version", &version.to_string()))?;
        let json = row.model_json.clone();
        let mut model = self
            .cpu
            .run(move || crate::model::SubjectModel::from_json(&json))
            .await?
            .map_err(|e| {
                ServiceError::NotReady(format!("model version {version} cannot be used: {e}"))
            })?;
        model.rename(subject_id);
        let compact = self.compact_bytes(&model);
        self.store()
            .activate_model(subject_id, version, compact.as_deref())
            .await?;
        self.register(subject_id, version, row.pipeline.clone(), model);
        self.audit(
            &who.key_id,
            "model.activate",
            Some(subject_id),
            request_id,
            &format!("version={version}"),
        )
        .await;
        let subject = self
            .store()
            .subject(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        Ok((subject, row))
    }

    /// Stores (or replaces) a subject's skeleton on its own. It must have the joint channels of
    /// the subject's stored skeleton and active model, when there are any.
    pub async fn set_skeleton(
        &self,
        who: &Principal,
        subject_id: &str,
        asf: Vec<u8>,
        request_id: Option<&str>,
    ) -> Result<SubjectRow, ServiceError> {
        who.require(Scope::Enroll)?;
        let stored = self
            .store()
            .subject_skeleton(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        if let Some(first) = self.store().samples_of(subject_id).await?.first()
            && self
                .store()
                .sample_blob(subject_id, &first.id)
                .await?
                .skeleton_asf
                .is_empty()
        {
            return Err(ServiceError::LayoutMismatch(
                "the subject's walks are BVH, which carry their own rig".into(),
            ));
        }
        let model_layout = match self.registry().get(subject_id) {
            Some(entry) => Some(self.full_model(&entry).await?.layout.clone()),
            None => None,
        };
        let limits = self.config().walks.clone();
        let upload = asf.clone();
        self.cpu
            .run(move || -> Result<(), ServiceError> {
                let skeleton =
                    walks::read_skeleton(&upload, &limits, &mut walks::Budget::new(&limits))?;
                let layout = FeatureLayout::joint_angles(&skeleton);
                if layout.is_empty() {
                    return Err(ServiceError::QualityGate {
                        code: "no-joint-angles",
                        reason: "the skeleton has no rotational joints".into(),
                    });
                }
                if let Some(bytes) = &stored {
                    let old =
                        walks::read_skeleton(bytes, &limits, &mut walks::Budget::new(&limits))?;
                    same_layout(&old, &skeleton, STORED_SKELETON)?;
                }
                if let Some(expected) = &model_layout
                    && *expected != layout
                {
                    let (missing, extra) = expected.difference(&layout);
                    return Err(ServiceError::LayoutMismatch(
                        crate::features::FeatureError::LayoutMismatch { missing, extra }
                            .to_string()
                            + " (compared with the subject's active model)",
                    ));
                }
                Ok(())
            })
            .await??;
        self.store()
            .set_subject_skeleton(subject_id, &asf)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))?;
        self.audit(
            &who.key_id,
            "subject.skeleton",
            Some(subject_id),
            request_id,
            "ok",
        )
        .await;
        self.store()
            .subject(subject_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "subject", subject_id))
    }
}
