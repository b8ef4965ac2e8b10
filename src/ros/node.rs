//! The running node: DDS entities, the 1 kHz real-time loop, services, diagnostics.

use super::args::{ParamValue, RosArgs, RosArgsError};
use super::backend::{load_backend, model_info, BackendError, BackendSpec, MuscleBackend};
use super::input::{ActivationInput, InputConfig};
use super::kinematics::{KinematicConfig, KinematicInput};
use super::muscles::{MusclesFile, MusclesFileError};
use super::qos;
use super::settings::{self, demo_excitation, Settings};
use crate::interfaces::builtin_interfaces::Time;
use crate::interfaces::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::interfaces::geometry_msgs::WrenchStamped;
use crate::interfaces::myolattice::{
    ActivationCommand, ControlLattice, FibreStates, ModelInfo, MuscleState, ResetRequest,
    ResetResponse,
};
use crate::interfaces::rosgraph_msgs::Clock;
use crate::interfaces::sensor_msgs::JointState;
use crate::interfaces::std_msgs::Float64MultiArray;
use crate::interfaces::visualization_msgs::MarkerArray;
use crate::interfaces::RosMessage;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions as RosNodeOptions, ParameterValue,
    Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName, Subscription,
};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

impl ros2_client::Message for ResetRequest {}
impl ros2_client::Message for ResetResponse {}

/// Errors that stop the node from starting.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Bad `--ros-args`.
    #[error(transparent)]
    Args(#[from] RosArgsError),
    /// Bad parameter value.
    #[error("parameter: {0}")]
    Parameter(String),
    /// Bad environment variable.
    #[error("environment variable {name}={value:?}: {reason}")]
    Env {
        /// Variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// The muscle could not be built.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// DDS entity creation failed.
    #[error("DDS: {0}")]
    Dds(String),
    /// Shared memory could not be set up.
    #[error("shared memory: {0}")]
    Shm(String),
    /// The muscles file is wrong.
    #[error(transparent)]
    Muscles(#[from] MusclesFileError),
    /// Another node with this node's fully qualified name is on the graph (`name_collision:=refuse`).
    #[error("another node named {name} is already on the graph ({other}); refusing to start (name_collision:=refuse); pick another name with -r __node:=NAME or __ns:=NS")]
    NameCollision {
        /// This node's fully qualified name.
        name: String,
        /// What was seen.
        other: String,
    },
    /// The node stopped cleanly after persistent numerical faults.
    #[error("numerical fault: {0}")]
    Fault(String),
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

/// What `myolattice node` was asked to do.
#[derive(Debug, Clone, Default)]
pub struct NodeRunOptions {
    /// Model and mechanics config (one muscle).
    pub backend: BackendSpec,
    /// A muscles file listing several muscles (instead of `backend`'s model and config).
    pub muscles: Option<std::path::PathBuf>,
    /// Start with the demo pattern on (same as `-p demo:=true`).
    pub demo: bool,
    /// Parsed `--ros-args`.
    pub ros_args: RosArgs,
    /// Stop after this many seconds of wall time (tests, benchmarks).
    pub duration: Option<f64>,
}

/// DDS discovery settings from the ROS environment variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DiscoveryConfig {
    /// ROS_DOMAIN_ID (default 0).
    pub domain_id: u16,
    /// Restrict the participant to the loopback interface.
    pub localhost_only: bool,
}

/// Reads ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_LOCALHOST_ONLY through `get`.
///
/// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `OFF`, which on this node also means
/// loopback only) or `ROS_LOCALHOST_ONLY=1` restrict the participant to 127.0.0.1;
/// `SUBNET` or unset mean all interfaces (ROS's default).
pub fn discovery_from_env(
    get: impl Fn(&str) -> Option<String>,
) -> Result<DiscoveryConfig, NodeError> {
    let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
        None => 0,
        Some(s) if s.is_empty() => 0,
        Some(s) => match s.parse::<u16>() {
            Ok(d) if d <= 232 => d,
            _ => {
                return Err(NodeError::Env {
                    name: "ROS_DOMAIN_ID",
                    value: s,
                    reason: "must be an integer in [0, 232]".into(),
                })
            }
        },
    };
    let range = get("ROS_AUTOMATIC_DISCOVERY_RANGE").map(|s| s.trim().to_ascii_uppercase());
    let localhost_only = match range.as_deref() {
        Some("LOCALHOST") | Some("OFF") => true,
        Some("SUBNET") | Some("SYSTEM_DEFAULT") | Some("") | None => {
            get("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1")
        }
        Some(other) => {
            return Err(NodeError::Env {
                name: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                value: other.to_string(),
                reason: "must be LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT".into(),
            })
        }
    };
    Ok(DiscoveryConfig {
        domain_id,
        localhost_only,
    })
}

fn to_ros(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(x) => ParameterValue::Double(*x),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::BoolArray(a) => ParameterValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => ParameterValue::StringArray(a.clone()),
    }
}

fn from_ros(v: &ParameterValue) -> Option<ParamValue> {
    Some(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(x) => ParamValue::Double(*x),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::BooleanArray(a) => ParamValue::BoolArray(a.clone()),
        ParameterValue::IntegerArray(a) => ParamValue::IntegerArray(a.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        ParameterValue::StringArray(a) => ParamValue::StringArray(a.clone()),
        _ => return None,
    })
}

const P_STATE: usize = 0;
const P_WRENCH: usize = 1;
const P_FIBRES: usize = 2;
const P_LATTICE: usize = 3;
const P_MARKERS: usize = 4;
const P_DIAG: usize = 5;

/// Steps between publications for a rate (Hz) at step `dt` (s); 0 = never.
pub fn steps_per_publish(rate: f64, dt: f64) -> u64 {
    if rate.is_nan() || dt.is_nan() || rate <= 0.0 || dt <= 0.0 {
        return 0;
    }
    ((1.0 / (rate * dt)).round() as u64).max(1)
}

/// Resolved names of every endpoint (after namespace and remaps).
#[derive(Debug, Clone, PartialEq)]
pub struct Endpoints {
    /// `activation`.
    pub activation: String,
    /// `activation_array`.
    pub activation_array: String,
    /// `muscle_state`.
    pub muscle_state: String,
    /// `tendon_force`.
    pub tendon_force: String,
    /// `fibre_states`.
    pub fibre_states: String,
    /// `control_lattice`.
    pub control_lattice: String,
    /// `markers`.
    pub markers: String,
    /// `model_info`.
    pub model_info: String,
    /// `muscle_tendon_length` (direct kinematic input).
    pub muscle_tendon_length: String,
    /// `joint_torques` (sensor_msgs/JointState efforts).
    pub joint_torques: String,
    /// `joint_states` (shared by every muscle of the node).
    pub joint_states: String,
    /// `/diagnostics`.
    pub diagnostics: String,
    /// `/clock`.
    pub clock: String,
    /// `~/reset`.
    pub reset: String,
}

impl Endpoints {
    /// Resolves every endpoint name for a node with one muscle.
    pub fn resolve(ra: &RosArgs, id: &super::args::NodeIdentity) -> Result<Self, RosArgsError> {
        Self::resolve_for(ra, id, None)
    }

    /// Resolves every endpoint name of one muscle; `muscle` = its name in a muscles file,
    /// whose topics then live under `<muscle>/`.
    pub fn resolve_for(
        ra: &RosArgs,
        id: &super::args::NodeIdentity,
        muscle: Option<&str>,
    ) -> Result<Self, RosArgsError> {
        let r = |n: &str| ra.resolve_topic(n, id);
        let m = |n: &str| match muscle {
            Some(name) => ra.resolve_topic(&format!("{name}/{n}"), id),
            None => ra.resolve_topic(n, id),
        };
        Ok(Self {
            activation: m("activation")?,
            activation_array: m("activation_array")?,
            muscle_state: m("muscle_state")?,
            tendon_force: m("tendon_force")?,
            fibre_states: m("fibre_states")?,
            control_lattice: m("control_lattice")?,
            markers: m("markers")?,
            model_info: m("model_info")?,
            muscle_tendon_length: m("muscle_tendon_length")?,
            joint_torques: m("joint_torques")?,
            joint_states: r("joint_states")?,
            diagnostics: r("/diagnostics")?,
            clock: r("/clock")?,
            reset: r("~/reset")?,
        })
    }
}

