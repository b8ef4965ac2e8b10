//! Physical parameters of a simulation, SI units throughout.
//!
//! Every field has a default; a YAML file needs only what it changes. See
//! `config/mechanics.yaml` for the documented full set.

use super::activation::ActivationDynamics;
use super::joints::JointConfig;
use crate::spline::Face;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A configuration value out of range.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// let err = MechanicsConfig::from_yaml_str("aponeurosis:\n  thickness: -0.001\n", "m.yaml").unwrap_err();
/// assert_eq!(err.field, "aponeurosis.thickness");
/// assert_eq!(err.value, "-0.001");
/// assert_eq!(err.to_string(), "config field `aponeurosis.thickness` = -0.001: must be finite and > 0");
/// ```
#[derive(Debug, Clone, PartialEq, Error)]
#[error("config field `{field}` = {value}: {requirement}")]
pub struct ConfigError {
    /// Dotted field path, e.g. `aponeurosis.youngs_modulus`.
    pub field: String,
    /// The value as text.
    pub value: String,
    /// What it must satisfy.
    pub requirement: String,
}

/// Passive tissue between the fibres: the matrix (a nearly incompressible neo-Hookean solid
/// integrated per lattice-cell corner) and, for the legacy configuration only, viscoelastic
/// links between neighbouring spatial points.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, TissueConfig};
/// let t = TissueConfig::default();
/// // nearly incompressible matrix: Poisson's ratio ν = (3K − 2μ) / (2(3K + μ)) close to ½
/// let nu = (3.0 * t.bulk_modulus - 2.0 * t.shear_modulus) / (2.0 * (3.0 * t.bulk_modulus + t.shear_modulus));
/// assert!((nu - 0.49975).abs() < 1e-5);
/// // a YAML file changes only what it names; a negative modulus is refused by name
/// let c = MechanicsConfig::from_yaml_str("tissue:\n  shear_modulus: 8000.0\n", "<memory>").unwrap();
/// assert_eq!((c.tissue.shear_modulus, c.tissue.bulk_modulus), (8000.0, t.bulk_modulus));
/// let err = MechanicsConfig::from_yaml_str("tissue:\n  shear_modulus: -1\n", "<memory>").unwrap_err();
/// assert_eq!(err.field, "tissue.shear_modulus");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TissueConfig {
    /// Shear modulus μ (Pa) of the matrix: every cell corner stores
    /// (V₀/8)·μ/2·(J^(−2/3) tr(FᵀF) − 3), F the corner's deformation gradient from its three
    /// cell edges. Isochoric, so it resists shear without carrying load along the fibres
    /// (their own passive curve does). 0 = off.
    pub shear_modulus: f64,
    /// Young's modulus of the legacy link network (Pa); 0 = no links (the default). Each link
    /// family (along u, v, w and the three face diagonals) stores ½E ε² V0 under a uniform
    /// strain ε. Links carry load along the fibres and shunt it into the origin.
    pub youngs_modulus: f64,
    /// Viscous time constant of the links (s): damping c = k · this.
    pub damping_time: f64,
    /// Local bulk modulus (Pa) of each lattice cell: every cell corner stores
    /// ½ K (V₀/8)(J − 1)², J its volume ratio, so a cell resists collapsing or folding while
    /// another bulges (the global volume term alone allows that). 0 = off.
    pub bulk_modulus: f64,
}

impl Default for TissueConfig {
    fn default() -> Self {
        Self {
            // relaxed skeletal muscle: shear-wave elastography gives a few kPa; the issue's
            // finite-element reference used a neo-Hookean matrix of 2–10 kPa (issue 17);
            // Blemker et al. 2005 (J Biomech 38:657) used shear moduli of the same order
            shear_modulus: 5e3,
            youngs_modulus: 0.0,
            damping_time: 5e-3,
            // nearly incompressible: K/μ = 2000 (Poisson's ratio 0.49975)
            bulk_modulus: 1e7,
        }
    }
}

