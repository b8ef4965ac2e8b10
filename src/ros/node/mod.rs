//! The running node: start-up, the 1 kHz real-time loop and shutdown. Each job has its own
//! module:
//! * [`discovery`]: the ROS environment, the DDS participant, namesakes on the graph;
//! * `parameters`: declared parameters, the validator and the run-time read-back;
//! * [`endpoints`]: resolved names, DDS writers, readers, the reset server, shared memory;
//! * [`pacing`] (pure): steps due, catch-up limit, stamps, publication dividers;
//! * `inputs`: draining the readers each pass;
//! * [`muscle`]: one muscle's per-step path without DDS;
//! * [`faults`] (pure): the fault policy;
//! * [`publish`]: the reused output messages and their writes;
//! * [`diagnostics`]: counters, `/diagnostics` and the status line.

pub mod diagnostics;
pub mod discovery;
pub mod endpoints;
pub mod faults;
mod inputs;
pub mod muscle;
pub mod pacing;
mod parameters;
pub mod publish;

pub use diagnostics::{MuscleStats, Published};
pub use discovery::{discovery_from_env, DiscoveryConfig, NAME_COLLISION_WAIT};
pub use endpoints::{shm_joint_service_name, shm_service_name, Endpoints};
pub use faults::{
    blame_kinematic_input, state_is_finite, FaultCounters, FaultPolicy, FaultVerdict, LogThrottle,
    StopReason, SAVE_EVERY_STEPS,
};
pub use muscle::{MuscleCore, StepOutcome};
pub use pacing::{publishes_at, steps_per_publish, ClockEvent, Due, Pacer};
pub use publish::{DueOutputs, OutputMessages};

