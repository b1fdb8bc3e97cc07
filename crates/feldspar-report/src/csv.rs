//! A tiny CSV writer.
//!
//! Numbers are written with Rust's default `Display` for `f64`, which is the
//! shortest text that parses back to exactly the same value (`0.1` stays
//! `0.1`, `1e-7` is written `0.0000001`, non-finite values are written `NaN`,
//! `inf` and `-inf`). Text cells are quoted per RFC 4180 only when needed.
//! Lines end with `\n`. Files are written atomically.

use std::fmt::Write as _;
use std::path::Path;

use crate::{atomic, ReportError};

/// One CSV cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A floating-point number, written with `{}` (exact round trip).
    Num(f64),
    /// An integer.
    Int(i64),
    /// Text, quoted if it contains a comma, quote, or line break.
    Text(String),
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<f32> for Cell {
    fn from(v: f32) -> Self {
        Cell::Num(f64::from(v))
    }
}

impl From<i64> for Cell {
    fn from(v: i64) -> Self {
        Cell::Int(v)
    }
}

impl From<i32> for Cell {
    fn from(v: i32) -> Self {
        Cell::Int(i64::from(v))
    }
}

impl From<u32> for Cell {
    fn from(v: u32) -> Self {
        Cell::Int(i64::from(v))
    }
}

impl From<usize> for Cell {
    fn from(v: usize) -> Self {
        // Counts beyond i64::MAX do not occur in practice; saturate rather than wrap.
        Cell::Int(i64::try_from(v).unwrap_or(i64::MAX))
    }
}

impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Text(v.to_owned())
    }
}

impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::Text(v)
    }
}

/// A CSV table held in memory: a header and rows, validated when written.
///
/// ```no_run
/// use feldspar_report::csv::{Cell, CsvTable};
/// let mut t = CsvTable::new(["strain_percent", "stress_mpa", "phase"]);
/// t.push_row([Cell::from(0.01), Cell::from(12.5), Cell::from("loading")]);
/// t.write(std::path::Path::new("curve.csv")).unwrap();
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsvTable {
    /// Column names.
    pub header: Vec<String>,
    /// Rows; each must have as many cells as `header`.
    pub rows: Vec<Vec<Cell>>,
}

impl CsvTable {
    /// An empty table with the given column names.
    pub fn new<I, S>(header: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        CsvTable {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (its length is checked by [`CsvTable::write`]).
    pub fn push_row<I, C>(&mut self, row: I)
    where
        I: IntoIterator<Item = C>,
        C: Into<Cell>,
    {
        self.rows.push(row.into_iter().map(Into::into).collect());
    }

    /// The table as CSV text; `path` is only used to name the file in errors.
    pub fn to_csv_string(&self, path: &Path) -> Result<String, ReportError> {
        let ncol = self.header.len();
        if ncol == 0 {
            return Err(ReportError::invalid(path, "CSV header has no columns"));
        }
        let mut out = String::with_capacity(16 * ncol * (self.rows.len() + 1));
        push_line(&mut out, self.header.iter().map(|h| CellRef::Text(h)));
        for (i, row) in self.rows.iter().enumerate() {
            if row.len() != ncol {
                return Err(ReportError::mismatch(
                    path,
                    format!("CSV row {i}"),
                    ncol,
                    row.len(),
                ));
            }
            push_line(&mut out, row.iter().map(CellRef::from));
        }
        Ok(out)
    }

    /// Writes the table to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        let text = self.to_csv_string(path)?;
        atomic::write_atomic(path, text.as_bytes())
    }
}

/// Writes numeric columns (all of the same length) under `header` atomically.
///
/// This is the common case of a time series: `write_columns(p, &["t", "f"], &[&t, &f])`.
pub fn write_columns(path: &Path, header: &[&str], columns: &[&[f64]]) -> Result<(), ReportError> {
    if header.is_empty() {
        return Err(ReportError::invalid(path, "CSV header has no columns"));
    }
    if columns.len() != header.len() {
        return Err(ReportError::mismatch(
            path,
            "number of CSV columns vs header",
            header.len(),
            columns.len(),
        ));
    }
    let nrow = columns[0].len();
    for (name, col) in header.iter().zip(columns) {
        if col.len() != nrow {
            return Err(ReportError::mismatch(
                path,
                format!("CSV column '{name}'"),
                nrow,
                col.len(),
            ));
        }
    }
    let mut out = String::with_capacity(20 * header.len() * (nrow + 1));
    push_line(&mut out, header.iter().map(|h| CellRef::Text(h)));
    for r in 0..nrow {
        push_line(&mut out, columns.iter().map(|c| CellRef::Num(c[r])));
    }
    atomic::write_atomic(path, out.as_bytes())
}

/// A borrowed cell, so headers and rows share one formatter.
enum CellRef<'a> {
    Num(f64),
    Int(i64),
    Text(&'a str),
}

impl<'a> From<&'a Cell> for CellRef<'a> {
    fn from(c: &'a Cell) -> Self {
        match c {
            Cell::Num(v) => CellRef::Num(*v),
            Cell::Int(v) => CellRef::Int(*v),
            Cell::Text(s) => CellRef::Text(s),
        }
    }
}

