//! `sondetwin frames`: a simulated flight's RS41 frames to a file, as hex, bits, audio or IQ.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use super::{FrameFormat, IqSampleTypeArg};
use crate::config;
use crate::downlink::formats::{BitEncoding, frame_second_bits, rawhex_line, xorhex_line};
use crate::downlink::fsk::{FskModulator, FskParams, write_wav};
use crate::downlink::iq::{IqModulator, IqParams, IqSampleType, REFERENCE_BANDWIDTH_HZ};
use crate::link::{Reception, StationTally};
use crate::twin::Output;

/// `--bit-encoding` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BitEncodingArg {
    /// 0x00 and 0x01.
    Bytes,
    /// ASCII `0` and `1`.
    Ascii,
}

/// Arguments of `sondetwin frames`.
#[derive(Debug, Args)]
pub struct FramesArgs {
    /// Launch config, e.g. launch-config/default.yaml.
    pub config: PathBuf,
    /// Output form: `rawhex` (descrambled hex lines), `xorhex` (on-air hex lines), `bits`
    /// (on-air bits, one per byte, 4800 per frame: 320 alternating preamble bits, the frame,
    /// alternating idle bits up to the next second), `wav` (48 kHz discriminator audio), `iq`
    /// (raw interleaved complex baseband as an SDR delivers it, one second of air time per
    /// frame; see `--iq-sample-type`, `--sample-rate`, `--centre-frequency`, `--snr`).
    #[arg(long, value_enum)]
    pub format: FrameFormat,
    /// How `bits` writes each bit: `bytes` (0x00/0x01) or `ascii` (`0`/`1`).
    #[arg(long, value_enum, default_value = "bytes", value_name = "bytes|ascii")]
    pub bit_encoding: BitEncodingArg,
    /// The file to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Seconds of simulated flight (one frame per second; default: the config's
    /// node.duration_s, else 60).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// White noise added to the audio, as rms relative to full scale (wav only; default 0).
    #[arg(long, value_name = "RMS", default_value_t = 0.0)]
    pub noise: f64,
    /// The ground station (a `link.stations` name) whose reception the file holds: frames
    /// below its horizon or too weak to decode are left out, weak ones keep the byte errors
    /// the receiver made (default: the first station; none configured: every frame clean).
    /// With `--format iq` every frame second is written: at the station's SNR for that frame
    /// (the noise makes the errors), noise only while the sonde is below its horizon.
    #[arg(long, value_name = "NAME")]
    pub station: Option<String>,
    /// IQ: how samples are written: `u8` (unsigned bytes, I then Q, zero at 127.5, as
    /// `rtl_sdr` writes) or `s16` (signed 16-bit little-endian, I then Q).
    #[arg(long, value_enum, default_value = "u8", value_name = "u8|s16")]
    pub iq_sample_type: IqSampleTypeArg,
    /// IQ: sample rate, Hz (default 48000; e.g. 2400000 as an RTL-SDR runs).
    #[arg(long, value_name = "HZ")]
    pub sample_rate: Option<f64>,
    /// IQ: the frequency the receiver is tuned to, MHz; the sonde sits at its
    /// downlink.tx_frequency_mhz minus this, and must lie inside ±sample-rate/2 (default: the
    /// sonde's frequency, at 0 Hz).
    #[arg(long, value_name = "MHZ")]
    pub centre_frequency: Option<f64>,
    /// IQ without link.stations: the SNR of every frame in 10 kHz, dB (default: no noise).
    /// With stations the SNR comes from the station's link budget instead. The noise floor is
    /// 0.1 rms per component of full scale and the carrier follows the SNR, up to 0.5.
    #[arg(long, value_name = "DB")]
    pub snr: Option<f64>,
    /// Override a launch-config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Noise rms per component of full scale in IQ files: dithers an 8-bit weak carrier well and
/// leaves headroom for a carrier of 0.5 with the noise's peaks.
const IQ_NOISE_FLOOR_RMS: f64 = 0.1;

/// Runs `sondetwin frames`.
pub fn run(args: FramesArgs) -> anyhow::Result<ExitCode> {
    let loaded = config::load(&args.config, &args.set)?;
    let duration = args
        .duration
        .or(loaded.config.node.duration_s)
        .unwrap_or(60.0);
    anyhow::ensure!(
        duration.is_finite() && duration > 0.0,
        "--duration {duration}: must be > 0 s"
    );
    anyhow::ensure!(
        (0.0..=1.0).contains(&args.noise),
        "--noise {}: must be within 0..=1 of full scale",
        args.noise
    );
    let iq_only = [
        ("--sample-rate", args.sample_rate.is_some()),
        ("--centre-frequency", args.centre_frequency.is_some()),
        ("--snr", args.snr.is_some()),
    ];
    if args.format != FrameFormat::Iq
        && let Some((flag, _)) = iq_only.iter().find(|(_, given)| *given)
    {
        anyhow::bail!("{flag}: only for --format iq");
    }
    anyhow::ensure!(
        args.format != FrameFormat::Iq || args.noise == 0.0,
        "--noise {}: wav only; IQ takes its noise from --snr DB or the station's link budget",
        args.noise
    );
    if let Some(snr) = args.snr {
        anyhow::ensure!(!snr.is_nan(), "--snr {snr}: expected a number of dB");
    }
    let mut twin = super::simulate::build_twin(&loaded, super::simulate::now_unix_s())?;
    // The twin computes each station's reception; `frames` keeps the chosen one's.
    let stations = &loaded.config.link.stations;
    let names: Vec<&str> = stations.iter().map(|s| s.name.as_str()).collect();
    let station = match (names.is_empty(), &args.station) {
        (true, Some(name)) => anyhow::bail!("--station {name}: the config has no link.stations"),
        (true, None) => None,
        (false, name) => Some(match name {
            Some(n) => names.iter().position(|s| s == n).with_context(|| {
                format!("--station {n}: not in link.stations ({})", names.join(", "))
            })?,
            None => 0,
        }),
    };
    if let (false, Some(_)) = (names.is_empty(), args.snr) {
        anyhow::bail!(
            "--snr: the SNR comes from link.stations ({}) here; leave --snr out, or fly without stations",
            names.join(", ")
        );
    }
    let mut tallies = vec![StationTally::default(); names.len()];
    // A station's SNR is in its own bandwidth; the IQ's noise is set in the reference one.
    let bandwidths: Vec<f64> = stations.iter().map(|s| s.bandwidth_hz).collect();
    let mut frames = Vec::new();
    // What the IQ carries: every frame's clean on-air bytes, with its SNR in the reference
    // bandwidth (−∞: not heard); the noise, not the link's byte errors, corrupts it.
    let mut air: Vec<(Vec<u8>, f64)> = Vec::new();
    // What the audio carries: each frame period's on-air bytes as the station received them
    // (with the link's byte errors; undecodable ones too, as a receiver passes them on), or
    // nothing below its horizon.
    let mut heard_air: Vec<Option<Vec<u8>>> = Vec::new();
    let fixed_snr = args.snr.unwrap_or(f64::INFINITY);
    super::simulate::fly(
        &mut twin,
        Some(duration),
        true,
        &mut Vec::new().into_iter().peekable(),
        |o| {
            let Output::Frame(f) = o else {
                return Ok(());
            };
            let Some(i) = station else {
                frames.push(f.frame.bytes.clone());
                air.push((f.frame.on_air(), fixed_snr));
                heard_air.push(Some(f.frame.on_air()));
                return Ok(());
            };
            for (got, tally) in f.link.iter().zip(&mut tallies) {
                tally.count(f.t_s, got.outcome());
            }
            let got = &f.link[i];
            let snr = match got.reception {
                Reception::NotInView => f64::NEG_INFINITY,
                Reception::Heard { .. } => {
                    got.budget.snr_db + 10.0 * (bandwidths[i] / REFERENCE_BANDWIDTH_HZ).log10()
                }
            };
            air.push((f.frame.on_air(), snr));
            heard_air.push(match &got.reception {
                Reception::Heard { on_air, .. } => Some(on_air.clone()),
                Reception::NotInView => None,
            });
            if let (Reception::Heard { on_air, .. }, true) = (&got.reception, got.decoded) {
                let mut bytes = on_air.clone();
                crate::downlink::scramble::xor_mask(&mut bytes);
                frames.push(bytes);
            }
            Ok(())
        },
    )?;
    for (name, t) in names.iter().zip(&tallies) {
        eprintln!("{}", t.describe(name));
    }
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut w = std::io::BufWriter::new(file);
    match args.format {
        FrameFormat::Rawhex => frames
            .iter()
            .try_for_each(|f| writeln!(w, "{}", rawhex_line(f)))?,
        FrameFormat::Xorhex => frames
            .iter()
            .try_for_each(|f| writeln!(w, "{}", xorhex_line(f)))?,
        FrameFormat::Bits => {
            let encoding = match args.bit_encoding {
                BitEncodingArg::Bytes => BitEncoding::Bytes,
                BitEncodingArg::Ascii => BitEncoding::Ascii,
            };
            frames
                .iter()
                .try_for_each(|f| w.write_all(&frame_second_bits(f, encoding)))?
        }
        FrameFormat::Wav => {
            let params = FskParams {
                noise_rms: args.noise,
                ..FskParams::default()
            };
            // One frame period per frame of the flight: a frame the station did not hear is
            // a period of noise, so the audio keeps the flight's clock.
            let mut m = FskModulator::new(params, loaded.config.seed)?;
            let mut samples = Vec::new();
            for heard in &heard_air {
                samples.extend(match heard {
                    Some(on_air) => m.modulate_frame(on_air)?,
                    None => m.silent_period(),
                });
            }
            write_wav(&samples, params.sample_rate_hz, &mut w)?;
            w.flush()?;
            eprintln!(
                "wrote {} s of audio ({} frames on the air) to {}",
                heard_air.len(),
                heard_air.iter().filter(|h| h.is_some()).count(),
                args.out.display()
            );
            return Ok(ExitCode::SUCCESS);
        }
        FrameFormat::Iq => {
            let tx_mhz = loaded.config.downlink.tx_frequency_mhz;
            let centre_mhz = args.centre_frequency.unwrap_or(tx_mhz);
            let params = IqParams {
                sample_rate_hz: args.sample_rate.unwrap_or(48_000.0),
                offset_hz: (tx_mhz - centre_mhz) * 1e6,
                ..IqParams::default()
            };
            let mut m = IqModulator::new(params, loaded.config.seed).with_context(|| {
                format!(
                    "--sample-rate {} --centre-frequency {centre_mhz} (sonde at {tx_mhz} MHz)",
                    params.sample_rate_hz
                )
            })?;
            let sample_type = IqSampleType::from(args.iq_sample_type);
            let (mut samples, mut bytes) = (Vec::new(), Vec::new());
            for (on_air, snr) in &air {
                samples.clear();
                m.push_frame_at_noise_floor(Some(on_air), *snr, IQ_NOISE_FLOOR_RMS, &mut samples)?;
                bytes.clear();
                sample_type.encode(&samples, &mut bytes);
                w.write_all(&bytes)?;
            }
            w.flush()?;
            let heard = air.iter().filter(|(_, s)| *s > f64::NEG_INFINITY).count();
            eprintln!(
                "wrote {} s of IQ ({} frames heard) at {} Hz, the sonde at {:+} Hz, to {}",
                air.len(),
                heard,
                params.sample_rate_hz,
                params.offset_hz,
                args.out.display()
            );
            return Ok(ExitCode::SUCCESS);
        }
    }
    w.flush()?;
    eprintln!("wrote {} frames to {}", frames.len(), args.out.display());
    Ok(ExitCode::SUCCESS)
}
