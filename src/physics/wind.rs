//! The wind the flight sees: a mean profile by altitude (calm, the paper's polynomial (15), a
//! default whole-flight profile, or a table) plus optional gusts, as a velocity field of
//! position and time.
//!
//! Axes everywhere: x east, y north, z up, from the launch point. The paper's x₁, x₂ are
//! horizontal without a stated compass direction; they are taken here as east and north.

use std::any::TypeId;
use std::sync::Arc;

use num_dual::Dual2_64;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use wide::f64x4;

use super::Scalar;
use super::gust::{GustError, GustParams, Gusts, sin_cos4};
use super::vertical::{VerticalAirMotion, VerticalError, VerticalParams};

/// Reference height z₁ of the paper's polynomial (15), m.
pub const PAPER_Z1_M: f64 = 1000.0;

/// Why a wind could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WindError {
    /// A CSV line has the wrong number of fields.
    #[error(
        "wind table line {line}: expected 3 or 4 fields (altitude_m, u_mps, v_mps[, w_mps]), found {found}"
    )]
    FieldCount {
        /// 1-based line number in the CSV text.
        line: usize,
        /// Number of comma-separated fields found.
        found: usize,
    },
    /// A CSV field is not a number.
    #[error("wind table line {line}, field {field} ({name}): {text:?} is not a number")]
    NotANumber {
        /// 1-based line number.
        line: usize,
        /// 1-based field number.
        field: usize,
        /// Column name.
        name: &'static str,
        /// The offending text.
        text: String,
    },
    /// The CSV has a header (or other text line) somewhere other than before the first row.
    #[error("wind table line {line}: a header is only allowed before the first data row")]
    MisplacedHeader {
        /// 1-based line number.
        line: usize,
    },
    /// The table has no rows.
    #[error("wind table has no rows")]
    Empty,
    /// Columns of different lengths.
    #[error("wind table columns differ in length: {altitudes} altitudes, {column} has {len}")]
    LengthMismatch {
        /// Number of altitudes.
        altitudes: usize,
        /// The column that differs.
        column: &'static str,
        /// Its length.
        len: usize,
    },
    /// Altitudes not strictly increasing.
    #[error(
        "wind table row {row}: altitude {altitude_m} m is not above the previous {previous_m} m"
    )]
    NotIncreasing {
        /// 0-based row index.
        row: usize,
        /// The previous row's altitude.
        previous_m: f64,
        /// This row's altitude.
        altitude_m: f64,
    },
    /// A value is NaN or infinite.
    #[error("wind table row {row}: {column} = {value} is not finite")]
    NonFinite {
        /// 0-based row index.
        row: usize,
        /// Column name.
        column: &'static str,
        /// The value.
        value: f64,
    },
    /// `kind: table` without the table's text.
    #[error("wind.kind = table needs the table file (wind.table_file) to be read by the caller")]
    MissingTable,
    /// Invalid gust parameters.
    #[error(transparent)]
    Gust(#[from] GustError),
    /// Invalid vertical-air-motion parameters.
    #[error(transparent)]
    Vertical(#[from] VerticalError),
}

/// Wind by altitude from a table: linear interpolation between rows, held constant below the
/// first and above the last.
#[derive(Debug, Clone, PartialEq)]
pub struct WindTable {
    altitude_m: Vec<f64>,
    velocity_mps: Vec<[f64; 3]>,
}

const COLUMNS: [&str; 4] = ["altitude_m", "u_mps", "v_mps", "w_mps"];

impl WindTable {
    /// A table from columns: altitudes strictly increasing, east u, north v and optional
    /// vertical w (zero if `None`), all finite and of one length.
    pub fn new(
        altitude_m: Vec<f64>,
        u_mps: Vec<f64>,
        v_mps: Vec<f64>,
        w_mps: Option<Vec<f64>>,
    ) -> Result<Self, WindError> {
        let n = altitude_m.len();
        if n == 0 {
            return Err(WindError::Empty);
        }
        for (column, len) in [("u_mps", u_mps.len()), ("v_mps", v_mps.len())]
            .into_iter()
            .chain(w_mps.as_ref().map(|w| ("w_mps", w.len())))
        {
            if len != n {
                return Err(WindError::LengthMismatch {
                    altitudes: n,
                    column,
                    len,
                });
            }
        }
        let w = w_mps.unwrap_or_else(|| vec![0.0; n]);
        let rows: Vec<[f64; 4]> = (0..n)
            .map(|i| [altitude_m[i], u_mps[i], v_mps[i], w[i]])
            .collect();
        Self::from_rows(&rows)
    }

    /// A table from rows `[altitude_m, u_mps, v_mps, w_mps]`, validated as in [`WindTable::new`].
    pub fn from_rows(rows: &[[f64; 4]]) -> Result<Self, WindError> {
        if rows.is_empty() {
            return Err(WindError::Empty);
        }
        for (row, r) in rows.iter().enumerate() {
            for (column, &value) in COLUMNS.iter().zip(r) {
                if !value.is_finite() {
                    return Err(WindError::NonFinite { row, column, value });
                }
            }
            if row > 0 && r[0] <= rows[row - 1][0] {
                return Err(WindError::NotIncreasing {
                    row,
                    previous_m: rows[row - 1][0],
                    altitude_m: r[0],
                });
            }
        }
        Ok(Self {
            altitude_m: rows.iter().map(|r| r[0]).collect(),
            velocity_mps: rows.iter().map(|r| [r[1], r[2], r[3]]).collect(),
        })
    }

    /// Parses CSV text: `altitude_m, u_mps, v_mps[, w_mps]` per line; blank lines and lines
    /// starting with `#` are skipped; one header line of text before the first row is allowed.
    pub fn from_csv(text: &str) -> Result<Self, WindError> {
        let mut rows = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let content = raw.trim();
            if content.is_empty() || content.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = content.split(',').map(str::trim).collect();
            let parsed: Vec<Result<f64, _>> = fields.iter().map(|f| f.parse::<f64>()).collect();
            if parsed.iter().all(Result::is_err) {
                if rows.is_empty() {
                    continue; // the header
                }
                return Err(WindError::MisplacedHeader { line });
            }
            if !(3..=4).contains(&fields.len()) {
                return Err(WindError::FieldCount {
                    line,
                    found: fields.len(),
                });
            }
            let mut row = [0.0; 4];
            for (j, p) in parsed.into_iter().enumerate() {
                row[j] = p.map_err(|_| WindError::NotANumber {
                    line,
                    field: j + 1,
                    name: COLUMNS[j],
                    text: fields[j].to_string(),
                })?;
            }
            rows.push(row);
        }
        Self::from_rows(&rows)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.altitude_m.len()
    }

    /// Whether the table is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.altitude_m.is_empty()
    }

    fn velocity<T: Scalar>(&self, z_m: T) -> [T; 3] {
        let z = z_m.re();
        let n = self.altitude_m.len();
        // First row above z; the segment is [j−1, j].
        let j = self.altitude_m.partition_point(|&a| a <= z);
        if j == 0 {
            return self.velocity_mps[0].map(T::from);
        }
        if j == n {
            return self.velocity_mps[n - 1].map(T::from);
        }
        let (z0, z1) = (self.altitude_m[j - 1], self.altitude_m[j]);
        let s = (z_m - z0) / (z1 - z0);
        let (a, b) = (self.velocity_mps[j - 1], self.velocity_mps[j]);
        [0, 1, 2].map(|k| s * (b[k] - a[k]) + a[k])
    }
}

