//! Kinematic input of one muscle: joint states or a direct muscle–tendon length (pure).
//!
//! | input | behaviour |
//! |---|---|
//! | JointState lacking one of the muscle's joints | rejected (counted, warned), previous kinematics stay |
//! | non-finite position or velocity of one of its joints | rejected |
//! | `position`/`velocity` arrays of another length than `name` (velocity may be empty = 0) | rejected |
//! | length message not `[L]` or `[L, dL/dt]`, non-finite, or L ≤ 0 | rejected |
//! | an angle outside `[min_angle, max_angle]`, a joint velocity above `max_joint_velocity`, a length outside `[min_length_ratio, max_length_ratio]` × rest, a lengthening velocity above `max_length_rate` | rejected (counted as out of range), previous kinematics stay |
//! | a jump of the length | the prescribed length moves towards it at `max_length_rate` at most ([`KinematicInput::tick_step`]) |
//! | a step that fails right after the length changed | [`KinematicInput::reject_after_fault`]: the input is dropped and a known-good length held |
//! | between messages | length and angles extrapolated with the velocities for at most `max_extrapolation` |
//! | never received | no override: the muscle stays at its rest length (reference angles) |
//! | no valid message for `timeout` (stale) | the last extrapolated length and angles are held, velocity 0 |
//!
//! The newest accepted message of either kind wins. With a direct length the joint angles are
//! unknown and torques are computed at the reference angles.
//!
//! # Examples
//! ```
//! use myolattice::mechanics::{JointConfig, JointCoupling};
//! use myolattice::ros::kinematics::{KinematicConfig, KinematicInput};
//! let ankle = JointConfig { name: "ankle".into(), moment_arm: vec![0.05], reference_angle: 0.0, valid_range: None };
//! let mut k = KinematicInput::new(JointCoupling::new(vec![ankle], 0.3), KinematicConfig::default());
//! assert_eq!(k.tick(0.0), None); // nothing yet: rest length
//! k.apply_joint_state(0.0, &["ankle".to_string()], &[0.2], &[1.0]).unwrap();
//! let l = k.tick(0.01).unwrap();
//! // 0.2 rad plus 10 ms at 1 rad/s, times 5 cm
//! assert!((l - (0.3 - 0.05 * 0.21)).abs() < 1e-12);
//! ```

use crate::mechanics::JointCoupling;

/// Tunables of the kinematic input.
///
/// # Examples
/// ```
/// use myolattice::mechanics::JointCoupling;
/// use myolattice::ros::kinematics::{KinematicConfig, KinematicInput};
/// let config = KinematicConfig { timeout: 0.1, max_extrapolation: 0.02, ..KinematicConfig::default() };
/// let mut k = KinematicInput::new(JointCoupling::new(vec![], 0.3), config);
/// k.apply_length(0.0, &[0.3, 0.1]).unwrap(); // 0.3 m, lengthening at 0.1 m/s
/// // extrapolated with the velocity, for max_extrapolation at most
/// assert!((k.tick(0.01).unwrap() - 0.301).abs() < 1e-12);
/// assert!((k.tick(0.05).unwrap() - 0.302).abs() < 1e-12);
/// // stale after the timeout: the length is held, the velocity is 0
/// k.tick(0.2);
/// assert!(k.is_stale());
/// assert_eq!(k.length().1, 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicConfig {
    /// Time without a valid message after which kinematics are stale (s); ≤ 0: never.
    pub timeout: f64,
    /// Longest extrapolation with the last velocities (s).
    pub max_extrapolation: f64,
    /// Minimum time between two warnings of one kind (s).
    pub warn_interval: f64,
    /// Plausible ranges.
    pub limits: KinematicLimits,
}

impl Default for KinematicConfig {
    fn default() -> Self {
        Self {
            timeout: 0.5,
            max_extrapolation: 0.02,
            warn_interval: 1.0,
            limits: KinematicLimits::default(),
        }
    }
}

