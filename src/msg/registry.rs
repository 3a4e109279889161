//! The project's message definitions (embedded from `msg/`), their REP-2016 type descriptions,
//! RIHS01 hashes and MCAP `ros2msg` schema texts.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::OnceLock;

use sha2::{Digest, Sha256};

use super::definition::{Arity, BaseType, DefinitionError, MessageDefinition, Primitive};

macro_rules! msg_file {
    ($pkg:literal, $name:literal) => {
        (
            concat!($pkg, "/msg/", $name),
            include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/msg/",
                $pkg,
                "/msg/",
                $name,
                ".msg"
            )),
        )
    };
}

/// Every `.msg` in `msg/`, as (`pkg/msg/Type`, text). `msg/` is the single source.
pub const MSG_FILES: &[(&str, &str)] = &[
    msg_file!("builtin_interfaces", "Time"),
    msg_file!("std_msgs", "Header"),
    msg_file!("geometry_msgs", "Point"),
    msg_file!("geometry_msgs", "Quaternion"),
    msg_file!("geometry_msgs", "Vector3"),
    msg_file!("geometry_msgs", "Pose"),
    msg_file!("rosgraph_msgs", "Clock"),
    msg_file!("sensor_msgs", "NavSatStatus"),
    msg_file!("sensor_msgs", "NavSatFix"),
    msg_file!("sensor_msgs", "Imu"),
    msg_file!("sensor_msgs", "FluidPressure"),
    msg_file!("sensor_msgs", "Temperature"),
    msg_file!("sensor_msgs", "RelativeHumidity"),
    msg_file!("builtin_interfaces", "Duration"),
    msg_file!("std_msgs", "ColorRGBA"),
    msg_file!("geometry_msgs", "Transform"),
    msg_file!("geometry_msgs", "TransformStamped"),
    msg_file!("tf2_msgs", "TFMessage"),
    msg_file!("sensor_msgs", "CompressedImage"),
    msg_file!("visualization_msgs", "UVCoordinate"),
    msg_file!("visualization_msgs", "MeshFile"),
    msg_file!("visualization_msgs", "Marker"),
    msg_file!("visualization_msgs", "MarkerArray"),
    msg_file!("radiosonde_msgs", "StationLink"),
    msg_file!("radiosonde_msgs", "Telemetry"),
    msg_file!("radiosonde_msgs", "Rs41Frame"),
    msg_file!("radiosonde_msgs", "FlightState"),
    msg_file!("radiosonde_msgs", "FlightEvent"),
    msg_file!("radiosonde_msgs", "WindField"),
    msg_file!("radiosonde_msgs", "FrameTruth"),
    msg_file!("radiosonde_msgs", "FrameFlag"),
    msg_file!("radiosonde_msgs", "LandingEllipse"),
    msg_file!("radiosonde_msgs", "LandingPrediction"),
];

/// A set of parsed definitions closed under reference.
#[derive(Debug, Clone)]
pub struct Registry {
    texts: BTreeMap<String, String>,
    definitions: BTreeMap<String, MessageDefinition>,
}

impl Registry {
    /// Parses `files` (`pkg/msg/Type`, text) and checks every reference resolves.
    pub fn new<'a>(
        files: impl IntoIterator<Item = (&'a str, &'a str)>,
    ) -> Result<Self, DefinitionError> {
        let mut texts = BTreeMap::new();
        let mut definitions = BTreeMap::new();
        for (name, text) in files {
            definitions.insert(name.to_owned(), MessageDefinition::parse(name, text)?);
            texts.insert(name.to_owned(), text.to_owned());
        }
        for def in definitions.values() {
            for field in &def.fields {
                if let BaseType::Nested(n) = &field.base
                    && !definitions.contains_key(n)
                {
                    return Err(DefinitionError::UnknownType {
                        from: def.type_name.clone(),
                        field: field.name.clone(),
                        referenced: n.clone(),
                    });
                }
            }
        }
        Ok(Self { texts, definitions })
    }

    /// The registry of `msg/`, parsed once.
    pub fn project() -> &'static Registry {
        static REGISTRY: OnceLock<Registry> = OnceLock::new();
        REGISTRY.get_or_init(|| {
            // Tests parse every file, so this cannot fail in a built binary.
            Registry::new(MSG_FILES.iter().copied()).expect("msg/ definitions parse")
        })
    }

    /// The definition of `type_name` (`pkg/msg/Type`).
    pub fn definition(&self, type_name: &str) -> Option<&MessageDefinition> {
        self.definitions.get(type_name)
    }

    /// All type names, sorted.
    pub fn type_names(&self) -> impl Iterator<Item = &str> {
        self.definitions.keys().map(String::as_str)
    }

    /// Every type `type_name` references, directly or not, in depth-first order of first use.
    pub fn dependencies(&self, type_name: &str) -> Vec<&str> {
        let mut seen = BTreeSet::new();
        let mut order = Vec::new();
        self.visit(type_name, &mut seen, &mut order);
        order
    }

    fn visit<'s>(
        &'s self,
        type_name: &str,
        seen: &mut BTreeSet<&'s str>,
        order: &mut Vec<&'s str>,
    ) {
        let Some(def) = self.definitions.get(type_name) else {
            return;
        };
        for nested in def.nested_types() {
            if seen.insert(nested) {
                order.push(nested);
                self.visit(nested, seen, order);
            }
        }
    }

    /// The canonical JSON of REP-2016's hashable type description: the type, then every
    /// referenced type sorted by name; `default_value` left out; Python `json.dumps`
    /// separators `", "` and `": "`.
    pub fn hashable_json(&self, type_name: &str) -> Option<String> {
        let def = self.definitions.get(type_name)?;
        let mut refs: Vec<&str> = self.dependencies(type_name);
        refs.sort_unstable();
        let mut out = String::from("{\"type_description\": ");
        write_individual(def, &mut out);
        out.push_str(", \"referenced_type_descriptions\": [");
        for (i, r) in refs.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            write_individual(&self.definitions[*r], &mut out);
        }
        out.push_str("]}");
        Some(out)
    }

    /// `RIHS01_` + lowercase hex SHA-256 of [`Self::hashable_json`].
    pub fn type_hash(&self, type_name: &str) -> Option<String> {
        let digest = Sha256::digest(self.hashable_json(type_name)?.as_bytes());
        let mut hash = String::with_capacity(71);
        hash.push_str("RIHS01_");
        for b in digest {
            hash.push_str(&format!("{b:02x}"));
        }
        Some(hash)
    }

    /// MCAP `ros2msg` schema: the root text, then each dependency once, each after a line of
    /// 80 `=` and a line `MSG: pkg/Type`.
    pub fn schema_text(&self, type_name: &str) -> Option<String> {
        let mut out = self.texts.get(type_name)?.trim_end().to_owned();
        out.push('\n');
        for dep in self.dependencies(type_name) {
            out.push_str(&"=".repeat(80));
            out.push_str("\nMSG: ");
            out.push_str(&dep.replacen("/msg/", "/", 1));
            out.push('\n');
            out.push_str(self.texts[dep].trim_end());
            out.push('\n');
        }
        Some(out)
    }
}

