//! 4800-baud 2-FSK audio of RS41 frames as an FM receiver's discriminator outputs it, and the
//! demodulator that turns such audio back into on-air frame bytes.
//!
//! # Signal
//! A discriminator outputs a level proportional to the instantaneous frequency offset, so the
//! baseband audio of 2-FSK is a two-level (NRZ) signal: +A for the upper tone, −A for the
//! lower, shaped by the transmitter's Gaussian filter (GFSK, BT ≈ 0.5). Bits go least
//! significant first within each byte. A bit `1` is the upper tone (+A): that is what the
//! public RS41 decoders expect (rs1729/RS `rs41mod` builds its header matched filter with +1
//! for a `1` bit from a discriminator whose output is positive for positive frequency offset);
//! they correlate with both signs and accept the inverted signal that some receivers and sound
//! cards produce, and so does [`demodulate`].
//!
//! Each frame period (1 s) carries one burst: an alternating-bit preamble (320 bits by default),
//! then the on-air (scrambled) frame, whose first 8 bytes are the header
//! `10 B6 CA 11 22 96 12 F8`; the rest of the period is an unmodulated carrier (level 0).
//!
//! # Demodulator
//! DC removal (centred moving average over 512 bits), an integrate-over-one-bit matched filter,
//! header search by soft correlation with the 64 header bits at every sample (either sign),
//! sub-sample peak refinement, then bit decisions at the bit centres with a Gardner timing loop
//! so that frames survive a transmitter clock off by a few hundred ppm. The frame length, 320
//! or 518 bytes, follows from the frame-type byte 0x38 (0x0F standard, 0xF0 extended).
//!
//! WAV: [`write_wav`] and [`read_wav`] take a writer or reader (16-bit mono PCM out; 8–32-bit
//! integer or 32-bit float, first channel, in); opening files is the caller's business.

use std::f64::consts::PI;
use std::io::{Read, Seek, Write};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

/// The RS41 header as it goes on air (scrambled).
pub const ONAIR_HEADER: [u8; 8] = [0x10, 0xB6, 0xCA, 0x11, 0x22, 0x96, 0x12, 0xF8];
/// Length of a standard frame, bytes.
pub const STANDARD_FRAME_LEN: usize = 320;
/// Length of an extended frame, bytes.
pub const EXTENDED_FRAME_LEN: usize = 518;
/// Offset of the frame-type byte.
const FRAME_TYPE_OFFSET: usize = 0x38;
/// Scrambler mask byte at offset 0x38 (the mask repeats every 64 bytes: 0x38 mod 64 = 56).
const FRAME_TYPE_MASK: u8 = 0x78;
/// Descrambled frame-type byte of an extended frame.
const FRAME_TYPE_EXTENDED: u8 = 0xF0;

/// Parameters of the audio signal. Keys of the launch config's `downlink.audio` block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FskParams {
    /// Audio sample rate, Hz (default: `48000`).
    pub sample_rate_hz: u32,
    /// Symbol rate, bit/s (default: `4800.0`).
    pub baud: f64,
    /// Bandwidth-time product of the Gaussian filter (default: `0.5`).
    pub bt: f64,
    /// Level of a tone as a fraction of full scale (default: `0.5`, leaving room for noise).
    pub amplitude: f64,
    /// Alternating bits before each frame (default: `320`; 0 for none).
    pub preamble_bits: usize,
    /// Time from one burst's start to the next, s (default: `1.0`, one frame per second).
    pub frame_period_s: f64,
    /// Rms of added white Gaussian noise as a fraction of full scale (default: `0.0`, none).
    /// The per-sample SNR is 20·log10(amplitude/noise_rms) dB; Eb/N0 is 5× that ratio squared
    /// at 10 samples per bit.
    pub noise_rms: f64,
}

impl Default for FskParams {
    fn default() -> Self {
        Self {
            sample_rate_hz: 48_000,
            baud: 4800.0,
            bt: 0.5,
            amplitude: 0.5,
            preamble_bits: 320,
            frame_period_s: 1.0,
            noise_rms: 0.0,
        }
    }
}

