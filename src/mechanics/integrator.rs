//! The integrator: linearly implicit Euler with a *constant* banded step matrix.
//!
//! With K̂ and D̂ graph Laplacians that bound the true stiffness and damping of every element
//! from above (by at least half, which is what unconditional stability of the frozen-Jacobian
//! scheme needs; each element adds its own bound, see
//! [`ForceElement::add_to_step_matrix`](super::elements::ForceElement::add_to_step_matrix)),
//! each step solves
//!
//! (M(1 + hα) + h D̂ + h² K̂ + h² k ∇V∇Vᵀ) v⁺ = M(1 + hα) v + h f(x, v) + h D̂ v + θ h² K̂ v
//!
//! and moves x⁺ = x + h v⁺. The last term (θ = [`STIFFNESS_LAG_SHARE`]) removes most of the
//! numerical damping h K̂ v the over-bound would otherwise add to slow flows. The banded matrix
//! is factorised once; the global volume term is a rank-one Sherman–Morrison update, so the
//! stiff volume penalty is implicit too. Forces themselves are exact and nonlinear, so steady
//! states are exact. The step allocates nothing.
//!
//! Sliding attachments know their component along the line of action (0 at the origin, the
//! prescribed velocity at the insertion) while the two across it are free. The matrix is the
//! same scalar band for every component, so the along-line component is solved with a second
//! band in which the sliding rows are decoupled (like fixed points), the across components
//! with the first: an exact per-direction constraint.

use super::attachments::{Attachments, Dof};
use super::banded::BandedCholesky;
use super::cell_tangent::{CellTangent, ScalarPart, VolumeCell};
use super::config::{MechanicsConfig, StepTangent};
use super::elements::global_volume::GlobalVolume;
use super::elements::{Coupling, StepMatrix};
use super::muscle::MechanicsError;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Share θ of the position-implicit term h²K̂ that acts on the change of velocity only.
/// Linearly implicit Euler with an over-bounded K̂ adds a numerical damping h K̂ v to every
/// motion, which over-damps the isochoric flow of the tissue (K̂ bounds the stiff volume terms
/// isotropically) and slowed the force rise at dt 1 ms to twice its converged value. Adding
/// θ h² K̂ v to the right-hand side leaves (1 − θ) h K̂ of that damping, and turns the rest into
/// an added inertia θ h² K̂ on accelerations, negligible in a muscle's creeping flow. θ = 1 is
/// symplectic (undamped stiff modes); 0.75 is the largest share that keeps the passive energy
/// decreasing step by step (tests/mechanics.rs). On the bundled soleus it takes the 10–90 %
/// isometric force rise at dt 1 ms from 207 ms to 95 ms (85 ms at dt 0.1 ms).
pub const STIFFNESS_LAG_SHARE: f64 = 0.75;

/// The factorised step matrix and the step's scratch buffers.
#[derive(Debug, Clone)]
pub(crate) struct Integrator {
    h: f64,
    alpha: f64,
    couplings: Vec<Coupling>,
    /// (point, stiffness bound) on single points' diagonals
    diagonals: Vec<(usize, f64)>,
    system: BandedCholesky,
    /// The band for the line-of-action component when attachments slide (sliding rows decoupled).
    system_along: Option<BandedCholesky>,
    /// Sliding rows: (free index, point, diagonal of the band).
    slide_rows: Vec<(usize, usize, f64)>,
    rhs: Vec<V3>,
    gf: Vec<V3>,
    rhs_along: Vec<V3>,
    gf_along: Vec<V3>,
    /// With `integrator.tangent: exact_cells`: the 3n × 3n step matrix that replaces the
    /// bands in the solve.
    exact: Option<Box<CellTangent>>,
}

