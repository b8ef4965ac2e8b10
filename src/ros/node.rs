//! The running node: DDS entities, the 1 kHz real-time loop, services, diagnostics.

use super::args::{ParamValue, RosArgs, RosArgsError};
use super::backend::{load_backend, model_info, BackendError, BackendSpec, MuscleBackend};
use super::input::{ActivationInput, InputConfig};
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
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

/// What `myolattice node` was asked to do.
#[derive(Debug, Clone, Default)]
pub struct NodeRunOptions {
    /// Model and mechanics config.
    pub backend: BackendSpec,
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

/// Every step's counters, reported on /diagnostics and in the status line.
#[derive(Debug, Clone, Copy, Default)]
struct LoopStats {
    steps: u64,
    skipped_steps: u64,
    overrun_events: u64,
    step_errors: u64,
    non_finite_states: u64,
    publish_errors: u64,
    published: [u64; 6],
    read_errors: u64,
    resets: u64,
    shm_errors: u64,
    // Per status period.
    max_lag: f64,
    sum_lag: f64,
    n_lag: u64,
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

struct Outputs {
    state: Publisher<MuscleState>,
    wrench: Publisher<WrenchStamped>,
    fibres: Publisher<FibreStates>,
    lattice: Publisher<ControlLattice>,
    markers: Publisher<MarkerArray>,
    info: Publisher<ModelInfo>,
    diagnostics: Publisher<DiagnosticArray>,
}

struct Inputs {
    activation: Subscription<ActivationCommand>,
    array: Subscription<Float64MultiArray>,
    /// Created when use_sim_time is first true (avoids a second /clock topic type
    /// beside ros2-client's own one while sim time is off).
    clock: Option<Subscription<Clock>>,
    reset: Server<ResetRequest, ResetResponse>,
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
    /// `/diagnostics`.
    pub diagnostics: String,
    /// `/clock`.
    pub clock: String,
    /// `~/reset`.
    pub reset: String,
}

impl Endpoints {
    /// Resolves every endpoint name for a node.
    pub fn resolve(ra: &RosArgs, id: &super::args::NodeIdentity) -> Result<Self, RosArgsError> {
        let r = |n: &str| ra.resolve_topic(n, id);
        Ok(Self {
            activation: r("activation")?,
            activation_array: r("activation_array")?,
            muscle_state: r("muscle_state")?,
            tendon_force: r("tendon_force")?,
            fibre_states: r("fibre_states")?,
            control_lattice: r("control_lattice")?,
            markers: r("markers")?,
            model_info: r("model_info")?,
            diagnostics: r("/diagnostics")?,
            clock: r("/clock")?,
            reset: r("~/reset")?,
        })
    }
}

/// Runs the node until SIGINT/SIGTERM (or `duration`).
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

    let mut spec = opts.backend.clone();
    if spec.model.is_none() && !settings.model.is_empty() {
        spec.model = Some(settings.model.clone().into());
    }
    let mut muscle = load_backend(&spec)?;
    let dt = muscle.dt();
    let groups = muscle.group_names().to_vec();
    let mut input = ActivationInput::new(groups.clone(), input_config(&settings));

    // --- DDS ---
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
    let startup = values.clone();
    let mut node_opts = RosNodeOptions::new()
        .enable_rosout(true)
        .parameter_validator(Box::new(
            move |name: &str, v: &ParameterValue| -> Result<(), String> {
                let pv =
                    from_ros(v).ok_or_else(|| format!("'{name}': unsupported parameter type"))?;
                if let Some(d) = settings::declarations().iter().find(|d| d.name == name) {
                    if d.startup_only && startup.get(name) != Some(&pv) {
                        return Err(format!("'{name}' can only be set at start-up"));
                    }
                }
                settings::check(name, &pv).map(|_| ())
            },
        ));
    for (k, v) in &values {
        node_opts = node_opts.declare_parameter(k, to_ros(v));
    }
    let node_name = NodeName::new(&id.namespace, &id.name).map_err(dds("node name"))?;
    let mut node = context
        .new_node(node_name, node_opts)
        .map_err(dds("node"))?;

