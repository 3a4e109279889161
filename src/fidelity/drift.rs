//! The wind a logged flight's own drift implies, and how far two tracks end apart.
//!
//! A sonde on the ascent drifts with the wind to within its pendulum and wake motion, so the
//! horizontal velocity averaged over 60 s is the wind at the mean altitude of those 60 s (the
//! sonde's response time to a wind change is a few seconds).

use super::Sample;

/// Seconds per wind average.
pub const AVERAGE_S: f64 = 60.0;

/// Mean Earth radius for local east/north distances, m.
const EARTH_RADIUS_M: f64 = 6_371_000.0;

/// Wind rows `[altitude_m, u_mps, v_mps, 0]` from the ascent of `samples`: east and north
/// velocity averaged over each 60 s of the ascent, at the average altitude minus
/// `launch_altitude_m` (the twin's wind altitudes are above its launch point). Rows whose
/// altitude does not rise above the previous one are left out (a table must increase).
pub fn wind_rows_from_ascent(samples: &[Sample], launch_altitude_m: f64) -> Vec<[f64; 4]> {
    let top = samples
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.alt_m.total_cmp(&b.1.alt_m))
        .map_or(0, |(i, _)| i);
    let ascent = &samples[..(top + 1).min(samples.len())];
    let mut rows: Vec<[f64; 4]> = Vec::new();
    let mut i = 0;
    while i < ascent.len() {
        let t0 = ascent[i].t_s;
        let j = i + ascent[i..].partition_point(|s| s.t_s < t0 + AVERAGE_S);
        let chunk = &ascent[i..j];
        let n = chunk.len() as f64;
        let avg = |f: fn(&Sample) -> f64| chunk.iter().map(f).sum::<f64>() / n;
        let row = [
            avg(|s| s.alt_m) - launch_altitude_m,
            avg(|s| s.vel_e_mps),
            avg(|s| s.vel_n_mps),
            0.0,
        ];
        if rows.last().is_none_or(|last| row[0] > last[0]) {
            rows.push(row);
        }
        i = j;
    }
    rows
}

/// The rows as the CSV text of a wind table file.
pub fn wind_table_csv(rows: &[[f64; 4]]) -> String {
    let mut s = String::from("altitude_m,u_mps,v_mps,w_mps\n");
    for r in rows {
        s.push_str(&format!(
            "{:.1},{:.3},{:.3},{:.3}\n",
            r[0], r[1], r[2], r[3]
        ));
    }
    s
}

/// East and north displacement from `a` to `b`, m (local tangent plane).
pub fn displacement_m(a: &Sample, b: &Sample) -> [f64; 2] {
    let lat = (0.5 * (a.lat_deg + b.lat_deg)).to_radians();
    [
        EARTH_RADIUS_M * lat.cos() * (b.lon_deg - a.lon_deg).to_radians(),
        EARTH_RADIUS_M * (b.lat_deg - a.lat_deg).to_radians(),
    ]
}

/// How far apart the two tracks are at their highest points, m, each taken as the
/// displacement from where it first reached the log's first altitude (the station picked the
/// real sonde up partway into the ascent, and the twin starts elsewhere). None if either track
/// never gets there.
pub fn distance_at_burst_m(log: &[Sample], twin: &[Sample]) -> Option<f64> {
    let apex = |s: &[Sample]| s.iter().copied().max_by(|a, b| a.alt_m.total_cmp(&b.alt_m));
    let first = *log.first()?;
    let log_top = apex(log)?;
    let twin_start = *twin.iter().find(|s| s.alt_m >= first.alt_m)?;
    let twin_top = apex(twin)?;
    let (a, b) = (
        displacement_m(&first, &log_top),
        displacement_m(&twin_start, &twin_top),
    );
    Some(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64, alt: f64, e: f64, n: f64, lat: f64, lon: f64) -> Sample {
        Sample {
            t_s: t,
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
            vel_v_mps: 5.0,
            vel_e_mps: e,
            vel_n_mps: n,
        }
    }

    #[test]
    fn sixty_second_averages_become_rising_rows() {
        let log: Vec<Sample> = (0..180)
            .map(|i| {
                let t = i as f64;
                let e = if i < 60 { 3.0 } else { 7.0 };
                s(t, 3000.0 + 5.0 * t, e, -1.0, 0.0, 0.0)
            })
            .collect();
        let rows = wind_rows_from_ascent(&log, 100.0);
        assert_eq!(rows.len(), 3);
        assert!((rows[0][0] - (3000.0 + 5.0 * 29.5 - 100.0)).abs() < 1e-9);
        assert_eq!((rows[0][1], rows[1][1], rows[0][2]), (3.0, 7.0, -1.0));
        let csv = wind_table_csv(&rows);
        assert!(crate::physics::wind::WindTable::from_csv(&csv).is_ok());
    }

    #[test]
    fn tracks_drifting_alike_end_together() {
        let log = [
            s(0.0, 3000.0, 0.0, 0.0, 21.0, 105.8),
            s(1.0, 30_000.0, 0.0, 0.0, 21.0, 105.9),
        ];
        let twin = [
            s(0.0, 100.0, 0.0, 0.0, 60.0, 23.0),
            s(1.0, 3000.0, 0.0, 0.0, 60.0, 23.0),
            s(
                2.0,
                31_000.0,
                0.0,
                0.0,
                60.0 + 0.1 * 21f64.to_radians().cos(),
                23.0,
            ),
        ];
        // The log moved 0.1° east at 21° N, the twin the same distance north.
        let east = EARTH_RADIUS_M * 21f64.to_radians().cos() * 0.1f64.to_radians();
        let d = distance_at_burst_m(&log, &twin).unwrap();
        assert!(
            (d - east * 2f64.sqrt()).abs() < 0.01 * east,
            "{d} vs {east}"
        );
    }
}
