//! The flagging bench in one command (`cargo bench --bench flagging`): every scenario of
//! `launch-config/scenarios/` flown at its step and at half of it, the per-frame truth compared
//! between the two (frames whose flag differs, largest shift of an exceedance event's first
//! or last frame), and the baseline flagger's scores for both quantities, as a Markdown table.

use std::path::Path;
use std::time::Instant;

use sondetwin::downlink::accel_flag::AccelQuantity;
use sondetwin::downlink::decoder::Rs41Decoder;
use sondetwin::flagging::baseline::{BaselineParams, FrameObservation, flag_frames};
use sondetwin::flagging::recorded::observation_of;
use sondetwin::flagging::score::{FlagKey, FlagRow, ScoreOptions, TruthFrame, score};
use sondetwin::flagging::truth::{FrameTruth, TruthLimits};
use sondetwin::twin::Output;

struct Flown {
    truth: Vec<(u32, FrameTruth)>,
    seen: Vec<FrameObservation>,
    limits: TruthLimits,
    sim_s: f64,
}

fn fly(path: &Path, dt_s: f64) -> Flown {
    let set = vec![format!("flight.solver.dt_s={dt_s}")];
    let loaded = sondetwin::config::load(path, &set).expect("scenario loads");
    let limits = TruthLimits::from_config(&loaded.config.accel_flag);
    let horizon = loaded.config.node.duration_s.unwrap_or(f64::INFINITY);
    let mut twin = sondetwin::cli::simulate::build_twin(&loaded, 0.0).expect("twin");
    let mut decoder = Rs41Decoder::new();
    let (mut truth, mut seen, mut out) = (Vec::new(), Vec::new(), Vec::new());
    let mut t = 0.0_f64;
    while twin.ended().is_none() && t < horizon {
        t = (t + 10.0).min(horizon);
        out.clear();
        twin.advance_to(t, &mut out).expect("scenario flies");
        for o in &out {
            if let Output::Frame(f) = o {
                truth.push((u32::from(f.frame.telemetry.frame), f.accel_truth));
                if let Some(j) = decoder.decode(&f.frame.bytes).ok().and_then(|d| d.json) {
                    seen.push(observation_of(&j));
                }
            }
        }
    }
    Flown {
        truth,
        seen,
        limits,
        sim_s: twin.time_s(),
    }
}

fn frames_of(f: &Flown, q: AccelQuantity) -> Vec<TruthFrame> {
    f.truth
        .iter()
        .map(|(n, t)| {
            let x = t.of(q);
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

/// Runs of consecutive exceeded frames, (first, last).
fn events(frames: &[TruthFrame]) -> Vec<(u32, u32)> {
    let mut out: Vec<(u32, u32)> = Vec::new();
    for f in frames.iter().filter(|f| f.exceeded) {
        match out.last_mut() {
            Some(e) if e.1 + 1 == f.frame => e.1 = f.frame,
            _ => out.push((f.frame, f.frame)),
        }
    }
    out
}

fn fmt(x: Option<f64>) -> String {
    x.map_or_else(|| "–".to_owned(), |v| format!("{v:.2}"))
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("launch-config/scenarios")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    let mut table = vec![
        "| scenario | quantity | frames | exceeded | events | TP | FP | TN | FN | precision | recall | F1 | events flagged | mean latency (frames) | Δt/2: frames differing, largest event shift |".to_owned(),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|".to_owned(),
    ];
    for path in &files {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let loaded = sondetwin::config::load(path, &[]).expect("scenario loads");
        let dt = loaded.config.flight.solver.dt_s;
        let start = Instant::now();
        let coarse = fly(path, dt);
        let fine = fly(path, dt / 2.0);
        eprintln!(
            "{name}: {:.0} s simulated twice (Δt {dt} and {}) in {:.1} s wall",
            coarse.sim_s,
            dt / 2.0,
            start.elapsed().as_secs_f64()
        );
        let flags = flag_frames(&coarse.seen, &BaselineParams::new(coarse.limits));
        for (q, qname) in [
            (AccelQuantity::SpecificForce, "specific force"),
            (AccelQuantity::Kinematic, "kinematic"),
        ] {
            let a = frames_of(&coarse, q);
            let b = frames_of(&fine, q);
            let differing = a
                .iter()
                .zip(&b)
                .filter(|(x, y)| x.exceeded != y.exceeded)
                .count()
                + a.len().abs_diff(b.len());
            let (ea, eb) = (events(&a), events(&b));
            let shift = if ea.len() == eb.len() {
                ea.iter()
                    .zip(&eb)
                    .map(|(x, y)| x.0.abs_diff(y.0).max(x.1.abs_diff(y.1)))
                    .max()
                    .map_or("0".to_owned(), |s| s.to_string())
            } else {
                format!("{} vs {} events", ea.len(), eb.len())
            };
            let rows: Vec<FlagRow> = flags
                .iter()
                .map(|f| FlagRow {
                    key: FlagKey::Frame(f.frame),
                    flag: match q {
                        AccelQuantity::SpecificForce => f.specific_force,
                        AccelQuantity::Kinematic => f.kinematic,
                    },
                })
                .collect();
            let s = score(&a, &rows, ScoreOptions::default());
            table.push(format!(
                "| {name} | {qname} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{} | {} | {differing}, {shift} |",
                s.truth_frames,
                s.truth_exceeded,
                s.events.len(),
                s.true_positives,
                s.false_positives,
                s.true_negatives,
                s.false_negatives,
                fmt(s.precision),
                fmt(s.recall),
                fmt(s.f1),
                s.events_detected,
                s.events.len(),
                fmt(s.mean_latency_frames),
            ));
        }
    }
    for line in table {
        println!("{line}");
    }
}
