//! The one CSV reader of the project: demonstrations (`behavior::demos`) and the evaluation's
//! GOALS.csv and TRAJ.csv (`shared_intent::eval::data`) all go through it, so that every
//! malformed file is reported the same way: the file, the line and, for a value, the column.
//!
//! It only reads text; what the columns mean, and which are required, is the caller's. Each
//! caller turns a [`CsvError`] into its own error type (the variants carry the path and line
//! separately so nothing has to be re-parsed from a message).

use std::io::Read;
use std::path::{Path, PathBuf};

/// How a file is read; the defaults are those of the demonstration files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CsvOptions {
    /// Accept rows with fewer (or more) fields than the header. A short row is then refused
    /// only when a column it lacks is asked for ([`Row::cell`]), naming that column.
    pub flexible: bool,
    /// Lines starting with this byte are skipped (`#` for the evaluation files).
    pub comment: Option<u8>,
}

/// Why a CSV file could not be read: an I/O failure, or a problem on one line.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: line {line}: {problem}")]
    Line {
        path: PathBuf,
        /// 1-based line of the file (the header is line 1).
        line: u64,
        problem: LineProblem,
    },
}

/// What is wrong on a line, without the file and line (which [`CsvError::Line`] holds).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineProblem {
    /// Not well-formed CSV (the csv crate's own description: field counts, quoting).
    #[error("{0}")]
    Malformed(String),
    #[error("field {field} is not UTF-8 text (invalid byte at index {index} of the field)")]
    NotUtf8 { field: usize, index: usize },
    #[error("row has {fields} fields but the header has {header} (column `{column}` missing)")]
    MissingField {
        column: String,
        fields: usize,
        header: usize,
    },
    #[error("column `{column}` is empty")]
    Empty { column: String },
    #[error("column `{column}`: {text:?} is not a number")]
    NotANumber { column: String, text: String },
    #[error("column `{column}`: value {text} is not finite (NaN or infinite)")]
    NotFinite { column: String, text: String },
}

impl CsvError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            CsvError::Io { path, .. } | CsvError::Line { path, .. } => path,
        }
    }

    fn from_csv(e: csv::Error, path: &Path) -> Self {
        let line = e.position().map_or(0, |p| p.line());
        let message = e.to_string();
        let problem = match e.into_kind() {
            csv::ErrorKind::Io(source) => {
                return CsvError::Io {
                    path: path.to_path_buf(),
                    source,
                }
            }
            csv::ErrorKind::Utf8 { err, .. } => LineProblem::NotUtf8 {
                field: err.field() + 1,
                index: err.valid_up_to(),
            },
            _ => LineProblem::Malformed(message),
        };
        CsvError::Line {
            path: path.to_path_buf(),
            line,
            problem,
        }
    }
}

/// A CSV file with a header row, read one record at a time into one reused buffer; fields
/// are trimmed.
pub struct CsvTable<R> {
    reader: csv::Reader<R>,
    origin: PathBuf,
    header: Vec<String>,
    record: csv::StringRecord,
}

impl CsvTable<std::fs::File> {
    /// Opens `path` and reads its header.
    pub fn open(path: &Path, options: CsvOptions) -> Result<Self, CsvError> {
        let file = std::fs::File::open(path).map_err(|source| CsvError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_reader(file, path, options)
    }
}

impl<R: Read> CsvTable<R> {
    /// Reads the header from `reader`; `origin` names the source in errors. An empty input
    /// gives an empty header (the caller says what it expected).
    pub fn from_reader(reader: R, origin: &Path, options: CsvOptions) -> Result<Self, CsvError> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(options.flexible)
            .comment(options.comment)
            .from_reader(reader);
        let header = reader
            .headers()
            .map_err(|e| CsvError::from_csv(e, origin))?
            .iter()
            .map(str::to_string)
            .collect();
        Ok(Self {
            reader,
            origin: origin.to_path_buf(),
            header,
            record: csv::StringRecord::new(),
        })
    }

    /// The header's fields, trimmed, as written.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// The source named in errors.
    pub fn origin(&self) -> &Path {
        &self.origin
    }

    /// The next record, `None` at the end of the file.
    pub fn next_row(&mut self) -> Result<Option<Row<'_>>, CsvError> {
        match self.reader.read_record(&mut self.record) {
            Ok(true) => Ok(Some(Row {
                line: self.record.position().map_or(0, |p| p.line()),
                record: &self.record,
                header_len: self.header.len(),
                origin: &self.origin,
            })),
            Ok(false) => Ok(None),
            Err(e) => Err(CsvError::from_csv(e, &self.origin)),
        }
    }
}

/// One record of a [`CsvTable`], with the checks every loader needs on its fields.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    line: u64,
    record: &'a csv::StringRecord,
    header_len: usize,
    origin: &'a Path,
}

impl<'a> Row<'a> {
    /// The 1-based file line of this record.
    pub fn line(&self) -> u64 {
        self.line
    }

