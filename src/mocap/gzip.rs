//! Transparent gzip: a reader that decompresses when the input starts with the gzip magic bytes.

use flate2::bufread::MultiGzDecoder;
use std::io::{BufRead, BufReader};

/// Wraps `reader` in a gzip decoder when its first bytes are `1f 8b`, otherwise returns it as is.
pub fn maybe_decompress<'a, R: BufRead + 'a>(
    mut reader: R,
) -> std::io::Result<Box<dyn BufRead + 'a>> {
    let head = reader.fill_buf()?;
    if head.starts_with(&[0x1f, 0x8b]) {
        Ok(Box::new(BufReader::with_capacity(
            64 * 1024,
            MultiGzDecoder::new(reader),
        )))
    } else {
        Ok(Box::new(reader))
    }
}
