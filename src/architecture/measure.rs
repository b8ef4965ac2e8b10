//! Fibres of a solid: streamlines, arc lengths, pennation angles, Sobol seeds, statistics.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::cvsf::ParametricVolume;
use super::quadrature::integrate_adaptive;
use crate::spline::BSplineSolid;

/// Relative tolerance of the fibre arc length ([`fibre_length`]).
pub const LENGTH_REL_TOL: f64 = 1e-9;

impl ParametricVolume for BSplineSolid {
    fn point(&self, u: f64, v: f64, w: f64) -> Vector3<f64> {
        self.eval(u, v, w)
    }
    fn point_jacobian(&self, u: f64, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>) {
        self.eval_jacobian(u, v, w)
    }
    fn u_breaks(&self) -> Vec<f64> {
        let b = self.knots()[0].distinct_breakpoints();
        b[1..b.len() - 1].to_vec()
    }
}

/// End of a fibre.
///
/// # Examples
/// ```
/// use myolattice::architecture::{pennation, FibreEnd};
/// # use myolattice::spline::BSplineSolid;
/// # use nalgebra::Vector3;
/// // a box L × W × H sheared so the fibres (along x) meet the u faces at atan(H / c)
/// let (l, w, h, c): (f64, f64, f64, f64) = (0.06, 0.03, 0.01, 0.02);
/// let mut b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(l, w, h));
/// for p in b.points_mut() {
///     p.x += c / h * p.z;
/// }
/// let alpha = (h / c).atan();
/// // both end faces are parallel: the same angle at either end
/// for end in [FibreEnd::Start, FibreEnd::End] {
///     assert!((pennation(&b, 0.5, 0.5, end).unwrap() - alpha).abs() < 1e-12);
/// }
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FibreEnd {
    /// ũ = 0 (the U0 face).
    Start,
    /// ũ = 1 (the U1 face).
    End,
}

/// The fibre through `(v, w)` (the iso-parametric u-curve) sampled at `n ≥ 2`
/// # Examples
/// ```
/// use myolattice::architecture::streamline;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(0.04, 0.02, 0.01));
/// let s = streamline(&b, 0.25, 0.5, 5);
/// assert_eq!(s.len(), 5);
/// // on a box the u-curve is a straight line from the U0 face to the U1 face at constant (y, z)
/// for (i, p) in s.iter().enumerate() {
///     let want = Vector3::new(0.04 * i as f64 / 4.0, 0.02 * 0.25, 0.01 * 0.5);
///     assert!((p - want).norm() < 1e-15);
/// }
/// assert_eq!(streamline(&b, 0.25, 0.5, 0).len(), 2); // at least both ends
/// ```
/// equally spaced values of u.
pub fn streamline<V: ParametricVolume + ?Sized>(
    vol: &V,
    v: f64,
    w: f64,
    n: usize,
) -> Vec<Vector3<f64>> {
    let n = n.max(2);
    (0..n)
        .map(|i| vol.point(i as f64 / (n - 1) as f64, v, w))
        .collect()
}

/// Arc length of the fibre through `(v, w)`: `∫₀¹ |∂x/∂u| du` by adaptive
/// Gauss–Legendre quadrature (split at the u-knots) to [`LENGTH_REL_TOL`].
///
/// # Examples
/// ```
/// use myolattice::architecture::fibre_length;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(0.04, 0.02, 0.01));
/// assert!((fibre_length(&b, 0.3, 0.7) - 0.04).abs() < 1e-12);
/// ```
pub fn fibre_length<V: ParametricVolume + ?Sized>(vol: &V, v: f64, w: f64) -> f64 {
    fibre_length_tol(vol, v, w, LENGTH_REL_TOL)
}

