//! Errors of the readers and writers: each names the file and, where it
//! can be found, the line and the id concerned.

use colinear_geometry::GeometryError;
use colinear_photogrammetry::PhotogrammetryError;
use std::fmt;
use std::path::PathBuf;
use thiserror::Error;

/// Where in an input something is: file and, when known, 1-based line.
/// A block built in memory (the Python `Block`) has no file: an empty
/// path, and its errors name only the entry and its id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file (empty for a block built in memory).
    pub path: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
}

impl Location {
    /// The place of an entry of a block built in memory.
    pub fn in_memory() -> Self {
        Location {
            path: PathBuf::new(),
            line: None,
        }
    }
}

/// `file:line: `, `file: ` or nothing (in memory): the prefix of a message.
impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.path.as_os_str().is_empty(), self.line) {
            (true, _) => Ok(()),
            (false, Some(l)) => write!(f, "{}:{}: ", self.path.display(), l),
            (false, None) => write!(f, "{}: ", self.path.display()),
        }
    }
}

/// A syntax error at `path` (and `line`, when known).
pub(crate) fn syntax(path: &std::path::Path, line: Option<usize>, message: impl Into<String>) -> FormatError {
    FormatError::Syntax {
        at: Location {
            path: path.to_path_buf(),
            line,
        },
        message: message.into(),
    }
}

/// A size in words: `5.4 GB`, `64.0 MB`, `812 bytes`.
fn bytes(n: u64) -> String {
    match n {
        n if n >= 1_000_000_000 => format!("{:.1} GB", n as f64 / 1e9),
        n if n >= 1_000_000 => format!("{:.1} MB", n as f64 / 1e6),
        n => format!("{n} bytes"),
    }
}

/// `photo 101`, or `project` for the one entry without an id.
fn named(entry: &str, id: &str) -> String {
    if id.is_empty() {
        entry.to_string()
    } else {
        format!("{entry} {id}")
    }
}

/// A reading or writing failure.
#[derive(Debug, Error)]
pub enum FormatError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML, JSON or CSV, or lacks a required field.
    #[error("{at}{message}")]
    Syntax {
        /// The file and, where known, the line.
        at: Location,
        /// The parser's words.
        message: String,
    },
    /// A value that is not allowed (non-finite, out of range, unknown name).
    #[error("{at}{}: {field} {problem}", named(.entry, .id))]
    InvalidValue {
        /// The file and, where known, the line.
        at: Location,
        /// What kind of entry: `camera`, `photo`, `point`, `observation`.
        entry: &'static str,
        /// Its id.
        id: String,
        /// Which field.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// An id given twice in one table or file: neither row may silently win.
    #[error("{at}{entry} {id} is given twice (first at line {first_line})")]
    Duplicate {
        /// The file and line of the second.
        at: Location,
        /// What kind of entry: `point`, `photo`, `camera`, …
        entry: &'static str,
        /// Its id.
        id: String,
        /// The line of the first.
        first_line: usize,
    },
    /// A geometric impossibility in one entry (c ≤ 0, a bad rotation, ...).
    #[error("{at}{}: {source}", named(.entry, .id))]
    Geometry {
        /// The file and, where known, the line.
        at: Location,
        /// What kind of entry.
        entry: &'static str,
        /// Its id.
        id: String,
        /// What failed.
        source: GeometryError,
    },
    /// An inconsistency of the image block (duplicate or dangling ids).
    #[error("{at}{source}")]
    Block {
        /// The file and, where known, the line.
        at: Location,
        /// What is inconsistent (boxed: it carries several ids).
        source: Box<PhotogrammetryError>,
    },
    /// A Parquet table could not be written.
    #[error("{path}: {message}")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The Parquet writer's words.
        message: String,
    },
    /// A model that cannot be brought onto its ground control.
    #[error("{path}: {source}")]
    Georeference {
        /// The control file.
        path: PathBuf,
        /// Why (boxed: it carries ids).
        source: Box<colinear_photogrammetry::georeference::GeoreferenceError>,
    },
    /// A line scanner's camera or trajectory that has no geometry (a line's
    /// polynomial not monotone, fixes too far apart in attitude).
    #[error("{at}{}: {source}", named(.entry, .id))]
    LineScanner {
        /// The file and, where known, the line.
        at: Location,
        /// What kind of entry: `camera`, `strip`.
        entry: &'static str,
        /// Its id.
        id: String,
        /// What failed.
        source: colinear_geometry::line_scanner::LineScannerError,
    },
    /// A line scanner project given to a command that takes frame photos.
    #[error(
        "{0}: a line scanner project (it has strips): colinear check, adjust and project read it, and \
         colinear.Block; this command takes frame photos"
    )]
    LineScannerProject(PathBuf),
    /// An input that is not a regular file (a FIFO would block, a device
    /// never end).
    #[error("{path}: is {node}, not a regular file; colinear reads {kind} from regular files only")]
    NotARegularFile {
        /// The file.
        path: PathBuf,
        /// What it is instead: `a FIFO`, `a character device`, …
        node: &'static str,
        /// What the run read it as.
        kind: &'static str,
    },
    /// An input larger than its kind's limit (docs/reliability.md).
    #[error("{path}: {} is more than {kind} may hold ({}; docs/reliability.md)", bytes(*.size), bytes(*.limit))]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size in bytes.
        size: u64,
        /// The limit in bytes.
        limit: u64,
        /// What the run read it as.
        kind: &'static str,
    },
    /// An output that would replace an input of the same run.
    #[error("{path}: is an input of this run ({input}); not replaced (name another output)", input = .input.display())]
    WouldReplaceInput {
        /// The output as named.
        path: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// An output onto an existing file that colinear did not write.
    #[error(
        "{0}: exists and was not written by colinear; not replaced (name another output, move this file, \
         or allow it: --force, Python force=True)"
    )]
    ForeignOutput(PathBuf),
    /// One run naming a file for two of its outputs.
    #[error("{0}: named for two outputs of this run")]
    OutputTwice(PathBuf),
    /// An output whose directory does not exist.
    #[error("{path}: the output's directory {dir} does not exist", dir = .dir.display())]
    NoOutputDirectory {
        /// The output.
        path: PathBuf,
        /// Its directory.
        dir: PathBuf,
    },
    /// An output path that is a directory.
    #[error("{0}: is a directory; name a file to write")]
    OutputIsDirectory(PathBuf),
    /// An output path that is a symbolic link to nothing.
    #[error("{0}: a symbolic link to a file that does not exist; not followed")]
    DanglingLink(PathBuf),
    /// The file's extension names no format colinear reads.
    #[error("{0}: unknown file type (expected .toml or .json)")]
    UnknownFileType(PathBuf),
}
