//! Reader of a ground station's telemetry CSV log (one row per decoded frame, as the shared
//! flights are written), plain or gzip-compressed.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use super::Sample;

/// Why a flight log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file cannot be opened or read (or is not valid gzip).
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The header lacks a column the statistics need.
    #[error("{path}: the header has no `{column}` column (found: {header})")]
    MissingColumn {
        /// The file.
        path: String,
        /// The column.
        column: &'static str,
        /// The header line as read.
        header: String,
    },
    /// A row's field is not a number.
    #[error("{path} line {line}: {column} = {text:?} is not a number")]
    NotANumber {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The column.
        column: &'static str,
        /// The offending text.
        text: String,
    },
    /// A row's timestamp is not ISO 8601.
    #[error("{path} line {line}: timestamp {text:?} is not an ISO 8601 UTC time")]
    BadTimestamp {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The offending text.
        text: String,
    },
    /// A row has fewer fields than the header.
    #[error("{path} line {line}: {found} fields, the header has {expected}")]
    FieldCount {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// No data rows.
    #[error("{path}: no data rows")]
    Empty {
        /// The file.
        path: String,
    },
}

const COLUMNS: [&str; 7] = [
    "timestamp",
    "lat",
    "lon",
    "alt",
    "vel_v",
    "vel_h",
    "heading",
];

/// Reads a log file; a name ending in `.gz` (or a gzip magic number) is decompressed.
pub fn read_log(path: &Path) -> Result<Vec<Sample>, LogError> {
    let name = path.display().to_string();
    let io = |source| LogError::Io {
        path: name.clone(),
        source,
    };
    let mut raw = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut raw))
        .map_err(io)?;
    let text = if raw.starts_with(&[0x1f, 0x8b]) {
        let mut s = String::new();
        flate2::read::MultiGzDecoder::new(&raw[..])
            .read_to_string(&mut s)
            .map_err(io)?;
        s
    } else {
        String::from_utf8(raw)
            .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?
    };
    parse_log(&name, BufReader::new(text.as_bytes()))
}

/// Parses log text: a header naming the columns, then one row per frame. Rows are returned in
/// file order; time is seconds after the first row.
pub fn parse_log(name: &str, reader: impl BufRead) -> Result<Vec<Sample>, LogError> {
    let mut lines = reader.lines().enumerate();
    let header = loop {
        match lines.next() {
            None => {
                return Err(LogError::Empty {
                    path: name.to_owned(),
                });
            }
            Some((_, line)) => {
                let line = line.map_err(|source| LogError::Io {
                    path: name.to_owned(),
                    source,
                })?;
                if !line.trim().is_empty() {
                    break line;
                }
            }
        }
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut index = [0usize; COLUMNS.len()];
    for (slot, column) in index.iter_mut().zip(COLUMNS) {
        *slot = names
            .iter()
            .position(|n| *n == column)
            .ok_or_else(|| LogError::MissingColumn {
                path: name.to_owned(),
                column,
                header: header.clone(),
            })?;
    }
    let mut out = Vec::new();
    let mut t0: Option<f64> = None;
    for (i, line) in lines {
        let line_no = i + 1;
        let line = line.map_err(|source| LogError::Io {
            path: name.to_owned(),
            source,
        })?;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() < names.len() {
            return Err(LogError::FieldCount {
                path: name.to_owned(),
                line: line_no,
                found: fields.len(),
                expected: names.len(),
            });
        }
        let ts = fields[index[0]];
        let t = chrono::DateTime::parse_from_rfc3339(ts)
            .map_err(|_| LogError::BadTimestamp {
                path: name.to_owned(),
                line: line_no,
                text: ts.to_owned(),
            })?
            .timestamp_micros() as f64
            * 1e-6;
        let num = |k: usize| -> Result<f64, LogError> {
            let text = fields[index[k]];
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| LogError::NotANumber {
                    path: name.to_owned(),
                    line: line_no,
                    column: COLUMNS[k],
                    text: text.to_owned(),
                })
        };
        let (vel_h, heading) = (num(5)?, num(6)?.to_radians());
        let start = *t0.get_or_insert(t);
        out.push(Sample {
            t_s: t - start,
            lat_deg: num(1)?,
            lon_deg: num(2)?,
            alt_m: num(3)?,
            vel_v_mps: num(4)?,
            vel_e_mps: vel_h * heading.sin(),
            vel_n_mps: vel_h * heading.cos(),
        });
    }
    if out.is_empty() {
        return Err(LogError::Empty {
            path: name.to_owned(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "timestamp,serial,frame,lat,lon,alt,vel_v,vel_h,heading,temp\n";

    #[test]
    fn rows_become_samples_with_east_and_north_velocity() {
        let text = format!(
            "{HEADER}2026-07-15T23:56:00.998Z,Y1,1,21.0,105.8,3221.4,5.7,10.0,90.0,-1\n\
             2026-07-15T23:56:02.998Z,Y1,3,21.0,105.8,3233.1,6.0,10.0,180.0,-1\n"
        );
        let s = parse_log("x", text.as_bytes()).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[1].t_s, 2.0);
        assert!((s[0].vel_e_mps - 10.0).abs() < 1e-12 && s[0].vel_n_mps.abs() < 1e-12);
        assert!((s[1].vel_n_mps + 10.0).abs() < 1e-12 && s[1].vel_e_mps.abs() < 1e-12);
        assert_eq!(s[1].alt_m, 3233.1);
    }

    #[test]
    fn a_bad_field_is_named_with_its_line() {
        let text = format!("{HEADER}2026-07-15T23:56:00Z,Y1,1,21.0,105.8,high,5.7,1,2,3\n");
        let e = parse_log("f.log", text.as_bytes()).unwrap_err().to_string();
        assert!(
            e.contains("line 2") && e.contains("alt") && e.contains("high"),
            "{e}"
        );
        let e = parse_log("f.log", "timestamp,lat\n".as_bytes())
            .unwrap_err()
            .to_string();
        assert!(e.contains("`lon`"), "{e}");
    }
}
