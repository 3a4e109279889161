//! `sondetwin inspect`: what a recording holds (duration, launch time, topics and counts,
//! burst, peak acceleration, acceleration-limit exceedances), as text or one JSON object.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

/// Arguments of `sondetwin inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The recording (finished, or cut short by a crash).
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sondetwin inspect`.
pub fn run(args: InspectArgs) -> anyhow::Result<ExitCode> {
    let rec = crate::record::Recording::open(&args.file)?;
    if !rec.recovery.finished || rec.recovery.damaged() {
        tracing::warn!("{}: {}", args.file.display(), rec.recovery);
    }
    let summary = crate::record::inspect::inspect(&rec);
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).context("serialising the summary")?
        );
    } else {
        print!("{summary}");
    }
    Ok(ExitCode::SUCCESS)
}
