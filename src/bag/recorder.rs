//! Record a simulation into a bag with the node's topics, types and stamps.

use super::qos::Qos;
use super::writer::{BagSummary, BagWriter, TopicId};
use super::BagError;
use crate::interfaces::builtin_interfaces::Time;
use crate::interfaces::geometry_msgs::WrenchStamped;
use crate::interfaces::myolattice::{
    ActivationCommand, ControlLattice, FibreStates, ModelInfo, MuscleState,
};
use crate::interfaces::{MsgDef, RosMessage};
use crate::mechanics::MuscleState as SimState;

/// Topic names, as the node resolves them.
pub mod topics {
    /// Relative name of the control lattice topic (`myolattice/msg/ControlLattice`).
    pub const CONTROL_LATTICE: &str = "control_lattice";
    /// Relative name of the per-fibre topic (`myolattice/msg/FibreStates`).
    pub const FIBRE_STATES: &str = "fibre_states";
    /// Relative name of the whole-muscle topic (`myolattice/msg/MuscleState`).
    pub const MUSCLE_STATE: &str = "muscle_state";
    /// Relative name of the insertion wrench topic (`geometry_msgs/msg/WrenchStamped`).
    pub const TENDON_FORCE: &str = "tendon_force";
    /// Relative name of the excitation input topic (`myolattice/msg/ActivationCommand`).
    pub const ACTIVATION: &str = "activation";
    /// Relative name of the latched model metadata topic (`myolattice/msg/ModelInfo`).
    pub const MODEL_INFO: &str = "model_info";

    /// Resolve a topic name the ROS way: absolute names stay, `~/x` goes under
    /// the node (`/<ns>/<node>/x`), others under the namespace (`/<ns>/x`).
    ///
    /// ```
    /// use myolattice::bag::topics::resolve;
    /// assert_eq!(resolve("/", "myolattice", "muscle_state"), "/muscle_state");
    /// assert_eq!(resolve("/leg", "myolattice", "~/lattice"), "/leg/myolattice/lattice");
    /// assert_eq!(resolve("/leg", "myolattice", "/abs"), "/abs");
    /// ```
    pub fn resolve(namespace: &str, node: &str, name: &str) -> String {
        let ns = namespace.trim_end_matches('/');
        if name.starts_with('/') {
            name.to_string()
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{ns}/{node}/{rest}")
        } else {
            format!("{ns}/{name}")
        }
    }
}

/// Which topics a [`SimulationRecorder`] writes, and how.
///
/// # Examples
/// ```
/// use myolattice::bag::{RecorderConfig, SimulationRecorder};
/// use myolattice::mechanics::MuscleState;
/// let config = RecorderConfig {
///     namespace: "/leg".into(),
///     every: 2,
///     control_lattice: String::new(), // off
///     fibre_states: String::new(),    // off
///     ..RecorderConfig::default()
/// };
/// assert_eq!(config.resolve(&config.muscle_state), "/leg/muscle_state");
/// let dir = tempfile::tempdir().unwrap();
/// let mut rec = SimulationRecorder::create(dir.path().join("sim"), config, &["all".into()]).unwrap();
/// for step in 1..=4 {
///     let s = MuscleState { time: step as f64 * 1e-3, step, ..Default::default() };
///     rec.record(&s, &[0.5]).unwrap();
/// }
/// let summary = rec.finish().unwrap();
/// // every second step of four, on the namespaced topics; the topics turned off are absent
/// assert_eq!(summary.topic_counts["/leg/muscle_state"], 2);
/// assert_eq!(summary.topic_counts["/leg/activation"], 2);
/// assert!(!summary.topic_counts.contains_key("/leg/control_lattice"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    /// Node namespace (default `/`).
    pub namespace: String,
    /// Node name (default `myolattice`).
    pub node_name: String,
    /// `header.frame_id` of every message (default `muscle`, the node's default).
    pub frame_id: String,
    /// Record every n-th step (default 1: every step).
    pub every: u64,
    /// Added to the simulation time for stamps and log times (ns, default 0:
    /// stamps are simulation time, as the node's).
    pub time_offset_ns: u64,
    /// Topic of the control lattice (relative or absolute; empty = off).
    pub control_lattice: String,
    /// Topic of the fibre states (empty = off).
    pub fibre_states: String,
    /// Topic of the whole-muscle state (empty = off).
    pub muscle_state: String,
    /// Topic of the insertion wrench, `geometry_msgs/msg/WrenchStamped` (empty = off).
    pub tendon_force: String,
    /// Topic of the excitation input actually applied, one value per group (empty = off).
    pub activation: String,
    /// Topic of the model metadata, written once (empty = off).
    pub model_info: String,
    /// QoS of the state topics (default: the node's, sensor data = best effort keep-last 5).
    pub qos: Qos,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            namespace: "/".into(),
            node_name: "myolattice".into(),
            frame_id: "muscle".into(),
            every: 1,
            time_offset_ns: 0,
            control_lattice: topics::CONTROL_LATTICE.into(),
            fibre_states: topics::FIBRE_STATES.into(),
            muscle_state: topics::MUSCLE_STATE.into(),
            tendon_force: topics::TENDON_FORCE.into(),
            activation: topics::ACTIVATION.into(),
            model_info: topics::MODEL_INFO.into(),
            qos: Qos::sensor_data(),
        }
    }
}

