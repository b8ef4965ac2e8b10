//! Interpolating cubic splines of points in ℝ³ (not-a-knot end conditions).
//!
//! Used by the continuous volume sampling function ([`super::Cvsf`]) in all three
//! directions. The spline is stored in Hermite form (values and first
//! derivatives at the nodes), which makes evaluation and differentiation cheap.
//! With ≥ 4 nodes the end conditions are *not-a-knot* (as scipy's
//! `CubicSpline(bc_type="not-a-knot")`): the spline is C² and reproduces cubic
//! polynomials exactly. With 3 nodes it is the interpolating parabola, with 2
//! the straight segment.

use nalgebra::Vector3;

/// A C² interpolating cubic spline `x ↦ y(x) ∈ ℝ³` through strictly increasing nodes.
///
/// # Examples
/// ```
/// use myolattice::architecture::CubicSpline3;
/// use nalgebra::Vector3;
/// let xs = [0.0, 1.0, 2.5, 3.0];
/// let ys: Vec<_> = xs.iter().map(|&x: &f64| Vector3::new(x, x * x, x.powi(3))).collect();
/// let s = CubicSpline3::new(&xs, &ys).unwrap();
/// let y = s.eval(1.7);
/// assert!((y - Vector3::new(1.7, 1.7f64.powi(2), 1.7f64.powi(3))).norm() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct CubicSpline3 {
    x: Vec<f64>,
    y: Vec<Vector3<f64>>,
    m: Vec<Vector3<f64>>,
}

impl CubicSpline3 {
    /// Builds the spline; `None` if fewer than 2 nodes, lengths differ, or the
    /// nodes are not strictly increasing and finite.
    pub fn new(x: &[f64], y: &[Vector3<f64>]) -> Option<Self> {
        let n = x.len();
        if n < 2 || y.len() != n {
            return None;
        }
        if !strictly_increasing(x) {
            return None;
        }
        let m = slopes(x, y);
        Some(Self {
            x: x.to_vec(),
            y: y.to_vec(),
            m,
        })
    }

    /// A cubic Hermite spline from node values `y` and node slopes `m`; `None` on
    /// the same conditions as [`CubicSpline3::new`] or if `m` has another length.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::CubicSpline3;
    /// use nalgebra::Vector3;
    /// let y = [Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0)];
    /// let m = [Vector3::new(1.0, 0.0, 0.0); 2];
    /// let s = CubicSpline3::from_hermite(&[0.0, 1.0], &y, &m).unwrap();
    /// assert!((s.eval(0.25).x - 0.25).abs() < 1e-15);
    /// ```
    pub fn from_hermite(x: &[f64], y: &[Vector3<f64>], m: &[Vector3<f64>]) -> Option<Self> {
        let n = x.len();
        if n < 2 || y.len() != n || m.len() != n {
            return None;
        }
        if !strictly_increasing(x) {
            return None;
        }
        Some(Self {
            x: x.to_vec(),
            y: y.to_vec(),
            m: m.to_vec(),
        })
    }

    /// The shape-preserving piecewise cubic Hermite interpolant (PCHIP, Fritsch–Carlson
    /// slopes with the three-point end formula, as `scipy.interpolate.PchipInterpolator`),
    /// applied to each coordinate: C¹, and on every interval each coordinate stays between
    /// its two node values (no overshoot, monotone data stay monotone).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::CubicSpline3;
    /// use nalgebra::Vector3;
    /// // a step: a cubic spline rings, PCHIP does not
    /// let xs = [0.0, 1.0, 1.01, 2.0, 3.0];
    /// let ys: Vec<_> = [0.0, 0.0, 1.0, 1.0, 1.0].iter().map(|&v| Vector3::new(v, 0.0, 0.0)).collect();
    /// let s = CubicSpline3::pchip(&xs, &ys).unwrap();
    /// assert!((0..=300).all(|i| { let x = s.eval(i as f64 / 100.0).x; (0.0..=1.0).contains(&x) }));
    /// ```
    pub fn pchip(x: &[f64], y: &[Vector3<f64>]) -> Option<Self> {
        // the slopes need what `from_hermite` checks: ≥ 2 nodes, as many values, x increasing
        let valid = x.len() >= 2 && y.len() == x.len() && strictly_increasing(x);
        Self::from_hermite(x, y, &valid.then(|| pchip_slopes(x, y))?)
    }

