//! QoS profiles as rosbag2 stores them (`offered_qos_profiles`).

use std::fmt::Write as _;

/// History policy.
///
/// # Examples
/// ```
/// use myolattice::bag::qos::{History, Qos};
/// assert_eq!(Qos::reliable(10).history, History::KeepLast);
/// let all = Qos { history: History::KeepAll, ..Qos::reliable(10) };
/// assert!(all.to_rosbag2_yaml().starts_with("- history: keep_all\n"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    /// Keep the last `depth` samples.
    KeepLast,
    /// Keep every sample.
    KeepAll,
}

/// Reliability policy.
///
/// # Examples
/// ```
/// use myolattice::bag::qos::{Qos, Reliability};
/// // sensor data is sent once; the ROS default retransmits
/// assert_eq!(Qos::sensor_data().reliability, Reliability::BestEffort);
/// assert_eq!(Qos::reliable(1).reliability, Reliability::Reliable);
/// assert!(Qos::sensor_data().to_rosbag2_yaml().contains("  reliability: best_effort\n"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// Retransmit until acknowledged.
    Reliable,
    /// Send once.
    BestEffort,
}

/// Durability policy.
///
/// # Examples
/// ```
/// use myolattice::bag::qos::{Durability, Qos};
/// // latched topics keep samples for late joiners
/// let latched = Qos::transient_local(1);
/// assert_eq!(latched.durability, Durability::TransientLocal);
/// assert!(latched.to_rosbag2_yaml().contains("  durability: transient_local\n"));
/// assert_eq!(Qos::reliable(1).durability, Durability::Volatile);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Late joiners get nothing old.
    Volatile,
    /// Late joiners get the last `depth` samples.
    TransientLocal,
}

/// One offered QoS profile of a publisher.
///
/// # Examples
/// ```
/// use myolattice::bag::Qos;
/// let yaml = Qos::reliable(10).to_rosbag2_yaml();
/// assert!(yaml.starts_with("- history: keep_last\n  depth: 10\n  reliability: reliable\n"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// History policy.
    pub history: History,
    /// Queue depth (keep-last).
    pub depth: u32,
    /// Reliability policy.
    pub reliability: Reliability,
    /// Durability policy.
    pub durability: Durability,
}

/// The "infinite" duration rosbag2 writes (`RMW_DURATION_INFINITE`).
const INFINITE_SEC: u64 = 9_223_372_036;
const INFINITE_NSEC: u64 = 854_775_807;

impl Qos {
    /// ROS default: reliable, volatile, keep-last `depth`.
    pub const fn reliable(depth: u32) -> Self {
        Self {
            history: History::KeepLast,
            depth,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
        }
    }

    /// Sensor data: best effort, volatile, keep-last 5.
    pub const fn sensor_data() -> Self {
        Self {
            history: History::KeepLast,
            depth: 5,
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
        }
    }

    /// Latched: reliable, transient local, keep-last `depth`.
    pub const fn transient_local(depth: u32) -> Self {
        Self {
            history: History::KeepLast,
            depth,
            reliability: Reliability::Reliable,
            durability: Durability::TransientLocal,
        }
    }

    /// The profile list (of this one profile) as rosbag2 metadata version 9
    /// writes it: a YAML sequence with policy names and `sec`/`nsec` durations.
    pub fn to_rosbag2_yaml(&self) -> String {
        let mut s = String::new();
        let history = match self.history {
            History::KeepLast => "keep_last",
            History::KeepAll => "keep_all",
        };
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match self.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        };
        let _ = write!(
            s,
            "- history: {history}\n  depth: {}\n  reliability: {reliability}\n  durability: {durability}\n",
            self.depth
        );
        for key in ["deadline", "lifespan"] {
            let _ = write!(
                s,
                "  {key}:\n    sec: {INFINITE_SEC}\n    nsec: {INFINITE_NSEC}\n"
            );
        }
        s.push_str("  liveliness: automatic\n");
        let _ = write!(
            s,
            "  liveliness_lease_duration:\n    sec: {INFINITE_SEC}\n    nsec: {INFINITE_NSEC}\n"
        );
        s.push_str("  avoid_ros_namespace_conventions: false\n");
        s
    }
}
