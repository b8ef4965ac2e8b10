//! The JSON exchanged with `scripts/opensim_muscle.py`, which builds the OpenSim 4.6
//! equivalent of a muscle (one `DeGrooteFregly2016Muscle` on a slider joint) and runs the
//! same protocols on it.

use serde::{Deserialize, Serialize};

use super::protocol::MuscleSummary;

/// Tag of a request.
pub const REQUEST_FORMAT: &str = "myolattice-opensim-request";
/// Tag of a result.
pub const RESULT_FORMAT: &str = "myolattice-opensim-result";

/// The lumped muscle's parameters, OpenSim property names, SI units, angles in radians.
///
/// # Examples
///
/// ```
/// # let muscle = myolattice::validate::LumpedMuscle {
/// #     max_isometric_force: 3000.0, optimal_fiber_length: 0.04, pennation_angle_at_optimal: 0.3,
/// #     tendon_slack_length: 0.2, max_contraction_velocity: 10.0, activation_time_constant: 0.015,
/// #     deactivation_time_constant: 0.06, activation_dynamics_smoothing: 0.1, fiber_damping: 0.01,
/// #     passive_fiber_strain_at_one_norm_force: 0.6, active_force_width_scale: 1.0,
/// #     tendon_stiffness: None,
/// # };
/// // The JSON keys are the OpenSim property names; a rigid tendon is `null`.
/// let json = serde_json::to_value(&muscle).unwrap();
/// assert_eq!(json["max_isometric_force"], 3000.0);
/// assert!(json["tendon_stiffness"].is_null());
/// let back: myolattice::validate::LumpedMuscle = serde_json::from_value(json).unwrap();
/// assert_eq!(back, muscle);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LumpedMuscle {
    /// F_max (N).
    pub max_isometric_force: f64,
    /// L_opt (m).
    pub optimal_fiber_length: f64,
    /// α_opt (rad).
    pub pennation_angle_at_optimal: f64,
    /// Tendon slack length (m).
    pub tendon_slack_length: f64,
    /// v_max (L_opt/s).
    pub max_contraction_velocity: f64,
    /// τa (s).
    pub activation_time_constant: f64,
    /// τd (s).
    pub deactivation_time_constant: f64,
    /// b of the activation switch.
    pub activation_dynamics_smoothing: f64,
    /// β.
    pub fiber_damping: f64,
    /// e0 of the passive curve.
    pub passive_fiber_strain_at_one_norm_force: f64,
    /// Width scale of the active curve.
    pub active_force_width_scale: f64,
    /// Linear-equivalent tendon stiffness (N/m); `None` = rigid tendon.
    pub tendon_stiffness: Option<f64>,
}

impl LumpedMuscle {
    /// The OpenSim equivalent of a summarised muscle, rigid tendon unless `tendon_stiffness`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{MechanicsConfig, Muscle};
    /// use myolattice::validate::{parallel_block, LumpedMuscle, MuscleSummary, PennationMeasure};
    /// let m = Muscle::new(&parallel_block(0.04, 0.02, 0.02), &MechanicsConfig::default()).unwrap();
    /// let s = MuscleSummary::of(&m, PennationMeasure::Axis);
    /// let l = LumpedMuscle::of(&s, None);
    /// assert_eq!(l.max_isometric_force, s.max_isometric_force);
    /// assert!((l.tendon_slack_length - (s.rest_length - 0.04)).abs() < 1e-9);
    /// ```
    pub fn of(s: &MuscleSummary, tendon_stiffness: Option<f64>) -> Self {
        Self {
            max_isometric_force: s.max_isometric_force,
            optimal_fiber_length: s.optimal_length,
            pennation_angle_at_optimal: s.pennation,
            tendon_slack_length: s.tendon_slack_length,
            max_contraction_velocity: s.max_contraction_velocity,
            activation_time_constant: s.activation.tau_activation,
            deactivation_time_constant: s.activation.tau_deactivation,
            activation_dynamics_smoothing: s.activation.smoothing_b,
            fiber_damping: s.fibre_damping,
            passive_fiber_strain_at_one_norm_force: s.curves.passive_strain_at_one_norm_force,
            active_force_width_scale: s.curves.active_force_width_scale,
            tendon_stiffness,
        }
    }
}

