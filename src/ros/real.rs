//! Adapter from [`crate::mechanics::Muscle`] to [`MuscleBackend`]: the only file
//! that calls the mechanics API.

use super::backend::{BackendError, BackendInfo, MuscleBackend};
use crate::interfaces::myolattice::ModelInfo;
use crate::mechanics::{MechanicsConfig, Muscle, MuscleState};
use crate::model::MuscleModel;
use nalgebra::Vector3;
use std::path::Path;

/// The real muscle behind the node.
pub struct RealMuscle {
    muscle: Muscle,
    info: BackendInfo,
    /// The last saved good state (see [`MuscleBackend::save_good`]).
    saved: Option<Box<Muscle>>,
}

/// Builds the real muscle from a model and an optional mechanics config file (YAML).
pub fn build(
    model: MuscleModel,
    source: String,
    config: Option<&Path>,
) -> Result<Box<dyn MuscleBackend>, BackendError> {
    let config = match config {
        None => MechanicsConfig::default(),
        Some(p) => {
            let text = super::files::read_text(p).map_err(|e| BackendError::Config {
                path: p.to_path_buf(),
                reason: e.to_string(),
            })?;
            MechanicsConfig::from_yaml_str(&text, &p.display().to_string()).map_err(|e| {
                BackendError::Config {
                    path: p.to_path_buf(),
                    reason: e.to_string(),
                }
            })?
        }
    };
    let muscle = Muscle::new(&model, &config).map_err(|e| BackendError::Muscle(e.to_string()))?;
    let info = backend_info(&model, &muscle, source);
    Ok(Box::new(RealMuscle {
        muscle,
        info,
        saved: None,
    }))
}

/// The static facts of a real muscle built from `model` (`source`: its file path, or
/// `bundled:soleus`).
fn backend_info(model: &MuscleModel, muscle: &Muscle, source: String) -> BackendInfo {
    let k = model.solid.knots();
    BackendInfo {
        name: model.name.clone(),
        format_version: crate::io::model::FORMAT_VERSION.to_string(),
        source,
        knots: [
            k[0].knots().to_vec(),
            k[1].knots().to_vec(),
            k[2].knots().to_vec(),
        ],
        aponeuroses: model.aponeuroses.iter().map(|f| format!("{f:?}")).collect(),
        rest_volume: muscle.state().rest_volume,
        rest_muscle_tendon_length: muscle.rest_muscle_tendon_length(),
        model_hash: crate::shm::fnv1a64(model.to_yaml_string().as_bytes()),
    }
}

/// The `model_info` message the node would publish for `muscle` (built from `model`, with
/// `source` its file path or `bundled:soleus`), header left default. Used by offline runs
/// (`simulate --bag`) so their bags carry the same message as the node's latched topic.
///
/// The muscle should be at rest (as right after [`Muscle::new`]): sizes, degrees and fibre
/// count are read from its state.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::model::MuscleModel;
/// let model = MuscleModel::bundled_soleus();
/// let muscle = Muscle::new(&model, &MechanicsConfig::default()).unwrap();
/// let info = myolattice::ros::model_info_of(&model, &muscle, "bundled:soleus".into(), 1000.0, 0.0);
/// let [_, nv, nw] = model.solid.size();
/// assert_eq!(info.fibre_group.len(), nv * nw); // one fibre per (v, w) column
/// assert_eq!(info.source, "bundled:soleus");
/// ```
pub fn model_info_of(
    model: &MuscleModel,
    muscle: &Muscle,
    source: String,
    state_rate: f64,
    marker_rate: f64,
) -> ModelInfo {
    let info = backend_info(model, muscle, source);
    super::backend::model_info_from(
        info,
        muscle.state(),
        muscle.group_names(),
        |f| muscle.fibre_group(f),
        muscle.dt(),
        state_rate,
        marker_rate,
    )
}

impl MuscleBackend for RealMuscle {
    fn dt(&self) -> f64 {
        self.muscle.dt()
    }
    fn group_names(&self) -> &[String] {
        self.muscle.group_names()
    }
    fn fibre_group(&self, fibre: usize) -> usize {
        self.muscle.fibre_group(fibre)
    }
    fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), String> {
        self.muscle
            .set_group_excitations(values)
            .map_err(|e| e.to_string())
    }
    fn step(&mut self) -> Result<(), String> {
        self.muscle.step().map(|_| ()).map_err(|e| e.to_string())
    }
    fn state(&self) -> &MuscleState {
        self.muscle.state()
    }
    fn reset(&mut self) {
        self.muscle.reset()
    }
    fn joints(&self) -> Option<&crate::mechanics::JointCoupling> {
        Some(self.muscle.joints())
    }
    fn set_muscle_tendon_length(&mut self, length: f64) {
        self.muscle.set_muscle_tendon_length(length)
    }
    fn tension(&self) -> f64 {
        self.muscle.tension()
    }
    fn fibre_polyline(&self, fibre: usize, samples: usize, out: &mut Vec<Vector3<f64>>) {
        out.clear();
        if fibre < self.muscle.fibre_count() {
            out.extend(self.muscle.fibre_polyline(fibre, samples));
        }
    }
    fn info(&self) -> BackendInfo {
        self.info.clone()
    }
    fn model(&self) -> Option<&MuscleModel> {
        Some(self.muscle.model())
    }
    fn save_good(&mut self) {
        match &mut self.saved {
            Some(s) => (**s).clone_from(&self.muscle),
            None => self.saved = Some(Box::new(self.muscle.clone())),
        }
    }
    fn restore_good(&mut self) -> bool {
        match &self.saved {
            Some(s) => {
                self.muscle.clone_from(s);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offline_model_info_is_the_nodes() {
        let model = MuscleModel::bundled_soleus();
        let backend = build(model.clone(), "bundled:soleus".into(), None).unwrap();
        let node = super::super::backend::model_info(&*backend, 1000.0, 0.0);
        let muscle = Muscle::new(&model, &MechanicsConfig::default()).unwrap();
        let offline = model_info_of(&model, &muscle, "bundled:soleus".into(), 1000.0, 0.0);
        assert_eq!(offline, node);
        assert_eq!(
            offline.fibre_group.len(),
            model.solid.size()[1] * model.solid.size()[2]
        );
    }
}
