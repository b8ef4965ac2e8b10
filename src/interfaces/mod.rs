//! ROS 2 message types shared by the node ([`crate::ros`]) and the bag writer ([`crate::bag`]).
//!
//! Every type is a plain serde struct whose fields are in `.msg` order, so any
//! CDR serializer that follows serde's data model writes the same bytes a ROS 2
//! node would. This module does **not** depend on `ros2-client` or RustDDS: the
//! bag writer uses it without DDS.
//!
//! * The project's own messages (ROS package `myolattice`, sources in `msg/` and
//!   `srv/` at the repository root) are in [`myolattice`].
//! * The few standard types the node needs are hand-written, field for field
//!   from the Jazzy `.msg` files: [`builtin_interfaces`], [`std_msgs`],
//!   [`geometry_msgs`], [`visualization_msgs`], [`sensor_msgs`],
//!   [`diagnostic_msgs`], [`rosgraph_msgs`].
//!
//! Every message implements [`RosMessage`]: its ROS type name (`pkg/msg/Type`),
//! its DDS type name (`pkg::msg::dds_::Type_`) and its full definition in the
//! form rosbag2 stores as an MCAP schema (encoding `ros2msg`): the type's own
//! `.msg` text, then for each dependency (recursively, depth first, each once)
//! a line of 80 `=`, a line `MSG: pkg/msg/Dep` and the dependency's text.
//!
//! # CDR serialization (note for the bag writer)
//!
//! RustDDS 0.15.1 (used by ros2-client 0.12.1) serializes with the crate
//! **`cdr-encoding` 0.11.0** (`cdr_encoding::to_vec::<_, byteorder::LittleEndian>`,
//! plus `cdr-encoding-size` 0.5.1 for size hints). Use the same crate and version
//! for bag payloads: `cdr_encoding::to_vec::<T, byteorder::LittleEndian>(&msg)`
//! gives the CDR body; a rosbag2 payload is the 4-byte encapsulation header
//! `[0x00, 0x01, 0x00, 0x00]` (CDR little endian) followed by that body.
//! CDR alignment is relative to the start of the body (after the header),
//! which is what `cdr-encoding` does. [`cdr_payload_header`] returns those 4 bytes.
//!
//! # Examples
//!
//! ```
//! use myolattice::interfaces::{RosMessage, geometry_msgs::WrenchStamped};
//! assert_eq!(WrenchStamped::TYPE_NAME, "geometry_msgs/msg/WrenchStamped");
//! assert_eq!(WrenchStamped::dds_type_name(), "geometry_msgs::msg::dds_::WrenchStamped_");
//! let schema = WrenchStamped::schema_text();
//! assert!(schema.starts_with("std_msgs/Header header\nWrench wrench\n"));
//! assert!(schema.contains("\nMSG: builtin_interfaces/msg/Time\n"));
//! ```

use serde::{de::DeserializeOwned, Serialize};

pub mod bounded;
pub mod builtin_interfaces;
mod convert;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod myolattice;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod visualization_msgs;

pub use convert::{mean_activation, mean_excitation, tendon_force};

/// The line rosbag2 puts between the sections of a `ros2msg` schema (80 `=`).
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// The 4-byte CDR encapsulation header (little endian, plain CDR / XCDR1) that
/// precedes every serialized ROS 2 message in a bag or on the wire.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{cdr_payload_header, geometry_msgs::Point};
/// let p = Point { x: 1.0, y: 2.0, z: 3.0 };
/// let mut payload = cdr_payload_header().to_vec();
/// payload.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&p).unwrap());
/// // Representation id 0x0001 = CDR_LE, options 0.
/// assert_eq!(u16::from_be_bytes([payload[0], payload[1]]), 1);
/// assert_eq!(payload.len(), 4 + 24);
/// let (back, _) =
///     cdr_encoding::from_bytes::<Point, byteorder::LittleEndian>(&payload[4..]).unwrap();
/// assert_eq!(back, p);
/// ```
pub const fn cdr_payload_header() -> [u8; 4] {
    [0x00, 0x01, 0x00, 0x00]
}

