//! Drag coefficients by Reynolds number: the smooth sphere, the empirical sounding-balloon law,
//! a constant, and the circular cylinder in cross-flow (the string's normal drag).
//!
//! Every law is continuous in Re and finite at Re → 0: below a small floor the coefficient is
//! held at its value at the floor, so the drag force ½ρAC_D|u|u still goes to zero with u (as
//! u², not as Stokes' u, which is irrelevant at the speeds involved) and never divides by zero.

use serde::Deserialize;

use super::Scalar;

/// Reynolds number below which the sphere law is held constant. At this Re, for a 1.4 m balloon
/// the relative speed is about 1e-8 m/s: the force there is nil either way.
pub const SPHERE_RE_FLOOR: f64 = 1e-3;
/// Upper end of the Morrison (2013) correlation; above it the coefficient is held at its value
/// at 1e6 (0.141) rather than letting the Re^0.8 term run away.
pub const SPHERE_RE_CEILING: f64 = 1e6;
/// Range of the cylinder correlation 1 + 10·Re^(−2/3); outside it Re is clamped (so C_D is 11
/// below Re = 1 and ≈ 1.003 above Re = 2e5).
pub const CYLINDER_RE_RANGE: (f64, f64) = (1.0, 2e5);

/// Empirical balloon law: C_D below the transition.
pub const BALLOON_CD_SUBCRITICAL: f64 = 0.425;
/// Empirical balloon law: C_D above the transition.
pub const BALLOON_CD_SUPERCRITICAL: f64 = 0.225;
/// Empirical balloon law: Reynolds number where C_D starts to fall from the sub-critical level.
pub const BALLOON_RE_TRANSITION: f64 = 1.74e5;
/// Empirical balloon law: ratio of the Reynolds numbers where the fall ends and where it
/// starts (the fall ends at 6.96e5).
///
/// The fitted law of the anchors falls linearly over ΔRe = 0.36e5 after 3.3e5: the drag force
/// ½ρAC_D·u² ∝ C_D·Re² then falls by a third as the speed rises, so the terminal speed is
/// bistable. Spread over a factor r in Re as a smoothstep in (ln Re, ln C_D), the steepest
/// slope is d ln C_D/d ln Re = −1.5·ln(0.425/0.225)/ln r; the force rises with speed while
/// that stays above −2 (r > 1.61). r = 4 (−0.69) also keeps the speed's answer to the falling
/// density smooth: the climb changes by less than 0.4 m/s per km across the transition. The
/// transition keeps the old fit's geometric centre (3.48e5).
pub const BALLOON_RE_TRANSITION_RATIO: f64 = 4.0;

/// Drag coefficient of a body as a function of its Reynolds number Re = ρ|u|D/μ.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(try_from = "DragLawConfig")]
pub enum DragLaw {
    /// Smooth sphere, the curve the paper takes from Schlichting's *Boundary-Layer Theory*, in
    /// the closed form of Morrison (2013), *An Introduction to Fluid Mechanics*, valid for
    /// Re < 1e6:
    /// `C_D = 24/Re + 2.6(Re/5)/(1 + (Re/5)^1.52) + 0.411(Re/2.63e5)^−7.94/(1 + (Re/2.63e5)^−8)
    /// + Re^0.80/4.61e5`.
    ///
    /// It has the drag crisis (C_D ≈ 0.09 just above 4e5), across which the drag force falls as
    /// the speed rises: a balloon may not fly with it (see [`DragLaw::BALLOON_LAWS`]); it is
    /// the paper's reference curve.
    Sphere,
    /// Empirical law fitted to sounding-balloon flights: 0.425 sub-critical, 0.225
    /// super-critical (scatter ±0.05), with a smooth (C¹) fall between Re = 1.74e5 and 6.96e5
    /// along which the drag force still rises with speed (see [`BALLOON_RE_TRANSITION_RATIO`]).
    /// The default.
    #[default]
    Balloon,
    /// A constant coefficient.
    Constant {
        /// The drag coefficient, dimensionless.
        cd: f64,
    },
}

