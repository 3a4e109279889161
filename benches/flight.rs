//! Wall time and real-time factor of the whole default flight (launch, burst, descent,
//! landing) and of 120 s of case B (`cargo bench --bench flight`), with the solver's work
//! counters split at the burst (where the time goes: ascent or descent); the default flight
//! also at longer nominal slabs, and `launch-config/default.yaml` itself twice: with every
//! model on (gusts, vertical air motion, wake: what a realistic flight pays for) and with the
//! fluctuation models off. The flight core alone: no outputs are sampled (a twin adds the
//! equations-of-motion accelerations of its samples). After the every-model flight, "the air's
//! floor": the wind field taken once per air site and Gauss point of every slab that flight
//! took, timed alone. No solver can fly that flight at that resolution in less.
//!
//! `cargo bench --bench flight -- --window FROM UNTIL [KEY=VALUE ...]` instead flies
//! `launch-config/default.yaml` (every model on, unless a `KEY=VALUE` override says otherwise)
//! to UNTIL and prints the work between FROM and UNTIL alone, and the air's floor of that work:
//! where a profile of the solver starts, without waiting for the whole flight.
//!
//! `cargo bench --bench flight -- --resolutions` flies the whole every-model flight at its own
//! resolution and at coarser ones (fewer string elements, longer slabs, shorter gust spectrum),
//! and with the fluctuation models off: what the 2 s target would take.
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

/// The train's air sites at one instant of flight time.
type Sites = (f64, Vec<[f64; 3]>);

/// Where the train meets the air, at one instant: the radio, the ball and the string
/// elements' midpoints (the sites at which the residual takes the wind).
fn air_sites(f: &Flight) -> Sites {
    let s = f.snapshot();
    let mut sites = vec![s.radio.position_m, s.ball.position_m];
    sites.extend(
        s.string_nodes_m
            .windows(2)
            .map(|w| [0, 1, 2].map(|i| 0.5 * (w[0][i] + w[1][i]))),
    );
    (s.time_s, sites)
}

/// Flies one flight and prints its cost.
fn run(name: &str, params: FlightParams, seed: u64, until_s: Option<f64>) {
    run_sampled(name, params, seed, until_s, None);
}