///
/// # Examples
/// ```
/// use myolattice::architecture::{fibre_length, fibre_length_tol};
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let mut b = BSplineSolid::from_box([5, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(0.05, 0.02, 0.01));
/// // bend the fibres: lift the middle control points in z
/// for i in 1..4 {
///     for k in 0..3 {
///         for j in 0..3 {
///             let c = b.index(i, j, k);
///             b.points_mut()[c].z += 0.01;
///         }
///     }
/// }
/// let fine = fibre_length(&b, 0.5, 0.5);
/// let coarse = fibre_length_tol(&b, 0.5, 0.5, 1e-4);
/// assert!((coarse - fine).abs() <= 1e-4 * fine);
/// assert!(fine > 0.05); // longer than the chord of the bent fibre
/// ```
/// [`fibre_length`] with a chosen relative tolerance.
pub fn fibre_length_tol<V: ParametricVolume + ?Sized>(
    vol: &V,
    v: f64,
    w: f64,
    rel_tol: f64,
) -> f64 {
    let breaks = vol.u_breaks();
    integrate_adaptive(
        |u| vol.point_jacobian(u, v, w).1.column(0).norm(),
        0.0,
        1.0,
        &breaks,
        rel_tol,
    )
}

/// Pennation angle (radians) of the fibre through `(v, w)` at one end: the
/// angle between the fibre tangent `t = ∂x/∂u` and the tangent plane of the
/// end face (spanned by `∂x/∂v` and `∂x/∂w`, normal `n = ∂x/∂v × ∂x/∂w`),
/// i.e. `asin(|t̂·n̂|)` = 90° − the angle between fibre and face normal.
///
/// # Examples
/// ```
/// use myolattice::architecture::{pennation, FibreEnd};
/// # use myolattice::spline::BSplineSolid;
/// # use nalgebra::Vector3;
/// // a box L × W × H sheared so the fibres (along x) meet the u faces at atan(H / c)
/// let (l, w, h, c): (f64, f64, f64, f64) = (0.06, 0.03, 0.01, 0.02);
/// let mut b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(l, w, h));
/// for p in b.points_mut() {
///     p.x += c / h * p.z;
/// }
/// let alpha = (h / c).atan();
/// assert!((pennation(&b, 0.2, 0.8, FibreEnd::Start).unwrap() - alpha).abs() < 1e-12);
/// // an unsheared box: fibres normal to the end faces
/// let cube = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::repeat(0.01));
/// let right = pennation(&cube, 0.5, 0.5, FibreEnd::End).unwrap();
/// assert!((right - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
/// `None` if the tangent or the face is degenerate there.
pub fn pennation<V: ParametricVolume + ?Sized>(
    vol: &V,
    v: f64,
    w: f64,
    end: FibreEnd,
) -> Option<f64> {
    let u = match end {
        FibreEnd::Start => 0.0,
        FibreEnd::End => 1.0,
    };
    let (_, j) = vol.point_jacobian(u, v, w);
    angle_to_plane(
        &j.column(0).into_owned(),
        &j.column(1).into_owned(),
        &j.column(2).into_owned(),
    )
}

///
/// # Examples
/// ```
/// use myolattice::architecture::angle_to_plane;
/// use nalgebra::Vector3;
/// use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
/// let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
/// assert!(angle_to_plane(&(x + y), &x, &y).unwrap().abs() < 1e-15); // in the plane
/// assert!((angle_to_plane(&z, &x, &y).unwrap() - FRAC_PI_2).abs() < 1e-15); // along the normal
/// assert!((angle_to_plane(&-(x + z), &x, &y).unwrap() - FRAC_PI_4).abs() < 1e-15); // sign-free
/// assert_eq!(angle_to_plane(&z, &x, &(x * 2.0)), None); // a degenerate plane
/// ```
/// Angle between direction `t` and the plane spanned by `a` and `b` (radians, in [0, π/2]).
pub fn angle_to_plane(t: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> Option<f64> {
    let n = a.cross(b);
    let (tn, nn) = (t.norm(), n.norm());
    if !(tn > 0.0 && nn > 0.0 && tn.is_finite() && nn.is_finite()) {
        return None;
    }
    let s = (t.dot(&n) / (tn * nn)).abs().min(1.0);
    Some(s.asin())
}

/// Fibre seeds `(v, w)` over the cross-section `[0,1]²`: points 1, 2, …, n of
/// the unscrambled 2-D Sobol sequence with Joe–Kuo (new-joe-kuo-6.21201)
/// direction numbers (crate `sobol`, `JoeKuoD6::standard()`).
///
/// Point 0 of the sequence is the origin, a corner of the cross-section (a fibre
/// on two faces of the solid), so it is skipped: seed `i` is Sobol point `i + 1`,
/// identical to scipy's `qmc.Sobol(d=2, scramble=False).random(n + 1)[1:]`.
/// No seed lies on the boundary; the first is the centre (½, ½).
///
/// # Examples
/// ```
/// let s = myolattice::architecture::sobol_seeds(3);
/// assert_eq!(s, vec![[0.5, 0.5], [0.75, 0.25], [0.25, 0.75]]);
/// ```
pub fn sobol_seeds(n: usize) -> Vec<[f64; 2]> {
    use sobol::params::JoeKuoD6;
    use sobol::Sobol;
    let params = JoeKuoD6::standard();
    Sobol::<f64>::new(2, &params)
        .skip(1)
        .take(n)
        .map(|p| [p[0], p[1]])
        .collect()
}

/// Measurements of one fibre.
///
/// # Examples
/// ```
/// use myolattice::architecture::measure_fibres;
/// # use myolattice::spline::BSplineSolid;
/// # use nalgebra::Vector3;
/// // a box L × W × H sheared so the fibres (along x) meet the u faces at atan(H / c)
/// let (l, w, h, c): (f64, f64, f64, f64) = (0.06, 0.03, 0.01, 0.02);
/// let mut b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(l, w, h));
/// for p in b.points_mut() {
///     p.x += c / h * p.z;
/// }
/// let alpha = (h / c).atan();
/// let m = measure_fibres(&b, &[[0.3, 0.6]]).unwrap()[0];
/// assert_eq!((m.v, m.w), (0.3, 0.6));
/// assert!((m.length - l).abs() < 1e-12); // the shear moves fibres along x, not their length
/// assert!((m.pennation_start - alpha).abs() < 1e-12 && (m.pennation_end - alpha).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FibreMeasure {
    /// Seed parameter v.
    pub v: f64,
    /// Seed parameter w.
    pub w: f64,
    /// Arc length (m).
    pub length: f64,
    /// Pennation at ũ = 0 (radians).
    pub pennation_start: f64,
    /// Pennation at ũ = 1 (radians).
    pub pennation_end: f64,
}

/// A fibre whose measurement is undefined.
///
/// # Examples
/// ```
/// use myolattice::architecture::{measure_fibres, MeasureError};
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// // a box flattened to zero thickness: fibres have a length but the end faces no area
/// let mut b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(0.04, 0.02, 0.01));
/// for p in b.points_mut() {
///     p.z = 0.0;
/// }
/// let err = measure_fibres(&b, &[[0.5, 0.25]]).unwrap_err();
/// assert_eq!(err, MeasureError::Degenerate { v: 0.5, w: 0.25, end: "start" });
/// assert!(err.to_string().contains("(v, w) = (0.500000, 0.250000)"));
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    /// Degenerate tangent or end face.
    #[error("fibre at (v, w) = ({v:.6}, {w:.6}): pennation undefined at the {end} end (degenerate tangent or face)")]
    Degenerate {
        /// Seed v.
        v: f64,
        /// Seed w.
        w: f64,
        /// "start" or "end".
        end: &'static str,
    },
    /// Length not finite or not positive.
    #[error("fibre at (v, w) = ({v:.6}, {w:.6}): length {length} is not a positive number")]
    BadLength {
        /// Seed v.
        v: f64,
        /// Seed w.
        w: f64,
        /// The value found.
        length: f64,
    },
}

