//! Checks after every step and the rollback: a step that produced a non-finite value, an
//! inverted lattice cell, an absurd volume or fibre length is undone, and the muscle keeps its
//! last good state ([`StepError`] says what happened).

use super::hill::HillFibre;
use super::lattice::flat_index;
use nalgebra::Vector3;
use thiserror::Error;

type V3 = Vector3<f64>;

/// A step that could not be completed; the muscle keeps its last good state.
///
/// # Examples
/// ```
/// use myolattice::mechanics::StepError;
/// let e = StepError::Inverted { step: 7, cell: [1, 2, 3] };
/// assert!(e.to_string().contains("rolled back"));
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StepError {
    /// A position, velocity or output became NaN or infinite.
    #[error("step {step}: non-finite {what}; state rolled back to the previous step")]
    NonFinite {
        /// Step number.
        step: u64,
        /// What went non-finite.
        what: &'static str,
    },
    /// A lattice cell turned inside out.
    #[error("step {step}: the lattice inverted at cell (i,j,k) = {cell:?}; state rolled back to the previous step")]
    Inverted {
        /// Step number.
        step: u64,
        /// First inverted cell.
        cell: [usize; 3],
    },
    /// Volume or fibre lengths left any physical range.
    #[error("step {step}: {what} = {value:.4} is outside its physical range; state rolled back to the previous step")]
    OutOfRange {
        /// Step number.
        step: u64,
        /// The quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Positions and velocities before a step, to roll back to.
#[derive(Debug, Clone)]
pub(crate) struct Snapshot {
    x: Vec<V3>,
    v: Vec<V3>,
}

impl Snapshot {
    /// Room for `n` points.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            x: vec![V3::zeros(); n],
            v: vec![V3::zeros(); n],
        }
    }
    /// Keeps `x` and `v`.
    pub(crate) fn save(&mut self, x: &[V3], v: &[V3]) {
        self.x.copy_from_slice(x);
        self.v.copy_from_slice(v);
    }
    /// Puts the kept positions and velocities back.
    pub(crate) fn restore(&self, x: &mut [V3], v: &mut [V3]) {
        x.copy_from_slice(&self.x);
        v.copy_from_slice(&self.v);
    }
}

/// Every position and velocity finite.
pub(crate) fn finite_motion(step: u64, x: &[V3], v: &[V3]) -> Result<(), StepError> {
    if !x.iter().chain(v).all(|p| p.iter().all(|c| c.is_finite())) {
        return Err(StepError::NonFinite {
            step,
            what: "positions or velocities",
        });
    }
    Ok(())
}

/// No lattice cell of a lattice of `size` turned inside out (cheap test: the sign of the
/// triple products at two opposite corners of every cell).
pub(crate) fn not_inverted(step: u64, size: [usize; 3], x: &[V3]) -> Result<(), StepError> {
    match first_inverted_cell(size, x) {
        Some(cell) => Err(StepError::Inverted { step, cell }),
        None => Ok(()),
    }
}

/// Relative volume error finite and within ±50 %; every fibre between 0.2 and 2.5 optimal
/// lengths.
pub(crate) fn in_range<'a>(
    step: u64,
    relative_volume_error: f64,
    fibres: impl Iterator<Item = (f64, &'a HillFibre)>,
) -> Result<(), StepError> {
    let rel = relative_volume_error;
    if !rel.is_finite() || rel.abs() > 0.5 {
        return Err(StepError::OutOfRange {
            step,
            what: "relative volume error",
            value: rel,
        });
    }
    for (l, hill) in fibres {
        let ln = l / hill.params().optimal_length;
        if !(0.2..=2.5).contains(&ln) {
            return Err(StepError::OutOfRange {
                step,
                what: "normalised fibre length",
                value: ln,
            });
        }
    }
    Ok(())
}

/// The insertion force and the energy finite.
pub(crate) fn finite_outputs(step: u64, force: V3, energy: f64) -> Result<(), StepError> {
    if !force.iter().all(|c| c.is_finite()) || !energy.is_finite() {
        return Err(StepError::NonFinite {
            step,
            what: "forces",
        });
    }
    Ok(())
}

/// Sign check of each grid cell's corner triple products (cheap inversion test).
fn first_inverted_cell(size: [usize; 3], x: &[V3]) -> Option<[usize; 3]> {
    let [nu, nv, nw] = size;
    let idx = |i: usize, j: usize, k: usize| flat_index(size, i, j, k);
    for k in 0..nw - 1 {
        for j in 0..nv - 1 {
            for i in 0..nu - 1 {
                let o = x[idx(i, j, k)];
                let a = x[idx(i + 1, j, k)] - o;
                let b = x[idx(i, j + 1, k)] - o;
                let c = x[idx(i, j, k + 1)] - o;
                let e = x[idx(i + 1, j + 1, k + 1)];
                let a2 = e - x[idx(i, j + 1, k + 1)];
                let b2 = e - x[idx(i + 1, j, k + 1)];
                let c2 = e - x[idx(i + 1, j + 1, k)];
                if a.dot(&b.cross(&c)) <= 0.0 || a2.dot(&b2.cross(&c2)) <= 0.0 {
                    return Some([i, j, k]);
                }
            }
        }
    }
    None
}

/// A muscle's dynamic state, kept to go back to later (the node's "last good state"):
/// positions, velocities, excitations, activations, time, step count and the insertion drive.
/// Everything else a [`Muscle`](super::Muscle) holds is either fixed at construction or
/// recomputed from these, so restoring one gives the same state, bit for bit, as when it was
/// saved (an exact cell tangent, `integrator.tangent: exact_cells`, is refactorised there).
///
/// Saving into an existing checkpoint of the same muscle copies into its buffers and
/// allocates nothing, so a real-time loop can keep one.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::model::MuscleModel;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
/// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
/// m.set_excitation(1.0);
/// for _ in 0..5 { m.step().unwrap(); }
/// let mut good = m.checkpoint();
/// let then = m.state().clone();
/// for _ in 0..5 { m.step().unwrap(); }
/// assert_ne!(m.state().time, then.time);
/// m.restore_checkpoint(&good).unwrap();
/// assert_eq!(m.state().time, then.time);
/// assert_eq!(m.state().force, then.force);
/// m.save_checkpoint(&mut good).unwrap(); // reuses its buffers
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    pub(crate) x: Vec<V3>,
    pub(crate) v: Vec<V3>,
    pub(crate) excitation: Vec<f64>,
    pub(crate) activation: Vec<f64>,
    pub(crate) time: f64,
    pub(crate) steps: u64,
    pub(crate) drive: (Option<f64>, f64),
}

impl Checkpoint {
    /// Points, excitation groups and fibres it holds (to match it with a muscle).
    pub fn shape(&self) -> [usize; 3] {
        [self.x.len(), self.excitation.len(), self.activation.len()]
    }
}
