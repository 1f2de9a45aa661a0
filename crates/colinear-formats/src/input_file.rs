//! Bounded reading of the files a run takes in, and the record of which
//! files those were, so that no output of the run can replace one of them
//! ([`crate::output_file`], docs/reliability.md).
//!
//! Every reader of colinear opens its file here:
//! - only regular files are read (a FIFO would block, `/dev/zero` never
//!   ends), after following symbolic links;
//! - the size is checked against the documented limit of its kind
//!   ([`InputKind::limit`]) before a byte is read, and the read itself stops
//!   one byte past the limit, should the file grow meanwhile;
//! - the file's identity (canonical path, device and inode) is recorded in
//!   the innermost [`recording`] active on this thread.

use crate::FormatError;
use std::cell::RefCell;
use std::io::Read;
use std::path::{Path, PathBuf};

const MIB: u64 = 1 << 20;
const GIB: u64 = 1 << 30;

/// What a file is to the run; it sets the file's size limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A project file (TOML or JSON).
    Project,
    /// A CSV table: observations, points, photos, trajectories, line
    /// observations, orientations, cameras, control, marks, targets.
    Table,
    /// A camera file: an OpenCV calibration (YAML/JSON) or COLMAP's
    /// `cameras.txt` given as a camera.
    Camera,
    /// An ESRI ASCII terrain grid.
    Grid,
    /// A file of a COLMAP model (text or binary).
    ColmapModel,
    /// A results file or one of its Parquet tables.
    Results,
    /// A BAL problem (text or bzip2).
    Bal,
}

impl InputKind {
    /// The largest file of this kind that is read, in bytes: far above any
    /// real project (a 40,000-photo block's 6.1 M observations are 0.3 GB
    /// of CSV), far below what would exhaust memory by mistake.
    pub const fn limit(self) -> u64 {
        match self {
            InputKind::Project => GIB,
            InputKind::Table => 16 * GIB,
            InputKind::Camera => 64 * MIB,
            InputKind::Grid => 16 * GIB,
            InputKind::ColmapModel => 16 * GIB,
            InputKind::Results => 16 * GIB,
            InputKind::Bal => 16 * GIB,
        }
    }

    /// Its name in messages.
    pub const fn name(self) -> &'static str {
        match self {
            InputKind::Project => "a project file",
            InputKind::Table => "a table",
            InputKind::Camera => "a camera file",
            InputKind::Grid => "a terrain grid",
            InputKind::ColmapModel => "a COLMAP model file",
            InputKind::Results => "a results file",
            InputKind::Bal => "a BAL file",
        }
    }
}

/// One file a run read: where it is and which file it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputFile {
    /// The path as the run named it.
    pub path: PathBuf,
    /// Its canonical path (symbolic links resolved).
    pub canonical: PathBuf,
    /// Device and inode, where the platform has them.
    pub(crate) id: Option<(u64, u64)>,
}

impl InputFile {
    /// The identity of the existing file at `path`, or `None`.
    pub fn of(path: &Path) -> Option<InputFile> {
        let meta = std::fs::metadata(path).ok()?;
        Some(InputFile {
            path: path.to_path_buf(),
            canonical: std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
            id: file_id(&meta),
        })
    }

    /// Whether `other` is this same file: the same device and inode, or
    /// the same canonical path where there are none.
    pub(crate) fn same_file(&self, other: &InputFile) -> bool {
        match (self.id, other.id) {
            (Some(a), Some(b)) => a == b,
            _ => self.canonical == other.canonical,
        }
    }
}

