//! The lattice cells: the element that evaluates the matrix's shear ([`super::matrix`]) and
//! the cells' bulk term ([`super::cell_volume`]) of every cell corner in one pass.
//!
//! Both laws need the same corner edges and cofactors, and their edge forces are summed
//! before they reach the points, so one pass per corner is both cheaper and the order of
//! the floating-point sums the results depend on.

use super::{cell_volume, matrix, ForceElement, StepMatrix};
use crate::mechanics::cell_tangent::{VolumeCell, TANGENT_MARGIN};
use crate::mechanics::config::{StepTangent, TissueConfig};
use crate::mechanics::lattice::Lattice;
use crate::mechanics::muscle::MechanicsError;
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// One lattice cell for the local volume and matrix terms: its eight points in corner order
/// c = di + 2 dj + 4 dk, and per corner the rest triple product of its edges (made positive
/// by the corner's parity sign) and S = E₀⁻¹E₀⁻ᵀ of its rest edge matrix E₀.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Cell {
    points: [usize; 8],
    rest_det: [f64; 8],
    /// 1 / rest_det of each corner (a multiply in the hot loop, not a divide); 0 for a corner
    /// left out
    inv_rest_det: [f64; 8],
    /// S = E₀⁻¹ E₀⁻ᵀ of each corner (E₀ = rest edges along +u, +v, +w as columns), so that
    /// tr(FᵀF) = tr(EᵀE S) and ∂/∂E ½|F|² = E S with F = E E₀⁻¹
    shape: [Matrix3<f64>; 8],
}

impl Cell {
    /// Adds this cell's forces −∂E/∂x to `force` and returns its energy
    /// E = Σ_corners det₀/8 · [½ K (J − 1)² + μ/2 (J^(−2/3) tr(FᵀF) − 3)] with `kc` = K/8 and
    /// `mc` = μ/8; J = det F and F = E E₀⁻¹ the corner's deformation gradient from its edges
    /// to its u, v and w neighbours (c^1, c^2, c^4).
    ///
    /// With the cell's twelve edges taken in the +u, +v, +w directions, a corner's signed
    /// triple product is eu·(ev × ew) of the three edges that meet there (the parity sign
    /// cancels the edges' directions), so the edges and their forces are shared by corners.
    #[inline]
    fn add_forces(&self, kc: f64, mc: f64, x: &[V3], force: &mut [V3]) -> f64 {
        let p: [V3; 8] = self.points.map(|i| x[i]);
        // edge n of an axis joins corner lo(n) to lo(n) + axis bit; n enumerates the other bits
        let eu: [V3; 4] = std::array::from_fn(|n| {
            let lo = ((n & 1) << 1) | ((n & 2) << 1);
            p[lo | 1] - p[lo]
        });
        let ev: [V3; 4] = std::array::from_fn(|n| {
            let lo = (n & 1) | ((n & 2) << 1);
            p[lo | 2] - p[lo]
        });
        let ew: [V3; 4] = std::array::from_fn(|n| {
            let lo = n & 3;
            p[lo | 4] - p[lo]
        });
        let (mut fu, mut fv, mut fw) = ([V3::zeros(); 4], [V3::zeros(); 4], [V3::zeros(); 4]);
        let mut energy = 0.0;
        let mut shear_energy = 0.0;
        for c in 0..8 {
            // the corner's edges: u-edge indexed by (dj, dk), v by (di, dk), w by (di, dj)
            let (iu, iv, iw) = (
                ((c >> 1) & 1) | ((c >> 1) & 2),
                (c & 1) | ((c >> 1) & 2),
                c & 3,
            );
            let (a, b, d) = (eu[iu], ev[iv], ew[iw]);
            let g = [b.cross(&d), d.cross(&a), a.cross(&b)];
            let inv = self.inv_rest_det[c];
            let det = a.dot(&g[0]);
            let j = det * inv;
            let strain = j - 1.0;
            let ([mut ga, mut gb, mut gd], e) =
                cell_volume::corner_forces(kc, &g, strain, inv, self.rest_det[c]);
            energy += e;
            if mc > 0.0 && inv > 0.0 && j > 0.0 {
                let ([sa, sb, sd], e) = matrix::corner_forces(
                    mc,
                    [a, b, d],
                    &g,
                    det,
                    j,
                    &self.shape[c],
                    self.rest_det[c],
                );
                ga += sa;
                gb += sb;
                gd += sd;
                shear_energy += e;
            }
            fu[iu] += ga;
            fv[iv] += gb;
            fw[iw] += gd;
        }
        let mut f = [V3::zeros(); 8];
        for n in 0..4 {
            let lo = ((n & 1) << 1) | ((n & 2) << 1);
            f[lo | 1] += fu[n];
            f[lo] -= fu[n];
            let lo = (n & 1) | ((n & 2) << 1);
            f[lo | 2] += fv[n];
            f[lo] -= fv[n];
            let lo = n & 3;
            f[lo | 4] += fw[n];
            f[lo] -= fw[n];
        }
        for (i, fi) in self.points.iter().zip(&f) {
            force[*i] += fi;
        }
        energy * 0.5 * kc + shear_energy * 0.5 * mc
    }
}

