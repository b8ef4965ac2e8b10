//! The `myolattice-spec` file (version 1) that `myolattice make` reads, and the files it
//! writes besides the fitted models: the digitized fibre CSV, one mechanics config per
//! compartment (its origin patch and tendon edge) and `architecture.json` (the closed-form
//! truths). The format is documented in `docs/spec-format.md`; the generator is the core's
//! [`crate::architecture::parametric`].
//!
//! # Examples
//! ```
//! use myolattice::architecture::parametric::MuscleSpec;
//! let text = "format: myolattice-spec\nversion: 1\nname: m\narchitecture: unipennate\n\
//!             aponeurosis: {length: 0.06, width: [0.03]}\n\
//!             fibres: {length: [0.04], pennation_deg: [25]}\n";
//! let spec = MuscleSpec::from_yaml_str(text, "m.yaml").unwrap();
//! assert_eq!(spec.build().unwrap().compartments.len(), 1);
//! let e = MuscleSpec::from_yaml_str(&text.replace("[25]", "[95]"), "m.yaml").unwrap_err();
//! assert!(e.to_string().starts_with("m.yaml: fibres.pennation_deg[0] = 95"), "{e}");
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::architecture::parametric::{Compartment, MuscleSpec, ParametricMuscle, SpecError};
use crate::architecture::FibreSet;

/// An error reading a spec file or writing `make`'s outputs: names the file.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{MuscleSpec, SpecError};
/// use myolattice::io::spec::SpecFileError;
/// let ok = "format: myolattice-spec\nversion: 1\nname: m\narchitecture: unipennate\n\
///           aponeurosis: {length: 0.06, width: [0.03]}\n\
///           fibres: {length: [0.04], pennation_deg: [25]}\n";
/// assert!(MuscleSpec::from_yaml_str(ok, "m.yaml").is_ok());
/// // Parse: a field the schema does not know
/// let e = MuscleSpec::from_yaml_str(&format!("{ok}colour: red\n"), "m.yaml").unwrap_err();
/// assert!(matches!(&e, SpecFileError::Parse { file, .. } if file == "m.yaml"));
/// assert!(e.to_string().contains("colour"), "{e}");
/// // Invalid: a value out of range, named after the file
/// let e = MuscleSpec::from_yaml_str(&ok.replace("version: 1", "version: 2"), "m.yaml").unwrap_err();
/// assert!(matches!(&e, SpecFileError::Invalid { error: SpecError::Field { field, .. }, .. } if field == "version"));
/// assert!(e.to_string().starts_with("m.yaml: version = 2"), "{e}");
/// // Io: a file that is not there
/// let dir = tempfile::tempdir().unwrap();
/// let missing = dir.path().join("none.yaml");
/// let e = MuscleSpec::load(&missing).unwrap_err();
/// assert!(matches!(e, SpecFileError::Io { .. }));
/// assert!(e.to_string().starts_with(&missing.display().to_string()), "{e}");
/// ```
#[derive(Debug, thiserror::Error)]
pub enum SpecFileError {
    /// The file cannot be read or written.
    #[error("{file}: {error}")]
    Io {
        /// The file.
        file: String,
        /// The OS error.
        error: std::io::Error,
    },
    /// Not valid YAML for the schema (unknown or missing field, wrong type).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message (it names the field and the line).
        message: String,
    },
    /// A value out of range or a geometry that cannot be built.
    #[error("{file}: {error}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong (field and value).
        error: SpecError,
    },
}

impl MuscleSpec {
    /// Reads and validates a spec file (YAML).
    ///
    /// # Failures
    /// [`SpecFileError`] naming the file and the field.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SpecFileError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = super::files::read_text(path).map_err(|error| SpecFileError::Io {
            file: file.clone(),
            error,
        })?;
        Self::from_yaml_str(&text, &file)
    }

    /// Parses and validates YAML text; `origin` names the source in errors.
    ///
    /// # Failures
    /// [`SpecFileError::Parse`] or [`SpecFileError::Invalid`].
    pub fn from_yaml_str(text: &str, origin: &str) -> Result<Self, SpecFileError> {
        let spec: Self = serde_saphyr::from_str(text).map_err(|e| SpecFileError::Parse {
            file: origin.into(),
            message: e.to_string(),
        })?;
        spec.validate().map_err(|error| SpecFileError::Invalid {
            file: origin.into(),
            error,
        })?;
        Ok(spec)
    }
}

/// The mechanics config fragment of one compartment: its origin patch and tendon edge
/// (`myolattice simulate --config`; the other parameters keep their defaults).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// use myolattice::io::spec::mechanics_yaml;
/// use myolattice::mechanics::MechanicsConfig;
/// let m = MuscleSpec::example(ArchitectureKind::Unipennate).build().unwrap();
/// let text = mechanics_yaml(&m.compartments[0], "spec.yaml");
/// let c = MechanicsConfig::from_yaml_str(&text, "<mem>").unwrap();
/// assert_eq!(c.insertion.tendon_edge, myolattice::model::Face::V1);
/// ```
pub fn mechanics_yaml(c: &Compartment, spec_file: &str) -> String {
    let a = &c.attachments;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Mechanics config of region '{}', written by `myolattice make {spec_file}`: the\n\
         # attachments of the spec in the fitted model's faces (origin face {:?}, insertion face\n\
         # {:?}{}). Every other parameter keeps the default of config/mechanics.yaml.",
        c.region,
        a.origin_face,
        a.insertion_face,
        if c.w_reversed {
            "; the model's w runs opposite to the spec's, so w ranges and W edges are mirrored"
        } else {
            ""
        }
    );
    let _ = writeln!(s, "origin:");
    let _ = writeln!(s, "  v: [{}, {}]", a.origin_v[0], a.origin_v[1]);
    let _ = writeln!(s, "  w: [{}, {}]", a.origin_w[0], a.origin_w[1]);
    let _ = writeln!(s, "  sliding: {}", a.origin_sliding);
    let _ = writeln!(s, "insertion:");
    let _ = writeln!(s, "  tendon_edge: {:?}", a.tendon_edge);
    let _ = writeln!(s, "  sliding: {}", a.insertion_sliding);
    s
}

