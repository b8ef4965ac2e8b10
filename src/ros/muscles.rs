//! The muscles file of a node that simulates several muscles (`myolattice node --muscles FILE`).
//!
//! ```yaml
//! format: myolattice-muscles
//! version: 1
//! threads: 0                 # stepping threads; 0 = min(available cores, number of muscles)
//! muscles:
//!   - name: soleus           # ROS name token: prefixes the muscle's topics
//!     model: bundled:soleus  # or a model file, relative to this file
//!     mechanics: soleus.mechanics.yaml   # optional, relative to this file
//! ```
//!
//! # Examples
//! ```
//! use myolattice::ros::muscles::MusclesFile;
//! let text = "format: myolattice-muscles\nversion: 1\nmuscles:\n  - {name: soleus, model: bundled:soleus}\n  - {name: twin, model: bundled:soleus, mechanics: tendon.yaml}\n";
//! let f = MusclesFile::from_yaml_str(text, std::path::Path::new("/cfg/limb.yaml")).unwrap();
//! assert_eq!(f.muscles.len(), 2);
//! assert_eq!(f.muscles[1].backend.config.as_deref(), Some(std::path::Path::new("/cfg/tendon.yaml")));
//! assert!(f.muscles[0].backend.model.is_none()); // the bundled soleus
//! ```

use super::factory::BackendSpec;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// `format` tag of a muscles file.
pub const MUSCLES_FORMAT: &str = "myolattice-muscles";