/// Per-muscle counters, reported on /diagnostics and in the status line.
#[derive(Debug, Clone, Copy, Default)]
struct MuscleStats {
    step_errors: u64,
    non_finite_states: u64,
    publish_errors: u64,
    published: [u64; 7],
    read_errors: u64,
    shm_errors: u64,
    consecutive_faults: u64,
    fault_resets: u64,
    /// Faults since `window_start` (a step count), for the faults-per-second limit.
    window_faults: u64,
    window_start: u64,
    /// Failed steps blamed on the kinematic input (input dropped, node running on).
    input_faults: u64,
}

const P_TORQUES: usize = 6;

/// Largest DDS sample the node accepts (bytes; issue 14, point 3): the patched RustDDS drops
/// fragmented samples claiming more before allocating anything. The node's largest inputs are
/// an activation array at the decoder's cap (65 536 doubles, 512 KiB, `interfaces::bounded`) and a
/// `set_parameters` request (strings of at most 4096 bytes, `frame_id` 256): 1 MiB is twice the
/// largest. A larger sample held in RustDDS's caches would stay there until replaced (RSS grew
/// from 18 to 154 MB with seven 10 MB `frame_id` requests under the 16 MiB default).
const NODE_MAX_SAMPLE_BYTES: usize = 1 << 20;

/// Largest DDS sample on every other topic the node reads (bytes): parameter and reset
/// service requests and `/clock`. The largest legitimate one, a `set_parameters` request
/// for every parameter at once, is a few kB (strings of at most 4096 bytes, `frame_id` 256);
/// at 64 KiB and a history depth of 10, a flood of samples under the cap leaves at most
/// 640 KiB per topic in RustDDS's caches (a 1 MB `frame_id` request left 6 MB at 1 MiB).
const NODE_MAX_OTHER_SAMPLE_BYTES: usize = 64 << 10;

/// Node-wide counters.
#[derive(Debug, Clone, Copy, Default)]
struct LoopStats {
    steps: u64,
    skipped_steps: u64,
    overrun_events: u64,
    read_errors: u64,
    resets: u64,
    shm_joint_errors: u64,
    // Per status period.
    max_lag: f64,
    sum_lag: f64,
    n_lag: u64,
}

/// What the parallel part of a step touches: the muscle and its result.
struct Slot {
    backend: Box<dyn MuscleBackend>,
    result: Result<(), String>,
}

/// Everything of one muscle except its backend.
struct Channel {
    /// Name in the muscles file (`None`: the node's single muscle).
    name: Option<String>,
    /// For logs and diagnostics.
    label: String,
    ep: Endpoints,
    outputs: Outputs,
    inputs: MuscleInputs,
    input: ActivationInput,
    kin: KinematicInput,
    shm: Option<crate::shm::ShmPublisher>,
    stats: MuscleStats,
    last_stats: MuscleStats,
    msg_state: MuscleState,
    msg_wrench: WrenchStamped,
    msg_fibres: FibreStates,
    msg_lattice: ControlLattice,
    msg_markers: MarkerArray,
    msg_torques: JointState,
    scratch: Vec<nalgebra::Vector3<f64>>,
    excitation: Vec<f64>,
    torques: Vec<f64>,
    last_fault_log: f64,
    fault_logged: u64,
    last_status_step: u64,
    /// Prescribed length of the last good step (m).
    good_length: f64,
    /// Prescribed length when the backend last saved its good state (m).
    saved_length: f64,
    rest_length: f64,
}

struct Outputs {
    state: Publisher<MuscleState>,
    wrench: Publisher<WrenchStamped>,
    fibres: Publisher<FibreStates>,
    lattice: Publisher<ControlLattice>,
    markers: Publisher<MarkerArray>,
    info: Publisher<ModelInfo>,
    torques: Publisher<JointState>,
}

struct MuscleInputs {
    activation: Subscription<ActivationCommand>,
    array: Subscription<Float64MultiArray>,
    length: Subscription<Float64MultiArray>,
}

struct NodeInputs {
    joint_states: Subscription<JointState>,
    shm_joints: Option<crate::shm::ShmJointSubscriber>,
    /// Created when use_sim_time is first true (avoids a second /clock topic type
    /// beside ros2-client's own one while sim time is off).
    clock: Option<Subscription<Clock>>,
    reset: Server<ResetRequest, ResetResponse>,
    diagnostics: Publisher<DiagnosticArray>,
}

fn topic_type<M: RosMessage>() -> MessageTypeName {
    let def = M::DEF;
    MessageTypeName::new(def.package(), def.name())
}

fn make_name(fqn: &str) -> Result<Name, NodeError> {
    Name::parse(fqn).map_err(|e| NodeError::Dds(format!("name {fqn}: {e:?}")))
}

fn publisher<M: RosMessage>(
    node: &mut Node,
    fqn: &str,
    q: &QosProfile,
) -> Result<Publisher<M>, NodeError> {
    let topic = node
        .create_topic(&make_name(fqn)?, topic_type::<M>(), q)
        .map_err(dds(fqn))?;
    node.create_publisher::<M>(&topic, Some(q.clone()))
        .map_err(dds(fqn))
}

fn subscription<M: RosMessage>(
    node: &mut Node,
    fqn: &str,
    q: &QosProfile,
) -> Result<Subscription<M>, NodeError> {
    let topic = node
        .create_topic(&make_name(fqn)?, topic_type::<M>(), q)
        .map_err(dds(fqn))?;
    node.create_subscription::<M>(&topic, Some(q.clone()))
        .map_err(dds(fqn))
}

/// A muscle of the node: its name in the muscles file (`None`: the single unnamed muscle).
type NamedSpec = (Option<String>, BackendSpec);

/// The muscles a node simulates and the stepping thread count.
fn muscle_entries(
    opts: &NodeRunOptions,
    settings: &Settings,
) -> Result<(Vec<NamedSpec>, usize), NodeError> {
    if let Some(path) = &opts.muscles {
        if opts.backend.model.is_some() || opts.backend.config.is_some() {
            return Err(NodeError::Parameter(
                "--muscles cannot be combined with --model or --config (name them in the muscles file)"
                    .into(),
            ));
        }
        let f = MusclesFile::load(path)?;
        let threads = f.threads;
        let synthetic = opts.backend.synthetic;
        Ok((
            f.muscles
                .into_iter()
                .map(|m| {
                    let mut spec = m.backend;
                    spec.synthetic |= synthetic;
                    (Some(m.name), spec)
                })
                .collect(),
            threads,
        ))
    } else {
        let mut spec = opts.backend.clone();
        if spec.model.is_none() && !settings.model.is_empty() {
            spec.model = Some(settings.model.clone().into());
        }
        Ok((vec![(None, spec)], 1))
    }
}

