//! The assembled flight: ball, string and radio (Freund & Reivinen eq. 1–10) on the TDG slab
//! solver, one step at a time with a typed outcome.
//!
//! # Design
//! - **Coordinates** run along the chain so the coupling is banded (width 9): radio (x1..x3,
//!   ε1..ε4), the string's interior nodes 1..N−1 (3 each, radio end to ball end), ball (x, ε).
//! - **Strong kinematic coupling at the string ends**: the string's end nodes are not
//!   unknowns; they sit at the bodies' attachment points (radio x_r + r_r·T_r e3, ball
//!   x_b − r_b·T_b e3, the paper's y^r = −T r), so the string force S·n acts there and gives the
//!   moment e_ijk T_j(d F^a_k − r S n_k). The TDG weak treatment is kept for the time
//!   interfaces only (the paper enforces eq. 10 weakly as well; with the mapping s = s'·a(t) the
//!   strong form is simpler and exact).
//! - **String**: N linear elements along s' ∈ [0, 1], rest length a(t)/N each; S = EA(λ − 1),
//!   tension only, with a C¹ toe of width 5e-4 in strain at slack
//!   ([`model::STRING_STRAIN_SMOOTHING`]); skin friction kπDμu_t, normal drag ½C_D(Re)·D·ρ|u_n|u_n and added mass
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
//!   relative velocity is taken at its mass centre, and the air's own acceleration in the added
//!   mass term (Δm·Dv/Dt) is omitted.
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
//! - **Wind**: [`Flight::set_wind`] replaces the field from a simulation time; a step never
//!   straddles that time, so a run with recorded wind inputs replays bit for bit.

pub mod model;
pub mod params;

pub use model::{FlightSystem, rotation};
pub use params::{BallModel, BallParams, FlightParams, InitialParams, RadioParams, StringParams};