/// Volume preservation F = −k (V − V0) ∇V (the paper's Eq. 5), k = bulk modulus / V0.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// let c = MechanicsConfig::from_yaml_str("volume:\n  enabled: false\n", "<memory>").unwrap();
/// assert!(!c.volume.enabled && c.volume.bulk_modulus == 1e9); // the modulus keeps its default
/// // beyond 1e12 Pa the value is taken for a typo
/// let err = MechanicsConfig::from_yaml_str("volume:\n  bulk_modulus: 1.0e13\n", "<memory>").unwrap_err();
/// assert_eq!(err.field, "volume.bulk_modulus");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VolumeConfig {
    /// On or off.
    pub enabled: bool,
    /// Bulk modulus K (Pa); k = K / V0.
    pub bulk_modulus: f64,
}

impl Default for VolumeConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            bulk_modulus: 1e9,
        }
    }
}

/// The aponeurosis: an elastic membrane on the model's aponeurosis faces.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{AponeurosisConfig, MechanicsConfig};
/// let a = AponeurosisConfig::default();
/// // membrane stiffness E·t (N/m) of the default sheet: 788 MPa × 1 mm
/// assert!((a.youngs_modulus * a.thickness - 788e3).abs() < 1e-6);
/// // an unknown key is refused rather than ignored
/// assert!(MechanicsConfig::from_yaml_str("aponeurosis:\n  thicknes: 0.002\n", "<memory>").is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AponeurosisConfig {
    /// On or off.
    pub enabled: bool,
    /// In-plane Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Sheet thickness (m).
    pub thickness: f64,
    /// Viscous time constant (s).
    pub damping_time: f64,
}

impl Default for AponeurosisConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            // human Achilles tendon / aponeurosis collagen: 788 ± 181 MPa (Magnusson et al.
            // 2003, Acta Physiol Scand 177:185)
            youngs_modulus: 788e6,
            // 1 mm, calibrated on strain: the bundled soleus's aponeuroses then stretch
            // ≈ 1 % along the belly at MVC, the stiff end of the in-vivo range for human
            // triceps surae aponeuroses (1.4 % at 2.6 kN, Magnusson et al. 2003; 5.9 ± 1.6 %
            // at MVC, Muramatsu et al. 2001, J Appl Physiol 90:1671)
            thickness: 1.0e-3,
            damping_time: 2e-3,
        }
    }
}

/// The origin's attachment to bone: the part of the model's origin face (U0 or U1) held fixed,
/// given as ranges of the face's v and w sampling parameters. The rest of the face is free and
/// carries its aponeurosis sheet.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, OriginConfig};
/// let c = MechanicsConfig::from_yaml_str("origin:\n  w: [0.0, 0.5]\n", "<memory>").unwrap();
/// assert!(c.origin.contains(0.3, 0.5) && !c.origin.contains(0.3, 0.6));
/// assert!(OriginConfig::whole_face().contains(1.0, 1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OriginConfig {
    /// Closed range `[from, to]` of v on the origin face that is fixed.
    pub v: [f64; 2],
    /// Closed range `[from, to]` of w on the origin face that is fixed.
    pub w: [f64; 2],
    /// Whether the patch holds only along the line of action and lets its points slide freely
    /// in the face plane (one point stays pinned laterally against rigid drift). Why: a
    /// parallel-fibred block bonded rigidly at both ends cannot narrow as it stretches, so the
    /// incompressible matrix, not the fibres' fPE, carries its passive load (1.02 F_max at
    /// 1.25 L_opt against OpenSim's 0.086). A tendon plate in the Hill limit case holds only
    /// along the fibres. Default false (bone-bonded, the bundled soleus).
    pub sliding: bool,
}

impl Default for OriginConfig {
    fn default() -> Self {
        Self {
            v: [0.0, 1.0],
            // the soleus's deep (anterior) aponeurosis arises from the upper third of the
            // fibula and the soleal line of the tibia (Gray's Anatomy, 41st ed., ch. 83) and runs
            // free within the belly below that: the proximal third of the face is bone-fixed
            w: [0.0, 1.0 / 3.0],
            sliding: false,
        }
    }
}

