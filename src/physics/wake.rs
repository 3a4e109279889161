//! The balloon's wake-induced path oscillation: a light sphere rising at Re ≈ 1e5–1e6 sheds
//! vortices and zig-zags at a Strouhal number St = f·D/U of about 0.1–0.2 (Ern et al., Annu.
//! Rev. Fluid Mech. 44, 97, 2012; for sounding balloons Murrow & Henry, J. Appl. Meteor. 4,
//! 131, 1965). Modelled as a force on the balloon from its dynamic pressure q = ½ρ|u|², with u
//! the velocity through the air, and its cross-section A:
//!
//! F = q·A·( C_L·sin φ·(e − (e·û)û) + r·C_D·sin(φ + χ)·(−û) ),  e = (cos ψ, sin ψ, 0), û = u/|u|,
//!
//! a side force across the flow, in the vertical plane of azimuth ψ when the flow is vertical,
//! and a drag fluctuation along the flow, a share r < 1 of the balloon's own C_D. The side
//! force is kept across the flow so that it does no work against the relative velocity: taken
//! horizontal whatever the flow, its C_L (0.25) exceeds the super-critical C_D (0.225), and a
//! balloon blown sideways through the air (in a jet's gusts) was pushed on along its own
//! relative velocity until it ran away and the solver failed. The
//! phase advances with the distance risen, dφ/dz = 2π·St·(1 + ε(z))/D(z), so that in time it
//! turns at f = St·ż/D, the shedding frequency, whatever the step size; ε(z) is a seeded
//! first-order autoregressive drift of the frequency (correlation `phase_drift_length_m`,
//! rms `phase_drift`), ψ(z) a seeded random walk of the plane (rms change per cycle
//! `plane_rotation_rad_per_cycle`), χ a seeded constant. Both are tabulated over altitude at
//! build time, so the force is a pure function of the balloon's position and velocity and its
//! exact Jacobian follows from the dual numbers like every other force.
//!
//! The drag fluctuation is put at the shedding frequency, not at twice it: calibrated on the
//! shared flights, the sonde's vertical power sits at 2.5–10 s periods, which is f for the
//! default balloon (D = 2–6 m at 5–6 m/s and St = 0.15 give 2.4–7 s), while 2f would put it at
//! 1.2–3.6 s.

use std::f64::consts::PI;
use std::sync::Arc;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use super::{Scalar, normal};

/// Keys of the launch config's `flight.balloon.wake` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WakeParams {
    /// Whether the balloon feels its wake (default: `false`).
    pub enabled: bool,
    /// Strouhal number St = f·D/U (default: `0.15`).
    pub strouhal: f64,
    /// Amplitude C_L of the side-force coefficient (default: `0.1`).
    pub lift_coefficient: f64,
    /// Amplitude r of the drag fluctuation along the flow, relative to the balloon's own drag
    /// coefficient: C_D′ = r·C_D (default: `0.3`; below 1). Relative, so that the drag never
    /// reverses: an absolute C_D′ above the super-critical C_D (0.225) made the balloon's drag
    /// negative for part of each cycle, and a balloon that accelerates along its own velocity
    /// through the air ran away (hundreds of m/s within a second, then a solver failure).
    pub drag_fluctuation_ratio: f64,
    /// Rms ε of the relative drift of the shedding frequency (default: `0.3`).
    pub phase_drift: f64,
    /// Correlation length of that drift in altitude, m (default: `100.0`).
    pub phase_drift_length_m: f64,
    /// Rms change of the oscillation plane's azimuth per cycle, rad (default: `0.5`).
    pub plane_rotation_rad_per_cycle: f64,
}

impl Default for WakeParams {
    fn default() -> Self {
        Self {
            enabled: false,
            strouhal: 0.15,
            lift_coefficient: 0.1,
            drag_fluctuation_ratio: 0.3,
            phase_drift: 0.3,
            phase_drift_length_m: 100.0,
            plane_rotation_rad_per_cycle: 0.5,
        }
    }
}

/// Why wake parameters were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WakeError {
    /// A parameter is outside its valid range.
    #[error("balloon.wake.{key} = {value}: {requirement}")]
    Invalid {
        /// The key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl WakeParams {
    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), WakeError> {
        let r = self.drag_fluctuation_ratio;
        if !(r.is_finite() && (0.0..1.0).contains(&r)) {
            return Err(WakeError::Invalid {
                key: "drag_fluctuation_ratio",
                value: r,
                requirement: "must be finite, ≥ 0 and < 1 (the drag must not reverse)",
            });
        }
        for (key, value, positive) in [
            ("strouhal", self.strouhal, true),
            ("phase_drift_length_m", self.phase_drift_length_m, true),
            ("lift_coefficient", self.lift_coefficient, false),
            ("phase_drift", self.phase_drift, false),
            (
                "plane_rotation_rad_per_cycle",
                self.plane_rotation_rad_per_cycle,
                false,
            ),
        ] {
            let ok = value.is_finite() && if positive { value > 0.0 } else { value >= 0.0 };
            if !ok {
                return Err(WakeError::Invalid {
                    key,
                    value,
                    requirement: if positive {
                        "must be finite and > 0"
                    } else {
                        "must be finite and ≥ 0"
                    },
                });
            }
        }
        Ok(())
    }
}