/// Parameters of the default whole-flight profile:
/// u(z) = u_bl·f(z) + u_jet·exp(−½((z − z_jet)/w_jet)²), likewise v, with the boundary-layer
/// shape f(z) = ln(1 + z/z₀)/ln(1 + h/z₀) below the boundary-layer top h and 1 above (a log
/// law from zero at the ground). Keys of the launch config's `wind.profile` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DefaultProfile {
    /// Roughness length z₀, m (default: `0.1`, open country).
    pub roughness_length_m: f64,
    /// Top of the boundary layer h, m (default: `1000.0`).
    pub boundary_layer_top_m: f64,
    /// East wind at and above the boundary-layer top, m/s (default: `5.0`).
    pub boundary_layer_u_mps: f64,
    /// North wind at and above the boundary-layer top, m/s (default: `2.0`).
    pub boundary_layer_v_mps: f64,
    /// Altitude of the jet-stream core, m (default: `11000.0`).
    pub jet_altitude_m: f64,
    /// East wind added at the jet core, m/s (default: `30.0`, a westerly jet of 35 m/s).
    pub jet_u_mps: f64,
    /// North wind added at the jet core, m/s (default: `0.0`).
    pub jet_v_mps: f64,
    /// Gaussian half-width (standard deviation) of the jet in altitude, m (default: `3000.0`).
    pub jet_width_m: f64,
}

impl Default for DefaultProfile {
    fn default() -> Self {
        Self {
            roughness_length_m: 0.1,
            boundary_layer_top_m: 1000.0,
            boundary_layer_u_mps: 5.0,
            boundary_layer_v_mps: 2.0,
            jet_altitude_m: 11_000.0,
            jet_u_mps: 30.0,
            jet_v_mps: 0.0,
            jet_width_m: 3000.0,
        }
    }
}

impl DefaultProfile {
    fn velocity<T: Scalar>(&self, z_m: T) -> [T; 3] {
        let z = z_m.re();
        let bl = if z <= 0.0 {
            T::from(0.0)
        } else if z >= self.boundary_layer_top_m {
            T::from(1.0)
        } else {
            let norm = (self.boundary_layer_top_m / self.roughness_length_m).ln_1p();
            (z_m / self.roughness_length_m).ln_1p() / norm
        };
        let x = (z_m - self.jet_altitude_m) / self.jet_width_m;
        let jet = (x * x * -0.5).exp();
        [
            bl * self.boundary_layer_u_mps + jet * self.jet_u_mps,
            bl * self.boundary_layer_v_mps + jet * self.jet_v_mps,
            T::from(0.0),
        ]
    }
}

