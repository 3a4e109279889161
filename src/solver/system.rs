//! The model side of the solver: a second-order system evaluated at one instant.

use super::BandMatrix;

/// Generalised coordinates, velocities and accelerations at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<'a> {
    /// Coordinates q.
    pub q: &'a [f64],
    /// Velocities q̇.
    pub v: &'a [f64],
    /// Accelerations q̈.
    pub a: &'a [f64],
}

/// The derivatives of the residual at one instant, each a band matrix of the system's
/// coupling width: `k` = ∂r/∂q, `c` = ∂r/∂q̇, `m` = ∂r/∂q̈.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// ∂r/∂q (stiffness-like).
    pub k: BandMatrix,
    /// ∂r/∂q̇ (damping-like).
    pub c: BandMatrix,
    /// ∂r/∂q̈ (mass-like).
    pub m: BandMatrix,
}

impl Linearization {
    /// Zero derivatives for `n` coordinates with coupling width `w`.
    pub fn zeros(n: usize, w: usize) -> Self {
        Self {
            k: BandMatrix::zeros(n, w),
            c: BandMatrix::zeros(n, w),
            m: BandMatrix::zeros(n, w),
        }
    }

    /// Sets every entry to zero.
    pub fn clear(&mut self) {
        self.k.clear();
        self.c.clear();
        self.m.clear();
    }
}

/// Why a model could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SystemError {
    /// A quantity became NaN or infinite.
    #[error("{quantity} is not finite ({value}) at t = {time_s} s")]
    NonFinite {
        /// What was being computed, naming the body ("ball drag", "string element 3 tension").
        quantity: String,
        /// The offending value.
        value: f64,
        /// Simulation time.
        time_s: f64,
    },
}

impl SystemError {
    /// Ok if every value is finite; otherwise the first bad one, as "`what` of \<name of its
    /// coordinate\>" (`name` gives the coordinate names, e.g. `SecondOrderSystem::coordinate_name`).
    pub fn check_finite(
        what: &str,
        values: &[f64],
        time_s: f64,
        name: impl Fn(usize) -> String,
    ) -> Result<(), SystemError> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(SystemError::NonFinite {
                quantity: format!("{what} of {}", name(i)),
                value: values[i],
                time_s,
            }),
        }
    }
}

/// A system r(t, q, q̇, q̈) = 0 of `dim()` generalised coordinates, typically
/// r = M(q, t) q̈ − F(q, q̇, t).
///
/// Coordinates are ordered so that r_i depends on q_j, q̇_j, q̈_j only for
/// |i − j| ≤ `coupling_width()`: the solver exploits that band (the string's chain).
pub trait SecondOrderSystem {
    /// Number of generalised coordinates.
    fn dim(&self) -> usize;

    /// Largest |i − j| for which r_i depends on coordinate j.
    fn coupling_width(&self) -> usize;

    /// Human-readable name of coordinate `i` ("ball.x3", "string node 7 z", "radio ε4"), used
    /// in error reports so that a failure names the body.
    fn coordinate_name(&self, i: usize) -> String;

    /// Strong-form residual at time `t`, written into `r` (length `dim()`).
    fn residual(&self, t: f64, x: Kinematics<'_>, r: &mut [f64]) -> Result<(), SystemError>;

    /// Residual and its exact derivatives at time `t`. `d` arrives cleared.
    fn linearize(
        &self,
        t: f64,
        x: Kinematics<'_>,
        r: &mut [f64],
        d: &mut Linearization,
    ) -> Result<(), SystemError>;

    /// Directional derivatives of the residual at `x`: for each direction k,
    /// `out[k] = C·dv[k] + M·da[k]` with C = ∂r/∂q̇ and M = ∂r/∂q̈. The solver needs exactly these
    /// products of the start-state matrices with the jumps; a system that can evaluate them
    /// in one pass on dual numbers spares the solver a full linearisation at every slab start
    /// (the matrices are then only evaluated for the iteration matrix). Returns `Ok(false)`
    /// if not provided (the default): the solver then multiplies by the matrices of
    /// [`SecondOrderSystem::linearize`].
    fn directional_derivatives(
        &self,
        _t: f64,
        _x: Kinematics<'_>,
        _dv: [&[f64]; 2],
        _da: [&[f64]; 2],
        _out: [&mut [f64]; 2],
    ) -> Result<bool, SystemError> {
        Ok(false)
    }

    /// d/dt of ∂r/∂q̈ at time `t` (a mass that changes in time, e.g. a string paying out),
    /// added into `mdot` (arrives cleared). Needed for the consistent jump term
    /// w(t̄⁺)·(C − Ṁ)·⟦q⟧. The default is a constant mass matrix.
    fn mass_rate(&self, _t: f64, _x: Kinematics<'_>, _mdot: &mut BandMatrix) {}

    /// Projects an accepted end state onto the system's constraint manifold (e.g. unit Euler
    /// parameters), in place, before it becomes the next slab's start state. Returns whether
    /// anything changed. The default leaves the state alone (the pure TDG scheme).
    fn project_state(&self, _t: f64, _q: &mut [f64], _v: &mut [f64]) -> bool {
        false
    }
}
