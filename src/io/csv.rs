//! Minimal numeric CSV: a header line of column names, then rows of finite numbers. Errors say
//! the file, line and column.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub struct CsvError {
    pub source: String,
    pub line: usize,
    pub column: Option<String>,
    pub message: String,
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
pub struct Table {
    pub source: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// File line of each row (1-based), for messages about a row.
    pub lines: Vec<usize>,
}

impl Table {
    pub fn parse(text: &str, source: &str) -> Result<Table, CsvError> {
        let err = |line: usize, column: Option<String>, message: String| CsvError {
            source: source.to_string(),
            line,
            column,
            message,
        };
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

    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// Formats a float so that it reads back to the same value.
pub fn fmt_f64(v: f64) -> String {
    format!("{v:e}")
}
