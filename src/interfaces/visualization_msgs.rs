//! `visualization_msgs`: Marker and MarkerArray (with UVCoordinate and MeshFile), for RViz.

use super::builtin_interfaces::{Duration, DURATION_DEF};
use super::geometry_msgs::{Point, Pose, Vector3, POINT_DEF, POSE_DEF, VECTOR3_DEF};
use super::sensor_msgs::{CompressedImage, COMPRESSED_IMAGE_DEF};
use super::std_msgs::{ColorRGBA, Header, COLOR_RGBA_DEF, HEADER_DEF};
use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `visualization_msgs/msg/UVCoordinate`.
pub const UV_COORDINATE_DEF: MsgDef = MsgDef {
    type_name: "visualization_msgs/msg/UVCoordinate",
    definition: "float32 u\nfloat32 v\n",
    dependencies: &[],
};
/// Definition of `visualization_msgs/msg/MeshFile`.
pub const MESH_FILE_DEF: MsgDef = MsgDef {
    type_name: "visualization_msgs/msg/MeshFile",
    definition: "string filename\nuint8[] data\n",
    dependencies: &[],
};
/// Definition of `visualization_msgs/msg/Marker` (Jazzy, visualization_msgs 5.3).
pub const MARKER_DEF: MsgDef = MsgDef {
    type_name: "visualization_msgs/msg/Marker",
    definition: "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\n\
int32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\n\
int32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ARROW_STRIP=12\n\
int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\
std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n\
bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\n\
sensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
MeshFile mesh_file\nbool mesh_use_embedded_materials\n",
    dependencies: &[
        &HEADER_DEF,
        &POSE_DEF,
        &VECTOR3_DEF,
        &COLOR_RGBA_DEF,
        &DURATION_DEF,
        &POINT_DEF,
        &COMPRESSED_IMAGE_DEF,
        &UV_COORDINATE_DEF,
        &MESH_FILE_DEF,
    ],
};
/// Definition of `visualization_msgs/msg/MarkerArray`.
pub const MARKER_ARRAY_DEF: MsgDef = MsgDef {
    type_name: "visualization_msgs/msg/MarkerArray",
    definition: "Marker[] markers\n",
    dependencies: &[&MARKER_DEF],
};

/// `visualization_msgs/msg/UVCoordinate`: a texture coordinate.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::visualization_msgs::UVCoordinate;
/// let uv = UVCoordinate { u: 0.25, v: 1.0 };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&uv).unwrap();
/// assert_eq!(bytes.len(), 8); // two float32
/// let (back, _) = cdr_encoding::from_bytes::<UVCoordinate, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, uv);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile`: a mesh embedded in a [`Marker`].
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::visualization_msgs::MeshFile;
/// let mesh = MeshFile { filename: "a.stl".into(), data: b"solid a".to_vec() };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&mesh).unwrap();
/// // The byte sequence is the tail: u32 length then the bytes.
/// assert!(bytes.ends_with(b"solid a"));
/// let (back, _) = cdr_encoding::from_bytes::<MeshFile, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, mesh);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// File contents.
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker`: one RViz primitive.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{geometry_msgs::Point, visualization_msgs::Marker, RosMessage};
/// let fibre = Marker {
///     ns: "fibres".into(),
///     type_: Marker::LINE_STRIP,
///     action: Marker::ADD,
///     points: vec![Point::default(), Point { x: 0.0, y: 0.0, z: 0.05 }],
///     ..Default::default()
/// };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&fibre).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<Marker, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, fibre);
/// // The constants match the ones declared in the `.msg` text.
/// let def = Marker::DEF.definition;
/// assert!(def.contains(&format!("int32 LINE_STRIP={}", Marker::LINE_STRIP)));
/// assert!(def.contains(&format!("int32 DELETEALL={}", Marker::DELETEALL)));
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace (with id, identifies the marker).
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Kind, e.g. [`Marker::LINE_STRIP`].
    #[serde(rename = "type")]
    pub type_: i32,
    /// [`Marker::ADD`], [`Marker::DELETE`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// Pose of the marker frame (m).
    pub pose: Pose,
    /// Scale (m); for line strips x is the line width.
    pub scale: Vector3,
    /// Colour used when `colors` is empty.
    pub color: ColorRGBA,
    /// How long the marker lasts (0 = forever).
    pub lifetime: Duration,
    /// Whether the marker follows its frame.
    pub frame_locked: bool,
    /// Points (m) for line strips, lists and point clouds.
    pub points: Vec<Point>,
    /// Per-point colours.
    pub colors: Vec<ColorRGBA>,
    /// Texture resource URI.
    pub texture_resource: String,
    /// Texture image.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text for TEXT_VIEW_FACING.
    pub text: String,
    /// Mesh resource URI.
    pub mesh_resource: String,
    /// Embedded mesh file.
    pub mesh_file: MeshFile,
    /// Whether to use the mesh's embedded materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// Arrow.
    pub const ARROW: i32 = 0;
    /// Cube.
    pub const CUBE: i32 = 1;
    /// Sphere.
    pub const SPHERE: i32 = 2;
    /// Cylinder.
    pub const CYLINDER: i32 = 3;
    /// Line strip.
    pub const LINE_STRIP: i32 = 4;
    /// Line list.
    pub const LINE_LIST: i32 = 5;
    /// Cube list.
    pub const CUBE_LIST: i32 = 6;
    /// Sphere list.
    pub const SPHERE_LIST: i32 = 7;
    /// Points.
    pub const POINTS: i32 = 8;
    /// Text facing the view.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// Mesh resource.
    pub const MESH_RESOURCE: i32 = 10;
    /// Triangle list.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Arrow strip.
    pub const ARROW_STRIP: i32 = 12;
    /// Add or modify.
    pub const ADD: i32 = 0;
    /// Same as ADD.
    pub const MODIFY: i32 = 0;
    /// Delete one marker.
    pub const DELETE: i32 = 2;
    /// Delete all markers.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`: the markers the node publishes together.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::visualization_msgs::{Marker, MarkerArray};
/// let clear = MarkerArray {
///     markers: vec![Marker { action: Marker::DELETEALL, ..Default::default() }],
/// };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&clear).unwrap();
/// assert_eq!(&bytes[..4], &1u32.to_le_bytes()); // sequence length first
/// let (back, _) = cdr_encoding::from_bytes::<MarkerArray, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, clear);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

ros_message!(UVCoordinate, UV_COORDINATE_DEF);
ros_message!(MeshFile, MESH_FILE_DEF);
ros_message!(Marker, MARKER_DEF);
ros_message!(MarkerArray, MARKER_ARRAY_DEF);
