//! The assembled flight: ball, string and radio (Freund & Reivinen eq. 1–10) on the TDG slab
//! solver, one step at a time with a typed outcome, from launch through burst and descent to
//! the landing.
//!
//! # Design
//! - **Coordinates** run along the chain so the coupling is banded (width 9): radio (x1..x3,
//!   ε1..ε4), the string's interior nodes 1..N−1 (3 each, radio end to ball end), ball (x, ε).
//! - **The train** ([`train`]) is a list of parts; a passive payload between two lines is one
//!   of those nodes with its own lumped mass, drag, buoyancy and added mass, and each element
//!   takes its own line's properties, so a dual payload keeps the band of a single string.
//!   Only the line under the balloon pays out from the unwinder.
//! - **Strong kinematic coupling at the string ends**: the string's end nodes are not
//!   unknowns; they sit at the bodies' attachment points (radio x_r + r_r·T_r e3, ball
//!   x_b − r_b·T_b e3, the paper's y^r = −T r), so the string force S·n acts there and gives the
//!   moment e_ijk T_j(d F^a_k − r S n_k). The TDG weak treatment is kept for the time
//!   interfaces only (the paper enforces eq. 10 weakly as well; with the mapping s = s'·a(t) the
//!   strong form is simpler and exact).
//! - **String**: N linear elements along s' ∈ [0, 1], rest length a(t)/N each; S = EA(λ − 1),
//!   tension only, with a C¹ toe of width 5e-4 in strain at slack
//!   ([`model::STRING_STRAIN_SMOOTHING`]), plus the line's material damping β·k(ε)·ε̇ (k the
//!   tangent stiffness, β = `axial_damping_s`, 0 for the paper's elastic string; see
//!   [`model::string_damping_ratio`]); skin friction kπDμu_t, normal drag ½C_D(Re)·D·ρ|u_n|u_n and added mass
//!   ρ·πD²/4 on the normal acceleration, evaluated at each element's midpoint and lumped half to
//!   each end. **Lumped masses**: ρa/N per interior node, ρa/(2N) at each end, carried by the
//!   radio and by the ball (at their mass centres; a 0.1–1 g simplification).
//! - **Unrolling** at constant ȧ: in the mapped coordinate the material flows from the ball
//!   towards the radio. Each lumped cell's momentum balance is written in flux form
//!   d/dt(m_k ẋ_k) = F_k + Φ_{k+½}ẋ_{k+1} − Φ_{k−½}ẋ_k (upwind: mass arrives with the velocity of
//!   the neighbour on the ball side, the ball's own velocity at the coil), and the ball loses
//!   Φ_{N−½} with its own velocity, so total mass is constant and total momentum changes only by
//!   external forces, while the coupling stays banded.
//! - **Bodies** (eq. 4–6): isotropic I, gravity, buoyancy ρVg at the mass centre, eq. 6 drag
//!   with the κ split at the aerodynamic centre (offset d), added mass Δm·ẍ (0.5ρV for the
//!   balloon). Euler parameters, T from eq. 2, ω = 2Eε̇ (eq. 3); the rows 1–3 read
//!   I·2Eε̈ − M = 0 and row 4 is I[τ²·(d²/dt²)(|ε|²)/2 + |ε|² − 1] with τ = α·Δt. The body's
//!   relative velocity is taken at its mass centre.
//! - **The air's acceleration**: every body and string element feels the inertial force of
//!   the moving air, (ρV + Δm)·Du/Dt − Δm·ẍ (displaced air and added mass; the normal
//!   components for the string, ρπD²/4 each), with Du/Dt = ∂u/∂t + (∇u)·u of the whole wind
//!   field ([`Wind::material_acceleration`]).
//! - **Normalisation, added to the paper**: the τ² row alone leaves | |ε|² − 1 | near 1e-6
//!   (its Galerkin enforcement holds only in the slab mean), so after every slab the end state
//!   is projected onto |ε| = 1, ε·ε̇ = 0 keeping ω (`SecondOrderSystem::project_state`,
//!   [`FlightParams::euler_projection`]); src/solver/numerics.md has both figures.
//! - **Taut start**: with unrolling the ball starts moving away from the radio at the payout
//!   speed ([`InitialParams::taut_start`]), so the string neither goes slack at release nor
//!   snatches the radio.
//! - **Exact Jacobian**, element by element: each string element's forces are differentiated
//!   with respect to its two ends' kinematics (forward differentiation written out, scalar laws
//!   by `Dual64`), each body's rows by 30-lane vector duals (`DualSVec64`) over the body and its
//!   neighbouring node, and scattered into the bands; the derivatives include air density and
//!   wind through the positions. A unit test holds it against dual numbers of the whole
//!   residual, an integration test against central differences.
//! - **The whole flight**: at burst the gas leaves; the top body becomes the balloon's remnant,
//!   the unwinder and the parachute (if the train has one, [`ParachuteParams`]), whose drag
//!   area opens with the distance it travels through the air ([`descent`]). The radio lands
//!   when its mass centre reaches the ground height ([`DescentParams::ground_height_m`]):
//!   the slab that found the touchdown is flown again to end there, the radio is held at rest
//!   where it landed, and the rest of the train flies on and comes down beside it on a
//!   one-sided ground contact, the lines going slack ([`ground`]); once every point is at
//!   rest (or after [`GroundParams::max_settling_s`]) the whole train is frozen and
//!   [`Flight::step`] only advances the time. After the
//!   string's snap and after the burst the slabs are held at
//!   [`FlightParams::event_step_s`] for [`FlightParams::event_window_s`], so the radio's
//!   bounce on the string (about 0.2 s) is resolved whatever the nominal Δt.
//! - **A failure**: `flight.failure` breaks one string element at a configured instant
//!   ([`failure`]): a slab ends there, the element carries no force from then on, the slabs
//!   are held short as after the burst, and the radio's touchdown lands the flight even
//!   before a burst (only what still hangs from the radio then comes down onto the ground).
//! - **Accelerations** reported (state, IMU, frame peaks, flags) are solved from the equations
//!   of motion at the converged (t, q, q̇), one banded solve with the mass matrix: the slab
//!   polynomial's q̈ is of degree p − 2 and its peaks do not converge with Δt.
//! - **Wind**: [`Flight::set_wind`] replaces the field from a simulation time; a step never
//!   straddles that time, so a run with recorded wind inputs replays bit for bit.

mod air;
pub mod descent;
pub mod failure;
pub mod ground;
pub mod model;
pub mod params;
pub mod scatter;
pub mod train;

pub use descent::{DescentParams, Landing, ParachuteParams};
pub use failure::{FailureParams, LineBreak};
pub use ground::GroundParams;
pub use model::{FlightSystem, rotation};
pub use params::{BallModel, BallParams, FlightParams, InitialParams, RadioParams, StringParams};
pub use train::{LinePart, PayloadParams, PayloadSegment, TrainError, TrainPart, UnwinderPart};

