//! VTK time series of a simulation for ParaView (`.pvd` + one `.vtu` of the
//! deformed solid and one `.vtp` of the fibres per frame) and PNG renders of
//! the fibres at chosen times.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::vtk::{self, Field, PvdEntry};
use super::{sample_solid, ExportError};
use crate::mechanics::{FibreState, Muscle};
use crate::plot::{self, View};
use crate::spline::BSplineSolid;

/// Fibre quantity used to colour PNG renders.
///
/// # Examples
///
/// ```
/// use myolattice::export::ColourBy;
/// for (name, c) in [("activation", ColourBy::Activation), ("Pennation", ColourBy::Pennation),
///                   ("force", ColourBy::ActiveForce), ("active_force", ColourBy::ActiveForce)] {
///     assert_eq!(ColourBy::parse(name), Some(c));
/// }
/// assert_eq!(ColourBy::parse("colour"), None);
/// assert_eq!(ColourBy::default(), ColourBy::Activation);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColourBy {
    /// Activation in [0, 1].
    #[default]
    Activation,
    /// Pennation angle (shown in degrees).
    Pennation,
    /// Excitation in [0, 1].
    Excitation,
    /// Fibre length (shown in mm).
    Length,
    /// Active fibre force (N).
    ActiveForce,
}

impl ColourBy {
    /// Parse `activation`, `pennation`, `excitation`, `length` or `active_force`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "activation" => Self::Activation,
            "pennation" => Self::Pennation,
            "excitation" => Self::Excitation,
            "length" => Self::Length,
            "active_force" | "force" => Self::ActiveForce,
            _ => return None,
        })
    }

    fn value(self, f: &FibreState) -> f64 {
        match self {
            Self::Activation => f.activation,
            Self::Pennation => f.pennation.to_degrees(),
            Self::Excitation => f.excitation,
            Self::Length => f.length * 1e3,
            Self::ActiveForce => f.active_force,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Self::Activation => "activation",
            Self::Pennation => "pennation (deg)",
            Self::Excitation => "excitation",
            Self::Length => "fibre length (mm)",
            Self::ActiveForce => "active force (N)",
        }
    }

    fn file_tag(self) -> &'static str {
        match self {
            Self::Activation => "activation",
            Self::Pennation => "pennation",
            Self::Excitation => "excitation",
            Self::Length => "length",
            Self::ActiveForce => "active_force",
        }
    }
}

/// Options of a [`VtkSeries`].
///
/// # Examples
///
/// ```
/// use myolattice::export::{ColourBy, SeriesOptions};
/// let o = SeriesOptions { every: 0, png_times: vec![0.1], ..Default::default() };
/// // every = 0: PNG renders only, no VTK frames.
/// assert_eq!((o.every, o.fibre_samples, o.colour_by), (0, 21, ColourBy::Activation));
/// assert_eq!(o.samples, None); // the solid's default_samples
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesOptions {
    /// Parameter samples of the solid per direction (None: [`super::default_samples`]).
    pub samples: Option<[usize; 3]>,
    /// Points per fibre polyline (default 21).
    pub fibre_samples: usize,
    /// Write a VTK frame every n-th step (default 10); 0 writes none (PNG only).
    pub every: u64,
    /// Times (s) at which to render a PNG: each at the first step at or after it.
    pub png_times: Vec<f64>,
    /// Quantity colouring the PNG renders.
    pub colour_by: ColourBy,
    /// View of the PNG renders.
    pub view: View,
}

impl Default for SeriesOptions {
    fn default() -> Self {
        Self {
            samples: None,
            fibre_samples: 21,
            every: 10,
            png_times: Vec::new(),
            colour_by: ColourBy::Activation,
            view: View::default(),
        }
    }
}

