//! Complex baseband (IQ) of the RS41's 4800-baud GFSK signal as an SDR tuned near the sonde
//! delivers it, with white noise set by a link SNR, and the streaming demodulator that finds
//! frames in such samples again.
//!
//! # Modulator
//! The instantaneous frequency is `offset_hz + deviation_hz · s(t)`, where `s` is the NRZ of
//! the bits (+1 for a `1`, the upper tone, as in [`super::fsk`]) shaped by the transmitter's
//! Gaussian filter (bandwidth-time product `bt`); the phase is its running sum, so the signal is
//! phase-continuous across bits and frame periods. The bits run on one clock over the whole
//! stream: frame period `p` holds bits `round(p·P·baud)` up to `round((p+1)·P·baud)`, namely
//! `preamble_bits` alternating bits (0 first), the on-air frame (least significant bit of each
//! byte first) and alternating idle bits to the period's end, the air time
//! [`super::formats::frame_second_bits`] gives the `bits` form.
//!
//! The SNR is the carrier power over the noise power in [`REFERENCE_BANDWIDTH_HZ`], the
//! bandwidth in which [`crate::link::LinkBudget::snr_db`] is given for a station with the
//! default `bandwidth_hz` (a caller with another station bandwidth `B` adds
//! `10·log10(B / REFERENCE_BANDWIDTH_HZ)` dB). The noise is white over the whole sampled band,
//! so at 2.4 MHz a frame that decodes well has a per-sample SNR some 24 dB below the figure.
//!
//! # Demodulator
//! [`IqDemodulator`] mixes the sonde down to 0 Hz, decimates by `D = ⌊sample_rate / 48 kHz⌋`
//! (a 4th-order CIC filter for the bulk, then a windowed-sinc FIR for the last factor of 8 or
//! less, so that no aliased noise lands in the channel), low-passes the channel to
//! ±(deviation + baud), takes the FM discriminator (the phase step between samples) as audio at
//! `sample_rate / D` and hands that audio to the audio demodulator of [`super::fsk`] in windows
//! of [`WINDOW_S`] that overlap by a longest frame, so memory stays bounded on files of any
//! length. [`demodulate_iq`] is the one-shot wrapper.
//!
//! Byte forms: [`iq_to_u8`]/[`iq_from_u8`] (interleaved I, Q as unsigned bytes with zero at
//! 127.5, as `rtl_sdr` writes) and [`iq_to_s16le`]/[`iq_from_s16le`] (interleaved signed 16-bit
//! little-endian).

use std::f64::consts::TAU;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::fsk::{self, DemodFrame, EXTENDED_FRAME_LEN, ONAIR_HEADER, STANDARD_FRAME_LEN};

/// One complex baseband sample; full scale is 1.0 in each component.
pub type Iq = num_complex::Complex<f32>;

/// Bandwidth in which SNRs are given, Hz: a ground station's default receiver noise bandwidth
/// (`link.stations[].bandwidth_hz`).
pub const REFERENCE_BANDWIDTH_HZ: f64 = 10_000.0;
/// The audio rate the demodulator decimates towards, Hz (it ends in 48–96 kHz, or at the
/// input rate when that is lower).
const AUDIO_RATE_HZ: f64 = 48_000.0;
/// Audio the demodulator collects before it searches for frames, s: a longer window costs
/// memory, a shorter one repeats more of the overlap.
pub const WINDOW_S: f64 = 12.0;
/// Highest sample rate, Hz: the CIC filter's integers must hold its gain (R⁴ for R ≤ 1024).
pub const MAX_SAMPLE_RATE_HZ: f64 = 50e6;
/// Table steps per bit of the shaped frequency (a sample takes the nearest: 1/512 bit off at
/// most, a few hertz of instantaneous frequency).
const SHAPE_STEPS: usize = 256;
/// Input samples the demodulator processes at a time (bounds its scratch buffers).
const BLOCK: usize = 1 << 14;
/// Inputs are clamped to this magnitude per component before the CIC filter's integers.
const CIC_INPUT_LIMIT: f32 = 8.0;
/// Fixed-point bits of a CIC input: 2^19 · 8 · 1024⁴ < 2^63.
const CIC_FRACTION_BITS: i32 = 19;

/// Parameters of the IQ signal and of its demodulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IqParams {
    /// Sample rate, Hz (default: `48000`; any rate from 4 samples per bit up to
    /// [`MAX_SAMPLE_RATE_HZ`], e.g. `2.4e6`).
    pub sample_rate_hz: f64,
    /// The sonde's frequency minus the tuned centre frequency, Hz (default: `0.0`).
    pub offset_hz: f64,
    /// Peak frequency deviation, Hz (default: `2400.0`).
    pub deviation_hz: f64,
    /// Symbol rate, bit/s (default: `4800.0`).
    pub baud: f64,
    /// Bandwidth-time product of the Gaussian filter (default: `0.5`; at least `0.2`).
    pub bt: f64,
    /// Carrier amplitude, full scale 1.0 (default: `0.5`, leaving room for noise).
    pub amplitude: f64,
    /// Alternating bits before each frame (default: `320`, as
    /// [`super::fsk::FskParams::preamble_bits`]).
    pub preamble_bits: usize,
    /// Time from one burst's start to the next, s (default: `1.0`).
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

/// Why IQ could not be made or read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IqError {
    /// A parameter is outside its valid range.
    #[error("iq.{key} = {value}: {requirement}")]
    Invalid {
        /// The parameter's key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy, and how to get there.
        requirement: String,
    },
    /// The longest RS41 frame does not fit into the frame period.
    #[error(
        "iq.frame_period_s = {period_s}: a burst of {burst_bits} bits (preamble and a {EXTENDED_FRAME_LEN}-byte frame) does not fit into its {period_bits:.0} bits; lengthen the period or shorten the preamble"
    )]
    BurstTooLong {
        /// The period, s.
        period_s: f64,
        /// Preamble plus frame bits.
        burst_bits: usize,
        /// Bits that fit in one period.
        period_bits: f64,
    },
}

