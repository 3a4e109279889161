//! The RS41 calibration array (51 fragments of 16 bytes) and the count ↔ PTU conversions:
//! the decoders' formulas, and the simulator calibration that inverts them exactly.

use super::crc16::crc16;

/// Bytes in the calibration array.
pub const CAL_LEN: usize = FRAGMENTS * FRAGMENT_LEN;
/// Fragments in the array; frame n carries fragment n mod 51.
pub const FRAGMENTS: usize = 51;
/// Bytes per fragment.
pub const FRAGMENT_LEN: usize = 16;

/// Offsets into the calibration array.
pub mod offset {
    /// u16 CRC of bytes 0x002..0x320.
    pub const CRC: usize = 0x000;
    /// u16 TX frequency, 400 MHz + value/64 × 10 kHz.
    pub const FREQUENCY: usize = 0x002;
    /// `char[8]` serial.
    pub const SERIAL: usize = 0x00D;
    /// u16 firmware version.
    pub const FIRMWARE: usize = 0x015;
    /// f32 reference resistors Rf1, Rf2.
    pub const RF: usize = 0x03D;
    /// f32 humidity reference capacitances Cf1, Cf2.
    pub const CF: usize = 0x045;
    /// `f32[3]` temperature polynomial.
    pub const CO1: usize = 0x04D;
    /// `f32[3]` temperature calibration.
    pub const CAL_T1: usize = 0x059;
    /// `f32[2]` humidity calibration.
    pub const CAL_H: usize = 0x075;
    /// `f32[42]` humidity matrix.
    pub const MTX_H: usize = 0x07D;
    /// `f32[3]` humidity-sensor temperature polynomial.
    pub const CO2: usize = 0x125;
    /// `f32[3]` humidity-sensor temperature calibration.
    pub const CAL_T2: usize = 0x131;
    /// `char[10]` variant, e.g. `RS41-SGP`.
    pub const VARIANT: usize = 0x218;
    /// `char[10]` mainboard, e.g. `RSM421`.
    pub const MAINBOARD: usize = 0x222;
    /// `f32[3]` humidity pressure factors corHp.
    pub const COR_H: usize = 0x2A6;
    /// `f32[12]` humidity pressure-correction temperature cubics corHt.
    pub const COR_HT: usize = 0x2BA;
    /// i16 burst-kill countdown, s (0xFFFF: none).
    pub const BURST_TIMER: usize = 0x320;
    /// End of the bytes the array CRC covers.
    pub const CRC_END: usize = 0x320;
}

/// Offsets of the 18 stored pressure coefficients by decoder index (P0..P24); indices not
/// listed are zero.
pub const PRESSURE_COEFF_AT: [(usize, usize); 18] = [
    (0, 0x25E),
    (4, 0x262),
    (8, 0x266),
    (12, 0x26A),
    (16, 0x26E),
    (20, 0x272),
    (24, 0x276),
    (1, 0x27A),
    (5, 0x27E),
    (9, 0x282),
    (13, 0x286),
    (2, 0x28A),
    (6, 0x28E),
    (10, 0x292),
    (14, 0x296),
    (3, 0x29A),
    (7, 0x29E),
    (11, 0x2A2),
];

/// Fragments a decoder must hold to show temperature.
pub const TEMPERATURE_FRAGMENTS: &[std::ops::RangeInclusive<usize>] = &[3..=6];
/// Fragments a decoder must hold to show humidity (besides temperature).
pub const HUMIDITY_FRAGMENTS: &[std::ops::RangeInclusive<usize>] = &[3..=0x13, 0x2A..=0x2E];
/// Fragments a decoder must hold to show pressure.
pub const PRESSURE_FRAGMENTS: &[std::ops::RangeInclusive<usize>] = &[0x21..=0x21, 0x25..=0x2A];