    let ep = Endpoints::resolve(ra, &id)?;
    let outputs = Outputs {
        state: publisher(&mut node, &ep.muscle_state, &qos::SENSOR)?,
        wrench: publisher(&mut node, &ep.tendon_force, &qos::SENSOR)?,
        fibres: publisher(&mut node, &ep.fibre_states, &qos::SENSOR)?,
        lattice: publisher(&mut node, &ep.control_lattice, &qos::SENSOR)?,
        markers: publisher(&mut node, &ep.markers, &qos::MARKERS)?,
        info: publisher(&mut node, &ep.model_info, &qos::LATCHED)?,
        diagnostics: publisher(&mut node, &ep.diagnostics, &qos::DIAGNOSTICS)?,
    };
    let mapping = match settings.reset_service_mapping.as_str() {
        "cyclone" => ServiceMapping::Cyclone,
        "basic" => ServiceMapping::Basic,
        _ => ServiceMapping::Enhanced,
    };
    let mut inputs = Inputs {
        activation: subscription(&mut node, &ep.activation, &qos::COMMAND)?,
        array: subscription(&mut node, &ep.activation_array, &qos::COMMAND)?,
        clock: None,
        reset: node
            .create_server::<ResetRequest, ResetResponse>(
                mapping,
                &make_name(&ep.reset)?,
                &ServiceTypeName::new("myolattice", "Reset"),
                qos::SERVICE.clone(),
                qos::SERVICE.clone(),
            )
            .map_err(dds("reset service"))?,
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

    // Shared memory (issue 6), published every step.
    let mut shm = if settings.shm_enable {
        open_shm(&settings, &id, muscle.as_ref())?
    } else {
        None
    };

    // Signals.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(|e| NodeError::Dds(format!("signal: {e}")))?;
    }

    log::info!(
        "node {} on domain {}{}: model '{}', {} fibres, groups [{}], dt {} ms; topics {} {} {} {} {} {} {}; service {}",
        id.fully_qualified(),
        disc.domain_id,
        if disc.localhost_only { " (localhost only)" } else { "" },
        muscle.info().name,
        muscle.state().fibres.len(),
        groups.join(", "),
        dt * 1e3,
        ep.activation,
        ep.activation_array,
        ep.muscle_state,
        ep.tendon_force,
        ep.fibre_states,
        ep.control_lattice,
        ep.markers,
        ep.reset
    );

    let mut lp = Loop {
        settings: settings.clone(),
        id,
        dt,
        start: Instant::now(),
        wall0: Time::now(),
        stats: LoopStats::default(),
        msg_state: MuscleState::default(),
        msg_wrench: WrenchStamped::default(),
        msg_fibres: FibreStates::default(),
        msg_lattice: ControlLattice::default(),
        msg_markers: MarkerArray::default(),
        scratch: Vec::new(),
        excitation: vec![0.0; groups.len().max(1)],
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
        last_fault_log: f64::NEG_INFINITY,
        fault_logged: 0,
        skipped_for_stamp: 0,
    };
    lp.publish_info(muscle.as_ref(), &outputs);
    let catchup_warn = std::cell::Cell::new(f64::NEG_INFINITY);

    // --- the loop ---
    let mut paced_steps: u64 = 0;
    while !stop.load(Ordering::Relaxed) {
        let now = lp.start.elapsed().as_secs_f64();
        if let Some(d) = opts.duration {
            if now >= d {
                break;
            }
        }
        lp.poll_inputs(&inputs, &mut input, muscle.as_mut(), &outputs, now);
        if now - lp.last_param_poll >= 0.1 {
            lp.last_param_poll = now;
            if let Some(new) = read_settings(&node) {
                if new != lp.settings {
                    log::info!("parameters changed");
                    input.set_config(input_config(&new));
                    if new.demo != lp.settings.demo && !new.demo {
                        input.set_all(0.0);
                    }
                    lp.settings = new;
                }
            }
        }
        settings = lp.settings.clone();
        if settings.use_sim_time && inputs.clock.is_none() {
            match subscription::<Clock>(&mut node, &ep.clock, &qos::CLOCK) {
                Ok(s) => {
                    log::info!(
                        "use_sim_time: following {} (rosgraph_msgs/msg/Clock)",
                        ep.clock
                    );
                    inputs.clock = Some(s);
                }
                Err(e) => log::error!("cannot subscribe to {}: {e}", ep.clock),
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
            lp.step_once(muscle.as_mut(), &mut input, &outputs, shm.as_mut(), now);
            if settings.use_sim_time {
                lp.sim_steps_since_origin += 1;
            } else {
                paced_steps += 1;
            }
        }
        if n > 0 && !settings.use_sim_time {
            let lag = lp.start.elapsed().as_secs_f64() - paced_steps as f64 * dt;
            lp.stats.max_lag = lp.stats.max_lag.max(lag);
            lp.stats.sum_lag += lag;
            lp.stats.n_lag += 1;
        }
        let now2 = lp.start.elapsed().as_secs_f64();
        if settings.diagnostics_rate > 0.0 && now2 - lp.last_diag >= 1.0 / settings.diagnostics_rate
        {
            lp.last_diag = now2;
            lp.publish_diagnostics(muscle.as_ref(), &input, &outputs, shm.is_some());
        }
        if settings.marker_rate > 0.0 && now2 - lp.last_marker >= 1.0 / settings.marker_rate {
            lp.last_marker = now2;
            lp.publish_markers(muscle.as_ref(), &outputs);
        }
        if now2 - lp.last_status >= 1.0 {
            lp.last_status = now2;
            lp.status_line(muscle.as_ref(), &input, now2);
        }
        // Sleep to the next deadline.
        let next = if settings.use_sim_time {
            now2 + 0.0005
        } else {
            (paced_steps + 1) as f64 * dt
        };
        let wait = next - lp.start.elapsed().as_secs_f64();
        if wait > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(wait.min(0.01)));
        }
    }

