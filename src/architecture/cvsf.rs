//! The continuous volume sampling function (CVSF, §4.1 of the paper).
//!
//! # Construction
//!
//! The CVSF maps `(ũ, ṽ, w̃) ∈ [0,1]³` to a point of the muscle and interpolates
//! every digitized point. It is built in three nested steps, each a C²
//! interpolating cubic spline ([`CubicSpline3`], not-a-knot ends):
//!
//! 1. **Along each fibre (ũ).** The fibre's points are interpolated by a cubic
//!    spline in the chord-length parameter `t` (cumulative distance between
//!    consecutive points). Its arc length `s(t)` is integrated with adaptive
//!    Gauss–Legendre quadrature and the curve is re-parametrised by normalised
//!    arc length `ũ = s/L` (`L` the fibre's length): `X(ũ)` is found by Newton's
//!    method on `s(t) = ũL`, safeguarded by bisection. `dX/dũ = L·X'(t)/|X'(t)|`.
//!    Every fibre, whatever its number of points, thus starts at `ũ = 0` and ends
//!    at `ũ = 1`, and point `i` sits at `ũᵢ = s(tᵢ)/L`.
//! 2. **Across the fibres of a layer (ṽ).** Fibre `j` of a layer gets the fixed
//!    parameter `ṽⱼ`: the cumulative mean distance between neighbouring fibres
//!    (averaged over 33 values of ũ), normalised to `[0,1]` (centripetal choices
//!    are not needed: fibres of a layer are roughly parallel). At a given `ũ`
//!    the fibres' points `Xⱼ(ũ)` are interpolated in ṽ by a cubic spline over the
//!    nodes `ṽⱼ`. Layers may have different numbers of fibres.
//! 3. **Across layers (w̃).** Layer `k` gets `w̃ₖ`, the cumulative mean distance
//!    between neighbouring layer surfaces (averaged over a 33×33 grid of (ũ,ṽ)),
//!    normalised. At `(ũ,ṽ)` the layer surfaces `Sₖ(ũ,ṽ)` are interpolated in w̃
//!    by a cubic spline over the `w̃ₖ`.
//!
//! Each step is linear in the values it interpolates with weights that are C² in
//! its own parameter, and the arc-length re-parametrisation is C² wherever the
//! fibre spline has non-zero speed, so the CVSF is C² in ṽ and w̃ and C¹ (in fact
//! C²) in ũ: at least C¹ overall, as the fit requires. Parameters outside
//! `[0,1]` are clamped.
//!
//! **Orientation.** If the mean of `det ∂x/∂(ũ,ṽ,w̃)` over a 7×7×7 grid is
//! negative (a left-handed parametrisation), the layer order is
//! reversed (`w̃ → 1 − w̃`) so that the parametrisation, and hence every solid
//! fitted to it, is right-handed (positive Jacobian determinant).
//!
//! # The smoothing CVSF (real digitizations, issue 13)
//!
//! Hand digitizations have 0.1–0.5 mm of noise and are clicked densely near the ends
//! and sparsely in the middle. Through points 13 µm apart followed by a 31 mm gap the
//! not-a-knot cubic overshoots by centimetres, and with noise on points closer than
//! the noise the interpolant loops; the cross-fibre and cross-layer cubics then carry
//! the overshoot into the neighbours and the CVSF folds (det J < 0).
//! [`Cvsf::smoothed`] is built for such data; each choice and its reason:
//!
//! 1. **Ordering and merging along the fibre's axis.** Each point's parameter is its
//!    projection on the fibre's principal axis (leading eigenvector of the points'
//!    covariance, oriented first → last point); points are sorted by it, and runs closer
//!    than 2σ along the axis (σ the noise SD per coordinate; two noisy copies of one point
//!    are on average 2.26σ apart) are averaged into one node, not refused. Chord length
//!    would count every zig-zag of the noise as progress and keep a point that noise moved
//!    backwards behind its successor, which bends the spline back on itself (the folds of
//!    the issue-13 muscle); the projection cannot, as long as a fibre turns by less than
//!    90°. Every digitized row keeps its node ([`Cvsf::node_of`]) for residuals and
//!    diagnoses. A fibre shorter than 2σ keeps two nodes (its two halves).
//!    **Short fibres borrow their axis.** The principal axis of a fibre whose points span
//!    less than 8σ along it is noise (at a thin wedge corner of the issue-13 family a 0.5 mm
//!    fibre under 0.47 mm noise got an axis 141° from the truth, reversed the fibre and
//!    folded the CVSF); such a fibre is projected on the mean axis of the nearest longer
//!    fibres on either side in its layer, and keeps all its points (merging would leave two
//!    half-means whose direction is again noise): its smoothing spline is then the
//!    least-squares line, which runs forward along the borrowed axis whatever the noise.
//! 2. **Along each fibre, a cubic smoothing spline** (penalised least squares in that
//!    parameter, Reinsch 1967) instead of interpolation: it cannot chase noise, and as λ
//!    grows it tends to the least-squares line, so a gap between clusters is bridged
//!    without overshoot. One λ per region (fibres of a muscle share the digitizer and the
//!    curvature scale; a per-fibre choice from 5–15 points is unstable), in physical units:
//!    the parameter is divided by the region's mean fibre length, not by each fibre's own,
//!    so one λ is one bending stiffness and a short fibre (whose direction noise disturbs
//!    most) is smoothed as much more strongly as `(mean/L)³`. λ is chosen by the unbiased
//!    risk `RSS + 2σ²·tr A` (Mallows' C_L) for the given σ. σ comes from `--noise`, or
//!    from the difference-based estimator of Gasser, Sroka & Jennen-Steinmetz (1986),
//!    pooled over all fibres (GCV is computed and reported too, but clustered
//!    near-replicate points drive it towards interpolation).
//! 3. **Across fibres and across layers, smoothing then PCHIP.** At each ũ the fibre
//!    points of a layer are first smoothed by a cubic smoothing spline in the
//!    chord-length parameter ṽ (one λ per region, the same risk criterion with the
//!    noise left on the smoothed fibres, σ√(edf/n)); the smoothed values are then
//!    interpolated by PCHIP (Fritsch–Carlson slopes, as scipy's `PchipInterpolator`),
//!    which keeps every coordinate between its two neighbouring values: it cannot
//!    overshoot between neighbours, whatever the spacing. The same is done across
//!    layers in w̃. Smoothing across removes the roughness that noise gives the
//!    aponeurosis surfaces; PCHIP guarantees no new extrema. PCHIP is C¹ in its
//!    parameter but not linear in its data, so ∂x/∂ũ and ∂x/∂ṽ are second-order
//!    finite differences (step 1e-6, one-sided at the faces); ∂x/∂w̃ is exact.
//!    The smoothing CVSF is C¹ in ṽ and w̃ and Lipschitz in ũ: enough for sampling,
//!    which is all the fits need.
//! 4. **Dense check.** [`Cvsf::check_det`] evaluates det J on an n³ grid including the
//!    faces, edges and corners (the fit samples there, and folds start at thin
//!    corners); [`Cvsf::diagnose`] turns a fold into the layer, fibre and CSV rows
//!    around it. A fold of the smoothing CVSF confined to the faces of the cube (at most
//!    1 % of the grid: a boundary fibre whose noise tilts it towards the face) is left to
//!    the approximating fit ([`super::fit_prepared`]), whose solid is kept only if it
//!    passes its own dense check; a fold inside the cube is refused with the diagnosis.
//!
//! **What the data cannot fix.** The faces of the volume are set by one noisy point per
//! fibre end and by the boundary fibres, so their mean position, and hence the volume, has
//! a sampling error of about σ/√N per face (N fibres) that no smoothing removes (smoothing
//! along a face keeps its mean). For a thin muscle digitized with few fibres and 0.4 mm
//! noise this is 1–1.5 % (SD) of the volume; it is a spread, not a bias (see the
//! family test in `tests/architecture_family.rs`).