impl RecorderConfig {
    /// Absolute name of a configured topic.
    pub fn resolve(&self, name: &str) -> String {
        topics::resolve(&self.namespace, &self.node_name, name)
    }
}

/// Writes one set of messages per (recorded) simulation step.
///
/// Message buffers are reused, so recording a step allocates only when the
/// fibre count grows.
///
/// # Examples
/// ```
/// use myolattice::bag::{BagReader, RecorderConfig, SimulationRecorder};
/// use myolattice::mechanics::MuscleState;
/// let dir = tempfile::tempdir().unwrap();
/// let mut rec = SimulationRecorder::create(dir.path().join("sim"), RecorderConfig::default(), &["all".into()]).unwrap();
/// let mut s = MuscleState { time: 0.001, step: 1, ..Default::default() };
/// rec.record(&s, &[0.2]).unwrap();
/// s.time = 0.002; s.step = 2;
/// rec.record(&s, &[0.3]).unwrap();
/// let summary = rec.finish().unwrap();
/// assert_eq!(summary.topic_counts["/muscle_state"], 2);
/// let r = BagReader::open(dir.path().join("sim")).unwrap();
/// let m: Vec<(u64, myolattice::interfaces::myolattice::MuscleState)> = r.decode("/muscle_state").unwrap();
/// assert_eq!(m[1].0, 2_000_000);
/// ```
#[derive(Debug)]
pub struct SimulationRecorder {
    bag: BagWriter,
    config: RecorderConfig,
    ids: [Option<TopicId>; 6],
    group_names: Vec<String>,
    lattice: ControlLattice,
    fibres: FibreStates,
    muscle: MuscleState,
    wrench: WrenchStamped,
    command: ActivationCommand,
    calls: u64,
}

/// Stamp in ns of a simulation time (s), rounded to the nearest ns, never negative.
///
/// # Examples
/// ```
/// use myolattice::bag::recorder::stamp_ns;
/// assert_eq!(stamp_ns(1.5, 0), 1_500_000_000);
/// assert_eq!(stamp_ns(0.25, 7), 250_000_007);
/// // rounded to the nearest nanosecond
/// assert_eq!(stamp_ns(0.6e-9, 0), 1);
/// assert_eq!(stamp_ns(0.4e-9, 0), 0);
/// // negative and non-finite times stamp at the offset
/// assert_eq!(stamp_ns(-2.0, 5), 5);
/// assert_eq!(stamp_ns(f64::NAN, 5), 5);
/// ```
pub fn stamp_ns(time: f64, offset_ns: u64) -> u64 {
    let t = if time.is_finite() && time > 0.0 {
        (time * 1e9).round() as u64
    } else {
        0
    };
    t.saturating_add(offset_ns)
}

