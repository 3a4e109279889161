//! The ball–string–radio system as a [`SecondOrderSystem`]: coordinates, residual, exact
//! derivatives by dual numbers with banded seeding.

use super::air::AirField;
use super::descent::Descent;
use super::params::{BallModel, FlightParams, StringParams};
use super::train::PayloadParams;
use crate::physics::Scalar;
use crate::physics::atmosphere::Air;
use crate::physics::balloon::Balloon;
use crate::physics::drag::{DragLaw, cylinder_normal_cd, reynolds};
use crate::solver::{BandMatrix, Kinematics, Linearization, SecondOrderSystem, SystemError};
use nalgebra::{Matrix3, Quaternion, Vector3, Vector4};
use num_dual::{Derivative, Dual64, DualSVec64};

/// |a| regularised at zero so that derivatives stay finite (1 µm/s).
#[inline]
fn norm_reg<T: Scalar>(a: &Vector3<T>) -> T {
    (a.dot(a) + 1e-12).sqrt()
}

/// The Euler parameters ε = (ε1, ε2, ε3, ε4) at `s[i..i + 4]` as the quaternion
/// ε4 + ε1·i + ε2·j + ε3·k (nalgebra stores a quaternion's coordinates in this order).
pub(crate) fn euler<T: Scalar>(s: &[T], i: usize) -> Quaternion<T> {
    Quaternion::from_vector(Vector4::from_column_slice(&s[i..i + 4]))
}

/// a·b summed in coordinate order, as the normalisation row has always summed it: nalgebra's
/// `dot` adds a 4-vector pairwise (see [`axis_bilinear`] on why the order is held).
fn dot_in_order<T: Scalar>(a: &Quaternion<T>, b: &Quaternion<T>) -> T {
    a.coords.component_mul(&b.coords).sum()
}

/// The symmetric bilinear form B with T·e3 = B(ε, ε) (third column of eq. 2): the vector part
/// of ½·(a ⊗ e3 ⊗ b̄ + b ⊗ e3 ⊗ ā), which is the quadratic form of eq. 2 also for |ε| ≠ 1, as
/// inside a slab.
///
/// Written out rather than as nalgebra's quaternion products (a test holds the two equal):
/// the products add the same terms in another order, and the radio's snatch on the string
/// after the burst is so sensitive to round-off that with the products (here and in
/// [`e_times`]) and nalgebra's pairwise sums for ε·ε its peak specific force at Δt = 0.1, 0.05
/// and 0.025 s went from 90, 65, 62 to 146, 93, 156 m/s² (tests/flight_physics.rs,
/// `radio_peak_specific_force_over_burst_plus_minus_30_s_converges_with_the_step`; that was
/// before the line's material damping).
fn axis_bilinear<T: Scalar>(a: &Quaternion<T>, b: &Quaternion<T>) -> Vector3<T> {
    let ([a1, a2, a3, a4], [b1, b2, b3, b4]): ([T; 4], [T; 4]) = (a.coords.into(), b.coords.into());
    Vector3::new(
        a1 * b3 + a3 * b1 + a2 * b4 + a4 * b2,
        a2 * b3 + a3 * b2 - a1 * b4 - a4 * b1,
        -a1 * b1 - a2 * b2 + a3 * b3 + a4 * b4,
    )
}

/// The symmetry axis T_i3 = T(ε)·e3 (eq. 2).
pub(crate) fn symmetry_axis<T: Scalar>(e: &Quaternion<T>) -> Vector3<T> {
    axis_bilinear(e, e)
}

/// The symmetry axis T_i3 and its first two time derivatives.
pub(crate) fn axis<T: Scalar>(
    e: &Quaternion<T>,
    ed: &Quaternion<T>,
    edd: &Quaternion<T>,
) -> [Vector3<T>; 3] {
    let two = T::from(2.0);
    let d = axis_bilinear(e, ed) * two;
    let dd = axis_bilinear(e, edd) * two + axis_bilinear(ed, ed) * two;
    [symmetry_axis(e), d, dd]
}

/// ω = 2·E(ε)·ε̇ (first three rows of eq. 3), the vector part of 2·ε̇ ⊗ ε̄, and 2·E(ε)·ε̈;
/// written out in the order of eq. 3 (see [`axis_bilinear`]).
pub(crate) fn e_times<T: Scalar>(e: &Quaternion<T>, x: &Quaternion<T>) -> Vector3<T> {
    let ([e1, e2, e3, e4], [x1, x2, x3, x4]): ([T; 4], [T; 4]) = (e.coords.into(), x.coords.into());
    Vector3::new(
        (e4 * x1 - e3 * x2 + e2 * x3 - e1 * x4) * 2.0,
        (e3 * x1 + e4 * x2 - e1 * x3 - e2 * x4) * 2.0,
        (-e2 * x1 + e1 * x2 + e4 * x3 - e3 * x4) * 2.0,
    )
}

/// Rotation matrix T(ε) of eq. 2 (body → inertial), f64: v ↦ ε ⊗ v ⊗ ε̄, column by column.
pub fn rotation(e: &Quaternion<f64>) -> Matrix3<f64> {
    let column = |v: Vector3<f64>| (e * Quaternion::from_imag(v) * e.conjugate()).imag();
    Matrix3::from_columns(&[
        column(Vector3::x()),
        column(Vector3::y()),
        column(Vector3::z()),
    ])
}

/// Width δ of the strain band above zero in which the tension-only law S = EA·max(ε, 0) is
/// replaced by the C¹ toe S = EA·ε²/(2δ), continued by S = EA·(ε − δ/2) for ε ≥ δ.
///
/// The string stays tension-only (S = 0 for ε ≤ 0) and its stiffness rises smoothly from 0 to
/// EA over the toe. The kink of the exact law (a slack element has no stiffness) makes Newton
/// chatter between taut and slack states while the short string jerks at the start of the
/// payout: slabs were rejected down to 1e-4 s, thousands of times. 5e-4 of strain is 0.98 N of
/// tension with EA = 3900 N (about the radio's weight); the offset δ/2 lengthens a taut string
/// by 2.5e-4 of its length (12 mm on 50 m).
pub const STRING_STRAIN_SMOOTHING: f64 = 5e-4;

/// Tension-only axial law of the string, C¹ (see [`STRING_STRAIN_SMOOTHING`]), N.
pub fn string_tension<T: Scalar>(strain: T, axial_stiffness_n: f64) -> T {
    let d = STRING_STRAIN_SMOOTHING;
    let e = strain.re();
    if e >= d {
        (strain - d * 0.5) * axial_stiffness_n
    } else if e > 0.0 {
        strain * strain * (axial_stiffness_n / (2.0 * d))
    } else {
        T::from(0.0)
    }
}

/// Tangent axial stiffness dT/dε of [`string_tension`], N: zero when slack, rising over the
/// toe, EA when taut. The material damping is proportional to it, so a slack line is undamped.
pub fn string_stiffness<T: Scalar>(strain: T, axial_stiffness_n: f64) -> T {
    let d = STRING_STRAIN_SMOOTHING;
    let e = strain.re();
    if e >= d {
        T::from(axial_stiffness_n)
    } else if e > 0.0 {
        strain * (axial_stiffness_n / d)
    } else {
        T::from(0.0)
    }
}

/// Damping ratio of the axial mode of angular frequency ω (rad/s) under the line's
/// stiffness-proportional damping β (s): ζ = βω/2.
///
/// Why the line is damped at all: after burst the line hangs at under 1 N, in the toe of
/// [`string_tension`], and the burst's snap rings along it (its half-wave at πc/L ≈ 175 rad/s
/// on the default 50 m line, c = √(EA/μ) ≈ 2.8 km/s) with the elements passing in and out of
/// slack. The scheme dissipates such modes at the nominal slab but resolves them once Newton's
/// failures in the toe have shortened it, and the undamped ring then kept the slabs at
/// 5–40 ms for 300 s of descent. A polymer line's internal friction kills that ring in
/// a few cycles; with the default β = 1 ms the half-wave gets ζ ≈ 0.09 and the element-scale
/// modes (≈ 2000 rad/s) are overdamped, while the radio's bounce on the line (√(EA/L/m) ≈
/// 18 rad/s) keeps ζ < 0.01: the snatch the flaggers see is not smoothed away.
pub fn string_damping_ratio(damping_s: f64, omega_radps: f64) -> f64 {
    0.5 * damping_s * omega_radps
}

