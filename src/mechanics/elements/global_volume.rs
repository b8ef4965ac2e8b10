//! Global volume preservation, the paper's Eq. 5: F = −k (V − V0) ∇V with k = K/V0 (K =
//! `volume.bulk_modulus`), the exact boundary-integral volume V of the B-spline solid and its
//! exact gradient ∇V.
//!
//! V and ∇_q V are integrated over the control points q; ∇_x V = B⁻ᵀ ∇_q V for the spatial
//! points x. Its stiffness k ∇V∇Vᵀ is rank one and dense, so it is not in the banded step
//! matrix: the integrator adds it exactly by a Sherman–Morrison update (see
//! [`crate::mechanics::integrator`]), which keeps the stiff penalty implicit too.

use super::{ForceElement, StepMatrix};
use crate::mechanics::config::MechanicsConfig;
use crate::mechanics::lattice::Lattice;
use crate::mechanics::muscle::MechanicsError;
use crate::model::MuscleModel;
use crate::spline::{BSplineSolid, Face, VolumeIntegrator};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// The global volume term and the current V, ∇V.
#[derive(Debug, Clone)]
pub(crate) struct GlobalVolume {
    op: VolumeIntegrator,
    enabled: bool,
    /// k = K / V0 (N/m⁵)
    stiffness: f64,
    rest: f64,
    volume: f64,
    grad_q: Vec<V3>,
    grad_x: Vec<V3>,
}

impl GlobalVolume {
    /// The volume of `solid` at rest. A whole origin face fixed rigidly (`frozen_origin`) never
    /// moves: its share of the boundary integral is a constant.
    ///
    /// # Failures
    /// [`MechanicsError::RestVolume`] when the rest volume is not positive.
    pub(crate) fn new(
        solid: &BSplineSolid,
        model: &MuscleModel,
        config: &MechanicsConfig,
        frozen_origin: bool,
    ) -> Result<Self, MechanicsError> {
        let mut op = VolumeIntegrator::new(solid);
        let rest = op.volume(solid.points());
        if frozen_origin {
            op.freeze_face(0, usize::from(model.origin == Face::U1), solid.points());
        }
        if rest.is_nan() || rest <= 0.0 {
            return Err(MechanicsError::RestVolume { volume: rest });
        }
        let n = solid.points().len();
        Ok(Self {
            op,
            enabled: config.volume.enabled,
            stiffness: config.volume.bulk_modulus / rest,
            rest,
            volume: rest,
            grad_q: vec![V3::zeros(); n],
            grad_x: vec![V3::zeros(); n],
        })
    }

    /// V and ∇_x V at control points `q` (`s1`, `s2` scratch of the lattice's size).
    pub(crate) fn update(&mut self, lattice: &Lattice, q: &[V3], s1: &mut [V3], s2: &mut [V3]) {
        self.volume = self.op.volume_gradient(q, &mut self.grad_q);
        lattice.to_spatial_gradient(&self.grad_q, s1, s2, &mut self.grad_x);
    }

    /// Whether the term acts (`volume.enabled`).
    pub(crate) fn enabled(&self) -> bool {
        self.enabled
    }
    /// k = K / V0.
    pub(crate) fn stiffness(&self) -> f64 {
        self.stiffness
    }
    /// Rest volume V0 (m³).
    pub(crate) fn rest(&self) -> f64 {
        self.rest
    }
    /// Current volume V (m³).
    pub(crate) fn volume(&self) -> f64 {
        self.volume
    }
    /// Current ∇_x V, one per lattice point.
    pub(crate) fn gradient(&self) -> &[V3] {
        &self.grad_x
    }
}

impl ForceElement for GlobalVolume {
    /// −k (V − V0) ∇V at the V, ∇V of the last [`GlobalVolume::update`]; energy ½ k (V − V0)².
    fn add_forces(&mut self, _x: &[V3], _v: &[V3], force: &mut [V3], energy: &mut f64) {
        if self.enabled {
            let dv = self.volume - self.rest;
            let s = -self.stiffness * dv;
            for (f, g) in force.iter_mut().zip(&self.grad_x) {
                *f += g * s;
            }
            *energy += 0.5 * self.stiffness * dv * dv;
        }
    }

    /// Nothing banded: the rank-one term h² k ∇V∇Vᵀ enters the solve by Sherman–Morrison.
    fn add_to_step_matrix(&self, _matrix: &mut StepMatrix) {}
}
