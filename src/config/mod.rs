//! Launch configs: ROS 2 parameter-file YAML → one validated [`LaunchConfig`].
//!
//! Raw text becomes a parameter tree ([`tree`]), overrides from `--set key=value` and
//! `--ros-args -p` are applied to the tree, and only then is it deserialised into typed
//! sections, so that every error names the dotted key and the value.

pub mod fleet;
pub mod launch;
pub mod tree;

pub use launch::LaunchSite;
pub use tree::ConfigError;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_yaml_ng::Value;

use crate::downlink::accel_flag::AccelFlagConfig;
use crate::downlink::params::DownlinkParams;
use crate::flight::FlightParams;
use crate::physics::wind::WindKind;
use crate::twin::OutputRates;

/// The node's own settings (`node:`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// Node name on the ROS graph (default: `radiosonde_twin`); `--ros-args -r __node:=` wins.
    pub name: String,
    /// Namespace of the topics (default: `/radiosonde`); `--ros-args -r __ns:=` wins.
    pub namespace: String,
    /// Pacing: a factor of real time (`1.0`), or `max` (default: `1.0`); `--speed` wins.
    pub speed: String,
    /// Stop after this many seconds of simulated time (default: none: fly to the landing and
    /// the transmission after it).
    pub duration_s: Option<f64>,
    /// Keep the node (and its transports) up after the flight has ended (landing plus
    /// `downlink.after_landing_s`) until a signal (default: `false`).
    pub keep_running_after_landing: bool,
}

impl Default for NodeParams {
    fn default() -> Self {
        Self {
            name: "radiosonde_twin".into(),
            namespace: "/radiosonde".into(),
            speed: "1.0".into(),
            duration_s: None,
            keep_running_after_landing: false,
        }
    }
}

/// DDS settings (`transports.dds`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdsParams {
    /// Publish and subscribe over DDS (default: `true`).
    pub enabled: bool,
    /// Discovery only on 127.0.0.1 (default: `true`); `ROS_AUTOMATIC_DISCOVERY_RANGE` and
    /// `ROS_LOCALHOST_ONLY` override it like in ROS 2.
    pub localhost_only: bool,
}

impl Default for DdsParams {
    fn default() -> Self {
        Self {
            enabled: true,
            localhost_only: true,
        }
    }
}

/// Zenoh settings (`transports.zenoh`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohParams {
    /// Publish and subscribe over Zenoh in rmw_zenoh's format (default: `true`).
    pub enabled: bool,
    /// TCP port the in-process peer listens on, on 127.0.0.1, connecting nowhere (`0` = pick
    /// a free one). Default `null`: like rmw_zenoh, connect to a router on port 7447 when one
    /// answers there, else listen on 127.0.0.1:7447 (README "Zenoh").
    pub listen_port: Option<u16>,
    /// A router to connect to, e.g. `tcp/192.0.2.7:7447` (default: none).
    pub router: Option<String>,
    /// A Zenoh JSON5 config file for anything else, e.g. TLS (default: none; then
    /// `ZENOH_SESSION_CONFIG_URI`). `ZENOH_CONFIG_OVERRIDE` applies last.
    pub config_file: Option<String>,
}

impl Default for ZenohParams {
    fn default() -> Self {
        Self {
            enabled: true,
            listen_port: None,
            router: None,
            config_file: None,
        }
    }
}

/// Both transports (`transports:`).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TransportParams {
    /// DDS.
    pub dds: DdsParams,
    /// Zenoh.
    pub zenoh: ZenohParams,
}

/// Recording (`record:`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordParams {
    /// Record every run (default: `true`); `--no-record` wins.
    pub enabled: bool,
    /// Folder of `<namespace>-<serial>-<start time, ms>.mcap` files, each created exclusively
    /// (default: `runs`); `--record FILE` wins.
    pub dir: String,
    /// Wall-clock seconds between flushes, which bound what a crash can lose (default: `0.5`,
    /// at most `1`).
    pub flush_interval_s: f64,
    /// Wall-clock seconds of recording in one file before it goes on in the next part,
    /// `NAME.part2.mcap` and so on (default: `14400`, 4 h, so a flight at real time stays one
    /// file; at least `10`). Bounds what the writer keeps in memory for the file's index:
    /// 654 bytes per flush with the node's channels.
    pub part_after_s: f64,
}

impl Default for RecordParams {
    fn default() -> Self {
        Self {
            enabled: true,
            dir: "runs".into(),
            flush_interval_s: 0.5,
            part_after_s: 14_400.0,
        }
    }
}

impl RecordParams {
    /// Chunks in one file: a chunk closes at every flush.
    pub fn chunks_per_file(&self) -> u64 {
        (self.part_after_s / self.flush_interval_s).ceil() as u64
    }
}

