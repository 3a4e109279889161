//! ROS 2 messages of the node: Rust mirrors of `msg/*.msg`, CDR encoding, REP-2016 type hashes
//! and MCAP `ros2msg` schemas. Pure: no I/O.

pub mod cdr;
pub mod definition;
pub mod radiosonde;
pub mod registry;
pub mod scene;
pub mod standard;

pub use cdr::CdrError;
pub use radiosonde::{
    FlightEvent, FlightState, FrameFlag, FrameTruth, LandingEllipse, LandingPrediction, Rs41Frame,
    StationLink, Telemetry, WindField, WindFieldError,
};
pub use registry::Registry;
pub use scene::{tf2_msgs, visualization_msgs};
pub use standard::{builtin_interfaces, geometry_msgs, rosgraph_msgs, sensor_msgs, std_msgs};

use serde::Serialize;
use serde::de::DeserializeOwned;

/// A message type with a `.msg` definition in `msg/`.
pub trait RosMessage:
    Serialize + DeserializeOwned + Clone + std::fmt::Debug + Send + Sync + 'static
{
    /// `pkg/msg/Type`, e.g. `radiosonde_msgs/msg/Telemetry`.
    const TYPE_NAME: &'static str;

    /// The REP-2016 hash, `RIHS01_<64 hex>`, computed from `msg/`.
    fn type_hash() -> String {
        Registry::project()
            .type_hash(Self::TYPE_NAME)
            .expect("every RosMessage has a definition in msg/")
    }

    /// The MCAP `ros2msg` schema text with all dependencies.
    fn schema_text() -> String {
        Registry::project()
            .schema_text(Self::TYPE_NAME)
            .expect("every RosMessage has a definition in msg/")
    }

    /// The DDS type name, `pkg::msg::dds_::Type_`.
    fn dds_type_name() -> String {
        dds_type_name(Self::TYPE_NAME)
    }

    /// CDR little endian with the 4-byte encapsulation header.
    fn to_cdr(&self) -> Vec<u8> {
        cdr::encode(self)
    }

    /// Decodes CDR (either byte order) with its encapsulation header.
    fn from_cdr(bytes: &[u8]) -> Result<Self, CdrError> {
        cdr::decode(Self::TYPE_NAME, bytes)
    }
}

/// `pkg/msg/Type` → `pkg::msg::dds_::Type_`.
pub fn dds_type_name(type_name: &str) -> String {
    let mut parts = type_name.rsplitn(2, '/');
    let name = parts.next().unwrap_or_default();
    let namespace = parts.next().unwrap_or_default().replace('/', "::");
    format!("{namespace}::dds_::{name}_")
}

macro_rules! ros_message {
    ($rust:ty, $name:literal) => {
        impl $crate::msg::RosMessage for $rust {
            const TYPE_NAME: &'static str = $name;
        }
    };
}
pub(crate) use ros_message;

#[cfg(test)]
mod tests {
    #[test]
    fn dds_type_name_mangles_like_rmw() {
        assert_eq!(
            super::dds_type_name("sensor_msgs/msg/NavSatFix"),
            "sensor_msgs::msg::dds_::NavSatFix_"
        );
    }
}
