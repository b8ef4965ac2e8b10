//! One muscle solid with its anatomy labels: the input of [`crate::mechanics`].
//!
//! u runs along the fibres, v across the fibres of a layer, w across layers. The
//! solid must be right-handed with det J > 0 everywhere; [`MuscleModel::check_orientation`]
//! checks det J on a grid of 4 samples per knot span and says where it fails.
//!
//! The model file format (YAML or JSON), its reader and writer live in the `io` adapter
//! (`myolattice::io::model`, feature `io`); the methods it adds
//! (`MuscleModel::load`, `save`, `from_yaml_str`, `to_yaml_string`, `bundled_soleus`)
//! keep their paths on [`MuscleModel`].

// the core does no file or network I/O (clippy.toml)
#![deny(clippy::disallowed_methods, clippy::disallowed_types)]
use crate::spline::BSplineSolid;
pub use crate::spline::Face;
use nalgebra::Vector3;
use std::path::PathBuf;
use thiserror::Error;

/// Errors reading, writing or validating a model.
///
/// # Examples
/// ```
/// use myolattice::model::{ModelError, MuscleModel};
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let mut solid = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::repeat(0.05));
/// // mirror x: the lattice becomes left-handed, det J < 0 everywhere
/// for p in solid.points_mut() {
///     p.x = -p.x;
/// }
/// let err = MuscleModel::new("mirrored", "posterior", solid).check_orientation("mirrored.yaml").unwrap_err();
/// assert!(matches!(err, ModelError::Inverted { det, .. } if det < 0.0));
/// let msg = err.to_string();
/// assert!(msg.starts_with("mirrored.yaml:") && msg.contains("inverted"));
/// ```
#[derive(Debug, Error)]
pub enum ModelError {
    /// The file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid YAML/JSON of the model schema.
    #[error("{origin}: cannot parse model: {message}")]
    Parse {
        /// File name or `<string>`.
        origin: String,
        /// Parser message (with line/column where the parser gives it).
        message: String,
    },
    /// A field has an invalid value.
    #[error("{origin}: field `{field}`: {message}")]
    Field {
        /// File name or `<string>`.
        origin: String,
        /// Field path with index, e.g. `knots.u[3]` or `control_points[14].y`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// det J ≤ 0 somewhere: the lattice folds over or is left-handed.
    #[error("{origin}: the lattice is inverted or degenerate: det J = {det:.3e} at (u,v,w) = ({:.4}, {:.4}, {:.4}) near control point (i,j,k) = {near:?}; models must be right-handed with det J > 0 everywhere", .at[0], .at[1], .at[2])]
    Inverted {
        /// File name or `<string>`.
        origin: String,
        /// Parameters of the sample.
        at: [f64; 3],
        /// det J there.
        det: f64,
        /// Nearest control point by parameter.
        near: [usize; 3],
    },
}

/// One muscle solid with its anatomy labels.
///
/// # Examples
/// ```
/// use myolattice::model::{Face, MuscleModel};
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.03, 0.04, 0.1));
/// let m = MuscleModel::new("block", "posterior", solid);
/// assert_eq!(m.aponeuroses, vec![Face::U0, Face::U1]);
/// assert!(m.check_orientation("<memory>").is_ok());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleModel {
    /// Model name.
    pub name: String,
    /// Region name (e.g. `posterior`).
    pub region: String,
    /// Provenance and notes.
    pub description: String,
    /// The solid, control points in metres.
    pub solid: BSplineSolid,
    /// Faces carrying an aponeurosis.
    pub aponeuroses: Vec<Face>,
    /// Face fixed to bone.
    pub origin: Face,
    /// Face joined to the tendon.
    pub insertion: Face,
}

impl MuscleModel {
    /// A model with default labels: aponeuroses on U0 and U1, origin U0, insertion U1.
    pub fn new(name: &str, region: &str, solid: BSplineSolid) -> Self {
        Self {
            name: name.into(),
            region: region.into(),
            description: String::new(),
            solid,
            aponeuroses: vec![Face::U0, Face::U1],
            origin: Face::U0,
            insertion: Face::U1,
        }
    }

    /// Checks det J > 0 on a grid of 4 samples per knot span.
    ///
    /// # Failures
    /// [`ModelError::Inverted`] with the first failing sample.
    pub fn check_orientation(&self, origin: &str) -> Result<(), ModelError> {
        // scale-aware threshold: det J relative to the bounding-box volume
        let (lo, hi) = self.solid.points().iter().fold(
            (
                Vector3::repeat(f64::INFINITY),
                Vector3::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        let scale = (hi - lo).iter().product::<f64>().abs();
        let grids = [0, 1, 2].map(|a| self.solid.knots()[a].distinct_breakpoints());
        let per_span = 4;
        let samples = |a: usize| -> Vec<f64> {
            let br = &grids[a];
            let mut s = Vec::new();
            for i in 0..br.len() - 1 {
                for t in 0..per_span {
                    s.push(br[i] + (br[i + 1] - br[i]) * t as f64 / per_span as f64);
                }
            }
            s.push(1.0);
            s
        };
        let (su, sv, sw) = (samples(0), samples(1), samples(2));
        let peaks = [0, 1, 2].map(|a| self.solid.knots()[a].basis_maxima());
        let nearest = |a: usize, t: f64| -> usize {
            peaks[a]
                .iter()
                .enumerate()
                .min_by(|x, y| (x.1 - t).abs().total_cmp(&(y.1 - t).abs()))
                .map(|x| x.0)
                .unwrap_or(0)
        };
        for &w in &sw {
            for &v in &sv {
                for &u in &su {
                    let det = self.solid.eval_jacobian(u, v, w).1.determinant();
                    if !(det > 1e-9 * scale) {
                        return Err(ModelError::Inverted {
                            origin: origin.into(),
                            at: [u, v, w],
                            det,
                            near: [nearest(0, u), nearest(1, v), nearest(2, w)],
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverted_lattice_names_where() {
        let solid = BSplineSolid::from_box(
            [4, 5, 6],
            [3, 2, 3],
            Vector3::zeros(),
            Vector3::new(0.03, 0.04, 0.1),
        );
        let mut m = MuscleModel::new("block", "posterior", solid.clone());
        assert!(m.check_orientation("m").is_ok());
        let mut points = solid.points().to_vec();
        let n = points.len();
        points[n - 1] = Vector3::new(-0.2, -0.2, -0.2);
        m.solid = BSplineSolid::try_new(solid.knots().clone(), points).unwrap();
        let e = m.check_orientation("m").unwrap_err().to_string();
        assert!(
            e.starts_with("m: ") && e.contains("det J") && e.contains("(u,v,w)"),
            "{e}"
        );
    }
}
