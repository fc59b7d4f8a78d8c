//! Resource limits and leniency of the mocap readers.

/// How much a reader accepts before it refuses an input, and how strict it is.
///
/// The defaults take any real capture (a CMU trial is a few MB and a few thousand frames)
/// while bounding memory and time on hostile input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadOptions {
    /// Largest input in bytes, after decompression. Default 256 MiB.
    pub max_input_bytes: u64,
    /// Longest line in bytes. Default 64 KiB.
    pub max_line_bytes: usize,
    /// Most frames in one motion. Default 1,000,000 (over 2 hours at 120 Hz).
    pub max_frames: usize,
    /// Most bytes of header comments kept (AMC `#` lines before the first frame, ASF
    /// `:documentation` lines), counting 24 bytes of bookkeeping per line. Default 1 MiB.
    pub max_comment_bytes: usize,
    /// Most joints in a BVH hierarchy (`ROOT` and `JOINT`s). Default 512.
    pub max_joints: usize,
    /// Most channels per BVH frame. Default 3,072 (six per joint).
    pub max_channels: usize,
    /// Drop a last frame that stops in the middle, with a warning, instead of failing. Default false.
    pub drop_incomplete_last_frame: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            max_input_bytes: 256 * 1024 * 1024,
            max_line_bytes: 64 * 1024,
            max_frames: 1_000_000,
            max_comment_bytes: 1024 * 1024,
            max_joints: 512,
            max_channels: 3072,
            drop_incomplete_last_frame: false,
        }
    }
}

impl ReadOptions {
    /// Sets [`ReadOptions::max_input_bytes`].
    pub fn max_input_bytes(mut self, bytes: u64) -> Self {
        self.max_input_bytes = bytes;
        self
    }

    /// Sets [`ReadOptions::max_line_bytes`].
    pub fn max_line_bytes(mut self, bytes: usize) -> Self {
        self.max_line_bytes = bytes;
        self
    }

    /// Sets [`ReadOptions::max_frames`].
    pub fn max_frames(mut self, frames: usize) -> Self {
        self.max_frames = frames;
        self
    }

    /// Sets [`ReadOptions::max_comment_bytes`].
    pub fn max_comment_bytes(mut self, bytes: usize) -> Self {
        self.max_comment_bytes = bytes;
        self
    }

    /// Sets [`ReadOptions::max_joints`].
    pub fn max_joints(mut self, joints: usize) -> Self {
        self.max_joints = joints;
        self
    }

    /// Sets [`ReadOptions::max_channels`].
    pub fn max_channels(mut self, channels: usize) -> Self {
        self.max_channels = channels;
        self
    }

    /// Sets [`ReadOptions::drop_incomplete_last_frame`].
    pub fn drop_incomplete_last_frame(mut self, lenient: bool) -> Self {
        self.drop_incomplete_last_frame = lenient;
        self
    }
}