/// Static description of one message type: its name, `.msg` text and direct dependencies.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{geometry_msgs::POSE_DEF, SCHEMA_SEPARATOR};
/// assert_eq!((POSE_DEF.package(), POSE_DEF.name()), ("geometry_msgs", "Pose"));
/// assert_eq!(POSE_DEF.dds_type_name(), "geometry_msgs::msg::dds_::Pose_");
/// let deps: Vec<_> = POSE_DEF.all_dependencies().iter().map(|d| d.name()).collect();
/// assert_eq!(deps, ["Point", "Quaternion"]);
/// // One separator per dependency in the rosbag2 schema text.
/// let schema = POSE_DEF.schema_text();
/// assert_eq!(schema.matches(SCHEMA_SEPARATOR).count(), deps.len());
/// assert!(schema.starts_with(POSE_DEF.definition));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct MsgDef {
    /// ROS type name, `pkg/msg/Type`.
    pub type_name: &'static str,
    /// The type's own `.msg` text (no dependency sections).
    pub definition: &'static str,
    /// Message types this one uses directly, in field order.
    pub dependencies: &'static [&'static MsgDef],
}

impl MsgDef {
    /// The ROS package part of the type name (`geometry_msgs` for `geometry_msgs/msg/Point`).
    pub fn package(&self) -> &'static str {
        self.type_name.split('/').next().unwrap_or(self.type_name)
    }

    /// The short type name (`Point` for `geometry_msgs/msg/Point`).
    pub fn name(&self) -> &'static str {
        self.type_name.rsplit('/').next().unwrap_or(self.type_name)
    }

    /// The DDS topic type name ROS 2 uses: `pkg::msg::dds_::Type_`.
    pub fn dds_type_name(&self) -> String {
        format!("{}::msg::dds_::{}_", self.package(), self.name())
    }

    /// All dependencies, recursively, depth first in field order, each once.
    pub fn all_dependencies(&self) -> Vec<&'static MsgDef> {
        fn walk(def: &MsgDef, out: &mut Vec<&'static MsgDef>, root: &str) {
            for dep in def.dependencies {
                if dep.type_name != root && !out.iter().any(|d| d.type_name == dep.type_name) {
                    out.push(dep);
                    walk(dep, out, root);
                }
            }
        }
        let mut out = Vec::new();
        walk(self, &mut out, self.type_name);
        out
    }

    /// The full definition as rosbag2 stores it in an MCAP schema (encoding `ros2msg`).
    pub fn schema_text(&self) -> String {
        let mut s = String::with_capacity(self.definition.len() + 256);
        s.push_str(self.definition.trim_end());
        s.push('\n');
        for dep in self.all_dependencies() {
            s.push_str(SCHEMA_SEPARATOR);
            s.push_str("\nMSG: ");
            s.push_str(dep.type_name);
            s.push('\n');
            s.push_str(dep.definition.trim_end());
            s.push('\n');
        }
        s
    }
}

/// A ROS 2 message type: serde struct in `.msg` field order plus its definition.
///
/// Implemented by every message in this module; generic code can encode any of them.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{cdr_payload_header, RosMessage};
/// use myolattice::interfaces::{rosgraph_msgs::Clock, std_msgs::ColorRGBA};
/// // A generic rosbag2-style encode/decode through the trait bounds.
/// fn round_trip<M: RosMessage + PartialEq + std::fmt::Debug>(m: &M) -> M {
///     let mut bytes = cdr_payload_header().to_vec();
///     bytes.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(m).unwrap());
///     cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(&bytes[4..]).unwrap().0
/// }
/// let c = ColorRGBA { r: 1.0, g: 0.5, b: 0.0, a: 1.0 };
/// assert_eq!(round_trip(&c), c);
/// assert_eq!(round_trip(&Clock::default()), Clock::default());
/// assert_eq!(Clock::TYPE_NAME, Clock::DEF.type_name);
/// ```
pub trait RosMessage: Serialize + DeserializeOwned + Default + Clone + Send + 'static {
    /// The type's static description.
    const DEF: &'static MsgDef;
    /// ROS type name, `pkg/msg/Type`.
    const TYPE_NAME: &'static str = Self::DEF.type_name;

    /// DDS topic type name, `pkg::msg::dds_::Type_`.
    fn dds_type_name() -> String {
        Self::DEF.dds_type_name()
    }

    /// Full `ros2msg` definition with dependencies (rosbag2 MCAP schema data).
    fn schema_text() -> String {
        Self::DEF.schema_text()
    }
}

