//! Minimal numeric CSV: a header line of column names, then rows of finite numbers. Errors say
//! the file, line and column.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct CsvError {
    pub(crate) source: String,
    pub(crate) line: usize,
    pub(crate) column: Option<String>,
    pub(crate) message: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: ", self.source, self.line)?;
        if let Some(c) = &self.column {
            write!(f, "column '{c}': ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for CsvError {}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Table {
    pub(crate) source: String,
    pub(crate) header: Vec<String>,
    pub(crate) rows: Vec<Vec<f64>>,
    /// File line of each row (1-based), for messages about a row.
    pub(crate) lines: Vec<usize>,
}

impl Table {
    pub(crate) fn parse(text: &str, source: &str) -> Result<Table, CsvError> {
        let err = |line: usize, column: Option<String>, message: String| CsvError {
            source: source.to_string(),
            line,
            column,
            message,
        };
        // A byte-order mark, as spreadsheet programs write one, is not part of the header.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((h, header_line)) = lines.next() else {
            return Err(err(
                1,
                None,
                "the file is empty: expected a header line".into(),
            ));
        };
        let header: Vec<String> = header_line
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        for (i, name) in header.iter().enumerate() {
            if name.is_empty() {
                return Err(err(
                    h + 1,
                    None,
                    format!("header column {} is empty", i + 1),
                ));
            }
            if header[..i].contains(name) {
                return Err(err(
                    h + 1,
                    Some(name.clone()),
                    "appears twice in the header".into(),
                ));
            }
        }
        let mut rows = Vec::new();
        let mut row_lines = Vec::new();
        for (i, line) in lines {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != header.len() {
                return Err(err(
                    i + 1,
                    None,
                    format!(
                        "{} values, but the header has {} columns",
                        cells.len(),
                        header.len()
                    ),
                ));
            }
            let mut row = Vec::with_capacity(cells.len());
            for (c, cell) in cells.iter().enumerate() {
                match cell.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() => row.push(v),
                    Ok(_) => {
                        return Err(err(
                            i + 1,
                            Some(header[c].clone()),
                            format!("'{}' is not finite", cell.trim()),
                        ));
                    }
                    Err(_) => {
                        return Err(err(
                            i + 1,
                            Some(header[c].clone()),
                            format!("'{}' is not a number", cell.trim()),
                        ));
                    }
                }
            }
            rows.push(row);
            row_lines.push(i + 1);
        }
        Ok(Table {
            source: source.to_string(),
            header,
            rows,
            lines: row_lines,
        })
    }

    pub(crate) fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// The shortest decimal that reads back to the same value (`-3.9999999999999996`, `0`, `0.25`),
/// with an exponent only where plain digits would run long (`1e-300`, `6.02e23`).
pub(crate) fn fmt_f64(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::fmt_f64;

    #[test]
    fn numbers_are_short_and_read_back() {
        assert_eq!(fmt_f64(-3.9999999999999996), "-3.9999999999999996");
        assert_eq!(fmt_f64(0.0), "0");
        assert_eq!(fmt_f64(1.5), "1.5");
        assert_eq!(fmt_f64(1e-300), "1e-300");
        assert_eq!(fmt_f64(6.02e23), "6.02e23");
        let mut x = 0x1234_5678_9abc_def1u64;
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if v.is_finite() {
                assert_eq!(fmt_f64(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
            }
        }
    }
}
