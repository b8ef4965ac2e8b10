//! The node's view of a simulated muscle, behind one small trait.
//!
//! [`MuscleBackend`] is what the node loop calls; [`load_backend`] is the one
//! place that builds the real [`crate::mechanics::Muscle`]. A
//! [`SyntheticMuscle`] (box lattice, first-order activation, force ∝ activation)
//! exists for unit tests of the node plumbing and for `myolattice node
//! --synthetic`; it is not a muscle model.

use crate::interfaces::myolattice::ModelInfo;
use crate::mechanics::{FibreState, MuscleState};
use crate::model::MuscleModel;
use nalgebra::Vector3;

/// Static facts about the simulated model, for `model_info` and the status line.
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
pub trait MuscleBackend: Send {
    /// Simulation time step (s).
    fn dt(&self) -> f64;
    /// Excitation group names.
    fn group_names(&self) -> &[String];
    /// Excitation group of each fibre.
    fn fibre_group(&self, fibre: usize) -> usize;
    /// Sets one excitation per group (values already in [0, 1]).
    fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), String>;
    /// Advances one step. On error the state is unchanged or reset; never NaN.
    fn step(&mut self) -> Result<(), String>;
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
    fn joints(&self) -> Option<&crate::mechanics::JointCoupling> {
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

/// Builds a [`ModelInfo`] message (header left default) from a backend.
pub fn model_info(b: &dyn MuscleBackend, state_rate: f64, marker_rate: f64) -> ModelInfo {
    model_info_from(
        b.info(),
        b.state(),
        b.group_names(),
        |f| b.fibre_group(f),
        b.dt(),
        state_rate,
        marker_rate,
    )
}

/// Builds a [`ModelInfo`] message (header left default) from its parts: the static facts,
/// a state (for sizes, degrees and the fibre count), the group names, the group of each
/// fibre and the time step. [`model_info`] and offline recorders share it, so a bag's
/// `model_info` is the node's.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::backend::{model_info, model_info_from, MuscleBackend, SyntheticMuscle};
/// let m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
/// let parts = model_info_from(m.info(), m.state(), m.group_names(), |f| m.fibre_group(f), m.dt(), 1000.0, 10.0);
/// assert_eq!(parts, model_info(&m, 1000.0, 10.0));
/// assert_eq!(parts.dt, 1e-3);
/// ```
pub fn model_info_from(
    info: BackendInfo,
    s: &MuscleState,
    group_names: &[String],
    fibre_group: impl Fn(usize) -> usize,
    dt: f64,
    state_rate: f64,
    marker_rate: f64,
) -> ModelInfo {
    let u32_of = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let [ku, kv, kw] = info.knots;
    ModelInfo {
        header: Default::default(),
        name: info.name,
        format_version: info.format_version,
        source: info.source,
        sizes: s.lattice_size.map(u32_of),
        degrees: s.degrees.map(u32_of),
        knots_u: ku,
        knots_v: kv,
        knots_w: kw,
        group_names: group_names.to_vec(),
        fibre_group: (0..s.fibres.len())
            .map(|i| u32_of(fibre_group(i)))
            .collect(),
        aponeuroses: info.aponeuroses,
        rest_volume: info.rest_volume,
        rest_muscle_tendon_length: info.rest_muscle_tendon_length,
        dt,
        state_rate,
        marker_rate,
    }
}

/// Where the node's muscle comes from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BackendSpec {
    /// Model file (`None`: the bundled soleus).
    pub model: Option<std::path::PathBuf>,
    /// Mechanics config file (YAML), `None`: defaults.
    pub config: Option<std::path::PathBuf>,
    /// Use the [`SyntheticMuscle`] instead of the mechanics.
    pub synthetic: bool,
}

/// Errors building a backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The model could not be loaded.
    #[error("model: {0}")]
    Model(String),
    /// The mechanics config could not be loaded.
    #[error("mechanics config {path}: {reason}")]
    Config {
        /// File.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
    /// The muscle could not be built.
    #[error("muscle: {0}")]
    Muscle(String),
}

