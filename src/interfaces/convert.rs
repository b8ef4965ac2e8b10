//! Conversion from [`crate::mechanics::MuscleState`] into the messages.
//!
//! The `fill_from` methods reuse the message's buffers (no allocation once the
//! vectors have grown to size), so the node can call them every step. Every
//! non-finite number is written as 0.0: no NaN is ever published.

use super::builtin_interfaces::Time;
use super::geometry_msgs::{Point, Vector3, Wrench, WrenchStamped};
use super::myolattice::{ControlLattice, FibreStates, MuscleState};
use crate::mechanics::MuscleState as SimState;

#[inline]
fn fin(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

#[inline]
fn u32_of(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// Tendon force of a state: the magnitude of the net insertion force (N); 0 if not finite.
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{myolattice::MuscleState, tendon_force, builtin_interfaces::Time};
/// use myolattice::mechanics::MuscleState as SimState;
/// let mut s = SimState::default();
/// s.force = nalgebra::Vector3::new(3.0, 4.0, 12.0); // a 3-4-5 then 5-12-13 triangle
/// assert_eq!(tendon_force(&s), 13.0);
/// // The published MuscleState carries the same figure.
/// let msg = MuscleState::from_state(&s, Time::default(), "soleus");
/// assert_eq!(msg.tendon_force, tendon_force(&s));
/// // Never NaN on the wire.
/// s.force.x = f64::NAN;
/// assert_eq!(tendon_force(&s), 0.0);
/// ```
pub fn tendon_force(state: &SimState) -> f64 {
    fin(state.force.norm())
}

/// Mean excitation over all fibres (0 when there are none).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::mean_excitation;
/// use myolattice::mechanics::{FibreState, MuscleState};
/// let mut s = MuscleState::default();
/// assert_eq!(mean_excitation(&s), 0.0); // no fibres
/// s.fibres = [0.25, 0.5, 1.0]
///     .iter()
///     .map(|&e| FibreState { excitation: e, ..Default::default() })
///     .collect();
/// assert!((mean_excitation(&s) - 1.75 / 3.0).abs() < 1e-15);
/// ```
pub fn mean_excitation(state: &SimState) -> f64 {
    if state.fibres.is_empty() {
        return 0.0;
    }
    fin(state.fibres.iter().map(|f| f.excitation).sum::<f64>() / state.fibres.len() as f64)
}

/// Mean activation over all fibres (0 when there are none).
///
/// # Examples
///
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, mean_activation, myolattice::FibreStates};
/// use myolattice::mechanics::{FibreState, MuscleState};
/// let mut s = MuscleState::default();
/// s.fibres = (1..=4)
///     .map(|i| FibreState { activation: 0.1 * i as f64, ..Default::default() })
///     .collect();
/// // The mean of the per-fibre array published in FibreStates.
/// let fs = FibreStates::from_state(&s, Time::default(), "m");
/// let mean = fs.activation.iter().sum::<f64>() / fs.activation.len() as f64;
/// assert!((mean_activation(&s) - mean).abs() < 1e-15);
/// assert!((mean_activation(&s) - 0.25).abs() < 1e-15);
/// ```
pub fn mean_activation(state: &SimState) -> f64 {
    if state.fibres.is_empty() {
        return 0.0;
    }
    fin(state.fibres.iter().map(|f| f.activation).sum::<f64>() / state.fibres.len() as f64)
}

fn vec3(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 {
        x: fin(v.x),
        y: fin(v.y),
        z: fin(v.z),
    }
}

impl ControlLattice {
    /// Overwrites this message with the lattice of `state` (reuses buffers).
    pub fn fill_from(&mut self, state: &SimState, stamp: Time, frame_id: &str) {
        self.header.set(stamp, frame_id);
        self.sizes = state.lattice_size.map(u32_of);
        self.degrees = state.degrees.map(u32_of);
        self.points.clear();
        self.points
            .extend(state.control_points.iter().map(|p| Point {
                x: fin(p.x),
                y: fin(p.y),
                z: fin(p.z),
            }));
    }

    /// A new message from `state`.
    pub fn from_state(state: &SimState, stamp: Time, frame_id: &str) -> Self {
        let mut m = Self::default();
        m.fill_from(state, stamp, frame_id);
        m
    }
}

impl FibreStates {
    /// Overwrites this message with the fibre states of `state` (reuses buffers).
    pub fn fill_from(&mut self, state: &SimState, stamp: Time, frame_id: &str) {
        self.header.set(stamp, frame_id);
        let f = &state.fibres;
        macro_rules! col {
            ($field:ident) => {
                self.$field.clear();
                self.$field.extend(f.iter().map(|x| fin(x.$field)));
            };
        }
        col!(length);
        col!(velocity);
        col!(pennation);
        col!(excitation);
        col!(activation);
        col!(active_force);
        col!(passive_force);
    }

    /// A new message from `state`.
    pub fn from_state(state: &SimState, stamp: Time, frame_id: &str) -> Self {
        let mut m = Self::default();
        m.fill_from(state, stamp, frame_id);
        m
    }
}

impl MuscleState {
    /// Overwrites this message with the whole-muscle values of `state`.
    pub fn fill_from(&mut self, state: &SimState, stamp: Time, frame_id: &str) {
        self.header.set(stamp, frame_id);
        self.step = state.step;
        self.time = fin(state.time);
        self.force = vec3(&state.force);
        self.tendon_force = tendon_force(state);
        self.muscle_tendon_length = fin(state.muscle_tendon_length);
        self.volume = fin(state.volume);
        self.rest_volume = fin(state.rest_volume);
        self.volume_error = fin(state.volume_error);
        self.mean_excitation = mean_excitation(state);
        self.mean_activation = mean_activation(state);
        self.kinetic_energy = fin(state.kinetic_energy);
        self.potential_energy = fin(state.potential_energy);
    }

    /// A new message from `state`.
    pub fn from_state(state: &SimState, stamp: Time, frame_id: &str) -> Self {
        let mut m = Self::default();
        m.fill_from(state, stamp, frame_id);
        m
    }
}

impl WrenchStamped {
    /// Overwrites this message with the insertion force of `state` (torque zero).
    pub fn fill_from(&mut self, state: &SimState, stamp: Time, frame_id: &str) {
        self.header.set(stamp, frame_id);
        self.wrench = Wrench {
            force: vec3(&state.force),
            torque: Vector3::default(),
        };
    }

    /// A new message from `state`.
    pub fn from_state(state: &SimState, stamp: Time, frame_id: &str) -> Self {
        let mut m = Self::default();
        m.fill_from(state, stamp, frame_id);
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::FibreState;
    use nalgebra::Vector3 as V;

    fn state() -> SimState {
        SimState {
            step: 7,
            time: 0.007,
            lattice_size: [2, 1, 1],
            degrees: [1, 0, 0],
            control_points: vec![V::new(0.0, 0.0, 0.0), V::new(0.1, f64::NAN, 0.0)],
            fibres: vec![
                FibreState {
                    length: 0.04,
                    excitation: 0.5,
                    activation: 0.2,
                    ..Default::default()
                },
                FibreState {
                    length: 0.05,
                    excitation: 1.0,
                    activation: 0.4,
                    ..Default::default()
                },
            ],
            force: V::new(3.0, 4.0, 0.0),
            muscle_tendon_length: 0.3,
            volume: 3.5e-4,
            rest_volume: 3.56e-4,
            volume_error: -0.01,
            kinetic_energy: 0.0,
            potential_energy: 1.0,
        }
    }

    #[test]
    fn converts_and_never_emits_nan() {
        let s = state();
        let t = Time::from_secs_f64(0.007);
        let lat = ControlLattice::from_state(&s, t, "soleus");
        assert_eq!(lat.sizes, [2, 1, 1]);
        assert_eq!(
            lat.points[1],
            Point {
                x: 0.1,
                y: 0.0,
                z: 0.0
            }
        );
        let fs = FibreStates::from_state(&s, t, "soleus");
        assert_eq!(fs.length, vec![0.04, 0.05]);
        assert_eq!(fs.activation, vec![0.2, 0.4]);
        let ms = MuscleState::from_state(&s, t, "soleus");
        assert_eq!(ms.tendon_force, 5.0);
        assert!((ms.mean_excitation - 0.75).abs() < 1e-15);
        assert!((ms.mean_activation - 0.3).abs() < 1e-15);
        assert_eq!(ms.step, 7);
        let w = WrenchStamped::from_state(&s, t, "soleus");
        assert_eq!(w.wrench.force.y, 4.0);
        assert_eq!(w.header.frame_id, "soleus");
    }

    #[test]
    fn fill_reuses_buffers() {
        let s = state();
        let mut fs = FibreStates::default();
        fs.fill_from(&s, Time::default(), "m");
        let p = fs.length.as_ptr();
        fs.fill_from(&s, Time::default(), "m");
        assert_eq!(p, fs.length.as_ptr());
    }
}
