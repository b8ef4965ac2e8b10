//! Clamped (open) knot vectors and the B-spline basis on them.
//!
//! The algorithms are those of Piegl & Tiller, *The NURBS Book* (2nd ed.):
//! A2.1 (span search) and A2.3 (basis functions and derivatives). Evaluation
//! works on fixed-size stack arrays, so it never touches the heap.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Highest supported degree. Muscle lattices use 1–5; the bound lets every
/// basis evaluation live on the stack.
pub const MAX_DEGREE: usize = 15;
const MAX_ORDER: usize = MAX_DEGREE + 1;

/// What is wrong with a knot vector.
///
/// # Examples
/// ```
/// use myolattice::spline::{KnotError, KnotVector};
/// let e = KnotVector::try_new(vec![0.0, 0.0, 0.7, 0.4, 1.0, 1.0], 1).unwrap_err();
/// assert_eq!(e, KnotError::NotMonotone { index: 3, value: 0.4, previous: 0.7 });
/// assert!(e.to_string().contains("knot 3 = 0.4 < knot 2 = 0.7"));
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KnotError {
    /// Degree 0 or above [`MAX_DEGREE`].
    #[error("degree {0} is not supported (1..={MAX_DEGREE})")]
    BadDegree(usize),
    /// Too few control points for the degree.
    #[error("degree {degree} needs at least {} control points, got {count}", degree + 1)]
    TooFewControlPoints {
        /// Requested degree.
        degree: usize,
        /// Number of control points.
        count: usize,
    },
    /// Knot count is not `n + p + 1`.
    #[error("expected {expected} knots (control points + degree + 1), got {got}")]
    WrongCount {
        /// Expected number of knots.
        expected: usize,
        /// Given number of knots.
        got: usize,
    },
    /// A knot is NaN or infinite.
    #[error("knot {index} is not finite ({value})")]
    NotFinite {
        /// Index of the knot.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Knots decrease somewhere.
    #[error("knots are not non-decreasing: knot {index} = {value} < knot {} = {previous}", index - 1)]
    NotMonotone {
        /// Index of the offending knot.
        index: usize,
        /// Its value.
        value: f64,
        /// The knot before it.
        previous: f64,
    },
    /// The first or last p+1 knots are not 0 resp. 1.
    #[error("knot vector is not clamped to [0, 1]: the first and last {order} knots must be 0 and 1 (knot {index} = {value})")]
    NotClamped {
        /// Degree + 1.
        order: usize,
        /// Index of the offending knot.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An interior knot repeats more than `p` times (the basis would be discontinuous).
    #[error(
        "interior knot {value} at index {index} has multiplicity {multiplicity} > degree {degree}"
    )]
    Multiplicity {
        /// Index of the first copy.
        index: usize,
        /// Knot value.
        value: f64,
        /// Its multiplicity.
        multiplicity: usize,
        /// Degree.
        degree: usize,
    },
}

/// A clamped knot vector on [0, 1] with its degree.
///
/// # Examples
/// ```
/// use myolattice::spline::KnotVector;
/// let kv = KnotVector::uniform(6, 3);
/// assert_eq!(kv.knots(), &[0.0, 0.0, 0.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 1.0, 1.0, 1.0]);
/// assert_eq!(kv.control_count(), 6);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "KnotVectorRepr", into = "KnotVectorRepr")]
pub struct KnotVector {
    knots: Vec<f64>,
    degree: usize,
}

#[derive(Serialize, Deserialize)]
struct KnotVectorRepr {
    degree: usize,
    knots: Vec<f64>,
}

impl TryFrom<KnotVectorRepr> for KnotVector {
    type Error = KnotError;
    fn try_from(r: KnotVectorRepr) -> Result<Self, KnotError> {
        KnotVector::try_new(r.knots, r.degree)
    }
}

