//! Cubic smoothing splines along fibres (penalised least squares, Reinsch 1967) with the
//! smoothing parameter chosen for a known noise level (unbiased risk, Mallows' C_L) or
//! estimated by generalised cross-validation (Craven & Wahba 1979), pooled over the fibres
//! of a region.
//!
//! For nodes `t₀ < … < tₙ₋₁` (chord length, normalised to `[0, 1]`) and points `yᵢ ∈ ℝ³`
//! the smoothing spline minimises `Σ |yᵢ − f(tᵢ)|² + λ ∫ |f''(t)|² dt`. Its values at the
//! nodes are `f = A(λ) y` with `A(λ) = (I + λK)⁻¹`, `K = Q R⁻¹ Qᵀ` (Green & Silverman 1994,
//! §2.3: `Q` the n×(n−2) second-difference matrix, `R` the (n−2)×(n−2) tridiagonal Gram
//! matrix of the hat functions), and `f` is the natural cubic spline through those values.
//! `K` is decomposed once per fibre (`K = V diag(μ) Vᵀ`), after which the residual sum of
//! squares and the trace of `A(λ)` cost O(n) for every trial λ:
//! `RSS(λ) = Σₖ (λμₖ/(1+λμₖ))² |ẑₖ|²`, `tr A(λ) = Σₖ 1/(1+λμₖ)` with `ẑ = Vᵀy`.
//! `K` has the 2-dimensional null space of straight lines, so λ → ∞ gives the
//! least-squares line and λ = 0 the natural interpolating spline.

use nalgebra::{DMatrix, Vector3};

use super::cubic::CubicSpline3;

/// Range of the dimensionless smoothing parameter searched (log-spaced).
const LOG_LAMBDA: (f64, f64) = (-12.0, 9.0);
const GRID: usize = 85;

/// One fibre prepared for smoothing: the spectral decomposition of its penalty.
///
/// # Examples
/// ```
/// use myolattice::architecture::FibreSmoother;
/// use nalgebra::Vector3;
/// let y: Vec<_> = [0.0, 0.3, 1.1, 1.5, 2.6, 3.0].iter().map(|&x: &f64| Vector3::new(x, x.sin(), 0.0)).collect();
/// let s = FibreSmoother::new(&y).unwrap();
/// // λ = 0 interpolates: no residual, n degrees of freedom
/// assert!(s.rss(0.0) < 1e-18 && (s.trace(0.0) - 6.0).abs() < 1e-9);
/// // λ → ∞ leaves the straight lines, the penalty's 2-dimensional null space
/// assert!((s.trace(1e12) - 2.0).abs() < 1e-6);
/// assert!(s.rss(1.0) > s.rss(0.01)); // the residual grows with λ
/// ```
#[derive(Debug, Clone)]
pub struct FibreSmoother {
    /// Chord-length nodes, un-normalised (m).
    t: Vec<f64>,
    y: Vec<Vector3<f64>>,
    mu: Vec<f64>,
    v: DMatrix<f64>,
    z: Vec<Vector3<f64>>,
}

impl FibreSmoother {
    /// Prepares the points `y` (≥ 2, consecutive points distinct); `None` if degenerate.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::FibreSmoother;
    /// use nalgebra::Vector3;
    /// let y: Vec<_> = (0..6).map(|i| Vector3::new(i as f64, if i % 2 == 0 { 0.1 } else { -0.1 }, 0.0)).collect();
    /// let s = FibreSmoother::new(&y).unwrap();
    /// let line = s.smooth(1e6);
    /// assert!(line.values().iter().all(|p| p.y.abs() < 0.05));
    /// ```
    pub fn new(y: &[Vector3<f64>]) -> Option<Self> {
        Self::with_scale(y, None)
    }

