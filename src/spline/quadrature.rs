//! Gauss–Legendre quadrature.

/// Gauss–Legendre nodes and weights on [-1, 1] with `n` points (exact for degree 2n−1).
///
/// Nodes come from Newton's method on the Legendre polynomial P_n, started from
/// the Chebyshev-like guess cos(π(i − ¼)/(n + ½)).
///
/// # Examples
/// ```
/// use myolattice::spline::gauss_legendre;
/// let (x, w) = gauss_legendre(3);
/// let integral: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(4)).sum();
/// assert!((integral - 2.0 / 5.0).abs() < 1e-15);
/// ```
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1, "gauss_legendre: n must be >= 1");
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            if n == 1 {
                p1 = z;
                p0 = 1.0;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        if n == 1 {
            z = 0.0;
            dp = 1.0;
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// Adaptive Gauss–Legendre integration of `f` on [a, b] to relative tolerance `rel_tol`.
///
/// Compares a 10-point rule with the sum of two 10-point rules on the halves and
/// recurses where they disagree. The work is bounded whatever `rel_tol` is: it is raised
/// to at least 8 ε, a piece is accepted once its two estimates agree to within their
/// round-off, recursion stops at depth 30 and at most 2¹³ pieces are bisected per call.
///
/// # Examples
/// ```
/// use myolattice::spline::integrate_adaptive;
/// let v = integrate_adaptive(|x: f64| x.sin(), 0.0, std::f64::consts::PI, 1e-12);
/// assert!((v - 2.0).abs() < 1e-12);
/// let v = integrate_adaptive(|x: f64| x.sin(), 0.0, std::f64::consts::PI, 0.0);
/// assert!((v - 2.0).abs() < 1e-14);
/// ```
pub fn integrate_adaptive(f: impl Fn(f64) -> f64, a: f64, b: f64, rel_tol: f64) -> f64 {
    let (x, w) = gauss_legendre(10);
    let rule = |a: f64, b: f64| -> f64 {
        let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
        x.iter()
            .zip(&w)
            .map(|(xi, wi)| wi * f(m + r * xi))
            .sum::<f64>()
            * r
    };
    let whole = rule(a, b);
    fn recurse(
        rule: &dyn Fn(f64, f64) -> f64,
        a: f64,
        b: f64,
        whole: f64,
        tol: f64,
        depth: u32,
        budget: &mut usize,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let (l, r) = (rule(a, m), rule(m, b));
        let err = (l + r - whole).abs();
        if depth >= 30
            || *budget == 0
            || err <= tol
            || err <= 64.0 * f64::EPSILON * (l.abs() + r.abs())
            || !err.is_finite()
        {
            return l + r;
        }
        *budget -= 1;
        recurse(rule, a, m, l, 0.5 * tol, depth + 1, budget)
            + recurse(rule, m, b, r, 0.5 * tol, depth + 1, budget)
    }
    let rel_tol = if rel_tol >= 8.0 * f64::EPSILON {
        rel_tol
    } else {
        8.0 * f64::EPSILON
    };
    let tol = rel_tol * whole.abs().max(f64::MIN_POSITIVE);
    let mut budget = 1usize << 13;
    recurse(&rule, a, b, whole, tol, 0, &mut budget)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn exact_for_polynomials() {
        for n in 1..12 {
            let (x, w) = gauss_legendre(n);
            assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-13);
            for deg in 0..2 * n {
                let num: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                assert!((num - exact).abs() < 1e-13, "n={n} deg={deg}");
            }
        }
    }

    #[test]
    fn tolerance_below_round_off_terminates() {
        use std::cell::Cell;
        let calls = Cell::new(0usize);
        let f = |x: f64| {
            calls.set(calls.get() + 1);
            (x - 1.0 / 3.0).abs().sqrt()
        };
        let v = integrate_adaptive(f, 0.0, 1.0, 0.0);
        let exact = 2.0 / 3.0 * ((1.0f64 / 3.0).powf(1.5) + (2.0f64 / 3.0).powf(1.5));
        assert!((v - exact).abs() < 1e-9, "{v} vs {exact}");
        assert!(
            calls.get() <= 10 + 20 * (2 * (1 << 13) + 1),
            "{}",
            calls.get()
        );
    }
}