/// `type_description_interfaces/msg/FieldType` ids.
fn type_id(base: &BaseType, arity: Arity) -> (u8, u64, u64) {
    let (scalar, string_capacity) = match base {
        BaseType::Nested(_) => (1, 0),
        BaseType::Primitive(p) => match p {
            Primitive::Int8 => (2, 0),
            Primitive::Uint8 | Primitive::Char => (3, 0),
            Primitive::Int16 => (4, 0),
            Primitive::Uint16 => (5, 0),
            Primitive::Int32 => (6, 0),
            Primitive::Uint32 => (7, 0),
            Primitive::Int64 => (8, 0),
            Primitive::Uint64 => (9, 0),
            Primitive::Float32 => (10, 0),
            Primitive::Float64 => (11, 0),
            Primitive::Bool => (15, 0),
            Primitive::Byte => (16, 0),
            Primitive::String(None) => (17, 0),
            Primitive::WString(None) => (18, 0),
            Primitive::String(Some(n)) => (21, *n),
            Primitive::WString(Some(n)) => (22, *n),
        },
    };
    match arity {
        Arity::Single => (scalar, 0, string_capacity),
        Arity::Array(n) => (scalar + 48, n, string_capacity),
        Arity::BoundedSequence(n) => (scalar + 96, n, string_capacity),
        Arity::Sequence => (scalar + 144, 0, string_capacity),
    }
}

fn write_individual(def: &MessageDefinition, out: &mut String) {
    out.push_str("{\"type_name\": ");
    write_json_string(&def.type_name, out);
    out.push_str(", \"fields\": [");
    for (i, f) in def.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let (id, capacity, string_capacity) = type_id(&f.base, f.arity);
        let nested = match &f.base {
            BaseType::Nested(n) => n.as_str(),
            BaseType::Primitive(_) => "",
        };
        out.push_str("{\"name\": ");
        write_json_string(&f.name, out);
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \
             \"string_capacity\": {string_capacity}, \"nested_type_name\": "
        ));
        write_json_string(nested, out);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// JSON string as Python's `json.dumps(ensure_ascii=True)` writes it.
fn write_json_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{08}' => out.push_str("\\b"),
            '\u{0c}' => out.push_str("\\f"),
            c if c.is_ascii() && (c as u32) >= 0x20 => out.push(c),
            c => {
                let mut units = [0u16; 2];
                for unit in c.encode_utf16(&mut units) {
                    out.push_str(&format!("\\u{unit:04x}"));
                }
            }
        }
    }
    out.push('"');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_project_file_parses_and_resolves() {
        let r = Registry::new(MSG_FILES.iter().copied()).unwrap();
        assert_eq!(r.type_names().count(), MSG_FILES.len());
    }

    #[test]
    fn unknown_reference_is_an_error() {
        let err = Registry::new([("p/msg/A", "Missing m\n")]).unwrap_err();
        assert!(matches!(err, DefinitionError::UnknownType { .. }), "{err}");
    }

    #[test]
    fn schema_lists_each_dependency_once_in_first_use_order() {
        let schema = Registry::project()
            .schema_text("sensor_msgs/msg/NavSatFix")
            .unwrap();
        let deps: Vec<&str> = schema
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(
            deps,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "sensor_msgs/NavSatStatus"
            ]
        );
        assert_eq!(schema.lines().filter(|l| *l == "=".repeat(80)).count(), 3);
    }
}
