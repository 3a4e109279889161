//! The paper's gust component: a sum of plane waves whose frequencies are sampled at random
//! from a range, with random directions and phases, and amplitudes shaped by the Dryden
//! spectrum, as a velocity field of position and time.
//!
//! Component i is a travelling plane wave `a_i · cos(k_i·x − ω_i·t + φ_i)`: ω_i = 2π·f_i with f_i
//! drawn log-uniformly inside its own slice of the frequency range (stratified, so every part of
//! the range is represented), the wave vector k_i of magnitude Ω_i = ω_i/c in a random direction
//! (c = `propagation_speed_mps`, of the order of the sonde's speed through the air, so that the
//! spatial frequency Ω the sonde meets matches ω), the velocity direction random and normal to
//! k_i (an incompressible wave), the phase uniform. The variance given to component i is the
//! Dryden spectrum Φ(Ω) = σ²(L/π)(1 + 3(LΩ)²)/(1 + (LΩ)²)² (MIL-F-8785C) times the width of its
//! slice; finally each axis is scaled so that the long-time rms of every Cartesian component at
//! a fixed point is exactly σ (isotropic turbulence of intensity σ; the part of the spectrum
//! outside the range is not represented, so the range only shapes how σ² is spread).
//!
//! The pattern is carried by the mean wind ([`Drift`]: x is taken relative to the displacement
//! D(t) the wind has moved it by), so the temporal frequencies are those the sonde meets moving
//! through the air, as c intends, not those of its drift over the ground.

use std::any::TypeId;
use std::f64::consts::PI;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use wide::f64x4;

use super::Scalar;
use super::wind::FieldJet;

/// Parameters of the gust field. Keys of the launch config's `wind.gusts` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GustParams {
    /// Whether the wind includes gusts (default: `false`). Read by
    /// [`WindConfig::build`](super::wind::WindConfig::build); [`Gusts::sample`] ignores it.
    pub enabled: bool,
    /// Rms of each velocity component, m/s (default: `0.5`; 0.1–0.25 in stable air, 0.55–1.0 in
    /// unstable air).
    pub sigma_mps: f64,
    /// Dryden length scale L, m (default: `200.0`).
    pub length_scale_m: f64,
    /// Lowest temporal frequency, Hz (default: `0.01`).
    pub frequency_min_hz: f64,
    /// Highest temporal frequency, Hz (default: `2.0`).
    pub frequency_max_hz: f64,
    /// Number of sinusoidal components (default: `64`; at least 3 for an isotropic rms).
    pub components: usize,
    /// Rms of the vertical component relative to the horizontal ones (default: `1.0`,
    /// isotropic). Turbulence in the free atmosphere is anisotropic at the scales that move a
    /// sonde: the vertical variance is the smaller (σ_w/σ_u ≈ 0.5–0.6 in stable air, e.g.
    /// Nappo, An Introduction to Atmospheric Gravity Waves, ch. 8); scaling the vertical
    /// amplitude leaves each wave slightly compressible, which the sonde cannot tell.
    pub vertical_ratio: f64,
    /// Phase speed c of every wave, linking temporal and spatial frequency Ω = 2πf/c, m/s
    /// (default: `5.0`, a sonde's ascent rate).
    pub propagation_speed_mps: f64,
    /// Intensity aloft relative to `sigma_mps` (default: `1.0`, the same at every height).
    /// Turbulence is weaker in the stable stratosphere than in the troposphere (the anchors'
    /// 0.1–0.25 m/s for stable air against 0.55–1.0 m/s for unstable air); the gust velocity is
    /// scaled by s(z), which falls smoothly (C¹) from 1 at `aloft_from_m` to this ratio at
    /// `aloft_to_m` and holds it above.
    pub aloft_ratio: f64,
    /// Height where the intensity starts to fall towards `aloft_ratio`, m (default: `15000`).
    pub aloft_from_m: f64,
    /// Height where it reaches `aloft_ratio`, m (default: `25000`).
    pub aloft_to_m: f64,
}

impl Default for GustParams {
    fn default() -> Self {
        Self {
            enabled: false,
            sigma_mps: 0.5,
            length_scale_m: 200.0,
            frequency_min_hz: 0.01,
            frequency_max_hz: 2.0,
            components: 64,
            vertical_ratio: 1.0,
            propagation_speed_mps: 5.0,
            aloft_ratio: 1.0,
            aloft_from_m: 15_000.0,
            aloft_to_m: 25_000.0,
        }
    }
}

