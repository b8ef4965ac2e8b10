//! Exact volume V(q) of a B-spline solid and its gradient ∇_q V.
//!
//! Two exact formulations, cross-checked in the tests:
//!
//! * **Jacobian integral** V = ∫ det J du dv dw. With degree p in a direction det J
//!   has degree 3p − 1 there, so Gauss–Legendre with ⌈3p/2⌉ points per knot span is
//!   exact (5 for cubic).
//! * **Boundary integral** (divergence theorem with the field (x, 0, 0)):
//!   V = ∮ x n_x dS = Σ_faces ± ∫∫ x (y_s z_t − y_t z_s) ds dt. On a clamped solid each
//!   face is the bivariate B-spline of its boundary control points, the integrand again
//!   has degree 3p − 1, and only boundary control points appear: ∇V is exactly zero on
//!   interior points. This is the fast path used by the mechanics.

use super::knots::{KnotVector, MAX_DEGREE};
use super::quadrature::gauss_legendre;
use super::solid::BSplineSolid;
use nalgebra::Vector3;

const MAX_ORDER: usize = MAX_DEGREE + 1;

/// One quadrature node of a 1-D table: weight, first basis index and the
/// non-zero basis values and derivatives there.
#[derive(Debug, Clone, Copy)]
struct QuadNode {
    weight: f64,
    first: usize,
    n: [f64; MAX_ORDER],
    dn: [f64; MAX_ORDER],
}

fn axis_table(kv: &KnotVector) -> Vec<QuadNode> {
    let p = kv.degree();
    let points = (3 * p).div_ceil(2).max(1);
    let (x, w) = gauss_legendre(points);
    let br = kv.distinct_breakpoints();
    let mut out = Vec::with_capacity((br.len() - 1) * points);
    for s in 0..br.len() - 1 {
        let (a, b) = (br[s], br[s + 1]);
        let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
        for (xi, wi) in x.iter().zip(&w) {
            let u = m + r * xi;
            let bd = kv.basis_ders(u, 1);
            let mut node = QuadNode {
                weight: wi * r,
                first: bd.first(p),
                n: [0.0; MAX_ORDER],
                dn: [0.0; MAX_ORDER],
            };
            node.n[..=p].copy_from_slice(&bd.values[0][..=p]);
            node.dn[..=p].copy_from_slice(&bd.values[1][..=p]);
            out.push(node);
        }
    }
    out
}

/// A face of the parameter cube, as integration data: the flat indices of its
/// control grid (s fastest), its two axes and the orientation sign.
#[derive(Debug, Clone)]
struct FaceGrid {
    indices: Vec<usize>,
    ns: usize,
    s_axis: usize,
    t_axis: usize,
    sign: f64,
    /// Constant contribution when the face is frozen (its points never move).
    frozen: Option<f64>,
}

/// Precomputed quadrature tables for the volume of every solid with a given
/// layout (knots and lattice size). Build once, evaluate many times with no allocation.
///
/// # Examples
/// ```
/// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
/// use nalgebra::Vector3;
/// let b = BSplineSolid::from_box([6, 6, 10], [3, 3, 3], Vector3::zeros(), Vector3::new(0.03, 0.04, 0.2));
/// let vi = VolumeIntegrator::new(&b);
/// let mut grad = vec![Vector3::zeros(); b.points().len()];
/// let v = vi.volume_gradient(b.points(), &mut grad);
/// assert!((v - 0.03 * 0.04 * 0.2).abs() < 1e-15);
/// assert_eq!(grad[b.index(2, 2, 5)], Vector3::zeros()); // interior point
/// ```
#[derive(Debug, Clone)]
pub struct VolumeIntegrator {
    size: [usize; 3],
    degrees: [usize; 3],
    tables: [Vec<QuadNode>; 3],
    per_span: [usize; 3],
    faces: Vec<FaceGrid>,
}

