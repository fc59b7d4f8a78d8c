//! Errors of the mocap readers: what went wrong, and where (source, line, column).

use std::fmt;

/// What was wrong with an ASF, AMC or BVH input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseErrorKind {
    /// The input could not be read.
    #[error("read failed: {0}")]
    Io(String),
    /// The bytes of a line are not UTF-8 (the column is that of the first bad byte).
    #[error("line is not valid UTF-8 text")]
    InvalidUtf8,
    /// A line is longer than the reader allows.
    #[error("line is longer than the limit of {limit} bytes")]
    LineTooLong { limit: usize },
    /// The input is larger than the reader allows.
    #[error("input is larger than the limit of {limit} bytes")]
    InputTooLarge { limit: u64 },
    /// Header comments are larger than the reader allows.
    #[error("header comments are larger than the limit of {limit} bytes")]
    CommentsTooLarge { limit: usize },
    /// The motion has more frames than the reader allows.
    #[error("more than the limit of {limit} frames")]
    TooManyFrames { limit: usize },
    /// A `:keyword` the format does not define.
    #[error("unknown keyword `{keyword}`")]
    UnknownKeyword { keyword: String },
    /// A section or header that appears twice.
    #[error("`{keyword}` appears more than once")]
    DuplicateKeyword { keyword: String },
    /// A required section is absent.
    #[error("missing `{section}` section")]
    MissingSection { section: &'static str },
    /// A required field is absent from a block.
    #[error("{block} has no `{field}`")]
    MissingField { block: String, field: &'static str },
    /// A token where a number was expected.
    #[error("expected a number for {what}, found `{found}`")]
    ExpectedNumber { what: String, found: String },
    /// The wrong number of tokens.
    #[error("expected {expected} values for {what}, found {found}")]
    WrongCount {
        what: String,
        expected: usize,
        found: usize,
    },
    /// A line that does not fit where it stands.
    #[error("unexpected `{found}`: expected {expected}")]
    Unexpected { expected: String, found: String },
    /// A dof token other than rx ry rz tx ty tz l.
    #[error("unknown dof `{token}` (expected rx, ry, rz, tx, ty, tz or l)")]
    UnknownDof { token: String },
    /// An axis order that is not a permutation of XYZ.
    #[error("unknown axis order `{token}` (expected a permutation of XYZ)")]
    UnknownAxisOrder { token: String },
    /// A unit value the format does not define.
    #[error("unknown {what} unit `{token}`")]
    UnknownUnit { what: &'static str, token: String },
    /// A bone name that the skeleton does not define.
    #[error("unknown bone `{name}`")]
    UnknownBone { name: String },
    /// A bone defined twice.
    #[error("bone `{name}` is defined more than once")]
    DuplicateBone { name: String },
    /// The hierarchy does not make a tree rooted at `root`.
    #[error("hierarchy is not a tree: {reason}")]
    NotATree { reason: String },
    /// A bone whose limits do not match its dofs.
    #[error("bone `{bone}` has {dofs} dofs but {limits} limits")]
    LimitsMismatch {
        bone: String,
        dofs: usize,
        limits: usize,
    },
    /// A malformed `(min max)` pair.
    #[error("malformed limits: {reason}")]
    BadLimits { reason: String },
    /// A root `order` that is not six distinct translations and rotations.
    #[error("root order must list TX TY TZ RX RY RZ once each, found `{found}`")]
    BadRootOrder { found: String },
    /// A frame number that does not follow the previous one.
    #[error("frame {found} follows frame {previous}; expected frame {expected}")]
    FrameNotContiguous {
        previous: u64,
        expected: u64,
        found: u64,
    },
    /// A bone listed twice in one frame.
    #[error("bone `{bone}` appears twice in frame {frame}")]
    BoneRepeated { bone: String, frame: u64 },
    /// A bone with no dofs on an AMC line.
    #[error("bone `{bone}` has no dofs in the skeleton but has a line in frame {frame}")]
    BoneWithoutDofs { bone: String, frame: u64 },
    /// A frame that lacks some bones.
    #[error("frame {frame} is incomplete: missing {missing}")]
    IncompleteFrame { frame: u64, missing: String },
    /// A motion without frames.
    #[error("the motion has no frames")]
    NoFrames,
    /// A value that is NaN or infinite.
    #[error("non-finite value `{found}` for {what}")]
    NonFinite { what: String, found: String },
    /// A BVH hierarchy with more joints than the reader allows.
    #[error("more than the limit of {limit} joints")]
    TooManyJoints { limit: usize },
    /// A BVH hierarchy with more channels per frame than the reader allows.
    #[error("more than the limit of {limit} channels per frame")]
    TooManyChannels { limit: usize },
    /// A BVH channel name other than X/Y/Z position or rotation.
    #[error(
        "unknown channel `{token}` (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)"
    )]
    UnknownChannel { token: String },
    /// BVH channels that do not make a rig: a repeated axis, or translation below the root.
    #[error("joint `{joint}`: {reason}")]
    BadChannels { joint: String, reason: String },
}