impl Integrator {
    /// Assembles M(1 + hα) + h D̂ + h² K̂ over the free points from the lumped `mass` and the
    /// elements' `matrix`, and factorises it (and its sliding variant). With
    /// `integrator.tangent: exact_cells` it also builds the 3n × 3n matrix with the cells'
    /// Gauss–Newton bulk tangent of the `cells`' corners at positions `x`.
    ///
    /// # Failures
    /// [`MechanicsError::NotPositiveDefinite`] when a matrix is not positive definite.
    pub(crate) fn new(
        config: &MechanicsConfig,
        att: &Attachments,
        mass: &[f64],
        matrix: StepMatrix,
        cells: &[VolumeCell],
        x: &[V3],
    ) -> Result<Self, MechanicsError> {
        let (couplings, diagonals) = matrix.into_parts();
        let h = config.dt;
        let free = &att.free;
        let nf = free.len();
        let mut bw = 0;
        for c in &couplings {
            if let (Some(a), Some(b)) = (att.free_of(c.a), att.free_of(c.b)) {
                bw = bw.max(a.abs_diff(b));
            }
        }
        let w = bw + 1;
        let mut band = vec![0.0; nf * w];
        for (f, &p) in free.iter().enumerate() {
            band[f * w] = mass[p] * (1.0 + h * config.mass_damping);
        }
        for &(p, kw) in &diagonals {
            if let Some(f) = att.free_of(p) {
                band[f * w] += h * h * kw;
            }
        }
        for c in &couplings {
            let g = h * c.cw + h * h * c.kw;
            let (fa, fb) = (att.free_of(c.a), att.free_of(c.b));
            if let Some(a) = fa {
                band[a * w] += g;
            }
            if let Some(b) = fb {
                band[b * w] += g;
            }
            if let (Some(a), Some(b)) = (fa, fb) {
                let (hi, lo) = if a > b { (a, b) } else { (b, a) };
                band[hi * w + (hi - lo)] -= g;
            }
        }
        let system = BandedCholesky::factor(nf, bw, &band).map_err(|row| {
            MechanicsError::NotPositiveDefinite {
                system: "system",
                row,
            }
        })?;
        let mut slide_rows = Vec::new();
        for (f, &p) in free.iter().enumerate() {
            if att.slide_kind[p] != 0 {
                slide_rows.push((f, p, band[f * w]));
            }
        }
        let system_along = if slide_rows.is_empty() {
            None
        } else {
            let mut band_e = band.clone();
            for &(f, _, _) in &slide_rows {
                for d in 1..w {
                    if d <= f {
                        band_e[f * w + d] = 0.0;
                    }
                    if f + d < nf {
                        band_e[(f + d) * w + d] = 0.0;
                    }
                }
            }
            Some(BandedCholesky::factor(nf, bw, &band_e).map_err(|row| {
                MechanicsError::NotPositiveDefinite {
                    system: "sliding system",
                    row,
                }
            })?)
        };
        let along = if config.origin.sliding || config.insertion.sliding {
            nf
        } else {
            0
        };
        let exact = match config.integrator.tangent {
            StepTangent::Bound => None,
            StepTangent::ExactCells => {
                let diagonal: Vec<f64> = (0..nf).map(|f| band[f * w]).collect();
                let off_diagonal: Vec<(usize, usize, f64)> = couplings
                    .iter()
                    .filter_map(|c| match (att.free_of(c.a), att.free_of(c.b)) {
                        (Some(a), Some(b)) => Some((a, b, h * c.cw + h * h * c.kw)),
                        _ => None,
                    })
                    .collect();
                let scalar = ScalarPart {
                    diagonal: &diagonal,
                    off_diagonal: &off_diagonal,
                };
                Some(Box::new(
                    CellTangent::new(h, att, scalar, cells, x).map_err(|_| {
                        MechanicsError::NotPositiveDefinite {
                            system: "exact-tangent system",
                            row: 0,
                        }
                    })?,
                ))
            }
        };
        Ok(Self {
            h,
            alpha: config.mass_damping,
            couplings,
            diagonals,
            system,
            system_along,
            slide_rows,
            rhs: vec![V3::zeros(); nf],
            gf: vec![V3::zeros(); nf],
            rhs_along: vec![V3::zeros(); along],
            gf_along: vec![V3::zeros(); along],
            exact,
        })
    }

    /// Back to rest positions `x`: the exact tangent (if any) is refactorised there unless it
    /// still is the one it was built with, so a reset muscle steps as a new one.
    pub(crate) fn reset(&mut self, x: &[V3]) {
        if let Some(t) = &mut self.exact {
            t.refresh(x, true);
        }
    }

    /// Numeric refactorisations of the exact tangent so far (0 with the scalar bound).
    pub(crate) fn refactorisations(&self) -> u64 {
        self.exact.as_ref().map_or(0, |t| t.refactorisations())
    }

