//! The ground after the radio's touchdown: the radio lies where it landed, the rest of the
//! train comes down beside it through a one-sided ground contact, and once the train is at
//! rest the flight's physics ends (issue 9, "the whole flight").
//!
//! # Design
//! - **The radio is held** from its touchdown ([`super::Landing`], found as before: the
//!   instant its mass centre reaches [`super::DescentParams::ground_height_m`]). The slab that
//!   crossed the ground is flown again to end at that instant, the radio is set at rest at its
//!   landing position and touchdown orientation, and its seven rows become q̈ = 0, as
//!   `balloon.held_fixed` holds the ball: the ground takes whatever the line still pulls. Its
//!   outputs (telemetry, IMU, truth) are those of a radio lying still, as they were when the
//!   whole train froze at the touchdown.
//! - **Contact** on every other chain point (string nodes, payloads) and on the top body's
//!   mass centre, scaled by the point's lumped mass m so that every point meets the same
//!   ground whatever it weighs. With the penetration δ = h − z below the ground height h:
//!   F_z = m·(ω²·p(δ) − 2ζω·w(δ)·ż), where p is the string's C¹ toe (δ²/(2δ₀) below
//!   δ₀ = [`GROUND_TOE_M`], δ − δ₀/2 above) and w the C¹ smoothstep of δ/δ₀, so force and
//!   stiffness rise from zero at first contact and Newton does not chatter between in and out
//!   of contact (the string's tension toe answers the same problem). ω = 2π/[`GROUND_PERIOD_S`]
//!   and ζ = [`GROUND_DAMPING_RATIO`] (critical: a point that lands does not bounce). Along the
//!   ground, regularised Coulomb friction F_h = −μ·m·ω²·p(δ)·v_h/√(|v_h|² + v_s²) with
//!   v_s = [`FRICTION_SPEED_MPS`], on the spring's part of the normal force alone (never
//!   negative, so friction never pushes); μ is [`GroundParams::friction_coefficient`]. The
//!   ground is flat and level, and the contact does not act before the touchdown, so nothing
//!   before it changes.
//! - **Rest**: the train is at rest when every point still tied to the radio (all of them,
//!   unless the line broke: then those below the break) moves slower than
//!   [`GroundParams::rest_speed_mps`] at the end of every slab for [`REST_HOLD_S`]; then, or
//!   at [`GroundParams::max_settling_s`] after the touchdown whichever comes first, the whole
//!   train is frozen as it lies and steps only advance the time. The radio's transmission
//!   after landing (`downlink.after_landing_s`) counts from the touchdown, not from the rest.
//! - Settled, a point sinks by δ with ω²·p(δ) = g, 5.0 mm ([`resting_penetration_m`]).

use serde::Deserialize;

use super::FlightError;
use crate::physics::Scalar;
use crate::solver::Linearization;
use num_dual::DualSVec64;

/// Natural period of a point on the ground contact, s: short against the train's motion
/// (the parachute's 50 m fall onto the ground takes seconds), long enough that the nominal
/// slabs still see the contact as a smooth force rather than a wall.
pub const GROUND_PERIOD_S: f64 = 0.1;

/// Damping ratio of the contact (critical: no bounce).
pub const GROUND_DAMPING_RATIO: f64 = 1.0;

/// Penetration over which the contact's stiffness rises from zero to its full value, m.
pub const GROUND_TOE_M: f64 = 0.005;

/// Speed below which the friction is viscous rather than Coulomb's, m/s: a point held by
/// friction against a steady pull creeps at about this speed times the pull's share of the
/// friction limit.
pub const FRICTION_SPEED_MPS: f64 = 0.01;

/// How long every point must stay slower than the rest speed, s: one slab's end near a
/// turning point of a bounce is not rest.
pub const REST_HOLD_S: f64 = 1.0;

