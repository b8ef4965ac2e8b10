//! Fitting a B-spline solid to a fibre set through its CVSF (the paper's Eq. 4).

// The fit's errors carry their diagnosis (layer, fibre, CSV rows, the fold's place) by value;
// they are built at most once per fit, far from any hot path, so boxing them buys nothing.
#![allow(clippy::result_large_err)]
use serde::{Deserialize, Serialize};

use super::cvsf::{
    summarise_dets, unit_grid, Cvsf, CvsfError, CvsfMethod, DetCheck, DigitisedPoint,
    FoldDiagnosis, NoiseLevel, CHECK_GRID,
};
use super::fibre_set::FibreSet;
use super::smoothing::{choose_gcv, FibreSmoother, SmoothingChoice};
use crate::spline::{
    BSplineSolid, Collocation, FitError, FitReport, KnotVector, LeastSquares, SolidError,
};

/// Distance between the digitized points and the fitted solid at the points' parameters.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_cvsf, fit_residual, Cvsf};
/// use nalgebra::Vector3;
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let cvsf = Cvsf::new(&set).unwrap();
/// let (mut solid, _) = fit_cvsf(&cvsf, [4, 4, 4], [3, 3, 3]).unwrap();
/// // shift the solid by 1 mm: every digitized point is then 1 mm from it
/// let shift = Vector3::new(0.0, 0.0006, 0.0008);
/// for p in solid.points_mut() {
///     *p += shift;
/// }
/// let r = fit_residual(&solid, &cvsf.digitised_points(&set));
/// assert_eq!(r.points, 36);
/// assert!((r.rms - 1e-3).abs() < 1e-12 && (r.max - 1e-3).abs() < 1e-12);
/// assert!(r.max_row >= 2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitResidual {
    /// Number of digitized points.
    pub points: usize,
    /// Root-mean-square distance (m).
    pub rms: f64,
    /// Largest distance (m).
    pub max: f64,
    /// Source row of the point with the largest distance (0 if unknown).
    pub max_row: u64,
}

