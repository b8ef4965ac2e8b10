//! Fault policy (pure): what a failed or non-finite step leads to. A fault resets the muscle
//! to rest; too many in a row, or within one second of simulated time, stop the node; a
//! fault right after the kinematic input moved the muscle–tendon length is blamed on that
//! input instead.

/// When persistent faults stop the node.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{FaultCounters, FaultPolicy, FaultVerdict, StopReason};
/// let policy = FaultPolicy::new(3, 1e-3);
/// let mut c = FaultCounters::default();
/// assert_eq!(c.record(10, &policy), FaultVerdict::Reset);
/// assert_eq!(c.record(11, &policy), FaultVerdict::Reset);
/// assert_eq!(c.record(12, &policy), FaultVerdict::Stop(StopReason::InARow { limit: 3 }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultPolicy {
    /// Faults in a row, or within one second, that stop the node.
    pub limit: u64,
    /// Steps in one second of simulated time.
    pub window_steps: u64,
}

impl FaultPolicy {
    /// `limit` faults (`max_consecutive_faults`) at time step `dt` (s).
    pub fn new(limit: usize, dt: f64) -> Self {
        Self {
            limit: limit as u64,
            window_steps: (1.0 / dt).round().max(1.0) as u64,
        }
    }
}

/// Why persistent faults stop the node.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{FaultCounters, FaultPolicy, FaultVerdict, StopReason};
/// // limit 3, 1 ms steps: three faults within 1000 steps stop the node even with good steps between
/// let policy = FaultPolicy::new(3, 1e-3);
/// let mut c = FaultCounters::default();
/// for step in [100, 400] {
///     assert_eq!(c.record(step, &policy), FaultVerdict::Reset);
///     c.good_step();
/// }
/// let FaultVerdict::Stop(why) = c.record(900, &policy) else { panic!("should stop") };
/// assert_eq!(why, StopReason::WithinOneSecond { limit: 3 });
/// assert_eq!(why.to_string(), "3 failed steps within 1 s of simulated time, each after a reset to rest");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StopReason {
    /// `limit` faults in a row, each after a reset to rest.
    #[error("{limit} failed steps in a row even after resets to rest")]
    InARow {
        /// The limit.
        limit: u64,
    },
    /// `limit` faults within one second of simulated time.
    #[error("{limit} failed steps within 1 s of simulated time, each after a reset to rest")]
    WithinOneSecond {
        /// The limit.
        limit: u64,
    },
}

/// What the node does after a fault.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{FaultCounters, FaultPolicy, FaultVerdict};
/// // a limit of 1: the first fault already stops
/// let mut c = FaultCounters::default();
/// assert!(matches!(c.record(1, &FaultPolicy::new(1, 1e-3)), FaultVerdict::Stop(_)));
/// // faults more than a second apart, each followed by a good step, never stop
/// let policy = FaultPolicy::new(2, 1e-3);
/// let mut c = FaultCounters::default();
/// for k in 1..=5 {
///     assert_eq!(c.record(k * 1500, &policy), FaultVerdict::Reset);
///     c.good_step();
/// }
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultVerdict {
    /// Reset the muscle to rest and go on.
    Reset,
    /// Reset, and stop the node cleanly.
    Stop(StopReason),
}

/// A muscle's fault counters.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{FaultCounters, FaultPolicy};
/// let policy = FaultPolicy::new(10, 1e-3);
/// let mut c = FaultCounters::default();
/// c.record(5, &policy);
/// c.record(6, &policy);
/// assert_eq!((c.consecutive, c.resets, c.window_faults), (2, 2, 2));
/// // a good step ends the run; the resets stay counted
/// c.good_step();
/// assert_eq!((c.consecutive, c.resets), (0, 2));
/// // a second later a new window starts
/// c.record(6 + policy.window_steps, &policy);
/// assert_eq!((c.window_start, c.window_faults), (6 + policy.window_steps, 1));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultCounters {
    /// Faults since the last good step.
    pub consecutive: u64,
    /// Resets to rest after faults.
    pub resets: u64,
    /// Faults since `window_start` (a step count), for the faults-per-second limit.
    pub window_faults: u64,
    /// Step where the current one-second window started.
    pub window_start: u64,
    /// Failed steps blamed on the kinematic input (input dropped, node running on).
    pub input_faults: u64,
}

impl FaultCounters {
    /// Records a fault at step `step` (the step count since start): the muscle is reset to
    /// rest, and `policy` says whether the node stops.
    pub fn record(&mut self, step: u64, policy: &FaultPolicy) -> FaultVerdict {
        self.consecutive += 1;
        self.resets += 1;
        // faults per second of simulated time, so intermittent failures are caught too
        if step - self.window_start >= policy.window_steps {
            self.window_start = step;
            self.window_faults = 0;
        }
        self.window_faults += 1;
        if self.consecutive >= policy.limit {
            FaultVerdict::Stop(StopReason::InARow {
                limit: policy.limit,
            })
        } else if self.window_faults >= policy.limit {
            FaultVerdict::Stop(StopReason::WithinOneSecond {
                limit: policy.limit,
            })
        } else {
            FaultVerdict::Reset
        }
    }

    /// A good step: the run of consecutive faults ends.
    pub fn good_step(&mut self) {
        self.consecutive = 0;
    }
}

