//! Fitting a B-spline solid to a fibre set through its CVSF (the paper's Eq. 4).

use serde::{Deserialize, Serialize};

use super::cvsf::{Cvsf, CvsfError, DigitisedPoint};
use super::fibre_set::FibreSet;
use crate::spline::{BSplineSolid, Collocation, FitError, FitReport, KnotVector, SolidError};

/// Distance between the digitized points and the fitted solid at the points' parameters.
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
#[derive(Debug, thiserror::Error)]
pub enum ArchitectureFitError {
    /// The CVSF could not be built.
    #[error(transparent)]
    Cvsf(#[from] CvsfError),
    /// The collocation solve failed.
    #[error("fit: {0}")]
    Fit(#[from] FitError),
    /// Bad lattice size or degree.
    #[error("fit: lattice {size:?} with degrees {degrees:?}: {source}")]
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
pub fn fit_cvsf(
    cvsf: &Cvsf,
    size: [usize; 3],
    degrees: [usize; 3],
) -> Result<(BSplineSolid, FitReport), ArchitectureFitError> {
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
    let knots: [KnotVector; 3] = knots.try_into().expect("three axes");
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
pub fn fit_residual(solid: &BSplineSolid, points: &[DigitisedPoint]) -> FitResidual {
    let mut sum = 0.0;
    let mut max = 0.0;
    let mut max_row = 0;
    for d in points {
        let [u, v, w] = d.params;
        let e = (solid.eval(u, v, w) - d.point).norm();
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
