//! The air's motion at the train's sites, taken from the wind field once per site and instant
//! of a step and expanded to first order about that point while the Newton iterates stay
//! close to it.
//!
//! Why: a slab's Newton iteration moves the string nodes by a centimetre or two at first and
//! by micrometres at the end, while the gust field varies over metres. Evaluating its waves
//! anew at every iterate was most of a gusty flight's cost. Within a radius r of the point x₀
//! where the field's jet was taken, u(x) = u(x₀) + ∇u(x₀)·(x − x₀), and the air's material
//! acceleration likewise. A wave of wavenumber k departs from that expansion by at most
//! ½(k·r)² of its amplitude. With r = [`PHASE`]/k_max, k_max the field's largest
//! wavenumber, that is 2·10⁻⁶ of the fastest wave's amplitude, and less for the slower waves
//! (of the order of 10⁻⁶ m/s for the default gusts), far below the scheme's own error in time
//! (a slab spans a fifth of the fastest wave's period). An iterate beyond r takes a fresh jet.
//!
//! Residual and Jacobian see the same expansion, so the Jacobian stays exact for the residual
//! the solver solves. Only winds with metre scales (gusts, vertical air motion) use the memo;
//! any other wind is evaluated at every point as before, to the bit.
//!
//! The memo is forgotten whenever the wind changes and at the start of every step: what a step
//! computes then depends on its own inputs alone, not on what was evaluated before it
//! (outputs sampled between steps, a flight copied for a prediction).

use std::sync::Mutex;

use nalgebra::{Matrix3, Vector3};

use crate::physics::Scalar;
use crate::physics::wind::Wind;

/// k·r, the phase a wave of the field may move through before the expansion is renewed
/// (the default of `flight.air_expansion_phase`).
pub(crate) const PHASE: f64 = 2e-3;

/// The largest radius, m, for fields with no metre scale at all (a uniform wind
/// oscillating in time): the mean profiles, which [`Wind::largest_wavenumber_radpm`] does
/// not count, vary on hundreds of metres.
const MAX_RADIUS_M: f64 = 0.05;

/// Instants remembered at once: the Gauss points of a slab, its start, and a rejected
/// attempt's.
const LAYERS: usize = 8;

/// The air's velocity and material acceleration at a point, with their gradients
/// (`velocity_gradient[(i, j)]` = ∂uᵢ/∂xⱼ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AirJet {
    /// u, m/s.
    pub velocity: Vector3<f64>,
    /// ∂uᵢ/∂xⱼ, 1/s.
    pub velocity_gradient: Matrix3<f64>,
    /// Du/Dt, m/s².
    pub acceleration: Vector3<f64>,
    /// ∂(Du/Dt)ᵢ/∂xⱼ, 1/s².
    pub acceleration_gradient: Matrix3<f64>,
}

impl AirJet {
    /// The jet of `wind` at x and t (with the Hessian the acceleration's gradient needs).
    fn of(wind: &Wind, x: Vector3<f64>, t: f64) -> Self {
        let j = wind.jet(x.into(), t, true);
        // The jet's gradients are arrays of rows; nalgebra's arrays are columns.
        Self {
            velocity: j.velocity.into(),
            velocity_gradient: Matrix3::from(j.gradient).transpose(),
            acceleration: j.material_acceleration().into(),
            acceleration_gradient: Matrix3::from(j.material_acceleration_gradient()).transpose(),
        }
    }

    /// Velocity and acceleration at `at + dx` by the first-order expansion, on any scalar:
    /// dual numbers carry the gradients as the exact derivatives of the expansion.
    fn expanded<T: Scalar>(&self, dx: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
        let lin = |value: &Vector3<f64>, grad: &Matrix3<f64>| {
            Vector3::from_fn(|i, _| {
                T::from(value[i])
                    + dx[0] * grad[(i, 0)]
                    + dx[1] * grad[(i, 1)]
                    + dx[2] * grad[(i, 2)]
            })
        };
        (
            lin(&self.velocity, &self.velocity_gradient),
            lin(&self.acceleration, &self.acceleration_gradient),
        )
    }
}

/// A jet and where it was taken.
#[derive(Debug, Clone, Copy)]
struct Taken {
    at: Vector3<f64>,
    jet: AirJet,
}

/// The jets taken at one instant, by site.
#[derive(Debug, Clone, Default)]
struct Layer {
    time_bits: u64,
    sites: Vec<Option<Taken>>,
}

#[derive(Debug, Default)]
struct Layers {
    layers: Vec<Layer>,
    /// The layer an instant not yet remembered replaces (round robin).
    next: usize,
}

