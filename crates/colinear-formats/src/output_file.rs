//! The one policy for every file colinear writes (docs/reliability.md,
//! "Outputs"):
//!
//! 1. an output never replaces an input of the same run: its target is
//!    compared by device and inode (canonical path where there are none)
//!    with every file the run read ([`crate::input_file::recording`]);
//! 2. an existing file colinear did not write ([`colinear_wrote`]) is
//!    refused, unless the run allows it (`--force`, Python `force=True`);
//! 3. one run never names the same file for two outputs;
//! 4. a regular file is written atomically: a temporary file in the same
//!    directory, flushed, then renamed into place, so an interrupted run
//!    leaves the previous file whole; through a symbolic link the link's
//!    target is replaced and the link kept;
//! 5. a device, FIFO or socket (`-o /dev/stdout`) is written as a stream,
//!    the node itself left in place.

use crate::input_file::InputFile;
use crate::FormatError;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The words every text file colinear writes carries (in a comment where the
/// format has them): how [`colinear_wrote`] knows it.
pub const WRITTEN_BY: &str = "written by colinear";

/// What else marks a file as colinear's: a results or covariance JSON's
/// schema and the HTML report's title.
const MARKS: [&[u8]; 4] = [
    WRITTEN_BY.as_bytes(),
    b"\"schema\": \"colinear.",
    b"\"schema\":\"colinear.",
    b"<title>colinear: ",
];

/// Whether the regular file at `path` is one colinear wrote (a mark in its
/// first 4 KiB or its last 64 KiB, where a Parquet footer or a compact
/// JSON's late keys are), or empty (nothing to lose). Unreadable: no.
pub fn colinear_wrote(path: &Path) -> bool {
    let Ok(mut f) = std::fs::File::open(path) else {
        return false;
    };
    let Ok(len) = f.metadata().map(|m| m.len()) else {
        return false;
    };
    if len == 0 {
        return true;
    }
    let mut head = Vec::new();
    if (&mut f).take(4096).read_to_end(&mut head).is_err() {
        return false;
    }
    let mut tail = Vec::new();
    let from = len.saturating_sub(65536);
    if f.seek(SeekFrom::Start(from)).is_err() || f.take(65536).read_to_end(&mut tail).is_err() {
        return false;
    }
    let has = |hay: &[u8]| MARKS.iter().any(|m| hay.windows(m.len()).any(|w| w == *m));
    has(&head) || has(&tail)
}

/// Where an output goes once its path is resolved.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Target {
    /// A regular file (existing or to be created) at this path: written
    /// atomically.
    File(PathBuf),
    /// A device, FIFO or socket: written as a stream.
    Stream(PathBuf),
}

impl Target {
    fn path(&self) -> &Path {
        match self {
            Target::File(p) | Target::Stream(p) => p,
        }
    }
}

/// The outputs of one run: the inputs they must not replace, whether
/// foreign files may be replaced, and the files claimed and written.
#[derive(Debug, Default)]
pub struct Outputs {
    inputs: Vec<InputFile>,
    force: bool,
    state: Mutex<Claims>,
}

/// The resolved paths a run has claimed and written.
#[derive(Debug, Default)]
struct Claims {
    claimed: Vec<PathBuf>,
    written: Vec<PathBuf>,
}

impl Outputs {
    /// The outputs of a run that read `inputs`; `force` lets them replace
    /// files colinear did not write (never an input).
    pub fn new(inputs: Vec<InputFile>, force: bool) -> Self {
        Outputs {
            inputs,
            force,
            state: Mutex::new(Claims::default()),
        }
    }

    /// Adds files the run read outside [`crate::input_file`] (or before
    /// this value was made).
    pub fn add_inputs(&mut self, more: impl IntoIterator<Item = InputFile>) {
        for f in more {
            if !self.inputs.iter().any(|i| i.same_file(&f)) {
                self.inputs.push(f);
            }
        }
    }

    /// Checks that `path` may be written by this run and claims it: a front
    /// end claims each output it plans before any work, so that a run
    /// refused for its third output has not written its first two, and two
    /// outputs of one run never share a file.
    pub fn claim(&self, path: &Path) -> Result<(), FormatError> {
        let key = self.check(path)?;
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if state.claimed.contains(&key) {
            return Err(FormatError::OutputTwice(path.to_path_buf()));
        }
        state.claimed.push(key);
        Ok(())
    }