/// The ground after the touchdown (`flight.descent.ground`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundParams {
    /// Longest the train may take after the radio's touchdown to come to rest, s (default:
    /// `120.0`): then it is frozen as it lies even if something still moves (a canopy dragged
    /// by the wind); `0` freezes it at the touchdown.
    pub max_settling_s: f64,
    /// Speed below which a point counts as at rest, m/s (default: `0.05`).
    pub rest_speed_mps: f64,
    /// Coefficient of friction of the ground, μ (default: `0.6`: fabric and line on grass).
    pub friction_coefficient: f64,
}

impl Default for GroundParams {
    fn default() -> Self {
        Self {
            max_settling_s: 120.0,
            rest_speed_mps: 0.05,
            friction_coefficient: 0.6,
        }
    }
}

impl GroundParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), FlightError> {
        let check = |key: &'static str, value: f64, ok: bool, requirement: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(FlightError::InvalidParameter {
                    key,
                    value,
                    requirement,
                })
            }
        };
        let m = self.max_settling_s;
        check(
            "descent.ground.max_settling_s",
            m,
            m.is_finite() && m >= 0.0,
            "must be finite and >= 0",
        )?;
        let v = self.rest_speed_mps;
        check(
            "descent.ground.rest_speed_mps",
            v,
            v.is_finite() && v > 0.0,
            "must be finite and > 0",
        )?;
        let mu = self.friction_coefficient;
        check(
            "descent.ground.friction_coefficient",
            mu,
            mu.is_finite() && mu >= 0.0,
            "must be finite and >= 0",
        )
    }
}

/// Length below which a string element's chord is regularised once the train lies on the
/// ground, m: in still air a line falls straight down onto its own lower end and onto the
/// radio, so its nodes meet where they lie and an element's direction d/|d| would be 0/0. Its
/// tension is zero there (the element is slack), and its drag, carried by its length, tends
/// to zero with it; 1 mm changes a taut element's strain by less than 1e-7.
pub const SHORT_CHORD_M: f64 = 1e-3;

/// A string element's length from its chord's squared length `dd`: √dd in flight, on the
/// ground √(dd + [`SHORT_CHORD_M`]²), so that an element whose ends meet keeps a length and a
/// (zero) direction. The element's derivatives hold either way: n = d/l, dl = n·dd.
pub(crate) fn chord_length<T: Scalar>(ground: Option<&Contact>, dd: T) -> T {
    match ground {
        Some(_) => (dd + SHORT_CHORD_M * SHORT_CHORD_M).sqrt(),
        None => dd.sqrt(),
    }
}

/// The contact's ω, rad/s.
fn omega() -> f64 {
    2.0 * std::f64::consts::PI / GROUND_PERIOD_S
}

/// Penetration of a point at rest under gravity `g` (m/s²), m: ω²·p(δ) = g.
pub fn resting_penetration_m(g: f64) -> f64 {
    let p = g / (omega() * omega());
    if p < 0.5 * GROUND_TOE_M {
        (2.0 * GROUND_TOE_M * p).sqrt()
    } else {
        p + 0.5 * GROUND_TOE_M
    }
}

/// The ground the train lies on once the radio has landed: part of the system, so that the
/// residual and its Jacobian take it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Contact {
    /// Ground height h, m.
    pub height_m: f64,
    /// μ.
    pub friction: f64,
}

impl Contact {
    /// Whether a point at height `z` touches the ground.
    fn touches(&self, z: f64) -> bool {
        z < self.height_m
    }

    /// The ground's force on a point of lumped mass `mass` at height `z` moving at `v`, N.
    pub fn force<T: Scalar>(&self, z: T, v: [T; 3], mass: f64) -> [T; 3] {
        let zero = T::from(0.0);
        if !self.touches(z.re()) {
            return [zero; 3];
        }
        let d0 = GROUND_TOE_M;
        let delta = -(z - self.height_m);
        let (p, w) = if delta.re() >= d0 {
            (delta - 0.5 * d0, T::from(1.0))
        } else {
            let s = delta / d0;
            (delta * delta / (2.0 * d0), s * s * (-s * 2.0 + 3.0))
        };
        let w0 = omega();
        let spring = p * (mass * w0 * w0);
        let normal = spring - w * v[2] * (mass * 2.0 * GROUND_DAMPING_RATIO * w0);
        let speed = (v[0] * v[0] + v[1] * v[1] + FRICTION_SPEED_MPS * FRICTION_SPEED_MPS).sqrt();
        let f = -(spring * self.friction) / speed;
        [f * v[0], f * v[1], normal]
    }