/// Error fitting a fibre set.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_fibre_set, ArchitectureFitError};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// // two control points along u cannot carry a cubic
/// let err = fit_fibre_set(&set, [2, 4, 4], [3, 3, 3]).unwrap_err();
/// assert!(matches!(err, ArchitectureFitError::Lattice { size: [2, 4, 4], .. }));
/// // the message says what failed, its sources why (printed once each by `error_chain`)
/// assert_eq!(err.to_string(), "fit: lattice [2, 4, 4] with degrees [3, 3, 3]");
/// let chain = myolattice::error_chain(&err);
/// assert!(chain.starts_with("fit: lattice [2, 4, 4] with degrees [3, 3, 3]: knot vector u"), "{chain}");
/// ```
#[derive(Debug, thiserror::Error)]
pub enum ArchitectureFitError {
    /// The CVSF could not be built.
    #[error(transparent)]
    Cvsf(#[from] CvsfError),
    /// The collocation solve failed.
    #[error("fit")]
    Fit(#[from] FitError),
    /// The CVSF folds; the diagnosis names the data around the fold.
    #[error("{0}")]
    CvsfFolds(Box<FoldDiagnosis>),
    /// Neither the interpolating nor the approximating fit gives a solid with det J > 0.
    #[error("fit: lattice {size:?} with degrees {degrees:?}: the fitted solid folds (det J = {relative_det:.3} x median at (u,v,w) = ({:.3}, {:.3}, {:.3}), nearest control point {nearest:?}) with the interpolating fit (Eq. 4) and with the approximating least-squares fit at every penalty tried ({penalties}); {advice}", .at[0], .at[1], .at[2])]
    SolidFolds {
        /// Lattice size.
        size: [usize; 3],
        /// Degrees.
        degrees: [usize; 3],
        /// Parameters of the worst sample (last fit tried).
        at: [f64; 3],
        /// det J there over the median det J.
        relative_det: f64,
        /// Lattice index of the nearest control point.
        nearest: [usize; 3],
        /// Penalties tried.
        penalties: String,
        /// What to do about it.
        advice: String,
    },
    /// Bad lattice size or degree.
    #[error("fit: lattice {size:?} with degrees {degrees:?}")]
    Lattice {
        /// Requested size.
        size: [usize; 3],
        /// Requested degrees.
        degrees: [usize; 3],
        /// Cause.
        source: SolidError,
    },
}

/// A fibre set fitted by a B-spline solid.
///
/// # Examples
/// ```
/// use myolattice::architecture::fit_fibre_set;
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let fit = fit_fibre_set(&set, [4, 4, 4], [3, 3, 3]).unwrap();
/// // an affine CVSF is reproduced exactly: the box's volume, no residual
/// assert!((fit.solid.volume() / (0.03 * 0.01 * 0.008) - 1.0).abs() < 1e-10);
/// assert_eq!(fit.residual.points, set.point_count());
/// assert!(fit.residual.max < 1e-12 && fit.report.max_sample_residual < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct FibreFit {
    /// The fitted solid.
    pub solid: BSplineSolid,
    /// The kernel's report (conditioning, sample residual).
    pub report: FitReport,
    /// Distance from every digitized point to the solid at that point's (ũ, ṽ, w̃).
    pub residual: FitResidual,
}

/// Samples the CVSF at the basis maxima of uniform clamped knot vectors of the
/// given lattice `size` and `degrees` and solves `q = B⁻¹ x`.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_cvsf, synthetic::PennateMuscle, Cvsf, ParametricVolume};
/// let set = PennateMuscle::default().digitise(&Default::default());
/// let cvsf = Cvsf::new(&set).unwrap();
/// let (solid, report) = fit_cvsf(&cvsf, [5, 5, 5], [3, 3, 3]).unwrap();
/// assert_eq!(solid.size(), [5, 5, 5]);
/// // the solid interpolates the CVSF at the collocation parameters (the basis maxima)
/// let g = [0, 1, 2].map(|a| solid.knots()[a].basis_maxima());
/// let (u, v, w) = (g[0][2], g[1][1], g[2][3]);
/// assert!((solid.eval(u, v, w) - cvsf.point(u, v, w)).norm() < 1e-12);
/// assert!(report.max_sample_residual < 1e-12);
/// ```
pub fn fit_cvsf(
    cvsf: &Cvsf,
    size: [usize; 3],
    degrees: [usize; 3],
) -> Result<(BSplineSolid, FitReport), ArchitectureFitError> {
    let knots = knots_of(size, degrees)?;
    let colloc = Collocation::new(&knots)?;
    let p = colloc.params().clone();
    // The CVSF is sampled slice by slice (one ũ at a time), far cheaper than point by point.
    let samples = cvsf.sample_grid(&p[0], &p[1], &p[2]);
    let idx = |params: &[f64], x: f64| {
        params
            .iter()
            .position(|&y| y == x)
            .expect("fit samples at the collocation parameters")
    };
    let (nu, nv) = (p[0].len(), p[1].len());
    let (solid, report) = colloc
        .fit_solid(|u, v, w| samples[idx(&p[0], u) + nu * (idx(&p[1], v) + nv * idx(&p[2], w))])?;
    Ok((solid, report))
}

/// Fit error of `solid` at digitized points.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_residual, Cvsf};
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let points = Cvsf::new(&set).unwrap().digitised_points(&set);
/// // the box itself as a solid, and the same box 2 mm longer along x
/// let exact = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(0.03, 0.01, 0.008));
/// assert!(fit_residual(&exact, &points).max < 1e-12);
/// let long = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(0.032, 0.01, 0.008));
/// // the point at ũ = 1 moves by 2 mm, the one at ũ = 0 not at all
/// assert!((fit_residual(&long, &points).max - 0.002).abs() < 1e-12);
/// ```
pub fn fit_residual(solid: &BSplineSolid, points: &[DigitisedPoint]) -> FitResidual {
    residual_of(solid, points, |i| points[i].point)
}

/// Builds the CVSF of `set`, fits a solid of the given lattice size and degrees,
/// and measures the fit error at every digitized point.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_fibre_set, synthetic::PennateMuscle};
/// let m = PennateMuscle::default();
/// let set = m.digitise(&Default::default());
/// let fit = fit_fibre_set(&set, [5, 5, 5], [3, 3, 3]).unwrap();
/// assert!(fit.residual.rms < 1e-3);
/// assert!((fit.solid.volume() - m.volume()).abs() < 0.02 * m.volume());
/// ```
pub fn fit_fibre_set(
    set: &FibreSet,
    size: [usize; 3],
    degrees: [usize; 3],
) -> Result<FibreFit, ArchitectureFitError> {
    let cvsf = Cvsf::new(set)?;
    let (solid, report) = fit_cvsf(&cvsf, size, degrees)?;
    let residual = fit_residual(&solid, &cvsf.digitised_points(set));
    Ok(FibreFit {
        solid,
        report,
        residual,
    })
}

/// How the noise level of the digitization is obtained.
///
/// # Examples
/// ```
/// use myolattice::architecture::{prepare_cvsf, CvsfMethod, FitOptions, NoiseOption};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// // Auto keeps the paper's interpolating CVSF when it does not fold
/// let auto = prepare_cvsf(&set, &FitOptions::default()).unwrap();
/// assert_eq!(auto.cvsf.method(), CvsfMethod::Interpolating);
/// // a known level always smooths, and is the lattice target
/// let opts = FitOptions { noise: NoiseOption::Known(1e-4), ..Default::default() };
/// let known = prepare_cvsf(&set, &opts).unwrap();
/// assert!(matches!(known.cvsf.method(), CvsfMethod::Smoothing(_)));
/// assert_eq!(known.noise_sd, 1e-4);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum NoiseOption {
    /// Use the interpolating CVSF (the paper's) when it passes the dense det J check;
    /// otherwise smooth with the noise level estimated by GCV.
    #[default]
    Auto,
    /// Always smooth, with the noise level estimated by GCV.
    Estimate,
    /// Always smooth, with this standard deviation per coordinate (m).
    Known(f64),
}