/// Builds the node's muscle. This is the single switch between the real
/// mechanics and the synthetic stand-in.
pub fn load_backend(spec: &BackendSpec) -> Result<Box<dyn MuscleBackend>, BackendError> {
    let (model, source) = match &spec.model {
        Some(p) => (
            {
                super::files::check_regular_file(p, super::files::MAX_INPUT_BYTES)
                    .map_err(|e| BackendError::Model(format!("{}: {e}", p.display())))?;
                MuscleModel::load(p).map_err(|e| BackendError::Model(e.to_string()))?
            },
            p.display().to_string(),
        ),
        None => (MuscleModel::bundled_soleus(), "bundled:soleus".to_string()),
    };
    if spec.synthetic {
        return Ok(Box::new(SyntheticMuscle::from_model(model, source, 1e-3)));
    }
    super::real::build(model, source, spec.config.as_deref())
}

/// Synthetic stand-in muscle: the model's rest lattice, one fibre per lattice
/// column, first-order activation (τ 15 ms up, 60 ms down) and a force of
/// `f_max · mean activation` along the model's long axis. For tests of the node
/// plumbing only.
#[derive(Debug, Clone)]
pub struct SyntheticMuscle {
    model: MuscleModel,
    source: String,
    dt: f64,
    groups: Vec<String>,
    fibre_group: Vec<usize>,
    excitation: Vec<f64>,
    rest_points: Vec<Vector3<f64>>,
    rest_volume: f64,
    state: MuscleState,
    /// Maximum force (N).
    pub f_max: f64,
}

impl SyntheticMuscle {
    /// Builds the stand-in from a model.
    pub fn from_model(model: MuscleModel, source: String, dt: f64) -> Self {
        let size = model.solid.size();
        let points = model.solid.points().to_vec();
        let rest_volume = model.solid.volume();
        let n_fibres = (size[1] * size[2]).max(1);
        let groups = vec!["anterior".to_string(), "posterior".to_string()];
        let fibre_group = (0..n_fibres)
            .map(|f| usize::from(f >= n_fibres / 2))
            .collect();
        let mut s = Self {
            model,
            source,
            dt,
            groups,
            fibre_group,
            excitation: vec![0.0; 2],
            rest_points: points,
            rest_volume,
            state: MuscleState::default(),
            f_max: 3000.0,
        };
        s.reset();
        s
    }
}

fn column_length(size: [usize; 3], f: usize, pts: &[Vector3<f64>]) -> f64 {
    let [nu, nv, _] = size;
    let (j, k) = (f % nv.max(1), f / nv.max(1));
    let idx = |i: usize| i + nu * (j + nv * k);
    (1..nu)
        .map(|i| (pts[idx(i)] - pts[idx(i - 1)]).norm())
        .sum()
}