impl From<KnotVector> for KnotVectorRepr {
    fn from(k: KnotVector) -> Self {
        KnotVectorRepr {
            degree: k.degree,
            knots: k.knots,
        }
    }
}

/// Basis function values and derivatives at one parameter.
///
/// `values[d][r]` is the `d`-th derivative of basis function `span - p + r`.
///
/// # Examples
/// ```
/// use myolattice::spline::KnotVector;
/// let k = KnotVector::uniform(4, 3); // one cubic Bézier span: Bernstein polynomials
/// let b = k.basis_ders(0.5, 1);
/// let sum: f64 = b.values[0][..4].iter().sum();
/// assert!((sum - 1.0).abs() < 1e-15); // partition of unity
/// assert!((b.values[0][0] - 0.125).abs() < 1e-15); // (1 − u)³
/// assert!((b.values[1][0] + 0.75).abs() < 1e-15); // −3(1 − u)²
/// ```
#[derive(Debug, Clone, Copy)]
pub struct BasisDers {
    /// Knot span index (A2.1): the non-zero functions are `span - p ..= span`.
    pub span: usize,
    /// Values (`[0]`), first (`[1]`) and second (`[2]`) derivatives.
    pub values: [[f64; MAX_ORDER]; 3],
}

impl BasisDers {
    /// Index of the first non-zero basis function.
    #[inline]
    pub fn first(&self, degree: usize) -> usize {
        self.span - degree
    }
}

impl KnotVector {
    /// A uniform clamped knot vector for `control_count` control points.
    ///
    /// # Panics
    /// If the degree or count is invalid; see [`KnotVector::try_uniform`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(5, 2);
    /// assert_eq!(kv.knots(), &[0.0, 0.0, 0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 1.0, 1.0]);
    /// assert_eq!((kv.control_count(), kv.span_count()), (5, 3));
    /// ```
    pub fn uniform(control_count: usize, degree: usize) -> Self {
        Self::try_uniform(control_count, degree).expect("invalid uniform knot vector")
    }

    /// A uniform clamped knot vector for `control_count` control points.
    ///
    /// # Failures
    /// [`KnotError::BadDegree`] or [`KnotError::TooFewControlPoints`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{KnotError, KnotVector};
    /// assert_eq!(
    ///     KnotVector::try_uniform(3, 3),
    ///     Err(KnotError::TooFewControlPoints { degree: 3, count: 3 })
    /// );
    /// assert_eq!(KnotVector::try_uniform(4, 0), Err(KnotError::BadDegree(0)));
    /// ```
    pub fn try_uniform(control_count: usize, degree: usize) -> Result<Self, KnotError> {
        if degree == 0 || degree > MAX_DEGREE {
            return Err(KnotError::BadDegree(degree));
        }
        if control_count < degree + 1 {
            return Err(KnotError::TooFewControlPoints {
                degree,
                count: control_count,
            });
        }
        let spans = control_count - degree;
        let mut knots = Vec::with_capacity(control_count + degree + 1);
        knots.extend(std::iter::repeat_n(0.0, degree + 1));
        for s in 1..spans {
            knots.push(s as f64 / spans as f64);
        }
        knots.extend(std::iter::repeat_n(1.0, degree + 1));
        Ok(Self { knots, degree })
    }

