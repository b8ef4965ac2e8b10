//! Fitting a solid to a sampling function: q = B⁻¹ x at the basis maxima (the paper's Eq. 2 and 4).
//!
//! The collocation matrix of the tensor-product solid is the Kronecker product
//! B = B_w ⊗ B_v ⊗ B_u of three 1-D collocation matrices, so B⁻¹ x is three small
//! 1-D solves (one per axis, applied along every lattice line) instead of one
//! n_u n_v n_w square solve, and κ₂(B) = κ₂(B_u) κ₂(B_v) κ₂(B_w).

use super::knots::KnotVector;
use super::solid::{BSplineSolid, SolidError};
use faer::Mat;
use nalgebra::Vector3;
use thiserror::Error;

/// Fitting failures.
///
/// # Examples
/// ```
/// use myolattice::spline::{fit_solid, FitError};
/// use nalgebra::Vector3;
/// // a sampling function that is undefined at the u = 0 face
/// let err = fit_solid([4, 4, 4], [3, 3, 3], |u, v, w| Vector3::new(1.0 / u, v, w)).unwrap_err();
/// assert!(matches!(err, FitError::NotFinite { at } if at[0] == 0.0));
/// assert!(err.to_string().contains("(u,v,w)"));
/// // too few control points along v for the degree: the error names the axis
/// let err = fit_solid([4, 2, 4], [3, 3, 3], |u, v, w| Vector3::new(u, v, w)).unwrap_err();
/// assert!(matches!(err, FitError::Solid(_)));
/// assert!(err.to_string().starts_with("knot vector v"));
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// A 1-D collocation matrix is singular or too ill-conditioned.
    #[error("collocation matrix along {axis} is singular or ill-conditioned (condition number {condition:.3e})")]
    IllConditioned {
        /// `u`, `v` or `w`.
        axis: char,
        /// 2-norm condition number.
        condition: f64,
    },
    /// A sample of the sampling function is not finite.
    #[error("sample at (u,v,w) = ({:.6}, {:.6}, {:.6}) is not finite", .at[0], .at[1], .at[2])]
    NotFinite {
        /// Parameters of the sample.
        at: [f64; 3],
    },
    /// The fitted solid is invalid.
    #[error(transparent)]
    Solid(#[from] SolidError),
}

const AXES: [char; 3] = ['u', 'v', 'w'];

/// Dense 1-D collocation matrix `B[r][i] = N_i(params[r])`.
///
/// # Examples
/// ```
/// use myolattice::spline::{collocation_matrix, KnotVector};
/// let kv = KnotVector::uniform(6, 3);
/// let params = [0.0, 0.1, 0.45, 0.8, 1.0];
/// let b = collocation_matrix(&kv, &params);
/// assert_eq!((b.nrows(), b.ncols()), (5, 6));
/// // each row is the basis at one parameter: a partition of unity
/// for r in 0..b.nrows() {
///     let sum: f64 = (0..b.ncols()).map(|c| b[(r, c)]).sum();
///     assert!((sum - 1.0).abs() < 1e-14);
/// }
/// // clamped ends: N_0(0) = 1 and N_5(1) = 1
/// assert_eq!((b[(0, 0)], b[(4, 5)]), (1.0, 1.0));
/// ```
pub fn collocation_matrix(kv: &KnotVector, params: &[f64]) -> Mat<f64> {
    let n = kv.control_count();
    let p = kv.degree();
    let mut m = Mat::<f64>::zeros(params.len(), n);
    for (r, &u) in params.iter().enumerate() {
        let b = kv.basis_ders(u, 0);
        for a in 0..=p {
            m[(r, b.first(p) + a)] = b.values[0][a];
        }
    }
    m
}

/// 2-norm condition number of a square matrix (ratio of extreme singular values).
///
/// # Examples
/// ```
/// use myolattice::spline::condition_number;
/// use faer::Mat;
/// // diagonal matrix: the ratio of its largest to smallest |entry|
/// let d = Mat::<f64>::from_fn(3, 3, |r, c| if r == c { [2.0, -8.0, 0.5][r] } else { 0.0 });
/// assert!((condition_number(&d) - 16.0).abs() < 1e-12);
/// // a singular matrix has an infinite condition number
/// assert!(condition_number(&Mat::<f64>::zeros(2, 2)).is_infinite());
/// ```
pub fn condition_number(m: &Mat<f64>) -> f64 {
    match m.singular_values() {
        Ok(s) if !s.is_empty() => {
            let (mx, mn) = s
                .iter()
                .fold((0.0f64, f64::INFINITY), |(a, b), &x| (a.max(x), b.min(x)));
            if mn == 0.0 {
                f64::INFINITY
            } else {
                mx / mn
            }
        }
        _ => f64::INFINITY,
    }
}