/// Writes a ParaView time series into a folder:
/// `series.pvd`, `frames/solid_NNNNNN.vtu` (hexahedra of the sampled deformed
/// solid; point data `det_J`, `J_ratio` = det J / det J at rest, the local
/// volume change, and `uvw`) and `frames/fibres_NNNNNN.vtp` (one polyline per
/// fibre; cell data `activation`, `excitation`, `pennation` (rad),
/// `pennation_deg`, `length`, `velocity`, `active_force`, `passive_force`,
/// `fibre`); PNG renders `frame_<time>s_<quantity>.png` at chosen times.
///
/// The `.pvd` is rewritten after each frame (atomically), so an interrupted
/// run leaves a series ParaView opens.
///
/// # Examples
///
/// ```
/// use myolattice::export::{SeriesOptions, VtkSeries};
/// use myolattice::mechanics::FibreState;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let rest = BSplineSolid::from_box([3, 3, 3], [2, 2, 2], Vector3::zeros(), Vector3::new(0.01, 0.01, 0.05));
/// let dir = tempfile::tempdir().unwrap();
/// let opts = SeriesOptions { samples: Some([3, 3, 3]), every: 2, ..Default::default() };
/// let mut series = VtkSeries::create(dir.path(), &rest, opts).unwrap();
/// let fibre = vec![vec![Vector3::zeros(), Vector3::new(0.0, 0.0, 0.05)]];
/// let states = [FibreState { activation: 0.5, ..Default::default() }];
/// // 5 steps at the rest shape, a frame every 2nd call from the first: calls 0, 2, 4.
/// for step in 0..5 {
///     series.observe_raw(step as f64 * 1e-3, rest.points(), &fibre, &states).unwrap();
/// }
/// assert_eq!(series.frame_count(), 3);
/// let pvd = series.finish().unwrap();
/// let text = std::fs::read_to_string(&pvd).unwrap();
/// assert_eq!(text.matches("<DataSet ").count(), 2 * 3); // solid + fibres per frame
/// // At rest the local volume ratio J_ratio is 1 everywhere.
/// let solid = std::fs::read_to_string(dir.path().join("frames/solid_000002.vtu")).unwrap();
/// let ratios: Vec<f64> = solid
///     .split("Name=\"J_ratio\" format=\"ascii\">")
///     .nth(1)
///     .unwrap()
///     .split("</DataArray>")
///     .next()
///     .unwrap()
///     .split_whitespace()
///     .map(|t| t.parse().unwrap())
///     .collect();
/// assert!(ratios.len() == 27 && ratios.iter().all(|r| (r - 1.0).abs() < 1e-12));
/// ```
#[derive(Debug)]
pub struct VtkSeries {
    dir: PathBuf,
    rest: BSplineSolid,
    samples: [usize; 3],
    rest_det: Vec<f64>,
    options: SeriesOptions,
    entries: Vec<PvdEntry>,
    frame: usize,
    png_pending: Vec<f64>,
    pngs: Vec<PathBuf>,
    calls: u64,
}

impl VtkSeries {
    /// Create `dir` (and `dir/frames`) for a series of the solid `rest`.
    pub fn create(
        dir: impl AsRef<Path>,
        rest: &BSplineSolid,
        options: SeriesOptions,
    ) -> Result<Self, ExportError> {
        let dir = dir.as_ref().to_path_buf();
        let frames = dir.join("frames");
        std::fs::create_dir_all(&frames).map_err(|e| ExportError::io(&frames, e))?;
        let samples = options
            .samples
            .unwrap_or_else(|| super::default_samples(rest));
        let rest_det = sample_solid(rest, samples)?.det_j;
        let mut png_pending: Vec<f64> = options
            .png_times
            .iter()
            .copied()
            .filter(|t| t.is_finite())
            .collect();
        png_pending.sort_by(|a, b| b.total_cmp(a)); // pop from the back = earliest
        Ok(Self {
            dir,
            rest: rest.clone(),
            samples,
            rest_det,
            options,
            entries: Vec::new(),
            frame: 0,
            png_pending,
            pngs: Vec::new(),
            calls: 0,
        })
    }

    /// The series folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// PNG files rendered so far.
    pub fn pngs(&self) -> &[PathBuf] {
        &self.pngs
    }

    /// VTK frames written so far.
    pub fn frame_count(&self) -> usize {
        self.frame
    }

