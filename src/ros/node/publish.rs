//! Publishing: the output messages of one muscle, refilled in place every step they are due,
//! and their DDS writes (`model_info`, markers and the per-step topics).

use super::diagnostics::{MuscleStats, Published};
use super::endpoints::Outputs;
use super::pacing::publishes_at;
use crate::interfaces::builtin_interfaces::Time;
use crate::interfaces::geometry_msgs::WrenchStamped;
use crate::interfaces::myolattice::{ControlLattice, FibreStates, MuscleState};
use crate::interfaces::sensor_msgs::JointState;
use crate::interfaces::visualization_msgs::MarkerArray;
use crate::ros::backend::MuscleBackend;
use crate::ros::settings::Settings;

/// Which per-step topics a step publishes.
///
/// # Examples
/// ```
/// use myolattice::ros::node::DueOutputs;
/// use myolattice::ros::settings::Settings;
/// let s = Settings { state_rate: 1000.0, fibre_rate: 100.0, lattice_rate: 0.0, ..Settings::default() };
/// let due = DueOutputs::at(&s, 1e-3, 20);
/// assert!(due.state && due.fibres && !due.lattice);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DueOutputs {
    /// `muscle_state`, `tendon_force` and `joint_torques`.
    pub state: bool,
    /// `fibre_states`.
    pub fibres: bool,
    /// `control_lattice`.
    pub lattice: bool,
}

impl DueOutputs {
    /// The topics step `step` publishes with the rates of `s` at time step `dt` (s).
    pub fn at(s: &Settings, dt: f64, step: u64) -> Self {
        Self {
            state: publishes_at(s.state_rate, dt, step),
            fibres: publishes_at(s.fibre_rate, dt, step),
            lattice: publishes_at(s.lattice_rate, dt, step),
        }
    }

    /// Whether any topic is due.
    pub fn any(&self) -> bool {
        self.state || self.fibres || self.lattice
    }
}

/// The messages one muscle publishes, kept between steps so that refilling them reuses
/// their buffers (no allocation once they have their sizes).
///
/// # Examples
/// ```
/// use myolattice::interfaces::builtin_interfaces::Time;
/// use myolattice::ros::node::{DueOutputs, OutputMessages};
/// let mut m = OutputMessages::new(vec!["ankle".into()]);
/// let s = myolattice::mechanics::MuscleState::default();
/// let due = DueOutputs { state: true, ..Default::default() };
/// m.fill(due, &s, &[0.1], &[0.0], &[2.5], Time::from_nanos(5), "soleus");
/// assert_eq!(m.torques.effort, [2.5]);
/// assert_eq!(m.state.header.frame_id, "soleus");
/// ```
#[derive(Debug, Clone, Default)]
pub struct OutputMessages {
    /// `muscle_state`.
    pub state: MuscleState,
    /// `tendon_force`.
    pub wrench: WrenchStamped,
    /// `fibre_states`.
    pub fibres: FibreStates,
    /// `control_lattice`.
    pub lattice: ControlLattice,
    /// `markers`.
    pub markers: MarkerArray,
    /// `joint_torques` (names fixed at start).
    pub torques: JointState,
}

