//! The matrix between the fibres (`tissue.shear_modulus`): every lattice-cell corner carries a
//! deformation gradient F = E E₀⁻¹ from its three cell edges and stores
//! (V₀/8)·μ/2·(J^(−2/3)|F|² − 3), an isochoric neo-Hookean solid with kPa shear. It resists
//! shear without carrying load along the fibres (their own passive curve does). Evaluated
//! corner by corner together with the cells' bulk term in [`super::cells`].
//!
//! The legacy configuration (`tissue.youngs_modulus` > 0) instead joins neighbouring points by
//! stiff viscoelastic links (`tissue_links`, see [`super::links`]), which shunt fibre force into the origin.

use super::links::LinkNetwork;
use crate::mechanics::config::TissueConfig;
use crate::mechanics::lattice::Lattice;
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// Factor on the matrix's shear-stiffness bound (covers J^(−2/3) under compression and the
/// geometric terms of the neo-Hookean law).
pub const SHEAR_BOUND: f64 = 2.0;

/// One corner's shear term with `mc` = μ/8, for edges `e` = [a, b, d] (along +u, +v, +w up to
/// the corner's parity), cofactor columns `g`, det E = `det`, J = `j` > 0 and S = E₀⁻¹E₀⁻ᵀ
/// `shape`: the increments of the three edge forces and the energy det₀ (J^(−2/3) I₁ − 3) (the
/// caller scales the sum by ½ mc).
///
/// W = μ/2 (J^(−2/3) I₁ − 3), I₁ = tr(EᵀE S); ∂W/∂E = μ J^(−2/3) (E S − I₁/3 E⁻ᵀ),
/// E⁻ᵀ = [g₀ g₁ g₂] / det E.
#[inline]
pub(crate) fn corner_forces(
    mc: f64,
    e: [V3; 3],
    g: &[V3; 3],
    det: f64,
    j: f64,
    shape: &Matrix3<f64>,
    rest_det: f64,
) -> ([V3; 3], f64) {
    let [a, b, d] = e;
    let sh = shape;
    let es = [
        a * sh[(0, 0)] + b * sh[(1, 0)] + d * sh[(2, 0)],
        a * sh[(0, 1)] + b * sh[(1, 1)] + d * sh[(2, 1)],
        a * sh[(0, 2)] + b * sh[(1, 2)] + d * sh[(2, 2)],
    ];
    let i1 = a.dot(&es[0]) + b.dot(&es[1]) + d.dot(&es[2]);
    let cr = j.cbrt();
    let jm23 = 1.0 / (cr * cr);
    let w = rest_det;
    let scale = -mc * w * jm23;
    let third = i1 / (3.0 * det);
    (
        [
            (es[0] - g[0] * third) * scale,
            (es[1] - g[1] * third) * scale,
            (es[2] - g[2] * third) * scale,
        ],
        w * (jm23 * i1 - 3.0),
    )
}

/// The corner's shear-stiffness bound on the three edges from its point: ½μ w |E R|² has
/// Hessian μ w Dᵀ S D ≤ μ w λmax(S) · (star Laplacian of the corner's three edges); λmax ≤ tr S.
#[inline]
pub(crate) fn corner_bound(mc: f64, rest_det: f64, shape: &Matrix3<f64>) -> f64 {
    SHEAR_BOUND * mc * rest_det * shape.trace()
}

/// The legacy connective-tissue links: the three lattice axes and the three face diagonals,
/// each family storing ½E ε² V0 under a uniform strain ε (E = `tissue.youngs_modulus`, none
/// when it is 0).
pub(crate) fn tissue_links(
    lattice: &Lattice,
    rest_volume: f64,
    tissue: &TissueConfig,
) -> LinkNetwork {
    let mut links = LinkNetwork::default();
    let [nu, nv, nw] = lattice.size;
    let idx = |i: usize, j: usize, k: usize| lattice.idx(i, j, k);
    let families: [&[[usize; 3]]; 6] = [
        &[[1, 0, 0]],
        &[[0, 1, 0]],
        &[[0, 0, 1]],
        &[[1, 1, 0], [1, 0, 0]],
        &[[1, 0, 1], [1, 0, 0]],
        &[[0, 1, 1], [0, 1, 0]],
    ];
    for fam in families {
        if tissue.youngs_modulus.is_nan() || tissue.youngs_modulus <= 0.0 {
            break; // no legacy links
        }
        let mut pairs = Vec::new();
        let d = fam[0];
        for k in 0..nw.saturating_sub(d[2]) {
            for j in 0..nv.saturating_sub(d[1]) {
                for i in 0..nu.saturating_sub(d[0]) {
                    pairs.push((idx(i, j, k), idx(i + d[0], j + d[1], k + d[2])));
                    if fam.len() == 2 {
                        // the crossing diagonal of the same cell face
                        let e = fam[1];
                        let (a, b) = (
                            idx(i + e[0], j + e[1], k + e[2]),
                            idx(i + d[0] - e[0], j + d[1] - e[1], k + d[2] - e[2]),
                        );
                        pairs.push((a, b));
                    }
                }
            }
        }
        links.push_family(
            &lattice.rest_x,
            pairs,
            rest_volume,
            tissue.youngs_modulus,
            tissue.damping_time,
        );
    }
    links
}