/// Why gust parameters were rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GustError {
    /// A parameter is outside its valid range.
    #[error("gusts.{key} = {value}: {requirement}")]
    Invalid {
        /// The parameter's key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl GustParams {
    /// Checks every parameter, naming the first one that is out of range.
    pub fn validate(&self) -> Result<(), GustError> {
        let check = |key, value: f64, ok: bool, requirement| {
            if ok {
                Ok(())
            } else {
                Err(GustError::Invalid {
                    key,
                    value,
                    requirement,
                })
            }
        };
        check(
            "sigma_mps",
            self.sigma_mps,
            self.sigma_mps.is_finite() && self.sigma_mps >= 0.0,
            "must be finite and ≥ 0",
        )?;
        check(
            "length_scale_m",
            self.length_scale_m,
            self.length_scale_m.is_finite() && self.length_scale_m > 0.0,
            "must be finite and > 0",
        )?;
        check(
            "frequency_min_hz",
            self.frequency_min_hz,
            self.frequency_min_hz.is_finite() && self.frequency_min_hz > 0.0,
            "must be finite and > 0",
        )?;
        check(
            "frequency_max_hz",
            self.frequency_max_hz,
            self.frequency_max_hz.is_finite() && self.frequency_max_hz > self.frequency_min_hz,
            "must be finite and > frequency_min_hz",
        )?;
        check(
            "components",
            self.components as f64,
            self.components >= 1,
            "must be ≥ 1",
        )?;
        check(
            "vertical_ratio",
            self.vertical_ratio,
            self.vertical_ratio.is_finite() && self.vertical_ratio >= 0.0,
            "must be finite and ≥ 0",
        )?;
        check(
            "propagation_speed_mps",
            self.propagation_speed_mps,
            self.propagation_speed_mps.is_finite() && self.propagation_speed_mps > 0.0,
            "must be finite and > 0",
        )?;
        check(
            "aloft_ratio",
            self.aloft_ratio,
            self.aloft_ratio.is_finite() && self.aloft_ratio >= 0.0,
            "must be finite and ≥ 0",
        )?;
        check(
            "aloft_from_m",
            self.aloft_from_m,
            self.aloft_from_m.is_finite(),
            "must be finite",
        )?;
        check(
            "aloft_to_m",
            self.aloft_to_m,
            self.aloft_to_m.is_finite() && self.aloft_to_m > self.aloft_from_m,
            "must be finite and > aloft_from_m",
        )
    }
}

/// The gusts' intensity by height s(z): 1 below `from_m`, `ratio` above `to_m`, a smoothstep
/// between (C¹, so Newton meets no kink).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Taper {
    ratio: f64,
    from_m: f64,
    to_m: f64,
}

impl Taper {
    const NONE: Taper = Taper {
        ratio: 1.0,
        from_m: 0.0,
        to_m: 1.0,
    };

    /// s(z), s′(z), s″(z).
    fn at(&self, z: f64) -> [f64; 3] {
        if self.ratio == 1.0 || z <= self.from_m {
            return [1.0, 0.0, 0.0];
        }
        if z >= self.to_m {
            return [self.ratio, 0.0, 0.0];
        }
        let h = self.to_m - self.from_m;
        let x = (z - self.from_m) / h;
        let d = self.ratio - 1.0;
        [
            1.0 + d * x * x * (3.0 - 2.0 * x),
            d * 6.0 * x * (1.0 - x) / h,
            d * 6.0 * (1.0 - 2.0 * x) / (h * h),
        ]
    }

    /// The jet of s(z)·G from the jet of G to `order` (see `Gusts::jet_of`), by the product
    /// rule.
    fn apply(&self, z: f64, j: FieldJet, order: u8) -> FieldJet {
        let [s, s1, s2] = self.at(z);
        if s1 == 0.0 && s == 1.0 {
            return j;
        }
        let mut out = FieldJet {
            velocity: j.velocity.map(|v| s * v),
            gradient: j.gradient.map(|r| r.map(|g| s * g)),
            time_derivative: j.time_derivative.map(|v| s * v),
            time_derivative_gradient: j.time_derivative_gradient.map(|r| r.map(|g| s * g)),
            hessian: j.hessian.map(|m| m.map(|r| r.map(|h| s * h))),
        };
        for i in 0..3 {
            out.gradient[i][2] += s1 * j.velocity[i];
            if order >= 1 {
                out.time_derivative_gradient[i][2] += s1 * j.time_derivative[i];
            }
            if order >= 2 {
                for l in 0..3 {
                    out.hessian[i][2][l] += s1 * j.gradient[i][l];
                    out.hessian[i][l][2] += s1 * j.gradient[i][l];
                }
                out.hessian[i][2][2] += s2 * j.velocity[i];
            }
        }
        out
    }
}