/// Landing prediction while flying (`prediction:`): the node starts an ensemble of flights
/// ([`crate::predict`]) from the flight's state and publishes what it predicts on
/// `prediction` ([`crate::node::prediction`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictionParams {
    /// Predict while flying (default: `false`; `launch-config/default.yaml` turns it on).
    pub enabled: bool,
    /// Simulated seconds between predictions (default: `600`); the first is made at this
    /// time after launch. A prediction due while the last is still being computed waits;
    /// one due while another waits replaces it (the flight is never slowed).
    pub interval_s: f64,
    /// Also predict from the state right after burst (default: `true`); that one is never
    /// replaced by a later one.
    pub at_burst: bool,
    /// Members of each ensemble (default: `8`, at least 3).
    pub runs: usize,
    /// Worker threads of the ensembles, run at the lowest scheduling priority so the flight
    /// keeps its core (default: `1`).
    pub threads: usize,
    /// Keep the flight's fluctuation models (gusts, vertical air motion, wake) in the members
    /// (default: `false`: about six times cheaper, and the landing moves little next to the
    /// forecast's error).
    pub fluctuations: bool,
    /// Scatter the burst diameter of members that have not burst yet (default: `false`; see
    /// `sondetwin predict --burst-scatter`).
    pub burst_scatter: bool,
}

impl Default for PredictionParams {
    fn default() -> Self {
        Self {
            enabled: false,
            interval_s: 600.0,
            at_burst: true,
            runs: 8,
            threads: 1,
            fluctuations: false,
            burst_scatter: false,
        }
    }
}

/// A whole launch config, validated.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaunchConfig {
    /// The one seed of the run: gusts, sensor noise (default: `1`).
    pub seed: u64,
    /// Where and when.
    pub launch: LaunchSite,
    /// Flight physics and numerics.
    pub flight: FlightParams,
    /// The simulated RS41.
    pub downlink: DownlinkParams,
    /// The acceleration limit and which acceleration it applies to.
    pub accel_flag: AccelFlagConfig,
    /// Output rates.
    pub outputs: OutputRates,
    /// The node.
    pub node: NodeParams,
    /// DDS and Zenoh.
    pub transports: TransportParams,
    /// MCAP recording.
    pub record: RecordParams,
    /// Ground stations and the radio link to them (default: none).
    pub link: crate::link::LinkParams,
    /// Landing prediction while flying.
    pub prediction: PredictionParams,
}

/// Most string elements a config may ask for (the default is 20; the paper's runs use 10).
pub const MAX_STRING_ELEMENTS: usize = 1000;

/// A launch config and where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The validated config.
    pub config: LaunchConfig,
    /// The parameter tree as run (after overrides), for the recording's metadata.
    pub tree: Value,
    /// The file, if any.
    pub path: Option<PathBuf>,
}

impl Loaded {
    /// The config as run, as ROS 2 parameter-file YAML.
    pub fn as_run_yaml(&self) -> String {
        let mut params = serde_yaml_ng::Mapping::new();
        params.insert("ros__parameters".into(), self.tree.clone());
        let mut top = serde_yaml_ng::Mapping::new();
        top.insert(tree::NODE_KEY.into(), Value::Mapping(params));
        serde_yaml_ng::to_string(&Value::Mapping(top)).unwrap_or_default()
    }
}

/// Loads a launch config file, applies `overrides` (`key.path=value`) and validates it.
/// Relative paths inside it (a wind table) are relative to the file.
pub fn load(path: &Path, overrides: &[String]) -> Result<Loaded, ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: origin.clone(),
        source,
    })?;
    let mut loaded = load_str(&origin, &text, overrides, path.parent())?;
    loaded.path = Some(path.to_owned());
    Ok(loaded)
}

