//! Pure physical models of the flight's surroundings: the air, drag laws, wind and gusts, and
//! the balloon's gas.
//!
//! # Layout
//! - [`atmosphere`]: US Standard Atmosphere 1976 (0–86 km) and g(z), or a constant atmosphere.
//! - [`drag`]: drag coefficients by Reynolds number (sphere, empirical balloon law, constant,
//!   cylinder in cross-flow for the string).
//! - [`wind`]: the mean wind ([`wind::Wind`]): calm, the paper's polynomial (15), a default
//!   whole-flight profile, a table profile; optional gusts; the air's own acceleration
//!   (∂u/∂t and Du/Dt = ∂u/∂t + (∇u)·u) for the inertial forces of the air.
//! - [`gust`]: the paper's random gust component, amplitudes shaped by a Dryden spectrum.
//! - [`vertical`]: vertical air motion, turbulence with intensity by height and gravity waves.
//! - [`wake`]: the balloon's wake-induced path oscillation at its Strouhal frequency.
//! - [`balloon`]: gas fill, expansion by the ideal gas law against the air and the latex film's
//!   Mooney–Rivlin superpressure, burst.
//!
//! Everything that depends on the position is generic over a [`Scalar`], so the flight model
//! can evaluate it on dual numbers and obtain exact derivatives. Nothing here does I/O or reads a
//! clock; randomness comes only from a seed.

pub mod atmosphere;
pub mod balloon;
pub mod drag;
pub mod gust;
pub mod vertical;
pub mod wake;
pub mod wind;

/// The scalar the models are evaluated on: `f64` or a `num_dual` dual number over `f64`
/// (`Dual64`, `DualSVec64<N>`, `HyperDual64`, …).
///
/// In num-dual 0.15 the trait is `num_dual::DualNum` with an associated `Primitive` type (it is
/// not generic over the float), so the bound is `DualNum<Primitive = f64> + Copy`; this alias
/// names it once. Any type meeting that bound is a `Scalar` (blanket impl). `'static` lets a
/// model tell plain `f64` from a dual at compile time (`TypeId`) and skip derivative work.
pub trait Scalar: num_dual::DualNum<Primitive = f64> + Copy + 'static {}

impl<T: num_dual::DualNum<Primitive = f64> + Copy + 'static> Scalar for T {}

/// A standard normal draw (Box–Muller; one of the pair is used, so each draw takes two
/// uniforms and the stream stays simple to reason about).
pub(crate) fn normal(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rand::RngExt::random::<f64>(rng); // (0, 1]
    let u2: f64 = rand::RngExt::random(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