/// Options of [`fit_robust`] and [`fit_auto_lattice`].
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_robust, FitOptions, NoiseOption, CHECK_GRID};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let d = FitOptions::default();
/// assert_eq!((d.noise, d.check_grid, d.condition_limit), (NoiseOption::Auto, CHECK_GRID, 1e6));
/// // a coarser det J check of the CVSF
/// let fit = fit_robust(&set, [4, 4, 4], [3, 3, 3], &FitOptions { check_grid: 9, ..d }).unwrap();
/// assert_eq!(fit.prepared.check.grid, 9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Noise level.
    pub noise: NoiseOption,
    /// Samples per axis of the dense det J check of the CVSF.
    pub check_grid: usize,
    /// Largest accepted condition number of the fit (product over the axes).
    pub condition_limit: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            noise: NoiseOption::Auto,
            check_grid: CHECK_GRID,
            condition_limit: 1e6,
        }
    }
}

/// How the solid was fitted to the CVSF.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_robust, FitOptions, SolidMethod};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// // the interpolating fit of a box does not fold, so no least-squares fallback is needed
/// let fit = fit_robust(&set, [4, 4, 4], [3, 3, 3], &FitOptions::default()).unwrap();
/// assert_eq!(fit.fit.method, SolidMethod::Interpolating);
/// assert!(!matches!(fit.fit.method, SolidMethod::LeastSquares { .. }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolidMethod {
    /// Interpolation at the basis maxima (the paper's Eq. 4).
    Interpolating,
    /// Least squares on a denser grid with a smoothness penalty ([`LeastSquares`]).
    LeastSquares {
        /// Samples per axis.
        samples: [usize; 3],
        /// Penalty weight μ (dimensionless).
        penalty: f64,
    },
}

/// The CVSF chosen for a fibre set, with its checks and the noise level.
///
/// # Examples
/// ```
/// use myolattice::architecture::{prepare_cvsf, CvsfMethod, FitOptions};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let p = prepare_cvsf(&set, &FitOptions::default()).unwrap();
/// assert!(p.check.valid() && p.fold.is_none() && p.interpolating_fold.is_none());
/// assert_eq!(p.cvsf.method(), CvsfMethod::Interpolating);
/// assert_eq!(p.noise_estimate.points, set.point_count());
/// // straight, evenly spaced fibres: no noise to speak of
/// assert!(p.noise_sd < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct PreparedCvsf {
    /// The CVSF used.
    pub cvsf: Cvsf,
    /// Its dense det J check (valid unless `fold` is set).
    pub check: DetCheck,
    /// The check of the interpolating CVSF when it was tried and folded.
    pub interpolating_fold: Option<Box<FoldDiagnosis>>,
    /// Where the smoothing CVSF itself folds, if it does. [`fit_prepared`] then uses only the
    /// approximating fit, keeps its solid only if that passes the dense det J check, and
    /// otherwise returns this diagnosis ([`ArchitectureFitError::CvsfFolds`]).
    pub fold: Option<Box<FoldDiagnosis>>,
    /// Noise estimates (always computed, for the report).
    pub noise_estimate: NoiseEstimate,
    /// Noise SD per coordinate used as the target of `--lattice auto` (m).
    pub noise_sd: f64,
    /// Human-readable notes on the choices made.
    pub notes: Vec<String>,
}

/// A fitted solid with its diagnostics.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_prepared, prepare_cvsf, FitOptions};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let prep = prepare_cvsf(&set, &FitOptions::default()).unwrap();
/// let f = fit_prepared(&prep, &set, [4, 4, 5], [3, 3, 3]).unwrap();
/// assert!(f.check.valid());
/// assert_eq!(f.solid.size(), [4, 4, 5]);
/// // the interpolating CVSF passes through the points: both residuals agree
/// assert!((f.residual.rms - f.cvsf_residual.rms).abs() < 1e-12 && f.residual.max < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct SolidFit {
    /// The solid (det J > 0 on the dense check).
    pub solid: BSplineSolid,
    /// How it was fitted.
    pub method: SolidMethod,
    /// Kernel report (conditioning, sample residual).
    pub report: FitReport,
    /// Distance from every digitized point to the solid.
    pub residual: FitResidual,
    /// Distance from the CVSF to the solid at the digitized points' parameters.
    pub cvsf_residual: FitResidual,
    /// Dense det J check of the solid.
    pub check: DetCheck,
    /// Notes (e.g. why the approximating fit was used).
    pub notes: Vec<String>,
}