impl VolumeIntegrator {
    /// Tables for the layout (knots, size) of `solid`; its control points are not used.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::repeat(1.0));
    /// let vi = VolumeIntegrator::new(&b);
    /// // the same tables serve any control points of that layout
    /// let doubled: Vec<_> = b.points().iter().map(|p| p * 2.0).collect();
    /// assert!((vi.volume(&doubled) - 8.0).abs() < 1e-12);
    /// ```
    pub fn new(solid: &BSplineSolid) -> Self {
        let size = solid.size();
        let tables = [0, 1, 2].map(|a| axis_table(&solid.knots()[a]));
        let idx = |l: [usize; 3]| l[0] + size[0] * (l[1] + size[1] * l[2]);
        let mut faces = Vec::with_capacity(6);
        // For the face normal to axis a, (s, t) = the next two axes cyclically, so
        // x_s × x_t points along +a for a right-handed solid.
        for a in 0..3 {
            let (s_axis, t_axis) = ((a + 1) % 3, (a + 2) % 3);
            for (side, sign) in [(0usize, -1.0), (size[a] - 1, 1.0)] {
                let mut indices = Vec::with_capacity(size[s_axis] * size[t_axis]);
                for t in 0..size[t_axis] {
                    for s in 0..size[s_axis] {
                        let mut l = [0; 3];
                        l[a] = side;
                        l[s_axis] = s;
                        l[t_axis] = t;
                        indices.push(idx(l));
                    }
                }
                faces.push(FaceGrid {
                    indices,
                    ns: size[s_axis],
                    s_axis,
                    t_axis,
                    sign,
                    frozen: None,
                });
            }
        }
        let per_span = [0, 1, 2].map(|a| (3 * solid.degrees()[a]).div_ceil(2).max(1));
        Self {
            size,
            degrees: solid.degrees(),
            tables,
            per_span,
            faces,
        }
    }

    /// Freezes the face normal to `axis` at `side` (0 or 1): its control points are taken to
    /// stay at their values in `points`, so its share of the boundary integral is computed
    /// once and skipped afterwards (the mechanics freezes the fixed origin face).
    ///
    /// Afterwards [`VolumeIntegrator::volume`] is exact only while those points stay put, and
    /// gradient entries of points on the frozen face lack its share (they are fixed anyway).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([3, 3, 4], [2, 2, 3], Vector3::zeros(), Vector3::new(1.0, 2.0, 3.0));
    /// let mut vi = VolumeIntegrator::new(&b);
    /// vi.freeze_face(0, 0, b.points()); // the u = 0 face stays where it is
    /// let mut moved = b.points().to_vec();
    /// let tip = b.index(2, 1, 2);
    /// moved[tip].x += 0.1; // a point of the u = 1 face moves
    /// let exact = VolumeIntegrator::new(&b);
    /// assert!((vi.volume(&moved) - exact.volume(&moved)).abs() < 1e-14);
    /// ```
    pub fn freeze_face(&mut self, axis: usize, side: usize, points: &[Vector3<f64>]) {
        let f = 2 * axis + side.min(1);
        self.faces[f].frozen = None;
        let value = self.face_integral(f, points, None);
        self.faces[f].frozen = Some(value);
    }

    /// Number of quadrature nodes of the boundary integral (a cost measure).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
    /// use nalgebra::Vector3;
    /// let small = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::repeat(1.0));
    /// let large = BSplineSolid::from_box([6, 6, 10], [3, 3, 3], Vector3::zeros(), Vector3::repeat(1.0));
    /// assert!(VolumeIntegrator::new(&large).boundary_nodes() > VolumeIntegrator::new(&small).boundary_nodes());
    /// ```
    pub fn boundary_nodes(&self) -> usize {
        self.faces
            .iter()
            .map(|f| self.tables[f.s_axis].len() * self.tables[f.t_axis].len())
            .sum()
    }

    /// V = ∫ det J, exact (reference formulation).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
    /// use nalgebra::Vector3;
    /// let mut b = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::repeat(1.0));
    /// let c = b.index(1, 2, 3);
    /// b.points_mut()[c] += Vector3::new(0.1, -0.05, 0.2);
    /// let vi = VolumeIntegrator::new(&b);
    /// // the volume integral and the boundary (divergence-theorem) form agree
    /// assert!((vi.volume_by_jacobian(b.points()) - vi.volume(b.points())).abs() < 1e-13);
    /// ```
    pub fn volume_by_jacobian(&self, points: &[Vector3<f64>]) -> f64 {
        self.jacobian_integral(points, None)
    }

