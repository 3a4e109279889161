//! The raw parameter tree of a launch config: ROS 2 parameter-file YAML, overrides, and typed
//! deserialisation whose errors name the key.

use serde::de::DeserializeOwned;
use serde_yaml_ng::{Mapping, Value};

/// The node name under which launch configs keep their parameters.
pub const NODE_KEY: &str = "radiosonde_twin";

/// A launch-config error. Every variant names where the problem is.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read launch config {path}: {source}")]
    Read {
        /// Path as given.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The text is not YAML.
    #[error("{origin}: not valid YAML: {source}")]
    Yaml {
        /// File name or "--set".
        origin: String,
        /// Parser error (with line and column).
        source: serde_yaml_ng::Error,
    },
    /// The YAML is not in ROS 2 parameter-file form.
    #[error(
        "{origin}: expected a ROS 2 parameter file `{NODE_KEY}: {{ros__parameters: {{…}}}}` (or `/**:`), {found}"
    )]
    Shape {
        /// File name.
        origin: String,
        /// What was found instead.
        found: String,
    },
    /// A key is unknown or has a value of the wrong type.
    #[error("{origin}: {key}: {message}")]
    Key {
        /// File name or "--set".
        origin: String,
        /// Dotted key path, e.g. `flight.solver.dt_s`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A value has the right type but is out of range.
    #[error("{key} = {value}: {reason}")]
    Invalid {
        /// Dotted key path.
        key: String,
        /// The offending value as written.
        value: String,
        /// The rule it breaks.
        reason: String,
    },
    /// A `--set key=value` argument is malformed.
    #[error("--set {arg}: {reason} (expected key.path=value, e.g. --set flight.solver.dt_s=0.05)")]
    Override {
        /// The argument.
        arg: String,
        /// Why it is malformed.
        reason: String,
    },
}

/// Parses launch-config text and returns the `ros__parameters` map.
///
/// Accepts the node's own name or the ROS 2 wildcard `/**` as the top key; when both are
/// present, the node's own entries win, as in ROS 2.
pub fn parse_parameter_file(origin: &str, text: &str) -> Result<Value, ConfigError> {
    check_bounds(origin, text)?;
    let doc: Value = serde_yaml_ng::from_str(text).map_err(|source| ConfigError::Yaml {
        origin: origin.to_owned(),
        source,
    })?;
    let Value::Mapping(top) = doc else {
        return Err(shape(origin, "but the document is not a map"));
    };
    let mut merged = Value::Mapping(Mapping::new());
    let mut found = false;
    for key in ["/**", NODE_KEY, &format!("/{NODE_KEY}")] {
        if let Some(node) = top.get(key) {
            let params = node
                .get("ros__parameters")
                .ok_or_else(|| shape(origin, &format!("but `{key}` has no `ros__parameters`")))?;
            merge(&mut merged, params.clone());
            found = true;
        }
    }
    if !found {
        let keys: Vec<String> = top.keys().map(key_text).collect();
        return Err(shape(
            origin,
            &format!("found top-level keys [{}]", keys.join(", ")),
        ));
    }
    Ok(merged)
}

/// Largest launch config (or `--set` value) read, bytes: real ones are a few kilobytes.
pub const MAX_CONFIG_BYTES: usize = 1 << 20;
/// Deepest nesting of `[`/`{` accepted, and deepest indentation in columns: the deepest real
/// key is six levels down.
pub const MAX_NESTING: usize = 64;
/// Deepest indentation accepted, in columns.
pub const MAX_INDENT: usize = 256;