/// Plausible kinematics: anything outside is rejected (defaults: the node's parameters
/// `kinematics.*`, documented in docs/ros-interface.md).
///
/// # Examples
/// ```
/// use myolattice::mechanics::JointCoupling;
/// use myolattice::ros::kinematics::{KinematicConfig, KinematicInput, KinematicLimits};
/// let d = KinematicLimits::default();
/// // unusable values fall back to the defaults, usable ones stay
/// let l = KinematicLimits { min_length_ratio: 2.0, max_length_rate: f64::NAN, max_joint_velocity: 10.0, ..d }.sanitized();
/// assert_eq!((l.min_length_ratio, l.max_length_rate, l.max_joint_velocity), (d.min_length_ratio, d.max_length_rate, 10.0));
/// // the accepted lengths are the ratios times the rest length
/// let k = KinematicInput::new(JointCoupling::new(vec![], 0.3), KinematicConfig::default());
/// let (lo, hi) = k.length_range();
/// assert!((lo - 0.3 * d.min_length_ratio).abs() < 1e-15 && (hi - 0.3 * d.max_length_ratio).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicLimits {
    /// Shortest muscle–tendon length, times the rest length.
    pub min_length_ratio: f64,
    /// Longest muscle–tendon length, times the rest length.
    pub max_length_ratio: f64,
    /// Fastest joint velocity (rad/s).
    pub max_joint_velocity: f64,
    /// Smallest joint angle (rad).
    pub min_angle: f64,
    /// Largest joint angle (rad).
    pub max_angle: f64,
    /// Fastest muscle–tendon lengthening velocity (m/s); also the prescribed length's slew rate.
    pub max_length_rate: f64,
}

impl KinematicLimits {
    /// These limits with every unusable value (NaN, a negative rate, a ratio above 1 as the
    /// minimum, angles in the wrong order) replaced by the default's.
    pub fn sanitized(self) -> Self {
        let d = Self::default();
        let ok = |x: f64| x.is_finite();
        let mut l = self;
        if !(ok(l.min_length_ratio) && l.min_length_ratio > 0.0 && l.min_length_ratio <= 1.0) {
            l.min_length_ratio = d.min_length_ratio;
        }
        if !(ok(l.max_length_ratio) && l.max_length_ratio >= 1.0) {
            l.max_length_ratio = d.max_length_ratio;
        }
        if !(ok(l.max_joint_velocity) && l.max_joint_velocity > 0.0) {
            l.max_joint_velocity = d.max_joint_velocity;
        }
        if !(ok(l.min_angle) && ok(l.max_angle) && l.min_angle < l.max_angle) {
            l.min_angle = d.min_angle;
            l.max_angle = d.max_angle;
        }
        if !(ok(l.max_length_rate) && l.max_length_rate > 0.0) {
            l.max_length_rate = d.max_length_rate;
        }
        l
    }
}

impl Default for KinematicLimits {
    fn default() -> Self {
        Self {
            min_length_ratio: 0.5,
            max_length_ratio: 1.5,
            max_joint_velocity: 50.0,
            min_angle: -std::f64::consts::PI,
            max_angle: std::f64::consts::PI,
            max_length_rate: 2.5,
        }
    }
}

/// Counters of the kinematic input (monotonic).
///
/// # Examples
/// ```
/// use myolattice::mechanics::{JointConfig, JointCoupling};
/// use myolattice::ros::kinematics::{KinematicConfig, KinematicCounters, KinematicInput};
/// let ankle = JointConfig { name: "ankle".into(), moment_arm: vec![0.05], reference_angle: 0.0, valid_range: None };
/// let mut k = KinematicInput::new(JointCoupling::new(vec![ankle], 0.3), KinematicConfig::default());
/// let names = ["ankle".to_string()];
/// let _ = k.apply_joint_state(0.0, &names, &[0.1], &[]);             // accepted (velocity 0)
/// let _ = k.apply_joint_state(0.0, &["knee".to_string()], &[0.1], &[]); // ankle missing
/// let _ = k.apply_joint_state(0.0, &names, &[f64::NAN], &[]);         // not finite
/// let _ = k.apply_joint_state(0.0, &names, &[0.1], &[1.0, 2.0]);      // lengths disagree
/// let _ = k.apply_joint_state(0.0, &names, &[0.1], &[99.0]);          // too fast
/// let c: KinematicCounters = *k.counters();
/// assert_eq!(c.received, 5);
/// assert_eq!(c.received, c.accepted + c.missing_joint + c.invalid_value + c.wrong_length + c.out_of_range);
/// assert_eq!((c.accepted, c.missing_joint, c.out_of_range), (1, 1, 1));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct KinematicCounters {
    /// Messages received (both kinds).
    pub received: u64,
    /// Messages accepted.
    pub accepted: u64,
    /// Rejected: one of the muscle's joints missing.
    pub missing_joint: u64,
    /// Rejected: non-finite or non-positive values.
    pub invalid_value: u64,
    /// Rejected: array lengths inconsistent.
    pub wrong_length: u64,
    /// Rejected: outside the plausible ranges ([`KinematicLimits`]).
    pub out_of_range: u64,
    /// Dropped after a failed step of the muscle ([`KinematicInput::reject_after_fault`]).
    pub fault_rejected: u64,
    /// Transitions into the stale state.
    pub stale_events: u64,
}