/// Runs the node until SIGINT/SIGTERM (or `duration`).
///
/// # Failures
/// [`NodeError`] when it cannot start, or [`NodeError::Fault`] after a clean stop caused by
/// persistent numerical faults.
pub fn run(opts: NodeRunOptions) -> Result<(), NodeError> {
    let ra = &opts.ros_args;
    let id = ra.node_identity("myolattice", "/")?;
    let overrides = ra.parameters_for(&id)?;
    let (mut values, unknown) =
        Settings::initial_values(&overrides).map_err(NodeError::Parameter)?;
    for u in unknown {
        log::warn!(
            "ignoring unknown parameter '{u}' (not declared by {})",
            id.fully_qualified()
        );
    }
    if opts.demo {
        values.insert("demo".into(), ParamValue::Bool(true));
    }
    let mut settings = Settings::from_map(&values).map_err(NodeError::Parameter)?;
    for lvl in &ra.log_levels {
        log::debug!("--log-level {lvl} (use RUST_LOG to change the log level)");
    }

    // --- the muscles (before any DDS entity: a bad model stops here) ---
    // Before any thread exists, so that the DDS, spinner and stepper threads inherit the
    // policy: the loop waits on their locks, and a normally scheduled lock holder preempted
    // by a build would stall it (priority inversion; 100 ms stalls were seen).
    let helper_scheduling =
        super::realtime::apply(super::realtime::helper_priority(settings.realtime_priority));
    let (entries, threads) = muscle_entries(&opts, &settings)?;
    let mut slots = Vec::with_capacity(entries.len());
    for (name, spec) in &entries {
        let backend = load_backend(spec).map_err(|e| match name {
            Some(n) => NodeError::Backend(BackendError::Muscle(format!("muscle '{n}': {e}"))),
            None => NodeError::Backend(e),
        })?;
        slots.push(Slot {
            backend,
            result: Ok(()),
        });
    }
    let dt = slots[0].backend.dt();
    for ((name, _), s) in entries.iter().zip(&slots) {
        if s.backend.dt() != dt {
            return Err(NodeError::Parameter(format!(
                "muscle '{}' has dt {} s, the first muscle {} s: all muscles of a node step together",
                name.as_deref().unwrap_or("?"),
                s.backend.dt(),
                dt
            )));
        }
    }
    let stepper = crate::mechanics::Stepper::for_items(threads, slots.len())
        .map_err(|e| NodeError::Parameter(e.to_string()))?;

    // --- DDS ---
    // Fragmented samples over NODE_MAX_SAMPLE_BYTES are dropped by the (patched) RustDDS
    // before any buffer exists (vendor/README.md); MYOLATTICE_DDS_MAX_SAMPLE_BYTES overrides.
    ros2_client::dds::rustdds::set_max_fragmented_sample_size(NODE_MAX_SAMPLE_BYTES);
    let disc = discovery_from_env(|k| std::env::var(k).ok())?;
    let mut dpb = ros2_client::dds::rustdds::DomainParticipantBuilder::new(disc.domain_id);
    if disc.localhost_only {
        dpb = dpb.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let dp = dpb.build().map_err(dds("domain participant"))?;
    let context = Context::from_domain_participant(dp).map_err(dds("context"))?;
    // Run-time validator (also run once on each declared start-up value):
    // types and ranges per `settings::check`; start-up-only parameters keep
    // their start-up value.
    //
    // Undeclared parameters are "allowed" only so that ros2-client lets an integer replace a
    // double (its own type check would refuse it); the validator refuses every undeclared name
    // and every other change of type, and the loop stores such integers back as doubles.
    let armed = Arc::new(AtomicBool::new(false));
    let mirror = Arc::new(std::sync::Mutex::new(values.clone()));
    let read_only = settings.parameters_read_only;
    let (armed_v, mirror_v) = (Arc::clone(&armed), Arc::clone(&mirror));
    let mut node_opts = RosNodeOptions::new()
        .enable_rosout(true)
        .allow_undeclared_parameters(true)
        .parameter_validator(Box::new(
            move |name: &str, v: &ParameterValue| -> Result<(), String> {
                let name_shown = settings::truncate_for_log(name);
                if read_only && armed_v.load(Ordering::SeqCst) {
                    return Err(format!(
                        "'{name_shown}': parameters are read-only (parameters_read_only:=true at start-up)"
                    ));
                }
                let pv = from_ros(v)
                    .ok_or_else(|| format!("'{name_shown}': unsupported parameter type"))?;
                let mut current = mirror_v.lock().unwrap_or_else(|e| e.into_inner());
                let checked = if armed_v.load(Ordering::SeqCst) {
                    settings::check_runtime(name, &pv, &current)?
                } else {
                    // the start-up values, validated by ros2-client while the node is built
                    settings::check(name, &pv)?
                };
                current.insert(name.to_string(), checked);
                Ok(())
            },
        ));
    for (k, v) in &values {
        node_opts = node_opts.declare_parameter(k, to_ros(v));
    }
    let node_name = NodeName::new(&id.namespace, &id.name).map_err(dds("node name"))?;
    let mut node = context
        .new_node(node_name, node_opts)
        .map_err(dds("node"))?;
    armed.store(true, Ordering::SeqCst);
    let own_gid = context.participant_entities_info().gid();

    let shared = Endpoints::resolve(ra, &id)?;
    let mut channels = Vec::with_capacity(slots.len());
    for ((name, _), slot) in entries.iter().zip(&slots) {
        let ep = Endpoints::resolve_for(ra, &id, name.as_deref())?;
        let b = slot.backend.as_ref();
        let outputs = Outputs {
            state: publisher(&mut node, &ep.muscle_state, &qos::SENSOR)?,
            wrench: publisher(&mut node, &ep.tendon_force, &qos::SENSOR)?,
            fibres: publisher(&mut node, &ep.fibre_states, &qos::SENSOR)?,
            lattice: publisher(&mut node, &ep.control_lattice, &qos::SENSOR)?,
            markers: publisher(&mut node, &ep.markers, &qos::MARKERS)?,
            info: publisher(&mut node, &ep.model_info, &qos::LATCHED)?,
            torques: publisher(&mut node, &ep.joint_torques, &qos::SENSOR)?,
        };
        let inputs = MuscleInputs {
            activation: subscription(&mut node, &ep.activation, &qos::COMMAND)?,
            array: subscription(&mut node, &ep.activation_array, &qos::COMMAND)?,
            length: subscription(&mut node, &ep.muscle_tendon_length, &qos::COMMAND)?,
        };
        let coupling = b.joints().cloned().unwrap_or_else(|| {
            crate::mechanics::JointCoupling::new(Vec::new(), b.info().rest_muscle_tendon_length)
        });
        let joints = coupling.len();
        let rest_length = coupling.length(&coupling.reference_angles().collect::<Vec<_>>());
        let shm = if settings.shm_enable {
            Some(open_shm(&settings, &id, name.as_deref(), b)?)
        } else {
            None
        };
        let msg_torques = JointState {
            name: coupling.joints().iter().map(|j| j.name.clone()).collect(),
            ..Default::default()
        };
        let label = match name {
            Some(n) => format!("{}/{n}", id.fully_qualified()),
            None => id.fully_qualified(),
        };
        channels.push(Channel {
            name: name.clone(),
            label,
            ep,
            outputs,
            inputs,
            input: ActivationInput::new(b.group_names().to_vec(), input_config(&settings)),
            kin: KinematicInput::new(coupling, kinematic_config(&settings)),
            shm,
            stats: MuscleStats::default(),
            last_stats: MuscleStats::default(),
            msg_state: MuscleState::default(),
            msg_wrench: WrenchStamped::default(),
            msg_fibres: FibreStates::default(),
            msg_lattice: ControlLattice::default(),
            msg_markers: MarkerArray::default(),
            msg_torques,
            scratch: Vec::new(),
            excitation: vec![0.0; b.group_names().len().max(1)],
            torques: vec![0.0; joints],
            last_fault_log: f64::NEG_INFINITY,
            fault_logged: 0,
            last_status_step: 0,
            good_length: rest_length,
            saved_length: rest_length,
            rest_length,
        });
    }
    // The inputs that carry arrays keep the 1 MiB cap; every other topic the node reads
    // (parameter and reset services, /clock) is capped at NODE_MAX_OTHER_SAMPLE_BYTES, so a
    // flood of large requests is dropped unassembled and leaves nothing in RustDDS's caches.
    let mut large_inputs: Vec<String> = channels
        .iter()
        .flat_map(|c| [&c.ep.activation, &c.ep.activation_array, &c.ep.muscle_tendon_length])
        .chain([&shared.joint_states])
        .map(|t| format!("rt{t}"))
        .collect();
    large_inputs.sort();
    ros2_client::dds::rustdds::set_topic_max_fragmented_sample_size(move |topic| {
        if large_inputs.binary_search_by(|t| t.as_str().cmp(topic)).is_ok() {
            NODE_MAX_SAMPLE_BYTES
        } else {
            NODE_MAX_OTHER_SAMPLE_BYTES
        }
    });
    let mapping = match settings.reset_service_mapping.as_str() {
        "cyclone" => ServiceMapping::Cyclone,
        "basic" => ServiceMapping::Basic,
        _ => ServiceMapping::Enhanced,
    };
    let any_joints = channels.iter().any(|c| !c.kin.coupling().is_empty());
    let mut inputs = NodeInputs {
        joint_states: subscription(&mut node, &shared.joint_states, &qos::KINEMATICS)?,
        shm_joints: if settings.shm_enable && any_joints {
            Some(open_shm_joints(&settings, &id)?)
        } else {
            None
        },
        clock: None,
        reset: node
            .create_server::<ResetRequest, ResetResponse>(
                mapping,
                &make_name(&shared.reset)?,
                &ServiceTypeName::new("myolattice", "Reset"),
                qos::SERVICE.clone(),
                qos::SERVICE.clone(),
            )
            .map_err(dds("reset service"))?,
        diagnostics: publisher(&mut node, &shared.diagnostics, &qos::DIAGNOSTICS)?,
    };

    // Spinner: graph, parameters, discovery.
    let spinner = node.spinner().map_err(dds("spinner"))?;
    let spin_thread = std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = smol::block_on(spinner.spin()) {
                log::error!("ROS spinner stopped: {e:?}");
            }
        })
        .map_err(|e| NodeError::Dds(format!("spinner thread: {e}")))?;
    let mut collisions = NameCollisions::new(node.status_receiver(), own_gid, id.fully_qualified());
    if settings.name_collision == "refuse" {
        // ros_discovery_info of the nodes already there arrives within the discovery time
        let t0 = Instant::now();
        while t0.elapsed() < NAME_COLLISION_WAIT {
            collisions.poll();
            if let Some(other) = collisions.found() {
                return Err(NodeError::NameCollision {
                    name: id.fully_qualified(),
                    other,
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    // Signals.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(|e| NodeError::Dds(format!("signal: {e}")))?;
    }
    // Memory a flood of large messages made RustDDS allocate is given back to the system: the
    // allocator keeps freed pages otherwise, and the node's RSS would stay at its peak.
    let trim_stop = Arc::clone(&stop);
    let _trimmer = std::thread::Builder::new()
        .name("malloc-trim".into())
        .spawn(move || {
            while !trim_stop.load(Ordering::Relaxed) {
                for _ in 0..20 {
                    if trim_stop.load(Ordering::Relaxed) {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
                // SAFETY: malloc_trim only releases free heap memory; no pointer is involved.
                unsafe {
                    libc::malloc_trim(0);
                }
            }
        });

    for (c, s) in channels.iter().zip(&slots) {
        let b = s.backend.as_ref();
        let ep = &c.ep;
        log::info!(
            "node {} on domain {}{}: model '{}', {} fibres, groups [{}], joints [{}], dt {} ms; topics {} {} {} {} {} {} {} {} {} {}; service {}",
            c.label,
            disc.domain_id,
            if disc.localhost_only { " (localhost only)" } else { "" },
            b.info().name,
            b.state().fibres.len(),
            b.group_names().join(", "),
            c.msg_torques.name.join(", "),
            dt * 1e3,
            ep.activation,
            ep.activation_array,
            ep.muscle_state,
            ep.tendon_force,
            ep.fibre_states,
            ep.control_lattice,
            ep.markers,
            ep.joint_torques,
            ep.muscle_tendon_length,
            shared.joint_states,
            shared.reset
        );
    }
    if channels.len() > 1 {
        log::info!(
            "{} muscles stepped together on {} thread(s)",
            channels.len(),
            stepper.threads()
        );
    }

    let mut lp = Loop {
        settings: settings.clone(),
        id,
        dt,
        start: Instant::now(),
        wall0: Time::now(),
        stats: LoopStats::default(),
        total_steps: 0,
        clock: None,
        clock_origin: None,
        sim_steps_since_origin: 0,
        last_status: 0.0,
        last_diag: f64::NEG_INFINITY,
        last_marker: f64::NEG_INFINITY,
        last_param_poll: 0.0,
        last_stats: LoopStats::default(),
        last_status_steps: 0,
        skipped_for_stamp: 0,
        fatal: None,
        name_collision: None,
        stamp_offset_ns: 0,
        scheduling: match helper_scheduling {
            // the loop itself: one priority above its helpers
            super::realtime::Scheduling::Fifo(_) => {
                super::realtime::apply(settings.realtime_priority)
            }
            other => other,
        },
    };
    match &lp.scheduling {
        super::realtime::Scheduling::Refused { .. } => {
            log::warn!("step loop scheduling: {}", lp.scheduling.describe())
        }
        other => log::info!(
            "step loop scheduling: {} (helper threads {})",
            other.describe(),
            super::realtime::helper_priority(settings.realtime_priority)
        ),
    }
    for (c, s) in channels.iter_mut().zip(&slots) {
        lp.publish_info(c, s.backend.as_ref());
    }
    let catchup_warn = std::cell::Cell::new(f64::NEG_INFINITY);

    // --- the loop ---
    let mut paced_steps: u64 = 0;
    while !stop.load(Ordering::Relaxed) && lp.fatal.is_none() {
        let now = lp.start.elapsed().as_secs_f64();
        if let Some(d) = opts.duration {
            if now >= d {
                break;
            }
        }
        lp.poll_inputs(&mut inputs, &mut channels, &mut slots, now);
        if now - lp.last_param_poll >= 0.1 {
            lp.last_param_poll = now;
            collisions.poll();
            if let Some(other) = collisions.take_new() {
                log::warn!(
                    "another node named {} is on the graph ({other}): both answer the same parameter and reset services; rename one (-r __node:=NAME)",
                    lp.id.fully_qualified()
                );
                lp.name_collision = Some(other);
            }
            if read_only {
                // use_sim_time is ros2-client's own parameter: its validator is not asked
                let start = ParameterValue::Boolean(lp.settings.use_sim_time);
                if node
                    .get_parameter("use_sim_time")
                    .is_some_and(|v| v != start)
                {
                    log::warn!(
                        "parameters are read-only: use_sim_time set back to its start-up value"
                    );
                    let _ = node.set_parameter("use_sim_time", start);
                }
            } else {
                normalise_doubles(&node);
            }
            if let Some(new) = read_settings(&node) {
                if new != lp.settings {
                    log::info!("parameters changed");
                    for c in &mut channels {
                        c.input.set_config(input_config(&new));
                        c.kin.set_config(kinematic_config(&new));
                        if new.demo != lp.settings.demo && !new.demo {
                            c.input.set_all(0.0);
                        }
                    }
                    if new.use_sim_time != lp.settings.use_sim_time {
                        let at = lp.start.elapsed().as_secs_f64();
                        paced_steps = lp.switch_time_source(new.use_sim_time, at, paced_steps);
                    }
                    lp.settings = new;
                }
            }
        }
        settings = lp.settings.clone();
        if settings.use_sim_time && inputs.clock.is_none() {
            match subscription::<Clock>(&mut node, &shared.clock, &qos::CLOCK) {
                Ok(s) => {
                    log::info!(
                        "use_sim_time: following {} (rosgraph_msgs/msg/Clock)",
                        shared.clock
                    );
                    inputs.clock = Some(s);
                }
                Err(e) => log::error!("cannot subscribe to {}: {e}", shared.clock),
            }
        }
        // How many steps are due?
        let due: u64 = if settings.use_sim_time {
            match (lp.clock, lp.clock_origin) {
                (Some(c), Some(o)) => (((c - o) as f64 * 1e-9) / dt).floor().max(0.0) as u64,
                _ => lp.sim_steps_since_origin,
            }
        } else {
            (now / dt).floor() as u64
        };
        let target = if settings.use_sim_time {
            due.saturating_sub(lp.sim_steps_since_origin)
        } else {
            due.saturating_sub(paced_steps)
        };
        let max = settings.max_catchup_steps as u64;
        let n = if target > max {
            let skipped = target - max;
            lp.stats.skipped_steps += skipped;
            lp.stats.overrun_events += 1;
            if now - catchup_warn.get() > settings.warn_interval {
                catchup_warn.set(now);
                log::warn!(
                    "simulation {target} steps behind real time: skipping {skipped} (max_catchup_steps {max})"
                );
            }
            if !settings.use_sim_time {
                paced_steps += skipped;
                lp.skipped_for_stamp += skipped;
            } else {
                lp.sim_steps_since_origin += skipped;
            }
            max
        } else {
            target
        };
        for _ in 0..n {
            lp.step_all(&mut channels, &mut slots, &stepper, now);
            if settings.use_sim_time {
                lp.sim_steps_since_origin += 1;
            } else {
                paced_steps += 1;
            }
            if lp.fatal.is_some() {
                break;
            }
        }
        if n > 0 && !settings.use_sim_time {
            let lag = lp.start.elapsed().as_secs_f64() - paced_steps as f64 * dt;
            lp.stats.max_lag = lp.stats.max_lag.max(lag);
            lp.stats.sum_lag += lag;
            lp.stats.n_lag += 1;
        }
        let now2 = lp.start.elapsed().as_secs_f64();
        if lp.fatal.is_some()
            || (settings.diagnostics_rate > 0.0
                && now2 - lp.last_diag >= 1.0 / settings.diagnostics_rate)
        {
            lp.last_diag = now2;
            lp.publish_diagnostics(&mut channels, &slots, &inputs);
        }
        if settings.marker_rate > 0.0 && now2 - lp.last_marker >= 1.0 / settings.marker_rate {
            lp.last_marker = now2;
            for (c, s) in channels.iter_mut().zip(&slots) {
                lp.publish_markers(c, s.backend.as_ref());
            }
        }
        if now2 - lp.last_status >= 1.0 {
            lp.last_status = now2;
            lp.status_lines(&mut channels, &slots, now2);
        }
        // Sleep to the next deadline.
        let next = if settings.use_sim_time {
            now2 + 0.0005
        } else {
            (paced_steps + 1) as f64 * dt
        };
        let wait = next - lp.start.elapsed().as_secs_f64();
        if wait > 0.0 && lp.fatal.is_none() {
            std::thread::sleep(Duration::from_secs_f64(wait.min(0.01)));
        }
    }

    log::info!(
        "shutting down {} after {} steps ({} skipped, {} step errors)",
        lp.id.fully_qualified(),
        lp.stats.steps,
        lp.stats.skipped_steps,
        channels.iter().map(|c| c.stats.step_errors).sum::<u64>()
    );
    if lp.fatal.is_some() {
        // Let the last ERROR diagnostics reach reliable readers before the writers go.
        std::thread::sleep(Duration::from_millis(300));
    }
    for c in &mut channels {
        drop(c.shm.take());
    }
    drop(channels);
    drop(inputs);
    // Dropping the node stops its spinner.
    drop(node);
    let t0 = Instant::now();
    while !spin_thread.is_finished() && t0.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(10));
    }
    if spin_thread.is_finished() {
        let _ = spin_thread.join();
    }
    drop(context);
    match lp.fatal.take() {
        Some(reason) => {
            log::error!("stopped: {reason}");
            Err(NodeError::Fault(reason))
        }
        None => {
            log::info!("stopped");
            Ok(())
        }
    }
}

fn input_config(s: &Settings) -> InputConfig {
    InputConfig {
        timeout: s.input_timeout,
        decay_time: s.stale_decay_time,
        warn_interval: s.warn_interval,
    }
}

fn kinematic_config(s: &Settings) -> KinematicConfig {
    KinematicConfig {
        timeout: s.kinematics_timeout,
        max_extrapolation: s.kinematics_max_extrapolation,
        warn_interval: s.warn_interval,
        limits: super::kinematics::KinematicLimits {
            min_length_ratio: s.kinematics_min_length_ratio,
            max_length_ratio: s.kinematics_max_length_ratio,
            max_joint_velocity: s.kinematics_max_joint_velocity,
            min_angle: s.kinematics_min_angle,
            max_angle: s.kinematics_max_angle,
            max_length_rate: s.kinematics_max_length_rate,
        },
    }
}

fn read_settings(node: &Node) -> Option<Settings> {
    let mut m = BTreeMap::new();
    for d in settings::declarations() {
        let v = node.get_parameter(d.name).and_then(|v| from_ros(&v))?;
        m.insert(d.name.to_string(), v);
    }
    if let Some(v) = node
        .get_parameter("use_sim_time")
        .and_then(|v| from_ros(&v))
    {
        m.insert("use_sim_time".into(), v);
    }
    Settings::from_map(&m).ok()
}

fn shm_config(s: &Settings, name: String) -> crate::shm::ShmConfig {
    let mut cfg = crate::shm::ShmConfig::new(name);
    cfg.max_subscribers = s.shm_max_subscribers;
    if !s.shm_prefix.is_empty() {
        cfg.prefix = Some(s.shm_prefix.clone());
    }
    if !s.shm_root_path.is_empty() {
        cfg.root_path = Some(s.shm_root_path.clone().into());
    }
    cfg
}

/// The shared-memory state service of a muscle: `<ns>/<node>/shm_state`, or
/// `<ns>/<node>/<muscle>/shm_state` for a named muscle.
pub fn shm_service_name(
    id: &super::args::NodeIdentity,
    muscle: Option<&str>,
) -> Result<String, NodeError> {
    use crate::shm::service_name_for;
    match muscle {
        None => service_name_for(&id.namespace, &id.name),
        Some(m) => service_name_for(&format!("{}/{}", id.namespace, id.name), m),
    }
    .map_err(|e| NodeError::Shm(e.to_string()))
}

/// The shared-memory kinematic input service of a node: `<ns>/<node>/shm_joint_state`.
pub fn shm_joint_service_name(id: &super::args::NodeIdentity) -> Result<String, NodeError> {
    let state = shm_service_name(id, None)?;
    Ok(format!(
        "{}shm_joint_state",
        state.trim_end_matches("shm_state")
    ))
}

fn open_shm(
    s: &Settings,
    id: &super::args::NodeIdentity,
    muscle: Option<&str>,
    b: &dyn MuscleBackend,
) -> Result<crate::shm::ShmPublisher, NodeError> {
    use crate::shm::{ShmLayout, ShmPublisher};
    let name = shm_service_name(id, muscle)?;
    let cfg = shm_config(s, name.clone());
    let layout = ShmLayout::for_state(b.state(), b.info().model_hash);
    let p = ShmPublisher::new(&cfg, &layout).map_err(|e| NodeError::Shm(format!("{name}: {e}")))?;
    log::info!("shared memory: iceoryx2 service {name}");
    Ok(p)
}

fn open_shm_joints(
    s: &Settings,
    id: &super::args::NodeIdentity,
) -> Result<crate::shm::ShmJointSubscriber, NodeError> {
    let name = shm_joint_service_name(id)?;
    let cfg = shm_config(s, name.clone());
    let sub = crate::shm::ShmJointSubscriber::new(&cfg)
        .map_err(|e| NodeError::Shm(format!("{name}: {e}")))?;
    log::info!("shared memory: kinematic input on iceoryx2 service {name}");
    Ok(sub)
}

struct Loop {
    settings: Settings,
    id: super::args::NodeIdentity,
    dt: f64,
    start: Instant,
    wall0: Time,
    stats: LoopStats,
    total_steps: u64,
    clock: Option<i64>,
    clock_origin: Option<i64>,
    sim_steps_since_origin: u64,
    last_status: f64,
    last_diag: f64,
    last_marker: f64,
    last_param_poll: f64,
    last_stats: LoopStats,
    last_status_steps: u64,
    /// Steps skipped while behind real time: stamps keep following the wall clock.
    skipped_for_stamp: u64,
    /// Set when persistent faults stop the node.
    fatal: Option<String>,
    /// Another node with this name, once seen.
    name_collision: Option<String>,
    /// How the step loop is scheduled (`realtime_priority`).
    scheduling: super::realtime::Scheduling,
    /// Added to wall-clock stamps after a switch back from sim time (ns).
    stamp_offset_ns: i64,
}

impl Loop {
    fn stamp(&self) -> Time {
        if self.settings.use_sim_time {
            match (self.clock_origin, self.clock) {
                (Some(o), Some(_)) => Time::from_nanos(
                    o + (self.sim_steps_since_origin as f64 * self.dt * 1e9) as i64,
                ),
                _ => Time::default(),
            }
        } else {
            Time::from_nanos(
                self.wall0.as_nanos()
                    + self.stamp_offset_ns
                    + ((self.total_steps + self.skipped_for_stamp) as f64 * self.dt * 1e9).round()
                        as i64,
            )
        }
    }

    /// Switches between wall-clock and sim-time pacing at `at` (s since start), keeping the
    /// step count and the stamps continuous; returns the new count of paced wall-clock steps.
    fn switch_time_source(&mut self, sim: bool, at: f64, paced_steps: u64) -> u64 {
        if sim {
            // re-anchored on the next /clock message
            self.clock_origin = None;
            self.clock = None;
            self.sim_steps_since_origin = 0;
            log::info!("use_sim_time true: steps follow /clock from its next message");
            paced_steps
        } else {
            // Wall-clock stamps continue from now, and pacing from the current step: the time
            // spent in sim time is neither caught up nor counted as skipped.
            let wall_now = Time::now().as_nanos();
            let expected = self.wall0.as_nanos()
                + ((self.total_steps + self.skipped_for_stamp) as f64 * self.dt * 1e9).round()
                    as i64;
            self.stamp_offset_ns = wall_now - expected;
            log::info!("use_sim_time false: steps follow the wall clock again");
            (at / self.dt).floor() as u64
        }
    }

    fn poll_inputs(
        &mut self,
        inputs: &mut NodeInputs,
        channels: &mut [Channel],
        slots: &mut [Slot],
        now: f64,
    ) {
        for c in channels.iter_mut() {
            for _ in 0..1000 {
                match c.inputs.activation.take() {
                    Ok(Some((cmd, _))) => {
                        let _ = c.input.apply_command(now, &cmd);
                    }
                    Ok(None) => break,
                    Err(e) => {
                        c.stats.read_errors += 1;
                        c.input.note_undecodable(now, &format!("{e:?}"));
                    }
                }
            }
            for _ in 0..1000 {
                match c.inputs.array.take() {
                    Ok(Some((arr, _))) => {
                        let _ = c.input.apply_array(now, &arr.data, arr.layout.data_offset);
                    }
                    Ok(None) => break,
                    Err(e) => {
                        c.stats.read_errors += 1;
                        c.input.note_undecodable(now, &format!("{e:?}"));
                    }
                }
            }
            for _ in 0..1000 {
                match c.inputs.length.take() {
                    Ok(Some((arr, _))) => {
                        let _ = c.kin.apply_length(now, &arr.data);
                    }
                    Ok(None) => break,
                    Err(_) => c.stats.read_errors += 1,
                }
            }
        }
        for _ in 0..1000 {
            match inputs.joint_states.take() {
                Ok(Some((js, _))) => {
                    for c in channels.iter_mut() {
                        if !c.kin.coupling().is_empty() {
                            let _ =
                                c.kin
                                    .apply_joint_state(now, &js.name, &js.position, &js.velocity);
                        }
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    self.stats.read_errors += 1;
                    if self.stats.read_errors < 5 {
                        log::warn!("undecodable JointState: {e:?}");
                    }
                }
            }
        }
        if let Some(sub) = inputs.shm_joints.as_mut() {
            match sub.latest() {
                Ok(Some(js)) => {
                    for c in channels.iter_mut() {
                        if !c.kin.coupling().is_empty() {
                            let _ = c.kin.apply_lookup(now, |n| js.find(n));
                        }
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    self.stats.shm_joint_errors += 1;
                    if self.stats.shm_joint_errors < 5 {
                        log::warn!("shared-memory joint state: {e}");
                    }
                }
            }
        }
        for _ in 0..1000 {
            let Some(clock) = inputs.clock.as_ref() else {
                break;
            };
            match clock.take() {
                Ok(Some((c, _))) => {
                    let ns = c.clock.as_nanos();
                    match (self.clock, self.clock_origin) {
                        (Some(prev), Some(_)) if ns < prev => {
                            log::warn!("/clock jumped back; restarting sim-time pacing");
                            self.clock_origin = Some(ns);
                            self.sim_steps_since_origin = 0;
                        }
                        (_, None) => {
                            self.clock_origin = Some(ns);
                            self.sim_steps_since_origin = 0;
                        }
                        _ => {}
                    }
                    self.clock = Some(ns);
                }
                Ok(None) => break,
                Err(_) => self.stats.read_errors += 1,
            }
        }
        for _ in 0..100 {
            match inputs.reset.receive_request() {
                Ok(Some((rid, req))) => {
                    for (c, s) in channels.iter_mut().zip(slots.iter_mut()) {
                        s.backend.reset();
                        if req.clear_excitation {
                            c.input.clear();
                        }
                    }
                    self.stats.resets += 1;
                    log::info!("reset to rest (clear_excitation: {})", req.clear_excitation);
                    let resp = ResetResponse {
                        success: true,
                        message: format!("reset {} to rest", self.id.fully_qualified()),
                    };
                    if let Err(e) = inputs.reset.send_response(rid, resp) {
                        log::warn!("reset response failed: {e:?}");
                    }
                    for (c, s) in channels.iter_mut().zip(slots.iter()) {
                        self.publish_info(c, s.backend.as_ref());
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    self.stats.read_errors += 1;
                    log::warn!("reset request unreadable: {e:?}");
                    break;
                }
            }
        }
    }

    /// One step of every muscle: inputs (sequential), the mechanics (in parallel), outputs.
    fn step_all(
        &mut self,
        channels: &mut [Channel],
        slots: &mut [Slot],
        stepper: &crate::mechanics::Stepper,
        now: f64,
    ) {
        let dt = self.dt;
        let sim_t = self.total_steps as f64 * dt;
        for (c, s) in channels.iter_mut().zip(slots.iter_mut()) {
            c.input.tick(now, dt);
            let fresh = c.input.age(now).is_some_and(|a| {
                a <= self.settings.input_timeout || self.settings.input_timeout <= 0.0
            });
            if self.settings.demo && !fresh {
                let e = demo_excitation(sim_t, self.settings.demo_period, self.settings.demo_max);
                c.excitation.iter_mut().for_each(|x| *x = e);
            } else {
                c.excitation.copy_from_slice(c.input.output());
            }
            if let Err(e) = s.backend.set_group_excitations(&c.excitation) {
                c.stats.step_errors += 1;
                log::warn!("{}: set excitation failed: {e}", c.label);
            }
            if let Some(l) = c.kin.tick_step(now, dt) {
                s.backend.set_muscle_tendon_length(l);
            }
        }
        stepper.for_each_mut(slots, |s| s.result = s.backend.step());
        self.total_steps += 1;
        self.stats.steps += 1;
        let stamp = self.stamp();
        for (c, s) in channels.iter_mut().zip(slots.iter_mut()) {
            self.finish_step(c, s, stamp, now);
        }
    }

    fn fault(&mut self, c: &mut Channel, s: &mut Slot, now: f64, what: String) {
        c.stats.consecutive_faults += 1;
        c.stats.fault_resets += 1;
        // faults per second of simulated time, so intermittent failures are caught too
        let window = (1.0 / self.dt).round().max(1.0) as u64;
        if self.total_steps - c.stats.window_start >= window {
            c.stats.window_start = self.total_steps;
            c.stats.window_faults = 0;
        }
        c.stats.window_faults += 1;
        if now - c.last_fault_log >= self.settings.warn_interval {
            let extra = c.stats.step_errors + c.stats.non_finite_states - c.fault_logged;
            c.fault_logged = c.stats.step_errors + c.stats.non_finite_states;
            c.last_fault_log = now;
            log::error!(
                "{}: {what}; resetting the muscle to rest ({} faults so far, {extra} since the last report)",
                c.label,
                c.fault_logged,
            );
        }
        s.backend.reset();
        let limit = self.settings.max_consecutive_faults as u64;
        if self.fatal.is_none() {
            if c.stats.consecutive_faults >= limit {
                self.fatal = Some(format!(
                    "{}: {limit} failed steps in a row even after resets to rest ({what}); stopping",
                    c.label
                ));
            } else if c.stats.window_faults >= limit {
                self.fatal = Some(format!(
                    "{}: {limit} failed steps within 1 s of simulated time, each after a reset to rest ({what}); stopping",
                    c.label
                ));
            }
        }
    }

    /// A failed step right after the prescribed length moved is blamed on the kinematic input:
    /// the input is dropped, the muscle goes back to its last saved good state (or rest) and
    /// holds the length it had there. Returns whether the fault was blamed on the input.
    fn input_fault(&mut self, c: &mut Channel, s: &mut Slot, now: f64, what: &str) -> bool {
        let moved = c.kin.has_input() && c.kin.prescribed_length() != c.good_length;
        if !moved {
            return false;
        }
        c.stats.input_faults += 1;
        let hold = if s.backend.restore_good() {
            c.saved_length
        } else {
            s.backend.reset();
            c.rest_length
        };
        c.kin.reject_after_fault(now, hold);
        s.backend
            .set_muscle_tendon_length(c.kin.prescribed_length());
        c.good_length = c.kin.prescribed_length();
        if now - c.last_fault_log >= self.settings.warn_interval {
            c.last_fault_log = now;
            log::warn!(
                "{}: {what} after the kinematic input moved the muscle–tendon length; input dropped, muscle back to its last good state ({} such faults so far)",
                c.label,
                c.stats.input_faults
            );
        }
        true
    }

    fn finish_step(&mut self, c: &mut Channel, s: &mut Slot, stamp: Time, now: f64) {
        let dt = self.dt;
        if let Err(e) = std::mem::replace(&mut s.result, Ok(())) {
            c.stats.step_errors += 1;
            let what = format!("step failed ({e})");
            if !self.input_fault(c, s, now, &what) {
                self.fault(c, s, now, what);
            }
            return;
        }
        if !state_is_finite(s.backend.state()) {
            c.stats.non_finite_states += 1;
            let what = "non-finite muscle state, nothing published".to_string();
            if !self.input_fault(c, s, now, &what) {
                self.fault(c, s, now, what);
            }
            return;
        }
        c.stats.consecutive_faults = 0;
        c.good_length = c.kin.prescribed_length();
        if self.total_steps % SAVE_EVERY_STEPS == 0 {
            s.backend.save_good();
            c.saved_length = c.good_length;
        }
        let b = s.backend.as_ref();
        let state = b.state();
        if !c.torques.is_empty() {
            c.kin
                .coupling()
                .torques(c.kin.angles(), b.tension(), &mut c.torques);
            if !c.torques.iter().all(|t| t.is_finite()) {
                c.torques.iter_mut().for_each(|t| *t = 0.0);
            }
        }
        if let Some(shm) = c.shm.as_mut() {
            if let Err(e) = shm.publish_with_torques(state, &c.torques) {
                c.stats.shm_errors += 1;
                if c.stats.shm_errors < 5 {
                    log::warn!("{}: shared-memory publish failed: {e}", c.label);
                }
            }
        }
        let frame = &self.settings.frame_id;
        let k = self.total_steps;
        let every = |rate: f64| {
            let n = steps_per_publish(rate, dt);
            n > 0 && k % n == 0
        };
        let mut sent = |which: usize, ok: bool| {
            if ok {
                c.stats.published[which] += 1;
            } else {
                c.stats.publish_errors += 1;
            }
        };
        if every(self.settings.state_rate) {
            c.msg_state.fill_from(state, stamp, frame);
            c.msg_wrench.fill_from(state, stamp, frame);
            sent(
                P_STATE,
                c.outputs.state.publish(c.msg_state.clone()).is_ok(),
            );
            sent(
                P_WRENCH,
                c.outputs.wrench.publish(c.msg_wrench.clone()).is_ok(),
            );
            if !c.torques.is_empty() {
                let m = &mut c.msg_torques;
                m.header.set(stamp, frame);
                m.position.clear();
                m.position.extend_from_slice(c.kin.angles());
                m.velocity.clear();
                m.velocity.extend_from_slice(c.kin.velocities());
                m.effort.clear();
                m.effort.extend_from_slice(&c.torques);
                sent(P_TORQUES, c.outputs.torques.publish(m.clone()).is_ok());
            }
        }
        if every(self.settings.fibre_rate) {
            c.msg_fibres.fill_from(state, stamp, frame);
            sent(
                P_FIBRES,
                c.outputs.fibres.publish(c.msg_fibres.clone()).is_ok(),
            );
        }
        if every(self.settings.lattice_rate) {
            c.msg_lattice.fill_from(state, stamp, frame);
            sent(
                P_LATTICE,
                c.outputs.lattice.publish(c.msg_lattice.clone()).is_ok(),
            );
        }
    }

    fn publish_info(&mut self, c: &mut Channel, muscle: &dyn MuscleBackend) {
        let mut info = model_info(
            muscle,
            self.settings.state_rate.min(1.0 / self.dt),
            self.settings.marker_rate,
        );
        info.header.set(self.stamp(), &self.settings.frame_id);
        if let Err(e) = c.outputs.info.publish(info) {
            log::warn!("{}: model_info publish failed: {e:?}", c.label);
        }
    }

    fn publish_markers(&mut self, c: &mut Channel, muscle: &dyn MuscleBackend) {
        let stamp = self.stamp();
        super::markers::build(
            muscle,
            &self.settings,
            stamp,
            &mut c.msg_markers,
            &mut c.scratch,
        );
        if c.outputs.markers.publish(c.msg_markers.clone()).is_ok() {
            c.stats.published[P_MARKERS] += 1;
        } else {
            c.stats.publish_errors += 1;
        }
    }

    fn publish_diagnostics(
        &mut self,
        channels: &mut [Channel],
        slots: &[Slot],
        inputs: &NodeInputs,
    ) {
        let st = self.stats;
        let recent_skips = st.skipped_steps > self.last_stats.skipped_steps;
        let mut status = Vec::with_capacity(channels.len());
        for (c, s) in channels.iter_mut().zip(slots) {
            let muscle = s.backend.as_ref();
            let ic = c.input.counters();
            let kc = c.kin.counters();
            let ms = &c.stats;
            let last = &c.last_stats;
            let rejected = ic.non_finite + ic.wrong_length + ic.unknown_group + ic.undecodable;
            let kin_rejected =
                kc.missing_joint + kc.invalid_value + kc.wrong_length + kc.out_of_range;
            let faults = ms.step_errors + ms.non_finite_states;
            let (level, message) = if let Some(f) = &self.fatal {
                (DiagnosticStatus::ERROR, format!("stopped: {f}"))
            } else if let Some(other) = &self.name_collision {
                (
                    DiagnosticStatus::WARN,
                    format!(
                        "name collision: another node named {} is on the graph ({other})",
                        self.id.fully_qualified()
                    ),
                )
            } else if faults > last.step_errors + last.non_finite_states {
                (
                    DiagnosticStatus::ERROR,
                    "numerical fault: muscle was reset to rest".to_string(),
                )
            } else if c.input.is_stale() {
                (
                    DiagnosticStatus::WARN,
                    "activation input stale: excitation decaying to 0".to_string(),
                )
            } else if c.kin.is_stale() {
                (
                    DiagnosticStatus::WARN,
                    "kinematics stale: holding the last muscle–tendon length".to_string(),
                )
            } else if recent_skips {
                (
                    DiagnosticStatus::WARN,
                    "simulation fell behind real time".to_string(),
                )
            } else {
                (DiagnosticStatus::OK, "running".to_string())
            };
            let state = muscle.state();
            let mean_lag = if st.n_lag > 0 {
                st.sum_lag / st.n_lag as f64
            } else {
                0.0
            };
            let mut values = vec![
                KeyValue::new("steps", st.steps),
                KeyValue::new("sim_time_s", format!("{:.6}", state.time)),
                KeyValue::new("dt_s", self.dt),
                KeyValue::new(
                    "tendon_force_N",
                    format!("{:.3}", crate::interfaces::tendon_force(state)),
                ),
                KeyValue::new("tension_N", format!("{:.3}", muscle.tension())),
                KeyValue::new(
                    "muscle_tendon_length_m",
                    format!("{:.6}", state.muscle_tendon_length),
                ),
                KeyValue::new("volume_error", format!("{:.3e}", state.volume_error)),
                KeyValue::new("commands_received", ic.received),
                KeyValue::new("commands_accepted", ic.accepted),
                KeyValue::new("rejected_non_finite", ic.non_finite),
                KeyValue::new("clamped_out_of_range", ic.out_of_range),
                KeyValue::new("rejected_wrong_length", ic.wrong_length),
                KeyValue::new("rejected_unknown_group", ic.unknown_group),
                KeyValue::new("rejected_undecodable", ic.undecodable),
                KeyValue::new("rejected_total", rejected),
                KeyValue::new("stale_events", ic.stale_events),
                KeyValue::new("input_stale", c.input.is_stale()),
                KeyValue::new("burst_coalesced", ic.coalesced),
                KeyValue::new("kinematics_received", kc.received),
                KeyValue::new("kinematics_accepted", kc.accepted),
                KeyValue::new("kinematics_rejected", kin_rejected),
                KeyValue::new("kinematics_out_of_range", kc.out_of_range),
                KeyValue::new("kinematics_dropped_after_fault", kc.fault_rejected),
                KeyValue::new("input_faults", ms.input_faults),
                KeyValue::new("kinematics_stale", c.kin.is_stale()),
                KeyValue::new("kinematics_stale_events", kc.stale_events),
                KeyValue::new("skipped_steps", st.skipped_steps),
                KeyValue::new("overrun_events", st.overrun_events),
                KeyValue::new("max_lag_ms", format!("{:.3}", st.max_lag * 1e3)),
                KeyValue::new("mean_lag_ms", format!("{:.3}", mean_lag * 1e3)),
                KeyValue::new("step_errors", ms.step_errors),
                KeyValue::new("non_finite_states", ms.non_finite_states),
                KeyValue::new("consecutive_faults", ms.consecutive_faults),
                KeyValue::new("publish_errors", ms.publish_errors),
                KeyValue::new("read_errors", ms.read_errors + st.read_errors),
                KeyValue::new("resets", st.resets + ms.fault_resets),
                KeyValue::new("service_resets", st.resets),
                KeyValue::new("fault_resets", ms.fault_resets),
                KeyValue::new("published_muscle_state", ms.published[P_STATE]),
                KeyValue::new("published_tendon_force", ms.published[P_WRENCH]),
                KeyValue::new("published_fibre_states", ms.published[P_FIBRES]),
                KeyValue::new("published_control_lattice", ms.published[P_LATTICE]),
                KeyValue::new("published_markers", ms.published[P_MARKERS]),
                KeyValue::new("published_joint_torques", ms.published[P_TORQUES]),
                KeyValue::new("shm_enabled", c.shm.is_some()),
                KeyValue::new("shm_errors", ms.shm_errors),
                KeyValue::new("shm_joint_input", inputs.shm_joints.is_some()),
                KeyValue::new("demo", self.settings.demo),
                KeyValue::new("use_sim_time", self.settings.use_sim_time),
                KeyValue::new("parameters_read_only", self.settings.parameters_read_only),
                KeyValue::new(
                    "name_collision",
                    self.name_collision.clone().unwrap_or_default(),
                ),
                KeyValue::new("realtime", self.scheduling.describe()),
            ];
            for (name, t) in c.msg_torques.name.iter().zip(&c.torques) {
                values.push(KeyValue::new(
                    format!("torque_{name}_Nm"),
                    format!("{t:.4}"),
                ));
            }
            status.push(DiagnosticStatus {
                level,
                name: format!("{}: simulation", c.label),
                message,
                hardware_id: muscle.info().name,
                values,
            });
            c.last_stats = c.stats;
        }
        self.last_stats = self.stats;
        let msg = DiagnosticArray {
            header: crate::interfaces::std_msgs::Header::new(self.stamp(), ""),
            status,
        };
        if inputs.diagnostics.publish(msg).is_err() {
            if let Some(c) = channels.first_mut() {
                c.stats.publish_errors += 1;
            }
        } else if let Some(c) = channels.first_mut() {
            c.stats.published[P_DIAG] += 1;
        }
    }

    fn status_lines(&mut self, channels: &mut [Channel], slots: &[Slot], now: f64) {
        let st = self.stats;
        let steps = st.steps - self.last_status_steps;
        for (c, s) in channels.iter_mut().zip(slots) {
            let state = s.backend.state();
            let ic = c.input.counters();
            let rejected = ic.non_finite + ic.wrong_length + ic.unknown_group + ic.undecodable;
            let torques: String = c
                .msg_torques
                .name
                .iter()
                .zip(&c.torques)
                .map(|(n, t)| format!(" tau[{n}]={t:.2}Nm"))
                .collect();
            log::info!(
                "{}t={:.3}s step={} rate={}Hz exc={:.3} act={:.3} F={:.2}N L={:.4}m{} Verr={:+.2e} lag(max)={:.2}ms rx={} rej={} clamp={} stale={} skipped={}",
                c.name.as_deref().map(|n| format!("[{n}] ")).unwrap_or_default(),
                now,
                state.step,
                steps,
                crate::interfaces::mean_excitation(state),
                crate::interfaces::mean_activation(state),
                crate::interfaces::tendon_force(state),
                state.muscle_tendon_length,
                torques,
                state.volume_error,
                st.max_lag * 1e3,
                ic.received,
                rejected,
                ic.out_of_range,
                if c.input.is_stale() { "yes" } else { "no" },
                st.skipped_steps,
            );
            c.last_status_step = state.step;
        }
        self.last_status_steps = st.steps;
        self.stats.max_lag = 0.0;
        self.stats.sum_lag = 0.0;
        self.stats.n_lag = 0;
    }
}

/// Steps between two saves of each muscle's good state (for [`Loop::input_fault`]).
const SAVE_EVERY_STEPS: u64 = 100;

/// How long a node with `name_collision:=refuse` looks for a namesake before it starts.
pub const NAME_COLLISION_WAIT: Duration = Duration::from_millis(1500);

/// Watches `ros_discovery_info` for other participants' nodes with this node's name.
///
/// A thread drains ros2-client's status channel (it holds 8 events and drops what does not
/// fit, so a burst of graph events at discovery would otherwise hide the one that matters).
struct NameCollisions {
    found: Arc<std::sync::Mutex<Option<String>>>,
    reported: bool,
}

impl NameCollisions {
    fn new(
        rx: Option<async_channel::Receiver<ros2_client::NodeEvent>>,
        own: ros2_client::Gid,
        fqn: String,
    ) -> Self {
        let found = Arc::new(std::sync::Mutex::new(None));
        if let Some(rx) = rx {
            let f = Arc::clone(&found);
            let _ = std::thread::Builder::new()
                .name("name-collisions".into())
                .spawn(move || {
                    // ends when the node (the channel's sender) is dropped
                    while let Ok(ev) = smol::block_on(rx.recv()) {
                        if let ros2_client::NodeEvent::ParticipantEntities(p) = ev {
                            if p.gid() != own
                                && p.nodes().iter().any(|n| n.fully_qualified_name() == fqn)
                            {
                                let mut g = f.lock().unwrap_or_else(|e| e.into_inner());
                                if g.is_none() {
                                    *g = Some(format!("participant {:?}", p.gid()));
                                }
                            }
                        }
                    }
                });
        }
        Self {
            found,
            reported: false,
        }
    }

    fn poll(&mut self) {}

    fn found(&self) -> Option<String> {
        self.found.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn take_new(&mut self) -> Option<String> {
        if self.reported {
            return None;
        }
        let f = self.found()?;
        self.reported = true;
        Some(f)
    }
}

/// Stores integers given for double parameters back as doubles (ros2-client keeps the type
/// it was given; the validator already accepted the value).
fn normalise_doubles(node: &Node) {
    for d in settings::declarations() {
        if let ParamValue::Double(_) = d.default {
            if let Some(ParameterValue::Integer(i)) = node.get_parameter(d.name) {
                if let Err(e) = node.set_parameter(d.name, ParameterValue::Double(i as f64)) {
                    log::warn!("cannot store '{}' as a double: {e}", d.name);
                }
            }
        }
    }
}

/// Whether every number of a state is finite (nothing else is published).
pub fn state_is_finite(s: &crate::mechanics::MuscleState) -> bool {
    s.time.is_finite()
        && s.force.iter().all(|x| x.is_finite())
        && s.volume.is_finite()
        && s.volume_error.is_finite()
        && s.muscle_tendon_length.is_finite()
        && s.control_points
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
        && s.fibres.iter().all(|f| {
            f.length.is_finite()
                && f.velocity.is_finite()
                && f.pennation.is_finite()
                && f.activation.is_finite()
                && f.excitation.is_finite()
                && f.active_force.is_finite()
                && f.passive_force.is_finite()
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_discovery() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(
            discovery_from_env(env(&[])).unwrap(),
            DiscoveryConfig {
                domain_id: 0,
                localhost_only: false
            }
        );
        let d = discovery_from_env(env(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ]))
        .unwrap();
        assert_eq!(
            d,
            DiscoveryConfig {
                domain_id: 42,
                localhost_only: true
            }
        );
        assert!(
            discovery_from_env(env(&[("ROS_LOCALHOST_ONLY", "1")]))
                .unwrap()
                .localhost_only
        );
        // The deprecated ROS_LOCALHOST_ONLY=1 still restricts (the safer reading).
        assert!(
            discovery_from_env(env(&[
                ("ROS_LOCALHOST_ONLY", "1"),
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
            ]))
            .unwrap()
            .localhost_only
        );
        assert!(discovery_from_env(env(&[("ROS_DOMAIN_ID", "300")])).is_err());
        assert!(discovery_from_env(env(&[("ROS_DOMAIN_ID", "x")])).is_err());
        assert!(discovery_from_env(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MARS")])).is_err());
    }

    #[test]
    fn publish_divider() {
        assert_eq!(steps_per_publish(1000.0, 1e-3), 1);
        assert_eq!(steps_per_publish(100.0, 1e-3), 10);
        assert_eq!(steps_per_publish(5000.0, 1e-3), 1);
        assert_eq!(steps_per_publish(0.0, 1e-3), 0);
        assert_eq!(steps_per_publish(f64::NAN, 1e-3), 0);
    }

    #[test]
    fn endpoints_follow_namespace_and_remaps() {
        let ra = RosArgs::parse(
            [
                "--ros-args",
                "-r",
                "__ns:=/leg",
                "-r",
                "activation:=/emg/soleus",
            ]
            .iter()
            .map(|s| s.to_string()),
        )
        .unwrap();
        let id = ra.node_identity("myolattice", "/").unwrap();
        let ep = Endpoints::resolve(&ra, &id).unwrap();
        assert_eq!(ep.activation, "/emg/soleus");
        assert_eq!(ep.muscle_state, "/leg/muscle_state");
        assert_eq!(ep.diagnostics, "/diagnostics");
        assert_eq!(ep.reset, "/leg/myolattice/reset");
    }

    #[test]
    fn finite_check() {
        let mut s = crate::mechanics::MuscleState::default();
        assert!(state_is_finite(&s));
        s.force.x = f64::NAN;
        assert!(!state_is_finite(&s));
    }
}
