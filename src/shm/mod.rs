//! Zero-copy shared-memory output of every simulation step (iceoryx2 0.10).
//!
//! One publish-subscribe service per muscle carries one frame per step; an
//! event service of the same name wakes waiting consumers. A frame is a fixed
//! [`ShmFrameHeader`] (iceoryx2 user header, type name
//! `myolattice::ShmFrameHeader_v1`) plus a slice of `f64` words
//! ([`ShmWord`], type name `myolattice::ShmWord_v1`) holding the control points
//! and the per-fibre states; the layout is described in `docs/shm-layout.md`
//! and mirrored in `python/myolattice_shm.py`.
//!
//! * Every frame carries the layout version, the sizes and a model hash;
//!   [`ShmSubscriber`] checks them and reports [`ShmError::LayoutChanged`] or
//!   [`ShmError::LayoutMismatch`] instead of misreading.
//! * Safe overflow: a slow, stalled or dead consumer loses its oldest frames,
//!   the publisher never waits.
//! * [`ShmPublisher::new`] removes what dead nodes (SIGKILLed processes) left
//!   behind before it opens the service, so a restart after SIGKILL works.
//! * `max_subscribers` is fixed by the publisher; one consumer too many gets
//!   [`ShmError::TooManyConsumers`], the others are unaffected.
//! * [`ShmPublisher::publish`] fills the frame in place (`loan_slice_uninit`);
//!   its only heap allocation is iceoryx2 0.10's own ~100-byte handle per loan.
//!
//! # Integration in the node (two lines)
//!
//! ```text
//! // once, after the muscle is built (namespace and node name from --ros-args):
//! let mut shm = ShmPublisher::new(&ShmConfig::new(service_name_for(&ns, &node_name)?),
//!                                 &ShmLayout::for_muscle(&muscle))?;
//! // after every muscle.step():
//! shm.publish(muscle.state())?;
//! ```
//!
//! `ShmError` is a `thiserror` error (converts into `anyhow::Error`). Recreate the
//! publisher with a new layout if the node swaps the model. Keep `root_path` short:
//! iceoryx2 puts Unix sockets under it (path limit 108 bytes).
//!
//! [`ShmPublisher`] and [`ShmSubscriber`] are `Send`, so the publisher may be
//! built on one thread and moved into the simulation thread.
//!
//! # Examples
//!
//! ```
//! use myolattice::mechanics::{FibreState, MuscleState};
//! use myolattice::shm::{ShmConfig, ShmLayout, ShmPublisher, ShmSubscriber};
//! use std::time::Duration;
//!
//! let mut state = MuscleState::default();
//! state.lattice_size = [2, 2, 2];
//! state.degrees = [1, 1, 1];
//! state.control_points = vec![Default::default(); 8];
//! state.fibres = vec![FibreState { length: 0.04, ..Default::default() }; 3];
//! let layout = ShmLayout::for_state(&state, 1);
//!
//! let dir = tempfile::tempdir().unwrap();
//! let mut config = ShmConfig::new("/doc/example/shm_state");
//! config.prefix = Some(format!("myodoc{}_", std::process::id()));
//! config.root_path = Some(dir.path().to_path_buf());
//!
//! let mut publisher = ShmPublisher::new(&config, &layout).unwrap();
//! let mut subscriber = ShmSubscriber::new(&config, Some(&layout)).unwrap();
//! let seq = publisher.publish(&state).unwrap();
//! let frame = subscriber.wait(Duration::from_secs(1)).unwrap().unwrap();
//! assert_eq!(frame.sequence(), seq);
//! assert_eq!(frame.fibres()[2].length, 0.04);
//! drop((frame, subscriber, publisher));
//! myolattice::shm::remove_iceoryx_files(&config).unwrap();
//! ```

pub mod demo;
mod frame;
mod joint_input;
mod publisher;
mod subscriber;

use std::path::PathBuf;

