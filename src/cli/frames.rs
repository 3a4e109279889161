//! `sondetwin frames`: a simulated flight's RS41 frames to a file, as hex, bits or audio.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use super::FrameFormat;
use crate::config;
use crate::downlink::formats::{BitEncoding, frame_second_bits, rawhex_line, xorhex_line};
use crate::downlink::fsk::{FskParams, modulate, write_wav};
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
    /// alternating idle bits up to the next second), `wav` (48 kHz discriminator audio).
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
    /// Override a launch-config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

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
    let mut twin = super::simulate::build_twin(&loaded, super::simulate::now_unix_s())?;
    let mut frames = Vec::new();
    super::simulate::fly(
        &mut twin,
        Some(duration),
        true,
        &mut Vec::new().into_iter().peekable(),
        |o| {
            if let Output::Frame(f) = o {
                frames.push(f.frame.bytes.clone());
            }
            Ok(())
        },
    )?;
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
            let on_air: Vec<Vec<u8>> = frames
                .iter()
                .map(|f| crate::downlink::scramble::scrambled(f))
                .collect();
            let samples = modulate(&on_air, &params, loaded.config.seed)?;
            write_wav(&samples, params.sample_rate_hz, &mut w)?;
        }
    }
    w.flush()?;
    eprintln!("wrote {} frames to {}", frames.len(), args.out.display());
    Ok(ExitCode::SUCCESS)
}
