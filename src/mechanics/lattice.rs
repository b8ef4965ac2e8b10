//! The sampling lattice the mechanics lives on: its spatial points x = B q (one per control
//! point, at the collocation grid's basis maxima), the 1-D collocation inverses that turn them
//! back into control points, and the lumped masses of their parameter cells.
//!
//! Points are indexed i + n_u (j + n_v k) with i along u (the fibres), j along v, k along w.

use super::muscle::MechanicsError;
use crate::spline::{gauss_legendre, BSplineSolid, Collocation};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// The lattice's size, sampling parameters and collocation operators.
#[derive(Debug, Clone)]
pub(crate) struct Lattice {
    /// Points along u, v, w.
    pub(crate) size: [usize; 3],
    /// Sampling parameters per axis.
    pub(crate) params: [Vec<f64>; 3],
    /// B⁻¹ per axis, row-major.
    pub(crate) inv: [Vec<f64>; 3],
    /// B⁻ᵀ per axis, row-major.
    pub(crate) inv_t: [Vec<f64>; 3],
    /// The spatial points x = B q at rest.
    pub(crate) rest_x: Vec<V3>,
}

impl Lattice {
    /// The lattice of `solid`.
    pub(crate) fn new(solid: &BSplineSolid) -> Result<Self, MechanicsError> {
        let size = solid.size();
        let coll = Collocation::new(solid.knots())?;
        let params = coll.params().clone();
        let inv = [0, 1, 2].map(|a| dense(&coll.inverses()[a]));
        let inv_t = [0, 1, 2].map(|a| transpose(&inv[a], size[a]));
        let mut rest_x = solid.points().to_vec();
        coll.apply_in_place(&mut rest_x);
        Ok(Self {
            size,
            params,
            inv,
            inv_t,
            rest_x,
        })
    }

    /// Number of points.
    pub(crate) fn len(&self) -> usize {
        self.size.iter().product()
    }

    /// Flat index of point (i, j, k).
    #[inline]
    pub(crate) fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        flat_index(self.size, i, j, k)
    }

    /// q = B⁻¹ x (three 1-D passes through the scratch buffers `s1`, `s2`).
    pub(crate) fn to_control_points(&self, x: &[V3], s1: &mut [V3], s2: &mut [V3], q: &mut [V3]) {
        apply_axis(self.size, 0, &self.inv[0], x, s1);
        apply_axis(self.size, 1, &self.inv[1], s1, s2);
        apply_axis(self.size, 2, &self.inv[2], s2, q);
    }

    /// ∇_x = B⁻ᵀ ∇_q (three 1-D passes through the scratch buffers `s1`, `s2`).
    pub(crate) fn to_spatial_gradient(
        &self,
        grad_q: &[V3],
        s1: &mut [V3],
        s2: &mut [V3],
        grad_x: &mut [V3],
    ) {
        apply_axis(self.size, 2, &self.inv_t[2], grad_q, s1);
        apply_axis(self.size, 1, &self.inv_t[1], s1, s2);
        apply_axis(self.size, 0, &self.inv_t[0], s2, grad_x);
    }

    /// Rest volume of each point's parameter cell (the box between midpoints of neighbouring
    /// sampling parameters), Gauss–Legendre integrated and rescaled so they add up to
    /// `rest_volume` exactly: the lumped-mass volumes.
    pub(crate) fn cell_volumes(
        &self,
        solid: &BSplineSolid,
        rest_volume: f64,
    ) -> Result<Vec<f64>, MechanicsError> {
        let [nu, nv, nw] = self.size;
        let params = &self.params;
        let cells: [Vec<(f64, f64)>; 3] = [0, 1, 2].map(|a| {
            let p = &params[a];
            (0..p.len())
                .map(|i| {
                    let lo = if i == 0 { 0.0 } else { 0.5 * (p[i - 1] + p[i]) };
                    let hi = if i + 1 == p.len() {
                        1.0
                    } else {
                        0.5 * (p[i] + p[i + 1])
                    };
                    (lo, hi)
                })
                .collect()
        });
        let (gx, gw) = gauss_legendre(4);
        let mut cell_volume = vec![0.0; self.len()];
        for k in 0..nw {
            for j in 0..nv {
                for i in 0..nu {
                    let (cu, cv, cw) = (cells[0][i], cells[1][j], cells[2][k]);
                    let mut s = 0.0;
                    for (a, wa) in gx.iter().zip(&gw) {
                        let u = 0.5 * (cu.0 + cu.1) + 0.5 * (cu.1 - cu.0) * a;
                        for (b, wb) in gx.iter().zip(&gw) {
                            let v = 0.5 * (cv.0 + cv.1) + 0.5 * (cv.1 - cv.0) * b;
                            for (c, wc) in gx.iter().zip(&gw) {
                                let w = 0.5 * (cw.0 + cw.1) + 0.5 * (cw.1 - cw.0) * c;
                                s += wa * wb * wc * solid.eval_jacobian(u, v, w).1.determinant();
                            }
                        }
                    }
                    cell_volume[self.idx(i, j, k)] =
                        s * 0.125 * (cu.1 - cu.0) * (cv.1 - cv.0) * (cw.1 - cw.0);
                }
            }
        }
        let total: f64 = cell_volume.iter().sum();
        if let Some(n) = cell_volume.iter().position(|&c| c.is_nan() || c <= 0.0) {
            return Err(MechanicsError::CellVolume {
                cell: [n % nu, (n / nu) % nv, n / (nu * nv)],
                volume: cell_volume[n],
            });
        }
        for c in &mut cell_volume {
            *c *= rest_volume / total;
        }
        Ok(cell_volume)
    }
}