pub use frame::{
    check_header, fnv1a64, header_field_offsets, model_hash, model_hash_of, FrameError,
    ShmFrameHeader, ShmLayout, ShmPoint, ShmWord, FIBRE_STRIDE, HEADER_TYPE_NAME, LAYOUT_VERSION,
    MAGIC, MAX_JOINT_TORQUES, POINT_STRIDE, WORD_TYPE_NAME,
};
pub use joint_input::{
    JointSampleError, ShmJointPublisher, ShmJointState, ShmJointSubscriber, JOINT_MAGIC,
    JOINT_MAX_PUBLISHERS, JOINT_NAME_BYTES, MAX_SHM_JOINTS,
};
pub use publisher::ShmPublisher;
pub use subscriber::{FrameFault, ShmFrame, ShmSubscriber};

/// Errors of the shared-memory adapter.
///
/// # Examples
/// ```
/// use myolattice::shm::{service_name_for, ShmConfig, ShmError};
/// // a node name that is no ROS name, named in the error
/// let e = service_name_for("/", "9lives").unwrap_err();
/// assert!(matches!(&e, ShmError::InvalidName { name, .. } if name.contains("9lives")));
/// // a root path too long for iceoryx2's Unix sockets names the field
/// let mut config = ShmConfig::new("/m/shm_state");
/// config.root_path = Some(std::path::PathBuf::from(format!("/tmp/{}", "r".repeat(100))));
/// let e = config.check_socket_path_len().unwrap_err();
/// assert!(matches!(e, ShmError::InvalidConfig { field: "root_path", .. }));
/// assert!(e.to_string().starts_with("invalid shm config field `root_path`"));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    /// A service name, namespace or node name is not valid.
    #[error("invalid shm service name {name:?}: {reason}")]
    InvalidName {
        /// The offending name.
        name: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A [`ShmConfig`] field is not valid.
    #[error("invalid shm config field `{field}`: {reason}")]
    InvalidConfig {
        /// Field name.
        field: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create iceoryx2 node: {0}")]
    Node(String),
    /// No publisher has created the service (yet).
    #[error("shm service {service:?} does not exist (is the publisher running with the same prefix/root?)")]
    ServiceNotFound {
        /// Service name.
        service: String,
    },
    /// The service exists but uses another frame type or layout version, or other settings.
    #[error("shm service {service:?} is incompatible with this reader ({HEADER_TYPE_NAME} + [{WORD_TYPE_NAME}]): {reason}")]
    IncompatibleService {
        /// Service name.
        service: String,
        /// What iceoryx2 reported.
        reason: String,
    },
    /// The service already has its configured maximum number of consumers.
    #[error("shm service {service:?} already has its maximum number of consumers ({max}); this consumer is refused, the others are unaffected")]
    TooManyConsumers {
        /// Service name.
        service: String,
        /// The maximum the publisher configured (as far as known; 0 if unknown).
        max: usize,
    },
    /// A service of this name exists that no myolattice publisher created.
    #[error("shm service {service:?} exists and {reason}: refused (another process may be squatting it; remove it, or pick another name with shm.prefix or the node name)")]
    Squatted {
        /// Service name.
        service: String,
        /// Why it is refused.
        reason: String,
    },
    /// Another live publisher already publishes on this service.
    #[error("shm service {service:?} already has a live publisher (another simulation with the same name?)")]
    PublisherExists {
        /// Service name.
        service: String,
    },
    /// Any other iceoryx2 failure.
    #[error("iceoryx2 {operation} on shm service {service:?} failed: {reason}")]
    Iceoryx {
        /// Service name.
        service: String,
        /// What was attempted.
        operation: &'static str,
        /// What iceoryx2 reported.
        reason: String,
    },
    /// A received joint-state sample is malformed.
    #[error("malformed joint-state sample on shm service {service:?}")]
    BadJointSample {
        /// Service name.
        service: String,
        /// What is wrong with it.
        #[source]
        source: JointSampleError,
    },
    /// The state to publish does not have the sizes of the publisher's layout.
    #[error("muscle state does not match the shm layout ({expected}): {detail}")]
    StateMismatch {
        /// The publisher's layout.
        expected: ShmLayout,
        /// Which size differs.
        detail: String,
    },
    /// The state to publish holds a NaN or infinity; nothing was published.
    #[error("refusing to publish a non-finite value in {field}[{index}]")]
    NonFinite {
        /// Field of [`crate::mechanics::MuscleState`].
        field: &'static str,
        /// Index inside the field (0 for scalars).
        index: usize,
    },
    /// More joint torques than the header holds.
    #[error("{count} joint torques given, the frame holds at most {max}")]
    TooManyJointTorques {
        /// Given count.
        count: usize,
        /// Capacity ([`MAX_JOINT_TORQUES`]).
        max: usize,
    },
    /// A received frame is not a consistent version-1 frame.
    #[error("malformed shm frame (sequence {sequence}): {reason}")]
    BadFrame {
        /// Sequence number found in the header.
        sequence: u64,
        /// What is wrong (printed in the message, not a `source()`).
        reason: FrameFault,
    },
    /// The publisher's layout (sizes or model) changed since the previous frame.
    /// The subscriber adopts the new layout; the frame is returned by the next
    /// `receive`/`wait`.
    #[error("shm frame layout changed from ({old}) to ({new})")]
    LayoutChanged {
        /// Layout of the previous frames.
        old: ShmLayout,
        /// Layout of the new frames.
        new: ShmLayout,
    },
    /// A frame's layout differs from the one the subscriber was told to expect; the frame is dropped.
    #[error("shm frame layout ({found}) differs from the expected ({expected})")]
    LayoutMismatch {
        /// Expected layout.
        expected: ShmLayout,
        /// Layout of the received frame.
        found: ShmLayout,
    },
}

/// Where and how the shared-memory service lives.
///
/// # Examples
/// ```
/// use myolattice::shm::{service_name_for, ShmConfig};
/// let mut config = ShmConfig::new(service_name_for("/leg", "soleus").unwrap());
/// assert_eq!(config.service_name, "/leg/soleus/shm_state");
/// // defaults keep no history and buffer more frames than a late consumer gets
/// assert!(config.history <= config.subscriber_buffer && config.max_subscribers >= 1);
/// // the default root (/tmp/iceoryx2/) and prefix fit a Unix socket path; a private
/// // prefix and root for tests do too
/// assert!(config.check_socket_path_len().is_ok());
/// config.prefix = Some("myodoc_".into());
/// config.root_path = Some(std::env::temp_dir().join("myodoc"));
/// assert!(config.check_socket_path_len().is_ok());
/// assert!(config.iceoryx_config().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ShmConfig {
    /// iceoryx2 service name (see [`service_name_for`]).
    pub service_name: String,
    /// Maximum number of consumers (publisher side; fixed when the service is created).
    pub max_subscribers: usize,
    /// Frames buffered per consumer before the oldest is overwritten (publisher side).
    pub subscriber_buffer: usize,
    /// Frames a late consumer receives on connect (publisher side; at most `subscriber_buffer`).
    pub history: usize,
    /// iceoryx2 file prefix (default `iox2_`); tests use a unique one.
    pub prefix: Option<String>,
    /// iceoryx2 root folder for its files (default `/tmp/iceoryx2/`); tests use a unique one.
    pub root_path: Option<PathBuf>,
    /// iceoryx2 node name (shown by `iox2 node list`); default `myolattice`.
    pub node_name: Option<String>,
}

