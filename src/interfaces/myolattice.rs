//! The project's own messages (ROS package `myolattice`, `msg/*.msg` and `srv/Reset.srv`).
//!
//! Field order and units follow the `.msg` files, whose text is embedded verbatim
//! (it is the schema rosbag2 stores).

use super::geometry_msgs::{Point, Vector3, POINT_DEF, VECTOR3_DEF};
use super::std_msgs::{Header, HEADER_DEF};
use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `myolattice/msg/ActivationCommand`.
pub const ACTIVATION_COMMAND_DEF: MsgDef = MsgDef {
    type_name: "myolattice/msg/ActivationCommand",
    definition: include_str!("../../msg/ActivationCommand.msg"),
    dependencies: &[&HEADER_DEF],
};
/// Definition of `myolattice/msg/ControlLattice`.
pub const CONTROL_LATTICE_DEF: MsgDef = MsgDef {
    type_name: "myolattice/msg/ControlLattice",
    definition: include_str!("../../msg/ControlLattice.msg"),
    dependencies: &[&HEADER_DEF, &POINT_DEF],
};
/// Definition of `myolattice/msg/FibreStates`.
pub const FIBRE_STATES_DEF: MsgDef = MsgDef {
    type_name: "myolattice/msg/FibreStates",
    definition: include_str!("../../msg/FibreStates.msg"),
    dependencies: &[&HEADER_DEF],
};
/// Definition of `myolattice/msg/MuscleState`.
pub const MUSCLE_STATE_DEF: MsgDef = MsgDef {
    type_name: "myolattice/msg/MuscleState",
    definition: include_str!("../../msg/MuscleState.msg"),
    dependencies: &[&HEADER_DEF, &VECTOR3_DEF],
};
/// Definition of `myolattice/msg/ModelInfo`.
pub const MODEL_INFO_DEF: MsgDef = MsgDef {
    type_name: "myolattice/msg/ModelInfo",
    definition: include_str!("../../msg/ModelInfo.msg"),
    dependencies: &[&HEADER_DEF],
};

/// The text of `srv/Reset.srv` (request, `---`, response).
pub const RESET_SRV_TEXT: &str = include_str!("../../srv/Reset.srv");

/// `myolattice/msg/ActivationCommand`: excitation per group, in [0, 1].
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::myolattice::ActivationCommand;
/// let cmd = ActivationCommand::uniform(0.3);
/// assert_eq!(cmd.excitation, vec![0.3]);
/// assert!(cmd.group_names.is_empty());
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ActivationCommand {
    /// stamp: time the command was issued; frame_id unused.
    pub header: Header,
    /// Group names the values refer to (may be empty: then values are in group order).
    #[serde(deserialize_with = "super::bounded::strings")]
    pub group_names: Vec<String>,
    /// Excitation per group, dimensionless, in [0, 1].
    #[serde(deserialize_with = "super::bounded::seq")]
    pub excitation: Vec<f64>,
}

impl ActivationCommand {
    /// A command that sets every group to `e`.
    pub fn uniform(e: f64) -> Self {
        Self {
            excitation: vec![e],
            ..Default::default()
        }
    }
}

/// `myolattice/msg/ControlLattice`: the deformed control lattice.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, myolattice::ControlLattice};
/// use myolattice::mechanics::MuscleState;
/// let mut s = MuscleState::default();
/// s.lattice_size = [2, 2, 1];
/// s.degrees = [1, 1, 0];
/// s.control_points = (0..4)
///     .map(|n| nalgebra::Vector3::new((n % 2) as f64, (n / 2) as f64, 0.0))
///     .collect();
/// let m = ControlLattice::from_state(&s, Time::default(), "soleus");
/// // One point per lattice node, index i + n_u * j.
/// assert_eq!(m.points.len() as u32, m.sizes.iter().product::<u32>());
/// assert_eq!((m.points[1 + 2 * 1].x, m.points[1 + 2 * 1].y), (1.0, 1.0));
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&m).unwrap();
/// let (back, _) =
///     cdr_encoding::from_bytes::<ControlLattice, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, m);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControlLattice {
    /// stamp: simulation time of the step; frame_id: model frame.
    pub header: Header,
    /// Control points per direction (n_u, n_v, n_w).
    pub sizes: [u32; 3],
    /// Degrees per direction (p_u, p_v, p_w).
    pub degrees: [u32; 3],
    /// Control points (m), index `i + n_u * (j + n_v * k)`.
    pub points: Vec<Point>,
}

