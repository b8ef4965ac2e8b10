//! Adapter from [`crate::mechanics::Muscle`] to [`MuscleBackend`]: the only file of the node
//! that calls the mechanics API. The node builds and steps its muscles, evaluates their joint
//! torques and starts its stepping threads through the functions here; the kinematic input
//! ([`super::kinematics`]) evaluates the [`JointCoupling`] this adapter hands it.

use super::backend::{BackendInfo, BackendStepError, MuscleBackend};
use super::factory::BackendError;
use crate::interfaces::myolattice::ModelInfo;
use crate::mechanics::{
    Checkpoint, JointCoupling, MechanicsConfig, Muscle, MuscleState, Stepper, StepperError,
};
use crate::model::MuscleModel;
use nalgebra::Vector3;
use std::path::Path;

/// The real muscle behind the node.
pub(crate) struct RealMuscle {
    muscle: Muscle,
    info: BackendInfo,
    /// The last saved good state (see [`MuscleBackend::save_good`]), in buffers made at
    /// start-up so that saving it allocates nothing.
    saved: Checkpoint,
    /// Whether `saved` holds a state yet.
    has_saved: bool,
}

/// Builds the real muscle from a model and an optional mechanics config file (YAML).
pub(crate) fn build(
    model: MuscleModel,
    source: String,
    config: Option<&Path>,
) -> Result<RealMuscle, BackendError> {
    let config = match config {
        None => MechanicsConfig::default(),
        Some(p) => {
            let text = super::files::read_text(p).map_err(|source| BackendError::ConfigFile {
                path: p.to_path_buf(),
                source,
            })?;
            MechanicsConfig::from_yaml_str(&text, &p.display().to_string()).map_err(|source| {
                BackendError::Config {
                    path: p.to_path_buf(),
                    source,
                }
            })?
        }
    };
    let muscle = Muscle::new(&model, &config).map_err(|e| BackendError::Muscle {
        model: model.name.clone(),
        origin: source.clone(),
        source: e,
    })?;
    let info = backend_info(&model, &muscle, source);
    let saved = muscle.checkpoint();
    Ok(RealMuscle {
        muscle,
        info,
        saved,
        has_saved: false,
    })
}

/// The joint coupling the node's kinematic input evaluates for `b`: the backend's joints, or
/// none (the muscle–tendon length then stays at the rest length).
pub(crate) fn coupling_of(b: &dyn MuscleBackend) -> JointCoupling {
    b.joints()
        .cloned()
        .unwrap_or_else(|| JointCoupling::new(Vec::new(), b.info().rest_muscle_tendon_length))
}

/// The muscle–tendon length (m) of `coupling` at its joints' reference angles.
pub(crate) fn reference_length(coupling: &JointCoupling) -> f64 {
    coupling.length(&coupling.reference_angles().collect::<Vec<_>>())
}

/// Joint torques (N·m) of a tendon `tension` (N) at `angles` into `out` (one per joint);
/// non-finite results become 0. Allocates nothing.
pub(crate) fn joint_torques(
    coupling: &JointCoupling,
    angles: &[f64],
    tension: f64,
    out: &mut [f64],
) {
    coupling.torques(angles, tension, out);
    if !out.iter().all(|t| t.is_finite()) {
        out.iter_mut().for_each(|t| *t = 0.0);
    }
}

