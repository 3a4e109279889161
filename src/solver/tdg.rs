//! The time-discontinuous Galerkin slab: weak form, Newton iteration, step control.
//!
//! # The weak form
//! On a slab [t̄, t̄ + Δt] each coordinate is q_a(τ) = Σ_{i=0..p} Q_{a,i} τ^i/i! (the paper's
//! Taylor basis, eq. 11, τ = t − t̄) and the test functions span the same space. For a test
//! function φ the slab residual is
//!
//! ```text
//! R(φ) = ∫ φ r(t, q, q̇, q̈) dt + φ(0)·M̄(q̇(t̄⁺) − v̄) − φ̇(0)·M̄(q(t̄⁺) − q̄)
//!        + φ(0)·(C̄ − Ṁ̄)(q(t̄⁺) − q̄)
//! ```
//!
//! with M̄ = ∂r/∂q̈, C̄ = ∂r/∂q̇ and Ṁ̄ = dM/dt at the known start state (q̄, v̄, ā). Integrating
//! the inertia term by parts twice (and the damping term once) shows that every trace at t̄⁺
//! cancels, leaving −φ(0)M̄v̄ + φ̇(0)M̄q̄ − φ(0)(C̄ − Ṁ̄)q̄: the slab sees the past only through the
//! known start state (upwind in time). These are the paper's jump terms of eq. 13 with both
//! signs flipped (read literally, eq. 13 pushes a free particle the wrong way). The last term
//! is needed where forces depend on velocity or the mass changes: without it the nodal order
//! drops from 2p to p. No Δt⁻¹ penalty on the displacement jump is used (eq. 14 has one; it
//! lowers the order and, with the printed sign, destabilises p ≥ 2); it is kept as an option
//! only to measure that (`jump_penalty`).
//!
//! # Implementation
//! Internally the unknowns are the scaled coefficients Q̃_{a,i} = Q_{a,i}·Δt^i/i!, so that
//! q_a = Σ Q̃_{a,i} s^i with s = τ/Δt ∈ [0, 1]: the same polynomial space and the same discrete
//! solution (a diagonal rescaling of unknowns and test functions), but every unknown has the
//! unit of its coordinate, which keeps the Newton tolerance and the pivoting meaningful. The
//! slab residual is divided by Δt so that it has the unit of r (a force for the flight).
//! Unknowns are ordered coordinate-major, coefficient-minor, so the slab matrix inherits the
//! system's band: half width (w + 1)(p + 1) − 1.

use super::band::{BandLu, BandMatrix};
use super::quadrature::gauss_legendre;
use super::system::{Kinematics, Linearization, SecondOrderSystem, SystemError};

/// Jacobian builds allowed in one slab attempt before a slow iteration rejects the slab.
const MAX_BUILDS_PER_ATTEMPT: usize = 4;

/// Iterations that the matrix in use may still need, estimated from its observed contraction,
/// before it is rebuilt at the current iterate. A build costs about five iterations (the
/// Gauss points' linearisations, the slab matrix and its factorisation), and a fresh matrix
/// then converges in one or two. Over four seeds of the every-model flight, with the growth
/// hold below, this took 14 % fewer iterations, 6 % fewer builds and a twelfth of the rejected
/// slabs of the old rule, a forced rebuild after three stale iterations (README, Performance).
const STALE_ITERATIONS_BEFORE_REBUILD: f64 = 4.0;

/// Accepted slabs after a rejection before the slab length may grow again.
const CALM_STEPS_BEFORE_GROWTH: u32 = 4;

/// Most doublings of [`CALM_STEPS_BEFORE_GROWTH`] after grown slabs failed: 4 · 2⁵ = 128 slabs.
const MAX_GROWTH_BACKOFF: u32 = 5;

/// Slabs over which an observed Newton contraction rate may stand in for the first
/// iteration's (see `TdgSolver::attempt`).
const RATE_REUSE_SLABS: u32 = 16;

/// Options of the slab solver.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TdgOptions {
    /// Nominal slab length in seconds (default: `0.1`).
    pub dt_s: f64,
    /// Polynomial degree p in time, 1..=4 (default: `2`).
    pub degree: usize,
    /// Gauss points per slab; 0 means p + 1, exact for the linear terms and enough for order
    /// 2p at the nodes (default: `0`).
    pub gauss_points: usize,
    /// Absolute Newton tolerance on the update of each scaled coefficient, in the unit of the
    /// coordinate (default: `1e-10`).
    pub newton_atol: f64,
    /// Relative Newton tolerance, against |q̄| of the coordinate (default: `1e-13`).
    pub newton_rtol: f64,
    /// Newton iterations per slab attempt before the slab is rejected (default: `12`).
    pub max_newton_iterations: usize,
    /// Smallest slab length in seconds before the solver gives up (default: `1e-5`).
    pub min_dt_s: f64,
    /// Factor by which the slab grows back towards `dt_s` after a success (default: `2.0`).
    pub growth_factor: f64,
    /// Factor by which a rejected slab shrinks (default: `0.5`).
    pub shrink_factor: f64,
    /// Keep the factored slab Jacobian across iterations and slabs, rebuilding it only when
    /// the iteration contracts slowly (default: `true`).
    pub reuse_jacobian: bool,
    /// Contraction rate of the simplified Newton iteration above which the Jacobian is
    /// rebuilt (default: `0.3`).
    pub rebuild_rate: f64,
    /// Include the jump term φ(0)(C̄ − Ṁ̄)\[\[q\]\] (default: `true`). Switching it off exists only
    /// to show that the order then falls from 2p to p.
    pub velocity_jump_term: bool,
    /// Coefficient β of an extra φ(0)·β·M̄\[\[q\]\]/Δt penalty like eq. 14's (default: `0.0`).
    /// Nonzero values exist only to measure the harm they do.
    pub jump_penalty: f64,
}