impl OriginConfig {
    /// The whole face (the legacy rigid origin).
    pub fn whole_face() -> Self {
        Self {
            v: [0.0, 1.0],
            w: [0.0, 1.0],
            sliding: false,
        }
    }

    /// Whether face parameters (v, w) lie in the fixed patch (with a small tolerance).
    pub fn contains(&self, v: f64, w: f64) -> bool {
        const EPS: f64 = 1e-9;
        v >= self.v[0] - EPS && v <= self.v[1] + EPS && w >= self.w[0] - EPS && w <= self.w[1] + EPS
    }
}

/// How the insertion (the tendon edge of the insertion face) is held.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// // modes are written in snake case in a config file
/// let c = MechanicsConfig::from_yaml_str("insertion:\n  mode: tendon\n", "<memory>").unwrap();
/// assert_eq!(c.insertion.mode, InsertionMode::Tendon);
/// assert_eq!(MechanicsConfig::default().insertion.mode, InsertionMode::Isometric);
/// assert!(MechanicsConfig::from_yaml_str("insertion:\n  mode: Tendon\n", "<memory>").is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InsertionMode {
    /// Held at its rest position (isometric).
    Isometric,
    /// Moved along the line of action to follow a muscle–tendon length trajectory.
    Prescribed,
    /// Pulled by a linear tendon spring whose far end follows the muscle–tendon length. The
    /// tendon resists stretch, never compression: shortened beyond what the muscle can follow,
    /// it goes slack (the edge stays guided sideways).
    Tendon,
}

/// How the integrator's step matrix carries the cells' bulk stiffness (`integrator.tangent`).
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, StepTangent};
/// let c = MechanicsConfig::from_yaml_str("integrator:\n  tangent: exact_cells\n", "<memory>").unwrap();
/// assert_eq!(c.integrator.tangent, StepTangent::ExactCells);
/// assert_eq!(MechanicsConfig::default().integrator.tangent, StepTangent::Bound);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepTangent {
    /// One constant, prefactorised scalar band (the same for x, y and z) that bounds every
    /// element's stiffness isotropically, the cells' bulk term included.
    #[default]
    Bound,
    /// A 3n × 3n sparse step matrix with the cells' exact anisotropic Gauss–Newton bulk
    /// tangent Σ (K/8)/det₀ ∇det ∇detᵀ (sparse Cholesky, symbolic factorisation reused),
    /// refactorised only when a corner's gradient has turned by more than a threshold; every
    /// other element keeps its scalar bound (see [`crate::mechanics::integrator`]).
    ExactCells,
}

/// The integrator's options (`integrator:` in the mechanics YAML).
///
/// # Examples
/// ```
/// use myolattice::mechanics::{IntegratorConfig, MechanicsConfig, StepTangent};
/// // the section is optional: its default is the scalar bound
/// let c = MechanicsConfig::from_yaml_str("dt: 0.001\n", "<memory>").unwrap();
/// assert_eq!(c.integrator, IntegratorConfig::default());
/// assert_eq!(c.integrator.tangent, StepTangent::Bound);
/// // unknown keys are refused, naming the section
/// let e = MechanicsConfig::from_yaml_str("integrator: {tangnet: exact_cells}\n", "<memory>").unwrap_err();
/// assert!(e.to_string().contains("tangnet"), "{e}");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorConfig {
    /// How the step matrix carries the cells' bulk stiffness.
    pub tangent: StepTangent,
}

