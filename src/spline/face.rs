//! The faces of the parameter cube `[0,1]³`.

use serde::{Deserialize, Serialize};

/// A face of the parameter cube.
///
/// # Examples
/// ```
/// use myolattice::spline::Face;
/// assert_eq!((Face::V1.axis(), Face::V1.side()), (1, 1.0));
/// assert_eq!(Face::W1.layer([4, 5, 6]), 5);
/// assert_eq!(Face::U0.layer([4, 5, 6]), 0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Face {
    /// u = 0 (fibre start).
    U0,
    /// u = 1 (fibre end).
    U1,
    /// v = 0.
    V0,
    /// v = 1.
    V1,
    /// w = 0.
    W0,
    /// w = 1.
    W1,
}

impl Face {
    /// The axis (0 = u, 1 = v, 2 = w) this face is normal to.
    pub fn axis(self) -> usize {
        match self {
            Face::U0 | Face::U1 => 0,
            Face::V0 | Face::V1 => 1,
            Face::W0 | Face::W1 => 2,
        }
    }
    /// The parameter value (0 or 1) of this face.
    pub fn side(self) -> f64 {
        match self {
            Face::U0 | Face::V0 | Face::W0 => 0.0,
            _ => 1.0,
        }
    }
    /// Lattice index along [`Face::axis`] of the face's control points for `size`.
    pub fn layer(self, size: [usize; 3]) -> usize {
        if self.side() == 0.0 {
            0
        } else {
            size[self.axis()] - 1
        }
    }
}
