//! The per-step output of a simulated muscle.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// State of one contractile fibre after a step. SI units, angles in radians.
///
/// `repr(C)`: seven `f64` in this order, 56 bytes, so the shared-memory frame
/// (`myolattice::shm`) stores it as it is.
///
/// # Examples
/// ```
/// use myolattice::mechanics::FibreState;
/// // seven f64, no padding: the layout the shared-memory frame copies
/// assert_eq!(std::mem::size_of::<FibreState>(), 7 * std::mem::size_of::<f64>());
/// let f = FibreState { length: 0.04, active_force: 12.0, passive_force: 0.5, ..Default::default() };
/// let total = f.active_force + f.passive_force;
/// assert_eq!(total, 12.5);
/// assert_eq!(FibreState::default().activation, 0.0);
/// ```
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
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::model::MuscleModel;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
/// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
/// m.set_excitation(0.5);
/// for _ in 0..3 {
///     m.step().unwrap();
/// }
/// let s = m.state();
/// assert_eq!(s.step, 3);
/// assert!((s.time - 3.0 * m.dt()).abs() < 1e-15);
/// assert_eq!(s.control_points.len(), s.lattice_size.iter().product::<usize>());
/// assert_eq!(s.fibres.len(), m.fibre_count());
/// assert!((s.volume_error - (s.volume - s.rest_volume) / s.rest_volume).abs() < 1e-12);
/// // the rest volume of the box
/// assert!((s.rest_volume / (0.02 * 0.04 * 0.08) - 1.0).abs() < 1e-9);
/// ```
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