/// The simulator's reference-resistor count scale: counts per ohm.
pub const SIM_COUNTS_PER_OHM: f64 = 175.0;
/// The simulator's reference resistors, Ω.
pub const SIM_RF: [f32; 2] = [750.0, 1100.0];
/// Vaisala's temperature polynomial, which the simulator reuses for both sensors.
pub const SIM_CO1: [f32; 3] = [-243.911, 0.187_654, 8.2e-6];
/// The air-temperature sensor's calibration (gain, offset °C, relative correction), of the
/// size a real sonde's has.
pub const SIM_CAL_T1: [f32; 3] = [1.12, -0.05, 0.003];
/// The humidity-sensor temperature sensor's calibration.
pub const SIM_CAL_T2: [f32; 3] = [1.25, -0.25, 0.006];
/// Humidity reference capacitances Cf1, Cf2, pF.
pub const SIM_CF: [f32; 2] = [0.0, 47.0];
/// Humidity calibration calH: the sensor's dry capacitance (pF) and the scale of the
/// normalised capacitance Cp = (C/calH₀ − 1)·calH₁.
pub const SIM_CAL_H: [f32; 2] = [44.0, 5.0];
/// Pressure factors corHp of the humidity correction.
pub const SIM_COR_HP: [f32; 3] = [0.05, 1.5e-4, 1.2e-4];
/// Temperature cubics corHt of the humidity correction (3 × 4).
pub const SIM_COR_HT: [f32; 12] = [
    -0.02, 0.3, -0.5, 0.35, -10.0, 40.0, -15.0, -20.0, 8.0, -35.0, 12.0, 22.0,
];
/// How far the RS41 heats its humidity sensor above the air, °C: the sensor's own
/// temperature (MEAS 0x12) reads this much warmer, and the decoders' matrix method
/// converts its relative humidity back to the air's with the vapour pressures at both.
pub const SIM_HUMIDITY_SENSOR_HEATING_C: f64 = 5.0;
/// Humidity reference counts (f1, f2) of the simulator.
pub const SIM_HUMIDITY_REF: [u32; 2] = [200_000, 1_200_000];
/// Pressure low reference count of the simulator.
pub const SIM_PRESSURE_F1: u32 = 1_000;
/// Pressure count span f2 − f1 of the simulator: with P24 = 100 the pressure is about
/// 100 (f2 − f1)/(f − f1) hPa, which keeps every pressure above about 1 hPa inside a u24 count.
pub const SIM_PRESSURE_SPAN: u32 = 167_000;
/// The simulator's pressure polynomial by decoder index (P0..P24; 15, 17–19 and 21–23 are not
/// stored): P ≈ a0 with small terms in the sensor temperature a1 (°C) and in a0², a0³…, of
/// the size a real sensor's corrections have (a few hPa at most); monotone in a0.
pub const SIM_PRESSURE_POLY: [f32; 25] = [
    0.15, 2.0e-3, -3.0e-5, 1.0e-7, // a0⁰ · a1^k
    1.0, 4.0e-5, -6.0e-7, 2.0e-9, // a0¹
    2.0e-6, -1.0e-8, 5.0e-11, -1.0e-13, // a0²
    -1.0e-9, 4.0e-12, -1.0e-14, 0.0, // a0³
    5.0e-13, 0.0, 0.0, 0.0, // a0⁴
    -1.0e-16, 0.0, 0.0, 0.0,   // a0⁵
    100.0, // P24: the count scale
];
/// Fragments a real RS41 leaves all zero (seen in real calibration arrays); every other
/// fragment carries data, and so does the simulator's (pressure ones only with a sensor).
pub const ZERO_FRAGMENTS: [usize; 4] = [0x10, 0x11, 0x14, 0x1D];
/// Fragments holding only the pressure polynomial, all zero without a pressure sensor.
pub const PRESSURE_ONLY_FRAGMENTS: std::ops::RangeInclusive<usize> = 0x26..=0x29;
/// Byte ranges of factory data that ground stations do not read (board configuration and
/// serials, further sensor constants). A real sonde fills them; the simulator writes a fixed
/// pattern of its own so the fragments are not empty and the CRC covers realistic content.
const FACTORY_FILL: [std::ops::Range<usize>; 7] = [
    0x004..0x00D,
    0x017..0x03D,
    0x150..0x160,
    0x160..0x1D0,
    0x1E0..0x218,
    0x22C..0x25E,
    0x2EA..0x320,
];

/// Saturation vapour pressure ratio e_s(tu)/e_s(t) of the matrix method (Hyland–Wexler).
fn vapour_ratio(t_c: f64, tu_c: f64) -> f64 {
    saturation_vapour_pressure_pa(tu_c + 273.15) / saturation_vapour_pressure_pa(t_c + 273.15)
}

/// The coefficients of a platinum-resistor channel (air or humidity-sensor temperature).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemperatureCoefficients {
    /// Reference resistors Rf1, Rf2, Ω.
    pub rf: [f64; 2],
    /// Polynomial co.
    pub co: [f64; 3],
    /// Calibration calT (gain, offset, relative correction).
    pub cal_t: [f64; 3],
}

impl TemperatureCoefficients {
    /// The decoders' formula: °C from a count triple.
    pub fn temperature_c(&self, counts: [u32; 3]) -> f64 {
        let [f, f1, f2] = counts.map(f64::from);
        let [rf1, rf2] = self.rf;
        let g = (f2 - f1) / (rf2 - rf1);
        let rb = (f1 * rf2 - f2 * rf1) / (f2 - f1);
        let r = (f / g - rb) * self.cal_t[0];
        (self.co[0] + self.co[1] * r + self.co[2] * r * r + self.cal_t[1]) * (1.0 + self.cal_t[2])
    }

    /// The count triple that reads `t_c`, with references at `SIM_COUNTS_PER_OHM` (so the
    /// offset Rb is zero).
    pub fn counts(&self, t_c: f64) -> [u32; 3] {
        let [a, b, c] = self.co;
        let target = t_c / (1.0 + self.cal_t[2]) - self.cal_t[1];
        // Solve a + bR + cR² = target for the positive root, in the form that stays exact as
        // c → 0.
        let disc = (b * b - 4.0 * c * (a - target)).max(0.0);
        let r = 2.0 * (target - a) / (b + disc.sqrt()) / self.cal_t[0];
        let k = SIM_COUNTS_PER_OHM;
        [
            clamp_u24(r * k),
            clamp_u24(self.rf[0] * k),
            clamp_u24(self.rf[1] * k),
        ]
    }
}

/// The coefficients of the humidity capacitor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumidityCoefficients {
    /// Reference capacitances Cf1, Cf2, pF.
    pub cf: [f64; 2],
    /// calH.
    pub cal_h: [f64; 2],
    /// The 7 × 6 matrix mtxH, row j for Cp^j, column k for ((Tu − 20)/180)^k.
    pub mtx_h: [f64; 42],
    /// corHp.
    pub cor_hp: [f64; 3],
    /// corHt.
    pub cor_ht: [f64; 12],
}

impl HumidityCoefficients {
    /// Normalised capacitance Cp of the count fraction fh = (f − f1)/(f2 − f1).
    fn cp(&self, fh: f64) -> f64 {
        let cap = self.cf[0] + (self.cf[1] - self.cf[0]) * fh;
        (cap / self.cal_h[0] - 1.0) * self.cal_h[1]
    }

