//! `sondetwin score`: a flagger's per-frame flags against a recording's per-frame truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};

use crate::downlink::accel_flag::AccelQuantity;
use crate::flagging::figure::{Panel, render};
use crate::flagging::flags_file::parse_flags;
use crate::flagging::recorded::{flag_rows, frame_truths, truth_frames};
use crate::flagging::score::{MissingPolicy, Score, ScoreOptions, resolve, score};
use crate::record::Recording;

/// Which truth the flags are scored against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum QuantityChoice {
    /// |ẍ − g|, what an accelerometer reads.
    SpecificForce,
    /// |ẍ|.
    Kinematic,
    /// Both, one score each.
    Both,
}

/// Arguments of `sondetwin score`.
#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// The recording of the run (its `frame_truth` topic is the truth).
    #[arg(long)]
    pub truth: PathBuf,
    /// The flagger's output: JSON lines or CSV (`frame` or `time`, and the flag field), or an
    /// MCAP file with `radiosonde_msgs/msg/FrameFlag` messages.
    #[arg(long)]
    pub flags: PathBuf,
    /// The flag field of JSON lines / column of CSV.
    #[arg(long, default_value = "flag")]
    pub field: String,
    /// Only this topic of an MCAP flags file (default: every `FrameFlag` channel).
    #[arg(long)]
    pub flags_topic: Option<String>,
    /// The truth to score against.
    #[arg(long, value_enum, default_value = "both")]
    pub quantity: QuantityChoice,
    /// How frames the flags never name (lost frames) are counted.
    #[arg(long, value_enum, default_value = "exclude")]
    pub missing: MissingPolicy,
    /// Frames after an exceedance's end in which a flag still detects it.
    #[arg(long, default_value_t = 3)]
    pub latency_window: u32,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also draw truth against flags into this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".to_owned(), |v| format!("{v:.3}"))
}

fn print_score(name: &str, s: &Score) {
    println!(
        "{name}: {} truth frames, {} above the limit",
        s.truth_frames, s.truth_exceeded
    );
    println!(
        "  confusion: TP {}  FP {}  TN {}  FN {}   precision {}  recall {}  F1 {}",
        s.true_positives,
        s.false_positives,
        s.true_negatives,
        s.false_negatives,
        fmt_opt(s.precision),
        fmt_opt(s.recall),
        fmt_opt(s.f1)
    );
    println!(
        "  events: {} of {} detected, mean latency {} frames",
        s.events_detected,
        s.events.len(),
        s.mean_latency_frames
            .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.2}"))
    );
    for e in &s.events {
        println!(
            "    frames {}–{}: peak {:.2} m/s², {:.2} s above, {}",
            e.first_frame,
            e.last_frame,
            e.peak_mps2,
            e.time_above_s,
            match e.latency_frames {
                Some(l) => format!("flagged after {l} frames"),
                None => "missed".to_owned(),
            }
        );
    }
    println!(
        "  input: {} rows, {} frames matched; {} lost frames ({}), {} duplicates ({} conflicting, first kept), {} out of order (scored by frame), {} naming no frame (ignored)",
        s.flag_rows,
        s.matched,
        s.missing,
        match s.missing_policy {
            MissingPolicy::Exclude => "left out",
            MissingPolicy::AsUnflagged => "counted as not flagged",
        },
        s.duplicates,
        s.conflicting_duplicates,
        s.out_of_order,
        s.unknown
    );
}

/// Runs `sondetwin score`.
pub fn run(args: ScoreArgs) -> anyhow::Result<ExitCode> {
    let rec = Recording::open(&args.truth)?;
    if !rec.recovery.finished {
        tracing::warn!("{}: {}", args.truth.display(), rec.recovery);
    }
    let (truths, bad) = frame_truths(&rec);
    if bad > 0 {
        tracing::warn!(
            "{}: {bad} frame_truth messages do not decode",
            args.truth.display()
        );
    }
    if truths.is_empty() {
        bail!(
            "{} has no frame_truth topic: record a run of this version of sondetwin (`run` or `simulate --out FILE.mcap`)",
            args.truth.display()
        );
    }
    let is_mcap = args
        .flags
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    let flags = if is_mcap {
        let frec = Recording::open(&args.flags)?;
        let (rows, bad) = flag_rows(&frec, args.flags_topic.as_deref());
        if bad > 0 {
            tracing::warn!(
                "{}: {bad} FrameFlag messages do not decode",
                args.flags.display()
            );
        }
        if rows.is_empty() {
            bail!(
                "{} holds no radiosonde_msgs/msg/FrameFlag messages{}",
                args.flags.display(),
                args.flags_topic
                    .as_deref()
                    .map(|t| format!(" on {t}"))
                    .unwrap_or_default()
            );
        }
        rows
    } else {
        let text = std::fs::read(&args.flags)
            .with_context(|| format!("cannot read {}", args.flags.display()))?;
        let text = String::from_utf8_lossy(&text);
        parse_flags(&text, &args.field).with_context(|| format!("{}", args.flags.display()))?
    };
    let options = ScoreOptions {
        missing: args.missing,
        latency_window_frames: args.latency_window,
        ..ScoreOptions::default()
    };
    let quantities: &[(AccelQuantity, &str)] = match args.quantity {
        QuantityChoice::SpecificForce => &[(AccelQuantity::SpecificForce, "specific_force")],
        QuantityChoice::Kinematic => &[(AccelQuantity::Kinematic, "kinematic")],
        QuantityChoice::Both => &[
            (AccelQuantity::SpecificForce, "specific_force"),
            (AccelQuantity::Kinematic, "kinematic"),
        ],
    };
    let per_quantity: Vec<(&str, Vec<_>, Score)> = quantities
        .iter()
        .map(|&(q, name)| {
            let t = truth_frames(&truths, q);
            let s = score(&t, &flags, options);
            (name, t, s)
        })
        .collect();
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = per_quantity
            .iter()
            .map(|(name, _, s)| Ok(((*name).to_owned(), serde_json::to_value(s)?)))
            .collect::<Result<_, serde_json::Error>>()?;
        println!("{}", serde_json::Value::Object(map));
    } else {
        for (name, _, s) in &per_quantity {
            print_score(name, s);
        }
    }
    if let Some(path) = &args.plot {
        let limits = [
            truths[0].specific_force_limit_mps2,
            truths[0].kinematic_limit_mps2,
        ];
        let panels: Vec<Panel<'_>> = per_quantity
            .iter()
            .map(|(name, t, _)| Panel {
                name,
                limit_mps2: if *name == "kinematic" {
                    limits[1]
                } else {
                    limits[0]
                },
                truth: t,
            })
            .collect();
        let resolved = resolve(&per_quantity[0].1, &flags, options.frame_period_ns);
        let height = 320 * u32::try_from(panels.len()).unwrap_or(1);
        render(path, &panels, &resolved.flags, (1200, height))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