use nalgebra::{Matrix3, Vector3};

use super::cubic::CubicSpline3;
use super::fibre_set::{FibreSet, COINCIDENT_TOLERANCE};
use super::quadrature::{gauss_legendre_10, integrate_adaptive};
use super::smoothing::{
    choose_across, choose_known_noise, estimate_noise_differences, FibreSmoother, NodeSmoother,
    SmoothingChoice,
};
use nalgebra::DMatrix;

/// A parametric volume `x(u,v,w)` on `[0,1]³` with its Jacobian.
///
/// Implemented by the [`Cvsf`] and by the fitted B-spline solid, so the fibre
/// measurements ([`super::fibre_length`], [`super::pennation`]) work on both.
///
/// # Examples
/// ```
/// use myolattice::architecture::{fibre_length, pennation, FibreEnd, ParametricVolume};
/// use nalgebra::{Matrix3, Vector3};
/// // an affine slab: fibres of length 0.05 m along d, end faces spanned by y and z
/// struct Slab { d: Vector3<f64> }
/// impl ParametricVolume for Slab {
///     fn point_jacobian(&self, u: f64, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>) {
///         let j = Matrix3::from_columns(&[self.d, Vector3::new(0.0, 0.02, 0.0), Vector3::new(0.0, 0.0, 0.01)]);
///         (j * Vector3::new(u, v, w), j)
///     }
/// }
/// let a = 0.3f64; // fibre direction at 0.3 rad to the x axis, in the x-z plane
/// let slab = Slab { d: Vector3::new(a.cos(), 0.0, a.sin()) * 0.05 };
/// assert!((fibre_length(&slab, 0.5, 0.5) - 0.05).abs() < 1e-12);
/// // the face normal is x, so the fibre meets the face plane at 90° − 0.3 rad
/// let p = pennation(&slab, 0.5, 0.5, FibreEnd::Start).unwrap();
/// assert!((p - (std::f64::consts::FRAC_PI_2 - a)).abs() < 1e-12);
/// // the provided `point` is the first half of `point_jacobian`
/// assert_eq!(slab.point(1.0, 0.0, 0.0), slab.d);
/// ```
pub trait ParametricVolume {
    /// The point at `(u, v, w)`.
    fn point(&self, u: f64, v: f64, w: f64) -> Vector3<f64> {
        self.point_jacobian(u, v, w).0
    }
    /// The point and the Jacobian (columns ∂x/∂u, ∂x/∂v, ∂x/∂w) at `(u, v, w)`.
    fn point_jacobian(&self, u: f64, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>);
    /// Knots in u at which the u-curves may be less smooth (interior breakpoints).
    fn u_breaks(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// One fibre as a curve parametrised by normalised arc length.
///
/// # Examples
/// ```
/// use myolattice::architecture::FibreCurve;
/// use nalgebra::Vector3;
/// // unevenly spaced points on a line: the curve is the segment, parametrised by arc length
/// let pts = [Vector3::zeros(), Vector3::new(0.01, 0.0, 0.0), Vector3::new(0.03, 0.0, 0.0)];
/// let c = FibreCurve::new(&pts).unwrap();
/// assert!((c.length() - 0.03).abs() < 1e-15);
/// assert!((c.node_u(1) - 1.0 / 3.0).abs() < 1e-15);
/// let (p, d) = c.eval(0.5);
/// assert!((p - Vector3::new(0.015, 0.0, 0.0)).norm() < 1e-15);
/// assert!((d.norm() - c.length()).abs() < 1e-12); // |dx/dũ| = L
/// // repeated points or a single point make no curve
/// assert!(FibreCurve::new(&[pts[0], pts[0]]).is_none());
/// assert!(FibreCurve::new(&pts[..1]).is_none());
/// ```
#[derive(Debug, Clone)]
pub struct FibreCurve {
    spline: CubicSpline3,
    cum: Vec<f64>,
    length: f64,
}

impl FibreCurve {
    /// Builds the curve through `points` (≥ 2 distinct consecutive points).
    pub fn new(points: &[Vector3<f64>]) -> Option<Self> {
        if points.len() < 2 {
            return None;
        }
        let mut t = Vec::with_capacity(points.len());
        t.push(0.0);
        for w in points.windows(2) {
            let d = (w[1] - w[0]).norm();
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            t.push(t[t.len() - 1] + d);
        }
        Self::build(CubicSpline3::new(&t, points)?, true)
    }

    /// The curve of a given spline (e.g. a smoothing spline), re-parametrised by
    /// normalised arc length; `None` if its length is zero or not finite.
    ///
    /// The arc length is a composite 10-point Gauss–Legendre rule on 16 panels per node
    /// interval (a smoothed fibre may have a point of near-zero speed, where adaptive
    /// refinement to round-off would not terminate in reasonable time).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{CubicSpline3, FibreCurve};
    /// use nalgebra::Vector3;
    /// // a quarter circle of radius 0.02 m (interpolated at 9 nodes): length ≈ π·0.02/2
    /// let t: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
    /// let pts: Vec<_> = t.iter().map(|&s| {
    ///     let a = s * std::f64::consts::FRAC_PI_2;
    ///     Vector3::new(0.02 * a.cos(), 0.02 * a.sin(), 0.0)
    /// }).collect();
    /// let c = FibreCurve::from_spline(CubicSpline3::new(&t, &pts).unwrap()).unwrap();
    /// assert!((c.length() / (std::f64::consts::PI * 0.01) - 1.0).abs() < 1e-4);
    /// // a spline that does not move has no length, hence no curve
    /// let still = CubicSpline3::new(&[0.0, 1.0], &[Vector3::zeros(); 2]).unwrap();
    /// assert!(FibreCurve::from_spline(still).is_none());
    /// ```
    pub fn from_spline(spline: CubicSpline3) -> Option<Self> {
        Self::build(spline, false)
    }

    fn build(spline: CubicSpline3, adaptive: bool) -> Option<Self> {
        let t = spline.nodes().to_vec();
        let mut cum = Vec::with_capacity(t.len());
        cum.push(0.0);
        for i in 0..t.len() - 1 {
            let speed = |x: f64| spline.deriv(x).norm();
            let seg = if adaptive {
                integrate_adaptive(speed, t[i], t[i + 1], &[], 1e-13)
            } else {
                let h = (t[i + 1] - t[i]) / 16.0;
                (0..16)
                    .map(|p| {
                        gauss_legendre_10(&speed, t[i] + p as f64 * h, t[i] + (p + 1) as f64 * h)
                    })
                    .sum()
            };
            cum.push(cum[i] + seg);
        }
        let length = cum[cum.len() - 1];
        if !(length > 0.0 && length.is_finite()) {
            return None;
        }
        Some(Self {
            spline,
            cum,
            length,
        })
    }

    /// Arc length of the interpolating curve (metres).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The curve's value at node `i` (the digitized point, or its smoothed value).
    pub fn node_point(&self, i: usize) -> Vector3<f64> {
        self.spline.values()[i]
    }

    /// Number of nodes of the curve.
    pub fn node_count(&self) -> usize {
        self.spline.len()
    }

    /// Normalised arc-length parameter ũ of node `i` (digitized point `i` of an interpolating curve).
    pub fn node_u(&self, i: usize) -> f64 {
        self.cum[i] / self.length
    }

    /// Point and derivative with respect to ũ at normalised arc length `u`.
    pub fn eval(&self, u: f64) -> (Vector3<f64>, Vector3<f64>) {
        let t = self.param_at(u.clamp(0.0, 1.0));
        let (p, d) = self.spline.eval_d1(t);
        let speed = d.norm();
        let du = if speed > 0.0 {
            d * (self.length / speed)
        } else {
            d
        };
        (p, du)
    }

    /// Chord-length parameter t at which the arc length is `u·L`.
    fn param_at(&self, u: f64) -> f64 {
        let t = self.spline.nodes();
        let n = t.len();
        if u <= 0.0 {
            return t[0];
        }
        if u >= 1.0 {
            return t[n - 1];
        }
        let s = u * self.length;
        let i = match self.cum.partition_point(|&c| c <= s) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let target = s - self.cum[i];
        let seg = self.cum[i + 1] - self.cum[i];
        let (mut lo, mut hi) = (t[i], t[i + 1]);
        let mut x = lo + (hi - lo) * (target / seg).clamp(0.0, 1.0);
        let speed = |x: f64| self.spline.deriv(x).norm();
        for _ in 0..100 {
            let g = gauss_legendre_10(&speed, t[i], x) - target;
            if g.abs() <= 1e-14 * self.length {
                break;
            }
            if g > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let dg = speed(x);
            let mut next = x - g / dg;
            if !(next > lo && next < hi && next.is_finite()) {
                next = 0.5 * (lo + hi);
            }
            if (next - x).abs() <= 1e-16 * (1.0 + x.abs()) {
                x = next;
                break;
            }
            x = next;
        }
        x
    }
}

#[derive(Debug, Clone)]
struct CvsfLayer {
    id: i64,
    fibres: Vec<FibreCurve>,
    v: Vec<f64>,
    /// For every fibre, the curve node of each digitized point (identity unless merged).
    node_of: Vec<Vec<usize>>,
    /// Smoother across the layer's fibres (smoothing CVSF with noise only).
    across: Option<DMatrix<f64>>,
}

fn apply(a: &Option<DMatrix<f64>>, y: Vec<Vector3<f64>>) -> Vec<Vector3<f64>> {
    match a {
        None => y,
        Some(m) => (0..y.len())
            .map(|r| (0..y.len()).map(|c| y[c] * m[(r, c)]).sum())
            .collect(),
    }
}

/// How the CVSF interpolates along and across fibres.
///
/// # Examples
/// ```
/// use myolattice::architecture::{Cvsf, CvsfMethod, NoiseLevel, ParametricVolume};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let exact = Cvsf::new(&set).unwrap();
/// assert_eq!(exact.method(), CvsfMethod::Interpolating);
/// let smooth = Cvsf::smoothed(&set, NoiseLevel::Known(1e-5)).unwrap();
/// assert!(matches!(smooth.method(), CvsfMethod::Smoothing(c) if c.noise_sd == 1e-5));
/// // noise-free straight fibres: both constructions give the box
/// let want = nalgebra::Vector3::new(0.03 * 0.4, 0.01 * 0.7, 0.008 * 0.2);
/// assert!((exact.point(0.4, 0.7, 0.2) - want).norm() < 1e-12);
/// assert!((smooth.point(0.4, 0.7, 0.2) - want).norm() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CvsfMethod {
    /// The paper's construction: not-a-knot cubic interpolation in all three directions
    /// (every digitized point is interpolated exactly).
    Interpolating,
    /// Smoothing along fibres (close points merged, penalised least-squares cubic in
    /// chord length), shape-preserving PCHIP across fibres and layers.
    Smoothing(SmoothingChoice),
}

/// Noise level for [`Cvsf::smoothed`].
///
/// # Examples
/// ```
/// use myolattice::architecture::{synthetic::{DigitiseOptions, PennateMuscle}, Cvsf, CvsfMethod, NoiseLevel};
/// let set = PennateMuscle::default().digitise(&DigitiseOptions { noise_sd: 2e-4, ..Default::default() });
/// // a known level is used as given
/// let known = Cvsf::smoothed(&set, NoiseLevel::Known(2e-4)).unwrap();
/// let CvsfMethod::Smoothing(c) = known.method() else { unreachable!() };
/// assert_eq!(c.noise_sd, 2e-4);
/// // an estimated one comes out near the true 0.2 mm
/// let est = Cvsf::smoothed(&set, NoiseLevel::Estimate).unwrap();
/// let CvsfMethod::Smoothing(c) = est.method() else { unreachable!() };
/// assert!((c.noise_sd / 2e-4 - 1.0).abs() < 0.5, "{}", c.noise_sd);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseLevel {
    /// Known standard deviation of the digitizer's error per coordinate (m).
    Known(f64),
    /// Estimated by generalised cross-validation, pooled over the region's fibres.
    Estimate,
}