/// Boundary condition at the insertion.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// let yaml = "insertion:\n  mode: prescribed\n  trajectory: [[0.0, 0.0], [0.1, 0.004]]\n";
/// let c = MechanicsConfig::from_yaml_str(yaml, "<memory>").unwrap();
/// assert_eq!(c.insertion.mode, InsertionMode::Prescribed);
/// // linear interpolation between the rows: half way in time, half the change
/// assert!((c.length_change_at(0.05) - 0.002).abs() < 1e-15);
/// // times must increase: the error names the row
/// let bad = "insertion:\n  trajectory: [[0.1, 0.0], [0.1, 0.004]]\n";
/// assert_eq!(MechanicsConfig::from_yaml_str(bad, "<memory>").unwrap_err().field, "insertion.trajectory[1]");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InsertionConfig {
    /// Isometric, prescribed or tendon.
    pub mode: InsertionMode,
    /// Edge of the insertion face where the tendon leaves it (a face adjacent to the insertion face).
    pub tendon_edge: Face,
    /// Tendon stiffness (N/m), tendon mode only.
    pub tendon_stiffness: f64,
    /// Whether the insertion points are held (isometric / prescribed) or pulled (tendon) only
    /// along the line of action and slide freely across it, like [`OriginConfig::sliding`]
    /// (the Hill limit case's end plate). Default false: guided sideways too.
    pub sliding: bool,
    /// Further faces held fixed with the origin face (the bundled soleus: its proximal end W0,
    /// where both aponeuroses converge on the bone). Empty = only the origin face.
    pub fixed_faces: Vec<Face>,
    /// Muscle–tendon length change trajectory as `[time s, change m]` rows, linearly interpolated
    /// (prescribed and tendon modes); empty = hold the rest length.
    pub trajectory: Vec<[f64; 2]>,
}

impl Default for InsertionConfig {
    fn default() -> Self {
        Self {
            mode: InsertionMode::Isometric,
            tendon_edge: Face::W1,
            tendon_stiffness: 2e5,
            sliding: false,
            fixed_faces: Vec::new(),
            trajectory: Vec::new(),
        }
    }
}

/// A group of fibres sharing one excitation, chosen by their (v, w) seed parameters.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// let yaml = "groups:\n  - name: deep\n    w: [0.0, 0.5]\n  - name: superficial\n    w: [0.5, 1.0]\n";
/// let c = MechanicsConfig::from_yaml_str(yaml, "<memory>").unwrap();
/// assert_eq!(c.groups[1].name, "superficial");
/// assert_eq!(c.groups[0].v, [0.0, 1.0]); // an omitted range is the whole unit interval
/// // an empty range is refused, naming the group and the axis
/// let bad = "groups:\n  - name: deep\n    w: [0.5, 0.5]\n";
/// assert_eq!(MechanicsConfig::from_yaml_str(bad, "<memory>").unwrap_err().field, "groups[0].w");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupConfig {
    /// Group name (shown in topics and outputs).
    pub name: String,
    /// Half-open v range `[from, to)` (1 included when `to` = 1).
    #[serde(default = "unit_range")]
    pub v: [f64; 2],
    /// Half-open w range `[from, to)`.
    #[serde(default = "unit_range")]
    pub w: [f64; 2],
}

fn unit_range() -> [f64; 2] {
    [0.0, 1.0]
}

/// Every physical parameter of a simulation.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// let c = MechanicsConfig::from_yaml_str("dt: 0.0005\nvolume:\n  bulk_modulus: 2.0e9\n", "<memory>").unwrap();
/// assert_eq!(c.dt, 0.0005);
/// assert_eq!(c.density, 1060.0);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MechanicsConfig {
    /// Time step (s).
    pub dt: f64,
    /// Muscle density (kg/m³).
    pub density: f64,
    /// Gravity (m/s²) in the model frame; zero = off.
    pub gravity: [f64; 3],
    /// Specific tension (Pa): F_max of a fibre = this × its share of the PCSA.
    pub specific_tension: f64,
    /// Maximum contraction velocity (optimal lengths per second).
    pub max_contraction_velocity: f64,
    /// Fibre damping β (OpenSim `fiber_damping`).
    pub fibre_damping: f64,
    /// Mass-proportional damping rate (1/s).
    pub mass_damping: f64,
    /// Activation dynamics.
    pub activation: ActivationDynamics,
    /// Connective tissue links.
    pub tissue: TissueConfig,
    /// Volume preservation.
    pub volume: VolumeConfig,
    /// Aponeurosis sheet.
    pub aponeurosis: AponeurosisConfig,
    /// The origin's bone attachment (a patch of the origin face).
    pub origin: OriginConfig,
    /// Insertion boundary condition.
    pub insertion: InsertionConfig,
    /// Excitation groups; empty = one group named after the model region.
    pub groups: Vec<GroupConfig>,
    /// Joints the muscle crosses (moment-arm model, see [`super::joints`]); empty = none.
    pub joints: Vec<JointConfig>,
    /// The integrator's options.
    pub integrator: IntegratorConfig,
}

