//! The QoS of every endpoint, set explicitly (ros2-client's defaults differ from ROS's).
//!
//! | endpoint | direction | type | reliability | durability | history |
//! |---|---|---|---|---|---|
//! | `activation` | sub | myolattice/msg/ActivationCommand | reliable | volatile | keep last 10 |
//! | `activation_array` | sub | std_msgs/msg/Float64MultiArray | reliable | volatile | keep last 10 |
//! | `muscle_state` | pub | myolattice/msg/MuscleState | best effort | volatile | keep last 5 (sensor data) |
//! | `tendon_force` | pub | geometry_msgs/msg/WrenchStamped | best effort | volatile | keep last 5 (sensor data) |
//! | `fibre_states` | pub | myolattice/msg/FibreStates | best effort | volatile | keep last 5 (sensor data) |
//! | `control_lattice` | pub | myolattice/msg/ControlLattice | best effort | volatile | keep last 5 (sensor data) |
//! | `markers` | pub | visualization_msgs/msg/MarkerArray | reliable (never blocks) | volatile | keep last 5 |
//! | `model_info` | pub | myolattice/msg/ModelInfo | reliable | transient local | keep last 1 |
//! | `/diagnostics` | pub | diagnostic_msgs/msg/DiagnosticArray | reliable (never blocks) | volatile | keep last 10 |
//! | `joint_states` | sub | sensor_msgs/msg/JointState | best effort (matches reliable publishers) | volatile | keep last 10 |
//! | `muscle_tendon_length` | sub | std_msgs/msg/Float64MultiArray | reliable | volatile | keep last 10 |
//! | `joint_torques` | pub | sensor_msgs/msg/JointState | best effort | volatile | keep last 5 (sensor data) |
//! | `/clock` | sub | rosgraph_msgs/msg/Clock | best effort | volatile | keep last 1 |
//! | `~/reset` | service | myolattice/srv/Reset | reliable | volatile | keep last 10 |
//!
//! Reliable publishers use `WhenFull::Fail`: a slow reliable reader makes the
//! node drop that message (counted as a publish error) instead of stalling the
//! simulation. Subscribe to the sensor-data topics with best-effort QoS
//! (`qos_profile_sensor_data` in rclpy): a reliable reader does not match a
//! best-effort writer.

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::QosProfile;

/// Sensor data: best effort, volatile, keep last 5.
pub const SENSOR: QosProfile = QosProfile::subscription_default()
    .reliability_best_effort()
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 5 });

/// Commands: reliable, volatile, keep last 10 (ROS's default profile).
pub const COMMAND: QosProfile = QosProfile::subscription_default()
    .reliability_reliable(WhenFull::Fail)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });

/// RViz markers: reliable (RViz subscribes reliably), never blocking, keep last 5.
pub const MARKERS: QosProfile = QosProfile::subscription_default()
    .reliability_reliable(WhenFull::Fail)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 5 });

/// Latched metadata: reliable, transient local, keep last 1.
pub const LATCHED: QosProfile = QosProfile::subscription_default()
    .reliability_reliable(WhenFull::Fail)
    .durability(Durability::TransientLocal)
    .history(History::KeepLast { depth: 1 });

/// `/diagnostics`: reliable, volatile, keep last 10, never blocking.
pub const DIAGNOSTICS: QosProfile = QosProfile::subscription_default()
    .reliability_reliable(WhenFull::Fail)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });

/// `/clock`: best effort, keep last 1 (matches reliable and best-effort clock publishers).
pub const CLOCK: QosProfile = QosProfile::subscription_default()
    .reliability_best_effort()
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 1 });

/// Kinematic input: best effort (matches reliable and best-effort publishers), keep last 10.
pub const KINEMATICS: QosProfile = QosProfile::subscription_default()
    .reliability_best_effort()
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });

/// Services: reliable, volatile, keep last 10.
pub const SERVICE: QosProfile = QosProfile::subscription_default()
    .reliability_reliable(WhenFull::Wait(std::time::Duration::from_millis(10)))
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 10 });