    /// Cp corrected for pressure with corHp (3 factors b_i) and corHt (3 cubics L_i in the
    /// normalised sensor temperature): Cp − Σ L_i·(b_i·p/(1 + b_i·p) − b_i·Cp^i/(1 + b_i)),
    /// p in units of 1000 hPa.
    fn corrected_cp(&self, cp: f64, tu_c: f64, p_hpa: f64) -> f64 {
        let tn = (tu_c - 20.0) / 180.0;
        let p = p_hpa / 1000.0;
        let mut correction = 0.0;
        let mut cp_i = 1.0;
        for i in 0..3 {
            let mut l = 0.0;
            let mut tn_j = 1.0;
            for j in 0..4 {
                l += self.cor_ht[4 * i + j] * tn_j;
                tn_j *= tn;
            }
            let b = self.cor_hp[i];
            correction += l * (b * p / (1.0 + b * p) - b * cp_i / (1.0 + b));
            cp_i *= cp;
        }
        cp - correction
    }

    /// The matrix method (the reference decoder's second, "advanced" one), before clamping:
    /// Σ mtxH\[j\]\[k\]·Cp^j·((Tu − 20)/180)^k · e_s(Tu)/e_s(T), with Cp corrected for the
    /// ambient pressure `p_hpa` (measured, or estimated from the altitude).
    pub fn matrix_rh(&self, fh: f64, t_c: f64, tu_c: f64, p_hpa: f64) -> f64 {
        let cp = self.corrected_cp(self.cp(fh), tu_c, p_hpa);
        let tn = (tu_c - 20.0) / 180.0;
        let mut rh = 0.0;
        let mut cp_j = 1.0;
        for j in 0..7 {
            let mut tn_k = 1.0;
            for k in 0..6 {
                rh += self.mtx_h[6 * j + k] * cp_j * tn_k;
                tn_k *= tn;
            }
            cp_j *= cp;
        }
        rh * vapour_ratio(t_c, tu_c)
    }

    /// The empirical method (the reference decoder's first one), before clamping: linear in
    /// fh with a1 = 350/calH₀, a0 = 7.5, and temperature compensations in the air
    /// temperature below 0, −20 and −40 °C.
    pub fn empirical_rh(&self, fh: f64, t_c: f64) -> f64 {
        let a1 = 350.0 / self.cal_h[0];
        let mut rh = 100.0 * (a1 * fh - 7.5) - t_c / 5.5;
        rh *= empirical_cold_factor(t_c);
        rh
    }

    /// The count fraction at which the empirical method reads `rh_pct` at `t_c`.
    pub fn empirical_fraction(&self, rh_pct: f64, t_c: f64) -> f64 {
        let a1 = 350.0 / self.cal_h[0];
        let r = rh_pct / empirical_cold_factor(t_c) + t_c / 5.5;
        (r / 100.0 + 7.5) / a1
    }

