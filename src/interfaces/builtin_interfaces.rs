//! `builtin_interfaces`: Time and Duration.

use super::{ros_message, MsgDef};
use serde::{Deserialize, Serialize};

/// Definition of `builtin_interfaces/msg/Time`.
pub const TIME_DEF: MsgDef = MsgDef {
    type_name: "builtin_interfaces/msg/Time",
    definition: "int32 sec\nuint32 nanosec\n",
    dependencies: &[],
};

/// Definition of `builtin_interfaces/msg/Duration`.
pub const DURATION_DEF: MsgDef = MsgDef {
    type_name: "builtin_interfaces/msg/Duration",
    definition: "int32 sec\nuint32 nanosec\n",
    dependencies: &[],
};

/// `builtin_interfaces/msg/Time`: a point in ROS time (seconds + nanoseconds, nanosec < 1e9).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::builtin_interfaces::Time;
/// let t = Time::from_secs_f64(1.25);
/// assert_eq!((t.sec, t.nanosec), (1, 250_000_000));
/// assert_eq!(t.as_nanos(), 1_250_000_000);
/// // Negative times keep nanosec in [0, 1e9): -0.25 s is -1 s + 0.75 s.
/// let n = Time::from_nanos(-250_000_000);
/// assert_eq!((n.sec, n.nanosec), (-1, 750_000_000));
/// assert_eq!(n.as_nanos(), -250_000_000);
/// // CDR: int32 + uint32, 8 bytes, and the round trip is exact.
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&t).unwrap();
/// assert_eq!(bytes.len(), 8);
/// let (back, _) = cdr_encoding::from_bytes::<Time, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, t);
/// ```
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    /// Whole seconds (s).
    pub sec: i32,
    /// Nanoseconds within the second (ns), in [0, 1e9).
    pub nanosec: u32,
}

impl Time {
    /// Time from nanoseconds since the epoch (saturates outside the i32-second range).
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        match i32::try_from(sec) {
            Ok(sec) => Self { sec, nanosec },
            Err(_) if sec < 0 => Self {
                sec: i32::MIN,
                nanosec: 0,
            },
            Err(_) => Self {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }

    /// Time from seconds (non-finite values give zero).
    pub fn from_secs_f64(s: f64) -> Self {
        if !s.is_finite() {
            return Self::default();
        }
        Self::from_nanos((s * 1e9).round() as i64)
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }

    /// Seconds since the epoch.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }

    /// The current wall-clock (system) time.
    pub fn now() -> Self {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self::from_nanos(d.as_nanos().min(i64::MAX as u128) as i64)
    }
}

/// `builtin_interfaces/msg/Duration`: a signed time span.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Duration, RosMessage};
/// let d = Duration::from_secs_f64(2.5e-3);
/// assert_eq!((d.sec, d.nanosec), (0, 2_500_000));
/// assert_eq!(Duration::from_secs_f64(f64::NAN), Duration::default());
/// let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&d).unwrap();
/// let (back, _) = cdr_encoding::from_bytes::<Duration, byteorder::LittleEndian>(&bytes).unwrap();
/// assert_eq!(back, d);
/// assert_eq!(Duration::TYPE_NAME, "builtin_interfaces/msg/Duration");
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds (s).
    pub sec: i32,
    /// Nanoseconds within the second (ns), in [0, 1e9).
    pub nanosec: u32,
}

impl Duration {
    /// Duration from seconds (non-finite values give zero).
    pub fn from_secs_f64(s: f64) -> Self {
        let t = Time::from_secs_f64(s);
        Self {
            sec: t.sec,
            nanosec: t.nanosec,
        }
    }
}

ros_message!(Time, TIME_DEF);
ros_message!(Duration, DURATION_DEF);