/// Why audio could not be made or read.
#[derive(Debug, thiserror::Error)]
pub enum FskError {
    /// A parameter is outside its valid range.
    #[error("audio.{key} = {value}: {requirement}")]
    Invalid {
        /// The parameter's key.
        key: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A burst does not fit into the frame period.
    #[error(
        "a burst of {burst_bits} bits ({frame_len} frame bytes + preamble) does not fit into the frame period of {period_bits:.0} bits"
    )]
    BurstTooLong {
        /// Frame length, bytes.
        frame_len: usize,
        /// Preamble plus frame bits.
        burst_bits: usize,
        /// Bits that fit in one period.
        period_bits: f64,
    },
    /// WAV encoding or decoding failed.
    #[error("WAV: {0}")]
    Wav(#[from] hound::Error),
    /// The WAV has a sample format this reader does not take.
    #[error("WAV: unsupported format: {bits} bits, {format:?}")]
    UnsupportedWav {
        /// Bits per sample.
        bits: u16,
        /// Integer or float.
        format: hound::SampleFormat,
    },
}

impl FskParams {
    /// Checks every parameter, naming the first one out of range.
    pub fn validate(&self) -> Result<(), FskError> {
        let check = |key, value: f64, ok: bool, requirement| {
            if ok {
                Ok(())
            } else {
                Err(FskError::Invalid {
                    key,
                    value,
                    requirement,
                })
            }
        };
        check(
            "baud",
            self.baud,
            self.baud.is_finite() && self.baud > 0.0,
            "must be > 0",
        )?;
        check(
            "sample_rate_hz",
            self.sample_rate_hz as f64,
            self.sample_rate_hz as f64 >= 4.0 * self.baud,
            "must be at least 4 samples per bit",
        )?;
        check(
            "bt",
            self.bt,
            self.bt.is_finite() && self.bt > 0.0,
            "must be > 0",
        )?;
        check(
            "amplitude",
            self.amplitude,
            self.amplitude > 0.0 && self.amplitude <= 1.0,
            "must be in (0, 1]",
        )?;
        check(
            "frame_period_s",
            self.frame_period_s,
            self.frame_period_s.is_finite() && self.frame_period_s > 0.0,
            "must be > 0",
        )?;
        check(
            "noise_rms",
            self.noise_rms,
            self.noise_rms.is_finite() && self.noise_rms >= 0.0,
            "must be finite and ≥ 0",
        )
    }

    fn samples_per_bit(&self) -> f64 {
        self.sample_rate_hz as f64 / self.baud
    }
}

/// The bits of `bytes` in transmission order (least significant bit of each byte first).
pub fn bits_lsb_first(bytes: &[u8]) -> impl Iterator<Item = bool> + '_ {
    bytes
        .iter()
        .flat_map(|&b| (0..8).map(move |i| (b >> i) & 1 == 1))
}

/// Turns frames into audio, one burst per frame period; owns the seeded noise generator.
#[derive(Debug, Clone)]
pub struct FskModulator {
    params: FskParams,
    taps: Vec<f64>,
    rng: ChaCha8Rng,
    /// Samples emitted so far, so fractional period lengths do not drift.
    emitted: u64,
    periods: u64,
}

