//! Synthetic muscle states for examples, tests and benchmarks that need frames
//! without running the mechanics.

use nalgebra::Vector3;

use crate::mechanics::{FibreState, MuscleState};

/// Lattice size of the synthetic "soleus-sized" state: 10 × 8 × 6 control points.
pub const SOLEUS_LIKE_LATTICE: [usize; 3] = [10, 8, 6];
/// Fibre count of the synthetic "soleus-sized" state.
pub const SOLEUS_LIKE_FIBRES: usize = 500;

/// A synthetic state with the given sizes (cubic degrees, clamped to size − 1),
/// at step 0. Every value is finite and distinct.
///
/// # Examples
/// ```
/// use myolattice::shm::demo::{advance, demo_state};
/// let mut s = demo_state([4, 3, 2], 5);
/// assert_eq!(s.control_points.len(), 24);
/// advance(&mut s, 0.001);
/// assert_eq!(s.step, 1);
/// ```
pub fn demo_state(lattice_size: [usize; 3], n_fibres: usize) -> MuscleState {
    let n = lattice_size.iter().product();
    let mut s = MuscleState {
        lattice_size,
        degrees: lattice_size.map(|k| k.saturating_sub(1).clamp(1, 3)),
        control_points: vec![Vector3::zeros(); n],
        fibres: vec![FibreState::default(); n_fibres],
        ..Default::default()
    };
    fill(&mut s);
    s
}

/// Advances a synthetic state by one step of `dt` seconds (no allocation).
///
/// # Examples
/// ```
/// use myolattice::shm::demo::{advance, demo_state};
/// let mut s = demo_state([4, 3, 2], 5);
/// let first = s.clone();
/// for _ in 0..3 {
///     advance(&mut s, 0.002);
/// }
/// // time is step × dt; sizes stay, values move, all finite
/// assert_eq!((s.step, s.time), (3, 3.0 * 0.002));
/// assert_eq!((s.control_points.len(), s.fibres.len()), (24, 5));
/// assert_ne!(s.fibres[0].length, first.fibres[0].length);
/// assert!(s.fibres.iter().all(|f| f.length.is_finite() && f.active_force.is_finite()));
/// ```
pub fn advance(state: &mut MuscleState, dt: f64) {
    state.step += 1;
    state.time = state.step as f64 * dt;
    fill(state);
}

fn fill(s: &mut MuscleState) {
    let t = s.time;
    let st = s.step as f64;
    let [nu, nv, _] = s.lattice_size;
    for (idx, p) in s.control_points.iter_mut().enumerate() {
        let i = idx % nu.max(1);
        let j = (idx / nu.max(1)) % nv.max(1);
        let k = idx / (nu.max(1) * nv.max(1));
        let wob = 1e-3 * (t * 7.0 + idx as f64 * 0.1).sin();
        *p = Vector3::new(
            0.01 * j as f64 + wob,
            0.005 * k as f64 - wob,
            0.03 * i as f64 + 1e-6 * st,
        );
    }
    for (i, f) in s.fibres.iter_mut().enumerate() {
        let ph = t * 3.0 + i as f64 * 0.01;
        *f = FibreState {
            length: 0.037 + 0.004 * ph.sin(),
            velocity: 0.012 * ph.cos(),
            pennation: 0.54 + 0.05 * ph.sin(),
            excitation: 0.5 + 0.5 * (t * 2.0).sin(),
            activation: 0.5 + 0.5 * (t * 2.0 - 0.1).sin(),
            active_force: 1.5 * (1.0 + ph.sin()) + i as f64 * 1e-3,
            passive_force: 0.1 * (1.0 + ph.cos()),
        };
    }
    s.force = Vector3::new(0.1 * t.sin(), -0.2, 800.0 + 200.0 * (t * 2.0).sin());
    s.muscle_tendon_length = 0.30 + 0.01 * t.sin();
    s.rest_volume = 356e-6;
    s.volume = s.rest_volume * (1.0 + 1e-4 * (t * 5.0).sin());
    s.volume_error = (s.volume - s.rest_volume) / s.rest_volume;
    s.kinetic_energy = 1e-3 * (1.0 + t.cos());
    s.potential_energy = 0.5 + 0.1 * t.sin();
}
