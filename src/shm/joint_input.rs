//! Kinematic input over shared memory: joint angles and velocities into the node.
//!
//! One iceoryx2 publish–subscribe service per node, `<namespace>/<node>/shm_joint_state`,
//! carrying fixed-size [`ShmJointState`] samples (version 1, 800 bytes, no padding). Either
//! side may start first; the node (subscriber) takes the newest sample each step. A
//! controller that restarts simply publishes again: the service allows
//! [`JOINT_MAX_PUBLISHERS`] publishers so a restarted one is accepted while the dead one's
//! resources are cleaned up.
//!
//! # Examples
//! ```
//! use myolattice::shm::{ShmConfig, ShmJointPublisher, ShmJointState, ShmJointSubscriber};
//! let root = tempfile::tempdir().unwrap();
//! let mut cfg = ShmConfig::new("/doc/joint_example/shm_joint_state");
//! cfg.prefix = Some(format!("docjoint{}_", std::process::id()));
//! cfg.root_path = Some(root.path().to_path_buf());
//! let mut sub = ShmJointSubscriber::new(&cfg).unwrap();
//! let mut publ = ShmJointPublisher::new(&cfg).unwrap();
//! let mut js = ShmJointState::new();
//! js.push("ankle", 0.1, -0.5).unwrap();
//! publ.publish(&js).unwrap();
//! let got = sub.latest().unwrap().unwrap();
//! assert_eq!(got.joint(0), Some(("ankle", 0.1, -0.5)));
//! drop((sub, publ));
//! myolattice::shm::remove_iceoryx_files(&cfg).unwrap();
//! ```

use super::{ShmConfig, ShmError};
use iceoryx2::prelude::*;

/// Most joints one [`ShmJointState`] carries.
pub const MAX_SHM_JOINTS: usize = 16;
/// Bytes per joint name (UTF-8, NUL padded; at most 31 bytes used).
pub const JOINT_NAME_BYTES: usize = 32;
/// `magic` of every [`ShmJointState`]: the bytes `JOINT_V1` read as a little-endian `u64`.
pub const JOINT_MAGIC: u64 = u64::from_le_bytes(*b"JOINT_V1");
/// Publishers the joint-state service admits.
pub const JOINT_MAX_PUBLISHERS: usize = 4;

/// Joint angles and velocities (layout version 1, 800 bytes, little endian).
///
/// # Examples
/// ```
/// use myolattice::shm::{JointSampleError, ShmJointState, MAX_SHM_JOINTS};
/// assert_eq!(std::mem::size_of::<ShmJointState>(), 800);
/// let mut js = ShmJointState::new();
/// js.push("ankle", -0.2, 0.5).unwrap();
/// js.push("knee", 0.1, 0.0).unwrap();
/// assert_eq!(js.joint(1), Some(("knee", 0.1, 0.0)));
/// js.set(0, -0.3, 0.4);
/// assert_eq!(js.find("ankle"), Some((-0.3, 0.4)));
/// assert_eq!(js.find("hip"), None);
/// assert!(js.check().is_ok());
/// // 31 name bytes at most (32 with the NUL), and MAX_SHM_JOINTS joints
/// assert!(js.push(&"x".repeat(32), 0.0, 0.0).is_err());
/// for i in 2..MAX_SHM_JOINTS {
///     js.push(&format!("j{i}"), 0.0, 0.0).unwrap();
/// }
/// assert_eq!(js.push("one_more", 0.0, 0.0), Err(JointSampleError::Full));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("myolattice::ShmJointState_v1")]
#[repr(C)]
pub struct ShmJointState {
    /// [`JOINT_MAGIC`].
    pub magic: u64,
    /// Publisher's sequence number.
    pub sequence: u64,
    /// Stamp of the kinematics, ns since the Unix epoch (or sim time); 0 = unknown.
    pub stamp_ns: i64,
    /// Number of valid joints.
    pub count: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// Joint names, UTF-8, NUL padded.
    pub names: [[u8; JOINT_NAME_BYTES]; MAX_SHM_JOINTS],
    /// Angles (rad).
    pub position: [f64; MAX_SHM_JOINTS],
    /// Angular velocities (rad/s).
    pub velocity: [f64; MAX_SHM_JOINTS],
}