    /// As [`FibreSmoother::new`], with the chord length of the penalty divided by a common
    /// `scale` (m) instead of the fibre's own length. With one scale for all fibres of a
    /// region, one λ is one bending stiffness in physical units: a fibre of length `L`
    /// is smoothed as with `λ (scale/L)³` in its own normalised parameter, so short
    /// fibres (whose directions noise disturbs most) are smoothed more.
    pub fn with_scale(y: &[Vector3<f64>], scale: Option<f64>) -> Option<Self> {
        let n = y.len();
        if n < 2 {
            return None;
        }
        let mut t = Vec::with_capacity(n);
        t.push(0.0);
        for w in y.windows(2) {
            let d = (w[1] - w[0]).norm();
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            t.push(t[t.len() - 1] + d);
        }
        Self::with_params(&t, y, scale)
    }

    /// A smoother over given parameters `t` (m, strictly increasing, e.g. the points'
    /// projections on the fibre's direction) with the penalty's parameter divided by
    /// `scale` (the span of `t` if `None`); `None` if degenerate.
    pub fn with_params(t: &[f64], y: &[Vector3<f64>], scale: Option<f64>) -> Option<Self> {
        let n = y.len();
        if n < 2 || t.len() != n || !t.windows(2).all(|w| w[1] > w[0]) || !t[0].is_finite() {
            return None;
        }
        let t = t.to_vec();
        let total = t[n - 1] - t[0];
        if n == 2 {
            return Some(Self {
                t,
                y: y.to_vec(),
                mu: vec![0.0, 0.0],
                v: DMatrix::identity(2, 2),
                z: y.to_vec(),
            });
        }
        let scale = scale.filter(|s| *s > 0.0 && s.is_finite()).unwrap_or(total);
        let tn: Vec<f64> = t.iter().map(|x| (x - t[0]) / scale).collect();
        let (mu, v) = spectral_penalty(&tn)?;
        let z = (0..n)
            .map(|c| {
                let mut s = Vector3::zeros();
                for i in 0..n {
                    s += y[i] * v[(i, c)];
                }
                s
            })
            .collect();
        Some(Self {
            t,
            y: y.to_vec(),
            mu,
            v,
            z,
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Always false (a fibre has at least 2 points).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Residual sum of squares (all three coordinates, m²) at smoothing parameter `lambda`.
    pub fn rss(&self, lambda: f64) -> f64 {
        self.mu
            .iter()
            .zip(&self.z)
            .map(|(&m, z)| {
                let f = lambda * m / (1.0 + lambda * m);
                f * f * z.norm_squared()
            })
            .sum()
    }

    /// Trace of the smoother matrix A(λ) (effective number of parameters per coordinate).
    pub fn trace(&self, lambda: f64) -> f64 {
        self.mu.iter().map(|&m| 1.0 / (1.0 + lambda * m)).sum()
    }

    /// The smoothing spline at `lambda` as a cubic Hermite spline over the chord-length
    /// nodes (m): natural end conditions, values `A(λ)y` at the nodes.
    pub fn smooth(&self, lambda: f64) -> CubicSpline3 {
        let n = self.y.len();
        let mut f = vec![Vector3::zeros(); n];
        for c in 0..n {
            let a = 1.0 / (1.0 + lambda * self.mu[c]);
            let zc = self.z[c] * a;
            for (i, fi) in f.iter_mut().enumerate() {
                *fi += zc * self.v[(i, c)];
            }
        }
        natural_spline(&self.t, &f)
    }
}

/// Eigen-decomposition `K = V diag(μ) Vᵀ` of the roughness penalty of a cubic smoothing
/// spline on nodes `t` (strictly increasing, ≥ 3), the two null eigenvalues set to 0.
fn spectral_penalty(t: &[f64]) -> Option<(Vec<f64>, DMatrix<f64>)> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let m = n - 2;
    let mut q = DMatrix::<f64>::zeros(n, m);
    let mut r = DMatrix::<f64>::zeros(m, m);
    for j in 0..m {
        // column j belongs to interior node j+1
        q[(j, j)] = 1.0 / h[j];
        q[(j + 1, j)] = -1.0 / h[j] - 1.0 / h[j + 1];
        q[(j + 2, j)] = 1.0 / h[j + 1];
        r[(j, j)] = (h[j] + h[j + 1]) / 3.0;
        if j + 1 < m {
            r[(j, j + 1)] = h[j + 1] / 6.0;
            r[(j + 1, j)] = h[j + 1] / 6.0;
        }
    }
    let rinv_qt = r.cholesky()?.solve(&q.transpose());
    let k = &q * rinv_qt;
    let k = (&k + k.transpose()) * 0.5;
    let eig = k.symmetric_eigen();
    let mut mu: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    // the two smallest eigenvalues belong to straight lines (exactly zero)
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| mu[a].total_cmp(&mu[b]));
    mu[order[0]] = 0.0;
    mu[order[1]] = 0.0;
    for x in mu.iter_mut() {
        *x = x.max(0.0);
    }
    Some((mu, eig.eigenvectors))
}

/// A linear smoother across a fixed set of nodes (fibres of a layer, or layers): the
/// cubic smoothing spline's node values `A(λ) y`, for data given later.
///
/// # Examples
/// ```
/// use myolattice::architecture::NodeSmoother;
/// use nalgebra::Vector3;
/// let sm = NodeSmoother::new(&[0.0, 0.2, 0.5, 0.6, 1.0]);
/// // λ = 0 is the identity; any λ keeps straight lines (rows of A sum to 1)
/// assert!((sm.matrix(0.0) - nalgebra::DMatrix::identity(5, 5)).norm() < 1e-12);
/// let a = sm.matrix(0.3);
/// for r in 0..5 {
///     assert!((a.row(r).sum() - 1.0).abs() < 1e-12);
/// }
/// let line: Vec<_> = [0.0, 0.2, 0.5, 0.6, 1.0].iter().map(|&t| Vector3::new(t, 2.0 * t, 1.0)).collect();
/// let (rss, tr) = sm.rss_trace(&line, 10.0);
/// assert!(rss < 1e-20 && tr > 2.0 && tr < 5.0);
/// ```
#[derive(Debug, Clone)]
pub struct NodeSmoother {
    mu: Vec<f64>,
    v: DMatrix<f64>,
}

impl NodeSmoother {
    /// The smoother for nodes `t` (strictly increasing); identity for fewer than 3 nodes.
    pub fn new(t: &[f64]) -> Self {
        let n = t.len();
        match (n >= 3).then(|| spectral_penalty(t)).flatten() {
            Some((mu, v)) => Self { mu, v },
            None => Self {
                mu: vec![0.0; n],
                v: DMatrix::identity(n, n),
            },
        }
    }

