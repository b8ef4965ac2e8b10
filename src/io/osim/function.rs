//! The OpenSim functions a path point or a joint axis is driven by.

/// A function of one coordinate, as OpenSim's `Function` subclasses that kinematics use.
///
/// Supported: `Constant`, `LinearFunction`, `SimmSpline`, `NaturalCubicSpline`,
/// `PiecewiseLinearFunction` and `MultiplierFunction`. Any other function element is refused
/// when the model is read, with the element's name.
///
/// # Examples
/// ```
/// use myolattice::io::osim::OsimFunction;
/// let f = OsimFunction::Linear { slope: 2.0, intercept: 1.0 };
/// assert_eq!(f.eval(3.0), 7.0);
/// let s = OsimFunction::spline(vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 4.0]).unwrap();
/// assert!((s.eval(1.0) - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum OsimFunction {
    /// `Constant`: `value`.
    Constant(f64),
    /// `LinearFunction`: `coefficients` = slope, intercept.
    Linear {
        /// Slope.
        slope: f64,
        /// Value at 0.
        intercept: f64,
    },
    /// `SimmSpline` and `NaturalCubicSpline`: an interpolating cubic through the nodes.
    Spline(CubicSpline),
    /// `PiecewiseLinearFunction`: straight segments between the nodes.
    PiecewiseLinear {
        /// Abscissae, increasing.
        x: Vec<f64>,
        /// Ordinates.
        y: Vec<f64>,
    },
    /// `MultiplierFunction`: `scale` times the inner function.
    Multiplier {
        /// Factor.
        scale: f64,
        /// The function scaled.
        inner: Box<OsimFunction>,
    },
}

impl OsimFunction {
    /// A cubic spline through `(x, y)` as OpenSim's `SimmSpline` builds it; `None` for fewer
    /// than two nodes, mismatched lengths or non-increasing `x`.
    pub fn spline(x: Vec<f64>, y: Vec<f64>) -> Option<Self> {
        CubicSpline::new(x, y).map(OsimFunction::Spline)
    }

    /// The value at `x`. Outside the nodes, splines and piecewise-linear functions continue
    /// along their end slopes, as OpenSim's do.
    pub fn eval(&self, x: f64) -> f64 {
        match self {
            OsimFunction::Constant(v) => *v,
            OsimFunction::Linear { slope, intercept } => slope * x + intercept,
            OsimFunction::Spline(s) => s.eval(x),
            OsimFunction::PiecewiseLinear { x: xs, y: ys } => piecewise_linear(xs, ys, x),
            OsimFunction::Multiplier { scale, inner } => scale * inner.eval(x),
        }
    }

    /// True for a [`OsimFunction::Constant`] (also inside a multiplier): the value does not
    /// depend on the coordinate.
    pub fn is_constant(&self) -> bool {
        match self {
            OsimFunction::Constant(_) => true,
            OsimFunction::Multiplier { inner, .. } => inner.is_constant(),
            _ => false,
        }
    }
}

fn piecewise_linear(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if n == 1 {
        return ys[0];
    }
    // segment index: the first one for x below the nodes, the last one above
    let k = match xs.iter().position(|&xi| xi > x) {
        None => n - 2,
        Some(0) => 0,
        Some(i) => (i - 1).min(n - 2),
    };
    let slope = (ys[k + 1] - ys[k]) / (xs[k + 1] - xs[k]);
    ys[k] + slope * (x - xs[k])
}

/// An interpolating cubic spline with the end conditions of OpenSim's `SimmSpline`.
///
/// The end conditions are those of Forsythe, Malcolm & Moler, *Computer Methods for
/// Mathematical Computations* (1977), routine SPLINE: the third derivative at each end
/// matches that of the cubic through the four end nodes. OpenSim's `SimmSpline` and (despite
/// its name) `NaturalCubicSpline` both build this spline; two nodes give a straight line,
/// three a parabola-like fit with zero end curvature change.
///
/// # Examples
/// ```
/// use myolattice::io::osim::CubicSpline;
/// // a cubic is reproduced exactly by these end conditions
/// let x: Vec<f64> = (0..6).map(|i| i as f64 * 0.4).collect();
/// let y: Vec<f64> = x.iter().map(|t| t * t * t - t).collect();
/// let s = CubicSpline::new(x, y).unwrap();
/// assert!((s.eval(0.9) - (0.9f64.powi(3) - 0.9)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

