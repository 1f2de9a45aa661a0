//! What every CSV reader shares: a header of known column names (any case,
//! any order; an unknown name is an error, as an unknown TOML field is),
//! `#` comment lines, trimmed fields, and rows whose field count must equal
//! the header's — a decimal-comma file (`102,P1,-99,5,-94,3`) is refused, not
//! read as other numbers. Rows are streamed through one reused record.

use crate::{FormatError, Location};
use std::path::Path;

/// Parses a decimal number, refusing NaN and infinities.
pub(crate) fn parse_finite(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// A CSV table being read: its header and the reader positioned after it.
pub(crate) struct Table<'a> {
    path: &'a Path,
    headers: Vec<String>,
    reader: csv::Reader<&'a [u8]>,
    record: csv::StringRecord,
    /// The whole text, for [`Table::split`].
    text: &'a str,
    /// Lines before the reader's text (a part of the body after a split).
    line_offset: usize,
}

/// The current row of a [`Table`].
pub(crate) struct Row<'t> {
    /// 1-based line in the file.
    pub line: usize,
    record: &'t csv::StringRecord,
    path: &'t Path,
}

impl<'a> Table<'a> {
    /// Reads the header of `text`; every column must be one of `known`
    /// (lower case) and each of `required` must be present.
    pub fn open(text: &'a str, path: &'a Path, known: &[&str], required: &[&str]) -> Result<Self, FormatError> {
        // Fields are trimmed as they are read (`Row::text`): the csv crate's
        // own trimming allocates a new record for every row.
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .flexible(true)
            .from_reader(text.as_bytes());
        let headers: Vec<String> = reader
            .headers()
            .map_err(|e| FormatError::Syntax {
                at: Location {
                    path: path.to_path_buf(),
                    line: Some(1),
                },
                message: e.to_string(),
            })?
            .iter()
            .map(|h| h.trim().to_ascii_lowercase())
            .collect();
        // The header is the first line that is not a comment.
        let header_line = 1 + text.lines().take_while(|l| l.trim_start().starts_with('#')).count();
        let at = Location {
            path: path.to_path_buf(),
            line: Some(header_line),
        };
        if let Some(missing) = required.iter().find(|r| !headers.iter().any(|h| h == *r)) {
            // Say what the header is: nothing, or one column that holds
            // another separator (#29: "found photo;point;x;y").
            let found = match headers.as_slice() {
                [] => "the file holds no header (it is empty or only comments)".to_string(),
                [one] if one.contains(';') || one.contains('\t') => format!(
                    "found one column {one:?}: the separator is {}, and colinear's tables are comma-separated",
                    if one.contains(';') { "';'" } else { "a tab" }
                ),
                _ => format!("found {}", headers.join(", ")),
            };
            return Err(FormatError::Syntax {
                at,
                message: format!(
                    "header must name the columns {} (column {missing} missing; {found})",
                    required.join(", "),
                ),
            });
        }
        if let Some(unknown) = headers.iter().find(|h| !known.contains(&h.as_str())) {
            return Err(FormatError::Syntax {
                at,
                message: format!("unknown column {unknown:?} (known: {})", known.join(", ")),
            });
        }
        if let Some((i, h)) = headers.iter().enumerate().find(|(i, h)| headers[..*i].contains(h)) {
            return Err(FormatError::Syntax {
                at,
                message: format!("column {h:?} appears twice (column {})", i + 1),
            });
        }
        Ok(Table {
            path,
            headers,
            reader,
            record: csv::StringRecord::new(),
            text,
            line_offset: 0,
        })
    }