/// Noise estimates of a fibre set.
///
/// # Examples
/// ```
/// use myolattice::architecture::NoiseEstimate;
/// // the difference-based estimate wins; without any, the estimate is 0
/// let e = NoiseEstimate { difference_sd: Some(2e-4), gcv: None, points: 100 };
/// assert_eq!(e.sd(), 2e-4);
/// assert_eq!(NoiseEstimate { difference_sd: None, gcv: None, points: 0 }.sd(), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseEstimate {
    /// Difference-based estimate (Gasser, Sroka & Jennen-Steinmetz 1986), SD per coordinate (m):
    /// the one used.
    pub difference_sd: Option<f64>,
    /// GCV of the along-fibre smoothing splines (pooled λ), SD per coordinate (m): reported only,
    /// since clustered points (near-replicates) drive GCV towards interpolation.
    pub gcv: Option<SmoothingChoice>,
    /// Number of points.
    pub points: usize,
}

impl NoiseEstimate {
    /// The estimate used (difference-based, else GCV, else 0).
    pub fn sd(&self) -> f64 {
        self.difference_sd
            .or(self.gcv.map(|g| g.noise_sd))
            .unwrap_or(0.0)
    }
}

/// Estimates the digitization noise of `set` (pooled over all fibres).
///
/// # Examples
/// ```
/// use myolattice::architecture::{estimate_noise, synthetic::{DigitiseOptions, PennateMuscle}};
/// let set = PennateMuscle::default().digitise(&DigitiseOptions { noise_sd: 3e-4, ..Default::default() });
/// let c = estimate_noise(&set);
/// assert!((c.sd() / 3e-4 - 1.0).abs() < 0.3, "{}", c.sd());
/// ```
pub fn estimate_noise(set: &FibreSet) -> NoiseEstimate {
    let smoothers: Vec<FibreSmoother> = set
        .layers
        .iter()
        .flat_map(|l| &l.fibres)
        .filter_map(|f| {
            let mut pts: Vec<nalgebra::Vector3<f64>> = Vec::with_capacity(f.points.len());
            for p in &f.points {
                if pts
                    .last()
                    .is_none_or(|q| (p - q).norm() > super::fibre_set::COINCIDENT_TOLERANCE)
                {
                    pts.push(*p);
                }
            }
            FibreSmoother::new(&pts)
        })
        .collect();
    NoiseEstimate {
        difference_sd: super::smoothing::estimate_noise_differences(
            set.layers
                .iter()
                .flat_map(|l| &l.fibres)
                .map(|f| f.points.as_slice()),
        )
        .map(|x| x.0),
        gcv: choose_gcv(&smoothers),
        points: set.point_count(),
    }
}

/// Chooses and checks the CVSF of `set` (see [`NoiseOption`]).
///
/// # Failures
/// [`ArchitectureFitError::CvsfFolds`] when the CVSF that would be used folds, naming
/// the layer, fibre and rows around the fold; [`ArchitectureFitError::Cvsf`] for bad data.
///
/// # Examples
/// ```
/// use myolattice::architecture::{prepare_cvsf, synthetic::{DigitiseOptions, PennateMuscle}, CvsfMethod, FitOptions, NoiseOption};
/// let set = PennateMuscle::default().digitise(&DigitiseOptions { noise_sd: 3e-4, ..Default::default() });
/// let opts = FitOptions { noise: NoiseOption::Estimate, check_grid: 9, ..Default::default() };
/// let p = prepare_cvsf(&set, &opts).unwrap();
/// assert!(matches!(p.cvsf.method(), CvsfMethod::Smoothing(_)));
/// assert!(p.check.valid() && p.fold.is_none());
/// // the lattice target is the estimated noise, here near the true 0.3 mm
/// assert!((p.noise_sd / 3e-4 - 1.0).abs() < 0.3, "{}", p.noise_sd);
/// ```
pub fn prepare_cvsf(
    set: &FibreSet,
    opts: &FitOptions,
) -> Result<PreparedCvsf, ArchitectureFitError> {
    let estimate = estimate_noise(set);
    let mut notes = Vec::new();
    notes.push(format!(
        "noise estimate per coordinate: {} (differences of neighbouring points), GCV {} (from {} points)",
        estimate
            .difference_sd
            .map(|x| format!("{:.4} mm", x * 1e3))
            .unwrap_or("n/a".into()),
        estimate
            .gcv
            .map(|x| format!("{:.4} mm", x.noise_sd * 1e3))
            .unwrap_or("n/a".into()),
        estimate.points
    ));
    let est_sd = estimate.sd();
    let mut interpolating_fold = None;
    let level = match opts.noise {
        NoiseOption::Known(sd) => {
            notes.push(format!("noise given: {:.4} mm per coordinate", sd * 1e3));
            NoiseLevel::Known(sd)
        }
        NoiseOption::Estimate => NoiseLevel::Known(est_sd),
        NoiseOption::Auto => {
            let tried = Cvsf::new(set);
            match tried {
                Ok(cvsf) => {
                    let check = cvsf.check_det(opts.check_grid);
                    if check.valid() {
                        notes.push(format!(
                            "interpolating CVSF (not-a-knot cubics) is valid: min det J {:.3} x median on {n}^3 samples",
                            check.min_relative,
                            n = check.grid
                        ));
                        return Ok(PreparedCvsf {
                            cvsf,
                            check,
                            interpolating_fold: None,
                            fold: None,
                            noise_estimate: estimate,
                            noise_sd: est_sd,
                            notes,
                        });
                    }
                    let d = cvsf.diagnose(set, &check, "the interpolating CVSF");
                    notes.push(format!(
                        "{d}; switching to the smoothing CVSF with the estimated noise"
                    ));
                    interpolating_fold = Some(Box::new(d));
                }
                Err(CvsfError::FibreSet(e)) => {
                    notes.push(format!(
                        "interpolating CVSF refused ({e}); switching to the smoothing CVSF, which merges close points"
                    ));
                }
                Err(e) => return Err(e.into()),
            }
            NoiseLevel::Known(est_sd)
        }
    };
    let cvsf = Cvsf::smoothed(set, level)?;
    let dets = cvsf.det_grid(opts.check_grid);
    let check = summarise_dets(&dets, opts.check_grid.max(2));
    let CvsfMethod::Smoothing(choice) = cvsf.method() else {
        unreachable!("smoothed CVSF")
    };
    notes.push(format!(
        "smoothing CVSF: noise {:.4} mm, points closer than {:.4} mm merged, smoothing parameter along fibres {:.3e} ({:.1} effective parameters over {} fibres), across fibres {:.3e}, across layers {:.3e}, then PCHIP; min det J {:.3} x median on {n}^3 samples",
        choice.noise_sd * 1e3,
        2e3 * choice.noise_sd,
        choice.lambda,
        choice.effective_parameters,
        set.fibre_count(),
        cvsf.across_lambda()[0],
        cvsf.across_lambda()[1],
        check.min_relative,
        n = check.grid
    ));
    let fold = (!check.valid()).then(|| Box::new(cvsf.diagnose(set, &check, "the smoothing CVSF")));
    if let Some(d) = &fold {
        if !boundary_fold(&dets, check.grid) {
            return Err(ArchitectureFitError::CvsfFolds(d.clone()));
        }
        notes.push(format!(
            "{d}; the fold is confined to the faces of the parameter cube (where the smoothed fibre ends \
             and the boundary fibres carry the whole noise): trying the approximating fit, whose solid is kept \
             only if det J > 0 on the dense check"
        ));
    }
    Ok(PreparedCvsf {
        cvsf,
        check,
        interpolating_fold,
        fold,
        noise_estimate: estimate,
        noise_sd: choice.noise_sd,
        notes,
    })
}