impl ShmConfig {
    /// Defaults (8 consumers, 16 buffered frames, no history) for `service_name`.
    pub fn new(service_name: impl Into<String>) -> Self {
        ShmConfig {
            service_name: service_name.into(),
            max_subscribers: 8,
            subscriber_buffer: 16,
            history: 0,
            prefix: None,
            root_path: None,
            node_name: None,
        }
    }

    /// Maximum number of nodes on the service: every consumer, the publisher and one spare.
    pub(crate) fn max_nodes(&self) -> usize {
        self.max_subscribers + 2
    }

    pub(crate) fn validate(&self) -> Result<(), ShmError> {
        if self.max_subscribers == 0 {
            return Err(ShmError::InvalidConfig {
                field: "max_subscribers",
                reason: "must be at least 1".into(),
            });
        }
        if self.subscriber_buffer == 0 {
            return Err(ShmError::InvalidConfig {
                field: "subscriber_buffer",
                reason: "must be at least 1".into(),
            });
        }
        if self.history > self.subscriber_buffer {
            return Err(ShmError::InvalidConfig {
                field: "history",
                reason: format!(
                    "{} exceeds subscriber_buffer {}",
                    self.history, self.subscriber_buffer
                ),
            });
        }
        Ok(())
    }

    /// Checks that iceoryx2's event socket path (`<root>/<prefix><id>.event`)
    /// fits a Unix socket address (107 bytes); consumers cannot listen otherwise.
    pub fn check_socket_path_len(&self) -> Result<(), ShmError> {
        const SUN_PATH_MAX: usize = 107;
        const ID_AND_SUFFIX: usize = 39 + ".event".len(); // u128 in decimal
        let root = self
            .root_path
            .as_ref()
            .map(|r| r.to_string_lossy().trim_end_matches('/').len() + 1)
            .unwrap_or("/tmp/iceoryx2/".len());
        let prefix = self.prefix.as_ref().map(|p| p.len()).unwrap_or(5);
        let len = root + prefix + ID_AND_SUFFIX;
        if len > SUN_PATH_MAX {
            return Err(ShmError::InvalidConfig {
                field: "root_path",
                reason: format!(
                    "root path ({root} bytes) + prefix ({prefix} bytes) too long: iceoryx2's \
                     event socket path would be up to {len} bytes, the limit is {SUN_PATH_MAX}; \
                     use a shorter root path"
                ),
            });
        }
        Ok(())
    }

