//! The statistics a real flight and the twin are held against: per altitude band, the mean
//! ascent rate, the vertical and east fluctuation about a centred running mean, the descent
//! rate scaled to sea level; the share of vertical fluctuation power at 2.5–10 s periods; the
//! burst altitude. The method is the one of `shared/reference/flights/README.md`.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use serde::Serialize;

use super::Sample;
use crate::physics::atmosphere::Atmosphere;

/// Band edges, m: 2–5 km, then 5 km bands to 30 km.
pub const BAND_EDGES_M: [f64; 7] = [
    2000.0, 5000.0, 10_000.0, 15_000.0, 20_000.0, 25_000.0, 30_000.0,
];

/// Half width of the centred running mean, frames (61 frames in all, 1 Hz: 61 s).
pub const RUNNING_MEAN_HALF: usize = 30;

/// Frames in the spectrum window.
pub const SPECTRUM_FRAMES: usize = 1024;

/// Altitude range of the spectrum window, m.
pub const SPECTRUM_RANGE_M: (f64, f64) = (8000.0, 16_000.0);

/// Period range whose share of the vertical power is reported, s.
pub const SHARE_PERIODS_S: (f64, f64) = (2.5, 10.0);

/// Frame interval of the logs and of the sonde, s.
pub const FRAME_INTERVAL_S: f64 = 1.0;

/// One altitude band's figures (none where the flight has fewer rows than the method needs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandStats {
    /// Lower edge, m.
    pub lo_m: f64,
    /// Upper edge, m.
    pub hi_m: f64,
    /// Ascent rows in the band.
    pub ascent_frames: usize,
    /// Mean vel_v on the ascent, m/s.
    pub mean_ascent_mps: Option<f64>,
    /// Std of vel_v about its centred 61-frame running mean, m/s.
    pub vertical_std_mps: Option<f64>,
    /// Std of the east velocity about its centred 61-frame running mean, m/s.
    pub east_std_mps: Option<f64>,
    /// Descent rows in the band.
    pub descent_frames: usize,
    /// Mean descent rate scaled to sea level, −vel_v·√(ρ/ρ₀) (US 1976), m/s.
    pub descent_sea_level_mps: Option<f64>,
}

/// A whole flight's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlightStats {
    /// Rows (frames) in all.
    pub frames: usize,
    /// Highest altitude, m (the burst, if the log reaches it).
    pub burst_altitude_m: f64,
    /// Share of the vertical fluctuation power at 2.5–10 s periods, from 1024 frames between
    /// 8 and 16 km on the ascent (none if the flight has fewer there).
    pub vertical_share_2_5_to_10_s: Option<f64>,
    /// Per band.
    pub bands: Vec<BandStats>,
}

/// Population mean, none if empty.
pub fn mean(x: &[f64]) -> Option<f64> {
    (!x.is_empty()).then(|| x.iter().sum::<f64>() / x.len() as f64)
}

/// Population standard deviation, none if empty.
pub fn std_dev(x: &[f64]) -> Option<f64> {
    let m = mean(x)?;
    Some((x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt())
}

/// Median, none if empty.
pub fn median(x: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// x minus its centred running mean of 2·half + 1 values, where that window fits (the first
/// and last `half` values are dropped).
pub fn fluctuation(x: &[f64], half: usize) -> Vec<f64> {
    let w = 2 * half + 1;
    if x.len() < w {
        return Vec::new();
    }
    let mut sum: f64 = x[..w].iter().sum();
    let mut out = Vec::with_capacity(x.len() - 2 * half);
    for i in half..x.len() - half {
        if i > half {
            sum += x[i + half] - x[i - half - 1];
        }
        out.push(x[i] - sum / w as f64);
    }
    out
}

/// Share of the power of `x` (sampled every `dt_s`) at periods within `periods_s`, from a
/// Hann-windowed FFT of its whole length after removing its mean; the zero frequency is left
/// out of the total. None for fewer than 4 values or no power.
pub fn power_share(x: &[f64], dt_s: f64, periods_s: (f64, f64)) -> Option<f64> {
    let n = x.len();
    if n < 4 {
        return None;
    }
    let m = mean(x)?;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let hann = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
            Complex::new((v - m) * hann, 0.0)
        })
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let (f_lo, f_hi) = (1.0 / periods_s.1, 1.0 / periods_s.0);
    let (mut inside, mut total) = (0.0, 0.0);
    for (k, c) in buf.iter().enumerate().take(n / 2 + 1).skip(1) {
        // One-sided: the Nyquist bin (even n) has no mirror.
        let weight = if 2 * k == n { 1.0 } else { 2.0 };
        let p = weight * c.norm_sqr();
        let f = k as f64 / (n as f64 * dt_s);
        total += p;
        if (f_lo..=f_hi).contains(&f) {
            inside += p;
        }
    }
    (total > 0.0).then(|| inside / total)
}

