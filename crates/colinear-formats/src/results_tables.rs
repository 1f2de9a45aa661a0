//! The per-photo, per-point and per-observation results of a large block
//! as columnar Parquet files beside the results JSON (`docs/results.md`):
//! one row per entity, one column per quantity, ids dictionary-encoded —
//! pandas (`read_parquet`) and polars (`read_parquet`) read them directly,
//! and a 10,000-photo block's tables take a fraction of its JSON's size.
//! Written with the `parquet` crate of arrow-rs (no compression codecs: the
//! values are doubles that barely compress), each file atomically.

use crate::{FormatError, Outputs};
use colinear_geometry::AngleUnit;
use colinear_photogrammetry::adjust::AdjustedRotation;
use colinear_photogrammetry::adjust::Adjustment;
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use parquet::schema::types::ColumnPath;
use std::path::Path;
use std::sync::Arc;

/// One column of a table.
enum Values {
    Text(Vec<ByteArray>),
    Real(Vec<f64>),
    /// Absent values are nulls (a standardised residual where the
    /// observation is not controlled, a check difference of a tie point).
    OptionalReal(Vec<Option<f64>>),
    Integer(Vec<i64>),
    Flag(Vec<bool>),
}

struct Column {
    name: String,
    values: Values,
}

/// A text column; the strings are copied into one buffer that every value
/// shares (an allocation per row cost more than the encoding).
fn text<'s>(name: &str, v: impl Iterator<Item = &'s str>) -> Column {
    let (mut buf, mut ends) = (Vec::new(), Vec::new());
    for s in v {
        buf.extend_from_slice(s.as_bytes());
        ends.push(buf.len());
    }
    let all = bytes::Bytes::from(buf);
    let mut start = 0;
    let values = ends
        .into_iter()
        .map(|end| {
            let value = ByteArray::from(all.slice(start..end));
            start = end;
            value
        })
        .collect();
    Column {
        name: name.into(),
        values: Values::Text(values),
    }
}

fn real(name: impl Into<String>, v: impl Iterator<Item = f64>) -> Column {
    Column {
        name: name.into(),
        values: Values::Real(v.collect()),
    }
}

fn optional(name: &str, v: impl Iterator<Item = Option<f64>>) -> Column {
    Column {
        name: name.into(),
        values: Values::OptionalReal(v.collect()),
    }
}

