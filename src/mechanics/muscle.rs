//! The simulated muscle: Lagrangian dynamics of the spatial points of a B-spline solid.
//!
//! # Model
//! * **Degrees of freedom** are the *spatial points* x = B q at the collocation grid
//!   (the basis maxima, the paper's Eq. 2), one per control point; q = B⁻¹ x is three
//!   small 1-D passes ([`super::lattice`]). Spatial points carry forces and masses naturally
//!   (links act on material points), their lumped masses are well balanced (a control-point
//!   lumping gives corner masses ~100× smaller than interior ones, which would force tiny
//!   steps), and the solid stays an exact B-spline at every step.
//! * **Mass** is lumped: each spatial point gets ρ times the rest volume of its parameter
//!   cell (the box between midpoints of neighbouring sampling parameters), integrated with
//!   Gauss–Legendre and rescaled so the masses add up to ρ V0 exactly. Gravity and a
//!   mass-proportional damping α M v act on every point.
//! * **Force elements**, one module each under [`super::elements`], each implementing
//!   [`ForceElement`] (its exact forces and energy, and its
//!   bound in the constant step matrix):
//!   - [fibres](super::elements::fibres): the u-lines of the grid, each a Hill-type fibre
//!     (DeGroote–Fregly curves) acting through the exact virtual work −F ∂L/∂x;
//!   - [global volume](super::elements::global_volume): F = −k (V − V0) ∇V (Eq. 5) with the
//!     exact boundary-integral V and ∇V;
//!   - [matrix] and [cell volume](super::elements::cell_volume):
//!     per lattice-cell corner (V₀/8)·[½K(J − 1)² + ½μ(J^(−2/3)|F|² − 3)], a nearly
//!     incompressible isochoric neo-Hookean solid with kPa shear (the legacy configuration
//!     instead joins neighbouring points by stiff viscoelastic links, which shunt fibre force
//!     into the origin);
//!   - [aponeuroses](super::elements::aponeurosis): elastic link sheets with a tendon-like
//!     modulus;
//!   - [tendon](super::elements::tendon): a spring that pulls and never pushes.
//! * **Boundary** ([`super::attachments`]): a patch of the origin face is fixed to bone; the
//!   insertion face's tendon edge (or the whole face) is held, moved along the line of action,
//!   or pulled by the tendon.
//!
//! # Integrator
//! Linearly implicit Euler with a *constant* banded Jacobian bound, factorised once, and the
//! rank-one volume term by Sherman–Morrison ([`super::integrator`]). After each step the
//! [checks] roll a bad step back. The step allocates nothing.

pub use super::checks::StepError;

use super::activation::ActivationDynamics;
use super::attachments::{self, Attachments};
use super::checks::{self, Checkpoint, Snapshot};
use super::config::{ConfigError, MechanicsConfig};
use super::elements::cells::LatticeCells;
use super::elements::fibres::Fibres;
use super::elements::global_volume::GlobalVolume;
use super::elements::links::LinkNetwork;
use super::elements::tendon::Tendon;
use super::elements::{aponeurosis, matrix, ForceElement, StepMatrix};
use super::hill::{HillError, HillFibre};
use super::integrator::Integrator;
use super::joints::JointCoupling;
use super::lattice::Lattice;
use super::state::{FibreState, MuscleState};
use crate::model::MuscleModel;
use crate::spline::{BSplineSolid, FitError};
use nalgebra::Vector3;
use thiserror::Error;

type V3 = Vector3<f64>;