/// The pool that steps `items` muscles on `threads` threads (0: one per core).
pub(crate) fn stepper(threads: usize, items: usize) -> Result<Stepper, StepperError> {
    Stepper::for_items(threads, items)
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
    super::model_info::model_info_from(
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
    fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), BackendStepError> {
        self.muscle
            .set_group_excitations(values)
            .map_err(BackendStepError::Excitation)
    }
    fn step(&mut self) -> Result<(), BackendStepError> {
        self.muscle
            .step()
            .map(|_| ())
            .map_err(BackendStepError::Step)
    }
    fn state(&self) -> &MuscleState {
        self.muscle.state()
    }
    fn reset(&mut self) {
        self.muscle.reset()
    }
    fn joints(&self) -> Option<&JointCoupling> {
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
        // the checkpoint was made from this muscle, so its shape always fits
        self.has_saved = self.muscle.save_checkpoint(&mut self.saved).is_ok();
    }
    fn restore_good(&mut self) -> bool {
        self.has_saved && self.muscle.restore_checkpoint(&self.saved).is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::error_chain;

    #[test]
    fn offline_model_info_is_the_nodes() {
        let model = MuscleModel::bundled_soleus();
        let backend = build(model.clone(), "bundled:soleus".into(), None).unwrap();
        let node = super::super::model_info::model_info(&backend, 1000.0, 0.0);
        let muscle = Muscle::new(&model, &MechanicsConfig::default()).unwrap();
        let offline = model_info_of(&model, &muscle, "bundled:soleus".into(), 1000.0, 0.0);
        assert_eq!(offline, node);
        assert_eq!(
            offline.fibre_group.len(),
            model.solid.size()[1] * model.solid.size()[2]
        );
    }

    #[test]
    fn wrong_group_count_keeps_the_mechanics_error() {
        use std::error::Error as _;
        let mut b = build(MuscleModel::bundled_soleus(), "bundled:soleus".into(), None).unwrap();
        let n = b.group_names().len();
        let e = b.set_group_excitations(&vec![0.5; n + 1]).unwrap_err();
        assert!(matches!(e, BackendStepError::Excitation(_)), "{e:?}");
        let src = e.source().unwrap().to_string();
        assert!(
            src.contains(&format!("expected {n} excitation values")),
            "{src}"
        );
        assert!(src.contains(&format!("got {}", n + 1)), "{src}");
    }

    fn block() -> MuscleModel {
        let solid = crate::spline::BSplineSolid::from_box(
            [4, 4, 5],
            [3, 3, 3],
            Vector3::zeros(),
            Vector3::new(0.02, 0.04, 0.08),
        );
        MuscleModel::new("block", "posterior", solid)
    }

    fn muscle_error(model: MuscleModel) -> (BackendError, String) {
        let e = build(model, "test.yaml".into(), None).err().unwrap();
        let c = error_chain(&e);
        (e, c)
    }

    #[test]
    fn wrong_attachment_faces_are_named() {
        let mut m = block();
        m.origin = crate::model::Face::V0;
        let (e, c) = muscle_error(m);
        let BackendError::Muscle { source, .. } = &e else {
            panic!("{e:?}")
        };
        assert!(matches!(
            source,
            crate::mechanics::MechanicsError::AttachmentFaces {
                origin: crate::model::Face::V0,
                ..
            }
        ));
        assert!(
            c.starts_with(
                "cannot build the muscle of model 'block' (test.yaml): model: origin and insertion"
            ),
            "{c}"
        );
        assert!(c.contains("got V0 and U1"), "{c}");
    }

    #[test]
    fn unsupported_aponeurosis_face_is_named() {
        let mut m = block();
        m.aponeuroses = vec![crate::model::Face::W1];
        let (e, c) = muscle_error(m);
        assert!(
            matches!(
                &e,
                BackendError::Muscle {
                    source: crate::mechanics::MechanicsError::AponeurosisFace {
                        face: crate::model::Face::W1
                    },
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(c.contains("aponeurosis face W1"), "{c}");
    }

    #[test]
    fn mechanics_model_errors_name_the_cell_corner_and_system() {
        use crate::mechanics::MechanicsError as M;
        let e = M::CellVolume {
            cell: [1, 2, 3],
            volume: -1e-9,
        };
        assert!(e.to_string().contains("(i,j,k) = [1, 2, 3]"), "{e}");
        assert!(e.to_string().contains("-1e-9"), "{e}");
        let e = M::DegenerateCorner {
            cell: [0, 1, 0],
            corner: 5,
        };
        assert!(e
            .to_string()
            .contains("corner 5 of the lattice cell at (i,j,k) = [0, 1, 0]"));
        let e = M::NotPositiveDefinite {
            system: "sliding system",
            row: 17,
        };
        assert_eq!(
            e.to_string(),
            "model: sliding system matrix not positive definite at free point 17"
        );
        assert!(M::RestVolume { volume: 0.0 }
            .to_string()
            .contains("rest volume 0e0"));
    }
}