fn parquet_error(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> FormatError + '_ {
    move |e| FormatError::Parquet {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes the columns as one Parquet file (row groups of a million rows).
fn write_table(path: &Path, name: &str, columns: Vec<Column>, outputs: &Outputs) -> Result<(), FormatError> {
    let err = parquet_error(path);
    let mut message = format!("message {name} {{\n");
    for c in &columns {
        let ty = match c.values {
            Values::Text(_) => "REQUIRED BYTE_ARRAY",
            Values::Real(_) => "REQUIRED DOUBLE",
            Values::OptionalReal(_) => "OPTIONAL DOUBLE",
            Values::Integer(_) => "REQUIRED INT64",
            Values::Flag(_) => "REQUIRED BOOLEAN",
        };
        let logical = if matches!(c.values, Values::Text(_)) {
            " (UTF8)"
        } else {
            ""
        };
        message.push_str(&format!("  {ty} {}{logical};\n", c.name));
    }
    message.push('}');
    let schema = Arc::new(parse_message_type(&message).map_err(&err)?);
    // Dictionaries for the ids only (doubles would be hashed for nothing),
    // statistics per column chunk only.
    let mut props = WriterProperties::builder()
        .set_created_by(format!("colinear {}", env!("CARGO_PKG_VERSION")))
        // The mark the output policy looks for in the footer.
        .set_key_value_metadata(Some(vec![parquet::file::metadata::KeyValue::new(
            crate::WRITTEN_BY.to_string(),
            env!("CARGO_PKG_VERSION").to_string(),
        )]))
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::Chunk);
    for c in &columns {
        if matches!(c.values, Values::Text(_)) {
            props = props.set_column_dictionary_enabled(ColumnPath::from(c.name.as_str()), true);
        }
    }
    let props = Arc::new(props.build());
    let mut buf = Vec::new();
    let mut writer = SerializedFileWriter::new(&mut buf, schema, props).map_err(&err)?;
    let rows = columns.first().map_or(0, |c| match &c.values {
        Values::Text(v) => v.len(),
        Values::Real(v) => v.len(),
        Values::OptionalReal(v) => v.len(),
        Values::Integer(v) => v.len(),
        Values::Flag(v) => v.len(),
    });
    const GROUP: usize = 1 << 20;
    let mut start = 0;
    loop {
        let end = (start + GROUP).min(rows);
        let mut group = writer.next_row_group().map_err(&err)?;
        for c in &columns {
            let mut col = group.next_column().map_err(&err)?.ok_or_else(|| FormatError::Parquet {
                path: path.to_path_buf(),
                message: format!("column {} missing from the schema", c.name),
            })?;
            match &c.values {
                Values::Text(v) => {
                    col.typed::<ByteArrayType>()
                        .write_batch(&v[start..end], None, None)
                        .map_err(&err)?;
                }
                Values::Real(v) => {
                    col.typed::<DoubleType>()
                        .write_batch(&v[start..end], None, None)
                        .map_err(&err)?;
                }
                Values::Integer(v) => {
                    col.typed::<Int64Type>()
                        .write_batch(&v[start..end], None, None)
                        .map_err(&err)?;
                }
                Values::Flag(v) => {
                    col.typed::<BoolType>()
                        .write_batch(&v[start..end], None, None)
                        .map_err(&err)?;
                }
                Values::OptionalReal(v) => {
                    let part = &v[start..end];
                    let present: Vec<f64> = part.iter().flatten().copied().collect();
                    let levels: Vec<i16> = part.iter().map(|x| i16::from(x.is_some())).collect();
                    col.typed::<DoubleType>()
                        .write_batch(&present, Some(&levels), None)
                        .map_err(&err)?;
                }
            }
            col.close().map_err(&err)?;
        }
        group.close().map_err(&err)?;
        start = end;
        if start >= rows {
            break;
        }
    }
    writer.close().map_err(&err)?;
    outputs.write(path, &buf)
}

/// The file names of the three tables of `RESULTS` (`NAME.results.json` →
/// `NAME.photos.parquet`, …).
pub fn table_paths(results: &Path) -> [std::path::PathBuf; 3] {
    let name = results
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name
        .strip_suffix(".results.json")
        .or_else(|| name.strip_suffix(".json"))
        .unwrap_or(&name)
        .to_string();
    ["photos", "points", "observations"].map(|t| results.with_file_name(format!("{stem}.{t}.parquet")))
}

/// Writes the photos, points and observations tables of an adjustment
/// beside `results`; angles in `unit`. Returns the three paths.
pub fn write_result_tables(
    results: &Path,
    a: &Adjustment,
    unit: AngleUnit,
    outputs: &Outputs,
) -> Result<[std::path::PathBuf; 3], FormatError> {
    let paths = table_paths(results);
    for p in &paths {
        outputs.check(p)?;
    }
    // The three files are independent: written side by side.
    let (photos, (points, observations)) = rayon::join(
        || photos_table(&paths[0], a, unit, outputs),
        || {
            rayon::join(
                || points_table(&paths[1], a, outputs),
                || observations_table(&paths[2], a, outputs),
            )
        },
    );
    photos?;
    points?;
    observations?;
    Ok(paths)
}

fn photos_table(path: &Path, a: &Adjustment, unit: AngleUnit, outputs: &Outputs) -> Result<(), FormatError> {
    let kind = a.rotation;
    let names: Vec<&str> = ["X0", "Y0", "Z0"]
        .into_iter()
        .chain(kind.param_names().iter().copied())
        .collect();
    let is_angle = |i: usize| i >= 3 && kind != AdjustedRotation::Quaternion;
    // As the JSON converts: values and standard deviations through the
    // unit, covariances by the unit's factor.
    let conv = |i: usize, v: f64| if is_angle(i) { unit.from_rad(v) } else { v };
    let scale = |i: usize| conv(i, 1.0);
    let n = names.len();
    let mut cols = vec![text("id", a.photos.iter().map(|p| p.id.as_str()))];
    let value = |p: &colinear_photogrammetry::adjust::PhotoResult, i: usize| {
        if i < 3 {
            p.centre_in_object[i]
        } else {
            p.rotation[i - 3]
        }
    };
    for (i, name) in names.iter().enumerate() {
        cols.push(real(*name, a.photos.iter().map(|p| conv(i, value(p, i)))));
    }
    for (i, name) in names.iter().enumerate() {
        cols.push(real(
            format!("s{name}"),
            a.photos.iter().map(|p| conv(i, p.covariance[(i, i)].max(0.0).sqrt())),
        ));
    }
    for i in 0..n {
        for j in i + 1..n {
            cols.push(real(
                format!("cov_{}_{}", names[i], names[j]),
                a.photos.iter().map(|p| p.covariance[(i, j)] * scale(i) * scale(j)),
            ));
        }
    }
    write_table(path, "photos", cols, outputs)
}

fn points_table(path: &Path, a: &Adjustment, outputs: &Outputs) -> Result<(), FormatError> {
    let pts = &a.points;
    let axis = ["X", "Y", "Z"];
    let mut cols = vec![
        text("id", pts.iter().map(|p| p.id.as_str())),
        text("role", pts.iter().map(|p| p.role.name())),
    ];
    for (k, name) in axis.iter().enumerate() {
        cols.push(real(*name, pts.iter().map(|p| p.point_in_object[k])));
    }
    for (k, name) in axis.iter().enumerate() {
        cols.push(real(
            format!("s{name}"),
            pts.iter().map(|p| p.covariance[(k, k)].max(0.0).sqrt()),
        ));
    }
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        cols.push(real(
            format!("cov_{}_{}", axis[i], axis[j]),
            pts.iter().map(|p| p.covariance[(i, j)]),
        ));
    }
    cols.push(Column {
        name: "rays".into(),
        values: Values::Integer(pts.iter().map(|p| p.rays as i64).collect()),
    });
    for (k, name) in axis.iter().enumerate() {
        cols.push(optional(
            &format!("d{name}"),
            pts.iter().map(|p| p.check_difference.map(|d| d[k])),
        ));
    }
    write_table(path, "points", cols, outputs)
}