    /// One step's velocity solve from forces `force` at (x, v): v⁺ into the free points of `v`,
    /// x += h v⁺. The driven points move with `driven_velocity`; the caller then applies the
    /// attachments' constraints.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        att: &Attachments,
        mass: &[f64],
        force: &[V3],
        volume: &GlobalVolume,
        driven_velocity: V3,
        x: &mut [V3],
        v: &mut [V3],
    ) {
        let h = self.h;
        let alpha = self.alpha;
        if let Some(t) = &mut self.exact {
            t.refresh(x, false);
        }
        // D̂ v on the right-hand side, all points (fixed ones have v = 0)
        for (f, &p) in att.free.iter().enumerate() {
            self.rhs[f] = v[p] * (mass[p] * (1.0 + h * alpha)) + force[p] * h;
        }
        let driven_kinematic = att.kinematic();
        let theta = STIFFNESS_LAG_SHARE;
        for &(p, kw) in &self.diagonals {
            if let Dof::Free(f) = att.dof[p] {
                self.rhs[f] += v[p] * (theta * h * h * kw);
            }
        }
        for c in &self.couplings {
            let dv = v[c.a] - v[c.b];
            let g = h * c.cw + h * h * c.kw;
            let gv = h * c.cw + theta * h * h * c.kw;
            match (att.dof[c.a], att.dof[c.b]) {
                (Dof::Free(a), Dof::Free(b)) => {
                    self.rhs[a] += dv * gv;
                    self.rhs[b] -= dv * gv;
                }
                (Dof::Free(a), other) => {
                    self.rhs[a] += dv * gv;
                    if other == Dof::Driven && driven_kinematic {
                        self.rhs[a] += driven_velocity * g;
                    }
                }
                (other, Dof::Free(b)) => {
                    self.rhs[b] -= dv * gv;
                    if other == Dof::Driven && driven_kinematic {
                        self.rhs[b] += driven_velocity * g;
                    }
                }
                _ => {}
            }
        }
        // mass damping is α M v: the α part of the diagonal was added to rhs via (1 + hα) above
        if self.exact.is_some() {
            self.solve_exact(att, volume, driven_velocity, driven_kinematic);
        } else if self.system_along.is_some() {
            self.solve_sliding(att, volume, driven_velocity);
        } else if volume.enabled() {
            // Sherman–Morrison for the rank-one volume Jacobian h² k g gᵀ: solve A z = r and
            // A y = g together, then z − y (h²k gᵀz)/(1 + h²k gᵀy)
            let grad_x = volume.gradient();
            for (f, &p) in att.free.iter().enumerate() {
                self.gf[f] = grad_x[p];
            }
            self.system.solve_pair_in_place(&mut self.rhs, &mut self.gf);
            let mut s = 0.0;
            for (f, &p) in att.free.iter().enumerate() {
                s += grad_x[p].dot(&self.rhs[f]);
            }
            let mut gy = 0.0;
            for (f, &p) in att.free.iter().enumerate() {
                gy += grad_x[p].dot(&self.gf[f]);
            }
            let hk = h * h * volume.stiffness();
            let coef = hk * s / (1.0 + hk * gy);
            for (r, g) in self.rhs.iter_mut().zip(&self.gf) {
                *r -= g * coef;
            }
        } else {
            self.system.solve_in_place(&mut self.rhs);
        }
        for (f, &p) in att.free.iter().enumerate() {
            v[p] = self.rhs[f];
            x[p] += self.rhs[f] * h;
        }
    }

    /// The implicit solve with the exact cell tangent: the 3n × 3n matrix for the Gauss–Newton
    /// and scalar parts, the rank-one volume term through Sherman–Morrison on top (with the
    /// sliding points' known components moved to the right-hand side first).
    fn solve_exact(
        &mut self,
        att: &Attachments,
        volume: &GlobalVolume,
        driven_velocity: V3,
        driven_kinematic: bool,
    ) {
        let h = self.h;
        let e = att.line_of_action;
        let c_of = |kind: u8| {
            if kind == 2 {
                driven_velocity.dot(&e)
            } else {
                0.0
            }
        };
        let grad_x = volume.gradient();
        let enabled = volume.enabled();
        let hk = h * h * volume.stiffness();
        self.reduce_volume_gradient(att, volume, &c_of);
        if !enabled {
            self.gf.iter_mut().for_each(|g| *g = V3::zeros());
        }
        let exact = self.exact.as_mut().expect("exact tangent");
        let driven = driven_kinematic.then_some(driven_velocity);
        exact.solve(driven, c_of, &mut self.rhs, &mut self.gf, enabled);
        if enabled {
            let (mut sz, mut gy) = (0.0, 0.0);
            for (f, &p) in att.free.iter().enumerate() {
                let g = grad_x[p];
                let gt = if att.slide_kind[p] != 0 {
                    g - e * g.dot(&e)
                } else {
                    g
                };
                sz += gt.dot(&self.rhs[f]);
                gy += gt.dot(&self.gf[f]);
            }
            let coef = hk * sz / (1.0 + hk * gy);
            for (r, g) in self.rhs.iter_mut().zip(&self.gf) {
                *r -= g * coef;
            }
        }
    }

    /// g̃ into `gf`: the volume gradient at the free points without its known components (a
    /// sliding point's along the line of action); when the volume term acts, their share
    /// moves to the right-hand side.
    fn reduce_volume_gradient(
        &mut self,
        att: &Attachments,
        volume: &GlobalVolume,
        c_of: &dyn Fn(u8) -> f64,
    ) {
        let e = att.line_of_action;
        let grad_x = volume.gradient();
        let mut s0 = 0.0;
        for (f, &p) in att.free.iter().enumerate() {
            let g = grad_x[p];
            self.gf[f] = if att.slide_kind[p] != 0 {
                s0 += g.dot(&e) * c_of(att.slide_kind[p]);
                g - e * g.dot(&e)
            } else {
                g
            };
        }
        if volume.enabled() {
            let hk = self.h * self.h * volume.stiffness();
            for f in 0..att.free.len() {
                self.rhs[f] -= self.gf[f] * (hk * s0);
            }
        }
    }

    /// The implicit solve with sliding attachments: across the line of action with the full
    /// band, along it with the band whose sliding rows are known (their velocity `c`), the
    /// rank-one volume term through Sherman–Morrison on the combined operator.
    fn solve_sliding(&mut self, att: &Attachments, volume: &GlobalVolume, driven_velocity: V3) {
        let h = self.h;
        let e = att.line_of_action;
        let c_of = |kind: u8| {
            if kind == 2 {
                driven_velocity.dot(&e)
            } else {
                0.0
            }
        };
        let grad_x = volume.gradient();
        let enabled = volume.enabled();
        let hk = h * h * volume.stiffness();
        self.reduce_volume_gradient(att, volume, &c_of);
        self.rhs_along.copy_from_slice(&self.rhs);
        self.gf_along.copy_from_slice(&self.gf);
        // known velocities move to the right-hand side of their neighbours (along e only)
        for cp in &self.couplings {
            let (ka, kb) = (att.slide_kind[cp.a], att.slide_kind[cp.b]);
            if (ka == 0) == (kb == 0) {
                continue;
            }
            let g = h * cp.cw + h * h * cp.kw;
            let (other, kind) = if ka != 0 { (cp.b, ka) } else { (cp.a, kb) };
            if let Dof::Free(f) = att.dof[other] {
                self.rhs_along[f] += e * (g * c_of(kind));
            }
        }
        for &(f, p, d) in &self.slide_rows {
            self.rhs_along[f] = e * (d * c_of(att.slide_kind[p]));
        }
        let along = self.system_along.as_ref().expect("sliding system");
        if enabled {
            self.system.solve_pair_in_place(&mut self.rhs, &mut self.gf);
            along.solve_pair_in_place(&mut self.rhs_along, &mut self.gf_along);
        } else {
            self.system.solve_in_place(&mut self.rhs);
            along.solve_in_place(&mut self.rhs_along);
        }
        for f in 0..att.free.len() {
            let (r, g) = (self.rhs[f], self.gf[f]);
            self.rhs[f] = r + e * (self.rhs_along[f].dot(&e) - r.dot(&e));
            self.gf[f] = g + e * (self.gf_along[f].dot(&e) - g.dot(&e));
        }
        if enabled {
            let (mut sz, mut gy) = (0.0, 0.0);
            for (f, &p) in att.free.iter().enumerate() {
                let g = grad_x[p];
                let gt = if att.slide_kind[p] != 0 {
                    g - e * g.dot(&e)
                } else {
                    g
                };
                sz += gt.dot(&self.rhs[f]);
                gy += gt.dot(&self.gf[f]);
            }
            let coef = hk * sz / (1.0 + hk * gy);
            for (r, g) in self.rhs.iter_mut().zip(&self.gf) {
                *r -= g * coef;
            }
        }
    }
}
