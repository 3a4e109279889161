//! The fidelity target of issue 9: the twin's band figures against the median of real
//! flights, with the tolerances of the "Fidelity" item.

use serde::Serialize;

use super::stats::{FlightStats, median};

/// Mean ascent: twin/median within 1 ± this.
pub const ASCENT_TOLERANCE: f64 = 0.12;
/// Vertical fluctuation std: twin/median within this range.
pub const VERTICAL_STD_RATIO: (f64, f64) = (0.7, 1.4);
/// East fluctuation std: twin/median within this range.
pub const EAST_STD_RATIO: (f64, f64) = (0.6, 1.6);
/// Share of vertical power at 2.5–10 s between 8 and 16 km: the twin's within this range.
pub const VERTICAL_SHARE: (f64, f64) = (0.35, 0.70);

/// One figure of one band: the real flights' median, the twin's value, and whether it passes
/// (none when either is missing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Check {
    /// Median over the real flights that cover the band.
    pub median: Option<f64>,
    /// The twin's value.
    pub twin: Option<f64>,
    /// twin / median.
    pub ratio: Option<f64>,
    /// Within tolerance.
    pub pass: Option<bool>,
}

impl Check {
    fn ratio(values: &[Option<f64>], twin: Option<f64>, range: (f64, f64)) -> Self {
        let real: Vec<f64> = values.iter().flatten().copied().collect();
        let median = median(&real);
        let ratio = median.zip(twin).map(|(m, t)| t / m);
        Self {
            median,
            twin,
            ratio,
            pass: ratio.map(|r| (range.0..=range.1).contains(&r)),
        }
    }
}

/// A band's checks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandCheck {
    /// Lower edge, m.
    pub lo_m: f64,
    /// Upper edge, m.
    pub hi_m: f64,
    /// Mean ascent rate.
    pub mean_ascent: Check,
    /// Vertical fluctuation std.
    pub vertical_std: Check,
    /// East fluctuation std.
    pub east_std: Check,
}

/// The whole verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fidelity {
    /// Per band.
    pub bands: Vec<BandCheck>,
    /// Share of vertical power at 2.5–10 s (the pass is on the twin's absolute value).
    pub vertical_share: Check,
}

/// Holds the twin's figures against the median of `flights`.
pub fn fidelity(twin: &FlightStats, flights: &[FlightStats]) -> Fidelity {
    let bands = twin
        .bands
        .iter()
        .enumerate()
        .map(|(i, tb)| {
            let col = |f: fn(&super::stats::BandStats) -> Option<f64>| -> Vec<Option<f64>> {
                flights.iter().map(|s| s.bands.get(i).and_then(f)).collect()
            };
            BandCheck {
                lo_m: tb.lo_m,
                hi_m: tb.hi_m,
                mean_ascent: Check::ratio(
                    &col(|b| b.mean_ascent_mps),
                    tb.mean_ascent_mps,
                    (1.0 - ASCENT_TOLERANCE, 1.0 + ASCENT_TOLERANCE),
                ),
                vertical_std: Check::ratio(
                    &col(|b| b.vertical_std_mps),
                    tb.vertical_std_mps,
                    VERTICAL_STD_RATIO,
                ),
                east_std: Check::ratio(&col(|b| b.east_std_mps), tb.east_std_mps, EAST_STD_RATIO),
            }
        })
        .collect();
    let shares: Vec<f64> = flights
        .iter()
        .filter_map(|f| f.vertical_share_2_5_to_10_s)
        .collect();
    let t = twin.vertical_share_2_5_to_10_s;
    let m = median(&shares);
    Fidelity {
        bands,
        vertical_share: Check {
            median: m,
            twin: t,
            ratio: m.zip(t).map(|(m, t)| t / m),
            pass: t.map(|t| (VERTICAL_SHARE.0..=VERTICAL_SHARE.1).contains(&t)),
        },
    }
}