    /// Checks that `path` may be written by this run, without claiming it
    /// (a writer of several files checks them all before the first);
    /// returns the path it resolves to.
    pub fn check(&self, path: &Path) -> Result<PathBuf, FormatError> {
        let key = self.resolve(path)?.path().to_path_buf();
        let state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if state.written.contains(&key) {
            return Err(FormatError::OutputTwice(path.to_path_buf()));
        }
        Ok(key)
    }

    /// Writes `bytes` to `path` under the policy (each file once a run).
    /// For formats that mark themselves (a results JSON's
    /// schema, the report's title, a Parquet footer).
    pub fn write(&self, path: &Path, bytes: &[u8]) -> Result<(), FormatError> {
        self.write_marked(path, bytes, None)
    }

    /// Writes `text` of a format with `#` comments anywhere (TOML, CSV,
    /// COLMAP's text) to `path` under the policy, a last line
    /// `# written by colinear VERSION` telling later runs whose it is. Last,
    /// so that every row keeps the line the text gives it, the header
    /// stays first, and a file cut short lacks it. A stream gets the text
    /// alone.
    pub fn write_text(&self, path: &Path, text: &str) -> Result<(), FormatError> {
        let newline = if text.is_empty() || text.ends_with('\n') {
            ""
        } else {
            "\n"
        };
        let mark = format!("{newline}# {WRITTEN_BY} {}\n", env!("CARGO_PKG_VERSION"));
        self.write_marked(path, text.as_bytes(), Some(&mark))
    }

    fn write_marked(&self, path: &Path, bytes: &[u8], mark: Option<&str>) -> Result<(), FormatError> {
        let target = self.resolve(path)?;
        {
            let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if state.written.iter().any(|w| w == target.path()) {
                return Err(FormatError::OutputTwice(path.to_path_buf()));
            }
            state.written.push(target.path().to_path_buf());
        }
        match target {
            Target::File(p) => {
                write_atomic(&p, bytes, mark.unwrap_or_default().as_bytes()).map_err(|source| FormatError::Io {
                    path: path.to_path_buf(),
                    source,
                })
            }
            Target::Stream(p) => std::fs::OpenOptions::new()
                .write(true)
                .open(&p)
                .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush()))
                .map_err(|source| FormatError::Io {
                    path: path.to_path_buf(),
                    source,
                }),
        }
    }

    /// Applies the policy to `path`: where it writes, or why it may not.
    fn resolve(&self, path: &Path) -> Result<Target, FormatError> {
        let io = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let node = match std::fs::symlink_metadata(path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let dir = match path.parent() {
                    Some(d) if !d.as_os_str().is_empty() => d,
                    _ => Path::new("."),
                };
                if !dir.is_dir() {
                    return Err(FormatError::NoOutputDirectory {
                        path: path.to_path_buf(),
                        dir: dir.to_path_buf(),
                    });
                }
                let canonical = std::fs::canonicalize(dir)
                    .map(|d| d.join(path.file_name().unwrap_or_default()))
                    .unwrap_or_else(|_| path.to_path_buf());
                return Ok(Target::File(canonical));
            }
            Err(e) => return Err(io(e)),
        };
        // Through a symbolic link: what it points at (a dangling one has
        // nothing to follow).
        let meta = if node.file_type().is_symlink() {
            std::fs::metadata(path).map_err(|_| FormatError::DanglingLink(path.to_path_buf()))?
        } else {
            node
        };
        if meta.is_dir() {
            return Err(FormatError::OutputIsDirectory(path.to_path_buf()));
        }
        if !meta.is_file() {
            // A pipe behind /dev/stdout has no canonical path.
            return Ok(Target::Stream(path.to_path_buf()));
        }
        let canonical = std::fs::canonicalize(path).map_err(io)?;
        if let Some(target) = InputFile::of(&canonical) {
            if let Some(input) = self.inputs.iter().find(|i| i.same_file(&target)) {
                return Err(FormatError::WouldReplaceInput {
                    path: path.to_path_buf(),
                    input: input.path.clone(),
                });
            }
        }
        if !self.force && !colinear_wrote(&canonical) {
            return Err(FormatError::ForeignOutput(path.to_path_buf()));
        }
        Ok(Target::File(canonical))
    }
}

