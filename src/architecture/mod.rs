//! Fibre architecture (§4 of the paper): from digitized fibre sets to a fitted
//! B-spline solid whose iso-parametric u-curves are the muscle's fibres, and the
//! measurements taken on them.
//!
//! - [`FibreSet`]: digitized fibres read from CSV (`layer,fibre,point,x,y,z[,region]`),
//!   errors name the row ([`FibreSetError`]).
//! - [`Cvsf`]: the continuous volume sampling function on `[0,1]³` that
//!   interpolates every digitized point (construction documented there).
//! - [`fit_fibre_set`]: samples the CVSF at the collocation parameters and solves
//!   for the control points; [`FitResidual`] gives the fit error (RMS, max).
//! - [`streamline`], [`fibre_length`], [`pennation`], [`sobol_seeds`],
//!   [`measure_fibres`]: fibres as u-curves, their lengths (adaptive
//!   Gauss–Legendre, 1e-9 relative) and pennation angles at both ends.
//! - [`synthetic`]: an analytic pennate muscle with known answers (tests);
//!   [`soleus`]: the synthesised human soleus behind the bundled model.

// the core does no file or network I/O (clippy.toml)
#![deny(clippy::disallowed_methods, clippy::disallowed_types)]
mod cubic;
mod cvsf;
mod fibre_set;
mod fit;
mod measure;
pub mod parametric;
mod quadrature;
mod smoothing;
pub mod soleus;
pub mod synthetic;

pub use cubic::CubicSpline3;
pub use cvsf::{
    summarise_dets, unit_grid, Cvsf, CvsfError, CvsfMethod, CvsfSlice, DetCheck, DigitisedPoint,
    FibreCurve, FoldDiagnosis, NoiseLevel, ParametricVolume, CHECK_GRID,
};
pub use fibre_set::{
    Fibre, FibreSet, FibreSetError, Layer, LengthUnit, UnknownLengthUnit, COINCIDENT_TOLERANCE,
    DEFAULT_REGION,
};
pub use fit::{
    cvsf_at_points, estimate_noise, fit_auto_lattice, fit_cvsf, fit_fibre_set, fit_prepared,
    fit_residual, fit_robust, prepare_cvsf, solid_det_check, ArchitectureFitError, FibreFit,
    FitOptions, FitResidual, LatticeTrial, NoiseEstimate, NoiseOption, PreparedCvsf, RobustFit,
    SolidFit, SolidMethod, AUTO_MAX, BOUNDARY_FOLD_LIMIT, LS_PENALTIES,
};
pub use measure::{
    angle_to_plane, fibre_length, fibre_length_tol, measure_fibres, pennation, sobol_seeds,
    streamline, FibreEnd, FibreMeasure, FibreSummary, MeasureError, Stats, LENGTH_REL_TOL,
};
pub use quadrature::{gauss_legendre_10, integrate_adaptive};
pub use smoothing::{
    choose_across, choose_gcv, choose_known_noise, estimate_noise_differences, FibreSmoother,
    NodeSmoother, SmoothingChoice,
};
