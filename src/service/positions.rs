//! Joint positions of an uploaded walk (NDJSON), for players such as the web console.

use super::error::ServiceError;
use super::keys::Principal;
use super::{Service, walks};
use crate::mocap::{PositionsFormat, maybe_decompress, parse_amc, write_positions};

impl Service {
    /// Forward kinematics of an uploaded walk: the NDJSON positions document (header line, then
    /// one line per frame; metres, Y up). Any valid key may ask; nothing is stored or audited, and
    /// the quality gate does not apply (a short walk can still be looked at).
    pub async fn walk_positions(
        &self,
        _who: &Principal,
        asf: Vec<u8>,
        amc: Vec<u8>,
    ) -> Result<Vec<u8>, ServiceError> {
        let limits = self.config().walks.clone();
        self.cpu
            .run(move || -> Result<Vec<u8>, ServiceError> {
                let skeleton = walks::read_skeleton(&asf, &limits)?;
                let reader = maybe_decompress(&*amc).map_err(|e| ServiceError::Upload {
                    part: "amc".into(),
                    error: Box::new(
                        crate::mocap::ParseError::at_line(
                            0,
                            crate::mocap::ParseErrorKind::Io(e.to_string()),
                        )
                        .in_source("amc"),
                    ),
                })?;
                let mut motion = parse_amc(reader, &skeleton, &limits.read).map_err(|e| {
                    ServiceError::Upload {
                        part: "amc".into(),
                        error: Box::new(e.in_source("amc")),
                    }
                })?;
                motion.frame_rate_hz = limits.frame_rate_hz;
                write_positions(&skeleton, &motion, PositionsFormat::Ndjson, Vec::new())
                    .map_err(|e| ServiceError::Internal(format!("positions: {e}")))
            })
            .await?
    }
}
