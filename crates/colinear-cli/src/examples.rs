//! The bundled examples (`examples/` of the repository), compiled into the
//! program so that an installed `colinear` (the binary or the Python
//! package) can write them anywhere without the clone:
//! `colinear example aerial -o DIR`, `colinear.examples.write("aerial", DIR)`.

use crate::Failure;
use std::path::{Path, PathBuf};

/// An example: its name, what it is, and its files (name, text).
pub struct Example {
    /// `aerial`, `pair`, `projection`, `line-scanner`.
    pub name: &'static str,
    /// One line for the listing.
    pub about: &'static str,
    /// The files, the project file first.
    pub files: &'static [(&'static str, &'static str)],
}

macro_rules! file {
    ($dir:literal, $name:literal) => {
        ($name, include_str!(concat!("../../../examples/", $dir, "/", $name)))
    };
}

/// Every bundled example.
pub const EXAMPLES: &[Example] = &[
    Example {
        name: "aerial",
        about: "2 strips x 5 photos, weighted control, check and tie points, no approximations (README)",
        files: &[
            file!("aerial", "project.toml"),
            file!("aerial", "observations.csv"),
            file!("aerial", "truth.csv"),
        ],
    },
    Example {
        name: "pair",
        about: "a stereo pair with weighted control, check and tie points",
        files: &[
            file!("pair", "project.toml"),
            file!("pair", "observations.csv"),
            file!("pair", "truth.csv"),
        ],
    },
    Example {
        name: "projection",
        about: "five ground points projected into a stereo pair (colinear project)",
        files: &[file!("projection", "project.toml"), file!("projection", "points.csv")],
    },
    Example {
        name: "line-scanner",
        about: "a three-line scanner flight, 2 strips of 40 s with GNSS/IMU records, control, check and tie points, and its truth",
        files: &[
            file!("line-scanner", "project.toml"),
            file!("line-scanner", "project.S1.trajectory.csv"),
            file!("line-scanner", "project.S2.trajectory.csv"),
            file!("line-scanner", "project.points.csv"),
            file!("line-scanner", "project.observations.csv"),
            file!("line-scanner", "project.truth.csv"),
        ],
    },
];

/// Writes example `name` into `dir` (created if needed) and returns the
/// path of its project file. A file there with other content is refused,
/// never replaced.
pub fn write_example(name: &str, dir: &Path, force: bool) -> Result<PathBuf, Failure> {
    let Some(example) = EXAMPLES.iter().find(|e| e.name == name) else {
        let names: Vec<&str> = EXAMPLES.iter().map(|e| e.name).collect();
        return Err(Failure::input(format!(
            "no example {name:?}; the examples are {}",
            names.join(", ")
        )));
    };
    std::fs::create_dir_all(dir).map_err(|e| Failure::input(format!("{}: {e}", dir.display())))?;
    // A file that holds the example already is left as it is; any other
    // goes through the output policy (a foreign one refused).
    let outputs = colinear_formats::Outputs::new(colinear_formats::recorded(), force);
    let mut to_write = Vec::new();
    for (file, text) in example.files {
        let path = dir.join(file);
        if std::fs::read(&path).is_ok_and(|old| old == text.as_bytes()) {
            continue;
        }
        outputs.claim(&path).map_err(Failure::input)?;
        to_write.push((path, text));
    }
    for (path, text) in to_write {
        outputs.write(&path, text.as_bytes()).map_err(Failure::input)?;
    }
    Ok(dir.join(example.files[0].0))
}

/// `colinear example [NAME] [-o DIR]`: lists the examples, or writes one.
pub fn run(name: Option<String>, output: PathBuf, force: bool) -> Result<(), Failure> {
    let Some(name) = name else {
        let width = EXAMPLES.iter().map(|e| e.name.len()).max().unwrap_or(0);
        for e in EXAMPLES {
            outln!("{:<width$}  {}", e.name, e.about);
        }
        return Ok(());
    };
    let project = write_example(&name, &output, force)?;
    outln!(
        "wrote {}; run: colinear adjust {}",
        project.display(),
        project.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_examples_are_the_repository_files_and_are_never_overwritten() {
        let dir = std::env::temp_dir().join(format!("colinear-example-{}", std::process::id()));
        let project = write_example("aerial", &dir, false).ok().unwrap();
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/aerial");
        for f in ["project.toml", "observations.csv", "truth.csv"] {
            assert_eq!(
                std::fs::read(dir.join(f)).unwrap(),
                std::fs::read(repo.join(f)).unwrap(),
                "{f}"
            );
        }
        assert!(colinear_formats::read_project(&project).is_ok());
        // Again: the same files, fine. A user's edit: refused and kept.
        write_example("aerial", &dir, false).ok().unwrap();
        std::fs::write(dir.join("truth.csv"), "mine").unwrap();
        let e = write_example("aerial", &dir, false).err().unwrap();
        assert!(
            e.message.contains("truth.csv: exists and was not written by colinear"),
            "{}",
            e.message
        );
        assert_eq!(std::fs::read_to_string(dir.join("truth.csv")).unwrap(), "mine");
        assert!(write_example("nope", &dir, false)
            .err()
            .unwrap()
            .message
            .contains("aerial, pair, projection"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