/// Every lattice cell's matrix and bulk terms (see [`TissueConfig::bulk_modulus`] and
/// [`TissueConfig::shear_modulus`]); none when both moduli are 0.
#[derive(Debug, Clone)]
pub(crate) struct LatticeCells {
    cells: Vec<Cell>,
    /// K/8 and μ/8
    kc: f64,
    mc: f64,
    /// Per corner, per pair of its four points: the pair and its stiffness bound (bulk on all
    /// six pairs, shear on the three edges from the corner), in the order they are added.
    bounds: Vec<(usize, usize, f64)>,
}

impl LatticeCells {
    /// The cells of `lattice` at its rest points. With `tangent` [`StepTangent::ExactCells`]
    /// the integrator carries the bulk term's exact tangent, and the scalar bound keeps only
    /// [`TANGENT_MARGIN`] of it.
    ///
    /// # Failures
    /// [`MechanicsError::DegenerateCorner`] for a degenerate cell corner.
    pub(crate) fn new(
        lattice: &Lattice,
        tissue: &TissueConfig,
        tangent: StepTangent,
    ) -> Result<Self, MechanicsError> {
        let bulk_bound = match tangent {
            StepTangent::Bound => 1.0,
            StepTangent::ExactCells => TANGENT_MARGIN,
        };
        let mut cells = Vec::new();
        let mut bounds = Vec::new();
        let kc = tissue.bulk_modulus / 8.0;
        let mc = tissue.shear_modulus / 8.0;
        let [nu, nv, nw] = lattice.size;
        let rest_x = &lattice.rest_x;
        if kc > 0.0 || mc > 0.0 {
            for k in 0..nw - 1 {
                for j in 0..nv - 1 {
                    for i in 0..nu - 1 {
                        let points: [usize; 8] = std::array::from_fn(|c| {
                            lattice.idx(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))
                        });
                        let mut rest_det = [0.0; 8];
                        let mut shape = [Matrix3::zeros(); 8];
                        for c in 0..8 {
                            let sign = if (c as u32).count_ones() % 2 == 0 {
                                1.0
                            } else {
                                -1.0
                            };
                            let o = rest_x[points[c]];
                            let [a, b, d] = [1, 2, 4].map(|e| rest_x[points[c ^ e]] - o);
                            rest_det[c] = sign * a.dot(&b.cross(&d));
                            if rest_det[c].is_nan() || rest_det[c] <= 0.0 {
                                // a strongly curved but valid solid can have a re-entrant corner
                                // in its sampling lattice; J means nothing there, so that corner
                                // is left out (its force and energy are 0)
                                rest_det[c] = 0.0;
                                continue;
                            }
                            let g = [b.cross(&d), d.cross(&a), a.cross(&b)];
                            let weight =
                                bulk_bound * cell_volume::corner_bound(kc, rest_det[c], &g);
                            // the matrix: E₀ with the corner's edges along +u, +v, +w (the
                            // parity sign flips exactly the edges that point backwards)
                            let dir = |e: usize| if c & e == 0 { 1.0 } else { -1.0 };
                            let e0 = Matrix3::from_columns(&[a * dir(1), b * dir(2), d * dir(4)]);
                            let r = e0.try_inverse().ok_or(MechanicsError::DegenerateCorner {
                                cell: [i, j, k],
                                corner: c,
                            })?;
                            shape[c] = r * r.transpose();
                            let shear_weight = matrix::corner_bound(mc, rest_det[c], &shape[c]);
                            let pts = [c, c ^ 1, c ^ 2, c ^ 4].map(|q| points[q]);
                            for x in 0..4 {
                                for y in x + 1..4 {
                                    bounds.push((
                                        pts[x],
                                        pts[y],
                                        weight + if x == 0 { shear_weight } else { 0.0 },
                                    ));
                                }
                            }
                        }
                        let inv_rest_det = rest_det.map(|d| if d > 0.0 { 1.0 / d } else { 0.0 });
                        cells.push(Cell {
                            points,
                            rest_det,
                            inv_rest_det,
                            shape,
                        });
                    }
                }
            }
        }
        Ok(Self {
            cells,
            kc,
            mc,
            bounds,
        })
    }
}