    /// `(RSS, tr A)` of smoothing data `y` (one value per node) at `lambda`.
    pub fn rss_trace(&self, y: &[Vector3<f64>], lambda: f64) -> (f64, f64) {
        let n = y.len();
        let mut rss = 0.0;
        let mut tr = 0.0;
        for c in 0..n {
            let mut z = Vector3::zeros();
            for (i, yi) in y.iter().enumerate() {
                z += yi * self.v[(i, c)];
            }
            let a = 1.0 / (1.0 + lambda * self.mu[c]);
            rss += (1.0 - a).powi(2) * z.norm_squared();
            tr += a;
        }
        (rss, tr)
    }

    /// The smoother matrix `A(λ)` (n × n).
    pub fn matrix(&self, lambda: f64) -> DMatrix<f64> {
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            self.mu.len(),
            self.mu.iter().map(|&m| 1.0 / (1.0 + lambda * m)),
        ));
        &self.v * d * self.v.transpose()
    }
}

/// λ minimising the pooled unbiased risk `Σ RSS + 2σ² · 3 · tr A` of several data sets
/// (each one value per node of its smoother); 0 if `sd` is 0.
///
/// # Examples
/// ```
/// use myolattice::architecture::{choose_across, synthetic::SplitMix64, NodeSmoother};
/// use nalgebra::Vector3;
/// let t: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
/// let sm = NodeSmoother::new(&t);
/// let mut rng = SplitMix64::new(3);
/// let y: Vec<_> = t.iter().map(|&x| Vector3::new(x, 0.0, 0.0) + Vector3::new(0.0, rng.normal(), 0.0) * 0.05).collect();
/// assert_eq!(choose_across(&[(&sm, y.clone())], 0.0), 0.0); // no noise: interpolate
/// assert!(choose_across(&[(&sm, y)], 0.05) > 0.0);
/// ```
pub fn choose_across(sets: &[(&NodeSmoother, Vec<Vector3<f64>>)], sd: f64) -> f64 {
    if !(sd > 0.0) {
        return 0.0;
    }
    let s2 = sd * sd;
    minimise(|l| {
        sets.iter()
            .map(|(sm, y)| {
                let (rss, tr) = sm.rss_trace(y, l);
                rss + 6.0 * s2 * tr
            })
            .sum()
    })
}