/// Isometric protocol: every length × every activation.
///
/// # Examples
///
/// ```
/// use myolattice::validate::IsometricSpec;
/// let spec = IsometricSpec { lengths: vec![0.23, 0.24, 0.25], activations: vec![0.0, 1.0] };
/// let rows = spec.lengths.len() * spec.activations.len(); // the script returns one row each
/// assert_eq!(rows, 6);
/// let back: IsometricSpec = serde_json::from_str(&serde_json::to_string(&spec).unwrap()).unwrap();
/// assert_eq!(back, spec);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IsometricSpec {
    /// Muscle–tendon lengths (m).
    pub lengths: Vec<f64>,
    /// Activations.
    pub activations: Vec<f64>,
}

/// Isokinetic protocol at one length.
///
/// # Examples
///
/// ```
/// use myolattice::validate::IsokineticSpec;
/// // Shortening velocities are negative (m/s of muscle–tendon length).
/// let spec = IsokineticSpec { length: 0.24, activation: 1.0, velocities: vec![-0.1, 0.0, 0.05] };
/// let json = serde_json::to_string(&spec).unwrap();
/// assert!(json.contains("\"velocities\":[-0.1,0.0,0.05]"));
/// assert_eq!(serde_json::from_str::<IsokineticSpec>(&json).unwrap(), spec);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IsokineticSpec {
    /// Muscle–tendon length (m).
    pub length: f64,
    /// Activation.
    pub activation: f64,
    /// Muscle–tendon velocities (m/s).
    pub velocities: Vec<f64>,
}

/// Excitation step at a locked length.
///
/// # Examples
///
/// ```
/// use myolattice::validate::StepSpec;
/// let spec = StepSpec { length: 0.24, dt: 1e-3, duration: 0.3, initial_activation: 0.01, excitation: 1.0 };
/// // The script integrates duration / dt fixed steps.
/// assert_eq!((spec.duration / spec.dt).round() as usize, 300);
/// let json = serde_json::to_string(&spec).unwrap();
/// assert_eq!(serde_json::from_str::<StepSpec>(&json).unwrap(), spec);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepSpec {
    /// Muscle–tendon length (m).
    pub length: f64,
    /// Fixed integration step (s).
    pub dt: f64,
    /// Duration (s).
    pub duration: f64,
    /// Activation at t = 0.
    pub initial_activation: f64,
    /// Excitation from t = 0.
    pub excitation: f64,
}

/// One muscle and the protocols to run on it.
///
/// # Examples
///
/// ```
/// use myolattice::validate::{Case, IsometricSpec, OpensimRequest, REQUEST_FORMAT};
/// # let muscle = myolattice::validate::LumpedMuscle {
/// #     max_isometric_force: 3000.0, optimal_fiber_length: 0.04, pennation_angle_at_optimal: 0.3,
/// #     tendon_slack_length: 0.2, max_contraction_velocity: 10.0, activation_time_constant: 0.015,
/// #     deactivation_time_constant: 0.06, activation_dynamics_smoothing: 0.1, fiber_damping: 0.01,
/// #     passive_fiber_strain_at_one_norm_force: 0.6, active_force_width_scale: 1.0,
/// #     tendon_stiffness: None,
/// # };
/// let case = Case {
///     name: "block".into(),
///     muscle,
///     rest_length: 0.24,
///     isometric: Some(IsometricSpec { lengths: vec![0.24], activations: vec![1.0] }),
///     isokinetic: None,
///     step: None,
/// };
/// let req = OpensimRequest::new(vec![case.clone()]);
/// let json = serde_json::to_value(&req).unwrap();
/// assert_eq!(json["format"], REQUEST_FORMAT);
/// assert!(json["cases"][0]["step"].is_null()); // protocols not asked for are null
/// let back: OpensimRequest = serde_json::from_value(json).unwrap();
/// assert_eq!(back.cases, vec![case]);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Case name (echoed in the result).
    pub name: String,
    /// The muscle.
    pub muscle: LumpedMuscle,
    /// Rest muscle–tendon length of the myolattice muscle (m), for reference.
    pub rest_length: f64,
    /// Isometric protocol.
    pub isometric: Option<IsometricSpec>,
    /// Isokinetic protocol.
    pub isokinetic: Option<IsokineticSpec>,
    /// Excitation step.
    pub step: Option<StepSpec>,
}