/// The Dryden spectrum Φ(Ω) = σ²(L/π)(1 + 3(LΩ)²)/(1 + (LΩ)²)², (m/s)² per rad/m.
pub fn dryden_spectrum(sigma_mps: f64, length_scale_m: f64, omega_radpm: f64) -> f64 {
    let lo2 = (length_scale_m * omega_radpm).powi(2);
    sigma_mps * sigma_mps * (length_scale_m / PI) * (1.0 + 3.0 * lo2) / (1.0 + lo2).powi(2)
}

/// One plane wave of a gust field: velocity `amplitude · cos(k·x − ω·t + φ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GustWave {
    /// Wave vector k, rad/m.
    pub wave_vector_radpm: [f64; 3],
    /// Angular frequency ω, rad/s.
    pub angular_frequency_radps: f64,
    /// Phase φ, rad.
    pub phase_rad: f64,
    /// Velocity amplitude (east, north, up), m/s.
    pub amplitude_mps: [f64; 3],
}

/// sin and cos of four angles, |x| < 2²⁰·π/2, to within a few 1e-16.
///
/// wide's own `sin_cos` converts to 64-bit integers for the quadrant, which plain x86-64
/// (SSE2) does not have in vector form: there it ran lane by lane and took 40 % of a gusty
/// flight. This is the same mathematics in float operations only: n = round(2x/π) by adding
/// and subtracting 1.5·2⁵², a three-part Cody–Waite reduction r = x − n·π/2 (the first part
/// has 33 significant bits, so n·P1 is exact for |n| < 2²⁰), fdlibm's minimax kernels on
/// [−π/4, π/4], and the quadrant n mod 4 as n − 4·round(n/4) ∈ {−2, …, 2}. The gust phases
/// stay below 10⁶ rad over a whole flight; the tests hold it against libm.
// The constants as published, to more digits than a double holds; each rounds to its double.
#[allow(clippy::excessive_precision)]
pub(crate) fn sin_cos4(x: f64x4) -> (f64x4, f64x4) {
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    const P1: f64 = 1.570_796_326_734_125_614_17;
    const P2: f64 = 6.077_100_506_303_965_976_6e-11;
    const P3: f64 = 2.022_266_248_711_166_455_8e-21;
    const S: [f64; 6] = [
        -1.666_666_666_666_663_243_48e-1,
        8.333_333_333_322_489_461_24e-3,
        -1.984_126_982_985_794_931_34e-4,
        2.755_731_370_707_006_767_89e-6,
        -2.505_076_025_340_686_341_95e-8,
        1.589_690_995_211_550_102_21e-10,
    ];
    const C: [f64; 6] = [
        4.166_666_666_666_660_190_37e-2,
        -1.388_888_888_887_410_957_49e-3,
        2.480_158_728_947_672_941_78e-5,
        -2.755_731_435_139_066_330_35e-7,
        2.087_572_321_298_174_827_9e-9,
        -1.135_964_755_778_819_482_65e-11,
    ];
    let sp = |v: f64| f64x4::splat(v);
    let shift = sp(SHIFT);
    let n = x.mul_add(sp(std::f64::consts::FRAC_2_PI), shift) - shift;
    let r = ((x - n * sp(P1)) - n * sp(P2)) - n * sp(P3);
    let z = r * r;
    let poly = |k: &[f64; 6]| {
        let mut p = sp(k[5]);
        for &c in k[..5].iter().rev() {
            p = p.mul_add(z, sp(c));
        }
        p
    };
    let sin_r = (r * z).mul_add(poly(&S), r);
    let cos_r = (z * z).mul_add(poly(&C), z.mul_add(sp(-0.5), sp(1.0)));
    let q = n - ((n * sp(0.25) + shift) - shift) * sp(4.0);
    let aq = q.abs();
    let odd = aq.simd_eq(sp(1.0));
    let two = aq.simd_eq(sp(2.0));
    let s = odd.select(cos_r, sin_r);
    let c = odd.select(sin_r, cos_r);
    let neg_s = two | q.simd_eq(sp(-1.0));
    let neg_c = two | q.simd_eq(sp(1.0));
    (neg_s.select(-s, s), neg_c.select(-c, c))
}

/// SIMD lanes per block of components.
const LANES: usize = 4;

