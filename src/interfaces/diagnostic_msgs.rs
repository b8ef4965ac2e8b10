//! `diagnostic_msgs`: DiagnosticArray, DiagnosticStatus, KeyValue.

use super::std_msgs::{Header, HEADER_DEF};
use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `diagnostic_msgs/msg/KeyValue`.
pub const KEY_VALUE_DEF: MsgDef = MsgDef {
    type_name: "diagnostic_msgs/msg/KeyValue",
    definition: "string key\nstring value\n",
    dependencies: &[],
};
/// Definition of `diagnostic_msgs/msg/DiagnosticStatus`.
pub const DIAGNOSTIC_STATUS_DEF: MsgDef = MsgDef {
    type_name: "diagnostic_msgs/msg/DiagnosticStatus",
    definition: "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
    dependencies: &[&KEY_VALUE_DEF],
};
/// Definition of `diagnostic_msgs/msg/DiagnosticArray`.
pub const DIAGNOSTIC_ARRAY_DEF: MsgDef = MsgDef {
    type_name: "diagnostic_msgs/msg/DiagnosticArray",
    definition: "std_msgs/Header header\nDiagnosticStatus[] status\n",
    dependencies: &[&HEADER_DEF, &DIAGNOSTIC_STATUS_DEF],
};

/// `diagnostic_msgs/msg/KeyValue`: one named detail of a [`DiagnosticStatus`].
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::diagnostic_msgs::KeyValue;
/// let kv = KeyValue::new("step_time_us", 125);
/// assert_eq!((kv.key.as_str(), kv.value.as_str()), ("step_time_us", "125"));
/// // CDR: two strings, each a u32 length (including the NUL) then the bytes.
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&kv).unwrap();
/// assert_eq!(&bytes[..4], &(("step_time_us".len() + 1) as u32).to_le_bytes());
/// let (back, _) = cdr_encoding::from_bytes::<KeyValue, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, kv);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

impl KeyValue {
    /// A key/value pair from anything printable.
    pub fn new(key: impl Into<String>, value: impl std::fmt::Display) -> Self {
        Self {
            key: key.into(),
            value: value.to_string(),
        }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`: the state of one component.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::diagnostic_msgs::{DiagnosticStatus, KeyValue};
/// let st = DiagnosticStatus {
///     level: DiagnosticStatus::WARN,
///     name: "myolattice: step".into(),
///     message: "slow".into(),
///     values: vec![KeyValue::new("overruns", 3)],
///     ..Default::default()
/// };
/// assert!(DiagnosticStatus::OK < st.level && st.level < DiagnosticStatus::ERROR);
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&st).unwrap();
/// assert_eq!(bytes[0], DiagnosticStatus::WARN); // `byte level` is the first field
/// let (back, _) =
///     cdr_encoding::from_bytes::<DiagnosticStatus, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, st);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// Level: [`DiagnosticStatus::OK`], `WARN`, `ERROR` or `STALE`.
    pub level: u8,
    /// Name of the component.
    pub name: String,
    /// Summary.
    pub message: String,
    /// Hardware id.
    pub hardware_id: String,
    /// Details.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
    /// Level STALE.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`: what the node publishes on `/diagnostics`.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{diagnostic_msgs::*, RosMessage};
/// let arr = DiagnosticArray {
///     status: vec![DiagnosticStatus::default(); 2],
///     ..Default::default()
/// };
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&arr).unwrap();
/// let (back, _) =
///     cdr_encoding::from_bytes::<DiagnosticArray, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, arr);
/// // The schema embeds each dependency once, depth first.
/// let schema = DiagnosticArray::schema_text();
/// for dep in ["std_msgs/msg/Header", "diagnostic_msgs/msg/DiagnosticStatus",
///             "diagnostic_msgs/msg/KeyValue"] {
///     assert_eq!(schema.matches(&format!("\nMSG: {dep}\n")).count(), 1);
/// }
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp.
    pub header: Header,
    /// Statuses.
    pub status: Vec<DiagnosticStatus>,
}

ros_message!(KeyValue, KEY_VALUE_DEF);
ros_message!(DiagnosticStatus, DIAGNOSTIC_STATUS_DEF);
ros_message!(DiagnosticArray, DIAGNOSTIC_ARRAY_DEF);
