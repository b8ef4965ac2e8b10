//! One muscle's per-step path, without DDS: its inputs become excitations and a prescribed
//! length before the step; after it, a fault goes to the fault policy and a good state to
//! the joint torques and the reused output messages. The node loop runs this for every
//! muscle and then writes what is due.

use super::diagnostics::MuscleStats;
use super::faults::{
    blame_kinematic_input, state_is_finite, FaultPolicy, FaultVerdict, LogThrottle,
    SAVE_EVERY_STEPS,
};
use super::parameters::{input_config, kinematic_config};
use super::publish::{DueOutputs, OutputMessages};
use crate::interfaces::builtin_interfaces::Time;
use crate::ros::backend::{BackendStepError, MuscleBackend};
use crate::ros::input::ActivationInput;
use crate::ros::kinematics::KinematicInput;
use crate::ros::settings::{demo_excitation, Settings};

/// What a step of one muscle came to.
///
/// # Examples
/// ```
/// use myolattice::interfaces::builtin_interfaces::Time;
/// use myolattice::ros::node::{FaultPolicy, MuscleCore, StepOutcome};
/// use myolattice::ros::settings::Settings;
/// use myolattice::ros::{load_backend, BackendSpec, BackendStepError};
/// let mut b = load_backend(&BackendSpec { synthetic: true, ..Default::default() }).unwrap();
/// let s = Settings { max_consecutive_faults: 2, ..Settings::default() };
/// let mut core = MuscleCore::new("soleus".into(), b.as_ref(), &s);
/// let policy = FaultPolicy::new(s.max_consecutive_faults, b.dt());
/// let failed = || Err(BackendStepError::GroupCount { expected: 2, got: 0, names: String::new() });
/// // a good step at 1 kHz publishes the state
/// let r = b.step();
/// let StepOutcome::Good(due) = core.finish(b.as_mut(), r, 1, Time::default(), &s, &policy, 0.001) else { panic!() };
/// assert!(due.state);
/// // a fault resets and goes on; the second in a row stops, saying why
/// assert_eq!(core.finish(b.as_mut(), failed(), 2, Time::default(), &s, &policy, 0.002), StepOutcome::Fault { stop: None });
/// let StepOutcome::Fault { stop: Some(why) } = core.finish(b.as_mut(), failed(), 3, Time::default(), &s, &policy, 0.003) else { panic!() };
/// assert!(why.starts_with("soleus: 2 failed steps in a row") && why.ends_with("stopping"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum StepOutcome {
    /// A good state; the `due` messages are filled.
    Good(DueOutputs),
    /// A failed or non-finite step: the muscle was reset (or, for a fault blamed on the
    /// kinematic input, sent back to its last good state). `stop`: why the node stops.
    Fault {
        /// Set when persistent faults stop the node (the whole message).
        stop: Option<String>,
    },
}

/// Everything of one muscle the per-step path touches, except its backend and DDS.
///
/// # Examples
/// ```
/// use myolattice::interfaces::builtin_interfaces::Time;
/// use myolattice::ros::node::{FaultPolicy, MuscleCore, StepOutcome};
/// use myolattice::ros::settings::Settings;
/// use myolattice::ros::{load_backend, BackendSpec};
/// let mut b = load_backend(&BackendSpec { synthetic: true, ..Default::default() }).unwrap();
/// let s = Settings { demo: true, ..Settings::default() };
/// let mut core = MuscleCore::new("soleus".into(), b.as_ref(), &s);
/// let policy = FaultPolicy::new(s.max_consecutive_faults, b.dt());
/// for k in 1..=200 {
///     let t = k as f64 * b.dt();
///     core.prepare(b.as_mut(), &s, t, t);
///     let r = b.step();
///     let out = core.finish(b.as_mut(), r, k, Time::default(), &s, &policy, t);
///     assert!(matches!(out, StepOutcome::Good(_)));
/// }
/// assert_eq!(core.messages.state.step, 200); // published at the default 1 kHz
/// assert_eq!(core.stats.step_errors, 0);
/// ```
pub struct MuscleCore {
    /// For logs and diagnostics.
    pub label: String,
    /// Activation commands → excitations.
    pub input: ActivationInput,
    /// Joint states or lengths → the prescribed muscle–tendon length.
    pub kin: KinematicInput,
    /// The reused output messages.
    pub messages: OutputMessages,
    /// Counters.
    pub stats: MuscleStats,
    /// Counters at the last diagnostics.
    pub last_stats: MuscleStats,
    /// Joint torques of the last good step (N·m, one per joint).
    pub torques: Vec<f64>,
    excitation: Vec<f64>,
    fault_log: LogThrottle,
    fault_logged: u64,
    /// Prescribed length of the last good step (m).
    good_length: f64,
    /// Prescribed length when the backend last saved its good state (m).
    saved_length: f64,
    rest_length: f64,
}