/// A muscles file could not be used.
///
/// # Examples
/// ```
/// use myolattice::ros::muscles::{MusclesFile, MusclesFileError};
/// use std::path::Path;
/// let text = "format: myolattice-muscles\nversion: 1\nmuscles:\n  - {name: soleus}\n  - {name: soleus}\n";
/// let e: MusclesFileError = MusclesFile::from_yaml_str(text, Path::new("limb.yaml")).unwrap_err();
/// // the file, the field with its index, and what is wrong
/// assert_eq!((e.file.as_str(), e.field.as_str()), ("limb.yaml", "muscles[1].name"));
/// assert_eq!(e.to_string(), "muscles file limb.yaml: muscles[1].name: \"soleus\" is used twice");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("muscles file {file}: {field}: {reason}")]
pub struct MusclesFileError {
    /// The file.
    pub file: String,
    /// Field path, e.g. `muscles[1].name`.
    pub field: String,
    /// What is wrong.
    pub reason: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: String,
    version: u32,
    #[serde(default)]
    threads: usize,
    muscles: Vec<RawMuscle>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMuscle {
    name: String,
    #[serde(default = "bundled")]
    model: String,
    #[serde(default)]
    mechanics: Option<String>,
    #[serde(default)]
    synthetic: bool,
}

fn bundled() -> String {
    "bundled:soleus".into()
}

/// One muscle of the node.
///
/// # Examples
/// ```
/// use myolattice::ros::muscles::{MuscleEntry, MusclesFile};
/// use myolattice::ros::BackendSpec;
/// use std::path::{Path, PathBuf};
/// let text = "format: myolattice-muscles\nversion: 1\nmuscles:\n  - {name: gastro, model: models/g.yaml, synthetic: true}\n";
/// let f = MusclesFile::from_yaml_str(text, Path::new("/cfg/limb.yaml")).unwrap();
/// // the model path is resolved against the file's folder
/// assert_eq!(f.muscles[0], MuscleEntry {
///     name: "gastro".into(),
///     backend: BackendSpec { model: Some(PathBuf::from("/cfg/models/g.yaml")), config: None, synthetic: true },
/// });
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleEntry {
    /// Name: the sub-namespace of its topics and its shared-memory service.
    pub name: String,
    /// Where its model and mechanics come from (paths resolved against the file's folder).
    pub backend: BackendSpec,
}

/// A parsed muscles file.
///
/// # Examples
/// ```
/// use myolattice::ros::muscles::MusclesFile;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("limb.yaml");
/// std::fs::write(&path, "format: myolattice-muscles\nversion: 1\nthreads: 2\nmuscles:\n  - {name: a}\n  - {name: b}\n").unwrap();
/// let f = MusclesFile::load(&path).unwrap();
/// assert_eq!(f.threads, 2);
/// let names: Vec<&str> = f.muscles.iter().map(|m| m.name.as_str()).collect();
/// assert_eq!(names, ["a", "b"]); // in file order
/// // another version is refused, naming the field
/// std::fs::write(&path, "format: myolattice-muscles\nversion: 2\nmuscles:\n  - {name: a}\n").unwrap();
/// assert_eq!(MusclesFile::load(&path).unwrap_err().field, "version");
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MusclesFile {
    /// Stepping threads (0 = automatic).
    pub threads: usize,
    /// The muscles, in order.
    pub muscles: Vec<MuscleEntry>,
}

/// Whether `s` is a ROS name token: letters, digits and `_`, not starting with a digit.
///
/// # Examples
/// ```
/// use myolattice::ros::muscles::is_name_token;
/// assert!(is_name_token("soleus") && is_name_token("m_2") && is_name_token("_x"));
/// assert!(!is_name_token("") && !is_name_token("2m") && !is_name_token("a/b") && !is_name_token("a-b"));
/// ```
pub fn is_name_token(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with(|c: char| c.is_ascii_digit())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl MusclesFile {
    /// Reads and checks a muscles file.
    ///
    /// # Failures
    /// [`MusclesFileError`] naming the file, the field and the problem.
    pub fn load(path: &Path) -> Result<Self, MusclesFileError> {
        let text = super::files::read_text(path).map_err(|e| MusclesFileError {
            file: path.display().to_string(),
            field: "(file)".into(),
            reason: e.to_string(),
        })?;
        Self::from_yaml_str(&text, path)
    }

    /// Parses a muscles file's text; relative paths are resolved against `path`'s folder.
    ///
    /// # Failures
    /// [`MusclesFileError`] naming the file, the field and the problem.
    pub fn from_yaml_str(text: &str, path: &Path) -> Result<Self, MusclesFileError> {
        let file = path.display().to_string();
        let err = |field: String, reason: String| MusclesFileError {
            file: file.clone(),
            field,
            reason,
        };
        let raw: RawFile =
            serde_saphyr::from_str(text).map_err(|e| err("(document)".into(), e.to_string()))?;
        if raw.format != MUSCLES_FORMAT {
            return Err(err(
                "format".into(),
                format!("is {:?}, expected {MUSCLES_FORMAT:?}", raw.format),
            ));
        }
        if raw.version != 1 {
            return Err(err(
                "version".into(),
                format!("is {}, this build reads version 1", raw.version),
            ));
        }
        if raw.muscles.is_empty() {
            return Err(err("muscles".into(), "lists no muscle".into()));
        }
        if raw.threads > 256 {
            return Err(err(
                "threads".into(),
                format!("{} is more than 256", raw.threads),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &str| -> PathBuf {
            let p = Path::new(p);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        };
        let mut muscles = Vec::with_capacity(raw.muscles.len());
        for (i, m) in raw.muscles.iter().enumerate() {
            if !is_name_token(&m.name) {
                return Err(err(
                    format!("muscles[{i}].name"),
                    format!(
                        "{:?} is not a ROS name token (letters, digits, '_', not starting with a digit)",
                        m.name
                    ),
                ));
            }
            if raw.muscles[..i].iter().any(|o| o.name == m.name) {
                return Err(err(
                    format!("muscles[{i}].name"),
                    format!("{:?} is used twice", m.name),
                ));
            }
            let model = match m.model.as_str() {
                "bundled:soleus" => None,
                "" => {
                    return Err(err(
                        format!("muscles[{i}].model"),
                        "is empty (give a model file or bundled:soleus)".into(),
                    ))
                }
                p => Some(resolve(p)),
            };
            muscles.push(MuscleEntry {
                name: m.name.clone(),
                backend: BackendSpec {
                    model,
                    config: m.mechanics.as_deref().map(resolve),
                    synthetic: m.synthetic,
                },
            });
        }
        Ok(Self {
            threads: raw.threads,
            muscles,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_field() {
        let p = Path::new("limb.yaml");
        let e = MusclesFile::from_yaml_str("format: x\nversion: 1\nmuscles: []\n", p).unwrap_err();
        assert_eq!(e.field, "format");
        let e = MusclesFile::from_yaml_str(
            "format: myolattice-muscles\nversion: 1\nmuscles:\n  - {name: a}\n  - {name: 2b}\n",
            p,
        )
        .unwrap_err();
        assert_eq!(e.field, "muscles[1].name");
        let e = MusclesFile::from_yaml_str(
            "format: myolattice-muscles\nversion: 1\nmuscles:\n  - {name: a}\n  - {name: a}\n",
            p,
        )
        .unwrap_err();
        assert!(e.reason.contains("twice"), "{e}");
        let e = MusclesFile::from_yaml_str(
            "format: myolattice-muscles\nversion: 1\nmuscles:\n  - {name: a, colour: red}\n",
            p,
        )
        .unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        assert!(e.to_string().contains("limb.yaml"), "{e}");
    }
}