    /// Node values.
    pub fn values(&self) -> &[Vector3<f64>] {
        &self.y
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Always false: a spline has at least 2 nodes.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The nodes.
    pub fn nodes(&self) -> &[f64] {
        &self.x
    }

    /// First and last node.
    pub fn domain(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    fn span(&self, x: f64) -> usize {
        let n = self.x.len();
        // index i with x[i] <= x < x[i+1], clamped to [0, n-2]
        match self.x.partition_point(|&xi| xi <= x) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        }
    }

    /// Value and first derivative at `x` (the end cubics are extended outside the domain).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::CubicSpline3;
    /// use nalgebra::Vector3;
    /// // a cubic is reproduced (not-a-knot), derivative included
    /// let xs = [0.0, 0.5, 1.2, 2.0, 3.0];
    /// let f = |x: f64| Vector3::new(x.powi(3), 1.0 - x, 2.0 * x * x);
    /// let df = |x: f64| Vector3::new(3.0 * x * x, -1.0, 4.0 * x);
    /// let s = CubicSpline3::new(&xs, &xs.map(f)).unwrap();
    /// let (y, d) = s.eval_d1(1.7);
    /// assert!((y - f(1.7)).norm() < 1e-12 && (d - df(1.7)).norm() < 1e-11);
    /// assert_eq!(s.deriv(1.7), d);
    /// assert_eq!(s.domain(), (0.0, 3.0));
    /// ```
    pub fn eval_d1(&self, x: f64) -> (Vector3<f64>, Vector3<f64>) {
        let i = self.span(x);
        let h = self.x[i + 1] - self.x[i];
        let t = (x - self.x[i]) / h;
        let (y0, y1, m0, m1) = (self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]);
        let t2 = t * t;
        let t3 = t2 * t;
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + t;
        let h01 = -2.0 * t3 + 3.0 * t2;
        let h11 = t3 - t2;
        let value = y0 * h00 + m0 * (h * h10) + y1 * h01 + m1 * (h * h11);
        let d00 = (6.0 * t2 - 6.0 * t) / h;
        let d10 = 3.0 * t2 - 4.0 * t + 1.0;
        let d01 = (-6.0 * t2 + 6.0 * t) / h;
        let d11 = 3.0 * t2 - 2.0 * t;
        let deriv = y0 * d00 + m0 * d10 + y1 * d01 + m1 * d11;
        (value, deriv)
    }

    /// Value at `x`.
    pub fn eval(&self, x: f64) -> Vector3<f64> {
        self.eval_d1(x).0
    }

    /// First derivative at `x`.
    pub fn deriv(&self, x: f64) -> Vector3<f64> {
        self.eval_d1(x).1
    }

    /// Node slopes (first derivatives at the nodes).
    pub fn slopes(&self) -> &[Vector3<f64>] {
        &self.m
    }
}

/// Fritsch–Carlson PCHIP slopes per coordinate (scipy's `PchipInterpolator` rules:
/// weighted harmonic mean of the neighbouring secants inside, zero at a sign change,
/// non-centred three-point formula at the ends, clipped to keep monotonicity).
fn pchip_slopes(x: &[f64], y: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let n = x.len();
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<Vector3<f64>> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    if n == 2 {
        return vec![d[0], d[0]];
    }
    let mut m = vec![Vector3::zeros(); n];
    for c in 0..3 {
        for k in 1..n - 1 {
            let (d0, d1) = (d[k - 1][c], d[k][c]);
            if d0 == 0.0 || d1 == 0.0 || (d0 > 0.0) != (d1 > 0.0) {
                m[k][c] = 0.0;
            } else {
                let w1 = 2.0 * h[k] + h[k - 1];
                let w2 = h[k] + 2.0 * h[k - 1];
                m[k][c] = (w1 + w2) / (w1 / d0 + w2 / d1);
            }
        }
        let end = |h0: f64, h1: f64, m0: f64, m1: f64| -> f64 {
            let sign = |v: f64| (v > 0.0) as i8 - (v < 0.0) as i8;
            let e = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
            if sign(e) != sign(m0) {
                0.0
            } else if sign(m0) != sign(m1) && e.abs() > 3.0 * m0.abs() {
                3.0 * m0
            } else {
                e
            }
        };
        m[0][c] = end(h[0], h[1], d[0][c], d[1][c]);
        m[n - 1][c] = end(h[n - 2], h[n - 3], d[n - 2][c], d[n - 3][c]);
    }
    m
}

