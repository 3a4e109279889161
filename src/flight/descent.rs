//! After the burst: the parachute's part of the train, the balloon's remnant, the parachute's
//! inflation with the distance it travels through the air, and the ground the radio lands on.
//!
//! At burst the gas leaves; the train's top body becomes the remnant (a share of the envelope,
//! with a drag area), the unwinder and the parachute. The parachute's drag area grows from
//! nothing to C_D·πD₀²/4 over a few canopy diameters of travel relative to the air (a
//! smoothstep in the travelled distance), so the opening shock is the force of a canopy
//! opening at the fall speed, not a step. The radio touches down when its mass centre
//! reaches the ground height; from then on it lies still and the rest of the train comes
//! down beside it ([`super::ground`]).

use serde::Deserialize;

/// The parachute (`flight.parachute`; `null` for a train without one).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParachuteParams {
    /// Canopy diameter D₀ when open, m (default: `0.35`).
    pub canopy_diameter_m: f64,
    /// Drag coefficient on the canopy's area πD₀²/4 (default: `0.8`).
    pub drag_coefficient: f64,
    /// Mass, kg (default: `0.095`: with the RS41's 0.1 kg, the 50 m string and the unwinder
    /// the 0.25 kg payload of the launch crews' fill table).
    pub mass_kg: f64,
    /// Travel through the air from the burst to the fully open canopy, in canopy diameters
    /// (default: `3.0`).
    pub inflation_diameters: f64,
}

impl Default for ParachuteParams {
    fn default() -> Self {
        Self {
            canopy_diameter_m: 0.35,
            drag_coefficient: 0.8,
            mass_kg: 0.095,
            inflation_diameters: 3.0,
        }
    }
}

impl ParachuteParams {
    /// Drag area of the open canopy, m².
    pub fn open_drag_area_m2(&self) -> f64 {
        self.drag_coefficient * std::f64::consts::PI / 4.0 * self.canopy_diameter_m.powi(2)
    }

    /// Share of the open drag area after `travel_m` of travel through the air: a C¹
    /// smoothstep from 0 to 1 over `inflation_diameters` canopy diameters.
    pub fn inflation(&self, travel_m: f64) -> f64 {
        let x = (travel_m / (self.inflation_diameters * self.canopy_diameter_m)).clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    }
}

/// Burst and descent (`flight.descent`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DescentParams {
    /// Share of the envelope's mass that stays on the train after the burst (default:
    /// `0.3`; the rest tears away).
    pub remnant_mass_share: f64,
    /// Drag area of the remnant, m² (default: `0.05`: shreds of latex trailing the unwinder).
    pub remnant_drag_area_m2: f64,
    /// Scatter the burst diameter (seeded): Weibull with shape 14.4 and scale 1.12 × the
    /// configured or nominal burst diameter, the distribution of one widely used flight
    /// planner (default: `false`).
    pub burst_scatter: bool,
    /// Height of the ground the radio lands on above the launch point, m (default: `0.0`,
    /// the launch site's elevation).
    pub ground_height_m: f64,
    /// The ground contact after the touchdown and the rest that ends the physics
    /// ([`super::ground::GroundParams`]).
    pub ground: super::ground::GroundParams,
}

impl Default for DescentParams {
    fn default() -> Self {
        Self {
            remnant_mass_share: 0.3,
            remnant_drag_area_m2: 0.05,
            burst_scatter: false,
            ground_height_m: 0.0,
            ground: Default::default(),
        }
    }
}

/// Weibull shape of the burst-diameter scatter.
pub const BURST_SCATTER_SHAPE: f64 = 14.4;
/// Weibull scale of the burst-diameter scatter, relative to the burst diameter.
pub const BURST_SCATTER_SCALE: f64 = 1.12;

/// A burst diameter drawn from the scatter's Weibull distribution by inverting its CDF at
/// `uniform` ∈ [0, 1).
pub fn scattered_burst_diameter_m(burst_diameter_m: f64, uniform: f64) -> f64 {
    BURST_SCATTER_SCALE * burst_diameter_m * (-(1.0 - uniform).ln()).powf(1.0 / BURST_SCATTER_SHAPE)
}

/// The top body after the burst: what it carries and how far its parachute has travelled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Descent {
    /// When the balloon burst, s.
    pub burst_time_s: f64,
    /// The balloon's diameter then, m.
    pub burst_diameter_m: f64,
    /// Drag area of everything but the parachute (the remnant), m².
    pub fixed_drag_area_m2: f64,
    /// The parachute, if the train has one.
    pub parachute: Option<ParachuteParams>,
    /// Travel of the top body through the air up to `travel_time_s`, m.
    pub travel_m: f64,
    /// The time `travel_m` refers to (the last step's end), s.
    pub travel_time_s: f64,
    /// The top body's speed through the air then, m/s: the travel grows at this rate inside
    /// the next step, so the drag area is a smooth function of time within a slab.
    pub travel_rate_mps: f64,
}

impl Descent {
    /// Drag area of the top body at time `t_s` inside the current step, m².
    pub fn drag_area_m2(&self, t_s: f64) -> f64 {
        let chute = self.parachute.map_or(0.0, |p| {
            let travel = self.travel_m + self.travel_rate_mps * (t_s - self.travel_time_s);
            p.open_drag_area_m2() * p.inflation(travel)
        });
        self.fixed_drag_area_m2 + chute
    }

    /// Whether the parachute is fully open at the last step's end.
    pub fn parachute_open(&self) -> bool {
        self.parachute
            .is_some_and(|p| self.travel_m >= p.inflation_diameters * p.canopy_diameter_m)
    }
}

/// Where and how the radio touched down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// Simulation time, s.
    pub time_s: f64,
    /// The radio's mass-centre position then, m (east, north, up from the launch point).
    pub position_m: [f64; 3],
    /// Its speed then, m/s.
    pub touchdown_speed_mps: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inflation_is_a_c1_ramp_over_the_configured_travel() {
        let p = ParachuteParams::default();
        let full = p.inflation_diameters * p.canopy_diameter_m;
        assert_eq!(p.inflation(0.0), 0.0);
        assert_eq!(p.inflation(full), 1.0);
        assert_eq!(p.inflation(2.0 * full), 1.0);
        assert!((p.inflation(0.5 * full) - 0.5).abs() < 1e-12);
        let h = 1e-7 * full;
        for x in [0.0, full] {
            let slope = (p.inflation(x + h) - p.inflation((x - h).max(0.0))) / (2.0 * h);
            assert!(slope.abs() < 1e-5, "slope {slope} at {x}");
        }
    }

    #[test]
    fn burst_scatter_follows_its_weibull_quantiles() {
        // The median of Weibull(k, λ) is λ·(ln 2)^(1/k).
        let d = scattered_burst_diameter_m(6.02, 0.5);
        let want = 1.12 * 6.02 * std::f64::consts::LN_2.powf(1.0 / 14.4);
        assert!((d - want).abs() < 1e-12, "{d} vs {want}");
        assert!(scattered_burst_diameter_m(6.02, 0.01) < d);
        assert!(scattered_burst_diameter_m(6.02, 0.99) > d);
    }
}
