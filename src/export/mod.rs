//! VTK exports for ParaView: the control lattice, a sampled solid with its
//! Jacobian determinant, and time series (`.pvd` + `.vtu`/`.vtp`) of a
//! simulated muscle with its fibres.
//!
//! Format is chosen by extension: `.vtk` writes legacy ASCII VTK (version
//! 3.0, read by ParaView, VisIt, meshio); `.vtp` / `.vts` / `.vtu` write VTK
//! XML with ASCII data arrays. Numbers are written in shortest round-trip
//! form, so a reader gets the exact `f64` back.

pub mod series;
pub mod vtk;

pub use series::{render_fibres_png, ColourBy, SeriesOptions, VtkSeries};

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use vtk::{Field, Flavour};

use crate::spline::BSplineSolid;

/// Errors from the VTK writers. Each names the file or the offending item.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Reading or writing a file failed.
    #[error("{path}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error (e.g. no space left on device, permission denied).
        #[source]
        source: std::io::Error,
    },
    /// The output extension does not name a supported format.
    #[error("{path}: unsupported extension, use one of {allowed}")]
    Extension {
        /// The requested path.
        path: PathBuf,
        /// The extensions accepted here.
        allowed: String,
    },
    /// A sample count below 2 in some direction.
    #[error("samples {samples:?}: need at least 2 samples per direction")]
    Samples {
        /// The requested counts.
        samples: [usize; 3],
    },
    /// A point or value was NaN or infinite.
    #[error("{what} {index} is not finite")]
    NonFinite {
        /// What was being written.
        what: String,
        /// Its index.
        index: usize,
    },
    /// An array did not have one entry per point or cell.
    #[error("array {name}: expected {expected} values, found {found}")]
    FieldLength {
        /// The array name.
        name: String,
        /// Points or cells in the dataset.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A cell referenced a point that does not exist, or a line had < 2 points.
    #[error("cell {cell}: bad point indices")]
    BadCell {
        /// Index of the cell.
        cell: usize,
    },
    /// A field name that VTK readers would split (spaces, quotes…).
    #[error("array name {0:?}: use letters, digits, '_' or '-'")]
    FieldName(String),
    /// Rendering a PNG frame failed.
    #[error("{path}: render failed: {message}")]
    Render {
        /// The image file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

impl ExportError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        ExportError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Edges between neighbouring control points of an `n_u × n_v × n_w` lattice
/// (index `i + n_u*(j + n_v*k)`), as 2-point lines: first all u-edges, then v, then w.
pub fn lattice_edges(size: [usize; 3]) -> Vec<Vec<usize>> {
    let [nu, nv, nw] = size;
    let id = |i: usize, j: usize, k: usize| i + nu * (j + nv * k);
    let mut lines = Vec::new();
    for dir in 0..3 {
        for k in 0..nw {
            for j in 0..nv {
                for i in 0..nu {
                    let (a, b, c) = match dir {
                        0 => (i + 1, j, k),
                        1 => (i, j + 1, k),
                        _ => (i, j, k + 1),
                    };
                    if a < nu && b < nv && c < nw {
                        lines.push(vec![id(i, j, k), id(a, b, c)]);
                    }
                }
            }
        }
    }
    lines
}

/// Write a control lattice given as raw points (see [`write_lattice_vtk`]).
///
/// Point data: `i`, `j`, `k` (lattice indices). Cell data: `direction`
/// (0 = u, 1 = v, 2 = w) on each edge.
pub fn write_lattice_points_vtk(
    size: [usize; 3],
    points: &[Vector3<f64>],
    path: &Path,
) -> Result<(), ExportError> {
    let flavour = vtk::flavour_for(path, &["vtp"])?;
    let n = size[0] * size[1] * size[2];
    if points.len() != n {
        return Err(ExportError::FieldLength {
            name: "control points".into(),
            expected: n,
            found: points.len(),
        });
    }
    let lines = lattice_edges(size);
    let mut ii = Vec::with_capacity(n);
    let mut jj = Vec::with_capacity(n);
    let mut kk = Vec::with_capacity(n);
    for k in 0..size[2] {
        for j in 0..size[1] {
            for i in 0..size[0] {
                ii.push(i as i32);
                jj.push(j as i32);
                kk.push(k as i32);
            }
        }
    }
    let [nu, nv, nw] = size;
    let count = |d: usize| match d {
        0 => nu.saturating_sub(1) * nv * nw,
        1 => nu * nv.saturating_sub(1) * nw,
        _ => nu * nv * nw.saturating_sub(1),
    };
    let mut dir = Vec::with_capacity(lines.len());
    for d in 0..3 {
        dir.extend(std::iter::repeat_n(d as i32, count(d)));
    }
    vtk::write_polylines(
        path,
        flavour,
        &format!("myolattice control lattice {nu}x{nv}x{nw}"),
        points,
        &lines,
        &[
            Field::Int("i", &ii),
            Field::Int("j", &jj),
            Field::Int("k", &kk),
        ],
        &[Field::Int("direction", &dir)],
    )
}

/// A solid sampled on a regular parameter grid: points, Jacobian determinants
/// and the parameters, index `a + s_u*(b + s_v*c)`.
///
/// # Examples
/// ```
/// use myolattice::export::sample_grid;
/// use nalgebra::{Matrix3, Vector3};
/// // the map x = 2·(u, v, w): det J = 8 everywhere
/// let s = sample_grid([2, 3, 4], |u, v, w| (Vector3::new(u, v, w) * 2.0, Matrix3::identity() * 2.0)).unwrap();
/// assert_eq!(s.points.len(), 2 * 3 * 4);
/// assert!(s.det_j.iter().all(|&d| (d - 8.0).abs() < 1e-12));
/// assert_eq!(s.points[23], Vector3::new(2.0, 2.0, 2.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SampledSolid {
    /// Samples per direction.
    pub samples: [usize; 3],
    /// x(u,v,w) at each sample.
    pub points: Vec<Vector3<f64>>,
    /// det ∂x/∂(u,v,w) at each sample (m³ per unit parameter volume).
    pub det_j: Vec<f64>,
    /// (u, v, w) of each sample.
    pub params: Vec<Vector3<f64>>,
}

/// Sample `eval` (returning x and the Jacobian) on a uniform grid over \[0,1\]³.
pub fn sample_grid(
    samples: [usize; 3],
    eval: impl Fn(f64, f64, f64) -> (Vector3<f64>, Matrix3<f64>),
) -> Result<SampledSolid, ExportError> {
    if samples.iter().any(|&s| s < 2) {
        return Err(ExportError::Samples { samples });
    }
    let n = samples[0] * samples[1] * samples[2];
    let mut points = Vec::with_capacity(n);
    let mut det_j = Vec::with_capacity(n);
    let mut params = Vec::with_capacity(n);
    let t = |i: usize, s: usize| i as f64 / (s - 1) as f64;
    for c in 0..samples[2] {
        for b in 0..samples[1] {
            for a in 0..samples[0] {
                let (u, v, w) = (t(a, samples[0]), t(b, samples[1]), t(c, samples[2]));
                let (x, j) = eval(u, v, w);
                points.push(x);
                det_j.push(j.determinant());
                params.push(Vector3::new(u, v, w));
            }
        }
    }
    Ok(SampledSolid {
        samples,
        points,
        det_j,
        params,
    })
}

/// Write a sampled solid (see [`write_solid_vtk`]): `.vtk` (legacy
/// `STRUCTURED_GRID`), `.vts` (XML structured grid) or `.vtu` (XML hexahedra).
///
/// Point data: `det_J` and `uvw` (the parameters). For `.vtu` also cell data
/// `det_J_min` (smallest det J at the cell's corners).
pub fn write_sampled_vtk(sampled: &SampledSolid, path: &Path) -> Result<(), ExportError> {
    let flavour = vtk::flavour_for(path, &["vts", "vtu"])?;
    let fields = [
        Field::Scalar("det_J", &sampled.det_j),
        Field::Vector("uvw", &sampled.params),
    ];
    let is_vtu = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vtu"));
    if flavour == Flavour::Xml && is_vtu {
        let cells = vtk::grid_hexahedra(sampled.samples);
        let min: Vec<f64> = cells
            .iter()
            .map(|c| {
                c.iter()
                    .map(|&i| sampled.det_j[i])
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        vtk::write_hex_vtu(
            path,
            &sampled.points,
            &cells,
            &fields,
            &[Field::Scalar("det_J_min", &min)],
        )
    } else {
        let s = sampled.samples;
        vtk::write_structured_grid(
            path,
            flavour,
            &format!("myolattice sampled solid {}x{}x{}", s[0], s[1], s[2]),
            s,
            &sampled.points,
            &fields,
        )
    }
}

/// Write the control lattice of `solid` with a line between each pair of
/// neighbouring control points.
///
/// `.vtk` → legacy `POLYDATA` with `LINES`; `.vtp` → XML PolyData. Point data
/// `i`, `j`, `k` (lattice indices); cell data `direction` (0 = u, 1 = v, 2 = w).
///
/// # Examples
/// ```
/// use myolattice::{export, spline::BSplineSolid};
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.03, 0.1));
/// let dir = tempfile::tempdir().unwrap();
/// export::write_lattice_vtk(&solid, &dir.path().join("lattice.vtp")).unwrap();
/// export::write_solid_vtk(&solid, [5, 5, 9], &dir.path().join("solid.vts")).unwrap();
/// ```
pub fn write_lattice_vtk(solid: &BSplineSolid, path: &Path) -> Result<(), ExportError> {
    write_lattice_points_vtk(solid.size(), solid.points(), path)
}

/// Sample `solid` on a uniform `samples` grid over \[0,1\]³ and write it with
/// point data `det_J` (det ∂x/∂(u,v,w)) and `uvw`.
///
/// `.vtk` → legacy `STRUCTURED_GRID`; `.vts` → XML StructuredGrid; `.vtu` →
/// XML UnstructuredGrid of hexahedra (plus cell data `det_J_min`).
pub fn write_solid_vtk(
    solid: &BSplineSolid,
    samples: [usize; 3],
    path: &Path,
) -> Result<(), ExportError> {
    let sampled = sample_solid(solid, samples)?;
    write_sampled_vtk(&sampled, path)
}

/// Sample `solid` (points, det J, parameters) on a uniform grid over \[0,1\]³.
pub fn sample_solid(
    solid: &BSplineSolid,
    samples: [usize; 3],
) -> Result<SampledSolid, ExportError> {
    sample_grid(samples, |u, v, w| solid.eval_jacobian(u, v, w))
}

/// Default sample counts for a solid: 4 samples per knot span plus one, at
/// least 9, per direction.
pub fn default_samples(solid: &BSplineSolid) -> [usize; 3] {
    let k = solid.knots();
    [0, 1, 2].map(|a| (4 * k[a].span_count() + 1).max(9))
}

/// Files written by [`write_model_vtk`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelVtkFiles {
    /// The control lattice (`.vtp` or `.vtk`).
    pub lattice: PathBuf,
    /// The sampled solid (`.vts` or `.vtk`).
    pub solid: PathBuf,
}

