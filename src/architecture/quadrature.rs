//! Adaptive Gauss–Legendre quadrature, under the names the architecture layer uses: the
//! spline core's integrator ([`crate::spline::quadrature`]), so the crate has one.

pub use crate::spline::quadrature::{gauss_legendre_10, integrate_piecewise as integrate_adaptive};
