//! Control-sequence CSV files: an optional header (e.g. `mu_x,mu_y,mu_z`), then one row
//! per step with one finite amplitude per control Hamiltonian.

use std::path::Path;

use thiserror::Error;

/// Everything that can be wrong with a controls file; one line each, naming the place.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlsError {
    #[error("{path}: cannot read: {reason}")]
    Io { path: String, reason: String },
    #[error("{path} line {line}: expected {expected} columns ({names}), found {found}")]
    Columns {
        path: String,
        line: u64,
        expected: usize,
        found: usize,
        names: String,
    },
    #[error("{path} line {line} column {column}: `{value}` is not a number")]
    NotNumber {
        path: String,
        line: u64,
        column: usize,
        value: String,
    },
    #[error("{path} line {line} column {column}: `{value}` is not finite")]
    NotFinite {
        path: String,
        line: u64,
        column: usize,
        value: String,
    },
    #[error("{path}: expected {expected} rows (one per step, T/Δt), found {found}")]
    Rows {
        path: String,
        expected: usize,
        found: usize,
    },
}

/// Parse controls from CSV text. `names` are the expected columns; `steps` the expected
/// number of rows. `path` is only used in messages.
pub fn parse_controls(
    text: &str,
    path: &str,
    names: &[&str],
    steps: usize,
) -> Result<Vec<Vec<f64>>, ControlsError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    // Rows beyond `steps` are counted for the message, not kept.
    let (mut rows, mut found) = (Vec::new(), 0usize);
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| ControlsError::Io {
            path: path.into(),
            reason: e.to_string(),
        })?;
        let line = record.position().map_or(i as u64 + 1, |p| p.line());
        if record.len() == 1 && record[0].is_empty() {
            continue;
        }
        // A first row with no numeric field is a header.
        if i == 0 && record.iter().all(|f| f.parse::<f64>().is_err()) {
            if record.len() != names.len() {
                return Err(ControlsError::Columns {
                    path: path.into(),
                    line,
                    expected: names.len(),
                    found: record.len(),
                    names: names.join(","),
                });
            }
            continue;
        }
        if record.len() != names.len() {
            return Err(ControlsError::Columns {
                path: path.into(),
                line,
                expected: names.len(),
                found: record.len(),
                names: names.join(","),
            });
        }
        let mut row = Vec::with_capacity(names.len());
        for (c, field) in record.iter().enumerate() {
            let v: f64 = field.parse().map_err(|_| ControlsError::NotNumber {
                path: path.into(),
                line,
                column: c + 1,
                value: field.into(),
            })?;
            if !v.is_finite() {
                return Err(ControlsError::NotFinite {
                    path: path.into(),
                    line,
                    column: c + 1,
                    value: field.into(),
                });
            }
            row.push(v);
        }
        found += 1;
        if rows.len() < steps {
            rows.push(row);
        }
    }
    if found != steps {
        return Err(ControlsError::Rows {
            path: path.into(),
            expected: steps,
            found,
        });
    }
    Ok(rows)
}

/// Read a controls file (see [`parse_controls`]).
pub fn read_controls(
    path: &Path,
    names: &[&str],
    steps: usize,
) -> Result<Vec<Vec<f64>>, ControlsError> {
    let shown = path.display().to_string();
    let text = crate::limits::read_text(path).map_err(|e| ControlsError::Io {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    parse_controls(&text, &shown, names, steps)
}

/// Write controls with a header row, atomically or through a special file
/// ([`crate::output::write`]). Values are written with 17 significant digits so they read
/// back bit-exactly.
pub fn write_controls(path: &Path, names: &[&str], controls: &[Vec<f64>]) -> std::io::Result<()> {
    let mut text = names.join(",");
    text.push('\n');
    for row in controls {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    crate::output::write(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAMES: &[&str] = &["mu_x", "mu_y"];

    #[test]
    fn round_trip_with_and_without_header() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.csv");
        let rows = vec![vec![0.1, -2.5], vec![1.0 / 3.0, 4.0]];
        write_controls(&path, NAMES, &rows).unwrap();
        assert_eq!(read_controls(&path, NAMES, 2).unwrap(), rows);
        assert_eq!(
            parse_controls("1,2\n3,4\n", "x", NAMES, 2).unwrap(),
            vec![vec![1.0, 2.0], vec![3.0, 4.0]]
        );
    }

    #[test]
    fn malformed_files_name_the_problem() {
        let e = parse_controls("mu_x,mu_y\n1,2\n3\n", "c.csv", NAMES, 2).unwrap_err();
        assert_eq!(
            e.to_string(),
            "c.csv line 3: expected 2 columns (mu_x,mu_y), found 1"
        );
        let e = parse_controls("1,NaN\n3,4\n", "c.csv", NAMES, 2).unwrap_err();
        assert_eq!(e.to_string(), "c.csv line 1 column 2: `NaN` is not finite");
        let e = parse_controls("1,x\n", "c.csv", NAMES, 1).unwrap_err();
        assert!(e.to_string().contains("`x` is not a number"));
        let e = parse_controls("1,2\n", "c.csv", NAMES, 50).unwrap_err();
        assert_eq!(
            e.to_string(),
            "c.csv: expected 50 rows (one per step, T/Δt), found 1"
        );
        assert!(!e.to_string().contains('\n'));
    }
}
