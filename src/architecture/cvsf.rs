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

use nalgebra::{Matrix3, Vector3};

use super::cubic::CubicSpline3;
use super::fibre_set::FibreSet;
use super::quadrature::{gauss_legendre_10, integrate_adaptive};

/// A parametric volume `x(u,v,w)` on `[0,1]³` with its Jacobian.
///
/// Implemented by the [`Cvsf`] and by the fitted B-spline solid, so the fibre
/// measurements ([`super::fibre_length`], [`super::pennation`]) work on both.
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
        let spline = CubicSpline3::new(&t, points)?;
        let mut cum = Vec::with_capacity(points.len());
        cum.push(0.0);
        for i in 0..t.len() - 1 {
            let seg = integrate_adaptive(|x| spline.deriv(x).norm(), t[i], t[i + 1], &[], 1e-13);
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

    /// Normalised arc-length parameter ũ of digitized point `i`.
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
}

/// Error building a CVSF.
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
    #[error("region '{region}': layer {layer}, fibre {fibre}: cannot build the fibre curve")]
    BadFibre {
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
        /// Fibre index.
        fibre: i64,
    },
}

const AVG_SAMPLES: usize = 33;

/// A digitized point together with its CVSF parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DigitisedPoint {
    /// The point (metres).
    pub point: Vector3<f64>,
    /// Its parameters (ũ, ṽ, w̃).
    pub params: [f64; 3],
    /// Source row in the fibre file (0 if unknown).
    pub row: u64,
}

impl Cvsf {
    /// Builds the CVSF of a validated fibre set.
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
                    })?,
                );
            }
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
                    return Err(CvsfError::Degenerate {
                        region: set.region.clone(),
                        what: format!(
                            "fibres {} and {} of layer {}",
                            layer.fibres[j - 1].id,
                            layer.fibres[j].id,
                            layer.id
                        ),
                        distance: mean,
                    });
                }
                v[j] = v[j - 1] + mean;
            }
            let total = v[v.len() - 1];
            v.iter_mut().for_each(|x| *x /= total);
            layers.push(CvsfLayer {
                id: layer.id,
                fibres,
                v,
            });
        }
        // w̃ by cumulative mean distance between neighbouring layer surfaces
        let n_layers = layers.len();
        let mut sums = vec![0.0; n_layers];
        for su in 0..AVG_SAMPLES {
            let u = su as f64 / (AVG_SAMPLES - 1) as f64;
            let splines: Vec<CubicSpline3> = layers.iter().map(|l| layer_spline(l, u).0).collect();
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
        };
        // Orientation from the sum of det J over a 7×7×7 grid (a signed volume
        // estimate): robust against local wiggles of noisy fibres.
        let grid: Vec<f64> = (0..7).map(|i| (i as f64 + 0.5) / 7.0).collect();
        let mut signed = 0.0;
        for &u in &grid {
            let slice = cvsf.slice(u);
            for &v in &grid {
                for &w in &grid {
                    signed += slice.eval(v, w).1.determinant();
                }
            }
        }
        if signed < 0.0 {
            cvsf.layers.reverse();
            cvsf.layer_index.reverse();
            cvsf.w = cvsf.w.iter().rev().map(|x| 1.0 - x).collect();
        }
        Ok(cvsf)
    }

    /// Region name of the fibre set.
    pub fn region(&self) -> &str {
        &self.region
    }

    /// The w̃ parameter of each CVSF layer (increasing).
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

    /// The ṽ parameters of the fibres of CVSF layer `k` (in fibre order).
    pub fn fibre_params(&self, k: usize) -> &[f64] {
        &self.layers[k].v
    }

    /// The arc-length curve of fibre `j` in CVSF layer `k`.
    pub fn fibre(&self, k: usize, j: usize) -> &FibreCurve {
        &self.layers[k].fibres[j]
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
                        params: [curve.node_u(i), self.layers[k].v[j], self.w[k]],
                        row: fib.rows[i],
                    });
                }
            }
        }
        out
    }

    /// The CVSF restricted to one value of ũ (cheap repeated evaluation in ṽ, w̃).
    pub fn slice(&self, u: f64) -> CvsfSlice {
        let layers = self.layers.iter().map(|l| layer_spline(l, u)).collect();
        CvsfSlice {
            layers,
            w: self.w.clone(),
        }
    }

    /// Samples the CVSF on the tensor grid `us × vs × ws`; index `i + n_u·(j + n_v·k)`.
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
}

/// Spline over ṽ of the fibre points of a layer at `u`, and of their ũ-derivatives.
fn layer_spline(layer: &CvsfLayer, u: f64) -> (CubicSpline3, CubicSpline3) {
    let (p, d): (Vec<_>, Vec<_>) = layer.fibres.iter().map(|f| f.eval(u)).unzip();
    (
        CubicSpline3::new(&layer.v, &p).expect("ṽ strictly increasing"),
        CubicSpline3::new(&layer.v, &d).expect("ṽ strictly increasing"),
    )
}

/// The CVSF at a fixed ũ.
#[derive(Debug, Clone)]
pub struct CvsfSlice {
    layers: Vec<(CubicSpline3, CubicSpline3)>,
    w: Vec<f64>,
}

impl CvsfSlice {
    /// Point and Jacobian at `(v, w)` of this slice's ũ.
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
        let sp = CubicSpline3::new(&self.w, &s).expect("w̃ strictly increasing");
        let (x, dw) = sp.eval_d1(w);
        let dv = CubicSpline3::new(&self.w, &sv).expect("w̃").eval(w);
        let du = CubicSpline3::new(&self.w, &su).expect("w̃").eval(w);
        (x, Matrix3::from_columns(&[du, dv, dw]))
    }

    /// The curve w̃ ↦ x at this slice's ũ and the given ṽ.
    pub fn column(&self, v: f64) -> CubicSpline3 {
        let v = v.clamp(0.0, 1.0);
        let s: Vec<_> = self.layers.iter().map(|(p, _)| p.eval(v)).collect();
        CubicSpline3::new(&self.w, &s).expect("w̃ strictly increasing")
    }
}

impl ParametricVolume for Cvsf {
    fn point_jacobian(&self, u: f64, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>) {
        self.slice(u).eval(v, w)
    }
}