/// Random Fourier modes of one horizontal component of a [`MeanWindError`].
const ERROR_MODES: usize = 16;

/// The error of a forecast mean wind, drawn for one member of an ensemble: the horizontal
/// wind's speed scaled by a factor, plus a smooth random offset by altitude in each
/// horizontal component.
///
/// The offset is a Gaussian process of standard deviation σ and correlation
/// exp(−Δz²/(2L²)) in altitude, drawn as a sum of random Fourier features (Rahimi & Recht,
/// 2007): σ·√(2/K)·Σ cos(κ_k z + φ_k), κ_k ~ N(0, 1/L²), φ_k ~ U(0, 2π). Smooth, so the
/// air's acceleration and the Jacobian see exact derivatives; each member's error is one draw.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanWindError {
    /// Factor on the horizontal mean wind.
    pub speed_factor: f64,
    /// (κ, φ) per mode and component (east, north), with the common amplitude σ·√(2/K).
    modes: [[(f64, f64); ERROR_MODES]; 2],
    amplitude_mps: f64,
}

impl MeanWindError {
    /// Draws an error: speed factor 1 + `speed_sigma`·N(0, 1) (floored at 0), offsets of
    /// standard deviation `offset_sigma_mps` and correlation length `correlation_m`.
    pub fn sample(
        speed_sigma: f64,
        offset_sigma_mps: f64,
        correlation_m: f64,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let speed_factor = (1.0 + speed_sigma * super::normal(rng)).max(0.0);
        let modes = std::array::from_fn(|_| {
            std::array::from_fn(|_| {
                let kappa = super::normal(rng) / correlation_m;
                let phase = rng.random::<f64>() * std::f64::consts::TAU;
                (kappa, phase)
            })
        });
        Self {
            speed_factor,
            modes,
            amplitude_mps: offset_sigma_mps * (2.0 / ERROR_MODES as f64).sqrt(),
        }
    }

    /// The offset at altitude `z_m` (east, north), m/s, with exact first and second
    /// derivatives on dual numbers: from the plain jet of `offset_jet` as
    /// v + v′h + ½v″h², h = z − re(z), whose derivative parts up to second order are v′ and v″.
    pub fn offset_mps<T: Scalar>(&self, z_m: T) -> [T; 2] {
        let z = z_m.re();
        let jet = self.offset_jet(z);
        if TypeId::of::<T>() == TypeId::of::<f64>() {
            return jet.map(|[v, _, _]| T::from(v));
        }
        let h = z_m - z;
        jet.map(|[v, v1, v2]| h * (h * (0.5 * v2) + v1) + v)
    }

    /// The offset (east, north) and its first and second derivatives in altitude at a plain
    /// `z_m`: m/s, 1/s, 1/(m·s). Four modes at a time: every wind evaluation of an ensemble
    /// member (every string point, Gauss point and Newton iteration) takes it, and mode by mode
    /// on second-order duals its cosines were a third of a member's time.
    fn offset_jet(&self, z_m: f64) -> [[f64; 3]; 2] {
        const { assert!(ERROR_MODES % 4 == 0) };
        let zz = f64x4::splat(z_m);
        self.modes.map(|modes| {
            let mut acc = [f64x4::splat(0.0); 3];
            for block in modes.chunks_exact(4) {
                let kappa = f64x4::from_array(std::array::from_fn(|l| block[l].0));
                let phase = f64x4::from_array(std::array::from_fn(|l| block[l].1));
                let (sin, cos) = sin_cos4(kappa.mul_add(zz, phase));
                acc[0] += cos;
                acc[1] -= kappa * sin;
                acc[2] -= kappa * kappa * cos;
            }
            acc.map(|a| a.reduce_add() * self.amplitude_mps)
        })
    }

    /// The largest |κ| of the offset's modes, rad/m (0 without an offset).
    pub fn largest_wavenumber_radpm(&self) -> f64 {
        if self.amplitude_mps == 0.0 {
            return 0.0;
        }
        self.modes
            .iter()
            .flatten()
            .fold(0.0, |m: f64, (kappa, _)| m.max(kappa.abs()))
    }

    fn apply<T: Scalar>(&self, z_m: T, v: [T; 3]) -> [T; 3] {
        if self.amplitude_mps == 0.0 {
            return [v[0] * self.speed_factor, v[1] * self.speed_factor, v[2]];
        }
        let o = self.offset_mps(z_m);
        [
            v[0] * self.speed_factor + o[0],
            v[1] * self.speed_factor + o[1],
            v[2],
        ]
    }
}

#[derive(Debug, Clone, PartialEq)]
enum MeanWind {
    Calm,
    Paper,
    Profile(DefaultProfile),
    Table(Arc<WindTable>),
}

/// A wind field: mean profile plus optional gusts and vertical air motion. Cheap to clone;
/// the caller may swap the flight's `Wind` at any simulation time (the node feeds profiles
/// from a topic).
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    mean: MeanWind,
    /// The forecast's error on the mean wind, for an ensemble member ([`MeanWindError`]).
    error: Option<Arc<MeanWindError>>,
    gusts: Option<Gusts>,
    vertical: Option<VerticalAirMotion>,
}