impl SimulationRecorder {
    /// Create the bag `dir` and its topics. `group_names` are the muscle's
    /// excitation groups (the `activation` topic names them).
    pub fn create(
        dir: impl AsRef<std::path::Path>,
        config: RecorderConfig,
        group_names: &[String],
    ) -> Result<Self, BagError> {
        // before the bag folder exists: a refused setting leaves nothing behind
        if config.every == 0 {
            return Err(BagError::RecorderConfig {
                field: "every",
                value: "0".into(),
                reason: "must be at least 1 (record every n-th step)",
            });
        }
        let mut bag = BagWriter::create(dir)?;
        let q = config.qos;
        let mut add = |name: &str, def: &MsgDef, qos: Qos| -> Result<Option<TopicId>, BagError> {
            if name.is_empty() {
                return Ok(None);
            }
            bag.add_topic_def(&config.resolve(name), def, &qos)
                .map(Some)
        };
        let ids = [
            add(&config.control_lattice, ControlLattice::DEF, q)?,
            add(&config.fibre_states, FibreStates::DEF, q)?,
            add(&config.muscle_state, MuscleState::DEF, q)?,
            add(&config.tendon_force, WrenchStamped::DEF, q)?,
            add(
                &config.activation,
                ActivationCommand::DEF,
                Qos::reliable(10),
            )?,
            add(&config.model_info, ModelInfo::DEF, Qos::transient_local(1))?,
        ];
        Ok(Self {
            bag,
            config,
            ids,
            group_names: group_names.to_vec(),
            lattice: ControlLattice::default(),
            fibres: FibreStates::default(),
            muscle: MuscleState::default(),
            wrench: WrenchStamped::default(),
            command: ActivationCommand {
                group_names: group_names.to_vec(),
                ..Default::default()
            },
            calls: 0,
        })
    }

    /// The underlying writer (e.g. to add topics of your own).
    pub fn bag_mut(&mut self) -> &mut BagWriter {
        &mut self.bag
    }

    /// Write the model metadata once (stamp = the first recorded time, or 0).
    pub fn record_model_info(&mut self, info: &ModelInfo) -> Result<(), BagError> {
        if let Some(id) = self.ids[5] {
            let mut m = info.clone();
            let ns = self.config.time_offset_ns;
            m.header
                .set(Time::from_nanos(ns as i64), &self.config.frame_id);
            self.bag.write(id, ns, &m)?;
        }
        Ok(())
    }

    /// Record the state after a step and the excitation applied for it (one
    /// value per group, or empty to skip the `activation` topic this step).
    /// Only every `config.every`-th call writes.
    pub fn record(&mut self, state: &SimState, excitation: &[f64]) -> Result<(), BagError> {
        self.calls += 1;
        if (self.calls - 1) % self.config.every != 0 {
            return Ok(());
        }
        let ns = stamp_ns(state.time, self.config.time_offset_ns);
        let stamp = Time::from_nanos(ns as i64);
        let frame = self.config.frame_id.as_str();
        if let Some(id) = self.ids[0] {
            self.lattice.fill_from(state, stamp, frame);
            self.bag.write(id, ns, &self.lattice)?;
        }
        if let Some(id) = self.ids[1] {
            self.fibres.fill_from(state, stamp, frame);
            self.bag.write(id, ns, &self.fibres)?;
        }
        if let Some(id) = self.ids[2] {
            self.muscle.fill_from(state, stamp, frame);
            self.bag.write(id, ns, &self.muscle)?;
        }
        if let Some(id) = self.ids[3] {
            self.wrench.fill_from(state, stamp, frame);
            self.bag.write(id, ns, &self.wrench)?;
        }
        if let (Some(id), false) = (self.ids[4], excitation.is_empty()) {
            self.command.header.set(stamp, frame);
            if self.command.group_names.len() != excitation.len() {
                self.command.group_names.clear();
                if excitation.len() == self.group_names.len() {
                    self.command
                        .group_names
                        .extend(self.group_names.iter().cloned());
                }
            }
            self.command.excitation.clear();
            self.command.excitation.extend(excitation.iter().map(|&e| {
                if e.is_finite() {
                    e.clamp(0.0, 1.0)
                } else {
                    0.0
                }
            }));
            self.bag.write(id, ns, &self.command)?;
        }
        Ok(())
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.bag.message_count()
    }

    /// Close the bag (also done on drop).
    pub fn finish(self) -> Result<BagSummary, BagError> {
        self.bag.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_setting_creates_no_bag() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("bag");
        let config = RecorderConfig {
            every: 0,
            ..RecorderConfig::default()
        };
        let e = SimulationRecorder::create(&dir, config, &["all".into()]).unwrap_err();
        assert!(
            matches!(e, BagError::RecorderConfig { field: "every", .. }),
            "{e}"
        );
        assert!(e.to_string().starts_with("RecorderConfig.every = 0"), "{e}");
        assert!(!dir.exists(), "the bag folder was created");
    }
}