/// As [`load`], from text; `base` resolves relative paths.
pub fn load_str(
    origin: &str,
    text: &str,
    overrides: &[String],
    base: Option<&Path>,
) -> Result<Loaded, ConfigError> {
    let mut tree = tree::parse_parameter_file(origin, text)?;
    for o in overrides {
        tree::apply_override(&mut tree, o)?;
    }
    let origin = if overrides.is_empty() {
        origin.to_owned()
    } else {
        format!("{origin} (with --set)")
    };
    let mut config: LaunchConfig = tree::deserialize(&origin, tree.clone())?;
    config
        .flight
        .resolve_train()
        .map_err(|e| ConfigError::Invalid {
            key: e.key,
            value: "(the list of parts)".into(),
            reason: e.reason,
        })?;
    config.validate()?;
    if config.flight.wind.kind == WindKind::Table {
        let file = config
            .flight
            .wind
            .table_file
            .clone()
            .ok_or_else(|| ConfigError::Invalid {
                key: "flight.wind.table_file".into(),
                value: "(none)".into(),
                reason:
                    "wind.kind is `table`: name a CSV file of altitude_m,u_mps,v_mps[,w_mps] rows"
                        .into(),
            })?;
        let full = base.map_or_else(|| PathBuf::from(&file), |b| b.join(&file));
        let csv = std::fs::read_to_string(&full).map_err(|e| ConfigError::Invalid {
            key: "flight.wind.table_file".into(),
            value: file.clone(),
            reason: format!("cannot read {}: {e}", full.display()),
        })?;
        config.flight.wind_table_csv = Some(csv);
    }
    Ok(Loaded {
        config,
        tree,
        path: None,
    })
}

impl LaunchConfig {
    /// Checks what serde cannot: ranges and cross-field rules. Errors name the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.launch.validate()?;
        self.link.validate().map_err(|e| ConfigError::Invalid {
            key: format!("link.{}", e.key),
            value: e.value.to_string(),
            reason: e.rule.into(),
        })?;
        self.downlink.validate().map_err(|e| ConfigError::Invalid {
            key: "downlink".into(),
            value: String::new(),
            reason: e.to_string(),
        })?;
        self.accel_flag
            .validate()
            .map_err(|e| ConfigError::Invalid {
                key: "accel_flag".into(),
                value: String::new(),
                reason: e.to_string(),
            })?;
        self.flight
            .solver
            .validate()
            .map_err(|e| ConfigError::Invalid {
                key: "flight.solver".into(),
                value: String::new(),
                reason: e.to_string(),
            })?;
        for (key, v) in [
            ("outputs.state_rate_hz", self.outputs.state_rate_hz),
            (
                "outputs.accel_sample_rate_hz",
                self.outputs.accel_sample_rate_hz,
            ),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1000.0) {
                return Err(ConfigError::Invalid {
                    key: key.into(),
                    value: v.to_string(),
                    reason: "must be within (0, 1000] Hz".into(),
                });
            }
        }
        if self
            .node
            .speed
            .parse::<crate::node::pacing::Speed>()
            .is_err()
        {
            return Err(ConfigError::Invalid {
                key: "node.speed".into(),
                value: self.node.speed.clone(),
                reason: "expected a factor > 0 (1 = real time) or `max`".into(),
            });
        }
        if let Some(d) = self.node.duration_s {
            if !(d.is_finite() && d > 0.0) {
                return Err(ConfigError::Invalid {
                    key: "node.duration_s".into(),
                    value: d.to_string(),
                    reason: "must be > 0 s".into(),
                });
            }
        }
        // Bounded before anything is built: each element adds coordinates to the solver's
        // band matrix, and 1e9 of them allocated until the machine ran out of memory.
        let elements = self.flight.string.elements
            + (self.flight.payloads.iter())
                .map(|p| p.line.elements)
                .sum::<usize>();
        if elements > MAX_STRING_ELEMENTS {
            return Err(ConfigError::Invalid {
                key: "flight.string.elements".into(),
                value: elements.to_string(),
                reason: format!("must be at most {MAX_STRING_ELEMENTS}"),
            });
        }
        let pr = &self.prediction;
        if !(pr.interval_s.is_finite() && pr.interval_s >= 1.0) {
            return Err(ConfigError::Invalid {
                key: "prediction.interval_s".into(),
                value: pr.interval_s.to_string(),
                reason: "must be a finite number of simulated seconds, at least 1".into(),
            });
        }
        for (key, v, min) in [
            ("prediction.runs", pr.runs, 3),
            ("prediction.threads", pr.threads, 1),
        ] {
            if v < min || v > 10_000 {
                return Err(ConfigError::Invalid {
                    key: key.into(),
                    value: v.to_string(),
                    reason: format!("must be within {min}..=10000"),
                });
            }
        }
        let f = self.record.flush_interval_s;
        if !(0.05..=1.0).contains(&f) {
            return Err(ConfigError::Invalid {
                key: "record.flush_interval_s".into(),
                value: f.to_string(),
                reason: "must be within [0.05, 1] s so a crash loses at most 1 s of wall time"
                    .into(),
            });
        }
        let p = self.record.part_after_s;
        // `!(p >= 10)` also refuses NaN.
        if !(p >= 10.0 && p.is_finite()) {
            return Err(ConfigError::Invalid {
                key: "record.part_after_s".into(),
                value: p.to_string(),
                reason: "must be a finite number of seconds, at least 10".into(),
            });
        }
        Ok(())
    }
}