/// The continuous volume sampling function of one region's fibre set.
///
/// # Examples
/// ```
/// use myolattice::architecture::{Cvsf, FibreSet, LengthUnit, ParametricVolume};
/// let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// for l in 0..3 { for f in 0..3 { for p in 0..4 {
///     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// }}}
/// let set = &FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap()[0];
/// let cvsf = Cvsf::new(set).unwrap();
/// let x = cvsf.point(0.5, 0.5, 0.5);
/// assert!((x - nalgebra::Vector3::new(0.015, 0.005, 0.004)).norm() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Cvsf {
    region: String,
    layers: Vec<CvsfLayer>,
    w: Vec<f64>,
    /// Index into the fibre set's layers of each CVSF layer.
    layer_index: Vec<usize>,
    method: CvsfMethod,
    /// Smoother across layers (smoothing CVSF with noise only).
    across_layers: Option<DMatrix<f64>>,
    /// Smoothing parameters across fibres and across layers (0 if none).
    across_lambda: [f64; 2],
}

/// Error building a CVSF.
///
/// # Examples
/// ```
/// use myolattice::architecture::{Cvsf, CvsfError, FibreSet, LengthUnit};
/// // fibres 0 and 1 of layer 0 are digitized at the same place
/// let csv = "layer,fibre,point,x,y,z\n0,0,0,0,0,0\n0,0,1,9,0,0\n0,1,0,0,0,0\n0,1,1,9,0,0\n\
///            1,0,0,0,0,4\n1,0,1,9,0,4\n1,1,0,0,5,4\n1,1,1,9,5,4\n";
/// let set = FibreSet::parse_csv(csv, "twin.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// let err = Cvsf::new(&set).unwrap_err();
/// assert!(matches!(err, CvsfError::Degenerate { distance, .. } if distance == 0.0));
/// assert!(err.to_string().starts_with("region 'default': fibres 0 and 1 of layer 0 coincide"));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum CvsfError {
    /// The fibre set breaks a structural rule.
    #[error(transparent)]
    FibreSet(#[from] super::fibre_set::FibreSetError),
    /// Two neighbouring fibres or layers coincide on average: no parameter can separate them.
    #[error("region '{region}': {what} coincide (mean distance {distance:e} m)")]
    Degenerate {
        /// Region.
        region: String,
        /// What coincides.
        what: String,
        /// The mean distance found.
        distance: f64,
    },
    /// A fibre's curve could not be built.
    #[error(
        "region '{region}': layer {layer}, fibre {fibre}: cannot build the fibre curve{detail}"
    )]
    BadFibre {
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
        /// Fibre index.
        fibre: i64,
        /// Further detail (empty or starting with "; ").
        detail: String,
    },
    /// The CVSF folds (det J ≤ 0) somewhere on the dense check grid.
    #[error("{0}")]
    Folds(Box<FoldDiagnosis>),
}

const AVG_SAMPLES: usize = 33;
/// Finite-difference step (in the unit parameter) for the Jacobian of the PCHIP CVSF.
const FD_STEP: f64 = 1e-6;

