//! The background walks shipped in the binary: one walk each of four CMU people the shipped
//! protocols never enroll (02, 05, 06, 10), in the joint-angle and the segment layout, for judging
//! at enrollment how broad a model is.

use super::enrollment_checks::BackgroundWalk;
use crate::features::{FeatureLayout, extract_features, segment_features, segment_layout};
use crate::mocap::{ReadOptions, maybe_decompress, parse_amc, parse_asf};
use std::sync::OnceLock;

/// `(name, ASF, gzip-compressed AMC)` of each background walk.
const WALKS: [(&str, &[u8], &[u8]); 4] = [
    (
        "02_01",
        include_bytes!("../../data/cmu/subjects/02/02.asf"),
        include_bytes!("../../data/cmu/subjects/02/02_01.amc.gz"),
    ),
    (
        "05_01",
        include_bytes!("../../data/cmu/subjects/05/05.asf"),
        include_bytes!("../../data/cmu/subjects/05/05_01.amc.gz"),
    ),
    (
        "06_01",
        include_bytes!("../../data/cmu/subjects/06/06.asf"),
        include_bytes!("../../data/cmu/subjects/06/06_01.amc.gz"),
    ),
    (
        "10_04",
        include_bytes!("../../data/cmu/subjects/10/10.asf"),
        include_bytes!("../../data/cmu/subjects/10/10_04.amc.gz"),
    ),
];

/// The walk in both layouts: joint angles, then segment directions.
fn read(name: &str, asf: &[u8], amc: &[u8]) -> Vec<BackgroundWalk> {
    let options = ReadOptions::default();
    let Ok(skeleton) = parse_asf(asf, &options) else {
        return Vec::new();
    };
    let Some(motion) = maybe_decompress(amc)
        .ok()
        .and_then(|text| parse_amc(text, &skeleton, &options).ok())
    else {
        return Vec::new();
    };
    let angles = FeatureLayout::joint_angles(&skeleton);
    let mut walks = Vec::new();
    if let Ok(raw) = extract_features(&motion, &angles) {
        walks.push(BackgroundWalk {
            name: name.to_string(),
            layout: angles,
            raw,
        });
    }
    if let Ok(raw) = segment_features(&skeleton, &motion) {
        walks.push(BackgroundWalk {
            name: name.to_string(),
            layout: segment_layout(),
            raw,
        });
    }
    walks
}

/// The shipped background walks, read once (at 120 Hz, CMU's rate).
pub fn shipped_background() -> &'static [BackgroundWalk] {
    static BACKGROUND: OnceLock<Vec<BackgroundWalk>> = OnceLock::new();
    BACKGROUND.get_or_init(|| {
        WALKS
            .iter()
            .flat_map(|(name, asf, amc)| read(name, asf, amc))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_background_walk_reads() {
        let background = shipped_background();
        assert_eq!(background.len(), 2 * WALKS.len());
        assert!(background.iter().all(|w| w.raw.nrows() > 300));
        let angles = background.iter().filter(|w| w.layout.len() == 56).count();
        let segments = background
            .iter()
            .filter(|w| w.layout == segment_layout())
            .count();
        assert_eq!((angles, segments), (WALKS.len(), WALKS.len()));
    }
}
