//! The trivariate tensor-product B-spline solid x(u,v,w) = Σ B_i(u) B_j(v) B_k(w) q_ijk.

use super::knots::{KnotError, KnotVector};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What is wrong with a solid's definition.
///
/// # Examples
/// ```
/// use myolattice::spline::{BSplineSolid, KnotVector, SolidError};
/// use nalgebra::Vector3;
/// let knots = [0, 1, 2].map(|_| KnotVector::uniform(2, 1));
/// // a trilinear solid needs 2 x 2 x 2 control points
/// let e = BSplineSolid::try_new(knots, vec![Vector3::zeros(); 7]).unwrap_err();
/// assert!(matches!(e, SolidError::PointCount { expected: 8, got: 7, .. }));
/// assert_eq!(e.to_string(), "expected 8 control points (2x2x2), got 7");
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolidError {
    /// A knot vector is invalid.
    #[error("knot vector {axis}")]
    Knots {
        /// `u`, `v` or `w`.
        axis: char,
        /// The underlying problem.
        #[source]
        source: KnotError,
    },
    /// Control point count does not match the lattice size.
    #[error("expected {expected} control points ({nu}x{nv}x{nw}), got {got}")]
    PointCount {
        /// n_u·n_v·n_w.
        expected: usize,
        /// Given count.
        got: usize,
        /// n_u.
        nu: usize,
        /// n_v.
        nv: usize,
        /// n_w.
        nw: usize,
    },
    /// A control point coordinate is NaN or infinite.
    #[error("control point {index} (i={i}, j={j}, k={k}) is not finite: {point:?}")]
    NotFinite {
        /// Flat index.
        index: usize,
        /// Lattice index along u.
        i: usize,
        /// Lattice index along v.
        j: usize,
        /// Lattice index along w.
        k: usize,
        /// The point.
        point: [f64; 3],
    },
}

/// A trivariate B-spline solid on the parameter cube \[0,1\]³.
///
/// Control point `(i, j, k)` is stored at flat index `i + n_u (j + n_v k)`;
/// u runs along the fibres, v across the fibres of a layer, w across layers.
///
/// # Examples
/// ```
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// // the unit cube as a tri-quadratic solid
/// let cube = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::new(2.0, 1.0, 0.5));
/// let x = cube.eval(0.5, 0.5, 0.5);
/// assert!((x - Vector3::new(1.0, 0.5, 0.25)).norm() < 1e-12);
/// assert!((cube.volume() - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BSplineSolid {
    knots: [KnotVector; 3],
    size: [usize; 3],
    points: Vec<Vector3<f64>>,
}

