//! Pacing (pure): how many steps are due on the wall clock or on `/clock`, how many are
//! skipped when the node falls behind, the stamp of each step, and publication dividers.
//! No clock is read here: the caller passes the times in.

use crate::interfaces::builtin_interfaces::Time;

/// Steps between publications for a rate (Hz) at step `dt` (s); 0 = never.
///
/// # Examples
/// ```
/// use myolattice::ros::node::steps_per_publish;
/// assert_eq!(steps_per_publish(100.0, 1e-3), 10);
/// assert_eq!(steps_per_publish(0.0, 1e-3), 0);
/// ```
pub fn steps_per_publish(rate: f64, dt: f64) -> u64 {
    if rate.is_nan() || dt.is_nan() || rate <= 0.0 || dt <= 0.0 {
        return 0;
    }
    ((1.0 / (rate * dt)).round() as u64).max(1)
}

/// Whether step number `step` publishes at `rate` (Hz) with time step `dt` (s).
///
/// # Examples
/// ```
/// use myolattice::ros::node::publishes_at;
/// assert!(publishes_at(100.0, 1e-3, 20));
/// assert!(!publishes_at(100.0, 1e-3, 21));
/// assert!(!publishes_at(0.0, 1e-3, 20));
/// ```
pub fn publishes_at(rate: f64, dt: f64, step: u64) -> bool {
    let n = steps_per_publish(rate, dt);
    n > 0 && step % n == 0
}

/// The steps one pass of the loop runs.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{Due, Pacer};
/// let mut p = Pacer::new(1e-3, 0, false);
/// // 2.5 ms after the start: 2 steps due, all run
/// assert_eq!(p.due(0.0025, 10), Due { run: 2, skipped: 0, behind: 2 });
/// // (those 2 not run) at 52.5 ms 52 are due: at most 10 run, the rest skipped for good
/// let d = p.due(0.0525, 10);
/// assert_eq!(d.run + d.skipped, d.behind);
/// assert_eq!((d.behind, d.run), (52, 10));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Due {
    /// Steps to run now.
    pub run: u64,
    /// Steps skipped because more than the catch-up limit were due.
    pub skipped: u64,
    /// Steps that were due before skipping.
    pub behind: u64,
}

/// What a `/clock` message did to sim-time pacing.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{ClockEvent, Pacer};
/// let mut p = Pacer::new(1e-3, 0, true);
/// assert_eq!(p.stamp_ns(), None); // no /clock yet
/// assert_eq!(p.on_clock(5_000_000_000), ClockEvent::Anchored);
/// assert_eq!(p.on_clock(5_010_500_000), ClockEvent::Advanced);
/// assert_eq!(p.due(0.0, 100).run, 10); // 10.5 ms of sim time: 10 whole 1 ms steps
/// assert_eq!(p.on_clock(1_000_000_000), ClockEvent::JumpedBack); // a replay restarted
/// assert_eq!(p.stamp_ns(), Some(1_000_000_000));
/// assert_eq!(p.due(0.0, 100).run, 0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockEvent {
    /// The first message since sim time was switched on: pacing anchors on it.
    Anchored,
    /// The clock went backwards: pacing re-anchors on it.
    JumpedBack,
    /// The clock moved on.
    Advanced,
}

/// The step clock of the node: wall-clock pacing, or `/clock` with use_sim_time.
///
/// # Examples
/// ```
/// use myolattice::ros::node::Pacer;
/// let mut p = Pacer::new(1e-3, 0, false);
/// let due = p.due(0.0105, 5); // 10 steps due, at most 5 at once
/// assert_eq!((due.run, due.skipped), (5, 5));
/// for _ in 0..due.run {
///     p.begin_step();
///     p.end_step();
/// }
/// assert_eq!(p.due(0.0105, 5).run, 0);
/// assert_eq!(p.total_steps(), 5);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Pacer {
    dt: f64,
    sim: bool,
    wall0_ns: i64,
    total_steps: u64,
    /// Wall-clock steps run or skipped since the start (the pacing reference).
    paced_steps: u64,
    /// Steps skipped while behind real time: stamps keep following the wall clock.
    skipped_for_stamp: u64,
    /// Added to wall-clock stamps after a switch back from sim time (ns).
    stamp_offset_ns: i64,
    clock: Option<i64>,
    clock_origin: Option<i64>,
    sim_steps_since_origin: u64,
}