use crate::physics::balloon::{Balloon, BalloonError, Fill};
use crate::physics::gust::GustError;
use crate::physics::wind::{Wind, WindError};
use crate::solver::{
    BandLu, Kinematics, Linearization, SecondOrderSystem, SolverError, SolverStats, TdgSolver,
};
use descent::Descent;
use ground::{Contact, OnGround};
use model::{Body, RADIO, e_times, euler, symmetry_axis};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Why a flight could not be built or continued.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlightError {
    /// A parameter out of range.
    #[error("{key} = {value}: {requirement}")]
    InvalidParameter {
        /// The parameter's key in the launch config.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The balloon cannot be filled as configured.
    #[error("balloon: {0}")]
    Balloon(#[from] BalloonError),
    /// The wind cannot be built.
    #[error("wind: {0}")]
    Wind(#[from] WindError),
    /// The gusts cannot be built.
    #[error("gusts: {0}")]
    Gust(#[from] GustError),
    /// The balloon's wake cannot be built.
    #[error(transparent)]
    Wake(#[from] crate::physics::wake::WakeError),
    /// The time stepping failed.
    #[error("solver: {0}")]
    Solver(#[from] SolverError),
    /// The train's list of parts cannot be flown.
    #[error(transparent)]
    Train(#[from] TrainError),
}

/// What a step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// Time advanced.
    Advanced,
    /// The string reached its full length at the end of this step.
    StringDeployed {
        /// Simulation time, s.
        time_s: f64,
    },
    /// The balloon reached its burst diameter at the end of this step: the gas is gone, the
    /// remnant and the parachute (if any) carry on.
    Burst {
        /// Simulation time, s.
        time_s: f64,
        /// Ball altitude, m.
        altitude_m: f64,
    },
    /// The parachute became fully open during this step.
    ParachuteOpen {
        /// Simulation time (the step's end), s.
        time_s: f64,
        /// Altitude of the top body, m.
        altitude_m: f64,
    },
    /// The radio touched the ground during this step, which ends at the touchdown; from now
    /// on it lies still, and the rest of the train comes down beside it ([`ground`]).
    Landed(Landing),
    /// The line broke ([`failure`]) at the start of this step, which did not advance the time.
    LineBreak {
        /// Simulation time, s.
        time_s: f64,
        /// The element that broke, from the radio's end.
        element: usize,
        /// Altitude of the radio, m.
        altitude_m: f64,
    },
}

/// Pose and motion of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyState {
    /// Mass-centre position (east, north, up from the launch point), m.
    pub position_m: [f64; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Kinematic acceleration, m/s²: what the equations of motion give at this instant's
    /// (t, q, q̇) of the converged solution (not the slab polynomial's second derivative).
    pub acceleration_mps2: [f64; 3],
    /// Euler parameters (ε1, ε2, ε3, ε4), ε4 the scalar part.
    pub orientation: [f64; 4],
    /// Angular velocity in the inertial frame, rad/s.
    pub angular_velocity_radps: [f64; 3],
}

/// The radio inside the last slab, for the downlink's sensors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RadioSample {
    /// Simulation time, s.
    pub time_s: f64,
    /// The body state at that time.
    pub body: BodyState,
    /// What an accelerometer at the mass centre reads: kinematic acceleration minus the
    /// gravity vector (so at rest it reads +g upwards), m/s², inertial frame.
    pub specific_force_mps2: [f64; 3],
}

/// Everything observable at the end of the last step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// Simulation time, s.
    pub time_s: f64,
    /// The ball.
    pub ball: BodyState,
    /// The radio.
    pub radio: BodyState,
    /// String points from the radio attachment to the ball attachment, m.
    pub string_nodes_m: Vec<[f64; 3]>,
    /// Element tensions from the radio end, N.
    pub tensions_n: Vec<f64>,
    /// Paid-out string length a(t), m.
    pub string_length_m: f64,
    /// Balloon diameter, m.
    pub balloon_diameter_m: f64,
    /// Air density at the ball, kg/m³.
    pub air_density_kgpm3: f64,
    /// Wind at the ball, m/s.
    pub wind_at_ball_mps: [f64; 3],
}

/// Corrections of the reported accelerations with the slab-end mass matrix: each divides the
/// error by about 200 inside a slab (test `sampled_accelerations_solve_the_equations_of_motion`:
/// from 0.85 relative for the polynomial's q̈ to 2e-5 after two), far below what the outputs
/// carry; each costs one residual, and a twin samples six times per slab.
pub const ACCELERATION_SWEEPS: usize = 2;

/// The factored mass matrix for the accelerations of one slab, keyed by the slab's end time;
/// filled on first use so that a flight nobody samples does not pay for it.
#[derive(Debug, Default)]
struct MassMatrixCache(std::sync::Mutex<Option<(u64, BandLu)>>);

impl Clone for MassMatrixCache {
    fn clone(&self) -> Self {
        let inner = self.0.lock().unwrap_or_else(|e| e.into_inner()).clone();
        Self(std::sync::Mutex::new(inner))
    }
}

/// A flight in progress.
#[derive(Debug, Clone)]
pub struct Flight {
    sys: FlightSystem,
    solver: TdgSolver,
    pending_wind: Vec<(f64, Wind)>,
    deployed: bool,
    parachute_reported: bool,
    /// Slabs are held at `event_step_s` until this time (after a snap, the burst).
    refine_until_s: f64,
    /// The factored mass matrix of the last slab's end (see `equation_accelerations`).
    mass_lu: MassMatrixCache,
    /// From the radio's touchdown on: the radio lying there, the train coming to rest and,
    /// once it has, frozen ([`ground`]).
    ground: Option<OnGround>,
    seed: u64,
}

fn positive(key: &'static str, value: f64) -> Result<f64, FlightError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FlightError::InvalidParameter {
            key,
            value,
            requirement: "must be finite and > 0",
        })
    }
}

fn non_negative(key: &'static str, value: f64) -> Result<f64, FlightError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(FlightError::InvalidParameter {
            key,
            value,
            requirement: "must be finite and >= 0",
        })
    }
}

