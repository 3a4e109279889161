//! Where and when the sonde is launched.

use serde::Deserialize;

use super::ConfigError;

/// The launch site and time (`launch:` in a launch config).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaunchSite {
    /// WGS84 latitude of the launch point in degrees (default: `60.8108`, Jokioinen).
    pub latitude_deg: f64,
    /// WGS84 longitude of the launch point in degrees (default: `23.4980`).
    pub longitude_deg: f64,
    /// Ellipsoidal height of the launch point in metres (default: `104.0`).
    pub altitude_m: f64,
    /// Launch time: `now` (the wall clock at start) or an RFC 3339 UTC time such as
    /// `2026-06-01T11:30:00Z` (default: `now`), within [`EARLIEST_LAUNCH`, `LATEST_LAUNCH`).
    /// Recorded and accelerated runs keep their own.
    pub time: String,
}

impl Default for LaunchSite {
    fn default() -> Self {
        Self {
            latitude_deg: 60.8108,
            longitude_deg: 23.4980,
            altitude_m: 104.0,
            time: "now".to_owned(),
        }
    }
}

/// Earliest launch time: the GPS epoch. An RS41 frame carries GPS week and time of week, which
/// cannot say anything earlier.
pub const EARLIEST_LAUNCH: &str = "1980-01-06T00:00:00Z";
/// Launch times must be before this: every stamp is UTC nanoseconds in an `i64` (as ROS 2
/// and MCAP keep them), which ends on 2262-04-11; the margin holds any flight.
pub const LATEST_LAUNCH: &str = "2262-01-01T00:00:00Z";

impl LaunchSite {
    /// Checks ranges; errors name the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: &str, value: f64, reason: &str| ConfigError::Invalid {
            key: format!("launch.{key}"),
            value: value.to_string(),
            reason: reason.to_owned(),
        };
        if !(-90.0..=90.0).contains(&self.latitude_deg) {
            return Err(bad(
                "latitude_deg",
                self.latitude_deg,
                "must be within -90..=90",
            ));
        }
        if !(-180.0..=180.0).contains(&self.longitude_deg) {
            return Err(bad(
                "longitude_deg",
                self.longitude_deg,
                "must be within -180..=180",
            ));
        }
        if !(-500.0..=9000.0).contains(&self.altitude_m) {
            return Err(bad(
                "altitude_m",
                self.altitude_m,
                "must be within -500..=9000 m",
            ));
        }
        self.launch_time_unix_s(0.0)?;
        Ok(())
    }

    /// The launch time in seconds since the Unix epoch; `now_unix_s` is used for `now`.
    pub fn launch_time_unix_s(&self, now_unix_s: f64) -> Result<f64, ConfigError> {
        if self.time.trim() == "now" {
            return Ok(now_unix_s);
        }
        let invalid = |reason: String| ConfigError::Invalid {
            key: "launch.time".to_owned(),
            value: self.time.clone(),
            reason,
        };
        let t = chrono::DateTime::parse_from_rfc3339(self.time.trim()).map_err(|e| {
            invalid(format!(
                "{e}; write `now` or an RFC 3339 time like 2026-06-01T11:30:00Z"
            ))
        })?;
        let bound = |s: &str| chrono::DateTime::parse_from_rfc3339(s).expect("a valid bound");
        if t < bound(EARLIEST_LAUNCH) || t >= bound(LATEST_LAUNCH) {
            return Err(invalid(format!(
                "must be within [{EARLIEST_LAUNCH}, {LATEST_LAUNCH}): the RS41's GPS week starts at the GPS epoch, and time stamps are i64 nanoseconds"
            )));
        }
        Ok(t.timestamp_micros() as f64 * 1e-6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn launch_time_parses_rfc3339_and_names_bad_values() {
        let mut site = LaunchSite {
            time: "2026-06-01T11:30:00Z".into(),
            ..Default::default()
        };
        assert_eq!(site.launch_time_unix_s(0.0).unwrap(), 1_780_313_400.0);
        site.time = "yesterday".into();
        let err = site.validate().unwrap_err().to_string();
        assert!(err.starts_with("launch.time = yesterday"), "{err}");
    }

    #[test]
    fn launch_time_1900_and_9999_are_refused_with_the_range() {
        for time in [
            "1900-01-01T00:00:00Z",
            "9999-12-31T00:00:00Z",
            "1980-01-05T23:59:59Z",
        ] {
            let site = LaunchSite {
                time: time.into(),
                ..Default::default()
            };
            let err = site.validate().unwrap_err().to_string();
            assert!(
                err.contains("launch.time")
                    && err.contains(EARLIEST_LAUNCH)
                    && err.contains(LATEST_LAUNCH),
                "{err}"
            );
        }
        let site = LaunchSite {
            time: EARLIEST_LAUNCH.into(),
            ..Default::default()
        };
        assert!(site.validate().is_ok());
    }

    #[test]
    fn out_of_range_latitude_is_named() {
        let site = LaunchSite {
            latitude_deg: 95.0,
            ..Default::default()
        };
        let err = site.validate().unwrap_err().to_string();
        assert!(err.contains("launch.latitude_deg = 95"), "{err}");
    }
}