    /// Whether the next call (step `calls + 1`) at `time` needs a VTK frame and/or a PNG.
    fn wants(&self, time: f64) -> (bool, bool) {
        let vtk = self.options.every > 0 && self.calls % self.options.every == 0;
        let png = self.png_pending.last().is_some_and(|&t| time >= t - 1e-9);
        (vtk, png)
    }

    /// Observe the muscle after a step: writes a VTK frame every `every`
    /// calls (the first call included) and the PNGs whose time has come.
    pub fn observe(&mut self, muscle: &Muscle) -> Result<(), ExportError> {
        let state = muscle.state();
        let (vtk, png) = self.wants(state.time);
        if vtk || png {
            let n = self.options.fibre_samples.max(2);
            let lines: Vec<Vec<Vector3<f64>>> = (0..muscle.fibre_count())
                .map(|f| muscle.fibre_polyline(f, n))
                .collect();
            self.write(
                state.time,
                &state.control_points,
                &lines,
                &state.fibres,
                vtk,
                png,
            )?;
        }
        self.calls += 1;
        Ok(())
    }

    /// Like [`VtkSeries::observe`] from raw data: control points of the
    /// deformed lattice, fibre polylines and fibre states.
    pub fn observe_raw(
        &mut self,
        time: f64,
        control_points: &[Vector3<f64>],
        fibres: &[Vec<Vector3<f64>>],
        states: &[FibreState],
    ) -> Result<(), ExportError> {
        let (vtk, png) = self.wants(time);
        if vtk || png {
            self.write(time, control_points, fibres, states, vtk, png)?;
        }
        self.calls += 1;
        Ok(())
    }

    fn write(
        &mut self,
        time: f64,
        control_points: &[Vector3<f64>],
        fibres: &[Vec<Vector3<f64>>],
        states: &[FibreState],
        vtk_frame: bool,
        png: bool,
    ) -> Result<(), ExportError> {
        if fibres.len() != states.len() {
            return Err(ExportError::FieldLength {
                name: "fibre states".into(),
                expected: fibres.len(),
                found: states.len(),
            });
        }
        if vtk_frame {
            self.write_vtk(time, control_points, fibres, states)?;
        }
        if png {
            while self.png_pending.last().is_some_and(|&t| time >= t - 1e-9) {
                let t_req = self.png_pending.pop().expect("non-empty");
                let tag = self.options.colour_by.file_tag();
                let path = self.dir.join(format!("frame_{t_req:.3}s_{tag}.png"));
                render_fibres_png(
                    &path,
                    time,
                    fibres,
                    states,
                    self.options.colour_by,
                    self.options.view,
                )?;
                self.pngs.push(path);
            }
        }
        Ok(())
    }

    fn write_vtk(
        &mut self,
        time: f64,
        control_points: &[Vector3<f64>],
        fibres: &[Vec<Vector3<f64>>],
        states: &[FibreState],
    ) -> Result<(), ExportError> {
        if control_points.len() != self.rest.points().len() {
            return Err(ExportError::FieldLength {
                name: "control points".into(),
                expected: self.rest.points().len(),
                found: control_points.len(),
            });
        }
        let mut solid = self.rest.clone();
        solid.points_mut().copy_from_slice(control_points);
        let s = sample_solid(&solid, self.samples)?;
        let ratio: Vec<f64> = s
            .det_j
            .iter()
            .zip(&self.rest_det)
            .map(|(d, r)| if r.abs() > 0.0 { d / r } else { 0.0 })
            .collect();
        let cells = vtk::grid_hexahedra(self.samples);
        let solid_name = format!("frames/solid_{:06}.vtu", self.frame);
        vtk::write_hex_vtu(
            &self.dir.join(&solid_name),
            &s.points,
            &cells,
            &[
                Field::Scalar("det_J", &s.det_j),
                Field::Scalar("J_ratio", &ratio),
                Field::Vector("uvw", &s.params),
            ],
            &[],
        )?;
        let mut points = Vec::new();
        let mut lines = Vec::with_capacity(fibres.len());
        for f in fibres {
            let start = points.len();
            points.extend(f.iter().copied());
            lines.push((start..points.len()).collect::<Vec<_>>());
        }
        let col = |g: fn(&FibreState) -> f64| states.iter().map(g).collect::<Vec<f64>>();
        let act = col(|f| f.activation);
        let exc = col(|f| f.excitation);
        let pen = col(|f| f.pennation);
        let pen_deg = col(|f| f.pennation.to_degrees());
        let len = col(|f| f.length);
        let vel = col(|f| f.velocity);
        let fa = col(|f| f.active_force);
        let fp = col(|f| f.passive_force);
        let ids: Vec<i32> = (0..fibres.len() as i32).collect();
        let fibre_name = format!("frames/fibres_{:06}.vtp", self.frame);
        vtk::write_polylines(
            &self.dir.join(&fibre_name),
            vtk::Flavour::Xml,
            "myolattice fibres",
            &points,
            &lines,
            &[],
            &[
                Field::Scalar("activation", &act),
                Field::Scalar("excitation", &exc),
                Field::Scalar("pennation", &pen),
                Field::Scalar("pennation_deg", &pen_deg),
                Field::Scalar("length", &len),
                Field::Scalar("velocity", &vel),
                Field::Scalar("active_force", &fa),
                Field::Scalar("passive_force", &fp),
                Field::Int("fibre", &ids),
            ],
        )?;
        self.entries.push(PvdEntry {
            time,
            part: 0,
            file: solid_name,
        });
        self.entries.push(PvdEntry {
            time,
            part: 1,
            file: fibre_name,
        });
        self.frame += 1;
        vtk::write_pvd(&self.dir.join("series.pvd"), &self.entries)
    }

