//! Endpoints: the resolved topic and service names, and the DDS publishers, subscriptions,
//! server and shared-memory services the node creates on them.

use super::NodeError;
use crate::interfaces::diagnostic_msgs::DiagnosticArray;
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
use crate::ros::args::{NodeIdentity, RosArgs, RosArgsError};
use crate::ros::backend::MuscleBackend;
use crate::ros::qos;
use crate::ros::settings::Settings;
use crate::shm::{ShmConfig, ShmJointSubscriber, ShmLayout, ShmPublisher};
use ros2_client::{
    MessageTypeName, Name, Node, Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName,
    Subscription,
};

impl ros2_client::Message for ResetRequest {}
impl ros2_client::Message for ResetResponse {}

/// Resolved names of every endpoint (after namespace and remaps).
///
/// # Examples
/// ```
/// use myolattice::ros::args::RosArgs;
/// use myolattice::ros::node::Endpoints;
/// let ra = RosArgs::parse(["--ros-args", "-r", "__ns:=/leg"].map(String::from)).unwrap();
/// let id = ra.node_identity("myolattice", "/").unwrap();
/// let ep = Endpoints::resolve_for(&ra, &id, Some("soleus")).unwrap();
/// assert_eq!(ep.muscle_state, "/leg/soleus/muscle_state");
/// assert_eq!(ep.joint_states, "/leg/joint_states");
/// ```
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
    ///
    /// # Failures
    /// [`RosArgsError`] when a remap makes a name invalid.
    pub fn resolve(ra: &RosArgs, id: &NodeIdentity) -> Result<Self, RosArgsError> {
        Self::resolve_for(ra, id, None)
    }

    /// Resolves every endpoint name of one muscle; `muscle` = its name in a muscles file,
    /// whose topics then live under `<muscle>/`.
    ///
    /// # Failures
    /// [`RosArgsError`] when a remap makes a name invalid.
    pub fn resolve_for(
        ra: &RosArgs,
        id: &NodeIdentity,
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

/// The DDS writers of one muscle.
pub(super) struct Outputs {
    pub(super) state: Publisher<MuscleState>,
    pub(super) wrench: Publisher<WrenchStamped>,
    pub(super) fibres: Publisher<FibreStates>,
    pub(super) lattice: Publisher<ControlLattice>,
    pub(super) markers: Publisher<MarkerArray>,
    pub(super) info: Publisher<ModelInfo>,
    pub(super) torques: Publisher<JointState>,
}

impl Outputs {
    pub(super) fn new(node: &mut Node, ep: &Endpoints) -> Result<Self, NodeError> {
        Ok(Self {
            state: publisher(node, &ep.muscle_state, &qos::SENSOR)?,
            wrench: publisher(node, &ep.tendon_force, &qos::SENSOR)?,
            fibres: publisher(node, &ep.fibre_states, &qos::SENSOR)?,
            lattice: publisher(node, &ep.control_lattice, &qos::SENSOR)?,
            markers: publisher(node, &ep.markers, &qos::MARKERS)?,
            info: publisher(node, &ep.model_info, &qos::LATCHED)?,
            torques: publisher(node, &ep.joint_torques, &qos::SENSOR)?,
        })
    }
}

/// The DDS readers of one muscle.
pub(super) struct MuscleInputs {
    pub(super) activation: Subscription<ActivationCommand>,
    pub(super) array: Subscription<Float64MultiArray>,
    pub(super) length: Subscription<Float64MultiArray>,
}

impl MuscleInputs {
    pub(super) fn new(node: &mut Node, ep: &Endpoints) -> Result<Self, NodeError> {
        Ok(Self {
            activation: subscription(node, &ep.activation, &qos::COMMAND)?,
            array: subscription(node, &ep.activation_array, &qos::COMMAND)?,
            length: subscription(node, &ep.muscle_tendon_length, &qos::COMMAND)?,
        })
    }
}

/// The endpoints every muscle of the node shares.
pub(super) struct NodeInputs {
    pub(super) joint_states: Subscription<JointState>,
    pub(super) shm_joints: Option<ShmJointSubscriber>,
    /// Created when use_sim_time is first true (avoids a second /clock topic type
    /// beside ros2-client's own one while sim time is off).
    pub(super) clock: Option<Subscription<Clock>>,
    pub(super) reset: Server<ResetRequest, ResetResponse>,
    pub(super) diagnostics: Publisher<DiagnosticArray>,
}

impl NodeInputs {
    /// `shm_joints`: also open the shared-memory kinematic input.
    pub(super) fn new(
        node: &mut Node,
        shared: &Endpoints,
        settings: &Settings,
        id: &NodeIdentity,
        shm_joints: bool,
    ) -> Result<Self, NodeError> {
        let mapping = match settings.reset_service_mapping.as_str() {
            "cyclone" => ServiceMapping::Cyclone,
            "basic" => ServiceMapping::Basic,
            _ => ServiceMapping::Enhanced,
        };
        Ok(Self {
            joint_states: subscription(node, &shared.joint_states, &qos::KINEMATICS)?,
            shm_joints: if shm_joints {
                Some(open_shm_joints(settings, id)?)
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
                .map_err(|source| NodeError::Dds {
                    entity: format!("service {}", shared.reset),
                    source,
                })?,
            diagnostics: publisher(node, &shared.diagnostics, &qos::DIAGNOSTICS)?,
        })
    }

    /// Subscribes to `/clock` (rosgraph_msgs/msg/Clock) once use_sim_time is first on.
    pub(super) fn follow_clock(&mut self, node: &mut Node, clock: &str) {
        if self.clock.is_some() {
            return;
        }
        match subscription::<Clock>(node, clock, &qos::CLOCK) {
            Ok(s) => {
                log::info!("use_sim_time: following {clock} (rosgraph_msgs/msg/Clock)");
                self.clock = Some(s);
            }
            Err(e) => log::error!("cannot subscribe to {clock}: {e}"),
        }
    }
}

fn topic_type<M: RosMessage>() -> MessageTypeName {
    let def = M::DEF;
    MessageTypeName::new(def.package(), def.name())
}

fn make_name(fqn: &str) -> Result<Name, NodeError> {
    Name::parse(fqn).map_err(|source| NodeError::Name {
        name: fqn.to_string(),
        source,
    })
}

fn publisher<M: RosMessage>(
    node: &mut Node,
    fqn: &str,
    q: &QosProfile,
) -> Result<Publisher<M>, NodeError> {
    let dds = |source| NodeError::Dds {
        entity: format!("publisher {fqn}"),
        source,
    };
    let topic = node
        .create_topic(&make_name(fqn)?, topic_type::<M>(), q)
        .map_err(dds)?;
    node.create_publisher::<M>(&topic, Some(q.clone()))
        .map_err(dds)
}

fn subscription<M: RosMessage>(
    node: &mut Node,
    fqn: &str,
    q: &QosProfile,
) -> Result<Subscription<M>, NodeError> {
    let dds = |source| NodeError::Dds {
        entity: format!("subscription {fqn}"),
        source,
    };
    let topic = node
        .create_topic(&make_name(fqn)?, topic_type::<M>(), q)
        .map_err(dds)?;
    node.create_subscription::<M>(&topic, Some(q.clone()))
        .map_err(dds)
}

fn shm_config(s: &Settings, name: String) -> ShmConfig {
    let mut cfg = ShmConfig::new(name);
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
///
/// # Failures
/// [`NodeError::ShmName`] when the names do not make a valid service name.
///
/// # Examples
/// ```
/// use myolattice::ros::args::RosArgs;
/// use myolattice::ros::node::{shm_joint_service_name, shm_service_name};
/// let ra = RosArgs::parse(["--ros-args", "-r", "__ns:=/leg"].map(String::from)).unwrap();
/// let id = ra.node_identity("myolattice", "/").unwrap();
/// assert_eq!(shm_service_name(&id, Some("soleus")).unwrap(), "/leg/myolattice/soleus/shm_state");
/// assert_eq!(shm_joint_service_name(&id).unwrap(), "/leg/myolattice/shm_joint_state");
/// ```
pub fn shm_service_name(id: &NodeIdentity, muscle: Option<&str>) -> Result<String, NodeError> {
    use crate::shm::service_name_for;
    match muscle {
        None => service_name_for(&id.namespace, &id.name),
        Some(m) => service_name_for(&format!("{}/{}", id.namespace, id.name), m),
    }
    .map_err(|source| NodeError::ShmName {
        node: id.fully_qualified(),
        muscle: muscle.map(str::to_string),
        source: Box::new(source),
    })
}

/// The shared-memory kinematic input service of a node: `<ns>/<node>/shm_joint_state`.
///
/// # Failures
/// [`NodeError::ShmName`] when the names do not make a valid service name.
///
/// # Examples
/// ```
/// use myolattice::ros::args::NodeIdentity;
/// use myolattice::ros::node::{shm_joint_service_name, shm_service_name};
/// let id = NodeIdentity { name: "myolattice".into(), namespace: "/".into() };
/// // next to the state service of a node's single muscle
/// let state = shm_service_name(&id, None).unwrap();
/// let joints = shm_joint_service_name(&id).unwrap();
/// assert_eq!((state.as_str(), joints.as_str()), ("/myolattice/shm_state", "/myolattice/shm_joint_state"));
/// // a node name that is no ROS name makes no service name
/// let bad = NodeIdentity { name: "9lives".into(), namespace: "/".into() };
/// assert!(matches!(shm_joint_service_name(&bad), Err(myolattice::ros::NodeError::ShmName { .. })));
/// ```
pub fn shm_joint_service_name(id: &NodeIdentity) -> Result<String, NodeError> {
    let state = shm_service_name(id, None)?;
    Ok(format!(
        "{}shm_joint_state",
        state.trim_end_matches("shm_state")
    ))
}

/// The shared-memory state publisher of one muscle.
pub(super) fn open_shm(
    s: &Settings,
    id: &NodeIdentity,
    muscle: Option<&str>,
    b: &dyn MuscleBackend,
) -> Result<ShmPublisher, NodeError> {
    let name = shm_service_name(id, muscle)?;
    let cfg = shm_config(s, name.clone());
    let layout = ShmLayout::for_state(b.state(), b.info().model_hash);
    let p = ShmPublisher::new(&cfg, &layout).map_err(|source| NodeError::Shm {
        service: name.clone(),
        source: Box::new(source),
    })?;
    log::info!("shared memory: iceoryx2 service {name}");
    Ok(p)
}

fn open_shm_joints(s: &Settings, id: &NodeIdentity) -> Result<ShmJointSubscriber, NodeError> {
    let name = shm_joint_service_name(id)?;
    let cfg = shm_config(s, name.clone());
    let sub = ShmJointSubscriber::new(&cfg).map_err(|source| NodeError::Shm {
        service: name.clone(),
        source: Box::new(source),
    })?;
    log::info!("shared memory: kinematic input on iceoryx2 service {name}");
    Ok(sub)
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn bad_shm_name_names_node_and_muscle() {
        use std::error::Error as _;
        let ra = RosArgs::default();
        let id = ra.node_identity("myolattice", "/").unwrap();
        let e = shm_service_name(&id, Some("bad name")).unwrap_err();
        assert!(matches!(e, NodeError::ShmName { .. }), "{e:?}");
        let msg = e.to_string();
        assert!(
            msg.contains("/myolattice") && msg.contains("bad name"),
            "{msg}"
        );
        let src = e.source().unwrap();
        assert!(src.is::<Box<crate::shm::ShmError>>());
        assert!(src.to_string().contains("bad name"), "{src}");
    }

    #[test]
    fn bad_topic_name_is_named() {
        use std::error::Error as _;
        let e = make_name("/bad name").unwrap_err();
        assert!(e.to_string().contains("/bad name"), "{e}");
        assert!(e.source().unwrap().is::<ros2_client::names::NameError>());
    }
}