/// Errors building or driving a [`Muscle`].
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, MechanicsError, Muscle};
/// use myolattice::model::{Face, MuscleModel};
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
/// let mut model = MuscleModel::new("block", "posterior", solid);
/// // the insertion must be the other fibre-end face
/// model.insertion = Face::W1;
/// let err = Muscle::new(&model, &MechanicsConfig::default()).unwrap_err();
/// assert!(matches!(err, MechanicsError::AttachmentFaces { origin: Face::U0, insertion: Face::W1 }));
/// assert!(err.to_string().contains("got U0 and W1"));
/// // a bad configuration value comes through as the config error, naming the field
/// model.insertion = Face::U1;
/// let cfg = MechanicsConfig { dt: 0.5, ..Default::default() };
/// let err = Muscle::new(&model, &cfg).unwrap_err();
/// assert!(matches!(&err, MechanicsError::Config(e) if e.field == "dt"));
/// ```
#[derive(Debug, Error)]
pub enum MechanicsError {
    /// A configuration value is out of range.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Hill-model parameters are invalid.
    #[error(transparent)]
    Hill(#[from] HillError),
    /// The collocation operator cannot be built.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// The model's rest volume is not positive.
    #[error("model: rest volume {volume:e} m³ is not positive")]
    RestVolume {
        /// The rest volume (m³).
        volume: f64,
    },
    /// An aponeurosis on a face the mechanics does not support.
    #[error("model: aponeurosis face {face:?}: only the fibre-end faces U0/U1 are supported")]
    AponeurosisFace {
        /// The face (`aponeuroses[]` of the model).
        face: crate::model::Face,
    },
    /// Origin and insertion are not the two fibre-end faces.
    #[error("model: origin and insertion must be the fibre-end faces U0 and U1 (got {origin:?} and {insertion:?})")]
    AttachmentFaces {
        /// The model's origin face.
        origin: crate::model::Face,
        /// The model's insertion face.
        insertion: crate::model::Face,
    },
    /// A cell of the sampling lattice has no positive rest volume.
    #[error(
        "model: the lattice cell at (i,j,k) = {cell:?} has non-positive rest volume {volume:e} m³"
    )]
    CellVolume {
        /// The cell's lattice index.
        cell: [usize; 3],
        /// Its rest volume (m³).
        volume: f64,
    },
    /// A corner of a lattice cell is degenerate (its edges are not independent).
    #[error("model: corner {corner} of the lattice cell at (i,j,k) = {cell:?} is degenerate")]
    DegenerateCorner {
        /// The cell's lattice index.
        cell: [usize; 3],
        /// The corner (bit 0: +u, bit 1: +v, bit 2: +w).
        corner: usize,
    },
    /// An integrator system matrix is not positive definite.
    #[error("model: {system} matrix not positive definite at free point {row}")]
    NotPositiveDefinite {
        /// `system` or `sliding system`.
        system: &'static str,
        /// The free point whose pivot failed.
        row: usize,
    },
    /// A checkpoint of another muscle: its shape differs.
    #[error(
        "checkpoint of {got:?} (points, groups, fibres) does not fit this muscle's {expected:?}"
    )]
    CheckpointShape {
        /// This muscle's points, excitation groups and fibres.
        expected: [usize; 3],
        /// The checkpoint's.
        got: [usize; 3],
    },
    /// Wrong number of group excitations.
    #[error("expected {expected} excitation values (one per group: {names}), got {got}")]
    GroupCount {
        /// Number of groups.
        expected: usize,
        /// Values given.
        got: usize,
        /// Group names.
        names: String,
    },
    /// Unknown group name.
    #[error("no excitation group named `{0}`")]
    UnknownGroup(String),
}

/// A simulated muscle. Build it, set excitations, [`Muscle::step`], read [`Muscle::state`].
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::model::MuscleModel;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::{Matrix3, Vector3};
/// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
/// let model = MuscleModel::new("block", "posterior", solid);
/// let mut m = Muscle::new(&model, &MechanicsConfig::default()).unwrap();
/// m.set_excitation(1.0);
/// for _ in 0..50 {
///     m.step().unwrap();
/// }
/// let s = m.state();
/// assert!(s.fibres.iter().all(|f| f.activation > 0.5));
/// assert!(s.volume_error.abs() < 5e-3);
/// ```
#[derive(Debug, Clone)]
pub struct Muscle {
    model: MuscleModel,
    config: MechanicsConfig,
    lattice: Lattice,
    mass: Vec<f64>,
    attachments: Attachments,
    // force elements
    tissue_links: LinkNetwork,
    aponeuroses: LinkNetwork,
    cells: LatticeCells,
    global_volume: GlobalVolume,
    tendon: Tendon,
    fibres: Fibres,
    integrator: Integrator,
    joints: JointCoupling,
    activation_dynamics: ActivationDynamics,
    // dynamic state
    x: Vec<V3>,
    v: Vec<V3>,
    excitation: Vec<f64>,
    activation: Vec<f64>,
    time: f64,
    steps: u64,
    // per-step geometry and forces
    solid: BSplineSolid,
    /// Every force except the fibre tensions, and its energy
    base_force: Vec<V3>,
    base_energy: f64,
    /// base_force plus the fibre tensions, and all elastic energy
    total_force: Vec<V3>,
    elastic_energy: f64,
    // scratch
    s1: Vec<V3>,
    s2: Vec<V3>,
    snapshot: Snapshot,
    state: MuscleState,
}