/// Largest fraction of the dense check grid on which a fold of the smoothing CVSF confined
/// to the faces of the parameter cube is left to the approximating fit.
pub const BOUNDARY_FOLD_LIMIT: f64 = 0.01;

/// Whether the det J ≤ 0 samples of an `n³` check grid (index `i + n·(j + n·k)`) all lie
/// on the faces of the cube and make up at most [`BOUNDARY_FOLD_LIMIT`] of it: a local
/// defect at a thin corner or along a noisy boundary fibre, which a least-squares solid
/// with a smoothness penalty can bridge. A fold inside the cube (e.g. a fibre digitized
/// backwards) is a fault of the data and is refused.
fn boundary_fold(dets: &[f64], n: usize) -> bool {
    let on_face = |i: usize| i == 0 || i + 1 == n;
    let mut folded = 0usize;
    for (idx, d) in dets.iter().enumerate() {
        if !(*d > 0.0) {
            folded += 1;
            let (i, j, k) = (idx % n, (idx / n) % n, idx / (n * n));
            if !(on_face(i) || on_face(j) || on_face(k)) {
                return false;
            }
        }
    }
    (folded as f64) <= BOUNDARY_FOLD_LIMIT * dets.len() as f64
}

/// Dense det J check of a solid: a uniform grid (both ends included) with at least
/// 4 samples per knot span and `min_grid` samples per axis.
///
/// # Examples
/// ```
/// use myolattice::architecture::solid_det_check;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let mut b = BSplineSolid::from_box([5, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(0.04, 0.02, 0.01));
/// let c = solid_det_check(&b, 9);
/// assert!(c.valid() && (c.min_relative - 1.0).abs() < 1e-9); // a box: det J constant
/// assert!(c.grid >= 9);
/// // mirrored in x: det J < 0 everywhere
/// for p in b.points_mut() {
///     p.x = -p.x;
/// }
/// assert_eq!(solid_det_check(&b, 9).folded_fraction, 1.0);
/// ```
pub fn solid_det_check(solid: &BSplineSolid, min_grid: usize) -> DetCheck {
    let spans = (0..3)
        .map(|a| solid.knots()[a].distinct_breakpoints().len() - 1)
        .max()
        .unwrap_or(1);
    let n = min_grid.max(4 * spans + 1);
    let g = unit_grid(n);
    let mut dets = Vec::with_capacity(n * n * n);
    for &w in &g {
        for &v in &g {
            for &u in &g {
                dets.push(solid.eval_jacobian(u, v, w).1.determinant());
            }
        }
    }
    summarise_dets(&dets, n)
}

