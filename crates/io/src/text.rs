//! Text formats: TOML (the camera configuration) and numeric CSV (measured transients, focus
//! distances), with errors that name the file and the line.

use crate::error::{FormatError, IoError};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Reads and parses a TOML file into `T`. Errors: `FILE: cannot read: …`,
/// `FILE: line N: MESSAGE` (one line).
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T, IoError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| IoError::new(path, format!("cannot read: {e}")))?;
    parse_toml(&text, path)
}

/// Parses TOML text into `T`; `origin` names it in errors (`ORIGIN: line N: MESSAGE`).
pub fn parse_toml<T: DeserializeOwned>(text: &str, origin: &Path) -> Result<T, IoError> {
    toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        let msg = e.message().replace('\n', " ");
        IoError::new(
            origin,
            match line {
                Some(l) => format!("line {l}: {msg}"),
                None => msg,
            },
        )
    })
}

/// Serialises `value` as TOML text.
pub fn to_toml_string<T: Serialize>(value: &T) -> Result<String, FormatError> {
    toml::to_string(value).map_err(FormatError::new)
}

/// Where comments may start in a CSV line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CsvComments {
    /// `#` starts a comment anywhere; the rest of the line is ignored.
    Anywhere,
    /// Only lines whose first non-blank character is `#` are comments.
    LineStart,
}

/// The layout of a numeric CSV file. Blank lines are always skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CsvFormat {
    /// Column separator; `None`: one value per line (the whole line is the value).
    pub delimiter: Option<char>,
    /// Comment rule.
    pub comments: CsvComments,
    /// Whether a first line that is not numeric is a header (skipped, kept in
    /// [`NumericCsv::header`]).
    pub header: bool,
}

impl CsvFormat {
    /// Comma-separated columns, `#` comments anywhere, an optional header line
    /// (e.g. `t_s,p_lc_dpt,rms_waves`).
    pub const COLUMNS: Self = Self {
        delimiter: Some(','),
        comments: CsvComments::Anywhere,
        header: true,
    };
    /// One value per line, comment lines start with `#`, no header.
    pub const ONE_PER_LINE: Self = Self {
        delimiter: None,
        comments: CsvComments::LineStart,
        header: false,
    };
}

/// One data line.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRow {
    /// 1-based line number in the file.
    pub line: usize,
    /// The line as parsed: trimmed, without its comment.
    pub text: String,
    /// Its values, in column order (any count; callers check the columns they need).
    pub values: Vec<f64>,
}

/// A parsed numeric CSV file.
#[derive(Debug, Clone, PartialEq)]
pub struct NumericCsv {
    /// The file (or the origin given to [`parse_numeric_csv`]).
    pub path: PathBuf,
    /// The header's column names, if the file has one.
    pub header: Option<Vec<String>>,
    /// The data lines in file order.
    pub rows: Vec<CsvRow>,
}

/// What is wrong with a CSV file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CsvProblem {
    /// The file could not be read (the operating system's message).
    Read(String),
    /// A field of a data line is not a number; `text` is the line as parsed.
    NotANumber {
        /// The line, trimmed, without its comment.
        text: String,
    },
}

/// A CSV error at a line (0: the file as a whole).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct CsvError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number; 0 for the file as a whole.
    pub line: usize,
    /// What is wrong.
    pub problem: CsvProblem,
}

impl CsvError {
    fn describe(&self) -> String {
        match &self.problem {
            CsvProblem::Read(m) => format!("{}: cannot read: {m}", self.path.display()),
            CsvProblem::NotANumber { text } => format!(
                "{}:{}: not a number in {text:?}",
                self.path.display(),
                self.line
            ),
        }
    }
}

/// Reads a numeric CSV file (see [`parse_numeric_csv`]).
pub fn read_numeric_csv(path: &Path, format: &CsvFormat) -> Result<NumericCsv, CsvError> {
    let text = std::fs::read_to_string(path).map_err(|e| CsvError {
        path: path.to_owned(),
        line: 0,
        problem: CsvProblem::Read(e.to_string()),
    })?;
    parse_numeric_csv(&text, path, format)
}