    /// V and ∇_q V from ∫ det J into `grad` (overwritten), exact (reference formulation).
    pub fn gradient_by_jacobian(&self, points: &[Vector3<f64>], grad: &mut [Vector3<f64>]) -> f64 {
        self.jacobian_integral(points, Some(grad))
    }

    /// Checks the point count and clears the gradient output.
    fn prepare(&self, points: &[Vector3<f64>], grad: Option<&mut [Vector3<f64>]>) {
        assert_eq!(
            points.len(),
            self.size.iter().product::<usize>(),
            "volume: point count"
        );
        if let Some(g) = grad {
            g.iter_mut().for_each(|v| *v = Vector3::zeros());
        }
    }

    fn jacobian_integral(
        &self,
        points: &[Vector3<f64>],
        mut grad: Option<&mut [Vector3<f64>]>,
    ) -> f64 {
        self.prepare(points, grad.as_deref_mut());
        let [pu, pv, pw] = self.degrees;
        let [nu, nv, _] = self.size;
        let mut vol = 0.0;
        for qw in &self.tables[2] {
            for qv in &self.tables[1] {
                for qu in &self.tables[0] {
                    let mut ju = Vector3::zeros();
                    let mut jv = Vector3::zeros();
                    let mut jw = Vector3::zeros();
                    for c in 0..=pw {
                        for b in 0..=pv {
                            let row = qu.first + nu * ((qv.first + b) + nv * (qw.first + c));
                            let mut s = Vector3::zeros();
                            let mut su = Vector3::zeros();
                            for a in 0..=pu {
                                s += points[row + a] * qu.n[a];
                                su += points[row + a] * qu.dn[a];
                            }
                            ju += su * (qv.n[b] * qw.n[c]);
                            jv += s * (qv.dn[b] * qw.n[c]);
                            jw += s * (qv.n[b] * qw.dn[c]);
                        }
                    }
                    let w = qu.weight * qv.weight * qw.weight;
                    vol += w * ju.dot(&jv.cross(&jw));
                    if let Some(g) = grad.as_deref_mut() {
                        let (cu, cv, cw) =
                            (jv.cross(&jw) * w, jw.cross(&ju) * w, ju.cross(&jv) * w);
                        for c in 0..=pw {
                            for b in 0..=pv {
                                let row = qu.first + nu * ((qv.first + b) + nv * (qw.first + c));
                                for a in 0..=pu {
                                    g[row + a] += cu * (qu.dn[a] * qv.n[b] * qw.n[c])
                                        + cv * (qu.n[a] * qv.dn[b] * qw.n[c])
                                        + cw * (qu.n[a] * qv.n[b] * qw.dn[c]);
                                }
                            }
                        }
                    }
                }
            }
        }
        vol
    }

    /// V from the boundary integral, exact.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([5, 4, 6], [3, 2, 3], Vector3::zeros(), Vector3::new(0.02, 0.03, 0.1));
    /// assert!((VolumeIntegrator::new(&b).volume(b.points()) - 6e-5).abs() < 1e-18);
    /// ```
    pub fn volume(&self, points: &[Vector3<f64>]) -> f64 {
        self.boundary_integral(points, None)
    }

    /// V and ∇_q V from the boundary integral into `grad` (overwritten), exact; no allocation.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::{BSplineSolid, VolumeIntegrator};
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([4, 4, 4], [2, 2, 2], Vector3::zeros(), Vector3::repeat(1.0));
    /// let vi = VolumeIntegrator::new(&b);
    /// let mut grad = vec![Vector3::zeros(); b.points().len()];
    /// let v0 = vi.volume_gradient(b.points(), &mut grad);
    /// // against a central difference
    /// let (i, h) = (b.index(3, 1, 2), 1e-6);
    /// let mut p = b.points().to_vec();
    /// p[i].x += h;
    /// let vp = vi.volume(&p);
    /// p[i].x -= 2.0 * h;
    /// let vm = vi.volume(&p);
    /// assert!(((vp - vm) / (2.0 * h) - grad[i].x).abs() < 1e-8);
    /// assert!((v0 - 1.0).abs() < 1e-12);
    /// ```
    pub fn volume_gradient(&self, points: &[Vector3<f64>], grad: &mut [Vector3<f64>]) -> f64 {
        self.boundary_integral(points, Some(grad))
    }