    log::info!(
        "shutting down {} after {} steps ({} skipped, {} step errors)",
        lp.id.fully_qualified(),
        lp.stats.steps,
        lp.stats.skipped_steps,
        lp.stats.step_errors
    );
    drop(shm.take());
    drop(outputs);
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
    log::info!("stopped");
    Ok(())
}

fn input_config(s: &Settings) -> InputConfig {
    InputConfig {
        timeout: s.input_timeout,
        decay_time: s.stale_decay_time,
        warn_interval: s.warn_interval,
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

fn open_shm(
    s: &Settings,
    id: &super::args::NodeIdentity,
    muscle: &dyn MuscleBackend,
) -> Result<Option<crate::shm::ShmPublisher>, NodeError> {
    use crate::shm::{service_name_for, ShmConfig, ShmLayout, ShmPublisher};
    let name =
        service_name_for(&id.namespace, &id.name).map_err(|e| NodeError::Shm(e.to_string()))?;
    let mut cfg = ShmConfig::new(name.clone());
    cfg.max_subscribers = s.shm_max_subscribers;
    if !s.shm_prefix.is_empty() {
        cfg.prefix = Some(s.shm_prefix.clone());
    }
    if !s.shm_root_path.is_empty() {
        cfg.root_path = Some(s.shm_root_path.clone().into());
    }
    let layout = ShmLayout::for_state(muscle.state(), muscle.info().model_hash);
    let p = ShmPublisher::new(&cfg, &layout).map_err(|e| NodeError::Shm(format!("{name}: {e}")))?;
    log::info!("shared memory: iceoryx2 service {name}");
    Ok(Some(p))
}

struct Loop {
    settings: Settings,
    id: super::args::NodeIdentity,
    dt: f64,
    start: Instant,
    wall0: Time,
    stats: LoopStats,
    msg_state: MuscleState,
    msg_wrench: WrenchStamped,
    msg_fibres: FibreStates,
    msg_lattice: ControlLattice,
    msg_markers: MarkerArray,
    scratch: Vec<nalgebra::Vector3<f64>>,
    excitation: Vec<f64>,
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
    last_fault_log: f64,
    fault_logged: u64,
    /// Steps skipped while behind real time: stamps keep following the wall clock.
    skipped_for_stamp: u64,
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
                    + ((self.total_steps + self.skipped_for_stamp) as f64 * self.dt * 1e9).round()
                        as i64,
            )
        }
    }

    fn poll_inputs(
        &mut self,
        inputs: &Inputs,
        input: &mut ActivationInput,
        muscle: &mut dyn MuscleBackend,
        outputs: &Outputs,
        now: f64,
    ) {
        for _ in 0..1000 {
            match inputs.activation.take() {
                Ok(Some((cmd, _))) => {
                    let _ = input.apply_command(now, &cmd);
                }
                Ok(None) => break,
                Err(e) => {
                    self.stats.read_errors += 1;
                    input.note_undecodable(now, &format!("{e:?}"));
                }
            }
        }
        for _ in 0..1000 {
            match inputs.array.take() {
                Ok(Some((arr, _))) => {
                    let _ = input.apply_array(now, &arr.data, arr.layout.data_offset);
                }
                Ok(None) => break,
                Err(e) => {
                    self.stats.read_errors += 1;
                    input.note_undecodable(now, &format!("{e:?}"));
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
                    muscle.reset();
                    if req.clear_excitation {
                        input.clear();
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
                    self.publish_info(muscle, outputs);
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

    fn step_once(
        &mut self,
        muscle: &mut dyn MuscleBackend,
        input: &mut ActivationInput,
        outputs: &Outputs,
        shm: Option<&mut crate::shm::ShmPublisher>,
        now: f64,
    ) {
        let dt = self.dt;
        let sim_t = self.total_steps as f64 * dt;
        input.tick(now, dt);
        let fresh = input.age(now).is_some_and(|a| {
            a <= self.settings.input_timeout || self.settings.input_timeout <= 0.0
        });
        if self.settings.demo && !fresh {
            let e = demo_excitation(sim_t, self.settings.demo_period, self.settings.demo_max);
            self.excitation.iter_mut().for_each(|x| *x = e);
        } else {
            self.excitation.copy_from_slice(input.output());
        }
        if let Err(e) = muscle.set_group_excitations(&self.excitation) {
            self.stats.step_errors += 1;
            log::warn!("set excitation failed: {e}");
        }
        if let Err(e) = muscle.step() {
            self.stats.step_errors += 1;
            if now - self.last_fault_log >= self.settings.warn_interval {
                let extra = self.stats.step_errors - self.fault_logged;
                self.fault_logged = self.stats.step_errors;
                self.last_fault_log = now;
                log::error!(
                    "step failed ({e}); resetting the muscle to rest ({} step errors so far, {} since the last report)",
                    self.stats.step_errors,
                    extra
                );
            }
            muscle.reset();
        }
        self.total_steps += 1;
        self.stats.steps += 1;
        let state = muscle.state();
        if !state_is_finite(state) {
            self.stats.non_finite_states += 1;
            if now - self.last_fault_log >= self.settings.warn_interval {
                self.last_fault_log = now;
                log::error!(
                    "non-finite muscle state; resetting to rest, nothing published ({} so far)",
                    self.stats.non_finite_states
                );
            }
            muscle.reset();
            return;
        }
        if let Some(shm) = shm {
            if let Err(e) = shm.publish(state) {
                self.stats.shm_errors += 1;
                if self.stats.shm_errors < 5 {
                    log::warn!("shared-memory publish failed: {e}");
                }
            }
        }
        let stamp = self.stamp();
        let frame = self.settings.frame_id.clone();
        let k = self.total_steps;
        let every = |rate: f64| {
            let n = steps_per_publish(rate, dt);
            n > 0 && k % n == 0
        };
        if every(self.settings.state_rate) {
            self.msg_state.fill_from(state, stamp, &frame);
            self.msg_wrench.fill_from(state, stamp, &frame);
            self.send(
                P_STATE,
                outputs.state.publish(self.msg_state.clone()).is_ok(),
            );
            self.send(
                P_WRENCH,
                outputs.wrench.publish(self.msg_wrench.clone()).is_ok(),
            );
        }
        if every(self.settings.fibre_rate) {
            self.msg_fibres.fill_from(state, stamp, &frame);
            self.send(
                P_FIBRES,
                outputs.fibres.publish(self.msg_fibres.clone()).is_ok(),
            );
        }
        if every(self.settings.lattice_rate) {
            self.msg_lattice.fill_from(state, stamp, &frame);
            self.send(
                P_LATTICE,
                outputs.lattice.publish(self.msg_lattice.clone()).is_ok(),
            );
        }
    }

    fn send(&mut self, which: usize, ok: bool) {
        if ok {
            self.stats.published[which] += 1;
        } else {
            self.stats.publish_errors += 1;
        }
    }

    fn publish_info(&mut self, muscle: &dyn MuscleBackend, outputs: &Outputs) {
        let mut info = model_info(
            muscle,
            self.settings.state_rate.min(1.0 / self.dt),
            self.settings.marker_rate,
        );
        info.header.set(self.stamp(), &self.settings.frame_id);
        if let Err(e) = outputs.info.publish(info) {
            log::warn!("model_info publish failed: {e:?}");
        }
    }

    fn publish_markers(&mut self, muscle: &dyn MuscleBackend, outputs: &Outputs) {
        let stamp = self.stamp();
        super::markers::build(
            muscle,
            &self.settings,
            stamp,
            &mut self.msg_markers,
            &mut self.scratch,
        );
        let ok = outputs.markers.publish(self.msg_markers.clone()).is_ok();
        self.send(P_MARKERS, ok);
    }

    fn publish_diagnostics(
        &mut self,
        muscle: &dyn MuscleBackend,
        input: &ActivationInput,
        outputs: &Outputs,
        shm: bool,
    ) {
        let c = input.counters();
        let st = &self.stats;
        let rejected = c.non_finite + c.wrong_length + c.unknown_group + c.undecodable;
        let last = &self.last_stats;
        let recent_skips = st.skipped_steps > last.skipped_steps;
        let (level, message) = if st.non_finite_states > 0 || st.step_errors > last.step_errors {
            (
                DiagnosticStatus::ERROR,
                "numerical fault: muscle was reset to rest".to_string(),
            )
        } else if input.is_stale() {
            (
                DiagnosticStatus::WARN,
                "activation input stale: excitation decaying to 0".to_string(),
            )
        } else if recent_skips {
            (
                DiagnosticStatus::WARN,
                "simulation fell behind real time".to_string(),
            )
        } else {
            (DiagnosticStatus::OK, "running".to_string())
        };
        let s = muscle.state();
        let mean_lag = if st.n_lag > 0 {
            st.sum_lag / st.n_lag as f64
        } else {
            0.0
        };
        let values = vec![
            KeyValue::new("steps", st.steps),
            KeyValue::new("sim_time_s", format!("{:.6}", s.time)),
            KeyValue::new("dt_s", self.dt),
            KeyValue::new(
                "tendon_force_N",
                format!("{:.3}", crate::interfaces::tendon_force(s)),
            ),
            KeyValue::new("volume_error", format!("{:.3e}", s.volume_error)),
            KeyValue::new("commands_received", c.received),
            KeyValue::new("commands_accepted", c.accepted),
            KeyValue::new("rejected_non_finite", c.non_finite),
            KeyValue::new("clamped_out_of_range", c.out_of_range),
            KeyValue::new("rejected_wrong_length", c.wrong_length),
            KeyValue::new("rejected_unknown_group", c.unknown_group),
            KeyValue::new("rejected_undecodable", c.undecodable),
            KeyValue::new("rejected_total", rejected),
            KeyValue::new("stale_events", c.stale_events),
            KeyValue::new("input_stale", input.is_stale()),
            KeyValue::new("burst_coalesced", c.coalesced),
            KeyValue::new("skipped_steps", st.skipped_steps),
            KeyValue::new("overrun_events", st.overrun_events),
            KeyValue::new("max_lag_ms", format!("{:.3}", st.max_lag * 1e3)),
            KeyValue::new("mean_lag_ms", format!("{:.3}", mean_lag * 1e3)),
            KeyValue::new("step_errors", st.step_errors),
            KeyValue::new("non_finite_states", st.non_finite_states),
            KeyValue::new("publish_errors", st.publish_errors),
            KeyValue::new("read_errors", st.read_errors),
            KeyValue::new("resets", st.resets),
            KeyValue::new("published_muscle_state", st.published[P_STATE]),
            KeyValue::new("published_tendon_force", st.published[P_WRENCH]),
            KeyValue::new("published_fibre_states", st.published[P_FIBRES]),
            KeyValue::new("published_control_lattice", st.published[P_LATTICE]),
            KeyValue::new("published_markers", st.published[P_MARKERS]),
            KeyValue::new("shm_enabled", shm),
            KeyValue::new("shm_errors", st.shm_errors),
            KeyValue::new("demo", self.settings.demo),
            KeyValue::new("use_sim_time", self.settings.use_sim_time),
        ];
        let msg = DiagnosticArray {
            header: crate::interfaces::std_msgs::Header::new(self.stamp(), ""),
            status: vec![DiagnosticStatus {
                level,
                name: format!("{}: simulation", self.id.fully_qualified()),
                message,
                hardware_id: muscle.info().name,
                values,
            }],
        };
        let ok = outputs.diagnostics.publish(msg).is_ok();
        self.send(P_DIAG, ok);
    }

    fn status_line(&mut self, muscle: &dyn MuscleBackend, input: &ActivationInput, now: f64) {
        let s = muscle.state();
        let c = input.counters();
        let st = self.stats;
        let steps = st.steps - self.last_status_steps;
        let rejected = c.non_finite + c.wrong_length + c.unknown_group + c.undecodable;
        log::info!(
            "t={:.3}s step={} rate={}Hz exc={:.3} act={:.3} F={:.2}N L={:.4}m Verr={:+.2e} lag(max)={:.2}ms rx={} rej={} clamp={} stale={} skipped={}",
            now,
            s.step,
            steps,
            crate::interfaces::mean_excitation(s),
            crate::interfaces::mean_activation(s),
            crate::interfaces::tendon_force(s),
            s.muscle_tendon_length,
            s.volume_error,
            st.max_lag * 1e3,
            c.received,
            rejected,
            c.out_of_range,
            if input.is_stale() { "yes" } else { "no" },
            st.skipped_steps,
        );
        self.last_status_steps = st.steps;
        self.last_stats = st;
        self.stats.max_lag = 0.0;
        self.stats.sum_lag = 0.0;
        self.stats.n_lag = 0;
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
