//! Validation case B, 120 s, against MoorDyn (issue 13): the same system (the input file is
//! written from the twin's own case-B parameters) flown by MoorDyn 2 (the pinned Python peer,
//! RK4 at the largest step it is stable at, with a margin) and by the twin at several slab
//! lengths, in one run of this bench. Printed for each: wall time (best of several runs; the
//! MoorDyn figure is its C++ integration timed inside Python, creation included), the
//! terminal ascent rate against the closed form, the distance of the trajectory from its own
//! solver's converged one (MoorDyn at half its step, the twin at Δt = 0.0125 s) and from the
//! other code's, and MoorDyn's time over the twin's.
//!
//! Equal accuracy, as this bench reads it: the ascent rate within the validation test's
//! 0.2 % of the closed form, and the radio and balloon within `TOLERANCE_M` of their own
//! solver's converged trajectory at every second; the ratio is given for the twin's fastest
//! settings (slab length and Newton tolerance, from a grid) that meet both.
//!
//! `cargo bench --bench moordyn` (needs `.venv`, which `bash tests/run.sh` creates, or
//! `SONDETWIN_PYTHON` naming a Python with `moordyn`); `-- --twin-only DT ATOL N` flies only
//! the twin, N times, for a profiler.

#[path = "../tests/moordyn_peer.rs"]
mod moordyn_peer;

use std::path::PathBuf;
use std::process::Command;

use sondetwin::flight::FlightParams;

use moordyn_peer::{DT_S, TIME_SCHEME, Trajectory, fly_moordyn, fly_twin};

const DURATION_S: f64 = 120.0;
const SAMPLE_S: f64 = 1.0;
const TOLERANCE_M: f64 = 0.01;
/// Closed form of physics-anchors.md.
const ASCENT_MPS: f64 = 4.624;

