//! Seeded scatter of a flight's uncertain inputs, for ensembles (`sondetwin predict`): the
//! balloon's drag, the crew's fill and the forecast mean wind. (The burst diameter's scatter
//! is [`DescentParams::burst_scatter`](super::descent::DescentParams::burst_scatter).)
//!
//! Each flight draws its own values from its seed, on a random stream of its own: a flight
//! with no scatter configured draws nothing, and switching the scatter on leaves the gusts,
//! the vertical air motion and the wake of a seed as they were.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use super::FlightError;
use crate::physics::wind::MeanWindError;

/// The ChaCha stream the scatter draws from (the flight's other draws use stream 0).
const SCATTER_STREAM: u64 = 0x5ca7;

/// How uncertain a flight's inputs are (`flight.scatter`). Every standard deviation defaults
/// to 0: a flight flies its config exactly.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScatterParams {
    /// Relative standard deviation of the balloon's drag coefficient (default: `0.0`). Real
    /// balloons scatter about ±0.05 around the fitted super-critical 0.225.
    pub drag_ratio_sigma: f64,
    /// Relative standard deviation of the stated fill, nozzle or free lift (default: `0.0`).
    pub fill_ratio_sigma: f64,
    /// Relative standard deviation of the forecast mean wind's horizontal speed (default:
    /// `0.0`).
    pub wind_speed_ratio_sigma: f64,
    /// Standard deviation of the forecast mean wind's error in each horizontal component, m/s
    /// (default: `0.0`).
    pub wind_offset_sigma_mps: f64,
    /// Correlation length of that error in altitude, m (default: `4000.0`).
    pub wind_correlation_m: f64,
}

impl Default for ScatterParams {
    fn default() -> Self {
        Self {
            drag_ratio_sigma: 0.0,
            fill_ratio_sigma: 0.0,
            wind_speed_ratio_sigma: 0.0,
            wind_offset_sigma_mps: 0.0,
            wind_correlation_m: 4000.0,
        }
    }
}

impl ScatterParams {
    /// The scatter `sondetwin predict` assumes where the config sets none: drag ±10 %, fill
    /// ±2 % (a crew weighing the nozzle lift to about 20 g of 1.1 kg), wind speed ±10 % and
    /// 2 m/s per component correlated over 4 km (a forecast hours ahead).
    pub const ENSEMBLE: Self = Self {
        drag_ratio_sigma: 0.1,
        fill_ratio_sigma: 0.02,
        wind_speed_ratio_sigma: 0.1,
        wind_offset_sigma_mps: 2.0,
        wind_correlation_m: 4000.0,
    };

    /// Whether any input scatters.
    pub fn is_none(&self) -> bool {
        self.drag_ratio_sigma == 0.0
            && self.fill_ratio_sigma == 0.0
            && self.wind_speed_ratio_sigma == 0.0
            && self.wind_offset_sigma_mps == 0.0
    }

    /// Checks ranges; the error names the key.
    pub fn validate(&self) -> Result<(), FlightError> {
        let ratio = |key: &'static str, v: f64| {
            if v.is_finite() && (0.0..0.5).contains(&v) {
                Ok(())
            } else {
                Err(FlightError::InvalidParameter {
                    key,
                    value: v,
                    requirement: "must be within 0 (no scatter) and 0.5",
                })
            }
        };
        ratio("scatter.drag_ratio_sigma", self.drag_ratio_sigma)?;
        ratio("scatter.fill_ratio_sigma", self.fill_ratio_sigma)?;
        ratio(
            "scatter.wind_speed_ratio_sigma",
            self.wind_speed_ratio_sigma,
        )?;
        if !(self.wind_offset_sigma_mps.is_finite() && self.wind_offset_sigma_mps >= 0.0) {
            return Err(FlightError::InvalidParameter {
                key: "scatter.wind_offset_sigma_mps",
                value: self.wind_offset_sigma_mps,
                requirement: "must be finite and >= 0",
            });
        }
        if !(self.wind_correlation_m.is_finite() && self.wind_correlation_m > 0.0) {
            return Err(FlightError::InvalidParameter {
                key: "scatter.wind_correlation_m",
                value: self.wind_correlation_m,
                requirement: "must be finite and > 0",
            });
        }
        Ok(())
    }
}

/// One flight's draw of its uncertain inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// Factor on the balloon's drag coefficient.
    pub drag_factor: f64,
    /// Factor on the stated fill.
    pub fill_factor: f64,
    /// The mean wind's error (none when the wind does not scatter).
    pub wind_error: Option<MeanWindError>,
    /// A uniform draw in [0, 1) for a burst diameter scattered after launch
    /// ([`super::Flight::rescatter`]; the launch's own burst scatter draws from the flight's
    /// main stream).
    pub burst_uniform: f64,
}

