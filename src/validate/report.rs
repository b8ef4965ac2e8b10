//! The validation table: one row per compared quantity, written as CSV and Markdown.

use std::fmt::Write as _;
use std::path::Path;

use thiserror::Error;

/// Error writing the table.
///
/// # Examples
///
/// ```
/// use myolattice::validate::{ReportError, Table};
/// let dir = tempfile::tempdir().unwrap();
/// // The parent folder is a file: the error names the path it could not write.
/// let blocker = dir.path().join("file");
/// std::fs::write(&blocker, "x").unwrap();
/// let path = blocker.join("table.csv");
/// let e = Table::default().write_csv(&path).unwrap_err();
/// assert!(matches!(e, ReportError::Io { .. } | ReportError::Csv { .. }));
/// assert!(e.to_string().starts_with(&path.display().to_string()));
/// ```
#[derive(Debug, Error)]
pub enum ReportError {
    /// A file could not be written.
    #[error("{path}")]
    Io {
        /// File.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The CSV writer failed.
    #[error("{path}")]
    Csv {
        /// File.
        path: String,
        /// Why.
        #[source]
        source: csv::Error,
    },
}

/// The acceptance bound of a check.
///
/// # Examples
///
/// ```
/// use myolattice::validate::Bound;
/// let b = Bound::Within(38.0, 45.0);
/// assert_eq!(b.holds(Some(38.0)), Some(true)); // inclusive ends
/// assert_eq!(b.holds(Some(45.5)), Some(false));
/// assert_eq!(b.holds(Some(f64::NAN)), Some(false)); // NaN never passes
/// assert_eq!(b.holds(None), Some(false)); // not measured fails
/// assert_eq!(Bound::None.holds(Some(1.0)), None); // information only
/// assert_eq!(Bound::AtMost(0.05).text(), "<= 0.05");
/// assert_eq!(b.text(), "[38, 45]");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum Bound {
    /// No bound: the row is information.
    None,
    /// value ≤ limit.
    AtMost(f64),
    /// value ≥ limit.
    AtLeast(f64),
    /// lo ≤ value ≤ hi.
    Within(f64, f64),
    /// A bound that is not a number range: its text and whether it holds.
    Holds(String, bool),
}

impl Bound {
    /// Whether `value` satisfies the bound (`None` for an information row).
    pub fn holds(&self, value: Option<f64>) -> Option<bool> {
        let ok = |f: &dyn Fn(f64) -> bool| Some(value.is_some_and(|v| v.is_finite() && f(v)));
        match self {
            Bound::None => None,
            Bound::AtMost(l) => ok(&|v| v <= *l),
            Bound::AtLeast(l) => ok(&|v| v >= *l),
            Bound::Within(lo, hi) => ok(&|v| *lo <= v && v <= *hi),
            Bound::Holds(_, b) => Some(*b && value.is_some()),
        }
    }

    /// ASCII text of the bound (`<= 0.05`, `>= 8`, `[38, 45]`).
    pub fn text(&self) -> String {
        match self {
            Bound::None => String::new(),
            Bound::AtMost(l) => format!("<= {l}"),
            Bound::AtLeast(l) => format!(">= {l}"),
            Bound::Within(lo, hi) => format!("[{lo}, {hi}]"),
            Bound::Holds(t, _) => t.clone(),
        }
    }
}

/// The outcome of a check.
///
/// # Examples
///
/// ```
/// use myolattice::validate::{Bound, Check, Status};
/// let c = |bound| Check::new("x", "q", "", Some(1.0), "", bound);
/// assert_eq!(c(Bound::AtLeast(0.5)).status(), Status::Pass);
/// assert_eq!(c(Bound::AtLeast(2.0)).status(), Status::Fail);
/// assert_eq!(c(Bound::None).status(), Status::Info);
/// assert_eq!(Status::Fail.as_str(), "FAIL");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Within its bound.
    Pass,
    /// Outside its bound, or not measured.
    Fail,
    /// No bound.
    Info,
}

impl Status {
    /// `PASS`, `FAIL` or `INFO`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Pass => "PASS",
            Status::Fail => "FAIL",
            Status::Info => "INFO",
        }
    }
}