/// Position, velocity and acceleration of a point.
type PointK<T> = [Vector3<T>; 3];

/// An element's line, rest length (m) and rest length's rate (m/s, nonzero during payout).
type ElementLine<'a> = (&'a StringParams, f64, f64);

/// The per-instant constants of the chain: the top line's share, the only one that changes.
struct InstantParts {
    /// Lumped masses of the top line: its lower end's half element, an interior node's
    /// element, the ball with the coil and its half element (kg).
    mass: [f64; 3],
    /// Their rates (kg/s).
    rate: [f64; 3],
    /// The top line's element rest length a(t)/N (m).
    l0: f64,
    /// Its rate ȧ(t)/N during payout (m/s).
    l0_rate: f64,
}

fn get3<T: Scalar>(s: &[T], i: usize) -> Vector3<T> {
    Vector3::from_column_slice(&s[i..i + 3])
}
fn get7<T: Copy>(s: &[T], i: usize) -> [T; 7] {
    std::array::from_fn(|k| s[i + k])
}

/// A body's centre kinematics, axis, and attachment-point kinematics.
pub(crate) struct BodyK<T> {
    x: Vector3<T>,
    xd: Vector3<T>,
    xdd: Vector3<T>,
    e: Quaternion<T>,
    ed: Quaternion<T>,
    edd: Quaternion<T>,
    axis: [Vector3<T>; 3],
    p: PointK<T>,
}

/// Kinematics of body `b` from its seven coordinates (x, ε) and their rates.
fn body_kinematics<T: Scalar>(b: &Body, q: [T; 7], v: [T; 7], a: [T; 7]) -> BodyK<T> {
    let (x, xd, xdd) = (get3(&q, 0), get3(&v, 0), get3(&a, 0));
    let (e, ed, edd) = (euler(&q, 3), euler(&v, 3), euler(&a, 3));
    let ax = axis(&e, &ed, &edd);
    let off = T::from(b.attach);
    let p = [x + ax[0] * off, xd + ax[1] * off, xdd + ax[2] * off];
    BodyK {
        x,
        xd,
        xdd,
        e,
        ed,
        edd,
        axis: ax,
        p,
    }
}

/// Dual numbers with values `vals` seeded as directions `first..first + K` of N.
fn seeded<const N: usize, const K: usize>(vals: [f64; K], first: usize) -> [DualSVec64<N>; K] {
    std::array::from_fn(|k| DualSVec64::<N>::from_re(vals[k]).derivative(first + k))
}

/// A point's kinematics on dual numbers seeded as directions `first..first + 9` of N.
fn seeded_point<const N: usize>(x: &PointK<f64>, first: usize) -> PointK<DualSVec64<N>> {
    std::array::from_fn(|k| {
        Vector3::from_fn(|c, _| DualSVec64::<N>::from_re(x[k][c]).derivative(first + 3 * k + c))
    })
}

/// The kinematics (x, ẋ, ẍ) of the chain point at coordinate i.
fn point<T: Scalar>(q: &[T], v: &[T], a: &[T], i: usize) -> PointK<T> {
    [get3(q, i), get3(v, i), get3(a, i)]
}

/// Which (global coordinate, kind 0 = q, 1 = q̇, 2 = q̈) each of N local directions is: groups
/// (first coordinate, count, kinds bit mask), kinds in the order q, q̇, q̈ within a group.
fn layout<const N: usize>(groups: &[(usize, usize, u8)]) -> [(usize, u8); N] {
    let mut out = [(0, 0); N];
    let mut j = 0;
    for &(start, len, kinds) in groups {
        for kind in 0..3u8 {
            if kinds & (1 << kind) != 0 {
                for c in 0..len {
                    out[j] = (start + c, kind);
                    j += 1;
                }
            }
        }
    }
    assert_eq!(j, N, "layout covers every direction");
    out
}

/// Adds sign·∂x/∂(direction j) to row `row` of the matrix of direction j's kind.
fn scatter<const N: usize>(
    d: &mut Linearization,
    row: usize,
    x: &DualSVec64<N>,
    sign: f64,
    cols: &[(usize, u8); N],
) {
    if let Some(g) = &x.eps.0 {
        for (j, &(col, kind)) in cols.iter().enumerate() {
            let v = g[j];
            if v != 0.0 {
                let m = match kind {
                    0 => &mut d.k,
                    1 => &mut d.c,
                    _ => &mut d.m,
                };
                m.add(row, col, sign * v);
            }
        }
    }
}

/// Adds sign·jac[j] to row `row` for each local direction j (see [`layout`]).
fn scatter_row<const N: usize>(
    d: &mut Linearization,
    row: usize,
    jac: &[f64; N],
    sign: f64,
    cols: &[(usize, u8); N],
) {
    for (&v, &(col, kind)) in jac.iter().zip(cols) {
        if v != 0.0 {
            let m = match kind {
                0 => &mut d.k,
                1 => &mut d.c,
                _ => &mut d.m,
            };
            m.add(row, col, sign * v);
        }
    }
}

/// One rigid body's fixed properties.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Body {
    pub inertia: f64,
    /// Signed attachment offset along T e3 (+ radio: above; − ball: below).
    pub attach: f64,
    pub aero_offset: f64,
    pub kappa: f64,
    pub added_mass_kg: f64,
}

/// The assembled system at the current wind; cheap to clone.
#[derive(Debug, Clone)]
pub struct FlightSystem {
    pub(crate) params: FlightParams,
    /// The wind, with the memo of its jets at the train's sites.
    pub(crate) air: AirField,
    pub(crate) balloon: Option<Balloon>,
    pub(crate) radio: Body,
    pub(crate) ball: Body,
    /// Envelope, gas, unwinder and the whole string, kg: the ball's mass before any string
    /// leaves it (the paid-out string is subtracted as it leaves).
    pub(crate) ball_mass0: f64,
    pub(crate) n_el: usize,
    /// After the burst: the top body without gas, its remnant and parachute.
    pub(crate) descent: Option<Descent>,
    /// The lines, bottom (radio) first; the last is `params.string`, the one that pays out.
    pub(crate) lines: Vec<StringParams>,
    /// Which line each element belongs to, radio end first.
    pub(crate) element_line: Vec<usize>,
    /// Fixed lumped mass of each chain point (radio, nodes, ball) besides the top line's
    /// share: the radio's own mass, the lower lines' elements, the payloads (kg).
    pub(crate) point_base_mass: Vec<f64>,
    /// The payload lumped at each chain point, if any.
    pub(crate) point_payload: Vec<Option<PayloadParams>>,
    /// The chain point at the top line's lower end (0: the radio).
    pub(crate) top_first: usize,
    /// The balloon's wake force, if on (a function of the ball's state: exact Jacobian).
    pub(crate) wake: Option<crate::physics::wake::Wake>,
    /// The broken string element, once the line has broken ([`super::failure`]).
    pub(crate) line_break: Option<super::failure::LineBreak>,
    /// After the radio's touchdown: the ground under the train, the radio held
    /// ([`super::ground`]).
    pub(crate) ground: Option<super::ground::Contact>,
}

pub(crate) const RADIO: usize = 0;

impl FlightSystem {
    /// The parameters the system was built from.
    pub fn params(&self) -> &FlightParams {
        &self.params
    }

    pub(crate) fn node(&self, k: usize) -> usize {
        7 + 3 * (k - 1)
    }
    pub(crate) fn ball_index(&self) -> usize {
        7 + 3 * (self.n_el - 1)
    }

    /// String length a(t) and payout speed ȧ(t).
    pub fn string_length(&self, t: f64) -> (f64, f64) {
        let s = &self.params.string;
        let a = s.initial_length_m + s.payout_speed_mps * t.max(0.0);
        if a >= s.full_length_m {
            (s.full_length_m, 0.0)
        } else {
            (a, s.payout_speed_mps)
        }
    }

    /// The top line's lumped translational masses (its lower end's half element, an interior
    /// node's element, the ball with coil and its half element) at time t, and their rates,
    /// kg and kg/s.
    fn masses(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let (a, ad) = self.string_length(t);
        let rho = self.params.string.mass_per_length_kgpm;
        let n = self.params.string.elements as f64;
        let half = rho * a / (2.0 * n);
        (
            [half, rho * a / n, self.ball_mass0 - rho * a + half],
            [
                rho * ad / (2.0 * n),
                rho * ad / n,
                -rho * ad * (1.0 - 0.5 / n),
            ],
        )
    }