impl Default for TdgOptions {
    fn default() -> Self {
        Self {
            dt_s: 0.1,
            degree: 2,
            gauss_points: 0,
            newton_atol: 1e-10,
            newton_rtol: 1e-13,
            max_newton_iterations: 12,
            min_dt_s: 1e-5,
            growth_factor: 2.0,
            shrink_factor: 0.5,
            reuse_jacobian: true,
            rebuild_rate: 0.3,
            velocity_jump_term: true,
            jump_penalty: 0.0,
        }
    }
}

impl TdgOptions {
    /// Gauss points per slab in use: `gauss_points`, or p + 1 where it is 0 (auto).
    pub fn gauss_point_count(&self) -> usize {
        if self.gauss_points == 0 {
            self.degree + 1
        } else {
            self.gauss_points
        }
    }

    /// Checks ranges; the error names the field and the value.
    // `!(x > 0.0)` on purpose: it also rejects NaN.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), SolverError> {
        let bad = |field: &'static str, value: f64, need: &'static str| {
            Err(SolverError::InvalidOption {
                field,
                value,
                requirement: need,
            })
        };
        if !(self.dt_s > 0.0 && self.dt_s.is_finite()) {
            return bad("dt_s", self.dt_s, "finite and > 0");
        }
        if !(1..=4).contains(&self.degree) {
            return bad("degree", self.degree as f64, "1..=4");
        }
        if self.gauss_points != 0 && self.gauss_points < self.degree + 1 {
            return bad(
                "gauss_points",
                self.gauss_points as f64,
                "0 (auto) or >= degree + 1",
            );
        }
        if !(self.newton_atol > 0.0) {
            return bad("newton_atol", self.newton_atol, "> 0");
        }
        if !(self.newton_rtol >= 0.0) {
            return bad("newton_rtol", self.newton_rtol, ">= 0");
        }
        if self.max_newton_iterations == 0 {
            return bad("max_newton_iterations", 0.0, ">= 1");
        }
        if !(self.min_dt_s > 0.0 && self.min_dt_s <= self.dt_s) {
            return bad("min_dt_s", self.min_dt_s, "> 0 and <= dt_s");
        }
        if !(self.growth_factor >= 1.0) {
            return bad("growth_factor", self.growth_factor, ">= 1");
        }
        if !(self.shrink_factor > 0.0 && self.shrink_factor < 1.0) {
            return bad("shrink_factor", self.shrink_factor, "in (0, 1)");
        }
        if !(self.rebuild_rate > 0.0 && self.rebuild_rate < 1.0) {
            return bad("rebuild_rate", self.rebuild_rate, "in (0, 1)");
        }
        Ok(())
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// An option is out of range.
    #[error("solver option {field} = {value}: must be {requirement}")]
    InvalidOption {
        /// The option's field name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        requirement: &'static str,
    },
    /// The initial state has the wrong length or is not finite.
    #[error("initial state: {reason}")]
    InitialState {
        /// What is wrong.
        reason: String,
    },
    /// Slabs kept failing until their length fell below the minimum.
    #[error(
        "slab {slab} at t = {time_s} s failed with dt = {dt_s} s < min: {cause}; \
         slab residual {residual_norm:.3e} largest at {worst_coordinate}"
    )]
    StepTooSmall {
        /// Start time of the failing slab.
        time_s: f64,
        /// Index of the slab (number of slabs accepted before it).
        slab: u64,
        /// The last slab length tried.
        dt_s: f64,
        /// Largest |slab residual| of the last attempt (unit of r).
        residual_norm: f64,
        /// Name of the coordinate with the largest residual.
        worst_coordinate: String,
        /// Why the last attempt failed.
        cause: String,
    },
}

/// Counters of the work done, for tests and benches.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Accepted slabs.
    pub steps: u64,
    /// Newton iterations over all attempts.
    pub newton_iterations: u64,
    /// Slab Jacobians built and factored.
    pub jacobian_evaluations: u64,
    /// Slab attempts rejected (Newton failure or non-finite state).
    pub rejected_slabs: u64,
    /// Evaluations of the system at single instants (residual or linearisation).
    pub system_evaluations: u64,
}

/// The accepted solution on one slab: q(t) = Σ Q̃_{a,i} ((t − t̄)/Δt)^i.
#[derive(Debug, Clone, PartialEq)]
pub struct SlabPolynomial {
    t0: f64,
    dt: f64,
    n: usize,
    np1: usize,
    coef: Vec<f64>,
}

impl SlabPolynomial {
    /// Start time t̄ of the slab (s).
    pub fn start_time(&self) -> f64 {
        self.t0
    }
    /// Slab length Δt (s).
    pub fn duration(&self) -> f64 {
        self.dt
    }
    /// End time t̄ + Δt (s).
    pub fn end_time(&self) -> f64 {
        self.t0 + self.dt
    }
    /// Polynomial degree p.
    pub fn degree(&self) -> usize {
        self.np1 - 1
    }
    /// Number of coordinates.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Position, velocity and acceleration of coordinate `a` at time `t` (any t; the
    /// polynomial is meant for t̄ ≤ t ≤ t̄ + Δt).
    pub fn coordinate(&self, a: usize, t: f64) -> [f64; 3] {
        let s = (t - self.t0) / self.dt;
        let c = &self.coef[a * self.np1..(a + 1) * self.np1];
        let (mut q, mut v, mut acc) = (0.0, 0.0, 0.0);
        for i in (0..self.np1).rev() {
            q = q * s + c[i];
            if i >= 1 {
                v = v * s + i as f64 * c[i];
            }
            if i >= 2 {
                acc = acc * s + (i * (i - 1)) as f64 * c[i];
            }
        }
        [q, v / self.dt, acc / (self.dt * self.dt)]
    }

    /// All coordinates at time `t`, written into `q`, `v`, `a`.
    pub fn evaluate(&self, t: f64, q: &mut [f64], v: &mut [f64], a: &mut [f64]) {
        for k in 0..self.n {
            let [x, y, z] = self.coordinate(k, t);
            q[k] = x;
            v[k] = y;
            a[k] = z;
        }
    }