fn push_line<'a>(out: &mut String, cells: impl Iterator<Item = CellRef<'a>>) {
    for (i, c) in cells.enumerate() {
        if i > 0 {
            out.push(',');
        }
        match c {
            CellRef::Num(v) => {
                let _ = write!(out, "{v}");
            }
            CellRef::Int(v) => {
                let _ = write!(out, "{v}");
            }
            CellRef::Text(s) => push_text(out, s),
        }
    }
    out.push('\n');
}

fn push_text(out: &mut String, s: &str) {
    if s.contains([',', '"', '\n', '\r']) {
        out.push('"');
        for ch in s.chars() {
            if ch == '"' {
                out.push('"');
            }
            out.push(ch);
        }
        out.push('"');
    } else {
        out.push_str(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TestDir;
    use std::fs;

    #[test]
    fn table_round_trips_floats_exactly() {
        let dir = TestDir::new("csv_table");
        let p = dir.path().join("t.csv");
        let vals: [f64; 6] = [0.1, 1.0 / 3.0, -2.5e-12, 6.02214076e23, 1e-7, 0.0];
        let mut t = CsvTable::new(["i", "value", "note"]);
        for (i, v) in vals.iter().enumerate() {
            t.push_row([Cell::from(i), Cell::from(*v), Cell::from("plain")]);
        }
        t.write(&p).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("i,value,note"));
        for (i, line) in lines.enumerate() {
            let parts: Vec<&str> = line.split(',').collect();
            assert_eq!(parts[0].parse::<usize>().unwrap(), i);
            assert_eq!(
                parts[1].parse::<f64>().unwrap().to_bits(),
                vals[i].to_bits()
            );
            assert_eq!(parts[2], "plain");
        }
    }

    #[test]
    fn text_is_quoted_when_needed() {
        let mut t = CsvTable::new(["a,b", "c"]);
        t.push_row([Cell::from("say \"hi\""), Cell::Int(-3)]);
        let s = t.to_csv_string(Path::new("x.csv")).unwrap();
        assert_eq!(s, "\"a,b\",c\n\"say \"\"hi\"\"\",-3\n");
    }

    #[test]
    fn ragged_rows_are_errors() {
        let dir = TestDir::new("csv_ragged");
        let p = dir.path().join("bad.csv");
        let mut t = CsvTable::new(["a", "b"]);
        t.push_row([1.0, 2.0]);
        t.push_row([1.0]);
        let err = t.write(&p).unwrap_err();
        assert!(matches!(
            err,
            ReportError::LengthMismatch {
                expected: 2,
                got: 1,
                ..
            }
        ));
        assert!(err.to_string().contains("bad.csv"));
        assert!(!p.exists());
    }

    #[test]
    fn columns_writer_checks_lengths() {
        let dir = TestDir::new("csv_cols");
        let p = dir.path().join("c.csv");
        write_columns(&p, &["x", "y"], &[&[1.0, 2.0], &[3.5, f64::NAN]]).unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "x,y\n1,3.5\n2,NaN\n");
        let err = write_columns(&p, &["x", "y"], &[&[1.0, 2.0], &[3.0]]).unwrap_err();
        assert!(matches!(err, ReportError::LengthMismatch { .. }));
        let err = write_columns(&p, &["x", "y"], &[&[1.0]]).unwrap_err();
        assert!(matches!(err, ReportError::LengthMismatch { .. }));
    }
}