    fn air<T: Scalar>(&self, z: T) -> Air<T> {
        self.params.atmosphere.air(z)
    }

    /// Balloon volume at altitude z (m³).
    pub(crate) fn ball_volume<T: Scalar>(&self, z: T) -> T {
        if self.descent.is_some() {
            return T::from(0.0);
        }
        match (self.params.balloon.model, &self.balloon) {
            (BallModel::Fixed { diameter_m, .. }, _) => {
                T::from(std::f64::consts::PI / 6.0 * diameter_m.powi(3))
            }
            (BallModel::Gas(_), Some(b)) => b.volume_m3(&self.air(z)),
            _ => T::from(0.0),
        }
    }

    /// Aerodynamic force of eq. 6 on a body with drag area `cda`, relative velocity u, axis tt.
    fn aero<T: Scalar>(
        &self,
        rho: T,
        cda: T,
        u: Vector3<T>,
        tt: Vector3<T>,
        kappa: f64,
    ) -> Vector3<T> {
        let un = norm_reg(&u);
        let along = u.dot(&tt) * (1.0 - kappa);
        let f = rho * cda * un * (-0.5);
        (u * T::from(kappa) + tt * along) * f
    }

    /// The air's velocity and material acceleration at x, at `site` ([`Self::element_site`],
    /// [`Self::point_site`]: the memo keeps each site's jet).
    fn air_motion<T: Scalar>(
        &self,
        site: usize,
        x: &Vector3<T>,
        t: f64,
    ) -> (Vector3<T>, Vector3<T>) {
        self.air.motion(site, x, t)
    }

    /// The site of string element e's midpoint in the memo of the air's motion.
    fn element_site(&self, e: usize) -> usize {
        e
    }

    /// The site of chain point k (0: the radio, `n_el`: the ball).
    fn point_site(&self, k: usize) -> usize {
        self.n_el + k
    }

    /// Time scale τ = α·Δt of the Euler parameters' normalisation row, s: from the params,
    /// so that a change of the nominal slab ([`super::Flight::set_nominal_slab`]) carries it.
    fn tau_s(&self) -> f64 {
        self.params.normalisation_alpha * self.params.solver.dt_s
    }

    /// Masses, their rates and the element rest length at time t.
    fn instant(&self, t: f64) -> InstantParts {
        let (mass, rate) = self.masses(t);
        let (len, rate_of_len) = self.string_length(t);
        let n = self.params.string.elements as f64;
        InstantParts {
            mass,
            rate,
            l0: len / n,
            l0_rate: rate_of_len / n,
        }
    }

    /// Mass flow Φ from point k + 1 into point k during payout, kg/s (only the top line
    /// pays out).
    fn flux(&self, parts: &InstantParts, k: usize) -> f64 {
        if k < self.top_first {
            return 0.0;
        }
        parts.rate[0] + parts.rate[1] * (k - self.top_first) as f64
    }

    /// Lumped translational mass of chain point k below the ball (0: the radio), kg.
    fn point_mass(&self, parts: &InstantParts, k: usize) -> f64 {
        self.point_base_mass[k] + self.top_share(parts.mass, k)
    }

    /// Rate of [`Self::point_mass`], kg/s.
    fn point_rate(&self, parts: &InstantParts, k: usize) -> f64 {
        self.top_share(parts.rate, k)
    }

    fn top_share(&self, of: [f64; 3], k: usize) -> f64 {
        match k.cmp(&self.top_first) {
            std::cmp::Ordering::Less => 0.0,
            std::cmp::Ordering::Equal => of[0],
            std::cmp::Ordering::Greater => of[1],
        }
    }