/// The components as structure-of-arrays blocks of [`LANES`], the last block padded with
/// zero-amplitude waves: the field is evaluated at every string point of every Gauss point of
/// every Newton iteration, and its cosines dominate the cost of a gusty flight unless they are
/// computed four at a time.
#[derive(Debug, Clone, PartialEq)]
struct Blocks {
    k: [Vec<f64x4>; 3],
    omega: Vec<f64x4>,
    phase: Vec<f64x4>,
    amp: [Vec<f64x4>; 3],
}

impl Blocks {
    fn new(components: &[GustWave]) -> Self {
        let nb = components.len().div_ceil(LANES);
        let lane = |f: &dyn Fn(&GustWave) -> f64| -> Vec<f64x4> {
            (0..nb)
                .map(|b| {
                    f64x4::from_array(std::array::from_fn(|l| {
                        components.get(b * LANES + l).map_or(0.0, f)
                    }))
                })
                .collect()
        };
        Self {
            k: std::array::from_fn(|j| lane(&|c| c.wave_vector_radpm[j])),
            omega: lane(&|c| c.angular_frequency_radps),
            phase: lane(&|c| c.phase_rad),
            amp: std::array::from_fn(|j| lane(&|c| c.amplitude_mps[j])),
        }
    }
}

/// A point of the pattern's frame and the time, in all lanes (see `Gusts::phase_point`).
struct Phase {
    x: f64x4,
    y: f64x4,
    z: f64x4,
    minus_t: f64x4,
}

impl Phase {
    /// The phases k·(x − D(t)) − ω·t + φ of block `b`.
    #[inline(always)]
    fn of(&self, bl: &Blocks, b: usize) -> f64x4 {
        let base = bl.omega[b].mul_add(self.minus_t, bl.phase[b]);
        bl.k[2][b].mul_add(
            self.z,
            bl.k[1][b].mul_add(self.y, bl.k[0][b].mul_add(self.x, base)),
        )
    }
}

/// How far the gust pattern has been carried by the mean wind: the horizontal displacement
/// D(t) = D₀ + U·(t − t₀), continuous in time, its velocity U set anew at each step.
///
/// Turbulence is carried by the wind it is embedded in (Taylor's frozen-turbulence hypothesis):
/// a sonde drifting with a 30 m/s jet meets the eddies at the rate it moves *through the air*,
/// not at the rate it moves over the ground. Waves fixed to the ground frame made a sonde in a
/// strong wind meet them up to |U|/c times too often (16 Hz for the 2 Hz waves in a 40 m/s jet),
/// and made the air's material acceleration (∇u)·u, with u the whole wind, an artefact of that
/// drift: it shook the balloon, whose air inertia exceeds its own, far harder than the gusts'
/// own σ and frequencies give. One pattern displacement for the whole train (set from the mean
/// wind at the balloon): the train spans tens of metres, over which the mean wind differs by
/// well under 1 m/s, while a displacement varying with height would shear the pattern without
/// bound as the flight goes on.
///
/// Up to t₀ itself the rate of the step before holds (`velocity_before_mps`): a slab's end and
/// the next slab's start are the same instant, and the outputs sampled there (the air's
/// acceleration in the radio's specific force) must not depend on whether the next step was
/// taken before they were sampled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Drift {
    /// Time t₀ at which the displacement is `offset_m`, s.
    pub t0_s: f64,
    /// Displacement D₀ (east, north) at t₀, m.
    pub offset_m: [f64; 2],
    /// Its rate U (east, north) after t₀, m/s.
    pub velocity_mps: [f64; 2],
    /// Its rate up to t₀ (the step before), m/s.
    pub velocity_before_mps: [f64; 2],
}

impl Drift {
    /// The rate at `t_s` (the step before's up to t₀), m/s.
    pub fn rate(&self, t_s: f64) -> [f64; 2] {
        if t_s <= self.t0_s {
            self.velocity_before_mps
        } else {
            self.velocity_mps
        }
    }

    /// The displacement at `t_s`, m.
    pub fn at(&self, t_s: f64) -> [f64; 2] {
        let dt = t_s - self.t0_s;
        let u = self.rate(t_s);
        [
            u[0].mul_add(dt, self.offset_m[0]),
            u[1].mul_add(dt, self.offset_m[1]),
        ]
    }
}

/// A sampled gust field. Cheap to clone (the components are shared).
#[derive(Debug, Clone, PartialEq)]
pub struct Gusts {
    /// Number of components (the last block may be padded).
    len: usize,
    blocks: Arc<Blocks>,
    /// How far the mean wind has carried the pattern (none until a flight sets it).
    drift: Drift,
    /// The intensity by height.
    taper: Taper,
}

