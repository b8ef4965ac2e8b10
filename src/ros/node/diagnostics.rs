//! Diagnostics: the node's counters, the `/diagnostics` status of each muscle and the status
//! line logged every second.

use super::faults::FaultCounters;
use super::{Channel, Loop, Slot};
use crate::interfaces::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use ros2_client::Publisher;

/// Messages written per topic.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{MuscleStats, Published};
/// // the status line reports what was published since the last one
/// let last = MuscleStats::default();
/// let mut now = last;
/// now.published.muscle_state += 1000;
/// now.published.fibre_states += 100;
/// let since = |f: fn(&Published) -> u64| f(&now.published) - f(&last.published);
/// assert_eq!((since(|p| p.muscle_state), since(|p| p.fibre_states), since(|p| p.markers)), (1000, 100, 0));
/// assert_eq!(Published::default(), last.published);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Published {
    /// `muscle_state`.
    pub muscle_state: u64,
    /// `tendon_force`.
    pub tendon_force: u64,
    /// `fibre_states`.
    pub fibre_states: u64,
    /// `control_lattice`.
    pub control_lattice: u64,
    /// `markers`.
    pub markers: u64,
    /// `/diagnostics` (counted on the first muscle).
    pub diagnostics: u64,
    /// `joint_torques`.
    pub joint_torques: u64,
}

/// Per-muscle counters, reported on /diagnostics and in the status line.
///
/// # Examples
/// ```
/// use myolattice::interfaces::builtin_interfaces::Time;
/// use myolattice::ros::node::{FaultPolicy, MuscleCore};
/// use myolattice::ros::settings::Settings;
/// use myolattice::ros::{load_backend, BackendSpec, BackendStepError};
/// let mut b = load_backend(&BackendSpec { synthetic: true, ..Default::default() }).unwrap();
/// let s = Settings::default();
/// let mut core = MuscleCore::new("soleus".into(), b.as_ref(), &s);
/// let policy = FaultPolicy::new(s.max_consecutive_faults, b.dt());
/// // one good step, then one the backend reports as failed
/// core.prepare(b.as_mut(), &s, 0.001, 0.001);
/// let r = b.step();
/// core.finish(b.as_mut(), r, 1, Time::default(), &s, &policy, 0.001);
/// let failed = Err(BackendStepError::GroupCount { expected: 2, got: 0, names: String::new() });
/// core.finish(b.as_mut(), failed, 2, Time::default(), &s, &policy, 0.002);
/// // counted as a step error and a reset; nothing else went wrong
/// assert_eq!((core.stats.step_errors, core.stats.faults.resets), (1, 1));
/// assert_eq!((core.stats.non_finite_states, core.stats.publish_errors), (0, 0));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MuscleStats {
    /// Failed steps (and refused excitations).
    pub step_errors: u64,
    /// Steps whose state was not finite.
    pub non_finite_states: u64,
    /// Failed DDS writes.
    pub publish_errors: u64,
    /// Messages written per topic.
    pub published: Published,
    /// Undecodable input samples.
    pub read_errors: u64,
    /// Failed shared-memory writes.
    pub shm_errors: u64,
    /// The fault policy's counters.
    pub faults: FaultCounters,
}

/// Node-wide counters.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct LoopStats {
    pub(super) steps: u64,
    pub(super) skipped_steps: u64,
    pub(super) overrun_events: u64,
    pub(super) read_errors: u64,
    pub(super) resets: u64,
    pub(super) shm_joint_errors: u64,
    // Per status period.
    pub(super) max_lag: f64,
    pub(super) sum_lag: f64,
    pub(super) n_lag: u64,
}

impl LoopStats {
    /// Records the lag (s) of the steps behind the wall clock.
    pub(super) fn lag(&mut self, lag: f64) {
        self.max_lag = self.max_lag.max(lag);
        self.sum_lag += lag;
        self.n_lag += 1;
    }
}