impl FskModulator {
    /// A modulator; `seed` seeds the noise (unused when `noise_rms` is 0).
    pub fn new(params: FskParams, seed: u64) -> Result<Self, FskError> {
        params.validate()?;
        // Gaussian impulse response of bandwidth B = BT/T: σ = √(ln 2)/(2πB), in samples.
        let sigma = (2f64.ln()).sqrt() / (2.0 * PI * params.bt) * params.samples_per_bit();
        let half = (4.0 * sigma).ceil() as i64;
        let mut taps: Vec<f64> = (-half..=half)
            .map(|i| (-(i as f64).powi(2) / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f64 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= sum);
        Ok(Self {
            params,
            taps,
            rng: ChaCha8Rng::seed_from_u64(seed),
            emitted: 0,
            periods: 0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &FskParams {
        &self.params
    }

    /// Audio of one frame period carrying `frame` (on-air bytes, header included).
    pub fn modulate_frame(&mut self, frame: &[u8]) -> Result<Vec<i16>, FskError> {
        let p = self.params;
        let sps = p.samples_per_bit();
        let burst_bits = p.preamble_bits + 8 * frame.len();
        let period_bits = p.frame_period_s * p.baud;
        let tail = self.taps.len() as f64 / sps + 1.0;
        if burst_bits as f64 + tail > period_bits {
            return Err(FskError::BurstTooLong {
                frame_len: frame.len(),
                burst_bits,
                period_bits,
            });
        }
        self.periods += 1;
        let end = (self.periods as f64 * p.frame_period_s * p.sample_rate_hz as f64).round() as u64;
        let n = (end - self.emitted) as usize;
        self.emitted = end;
        // NRZ levels: preamble 1, 0, 1, 0, … then the frame; 0 (carrier) afterwards.
        let levels: Vec<f64> = (0..p.preamble_bits)
            .map(|i| i % 2 == 0)
            .chain(bits_lsb_first(frame))
            .map(|b| if b { 1.0 } else { -1.0 })
            .collect();
        // One level per sample, padded by the filter's half-length on both sides.
        let half = self.taps.len() / 2;
        let mut nrz = vec![0.0; n + 2 * half];
        for (k, slot) in nrz[half..].iter_mut().take(n).enumerate() {
            let bit = (k as f64 / sps).floor() as usize;
            *slot = levels.get(bit).copied().unwrap_or(0.0);
        }
        let scale = p.amplitude * f64::from(i16::MAX);
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            // Symmetric taps: correlation and convolution coincide.
            let shaped: f64 = self.taps.iter().zip(&nrz[k..]).map(|(t, x)| t * x).sum();
            let mut s = shaped * scale;
            if p.noise_rms > 0.0 {
                s += gaussian(&mut self.rng) * p.noise_rms * f64::from(i16::MAX);
            }
            out.push(s.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16);
        }
        Ok(out)
    }
}

impl FskModulator {
    /// Audio of one frame period without the sonde (a frame the receiver did not hear): the
    /// noise alone (silence when `noise_rms` is 0). Keeps the frame clock, so the next burst
    /// starts at its own period.
    pub fn silent_period(&mut self) -> Vec<i16> {
        let p = self.params;
        self.periods += 1;
        let end = (self.periods as f64 * p.frame_period_s * p.sample_rate_hz as f64).round() as u64;
        let n = (end - self.emitted) as usize;
        self.emitted = end;
        (0..n)
            .map(|_| {
                let s = if p.noise_rms > 0.0 {
                    gaussian(&mut self.rng) * p.noise_rms * f64::from(i16::MAX)
                } else {
                    0.0
                };
                s.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
            })
            .collect()
    }
}

/// Audio of `frames`, one per frame period, with noise seeded by `seed`.
pub fn modulate<F: AsRef<[u8]>>(
    frames: &[F],
    params: &FskParams,
    seed: u64,
) -> Result<Vec<i16>, FskError> {
    let mut m = FskModulator::new(*params, seed)?;
    let mut out = Vec::new();
    for f in frames {
        out.extend(m.modulate_frame(f.as_ref())?);
    }
    Ok(out)
}

/// A standard normal deviate (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// A frame found in audio.
#[derive(Debug, Clone, PartialEq)]
pub struct DemodFrame {
    /// The on-air (scrambled) bytes, header included: 320 or 518 of them.
    pub bytes: Vec<u8>,
    /// Position of the centre of the header's first bit, in samples from the start.
    pub start_sample: f64,
    /// Whether the audio was inverted (bit `1` = lower level).
    pub inverted: bool,
    /// Hard-decision bit errors in the 64 header bits.
    pub header_bit_errors: u32,
    /// Normalised soft correlation with the header, 0..1.
    pub correlation: f64,
}

/// Minimum normalised header correlation for a candidate (noise inflates the normaliser, so
/// this is loose; the hard check below is what rejects false alarms: a random window passes it
/// with probability ~3e-10).
const DETECT_THRESHOLD: f64 = 0.5;
/// Most header bits that may be wrong in a detection.
const MAX_HEADER_BIT_ERRORS: usize = 8;
/// Gardner loop gain: fraction of the timing error corrected per transition.
const TIMING_GAIN: f64 = 0.05;

/// Finds and slices every RS41 frame in `samples` (discriminator audio at `sample_rate_hz`,
/// 4800 bit/s).
pub fn demodulate(samples: &[i16], sample_rate_hz: u32) -> Vec<DemodFrame> {
    demodulate_at(samples, sample_rate_hz, 4800.0)
}

/// As [`demodulate`], for a given symbol rate.
pub fn demodulate_at(samples: &[i16], sample_rate_hz: u32, baud: f64) -> Vec<DemodFrame> {
    let sps = sample_rate_hz as f64 / baud;
    if samples.is_empty() || sps < 2.0 {
        return Vec::new();
    }
    let filtered = MatchedFilter::new(samples, sps);
    let header: Vec<f64> = bits_lsb_first(&ONAIR_HEADER)
        .map(|b| if b { 1.0 } else { -1.0 })
        .collect();
    let span = 63.0 * sps;
    let last = filtered.len() as f64 - sps;
    let mut frames = Vec::new();
    // Coarse search on the integer grid, every other sample (the correlation peak is several
    // samples wide at 10 samples per bit), with precomputed bit integrals; candidates are then
    // refined with interpolated ones.
    let grid: Vec<f64> = (0..filtered.len()).map(|k| filtered.at(k as f64)).collect();
    let offsets: Vec<usize> = (0..header.len())
        .map(|k| (k as f64 * sps).round() as usize)
        .collect();
    let coarse = |n: usize| -> f64 {
        let c: f64 = header
            .iter()
            .zip(&offsets)
            .map(|(h, &o)| h * grid[n + o])
            .sum();
        let norm = filtered.magnitude_integral(n as f64 - 0.5 * sps, n as f64 + span + 0.5 * sps);
        if norm > 0.0 { c / norm } else { 0.0 }
    };
    let mut n = 0.0f64;
    while n + span < last {
        if coarse(n as usize).abs() < DETECT_THRESHOLD {
            n += 2.0;
            continue;
        }
        let hit = n;
        n = (n - 2.0).max(0.0);
        let c = filtered.correlate(&header, n, sps).0;
        // Best alignment in the next bit, then a parabola through the peak and its neighbours.
        let mut best = (n, c.abs());
        let mut m = n;
        while m <= n + 2.0 * sps && m + span < last {
            let cm = filtered.correlate(&header, m, sps).0.abs();
            if cm > best.1 {
                best = (m, cm);
            }
            m += 1.0;
        }
        let (t_peak, _) = best;
        let cl = filtered.correlate(&header, t_peak - 1.0, sps).0.abs();
        let cr = filtered.correlate(&header, t_peak + 1.0, sps).0.abs();
        let denom = cl - 2.0 * best.1 + cr;
        let t0 = if denom < 0.0 {
            t_peak + 0.5 * (cl - cr) / denom
        } else {
            t_peak
        };
        let (c0, norm0) = filtered.correlate(&header, t0, sps);
        let inverted = c0 < 0.0;
        // A soft match must also be a hard one: this rejects windows where the signal is weak
        // and nearly constant, whose ratio c/norm means little.
        let sign = if inverted { -1.0 } else { 1.0 };
        let hard_errors = header
            .iter()
            .enumerate()
            .filter(|&(k, h)| sign * h * filtered.at(t0 + k as f64 * sps) <= 0.0)
            .count();
        if hard_errors > MAX_HEADER_BIT_ERRORS {
            n = hit + 2.0;
            continue;
        }
        match slice_frame(&filtered, t0, sps, inverted, c0.abs() / 64.0) {
            Some((bytes, t_end)) => {
                let header_bit_errors = bits_lsb_first(&bytes[..8])
                    .zip(bits_lsb_first(&ONAIR_HEADER))
                    .filter(|(a, b)| a != b)
                    .count() as u32;
                frames.push(DemodFrame {
                    bytes,
                    start_sample: t0,
                    inverted,
                    header_bit_errors,
                    correlation: (c0 / norm0).abs(),
                });
                n = t_end + sps;
            }
            None => break, // the audio ends inside the frame
        }
    }
    frames
}

/// Decides the bits of one frame from the header's first bit centre `t0`, tracking the clock.
fn slice_frame(
    f: &MatchedFilter,
    t0: f64,
    sps: f64,
    inverted: bool,
    amplitude: f64,
) -> Option<(Vec<u8>, f64)> {
    let sign = if inverted { -1.0 } else { 1.0 };
    let mut bytes = Vec::with_capacity(EXTENDED_FRAME_LEN);
    let mut len = EXTENDED_FRAME_LEN;
    let mut t = t0;
    let mut prev: Option<f64> = None;
    let a2 = (amplitude * amplitude).max(f64::MIN_POSITIVE);
    while bytes.len() < len {
        let mut byte = 0u8;
        for i in 0..8 {
            if t + sps >= f.len() as f64 {
                return None;
            }
            let z = f.at(t) * sign;
            if z > 0.0 {
                byte |= 1 << i;
            }
            let mut step = sps;
            if let Some(zp) = prev {
                let mid = f.at(t - 0.5 * sps) * sign;
                // Gardner: e > 0 when sampling late. e ≈ 4A²δ/sps near a transition.
                let e = (z - zp) * mid / a2;
                step -= (TIMING_GAIN * 0.25 * sps * e).clamp(-0.1 * sps, 0.1 * sps);
            }
            prev = Some(z);
            t += step;
        }
        bytes.push(byte);
        if bytes.len() == FRAME_TYPE_OFFSET + 1 {
            let kind = byte ^ FRAME_TYPE_MASK;
            // Nearer (in bits) to 0xF0 than to 0x0F: extended.
            len = if (kind ^ FRAME_TYPE_EXTENDED).count_ones() < 4 {
                EXTENDED_FRAME_LEN
            } else {
                STANDARD_FRAME_LEN
            };
        }
    }
    Some((bytes, t - sps))
}

/// Length of the centred moving average that removes the discriminator's DC (the carrier's
/// offset from the tuned frequency), in bits. Scrambled frames still hold stretches of tens
/// of bits that are mostly one tone (one frame of a 10 min default flight has 70 bits at 80 %
/// ones); over 64 bits such a stretch pulled the average 0.6 of the way to that tone, and the
/// matched filter then read bits of that tone next to the other one, which the transmitter's
/// Gaussian filter rounds, as the other one, at any SNR. Over 512 bits (0.11 s) the pull is
/// about a seventh of that, while the offset, which drifts over seconds, is still followed.
const DC_WINDOW_BITS: f64 = 512.0;

/// The integrate-over-one-bit matched filter of DC-free audio, evaluated at any real time.
struct MatchedFilter {
    /// Prefix sums of the DC-removed signal: `prefix[k]` = Σ x[0..k].
    prefix: Vec<f64>,
    /// Prefix sums of its magnitude, to normalise correlations whatever the alignment.
    abs_prefix: Vec<f64>,
    sps: f64,
}

impl MatchedFilter {
    fn new(samples: &[i16], sps: f64) -> Self {
        let n = samples.len();
        let mut raw = vec![0.0; n + 1];
        for (k, &s) in samples.iter().enumerate() {
            raw[k + 1] = raw[k] + f64::from(s);
        }
        let w = ((DC_WINDOW_BITS * sps) as usize).max(1);
        let mut prefix = vec![0.0; n + 1];
        let mut abs_prefix = vec![0.0; n + 1];
        for k in 0..n {
            let lo = k.saturating_sub(w / 2);
            let hi = (k + w / 2 + 1).min(n);
            let mean = (raw[hi] - raw[lo]) / (hi - lo) as f64;
            let x = f64::from(samples[k]) - mean;
            prefix[k + 1] = prefix[k] + x;
            abs_prefix[k + 1] = abs_prefix[k] + x.abs();
        }
        Self {
            prefix,
            abs_prefix,
            sps,
        }
    }

    fn len(&self) -> usize {
        self.prefix.len() - 1
    }

    /// The prefix sum at real index `x`, linearly interpolated; sample k covers [k, k+1).
    fn cumulative(prefix: &[f64], x: f64) -> f64 {
        let len = prefix.len() - 1;
        let x = x.clamp(0.0, len as f64);
        // x ≥ 0, so truncation is the floor: without SSE4.1 in the baseline target `floor` is
        // a library call, and this runs several times per sample (a third of an IQ decode).
        let i = (x as usize).min(len - 1);
        let frac = x - i as f64;
        prefix[i] + frac * (prefix[i + 1] - prefix[i])
    }

    /// Integral of the signal over one bit centred on sample position `t`. A bit that starts
    /// at sample s and lasts sps samples is centred at s + sps/2.
    fn at(&self, t: f64) -> f64 {
        let h = 0.5 * self.sps;
        Self::cumulative(&self.prefix, t + h) - Self::cumulative(&self.prefix, t - h)
    }

    /// Integral of the signal's magnitude over [a, b].
    fn magnitude_integral(&self, a: f64, b: f64) -> f64 {
        Self::cumulative(&self.abs_prefix, b) - Self::cumulative(&self.abs_prefix, a)
    }

    /// Soft correlation of the bits centred at t, t + sps, … with `template` (±1), and the
    /// integral of the signal's magnitude over those bits: |c| ≤ norm, with near equality only
    /// for a match at the right alignment (a sum of |z| would be fooled by a misaligned window,
    /// where every z is near zero).
    fn correlate(&self, template: &[f64], t: f64, sps: f64) -> (f64, f64) {
        let mut c = 0.0;
        for (k, h) in template.iter().enumerate() {
            c += h * self.at(t + k as f64 * sps);
        }
        let h = 0.5 * sps;
        let end = t + (template.len() - 1) as f64 * sps;
        let norm =
            Self::cumulative(&self.abs_prefix, end + h) - Self::cumulative(&self.abs_prefix, t - h);
        (c, norm)
    }
}

/// Writes 16-bit mono PCM WAV to `writer`.
pub fn write_wav<W: Write + Seek>(
    samples: &[i16],
    sample_rate_hz: u32,
    writer: W,
) -> Result<(), FskError> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: sample_rate_hz,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::new(writer, spec)?;
    {
        let mut s = w.get_i16_writer(samples.len() as u32);
        for &x in samples {
            s.write_sample(x);
        }
        s.flush()?;
    }
    w.finalize()?;
    Ok(())
}

/// The bytes of a 16-bit mono PCM WAV file holding `samples`.
pub fn wav_bytes(samples: &[i16], sample_rate_hz: u32) -> Result<Vec<u8>, FskError> {
    let mut cursor = std::io::Cursor::new(Vec::new());
    write_wav(samples, sample_rate_hz, &mut cursor)?;
    Ok(cursor.into_inner())
}

/// Reads a WAV file's first channel as 16-bit samples (other integer widths are rescaled,
/// 32-bit float is scaled from ±1), with its sample rate.
pub fn read_wav<R: Read>(reader: R) -> Result<(Vec<i16>, u32), FskError> {
    let (samples, rate, cut) = read_wav_partial(reader)?;
    match cut {
        Some(e) => Err(FskError::Wav(e)),
        None => Ok((samples, rate)),
    }
}

/// As [`read_wav`], but a file cut short (or damaged) after its header yields the samples
/// before the damage, with the error that stopped the reading.
pub fn read_wav_partial<R: Read>(
    reader: R,
) -> Result<(Vec<i16>, u32, Option<hound::Error>), FskError> {
    let mut r = hound::WavReader::new(reader)?;
    let spec = r.spec();
    let channels = spec.channels.max(1) as usize;
    let mut samples = Vec::new();
    let mut cut = None;
    match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Int, bits @ 1..=32) => {
            let shift = i32::from(bits) - 16;
            for s in r.samples::<i32>().step_by(channels) {
                match s {
                    Ok(v) => {
                        let v = if shift >= 0 { v >> shift } else { v << -shift };
                        samples.push(v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16);
                    }
                    Err(e) => {
                        cut = Some(e);
                        break;
                    }
                }
            }
        }
        (hound::SampleFormat::Float, 32) => {
            for s in r.samples::<f32>().step_by(channels) {
                match s {
                    Ok(v) => samples
                        .push((f64::from(v) * 32767.0).round().clamp(-32768.0, 32767.0) as i16),
                    Err(e) => {
                        cut = Some(e);
                        break;
                    }
                }
            }
        }
        (format, bits) => return Err(FskError::UnsupportedWav { bits, format }),
    }
    Ok((samples, spec.sample_rate, cut))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_go_lsb_first() {
        let bits: Vec<bool> = bits_lsb_first(&[0x10]).collect();
        assert_eq!(
            bits,
            [false, false, false, false, true, false, false, false]
        );
    }

    #[test]
    fn a_one_bit_is_the_upper_level() {
        let p = FskParams {
            preamble_bits: 0,
            ..FskParams::default()
        };
        let mut m = FskModulator::new(p, 0).unwrap();
        let audio = m.modulate_frame(&[0xFF, 0x00]).unwrap();
        // Centres of bit 4 (a 1) and bit 12 (a 0), 10 samples per bit.
        assert!(audio[45] > 15_000, "{}", audio[45]);
        assert!(audio[125] < -15_000, "{}", audio[125]);
        assert_eq!(audio.len(), 48_000);
        assert_eq!(audio[40_000], 0);
    }

    #[test]
    fn a_burst_that_does_not_fit_is_an_error() {
        let p = FskParams {
            frame_period_s: 0.5,
            ..FskParams::default()
        };
        let e = FskModulator::new(p, 0)
            .unwrap()
            .modulate_frame(&[0u8; 518])
            .unwrap_err();
        assert!(
            matches!(e, FskError::BurstTooLong { frame_len: 518, .. }),
            "{e}"
        );
    }
}
