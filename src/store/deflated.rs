//! Large text kept deflated (zlib) in the store: a model's JSON and a subject's skeleton. Text
//! written before, or by an older build, is read as it is. The fastest level is used: a real
//! model's JSON (73 KB) deflates to 33 KB in about a millisecond, and the best level saves 2 KB
//! more for four times the CPU, which a gallery import pays for every subject.

use super::StoreError;
use flate2::Compression;
use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use std::io::{Read, Write};

/// The most a stored value may inflate to: far above any model or skeleton the service writes.
const MAX_INFLATED_BYTES: u64 = 64 << 20;

/// `text` deflated.
pub(super) fn deflate(text: &[u8]) -> Vec<u8> {
    let mut encoder = ZlibEncoder::new(Vec::with_capacity(text.len() / 2), Compression::fast());
    // Writing to a `Vec` cannot fail.
    let _ = encoder.write_all(text);
    encoder.finish().unwrap_or_default()
}

/// [`deflate`] of each text, on a blocking thread: an import batch of 256 models is about a
/// quarter of a second of CPU, which must not hold up the async runtime.
pub(super) async fn deflate_all(texts: Vec<Vec<u8>>) -> Result<Vec<Vec<u8>>, StoreError> {
    tokio::task::spawn_blocking(move || texts.iter().map(|text| deflate(text)).collect())
        .await
        .map_err(|e| corrupt(format!("deflating was interrupted: {e}")))
}

/// The bytes of a value [`deflate`] wrote.
pub(super) fn inflate(stored: &[u8]) -> Result<Vec<u8>, StoreError> {
    let mut text = Vec::with_capacity(stored.len() * 3);
    ZlibDecoder::new(stored)
        .take(MAX_INFLATED_BYTES + 1)
        .read_to_end(&mut text)
        .map_err(|e| corrupt(format!("a deflated value does not inflate: {e}")))?;
    if text.len() as u64 > MAX_INFLATED_BYTES {
        return Err(corrupt(format!(
            "a deflated value inflates to more than {MAX_INFLATED_BYTES} bytes"
        )));
    }
    Ok(text)
}

/// A deflated model's JSON as text.
pub(super) fn inflate_text(stored: &[u8]) -> Result<String, StoreError> {
    String::from_utf8(inflate(stored)?)
        .map_err(|_| corrupt("a deflated model is not UTF-8 text".into()))
}

/// A stored skeleton as ASF text: inflated when it is a zlib stream, else as written. (Text
/// that merely starts like a zlib header, such as `"x "`, does not inflate with a valid
/// checksum and is returned as it is.)
pub(super) fn skeleton_text(stored: Vec<u8>) -> Vec<u8> {
    let zlib = stored.len() >= 2 && is_zlib_header(stored[0], stored[1]);
    match zlib.then(|| inflate(&stored)) {
        Some(Ok(text)) => text,
        _ => stored,
    }
}

/// Whether `cmf, flg` open a zlib stream (deflate, header checksum a multiple of 31).
fn is_zlib_header(cmf: u8, flg: u8) -> bool {
    cmf & 0x0f == 8 && (u16::from(cmf) << 8 | u16::from(flg)) % 31 == 0
}

/// A stored value the store cannot read back.
pub(super) fn corrupt(message: String) -> StoreError {
    StoreError::Database(sqlx::Error::Decode(message.into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deflated_values_read_back_and_plain_skeletons_stay_as_they_are() {
        let asf = b"# AST/ASF file\n:version 1.10\n:name VICON\n".repeat(40);
        let stored = deflate(&asf);
        assert!(stored.len() < asf.len() / 4);
        assert_eq!(skeleton_text(stored), asf);
        assert_eq!(skeleton_text(asf.clone()), asf);
        // "x " opens like a zlib stream but is not one.
        let odd = b"x :version 1.10\n".to_vec();
        assert!(is_zlib_header(odd[0], odd[1]));
        assert_eq!(skeleton_text(odd.clone()), odd);
        assert!(inflate(b"\x78\x9cnot deflate").is_err());
    }
}