/// Solves `m · X = rhs` for 3-vectors (LU with partial pivoting).
///
/// # Failures
/// [`FitError::IllConditioned`] if the solution is not finite.
///
/// # Examples
/// ```
/// use myolattice::spline::{solve_dense, FitError};
/// use faer::Mat;
/// use nalgebra::Vector3;
/// let m = Mat::<f64>::from_fn(2, 2, |r, c| [[2.0, 1.0], [1.0, 3.0]][r][c]);
/// let x = [Vector3::new(1.0, 0.0, -1.0), Vector3::new(0.5, 2.0, 4.0)];
/// // right-hand side m·x, then solve back
/// let rhs = [x[0] * 2.0 + x[1], x[0] + x[1] * 3.0];
/// let got = solve_dense(&m, &rhs).unwrap();
/// assert!((got[0] - x[0]).norm() < 1e-14 && (got[1] - x[1]).norm() < 1e-14);
/// // a singular matrix is refused
/// let zero = Mat::<f64>::zeros(2, 2);
/// assert!(matches!(solve_dense(&zero, &rhs), Err(FitError::IllConditioned { .. })));
/// ```
pub fn solve_dense(m: &Mat<f64>, rhs: &[Vector3<f64>]) -> Result<Vec<Vector3<f64>>, FitError> {
    use faer::linalg::solvers::Solve;
    let n = rhs.len();
    let b = Mat::<f64>::from_fn(n, 3, |r, c| rhs[r][c]);
    let x = m.partial_piv_lu().solve(&b);
    let out: Vec<Vector3<f64>> = (0..n)
        .map(|r| Vector3::new(x[(r, 0)], x[(r, 1)], x[(r, 2)]))
        .collect();
    if out.iter().any(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(FitError::IllConditioned {
            axis: '?',
            condition: condition_number(m),
        });
    }
    Ok(out)
}

/// The collocation operator of a solid layout: the sampling parameters (basis maxima),
/// the three 1-D matrices and their inverses.
///
/// # Examples
/// ```
/// use myolattice::spline::{Collocation, KnotVector};
/// use nalgebra::Vector3;
/// let kv = [KnotVector::uniform(5, 3), KnotVector::uniform(4, 2), KnotVector::uniform(6, 3)];
/// let c = Collocation::new(&kv).unwrap();
/// // fit an affine map exactly
/// let f = |u: f64, v: f64, w: f64| Vector3::new(2.0 * u + v, v - w, 3.0 * w);
/// let (solid, report) = c.fit_solid(f).unwrap();
/// assert!((solid.eval(0.3, 0.6, 0.2) - f(0.3, 0.6, 0.2)).norm() < 1e-12);
/// assert!(report.condition_number < 100.0);
/// ```
#[derive(Debug, Clone)]
pub struct Collocation {
    knots: [KnotVector; 3],
    params: [Vec<f64>; 3],
    matrices: [Mat<f64>; 3],
    inverses: [Mat<f64>; 3],
    conditions: [f64; 3],
}

/// Diagnostics of a fit.
///
/// # Examples
/// ```
/// use myolattice::spline::fit_solid;
/// use nalgebra::Vector3;
/// let (_, report) = fit_solid([5, 4, 6], [3, 2, 3], |u, v, w| Vector3::new(u, v * v, w)).unwrap();
/// // κ₂(B) is the product of the per-axis condition numbers
/// let product: f64 = report.axis_condition.iter().product();
/// assert!((report.condition_number - product).abs() <= 1e-12 * product);
/// // the fit interpolates the samples
/// assert!(report.max_sample_residual < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    /// κ₂(B) = product of the three 1-D condition numbers.
    pub condition_number: f64,
    /// κ₂ of B_u, B_v, B_w.
    pub axis_condition: [f64; 3],
    /// Largest distance between the fitted solid and the samples at the sampling parameters (m);
    /// round-off only, since the fit interpolates.
    pub max_sample_residual: f64,
}

