//! Vertical air motion: small-scale turbulence whose intensity follows altitude, and a few
//! gravity waves, as a vertical velocity field of altitude and time.
//!
//! Sources: vertical-wind rms of 0.1–0.25 m/s in stable and 0.55–1.0 m/s in unstable air
//! (physics-anchors.md, "Gusts", after MIL-HDBK-1797); vertical air motion of 0.1–1 m/s is
//! routinely retrieved from radiosonde ascent-rate anomalies (Wang et al. 2009, T-REX
//! soundings; flights README). Gravity waves reach the sonde as vertical wavelengths of 1–4 km
//! with intrinsic periods of tens of minutes (the buoyancy period is about 10 min in the
//! troposphere and 5 min in the stratosphere, so waves have longer periods than that).
//!
//! Model: w(z, t) = σ(z)·Σᵢ aᵢ·cos(mᵢz − ωᵢt + φᵢ) + Σⱼ bⱼ·cos(mⱼz − ωⱼt + φⱼ).
//! The turbulence modes i have vertical wavenumbers mᵢ drawn log-uniformly (stratified) between
//! 2π/`turbulence_wavelength_max_m` and 2π/`turbulence_wavelength_min_m`, variances from the
//! Dryden spectrum of length scale L times the slice width, normalised so Σaᵢ²/2 = 1; they
//! evolve at ωᵢ = mᵢ·c with a random sign (c = `eddy_speed_mps`), so the field is not frozen.
//! σ(z) interpolates the `turbulence_sigma_mps` table linearly (held beyond its ends). The
//! gravity waves j have wavelengths and periods log-uniform in their ranges and an equal
//! share of `gravity_wave_rms_mps`. The field is horizontally homogeneous: the sonde drifts
//! with the air, so what it meets of the field is its vertical structure (the horizontal
//! gusts are [`super::gust`]'s). Phases uniform. Everything is drawn from the flight's RNG.

use std::any::TypeId;
use std::f64::consts::PI;
use std::sync::Arc;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use wide::f64x4;

use super::Scalar;
use super::gust::{dryden_spectrum, sin_cos4};

/// Keys of the launch config's `wind.vertical` block.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VerticalParams {
    /// Whether the wind includes vertical air motion (default: `false`).
    pub enabled: bool,
    /// Altitudes of the turbulence intensity table, m above the launch point, increasing
    /// (default: `[0, 1500, 3000, 9000, 12000, 16000, 20000, 35000]`).
    pub turbulence_altitudes_m: Vec<f64>,
    /// Turbulence rms σ at those altitudes, m/s (default:
    /// `[0.6, 0.6, 0.35, 0.45, 0.6, 0.5, 0.45, 0.45]`: a convective boundary layer, a calmer
    /// free troposphere, the jet and tropopause region most turbulent, a stratosphere near the
    /// stable-air top of the range).
    pub turbulence_sigma_mps: Vec<f64>,
    /// Dryden length scale L of the vertical turbulence, m (default: `100.0`).
    pub turbulence_length_scale_m: f64,
    /// Shortest turbulence wavelength, m (default: `8.0`).
    pub turbulence_wavelength_min_m: f64,
    /// Longest turbulence wavelength, m (default: `1000.0`).
    pub turbulence_wavelength_max_m: f64,
    /// Turbulence modes (default: `48`).
    pub turbulence_components: usize,
    /// Phase speed of the turbulence modes along z, m/s (default: `0.5`).
    pub eddy_speed_mps: f64,
    /// Rms of the gravity waves together, m/s (default: `0.25`).
    pub gravity_wave_rms_mps: f64,
    /// Number of gravity waves (default: `4`).
    pub gravity_waves: usize,
    /// Shortest and longest vertical wavelength of a gravity wave, m (default:
    /// `[1000, 4000]`).
    pub gravity_wave_wavelength_m: [f64; 2],
    /// Shortest and longest period of a gravity wave, s (default: `[900, 3600]`).
    pub gravity_wave_period_s: [f64; 2],
}

impl Default for VerticalParams {
    fn default() -> Self {
        Self {
            enabled: false,
            turbulence_altitudes_m: vec![
                0.0, 1500.0, 3000.0, 9000.0, 12_000.0, 16_000.0, 20_000.0, 35_000.0,
            ],
            turbulence_sigma_mps: vec![0.6, 0.6, 0.35, 0.45, 0.6, 0.5, 0.45, 0.45],
            turbulence_length_scale_m: 100.0,
            turbulence_wavelength_min_m: 8.0,
            turbulence_wavelength_max_m: 1000.0,
            turbulence_components: 48,
            eddy_speed_mps: 0.5,
            gravity_wave_rms_mps: 0.25,
            gravity_waves: 4,
            gravity_wave_wavelength_m: [1000.0, 4000.0],
            gravity_wave_period_s: [900.0, 3600.0],
        }
    }
}

