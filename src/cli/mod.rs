//! Command-line interface: the subcommands, their arguments, and their dispatch.

use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

pub mod compare;
pub mod decode;
pub mod flag;
pub mod fleet;
pub mod frames;
pub mod inspect;
pub mod log_filter;
pub mod plot;
pub mod predict;
pub mod progress;
pub mod replay;
pub mod run;
pub mod score;
pub mod simulate;

/// A digital twin of a weather-balloon radiosonde.
///
/// Flies a simulated balloon–string–radio system with the physics of Freund & Reivinen (1997),
/// transmits Vaisala RS41 frames bit for bit, publishes over ROS 2 (DDS and Zenoh) and records
/// everything to MCAP.
#[derive(Debug, Parser)]
#[command(name = "sondetwin", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// More log output (-v debug, -vv trace). RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Only warnings and errors.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the node: fly in real or accelerated time on ROS 2 (DDS and Zenoh), record to MCAP.
    Run(run::RunArgs),
    /// Fly a launch config offline as fast as possible and print a summary.
    Simulate(simulate::SimulateArgs),
    /// Where the sonde will burst and land, as a distribution: a seeded Monte Carlo ensemble
    /// of whole flights on all cores, from launch, from a time or from a recording.
    Predict(predict::PredictArgs),
    /// Write a simulated flight's RS41 frames as rawhex, xorhex, bits, wav audio or raw IQ.
    Frames(frames::FramesArgs),
    /// Decode RS41 frames (rawhex, xorhex, bits, wav or raw IQ) into decoder JSON, one object per
    /// line.
    Decode(decode::DecodeArgs),
    /// Draw a flight from a recording or a CSV into a PNG.
    Plot(plot::PlotArgs),
    /// Summarise a recording: duration, launch time, topics, burst, peak acceleration.
    Inspect(inspect::InspectArgs),
    /// Hold real flights' telemetry logs against the twin's decoded frames, per altitude band.
    Compare(compare::CompareArgs),
    /// Republish a recording on DDS, Zenoh and the UDP feeds at its original timing.
    Replay(replay::ReplayArgs),
    /// Score a flagger's per-frame acceleration flags against a recording's truth.
    Score(score::ScoreArgs),
    /// The baseline acceleration flagger: flags frames from their GNSS velocities alone.
    Flag(flag::FlagArgs),
}

/// Output formats of frame files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameFormat {
    /// One descrambled frame per line, as hex.
    Rawhex,
    /// One on-air (scrambled) frame per line, as hex.
    Xorhex,
    /// On-air bits, one per byte, 4800 per frame (one second of air time): bytes 0x00/0x01,
    /// or ASCII `0`/`1` with `--bit-encoding ascii`.
    Bits,
    /// 48 kHz mono audio of the 4800-baud 2-FSK signal, as an FM discriminator outputs it.
    Wav,
    /// Raw interleaved complex baseband (IQ, no header) of the 2-FSK signal as an SDR delivers
    /// it: `--iq-sample-type`, `--sample-rate`, `--centre-frequency` describe it.
    Iq,
}

/// `--iq-sample-type` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum IqSampleTypeArg {
    /// Unsigned bytes, I then Q, zero at 127.5 (as `rtl_sdr` writes).
    U8,
    /// Signed 16-bit little-endian, I then Q.
    S16,
}

impl From<IqSampleTypeArg> for crate::downlink::iq::IqSampleType {
    fn from(a: IqSampleTypeArg) -> Self {
        match a {
            IqSampleTypeArg::U8 => Self::U8,
            IqSampleTypeArg::S16 => Self::S16,
        }
    }
}

/// Sets up logging on stderr.
pub fn init_tracing(verbose: u8, quiet: bool) {
    let default = match (quiet, verbose) {
        (true, _) => "warn",
        (false, 0) => "info",
        (false, 1) => "debug",
        (false, _) => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            // cdr_encoding warns about each malformed message it is given; the node reports
            // those inputs itself (rate-limited, counted, as events).
            // rustdds stays at error: its warnings come by the hundred in a normal run (a test
            // that piped stderr without reading it stalled the node); its known harmless
            // errors are dropped by text below, the rest shown.
            "{default},rustdds=error,ros2_client=warn,zenoh=warn,zenoh_transport=warn,cdr_encoding=error"
        ))
    });
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    // The middleware crates' warnings stay visible; only their known harmless lines go.
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(log_filter::DropKnownNoise)
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
        .try_init();
}

/// Runs a parsed command line; `ros` holds the `--ros-args` sections split off before parsing.
pub fn run_cli(cli: Cli, ros: crate::transport::RosArgs) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(args) => run::run(args, ros),
        Command::Simulate(args) => simulate::run(args),
        Command::Predict(args) => predict::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Decode(args) => decode::run(args),
        Command::Frames(args) => frames::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Replay(args) => replay::run(args, ros),
        Command::Compare(args) => compare::run(args),
        Command::Score(args) => score::run(args),
        Command::Flag(args) => flag::run(args),
    }
}