impl Collocation {
    /// Builds the operator for the given knot vectors.
    ///
    /// # Failures
    /// [`FitError::IllConditioned`] when a 1-D matrix has condition number above 1e12.
    pub fn new(knots: &[KnotVector; 3]) -> Result<Self, FitError> {
        let params = [0, 1, 2].map(|a| knots[a].basis_maxima());
        let matrices = [0, 1, 2].map(|a| collocation_matrix(&knots[a], &params[a]));
        let conditions = [0, 1, 2].map(|a| condition_number(&matrices[a]));
        for a in 0..3 {
            if !(conditions[a] < 1e12) {
                return Err(FitError::IllConditioned {
                    axis: AXES[a],
                    condition: conditions[a],
                });
            }
        }
        let inverses = [0, 1, 2].map(|a| {
            use faer::linalg::solvers::Solve;
            let n = matrices[a].nrows();
            matrices[a]
                .partial_piv_lu()
                .solve(Mat::<f64>::identity(n, n))
        });
        Ok(Self {
            knots: knots.clone(),
            params,
            matrices,
            inverses,
            conditions,
        })
    }

    /// Sampling parameters (the basis maxima) per axis.
    pub fn params(&self) -> &[Vec<f64>; 3] {
        &self.params
    }

    /// The 1-D collocation matrices.
    pub fn matrices(&self) -> &[Mat<f64>; 3] {
        &self.matrices
    }

    /// The inverses of the 1-D collocation matrices.
    pub fn inverses(&self) -> &[Mat<f64>; 3] {
        &self.inverses
    }

    /// κ₂(B) = κ₂(B_u) κ₂(B_v) κ₂(B_w).
    pub fn condition_number(&self) -> f64 {
        self.conditions.iter().product()
    }

    /// Lattice size.
    pub fn size(&self) -> [usize; 3] {
        [0, 1, 2].map(|a| self.params[a].len())
    }

    /// The sampling parameters (u_i, v_j, w_k) of every lattice index, flat order.
    pub fn grid(&self) -> Vec<[f64; 3]> {
        let [nu, nv, nw] = self.size();
        let mut g = Vec::with_capacity(nu * nv * nw);
        for k in 0..nw {
            for j in 0..nv {
                for i in 0..nu {
                    g.push([self.params[0][i], self.params[1][j], self.params[2][k]]);
                }
            }
        }
        g
    }

    /// Applies `m` (an n_a × n_a matrix) along axis `a` of a lattice-shaped array, in place.
    /// `line` is scratch of length ≥ n_a.
    pub fn apply_along(
        size: [usize; 3],
        a: usize,
        m: &Mat<f64>,
        data: &mut [Vector3<f64>],
        line: &mut [Vector3<f64>],
    ) {
        let n = size[a];
        let stride = [1, size[0], size[0] * size[1]][a];
        let lines = data.len() / n;
        for l in 0..lines {
            // base index of line l: enumerate the other two axes
            let base = match a {
                0 => l * size[0],
                1 => (l % size[0]) + (l / size[0]) * size[0] * size[1],
                _ => l,
            };
            for r in 0..n {
                let mut s = Vector3::zeros();
                for c in 0..n {
                    s += data[base + c * stride] * m[(r, c)];
                }
                line[r] = s;
            }
            for r in 0..n {
                data[base + r * stride] = line[r];
            }
        }
    }

    /// q = B⁻¹ x for samples x on [`Collocation::grid`] (flat order), in place.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{Collocation, KnotVector};
    /// use nalgebra::Vector3;
    /// let c = Collocation::new(&[KnotVector::uniform(5, 3), KnotVector::uniform(4, 2), KnotVector::uniform(4, 3)]).unwrap();
    /// let q: Vec<Vector3<f64>> = (0..c.grid().len()).map(|i| Vector3::new(i as f64, (i * i) as f64, 1.0)).collect();
    /// // x = B q, then q = B⁻¹ x: a round trip
    /// let mut data = q.clone();
    /// c.apply_in_place(&mut data);
    /// c.solve_in_place(&mut data);
    /// assert!(data.iter().zip(&q).all(|(a, b)| (a - b).norm() < 1e-9 * (1.0 + b.norm())));
    /// ```
    pub fn solve_in_place(&self, data: &mut [Vector3<f64>]) {
        let size = self.size();
        let mut line = vec![Vector3::zeros(); *size.iter().max().unwrap()];
        for a in 0..3 {
            Self::apply_along(size, a, &self.inverses[a], data, &mut line);
        }
    }

