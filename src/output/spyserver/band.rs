//! What one client's simulated receiver hears: the sondes' frames turned into IQ at the
//! client's sample rate and centre frequency, and spectrum lines of the band. Pure: frames in,
//! samples and lines out, seeded noise.
//!
//! # Levels
//! The receiver has one noise floor for every sonde: white noise of density [`NOISE_DENSITY`]
//! (full scale² per Hz), so σ² = N0·rate per complex sample. A sonde heard at SNR `S` in the
//! link's receiver bandwidth `B` gets the carrier amplitude √(S·N0·B), at most
//! [`MAX_AMPLITUDE`] (a receiver's gain keeps its strongest signal below clipping: about 40 dB
//! in 10 kHz). Without a radio link there is no noise and every sonde has
//! [`NO_LINK_AMPLITUDE`]. Each sonde has its own modulator (noise-free, at its own offset from
//! the centre); their sum plus the one noise is the band. A sonde whose signal (offset ±
//! (deviation + baud)) does not fit inside ±rate/2 of the centre is not in the band.
//!
//! # Time
//! One frame is one frame period of samples. Sondes of a fleet send their frames separately,
//! so each has a buffer and the band goes out as far as every sonde has reached; a sonde whose
//! frames stop (its flight ended) leaves the band once another is [`STALE_PERIODS`] ahead.
//!
//! # Spectrum
//! A line is the power spectrum of a Hann-windowed snapshot at the FFT's rate, shown over the
//! middle 80 % of the band (what the device calls its usable bandwidth) in the client's number
//! of pixels, [`LINES_PER_PERIOD`] lines per frame period. Rather than making millions of
//! samples a second to throw most away, the snapshot's spectrum is put together in the
//! frequency domain, which is exact for white noise and for signals inside the band: the
//! noise's bins are drawn directly (complex Gaussian, the variance a windowed FFT of that noise
//! has), and each sonde's are the FFT of the same snapshot of its own signal made at
//! [`NARROW_RATE_HZ`] around its carrier (equal bin widths, so its bins add at its offset).

use std::collections::{BTreeMap, VecDeque};
use std::f64::consts::PI;
use std::sync::Arc;

use num_complex::Complex;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::{Fft, FftPlanner};

use super::iq::{Iq, IqModulator, IqParams};

/// Receiver noise density, full scale² per Hz.
pub const NOISE_DENSITY: f64 = 2.5e-9;
/// Largest carrier amplitude, full scale 1.
pub const MAX_AMPLITUDE: f64 = 0.5;
/// Carrier amplitude without a radio link.
pub const NO_LINK_AMPLITUDE: f64 = 0.3;
/// Frame periods a stopped sonde may lag behind before it leaves the band.
pub const STALE_PERIODS: f64 = 3.0;
/// Spectrum lines per frame period.
pub const LINES_PER_PERIOD: usize = 10;
/// Rate at which each sonde's signal is made for the spectrum, Hz.
pub const NARROW_RATE_HZ: f64 = 48_000.0;
/// The share of the band a spectrum line shows.
pub const USABLE_SHARE: f64 = 0.8;
/// Frame period of the RS41, s.
const FRAME_PERIOD_S: f64 = 1.0;

/// One frame on the air, as the node hands it to the SpyServer.
#[derive(Debug, Clone, PartialEq)]
pub struct AirFrame {
    /// Which sonde (its index in the fleet; 0 for a single node).
    pub sonde: u32,
    /// Its transmit frequency, Hz.
    pub frequency_hz: f64,
    /// The on-air (scrambled) bytes, or `None` when the station does not hear it at all
    /// (below the horizon).
    pub on_air: Option<Arc<[u8]>>,
    /// SNR at the first ground station, dB, in `bandwidth_hz`; `None` without a radio link.
    pub snr_db: Option<f64>,
    /// The station's receiver bandwidth, Hz (the SNR's reference).
    pub bandwidth_hz: f64,
}

impl AirFrame {
    /// Carrier amplitude of this frame (see the module's levels).
    pub fn amplitude(&self) -> f64 {
        match self.snr_db {
            None => NO_LINK_AMPLITUDE,
            Some(s) if s.is_finite() => (10f64.powf(s / 10.0) * NOISE_DENSITY * self.bandwidth_hz)
                .sqrt()
                .min(MAX_AMPLITUDE),
            Some(_) => 0.0,
        }
    }
}

