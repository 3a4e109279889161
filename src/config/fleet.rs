//! Fleet files: several sondes in one process, each a launch config (the fleet's base) with its
//! own namespace, serial, frequency, seed, launch site and launch time; listed one by one or
//! made by a schedule (every station at every time of day, for some days).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

/// What went wrong with a fleet file.
#[derive(Debug, Error)]
pub enum FleetError {
    /// The file could not be read.
    #[error("cannot read fleet file {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    /// The YAML does not describe a fleet.
    #[error("fleet file {path}: {reason}")]
    Invalid { path: String, reason: String },
}

/// One sonde of a fleet. Unset fields keep the base config's value.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SondeSpec {
    /// Namespace of its node, e.g. `/jokioinen/a` (required, unique in the fleet).
    pub namespace: String,
    /// RS41 serial (default: the base config's).
    pub serial: Option<String>,
    /// Transmit frequency, MHz.
    pub frequency_mhz: Option<f64>,
    /// Seed of its run (default: the base seed plus its index in the fleet).
    pub seed: Option<u64>,
    /// Launch site latitude, degrees (WGS84).
    pub latitude_deg: Option<f64>,
    /// Launch site longitude, degrees.
    pub longitude_deg: Option<f64>,
    /// Launch site ellipsoidal height, m.
    pub altitude_m: Option<f64>,
    /// Launch time, RFC 3339 UTC or `now` (default: the base config's).
    pub launch_time: Option<String>,
}

impl SondeSpec {
    /// The `key=value` overrides that turn the base config into this sonde's.
    pub fn overrides(&self, index: usize, base_seed: u64) -> Vec<String> {
        let mut o = vec![
            format!("node.namespace={}", self.namespace),
            format!("seed={}", self.seed.unwrap_or(base_seed + index as u64)),
        ];
        let mut push = |key: &str, value: Option<String>| {
            if let Some(v) = value {
                o.push(format!("{key}={v}"));
            }
        };
        push("downlink.serial", self.serial.clone());
        push(
            "downlink.tx_frequency_mhz",
            self.frequency_mhz.map(|f| f.to_string()),
        );
        push(
            "launch.latitude_deg",
            self.latitude_deg.map(|v| v.to_string()),
        );
        push(
            "launch.longitude_deg",
            self.longitude_deg.map(|v| v.to_string()),
        );
        push("launch.altitude_m", self.altitude_m.map(|v| v.to_string()));
        push("launch.time", self.launch_time.clone());
        o
    }
}

/// A launch station of a schedule.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Station {
    /// Name, used in the namespace (letters, digits, `_`).
    pub name: String,
    /// Latitude, degrees (WGS84).
    pub latitude_deg: f64,
    /// Longitude, degrees.
    pub longitude_deg: f64,
    /// Ellipsoidal height, m.
    pub altitude_m: f64,
}

/// Every station launches at every time of every day.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Schedule {
    /// The stations.
    pub stations: Vec<Station>,
    /// Times of day, UTC, `HH:MM` (e.g. `["11:30", "23:30"]`, two launches a day).
    pub times_utc: Vec<String>,
    /// First day, `YYYY-MM-DD`.
    pub first_day: String,
    /// Number of days (default: 1).
    #[serde(default = "one")]
    pub days: u32,
    /// Serial number of the first sonde (`S` + this, then counting up; default: 3000000).
    #[serde(default = "serial_base")]
    pub serial_base: u32,
    /// Frequencies handed out in turn, MHz (default: 402.0 … 405.0 in 0.5 MHz steps).
    #[serde(default = "frequencies")]
    pub frequencies_mhz: Vec<f64>,
}

fn one() -> u32 {
    1
}
fn serial_base() -> u32 {
    3_000_000
}
fn frequencies() -> Vec<f64> {
    vec![402.0, 402.5, 403.0, 403.5, 404.0, 404.5, 405.0]
}

impl Schedule {
    /// The sondes, in launch order (then station order).
    pub fn sondes(&self) -> Result<Vec<SondeSpec>, String> {
        let day0 = chrono::NaiveDate::parse_from_str(&self.first_day, "%Y-%m-%d")
            .map_err(|e| format!("schedule.first_day = {}: {e}", self.first_day))?;
        let mut times = Vec::new();
        for t in &self.times_utc {
            times.push(
                chrono::NaiveTime::parse_from_str(t, "%H:%M")
                    .map_err(|e| format!("schedule.times_utc: {t}: {e} (expected HH:MM)"))?,
            );
        }
        times.sort();
        if self.frequencies_mhz.is_empty() {
            return Err("schedule.frequencies_mhz is empty".into());
        }
        let mut out = Vec::new();
        for d in 0..self.days {
            let day = day0 + chrono::Days::new(u64::from(d));
            for time in &times {
                let at = day.and_time(*time).and_utc();
                for s in &self.stations {
                    let k = out.len();
                    out.push(SondeSpec {
                        namespace: format!("/{}/launch_{}", s.name, at.format("%Y%m%d_%H%M")),
                        serial: Some(format!("S{}", self.serial_base as usize + k)),
                        frequency_mhz: Some(self.frequencies_mhz[k % self.frequencies_mhz.len()]),
                        seed: None,
                        latitude_deg: Some(s.latitude_deg),
                        longitude_deg: Some(s.longitude_deg),
                        altitude_m: Some(s.altitude_m),
                        launch_time: Some(at.to_rfc3339_opts(chrono::SecondsFormat::Secs, true)),
                    });
                }
            }
        }
        Ok(out)
    }
}