    /// A clamped knot vector from explicit knots (possibly non-uniform).
    ///
    /// # Failures
    /// Any [`KnotError`]: bad degree, too few knots, NaN, decreasing knots, not clamped to
    /// [0, 1], or an interior multiplicity above the degree.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// // non-uniform, with a double interior knot (C0 at 0.5 for degree 2)
    /// let kv = KnotVector::try_new(vec![0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0], 2).unwrap();
    /// assert_eq!(kv.control_count(), 5);
    /// assert_eq!(kv.distinct_breakpoints(), vec![0.0, 0.5, 1.0]);
    /// assert!(KnotVector::try_new(vec![0.0, 0.0, 0.5, 1.0, 0.9], 1).is_err());
    /// ```
    pub fn try_new(knots: Vec<f64>, degree: usize) -> Result<Self, KnotError> {
        if degree == 0 || degree > MAX_DEGREE {
            return Err(KnotError::BadDegree(degree));
        }
        let order = degree + 1;
        if knots.len() < 2 * order {
            return Err(KnotError::TooFewControlPoints {
                degree,
                count: knots.len().saturating_sub(order),
            });
        }
        for (index, &value) in knots.iter().enumerate() {
            if !value.is_finite() {
                return Err(KnotError::NotFinite { index, value });
            }
            if index > 0 && value < knots[index - 1] {
                return Err(KnotError::NotMonotone {
                    index,
                    value,
                    previous: knots[index - 1],
                });
            }
        }
        let m = knots.len();
        for index in (0..order).chain(m - order..m) {
            let want = if index < order { 0.0 } else { 1.0 };
            if knots[index] != want {
                return Err(KnotError::NotClamped {
                    order,
                    index,
                    value: knots[index],
                });
            }
        }
        let mut index = order;
        while index < m - order {
            let value = knots[index];
            let mut multiplicity = 1;
            while index + multiplicity < m - order && knots[index + multiplicity] == value {
                multiplicity += 1;
            }
            if value == 0.0 || value == 1.0 || multiplicity > degree {
                return Err(KnotError::Multiplicity {
                    index,
                    value,
                    multiplicity: if value == 0.0 || value == 1.0 {
                        multiplicity + order
                    } else {
                        multiplicity
                    },
                    degree,
                });
            }
            index += multiplicity;
        }
        Ok(Self { knots, degree })
    }

    /// Checks that this knot vector fits `control_count` control points.
    ///
    /// # Failures
    /// [`KnotError::WrongCount`] when `knots.len() != control_count + degree + 1`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{KnotError, KnotVector};
    /// let kv = KnotVector::uniform(6, 3); // 10 knots
    /// assert!(kv.check_count(6).is_ok());
    /// assert!(matches!(kv.check_count(7), Err(KnotError::WrongCount { expected: 11, got: 10 })));
    /// ```
    pub fn check_count(&self, control_count: usize) -> Result<(), KnotError> {
        let expected = control_count + self.degree + 1;
        if self.knots.len() != expected {
            return Err(KnotError::WrongCount {
                expected,
                got: self.knots.len(),
            });
        }
        Ok(())
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The degree p.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Number of control points (basis functions) n.
    pub fn control_count(&self) -> usize {
        self.knots.len() - self.degree - 1
    }

    /// Number of non-empty knot spans.
    pub fn span_count(&self) -> usize {
        self.distinct_breakpoints().len() - 1
    }

    /// The distinct knot values 0 = t_0 < … < 1.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(6, 3); // knots 0 0 0 0 1/3 2/3 1 1 1 1
    /// let b = kv.distinct_breakpoints();
    /// assert_eq!(b.len(), kv.span_count() + 1);
    /// assert_eq!((b[0], b[3]), (0.0, 1.0));
    /// // n − p spans for a clamped uniform vector
    /// assert_eq!(kv.span_count(), kv.control_count() - kv.degree());
    /// ```
    pub fn distinct_breakpoints(&self) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::new();
        for &k in &self.knots {
            if out.last() != Some(&k) {
                out.push(k);
            }
        }
        out
    }