    /// The rows after the header as tables of whole lines, about `bytes`
    /// long each, in file order, each reporting the file's line numbers —
    /// for reading the parts in parallel. A text with quotes is one part
    /// (a quoted field may hold a line break).
    pub fn split(self, bytes: usize) -> Vec<Table<'a>> {
        let mut body = self.reader.position().byte() as usize;
        let text = self.text;
        // With CRLF the header ends at its `\r`: the body starts past the `\n`.
        if body > 0 && text.as_bytes().get(body - 1) == Some(&b'\r') && text.as_bytes().get(body) == Some(&b'\n') {
            body += 1;
        }
        let at_line_start = body == 0 || text.as_bytes().get(body - 1) == Some(&b'\n');
        if text.as_bytes().contains(&b'"') || body > text.len() || !at_line_start {
            return vec![self];
        }
        let mut parts = Vec::new();
        let (mut start, mut line) = (body, text[..body].bytes().filter(|&b| b == b'\n').count());
        while start < text.len() {
            let end = match text.as_bytes()[(start + bytes).min(text.len())..]
                .iter()
                .position(|&b| b == b'\n')
            {
                Some(k) => (start + bytes).min(text.len()) + k + 1,
                None => text.len(),
            };
            let chunk = &text[start..end];
            let reader = csv::ReaderBuilder::new()
                .has_headers(false)
                .comment(Some(b'#'))
                .flexible(true)
                .from_reader(chunk.as_bytes());
            parts.push(Table {
                path: self.path,
                headers: self.headers.clone(),
                reader,
                record: csv::StringRecord::new(),
                text: chunk,
                line_offset: line,
            });
            line += chunk.bytes().filter(|&b| b == b'\n').count();
            start = end;
        }
        parts
    }

    /// The file line of the record the csv crate places at `p`. Its
    /// position is where the previous record ended: before the blank and
    /// comment lines it skipped, and, with CRLF line ends, on the `\n` of
    /// the previous line (it ends a record at the `\r`). The record's own
    /// line is past those.
    fn record_line(&self, p: &csv::Position) -> usize {
        let bytes = self.text.as_bytes();
        let (mut at, mut line) = (p.byte() as usize, p.line() as usize);
        while at < bytes.len() {
            match bytes[at] {
                b'\n' => line += 1,
                b'\r' => {}
                b'#' if at == 0 || bytes[at - 1] == b'\n' || bytes[at - 1] == b'\r' => {
                    match bytes[at..].iter().position(|&b| b == b'\n') {
                        Some(k) => {
                            at += k + 1;
                            line += 1;
                            continue;
                        }
                        None => break,
                    }
                }
                _ => break,
            }
            at += 1;
        }
        self.line_offset + line
    }

    /// The position of a column (lower-case name), if the header has it.
    pub fn col(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// The next row, `None` at the end; a row with another number of fields
    /// than the header is an error naming its line.
    pub fn next_row(&mut self) -> Result<Option<Row<'_>>, FormatError> {
        let more = self
            .reader
            .read_record(&mut self.record)
            .map_err(|e| FormatError::Syntax {
                at: Location {
                    path: self.path.to_path_buf(),
                    line: e.position().map(|p| self.record_line(p)),
                },
                message: e.to_string(),
            })?;
        if !more {
            return Ok(None);
        }
        // The csv crate gives a last line that is a comment without its
        // line end as a record of one empty field: it is the comment it is.
        if self.record.len() == 1 && self.record[0].trim().is_empty() {
            let mut next = csv::StringRecord::new();
            if !self.reader.read_record(&mut next).unwrap_or(true) {
                return Ok(None);
            }
        }
        let line = self
            .record
            .position()
            .map(|p| self.record_line(p))
            .unwrap_or(self.line_offset);
        let (got, want) = (self.record.len(), self.headers.len());
        if got != want {
            let hint = if got > want { " (decimal comma?)" } else { "" };
            return Err(FormatError::Syntax {
                at: Location {
                    path: self.path.to_path_buf(),
                    line: Some(line),
                },
                message: format!("line {line} has {got} fields, the header {want}{hint}"),
            });
        }
        Ok(Some(Row {
            line,
            record: &self.record,
            path: self.path,
        }))
    }
}