impl BSplineSolid {
    /// A solid from knot vectors and control points.
    ///
    /// # Failures
    /// [`SolidError`] when a knot vector does not fit its control point count, or a
    /// control point is not finite.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, KnotVector, SolidError};
    /// use nalgebra::Vector3;
    /// let knots = [0, 1, 2].map(|_| KnotVector::uniform(2, 1));
    /// let mut points: Vec<Vector3<f64>> = (0..8)
    ///     .map(|n| Vector3::new((n & 1) as f64, ((n >> 1) & 1) as f64, (n >> 2) as f64))
    ///     .collect();
    /// let cube = BSplineSolid::try_new(knots.clone(), points.clone()).unwrap();
    /// assert_eq!(cube.eval(0.25, 0.5, 1.0), Vector3::new(0.25, 0.5, 1.0));
    /// // a NaN names the control point and its lattice index
    /// points[6].y = f64::NAN;
    /// let e = BSplineSolid::try_new(knots, points).unwrap_err();
    /// assert!(matches!(e, SolidError::NotFinite { index: 6, i: 0, j: 1, k: 1, .. }));
    /// ```
    pub fn try_new(knots: [KnotVector; 3], points: Vec<Vector3<f64>>) -> Result<Self, SolidError> {
        let size = [
            knots[0].control_count(),
            knots[1].control_count(),
            knots[2].control_count(),
        ];
        let expected = size[0] * size[1] * size[2];
        if points.len() != expected {
            return Err(SolidError::PointCount {
                expected,
                got: points.len(),
                nu: size[0],
                nv: size[1],
                nw: size[2],
            });
        }
        for (index, p) in points.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                let (i, j, k) = (
                    index % size[0],
                    (index / size[0]) % size[1],
                    index / (size[0] * size[1]),
                );
                return Err(SolidError::NotFinite {
                    index,
                    i,
                    j,
                    k,
                    point: [p.x, p.y, p.z],
                });
            }
        }
        Ok(Self {
            knots,
            size,
            points,
        })
    }

    /// A solid from knot vectors and control points.
    ///
    /// # Panics
    /// When [`BSplineSolid::try_new`] fails.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, KnotVector};
    /// use nalgebra::Vector3;
    /// let knots = [0, 1, 2].map(|_| KnotVector::uniform(2, 1));
    /// let points = (0..8)
    ///     .map(|n| Vector3::new((n & 1) as f64, ((n >> 1) & 1) as f64, (n >> 2) as f64))
    ///     .collect();
    /// assert_eq!(BSplineSolid::new(knots, points).size(), [2, 2, 2]);
    /// ```
    pub fn new(knots: [KnotVector; 3], points: Vec<Vector3<f64>>) -> Self {
        Self::try_new(knots, points).expect("invalid B-spline solid")
    }

    /// An axis-aligned box `[lo, hi]` with uniform clamped knots; control points at the
    /// Greville abscissae, so the map is exactly affine.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([5, 4, 3], [3, 2, 1], Vector3::new(1.0, 0.0, 0.0), Vector3::new(3.0, 1.0, 2.0));
    /// assert_eq!(b.degrees(), [3, 2, 1]);
    /// // exactly affine: the centre of the cube maps to the centre of the box
    /// assert!((b.eval(0.5, 0.5, 0.5) - Vector3::new(2.0, 0.5, 1.0)).norm() < 1e-12);
    /// ```
    pub fn from_box(
        size: [usize; 3],
        degrees: [usize; 3],
        lo: Vector3<f64>,
        hi: Vector3<f64>,
    ) -> Self {
        let knots = [0, 1, 2].map(|a| KnotVector::uniform(size[a], degrees[a]));
        let g = [0, 1, 2].map(|a| knots[a].greville());
        let mut points = Vec::with_capacity(size.iter().product());
        for k in 0..size[2] {
            for j in 0..size[1] {
                for i in 0..size[0] {
                    let t = Vector3::new(g[0][i], g[1][j], g[2][k]);
                    points.push(lo + (hi - lo).component_mul(&t));
                }
            }
        }
        Self::new(knots, points)
    }

    /// Applies `f` to every control point (e.g. a rigid motion).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::{Rotation3, Vector3};
    /// let b = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::new(2.0, 1.0, 0.5));
    /// let r = Rotation3::from_euler_angles(0.3, -0.2, 1.1);
    /// let moved = b.map_points(|p| r * p + Vector3::new(5.0, 0.0, -1.0));
    /// // a rigid motion keeps the volume
    /// assert!((moved.volume() - b.volume()).abs() < 1e-12);
    /// ```
    pub fn map_points(&self, f: impl Fn(&Vector3<f64>) -> Vector3<f64>) -> Self {
        Self {
            knots: self.knots.clone(),
            size: self.size,
            points: self.points.iter().map(f).collect(),
        }
    }

    /// Knot vectors in u, v, w.
    pub fn knots(&self) -> &[KnotVector; 3] {
        &self.knots
    }
    /// Degrees in u, v, w.
    pub fn degrees(&self) -> [usize; 3] {
        [
            self.knots[0].degree(),
            self.knots[1].degree(),
            self.knots[2].degree(),
        ]
    }
    /// Lattice size (n_u, n_v, n_w).
    pub fn size(&self) -> [usize; 3] {
        self.size
    }
    /// Control points, flat index `i + n_u (j + n_v k)`.
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.points
    }
    /// Mutable control points (the count is fixed).
    pub fn points_mut(&mut self) -> &mut [Vector3<f64>] {
        &mut self.points
    }
    /// Flat index of control point (i, j, k).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([4, 3, 2], [2, 2, 1], Vector3::zeros(), Vector3::repeat(1.0));
    /// assert_eq!(b.index(1, 2, 1), 1 + 4 * (2 + 3 * 1));
    /// assert_eq!(b.lattice_index(b.index(3, 0, 1)), [3, 0, 1]);
    /// ```
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.size[0] * (j + self.size[1] * k)
    }
    /// Lattice index (i, j, k) of a flat index.
    #[inline]
    pub fn lattice_index(&self, index: usize) -> [usize; 3] {
        [
            index % self.size[0],
            (index / self.size[0]) % self.size[1],
            index / (self.size[0] * self.size[1]),
        ]
    }

    /// The point x(u, v, w). Parameters outside \[0,1\] are clamped.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(3.0, 2.0, 1.0));
    /// assert!((b.eval(1.0, 0.5, 0.0) - Vector3::new(3.0, 1.0, 0.0)).norm() < 1e-12);
    /// // clamped outside the cube
    /// assert_eq!(b.eval(2.0, 0.5, 0.0), b.eval(1.0, 0.5, 0.0));
    /// ```
    pub fn eval(&self, u: f64, v: f64, w: f64) -> Vector3<f64> {
        self.eval_jacobian_impl(u, v, w, false).0
    }

    /// The point and its Jacobian ∂x/∂(u,v,w) (columns ∂x/∂u, ∂x/∂v, ∂x/∂w).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(3.0, 2.0, 1.0));
    /// let (_, j) = b.eval_jacobian(0.2, 0.7, 0.4);
    /// assert!((j.determinant() - 6.0).abs() < 1e-12);
    /// ```
    pub fn eval_jacobian(&self, u: f64, v: f64, w: f64) -> (Vector3<f64>, Matrix3<f64>) {
        self.eval_jacobian_impl(u, v, w, true)
    }

    /// Evaluates points and Jacobians at many parameters into `out` (same length as `params`).
    ///
    /// # Panics
    /// If `out.len() != params.len()`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::{Matrix3, Vector3};
    /// let b = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::repeat(2.0));
    /// let params = [[0.0, 0.0, 0.0], [0.5, 0.25, 1.0]];
    /// let mut out = vec![(Vector3::zeros(), Matrix3::zeros()); params.len()];
    /// b.eval_batch(&params, &mut out);
    /// assert!((out[1].0 - Vector3::new(1.0, 0.5, 2.0)).norm() < 1e-12);
    /// assert!((out[0].1.determinant() - 8.0).abs() < 1e-12);
    /// ```
    pub fn eval_batch(&self, params: &[[f64; 3]], out: &mut [(Vector3<f64>, Matrix3<f64>)]) {
        assert_eq!(params.len(), out.len(), "eval_batch: output length");
        for (p, o) in params.iter().zip(out.iter_mut()) {
            *o = self.eval_jacobian(p[0], p[1], p[2]);
        }
    }

    #[inline]
    fn eval_jacobian_impl(
        &self,
        u: f64,
        v: f64,
        w: f64,
        jac: bool,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let nd = usize::from(jac);
        let [pu, pv, pw] = self.degrees();
        let bu = self.knots[0].basis_ders(u, nd);
        let bv = self.knots[1].basis_ders(v, nd);
        let bw = self.knots[2].basis_ders(w, nd);
        let (iu, iv, iw) = (bu.first(pu), bv.first(pv), bw.first(pw));
        let mut x = Vector3::zeros();
        let mut du = Vector3::zeros();
        let mut dv = Vector3::zeros();
        let mut dw = Vector3::zeros();
        for c in 0..=pw {
            let (nw, dnw) = (bw.values[0][c], bw.values[1][c]);
            for b in 0..=pv {
                let (nv, dnv) = (bv.values[0][b], bv.values[1][b]);
                // partial sums over u for this (j, k) row
                let row = self.index(iu, iv + b, iw + c);
                let mut s = Vector3::zeros();
                let mut su = Vector3::zeros();
                for a in 0..=pu {
                    let q = &self.points[row + a];
                    s += q * bu.values[0][a];
                    if jac {
                        su += q * bu.values[1][a];
                    }
                }
                x += s * (nv * nw);
                if jac {
                    du += su * (nv * nw);
                    dv += s * (dnv * nw);
                    dw += s * (nv * dnw);
                }
            }
        }
        (x, Matrix3::from_columns(&[du, dv, dw]))
    }

    /// Searches det J on a grid of `per_span + 1` samples per knot span in each direction
    /// (including the span ends) and returns the first sample with det J ≤ `min_det`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let mut b = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::repeat(1.0));
    /// assert_eq!(b.find_inverted(4, 0.0), None);
    /// // pull a corner control point through the opposite face: the solid folds there
    /// let c = b.index(2, 2, 2);
    /// b.points_mut()[c] = Vector3::new(-1.0, -1.0, -1.0);
    /// let (at, det) = b.find_inverted(4, 0.0).expect("a fold");
    /// assert!(det <= 0.0 && at.iter().all(|t| (0.0..=1.0).contains(t)));
    /// ```
    pub fn find_inverted(&self, per_span: usize, min_det: f64) -> Option<([f64; 3], f64)> {
        let grids = [0, 1, 2].map(|a| {
            let br = self.knots[a].distinct_breakpoints();
            let mut g = Vec::new();
            for s in 0..br.len() - 1 {
                for t in 0..per_span {
                    g.push(br[s] + (br[s + 1] - br[s]) * t as f64 / per_span as f64);
                }
            }
            g.push(1.0);
            g
        });
        let sign = self.orientation();
        for &w in &grids[2] {
            for &v in &grids[1] {
                for &u in &grids[0] {
                    let d = sign * self.eval_jacobian(u, v, w).1.determinant();
                    if d <= min_det || !d.is_finite() {
                        return Some(([u, v, w], d));
                    }
                }
            }
        }
        None
    }

    /// +1 if the parameterisation is right-handed at the centre, else −1.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([2, 2, 2], [1, 1, 1], Vector3::zeros(), Vector3::repeat(1.0));
    /// assert_eq!(b.orientation(), 1.0);
    /// // a mirror image is left-handed
    /// assert_eq!(b.map_points(|p| Vector3::new(-p.x, p.y, p.z)).orientation(), -1.0);
    /// ```
    pub fn orientation(&self) -> f64 {
        if self.eval_jacobian(0.5, 0.5, 0.5).1.determinant() >= 0.0 {
            1.0
        } else {
            -1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn wavy() -> BSplineSolid {
        let b = BSplineSolid::from_box(
            [5, 4, 6],
            [3, 2, 3],
            Vector3::zeros(),
            Vector3::new(0.04, 0.02, 0.08),
        );
        b.map_points(|p| {
            p + Vector3::new(
                0.003 * (40.0 * p.z).sin(),
                0.002 * (p.x * 70.0).cos(),
                0.001 * p.y * 50.0,
            )
        })
    }

    #[test]
    fn affine_box_is_exact() {
        let lo = Vector3::new(-1.0, 2.0, 0.5);
        let hi = Vector3::new(1.0, 2.5, 3.0);
        let b = BSplineSolid::from_box([6, 5, 7], [3, 2, 4], lo, hi);
        for &(u, v, w) in &[(0.0, 0.0, 0.0), (0.31, 0.77, 0.05), (1.0, 1.0, 1.0)] {
            let (x, j) = b.eval_jacobian(u, v, w);
            let want = lo + (hi - lo).component_mul(&Vector3::new(u, v, w));
            assert!((x - want).norm() < 1e-12);
            assert!((j - Matrix3::from_diagonal(&(hi - lo))).norm() < 1e-11);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let b = wavy();
        let h = 1e-6;
        for &(u, v, w) in &[(0.13, 0.52, 0.77), (0.6, 0.1, 0.35)] {
            let (_, j) = b.eval_jacobian(u, v, w);
            for (c, d) in [
                (0usize, Vector3::<f64>::x()),
                (1, Vector3::y()),
                (2, Vector3::z()),
            ] {
                let fd = (b.eval(u + h * d.x, v + h * d.y, w + h * d.z)
                    - b.eval(u - h * d.x, v - h * d.y, w - h * d.z))
                    / (2.0 * h);
                assert!((j.column(c) - fd).norm() < 1e-7, "column {c}");
            }
        }
    }

    #[test]
    fn rigid_motion_commutes_with_evaluation() {
        let b = wavy();
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let t = Vector3::new(0.5, -0.2, 0.1);
        let moved = b.map_points(|p| r * p + t);
        let x = b.eval(0.4, 0.3, 0.9);
        assert!((moved.eval(0.4, 0.3, 0.9) - (r * x + t)).norm() < 1e-14);
    }

    #[test]
    fn rejects_wrong_counts_and_nan() {
        let kv = [
            KnotVector::uniform(3, 2),
            KnotVector::uniform(3, 2),
            KnotVector::uniform(3, 2),
        ];
        let e = BSplineSolid::try_new(kv.clone(), vec![Vector3::zeros(); 26]).unwrap_err();
        assert!(matches!(
            e,
            SolidError::PointCount {
                expected: 27,
                got: 26,
                ..
            }
        ));
        let mut pts = vec![Vector3::zeros(); 27];
        pts[14].y = f64::NAN;
        let e = BSplineSolid::try_new(kv, pts).unwrap_err();
        assert!(
            matches!(
                e,
                SolidError::NotFinite {
                    index: 14,
                    i: 2,
                    j: 1,
                    k: 1,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn finds_inverted_region() {
        let mut b = BSplineSolid::from_box(
            [4, 4, 4],
            [2, 2, 2],
            Vector3::zeros(),
            Vector3::new(1.0, 1.0, 1.0),
        );
        assert!(b.find_inverted(4, 0.0).is_none());
        // fold a corner through the solid
        let idx = b.index(3, 3, 3);
        b.points_mut()[idx] = Vector3::new(-2.0, -2.0, -2.0);
        let (at, det) = b.find_inverted(4, 0.0).expect("inversion not found");
        assert!(det <= 0.0 && at.iter().all(|&t| t > 0.4));
    }
}
