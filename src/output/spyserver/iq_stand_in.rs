//! A stand-in for `downlink::iq` (being written on another branch) with its public API, so the
//! SpyServer can be built and tested before the real modulator lands: continuous-phase FSK
//! whose instantaneous frequency follows the GFSK audio of [`crate::downlink::fsk`], and an FM
//! discriminator in front of that module's audio demodulator. When `downlink::iq` is on `main`
//! this file goes and `super::iq` points there; nothing else changes.

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::downlink::fsk::{self, DemodFrame, FskError, FskModulator, FskParams};

/// One complex baseband sample, full scale 1.0.
pub type Iq = num_complex::Complex<f32>;

/// Reference bandwidth of `snr_db`, Hz (the link's default receiver bandwidth).
const REFERENCE_BANDWIDTH_HZ: f64 = 10_000.0;
/// Rate of the audio the frequency trajectory is taken from, Hz.
const AUDIO_RATE_HZ: u32 = 48_000;

/// Parameters of an IQ stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IqParams {
    /// Sample rate, Hz (default `48000`).
    pub sample_rate_hz: f64,
    /// Sonde frequency minus the tuned centre, Hz (default `0`).
    pub offset_hz: f64,
    /// FSK deviation, Hz (default `2400`).
    pub deviation_hz: f64,
    /// Symbol rate, bit/s (default `4800`).
    pub baud: f64,
    /// Gaussian filter BT (default `0.5`).
    pub bt: f64,
    /// Carrier amplitude, full scale 1 (default `0.5`).
    pub amplitude: f64,
    /// Alternating bits before each frame (default `320`).
    pub preamble_bits: usize,
    /// Frame period, s (default `1`).
    pub frame_period_s: f64,
}

impl Default for IqParams {
    fn default() -> Self {
        Self {
            sample_rate_hz: 48_000.0,
            offset_hz: 0.0,
            deviation_hz: 2400.0,
            baud: 4800.0,
            bt: 0.5,
            amplitude: 0.5,
            preamble_bits: 320,
            frame_period_s: 1.0,
        }
    }
}

