//! `sensor_msgs`: JointState, and CompressedImage (a field of Marker).

use super::std_msgs::{Header, HEADER_DEF};
use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `sensor_msgs/msg/CompressedImage`.
pub const COMPRESSED_IMAGE_DEF: MsgDef = MsgDef {
    type_name: "sensor_msgs/msg/CompressedImage",
    definition: "std_msgs/Header header\nstring format\nuint8[] data\n",
    dependencies: &[&HEADER_DEF],
};
/// Definition of `sensor_msgs/msg/JointState`.
pub const JOINT_STATE_DEF: MsgDef = MsgDef {
    type_name: "sensor_msgs/msg/JointState",
    definition: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    dependencies: &[&HEADER_DEF],
};

/// `sensor_msgs/msg/CompressedImage` (only used empty, as Marker's texture).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::sensor_msgs::CompressedImage;
/// let empty = CompressedImage::default();
/// // Header (Time 8 + frame_id "" as u32 length 1 + NUL), format "" (4 + 1), data (u32 0).
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&empty).unwrap();
/// assert_eq!(bytes.len(), 8 + 5 + 3 + 5 + 3 + 4);
/// let img = CompressedImage { format: "png".into(), data: vec![0x89, b'P'], ..empty };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&img).unwrap();
/// let (back, _) =
///     cdr_encoding::from_bytes::<CompressedImage, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, img);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Stamp and frame.
    pub header: Header,
    /// Image format ("jpeg", "png").
    pub format: String,
    /// Compressed image bytes.
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/JointState`: joint positions (rad or m), velocities, efforts (N·m or N).
///
/// Decoding is bounded (see [`crate::interfaces::bounded`]).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{bounded::MAX_SEQUENCE_LEN, sensor_msgs::JointState};
/// let js = JointState {
///     name: vec!["ankle".into()],
///     position: vec![-0.2],
///     ..Default::default()
/// };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&js).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<JointState, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, js);
/// // A peer claiming more efforts than the cap is refused.
/// let big = JointState { effort: vec![0.0; MAX_SEQUENCE_LEN + 1], ..js };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&big).unwrap();
/// assert!(cdr_encoding::from_bytes::<JointState, byteorder::LittleEndian>(&bytes).is_err());
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    #[serde(deserialize_with = "super::bounded::strings")]
    pub name: Vec<String>,
    /// Positions (rad or m).
    #[serde(deserialize_with = "super::bounded::seq")]
    pub position: Vec<f64>,
    /// Velocities (rad/s or m/s).
    #[serde(deserialize_with = "super::bounded::seq")]
    pub velocity: Vec<f64>,
    /// Efforts (N·m or N).
    #[serde(deserialize_with = "super::bounded::seq")]
    pub effort: Vec<f64>,
}

ros_message!(CompressedImage, COMPRESSED_IMAGE_DEF);
ros_message!(JointState, JOINT_STATE_DEF);