    /// Write the final `.pvd`; returns its path.
    pub fn finish(self) -> Result<PathBuf, ExportError> {
        let p = self.dir.join("series.pvd");
        vtk::write_pvd(&p, &self.entries)?;
        Ok(p)
    }
}

/// Render fibre polylines coloured by one fibre quantity to a PNG (an
/// orthographic view, millimetres, with a colourbar).
///
/// # Examples
///
/// ```
/// use myolattice::export::{render_fibres_png, ColourBy, ExportError};
/// use myolattice::mechanics::FibreState;
/// use myolattice::plot::View;
/// use nalgebra::Vector3;
/// let fibres: Vec<Vec<Vector3<f64>>> = (0..4)
///     .map(|i| vec![Vector3::new(0.0, i as f64 * 0.005, 0.0), Vector3::new(0.0, i as f64 * 0.005, 0.06)])
///     .collect();
/// let states: Vec<FibreState> = (0..4)
///     .map(|i| FibreState { length: 0.06, activation: i as f64 / 3.0, ..Default::default() })
///     .collect();
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("fibres.png");
/// render_fibres_png(&path, 0.1, &fibres, &states, ColourBy::Activation, View::default()).unwrap();
/// let bytes = std::fs::read(&path).unwrap();
/// assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
/// // One state per fibre: a mismatch is a render error naming the file.
/// let e = render_fibres_png(&path, 0.1, &fibres, &states[..3], ColourBy::Length, View::default());
/// assert!(matches!(&e, Err(ExportError::Render { path: p, .. }) if p == &path));
/// ```
pub fn render_fibres_png(
    path: &Path,
    time: f64,
    fibres: &[Vec<Vector3<f64>>],
    states: &[FibreState],
    colour_by: ColourBy,
    view: View,
) -> Result<(), ExportError> {
    let mut values: Vec<f64> = states.iter().map(|f| colour_by.value(f)).collect();
    let mut lines = fibres.to_vec();
    // Activation and excitation use the fixed range [0, 1], so frames compare:
    // two zero-length lines at an existing fibre point carry the range ends
    // without changing the view.
    if matches!(colour_by, ColourBy::Activation | ColourBy::Excitation) {
        if let Some(p) = fibres.iter().flatten().next() {
            for v in [0.0, 1.0] {
                lines.insert(0, vec![*p, *p]);
                values.insert(0, v);
            }
        }
    }
    let title = format!("fibres at t = {:.3} s, {}", time, colour_by.label());
    plot::render_polylines(
        path,
        &title,
        &lines,
        &values,
        colour_by.label(),
        view,
        1e3,
        "mm",
    )
    .map_err(|e| ExportError::Render {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