    fn boundary_integral(
        &self,
        points: &[Vector3<f64>],
        mut grad: Option<&mut [Vector3<f64>]>,
    ) -> f64 {
        self.prepare(points, grad.as_deref_mut());
        let mut vol = 0.0;
        for f in 0..self.faces.len() {
            vol += match self.faces[f].frozen {
                Some(v) => v,
                None => self.face_integral(f, points, grad.as_deref_mut()),
            };
        }
        vol
    }

    /// One face's share of ∮ x n_x dS (and of ∇_q V), by sum factorisation: per pair of
    /// knot spans, contract over the s control points once per s-node, then over t.
    /// This costs O(n (p+1)) per node instead of O((p+1)²).
    fn face_integral(
        &self,
        f: usize,
        points: &[Vector3<f64>],
        mut grad: Option<&mut [Vector3<f64>]>,
    ) -> f64 {
        const MQ: usize = (3 * MAX_DEGREE).div_ceil(2);
        let face = &self.faces[f];
        let (ps, pt) = (self.degrees[face.s_axis], self.degrees[face.t_axis]);
        let (per_s, per_t) = (self.per_span[face.s_axis], self.per_span[face.t_axis]);
        let (ts, tt) = (&self.tables[face.s_axis], &self.tables[face.t_axis]);
        let mut vol = 0.0;
        let mut r0 = [[Vector3::<f64>::zeros(); MAX_ORDER]; MQ];
        let mut r1 = [[Vector3::<f64>::zeros(); MAX_ORDER]; MQ];
        // per-node gradient weights α = w c, β = w x z_t, γ = w x z_s, δ = w x y_s, ε = w x y_t
        let mut wts = [[[0.0f64; 5]; MQ]; MQ];
        for span_t in tt.chunks(per_t) {
            let first_t = span_t[0].first;
            for span_s in ts.chunks(per_s) {
                let first_s = span_s[0].first;
                for (m, qs) in span_s.iter().enumerate() {
                    for b in 0..=pt {
                        let row = &face.indices[(first_t + b) * face.ns + first_s..];
                        let (mut a0, mut a1) = (Vector3::zeros(), Vector3::zeros());
                        for a in 0..=ps {
                            let q = &points[row[a]];
                            a0 += q * qs.n[a];
                            a1 += q * qs.dn[a];
                        }
                        r0[m][b] = a0;
                        r1[m][b] = a1;
                    }
                }
                for (m, qs) in span_s.iter().enumerate() {
                    for (n, qt) in span_t.iter().enumerate() {
                        let (mut x, mut ys, mut yt, mut zs, mut zt) = (0.0, 0.0, 0.0, 0.0, 0.0);
                        for b in 0..=pt {
                            let (nb, dnb) = (qt.n[b], qt.dn[b]);
                            x += nb * r0[m][b].x;
                            ys += nb * r1[m][b].y;
                            zs += nb * r1[m][b].z;
                            yt += dnb * r0[m][b].y;
                            zt += dnb * r0[m][b].z;
                        }
                        let w = face.sign * qs.weight * qt.weight;
                        let c = ys * zt - yt * zs;
                        vol += w * x * c;
                        let wx = w * x;
                        wts[m][n] = [w * c, wx * zt, wx * zs, wx * ys, wx * yt];
                    }
                }
                if let Some(g) = grad.as_deref_mut() {
                    for b in 0..=pt {
                        let row = &face.indices[(first_t + b) * face.ns + first_s..];
                        for (m, qs) in span_s.iter().enumerate() {
                            // contract over the t-nodes
                            let mut pp = [0.0f64; 5];
                            for (n, qt) in span_t.iter().enumerate() {
                                let (nb, dnb) = (qt.n[b], qt.dn[b]);
                                let w5 = &wts[m][n];
                                pp[0] += w5[0] * nb;
                                pp[1] += w5[1] * nb;
                                pp[2] += w5[2] * dnb;
                                pp[3] += w5[3] * dnb;
                                pp[4] += w5[4] * nb;
                            }
                            for a in 0..=ps {
                                let (na, dna) = (qs.n[a], qs.dn[a]);
                                let gq = &mut g[row[a]];
                                gq.x += na * pp[0];
                                gq.y += dna * pp[1] - na * pp[2];
                                gq.z += na * pp[3] - dna * pp[4];
                            }
                        }
                    }
                }
            }
        }
        vol
    }
}