/// A digitized point together with its CVSF parameters.
///
/// # Examples
/// ```
/// use myolattice::architecture::{Cvsf, ParametricVolume};
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// let cvsf = Cvsf::new(&set).unwrap();
/// let pts = cvsf.digitised_points(&set);
/// assert_eq!(pts.len(), set.point_count());
/// for d in &pts {
///     // the interpolating CVSF passes through every digitized point at its parameters
///     assert!((cvsf.point(d.params[0], d.params[1], d.params[2]) - d.point).norm() < 1e-12);
///     assert!(d.row >= 2); // rows of the CSV after the header
/// }
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DigitisedPoint {
    /// The point (metres).
    pub point: Vector3<f64>,
    /// Its parameters (ũ, ṽ, w̃).
    pub params: [f64; 3],
    /// Source row in the fibre file (0 if unknown).
    pub row: u64,
}

/// Where and why a CVSF (or a solid) folds, in terms of the digitized data.
///
/// # Examples
/// ```
/// use myolattice::architecture::{Cvsf, FibreSet, LengthUnit};
/// // layer 1's middle fibre is digitized beyond its neighbour: the layer folds over
/// let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// for l in 0..3 { for f in 0..3 { for p in 0..4 {
///     let y = if l == 1 && f == 1 { 14 } else { 5 * f };
///     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, y, 4 * l);
/// }}}
/// let set = FibreSet::parse_csv(&csv, "fold.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// let cvsf = Cvsf::new(&set).unwrap();
/// let check = cvsf.check_det(13);
/// assert!(!check.valid());
/// let d = cvsf.diagnose(&set, &check, "the CVSF");
/// assert_eq!((d.region.as_str(), d.grid, d.at), ("default", 13, check.at));
/// assert!(d.folded_fraction > 0.0 && d.relative_det <= 0.0);
/// assert!(d.to_string().starts_with("region 'default': the CVSF folds"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FoldDiagnosis {
    /// Region.
    pub region: String,
    /// What folds ("the CVSF", "the fitted solid").
    pub what: String,
    /// Parameters (ũ, ṽ, w̃) of the most negative det J sample.
    pub at: [f64; 3],
    /// det J there divided by the median det J of the grid.
    pub relative_det: f64,
    /// Fraction of the grid samples with det J ≤ 0.
    pub folded_fraction: f64,
    /// Samples per axis of the check grid.
    pub grid: usize,
    /// Layer index (as in the file) nearest to the fold.
    pub layer: i64,
    /// Fibre index (as in the file) nearest to the fold in that layer.
    pub fibre: i64,
    /// CSV rows of that fibre's points around the fold.
    pub rows: Vec<u64>,
    /// Rows of pairs of that fibre's consecutive points that are suspiciously close.
    pub close_pairs: Vec<(u64, u64, f64)>,
    /// What to do about it.
    pub advice: String,
}

impl std::fmt::Display for FoldDiagnosis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "region '{}': {} folds (det J <= 0 on {:.1} % of a {n}x{n}x{n} check grid incl. faces, edges, corners; \
             worst det J = {:.3} x median at (u,v,w) = ({:.3}, {:.3}, {:.3})) near layer {}, fibre {}, rows {}",
            self.region,
            self.what,
            100.0 * self.folded_fraction,
            self.relative_det,
            self.at[0],
            self.at[1],
            self.at[2],
            self.layer,
            self.fibre,
            self.rows
                .iter()
                .map(|r| r.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            n = self.grid
        )?;
        for (a, b, d) in &self.close_pairs {
            write!(f, "; rows {a} and {b} are only {:.3} mm apart", d * 1e3)?;
        }
        write!(f, ". {}", self.advice)
    }
}

/// Result of the dense det J check of a parametric volume.
///
/// # Examples
/// ```
/// use myolattice::architecture::Cvsf;
/// # use myolattice::architecture::{FibreSet, LengthUnit};
/// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
/// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
/// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
/// # }}}
/// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
/// // `set`: 3 layers × 3 fibres × 4 points on a 30 × 10 × 8 mm box
/// // the CVSF of a box is affine: det J is the same everywhere, so min / median = 1
/// let c = Cvsf::new(&set).unwrap().check_det(9);
/// assert!(c.valid());
/// assert_eq!((c.grid, c.folded_fraction), (9, 0.0));
/// assert!((c.min_relative - 1.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetCheck {
    /// Samples per axis (the grid includes 0 and 1: faces, edges and corners).
    pub grid: usize,
    /// Smallest det J divided by the median det J.
    pub min_relative: f64,
    /// Where the smallest det J is.
    pub at: [f64; 3],
    /// Fraction of samples with det J ≤ 0.
    pub folded_fraction: f64,
}

impl DetCheck {
    /// Whether det J > 0 everywhere on the grid.
    pub fn valid(&self) -> bool {
        self.min_relative > 0.0 && self.folded_fraction == 0.0
    }
}

/// Samples per axis of the dense det J check (faces, edges and corners included).
pub const CHECK_GRID: usize = 25;

/// Equally spaced samples of `[0, 1]` including both ends.
///
/// # Examples
/// ```
/// use myolattice::architecture::unit_grid;
/// assert_eq!(unit_grid(5), [0.0, 0.25, 0.5, 0.75, 1.0]);
/// assert_eq!(unit_grid(0), [0.0, 1.0]); // never fewer than both ends
/// ```
pub fn unit_grid(n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n).map(|i| i as f64 / (n - 1) as f64).collect()
}

/// Second-order finite difference of `f` at `t ∈ [0, 1]` (one-sided at the ends).
fn fd(f: impl Fn(f64) -> Vector3<f64>, t: f64) -> Vector3<f64> {
    let h = FD_STEP;
    if t < h {
        (f(t) * -3.0 + f(t + h) * 4.0 - f(t + 2.0 * h)) / (2.0 * h)
    } else if t > 1.0 - h {
        (f(t) * 3.0 - f(t - h) * 4.0 + f(t - 2.0 * h)) / (2.0 * h)
    } else {
        (f(t + h) - f(t - h)) / (2.0 * h)
    }
}

fn interp(x: &[f64], y: &[Vector3<f64>], pchip: bool) -> CubicSpline3 {
    let s = if pchip {
        CubicSpline3::pchip(x, y)
    } else {
        CubicSpline3::new(x, y)
    };
    s.expect("parameters strictly increasing")
}

impl Cvsf {
    /// Builds the interpolating CVSF of a validated fibre set (the paper's construction).
    pub fn new(set: &FibreSet) -> Result<Self, CvsfError> {
        set.validate()?;
        let mut layers = Vec::with_capacity(set.layers.len());
        for layer in &set.layers {
            let mut fibres = Vec::with_capacity(layer.fibres.len());
            for fib in &layer.fibres {
                fibres.push(
                    FibreCurve::new(&fib.points).ok_or_else(|| CvsfError::BadFibre {
                        region: set.region.clone(),
                        layer: layer.id,
                        fibre: fib.id,
                        detail: String::new(),
                    })?,
                );
            }
            let node_of = layer
                .fibres
                .iter()
                .map(|f| (0..f.points.len()).collect())
                .collect();
            layers.push((layer.id, fibres, node_of));
        }
        Self::assemble(set, layers, CvsfMethod::Interpolating)
    }

