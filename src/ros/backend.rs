//! The node's view of a simulated muscle, behind one small trait.
//!
//! [`MuscleBackend`] is what the node loop calls. Its implementations live in their own
//! files: the private `real` (the adapter to [`crate::mechanics::Muscle`]) and
//! [`super::synthetic`] (a stand-in for tests of the node plumbing); [`super::factory`]
//! picks one and loads its files.

use crate::mechanics::{JointCoupling, MechanicsError, MuscleState};
use crate::model::MuscleModel;
use nalgebra::Vector3;

/// Static facts about the simulated model, for `model_info` and the status line.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::{BackendInfo, MuscleBackend, SyntheticMuscle};
/// let model = MuscleModel::bundled_soleus();
/// let m = SyntheticMuscle::from_model(model.clone(), "bundled:soleus".into(), 1e-3);
/// let info: BackendInfo = m.info();
/// assert_eq!(info.source, "bundled:soleus");
/// // the knot vectors are the model's, and the rest length is the state's at rest
/// for (k, kv) in info.knots.iter().zip(model.solid.knots()) {
///     assert_eq!(k.as_slice(), kv.knots());
/// }
/// assert_eq!(info.rest_muscle_tendon_length, m.state().muscle_tendon_length);
/// assert_eq!(info.aponeuroses.len(), model.aponeuroses.len());
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BackendInfo {
    /// Model name.
    pub name: String,
    /// Model file format version.
    pub format_version: String,
    /// File path, or `bundled:soleus`.
    pub source: String,
    /// Knot vectors (u, v, w).
    pub knots: [Vec<f64>; 3],
    /// Aponeurosis faces ("U0" …).
    pub aponeuroses: Vec<String>,
    /// Rest volume (m³).
    pub rest_volume: f64,
    /// Rest muscle–tendon length (m).
    pub rest_muscle_tendon_length: f64,
    /// Hash identifying the model (shared-memory frames carry it).
    pub model_hash: u64,
}

/// A muscle the node can drive.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::{BackendStepError, MuscleBackend, SyntheticMuscle};
/// /// What the node loop does each step, for any backend.
/// fn drive(m: &mut dyn MuscleBackend, e: f64, steps: usize) -> Result<f64, BackendStepError> {
///     let all = vec![e; m.group_names().len()];
///     m.set_group_excitations(&all)?;
///     for _ in 0..steps {
///         m.step()?;
///     }
///     Ok(m.state().time)
/// }
/// let mut m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
/// let t = drive(&mut m, 1.0, 20).unwrap();
/// assert!((t - 20.0 * m.dt()).abs() < 1e-12);
/// assert!(m.tension() > 0.0);
/// // every fibre belongs to one of the groups
/// let n = m.state().fibres.len();
/// assert!((0..n).all(|f| m.fibre_group(f) < m.group_names().len()));
/// m.reset();
/// assert_eq!((m.state().step, m.tension()), (0, 0.0));
/// ```
pub trait MuscleBackend: Send {
    /// Simulation time step (s).
    fn dt(&self) -> f64;
    /// Excitation group names.
    fn group_names(&self) -> &[String];
    /// Excitation group of each fibre.
    fn fibre_group(&self, fibre: usize) -> usize;
    /// Sets one excitation per group (values already in [0, 1]).
    ///
    /// # Failures
    /// [`BackendStepError::GroupCount`] (or [`BackendStepError::Excitation`]) when `values`
    /// does not hold one value per group.
    fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), BackendStepError>;
    /// Advances one step. On error the state is unchanged or reset; never NaN.
    ///
    /// # Failures
    /// [`BackendStepError::Step`] with the mechanics' reason.
    fn step(&mut self) -> Result<(), BackendStepError>;
    /// The state after the last step.
    fn state(&self) -> &MuscleState;
    /// Back to rest.
    fn reset(&mut self);
    /// Writes the current curve of a fibre, `samples` points (m), into `out`.
    fn fibre_polyline(&self, fibre: usize, samples: usize, out: &mut Vec<Vector3<f64>>);
    /// Static facts.
    fn info(&self) -> BackendInfo;
    /// The model, when the backend has one.
    fn model(&self) -> Option<&MuscleModel> {
        None
    }
    /// The joints the muscle crosses (moment-arm model); `None` or empty: no kinematics.
    fn joints(&self) -> Option<&JointCoupling> {
        None
    }
    /// Prescribes the muscle–tendon length (m); ignored by backends without kinematics.
    fn set_muscle_tendon_length(&mut self, _length: f64) {}
    /// Tendon tension (N) along the line of action (default: the insertion force's magnitude).
    fn tension(&self) -> f64 {
        crate::interfaces::tendon_force(self.state())
    }
    /// Saves the current (good) state for [`MuscleBackend::restore_good`]; default: nothing.
    fn save_good(&mut self) {}
    /// Goes back to the state last saved by [`MuscleBackend::save_good`]; `false` when there
    /// is none (the caller then resets to rest).
    fn restore_good(&mut self) -> bool {
        false
    }
}

/// Why a backend refused excitations or could not advance a step.
///
/// # Examples
/// ```
/// use myolattice::ros::{MuscleBackend, SyntheticMuscle};
/// use myolattice::model::MuscleModel;
/// let mut m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
/// let e = m.set_group_excitations(&[1.0]).unwrap_err();
/// assert_eq!(e.to_string(), "1 excitation values for 2 groups (anterior, posterior)");
/// ```
#[derive(Debug, thiserror::Error)]
pub enum BackendStepError {
    /// The mechanics refused the group excitations.
    #[error("the mechanics refused the group excitations")]
    Excitation(#[source] MechanicsError),
    /// The mechanics step failed (the state was rolled back).
    #[error("mechanics step failed")]
    Step(#[source] crate::mechanics::StepError),
    /// Not one excitation per group.
    #[error("{got} excitation values for {expected} groups ({names})")]
    GroupCount {
        /// Number of groups.
        expected: usize,
        /// Values given.
        got: usize,
        /// The group names, comma-separated.
        names: String,
    },
}