/// Difference-based noise estimate (Gasser, Sroka & Jennen-Steinmetz 1986): for every
/// interior point, its deviation `e` from the straight line through its two neighbours
/// (parameters: projections on the fibre's end-to-end direction, which noise barely
/// perturbs) has variance `σ² (1 + a² + b²)` per coordinate for a locally straight
/// fibre (`a`, `b` the interpolation weights). Pooled: `σ̂² = Σ|e|² / (3 Σ (1 + a² + b²))`.
/// `None` without any fibre of 3 or more points.
///
/// # Examples
/// ```
/// use myolattice::architecture::estimate_noise_differences;
/// use nalgebra::Vector3;
/// // 7 evenly spaced points along x, alternately ±δ in y: every interior point is 2δ off
/// // the chord of its neighbours (a = b = ½), so σ̂² = 4δ² / (3 · 1.5)
/// let d = 1e-4;
/// let zigzag: Vec<_> = (0..7).map(|i| Vector3::new(0.01 * i as f64, if i % 2 == 0 { d } else { -d }, 0.0)).collect();
/// let (sd, n) = estimate_noise_differences([zigzag.as_slice()].into_iter()).unwrap();
/// assert_eq!(n, 5);
/// assert!((sd - d * (8.0f64 / 9.0).sqrt()).abs() < 1e-12);
/// // two-point fibres carry no information
/// let short = [Vector3::zeros(), Vector3::x()];
/// assert!(estimate_noise_differences([short.as_slice()].into_iter()).is_none());
/// ```
pub fn estimate_noise_differences<'a>(
    fibres: impl Iterator<Item = &'a [Vector3<f64>]>,
) -> Option<(f64, usize)> {
    let (mut num, mut den, mut count) = (0.0, 0.0, 0usize);
    for pts in fibres {
        let n = pts.len();
        if n < 3 {
            continue;
        }
        let axis = pts[n - 1] - pts[0];
        let len = axis.norm();
        if !(len > 0.0) {
            continue;
        }
        let d = axis / len;
        let t: Vec<f64> = pts.iter().map(|p| (p - pts[0]).dot(&d)).collect();
        for i in 1..n - 1 {
            let (t0, t1, t2) = (t[i - 1], t[i], t[i + 1]);
            if !(t2 - t0 > 1e-12 * len) || t1 < t0 || t1 > t2 {
                continue;
            }
            let a = (t2 - t1) / (t2 - t0);
            let b = (t1 - t0) / (t2 - t0);
            let e = pts[i] - (pts[i - 1] * a + pts[i + 1] * b);
            num += e.norm_squared();
            den += 3.0 * (1.0 + a * a + b * b);
            count += 1;
        }
    }
    (den > 0.0).then(|| ((num / den).sqrt(), count))
}

