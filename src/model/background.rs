//! The background walks shipped in the binary: one walk each of four CMU people the shipped
//! protocols never enroll (02, 05, 06, 10), for judging at enrollment how broad a model is.

use super::enrollment_checks::BackgroundWalk;
use crate::features::{FeatureLayout, extract_features};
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

fn read(name: &str, asf: &[u8], amc: &[u8]) -> Option<BackgroundWalk> {
    let options = ReadOptions::default();
    let skeleton = parse_asf(asf, &options).ok()?;
    let motion = parse_amc(maybe_decompress(amc).ok()?, &skeleton, &options).ok()?;
    let layout = FeatureLayout::joint_angles(&skeleton);
    let raw = extract_features(&motion, &layout).ok()?;
    Some(BackgroundWalk {
        name: name.to_string(),
        layout,
        raw,
    })
}

/// The shipped background walks, read once (at 120 Hz, CMU's rate).
pub fn shipped_background() -> &'static [BackgroundWalk] {
    static BACKGROUND: OnceLock<Vec<BackgroundWalk>> = OnceLock::new();
    BACKGROUND.get_or_init(|| {
        WALKS
            .iter()
            .filter_map(|(name, asf, amc)| read(name, asf, amc))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_background_walk_reads() {
        let background = shipped_background();
        assert_eq!(background.len(), WALKS.len());
        assert!(
            background
                .iter()
                .all(|w| w.layout.len() == 56 && w.raw.nrows() > 300)
        );
    }
}
