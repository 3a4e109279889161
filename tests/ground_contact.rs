//! Issue 9, the whole flight: after the radio's touchdown the rest of the train comes down
//! onto the ground beside it (src/flight/ground.rs), the lines go slack, and the train comes
//! to rest before the physics stops; the touchdown and the radio's outputs on the ground stay
//! as they were when the whole train froze at the touchdown.

use sondetwin::flight::ground::resting_penetration_m;
use sondetwin::flight::{BallModel, Flight, FlightParams, Landing, Snapshot, StepOutcome};
use sondetwin::physics::balloon::Balloon;
use sondetwin::solver::{SecondOrderSystem, SolverStats};

use crate::flight_physics::shipped;

/// Burst diameter over the diameter at launch: a burst about 1 km up, so the flight reaches
/// the ground after a few minutes of steady descent.
const BURST_OVER_LAUNCH: f64 = 1.04;

/// How far below the ground a point may lie once the train is at rest, m: twice the
/// contact's resting penetration (5 mm), which every point settles to whatever it weighs.
fn rest_tolerance_m() -> f64 {
    2.0 * resting_penetration_m(9.80665)
}

/// A shipped train, fluctuation models off, bursting low.
fn near_the_ground(name: &str) -> (FlightParams, u64) {
    let (mut p, seed) = shipped(name);
    p.wind.gusts.enabled = false;
    p.wind.vertical.enabled = false;
    p.balloon.wake.enabled = false;
    p.descent.burst_scatter = false;
    let chute = p.parachute.map_or(0.0, |c| c.mass_kg);
    let payload = p.hanging_mass_kg() + p.balloon.unwinder_mass_kg + chute;
    let air = p.atmosphere.air(0.0);
    if let BallModel::Gas(b) = &mut p.balloon.model {
        let d0: f64 = Balloon::fill(b, payload, &air).unwrap().diameter_m(&air);
        b.burst_diameter_m = Some(BURST_OVER_LAUNCH * d0);
    }
    (p, seed)
}

/// What a flight did from the touchdown to its rest.
struct Settled {
    landing: Landing,
    burst_altitude_m: f64,
    /// When each payload and the top body first reached the ground, s after the touchdown.
    payload_down_s: Vec<Option<f64>>,
    top_down_s: Option<f64>,
    /// From the touchdown to the rest, s.
    settling_s: f64,
    /// Deepest any point went below the ground after the touchdown, and at rest, m.
    max_penetration_m: f64,
    rest_penetration_m: f64,
    /// Fastest point tied to the radio at the rest, m/s.
    rest_speed_mps: f64,
    /// Largest line tension at the rest, N.
    rest_tension_n: f64,
    /// Solver work from the slab that found the touchdown to the rest.
    work: (u64, u64),
    /// The radio on the ground: its samples and snapshots, at the same instants.
    radio_outputs: Vec<u64>,
    /// The whole train at rest, bits.
    rest_bits: Vec<u64>,
}

fn bits(x: &[f64]) -> impl Iterator<Item = u64> + '_ {
    x.iter().map(|v| v.to_bits())
}

/// The radio's outputs at `t`: its sample and its part of the snapshot.
fn radio_outputs(f: &Flight, t: f64, out: &mut Vec<u64>) {
    let r = f.radio_at(t);
    out.extend(bits(&r.body.position_m));
    out.extend(bits(&r.body.velocity_mps));
    out.extend(bits(&r.body.acceleration_mps2));
    out.extend(bits(&r.body.orientation));
    out.extend(bits(&r.specific_force_mps2));
    let s = f.snapshot_at(t).radio;
    out.extend(bits(&s.position_m));
    out.extend(bits(&s.velocity_mps));
    out.extend(bits(&s.orientation));
}

/// The points that come down after the radio: string nodes, payloads, the top body.
fn points(s: &Snapshot) -> impl Iterator<Item = [f64; 3]> + '_ {
    let n = s.string_nodes_m.len();
    s.string_nodes_m[1..n - 1]
        .iter()
        .copied()
        .chain([s.ball.position_m])
}