    /// Adds the derivatives of −[`Contact::force`] (the point's rows subtract it) with
    /// respect to the point's height and velocity: `row0` is the point's first coordinate.
    pub fn linearize(&self, d: &mut Linearization, row0: usize, x: [f64; 3], v: [f64; 3], m: f64) {
        if !self.touches(x[2]) {
            return;
        }
        type D4 = DualSVec64<4>;
        let seed = |re: f64, k: usize| D4::from_re(re).derivative(k);
        let f = self.force(seed(x[2], 0), [0, 1, 2].map(|c| seed(v[c], 1 + c)), m);
        for (c, fc) in f.iter().enumerate() {
            if let Some(g) = &fc.eps.0 {
                d.k.add(row0 + c, row0 + 2, -g[0]);
                for j in 0..3 {
                    d.c.add(row0 + c, row0 + j, -g[1 + j]);
                }
            }
        }
    }
}

/// The train on the ground: the touchdown, the radio lying there, and, once the train is at
/// rest, the whole of it frozen.
#[derive(Debug, Clone)]
pub(crate) struct OnGround {
    /// The touchdown.
    pub landing: super::Landing,
    /// The radio as it lies: at its landing position, at rest.
    pub radio: super::BodyState,
    /// The state before the slab that found the touchdown, until that slab is flown again to
    /// end there (at the next step).
    pub resume: Option<Box<crate::solver::TdgSolver>>,
    /// Since when every point has been slower than the rest speed, s.
    pub slow_since_s: Option<f64>,
    /// Once at rest: the train as it lies, and the time on the ground.
    pub frozen: Option<(Box<super::Snapshot>, f64)>,
}