impl Gusts {
    /// A field of the given waves as they are (no spectrum, no scaling): known fields for
    /// validation, e.g. a uniform wind oscillating in time (k = 0).
    pub fn from_waves(waves: &[GustWave]) -> Self {
        Self {
            len: waves.len(),
            blocks: Arc::new(Blocks::new(waves)),
            drift: Drift::default(),
            taper: Taper::NONE,
        }
    }

    /// Samples a gust field from a seed (its own ChaCha8 stream).
    pub fn from_seed(params: &GustParams, seed: u64) -> Result<Self, GustError> {
        Self::sample(params, &mut ChaCha8Rng::seed_from_u64(seed))
    }

    /// Samples a gust field from the caller's generator.
    pub fn sample(params: &GustParams, rng: &mut ChaCha8Rng) -> Result<Self, GustError> {
        params.validate()?;
        let n = params.components;
        let ln_lo = params.frequency_min_hz.ln();
        let dln = (params.frequency_max_hz.ln() - ln_lo) / n as f64;
        let mut raw = Vec::with_capacity(n);
        for i in 0..n {
            let f_hz = (ln_lo + dln * (i as f64 + rng.random::<f64>())).exp();
            let omega_t = 2.0 * PI * f_hz;
            let omega_s = omega_t / params.propagation_speed_mps;
            let k_dir = random_unit_vector(rng);
            let v_dir = random_unit_normal(rng, k_dir);
            let phase = 2.0 * PI * rng.random::<f64>();
            // Log-stratified sampling: slice i covers dΩ ≈ Ω·dln.
            let variance = dryden_spectrum(1.0, params.length_scale_m, omega_s) * omega_s * dln;
            let a = (2.0 * variance).sqrt();
            raw.push(GustWave {
                wave_vector_radpm: k_dir.map(|c| c * omega_s),
                angular_frequency_radps: omega_t,
                phase_rad: phase,
                amplitude_mps: v_dir.map(|c| c * a),
            });
        }
        let mut scale = [0.0; 3];
        for (axis, s) in scale.iter_mut().enumerate() {
            let var: f64 = raw
                .iter()
                .map(|c| 0.5 * c.amplitude_mps[axis].powi(2))
                .sum();
            let sigma = if axis == 2 {
                params.sigma_mps * params.vertical_ratio
            } else {
                params.sigma_mps
            };
            *s = if var > 0.0 { sigma / var.sqrt() } else { 0.0 };
        }
        for c in &mut raw {
            for (a, s) in c.amplitude_mps.iter_mut().zip(scale) {
                *a *= s;
            }
        }
        Ok(Self {
            len: raw.len(),
            blocks: Arc::new(Blocks::new(&raw)),
            drift: Drift::default(),
            taper: Taper {
                ratio: params.aloft_ratio,
                from_m: params.aloft_from_m,
                to_m: params.aloft_to_m,
            },
        })
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the field has no components.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The largest wavenumber |k| of any component, rad/m (0 for a field uniform in space):
    /// the scale on which a local expansion of the field holds ([`crate::flight`]'s memo of
    /// the air's motion takes its radius from it).
    pub fn largest_wavenumber_radpm(&self) -> f64 {
        let bl = &*self.blocks;
        (0..bl.omega.len())
            .flat_map(|b| {
                let k2 =
                    bl.k[0][b] * bl.k[0][b] + bl.k[1][b] * bl.k[1][b] + bl.k[2][b] * bl.k[2][b];
                k2.to_array()
            })
            .fold(0.0, f64::max)
            .sqrt()
    }

    /// How far the mean wind has carried the pattern.
    pub fn drift(&self) -> Drift {
        self.drift
    }

    /// Sets the drift as it is (e.g. carried over to a new field that replaces this one).
    pub fn set_drift(&mut self, drift: Drift) {
        self.drift = drift;
    }

    /// From `t_s` on, the pattern is carried at `velocity_mps` (east, north), continuing from
    /// where it is at `t_s`.
    pub fn carry(&mut self, t_s: f64, velocity_mps: [f64; 2]) {
        self.drift = Drift {
            t0_s: t_s,
            offset_m: self.drift.at(t_s),
            velocity_mps,
            velocity_before_mps: self.drift.rate(t_s),
        };
    }

    /// Gust velocity (east, north, up), m/s, at `position_m` (from the launch point) and `t_s`.
    ///
    /// On dual numbers the result carries the exact first derivatives with respect to the
    /// position (the chain rule through [`Gusts::velocity_and_gradient`]); second-order parts
    /// are not propagated, as nothing evaluates the field on second-order duals.
    pub fn velocity<T: Scalar>(&self, position_m: [T; 3], t_s: f64) -> [T; 3] {
        let x = position_m.map(|p| p.re());
        if TypeId::of::<T>() == TypeId::of::<f64>() {
            // Plain values need no gradient (resolved at compile time).
            return self.velocity_value(x, t_s).map(T::from);
        }
        let (v, grad) = self.velocity_and_gradient(x, t_s);
        let dx = std::array::from_fn::<T, 3, _>(|j| position_m[j] - x[j]);
        std::array::from_fn(|i| {
            T::from(v[i]) + dx[0] * grad[i][0] + dx[1] * grad[i][1] + dx[2] * grad[i][2]
        })
    }

    /// The point (x − D(t), −t) at which [`Phase::of`] takes every block's phases, its
    /// coordinates in all lanes: once per evaluation, not once per block.
    fn phase_point(&self, x: [f64; 3], t_s: f64) -> Phase {
        let d = self.drift.at(t_s);
        Phase {
            x: f64x4::splat(x[0] - d[0]),
            y: f64x4::splat(x[1] - d[1]),
            z: f64x4::splat(x[2]),
            minus_t: f64x4::splat(-t_s),
        }
    }

    /// Gust velocity at a plain position, m/s.
    pub fn velocity_value(&self, x: [f64; 3], t_s: f64) -> [f64; 3] {
        let bl = &*self.blocks;
        let at = self.phase_point(x, t_s);
        let mut acc = [f64x4::splat(0.0); 3];
        for b in 0..bl.omega.len() {
            let (_, cos) = sin_cos4(at.of(bl, b));
            for (a, amp) in acc.iter_mut().zip(&bl.amp) {
                *a = amp[b].mul_add(cos, *a);
            }
        }
        let s = self.taper.at(x[2])[0];
        acc.map(|a| s * a.reduce_add())
    }

    /// Gust velocity at a plain position, m/s, and its gradient ∂vᵢ/∂xⱼ, 1/s.
    pub fn velocity_and_gradient(&self, x: [f64; 3], t_s: f64) -> ([f64; 3], [[f64; 3]; 3]) {
        let bl = &*self.blocks;
        let at = self.phase_point(x, t_s);
        let mut v = [f64x4::splat(0.0); 3];
        let mut g = [[f64x4::splat(0.0); 3]; 3];
        for b in 0..bl.omega.len() {
            let (sin, cos) = sin_cos4(at.of(bl, b));
            for i in 0..3 {
                let a = bl.amp[i][b];
                v[i] = a.mul_add(cos, v[i]);
                let as_ = -(a * sin);
                for (j, gij) in g[i].iter_mut().enumerate() {
                    *gij = as_.mul_add(bl.k[j][b], *gij);
                }
            }
        }
        let (v, mut g) = (
            v.map(|a| a.reduce_add()),
            g.map(|row| row.map(|a| a.reduce_add())),
        );
        let [s, s1, _] = self.taper.at(x[2]);
        if s == 1.0 && s1 == 0.0 {
            return (v, g);
        }
        for i in 0..3 {
            g[i] = g[i].map(|gij| s * gij);
            g[i][2] += s1 * v[i];
        }
        (v.map(|vi| s * vi), g)
    }
}

impl Gusts {
    /// The field's [`FieldJet`] at a plain position `x` and `t_s`: one pass of the cosines
    /// for the velocity and every derivative the air's acceleration needs; `second_order` adds
    /// the spatial Hessian (for the exact Jacobian of the convective acceleration).
    pub fn jet(&self, x: [f64; 3], t_s: f64, second_order: bool) -> FieldJet {
        if second_order {
            self.jet_of::<2>(x, t_s)
        } else {
            self.jet_of::<1>(x, t_s)
        }
    }