/// The `fleet:` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetSection {
    /// Base launch config, relative to the fleet file (default: the embedded default config).
    #[serde(default)]
    pub base: Option<String>,
    /// Sondes listed one by one.
    #[serde(default)]
    pub sondes: Vec<SondeSpec>,
    /// Sondes made by a schedule (after the listed ones).
    #[serde(default)]
    pub schedule: Option<Schedule>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FleetFileRaw {
    fleet: FleetSection,
}

/// A validated fleet file.
#[derive(Debug, Clone, PartialEq)]
pub struct Fleet {
    /// Where it came from.
    pub path: PathBuf,
    /// The base config's path, resolved (none: the embedded default).
    pub base: Option<PathBuf>,
    /// Every sonde, listed ones first.
    pub sondes: Vec<SondeSpec>,
}

/// Whether the YAML at `path` is a fleet file (a top-level `fleet:` key).
pub fn is_fleet_file(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_yaml_ng::from_str::<serde_yaml_ng::Value>(&t).ok())
        .is_some_and(|v| v.get("fleet").is_some())
}

/// Reads and checks a fleet file: at least one sonde, namespaces absolute and unique.
pub fn load(path: &Path) -> Result<Fleet, FleetError> {
    let origin = path.display().to_string();
    let invalid = |reason: String| FleetError::Invalid {
        path: origin.clone(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|source| FleetError::Read {
        path: origin.clone(),
        source,
    })?;
    let raw: FleetFileRaw = serde_yaml_ng::from_str(&text).map_err(|e| invalid(e.to_string()))?;
    let mut sondes = raw.fleet.sondes;
    if let Some(s) = &raw.fleet.schedule {
        sondes.extend(s.sondes().map_err(invalid)?);
    }
    if sondes.is_empty() {
        return Err(invalid(
            "no sondes (list `sondes:` or give a `schedule:`)".into(),
        ));
    }
    let mut seen = std::collections::BTreeSet::new();
    for s in &sondes {
        if !s.namespace.starts_with('/') {
            return Err(invalid(format!(
                "sonde namespace `{}`: must be absolute (start with /)",
                s.namespace
            )));
        }
        if !seen.insert(s.namespace.clone()) {
            return Err(invalid(format!(
                "sonde namespace `{}` appears twice",
                s.namespace
            )));
        }
    }
    let base = raw
        .fleet
        .base
        .map(|b| path.parent().unwrap_or(Path::new(".")).join(b));
    Ok(Fleet {
        path: path.to_owned(),
        base,
        sondes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schedule_makes_every_station_at_every_time_with_distinct_serials() {
        let s = Schedule {
            stations: vec![
                Station {
                    name: "jokioinen".into(),
                    latitude_deg: 60.81,
                    longitude_deg: 23.5,
                    altitude_m: 104.0,
                },
                Station {
                    name: "sodankyla".into(),
                    latitude_deg: 67.37,
                    longitude_deg: 26.63,
                    altitude_m: 179.0,
                },
            ],
            times_utc: vec!["23:30".into(), "11:30".into()],
            first_day: "2026-12-17".into(),
            days: 2,
            serial_base: 3_000_000,
            frequencies_mhz: vec![402.0, 403.0, 404.0],
        };
        let sondes = s.sondes().unwrap();
        assert_eq!(sondes.len(), 8);
        assert_eq!(sondes[0].namespace, "/jokioinen/launch_20261217_1130");
        assert_eq!(sondes[1].namespace, "/sodankyla/launch_20261217_1130");
        assert_eq!(
            sondes[7].launch_time.as_deref(),
            Some("2026-12-18T23:30:00Z")
        );
        assert_eq!(sondes[7].serial.as_deref(), Some("S3000007"));
        assert_eq!(sondes[3].frequency_mhz, Some(402.0));
        let o = sondes[1].overrides(1, 10);
        assert!(o.contains(&"seed=11".to_owned()), "{o:?}");
        assert!(o.contains(&"launch.latitude_deg=67.37".to_owned()), "{o:?}");
    }
}