/// The files `make` wrote before fitting.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// use myolattice::architecture::{FibreSet, LengthUnit};
/// use myolattice::io::spec::write_make_inputs;
/// let m = MuscleSpec::example(ArchitectureKind::Bipennate).build().unwrap();
/// let sets = m.digitised();
/// let dir = tempfile::tempdir().unwrap();
/// let files = write_make_inputs(dir.path(), &m, &sets, "bipennate.yaml").unwrap();
/// // one model path and one mechanics config per compartment, named after its region
/// assert_eq!(files.compartments.len(), m.compartments.len());
/// for ((region, model, mech), c) in files.compartments.iter().zip(&m.compartments) {
///     assert_eq!(region, &c.region);
///     assert_eq!(model, &dir.path().join(format!("{region}.yaml")));
///     assert!(mech.is_file() && !model.exists()); // the fit writes the model
/// }
/// // the fibre CSV reads back as the digitization, one set per region
/// let back = FibreSet::read_csv(&files.fibres, LengthUnit::Metre).unwrap();
/// assert_eq!(back.len(), sets.len());
/// assert!(back.iter().zip(&sets).all(|(b, s)| b.region == s.region && b.point_count() == s.point_count()));
/// ```
#[derive(Debug, Clone)]
pub struct MakeFiles {
    /// The digitized fibre CSV (all compartments, one region each).
    pub fibres: PathBuf,
    /// Per compartment: region, model path (to be written by the fit), mechanics config path.
    pub compartments: Vec<(String, PathBuf, PathBuf)>,
    /// `architecture.json`.
    pub architecture: PathBuf,
}

/// Writes the digitization (`fibres.csv`), the mechanics configs
/// (`mechanics/REGION.yaml`) and `architecture.json` into `dir` (created), and returns
/// the paths, with the model path `REGION.yaml` each compartment's fit should write.
///
/// # Failures
/// [`SpecFileError::Io`] naming the file.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// use myolattice::io::spec::write_make_inputs;
/// use myolattice::mechanics::MechanicsConfig;
/// let m = MuscleSpec::example(ArchitectureKind::Unipennate).build().unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let files = write_make_inputs(&dir.path().join("out"), &m, &m.digitised(), "u.yaml").unwrap();
/// // architecture.json holds the closed-form truths
/// let text = std::fs::read_to_string(&files.architecture).unwrap();
/// let json: serde_json::Value = serde_json::from_str(&text).unwrap();
/// let v = m.volume().unwrap();
/// assert!((json["volume_m3"].as_f64().unwrap() - v).abs() < 1e-15 * v);
/// assert_eq!(json["compartments"][0]["region"], "unipennate");
/// // the mechanics config reads back with the compartment's tendon edge
/// let cfg = std::fs::read_to_string(&files.compartments[0].2).unwrap();
/// let cfg = MechanicsConfig::from_yaml_str(&cfg, "mech.yaml").unwrap();
/// assert_eq!(cfg.insertion.tendon_edge, m.compartments[0].attachments.tendon_edge);
/// ```
pub fn write_make_inputs(
    dir: &Path,
    muscle: &ParametricMuscle,
    sets: &[FibreSet],
    spec_file: &str,
) -> Result<MakeFiles, SpecFileError> {
    let io = |p: &Path| {
        let file = p.display().to_string();
        move |error| SpecFileError::Io { file, error }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mech_dir = dir.join("mechanics");
    std::fs::create_dir_all(&mech_dir).map_err(io(&mech_dir))?;
    let fibres = dir.join("fibres.csv");
    let comment = format!(
        "generated by `myolattice make {spec_file}`: {} muscle '{}', {} compartment(s); SI metres",
        format!("{:?}", muscle.kind).to_lowercase(),
        muscle.name,
        muscle.compartments.len()
    );
    std::fs::write(&fibres, FibreSet::to_csv_string(sets, &[&comment])).map_err(io(&fibres))?;
    let mut compartments = Vec::new();
    for c in &muscle.compartments {
        let model = dir.join(format!("{}.yaml", c.region));
        let mech = mech_dir.join(format!("{}.yaml", c.region));
        std::fs::write(&mech, mechanics_yaml(c, spec_file)).map_err(io(&mech))?;
        compartments.push((c.region.clone(), model, mech));
    }
    let architecture = dir.join("architecture.json");
    let json = serde_json::json!({
        "spec": spec_file,
        "name": muscle.name,
        "architecture": format!("{:?}", muscle.kind).to_lowercase(),
        "volume_m3": muscle.volume(),
        "angles": "radians; start = angle to the U0 face, end = angle to the U1 face (what `measure` reports)",
        "compartments": muscle.summaries(),
    });
    std::fs::write(
        &architecture,
        serde_json::to_string_pretty(&json).expect("summary serialises"),
    )
    .map_err(io(&architecture))?;
    Ok(MakeFiles {
        fibres,
        compartments,
        architecture,
    })
}
