//! Which format a walk is in: BVH says so in its first word; file names may say so too.

/// A motion file format the readers take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WalkFormat {
    /// Acclaim AMC (needs the subject's ASF skeleton).
    Amc,
    /// Biovision BVH (carries its own skeleton).
    Bvh,
}

/// Whether decompressed text starts like BVH: `HIERARCHY` (any case) as its first word, after an
/// optional byte-order mark and whitespace. AMC starts with comments, `:` keywords or frames.
pub fn looks_like_bvh(head: &[u8]) -> bool {
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(head);
    let start = head.trim_ascii_start();
    let word = &start[..start.len().min(9)];
    word.eq_ignore_ascii_case(b"HIERARCHY") && start.get(9).is_none_or(|b| b.is_ascii_whitespace())
}

/// The format a file or part name states (`.bvh`, `.bvh.gz`, `.amc`, `.amc.gz`, any case), if any.
pub fn format_from_name(name: &str) -> Option<WalkFormat> {
    let lower = name.to_ascii_lowercase();
    let stem = lower.strip_suffix(".gz").unwrap_or(&lower);
    if stem.ends_with(".bvh") || stem == "bvh" {
        Some(WalkFormat::Bvh)
    } else if stem.ends_with(".amc") || stem == "amc" {
        Some(WalkFormat::Amc)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bvh_is_recognised_by_its_first_word() {
        assert!(looks_like_bvh(b"HIERARCHY\nROOT Hips"));
        assert!(looks_like_bvh(b"\xEF\xBB\xBF  hierarchy\r\n"));
        assert!(!looks_like_bvh(b"# AMC\n:FULLY-SPECIFIED"));
        assert!(!looks_like_bvh(b"HIERARCHYX"));
        assert!(!looks_like_bvh(b""));
        assert_eq!(format_from_name("07_01.BVH.gz"), Some(WalkFormat::Bvh));
        assert_eq!(format_from_name("amc"), Some(WalkFormat::Amc));
        assert_eq!(format_from_name("walk.txt"), None);
    }
}
