//! B-spline kernel: knot vectors and basis functions, the trivariate solid and the
//! faces of its parameter cube, fitting by collocation at the basis maxima, and the
//! exact volume.

// the core does no file or network I/O (clippy.toml)
#![deny(clippy::disallowed_methods, clippy::disallowed_types)]
pub mod face;
pub mod fit;
pub mod knots;
pub mod quadrature;
pub mod solid;
pub mod volume;

pub use face::Face;
pub use fit::{
    collocation_matrix, condition_number, fit_solid, solve_dense, Collocation, FitError, FitReport,
    LeastSquares,
};
pub use knots::{BasisDers, KnotError, KnotVector, MAX_DEGREE};
pub use quadrature::{gauss_legendre, gauss_legendre_10, integrate_adaptive, integrate_piecewise};
pub use solid::{BSplineSolid, SolidError};
pub use volume::VolumeIntegrator;