/// Bounds the text before the YAML parser sees it: a document nested 100 000 deep took the
/// parser over 20 s to reject.
fn check_bounds(origin: &str, text: &str) -> Result<(), ConfigError> {
    let too = |what: String| ConfigError::Shape {
        origin: origin.to_owned(),
        found: what,
    };
    if text.len() > MAX_CONFIG_BYTES {
        return Err(too(format!(
            "but it has {} bytes (at most {MAX_CONFIG_BYTES})",
            text.len()
        )));
    }
    for (n, line) in text.lines().enumerate() {
        let indent = line.len() - line.trim_start_matches([' ', '\t']).len();
        if indent > MAX_INDENT {
            return Err(too(format!(
                "but line {} is indented {indent} columns (at most {MAX_INDENT})",
                n + 1
            )));
        }
    }
    // Flow nesting, roughly: brackets inside quotes or comments count too, which only makes
    // the bound stricter for texts no real config resembles.
    let mut depth = 0usize;
    for c in text.bytes() {
        match c {
            b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(too(format!(
                        "but it nests `[`/`{{` deeper than {MAX_NESTING} levels"
                    )));
                }
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(())
}

fn shape(origin: &str, found: &str) -> ConfigError {
    ConfigError::Shape {
        origin: origin.to_owned(),
        found: found.to_owned(),
    }
}

fn key_text(k: &Value) -> String {
    match k {
        Value::String(s) => s.clone(),
        other => serde_yaml_ng::to_string(other)
            .unwrap_or_default()
            .trim()
            .to_owned(),
    }
}

/// Deep-merges `over` into `base`: maps merge key by key, anything else replaces.
pub fn merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Mapping(b), Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(existing) => merge(existing, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// Applies `key.path=value` (the value is read as YAML, so `0.05`, `true`, `[1, 2]` and
/// `helium` all mean what they look like).
pub fn apply_override(tree: &mut Value, arg: &str) -> Result<(), ConfigError> {
    let (path, raw) = arg
        .split_once('=')
        .ok_or_else(|| override_err(arg, "no `=`"))?;
    set_dotted(tree, path.trim(), raw, arg)
}

/// Sets the value at a dotted key path, creating maps along the way.
pub fn set_dotted(tree: &mut Value, path: &str, raw: &str, arg: &str) -> Result<(), ConfigError> {
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(override_err(arg, "empty key"));
    }
    check_bounds(&format!("--set {arg}"), raw)?;
    let value: Value = serde_yaml_ng::from_str(raw).map_err(|source| ConfigError::Yaml {
        origin: format!("--set {arg}"),
        source,
    })?;
    let mut cursor = tree;
    for part in path.split('.') {
        if !matches!(cursor, Value::Mapping(_)) {
            return Err(override_err(
                arg,
                &format!("`{part}` is inside a value that is not a map"),
            ));
        }
        let Value::Mapping(map) = cursor else {
            unreachable!()
        };
        cursor = map
            .entry(Value::String(part.to_owned()))
            .or_insert(Value::Mapping(Mapping::new()));
    }
    *cursor = value;
    Ok(())
}

fn override_err(arg: &str, reason: &str) -> ConfigError {
    ConfigError::Override {
        arg: arg.to_owned(),
        reason: reason.to_owned(),
    }
}

/// Deserialises the tree into `T`; an error names the dotted key path.
pub fn deserialize<T: DeserializeOwned>(origin: &str, tree: Value) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(tree).map_err(|e| {
        let key = e.path().to_string();
        ConfigError::Key {
            origin: origin.to_owned(),
            key: if key == "." {
                "(top level)".to_owned()
            } else {
                key
            },
            message: e.into_inner().to_string(),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_nested_100k_deep_is_refused_at_once() {
        let deep = format!(
            "radiosonde_twin:\n  ros__parameters:\n    seed: {}1{}\n",
            "[".repeat(100_000),
            "]".repeat(100_000)
        );
        let t = std::time::Instant::now();
        let e = parse_parameter_file("deep.yaml", &deep)
            .unwrap_err()
            .to_string();
        assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
        assert!(
            e.contains("deep.yaml") && e.contains("deeper than 64"),
            "{e}"
        );
        let mut tree = Value::Mapping(Mapping::new());
        let e = set_dotted(&mut tree, "seed", &"{".repeat(100_000), "seed=…").unwrap_err();
        assert!(e.to_string().contains("deeper"), "{e}");
        let big = "#".repeat(MAX_CONFIG_BYTES + 1);
        let e = parse_parameter_file("big.yaml", &big)
            .unwrap_err()
            .to_string();
        assert!(e.contains("bytes"), "{e}");
    }

    #[derive(Debug, serde::Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        dt_s: f64,
    }
    #[derive(Debug, serde::Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Outer {
        solver: Inner,
    }

    #[test]
    fn unknown_key_is_named_with_its_path() {
        let tree = parse_parameter_file(
            "t.yaml",
            "radiosonde_twin:\n  ros__parameters:\n    solver: {dt_s: 0.1, dt: 3}\n",
        )
        .unwrap();
        let err = deserialize::<Outer>("t.yaml", tree)
            .unwrap_err()
            .to_string();
        assert!(err.contains("solver"), "{err}");
        assert!(err.contains("unknown field `dt`"), "{err}");
    }

    #[test]
    fn wrong_type_is_named_with_its_path() {
        let tree = parse_parameter_file(
            "t.yaml",
            "radiosonde_twin:\n  ros__parameters:\n    solver: {dt_s: fast}\n",
        )
        .unwrap();
        let err = deserialize::<Outer>("t.yaml", tree)
            .unwrap_err()
            .to_string();
        assert!(err.contains("solver.dt_s"), "{err}");
    }

    #[test]
    fn overrides_and_wildcard_merge() {
        let mut tree = parse_parameter_file(
            "t.yaml",
            "/**:\n  ros__parameters:\n    solver: {dt_s: 0.5}\nradiosonde_twin:\n  ros__parameters:\n    solver: {dt_s: 0.2}\n",
        )
        .unwrap();
        let cfg: Outer = deserialize("t", tree.clone()).unwrap();
        assert_eq!(cfg.solver.dt_s, 0.2);
        apply_override(&mut tree, "solver.dt_s=0.05").unwrap();
        let cfg: Outer = deserialize("t", tree).unwrap();
        assert_eq!(cfg.solver.dt_s, 0.05);
    }

    #[test]
    fn malformed_override_says_how_to_fix_it() {
        let mut tree = Value::Mapping(Mapping::new());
        let err = apply_override(&mut tree, "solver.dt_s")
            .unwrap_err()
            .to_string();
        assert!(err.contains("no `=`") && err.contains("e.g."), "{err}");
        let err = apply_override(&mut tree, "solver..dt_s=1")
            .unwrap_err()
            .to_string();
        assert!(err.contains("empty key"), "{err}");
    }

    #[test]
    fn not_a_parameter_file_is_rejected_with_what_was_found() {
        let err = parse_parameter_file("t.yaml", "flight: {}\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ros__parameters") && err.contains("flight"),
            "{err}"
        );
    }
}