    /// x = B q: the solid at the sampling grid, in place.
    pub fn apply_in_place(&self, data: &mut [Vector3<f64>]) {
        let size = self.size();
        let mut line = vec![Vector3::zeros(); *size.iter().max().unwrap()];
        for a in 0..3 {
            Self::apply_along(size, a, &self.matrices[a], data, &mut line);
        }
    }

    /// Samples `f` at the grid and fits the solid (Eq. 4).
    ///
    /// # Failures
    /// [`FitError::NotFinite`] if a sample is NaN or infinite.
    pub fn fit_solid(
        &self,
        f: impl Fn(f64, f64, f64) -> Vector3<f64>,
    ) -> Result<(BSplineSolid, FitReport), FitError> {
        let grid = self.grid();
        let mut data = Vec::with_capacity(grid.len());
        for g in &grid {
            let x = f(g[0], g[1], g[2]);
            if !x.iter().all(|c| c.is_finite()) {
                return Err(FitError::NotFinite { at: *g });
            }
            data.push(x);
        }
        let samples = data.clone();
        self.solve_in_place(&mut data);
        let solid = BSplineSolid::try_new(self.knots.clone(), data)?;
        let max_sample_residual = grid
            .iter()
            .zip(&samples)
            .map(|(g, x)| (solid.eval(g[0], g[1], g[2]) - x).norm())
            .fold(0.0, f64::max);
        Ok((
            solid,
            FitReport {
                condition_number: self.condition_number(),
                axis_condition: self.conditions,
                max_sample_residual,
            },
        ))
    }
}

/// Fits a solid with uniform clamped knots of the given size and degrees to `f`.
///
/// # Failures
/// See [`Collocation::new`] and [`Collocation::fit_solid`]; bad sizes give [`FitError::Solid`].
///
/// # Examples
/// ```
/// use myolattice::spline::fit_solid;
/// use nalgebra::Vector3;
/// // a quadratic map lies in the span of a degree-2 (and 3) basis: reproduced exactly
/// let f = |u: f64, v: f64, w: f64| Vector3::new(u * u, u * v + w, 0.2 * w * w);
/// let (solid, _) = fit_solid([4, 4, 5], [2, 2, 3], f).unwrap();
/// assert_eq!(solid.size(), [4, 4, 5]);
/// for &(u, v, w) in &[(0.1, 0.9, 0.5), (0.77, 0.3, 0.05)] {
///     assert!((solid.eval(u, v, w) - f(u, v, w)).norm() < 1e-12);
/// }
/// ```
pub fn fit_solid(
    size: [usize; 3],
    degrees: [usize; 3],
    f: impl Fn(f64, f64, f64) -> Vector3<f64>,
) -> Result<(BSplineSolid, FitReport), FitError> {
    let mut knots = Vec::with_capacity(3);
    for a in 0..3 {
        knots.push(
            KnotVector::try_uniform(size[a], degrees[a]).map_err(|source| SolidError::Knots {
                axis: AXES[a],
                source,
            })?,
        );
    }
    let knots: [KnotVector; 3] = knots.try_into().expect("three axes");
    Collocation::new(&knots)?.fit_solid(f)
}

/// Divided second differences of control points over their Greville abscissae `g`
/// ((n−2) × n): zero exactly for the control points of an affine map.
fn second_differences(g: &[f64]) -> Mat<f64> {
    let n = g.len();
    let rows = n.saturating_sub(2);
    let mut d = Mat::<f64>::zeros(rows.max(1), n);
    for r in 0..rows {
        let (h0, h1) = (g[r + 1] - g[r], g[r + 2] - g[r + 1]);
        d[(r, r)] = 1.0 / h0;
        d[(r, r + 1)] = -1.0 / h0 - 1.0 / h1;
        d[(r, r + 2)] = 1.0 / h1;
    }
    d
}

