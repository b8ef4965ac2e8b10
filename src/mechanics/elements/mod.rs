//! The muscle's force elements, one module each, and the trait they share.
//!
//! A [`ForceElement`] does two things: it adds its forces and elastic energy at the current
//! positions and velocities to a force buffer (exact and nonlinear), and it adds an upper
//! bound of its stiffness and damping to the [`StepMatrix`], the constant banded matrix the
//! linearly implicit integrator factorises once (see [`crate::mechanics::integrator`]).
//!
//! | module | element |
//! |---|---|
//! | [`links`] | viscoelastic two-point links (shared by the legacy matrix links and the aponeuroses) |
//! | [`matrix`] | the matrix: per-cell-corner isochoric neo-Hookean shear; the legacy link network |
//! | [`cell_volume`] | the cells' local bulk term ½K(J − 1)² |
//! | [`cells`] | the lattice cells that evaluate [`matrix`] and [`cell_volume`] in one pass per corner |
//! | [`global_volume`] | the paper's Eq. 5: F = −k (V − V0) ∇V with the exact boundary integral |
//! | [`fibres`] | Hill-type fibres along the u-streamlines |
//! | [`aponeurosis`] | elastic link sheets on the aponeurosis faces |
//! | [`tendon`] | the tendon spring that pulls and never pushes |
//!
//! The order in which [`crate::mechanics::Muscle`] evaluates them is fixed (it is the order of
//! the floating-point sums, so results are reproducible bit for bit): forces links → cells →
//! global volume → tendon, then the fibres; step matrix links → fibres → cells → tendon.
//! A new element is a new module here plus one line in each of those two lists.

pub mod aponeurosis;
pub mod cell_volume;
pub mod cells;
pub mod fibres;
pub mod global_volume;
pub mod links;
pub mod matrix;
pub mod tendon;

use nalgebra::Vector3;
use std::collections::HashMap;

type V3 = Vector3<f64>;

/// Factor by which the frozen Jacobian over-bounds each link's and fibre's axial stiffness.
/// Bounds of 3× the axial stiffness cover the geometric (tension) terms and the interpolant's
/// non-local fibre gradient; with 1× the scheme is stable but the passive energy can rise by
/// ~0.4 % in a step (measured), with 3× it decreases monotonically.
pub const STIFFNESS_BOUND: f64 = 3.0;

/// One force element of the muscle: its forces and energy at (x, v), and its bound in the
/// constant step matrix.
///
/// Forces are exact; the step-matrix contribution only has to bound the element's true
/// stiffness and damping from above (by at least half) for the linearly implicit step to be
/// stable. Point indices are the lattice's flat indices i + n_u (j + n_v k).
///
/// # Examples
/// A linear spring between two points, with a bound of twice its stiffness:
/// ```
/// use myolattice::mechanics::elements::{ForceElement, StepMatrix};
/// use nalgebra::Vector3;
///
/// struct Spring { a: usize, b: usize, rest: f64, k: f64 }
///
/// impl ForceElement for Spring {
///     fn add_forces(&mut self, x: &[Vector3<f64>], _v: &[Vector3<f64>],
///                   force: &mut [Vector3<f64>], energy: &mut f64) {
///         let d = x[self.b] - x[self.a];
///         let stretch = d.norm() - self.rest;
///         let t = d.normalize() * (self.k * stretch);
///         force[self.a] += t;
///         force[self.b] -= t;
///         *energy += 0.5 * self.k * stretch * stretch;
///     }
///     fn add_to_step_matrix(&self, matrix: &mut StepMatrix) {
///         matrix.couple(self.a, self.b, 2.0 * self.k, 0.0);
///     }
/// }
///
/// let mut spring = Spring { a: 0, b: 1, rest: 1.0, k: 100.0 };
/// let x = [Vector3::zeros(), Vector3::new(1.1, 0.0, 0.0)];
/// let mut force = [Vector3::zeros(); 2];
/// let mut energy = 0.0;
/// spring.add_forces(&x, &[Vector3::zeros(); 2], &mut force, &mut energy);
/// assert!((force[0].x - 10.0).abs() < 1e-9 && (force[1].x + 10.0).abs() < 1e-9);
/// assert!((energy - 0.5).abs() < 1e-9);
///
/// let mut matrix = StepMatrix::new();
/// spring.add_to_step_matrix(&mut matrix);
/// assert_eq!(matrix.couplings().len(), 1);
/// assert_eq!(matrix.couplings()[0].kw, 200.0);
/// ```
pub trait ForceElement {
    /// Adds the element's forces at positions `x` and velocities `v` (one per lattice point)
    /// to `force`, and its elastic energy (J) to `energy`, term by term.
    fn add_forces(&mut self, x: &[V3], v: &[V3], force: &mut [V3], energy: &mut f64);