/// The natural cubic interpolating spline (zero second derivative at both ends).
fn natural_spline(x: &[f64], y: &[Vector3<f64>]) -> CubicSpline3 {
    let n = x.len();
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let d: Vec<Vector3<f64>> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
    // second derivatives g (g₀ = gₙ₋₁ = 0): tridiagonal, diagonally dominant (Thomas)
    let mut g = vec![Vector3::zeros(); n];
    if n > 2 {
        let m = n - 2;
        let mut c = vec![0.0; m];
        let mut rhs = vec![Vector3::zeros(); m];
        let mut diag = vec![0.0; m];
        for j in 0..m {
            diag[j] = (h[j] + h[j + 1]) / 3.0;
            rhs[j] = d[j + 1] - d[j];
        }
        // forward sweep
        for j in 0..m {
            let sub = if j > 0 { h[j] / 6.0 } else { 0.0 };
            let denom = diag[j] - sub * if j > 0 { c[j - 1] } else { 0.0 };
            c[j] = if j + 1 < m {
                h[j + 1] / 6.0 / denom
            } else {
                0.0
            };
            let prev = if j > 0 { rhs[j - 1] } else { Vector3::zeros() };
            rhs[j] = (rhs[j] - prev * sub) / denom;
        }
        for j in (0..m).rev() {
            let next = if j + 1 < m {
                g[j + 2]
            } else {
                Vector3::zeros()
            };
            g[j + 1] = rhs[j] - next * c[j];
        }
    }
    let mut slopes = Vec::with_capacity(n);
    for i in 0..n - 1 {
        slopes.push(d[i] - (g[i] * 2.0 + g[i + 1]) * (h[i] / 6.0));
    }
    slopes.push(d[n - 2] + (g[n - 2] + g[n - 1] * 2.0) * (h[n - 2] / 6.0));
    CubicSpline3::from_hermite(x, y, &slopes).expect("strictly increasing nodes")
}

/// How the smoothing parameter of a region was chosen.
///
/// # Examples
/// ```
/// use myolattice::architecture::choose_known_noise;
/// # use myolattice::architecture::{synthetic::SplitMix64, FibreSmoother};
/// # use nalgebra::Vector3;
/// // 5 fibres of 12 points each on gentle arcs, with Gaussian noise of SD 0.5 mm per coordinate
/// let mut rng = SplitMix64::new(7);
/// let fibres: Vec<FibreSmoother> = (0..5)
///     .map(|f| {
///         let pts: Vec<Vector3<f64>> = (0..12)
///             .map(|i| {
///                 let x = 0.005 * i as f64;
///                 Vector3::new(x, 0.01 * f as f64 + 2.0 * x * x, 0.0)
///                     + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 5e-4
///             })
///             .collect();
///         FibreSmoother::new(&pts).unwrap()
///     })
///     .collect();
/// let c = choose_known_noise(&fibres, 5e-4);
/// assert_eq!((c.noise_sd, c.points), (5e-4, 60));
/// // between the 5 straight lines (2 each) and interpolation (12 each)
/// assert!(c.effective_parameters > 10.0 && c.effective_parameters < 60.0);
/// assert!(c.lambda > 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothingChoice {
    /// Dimensionless smoothing parameter (chord length normalised per fibre).
    pub lambda: f64,
    /// Noise standard deviation per coordinate (m): given, or estimated as
    /// `RSS / (3 (N − tr A))` at the GCV optimum.
    pub noise_sd: f64,
    /// Effective degrees of freedom per coordinate, summed over fibres.
    pub effective_parameters: f64,
    /// Number of points the choice was made from.
    pub points: usize,
}

fn lambda_grid() -> impl Iterator<Item = f64> {
    (0..GRID).map(|i| {
        10f64.powf(LOG_LAMBDA.0 + (LOG_LAMBDA.1 - LOG_LAMBDA.0) * i as f64 / (GRID - 1) as f64)
    })
}

