//! Builds the node's muscle from its files: the single switch between the real mechanics
//! (the private `real` adapter) and the synthetic stand-in ([`super::synthetic`]).

use super::backend::MuscleBackend;
use super::synthetic::SyntheticMuscle;
use crate::mechanics::{ConfigError, MechanicsError};
use crate::model::{ModelError, MuscleModel};
use std::path::PathBuf;

/// Where the node's muscle comes from.
///
/// # Examples
/// ```
/// use myolattice::ros::{load_backend, BackendSpec};
/// let spec = BackendSpec { synthetic: true, ..Default::default() };
/// let b = load_backend(&spec).unwrap();
/// assert_eq!(b.info().source, "bundled:soleus");
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BackendSpec {
    /// Model file (`None`: the bundled soleus).
    pub model: Option<PathBuf>,
    /// Mechanics config file (YAML), `None`: defaults.
    pub config: Option<PathBuf>,
    /// Use the [`SyntheticMuscle`] instead of the mechanics.
    pub synthetic: bool,
}

/// Errors building a backend. Each names the file (or model) and keeps the cause as its
/// [`std::error::Error::source`].
///
/// # Examples
/// ```
/// use myolattice::ros::{load_backend, BackendError, BackendSpec};
/// let spec = BackendSpec { model: Some("/nonexistent/m.yaml".into()), ..Default::default() };
/// let e = load_backend(&spec).err().unwrap();
/// assert!(matches!(e, BackendError::ModelFile { .. }));
/// assert_eq!(e.to_string(), "model file /nonexistent/m.yaml");
/// assert!(std::error::Error::source(&e).is_some());
/// ```
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The model file is missing, not a regular file or too large.
    #[error("model file {}", path.display())]
    ModelFile {
        /// File.
        path: PathBuf,
        /// Why it cannot be read.
        #[source]
        source: std::io::Error,
    },
    /// The model file does not hold a valid model.
    #[error("model {}", path.display())]
    Model {
        /// File.
        path: PathBuf,
        /// What is wrong with it (file, field, index).
        #[source]
        source: ModelError,
    },
    /// The mechanics config file cannot be read.
    #[error("mechanics config file {}", path.display())]
    ConfigFile {
        /// File.
        path: PathBuf,
        /// Why it cannot be read.
        #[source]
        source: std::io::Error,
    },
    /// The mechanics config file has an invalid value.
    #[error("mechanics config {}", path.display())]
    Config {
        /// File.
        path: PathBuf,
        /// The field and what it must satisfy.
        #[source]
        source: ConfigError,
    },
    /// The mechanics cannot build a muscle from this model and config.
    #[error("cannot build the muscle of model '{model}' ({origin})")]
    Muscle {
        /// Model name.
        model: String,
        /// Its file path, or `bundled:soleus`.
        origin: String,
        /// Why.
        #[source]
        source: MechanicsError,
    },
    /// One muscle of a muscles file could not be built.
    #[error("muscle '{name}'")]
    Named {
        /// Its name in the muscles file.
        name: String,
        /// Why.
        #[source]
        source: Box<BackendError>,
    },
}

/// Builds the node's muscle: the model file (or the bundled soleus), then the real mechanics
/// with the config file (or defaults), or the [`SyntheticMuscle`] when `spec.synthetic`.
///
/// # Failures
/// [`BackendError`] naming the file that cannot be read or holds a bad value.
///
/// # Examples
/// ```
/// use myolattice::ros::{load_backend, BackendSpec};
/// let b = load_backend(&BackendSpec::default()).unwrap();
/// assert_eq!(b.dt(), myolattice::mechanics::MechanicsConfig::default().dt);
/// ```
pub fn load_backend(spec: &BackendSpec) -> Result<Box<dyn MuscleBackend>, BackendError> {
    let (model, source) = match &spec.model {
        Some(p) => {
            super::files::check_regular_file(p, super::files::MAX_INPUT_BYTES).map_err(
                |source| BackendError::ModelFile {
                    path: p.clone(),
                    source,
                },
            )?;
            let model = MuscleModel::load(p).map_err(|source| BackendError::Model {
                path: p.clone(),
                source,
            })?;
            (model, p.display().to_string())
        }
        None => (MuscleModel::bundled_soleus(), "bundled:soleus".to_string()),
    };
    if spec.synthetic {
        return Ok(Box::new(SyntheticMuscle::from_model(model, source, 1e-3)));
    }
    Ok(Box::new(super::real::build(
        model,
        source,
        spec.config.as_deref(),
    )?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::error_chain;
    use std::error::Error as _;

    #[test]
    fn missing_model_file_names_the_file_and_keeps_the_os_error() {
        let spec = BackendSpec {
            model: Some("/nonexistent/m.yaml".into()),
            ..Default::default()
        };
        let e = load_backend(&spec).err().unwrap();
        assert!(matches!(e, BackendError::ModelFile { .. }), "{e:?}");
        assert!(e.to_string().contains("/nonexistent/m.yaml"));
        let io = e
            .source()
            .unwrap()
            .downcast_ref::<std::io::Error>()
            .unwrap();
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }

    #[test]
    fn bad_model_names_file_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.yaml");
        let text = MuscleModel::bundled_soleus()
            .to_yaml_string()
            .replacen("name:", "name: [", 1);
        std::fs::write(&p, text).unwrap();
        let e = load_backend(&BackendSpec {
            model: Some(p.clone()),
            ..Default::default()
        })
        .err()
        .unwrap();
        assert!(matches!(e, BackendError::Model { .. }), "{e:?}");
        assert!(e.to_string().contains("m.yaml"));
        assert!(e.source().unwrap().downcast_ref::<ModelError>().is_some());
    }

    #[test]
    fn bad_config_names_file_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("mech.yaml");
        std::fs::write(&p, "dt: -1.0\n").unwrap();
        let e = load_backend(&BackendSpec {
            config: Some(p.clone()),
            ..Default::default()
        })
        .err()
        .unwrap();
        assert!(matches!(e, BackendError::Config { .. }), "{e:?}");
        assert!(e.to_string().contains("mech.yaml"));
        let c = e.source().unwrap().downcast_ref::<ConfigError>().unwrap();
        assert_eq!(c.field, "dt");
        assert!(error_chain(&e).contains("`dt`"), "{}", error_chain(&e));
        let missing = load_backend(&BackendSpec {
            config: Some(dir.path().join("none.yaml")),
            ..Default::default()
        })
        .err()
        .unwrap();
        assert!(matches!(missing, BackendError::ConfigFile { .. }));
        assert!(missing.to_string().contains("none.yaml"));
        assert!(missing.source().unwrap().is::<std::io::Error>());
    }

    #[test]
    fn named_muscle_wraps_its_cause() {
        let inner = BackendError::ModelFile {
            path: "x.yaml".into(),
            source: std::io::Error::from(std::io::ErrorKind::NotFound),
        };
        let e = BackendError::Named {
            name: "soleus".into(),
            source: Box::new(inner),
        };
        assert_eq!(e.to_string(), "muscle 'soleus'");
        assert!(error_chain(&e).starts_with("muscle 'soleus': model file x.yaml: "));
    }
}
