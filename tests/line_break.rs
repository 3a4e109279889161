//! The line-break failure (`flight.failure`): the broken element carries nothing, the radio
//! falls free and lands, the balloon rises freed, and the event reaches the recording and
//! `inspect`.

use std::path::Path;

use sondetwin::flight::{Flight, StepOutcome};

const SCENARIO: &str = "launch-config/scenarios/line-break.yaml";

#[test]
fn the_radio_falls_free_after_the_line_breaks_and_lands() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let c = sondetwin::config::load(&path, &[]).unwrap().config;
    let t_break = c.flight.failure.line_break_at_s.unwrap();
    let g = 9.80665;
    let mut f = Flight::new(c.flight.clone(), c.seed).unwrap();
    let mut broke = None;
    let mut before = None;
    let mut after = None;
    let mut later = None;
    let landing = loop {
        match f.step().unwrap() {
            StepOutcome::LineBreak {
                time_s,
                element,
                altitude_m,
            } => broke = Some((time_s, element, altitude_m)),
            StepOutcome::Landed(l) => break l,
            StepOutcome::Burst { .. } => panic!("the balloon burst before the radio landed"),
            _ => {}
        }
        let s = f.snapshot();
        if before.is_none() && s.time_s >= t_break - 1.0 {
            before = Some(s.clone());
        }
        if after.is_none() && s.time_s >= t_break + 0.2 {
            after = Some((s.clone(), f.radio_at(f.time_s())));
        }
        if later.is_none() && s.time_s >= t_break + 10.0 {
            later = Some(s);
        }
        assert!(f.time_s() < 600.0, "no landing by 600 s");
    };
    // The break ends a slab exactly at its configured instant, whatever the step.
    let (time_s, element, altitude_m) = broke.expect("a LineBreak outcome");
    assert_eq!(time_s, t_break);
    assert_eq!(element, 0);
    assert!(
        (400.0..800.0).contains(&altitude_m),
        "break at {altitude_m} m"
    );
    assert_eq!(f.line_break().unwrap().element, 0);
    let before = before.unwrap();
    let (after, radio) = after.unwrap();
    assert!(before.tensions_n[element] > 0.5, "{:?}", before.tensions_n);
    assert_eq!(after.tensions_n[element], 0.0);
    // Free fall: the accelerometer reads little more than the drag, the radio accelerates at
    // nearly g.
    let sf = radio.specific_force_mps2;
    let sf = (sf[0] * sf[0] + sf[1] * sf[1] + sf[2] * sf[2]).sqrt();
    assert!(
        sf < 0.3 * g,
        "specific force {sf} m/s² 0.2 s after the break"
    );
    let a = radio.body.acceleration_mps2;
    assert!(a[2] < -0.7 * g, "radio acceleration {a:?}");
    // The freed balloon climbs faster than the train did.
    let later = later.unwrap();
    assert!(
        later.ball.velocity_mps[2] > before.ball.velocity_mps[2] + 0.5,
        "ball {:?} → {:?}",
        before.ball.velocity_mps,
        later.ball.velocity_mps
    );
    // Down at about its terminal speed, √(2mg/ρC_DA) ≈ 12 m/s for the RS41 (the lower line
    // adds mass and drag), within a minute or two.
    assert!(
        (8.0..16.0).contains(&landing.touchdown_speed_mps),
        "{landing:?}"
    );
    assert!(landing.time_s < t_break + 120.0, "{landing:?}");
}

#[test]
fn a_line_break_outside_the_string_names_its_key() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let c = sondetwin::config::load(&path, &["flight.failure.line_break_element=20".into()])
        .unwrap()
        .config;
    let err = Flight::new(c.flight, c.seed).unwrap_err().to_string();
    assert!(err.contains("failure.line_break_element = 20"), "{err}");
}

#[test]
fn the_line_break_is_recorded_and_inspected() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("line-break.mcap");
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join(SCENARIO);
    let run = |args: &[&std::ffi::OsStr]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_sondetwin"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    };
    run(&[
        "simulate".as_ref(),
        cfg.as_os_str(),
        "--duration".as_ref(),
        "125".as_ref(),
        "--out".as_ref(),
        rec.as_os_str(),
    ]);
    let out = run(&["inspect".as_ref(), rec.as_os_str(), "--json".as_ref()]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["events"]["line_break"], 1, "{v}");
    let b = &v["line_break"];
    assert!((b["t_s"].as_f64().unwrap() - 120.5).abs() < 1e-6, "{b}");
    assert!(b["detail"].as_str().unwrap().contains("element 0"), "{b}");
    let text = run(&["inspect".as_ref(), rec.as_os_str()]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.lines()
            .any(|l| l.trim_start().starts_with("line break") && l.contains("t = 120.5 s")),
        "{text}"
    );
}