/// [`run`], also returning the flight and, with `sample_every_s`, the train's air sites at
/// that interval of flight time.
fn run_sampled(
    name: &str,
    params: FlightParams,
    seed: u64,
    until_s: Option<f64>,
    sample_every_s: Option<f64>,
) -> (Flight, Vec<Sites>) {
    let mut samples = Vec::new();
    let start = Instant::now();
    let cpu0 = cpu_time_s();
    let mut f = Flight::new(params, seed).expect("flight");
    let mut outcome = String::from("time limit");
    let mut ascent = String::new();
    let mut burst_stats = None;
    loop {
        if let Some(every) = sample_every_s {
            if samples.len() as f64 * every <= f.time_s() {
                samples.push(air_sites(&f));
            }
        }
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
    (f, samples)
}

/// The floor that the resolution of the fluctuating air sets, whatever the solver does: the
/// wind field (gusts and vertical air motion, values and gradients as a residual takes them)
/// evaluated once per air site and Gauss point of each of `slabs` slab attempts of the flight
/// `f`, timed at the sites the train had along the flight (`samples`); beside `target_s` if
/// given.
fn field_floor(f: &Flight, samples: &[Sites], slabs: u64, target_s: Option<f64>) {
    let wind = f.wind();
    let opts = f.solver().options();
    let gauss = opts.gauss_point_count();
    const REPS: usize = 200;
    let start = Instant::now();
    let mut calls = 0u64;
    let mut sum = 0.0;
    for (t, sites) in samples {
        for r in 0..REPS {
            for g in 0..gauss {
                let tg = t + opts.dt_s * (r as f64 + (g as f64 + 0.5) / gauss as f64);
                for x in sites {
                    let jet = wind.jet_values(*x, tg);
                    sum += std::hint::black_box(jet.velocity[0]);
                    calls += 1;
                }
            }
        }
    }
    std::hint::black_box(sum);
    let per_call = start.elapsed().as_secs_f64() / calls as f64;
    let sites = samples.first().map_or(0, |(_, s)| s.len());
    let floor = per_call * (sites * gauss) as f64 * slabs as f64;
    let beside = target_s.map_or_else(String::new, |t| {
        format!(", {:.1}× the {t} s target", floor / t)
    });
    println!(
        "  the air's floor: the field at {sites} sites × {gauss} Gauss points of each of the {slabs} slab attempts, once: {floor:.2} s at {:.0} ns per evaluation{beside}",
        per_call * 1e9,
    );
}

/// The `--window FROM UNTIL [KEY=VALUE ...]` mode: default.yaml with the overrides, the work
/// of the window alone.
fn window(from_s: f64, until_s: f64, overrides: &[String]) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml");
    let yaml = sondetwin::config::load(&path, overrides).expect("launch-config/default.yaml");
    let mut f = Flight::new(yaml.config.flight, yaml.config.seed).expect("flight");
    let mut mark = None;
    let mut events = String::new();
    let mut samples = Vec::new();
    while f.time_s() < until_s {
        if mark.is_none() && f.time_s() >= from_s {
            mark = Some((Instant::now(), cpu_time_s(), f.stats(), f.time_s()));
        }
        if mark.is_some() && from_s + 10.0 * samples.len() as f64 <= f.time_s() {
            samples.push(air_sites(&f));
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
    let slabs = st.steps + st.rejected_slabs - s0.steps - s0.rejected_slabs;
    field_floor(&f, &samples, slabs, None);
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

/// The `--resolutions` mode: the whole flight of `launch-config/default.yaml`, launch to
/// landing, at the resolution it is calibrated at and at coarser ones, each as `--window 0 ∞`
/// would fly it. Coarser is another model (the string's modes, the gusts the radio meets), so
/// none of these is offered as the default; they show how far each lever goes.
fn resolutions() {
    const OFF: [&str; 3] = [
        "flight.wind.gusts.enabled=false",
        "flight.wind.vertical.enabled=false",
        "flight.balloon.wake.enabled=false",
    ];
    let variants: [(&str, Vec<&str>); 6] = [
        (
            "every model, as calibrated: 20 elements, dt 0.1 s, gusts to 2 Hz",
            vec![],
        ),
        (
            "every model, 4 string elements",
            vec!["flight.string.elements=4"],
        ),
        (
            "every model, 4 elements, dt 0.2 s",
            vec!["flight.string.elements=4", "flight.solver.dt_s=0.2"],
        ),
        (
            "every model, 4 elements, dt 0.25 s, gusts to 0.5 Hz",
            vec![
                "flight.string.elements=4",
                "flight.solver.dt_s=0.25",
                "flight.wind.gusts.frequency_max_hz=0.5",
            ],
        ),
        ("fluctuation models off", OFF.to_vec()),
        (
            "fluctuation models off, 4 elements, dt 0.5 s",
            [
                &OFF[..],
                &["flight.string.elements=4", "flight.solver.dt_s=0.5"],
            ]
            .concat(),
        ),
    ];
    for (name, set) in variants {
        println!("{name}:");
        let overrides: Vec<String> = set.iter().map(|s| (*s).to_owned()).collect();
        window(0.0, f64::INFINITY, &overrides);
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
    if args.iter().any(|a| a == "--resolutions") {
        resolutions();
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
    let (every, samples) = run_sampled(
        "launch-config/default.yaml, every model on (gusts, vertical air motion, wake), whole flight",
        yaml.config.flight.clone(),
        yaml.config.seed,
        None,
        Some(100.0),
    );
    let st = every.stats();
    field_floor(&every, &samples, st.steps + st.rejected_slabs, Some(2.0));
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