impl Flight {
    /// Builds the flight; `seed` drives the gusts (and nothing else).
    pub fn new(mut params: FlightParams, seed: u64) -> Result<Self, FlightError> {
        params.resolve_train()?;
        let s = &params.string;
        if s.elements < 2 {
            return Err(FlightError::InvalidParameter {
                key: "string.elements",
                value: s.elements as f64,
                requirement: "must be >= 2",
            });
        }
        positive("string.full_length_m", s.full_length_m)?;
        positive("string.initial_length_m", s.initial_length_m)?;
        positive("string.axial_stiffness_n", s.axial_stiffness_n)?;
        positive("string.diameter_m", s.diameter_m)?;
        positive("string.mass_per_length_kgpm", s.mass_per_length_kgpm)?;
        non_negative("string.axial_damping_s", s.axial_damping_s)?;
        if s.initial_length_m > s.full_length_m {
            return Err(FlightError::InvalidParameter {
                key: "string.initial_length_m",
                value: s.initial_length_m,
                requirement: "must be <= string.full_length_m",
            });
        }
        if s.payout_speed_mps.is_nan() || s.payout_speed_mps < 0.0 {
            return Err(FlightError::InvalidParameter {
                key: "string.payout_speed_mps",
                value: s.payout_speed_mps,
                requirement: "must be >= 0",
            });
        }
        positive("radio.mass_kg", params.radio.mass_kg)?;
        positive("radio.inertia_kgm2", params.radio.inertia_kgm2)?;
        positive("balloon.inertia_kgm2", params.balloon.inertia_kgm2)?;
        if !params.balloon.drag.is_balloon_law() {
            return Err(FlightError::InvalidParameter {
                key: "balloon.drag",
                value: f64::NAN,
                requirement: "law = sphere is not a balloon law: its drag crisis makes the drag \
                              force fall as the speed rises (use balloon or constant)",
            });
        }
        positive("normalisation_alpha", params.normalisation_alpha)?;
        positive("event_step_s", params.event_step_s)?;
        if !(params.air_expansion_phase.is_finite()
            && (0.0..=0.1).contains(&params.air_expansion_phase))
        {
            return Err(FlightError::InvalidParameter {
                key: "air_expansion_phase",
                value: params.air_expansion_phase,
                requirement: "must be within [0, 0.1] (0: the wind field at every point)",
            });
        }
        non_negative("event_window_s", params.event_window_s)?;
        for seg in &params.payloads {
            let l = &seg.line;
            if l.elements < 1 {
                return Err(FlightError::InvalidParameter {
                    key: "train.line.elements",
                    value: l.elements as f64,
                    requirement: "must be >= 1",
                });
            }
            positive("train.line.length_m", l.full_length_m)?;
            positive("train.line.axial_stiffness_n", l.axial_stiffness_n)?;
            positive("train.line.diameter_m", l.diameter_m)?;
            positive("train.line.mass_per_length_kgpm", l.mass_per_length_kgpm)?;
            non_negative("train.line.axial_damping_s", l.axial_damping_s)?;
            positive("train.payload.mass_kg", seg.payload.mass_kg)?;
            non_negative("train.payload.drag_area_m2", seg.payload.drag_area_m2)?;
            non_negative("train.payload.volume_m3", seg.payload.volume_m3)?;
            non_negative("train.payload.added_mass_kg", seg.payload.added_mass_kg)?;
        }
        params.solver.validate()?;
        // Elements count from the radio end over every line of the train.
        let elements = s.elements
            + params
                .payloads
                .iter()
                .map(|p| p.line.elements)
                .sum::<usize>();
        params.failure.validate(elements)?;
        positive("balloon.drag_factor", params.balloon.drag_factor)?;
        params.scatter.validate()?;
        let draw = scatter::draw(&params.scatter, seed);
        params.balloon.drag_factor *= draw.drag_factor;
        if let BallModel::Gas(b) = &mut params.balloon.model {
            b.fill = match b.fill {
                Fill::NozzleLiftKg(n) => Fill::NozzleLiftKg(n * draw.fill_factor),
                Fill::FreeLiftKg(f) => Fill::FreeLiftKg(f * draw.fill_factor),
            };
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let wind = params
            .wind
            .build(params.wind_table_csv.as_deref(), &mut rng)?;
        let wind = match draw.wind_error {
            Some(e) => wind.with_mean_error(e),
            None => wind,
        };
        let string_mass = s.mass_per_length_kgpm * s.full_length_m;
        let chute_mass = match &params.parachute {
            Some(c) => {
                positive("parachute.canopy_diameter_m", c.canopy_diameter_m)?;
                positive("parachute.drag_coefficient", c.drag_coefficient)?;
                positive("parachute.mass_kg", c.mass_kg)?;
                positive("parachute.inflation_diameters", c.inflation_diameters)?;
                c.mass_kg
            }
            None => 0.0,
        };
        let dp = &params.descent;
        if !(0.0..=1.0).contains(&dp.remnant_mass_share) {
            return Err(FlightError::InvalidParameter {
                key: "descent.remnant_mass_share",
                value: dp.remnant_mass_share,
                requirement: "must be within 0..=1",
            });
        }
        positive("descent.remnant_drag_area_m2", dp.remnant_drag_area_m2)?;
        dp.ground.validate()?;
        if !dp.ground_height_m.is_finite() || dp.ground_height_m > params.initial.radio_height_m {
            return Err(FlightError::InvalidParameter {
                key: "descent.ground_height_m",
                value: dp.ground_height_m,
                requirement: "must be finite and not above the radio at launch",
            });
        }
        // The parachute hangs packed under the balloon until the burst: part of the top body.
        let top_extra = params.balloon.unwinder_mass_kg + chute_mass;
        let (balloon, ball_fixed_mass) = match params.balloon.model {
            BallModel::Gas(bp) => {
                let payload = params.hanging_mass_kg() + top_extra;
                let mut b = Balloon::fill(&bp, payload, &params.atmosphere.air(0.0))?;
                if dp.burst_scatter {
                    // Drawn after the gusts, so switching the scatter leaves them alone.
                    let u: f64 = rng.random();
                    b.burst_diameter_m = descent::scattered_burst_diameter_m(b.burst_diameter_m, u);
                }
                (Some(b), b.total_mass_kg() + top_extra)
            }
            BallModel::Fixed {
                diameter_m,
                mass_kg,
            } => {
                positive("balloon.model.fixed.diameter_m", diameter_m)?;
                positive("balloon.model.fixed.mass_kg", mass_kg)?;
                (None, mass_kg + top_extra)
            }
        };
        // Drawn after the wind, so enabling the wake leaves the wind of a seed as it was.
        let wake = if params.balloon.wake.enabled {
            let diameter = |z: f64| match &balloon {
                Some(b) => b.diameter_m(&params.atmosphere.air(z)),
                None => match params.balloon.model {
                    BallModel::Fixed { diameter_m, .. } => diameter_m,
                    BallModel::Gas(_) => 1.0,
                },
            };
            Some(crate::physics::wake::Wake::sample(
                &params.balloon.wake,
                diameter,
                &mut rng,
            )?)
        } else {
            None
        };
        let r = &params.radio;
        let b = &params.balloon;
        let g = params.atmosphere.gravity(0.0);
        // The chain from the radio up: the lower lines with the payload at each one's top
        // end, then the top line; each line statically stretched by the weight below its
        // middle.
        let (mut lines, mut element_line) = (Vec::new(), Vec::new());
        let (mut base, mut payload_at) = (vec![r.mass_kg], vec![None]);
        let mut rest = Vec::new();
        let mut below = r.mass_kg;
        for seg in params.payloads.iter().rev() {
            let l = seg.line;
            let n = l.elements;
            let m_el = l.mass_per_length_kgpm * l.full_length_m / n as f64;
            *base.last_mut().expect("the radio") += 0.5 * m_el;
            for _ in 1..n {
                base.push(m_el);
                payload_at.push(None);
            }
            base.push(0.5 * m_el + seg.payload.mass_kg);
            payload_at.push(Some(seg.payload));
            let line_mass = m_el * n as f64;
            let stretch = 1.0 + (below + 0.5 * line_mass) * g / l.axial_stiffness_n;
            rest.extend(std::iter::repeat_n(l.full_length_m / n as f64 * stretch, n));
            below += line_mass + seg.payload.mass_kg;
            element_line.extend(std::iter::repeat_n(lines.len(), n));
            lines.push(l);
        }
        let top_first = base.len() - 1;
        element_line.extend(std::iter::repeat_n(lines.len(), s.elements));
        lines.push(*s);
        for _ in 1..s.elements {
            base.push(0.0);
            payload_at.push(None);
        }
        base.push(0.0);
        payload_at.push(None);
        let stretch = 1.0 + (below + 0.5 * string_mass) * g / s.axial_stiffness_n;
        let n = element_line.len();
        let sys = FlightSystem {
            lines,
            element_line,
            point_base_mass: base,
            point_payload: payload_at,
            top_first,
            wake,
            radio: Body {
                inertia: r.inertia_kgm2,
                attach: r.attachment_offset_m,
                aero_offset: r.aero_offset_m,
                kappa: r.kappa,
                added_mass_kg: r.added_mass_kg,
            },
            ball: Body {
                inertia: b.inertia_kgm2,
                attach: -b.attachment_offset_m,
                aero_offset: b.aero_offset_m,
                kappa: b.kappa,
                added_mass_kg: 0.0,
            },
            ball_mass0: ball_fixed_mass + string_mass,
            n_el: n,
            air: air::AirField::new(wind, params.air_expansion_phase),
            balloon,
            params: params.clone(),
            descent: None,
            line_break: None,
            ground: None,
        };
        // Initial placement: straight lines, statically stretched by the weight below.
        let dim = 14 + 3 * (n - 1);
        let mut q = vec![0.0; dim];
        let mut v = vec![0.0; dim];
        let top_len = s.initial_length_m * stretch;
        rest.extend(std::iter::repeat_n(top_len / s.elements as f64, s.elements));
        let len = if top_first == 0 {
            top_len
        } else {
            rest.iter().sum::<f64>()
        };
        // Where node k sits along the chord (a single line: k/N, as it always was).
        let along = |k: usize| {
            if top_first == 0 {
                k as f64 / n as f64
            } else {
                rest[..k].iter().sum::<f64>() / len
            }
        };
        let [ox, oy] = params.initial.radio_offset_m;
        let horizontal = (ox * ox + oy * oy).sqrt();
        if horizontal >= len {
            return Err(FlightError::InvalidParameter {
                key: "initial.radio_offset_m",
                value: horizontal,
                requirement: "must be shorter than the string",
            });
        }
        let ra = [
            ox,
            oy,
            params.initial.radio_height_m + r.attachment_offset_m,
        ];
        let ba = [
            0.0,
            0.0,
            ra[2] + (len * len - horizontal * horizontal).sqrt(),
        ];
        q[RADIO..RADIO + 3].copy_from_slice(&[ox, oy, params.initial.radio_height_m]);
        q[RADIO + 6] = 1.0;
        for k in 1..n {
            let f = along(k);
            let i = sys.node(k);
            for c in 0..3 {
                q[i + c] = ra[c] + f * (ba[c] - ra[c]);
            }
        }
        let bi = sys.ball_index();
        q[bi..bi + 3].copy_from_slice(&[0.0, 0.0, ba[2] + b.attachment_offset_m]);
        q[bi + 6] = 1.0;
        if params.initial.taut_start && s.initial_length_m < s.full_length_m {
            // The ball leaves at the payout speed along the string, the string with it in
            // proportion, the radio at rest: the string starts neither slack nor snatching.
            let d = [ba[0] - ra[0], ba[1] - ra[1], ba[2] - ra[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let u = d.map(|c| c / l * s.payout_speed_mps);
            for k in top_first.max(1)..n {
                let i = sys.node(k);
                for c in 0..3 {
                    v[i + c] = u[c] * (k - top_first) as f64 / s.elements as f64;
                }
            }
            v[bi..bi + 3].copy_from_slice(&u);
        }
        let solver = TdgSolver::new(&sys, 0.0, &q, &v, params.solver.clone())?;
        let deployed = s.initial_length_m >= s.full_length_m;
        Ok(Self {
            sys,
            solver,
            pending_wind: Vec::new(),
            deployed,
            parachute_reported: false,
            refine_until_s: f64::NEG_INFINITY,
            mass_lu: MassMatrixCache::default(),
            ground: None,
            seed,
        })
    }

    /// The seed the flight was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Simulation time, s.
    pub fn time_s(&self) -> f64 {
        match &self.ground {
            Some(OnGround {
                frozen: Some((_, t)),
                ..
            }) => *t,
            Some(g) if g.resume.is_some() => g.landing.time_s,
            _ => self.solver.time(),
        }
    }

    /// The touchdown, once the radio has landed.
    pub fn landing(&self) -> Option<Landing> {
        self.ground.as_ref().map(|g| g.landing)
    }

    /// When the train came to rest on the ground after the radio's touchdown (or reached
    /// [`GroundParams::max_settling_s`]) and the physics stopped, if it has, s.
    pub fn at_rest_since_s(&self) -> Option<f64> {
        let (snap, _) = self.ground.as_ref()?.frozen.as_ref()?;
        Some(snap.time_s)
    }

    /// The balloon's diameter when it burst, if it has, m.
    pub fn burst_diameter_m(&self) -> Option<f64> {
        self.sys.descent.map(|d| d.burst_diameter_m)
    }

    /// When the balloon burst, if it has.
    pub fn burst_time_s(&self) -> Option<f64> {
        self.sys.descent.map(|d| d.burst_time_s)
    }

    /// Solver work counters.
    pub fn stats(&self) -> SolverStats {
        self.solver.stats()
    }

    /// The system (for diagnostics and tests).
    pub fn system(&self) -> &FlightSystem {
        &self.sys
    }

    /// The TDG solver state (for diagnostics and tests).
    pub fn solver(&self) -> &TdgSolver {
        &self.solver
    }

    /// Replaces the wind field from simulation time `from_time_s` on (at once if that is not
    /// in the future). Steps are shortened so that none straddles `from_time_s`.
    pub fn set_wind(&mut self, wind: Wind, from_time_s: f64) {
        // After the fields already due at the same time, so the last one given wins.
        let at = self
            .pending_wind
            .partition_point(|(t, _)| t.total_cmp(&from_time_s).is_le());
        self.pending_wind.insert(at, (from_time_s, wind));
    }

    /// Gives a copy of a flight in progress its own draw of the uncertain inputs still ahead,
    /// for an ensemble member (`sondetwin predict --at`): the balloon's drag factor is
    /// multiplied by the draw of `scatter` with `seed`, the wind in use gets the draw's mean
    /// error, and before the burst (with `burst_scatter`) the burst diameter is scattered
    /// about the one it had. The fill is behind the flight. Meant for a flight flown without
    /// scatter: a second call scatters again on top of the first.
    pub fn rescatter(&mut self, scatter: &scatter::ScatterParams, burst_scatter: bool, seed: u64) {
        let d = scatter::draw_always(scatter, seed);
        self.sys.params.balloon.drag_factor *= d.drag_factor;
        if let Some(e) = d.wind_error {
            let wind = self.sys.air.wind().clone().with_mean_error(e);
            self.sys.air.set(wind);
        }
        if burst_scatter && let Some(b) = &mut self.sys.balloon {
            b.burst_diameter_m =
                descent::scattered_burst_diameter_m(b.burst_diameter_m, d.burst_uniform);
        }
        self.seed = seed;
        self.solver.invalidate_jacobian();
    }

    /// Whether any fluctuation model is in use (gusts, vertical air motion, the balloon's
    /// wake).
    pub fn has_fluctuations(&self) -> bool {
        self.sys.air.wind().has_small_scales() || self.sys.wake.is_some()
    }

    /// Changes the solver's nominal slab length `flight.solver.dt_s` from now on (and with it
    /// the Euler parameters' normalisation time, derived from it): an ensemble member that flies
    /// without the fluctuation models needs no 0.1 s slabs (see
    /// [`crate::predict::EnsembleOptions::smooth_slab_s`]).
    pub fn set_nominal_slab(&mut self, dt_s: f64) -> Result<(), FlightError> {
        self.solver.set_nominal_dt(dt_s)?;
        self.sys.params.solver.dt_s = dt_s;
        Ok(())
    }

    /// Turns the fluctuation models off from now on (gusts, vertical air motion, the
    /// balloon's wake), in the wind in use and in the fields still due: an ensemble member
    /// started from a flight in progress flies the mean wind and its error only.
    pub fn without_fluctuations(&mut self) {
        let wind = self.sys.air.wind().clone().without_fluctuations();
        self.sys.air.set(wind);
        for (_, w) in &mut self.pending_wind {
            *w = std::mem::take(w).without_fluctuations();
        }
        self.sys.wake = None;
        self.sys.params.wind.gusts.enabled = false;
        self.sys.params.wind.vertical.enabled = false;
        self.sys.params.balloon.wake.enabled = false;
        self.solver.invalidate_jacobian();
    }

    /// Draws the fluctuation models still in use (gusts, vertical air motion, the wake) afresh
    /// from `seed`, with the config's parameters: an ensemble member started from a flight in
    /// progress must not know the gusts the flight itself will meet. The gust pattern keeps
    /// its drift, so the member goes on from where the flight was.
    pub fn reseed_fluctuations(&mut self, seed: u64) -> Result<(), FlightError> {
        // A stream of its own, apart from the config's seed and the scatter's.
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xf1c7_5eed);
        let p = &self.sys.params;
        let mut wind = self.sys.air.wind().clone();
        if wind.gusts().is_some() {
            let drift = wind.gusts().map(crate::physics::gust::Gusts::drift);
            let mut g = crate::physics::gust::Gusts::sample(&p.wind.gusts, &mut rng)?;
            if let Some(d) = drift {
                g.set_drift(d);
            }
            wind = wind.with_gusts(g);
        }
        if wind.vertical().is_some() {
            let v = crate::physics::vertical::VerticalAirMotion::sample(&p.wind.vertical, &mut rng)
                .map_err(WindError::from)?;
            wind = wind.with_vertical(v);
        }
        self.sys.air.set(wind);
        if self.sys.wake.is_some() {
            let balloon = self.sys.balloon;
            let atmosphere = &p.atmosphere;
            let fixed = match p.balloon.model {
                BallModel::Fixed { diameter_m, .. } => diameter_m,
                BallModel::Gas(_) => 1.0,
            };
            let diameter = |z: f64| match &balloon {
                Some(b) => b.diameter_m(&atmosphere.air(z)),
                None => fixed,
            };
            self.sys.wake = Some(crate::physics::wake::Wake::sample(
                &p.balloon.wake,
                diameter,
                &mut rng,
            )?);
        }
        self.solver.invalidate_jacobian();
        Ok(())
    }

    /// Puts the fields due by `t` in use (the last of them wins).
    fn apply_due_winds(&mut self, t: f64) {
        let due = self.pending_wind.partition_point(|(tw, _)| *tw <= t + 1e-9);
        if let Some((_, mut w)) = self.pending_wind.drain(..due).next_back() {
            w.continue_drift_of(self.sys.air.wind());
            self.sys.air.set(w);
            self.solver.invalidate_jacobian();
        }
    }

    /// Carries the gusts with the mean wind at the balloon for the step from `t` (the
    /// pattern's displacement continues; its rate holds for the step, so the field is a
    /// function of time alone within it and a redone step sees the same field).
    fn carry_gusts(&mut self, t: f64) {
        let z_ball = self.solver.positions()[self.sys.ball_index() + 2];
        self.sys.air.carry_gusts(t, z_ball);
    }

    /// The wind in use now.
    pub fn wind(&self) -> &Wind {
        self.sys.air.wind()
    }

    /// Advances by one slab.
    pub fn step(&mut self) -> Result<StepOutcome, FlightError> {
        if let Some(before) = self.ground.as_mut().and_then(|g| g.resume.take()) {
            // Before any wind due at the touchdown: the slab is flown again as it was.
            self.resume_from_touchdown(*before)?;
        }
        // Also on the ground, where the air moves nothing: the fields given after the landing
        // would otherwise pile up for as long as the radio transmits there.
        self.apply_due_winds(self.time_s());
        if let Some(g) = &mut self.ground {
            if let Some((_, t)) = &mut g.frozen {
                // At rest nothing moves; the radio goes on transmitting as time passes.
                *t += self.sys.params.solver.dt_s;
                return Ok(StepOutcome::Advanced);
            }
            return self.settle();
        }
        let t = self.time_s();
        let pending_break = match self.sys.line_break {
            None => self.sys.params.failure.line_break_at_s,
            Some(_) => None,
        };
        if let Some(tb) = pending_break.filter(|tb| t >= tb - 1e-9) {
            return Ok(self.break_line(t.max(tb)));
        }
        let mut t_stop = self.pending_wind.first().map_or(f64::INFINITY, |w| w.0);
        let sp = &self.sys.params.string;
        let t_deploy = if sp.payout_speed_mps > 0.0 {
            (sp.full_length_m - sp.initial_length_m) / sp.payout_speed_mps
        } else {
            f64::INFINITY
        };
        if !self.deployed {
            t_stop = t_stop.min(t_deploy);
        }
        if let Some(tb) = pending_break {
            t_stop = t_stop.min(tb);
        }
        if t < self.refine_until_s {
            t_stop = t_stop.min(t + self.sys.params.event_step_s);
        }
        self.carry_gusts(t);
        // Close to the burst or the ground the state before the step is kept, so that the
        // step can be redone to end at the burst or the touchdown itself: the burst's instant
        // then does not depend on Δt, and the train flies on from the touchdown.
        let saved = (self.near_burst() || self.near_ground()).then(|| self.solver.clone());
        self.solver.step_until(&self.sys, t_stop)?;
        let mut now = self.time_s();
        if !self.deployed && now >= t_deploy - 1e-9 {
            self.deployed = true;
            self.refine_until_s = now + self.sys.params.event_window_s;
            self.solver.invalidate_jacobian();
            return Ok(StepOutcome::StringDeployed { time_s: now });
        }
        let bi = self.sys.ball_index();
        let z_top = self.solver.positions()[bi + 2];
        if self.sys.descent.is_some() || self.sys.line_break.is_some() {
            // After the burst, or broken loose before it: the radio may have landed.
            if let Some(landing) = self.touchdown() {
                return self.land(landing, saved, now);
            }
        }
        if self.sys.descent.is_some() {
            self.advance_travel(now);
            if !self.parachute_reported && self.sys.descent.is_some_and(|d| d.parachute_open()) {
                self.parachute_reported = true;
                return Ok(StepOutcome::ParachuteOpen {
                    time_s: now,
                    altitude_m: z_top,
                });
            }
        } else if let Some(b) = self.sys.balloon {
            let mut d: f64 = b.diameter_m(&self.sys.params.atmosphere.air(z_top));
            if b.is_burst(d) {
                if let Some(before) = saved {
                    let t_b = self.burst_instant(&b);
                    if t_b < now - 1e-9 {
                        self.solver = before;
                        while self.solver.time() < t_b - 1e-12 {
                            self.solver.step_until(&self.sys, t_b)?;
                        }
                        now = self.solver.time();
                        let z = self.solver.positions()[bi + 2];
                        d = b.diameter_m(&self.sys.params.atmosphere.air(z));
                    }
                }
                let z_top = self.solver.positions()[bi + 2];
                let (q, v) = (self.solver.positions(), self.solver.velocities());
                let rate = Self::air_speed(&self.sys, q, v, now);
                let p = &self.sys.params;
                let remnant = b.balloon_mass_kg * p.descent.remnant_mass_share;
                let chute = p.parachute.map_or(0.0, |c| c.mass_kg);
                let string_mass = p.string.mass_per_length_kgpm * p.string.full_length_m;
                // The gas leaves with the ball's velocity: the train keeps its velocity.
                self.sys.ball_mass0 = remnant + p.balloon.unwinder_mass_kg + chute + string_mass;
                self.sys.descent = Some(Descent {
                    burst_time_s: now,
                    burst_diameter_m: d,
                    fixed_drag_area_m2: p.descent.remnant_drag_area_m2,
                    parachute: p.parachute,
                    travel_m: 0.0,
                    travel_time_s: now,
                    travel_rate_mps: rate,
                });
                self.solver.invalidate_jacobian();
                self.refine_until_s = now + self.sys.params.event_window_s;
                return Ok(StepOutcome::Burst {
                    time_s: now,
                    altitude_m: z_top,
                });
            }
        }
        Ok(StepOutcome::Advanced)
    }

    /// The parachute's travel through the air up to `now` (the end of the last slab): it grew
    /// at the rate the slab assumed; the next slab grows it at the present one.
    fn advance_travel(&mut self, now: f64) {
        let (q, v) = (self.solver.positions(), self.solver.velocities());
        let rate = Self::air_speed(&self.sys, q, v, now);
        if let Some(d) = &mut self.sys.descent {
            let inflating = d.parachute.is_some() && !d.parachute_open();
            d.travel_m += d.travel_rate_mps * (now - d.travel_time_s);
            d.travel_time_s = now;
            d.travel_rate_mps = rate;
            if inflating {
                // The drag area moves fast while the canopy opens: refresh the Jacobian.
                self.solver.invalidate_jacobian();
            }
        }
    }

    /// Whether the radio may reach the ground within the next slab (with a wide margin: the
    /// slab is kept to be flown again to the touchdown).
    fn near_ground(&self) -> bool {
        if self.sys.descent.is_none() && self.sys.line_break.is_none() {
            return false;
        }
        let (q, v) = (self.solver.positions(), self.solver.velocities());
        let speed =
            (v[RADIO] * v[RADIO] + v[RADIO + 1] * v[RADIO + 1] + v[RADIO + 2] * v[RADIO + 2])
                .sqrt();
        q[RADIO + 2] - self.sys.params.descent.ground_height_m
            <= 1.0 + 2.0 * speed * self.sys.params.solver.dt_s
    }

    /// Lays the radio on the ground at its touchdown, found in the last slab (which ended at
    /// `now`); `before` is the state before that slab. Until the next step the flight stands
    /// at the touchdown, with the last slab as it was for the outputs up to there; the next
    /// step flies the slab again to end at the touchdown, holds the radio there at rest and
    /// lets the rest of the train fly on onto the ground ([`ground`]). Without a state to fly
    /// again from, with nothing tied to the radio any more, or with no time to settle, the
    /// whole train freezes at the touchdown instead.
    fn land(
        &mut self,
        landing: Landing,
        before: Option<TdgSolver>,
        now: f64,
    ) -> Result<StepOutcome, FlightError> {
        // The radio as it lies, from the slab that found the touchdown.
        let mut snap = self.snapshot_at(landing.time_s);
        snap.radio.velocity_mps = [0.0; 3];
        snap.radio.acceleration_mps2 = [0.0; 3];
        snap.radio.angular_velocity_radps = [0.0; 3];
        snap.radio.position_m = landing.position_m;
        let settle =
            self.sys.params.descent.ground.max_settling_s > 0.0 && self.tied_points().count() > 0;
        let resume = before.filter(|_| settle).map(Box::new);
        let frozen = resume.is_none().then(|| (Box::new(snap.clone()), now));
        self.ground = Some(OnGround {
            landing,
            radio: snap.radio,
            resume,
            slow_since_s: None,
            frozen,
        });
        Ok(StepOutcome::Landed(landing))
    }

    /// Flies the slab that found the touchdown again from `before`, to end there, and holds
    /// the radio at rest where it landed, the ground under the train.
    fn resume_from_touchdown(&mut self, before: TdgSolver) -> Result<(), FlightError> {
        let on = self.ground.as_ref().expect("landed");
        let (landing, e) = (on.landing, on.radio.orientation);
        self.solver = before;
        while self.solver.time() < landing.time_s - 1e-12 {
            self.solver.step_until(&self.sys, landing.time_s)?;
        }
        self.advance_travel(self.solver.time());
        self.sys.ground = Some(Contact {
            height_m: self.sys.params.descent.ground_height_m,
            friction: self.sys.params.descent.ground.friction_coefficient,
        });
        let (mut q, mut v) = (
            self.solver.positions().to_vec(),
            self.solver.velocities().to_vec(),
        );
        let norm = e.iter().map(|x| x * x).sum::<f64>().sqrt();
        q[RADIO..RADIO + 3].copy_from_slice(&landing.position_m);
        q[RADIO + 3..RADIO + 7].copy_from_slice(&e.map(|x| x / norm));
        v[RADIO..RADIO + 7].fill(0.0);
        self.solver.set_state(&self.sys, &q, &v)?;
        Ok(())
    }

    /// The first coordinate of every point still tied to the radio through the line (every
    /// string node and payload and the top body, unless the line broke: those below the
    /// break).
    fn tied_points(&self) -> impl Iterator<Item = usize> + '_ {
        let n = self.sys.n_el;
        let (last_node, top) = match self.sys.line_break {
            // Node k hangs from the radio's side of element k − 1.
            Some(b) => (b.element.min(n - 1), false),
            None => (n - 1, true),
        };
        (1..=last_node)
            .map(|k| self.sys.node(k))
            .chain(top.then(|| self.sys.ball_index()))
    }

    /// One slab of the train coming to rest on the ground after the touchdown; at rest, or
    /// at the settling bound, the train is frozen as it lies.
    fn settle(&mut self) -> Result<StepOutcome, FlightError> {
        let p = self.sys.params.descent.ground;
        let landing = self.ground.as_ref().expect("on the ground").landing;
        let t = self.solver.time();
        let mut t_stop = self.pending_wind.first().map_or(f64::INFINITY, |w| w.0);
        t_stop = t_stop.min(landing.time_s + p.max_settling_s);
        if t < self.refine_until_s {
            t_stop = t_stop.min(t + self.sys.params.event_step_s);
        }
        self.carry_gusts(t);
        self.solver.step_until(&self.sys, t_stop)?;
        let now = self.solver.time();
        self.advance_travel(now);
        let v = self.solver.velocities();
        let speed = self
            .tied_points()
            .map(|i| (v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]).sqrt())
            .fold(0.0, f64::max);
        let at_rest = self
            .ground
            .as_mut()
            .expect("on the ground")
            .at_rest(now, speed, &p);
        if at_rest {
            let mut snap = self.snapshot();
            snap.ball.velocity_mps = [0.0; 3];
            snap.ball.acceleration_mps2 = [0.0; 3];
            snap.ball.angular_velocity_radps = [0.0; 3];
            self.ground.as_mut().expect("on the ground").frozen = Some((Box::new(snap), now));
        }
        Ok(StepOutcome::Advanced)
    }