impl Loop {
    fn muscle_status(&self, c: &Channel, s: &Slot, shm_joint_input: bool) -> DiagnosticStatus {
        let st = self.stats;
        let recent_skips = st.skipped_steps > self.last_stats.skipped_steps;
        let muscle = s.backend.as_ref();
        let core = &c.core;
        let ic = core.input.counters();
        let kc = core.kin.counters();
        let ms = &core.stats;
        let last = &core.last_stats;
        let rejected = ic.non_finite + ic.wrong_length + ic.unknown_group + ic.undecodable;
        let kin_rejected = kc.missing_joint + kc.invalid_value + kc.wrong_length + kc.out_of_range;
        let faults = ms.step_errors + ms.non_finite_states;
        let (level, message) = if let Some(f) = &self.fatal {
            (DiagnosticStatus::ERROR, format!("stopped: {f}"))
        } else if let Some(other) = &self.name_collision {
            (
                DiagnosticStatus::WARN,
                format!(
                    "name collision: another node named {} is on the graph ({other})",
                    self.id.fully_qualified()
                ),
            )
        } else if faults > last.step_errors + last.non_finite_states {
            (
                DiagnosticStatus::ERROR,
                "numerical fault: muscle was reset to rest".to_string(),
            )
        } else if core.input.is_stale() {
            (
                DiagnosticStatus::WARN,
                "activation input stale: excitation decaying to 0".to_string(),
            )
        } else if core.kin.is_stale() {
            (
                DiagnosticStatus::WARN,
                "kinematics stale: holding the last muscle–tendon length".to_string(),
            )
        } else if recent_skips {
            (
                DiagnosticStatus::WARN,
                "simulation fell behind real time".to_string(),
            )
        } else {
            (DiagnosticStatus::OK, "running".to_string())
        };
        let state = muscle.state();
        let mean_lag = if st.n_lag > 0 {
            st.sum_lag / st.n_lag as f64
        } else {
            0.0
        };
        let p = &ms.published;
        let mut values = vec![
            KeyValue::new("steps", st.steps),
            KeyValue::new("sim_time_s", format!("{:.6}", state.time)),
            KeyValue::new("dt_s", self.dt),
            KeyValue::new(
                "tendon_force_N",
                format!("{:.3}", crate::interfaces::tendon_force(state)),
            ),
            KeyValue::new("tension_N", format!("{:.3}", muscle.tension())),
            KeyValue::new(
                "muscle_tendon_length_m",
                format!("{:.6}", state.muscle_tendon_length),
            ),
            KeyValue::new("volume_error", format!("{:.3e}", state.volume_error)),
            KeyValue::new("commands_received", ic.received),
            KeyValue::new("commands_accepted", ic.accepted),
            KeyValue::new("rejected_non_finite", ic.non_finite),
            KeyValue::new("clamped_out_of_range", ic.out_of_range),
            KeyValue::new("rejected_wrong_length", ic.wrong_length),
            KeyValue::new("rejected_unknown_group", ic.unknown_group),
            KeyValue::new("rejected_undecodable", ic.undecodable),
            KeyValue::new("rejected_total", rejected),
            KeyValue::new("stale_events", ic.stale_events),
            KeyValue::new("input_stale", core.input.is_stale()),
            KeyValue::new("burst_coalesced", ic.coalesced),
            KeyValue::new("kinematics_received", kc.received),
            KeyValue::new("kinematics_accepted", kc.accepted),
            KeyValue::new("kinematics_rejected", kin_rejected),
            KeyValue::new("kinematics_out_of_range", kc.out_of_range),
            KeyValue::new("kinematics_dropped_after_fault", kc.fault_rejected),
            KeyValue::new("input_faults", ms.faults.input_faults),
            KeyValue::new("kinematics_stale", core.kin.is_stale()),
            KeyValue::new("kinematics_stale_events", kc.stale_events),
            KeyValue::new("skipped_steps", st.skipped_steps),
            KeyValue::new("overrun_events", st.overrun_events),
            KeyValue::new("max_lag_ms", format!("{:.3}", st.max_lag * 1e3)),
            KeyValue::new("mean_lag_ms", format!("{:.3}", mean_lag * 1e3)),
            KeyValue::new("step_errors", ms.step_errors),
            KeyValue::new("non_finite_states", ms.non_finite_states),
            KeyValue::new("consecutive_faults", ms.faults.consecutive),
            KeyValue::new("publish_errors", ms.publish_errors),
            KeyValue::new("read_errors", ms.read_errors + st.read_errors),
            KeyValue::new("resets", st.resets + ms.faults.resets),
            KeyValue::new("service_resets", st.resets),
            KeyValue::new("fault_resets", ms.faults.resets),
            KeyValue::new("published_muscle_state", p.muscle_state),
            KeyValue::new("published_tendon_force", p.tendon_force),
            KeyValue::new("published_fibre_states", p.fibre_states),
            KeyValue::new("published_control_lattice", p.control_lattice),
            KeyValue::new("published_markers", p.markers),
            KeyValue::new("published_joint_torques", p.joint_torques),
            KeyValue::new("shm_enabled", c.shm.is_some()),
            KeyValue::new("shm_errors", ms.shm_errors),
            KeyValue::new("shm_joint_input", shm_joint_input),
            KeyValue::new("demo", self.settings.demo),
            KeyValue::new("use_sim_time", self.settings.use_sim_time),
            KeyValue::new("parameters_read_only", self.settings.parameters_read_only),
            KeyValue::new(
                "name_collision",
                self.name_collision.clone().unwrap_or_default(),
            ),
            KeyValue::new("realtime", self.scheduling.describe()),
        ];
        for (name, t) in core.joint_names().iter().zip(&core.torques) {
            values.push(KeyValue::new(
                format!("torque_{name}_Nm"),
                format!("{t:.4}"),
            ));
        }
        DiagnosticStatus {
            level,
            name: format!("{}: simulation", core.label),
            message,
            hardware_id: muscle.info().name,
            values,
        }
    }