/// Where the flight turns: the index of its highest row.
fn apex(samples: &[Sample]) -> usize {
    samples
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.alt_m.total_cmp(&b.1.alt_m))
        .map_or(0, |(i, _)| i)
}

/// The figures of one flight's rows (1 Hz frames in time order).
pub fn flight_stats(samples: &[Sample]) -> FlightStats {
    let top = apex(samples);
    let (ascent, descent) = samples.split_at((top + 1).min(samples.len()));
    let atm = Atmosphere::Standard1976;
    let rho0: f64 = atm.air(0.0).density_kgpm3;
    let bands = BAND_EDGES_M
        .windows(2)
        .map(|e| {
            let (lo, hi) = (e[0], e[1]);
            let up: Vec<&Sample> = ascent
                .iter()
                .filter(|s| (lo..hi).contains(&s.alt_m))
                .collect();
            let vz: Vec<f64> = up.iter().map(|s| s.vel_v_mps).collect();
            let ve: Vec<f64> = up.iter().map(|s| s.vel_e_mps).collect();
            let down: Vec<f64> = descent
                .iter()
                .filter(|s| (lo..hi).contains(&s.alt_m))
                .map(|s| {
                    let rho: f64 = atm.air(s.alt_m).density_kgpm3;
                    -s.vel_v_mps * (rho / rho0).sqrt()
                })
                .collect();
            BandStats {
                lo_m: lo,
                hi_m: hi,
                ascent_frames: up.len(),
                mean_ascent_mps: mean(&vz),
                vertical_std_mps: std_dev(&fluctuation(&vz, RUNNING_MEAN_HALF)),
                east_std_mps: std_dev(&fluctuation(&ve, RUNNING_MEAN_HALF)),
                descent_frames: down.len(),
                descent_sea_level_mps: mean(&down),
            }
        })
        .collect();
    FlightStats {
        frames: samples.len(),
        burst_altitude_m: samples.get(top).map_or(f64::NAN, |s| s.alt_m),
        vertical_share_2_5_to_10_s: vertical_share(ascent),
        bands,
    }
}

