//! Gauss–Legendre quadrature: fixed rules and the one adaptive integrator of the crate
//! (arc lengths in `architecture`, path integrals anywhere), bounded whatever the tolerance.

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

/// 10-point Gauss–Legendre nodes on [-1, 1] (positive half) and weights.
const GL10_X: [f64; 5] = [
    0.148_874_338_981_631_2,
    0.433_395_394_129_247_2,
    0.679_409_568_299_024_4,
    0.865_063_366_688_984_5,
    0.973_906_528_517_171_7,
];
const GL10_W: [f64; 5] = [
    0.295_524_224_714_752_9,
    0.269_266_719_309_996_4,
    0.219_086_362_515_982_04,
    0.149_451_349_150_580_6,
    0.066_671_344_308_688_14,
];

/// Fixed 10-point Gauss–Legendre rule on `[a, b]` (exact for polynomials of degree ≤ 19).
///
/// # Examples
/// ```
/// use myolattice::spline::quadrature::gauss_legendre_10;
/// // exact up to degree 19: ∫₀² x¹⁹ dx = 2²⁰ / 20
/// let got = gauss_legendre_10(&|x: f64| x.powi(19), 0.0, 2.0);
/// assert!((got / (2f64.powi(20) / 20.0) - 1.0).abs() < 1e-14);
/// // and close for smooth functions: ∫₀^π sin = 2
/// assert!((gauss_legendre_10(&f64::sin, 0.0, std::f64::consts::PI) - 2.0).abs() < 1e-12);
/// ```
pub fn gauss_legendre_10(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let mut s = 0.0;
    for k in 0..5 {
        let dx = h * GL10_X[k];
        s += GL10_W[k] * (f(c - dx) + f(c + dx));
    }
    s * h
}

/// Largest depth of bisection in [`integrate_piecewise`] (a piece is never narrower than
/// `2⁻⁴⁰` of its interval).
pub const MAX_DEPTH: u32 = 40;

/// Largest number of bisections in one call of [`integrate_piecewise`] (20 evaluations
/// each): a bound on the work whatever the tolerance asked for.
pub const MAX_SUBDIVISIONS: usize = 1 << 13;

/// Smallest relative tolerance honoured by [`integrate_piecewise`]: a few ulps, since two
/// 10-point sums cannot agree more closely than their round-off.
pub const MIN_REL_TOL: f64 = 8.0 * f64::EPSILON;

/// Adaptive Gauss–Legendre integral of `f` over `[a, b]` to relative tolerance `rel_tol`.
///
/// `breaks` are interior points where `f` may be non-smooth (knots); the
/// integral is summed over the pieces between them. Each piece is bisected
/// recursively until the 10-point rule on the piece and the sum of the rules on its
/// two halves agree within the piece's share of `rel_tol · |∫f|` (with an absolute
/// floor of `1e-300`); the finer value is kept.
///
/// The work is bounded whatever `rel_tol` is (a tolerance below round-off would otherwise
/// never be met): `rel_tol` is raised to at least `MIN_REL_TOL` (8 ε), a piece is accepted
/// when its two estimates agree to within the round-off of their sum (`64 ε (|left| + |right|)`),
/// recursion stops at depth `MAX_DEPTH` (40), and at most `MAX_SUBDIVISIONS` (2¹³) pieces are
/// bisected per call (the remaining pieces keep their current estimate).
///
/// # Examples
/// ```
/// use myolattice::spline::quadrature::integrate_piecewise;
/// let v = integrate_piecewise(|x: f64| x.sin(), 0.0, std::f64::consts::PI, &[], 1e-12);
/// assert!((v - 2.0).abs() < 1e-12);
/// // a tolerance below round-off still returns, with the accuracy round-off allows
/// let v = integrate_piecewise(|x: f64| x.sin(), 0.0, std::f64::consts::PI, &[], 1e-30);
/// assert!((v - 2.0).abs() < 1e-14);
/// ```
pub fn integrate_piecewise(
    f: impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    breaks: &[f64],
    rel_tol: f64,
) -> f64 {
    let mut pts = Vec::with_capacity(breaks.len() + 2);
    pts.push(a);
    pts.extend(breaks.iter().copied().filter(|&x| x > a && x < b));
    pts.push(b);
    let coarse: f64 = pts
        .windows(2)
        .map(|w| gauss_legendre_10(&f, w[0], w[1]))
        .sum();
    let rel_tol = if rel_tol >= MIN_REL_TOL {
        rel_tol
    } else {
        MIN_REL_TOL
    };
    let tol = (rel_tol * coarse.abs()).max(1e-300);
    let total = (b - a).abs().max(f64::MIN_POSITIVE);
    let mut budget = MAX_SUBDIVISIONS;
    pts.windows(2)
        .map(|w| {
            let whole = gauss_legendre_10(&f, w[0], w[1]);
            refine(
                &f,
                w[0],
                w[1],
                whole,
                tol * (w[1] - w[0]).abs() / total,
                0,
                &mut budget,
            )
        })
        .sum()
}