/// Flies `p` to the touchdown and on until the train rests (and 5 s beyond), sampling the
/// radio at 10 Hz from the touchdown on.
fn fly(p: &FlightParams, seed: u64) -> Settled {
    let mut f = Flight::new(p.clone(), seed).unwrap();
    let h = p.descent.ground_height_m;
    let payload_points: Vec<usize> = {
        // Chain points from the radio: each lower line ends at its payload.
        let mut k = 0;
        let mut at = Vec::new();
        for seg in p.payloads.iter().rev() {
            k += seg.line.elements;
            at.push(k);
        }
        at
    };
    let mut burst_altitude_m = f64::NAN;
    let (landing, work0) = loop {
        let stats: SolverStats = f.stats();
        match f.step().unwrap() {
            StepOutcome::Burst { altitude_m, .. } => burst_altitude_m = altitude_m,
            StepOutcome::Landed(l) => break (l, stats),
            _ => {}
        }
        assert!(f.time_s() < 7200.0, "no landing");
    };
    let mut payload_down_s = vec![None; payload_points.len()];
    let mut top_down_s = None;
    let mut max_penetration_m = 0.0f64;
    let mut radio = Vec::new();
    let mut k = (landing.time_s * 10.0).ceil() as u64;
    let mut rest_at = None;
    let mut settled_stats = f.stats();
    while rest_at.is_none_or(|r: f64| f.time_s() < r + 5.0) {
        while k as f64 / 10.0 <= f.time_s() {
            radio_outputs(&f, k as f64 / 10.0, &mut radio);
            k += 1;
        }
        let s = f.snapshot();
        let dt = s.time_s - landing.time_s;
        for x in points(&s) {
            max_penetration_m = max_penetration_m.max(h - x[2]);
        }
        for (down, &i) in payload_down_s.iter_mut().zip(&payload_points) {
            if down.is_none() && s.string_nodes_m[i][2] <= h {
                *down = Some(dt);
            }
        }
        if top_down_s.is_none() && s.ball.position_m[2] <= h {
            top_down_s = Some(dt);
        }
        if rest_at.is_none() {
            rest_at = f.at_rest_since_s();
            settled_stats = f.stats();
        }
        assert!(
            dt < p.descent.ground.max_settling_s + 10.0,
            "still settling"
        );
        f.step().unwrap();
    }
    let rest_at = rest_at.unwrap();
    let s = f.snapshot();
    let rest_penetration_m = points(&s).map(|x| h - x[2]).fold(f64::MIN, f64::max);
    // Every point tied to the radio: the string nodes, payloads and the top body (the
    // coordinates run radio, nodes 1..N−1, top body), unless the line broke.
    let v = f.solver().velocities();
    let dim = f.system().dim();
    let rest_speed_mps = (7..=dim - 7)
        .step_by(3)
        .filter(|_| f.line_break().is_none())
        .map(|i| (v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]).sqrt())
        .fold(0.0, f64::max);
    let rest_tension_n = s.tensions_n.iter().copied().fold(0.0, f64::max);
    let mut rest_bits: Vec<u64> = bits(f.solver().positions()).collect();
    rest_bits.extend(bits(f.solver().velocities()));
    rest_bits.extend(
        s.string_nodes_m
            .iter()
            .flat_map(|x| bits(x).collect::<Vec<_>>()),
    );
    Settled {
        landing,
        burst_altitude_m,
        payload_down_s,
        top_down_s,
        settling_s: rest_at - landing.time_s,
        max_penetration_m,
        rest_penetration_m,
        rest_speed_mps,
        rest_tension_n,
        work: (
            settled_stats.steps - work0.steps,
            settled_stats.rejected_slabs - work0.rejected_slabs,
        ),
        radio_outputs: radio,
        rest_bits,
    }
}

/// The shipped trains that can land (case B's fixed balloon never bursts), the landing and
/// line-break scenarios, and the default train landing on ground 150 m below its launch site;
/// with the ground height.
const TRAINS: [(&str, f64); 7] = [
    ("default.yaml", 0.0),
    ("default.yaml", -150.0),
    ("no-parachute.yaml", 0.0),
    ("paper-takeoff.yaml", 0.0),
    ("dual-payload.yaml", 0.0),
    ("scenarios/landing.yaml", 0.0),
    ("scenarios/line-break.yaml", 0.0),
];

