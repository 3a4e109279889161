//! `sondetwin predict` (issue 13): the ensemble's landing statistics, its independence from
//! the number of threads, and its landing spread against independent `simulate` runs of the
//! same scatter with other seeds.

use std::process::Command;

use serde_json::Value;

/// The binary's JSON output ([`crate::cli_frames::sondetwin`] fails the test on an error).
fn sondetwin(args: &[&str]) -> Value {
    let out = crate::cli_frames::sondetwin(args);
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&out.stdout)))
}

fn config() -> String {
    format!("{}/launch-config/default.yaml", env!("CARGO_MANIFEST_DIR"))
}

/// A short whole flight: the default train bursting at about 5 km (a 1.7 m burst diameter,
/// scattered; without the latex film, whose unstretched diameter follows the burst diameter
/// and would make so small a balloon float), at Δt = 0.5 s, so that a member flies in a few
/// seconds. predict flies it without the fluctuation models.
const SHORT: [&str; 10] = [
    "--set",
    "flight.balloon.model.gas.burst_diameter_m=1.7",
    "--set",
    "flight.balloon.model.gas.film.model=none",
    "--set",
    "flight.solver.dt_s=0.5",
    "--set",
    "downlink.after_landing_s=1",
    "--set",
    "seed=7",
];

fn predict(runs: usize, threads: usize) -> Value {
    let (r, t) = (runs.to_string(), threads.to_string());
    let cfg = config();
    let mut args = vec![
        "predict",
        cfg.as_str(),
        "--runs",
        &r,
        "--threads",
        &t,
        "--json",
        "--burst-scatter",
    ];
    args.extend(SHORT);
    sondetwin(&args)
}

fn get(v: &Value, path: &str) -> f64 {
    path.split('.')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path} missing in {v}"))
}

#[test]
fn predict_reports_burst_and_landing_ellipses_the_same_on_one_thread_or_two() {
    let two = predict(6, 2);
    let one = predict(6, 1);
    let p = &two["prediction"];
    println!("{}", serde_json::to_string_pretty(p).unwrap());
    assert_eq!(p["landed"], 6, "{p}");
    // The same members whatever the threads: every figure of the prediction to the bit.
    assert_eq!(one["prediction"], two["prediction"]);
    let burst = get(p, "burst_altitude_m.mean");
    assert!((3000.0..9000.0).contains(&burst), "{burst}");
    assert!(get(p, "burst_altitude_m.sd") > 0.0);
    let e50 = get(p, "landing.ellipse_50.semi_major_m");
    let e95 = get(p, "landing.ellipse_95.semi_major_m");
    // Prediction ellipses of 6 points: k = (7·5/6)·((1 − p)^(−1/2) − 1), 20.25 and 2.416.
    assert!((e95 / e50 - 2.8953).abs() < 1e-3, "{e50} {e95}");
    assert!(get(p, "landing.ellipse_95.half_extent_lon_deg") > 0.0);
    // The default wind blows from the west: the cloud lands east of the launch point.
    assert!(get(p, "landing.mean_east_m") > 1000.0, "{p}");
}

/// `predict CONFIG ARGS…` fails, and its error names `needle`.
fn refused(args: &[&str], needle: &str) {
    let cfg = config();
    let out = Command::new(env!("CARGO_BIN_EXE_sondetwin"))
        .args(["predict", cfg.as_str()])
        .args(args)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains(needle), "{args:?}: {e}");
}

#[test]
fn predict_refuses_nonsense_with_a_reason() {
    refused(&["--runs", "2"], "--runs");
    refused(
        &["--set", "flight.scatter.drag_ratio_sigma=2"],
        "drag_ratio_sigma",
    );
    refused(&["--slab", "0"], "--slab 0");
    refused(&["--line-elements", "0"], "--line-elements 0");
}

