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
///
/// # Examples
///
/// ```
/// use myolattice::export::{write_lattice_points_vtk, ExportError};
/// use nalgebra::Vector3;
/// let dir = tempfile::tempdir().unwrap();
/// let pts = vec![Vector3::zeros(); 8];
/// // A wrong extension names the path and the accepted ones.
/// let e = write_lattice_points_vtk([2, 2, 2], &pts, &dir.path().join("l.txt")).unwrap_err();
/// assert!(matches!(e, ExportError::Extension { .. }));
/// assert!(e.to_string().contains("l.txt") && e.to_string().contains(".vtp"));
/// // A NaN point names its index.
/// let mut bad = pts.clone();
/// bad[5].y = f64::NAN;
/// let e = write_lattice_points_vtk([2, 2, 2], &bad, &dir.path().join("l.vtp")).unwrap_err();
/// assert!(matches!(e, ExportError::NonFinite { index: 5, .. }));
/// assert_eq!(e.to_string(), "point 5 is not finite");
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::export::lattice_edges;
/// let [nu, nv, nw] = [4, 3, 2];
/// let edges = lattice_edges([nu, nv, nw]);
/// // (n_u - 1) n_v n_w u-edges, and likewise in v and w.
/// let expected = (nu - 1) * nv * nw + nu * (nv - 1) * nw + nu * nv * (nw - 1);
/// assert_eq!(edges.len(), expected);
/// // Every edge joins two points one index step apart in u, v or w.
/// for e in &edges {
///     let d = e[1] - e[0];
///     assert!(d == 1 || d == nu || d == nu * nv, "{e:?}");
/// }
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::export::write_lattice_points_vtk;
/// use nalgebra::Vector3;
/// let size = [2, 2, 1];
/// let pts: Vec<_> = (0..4).map(|n| Vector3::new((n % 2) as f64, 0.5 * (n / 2) as f64, 0.0)).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("lattice.vtk");
/// write_lattice_points_vtk(size, &pts, &path).unwrap();
/// // Read the legacy file back: the points, then 4 two-point lines (2 in u, 2 in v).
/// let text = std::fs::read_to_string(&path).unwrap();
/// let mut lines = text.lines().skip_while(|l| !l.starts_with("POINTS"));
/// assert_eq!(lines.next(), Some("POINTS 4 double"));
/// for p in &pts {
///     let xyz: Vec<f64> = lines.next().unwrap().split(' ').map(|t| t.parse().unwrap()).collect();
///     assert_eq!(xyz, [p.x, p.y, p.z]);
/// }
/// assert_eq!(lines.next(), Some("LINES 4 12"));
/// // One point too few names the array.
/// let e = write_lattice_points_vtk(size, &pts[..3], &path).unwrap_err();
/// assert_eq!(e.to_string(), "array control points: expected 4 values, found 3");
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::export::{sample_grid, ExportError};
/// use nalgebra::{Matrix3, Vector3};
/// // x = (u, v², w): det J = 2v.
/// let s = sample_grid([3, 5, 2], |u, v, w| {
///     (Vector3::new(u, v * v, w), Matrix3::from_diagonal(&Vector3::new(1.0, 2.0 * v, 1.0)))
/// })
/// .unwrap();
/// for (p, d) in s.params.iter().zip(&s.det_j) {
///     assert!((d - 2.0 * p.y).abs() < 1e-12);
/// }
/// // Parameters run over [0, 1] inclusive: u fastest, first and last samples at the corners.
/// assert_eq!(s.params[0], Vector3::zeros());
/// assert_eq!(s.params[3 * 5 * 2 - 1], Vector3::new(1.0, 1.0, 1.0));
/// let e = sample_grid([3, 1, 2], |u, v, w| (Vector3::new(u, v, w), Matrix3::identity()));
/// assert!(matches!(e, Err(ExportError::Samples { samples: [3, 1, 2] })));
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::export::{sample_grid, write_sampled_vtk};
/// use nalgebra::{Matrix3, Vector3};
/// let s = sample_grid([2, 2, 3], |u, v, w| (Vector3::new(u, v, w), Matrix3::identity())).unwrap();
/// let dir = tempfile::tempdir().unwrap();
/// let vtu = dir.path().join("s.vtu");
/// write_sampled_vtk(&s, &vtu).unwrap();
/// let text = std::fs::read_to_string(&vtu).unwrap();
/// // 12 points, (2-1)(2-1)(3-1) = 2 hexahedra.
/// assert!(text.contains("NumberOfPoints=\"12\" NumberOfCells=\"2\""));
/// assert!(text.contains("Name=\"det_J_min\""));
/// let vts = dir.path().join("s.vts");
/// write_sampled_vtk(&s, &vts).unwrap();
/// assert!(std::fs::read_to_string(&vts).unwrap().contains("WholeExtent=\"0 1 0 1 0 2\""));
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::{export, spline::BSplineSolid};
/// use nalgebra::Vector3;
/// let hi = Vector3::new(0.02, 0.03, 0.1);
/// let solid = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), hi);
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("solid.vtk");
/// export::write_solid_vtk(&solid, [3, 3, 3], &path).unwrap();
/// // The box map is affine, so every det_J in the file is the box volume.
/// let text = std::fs::read_to_string(&path).unwrap();
/// assert!(text.contains("DIMENSIONS 3 3 3"));
/// let det: Vec<f64> = text
///     .lines()
///     .skip_while(|l| !l.starts_with("LOOKUP_TABLE"))
///     .skip(1)
///     .take(27)
///     .map(|l| l.parse().unwrap())
///     .collect();
/// let vol = hi.x * hi.y * hi.z;
/// assert!(det.len() == 27 && det.iter().all(|d| (d - vol).abs() < 1e-9 * vol));
/// ```
pub fn write_solid_vtk(
    solid: &BSplineSolid,
    samples: [usize; 3],
    path: &Path,
) -> Result<(), ExportError> {
    let sampled = sample_solid(solid, samples)?;
    write_sampled_vtk(&sampled, path)
}