impl Default for ShmJointState {
    fn default() -> Self {
        Self::new()
    }
}

impl ShmJointState {
    /// An empty sample.
    pub fn new() -> Self {
        Self {
            magic: JOINT_MAGIC,
            sequence: 0,
            stamp_ns: 0,
            count: 0,
            reserved: 0,
            names: [[0; JOINT_NAME_BYTES]; MAX_SHM_JOINTS],
            position: [0.0; MAX_SHM_JOINTS],
            velocity: [0.0; MAX_SHM_JOINTS],
        }
    }

    /// Appends a joint.
    ///
    /// # Failures
    /// [`JointSampleError::Full`] when the sample is full, [`JointSampleError::BadName`] when
    /// the name is empty, longer than 31 bytes or has a NUL.
    pub fn push(
        &mut self,
        name: &str,
        position: f64,
        velocity: f64,
    ) -> Result<(), JointSampleError> {
        let n = self.count as usize;
        if n >= MAX_SHM_JOINTS {
            return Err(JointSampleError::Full);
        }
        if name.is_empty() || name.len() >= JOINT_NAME_BYTES || name.contains('\0') {
            return Err(JointSampleError::BadName {
                name: name.to_string(),
            });
        }
        self.names[n] = [0; JOINT_NAME_BYTES];
        self.names[n][..name.len()].copy_from_slice(name.as_bytes());
        self.position[n] = position;
        self.velocity[n] = velocity;
        self.count += 1;
        Ok(())
    }

    /// Sets joint `i`'s position and velocity (keeps its name).
    pub fn set(&mut self, i: usize, position: f64, velocity: f64) {
        self.position[i] = position;
        self.velocity[i] = velocity;
    }

    /// Joint `i`: (name, angle, velocity), if valid.
    pub fn joint(&self, i: usize) -> Option<(&str, f64, f64)> {
        if i >= (self.count as usize).min(MAX_SHM_JOINTS) {
            return None;
        }
        let raw = &self.names[i];
        let len = raw.iter().position(|&b| b == 0).unwrap_or(JOINT_NAME_BYTES);
        let name = std::str::from_utf8(&raw[..len]).ok()?;
        Some((name, self.position[i], self.velocity[i]))
    }

    /// Position and velocity of the joint called `name`.
    pub fn find(&self, name: &str) -> Option<(f64, f64)> {
        (0..self.count as usize).find_map(|i| match self.joint(i) {
            Some((n, p, v)) if n == name => Some((p, v)),
            _ => None,
        })
    }

    /// Checks magic and count.
    ///
    /// # Failures
    /// [`JointSampleError::Magic`] or [`JointSampleError::Count`].
    pub fn check(&self) -> Result<(), JointSampleError> {
        if self.magic != JOINT_MAGIC {
            return Err(JointSampleError::Magic { found: self.magic });
        }
        if self.count as usize > MAX_SHM_JOINTS {
            return Err(JointSampleError::Count { count: self.count });
        }
        Ok(())
    }
}

/// What is wrong with a joint-state sample, or with a joint pushed into one.
///
/// # Examples
/// ```
/// use myolattice::shm::{JointSampleError, ShmJointState};
/// let mut js = ShmJointState::new();
/// let e = js.push("", 0.0, 0.0).unwrap_err();
/// assert!(matches!(e, JointSampleError::BadName { .. }));
/// assert!(e.to_string().contains("joint name \"\""));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum JointSampleError {
    /// The sample already holds [`MAX_SHM_JOINTS`] joints.
    #[error("at most {MAX_SHM_JOINTS} joints")]
    Full,
    /// A joint name is empty, too long or holds a NUL.
    #[error("joint name {name:?} must be 1 to {} bytes without NUL", JOINT_NAME_BYTES - 1)]
    BadName {
        /// The name.
        name: String,
    },
    /// The sample's magic number is not [`JOINT_MAGIC`].
    #[error("magic {found:#018x}, expected {JOINT_MAGIC:#018x}")]
    Magic {
        /// The value found.
        found: u64,
    },
    /// The sample's joint count is above [`MAX_SHM_JOINTS`].
    #[error("count {count} > {MAX_SHM_JOINTS}")]
    Count {
        /// The count found.
        count: u32,
    },
}