/// One row of the validation table.
///
/// # Examples
///
/// ```
/// use myolattice::validate::{Bound, Check, Status};
/// let row = Check::new("block.fl_peak", "peak force error", "F_max", Some(0.01), "OpenSim", Bound::AtMost(0.05));
/// assert_eq!(row.status(), Status::Pass);
/// // Part of the measurement failed: the row fails whatever its value, and keeps both notes.
/// let row = row.with_note("hold settled").incomplete("one length missing");
/// assert_eq!(row.status(), Status::Fail);
/// assert_eq!(row.note, "hold settled; one length missing");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// Stable identifier, e.g. `block.fl_total_error`.
    pub id: String,
    /// What is compared.
    pub quantity: String,
    /// Unit of `value`.
    pub unit: String,
    /// The myolattice value; `None` when it could not be measured.
    pub value: Option<f64>,
    /// The reference it is compared with (OpenSim equivalent or in-vivo figure), as text.
    pub reference: String,
    /// The acceptance bound on `value`.
    pub bound: Bound,
    /// Anything the reader should know (protocol errors, unsettled holds).
    pub note: String,
    /// False when part of the measurement failed (a bounded row then fails whatever its value).
    pub complete: bool,
}

impl Check {
    /// A row without note.
    pub fn new(
        id: &str,
        quantity: &str,
        unit: &str,
        value: Option<f64>,
        reference: impl Into<String>,
        bound: Bound,
    ) -> Self {
        Self {
            id: id.into(),
            quantity: quantity.into(),
            unit: unit.into(),
            value,
            reference: reference.into(),
            bound,
            note: String::new(),
            complete: true,
        }
    }

    /// The same row marked incomplete (part of its measurement failed) with a note.
    pub fn incomplete(mut self, note: impl AsRef<str>) -> Self {
        self.complete = false;
        self.with_note(note)
    }

    /// The same row with a note appended.
    pub fn with_note(mut self, note: impl AsRef<str>) -> Self {
        let note = note.as_ref();
        if !note.is_empty() {
            if !self.note.is_empty() {
                self.note.push_str("; ");
            }
            self.note.push_str(note);
        }
        self
    }

    /// Pass, fail or info. A bounded row whose value is missing fails.
    pub fn status(&self) -> Status {
        match self.bound.holds(self.value) {
            None => Status::Info,
            Some(true) if self.complete => Status::Pass,
            Some(true) => Status::Fail,
            Some(false) => Status::Fail,
        }
    }
}

/// `v` with `digits` significant digits (plain notation between 1e-3 and 1e6).
///
/// # Examples
///
/// ```
/// use myolattice::validate::significant;
/// assert_eq!(significant(std::f64::consts::PI, 4), "3.142");
/// assert_eq!(significant(1234.5678, 3), "1235"); // no fewer digits than the integer part
/// assert_eq!(significant(0.0012345, 2), "0.0012");
/// assert_eq!(significant(6.02e23, 3), "6.02e23"); // scientific outside [1e-3, 1e6)
/// // The text parses back to v within half a unit of the last digit.
/// let v = 0.123456;
/// let back: f64 = significant(v, 3).parse().unwrap();
/// assert!((back - v).abs() <= 0.5e-3);
/// ```
pub fn significant(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..6).contains(&mag) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// The validation table.
///
/// # Examples
/// ```
/// use myolattice::validate::{Bound, Check, Table};
/// let t = Table { checks: vec![
///     Check::new("a", "force error", "F_max", Some(0.02), "OpenSim", Bound::AtMost(0.05)),
///     Check::new("b", "rise time", "ms", Some(80.0), "OpenSim 60 ms", Bound::Within(51.0, 69.0)),
/// ]};
/// assert_eq!(t.failures().len(), 1);
/// assert!(t.to_markdown().contains("| force error (F_max) | 0.02000 | OpenSim | ≤ 0.05 | PASS |"));
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// The rows, in order.
    pub checks: Vec<Check>,
}