/// Same-directory temporary, flushed, renamed into place.
fn write_atomic(path: &Path, bytes: &[u8], tail: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        f.write_all(bytes)?;
        f.write_all(tail)?;
        let f = f.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input_file::{read_input, recording, InputKind};

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("colinear-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_input_is_never_replaced_even_when_forced_or_reached_by_another_name() {
        let d = dir("input");
        let input = d.join("project.toml");
        std::fs::write(&input, format!("# {WRITTEN_BY}\n")).unwrap();
        let ((), inputs) = recording(|| {
            read_input(&input, InputKind::Project).unwrap();
        });
        let out = Outputs::new(inputs, true);
        let e = out.write(&input, b"x").unwrap_err().to_string();
        assert!(e.contains("is an input of this run"), "{e}");
        // Through `..`, a symbolic link and a hard link alike.
        let sub = d.join("sub");
        std::fs::create_dir_all(&sub).unwrap();
        assert!(out.write(&sub.join("../project.toml"), b"x").is_err());
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&input, d.join("link.toml")).unwrap();
            assert!(out.write(&d.join("link.toml"), b"x").is_err());
            std::fs::hard_link(&input, d.join("hard.toml")).unwrap();
            assert!(out.write(&d.join("hard.toml"), b"x").is_err());
        }
        assert_eq!(std::fs::read_to_string(&input).unwrap(), format!("# {WRITTEN_BY}\n"));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_foreign_file_is_refused_unless_forced_and_colinears_own_are_replaced() {
        let d = dir("foreign");
        let mine = d.join("notes.csv");
        std::fs::write(&mine, "my notes\n").unwrap();
        let e = Outputs::default().write(&mine, b"new").unwrap_err().to_string();
        assert!(e.contains("notes.csv: exists and was not written by colinear"), "{e}");
        assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my notes\n");
        Outputs::new(Vec::new(), true).write(&mine, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&mine).unwrap(), "new");
        // Written by colinear (a mark at the start, or at the end of a
        // large file), or empty: replaced.
        let ours = d.join("ours.csv");
        std::fs::write(&ours, format!("# {WRITTEN_BY} generate\na\n")).unwrap();
        Outputs::default().write(&ours, b"1").unwrap();
        let big = d.join("big.json");
        let mut text = "x".repeat(1 << 20);
        text.push_str("\"schema\":\"colinear.bal-covariance/1\"}");
        std::fs::write(&big, text).unwrap();
        Outputs::default().write(&big, b"2").unwrap();
        let empty = d.join("empty.txt");
        std::fs::write(&empty, "").unwrap();
        Outputs::default().write(&empty, b"3").unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn one_run_names_a_file_once_and_claims_before_it_writes() {
        let d = dir("twice");
        let out = Outputs::default();
        out.claim(&d.join("r.json")).unwrap();
        let e = out.claim(&d.join("./r.json")).unwrap_err().to_string();
        assert!(e.contains("named for two outputs"), "{e}");
        out.write(&d.join("r.json"), b"1").unwrap();
        assert!(out.write(&d.join("r.json"), b"1").is_err());
        let e = out.write(&d.join("none/r.json"), b"1").unwrap_err().to_string();
        assert!(e.contains("the output's directory"), "{e}");
        let e = out.write(&d, b"1").unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn links_keep_their_node_and_devices_are_streamed_to() {
        let d = dir("links");
        let target = d.join("target.json");
        std::fs::write(&target, "").unwrap();
        let link = d.join("link.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        Outputs::default().write(&link, b"through").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "through");
        Outputs::default().write(Path::new("/dev/null"), b"gone").unwrap();
        assert!(
            !std::fs::metadata("/dev/null").unwrap().file_type().is_file(),
            "the node is left alone"
        );
        std::os::unix::fs::symlink(d.join("missing"), d.join("dangling")).unwrap();
        assert!(Outputs::default().write(&d.join("dangling"), b"x").is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
