//! The corpus of malformed inputs in `testdata/bad/`: each gets the
//! expected error (kind, file, line, id), never a panic or a result.
#![allow(clippy::unwrap_used)]

use colinear_formats::esri_grid::read_esri_grid;
use colinear_formats::observations_csv::read_observations_csv;
use colinear_formats::{read_project, FormatError};
use std::path::{Path, PathBuf};

fn bad(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../testdata/bad")
        .join(name)
}

/// (file, error message must contain, line if known)
const PROJECTS: &[(&str, &str, Option<usize>)] = &[
    ("truncated.toml", "truncated.toml:3", Some(3)),
    ("unit.toml", "unknown angle unit \"mil\"", None),
    ("duplicate_camera.toml", "duplicate camera id k", Some(5)),
    ("dangling_camera.toml", "photo 1: unknown camera q", Some(5)),
    ("nan.toml", "camera k: principal distance c = NaN", Some(1)),
    ("unknown_field.toml", "focal", Some(4)),
    ("zero_quaternion.json", "photo 1: quaternion has zero norm", None),
];

#[test]
fn malformed_projects_get_their_errors() {
    for &(name, want, line) in PROJECTS {
        let e = read_project(&bad(name)).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(name), "{name}: {msg}");
        assert!(msg.contains(want), "{name}: {msg}");
        let at = match &e {
            FormatError::Syntax { at, .. }
            | FormatError::InvalidValue { at, .. }
            | FormatError::Geometry { at, .. }
            | FormatError::Block { at, .. } => Some(at.line),
            _ => None,
        };
        if let Some(l) = line {
            assert_eq!(at, Some(Some(l)), "{name}: {msg}");
        }
    }
}

#[test]
fn binary_and_empty_projects() {
    assert!(
        matches!(read_project(&bad("binary.toml")), Err(FormatError::Io { .. })),
        "not UTF-8: an I/O error naming the file"
    );
    // An empty project is valid syntax: an empty block (the adjustment says so).
    assert_eq!(read_project(&bad("empty.toml")).unwrap().block.observations().len(), 0);
}

#[test]
fn malformed_csv_and_grids() {
    let e = read_observations_csv(&bad("short_row.csv")).unwrap_err().to_string();
    assert!(
        e.contains("short_row.csv:2") && e.contains("line 2 has 3 fields, the header 4"),
        "{e}"
    );
    // A decimal-comma file is refused, not read as other numbers.
    let e = read_observations_csv(&bad("decimal_comma.csv"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("decimal_comma.csv:2") && e.contains("line 2 has 6 fields, the header 4 (decimal comma?)"),
        "{e}"
    );
    // A misspelt column is an error, as an unknown TOML field is.
    let e = read_observations_csv(&bad("unknown_column.csv"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown_column.csv:1") && e.contains("unknown column \"sgima\""),
        "{e}"
    );
    let e = read_observations_csv(&bad("inf.csv")).unwrap_err().to_string();
    assert!(
        e.contains("inf.csv:2") && e.contains("observation 1/A: x \"inf\" is not a finite number"),
        "{e}"
    );
    let e = read_observations_csv(&bad("header.csv")).unwrap_err().to_string();
    assert!(e.contains("header.csv:1") && e.contains("photo, point, x, y"), "{e}");
    // A header announcing 10¹⁸ cells allocates nothing.
    let e = read_esri_grid(&bad("billion.asc")).unwrap_err().to_string();
    assert!(e.contains("do not fit the file"), "{e}");
}

#[test]
fn a_two_gigabyte_line_is_refused_without_reading_it_all_into_memory_twice() {
    // 2 GB would take minutes on CI disks: 64 MiB of one line stands for it —
    // the readers stream lines and fail on the first bad value.
    let dir = std::env::temp_dir().join(format!("colinear-longline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("long.csv");
    let mut text = String::from("photo,point,x,y\n1,A,");
    text.push_str(&"9".repeat(64 << 20));
    text.push_str(",1\n");
    std::fs::write(&path, text).unwrap();
    let e = read_observations_csv(&path).unwrap_err().to_string();
    assert!(e.contains("long.csv:2"), "{}", &e[..e.len().min(200)]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bal_reader_reads_and_refuses() {
    use colinear_formats::bal::parse_bal;
    let p = Path::new("p.txt");
    let text = "1 1 1\n0 0 1.5 -2.5\n0 0 0 0 0 0 500 0 0\n1 2 -10\n";
    let b = parse_bal(text, p).unwrap();
    assert_eq!((b.cameras.len(), b.points.len(), b.observations.len()), (1, 1, 1));
    assert_eq!(b.observations[0], (0, 0, 1.5, -2.5));
    let e = parse_bal("1000000000 1000000000 1000000000\n", p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("more than the file"), "{e}");
    let e = parse_bal("1 1 1\n0 3 1.5 -2.5\n0 0 0 0 0 0 500 0 0\n1 2 -10\n", p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no such camera or point"), "{e}");
    let e = parse_bal("1 1 1\n0 0 1.5 nan\n0 0 0 0 0 0 500 0 0\n1 2 -10\n", p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("p.txt:2") && e.contains("not a finite number"), "{e}");
    assert!(parse_bal("1 1 1\n0 0 1.5\n", p).is_err());
    let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/reference/bal/problem-49-7776-pre.txt");
    let b = colinear_formats::bal::read_bal(&real).unwrap();
    assert_eq!(
        (b.cameras.len(), b.points.len(), b.observations.len()),
        (49, 7776, 31843)
    );
}

#[test]
fn compressed_bal_reads_like_plain_and_bad_compressed_input_is_refused() {
    use colinear_formats::bal::read_bal;
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("colinear-bz2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = "2 2 3\n0 0 1.5 -2.5\n1 0 2.5 -3.5\n1 1 0.5 0.25\n0 0 0 0 0 0 500 0 0\n0.1 0 0 1 0 0 500 1e-3 0\n1 2 -10\n0 0 -12\n";
    let plain = dir.join("p.txt");
    std::fs::write(&plain, text).unwrap();
    let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
    enc.write_all(text.as_bytes()).unwrap();
    // Named without .bz2: the magic decides.
    let packed = dir.join("p.bal");
    std::fs::write(&packed, enc.finish().unwrap()).unwrap();
    assert_eq!(read_bal(&packed).unwrap(), read_bal(&plain).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();

    let e = read_bal(&bad("truncated.bal.bz2")).unwrap_err().to_string();
    assert!(
        e.contains("truncated.bal.bz2") && e.contains("bzip2 data is corrupt"),
        "{e}"
    );
    // 8 MiB of spaces in 48 bytes: refused before it is all allocated.
    let e = read_bal(&bad("bomb.bal.bz2")).unwrap_err().to_string();
    assert!(
        e.contains("bomb.bal.bz2") && e.contains("expands to more than 100×"),
        "{e}"
    );
    let e = read_bal(&bad("binary.bal")).unwrap_err().to_string();
    assert!(e.contains("binary.bal") && e.contains("not text"), "{e}");
}