use self::diagnostics::LoopStats;
use self::discovery::NameCollisions;
use self::endpoints::{MuscleInputs, NodeInputs, Outputs};
use super::args::{ParamValue, RosArgs, RosArgsError};
use super::backend::{BackendStepError, MuscleBackend};
use super::factory::{load_backend, BackendError, BackendSpec};
use super::muscles::{MusclesFile, MusclesFileError};
use super::settings::{ParamError, Settings};
use crate::interfaces::builtin_interfaces::Time;
use crate::mechanics::{Stepper, StepperError};
use ros2_client::NodeName;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Errors that stop the node from starting (or, [`NodeError::Fault`], stop it running).
/// Each names what failed and where, and keeps the cause as its
/// [`std::error::Error::source`].
///
/// # Examples
/// ```
/// use myolattice::ros::node::discovery_from_env;
/// let e = discovery_from_env(|k| (k == "ROS_DOMAIN_ID").then(|| "x".into())).unwrap_err();
/// assert_eq!(e.to_string(), "environment variable ROS_DOMAIN_ID=\"x\": must be an integer in [0, 232]");
/// ```
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// Bad `--ros-args`.
    #[error(transparent)]
    Args(#[from] RosArgsError),
    /// A start-up parameter value is invalid.
    #[error("parameter")]
    Parameter(#[source] ParamError),
    /// `--muscles` given with `--model` or `--config`.
    #[error(
        "--muscles cannot be combined with --model or --config (name them in the muscles file)"
    )]
    MusclesWithModel,
    /// The muscles of a node do not share one time step.
    #[error("muscle '{muscle}' has dt {dt} s, the first muscle {first} s: all muscles of a node step together")]
    DtMismatch {
        /// The muscle.
        muscle: String,
        /// Its time step (s).
        dt: f64,
        /// The first muscle's (s).
        first: f64,
    },
    /// The stepping threads could not start.
    #[error("stepping threads")]
    Threads(#[source] StepperError),
    /// Bad environment variable.
    #[error("environment variable {name}={value:?}: {reason}")]
    Env {
        /// Variable.
        name: &'static str,
        /// Its value.
        value: String,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// The muscle could not be built.
    #[error(transparent)]
    Backend(#[from] BackendError),
    /// The DDS domain participant could not be created.
    #[error("DDS domain participant on domain {domain_id}: {reason}")]
    Participant {
        /// ROS_DOMAIN_ID.
        domain_id: u16,
        /// What RustDDS reported.
        reason: String,
    },
    /// A DDS entity (context, topic, publisher, subscription, service, spinner) could not be
    /// created.
    #[error("DDS: cannot create {entity}")]
    Dds {
        /// Which entity, with its topic or service name.
        entity: String,
        /// What ros2-client reported.
        #[source]
        source: ros2_client::CreateError,
    },
    /// The node itself could not be created.
    #[error("DDS: cannot create node {name}")]
    Node {
        /// Its fully qualified name.
        name: String,
        /// What ros2-client reported.
        #[source]
        source: ros2_client::NodeCreateError,
    },
    /// A resolved name is not a valid ROS name.
    #[error("invalid ROS name {name:?}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        #[source]
        source: ros2_client::names::NameError,
    },
    /// A thread of the node could not start, or a signal handler could not be installed.
    #[error("cannot start the {what}")]
    Os {
        /// The thread or handler.
        what: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The node, namespace or muscle name makes no valid shared-memory service name.
    #[error("shared memory: no valid service name for node {node}{}", muscle.as_deref().map(|m| format!(", muscle '{m}'")).unwrap_or_default())]
    ShmName {
        /// The node's fully qualified name.
        node: String,
        /// The muscle's name in the muscles file, if any.
        muscle: Option<String>,
        /// Why.
        #[source]
        source: Box<crate::shm::ShmError>,
    },
    /// A shared-memory service could not be set up.
    #[error("shared memory: service {service}")]
    Shm {
        /// The iceoryx2 service.
        service: String,
        /// Why.
        #[source]
        source: Box<crate::shm::ShmError>,
    },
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

/// What `myolattice node` was asked to do.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{ParamValue, RosArgs};
/// use myolattice::ros::{BackendSpec, NodeRunOptions};
/// // `myolattice node --synthetic --duration 2 --ros-args -r __ns:=/leg -p state_rate:=500.0`
/// let argv = ["--ros-args", "-r", "__ns:=/leg", "-p", "state_rate:=500.0"];
/// let opts = NodeRunOptions {
///     backend: BackendSpec { synthetic: true, ..Default::default() },
///     ros_args: RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap(),
///     duration: Some(2.0),
///     ..Default::default()
/// };
/// // what the node will be called and which parameters it starts with
/// let id = opts.ros_args.node_identity("myolattice", "/").unwrap();
/// assert_eq!(id.fully_qualified(), "/leg/myolattice");
/// assert_eq!(opts.ros_args.parameters_for(&id).unwrap()["state_rate"], ParamValue::Double(500.0));
/// assert!(opts.muscles.is_none() && !opts.demo);
/// ```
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

/// What the parallel part of a step touches: the muscle and its result.
struct Slot {
    backend: Box<dyn MuscleBackend>,
    result: Result<(), BackendStepError>,
}

/// One muscle: its per-step state and its endpoints.
struct Channel {
    /// Name in the muscles file (`None`: the node's single muscle).
    name: Option<String>,
    core: MuscleCore,
    ep: Endpoints,
    outputs: Outputs,
    inputs: MuscleInputs,
    shm: Option<crate::shm::ShmPublisher>,
    scratch: Vec<nalgebra::Vector3<f64>>,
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
            return Err(NodeError::MusclesWithModel);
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

/// The muscles of `entries`, all with one time step.
fn load_muscles(entries: &[NamedSpec]) -> Result<Vec<Slot>, NodeError> {
    let mut slots = Vec::with_capacity(entries.len());
    for (name, spec) in entries {
        let backend = load_backend(spec).map_err(|e| match name {
            Some(n) => BackendError::Named {
                name: n.clone(),
                source: Box::new(e),
            },
            None => e,
        })?;
        slots.push(Slot {
            backend,
            result: Ok(()),
        });
    }
    let dt = slots[0].backend.dt();
    for ((name, _), s) in entries.iter().zip(&slots) {
        if s.backend.dt() != dt {
            return Err(NodeError::DtMismatch {
                muscle: name.as_deref().unwrap_or("?").to_string(),
                dt: s.backend.dt(),
                first: dt,
            });
        }
    }
    Ok(slots)
}

/// Runs the node until SIGINT/SIGTERM (or `duration`).
///
/// # Failures
/// [`NodeError`] when it cannot start, or [`NodeError::Fault`] after a clean stop caused by
/// persistent numerical faults.
///
/// # Examples
/// ```no_run
/// use myolattice::ros::{run, BackendSpec, NodeError, NodeRunOptions};
/// // opens DDS: run it inside scripts/netns-run
/// let opts = NodeRunOptions {
///     backend: BackendSpec { synthetic: true, ..Default::default() },
///     duration: Some(1.0),
///     ..Default::default()
/// };
/// match run(opts) {
///     Ok(()) => {}                                   // the duration ran out (or SIGINT)
///     Err(NodeError::Fault(why)) => eprintln!("stopped cleanly: {why}"),
///     Err(e) => panic!("could not run: {}", myolattice::ros::error_chain(&e)),
/// }
/// ```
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
    let settings = Settings::from_map(&values).map_err(NodeError::Parameter)?;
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
    let mut slots = load_muscles(&entries)?;
    let dt = slots[0].backend.dt();
    let stepper = super::real::stepper(threads, slots.len()).map_err(NodeError::Threads)?;

    // --- DDS ---
    let disc = discovery_from_env(|k| std::env::var(k).ok())?;
    let context = discovery::context(&disc)?;
    let read_only = settings.parameters_read_only;
    let (node_opts, arm) = parameters::node_options(&values, read_only);
    let node_name = NodeName::new(&id.namespace, &id.name).map_err(|source| NodeError::Name {
        name: id.fully_qualified(),
        source,
    })?;
    let mut node = context
        .new_node(node_name, node_opts)
        .map_err(|source| NodeError::Node {
            name: id.fully_qualified(),
            source,
        })?;
    arm();
    let own_gid = context.participant_entities_info().gid();

    let shared = Endpoints::resolve(ra, &id)?;
    let mut channels = Vec::with_capacity(slots.len());
    for ((name, _), slot) in entries.iter().zip(&slots) {
        let ep = Endpoints::resolve_for(ra, &id, name.as_deref())?;
        let b = slot.backend.as_ref();
        let outputs = Outputs::new(&mut node, &ep)?;
        let inputs = MuscleInputs::new(&mut node, &ep)?;
        let shm = if settings.shm_enable {
            Some(endpoints::open_shm(&settings, &id, name.as_deref(), b)?)
        } else {
            None
        };
        let label = match name {
            Some(n) => format!("{}/{n}", id.fully_qualified()),
            None => id.fully_qualified(),
        };
        channels.push(Channel {
            name: name.clone(),
            core: MuscleCore::new(label, b, &settings),
            ep,
            outputs,
            inputs,
            shm,
            scratch: Vec::new(),
        });
    }
    discovery::cap_samples(
        channels
            .iter()
            .flat_map(|c| {
                [
                    &c.ep.activation,
                    &c.ep.activation_array,
                    &c.ep.muscle_tendon_length,
                ]
            })
            .chain([&shared.joint_states]),
    );
    let any_joints = channels.iter().any(|c| !c.core.kin.coupling().is_empty());
    let mut inputs = NodeInputs::new(
        &mut node,
        &shared,
        &settings,
        &id,
        settings.shm_enable && any_joints,
    )?;

    // Spinner: graph, parameters, discovery.
    let spinner = node.spinner().map_err(|source| NodeError::Dds {
        entity: "spinner".into(),
        source,
    })?;
    let spin_thread = std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = smol::block_on(spinner.spin()) {
                log::error!("ROS spinner stopped: {e:?}");
            }
        })
        .map_err(|source| NodeError::Os {
            what: "ros-spinner thread",
            source,
        })?;
    let mut collisions = NameCollisions::new(node.status_receiver(), own_gid, id.fully_qualified());
    if settings.name_collision == "refuse" {
        collisions.refuse()?;
    }

    // Signals.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|source| NodeError::Os {
            what: "SIGINT/SIGTERM handler",
            source,
        })?;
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
            c.core.label,
            disc.domain_id,
            if disc.localhost_only { " (localhost only)" } else { "" },
            b.info().name,
            b.state().fibres.len(),
            b.group_names().join(", "),
            c.core.joint_names().join(", "),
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

    let scheduling = match helper_scheduling {
        // the loop itself: one priority above its helpers
        super::realtime::Scheduling::Fifo(_) => super::realtime::apply(settings.realtime_priority),
        other => other,
    };
    let mut lp = Loop {
        policy: FaultPolicy::new(settings.max_consecutive_faults, dt),
        pacer: Pacer::new(dt, Time::now().as_nanos(), settings.use_sim_time),
        settings,
        id,
        dt,
        start: Instant::now(),
        stats: LoopStats::default(),
        last_status: 0.0,
        last_diag: f64::NEG_INFINITY,
        last_marker: f64::NEG_INFINITY,
        last_param_poll: 0.0,
        last_stats: LoopStats::default(),
        last_status_steps: 0,
        fatal: None,
        name_collision: None,
        scheduling,
    };
    match &lp.scheduling {
        super::realtime::Scheduling::Refused { .. } => {
            log::warn!("step loop scheduling: {}", lp.scheduling.describe())
        }
        other => log::info!(
            "step loop scheduling: {} (helper threads {})",
            other.describe(),
            super::realtime::helper_priority(lp.settings.realtime_priority)
        ),
    }
    for (c, s) in channels.iter().zip(&slots) {
        lp.publish_info(c, s);
    }
    let mut catchup_warn = f64::NEG_INFINITY;

    // --- the loop ---
    while !stop.load(Ordering::Relaxed) && lp.fatal.is_none() {
        let now = lp.start.elapsed().as_secs_f64();
        if opts.duration.is_some_and(|d| now >= d) {
            break;
        }
        lp.poll_inputs(&mut inputs, &mut channels, &mut slots, now);
        if now - lp.last_param_poll >= 0.1 {
            lp.last_param_poll = now;
            if let Some(other) = collisions.take_new() {
                log::warn!(
                    "another node named {} is on the graph ({other}): both answer the same parameter and reset services; rename one (-r __node:=NAME)",
                    lp.id.fully_qualified()
                );
                lp.name_collision = Some(other);
            }
            if let Some(new) = parameters::poll(&node, read_only, &lp.settings) {
                log::info!("parameters changed");
                for c in &mut channels {
                    c.core.apply_settings(&lp.settings, &new);
                }
                if new.use_sim_time != lp.settings.use_sim_time {
                    let at = lp.start.elapsed().as_secs_f64();
                    lp.pacer
                        .switch(new.use_sim_time, at, Time::now().as_nanos());
                    if new.use_sim_time {
                        log::info!("use_sim_time true: steps follow /clock from its next message");
                    } else {
                        log::info!("use_sim_time false: steps follow the wall clock again");
                    }
                }
                lp.policy = FaultPolicy::new(new.max_consecutive_faults, dt);
                lp.settings = new;
            }
        }
        if lp.settings.use_sim_time {
            inputs.follow_clock(&mut node, &shared.clock);
        }
        // How many steps are due?
        let max = lp.settings.max_catchup_steps as u64;
        let due = lp.pacer.due(now, max);
        if due.skipped > 0 {
            lp.stats.skipped_steps += due.skipped;
            lp.stats.overrun_events += 1;
            if now - catchup_warn > lp.settings.warn_interval {
                catchup_warn = now;
                log::warn!(
                    "simulation {} steps behind real time: skipping {} (max_catchup_steps {max})",
                    due.behind,
                    due.skipped
                );
            }
        }
        for _ in 0..due.run {
            lp.step_all(&mut channels, &mut slots, &stepper, now);
            if lp.fatal.is_some() {
                break;
            }
        }
        if due.run > 0 {
            if let Some(lag) = lp.pacer.lag(lp.start.elapsed().as_secs_f64()) {
                lp.stats.lag(lag);
            }
        }
        let now2 = lp.start.elapsed().as_secs_f64();
        if lp.fatal.is_some()
            || (lp.settings.diagnostics_rate > 0.0
                && now2 - lp.last_diag >= 1.0 / lp.settings.diagnostics_rate)
        {
            lp.last_diag = now2;
            lp.publish_diagnostics(
                &mut channels,
                &slots,
                &inputs.diagnostics,
                inputs.shm_joints.is_some(),
            );
        }
        if lp.settings.marker_rate > 0.0 && now2 - lp.last_marker >= 1.0 / lp.settings.marker_rate {
            lp.last_marker = now2;
            let stamp = lp.pacer.stamp();
            for (c, s) in channels.iter_mut().zip(&slots) {
                c.outputs.send_markers(
                    s.backend.as_ref(),
                    &lp.settings,
                    stamp,
                    &mut c.core.messages,
                    &mut c.scratch,
                    &mut c.core.stats,
                );
            }
        }
        if now2 - lp.last_status >= 1.0 {
            lp.last_status = now2;
            lp.status_lines(&channels, &slots, now2);
        }
        // Sleep to the next deadline.
        let wait = lp.pacer.next_deadline(now2) - lp.start.elapsed().as_secs_f64();
        if wait > 0.0 && lp.fatal.is_none() {
            std::thread::sleep(Duration::from_secs_f64(wait.min(0.01)));
        }
    }

    log::info!(
        "shutting down {} after {} steps ({} skipped, {} step errors)",
        lp.id.fully_qualified(),
        lp.stats.steps,
        lp.stats.skipped_steps,
        channels
            .iter()
            .map(|c| c.core.stats.step_errors)
            .sum::<u64>()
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

/// The loop's state: settings, pacing, node-wide counters and timers.
struct Loop {
    settings: Settings,
    policy: FaultPolicy,
    pacer: Pacer,
    id: super::args::NodeIdentity,
    dt: f64,
    start: Instant,
    stats: LoopStats,
    last_status: f64,
    last_diag: f64,
    last_marker: f64,
    last_param_poll: f64,
    last_stats: LoopStats,
    last_status_steps: u64,
    /// Set when persistent faults stop the node.
    fatal: Option<String>,
    /// Another node with this name, once seen.
    name_collision: Option<String>,
    /// How the step loop is scheduled (`realtime_priority`).
    scheduling: super::realtime::Scheduling,
}

impl Loop {
    /// One step of every muscle: inputs (sequential), the mechanics (in parallel), outputs.
    fn step_all(
        &mut self,
        channels: &mut [Channel],
        slots: &mut [Slot],
        stepper: &Stepper,
        now: f64,
    ) {
        let sim_t = self.pacer.total_steps() as f64 * self.dt;
        for (c, s) in channels.iter_mut().zip(slots.iter_mut()) {
            c.core
                .prepare(s.backend.as_mut(), &self.settings, now, sim_t);
        }
        stepper.for_each_mut(slots, |s| s.result = s.backend.step());
        self.pacer.begin_step();
        self.stats.steps += 1;
        let stamp = self.pacer.stamp();
        let step = self.pacer.total_steps();
        for (c, s) in channels.iter_mut().zip(slots.iter_mut()) {
            let result = std::mem::replace(&mut s.result, Ok(()));
            let outcome = c.core.finish(
                s.backend.as_mut(),
                result,
                step,
                stamp,
                &self.settings,
                &self.policy,
                now,
            );
            match outcome {
                StepOutcome::Fault { stop } => {
                    if self.fatal.is_none() {
                        self.fatal = stop;
                    }
                }
                StepOutcome::Good(due) => {
                    let core = &mut c.core;
                    if let Some(shm) = c.shm.as_mut() {
                        if let Err(e) = shm.publish_with_torques(s.backend.state(), &core.torques) {
                            core.stats.shm_errors += 1;
                            if core.stats.shm_errors < 5 {
                                log::warn!(
                                    "{}: shared-memory publish failed: {}",
                                    core.label,
                                    crate::error_chain(&e)
                                );
                            }
                        }
                    }
                    if due.any() {
                        c.outputs.send(
                            &core.messages,
                            due,
                            !core.torques.is_empty(),
                            &mut core.stats,
                        );
                    }
                }
            }
        }
        self.pacer.end_step();
    }

    /// Writes the latched `model_info` of one muscle.
    fn publish_info(&self, c: &Channel, s: &Slot) {
        c.outputs.send_info(
            s.backend.as_ref(),
            &self.settings,
            self.dt,
            self.pacer.stamp(),
            &c.core.label,
        );
    }
}