    /// Builds the smoothing CVSF: along each fibre, points are ordered by their projection
    /// on the fibre's principal axis, points closer than twice the noise SD along it are
    /// merged (averaged), and the fibre is a cubic smoothing spline in that parameter with
    /// one bending stiffness for the region, chosen for `noise` (unbiased risk; the noise
    /// estimated by differences if not known); across fibres and layers smoothing, then
    /// PCHIP interpolation (no overshoot). See the module documentation.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{synthetic::PennateMuscle, Cvsf, CvsfMethod, NoiseLevel};
    /// let set = PennateMuscle::default().digitise(&Default::default()); // 0.2 mm noise
    /// let cvsf = Cvsf::smoothed(&set, NoiseLevel::Estimate).unwrap();
    /// let CvsfMethod::Smoothing(c) = cvsf.method() else { unreachable!() };
    /// assert!(c.noise_sd > 0.1e-3 && c.noise_sd < 0.3e-3, "{}", c.noise_sd);
    /// assert!(cvsf.check_det(13).valid());
    /// ```
    pub fn smoothed(set: &FibreSet, noise: NoiseLevel) -> Result<Self, CvsfError> {
        set.validate_structure()?;
        let bad = |l: i64, f: i64, detail: String| CvsfError::BadFibre {
            region: set.region.clone(),
            layer: l,
            fibre: f,
            detail,
        };
        // merge tolerance: given noise, else only exact duplicates for the estimate
        // one chord-length scale for the region (its mean fibre polyline length)
        let scale = {
            let lens: Vec<f64> = set
                .layers
                .iter()
                .flat_map(|l| &l.fibres)
                .map(|f| f.polyline_length())
                .collect();
            lens.iter().sum::<f64>() / lens.len().max(1) as f64
        };
        let build = |sd: f64| -> Result<Vec<(FibreSmoother, Vec<usize>)>, CvsfError> {
            let mut out = Vec::with_capacity(set.fibre_count());
            for layer in &set.layers {
                for (fib, (axis, borrowed)) in layer.fibres.iter().zip(fibre_axes(layer, sd)) {
                    // a short fibre on a borrowed axis keeps every point: merging would leave
                    // two half-means, whose direction is noise; its smoothing spline is the
                    // least-squares line, which runs forward along the axis whatever the noise
                    let tol = if borrowed {
                        COINCIDENT_TOLERANCE
                    } else {
                        (2.0 * sd).max(COINCIDENT_TOLERANCE)
                    };
                    let (params, pts, node_of) = merge_projected(&fib.points, tol, axis);
                    if pts.len() < 2 {
                        return Err(bad(
                            layer.id,
                            fib.id,
                            format!(
                                "; all its points (rows {}) lie within {:.3} mm of each other",
                                fib.rows
                                    .iter()
                                    .map(|r| r.to_string())
                                    .collect::<Vec<_>>()
                                    .join(", "),
                                tol * 1e3
                            ),
                        ));
                    }
                    let sm = FibreSmoother::with_params(&params, &pts, Some(scale))
                        .ok_or_else(|| bad(layer.id, fib.id, String::new()))?;
                    out.push((sm, node_of));
                }
            }
            Ok(out)
        };
        let sd = match noise {
            NoiseLevel::Known(sd) => sd.max(0.0),
            NoiseLevel::Estimate => estimate_noise_differences(
                set.layers
                    .iter()
                    .flat_map(|l| &l.fibres)
                    .map(|f| f.points.as_slice()),
            )
            .map(|x| x.0)
            .unwrap_or(0.0),
        };
        let prepared = build(sd)?;
        let smoothers: Vec<FibreSmoother> = prepared.iter().map(|x| x.0.clone()).collect();
        let mut choice = choose_known_noise(&smoothers, sd);
        let mut layers = Vec::with_capacity(set.layers.len());
        let mut it = prepared.into_iter();
        for layer in &set.layers {
            let mut fibres = Vec::with_capacity(layer.fibres.len());
            let mut node_of = Vec::with_capacity(layer.fibres.len());
            for fib in &layer.fibres {
                let (sm, nodes) = it.next().expect("one smoother per fibre");
                fibres.push(
                    FibreCurve::from_spline(sm.smooth(choice.lambda))
                        .ok_or_else(|| bad(layer.id, fib.id, String::new()))?,
                );
                node_of.push(nodes);
            }
            layers.push((layer.id, fibres, node_of));
        }
        // noise left on a smoothed fibre: σ √(edf / n) (mean variance of the fitted values ≤ σ² tr A / n)
        let nodes: usize = smoothers.iter().map(|s| s.len()).sum();
        let residual_sd = sd * (choice.effective_parameters / nodes as f64).min(1.0).sqrt();
        choice.points = set.point_count();
        let mut cvsf = Self::assemble(set, layers, CvsfMethod::Smoothing(choice))?;
        if residual_sd > 0.0 {
            cvsf.smooth_across(residual_sd);
        }
        Ok(cvsf)
    }

    /// Adds smoothing across fibres and across layers (cubic smoothing splines in the
    /// chord-length parameters ṽ and w̃, values then interpolated by PCHIP), each with one
    /// λ chosen by the pooled unbiased risk for noise `sd` over 9 values of ũ (and ṽ).
    fn smooth_across(&mut self, sd: f64) {
        let g: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
        let smoothers: Vec<NodeSmoother> = self
            .layers
            .iter()
            .map(|l| NodeSmoother::new(&l.v))
            .collect();
        let mut data = Vec::new();
        for (l, sm) in self.layers.iter().zip(&smoothers) {
            for &u in &g {
                data.push((sm, l.fibres.iter().map(|f| f.eval(u).0).collect::<Vec<_>>()));
            }
        }
        let lv = choose_across(&data, sd);
        for (l, sm) in self.layers.iter_mut().zip(&smoothers) {
            l.across = Some(sm.matrix(lv));
        }
        let wsm = NodeSmoother::new(&self.w);
        let mut data = Vec::new();
        for &u in &g {
            let slice = self.slice(u);
            for &v in &g {
                let y: Vec<Vector3<f64>> = slice.layers.iter().map(|(p, _)| p.eval(v)).collect();
                data.push((&wsm, y));
            }
        }
        let lw = choose_across(&data, sd);
        self.across_layers = Some(wsm.matrix(lw));
        self.across_lambda = [lv, lw];
    }

    /// Smoothing parameters across fibres and across layers (0 when the CVSF interpolates there).
    pub fn across_lambda(&self) -> [f64; 2] {
        self.across_lambda
    }

    #[allow(clippy::type_complexity)]
    fn assemble(
        set: &FibreSet,
        raw: Vec<(i64, Vec<FibreCurve>, Vec<Vec<usize>>)>,
        method: CvsfMethod,
    ) -> Result<Self, CvsfError> {
        let pchip = matches!(method, CvsfMethod::Smoothing(_));
        let mut layers = Vec::with_capacity(raw.len());
        for (id, fibres, node_of) in raw {
            // ṽ by cumulative mean distance between neighbouring fibres
            let mut v = vec![0.0; fibres.len()];
            for j in 1..fibres.len() {
                let mean = (0..AVG_SAMPLES)
                    .map(|s| {
                        let u = s as f64 / (AVG_SAMPLES - 1) as f64;
                        (fibres[j].eval(u).0 - fibres[j - 1].eval(u).0).norm()
                    })
                    .sum::<f64>()
                    / AVG_SAMPLES as f64;
                if mean.is_nan() || mean <= 1e-12 {
                    let layer = set.layers.iter().find(|l| l.id == id).expect("layer");
                    return Err(CvsfError::Degenerate {
                        region: set.region.clone(),
                        what: format!(
                            "fibres {} and {} of layer {}",
                            layer.fibres[j - 1].id,
                            layer.fibres[j].id,
                            id
                        ),
                        distance: mean,
                    });
                }
                v[j] = v[j - 1] + mean;
            }
            let total = v[v.len() - 1];
            v.iter_mut().for_each(|x| *x /= total);
            layers.push(CvsfLayer {
                id,
                fibres,
                v,
                node_of,
                across: None,
            });
        }
        // w̃ by cumulative mean distance between neighbouring layer surfaces
        let n_layers = layers.len();
        let mut sums = vec![0.0; n_layers];
        for su in 0..AVG_SAMPLES {
            let u = su as f64 / (AVG_SAMPLES - 1) as f64;
            let splines: Vec<CubicSpline3> =
                layers.iter().map(|l| layer_spline(l, u, pchip).0).collect();
            for sv in 0..AVG_SAMPLES {
                let v = sv as f64 / (AVG_SAMPLES - 1) as f64;
                for k in 1..n_layers {
                    sums[k] += (splines[k].eval(v) - splines[k - 1].eval(v)).norm();
                }
            }
        }
        let mut w = vec![0.0; n_layers];
        for k in 1..n_layers {
            let mean = sums[k] / (AVG_SAMPLES * AVG_SAMPLES) as f64;
            if mean.is_nan() || mean <= 1e-12 {
                return Err(CvsfError::Degenerate {
                    region: set.region.clone(),
                    what: format!("layers {} and {}", layers[k - 1].id, layers[k].id),
                    distance: mean,
                });
            }
            w[k] = w[k - 1] + mean;
        }
        let total = w[n_layers - 1];
        w.iter_mut().for_each(|x| *x /= total);
        let mut cvsf = Self {
            region: set.region.clone(),
            layers,
            w,
            layer_index: (0..n_layers).collect(),
            method,
            across_layers: None,
            across_lambda: [0.0; 2],
        };
        // Orientation from the sum of det J over a 7×7×7 grid (a signed volume
        // estimate): robust against local wiggles of noisy fibres.
        let grid: Vec<f64> = (0..7).map(|i| (i as f64 + 0.5) / 7.0).collect();
        let vw: Vec<(f64, f64)> = grid
            .iter()
            .flat_map(|&v| grid.iter().map(move |&w| (v, w)))
            .collect();
        let mut signed = 0.0;
        for &u in &grid {
            for (_, j) in cvsf.jacobians_at(u, &vw) {
                signed += j.determinant();
            }
        }
        if signed < 0.0 {
            cvsf.layers.reverse();
            cvsf.layer_index.reverse();
            cvsf.w = cvsf.w.iter().rev().map(|x| 1.0 - x).collect();
        }
        Ok(cvsf)
    }