impl ParseErrorKind {
    /// A stable machine-readable code for this kind, e.g. `unknown-bone`.
    pub fn code(&self) -> &'static str {
        match self {
            ParseErrorKind::Io(_) => "io",
            ParseErrorKind::InvalidUtf8 => "invalid-utf8",
            ParseErrorKind::LineTooLong { .. } => "line-too-long",
            ParseErrorKind::InputTooLarge { .. } => "input-too-large",
            ParseErrorKind::TooManyFrames { .. } => "too-many-frames",
            ParseErrorKind::CommentsTooLarge { .. } => "comments-too-large",
            ParseErrorKind::UnknownKeyword { .. } => "unknown-keyword",
            ParseErrorKind::DuplicateKeyword { .. } => "duplicate-keyword",
            ParseErrorKind::MissingSection { .. } => "missing-section",
            ParseErrorKind::MissingField { .. } => "missing-field",
            ParseErrorKind::ExpectedNumber { .. } => "expected-number",
            ParseErrorKind::WrongCount { .. } => "wrong-count",
            ParseErrorKind::Unexpected { .. } => "unexpected",
            ParseErrorKind::UnknownDof { .. } => "unknown-dof",
            ParseErrorKind::UnknownAxisOrder { .. } => "unknown-axis-order",
            ParseErrorKind::UnknownUnit { .. } => "unknown-unit",
            ParseErrorKind::UnknownBone { .. } => "unknown-bone",
            ParseErrorKind::DuplicateBone { .. } => "duplicate-bone",
            ParseErrorKind::NotATree { .. } => "not-a-tree",
            ParseErrorKind::LimitsMismatch { .. } => "limits-mismatch",
            ParseErrorKind::BadLimits { .. } => "bad-limits",
            ParseErrorKind::BadRootOrder { .. } => "bad-root-order",
            ParseErrorKind::FrameNotContiguous { .. } => "frame-not-contiguous",
            ParseErrorKind::BoneRepeated { .. } => "bone-repeated",
            ParseErrorKind::BoneWithoutDofs { .. } => "bone-without-dofs",
            ParseErrorKind::IncompleteFrame { .. } => "incomplete-frame",
            ParseErrorKind::NoFrames => "no-frames",
            ParseErrorKind::NonFinite { .. } => "non-finite",
            ParseErrorKind::TooManyJoints { .. } => "too-many-joints",
            ParseErrorKind::TooManyChannels { .. } => "too-many-channels",
            ParseErrorKind::UnknownChannel { .. } => "unknown-channel",
            ParseErrorKind::BadChannels { .. } => "bad-channels",
        }
    }
}

/// A parse failure with its position: prints as `07_01.amc: line 212, column 1: unknown bone `lhumers``.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseError {
    /// The file or upload name, when known.
    pub source_name: Option<String>,
    /// 1-based line number; 0 when the error concerns the whole input.
    pub line: usize,
    /// 1-based column of the offending token, when known.
    pub column: Option<usize>,
    /// What went wrong.
    pub kind: ParseErrorKind,
}

impl ParseError {
    /// An error at `line` (1-based), without a column.
    pub fn at_line(line: usize, kind: ParseErrorKind) -> ParseError {
        ParseError {
            source_name: None,
            line,
            column: None,
            kind,
        }
    }

    /// Sets the column (1-based).
    pub fn with_column(mut self, column: usize) -> ParseError {
        self.column = Some(column);
        self
    }

    /// Names the input the error came from.
    pub fn in_source(mut self, name: impl Into<String>) -> ParseError {
        self.source_name = Some(name.into());
        self
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(name) = &self.source_name {
            write!(f, "{name}: ")?;
        }
        if self.line > 0 {
            write!(f, "line {}", self.line)?;
            if let Some(column) = self.column {
                write!(f, ", column {column}")?;
            }
            f.write_str(": ")?;
        }
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for ParseError {}
