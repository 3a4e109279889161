//! `sondetwin flag`: the baseline acceleration flagger on what a ground station sees (the
//! frames' GNSS velocities), one JSON line per frame, the input `sondetwin score` takes.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use crate::downlink::accel_flag::{AccelFlagConfig, AccelQuantity};
use crate::downlink::decoder::Rs41Decoder;
use crate::downlink::formats::{InputFormat, decode_input};
use crate::flagging::baseline::{BaselineParams, flag_frames};
use crate::flagging::recorded::{frame_truths, observation_of, observations_from_downlink};
use crate::flagging::truth::TruthLimits;
use crate::record::Recording;

/// What the input file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FlagInput {
    /// A recording: its downlink frames, decoded as a station would.
    Mcap,
    /// Decoder JSON lines (what `sondetwin decode` prints).
    Json,
    /// Descrambled frames as hex lines.
    Rawhex,
    /// On-air frames as hex lines.
    Xorhex,
    /// On-air bits.
    Bits,
    /// FM-discriminator audio.
    Wav,
}

/// Which flag fills the `flag` field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FlagQuantity {
    /// Against the specific-force limit.
    SpecificForce,
    /// Against the kinematic limit.
    Kinematic,
}

/// Arguments of `sondetwin flag`.
#[derive(Debug, Args)]
pub struct FlagArgs {
    /// The frames: a recording, decoder JSON lines, or any `decode` input format.
    pub file: PathBuf,
    /// What the file holds (default: from its extension: .mcap, .json/.jsonl, .wav, .bits,
    /// else rawhex).
    #[arg(long, value_enum)]
    pub format: Option<FlagInput>,
    /// Take the limits from this launch config's `accel_flag` block (default: from the
    /// recording's frame_truth, or the defaults: 2 g specific force, 1 g kinematic).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The share of the limit's excess over rest that the one-second estimate must reach.
    #[arg(long, default_value_t = 0.5)]
    pub ratio: f64,
    /// Which flag the `flag` field carries (both are written in their own fields).
    #[arg(long, value_enum, default_value = "specific-force")]
    pub quantity: FlagQuantity,
    /// Write here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn guess_format(path: &std::path::Path) -> FlagInput {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("mcap") => FlagInput::Mcap,
        Some("json" | "jsonl") => FlagInput::Json,
        Some("wav") => FlagInput::Wav,
        Some("bits") => FlagInput::Bits,
        _ => FlagInput::Rawhex,
    }
}

/// Runs `sondetwin flag`.
pub fn run(args: FlagArgs) -> anyhow::Result<ExitCode> {
    if !(args.ratio.is_finite() && args.ratio > 0.0) {
        bail!("--ratio {}: must be finite and > 0", args.ratio);
    }
    let format = args.format.unwrap_or_else(|| guess_format(&args.file));
    let mut limits = None;
    let observations = match format {
        FlagInput::Mcap => {
            let rec = Recording::open(&args.file)?;
            let (obs, bad) = observations_from_downlink(&rec);
            if bad > 0 {
                tracing::warn!(
                    "{}: {bad} downlink frames do not decode",
                    args.file.display()
                );
            }
            limits = frame_truths(&rec).0.first().map(|t| TruthLimits {
                specific_force_mps2: t.specific_force_limit_mps2,
                kinematic_mps2: t.kinematic_limit_mps2,
            });
            obs
        }
        FlagInput::Json => {
            let text = std::fs::read_to_string(&args.file)
                .with_context(|| format!("cannot read {}", args.file.display()))?;
            let mut obs = Vec::new();
            for (i, line) in text
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty())
            {
                let j: crate::downlink::decoder::DecoderJson = serde_json::from_str(line)
                    .with_context(|| {
                        format!("{} line {}: not decoder JSON", args.file.display(), i + 1)
                    })?;
                obs.push(observation_of(&j));
            }
            obs
        }
        other => {
            let input = std::fs::read(&args.file)
                .with_context(|| format!("cannot read {}", args.file.display()))?;
            let f = match other {
                FlagInput::Rawhex => InputFormat::Rawhex,
                FlagInput::Xorhex => InputFormat::Xorhex,
                FlagInput::Bits => InputFormat::Bits,
                _ => InputFormat::Wav,
            };
            let mut decoder = Rs41Decoder::new();
            let outcomes = decode_input(&input, f, &mut decoder)
                .with_context(|| format!("{}: cannot read it as {other:?}", args.file.display()))?;
            outcomes
                .iter()
                .filter_map(|o| o.result.as_ref().ok())
                .filter_map(|d| d.json.as_ref())
                .map(observation_of)
                .collect()
        }
    };
    if observations.is_empty() {
        bail!("{}: no frame decoded", args.file.display());
    }
    let limits = match (&args.config, limits) {
        (Some(path), _) => {
            let loaded = crate::config::load(path, &[])?;
            TruthLimits::from_config(&loaded.config.accel_flag)
        }
        (None, Some(l)) => l,
        (None, None) => TruthLimits::from_config(&AccelFlagConfig::default()),
    };
    let params = BaselineParams {
        ratio: args.ratio,
        ..BaselineParams::new(limits)
    };
    let flags = flag_frames(&observations, &params);
    let mut out: Box<dyn Write> = match &args.out {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => Box::new(std::io::stdout().lock()),
    };
    let quantity = match args.quantity {
        FlagQuantity::SpecificForce => AccelQuantity::SpecificForce,
        FlagQuantity::Kinematic => AccelQuantity::Kinematic,
    };
    let name = |p: Option<&PathBuf>| p.map(|p| p.display().to_string());
    for f in &flags {
        let flag = match quantity {
            AccelQuantity::SpecificForce => f.specific_force,
            AccelQuantity::Kinematic => f.kinematic,
        };
        let mut v = serde_json::to_value(f)?;
        v["flag"] = serde_json::Value::Bool(flag);
        writeln!(out, "{v}").with_context(|| {
            format!(
                "writing {}",
                name(args.out.as_ref()).unwrap_or_else(|| "standard output".into())
            )
        })?;
    }
    out.flush()?;
    eprintln!(
        "{} frames, {} flagged ({:?}; thresholds {:.2} m/s² specific force, {:.2} m/s² kinematic)",
        flags.len(),
        flags
            .iter()
            .filter(|f| match quantity {
                AccelQuantity::SpecificForce => f.specific_force,
                AccelQuantity::Kinematic => f.kinematic,
            })
            .count(),
        args.quantity,
        params.threshold_mps2(AccelQuantity::SpecificForce),
        params.threshold_mps2(AccelQuantity::Kinematic),
    );
    Ok(ExitCode::SUCCESS)
}
