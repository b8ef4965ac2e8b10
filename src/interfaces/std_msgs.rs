//! `std_msgs`: Header, ColorRGBA and Float64MultiArray (with its layout types).

use super::builtin_interfaces::{Time, TIME_DEF};
use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `std_msgs/msg/Header`.
pub const HEADER_DEF: MsgDef = MsgDef {
    type_name: "std_msgs/msg/Header",
    definition: "builtin_interfaces/Time stamp\nstring frame_id\n",
    dependencies: &[&TIME_DEF],
};
/// Definition of `std_msgs/msg/ColorRGBA`.
pub const COLOR_RGBA_DEF: MsgDef = MsgDef {
    type_name: "std_msgs/msg/ColorRGBA",
    definition: "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    dependencies: &[],
};
/// Definition of `std_msgs/msg/MultiArrayDimension`.
pub const MULTI_ARRAY_DIMENSION_DEF: MsgDef = MsgDef {
    type_name: "std_msgs/msg/MultiArrayDimension",
    definition: "string label\nuint32 size\nuint32 stride\n",
    dependencies: &[],
};
/// Definition of `std_msgs/msg/MultiArrayLayout`.
pub const MULTI_ARRAY_LAYOUT_DEF: MsgDef = MsgDef {
    type_name: "std_msgs/msg/MultiArrayLayout",
    definition: "MultiArrayDimension[] dim\nuint32 data_offset\n",
    dependencies: &[&MULTI_ARRAY_DIMENSION_DEF],
};
/// Definition of `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY_DEF: MsgDef = MsgDef {
    type_name: "std_msgs/msg/Float64MultiArray",
    definition: "MultiArrayLayout layout\nfloat64[] data\n",
    dependencies: &[&MULTI_ARRAY_LAYOUT_DEF],
};

/// `std_msgs/msg/Header`: timestamp and coordinate frame of a stamped message.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, std_msgs::Header};
/// let h = Header::new(Time::from_secs_f64(0.5), "soleus");
/// assert_eq!(h.frame_id, "soleus");
/// // CDR: Time (8 bytes), then the frame as u32 length (with NUL) and bytes.
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&h).unwrap();
/// assert_eq!(bytes.len(), 8 + 4 + "soleus".len() + 1);
/// let (back, _) = cdr_encoding::from_bytes::<Header, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, h);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Coordinate frame the data is expressed in.
    #[serde(deserialize_with = "super::bounded::string")]
    pub frame_id: String,
}

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Self {
            stamp,
            frame_id: frame_id.into(),
        }
    }

    /// Sets stamp and frame without reallocating when the frame is unchanged.
    pub fn set(&mut self, stamp: Time, frame_id: &str) {
        self.stamp = stamp;
        if self.frame_id != frame_id {
            self.frame_id.clear();
            self.frame_id.push_str(frame_id);
        }
    }
}

/// `std_msgs/msg/ColorRGBA`: a colour, each channel in [0, 1].
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::std_msgs::ColorRGBA;
/// let red = ColorRGBA { r: 1.0, g: 0.0, b: 0.0, a: 0.8 };
/// // CDR: four float32, 16 bytes.
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&red).unwrap();
/// assert_eq!(bytes.len(), 16);
/// assert_eq!(&bytes[12..], &0.8f32.to_le_bytes());
/// let (back, _) = cdr_encoding::from_bytes::<ColorRGBA, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, red);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    /// Red, [0, 1].
    pub r: f32,
    /// Green, [0, 1].
    pub g: f32,
    /// Blue, [0, 1].
    pub b: f32,
    /// Alpha (opacity), [0, 1].
    pub a: f32,
}

/// `std_msgs/msg/MultiArrayDimension`: one dimension of a multi-array layout.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::std_msgs::MultiArrayDimension;
/// // A 3 x 4 row-major matrix: the outer stride is the element count.
/// let rows = MultiArrayDimension { label: "rows".into(), size: 3, stride: 3 * 4 };
/// let cols = MultiArrayDimension { label: "cols".into(), size: 4, stride: 4 };
/// assert_eq!(rows.stride, rows.size * cols.stride);
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&rows).unwrap();
/// let (back, _) =
///     cdr_encoding::from_bytes::<MultiArrayDimension, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, rows);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label of the dimension.
    #[serde(deserialize_with = "super::bounded::string")]
    pub label: String,
    /// Size of the dimension.
    pub size: u32,
    /// Stride of the dimension.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`: the dimensions and offset of a multi-array.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::std_msgs::{MultiArrayDimension, MultiArrayLayout};
/// let layout = MultiArrayLayout {
///     dim: vec![MultiArrayDimension { label: "groups".into(), size: 2, stride: 2 }],
///     data_offset: 1,
/// };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&layout).unwrap();
/// let (back, _) =
///     cdr_encoding::from_bytes::<MultiArrayLayout, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, layout);
/// // An empty layout is a u32 0 (no dims) and a u32 offset.
/// let empty = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&MultiArrayLayout::default());
/// assert_eq!(empty.unwrap(), [0u8; 8]);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions, outermost first.
    #[serde(deserialize_with = "super::bounded::seq")]
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of data.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`: the quick `ros2 topic pub` form of an activation command.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::std_msgs::Float64MultiArray;
/// let m = Float64MultiArray { data: vec![0.2, 0.7], ..Default::default() };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&m).unwrap();
/// // layout (8 bytes), u32 count 2, then the doubles aligned to 8 at offset 16.
/// assert_eq!(bytes.len(), 16 + 2 * 8);
/// assert_eq!(&bytes[24..], &0.7f64.to_le_bytes());
/// let (back, _) =
///     cdr_encoding::from_bytes::<Float64MultiArray, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, m);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout (ignored by the node except for data_offset).
    pub layout: MultiArrayLayout,
    /// Values.
    #[serde(deserialize_with = "super::bounded::seq")]
    pub data: Vec<f64>,
}

ros_message!(Header, HEADER_DEF);
ros_message!(ColorRGBA, COLOR_RGBA_DEF);
ros_message!(MultiArrayDimension, MULTI_ARRAY_DIMENSION_DEF);
ros_message!(MultiArrayLayout, MULTI_ARRAY_LAYOUT_DEF);
ros_message!(Float64MultiArray, FLOAT64_MULTI_ARRAY_DEF);
