//! The `sondetwin` command line: parse, set up logging, dispatch, exit code.

use std::process::ExitCode;

use clap::Parser;
use sondetwin::cli::{Cli, Command, run_cli};
use sondetwin::transport::RosArgs;

fn main() -> ExitCode {
    // ROS 2 arguments (`--ros-args … [--]`) are split off first, as rclcpp does.
    let mut args = std::env::args();
    let program = args.next().unwrap_or_else(|| "sondetwin".into());
    let (ros, rest) = match RosArgs::parse(args) {
        Ok(split) => split,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let cli = Cli::parse_from(std::iter::once(program).chain(rest));
    if !matches!(cli.command, Command::Run(_) | Command::Replay(_)) {
        // The one-shot commands are filters: a reader that closes the pipe early (`simulate …
        // | head -1`) ends them quietly, as it ends any Unix filter, instead of a panic in
        // `println!`. The node keeps Rust's default (SIGPIPE ignored), so a vanished peer is
        // an error it handles, not its death.
        // SAFETY: setting a signal's disposition to the default before any thread starts.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    sondetwin::cli::init_tracing(cli.verbose, cli.quiet);
    match run_cli(cli, ros) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each once: many of the crate's errors already quote their source
/// in their own message, which a plain `{:#}` would then repeat.
fn error_chain(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}
