//! Parameters of a flight: the launch config's physics blocks, with documented defaults.

use crate::physics::atmosphere::Atmosphere;
use crate::physics::balloon::BalloonParams;
use crate::physics::drag::DragLaw;
use crate::physics::wind::WindConfig;
use crate::solver::TdgOptions;
use serde::Deserialize;

use super::descent::{DescentParams, ParachuteParams};
use super::train::{PayloadSegment, TrainPart};

/// What the ball is: a gas balloon that expands, or a fixed sphere (validation).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum BallModel {
    /// A latex balloon filled with gas ([`BalloonParams`]); volume by the ideal gas law at the
    /// air's pressure plus the film's superpressure.
    Gas(BalloonParams),
    /// A sphere of constant size and mass (validation case B); never bursts.
    Fixed {
        /// Diameter, m.
        diameter_m: f64,
        /// Mass (envelope + gas), kg.
        mass_kg: f64,
    },
}

/// The ball (balloon with the unwinder).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BallParams {
    /// Balloon model (default: a 600 g hydrogen balloon with the Mooney–Rivlin latex film,
    /// the launch crews' fill of the anchors' table, nozzle lift 1.12 kg for a 0.25 kg
    /// payload, nominal burst diameter 6.02 m; the ascent it flies is printed by test
    /// `default_flight_ascends_at_4_to_9_mps_bursts_at_25_to_35_km_and_stays_normalised`).
    #[serde(with = "serde_yaml_ng::with::singleton_map")]
    pub model: BallModel,
    /// Drag law (default: `balloon`, the empirical law).
    pub drag: DragLaw,
    /// Factor on the drag law's coefficient (default: `1.0`); `flight.scatter` multiplies it
    /// by each flight's draw.
    pub drag_factor: f64,
    /// Added-mass coefficient: Δm = c·ρ·V (default: `0.5`, a sphere).
    pub added_mass_coefficient: f64,
    /// Signed distance d of the aerodynamic centre from the mass centre along the symmetry
    /// axis, m (default: `0.0`).
    pub aero_offset_m: f64,
    /// κ of eq. 6, relative A·C_D across/along the symmetry axis (default: `1.0`).
    pub kappa: f64,
    /// Distance r of the string attachment below the mass centre, m (default: `0.0`).
    pub attachment_offset_m: f64,
    /// Isotropic moment of inertia I, kg·m² (default: `0.3`, a 600 g shell of 1.5 m).
    pub inertia_kgm2: f64,
    /// Mass of the unwinder without string, kg (default: `0.03`).
    pub unwinder_mass_kg: f64,
    /// Hold the ball still (validation: the pendulum of case B) (default: `false`).
    pub held_fixed: bool,
    /// The wake-induced path oscillation (default: off; parameters as in
    /// [`WakeParams`](crate::physics::wake::WakeParams)).
    pub wake: crate::physics::wake::WakeParams,
}

impl Default for BallParams {
    fn default() -> Self {
        Self {
            model: BallModel::Gas(BalloonParams::default()),
            drag: DragLaw::Balloon,
            drag_factor: 1.0,
            added_mass_coefficient: 0.5,
            aero_offset_m: 0.0,
            kappa: 1.0,
            attachment_offset_m: 0.0,
            inertia_kgm2: 0.3,
            unwinder_mass_kg: 0.03,
            held_fixed: false,
            wake: crate::physics::wake::WakeParams::default(),
        }
    }
}

/// The string between ball and radio.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StringParams {
    /// Length when fully paid out, m (default: `50.0`).
    pub full_length_m: f64,
    /// Length at launch, m (default: `3.0`; equal to the full length: no unrolling).
    pub initial_length_m: f64,
    /// Payout speed ȧ from the unwinder, m/s (default: `1.0`).
    pub payout_speed_mps: f64,
    /// Number of linear elements (default: `20`).
    pub elements: usize,
    /// Diameter D, m (default: `1.2e-3`).
    pub diameter_m: f64,
    /// Mass per length, kg/m (default: `5e-4`).
    pub mass_per_length_kgpm: f64,
    /// Axial stiffness EA, N (default: `3900.0`).
    pub axial_stiffness_n: f64,
    /// Boundary-layer parameter k of the skin friction kπDμu_t (default: `1.0`).
    pub skin_friction_k: f64,
    /// Normal drag coefficient; none means the cylinder law by Reynolds number (default: none).
    pub normal_cd: Option<f64>,
    /// Stiffness-proportional axial damping β of the line's material, s: the tension gains
    /// β·k(ε)·ε̇ with k the tangent axial stiffness (default: `1e-3`; 0: the paper's elastic
    /// string). See [`crate::flight::model::string_damping_ratio`].
    pub axial_damping_s: f64,
}

impl Default for StringParams {
    fn default() -> Self {
        Self {
            full_length_m: 50.0,
            initial_length_m: 3.0,
            payout_speed_mps: 1.0,
            elements: 20,
            diameter_m: 1.2e-3,
            mass_per_length_kgpm: 5e-4,
            axial_stiffness_n: 3900.0,
            skin_friction_k: 1.0,
            normal_cd: None,
            axial_damping_s: 1e-3,
        }
    }
}