    /// The part of the field's [`FieldJet`] that plain values need (velocity, gradient and
    /// time derivative: the air's material acceleration); the second derivatives, which only
    /// the Jacobian needs, stay zero. A residual evaluation is most of the field's use, and
    /// this spares it over half the sums of [`Gusts::jet`]; what it computes is the jet's to
    /// the bit (the same operations in the same order).
    pub fn jet_values(&self, x: [f64; 3], t_s: f64) -> FieldJet {
        self.jet_of::<0>(x, t_s)
    }

    /// The jet to `ORDER`: 0 the values alone, 1 with ∂²v/∂t∂x, 2 also the spatial Hessian. A
    /// const parameter, so that each order compiles to its own loop without branches.
    fn jet_of<const ORDER: u8>(&self, x: [f64; 3], t_s: f64) -> FieldJet {
        self.taper
            .apply(x[2], self.pattern_jet::<ORDER>(x, t_s), ORDER)
    }

    /// [`Gusts::jet_of`] of the pattern alone, before the intensity by height.
    fn pattern_jet<const ORDER: u8>(&self, x: [f64; 3], t_s: f64) -> FieldJet {
        let bl = &*self.blocks;
        let at = self.phase_point(x, t_s);
        let z = f64x4::splat(0.0);
        let (mut v, mut vt) = ([z; 3], [z; 3]);
        let (mut g, mut gt) = ([[z; 3]; 3], [[z; 3]; 3]);
        let mut h = [[[z; 3]; 3]; 3];
        let rate = self.drift.rate(t_s);
        let (ux, uy) = (f64x4::splat(rate[0]), f64x4::splat(rate[1]));
        for b in 0..bl.omega.len() {
            let (sin, cos) = sin_cos4(at.of(bl, b));
            let k = [bl.k[0][b], bl.k[1][b], bl.k[2][b]];
            // The phase's rate −(ω + k·U) at a fixed point, the pattern carried at U.
            let w = k[1].mul_add(uy, k[0].mul_add(ux, bl.omega[b]));
            for i in 0..3 {
                let a = bl.amp[i][b];
                let (ac, as_) = (a * cos, a * sin);
                v[i] = a.mul_add(cos, v[i]);
                vt[i] += as_ * w;
                for j in 0..3 {
                    g[i][j] = (-as_).mul_add(k[j], g[i][j]);
                    if ORDER >= 1 {
                        gt[i][j] = (ac * w).mul_add(k[j], gt[i][j]);
                    }
                    if ORDER >= 2 {
                        for l in j..3 {
                            h[i][j][l] = (-ac * k[j]).mul_add(k[l], h[i][j][l]);
                        }
                    }
                }
            }
        }
        let r = |a: f64x4| a.reduce_add();
        let mut hessian = [[[0.0; 3]; 3]; 3];
        if ORDER >= 2 {
            for i in 0..3 {
                for j in 0..3 {
                    for l in j..3 {
                        hessian[i][j][l] = r(h[i][j][l]);
                        hessian[i][l][j] = hessian[i][j][l];
                    }
                }
            }
        }
        FieldJet {
            velocity: v.map(r),
            gradient: g.map(|row| row.map(r)),
            time_derivative: vt.map(r),
            time_derivative_gradient: if ORDER >= 1 {
                gt.map(|row| row.map(r))
            } else {
                [[0.0; 3]; 3]
            },
            hessian,
        }
    }
}

fn random_unit_vector(rng: &mut ChaCha8Rng) -> [f64; 3] {
    let z: f64 = rng.random_range(-1.0..1.0);
    let phi: f64 = rng.random_range(0.0..2.0 * PI);
    let r = (1.0 - z * z).sqrt();
    [r * phi.cos(), r * phi.sin(), z]
}

/// A unit vector normal to `n`, uniformly distributed around it.
fn random_unit_normal(rng: &mut ChaCha8Rng, n: [f64; 3]) -> [f64; 3] {
    // Any vector not parallel to n spans the normal plane with n × it.
    let helper = if n[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let e1 = normalize(cross(n, helper));
    let e2 = cross(n, e1);
    let psi: f64 = rng.random_range(0.0..2.0 * PI);
    let (s, c) = psi.sin_cos();
    [0, 1, 2].map(|i| c * e1[i] + s * e2[i])
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn dryden_spectrum_integrates_to_sigma_squared() {
        // (1/π)∫₀^∞ (1 + 3x²)/(1 + x²)² dx = (π/4 + 3π/4)/π = 1: the one-sided spectrum carries
        // all of σ². Checked by quadrature so a typo in the formula cannot hide.
        let (sigma, l) = (0.7, 150.0);
        let mut integral = 0.0;
        let n = 2_000_000;
        let x_max = 2000.0;
        for i in 0..n {
            let x = (i as f64 + 0.5) * x_max / n as f64;
            integral += dryden_spectrum(sigma, l, x / l) * (x_max / n as f64) / l;
        }
        // Tail beyond x_max behaves like 3/(π x²)·L·σ²/L → 3σ²/(π x_max).
        integral += 3.0 * sigma * sigma / (PI * x_max);
        assert!(
            (integral - sigma * sigma).abs() < 1e-4 * sigma * sigma,
            "{integral}"
        );
    }

    #[test]
    fn derivative_in_position_matches_finite_difference() {
        let tapered = GustParams {
            aloft_ratio: 0.2,
            aloft_from_m: 500.0,
            aloft_to_m: 1500.0,
            ..GustParams::default()
        };
        for (g, axis) in [GustParams::default(), tapered]
            .iter()
            .flat_map(|p| (0..3).map(move |axis| (Gusts::from_seed(p, 3).unwrap(), axis)))
        {
            let p = [12.0, -40.0, 800.0];
            let mut pd = p.map(Dual64::from_re);
            pd[axis] = pd[axis].derivative();
            let v = g.velocity(pd, 17.3);
            let h = 1e-4;
            let (mut a, mut b) = (p, p);
            a[axis] += h;
            b[axis] -= h;
            let (va, vb) = (g.velocity(a, 17.3), g.velocity(b, 17.3));
            for c in 0..3 {
                let fd = (va[c] - vb[c]) / (2.0 * h);
                assert!(
                    (v[c].eps - fd).abs() < 1e-6,
                    "d v{c}/d x{axis}: {} vs {fd}",
                    v[c].eps
                );
            }
        }
    }

    /// The field as the plain sum of its waves, one libm cosine each.
    fn reference_velocity(g: &Gusts, x: [f64; 3], t: f64) -> [f64; 3] {
        let mut v = [0.0; 3];
        let bl = &*g.blocks;
        for i in 0..g.len() {
            let at = |lanes: &[f64x4]| lanes[i / LANES].to_array()[i % LANES];
            let k = [at(&bl.k[0]), at(&bl.k[1]), at(&bl.k[2])];
            let phase = x[0] * k[0] + x[1] * k[1] + x[2] * k[2] + at(&bl.phase) - at(&bl.omega) * t;
            for (vi, amp) in v.iter_mut().zip(&bl.amp) {
                *vi += at(amp) * phase.cos();
            }
        }
        v
    }

    #[test]
    fn four_lane_sine_and_cosine_match_libm() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            // Small angles, quadrant edges, and the range of a whole flight's phases.
            let span = [1.0, 10.0, 1e3, 1e6][k % 4];
            let x: [f64; 4] = std::array::from_fn(|l| match (k + l) % 7 {
                0 => std::f64::consts::FRAC_PI_4 * (k as f64 - 10_000.0),
                _ => rng.random_range(-span..span),
            });
            let (s, c) = sin_cos4(f64x4::from_array(x));
            for (l, xl) in x.iter().enumerate() {
                worst = worst
                    .max((s.to_array()[l] - xl.sin()).abs())
                    .max((c.to_array()[l] - xl.cos()).abs());
            }
        }
        assert!(worst < 1e-15, "largest difference from libm {worst:e}");
    }

