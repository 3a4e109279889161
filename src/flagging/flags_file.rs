//! Reads a flagger's output: JSON lines or CSV, one row per frame, each naming the frame by its
//! RS41 frame number (`frame`) or by its time (`time`: seconds since the Unix epoch, UTC, or an
//! RFC 3339 string), with a flag field (`flag` unless told otherwise: `true`/`false` or 1/0).
//!
//! JSON lines: one object per line, other fields ignored. CSV: a header row naming the columns,
//! then comma-separated values. Blank lines and lines starting with `#` are skipped in both.

use thiserror::Error;

use crate::flagging::score::{FlagKey, FlagRow};

/// Why a flags file cannot be read.
#[derive(Debug, Error, PartialEq)]
pub enum FlagsError {
    /// A row is malformed.
    #[error("line {line}: {message}")]
    Row {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The file holds no row.
    #[error("no flag rows (expected JSON lines or CSV with a header)")]
    Empty,
}

fn row_error(line: usize, message: impl Into<String>) -> FlagsError {
    FlagsError::Row {
        line,
        message: message.into(),
    }
}

fn parse_time_text(s: &str) -> Option<i64> {
    if let Ok(x) = s.parse::<f64>() {
        return seconds_to_ns(x);
    }
    chrono::DateTime::parse_from_rfc3339(s)
        .ok()
        .and_then(|d| d.timestamp_nanos_opt())
}

fn seconds_to_ns(x: f64) -> Option<i64> {
    // Bounded so the product cannot overflow (about ±292 years around 1970).
    (x.is_finite() && x.abs() < 9.0e9).then(|| (x * 1e9).round() as i64)
}

fn parse_flag_text(s: &str) -> Option<bool> {
    match s.trim().to_ascii_lowercase().as_str() {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

fn frame_number(x: f64) -> Option<u32> {
    (x.fract() == 0.0 && (0.0..=u32::MAX as f64).contains(&x)).then_some(x as u32)
}

fn json_row(line: usize, text: &str, field: &str) -> Result<FlagRow, FlagsError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| row_error(line, format!("not JSON: {e}")))?;
    let obj = v
        .as_object()
        .ok_or_else(|| row_error(line, "not a JSON object"))?;
    let key = match (obj.get("frame"), obj.get("time")) {
        (Some(f), _) => FlagKey::Frame(
            f.as_f64()
                .and_then(frame_number)
                .ok_or_else(|| row_error(line, format!("`frame` = {f}: not a frame number")))?,
        ),
        (None, Some(t)) => FlagKey::TimeNs(
            match t {
                serde_json::Value::Number(n) => n.as_f64().and_then(seconds_to_ns),
                serde_json::Value::String(s) => parse_time_text(s),
                _ => None,
            }
            .ok_or_else(|| {
                row_error(
                    line,
                    format!("`time` = {t}: not seconds since 1970 or an RFC 3339 time"),
                )
            })?,
        ),
        (None, None) => return Err(row_error(line, "neither `frame` nor `time`")),
    };
    let flag = match obj.get(field) {
        Some(serde_json::Value::Bool(b)) => *b,
        Some(serde_json::Value::Number(n)) if n.as_f64() == Some(1.0) => true,
        Some(serde_json::Value::Number(n)) if n.as_f64() == Some(0.0) => false,
        Some(other) => {
            return Err(row_error(
                line,
                format!("`{field}` = {other}: not true/false or 1/0"),
            ));
        }
        None => return Err(row_error(line, format!("no `{field}` field"))),
    };
    Ok(FlagRow { key, flag })
}

/// Parses a flags file's text; `field` names the flag column.
pub fn parse_flags(text: &str, field: &str) -> Result<Vec<FlagRow>, FlagsError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((first_no, first)) = lines.next() else {
        return Err(FlagsError::Empty);
    };
    let mut rows = Vec::new();
    if first.starts_with('{') {
        rows.push(json_row(first_no, first, field)?);
        for (no, l) in lines {
            rows.push(json_row(no, l, field)?);
        }
    } else {
        let header: Vec<&str> = first.split(',').map(str::trim).collect();
        let col = |name: &str| header.iter().position(|h| *h == name);
        let flag_col = col(field).ok_or_else(|| {
            row_error(
                first_no,
                format!("CSV header {header:?} has no `{field}` column"),
            )
        })?;
        let key_col = match (col("frame"), col("time")) {
            (Some(c), _) => (c, true),
            (None, Some(c)) => (c, false),
            _ => {
                return Err(row_error(
                    first_no,
                    format!("CSV header {header:?} has neither `frame` nor `time`"),
                ));
            }
        };
        for (no, l) in lines {
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            if cells.len() != header.len() {
                return Err(row_error(
                    no,
                    format!("{} cells, the header has {}", cells.len(), header.len()),
                ));
            }
            let k = cells[key_col.0];
            let key = if key_col.1 {
                FlagKey::Frame(
                    k.parse::<f64>()
                        .ok()
                        .and_then(frame_number)
                        .ok_or_else(|| row_error(no, format!("frame `{k}`: not a frame number")))?,
                )
            } else {
                FlagKey::TimeNs(parse_time_text(k).ok_or_else(|| {
                    row_error(
                        no,
                        format!("time `{k}`: not seconds since 1970 or an RFC 3339 time"),
                    )
                })?)
            };
            let v = cells[flag_col];
            let flag = parse_flag_text(v)
                .ok_or_else(|| row_error(no, format!("{field} `{v}`: not true/false or 1/0")))?;
            rows.push(FlagRow { key, flag });
        }
    }
    if rows.is_empty() {
        return Err(FlagsError::Empty);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_lines_by_frame_and_time() {
        let text = "# a comment\n{\"frame\": 7, \"flag\": true, \"x\": 1}\n\n{\"time\": 1.5, \"flag\": 0}\n{\"time\": \"1970-01-01T00:00:02.25Z\", \"flag\": false}\n";
        let rows = parse_flags(text, "flag").unwrap();
        assert_eq!(
            rows,
            [
                FlagRow {
                    key: FlagKey::Frame(7),
                    flag: true
                },
                FlagRow {
                    key: FlagKey::TimeNs(1_500_000_000),
                    flag: false
                },
                FlagRow {
                    key: FlagKey::TimeNs(2_250_000_000),
                    flag: false
                },
            ]
        );
    }

    #[test]
    fn csv_with_a_named_column() {
        let rows = parse_flags("frame,kinematic,flag\n3,1,false\n4,0,true\n", "kinematic").unwrap();
        assert_eq!(
            rows[0],
            FlagRow {
                key: FlagKey::Frame(3),
                flag: true
            }
        );
        assert!(!rows[1].flag);
    }

    #[test]
    fn errors_name_the_line_and_the_value() {
        let e = parse_flags(
            "{\"frame\": 1, \"flag\": true}\n{\"frame\": -2, \"flag\": true}\n",
            "flag",
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "line 2: `frame` = -2: not a frame number");
        let e = parse_flags("frame,flag\n1,maybe\n", "flag").unwrap_err();
        assert_eq!(e.to_string(), "line 2: flag `maybe`: not true/false or 1/0");
        let e = parse_flags("frame,other\n1,1\n", "flag").unwrap_err();
        assert!(e.to_string().contains("no `flag` column"), "{e}");
        assert_eq!(
            parse_flags("\n# only\n", "flag").unwrap_err(),
            FlagsError::Empty
        );
        assert!(
            parse_flags("{\"frame\": 1}\n", "flag")
                .unwrap_err()
                .to_string()
                .contains("no `flag` field")
        );
    }
}