    /// The count fraction at which the matrix method reads `rh_pct` (bisection around the
    /// empirical method's fraction, where the fit makes both agree; the matrix relation is
    /// monotone there).
    pub fn matrix_fraction(&self, rh_pct: f64, t_c: f64, tu_c: f64, p_hpa: f64) -> f64 {
        let centre = self.empirical_fraction(rh_pct, t_c);
        let (mut lo, mut hi) = (centre - 0.05, centre + 0.05);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.matrix_rh(mid, t_c, tu_c, p_hpa) < rh_pct {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// The empirical method's cold compensation factor.
fn empirical_cold_factor(t_c: f64) -> f64 {
    let mut f = 1.0;
    if t_c < -20.0 {
        f *= 1.0 + (-20.0 - t_c) / 100.0;
    }
    if t_c < -40.0 {
        f *= 1.0 + (-40.0 - t_c) / 120.0;
    }
    f
}

/// The simulator's humidity coefficients with its matrix, as the decoder reads them back
/// (every value rounded to f32 as the array stores it).
pub fn sim_humidity() -> &'static HumidityCoefficients {
    static FITTED: std::sync::OnceLock<HumidityCoefficients> = std::sync::OnceLock::new();
    FITTED.get_or_init(|| {
        let mut h = HumidityCoefficients {
            cf: SIM_CF.map(f64::from),
            cal_h: SIM_CAL_H.map(f64::from),
            mtx_h: [0.0; 42],
            cor_hp: SIM_COR_HP.map(f64::from),
            cor_ht: SIM_COR_HT.map(f64::from),
        };
        h.mtx_h = fit_humidity_matrix(&h).map(|m| f64::from(m as f32));
        h
    })
}

/// Rows of the matrix the fit uses: Cp^j for j ≤ 4, like a real sonde's matrix, whose last
/// rows are zero.
const MATRIX_ROWS: usize = 5;

/// Fits mtxH so that the matrix method reads what the empirical method reads from the same
/// counts, over the air temperatures, humidities and pressures a flight meets, with the
/// sensor heated by `SIM_HUMIDITY_SENSOR_HEATING_C`. The simulator then encodes the counts
/// from the matrix method exactly, and the empirical method agrees within the fit's error.
/// A least-squares fit (SVD), deterministic, run once.
fn fit_humidity_matrix(h: &HumidityCoefficients) -> [f64; 42] {
    let mut rows: Vec<[f64; 6 * MATRIX_ROWS]> = Vec::new();
    let mut targets = Vec::new();
    let mut t_c = -90.0;
    while t_c <= 45.0 {
        let tu_c = t_c + SIM_HUMIDITY_SENSOR_HEATING_C;
        let tn = (tu_c - 20.0) / 180.0;
        // The pressures where such an air temperature occurs: the standard troposphere's
        // level for it, a warmer and a colder day's, and the stratosphere's for the cold end.
        let z_std = ((15.0 - t_c) / 0.0065).clamp(0.0, 11_000.0);
        let mut pressures = vec![
            standard_pressure_hpa(z_std),
            standard_pressure_hpa((z_std - 1500.0).max(0.0)),
            standard_pressure_hpa(z_std + 1500.0),
        ];
        if t_c < -40.0 {
            pressures.extend([100.0, 30.0, 10.0, 3.0]);
        }
        let mut rh = 0.0;
        while rh <= 100.0 {
            let fh = h.empirical_fraction(rh, t_c);
            for &p in &pressures {
                let cp = h.corrected_cp(h.cp(fh), tu_c, p);
                let mut row = [0.0; 6 * MATRIX_ROWS];
                let mut cp_j = 1.0;
                for j in 0..MATRIX_ROWS {
                    let mut tn_k = 1.0;
                    for k in 0..6 {
                        row[6 * j + k] = cp_j * tn_k;
                        tn_k *= tn;
                    }
                    cp_j *= cp;
                }
                rows.push(row);
                targets.push(rh / vapour_ratio(t_c, tu_c));
            }
            rh += 5.0;
        }
        t_c += 2.5;
    }
    let a = nalgebra::DMatrix::from_fn(rows.len(), 6 * MATRIX_ROWS, |r, c| rows[r][c]);
    let b = nalgebra::DVector::from_vec(targets);
    let x = a
        .svd(true, true)
        .solve(&b, 1e-12)
        .expect("the SVD was computed with both factors");
    let mut m = [0.0; 42];
    m[..6 * MATRIX_ROWS].copy_from_slice(x.as_slice());
    m
}

/// The simulator's pressure coefficients by decoder index, as stored (f32).
fn sim_pressure_poly() -> [f64; 25] {
    SIM_PRESSURE_POLY.map(f64::from)
}

/// The decoders' pressure polynomial: hPa from a0 = P24/((f − f1)/(f2 − f1)) and the
/// pressure-sensor temperature a1, °C.
pub fn pressure_polynomial(coeff: &[f64; 25], a0: f64, a1: f64) -> f64 {
    let mut p = 0.0;
    let mut a0_j = 1.0;
    for j in 0..6 {
        let mut a1_k = 1.0;
        for k in 0..4 {
            if 4 * j + k < 24 {
                p += coeff[4 * j + k] * a0_j * a1_k;
            }
            a1_k *= a1;
        }
        a0_j *= a0;
    }
    p
}

/// The 51 × 16 bytes a sonde cycles through, built by the simulator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CalibrationArray {
    bytes: Vec<u8>,
}

/// Identity of the simulated sonde written into the calibration array.
#[derive(Debug, Clone, PartialEq)]
pub struct SondeIdentity {
    /// Serial, 8 characters.
    pub serial: String,
    /// TX frequency, MHz.
    pub tx_frequency_mhz: f64,
    /// Firmware version number.
    pub firmware: u16,
    /// Variant string, up to 10 characters (an 8th character `P` announces pressure).
    pub variant: String,
    /// Mainboard string, up to 10 characters.
    pub mainboard: String,
}

/// The frequency word of the array: (f − 400 MHz) in units of 10/64 kHz.
pub fn frequency_word(tx_frequency_mhz: f64) -> u16 {
    ((tx_frequency_mhz - 400.0) * 1000.0 / 10.0 * 64.0)
        .round()
        .clamp(0.0, f64::from(u16::MAX)) as u16
}

fn put_str(bytes: &mut [u8], at: usize, len: usize, s: &str) {
    for (k, b) in s.bytes().take(len).enumerate() {
        bytes[at + k] = b;
    }
}

fn put_f32(bytes: &mut [u8], at: usize, v: f32) {
    bytes[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// Byte `k` of factory range `n`: a fixed, never-zero pattern (ASCII digits in the serial
/// strings' range, small words elsewhere).
fn factory_byte(n: usize, k: usize) -> u8 {
    if FACTORY_FILL[n].start == 0x22C {
        b'0' + ((k * 7 + 3) % 10) as u8
    } else {
        (((n + 1) * 37 + k * 11) % 251 + 1) as u8
    }
}

impl CalibrationArray {
    /// The simulator's calibration: every coefficient a decoder reads (the `SIM_*` values,
    /// the humidity matrix from `sim_humidity`), the identity, and factory data where the
    /// decoders read nothing, so every fragment a real sonde fills is filled.
    pub fn simulator(id: &SondeIdentity) -> CalibrationArray {
        let mut b = vec![0u8; CAL_LEN];
        b[offset::FREQUENCY..offset::FREQUENCY + 2]
            .copy_from_slice(&frequency_word(id.tx_frequency_mhz).to_le_bytes());
        // Factory data first: the named fields below overwrite whatever of it they share.
        for (n, range) in FACTORY_FILL.iter().enumerate() {
            for (k, at) in range.clone().enumerate() {
                b[at] = factory_byte(n, k);
            }
        }
        put_str(&mut b, offset::SERIAL, 8, &id.serial);
        b[offset::FIRMWARE..offset::FIRMWARE + 2].copy_from_slice(&id.firmware.to_le_bytes());
        put_f32(&mut b, offset::RF, SIM_RF[0]);
        put_f32(&mut b, offset::RF + 4, SIM_RF[1]);
        put_f32(&mut b, offset::CF, SIM_CF[0]);
        put_f32(&mut b, offset::CF + 4, SIM_CF[1]);
        for (cal_co, cal_t, values) in [
            (offset::CO1, offset::CAL_T1, SIM_CAL_T1),
            (offset::CO2, offset::CAL_T2, SIM_CAL_T2),
        ] {
            for k in 0..3 {
                put_f32(&mut b, cal_co + 4 * k, SIM_CO1[k]);
                put_f32(&mut b, cal_t + 4 * k, values[k]);
            }
        }
        put_f32(&mut b, offset::CAL_H, SIM_CAL_H[0]);
        put_f32(&mut b, offset::CAL_H + 4, SIM_CAL_H[1]);
        for (k, m) in sim_humidity().mtx_h.iter().enumerate() {
            put_f32(&mut b, offset::MTX_H + 4 * k, *m as f32);
        }
        for (k, c) in SIM_COR_HP.iter().enumerate() {
            put_f32(&mut b, offset::COR_H + 4 * k, *c);
        }
        for (k, c) in SIM_COR_HT.iter().enumerate() {
            put_f32(&mut b, offset::COR_HT + 4 * k, *c);
        }
        put_str(&mut b, offset::VARIANT, 10, &id.variant);
        put_str(&mut b, offset::MAINBOARD, 10, &id.mainboard);
        let has_pressure = id.variant.as_bytes().get(7) == Some(&b'P');
        for &(index, at) in &PRESSURE_COEFF_AT {
            // Without a pressure sensor the polynomial is all zero, as on a real RS41-SG.
            let v = if has_pressure {
                SIM_PRESSURE_POLY[index]
            } else {
                0.0
            };
            put_f32(&mut b, at, v);
        }
        b[offset::BURST_TIMER..offset::BURST_TIMER + 2].copy_from_slice(&0xFFFFu16.to_le_bytes());
        let crc = crc16(&b[offset::CRC + 2..offset::CRC_END]);
        b[offset::CRC..offset::CRC + 2].copy_from_slice(&crc.to_le_bytes());
        CalibrationArray { bytes: b }
    }

    /// Fragment `index` (0..51).
    pub fn fragment(&self, index: usize) -> [u8; FRAGMENT_LEN] {
        let mut f = [0u8; FRAGMENT_LEN];
        f.copy_from_slice(&self.bytes[FRAGMENT_LEN * index..FRAGMENT_LEN * (index + 1)]);
        f
    }

    /// The whole array.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
}

/// Raw MEAS counts of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct MeasCounts {
    /// Temperature triple (f, f1, f2).
    pub temperature: [u32; 3],
    /// Humidity capacitor triple.
    pub humidity: [u32; 3],
    /// Humidity-sensor temperature triple.
    pub humidity_temperature: [u32; 3],
    /// Pressure triple.
    pub pressure: [u32; 3],
    /// The u16 word at 0x24.
    pub word_24: u16,
    /// Pressure-sensor temperature, 0.01 °C.
    pub pressure_sensor_temperature_centi_c: i16,
    /// The u16 word at 0x28.
    pub word_28: u16,
}

impl MeasCounts {
    /// Parses the 42 data bytes of a MEAS block.
    pub fn parse(d: &[u8]) -> Option<MeasCounts> {
        if d.len() < 42 {
            return None;
        }
        let u24 = |k: usize| u32::from_le_bytes([d[3 * k], d[3 * k + 1], d[3 * k + 2], 0]);
        let tri = |k: usize| [u24(k), u24(k + 1), u24(k + 2)];
        Some(MeasCounts {
            temperature: tri(0),
            humidity: tri(3),
            humidity_temperature: tri(6),
            pressure: tri(9),
            word_24: u16::from_le_bytes([d[0x24], d[0x25]]),
            pressure_sensor_temperature_centi_c: i16::from_le_bytes([d[0x26], d[0x27]]),
            word_28: u16::from_le_bytes([d[0x28], d[0x29]]),
        })
    }

    /// The 42 data bytes of a MEAS block.
    pub fn to_bytes(&self) -> [u8; 42] {
        let mut d = [0u8; 42];
        let all = [
            self.temperature,
            self.humidity,
            self.humidity_temperature,
            self.pressure,
        ];
        for (k, v) in all.iter().flatten().enumerate() {
            d[3 * k..3 * k + 3].copy_from_slice(&v.to_le_bytes()[..3]);
        }
        d[0x24..0x26].copy_from_slice(&self.word_24.to_le_bytes());
        d[0x26..0x28].copy_from_slice(&self.pressure_sensor_temperature_centi_c.to_le_bytes());
        d[0x28..0x2A].copy_from_slice(&self.word_28.to_le_bytes());
        d
    }
}

/// The largest u24 count.
pub const U24_MAX: u32 = 0xFF_FFFF;

fn clamp_u24(x: f64) -> u32 {
    x.round().clamp(0.0, f64::from(U24_MAX)) as u32
}

/// The simulator's air-temperature channel, as the decoder reads it back.
pub fn sim_temperature() -> TemperatureCoefficients {
    TemperatureCoefficients {
        rf: SIM_RF.map(f64::from),
        co: SIM_CO1.map(f64::from),
        cal_t: SIM_CAL_T1.map(f64::from),
    }
}

/// The simulator's humidity-sensor temperature channel.
pub fn sim_humidity_temperature() -> TemperatureCoefficients {
    TemperatureCoefficients {
        cal_t: SIM_CAL_T2.map(f64::from),
        ..sim_temperature()
    }
}

/// Air-temperature triple of the simulator calibration for `t_c` °C.
pub fn encode_temperature(t_c: f64) -> [u32; 3] {
    sim_temperature().counts(t_c)
}

/// Humidity-sensor temperature triple for `tu_c` °C.
pub fn encode_humidity_temperature(tu_c: f64) -> [u32; 3] {
    sim_humidity_temperature().counts(tu_c)
}

/// Humidity triple of the simulator calibration: the counts at which the matrix method
/// reads `rh_pct` given the air temperature `t_c`, the sensor's `tu_c` and the pressure
/// `p_hpa` the decoder will use (measured, or the standard atmosphere's at the GPS altitude).
pub fn encode_humidity(rh_pct: f64, t_c: f64, tu_c: f64, p_hpa: f64) -> [u32; 3] {
    let [f1, f2] = SIM_HUMIDITY_REF;
    let fh = sim_humidity().matrix_fraction(rh_pct.clamp(0.0, 100.0), t_c, tu_c, p_hpa);
    let f = f64::from(f1) + fh * f64::from(f2 - f1);
    [clamp_u24(f), f1, f2]
}

/// Pressure triple of the simulator calibration for `p_hpa` hPa with the pressure sensor at
/// `sensor_c` °C (saturates near 1 hPa): Newton's method on the polynomial for a0.
pub fn encode_pressure(p_hpa: f64, sensor_c: f64) -> [u32; 3] {
    let coeff = sim_pressure_poly();
    let target = p_hpa.max(1e-3);
    let mut a0 = target;
    for _ in 0..30 {
        let f = pressure_polynomial(&coeff, a0, sensor_c) - target;
        let h = 1e-6 * a0.max(1.0);
        let slope = (pressure_polynomial(&coeff, a0 + h, sensor_c)
            - pressure_polynomial(&coeff, a0 - h, sensor_c))
            / (2.0 * h);
        let step = f / slope;
        a0 -= step;
        if step.abs() < 1e-12 * a0.abs() {
            break;
        }
    }
    let f1 = SIM_PRESSURE_F1;
    let f = f64::from(f1) + coeff[24] * f64::from(SIM_PRESSURE_SPAN) / a0.max(1e-3);
    [clamp_u24(f), f1, f1 + SIM_PRESSURE_SPAN]
}

/// Pressure (hPa) of the 1976 standard atmosphere at geopotential-like altitude `alt_m`, the
/// estimate decoders use for the humidity correction of sondes without a pressure sensor.
pub fn standard_pressure_hpa(alt_m: f64) -> f64 {
    if alt_m < 11_000.0 {
        1013.25 * (1.0 - 2.255_77e-5 * alt_m).max(0.0).powf(5.255_88)
    } else if alt_m < 20_000.0 {
        226.32 * (-(alt_m - 11_000.0) / 6341.62).exp()
    } else {
        54.749 * (1.0 + (alt_m - 20_000.0) / 216_650.0).powf(-34.163)
    }
}

/// Saturation vapour pressure over water, Pa (Hyland and Wexler 1983).
pub fn saturation_vapour_pressure_pa(t_k: f64) -> f64 {
    (-0.580_022_06e4 / t_k + 0.139_149_93e1 - 0.486_402_39e-1 * t_k + 0.417_647_68e-4 * t_k * t_k
        - 0.144_520_93e-7 * t_k * t_k * t_k
        + 0.654_596_73e1 * t_k.ln())
    .exp()
}

/// The decoder's view of one sonde's calibration array, filled fragment by fragment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CalibrationState {
    bytes: Vec<u8>,
    have: u64,
}

impl Default for CalibrationState {
    fn default() -> Self {
        CalibrationState {
            bytes: vec![0u8; CAL_LEN],
            have: 0,
        }
    }
}

impl CalibrationState {
    /// Stores fragment `index`; indices past 50 are ignored.
    pub fn insert(&mut self, index: usize, fragment: &[u8]) {
        if index < FRAGMENTS && fragment.len() == FRAGMENT_LEN {
            self.bytes[FRAGMENT_LEN * index..FRAGMENT_LEN * (index + 1)].copy_from_slice(fragment);
            self.have |= 1 << index;
        }
    }