    /// The iceoryx2 configuration (default config with prefix and root path applied).
    pub fn iceoryx_config(&self) -> Result<iceoryx2::config::Config, ShmError> {
        use iceoryx2::prelude::*;
        let mut cfg = iceoryx2::config::Config::default();
        if let Some(prefix) = &self.prefix {
            cfg.global.prefix =
                FileName::new(prefix.as_bytes()).map_err(|e| ShmError::InvalidConfig {
                    field: "prefix",
                    reason: format!("{prefix:?} is not a valid file name prefix: {e:?}"),
                })?;
        }
        if let Some(root) = &self.root_path {
            let mut s = root.to_string_lossy().into_owned();
            if !s.ends_with('/') {
                s.push('/');
            }
            let path = Path::new(s.as_bytes()).map_err(|e| ShmError::InvalidConfig {
                field: "root_path",
                reason: format!("{s:?} is not a valid path: {e:?}"),
            })?;
            cfg.global.set_root_path(&path);
        }
        Ok(cfg)
    }

    pub(crate) fn iceoryx_service_name(
        &self,
    ) -> Result<iceoryx2::service::service_name::ServiceName, ShmError> {
        iceoryx2::service::service_name::ServiceName::new(&self.service_name).map_err(|e| {
            ShmError::InvalidName {
                name: self.service_name.clone(),
                reason: format!("{e:?}"),
            }
        })
    }

    pub(crate) fn node(
        &self,
        default_name: &str,
        explicit_cleanup: bool,
    ) -> Result<iceoryx2::node::Node<iceoryx2::service::ipc_threadsafe::Service>, ShmError> {
        use iceoryx2::prelude::*;
        let mut cfg = self.iceoryx_config()?;
        if explicit_cleanup {
            // The caller runs try_cleanup_dead_nodes itself and reports the count.
            cfg.global.node.cleanup_dead_nodes_on_creation = false;
        }
        let name = self.node_name.as_deref().unwrap_or(default_name);
        let node_name = NodeName::new(name).map_err(|e| ShmError::InvalidName {
            name: name.to_string(),
            reason: format!("not a valid iceoryx2 node name: {e:?}"),
        })?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc_threadsafe::Service>()
            .map_err(|e| ShmError::Node(format!("{e:?}")))
    }
}