fn observations_table(path: &Path, a: &Adjustment, outputs: &Outputs) -> Result<(), FormatError> {
    let obs = &a.observations;
    let cols = vec![
        text("photo", obs.iter().map(|o| o.photo.as_str())),
        text("point", obs.iter().map(|o| o.point.as_str())),
        real("x", obs.iter().map(|o| o.xy_in_photo.x)),
        real("y", obs.iter().map(|o| o.xy_in_photo.y)),
        real("vx", obs.iter().map(|o| o.v.x)),
        real("vy", obs.iter().map(|o| o.v.y)),
        real("r_x", obs.iter().map(|o| o.redundancy[0])),
        real("r_y", obs.iter().map(|o| o.redundancy[1])),
        optional("w_x", obs.iter().map(|o| o.standardized[0])),
        optional("w_y", obs.iter().map(|o| o.standardized[1])),
        Column {
            name: "flagged".into(),
            values: Values::Flag(obs.iter().map(|o| o.flagged).collect()),
        },
    ];
    write_table(path, "observations", cols, outputs)
}

/// Calls `row` with the values of `columns` (doubles or text, in the order
/// asked) of every row of the table at `path`, streaming; a column the
/// table lacks, or of another type, is an error naming the file.
pub fn for_each_row(
    path: &Path,
    columns: &[&str],
    mut row: impl FnMut(&[TableValue<'_>]) -> Result<(), FormatError>,
) -> Result<(), FormatError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let err = parquet_error(path);
    let (file, _) = crate::input_file::open_input(path, crate::InputKind::Results)?;
    let reader = SerializedFileReader::new(file).map_err(&err)?;
    let schema = reader.metadata().file_metadata().schema_descr();
    let names: Vec<String> = (0..schema.num_columns())
        .map(|i| schema.column(i).name().to_string())
        .collect();
    let index: Vec<usize> = columns
        .iter()
        .map(|c| {
            names.iter().position(|n| n == c).ok_or_else(|| FormatError::Parquet {
                path: path.to_path_buf(),
                message: format!("no column {c}"),
            })
        })
        .collect::<Result<_, _>>()?;
    for r in reader.get_row_iter(None).map_err(&err)? {
        let r = r.map_err(&err)?;
        let fields: Vec<&Field> = r.get_column_iter().map(|(_, f)| f).collect();
        let mut values = Vec::with_capacity(columns.len());
        for (&i, c) in index.iter().zip(columns) {
            values.push(match fields.get(i) {
                Some(Field::Double(v)) => TableValue::Real(*v),
                Some(Field::Null) => TableValue::Real(f64::NAN),
                Some(Field::Str(s)) => TableValue::Text(s),
                _ => {
                    return Err(FormatError::Parquet {
                        path: path.to_path_buf(),
                        message: format!("column {c} is not of doubles or text"),
                    })
                }
            });
        }
        row(&values)?;
    }
    Ok(())
}

/// A value of a table row ([`for_each_row`]); a null is a NaN.
#[derive(Debug, Clone, Copy)]
pub enum TableValue<'a> {
    /// A double.
    Real(f64),
    /// Text (an id, a role).
    Text(&'a str),
}

impl TableValue<'_> {
    /// The double, or NaN for text.
    pub fn real(&self) -> f64 {
        match self {
            TableValue::Real(v) => *v,
            TableValue::Text(_) => f64::NAN,
        }
    }

    /// The text, or "" for a double.
    pub fn text(&self) -> &str {
        match self {
            TableValue::Text(s) => s,
            TableValue::Real(_) => "",
        }
    }
}