impl OutputMessages {
    /// Empty messages; `joints` names the joint torques.
    pub fn new(joints: Vec<String>) -> Self {
        Self {
            torques: JointState {
                name: joints,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// Refills the `due` messages from `state`, the joint `angles`, `velocities` and
    /// `torques` (the torque message only when the muscle has joints).
    #[allow(clippy::too_many_arguments)]
    pub fn fill(
        &mut self,
        due: DueOutputs,
        state: &crate::mechanics::MuscleState,
        angles: &[f64],
        velocities: &[f64],
        torques: &[f64],
        stamp: Time,
        frame: &str,
    ) {
        if due.state {
            self.state.fill_from(state, stamp, frame);
            self.wrench.fill_from(state, stamp, frame);
            if !torques.is_empty() {
                let m = &mut self.torques;
                m.header.set(stamp, frame);
                m.position.clear();
                m.position.extend_from_slice(angles);
                m.velocity.clear();
                m.velocity.extend_from_slice(velocities);
                m.effort.clear();
                m.effort.extend_from_slice(torques);
            }
        }
        if due.fibres {
            self.fibres.fill_from(state, stamp, frame);
        }
        if due.lattice {
            self.lattice.fill_from(state, stamp, frame);
        }
    }
}

/// Counts one write: on `which` when it went out, as a publish error otherwise.
fn count(stats: &mut MuscleStats, which: fn(&mut Published) -> &mut u64, ok: bool) {
    if ok {
        *which(&mut stats.published) += 1;
    } else {
        stats.publish_errors += 1;
    }
}

impl Outputs {
    /// Writes the `due` messages (`torques`: the muscle has joints).
    pub(super) fn send(
        &self,
        m: &OutputMessages,
        due: DueOutputs,
        torques: bool,
        stats: &mut MuscleStats,
    ) {
        // ros2-client's `publish` takes the message by value: the write copies it.
        if due.state {
            count(
                stats,
                |p| &mut p.muscle_state,
                self.state.publish(m.state.clone()).is_ok(),
            );
            count(
                stats,
                |p| &mut p.tendon_force,
                self.wrench.publish(m.wrench.clone()).is_ok(),
            );
            if torques {
                count(
                    stats,
                    |p| &mut p.joint_torques,
                    self.torques.publish(m.torques.clone()).is_ok(),
                );
            }
        }
        if due.fibres {
            count(
                stats,
                |p| &mut p.fibre_states,
                self.fibres.publish(m.fibres.clone()).is_ok(),
            );
        }
        if due.lattice {
            count(
                stats,
                |p| &mut p.control_lattice,
                self.lattice.publish(m.lattice.clone()).is_ok(),
            );
        }
    }

    /// Writes the (latched) `model_info` of `muscle`.
    pub(super) fn send_info(
        &self,
        muscle: &dyn MuscleBackend,
        settings: &Settings,
        dt: f64,
        stamp: Time,
        label: &str,
    ) {
        let mut info = crate::ros::model_info(
            muscle,
            settings.state_rate.min(1.0 / dt),
            settings.marker_rate,
        );
        info.header.set(stamp, &settings.frame_id);
        if let Err(e) = self.info.publish(info) {
            log::warn!("{label}: model_info publish failed: {e:?}");
        }
    }

    /// Rebuilds and writes the RViz markers of `muscle`.
    pub(super) fn send_markers(
        &self,
        muscle: &dyn MuscleBackend,
        settings: &Settings,
        stamp: Time,
        msgs: &mut OutputMessages,
        scratch: &mut Vec<nalgebra::Vector3<f64>>,
        stats: &mut MuscleStats,
    ) {
        crate::ros::markers::build(muscle, settings, stamp, &mut msgs.markers, scratch);
        count(
            stats,
            |p| &mut p.markers,
            self.markers.publish(msgs.markers.clone()).is_ok(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_touches_only_due_messages() {
        let mut m = OutputMessages::new(vec![]);
        let mut s = crate::mechanics::MuscleState {
            step: 3,
            ..Default::default()
        };
        s.control_points = vec![nalgebra::Vector3::new(1.0, 2.0, 3.0)];
        let t = Time::from_nanos(1_000);
        m.fill(
            DueOutputs {
                lattice: true,
                ..Default::default()
            },
            &s,
            &[],
            &[],
            &[],
            t,
            "f",
        );
        assert_eq!(m.lattice.points.len(), 1);
        assert_eq!(m.state.step, 0, "muscle_state was not due");
        m.fill(
            DueOutputs {
                state: true,
                ..Default::default()
            },
            &s,
            &[],
            &[],
            &[],
            t,
            "f",
        );
        assert_eq!(m.state.step, 3);
        assert!(m.torques.effort.is_empty(), "no joints: no torque message");
    }

    #[test]
    fn count_names_the_topic() {
        let mut st = MuscleStats::default();
        count(&mut st, |p| &mut p.fibre_states, true);
        count(&mut st, |p| &mut p.fibre_states, false);
        assert_eq!(st.published.fibre_states, 1);
        assert_eq!(st.publish_errors, 1);
        assert_eq!(st.published.muscle_state, 0);
    }
}
