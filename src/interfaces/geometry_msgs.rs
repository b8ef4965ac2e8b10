//! `geometry_msgs`: Point, Vector3, Quaternion, Pose, Wrench, WrenchStamped.

use super::std_msgs::{Header, HEADER_DEF};
use super::{ros_message, MsgDef};
use nalgebra::Vector3 as NVector3;
use serde::{Deserialize, Serialize};

/// Definition of `geometry_msgs/msg/Point`.
pub const POINT_DEF: MsgDef = MsgDef {
    type_name: "geometry_msgs/msg/Point",
    definition: "float64 x\nfloat64 y\nfloat64 z\n",
    dependencies: &[],
};
/// Definition of `geometry_msgs/msg/Vector3`.
pub const VECTOR3_DEF: MsgDef = MsgDef {
    type_name: "geometry_msgs/msg/Vector3",
    definition: "float64 x\nfloat64 y\nfloat64 z\n",
    dependencies: &[],
};
/// Definition of `geometry_msgs/msg/Quaternion`.
pub const QUATERNION_DEF: MsgDef = MsgDef {
    type_name: "geometry_msgs/msg/Quaternion",
    definition: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    dependencies: &[],
};
/// Definition of `geometry_msgs/msg/Pose`.
pub const POSE_DEF: MsgDef = MsgDef {
    type_name: "geometry_msgs/msg/Pose",
    definition: "Point position\nQuaternion orientation\n",
    dependencies: &[&POINT_DEF, &QUATERNION_DEF],
};
/// Definition of `geometry_msgs/msg/Wrench`.
pub const WRENCH_DEF: MsgDef = MsgDef {
    type_name: "geometry_msgs/msg/Wrench",
    definition: "Vector3 force\nVector3 torque\n",
    dependencies: &[&VECTOR3_DEF],
};
/// Definition of `geometry_msgs/msg/WrenchStamped`.
pub const WRENCH_STAMPED_DEF: MsgDef = MsgDef {
    type_name: "geometry_msgs/msg/WrenchStamped",
    definition: "std_msgs/Header header\nWrench wrench\n",
    dependencies: &[&HEADER_DEF, &WRENCH_DEF],
};

/// `geometry_msgs/msg/Point`: a position (m).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

impl From<NVector3<f64>> for Point {
    fn from(v: NVector3<f64>) -> Self {
        Self {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

/// `geometry_msgs/msg/Vector3`: a free vector (units depend on use).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl From<NVector3<f64>> for Vector3 {
    fn from(v: NVector3<f64>) -> Self {
        Self {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

/// `geometry_msgs/msg/Quaternion` (x, y, z, w). `Default` is the identity (w = 1), as in ROS.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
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

/// `geometry_msgs/msg/Pose`: position (m) and orientation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Wrench`: force (N) and torque (N·m).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3,
    /// Torque (N·m).
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: the node's tendon force output.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

ros_message!(Point, POINT_DEF);
ros_message!(Vector3, VECTOR3_DEF);
ros_message!(Quaternion, QUATERNION_DEF);
ros_message!(Pose, POSE_DEF);
ros_message!(Wrench, WRENCH_DEF);
ros_message!(WrenchStamped, WRENCH_STAMPED_DEF);