/// A request to the OpenSim script.
///
/// # Examples
/// ```
/// use myolattice::validate::OpensimRequest;
/// let r = OpensimRequest::new(vec![]);
/// let text = serde_json::to_string(&r).unwrap();
/// assert!(text.contains("myolattice-opensim-request"));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpensimRequest {
    /// [`REQUEST_FORMAT`].
    pub format: String,
    /// 1.
    pub version: u32,
    /// The cases.
    pub cases: Vec<Case>,
}

impl OpensimRequest {
    /// A version-1 request of `cases`.
    pub fn new(cases: Vec<Case>) -> Self {
        Self {
            format: REQUEST_FORMAT.into(),
            version: 1,
            cases,
        }
    }
}

/// One OpenSim evaluation.
///
/// # Examples
///
/// ```
/// use myolattice::validate::OpensimPoint;
/// // Isometric rows may omit `velocity`: it defaults to 0.
/// let json = r#"{"length":0.24,"activation":1.0,"tendon_force":2900.0,"active_fiber_force":3000.0,
///     "passive_fiber_force":0.0,"fiber_length":0.04,"fiber_velocity":0.0,"pennation":0.3}"#;
/// let p: OpensimPoint = serde_json::from_str(json).unwrap();
/// assert_eq!(p.velocity, 0.0);
/// let back: OpensimPoint = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
/// assert_eq!(back, p);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OpensimPoint {
    /// Muscle–tendon length (m).
    pub length: f64,
    /// Activation.
    pub activation: f64,
    /// Tendon force (N).
    pub tendon_force: f64,
    /// Active fibre force along the fibre (N).
    pub active_fiber_force: f64,
    /// Passive fibre force along the fibre (N).
    pub passive_fiber_force: f64,
    /// Fibre length (m).
    pub fiber_length: f64,
    /// Fibre velocity (m/s).
    pub fiber_velocity: f64,
    /// Pennation (rad).
    pub pennation: f64,
    /// Muscle–tendon velocity (m/s), isokinetic rows only.
    #[serde(default)]
    pub velocity: f64,
}

/// An OpenSim time series (one entry per step, t = 0 first).
///
/// # Examples
///
/// ```
/// use myolattice::validate::{rise_time, OpensimSeries};
/// // A first-order rise with τ = 20 ms: 10–90 % in τ ln 9.
/// let time: Vec<f64> = (0..=300).map(|i| i as f64 * 1e-3).collect();
/// let tendon_force: Vec<f64> = time.iter().map(|t| 1000.0 * (1.0 - (-t / 0.02).exp())).collect();
/// let s = OpensimSeries { time, tendon_force, ..Default::default() };
/// let r = rise_time(&s.time, &s.tendon_force, 0.1, 0.9).unwrap();
/// assert!((r - 0.02 * 9f64.ln()).abs() < 1e-3);
/// let back: OpensimSeries = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
/// // JSON keeps each value to the last bit or so (serde_json's default float parser).
/// assert_eq!(back.time.len(), s.time.len());
/// for (a, b) in back.tendon_force.iter().zip(&s.tendon_force) {
///     assert!((a - b).abs() <= 1e-15 * b.abs());
/// }
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OpensimSeries {
    /// Time (s).
    pub time: Vec<f64>,
    /// Tendon force (N).
    pub tendon_force: Vec<f64>,
    /// Activation.
    pub activation: Vec<f64>,
    /// Fibre length (m).
    pub fiber_length: Vec<f64>,
    /// Pennation (rad).
    pub pennation: Vec<f64>,
    /// Active fibre force (N).
    pub active_fiber_force: Vec<f64>,
    /// Passive fibre force (N).
    pub passive_fiber_force: Vec<f64>,
    /// Integrator used.
    #[serde(default)]
    pub integrator: String,
}