fn minimise(f: impl Fn(f64) -> f64) -> f64 {
    let mut best = (f64::INFINITY, 1.0);
    let mut best_i = 0;
    let grid: Vec<f64> = lambda_grid().collect();
    for (i, &l) in grid.iter().enumerate() {
        let v = f(l);
        if v < best.0 {
            best = (v, l);
            best_i = i;
        }
    }
    // golden-section refinement in log λ between the neighbours of the best grid point
    let (mut a, mut b) = (
        grid[best_i.saturating_sub(1)].ln(),
        grid[(best_i + 1).min(GRID - 1)].ln(),
    );
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c.exp()), f(d.exp()));
    for _ in 0..40 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c.exp());
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d.exp());
        }
    }
    let l = (0.5 * (a + b)).exp();
    if f(l) <= best.0 {
        l
    } else {
        best.1
    }
}

/// GCV choice of one λ for all fibres: minimises `N·RSS(λ) / (N − T(λ))²` with
/// `N = 3 Σ nᵢ` and `T = 3 Σ tr Aᵢ(λ)`. `None` if no fibre has more than 2 points.
///
/// # Examples
/// ```
/// use myolattice::architecture::choose_gcv;
/// # use myolattice::architecture::{synthetic::SplitMix64, FibreSmoother};
/// # use nalgebra::Vector3;
/// // 5 fibres of 12 points each on gentle arcs, with Gaussian noise of SD 0.5 mm per coordinate
/// let mut rng = SplitMix64::new(7);
/// let fibres: Vec<FibreSmoother> = (0..5)
///     .map(|f| {
///         let pts: Vec<Vector3<f64>> = (0..12)
///             .map(|i| {
///                 let x = 0.005 * i as f64;
///                 Vector3::new(x, 0.01 * f as f64 + 2.0 * x * x, 0.0)
///                     + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 5e-4
///             })
///             .collect();
///         FibreSmoother::new(&pts).unwrap()
///     })
///     .collect();
/// let c = choose_gcv(&fibres).unwrap();
/// // the noise SD estimated at the GCV optimum is near the true 0.5 mm
/// assert!((c.noise_sd / 5e-4 - 1.0).abs() < 0.4, "{}", c.noise_sd);
/// let line = FibreSmoother::new(&[Vector3::zeros(), Vector3::x()]).unwrap();
/// assert!(choose_gcv(&[line]).is_none());
/// ```
pub fn choose_gcv(fibres: &[FibreSmoother]) -> Option<SmoothingChoice> {
    let n: usize = fibres.iter().map(|f| f.len()).sum();
    let free: usize = fibres.iter().map(|f| f.len().saturating_sub(2)).sum();
    if free == 0 {
        return None;
    }
    let nn = 3.0 * n as f64;
    let totals = |l: f64| {
        let rss: f64 = fibres.iter().map(|f| f.rss(l)).sum();
        let tr: f64 = 3.0 * fibres.iter().map(|f| f.trace(l)).sum::<f64>();
        (rss, tr)
    };
    let lambda = minimise(|l| {
        let (rss, tr) = totals(l);
        nn * rss / (nn - tr).powi(2)
    });
    let (rss, tr) = totals(lambda);
    Some(SmoothingChoice {
        lambda,
        noise_sd: (rss / (nn - tr)).max(0.0).sqrt(),
        effective_parameters: tr / 3.0,
        points: n,
    })
}