impl MuscleBackend for SyntheticMuscle {
    fn dt(&self) -> f64 {
        self.dt
    }
    fn group_names(&self) -> &[String] {
        &self.groups
    }
    fn fibre_group(&self, fibre: usize) -> usize {
        self.fibre_group.get(fibre).copied().unwrap_or(0)
    }
    fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), String> {
        if values.len() != self.groups.len() {
            return Err(format!(
                "{} values for {} groups",
                values.len(),
                self.groups.len()
            ));
        }
        for (e, v) in self.excitation.iter_mut().zip(values) {
            *e = v.clamp(0.0, 1.0);
        }
        Ok(())
    }
    fn step(&mut self) -> Result<(), String> {
        let dt = self.dt;
        let mut sum_a = 0.0;
        let n = self.state.fibres.len();
        for (f, fs) in self.state.fibres.iter_mut().enumerate() {
            let e = self.excitation[self.fibre_group[f]];
            let tau = if e > fs.activation { 0.015 } else { 0.060 };
            fs.excitation = e;
            fs.activation += (e - fs.activation) * (dt / tau).min(1.0);
            sum_a += fs.activation;
        }
        let a = if n > 0 { sum_a / n as f64 } else { 0.0 };
        // Shorten up to 10 % along u with activation, keeping the u = 0 face fixed.
        let [nu, _, _] = self.state.lattice_size;
        let c0 = self.rest_points[0];
        for (idx, (p, r)) in self
            .state
            .control_points
            .iter_mut()
            .zip(&self.rest_points)
            .enumerate()
        {
            let i = idx % nu.max(1);
            let s = 1.0 - 0.1 * a * (i as f64 / (nu.max(2) - 1) as f64);
            *p = c0 + (r - c0) * s;
        }
        let size = self.state.lattice_size;
        let f_max = self.f_max;
        let (pts, fibres) = (&self.state.control_points, &mut self.state.fibres);
        for (f, fs) in fibres.iter_mut().enumerate() {
            let len = column_length(size, f, pts);
            let old = fs.length;
            fs.length = len;
            fs.velocity = (len - old) / dt;
            fs.pennation = 0.5 + 0.1 * fs.activation;
            fs.active_force = f_max * fs.activation / n.max(1) as f64;
            fs.passive_force = 0.0;
        }
        let axis = (self.rest_points[self.rest_points.len() - 1] - c0)
            .try_normalize(1e-12)
            .unwrap_or(Vector3::z());
        self.state.force = -axis * (self.f_max * a);
        self.state.step += 1;
        self.state.time = self.state.step as f64 * dt;
        self.state.volume = self.rest_volume;
        self.state.volume_error = 0.0;
        Ok(())
    }
    fn state(&self) -> &MuscleState {
        &self.state
    }
    fn reset(&mut self) {
        let size = self.model.solid.size();
        let n_fibres = self.fibre_group.len();
        self.excitation.iter_mut().for_each(|e| *e = 0.0);
        self.state = MuscleState {
            step: 0,
            time: 0.0,
            lattice_size: size,
            degrees: self.model.solid.degrees(),
            control_points: self.rest_points.clone(),
            fibres: vec![FibreState::default(); n_fibres],
            force: Vector3::zeros(),
            muscle_tendon_length: (self.rest_points[self.rest_points.len() - 1]
                - self.rest_points[0])
                .norm(),
            volume: self.rest_volume,
            rest_volume: self.rest_volume,
            volume_error: 0.0,
            kinetic_energy: 0.0,
            potential_energy: 0.0,
        };
        for f in 0..n_fibres {
            self.state.fibres[f].length = column_length(size, f, &self.rest_points);
            self.state.fibres[f].pennation = 0.5;
        }
    }
    fn fibre_polyline(&self, fibre: usize, samples: usize, out: &mut Vec<Vector3<f64>>) {
        out.clear();
        let [nu, nv, _] = self.state.lattice_size;
        let (j, k) = (fibre % nv.max(1), fibre / nv.max(1));
        let _ = samples;
        for i in 0..nu {
            if let Some(p) = self.state.control_points.get(i + nu * (j + nv * k)) {
                out.push(*p);
            }
        }
    }
    fn info(&self) -> BackendInfo {
        let k = self.model.solid.knots();
        BackendInfo {
            name: format!("{} (synthetic)", self.model.name),
            format_version: crate::io::model::FORMAT_VERSION.to_string(),
            source: self.source.clone(),
            knots: [
                k[0].knots().to_vec(),
                k[1].knots().to_vec(),
                k[2].knots().to_vec(),
            ],
            aponeuroses: self
                .model
                .aponeuroses
                .iter()
                .map(|f| format!("{f:?}"))
                .collect(),
            rest_volume: self.rest_volume,
            rest_muscle_tendon_length: (self.rest_points[self.rest_points.len() - 1]
                - self.rest_points[0])
                .norm(),
            model_hash: 0x5e17_e71c,
        }
    }
    fn model(&self) -> Option<&MuscleModel> {
        Some(&self.model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_force_rises_with_excitation() {
        let mut m =
            SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled".into(), 1e-3);
        m.step().unwrap();
        assert_eq!(m.state().force.norm(), 0.0);
        m.set_group_excitations(&[1.0, 1.0]).unwrap();
        for _ in 0..100 {
            m.step().unwrap();
        }
        assert!(m.state().force.norm() > 2000.0);
        assert!(m
            .state()
            .fibres
            .iter()
            .all(|f| f.activation > 0.9 && f.length.is_finite()));
        let info = model_info(&m, 1000.0, 10.0);
        assert_eq!(info.fibre_group.len(), m.state().fibres.len());
        m.reset();
        assert_eq!(m.state().step, 0);
    }
}
