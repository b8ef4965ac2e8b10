//! The model file format: a versioned YAML or JSON description of one muscle solid
//! ([`MuscleModel`]), its reader (with the schema checks, errors naming the field and index)
//! and writer.
//!
//! ```yaml
//! format: myolattice-model      # fixed tag
//! version: 1                    # format version (this reader: 1)
//! name: soleus_posterior
//! region: posterior             # region name used for excitation groups and reports
//! description: free text (provenance)
//! degrees: [3, 3, 3]            # B-spline degree in u, v, w
//! size: [6, 6, 10]              # control points in u, v, w
//! knots:                        # optional; uniform clamped if omitted
//!   u: [0, 0, 0, 0, 0.333, 0.667, 1, 1, 1, 1]
//!   v: [...]
//!   w: [...]
//! control_points:               # SI metres, flat index i + n_u (j + n_v k)
//!   - [0.0, 0.0, 0.0]
//! aponeuroses: [U0, U1]         # faces carrying an aponeurosis sheet
//! origin: U0                    # face fixed to bone (default U0)
//! insertion: U1                 # face joined to the tendon (default U1)
//! ```
//!
//! u runs along the fibres, v across the fibres of a layer, w across layers. The
//! solid must be right-handed with det J > 0 everywhere; the reader checks det J with
//! [`MuscleModel::check_orientation`] and says where it fails.

use crate::mechanics::{MechanicsConfig, Muscle};
use crate::model::{Face, ModelError, MuscleModel};
use crate::spline::{BSplineSolid, KnotError, KnotVector, SolidError};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format tag every model file carries.
pub const FORMAT_TAG: &str = "myolattice-model";
/// The model format version this library reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// Knot vectors in the file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct KnotsFile {
    u: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
}

/// The on-disk schema; validated into [`MuscleModel`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    version: u32,
    name: String,
    #[serde(default)]
    region: String,
    #[serde(default)]
    description: String,
    degrees: [usize; 3],
    size: [usize; 3],
    #[serde(default)]
    knots: Option<KnotsFile>,
    control_points: Vec<[f64; 3]>,
    #[serde(default)]
    aponeuroses: Vec<Face>,
    #[serde(default)]
    origin: Option<Face>,
    #[serde(default)]
    insertion: Option<Face>,
}

const BUNDLED_SOLEUS: &str = include_str!("../../models/soleus.yaml");

impl MuscleModel {
    /// The bundled human soleus (embedded `models/soleus.yaml`).
    pub fn bundled_soleus() -> Self {
        Self::from_yaml_str(BUNDLED_SOLEUS, "models/soleus.yaml")
            .expect("bundled soleus model is valid")
    }