fn residual_of(
    solid: &BSplineSolid,
    points: &[DigitisedPoint],
    reference: impl Fn(usize) -> nalgebra::Vector3<f64>,
) -> FitResidual {
    let mut sum = 0.0;
    let mut max = 0.0;
    let mut max_row = 0;
    for (i, d) in points.iter().enumerate() {
        let [u, v, w] = d.params;
        let e = (solid.eval(u, v, w) - reference(i)).norm();
        sum += e * e;
        if e > max {
            max = e;
            max_row = d.row;
        }
    }
    FitResidual {
        points: points.len(),
        rms: if points.is_empty() {
            0.0
        } else {
            (sum / points.len() as f64).sqrt()
        },
        max,
        max_row,
    }
}

/// The CVSF's value at every digitized point's parameters (the point itself for the
/// interpolating CVSF, its smoothed position otherwise), in the order of
/// [`Cvsf::digitised_points`].
///
/// # Examples
/// ```
/// use myolattice::architecture::{cvsf_at_points, synthetic::PennateMuscle, Cvsf, NoiseLevel};
/// let set = PennateMuscle::default().digitise(&Default::default());
/// let exact = Cvsf::new(&set).unwrap();
/// let points = exact.digitised_points(&set);
/// // the interpolating CVSF returns the points themselves
/// let at = cvsf_at_points(&exact, &set);
/// assert!(at.iter().zip(&points).all(|(a, d)| (a - d.point).norm() < 1e-12));
/// // the smoothing one moves them by about the noise (0.2 mm by default)
/// let smooth = Cvsf::smoothed(&set, NoiseLevel::Known(2e-4)).unwrap();
/// let moved = cvsf_at_points(&smooth, &set);
/// let rms = (moved.iter().zip(&points).map(|(a, d)| (a - d.point).norm_squared()).sum::<f64>() / points.len() as f64).sqrt();
/// assert!(rms > 0.0 && rms < 1e-3, "{rms}");
/// ```
pub fn cvsf_at_points(cvsf: &Cvsf, set: &FibreSet) -> Vec<nalgebra::Vector3<f64>> {
    let mut out = Vec::with_capacity(set.point_count());
    for k in 0..cvsf.layer_count() {
        let layer = &set.layers[cvsf.layer_source(k)];
        for (j, fib) in layer.fibres.iter().enumerate() {
            for i in 0..fib.points.len() {
                out.push(cvsf.fibre(k, j).node_point(cvsf.node_of(k, j, i)));
            }
        }
    }
    out
}

/// Penalty weights tried by the approximating fit, in order.
pub const LS_PENALTIES: [f64; 5] = [1e-4, 1e-3, 1e-2, 1e-1, 1.0];

fn knots_of(
    size: [usize; 3],
    degrees: [usize; 3],
) -> Result<[KnotVector; 3], ArchitectureFitError> {
    let mut knots = Vec::with_capacity(3);
    for a in 0..3 {
        let kv = KnotVector::try_uniform(size[a], degrees[a]).map_err(|source| {
            ArchitectureFitError::Lattice {
                size,
                degrees,
                source: SolidError::Knots {
                    axis: ['u', 'v', 'w'][a],
                    source,
                },
            }
        })?;
        knots.push(kv);
    }
    Ok(knots.try_into().expect("three axes"))
}

