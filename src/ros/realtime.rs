//! Real-time scheduling of the node's threads (`realtime_priority`).
//!
//! A 1 kHz loop on a shared machine is late whenever another runnable thread holds its
//! core: the node's own DDS receive threads during a flood of datagrams, a build, a
//! recorder. Under `SCHED_FIFO` the loop preempts every normally scheduled thread, so its
//! lateness is its own work's, as with ros2_control's `thread_priority`. The node's other
//! threads get the same policy: the loop takes RustDDS's locks on every publish, and a lock
//! holder under the normal scheduler could be preempted for as long as the machine is busy. The kernel's
//! real-time throttling (`sched_rt_runtime_us`) still leaves the other threads a share if
//! a step ever runs away.

/// How the step loop is scheduled, as reported in the log and in `/diagnostics`.
///
/// # Examples
///
/// ```
/// use myolattice::ros::realtime::{apply, Scheduling};
/// // priority 0 asks for nothing and always succeeds
/// assert_eq!(apply(0), Scheduling::Normal);
/// assert_eq!(Scheduling::Normal.describe(), "normal (SCHED_OTHER)");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Scheduling {
    /// The normal time-sharing scheduler (`realtime_priority` 0).
    Normal,
    /// `SCHED_FIFO` at this priority.
    Fifo(i32),
    /// `SCHED_FIFO` was asked for and refused by the kernel; the loop runs normally.
    Refused {
        /// The priority asked for.
        priority: i32,
        /// The kernel's reason (errno text).
        reason: String,
    },
}

impl Scheduling {
    /// One line for the log and the `realtime` diagnostics key.
    pub fn describe(&self) -> String {
        match self {
            Scheduling::Normal => "normal (SCHED_OTHER)".into(),
            Scheduling::Fifo(p) => format!("SCHED_FIFO {p}"),
            Scheduling::Refused { priority, reason } => format!(
                "refused SCHED_FIFO {priority}: {reason}; running at normal priority (needs CAP_SYS_NICE or an rtprio limit, e.g. ulimit -r {priority})"
            ),
        }
    }
}

/// The priority of the node's helper threads (DDS, spinner) under `realtime_priority`
/// `priority`: one below the loop's, so the loop preempts them when they compete for a
/// core, and above every normally scheduled thread, so none preempts them while they hold
/// a lock the loop waits for.
///
/// # Examples
///
/// ```
/// use myolattice::ros::realtime::helper_priority;
/// assert_eq!(helper_priority(0), 0);
/// assert_eq!(helper_priority(1), 1);
/// assert_eq!(helper_priority(20), 19);
/// ```
pub fn helper_priority(priority: usize) -> usize {
    if priority == 0 {
        0
    } else {
        (priority - 1).max(1)
    }
}

/// Puts the calling thread under `SCHED_FIFO` at `priority` (1–99); 0 leaves it alone.
///
/// Threads the caller spawns afterwards inherit the policy: the node calls it before it
/// starts any, so that the threads whose locks the loop takes (RustDDS's) cannot be
/// preempted by normally scheduled work while holding them. A refusal is returned, not
/// raised: the node then runs at normal priority and says so.
///
/// # Examples
/// ```
/// use myolattice::ros::realtime::{apply, Scheduling};
/// assert_eq!(apply(0), Scheduling::Normal);
/// // on a thread of its own (the policy stays with that thread); priorities above 99 are 99
/// let s = std::thread::spawn(|| apply(150)).join().unwrap();
/// match s {
///     Scheduling::Fifo(p) => assert_eq!(p, 99),
///     Scheduling::Refused { priority, ref reason } => {
///         assert_eq!(priority, 99);
///         assert!(s.describe().contains(reason.as_str()));
///     }
///     Scheduling::Normal => unreachable!("a priority was asked for"),
/// }
/// ```
pub fn apply(priority: usize) -> Scheduling {
    if priority == 0 {
        return Scheduling::Normal;
    }
    let priority = priority.min(99) as i32;
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self() is the calling thread; param is a valid sched_param.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Scheduling::Fifo(priority)
    } else {
        Scheduling::Refused {
            priority,
            reason: std::io::Error::from_raw_os_error(rc).to_string(),
        }
    }
}
