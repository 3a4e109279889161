//! Wall time and real-time factor of the whole default flight (launch, burst, descent,
//! landing) and of 120 s of case B (`cargo bench --bench flight`), with the solver's work
//! counters split at the burst (where the time goes: ascent or descent); the default flight
//! also at longer nominal slabs, and `launch-config/default.yaml` itself twice: with every
//! model on (gusts, vertical air motion, wake: what a realistic flight pays for) and with the
//! fluctuation models off. The flight core alone: no outputs are sampled (a twin adds the
//! equations-of-motion accelerations of its samples).
//!
//! `cargo bench --bench flight -- --window FROM UNTIL [KEY=VALUE ...]` instead flies
//! `launch-config/default.yaml` (every model on, unless a `KEY=VALUE` override says otherwise)
//! to UNTIL and prints the work between FROM and UNTIL alone: where a profile of the solver
//! starts, without waiting for the whole flight.
//!
//! `cargo bench --bench flight -- --before-after [KEY=VALUE ...]` flies `default.yaml` as
//! `sondetwin simulate` does, before and after the air's expansion (`src/flight/air.rs`), and
//! prints burst, landing and peak acceleration with their differences.

use sondetwin::flight::{Flight, FlightParams, StepOutcome};
use std::time::Instant;

#[path = "common/cpu.rs"]
mod cpu;
use cpu::cpu_time_s;

/// " (cpu … s)" between two readings of [`cpu_time_s`], or nothing where there are none.
fn cpu_between(c0: Option<f64>, c1: Option<f64>) -> String {
    c0.zip(c1)
        .map_or_else(String::new, |(a, b)| format!(" (cpu {:.2} s)", b - a))
}

