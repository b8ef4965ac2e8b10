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

/// Adaptive Gauss–Legendre integral of `f` over `[a, b]` to relative tolerance `rel_tol`.
///
/// `breaks` are interior points where `f` may be non-smooth (knots); the
/// integral is summed over the pieces between them. Each piece is bisected
/// recursively until the 10-point rule on the piece and the sum of the rules on its
/// two halves agree within the piece's share of `rel_tol · |∫f|` (with an absolute
/// floor of `1e-300`); the finer value is kept. Recursion is limited to 50 levels.
///
/// # Examples
/// ```
/// use myolattice::architecture::integrate_adaptive;
/// let v = integrate_adaptive(|x: f64| x.sin(), 0.0, std::f64::consts::PI, &[], 1e-12);
/// assert!((v - 2.0).abs() < 1e-12);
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
    let tol = (rel_tol * coarse.abs()).max(1e-300);
    let total = (b - a).abs().max(f64::MIN_POSITIVE);
    pts.windows(2)
        .map(|w| {
            let whole = gauss_legendre_10(&f, w[0], w[1]);
            refine(&f, w[0], w[1], whole, tol * (w[1] - w[0]).abs() / total, 0)
        })
        .sum()
}

fn refine(f: &impl Fn(f64) -> f64, a: f64, b: f64, whole: f64, tol: f64, depth: u32) -> f64 {
    let m = 0.5 * (a + b);
    let left = gauss_legendre_10(f, a, m);
    let right = gauss_legendre_10(f, m, b);
    let fine = left + right;
    if (fine - whole).abs() <= tol || depth >= 50 {
        return fine;
    }
    refine(f, a, m, left, 0.5 * tol, depth + 1) + refine(f, m, b, right, 0.5 * tol, depth + 1)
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
}