    /// Whether fragment `index` has arrived.
    pub fn has(&self, index: usize) -> bool {
        index < FRAGMENTS && self.have & (1 << index) != 0
    }

    /// Whether every fragment in the ranges has arrived.
    pub fn has_all(&self, ranges: &[std::ops::RangeInclusive<usize>]) -> bool {
        ranges.iter().all(|r| r.clone().all(|i| self.has(i)))
    }

    /// Whether the whole array is in and its CRC holds.
    pub fn complete_and_valid(&self) -> bool {
        (0..FRAGMENTS).all(|i| self.has(i))
            && crc16(&self.bytes[2..offset::CRC_END])
                == u16::from_le_bytes([self.bytes[0], self.bytes[1]])
    }

    fn f32_at(&self, at: usize) -> f64 {
        f64::from(f32::from_le_bytes([
            self.bytes[at],
            self.bytes[at + 1],
            self.bytes[at + 2],
            self.bytes[at + 3],
        ]))
    }

    fn string_at(&self, at: usize, len: usize) -> String {
        self.bytes[at..at + len]
            .iter()
            .take_while(|&&b| b != 0)
            .map(|&b| b as char)
            .collect::<String>()
            .trim()
            .to_string()
    }

    /// TX frequency in kHz, once fragment 0 has arrived.
    pub fn tx_frequency_khz(&self) -> Option<u32> {
        self.has(0).then(|| {
            let w = u16::from_le_bytes([self.bytes[2], self.bytes[3]]);
            400_000 + (u32::from(w) * 10 + 32) / 64
        })
    }