/// Parses numeric CSV text; `origin` names it in errors. Every data line must consist of
/// numbers (Rust's `f64` syntax, so `NaN` and `inf` parse: callers check finiteness).
pub fn parse_numeric_csv(
    text: &str,
    origin: &Path,
    format: &CsvFormat,
) -> Result<NumericCsv, CsvError> {
    let mut out = NumericCsv {
        path: origin.to_owned(),
        header: None,
        rows: Vec::new(),
    };
    for (i, raw) in text.lines().enumerate() {
        let line = match format.comments {
            CsvComments::Anywhere => raw.split('#').next().unwrap_or("").trim(),
            CsvComments::LineStart => raw.trim(),
        };
        if line.is_empty() || (format.comments == CsvComments::LineStart && line.starts_with('#')) {
            continue;
        }
        let fields: Vec<&str> = match format.delimiter {
            Some(d) => line.split(d).map(str::trim).collect(),
            None => vec![line],
        };
        match fields.iter().map(|f| f.parse::<f64>()).collect() {
            Ok(values) => out.rows.push(CsvRow {
                line: i + 1,
                text: line.to_owned(),
                values,
            }),
            Err(_) if format.header && out.rows.is_empty() && out.header.is_none() => {
                out.header = Some(fields.iter().map(|f| f.to_string()).collect());
            }
            Err(_) => {
                return Err(CsvError {
                    path: origin.to_owned(),
                    line: i + 1,
                    problem: CsvProblem::NotANumber {
                        text: line.to_owned(),
                    },
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[derive(Debug, PartialEq, serde::Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields)]
    struct Lens {
        aperture_mm: f64,
    }

    #[derive(Debug, PartialEq, serde::Deserialize, serde::Serialize)]
    struct Config {
        lens: Lens,
    }

    #[test]
    fn toml_errors_name_the_file_and_the_line_on_one_line() {
        let c: Config = parse_toml("[lens]\naperture_mm = 2\n", Path::new("l.toml")).unwrap();
        assert_eq!(c.lens.aperture_mm, 2.0);
        let e = parse_toml::<Config>("[lens]\naperture_mmm = 2\n", Path::new("l.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("l.toml: line 2: ") && e.contains("aperture_mmm"),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
        let text = to_toml_string(&c).unwrap();
        assert_eq!(parse_toml::<Config>(&text, Path::new("x")).unwrap(), c);
        let e = read_toml::<Config>(Path::new("/nonexistent/l.toml")).unwrap_err();
        assert!(e.message.starts_with("cannot read: "), "{e}");
    }

    #[test]
    fn csv_columns_with_header_and_comments() {
        let t = "t_s, p_lc_dpt # header\n\n# note\n0, 5.6\n1.5,2 # mid\n";
        let csv = parse_numeric_csv(t, Path::new("m.csv"), &CsvFormat::COLUMNS).unwrap();
        assert_eq!(csv.header, Some(vec!["t_s".into(), "p_lc_dpt".into()]));
        assert_eq!(csv.rows.len(), 2);
        assert_eq!(
            (csv.rows[1].line, &csv.rows[1].values[..]),
            (5, &[1.5, 2.0][..])
        );
        let e = parse_numeric_csv("t,p\n0,1\n0.5,x\n", Path::new("m.csv"), &CsvFormat::COLUMNS)
            .unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(e.to_string(), "m.csv:3: not a number in \"0.5,x\"");
        // A second non-numeric line is not a header.
        let e = parse_numeric_csv("a\nb\n", Path::new("m.csv"), &CsvFormat::COLUMNS).unwrap_err();
        assert_eq!(e.line, 2);
    }

    #[test]
    fn csv_one_value_per_line() {
        let t = "# focus\n0.1\n  0.2  \n\nNaN\n";
        let csv = parse_numeric_csv(t, Path::new("f.csv"), &CsvFormat::ONE_PER_LINE).unwrap();
        assert_eq!(
            csv.rows.iter().map(|r| r.line).collect::<Vec<_>>(),
            [2, 3, 5]
        );
        assert_eq!(csv.rows[1].text, "0.2");
        assert!(csv.rows[2].values[0].is_nan());
        for bad in ["focus_m\n0.1\n", "0.1 # m\n", "0.1,0.2\n"] {
            let e =
                parse_numeric_csv(bad, Path::new("f.csv"), &CsvFormat::ONE_PER_LINE).unwrap_err();
            assert_eq!(e.line, 1, "{bad:?}");
        }
        let e =
            read_numeric_csv(Path::new("/nonexistent.csv"), &CsvFormat::ONE_PER_LINE).unwrap_err();
        assert!(matches!(e.problem, CsvProblem::Read(_)) && e.line == 0);
    }
}
