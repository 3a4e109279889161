//! The standard ROS 2 messages the node uses, mirroring `msg/<pkg>/msg/*.msg` field for field.

use super::ros_message;

/// `builtin_interfaces`.
pub mod builtin_interfaces {
    use serde::{Deserialize, Serialize};

    /// `builtin_interfaces/msg/Time`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Time {
        pub sec: i32,
        pub nanosec: u32,
    }

    impl Time {
        /// From seconds (floored to whole nanoseconds; negative times borrow from `sec`).
        pub fn from_secs_f64(t_s: f64) -> Self {
            let total_ns = (t_s * 1e9).floor() as i64;
            Self::from_nanos(total_ns)
        }

        /// From nanoseconds since the epoch.
        pub fn from_nanos(total_ns: i64) -> Self {
            Self {
                sec: total_ns.div_euclid(1_000_000_000) as i32,
                nanosec: total_ns.rem_euclid(1_000_000_000) as u32,
            }
        }

        /// Nanoseconds since the epoch.
        pub fn as_nanos(&self) -> i64 {
            i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
        }
    }

    /// `builtin_interfaces/msg/Duration` (zero: forever, for a marker's lifetime).
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Duration {
        pub sec: i32,
        pub nanosec: u32,
    }
}

/// `std_msgs`.
pub mod std_msgs {
    use super::builtin_interfaces::Time;
    use serde::{Deserialize, Serialize};

    /// `std_msgs/msg/Header`.
    #[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Header {
        pub stamp: Time,
        pub frame_id: String,
    }

    /// `std_msgs/msg/ColorRGBA`, each channel 0..1.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct ColorRGBA {
        pub r: f32,
        pub g: f32,
        pub b: f32,
        pub a: f32,
    }
}

/// `geometry_msgs`.
pub mod geometry_msgs {
    use serde::{Deserialize, Serialize};

    /// `geometry_msgs/msg/Point`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Point {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }

    /// `geometry_msgs/msg/Vector3`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Vector3 {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }

    /// `geometry_msgs/msg/Quaternion` (default: identity, as the `.msg` defaults say).
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct Quaternion {
        pub x: f64,
        pub y: f64,
        pub z: f64,
        pub w: f64,
    }

    impl Default for Quaternion {
        fn default() -> Self {
            Self {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }
        }
    }

    /// `geometry_msgs/msg/Pose`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Pose {
        pub position: Point,
        pub orientation: Quaternion,
    }

    /// `geometry_msgs/msg/Transform`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct Transform {
        pub translation: Vector3,
        pub rotation: Quaternion,
    }

    /// `geometry_msgs/msg/TransformStamped`: where `child_frame_id` sits in `header.frame_id`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct TransformStamped {
        pub header: super::std_msgs::Header,
        pub child_frame_id: String,
        pub transform: Transform,
    }
}

/// `rosgraph_msgs`.
pub mod rosgraph_msgs {
    use super::builtin_interfaces::Time;
    use serde::{Deserialize, Serialize};

    /// `rosgraph_msgs/msg/Clock`: what ROS 2 tools expect on `/clock`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
    pub struct Clock {
        pub clock: Time,
    }
}

/// `sensor_msgs`.
pub mod sensor_msgs {
    use super::geometry_msgs::{Quaternion, Vector3};
    use super::std_msgs::Header;
    use serde::{Deserialize, Serialize};

    /// `sensor_msgs/msg/NavSatStatus`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
    pub struct NavSatStatus {
        pub status: i8,
        pub service: u16,
    }

    impl NavSatStatus {
        pub const STATUS_UNKNOWN: i8 = -2;
        pub const STATUS_NO_FIX: i8 = -1;
        pub const STATUS_FIX: i8 = 0;
        pub const STATUS_SBAS_FIX: i8 = 1;
        pub const STATUS_GBAS_FIX: i8 = 2;
        pub const SERVICE_UNKNOWN: u16 = 0;
        pub const SERVICE_GPS: u16 = 1;
        pub const SERVICE_GLONASS: u16 = 2;
        pub const SERVICE_COMPASS: u16 = 4;
        pub const SERVICE_GALILEO: u16 = 8;
    }