/// An approximating (least-squares) fit of a solid to samples of a sampling function
/// on a grid denser than the lattice, with a smoothness penalty on the control points.
///
/// Along each axis `a` with `n` control points and `m > n` sample parameters
/// (equally spaced, both ends included) the 1-D operator is
/// `G = (BᵀB + μ s DᵀD)⁻¹ Bᵀ` (B the m × n collocation matrix, D divided second differences
/// of the control points over their Greville abscissae, so affine maps are not penalised — a P-spline penalty, Eilers & Marx 1996 — and
/// `s = tr(BᵀB)/tr(DᵀD)` so that `μ` is dimensionless). The solid's control points are
/// `(G_w ⊗ G_v ⊗ G_u) x`, applied axis by axis like [`Collocation`]; with `μ = 0` this is
/// the exact least-squares solution on the tensor grid (the pseudo-inverse of a
/// Kronecker product is the Kronecker product of the pseudo-inverses).
///
/// # Examples
/// ```
/// use myolattice::spline::{KnotVector, LeastSquares};
/// use nalgebra::Vector3;
/// let kv = [KnotVector::uniform(5, 3), KnotVector::uniform(4, 2), KnotVector::uniform(6, 3)];
/// let ls = LeastSquares::new(&kv, [15, 12, 18], 1e-3).unwrap();
/// let f = |u: f64, v: f64, w: f64| Vector3::new(2.0 * u + v, v - w, 3.0 * w);
/// let (solid, _) = ls.fit_solid(f).unwrap();
/// assert!((solid.eval(0.3, 0.6, 0.2) - f(0.3, 0.6, 0.2)).norm() < 1e-10); // affine maps are not penalised
/// ```
#[derive(Debug, Clone)]
pub struct LeastSquares {
    knots: [KnotVector; 3],
    params: [Vec<f64>; 3],
    operators: [Mat<f64>; 3],
    conditions: [f64; 3],
    penalty: f64,
}

impl LeastSquares {
    /// Builds the operator with `samples[a]` sample parameters along axis `a`
    /// (at least the number of control points) and penalty weight `penalty ≥ 0`.
    ///
    /// # Failures
    /// [`FitError::IllConditioned`] when a normal matrix has condition number above 1e12.
    pub fn new(
        knots: &[KnotVector; 3],
        samples: [usize; 3],
        penalty: f64,
    ) -> Result<Self, FitError> {
        use faer::linalg::solvers::Solve;
        let mut params: [Vec<f64>; 3] = Default::default();
        let mut operators: [Mat<f64>; 3] = [Mat::zeros(0, 0), Mat::zeros(0, 0), Mat::zeros(0, 0)];
        let mut conditions = [0.0; 3];
        for a in 0..3 {
            let n = knots[a].control_count();
            let m = samples[a].max(n).max(2);
            params[a] = (0..m).map(|i| i as f64 / (m - 1) as f64).collect();
            let b = collocation_matrix(&knots[a], &params[a]);
            let btb = b.transpose() * &b;
            let d = second_differences(&knots[a].greville());
            let dtd = d.transpose() * &d;
            let tr = |x: &Mat<f64>| (0..x.nrows()).map(|i| x[(i, i)]).sum::<f64>();
            let scale = if tr(&dtd) > 0.0 {
                tr(&btb) / tr(&dtd)
            } else {
                0.0
            };
            let normal = &btb + &dtd * faer::Scale(penalty.max(0.0) * scale);
            // κ₂ of the least-squares problem: √κ₂(normal matrix)
            conditions[a] = condition_number(&normal).sqrt();
            if !(conditions[a] < 1e12) {
                return Err(FitError::IllConditioned {
                    axis: AXES[a],
                    condition: conditions[a],
                });
            }
            operators[a] = normal.partial_piv_lu().solve(b.transpose());
        }
        Ok(Self {
            knots: knots.clone(),
            params,
            operators,
            conditions,
            penalty,
        })
    }

    /// Sample parameters per axis.
    pub fn params(&self) -> &[Vec<f64>; 3] {
        &self.params
    }

    /// Penalty weight μ.
    pub fn penalty(&self) -> f64 {
        self.penalty
    }

    /// Product of the three 1-D condition numbers.
    pub fn condition_number(&self) -> f64 {
        self.conditions.iter().product()
    }