impl CubicSpline {
    /// Builds the spline; `None` for fewer than two nodes, mismatched lengths, non-finite
    /// values or non-increasing `x`.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Option<Self> {
        let n = x.len();
        if n < 2 || y.len() != n || x.iter().chain(&y).any(|v| !v.is_finite()) {
            return None;
        }
        if x.windows(2).any(|w| w[1] <= w[0]) {
            return None;
        }
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        if n == 2 {
            let s = (y[1] - y[0]) / (x[1] - x[0]);
            return Some(CubicSpline {
                x,
                y,
                b: vec![s, s],
                c,
                d,
            });
        }
        // Tridiagonal system for the second-derivative-like unknowns σ_i (stored in c):
        // h = interval widths (in d), diagonal in b, right-hand side in c.
        let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        d[..n - 1].copy_from_slice(&h);
        for i in 1..n - 1 {
            b[i] = 2.0 * (h[i - 1] + h[i]);
            c[i] = slope[i] - slope[i - 1];
        }
        // end rows: third derivative from the divided differences of the end nodes
        b[0] = -h[0];
        b[n - 1] = -h[n - 2];
        c[0] = 0.0;
        c[n - 1] = 0.0;
        if n > 3 {
            let dd3 = |i: usize| {
                // third divided difference over nodes i..i+3, scaled as the routine needs
                let dd2a = (slope[i + 1] - slope[i]) / (x[i + 2] - x[i]);
                let dd2b = (slope[i + 2] - slope[i + 1]) / (x[i + 3] - x[i + 1]);
                (dd2b - dd2a) / (x[i + 3] - x[i])
            };
            c[0] = dd3(0) * h[0] * h[0];
            c[n - 1] = -dd3(n - 4) * h[n - 2] * h[n - 2];
        }
        // forward elimination
        for i in 1..n {
            let t = d[i - 1] / b[i - 1];
            b[i] -= t * d[i - 1];
            c[i] -= t * c[i - 1];
        }
        // back substitution
        c[n - 1] /= b[n - 1];
        for i in (0..n - 1).rev() {
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i];
        }
        // polynomial coefficients on each interval: y + b·dx + c·dx² + d·dx³
        b[n - 1] = slope[n - 2] + h[n - 2] * (c[n - 2] + 2.0 * c[n - 1]);
        for i in 0..n - 1 {
            b[i] = slope[i] - h[i] * (c[i + 1] + 2.0 * c[i]);
            d[i] = (c[i + 1] - c[i]) / h[i];
            c[i] *= 3.0;
        }
        c[n - 1] *= 3.0;
        d[n - 1] = d[n - 2];
        Some(CubicSpline { x, y, b, c, d })
    }

    /// The nodes' abscissae.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The nodes' ordinates.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The value at `t`; outside the nodes, the end value plus the end slope times the distance.
    pub fn eval(&self, t: f64) -> f64 {
        let n = self.x.len();
        if t < self.x[0] {
            return self.y[0] + (t - self.x[0]) * self.b[0];
        }
        if t > self.x[n - 1] {
            return self.y[n - 1] + (t - self.x[n - 1]) * self.b[n - 1];
        }
        // interval k with x[k] ≤ t ≤ x[k+1]
        let k = match self.x.partition_point(|&xi| xi <= t) {
            0 => 0,
            i => (i - 1).min(n - 2),
        };
        let dx = t - self.x[k];
        self.y[k] + dx * (self.b[k] + dx * (self.c[k] + dx * self.d[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_and_reproduces_cubics() {
        let x = vec![0.0, 0.3, 0.7, 1.2, 1.5, 2.1];
        let f = |t: f64| 0.5 * t * t * t - t * t + 0.2;
        let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
        let s = CubicSpline::new(x.clone(), y.clone()).unwrap();
        for (xi, yi) in x.iter().zip(&y) {
            assert!((s.eval(*xi) - yi).abs() < 1e-12);
        }
        for t in [0.1, 0.5, 1.0, 1.9] {
            assert!((s.eval(t) - f(t)).abs() < 1e-10, "{t}");
        }
    }

    #[test]
    fn piecewise_linear_extrapolates_along_end_segments() {
        let f = OsimFunction::PiecewiseLinear {
            x: vec![0.0, 1.0, 2.0],
            y: vec![0.0, 1.0, 3.0],
        };
        assert_eq!(f.eval(0.5), 0.5);
        assert_eq!(f.eval(1.5), 2.0);
        assert_eq!(f.eval(-1.0), -1.0);
        assert_eq!(f.eval(3.0), 5.0);
    }
}
