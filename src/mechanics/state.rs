//! The per-step output of a simulated muscle.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// State of one contractile fibre after a step. SI units, angles in radians.
///
/// `repr(C)`: seven `f64` in this order, 56 bytes, so the shared-memory frame
/// (`myolattice::shm`) stores it as it is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct FibreState {
    /// Current fibre length along its streamline (m).
    pub length: f64,
    /// Lengthening velocity (m/s, negative = shortening).
    pub velocity: f64,
    /// Pennation angle against the insertion aponeurosis (rad).
    pub pennation: f64,
    /// Excitation driving this fibre, in [0, 1].
    pub excitation: f64,
    /// Activation after first-order activation dynamics, in [0, 1].
    pub activation: f64,
    /// Active (contractile) force along the fibre (N).
    pub active_force: f64,
    /// Passive (parallel elastic) force along the fibre (N).
    pub passive_force: f64,
}

/// Everything a muscle reports after each step.
///
/// Buffers are sized once when the muscle is built and reused, so reading the
/// state never allocates.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MuscleState {
    /// Number of completed steps since the last reset.
    pub step: u64,
    /// Simulation time since the last reset (s).
    pub time: f64,
    /// Control lattice size (n_u, n_v, n_w).
    pub lattice_size: [usize; 3],
    /// B-spline degrees (p_u, p_v, p_w).
    pub degrees: [usize; 3],
    /// Control points q, index `i + n_u * (j + n_v * k)` (m).
    pub control_points: Vec<Vector3<f64>>,
    /// Per-fibre states, in the muscle's fibre order.
    pub fibres: Vec<FibreState>,
    /// Net force the muscle exerts on its insertion (N, model frame).
    pub force: Vector3<f64>,
    /// Current muscle–tendon length: origin-to-insertion distance used by the boundary condition (m).
    pub muscle_tendon_length: f64,
    /// Current volume V(q) (m³).
    pub volume: f64,
    /// Rest volume V0 (m³).
    pub rest_volume: f64,
    /// Relative volume error (V − V0) / V0.
    pub volume_error: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Potential (elastic + volume penalty + gravity) energy (J).
    pub potential_energy: f64,
}