impl Layers {
    /// The slot of `site` at `t`, a layer of its own made for `t` if there is none.
    fn slot(&mut self, site: usize, t: f64) -> &mut Option<Taken> {
        let bits = t.to_bits();
        let l = match self.layers.iter().position(|l| l.time_bits == bits) {
            Some(l) => l,
            None if self.layers.len() < LAYERS => {
                self.layers.push(Layer {
                    time_bits: bits,
                    sites: Vec::new(),
                });
                self.layers.len() - 1
            }
            None => {
                let l = self.next;
                self.next = (self.next + 1) % LAYERS;
                let layer = &mut self.layers[l];
                layer.time_bits = bits;
                layer.sites.iter_mut().for_each(|s| *s = None);
                l
            }
        };
        let sites = &mut self.layers[l].sites;
        if sites.len() <= site {
            sites.resize(site + 1, None);
        }
        &mut sites[site]
    }
}

/// The flight's wind with the memo of its jets at the train's sites (see the module's
/// documentation). The wind changes only through this type, which forgets the memo then.
#[derive(Debug)]
pub(crate) struct AirField {
    wind: Wind,
    /// k·r ([`PHASE`] by default).
    phase: f64,
    /// r², m² (0: no memo, every point evaluated).
    radius2_m2: f64,
    /// A mutex, not a cell: a flight is shared by reference between the threads of an
    /// ensemble started from it (never evaluated by two at once, so never contended).
    memo: Mutex<Layers>,
}

impl Clone for AirField {
    /// A copy starts with an empty memo, so that it computes what a fresh flight would.
    fn clone(&self) -> Self {
        Self::new(self.wind.clone(), self.phase)
    }
}

impl AirField {
    /// The field of `wind`, its memo's radius `phase`/k from the wind's largest wavenumber k
    /// (`phase` 0: no memo).
    pub(crate) fn new(wind: Wind, phase: f64) -> Self {
        let radius2_m2 = if wind.has_small_scales() && phase > 0.0 {
            let k = wind.largest_wavenumber_radpm();
            let r = if k > 0.0 {
                (phase / k).min(MAX_RADIUS_M)
            } else {
                MAX_RADIUS_M
            };
            r * r
        } else {
            0.0
        };
        Self {
            wind,
            phase,
            radius2_m2,
            memo: Mutex::default(),
        }
    }

    /// The wind.
    pub(crate) fn wind(&self) -> &Wind {
        &self.wind
    }

    /// Replaces the wind (and forgets the memo).
    pub(crate) fn set(&mut self, wind: Wind) {
        *self = Self::new(wind, self.phase);
    }

    /// Carries the gusts from `t_s` on ([`Wind::carry_gusts`]) and forgets the memo: called
    /// at the start of every step.
    pub(crate) fn carry_gusts(&mut self, t_s: f64, z_m: f64) {
        self.wind.carry_gusts(t_s, z_m);
        *self.memo.get_mut().unwrap_or_else(|e| e.into_inner()) = Layers::default();
    }

    /// The memo's radius, m (0: none).
    #[cfg(test)]
    pub(crate) fn memo_radius_m(&self) -> f64 {
        self.radius2_m2.sqrt()
    }

    /// The jet at `site` (any index the caller keeps apart from its other sites) taken at a
    /// point within the radius of x at t, or taken at x now.
    fn taken(&self, site: usize, x: Vector3<f64>, t: f64) -> Taken {
        // A panic elsewhere cannot leave a half-written jet: a slot is written whole.
        let mut memo = self.memo.lock().unwrap_or_else(|e| e.into_inner());
        let slot = memo.slot(site, t);
        match slot {
            Some(k) if (x - k.at).norm_squared() <= self.radius2_m2 => *k,
            _ => {
                let k = Taken {
                    at: x,
                    jet: AirJet::of(&self.wind, x, t),
                };
                *slot = Some(k);
                k
            }
        }
    }

    /// The air's velocity and material acceleration at `site`, position x and time t, on any
    /// scalar (dual numbers carry their exact derivatives).
    pub(crate) fn motion<T: Scalar>(
        &self,
        site: usize,
        x: &Vector3<T>,
        t: f64,
    ) -> (Vector3<T>, Vector3<T>) {
        if self.radius2_m2 == 0.0 {
            let (w, dudt) = self.wind.velocity_and_material_acceleration((*x).into(), t);
            return (w.into(), dudt.into());
        }
        let re = x.map(|c| c.re());
        let k = self.taken(site, re, t);
        let dx = x - k.at.map(T::from);
        k.jet.expanded(&dx)
    }