impl Pacer {
    /// A pacer for time step `dt` (s) whose wall-clock stamps start at `wall0_ns`; `sim`:
    /// follow `/clock` (use_sim_time).
    pub fn new(dt: f64, wall0_ns: i64, sim: bool) -> Self {
        Self {
            dt,
            sim,
            wall0_ns,
            total_steps: 0,
            paced_steps: 0,
            skipped_for_stamp: 0,
            stamp_offset_ns: 0,
            clock: None,
            clock_origin: None,
            sim_steps_since_origin: 0,
        }
    }

    /// Steps simulated so far.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// Whether steps follow `/clock`.
    pub fn sim_time(&self) -> bool {
        self.sim
    }

    /// The steps due at `now` (s since start; ignored with sim time), at most `max_catchup`;
    /// the rest are skipped (counted as run for pacing, and for the wall-clock stamps).
    pub fn due(&mut self, now: f64, max_catchup: u64) -> Due {
        let dt = self.dt;
        let target = if self.sim {
            let due = match (self.clock, self.clock_origin) {
                (Some(c), Some(o)) => (((c - o) as f64 * 1e-9) / dt).floor().max(0.0) as u64,
                _ => self.sim_steps_since_origin,
            };
            due.saturating_sub(self.sim_steps_since_origin)
        } else {
            ((now / dt).floor() as u64).saturating_sub(self.paced_steps)
        };
        if target > max_catchup {
            let skipped = target - max_catchup;
            if self.sim {
                self.sim_steps_since_origin += skipped;
            } else {
                self.paced_steps += skipped;
                self.skipped_for_stamp += skipped;
            }
            Due {
                run: max_catchup,
                skipped,
                behind: target,
            }
        } else {
            Due {
                run: target,
                skipped: 0,
                behind: target,
            }
        }
    }

    /// Starts a step: the step count (and so [`Pacer::stamp`]) moves on.
    pub fn begin_step(&mut self) {
        self.total_steps += 1;
    }

    /// Ends a step started with [`Pacer::begin_step`].
    pub fn end_step(&mut self) {
        if self.sim {
            self.sim_steps_since_origin += 1;
        } else {
            self.paced_steps += 1;
        }
    }

    /// The stamp of the current step (ns): the wall clock at the start plus the steps run and
    /// skipped, or the `/clock` anchor plus the steps since; `None` with sim time before the
    /// first `/clock` message.
    pub fn stamp_ns(&self) -> Option<i64> {
        if self.sim {
            match (self.clock_origin, self.clock) {
                (Some(o), Some(_)) => {
                    Some(o + (self.sim_steps_since_origin as f64 * self.dt * 1e9) as i64)
                }
                _ => None,
            }
        } else {
            Some(self.wall_stamp_ns() + self.stamp_offset_ns)
        }
    }

    /// [`Pacer::stamp_ns`] as a message stamp (zero before the first `/clock`).
    pub fn stamp(&self) -> Time {
        self.stamp_ns().map(Time::from_nanos).unwrap_or_default()
    }

    fn wall_stamp_ns(&self) -> i64 {
        self.wall0_ns
            + ((self.total_steps + self.skipped_for_stamp) as f64 * self.dt * 1e9).round() as i64
    }

    /// A `/clock` message at `ns`.
    pub fn on_clock(&mut self, ns: i64) -> ClockEvent {
        let event = match (self.clock, self.clock_origin) {
            (Some(prev), Some(_)) if ns < prev => {
                self.clock_origin = Some(ns);
                self.sim_steps_since_origin = 0;
                ClockEvent::JumpedBack
            }
            (_, None) => {
                self.clock_origin = Some(ns);
                self.sim_steps_since_origin = 0;
                ClockEvent::Anchored
            }
            _ => ClockEvent::Advanced,
        };
        self.clock = Some(ns);
        event
    }

    /// Switches between wall-clock and sim-time pacing at `at` (s since start) with the wall
    /// clock at `wall_now_ns`, keeping the step count and the stamps continuous. Sim time
    /// re-anchors on the next `/clock` message; back on the wall clock, stamps continue from
    /// now and pacing from the current step: the time spent in sim time is neither caught up
    /// nor counted as skipped.
    pub fn switch(&mut self, sim: bool, at: f64, wall_now_ns: i64) {
        if sim == self.sim {
            return;
        }
        self.sim = sim;
        if sim {
            self.clock_origin = None;
            self.clock = None;
            self.sim_steps_since_origin = 0;
        } else {
            self.stamp_offset_ns = wall_now_ns - self.wall_stamp_ns();
            self.paced_steps = (at / self.dt).floor() as u64;
        }
    }

