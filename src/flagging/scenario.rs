//! Flying the flagging scenarios (`launch-config/scenarios/`) offline for the bench and its
//! convergence test: each frame's truth and what a ground station decodes of it, and the
//! comparison of one flight's truth at Δt against the same flight at Δt/2.

use std::path::{Path, PathBuf};

use crate::config::ConfigError;
use crate::downlink::accel_flag::AccelQuantity;
use crate::downlink::decoder::Rs41Decoder;
use crate::flagging::baseline::FrameObservation;
use crate::flagging::recorded::observation_of;
use crate::flagging::score::TruthFrame;
use crate::flagging::truth::{FrameTruth, TruthLimits};
use crate::twin::{Output, Twin, TwinError, TwinSetup};

/// Why a scenario could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenarios folder cannot be listed.
    #[error("{path}: {source}")]
    Folder {
        /// The folder.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The launch config does not load.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The twin cannot be built or the flight failed.
    #[error("{path}: {source}")]
    Twin {
        /// The scenario file.
        path: String,
        /// Why.
        source: TwinError,
    },
}

/// The scenario files of `dir` (`*.yaml`), sorted by name.
pub fn scenario_files(dir: &Path) -> Result<Vec<PathBuf>, ScenarioError> {
    let folder = |source| ScenarioError::Folder {
        path: dir.display().to_string(),
        source,
    };
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(folder)? {
        let path = entry.map_err(folder)?.path();
        if path.extension().is_some_and(|e| e == "yaml") {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// One scenario flown to its end (landing plus `downlink.after_landing_s`, or
/// `node.duration_s`).
#[derive(Debug, Clone)]
pub struct FlownScenario {
    /// The solver step it was flown at, s.
    pub dt_s: f64,
    /// Per frame: the RS41 frame number and the frame's truth.
    pub truth: Vec<(u32, FrameTruth)>,
    /// What a ground station decodes of each frame, for the baseline flagger.
    pub seen: Vec<FrameObservation>,
    /// The truth's limits.
    pub limits: TruthLimits,
    /// Simulated time at the end, s.
    pub sim_s: f64,
}

/// The solver step a scenario file configures, s.
pub fn configured_step_s(path: &Path) -> Result<f64, ScenarioError> {
    Ok(crate::config::load(path, &[])?.config.flight.solver.dt_s)
}

/// Flies the scenario at `path` with the solver step `dt_s`. The launch time must be a fixed
/// time (`now` is taken as the Unix epoch), so the flight does not depend on the wall clock.
pub fn fly(path: &Path, dt_s: f64) -> Result<FlownScenario, ScenarioError> {
    let loaded = crate::config::load(path, &[format!("flight.solver.dt_s={dt_s}")])?;
    let c = &loaded.config;
    let limits = TruthLimits::from_config(&c.accel_flag);
    let horizon = c.node.duration_s.unwrap_or(f64::INFINITY);
    let launch_s = c.launch.launch_time_unix_s(0.0)?;
    let twin_err = |source| ScenarioError::Twin {
        path: path.display().to_string(),
        source,
    };
    let mut twin = Twin::new(TwinSetup {
        flight: c.flight.clone(),
        downlink: c.downlink.clone(),
        accel_flag: c.accel_flag,
        rates: c.outputs,
        site: crate::downlink::gps::Geodetic {
            lat_deg: c.launch.latitude_deg,
            lon_deg: c.launch.longitude_deg,
            alt_m: c.launch.altitude_m,
        },
        launch_utc_ns: (launch_s * 1e9).round() as i64,
        seed: c.seed,
        link: c.link.clone(),
    })
    .map_err(twin_err)?;
    let mut decoder = Rs41Decoder::new();
    let (mut truth, mut seen, mut out) = (Vec::new(), Vec::new(), Vec::new());
    let mut t = 0.0_f64;
    while twin.ended().is_none() && t < horizon {
        t = (t + 10.0).min(horizon);
        out.clear();
        twin.advance_to(t, &mut out).map_err(twin_err)?;
        for o in &out {
            if let Output::Frame(f) = o {
                truth.push((u32::from(f.frame.telemetry.frame), f.accel_truth));
                if let Some(j) = decoder.decode(&f.frame.bytes).ok().and_then(|d| d.json) {
                    seen.push(observation_of(&j));
                }
            }
        }
    }
    Ok(FlownScenario {
        dt_s,
        truth,
        seen,
        limits,
        sim_s: twin.time_s(),
    })
}

impl FlownScenario {
    /// One quantity's truth as the scorer takes it (stamps at the frame number's second).
    pub fn truth_frames(&self, quantity: AccelQuantity) -> Vec<TruthFrame> {
        self.truth
            .iter()
            .map(|(n, t)| {
                let x = t.of(quantity);
                TruthFrame {
                    frame: *n,
                    stamp_ns: i64::from(*n) * 1_000_000_000,
                    exceeded: x.exceeded,
                    peak_mps2: x.peak_mps2,
                    time_above_s: x.time_above_s,
                }
            })
            .collect()
    }
}

/// Runs of consecutive exceeded frames, (first, last) frame numbers.
pub fn exceedance_events(frames: &[TruthFrame]) -> Vec<(u32, u32)> {
    let mut out: Vec<(u32, u32)> = Vec::new();
    for f in frames.iter().filter(|f| f.exceeded) {
        match out.last_mut() {
            Some(e) if e.1 + 1 == f.frame => e.1 = f.frame,
            _ => out.push((f.frame, f.frame)),
        }
    }
    out
}

/// One quantity's truth at Δt against Δt/2.
#[derive(Debug, Clone, PartialEq)]
pub struct Convergence {
    /// Frame numbers whose flag differs, and frames only one of the two flights has.
    pub differing_frames: Vec<u32>,
    /// The exceedance events at Δt.
    pub coarse_events: Vec<(u32, u32)>,
    /// The exceedance events at Δt/2.
    pub fine_events: Vec<(u32, u32)>,
}

impl Convergence {
    /// Compares `quantity`'s truth of two flights of one scenario.
    pub fn of(coarse: &FlownScenario, fine: &FlownScenario, quantity: AccelQuantity) -> Self {
        let (a, b) = (coarse.truth_frames(quantity), fine.truth_frames(quantity));
        let flags = |f: &[TruthFrame]| -> std::collections::BTreeMap<u32, bool> {
            f.iter().map(|x| (x.frame, x.exceeded)).collect()
        };
        let (fa, fb) = (flags(&a), flags(&b));
        let mut differing: Vec<u32> = fa
            .iter()
            .filter(|(n, x)| fb.get(n) != Some(x))
            .map(|(n, _)| *n)
            .chain(fb.keys().filter(|n| !fa.contains_key(n)).copied())
            .collect();
        differing.sort_unstable();
        Self {
            differing_frames: differing,
            coarse_events: exceedance_events(&a),
            fine_events: exceedance_events(&b),
        }
    }

    /// The largest move of an event's first or last frame, if both flights have the same
    /// number of events (`Some(0)` when there are none).
    pub fn largest_event_shift(&self) -> Option<u32> {
        (self.coarse_events.len() == self.fine_events.len()).then(|| {
            self.coarse_events
                .iter()
                .zip(&self.fine_events)
                .map(|(x, y)| x.0.abs_diff(y.0).max(x.1.abs_diff(y.1)))
                .max()
                .unwrap_or(0)
        })
    }

    /// "2 frames differ, events shift ≤ 1" as the bench prints it.
    pub fn describe(&self) -> String {
        let shift = match self.largest_event_shift() {
            Some(s) => s.to_string(),
            None => format!(
                "{} vs {} events",
                self.coarse_events.len(),
                self.fine_events.len()
            ),
        };
        format!("{}, {shift}", self.differing_frames.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(flags: &[bool]) -> Vec<TruthFrame> {
        flags
            .iter()
            .enumerate()
            .map(|(i, &exceeded)| TruthFrame {
                frame: i as u32 + 1,
                stamp_ns: 0,
                exceeded,
                peak_mps2: 0.0,
                time_above_s: 0.0,
            })
            .collect()
    }

    #[test]
    fn events_are_runs_of_exceeded_frames() {
        let f = frames(&[false, true, true, false, true, false, false, true]);
        assert_eq!(exceedance_events(&f), [(2, 3), (5, 5), (8, 8)]);
        assert!(exceedance_events(&frames(&[false, false])).is_empty());
    }
}