/// Why an IQ modulator could not be made.
#[derive(Debug, thiserror::Error)]
pub enum IqError {
    /// A parameter is out of range.
    #[error("iq.{key} = {value}: {requirement}")]
    Invalid {
        /// The parameter.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The audio modulator underneath refused.
    #[error(transparent)]
    Fsk(#[from] FskError),
}

/// Frames to IQ, one frame period at a time.
#[derive(Debug, Clone)]
pub struct IqModulator {
    params: IqParams,
    audio: FskModulator,
    phase: f64,
    rng: ChaCha8Rng,
    emitted: u64,
    periods: u64,
}

impl IqModulator {
    /// A modulator; `seed` seeds the noise.
    pub fn new(params: IqParams, seed: u64) -> Result<Self, IqError> {
        let check = |key, value: f64, ok: bool, requirement| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(IqError::Invalid {
                    key,
                    value,
                    requirement,
                })
            }
        };
        check(
            "sample_rate_hz",
            params.sample_rate_hz,
            params.sample_rate_hz >= 4.0 * params.baud,
            "must be at least 4 samples per bit",
        )?;
        check(
            "offset_hz",
            params.offset_hz,
            params.offset_hz.abs() + params.deviation_hz + params.baud
                <= params.sample_rate_hz / 2.0,
            "the signal must fit inside ±sample_rate/2",
        )?;
        let audio = FskModulator::new(
            FskParams {
                sample_rate_hz: AUDIO_RATE_HZ,
                baud: params.baud,
                bt: params.bt,
                amplitude: 0.5,
                preamble_bits: params.preamble_bits,
                frame_period_s: params.frame_period_s,
                noise_rms: 0.0,
            },
            seed,
        )?;
        Ok(Self {
            params,
            audio,
            phase: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_1C0D),
            emitted: 0,
            periods: 0,
        })
    }

    /// Appends one frame period: preamble, frame and carrier when `on_air` is given, nothing
    /// but noise when it is `None`; white noise for `snr_db` in 10 kHz (∞: none).
    pub fn push_frame(&mut self, on_air: Option<&[u8]>, snr_db: f64, out: &mut Vec<Iq>) {
        let p = self.params;
        let audio = on_air.and_then(|b| self.audio.modulate_frame(b).ok());
        self.periods += 1;
        let end = (self.periods as f64 * p.frame_period_s * p.sample_rate_hz).round() as u64;
        let n = (end - self.emitted) as usize;
        self.emitted = end;
        let full = 0.5 * f64::from(i16::MAX);
        let sigma = if snr_db.is_finite() {
            let snr = 10f64.powf(snr_db / 10.0);
            (p.amplitude * p.amplitude / snr * p.sample_rate_hz / REFERENCE_BANDWIDTH_HZ / 2.0)
                .sqrt()
        } else {
            0.0
        };
        out.reserve(n);
        for k in 0..n {
            let mut s = num_complex::Complex::new(0.0, 0.0);
            if let Some(a) = &audio {
                let x = k as f64 * f64::from(AUDIO_RATE_HZ) / p.sample_rate_hz;
                let i = (x.floor() as usize).min(a.len() - 1);
                let j = (i + 1).min(a.len() - 1);
                let frac = x - i as f64;
                let level = (f64::from(a[i]) * (1.0 - frac) + f64::from(a[j]) * frac) / full;
                let f = p.offset_hz + level * p.deviation_hz;
                self.phase = (self.phase + 2.0 * PI * f / p.sample_rate_hz) % (2.0 * PI);
                s = num_complex::Complex::from_polar(p.amplitude, self.phase);
            }
            if sigma > 0.0 {
                s.re += gaussian(&mut self.rng) * sigma;
                s.im += gaussian(&mut self.rng) * sigma;
            }
            out.push(Iq::new(s.re as f32, s.im as f32));
        }
    }
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// Every frame in `samples`: mixed down by the offset, low-passed, FM-discriminated to audio
/// at 48 kHz, then [`fsk::demodulate`].
pub fn demodulate_iq(samples: &[Iq], params: &IqParams) -> Vec<DemodFrame> {
    let rate = params.sample_rate_hz;
    if samples.len() < 2 {
        return Vec::new();
    }
    // Mix the sonde to 0 Hz and average over ~1/12 kHz: the channel filter.
    let w = -2.0 * PI * params.offset_hz / rate;
    let taps = ((rate / 12_000.0).round() as usize).max(1);
    let mut mixed = Vec::with_capacity(samples.len());
    for (k, s) in samples.iter().enumerate() {
        let r = num_complex::Complex::from_polar(1.0, w * k as f64);
        mixed.push(num_complex::Complex::new(f64::from(s.re), f64::from(s.im)) * r);
    }
    let mut filtered = Vec::with_capacity(mixed.len());
    let mut acc = num_complex::Complex::new(0.0, 0.0);
    for k in 0..mixed.len() {
        acc += mixed[k];
        if k >= taps {
            acc -= mixed[k - taps];
        }
        filtered.push(acc);
    }
    let freq: Vec<f64> = filtered
        .windows(2)
        .map(|p| (p[1] * p[0].conj()).arg() * rate / (2.0 * PI))
        .collect();
    let n_audio = (freq.len() as f64 * f64::from(AUDIO_RATE_HZ) / rate) as usize;
    let scale = 0.5 * f64::from(i16::MAX) / params.deviation_hz;
    let audio: Vec<i16> = (0..n_audio)
        .map(|m| {
            let x = m as f64 * rate / f64::from(AUDIO_RATE_HZ);
            let i = (x as usize).min(freq.len() - 1);
            (freq[i] * scale).clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        })
        .collect();
    fsk::demodulate_at(&audio, AUDIO_RATE_HZ, params.baud)
}
