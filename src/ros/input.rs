//! Activation input: validation of commands, stale-input decay, bursts, counters (pure).
//!
//! Defined behaviour for every kind of bad input (each counted in
//! [`InputCounters`] and reported on `/diagnostics`, with a warning at most once
//! per [`InputConfig::warn_interval`] per kind):
//!
//! | input | behaviour |
//! |---|---|
//! | any NaN or ±inf value | whole message rejected, previous command stays |
//! | value outside [0, 1] | clamped to [0, 1], message accepted |
//! | wrong number of values (not 1 and not the group count; names and values of different length) | whole message rejected |
//! | unknown group name | whole message rejected |
//! | no accepted command for [`InputConfig::timeout`] | excitation decays exponentially to 0 with time constant [`InputConfig::decay_time`] until a new command arrives |
//! | several commands within one simulation step (burst) | all are validated, the last valid one wins; the extra ones are counted as coalesced |
//! | undecodable bytes (fuzzing/raw path, [`decode_activation_cdr`]) | rejected with an error |
//!
//! # Examples
//!
//! ```
//! use myolattice::ros::input::{ActivationInput, InputConfig};
//! let mut input = ActivationInput::new(vec!["anterior".into(), "posterior".into()], InputConfig::default());
//! input.apply_values(0.0, &[], &[0.2, 1.5]).unwrap();        // 1.5 is clamped
//! assert_eq!(input.update(0.001), &[0.2, 1.0]);
//! assert_eq!(input.counters().out_of_range, 1);
//! assert!(input.apply_values(0.002, &[], &[f64::NAN]).is_err());
//! assert_eq!(input.counters().non_finite, 1);
//! ```

use crate::interfaces::myolattice::ActivationCommand;

/// Tunables of the input handling.
///
/// # Examples
/// ```
/// use myolattice::ros::input::{ActivationInput, InputConfig};
/// let config = InputConfig { timeout: 0.1, decay_time: 0.02, ..InputConfig::default() };
/// let mut input = ActivationInput::new(vec!["all".into()], config);
/// input.apply_values(0.0, &[], &[0.8]).unwrap();
/// assert_eq!(input.tick(0.1, 1e-3), [0.8]); // not yet stale at the timeout itself
/// // stale after 0.1 s: decays with exp(-dt / decay_time) per step
/// let out = input.tick(0.101, 1e-3)[0];
/// assert!(input.is_stale());
/// assert!((out - 0.8 * (-1e-3_f64 / 0.02).exp()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputConfig {
    /// Time without an accepted command after which input is stale (s). 0 or less: never stale.
    pub timeout: f64,
    /// Time constant of the exponential decay to 0 once stale (s). 0: drop to 0 at once.
    pub decay_time: f64,
    /// Minimum time between two warnings of one kind (s).
    pub warn_interval: f64,
}

impl Default for InputConfig {
    fn default() -> Self {
        Self {
            timeout: 0.5,
            decay_time: 0.05,
            warn_interval: 1.0,
        }
    }
}

/// Counters of received and rejected input (monotonic since start).
///
/// # Examples
/// ```
/// use myolattice::ros::input::{ActivationInput, InputConfig, InputCounters};
/// let mut input = ActivationInput::new(vec!["a".into(), "b".into()], InputConfig::default());
/// let _ = input.apply_values(0.0, &[], &[0.1, 0.2]);        // accepted
/// let _ = input.apply_values(0.0, &[], &[0.1, 0.2, 0.3]);   // wrong length
/// let _ = input.apply_values(0.0, &["c".into()], &[0.5]);   // unknown group
/// let _ = input.apply_values(0.0, &[], &[0.4]);             // accepted, last of the step
/// input.update(1e-3);
/// let c: InputCounters = *input.counters();
/// assert_eq!((c.received, c.accepted, c.wrong_length, c.unknown_group), (4, 2, 1, 1));
/// // every received command is accepted or rejected for one reason
/// assert_eq!(c.received, c.accepted + c.non_finite + c.wrong_length + c.unknown_group);
/// // four commands in one step: three superseded
/// assert_eq!(c.coalesced, 3);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InputCounters {
    /// Commands received (both message types).
    pub received: u64,
    /// Commands accepted (possibly clamped).
    pub accepted: u64,
    /// Commands rejected for NaN/inf.
    pub non_finite: u64,
    /// Commands with at least one value clamped into [0, 1].
    pub out_of_range: u64,
    /// Commands rejected for a wrong number of values.
    pub wrong_length: u64,
    /// Commands rejected for an unknown group name.
    pub unknown_group: u64,
    /// Transitions into the stale state.
    pub stale_events: u64,
    /// Commands superseded within the same simulation step (bursts).
    pub coalesced: u64,
    /// Undecodable payloads (raw path).
    pub undecodable: u64,
}