impl Default for Wind {
    fn default() -> Self {
        Self::calm()
    }
}

impl Wind {
    /// Still air.
    pub fn calm() -> Self {
        Self {
            mean: MeanWind::Calm,
            error: None,
            gusts: None,
            vertical: None,
        }
    }

    /// The paper's polynomial (15), fitted to the first two minutes of a sounding:
    /// v₁ = −2.8 + 1.0z′ + 22.2z′² − 26.6z′³, v₂ = 1.4 − 8.1z′ + 16.6z′² + 1.4z′³ m/s with
    /// z′ = z/1000 m. It holds only over the first kilometre: above z₁ = 1000 m it is held at its
    /// value there (−6.2, 11.3 m/s), below the ground at its ground value. No vertical wind.
    pub fn paper() -> Self {
        Self {
            mean: MeanWind::Paper,
            error: None,
            gusts: None,
            vertical: None,
        }
    }

    /// The default whole-flight profile ([`DefaultProfile`]).
    pub fn profile(params: DefaultProfile) -> Self {
        Self {
            mean: MeanWind::Profile(params),
            error: None,
            gusts: None,
            vertical: None,
        }
    }

    /// A table profile.
    pub fn table(table: WindTable) -> Self {
        Self {
            mean: MeanWind::Table(Arc::new(table)),
            error: None,
            gusts: None,
            vertical: None,
        }
    }

    /// A table profile parsed from CSV text (see [`WindTable::from_csv`]).
    pub fn table_from_csv(text: &str) -> Result<Self, WindError> {
        Ok(Self::table(WindTable::from_csv(text)?))
    }

    /// The same mean wind with gusts added (replacing any previous gusts).
    pub fn with_gusts(mut self, gusts: Gusts) -> Self {
        self.gusts = Some(gusts);
        self
    }

    /// The same mean wind without gusts.
    pub fn without_gusts(mut self) -> Self {
        self.gusts = None;
        self
    }

    /// The gusts, if any.
    pub fn gusts(&self) -> Option<&Gusts> {
        self.gusts.as_ref()
    }

    /// Carries the gust pattern (if any) with the mean wind at altitude `z_m` from `t_s` on,
    /// continuing from where it is (see [`Drift`](super::gust::Drift)).
    pub fn carry_gusts(&mut self, t_s: f64, z_m: f64) {
        if self.gusts.is_none() {
            return;
        }
        let u = self.mean_velocity(z_m);
        if let Some(g) = &mut self.gusts {
            g.carry(t_s, [u[0], u[1]]);
        }
    }

    /// Gives this field's gusts the drift of `previous`'s, so that a field replacing another
    /// (a wind message) continues the pattern where it was instead of moving it back.
    pub fn continue_drift_of(&mut self, previous: &Wind) {
        if let (Some(g), Some(p)) = (&mut self.gusts, &previous.gusts) {
            g.set_drift(p.drift());
        }
    }

    /// The same wind with vertical air motion added (replacing any previous one).
    pub fn with_vertical(mut self, vertical: VerticalAirMotion) -> Self {
        self.vertical = Some(vertical);
        self
    }

    /// The vertical air motion, if any.
    pub fn vertical(&self) -> Option<&VerticalAirMotion> {
        self.vertical.as_ref()
    }

    /// The same wind with the mean profile's error `error` (replacing any previous one).
    pub fn with_mean_error(mut self, error: MeanWindError) -> Self {
        self.error = Some(Arc::new(error));
        self
    }

    /// The same wind without its fluctuations (gusts and vertical air motion): the mean
    /// profile and its error only, what an ensemble member flies by default.
    pub fn without_fluctuations(mut self) -> Self {
        self.gusts = None;
        self.vertical = None;
        self
    }

    /// The mean profile's error, if any.
    pub fn mean_error(&self) -> Option<&MeanWindError> {
        self.error.as_deref()
    }

    /// Whether the field has a part that varies on metre scales (gusts or vertical air
    /// motion): the parts whose evaluation dominates a flight's cost.
    pub fn has_small_scales(&self) -> bool {
        self.gusts.is_some() || self.vertical.is_some()
    }

    /// The largest wavenumber of the field's random parts (gusts, vertical air motion, the
    /// mean wind's error), rad/m: over a distance r the field departs from its first-order
    /// expansion by at most about ½(k·r)² of its amplitude. The mean profiles vary on hundreds
    /// of metres and are not counted.
    pub fn largest_wavenumber_radpm(&self) -> f64 {
        let g = self
            .gusts
            .as_ref()
            .map_or(0.0, Gusts::largest_wavenumber_radpm);
        let v = self
            .vertical
            .as_ref()
            .map_or(0.0, VerticalAirMotion::largest_wavenumber_radpm);
        let e = self
            .error
            .as_ref()
            .map_or(0.0, |e| e.largest_wavenumber_radpm());
        g.max(v).max(e)
    }