/// Why vertical-motion parameters were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VerticalError {
    /// A parameter is outside its valid range.
    #[error("wind.vertical.{key} = {value}: {requirement}")]
    Invalid {
        /// The key.
        key: &'static str,
        /// Its (first offending) value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl VerticalParams {
    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), VerticalError> {
        let err = |key, value, requirement| {
            Err(VerticalError::Invalid {
                key,
                value,
                requirement,
            })
        };
        let (za, sa) = (&self.turbulence_altitudes_m, &self.turbulence_sigma_mps);
        if za.is_empty() || za.len() != sa.len() {
            return err(
                "turbulence_sigma_mps",
                sa.len() as f64,
                "needs one value per entry of turbulence_altitudes_m (at least one)",
            );
        }
        for (i, &z) in za.iter().enumerate() {
            if !z.is_finite() || (i > 0 && z <= za[i - 1]) {
                return err("turbulence_altitudes_m", z, "must be finite and increasing");
            }
        }
        if let Some(&s) = sa.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
            return err("turbulence_sigma_mps", s, "must be finite and ≥ 0");
        }
        let positive = [
            ("turbulence_length_scale_m", self.turbulence_length_scale_m),
            (
                "turbulence_wavelength_min_m",
                self.turbulence_wavelength_min_m,
            ),
            (
                "turbulence_wavelength_max_m",
                self.turbulence_wavelength_max_m,
            ),
            (
                "gravity_wave_wavelength_m",
                self.gravity_wave_wavelength_m[0],
            ),
            ("gravity_wave_period_s", self.gravity_wave_period_s[0]),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return err(key, v, "must be finite and > 0");
            }
        }
        for (key, v) in [
            ("eddy_speed_mps", self.eddy_speed_mps),
            ("gravity_wave_rms_mps", self.gravity_wave_rms_mps),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, v, "must be finite and ≥ 0");
            }
        }
        if self.turbulence_wavelength_max_m < self.turbulence_wavelength_min_m {
            return err(
                "turbulence_wavelength_max_m",
                self.turbulence_wavelength_max_m,
                "must be ≥ turbulence_wavelength_min_m",
            );
        }
        for (key, [lo, hi]) in [
            ("gravity_wave_wavelength_m", self.gravity_wave_wavelength_m),
            ("gravity_wave_period_s", self.gravity_wave_period_s),
        ] {
            if !(hi.is_finite() && hi >= lo) {
                return err(key, hi, "the second value must be finite and ≥ the first");
            }
        }
        Ok(())
    }
}

/// Modes as four-lane blocks (the field is evaluated at every string point of every Newton
/// iteration, like the gusts).
#[derive(Debug, Clone, PartialEq, Default)]
struct Modes {
    m: Vec<f64x4>,
    omega: Vec<f64x4>,
    phase: Vec<f64x4>,
    amp: Vec<f64x4>,
}

impl Modes {
    fn new(modes: &[[f64; 4]]) -> Self {
        let nb = modes.len().div_ceil(4);
        let lane = |k: usize| -> Vec<f64x4> {
            (0..nb)
                .map(|b| {
                    f64x4::from_array(std::array::from_fn(|l| {
                        modes.get(4 * b + l).map_or(0.0, |c| c[k])
                    }))
                })
                .collect()
        };
        Self {
            m: lane(0),
            omega: lane(1),
            phase: lane(2),
            amp: lane(3),
        }
    }

    /// The largest |m| of any mode, rad/m.
    fn largest_wavenumber(&self) -> f64 {
        self.m
            .iter()
            .flat_map(|m| m.abs().to_array())
            .fold(0.0, f64::max)
    }

    /// Σ a·cos(θ), ∂/∂z, ∂/∂t at (z, t), θ = m·z − ω·t + φ, and with `SECOND` also ∂²/∂z² and
    /// ∂²/∂z∂t (zero without): the second derivatives come from the same sines and cosines, two
    /// products per mode, which only the Jacobian's evaluations pay for.
    fn sum<const SECOND: bool>(&self, z: f64, t: f64) -> [f64; 5] {
        let mut acc = [f64x4::splat(0.0); 5];
        let (zz, tt) = (f64x4::splat(z), f64x4::splat(-t));
        for b in 0..self.m.len() {
            let theta = self.m[b].mul_add(zz, self.omega[b].mul_add(tt, self.phase[b]));
            let (sin, cos) = sin_cos4(theta);
            let asin = self.amp[b] * sin;
            let acos = self.amp[b] * cos;
            acc[0] += acos;
            acc[1] -= asin * self.m[b];
            acc[2] += asin * self.omega[b];
            if SECOND {
                let am = acos * self.m[b];
                acc[3] -= am * self.m[b];
                acc[4] += am * self.omega[b];
            }
        }
        acc.map(|a| a.reduce_add())
    }
}