    impl Default for NavSatStatus {
        fn default() -> Self {
            Self {
                status: Self::STATUS_UNKNOWN,
                service: Self::SERVICE_UNKNOWN,
            }
        }
    }

    /// `sensor_msgs/msg/NavSatFix`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct NavSatFix {
        pub header: Header,
        pub status: NavSatStatus,
        pub latitude: f64,
        pub longitude: f64,
        pub altitude: f64,
        pub position_covariance: [f64; 9],
        pub position_covariance_type: u8,
    }

    impl NavSatFix {
        pub const COVARIANCE_TYPE_UNKNOWN: u8 = 0;
        pub const COVARIANCE_TYPE_APPROXIMATED: u8 = 1;
        pub const COVARIANCE_TYPE_DIAGONAL_KNOWN: u8 = 2;
        pub const COVARIANCE_TYPE_KNOWN: u8 = 3;
    }

    /// `sensor_msgs/msg/Imu`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Imu {
        pub header: Header,
        pub orientation: Quaternion,
        pub orientation_covariance: [f64; 9],
        pub angular_velocity: Vector3,
        pub angular_velocity_covariance: [f64; 9],
        pub linear_acceleration: Vector3,
        pub linear_acceleration_covariance: [f64; 9],
    }

    /// `sensor_msgs/msg/FluidPressure` (Pa).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct FluidPressure {
        pub header: Header,
        pub fluid_pressure: f64,
        pub variance: f64,
    }

    /// `sensor_msgs/msg/Temperature` (°C).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Temperature {
        pub header: Header,
        pub temperature: f64,
        pub variance: f64,
    }

    /// `sensor_msgs/msg/RelativeHumidity` (0..1).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct RelativeHumidity {
        pub header: Header,
        pub relative_humidity: f64,
        pub variance: f64,
    }

    /// `sensor_msgs/msg/CompressedImage` (only as a marker's empty texture here).
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct CompressedImage {
        pub header: Header,
        pub format: String,
        pub data: Vec<u8>,
    }
}

ros_message!(builtin_interfaces::Time, "builtin_interfaces/msg/Time");
ros_message!(std_msgs::Header, "std_msgs/msg/Header");
ros_message!(geometry_msgs::Point, "geometry_msgs/msg/Point");
ros_message!(geometry_msgs::Vector3, "geometry_msgs/msg/Vector3");
ros_message!(geometry_msgs::Quaternion, "geometry_msgs/msg/Quaternion");
ros_message!(geometry_msgs::Pose, "geometry_msgs/msg/Pose");
ros_message!(rosgraph_msgs::Clock, "rosgraph_msgs/msg/Clock");
ros_message!(sensor_msgs::NavSatStatus, "sensor_msgs/msg/NavSatStatus");
ros_message!(sensor_msgs::NavSatFix, "sensor_msgs/msg/NavSatFix");
ros_message!(sensor_msgs::Imu, "sensor_msgs/msg/Imu");
ros_message!(sensor_msgs::FluidPressure, "sensor_msgs/msg/FluidPressure");
ros_message!(sensor_msgs::Temperature, "sensor_msgs/msg/Temperature");
ros_message!(
    sensor_msgs::RelativeHumidity,
    "sensor_msgs/msg/RelativeHumidity"
);
ros_message!(
    builtin_interfaces::Duration,
    "builtin_interfaces/msg/Duration"
);
ros_message!(std_msgs::ColorRGBA, "std_msgs/msg/ColorRGBA");
ros_message!(geometry_msgs::Transform, "geometry_msgs/msg/Transform");
ros_message!(
    geometry_msgs::TransformStamped,
    "geometry_msgs/msg/TransformStamped"
);
ros_message!(
    sensor_msgs::CompressedImage,
    "sensor_msgs/msg/CompressedImage"
);

#[cfg(test)]
mod tests {
    use super::builtin_interfaces::Time;

    #[test]
    fn time_splits_negative_and_positive_nanoseconds() {
        assert_eq!(
            Time::from_nanos(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
        assert_eq!(Time::from_secs_f64(12.5).as_nanos(), 12_500_000_000);
    }
}
