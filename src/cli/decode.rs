//! `sondetwin decode`: RS41 frames from a file → one decoder-JSON object per frame on stdout.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use super::{FrameFormat, IqSampleTypeArg};
use crate::downlink::decoder::Rs41Decoder;
use crate::downlink::formats::{DecodeOutcome, InputFormat, decode_input, decode_iq_stream};
use crate::downlink::iq::IqParams;

/// Arguments of `sondetwin decode`.
#[derive(Debug, Args)]
pub struct DecodeArgs {
    /// What the file holds.
    #[arg(long, value_enum)]
    pub format: FrameFormat,
    /// The frequency the frames were received on, MHz: printed as `freq` until the sonde's
    /// own frequency arrives in its calibration data (default: `--tx-frequency` if given).
    #[arg(long, value_name = "MHZ")]
    pub freq: Option<f64>,
    /// IQ: how samples are stored: `u8` (unsigned bytes, I then Q, zero at 127.5, as
    /// `rtl_sdr` writes) or `s16` (signed 16-bit little-endian, I then Q).
    #[arg(long, value_enum, default_value = "u8", value_name = "u8|s16")]
    pub iq_sample_type: IqSampleTypeArg,
    /// IQ: sample rate, Hz (default 48000, as `frames --format iq`).
    #[arg(long, value_name = "HZ")]
    pub sample_rate: Option<f64>,
    /// IQ: the frequency the IQ was tuned to, MHz (needs `--tx-frequency`; default: the
    /// sonde at 0 Hz, as `frames --format iq` without `--centre-frequency` writes).
    #[arg(long, value_name = "MHZ")]
    pub centre_frequency: Option<f64>,
    /// IQ: the sonde's frequency, MHz (a config's downlink.tx_frequency_mhz); the
    /// demodulator looks for it at tx − centre.
    #[arg(long, value_name = "MHZ")]
    pub tx_frequency: Option<f64>,
    /// The file (`-` for standard input).
    pub file: PathBuf,
}

/// The whole-file input form of a format (`None`: IQ, which is read as a stream).
fn input_format(f: FrameFormat) -> Option<InputFormat> {
    match f {
        FrameFormat::Rawhex => Some(InputFormat::Rawhex),
        FrameFormat::Xorhex => Some(InputFormat::Xorhex),
        FrameFormat::Bits => Some(InputFormat::Bits),
        FrameFormat::Wav => Some(InputFormat::Wav),
        FrameFormat::Iq => None,
    }
}

/// Counts of what was printed, for the closing line.
#[derive(Default)]
struct Printed {
    printed: usize,
    rejected: usize,
    corrected: usize,
    found: usize,
}

impl Printed {
    /// Prints one frame's JSON on `out`, its repairs and rejection on stderr.
    fn show(&mut self, outcome: &DecodeOutcome, out: &mut impl Write) -> std::io::Result<()> {
        self.found += 1;
        match &outcome.result {
            Ok(frame) => {
                let fixed = frame.rs_corrected[0] + frame.rs_corrected[1];
                self.corrected += fixed;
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
                    serde_json::to_writer(&mut *out, json)?;
                    writeln!(out)?;
                    self.printed += 1;
                }
            }
            Err(e) => {
                self.rejected += 1;
                eprintln!("frame #{}: rejected: {e}", outcome.index);
            }
        }
        Ok(())
    }
}

/// Runs `sondetwin decode`. Frames that do not decode are reported on stderr with the reason;
/// the exit code is 1 when no frame at all decoded.
pub fn run(args: DecodeArgs) -> anyhow::Result<ExitCode> {
    let format_name = format!("{:?}", args.format).to_lowercase();
    if args.format != FrameFormat::Iq {
        for (flag, given) in [
            ("--sample-rate", args.sample_rate.is_some()),
            ("--centre-frequency", args.centre_frequency.is_some()),
            ("--tx-frequency", args.tx_frequency.is_some()),
        ] {
            anyhow::ensure!(!given, "{flag}: only for --format iq");
        }
    }
    let check_mhz = |flag: &str, mhz: f64| {
        anyhow::ensure!(
            (1.0..=6000.0).contains(&mhz),
            "{flag} {mhz}: expected a frequency in MHz (e.g. 402.5)"
        );
        Ok(())
    };
    let mut decoder = Rs41Decoder::new();
    if let Some(mhz) = args.freq.or(args.tx_frequency) {
        check_mhz("--freq", mhz)?;
        decoder = decoder.with_frequency_khz((mhz * 1000.0).round() as u32);
    }
    let mut stdout = std::io::stdout().lock();
    let mut tally = Printed::default();
    let reading = || -> anyhow::Result<Box<dyn std::io::Read>> {
        Ok(if args.file.as_os_str() == "-" {
            Box::new(std::io::stdin())
        } else {
            Box::new(
                std::fs::File::open(&args.file)
                    .with_context(|| format!("cannot read {}", args.file.display()))?,
            )
        })
    };
    let cannot = || {
        format!(
            "{}: cannot read it as --format {format_name}",
            args.file.display()
        )
    };
    match input_format(args.format) {
        None => {
            let offset_hz = match (args.centre_frequency, args.tx_frequency) {
                (Some(centre), Some(tx)) => {
                    check_mhz("--centre-frequency", centre)?;
                    check_mhz("--tx-frequency", tx)?;
                    (tx - centre) * 1e6
                }
                (Some(_), None) => anyhow::bail!(
                    "--centre-frequency: needs --tx-frequency MHZ (the sonde's frequency) to place the sonde at tx − centre"
                ),
                (None, _) => 0.0,
            };
            let params = IqParams {
                sample_rate_hz: args.sample_rate.unwrap_or(48_000.0),
                offset_hz,
                ..IqParams::default()
            };
            decode_iq_stream(
                reading()?,
                args.iq_sample_type.into(),
                &params,
                &mut decoder,
                |o| tally.show(&o, &mut stdout),
            )
            .with_context(cannot)?;
        }
        Some(format) => {
            let mut input = Vec::new();
            reading()?
                .read_to_end(&mut input)
                .with_context(|| format!("reading {}", args.file.display()))?;
            let outcomes = decode_input(&input, format, &mut decoder).with_context(cannot)?;
            for outcome in &outcomes {
                tally.show(outcome, &mut stdout)?;
            }
        }
    }
    stdout.flush()?;
    eprintln!(
        "{} frames found: {} decoded, {} rejected, {} bytes corrected by Reed-Solomon",
        tally.found, tally.printed, tally.rejected, tally.corrected
    );
    Ok(if tally.printed == 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