    /// Knot span index of `u` (A2.1): the `i` with `t_i <= u < t_{i+1}`, `p <= i < n`.
    /// Parameters outside [0, 1] are clamped.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(6, 3); // knots 0 0 0 0 1/3 2/3 1 1 1 1
    /// assert_eq!(kv.find_span(0.0), 3);
    /// assert_eq!(kv.find_span(0.5), 4);
    /// assert_eq!(kv.find_span(1.0), 5); // the last span includes u = 1
    /// ```
    #[inline]
    pub fn find_span(&self, u: f64) -> usize {
        let n = self.control_count();
        let p = self.degree;
        let k = &self.knots;
        if u >= k[n] {
            return n - 1;
        }
        if u <= k[p] {
            return p;
        }
        let (mut low, mut high) = (p, n);
        let mut mid = (low + high) / 2;
        while u < k[mid] || u >= k[mid + 1] {
            if u < k[mid] {
                high = mid;
            } else {
                low = mid;
            }
            mid = (low + high) / 2;
        }
        mid
    }

    /// Basis function values and up to `n_ders <= 2` derivatives at `u` (A2.2/A2.3).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(5, 2);
    /// let b = kv.basis_ders(0.3, 1);
    /// let p = kv.degree();
    /// let sum: f64 = b.values[0][..=p].iter().sum();
    /// assert!((sum - 1.0).abs() < 1e-14);
    /// ```
    #[inline]
    pub fn basis_ders(&self, u: f64, n_ders: usize) -> BasisDers {
        let span = self.find_span(u);
        self.basis_ders_in_span(span, u.clamp(0.0, 1.0), n_ders)
    }

