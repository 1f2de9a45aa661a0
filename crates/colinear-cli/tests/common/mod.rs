//! What the command-line tests share: the binary, the repository, a fresh
//! directory, a run and its standard error.
#![allow(dead_code, clippy::unwrap_used)]

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn colinear() -> Command {
    Command::new(env!("CARGO_BIN_EXE_colinear"))
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// An empty directory for test `name` of file `file`.
pub fn tmpdir(file: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("colinear-{file}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `colinear ARGS…`, run to its end.
pub fn run(args: &[&dyn AsRef<OsStr>]) -> Output {
    let mut c = colinear();
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The run failed with `status`, its message holding `what`, and no panic.
pub fn fails_with(o: &Output, status: i32, what: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(status), "{e}");
    assert!(e.contains(what), "{what:?} not in {e}");
    assert!(!e.contains("panicked"), "{e}");
}

/// The text model of testdata/colmap copied into `dir/model`.
pub fn colmap_text_model(dir: &Path) -> PathBuf {
    let model = dir.join("model");
    std::fs::create_dir_all(&model).unwrap();
    for f in ["cameras.txt", "images.txt", "points3D.txt", "frames.txt", "rigs.txt"] {
        std::fs::copy(repo().join("testdata/colmap/text").join(f), model.join(f)).unwrap();
    }
    model
}