impl OnGround {
    /// Whether the train rests for good at `now`, given the largest speed of its points at the
    /// end of the slab that ended there; keeps the count of slow slabs.
    pub fn at_rest(&mut self, now: f64, max_speed: f64, p: &GroundParams) -> bool {
        if now >= self.landing.time_s + p.max_settling_s - 1e-9 {
            return true;
        }
        if max_speed >= p.rest_speed_mps {
            self.slow_since_s = None;
            return false;
        }
        let since = *self.slow_since_s.get_or_insert(now);
        now - since >= REST_HOLD_S - 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::{Kinematics, SecondOrderSystem};

    /// The contact is C¹ in the penetration: force and stiffness are continuous where it
    /// starts and where the toe ends, and zero above the ground.
    #[test]
    fn the_contact_force_is_c1_and_one_sided() {
        let c = Contact {
            height_m: 10.0,
            friction: 0.6,
        };
        let fz = |z: f64| c.force(z, [0.0; 3], 1.0)[2];
        assert_eq!(fz(10.0 + 1e-3), 0.0);
        for z in [10.0, 10.0 - GROUND_TOE_M] {
            let h = 1e-9;
            let (lo, hi) = (fz(z - h), fz(z + h));
            assert!((hi - lo).abs() < 1e-4, "force jumps at {z}: {lo} / {hi}");
            let k = |z: f64| (fz(z + h) - fz(z - h)) / (2.0 * h);
            let (k0, k1) = (k(z - 10.0 * h), k(z + 10.0 * h));
            // Against the full stiffness mω² (m = 1 kg).
            assert!(
                (k1 - k0).abs() < 1e-4 * omega() * omega(),
                "stiffness jumps at {z}: {k0} / {k1}"
            );
        }
        // At rest under gravity the point sinks by the stated penetration.
        let g = 9.80665;
        let d = resting_penetration_m(g);
        assert!((fz(10.0 - d) - g).abs() < 1e-9, "{d}");
        assert!((0.004..0.006).contains(&d), "{d}");
        // Friction opposes sliding and is bounded by μ times the spring's force.
        let f = c.force(10.0 - d, [1.0, -2.0, 0.0], 1.0);
        assert!(f[0] < 0.0 && f[1] > 0.0);
        let ft = (f[0] * f[0] + f[1] * f[1]).sqrt();
        assert!(ft <= 0.6 * g * (1.0 + 1e-12) && ft > 0.59 * g, "{ft}");
        // Damping resists the motion into and out of the ground.
        assert!(c.force(10.0 - d, [0.0, 0.0, -1.0], 1.0)[2] > g);
        assert!(c.force(10.0 - d, [0.0, 0.0, 1.0], 1.0)[2] < g);
    }

    /// With the ground under the train, the flight's exact Jacobian (the node rows' hand-made
    /// derivatives and the body's dual numbers) agrees with central differences of the
    /// residual.
    #[test]
    fn the_jacobian_with_the_ground_agrees_with_central_differences() {
        let mut p = crate::flight::FlightParams::paper_takeoff();
        p.string.elements = 4;
        let mut f = crate::flight::Flight::new(p, 5).unwrap();
        for _ in 0..10 {
            f.step().unwrap();
        }
        let mut sys = f.system().clone();
        let n = sys.dim();
        let (mut q, mut v, a) = (
            f.solver().positions().to_vec(),
            f.solver().velocities().to_vec(),
            f.solver().accelerations().to_vec(),
        );
        // Lay the ground through the train: every node, and the ball, a little under it, in
        // and beyond the toe, sliding.
        let h = q[sys.node(2) + 2];
        for (k, i) in (1..sys.n_el)
            .map(|k| sys.node(k))
            .chain([sys.ball_index()])
            .enumerate()
        {
            q[i + 2] = h - 0.0013 * (k as f64 + 1.0);
            v[i] += 0.02 * k as f64 - 0.01;
            v[i + 2] = -0.3 + 0.2 * k as f64;
        }
        sys.ground = Some(Contact {
            height_m: h,
            friction: 0.6,
        });
        let t = f.time_s();
        let w = sys.coupling_width();
        let mut r = vec![0.0; n];
        let mut d = Linearization::zeros(n, w);
        sys.linearize(
            t,
            Kinematics {
                q: &q,
                v: &v,
                a: &a,
            },
            &mut r,
            &mut d,
        )
        .unwrap();
        let res = |q: &[f64], v: &[f64]| {
            let mut r = vec![0.0; n];
            sys.residual(t, Kinematics { q, v, a: &a }, &mut r).unwrap();
            r
        };
        let (mut worst, mut at) = (0.0f64, String::new());
        for j in 0..n {
            for kind in 0..2 {
                let step = 1e-7;
                let (mut qp, mut vp) = (q.clone(), v.clone());
                let (mut qm, mut vm) = (q.clone(), v.clone());
                if kind == 0 {
                    qp[j] += step;
                    qm[j] -= step;
                } else {
                    vp[j] += step;
                    vm[j] -= step;
                }
                let (rp, rm) = (res(&qp, &vp), res(&qm, &vm));
                for i in j.saturating_sub(w)..=(j + w).min(n - 1) {
                    let fd = (rp[i] - rm[i]) / (2.0 * step);
                    let exact = if kind == 0 {
                        d.k.get(i, j)
                    } else {
                        d.c.get(i, j)
                    };
                    let e = (fd - exact).abs() / (1.0 + exact.abs());
                    assert!(
                        e < 1e-4,
                        "{} / {} ({}): exact {exact}, differences {fd}",
                        sys.coordinate_name(i),
                        sys.coordinate_name(j),
                        ["q", "q̇"][kind]
                    );
                    if e > worst {
                        worst = e;
                        at = format!(
                            "{} / {} ({}): {exact:.6e}",
                            sys.coordinate_name(i),
                            sys.coordinate_name(j),
                            ["q", "q̇"][kind]
                        );
                    }
                }
            }
        }
        println!("largest relative difference {worst:.2e} at {at}");
    }
}