/// A sonde's signal as one receiver makes it: a modulator (none when it is outside the band)
/// and the samples made but not yet sent.
#[derive(Debug)]
struct Track {
    modulator: Option<IqModulator>,
    buf: VecDeque<Iq>,
    periods: u64,
    emitted: u64,
}

impl Track {
    fn new(rate_hz: f64, offset_hz: f64, seed: u64) -> Track {
        let params = IqParams {
            sample_rate_hz: rate_hz,
            offset_hz,
            amplitude: 1.0,
            ..IqParams::default()
        };
        let modulator = (offset_hz.abs() < rate_hz / 2.0)
            .then(|| IqModulator::new(params, seed).ok())
            .flatten();
        Track {
            modulator,
            buf: VecDeque::new(),
            periods: 0,
            emitted: 0,
        }
    }

    /// One frame period of this sonde at `rate_hz`, scaled to the frame's amplitude.
    fn push(&mut self, frame: &AirFrame, rate_hz: f64, scratch: &mut Vec<Iq>) {
        self.periods += 1;
        let end = (self.periods as f64 * FRAME_PERIOD_S * rate_hz).round() as u64;
        let n = (end - self.emitted) as usize;
        self.emitted = end;
        scratch.clear();
        if let Some(m) = &mut self.modulator {
            m.push_frame(frame.on_air.as_deref(), f64::INFINITY, scratch);
        }
        // The modulator counts its own periods; keep the band's length whatever it made.
        scratch.resize(n, Iq::new(0.0, 0.0));
        let a = frame.amplitude() as f32;
        self.buf.extend(scratch.iter().map(|s| s * a));
    }
}

/// Samples every live track has, after dropping tracks that stopped (see [`STALE_PERIODS`]).
fn common_len(tracks: &mut BTreeMap<u32, Track>, rate_hz: f64) -> usize {
    let longest = tracks.values().map(|t| t.buf.len()).max().unwrap_or(0);
    let stale = (STALE_PERIODS * rate_hz) as usize;
    tracks.retain(|_, t| !(t.buf.is_empty() && longest > stale));
    tracks.values().map(|t| t.buf.len()).min().unwrap_or(0)
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// IQ of the band at one rate and centre.
#[derive(Debug)]
pub struct BandIq {
    rate_hz: f64,
    centre_hz: f64,
    seed: u64,
    tracks: BTreeMap<u32, Track>,
    rng: ChaCha8Rng,
    scratch: Vec<Iq>,
}

impl BandIq {
    /// A receiver tuned to `centre_hz`, sampling at `rate_hz`; `seed` seeds its noise.
    pub fn new(rate_hz: f64, centre_hz: f64, seed: u64) -> BandIq {
        BandIq {
            rate_hz,
            centre_hz,
            seed,
            tracks: BTreeMap::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            scratch: Vec::new(),
        }
    }

    /// Sample rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Centre frequency, Hz.
    pub fn centre_hz(&self) -> f64 {
        self.centre_hz
    }

    /// Takes one frame and appends to `out` the samples of the band that are now complete.
    pub fn push(&mut self, frame: &AirFrame, out: &mut Vec<Iq>) {
        let (rate, centre) = (self.rate_hz, self.centre_hz);
        let seed = self.seed.wrapping_add(u64::from(frame.sonde) + 1);
        self.tracks
            .entry(frame.sonde)
            .or_insert_with(|| Track::new(rate, frame.frequency_hz - centre, seed))
            .push(frame, rate, &mut self.scratch);
        let n = common_len(&mut self.tracks, rate);
        if n == 0 {
            return;
        }
        let sigma = if frame.snr_db.is_some() {
            (NOISE_DENSITY * rate / 2.0).sqrt()
        } else {
            0.0
        };
        let start = out.len();
        out.resize(start + n, Iq::new(0.0, 0.0));
        for t in self.tracks.values_mut() {
            for (o, s) in out[start..].iter_mut().zip(t.buf.drain(..n)) {
                *o += s;
            }
        }
        if sigma > 0.0 {
            for o in &mut out[start..] {
                o.re += (gaussian(&mut self.rng) * sigma) as f32;
                o.im += (gaussian(&mut self.rng) * sigma) as f32;
            }
        }
    }
}

/// How a client wants its spectrum lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumView {
    /// The FFT's sample rate, Hz.
    pub rate_hz: f64,
    /// Its centre, Hz.
    pub centre_hz: f64,
    /// Pixels of a line.
    pub pixels: u32,
    /// dB added before scaling to bytes.
    pub db_offset: i32,
    /// dB the 0..255 byte range spans.
    pub db_range: u32,
}