    /// Firmware version, once fragment 1 has arrived.
    pub fn firmware(&self) -> Option<u32> {
        self.has(1).then(|| {
            u32::from(u16::from_le_bytes([
                self.bytes[offset::FIRMWARE],
                self.bytes[offset::FIRMWARE + 1],
            ]))
        })
    }

    /// Variant string, once fragments 0x21 and 0x22 have arrived.
    pub fn variant(&self) -> Option<String> {
        (self.has(0x21) && self.has(0x22)).then(|| self.string_at(offset::VARIANT, 10))
    }

    /// Mainboard string, once fragment 0x22 has arrived.
    pub fn mainboard(&self) -> Option<String> {
        self.has(0x22)
            .then(|| self.string_at(offset::MAINBOARD, 10))
    }

    /// Burst-kill countdown, once fragment 0x32 has arrived.
    pub fn burst_timer(&self) -> Option<u16> {
        self.has(0x32).then(|| {
            u16::from_le_bytes([
                self.bytes[offset::BURST_TIMER],
                self.bytes[offset::BURST_TIMER + 1],
            ])
        })
    }

    fn f32s<const N: usize>(&self, at: usize) -> [f64; N] {
        std::array::from_fn(|k| self.f32_at(at + 4 * k))
    }

    fn temperature_channel(&self, co: usize, cal_t: usize) -> TemperatureCoefficients {
        TemperatureCoefficients {
            rf: self.f32s(offset::RF),
            co: self.f32s(co),
            cal_t: self.f32s(cal_t),
        }
    }