impl MuscleCore {
    /// The per-step state of `backend` (labelled `label` in logs) with the settings `s`.
    pub fn new(label: String, backend: &dyn MuscleBackend, s: &Settings) -> Self {
        let coupling = crate::ros::real::coupling_of(backend);
        let rest_length = crate::ros::real::reference_length(&coupling);
        let joints: Vec<String> = coupling.joints().iter().map(|j| j.name.clone()).collect();
        Self {
            label,
            input: ActivationInput::new(backend.group_names().to_vec(), input_config(s)),
            torques: vec![0.0; joints.len()],
            messages: OutputMessages::new(joints),
            kin: KinematicInput::new(coupling, kinematic_config(s)),
            stats: MuscleStats::default(),
            last_stats: MuscleStats::default(),
            excitation: vec![0.0; backend.group_names().len().max(1)],
            fault_log: LogThrottle::default(),
            fault_logged: 0,
            good_length: rest_length,
            saved_length: rest_length,
            rest_length,
        }
    }

    /// The joint names (one per torque).
    pub fn joint_names(&self) -> &[String] {
        &self.messages.torques.name
    }

    /// Before the step at `now` (s since start; `sim_t`: simulated time): the excitations
    /// (the demo pattern while no fresh command has come) and the prescribed length.
    pub fn prepare(&mut self, backend: &mut dyn MuscleBackend, s: &Settings, now: f64, sim_t: f64) {
        let dt = backend.dt();
        self.input.tick(now, dt);
        let fresh = self
            .input
            .age(now)
            .is_some_and(|a| a <= s.input_timeout || s.input_timeout <= 0.0);
        if s.demo && !fresh {
            let e = demo_excitation(sim_t, s.demo_period, s.demo_max);
            self.excitation.iter_mut().for_each(|x| *x = e);
        } else {
            self.excitation.copy_from_slice(self.input.output());
        }
        if let Err(e) = backend.set_group_excitations(&self.excitation) {
            self.stats.step_errors += 1;
            log::warn!(
                "{}: set excitation failed: {}",
                self.label,
                crate::ros::error_chain(&e)
            );
        }
        if let Some(l) = self.kin.tick_step(now, dt) {
            backend.set_muscle_tendon_length(l);
        }
    }

    /// After step number `step` (since start) returned `result`: the fault policy, or the
    /// joint torques and the `due` messages stamped `stamp`.
    #[allow(clippy::too_many_arguments)]
    pub fn finish(
        &mut self,
        backend: &mut dyn MuscleBackend,
        result: Result<(), BackendStepError>,
        step: u64,
        stamp: Time,
        s: &Settings,
        policy: &FaultPolicy,
        now: f64,
    ) -> StepOutcome {
        if let Err(e) = result {
            self.stats.step_errors += 1;
            let what = format!("step failed ({})", crate::ros::error_chain(&e));
            return self.fault(backend, step, s, policy, now, what);
        }
        if !state_is_finite(backend.state()) {
            self.stats.non_finite_states += 1;
            let what = "non-finite muscle state, nothing published".to_string();
            return self.fault(backend, step, s, policy, now, what);
        }
        self.stats.faults.good_step();
        self.good_length = self.kin.prescribed_length();
        if step % SAVE_EVERY_STEPS == 0 {
            backend.save_good();
            self.saved_length = self.good_length;
        }
        if !self.torques.is_empty() {
            crate::ros::real::joint_torques(
                self.kin.coupling(),
                self.kin.angles(),
                backend.tension(),
                &mut self.torques,
            );
        }
        let due = DueOutputs::at(s, backend.dt(), step);
        self.messages.fill(
            due,
            backend.state(),
            self.kin.angles(),
            self.kin.velocities(),
            &self.torques,
            stamp,
            &s.frame_id,
        );
        StepOutcome::Good(due)
    }