/// `myolattice/msg/FibreStates`: per-fibre arrays, one entry per fibre.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, myolattice::FibreStates};
/// use myolattice::mechanics::{FibreState, MuscleState};
/// let mut s = MuscleState::default();
/// s.fibres = vec![
///     FibreState { length: 0.04, pennation: 0.3, ..Default::default() },
///     FibreState { length: f64::INFINITY, ..Default::default() },
/// ];
/// let mut m = FibreStates::from_state(&s, Time::default(), "soleus");
/// assert_eq!(m.length, vec![0.04, 0.0]); // non-finite values are published as 0
/// assert_eq!(m.pennation[0], 0.3);
/// // Refilling reuses the buffers.
/// let ptr = m.length.as_ptr();
/// m.fill_from(&s, Time::default(), "soleus");
/// assert_eq!(ptr, m.length.as_ptr());
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&m).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<FibreStates, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, m);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FibreStates {
    /// stamp: simulation time of the step; frame_id: model frame.
    pub header: Header,
    /// Fibre length (m).
    pub length: Vec<f64>,
    /// Lengthening velocity (m/s, negative = shortening).
    pub velocity: Vec<f64>,
    /// Pennation angle (rad).
    pub pennation: Vec<f64>,
    /// Excitation, [0, 1].
    pub excitation: Vec<f64>,
    /// Activation, [0, 1].
    pub activation: Vec<f64>,
    /// Active force (N).
    pub active_force: Vec<f64>,
    /// Passive force (N).
    pub passive_force: Vec<f64>,
}

/// `myolattice/msg/MuscleState`: whole-muscle state.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, myolattice::MuscleState, RosMessage};
/// use myolattice::mechanics::MuscleState as SimState;
/// let mut s = SimState::default();
/// s.step = 40;
/// s.time = 0.04;
/// s.volume_error = f64::NAN;
/// let m = MuscleState::from_state(&s, Time::from_secs_f64(s.time), "soleus");
/// assert_eq!((m.step, m.time), (40, 0.04));
/// assert_eq!(m.volume_error, 0.0); // no NaN is ever published
/// assert_eq!(m.header.stamp.as_nanos(), 40_000_000);
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&m).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<MuscleState, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, m);
/// // The `.msg` file is embedded verbatim in the schema.
/// assert!(MuscleState::schema_text().contains("float64 tendon_force"));
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MuscleState {
    /// stamp: simulation time of the step; frame_id: model frame.
    pub header: Header,
    /// Completed steps since the last reset.
    pub step: u64,
    /// Simulation time since the last reset (s).
    pub time: f64,
    /// Net force on the insertion, model frame (N).
    pub force: Vector3,
    /// Magnitude of `force` (N).
    pub tendon_force: f64,
    /// Muscle–tendon length (m).
    pub muscle_tendon_length: f64,
    /// Volume (m³).
    pub volume: f64,
    /// Rest volume (m³).
    pub rest_volume: f64,
    /// Relative volume error (V − V0)/V0.
    pub volume_error: f64,
    /// Mean fibre excitation, [0, 1].
    pub mean_excitation: f64,
    /// Mean fibre activation, [0, 1].
    pub mean_activation: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Potential energy (J).
    pub potential_energy: f64,
}