type Svc = iceoryx2::service::ipc_threadsafe::Service;

fn open_service(
    node: &Node<Svc>,
    config: &ShmConfig,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, ShmJointState, ()>,
    ShmError,
> {
    let name = config.iceoryx_service_name()?;
    node.service_builder(&name)
        .publish_subscribe::<ShmJointState>()
        .enable_safe_overflow(true)
        .max_publishers(JOINT_MAX_PUBLISHERS)
        .max_subscribers(config.max_subscribers)
        .max_nodes(config.max_nodes() + JOINT_MAX_PUBLISHERS)
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .open_or_create()
        .map_err(|e| ShmError::Iceoryx {
            service: config.service_name.clone(),
            operation: "open or create joint-state service",
            reason: format!("{e:?}"),
        })
}

/// Writes [`ShmJointState`] samples (a controller or a joint simulator).
///
/// # Examples
/// ```no_run
/// use myolattice::shm::{ShmConfig, ShmJointPublisher, ShmJointState, ShmJointSubscriber};
/// let config = ShmConfig::new("/myolattice/joint_states");
/// let mut publisher = ShmJointPublisher::new(&config)?;
/// let mut subscriber = ShmJointSubscriber::new(&config)?;
/// let mut js = ShmJointState::new();
/// js.push("ankle", -0.2, 0.0)?;
/// let seq = publisher.publish(&js)?;
/// // the service keeps the last sample for a subscriber that connects late
/// let got = subscriber.latest()?.expect("a sample");
/// assert_eq!((got.sequence, got.find("ankle")), (seq, Some((-0.2, 0.0))));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct ShmJointPublisher {
    publisher: iceoryx2::port::publisher::Publisher<Svc, ShmJointState, ()>,
    _service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, ShmJointState, ()>,
    _node: Node<Svc>,
    sequence: u64,
    service_name: String,
}

impl ShmJointPublisher {
    /// Opens (or creates) the service named in `config` and a publisher on it.
    ///
    /// # Failures
    /// [`ShmError`] naming the service and the iceoryx2 operation.
    pub fn new(config: &ShmConfig) -> Result<Self, ShmError> {
        config.validate()?;
        let node = config.node("myolattice_joints", false)?;
        let service = open_service(&node, config)?;
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|e| ShmError::Iceoryx {
                service: config.service_name.clone(),
                operation: "create joint-state publisher",
                reason: format!("{e:?}"),
            })?;
        Ok(Self {
            publisher,
            _service: service,
            _node: node,
            sequence: 0,
            service_name: config.service_name.clone(),
        })
    }

    /// Publishes a copy of `state` (its `sequence` is set by the publisher). Returns the sequence.
    ///
    /// # Failures
    /// [`ShmError`] when iceoryx2 cannot loan or send a sample.
    pub fn publish(&mut self, state: &ShmJointState) -> Result<u64, ShmError> {
        let mut s = *state;
        s.magic = JOINT_MAGIC;
        s.sequence = self.sequence;
        self.publisher.send_copy(s).map_err(|e| ShmError::Iceoryx {
            service: self.service_name.clone(),
            operation: "send joint state",
            reason: format!("{e:?}"),
        })?;
        self.sequence += 1;
        Ok(s.sequence)
    }
}

/// Reads [`ShmJointState`] samples (the node).
///
/// # Examples
/// ```no_run
/// use myolattice::shm::{ShmConfig, ShmJointSubscriber};
/// let mut subscriber = ShmJointSubscriber::new(&ShmConfig::new("/myolattice/joint_states"))?;
/// assert_eq!(subscriber.service_name(), "/myolattice/joint_states");
/// // poll once per control step: only the newest sample counts
/// if let Some(js) = subscriber.latest()? {
///     for i in 0..js.count as usize {
///         let (name, angle, velocity) = js.joint(i).expect("valid joint");
///         assert!(angle.is_finite() && velocity.is_finite(), "{name}");
///     }
/// }
/// # Ok::<(), myolattice::shm::ShmError>(())
/// ```
pub struct ShmJointSubscriber {
    subscriber: iceoryx2::port::subscriber::Subscriber<Svc, ShmJointState, ()>,
    _service:
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, ShmJointState, ()>,
    _node: Node<Svc>,
    service_name: String,
}