fn run(name: &str, params: FlightParams, seed: u64, until_s: Option<f64>) {
    let start = Instant::now();
    let cpu0 = cpu_time_s();
    let mut f = Flight::new(params, seed).expect("flight");
    let mut outcome = String::from("time limit");
    let mut ascent = String::new();
    let mut burst_stats = None;
    loop {
        let out = f.step().expect("step");
        match out {
            StepOutcome::Burst { time_s, altitude_m } => {
                outcome = format!("burst at {altitude_m:.1} m, t = {time_s:.1} s");
                ascent = format!(", mean ascent {:.4} m/s", altitude_m / time_s);
                burst_stats = Some((start.elapsed().as_secs_f64(), cpu_time_s(), f.stats()));
            }
            StepOutcome::Landed(l) => {
                outcome = format!(
                    "{outcome}; landed at t = {:.1} s, touchdown {:.2} m/s",
                    l.time_s, l.touchdown_speed_mps
                );
                break;
            }
            _ if until_s.is_some_and(|t| f.time_s() >= t) => break,
            _ => {}
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_between(cpu0, cpu_time_s());
    let st = f.stats();
    println!(
        "{name}: sim {:.1} s, wall {wall:.3} s{cpu}, real-time factor {:.0}, {outcome}; steps {}, Newton {}, Jacobians {}, rejected {}{ascent}",
        f.time_s(),
        f.time_s() / wall,
        st.steps,
        st.newton_iterations,
        st.jacobian_evaluations,
        st.rejected_slabs
    );
    if let Some((w, c, a)) = burst_stats {
        // Where the time goes: the work before and after the burst.
        println!(
            "  ascent: wall {w:.3} s{}, steps {}, Newton {}, Jacobians {}, rejected {}",
            cpu_between(cpu0, c),
            a.steps,
            a.newton_iterations,
            a.jacobian_evaluations,
            a.rejected_slabs
        );
        println!(
            "  descent: wall {:.3} s{}, steps {}, Newton {}, Jacobians {}, rejected {}",
            wall - w,
            cpu_between(c, cpu_time_s()),
            st.steps - a.steps,
            st.newton_iterations - a.newton_iterations,
            st.jacobian_evaluations - a.jacobian_evaluations,
            st.rejected_slabs - a.rejected_slabs
        );
    }
}

/// The `--window FROM UNTIL [KEY=VALUE ...]` mode: default.yaml with the overrides, the work
/// of the window alone.
fn window(from_s: f64, until_s: f64, overrides: &[String]) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let yaml = sondetwin::config::load(&path, overrides).expect("launch-config/default.yaml");
    let mut f = Flight::new(yaml.config.flight, yaml.config.seed).expect("flight");
    let mut mark = None;
    let mut events = String::new();
    while f.time_s() < until_s {
        if mark.is_none() && f.time_s() >= from_s {
            mark = Some((Instant::now(), cpu_time_s(), f.stats(), f.time_s()));
        }
        match f.step().expect("step") {
            StepOutcome::Burst { time_s, altitude_m } => {
                events += &format!("; burst at {altitude_m:.1} m, t = {time_s:.2} s");
            }
            StepOutcome::Landed(l) => {
                let [e, n, _] = l.position_m;
                events += &format!(
                    "; landed at t = {:.2} s, ({e:.1}, {n:.1}) m, {:.2} m/s",
                    l.time_s, l.touchdown_speed_mps
                );
                break;
            }
            _ => {}
        }
    }
    let Some((wall0, cpu0, s0, t0)) = mark else {
        println!("the flight ended at {:.1} s, before the window", f.time_s());
        return;
    };
    let cpu = cpu_between(cpu0, cpu_time_s());
    let st = f.stats();
    println!(
        "default.yaml {overrides:?}, {t0:.1}..{:.1} s: wall {:.3} s{cpu}; steps {}, Newton {}, Jacobians {}, rejected {}{events}",
        f.time_s(),
        wall0.elapsed().as_secs_f64(),
        st.steps - s0.steps,
        st.newton_iterations - s0.newton_iterations,
        st.jacobian_evaluations - s0.jacobian_evaluations,
        st.rejected_slabs - s0.rejected_slabs
    );
}

/// The `--before-after [KEY=VALUE ...]` mode: `launch-config/default.yaml` (every model on,
/// with the overrides) flown as `sondetwin simulate` flies it (outputs sampled), three times:
/// with the wind field evaluated at every Newton iterate (`flight.air_expansion_phase=0`, before
/// the air's expansion), with the expansion (after), and twice more as yardsticks of the
/// differences: before with a ten times tighter Newton tolerance, and after with an expansion
/// a hundred times more accurate. A gusty flight is chaotic: how far its burst time and landing
/// move when only the solver's convergence changes is how far any change may move them.
/// Prints burst, landing and the peak acceleration of each, and their differences from the
/// first.
fn before_after(extra: &[String]) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let variants: [(&str, &[&str]); 4] = [
        (
            "before: the field at every iterate",
            &["flight.air_expansion_phase=0"],
        ),
        ("after: the air's expansion", &[]),
        (
            "yardstick: before, Newton atol 1e-11",
            &[
                "flight.air_expansion_phase=0",
                "flight.solver.newton_atol=1e-11",
            ],
        ),
        (
            "yardstick: the expansion 100 times closer (phase 2e-4)",
            &["flight.air_expansion_phase=2e-4"],
        ),
    ];
    let mut first: Option<sondetwin::cli::simulate::Summary> = None;
    for (name, set) in variants {
        let mut overrides = extra.to_vec();
        overrides.extend(set.iter().map(|s| (*s).to_owned()));
        let loaded =
            sondetwin::config::load(&path, &overrides).expect("launch-config/default.yaml");
        let cpu0 = cpu_time_s();
        let s = sondetwin::cli::simulate::simulate(&loaded, None, None, None, 1.0, false)
            .expect("simulate")
            .summary;
        let cpu = cpu_between(cpu0, cpu_time_s());
        let landing = s.flight.landing.as_ref().expect("the flight lands");
        let [e, n, _] = landing.position_m;
        println!(
            "{name} {overrides:?}: wall {:.3} s{cpu}; burst {:.1} m at {:.2} s; landed ({e:.1}, {n:.1}) m at {:.2} s; peak {} {:.3} m/s² at {:.2} s",
            s.wall_time_s,
            s.burst_altitude_m.expect("a burst"),
            s.burst_time_s.expect("a burst"),
            landing.t_s,
            s.peak_radio_accel_quantity,
            s.peak_radio_accel_mps2,
            s.peak_radio_accel_time_s,
        );
        match &first {
            None => first = Some(s),
            Some(b) => {
                let lb = b.flight.landing.as_ref().expect("the flight lands");
                let d = |i: usize| landing.position_m[i] - lb.position_m[i];
                println!(
                    "  minus before: burst {:+.1} m, {:+.2} s; landing {:.1} m apart, {:+.2} s; peak {:+.3} m/s² ({:+.2} %), {:+.2} s",
                    s.burst_altitude_m.unwrap_or(f64::NAN) - b.burst_altitude_m.unwrap_or(f64::NAN),
                    s.burst_time_s.unwrap_or(f64::NAN) - b.burst_time_s.unwrap_or(f64::NAN),
                    d(0).hypot(d(1)),
                    landing.t_s - lb.t_s,
                    s.peak_radio_accel_mps2 - b.peak_radio_accel_mps2,
                    100.0 * (s.peak_radio_accel_mps2 / b.peak_radio_accel_mps2 - 1.0),
                    s.peak_radio_accel_time_s - b.peak_radio_accel_time_s,
                );
            }
        }
    }
}

fn main() {
    // cargo passes `--bench` to a bench without the test harness.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    if let Some(i) = args.iter().position(|a| a == "--window") {
        let num = |k: usize, what: &str| -> f64 {
            args.get(i + k)
                .and_then(|a| a.parse().ok())
                .unwrap_or_else(|| {
                    panic!("--window FROM UNTIL: {what} must be a number of seconds")
                })
        };
        let (from_s, until_s) = (num(1, "FROM"), num(2, "UNTIL"));
        window(from_s, until_s, &args[i + 3..]);
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--before-after") {
        before_after(&args[i + 1..]);
        return;
    }
    run(
        "case B, 120 s",
        FlightParams::validation_case_b(),
        1,
        Some(120.0),
    );
    run(
        "whole default flight (no fluctuation models)",
        FlightParams::default(),
        1,
        None,
    );
    for dt in [0.5, 1.0] {
        let mut p = FlightParams::default();
        p.solver.dt_s = dt;
        run(&format!("whole default flight, dt {dt} s"), p, 1, None);
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let yaml = sondetwin::config::load(&path, &[]).expect("launch-config/default.yaml");
    run(
        "launch-config/default.yaml, every model on (gusts, vertical air motion, wake), whole flight",
        yaml.config.flight.clone(),
        yaml.config.seed,
        None,
    );
    let mut calm = yaml.config.flight;
    calm.wind.gusts.enabled = false;
    calm.wind.vertical.enabled = false;
    calm.balloon.wake.enabled = false;
    run(
        "launch-config/default.yaml, fluctuation models off, whole flight",
        calm,
        yaml.config.seed,
        None,
    );
}