/// Why a command was rejected.
///
/// # Examples
/// ```
/// use myolattice::ros::input::{ActivationInput, InputConfig, InputRejection};
/// let mut input = ActivationInput::new(vec!["lateral".into(), "medial".into()], InputConfig::default());
/// let e = input.apply_values(0.0, &["deep".into()], &[0.5]).unwrap_err();
/// assert_eq!(e, InputRejection::UnknownGroup { name: "deep".into(), known: "lateral, medial".into() });
/// assert_eq!(e.to_string(), "unknown group 'deep' (groups: lateral, medial)");
/// let e = input.apply_values(0.0, &[], &[0.1, f64::INFINITY]).unwrap_err();
/// assert!(matches!(e, InputRejection::NonFinite { index: 1, .. }));
/// // the rejected commands changed nothing
/// assert_eq!(input.target(), [0.0, 0.0]);
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputRejection {
    /// A value was NaN or infinite.
    #[error("value {index} is not finite ({value})")]
    NonFinite {
        /// Index of the first bad value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Wrong number of values.
    #[error("{got} values for {expected} groups (send 1 value or one per group)")]
    WrongLength {
        /// Values received.
        got: usize,
        /// Groups of the muscle.
        expected: usize,
    },
    /// Names and values differ in length.
    #[error("{names} group names but {values} values")]
    NamesMismatch {
        /// Names received.
        names: usize,
        /// Values received.
        values: usize,
    },
    /// A name that is not a group of the muscle.
    #[error("unknown group '{name}' (groups: {known})")]
    UnknownGroup {
        /// The name.
        name: String,
        /// The known groups, comma-separated.
        known: String,
    },
    /// The bytes are not a valid CDR ActivationCommand.
    #[error("undecodable ActivationCommand: {0}")]
    Undecodable(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum WarnKind {
    NonFinite = 0,
    OutOfRange,
    WrongLength,
    UnknownGroup,
    Stale,
    Burst,
    Undecodable,
}

/// Rate limiter for warnings: at most one per kind per interval, with a count of the suppressed.
///
/// # Examples
/// ```
/// use myolattice::ros::input::{ActivationInput, InputConfig};
/// use std::sync::Mutex;
/// // collect the warnings the input logs
/// static WARNINGS: Mutex<Vec<String>> = Mutex::new(Vec::new());
/// struct Capture;
/// impl log::Log for Capture {
///     fn enabled(&self, m: &log::Metadata) -> bool { m.level() <= log::Level::Warn }
///     fn log(&self, r: &log::Record) {
///         if self.enabled(r.metadata()) {
///             WARNINGS.lock().unwrap().push(r.args().to_string());
///         }
///     }
///     fn flush(&self) {}
/// }
/// log::set_logger(&Capture).unwrap();
/// log::set_max_level(log::LevelFilter::Warn);
/// let config = InputConfig { warn_interval: 1.0, ..InputConfig::default() };
/// let mut input = ActivationInput::new(vec!["all".into()], config);
/// for k in 0..5 {
///     let _ = input.apply_values(k as f64 * 0.1, &[], &[f64::NAN]); // 0 to 0.4 s
/// }
/// assert_eq!(input.counters().non_finite, 5); // every one counted,
/// assert_eq!(WARNINGS.lock().unwrap().len(), 1); // one warned
/// let _ = input.apply_values(1.0, &[], &[f64::NAN]); // an interval later
/// let w = WARNINGS.lock().unwrap();
/// assert_eq!(w.len(), 2);
/// assert!(w[1].contains("(4 similar warnings suppressed)"));
/// ```
#[derive(Debug, Clone)]
pub struct WarnLimiter {
    interval: f64,
    last: [f64; 7],
    suppressed: [u64; 7],
}

impl WarnLimiter {
    fn new(interval: f64) -> Self {
        Self {
            interval,
            last: [f64::NEG_INFINITY; 7],
            suppressed: [0; 7],
        }
    }

    fn warn(&mut self, now: f64, kind: WarnKind, msg: impl FnOnce() -> String) {
        let k = kind as usize;
        if now - self.last[k] >= self.interval {
            let extra = std::mem::take(&mut self.suppressed[k]);
            if extra > 0 {
                log::warn!("{} ({extra} similar warnings suppressed)", msg());
            } else {
                log::warn!("{}", msg());
            }
            self.last[k] = now;
        } else {
            self.suppressed[k] += 1;
        }
    }
}

/// The activation input state of one muscle.
///
/// # Examples
/// ```
/// use myolattice::interfaces::myolattice::ActivationCommand;
/// use myolattice::ros::input::{ActivationInput, InputConfig};
/// let mut input = ActivationInput::new(vec!["a".into(), "b".into()], InputConfig::default());
/// // one value sets every group; named values set only their group
/// input.apply_command(0.0, &ActivationCommand::uniform(0.3)).unwrap();
/// assert_eq!(input.update(1e-3), [0.3, 0.3]);
/// let named = ActivationCommand { group_names: vec!["b".into()], excitation: vec![0.7], ..Default::default() };
/// input.apply_command(0.01, &named).unwrap();
/// assert_eq!(input.update(1e-3), [0.3, 0.7]);
/// assert_eq!(input.age(0.05), Some(0.05 - 0.01));
/// input.clear();
/// assert_eq!(input.update(1e-3), [0.0, 0.0]);
/// assert_eq!(input.age(0.05), None);
/// ```
#[derive(Debug, Clone)]
pub struct ActivationInput {
    config: InputConfig,
    groups: Vec<String>,
    target: Vec<f64>,
    output: Vec<f64>,
    last_accept: Option<f64>,
    stale: bool,
    in_step: u64,
    counters: InputCounters,
    limiter: WarnLimiter,
    now: f64,
}

impl ActivationInput {
    /// Input for a muscle with these excitation groups (all excitations start at 0).
    pub fn new(groups: Vec<String>, config: InputConfig) -> Self {
        let n = groups.len().max(1);
        Self {
            config,
            groups,
            target: vec![0.0; n],
            output: vec![0.0; n],
            last_accept: None,
            stale: false,
            in_step: 0,
            counters: InputCounters::default(),
            limiter: WarnLimiter::new(config.warn_interval),
            now: 0.0,
        }
    }

    /// Changes the tunables (e.g. after a parameter update).
    pub fn set_config(&mut self, config: InputConfig) {
        self.config = config;
        self.limiter.interval = config.warn_interval;
    }

    /// Current tunables.
    pub fn config(&self) -> InputConfig {
        self.config
    }

    /// The group names.
    pub fn groups(&self) -> &[String] {
        &self.groups
    }

    /// Counters so far.
    pub fn counters(&self) -> &InputCounters {
        &self.counters
    }

    /// Whether input is currently stale (decaying).
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// Seconds since the last accepted command, if any.
    pub fn age(&self, now: f64) -> Option<f64> {
        self.last_accept.map(|t| now - t)
    }

    /// The commanded excitation per group (before stale decay).
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Sets every group's command to `e` (clamped) without counting it as input
    /// (reset, built-in demo pattern). Does not refresh the stale timer.
    pub fn set_all(&mut self, e: f64) {
        let e = if e.is_finite() {
            e.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.target.iter_mut().for_each(|x| *x = e);
        self.output.iter_mut().for_each(|x| *x = e);
    }

    /// Forgets the last command (reset): excitation 0, not stale, timer cleared.
    pub fn clear(&mut self) {
        self.set_all(0.0);
        self.last_accept = None;
        self.stale = false;
    }

    /// Applies a command given as group names (may be empty) and values, at node time `now` (s).
    pub fn apply_values(
        &mut self,
        now: f64,
        names: &[String],
        values: &[f64],
    ) -> Result<(), InputRejection> {
        self.now = now;
        self.counters.received += 1;
        self.in_step += 1;
        let r = self.validate_and_apply(names, values);
        match &r {
            Ok(clamped) => {
                self.counters.accepted += 1;
                if *clamped {
                    self.counters.out_of_range += 1;
                    self.limiter.warn(now, WarnKind::OutOfRange, || {
                        "activation command: values outside [0, 1] clamped".to_string()
                    });
                }
                self.last_accept = Some(now);
                if self.stale {
                    self.stale = false;
                    log::info!("activation input resumed");
                }
            }
            Err(e) => {
                let kind = match e {
                    InputRejection::NonFinite { .. } => {
                        self.counters.non_finite += 1;
                        WarnKind::NonFinite
                    }
                    InputRejection::WrongLength { .. } | InputRejection::NamesMismatch { .. } => {
                        self.counters.wrong_length += 1;
                        WarnKind::WrongLength
                    }
                    InputRejection::UnknownGroup { .. } => {
                        self.counters.unknown_group += 1;
                        WarnKind::UnknownGroup
                    }
                    InputRejection::Undecodable(_) => {
                        self.counters.undecodable += 1;
                        WarnKind::Undecodable
                    }
                };
                self.limiter
                    .warn(now, kind, || format!("activation command rejected: {e}"));
            }
        }
        r.map(|_| ())
    }

    /// Applies an [`ActivationCommand`].
    pub fn apply_command(
        &mut self,
        now: f64,
        cmd: &ActivationCommand,
    ) -> Result<(), InputRejection> {
        self.apply_values(now, &cmd.group_names, &cmd.excitation)
    }

    /// Applies a `std_msgs/Float64MultiArray` payload (values after `data_offset`).
    ///
    /// # Examples
    /// ```
    /// use myolattice::ros::input::{ActivationInput, InputConfig};
    /// let mut input = ActivationInput::new(vec!["a".into(), "b".into()], InputConfig::default());
    /// // `ros2 topic pub` with one padding value in front
    /// input.apply_array(0.0, &[7.0, 0.1, 0.2], 1).unwrap();
    /// assert_eq!(input.target(), [0.1, 0.2]);
    /// ```
    pub fn apply_array(
        &mut self,
        now: f64,
        data: &[f64],
        data_offset: u32,
    ) -> Result<(), InputRejection> {
        let off = (data_offset as usize).min(data.len());
        self.apply_values(now, &[], &data[off..])
    }

    /// Counts a payload the middleware could not deserialize (rate-limited warning).
    pub fn note_undecodable(&mut self, now: f64, what: &str) {
        self.now = now;
        self.counters.received += 1;
        self.counters.undecodable += 1;
        self.limiter.warn(now, WarnKind::Undecodable, || {
            format!(
                "undecodable activation message: {}",
                super::settings::truncate_for_log(what)
            )
        });
    }

    /// Decodes raw CDR bytes (with or without the 4-byte encapsulation header) and applies them.
    ///
    /// # Examples
    /// ```
    /// use myolattice::ros::input::{ActivationInput, InputConfig, InputRejection};
    /// let mut input = ActivationInput::new(vec!["all".into()], InputConfig::default());
    /// let e = input.apply_cdr(0.0, &[0, 1, 0, 0, 0xff]).unwrap_err();
    /// assert!(matches!(e, InputRejection::Undecodable(_)));
    /// // counted as received and undecodable; the command stays
    /// assert_eq!((input.counters().received, input.counters().undecodable), (1, 1));
    /// assert_eq!(input.target(), [0.0]);
    /// ```
    pub fn apply_cdr(&mut self, now: f64, bytes: &[u8]) -> Result<(), InputRejection> {
        match decode_activation_cdr(bytes) {
            Ok(cmd) => self.apply_command(now, &cmd),
            Err(e) => {
                self.now = now;
                self.counters.received += 1;
                self.counters.undecodable += 1;
                self.limiter
                    .warn(now, WarnKind::Undecodable, || format!("{e}"));
                Err(e)
            }
        }
    }

    fn validate_and_apply(
        &mut self,
        names: &[String],
        values: &[f64],
    ) -> Result<bool, InputRejection> {
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(InputRejection::NonFinite { index, value });
        }
        let n = self.target.len();
        let mut clamped = false;
        let mut clamp = |v: f64| {
            let c = v.clamp(0.0, 1.0);
            clamped |= c != v;
            c
        };
        if names.is_empty() {
            if values.len() == 1 {
                let v = clamp(values[0]);
                self.target.iter_mut().for_each(|x| *x = v);
            } else if values.len() == n {
                for (t, &v) in self.target.iter_mut().zip(values) {
                    *t = clamp(v);
                }
            } else {
                return Err(InputRejection::WrongLength {
                    got: values.len(),
                    expected: n,
                });
            }
        } else {
            if names.len() != values.len() {
                return Err(InputRejection::NamesMismatch {
                    names: names.len(),
                    values: values.len(),
                });
            }
            // Validate every name before changing anything.
            for name in names {
                if !self.groups.iter().any(|g| g == name) {
                    return Err(InputRejection::UnknownGroup {
                        name: super::settings::truncate_for_log(name),
                        known: self.groups.join(", "),
                    });
                }
            }
            for (name, &v) in names.iter().zip(values) {
                if let Some(i) = self.groups.iter().position(|g| g == name) {
                    self.target[i] = clamp(v);
                }
            }
        }
        Ok(clamped)
    }

    /// Advances the input by one simulation step of `dt` seconds ending at the
    /// last `now` seen (or `now` passed to [`ActivationInput::tick`]) and returns
    /// the effective excitation per group.
    pub fn update(&mut self, dt: f64) -> &[f64] {
        let now = self.now;
        self.tick(now, dt)
    }

    /// Like [`ActivationInput::update`] with an explicit node time `now` (s).
    pub fn tick(&mut self, now: f64, dt: f64) -> &[f64] {
        self.now = now;
        if self.in_step > 1 {
            self.counters.coalesced += self.in_step - 1;
            let extra = self.in_step - 1;
            self.limiter.warn(now, WarnKind::Burst, || {
                format!(
                    "activation burst: {} commands within one step, the last one wins",
                    extra + 1
                )
            });
        }
        self.in_step = 0;
        let timed_out = self.config.timeout > 0.0
            && self
                .last_accept
                .is_some_and(|t| now - t > self.config.timeout);
        if timed_out && !self.stale {
            self.stale = true;
            self.counters.stale_events += 1;
            let timeout = self.config.timeout;
            self.limiter.warn(now, WarnKind::Stale, || {
                format!("no activation command for {timeout} s: excitation decays to 0")
            });
        }
        if self.stale {
            let f = if self.config.decay_time > 0.0 {
                (-dt / self.config.decay_time).exp()
            } else {
                0.0
            };
            // A negative or NaN step (or inf/inf) must neither grow the output past 1 nor
            // make it NaN: it decays nothing.
            let f = if f.is_nan() { 1.0 } else { f.min(1.0) };
            for x in self.output.iter_mut() {
                *x *= f;
                if *x < 1e-12 {
                    *x = 0.0;
                }
            }
        } else {
            self.output.copy_from_slice(&self.target);
        }
        &self.output
    }

    /// The effective excitation per group after the last update.
    pub fn output(&self) -> &[f64] {
        &self.output
    }
}

/// Decodes an `ActivationCommand` from CDR bytes. A leading encapsulation header
/// (`00 01 00 00` little endian or `00 00 00 00` big endian) is honoured; without
/// one the bytes are taken as little-endian CDR.
///
/// # Examples
/// ```
/// use myolattice::interfaces::myolattice::ActivationCommand;
/// use myolattice::ros::input::{decode_activation_cdr, InputRejection};
/// let mut cmd = ActivationCommand { group_names: vec!["a".into()], excitation: vec![0.25], ..Default::default() };
/// // (a bare body must not itself start with 00 00 or 00 01: stamp.sec 5 starts it with 05 00)
/// cmd.header.stamp.sec = 5;
/// let body = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&cmd).unwrap();
/// // with the little-endian encapsulation header, or bare
/// let framed = [&[0u8, 1, 0, 0][..], &body[..]].concat();
/// assert_eq!(decode_activation_cdr(&framed).unwrap(), cmd);
/// assert_eq!(decode_activation_cdr(&body).unwrap(), cmd);
/// // big endian, as a big-endian peer sends it
/// let be_body = cdr_encoding::to_vec::<_, byteorder::BigEndian>(&cmd).unwrap();
/// let be = [&[0u8, 0, 0, 0][..], &be_body[..]].concat();
/// assert_eq!(decode_activation_cdr(&be).unwrap(), cmd);
/// // cut short: an error, not a guess
/// assert!(matches!(decode_activation_cdr(&framed[..framed.len() - 3]), Err(InputRejection::Undecodable(_))));
/// ```
pub fn decode_activation_cdr(bytes: &[u8]) -> Result<ActivationCommand, InputRejection> {
    let undecodable = |e: String| InputRejection::Undecodable(e);
    let (body, big) = match bytes {
        [0x00, 0x01, _, _, rest @ ..] => (rest, false),
        [0x00, 0x00, _, _, rest @ ..] => (rest, true),
        _ => (bytes, false),
    };
    let r = if big {
        cdr_encoding::from_bytes::<ActivationCommand, byteorder::BigEndian>(body)
    } else {
        cdr_encoding::from_bytes::<ActivationCommand, byteorder::LittleEndian>(body)
    };
    r.map(|(c, _)| c).map_err(|e| undecodable(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> ActivationInput {
        ActivationInput::new(
            vec!["a".into(), "b".into(), "c".into()],
            InputConfig::default(),
        )
    }

    #[test]
    fn accepts_uniform_per_group_and_named() {
        let mut i = input();
        i.apply_values(0.0, &[], &[0.5]).unwrap();
        assert_eq!(i.tick(0.0, 1e-3), &[0.5, 0.5, 0.5]);
        i.apply_values(0.001, &[], &[0.1, 0.2, 0.3]).unwrap();
        assert_eq!(i.tick(0.001, 1e-3), &[0.1, 0.2, 0.3]);
        i.apply_values(0.002, &["c".into(), "a".into()], &[0.9, 0.0])
            .unwrap();
        assert_eq!(i.tick(0.002, 1e-3), &[0.0, 0.2, 0.9]);
        assert_eq!(i.counters().accepted, 3);
    }

    #[test]
    fn rejects_bad_messages_and_keeps_previous() {
        let mut i = input();
        i.apply_values(0.0, &[], &[0.4]).unwrap();
        assert!(matches!(
            i.apply_values(0.0, &[], &[0.1, f64::INFINITY, 0.2]),
            Err(InputRejection::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            i.apply_values(0.0, &[], &[0.1, 0.2]),
            Err(InputRejection::WrongLength {
                got: 2,
                expected: 3
            })
        ));
        assert!(matches!(
            i.apply_values(0.0, &[], &[]),
            Err(InputRejection::WrongLength { got: 0, .. })
        ));
        assert!(matches!(
            i.apply_values(0.0, &["a".into()], &[0.1, 0.2]),
            Err(InputRejection::NamesMismatch { .. })
        ));
        assert!(matches!(
            i.apply_values(0.0, &["a".into(), "zz".into()], &[0.1, 0.2]),
            Err(InputRejection::UnknownGroup { .. })
        ));
        assert_eq!(
            i.tick(0.0, 1e-3),
            &[0.4, 0.4, 0.4],
            "rejected messages change nothing"
        );
        let c = i.counters();
        assert_eq!(
            (
                c.received,
                c.accepted,
                c.non_finite,
                c.wrong_length,
                c.unknown_group
            ),
            (6, 1, 1, 3, 1)
        );
        assert_eq!(c.coalesced, 5, "six commands in one step");
    }

    #[test]
    fn clamps_out_of_range() {
        let mut i = input();
        i.apply_values(0.0, &[], &[-0.5, 0.5, 7.0]).unwrap();
        assert_eq!(i.tick(0.0, 1e-3), &[0.0, 0.5, 1.0]);
        assert_eq!(i.counters().out_of_range, 1);
    }

    #[test]
    fn stale_input_decays_to_zero_and_recovers() {
        let cfg = InputConfig {
            timeout: 0.1,
            decay_time: 0.02,
            warn_interval: 1.0,
        };
        let mut i = ActivationInput::new(vec!["g".into()], cfg);
        i.apply_values(0.0, &[], &[1.0]).unwrap();
        let dt = 1e-3;
        let time = |k: i32| k as f64 * dt;
        for k in 1..=99 {
            assert_eq!(i.tick(time(k), dt)[0], 1.0);
        }
        // Past the timeout (0.1 s): exponential decay with tau = 20 ms.
        i.tick(time(101), dt);
        assert!(i.is_stale());
        for k in 102..=120 {
            i.tick(time(k), dt);
        }
        let e = i.output()[0];
        assert!((e - (-20.0f64 * dt / 0.02).exp()).abs() < 1e-9, "{e}");
        for k in 121..2000 {
            i.tick(time(k), dt);
        }
        let t = time(2000);
        assert_eq!(i.output()[0], 0.0);
        assert_eq!(i.counters().stale_events, 1);
        i.apply_values(t, &[], &[0.3]).unwrap();
        assert_eq!(i.tick(t, dt), &[0.3]);
        assert!(!i.is_stale());
        // Never stale before the first command.
        let mut j = ActivationInput::new(vec!["g".into()], cfg);
        j.tick(100.0, dt);
        assert!(!j.is_stale());
    }

    #[test]
    fn stale_decay_with_a_bad_step_stays_in_range() {
        // Found by fuzzing (fuzz/regressions/activation_command/negative_dt): a negative dt
        // while stale made exp(-dt/τ) > 1 and the output grew to 4.5e213.
        let cfg = InputConfig {
            timeout: 0.1,
            decay_time: 0.05,
            warn_interval: 1.0,
        };
        let mut i = ActivationInput::new(vec!["g".into()], cfg);
        i.apply_values(0.0, &[], &[0.8]).unwrap();
        assert_eq!(i.tick(0.0, 1e-3), &[0.8]);
        i.tick(1.0, 1e-3);
        assert!(i.is_stale());
        let before = i.output()[0];
        assert!(before > 0.7 && before < 0.8, "{before}");
        for dt in [-1.0, -1e300, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(i.tick(1.0, dt), &[before], "dt = {dt}");
        }
        assert_eq!(i.tick(1.0, f64::INFINITY), &[0.0]);
        let mut j = ActivationInput::new(
            vec!["g".into()],
            InputConfig {
                decay_time: f64::INFINITY,
                ..cfg
            },
        );
        j.apply_values(0.0, &[], &[0.8]).unwrap();
        j.tick(0.0, 1e-3);
        assert_eq!(
            j.tick(1.0, f64::INFINITY),
            &[0.8],
            "inf / inf decays nothing"
        );
    }

    #[test]
    fn float_array_offset_and_cdr() {
        let mut i = input();
        i.apply_array(0.0, &[9.0, 0.25], 1).unwrap();
        assert_eq!(i.tick(0.0, 1e-3), &[0.25, 0.25, 0.25]);
        let cmd = ActivationCommand {
            group_names: vec!["b".into()],
            excitation: vec![0.75],
            ..Default::default()
        };
        let mut bytes = crate::interfaces::cdr_payload_header().to_vec();
        bytes.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&cmd).unwrap());
        i.apply_cdr(0.001, &bytes).unwrap();
        assert_eq!(i.tick(0.001, 1e-3), &[0.25, 0.75, 0.25]);
        assert!(i.apply_cdr(0.002, &[0, 1, 0, 0, 1, 2]).is_err());
        assert!(i
            .apply_cdr(0.002, &[0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f])
            .is_err());
        assert_eq!(i.counters().undecodable, 2);
    }

    #[test]
    fn cdr_matches_rclpy_bytes() {
        // rclpy.serialization.serialize_message(ActivationCommand(group_names=['a'],
        // excitation=[0.5], header.frame_id='x')) with the generated myolattice type.
        let hex = "000100000000000000000000020000007800647301000000020000006100696f01000000000000000000e03f";
        let bytes: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
            .collect();
        let cmd = decode_activation_cdr(&bytes).unwrap();
        assert_eq!(cmd.header.frame_id, "x");
        assert_eq!(cmd.group_names, vec!["a".to_string()]);
        assert_eq!(cmd.excitation, vec![0.5]);
        // And our encoder writes the same body (padding bytes aside, which rclpy leaves unspecified).
        let ours = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&cmd).unwrap();
        assert_eq!(ours.len(), bytes.len() - 4);
        let differing = ours
            .iter()
            .zip(&bytes[4..])
            .enumerate()
            .filter(|(k, (a, b))| a != b && !(14..16).contains(k) && !(26..28).contains(k))
            .count();
        assert_eq!(differing, 0, "ours {:02x?}", ours);
    }
}