impl Muscle {
    /// Builds a muscle at rest from a model and a configuration.
    ///
    /// # Failures
    /// [`MechanicsError`] for an invalid configuration, a model whose origin/insertion are not
    /// the two u faces, a tendon edge not adjacent to the insertion face, or fibres in no group.
    pub fn new(model: &MuscleModel, config: &MechanicsConfig) -> Result<Self, MechanicsError> {
        config.validate()?;
        attachments::check_ends(model, config)?;
        let solid = model.solid.clone();
        let lattice = Lattice::new(&solid)?;
        let frozen_origin = attachments::frozen_origin(config, &lattice);
        let global_volume = GlobalVolume::new(&solid, model, config, frozen_origin)?;
        let rest_volume = global_volume.rest();
        let cell_volume = lattice.cell_volumes(&solid, rest_volume)?;
        let mass: Vec<f64> = cell_volume.iter().map(|c| c * config.density).collect();
        let attachments = Attachments::new(model, config, &lattice)?;

        // the force elements
        let tissue_links = matrix::tissue_links(&lattice, rest_volume, &config.tissue);
        let aponeuroses = aponeurosis::sheets(model, config, &lattice, frozen_origin)?;
        let fibres = Fibres::new(model, config, &solid, &lattice, &cell_volume)?;
        let cells = LatticeCells::new(&lattice, &config.tissue, config.integrator.tangent)?;
        let tendon = Tendon::new(
            config,
            &attachments.driven,
            &lattice.rest_x,
            attachments.line_of_action,
        );

        // their bounds in the step matrix (this order is the order of the matrix's sums)
        let mut step_matrix = StepMatrix::new();
        tissue_links.add_to_step_matrix(&mut step_matrix);
        aponeuroses.add_to_step_matrix(&mut step_matrix);
        fibres.add_to_step_matrix(&mut step_matrix);
        cells.add_to_step_matrix(&mut step_matrix);
        tendon.add_to_step_matrix(&mut step_matrix);
        global_volume.add_to_step_matrix(&mut step_matrix);
        let integrator = Integrator::new(
            config,
            &attachments,
            &mass,
            step_matrix,
            &cells.volume_cells(),
            &lattice.rest_x,
        )?;

        let n = lattice.len();
        let nfib = fibres.len();
        let mut m = Self {
            model: model.clone(),
            config: config.clone(),
            mass,
            joints: JointCoupling::new(config.joints.clone(), attachments.rest_mtl),
            attachments,
            tissue_links,
            aponeuroses,
            cells,
            global_volume,
            tendon,
            excitation: vec![0.0; fibres.group_names().len()],
            fibres,
            integrator,
            activation_dynamics: config.activation,
            x: lattice.rest_x.clone(),
            v: vec![V3::zeros(); n],
            activation: vec![config.activation.min_activation; nfib],
            time: 0.0,
            steps: 0,
            solid,
            base_force: vec![V3::zeros(); n],
            base_energy: 0.0,
            total_force: vec![V3::zeros(); n],
            elastic_energy: 0.0,
            s1: vec![V3::zeros(); n],
            s2: vec![V3::zeros(); n],
            snapshot: Snapshot::new(n),
            state: MuscleState {
                lattice_size: lattice.size,
                degrees: model.solid.degrees(),
                control_points: vec![V3::zeros(); n],
                fibres: vec![FibreState::default(); nfib],
                rest_volume,
                ..Default::default()
            },
            lattice,
        };
        m.reset();
        Ok(m)
    }

    /// Back to rest: rest positions, zero velocity, minimum activation, zero excitation, time 0.
    ///
    /// # Examples
    /// ```
    /// # use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// # use myolattice::model::MuscleModel;
    /// # use myolattice::spline::BSplineSolid;
    /// # use nalgebra::Vector3;
    /// # let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
    /// let rest = m.state().control_points.clone();
    /// m.set_excitation(1.0);
    /// for _ in 0..5 {
    ///     m.step().unwrap();
    /// }
    /// assert_ne!(m.state().control_points, rest);
    /// m.reset();
    /// assert_eq!((m.state().step, m.state().time), (0, 0.0));
    /// assert_eq!(m.state().control_points, rest);
    /// assert_eq!(m.excitations(), [0.0]);
    /// ```
    pub fn reset(&mut self) {
        self.x.copy_from_slice(&self.lattice.rest_x);
        self.v.iter_mut().for_each(|v| *v = V3::zeros());
        self.excitation.iter_mut().for_each(|e| *e = 0.0);
        let a = self.activation_dynamics.min_activation;
        self.activation.iter_mut().for_each(|x| *x = a);
        self.attachments.reset();
        self.integrator.reset(&self.x);
        self.time = 0.0;
        self.steps = 0;
        self.update_geometry();
        self.update_fibre_forces();
        self.update_base_forces();
        self.combine_forces();
        self.fill_state();
    }