use crate::physics::balloon::{Balloon, BalloonError};
use crate::physics::gust::GustError;
use crate::physics::wind::{Wind, WindError};
use crate::solver::{SolverError, SolverStats, TdgSolver};
use model::{Body, RADIO, axis, e_times};
use rand::SeedableRng;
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
    /// The run has ended (burst) and cannot be stepped further.
    #[error("the flight ended at t = {time_s} s")]
    Ended {
        /// When it ended.
        time_s: f64,
    },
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
    /// The balloon reached its burst diameter: the run ends.
    Burst {
        /// Simulation time, s.
        time_s: f64,
        /// Ball altitude, m.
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
    /// Kinematic acceleration, m/s².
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

/// A flight in progress.
#[derive(Debug, Clone)]
pub struct Flight {
    sys: FlightSystem,
    solver: TdgSolver,
    pending_wind: Vec<(f64, Wind)>,
    deployed: bool,
    ended: bool,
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

impl Flight {
    /// Builds the flight; `seed` drives the gusts (and nothing else).
    pub fn new(params: FlightParams, seed: u64) -> Result<Self, FlightError> {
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
        positive("normalisation_alpha", params.normalisation_alpha)?;
        params.solver.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let wind = params
            .wind
            .build(params.wind_table_csv.as_deref(), &mut rng)?;
        let string_mass = s.mass_per_length_kgpm * s.full_length_m;
        let (balloon, ball_fixed_mass) = match params.balloon.model {
            BallModel::Gas(bp) => {
                let payload = params.radio.mass_kg + string_mass + params.balloon.unwinder_mass_kg;
                let b = Balloon::fill(&bp, payload, &params.atmosphere.air(0.0))?;
                (Some(b), b.total_mass_kg() + params.balloon.unwinder_mass_kg)
            }
            BallModel::Fixed {
                diameter_m,
                mass_kg,
            } => {
                positive("balloon.model.fixed.diameter_m", diameter_m)?;
                positive("balloon.model.fixed.mass_kg", mass_kg)?;
                (None, mass_kg + params.balloon.unwinder_mass_kg)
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
        let sys = FlightSystem {
            wake,
            radio: Body {
                mass_kg: r.mass_kg,
                inertia: r.inertia_kgm2,
                attach: r.attachment_offset_m,
                aero_offset: r.aero_offset_m,
                kappa: r.kappa,
                added_mass_kg: r.added_mass_kg,
            },
            ball: Body {
                mass_kg: ball_fixed_mass,
                inertia: b.inertia_kgm2,
                attach: -b.attachment_offset_m,
                aero_offset: b.aero_offset_m,
                kappa: b.kappa,
                added_mass_kg: 0.0,
            },
            ball_mass0: ball_fixed_mass + string_mass,
            n_el: s.elements,
            tau_s: params.normalisation_alpha * params.solver.dt_s,
            wind,
            balloon,
            params: params.clone(),
        };
        // Initial placement: straight string, statically stretched by the radio's weight.
        let n = s.elements;
        let dim = 14 + 3 * (n - 1);
        let mut q = vec![0.0; dim];
        let mut v = vec![0.0; dim];
        let g = params.atmosphere.gravity(0.0);
        let stretch = 1.0 + (r.mass_kg + 0.5 * string_mass) * g / s.axial_stiffness_n;
        let len = s.initial_length_m * stretch;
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
            let f = k as f64 / n as f64;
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
            for k in 1..n {
                let i = sys.node(k);
                for c in 0..3 {
                    v[i + c] = u[c] * k as f64 / n as f64;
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
            ended: false,
            seed,
        })
    }

    /// The seed the flight was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Simulation time, s.
    pub fn time_s(&self) -> f64 {
        self.solver.time()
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
        self.pending_wind.push((from_time_s, wind));
        self.pending_wind.sort_by(|a, b| a.0.total_cmp(&b.0));
    }

    /// The wind in use now.
    pub fn wind(&self) -> &Wind {
        &self.sys.wind
    }

    /// Advances by one slab.
    pub fn step(&mut self) -> Result<StepOutcome, FlightError> {
        if self.ended {
            return Err(FlightError::Ended {
                time_s: self.time_s(),
            });
        }
        let t = self.time_s();
        while let Some((tw, _)) = self.pending_wind.first() {
            if *tw <= t + 1e-9 {
                let (_, w) = self.pending_wind.remove(0);
                self.sys.wind = w;
                self.solver.invalidate_jacobian();
            } else {
                break;
            }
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
        self.solver.step_until(&self.sys, t_stop)?;
        let now = self.time_s();
        if !self.deployed && now >= t_deploy - 1e-9 {
            self.deployed = true;
            self.solver.invalidate_jacobian();
            return Ok(StepOutcome::StringDeployed { time_s: now });
        }
        if let Some(b) = &self.sys.balloon {
            let z = self.solver.positions()[self.sys.ball_index() + 2];
            let d: f64 = b.diameter_m(&self.sys.params.atmosphere.air(z));
            if b.is_burst(d) {
                self.ended = true;
                return Ok(StepOutcome::Burst {
                    time_s: now,
                    altitude_m: z,
                });
            }
        }
        Ok(StepOutcome::Advanced)
    }

    fn body_state(&self, i0: usize, q: &[f64], v: &[f64], a: &[f64]) -> BodyState {
        let e = [q[i0 + 3], q[i0 + 4], q[i0 + 5], q[i0 + 6]];
        let ed = [v[i0 + 3], v[i0 + 4], v[i0 + 5], v[i0 + 6]];
        BodyState {
            position_m: [q[i0], q[i0 + 1], q[i0 + 2]],
            velocity_mps: [v[i0], v[i0 + 1], v[i0 + 2]],
            acceleration_mps2: [a[i0], a[i0 + 1], a[i0 + 2]],
            orientation: e,
            angular_velocity_radps: e_times(&e, &ed),
        }
    }

    /// Everything observable at [`Flight::time_s`].
    pub fn snapshot(&self) -> Snapshot {
        self.snapshot_of(
            self.time_s(),
            self.solver.positions(),
            self.solver.velocities(),
            self.solver.accelerations(),
        )
    }

    /// Everything observable at `t_s` inside the last slab (clamped to it), from the slab's
    /// solution polynomials, so outputs land on their own instants whatever the step.
    pub fn snapshot_at(&self, t_s: f64) -> Snapshot {
        let Some(slab) = self.solver.last_slab() else {
            return self.snapshot();
        };
        let t = t_s.clamp(slab.start_time(), slab.end_time());
        let dim = self.solver.positions().len();
        let (mut q, mut v, mut a) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
        for k in 0..dim {
            [q[k], v[k], a[k]] = slab.coordinate(k, t);
        }
        self.snapshot_of(t, &q, &v, &a)
    }

    fn snapshot_of(&self, t: f64, q: &[f64], v: &[f64], a: &[f64]) -> Snapshot {
        let sys = &self.sys;
        let n = sys.n_el;
        let bi = sys.ball_index();
        let attach = |i0: usize, off: f64| {
            let e = [q[i0 + 3], q[i0 + 4], q[i0 + 5], q[i0 + 6]];
            let ax = axis(&e, &[0.0; 4], &[0.0; 4])[0];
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
        let l0 = len / n as f64;
        let tensions = nodes
            .windows(2)
            .map(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
                let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                model::string_tension(l / l0 - 1.0, sys.params.string.axial_stiffness_n)
            })
            .collect();
        let zb = q[bi + 2];
        let air = sys.params.atmosphere.air(zb);
        let vol: f64 = sys.ball_volume(zb);
        Snapshot {
            time_s: t,
            ball: self.body_state(bi, q, v, a),
            radio: self.body_state(RADIO, q, v, a),
            string_nodes_m: nodes,
            tensions_n: tensions,
            string_length_m: len,
            balloon_diameter_m: (vol * 6.0 / std::f64::consts::PI).cbrt(),
            air_density_kgpm3: air.density_kgpm3,
            wind_at_ball_mps: sys.wind.velocity([q[bi], q[bi + 1], zb], t),
        }
    }

    /// The radio at time `t_s` inside the last slab (clamped to it), from the slab's solution
    /// polynomials: the downlink samples its sensors from this.
    pub fn radio_at(&self, t_s: f64) -> RadioSample {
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
        let mut q = [0.0; 7];
        let mut v = [0.0; 7];
        let mut a = [0.0; 7];
        for k in 0..7 {
            [q[k], v[k], a[k]] = slab.coordinate(RADIO + k, t);
        }
        let body = self.body_state(0, &q, &v, &a);
        let g = self.sys.params.atmosphere.gravity(q[2]);
        let acc = body.acceleration_mps2;
        RadioSample {
            time_s: t,
            body,
            specific_force_mps2: [acc[0], acc[1], acc[2] + g],
        }
    }
}