    /// The air's [`AirJet`] at `site`, x and t: velocity and acceleration at x, and the
    /// gradients that the expansion carries (at x itself without the memo).
    pub(crate) fn jet(&self, site: usize, x: Vector3<f64>, t: f64) -> AirJet {
        if self.radius2_m2 == 0.0 {
            return AirJet::of(&self.wind, x, t);
        }
        let k = self.taken(site, x, t);
        let (velocity, acceleration) = k.jet.expanded(&(x - k.at));
        AirJet {
            velocity,
            acceleration,
            ..k.jet
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::gust::{GustParams, Gusts};
    use num_dual::Dual64;

    fn gusty() -> Wind {
        let p = GustParams {
            enabled: true,
            sigma_mps: 1.5,
            ..GustParams::default()
        };
        Wind::default().with_gusts(Gusts::from_seed(&p, 7).expect("gusts"))
    }

    #[test]
    fn within_the_radius_the_expansion_holds_the_field_to_its_phase_tolerance() {
        let field = AirField::new(gusty(), PHASE);
        let r = field.memo_radius_m();
        let k = field.wind().largest_wavenumber_radpm();
        assert!((r * k - PHASE).abs() < 1e-12, "r = {r} m, k = {k} rad/m");
        let x0 = Vector3::new(3.0, -2.0, 1500.0);
        let t = 41.3;
        let first = field.motion(0, &x0, t);
        // The point where the jet was taken gives the field itself.
        let (w, a) = field
            .wind()
            .velocity_and_material_acceleration(x0.into(), t);
        assert_eq!(first, (w.into(), a.into()));
        // A point just inside the radius: the expansion, within ½(k·r)² of the amplitude
        // (σ = 1.5 m/s; the acceleration's scale is σ·ω_max ≈ 19 m/s²).
        let x1 = x0 + Vector3::new(0.6, -0.5, 0.5) * r;
        let (we, ae) = field.motion(0, &x1, t);
        let (w1, a1) = field
            .wind()
            .velocity_and_material_acceleration(x1.into(), t);
        let (dw, da) = (
            (we - Vector3::from(w1)).norm(),
            (ae - Vector3::from(a1)).norm(),
        );
        assert!(dw > 0.0, "the expansion, not a fresh evaluation");
        assert!(dw < 1.5 * PHASE * PHASE, "velocity off by {dw:e} m/s");
        assert!(
            da < 19.0 * 4.0 * PHASE * PHASE,
            "acceleration off by {da:e} m/s²"
        );
        // Beyond the radius: a fresh jet, the field to the bit.
        let x2 = x0 + Vector3::new(2.0 * r, 0.0, 0.0);
        let (w2, a2) = field
            .wind()
            .velocity_and_material_acceleration(x2.into(), t);
        assert_eq!(field.motion(0, &x2, t), (w2.into(), a2.into()));
        // Another site or instant has a memo of its own.
        assert_eq!(field.motion(1, &x1, t).0, Vector3::from(w1));
    }

    #[test]
    fn dual_numbers_carry_the_expansions_gradient_and_the_jet_agrees() {
        let field = AirField::new(gusty(), PHASE);
        let x0 = Vector3::new(10.0, 4.0, 900.0);
        let t = 7.0;
        field.motion(3, &x0, t);
        let x = x0 + Vector3::new(1e-4, 2e-4, -1e-4);
        let jet = field.jet(3, x, t);
        let (w, a) = field.motion(3, &x, t);
        assert_eq!((jet.velocity, jet.acceleration), (w, a));
        for j in 0..3 {
            let xd = Vector3::from_fn(|c, _| Dual64::new(x[c], if c == j { 1.0 } else { 0.0 }));
            let (wd, ad) = field.motion(3, &xd, t);
            for i in 0..3 {
                assert_eq!(wd[i].re, w[i]);
                assert_eq!(wd[i].eps, jet.velocity_gradient[(i, j)]);
                assert_eq!(ad[i].eps, jet.acceleration_gradient[(i, j)]);
            }
        }
    }

    #[test]
    fn a_wind_without_small_scales_is_evaluated_at_every_point_and_a_change_forgets() {
        let calm = AirField::new(Wind::default(), PHASE);
        assert_eq!(calm.memo_radius_m(), 0.0);
        assert_eq!(AirField::new(gusty(), 0.0).memo_radius_m(), 0.0);
        let mut field = AirField::new(gusty(), PHASE);
        let x0 = Vector3::new(0.0, 0.0, 500.0);
        field.motion(0, &x0, 1.0);
        field.carry_gusts(1.0, 500.0);
        let x1 = x0 + Vector3::new(1e-4, 0.0, 0.0);
        let (w, _) = field
            .wind()
            .velocity_and_material_acceleration(x1.into(), 1.0);
        assert_eq!(field.motion(0, &x1, 1.0).0, Vector3::from(w));
        // A copy computes what a fresh field would: its memo starts empty.
        field.motion(0, &x0, 2.0);
        let copy = field.clone();
        let (w, _) = copy
            .wind()
            .velocity_and_material_acceleration(x1.into(), 2.0);
        assert_eq!(copy.motion(0, &x1, 2.0).0, Vector3::from(w));
    }
}