/// The share of vertical fluctuation power at 2.5–10 s over the middle 1024 frames of the
/// ascent between 8 and 16 km.
fn vertical_share(ascent: &[Sample]) -> Option<f64> {
    let (lo, hi) = SPECTRUM_RANGE_M;
    let vz: Vec<f64> = ascent
        .iter()
        .filter(|s| (lo..hi).contains(&s.alt_m))
        .map(|s| s.vel_v_mps)
        .collect();
    let fl = fluctuation(&vz, RUNNING_MEAN_HALF);
    if fl.len() < SPECTRUM_FRAMES {
        return None;
    }
    let start = (fl.len() - SPECTRUM_FRAMES) / 2;
    power_share(
        &fl[start..start + SPECTRUM_FRAMES],
        FRAME_INTERVAL_S,
        SHARE_PERIODS_S,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn fluctuation_of_a_line_is_zero_and_of_an_alternation_is_exact() {
        let line: Vec<f64> = (0..200).map(|i| 3.0 + 0.25 * i as f64).collect();
        let f = fluctuation(&line, RUNNING_MEAN_HALF);
        assert_eq!(f.len(), 200 - 60);
        assert!(
            f.iter().all(|v| v.abs() < 1e-9),
            "a ramp has no fluctuation"
        );
        // ±1 alternating: a 61-value window holds one more of the centre's sign, mean ±1/61.
        let alt: Vec<f64> = (0..500)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let f = fluctuation(&alt, RUNNING_MEAN_HALF);
        let expect = 1.0 - 1.0 / 61.0;
        assert!(f.iter().all(|v| (v.abs() - expect).abs() < 1e-12));
        assert!((std_dev(&f).unwrap() - expect).abs() < 1e-3);
    }

    #[test]
    fn std_and_median_are_exact() {
        assert_eq!(
            std_dev(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]),
            Some(2.0)
        );
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn power_share_of_known_spectra() {
        let n = SPECTRUM_FRAMES;
        // Two sines on exact bins: 5 s period (inside 2.5–10 s) with amplitude 1, 30 s
        // (outside) with amplitude √3: share 1/(1 + 3) = 0.25, exact up to the Hann leakage,
        // which stays within neighbouring bins far from the band edges.
        let k_in = n / 5; // about 5.0 s
        let k_out = n / 30;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64;
                (2.0 * PI * k_in as f64 * t / n as f64).sin()
                    + 3f64.sqrt() * (2.0 * PI * k_out as f64 * t / n as f64).cos()
            })
            .collect();
        let s = power_share(&x, 1.0, SHARE_PERIODS_S).unwrap();
        assert!((s - 0.25).abs() < 1e-9, "{s}");
        // White noise: the share is the band's share of the frequency axis,
        // (0.4 − 0.1)/0.5 = 0.6.
        let mut state = 1u64;
        let noise: Vec<f64> = (0..16 * n)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let shares: Vec<f64> = noise
            .chunks(n)
            .map(|c| power_share(c, 1.0, SHARE_PERIODS_S).unwrap())
            .collect();
        let m = mean(&shares).unwrap();
        assert!((m - 0.6).abs() < 0.02, "{m}");
    }

    fn synthetic_flight() -> Vec<Sample> {
        // Up at 5 m/s ± 1 m/s at a 4 s period (std 1/√2), east 10 ± 2 m/s at 15 s, to 31 km,
        // then down at 20 m/s.
        let mut out = Vec::new();
        let (mut z, mut t) = (1000.0, 0.0);
        while z < 31_000.0 {
            let vz = 5.0 + (2.0 * PI * t / 4.0).sin();
            out.push(Sample {
                t_s: t,
                lat_deg: 0.0,
                lon_deg: 0.0,
                alt_m: z,
                vel_v_mps: vz,
                vel_e_mps: 10.0 + 2.0 * (2.0 * PI * t / 15.0).sin(),
                vel_n_mps: 0.0,
            });
            z += 5.0;
            t += 1.0;
        }
        while z > 8000.0 {
            z -= 20.0;
            t += 1.0;
            out.push(Sample {
                t_s: t,
                lat_deg: 0.0,
                lon_deg: 0.0,
                alt_m: z,
                vel_v_mps: -20.0,
                vel_e_mps: 0.0,
                vel_n_mps: 0.0,
            });
        }
        out
    }

    #[test]
    fn a_synthetic_flight_gives_its_known_figures() {
        let s = flight_stats(&synthetic_flight());
        assert!((s.burst_altitude_m - 30_995.0).abs() < 1e-9);
        let b = &s.bands[2]; // 10–15 km
        assert_eq!(b.ascent_frames, 1000);
        assert!((b.mean_ascent_mps.unwrap() - 5.0).abs() < 1e-9);
        // A 4 s sine sampled at 1 Hz is 0, 1, 0, −1: 61 values centred on x hold 15 periods
        // and x[i − 30] = −x[i], so the running mean is −x/61 and the std (1 + 1/61)/√2.
        let v = b.vertical_std_mps.unwrap();
        assert!((v - 0.5f64.sqrt() * 62.0 / 61.0).abs() < 1e-3, "{v}");
        // A 15 s sine loses a little to the 61 s mean: 61 samples hold 4.07 periods.
        assert!((b.east_std_mps.unwrap() - 2f64.sqrt()).abs() < 0.03);
        // Descent at 20 m/s at 10–15 km scaled by √(ρ/ρ₀) (0.62 to 0.44 there).
        let d = b.descent_sea_level_mps.unwrap();
        assert!((8.0..13.0).contains(&d), "{d}");
        assert_eq!(s.bands[0].descent_frames, 0);
        // All vertical power at the 4 s period.
        let share = s.vertical_share_2_5_to_10_s.unwrap();
        assert!(share > 0.99, "{share}");
    }
}