    /// The humidity coefficients as the array holds them.
    pub fn humidity_coefficients(&self) -> HumidityCoefficients {
        HumidityCoefficients {
            cf: self.f32s(offset::CF),
            cal_h: self.f32s(offset::CAL_H),
            mtx_h: self.f32s(offset::MTX_H),
            cor_hp: self.f32s(offset::COR_H),
            cor_ht: self.f32s(offset::COR_HT),
        }
    }

    /// Air temperature, °C, once fragments 3–6 have arrived.
    pub fn temperature_c(&self, m: &MeasCounts) -> Option<f64> {
        if !self.has_all(TEMPERATURE_FRAGMENTS) || m.temperature[2] == m.temperature[1] {
            return None;
        }
        Some(
            self.temperature_channel(offset::CO1, offset::CAL_T1)
                .temperature_c(m.temperature),
        )
        .filter(|t| t.is_finite())
    }

    /// Humidity-sensor temperature, °C, once fragments 3–0x13 have arrived.
    pub fn humidity_sensor_temperature_c(&self, m: &MeasCounts) -> Option<f64> {
        if !self.has_all(&[3..=0x13]) || m.humidity_temperature[2] == m.humidity_temperature[1] {
            return None;
        }
        Some(
            self.temperature_channel(offset::CO2, offset::CAL_T2)
                .temperature_c(m.humidity_temperature),
        )
        .filter(|t| t.is_finite())
    }

    fn humidity_fraction(m: &MeasCounts) -> Option<f64> {
        let [f, f1, f2] = m.humidity.map(f64::from);
        (f2 != f1).then(|| (f - f1) / (f2 - f1))
    }

    /// Relative humidity, %, clamped to 0..100, by the matrix method (see
    /// `HumidityCoefficients::matrix_rh`) at ambient pressure `pressure_hpa` (measured, or
    /// estimated from altitude for sondes without a pressure sensor), once fragments 3–0x13
    /// and 0x2A–0x2E have arrived. This is what the decoder JSON carries.
    pub fn humidity_pct(&self, m: &MeasCounts, pressure_hpa: f64) -> Option<f64> {
        if !self.has_all(HUMIDITY_FRAGMENTS) {
            return None;
        }
        let t = self.temperature_c(m)?;
        let tu = self.humidity_sensor_temperature_c(m)?;
        let rh = self.humidity_coefficients().matrix_rh(
            Self::humidity_fraction(m)?,
            t,
            tu,
            pressure_hpa,
        );
        rh.is_finite().then(|| rh.clamp(0.0, 100.0))
    }

    /// Relative humidity, %, clamped to 0..100, by the empirical method (see
    /// `HumidityCoefficients::empirical_rh`), which needs only the temperature fragments and
    /// fragment 7 (calH).
    pub fn humidity_empirical_pct(&self, m: &MeasCounts) -> Option<f64> {
        if !self.has(7) {
            return None;
        }
        let t = self.temperature_c(m)?;
        let rh = self
            .humidity_coefficients()
            .empirical_rh(Self::humidity_fraction(m)?, t);
        rh.is_finite().then(|| rh.clamp(0.0, 100.0))
    }

    /// Whether the variant announces a pressure sensor (8th character `P`).
    pub fn has_pressure_sensor(&self) -> bool {
        self.variant()
            .is_some_and(|v| v.as_bytes().get(7) == Some(&b'P'))
    }

