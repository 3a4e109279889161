//! The node's sign of life on a long run: one status line (phase, time, altitude, ascent rate,
//! frames, real-time factor, wind inputs) every few seconds, redrawn in place on a terminal
//! and logged as an info line otherwise.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use crate::twin::{Event, Output};

/// Between two log lines when stderr is not a terminal.
pub const LOG_INTERVAL: Duration = Duration::from_secs(5);
/// Between two redraws on a terminal.
pub const TERMINAL_INTERVAL: Duration = Duration::from_secs(1);

/// What the status line shows, gathered from the outputs as they are published.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// `ascent`, `burst`, …
    pub phase: &'static str,
    /// Simulated time, s.
    pub t_s: f64,
    /// Radio altitude above the launch point, m.
    pub altitude_m: f64,
    /// Radio vertical speed, m/s.
    pub ascent_mps: f64,
    /// Telemetry frames published.
    pub frames: u64,
    /// Wind fields applied and rejected.
    pub winds: (u64, u64),
}

impl Default for Status {
    fn default() -> Self {
        Self {
            phase: "launch",
            t_s: 0.0,
            altitude_m: 0.0,
            ascent_mps: 0.0,
            frames: 0,
            winds: (0, 0),
        }
    }
}

impl Status {
    /// Takes what an output tells.
    pub fn observe(&mut self, output: &Output) {
        match output {
            Output::State(s) => {
                self.t_s = s.t_s;
                self.altitude_m = s.radio.position_m[2];
                self.ascent_mps = s.radio.velocity_mps[2];
                if self.phase == "launch" {
                    self.phase = "ascent";
                }
            }
            Output::Frame(_) => self.frames += 1,
            Output::Event { event, .. } => match event {
                Event::Burst { .. } => self.phase = "burst",
                Event::Shutdown { .. } => self.phase = "stopping",
                _ => {}
            },
        }
    }

    /// The line, with the real-time factor over `wall`.
    pub fn line(&self, wall: Duration) -> String {
        let rtf = self.t_s / wall.as_secs_f64().max(1e-9);
        format!(
            "{}: t = {:.0} s, altitude {:.0} m, ascent {:+.1} m/s, {} frames, {:.1}× real time, wind fields {} applied / {} rejected",
            self.phase,
            self.t_s,
            self.altitude_m,
            self.ascent_mps,
            self.frames,
            rtf,
            self.winds.0,
            self.winds.1
        )
    }
}

/// Shows a [`Status`] now and then: a spinner line on a terminal, else log lines.
pub struct StatusReporter {
    label: String,
    started: Instant,
    next: Instant,
    interval: Duration,
    spinner: Option<indicatif::ProgressBar>,
}

impl StatusReporter {
    /// A reporter for a run that started at `started`; `label` (the node's namespace) starts
    /// each line, so a fleet's lines tell their sondes apart.
    pub fn new(label: &str, started: Instant) -> Self {
        let spinner = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new_spinner();
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} {msg}")
                    .expect("a valid template"),
            );
            bar
        });
        let interval = if spinner.is_some() {
            TERMINAL_INTERVAL
        } else {
            LOG_INTERVAL
        };
        Self {
            label: label.to_owned(),
            started,
            next: started + interval,
            interval,
            spinner,
        }
    }

    /// Shows `status` if its time has come.
    pub fn tick(&mut self, status: &Status, now: Instant) {
        if now < self.next {
            return;
        }
        self.next = now + self.interval;
        let line = format!("{} {}", self.label, status.line(now - self.started));
        match &self.spinner {
            Some(bar) => {
                bar.set_message(line);
                bar.tick();
            }
            None => tracing::info!("{line}"),
        }
    }

    /// Clears the terminal line.
    pub fn finish(self) {
        if let Some(bar) = self.spinner {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::twin::{BodySample, StateSample};

    #[test]
    fn the_line_names_phase_time_altitude_rate_frames_factor_and_winds() {
        let mut s = Status::default();
        s.observe(&Output::State(Box::new(StateSample {
            t_s: 600.0,
            radio: BodySample {
                position_m: [0.0, 0.0, 3012.4],
                velocity_mps: [0.0, 0.0, 5.04],
                ..BodySample::default()
            },
            ..StateSample::default()
        })));
        s.winds = (2, 1);
        s.frames = 601;
        assert_eq!(
            s.line(Duration::from_secs(60)),
            "ascent: t = 600 s, altitude 3012 m, ascent +5.0 m/s, 601 frames, 10.0× real time, wind fields 2 applied / 1 rejected"
        );
        s.observe(&Output::Event {
            t_s: 601.0,
            event: Event::Burst {
                altitude_m: 1.0,
                diameter_m: 1.0,
            },
        });
        assert_eq!(s.phase, "burst");
    }
}
