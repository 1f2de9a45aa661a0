//! What every CSV reader shares: trimmed, `#`-commented, flexible rows,
//! and a header lower-cased for case-insensitive column names.

use crate::{FormatError, Location};
use std::path::Path;

/// A reader over `text` and its lower-cased header names.
pub(crate) fn csv_with_header<'a>(
    text: &'a str,
    path: &Path,
) -> Result<(csv::Reader<&'a [u8]>, Vec<String>), FormatError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| FormatError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: Some(1),
            },
            message: e.to_string(),
        })?
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    Ok((reader, headers))
}