    /// Number of fields in this record.
    pub fn len(&self) -> usize {
        self.record.len()
    }

    /// True when the record has no fields at all.
    pub fn is_empty(&self) -> bool {
        self.record.is_empty()
    }

    /// True when every field is empty (a blank or comma-only line).
    pub fn is_blank(&self) -> bool {
        self.record.iter().all(str::is_empty)
    }

    /// An error about this line, for checks only the caller can make.
    pub fn error(&self, problem: LineProblem) -> CsvError {
        CsvError::Line {
            path: self.origin.to_path_buf(),
            line: self.line,
            problem,
        }
    }

    /// Field `i` (named `column` in errors): `None` when it is empty; an error when the row
    /// is shorter than the header and lacks it.
    pub fn cell(&self, i: usize, column: &str) -> Result<Option<&'a str>, CsvError> {
        match self.record.get(i) {
            Some(s) if !s.is_empty() => Ok(Some(s)),
            Some(_) => Ok(None),
            None if self.record.len() < self.header_len => {
                Err(self.error(LineProblem::MissingField {
                    column: column.to_string(),
                    fields: self.record.len(),
                    header: self.header_len,
                }))
            }
            None => Ok(None),
        }
    }

    /// Field `i` as text, refusing an empty or missing field.
    pub fn text(&self, i: usize, column: &str) -> Result<&'a str, CsvError> {
        self.cell(i, column)?.ok_or_else(|| {
            self.error(LineProblem::Empty {
                column: column.to_string(),
            })
        })
    }

    /// Field `i` as a finite number; `None` when it is empty.
    pub fn number(&self, i: usize, column: &str) -> Result<Option<f64>, CsvError> {
        let Some(s) = self.cell(i, column)? else {
            return Ok(None);
        };
        let v: f64 = s.parse().map_err(|_| {
            self.error(LineProblem::NotANumber {
                column: column.to_string(),
                text: s.to_string(),
            })
        })?;
        if !v.is_finite() {
            return Err(self.error(LineProblem::NotFinite {
                column: column.to_string(),
                text: s.to_string(),
            }));
        }
        Ok(Some(v))
    }

    /// Field `i` as a finite number, refusing an empty or missing field.
    pub fn required_number(&self, i: usize, column: &str) -> Result<f64, CsvError> {
        self.number(i, column)?.ok_or_else(|| {
            self.error(LineProblem::Empty {
                column: column.to_string(),
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str, options: CsvOptions) -> CsvTable<&[u8]> {
        CsvTable::from_reader(text.as_bytes(), Path::new("f.csv"), options).unwrap()
    }

    #[test]
    fn reads_trimmed_fields_with_their_lines() {
        let mut t = table("a, b\n1, 2\n3,x\n", CsvOptions::default());
        assert_eq!(t.header(), ["a", "b"]);
        let r = t.next_row().unwrap().unwrap();
        assert_eq!((r.line(), r.required_number(1, "b").unwrap()), (2, 2.0));
        let r = t.next_row().unwrap().unwrap();
        assert_eq!(r.line(), 3);
        let e = r.required_number(1, "b").unwrap_err().to_string();
        assert_eq!(e, "f.csv: line 3: column `b`: \"x\" is not a number");
        assert!(t.next_row().unwrap().is_none());
    }

    #[test]
    fn refuses_non_finite_missing_and_empty_fields_naming_them() {
        let mut t = table(
            "a,b\ninf,1\n5\n,1\n",
            CsvOptions {
                flexible: true,
                comment: None,
            },
        );
        let r = t.next_row().unwrap().unwrap();
        let e = r.number(0, "a").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("`a`") && e.contains("not finite"));
        let r = t.next_row().unwrap().unwrap();
        let e = r.number(1, "b").unwrap_err().to_string();
        assert!(
            e.contains("line 3") && e.contains("2 (column `b` missing)"),
            "{e}"
        );
        let r = t.next_row().unwrap().unwrap();
        assert_eq!(r.number(0, "a").unwrap(), None);
        assert!(r
            .text(0, "a")
            .unwrap_err()
            .to_string()
            .ends_with("is empty"));
    }

    #[test]
    fn strict_tables_refuse_ragged_rows_and_skip_comments() {
        let mut t = table(
            "a,b\n# note\n1,2,3\n",
            CsvOptions {
                flexible: false,
                comment: Some(b'#'),
            },
        );
        match t.next_row() {
            // (csv counts the lines it parses, the comment line is not one of them.)
            Err(CsvError::Line {
                line: 2,
                problem: LineProblem::Malformed(_),
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let Err(e) = CsvTable::open(Path::new("/nonexistent/x.csv"), CsvOptions::default()) else {
            panic!("opened a missing file");
        };
        assert!(matches!(e, CsvError::Io { .. }));
        assert_eq!(e.path(), Path::new("/nonexistent/x.csv"));
    }
}