/// Measures length and both pennation angles of the fibre through each seed.
///
/// # Examples
/// ```
/// use myolattice::architecture::{measure_fibres, sobol_seeds};
/// # use myolattice::spline::BSplineSolid;
/// # use nalgebra::Vector3;
/// // a box L × W × H sheared so the fibres (along x) meet the u faces at atan(H / c)
/// let (l, w, h, c): (f64, f64, f64, f64) = (0.06, 0.03, 0.01, 0.02);
/// let mut b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(l, w, h));
/// for p in b.points_mut() {
///     p.x += c / h * p.z;
/// }
/// let alpha = (h / c).atan();
/// let seeds = sobol_seeds(8);
/// let m = measure_fibres(&b, &seeds).unwrap();
/// assert_eq!(m.len(), 8);
/// for (f, s) in m.iter().zip(&seeds) {
///     assert_eq!([f.v, f.w], *s);
///     assert!((f.length - l).abs() < 1e-12 && (f.pennation_end - alpha).abs() < 1e-12);
/// }
/// ```
/// Measures length and both pennation angles of the fibre through each seed.
pub fn measure_fibres<V: ParametricVolume + ?Sized>(
    vol: &V,
    seeds: &[[f64; 2]],
) -> Result<Vec<FibreMeasure>, MeasureError> {
    seeds
        .iter()
        .map(|&[v, w]| {
            let length = fibre_length(vol, v, w);
            if !(length > 0.0 && length.is_finite()) {
                return Err(MeasureError::BadLength { v, w, length });
            }
            let ps = pennation(vol, v, w, FibreEnd::Start).ok_or(MeasureError::Degenerate {
                v,
                w,
                end: "start",
            })?;
            let pe = pennation(vol, v, w, FibreEnd::End).ok_or(MeasureError::Degenerate {
                v,
                w,
                end: "end",
            })?;
            Ok(FibreMeasure {
                v,
                w,
                length,
                pennation_start: ps,
                pennation_end: pe,
            })
        })
        .collect()
}