    /// The line of element e and the element's rest length now and its rate, m and m/s.
    fn element_line(&self, parts: &InstantParts, e: usize) -> ElementLine<'_> {
        let li = self.element_line[e];
        let line = &self.lines[li];
        if li + 1 == self.lines.len() {
            (line, parts.l0, parts.l0_rate)
        } else {
            (line, line.full_length_m / line.elements as f64, 0.0)
        }
    }

    /// Rest length and axial stiffness of every element at time t, radio end first.
    pub fn element_rest_lengths(&self, t: f64) -> Vec<(f64, f64)> {
        let parts = self.instant(t);
        (0..self.n_el)
            .map(|e| {
                let (line, l0, _) = self.element_line(&parts, e);
                (l0, line.axial_stiffness_n)
            })
            .collect()
    }

    /// Lumped translational mass of every chain point at time t, kg: the radio, the string
    /// nodes and payloads, the ball (index [`SecondOrderSystem::dim`] order).
    pub fn lumped_masses_kg(&self, t: f64) -> Vec<f64> {
        let parts = self.instant(t);
        let mut m: Vec<f64> = (0..self.n_el).map(|k| self.point_mass(&parts, k)).collect();
        m.push(parts.mass[2]);
        m
    }

    /// Air load on a payload besides its weight: buoyancy, drag, the air's inertial force
    /// (ρV + Δm)·Du/Dt, and −Δm·ẍ, N.
    /// `point` is the chain point it is lumped at.
    fn payload_load<T: Scalar>(
        &self,
        t: f64,
        point: usize,
        x: &PointK<T>,
        p: &PayloadParams,
    ) -> Vector3<T> {
        let air = self.air(x[0][2]);
        let vol = T::from(p.volume_m3);
        let added = T::from(p.added_mass_kg);
        let buoy = air.density_kgpm3 * vol;
        let g = self.params.atmosphere.gravity(x[0][2]);
        let zero = T::from(0.0);
        let (drag, fair) = if self.params.aerodynamics {
            let (w, dudt) = self.air_motion(self.point_site(point), &x[0], t);
            let u = x[1] - w;
            let f = air.density_kgpm3 * norm_reg(&u) * (-0.5 * p.drag_area_m2);
            (u * f, dudt * (buoy + added))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        Vector3::new(zero, zero, buoy * g) + drag + fair - x[2] * added
    }

    /// Forces of one string element on its ends A and B (tension, drag, added mass), from the
    /// ends' kinematics alone: the element is the unit of the local Jacobian.
    fn element_forces<T: Scalar>(
        &self,
        t: f64,
        element: usize,
        line: ElementLine<'_>,
        pa: &PointK<T>,
        pb: &PointK<T>,
    ) -> [Vector3<T>; 2] {
        let site = self.element_site(element);
        self.element_forces_in(element, line, pa, pb, |mid| self.air_motion(site, &mid, t))
    }

    /// [`Self::element_forces`] with the air's velocity and material acceleration at the
    /// element's midpoint from `air_motion`, so that the Jacobian, which takes the whole
    /// field's jet there anyway, does not evaluate the field twice.
    fn element_forces_in<T: Scalar>(
        &self,
        element: usize,
        (sp, l0, l0_rate): ElementLine<'_>,
        pa: &PointK<T>,
        pb: &PointK<T>,
        air_motion: impl FnOnce(Vector3<T>) -> (Vector3<T>, Vector3<T>),
    ) -> [Vector3<T>; 2] {
        if !super::failure::carries_force(self.line_break, element) {
            return [Vector3::zeros(); 2];
        }
        let d = pb[0] - pa[0];
        let l = super::ground::chord_length(self.ground.as_ref(), d.dot(&d));
        let nvec = d * l.recip();
        let strain = l / l0 - 1.0;
        let mut s = string_tension(strain, sp.axial_stiffness_n);
        if sp.axial_damping_s > 0.0 {
            // Material strain rate ε̇ = (l̇ − l·l̇₀/l₀)/l₀: paying out is not stretching.
            let rate = (nvec.dot(&(pb[1] - pa[1])) - l * (l0_rate / l0)) * l0.recip();
            s += string_stiffness(strain, sp.axial_stiffness_n) * rate * sp.axial_damping_s;
        }
        let f = nvec * s; // on A, toward B
        if !self.params.aerodynamics {
            return [f, -f];
        }
        let mid = (pa[0] + pb[0]) * T::from(0.5);
        let air = self.params.atmosphere.air(mid[2]);
        let (w, dudt) = air_motion(mid);
        let u = (pa[1] + pb[1]) * T::from(0.5) - w;
        let ut = nvec * u.dot(&nvec);
        let un = u - ut;
        let unm = norm_reg(&un);
        let cd = match sp.normal_cd {
            Some(c) => T::from(c),
            None => cylinder_normal_cd(reynolds(
                air.density_kgpm3,
                unm,
                T::from(sp.diameter_m),
                air.viscosity_pas,
            )),
        };
        let acc = (pa[2] + pb[2]) * T::from(0.5);
        let an = acc - nvec * acc.dot(&nvec);
        let air_an = dudt - nvec * dudt.dot(&nvec);
        let skin = air.viscosity_pas * (sp.skin_friction_k * std::f64::consts::PI * sp.diameter_m);
        let drag = cd * air.density_kgpm3 * unm * (0.5 * sp.diameter_m);
        let am = air.density_kgpm3 * (std::f64::consts::PI * sp.diameter_m * sp.diameter_m / 4.0);
        // Distributed load times the element length, half to each end.
        let half = l * 0.5;
        // Inertia of the air across the string: (ρA + Δm)·(Du/Dt)ₙ − Δm·ẍₙ with the displaced
        // air ρA = Δm = ρπD²/4 per length (a cylinder's added-mass coefficient 1).
        let load = -(ut * skin + un * drag + (an - air_an * T::from(2.0)) * am) * half;
        [load + f, load - f]
    }

    /// [`Self::element_forces`] with its exact derivatives with respect to the element's 18
    /// end kinematics (x_A, ẋ_A, ẍ_A, x_B, ẋ_B, ẍ_B): `jac[end][component][input]`.
    ///
    /// The values come from `element_forces` itself; the derivatives are its forward
    /// differentiation written out by hand in the 12 directions it really depends on (chord d,
    /// midpoint, mean velocity, mean acceleration), with the scalar laws (tension, air, wind,
    /// C_D) differentiated by dual numbers. Vector duals over the 18 inputs cost ten times more;
    /// a test holds this against dual numbers of the generic residual.
    #[allow(clippy::type_complexity)]
    fn element_jacobian(
        &self,
        t: f64,
        element: usize,
        (sp, l0, l0_rate): ElementLine<'_>,
        pa: &PointK<f64>,
        pb: &PointK<f64>,
    ) -> ([Vector3<f64>; 2], [[[f64; 18]; 3]; 2]) {
        if !super::failure::carries_force(self.line_break, element) {
            return ([Vector3::zeros(); 2], [[[0.0; 18]; 3]; 2]);
        }
        // One pass over the field: the wind, the air's acceleration, their gradients.
        let jet = self.params.aerodynamics.then(|| {
            self.air
                .jet(self.element_site(element), (pa[0] + pb[0]) * 0.5, t)
        });
        let forces = self.element_forces_in(element, (sp, l0, l0_rate), pa, pb, |_| match &jet {
            Some(j) => (j.velocity, j.acceleration),
            None => (Vector3::zeros(), Vector3::zeros()),
        });
        let d = pb[0] - pa[0];
        let l = super::ground::chord_length(self.ground.as_ref(), d.dot(&d));
        let n = d * l.recip();
        let strain = Dual64::new(l / l0 - 1.0, 1.0);
        let st = string_tension(strain, sp.axial_stiffness_n);
        // Tension s(ε, ε̇) = T(ε) + β·k(ε)·ε̇ and its partial derivatives s_ε, s_ε̇.
        let (mut s, mut s1, mut s_rate) = (st.re, st.eps, 0.0);
        let dv = pb[1] - pa[1];
        let beta = sp.axial_damping_s;
        let r0 = l0_rate / l0;
        if beta > 0.0 {
            let k = string_stiffness(strain, sp.axial_stiffness_n);
            let rate = (n.dot(&dv) - l * r0) / l0;
            s += beta * k.re * rate;
            s1 += beta * k.eps * rate;
            s_rate = beta * k.re;
        }
        let aero = self.params.aerodynamics.then(|| {
            let dia = sp.diameter_m;
            let mid = (pa[0] + pb[0]) * 0.5;
            let air = self.params.atmosphere.air(Dual64::new(mid[2], 1.0));
            let (rho, mu) = (air.density_kgpm3.re, air.viscosity_pas.re);
            let (drho, dmu) = (air.density_kgpm3.eps, air.viscosity_pas.eps);
            let jet = jet.expect("taken whenever the air acts");
            let (w, wj) = (jet.velocity, jet.velocity_gradient);
            let (air_a, air_aj) = (jet.acceleration, jet.acceleration_gradient);
            let u = (pa[1] + pb[1]) * 0.5 - w;
            let su = u.dot(&n);
            let ut = n * su;
            let un = u - ut;
            let unm = norm_reg(&un);
            let re = reynolds(rho, unm, dia, mu);
            let (cd, dcd) = match sp.normal_cd {
                Some(c) => (c, 0.0),
                None => {
                    let c = cylinder_normal_cd(Dual64::new(re, 1.0));
                    (c.re, c.eps)
                }
            };
            let acc = (pa[2] + pb[2]) * 0.5;
            let sa = acc.dot(&n);
            let an = acc - n * sa;
            let k1 = sp.skin_friction_k * std::f64::consts::PI * dia;
            let ka = std::f64::consts::PI * dia * dia / 4.0;
            let (skin, drag, am) = (mu * k1, cd * rho * unm * (0.5 * dia), rho * ka);
            let sair = air_a.dot(&n);
            let air_an = air_a - n * sair;
            let g = ut * skin + un * drag + (an - air_an * 2.0) * am;
            (
                [
                    rho, mu, drho, dmu, unm, re, cd, dcd, su, sa, k1, ka, skin, drag, am, sair,
                ],
                [u, ut, un, acc, an, g, air_a, air_an],
                [wj, air_aj],
            )
        });
        // Derivatives (columns) in the directions (d, midpoint, mean velocity, mean acceleration,
        // relative velocity ẋ_B − ẋ_A); the last only through the damping.
        let cols = if beta > 0.0 { 15 } else { 12 };
        let mut local = [nalgebra::SMatrix::<f64, 3, 15>::zeros(); 2];
        for j in 0..cols {
            let unit = |k: usize| {
                if j / 3 == k {
                    Vector3::ith(j % 3, 1.0)
                } else {
                    Vector3::zeros()
                }
            };
            let (dd, dmid, dum, dacc, ddv) = (unit(0), unit(1), unit(2), unit(3), unit(4));
            let dl = n.dot(&dd);
            let dn = (dd - n * dl) * l.recip();
            let drate = (dn.dot(&dv) + n.dot(&ddv) - dl * r0) / l0;
            let df = n * (s1 * dl / l0 + s_rate * drate) + dn * s;
            let mut dload = Vector3::zeros();
            if let Some((sc, vecs, [wj, air_aj])) = &aero {
                let [
                    rho,
                    mu,
                    drho,
                    dmu,
                    unm,
                    re,
                    cd,
                    dcd,
                    su,
                    sa,
                    k1,
                    ka,
                    skin,
                    drag,
                    am,
                    sair,
                ] = *sc;
                let [u, ut, un, acc, an, g, air_a, air_an] = *vecs;
                let du = dum - wj * dmid;
                let dsu = dn.dot(&u) + n.dot(&du);
                let dut = dn * su + n * dsu;
                let dun = du - dut;
                let dunm = un.dot(&dun) / unm;
                let (drho, dmu) = (drho * dmid[2], dmu * dmid[2]);
                let dre = sp.diameter_m * (drho * unm + rho * dunm) / mu - re * dmu / mu;
                let dcd = dcd * dre;
                let ddrag =
                    0.5 * sp.diameter_m * (dcd * rho * unm + cd * (drho * unm + rho * dunm));
                let (dskin, dam) = (k1 * dmu, ka * drho);
                let dsa = dn.dot(&acc) + n.dot(&dacc);
                let dan = dacc - (dn * sa + n * dsa);
                let dair = air_aj * dmid;
                let dsair = dn.dot(&air_a) + n.dot(&dair);
                let dair_an = dair - (dn * sair + n * dsair);
                let h = 0.5 * l;
                let dg = dut * skin
                    + ut * dskin
                    + dun * drag
                    + un * ddrag
                    + (dan - dair_an * 2.0) * am
                    + (an - air_an * 2.0) * dam;
                dload = -(g * (0.5 * dl) + dg * h);
            }
            local[0].set_column(j, &(dload + df));
            local[1].set_column(j, &(dload - df));
        }
        // Chain to the end kinematics: d = x_B − x_A, midpoint and means are halves.
        let mut jac = [[[0.0; 18]; 3]; 2];
        for (e, je) in jac.iter_mut().enumerate() {
            for (c, row) in je.iter_mut().enumerate() {
                let lr = local[e].row(c);
                for k in 0..3 {
                    row[k] = -lr[k] + 0.5 * lr[3 + k];
                    row[9 + k] = lr[k] + 0.5 * lr[3 + k];
                    row[3 + k] = 0.5 * lr[6 + k] - lr[12 + k];
                    row[12 + k] = 0.5 * lr[6 + k] + lr[12 + k];
                    row[6 + k] = 0.5 * lr[9 + k];
                    row[15 + k] = 0.5 * lr[9 + k];
                }
            }
        }
        (forces, jac)
    }

    /// [`Self::element_forces`] on dual numbers of N directions through the hand-written
    /// element Jacobian and the chain rule: the body blocks need the element's force as a
    /// function of the body's coordinates, and this is several times cheaper than running the
    /// element on N-lane duals.
    fn element_forces_chained<const N: usize>(
        &self,
        t: f64,
        element: usize,
        line: ElementLine<'_>,
        pa: &PointK<DualSVec64<N>>,
        pb: &PointK<DualSVec64<N>>,
    ) -> [Vector3<DualSVec64<N>>; 2] {
        let re = |p: &PointK<DualSVec64<N>>| p.map(|v| v.map(|x| x.re));
        let (forces, jac) = self.element_jacobian(t, element, line, &re(pa), &re(pb));
        let inputs: [&DualSVec64<N>; 18] = std::array::from_fn(|j| {
            if j < 9 {
                &pa[j / 3][j % 3]
            } else {
                &pb[j / 3 - 3][j % 3]
            }
        });
        std::array::from_fn(|end| {
            Vector3::from_fn(|c, _| {
                let mut g = nalgebra::SVector::<f64, N>::zeros();
                for (x, &dj) in inputs.iter().zip(&jac[end][c]) {
                    if dj != 0.0 {
                        if let Some(e) = &x.eps.0 {
                            g.axpy(dj, e, 1.0);
                        }
                    }
                }
                DualSVec64::new(forces[end][c], num_dual::Derivative::some(g))
            })
        })
    }

    /// Momentum rows of an interior string node: lumped inertia, payout flux (mass arriving
    /// with the velocity `v_next` of the neighbour on the ball side), gravity, element forces,
    /// and the air's load on a payload lumped there (`point`: the node's chain point).
    #[allow(clippy::too_many_arguments)]
    fn node_rows<T: Scalar>(
        &self,
        t: f64,
        point: usize,
        x: &PointK<T>,
        v_next: Vector3<T>,
        force: Vector3<T>,
        mass: f64,
        flux: f64,
    ) -> Vector3<T> {
        let g = self.params.atmosphere.gravity(x[0][2]);
        let zero = T::from(0.0);
        let extra = self.point_payload[point]
            .as_ref()
            .map_or(Vector3::zeros(), |p| self.payload_load(t, point, x, p));
        let ground = self.ground.map_or(Vector3::zeros(), |c| {
            c.force(x[0][2], x[1].into(), mass).into()
        });
        let grav = Vector3::new(zero, zero, -g * mass);
        x[2] * T::from(mass) + (x[1] - v_next) * T::from(flux) - force - grav - extra - ground
    }

    /// The seven rows of a free body: translation (eq. 4), rotation rows 1–3 (eq. 5) and the
    /// normalisation row 4. `fpt` is the string force at the attachment point; `air_motion`
    /// the air's velocity and material acceleration at the body (taken by the caller, who may
    /// need them too), given only when the air acts.
    #[allow(clippy::too_many_arguments)]
    fn body_rows<T: Scalar>(
        &self,
        air_motion: Option<(Vector3<T>, Vector3<T>)>,
        k: &BodyK<T>,
        b: &Body,
        mass: f64,
        added: T,
        volume: T,
        cda: T,
        fpt: Vector3<T>,
        flux_in: Option<(f64, Vector3<T>)>,
    ) -> [T; 7] {
        let atm = &self.params.atmosphere;
        let zero = T::from(0.0);
        let air = atm.air(k.x[2]);
        let g = atm.gravity(k.x[2]);
        let buoy = air.density_kgpm3 * volume;
        let (fa, fair) = if let Some((w, dudt)) = air_motion {
            let drag = self.aero(air.density_kgpm3, cda, k.xd - w, k.axis[0], b.kappa);
            // The air's inertial force: displaced air (Froude–Krylov) and added mass answer
            // the air's own acceleration, (ρV + Δm)·Du/Dt; −Δm·ẍ is on the left.
            (drag, dudt * (buoy + added))
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let grav = Vector3::new(zero, zero, (buoy - mass) * g);
        let mut lin = k.xdd * (added + mass) - grav - fa - fair - fpt;
        if let Some((fl, vin)) = flux_in {
            lin += (k.xd - vin) * T::from(fl);
        }
        // Moment about the mass centre: string force at the attachment, aero at d.
        let ms = (k.axis[0] * T::from(b.attach)).cross(&fpt);
        let ma = (k.axis[0] * T::from(b.aero_offset)).cross(&fa);
        let rot = e_times(&k.e, &k.edd) * T::from(b.inertia) - ms - ma;
        let tau2 = self.tau_s() * self.tau_s();
        let (ea, vv, n2) = (
            dot_in_order(&k.e, &k.edd),
            dot_in_order(&k.ed, &k.ed),
            dot_in_order(&k.e, &k.e),
        );
        let norm = ((ea + vv) * tau2 + n2 - 1.0) * b.inertia;
        [lin.x, lin.y, lin.z, rot.x, rot.y, rot.z, norm]
    }

    /// The radio's rows; `v_node1` is the velocity the payout flux arrives with.
    fn radio_rows<T: Scalar>(
        &self,
        t: f64,
        parts: &InstantParts,
        k: &BodyK<T>,
        fpt: Vector3<T>,
        v_node1: Vector3<T>,
    ) -> [T; 7] {
        if self.ground.is_some() {
            // Landed: held at rest where it lies (q̈ = 0, from rest), the ground takes the rest.
            return std::array::from_fn(|c| if c < 3 { k.xdd[c] } else { k.edd[c - 3] });
        }
        let air_motion = self
            .params
            .aerodynamics
            .then(|| self.air_motion(self.point_site(0), &k.x, t));
        self.body_rows(
            air_motion,
            k,
            &self.radio,
            self.point_mass(parts, 0),
            T::from(self.radio.added_mass_kg),
            T::from(self.params.radio.volume_m3),
            T::from(self.params.radio.drag_area_m2),
            fpt,
            Some((self.flux(parts, 0), v_node1)),
        )
    }

    /// The ball's rows (q̈ = 0 when it is held fixed); `a` is its coordinate accelerations.
    fn ball_rows<T: Scalar>(
        &self,
        t: f64,
        parts: &InstantParts,
        k: &BodyK<T>,
        fpt: Vector3<T>,
        a: [T; 7],
    ) -> [T; 7] {
        if self.params.balloon.held_fixed {
            return a;
        }
        let zero = T::from(0.0);
        let vol = self.ball_volume(k.x[2]);
        let air = self.air(k.x[2]);
        // An inflated balloon: its cross-section, velocity through the air and drag law's
        // coefficient, shared by its drag and its wake (one evaluation of the wind).
        let air_motion = self
            .params
            .aerodynamics
            .then(|| self.air_motion(self.point_site(self.n_el), &k.x, t));
        let inflated = air_motion.filter(|_| self.descent.is_none()).map(|(w, _)| {
            let dia = (vol * (6.0 / std::f64::consts::PI)).cbrt();
            let area = dia * dia * (std::f64::consts::PI / 4.0);
            let u = k.xd - w;
            let law: DragLaw = self.params.balloon.drag;
            let cd = law.cd(reynolds(
                air.density_kgpm3,
                norm_reg(&u),
                dia,
                air.viscosity_pas,
            )) * self.params.balloon.drag_factor;
            (area, u, cd)
        });
        let cda = match (&inflated, &self.descent) {
            (Some((area, _, cd)), _) => *cd * *area,
            // No gas: the remnant and the opening parachute (no volume, whose cube root
            // would have no derivative).
            (None, Some(d)) if self.params.aerodynamics => T::from(d.drag_area_m2(t)),
            _ => zero,
        };
        let added = air.density_kgpm3 * vol * self.params.balloon.added_mass_coefficient;
        let mut r = self.body_rows(
            air_motion,
            k,
            &self.ball,
            parts.mass[2],
            added,
            vol,
            cda,
            fpt,
            None,
        );
        if let (Some(wake), Some((area, u, cd))) = (&self.wake, inflated) {
            // At the mass centre: no moment. Only an inflated balloon sheds the wake.
            let f = wake.force(k.x[2], u.into(), air.density_kgpm3, area, cd);
            for c in 0..3 {
                r[c] -= f[c];
            }
        }
        if let Some(g) = &self.ground {
            let f = g.force(k.x[2], k.xd.into(), parts.mass[2]);
            for c in 0..3 {
                r[c] -= f[c];
            }
        }
        r
    }

    /// The residual, generic over the scalar: the same kernels the local Jacobian
    /// differentiates, so residual and Jacobian share one source of the physics.
    pub(crate) fn eval<T: Scalar>(&self, t: f64, q: &[T], v: &[T], a: &[T], r: &mut [T]) {
        let n_el = self.n_el;
        let parts = self.instant(t);
        let bi = self.ball_index();
        let rk = body_kinematics(&self.radio, get7(q, RADIO), get7(v, RADIO), get7(a, RADIO));
        let bk = body_kinematics(&self.ball, get7(q, bi), get7(v, bi), get7(a, bi));
        let node = |k: usize| point(q, v, a, self.node(k));
        let mut pa = rk.p;
        let mut from_left = Vector3::zeros();
        let mut f_radio = Vector3::zeros();
        for e in 0..n_el {
            let pb = if e + 1 == n_el { bk.p } else { node(e + 1) };
            let [fa, fb] = self.element_forces(t, e, self.element_line(&parts, e), &pa, &pb);
            if e == 0 {
                f_radio = fa;
            } else {
                let v_next = if e + 1 == n_el { bk.xd } else { pb[1] };
                let rows = self.node_rows(
                    t,
                    e,
                    &pa,
                    v_next,
                    from_left + fa,
                    self.point_mass(&parts, e),
                    self.flux(&parts, e),
                );
                r[self.node(e)..self.node(e) + 3].copy_from_slice(rows.as_slice());
            }
            from_left = fb;
            pa = pb;
        }
        let rows = self.radio_rows(t, &parts, &rk, f_radio, get3(v, self.node(1)));
        r[RADIO..RADIO + 7].copy_from_slice(&rows);
        let rows = self.ball_rows(t, &parts, &bk, from_left, get7(a, bi));
        r[bi..bi + 7].copy_from_slice(&rows);
    }

    /// Residual and exact Jacobian by element-local forward differentiation: each string
    /// element with its two end points (18 directions), each body with its adjacent element
    /// (30 directions), each node's own rows (12 directions), scattered into the bands.
    fn linearize_local(&self, t: f64, x: Kinematics<'_>, r: &mut [f64], d: &mut Linearization) {
        let n_el = self.n_el;
        let parts = self.instant(t);
        let bi = self.ball_index();
        let (q, v, a) = (x.q, x.v, x.a);
        let nd = |k: usize| self.node(k);

        // Radio with element 0: radio (q, v, a) then node 1 (q, v, a).
        let cols_radio = layout::<30>(&[(RADIO, 7, 0b111), (nd(1), 3, 0b111)]);
        let cols_ball = layout::<30>(&[(nd(n_el - 1), 3, 0b111), (bi, 7, 0b111)]);
        let mut from_left = Vector3::zeros();
        for e in 0..n_el {
            let last = e + 1 == n_el;
            if e == 0 {
                let i1 = nd(1);
                let rk = body_kinematics(
                    &self.radio,
                    seeded::<30, 7>(get7(q, RADIO), 0),
                    seeded::<30, 7>(get7(v, RADIO), 7),
                    seeded::<30, 7>(get7(a, RADIO), 14),
                );
                let p1 = seeded_point::<30>(&point(q, v, a, i1), 21);
                let line = self.element_line(&parts, 0);
                let [fa, fb] = self.element_forces_chained(t, 0, line, &rk.p, &p1);
                let rows = self.radio_rows(t, &parts, &rk, fa, p1[1]);
                for (c, row) in rows.iter().enumerate() {
                    r[RADIO + c] = row.re;
                    scatter(d, RADIO + c, row, 1.0, &cols_radio);
                }
                for (c, f) in fb.iter().enumerate() {
                    scatter(d, i1 + c, f, -1.0, &cols_radio);
                }
                from_left = fb.map(|f| f.re);
                continue;
            }
            // Element e: its force on node e (A) and on the next point (B).
            let ia = nd(e);
            let (fa_re, fb_re) = if last {
                let pa = seeded_point::<30>(&point(q, v, a, ia), 0);
                let ba = seeded::<30, 7>(get7(a, bi), 23);
                let bk = body_kinematics(
                    &self.ball,
                    seeded::<30, 7>(get7(q, bi), 9),
                    seeded::<30, 7>(get7(v, bi), 16),
                    ba,
                );
                let line = self.element_line(&parts, e);
                let [fa, fb] = self.element_forces_chained(t, e, line, &pa, &bk.p);
                let rows = self.ball_rows(t, &parts, &bk, fb, ba);
                for (c, row) in rows.iter().enumerate() {
                    r[bi + c] = row.re;
                    scatter(d, bi + c, row, 1.0, &cols_ball);
                }
                for (c, f) in fa.iter().enumerate() {
                    scatter(d, ia + c, f, -1.0, &cols_ball);
                }
                (fa.map(|f| f.re), Vector3::zeros())
            } else {
                let ib = nd(e + 1);
                let cols = layout::<18>(&[(ia, 3, 0b111), (ib, 3, 0b111)]);
                let pa = point(q, v, a, ia);
                let pb = point(q, v, a, ib);
                let line = self.element_line(&parts, e);
                let ([fa, fb], jac) = self.element_jacobian(t, e, line, &pa, &pb);
                for (je, row0) in jac.iter().zip([ia, ib]) {
                    for (c, jr) in je.iter().enumerate() {
                        scatter_row(d, row0 + c, jr, -1.0, &cols);
                    }
                }
                (fa, fb)
            };
            // Node e's own rows: its kinematics and the velocity the payout flux brings.
            let next = if last { bi } else { nd(e + 1) };
            let xk = point(q, v, a, ia);
            let fl = self.flux(&parts, e);
            let m = self.point_mass(&parts, e);
            let rows = self.node_rows(t, e, &xk, get3(v, next), from_left + fa_re, m, fl);
            r[ia..ia + 3].copy_from_slice(rows.as_slice());
            if let Some(p) = self.point_payload[e].as_ref() {
                // The payload's air load by 9-lane duals over the node's own kinematics.
                let cols = layout::<9>(&[(ia, 3, 0b111)]);
                let xd = seeded_point::<9>(&xk, 0);
                for (c, f) in self.payload_load(t, e, &xd, p).iter().enumerate() {
                    scatter(d, ia + c, f, -1.0, &cols);
                }
            }
            if let Some(g) = &self.ground {
                g.linearize(d, ia, xk[0].into(), xk[1].into(), m);
            }
            // d/d(q̈, q̇, q̇_next) of the lumped inertia and flux terms; gravity by altitude.
            let dg = self
                .params
                .atmosphere
                .gravity(Dual64::new(xk[0][2], 1.0))
                .eps;
            for c in 0..3 {
                d.m.add(ia + c, ia + c, m);
                if fl != 0.0 {
                    d.c.add(ia + c, ia + c, fl);
                    d.c.add(ia + c, next + c, -fl);
                }
            }
            d.k.add(ia + 2, ia + 2, dg * m);
            from_left = fb_re;
        }
    }
}

impl SecondOrderSystem for FlightSystem {
    fn dim(&self) -> usize {
        14 + 3 * (self.n_el - 1)
    }
    fn coupling_width(&self) -> usize {
        9
    }
    fn coordinate_name(&self, i: usize) -> String {
        let bi = self.ball_index();
        let xe = |j: usize| {
            if j < 3 {
                format!("x{}", j + 1)
            } else {
                format!("ε{}", j - 2)
            }
        };
        if i < 7 {
            format!("radio {}", xe(i))
        } else if i >= bi {
            format!("ball {}", xe(i - bi))
        } else {
            let k = (i - 7) / 3 + 1;
            let what = if self.point_payload[k].is_some() {
                "payload at string node"
            } else {
                "string node"
            };
            format!("{what} {k} {}", ["x", "y", "z"][(i - 7) % 3])
        }
    }
    fn residual(&self, t: f64, x: Kinematics<'_>, r: &mut [f64]) -> Result<(), SystemError> {
        self.eval(t, x.q, x.v, x.a, r);
        SystemError::check_finite("residual", r, t, |i| self.coordinate_name(i))
    }
    fn linearize(
        &self,
        t: f64,
        x: Kinematics<'_>,
        r: &mut [f64],
        d: &mut Linearization,
    ) -> Result<(), SystemError> {
        self.linearize_local(t, x, r, d);
        SystemError::check_finite("residual", r, t, |i| self.coordinate_name(i))
    }
    fn directional_derivatives(
        &self,
        t: f64,
        x: Kinematics<'_>,
        dv: [&[f64]; 2],
        da: [&[f64]; 2],
        out: [&mut [f64]; 2],
    ) -> Result<bool, SystemError> {
        // One pass of the residual on two-direction duals: positions plain, rates and
        // accelerations carrying the two directions.
        type D2 = DualSVec64<2>;
        let seed = |re: f64, d: [f64; 2]| D2::new(re, Derivative::some(nalgebra::SVector::from(d)));
        let n = x.q.len();
        let q: Vec<D2> = x.q.iter().map(|&v| D2::from_re(v)).collect();
        let v: Vec<D2> = (0..n).map(|i| seed(x.v[i], [dv[0][i], dv[1][i]])).collect();
        let a: Vec<D2> = (0..n).map(|i| seed(x.a[i], [da[0][i], da[1][i]])).collect();
        let mut r = vec![D2::from_re(0.0); n];
        self.eval(t, &q, &v, &a, &mut r);
        let [o0, o1] = out;
        for (i, ri) in r.iter().enumerate() {
            (o0[i], o1[i]) = match &ri.eps.0 {
                Some(g) => (g[0], g[1]),
                None => (0.0, 0.0),
            };
        }
        for o in [&*o0, &*o1] {
            SystemError::check_finite("jump product", o, t, |i| self.coordinate_name(i))?;
        }
        Ok(true)
    }
    fn mass_rate(&self, t: f64, x: Kinematics<'_>, mdot: &mut BandMatrix) {
        let parts = self.instant(t);
        let rate = parts.rate;
        for k in 1..self.n_el {
            let i = self.node(k);
            let rk = self.point_rate(&parts, k);
            for c in 0..3 {
                mdot.add(i + c, i + c, rk);
            }
        }
        let bi = self.ball_index();
        let held = self.params.balloon.held_fixed;
        let landed = self.ground.is_some();
        for c in 0..3 {
            if !landed {
                mdot.add(RADIO + c, RADIO + c, self.point_rate(&parts, 0));
            }
            if !held {
                let z = x.q[bi + 2];
                let zd = x.v[bi + 2];
                // Added mass c·ρ(z)·V(z) changes as the ball climbs: d/dt by a dual in z.
                let zz = Dual64::new(z, 1.0);
                let am = self.params.atmosphere.air(zz).density_kgpm3
                    * self.ball_volume(zz)
                    * self.params.balloon.added_mass_coefficient;
                mdot.add(bi + c, bi + c, rate[2] + am.eps * zd);
            }
        }
        // Rotation rows: M = I·2E(ε) (rows 1–3) and I·τ²·εᵀ (row 4), linear in ε.
        let tau2 = self.tau_s() * self.tau_s();
        for (i0, b) in [(RADIO, &self.radio), (bi, &self.ball)] {
            if (i0 == bi && held) || (i0 == RADIO && landed) {
                continue;
            }
            let ed = euler(x.v, i0 + 3);
            for j in 0..4 {
                let col = e_times(&ed, &Quaternion::from_vector(Vector4::ith(j, 1.0)));
                for (c, v) in col.iter().enumerate() {
                    mdot.add(i0 + 3 + c, i0 + 3 + j, b.inertia * v);
                }
                mdot.add(i0 + 6, i0 + 3 + j, b.inertia * tau2 * ed.coords[j]);
            }
        }
    }

    /// Coordinate projection after each slab (an addition to the paper, see src/solver/numerics.md):
    /// ε ← ε/|ε| and ε̇ ← ½Eᵀ(ε)(ω, 0) with ω = 2E(ε̇) from the unprojected state, so
    /// |ε| = 1 and ε·ε̇ = 0 hold exactly while the angular velocity is kept.
    fn project_state(&self, _t: f64, q: &mut [f64], v: &mut [f64]) -> bool {
        if !self.params.euler_projection {
            return false;
        }
        for i0 in [RADIO, self.ball_index()] {
            let e = euler(q, i0 + 3);
            let w = e_times(&e, &euler(v, i0 + 3));
            let e = e / dot_in_order(&e, &e).sqrt();
            // ε̇ = ½·(ω, 0) ⊗ ε, which is ½·Eᵀ(ε)·(ω, 0) (E is orthogonal for |ε| = 1) and
            // inverts ω = 2·ε̇ ⊗ ε̄.
            let ed = Quaternion::from_imag(w) * e * 0.5;
            q[i0 + 3..i0 + 7].copy_from_slice(e.coords.as_slice());
            v[i0 + 3..i0 + 7].copy_from_slice(ed.coords.as_slice());
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::{Flight, FlightParams};
    use num_dual::Dual2_64;

    /// Euler parameters off unit length (|ε|² = 1.0329), as inside a slab, and two rates.
    const E: [f64; 4] = [0.12, -0.31, 0.05, 0.95];
    const ED: [f64; 4] = [0.4, 0.1, -0.7, 0.2];
    const EDD: [f64; 4] = [-1.3, 0.6, 0.9, -0.5];

    fn quat(e: [f64; 4]) -> Quaternion<f64> {
        euler(&e, 0)
    }

    /// The written-out kernels are nalgebra's quaternion algebra, and [`rotation`], which is
    /// that algebra, is T(ε) of eq. 2 entry by entry, for an ε off unit length.
    #[test]
    fn kernels_are_the_quaternion_products_and_eq_2() {
        let (e, ed) = (quat(E), quat(ED));
        let e3 = Quaternion::from_imag(Vector3::z());
        let worst = |a: Vector3<f64>, b: Vector3<f64>| (a - b).abs().max();
        let b_products =
            ((e * e3 * ed.conjugate()).imag() + (ed * e3 * e.conjugate()).imag()) * 0.5;
        let b = axis_bilinear(&e, &ed);
        assert!(
            worst(b, b_products) < 1e-15,
            "B(ε, ε̇) {b} against {b_products}"
        );
        let w_product = (ed * e.conjugate()).imag() * 2.0;
        let w = e_times(&e, &ed);
        assert!(
            worst(w, w_product) < 1e-15,
            "2E(ε)ε̇ {w} against {w_product}"
        );
        let [e1, e2, e3, e4] = E;
        let t_eq2 = Matrix3::new(
            e1 * e1 - e2 * e2 - e3 * e3 + e4 * e4,
            2.0 * (e1 * e2 - e3 * e4),
            2.0 * (e1 * e3 + e2 * e4),
            2.0 * (e1 * e2 + e3 * e4),
            -e1 * e1 + e2 * e2 - e3 * e3 + e4 * e4,
            2.0 * (e2 * e3 - e1 * e4),
            2.0 * (e1 * e3 - e2 * e4),
            2.0 * (e2 * e3 + e1 * e4),
            -e1 * e1 - e2 * e2 + e3 * e3 + e4 * e4,
        );
        let t = rotation(&e);
        assert!(
            (t - t_eq2).abs().max() < 1e-15,
            "T(ε) {t} against eq. 2 {t_eq2}"
        );
        let axis3 = symmetry_axis(&e);
        assert!(worst(axis3, t.column(2).into()) < 1e-15, "axis {axis3}");
        // For |ε| = 1, T(ε) is nalgebra's rotation of the quaternion ε4 + ε1·i + ε2·j + ε3·k.
        let unit = nalgebra::UnitQuaternion::from_quaternion(e);
        let r = rotation(unit.quaternion());
        let r_na = unit.to_rotation_matrix().into_inner();
        assert!(
            (r - r_na).abs().max() < 1e-15,
            "{r} against nalgebra {r_na}"
        );
    }

    /// The projection puts ε on the unit sphere with ε·ε̇ = 0 and keeps ω.
    #[test]
    fn projection_keeps_the_angular_velocity() {
        let f = Flight::new(FlightParams::paper_takeoff(), 5).unwrap();
        let sys = f.system();
        let n = sys.dim();
        let (mut q, mut v) = (vec![0.0; n], vec![0.0; n]);
        let bi = sys.ball_index();
        for i0 in [RADIO, bi] {
            q[i0 + 3..i0 + 7].copy_from_slice(&E);
            v[i0 + 3..i0 + 7].copy_from_slice(&ED);
        }
        let w0 = e_times(&quat(E), &quat(ED));
        assert!(sys.project_state(0.0, &mut q, &mut v));
        for i0 in [RADIO, bi] {
            let (e, ed) = (euler(&q, i0 + 3), euler(&v, i0 + 3));
            assert!((e.norm() - 1.0).abs() < 1e-15, "|ε| = {}", e.norm());
            assert!(e.dot(&ed).abs() < 1e-15, "ε·ε̇ = {}", e.dot(&ed));
            let w = e_times(&e, &ed);
            assert!((w - w0).abs().max() < 1e-14, "ω {w} against {w0}");
        }
    }

    /// `axis` gives the first two time derivatives of the axis: along ε(t) with ε(0) = E,
    /// ε̇(0) = ED, ε̈(0) = EDD, second-order duals of the axis of ε(t) agree.
    #[test]
    fn axis_rates_are_the_time_derivatives_of_the_axis() {
        let path = euler(
            &std::array::from_fn::<_, 4, _>(|k| Dual2_64::new(E[k], ED[k], EDD[k])),
            0,
        );
        let jet = symmetry_axis(&path);
        let [a, ad, add] = axis(&quat(E), &quat(ED), &quat(EDD));
        for c in 0..3 {
            for (got, want, what) in [
                (a, jet[c].re, "T e3"),
                (ad, jet[c].v1, "d/dt"),
                (add, jet[c].v2, "d²/dt²"),
            ] {
                assert!(
                    (got[c] - want).abs() < 1e-14,
                    "{what}[{c}]: {} against {want}",
                    got[c]
                );
            }
        }
    }

    impl FlightSystem {
        /// The former whole-residual Jacobian: 3(2w + 1) banded-seeded `Dual64` passes.
        fn linearize_whole(&self, t: f64, x: Kinematics<'_>, r: &mut [f64], d: &mut Linearization) {
            let n = self.dim();
            let w = self.coupling_width();
            let colors = 2 * w + 1;
            let lift = |s: &[f64]| s.iter().map(|&v| Dual64::from_re(v)).collect::<Vec<_>>();
            let (mut q, mut v, mut a) = (lift(x.q), lift(x.v), lift(x.a));
            let mut out = vec![Dual64::from_re(0.0); n];
            for kind in 0..3 {
                for c in 0..colors.min(n) {
                    {
                        let target = match kind {
                            0 => &mut q,
                            1 => &mut v,
                            _ => &mut a,
                        };
                        for j in (c..n).step_by(colors) {
                            target[j].eps = 1.0;
                        }
                    }
                    self.eval(t, &q, &v, &a, &mut out);
                    let m: &mut BandMatrix = match kind {
                        0 => &mut d.k,
                        1 => &mut d.c,
                        _ => &mut d.m,
                    };
                    for (i, o) in out.iter().enumerate() {
                        // The seeded column that can reach row i.
                        let lo = i.saturating_sub(w);
                        let j = lo + (c + colors - lo % colors) % colors;
                        if j < n && j <= i + w && o.eps != 0.0 {
                            m.add(i, j, o.eps);
                        }
                    }
                    let target = match kind {
                        0 => &mut q,
                        1 => &mut v,
                        _ => &mut a,
                    };
                    for j in (c..n).step_by(colors) {
                        target[j].eps = 0.0;
                    }
                }
            }
            for (ri, o) in r.iter_mut().zip(&out) {
                *ri = o.re;
            }
        }
    }

    /// The element-local Jacobian equals the whole-residual dual-number one.
    #[test]
    fn local_jacobian_equals_whole_residual_jacobian() {
        let mut p = FlightParams::paper_takeoff();
        p.string.elements = 5;
        // Strong material damping, so that its derivatives (strain rate, payout) weigh in.
        p.string.axial_damping_s = 0.05;
        p.balloon.attachment_offset_m = 0.7;
        p.balloon.aero_offset_m = 0.2;
        p.balloon.kappa = 0.8;
        p.radio.aero_offset_m = -0.03;
        let mut f = Flight::new(p, 5).unwrap();
        for _ in 0..20 {
            f.step().unwrap();
        }
        let sys = f.system();
        let n = sys.dim();
        let mut state = [
            f.solver().positions().to_vec(),
            f.solver().velocities().to_vec(),
            f.solver().accelerations().to_vec(),
        ];
        for (k, arr) in state.iter_mut().enumerate() {
            for (i, x) in arr.iter_mut().enumerate() {
                *x += 0.01 * (((i * 5 + k * 3) % 7) as f64 - 3.0) / 3.0;
            }
        }
        let x = Kinematics {
            q: &state[0],
            v: &state[1],
            a: &state[2],
        };
        let w = sys.coupling_width();
        let (mut r1, mut r2) = (vec![0.0; n], vec![0.0; n]);
        let (mut d1, mut d2) = (Linearization::zeros(n, w), Linearization::zeros(n, w));
        sys.linearize_local(f.time_s(), x, &mut r1, &mut d1);
        sys.linearize_whole(f.time_s(), x, &mut r2, &mut d2);
        for i in 0..n {
            assert!(
                (r1[i] - r2[i]).abs() <= 1e-12 * (1.0 + r2[i].abs()),
                "r[{i}]"
            );
            for j in i.saturating_sub(w)..=(i + w).min(n - 1) {
                for (m1, m2) in [(&d1.k, &d2.k), (&d1.c, &d2.c), (&d1.m, &d2.m)] {
                    let (a, b) = (m1.get(i, j), m2.get(i, j));
                    assert!(
                        (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                        "{} / {}: local {a}, whole {b}",
                        sys.coordinate_name(i),
                        sys.coordinate_name(j)
                    );
                }
            }
        }
    }

    #[test]
    fn directional_derivatives_equal_the_products_of_the_linearised_matrices() {
        let mut f = Flight::new(FlightParams::paper_takeoff(), 5).unwrap();
        for _ in 0..30 {
            f.step().unwrap();
        }
        let sys = f.system();
        let n = sys.dim();
        let (q, v, a) = (
            f.solver().positions().to_vec(),
            f.solver().velocities().to_vec(),
            f.solver().accelerations().to_vec(),
        );
        let x = Kinematics {
            q: &q,
            v: &v,
            a: &a,
        };
        let dir = |k: usize| -> Vec<f64> {
            (0..n)
                .map(|i| 1e-3 * (((i * 7 + k * 5) % 11) as f64 - 5.0))
                .collect()
        };
        let (dv0, da0, dv1, da1) = (dir(0), dir(1), dir(2), dir(3));
        let (mut o0, mut o1) = (vec![0.0; n], vec![0.0; n]);
        let given = sys
            .directional_derivatives(
                f.time_s(),
                x,
                [&dv0, &dv1],
                [&da0, &da1],
                [&mut o0, &mut o1],
            )
            .unwrap();
        assert!(given);
        let w = sys.coupling_width();
        let mut r = vec![0.0; n];
        let mut d = Linearization::zeros(n, w);
        sys.linearize_local(f.time_s(), x, &mut r, &mut d);
        let mut worst = 0.0f64;
        for (dv, da, o) in [(&dv0, &da0, &o0), (&dv1, &da1, &o1)] {
            let (mut cv, mut ma) = (vec![0.0; n], vec![0.0; n]);
            d.c.mul_vec(dv, &mut cv);
            d.m.mul_vec(da, &mut ma);
            for i in 0..n {
                let want = cv[i] + ma[i];
                worst = worst.max((o[i] - want).abs() / (1.0 + want.abs()));
            }
        }
        assert!(worst < 1e-12, "largest relative difference {worst:e}");
    }
}