impl BSplineSolid {
    /// The exact volume V(q) = ∫ det J (m³ for control points in metres).
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::new(1.0, 2.0, 3.0));
    /// assert!((b.volume() - 6.0).abs() < 1e-12);
    /// ```
    pub fn volume(&self) -> f64 {
        VolumeIntegrator::new(self).volume(self.points())
    }

    /// The exact gradient ∇_q V, one vector per control point.
    ///
    /// # Examples
    /// ```
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let b = BSplineSolid::from_box([2, 2, 2], [1, 1, 1], Vector3::zeros(), Vector3::repeat(1.0));
    /// let g = b.volume_gradient();
    /// // moving all eight corners by the same vector changes nothing: the gradients sum to zero
    /// let s: Vector3<f64> = g.iter().sum();
    /// assert!(s.norm() < 1e-12);
    /// ```
    pub fn volume_gradient(&self) -> Vec<Vector3<f64>> {
        let mut g = vec![Vector3::zeros(); self.points().len()];
        VolumeIntegrator::new(self).volume_gradient(self.points(), &mut g);
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};
    use proptest::prelude::*;

    fn wavy(seed: f64) -> BSplineSolid {
        let b = BSplineSolid::from_box(
            [5, 4, 7],
            [3, 2, 3],
            Vector3::zeros(),
            Vector3::new(0.04, 0.03, 0.09),
        );
        b.map_points(|p| {
            p + Vector3::new(
                0.004 * (40.0 * p.z + seed).sin(),
                0.003 * (p.x * 70.0 - seed).cos(),
                0.002 * (p.y * 50.0 + 2.0 * seed).sin(),
            )
        })
    }

    #[test]
    fn affine_box_volume() {
        let b = BSplineSolid::from_box(
            [6, 6, 10],
            [3, 3, 3],
            Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(1.5, 2.2, 3.7),
        );
        let m = nalgebra::Matrix3::new(1.0, 0.3, 0.0, 0.0, 1.2, -0.4, 0.1, 0.0, 0.9);
        let sheared = b.map_points(|p| m * p);
        let want = 0.5 * 0.2 * 0.7 * m.determinant();
        let vi = VolumeIntegrator::new(&sheared);
        assert!((vi.volume(sheared.points()) - want).abs() < 1e-14);
        assert!((vi.volume_by_jacobian(sheared.points()) - want).abs() < 1e-14);
    }

    /// Circular cylinder of radius r, height h approximated by a bi-quadratic
    /// cross-section lattice: control points on a square ring scaled to hit the circle.
    #[test]
    fn cylinder_volume_converges() {
        let (r, h) = (0.02, 0.1);
        let mut errs = Vec::new();
        for n in [6usize, 12, 24] {
            // polar lattice: u radial (clamped degree 1: centre to rim), v angular (periodic via
            // repeated ring approximated by a clamped closed curve), w axial
            let kv_r = KnotVector::uniform(2, 1);
            let kv_a = KnotVector::uniform(n, 3);
            let kv_h = KnotVector::uniform(2, 1);
            // interpolate the circle at the basis maxima (Eq. 4 in 1-D) for the angular control points
            let t = kv_a.basis_maxima();
            let coll = super::super::fit::collocation_matrix(&kv_a, &t);
            let rhs: Vec<Vector3<f64>> = t
                .iter()
                .map(|&s| {
                    let a = 2.0 * std::f64::consts::PI * s;
                    Vector3::new(r * a.cos(), r * a.sin(), 0.0)
                })
                .collect();
            let ring = super::super::fit::solve_dense(&coll, &rhs).unwrap();
            let mut pts = Vec::new();
            for k in 0..2 {
                for ring_pt in &ring {
                    for i in 0..2 {
                        let z = h * k as f64;
                        let p = if i == 0 {
                            Vector3::new(0.0, 0.0, z)
                        } else {
                            Vector3::new(ring_pt.x, ring_pt.y, z)
                        };
                        pts.push(p);
                    }
                }
            }
            let solid = BSplineSolid::new([kv_r, kv_a, kv_h], pts);
            let v = solid.volume();
            let exact = std::f64::consts::PI * r * r * h;
            errs.push(((v - exact) / exact).abs());
        }
        // stated tolerance: a 24-point cubic ring is within 5e-5 of the true cylinder
        assert!(errs[2] < 5e-5, "{errs:?}");
        assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
    }

    #[test]
    fn boundary_and_jacobian_formulations_agree() {
        let b = wavy(0.3);
        let vi = VolumeIntegrator::new(&b);
        let mut g1 = vec![Vector3::zeros(); b.points().len()];
        let mut g2 = g1.clone();
        let v1 = vi.volume_gradient(b.points(), &mut g1);
        let v2 = vi.gradient_by_jacobian(b.points(), &mut g2);
        assert!((v1 - v2).abs() < 1e-14 * v1.abs().max(1e-6), "{v1} {v2}");
        for (a, c) in g1.iter().zip(&g2) {
            assert!((a - c).norm() < 1e-13, "{a} {c}");
        }
    }

    #[test]
    fn frozen_face_gives_the_same_volume_and_free_gradient() {
        let b = wavy(0.4);
        let mut vi = VolumeIntegrator::new(&b);
        let full = VolumeIntegrator::new(&b);
        vi.freeze_face(0, 0, b.points());
        // move every point off the u = 0 face
        let mut pts = b.points().to_vec();
        for (n, p) in pts.iter_mut().enumerate() {
            if b.lattice_index(n)[0] != 0 {
                *p += Vector3::new(0.001 * (n as f64).sin(), 0.0005, -0.0007 * (n as f64).cos());
            }
        }
        let mut g1 = vec![Vector3::zeros(); pts.len()];
        let mut g2 = g1.clone();
        let v1 = vi.volume_gradient(&pts, &mut g1);
        let v2 = full.volume_gradient(&pts, &mut g2);
        assert!((v1 - v2).abs() < 1e-15, "{v1} {v2}");
        for (n, (a, c)) in g1.iter().zip(&g2).enumerate() {
            if b.lattice_index(n)[0] != 0 {
                assert!((a - c).norm() < 1e-14);
            }
        }
    }

    #[test]
    fn gradient_vanishes_inside() {
        let b = wavy(1.0);
        let vi = VolumeIntegrator::new(&b);
        let mut g = vec![Vector3::zeros(); b.points().len()];
        vi.gradient_by_jacobian(b.points(), &mut g);
        let [nu, nv, nw] = b.size();
        let scale = g.iter().map(|v| v.norm()).fold(0.0, f64::max);
        for k in 1..nw - 1 {
            for j in 1..nv - 1 {
                for i in 1..nu - 1 {
                    assert!(
                        g[b.index(i, j, k)].norm() < 1e-12 * scale,
                        "interior ({i},{j},{k})"
                    );
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn gradient_matches_finite_differences(seed in -3.0f64..3.0, idx in 0usize..140, comp in 0usize..3) {
            let b = wavy(seed);
            let vi = VolumeIntegrator::new(&b);
            let mut g = vec![Vector3::zeros(); b.points().len()];
            vi.volume_gradient(b.points(), &mut g);
            let h = 1e-6;
            let mut p = b.points().to_vec();
            p[idx][comp] += h;
            let vp = vi.volume_by_jacobian(&p);
            p[idx][comp] -= 2.0 * h;
            let vm = vi.volume_by_jacobian(&p);
            // V is cubic in q, so the central difference is exact up to h² and rounding
            let fd = (vp - vm) / (2.0 * h);
            prop_assert!((g[idx][comp] - fd).abs() < 1e-9, "{} vs {}", g[idx][comp], fd);
        }

        #[test]
        fn volume_invariant_under_rigid_motion(a in -3.0f64..3.0, b2 in -1.5f64..1.5, c in -3.0f64..3.0, t in -1.0f64..1.0) {
            let solid = wavy(0.7);
            let r = Rotation3::from_euler_angles(a, b2, c);
            let moved = solid.map_points(|p| r * p + Vector3::new(t, -2.0 * t, 0.5));
            let (v0, v1) = (solid.volume(), moved.volume());
            prop_assert!((v0 - v1).abs() < 1e-12 * v0.abs().max(1e-9) + 1e-18);
        }
    }
}
