//! Low-level VTK writers (legacy ASCII and XML ASCII), independent of the spline types.
//!
//! Every writer takes plain point arrays, so the same code serves the static
//! `export` command and the time series. Numbers are written with Rust's
//! shortest round-trip formatting, so a reader gets the exact `f64` back.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::ExportError;

/// A named per-point or per-cell array.
///
/// # Examples
///
/// ```
/// use myolattice::export::{vtk::{write_polylines, Field, Flavour}, ExportError};
/// use nalgebra::Vector3;
/// let pts = [Vector3::zeros(), Vector3::x(), Vector3::y()];
/// let lines = vec![vec![0, 1, 2]];
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("f.vtp");
/// let w = |cell: &[Field]| write_polylines(&path, Flavour::Xml, "t", &pts, &lines, &[], cell);
/// w(&[Field::Scalar("force", &[2.5]), Field::Int("id", &[7])]).unwrap();
/// assert!(std::fs::read_to_string(&path).unwrap().contains("Name=\"force\""));
/// // One value per cell, and names VTK can read.
/// let e = w(&[Field::Scalar("force", &[1.0, 2.0])]).unwrap_err();
/// assert!(matches!(e, ExportError::FieldLength { expected: 1, found: 2, .. }));
/// let e = w(&[Field::Int("fibre id", &[0])]).unwrap_err();
/// assert!(matches!(e, ExportError::FieldName(n) if n == "fibre id"));
/// ```
#[derive(Debug, Clone, Copy)]
pub enum Field<'a> {
    /// One `f64` per item (VTK `Float64`).
    Scalar(&'a str, &'a [f64]),
    /// Three `f64` per item (VTK `Float64`, 3 components).
    Vector(&'a str, &'a [Vector3<f64>]),
    /// One `i32` per item (VTK `Int32`).
    Int(&'a str, &'a [i32]),
}

impl Field<'_> {
    fn name(&self) -> &str {
        match self {
            Field::Scalar(n, _) | Field::Vector(n, _) | Field::Int(n, _) => n,
        }
    }
    fn len(&self) -> usize {
        match self {
            Field::Scalar(_, v) => v.len(),
            Field::Vector(_, v) => v.len(),
            Field::Int(_, v) => v.len(),
        }
    }
}

/// Legacy or XML flavour, chosen from a file extension.
///
/// # Examples
///
/// ```
/// use myolattice::export::vtk::{flavour_for, Flavour};
/// use std::path::Path;
/// assert_eq!(flavour_for(Path::new("a.VTK"), &["vtp"]).unwrap(), Flavour::Legacy);
/// assert_eq!(flavour_for(Path::new("a.vtp"), &["vtp"]).unwrap(), Flavour::Xml);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flavour {
    /// Legacy `.vtk` ASCII (`# vtk DataFile Version 3.0`).
    Legacy,
    /// VTK XML (`.vts`, `.vtp`, `.vtu`), ASCII data arrays.
    Xml,
}

/// Buffered output file that remembers its path for error messages.
pub(crate) struct Out {
    path: PathBuf,
    w: BufWriter<File>,
    line: String,
}

impl Out {
    pub(crate) fn create(path: &Path) -> Result<Self, ExportError> {
        if let Some(parent) = path.parent() {
            if !parent.as_os_str().is_empty() && !parent.exists() {
                std::fs::create_dir_all(parent).map_err(|e| ExportError::io(parent, e))?;
            }
        }
        let f = File::create(path).map_err(|e| ExportError::io(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            w: BufWriter::with_capacity(1 << 16, f),
            line: String::with_capacity(256),
        })
    }
    fn s(&mut self, s: &str) -> Result<(), ExportError> {
        self.w
            .write_all(s.as_bytes())
            .map_err(|e| ExportError::io(&self.path, e))
    }
    /// Write the pending line buffer and clear it.
    fn flush_line(&mut self) -> Result<(), ExportError> {
        let line = std::mem::take(&mut self.line);
        let r = self.s(&line);
        self.line = line;
        self.line.clear();
        r
    }
    pub(crate) fn finish(mut self) -> Result<(), ExportError> {
        self.w.flush().map_err(|e| ExportError::io(&self.path, e))?;
        let f = self
            .w
            .into_inner()
            .map_err(|e| ExportError::io(&self.path, e.into_error()))?;
        f.sync_all().map_err(|e| ExportError::io(&self.path, e))
    }
}