impl IqParams {
    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), IqError> {
        let check = |key, value: f64, ok: bool, requirement: String| {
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
        check("baud", self.baud, self.baud > 0.0, "must be > 0".into())?;
        check(
            "sample_rate_hz",
            self.sample_rate_hz,
            self.sample_rate_hz >= 4.0 * self.baud && self.sample_rate_hz <= MAX_SAMPLE_RATE_HZ,
            format!(
                "must be at least 4 samples per bit ({} Hz) and at most {MAX_SAMPLE_RATE_HZ} Hz",
                4.0 * self.baud
            ),
        )?;
        check(
            "deviation_hz",
            self.deviation_hz,
            self.deviation_hz > 0.0,
            "must be > 0".into(),
        )?;
        let half_band = self.deviation_hz + self.baud;
        check(
            "offset_hz",
            self.offset_hz,
            self.offset_hz.abs() + half_band <= 0.5 * self.sample_rate_hz,
            format!(
                "the signal (offset ± {half_band} Hz) must lie inside the sampled band ±{} Hz: tune the centre frequency nearer the sonde or sample faster",
                0.5 * self.sample_rate_hz
            ),
        )?;
        check("bt", self.bt, self.bt >= 0.2, "must be ≥ 0.2".into())?;
        check(
            "amplitude",
            self.amplitude,
            self.amplitude > 0.0 && self.amplitude <= 1.0,
            "must be in (0, 1] of full scale".into(),
        )?;
        check(
            "frame_period_s",
            self.frame_period_s,
            self.frame_period_s > 0.0,
            "must be > 0".into(),
        )?;
        let burst_bits = self.preamble_bits + 8 * EXTENDED_FRAME_LEN;
        let period_bits = self.frame_period_s * self.baud;
        // The Gaussian tail of the last bit must end inside the period too.
        if burst_bits as f64 + 2.0 > period_bits {
            return Err(IqError::BurstTooLong {
                period_s: self.frame_period_s,
                burst_bits,
                period_bits,
            });
        }
        Ok(())
    }

    /// The noise rms per component that gives `snr_db` for a carrier of `amplitude`.
    fn sigma_for(&self, amplitude: f64, snr_db: f64) -> f64 {
        let snr = 10f64.powf(snr_db / 10.0);
        // Complex noise of total power 2σ² spread evenly over the sample rate has
        // 2σ²·B/fs in the reference band; the carrier has power A².
        amplitude * (self.sample_rate_hz / (2.0 * REFERENCE_BANDWIDTH_HZ * snr)).sqrt()
    }
}

/// The standard normal distribution function, from the error function (Abramowitz and Stegun
/// 7.1.26, absolute error below 1.5e-7: plenty for a pulse-shape table).
fn normal_cdf(x: f64) -> f64 {
    let z = x / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z.abs());
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    0.5 * (1.0 + if z >= 0.0 { erf } else { -erf })
}

/// Turns frames into phase-continuous GFSK IQ, one frame period per call; owns the seeded noise.
#[derive(Debug, Clone)]
pub struct IqModulator {
    params: IqParams,
    /// Neighbouring bits on each side whose Gaussian tails reach into a bit.
    reach: usize,
    /// For every pattern of the 2·reach+1 bits around a bit, at `SHAPE_STEPS + 1` points over
    /// the bit: the phase step of one sample at the shaped frequency there, with its cosine
    /// and sine (row `pattern`).
    steps: Vec<[f64; 3]>,
    rng: ChaCha8Rng,
    /// Samples emitted so far, so fractional period lengths do not drift.
    emitted: u64,
    periods: u64,
    /// Carrier phase at the next sample, rad.
    phase: f64,
    /// The noise rms per component of the last frame with a finite SNR (the receiver's floor
    /// does not change when the sonde falls silent).
    last_sigma: f64,
    /// The last `reach + 1` bits of the previous period.
    tail: Vec<bool>,
    /// Scratch: this period's bits with the neighbours on both sides.
    bits: Vec<bool>,
    /// Scratch: random bytes of the noise.
    noise_words: Vec<u8>,
}