/// A sampled vertical air motion. Cheap to clone (the modes are shared).
#[derive(Debug, Clone, PartialEq)]
pub struct VerticalAirMotion {
    altitudes_m: Arc<[f64]>,
    sigma_mps: Arc<[f64]>,
    turbulence: Arc<Modes>,
    waves: Arc<Modes>,
}

impl VerticalAirMotion {
    /// Samples the field from the caller's generator (turbulence modes first, then waves).
    pub fn sample(params: &VerticalParams, rng: &mut ChaCha8Rng) -> Result<Self, VerticalError> {
        params.validate()?;
        let n = params.turbulence_components;
        let (ln_lo, ln_hi) = (
            (2.0 * PI / params.turbulence_wavelength_max_m).ln(),
            (2.0 * PI / params.turbulence_wavelength_min_m).ln(),
        );
        let dln = (ln_hi - ln_lo) / n.max(1) as f64;
        let mut turb = Vec::with_capacity(n);
        for i in 0..n {
            let m = (ln_lo + dln * (i as f64 + rng.random::<f64>())).exp();
            let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let phase = 2.0 * PI * rng.random::<f64>();
            let var = dryden_spectrum(1.0, params.turbulence_length_scale_m, m) * m * dln;
            turb.push([
                m,
                sign * m * params.eddy_speed_mps,
                phase,
                (2.0 * var).sqrt(),
            ]);
        }
        let var: f64 = turb.iter().map(|c| 0.5 * c[3] * c[3]).sum();
        if var > 0.0 {
            for c in &mut turb {
                c[3] /= var.sqrt();
            }
        }
        let log_uniform = |rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]| {
            (lo.ln() + (hi.ln() - lo.ln()) * rng.random::<f64>()).exp()
        };
        let k = params.gravity_waves;
        let b = if k > 0 {
            params.gravity_wave_rms_mps * (2.0 / k as f64).sqrt()
        } else {
            0.0
        };
        let mut waves = Vec::with_capacity(k);
        for _ in 0..k {
            let lz = log_uniform(rng, params.gravity_wave_wavelength_m);
            let period = log_uniform(rng, params.gravity_wave_period_s);
            let phase = 2.0 * PI * rng.random::<f64>();
            waves.push([2.0 * PI / lz, 2.0 * PI / period, phase, b]);
        }
        Ok(Self {
            altitudes_m: params.turbulence_altitudes_m.clone().into(),
            sigma_mps: params.turbulence_sigma_mps.clone().into(),
            turbulence: Arc::new(Modes::new(&turb)),
            waves: Arc::new(Modes::new(&waves)),
        })
    }

    /// The largest vertical wavenumber of the turbulence and the waves, rad/m: the scale on
    /// which a local expansion of the field holds.
    pub fn largest_wavenumber_radpm(&self) -> f64 {
        self.turbulence
            .largest_wavenumber()
            .max(self.waves.largest_wavenumber())
    }

    /// σ(z) and dσ/dz.
    fn sigma(&self, z: f64) -> (f64, f64) {
        let (a, s) = (&self.altitudes_m, &self.sigma_mps);
        let j = a.partition_point(|&x| x <= z);
        if j == 0 {
            return (s[0], 0.0);
        }
        if j == a.len() {
            return (s[a.len() - 1], 0.0);
        }
        let slope = (s[j] - s[j - 1]) / (a[j] - a[j - 1]);
        (s[j - 1] + slope * (z - a[j - 1]), slope)
    }

    /// w, ∂w/∂z and ∂w/∂t at altitude `z_m` and time `t_s`.
    pub fn value_and_derivatives(&self, z_m: f64, t_s: f64) -> [f64; 3] {
        let [w, dz, dt, _, _] = self.jet_to::<false>(z_m, t_s);
        [w, dz, dt]
    }

    /// w, ∂w/∂z, ∂w/∂t, ∂²w/∂z² and ∂²w/∂z∂t at altitude `z_m` and time `t_s`. σ(z) is
    /// piecewise linear, so its own second derivative (zero between the table's altitudes) is
    /// left out.
    pub fn jet(&self, z_m: f64, t_s: f64) -> [f64; 5] {
        self.jet_to::<true>(z_m, t_s)
    }

    /// [`Self::jet`], the second derivatives only with `SECOND` (zero without).
    fn jet_to<const SECOND: bool>(&self, z_m: f64, t_s: f64) -> [f64; 5] {
        let (s, ds) = self.sigma(z_m);
        let tu = self.turbulence.sum::<SECOND>(z_m, t_s);
        let gw = self.waves.sum::<SECOND>(z_m, t_s);
        [
            s * tu[0] + gw[0],
            s * tu[1] + ds * tu[0] + gw[1],
            s * tu[2] + gw[2],
            s * tu[3] + 2.0 * ds * tu[1] + gw[3],
            s * tu[4] + ds * tu[2] + gw[4],
        ]
    }

    /// Vertical air velocity, m/s, at `position_m` (east, north, up from the launch point)
    /// and `t_s`; on dual numbers it carries ∂w/∂z (first order, as the gusts do).
    pub fn velocity<T: Scalar>(&self, position_m: [T; 3], t_s: f64) -> T {
        let z = position_m[2].re();
        let [w, dwdz, _] = self.value_and_derivatives(z, t_s);
        if TypeId::of::<T>() == TypeId::of::<f64>() {
            return T::from(w);
        }
        T::from(w) + (position_m[2] - z) * dwdz
    }

    /// ∂w/∂t at a fixed point, m/s².
    pub fn time_derivative(&self, position_m: [f64; 3], t_s: f64) -> f64 {
        self.value_and_derivatives(position_m[2], t_s)[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;
    use rand::SeedableRng;

    fn field(seed: u64) -> VerticalAirMotion {
        VerticalAirMotion::sample(
            &VerticalParams::default(),
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
        .unwrap()
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let f = field(5);
        for (z, t) in [
            (40.0, 3.0),
            (2000.0, 601.5),
            (11_500.0, 4000.0),
            (31_000.0, 6100.0),
        ] {
            let p = [10.0, -3.0, z];
            let d = f.velocity(
                [
                    Dual64::from(10.0),
                    Dual64::from(-3.0),
                    Dual64::from_re(z).derivative(),
                ],
                t,
            );
            let h = 1e-3;
            let fd_z = (f.velocity([10.0, -3.0, z + h], t) - f.velocity([10.0, -3.0, z - h], t))
                / (2.0 * h);
            assert!(
                (d.eps - fd_z).abs() < 1e-6,
                "∂w/∂z at {z}: {} vs {fd_z}",
                d.eps
            );
            let fd_t = (f.velocity(p, t + h) - f.velocity(p, t - h)) / (2.0 * h);
            let dt = f.time_derivative(p, t);
            assert!((dt - fd_t).abs() < 1e-6, "∂w/∂t at {z}: {dt} vs {fd_t}");
            // The second derivatives against differences of the first (σ(z) is linear
            // between the table's altitudes, none of which is within h of these points).
            let [_, _, _, dzz, dzt] = f.jet(z, t);
            let (up, down) = (
                f.value_and_derivatives(z + h, t),
                f.value_and_derivatives(z - h, t),
            );
            let fd_zz = (up[1] - down[1]) / (2.0 * h);
            let fd_zt = (up[2] - down[2]) / (2.0 * h);
            assert!(
                (dzz - fd_zz).abs() < 1e-6,
                "∂²w/∂z² at {z}: {dzz} vs {fd_zz}"
            );
            assert!(
                (dzt - fd_zt).abs() < 1e-6,
                "∂²w/∂z∂t at {z}: {dzt} vs {fd_zt}"
            );
        }
    }

    #[test]
    fn rms_follows_the_intensity_table() {
        // Over many samples of the field at a fixed point the turbulence variance is σ(z)²
        // (Σaᵢ²/2 = 1) plus the waves' rms².
        let p = VerticalParams {
            gravity_wave_rms_mps: 0.0,
            ..VerticalParams::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (mut sum2, mut count) = (0.0, 0.0);
        for _ in 0..200 {
            let f = VerticalAirMotion::sample(&p, &mut rng).unwrap();
            for k in 0..20 {
                let w = f.velocity([0.0f64, 0.0, 12_000.0], 37.0 * k as f64);
                sum2 += w * w;
                count += 1.0;
            }
        }
        let rms = (sum2 / count).sqrt();
        assert!((rms - 0.6).abs() < 0.03, "rms {rms} vs σ(12 km) = 0.6");
    }

    #[test]
    fn the_same_seed_gives_the_same_field_bit_for_bit() {
        let (a, b) = (field(3), field(3));
        for z in [0.0, 777.0, 15_000.0] {
            assert_eq!(
                a.velocity([0.0f64, 0.0, z], 12.5).to_bits(),
                b.velocity([0.0f64, 0.0, z], 12.5).to_bits()
            );
        }
        assert_ne!(
            field(4).velocity([0.0, 0.0, 777.0], 12.5),
            a.velocity([0.0, 0.0, 777.0], 12.5)
        );
    }

    #[test]
    fn bad_tables_are_named() {
        let p = VerticalParams {
            turbulence_sigma_mps: vec![0.5],
            ..VerticalParams::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("wind.vertical.turbulence_sigma_mps"), "{e}");
        let p = VerticalParams {
            turbulence_altitudes_m: vec![0.0, 0.0],
            turbulence_sigma_mps: vec![0.5, 0.5],
            ..VerticalParams::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("increasing"));
    }
}