/// Issue 13: the landing spread of 100 members is the spread of 100 independent `simulate`
/// runs of the same config and scatter with other seeds: the same distribution, by the two
/// samples' means (within 3.5 standard errors of their difference) and standard deviations
/// (their ratio within 0.73–1.37, the 99.8 % range of an F test at 100 against 100). The
/// members fly their lines in at most 4 elements, the `simulate` runs in the config's 20; the
/// runs sample their outputs at 1 Hz, which leaves the flight itself as it is.
#[test]
fn predict_lands_like_independent_simulate_runs_with_other_seeds() {
    const N: usize = 100;
    let ens = predict(N, 2);
    let p = &ens["prediction"];
    assert_eq!(p["landed"], N as u64, "{p}");
    // The scatter predict flew, written as the config keys simulate takes.
    let s = &ens["scatter"];
    let keys: Vec<String> = [
        "drag_ratio_sigma",
        "fill_ratio_sigma",
        "wind_speed_ratio_sigma",
        "wind_offset_sigma_mps",
        "wind_correlation_m",
    ]
    .iter()
    .map(|k| format!("flight.scatter.{k}={}", s[k]))
    .chain([
        format!("flight.descent.burst_scatter={}", ens["burst_scatter"]),
        "flight.wind.gusts.enabled=false".to_string(),
        "flight.wind.vertical.enabled=false".to_string(),
        "flight.balloon.wake.enabled=false".to_string(),
        "outputs.state_rate_hz=1".to_string(),
        "outputs.accel_sample_rate_hz=1".to_string(),
    ])
    .collect();
    let cfg = config();
    let landings: Vec<[f64; 2]> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..2)
            .map(|half| {
                let (keys, cfg) = (&keys, &cfg);
                scope.spawn(move || {
                    (0..N / 2)
                        .map(|i| {
                            let seed = format!("seed={}", 50_000 + 2 * i + half);
                            let mut args = vec!["simulate", cfg.as_str(), "--json"];
                            args.extend(SHORT);
                            args.extend(["--set", seed.as_str()]);
                            for k in keys {
                                args.extend(["--set", k.as_str()]);
                            }
                            let v = sondetwin(&args);
                            let pos = &v["flight"]["landing"]["position_m"];
                            [pos[0].as_f64().unwrap(), pos[1].as_f64().unwrap()]
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let n = landings.len() as f64;
    for (k, axis) in ["east", "north"].iter().enumerate() {
        let mean = landings.iter().map(|l| l[k]).sum::<f64>() / n;
        let sd = (landings.iter().map(|l| (l[k] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let (pm, psd) = (
            get(p, &format!("landing.mean_{axis}_m")),
            get(p, &format!("landing.sd_{axis}_m")),
        );
        let se = ((sd * sd + psd * psd) / n).sqrt();
        println!(
            "{axis}: predict mean {pm:.0} m sd {psd:.0} m; simulate mean {mean:.0} m sd {sd:.0} m; \
             means {:.2} standard errors apart, sd ratio {:.2}",
            (pm - mean).abs() / se,
            psd / sd
        );
        assert!((pm - mean).abs() < 3.5 * se, "{axis} means");
        assert!((0.73..1.37).contains(&(psd / sd)), "{axis} spreads");
    }
}

/// `--at T` starts every member from the config's own flight at T, and `--from` from a
/// recording re-flown to that time: both start at T, all land, and their draws differ.
#[test]
fn predict_starts_from_a_time_and_from_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("short.mcap");
    let cfg = config();
    let mut args = vec!["simulate", cfg.as_str(), "--duration", "700", "--json"];
    args.extend(SHORT);
    // A recording re-flown keeps its own models: this one flies without the fluctuations.
    for k in [
        "flight.wind.gusts.enabled=false",
        "flight.wind.vertical.enabled=false",
        "flight.balloon.wake.enabled=false",
    ] {
        args.extend(["--set", k]);
    }
    let out = dir.path().join("short.mcap").display().to_string();
    args.extend(["--out", out.as_str()]);
    sondetwin(&args);
    let mut at = vec![
        "predict",
        cfg.as_str(),
        "--runs",
        "3",
        "--at",
        "600",
        "--json",
    ];
    at.extend(SHORT);
    let recorded = rec.display().to_string();
    let from = vec![
        "predict",
        "--from",
        recorded.as_str(),
        "--runs",
        "3",
        "--at",
        "600",
        "--json",
    ];
    for (what, v) in [("--at", sondetwin(&at)), ("--from", sondetwin(&from))] {
        let start = get(&v, "start_time_s");
        let p = &v["prediction"];
        println!("{what}: start {start} s, {}", p["landing"]);
        assert!((start - 600.0).abs() < 0.5, "{what}: {start}");
        assert_eq!(p["landed"], 3, "{what}: {p}");
        assert!(get(p, "landing.sd_east_m") > 10.0, "{what}: {p}");
        // Every member flew on from 600 s: none burst before it.
        let members = v["members"].as_array().unwrap();
        assert!(
            members
                .iter()
                .all(|m| m["burst"][0].as_f64().unwrap() > 600.0)
        );
    }
}

#[test]
fn the_node_predicts_while_flying_and_its_prediction_at_burst_holds_the_real_landing() {
    use crate::recorded::recorded;
    use sondetwin::msg::{FlightEvent, FlightState, LandingPrediction};
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("run.mcap");
    let cfg = config();
    let mut args = vec![
        "run",
        cfg.as_str(),
        "--speed",
        "max",
        "--no-dds",
        "--no-zenoh",
        "--record",
        rec.to_str().unwrap(),
        "--set",
        "prediction.interval_s=400",
    ];
    args.extend(SHORT);
    let out = crate::cli_frames::sondetwin(&args);
    let log = String::from_utf8_lossy(&out.stderr);
    let counts = log
        .lines()
        .find(|l| l.starts_with("predictions: "))
        .unwrap_or_else(|| panic!("no prediction summary\n{log}"));
    println!("{counts}");
    // "P published, S superseded …, B preempted …, U unfinished …, F failed": every offer is
    // one of these.
    let tally: Vec<usize> = counts["predictions: ".len()..]
        .split(", ")
        .map(|part| part.split(' ').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(tally.len(), 5, "{counts}");
    let published = tally[0];

    let predictions: Vec<LandingPrediction> = recorded(&rec, "/radiosonde/prediction");
    assert_eq!(predictions.len(), published, "{log}");
    let events: Vec<FlightEvent> = recorded(&rec, "/radiosonde/events");
    let time_of = |kind: u8| {
        let e = events.iter().find(|e| e.kind == kind).unwrap();
        e.header.stamp.sec as f64 + e.header.stamp.nanosec as f64 * 1e-9
    };
    let states: Vec<FlightState> = recorded(&rec, "/radiosonde/state");
    let last = &states.last().unwrap().radio_pose.position;
    let landing = [last.x, last.y];
    let launch_s = time_of(FlightEvent::LAUNCH);
    let burst_s = time_of(FlightEvent::BURST) - launch_s;
    let landing_s = time_of(FlightEvent::LANDED) - launch_s;
    // An offer every 400 s of the flight before landing, and one right after burst.
    let offers = (landing_s / 400.0).floor() as usize + 1;
    assert_eq!(
        tally.iter().sum::<usize>(),
        offers,
        "{counts}, landed at {landing_s} s"
    );
    // A prediction made during the ascent predicts the burst too. Whether one is finished
    // before the burst's request stops it depends on the machine's speed (the unit tests of
    // the predictor show one that is); if one is, it started on an interval's tick.
    for p in predictions.iter().filter(|p| p.burst_ahead) {
        let ticks = p.start_time_s / 400.0;
        assert!((ticks - ticks.round()).abs() * 400.0 < 0.2, "{p:?}");
        assert!(p.burst_altitude_mean_m > 3000.0, "{p:?}");
    }
    // The one made right after burst (within a tick of the state rate).
    let at_burst = predictions
        .iter()
        .find(|p| !p.burst_ahead)
        .unwrap_or_else(|| panic!("no prediction after burst: {predictions:?}"));
    println!("burst at {burst_s:.2} s, landed at {landing:?} m; prediction at burst: {at_burst:?}");
    assert!(
        (-1e-6..0.2).contains(&(at_burst.start_time_s - burst_s)),
        "{} vs {burst_s}",
        at_burst.start_time_s
    );
    assert_eq!((at_burst.members, at_burst.landed), (8, 8));
    assert!(at_burst.burst_altitude_mean_m.is_nan());
    // The squared Mahalanobis distance of the real landing from the members' mean, against
    // the 95 % prediction ellipse's k for the members that landed.
    let (x, y) = (
        landing[0] - at_burst.landing_east_m,
        landing[1] - at_burst.landing_north_m,
    );
    let m2 = sondetwin::predict::mahalanobis2(
        at_burst.landing_sd_east_m,
        at_burst.landing_sd_north_m,
        at_burst.landing_correlation,
        [x, y],
    );
    let k95 = sondetwin::predict::prediction_ellipse_k(0.95, at_burst.landed as usize);
    println!(
        "real landing {:.0} m east, {:.0} m north of the predicted mean: Mahalanobis² {m2:.2} (95 % ellipse: {k95:.2}, semi-axes {:.0} × {:.0} m)",
        x, y, at_burst.ellipse_95.semi_major_m, at_burst.ellipse_95.semi_minor_m
    );
    assert!(m2 <= k95, "outside the 95 % ellipse");
    // `inspect` holds every recorded prediction against the landing the same way.
    let out = crate::cli_frames::sondetwin(&["inspect", "--json", rec.to_str().unwrap()]);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let checks = summary["predictions"].as_array().unwrap();
    assert_eq!(checks.len(), predictions.len(), "{summary}");
    let check = checks
        .iter()
        .find(|c| !c["burst_ahead"].as_bool().unwrap())
        .unwrap();
    let m2_inspect = check["landing_mahalanobis2"].as_f64().unwrap();
    assert!((check["k95"].as_f64().unwrap() - k95).abs() < 1e-9);
    // It takes the radio at touchdown, this test the radio at the recording's end.
    assert!(
        (m2_inspect - m2).abs() <= 0.05 * m2 + 0.01,
        "{m2_inspect} vs {m2}"
    );
    let text = crate::cli_frames::sondetwin(&["inspect", rec.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains(&format!("predictions   {}", predictions.len())) && text.contains("inside"),
        "{text}"
    );
    // A spread, not a point: the forecast's wind error moves the members by hundreds of metres.
    assert!(at_burst.ellipse_95.semi_major_m > 200.0, "{at_burst:?}");
}