    /// Breaks the line at `t` (the solver's time): the element carries nothing from now on,
    /// and the slabs are held short while the pieces jerk loose.
    fn break_line(&mut self, t: f64) -> StepOutcome {
        let element = self.sys.params.failure.element(self.sys.n_el);
        self.sys.line_break = Some(LineBreak { time_s: t, element });
        self.solver.invalidate_jacobian();
        self.refine_until_s = self.refine_until_s.max(t + self.sys.params.event_window_s);
        StepOutcome::LineBreak {
            time_s: t,
            element,
            altitude_m: self.solver.positions()[RADIO + 2],
        }
    }

    /// When the line broke, if it has.
    pub fn line_break(&self) -> Option<LineBreak> {
        self.sys.line_break
    }

    /// Whether the balloon is within 0.5 % of its burst diameter (before the burst).
    fn near_burst(&self) -> bool {
        match (&self.sys.balloon, &self.sys.descent) {
            (Some(b), None) => {
                let z = self.solver.positions()[self.sys.ball_index() + 2];
                let d: f64 = b.diameter_m(&self.sys.params.atmosphere.air(z));
                d >= 0.995 * b.burst_diameter_m
            }
            _ => false,
        }
    }

    /// The instant inside the last slab at which the balloon reached its burst diameter
    /// (bisection on the slab polynomial of its altitude).
    fn burst_instant(&self, b: &Balloon) -> f64 {
        let Some(slab) = self.solver.last_slab() else {
            return self.solver.time();
        };
        let bi = self.sys.ball_index();
        let burst = |t: f64| {
            let z = slab.coordinate(bi + 2, t)[0];
            b.is_burst(b.diameter_m(&self.sys.params.atmosphere.air(z)))
        };
        let (mut lo, mut hi) = (slab.start_time(), slab.end_time());
        if burst(lo) {
            return lo;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if burst(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }

    /// The top body's speed through the air, m/s.
    fn air_speed(sys: &FlightSystem, q: &[f64], v: &[f64], t: f64) -> f64 {
        let bi = sys.ball_index();
        let w = sys.air.wind().velocity([q[bi], q[bi + 1], q[bi + 2]], t);
        let u = [v[bi] - w[0], v[bi + 1] - w[1], v[bi + 2] - w[2]];
        (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
    }

    /// The radio's touchdown inside the last slab, if its mass centre reached the ground
    /// height there (the instant by bisection on the slab polynomial).
    fn touchdown(&self) -> Option<Landing> {
        let ground = self.sys.params.descent.ground_height_m;
        let slab = self.solver.last_slab()?;
        let z = |t: f64| slab.coordinate(RADIO + 2, t)[0];
        let (mut lo, mut hi) = (slab.start_time(), slab.end_time());
        if z(hi) > ground {
            return None;
        }
        if z(lo) <= ground {
            hi = lo;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if z(mid) > ground {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let c = |k: usize| slab.coordinate(RADIO + k, hi);
        let (x, y, zz) = (c(0), c(1), c(2));
        Some(Landing {
            time_s: hi,
            position_m: [x[0], y[0], zz[0]],
            touchdown_speed_mps: (x[1] * x[1] + y[1] * y[1] + zz[1] * zz[1]).sqrt(),
        })
    }

    /// The accelerations the equations of motion give at (t, q, q̇).
    ///
    /// The slab polynomial's own q̈ is only of degree p − 2 (constant within a slab at p = 2),
    /// so a peak taken from it moves with Δt and even with the Newton tolerance; the equations
    /// at the converged (t, q, q̇) converge with the solution itself. The residual is linear
    /// in q̈ with the mass matrix ∂r/∂q̈, which changes little within a slab: it is factored
    /// once per slab, at the slab's end, and [`ACCELERATION_SWEEPS`] corrections
    /// q̈ ← q̈ − M⁻¹r(t, q, q̇, q̈) from the polynomial's q̈ converge to round-off. If the mass
    /// matrix cannot be factored (it always can for the flight) the polynomial's q̈ is kept.
    fn equation_accelerations(&self, t: f64, q: &[f64], v: &[f64], guess: &[f64]) -> Vec<f64> {
        let mut cache = self.mass_lu.0.lock().unwrap_or_else(|e| e.into_inner());
        let key = self.solver.time().to_bits();
        if cache.as_ref().is_none_or(|c| c.0 != key) {
            *cache = self.factor_mass_matrix().map(|lu| (key, lu));
        }
        let Some((_, lu)) = cache.as_ref() else {
            return guess.to_vec();
        };
        let mut a = guess.to_vec();
        let mut r = vec![0.0; a.len()];
        for _ in 0..ACCELERATION_SWEEPS {
            if self
                .sys
                .residual(t, Kinematics { q, v, a: &a }, &mut r)
                .is_err()
            {
                return guess.to_vec();
            }
            lu.solve(&mut r);
            for (x, d) in a.iter_mut().zip(&r) {
                *x -= d;
            }
        }
        if a.iter().all(|x| x.is_finite()) {
            a
        } else {
            guess.to_vec()
        }
    }

    /// The mass matrix ∂r/∂q̈ at the solver's current state, factored.
    fn factor_mass_matrix(&self) -> Option<BandLu> {
        let (q, v, a) = (
            self.solver.positions(),
            self.solver.velocities(),
            self.solver.accelerations(),
        );
        let n = q.len();
        let w = self.sys.coupling_width();
        let mut lin = Linearization::zeros(n, w);
        let mut r = vec![0.0; n];
        self.sys
            .linearize(self.solver.time(), Kinematics { q, v, a }, &mut r, &mut lin)
            .ok()?;
        let mut lu = BandLu::new(n, w);
        lu.factor(&lin.m).ok()?;
        Some(lu)
    }

    fn body_state(&self, i0: usize, q: &[f64], v: &[f64], a: &[f64]) -> BodyState {
        let e = euler(q, i0 + 3);
        BodyState {
            position_m: [q[i0], q[i0 + 1], q[i0 + 2]],
            velocity_mps: [v[i0], v[i0 + 1], v[i0 + 2]],
            acceleration_mps2: [a[i0], a[i0 + 1], a[i0 + 2]],
            orientation: e.coords.into(),
            angular_velocity_radps: e_times(&e, &euler(v, i0 + 3)).into(),
        }
    }

    /// Everything observable at [`Flight::time_s`].
    pub fn snapshot(&self) -> Snapshot {
        if let Some((snap, t)) = self.ground.as_ref().and_then(|g| g.frozen.as_ref()) {
            return Snapshot {
                time_s: *t,
                ..(**snap).clone()
            };
        }
        if let Some(g) = self.ground.as_ref().filter(|g| g.resume.is_some()) {
            // Standing at the touchdown, the last slab beyond it.
            return self.snapshot_at(g.landing.time_s);
        }
        let (t, q, v) = (
            self.time_s(),
            self.solver.positions(),
            self.solver.velocities(),
        );
        let a = self.equation_accelerations(t, q, v, self.solver.accelerations());
        self.snapshot_of(t, q, v, &a)
    }

    /// Everything observable at `t_s` inside the last slab (clamped to it), from the slab's
    /// solution polynomials, so outputs land on their own instants whatever the step.
    pub fn snapshot_at(&self, t_s: f64) -> Snapshot {
        if let Some((snap, t)) = self.ground.as_ref().and_then(|g| g.frozen.as_ref()) {
            if t_s >= snap.time_s {
                return Snapshot {
                    time_s: t_s.min(*t),
                    ..(**snap).clone()
                };
            }
        }
        let Some(slab) = self.solver.last_slab() else {
            return self.snapshot();
        };
        let t = t_s.clamp(slab.start_time(), slab.end_time());
        let dim = self.solver.positions().len();
        let (mut q, mut v, mut a) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
        for k in 0..dim {
            [q[k], v[k], a[k]] = slab.coordinate(k, t);
        }
        let a = self.equation_accelerations(t, &q, &v, &a);
        self.snapshot_of(t, &q, &v, &a)
    }

    fn snapshot_of(&self, t: f64, q: &[f64], v: &[f64], a: &[f64]) -> Snapshot {
        let sys = &self.sys;
        let n = sys.n_el;
        let bi = sys.ball_index();
        let attach = |i0: usize, off: f64| {
            let ax = symmetry_axis(&euler(q, i0 + 3));
            [
                q[i0] + off * ax[0],
                q[i0 + 1] + off * ax[1],
                q[i0 + 2] + off * ax[2],
            ]
        };
        let mut nodes = vec![attach(RADIO, sys.radio.attach)];
        for k in 1..n {
            let i = sys.node(k);
            nodes.push([q[i], q[i + 1], q[i + 2]]);
        }
        nodes.push(attach(bi, sys.ball.attach));
        let (len, _) = sys.string_length(t);
        let tensions = nodes
            .windows(2)
            .zip(sys.element_rest_lengths(t))
            .enumerate()
            .map(|(e, (w, (l0, ea)))| {
                if !failure::carries_force(sys.line_break, e) {
                    return 0.0;
                }
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                model::string_tension(l / l0 - 1.0, ea)
            })
            .collect();
        let zb = q[bi + 2];
        let air = sys.params.atmosphere.air(zb);
        let vol: f64 = sys.ball_volume(zb);
        let radio = match &self.ground {
            // The radio as it lies (its rows hold it there).
            Some(g) if t >= g.landing.time_s => g.radio,
            _ => self.body_state(RADIO, q, v, a),
        };
        Snapshot {
            time_s: t,
            ball: self.body_state(bi, q, v, a),
            radio,
            string_nodes_m: nodes,
            tensions_n: tensions,
            string_length_m: len,
            balloon_diameter_m: (vol * 6.0 / std::f64::consts::PI).cbrt(),
            air_density_kgpm3: air.density_kgpm3,
            wind_at_ball_mps: sys.air.wind().velocity([q[bi], q[bi + 1], zb], t),
        }
    }

    /// The radio at time `t_s` inside the last slab (clamped to it), from the slab's solution
    /// polynomials: the downlink samples its sensors from this.
    pub fn radio_at(&self, t_s: f64) -> RadioSample {
        if let Some(on) = &self.ground {
            if t_s >= on.landing.time_s {
                let g = self.sys.params.atmosphere.gravity(on.radio.position_m[2]);
                return RadioSample {
                    time_s: t_s.min(self.time_s()),
                    body: on.radio,
                    specific_force_mps2: [0.0, 0.0, g],
                };
            }
        }
        let Some(slab) = self.solver.last_slab() else {
            let s = self.snapshot();
            let g = self.sys.params.atmosphere.gravity(s.radio.position_m[2]);
            let a = s.radio.acceleration_mps2;
            return RadioSample {
                time_s: s.time_s,
                body: s.radio,
                specific_force_mps2: [a[0], a[1], a[2] + g],
            };
        };
        let t = t_s.clamp(slab.start_time(), slab.end_time());
        let dim = self.solver.positions().len();
        let (mut q, mut v, mut a) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
        slab.evaluate(t, &mut q, &mut v, &mut a);
        let a = self.equation_accelerations(t, &q, &v, &a);
        let body = self.body_state(RADIO, &q, &v, &a);
        let g = self.sys.params.atmosphere.gravity(q[2]);
        let acc = body.acceleration_mps2;
        RadioSample {
            time_s: t,
            body,
            specific_force_mps2: [acc[0], acc[1], acc[2] + g],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wind fields given after the landing are put in use as their time comes, as in flight,
    /// instead of piling up while the radio transmits on the ground; the last one due wins.
    #[test]
    fn wind_fields_given_on_the_ground_do_not_pile_up() {
        let mut f = Flight::new(FlightParams::paper_takeoff(), 3).unwrap();
        f.step().unwrap();
        let t = f.time_s();
        let landing = Landing {
            time_s: t,
            position_m: [0.0; 3],
            touchdown_speed_mps: 0.0,
        };
        assert!(matches!(
            f.land(landing, None, t).unwrap(),
            StepOutcome::Landed(_)
        ));
        for k in 0..1000 {
            let at = f.time_s();
            f.set_wind(Wind::calm(), at);
            f.set_wind(Wind::paper(), at);
            f.step().unwrap();
            assert!(f.pending_wind.is_empty(), "after {k} steps on the ground");
        }
        assert_eq!(f.wind(), &Wind::paper());
        // One due later stays queued until its time.
        f.set_wind(Wind::calm(), f.time_s() + 10.0);
        f.step().unwrap();
        assert_eq!(f.pending_wind.len(), 1);
        assert_eq!(f.wind(), &Wind::paper());
    }

    /// The reported accelerations, from the slab-end mass matrix and two corrections, equal a
    /// fresh solve with the mass matrix of the sampled instant itself.
    #[test]
    fn sampled_accelerations_solve_the_equations_of_motion() {
        let mut f = Flight::new(FlightParams::paper_takeoff(), 3).unwrap();
        while f.time_s() < 8.0 {
            f.step().unwrap();
        }
        let slab = f.solver().last_slab().unwrap().clone();
        let t = slab.start_time() + 0.37 * slab.duration();
        let n = f.solver().positions().len();
        let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        slab.evaluate(t, &mut q, &mut v, &mut a);
        let got = f.equation_accelerations(t, &q, &v, &a);
        let w = f.sys.coupling_width();
        let mut lin = Linearization::zeros(n, w);
        let mut r = vec![0.0; n];
        f.sys
            .linearize(
                t,
                Kinematics {
                    q: &q,
                    v: &v,
                    a: &a,
                },
                &mut r,
                &mut lin,
            )
            .unwrap();
        let mut lu = BandLu::new(n, w);
        lu.factor(&lin.m).unwrap();
        lu.solve(&mut r);
        let (mut worst, mut moved) = (0.0f64, 0.0f64);
        for i in 0..n {
            let exact = a[i] - r[i];
            worst = worst.max((got[i] - exact).abs() / (1.0 + exact.abs()));
            moved = moved.max((a[i] - exact).abs() / (1.0 + exact.abs()));
        }
        println!("polynomial q̈ off by {moved:.2e}, reported off by {worst:.2e} (relative)");
        assert!(
            moved > 1e-6,
            "the polynomial's q̈ already solved the equations"
        );
        assert!(worst < 1e-4, "{worst:e}");
    }

    /// The air's expansion: a phase outside [0, 0.1] is refused by name; 0 turns the memo off
    /// and a gust-free flight never uses it, so both fly as the field evaluated at every point.
    #[test]
    fn the_air_expansion_phase_is_checked_and_a_gust_free_flight_ignores_it() {
        for bad in [-1e-3, 0.2, f64::NAN] {
            let p = FlightParams {
                air_expansion_phase: bad,
                ..FlightParams::default()
            };
            let Err(e) = Flight::new(p, 1) else {
                panic!("air_expansion_phase = {bad} accepted")
            };
            let e = e.to_string();
            assert!(e.contains("air_expansion_phase"), "{e}");
        }
        let fly = |phase: f64| {
            let mut f = Flight::new(
                FlightParams {
                    air_expansion_phase: phase,
                    ..FlightParams::default()
                },
                1,
            )
            .unwrap();
            for _ in 0..50 {
                f.step().unwrap();
            }
            f.solver().positions().to_vec()
        };
        assert_eq!(fly(0.0), fly(super::air::PHASE));
    }

    /// With gusts the expansion is used, and over the first 20 s it moves the train by far
    /// less than halving the step does (measured: 1.2e-5 against 0.82 m). Both differences
    /// grow as the gusty trajectories diverge (at 60 s: 1.5 and 26 m), as any change at the
    /// solver's level does; the bench's `--before-after` holds them against such yardsticks.
    #[test]
    fn with_gusts_the_expansion_moves_the_train_far_less_than_halving_the_step() {
        let fly = |phase: f64, dt: f64| {
            let mut p = FlightParams {
                air_expansion_phase: phase,
                ..FlightParams::default()
            };
            p.wind.gusts.enabled = true;
            p.wind.gusts.sigma_mps = 1.5;
            p.solver.dt_s = dt;
            let mut f = Flight::new(p, 1).unwrap();
            while f.time_s() < 20.0 - 1e-9 {
                f.step().unwrap();
            }
            f.solver().positions().to_vec()
        };
        let gap = |a: &[f64], b: &[f64]| {
            // The largest difference of any coordinate (positions in m, Euler parameters).
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
        };
        let exact = fly(0.0, 0.1);
        let expanded = fly(super::air::PHASE, 0.1);
        let finer = fly(0.0, 0.05);
        let (by_expansion, by_step) = (gap(&exact, &expanded), gap(&exact, &finer));
        println!(
            "after 20 s: the expansion moved the train by {by_expansion:.3e}, halving Δt by {by_step:.3e}"
        );
        assert!(by_expansion > 0.0, "the expansion was used");
        assert!(
            by_expansion < 1e-2 * by_step,
            "{by_expansion:e} against {by_step:e}"
        );
    }
}