    /// How far the steps run lag behind `elapsed` (s since start) on the wall clock; `None`
    /// with sim time.
    pub fn lag(&self, elapsed: f64) -> Option<f64> {
        (!self.sim).then_some(elapsed - self.paced_steps as f64 * self.dt)
    }

    /// When the next step is due (s since start), `now` being the time after this pass.
    pub fn next_deadline(&self, now: f64) -> f64 {
        if self.sim {
            now + 0.0005
        } else {
            (self.paced_steps + 1) as f64 * self.dt
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(p: &mut Pacer, n: u64) {
        for _ in 0..n {
            p.begin_step();
            p.end_step();
        }
    }

    #[test]
    fn publish_divider() {
        assert_eq!(steps_per_publish(1000.0, 1e-3), 1);
        assert_eq!(steps_per_publish(100.0, 1e-3), 10);
        assert_eq!(steps_per_publish(5000.0, 1e-3), 1);
        assert_eq!(steps_per_publish(0.0, 1e-3), 0);
        assert_eq!(steps_per_publish(f64::NAN, 1e-3), 0);
        assert!(publishes_at(1000.0, 1e-3, 7));
        assert_eq!((0..100).filter(|&k| publishes_at(50.0, 1e-3, k)).count(), 5);
    }

    #[test]
    fn wall_clock_catches_up_within_the_limit_and_stamps_count_skipped_steps() {
        let mut p = Pacer::new(1e-3, 1_000_000_000, false);
        assert_eq!(p.due(0.0035, 10).run, 3);
        run(&mut p, 3);
        assert_eq!(p.stamp_ns(), Some(1_003_000_000));
        assert!((p.lag(0.0035).unwrap() - 0.0005).abs() < 1e-12);
        // 1 s behind with a limit of 20: 977 skipped
        let d = p.due(1.0005, 20);
        assert_eq!(
            d,
            Due {
                run: 20,
                skipped: 977,
                behind: 997
            }
        );
        run(&mut p, 20);
        assert_eq!(p.total_steps(), 23);
        // stamps follow the wall clock: steps run + skipped
        assert_eq!(p.stamp_ns(), Some(2_000_000_000));
        assert_eq!(p.due(1.0005, 20).run, 0);
        assert!((p.next_deadline(1.0) - 1.001).abs() < 1e-12);
    }

    #[test]
    fn sim_time_follows_clock_and_re_anchors_when_it_jumps_back() {
        let mut p = Pacer::new(1e-3, 0, true);
        assert_eq!(p.due(5.0, 10).run, 0, "no /clock yet: nothing due");
        assert_eq!(p.stamp_ns(), None);
        assert_eq!(p.stamp(), Time::default());
        assert_eq!(p.on_clock(7_000_000_000), ClockEvent::Anchored);
        assert_eq!(p.on_clock(7_004_500_000), ClockEvent::Advanced);
        assert_eq!(p.due(0.0, 10).run, 4);
        run(&mut p, 4);
        assert_eq!(p.stamp_ns(), Some(7_004_000_000));
        assert_eq!(p.lag(1.0), None);
        assert_eq!(p.on_clock(3_000_000_000), ClockEvent::JumpedBack);
        assert_eq!(p.due(0.0, 10).run, 0);
        assert_eq!(p.stamp_ns(), Some(3_000_000_000));
        assert_eq!(p.total_steps(), 4);
    }

    #[test]
    fn switching_keeps_stamps_continuous() {
        let mut p = Pacer::new(1e-3, 0, false);
        assert_eq!(p.due(0.010, 100).run, 10);
        run(&mut p, 10);
        p.switch(true, 0.010, 10_000_000);
        assert!(p.sim_time());
        p.on_clock(50_000_000_000);
        p.on_clock(50_002_500_000);
        let d = p.due(0.0, 100);
        run(&mut p, d.run);
        assert_eq!(p.total_steps(), 12);
        // back on the wall clock at t = 3 s: stamps go on from the wall clock now, and the
        // 3 s spent in sim time are neither caught up nor skipped
        p.switch(false, 3.0, 3_000_000_000);
        assert_eq!(p.stamp_ns(), Some(3_000_000_000));
        assert_eq!(p.due(3.0005, 100).run, 0);
        assert_eq!(p.due(3.0015, 100).run, 1);
        run(&mut p, 1);
        assert_eq!(p.stamp_ns(), Some(3_001_000_000));
    }
}
