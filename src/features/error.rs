//! Errors of feature extraction and transforms.

use super::layout::Channel;

/// Why a motion could not be turned into features.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeatureError {
    /// The motion lacks channels the layout needs, or the layouts differ.
    #[error("feature layout mismatch: {}", describe(missing, extra))]
    LayoutMismatch {
        /// Channels expected but absent.
        missing: Vec<Channel>,
        /// Channels present but not expected.
        extra: Vec<Channel>,
    },
    /// A matrix has the wrong number of columns.
    #[error("expected {expected} feature columns, found {found}")]
    WrongDimensions { expected: usize, found: usize },
    /// Nothing to fit a transform on.
    #[error("no frames to fit on")]
    NoFrames,
    /// The skeleton has no bone playing a segment the layout needs.
    #[error("the skeleton has no {segment} (a bone named {})", names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "))]
    MissingSegment {
        /// The segment in words (`left forearm`).
        segment: String,
        /// The names looked for, the ASF one first.
        names: Vec<String>,
    },
    /// A segment's two ends are at one place in the rest pose, so it has no direction.
    #[error("segment `{0}` has no length in the skeleton's rest pose")]
    SegmentWithoutLength(String),
    /// Features of this layout need the walk's skeleton, which was not given.
    #[error("segment features need the walk's skeleton")]
    NeedsSkeleton,
    /// A parameter out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}

fn describe(missing: &[Channel], extra: &[Channel]) -> String {
    let list = |channels: &[Channel]| {
        let shown: Vec<String> = channels.iter().take(6).map(ToString::to_string).collect();
        let more = channels.len().saturating_sub(6);
        if more > 0 {
            format!("{} and {more} more", shown.join(", "))
        } else {
            shown.join(", ")
        }
    };
    match (missing.is_empty(), extra.is_empty()) {
        (false, false) => format!("missing {}; unexpected {}", list(missing), list(extra)),
        (false, true) => format!("missing {}", list(missing)),
        (true, false) => format!("unexpected {}", list(extra)),
        (true, true) => "channels are in a different order".to_string(),
    }
}
