//! `rosgraph_msgs`: Clock (the `/clock` topic of simulated time).

use super::builtin_interfaces::{Time, TIME_DEF};
use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `rosgraph_msgs/msg/Clock`.
pub const CLOCK_DEF: MsgDef = MsgDef {
    type_name: "rosgraph_msgs/msg/Clock",
    definition: "builtin_interfaces/Time clock\n",
    dependencies: &[&TIME_DEF],
};

/// `rosgraph_msgs/msg/Clock`: the current simulated time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// Simulated time.
    pub clock: Time,
}

ros_message!(Clock, CLOCK_DEF);