    /// Reads a model from a `.yaml`/`.yml` or `.json` file.
    ///
    /// # Failures
    /// [`ModelError`] naming the file, the field and the index of what is wrong.
    ///
    /// # Examples
    /// ```
    /// use myolattice::model::{ModelError, MuscleModel};
    /// let dir = tempfile::tempdir().unwrap();
    /// let path = dir.path().join("missing.yaml");
    /// let err = MuscleModel::load(&path).unwrap_err();
    /// assert!(matches!(&err, ModelError::Io { path: p, .. } if *p == path));
    /// assert!(err.to_string().contains("missing.yaml"));
    /// // the bundled soleus survives a write and a read
    /// let soleus = MuscleModel::bundled_soleus();
    /// let file = dir.path().join("soleus.yaml");
    /// soleus.save(&file).unwrap();
    /// assert_eq!(MuscleModel::load(&file).unwrap(), soleus);
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.into(),
            source,
        })?;
        let origin = path.display().to_string();
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            Self::from_json_str(&text, &origin)
        } else {
            Self::from_yaml_str(&text, &origin)
        }
    }

    /// Writes the model; JSON for a `.json` extension, YAML otherwise.
    ///
    /// # Failures
    /// [`ModelError::Io`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::model::MuscleModel;
    /// use myolattice::spline::BSplineSolid;
    /// use nalgebra::Vector3;
    /// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.03, 0.04, 0.1));
    /// let m = MuscleModel::new("block", "posterior", solid);
    /// let dir = tempfile::tempdir().unwrap();
    /// // YAML or JSON by extension; both read back to the same model
    /// for name in ["block.yaml", "block.json"] {
    ///     let path = dir.path().join(name);
    ///     m.save(&path).unwrap();
    ///     assert_eq!(MuscleModel::load(&path).unwrap(), m);
    /// }
    /// ```
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        let text = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            serde_json::to_string_pretty(&self.to_file()).expect("model serialises")
        } else {
            self.to_yaml_string()
        };
        std::fs::write(path, text).map_err(|source| ModelError::Io {
            path: path.into(),
            source,
        })
    }

    /// Parses and validates YAML text. `origin` names the source in errors.
    ///
    /// # Failures
    /// [`ModelError::Parse`], [`ModelError::Field`] or [`ModelError::Inverted`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::model::{ModelError, MuscleModel};
    /// let soleus = MuscleModel::bundled_soleus();
    /// // a round trip through the text form
    /// let text = soleus.to_yaml_string();
    /// assert_eq!(MuscleModel::from_yaml_str(&text, "<memory>").unwrap(), soleus);
    /// // not a model at all: the error names the origin
    /// let err = MuscleModel::from_yaml_str("just: [a, list", "broken.yaml").unwrap_err();
    /// assert!(matches!(err, ModelError::Parse { .. }));
    /// assert!(err.to_string().starts_with("broken.yaml: cannot parse model"));
    /// ```
    pub fn from_yaml_str(text: &str, origin: &str) -> Result<Self, ModelError> {
        let file: ModelFile = serde_saphyr::from_str(text).map_err(|e| ModelError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        Self::from_file(file, origin)
    }

    /// Parses and validates JSON text. `origin` names the source in errors.
    ///
    /// # Failures
    /// As [`MuscleModel::from_yaml_str`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::model::{ModelError, MuscleModel};
    /// let err = MuscleModel::from_json_str("{\"format\": 3}", "m.json").unwrap_err();
    /// assert!(matches!(err, ModelError::Parse { ref origin, .. } if origin == "m.json"));
    /// ```
    pub fn from_json_str(text: &str, origin: &str) -> Result<Self, ModelError> {
        let file: ModelFile = serde_json::from_str(text).map_err(|e| ModelError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        Self::from_file(file, origin)
    }

    /// YAML text of the model.
    pub fn to_yaml_string(&self) -> String {
        serde_saphyr::to_string(&self.to_file()).expect("model serialises")
    }

    fn to_file(&self) -> ModelFile {
        let k = self.solid.knots();
        ModelFile {
            format: FORMAT_TAG.into(),
            version: FORMAT_VERSION,
            name: self.name.clone(),
            region: self.region.clone(),
            description: self.description.clone(),
            degrees: self.solid.degrees(),
            size: self.solid.size(),
            knots: Some(KnotsFile {
                u: k[0].knots().to_vec(),
                v: k[1].knots().to_vec(),
                w: k[2].knots().to_vec(),
            }),
            control_points: self
                .solid
                .points()
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect(),
            aponeuroses: self.aponeuroses.clone(),
            origin: Some(self.origin),
            insertion: Some(self.insertion),
        }
    }

    fn from_file(f: ModelFile, origin: &str) -> Result<Self, ModelError> {
        let field = |field: String, message: String| ModelError::Field {
            origin: origin.into(),
            field,
            message,
        };
        if f.format != FORMAT_TAG {
            return Err(field(
                "format".into(),
                format!("expected `{FORMAT_TAG}`, got `{}`", f.format),
            ));
        }
        if f.version != FORMAT_VERSION {
            return Err(field(
                "version".into(),
                format!(
                    "this reader supports version {FORMAT_VERSION}, got {}",
                    f.version
                ),
            ));
        }
        for (a, axis_name) in ['u', 'v', 'w'].into_iter().enumerate() {
            if f.degrees[a] == 0 || f.degrees[a] > crate::spline::MAX_DEGREE {
                return Err(field(
                    format!("degrees[{a}]"),
                    format!(
                        "degree {} along {} is not in 1..={}",
                        f.degrees[a],
                        axis_name,
                        crate::spline::MAX_DEGREE
                    ),
                ));
            }
            if f.size[a] < f.degrees[a] + 1 {
                return Err(field(
                    format!("degrees[{a}]"),
                    format!("degree {} along {} is too high for {} control points (needs at least degree + 1 = {})", f.degrees[a], axis_name, f.size[a], f.degrees[a] + 1),
                ));
            }
        }
        let mut knots = Vec::with_capacity(3);
        for (a, axis_name) in ['u', 'v', 'w'].into_iter().enumerate() {
            let kv = match &f.knots {
                None => KnotVector::uniform(f.size[a], f.degrees[a]),
                Some(k) => {
                    let list = [&k.u, &k.v, &k.w][a].clone();
                    let expected = f.size[a] + f.degrees[a] + 1;
                    if list.len() != expected {
                        return Err(field(
                            format!("knots.{}", axis_name),
                            format!(
                                "expected {expected} knots (size {} + degree {} + 1), got {}",
                                f.size[a],
                                f.degrees[a],
                                list.len()
                            ),
                        ));
                    }
                    KnotVector::try_new(list, f.degrees[a]).map_err(|e| {
                        let idx = match &e {
                            KnotError::NotFinite { index, .. }
                            | KnotError::NotMonotone { index, .. }
                            | KnotError::NotClamped { index, .. }
                            | KnotError::Multiplicity { index, .. } => format!("[{index}]"),
                            _ => String::new(),
                        };
                        field(format!("knots.{}{idx}", axis_name), e.to_string())
                    })?
                }
            };
            knots.push(kv);
        }
        let n: usize = f.size.iter().product();
        if f.control_points.len() != n {
            return Err(field(
                "control_points".into(),
                format!(
                    "expected {n} points ({}x{}x{}), got {}",
                    f.size[0],
                    f.size[1],
                    f.size[2],
                    f.control_points.len()
                ),
            ));
        }
        for (index, p) in f.control_points.iter().enumerate() {
            for (c, name) in ["x", "y", "z"].iter().enumerate() {
                if !p[c].is_finite() {
                    let (i, j, k) = (
                        index % f.size[0],
                        (index / f.size[0]) % f.size[1],
                        index / (f.size[0] * f.size[1]),
                    );
                    return Err(field(
                        format!("control_points[{index}].{name}"),
                        format!("{} is not finite (lattice index i={i}, j={j}, k={k})", p[c]),
                    ));
                }
            }
        }
        let points = f
            .control_points
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect();
        let knots: [KnotVector; 3] = knots.try_into().expect("three axes");
        let solid = BSplineSolid::try_new(knots, points)
            .map_err(|e: SolidError| field("control_points".into(), e.to_string()))?;
        let model = Self {
            name: f.name,
            region: f.region,
            description: f.description,
            solid,
            aponeuroses: f.aponeuroses,
            origin: f.origin.unwrap_or(Face::U0),
            insertion: f.insertion.unwrap_or(Face::U1),
        };
        if model.origin == model.insertion {
            return Err(field(
                "insertion".into(),
                format!("origin and insertion are the same face {:?}", model.origin),
            ));
        }
        model.check_orientation(origin)?;
        Ok(model)
    }
}

impl Muscle {
    /// The bundled soleus with the default configuration.
    ///
    /// # Examples
    /// ```
    /// let m = myolattice::mechanics::Muscle::bundled_soleus();
    /// assert!(m.model().solid.volume() > 0.0);
    /// ```
    pub fn bundled_soleus() -> Self {
        Self::new(&MuscleModel::bundled_soleus(), &MechanicsConfig::default())
            .expect("bundled soleus builds")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block() -> MuscleModel {
        let solid = BSplineSolid::from_box(
            [4, 5, 6],
            [3, 2, 3],
            Vector3::zeros(),
            Vector3::new(0.03, 0.04, 0.1),
        );
        let mut m = MuscleModel::new("block", "posterior", solid);
        m.description = "test block".into();
        m
    }

    fn err_of(text: &str) -> String {
        MuscleModel::from_yaml_str(text, "m.yaml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn yaml_and_json_round_trip() {
        let m = block();
        let dir = tempfile::tempdir().unwrap();
        for name in ["m.yaml", "m.json"] {
            let p = dir.path().join(name);
            m.save(&p).unwrap();
            let back = MuscleModel::load(&p).unwrap();
            assert_eq!(back, m);
            back.save(&p).unwrap();
            assert_eq!(MuscleModel::load(&p).unwrap(), m);
        }
    }

    #[test]
    fn errors_name_field_and_index() {
        let good = block().to_yaml_string();
        // non-monotone knot
        let mut f: ModelFile = serde_saphyr::from_str(&good).unwrap();
        f.knots.as_mut().unwrap().w[4] = 0.9;
        let e = err_of(&serde_saphyr::to_string(&f).unwrap());
        assert!(
            e.contains("knots.w[5]") && e.contains("non-decreasing"),
            "{e}"
        );
        // wrong count
        let mut f: ModelFile = serde_saphyr::from_str(&good).unwrap();
        f.control_points.pop();
        assert!(err_of(&serde_saphyr::to_string(&f).unwrap()).contains("control_points"));
        // NaN
        let text = good.replacen("0.03", ".nan", 1);
        let e = err_of(&text);
        assert!(
            e.contains("control_points[") && e.contains("not finite"),
            "{e}"
        );
        // degree too high
        let mut f: ModelFile = serde_saphyr::from_str(&good).unwrap();
        f.degrees[0] = 4;
        f.knots = None;
        let e = err_of(&serde_saphyr::to_string(&f).unwrap());
        assert!(e.contains("degrees[0]") && e.contains("too high"), "{e}");
        // inverted lattice
        let mut f: ModelFile = serde_saphyr::from_str(&good).unwrap();
        let n = f.control_points.len();
        f.control_points[n - 1] = [-0.2, -0.2, -0.2];
        let e = err_of(&serde_saphyr::to_string(&f).unwrap());
        assert!(e.contains("det J") && e.contains("(u,v,w)"), "{e}");
        // unknown field and wrong tag
        assert!(
            err_of(&good.replace("format: myolattice-model", "format: other")).contains("format")
        );
        assert!(err_of(&format!("{good}\nbogus: 1\n")).contains("bogus"));
    }

    #[test]
    fn bundled_soleus_loads() {
        let m = MuscleModel::bundled_soleus();
        assert!(m.solid.volume() > 0.0);
    }
}
