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
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, rosgraph_msgs::Clock, RosMessage};
/// let c = Clock { clock: Time::from_secs_f64(12.5) };
/// // Same bytes as the bare Time it wraps.
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&c).unwrap();
/// assert_eq!(bytes, cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&c.clock).unwrap());
/// let (back, _) = cdr_encoding::from_bytes::<Clock, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, c);
/// assert!(Clock::schema_text().contains("\nMSG: builtin_interfaces/msg/Time\n"));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// Simulated time.
    pub clock: Time,
}

ros_message!(Clock, CLOCK_DEF);
