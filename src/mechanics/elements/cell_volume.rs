//! The cells' local volume term (`tissue.bulk_modulus`): every lattice-cell corner stores
//! (V₀/8)·½K(J − 1)², J = det F its volume ratio from the corner's three cell edges, so a cell
//! resists collapsing or folding while another bulges (the global volume term alone allows
//! that). Evaluated corner by corner together with the matrix's shear in [`super::cells`].

use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Factor on the cells' volume-stiffness bound in the implicit matrix. The linearly implicit
/// step is stable when the bound exceeds half the true stiffness in every mode; the Laplacian
/// bound is tight in the volumetric direction, so 1 leaves a margin of 2 (measured stable up
/// to `tissue.bulk_modulus` = 1e12 Pa). Larger factors over-damp the isochoric motion the
/// cells must make when the fibres shorten: 3 slowed the isometric force rise by a third.
pub const CELL_VOLUME_BOUND: f64 = 1.0;

/// One corner's bulk term with `kc` = K/8: the forces −∂/∂(edge) of ½ kc det₀ (J − 1)² on its
/// three edges (an edge's force acts + on its far end, − on its near end), from the cofactor
/// columns `g` = [b×d, d×a, a×b] of its edge matrix; and its energy det₀ (J − 1)² (the caller
/// scales the sum by ½ kc). `inv` is 1/det₀, or 0 for a corner left out (then `inv`·det₀ = 0).
#[inline]
pub(crate) fn corner_forces(
    kc: f64,
    g: &[V3; 3],
    strain: f64,
    inv: f64,
    rest_det: f64,
) -> ([V3; 3], f64) {
    let s = -kc * strain * (inv * rest_det);
    ([g[0] * s, g[1] * s, g[2] * s], rest_det * strain * strain)
}

/// The corner's stiffness bound on each of the six pairs of its four points: the
/// Gauss–Newton Hessian (kc/det₀) g gᵀ with Σg = 0 is bounded by (Σ|g|²/4) times the unit
/// Laplacian of the corner's four points (`g` the rest cofactor columns).
#[inline]
pub(crate) fn corner_bound(kc: f64, rest_det: f64, g: &[V3; 3]) -> f64 {
    let g_sum = g[0] + g[1] + g[2];
    let g2 = g.iter().map(|v| v.norm_squared()).sum::<f64>() + g_sum.norm_squared();
    CELL_VOLUME_BOUND * kc / rest_det * g2 / 4.0
}