/// Node slopes of the not-a-knot cubic spline (parabola for 3 nodes, line for 2).
fn slopes(x: &[f64], y: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let n = x.len();
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<Vector3<f64>> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    if n == 2 {
        return vec![d[0], d[0]];
    }
    if n == 3 {
        // interpolating parabola: p'(x) = f[x0,x1] + f[x0,x1,x2] (2x - x0 - x1)
        let c = (d[1] - d[0]) / (x[2] - x[0]);
        return x
            .iter()
            .map(|&xi| d[0] + c * (2.0 * xi - x[0] - x[1]))
            .collect();
    }
    // Tridiagonal system (as scipy.interpolate.CubicSpline, not-a-knot).
    let mut sub = vec![0.0; n];
    let mut diag = vec![0.0; n];
    let mut sup = vec![0.0; n];
    let mut rhs = vec![Vector3::zeros(); n];
    let d0 = x[2] - x[0];
    diag[0] = h[1];
    sup[0] = d0;
    rhs[0] = ((h[0] + 2.0 * d0) * h[1] * d[0] + h[0] * h[0] * d[1]) / d0;
    for i in 1..n - 1 {
        sub[i] = h[i];
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        sup[i] = h[i - 1];
        rhs[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    }
    let dn = x[n - 1] - x[n - 3];
    sub[n - 1] = dn;
    diag[n - 1] = h[n - 3];
    rhs[n - 1] =
        (h[n - 2] * h[n - 2] * d[n - 3] + (2.0 * dn + h[n - 2]) * h[n - 3] * d[n - 2]) / dn;
    // Gaussian elimination without pivoting is unsafe for the not-a-knot rows in
    // general; use a dense LU with partial pivoting on the band (small n).
    solve_tridiagonal_pivot(&sub, &diag, &sup, &rhs)
}

/// Solves a tridiagonal system with partial pivoting (bandwidth grows by one).
fn solve_tridiagonal_pivot(
    sub: &[f64],
    diag: &[f64],
    sup: &[f64],
    rhs: &[Vector3<f64>],
) -> Vec<Vector3<f64>> {
    let n = diag.len();
    // rows stored as (a0 = col i, a1 = col i+1, a2 = col i+2) after pivoting
    let mut a: Vec<[f64; 3]> = (0..n).map(|i| [diag[i], sup[i], 0.0]).collect();
    let mut l: Vec<f64> = sub.to_vec(); // sub-diagonal element of row i (col i-1)
    let mut b = rhs.to_vec();
    // Forward elimination: at step k, rows k and k+1 involved.
    for k in 0..n - 1 {
        let r = k + 1;
        // row r has l[r] in col k, a[r][0] in col k+1, a[r][1] in col k+2
        if l[r].abs() > a[k][0].abs() {
            // swap row k and row r (in terms of columns k, k+1, k+2)
            let rk = [a[k][0], a[k][1], a[k][2]];
            let rr = [l[r], a[r][0], a[r][1]];
            a[k] = rr;
            // new row r in columns k, k+1, k+2 -> store as (l, a0, a1)
            l[r] = rk[0];
            a[r] = [rk[1], rk[2], 0.0];
            b.swap(k, r);
        }
        let f = l[r] / a[k][0];
        l[r] = 0.0;
        a[r][0] -= f * a[k][1];
        a[r][1] -= f * a[k][2];
        let bk = b[k];
        b[r] -= bk * f;
    }
    let mut xs = vec![Vector3::zeros(); n];
    for i in (0..n).rev() {
        let mut s = b[i];
        if i + 1 < n {
            s -= xs[i + 1] * a[i][1];
        }
        if i + 2 < n {
            s -= xs[i + 2] * a[i][2];
        }
        xs[i] = s / a[i][0];
    }
    xs
}

/// Whether the nodes are finite and strictly increasing (what every constructor needs).
fn strictly_increasing(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite()) && x.windows(2).all(|w| w[1] > w[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_cubics() {
        let xs = [0.0, 0.3, 0.35, 1.0, 1.7, 2.0, 4.0];
        let f = |x: f64| Vector3::new(1.0 - x + 2.0 * x * x - 0.5 * x.powi(3), x, x * x);
        let ys: Vec<_> = xs.iter().map(|&x| f(x)).collect();
        let s = CubicSpline3::new(&xs, &ys).unwrap();
        for k in 0..=100 {
            let x = 4.0 * k as f64 / 100.0;
            assert!((s.eval(x) - f(x)).norm() < 1e-11, "x = {x}");
            let df = Vector3::new(-1.0 + 4.0 * x - 1.5 * x * x, 1.0, 2.0 * x);
            assert!((s.deriv(x) - df).norm() < 1e-10);
        }
    }

    #[test]
    fn three_and_two_nodes() {
        let xs = [0.0, 1.0, 3.0];
        let f = |x: f64| Vector3::new(x * x, 2.0 * x, 1.0);
        let ys: Vec<_> = xs.iter().map(|&x| f(x)).collect();
        let s = CubicSpline3::new(&xs, &ys).unwrap();
        assert!((s.eval(2.2) - f(2.2)).norm() < 1e-12);
        let s2 = CubicSpline3::new(
            &[0.0, 2.0],
            &[Vector3::zeros(), Vector3::new(2.0, 0.0, 0.0)],
        )
        .unwrap();
        assert!((s2.eval(0.5) - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn not_a_knot_third_derivative_continuous() {
        let xs = [0.0, 1.0, 2.0, 4.0, 5.0];
        let ys: Vec<_> = [0.0, 1.0, 0.0, 2.0, -1.0]
            .iter()
            .map(|&v| Vector3::new(v, 0.0, 0.0))
            .collect();
        let s = CubicSpline3::new(&xs, &ys).unwrap();
        // interpolation property and C2 continuity
        for (x, y) in xs.iter().zip(&ys) {
            assert!((s.eval(*x) - y).norm() < 1e-13);
        }
        // not-a-knot: third derivative continuous at x1 and x3 -> check via finite differences
        let d3 = |x: f64, e: f64| {
            (s.eval(x + 2.0 * e) - 2.0 * s.eval(x + e) + 2.0 * s.eval(x - e) - s.eval(x - 2.0 * e))
                .x
                / (2.0 * e * e * e)
        };
        assert!((d3(0.5, 1e-2) - d3(1.5, 1e-2)).abs() < 1e-6);
        assert!((d3(3.0, 1e-2) - d3(4.5, 1e-2)).abs() < 1e-6);
    }
}