    /// Writes one `/diagnostics` array with a status per muscle.
    pub(super) fn publish_diagnostics(
        &mut self,
        channels: &mut [Channel],
        slots: &[Slot],
        diagnostics: &Publisher<DiagnosticArray>,
        shm_joint_input: bool,
    ) {
        let mut status = Vec::with_capacity(channels.len());
        for (c, s) in channels.iter_mut().zip(slots) {
            status.push(self.muscle_status(c, s, shm_joint_input));
            c.core.last_stats = c.core.stats;
        }
        self.last_stats = self.stats;
        let msg = DiagnosticArray {
            header: crate::interfaces::std_msgs::Header::new(self.pacer.stamp(), ""),
            status,
        };
        let ok = diagnostics.publish(msg).is_ok();
        if let Some(c) = channels.first_mut() {
            if ok {
                c.core.stats.published.diagnostics += 1;
            } else {
                c.core.stats.publish_errors += 1;
            }
        }
    }

    /// Logs one status line per muscle and starts a new lag period.
    pub(super) fn status_lines(&mut self, channels: &[Channel], slots: &[Slot], now: f64) {
        let st = self.stats;
        let steps = st.steps - self.last_status_steps;
        for (c, s) in channels.iter().zip(slots) {
            let state = s.backend.state();
            let core = &c.core;
            let ic = core.input.counters();
            let rejected = ic.non_finite + ic.wrong_length + ic.unknown_group + ic.undecodable;
            let torques: String = core
                .joint_names()
                .iter()
                .zip(&core.torques)
                .map(|(n, t)| format!(" tau[{n}]={t:.2}Nm"))
                .collect();
            log::info!(
                "{}t={:.3}s step={} rate={}Hz exc={:.3} act={:.3} F={:.2}N L={:.4}m{} Verr={:+.2e} lag(max)={:.2}ms rx={} rej={} clamp={} stale={} skipped={}",
                c.name.as_deref().map(|n| format!("[{n}] ")).unwrap_or_default(),
                now,
                state.step,
                steps,
                crate::interfaces::mean_excitation(state),
                crate::interfaces::mean_activation(state),
                crate::interfaces::tendon_force(state),
                state.muscle_tendon_length,
                torques,
                state.volume_error,
                st.max_lag * 1e3,
                ic.received,
                rejected,
                ic.out_of_range,
                if core.input.is_stale() { "yes" } else { "no" },
                st.skipped_steps,
            );
        }
        self.last_status_steps = st.steps;
        self.stats.max_lag = 0.0;
        self.stats.sum_lag = 0.0;
        self.stats.n_lag = 0;
    }
}