/// Summary statistics of a sample.
///
/// # Examples
/// ```
/// use myolattice::architecture::Stats;
/// let s = Stats::of([1.0, 2.0, 3.0, 4.0]);
/// assert_eq!((s.n, s.mean, s.min, s.max), (4, 2.5, 1.0, 4.0));
/// // sample SD: Σ(x − 2.5)² = 5, over n − 1 = 3
/// assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
/// assert_eq!(Stats::of([7.0]).sd, 0.0);
/// assert_eq!(Stats::of(std::iter::empty()).n, 0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Sample size.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 for n ≤ 1).
    pub sd: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// Statistics of `values` (all zero for an empty sample).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().collect();
        let n = v.len();
        if n == 0 {
            return Self {
                n,
                mean: 0.0,
                sd: 0.0,
                min: 0.0,
                max: 0.0,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Self {
            n,
            mean,
            sd: var.sqrt(),
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// Summary of a set of fibre measurements.
///
/// # Examples
/// ```
/// use myolattice::architecture::{measure_fibres, sobol_seeds, FibreSummary};
/// # use myolattice::spline::BSplineSolid;
/// # use nalgebra::Vector3;
/// // a box L × W × H sheared so the fibres (along x) meet the u faces at atan(H / c)
/// let (l, w, h, c): (f64, f64, f64, f64) = (0.06, 0.03, 0.01, 0.02);
/// let mut b = BSplineSolid::from_box([4, 3, 3], [3, 2, 2], Vector3::zeros(), Vector3::new(l, w, h));
/// for p in b.points_mut() {
///     p.x += c / h * p.z;
/// }
/// let alpha = (h / c).atan();
/// let s = FibreSummary::of(&measure_fibres(&b, &sobol_seeds(16)).unwrap());
/// assert_eq!(s.length_m.n, 16);
/// assert!((s.length_m.mean - l).abs() < 1e-12 && s.length_m.sd < 1e-12);
/// // angles are summarised in degrees
/// assert!((s.pennation_start_deg.mean - alpha.to_degrees()).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FibreSummary {
    /// Fibre length (m).
    pub length_m: Stats,
    /// Pennation at ũ = 0 (degrees).
    pub pennation_start_deg: Stats,
    /// Pennation at ũ = 1 (degrees).
    pub pennation_end_deg: Stats,
}

impl FibreSummary {
    /// Summarises measurements.
    pub fn of(m: &[FibreMeasure]) -> Self {
        Self {
            length_m: Stats::of(m.iter().map(|f| f.length)),
            pennation_start_deg: Stats::of(m.iter().map(|f| f.pennation_start.to_degrees())),
            pennation_end_deg: Stats::of(m.iter().map(|f| f.pennation_end.to_degrees())),
        }
    }
}