/// Every message type defined in this module, for tools that list or check them.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::all_message_defs;
/// let defs = all_message_defs();
/// // Names are unique, and every dependency is itself listed.
/// let names: std::collections::BTreeSet<_> = defs.iter().map(|d| d.type_name).collect();
/// assert_eq!(names.len(), defs.len());
/// for d in &defs {
///     for dep in d.all_dependencies() {
///         assert!(names.contains(dep.type_name), "{} needs {}", d.type_name, dep.type_name);
///     }
/// }
/// ```
pub fn all_message_defs() -> Vec<&'static MsgDef> {
    vec![
        &builtin_interfaces::TIME_DEF,
        &builtin_interfaces::DURATION_DEF,
        &std_msgs::HEADER_DEF,
        &std_msgs::COLOR_RGBA_DEF,
        &std_msgs::MULTI_ARRAY_DIMENSION_DEF,
        &std_msgs::MULTI_ARRAY_LAYOUT_DEF,
        &std_msgs::FLOAT64_MULTI_ARRAY_DEF,
        &geometry_msgs::POINT_DEF,
        &geometry_msgs::VECTOR3_DEF,
        &geometry_msgs::QUATERNION_DEF,
        &geometry_msgs::POSE_DEF,
        &geometry_msgs::WRENCH_DEF,
        &geometry_msgs::WRENCH_STAMPED_DEF,
        &sensor_msgs::COMPRESSED_IMAGE_DEF,
        &sensor_msgs::JOINT_STATE_DEF,
        &visualization_msgs::UV_COORDINATE_DEF,
        &visualization_msgs::MESH_FILE_DEF,
        &visualization_msgs::MARKER_DEF,
        &visualization_msgs::MARKER_ARRAY_DEF,
        &diagnostic_msgs::KEY_VALUE_DEF,
        &diagnostic_msgs::DIAGNOSTIC_STATUS_DEF,
        &diagnostic_msgs::DIAGNOSTIC_ARRAY_DEF,
        &rosgraph_msgs::CLOCK_DEF,
        &myolattice::ACTIVATION_COMMAND_DEF,
        &myolattice::CONTROL_LATTICE_DEF,
        &myolattice::FIBRE_STATES_DEF,
        &myolattice::MUSCLE_STATE_DEF,
        &myolattice::MODEL_INFO_DEF,
    ]
}

/// Implements [`RosMessage`] for a type with a given [`MsgDef`] constant.
macro_rules! ros_message {
    ($ty:ty, $def:expr) => {
        impl $crate::interfaces::RosMessage for $ty {
            const DEF: &'static $crate::interfaces::MsgDef = &$def;
        }
    };
}
pub(crate) use ros_message;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(std_msgs::Header::TYPE_NAME, "std_msgs/msg/Header");
        assert_eq!(
            myolattice::MuscleState::dds_type_name(),
            "myolattice::msg::dds_::MuscleState_"
        );
        assert_eq!(geometry_msgs::POINT_DEF.package(), "geometry_msgs");
        assert_eq!(geometry_msgs::POINT_DEF.name(), "Point");
    }

    #[test]
    fn schema_dependencies_are_recursive_and_unique() {
        let s = visualization_msgs::MarkerArray::schema_text();
        for dep in [
            "visualization_msgs/msg/Marker",
            "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time",
            "geometry_msgs/msg/Pose",
            "geometry_msgs/msg/Point",
            "geometry_msgs/msg/Quaternion",
            "geometry_msgs/msg/Vector3",
            "std_msgs/msg/ColorRGBA",
            "builtin_interfaces/msg/Duration",
            "sensor_msgs/msg/CompressedImage",
            "visualization_msgs/msg/UVCoordinate",
            "visualization_msgs/msg/MeshFile",
        ] {
            let marker = format!("\nMSG: {dep}\n");
            assert_eq!(s.matches(&marker).count(), 1, "{dep} once in schema");
        }
        assert!(s.starts_with("Marker[] markers\n"));
        assert_eq!(s.matches(SCHEMA_SEPARATOR).count(), 12);
        // Separator lines are exactly 80 '='.
        assert!(s
            .lines()
            .filter(|l| l.starts_with('='))
            .all(|l| l.len() == 80));
    }

    #[test]
    fn own_schemas_embed_msg_files() {
        let s = myolattice::FibreStates::schema_text();
        assert!(s.contains("float64[] passive_force"));
        assert!(s.contains("MSG: std_msgs/msg/Header"));
        assert!(s.contains("MSG: builtin_interfaces/msg/Time"));
        for def in all_message_defs() {
            assert!(def.type_name.matches('/').count() == 2, "{}", def.type_name);
            assert!(!def.definition.trim().is_empty());
        }
    }
}