    /// Mean wind only (no gusts) at altitude `z_m`, m/s (east, north, up), with its error if
    /// the wind has one.
    pub fn mean_velocity<T: Scalar>(&self, z_m: T) -> [T; 3] {
        let v = match &self.mean {
            MeanWind::Calm => [T::from(0.0); 3],
            MeanWind::Paper => paper_polynomial(z_m),
            MeanWind::Profile(p) => p.velocity(z_m),
            MeanWind::Table(t) => t.velocity(z_m),
        };
        match &self.error {
            Some(e) => e.apply(z_m, v),
            None => v,
        }
    }

    /// Air velocity (east, north, up), m/s, at `position_m` from the launch point and `t_s`.
    pub fn velocity<T: Scalar>(&self, position_m: [T; 3], t_s: f64) -> [T; 3] {
        let mut v = self.mean_velocity(position_m[2]);
        if let Some(g) = &self.gusts {
            let dv = g.velocity(position_m, t_s);
            for k in 0..3 {
                v[k] += dv[k];
            }
        }
        if let Some(w) = &self.vertical {
            v[2] += w.velocity(position_m, t_s);
        }
        v
    }
}

/// A velocity field and the derivatives the air's acceleration needs, at one plain position
/// and time: v, ∂vᵢ/∂xⱼ, ∂vᵢ/∂t, ∂²vᵢ/∂t∂xⱼ and (when asked) ∂²vᵢ/∂xⱼ∂xₗ.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FieldJet {
    /// Velocity, m/s.
    pub velocity: [f64; 3],
    /// ∂vᵢ/∂xⱼ, 1/s.
    pub gradient: [[f64; 3]; 3],
    /// ∂vᵢ/∂t, m/s².
    pub time_derivative: [f64; 3],
    /// ∂²vᵢ/∂t∂xⱼ, 1/(m·s)·m/s = 1/s².
    pub time_derivative_gradient: [[f64; 3]; 3],
    /// ∂²vᵢ/∂xⱼ∂xₗ, 1/(m·s) (zero unless asked for).
    pub hessian: [[[f64; 3]; 3]; 3],
}

/// How much of a [`FieldJet`] to take: the values a residual needs, with the mixed
/// derivatives ∂²v/∂t∂x, or also the spatial Hessian (both only for Jacobians).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum JetOrder {
    Values,
    First,
    Second,
}

/// `value + J·(position − x)` on the scalar: exact first derivatives by the chain rule from a
/// plain value and its gradient.
fn chained<T: Scalar>(
    value: [f64; 3],
    grad: [[f64; 3]; 3],
    position: [T; 3],
    x: [f64; 3],
) -> [T; 3] {
    if TypeId::of::<T>() == TypeId::of::<f64>() {
        return value.map(T::from);
    }
    let dx: [T; 3] = std::array::from_fn(|j| position[j] - x[j]);
    std::array::from_fn(|i| {
        T::from(value[i]) + dx[0] * grad[i][0] + dx[1] * grad[i][1] + dx[2] * grad[i][2]
    })
}

impl Wind {
    /// The whole field's [`FieldJet`] at a plain position: the mean profile (steady, a function
    /// of z alone, differentiated by second-order duals) plus the gusts (analytic). Every
    /// component of the wind adds its part here, so that [`Wind::local_acceleration`] and
    /// [`Wind::material_acceleration`] see it.
    pub fn jet(&self, x: [f64; 3], t_s: f64, second_order: bool) -> FieldJet {
        self.jet_of(
            x,
            t_s,
            if second_order {
                JetOrder::Second
            } else {
                JetOrder::First
            },
        )
    }

    /// The part of [`Wind::jet`] that plain values need: velocity, gradient and time
    /// derivative (the air's material acceleration), the second derivatives left zero. Its
    /// values are the jet's to the bit.
    pub fn jet_values(&self, x: [f64; 3], t_s: f64) -> FieldJet {
        self.jet_of(x, t_s, JetOrder::Values)
    }

    fn jet_of(&self, x: [f64; 3], t_s: f64, order: JetOrder) -> FieldJet {
        let second_order = order == JetOrder::Second;
        let mut j = match (&self.gusts, order) {
            (Some(g), JetOrder::Values) => g.jet_values(x, t_s),
            (Some(g), _) => g.jet(x, t_s, second_order),
            (None, _) => FieldJet::default(),
        };
        let m = self.mean_velocity(Dual2_64::from_re(x[2]).derivative());
        for (i, mi) in m.iter().enumerate() {
            j.velocity[i] += mi.re;
            j.gradient[i][2] += mi.v1;
            if second_order {
                j.hessian[i][2][2] += mi.v2;
            }
        }
        if let Some(w) = &self.vertical {
            // The second derivatives (zero for plain values) only for the Jacobian.
            let [value, dz, dt, dzz, dzt] = if order == JetOrder::Values {
                let [value, dz, dt] = w.value_and_derivatives(x[2], t_s);
                [value, dz, dt, 0.0, 0.0]
            } else {
                w.jet(x[2], t_s)
            };
            j.velocity[2] += value;
            j.gradient[2][2] += dz;
            j.time_derivative[2] += dt;
            j.time_derivative_gradient[2][2] += dzt;
            if second_order {
                j.hessian[2][2][2] += dzz;
            }
        }
        j
    }