/// The columns of [`Table::write_csv`], in order.
const CSV_HEADER: [&str; 9] = [
    "id",
    "quantity",
    "unit",
    "myolattice",
    "reference",
    "bound",
    "status",
    "complete",
    "note",
];

impl Table {
    /// Rows that fail.
    pub fn failures(&self) -> Vec<&Check> {
        self.checks
            .iter()
            .filter(|c| c.status() == Status::Fail)
            .collect()
    }

    /// Rows that pass.
    pub fn passes(&self) -> Vec<&Check> {
        self.checks
            .iter()
            .filter(|c| c.status() == Status::Pass)
            .collect()
    }

    /// Writes `id,quantity,unit,myolattice,reference,bound,status,complete,note`, one row per
    /// check; `myolattice` in full precision (empty when not measured), `complete` false when
    /// part of the measurement failed.
    ///
    /// # Failures
    /// [`ReportError`] when the file cannot be written.
    pub fn write_csv(&self, path: &Path) -> Result<(), ReportError> {
        let p = path.display().to_string();
        let csv_err = |source| ReportError::Csv {
            path: p.clone(),
            source,
        };
        let mut w = csv::Writer::from_path(path).map_err(csv_err)?;
        w.write_record(CSV_HEADER).map_err(csv_err)?;
        for c in &self.checks {
            let value = c.value.map(|v| v.to_string()).unwrap_or_default();
            w.write_record([
                c.id.as_str(),
                &c.quantity,
                &c.unit,
                &value,
                &c.reference,
                &c.bound.text(),
                c.status().as_str(),
                if c.complete { "true" } else { "false" },
                &c.note,
            ])
            .map_err(csv_err)?;
        }
        w.flush()
            .map_err(|source| ReportError::Io { path: p, source })
    }