/// Whether a fault is blamed on the kinematic input: it has input, and the prescribed
/// muscle–tendon length moved away from the one of the last good step.
///
/// # Examples
/// ```
/// use myolattice::ros::node::blame_kinematic_input;
/// assert!(blame_kinematic_input(true, 0.31, 0.30));
/// assert!(!blame_kinematic_input(true, 0.30, 0.30));
/// assert!(!blame_kinematic_input(false, 0.31, 0.30));
/// ```
pub fn blame_kinematic_input(has_input: bool, prescribed: f64, good: f64) -> bool {
    has_input && prescribed != good
}

/// Steps between two saves of each muscle's good state (the state a fault blamed on the
/// kinematic input goes back to).
pub const SAVE_EVERY_STEPS: u64 = 100;

/// At most one log line per interval.
///
/// # Examples
/// ```
/// use myolattice::ros::node::LogThrottle;
/// let mut t = LogThrottle::default();
/// // the first line goes out; then one per second
/// let lines: Vec<f64> = (0..30).map(|k| k as f64 * 0.1).filter(|&now| t.ready(now, 1.0)).collect();
/// assert_eq!(lines.len(), 3);
/// assert!(lines.windows(2).all(|w| w[1] - w[0] >= 1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogThrottle {
    last: f64,
}

impl Default for LogThrottle {
    fn default() -> Self {
        Self {
            last: f64::NEG_INFINITY,
        }
    }
}

impl LogThrottle {
    /// Whether to log at `now` (s) with at least `interval` (s) since the last line; if so,
    /// `now` becomes the last line's time.
    pub fn ready(&mut self, now: f64, interval: f64) -> bool {
        if now - self.last >= interval {
            self.last = now;
            true
        } else {
            false
        }
    }
}

/// Whether every number of a state is finite (nothing else is published).
///
/// # Examples
/// ```
/// use myolattice::ros::node::state_is_finite;
/// let mut s = myolattice::mechanics::MuscleState::default();
/// assert!(state_is_finite(&s));
/// s.volume = f64::INFINITY;
/// assert!(!state_is_finite(&s));
/// ```
pub fn state_is_finite(s: &crate::mechanics::MuscleState) -> bool {
    s.time.is_finite()
        && s.force.iter().all(|x| x.is_finite())
        && s.volume.is_finite()
        && s.volume_error.is_finite()
        && s.muscle_tendon_length.is_finite()
        && s.control_points
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
        && s.fibres.iter().all(|f| {
            f.length.is_finite()
                && f.velocity.is_finite()
                && f.pennation.is_finite()
                && f.activation.is_finite()
                && f.excitation.is_finite()
                && f.active_force.is_finite()
                && f.passive_force.is_finite()
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_in_a_row_stop_and_a_good_step_clears_them() {
        let p = FaultPolicy::new(3, 1e-3);
        assert_eq!(p.window_steps, 1000);
        let mut c = FaultCounters::default();
        assert_eq!(c.record(5000, &p), FaultVerdict::Reset);
        assert_eq!(c.record(5001, &p), FaultVerdict::Reset);
        c.good_step();
        assert_eq!(c.consecutive, 0);
        // two in the window so far: the third within 1 s stops, though not in a row
        assert_eq!(
            c.record(5500, &p),
            FaultVerdict::Stop(StopReason::WithinOneSecond { limit: 3 })
        );
        assert_eq!(c.resets, 3);
    }

    #[test]
    fn the_window_restarts_after_one_second() {
        let p = FaultPolicy::new(3, 1e-3);
        let mut c = FaultCounters::default();
        for step in [100, 600] {
            assert_eq!(c.record(step, &p), FaultVerdict::Reset);
            c.good_step();
        }
        // 1000 steps after the window start: a new window, one fault in it
        assert_eq!(c.record(1100, &p), FaultVerdict::Reset);
        assert_eq!((c.window_start, c.window_faults), (1100, 1));
        c.good_step();
        assert_eq!(c.record(1200, &p), FaultVerdict::Reset);
        c.good_step();
        assert_eq!(
            c.record(2099, &p),
            FaultVerdict::Stop(StopReason::WithinOneSecond { limit: 3 })
        );
    }

    #[test]
    fn in_a_row_wins_over_the_window_and_names_the_limit() {
        let p = FaultPolicy::new(2, 1e-3);
        let mut c = FaultCounters::default();
        c.record(1, &p);
        let v = c.record(2, &p);
        assert_eq!(v, FaultVerdict::Stop(StopReason::InARow { limit: 2 }));
        let FaultVerdict::Stop(r) = v else {
            unreachable!()
        };
        assert_eq!(
            r.to_string(),
            "2 failed steps in a row even after resets to rest"
        );
    }

    #[test]
    fn throttle_lets_one_line_per_interval() {
        let mut t = LogThrottle::default();
        assert!(t.ready(0.0, 1.0));
        assert!(!t.ready(0.5, 1.0));
        assert!(t.ready(1.0, 1.0));
    }

    #[test]
    fn finite_check() {
        let mut s = crate::mechanics::MuscleState::default();
        assert!(state_is_finite(&s));
        s.force.x = f64::NAN;
        assert!(!state_is_finite(&s));
    }
}
