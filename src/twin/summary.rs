//! The whole flight in figures, gathered from the twin's outputs: launch, burst, parachute
//! opening and landing, the fall after burst and the descent rate by height band.

use serde::Serialize;

use super::output::{Event, Output};
use crate::physics::atmosphere::Atmosphere;

/// Height of the descent-rate bands, m.
pub const DESCENT_BAND_M: f64 = 5000.0;

/// One milestone of the flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Milestone {
    /// Simulation time, s.
    pub t_s: f64,
    /// Altitude above the launch point (the balloon or top body for burst and parachute, the
    /// radio for the landing), m.
    pub altitude_m: f64,
}

/// The landing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Touchdown {
    /// Simulation time, s.
    pub t_s: f64,
    /// The radio's position (east, north, up from the launch point), m.
    pub position_m: [f64; 3],
    /// Its speed at touchdown, m/s.
    pub touchdown_speed_mps: f64,
}

/// The mean descent rate of the radio in one height band, scaled to sea-level density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DescentBand {
    /// Lower edge above the launch point, m.
    pub from_m: f64,
    /// Upper edge, m.
    pub to_m: f64,
    /// Mean of the fall speed·√(ρ/ρ₀) over the band's state samples, m/s.
    pub sea_level_rate_mps: f64,
    /// State samples in the band.
    pub samples: u64,
}

/// The whole flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightSummary {
    /// The burst (the ball's altitude).
    pub burst: Option<Milestone>,
    /// The parachute fully open (the top body's altitude).
    pub parachute_open: Option<Milestone>,
    /// The landing.
    pub landing: Option<Touchdown>,
    /// The radio's peak fall speed after the burst, m/s.
    pub peak_fall_speed_mps: Option<f64>,
    /// Descent rate per band from the ground up, scaled to sea level.
    pub descent_bands: Vec<DescentBand>,
}

/// Gathers a [`FlightSummary`] from outputs in time order.
#[derive(Debug, Clone)]
pub struct SummaryCollector {
    atmosphere: Atmosphere,
    summary: FlightSummary,
    /// Per band: sum of scaled rates and count.
    bands: Vec<(f64, u64)>,
}

impl SummaryCollector {
    /// A collector for a flight in `atmosphere` (for the sea-level scaling).
    pub fn new(atmosphere: Atmosphere) -> Self {
        Self {
            atmosphere,
            summary: FlightSummary {
                burst: None,
                parachute_open: None,
                landing: None,
                peak_fall_speed_mps: None,
                descent_bands: Vec::new(),
            },
            bands: Vec::new(),
        }
    }

    /// Takes one output.
    pub fn push(&mut self, o: &Output) {
        match o {
            Output::Event { t_s, event } => match event {
                Event::Burst { altitude_m, .. } => {
                    self.summary.burst = Some(Milestone {
                        t_s: *t_s,
                        altitude_m: *altitude_m,
                    });
                }
                Event::ParachuteOpen { altitude_m } => {
                    self.summary.parachute_open = Some(Milestone {
                        t_s: *t_s,
                        altitude_m: *altitude_m,
                    });
                }
                Event::Landed {
                    position_m,
                    touchdown_speed_mps,
                } => {
                    self.summary.landing = Some(Touchdown {
                        t_s: *t_s,
                        position_m: *position_m,
                        touchdown_speed_mps: *touchdown_speed_mps,
                    });
                }
                _ => {}
            },
            Output::State(s) => {
                let after_burst = self.summary.burst.is_some_and(|b| s.t_s > b.t_s);
                let landed = self.summary.landing.is_some_and(|l| s.t_s >= l.t_s);
                if !after_burst || landed {
                    return;
                }
                let fall = -s.radio.velocity_mps[2];
                let peak = self.summary.peak_fall_speed_mps.get_or_insert(fall);
                *peak = peak.max(fall);
                let z = s.radio.position_m[2];
                if z < 0.0 {
                    return;
                }
                let rho0 = self.atmosphere.air(0.0).density_kgpm3;
                let rho = self.atmosphere.air(z).density_kgpm3;
                let k = (z / DESCENT_BAND_M) as usize;
                if self.bands.len() <= k {
                    self.bands.resize(k + 1, (0.0, 0));
                }
                self.bands[k].0 += fall * (rho / rho0).sqrt();
                self.bands[k].1 += 1;
            }
            Output::Frame(_) => {}
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> FlightSummary {
        let mut s = self.summary.clone();
        s.descent_bands = self
            .bands
            .iter()
            .enumerate()
            .filter(|(_, b)| b.1 > 0)
            .map(|(k, &(sum, n))| DescentBand {
                from_m: k as f64 * DESCENT_BAND_M,
                to_m: (k + 1) as f64 * DESCENT_BAND_M,
                sea_level_rate_mps: sum / n as f64,
                samples: n,
            })
            .collect();
        s
    }
}