    fn fault(
        &mut self,
        backend: &mut dyn MuscleBackend,
        step: u64,
        s: &Settings,
        policy: &FaultPolicy,
        now: f64,
        what: String,
    ) -> StepOutcome {
        if self.input_fault(backend, s, now, &what) {
            return StepOutcome::Fault { stop: None };
        }
        let verdict = self.stats.faults.record(step, policy);
        if self.fault_log.ready(now, s.warn_interval) {
            let faults = self.stats.step_errors + self.stats.non_finite_states;
            let extra = faults - self.fault_logged;
            self.fault_logged = faults;
            log::error!(
                "{}: {what}; resetting the muscle to rest ({} faults so far, {extra} since the last report)",
                self.label,
                self.fault_logged,
            );
        }
        backend.reset();
        StepOutcome::Fault {
            stop: match verdict {
                FaultVerdict::Reset => None,
                FaultVerdict::Stop(r) => Some(format!("{}: {r} ({what}); stopping", self.label)),
            },
        }
    }

    /// A failed step right after the prescribed length moved is blamed on the kinematic input:
    /// the input is dropped, the muscle goes back to its last saved good state (or rest) and
    /// holds the length it had there. Returns whether the fault was blamed on the input.
    fn input_fault(
        &mut self,
        backend: &mut dyn MuscleBackend,
        s: &Settings,
        now: f64,
        what: &str,
    ) -> bool {
        if !blame_kinematic_input(
            self.kin.has_input(),
            self.kin.prescribed_length(),
            self.good_length,
        ) {
            return false;
        }
        self.stats.faults.input_faults += 1;
        let hold = if backend.restore_good() {
            self.saved_length
        } else {
            backend.reset();
            self.rest_length
        };
        self.kin.reject_after_fault(now, hold);
        backend.set_muscle_tendon_length(self.kin.prescribed_length());
        self.good_length = self.kin.prescribed_length();
        if self.fault_log.ready(now, s.warn_interval) {
            log::warn!(
                "{}: {what} after the kinematic input moved the muscle–tendon length; input dropped, muscle back to its last good state ({} such faults so far)",
                self.label,
                self.stats.faults.input_faults
            );
        }
        true
    }

    /// Settings changed at run time: the inputs follow (the demo's excitations go to 0 when
    /// it is switched off).
    pub fn apply_settings(&mut self, old: &Settings, new: &Settings) {
        self.input.set_config(input_config(new));
        self.kin.set_config(kinematic_config(new));
        if new.demo != old.demo && !new.demo {
            self.input.set_all(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::SyntheticMuscle;

    #[test]
    fn chain_joins_sources() {
        let e = BackendStepError::Step(crate::mechanics::StepError::NonFinite {
            step: 4,
            what: "positions",
        });
        assert_eq!(
            crate::ros::error_chain(&e),
            "mechanics step failed: step 4: non-finite positions; state rolled back to the previous step"
        );
    }

    #[test]
    fn a_failed_step_resets_and_persistent_ones_stop() {
        let mut b = SyntheticMuscle::from_model(
            crate::model::MuscleModel::bundled_soleus(),
            "bundled".into(),
            1e-3,
        );
        let s = Settings {
            max_consecutive_faults: 3,
            ..Settings::default()
        };
        let mut core = MuscleCore::new("m".into(), &b, &s);
        let policy = FaultPolicy::new(s.max_consecutive_faults, 1e-3);
        let fail = || {
            Err(BackendStepError::Step(
                crate::mechanics::StepError::NonFinite {
                    step: 1,
                    what: "positions",
                },
            ))
        };
        for k in 1..=2 {
            let out = core.finish(&mut b, fail(), k, Time::default(), &s, &policy, 0.0);
            assert_eq!(out, StepOutcome::Fault { stop: None });
        }
        let StepOutcome::Fault { stop: Some(why) } =
            core.finish(&mut b, fail(), 3, Time::default(), &s, &policy, 0.0)
        else {
            panic!("the third fault in a row stops")
        };
        assert!(why.starts_with("m: 3 failed steps in a row"), "{why}");
        assert!(why.contains("non-finite positions"), "{why}");
        assert_eq!(core.stats.step_errors, 3);
        assert_eq!(core.stats.faults.resets, 3);
    }
}