fn check_finite_points(points: &[Vector3<f64>], what: &str) -> Result<(), ExportError> {
    for (i, p) in points.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(ExportError::NonFinite {
                what: what.to_string(),
                index: i,
            });
        }
    }
    Ok(())
}

/// Checks every field's name, then its length (`n` entries) and values, in order.
fn check_fields(fields: &[Field<'_>], n: usize, what: &str) -> Result<(), ExportError> {
    fields.iter().try_for_each(|f| check_field(f, n, what))
}

fn check_field(f: &Field<'_>, n: usize, what: &str) -> Result<(), ExportError> {
    check_name(f)?;
    if f.len() != n {
        return Err(ExportError::FieldLength {
            name: f.name().to_string(),
            expected: n,
            found: f.len(),
        });
    }
    match f {
        Field::Scalar(name, v) => {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(ExportError::NonFinite {
                    what: format!("{what} field {name}"),
                    index: i,
                });
            }
        }
        Field::Vector(name, v) => {
            check_finite_points(v, &format!("{what} field {name}"))?;
        }
        Field::Int(..) => {}
    }
    Ok(())
}

// ---------------------------------------------------------------- XML helpers

fn xml_header(out: &mut Out, kind: &str) -> Result<(), ExportError> {
    out.s("<?xml version=\"1.0\"?>\n")?;
    out.s(&format!(
        "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    ))
}

fn xml_points(out: &mut Out, points: &[Vector3<f64>]) -> Result<(), ExportError> {
    out.s("      <Points>\n")?;
    out.s("        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n")?;
    for p in points {
        let _ = writeln!(out.line, "          {} {} {}", p.x, p.y, p.z);
        out.flush_line()?;
    }
    out.s("        </DataArray>\n      </Points>\n")
}

fn xml_i64_array(out: &mut Out, name: &str, values: &[i64]) -> Result<(), ExportError> {
    out.s(&format!(
        "        <DataArray type=\"Int64\" Name=\"{name}\" format=\"ascii\">\n"
    ))?;
    for chunk in values.chunks(12) {
        out.line.push_str("          ");
        for v in chunk {
            let _ = write!(out.line, "{v} ");
        }
        out.line.push('\n');
        out.flush_line()?;
    }
    out.s("        </DataArray>\n")
}

fn xml_fields(out: &mut Out, tag: &str, fields: &[Field<'_>]) -> Result<(), ExportError> {
    let scalars = fields
        .iter()
        .find(|f| matches!(f, Field::Scalar(..)))
        .map(|f| format!(" Scalars=\"{}\"", f.name()))
        .unwrap_or_default();
    out.s(&format!("      <{tag}{scalars}>\n"))?;
    for f in fields {
        match f {
            Field::Scalar(name, v) => {
                out.s(&format!(
                    "        <DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">\n"
                ))?;
                for chunk in v.chunks(8) {
                    out.line.push_str("          ");
                    for x in chunk {
                        let _ = write!(out.line, "{x} ");
                    }
                    out.line.push('\n');
                    out.flush_line()?;
                }
            }
            Field::Vector(name, v) => {
                out.s(&format!(
                    "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">\n"
                ))?;
                for p in v.iter() {
                    let _ = writeln!(out.line, "          {} {} {}", p.x, p.y, p.z);
                    out.flush_line()?;
                }
            }
            Field::Int(name, v) => {
                out.s(&format!(
                    "        <DataArray type=\"Int32\" Name=\"{name}\" format=\"ascii\">\n"
                ))?;
                for chunk in v.chunks(12) {
                    out.line.push_str("          ");
                    for x in chunk {
                        let _ = write!(out.line, "{x} ");
                    }
                    out.line.push('\n');
                    out.flush_line()?;
                }
            }
        }
        out.s("        </DataArray>\n")?;
    }
    out.s(&format!("      </{tag}>\n"))
}

// ------------------------------------------------------------- legacy helpers

fn legacy_header(out: &mut Out, title: &str, kind: &str) -> Result<(), ExportError> {
    // The title line must be one line of at most 256 characters.
    let title: String = title
        .chars()
        .filter(|c| *c != '\n' && *c != '\r')
        .take(250)
        .collect();
    out.s(&format!(
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET {kind}\n"
    ))
}

fn legacy_points(out: &mut Out, points: &[Vector3<f64>]) -> Result<(), ExportError> {
    out.s(&format!("POINTS {} double\n", points.len()))?;
    for p in points {
        let _ = writeln!(out.line, "{} {} {}", p.x, p.y, p.z);
        out.flush_line()?;
    }
    Ok(())
}

fn legacy_fields(
    out: &mut Out,
    section: &str,
    n: usize,
    fields: &[Field<'_>],
) -> Result<(), ExportError> {
    if fields.is_empty() {
        return Ok(());
    }
    out.s(&format!("{section} {n}\n"))?;
    // Legacy readers load only the first SCALARS/VECTORS of a section by
    // default, so the first array is written as SCALARS (the active one) and
    // every array after it as a FIELD array, which readers always load.
    let (first, rest) = fields.split_first().expect("non-empty");
    match first {
        Field::Scalar(name, v) => {
            out.s(&format!("SCALARS {name} double 1\nLOOKUP_TABLE default\n"))?;
            for x in v.iter() {
                let _ = writeln!(out.line, "{x}");
                out.flush_line()?;
            }
        }
        Field::Vector(name, v) => {
            out.s(&format!("VECTORS {name} double\n"))?;
            for p in v.iter() {
                let _ = writeln!(out.line, "{} {} {}", p.x, p.y, p.z);
                out.flush_line()?;
            }
        }
        Field::Int(name, v) => {
            out.s(&format!("SCALARS {name} int 1\nLOOKUP_TABLE default\n"))?;
            for x in v.iter() {
                let _ = writeln!(out.line, "{x}");
                out.flush_line()?;
            }
        }
    }
    if rest.is_empty() {
        return Ok(());
    }
    out.s(&format!("FIELD FieldData {}\n", rest.len()))?;
    for f in rest {
        match f {
            Field::Scalar(name, v) => {
                out.s(&format!("{name} 1 {} double\n", v.len()))?;
                for x in v.iter() {
                    let _ = writeln!(out.line, "{x}");
                    out.flush_line()?;
                }
            }
            Field::Vector(name, v) => {
                out.s(&format!("{name} 3 {} double\n", v.len()))?;
                for p in v.iter() {
                    let _ = writeln!(out.line, "{} {} {}", p.x, p.y, p.z);
                    out.flush_line()?;
                }
            }
            Field::Int(name, v) => {
                out.s(&format!("{name} 1 {} int\n", v.len()))?;
                for x in v.iter() {
                    let _ = writeln!(out.line, "{x}");
                    out.flush_line()?;
                }
            }
        }
    }
    Ok(())
}

fn check_name(f: &Field<'_>) -> Result<(), ExportError> {
    let n = f.name();
    if n.is_empty()
        || !n
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(ExportError::FieldName(n.to_string()));
    }
    Ok(())
}

// ------------------------------------------------------------------ datasets

/// Write a structured grid of `dims[0] × dims[1] × dims[2]` points (index
/// `i + n0*(j + n1*k)`), legacy `STRUCTURED_GRID` or XML `.vts`.
///
/// # Examples
///
/// ```
/// use myolattice::export::vtk::{write_structured_grid, Field, Flavour};
/// use nalgebra::Vector3;
/// let dims = [2, 3, 1];
/// let pts: Vec<_> = (0..6).map(|n| Vector3::new((n % 2) as f64, (n / 2) as f64, 0.0)).collect();
/// let r: Vec<f64> = pts.iter().map(|p| p.norm()).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("g.vtk");
/// write_structured_grid(&path, Flavour::Legacy, "grid", dims, &pts, &[Field::Scalar("r", &r)])
///     .unwrap();
/// // Read the scalars back: the written text parses to the same values.
/// let text = std::fs::read_to_string(&path).unwrap();
/// assert!(text.contains("DIMENSIONS 2 3 1\nPOINTS 6 double\n"));
/// let back: Vec<f64> = text
///     .lines()
///     .skip_while(|l| *l != "LOOKUP_TABLE default")
///     .skip(1)
///     .map(|l| l.parse().unwrap())
///     .collect();
/// assert_eq!(back, r);
/// ```
pub fn write_structured_grid(
    path: &Path,
    flavour: Flavour,
    title: &str,
    dims: [usize; 3],
    points: &[Vector3<f64>],
    point_fields: &[Field<'_>],
) -> Result<(), ExportError> {
    let n = dims[0] * dims[1] * dims[2];
    if points.len() != n || dims.contains(&0) {
        return Err(ExportError::FieldLength {
            name: "Points".into(),
            expected: n,
            found: points.len(),
        });
    }
    check_finite_points(points, "point")?;
    check_fields(point_fields, n, "point")?;
    let mut out = Out::create(path)?;
    match flavour {
        Flavour::Legacy => {
            legacy_header(&mut out, title, "STRUCTURED_GRID")?;
            out.s(&format!("DIMENSIONS {} {} {}\n", dims[0], dims[1], dims[2]))?;
            legacy_points(&mut out, points)?;
            legacy_fields(&mut out, "POINT_DATA", n, point_fields)?;
        }
        Flavour::Xml => {
            xml_header(&mut out, "StructuredGrid")?;
            let ext = format!("0 {} 0 {} 0 {}", dims[0] - 1, dims[1] - 1, dims[2] - 1);
            out.s(&format!("  <StructuredGrid WholeExtent=\"{ext}\">\n"))?;
            out.s(&format!("    <Piece Extent=\"{ext}\">\n"))?;
            xml_fields(&mut out, "PointData", point_fields)?;
            xml_points(&mut out, points)?;
            out.s("    </Piece>\n  </StructuredGrid>\n</VTKFile>\n")?;
        }
    }
    out.finish()
}

/// Write poly data made of line cells (each a point index list of ≥ 2 points),
/// legacy `POLYDATA` with `LINES` or XML `.vtp`.
///
/// # Examples
///
/// ```
/// use myolattice::export::{vtk::{write_polylines, Flavour}, ExportError};
/// use nalgebra::Vector3;
/// let pts: Vec<_> = (0..5).map(|i| Vector3::new(0.0, 0.0, i as f64 * 0.01)).collect();
/// let lines = vec![vec![0, 1, 2], vec![3, 4]];
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("fibres.vtk");
/// write_polylines(&path, Flavour::Legacy, "fibres", &pts, &lines, &[], &[]).unwrap();
/// // LINES n size, size = sum of (count + 1) per line.
/// let text = std::fs::read_to_string(&path).unwrap();
/// assert!(text.contains("LINES 2 7\n3 0 1 2\n2 3 4\n"));
/// // A line with one point, or an index past the points, names its cell.
/// let e = write_polylines(&path, Flavour::Legacy, "f", &pts, &[vec![0, 1], vec![5, 0]], &[], &[]);
/// assert!(matches!(e, Err(ExportError::BadCell { cell: 1 })));
/// ```
pub fn write_polylines(
    path: &Path,
    flavour: Flavour,
    title: &str,
    points: &[Vector3<f64>],
    lines: &[Vec<usize>],
    point_fields: &[Field<'_>],
    cell_fields: &[Field<'_>],
) -> Result<(), ExportError> {
    check_finite_points(points, "point")?;
    for (c, l) in lines.iter().enumerate() {
        if l.len() < 2 || l.iter().any(|&i| i >= points.len()) {
            return Err(ExportError::BadCell { cell: c });
        }
    }
    check_fields(point_fields, points.len(), "point")?;
    check_fields(cell_fields, lines.len(), "cell")?;
    let mut out = Out::create(path)?;
    match flavour {
        Flavour::Legacy => {
            legacy_header(&mut out, title, "POLYDATA")?;
            legacy_points(&mut out, points)?;
            let size: usize = lines.iter().map(|l| l.len() + 1).sum();
            out.s(&format!("LINES {} {}\n", lines.len(), size))?;
            for l in lines {
                let _ = write!(out.line, "{}", l.len());
                for i in l {
                    let _ = write!(out.line, " {i}");
                }
                out.line.push('\n');
                out.flush_line()?;
            }
            legacy_fields(&mut out, "CELL_DATA", lines.len(), cell_fields)?;
            legacy_fields(&mut out, "POINT_DATA", points.len(), point_fields)?;
        }
        Flavour::Xml => {
            xml_header(&mut out, "PolyData")?;
            out.s("  <PolyData>\n")?;
            out.s(&format!(
                "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n",
                points.len(),
                lines.len()
            ))?;
            xml_fields(&mut out, "PointData", point_fields)?;
            xml_fields(&mut out, "CellData", cell_fields)?;
            xml_points(&mut out, points)?;
            out.s("      <Lines>\n")?;
            let conn: Vec<i64> = lines.iter().flatten().map(|&i| i as i64).collect();
            let mut offs = Vec::with_capacity(lines.len());
            let mut acc = 0i64;
            for l in lines {
                acc += l.len() as i64;
                offs.push(acc);
            }
            xml_i64_array(&mut out, "connectivity", &conn)?;
            xml_i64_array(&mut out, "offsets", &offs)?;
            out.s("      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n")?;
        }
    }
    out.finish()
}

/// VTK cell type id of a linear hexahedron.
pub const VTK_HEXAHEDRON: u8 = 12;

/// Hexahedral cells of a structured `dims` grid, in VTK's node order.
///
/// # Examples
///
/// ```
/// use myolattice::export::vtk::grid_hexahedra;
/// let [a, b, c] = [3, 2, 2];
/// let cells = grid_hexahedra([a, b, c]);
/// assert_eq!(cells.len(), (a - 1) * (b - 1) * (c - 1));
/// // VTK order: the bottom face counter-clockwise, then the top face above it.
/// let h = cells[1];
/// assert_eq!(&h[..4], &[1, 2, 2 + a, 1 + a]);
/// for i in 0..4 {
///     assert_eq!(h[i + 4], h[i] + a * b);
/// }
/// ```
pub fn grid_hexahedra(dims: [usize; 3]) -> Vec<[usize; 8]> {
    let [a, b, c] = dims;
    let id = |i: usize, j: usize, k: usize| i + a * (j + b * k);
    let mut cells =
        Vec::with_capacity(a.saturating_sub(1) * b.saturating_sub(1) * c.saturating_sub(1));
    for k in 0..c.saturating_sub(1) {
        for j in 0..b.saturating_sub(1) {
            for i in 0..a.saturating_sub(1) {
                cells.push([
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ]);
            }
        }
    }
    cells
}

/// Write an XML unstructured grid (`.vtu`) of linear hexahedra.
///
/// # Examples
///
/// ```
/// use myolattice::export::vtk::{grid_hexahedra, write_hex_vtu, Field, VTK_HEXAHEDRON};
/// use nalgebra::Vector3;
/// let pts: Vec<_> = (0..8)
///     .map(|n| Vector3::new((n & 1) as f64, ((n >> 1) & 1) as f64, (n >> 2) as f64))
///     .collect();
/// let cells = grid_hexahedra([2, 2, 2]);
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("cube.vtu");
/// write_hex_vtu(&path, &pts, &cells, &[], &[Field::Int("cell", &[0])]).unwrap();
/// let text = std::fs::read_to_string(&path).unwrap();
/// assert!(text.contains("NumberOfPoints=\"8\" NumberOfCells=\"1\""));
/// assert!(text.contains(&format!("\n          {VTK_HEXAHEDRON} \n")));
/// ```
pub fn write_hex_vtu(
    path: &Path,
    points: &[Vector3<f64>],
    cells: &[[usize; 8]],
    point_fields: &[Field<'_>],
    cell_fields: &[Field<'_>],
) -> Result<(), ExportError> {
    check_finite_points(points, "point")?;
    for (c, cell) in cells.iter().enumerate() {
        if cell.iter().any(|&i| i >= points.len()) {
            return Err(ExportError::BadCell { cell: c });
        }
    }
    check_fields(point_fields, points.len(), "point")?;
    check_fields(cell_fields, cells.len(), "cell")?;
    let mut out = Out::create(path)?;
    xml_header(&mut out, "UnstructuredGrid")?;
    out.s("  <UnstructuredGrid>\n")?;
    out.s(&format!(
        "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n",
        points.len(),
        cells.len()
    ))?;
    xml_fields(&mut out, "PointData", point_fields)?;
    xml_fields(&mut out, "CellData", cell_fields)?;
    xml_points(&mut out, points)?;
    out.s("      <Cells>\n")?;
    let conn: Vec<i64> = cells.iter().flatten().map(|&i| i as i64).collect();
    let offs: Vec<i64> = (1..=cells.len() as i64).map(|c| 8 * c).collect();
    xml_i64_array(&mut out, "connectivity", &conn)?;
    xml_i64_array(&mut out, "offsets", &offs)?;
    out.s("        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n")?;
    for chunk in cells.chunks(24) {
        out.line.push_str("          ");
        for _ in chunk {
            let _ = write!(out.line, "{VTK_HEXAHEDRON} ");
        }
        out.line.push('\n');
        out.flush_line()?;
    }
    out.s(
        "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n",
    )?;
    out.finish()
}

/// One entry of a ParaView `.pvd` collection.
///
/// # Examples
///
/// ```
/// use myolattice::export::vtk::{write_pvd, PvdEntry};
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("series.pvd");
/// let entries: Vec<PvdEntry> = (0..3)
///     .map(|i| PvdEntry { time: i as f64 * 0.01, part: 0, file: format!("frames/s_{i}.vtu") })
///     .collect();
/// write_pvd(&path, &entries).unwrap();
/// let text = std::fs::read_to_string(&path).unwrap();
/// assert_eq!(text.matches("<DataSet ").count(), entries.len());
/// assert!(text.contains("timestep=\"0.02\" group=\"\" part=\"0\" file=\"frames/s_2.vtu\""));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    /// Time of the frame (s).
    pub time: f64,
    /// Part number (one per dataset kind: solid, fibres, …).
    pub part: usize,
    /// File name relative to the .pvd's folder.
    pub file: String,
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Write a ParaView collection file (`.pvd`) listing time steps.
///
/// Written to a temporary name and renamed, so a reader never sees half a file.
///
/// # Examples
///
/// ```
/// use myolattice::export::{vtk::{write_pvd, PvdEntry}, ExportError};
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("s.pvd");
/// // File names are XML-escaped.
/// write_pvd(&path, &[PvdEntry { time: 0.0, part: 1, file: "a&b.vtp".into() }]).unwrap();
/// assert!(std::fs::read_to_string(&path).unwrap().contains("file=\"a&amp;b.vtp\""));
/// // A non-finite time is refused and names the part; the old file stays whole.
/// let e = write_pvd(&path, &[PvdEntry { time: f64::NAN, part: 1, file: "x".into() }]);
/// assert!(matches!(e, Err(ExportError::NonFinite { index: 1, .. })));
/// assert!(std::fs::read_to_string(&path).unwrap().ends_with("</VTKFile>\n"));
/// ```
pub fn write_pvd(path: &Path, entries: &[PvdEntry]) -> Result<(), ExportError> {
    let tmp = path.with_extension("pvd.tmp");
    let mut out = Out::create(&tmp)?;
    out.s("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n")?;
    for e in entries {
        if !e.time.is_finite() {
            return Err(ExportError::NonFinite {
                what: "pvd time".into(),
                index: e.part,
            });
        }
        let _ = writeln!(
            out.line,
            "    <DataSet timestep=\"{}\" group=\"\" part=\"{}\" file=\"{}\"/>",
            e.time,
            e.part,
            xml_escape(&e.file)
        );
        out.flush_line()?;
    }
    out.s("  </Collection>\n</VTKFile>\n")?;
    out.finish()?;
    std::fs::rename(&tmp, path).map_err(|e| ExportError::io(path, e))
}

/// Pick the flavour from `path`'s extension among `allowed` XML extensions
/// (`vtk` is always legacy).
///
/// # Examples
///
/// ```
/// use myolattice::export::{vtk::flavour_for, ExportError};
/// use std::path::Path;
/// let e = flavour_for(Path::new("out/model.obj"), &["vts", "vtu"]).unwrap_err();
/// assert!(matches!(&e, ExportError::Extension { allowed, .. } if allowed == ".vtk, .vts, .vtu"));
/// assert_eq!(e.to_string(), "out/model.obj: unsupported extension, use one of .vtk, .vts, .vtu");
/// ```
pub fn flavour_for(path: &Path, allowed_xml: &[&str]) -> Result<Flavour, ExportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if ext == "vtk" {
        Ok(Flavour::Legacy)
    } else if allowed_xml.contains(&ext.as_str()) {
        Ok(Flavour::Xml)
    } else {
        let mut allowed = vec![".vtk".to_string()];
        allowed.extend(allowed_xml.iter().map(|e| format!(".{e}")));
        Err(ExportError::Extension {
            path: path.to_path_buf(),
            allowed: allowed.join(", "),
        })
    }
}
