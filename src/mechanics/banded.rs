//! Banded Cholesky factorisation for the constant system matrix of the integrator.

use nalgebra::Vector3;

/// Cholesky factor L (A = L Lᵀ) of a symmetric positive definite banded matrix,
/// stored by rows: `l[i * (bw + 1) + d] = L[i][i - d]`.
///
/// # Examples
/// ```
/// use myolattice::mechanics::banded::BandedCholesky;
/// use nalgebra::Vector3;
/// // tridiagonal A = tridiag(-1, 4, -1) of order 4, bandwidth 1: rows [A[i][i], A[i][i-1]]
/// let n = 4;
/// let a: Vec<f64> = (0..n).flat_map(|i| [4.0, if i == 0 { 0.0 } else { -1.0 }]).collect();
/// let chol = BandedCholesky::factor(n, 1, &a).unwrap();
/// assert_eq!(chol.len(), 4);
/// // x known, b = A x, then solve back
/// let x: Vec<Vector3<f64>> = (0..n).map(|i| Vector3::new(i as f64, 1.0, -2.0 * i as f64)).collect();
/// let mut b: Vec<Vector3<f64>> = (0..n)
///     .map(|i| {
///         let mut r = x[i] * 4.0;
///         if i > 0 { r -= x[i - 1]; }
///         if i + 1 < n { r -= x[i + 1]; }
///         r
///     })
///     .collect();
/// chol.solve_in_place(&mut b);
/// assert!(b.iter().zip(&x).all(|(got, want)| (got - want).norm() < 1e-14));
/// // an indefinite matrix fails at the row whose pivot is not positive
/// let bad = [1.0, 0.0, 1.0, 2.0]; // [[1, 2], [2, 1]]
/// assert_eq!(BandedCholesky::factor(2, 1, &bad).unwrap_err(), 1);
/// ```
#[derive(Debug, Clone)]
pub struct BandedCholesky {
    n: usize,
    bw: usize,
    l: Vec<f64>,
}

impl BandedCholesky {
    /// Factorises A given in the same band layout (`a[i * (bw + 1) + d] = A[i][i - d]`).
    /// Returns the failing row if A is not positive definite.
    pub fn factor(n: usize, bw: usize, a: &[f64]) -> Result<Self, usize> {
        let w = bw + 1;
        assert_eq!(a.len(), n * w);
        let mut l = vec![0.0; n * w];
        for i in 0..n {
            let j0 = i.saturating_sub(bw);
            for j in j0..i {
                let k0 = j0.max(j.saturating_sub(bw));
                let mut s = a[i * w + (i - j)];
                for k in k0..j {
                    s -= l[i * w + (i - k)] * l[j * w + (j - k)];
                }
                l[i * w + (i - j)] = s / l[j * w];
            }
            let mut s = a[i * w];
            for k in j0..i {
                let v = l[i * w + (i - k)];
                s -= v * v;
            }
            if s.is_nan() || s <= 0.0 {
                return Err(i);
            }
            l[i * w] = s.sqrt();
        }
        Ok(Self { n, bw, l })
    }

    /// Order of the matrix.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True for the empty matrix.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Solves A X = B in place for three right-hand sides at once (one per coordinate).
    #[allow(clippy::needless_range_loop)] // band indices read clearer than iterator chains
    pub fn solve_in_place(&self, b: &mut [Vector3<f64>]) {
        let (n, bw, w) = (self.n, self.bw, self.bw + 1);
        debug_assert_eq!(b.len(), n);
        for i in 0..n {
            let mut s = b[i];
            for k in i.saturating_sub(bw)..i {
                s -= b[k] * self.l[i * w + (i - k)];
            }
            b[i] = s / self.l[i * w];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..(i + bw + 1).min(n) {
                s -= b[k] * self.l[k * w + (k - i)];
            }
            b[i] = s / self.l[i * w];
        }
    }
}

impl BandedCholesky {
    /// Solves A X = B and A Y = C in one pass over the factor (six right-hand sides),
    /// which halves the memory traffic of two separate solves.
    pub fn solve_pair_in_place(&self, b: &mut [Vector3<f64>], c: &mut [Vector3<f64>]) {
        let (n, bw, w) = (self.n, self.bw, self.bw + 1);
        debug_assert!(b.len() == n && c.len() == n);
        for i in 0..n {
            let (mut s, mut t) = (b[i], c[i]);
            for k in i.saturating_sub(bw)..i {
                let l = self.l[i * w + (i - k)];
                s -= b[k] * l;
                t -= c[k] * l;
            }
            let d = self.l[i * w];
            b[i] = s / d;
            c[i] = t / d;
        }
        for i in (0..n).rev() {
            let (mut s, mut t) = (b[i], c[i]);
            for k in i + 1..(i + bw + 1).min(n) {
                let l = self.l[k * w + (k - i)];
                s -= b[k] * l;
                t -= c[k] * l;
            }
            let d = self.l[i * w];
            b[i] = s / d;
            c[i] = t / d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn solves_a_banded_spd_system() {
        let (n, bw) = (40, 5);
        let w = bw + 1;
        let mut a = vec![0.0; n * w];
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n {
            for d in 1..=bw.min(i) {
                let v = -1.0 / (1.0 + d as f64 + (i % 3) as f64);
                a[i * w + d] = v;
                dense[i][i - d] = v;
                dense[i - d][i] = v;
            }
        }
        for i in 0..n {
            let off: f64 = dense[i].iter().map(|v: &f64| v.abs()).sum();
            a[i * w] = off + 1.0;
            dense[i][i] = off + 1.0;
        }
        let f = BandedCholesky::factor(n, bw, &a).unwrap();
        let x: Vec<Vector3<f64>> = (0..n)
            .map(|i| Vector3::new(i as f64, (i as f64).sin(), 1.0))
            .collect();
        let mut b: Vec<Vector3<f64>> = (0..n)
            .map(|i| (0..n).map(|j| x[j] * dense[i][j]).sum())
            .collect();
        let mut c = b.clone();
        let mut d = b.clone();
        f.solve_in_place(&mut b);
        for (p, q) in b.iter().zip(&x) {
            assert!((p - q).norm() < 1e-10);
        }
        f.solve_pair_in_place(&mut c, &mut d);
        assert_eq!(c, b);
        assert_eq!(d, b);
    }
}