    #[test]
    fn four_lane_evaluation_matches_the_plain_sum() {
        // 61 components: the last block is padded.
        let p = GustParams {
            components: 61,
            ..GustParams::default()
        };
        let g = Gusts::from_seed(&p, 11).unwrap();
        let mut worst = 0.0f64;
        for (x, t) in [
            ([0.0, 0.0, 0.0], 0.0),
            ([12.0, -40.0, 800.0], 17.3),
            ([-3.1e4, 5.2e4, 3.1e4], 5400.25),
        ] {
            let r = reference_velocity(&g, x, t);
            let (v, _) = g.velocity_and_gradient(x, t);
            let w = g.velocity_value(x, t);
            for c in 0..3 {
                worst = worst.max((v[c] - r[c]).abs()).max((w[c] - r[c]).abs());
            }
        }
        assert!(worst < 1e-12, "largest difference {worst:e} m/s");
    }

    #[test]
    fn vertical_ratio_scales_only_the_vertical_rms() {
        let p = GustParams {
            vertical_ratio: 0.4,
            ..GustParams::default()
        };
        let g = Gusts::from_seed(&p, 5).unwrap();
        let rms = |axis: usize| {
            let amp = &g.blocks.amp[axis];
            amp.iter()
                .map(|a| a.to_array().iter().map(|x| 0.5 * x * x).sum::<f64>())
                .sum::<f64>()
                .sqrt()
        };
        for (axis, want) in [(0, 0.5), (1, 0.5), (2, 0.2)] {
            assert!(
                (rms(axis) - want).abs() < 1e-12,
                "axis {axis}: {}",
                rms(axis)
            );
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let p = GustParams {
            frequency_max_hz: 0.001,
            ..GustParams::default()
        };
        let e = Gusts::from_seed(&p, 1).unwrap_err();
        assert!(e.to_string().contains("frequency_max_hz"), "{e}");
    }
}