/// Fits a solid to a prepared CVSF: the interpolating fit (Eq. 4) if its solid has
/// det J > 0 on the dense check, else the approximating least-squares fit (3 samples
/// per control point and axis) with the smallest penalty of [`LS_PENALTIES`] that gives
/// a valid solid.
///
/// # Failures
/// [`ArchitectureFitError::SolidFolds`] naming where the last solid tried folds.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_prepared, prepare_cvsf, synthetic::PennateMuscle, FitOptions};
/// let m = PennateMuscle::default();
/// let set = m.digitise(&Default::default());
/// // one prepared CVSF serves several lattices
/// let prep = prepare_cvsf(&set, &FitOptions { check_grid: 9, ..Default::default() }).unwrap();
/// let small = fit_prepared(&prep, &set, [4, 4, 4], [3, 3, 3]).unwrap();
/// let large = fit_prepared(&prep, &set, [7, 6, 6], [3, 3, 3]).unwrap();
/// assert!(small.check.valid() && large.check.valid());
/// // more control points follow the CVSF more closely
/// assert!(large.cvsf_residual.rms <= small.cvsf_residual.rms);
/// ```
pub fn fit_prepared(
    prep: &PreparedCvsf,
    set: &FibreSet,
    size: [usize; 3],
    degrees: [usize; 3],
) -> Result<SolidFit, ArchitectureFitError> {
    let cvsf = &prep.cvsf;
    let points = cvsf.digitised_points(set);
    let reference = cvsf_at_points(cvsf, set);
    let knots = knots_of(size, degrees)?;
    let mut notes = Vec::new();
    let (solid, report) = fit_cvsf(cvsf, size, degrees)?;
    let check = solid_det_check(&solid, CHECK_GRID);
    let interpolating_ok = check.valid() && prep.fold.is_none();
    let finish = |solid: BSplineSolid, report, method, check, notes| SolidFit {
        residual: fit_residual(&solid, &points),
        cvsf_residual: residual_of(&solid, &points, |i| reference[i]),
        solid,
        method,
        report,
        check,
        notes,
    };
    if interpolating_ok {
        return Ok(finish(
            solid,
            report,
            SolidMethod::Interpolating,
            check,
            notes,
        ));
    }
    if prep.fold.is_some() {
        notes.push(
            "the smoothing CVSF folds locally: using the approximating least-squares fit (not Eq. 4, which reproduces the CVSF at the faces and corners)"
                .to_string(),
        );
    } else {
        notes.push(format!(
            "the interpolating fit (Eq. 4) folds (det J = {:.3} x median at (u,v,w) = ({:.3}, {:.3}, {:.3})); using the approximating least-squares fit",
            check.min_relative, check.at[0], check.at[1], check.at[2]
        ));
    }
    let samples = [0, 1, 2].map(|a| 3 * size[a] + 1);
    let grid = {
        let g = [0, 1, 2].map(|a| unit_grid(samples[a]));
        cvsf.sample_grid(&g[0], &g[1], &g[2])
    };
    let mut last = check;
    for &mu in &LS_PENALTIES {
        let ls = LeastSquares::new(&knots, samples, mu)?;
        let (solid, report) = ls.fit_samples(&grid)?;
        let check = solid_det_check(&solid, CHECK_GRID);
        if check.valid() {
            notes.push(format!(
                "approximating fit: {}x{}x{} samples, penalty {mu:e}: min det J {:.3} x median",
                samples[0], samples[1], samples[2], check.min_relative
            ));
            return Ok(finish(
                solid,
                report,
                SolidMethod::LeastSquares {
                    samples,
                    penalty: mu,
                },
                check,
                notes,
            ));
        }
        last = check;
    }
    if let Some(d) = &prep.fold {
        return Err(ArchitectureFitError::CvsfFolds(d.clone()));
    }
    let nearest = [0, 1, 2].map(|a| {
        let g = knots[a].greville();
        g.iter()
            .enumerate()
            .min_by(|x, y| {
                (x.1 - last.at[a])
                    .abs()
                    .total_cmp(&(y.1 - last.at[a]).abs())
            })
            .map(|x| x.0)
            .unwrap_or(0)
    });
    Err(ArchitectureFitError::SolidFolds {
        size,
        degrees,
        at: last.at,
        relative_det: last.min_relative,
        nearest,
        penalties: LS_PENALTIES.map(|m| format!("{m:e}")).join(", "),
        advice: format!(
            "the CVSF itself is valid (min det J {:.3} x median) but this lattice cannot follow it there: \
             try a smaller lattice, a lower degree, or --lattice auto",
            prep.check.min_relative
        ),
    })
}

/// A fibre set fitted with the checks of [`prepare_cvsf`] and [`fit_prepared`].
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_robust, CvsfMethod, FitOptions, SolidMethod};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let r = fit_robust(&set, [4, 4, 4], [3, 3, 3], &FitOptions::default()).unwrap();
/// assert_eq!(r.prepared.cvsf.method(), CvsfMethod::Interpolating);
/// assert_eq!(r.fit.method, SolidMethod::Interpolating);
/// assert!((r.fit.solid.volume() / (0.03 * 0.01 * 0.008) - 1.0).abs() < 1e-10);
/// ```
#[derive(Debug, Clone)]
pub struct RobustFit {
    /// The CVSF and its checks.
    pub prepared: PreparedCvsf,
    /// The solid and its checks.
    pub fit: SolidFit,
}

/// Builds and checks the CVSF, then fits and checks the solid.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_robust, synthetic::PennateMuscle, FitOptions};
/// let m = PennateMuscle::default();
/// let set = m.digitise(&Default::default());
/// let fit = fit_robust(&set, [5, 5, 5], [3, 3, 3], &FitOptions::default()).unwrap();
/// assert!(fit.fit.check.valid());
/// assert!((fit.fit.solid.volume() - m.volume()).abs() < 0.02 * m.volume());
/// ```
pub fn fit_robust(
    set: &FibreSet,
    size: [usize; 3],
    degrees: [usize; 3],
    opts: &FitOptions,
) -> Result<RobustFit, ArchitectureFitError> {
    let prepared = prepare_cvsf(set, opts)?;
    let fit = fit_prepared(&prepared, set, size, degrees)?;
    Ok(RobustFit { prepared, fit })
}