/// The config form of [`DragLaw`]: `{law: sphere|balloon}` or `{law: constant, cd: 0.27}`.
/// (A tagged enum would let stray keys pass on the unit variants.)
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct DragLawConfig {
    law: DragLawKind,
    cd: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum DragLawKind {
    Sphere,
    Balloon,
    Constant,
}

impl TryFrom<DragLawConfig> for DragLaw {
    type Error = String;

    fn try_from(c: DragLawConfig) -> Result<Self, String> {
        match (c.law, c.cd) {
            (DragLawKind::Constant, Some(cd)) if cd.is_finite() && cd >= 0.0 => {
                Ok(Self::Constant { cd })
            }
            (DragLawKind::Constant, Some(cd)) => Err(format!("cd = {cd}: must be finite and ≥ 0")),
            (DragLawKind::Constant, None) => Err("law = constant needs cd".into()),
            (law, Some(cd)) => Err(format!("cd = {cd} is only for law = constant, not {law:?}")),
            (DragLawKind::Sphere, None) => Ok(Self::Sphere),
            (DragLawKind::Balloon, None) => Ok(Self::Balloon),
        }
    }
}

impl DragLaw {
    /// The laws a balloon may fly with (any constant coefficient stands for the constant law):
    /// those whose drag force rises with speed. The smooth sphere's drag crisis lowers the
    /// force by about half between Re 2.5e5 and 3.5e5, so its terminal speed is not unique.
    pub const BALLOON_LAWS: [DragLaw; 2] = [DragLaw::Balloon, DragLaw::Constant { cd: 0.0 }];

    /// Whether a balloon may fly with this law (see [`DragLaw::BALLOON_LAWS`]).
    pub fn is_balloon_law(&self) -> bool {
        !matches!(self, Self::Sphere)
    }

    /// The drag coefficient at Reynolds number `reynolds` (≥ 0).
    pub fn cd<T: Scalar>(&self, reynolds: T) -> T {
        match *self {
            Self::Sphere => sphere_cd(reynolds),
            Self::Balloon => balloon_cd(reynolds),
            Self::Constant { cd } => T::from(cd),
        }
    }
}

fn sphere_cd<T: Scalar>(reynolds: T) -> T {
    let r = reynolds.re();
    if r <= SPHERE_RE_FLOOR {
        return T::from(morrison(SPHERE_RE_FLOOR));
    }
    if r >= SPHERE_RE_CEILING {
        return T::from(morrison(SPHERE_RE_CEILING));
    }
    morrison(reynolds)
}

fn morrison<T: Scalar>(re: T) -> T {
    let stokes = re.recip() * 24.0;
    let a = re / 5.0;
    let intermediate = a * 2.6 / (a.powf(1.52) + 1.0);
    let b = re / 2.63e5;
    let crisis = b.powf(-7.94) * 0.411 / (b.powf(-8.0) + 1.0);
    let turbulent = re.powf(0.80) / 4.61e5;
    stokes + intermediate + crisis + turbulent
}

fn balloon_cd<T: Scalar>(reynolds: T) -> T {
    let r = reynolds.re();
    let end = BALLOON_RE_TRANSITION * BALLOON_RE_TRANSITION_RATIO;
    if r <= BALLOON_RE_TRANSITION {
        T::from(BALLOON_CD_SUBCRITICAL)
    } else if r >= end {
        T::from(BALLOON_CD_SUPERCRITICAL)
    } else {
        // Smoothstep 3x² − 2x³ of x = ln(Re/Re₁)/ln r between the levels' logarithms: C¹ at
        // both ends, steepest in the middle.
        let x = (reynolds / BALLOON_RE_TRANSITION).ln() / BALLOON_RE_TRANSITION_RATIO.ln();
        let s = x * x * (x * -2.0 + 3.0);
        let drop = (BALLOON_CD_SUPERCRITICAL / BALLOON_CD_SUBCRITICAL).ln();
        (s * drop).exp() * BALLOON_CD_SUBCRITICAL
    }
}

/// Normal drag coefficient of a long circular cylinder in cross-flow (the string), by the
/// Reynolds number on its diameter: C_D ≈ 1 + 10·Re^(−2/3) (White, *Fluid Mechanics*), fitted
/// for 1 < Re < 2e5; Re is clamped to that range (see [`CYLINDER_RE_RANGE`]).
pub fn cylinder_normal_cd<T: Scalar>(reynolds: T) -> T {
    let (lo, hi) = CYLINDER_RE_RANGE;
    let r = reynolds.re();
    let re = if r <= lo {
        T::from(lo)
    } else if r >= hi {
        T::from(hi)
    } else {
        reynolds
    };
    re.powf(-2.0 / 3.0) * 10.0 + 1.0
}

/// Reynolds number ρ·|u|·D/μ of a body of size `diameter_m` moving at `speed_mps` relative to air.
pub fn reynolds<T: Scalar>(density_kgpm3: T, speed_mps: T, diameter_m: T, viscosity_pas: T) -> T {
    density_kgpm3 * speed_mps * diameter_m / viscosity_pas
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn every_law_is_continuous_and_finite_down_to_zero() {
        for law in [
            DragLaw::Sphere,
            DragLaw::Balloon,
            DragLaw::Constant { cd: 0.3 },
        ] {
            let mut prev = law.cd(0.0_f64);
            assert!(prev.is_finite(), "{law:?} at Re = 0");
            // Log-spaced sweep; neighbouring values must not jump.
            for i in 1..=20_000 {
                let re = 10f64.powf(-6.0 + 13.0 * i as f64 / 20_000.0);
                let cd = law.cd(re);
                assert!(cd.is_finite() && cd > 0.0, "{law:?} at Re = {re}: {cd}");
                assert!(
                    (cd - prev).abs() <= 0.02 * prev.max(cd) + 1e-12,
                    "{law:?} jumps at {re}"
                );
                prev = cd;
            }
        }
        let mut prev = cylinder_normal_cd(0.0_f64);
        for i in 1..=20_000 {
            let re = 10f64.powf(-6.0 + 13.0 * i as f64 / 20_000.0);
            let cd = cylinder_normal_cd(re);
            assert!((cd - prev).abs() <= 0.02 * prev, "cylinder jumps at {re}");
            prev = cd;
        }
    }

    /// Issue 9: the drag force ½ρA·C_D·u² ∝ C_D(Re)·Re² at fixed air and size must rise with
    /// speed for every balloon drag law offered, or the terminal speed is not unique.
    #[test]
    fn every_balloon_drag_law_gives_a_force_rising_with_speed_over_re_1e3_to_1e7() {
        for law in DragLaw::BALLOON_LAWS.map(|l| match l {
            DragLaw::Constant { .. } => DragLaw::Constant { cd: 0.27 },
            l => l,
        }) {
            let force = |re: f64| law.cd(re) * re * re;
            let n = 100_000;
            let mut prev = force(1e3);
            let mut worst = f64::INFINITY;
            for i in 1..=n {
                let re = 10f64.powf(3.0 + 4.0 * i as f64 / n as f64);
                let f = force(re);
                worst = worst.min(f / prev);
                assert!(f > prev, "{law:?}: force falls at Re = {re:.4e}");
                prev = f;
                // The local slope too (dual numbers): d ln(C_D·Re²)/d ln Re > 0.
                let d = law.cd(Dual64::from_re(re).derivative());
                assert!(2.0 + re * d.eps / d.re > 0.0, "{law:?} at Re = {re:.4e}");
            }
            println!("{law:?}: smallest ratio of neighbouring forces {worst:.6}");
        }
        // Why the smooth sphere is not offered for a balloon: its drag crisis.
        let f = |re: f64| DragLaw::Sphere.cd(re) * re * re;
        assert!(
            f(3.5e5) < f(2.5e5),
            "the sphere's crisis no longer lowers the force"
        );
    }

    #[test]
    fn balloon_law_keeps_the_fitted_levels_and_is_c1() {
        let end = BALLOON_RE_TRANSITION * BALLOON_RE_TRANSITION_RATIO;
        assert_eq!(balloon_cd(BALLOON_RE_TRANSITION * 0.99), 0.425);
        assert_eq!(balloon_cd(end * 1.01), 0.225);
        for re in [BALLOON_RE_TRANSITION, end] {
            for side in [1.0 - 1e-9, 1.0 + 1e-9] {
                let d = balloon_cd(Dual64::from_re(re * side).derivative()).eps;
                assert!(d.abs() < 1e-12, "slope {d} at Re = {re}");
            }
        }
    }

    #[test]
    fn dual_derivative_matches_finite_difference() {
        for re in [50.0, 3e3, 1e5, 3.5e5, 8e5] {
            for law in [DragLaw::Sphere, DragLaw::Balloon] {
                let d = law.cd(Dual64::from_re(re).derivative()).eps;
                let h = re * 1e-6;
                let fd = (law.cd(re + h) - law.cd(re - h)) / (2.0 * h);
                assert!(
                    (d - fd).abs() <= 1e-5 * fd.abs() + 1e-14,
                    "{law:?} at {re}: {d} vs {fd}"
                );
            }
            let d = cylinder_normal_cd(Dual64::from_re(re.min(1e5)).derivative()).eps;
            let h = re.min(1e5) * 1e-6;
            let fd = (cylinder_normal_cd(re.min(1e5) + h) - cylinder_normal_cd(re.min(1e5) - h))
                / (2.0 * h);
            assert!((d - fd).abs() <= 1e-5 * fd.abs(), "cylinder at {re}");
        }
    }
}
