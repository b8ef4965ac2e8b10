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
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::geometry_msgs::Point;
/// let p = Point::from(nalgebra::Vector3::new(0.01, -0.02, 0.3));
/// assert_eq!((p.x, p.y, p.z), (0.01, -0.02, 0.3));
/// // CDR: three float64, 24 bytes, x first.
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&p).unwrap();
/// assert_eq!(bytes.len(), 24);
/// assert_eq!(&bytes[..8], &0.01f64.to_le_bytes());
/// let (back, _) = cdr_encoding::from_bytes::<Point, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, p);
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{geometry_msgs::Vector3, RosMessage};
/// let v = Vector3::from(nalgebra::Vector3::new(1.0, 2.0, 3.0));
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&v).unwrap();
/// assert_eq!(&bytes[16..24], &3.0f64.to_le_bytes()); // z last
/// let (back, _) = cdr_encoding::from_bytes::<Vector3, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, v);
/// assert_eq!(Vector3::dds_type_name(), "geometry_msgs::msg::dds_::Vector3_");
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{geometry_msgs::Quaternion, RosMessage};
/// let q = Quaternion::default();
/// let norm2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
/// assert_eq!(norm2, 1.0); // a unit quaternion
/// // The default matches the `.msg` defaults (`float64 w 1`).
/// assert!(Quaternion::DEF.definition.contains("float64 w 1"));
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&q).unwrap();
/// assert_eq!(bytes.len(), 32);
/// let (back, _) = cdr_encoding::from_bytes::<Quaternion, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, q);
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::geometry_msgs::{Point, Pose};
/// let pose = Pose { position: Point { x: 0.0, y: 0.0, z: 0.1 }, ..Default::default() };
/// assert_eq!(pose.orientation.w, 1.0); // identity orientation by default
/// // CDR: Point (24 bytes) then Quaternion (32 bytes).
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&pose).unwrap();
/// assert_eq!(bytes.len(), 24 + 32);
/// let (back, _) = cdr_encoding::from_bytes::<Pose, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, pose);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Wrench`: force (N) and torque (N·m).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::geometry_msgs::{Vector3, Wrench};
/// let w = Wrench { force: Vector3 { x: 0.0, y: 0.0, z: -250.0 }, ..Default::default() };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&w).unwrap();
/// assert_eq!(bytes.len(), 48); // two Vector3
/// assert_eq!(&bytes[16..24], &(-250.0f64).to_le_bytes());
/// let (back, _) = cdr_encoding::from_bytes::<Wrench, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, w);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3,
    /// Torque (N·m).
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: the node's tendon force output.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, geometry_msgs::WrenchStamped};
/// use myolattice::mechanics::MuscleState;
/// let mut s = MuscleState::default();
/// s.force = nalgebra::Vector3::new(1.0, -2.0, 30.0);
/// let w = WrenchStamped::from_state(&s, Time::from_secs_f64(0.01), "soleus");
/// assert_eq!((w.wrench.force.x, w.wrench.force.y, w.wrench.force.z), (1.0, -2.0, 30.0));
/// assert_eq!(w.wrench.torque.x, 0.0);
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&w).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<WrenchStamped, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, w);
/// ```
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