    /// Fits the control points to samples on the grid `params` (index `i + m_u (j + m_v k)`).
    ///
    /// # Failures
    /// [`FitError::NotFinite`] for a non-finite sample, [`FitError::Solid`] if the solid is invalid.
    pub fn fit_samples(
        &self,
        samples: &[Vector3<f64>],
    ) -> Result<(BSplineSolid, FitReport), FitError> {
        let m = [0, 1, 2].map(|a| self.params[a].len());
        assert_eq!(samples.len(), m[0] * m[1] * m[2], "fit_samples: grid size");
        if let Some(i) = samples
            .iter()
            .position(|x| !x.iter().all(|c| c.is_finite()))
        {
            let at = [
                self.params[0][i % m[0]],
                self.params[1][(i / m[0]) % m[1]],
                self.params[2][i / (m[0] * m[1])],
            ];
            return Err(FitError::NotFinite { at });
        }
        // apply G_u, G_v, G_w in turn, shrinking one axis at a time
        let mut data = samples.to_vec();
        let mut size = m;
        for a in 0..3 {
            let g = &self.operators[a];
            let n = g.nrows();
            let mut out_size = size;
            out_size[a] = n;
            let mut out = vec![Vector3::zeros(); out_size[0] * out_size[1] * out_size[2]];
            let stride_in = [1, size[0], size[0] * size[1]];
            let stride_out = [1, out_size[0], out_size[0] * out_size[1]];
            let others: Vec<usize> = (0..3).filter(|&b| b != a).collect();
            for i1 in 0..size[others[1]] {
                for i0 in 0..size[others[0]] {
                    let base_in = i0 * stride_in[others[0]] + i1 * stride_in[others[1]];
                    let base_out = i0 * stride_out[others[0]] + i1 * stride_out[others[1]];
                    for r in 0..n {
                        let mut s = Vector3::zeros();
                        for c in 0..size[a] {
                            s += data[base_in + c * stride_in[a]] * g[(r, c)];
                        }
                        out[base_out + r * stride_out[a]] = s;
                    }
                }
            }
            data = out;
            size = out_size;
        }
        let solid = BSplineSolid::try_new(self.knots.clone(), data)?;
        let mut max_sample_residual = 0.0f64;
        for k in 0..m[2] {
            for j in 0..m[1] {
                for i in 0..m[0] {
                    let x = solid.eval(self.params[0][i], self.params[1][j], self.params[2][k]);
                    max_sample_residual =
                        max_sample_residual.max((x - samples[i + m[0] * (j + m[1] * k)]).norm());
                }
            }
        }
        Ok((
            solid,
            FitReport {
                condition_number: self.condition_number(),
                axis_condition: self.conditions,
                max_sample_residual,
            },
        ))
    }