fn refine(
    f: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    whole: f64,
    tol: f64,
    depth: u32,
    budget: &mut usize,
) -> f64 {
    let m = 0.5 * (a + b);
    let left = gauss_legendre_10(f, a, m);
    let right = gauss_legendre_10(f, m, b);
    let fine = left + right;
    let err = (fine - whole).abs();
    if err <= tol
        || err <= 64.0 * f64::EPSILON * (left.abs() + right.abs())
        || depth >= MAX_DEPTH
        || *budget == 0
        || !err.is_finite()
    {
        return fine;
    }
    *budget -= 1;
    refine(f, a, m, left, 0.5 * tol, depth + 1, budget)
        + refine(f, m, b, right, 0.5 * tol, depth + 1, budget)
}

/// Adaptive Gauss–Legendre integration of `f` on [a, b] to relative tolerance `rel_tol`:
/// [`integrate_piecewise`] without interior break points.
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
    integrate_piecewise(f, a, b, &[], rel_tol)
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

    #[test]
    fn ellipse_perimeter() {
        // perimeter of the ellipse a=2, b=1 = 4 a E(e), e^2 = 3/4: 9.688448220547675...
        let p = integrate_piecewise(
            |t: f64| (4.0 * t.sin().powi(2) + t.cos().powi(2)).sqrt(),
            0.0,
            2.0 * std::f64::consts::PI,
            &[],
            1e-12,
        );
        assert!((p - 9.688_448_220_547_675).abs() < 1e-10, "{p}");
    }

    #[test]
    fn kink_with_breaks() {
        let v = integrate_piecewise(|x: f64| (x - 0.3).abs(), 0.0, 1.0, &[0.3], 1e-12);
        assert!((v - (0.045 + 0.245)).abs() < 1e-14);
        // without the break it still converges (adaptively)
        let v2 = integrate_piecewise(|x: f64| (x - 0.3).abs(), 0.0, 1.0, &[], 1e-10);
        assert!((v2 - 0.29).abs() < 1e-9, "{v2}");
    }

    /// A tolerance below round-off (or zero) used to recurse 2^50 times; it must now
    /// return promptly, as accurately as round-off allows.
    #[test]
    fn piecewise_tolerance_below_round_off_terminates() {
        use std::cell::Cell;
        let calls = Cell::new(0usize);
        let f = |x: f64| {
            calls.set(calls.get() + 1);
            // a smooth integrand with a steep bump (large local values)
            1.0 + 1e3 * (-((x - 0.4) / 0.05).powi(2)).exp()
        };
        for tol in [0.0, 1e-30, 1e-20, 1e-17] {
            calls.set(0);
            let v = integrate_piecewise(f, 0.0, 1.0, &[], tol);
            // the bump's tails beyond [0, 1] are below 1e-60
            let exact = 1.0 + 1e3 * 0.05 * std::f64::consts::PI.sqrt();
            assert!(
                (v - exact).abs() < 1e-12 * exact,
                "tol {tol}: {v} vs {exact}"
            );
            assert!(
                calls.get() <= 20 * (2 * MAX_SUBDIVISIONS + 2) + 20,
                "tol {tol}: {} evaluations",
                calls.get()
            );
        }
        // a kink that never converges exactly: bounded by the subdivision budget
        calls.set(0);
        let g = |x: f64| {
            calls.set(calls.get() + 1);
            (x - 1.0 / 3.0).abs().sqrt()
        };
        let v = integrate_piecewise(g, 0.0, 1.0, &[], 0.0);
        let exact = 2.0 / 3.0 * ((1.0f64 / 3.0).powf(1.5) + (2.0f64 / 3.0).powf(1.5));
        assert!((v - exact).abs() < 1e-9, "{v} vs {exact}");
        assert!(calls.get() <= 20 * (2 * MAX_SUBDIVISIONS + 2) + 20);
    }
}
