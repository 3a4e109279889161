//! Every key of the launch config can be set alone, with `--set` and in a YAML file, its
//! siblings keeping their defaults. The tree is discovered from the deserialiser itself: an
//! unknown key in a section makes it list the keys it expects, so a key added tomorrow is
//! walked too.

use sondetwin::config::{ConfigError, load_str};

const EMPTY: &str = "radiosonde_twin:\n  ros__parameters: {}\n";
const PROBE: &str = "zz_probe_key";

/// What the deserialiser says it expects at `path`, when given a map with an unknown key:
/// the keys of a section, the variants of an enum, or nothing (a leaf).
enum Node {
    Section(Vec<String>),
    Variants(Vec<String>),
    Leaf,
}

fn expected_list(message: &str) -> Vec<String> {
    // serde: "expected one of `a`, `b`", "expected `a` or `b`", "expected `a`".
    let list = match message.split("expected one of ").nth(1) {
        Some(l) => l,
        None => message.split("expected ").nth(1).unwrap_or_default(),
    };
    list.replace(" or ", ", ")
        .split(", ")
        .map(|s| s.trim().trim_matches('`').to_owned())
        .filter(|s| !s.is_empty())
        .collect()
}

fn probe(path: &str) -> Node {
    let arg = format!("{path}.{PROBE}=1");
    match load_str("probe", EMPTY, &[arg], None) {
        Err(ConfigError::Key { key, message, .. }) if message.contains("unknown field") => {
            assert!(key.starts_with(path), "{key}: {message}");
            Node::Section(expected_list(&message))
        }
        Err(ConfigError::Key { message, .. }) if message.contains("unknown variant") => {
            Node::Variants(expected_list(&message))
        }
        _ => Node::Leaf,
    }
}

/// Every leaf key under `path` (the default variant's keys for enums of struct variants).
fn leaves(path: &str, out: &mut Vec<String>) {
    match probe(path) {
        Node::Section(keys) => {
            for k in keys {
                leaves(&format!("{path}.{k}"), out);
            }
        }
        Node::Variants(variants) => {
            // An enum: a variant written as a map (`model: {gas: {…}}`) has keys of its own.
            let mut any = false;
            for v in variants {
                let sub = format!("{path}.{v}");
                if let Node::Section(keys) = probe(&sub) {
                    any = true;
                    for k in keys {
                        leaves(&format!("{sub}.{k}"), out);
                    }
                }
            }
            if !any {
                out.push(path.to_owned());
            }
        }
        Node::Leaf => out.push(path.to_owned()),
    }
}

/// Values to try for a leaf of unknown type, most specific first.
const CANDIDATES: &[&str] = &[
    "true",
    "402.5",
    "[0.0, 3.0]",
    "{nozzle_lift_kg: 0.65}",
    "standard1976",
    "1",
    "20",
    "0.5",
    "2.0",
    "0.01",
    "now",
    "127.0.0.1:50001",
    "S2000001",
    "/radiosonde",
    "radiosonde_twin",
    "max",
    "null",
    "[]",
    "[[0, 75], [30000, 2]]",
    "{}",
    "default",
    "balloon",
    "standard",
    "hydrogen",
    "helium",
    "mooney_rivlin",
    "none",
    "g",
    "specific_force",
    "simulation",
    "1.0",
];

fn yaml_of(key: &str, value: &str) -> String {
    let parts: Vec<&str> = key.split('.').collect();
    let mut text = String::from("radiosonde_twin:\n  ros__parameters:\n");
    for (depth, p) in parts.iter().enumerate() {
        let indent = "  ".repeat(depth + 2);
        if depth + 1 == parts.len() {
            text.push_str(&format!("{indent}{p}: {value}\n"));
        } else {
            text.push_str(&format!("{indent}{p}:\n"));
        }
    }
    text
}

/// Keys that exist only for a variant other than the default: they come with the variant
/// named (`kind: constant`, `law: constant`, `fixed: {…}`), and that variant has no defaults
/// of its own to keep.
const VARIANT_KEYS: &[&str] = &[
    "flight.atmosphere.temperature_k",
    "flight.atmosphere.pressure_pa",
    "flight.atmosphere.density_kgpm3",
    "flight.atmosphere.viscosity_pas",
    "flight.atmosphere.gravity_mps2",
    "flight.balloon.model.fixed.diameter_m",
    "flight.balloon.model.fixed.mass_kg",
    "flight.balloon.drag.cd",
];

#[test]
fn every_leaf_key_can_be_set_alone_with_set_and_in_yaml() {
    let mut keys = Vec::new();
    for top in [
        "launch",
        "flight",
        "downlink",
        "accel_flag",
        "outputs",
        "node",
        "transports",
        "record",
        "prediction",
    ] {
        leaves(top, &mut keys);
    }
    keys.push("seed".into());
    assert!(keys.len() > 60, "only {} keys found: {keys:?}", keys.len());
    let mut failures = Vec::new();
    let mut set_with = Vec::new();
    for key in keys.iter().filter(|k| !VARIANT_KEYS.contains(&k.as_str())) {
        let mut accepted = None;
        let mut errors = Vec::new();
        for v in CANDIDATES {
            match load_str("cli", EMPTY, &[format!("{key}={v}")], None) {
                Ok(_) => {
                    accepted = Some(*v);
                    break;
                }
                Err(e) => errors.push(e.to_string()),
            }
        }
        // A sibling must never be demanded.
        if let Some(e) = errors.iter().find(|e| e.contains("missing field")) {
            failures.push(format!("--set {key}: {e}"));
            continue;
        }
        let Some(v) = accepted else {
            failures.push(format!(
                "--set {key}: no value accepted: {:?}",
                errors.last()
            ));
            continue;
        };
        // The same key alone in a YAML file.
        if let Err(e) = load_str("file.yaml", &yaml_of(key, v), &[], None) {
            failures.push(format!("{key}: {v} in YAML: {e}"));
        }
        set_with.push(format!("{key}={v}"));
    }
    println!(
        "{} leaf keys found; {} set alone with --set and in YAML ({} belong to non-default variants)",
        keys.len(),
        set_with.len(),
        VARIANT_KEYS.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_udp_feed_key_set_alone_keeps_its_siblings_defaults() {
    let loaded = load_str(
        "cli",
        EMPTY,
        &[
            "downlink.udp.decoder_json.address=127.0.0.1:50001".into(),
            "downlink.udp.payload_summary.enabled=false".into(),
        ],
        None,
    )
    .unwrap();
    let udp = &loaded.config.downlink.udp;
    assert!(udp.decoder_json.enabled);
    assert_eq!(udp.decoder_json.address, "127.0.0.1:50001");
    assert!(!udp.payload_summary.enabled);
    assert_eq!(udp.payload_summary.address, "127.0.0.1:55673");
    let file = yaml_of("downlink.udp.decoder_json.address", "\"127.0.0.1:50002\"");
    let loaded = load_str("file.yaml", &file, &[], None).unwrap();
    assert!(loaded.config.downlink.udp.decoder_json.enabled);
    assert!(loaded.config.downlink.udp.payload_summary.enabled);
}