/// The radio (RS41-like by default).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RadioParams {
    /// Mass, kg (default: `0.1`).
    pub mass_kg: f64,
    /// Drag area C_D·A, m² (default: `0.012`, 200 × 60 mm side at C_D ≈ 1).
    pub drag_area_m2: f64,
    /// Volume for buoyancy, m³ (default: `6e-4`).
    pub volume_m3: f64,
    /// Added mass, kg (default: `0.0`).
    pub added_mass_kg: f64,
    /// Isotropic moment of inertia, kg·m² (default: `3.5e-4`).
    pub inertia_kgm2: f64,
    /// Distance r of the string attachment above the mass centre, m (default: `0.1`).
    pub attachment_offset_m: f64,
    /// Signed distance d of the aerodynamic centre along the symmetry axis, m (default: `0.0`).
    pub aero_offset_m: f64,
    /// κ of eq. 6 (default: `1.0`).
    pub kappa: f64,
}

impl Default for RadioParams {
    fn default() -> Self {
        Self {
            mass_kg: 0.1,
            drag_area_m2: 0.012,
            volume_m3: 6e-4,
            added_mass_kg: 0.0,
            inertia_kgm2: 3.5e-4,
            attachment_offset_m: 0.1,
            aero_offset_m: 0.0,
            kappa: 1.0,
        }
    }
}

/// Where the flight starts.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitialParams {
    /// Height of the radio's mass centre above the launch point, m (default: `1.5`).
    pub radio_height_m: f64,
    /// Horizontal displacement (east, north) of the radio from below the ball, m (default: 0).
    pub radio_offset_m: [f64; 2],
    /// Start with the ball (and the string in proportion) moving away from the radio at the
    /// payout speed, so that the string is taut at release instead of going slack while the
    /// ball accelerates from rest and then snatching the radio (default: `true`; no effect
    /// without unrolling).
    pub taut_start: bool,
}

impl Default for InitialParams {
    fn default() -> Self {
        Self {
            radio_height_m: 1.5,
            radio_offset_m: [0.0, 0.0],
            taut_start: true,
        }
    }
}

/// Everything a flight needs. `Default` is the realistic whole flight, 4–7 m/s to burst at
/// about 34 km.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlightParams {
    /// The air (default: US Standard Atmosphere 1976).
    pub atmosphere: Atmosphere,
    /// The ball.
    pub balloon: BallParams,
    /// The string.
    pub string: StringParams,
    /// The radio.
    pub radio: RadioParams,
    /// The wind (default: the default profile, no gusts).
    pub wind: WindConfig,
    /// Time stepping (default: Δt = 0.1 s, p = 2).
    pub solver: TdgOptions,
    /// Initial placement.
    pub initial: InitialParams,
    /// Aerodynamic forces on (default: `true`; off for the pendulum validation).
    pub aerodynamics: bool,
    /// α of the Euler-parameter normalisation, τ = α·Δt (default: `0.1`).
    pub normalisation_alpha: f64,
    /// Project the Euler parameters back onto |ε| = 1, ε·ε̇ = 0 after every slab (an addition
    /// to the paper's τ² normalisation row, which alone leaves | |ε|² − 1 | near 1e-5 here;
    /// see src/solver/numerics.md) (default: `true`).
    pub euler_projection: bool,
    /// How far the air's first-order expansion about the point where the wind field was last
    /// evaluated is trusted, as the phase k·r that the field's fastest wave (wavenumber k)
    /// moves through over the distance r (default: `2e-3`: the expansion is off by at most
    /// about 2e-6 of the field's amplitude; 0: the field afresh at every point of every Newton
    /// iterate). Only winds with gusts or vertical air motion use it. See `src/flight/air.rs`.
    pub air_expansion_phase: f64,
    /// Slab length right after the events that jerk the train (the string's snap when the
    /// unwinder stops, the burst and the parachute's opening), s (default: `0.01`): the
    /// radio bounces on the string at a period of about 0.2 s there, which the nominal Δt
    /// cannot resolve, so its peak acceleration would depend on Δt.
    pub event_step_s: f64,
    /// How long after such an event the slabs stay at `event_step_s`, s (default: `8.0`).
    pub event_window_s: f64,
    /// The parachute between the balloon and the line (default: a 0.35 m canopy; `null`: a
    /// train without one, whose remnant alone slows the fall).
    pub parachute: Option<ParachuteParams>,
    /// Burst, descent and the ground ([`DescentParams`]).
    pub descent: DescentParams,
    /// The seeded scatter of the drag, the fill and the mean wind, for ensembles
    /// ([`super::scatter::ScatterParams`]; default: none).
    pub scatter: super::scatter::ScatterParams,
    /// A failure to fly, the line breaking ([`super::failure::FailureParams`]; default: none).
    pub failure: super::failure::FailureParams,
    /// The train as a list of parts, top to bottom ([`TrainPart`]), instead of `balloon`,
    /// `parachute`, `string` and `radio` (default: none, those keys). Emptied by
    /// [`FlightParams::resolve_train`], which the config loader and [`Flight::new`] call.
    ///
    /// [`Flight::new`]: super::Flight::new
    #[serde(with = "serde_yaml_ng::with::singleton_map_recursive")]
    pub train: Option<Vec<TrainPart>>,
    /// Payloads below the top line, each with the line under it, top to bottom (from
    /// `train`; default: none).
    #[serde(skip)]
    pub payloads: Vec<PayloadSegment>,
    /// Wind CSV text for `wind.kind: table` (not from YAML; the caller reads the file).
    #[serde(skip)]
    pub wind_table_csv: Option<String>,
}