    /// The table as Markdown: quantity (unit), myolattice, reference, bound, status, note.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from(
            "| quantity | myolattice | OpenSim / in-vivo reference | bound | status |\n|---|---|---|---|---|\n",
        );
        for c in &self.checks {
            let value = c
                .value
                .map(|v| significant(v, 4))
                .unwrap_or_else(|| "—".into());
            let bound = c
                .bound
                .text()
                .replace("<=", "≤")
                .replace(">=", "≥")
                .replace('|', "\\|");
            let unit = if c.unit.is_empty() {
                String::new()
            } else {
                format!(" ({})", c.unit)
            };
            let note = if c.note.is_empty() {
                String::new()
            } else {
                format!(" ({})", c.note)
            };
            let _ = writeln!(
                s,
                "| {}{} | {}{} | {} | {} | {} |",
                c.quantity.replace('|', "\\|"),
                unit,
                value,
                note.replace('|', "\\|"),
                c.reference.replace('|', "\\|"),
                if bound.is_empty() {
                    "—".into()
                } else {
                    bound
                },
                c.status().as_str()
            );
        }
        s
    }

    /// Writes [`Table::to_markdown`].
    ///
    /// # Failures
    /// [`ReportError::Io`].
    pub fn write_markdown(&self, path: &Path) -> Result<(), ReportError> {
        std::fs::write(path, self.to_markdown()).map_err(|source| ReportError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// A plain-text summary: counts and every failing row.
    pub fn summary(&self) -> String {
        let fails = self.failures();
        let mut s = format!(
            "{} checks: {} pass, {} fail, {} information rows\n",
            self.checks
                .iter()
                .filter(|c| c.status() != Status::Info)
                .count(),
            self.passes().len(),
            fails.len(),
            self.checks
                .iter()
                .filter(|c| c.status() == Status::Info)
                .count()
        );
        for c in fails {
            let v = c
                .value
                .map(|v| significant(v, 4))
                .unwrap_or_else(|| "not measured".into());
            let _ = writeln!(
                s,
                "  FAIL {}: {} = {} {} (bound {}; reference {}){}",
                c.id,
                c.quantity,
                v,
                c.unit,
                c.bound.text(),
                c.reference,
                if c.note.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", c.note)
                }
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        Table {
            checks: vec![
                Check::new(
                    "a.err",
                    "error, max",
                    "F_max",
                    Some(0.031),
                    "OpenSim",
                    Bound::AtMost(0.05),
                ),
                Check::new(
                    "a.rise",
                    "rise",
                    "deg",
                    Some(6.0),
                    "in vivo 6-12",
                    Bound::AtLeast(8.0),
                ),
                Check::new(
                    "a.pen",
                    "pennation",
                    "deg",
                    Some(40.0),
                    "40",
                    Bound::Within(38.0, 45.0),
                ),
                Check::new(
                    "a.opt",
                    "optimum",
                    "mm",
                    Some(2.5),
                    "OpenSim 0 mm",
                    Bound::Holds("interior maximum".into(), true),
                ),
                Check::new("a.gone", "not measured", "N", None, "x", Bound::AtMost(1.0))
                    .with_note("step 3: inverted"),
                Check::new("a.info", "F_max", "N", Some(2349.0), "", Bound::None),
                Check::new("a.part", "partial", "N", Some(0.0), "", Bound::AtMost(1.0))
                    .incomplete("l 0.5: inverted"),
            ],
        }
    }

    #[test]
    fn statuses_follow_the_bounds() {
        let s: Vec<_> = table().checks.iter().map(|c| c.status()).collect();
        use Status::*;
        assert_eq!(s, vec![Pass, Fail, Pass, Pass, Fail, Info, Fail]);
        assert_eq!(Bound::AtMost(1.0).holds(Some(f64::NAN)), Some(false));
        assert_eq!(Bound::Holds("x".into(), true).holds(None), Some(false));
    }

    #[test]
    fn csv_and_markdown_hold_every_row() {
        let dir = tempfile::tempdir().unwrap();
        let t = table();
        let csv_path = dir.path().join("t.csv");
        t.write_csv(&csv_path).unwrap();
        let mut r = csv::Reader::from_path(&csv_path).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(header, CSV_HEADER);
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(rows.len(), t.checks.len());
        for (row, c) in rows.iter().zip(&t.checks) {
            assert_eq!(&row[0], c.id);
            assert_eq!(&row[6], c.status().as_str());
            match c.value {
                Some(v) => assert_eq!(row[3].parse::<f64>().unwrap(), v),
                None => assert_eq!(&row[3], ""),
            }
        }
        // a quantity with a comma survives quoting
        assert_eq!(&rows[0][1], "error, max");
        assert_eq!(&rows[4][8], "step 3: inverted");
        assert_eq!(&rows[4][7], "true");
        assert_eq!(&rows[6][7], "false");
        assert_eq!(&rows[0][7], "true");
        let md_path = dir.path().join("t.md");
        t.write_markdown(&md_path).unwrap();
        let md = std::fs::read_to_string(&md_path).unwrap();
        assert_eq!(md.lines().count(), 2 + t.checks.len());
        assert!(
            md.contains("| rise (deg) | 6.000 | in vivo 6-12 | ≥ 8 | FAIL |"),
            "{md}"
        );
        assert!(
            md.contains("| not measured (N) | — (step 3: inverted) | x | ≤ 1 | FAIL |"),
            "{md}"
        );
        let summary = t.summary();
        assert!(
            summary.starts_with("6 checks: 3 pass, 3 fail, 1 information rows"),
            "{summary}"
        );
        assert!(summary.contains("FAIL a.gone"), "{summary}");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(significant(2023.456, 4), "2023");
        assert_eq!(significant(0.031234, 3), "0.0312");
        assert_eq!(significant(1.5e-5, 2), "1.5e-5");
        assert_eq!(significant(0.0, 3), "0");
    }

    #[test]
    fn unwritable_paths_name_the_file() {
        let e = table()
            .write_csv(Path::new("/nonexistent-dir/t.csv"))
            .unwrap_err();
        assert!(e.to_string().contains("/nonexistent-dir/t.csv"), "{e}");
        let e = table()
            .write_markdown(Path::new("/nonexistent-dir/t.md"))
            .unwrap_err();
        assert!(e.to_string().contains("/nonexistent-dir/t.md"), "{e}");
    }
}