impl LatticeCells {
    /// Every cell's bulk terms for the exact tangent: its points and each corner's
    /// (K/8)/det₀ (0 for a corner left out); none when the bulk modulus is 0.
    pub(crate) fn volume_cells(&self) -> Vec<VolumeCell> {
        if self.kc <= 0.0 {
            return Vec::new();
        }
        self.cells
            .iter()
            .map(|cell| VolumeCell {
                points: cell.points,
                weight: cell.inv_rest_det.map(|i| self.kc * i),
            })
            .collect()
    }
}

impl ForceElement for LatticeCells {
    fn add_forces(&mut self, x: &[V3], _v: &[V3], force: &mut [V3], energy: &mut f64) {
        for cell in &self.cells {
            *energy += cell.add_forces(self.kc, self.mc, x, force);
        }
    }

    /// The corner bounds, merged into any coupling the pair already has.
    fn add_to_step_matrix(&self, matrix: &mut StepMatrix) {
        for &(a, b, kw) in &self.bounds {
            matrix.add_stiffness(a, b, kw);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube cell of 1 cm, its points displaced by `shift`.
    fn cube_cell(shift: &[V3; 8]) -> (Cell, Vec<V3>) {
        let at =
            |c: usize| V3::new((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64) * 0.01;
        let x: Vec<V3> = (0..8).map(|c| at(c) + shift[c]).collect();
        // the rest triple product of every corner of a cube is its volume
        (
            Cell {
                points: std::array::from_fn(|c| c),
                rest_det: [1e-6; 8],
                inv_rest_det: [1e6; 8],
                // E₀ = 0.01 I: S = E₀⁻¹E₀⁻ᵀ = 1e4 I
                shape: [Matrix3::identity() * 1e4; 8],
            },
            x,
        )
    }

    /// The cell energy straight from its definition: each corner's triple product of the
    /// edges to its neighbours c^1, c^2, c^4, times the corner's parity sign.
    /// The matrix term from its definition: F = E E₀⁻¹ with the corner's edges oriented
    /// along +u, +v, +w, W = μ/2 (J^(−2/3) |F|² − 3) per unit volume.
    fn cell_energy_by_definition(cell: &Cell, kc: f64, mc: f64, x: &[V3]) -> f64 {
        (0..8)
            .map(|c| {
                let o = x[cell.points[c]];
                let [a, b, d] = [1, 2, 4].map(|e| x[cell.points[c ^ e]] - o);
                let sign = if (c as u32).count_ones() % 2 == 0 {
                    1.0
                } else {
                    -1.0
                };
                let j = sign * a.dot(&b.cross(&d)) / cell.rest_det[c];
                let dir = |e: usize| if c & e == 0 { 1.0 } else { -1.0 };
                let e = Matrix3::from_columns(&[a * dir(1), b * dir(2), d * dir(4)]);
                // the test cube's E₀ is 0.01 I
                let f = e * 100.0;
                0.5 * kc * cell.rest_det[c] * (j - 1.0) * (j - 1.0)
                    + 0.5 * mc * cell.rest_det[c] * (j.powf(-2.0 / 3.0) * f.norm_squared() - 3.0)
            })
            .sum()
    }

    fn cell_energy_and_forces(cell: &Cell, kc: f64, x: &[V3]) -> (f64, Vec<V3>) {
        cell_energy_and_forces_mu(cell, kc, 0.0, x)
    }

    fn cell_energy_and_forces_mu(cell: &Cell, kc: f64, mc: f64, x: &[V3]) -> (f64, Vec<V3>) {
        let mut f = vec![V3::zeros(); x.len()];
        let e = cell.add_forces(kc, mc, x, &mut f);
        (e, f)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn cell_forces_are_minus_the_energy_gradient(
            d in proptest::collection::vec(-2e-3f64..2e-3, 24),
            point in 0usize..8,
            comp in 0usize..3,
        ) {
            let shift: [V3; 8] = std::array::from_fn(|c| V3::new(d[3 * c], d[3 * c + 1], d[3 * c + 2]));
            let (cell, x) = cube_cell(&shift);
            let kc = 1e7 / 8.0;
            // a matrix 100× stiffer than the default, so its part of the force is well above
            // the finite difference's rounding
            let mc = 5e5 / 8.0;
            let (_, f) = cell_energy_and_forces_mu(&cell, kc, mc, &x);
            let h = 1e-8;
            let mut xp = x.clone();
            xp[point][comp] += h;
            let mut xm = x.clone();
            xm[point][comp] -= h;
            let fd = -(cell_energy_and_forces_mu(&cell, kc, mc, &xp).0 - cell_energy_and_forces_mu(&cell, kc, mc, &xm).0) / (2.0 * h);
            let scale = f.iter().map(|v| v.norm()).fold(1e-6, f64::max);
            proptest::prop_assert!((f[point][comp] - fd).abs() < 1e-6 * scale,
                "force {} vs finite difference {}", f[point][comp], fd);
            // internal forces: no net force
            proptest::prop_assert!(f.iter().sum::<V3>().norm() < 1e-9 * scale);
            // the shared-edge evaluation is the corner-by-corner definition
            let (e, _) = cell_energy_and_forces_mu(&cell, kc, mc, &x);
            let reference = cell_energy_by_definition(&cell, kc, mc, &x);
            proptest::prop_assert!((e - reference).abs() <= 1e-12 * reference.abs() + 1e-18, "{e} vs {reference}");
        }

        #[test]
        fn cell_energy_is_zero_under_rigid_motion(a in -3.0f64..3.0, b in -1.5f64..1.5, c in -3.0f64..3.0) {
            let (cell, x) = cube_cell(&[V3::zeros(); 8]);
            let r = nalgebra::Rotation3::from_euler_angles(a, b, c);
            let moved: Vec<V3> = x.iter().map(|p| r * p + V3::new(0.3, -0.1, 2.0)).collect();
            let (e, f) = cell_energy_and_forces_mu(&cell, 1e7, 1e5, &moved);
            proptest::prop_assert!(e.abs() < 1e-14 && f.iter().all(|v| v.norm() < 1e-9), "{e} {f:?}");
        }
    }

    #[test]
    fn squeezed_cell_pushes_back() {
        // uniform compression to 90 % volume along w: the forces push the two w layers apart
        let mut shift = [V3::zeros(); 8];
        for (c, s) in shift.iter_mut().enumerate() {
            if c & 4 != 0 {
                *s = V3::new(0.0, 0.0, -0.001);
            }
        }
        let (cell, x) = cube_cell(&shift);
        let (e, f) = cell_energy_and_forces(&cell, 1e7 / 8.0, &x);
        // E = ½ K V0 (J − 1)² with K = 1e7 Pa, V0 = 1e-6 m³, J = 0.9
        assert!((e - 0.5 * 1e7 * 1e-6 * 0.01).abs() < 1e-12, "{e}");
        for (c, fc) in f.iter().enumerate() {
            assert!(
                if c & 4 != 0 { fc.z > 0.0 } else { fc.z < 0.0 },
                "corner {c}: {fc:?}"
            );
        }
    }
}