/// One lattice tried by [`fit_auto_lattice`].
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_auto_lattice, FitOptions};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let (_, trials) = fit_auto_lattice(&set, [3, 3, 3], &FitOptions::default()).unwrap();
/// let t = &trials[0];
/// // the smallest cubic lattice reproduces the box: accepted at once
/// assert_eq!(t.size, [4, 4, 4]);
/// assert!(t.rejected.is_empty() && !t.approximating);
/// assert!(t.rms.unwrap() < 1e-9 && t.condition_number.unwrap() >= 1.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeTrial {
    /// Lattice size.
    pub size: [usize; 3],
    /// RMS distance between the solid and the CVSF at the digitized points (m), if fitted.
    pub rms: Option<f64>,
    /// Condition number, if fitted.
    pub condition_number: Option<f64>,
    /// Whether the approximating fit was needed.
    pub approximating: bool,
    /// Why it was not accepted (empty if accepted).
    pub rejected: String,
}

/// Largest lattice size per axis tried by [`fit_auto_lattice`].
pub const AUTO_MAX: [usize; 3] = [10, 12, 12];

/// Picks the smallest lattice (fewest control points, then the least elongated) whose
/// solid is valid, whose RMS distance to the CVSF at the digitized points is at most the
/// noise level (√3·σ, the RMS length of the noise vector; at least 1 µm), and whose
/// condition number is at most `opts.condition_limit`. Sizes run from `degree + 1`
/// (at least 4) to [`AUTO_MAX`]. If none qualifies, the valid lattice with the lowest
/// RMS is returned and its trial says so.
///
/// # Failures
/// As [`prepare_cvsf`]; [`ArchitectureFitError::SolidFolds`] if no lattice gives a valid solid.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fit_auto_lattice, FitOptions};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let (fit, trials) = fit_auto_lattice(&set, [3, 3, 2], &FitOptions::default()).unwrap();
/// // sizes start at degree + 1, at least 4: an affine CVSF needs no more
/// assert_eq!(trials.len(), 1);
/// assert_eq!(fit.fit.solid.size(), [4, 4, 4]);
/// assert!(fit.fit.cvsf_residual.rms < 1e-9);
/// ```
pub fn fit_auto_lattice(
    set: &FibreSet,
    degrees: [usize; 3],
    opts: &FitOptions,
) -> Result<(RobustFit, Vec<LatticeTrial>), ArchitectureFitError> {
    let prepared = prepare_cvsf(set, opts)?;
    let target = (3f64.sqrt() * prepared.noise_sd).max(1e-6);
    let lo = [0, 1, 2].map(|a| (degrees[a] + 1).max(4));
    let mut sizes = Vec::new();
    for nu in lo[0]..=AUTO_MAX[0].max(lo[0]) {
        for nv in lo[1]..=AUTO_MAX[1].max(lo[1]) {
            for nw in lo[2]..=AUTO_MAX[2].max(lo[2]) {
                sizes.push([nu, nv, nw]);
            }
        }
    }
    sizes.sort_by_key(|s| {
        let (mx, mn) = (s.iter().max().unwrap(), s.iter().min().unwrap());
        (s[0] * s[1] * s[2], mx - mn, s[0], s[1])
    });
    let mut trials = Vec::new();
    let mut best: Option<SolidFit> = None;
    let mut last_err = None;
    for size in sizes {
        match fit_prepared(&prepared, set, size, degrees) {
            Ok(fit) => {
                let rms = fit.cvsf_residual.rms;
                let cond = fit.report.condition_number;
                let mut rejected = String::new();
                if rms > target {
                    rejected = format!("RMS {:.4} mm > target {:.4} mm", rms * 1e3, target * 1e3);
                } else if cond > opts.condition_limit {
                    rejected = format!(
                        "condition number {cond:.3e} > limit {:.1e}",
                        opts.condition_limit
                    );
                }
                trials.push(LatticeTrial {
                    size,
                    rms: Some(rms),
                    condition_number: Some(cond),
                    approximating: matches!(fit.method, SolidMethod::LeastSquares { .. }),
                    rejected: rejected.clone(),
                });
                if rejected.is_empty() {
                    return Ok((RobustFit { prepared, fit }, trials));
                }
                if cond <= opts.condition_limit
                    && best.as_ref().is_none_or(|b| rms < b.cvsf_residual.rms)
                {
                    best = Some(fit);
                }
            }
            Err(e) => {
                trials.push(LatticeTrial {
                    size,
                    rms: None,
                    condition_number: None,
                    approximating: true,
                    rejected: e.to_string(),
                });
                last_err = Some(e);
            }
        }
    }
    match best {
        Some(mut fit) => {
            fit.notes.push(format!(
                "no lattice up to {:?} reached the target RMS {:.4} mm; using the one with the lowest RMS",
                AUTO_MAX,
                target * 1e3
            ));
            if let Some(t) = trials.iter_mut().find(|t| t.size == fit.solid.size()) {
                t.rejected += " (chosen: lowest RMS)";
            }
            Ok((RobustFit { prepared, fit }, trials))
        }
        None => Err(last_err.expect("at least one lattice tried")),
    }
}