/// Most joints one muscle may cross (the shared-memory frame's torque capacity).
pub const MAX_JOINTS: usize = 8;

impl Default for MechanicsConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            density: 1060.0,
            gravity: [0.0; 3],
            specific_tension: 0.3e6,
            max_contraction_velocity: 10.0,
            fibre_damping: 0.01,
            mass_damping: 20.0,
            activation: ActivationDynamics::default(),
            tissue: TissueConfig::default(),
            volume: VolumeConfig::default(),
            aponeurosis: AponeurosisConfig::default(),
            origin: OriginConfig::default(),
            insertion: InsertionConfig::default(),
            groups: Vec::new(),
            joints: Vec::new(),
            integrator: IntegratorConfig::default(),
        }
    }
}

impl MechanicsConfig {
    /// The configuration of myolattice before issue 17: stiff viscoelastic tissue links
    /// (1 MPa), no matrix shear, a 200 MPa aponeurosis and the whole origin face fixed. Kept
    /// for comparison (benches, validation); its tissue links shunt fibre force into the origin.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::MechanicsConfig;
    /// let old = MechanicsConfig::legacy();
    /// assert_eq!(old.tissue.youngs_modulus, 1e6);
    /// assert_eq!(old.origin.w, [0.0, 1.0]);
    /// ```
    pub fn legacy() -> Self {
        let mut c = Self::default();
        c.tissue.youngs_modulus = 1e6;
        c.tissue.shear_modulus = 0.0;
        c.aponeurosis.youngs_modulus = 200e6;
        c.aponeurosis.thickness = 0.5e-3;
        c.origin = OriginConfig::whole_face();
        c
    }