    /// Local time derivative ∂u/∂t of the air velocity (east, north, up) at `position_m` and
    /// `t_s`, m/s², generic like [`Wind::velocity`] (exact first derivatives with respect to
    /// the position on dual numbers). The mean profiles are steady; the gusts' part is
    /// analytic. A wind component that varies in time contributes through [`Wind::jet`].
    pub fn local_acceleration<T: Scalar>(&self, position_m: [T; 3], t_s: f64) -> [T; 3] {
        let x = position_m.map(|p| p.re());
        if self.gusts.is_none() && self.vertical.is_none() {
            return [T::from(0.0); 3];
        }
        let j = if TypeId::of::<T>() == TypeId::of::<f64>() {
            self.jet_values(x, t_s)
        } else {
            self.jet(x, t_s, false)
        };
        chained(j.time_derivative, j.time_derivative_gradient, position_m, x)
    }

    /// Material acceleration of the air Du/Dt = ∂u/∂t + (∇u)·u at `position_m` and `t_s`,
    /// m/s², with exact first derivatives with respect to the position on dual numbers: what
    /// the air's inertial forces on a body, (ρV + Δm)·Du/Dt, are made of.
    pub fn material_acceleration<T: Scalar>(&self, position_m: [T; 3], t_s: f64) -> [T; 3] {
        self.velocity_and_material_acceleration(position_m, t_s).1
    }

    /// Whether the air is still everywhere and always (no mean wind, error, gusts or vertical
    /// motion): then nothing of the field needs evaluating.
    fn is_still(&self) -> bool {
        matches!(self.mean, MeanWind::Calm)
            && self.error.is_none()
            && self.gusts.is_none()
            && self.vertical.is_none()
    }

    /// [`Wind::velocity`] and [`Wind::material_acceleration`] from one pass over the field.
    pub fn velocity_and_material_acceleration<T: Scalar>(
        &self,
        position_m: [T; 3],
        t_s: f64,
    ) -> ([T; 3], [T; 3]) {
        if self.is_still() {
            return ([T::from(0.0); 3], [T::from(0.0); 3]);
        }
        let x = position_m.map(|p| p.re());
        let plain = TypeId::of::<T>() == TypeId::of::<f64>();
        let j = if plain {
            self.jet_values(x, t_s)
        } else {
            self.jet(x, t_s, true)
        };
        let value = j.material_acceleration();
        if plain {
            return (j.velocity.map(T::from), value.map(T::from));
        }
        (
            chained(j.velocity, j.gradient, position_m, x),
            chained(value, j.material_acceleration_gradient(), position_m, x),
        )
    }
}

impl FieldJet {
    /// Du/Dt = ∂u/∂t + (∇u)·u, m/s².
    pub fn material_acceleration(&self) -> [f64; 3] {
        let (v, g) = (self.velocity, self.gradient);
        std::array::from_fn(|i| {
            self.time_derivative[i] + g[i][0] * v[0] + g[i][1] * v[1] + g[i][2] * v[2]
        })
    }

    /// ∂(Du/Dt)ᵢ/∂xₗ = ∂²uᵢ/∂t∂xₗ + Σₖ(∂²uᵢ/∂xₖ∂xₗ·uₖ + ∂uᵢ/∂xₖ·∂uₖ/∂xₗ), 1/s²; needs the
    /// Hessian (a jet taken with `second_order`).
    pub fn material_acceleration_gradient(&self) -> [[f64; 3]; 3] {
        let (v, g) = (self.velocity, self.gradient);
        std::array::from_fn(|i| {
            std::array::from_fn(|l| {
                let mut s = self.time_derivative_gradient[i][l];
                for k in 0..3 {
                    s += self.hessian[i][k][l] * v[k] + g[i][k] * g[k][l];
                }
                s
            })
        })
    }
}

fn paper_polynomial<T: Scalar>(z_m: T) -> [T; 3] {
    let zr = z_m.re();
    let s = if zr <= 0.0 {
        T::from(0.0)
    } else if zr >= PAPER_Z1_M {
        T::from(1.0)
    } else {
        z_m / PAPER_Z1_M
    };
    let horner = |c: [f64; 4]| ((s * c[3] + c[2]) * s + c[1]) * s + c[0];
    [
        horner([-2.8, 1.0, 22.2, -26.6]),
        horner([1.4, -8.1, 16.6, 1.4]),
        T::from(0.0),
    ]
}

/// Which mean wind a launch config selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindKind {
    /// Still air.
    Calm,
    /// The paper's polynomial (15) ([`Wind::paper`]).
    Paper,
    /// The default whole-flight profile ([`DefaultProfile`]).
    #[default]
    Default,
    /// A CSV table ([`WindTable::from_csv`]) from `table_file`.
    Table,
}