/// Removes the iceoryx2 files of `config`'s prefix from `/dev/shm` and, if
/// set, its whole root folder. For tests and tools, when no process uses the
/// prefix any more; refuses the shared default prefix. Returns how many
/// `/dev/shm` entries were removed.
///
/// # Examples
/// ```
/// use myolattice::shm::{remove_iceoryx_files, ShmConfig};
/// // the shared default prefix is refused, so other users' services stay
/// let config = ShmConfig::new("/m/shm_state");
/// let e = remove_iceoryx_files(&config).unwrap_err();
/// assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
/// // a private prefix and root: the root folder goes too
/// let dir = tempfile::tempdir().unwrap();
/// let root = dir.path().join("iox");
/// std::fs::create_dir(&root).unwrap();
/// let config = ShmConfig {
///     prefix: Some(format!("myodoc{}_", std::process::id())),
///     root_path: Some(root.clone()),
///     ..ShmConfig::new("/m/shm_state")
/// };
/// assert_eq!(remove_iceoryx_files(&config).unwrap(), 0); // nothing of this prefix in /dev/shm
/// assert!(!root.exists());
/// ```
pub fn remove_iceoryx_files(config: &ShmConfig) -> std::io::Result<usize> {
    let prefix = match config.prefix.as_deref() {
        Some(p) if !p.is_empty() && p != "iox2_" => p,
        _ => {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "remove_iceoryx_files needs a private (non-default) prefix",
            ))
        }
    };
    let mut removed = 0;
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with(prefix)
                && std::fs::remove_file(entry.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    if let Some(root) = &config.root_path {
        match std::fs::remove_dir_all(root) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(removed)
}

/// The service name for a node: `<namespace>/<node_name>/shm_state`, with the
/// namespace normalised like a ROS namespace (leading `/`, no trailing `/`).
/// Names are ROS-style: letters, digits and `_`, not starting with a digit.
///
/// # Examples
/// ```
/// use myolattice::shm::service_name_for;
/// assert_eq!(service_name_for("/", "myolattice").unwrap(), "/myolattice/shm_state");
/// assert_eq!(service_name_for("legs/left/", "soleus").unwrap(), "/legs/left/soleus/shm_state");
/// assert!(service_name_for("/legs", "so/leus").is_err());
/// ```
pub fn service_name_for(namespace: &str, node_name: &str) -> Result<String, ShmError> {
    fn valid_token(t: &str) -> bool {
        !t.is_empty()
            && !t.starts_with(|c: char| c.is_ascii_digit())
            && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    }
    let mut out = String::new();
    for part in namespace.split('/').filter(|p| !p.is_empty()) {
        if !valid_token(part) {
            return Err(ShmError::InvalidName {
                name: namespace.to_string(),
                reason: format!("namespace component {part:?} is not a valid ROS name"),
            });
        }
        out.push('/');
        out.push_str(part);
    }
    if !valid_token(node_name) {
        return Err(ShmError::InvalidName {
            name: node_name.to_string(),
            reason: "node name must be letters, digits and '_', not starting with a digit".into(),
        });
    }
    out.push('/');
    out.push_str(node_name);
    out.push_str("/shm_state");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_names() {
        assert_eq!(service_name_for("", "n").unwrap(), "/n/shm_state");
        assert_eq!(
            service_name_for("//a//b/", "n").unwrap(),
            "/a/b/n/shm_state"
        );
        assert!(service_name_for("/a b", "n").is_err());
        assert!(service_name_for("/1a", "n").is_err());
        assert!(service_name_for("/a", "").is_err());
    }

    #[test]
    fn ports_are_send() {
        fn send<T: Send>() {}
        send::<ShmPublisher>();
        send::<ShmSubscriber>();
    }

    #[test]
    fn config_validation() {
        let mut c = ShmConfig::new("x");
        assert!(c.validate().is_ok());
        c.history = 17;
        assert!(matches!(
            c.validate(),
            Err(ShmError::InvalidConfig {
                field: "history",
                ..
            })
        ));
        c.history = 0;
        c.max_subscribers = 0;
        assert!(c.validate().is_err());
        c.prefix = Some("myotest12345_0_".into());
        c.root_path = Some("/tmp/myotest12345_0_iox2".into());
        assert!(c.check_socket_path_len().is_ok());
        c.root_path = Some("/tmp/pytest-of-root/pytest-12/test_node_shm_frames0/iox2".into());
        assert!(matches!(
            c.check_socket_path_len(),
            Err(ShmError::InvalidConfig {
                field: "root_path",
                ..
            })
        ));
    }
}