impl Row<'_> {
    /// Where the row is.
    pub fn at(&self) -> Location {
        Location {
            path: self.path.to_path_buf(),
            line: Some(self.line),
        }
    }

    /// The trimmed text of column `c`, `None` when the column is absent or
    /// the field empty.
    pub fn text(&self, c: Option<usize>) -> Option<&str> {
        c.and_then(|c| self.record.get(c))
            .map(str::trim)
            .filter(|s| !s.is_empty())
    }

    /// A required text field.
    pub fn required(&self, c: Option<usize>, name: &str) -> Result<&str, FormatError> {
        self.text(c).ok_or_else(|| FormatError::Syntax {
            at: self.at(),
            message: format!("missing column {name}"),
        })
    }

    /// An optional finite number: `Ok(None)` when the field is empty,
    /// an error naming the entry when it is not a finite number.
    pub fn number(
        &self,
        c: Option<usize>,
        entry: &'static str,
        id: &str,
        name: &str,
    ) -> Result<Option<f64>, FormatError> {
        match self.text(c) {
            None => Ok(None),
            Some(raw) => parse_finite(raw).map(Some).ok_or_else(|| FormatError::InvalidValue {
                at: self.at(),
                entry,
                id: id.to_string(),
                field: name.to_string(),
                problem: format!("{raw:?} is not a finite number"),
            }),
        }
    }

    /// A required finite number.
    pub fn required_number(
        &self,
        c: Option<usize>,
        entry: &'static str,
        id: &str,
        name: &str,
    ) -> Result<f64, FormatError> {
        self.number(c, entry, id, name)?.ok_or_else(|| FormatError::Syntax {
            at: self.at(),
            message: format!("{entry} {id}: missing column {name}"),
        })
    }

    /// An error about one field of this row's entry.
    pub fn invalid(&self, entry: &'static str, id: &str, field: &str, problem: impl Into<String>) -> FormatError {
        FormatError::InvalidValue {
            at: self.at(),
            entry,
            id: id.to_string(),
            field: field.to_string(),
            problem: problem.into(),
        }
    }

    /// Numbers of several columns that must be given all or none:
    /// `Ok(None)` when every one is empty.
    pub fn all_or_none<const N: usize>(
        &self,
        cols: [Option<usize>; N],
        names: [&str; N],
        entry: &'static str,
        id: &str,
    ) -> Result<Option<[f64; N]>, FormatError> {
        let given = cols.iter().filter(|c| self.text(**c).is_some()).count();
        if given == 0 {
            return Ok(None);
        }
        if given != N {
            return Err(self.invalid(entry, id, &names.join(", "), "must be given all or none"));
        }
        let mut v = [0.0; N];
        for k in 0..N {
            v[k] = self.required_number(cols[k], entry, id, names[k])?;
        }
        Ok(Some(v))
    }
}

/// The ids of a table seen so far and their lines: an id given twice is
/// an error naming both lines, never a row that silently wins.
#[derive(Default)]
pub(crate) struct UniqueIds {
    seen: std::collections::HashMap<String, usize>,
}

impl UniqueIds {
    /// Notes `id` of `entry` at `row`; an error if it was given before.
    pub fn insert(&mut self, row: &Row<'_>, entry: &'static str, id: &str) -> Result<(), FormatError> {
        match self.seen.insert(id.to_string(), row.line) {
            Some(first) => {
                self.seen.insert(id.to_string(), first);
                Err(FormatError::Duplicate {
                    at: row.at(),
                    entry,
                    id: id.to_string(),
                    first_line: first,
                })
            }
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Table;
    use std::path::Path;

    /// A last line that is a comment without its line end (a table edited
    /// by hand after colinear wrote its mark) ends the table.
    #[test]
    fn a_last_comment_without_its_line_end_is_a_comment() {
        let path = Path::new("t.csv");
        for text in ["a,b\n1,2\n# written by colinear", "a,b\n1,2\n# note\n", "a,b\n1,2"] {
            let mut t = Table::open(text, path, &["a", "b"], &["a", "b"]).unwrap();
            assert_eq!(t.next_row().unwrap().unwrap().line, 2, "{text:?}");
            assert!(t.next_row().unwrap().is_none(), "{text:?}");
        }
    }

    /// A CRLF table splits into parts as a Unix one does (its header ends
    /// at the `\r`), and every part's rows keep the file's line numbers.
    #[test]
    fn crlf_tables_split_and_keep_their_lines() {
        for ends in ["\n", "\r\n"] {
            let mut text = format!("# a comment{ends}a,b{ends}");
            for i in 0..1000 {
                text.push_str(&format!("{i},x{ends}"));
            }
            let table = Table::open(&text, Path::new("t.csv"), &["a", "b"], &["a"]).unwrap();
            let mut parts = table.split(1000);
            assert!(parts.len() > 5, "{ends:?}: {} part(s)", parts.len());
            let mut next = 0;
            for part in &mut parts {
                while let Some(row) = part.next_row().unwrap() {
                    assert_eq!(row.text(Some(0)), Some(next.to_string().as_str()), "{ends:?}");
                    assert_eq!(row.line, next + 3, "{ends:?}: row {next}");
                    next += 1;
                }
            }
            assert_eq!(next, 1000);
        }
    }
}