    /// How this CVSF was built.
    pub fn method(&self) -> CvsfMethod {
        self.method
    }

    fn pchip(&self) -> bool {
        matches!(self.method, CvsfMethod::Smoothing(_))
    }

    /// Region name of the fibre set.
    pub fn region(&self) -> &str {
        &self.region
    }

    /// The w̃ parameter of each CVSF layer (increasing).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{Cvsf, FibreSet, LengthUnit};
    /// // layers 4 mm and 12 mm apart: w̃ by cumulative mean distance, normalised to [0, 1]
    /// let mut csv = String::from("layer,fibre,point,x,y,z\n");
    /// for (l, z) in [(0, 0), (1, 4), (2, 16)] { for f in 0..2 { for p in 0..2 {
    ///     csv += &format!("{l},{f},{p},{},{},{z}\n", 10 * p, 5 * f);
    /// }}}
    /// let set = FibreSet::parse_csv(&csv, "stack.csv", LengthUnit::Millimetre).unwrap().remove(0);
    /// let cvsf = Cvsf::new(&set).unwrap();
    /// let w = cvsf.layer_params();
    /// assert!((w[0] - 0.0).abs() < 1e-15 && (w[1] - 0.25).abs() < 1e-12 && (w[2] - 1.0).abs() < 1e-15);
    /// assert_eq!(cvsf.layer_count(), 3);
    /// assert_eq!(cvsf.fibre_params(1), [0.0, 1.0]);
    /// ```
    pub fn layer_params(&self) -> &[f64] {
        &self.w
    }

    /// Index in the fibre set of CVSF layer `k` (the order is reversed if needed
    /// for a right-handed parametrisation).
    pub fn layer_source(&self, k: usize) -> usize {
        self.layer_index[k]
    }

    /// Whether the layer order was reversed (w̃ decreasing with the set's layer index).
    pub fn layers_reversed(&self) -> bool {
        self.layer_index.len() > 1 && self.layer_index[0] > self.layer_index[1]
    }

    /// Index of the CVSF layer `k` in the file, as written there.
    pub fn layer_id(&self, k: usize) -> i64 {
        self.layers[k].id
    }

    /// Number of layers.
    pub fn layer_count(&self) -> usize {
        self.layers.len()
    }

    /// The ṽ parameters of the fibres of CVSF layer `k` (in fibre order).
    pub fn fibre_params(&self, k: usize) -> &[f64] {
        &self.layers[k].v
    }

    /// The arc-length curve of fibre `j` in CVSF layer `k`.
    pub fn fibre(&self, k: usize, j: usize) -> &FibreCurve {
        &self.layers[k].fibres[j]
    }

    /// The curve node of digitized point `i` of fibre `j` in CVSF layer `k`
    /// (points merged with their neighbours share a node).
    pub fn node_of(&self, k: usize, j: usize, i: usize) -> usize {
        self.layers[k].node_of[j][i]
    }

    /// Every digitized point of `set` (the set this CVSF was built from) with its (ũ,ṽ,w̃).
    pub fn digitised_points(&self, set: &FibreSet) -> Vec<DigitisedPoint> {
        let mut out = Vec::with_capacity(set.point_count());
        for k in 0..self.layers.len() {
            let layer = &set.layers[self.layer_index[k]];
            for (j, fib) in layer.fibres.iter().enumerate() {
                let curve = &self.layers[k].fibres[j];
                for (i, p) in fib.points.iter().enumerate() {
                    out.push(DigitisedPoint {
                        point: *p,
                        params: [
                            curve.node_u(self.layers[k].node_of[j][i]),
                            self.layers[k].v[j],
                            self.w[k],
                        ],
                        row: fib.rows[i],
                    });
                }
            }
        }
        out
    }

    /// The CVSF restricted to one value of ũ (cheap repeated evaluation in ṽ, w̃).
    pub fn slice(&self, u: f64) -> CvsfSlice {
        let pchip = self.pchip();
        let layers = self
            .layers
            .iter()
            .map(|l| layer_spline(l, u, pchip))
            .collect();
        CvsfSlice {
            layers,
            w: self.w.clone(),
            pchip,
            across: self.across_layers.clone(),
        }
    }

    /// Points and Jacobians at `(u, v, w)` for every `(v, w)` of `vw`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{synthetic::PennateMuscle, Cvsf, ParametricVolume};
    /// let cvsf = Cvsf::new(&PennateMuscle::default().digitise(&Default::default())).unwrap();
    /// let vw = [(0.2, 0.3), (0.9, 0.6)];
    /// let batch = cvsf.jacobians_at(0.5, &vw);
    /// // ∂x/∂v by a central difference of the points
    /// let h = 1e-6;
    /// for (&(v, w), (x, j)) in vw.iter().zip(&batch) {
    ///     assert!((x - cvsf.point(0.5, v, w)).norm() < 1e-15);
    ///     let dv = (cvsf.point(0.5, v + h, w) - cvsf.point(0.5, v - h, w)) / (2.0 * h);
    ///     assert!((dv - j.column(1)).norm() < 1e-6 * dv.norm());
    /// }
    /// ```
    pub fn jacobians_at(&self, u: f64, vw: &[(f64, f64)]) -> Vec<(Vector3<f64>, Matrix3<f64>)> {
        let slice = self.slice(u);
        if !self.pchip() {
            return vw.iter().map(|&(v, w)| slice.eval(v, w)).collect();
        }
        // ∂x/∂ũ by finite differences of slices (PCHIP is not linear in its data)
        let h = FD_STEP;
        let (ua, ub, wa, wb, wc) = if u < h {
            (u + h, u + 2.0 * h, -3.0, 4.0, -1.0)
        } else if u > 1.0 - h {
            (u - h, u - 2.0 * h, 3.0, -4.0, 1.0)
        } else {
            (u - h, u + h, 0.0, -1.0, 1.0)
        };
        let (sa, sb) = (self.slice(ua), self.slice(ub));
        vw.iter()
            .map(|&(v, w)| {
                let (x, mut j) = slice.eval(v, w);
                let du = (x * wa + sa.point(v, w) * wb + sb.point(v, w) * wc) / (2.0 * h);
                j.set_column(0, &du);
                (x, j)
            })
            .collect()
    }