    /// Parses YAML and validates.
    ///
    /// # Failures
    /// A message naming `origin` and the field.
    pub fn from_yaml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let c: Self = serde_saphyr::from_str(text).map_err(|e| ConfigError {
            field: origin.into(),
            value: String::new(),
            requirement: format!("cannot parse: {e}"),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every value's range.
    ///
    /// # Failures
    /// The first [`ConfigError`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::MechanicsConfig;
    /// assert!(MechanicsConfig::default().validate().is_ok());
    /// let c = MechanicsConfig { gravity: [0.0, f64::NAN, -9.81], ..Default::default() };
    /// let err = c.validate().unwrap_err();
    /// assert_eq!((err.field.as_str(), err.requirement.as_str()), ("gravity[1]", "must be finite"));
    /// ```
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError {
                    field: field.into(),
                    value: v.to_string(),
                    requirement: "must be finite and > 0".into(),
                })
            }
        }
        fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ConfigError {
                    field: field.into(),
                    value: v.to_string(),
                    requirement: "must be finite and >= 0".into(),
                })
            }
        }
        positive("dt", self.dt)?;
        if self.dt > 0.01 {
            return Err(ConfigError {
                field: "dt".into(),
                value: self.dt.to_string(),
                requirement: "must be at most 0.01 s".into(),
            });
        }
        positive("density", self.density)?;
        for (i, g) in self.gravity.iter().enumerate() {
            if !g.is_finite() {
                return Err(ConfigError {
                    field: format!("gravity[{i}]"),
                    value: g.to_string(),
                    requirement: "must be finite".into(),
                });
            }
        }
        positive("specific_tension", self.specific_tension)?;
        positive("max_contraction_velocity", self.max_contraction_velocity)?;
        non_negative("fibre_damping", self.fibre_damping)?;
        non_negative("mass_damping", self.mass_damping)?;
        self.activation.validate().map_err(|e| ConfigError {
            field: "activation".into(),
            value: String::new(),
            requirement: e.to_string(),
        })?;
        // Upper bounds far above any tissue (bone is ~2e10 Pa, water's bulk modulus 2.2e9 Pa):
        // beyond them the numbers are typos, and the integrator's conditioning is lost.
        fn at_most(field: &str, v: f64, max: f64) -> Result<(), ConfigError> {
            if v <= max {
                Ok(())
            } else {
                Err(ConfigError {
                    field: field.into(),
                    value: v.to_string(),
                    requirement: format!("must be at most {max:e} (physically implausible)"),
                })
            }
        }
        at_most("tissue.youngs_modulus", self.tissue.youngs_modulus, 1e10)?;
        at_most("volume.bulk_modulus", self.volume.bulk_modulus, 1e12)?;
        at_most("tissue.bulk_modulus", self.tissue.bulk_modulus, 1e12)?;
        at_most(
            "aponeurosis.youngs_modulus",
            self.aponeurosis.youngs_modulus,
            1e11,
        )?;
        at_most(
            "insertion.tendon_stiffness",
            self.insertion.tendon_stiffness,
            1e9,
        )?;
        at_most("specific_tension", self.specific_tension, 1e7)?;
        non_negative("tissue.youngs_modulus", self.tissue.youngs_modulus)?;
        non_negative("tissue.shear_modulus", self.tissue.shear_modulus)?;
        at_most("tissue.shear_modulus", self.tissue.shear_modulus, 1e9)?;
        non_negative("tissue.damping_time", self.tissue.damping_time)?;
        non_negative("tissue.bulk_modulus", self.tissue.bulk_modulus)?;
        positive("volume.bulk_modulus", self.volume.bulk_modulus)?;
        positive(
            "aponeurosis.youngs_modulus",
            self.aponeurosis.youngs_modulus,
        )?;
        positive("aponeurosis.thickness", self.aponeurosis.thickness)?;
        non_negative("aponeurosis.damping_time", self.aponeurosis.damping_time)?;
        positive(
            "insertion.tendon_stiffness",
            self.insertion.tendon_stiffness,
        )?;
        for (i, f) in self.insertion.fixed_faces.iter().enumerate() {
            if f.axis() == 0 || *f == self.insertion.tendon_edge {
                return Err(ConfigError {
                    field: format!("insertion.fixed_faces[{i}]"),
                    value: format!("{f:?}"),
                    requirement: "must be a V or W face other than the tendon edge".into(),
                });
            }
        }
        for (name, r) in [("v", self.origin.v), ("w", self.origin.w)] {
            if !(r[0] >= 0.0 && r[1] <= 1.0 && r[0] <= r[1]) {
                return Err(ConfigError {
                    field: format!("origin.{name}"),
                    value: format!("{r:?}"),
                    requirement: "must satisfy 0 <= from <= to <= 1".into(),
                });
            }
        }
        for (i, row) in self.insertion.trajectory.iter().enumerate() {
            if !row.iter().all(|v| v.is_finite())
                || (i > 0 && row[0] <= self.insertion.trajectory[i - 1][0])
            {
                return Err(ConfigError {
                    field: format!("insertion.trajectory[{i}]"),
                    value: format!("{row:?}"),
                    requirement: "rows must be finite with strictly increasing times".into(),
                });
            }
        }
        for (i, g) in self.groups.iter().enumerate() {
            for (name, r) in [("v", g.v), ("w", g.w)] {
                if !(r[0] >= 0.0 && r[1] <= 1.0 && r[0] < r[1]) {
                    return Err(ConfigError {
                        field: format!("groups[{i}].{name}"),
                        value: format!("{r:?}"),
                        requirement: "must satisfy 0 <= from < to <= 1".into(),
                    });
                }
            }
            if g.name.is_empty() {
                return Err(ConfigError {
                    field: format!("groups[{i}].name"),
                    value: String::new(),
                    requirement: "must not be empty".into(),
                });
            }
        }
        if self.joints.len() > MAX_JOINTS {
            return Err(ConfigError {
                field: "joints".into(),
                value: format!("{} joints", self.joints.len()),
                requirement: format!("at most {MAX_JOINTS} joints per muscle"),
            });
        }
        for (i, j) in self.joints.iter().enumerate() {
            let bad = |name: &str, value: String, requirement: &str| ConfigError {
                field: format!("joints[{i}].{name}"),
                value,
                requirement: requirement.into(),
            };
            if j.name.is_empty() || j.name.len() > 31 || j.name.contains('\0') {
                return Err(bad(
                    "name",
                    format!("{:?}", j.name),
                    "must be 1 to 31 bytes without NUL",
                ));
            }
            if self.joints[..i].iter().any(|o| o.name == j.name) {
                return Err(bad("name", j.name.clone(), "must be unique"));
            }
            if let Some([lo, hi]) = j.valid_range {
                if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -100.0 && hi <= 100.0) {
                    return Err(bad(
                        "valid_range",
                        format!("[{lo}, {hi}]"),
                        "must be [min, max] in rad, finite, min < max, within [-100, 100]",
                    ));
                }
            }
            if j.moment_arm.is_empty() || j.moment_arm.len() > 8 {
                return Err(bad(
                    "moment_arm",
                    format!("{:?}", j.moment_arm),
                    "must hold 1 to 8 polynomial coefficients",
                ));
            }
            for (n, c) in j.moment_arm.iter().enumerate() {
                if !c.is_finite() || c.abs() > 1.0 {
                    return Err(bad(
                        &format!("moment_arm[{n}]"),
                        c.to_string(),
                        "must be finite with |c| <= 1 m per rad^n",
                    ));
                }
            }
            if !j.reference_angle.is_finite() || j.reference_angle.abs() > 10.0 {
                return Err(bad(
                    "reference_angle",
                    j.reference_angle.to_string(),
                    "must be finite, within ±10 rad",
                ));
            }
        }
        Ok(())
    }

    /// Muscle–tendon length change at time `t` from the trajectory (0 when empty).
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::MechanicsConfig;
    /// let mut c = MechanicsConfig::default();
    /// assert_eq!(c.length_change_at(1.0), 0.0); // no trajectory: the rest length
    /// c.insertion.trajectory = vec![[0.1, 0.0], [0.3, -0.01]];
    /// // held before the first row and after the last, linear between
    /// assert_eq!(c.length_change_at(0.0), 0.0);
    /// assert!((c.length_change_at(0.25) + 0.0075).abs() < 1e-15);
    /// assert_eq!(c.length_change_at(9.0), -0.01);
    /// ```
    pub fn length_change_at(&self, t: f64) -> f64 {
        let tr = &self.insertion.trajectory;
        match tr.len() {
            0 => 0.0,
            // (NaN t: the first row, not an index underflow)
            _ if t.is_nan() || t <= tr[0][0] => tr[0][1],
            _ if t >= tr[tr.len() - 1][0] => tr[tr.len() - 1][1],
            _ => {
                let i = tr.partition_point(|r| r[0] <= t);
                let (a, b) = (tr[i - 1], tr[i]);
                let x = a[1] + (b[1] - a[1]) * (t - a[0]) / (b[0] - a[0]);
                if x.is_finite() {
                    x
                } else {
                    // rows far apart overflowed a difference (inf·0 = NaN): interpolate with
                    // halved differences, which cannot overflow
                    let s = (0.5 * t - 0.5 * a[0]) / (0.5 * b[0] - 0.5 * a[0]);
                    (a[1] * (1.0 - s) + b[1] * s).clamp(a[1].min(b[1]), a[1].max(b[1]))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_file_equals_defaults() {
        let text = include_str!("../../config/mechanics.yaml");
        let c = MechanicsConfig::from_yaml_str(text, "config/mechanics.yaml").unwrap();
        assert_eq!(c, MechanicsConfig::default());
    }

    #[test]
    fn errors_name_the_field() {
        let e = MechanicsConfig::from_yaml_str("aponeurosis:\n  thickness: -1\n", "x").unwrap_err();
        assert_eq!(e.field, "aponeurosis.thickness");
        let e = MechanicsConfig::from_yaml_str("insertion:\n  trajectory: [[0, 0], [0, 1]]\n", "x")
            .unwrap_err();
        assert_eq!(e.field, "insertion.trajectory[1]");
        let e = MechanicsConfig::from_yaml_str("bogus: 1\n", "x").unwrap_err();
        assert!(e.requirement.contains("bogus"), "{e}");
        let e = MechanicsConfig::from_yaml_str(
            "joints:\n  - {name: ankle, moment_arm: [0.05]}\n  - {name: ankle, moment_arm: [0.02]}\n",
            "x",
        )
        .unwrap_err();
        assert_eq!(e.field, "joints[1].name");
        let e = MechanicsConfig::from_yaml_str(
            "joints:\n  - {name: knee, moment_arm: [0.05, .nan]}\n",
            "x",
        )
        .unwrap_err();
        assert_eq!(e.field, "joints[0].moment_arm[1]");
        let e = MechanicsConfig::from_yaml_str(
            "joints:\n  - {name: knee, moment_arm: [0.05], valid_range: [0.5, -0.5]}\n",
            "x",
        )
        .unwrap_err();
        assert_eq!(e.field, "joints[0].valid_range");
        let ok = MechanicsConfig::from_yaml_str(
            "joints:\n  - {name: knee, moment_arm: [0.05], valid_range: [-0.6, 0.4]}\n",
            "x",
        )
        .unwrap();
        assert_eq!(ok.joints[0].valid_range, Some([-0.6, 0.4]));
        let e =
            MechanicsConfig::from_yaml_str("tissue:\n  youngs_modulus: 1.0e15\n", "x").unwrap_err();
        assert_eq!(e.field, "tissue.youngs_modulus");
        assert!(e.requirement.contains("implausible"), "{e}");
        for bad in ["-1.0", "1.0e13", ".nan"] {
            let e =
                MechanicsConfig::from_yaml_str(&format!("tissue:\n  bulk_modulus: {bad}\n"), "x")
                    .unwrap_err();
            assert_eq!(e.field, "tissue.bulk_modulus", "{bad}");
        }
        let off = MechanicsConfig::from_yaml_str("tissue:\n  bulk_modulus: 0.0\n", "x").unwrap();
        assert_eq!(off.tissue.bulk_modulus, 0.0);
    }

    #[test]
    fn trajectory_interpolates() {
        let mut c = MechanicsConfig::default();
        c.insertion.trajectory = vec![[0.0, 0.0], [1.0, 0.01]];
        assert!((c.length_change_at(0.5) - 0.005).abs() < 1e-15);
        assert_eq!(c.length_change_at(2.0), 0.01);
    }

    #[test]
    fn trajectory_spanning_the_f64_range_interpolates_finitely() {
        // Found while writing the fuzz checks (fuzz/regressions/mechanics_config/
        // trajectory_overflow.yaml): the differences of these valid rows overflowed and
        // length_change_at(0) was NaN.
        let text = "insertion:\n  trajectory: [[-1.0e308, -1.0e308], [1.0e308, 1.0e308]]\n";
        let c = MechanicsConfig::from_yaml_str(text, "x").unwrap();
        assert_eq!(c.length_change_at(0.0), 0.0);
        assert!((c.length_change_at(-0.5e308) / -0.5e308 - 1.0).abs() < 1e-15);
        for t in [1e307, f64::MAX, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert!(c.length_change_at(t).is_finite(), "t = {t}");
        }
        assert_eq!(c.length_change_at(f64::NAN), -1.0e308);
    }
}
