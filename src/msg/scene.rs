//! Messages that draw the train in a 3D view: TF (`tf2_msgs`) and markers
//! (`visualization_msgs`), mirroring `msg/` field for field.

use super::ros_message;

/// `tf2_msgs`.
pub mod tf2_msgs {
    use crate::msg::geometry_msgs::TransformStamped;
    use serde::{Deserialize, Serialize};

    /// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct TFMessage {
        pub transforms: Vec<TransformStamped>,
    }
}

/// `visualization_msgs`.
pub mod visualization_msgs {
    use crate::msg::builtin_interfaces::Duration;
    use crate::msg::geometry_msgs::{Point, Pose, Vector3};
    use crate::msg::sensor_msgs::CompressedImage;
    use crate::msg::std_msgs::{ColorRGBA, Header};
    use serde::{Deserialize, Serialize};

    /// `visualization_msgs/msg/UVCoordinate`.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
    pub struct UVCoordinate {
        pub u: f32,
        pub v: f32,
    }

    /// `visualization_msgs/msg/MeshFile`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct MeshFile {
        pub filename: String,
        pub data: Vec<u8>,
    }

    /// `visualization_msgs/msg/Marker`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct Marker {
        pub header: Header,
        pub ns: String,
        pub id: i32,
        #[serde(rename = "type")]
        pub type_: i32,
        pub action: i32,
        pub pose: Pose,
        pub scale: Vector3,
        pub color: ColorRGBA,
        pub lifetime: Duration,
        pub frame_locked: bool,
        pub points: Vec<Point>,
        pub colors: Vec<ColorRGBA>,
        pub texture_resource: String,
        pub texture: CompressedImage,
        pub uv_coordinates: Vec<UVCoordinate>,
        pub text: String,
        pub mesh_resource: String,
        pub mesh_file: MeshFile,
        pub mesh_use_embedded_materials: bool,
    }

    impl Marker {
        /// `type` of a box.
        pub const CUBE: i32 = 1;
        /// `type` of a sphere.
        pub const SPHERE: i32 = 2;
        /// `type` of a cylinder.
        pub const CYLINDER: i32 = 3;
        /// `type` of a line through `points`.
        pub const LINE_STRIP: i32 = 4;
        /// `type` of spheres at `points`.
        pub const SPHERE_LIST: i32 = 7;
        /// `action`: add or replace.
        pub const ADD: i32 = 0;
    }

    /// `visualization_msgs/msg/MarkerArray`.
    #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
    pub struct MarkerArray {
        pub markers: Vec<Marker>,
    }
}

ros_message!(tf2_msgs::TFMessage, "tf2_msgs/msg/TFMessage");
ros_message!(
    visualization_msgs::UVCoordinate,
    "visualization_msgs/msg/UVCoordinate"
);
ros_message!(
    visualization_msgs::MeshFile,
    "visualization_msgs/msg/MeshFile"
);
ros_message!(visualization_msgs::Marker, "visualization_msgs/msg/Marker");
ros_message!(
    visualization_msgs::MarkerArray,
    "visualization_msgs/msg/MarkerArray"
);