    /// As [`KnotVector::basis_ders`] with a known span.
    pub fn basis_ders_in_span(&self, span: usize, u: f64, n_ders: usize) -> BasisDers {
        let p = self.degree;
        let k = &self.knots;
        let n_ders = n_ders.min(2).min(p); // derivatives above the degree vanish
        let mut ndu = [[0.0f64; MAX_ORDER]; MAX_ORDER];
        let mut left = [0.0f64; MAX_ORDER];
        let mut right = [0.0f64; MAX_ORDER];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = u - k[span + 1 - j];
            right[j] = k[span + j] - u;
            let mut saved = 0.0;
            for r in 0..j {
                // lower triangle: knot differences; upper: basis values
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut out = BasisDers {
            span,
            values: [[0.0; MAX_ORDER]; 3],
        };
        for (value, row) in out.values[0].iter_mut().zip(&ndu).take(p + 1) {
            *value = row[p];
        }
        if n_ders == 0 {
            return out;
        }
        let mut a = [[0.0f64; MAX_ORDER]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for kd in 1..=n_ders {
                let mut d = 0.0;
                let rk = r as isize - kd as isize;
                let pk = p - kd;
                if r >= kd {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as isize - 1) <= pk as isize {
                    kd - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][kd] = -a[s1][kd - 1] / ndu[pk + 1][r];
                    d += a[s2][kd] * ndu[r][pk];
                }
                out.values[kd][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut factor = p as f64;
        for kd in 1..=n_ders {
            for j in 0..=p {
                out.values[kd][j] *= factor;
            }
            factor *= (p - kd) as f64;
        }
        out
    }

    /// Value of the single basis function `i` and its first derivative at `u`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(3, 2); // Bernstein: N_1(u) = 2u(1-u)
    /// let (n, dn) = kv.basis_function(1, 0.25);
    /// assert!((n - 0.375).abs() < 1e-15 && (dn - 1.0).abs() < 1e-15);
    /// // partition of unity
    /// let s: f64 = (0..3).map(|i| kv.basis_function(i, 0.7).0).sum();
    /// assert!((s - 1.0).abs() < 1e-15);
    /// ```
    pub fn basis_function(&self, i: usize, u: f64) -> (f64, f64) {
        let b = self.basis_ders(u, 1);
        let first = b.first(self.degree);
        if i < first || i > b.span {
            return (0.0, 0.0);
        }
        (b.values[0][i - first], b.values[1][i - first])
    }

    /// The parameter at which each basis function peaks (the u_max of the paper's Eq. 2).
    ///
    /// Computed numerically (B-spline basis functions are unimodal): the peak is bracketed
    /// by sampling the support, then the sign change of the derivative is bisected to
    /// machine precision. For clamped ends the first and last functions peak at 0 and 1.
    /// In general these are *not* the Greville abscissae.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(4, 3); // Bézier: N_1 = 3u(1-u)^2 peaks at 1/3
    /// let peaks = kv.basis_maxima();
    /// assert!((peaks[1] - 1.0 / 3.0).abs() < 1e-12);
    /// ```
    pub fn basis_maxima(&self) -> Vec<f64> {
        let n = self.control_count();
        let p = self.degree;
        let k = &self.knots;
        (0..n)
            .map(|i| {
                if i == 0 {
                    return 0.0;
                }
                if i == n - 1 {
                    return 1.0;
                }
                let (a, b) = (k[i], k[i + p + 1]);
                // bracket the peak on a fine grid of the support
                let samples = 64 * (p + 1);
                let mut best = (a, -1.0);
                for s in 0..=samples {
                    let u = a + (b - a) * s as f64 / samples as f64;
                    let (v, _) = self.basis_function(i, u);
                    if v > best.1 {
                        best = (u, v);
                    }
                }
                let h = (b - a) / samples as f64;
                let (mut lo, mut hi) = ((best.0 - h).max(a), (best.0 + h).min(b));
                // bisection on the sign of N_i'
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    let (_, d) = self.basis_function(i, mid);
                    if d > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi)
            })
            .collect()
    }

    /// Greville abscissae (knot averages); for comparison with [`KnotVector::basis_maxima`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::KnotVector;
    /// let kv = KnotVector::uniform(4, 2); // knots 0 0 0 0.5 1 1 1
    /// assert_eq!(kv.greville(), vec![0.0, 0.25, 0.75, 1.0]);
    /// ```
    pub fn greville(&self) -> Vec<f64> {
        let p = self.degree;
        (0..self.control_count())
            .map(|i| self.knots[i + 1..=i + p].iter().sum::<f64>() / p as f64)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn nonuniform() -> KnotVector {
        KnotVector::try_new(vec![0., 0., 0., 0., 0.1, 0.35, 0.4, 0.8, 1., 1., 1., 1.], 3).unwrap()
    }

    #[test]
    fn uniform_layout() {
        let kv = KnotVector::uniform(5, 2);
        assert_eq!(kv.knots(), &[0., 0., 0., 1. / 3., 2. / 3., 1., 1., 1.]);
        assert_eq!(kv.span_count(), 3);
    }

    #[test]
    fn rejects_bad_vectors() {
        assert!(matches!(
            KnotVector::try_new(vec![0., 0., 0.5, 0.4, 1., 1.], 1),
            Err(KnotError::NotMonotone { index: 3, .. })
        ));
        assert!(matches!(
            KnotVector::try_new(vec![0., 0., f64::NAN, 1., 1.], 1),
            Err(KnotError::NotFinite { index: 2, .. })
        ));
        assert!(matches!(
            KnotVector::try_new(vec![0., 0.1, 0.5, 1., 1.], 1),
            Err(KnotError::NotClamped { index: 1, .. })
        ));
        assert!(matches!(
            KnotVector::try_new(vec![0., 0., 0.5, 0.5, 1., 1.], 1),
            Err(KnotError::Multiplicity { .. })
        ));
        assert!(matches!(
            KnotVector::try_uniform(3, 3),
            Err(KnotError::TooFewControlPoints { .. })
        ));
        assert!(matches!(
            KnotVector::try_uniform(3, 0),
            Err(KnotError::BadDegree(0))
        ));
    }

    /// Cox–de Boor recursion, an independent definition of the basis.
    fn cox_de_boor(k: &[f64], i: usize, p: usize, u: f64) -> f64 {
        if p == 0 {
            let last = k[k.len() - 1];
            return if (k[i] <= u && u < k[i + 1]) || (u == last && k[i] < u && k[i + 1] == last) {
                1.0
            } else {
                0.0
            };
        }
        let mut v = 0.0;
        if k[i + p] > k[i] {
            v += (u - k[i]) / (k[i + p] - k[i]) * cox_de_boor(k, i, p - 1, u);
        }
        if k[i + p + 1] > k[i + 1] {
            v += (k[i + p + 1] - u) / (k[i + p + 1] - k[i + 1]) * cox_de_boor(k, i + 1, p - 1, u);
        }
        v
    }

    #[test]
    fn matches_cox_de_boor_and_finite_differences() {
        for kv in [
            nonuniform(),
            KnotVector::uniform(7, 2),
            KnotVector::uniform(4, 1),
            KnotVector::uniform(9, 5),
        ] {
            let p = kv.degree();
            for s in 0..=50 {
                let u = s as f64 / 50.0 * 0.999 + 0.0005;
                let b = kv.basis_ders(u, 2);
                let first = b.first(p);
                for r in 0..=p {
                    let i = first + r;
                    let exact = cox_de_boor(kv.knots(), i, p, u);
                    assert!(
                        (b.values[0][r] - exact).abs() < 1e-12,
                        "N_{i}({u}) {} vs {exact}",
                        b.values[0][r]
                    );
                    let h = 1e-6;
                    let fd = (cox_de_boor(kv.knots(), i, p, u + h)
                        - cox_de_boor(kv.knots(), i, p, u - h))
                        / (2.0 * h);
                    // skip points next to a knot where the derivative is discontinuous (p = 1)
                    if kv.knots().iter().all(|&t| (t - u).abs() > 2.0 * h) {
                        assert!(
                            (b.values[1][r] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                            "N'_{i}({u})"
                        );
                        if p >= 2 {
                            let b_plus = kv.basis_ders_in_span(b.span, u + h, 1);
                            let b_minus = kv.basis_ders_in_span(b.span, u - h, 1);
                            let fd2 = (b_plus.values[1][r] - b_minus.values[1][r]) / (2.0 * h);
                            assert!(
                                (b.values[2][r] - fd2).abs() < 1e-4 * (1.0 + fd2.abs()),
                                "N''_{i}({u})"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn maxima_are_peaks_not_greville() {
        let kv = nonuniform();
        let peaks = kv.basis_maxima();
        let grev = kv.greville();
        let mut differs = false;
        for (i, &u) in peaks.iter().enumerate() {
            let (v, _) = kv.basis_function(i, u);
            for d in [-1e-4, 1e-4] {
                let (w, _) = kv.basis_function(i, (u + d).clamp(0.0, 1.0));
                assert!(w <= v + 1e-15, "N_{i} not maximal at {u}");
            }
            differs |= (u - grev[i]).abs() > 1e-3;
        }
        assert!(
            differs,
            "peaks equal Greville abscissae for a non-uniform cubic"
        );
        // quadratic on uniform knots: N_1 of [0,0,0,1/3,...] peaks where N_1' = 0
        let q = KnotVector::uniform(5, 2).basis_maxima();
        assert!(q.windows(2).all(|w| w[0] < w[1]));
    }

    proptest! {
        #[test]
        fn partition_of_unity(u in 0.0f64..=1.0, n in 2usize..12, p in 1usize..6) {
            prop_assume!(n > p);
            let kv = KnotVector::uniform(n, p);
            let b = kv.basis_ders(u, 2);
            let s0: f64 = b.values[0][..=p].iter().sum();
            let s1: f64 = b.values[1][..=p].iter().sum();
            let s2: f64 = b.values[2][..=p].iter().sum();
            prop_assert!((s0 - 1.0).abs() < 1e-13);
            prop_assert!(s1.abs() < 1e-9 * n as f64);
            prop_assert!(s2.abs() < 1e-7 * (n * n) as f64);
            prop_assert!(b.values[0][..=p].iter().all(|&v| v >= -1e-15));
        }
    }
}