impl Default for FlightParams {
    fn default() -> Self {
        Self {
            atmosphere: Atmosphere::Standard1976,
            balloon: BallParams::default(),
            string: StringParams::default(),
            radio: RadioParams::default(),
            wind: WindConfig::default(),
            solver: TdgOptions::default(),
            initial: InitialParams::default(),
            aerodynamics: true,
            normalisation_alpha: 0.1,
            euler_projection: true,
            air_expansion_phase: super::air::PHASE,
            event_step_s: 0.01,
            event_window_s: 8.0,
            parachute: Some(ParachuteParams::default()),
            descent: DescentParams::default(),
            scatter: Default::default(),
            failure: Default::default(),
            train: None,
            payloads: Vec::new(),
            wind_table_csv: None,
        }
    }
}

impl FlightParams {
    /// Validation case B of physics-anchors.md: still constant air, a fixed 1.25 m sphere of
    /// 0.5228 kg with C_D 0.27, 30 m string (1 mm, 0.5 g/m, EA 3900 N, normal C_D 1.2, 20
    /// elements), 0.25 kg radio with C_D·A 0.017 m², at rest with the radio 3 m sideways.
    /// Bodies are point-like (no attachment offsets), the radio has no buoyancy.
    pub fn validation_case_b() -> Self {
        Self {
            atmosphere: Atmosphere::validation_case_b(),
            balloon: BallParams {
                model: BallModel::Fixed {
                    diameter_m: 1.25,
                    mass_kg: 0.5228,
                },
                drag: DragLaw::Constant { cd: 0.27 },
                added_mass_coefficient: 0.5,
                attachment_offset_m: 0.0,
                unwinder_mass_kg: 0.0,
                ..BallParams::default()
            },
            string: StringParams {
                full_length_m: 30.0,
                initial_length_m: 30.0,
                payout_speed_mps: 0.0,
                elements: 20,
                diameter_m: 1e-3,
                mass_per_length_kgpm: 5e-4,
                axial_stiffness_n: 3900.0,
                skin_friction_k: 1.0,
                normal_cd: Some(1.2),
                // MoorDyn's case B line has no internal damping (BA = 0), nor has the paper's.
                axial_damping_s: 0.0,
            },
            radio: RadioParams {
                mass_kg: 0.25,
                drag_area_m2: 0.017,
                volume_m3: 0.0,
                attachment_offset_m: 0.0,
                ..RadioParams::default()
            },
            wind: WindConfig {
                kind: crate::physics::wind::WindKind::Calm,
                ..WindConfig::default()
            },
            initial: InitialParams {
                radio_height_m: 0.0,
                radio_offset_m: [3.0, 0.0],
                ..InitialParams::default()
            },
            parachute: None,
            ..Self::default()
        }
    }

    /// The train the take-off scenarios were validated with: balloon–line–radio, no
    /// parachute, 0.65 kg nozzle lift (slower than the crews' fill, as the paper's flight).
    fn before_issue_9() -> Self {
        let mut p = Self {
            parachute: None,
            ..Self::default()
        };
        if let BallModel::Gas(b) = &mut p.balloon.model {
            b.fill = crate::physics::balloon::Fill::NozzleLiftKg(0.65);
        }
        p
    }

    /// The paper's take-off run (Figures 4–5): wind (15) with gusts, a 30 m string paid out at
    /// 0.5 m/s from 3 m.
    pub fn paper_takeoff() -> Self {
        let mut p = Self::before_issue_9();
        p.wind.kind = crate::physics::wind::WindKind::Paper;
        p.wind.gusts.enabled = true;
        p.string.full_length_m = 30.0;
        p.string.initial_length_m = 3.0;
        p.string.payout_speed_mps = 0.5;
        // The paper's string is elastic, without the material damping of the default line.
        p.string.axial_damping_s = 0.0;
        p
    }

    /// A gusty launch for the acceleration flag (`launch-config/gusty-accel.yaml`): the default
    /// flight with strong gusts (σ = 1.8 m/s per component, Dryden L = 100 m, 0.01–2 Hz) on a
    /// 50 m string, in which the radio's specific force exceeds 2 g in some intervals only.
    pub fn gusty_accel() -> Self {
        let mut p = Self::before_issue_9();
        p.string.full_length_m = 50.0;
        p.wind.gusts.enabled = true;
        p.wind.gusts.sigma_mps = 1.8;
        p.wind.gusts.length_scale_m = 100.0;
        p
    }
}