    /// The paper's Taylor coefficient Q_{a,i} = d^i q_a/dt^i at t̄.
    pub fn taylor_coefficient(&self, a: usize, i: usize) -> f64 {
        let fact: f64 = (1..=i).map(|k| k as f64).product();
        self.coef[a * self.np1 + i] * fact / self.dt.powi(i as i32)
    }
}

/// Why one slab attempt failed (internal; becomes part of [`SolverError::StepTooSmall`]).
#[derive(Debug, Clone)]
struct SlabFailure {
    cause: String,
}

/// Basis values ψ_i = s^i and their first and second derivatives with respect to t.
fn basis(np1: usize, s: f64, dt: f64) -> [[f64; 5]; 3] {
    let mut psi = [0.0; 5];
    let mut dpsi = [0.0; 5];
    let mut ddpsi = [0.0; 5];
    for i in 0..np1 {
        psi[i] = s.powi(i as i32);
        if i >= 1 {
            dpsi[i] = i as f64 * s.powi(i as i32 - 1) / dt;
        }
        if i >= 2 {
            ddpsi[i] = (i * (i - 1)) as f64 * s.powi(i as i32 - 2) / (dt * dt);
        }
    }
    [psi, dpsi, ddpsi]
}

/// The TDG time stepper for a [`SecondOrderSystem`].
#[derive(Debug, Clone)]
pub struct TdgSolver {
    opts: TdgOptions,
    n: usize,
    w: usize,
    np1: usize,
    t: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    dt: f64,
    stats: SolverStats,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    // Start-state derivatives, valid for the current start state.
    start_m: BandMatrix,
    start_cm: BandMatrix,
    start_valid: bool,
    /// Whether the system evaluates the jump products C̄·d + M̄·d itself
    /// ([`SecondOrderSystem::directional_derivatives`]); unknown until the first slab. With
    /// them the start matrices serve only the iteration matrix and are refreshed with it.
    products: Option<bool>,
    zeros: Vec<f64>,
    tmp1: Vec<f64>,
    // Workspace.
    coef: Vec<f64>,
    res: Vec<f64>,
    delta: Vec<f64>,
    jac: BandMatrix,
    lu: BandLu,
    lu_dt: f64,
    lu_valid: bool,
    lin: Linearization,
    /// The per-Gauss-point linearisations behind the current slab Jacobian: with them a slab
    /// of another length gets its iteration matrix without evaluating the system again.
    glin: Vec<Linearization>,
    glin_valid: bool,
    mdot: BandMatrix,
    qg: Vec<f64>,
    vg: Vec<f64>,
    ag: Vec<f64>,
    rg: Vec<f64>,
    d0: Vec<f64>,
    d1: Vec<f64>,
    tmp: Vec<f64>,
    poly: Option<SlabPolynomial>,
    /// Slabs accepted since the last rejection (the step grows only after a few).
    calm_steps: u32,
    /// Doublings of the calm slabs needed before growth: one more each time a grown length
    /// fails before it held for that long, one less each time it holds.
    growth_backoff: u32,
    /// Accepted slabs since the last growth, until the grown length has held.
    since_growth: Option<u32>,
    /// Contraction rate last observed with the kept Jacobian (NaN: none since it was built),
    /// and the slabs accepted since.
    last_rate: f64,
    rate_age: u32,
}

impl TdgSolver {
    /// A solver starting at `t0_s` from positions `q0` and velocities `v0`; the start
    /// acceleration is solved from the system (r affine in q̈ is assumed; two passes).
    pub fn new<S: SecondOrderSystem>(
        system: &S,
        t0_s: f64,
        q0: &[f64],
        v0: &[f64],
        options: TdgOptions,
    ) -> Result<Self, SolverError> {
        options.validate()?;
        let n = system.dim();
        if q0.len() != n || v0.len() != n {
            return Err(SolverError::InitialState {
                reason: format!(
                    "expected {n} coordinates, got q {} and v {}",
                    q0.len(),
                    v0.len()
                ),
            });
        }
        if let Some(k) = (0..n).find(|&k| !q0[k].is_finite() || !v0[k].is_finite()) {
            return Err(SolverError::InitialState {
                reason: format!("{} is not finite", system.coordinate_name(k)),
            });
        }
        let w = system.coupling_width().min(n.saturating_sub(1));
        let np1 = options.degree + 1;
        let ng = options.gauss_point_count();
        let (nodes, weights) = gauss_legendre(ng);
        let big_n = n * np1;
        let hw = ((w + 1) * np1 - 1).min(big_n.saturating_sub(1));
        let mut solver = Self {
            n,
            w,
            np1,
            t: t0_s,
            q: q0.to_vec(),
            v: v0.to_vec(),
            a: vec![0.0; n],
            dt: options.dt_s,
            stats: SolverStats::default(),
            nodes,
            weights,
            start_m: BandMatrix::zeros(n, w),
            start_cm: BandMatrix::zeros(n, w),
            start_valid: false,
            products: None,
            zeros: vec![0.0; n],
            tmp1: vec![0.0; n],
            coef: vec![0.0; big_n],
            res: vec![0.0; big_n],
            delta: vec![0.0; big_n],
            jac: BandMatrix::zeros(big_n, hw),
            lu: BandLu::new(big_n, hw),
            lu_dt: 0.0,
            lu_valid: false,
            lin: Linearization::zeros(n, w),
            glin: (0..ng).map(|_| Linearization::zeros(n, w)).collect(),
            glin_valid: false,
            mdot: BandMatrix::zeros(n, w),
            qg: vec![0.0; n],
            vg: vec![0.0; n],
            ag: vec![0.0; n],
            rg: vec![0.0; n],
            d0: vec![0.0; n],
            d1: vec![0.0; n],
            tmp: vec![0.0; n],
            poly: None,
            growth_backoff: 0,
            since_growth: None,
            calm_steps: u32::MAX,
            last_rate: f64::NAN,
            rate_age: u32::MAX,
            opts: options,
        };
        solver.initial_acceleration(system)?;
        Ok(solver)
    }