    /// Samples the CVSF on the tensor grid `us × vs × ws`; index `i + n_u·(j + n_v·k)`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{Cvsf, FibreSet, LengthUnit, ParametricVolume};
    /// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
    /// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
    /// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
    /// # }}}
    /// # let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
    /// let cvsf = Cvsf::new(&set).unwrap();
    /// let (us, vs, ws) = ([0.0, 0.5, 1.0], [0.25, 0.75], [0.1, 0.9]);
    /// let g = cvsf.sample_grid(&us, &vs, &ws);
    /// assert_eq!(g.len(), 12);
    /// // flat order: u fastest, then v, then w
    /// let idx = |i: usize, j: usize, k: usize| i + 3 * (j + 2 * k);
    /// assert!((g[idx(1, 0, 1)] - cvsf.point(0.5, 0.25, 0.9)).norm() < 1e-15);
    /// ```
    pub fn sample_grid(&self, us: &[f64], vs: &[f64], ws: &[f64]) -> Vec<Vector3<f64>> {
        let (nu, nv) = (us.len(), vs.len());
        let mut out = vec![Vector3::zeros(); nu * nv * ws.len()];
        for (i, &u) in us.iter().enumerate() {
            let slice = self.slice(u);
            for (j, &v) in vs.iter().enumerate() {
                let col = slice.column(v);
                for (k, &w) in ws.iter().enumerate() {
                    out[i + nu * (j + nv * k)] = col.eval(w);
                }
            }
        }
        out
    }

    /// det J on the `n × n × n` grid of [`unit_grid`] (faces, edges and corners
    /// included); index `i + n·(j + n·k)` for (ũᵢ, ṽⱼ, w̃ₖ).
    pub fn det_grid(&self, n: usize) -> Vec<f64> {
        let g = unit_grid(n);
        let n = g.len();
        let vw: Vec<(f64, f64)> = g
            .iter()
            .flat_map(|&w| g.iter().map(move |&v| (v, w)))
            .collect();
        let mut out = vec![0.0; n * n * n];
        for (i, &u) in g.iter().enumerate() {
            for (jk, (_, jac)) in self.jacobians_at(u, &vw).into_iter().enumerate() {
                out[i + n * jk] = jac.determinant();
            }
        }
        out
    }

    /// Dense det J check on `n³` samples including faces, edges and corners.
    pub fn check_det(&self, n: usize) -> DetCheck {
        summarise_dets(&self.det_grid(n), n.max(2))
    }

    /// Explains a fold at `check.at` in terms of the digitized data of `set`.
    pub fn diagnose(&self, set: &FibreSet, check: &DetCheck, what: &str) -> FoldDiagnosis {
        let [u, v, w] = check.at;
        let k = nearest(&self.w, w);
        let layer = &self.layers[k];
        let j = nearest(&layer.v, v);
        let src = &set.layers[self.layer_index[k]].fibres[j];
        let curve = &layer.fibres[j];
        // points whose nodes bracket ũ, plus one neighbour on each side
        let node_u: Vec<f64> = (0..curve.node_count()).map(|n| curve.node_u(n)).collect();
        let span = node_u
            .partition_point(|&x| x <= u)
            .clamp(1, node_u.len() - 1)
            - 1;
        let lo = span.saturating_sub(1);
        let hi = (span + 2).min(node_u.len() - 1);
        let rows: Vec<u64> = (0..src.points.len())
            .filter(|&i| (lo..=hi).contains(&layer.node_of[j][i]))
            .map(|i| src.rows[i])
            .collect();
        let gaps: Vec<f64> = src
            .points
            .windows(2)
            .map(|p| (p[1] - p[0]).norm())
            .collect();
        let mut sorted = gaps.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let close_pairs: Vec<(u64, u64, f64)> = gaps
            .iter()
            .enumerate()
            .filter(|(_, &g)| g < 0.1 * median)
            .map(|(i, &g)| (src.rows[i], src.rows[i + 1], g))
            .collect();
        let advice = match self.method {
            CvsfMethod::Interpolating => {
                "Fix: give the digitizer's noise (e.g. --noise 0.2mm, or --noise auto to estimate it) so that \
                 close points are merged and fibres smoothed, or remove the close points named above from the file"
                    .to_string()
            }
            CvsfMethod::Smoothing(c) => format!(
                "The smoothing CVSF (noise SD {:.3} mm) still folds: raise --noise, check that the named fibre \
                 belongs to this layer and runs in the same direction as its neighbours, or remove the named rows",
                c.noise_sd * 1e3
            ),
        };
        FoldDiagnosis {
            region: self.region.clone(),
            what: what.into(),
            at: check.at,
            relative_det: check.min_relative,
            folded_fraction: check.folded_fraction,
            grid: check.grid,
            layer: layer.id,
            fibre: src.id,
            rows,
            close_pairs,
            advice,
        }
    }
}

fn nearest(xs: &[f64], x: f64) -> usize {
    xs.iter()
        .enumerate()
        .min_by(|a, b| (a.1 - x).abs().total_cmp(&(b.1 - x).abs()))
        .map(|a| a.0)
        .unwrap_or(0)
}

/// Summary of det J samples on an `n³` unit grid (index `i + n·(j + n·k)`).
///
/// # Examples
/// ```
/// use myolattice::architecture::summarise_dets;
/// // 3³ samples, all 2.0 except a fold at (i, j, k) = (2, 0, 1)
/// let mut dets = vec![2.0; 27];
/// dets[2 + 3 * (0 + 3 * 1)] = -1.0;
/// let c = summarise_dets(&dets, 3);
/// assert!(!c.valid());
/// assert_eq!(c.at, [1.0, 0.0, 0.5]);
/// assert_eq!(c.min_relative, -0.5); // −1 over the median 2
/// assert_eq!(c.folded_fraction, 1.0 / 27.0);
/// ```
pub fn summarise_dets(dets: &[f64], n: usize) -> DetCheck {
    let mut abs: Vec<f64> = dets.iter().map(|d| d.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let median = abs[abs.len() / 2].max(f64::MIN_POSITIVE);
    let g = unit_grid(n);
    let (mut worst, mut at) = (f64::INFINITY, [0.0; 3]);
    let mut folded = 0usize;
    for (idx, &d) in dets.iter().enumerate() {
        let r = if d.is_finite() { d / median } else { -1.0 };
        if !(r > 0.0) {
            folded += 1;
        }
        if r < worst || !r.is_finite() {
            worst = r;
            at = [g[idx % n], g[(idx / n) % n], g[idx / (n * n)]];
        }
    }
    DetCheck {
        grid: n,
        min_relative: worst,
        at,
        folded_fraction: folded as f64 / dets.len() as f64,
    }
}

/// The principal axis of a fibre's points (leading eigenvector of their covariance,
/// oriented from the first point to the last) and the points' extent along it (m).
fn principal_axis(points: &[Vector3<f64>]) -> (Vector3<f64>, f64) {
    let n = points.len();
    let mean = points.iter().sum::<Vector3<f64>>() / n.max(1) as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p - mean;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let imax = (0..3)
        .max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap_or(0);
    let mut axis: Vector3<f64> = eig.eigenvectors.column(imax).into_owned();
    if n >= 2 && axis.dot(&(points[n - 1] - points[0])) < 0.0 {
        axis = -axis;
    }
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let t = p.dot(&axis);
            (lo.min(t), hi.max(t))
        });
    (axis, (hi - lo).max(0.0))
}