    /// Samples `f` on the grid and fits.
    ///
    /// # Failures
    /// See [`LeastSquares::fit_samples`].
    pub fn fit_solid(
        &self,
        f: impl Fn(f64, f64, f64) -> Vector3<f64>,
    ) -> Result<(BSplineSolid, FitReport), FitError> {
        let mut data = Vec::new();
        for &w in &self.params[2] {
            for &v in &self.params[1] {
                for &u in &self.params[0] {
                    data.push(f(u, v, w));
                }
            }
        }
        self.fit_samples(&data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kronecker_solve_equals_full_solve() {
        let kv = [
            KnotVector::uniform(4, 2),
            KnotVector::uniform(5, 3),
            KnotVector::uniform(3, 1),
        ];
        let c = Collocation::new(&kv).unwrap();
        let [nu, nv, nw] = c.size();
        let n = nu * nv * nw;
        // full matrix B[(i,j,k), (a,b,c)] = Bu[i,a] Bv[j,b] Bw[k,c]
        let m = c.matrices();
        let full = Mat::<f64>::from_fn(n, n, |r, s| {
            let (i, j, k) = (r % nu, (r / nu) % nv, r / (nu * nv));
            let (a, b, cc) = (s % nu, (s / nu) % nv, s / (nu * nv));
            m[0][(i, a)] * m[1][(j, b)] * m[2][(k, cc)]
        });
        let x: Vec<Vector3<f64>> = (0..n)
            .map(|t| Vector3::new((t as f64).sin(), (t as f64 * 0.3).cos(), t as f64 * 0.01))
            .collect();
        let direct = solve_dense(&full, &x).unwrap();
        let mut fast = x.clone();
        c.solve_in_place(&mut fast);
        for (a, b) in direct.iter().zip(&fast) {
            assert!((a - b).norm() < 1e-10);
        }
        let kappa_full = condition_number(&full);
        assert!((kappa_full - c.condition_number()).abs() < 1e-8 * kappa_full);
        let mut back = fast.clone();
        c.apply_in_place(&mut back);
        for (a, b) in back.iter().zip(&x) {
            assert!((a - b).norm() < 1e-12);
        }
    }

    #[test]
    fn fit_interpolates_and_converges() {
        let f = |u: f64, v: f64, w: f64| {
            Vector3::new((2.0 * u).sin(), v * v + 0.3 * u, (w * 3.0).exp() * 0.1)
        };
        let mut errs = Vec::new();
        for n in [5usize, 9, 17] {
            let (solid, rep) = fit_solid([n, n, n], [3, 3, 3], f).unwrap();
            assert!(rep.max_sample_residual < 1e-12);
            let e = (0..20)
                .map(|t| {
                    let s = t as f64 / 19.0;
                    (solid.eval(s, 1.0 - s, 0.5 * s) - f(s, 1.0 - s, 0.5 * s)).norm()
                })
                .fold(0.0, f64::max);
            errs.push(e);
        }
        assert!(
            errs[1] < errs[0] / 4.0 && errs[2] < errs[1] / 4.0,
            "{errs:?}"
        );
    }

    #[test]
    fn least_squares_without_penalty_matches_dense_solve() {
        let kv = [
            KnotVector::uniform(4, 2),
            KnotVector::uniform(5, 3),
            KnotVector::uniform(3, 1),
        ];
        let ls = LeastSquares::new(&kv, [9, 11, 7], 0.0).unwrap();
        let f = |u: f64, v: f64, w: f64| {
            Vector3::new((3.0 * u).sin() + w, (v * 2.0).cos() * u, (u + v + w).exp())
        };
        let (solid, _) = ls.fit_solid(f).unwrap();
        // dense normal equations of the full tensor problem
        let p = ls.params();
        let m = [p[0].len(), p[1].len(), p[2].len()];
        let b = [0, 1, 2].map(|a| collocation_matrix(&kv[a], &p[a]));
        let n = [4, 5, 3];
        let rows = m[0] * m[1] * m[2];
        let cols = n[0] * n[1] * n[2];
        let full = Mat::<f64>::from_fn(rows, cols, |r, c| {
            let (i, j, k) = (r % m[0], (r / m[0]) % m[1], r / (m[0] * m[1]));
            let (a, bb, cc) = (c % n[0], (c / n[0]) % n[1], c / (n[0] * n[1]));
            b[0][(i, a)] * b[1][(j, bb)] * b[2][(k, cc)]
        });
        let x: Vec<Vector3<f64>> = (0..rows)
            .map(|r| {
                f(
                    p[0][r % m[0]],
                    p[1][(r / m[0]) % m[1]],
                    p[2][r / (m[0] * m[1])],
                )
            })
            .collect();
        let ata = full.transpose() * &full;
        let atx: Vec<Vector3<f64>> = (0..cols)
            .map(|c| (0..rows).map(|r| x[r] * full[(r, c)]).sum())
            .collect();
        let q = solve_dense(&ata, &atx).unwrap();
        for (a, b) in q.iter().zip(solid.points()) {
            assert!((a - b).norm() < 1e-9, "{a} vs {b}");
        }
        // a penalty leaves affine maps alone and smooths a wiggle
        let ls = LeastSquares::new(&kv, [9, 11, 7], 10.0).unwrap();
        let affine = |u: f64, v: f64, w: f64| Vector3::new(u + 2.0 * v, w - u, 0.5 * v);
        let (s2, _) = ls.fit_solid(affine).unwrap();
        assert!((s2.eval(0.3, 0.8, 0.1) - affine(0.3, 0.8, 0.1)).norm() < 1e-10);
    }

    #[test]
    fn nan_sample_is_reported() {
        let e = fit_solid([4, 4, 4], [2, 2, 2], |u, _, _| {
            Vector3::new(if u > 0.5 { f64::NAN } else { u }, 0.0, 0.0)
        })
        .unwrap_err();
        assert!(matches!(e, FitError::NotFinite { .. }));
    }
}