#[cfg(unix)]
fn file_id(meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn file_id(_meta: &std::fs::Metadata) -> Option<(u64, u64)> {
    None
}

thread_local! {
    /// The recordings active on this thread, innermost last.
    static RECORDINGS: RefCell<Vec<Vec<InputFile>>> = const { RefCell::new(Vec::new()) };
}

/// Pops the innermost recording even when `f` unwinds.
struct RecordingGuard;

impl Drop for RecordingGuard {
    fn drop(&mut self) {
        RECORDINGS.with(|r| {
            let mut r = r.borrow_mut();
            if let Some(inner) = r.pop() {
                if let Some(outer) = r.last_mut() {
                    for f in inner {
                        if !outer.iter().any(|o| o.same_file(&f)) {
                            outer.push(f);
                        }
                    }
                }
            }
        });
    }
}

/// Runs `f` and returns what it returned with every file read through
/// this module meanwhile, on this thread (readers open their files on
/// the calling thread; only parsing goes parallel). Recordings nest: an
/// outer one also gets what an inner one recorded.
pub fn recording<T>(f: impl FnOnce() -> T) -> (T, Vec<InputFile>) {
    RECORDINGS.with(|r| r.borrow_mut().push(Vec::new()));
    let guard = RecordingGuard;
    let value = f();
    let files = RECORDINGS.with(|r| r.borrow().last().cloned().unwrap_or_default());
    drop(guard);
    (value, files)
}

/// The files recorded so far by the innermost [`recording`] active on this
/// thread (none outside one): what a writer inside a long recording (a
/// whole command) must not replace.
pub fn recorded() -> Vec<InputFile> {
    RECORDINGS.with(|r| r.borrow().last().cloned().unwrap_or_default())
}

fn note(file: InputFile) {
    RECORDINGS.with(|r| {
        if let Some(current) = r.borrow_mut().last_mut() {
            if !current.iter().any(|f| f.same_file(&file)) {
                current.push(file);
            }
        }
    });
}

/// What a file system node that is not a regular file is, in words.
fn node_kind(ty: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ty.is_fifo() {
            return "a FIFO";
        }
        if ty.is_char_device() {
            return "a character device";
        }
        if ty.is_block_device() {
            return "a block device";
        }
        if ty.is_socket() {
            return "a socket";
        }
    }
    if ty.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// Opens `path` as a `kind` input: a regular file within its size limit;
/// returns the file and its size. The file is recorded as read.
pub fn open_input(path: &Path, kind: InputKind) -> Result<(std::fs::File, u64), FormatError> {
    let io = |source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    };
    // Metadata first: opening a FIFO would block until a writer comes.
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(FormatError::NotARegularFile {
            path: path.to_path_buf(),
            node: node_kind(meta.file_type()),
            kind: kind.name(),
        });
    }
    if meta.len() > kind.limit() {
        return Err(too_large(path, meta.len(), kind));
    }
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    note(InputFile {
        path: path.to_path_buf(),
        canonical: std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        id: file_id(&meta),
    });
    Ok((file, meta.len()))
}

fn too_large(path: &Path, size: u64, kind: InputKind) -> FormatError {
    FormatError::TooLarge {
        path: path.to_path_buf(),
        size,
        limit: kind.limit(),
        kind: kind.name(),
    }
}

/// The bytes of `path`, a `kind` input (see [`open_input`]).
pub fn read_input(path: &Path, kind: InputKind) -> Result<Vec<u8>, FormatError> {
    let (file, size) = open_input(path, kind)?;
    let limit = kind.limit();
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    if bytes.len() as u64 > limit {
        return Err(too_large(path, bytes.len() as u64, kind));
    }
    Ok(bytes)
}

/// The text of `path`, a `kind` input (see [`open_input`]), without a
/// leading UTF-8 byte-order mark (which editors on Windows write, and which
/// TOML and CSV took while JSON and YAML refused it); not UTF-8 is an error
/// naming the file and the byte.
pub fn read_input_text(path: &Path, kind: InputKind) -> Result<String, FormatError> {
    let mut bytes = read_input(path, kind)?;
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| FormatError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not text: invalid UTF-8 at byte {}", e.utf8_error().valid_up_to()),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_within_their_limit_are_read_and_each_is_recorded() {
        let dir = std::env::temp_dir().join(format!("colinear-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = dir.join("a.csv");
        std::fs::write(&a, "x\n1\n").unwrap();
        let ((), files) = recording(|| {
            assert_eq!(read_input_text(&a, InputKind::Table).unwrap(), "x\n1\n");
            let ((), inner) = recording(|| {
                read_input(&a, InputKind::Table).unwrap();
            });
            assert_eq!(inner.len(), 1);
        });
        assert_eq!(files.len(), 1, "one file, recorded once");
        assert_eq!(files[0].path, a);
        // Outside any recording nothing is kept, and nothing fails.
        read_input(&a, InputKind::Table).unwrap();
        let e = read_input(&dir, InputKind::Table).unwrap_err().to_string();
        assert!(e.contains("is a directory, not a regular file"), "{e}");
        #[cfg(unix)]
        {
            let e = read_input(Path::new("/dev/zero"), InputKind::Project)
                .unwrap_err()
                .to_string();
            assert!(e.contains("/dev/zero: is a character device"), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_byte_order_mark_is_no_part_of_the_text() {
        let p = std::env::temp_dir().join(format!("colinear-bom-{}.json", std::process::id()));
        std::fs::write(&p, b"\xEF\xBB\xBF{\"a\": 1}").unwrap();
        assert_eq!(read_input_text(&p, InputKind::Results).unwrap(), "{\"a\": 1}");
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn limits_grow_with_what_real_files_of_each_kind_hold() {
        assert!(InputKind::Camera.limit() < InputKind::Project.limit());
        assert!(InputKind::Project.limit() < InputKind::Table.limit());
        let e = too_large(Path::new("p.toml"), 5 << 30, InputKind::Project).to_string();
        assert_eq!(
            e,
            "p.toml: 5.4 GB is more than a project file may hold (1.1 GB; docs/reliability.md)"
        );
    }
}