/// Sample `solid` (points, det J, parameters) on a uniform grid over \[0,1\]³.
///
/// # Examples
///
/// ```
/// use myolattice::{export::sample_solid, spline::BSplineSolid};
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::new(1.0, 2.0, 3.0));
/// let s = sample_solid(&solid, [3, 3, 3]).unwrap();
/// // Each sample is the solid evaluated at its parameters.
/// for (x, p) in s.points.iter().zip(&s.params) {
///     assert!((x - solid.eval(p.x, p.y, p.z)).norm() < 1e-12);
/// }
/// assert!(s.det_j.iter().all(|d| (d - 6.0).abs() < 1e-9)); // 1·2·3
/// ```
pub fn sample_solid(
    solid: &BSplineSolid,
    samples: [usize; 3],
) -> Result<SampledSolid, ExportError> {
    sample_grid(samples, |u, v, w| solid.eval_jacobian(u, v, w))
}

/// Default sample counts for a solid: 4 samples per knot span plus one, at
/// least 9, per direction.
///
/// # Examples
///
/// ```
/// use myolattice::{export::default_samples, spline::BSplineSolid};
/// use nalgebra::Vector3;
/// // Cubic with 8 control points: 8 - 3 = 5 spans → 21 samples; a single span → 9.
/// let solid = BSplineSolid::from_box([8, 4, 2], [3, 3, 1], Vector3::zeros(), Vector3::repeat(1.0));
/// assert_eq!(default_samples(&solid), [21, 9, 9]);
/// ```
pub fn default_samples(solid: &BSplineSolid) -> [usize; 3] {
    let k = solid.knots();
    [0, 1, 2].map(|a| (4 * k[a].span_count() + 1).max(9))
}

/// Files written by [`write_model_vtk`].
///
/// # Examples
///
/// ```
/// use myolattice::{export::write_model_vtk, spline::BSplineSolid};
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::repeat(0.01));
/// let dir = tempfile::tempdir().unwrap();
/// // A legacy `.vtk` name gives two legacy files beside it, named from its stem.
/// let files = write_model_vtk(&solid, Some([3, 3, 3]), &dir.path().join("sol.vtk")).unwrap();
/// assert_eq!(files.lattice, dir.path().join("sol_lattice.vtk"));
/// assert_eq!(files.solid, dir.path().join("sol_solid.vtk"));
/// for f in [&files.lattice, &files.solid] {
///     assert!(std::fs::read_to_string(f).unwrap().starts_with("# vtk DataFile Version 3.0\n"));
/// }
/// ```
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
///
/// # Examples
///
/// ```
/// use myolattice::{export::write_model_vtk, spline::BSplineSolid};
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::repeat(0.01));
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("new/folder/");
/// let files = write_model_vtk(&solid, None, &out).unwrap();
/// assert_eq!(files.lattice, out.join("lattice.vtp"));
/// // The default 9 samples per direction for a single-span cubic: 8 cells each way.
/// let solid_text = std::fs::read_to_string(&files.solid).unwrap();
/// assert!(solid_text.contains("WholeExtent=\"0 8 0 8 0 8\""));
/// // 64 control points, 3 · 3·4·4 = 144 edges.
/// let lat = std::fs::read_to_string(&files.lattice).unwrap();
/// assert!(lat.contains("NumberOfPoints=\"64\"") && lat.contains("NumberOfLines=\"144\""));
/// ```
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