    /// Pressure, hPa, for sondes with a pressure sensor once fragments 0x21 and 0x25–0x2A
    /// have arrived.
    pub fn pressure_hpa(&self, m: &MeasCounts) -> Option<f64> {
        if !self.has_all(PRESSURE_FRAGMENTS) || !self.has_pressure_sensor() {
            return None;
        }
        let [f, f1, f2] = m.pressure.map(f64::from);
        if f2 == f1 || f == f1 {
            return None;
        }
        let mut coeff = [0.0f64; 25];
        for &(index, at) in &PRESSURE_COEFF_AT {
            coeff[index] = self.f32_at(at);
        }
        let a0 = coeff[24] / ((f - f1) / (f2 - f1));
        let a1 = 0.01 * f64::from(m.pressure_sensor_temperature_centi_c);
        let p = pressure_polynomial(&coeff, a0, a1);
        p.is_finite().then_some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim_state() -> CalibrationState {
        let cal = CalibrationArray::simulator(&SondeIdentity {
            serial: "S1234567".into(),
            tx_frequency_mhz: 402.5,
            firmware: 20214,
            variant: "RS41-SGP".into(),
            mainboard: "RSM421".into(),
        });
        let mut st = CalibrationState::default();
        for i in 0..FRAGMENTS {
            st.insert(i, &cal.fragment(i));
        }
        st
    }

    #[test]
    fn frequency_word_of_the_reference_example() {
        assert_eq!(frequency_word(402.5).to_le_bytes(), [0x80, 0x3E]);
        assert_eq!(sim_state().tx_frequency_khz(), Some(402_500));
    }

    #[test]
    fn simulator_array_has_a_valid_crc_and_identity() {
        let st = sim_state();
        assert!(st.complete_and_valid());
        assert_eq!(st.variant().as_deref(), Some("RS41-SGP"));
        assert_eq!(st.mainboard().as_deref(), Some("RSM421"));
        assert_eq!(st.firmware(), Some(20214));
        assert_eq!(st.burst_timer(), Some(0xFFFF));
        assert!(st.has_pressure_sensor());
    }

    fn encode(t: f64, rh: f64, p: f64) -> MeasCounts {
        let sensor_c = t + 20.0;
        let mut m = MeasCounts {
            temperature: encode_temperature(t),
            humidity_temperature: encode_humidity_temperature(t + SIM_HUMIDITY_SENSOR_HEATING_C),
            pressure: encode_pressure(p, sensor_c),
            pressure_sensor_temperature_centi_c: (sensor_c * 100.0).round() as i16,
            ..MeasCounts::default()
        };
        let st = sim_state();
        let (td, tud, pd) = (
            st.temperature_c(&m).unwrap(),
            st.humidity_sensor_temperature_c(&m).unwrap(),
            st.pressure_hpa(&m).unwrap(),
        );
        m.humidity = encode_humidity(rh, td, tud, pd);
        MeasCounts::parse(&m.to_bytes()).unwrap()
    }

    #[test]
    fn simulator_calibration_inverts_the_decoder_formulas() {
        let st = sim_state();
        for (t, rh, p) in [
            (25.0, 55.0, 1013.25),
            (-56.5, 3.0, 120.0),
            (-80.0, 0.5, 5.0),
            (10.0, 99.0, 1100.0),
            (-30.0, 70.0, 400.0),
        ] {
            let m = encode(t, rh, p);
            let td = st.temperature_c(&m).unwrap();
            let tud = st.humidity_sensor_temperature_c(&m).unwrap();
            let pd = st.pressure_hpa(&m).unwrap();
            let rhd = st.humidity_pct(&m, pd).unwrap();
            assert!((td - t).abs() < 0.01, "T {t} → {td}");
            assert!(
                (tud - t - SIM_HUMIDITY_SENSOR_HEATING_C).abs() < 0.01,
                "Tu {t} → {tud}"
            );
            assert!((rhd - rh).abs() < 0.01, "RH {rh} → {rhd}");
            assert!((pd - p).abs() < 0.05, "p {p} → {pd}");
        }
    }

    /// The fitted matrix makes the empirical method agree with the matrix method (which the
    /// counts invert exactly) wherever a flight goes: the worst disagreement over air
    /// temperatures −85..40 °C, humidities 0..100 % and the pressures of the standard
    /// atmosphere at those temperatures, ±2 km, and of the stratosphere.
    #[test]
    fn both_humidity_methods_read_the_encoded_humidity() {
        let st = sim_state();
        let mut worst: (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
        let mut t: f64 = -85.0;
        while t <= 40.0 {
            let z = ((15.0 - t) / 0.0065).clamp(0.0, 11_000.0);
            let mut ps = vec![
                standard_pressure_hpa(z),
                standard_pressure_hpa((z - 2000.0).max(0.0)),
                standard_pressure_hpa(z + 2000.0),
            ];
            if t < -40.0 {
                ps.extend([50.0, 20.0, 5.0]);
            }
            for p in ps {
                for rh in [0.0, 2.0, 10.0, 30.0, 50.0, 70.0, 90.0, 100.0] {
                    let m = encode(t, rh, p);
                    let pd = st.pressure_hpa(&m).unwrap();
                    let matrix = st.humidity_pct(&m, pd).unwrap();
                    let empirical = st.humidity_empirical_pct(&m).unwrap();
                    assert!(
                        (matrix - rh).abs() < 0.05,
                        "matrix at {t} °C, {p} hPa: {rh} → {matrix}"
                    );
                    let e = (empirical - rh).abs();
                    if e > worst.0 {
                        worst = (e, t, p, rh);
                    }
                }
            }
            t += 2.5;
        }
        println!(
            "largest empirical-method error: {:.2} %RH at {} °C, {:.1} hPa, {} %RH",
            worst.0, worst.1, worst.2, worst.3
        );
        assert!(worst.0 < 2.5, "{worst:?}");
    }

    /// Every fragment a real RS41 fills is filled: a real array leaves only 0x10, 0x11,
    /// 0x14 and 0x1D empty, and the pressure polynomial's 0x26–0x29 without a sensor.
    #[test]
    fn every_fragment_a_real_sonde_fills_is_filled() {
        for (variant, with_pressure) in [("RS41-SGP", true), ("RS41-SG", false)] {
            let cal = CalibrationArray::simulator(&SondeIdentity {
                serial: "S1234567".into(),
                tx_frequency_mhz: 402.5,
                firmware: 20214,
                variant: variant.into(),
                mainboard: "RSM421".into(),
            });
            for i in 0..FRAGMENTS {
                let empty = cal.fragment(i).iter().all(|&b| b == 0);
                let expect_empty = ZERO_FRAGMENTS.contains(&i)
                    || (!with_pressure && PRESSURE_ONLY_FRAGMENTS.contains(&i));
                assert_eq!(empty, expect_empty, "{variant}: fragment {i:#04x}");
            }
        }
    }

    #[test]
    fn no_ptu_before_the_fragments_arrive() {
        let full = sim_state();
        let mut st = CalibrationState::default();
        let m = encode(0.0, 50.0, 1000.0);
        for i in 0..=5 {
            st.insert(i, &full.bytes[16 * i..16 * i + 16]);
        }
        assert_eq!(st.temperature_c(&m), None);
        st.insert(6, &full.bytes[96..112]);
        assert!(st.temperature_c(&m).is_some());
    }

    #[test]
    fn hyland_wexler_at_the_triple_point() {
        assert!((saturation_vapour_pressure_pa(273.16) - 611.657).abs() < 0.5);
    }
}