/// Why a kinematic message was rejected.
///
/// # Examples
/// ```
/// use myolattice::mechanics::JointCoupling;
/// use myolattice::ros::kinematics::{KinematicConfig, KinematicInput, KinematicRejection};
/// let mut k = KinematicInput::new(JointCoupling::new(vec![], 0.3), KinematicConfig::default());
/// // 1 m for a 0.3 m muscle is beyond 1.5 × rest: the range is in the error
/// let e = k.apply_length(0.0, &[1.0]).unwrap_err();
/// let (lo, hi) = k.length_range();
/// assert_eq!(e, KinematicRejection::OutOfRange { what: "muscle–tendon length (m)".into(), value: 1.0, min: lo, max: hi });
/// assert!(e.to_string().starts_with("muscle–tendon length (m) is 1, outside the plausible range"));
/// // the rejected message left no input
/// assert_eq!(k.tick(0.0), None);
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicRejection {
    /// A configured joint is not in the message.
    #[error("joint '{0}' missing from the JointState")]
    MissingJoint(String),
    /// A value is not finite (or a length not positive).
    #[error("{what} is {value}")]
    InvalidValue {
        /// Which value.
        what: String,
        /// The value.
        value: f64,
    },
    /// Array lengths disagree.
    #[error("{0}")]
    WrongLength(String),
    /// A value outside its plausible range.
    #[error("{what} is {value}, outside the plausible range [{min}, {max}]")]
    OutOfRange {
        /// Which value.
        what: String,
        /// The value.
        value: f64,
        /// Lowest accepted.
        min: f64,
        /// Highest accepted.
        max: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    None,
    Joints,
    Length,
}

/// The kinematic input state of one muscle.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{JointConfig, JointCoupling};
/// use myolattice::ros::kinematics::{KinematicConfig, KinematicInput};
/// // constant 4 cm moment arm: L = 0.3 − 0.04 θ
/// let ankle = JointConfig { name: "ankle".into(), moment_arm: vec![0.04], reference_angle: 0.0, valid_range: None };
/// let mut k = KinematicInput::new(JointCoupling::new(vec![ankle], 0.3), KinematicConfig::default());
/// k.apply_lookup(0.0, |name| (name == "ankle").then_some((0.5, 0.0))).unwrap();
/// assert!((k.tick(0.0).unwrap() - (0.3 - 0.04 * 0.5)).abs() < 1e-12);
/// assert_eq!(k.angles(), [0.5]);
/// // a direct length message wins over the joints (the newest accepted wins)
/// k.apply_length(0.001, &[0.29]).unwrap();
/// assert_eq!(k.tick(0.001), Some(0.29));
/// // after a failed step: drop the input, hold a known-good length
/// k.reject_after_fault(0.002, 0.285);
/// assert_eq!(k.tick(0.002), Some(0.285));
/// assert_eq!(k.counters().fault_rejected, 1);
/// ```
#[derive(Debug, Clone)]
pub struct KinematicInput {
    coupling: JointCoupling,
    config: KinematicConfig,
    source: Source,
    received_at: f64,
    // last accepted values
    angles0: Vec<f64>,
    rates0: Vec<f64>,
    length0: f64,
    length_rate0: f64,
    // current (extrapolated / held) values
    angles: Vec<f64>,
    rates: Vec<f64>,
    length: f64,
    length_rate: f64,
    stale: bool,
    prev_angles: Vec<f64>,
    prev_rates: Vec<f64>,
    /// The prescribed (slew-limited) length; the rest length before any input.
    output: f64,
    rest_length: f64,
    counters: KinematicCounters,
    last_warn: f64,
    suppressed: u64,
}

impl KinematicInput {
    /// Input for a muscle coupled to its joints by `coupling`.
    pub fn new(coupling: JointCoupling, config: KinematicConfig) -> Self {
        let angles: Vec<f64> = coupling.reference_angles().collect();
        let n = angles.len();
        let length = coupling.length(&angles);
        let config = KinematicConfig {
            limits: config.limits.sanitized(),
            ..config
        };
        Self {
            coupling,
            config,
            source: Source::None,
            received_at: f64::NEG_INFINITY,
            angles0: angles.clone(),
            rates0: vec![0.0; n],
            length0: length,
            length_rate0: 0.0,
            angles,
            rates: vec![0.0; n],
            length,
            length_rate: 0.0,
            stale: false,
            prev_angles: vec![0.0; n],
            prev_rates: vec![0.0; n],
            output: length,
            rest_length: length,
            counters: KinematicCounters::default(),
            last_warn: f64::NEG_INFINITY,
            suppressed: 0,
        }
    }

    /// Replaces the tunables (unusable limits fall back to the defaults, see
    /// [`KinematicLimits::sanitized`]).
    pub fn set_config(&mut self, mut config: KinematicConfig) {
        config.limits = config.limits.sanitized();
        self.config = config;
    }

    /// The moment-arm model.
    pub fn coupling(&self) -> &JointCoupling {
        &self.coupling
    }

    /// Counters.
    pub fn counters(&self) -> &KinematicCounters {
        &self.counters
    }

    /// Whether input has gone stale.
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// Whether any kinematic message was ever accepted.
    pub fn has_input(&self) -> bool {
        self.source != Source::None
    }

    /// The current joint angles (rad): extrapolated, held, or the reference angles.
    pub fn angles(&self) -> &[f64] {
        &self.angles
    }

    /// The current joint velocities (rad/s); 0 when stale or driven by length.
    pub fn velocities(&self) -> &[f64] {
        &self.rates
    }

    /// The current muscle–tendon length (m) and lengthening velocity (m/s).
    pub fn length(&self) -> (f64, f64) {
        (self.length, self.length_rate)
    }

    fn reject(&mut self, now: f64, e: KinematicRejection) -> Result<(), KinematicRejection> {
        match &e {
            KinematicRejection::MissingJoint(_) => self.counters.missing_joint += 1,
            KinematicRejection::InvalidValue { .. } => self.counters.invalid_value += 1,
            KinematicRejection::WrongLength(_) => self.counters.wrong_length += 1,
            KinematicRejection::OutOfRange { .. } => self.counters.out_of_range += 1,
        }
        if now - self.last_warn >= self.config.warn_interval {
            let extra = std::mem::take(&mut self.suppressed);
            log::warn!("kinematic input rejected: {e} ({extra} more rejections suppressed)");
            self.last_warn = now;
        } else {
            self.suppressed += 1;
        }
        Err(e)
    }

    /// Accepts a sensor_msgs/JointState (`names`, `position`, `velocity`; velocity may be empty).
    ///
    /// # Failures
    /// [`KinematicRejection`]; the previous kinematics stay.
    pub fn apply_joint_state(
        &mut self,
        now: f64,
        names: &[String],
        position: &[f64],
        velocity: &[f64],
    ) -> Result<(), KinematicRejection> {
        self.apply_joints(now, names.len(), position.len(), velocity.len(), |name| {
            names
                .iter()
                .position(|n| n == name)
                .map(|i| (position[i], velocity.get(i).copied().unwrap_or(0.0)))
        })
    }

    /// Accepts joint angles and velocities found by name through `lookup` (shared memory).
    ///
    /// # Failures
    /// [`KinematicRejection`]; the previous kinematics stay.
    pub fn apply_lookup(
        &mut self,
        now: f64,
        lookup: impl Fn(&str) -> Option<(f64, f64)>,
    ) -> Result<(), KinematicRejection> {
        self.apply_joints(now, 0, 0, 0, lookup)
    }

    fn apply_joints(
        &mut self,
        now: f64,
        n_names: usize,
        n_pos: usize,
        n_vel: usize,
        lookup: impl Fn(&str) -> Option<(f64, f64)>,
    ) -> Result<(), KinematicRejection> {
        self.counters.received += 1;
        if n_pos != n_names || (n_vel != 0 && n_vel != n_names) {
            return self.reject(
                now,
                KinematicRejection::WrongLength(format!(
                    "JointState with {n_names} names, {n_pos} positions, {n_vel} velocities"
                )),
            );
        }
        for j in 0..self.coupling.len() {
            let name = &self.coupling.joints()[j].name;
            let Some((p, v)) = lookup(name) else {
                let name = name.clone();
                return self.reject(now, KinematicRejection::MissingJoint(name));
            };
            for (what, x) in [("position", p), ("velocity", v)] {
                if !x.is_finite() {
                    let what = format!("{what} of joint '{name}'");
                    return self.reject(now, KinematicRejection::InvalidValue { what, value: x });
                }
            }
            let lim = self.config.limits;
            // the joint's own validity range (mechanics config) narrows the node's
            let (lo, hi) = match self.coupling.joints()[j].valid_range {
                Some([lo, hi]) => (lo.max(lim.min_angle), hi.min(lim.max_angle)),
                None => (lim.min_angle, lim.max_angle),
            };
            if !(lo..=hi).contains(&p) {
                let what = format!("angle of joint '{name}' (rad)");
                return self.reject(
                    now,
                    KinematicRejection::OutOfRange {
                        what,
                        value: p,
                        min: lo,
                        max: hi,
                    },
                );
            }
            if v.abs() > lim.max_joint_velocity {
                let what = format!("velocity of joint '{name}' (rad/s)");
                return self.reject(
                    now,
                    KinematicRejection::OutOfRange {
                        what,
                        value: v,
                        min: -lim.max_joint_velocity,
                        max: lim.max_joint_velocity,
                    },
                );
            }
        }
        // all in range: try them (the previous values are kept until the length checks out)
        self.prev_angles.copy_from_slice(&self.angles0);
        self.prev_rates.copy_from_slice(&self.rates0);
        for j in 0..self.coupling.len() {
            if let Some((p, v)) = lookup(&self.coupling.joints()[j].name) {
                self.angles0[j] = p;
                self.rates0[j] = v;
            }
        }
        let l = self.coupling.length(&self.angles0);
        let dl = self
            .coupling
            .lengthening_velocity(&self.angles0, &self.rates0);
        if let Err(e) = self.check_length(l, dl, "muscle–tendon length from the joint angles") {
            self.angles0.copy_from_slice(&self.prev_angles);
            self.rates0.copy_from_slice(&self.prev_rates);
            return self.reject(now, e);
        }
        self.length0 = l;
        self.length_rate0 = dl;
        self.accept(now, Source::Joints);
        Ok(())
    }

    /// Accepts a direct muscle–tendon length `[L]` or `[L, dL/dt]` (m, m/s).
    ///
    /// # Failures
    /// [`KinematicRejection`]; the previous kinematics stay.
    pub fn apply_length(&mut self, now: f64, data: &[f64]) -> Result<(), KinematicRejection> {
        self.counters.received += 1;
        if data.is_empty() || data.len() > 2 {
            return self.reject(
                now,
                KinematicRejection::WrongLength(format!(
                    "muscle_tendon_length with {} values (send [L] or [L, dL/dt])",
                    data.len()
                )),
            );
        }
        let (l, v) = (data[0], data.get(1).copied().unwrap_or(0.0));
        if !(l.is_finite() && l > 0.0) {
            let what = "muscle–tendon length".into();
            return self.reject(now, KinematicRejection::InvalidValue { what, value: l });
        }
        if !v.is_finite() {
            let what = "lengthening velocity".into();
            return self.reject(now, KinematicRejection::InvalidValue { what, value: v });
        }
        if let Err(e) = self.check_length(l, v, "muscle–tendon length") {
            return self.reject(now, e);
        }
        self.length0 = l;
        self.length_rate0 = v;
        self.angles0.clear();
        self.angles0.extend(self.coupling.reference_angles());
        self.rates0.iter_mut().for_each(|r| *r = 0.0);
        self.accept(now, Source::Length);
        Ok(())
    }

    /// The accepted range of muscle–tendon lengths (m).
    pub fn length_range(&self) -> (f64, f64) {
        let lim = &self.config.limits;
        (
            lim.min_length_ratio * self.rest_length,
            lim.max_length_ratio * self.rest_length,
        )
    }

    fn check_length(&self, l: f64, dl: f64, what: &str) -> Result<(), KinematicRejection> {
        let (lo, hi) = self.length_range();
        if !(l.is_finite() && (lo..=hi).contains(&l)) {
            return Err(KinematicRejection::OutOfRange {
                what: format!("{what} (m)"),
                value: l,
                min: lo,
                max: hi,
            });
        }
        let vmax = self.config.limits.max_length_rate;
        if !(dl.is_finite() && dl.abs() <= vmax) {
            return Err(KinematicRejection::OutOfRange {
                what: "lengthening velocity (m/s)".into(),
                value: dl,
                min: -vmax,
                max: vmax,
            });
        }
        Ok(())
    }

    /// Advances to `now` (s) by one simulation step of `dt` (s) and returns the length to
    /// prescribe: [`Self::tick`]'s, approached at [`KinematicLimits::max_length_rate`] at most
    /// (from the rest length before the first input), or `None` before any input.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::JointCoupling;
    /// use myolattice::ros::kinematics::{KinematicConfig, KinematicInput};
    /// let mut k = KinematicInput::new(JointCoupling::new(vec![], 0.3), KinematicConfig::default());
    /// k.apply_length(0.0, &[0.31]).unwrap();
    /// // 1 cm away, at 2.5 m/s at most: 2.5 mm per millisecond step
    /// assert!((k.tick_step(0.0, 1e-3).unwrap() - 0.3025).abs() < 1e-12);
    /// ```
    pub fn tick_step(&mut self, now: f64, dt: f64) -> Option<f64> {
        let target = self.tick(now)?;
        let max = (self.config.limits.max_length_rate * dt.max(0.0)).max(0.0);
        let d = target - self.output;
        if d.abs() <= max {
            self.output = target; // exactly, without the rounding of output + d
        } else if d.is_finite() {
            self.output += max.copysign(d);
        }
        Some(self.output)
    }

    /// The length last returned by [`Self::tick_step`] (m).
    pub fn prescribed_length(&self) -> f64 {
        self.output
    }

    /// Drops the current input after a failed step it may have caused, and holds `length` (m,
    /// a length the muscle stepped well with) with zero velocity until the next valid message.
    pub fn reject_after_fault(&mut self, now: f64, length: f64) {
        self.counters.fault_rejected += 1;
        let (lo, hi) = self.length_range();
        let l = if length.is_finite() {
            clamp_or_keep(length, lo, hi)
        } else {
            self.rest_length
        };
        self.length0 = l;
        self.length_rate0 = 0.0;
        self.angles0.clear();
        self.angles0.extend(self.coupling.reference_angles());
        self.rates0.iter_mut().for_each(|r| *r = 0.0);
        self.output = l;
        self.source = Source::Length;
        self.received_at = now;
        if now - self.last_warn >= self.config.warn_interval {
            log::warn!(
                "kinematic input dropped after a failed step: holding {l:.4} m until the next valid message"
            );
            self.last_warn = now;
        }
    }

    fn accept(&mut self, now: f64, source: Source) {
        self.counters.accepted += 1;
        self.source = source;
        self.received_at = now;
        if self.stale {
            log::info!("kinematic input fresh again");
        }
        self.stale = false;
    }

    /// Advances to `now` (s) and returns the muscle–tendon length to prescribe, or `None`
    /// when no kinematics were ever received (the muscle keeps its own rest length).
    pub fn tick(&mut self, now: f64) -> Option<f64> {
        if self.source == Source::None {
            return None;
        }
        let age = (now - self.received_at).max(0.0);
        let timed_out = self.config.timeout > 0.0 && age > self.config.timeout;
        if timed_out && !self.stale {
            self.stale = true;
            self.counters.stale_events += 1;
            log::warn!(
                "kinematic input stale ({age:.3} s without a valid message): holding the muscle–tendon length {:.4} m",
                self.length
            );
        }
        let t = age.min(self.config.max_extrapolation.max(0.0));
        for ((a, r), (a0, r0)) in self
            .angles
            .iter_mut()
            .zip(&mut self.rates)
            .zip(self.angles0.iter().zip(&self.rates0))
        {
            let lim = &self.config.limits;
            *a = clamp_or_keep(a0 + r0 * t, lim.min_angle.min(*a0), lim.max_angle.max(*a0));
            *r = if self.stale { 0.0 } else { *r0 };
        }
        let (lo, hi) = self.length_range();
        let l = match self.source {
            Source::Joints => self.coupling.length(&self.angles),
            _ => self.length0 + self.length_rate0 * t,
        };
        // extrapolation never leaves the plausible range (the last accepted value is inside it)
        self.length = if l.is_finite() {
            clamp_or_keep(l, lo.min(self.length0), hi.max(self.length0))
        } else {
            self.length0
        };
        self.length_rate = if self.stale { 0.0 } else { self.length_rate0 };
        Some(self.length)
    }
}

/// `x` clamped to `[lo, hi]`, or `x` itself when the bounds are unusable (NaN or crossed).
fn clamp_or_keep(x: f64, lo: f64, hi: f64) -> f64 {
    if lo <= hi {
        x.clamp(lo, hi)
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::JointConfig;

    fn input() -> KinematicInput {
        let j = |n: &str, r: f64| JointConfig {
            name: n.into(),
            moment_arm: vec![r],
            reference_angle: 0.0,
            valid_range: None,
        };
        KinematicInput::new(
            JointCoupling::new(vec![j("ankle", 0.05), j("knee", -0.02)], 0.3),
            KinematicConfig::default(),
        )
    }

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn rejects_and_keeps_previous() {
        let mut k = input();
        k.apply_joint_state(
            0.0,
            &names(&["knee", "hip", "ankle"]),
            &[0.1, 9.0, 0.2],
            &[],
        )
        .unwrap();
        let l = k.tick(0.0).unwrap();
        assert!((l - (0.3 - 0.05 * 0.2 + 0.02 * 0.1)).abs() < 1e-15);
        assert!(k
            .apply_joint_state(0.1, &names(&["ankle"]), &[0.3], &[])
            .is_err());
        assert!(k
            .apply_joint_state(0.1, &names(&["ankle", "knee"]), &[f64::NAN, 0.0], &[])
            .is_err());
        assert!(k
            .apply_joint_state(0.1, &names(&["ankle", "knee"]), &[0.0], &[])
            .is_err());
        assert!(k.apply_length(0.1, &[-1.0]).is_err());
        assert_eq!(k.tick(0.1).unwrap(), l);
        assert_eq!(k.angles(), &[0.2, 0.1]);
        let c = k.counters();
        assert_eq!(
            (c.missing_joint, c.invalid_value, c.wrong_length, c.accepted),
            (1, 2, 1, 1)
        );
    }

    #[test]
    fn implausible_values_are_rejected_as_out_of_range() {
        let mut k = input();
        let j = names(&["ankle", "knee"]);
        assert!(k.apply_joint_state(0.0, &j, &[-10.0, 0.0], &[]).is_err());
        assert!(k
            .apply_joint_state(0.0, &j, &[0.0, 0.0], &[-1000.0, 0.0])
            .is_err());
        assert!(k.apply_joint_state(0.0, &j, &[1e300, 0.0], &[]).is_err());
        assert!(k.apply_length(0.0, &[0.5]).is_err()); // 1.67× the 0.3 m rest length
        assert!(k.apply_length(0.0, &[1e6]).is_err()); // a length in mm
        assert!(k.apply_length(0.0, &[0.3, 10.0]).is_err()); // 10 m/s
        assert_eq!(k.counters().out_of_range, 6);
        assert_eq!(k.tick(0.0), None, "nothing accepted");
        // inside the ranges: accepted
        assert!(k
            .apply_joint_state(0.0, &j, &[1.0, -1.0], &[2.0, 0.0])
            .is_ok());
    }

    #[test]
    fn a_joints_own_validity_range_narrows_the_nodes() {
        let knee = JointConfig {
            name: "knee".into(),
            moment_arm: vec![0.02],
            reference_angle: 0.0,
            valid_range: Some([-0.5, 0.25]),
        };
        let mut k = KinematicInput::new(
            JointCoupling::new(vec![knee], 0.3),
            KinematicConfig::default(),
        );
        let j = names(&["knee"]);
        match k.apply_joint_state(0.0, &j, &[0.3], &[]) {
            Err(KinematicRejection::OutOfRange {
                min, max, value, ..
            }) => {
                assert_eq!((min, max, value), (-0.5, 0.25, 0.3));
            }
            other => panic!("0.3 rad is outside the knee's [-0.5, 0.25]: {other:?}"),
        }
        assert!(k.apply_joint_state(0.0, &j, &[-0.6], &[]).is_err());
        assert!(k.apply_joint_state(0.0, &j, &[0.2], &[]).is_ok());
        assert_eq!(k.counters().out_of_range, 2);
    }

    #[test]
    fn the_prescribed_length_slews_and_extrapolation_stays_in_range() {
        let mut k = input();
        k.set_config(KinematicConfig {
            max_extrapolation: 0.5,
            timeout: 0.0,
            ..KinematicConfig::default()
        });
        // 1 rad of ankle: 5 cm shorter; at 2.5 m/s the length gets there in 20 steps of 1 ms
        k.apply_joint_state(0.0, &names(&["ankle", "knee"]), &[1.0, 0.0], &[])
            .unwrap();
        let mut prev = 0.3;
        for i in 1..=20 {
            let l = k.tick_step(0.0, 1e-3).unwrap();
            assert!((prev - l - 2.5e-3).abs() < 1e-12, "step {i}: {prev} -> {l}");
            prev = l;
        }
        assert!((k.tick_step(0.0, 1e-3).unwrap() - 0.25).abs() < 1e-12);
        // a velocity extrapolated for the longest time never leaves [0.15, 0.45]
        k.apply_length(1.0, &[0.16, -2.0]).unwrap();
        let l = k.tick(1.5).unwrap();
        assert!((l - 0.15).abs() < 1e-12, "{l}");
        // dropped after a fault: a known-good length held
        k.reject_after_fault(2.0, 0.31);
        assert_eq!(k.prescribed_length(), 0.31);
        assert_eq!(k.tick_step(2.1, 1e-3), Some(0.31));
        assert_eq!(k.counters().fault_rejected, 1);
    }

    #[test]
    fn extrapolates_then_holds_when_stale() {
        let mut k = input();
        k.apply_joint_state(1.0, &names(&["ankle", "knee"]), &[0.0, 0.0], &[1.0, 0.0])
            .unwrap();
        let l5 = k.tick(1.005).unwrap();
        assert!((l5 - (0.3 - 0.05 * 0.005)).abs() < 1e-15);
        // capped at 20 ms
        let l100 = k.tick(1.1).unwrap();
        assert!((l100 - (0.3 - 0.05 * 0.02)).abs() < 1e-15);
        assert!(!k.is_stale());
        assert!(k.tick(1.6).is_some());
        assert!(k.is_stale());
        assert_eq!(k.velocities(), &[0.0, 0.0]);
        assert_eq!(k.length().1, 0.0);
        assert_eq!(k.counters().stale_events, 1);
        // fresh again
        k.apply_length(2.0, &[0.31, 0.0]).unwrap();
        assert_eq!(k.tick(2.0), Some(0.31));
        assert!(!k.is_stale());
        assert_eq!(k.angles(), &[0.0, 0.0]);
    }
}