/// `myolattice/msg/ModelInfo`: model metadata (transient-local topic `model_info`).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{myolattice::ModelInfo, RosMessage};
/// let info = ModelInfo {
///     name: "soleus".into(),
///     sizes: [4, 3, 3],
///     degrees: [3, 2, 2],
///     knots_u: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
///     group_names: vec!["medial".into(), "lateral".into()],
///     ..Default::default()
/// };
/// // A clamped knot vector has n + p + 1 knots.
/// assert_eq!(info.knots_u.len() as u32, info.sizes[0] + info.degrees[0] + 1);
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&info).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<ModelInfo, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, info);
/// assert_eq!(ModelInfo::TYPE_NAME, "myolattice/msg/ModelInfo");
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// stamp: time of publication; frame_id: model frame.
    pub header: Header,
    /// Model name.
    pub name: String,
    /// Model file format version.
    pub format_version: String,
    /// File path, or "bundled:soleus".
    pub source: String,
    /// Control points per direction.
    pub sizes: [u32; 3],
    /// Degrees per direction.
    pub degrees: [u32; 3],
    /// Knot vector in u.
    pub knots_u: Vec<f64>,
    /// Knot vector in v.
    pub knots_v: Vec<f64>,
    /// Knot vector in w.
    pub knots_w: Vec<f64>,
    /// Excitation group names, in command order.
    pub group_names: Vec<String>,
    /// Group index of each fibre.
    pub fibre_group: Vec<u32>,
    /// Aponeurosis faces ("U0" … "W1").
    pub aponeuroses: Vec<String>,
    /// Rest volume (m³).
    pub rest_volume: f64,
    /// Muscle–tendon length at rest (m).
    pub rest_muscle_tendon_length: f64,
    /// Simulation time step (s).
    pub dt: f64,
    /// Publish rate of the high-rate state topics (Hz).
    pub state_rate: f64,
    /// Publish rate of the RViz markers (Hz).
    pub marker_rate: f64,
}

/// Request of service `myolattice/srv/Reset`.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::myolattice::{ResetRequest, RESET_SRV_TEXT};
/// let req = ResetRequest { clear_excitation: true };
/// // The request part of the .srv file (before `---`) declares the field.
/// let request_text = RESET_SRV_TEXT.split("---").next().unwrap();
/// assert!(request_text.contains("bool clear_excitation"));
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&req).unwrap();
/// assert_eq!(bytes, [1]); // a CDR bool is one byte
/// let (back, _) = cdr_encoding::from_bytes::<ResetRequest, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, req);
/// assert_eq!(ResetRequest::SERVICE_TYPE_NAME, "myolattice/srv/Reset");
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ResetRequest {
    /// Also set every group's excitation command to 0.
    pub clear_excitation: bool,
}

/// Response of service `myolattice/srv/Reset`.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::myolattice::{ResetResponse, RESET_SRV_TEXT};
/// let resp = ResetResponse { success: true, message: "reset".into() };
/// let response_text = RESET_SRV_TEXT.split("---").nth(1).unwrap();
/// assert!(response_text.contains("bool success") && response_text.contains("string message"));
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&resp).unwrap();
/// // bool, padding to 4, u32 length 6 ("reset" + NUL), the bytes.
/// assert_eq!(bytes.len(), 4 + 4 + 6);
/// let (back, _) = cdr_encoding::from_bytes::<ResetResponse, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, resp);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ResetResponse {
    /// Whether the muscle was reset.
    pub success: bool,
    /// Human-readable outcome.
    pub message: String,
}

impl ResetRequest {
    /// ROS service type name.
    pub const SERVICE_TYPE_NAME: &'static str = "myolattice/srv/Reset";
}

ros_message!(ActivationCommand, ACTIVATION_COMMAND_DEF);
ros_message!(ControlLattice, CONTROL_LATTICE_DEF);
ros_message!(FibreStates, FIBRE_STATES_DEF);
ros_message!(MuscleState, MUSCLE_STATE_DEF);
ros_message!(ModelInfo, MODEL_INFO_DEF);