    fn initial_acceleration<S: SecondOrderSystem>(&mut self, sys: &S) -> Result<(), SolverError> {
        let mut mlu = BandLu::new(self.n, self.w);
        for _ in 0..2 {
            self.lin.clear();
            let x = Kinematics {
                q: &self.q,
                v: &self.v,
                a: &self.a,
            };
            sys.linearize(self.t, x, &mut self.rg, &mut self.lin)
                .map_err(|e| SolverError::InitialState {
                    reason: e.to_string(),
                })?;
            self.stats.system_evaluations += 1;
            mlu.factor(&self.lin.m)
                .map_err(|e| SolverError::InitialState {
                    reason: format!("mass matrix: {e}"),
                })?;
            let mut da: Vec<f64> = self.rg.iter().map(|r| -r).collect();
            mlu.solve(&mut da);
            for (a, d) in self.a.iter_mut().zip(&da) {
                *a += d;
            }
        }
        if let Some(k) = (0..self.n).find(|&k| !self.a[k].is_finite()) {
            return Err(SolverError::InitialState {
                reason: format!(
                    "initial acceleration of {} is not finite",
                    sys.coordinate_name(k)
                ),
            });
        }
        Ok(())
    }

    /// Current time (end of the last accepted slab), s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Coordinates at [`TdgSolver::time`].
    pub fn positions(&self) -> &[f64] {
        &self.q
    }
    /// Velocities at [`TdgSolver::time`].
    pub fn velocities(&self) -> &[f64] {
        &self.v
    }
    /// Accelerations at [`TdgSolver::time`] (end of the last slab's polynomial).
    pub fn accelerations(&self) -> &[f64] {
        &self.a
    }
    /// The last accepted slab's solution, if any slab has been taken.
    pub fn last_slab(&self) -> Option<&SlabPolynomial> {
        self.poly.as_ref()
    }
    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }
    /// The options in use.
    pub fn options(&self) -> &TdgOptions {
        &self.opts
    }
    /// The slab length the next step will try (s).
    pub fn current_dt(&self) -> f64 {
        self.dt
    }

    /// Changes the nominal slab length from now on (an ensemble member flying a smoother
    /// flight than the one it was copied from). A current slab longer than the new nominal one
    /// is shortened; a shorter one grows towards it as after a rejection.
    pub fn set_nominal_dt(&mut self, dt_s: f64) -> Result<(), SolverError> {
        let opts = TdgOptions {
            dt_s,
            ..self.opts.clone()
        };
        opts.validate()?;
        self.opts = opts;
        self.dt = self.dt.min(dt_s);
        Ok(())
    }

    /// Forgets the factored Jacobian, e.g. after the system changed abruptly.
    pub fn invalidate_jacobian(&mut self) {
        self.lu_valid = false;
        self.glin_valid = false;
        self.start_valid = false;
    }

    /// Replaces the state at the current time, for a system that changed there abruptly (a
    /// body brought to rest by an event): positions and velocities as given, the
    /// acceleration solved again from the system. The last slab stays, for sampling up to its
    /// end; the next slab starts from the new state.
    pub fn set_state<S: SecondOrderSystem>(
        &mut self,
        sys: &S,
        q: &[f64],
        v: &[f64],
    ) -> Result<(), SolverError> {
        if q.len() != self.n || v.len() != self.n {
            return Err(SolverError::InitialState {
                reason: format!(
                    "expected {} coordinates, got q {} and v {}",
                    self.n,
                    q.len(),
                    v.len()
                ),
            });
        }
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.invalidate_jacobian();
        self.initial_acceleration(sys)?;
        let checked = if self.products == Some(true) {
            self.start_state(sys)
        } else {
            self.start_derivatives(sys)
        };
        checked.map_err(|e| SolverError::InitialState {
            reason: e.to_string(),
        })
    }

    /// Advances by one slab of (at most) the current length.
    pub fn step<S: SecondOrderSystem>(&mut self, sys: &S) -> Result<f64, SolverError> {
        self.step_until(sys, f64::INFINITY)
    }

    /// Advances by one slab, shortened if needed so that it does not pass `t_stop`. Returns
    /// the length of the accepted slab.
    pub fn step_until<S: SecondOrderSystem>(
        &mut self,
        sys: &S,
        t_stop: f64,
    ) -> Result<f64, SolverError> {
        if !self.start_valid && self.products != Some(true) {
            self.start_derivatives(sys)
                .map_err(|e| self.too_small(sys, e.to_string()))?;
        }
        loop {
            let remaining = t_stop - self.t;
            let dt = if remaining < self.dt * (1.0 + 1e-9) {
                remaining
            } else {
                self.dt
            };
            match self.attempt(sys, dt) {
                Ok(()) => {
                    self.accept(dt);
                    sys.project_state(self.t, &mut self.q, &mut self.v);
                    self.calm_steps = self.calm_steps.saturating_add(1);
                    // Growing right after a rejection mostly fails again (a jerking string):
                    // hold the length for a few slabs first, and for longer each time a grown
                    // length failed soon (a descent whose string jerks for minutes wants short
                    // slabs throughout: every failed growth costs a dozen iterations and
                    // several builds).
                    let calm_needed = CALM_STEPS_BEFORE_GROWTH << self.growth_backoff;
                    if let Some(n) = &mut self.since_growth {
                        *n += 1;
                        if *n >= calm_needed {
                            self.since_growth = None;
                            self.growth_backoff = self.growth_backoff.saturating_sub(1);
                        }
                    }
                    if dt >= self.dt * (1.0 - 1e-9)
                        && self.dt < self.opts.dt_s
                        && self.calm_steps >= calm_needed
                    {
                        self.dt = (self.dt * self.opts.growth_factor).min(self.opts.dt_s);
                        self.since_growth = Some(0);
                    }
                    // The new start state: with the system's own jump products only checked
                    // (its matrices wait for the next Jacobian), otherwise linearised.
                    self.start_valid = false;
                    let checked = if self.products == Some(true) {
                        self.start_state(sys)
                    } else {
                        self.start_derivatives(sys)
                    };
                    if let Err(e) = checked {
                        // The accepted state cannot be linearised: report it now rather than
                        // at the next step.
                        return Err(self.too_small(sys, e.to_string()));
                    }
                    return Ok(dt);
                }
                Err(f) => {
                    self.stats.rejected_slabs += 1;
                    self.calm_steps = 0;
                    if self.since_growth.take().is_some() {
                        self.growth_backoff = (self.growth_backoff + 1).min(MAX_GROWTH_BACKOFF);
                    }
                    // The linearisations of a failed attempt may come from a wild iterate.
                    self.glin_valid = false;
                    self.lu_valid = false;
                    let next = dt.min(self.dt) * self.opts.shrink_factor;
                    if next < self.opts.min_dt_s {
                        self.dt = next;
                        return Err(self.too_small(sys, f.cause));
                    }
                    self.dt = next;
                }
            }
        }
    }

    fn too_small<S: SecondOrderSystem>(&self, sys: &S, cause: String) -> SolverError {
        let mut worst = (0usize, 0.0f64);
        for a in 0..self.n {
            for i in 0..self.np1 {
                let r = self.res[a * self.np1 + i].abs();
                if r > worst.1 || r.is_nan() {
                    worst = (a, r);
                }
            }
        }
        SolverError::StepTooSmall {
            time_s: self.t,
            slab: self.stats.steps,
            dt_s: self.dt,
            residual_norm: worst.1,
            worst_coordinate: sys.coordinate_name(worst.0),
            cause,
        }
    }

    fn start_derivatives<S: SecondOrderSystem>(&mut self, sys: &S) -> Result<(), SystemError> {
        self.lin.clear();
        let x = Kinematics {
            q: &self.q,
            v: &self.v,
            a: &self.a,
        };
        sys.linearize(self.t, x, &mut self.rg, &mut self.lin)?;
        self.stats.system_evaluations += 1;
        std::mem::swap(&mut self.start_m, &mut self.lin.m);
        std::mem::swap(&mut self.start_cm, &mut self.lin.c);
        self.mass_rate(sys);
        if self.opts.velocity_jump_term {
            let (w, n) = (self.w, self.n);
            for i in 0..n {
                for j in i.saturating_sub(w)..=(i + w).min(n - 1) {
                    let v = self.mdot.get_in_band(i, j);
                    if v != 0.0 {
                        self.start_cm.add_in_band(i, j, -v);
                    }
                }
            }
        } else {
            self.start_cm.clear();
        }
        self.start_valid = true;
        if self.products.is_none() {
            let [o0, o1] = [&mut self.tmp, &mut self.tmp1];
            let x = Kinematics {
                q: &self.q,
                v: &self.v,
                a: &self.a,
            };
            let z = &self.zeros;
            self.products =
                Some(sys.directional_derivatives(self.t, x, [z, z], [z, z], [o0, o1])?);
        }
        Ok(())
    }

    /// Ṁ at the start state into `mdot` (zero without the velocity jump term).
    fn mass_rate<S: SecondOrderSystem>(&mut self, sys: &S) {
        self.mdot.clear();
        if self.opts.velocity_jump_term {
            let x = Kinematics {
                q: &self.q,
                v: &self.v,
                a: &self.a,
            };
            sys.mass_rate(self.t, x, &mut self.mdot);
        }
    }

    /// The start state of a slab whose jump products the system evaluates itself: checked
    /// for finite values, with its Ṁ.
    fn start_state<S: SecondOrderSystem>(&mut self, sys: &S) -> Result<(), SystemError> {
        self.check_start_state(sys)?;
        self.mass_rate(sys);
        Ok(())
    }

    /// What the start linearisation would catch when it is skipped: a non-finite state.
    fn check_start_state<S: SecondOrderSystem>(&self, sys: &S) -> Result<(), SystemError> {
        for (what, x) in [
            ("position", &self.q),
            ("velocity", &self.v),
            ("acceleration", &self.a),
        ] {
            SystemError::check_finite(what, x, self.t, |i| sys.coordinate_name(i))?;
        }
        Ok(())
    }

    /// Predictor: the previous slab's polynomial continued to the new slab (exact
    /// re-expansion), or the Taylor start (q̄, v̄, ā) before the first slab.
    fn predict(&mut self, dt: f64) {
        let np1 = self.np1;
        match &self.poly {
            Some(p) => {
                // Old q(s_old) = Σ c_k s_old^k with s_old = 1 + ρ s, ρ = dt/dt_old.
                let rho = dt / p.dt;
                for a in 0..self.n {
                    let c = &p.coef[a * np1..(a + 1) * np1];
                    let out = &mut self.coef[a * np1..(a + 1) * np1];
                    out.fill(0.0);
                    for (k, ck) in c.iter().enumerate() {
                        let mut binom = 1.0;
                        for (j, o) in out.iter_mut().enumerate().take(k + 1) {
                            *o += ck * binom * rho.powi(j as i32);
                            binom = binom * (k - j) as f64 / (j + 1) as f64;
                        }
                    }
                    // Start on the start state itself, which the projection may have moved
                    // off the old polynomial's end: the first iterate then has no jump.
                    out[0] = self.q[a];
                    if (out[1] / dt - self.v[a]).abs() > 4.0 * f64::EPSILON * self.v[a].abs() {
                        out[1] = self.v[a] * dt;
                    }
                }
            }
            None => {
                for a in 0..self.n {
                    let out = &mut self.coef[a * np1..(a + 1) * np1];
                    out.fill(0.0);
                    out[0] = self.q[a];
                    out[1] = self.v[a] * dt;
                    if np1 > 2 {
                        out[2] = 0.5 * self.a[a] * dt * dt;
                    }
                }
            }
        }
    }

    /// Values of q, q̇, q̈ at scaled time s from the current coefficients.
    fn kinematics_at(&mut self, s: f64, dt: f64) {
        let np1 = self.np1;
        for a in 0..self.n {
            let c = &self.coef[a * np1..(a + 1) * np1];
            let (mut q, mut v, mut acc) = (0.0, 0.0, 0.0);
            for i in (0..np1).rev() {
                q = q * s + c[i];
                if i >= 1 {
                    v = v * s + i as f64 * c[i];
                }
                if i >= 2 {
                    acc = acc * s + (i * (i - 1)) as f64 * c[i];
                }
            }
            self.qg[a] = q;
            self.vg[a] = v / dt;
            self.ag[a] = acc / (dt * dt);
        }
    }

    /// Slab residual into `self.res`; with `jacobian` also the slab matrix into `self.jac`.
    fn assemble<S: SecondOrderSystem>(
        &mut self,
        sys: &S,
        dt: f64,
        jacobian: bool,
    ) -> Result<(), SystemError> {
        let (n, np1) = (self.n, self.np1);
        self.res.fill(0.0);
        for g in 0..self.nodes.len() {
            let (s, wg) = (self.nodes[g], self.weights[g]);
            self.kinematics_at(s, dt);
            let x = Kinematics {
                q: &self.qg,
                v: &self.vg,
                a: &self.ag,
            };
            let tg = self.t + s * dt;
            if jacobian {
                self.glin[g].clear();
                sys.linearize(tg, x, &mut self.rg, &mut self.glin[g])?;
            } else {
                sys.residual(tg, x, &mut self.rg)?;
            }
            self.stats.system_evaluations += 1;
            SystemError::check_finite("residual", &self.rg, tg, |i| sys.coordinate_name(i))?;
            let [psi, _, _] = basis(np1, s, dt);
            for a in 0..n {
                let r = self.rg[a];
                for (ri, p) in self.res[a * np1..(a + 1) * np1].iter_mut().zip(&psi) {
                    *ri += wg * p * r;
                }
            }
        }
        // Jump terms at t̄⁺: d0 = q(t̄⁺) − q̄, d1 = q̇(t̄⁺) − v̄.
        for a in 0..n {
            self.d0[a] = self.coef[a * np1] - self.q[a];
            self.d1[a] = self.coef[a * np1 + 1] / dt - self.v[a];
        }
        let (idt, idt2) = (1.0 / dt, 1.0 / (dt * dt));
        let beta = self.opts.jump_penalty;
        // The predictor starts on the (projected) start state, so the first iterate's jumps
        // are round-off: their products are too, and the dual pass is skipped.
        let round_off = (0..n).all(|a| {
            self.d0[a].abs() <= 4.0 * f64::EPSILON * self.q[a].abs()
                && self.d1[a].abs() <= 4.0 * f64::EPSILON * self.v[a].abs()
        });
        if self.products == Some(true) && round_off {
            // Nothing to add.
        } else if self.products == Some(true) {
            // tmp = C̄·d0 + M̄·d1 (C̄ only with the velocity jump term), tmp1 = M̄·d0.
            let x = Kinematics {
                q: &self.q,
                v: &self.v,
                a: &self.a,
            };
            let dv0 = if self.opts.velocity_jump_term {
                &self.d0
            } else {
                &self.zeros
            };
            sys.directional_derivatives(
                self.t,
                x,
                [dv0, &self.zeros],
                [&self.d1, &self.d0],
                [&mut self.tmp, &mut self.tmp1],
            )?;
            self.stats.system_evaluations += 1;
            self.mdot.mul_vec(&self.d0, &mut self.rg);
            for a in 0..n {
                self.res[a * np1] += (self.tmp[a] - self.rg[a]) * idt + beta * self.tmp1[a] * idt2;
                self.res[a * np1 + 1] -= self.tmp1[a] * idt2;
            }
        } else {
            self.start_m.mul_vec(&self.d1, &mut self.tmp);
            for a in 0..n {
                self.res[a * np1] += self.tmp[a] * idt;
            }
            self.start_m.mul_vec(&self.d0, &mut self.tmp);
            for a in 0..n {
                self.res[a * np1 + 1] -= self.tmp[a] * idt2;
                self.res[a * np1] += beta * self.tmp[a] * idt2;
            }
            self.start_cm.mul_vec(&self.d0, &mut self.tmp);
            for a in 0..n {
                self.res[a * np1] += self.tmp[a] * idt;
            }
        }
        if jacobian {
            self.glin_valid = true;
            self.combine_jacobian(dt);
        }
        Ok(())
    }

    /// The slab matrix for length `dt` from the stored per-Gauss-point linearisations and the
    /// start-state matrices.
    fn combine_jacobian(&mut self, dt: f64) {
        let (n, np1, w) = (self.n, self.np1, self.w);
        self.jac.clear();
        // Per Gauss point: the weighted test values w_g·ψ_i and the trial derivatives.
        let tables: Vec<[[f64; 5]; 4]> = self
            .nodes
            .iter()
            .zip(&self.weights)
            .map(|(&s, &wg)| {
                let [psi, dpsi, ddpsi] = basis(np1, s, dt);
                [psi.map(|p| p * wg), psi, dpsi, ddpsi]
            })
            .collect();
        for a in 0..n {
            for b in a.saturating_sub(w)..=(a + w).min(n - 1) {
                let mut block = [[0.0; 5]; 5];
                let mut any = false;
                for (g, [wpsi, psi, dpsi, ddpsi]) in tables.iter().enumerate() {
                    let lin = &self.glin[g];
                    let k = lin.k.get_in_band(a, b);
                    let c = lin.c.get_in_band(a, b);
                    let m = lin.m.get_in_band(a, b);
                    if k == 0.0 && c == 0.0 && m == 0.0 {
                        continue;
                    }
                    any = true;
                    for j in 0..np1 {
                        let dj = k * psi[j] + c * dpsi[j] + m * ddpsi[j];
                        for i in 0..np1 {
                            block[i][j] += wpsi[i] * dj;
                        }
                    }
                }
                if any {
                    for (i, row) in block.iter().enumerate().take(np1) {
                        for (j, v) in row.iter().enumerate().take(np1) {
                            self.jac.add_in_band(a * np1 + i, b * np1 + j, *v);
                        }
                    }
                }
            }
        }
        let (idt, idt2) = (1.0 / dt, 1.0 / (dt * dt));
        let beta = self.opts.jump_penalty;
        for a in 0..n {
            for b in a.saturating_sub(w)..=(a + w).min(n - 1) {
                let m = self.start_m.get(a, b);
                let cm = self.start_cm.get(a, b);
                if m != 0.0 {
                    self.jac.add(a * np1, b * np1 + 1, m * idt2);
                    self.jac.add(a * np1 + 1, b * np1, -m * idt2);
                    if beta != 0.0 {
                        self.jac.add(a * np1, b * np1, beta * m * idt2);
                    }
                }
                if cm != 0.0 {
                    self.jac.add(a * np1, b * np1, cm * idt);
                }
            }
        }
    }

    /// Rebuilds the iteration matrix for a new slab length from the kept linearisations
    /// (evaluated on an earlier slab: an approximate matrix, like any kept Jacobian).
    fn refactor_for_dt(&mut self, dt: f64) -> Result<(), SlabFailure> {
        self.combine_jacobian(dt);
        self.lu.factor(&self.jac).map_err(|e| SlabFailure {
            cause: e.to_string(),
        })?;
        self.lu_dt = dt;
        self.lu_valid = true;
        self.last_rate = f64::NAN;
        Ok(())
    }

    fn build_and_factor<S: SecondOrderSystem>(
        &mut self,
        sys: &S,
        dt: f64,
    ) -> Result<(), SlabFailure> {
        if !self.start_valid {
            // A full rebuild is full Newton: the start matrices of its jump terms too.
            self.start_derivatives(sys).map_err(|e| SlabFailure {
                cause: e.to_string(),
            })?;
        }
        self.assemble(sys, dt, true).map_err(|e| SlabFailure {
            cause: e.to_string(),
        })?;
        self.stats.jacobian_evaluations += 1;
        self.lu.factor(&self.jac).map_err(|e| SlabFailure {
            cause: e.to_string(),
        })?;
        self.lu_dt = dt;
        self.lu_valid = true;
        self.last_rate = f64::NAN;
        Ok(())
    }

    fn attempt<S: SecondOrderSystem>(&mut self, sys: &S, dt: f64) -> Result<(), SlabFailure> {
        self.predict(dt);
        let reuse = self.opts.reuse_jacobian;
        // Iteration at which the Jacobian in use was built in this attempt (none: kept from
        // an earlier slab), and how many builds this attempt has made.
        let mut built_at: Option<usize> = None;
        let mut builds = 0;
        let mut prev_err = f64::INFINITY;
        for it in 0..self.opts.max_newton_iterations {
            self.stats.newton_iterations += 1;
            let need_jac = !reuse || !self.lu_valid || self.lu_dt != dt;
            if need_jac && reuse && self.glin_valid && built_at.is_none() && it == 0 {
                // Only the slab length changed (or the last attempt failed): recombine the
                // kept linearisations; a slow iteration still triggers a full rebuild.
                self.refactor_for_dt(dt)?;
                self.stats.jacobian_evaluations += 1;
                self.assemble(sys, dt, false).map_err(|e| SlabFailure {
                    cause: e.to_string(),
                })?;
            } else if need_jac {
                self.build_and_factor(sys, dt)?;
                built_at = Some(it);
                builds += 1;
            } else {
                self.assemble(sys, dt, false).map_err(|e| SlabFailure {
                    cause: e.to_string(),
                })?;
            }
            for (d, r) in self.delta.iter_mut().zip(&self.res) {
                *d = -r;
            }
            self.lu.solve(&mut self.delta);
            let mut err: f64 = 0.0;
            let np1 = self.np1;
            for a in 0..self.n {
                // Updates below the round-off of the coefficients themselves count as zero.
                let cmax = self.coef[a * np1..(a + 1) * np1]
                    .iter()
                    .fold(0.0f64, |m, c| m.max(c.abs()));
                let scale = self.opts.newton_atol
                    + self.opts.newton_rtol * self.q[a].abs()
                    + 32.0 * f64::EPSILON * cmax;
                for i in 0..np1 {
                    let d = self.delta[a * np1 + i];
                    self.coef[a * np1 + i] += d;
                    let e = d.abs() / scale;
                    if e > err || e.is_nan() {
                        err = e;
                    }
                }
            }
            if !err.is_finite() {
                return Err(SlabFailure {
                    cause: format!("Newton update not finite at iteration {it}"),
                });
            }
            // Converged when the estimated remaining error θ/(1 − θ)·|δ| is below tolerance
            // (θ the observed contraction): a small update alone can be a slow iteration with
            // a stale Jacobian, not a converged one.
            let rate = if prev_err.is_finite() {
                err / prev_err
            } else {
                f64::NAN
            };
            if rate.is_finite() {
                self.last_rate = rate;
                self.rate_age = 0;
            }
            // After the first update the rate is not observed yet: with the kept Jacobian, the
            // rate seen on a recent slab (at least 0.01) stands in for it, so a slab whose
            // predictor is already within reach converges in one iteration. The estimate is
            // refreshed by a second iteration at least every `RATE_REUSE_SLABS` slabs.
            let theta = if rate.is_finite() {
                rate
            } else if built_at.is_none() && self.rate_age < RATE_REUSE_SLABS {
                self.last_rate.max(0.01)
            } else {
                f64::NAN
            };
            let converged = if theta < 1.0 {
                theta / (1.0 - theta) * err <= 1.0
            } else {
                err <= 1e-2
            };
            if converged {
                return self.check_end_state();
            }
            let stale = built_at != Some(it);
            // The iterations still needed at the observed contraction θ: until
            // θ/(1 − θ)·|δ|·θ^n falls below the tolerance.
            let remaining = if rate > 0.0 && rate < 1.0 {
                (rate / (1.0 - rate) * err).ln() / -rate.ln()
            } else {
                0.0
            };
            // A matrix built in this attempt is rebuilt once more at most for a slow
            // contraction alone: where even fresh matrices contract slowly (a string jerking
            // taut), each rebuild only spends an iteration that cannot converge.
            let slow = remaining > STALE_ITERATIONS_BEFORE_REBUILD && builds < 2;
            if rate > self.opts.rebuild_rate || slow {
                if reuse && stale && builds < MAX_BUILDS_PER_ATTEMPT {
                    // The Jacobian was built at an earlier iterate (or slab) and the iteration
                    // contracts too slowly for what is left: rebuild it at the current iterate.
                    // With a stiff string a matrix built a few millimetres from the solution
                    // already contracts at only 0.1; near a string going slack or taut this is
                    // full Newton, which converges where the simplified iteration stalls and
                    // the slab would be halved.
                    self.lu_valid = false;
                    prev_err = f64::INFINITY;
                    continue;
                }
                if rate >= 1.0 && err < 1e2 {
                    // Stagnation near the tolerance with a fresh Jacobian: round-off level.
                    return self.check_end_state();
                }
                if rate >= 1.0 {
                    return Err(SlabFailure {
                        cause: format!(
                            "Newton diverging (update ratio {rate:.2}) at iteration {it}"
                        ),
                    });
                }
            }
            prev_err = err;
        }
        Err(SlabFailure {
            cause: format!(
                "Newton not converged in {} iterations",
                self.opts.max_newton_iterations
            ),
        })
    }

    fn check_end_state(&mut self) -> Result<(), SlabFailure> {
        for a in 0..self.n {
            let c = &self.coef[a * self.np1..(a + 1) * self.np1];
            if c.iter().any(|x| !x.is_finite()) {
                return Err(SlabFailure {
                    cause: format!("coordinate {a} not finite"),
                });
            }
        }
        Ok(())
    }

    fn accept(&mut self, dt: f64) {
        let np1 = self.np1;
        for a in 0..self.n {
            let c = &self.coef[a * np1..(a + 1) * np1];
            let mut q = 0.0;
            let mut v = 0.0;
            let mut acc = 0.0;
            for (i, ci) in c.iter().enumerate() {
                q += ci;
                v += i as f64 * ci;
                acc += (i * i.saturating_sub(1)) as f64 * ci;
            }
            self.q[a] = q;
            self.v[a] = v / dt;
            self.a[a] = acc / (dt * dt);
        }
        let poly = self.poly.get_or_insert_with(|| SlabPolynomial {
            t0: 0.0,
            dt: 0.0,
            n: self.n,
            np1,
            coef: vec![0.0; self.n * np1],
        });
        poly.t0 = self.t;
        poly.dt = dt;
        poly.coef.copy_from_slice(&self.coef);
        self.t += dt;
        self.stats.steps += 1;
        self.rate_age = self.rate_age.saturating_add(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::analysis::DampedOscillator;
    use std::sync::Mutex;

    /// An oscillator whose slabs fail when longer than `limit_s` until `hard_until_s`, as a
    /// string that jerks for a while fails every slab longer than it can take.
    struct ShortSlabsOnly {
        inner: DampedOscillator,
        limit_s: f64,
        hard_until_s: f64,
        /// End of the last accepted slab (the solver projects every accepted end state).
        slab_start: Mutex<f64>,
    }

    impl ShortSlabsOnly {
        fn check(&self, t: f64) -> Result<(), SystemError> {
            let t0 = *self.slab_start.lock().expect("lock");
            if t < self.hard_until_s && t - t0 > self.limit_s {
                return Err(SystemError::NonFinite {
                    quantity: "tension".into(),
                    value: f64::NAN,
                    time_s: t,
                });
            }
            Ok(())
        }
    }

    impl SecondOrderSystem for ShortSlabsOnly {
        fn dim(&self) -> usize {
            self.inner.dim()
        }
        fn coupling_width(&self) -> usize {
            self.inner.coupling_width()
        }
        fn coordinate_name(&self, i: usize) -> String {
            self.inner.coordinate_name(i)
        }
        fn residual(&self, t: f64, x: Kinematics<'_>, r: &mut [f64]) -> Result<(), SystemError> {
            self.check(t)?;
            self.inner.residual(t, x, r)
        }
        fn linearize(
            &self,
            t: f64,
            x: Kinematics<'_>,
            r: &mut [f64],
            d: &mut Linearization,
        ) -> Result<(), SystemError> {
            self.check(t)?;
            self.inner.linearize(t, x, r, d)
        }
        fn project_state(&self, t: f64, _q: &mut [f64], _v: &mut [f64]) -> bool {
            *self.slab_start.lock().expect("lock") = t;
            false
        }
    }

    #[test]
    fn a_length_that_keeps_failing_is_tried_ever_more_rarely_and_regained_after() {
        let sys = ShortSlabsOnly {
            inner: DampedOscillator {
                omega: 1.0,
                zeta: 0.1,
            },
            limit_s: 0.02,
            hard_until_s: 20.0,
            slab_start: Mutex::new(0.0),
        };
        let opts = TdgOptions::default();
        let mut s = TdgSolver::new(&sys, 0.0, &[1.0], &[0.0], opts.clone()).expect("solver");
        while s.time() < 20.0 {
            s.step(&sys).expect("step");
        }
        let hard = s.stats();
        // 1600 slabs of 0.0125 s: growing back after every 4 calm slabs, as a fixed hold
        // would, fails 400 times; the doubling hold fails 3 times to find the length, 6 times
        // while it doubles to 128 slabs and then once per 128.
        println!(
            "hard 20 s: {} slabs, {} rejected",
            hard.steps, hard.rejected_slabs
        );
        assert!(hard.rejected_slabs <= 25, "{hard:?}");
        assert!(hard.steps >= 1500, "the slabs stay at 0.0125 s: {hard:?}");
        // Once the string is calm, the nominal length comes back within one longest hold.
        while s.time() < 25.0 {
            s.step(&sys).expect("step");
        }
        assert_eq!(s.current_dt(), opts.dt_s, "{:?}", s.stats());
        let (u, _) = sys.inner.exact(1.0, 0.0, s.time());
        assert!(
            (s.positions()[0] - u).abs() < 1e-4,
            "{} vs {u}",
            s.positions()[0]
        );
    }
}