    /// Adds the element's stiffness and damping bounds (couplings between point pairs, or
    /// diagonal terms) to the step matrix.
    fn add_to_step_matrix(&self, matrix: &mut StepMatrix);
}

/// A point pair coupled in the step matrix: stiffness bound `kw` (N/m), damping bound `cw` (N·s/m).
///
/// # Examples
/// ```
/// use myolattice::mechanics::elements::Coupling;
/// let c = Coupling { a: 0, b: 1, kw: 3.0, cw: 0.1 };
/// assert!(c.a != c.b);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    /// First point.
    pub a: usize,
    /// Second point.
    pub b: usize,
    /// Stiffness bound (N/m).
    pub kw: f64,
    /// Damping bound (N·s/m).
    pub cw: f64,
}

/// The step matrix's contributions as the elements add them: graph-Laplacian couplings
/// between point pairs and stiffness terms on single points' diagonals.
///
/// The integrator assembles M(1 + hα) + Σ_couplings (h c + h² k) L_ab + Σ_diagonal h² k into
/// one banded matrix and factorises it once.
///
/// # Examples
/// ```
/// use myolattice::mechanics::elements::StepMatrix;
/// let mut m = StepMatrix::new();
/// m.couple(0, 1, 10.0, 1.0);
/// m.add_stiffness(1, 0, 5.0); // merges into the (0, 1) coupling
/// m.add_stiffness(1, 2, 5.0); // a new coupling
/// m.diagonal(2, 7.0);
/// assert_eq!(m.couplings().len(), 2);
/// assert_eq!(m.couplings()[0].kw, 15.0);
/// assert_eq!(m.diagonals(), &[(2, 7.0)]);
/// ```
#[derive(Debug, Clone, Default)]
pub struct StepMatrix {
    couplings: Vec<Coupling>,
    diagonals: Vec<(usize, f64)>,
    /// (min, max) point pair → the last coupling of that pair; built on the first merge
    pair_index: Option<HashMap<(usize, usize), usize>>,
}

impl StepMatrix {
    /// An empty matrix contribution.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a new coupling between points `a` and `b` (a pair may be coupled more than once).
    pub fn couple(&mut self, a: usize, b: usize, kw: f64, cw: f64) {
        if let Some(index) = &mut self.pair_index {
            index.insert((a.min(b), a.max(b)), self.couplings.len());
        }
        self.couplings.push(Coupling { a, b, kw, cw });
    }

    /// Adds the stiffness bound `kw` to the (last) coupling of `a` and `b`, creating one with
    /// no damping if the pair has none.
    pub fn add_stiffness(&mut self, a: usize, b: usize, kw: f64) {
        let couplings = &mut self.couplings;
        let index = self.pair_index.get_or_insert_with(|| {
            couplings
                .iter()
                .enumerate()
                .map(|(n, c)| ((c.a.min(c.b), c.a.max(c.b)), n))
                .collect()
        });
        let key = (a.min(b), a.max(b));
        let n = *index.entry(key).or_insert_with(|| {
            couplings.push(Coupling {
                a: key.0,
                b: key.1,
                kw: 0.0,
                cw: 0.0,
            });
            couplings.len() - 1
        });
        couplings[n].kw += kw;
    }

    /// Adds the stiffness bound `kw` to point `p`'s diagonal (a spring to a fixed anchor).
    pub fn diagonal(&mut self, p: usize, kw: f64) {
        self.diagonals.push((p, kw));
    }

    /// The couplings in the order they were added.
    pub fn couplings(&self) -> &[Coupling] {
        &self.couplings
    }

    /// The diagonal terms (point, stiffness bound) in the order they were added.
    pub fn diagonals(&self) -> &[(usize, f64)] {
        &self.diagonals
    }

    /// Splits into couplings and diagonal terms.
    pub(crate) fn into_parts(self) -> (Vec<Coupling>, Vec<(usize, f64)>) {
        (self.couplings, self.diagonals)
    }
}
