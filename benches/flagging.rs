//! The flagging bench in one command (`cargo bench --bench flagging`): every scenario of
//! `launch-config/scenarios/` flown at its step and at half of it, the per-frame truth compared
//! between the two (frames whose flag differs, largest shift of an exceedance event's first
//! or last frame), and the baseline flagger's scores for both quantities, as a Markdown table.

use std::path::Path;
use std::time::Instant;

use sondetwin::downlink::accel_flag::AccelQuantity;
use sondetwin::flagging::baseline::{BaselineParams, flag_frames};
use sondetwin::flagging::scenario::{Convergence, configured_step_s, fly, scenario_files};
use sondetwin::flagging::score::{FlagKey, FlagRow, ScoreOptions, score};

fn fmt(x: Option<f64>) -> String {
    x.map_or_else(|| "–".to_owned(), |v| format!("{v:.2}"))
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/scenarios");
    let files = scenario_files(&dir).expect("launch-config/scenarios");
    let mut table = vec![
        "| scenario | quantity | frames | exceeded | events | TP | FP | TN | FN | precision | recall | F1 | events flagged | mean latency (frames) | Δt/2: frames differing, largest event shift |".to_owned(),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|".to_owned(),
    ];
    for path in &files {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let dt = configured_step_s(path).expect("scenario loads");
        let start = Instant::now();
        let coarse = fly(path, dt).expect("scenario flies");
        let fine = fly(path, dt / 2.0).expect("scenario flies at Δt/2");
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
            let convergence = Convergence::of(&coarse, &fine, q);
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
            let s = score(&coarse.truth_frames(q), &rows, ScoreOptions::default());
            table.push(format!(
                "| {name} | {qname} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{} | {} | {} |",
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
                convergence.describe(),
            ));
        }
    }
    for line in table {
        println!("{line}");
    }
}