/// Choice of one λ for all fibres when the noise SD per coordinate is known: minimises
/// the unbiased risk estimate `RSS(λ) + 2σ² T(λ)` (Mallows' C_L; Craven & Wahba 1979).
///
/// # Examples
/// ```
/// use myolattice::architecture::choose_known_noise;
/// # use myolattice::architecture::{synthetic::SplitMix64, FibreSmoother};
/// # use nalgebra::Vector3;
/// // 5 fibres of 12 points each on gentle arcs, with Gaussian noise of SD 0.5 mm per coordinate
/// let mut rng = SplitMix64::new(7);
/// let fibres: Vec<FibreSmoother> = (0..5)
///     .map(|f| {
///         let pts: Vec<Vector3<f64>> = (0..12)
///             .map(|i| {
///                 let x = 0.005 * i as f64;
///                 Vector3::new(x, 0.01 * f as f64 + 2.0 * x * x, 0.0)
///                     + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 5e-4
///             })
///             .collect();
///         FibreSmoother::new(&pts).unwrap()
///     })
///     .collect();
/// // no noise: interpolate (λ = 0, every point a degree of freedom)
/// let exact = choose_known_noise(&fibres, 0.0);
/// assert_eq!(exact.lambda, 0.0);
/// assert!((exact.effective_parameters - 60.0).abs() < 1e-6);
/// // more noise, more smoothing
/// assert!(choose_known_noise(&fibres, 1e-3).lambda > choose_known_noise(&fibres, 2e-4).lambda);
/// ```
pub fn choose_known_noise(fibres: &[FibreSmoother], noise_sd: f64) -> SmoothingChoice {
    let n: usize = fibres.iter().map(|f| f.len()).sum();
    let s2 = noise_sd * noise_sd;
    let lambda = if noise_sd > 0.0 {
        minimise(|l| {
            fibres
                .iter()
                .map(|f| f.rss(l) + 2.0 * s2 * 3.0 * f.trace(l))
                .sum()
        })
    } else {
        0.0
    };
    SmoothingChoice {
        lambda,
        noise_sd,
        effective_parameters: fibres.iter().map(|f| f.trace(lambda)).sum(),
        points: n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::architecture::synthetic::SplitMix64;

    #[test]
    fn limits_are_interpolation_and_line() {
        let y: Vec<_> = [0.0, 0.3, 1.1, 1.5, 2.6, 3.0]
            .iter()
            .map(|&x: &f64| Vector3::new(x, (3.0 * x).sin(), x * x))
            .collect();
        let s = FibreSmoother::new(&y).unwrap();
        let interp = s.smooth(0.0);
        for (a, b) in interp.values().iter().zip(&y) {
            assert!((a - b).norm() < 1e-9);
        }
        assert!(s.rss(0.0) < 1e-18);
        assert!((s.trace(0.0) - 6.0).abs() < 1e-9);
        assert!((s.trace(1e12) - 2.0).abs() < 1e-6);
        // λ → ∞: the least-squares line in t (residual orthogonal to 1 and t)
        let line = s.smooth(1e12);
        let t = line.nodes().to_vec();
        let r: Vec<_> = y.iter().zip(line.values()).map(|(a, b)| a - b).collect();
        let s0: Vector3<f64> = r.iter().sum();
        let s1: Vector3<f64> = r.iter().zip(&t).map(|(a, &x)| a * x).sum();
        assert!(s0.norm() < 1e-6 && s1.norm() < 1e-6, "{s0} {s1}");
        // natural spline second derivative zero at the ends (finite differences)
        let sp = s.smooth(1e-3);
        let (a, b) = sp.domain();
        let e = 1e-4 * (b - a);
        let d2 = |x: f64| (sp.eval(x + e) - 2.0 * sp.eval(x) + sp.eval(x - e)) / (e * e);
        assert!(d2(a + e).norm() < 1e-2 * d2(0.5 * (a + b)).norm().max(1.0));
    }

    #[test]
    fn gcv_recovers_noise_level() {
        let mut rng = SplitMix64::new(3);
        let sd = 2e-4;
        let fibres: Vec<FibreSmoother> = (0..60)
            .map(|f| {
                let pts: Vec<_> = (0..10)
                    .map(|i| {
                        let x = 0.005 * i as f64 + 0.001 * rng.uniform();
                        Vector3::new(x, 0.01 * (30.0 * x).sin() + 0.001 * f as f64, 0.2 * x * x)
                            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sd
                    })
                    .collect();
                FibreSmoother::new(&pts).unwrap()
            })
            .collect();
        let c = choose_gcv(&fibres).unwrap();
        assert!((c.noise_sd / sd - 1.0).abs() < 0.25, "{c:?}");
        let k = choose_known_noise(&fibres, sd);
        assert!(k.lambda > 0.0 && k.effective_parameters < 10.0 * 60.0);
    }
}