/// Everything `myolattice export MODEL --vtk OUT` writes: the control
/// lattice and the sampled solid.
///
/// - `OUT` an existing folder, or ending in `/`: `OUT/lattice.vtp`, `OUT/solid.vts`;
/// - `OUT` ending in `.vtk`: legacy files `<stem>_lattice.vtk`, `<stem>_solid.vtk`;
/// - otherwise `OUT` is a stem: `OUT_lattice.vtp`, `OUT_solid.vts`.
///
/// Missing parent folders are created. `samples = None` uses [`default_samples`].
pub fn write_model_vtk(
    solid: &BSplineSolid,
    samples: Option<[usize; 3]>,
    out: &Path,
) -> Result<ModelVtkFiles, ExportError> {
    let samples = samples.unwrap_or_else(|| default_samples(solid));
    let text = out.to_string_lossy();
    let is_dir = out.is_dir() || text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR);
    let legacy = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vtk"));
    let files = if is_dir {
        std::fs::create_dir_all(out).map_err(|e| ExportError::io(out, e))?;
        ModelVtkFiles {
            lattice: out.join("lattice.vtp"),
            solid: out.join("solid.vts"),
        }
    } else {
        let dir = out.parent().unwrap_or(Path::new(""));
        let (stem, ext) = if legacy {
            (
                out.file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("model")
                    .to_string(),
                ["vtk", "vtk"],
            )
        } else {
            (
                out.file_name()
                    .and_then(|s| s.to_str())
                    .unwrap_or("model")
                    .to_string(),
                ["vtp", "vts"],
            )
        };
        ModelVtkFiles {
            lattice: dir.join(format!("{stem}_lattice.{}", ext[0])),
            solid: dir.join(format!("{stem}_solid.{}", ext[1])),
        }
    };
    write_lattice_vtk(solid, &files.lattice)?;
    write_solid_vtk(solid, samples, &files.solid)?;
    Ok(files)
}
