//! `sondetwin decode`: RS41 frames from a file → one decoder-JSON object per frame on stdout.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use super::FrameFormat;
use crate::downlink::decoder::Rs41Decoder;
use crate::downlink::formats::{InputFormat, decode_input};

/// Arguments of `sondetwin decode`.
#[derive(Debug, Args)]
pub struct DecodeArgs {
    /// What the file holds.
    #[arg(long, value_enum)]
    pub format: FrameFormat,
    /// The frequency the frames were received on, MHz: printed as `freq` until the sonde's
    /// own frequency arrives in its calibration data.
    #[arg(long, value_name = "MHZ")]
    pub freq: Option<f64>,
    /// The file (`-` for standard input).
    pub file: PathBuf,
}

impl From<FrameFormat> for InputFormat {
    fn from(f: FrameFormat) -> Self {
        match f {
            FrameFormat::Rawhex => InputFormat::Rawhex,
            FrameFormat::Xorhex => InputFormat::Xorhex,
            FrameFormat::Bits => InputFormat::Bits,
            FrameFormat::Wav => InputFormat::Wav,
        }
    }
}

/// Runs `sondetwin decode`. Frames that do not decode are reported on stderr with the reason;
/// the exit code is 1 when no frame at all decoded.
pub fn run(args: DecodeArgs) -> anyhow::Result<ExitCode> {
    let input = if args.file.as_os_str() == "-" {
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin(), &mut buf)
            .context("reading standard input")?;
        buf
    } else {
        std::fs::read(&args.file).with_context(|| format!("cannot read {}", args.file.display()))?
    };
    let mut decoder = Rs41Decoder::new();
    if let Some(mhz) = args.freq {
        anyhow::ensure!(
            (1.0..=6000.0).contains(&mhz),
            "--freq {mhz}: expected a frequency in MHz (e.g. 402.5)"
        );
        decoder = decoder.with_frequency_khz((mhz * 1000.0).round() as u32);
    }
    let outcomes = decode_input(&input, args.format.into(), &mut decoder).with_context(|| {
        format!(
            "{}: cannot read it as --format {}",
            args.file.display(),
            format!("{:?}", args.format).to_lowercase()
        )
    })?;
    let mut stdout = std::io::stdout().lock();
    let (mut printed, mut rejected, mut corrected) = (0usize, 0usize, 0usize);
    for outcome in &outcomes {
        match &outcome.result {
            Ok(frame) => {
                let fixed = frame.rs_corrected[0] + frame.rs_corrected[1];
                corrected += fixed;
                if fixed > 0 {
                    eprintln!(
                        "frame #{}: Reed-Solomon corrected {} + {} bytes",
                        outcome.index, frame.rs_corrected[0], frame.rs_corrected[1]
                    );
                }
                if !frame.crc_failed.is_empty() {
                    eprintln!(
                        "frame #{}: CRC failed in blocks {:02X?}; those blocks ignored",
                        outcome.index, frame.crc_failed
                    );
                }
                if let Some(json) = &frame.json {
                    serde_json::to_writer(&mut stdout, json)?;
                    writeln!(stdout)?;
                    printed += 1;
                }
            }
            Err(e) => {
                rejected += 1;
                eprintln!("frame #{}: rejected: {e}", outcome.index);
            }
        }
    }
    stdout.flush()?;
    eprintln!(
        "{} frames found: {printed} decoded, {rejected} rejected, {corrected} bytes corrected by Reed-Solomon",
        outcomes.len()
    );
    Ok(if printed == 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
