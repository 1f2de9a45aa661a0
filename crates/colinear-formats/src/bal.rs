//! Reader of the Bundle Adjustment in the Large text format (Agarwal et al.
//! 2010): a header `ncams npoints nobs`, the observations `cam point u v`,
//! nine parameters per camera, three per point, whitespace-separated.

use crate::{FormatError, Location};
use std::path::Path;

/// A BAL problem as read.
#[derive(Debug, Clone, PartialEq)]
pub struct BalProblem {
    /// Per camera: ω (3), t (3), f, k1, k2.
    pub cameras: Vec<[f64; 9]>,
    /// Per point: X, Y, Z.
    pub points: Vec<[f64; 3]>,
    /// (camera, point, u, v).
    pub observations: Vec<(usize, usize, f64, f64)>,
}

/// A compressed file may expand to at most this multiple of its size (BAL
/// text compresses 3–5×): a decompression bomb is refused, not allocated.
pub const MAX_BZ2_RATIO: u64 = 100;

/// Reads a BAL file, plain or bzip2-compressed (recognised by its `BZh`
/// magic, whatever the name).
pub fn read_bal(path: &Path) -> Result<BalProblem, FormatError> {
    parse_bal_bytes(crate::read_input(path, crate::InputKind::Bal)?, path)
}

/// Parses the bytes of a BAL file, plain or bzip2-compressed; `path` names
/// it in errors.
pub fn parse_bal_bytes(bytes: Vec<u8>, path: &Path) -> Result<BalProblem, FormatError> {
    let bytes = if bytes.starts_with(b"BZh") {
        decompress(&bytes, path)?
    } else {
        bytes
    };
    let text = String::from_utf8(bytes).map_err(|e| FormatError::Syntax {
        at: Location {
            path: path.to_path_buf(),
            line: None,
        },
        message: format!("not text: invalid UTF-8 at byte {}", e.utf8_error().valid_up_to()),
    })?;
    parse_bal(&text, path)
}

/// bzip2 → bytes, bounded by [`MAX_BZ2_RATIO`].
fn decompress(compressed: &[u8], path: &Path) -> Result<Vec<u8>, FormatError> {
    use std::io::Read;
    let syntax = |message: String| FormatError::Syntax {
        at: Location {
            path: path.to_path_buf(),
            line: None,
        },
        message,
    };
    let limit = (compressed.len() as u64).saturating_mul(MAX_BZ2_RATIO).max(1 << 20);
    let mut out = Vec::new();
    bzip2::read::MultiBzDecoder::new(compressed)
        .take(limit + 1)
        .read_to_end(&mut out)
        .map_err(|e| syntax(format!("bzip2 data is corrupt: {e}")))?;
    if out.len() as u64 > limit {
        return Err(syntax(format!(
            "bzip2 data expands to more than {MAX_BZ2_RATIO}× its {} bytes: refused",
            compressed.len()
        )));
    }
    Ok(out)
}

/// Parses the text of a BAL file; counts that the text cannot hold are
/// refused before anything is allocated.
pub fn parse_bal(text: &str, path: &Path) -> Result<BalProblem, FormatError> {
    let mut tokens = text.split_ascii_whitespace().enumerate();
    let line_of = {
        // Lines are found lazily from byte offsets only for errors.
        let starts: Vec<usize> = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        move |tok: &str| {
            let off = tok.as_ptr() as usize - text.as_ptr() as usize;
            starts.partition_point(|&s| s <= off)
        }
    };
    let err = |tok: &str, message: String| FormatError::Syntax {
        at: Location {
            path: path.to_path_buf(),
            line: Some(line_of(tok)),
        },
        message,
    };
    let mut next = |what: &str| -> Result<&str, FormatError> {
        tokens.next().map(|(_, t)| t).ok_or_else(|| FormatError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: None,
            },
            message: format!("file ends before the {what}"),
        })
    };
    let mut count = |what: &str| -> Result<usize, FormatError> {
        let t = next(what)?;
        t.parse::<usize>().map_err(|_| FormatError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: Some(1),
            },
            message: format!(
                "the header's {what} {t:?} is not a count (a BAL file starts with: cameras points observations)"
            ),
        })
    };
    let (nc, np, no) = (
        count("camera count")?,
        count("point count")?,
        count("observation count")?,
    );
    // Each number takes at least two bytes ("0 "): the counts must fit.
    let needed = no
        .checked_mul(4)
        .and_then(|v| v.checked_add(nc.checked_mul(9)?))
        .and_then(|v| v.checked_add(np.checked_mul(3)?));
    if needed.is_none_or(|n| n > text.len() / 2 + 1) {
        return Err(FormatError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: Some(1),
            },
            message: format!(
                "header announces {nc} cameras, {np} points, {no} observations: more than the file ({} bytes) holds",
                text.len()
            ),
        });
    }
    let mut num = |what: &str| -> Result<f64, FormatError> {
        let t = next(what)?;
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(err(t, format!("{what}: {t:?} is not a finite number"))),
        }
    };
    let mut observations = Vec::with_capacity(no);
    for _ in 0..no {
        let (c, p) = (num("an observation's camera")?, num("an observation's point")?);
        let (u, v) = (num("an observation's u")?, num("an observation's v")?);
        if c < 0.0 || c.fract() != 0.0 || c as usize >= nc || p < 0.0 || p.fract() != 0.0 || p as usize >= np {
            return Err(FormatError::Syntax {
                at: Location {
                    path: path.to_path_buf(),
                    line: Some(observations.len() + 2),
                },
                message: format!("observation of camera {c}, point {p}: no such camera or point"),
            });
        }
        observations.push((c as usize, p as usize, u, v));
    }
    let mut cameras = Vec::with_capacity(nc);
    for _ in 0..nc {
        let mut c = [0.0; 9];
        for v in c.iter_mut() {
            *v = num("a camera parameter")?;
        }
        cameras.push(c);
    }
    let mut points = Vec::with_capacity(np);
    for _ in 0..np {
        points.push([
            num("a point coordinate")?,
            num("a point coordinate")?,
            num("a point coordinate")?,
        ]);
    }
    Ok(BalProblem {
        cameras,
        points,
        observations,
    })
}