/// Issue 9: for every shipped train, from a low burst through the touchdown until the train
/// rests: no solver failure; the radio lands first, then the rest of the train comes down
/// onto the ground and comes to rest (every point tied to the radio slower than the rest
/// speed) well within the settling bound, no point more than 1 cm below the ground, the
/// lines slack; the touchdown and the radio's outputs on the ground are those of the flight
/// that froze the whole train at the touchdown (`max_settling_s = 0`), bit for bit. After a
/// line break at the radio nothing is tied to it: that train freezes at the touchdown.
#[test]
fn every_shipped_train_comes_to_rest_on_the_ground_beside_the_radio() {
    let tol = rest_tolerance_m();
    for (file, ground) in TRAINS {
        let (mut p, seed) = if file.contains("line-break") {
            shipped(file)
        } else {
            near_the_ground(file)
        };
        p.descent.ground_height_m = ground;
        let name = format!("{file} (ground at {ground} m)");
        let name = name.as_str();
        let s = fly(&p, seed);
        let mut frozen = p.clone();
        frozen.descent.ground.max_settling_s = 0.0;
        let r = fly(&frozen, seed);
        let after = |x: Option<f64>| x.map_or("–".to_owned(), |t| format!("{t:.1} s"));
        if p.failure.line_break_at_s.is_some() {
            println!(
                "{name}: the line broke at the radio; touchdown at {:.2} s at {:.2} m/s, \
                 nothing tied to the radio: frozen at once",
                s.landing.time_s, s.landing.touchdown_speed_mps
            );
        } else {
            println!(
                "{name}: burst at {:.0} m, touchdown at {:.2} s at {:.2} m/s; payloads down {}, top \
             body down {} after the radio; at rest {:.1} s after it; deepest point {:.1} mm \
             below the ground ({:.1} mm at rest, tolerance {:.1} mm); fastest point at rest \
             {:.3} m/s; largest tension at rest {:.2e} N; {} slabs, {} rejected from the \
             touchdown's slab to the rest",
                s.burst_altitude_m,
                s.landing.time_s,
                s.landing.touchdown_speed_mps,
                if s.payload_down_s.is_empty() {
                    "none".to_owned()
                } else {
                    s.payload_down_s
                        .iter()
                        .map(|&x| after(x))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
                after(s.top_down_s),
                s.settling_s,
                s.max_penetration_m * 1e3,
                s.rest_penetration_m * 1e3,
                tol * 1e3,
                s.rest_speed_mps,
                s.rest_tension_n,
                s.work.0,
                s.work.1,
            );
        }
        assert_eq!(s.landing, r.landing, "{name}: the touchdown moved");
        let common = s.radio_outputs.len().min(r.radio_outputs.len());
        // 26 numbers per instant, at least 4 s at 10 Hz.
        assert!(common >= 26 * 40, "{name}: {common}");
        assert!(
            s.radio_outputs[..common] == r.radio_outputs[..common],
            "{name}: the radio's outputs on the ground changed"
        );
        if p.failure.line_break_at_s.is_some() {
            assert_eq!(s.settling_s, 0.0, "{name}: nothing tied to the radio");
            continue;
        }
        let g = p.descent.ground;
        assert!(
            s.settling_s > 0.0 && s.settling_s < 0.5 * g.max_settling_s,
            "{name}: at rest {} s after the touchdown",
            s.settling_s
        );
        assert!(s.rest_penetration_m <= tol, "{name}");
        assert!(s.rest_speed_mps < g.rest_speed_mps, "{name}");
        assert!(s.rest_tension_n < 0.01, "{name}: lines not slack");
        let top = s.top_down_s.expect("the top body reached the ground");
        assert!(top > 0.0, "{name}");
        for d in &s.payload_down_s {
            let d = d.expect("every payload reached the ground");
            assert!(d > 0.0 && d < top, "{name}: payload down at {d} s");
        }
    }
}

/// Issue 9: the dual payload's flight through the touchdown and the settling is deterministic,
/// bit for bit.
#[test]
fn dual_payload_settles_deterministically() {
    let (p, seed) = near_the_ground("dual-payload.yaml");
    let (a, b) = (fly(&p, seed), fly(&p, seed));
    assert_eq!(a.landing, b.landing);
    assert_eq!(a.rest_bits, b.rest_bits);
    assert_eq!(a.radio_outputs, b.radio_outputs);
    assert_eq!(a.settling_s.to_bits(), b.settling_s.to_bits());
}

/// Issue 9 through the twin: in the landing scenario the parachute comes down onto the ground
/// after the touchdown while the sonde transmits for `downlink.after_landing_s` from the
/// touchdown; every frame (before and after the touchdown) and the radio's state are those of
/// the run that froze the whole train at the touchdown, bit for bit.
#[test]
fn the_twin_transmits_from_the_touchdown_as_before_while_the_train_settles() {
    use sondetwin::cli::simulate::build_twin;
    use sondetwin::twin::{Ended, Output};
    let run = |overrides: &[&str]| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("launch-config/scenarios/landing.yaml");
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let loaded = sondetwin::config::load(&path, &overrides).unwrap();
        let mut twin = build_twin(&loaded, 1_780_311_600.0).unwrap();
        let mut out = Vec::new();
        twin.advance_to(7200.0, &mut out).unwrap();
        let Some(Ended::Landed { t_s, landing }) = twin.ended() else {
            panic!("the flight did not end on the ground");
        };
        let after = loaded.config.downlink.after_landing_s;
        (t_s, landing, after, out, twin.flight().at_rest_since_s())
    };
    let (t_end, landing, after, out, rest) = run(&[]);
    let (t_end0, landing0, _, out0, _) = run(&["flight.descent.ground.max_settling_s=0"]);
    assert_eq!(landing, landing0);
    assert_eq!(
        t_end,
        landing.time_s + after,
        "transmits from the touchdown"
    );
    assert_eq!(t_end, t_end0);
    let rest = rest.expect("at rest before the flight ended");
    println!(
        "landing scenario: touchdown at {:.2} s, train at rest {:.1} s later, flight ended at \
         {t_end:.2} s",
        landing.time_s,
        rest - landing.time_s
    );
    assert!(rest > landing.time_s && rest < t_end);
    let frames = |out: &[Output]| {
        out.iter()
            .filter_map(|o| match o {
                Output::Frame(f) => Some((f.t_s.to_bits(), f.frame.bytes.clone())),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    let (f, f0) = (frames(&out), frames(&out0));
    assert!(
        f.len() as f64 > landing.time_s + after - 2.0,
        "{} frames",
        f.len()
    );
    assert!(f == f0, "the frames changed");
    let states = |out: &[Output]| {
        out.iter()
            .filter_map(|o| match o {
                Output::State(s) => Some((**s).clone()),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    let (s, s0) = (states(&out), states(&out0));
    assert_eq!(s.len(), s0.len());
    let h = 0.0;
    for (k, (a, b)) in s.iter().zip(&s0).enumerate() {
        // The last is the state at the end, stamped with the flight's clock, which after the
        // rest steps on from there rather than from the touchdown's slab.
        if k + 1 < s.len() {
            assert_eq!(a.t_s.to_bits(), b.t_s.to_bits(), "state {k}");
        }
        assert_eq!(a.radio, b.radio, "radio state at {} s", a.t_s);
        assert_eq!(a.radio_specific_force_mps2, b.radio_specific_force_mps2);
        if a.t_s < landing.time_s {
            assert_eq!(a.ball, b.ball, "before the touchdown at {} s", a.t_s);
        }
    }
    let (last, last0) = (s.last().unwrap(), s0.last().unwrap());
    println!(
        "top body at the end: {:.3} m above the ground (frozen at the touchdown: {:.1} m)",
        last.ball.position_m[2] - h,
        last0.ball.position_m[2] - h
    );
    assert!(last.ball.position_m[2] - h < 0.01 && last.ball.position_m[2] - h > -0.01);
    assert!(last0.ball.position_m[2] - h > 10.0);
}