/// Extent (along its own axis) below which a fibre's direction is taken from its
/// neighbours, in noise SDs: the points of a fibre shorter than a few σ scatter in a ball
/// and their principal axis, even its orientation, is noise.
const RELIABLE_EXTENT: f64 = 8.0;

/// The projection axis of every fibre of `layer` for noise `sd`: its own principal axis if
/// its points extend over more than [`RELIABLE_EXTENT`]·σ along it, else the mean axis of
/// the nearest such fibres on either side in the layer (its own if there are none), with
/// a flag for the borrowed ones.
fn fibre_axes(layer: &super::fibre_set::Layer, sd: f64) -> Vec<(Vector3<f64>, bool)> {
    let own: Vec<(Vector3<f64>, f64)> = layer
        .fibres
        .iter()
        .map(|f| principal_axis(&f.points))
        .collect();
    let reliable = |j: usize| !(sd > 0.0) || own[j].1 > RELIABLE_EXTENT * sd;
    (0..own.len())
        .map(|j| {
            if reliable(j) {
                return (own[j].0, false);
            }
            let left = (0..j).rev().find(|&i| reliable(i));
            let right = (j + 1..own.len()).find(|&i| reliable(i));
            let mut sum = Vector3::zeros();
            for i in left.into_iter().chain(right) {
                sum += own[i].0;
            }
            match sum.try_normalize(1e-12) {
                Some(a) => (a, true),
                None => (own[j].0, false),
            }
        })
        .collect()
}

/// The points of a noisy fibre ordered and merged along its direction: each point's
/// parameter is its projection on `axis` (the fibre's principal axis, or its neighbours'
/// for a fibre too short for its own: [`fibre_axes`]), points are sorted
/// by it, and runs whose parameters lie within `tol` of the run's mean are averaged into
/// one node. Returns the node parameters (m, strictly increasing), the node positions and
/// the node of every input point. Chord length would count every zig-zag of the noise as
/// progress along the fibre and keep a point that noise moved backwards behind its
/// successor, which bends the smoothing spline; the projection cannot.
fn merge_projected(
    points: &[Vector3<f64>],
    tol: f64,
    axis: Vector3<f64>,
) -> (Vec<f64>, Vec<Vector3<f64>>, Vec<usize>) {
    let n = points.len();
    let tau: Vec<f64> = points.iter().map(|p| (p - points[0]).dot(&axis)).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| tau[a].total_cmp(&tau[b]));
    let mut params: Vec<f64> = Vec::with_capacity(n);
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(n);
    let mut count: Vec<usize> = Vec::with_capacity(n);
    let mut node_of = vec![0usize; n];
    for &i in &order {
        if let (Some(t), Some(p), Some(c)) = (params.last_mut(), out.last_mut(), count.last_mut()) {
            if tau[i] - *t < tol.max(COINCIDENT_TOLERANCE) {
                let k = *c as f64;
                *t = (*t * k + tau[i]) / (k + 1.0);
                *p = (*p * k + points[i]) / (k + 1.0);
                *c += 1;
                node_of[i] = out.len() - 1;
                continue;
            }
        }
        params.push(tau[i]);
        out.push(points[i]);
        count.push(1);
        node_of[i] = out.len() - 1;
    }
    if out.len() < 2 && n >= 2 {
        // a fibre shorter than the tolerance: keep its two halves (along the axis) apart
        let h = n.div_ceil(2);
        let (lo, hi) = order.split_at(h);
        let avg = |idx: &[usize]| {
            (
                idx.iter().map(|&i| tau[i]).sum::<f64>() / idx.len() as f64,
                idx.iter().map(|&i| points[i]).sum::<Vector3<f64>>() / idx.len() as f64,
            )
        };
        let ((ta, a), (tb, b)) = (avg(lo), avg(hi));
        if tb > ta && (b - a).norm() > COINCIDENT_TOLERANCE {
            let mut node_of = vec![0usize; n];
            for &i in hi {
                node_of[i] = 1;
            }
            return (vec![ta, tb], vec![a, b], node_of);
        }
    }
    (params, out, node_of)
}

/// Spline over ṽ of the fibre points of a layer at `u`, and of their ũ-derivatives.
fn layer_spline(layer: &CvsfLayer, u: f64, pchip: bool) -> (CubicSpline3, CubicSpline3) {
    let (p, d): (Vec<_>, Vec<_>) = layer.fibres.iter().map(|f| f.eval(u)).unzip();
    let (p, d) = (apply(&layer.across, p), apply(&layer.across, d));
    (interp(&layer.v, &p, pchip), interp(&layer.v, &d, pchip))
}

/// The CVSF at a fixed ũ.
///
/// # Examples
/// ```
/// use myolattice::architecture::{synthetic::PennateMuscle, Cvsf, ParametricVolume};
/// let set = PennateMuscle::default().digitise(&Default::default());
/// let cvsf = Cvsf::new(&set).unwrap();
/// let slice = cvsf.slice(0.4);
/// // the slice is the CVSF at that ũ
/// for &(v, w) in &[(0.1, 0.9), (0.5, 0.5), (0.8, 0.25)] {
///     assert!((slice.point(v, w) - cvsf.point(0.4, v, w)).norm() < 1e-12);
///     let (x, j) = slice.eval(v, w);
///     let (y, k) = cvsf.point_jacobian(0.4, v, w);
///     assert!((x - y).norm() < 1e-12 && (j - k).norm() < 1e-9 * k.norm());
/// }
/// ```
#[derive(Debug, Clone)]
pub struct CvsfSlice {
    layers: Vec<(CubicSpline3, CubicSpline3)>,
    w: Vec<f64>,
    pchip: bool,
    across: Option<DMatrix<f64>>,
}

impl CvsfSlice {
    /// The point at `(v, w)` of this slice's ũ.
    pub fn point(&self, v: f64, w: f64) -> Vector3<f64> {
        self.column(v).eval(w.clamp(0.0, 1.0))
    }

    /// Point and Jacobian at `(v, w)` of this slice's ũ. For the smoothing (PCHIP)
    /// CVSF, ∂x/∂ṽ is a finite difference and the ∂x/∂ũ column is only the PCHIP of
    /// the fibres' ũ-derivatives (use [`Cvsf::jacobians_at`] for the exact one).
    pub fn eval(&self, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>) {
        let v = v.clamp(0.0, 1.0);
        let w = w.clamp(0.0, 1.0);
        let n = self.layers.len();
        let mut s = Vec::with_capacity(n);
        let mut sv = Vec::with_capacity(n);
        let mut su = Vec::with_capacity(n);
        for (pos, du) in &self.layers {
            let (p, dv) = pos.eval_d1(v);
            s.push(p);
            sv.push(dv);
            su.push(du.eval(v));
        }
        let sp = interp(&self.w, &apply(&self.across, s), self.pchip);
        let (x, dw) = sp.eval_d1(w);
        let du = interp(&self.w, &apply(&self.across, su), self.pchip).eval(w);
        let dv = if self.pchip {
            fd(|t| self.point(t, w), v)
        } else {
            CubicSpline3::new(&self.w, &sv).expect("w̃").eval(w)
        };
        (x, Matrix3::from_columns(&[du, dv, dw]))
    }

    /// The curve w̃ ↦ x at this slice's ũ and the given ṽ.
    pub fn column(&self, v: f64) -> CubicSpline3 {
        let v = v.clamp(0.0, 1.0);
        let s: Vec<_> = self.layers.iter().map(|(p, _)| p.eval(v)).collect();
        interp(&self.w, &apply(&self.across, s), self.pchip)
    }
}

impl ParametricVolume for Cvsf {
    fn point_jacobian(&self, u: f64, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>) {
        self.jacobians_at(u, &[(v, w)])[0]
    }
}