    /// The dynamic state now, to go back to with [`Muscle::restore_checkpoint`] (allocates the
    /// checkpoint; [`Muscle::save_checkpoint`] refills one without allocating).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            x: self.x.clone(),
            v: self.v.clone(),
            excitation: self.excitation.clone(),
            activation: self.activation.clone(),
            time: self.time,
            steps: self.steps,
            drive: self.attachments.drive_state(),
        }
    }

    fn checkpoint_shape(&self) -> [usize; 3] {
        [self.x.len(), self.excitation.len(), self.activation.len()]
    }

    /// Copies the dynamic state into `into`, a checkpoint of this muscle; allocates nothing.
    ///
    /// # Failures
    /// [`MechanicsError::CheckpointShape`] if `into` belongs to a muscle of another shape;
    /// `into` is unchanged then.
    pub fn save_checkpoint(&self, into: &mut Checkpoint) -> Result<(), MechanicsError> {
        if into.shape() != self.checkpoint_shape() {
            return Err(MechanicsError::CheckpointShape {
                expected: self.checkpoint_shape(),
                got: into.shape(),
            });
        }
        into.x.copy_from_slice(&self.x);
        into.v.copy_from_slice(&self.v);
        into.excitation.copy_from_slice(&self.excitation);
        into.activation.copy_from_slice(&self.activation);
        into.time = self.time;
        into.steps = self.steps;
        into.drive = self.attachments.drive_state();
        Ok(())
    }

    /// Goes back to `from`, a checkpoint of this muscle: the state is then the one it was
    /// saved with, bit for bit (everything else is recomputed from it). Allocates nothing.
    /// With the default scalar step bound the steps after it repeat the first ones exactly;
    /// with `integrator.tangent: exact_cells` the tangent is refactorised at the restored
    /// positions, so they may differ from the first ones within the tangent's tolerance.
    ///
    /// # Failures
    /// [`MechanicsError::CheckpointShape`] if `from` belongs to a muscle of another shape; the
    /// muscle is unchanged then.
    pub fn restore_checkpoint(&mut self, from: &Checkpoint) -> Result<(), MechanicsError> {
        if from.shape() != self.checkpoint_shape() {
            return Err(MechanicsError::CheckpointShape {
                expected: self.checkpoint_shape(),
                got: from.shape(),
            });
        }
        self.x.copy_from_slice(&from.x);
        self.v.copy_from_slice(&from.v);
        self.excitation.copy_from_slice(&from.excitation);
        self.activation.copy_from_slice(&from.activation);
        self.time = from.time;
        self.steps = from.steps;
        self.attachments.set_drive_state(from.drive);
        // the exact cell tangent (if chosen) is a function of its last refactorisation's
        // positions, not of the state: refactorise it at the restored ones
        self.integrator.reset(&self.x);
        self.update_geometry();
        self.update_fibre_forces();
        self.update_base_forces();
        self.combine_forces();
        self.fill_state();
        Ok(())
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.config.dt
    }
    /// The model.
    pub fn model(&self) -> &MuscleModel {
        &self.model
    }
    /// The configuration.
    pub fn config(&self) -> &MechanicsConfig {
        &self.config
    }
    /// The solid with the current control points.
    pub fn current_solid(&self) -> &BSplineSolid {
        &self.solid
    }
    /// Excitation group names.
    pub fn group_names(&self) -> &[String] {
        self.fibres.group_names()
    }
    /// Number of fibres.
    pub fn fibre_count(&self) -> usize {
        self.fibres.len()
    }
    /// Group of a fibre.
    pub fn fibre_group(&self, fibre: usize) -> usize {
        self.fibres.group(fibre)
    }
    /// (v, w) seed parameters of a fibre.
    pub fn fibre_params(&self, fibre: usize) -> (f64, f64) {
        self.fibres.params(fibre)
    }
    /// The Hill model of a fibre.
    pub fn fibre_model(&self, fibre: usize) -> &HillFibre {
        self.fibres.hill(fibre)
    }
    /// Rest muscle–tendon length (origin-face centroid to tendon-edge centroid, m).
    pub fn rest_muscle_tendon_length(&self) -> f64 {
        self.attachments.rest_mtl
    }
    /// Current excitation per group.
    pub fn excitations(&self) -> &[f64] {
        &self.excitation
    }

    /// Sets every group's excitation. NaN counts as 0; values are clamped to [0, 1].
    pub fn set_excitation(&mut self, e: f64) {
        let e = if e.is_nan() { 0.0 } else { e.clamp(0.0, 1.0) };
        self.excitation.iter_mut().for_each(|x| *x = e);
    }

    /// Sets one excitation per group (same rules as [`Muscle::set_excitation`]).
    ///
    /// # Failures
    /// [`MechanicsError::GroupCount`] for a wrong number of values; nothing changes then.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// use myolattice::model::MuscleModel;
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
    /// // one group by default, named after the region
    /// assert_eq!(m.group_names(), ["posterior"]);
    /// let err = m.set_group_excitations(&[0.5, 0.5]).unwrap_err();
    /// assert_eq!(err.to_string(), "expected 1 excitation values (one per group: posterior), got 2");
    /// assert_eq!(m.excitations(), [0.0]); // unchanged
    /// m.set_group_excitations(&[1.7]).unwrap();
    /// assert_eq!(m.excitations(), [1.0]); // clamped to [0, 1]
    /// ```
    pub fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), MechanicsError> {
        if values.len() != self.excitation.len() {
            return Err(MechanicsError::GroupCount {
                expected: self.excitation.len(),
                got: values.len(),
                names: self.fibres.group_names().join(", "),
            });
        }
        for (x, &e) in self.excitation.iter_mut().zip(values) {
            *x = if e.is_nan() { 0.0 } else { e.clamp(0.0, 1.0) };
        }
        Ok(())
    }

    /// Sets the excitation of a named group.
    ///
    /// # Failures
    /// [`MechanicsError::UnknownGroup`].
    ///
    /// # Examples
    /// ```
    /// # use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// # use myolattice::model::MuscleModel;
    /// # use myolattice::spline::BSplineSolid;
    /// # use nalgebra::Vector3;
    /// # let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
    /// m.set_group_excitation("posterior", 0.25).unwrap();
    /// assert_eq!(m.excitations(), [0.25]);
    /// let err = m.set_group_excitation("anterior", 1.0).unwrap_err();
    /// assert_eq!(err.to_string(), "no excitation group named `anterior`");
    /// ```
    pub fn set_group_excitation(&mut self, name: &str, e: f64) -> Result<(), MechanicsError> {
        let g = self
            .fibres
            .group_names()
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| MechanicsError::UnknownGroup(name.into()))?;
        self.excitation[g] = if e.is_nan() { 0.0 } else { e.clamp(0.0, 1.0) };
        Ok(())
    }

    /// Prescribes the muscle–tendon length (m) from now on (prescribed and tendon modes);
    /// overrides the configured trajectory. Ignored in isometric mode.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{InsertionMode, MechanicsConfig, Muscle};
    /// use myolattice::model::MuscleModel;
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let mut cfg = MechanicsConfig::default();
    /// cfg.insertion.mode = InsertionMode::Prescribed;
    /// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &cfg).unwrap();
    /// let target = m.rest_muscle_tendon_length() - 0.001;
    /// m.set_muscle_tendon_length(target);
    /// for _ in 0..5 {
    ///     m.step().unwrap();
    /// }
    /// // the insertion is driven kinematically: the state reports the prescribed length
    /// assert!((m.state().muscle_tendon_length - target).abs() < 1e-9, "{}", m.state().muscle_tendon_length);
    /// ```
    pub fn set_muscle_tendon_length(&mut self, length: f64) {
        if length.is_finite() {
            self.attachments.set_length(length);
        }
    }

    /// The joints the muscle crosses and its moment-arm model (from the config's `joints`).
    pub fn joints(&self) -> &JointCoupling {
        &self.joints
    }

    /// Prescribes the muscle–tendon length from joint angles (rad, one per configured joint,
    /// in order) through the moment-arm model. Non-finite angles are ignored.
    pub fn set_joint_angles(&mut self, angles: &[f64]) {
        if angles.len() == self.joints.len() && angles.iter().all(|a| a.is_finite()) {
            let l = self.joints.length(angles);
            self.set_muscle_tendon_length(l);
        }
    }

    /// Unit vector from the origin-face centroid to the tendon edge at rest.
    pub fn line_of_action(&self) -> V3 {
        self.attachments.line_of_action
    }

    /// Muscle thickness (m): the distance between the two aponeurosis faces (U0 and U1) along
    /// the U0 face's normal, as an ultrasound probe measures it: from each of five sites of the
    /// U0 mid line v = ½, w = 0.3…0.7, the normal is followed to where it meets the U1 face
    /// (wherever the fibres there came from); the mean of the five distances.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// use myolattice::model::MuscleModel;
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
    /// assert!((m.thickness() - 0.02).abs() < 1e-9);
    /// ```
    pub fn thickness(&self) -> f64 {
        let s = &self.solid;
        let mut sum = 0.0;
        for n in 0..5 {
            let w0 = 0.3 + 0.1 * n as f64;
            let (p0, jac) = s.eval_jacobian(0.0, 0.5, w0);
            let normal = jac.column(1).cross(&jac.column(2)).normalize();
            // Gauss–Newton on the U1 face parameters: the U1 point's offset from p0 must be
            // along the normal
            let (mut v, mut w) = (0.5, w0);
            let mut d = 0.0;
            for _ in 0..8 {
                let (p1, j1) = s.eval_jacobian(1.0, v, w);
                let r = p1 - p0;
                d = r.dot(&normal);
                let perp = r - normal * d;
                let (tv, tw) = (j1.column(1).into_owned(), j1.column(2).into_owned());
                let (tv, tw) = (tv - normal * tv.dot(&normal), tw - normal * tw.dot(&normal));
                let (a, b, c) = (tv.dot(&tv), tv.dot(&tw), tw.dot(&tw));
                let det = a * c - b * b;
                if !det.is_normal() {
                    break;
                }
                let (gv, gw) = (tv.dot(&perp), tw.dot(&perp));
                v = (v - (c * gv - b * gw) / det).clamp(0.0, 1.0);
                w = (w - (a * gw - b * gv) / det).clamp(0.0, 1.0);
            }
            sum += d.abs();
        }
        sum / 5.0
    }

    /// Tendon tension (N): the insertion force along the line of action, positive when the
    /// muscle pulls the insertion towards its origin. Never negative in tendon mode (a slack
    /// tendon carries 0); in isometric and prescribed modes the kinematic drive can push.
    pub fn tension(&self) -> f64 {
        if self.tendon.active() {
            self.tendon.tension()
        } else {
            -self.state.force.dot(&self.attachments.line_of_action)
        }
    }

    /// Joint torques τⱼ = rⱼ(θⱼ)·tension (N·m) at `angles` into `out` (one per joint).
    ///
    /// # Examples
    /// ```
    /// # use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// # use myolattice::model::MuscleModel;
    /// # use myolattice::spline::BSplineSolid;
    /// # use nalgebra::Vector3;
    /// # let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// use myolattice::mechanics::JointConfig;
    /// let ankle = JointConfig { name: "ankle".into(), moment_arm: vec![0.05, 0.01], reference_angle: 0.0, valid_range: None };
    /// let cfg = MechanicsConfig { joints: vec![ankle], ..Default::default() };
    /// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &cfg).unwrap();
    /// m.set_excitation(1.0);
    /// for _ in 0..50 {
    ///     m.step().unwrap();
    /// }
    /// let mut tau = [0.0];
    /// m.joint_torques(&[0.2], &mut tau);
    /// // τ = r(θ)·F with r(0.2) = 0.05 + 0.01·0.2
    /// assert!((tau[0] - 0.052 * m.tension()).abs() <= 1e-12 * tau[0].abs().max(1.0));
    /// assert!(m.tension() > 0.0); // the active muscle pulls its insertion
    /// ```
    pub fn joint_torques(&self, angles: &[f64], out: &mut [f64]) {
        self.joints.torques(angles, self.tension(), out);
    }

    /// How often the integrator's exact cell tangent (`integrator.tangent: exact_cells`) has
    /// been refactorised since the muscle was built; always 0 with the scalar bound.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{MechanicsConfig, Muscle, StepTangent};
    /// use myolattice::model::MuscleModel;
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let mut config = MechanicsConfig::default();
    /// config.integrator.tangent = StepTangent::ExactCells;
    /// let mut m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &config).unwrap();
    /// assert_eq!(m.tangent_refactorisations(), 0); // the build's factorisation is not counted
    /// m.set_excitation(1.0);
    /// for _ in 0..100 {
    ///     m.step().unwrap();
    /// }
    /// assert!(m.state().volume_error.abs() < 5e-3);
    /// // the scalar bound never refactorises
    /// let bound = Muscle::new(m.model(), &MechanicsConfig::default()).unwrap();
    /// assert_eq!(bound.tangent_refactorisations(), 0);
    /// ```
    pub fn tangent_refactorisations(&self) -> u64 {
        self.integrator.refactorisations()
    }

    /// The state after the last step.
    pub fn state(&self) -> &MuscleState {
        &self.state
    }

    /// The current curve of a fibre sampled at `samples` ≥ 2 points.
    ///
    /// # Examples
    /// ```
    /// # use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// # use myolattice::model::MuscleModel;
    /// # use myolattice::spline::BSplineSolid;
    /// # use nalgebra::Vector3;
    /// # let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
    /// let m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
    /// let line = m.fibre_polyline(0, 5);
    /// assert_eq!(line.len(), 5);
    /// // at rest on the box, a fibre runs along u (x) from the U0 face to the U1 face
    /// assert!(line[0].x.abs() < 1e-12 && (line[4].x - 0.02).abs() < 1e-12);
    /// let (v, w) = m.fibre_params(0);
    /// assert!(line.iter().all(|p| (p.y - 0.04 * v).abs() < 1e-12 && (p.z - 0.08 * w).abs() < 1e-12));
    /// ```
    pub fn fibre_polyline(&self, fibre: usize, samples: usize) -> Vec<V3> {
        let (v, w) = self.fibre_params(fibre);
        let s = samples.max(2);
        (0..s)
            .map(|t| self.solid.eval(t as f64 / (s - 1) as f64, v, w))
            .collect()
    }

    /// Advances by one time step.
    ///
    /// # Failures
    /// [`StepError`] on blow-up (NaN, inverted lattice, absurd volume or fibre length); the
    /// muscle is rolled back to its previous state, which stays valid.
    pub fn step(&mut self) -> Result<&MuscleState, StepError> {
        let h = self.config.dt;
        // fibres of a group share excitation and (from rest) activation: integrate once per
        // distinct (activation, excitation) pair of consecutive fibres
        let mut last: Option<(f64, f64, f64)> = None;
        for (f, a) in self.activation.iter_mut().enumerate() {
            let e = self.excitation[self.fibres.group(f)];
            *a = match last {
                Some((a0, e0, a1)) if a0 == *a && e0 == e => a1,
                _ => {
                    let a1 = self.activation_dynamics.step(*a, e, h);
                    last = Some((*a, e, a1));
                    a1
                }
            };
        }
        self.update_fibre_forces();
        self.combine_forces();
        self.snapshot.save(&self.x, &self.v);

        // kinematics of the driven insertion points at t + h
        let (new_offset, driven_velocity) = self.attachments.drive(&self.config, self.time, h);
        self.integrator.solve(
            &self.attachments,
            &self.mass,
            &self.total_force,
            &self.global_volume,
            driven_velocity,
            &mut self.x,
            &mut self.v,
        );
        self.attachments.constrain(
            &self.lattice.rest_x,
            &mut self.x,
            &mut self.v,
            new_offset,
            driven_velocity,
        );
        self.time += h;
        self.steps += 1;

        if let Err(e) = self.check_and_update() {
            self.snapshot.restore(&mut self.x, &mut self.v);
            self.time -= h;
            self.steps -= 1;
            self.update_geometry();
            self.update_fibre_forces();
            self.update_base_forces();
            self.combine_forces();
            self.fill_state();
            return Err(e);
        }
        Ok(&self.state)
    }

    /// The checks after a step, interleaved with the update of geometry and forces they need.
    fn check_and_update(&mut self) -> Result<(), StepError> {
        let step = self.steps;
        checks::finite_motion(step, &self.x, &self.v)?;
        checks::not_inverted(step, self.lattice.size, &self.x)?;
        self.update_geometry();
        let rest = self.global_volume.rest();
        let rel = (self.global_volume.volume() - rest) / rest;
        checks::in_range(step, rel, self.fibres.lengths())?;
        self.update_fibre_forces();
        self.update_base_forces();
        self.combine_forces();
        self.fill_state();
        checks::finite_outputs(step, self.state.force, self.state.potential_energy)
    }

    /// q = B⁻¹ x, V, ∇V, fibre lengths and velocities at the current x, v.
    fn update_geometry(&mut self) {
        self.lattice.to_control_points(
            &self.x,
            &mut self.s1,
            &mut self.s2,
            self.solid.points_mut(),
        );
        self.global_volume.update(
            &self.lattice,
            self.solid.points(),
            &mut self.s1,
            &mut self.s2,
        );
        self.fibres.update_geometry(&self.x, &self.v);
    }

    fn update_fibre_forces(&mut self) {
        self.fibres
            .update_tensions(&self.activation, &mut self.state.fibres);
    }

    /// Every force except the fibre tensions: gravity and mass damping, then the elements in
    /// a fixed order (the order of the sums); and their elastic energy.
    fn update_base_forces(&mut self) {
        let g = V3::from(self.config.gravity);
        let mut energy = 0.0;
        let alpha = self.config.mass_damping;
        for (p, f) in self.base_force.iter_mut().enumerate() {
            // gravity and mass-proportional damping
            *f = (g - self.v[p] * alpha) * self.mass[p];
            energy -= self.mass[p] * g.dot(&self.x[p]);
        }
        let (x, v, force) = (&self.x, &self.v, &mut self.base_force);
        self.tissue_links.add_forces(x, v, force, &mut energy);
        self.aponeuroses.add_forces(x, v, force, &mut energy);
        self.cells.add_forces(x, v, force, &mut energy);
        self.global_volume.add_forces(x, v, force, &mut energy);
        self.tendon
            .set_offset(self.attachments.target_offset(&self.config, self.time));
        self.tendon.add_forces(x, v, force, &mut energy);
        self.base_energy = energy;
    }

    /// total = base + fibre tensions (−F ∂L/∂x through the arc-length quadrature); elastic
    /// energy = base + the fibres' passive energy.
    fn combine_forces(&mut self) {
        self.total_force.copy_from_slice(&self.base_force);
        let mut energy = self.base_energy;
        self.fibres
            .add_forces(&self.x, &self.v, &mut self.total_force, &mut energy);
        self.elastic_energy = energy;
    }

    fn fill_state(&mut self) {
        let s = &mut self.state;
        let rest_volume = self.global_volume.rest();
        let volume = self.global_volume.volume();
        s.step = self.steps;
        s.time = self.time;
        s.control_points.copy_from_slice(self.solid.points());
        s.volume = volume;
        s.volume_error = (volume - rest_volume) / rest_volume;
        s.kinetic_energy = 0.5
            * self
                .v
                .iter()
                .zip(&self.mass)
                .map(|(v, m)| m * v.norm_squared())
                .sum::<f64>();
        s.potential_energy = self.elastic_energy;
        // force on the insertion: what the muscle exerts on its tendon edge
        s.force = if self.tendon.active() {
            self.tendon.pull()
        } else {
            self.attachments.insertion_force(&self.total_force)
        };
        s.muscle_tendon_length = self.attachments.muscle_tendon_length(&self.x);
        self.fibres
            .write_state(&self.x, &self.activation, &self.excitation, &mut s.fibres);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block() -> MuscleModel {
        // a unipennate-like slanted block: fibres along u tilted 25° from the aponeuroses
        let solid =
            BSplineSolid::from_box([5, 4, 6], [3, 3, 3], V3::zeros(), V3::new(1.0, 1.0, 1.0));
        let tilt = 25f64.to_radians();
        let solid = solid.map_points(|p| {
            // u (x) is the fibre direction: thickness 15 mm across, shifted 15/tan along w
            let thick = 0.015;
            V3::new(
                p.x * thick,
                p.y * 0.04,
                p.z * 0.08 + p.x * thick / tilt.tan(),
            )
        });
        MuscleModel::new("block", "posterior", solid)
    }

    #[test]
    fn rest_is_consistent() {
        let m = Muscle::new(&block(), &MechanicsConfig::default()).unwrap();
        let s = m.state();
        let total_mass: f64 = m.mass.iter().sum();
        assert!((total_mass - 1060.0 * s.rest_volume).abs() < 1e-12 * total_mass);
        assert!(s.volume_error.abs() < 1e-14);
        for f in &s.fibres {
            assert!(
                (f.pennation.to_degrees() - 25.0).abs() < 0.5,
                "{}",
                f.pennation.to_degrees()
            );
        }
        // PCSA shares add up: Σ F_max L_opt = σ V0
        let sum: f64 = (0..m.fibre_count())
            .map(|f| {
                let p = m.fibre_model(f).params();
                p.max_isometric_force * p.optimal_length
            })
            .sum();
        assert!((sum - 0.3e6 * s.rest_volume).abs() < 1e-9 * sum);
    }

    #[test]
    fn deterministic() {
        let run = || {
            let mut m = Muscle::new(&block(), &MechanicsConfig::default()).unwrap();
            m.set_excitation(1.0);
            for _ in 0..100 {
                m.step().unwrap();
            }
            m.state().clone()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn groups_take_their_own_excitation() {
        let cfg = MechanicsConfig {
            groups: vec![
                crate::mechanics::GroupConfig {
                    name: "medial".into(),
                    v: [0.0, 0.5],
                    w: [0.0, 1.0],
                },
                crate::mechanics::GroupConfig {
                    name: "lateral".into(),
                    v: [0.5, 1.0],
                    w: [0.0, 1.0],
                },
            ],
            ..Default::default()
        };
        let mut m = Muscle::new(&block(), &cfg).unwrap();
        assert_eq!(
            m.group_names(),
            &["medial".to_string(), "lateral".to_string()]
        );
        assert!(matches!(
            m.set_group_excitations(&[1.0]),
            Err(MechanicsError::GroupCount {
                expected: 2,
                got: 1,
                ..
            })
        ));
        m.set_group_excitations(&[1.0, 0.0]).unwrap();
        for _ in 0..40 {
            m.step().unwrap();
        }
        for (f, st) in m.state().fibres.iter().enumerate() {
            let (v, _) = m.fibre_params(f);
            if v < 0.5 {
                assert!(st.activation > 0.5 && st.excitation == 1.0);
            } else {
                assert!(st.activation < 0.05 && st.excitation == 0.0);
            }
        }
        assert!(m.set_group_excitation("nope", 1.0).is_err());
        m.set_group_excitation("lateral", f64::NAN).unwrap();
        assert_eq!(m.excitations()[1], 0.0);
    }
}