/// Altitude grid of the tables, m.
const Z_MIN_M: f64 = -200.0;
const Z_MAX_M: f64 = 50_000.0;
const DZ_M: f64 = 5.0;

/// A sampled wake: phase and plane tabulated over altitude. Cheap to clone.
#[derive(Debug, Clone, PartialEq)]
pub struct Wake {
    params: WakeParams,
    phase_rad: Arc<[f64]>,
    plane_rad: Arc<[f64]>,
    offset_rad: f64,
}

impl Wake {
    /// Samples the wake of a balloon whose diameter at altitude z is `diameter_m(z)`.
    pub fn sample(
        params: &WakeParams,
        diameter_m: impl Fn(f64) -> f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self, WakeError> {
        params.validate()?;
        let n = ((Z_MAX_M - Z_MIN_M) / DZ_M) as usize + 1;
        let a = (-DZ_M / params.phase_drift_length_m).exp();
        let kick = (1.0 - a * a).sqrt() * params.phase_drift;
        let mut eps = params.phase_drift * normal(rng);
        let (mut phase, mut plane) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut phi, mut psi) = (
            2.0 * PI * rng.random::<f64>(),
            2.0 * PI * rng.random::<f64>(),
        );
        let offset_rad = 2.0 * PI * rng.random::<f64>();
        for j in 0..n {
            phase.push(phi);
            plane.push(psi);
            let z = Z_MIN_M + (j as f64 + 0.5) * DZ_M;
            let d = diameter_m(z).max(1e-3);
            let cycles = params.strouhal * DZ_M / d;
            // A drift below −1 would turn the phase back; the frequency stays positive.
            phi += 2.0 * PI * cycles * (1.0 + eps).max(0.05);
            psi += params.plane_rotation_rad_per_cycle * cycles.sqrt() * normal(rng);
            eps = a * eps + kick * normal(rng);
        }
        Ok(Self {
            params: *params,
            phase_rad: phase.into(),
            plane_rad: plane.into(),
            offset_rad,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &WakeParams {
        &self.params
    }

    /// A table's value at z, linear between the nodes, held beyond the grid.
    fn lookup<T: Scalar>(table: &[f64], z: T) -> T {
        let s = (z.re() - Z_MIN_M) / DZ_M;
        // NaN (a diverging Newton iterate) lands here too; the solver rejects that slab.
        if s.is_nan() || s <= 0.0 {
            return T::from(table[0]);
        }
        if s >= (table.len() - 1) as f64 {
            return T::from(table[table.len() - 1]);
        }
        let j = s.floor() as usize;
        let slope = (table[j + 1] - table[j]) / DZ_M;
        (z - (Z_MIN_M + j as f64 * DZ_M)) * slope + table[j]
    }

    /// Oscillation phase φ(z), rad.
    pub fn phase<T: Scalar>(&self, z_m: T) -> T {
        Self::lookup(&self.phase_rad, z_m)
    }

    /// The wake force on a balloon at altitude `z_m` moving at `u_mps` through the air, in air
    /// of density `rho`, with cross-section `area_m2` and drag coefficient `cd`, N.
    pub fn force<T: Scalar>(&self, z_m: T, u_mps: [T; 3], rho: T, area_m2: T, cd: T) -> [T; 3] {
        let phi = self.phase(z_m);
        let psi = Self::lookup(&self.plane_rad, z_m);
        let u2 = u_mps[0] * u_mps[0] + u_mps[1] * u_mps[1] + u_mps[2] * u_mps[2] + 1e-12;
        let qa = rho * u2 * area_m2 * 0.5;
        let side = qa * phi.sin() * self.params.lift_coefficient;
        let along = qa * cd * (phi + self.offset_rad).sin() * self.params.drag_fluctuation_ratio
            / u2.sqrt();
        // e − (e·û)û: the plane's horizontal direction with its part along the flow removed.
        let (c, s) = (psi.cos(), psi.sin());
        let eu = (c * u_mps[0] + s * u_mps[1]) / u2;
        [
            side * (c - eu * u_mps[0]) - along * u_mps[0],
            side * (s - eu * u_mps[1]) - along * u_mps[1],
            -(side * eu * u_mps[2]) - along * u_mps[2],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::DualSVec64;
    use rand::SeedableRng;

    /// A wake of `p` on a balloon of diameter 1.5 m + z·1e-4.
    fn sampled(p: &WakeParams, seed: u64) -> Wake {
        Wake::sample(p, |z| 1.5 + z * 1e-4, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
    }

    fn wake(seed: u64) -> Wake {
        sampled(
            &WakeParams {
                enabled: true,
                ..WakeParams::default()
            },
            seed,
        )
    }

    #[test]
    fn the_phase_turns_at_the_strouhal_frequency_on_average() {
        // Without drift, from 1000 to 3000 m the phase gains 2π·St·∫dz/D exactly (to the
        // table's midpoint rule) with D = 1.5 + z·1e-4.
        let p = WakeParams {
            enabled: true,
            phase_drift: 0.0,
            ..WakeParams::default()
        };
        let w = sampled(&p, 1);
        let gained = w.phase(3000.0) - w.phase(1000.0);
        let exact = 2.0 * PI * 0.15 * 1e4 * ((1.5 + 0.3) / (1.5 + 0.1f64)).ln();
        assert!((gained - exact).abs() < 1e-6 * exact, "{gained} vs {exact}");
    }

    #[test]
    fn force_derivatives_match_finite_differences() {
        let w = wake(7);
        let (z, u, rho, a) = (5432.1, [0.3, -0.2, -5.5], 0.7, 7.0);
        let x: [f64; 4] = [z, u[0], u[1], u[2]];
        let d: [DualSVec64<4>; 4] =
            std::array::from_fn(|k| DualSVec64::<4>::from_re(x[k]).derivative(k));
        let f = w.force(
            d[0],
            [d[1], d[2], d[3]],
            DualSVec64::from(rho),
            DualSVec64::from(a),
            DualSVec64::from(0.3),
        );
        let h = 1e-5;
        for k in 0..4 {
            let (mut xp, mut xm) = (x, x);
            xp[k] += h;
            xm[k] -= h;
            let fp = w.force(xp[0], [xp[1], xp[2], xp[3]], rho, a, 0.3);
            let fm = w.force(xm[0], [xm[1], xm[2], xm[3]], rho, a, 0.3);
            for c in 0..3 {
                let fd = (fp[c] - fm[c]) / (2.0 * h);
                let ad = f[c].eps.0.as_ref().map_or(0.0, |g| g[k]);
                assert!(
                    (ad - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                    "∂F{c}/∂x{k}: {ad} vs {fd}"
                );
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_wake_bit_for_bit() {
        let (a, b) = (wake(3), wake(3));
        let f = |w: &Wake| {
            w.force(8000.0, [0.0, 0.0, -5.0], 0.5, 9.0, 0.3)
                .map(f64::to_bits)
        };
        assert_eq!(f(&a), f(&b));
        assert_ne!(f(&wake(4)), f(&a));
    }

    /// The drag fluctuation is a share r < 1 of the drag law's own coefficient, so along the
    /// flow the wake never outweighs the drag: the balloon's drag never reverses.
    #[test]
    fn the_drag_fluctuation_never_reverses_the_drag() {
        let p = WakeParams {
            enabled: true,
            drag_fluctuation_ratio: 0.95,
            ..WakeParams::default()
        };
        let w = sampled(&p, 2);
        let (rho, area, cd, u) = (0.4, 9.0, 0.225, [0.0, 0.0, -6.0]);
        let drag = 0.5 * rho * 36.0 * area * cd;
        let mut strongest = 0.0f64;
        for k in 0..20_000 {
            let f = w.force(k as f64 * 1.5, u, rho, area, cd);
            // Along the flow (−u/|u| is +z): the wake's part against the drag's −drag.
            strongest = strongest.max(f[2]);
        }
        // Across the flow the side force does no work against it, whatever the flow.
        let u_side = [4.0, -3.0, -2.0];
        let un = (29.0f64).sqrt();
        let worst_power = (0..2000)
            .map(|k| {
                let f = w.force(k as f64 * 2.5, u_side, rho, area, 0.0);
                ((f[0] * u_side[0] + f[1] * u_side[1] + f[2] * u_side[2]) / un).abs()
            })
            .fold(0.0f64, f64::max);
        assert!(
            worst_power < 1e-12,
            "side force along the flow {worst_power} N"
        );
        println!("largest wake force along the flow {strongest:.2} N, drag {drag:.2} N");
        assert!(
            strongest > 0.9 * drag && strongest < drag,
            "{strongest} vs {drag}"
        );
        let bad = WakeParams {
            drag_fluctuation_ratio: 1.0,
            ..WakeParams::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("balloon.wake.drag_fluctuation_ratio"), "{e}");
    }

    #[test]
    fn invalid_parameters_are_named() {
        let p = WakeParams {
            strouhal: 0.0,
            ..WakeParams::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("balloon.wake.strouhal"), "{e}");
    }
}