impl SpectrumView {
    /// A line's byte for a power of `dbfs` dB relative to a full-scale carrier: 255 at
    /// 0 dBFS − offset, 0 at −range dBFS − offset, linear in dB between.
    pub fn byte(&self, dbfs: f64) -> u8 {
        let range = f64::from(self.db_range.max(1));
        (255.0 * (dbfs + f64::from(self.db_offset) + range) / range)
            .round()
            .clamp(0.0, 255.0) as u8
    }

    /// Frequency of the centre of pixel `p`, Hz.
    pub fn pixel_frequency_hz(&self, p: usize) -> f64 {
        let span = USABLE_SHARE * self.rate_hz;
        self.centre_hz - span / 2.0 + (p as f64 + 0.5) * span / f64::from(self.pixels)
    }
}

/// Spectrum lines of the band.
pub struct BandSpectrum {
    view: SpectrumView,
    /// Points of the band's FFT.
    wide: usize,
    /// Points of each sonde's snapshot at the narrow rate.
    narrow: usize,
    narrow_fft: Arc<dyn Fft<f64>>,
    window: Vec<f64>,
    seed: u64,
    tracks: BTreeMap<u32, Track>,
    offsets: BTreeMap<u32, f64>,
    rng: ChaCha8Rng,
    noisy: bool,
    scratch: Vec<Iq>,
}

impl std::fmt::Debug for BandSpectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BandSpectrum")
            .field("view", &self.view)
            .field("wide", &self.wide)
            .field("narrow", &self.narrow)
            .finish_non_exhaustive()
    }
}