impl IqModulator {
    /// A modulator; `seed` seeds the noise (unused while the SNR is infinite).
    pub fn new(params: IqParams, seed: u64) -> Result<Self, IqError> {
        params.validate()?;
        // Gaussian impulse response of bandwidth B = BT/T: σ = √(ln 2)/(2πB), in bits. A bit's
        // shaped pulse is the difference of two normal distribution functions; it is negligible
        // beyond 4σ from the bit's edges.
        let sigma = 2f64.ln().sqrt() / (TAU * params.bt);
        let reach = ((1.5 + 4.0 * sigma).ceil() as usize - 1).max(1);
        let width = 2 * reach + 1;
        let pulse = |tau: f64| normal_cdf((tau + 0.5) / sigma) - normal_cdf((tau - 0.5) / sigma);
        let w0 = TAU * params.offset_hz / params.sample_rate_hz;
        let wd = TAU * params.deviation_hz / params.sample_rate_hz;
        let mut steps = Vec::with_capacity((1 << width) * (SHAPE_STEPS + 1));
        for pattern in 0..1usize << width {
            for step in 0..=SHAPE_STEPS {
                let u = step as f64 / SHAPE_STEPS as f64;
                // Bit i of the pattern is bit k − reach + i; τ from its centre.
                let level: f64 = (0..width)
                    .map(|i| {
                        let sign = if pattern >> i & 1 == 1 { 1.0 } else { -1.0 };
                        sign * pulse(u - 0.5 + reach as f64 - i as f64)
                    })
                    .sum();
                let dphi = w0 + wd * level;
                steps.push([dphi, dphi.cos(), dphi.sin()]);
            }
        }
        Ok(Self {
            params,
            reach,
            steps,
            rng: ChaCha8Rng::seed_from_u64(seed),
            emitted: 0,
            periods: 0,
            phase: 0.0,
            last_sigma: 0.0,
            tail: (0..=reach).map(|i| i % 2 == 1).collect(),
            bits: Vec::new(),
            noise_words: Vec::new(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &IqParams {
        &self.params
    }

    /// Samples emitted so far.
    pub fn samples_emitted(&self) -> u64 {
        self.emitted
    }

    /// Appends one frame period of samples to `out`: preamble + the on-air (scrambled) frame
    /// bits, then idle bits to the period's end (same air time as
    /// [`super::formats::frame_second_bits`]), with white Gaussian noise such that the SNR in
    /// [`REFERENCE_BANDWIDTH_HZ`] is `snr_db` (`f64::INFINITY` = no noise). `None` = the sonde
    /// is not heard: noise only, at the level `snr_db` gives for the carrier amplitude, or, when
    /// `snr_db` is not finite (−∞, as a link gives below the horizon), at the level of the last
    /// frame with a finite SNR (none before one). Fractional samples per period carry over (any
    /// sample rate). Bits beyond the period (a frame longer than the extended 518 bytes) are
    /// cut.
    pub fn push_frame(&mut self, on_air: Option<&[u8]>, snr_db: f64, out: &mut Vec<Iq>) {
        let a = self.params.amplitude;
        let sigma = if snr_db.is_finite() {
            let s = self.params.sigma_for(a, snr_db);
            self.last_sigma = s;
            s
        } else if snr_db == f64::INFINITY {
            0.0
        } else {
            self.last_sigma
        };
        let heard = on_air.filter(|_| snr_db > f64::NEG_INFINITY);
        self.push(heard, if heard.is_some() { a } else { 0.0 }, sigma, out);
    }

    /// As [`Self::push_frame`], but as a receiver without gain control sees it: the noise is
    /// held at `noise_rms` per component (full scale 1) and the carrier follows the SNR, up to
    /// the `amplitude` parameter; a stronger signal keeps that amplitude and the noise drops
    /// instead (as an AGC would hold it). `None` or an SNR of −∞: noise only. An 8-bit file
    /// keeps a weak carrier well: the noise dithers it.
    pub fn push_frame_at_noise_floor(
        &mut self,
        on_air: Option<&[u8]>,
        snr_db: f64,
        noise_rms: f64,
        out: &mut Vec<Iq>,
    ) -> Result<(), IqError> {
        if !(noise_rms.is_finite() && noise_rms >= 0.0) {
            return Err(IqError::Invalid {
                key: "noise_rms",
                value: noise_rms,
                requirement: "must be finite and ≥ 0".into(),
            });
        }
        let heard = on_air.filter(|_| snr_db > f64::NEG_INFINITY && !snr_db.is_nan());
        let (a, sigma) = match heard {
            None => (0.0, noise_rms),
            Some(_) if snr_db == f64::INFINITY || noise_rms == 0.0 => (self.params.amplitude, 0.0),
            Some(_) => {
                // The amplitude that gives the SNR over this noise: invert sigma_for.
                let unit = self.params.sigma_for(1.0, snr_db);
                let a = noise_rms / unit;
                if a > self.params.amplitude {
                    (self.params.amplitude, self.params.amplitude * unit)
                } else {
                    (a, noise_rms)
                }
            }
        };
        self.last_sigma = sigma;
        self.push(heard, a, sigma, out);
        Ok(())
    }

    fn push(&mut self, on_air: Option<&[u8]>, amplitude: f64, sigma: f64, out: &mut Vec<Iq>) {
        let p = self.params;
        let period_bits = p.frame_period_s * p.baud;
        let k0 = (self.periods as f64 * period_bits).round() as i64;
        self.periods += 1;
        let k1 = (self.periods as f64 * period_bits).round() as i64;
        let end = (self.periods as f64 * p.frame_period_s * p.sample_rate_hz).round() as u64;
        let n_bits = (k1 - k0) as usize;
        let margin = self.reach + 1;

        // This period's bits, with the previous period's last bits before them and the next
        // period's first bits (its preamble, or the header without one) after them.
        self.bits.clear();
        self.bits.extend_from_slice(&self.tail);
        let preamble = (0..p.preamble_bits).map(|i| i % 2 == 1);
        let frame = on_air.unwrap_or(&[]);
        self.bits.extend(
            preamble
                .clone()
                .chain(fsk::bits_lsb_first(frame))
                .take(n_bits),
        );
        let used = self.bits.len() - margin;
        self.bits.extend((used..n_bits).map(|i| i % 2 == 1));
        self.tail.clear();
        self.tail
            .extend_from_slice(&self.bits[self.bits.len() - margin..]);
        self.bits.extend(
            preamble
                .chain(fsk::bits_lsb_first(&ONAIR_HEADER))
                .take(margin),
        );

        let bits_per_sample = p.baud / p.sample_rate_hz;
        // Small phase steps: a rotating phasor, re-synchronised with the exact phase at every
        // bit, is several times cheaper than a sine and cosine per sample.
        let rotate = (TAU * (p.offset_hz.abs() + p.deviation_hz) / p.sample_rate_hz) <= 0.5;
        let base = k0 - margin as i64;
        let row_len = SHAPE_STEPS + 1;
        let width = 2 * self.reach + 1;
        let first_new = out.len();
        let mut phase = self.phase;
        let mut n = self.emitted;
        // One bit at a time: the pattern and the phasor's re-synchronisation once per bit,
        // and no `floor` (a library call without SSE4.1) or u64 conversion per sample.
        while n < end {
            let kf = ((n as f64 + 0.5) * bits_per_sample).floor();
            let k = kf as i64;
            // Samples whose step midpoint lies in bit k: (m + 0.5)·bits_per_sample < k + 1.
            let stop = ((((k + 1) as f64) / bits_per_sample - 0.5).ceil() as u64).clamp(n + 1, end);
            let first = (k - base) as usize - self.reach;
            let pattern = self.bits[first..first + width]
                .iter()
                .enumerate()
                .fold(0usize, |acc, (i, &b)| acc | (usize::from(b) << i));
            let row = &self.steps[pattern * row_len..(pattern + 1) * row_len];
            phase = phase.rem_euclid(TAU);
            let (mut sin, mut cos) = phase.sin_cos();
            // Position of the step midpoint in the bit, in table steps.
            let mut x = ((n as f64 + 0.5) * bits_per_sample - kf) * SHAPE_STEPS as f64;
            let dx = bits_per_sample * SHAPE_STEPS as f64;
            let start = out.len();
            out.resize(start + (stop - n) as usize, Iq::new(0.0, 0.0));
            for z in &mut out[start..] {
                let i = ((x + 0.5) as i64).clamp(0, SHAPE_STEPS as i64) as usize;
                let [dphi, dc, ds] = row[i];
                *z = Iq::new((amplitude * cos) as f32, (amplitude * sin) as f32);
                phase += dphi;
                if rotate {
                    (cos, sin) = (cos * dc - sin * ds, cos * ds + sin * dc);
                } else {
                    (sin, cos) = phase.sin_cos();
                }
                x += dx;
            }
            n = stop;
        }
        self.phase = phase;
        if sigma > 0.0 {
            let scale = (sigma / NOISE_STD) as f32;
            // Random words a block at a time: the generator's block function runs vectorised
            // instead of once per call.
            for chunk in out[first_new..].chunks_mut(NOISE_BLOCK) {
                self.noise_words.resize(8 * chunk.len(), 0);
                self.rng.fill_bytes(&mut self.noise_words);
                for (z, w) in chunk.iter_mut().zip(self.noise_words.chunks_exact(8)) {
                    let [a, b, c, d, e, f, g, h] = *w else {
                        unreachable!("chunks of 8")
                    };
                    let sum = |p: u8, q: u8, r: u8, s: u8| {
                        (u32::from(p) + u32::from(q) + u32::from(r) + u32::from(s)) as f32 - 510.0
                    };
                    z.re += scale * sum(a, b, c, d);
                    z.im += scale * sum(e, f, g, h);
                }
            }
        }
        self.emitted = end;
    }
}

/// Standard deviation of the sum of four independent uniform bytes: √(4·(256² − 1)/12).
/// The noise of a component is such a sum of four random bytes less its mean 510 (an
/// Irwin–Hall deviate): a fraction of the cost of a Box–Muller pair, and after the
/// demodulator's filters, which sum dozens to hundreds of samples, Gaussian to any measurable
/// degree (only single samples' tails, cut at 3.45σ, differ).
const NOISE_STD: f64 = 147.801_894_440_297_8;

/// Samples whose noise words are drawn at a time.
const NOISE_BLOCK: usize = 4096;

/// Windowed-sinc (Blackman) low-pass taps at `rate_hz` with the −6 dB point at `cutoff_hz`
/// and a transition `transition_hz` wide, unit gain at 0 Hz.
fn lowpass_taps(rate_hz: f64, cutoff_hz: f64, transition_hz: f64) -> Vec<f32> {
    let mut len = (5.5 * rate_hz / transition_hz).ceil() as usize;
    len |= 1;
    let fc = cutoff_hz / rate_hz;
    let mid = (len - 1) as f64 / 2.0;
    let taps: Vec<f64> = (0..len)
        .map(|i| {
            let x = i as f64 - mid;
            let sinc = if x == 0.0 {
                2.0 * fc
            } else {
                (TAU * fc * x).sin() / (std::f64::consts::PI * x)
            };
            let w = i as f64 / (len - 1).max(1) as f64;
            let blackman = 0.42 - 0.5 * (TAU * w).cos() + 0.08 * (2.0 * TAU * w).cos();
            sinc * blackman
        })
        .collect();
    let sum: f64 = taps.iter().sum();
    taps.iter().map(|t| (t / sum) as f32).collect()
}

/// A decimating FIR filter with real, symmetric taps over a stream.
#[derive(Debug, Clone)]
struct FirDecimator {
    taps: Vec<f32>,
    factor: usize,
    /// The last `taps.len() − 1` inputs, then the current block.
    history: Vec<Iq>,
    /// Index in `history` of the newest input of the next output.
    next: usize,
}

impl FirDecimator {
    fn new(taps: Vec<f32>, factor: usize) -> Self {
        let len = taps.len();
        Self {
            taps,
            factor,
            history: vec![Iq::new(0.0, 0.0); len - 1],
            next: len - 1,
        }
    }

    fn process(&mut self, input: &[Iq], out: &mut Vec<Iq>) {
        self.history.extend_from_slice(input);
        let len = self.taps.len();
        while self.next < self.history.len() {
            let window = &self.history[self.next + 1 - len..=self.next];
            let (mut re, mut im) = (0.0f32, 0.0f32);
            for (t, x) in self.taps.iter().zip(window) {
                re += t * x.re;
                im += t * x.im;
            }
            out.push(Iq::new(re, im));
            self.next += self.factor;
        }
        let drop = self.history.len() - (len - 1);
        self.history.drain(..drop);
        self.next -= drop;
    }

    /// Delay of an output behind its newest input, in input samples.
    fn delay(&self) -> f64 {
        (self.taps.len() - 1) as f64 / 2.0
    }
}

/// A 4th-order cascaded integrator–comb decimator in wrapping fixed point: four additions per
/// sample and component, whatever the factor, and exact (the integrators may wrap, the combs
/// undo it).
#[derive(Debug, Clone)]
struct Cic {
    factor: usize,
    count: usize,
    /// Integrators, I then Q.
    integrators: [[i64; 4]; 2],
    /// Comb delays, I then Q.
    combs: [[i64; 4]; 2],
    out_scale: f32,
}

impl Cic {
    fn new(factor: usize) -> Self {
        let gain = (factor as f64).powi(4) * f64::from(1i32 << CIC_FRACTION_BITS);
        Self {
            factor,
            count: 0,
            integrators: [[0; 4]; 2],
            combs: [[0; 4]; 2],
            out_scale: (1.0 / gain) as f32,
        }
    }

    fn process(&mut self, input: &[Iq], out: &mut Vec<Iq>) {
        let scale = (1i64 << CIC_FRACTION_BITS) as f32;
        for z in input {
            let x = [
                (z.re.clamp(-CIC_INPUT_LIMIT, CIC_INPUT_LIMIT) * scale) as i64,
                (z.im.clamp(-CIC_INPUT_LIMIT, CIC_INPUT_LIMIT) * scale) as i64,
            ];
            for (s, x) in self.integrators.iter_mut().zip(x) {
                s[0] = s[0].wrapping_add(x);
                s[1] = s[1].wrapping_add(s[0]);
                s[2] = s[2].wrapping_add(s[1]);
                s[3] = s[3].wrapping_add(s[2]);
            }
            self.count += 1;
            if self.count == self.factor {
                self.count = 0;
                let mut y = [0f32; 2];
                for ((y, s), combs) in y.iter_mut().zip(&self.integrators).zip(&mut self.combs) {
                    let mut v = s[3];
                    for d in combs {
                        let prev = *d;
                        *d = v;
                        v = v.wrapping_sub(prev);
                    }
                    *y = v as f32 * self.out_scale;
                }
                out.push(Iq::new(y[0], y[1]));
            }
        }
    }
}

/// Finds RS41 frames in a stream of IQ samples, block by block, in bounded memory.
#[derive(Debug, Clone)]
pub struct IqDemodulator {
    params: IqParams,
    /// Mixer step, rad per sample (0: the sonde is at the centre already).
    mix_step: f64,
    mix_phase: f64,
    cic: Option<Cic>,
    anti_alias: Option<FirDecimator>,
    channel: FirDecimator,
    decimation: usize,
    audio_rate_hz: f64,
    /// Audio level per rad of phase step: a tone at ±deviation becomes ±half of full scale.
    audio_scale: f32,
    previous: Iq,
    /// Audio not yet searched to the end; `audio[0]` is audio sample `audio_base`.
    audio: Vec<i16>,
    audio_base: u64,
    /// Audio position of the last frame handed out, to drop the overlap's repeats.
    last_frame_at: Option<f64>,
    window: usize,
    overlap: usize,
    lookback: usize,
    scratch: [Vec<Iq>; 4],
}

impl IqDemodulator {
    /// A demodulator for a sonde at `params.offset_hz` in samples at `params.sample_rate_hz`
    /// (the modulation keys matter: deviation and baud; amplitude and period do not).
    pub fn new(params: IqParams) -> Result<Self, IqError> {
        params.validate()?;
        let fs = params.sample_rate_hz;
        let decimation = ((fs / AUDIO_RATE_HZ).floor() as usize).max(1);
        // The FIR takes the largest factor of 8 or less, the CIC the rest.
        let fir_factor = (1..=8).rev().find(|m| decimation % m == 0).unwrap_or(1);
        let cic_factor = decimation / fir_factor;
        let audio_rate_hz = fs / decimation as f64;
        let channel_cutoff = params.deviation_hz + params.baud;
        let channel_transition = params.baud;
        let channel_stop = channel_cutoff + channel_transition / 2.0;
        let anti_alias = (fir_factor > 1).then(|| {
            let rate = fs / cic_factor as f64;
            // Only noise that would alias into the channel must go.
            let transition = audio_rate_hz - 2.0 * channel_stop;
            FirDecimator::new(
                lowpass_taps(rate, audio_rate_hz / 2.0, transition),
                fir_factor,
            )
        });
        let channel = FirDecimator::new(
            lowpass_taps(audio_rate_hz, channel_cutoff, channel_transition),
            1,
        );
        let sps = audio_rate_hz / params.baud;
        let window = (WINDOW_S * audio_rate_hz) as usize;
        // A frame found with its header before `len − overlap` lies wholly in the window, with
        // room for the demodulator's DC window and timing drift.
        let overlap = ((8 * EXTENDED_FRAME_LEN + 256) as f64 * sps).ceil() as usize;
        let lookback = (96.0 * sps).ceil() as usize;
        Ok(Self {
            params,
            mix_step: -TAU * params.offset_hz / fs,
            mix_phase: 0.0,
            cic: (cic_factor > 1).then(|| Cic::new(cic_factor)),
            anti_alias,
            channel,
            decimation,
            audio_rate_hz,
            audio_scale: (0.5 * f64::from(i16::MAX) * audio_rate_hz / (TAU * params.deviation_hz))
                as f32,
            previous: Iq::new(0.0, 0.0),
            audio: Vec::with_capacity(window + BLOCK),
            audio_base: 0,
            last_frame_at: None,
            window: window.max(2 * overlap),
            overlap,
            lookback,
            scratch: Default::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &IqParams {
        &self.params
    }

    /// Rate of the discriminator audio the frames are searched in, Hz.
    pub fn audio_rate_hz(&self) -> f64 {
        self.audio_rate_hz
    }

    /// Takes the next samples; returns the frames completed so far (each once, in order;
    /// `start_sample` counts input samples from the stream's start, delays of the filters
    /// taken off).
    pub fn push(&mut self, samples: &[Iq]) -> Vec<DemodFrame> {
        let mut found = Vec::new();
        for block in samples.chunks(BLOCK) {
            self.filter(block);
            if self.audio.len() >= self.window {
                self.search(false, &mut found);
            }
        }
        found
    }

    /// Searches the audio still held to its end: the frames after the last [`Self::push`].
    pub fn finish(mut self) -> Vec<DemodFrame> {
        let mut found = Vec::new();
        self.search(true, &mut found);
        found
    }

    /// Mixer, decimators, channel filter and discriminator over one block.
    fn filter(&mut self, block: &[Iq]) {
        let [mixed, decimated, narrowed, channel] = &mut self.scratch;
        let mut current: &[Iq] = block;
        if self.mix_step != 0.0 {
            mixed.clear();
            // A rotating phasor, re-synchronised with the exact phase every 1024 samples.
            for chunk in current.chunks(1024) {
                let (s, c) = self.mix_phase.sin_cos();
                let mut lo = num_complex::Complex::<f64>::new(c, s);
                let (ds, dc) = self.mix_step.sin_cos();
                let step = num_complex::Complex::<f64>::new(dc, ds);
                for z in chunk {
                    let l = Iq::new(lo.re as f32, lo.im as f32);
                    mixed.push(z * l);
                    lo *= step;
                }
                self.mix_phase = (self.mix_phase + self.mix_step * chunk.len() as f64) % TAU;
            }
            current = mixed;
        }
        if let Some(cic) = &mut self.cic {
            decimated.clear();
            cic.process(current, decimated);
            current = decimated;
        }
        if let Some(fir) = &mut self.anti_alias {
            narrowed.clear();
            fir.process(current, narrowed);
            current = narrowed;
        }
        channel.clear();
        self.channel.process(current, channel);
        for &z in channel.iter() {
            let d = z * self.previous.conj();
            self.previous = z;
            let level = d.im.atan2(d.re) * self.audio_scale;
            self.audio
                .push(level.clamp(f32::from(i16::MIN), f32::from(i16::MAX)) as i16);
        }
    }

    /// Input sample of the audio position `j` (the filters' delays taken off).
    fn input_position(&self, j: f64) -> f64 {
        // The audio demodulator counts sample k as covering [k, k + 1), half a sample after
        // its time; the discriminator's output sits between two channel samples.
        let mut x = j - 1.0 - self.channel.delay();
        if let Some(fir) = &self.anti_alias {
            x = x * fir.factor as f64 - fir.delay();
        }
        if let Some(cic) = &self.cic {
            let r = cic.factor as f64;
            // Output k is formed with inputs up to kR + R − 1, its response centred 2(R − 1)
            // before that.
            x = x * r - (r - 1.0);
        }
        x
    }

    /// Runs the audio demodulator over the audio held; hands out the frames whose header
    /// starts before the overlap (all of them at the end) and drops the audio before them.
    fn search(&mut self, at_end: bool, found: &mut Vec<DemodFrame>) {
        let rate = self.audio_rate_hz.round().max(1.0);
        // `demodulate_at` takes an integer rate; the baud scales with it to keep samples per bit.
        let baud = self.params.baud * rate / self.audio_rate_hz;
        let frames = fsk::demodulate_at(&self.audio, rate as u32, baud);
        let cut = if at_end {
            self.audio.len()
        } else {
            self.audio.len() - self.overlap
        };
        // Frames never overlap: one found again within a shortest frame of the last is a repeat.
        let min_gap = (8 * STANDARD_FRAME_LEN) as f64 * self.audio_rate_hz / self.params.baud;
        for mut f in frames {
            if f.start_sample >= cut as f64 {
                break;
            }
            let at = self.audio_base as f64 + f.start_sample;
            if self.last_frame_at.is_some_and(|last| at < last + min_gap) {
                continue;
            }
            self.last_frame_at = Some(at);
            f.start_sample = self.input_position(at);
            found.push(f);
        }
        if !at_end {
            let drop = cut.saturating_sub(self.lookback);
            self.audio.drain(..drop);
            self.audio_base += drop as u64;
        }
    }

    /// Decimation from the input to the audio rate.
    pub fn decimation(&self) -> usize {
        self.decimation
    }
}

/// Demodulates IQ (the sonde at `params.offset_hz`): mix down, low-pass/decimate to the audio
/// rate, FM discriminator, then the audio demodulator of [`super::fsk`]. Invalid parameters
/// find nothing; [`IqDemodulator::new`] says why.
pub fn demodulate_iq(samples: &[Iq], params: &IqParams) -> Vec<DemodFrame> {
    let Ok(mut d) = IqDemodulator::new(*params) else {
        return Vec::new();
    };
    let mut frames = d.push(samples);
    frames.extend(d.finish());
    frames
}

/// Sample types of raw interleaved IQ files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IqSampleType {
    /// Unsigned bytes, zero at 127.5 (`rtl_sdr`).
    #[default]
    U8,
    /// Signed 16-bit little-endian.
    S16,
}

impl IqSampleType {
    /// Bytes per complex sample.
    pub fn bytes_per_sample(self) -> usize {
        match self {
            IqSampleType::U8 => 2,
            IqSampleType::S16 => 4,
        }
    }

    /// Appends the bytes of `samples` to `out`.
    pub fn encode(self, samples: &[Iq], out: &mut Vec<u8>) {
        match self {
            IqSampleType::U8 => iq_to_u8(samples, out),
            IqSampleType::S16 => iq_to_s16le(samples, out),
        }
    }

    /// Appends the whole samples in `bytes` to `out`; returns the bytes used (a partial
    /// sample at the end is left for the next call).
    pub fn decode(self, bytes: &[u8], out: &mut Vec<Iq>) -> usize {
        match self {
            IqSampleType::U8 => iq_from_u8(bytes, out),
            IqSampleType::S16 => iq_from_s16le(bytes, out),
        }
    }
}

/// Appends `samples` as interleaved unsigned bytes (I, Q): `127.5 + 127.5·x` rounded (halves
/// up), clipped to 0..=255.
pub fn iq_to_u8(samples: &[Iq], out: &mut Vec<u8>) {
    out.reserve(2 * samples.len());
    for z in samples {
        for x in [z.re, z.im] {
            // Truncating a non-negative value is a floor; + 0.5 makes it a rounding (and
            // `round` is a library call per component without SSE4.1).
            out.push((128.0 + 127.5 * x).clamp(0.0, 255.0) as u8);
        }
    }
}

/// Appends `samples` as interleaved signed 16-bit little-endian (I, Q): `32767·x` rounded
/// (halves up), clipped.
pub fn iq_to_s16le(samples: &[Iq], out: &mut Vec<u8>) {
    out.reserve(4 * samples.len());
    for z in samples {
        for x in [z.re, z.im] {
            // Rounded (halves up) by truncating a non-negative value, as in `iq_to_u8`.
            let v = ((32768.5 + 32767.0 * x).clamp(0.0, 65535.0) as u32 as i32 - 32768) as i16;
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
}

/// Appends the samples of interleaved unsigned bytes to `out`; returns the bytes used (whole
/// samples only).
pub fn iq_from_u8(bytes: &[u8], out: &mut Vec<Iq>) -> usize {
    let pairs = bytes.chunks_exact(2);
    out.reserve(pairs.len());
    let used = 2 * pairs.len();
    for p in pairs {
        out.push(Iq::new(
            (f32::from(p[0]) - 127.5) / 127.5,
            (f32::from(p[1]) - 127.5) / 127.5,
        ));
    }
    used
}

/// Appends the samples of interleaved signed 16-bit little-endian to `out`; returns the bytes
/// used (whole samples only).
pub fn iq_from_s16le(bytes: &[u8], out: &mut Vec<Iq>) -> usize {
    let quads = bytes.chunks_exact(4);
    out.reserve(quads.len());
    let used = 4 * quads.len();
    for q in quads {
        let i = i16::from_le_bytes([q[0], q[1]]);
        let v = i16::from_le_bytes([q[2], q[3]]);
        out.push(Iq::new(f32::from(i) / 32767.0, f32::from(v) / 32767.0));
    }
    used
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::downlink::scramble;

    /// An on-air standard frame with the header and the frame-type byte right.
    fn frame(seed: u8) -> Vec<u8> {
        let mut f = vec![0u8; STANDARD_FRAME_LEN];
        f[..8].copy_from_slice(&crate::downlink::layout::HEADER);
        f[crate::downlink::layout::FRAME_TYPE_AT] =
            crate::downlink::layout::FrameKind::Standard.type_byte();
        for (k, b) in f.iter_mut().enumerate().skip(0x39) {
            *b = (k as u8).wrapping_mul(31).wrapping_add(seed);
        }
        scramble::scrambled(&f)
    }

    #[test]
    fn byte_forms_round_trip_and_lay_out_as_rtl_sdr_and_s16le() {
        let s = [
            Iq::new(1.0, -1.0),
            Iq::new(0.0, 0.25),
            Iq::new(2.0, -3.0),
            Iq::new(-0.5, 0.999),
        ];
        let mut u8s = Vec::new();
        iq_to_u8(&s, &mut u8s);
        assert_eq!(&u8s[..4], &[255, 0, 128, 159]);
        assert_eq!(&u8s[4..6], &[255, 0], "clipped");
        let mut back = Vec::new();
        assert_eq!(iq_from_u8(&u8s[..7], &mut back), 6, "a half sample stays");
        assert_eq!(back.len(), 3);
        for (a, b) in s.iter().zip(&back).take(2) {
            assert!((a - b).norm() <= 0.6 / 127.5 * 2f32.sqrt(), "{a} {b}");
        }
        let mut s16 = Vec::new();
        iq_to_s16le(&s, &mut s16);
        assert_eq!(&s16[..4], &[0xFF, 0x7F, 0x01, 0x80]);
        assert_eq!(
            &s16[4..8],
            &[0, 0, 0x00, 0x20],
            "0.25 = 8191.75 → 8192 = 0x2000"
        );
        let mut back = Vec::new();
        assert_eq!(IqSampleType::S16.decode(&s16[..15], &mut back), 12);
        assert_eq!(back.len(), 3);
        for (a, b) in [s[0], s[1]].iter().zip(&back) {
            assert!((a - b).norm() <= 1e-4, "{a} {b}");
        }
        assert!(
            back[2].re == 1.0 && back[2].im <= -1.0,
            "clipped: {}",
            back[2]
        );
    }

    #[test]
    fn a_one_bit_is_the_upper_tone_and_the_phase_is_continuous() {
        let p = IqParams {
            preamble_bits: 0,
            ..IqParams::default()
        };
        let mut m = IqModulator::new(p, 0).unwrap();
        let mut out = Vec::new();
        // 0xFF then 0x00: eight upper-tone bits, then eight lower ones, 10 samples a bit.
        let f = [0xFF, 0x00];
        m.push_frame(Some(&f), f64::INFINITY, &mut out);
        m.push_frame(Some(&f), f64::INFINITY, &mut out);
        assert_eq!(out.len(), 96_000);
        let freq = |n: usize| (out[n + 1] * out[n].conj()).arg() as f64 * 48_000.0 / TAU;
        assert!((freq(45) - 2400.0).abs() < 30.0, "{}", freq(45));
        assert!((freq(125) + 2400.0).abs() < 30.0, "{}", freq(125));
        let mut largest_step = 0f64;
        for (n, z) in out.iter().enumerate().take(out.len() - 1) {
            assert!((z.norm() - 0.5).abs() < 1e-5, "amplitude at {n}");
            largest_step = largest_step.max(freq(n).abs());
        }
        assert!(largest_step < 2401.0, "a phase jump: {largest_step} Hz");
    }

    #[test]
    fn noise_in_the_reference_band_matches_the_requested_snr() {
        use rustfft::{FftPlanner, num_complex::Complex as C64};
        for (rate, len) in [(48_000.0, 1usize << 16), (2.4e6, 1 << 20)] {
            let p = IqParams {
                sample_rate_hz: rate,
                ..IqParams::default()
            };
            for snr_db in [0.0, 12.0, 30.0] {
                let mut m = IqModulator::new(p, 7).unwrap();
                let mut out = Vec::new();
                while out.len() < len {
                    m.push_frame(None, snr_db, &mut out);
                }
                let mut x: Vec<C64<f64>> = out[..len]
                    .iter()
                    .map(|z| C64::new(f64::from(z.re), f64::from(z.im)))
                    .collect();
                FftPlanner::new().plan_fft_forward(len).process(&mut x);
                let hz_per_bin = rate / len as f64;
                let band: f64 = x
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| {
                        let f = if k < len / 2 {
                            k as f64
                        } else {
                            k as f64 - len as f64
                        };
                        (f * hz_per_bin).abs() <= REFERENCE_BANDWIDTH_HZ / 2.0
                    })
                    .map(|(_, v)| v.norm_sqr())
                    .sum::<f64>()
                    / (len as f64).powi(2);
                let measured = 10.0 * (p.amplitude.powi(2) / band).log10();
                println!("{rate} Hz, SNR {snr_db} dB requested: {measured:.2} dB measured");
                assert!(
                    (measured - snr_db).abs() < 0.2,
                    "{rate} Hz: SNR {snr_db} dB asked, {measured:.2} dB in the band"
                );
            }
        }
    }

    #[test]
    fn the_noise_floor_holds_while_the_carrier_follows_the_snr() {
        let p = IqParams::default();
        let mut m = IqModulator::new(p, 3).unwrap();
        let f = frame(1);
        let mut weak = Vec::new();
        m.push_frame_at_noise_floor(Some(&f), 10.0, 0.1, &mut weak)
            .unwrap();
        let mut silent = Vec::new();
        m.push_frame_at_noise_floor(None, f64::NEG_INFINITY, 0.1, &mut silent)
            .unwrap();
        let power =
            |s: &[Iq]| s.iter().map(|z| f64::from(z.norm_sqr())).sum::<f64>() / s.len() as f64;
        let noise = power(&silent);
        assert!((noise / 0.02 - 1.0).abs() < 0.02, "noise power {noise}");
        // Carrier power: 10 dB over the noise in 10 kHz of 48 kHz.
        let carrier = power(&weak) - noise;
        let want = 0.02 * REFERENCE_BANDWIDTH_HZ / 48_000.0 * 10.0;
        assert!((carrier / want - 1.0).abs() < 0.05, "{carrier} vs {want}");
        let mut strong = Vec::new();
        m.push_frame_at_noise_floor(Some(&f), 60.0, 0.1, &mut strong)
            .unwrap();
        assert!(
            (power(&strong) - 0.25).abs() < 0.01,
            "capped at the amplitude"
        );
        assert!(
            m.push_frame_at_noise_floor(None, 0.0, -1.0, &mut strong)
                .is_err()
        );
    }

    #[test]
    fn frames_demodulate_at_an_offset_and_a_high_rate_where_they_were_sent() {
        for (rate, offset) in [(48_000.0, 0.0), (48_000.0, -9_000.0), (1.2e6, 250_000.0)] {
            let p = IqParams {
                sample_rate_hz: rate,
                offset_hz: offset,
                ..IqParams::default()
            };
            let mut m = IqModulator::new(p, 11).unwrap();
            let mut out = Vec::new();
            let sent: Vec<Vec<u8>> = (0..4).map(frame).collect();
            for f in &sent {
                m.push_frame(Some(f), 20.0, &mut out);
            }
            let got = demodulate_iq(&out, &p);
            assert_eq!(got.len(), 4, "{rate} Hz at {offset} Hz");
            for (k, (g, s)) in got.iter().zip(&sent).enumerate() {
                assert_eq!(&g.bytes, s, "{rate} Hz at {offset} Hz, frame {k}");
                assert!(!g.inverted, "a 1 is the upper tone");
                // The header's first bit centre: the period start, the preamble, half a bit.
                let want = (k as f64 + (320.5 / 4800.0)) * rate;
                let off_bits = (g.start_sample - want) / (rate / 4800.0);
                assert!(
                    off_bits.abs() < 0.1,
                    "{rate} Hz frame {k}: {off_bits} bits off"
                );
            }
        }
    }

    #[test]
    fn a_signal_outside_the_sampled_band_is_named() {
        let p = IqParams {
            offset_hz: 22_000.0,
            ..IqParams::default()
        };
        let e = IqModulator::new(p, 0).unwrap_err();
        assert!(e.to_string().starts_with("iq.offset_hz = 22000"), "{e}");
        let p = IqParams {
            frame_period_s: 0.5,
            ..IqParams::default()
        };
        assert!(matches!(
            IqDemodulator::new(p).unwrap_err(),
            IqError::BurstTooLong { .. }
        ));
    }
}
