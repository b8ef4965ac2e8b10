//! Adaptive Gauss–Legendre quadrature.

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
/// use myolattice::architecture::gauss_legendre_10;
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

/// Largest depth of bisection in [`integrate_adaptive`] (a piece is never narrower than
/// `2⁻⁴⁰` of its interval).
pub const MAX_DEPTH: u32 = 40;

/// Largest number of bisections in one call of [`integrate_adaptive`] (20 evaluations
/// each): a bound on the work whatever the tolerance asked for.
pub const MAX_SUBDIVISIONS: usize = 1 << 13;

/// Smallest relative tolerance honoured by [`integrate_adaptive`]: a few ulps, since two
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
/// use myolattice::architecture::integrate_adaptive;
/// let v = integrate_adaptive(|x: f64| x.sin(), 0.0, std::f64::consts::PI, &[], 1e-12);
/// assert!((v - 2.0).abs() < 1e-12);
/// // a tolerance below round-off still returns, with the accuracy round-off allows
/// let v = integrate_adaptive(|x: f64| x.sin(), 0.0, std::f64::consts::PI, &[], 1e-30);
/// assert!((v - 2.0).abs() < 1e-14);
/// ```
pub fn integrate_adaptive(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_perimeter() {
        // perimeter of the ellipse a=2, b=1 = 4 a E(e), e^2 = 3/4: 9.688448220547675...
        let p = integrate_adaptive(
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
        let v = integrate_adaptive(|x: f64| (x - 0.3).abs(), 0.0, 1.0, &[0.3], 1e-12);
        assert!((v - (0.045 + 0.245)).abs() < 1e-14);
        // without the break it still converges (adaptively)
        let v2 = integrate_adaptive(|x: f64| (x - 0.3).abs(), 0.0, 1.0, &[], 1e-10);
        assert!((v2 - 0.29).abs() < 1e-9, "{v2}");
    }

    /// A tolerance below round-off (or zero) used to recurse 2^50 times; it must now
    /// return promptly, as accurately as round-off allows.
    #[test]
    fn tolerance_below_round_off_terminates() {
        use std::cell::Cell;
        let calls = Cell::new(0usize);
        let f = |x: f64| {
            calls.set(calls.get() + 1);
            // a smooth integrand with a steep bump (large local values)
            1.0 + 1e3 * (-((x - 0.4) / 0.05).powi(2)).exp()
        };
        for tol in [0.0, 1e-30, 1e-20, 1e-17] {
            calls.set(0);
            let v = integrate_adaptive(f, 0.0, 1.0, &[], tol);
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
        let v = integrate_adaptive(g, 0.0, 1.0, &[], 0.0);
        let exact = 2.0 / 3.0 * ((1.0f64 / 3.0).powf(1.5) + (2.0f64 / 3.0).powf(1.5));
        assert!((v - exact).abs() < 1e-9, "{v} vs {exact}");
        assert!(calls.get() <= 20 * (2 * MAX_SUBDIVISIONS + 2) + 20);
    }
}