/// Results of one case.
///
/// # Examples
///
/// ```
/// use myolattice::validate::CaseResult;
/// # let pt = |length: f64, activation: f64| myolattice::validate::OpensimPoint {
/// #     length, activation, tendon_force: 1000.0 * activation, active_fiber_force: 0.0,
/// #     passive_fiber_force: 0.0, fiber_length: 0.04, fiber_velocity: 0.0, pennation: 0.3, velocity: 0.0,
/// # };
/// let r = CaseResult {
///     name: "block".into(),
///     isometric: vec![pt(0.24, 0.0), pt(0.24, 1.0), pt(0.25, 1.0)],
///     ..Default::default()
/// };
/// // Rows are found by the requested values, not by position.
/// assert_eq!(r.isometric_at(0.25, 1.0).unwrap().length, 0.25);
/// assert_eq!(r.isometric_at(0.24, 0.0).unwrap().tendon_force, 0.0);
/// assert!(r.isometric_at(0.26, 1.0).is_none());
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// Case name.
    pub name: String,
    /// e0 of the compliant tendon, if any.
    #[serde(default)]
    pub tendon_strain_at_one_norm_force: Option<f64>,
    /// Isometric rows, lengths × activations in request order.
    #[serde(default)]
    pub isometric: Vec<OpensimPoint>,
    /// Isokinetic rows.
    #[serde(default)]
    pub isokinetic: Vec<OpensimPoint>,
    /// Step response.
    #[serde(default)]
    pub step: Option<OpensimSeries>,
}

impl CaseResult {
    /// The isometric row at `length` and `activation` (the requested values, to 1e-12).
    pub fn isometric_at(&self, length: f64, activation: f64) -> Option<&OpensimPoint> {
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        self.isometric
            .iter()
            .find(|p| near(p.length, length) && near(p.activation, activation))
    }
}

/// What the OpenSim script returns.
///
/// # Examples
///
/// ```
/// use myolattice::validate::{OpensimResult, RESULT_FORMAT};
/// let json = format!(
///     r#"{{"format":"{RESULT_FORMAT}","version":1,"opensim_version":"4.6",
///         "cases":[{{"name":"block"}},{{"name":"soleus","tendon_strain_at_one_norm_force":0.049}}]}}"#
/// );
/// let r: OpensimResult = serde_json::from_str(&json).unwrap();
/// // Missing protocols default to empty; cases are looked up by name.
/// assert!(r.case("block").unwrap().isometric.is_empty());
/// assert_eq!(r.case("soleus").unwrap().tendon_strain_at_one_norm_force, Some(0.049));
/// assert!(r.case("gastrocnemius").is_none());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpensimResult {
    /// [`RESULT_FORMAT`].
    pub format: String,
    /// 1.
    pub version: u32,
    /// `opensim.__version__`.
    pub opensim_version: String,
    /// One per case, in request order.
    pub cases: Vec<CaseResult>,
}

impl OpensimResult {
    /// The case named `name`.
    pub fn case(&self, name: &str) -> Option<&CaseResult> {
        self.cases.iter().find(|c| c.name == name)
    }
}