fn python() -> PathBuf {
    let py = std::env::var_os("SONDETWIN_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let ok = Command::new(&py)
        .args(["-c", "import moordyn"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!(
            "error: {} cannot import moordyn: run `bash tests/run.sh` once (it creates .venv \
             with the pinned peers) or set SONDETWIN_PYTHON to a Python that has it",
            py.display()
        );
        std::process::exit(2);
    }
    py
}

fn accurate(t: &Trajectory, converged: &Trajectory) -> (f64, f64, bool) {
    let w = t.mean_ascent_mps(60.0);
    let (r, b) = t.max_distance_m(converged);
    let ok = (w / ASCENT_MPS - 1.0).abs() < 2e-3 && r.max(b) <= TOLERANCE_M;
    (w, r.max(b), ok)
}

/// `--twin-only DT ATOL N`: flies the twin's case B N times at those settings and nothing
/// else (a target for a profiler).
fn twin_only(args: &[String]) {
    let num = |k: usize| -> f64 {
        args.get(k)
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("--twin-only DT ATOL N: argument {k} must be a number"))
    };
    let mut p = FlightParams::validation_case_b();
    p.solver.dt_s = num(1);
    p.solver.newton_atol = num(2);
    let started = std::time::Instant::now();
    for _ in 0..num(3) as usize {
        fly_twin(&p, DURATION_S, SAMPLE_S);
    }
    println!(
        "{} flights in {:.3} s",
        num(3),
        started.elapsed().as_secs_f64()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--twin-only") {
        twin_only(&args[i..]);
        return;
    }
    let py = python();
    let p = FlightParams::validation_case_b();
    println!(
        "case B, {DURATION_S} s, sampled every {SAMPLE_S} s; equal accuracy: ascent within 0.2 % of {ASCENT_MPS} m/s, trajectory within {TOLERANCE_M} m of its solver's converged one"
    );

    // MoorDyn: converged at half the shipped step; then its fastest stable step within the
    // tolerance (RK4's stability ends near 0.76 ms here).
    let md_ref =
        fly_moordyn(&py, &p, DT_S / 2.0, DURATION_S, SAMPLE_S, 1).unwrap_or_else(|e| panic!("{e}"));
    let mut md_best: Option<(f64, f64)> = None;
    for dt in [DT_S, 7e-4, 7.5e-4, 8e-4] {
        match fly_moordyn(&py, &p, dt, DURATION_S, SAMPLE_S, 3) {
            Ok(md) => {
                let total = md.init_s + md.run_s;
                let (w, err, ok) = accurate(&md.trajectory, &md_ref.trajectory);
                println!(
                    "MoorDyn {} {TIME_SCHEME} dtM {dt} s: {total:.3} s wall (init {:.4} s, integration {:.3} s, best of 3); ascent {w:.5} m/s; {err:.2e} m from its converged trajectory{}",
                    md.version,
                    md.init_s,
                    md.run_s,
                    if ok {
                        ""
                    } else {
                        " (NOT within the tolerance)"
                    }
                );
                if ok && md_best.is_none_or(|(_, t)| total < t) {
                    md_best = Some((dt, total));
                }
            }
            Err(e) => println!(
                "MoorDyn {TIME_SCHEME} dtM {dt} s: failed ({})",
                e.lines().last().unwrap_or("")
            ),
        }
    }
    let Some((md_dt, md_total)) = md_best else {
        println!("no MoorDyn step met the tolerance");
        return;
    };

    let mut p_ref = p.clone();
    p_ref.solver.dt_s = 0.0125;
    let (reference, _, _) = fly_twin(&p_ref, DURATION_S, SAMPLE_S);
    let (r, b) = reference.max_distance_m(&md_ref.trajectory);
    println!(
        "the two codes' converged trajectories differ by at most {r:.4} m (radio), {b:.4} m (balloon): the models' difference (string drag at element midpoints against nodes, bodies with attitude)"
    );

    // The twin: the shipped settings, then a grid of slab length, Newton tolerance and degree.
    println!(
        "twin (best of 5 runs each; error: from its converged trajectory; MoorDyn's time at dtM {md_dt} s over the twin's):"
    );
    println!(
        "{:>6} {:>7} {:>2} {:>9} {:>10} {:>9} {:>8} {:>6} {:>7} {:>5} {:>4}",
        "Δt s",
        "Newton",
        "p",
        "wall s",
        "ascent",
        "error m",
        "ratio",
        "steps",
        "Newton",
        "Jac",
        "rej"
    );
    let mut best: Option<(f64, f64, usize, f64)> = None;
    let grid = [0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 1.0]
        .into_iter()
        .flat_map(|dt| {
            [1e-10, 1e-8, 1e-6, 1e-5]
                .into_iter()
                .flat_map(move |atol| [2, 3].map(|p| (dt, atol, p)))
        });
    for (dt, atol, degree) in grid {
        let mut q = p.clone();
        q.solver.dt_s = dt;
        q.solver.newton_atol = atol;
        q.solver.degree = degree;
        let mut wall = f64::INFINITY;
        let mut flown = None;
        for _ in 0..5 {
            let (t, s, stats) = fly_twin(&q, DURATION_S, SAMPLE_S);
            wall = wall.min(s);
            flown = Some((t, stats));
        }
        let (traj, st) = flown.unwrap();
        let (w, err, ok) = accurate(&traj, &reference);
        let shipped = q.solver == sondetwin::solver::TdgOptions::default();
        println!(
            "{dt:>6} {atol:>7.0e} {degree:>2} {wall:>9.4} {w:>10.5} {err:>9.2e} {:>7.1}× {:>6} {:>7} {:>5} {:>4}{}{}",
            md_total / wall,
            st.steps,
            st.newton_iterations,
            st.jacobian_evaluations,
            st.rejected_slabs,
            if shipped { "  shipped" } else { "" },
            if ok { "" } else { "  NOT within the tolerance" }
        );
        if ok && best.is_none_or(|(_, _, _, r)| md_total / wall > r) {
            best = Some((dt, atol, degree, md_total / wall));
        }
    }
    match best {
        Some((dt, atol, degree, ratio)) => println!(
            "at equal accuracy (MoorDyn at dtM {md_dt} s, the twin's fastest settings within the tolerance: Δt = {dt} s, Newton tolerance {atol:.0e} m, p = {degree}): {ratio:.1}× faster than MoorDyn (target >= 50×)"
        ),
        None => println!("no setting of the twin met the tolerance"),
    }
}
