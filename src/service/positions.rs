//! Joint positions of an uploaded walk (NDJSON), for players such as the web console.

use super::error::ServiceError;
use super::keys::Principal;
use super::scopes::Scope;
use super::{Service, walks};
use crate::mocap::{PositionsFormat, write_positions};

impl Service {
    /// Forward kinematics of an uploaded walk (AMC with its ASF, or BVH): the NDJSON positions document (header line, then
    /// one line per frame; metres, Y up). Any valid key may ask; nothing is stored or audited, and
    /// the quality gate does not apply (a short walk can still be looked at).
    pub async fn walk_positions(
        &self,
        _who: &Principal,
        asf: Option<Vec<u8>>,
        walk: Vec<u8>,
    ) -> Result<Vec<u8>, ServiceError> {
        let limits = self.config().walks.clone();
        self.cpu
            .run(move || -> Result<Vec<u8>, ServiceError> {
                let mut budget = walks::Budget::new(&limits);
                let (skeleton, motion) =
                    walks::read_any_motion(asf.as_deref(), &walk, &limits, &mut budget)?;
                write_positions(&skeleton, &motion, PositionsFormat::Ndjson, Vec::new())
                    .map_err(|e| ServiceError::Internal(format!("positions: {e}")))
            })
            .await?
    }

    /// Forward kinematics of a stored sample of `subject_id`, as [`Service::walk_positions`]
    /// gives them for an upload. It needs the `enroll` scope: a `read` key sees samples'
    /// metadata and quality, never the walks.
    pub async fn sample_positions(
        &self,
        who: &Principal,
        subject_id: &str,
        sample_id: &str,
    ) -> Result<Vec<u8>, ServiceError> {
        who.require(Scope::Enroll)?;
        let blob = self
            .store()
            .sample_blob(subject_id, sample_id)
            .await
            .map_err(|e| ServiceError::from_store(e, "sample", sample_id))?;
        self.walk_positions(who, Some(blob.skeleton_asf), blob.amc)
            .await
    }
}