/// The launch config's `wind` block.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WindConfig {
    /// `calm`, `paper`, `default` or `table` (default: `default`).
    pub kind: WindKind,
    /// Path of the CSV table for `kind: table`, as written in the config; the caller resolves
    /// and reads it (default: none).
    pub table_file: Option<String>,
    /// Parameters of the default profile, used by `kind: default` (defaults: [`DefaultProfile`]).
    pub profile: DefaultProfile,
    /// Gusts (default: off; parameters as in [`GustParams`]).
    pub gusts: GustParams,
    /// Vertical air motion (default: off; parameters as in [`VerticalParams`]).
    pub vertical: VerticalParams,
}

impl WindConfig {
    /// Builds the wind. `table_csv` is the text of `table_file` (required for `kind: table`);
    /// gusts, when enabled, are sampled from `rng`.
    pub fn build(&self, table_csv: Option<&str>, rng: &mut ChaCha8Rng) -> Result<Wind, WindError> {
        let wind = match self.kind {
            WindKind::Calm => Wind::calm(),
            WindKind::Paper => Wind::paper(),
            WindKind::Default => Wind::profile(self.profile),
            WindKind::Table => Wind::table_from_csv(table_csv.ok_or(WindError::MissingTable)?)?,
        };
        let wind = if self.gusts.enabled {
            wind.with_gusts(Gusts::sample(&self.gusts, rng)?)
        } else {
            wind
        };
        // Drawn after the gusts, so enabling it leaves the gusts of a seed as they were.
        Ok(if self.vertical.enabled {
            wind.with_vertical(VerticalAirMotion::sample(&self.vertical, rng)?)
        } else {
            wind
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual64, DualSVec64};

    #[test]
    fn mean_error_offset_and_its_derivatives_are_the_sum_of_its_modes() {
        use rand::SeedableRng;
        let e = MeanWindError::sample(0.1, 2.0, 4000.0, &mut ChaCha8Rng::seed_from_u64(3));
        for z in [0.0, 1234.5, 17_000.0, 34_999.9] {
            let got = e.offset_mps(Dual2_64::from_re(z).derivative());
            for (c, modes) in e.modes.iter().enumerate() {
                // Mode by mode with libm: a cos θ, −aκ sin θ, −aκ² cos θ.
                let (mut want, mut size) = ([0.0; 3], [0.0f64; 3]);
                for &(kappa, phase) in modes {
                    let (sin, cos) = (kappa * z + phase).sin_cos();
                    let a = e.amplitude_mps;
                    let terms = [a * cos, -a * kappa * sin, -a * kappa * kappa * cos];
                    for k in 0..3 {
                        want[k] += terms[k];
                        size[k] += terms[k].abs();
                    }
                }
                let g = [got[c].re, got[c].v1, got[c].v2];
                for k in 0..3 {
                    // Round-off of the sum of its terms, order by order.
                    let tol = 1e-14 * size[k];
                    assert!(
                        (g[k] - want[k]).abs() <= tol,
                        "z {z} c {c} order {k}: {g:?} {want:?}"
                    );
                }
            }
            let plain = e.offset_mps(z);
            assert_eq!(plain, [got[0].re, got[1].re]);
        }
    }

    #[test]
    fn profile_derivative_matches_finite_difference() {
        let winds = [
            Wind::paper(),
            Wind::profile(DefaultProfile::default()),
            Wind::table(
                WindTable::from_rows(&[[0.0, 1.0, 2.0, 0.0], [500.0, 4.0, -1.0, 0.5]]).unwrap(),
            ),
        ];
        for w in &winds {
            for z in [3.0, 250.0, 700.0, 9000.0] {
                let d = w.mean_velocity(Dual64::from_re(z).derivative());
                let h = 1e-4;
                let (a, b) = (w.mean_velocity(z + h), w.mean_velocity(z - h));
                for k in 0..3 {
                    let fd = (a[k] - b[k]) / (2.0 * h);
                    assert!((d[k].eps - fd).abs() < 1e-6, "{w:?} z={z} k={k}");
                }
            }
        }
    }

    /// The air's accelerations against finite differences of the velocity field, and their
    /// dual-number position derivatives against finite differences of themselves.
    #[test]
    fn local_and_material_accelerations_match_finite_differences() {
        let gusts = Gusts::from_seed(
            &GustParams {
                enabled: true,
                sigma_mps: 0.8,
                ..GustParams::default()
            },
            3,
        )
        .unwrap();
        let table =
            WindTable::from_rows(&[[0.0, 1.0, 2.0, 0.2], [5000.0, 14.0, -1.0, 0.5]]).unwrap();
        let mut carried = Wind::table(table.clone()).with_gusts(gusts.clone());
        carried.carry_gusts(20.0, 1500.0);
        // Weaker aloft, with x at 1500 m inside the taper: its product-rule terms hold too.
        let tapered = Gusts::from_seed(
            &GustParams {
                enabled: true,
                sigma_mps: 0.8,
                aloft_ratio: 0.3,
                aloft_from_m: 1000.0,
                aloft_to_m: 2500.0,
                ..GustParams::default()
            },
            3,
        )
        .unwrap();
        for w in [
            Wind::profile(DefaultProfile::default()).with_gusts(gusts.clone()),
            Wind::table(table).with_gusts(gusts),
            // The pattern carried by the mean wind since t = 20 s: the time derivatives hold.
            carried,
            Wind::profile(DefaultProfile::default()).with_gusts(tapered),
        ] {
            let (x, t) = ([30.0, -12.0, 1500.0], 41.0);
            let (h, ht) = (1e-3, 1e-4);
            let v = |x: [f64; 3], t: f64| w.velocity(x, t);
            let u = v(x, t);
            let local: [f64; 3] = w.local_acceleration(x, t);
            let material: [f64; 3] = w.material_acceleration(x, t);
            for i in 0..3 {
                let dt = (v(x, t + ht)[i] - v(x, t - ht)[i]) / (2.0 * ht);
                let mut conv = 0.0;
                for (k, uk) in u.iter().enumerate() {
                    let (mut a, mut b) = (x, x);
                    a[k] += h;
                    b[k] -= h;
                    conv += (v(a, t)[i] - v(b, t)[i]) / (2.0 * h) * uk;
                }
                assert!(
                    (local[i] - dt).abs() < 1e-6,
                    "local {i}: {} vs {dt}",
                    local[i]
                );
                let want = dt + conv;
                assert!(
                    (material[i] - want).abs() < 1e-5 * (1.0 + want.abs()),
                    "material {i}: {} vs {want}",
                    material[i]
                );
            }
            let xd: [DualSVec64<3>; 3] =
                std::array::from_fn(|k| DualSVec64::<3>::from_re(x[k]).derivative(k));
            for (f, name) in [
                (
                    &Wind::local_acceleration::<DualSVec64<3>> as &dyn Fn(_, _, _) -> _,
                    "local",
                ),
                (&Wind::material_acceleration::<DualSVec64<3>>, "material"),
            ] {
                let d: [DualSVec64<3>; 3] = f(&w, xd, t);
                for l in 0..3 {
                    let (mut a, mut b) = (x, x);
                    a[l] += h;
                    b[l] -= h;
                    let (fa, fb): ([f64; 3], [f64; 3]) = if name == "local" {
                        (w.local_acceleration(a, t), w.local_acceleration(b, t))
                    } else {
                        (w.material_acceleration(a, t), w.material_acceleration(b, t))
                    };
                    for i in 0..3 {
                        let fd = (fa[i] - fb[i]) / (2.0 * h);
                        let got = d[i].eps.0.as_ref().map_or(0.0, |g| g[l]);
                        assert!((got - fd).abs() < 1e-5, "{name} ∂{i}/∂x{l}: {got} vs {fd}");
                    }
                }
            }
        }
    }

    /// Carried with the mean wind, the gust pattern a point drifting with that wind meets is
    /// the pattern a fixed point meets in still air: the same values, and an air acceleration
    /// of the gusts' own frequencies (at most σ·ω_max-ish), not of the drift across them.
    #[test]
    fn gusts_carried_by_the_mean_wind_move_with_it() {
        let params = GustParams {
            enabled: true,
            sigma_mps: 1.0,
            ..GustParams::default()
        };
        let gusts = Gusts::from_seed(&params, 8).unwrap();
        let jet = [30.0, -10.0, 0.0];
        let uniform =
            WindTable::from_rows(&[[0.0, jet[0], jet[1], 0.0], [40_000.0, jet[0], jet[1], 0.0]])
                .unwrap();
        let mut windy = Wind::table(uniform.clone()).with_gusts(gusts.clone());
        let still = Wind::calm().with_gusts(gusts.clone());
        windy.carry_gusts(0.0, 1000.0);
        let (mut worst_v, mut worst_a_carried, mut worst_a_fixed) = (0.0f64, 0.0f64, 0.0f64);
        // For contrast, the same field with the pattern left on the ground (never carried).
        let fixed = Wind::table(uniform).with_gusts(gusts);
        // From just after t = 0: up to the instant it is set, the rate before (none) holds.
        for k in 1..400 {
            let t = k as f64 * 0.25;
            let p = [jet[0] * t, jet[1] * t, 1000.0];
            let (a, b) = (windy.velocity(p, t), still.velocity([0.0, 0.0, 1000.0], t));
            for c in 0..3 {
                worst_v = worst_v.max((a[c] - (b[c] + jet[c])).abs());
            }
            let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            worst_a_carried = worst_a_carried.max(norm(windy.material_acceleration(p, t)));
            worst_a_fixed = worst_a_fixed.max(norm(fixed.material_acceleration(p, t)));
        }
        println!(
            "carried: largest difference from the still-air pattern {worst_v:.2e} m/s; largest \
             |Du/Dt| {worst_a_carried:.2} m/s² carried, {worst_a_fixed:.2} m/s² left on the ground"
        );
        assert!(worst_v < 1e-9, "{worst_v}");
        assert!(
            worst_a_fixed > 3.0 * worst_a_carried,
            "{worst_a_fixed} vs {worst_a_carried}"
        );
    }

    #[test]
    fn wind_is_send_sync_clone() {
        fn check<W: Send + Sync + Clone + std::fmt::Debug>() {}
        check::<Wind>();
    }
}
