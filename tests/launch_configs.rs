//! Every launch config in `launch-config/` parses and validates; bad keys and values are
//! rejected with errors that name them.

use std::path::Path;

use sondetwin::config;

fn configs() -> Vec<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config");
    let mut out = Vec::new();
    for dir in [
        root.clone(),
        root.join("validation"),
        root.join("scenarios"),
    ] {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "yaml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_shipped_launch_config_parses_and_validates() {
    let all = configs();
    for name in [
        "default.yaml",
        "paper-takeoff.yaml",
        "case-b.yaml",
        "gusty-accel.yaml",
    ] {
        assert!(
            all.iter().any(|p| p.ends_with(name)),
            "launch-config has no {name}"
        );
    }
    for p in &all {
        if config::fleet::is_fleet_file(p) {
            // A fleet file: every sonde's config (the base with its overrides) validates.
            let fleet = config::fleet::load(p).unwrap_or_else(|e| panic!("{e}"));
            let base = fleet.base.clone().expect("shipped fleets name their base");
            for (k, s) in fleet.sondes.iter().enumerate() {
                config::load(&base, &s.overrides(k, 1))
                    .unwrap_or_else(|e| panic!("{} sonde {}: {e}", p.display(), s.namespace));
            }
            continue;
        }
        let loaded = config::load(p, &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        // The flight it describes can be built.
        sondetwin::flight::Flight::new(loaded.config.flight.clone(), loaded.config.seed)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
}

#[test]
fn the_embedded_default_is_the_file() {
    let file = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"),
    )
    .unwrap();
    assert_eq!(file, sondetwin::cli::run::DEFAULT_CONFIG);
}

fn err(text: &str) -> String {
    config::load_str("t.yaml", text, &[], None)
        .unwrap_err()
        .to_string()
}

#[test]
fn unknown_keys_are_named_with_their_path() {
    let e = err("radiosonde_twin:\n  ros__parameters:\n    flight:\n      string: {lenght_m: 3}\n");
    assert!(e.contains("flight.string") && e.contains("lenght_m"), "{e}");
    let e = err("radiosonde_twin:\n  ros__parameters:\n    nodes: {}\n");
    assert!(e.contains("nodes"), "{e}");
}

#[test]
fn invalid_values_are_named_with_the_value() {
    let e = err("radiosonde_twin:\n  ros__parameters:\n    record: {flush_interval_s: 60}\n");
    assert!(e.contains("record.flush_interval_s = 60"), "{e}");
    let e = err("radiosonde_twin:\n  ros__parameters:\n    node: {speed: fast}\n");
    assert!(e.contains("node.speed = fast"), "{e}");
    let e = err("radiosonde_twin:\n  ros__parameters:\n    downlink: {serial: X}\n");
    assert!(e.contains("downlink") && e.contains('X'), "{e}");
    let e = err("radiosonde_twin:\n  ros__parameters:\n    flight: {solver: {dt_s: -1}}\n");
    assert!(e.contains("flight.solver"), "{e}");
}

#[test]
fn set_overrides_reach_the_typed_config() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/default.yaml"),
    )
    .unwrap();
    let loaded = config::load_str(
        "d",
        &text,
        &["flight.solver.dt_s=0.05".into(), "seed=99".into()],
        None,
    )
    .unwrap();
    assert_eq!(loaded.config.flight.solver.dt_s, 0.05);
    assert_eq!(loaded.config.seed, 99);
    let e = config::load_str("d", &text, &["flight.solver.dt_s=abc".into()], None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("flight.solver.dt_s"), "{e}");
}