/// Flat index i + n_u (j + n_v k) of point (i, j, k) of a lattice of `size`: the one place
/// the point order is defined.
#[inline]
pub(crate) fn flat_index(size: [usize; 3], i: usize, j: usize, k: usize) -> usize {
    let [nu, nv, _] = size;
    i + nu * (j + nv * k)
}

/// Row-major dense n×n matrix from faer.
fn dense(m: &faer::Mat<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut out = vec![0.0; n * m.ncols()];
    for r in 0..n {
        for c in 0..m.ncols() {
            out[r * m.ncols() + c] = m[(r, c)];
        }
    }
    out
}

fn transpose(m: &[f64], n: usize) -> Vec<f64> {
    let mut t = vec![0.0; n * n];
    for r in 0..n {
        for c in 0..n {
            t[c * n + r] = m[r * n + c];
        }
    }
    t
}

/// dst = M applied along `axis` of the lattice-shaped `src` (M row-major n_axis × n_axis).
fn apply_axis(size: [usize; 3], axis: usize, m: &[f64], src: &[V3], dst: &mut [V3]) {
    let [nu, nv, nw] = size;
    match axis {
        0 => {
            for line in 0..nv * nw {
                let b = line * nu;
                for r in 0..nu {
                    let row = &m[r * nu..(r + 1) * nu];
                    let mut s = V3::zeros();
                    for (c, &w) in row.iter().enumerate() {
                        s += src[b + c] * w;
                    }
                    dst[b + r] = s;
                }
            }
        }
        1 => {
            for k in 0..nw {
                for r in 0..nv {
                    let row = &m[r * nv..(r + 1) * nv];
                    let d = nu * (r + nv * k);
                    for i in 0..nu {
                        dst[d + i] = V3::zeros();
                    }
                    for (c, &w) in row.iter().enumerate() {
                        if w == 0.0 {
                            continue;
                        }
                        let s = nu * (c + nv * k);
                        for i in 0..nu {
                            dst[d + i] += src[s + i] * w;
                        }
                    }
                }
            }
        }
        _ => {
            let plane = nu * nv;
            for r in 0..nw {
                let row = &m[r * nw..(r + 1) * nw];
                let d = plane * r;
                for t in 0..plane {
                    dst[d + t] = V3::zeros();
                }
                for (c, &w) in row.iter().enumerate() {
                    if w == 0.0 {
                        continue;
                    }
                    let s = plane * c;
                    for t in 0..plane {
                        dst[d + t] += src[s + t] * w;
                    }
                }
            }
        }
    }
}