impl ShmJointSubscriber {
    /// Opens (or creates) the service named in `config` and a subscriber on it.
    ///
    /// # Failures
    /// [`ShmError`] naming the service and the iceoryx2 operation.
    pub fn new(config: &ShmConfig) -> Result<Self, ShmError> {
        config.validate()?;
        let node = config.node("myolattice_joint_input", false)?;
        let service = open_service(&node, config)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(1)
            .create()
            .map_err(|e| ShmError::Iceoryx {
                service: config.service_name.clone(),
                operation: "create joint-state subscriber",
                reason: format!("{e:?}"),
            })?;
        Ok(Self {
            subscriber,
            _service: service,
            _node: node,
            service_name: config.service_name.clone(),
        })
    }

    /// The service name.
    pub fn service_name(&self) -> &str {
        &self.service_name
    }

    /// The newest sample since the last call (older ones are dropped), if any.
    ///
    /// # Failures
    /// [`ShmError`] when iceoryx2 fails, or the sample's magic or count is wrong.
    pub fn latest(&mut self) -> Result<Option<ShmJointState>, ShmError> {
        let mut newest = None;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => newest = Some(*sample.payload()),
                Ok(None) => break,
                Err(e) => {
                    return Err(ShmError::Iceoryx {
                        service: self.service_name.clone(),
                        operation: "receive joint state",
                        reason: format!("{e:?}"),
                    })
                }
            }
        }
        if let Some(s) = &newest {
            s.check().map_err(|source| ShmError::BadJointSample {
                service: self.service_name.clone(),
                source,
            })?;
        }
        Ok(newest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_fixed() {
        assert_eq!(std::mem::size_of::<ShmJointState>(), 800);
        let s = ShmJointState::new();
        let base = &s as *const _ as usize;
        assert_eq!(&s.count as *const _ as usize - base, 24);
        assert_eq!(&s.names as *const _ as usize - base, 32);
        assert_eq!(&s.position as *const _ as usize - base, 544);
        assert_eq!(&s.velocity as *const _ as usize - base, 672);
    }

    #[test]
    fn names_round_trip_and_are_checked() {
        let mut s = ShmJointState::new();
        s.push("knee", 1.0, 2.0).unwrap();
        s.push("ankle_angle_r", -0.2, 0.0).unwrap();
        assert_eq!(s.find("ankle_angle_r"), Some((-0.2, 0.0)));
        assert_eq!(s.find("hip"), None);
        assert!(s.push("", 0.0, 0.0).is_err());
        let long = "x".repeat(32);
        let e = s.push(&long, 0.0, 0.0).unwrap_err();
        assert_eq!(e, JointSampleError::BadName { name: long.clone() });
        assert!(e.to_string().contains(&long) && e.to_string().contains("1 to 31 bytes"));
        s.magic = 1;
        let e = s.check().unwrap_err();
        assert_eq!(e, JointSampleError::Magic { found: 1 });
        assert!(e.to_string().starts_with("magic 0x0000000000000001"), "{e}");
        s.magic = JOINT_MAGIC;
        s.count = 99;
        assert_eq!(s.check(), Err(JointSampleError::Count { count: 99 }));
        let mut full = ShmJointState::new();
        for i in 0..MAX_SHM_JOINTS {
            full.push(&format!("j{i}"), 0.0, 0.0).unwrap();
        }
        assert_eq!(full.push("one_more", 0.0, 0.0), Err(JointSampleError::Full));
    }

    #[test]
    fn bad_sample_error_names_the_service_and_chains() {
        use std::error::Error as _;
        let e = ShmError::BadJointSample {
            service: "leg/myolattice/shm_joint_state".into(),
            source: JointSampleError::Count { count: 99 },
        };
        assert!(
            e.to_string().contains("leg/myolattice/shm_joint_state"),
            "{e}"
        );
        assert_eq!(
            e.source().unwrap().to_string(),
            format!("count 99 > {MAX_SHM_JOINTS}")
        );
    }
}