impl BandSpectrum {
    /// Lines for `view`; `seed` seeds the noise.
    pub fn new(view: SpectrumView, seed: u64) -> BandSpectrum {
        let hop_s = FRAME_PERIOD_S / LINES_PER_PERIOD as f64;
        // Enough bins for the pixels, but a snapshot no longer than the time between lines.
        let want = ((f64::from(view.pixels) / USABLE_SHARE).ceil() as usize).next_power_of_two();
        let longest = prev_power_of_two((view.rate_hz * hop_s) as usize).max(16);
        let wide = want.min(longest);
        let narrow = ((wide as f64 * NARROW_RATE_HZ / view.rate_hz).round() as usize).max(1);
        let narrow_fft = FftPlanner::new().plan_fft_forward(narrow);
        let window = (0..narrow)
            .map(|k| 0.5 - 0.5 * (2.0 * PI * k as f64 / narrow as f64).cos())
            .collect();
        BandSpectrum {
            view,
            wide,
            narrow,
            narrow_fft,
            window,
            seed,
            tracks: BTreeMap::new(),
            offsets: BTreeMap::new(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            noisy: false,
            scratch: Vec::new(),
        }
    }

    /// The view.
    pub fn view(&self) -> &SpectrumView {
        &self.view
    }

    /// Takes one frame and appends the lines now complete, one byte per pixel.
    pub fn push(&mut self, frame: &AirFrame, lines: &mut Vec<Vec<u8>>) {
        self.noisy = frame.snr_db.is_some();
        let offset = frame.frequency_hz - self.view.centre_hz;
        let seed = self.seed.wrapping_add(u64::from(frame.sonde) + 1);
        // Made at the sonde's own carrier: the offset is applied in the frequency domain.
        self.tracks
            .entry(frame.sonde)
            .or_insert_with(|| Track::new(NARROW_RATE_HZ, 0.0, seed))
            .push(frame, NARROW_RATE_HZ, &mut self.scratch);
        self.offsets.insert(frame.sonde, offset);
        let hop = (NARROW_RATE_HZ * FRAME_PERIOD_S / LINES_PER_PERIOD as f64) as usize;
        while common_len(&mut self.tracks, NARROW_RATE_HZ) >= hop {
            lines.push(self.line());
            for t in self.tracks.values_mut() {
                t.buf.drain(..hop);
            }
        }
    }

    /// The line of the snapshot at the head of every track.
    fn line(&mut self) -> Vec<u8> {
        let (n_wide, n_narrow) = (self.wide, self.narrow);
        let delta = self.view.rate_hz / n_wide as f64;
        let mut bins = vec![Complex::new(0.0f64, 0.0); n_wide];
        if self.noisy {
            // A windowed FFT of white noise of variance σ²: bins of variance σ²·Σw².
            let sum_w2 = 0.375 * n_wide as f64;
            let s = (NOISE_DENSITY * self.view.rate_hz * sum_w2 / 2.0).sqrt();
            for b in &mut bins {
                *b = Complex::new(gaussian(&mut self.rng) * s, gaussian(&mut self.rng) * s);
            }
        }
        let scale = n_wide as f64 / n_narrow as f64;
        let mut x = vec![Complex::new(0.0, 0.0); n_narrow];
        for (sonde, t) in &self.tracks {
            let shift = (self.offsets.get(sonde).copied().unwrap_or(0.0) / delta).round() as i64;
            for (k, (xk, w)) in x.iter_mut().zip(&self.window).enumerate() {
                let s = t.buf.get(k).copied().unwrap_or_default();
                *xk = Complex::new(f64::from(s.re), f64::from(s.im)) * *w;
            }
            self.narrow_fft.process(&mut x);
            for (i, xi) in x.iter().enumerate() {
                let k = if i < n_narrow / 2 {
                    i as i64
                } else {
                    i as i64 - n_narrow as i64
                };
                let j = k + shift;
                if j.unsigned_abs() as usize >= n_wide / 2 {
                    continue;
                }
                bins[j.rem_euclid(n_wide as i64) as usize] += xi * scale;
            }
        }
        // dBFS: a full-scale carrier's windowed bin is N/2.
        let full = (n_wide as f64 / 2.0).powi(2);
        let power: Vec<f64> = (0..n_wide)
            .map(|d| bins[(d + n_wide / 2) % n_wide].norm_sqr() / full)
            .collect();
        let pixels = self.view.pixels as usize;
        let first = n_wide as f64 * (1.0 - USABLE_SHARE) / 2.0;
        let per_pixel = n_wide as f64 * USABLE_SHARE / pixels as f64;
        (0..pixels)
            .map(|p| {
                let lo = (first + p as f64 * per_pixel).floor() as usize;
                let hi = ((first + (p + 1) as f64 * per_pixel).floor() as usize)
                    .max(lo + 1)
                    .min(n_wide);
                let mean = power[lo..hi].iter().sum::<f64>() / (hi - lo) as f64;
                self.view.byte(10.0 * (mean + 1e-30).log10())
            })
            .collect()
    }
}

fn prev_power_of_two(n: usize) -> usize {
    if n == 0 {
        0
    } else {
        1 << (usize::BITS - 1 - n.leading_zeros())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::downlink::scramble::scrambled;

    fn frame(sonde: u32, frequency_hz: f64, snr_db: Option<f64>) -> AirFrame {
        let mut bytes = vec![0u8; 320];
        bytes[..8].copy_from_slice(&crate::downlink::fsk::ONAIR_HEADER);
        bytes[0x38] = 0x0F;
        let mut plain = bytes.clone();
        crate::downlink::scramble::xor_mask(&mut plain);
        AirFrame {
            sonde,
            frequency_hz,
            on_air: Some(scrambled(&plain).into()),
            snr_db,
            bandwidth_hz: 10_000.0,
        }
    }

    #[test]
    fn a_frame_period_is_one_second_of_samples_at_the_clients_rate() {
        for rate in [24_000.0, 48_000.0, 96_000.0, 768_000.0] {
            let mut band = BandIq::new(rate, 402.499e6, 1);
            let mut out = Vec::new();
            band.push(&frame(0, 402.5e6, None), &mut out);
            band.push(&frame(0, 402.5e6, None), &mut out);
            assert_eq!(out.len(), 2 * rate as usize, "{rate}");
            let peak = out.iter().map(|s| s.norm()).fold(0.0f32, f32::max);
            assert!(
                (peak - NO_LINK_AMPLITUDE as f32).abs() < 1e-3,
                "{rate}: {peak}"
            );
        }
    }

    #[test]
    fn two_sondes_sum_only_as_far_as_both_have_sent_and_a_stopped_one_leaves() {
        let mut band = BandIq::new(96_000.0, 402.5e6, 1);
        let mut out = Vec::new();
        band.push(&frame(0, 402.49e6, None), &mut out);
        assert_eq!(out.len(), 96_000, "alone, sonde 0 is the band");
        band.push(&frame(1, 402.51e6, None), &mut out);
        assert_eq!(
            out.len(),
            96_000,
            "sonde 1 joins where the band is; it waits for sonde 0"
        );
        band.push(&frame(0, 402.49e6, None), &mut out);
        assert_eq!(out.len(), 2 * 96_000);
        let peak = out[96_000..]
            .iter()
            .map(|s| s.norm())
            .fold(0.0f32, f32::max);
        assert!(
            peak > 1.5 * NO_LINK_AMPLITUDE as f32,
            "both carriers: {peak}"
        );
        band.push(&frame(1, 402.51e6, None), &mut out);
        assert_eq!(out.len(), 2 * 96_000);
        // Sonde 1 stops: one more period together, then sonde 0 runs ahead until sonde 1 is
        // more than STALE_PERIODS behind and leaves.
        for _ in 0..4 {
            band.push(&frame(0, 402.49e6, None), &mut out);
        }
        assert_eq!(out.len(), 3 * 96_000);
        band.push(&frame(0, 402.49e6, None), &mut out);
        assert_eq!(
            out.len(),
            7 * 96_000,
            "sonde 1 left; sonde 0's backlog went out"
        );
    }

    #[test]
    fn noise_follows_the_density_and_the_carrier_the_snr() {
        let mut band = BandIq::new(48_000.0, 402.5e6, 3);
        let mut out = Vec::new();
        band.push(&frame(0, 402.5e6, Some(f64::NEG_INFINITY)), &mut out);
        let var = out.iter().map(|s| f64::from(s.norm_sqr())).sum::<f64>() / out.len() as f64;
        let want = NOISE_DENSITY * 48_000.0;
        println!("noise power per sample {var:.3e} (want {want:.3e})");
        assert!((var / want - 1.0).abs() < 0.05);
        let f = frame(0, 402.5e6, Some(20.0));
        assert!((f.amplitude().powi(2) / (NOISE_DENSITY * 1e4) - 100.0).abs() < 1e-6);
        assert_eq!(frame(0, 0.0, Some(90.0)).amplitude(), MAX_AMPLITUDE);
    }

    #[test]
    fn a_spectrum_line_peaks_at_the_sondes_pixel_above_the_noise() {
        let view = SpectrumView {
            rate_hz: 3_072_000.0,
            centre_hz: 401.5e6,
            pixels: 1000,
            db_offset: 0,
            db_range: 127,
        };
        let mut s = BandSpectrum::new(view, 5);
        let mut lines = Vec::new();
        s.push(&frame(0, 402.5e6, Some(20.0)), &mut lines);
        assert_eq!(lines.len(), LINES_PER_PERIOD);
        // The last line is past the burst: only the idle signal.
        let line = &lines[LINES_PER_PERIOD - 1];
        assert_eq!(line.len(), 1000);
        let (peak_px, peak) = line.iter().enumerate().max_by_key(|(_, v)| **v).unwrap();
        let mut sorted = line.clone();
        sorted.sort_unstable();
        let median = sorted[500];
        let f = view.pixel_frequency_hz(peak_px);
        println!("peak {peak} at pixel {peak_px} ({f:.0} Hz), median {median}");
        assert!(
            (f - 402.5e6).abs() < 2.0 * 0.8 * 3_072_000.0 / 1000.0,
            "{f}"
        );
        assert!(
            f64::from(*peak) - f64::from(median) > 2.0 * 20.0,
            "{peak} vs {median}"
        );
    }
}