impl Draw {
    /// No scatter: every factor 1, no wind error.
    pub const NONE: Self = Self {
        drag_factor: 1.0,
        fill_factor: 1.0,
        wind_error: None,
        burst_uniform: 0.5,
    };
}

/// The draw of the flight with `seed` (no draw at all when nothing scatters).
pub fn draw(params: &ScatterParams, seed: u64) -> Draw {
    if params.is_none() {
        return Draw::NONE;
    }
    draw_always(params, seed)
}

/// The draw of the flight with `seed`, also when nothing scatters (its burst uniform).
pub fn draw_always(params: &ScatterParams, seed: u64) -> Draw {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(SCATTER_STREAM);
    let normal = crate::physics::normal;
    // Floored well above 0: a factor of 0.5 is already a 5-σ draw at the largest σ allowed.
    let drag_factor = (1.0 + params.drag_ratio_sigma * normal(&mut rng)).max(0.2);
    let fill_factor = (1.0 + params.fill_ratio_sigma * normal(&mut rng)).max(0.2);
    let wind_error = (params.wind_speed_ratio_sigma > 0.0 || params.wind_offset_sigma_mps > 0.0)
        .then(|| {
            MeanWindError::sample(
                params.wind_speed_ratio_sigma,
                params.wind_offset_sigma_mps,
                params.wind_correlation_m,
                &mut rng,
            )
        });
    // Last, so that it leaves the other draws of a seed as they were.
    let burst_uniform = rand::RngExt::random(&mut rng);
    Draw {
        drag_factor,
        fill_factor,
        wind_error,
        burst_uniform,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_scatter_draws_nothing_and_a_seed_draws_the_same_twice() {
        assert_eq!(draw(&ScatterParams::default(), 7), Draw::NONE);
        let p = ScatterParams::ENSEMBLE;
        assert_eq!(draw(&p, 7), draw(&p, 7));
        assert_ne!(draw(&p, 7), draw(&p, 8));
    }

    #[test]
    fn draws_have_the_configured_spread() {
        let p = ScatterParams::ENSEMBLE;
        let n = 4000;
        let (mut s1, mut s2, mut o2) = (0.0, 0.0, 0.0);
        for seed in 0..n {
            let d = draw(&p, seed);
            s1 += d.drag_factor - 1.0;
            s2 += (d.drag_factor - 1.0).powi(2);
            let e = d.wind_error.unwrap();
            // The offset at one altitude: its variance over the draws is σ².
            o2 += e.offset_mps(7000.0_f64)[0].powi(2);
        }
        let nf = n as f64;
        let (mean, sd) = (s1 / nf, (s2 / nf).sqrt());
        let osd = (o2 / nf).sqrt();
        println!("drag factor mean 1{mean:+.4}, sd {sd:.4}; wind offset sd {osd:.3} m/s");
        assert!(
            mean.abs() < 0.01 && (sd / 0.1 - 1.0).abs() < 0.05,
            "{mean} {sd}"
        );
        assert!((osd / 2.0 - 1.0).abs() < 0.06, "{osd}");
    }

    #[test]
    fn the_wind_error_is_correlated_over_its_length_and_not_beyond() {
        let p = ScatterParams::ENSEMBLE;
        let corr = |dz: f64| {
            let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
            for seed in 0..3000 {
                let e = draw(&p, seed).wind_error.unwrap();
                let (a, b) = (e.offset_mps(5000.0_f64)[1], e.offset_mps(5000.0 + dz)[1]);
                ab += a * b;
                aa += a * a;
                bb += b * b;
            }
            ab / (aa * bb).sqrt()
        };
        // exp(−Δz²/(2L²)): 0.97 at L/4, 0.61 at L, 0.01 at 3L.
        let (near, at_l, far) = (corr(1000.0), corr(4000.0), corr(12_000.0));
        println!("correlation {near:.3} at 1 km, {at_l:.3} at 4 km, {far:.3} at 12 km");
        assert!(near > 0.9 && (at_l - 0.61).abs() < 0.1 && far.abs() < 0.1);
    }

    #[test]
    fn out_of_range_sigmas_are_named() {
        let p = ScatterParams {
            fill_ratio_sigma: 0.7,
            ..ScatterParams::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("scatter.fill_ratio_sigma"), "{e}");
        let p = ScatterParams {
            wind_correlation_m: 0.0,
            ..ScatterParams::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("wind_correlation_m")
        );
    }
}
