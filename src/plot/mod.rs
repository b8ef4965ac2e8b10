//! PNG plots with `plotters` (bitmap backend) and a bundled font.
//!
//! All text uses DejaVu Sans, embedded in the binary (`src/plot/DejaVuSans.ttf`,
//! Bitstream Vera licence in `src/plot/DejaVuSans-LICENSE.txt`) and registered
//! with plotters' `ab_glyph` backend under the family name `sans-serif`, so no
//! system font library (fontconfig/freetype) is needed.
//!
//! - [`line_chart`]: several named `(x, y)` series as lines with a legend;
//! - [`scatter`]: the same as markers;
//! - [`histogram`]: counts of a sample in equal bins;
//! - [`render_polylines`]: an orthographic 3-D view of polylines coloured by a
//!   scalar (viridis), with a colourbar.
//!
//! Every function writes a PNG of [`WIDTH`] × [`HEIGHT`] pixels and returns a
//! [`PlotError`] instead of panicking (non-finite values are skipped).
//!
//! # Examples
//! ```
//! use myolattice::plot::{line_chart, Series};
//! let dir = tempfile::tempdir().unwrap();
//! let sine: Vec<(f64, f64)> = (0..50).map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin())).collect();
//! let path = dir.path().join("sine.png");
//! line_chart(&path, "A sine", "t (s)", "y", &[Series { name: "sin", points: &sine }]).unwrap();
//! assert!(std::fs::metadata(&path).unwrap().len() > 1000);
//! ```

pub mod fit_report;

use std::path::Path;
use std::sync::Once;

use nalgebra::Vector3;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

const FONT_BYTES: &[u8] = include_bytes!("DejaVuSans.ttf");
/// Font family used for all text.
pub const FONT: &str = "sans-serif";
/// Image width in pixels.
pub const WIDTH: u32 = 1000;
/// Image height in pixels.
pub const HEIGHT: u32 = 700;

static FONT_INIT: Once = Once::new();

/// A projected segment: screen start, screen end, depth, colour.
type Segment = ((f64, f64), (f64, f64), f64, RGBColor);

fn init_font() {
    FONT_INIT.call_once(|| {
        // The bytes are a valid TrueType font shipped with the crate.
        let _ = register_font(FONT, FontStyle::Normal, FONT_BYTES);
        let _ = register_font(FONT, FontStyle::Bold, FONT_BYTES);
    });
}

/// Error while drawing or writing a plot.
///
/// # Examples
///
/// ```
/// use myolattice::plot::{histogram, line_chart, PlotError, Series};
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("empty.png");
/// let nan = [(f64::NAN, 1.0)];
/// let e = line_chart(&p, "t", "x", "y", &[Series { name: "a", points: &nan }]).unwrap_err();
/// assert!(matches!(e, PlotError::NoData { .. }));
/// assert!(e.to_string().starts_with(&format!("{}: nothing to plot", p.display())));
/// assert!(!p.exists()); // nothing written
/// // A folder that does not exist: the backend error names the file.
/// let q = dir.path().join("missing/h.png");
/// let e = histogram(&q, "t", "x", &[1.0, 2.0], 4).unwrap_err();
/// assert!(matches!(e, PlotError::Draw { ref path, .. } if path == &q.display().to_string()));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Nothing finite to plot.
    #[error("{path}: nothing to plot ({what})")]
    NoData {
        /// Output file.
        path: String,
        /// What was empty.
        what: String,
    },
    /// The drawing backend failed (e.g. the file cannot be written).
    #[error("{path}: cannot draw plot: {message}")]
    Draw {
        /// Output file.
        path: String,
        /// Backend message.
        message: String,
    },
}

/// A named series of `(x, y)` points.
///
/// # Examples
///
/// ```
/// use myolattice::plot::{line_chart, Series, PALETTE};
/// # fn decode(p: &std::path::Path) -> (u32, u32, Vec<u8>) {
/// #     let mut r = png::Decoder::new(std::fs::File::open(p).unwrap()).read_info().unwrap();
/// #     let mut buf = vec![0; r.output_buffer_size()];
/// #     let info = r.next_frame(&mut buf).unwrap();
/// #     assert_eq!(info.color_type, png::ColorType::Rgb);
/// #     (info.width, info.height, buf)
/// # }
/// // A non-finite point is skipped, the rest is drawn.
/// let a: Vec<(f64, f64)> = (0..20)
///     .map(|i| (i as f64, if i == 7 { f64::NAN } else { (i * i) as f64 }))
///     .collect();
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("s.png");
/// line_chart(&p, "squares", "n", "n²", &[Series { name: "n²", points: &a }]).unwrap();
/// // The first series is drawn in the first palette colour.
/// let (_, _, rgb) = decode(&p);
/// let c = PALETTE[0];
/// assert!(rgb.chunks(3).any(|px| px == [c.0, c.1, c.2]));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend entry.
    pub name: &'a str,
    /// The points, in drawing order.
    pub points: &'a [(f64, f64)],
}

/// Distinct colours for series (colour-blind-friendly Okabe–Ito palette).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

fn draw_err(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError::Draw {
        path: path.display().to_string(),
        message,
    }
}

fn range_of(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return None;
    }
    if hi - lo <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let pad = 0.5 * (1.0 + lo.abs()) * 1e-3;
        let pad = if pad > 0.0 { pad.max(1e-9) } else { 1.0 };
        return Some((lo - pad, hi + pad));
    }
    let pad = 0.04 * (hi - lo);
    Some((lo - pad, hi + pad))
}

fn xy_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    lines: bool,
) -> Result<(), PlotError> {
    init_font();
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let xr = range_of(
        series
            .iter()
            .flat_map(|s| s.points.iter().filter(finite).map(|p| p.0)),
    );
    let yr = range_of(
        series
            .iter()
            .flat_map(|s| s.points.iter().filter(finite).map(|p| p.1)),
    );
    let (Some((x0, x1)), Some((y0, y1))) = (xr, yr) else {
        return Err(PlotError::NoData {
            path: path.display().to_string(),
            what: "no finite points in any series".into(),
        });
    };
    let e = draw_err(path);
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 26))
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for (i, s) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().filter(finite).copied().collect();
        let anno = if lines {
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?
        } else {
            chart
                .draw_series(
                    pts.into_iter()
                        .map(|p| Circle::new(p, 3, colour.mix(0.7).filled())),
                )
                .map_err(|x| e(x.to_string()))?
        };
        if !s.name.is_empty() {
            anno.label(s.name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(3))
            });
        }
    }
    if series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|x| e(x.to_string()))?;
    }
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

/// Line chart of several series (one colour each, legend upper right).
///
/// Reused for any curve plot (architecture, simulation outputs, Hill curves).
///
/// # Examples
///
/// ```
/// use myolattice::plot::{line_chart, Series, HEIGHT, PALETTE, WIDTH};
/// # fn decode(p: &std::path::Path) -> (u32, u32, Vec<u8>) {
/// #     let mut r = png::Decoder::new(std::fs::File::open(p).unwrap()).read_info().unwrap();
/// #     let mut buf = vec![0; r.output_buffer_size()];
/// #     let info = r.next_frame(&mut buf).unwrap();
/// #     assert_eq!(info.color_type, png::ColorType::Rgb);
/// #     (info.width, info.height, buf)
/// # }
/// let up: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, i as f64)).collect();
/// let down: Vec<(f64, f64)> = up.iter().map(|&(x, y)| (x, 9.0 - y)).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("lines.png");
/// let s = [Series { name: "up", points: &up }, Series { name: "down", points: &down }];
/// line_chart(&p, "two lines", "x", "y", &s).unwrap();
/// let (w, h, rgb) = decode(&p);
/// assert_eq!((w, h), (WIDTH, HEIGHT));
/// assert_eq!(&rgb[..3], &[255, 255, 255]); // white background in the corner
/// for c in &PALETTE[..2] {
///     assert!(rgb.chunks(3).any(|px| px == [c.0, c.1, c.2]), "{c:?} drawn");
/// }
/// ```
pub fn line_chart(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    xy_chart(path.as_ref(), title, x_label, y_label, series, true)
}

/// Scatter plot of several series (filled circles).
///
/// # Examples
///
/// ```
/// use myolattice::plot::{scatter, Series, HEIGHT, WIDTH};
/// # fn decode(p: &std::path::Path) -> (u32, u32, Vec<u8>) {
/// #     let mut r = png::Decoder::new(std::fs::File::open(p).unwrap()).read_info().unwrap();
/// #     let mut buf = vec![0; r.output_buffer_size()];
/// #     let info = r.next_frame(&mut buf).unwrap();
/// #     assert_eq!(info.color_type, png::ColorType::Rgb);
/// #     (info.width, info.height, buf)
/// # }
/// let pts: Vec<(f64, f64)> = (0..30).map(|i| ((i as f64).cos(), (i as f64).sin())).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("scatter.png");
/// // An unnamed series: no legend.
/// scatter(&p, "circle", "x", "y", &[Series { name: "", points: &pts }]).unwrap();
/// let (w, h, rgb) = decode(&p);
/// assert_eq!((w, h), (WIDTH, HEIGHT));
/// assert!(rgb.chunks(3).filter(|px| px != &[255, 255, 255]).count() > 30);
/// ```
pub fn scatter(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    xy_chart(path.as_ref(), title, x_label, y_label, series, false)
}

/// Histogram of `values` in `bins` equal bins over their range (counts on y).
///
/// Non-finite values are skipped.
///
/// # Examples
///
/// ```
/// use myolattice::plot::{histogram, HEIGHT, WIDTH};
/// # fn decode(p: &std::path::Path) -> (u32, u32, Vec<u8>) {
/// #     let mut r = png::Decoder::new(std::fs::File::open(p).unwrap()).read_info().unwrap();
/// #     let mut buf = vec![0; r.output_buffer_size()];
/// #     let info = r.next_frame(&mut buf).unwrap();
/// #     assert_eq!(info.color_type, png::ColorType::Rgb);
/// #     (info.width, info.height, buf)
/// # }
/// let v: Vec<f64> = (0..200).map(|i| (i % 10) as f64).chain([f64::NAN]).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("h.png");
/// histogram(&p, "uniform", "value", &v, 10).unwrap();
/// assert_eq!(decode(&p).0, WIDTH);
/// assert_eq!(decode(&p).1, HEIGHT);
/// ```
pub fn histogram(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    values: &[f64],
    bins: usize,
) -> Result<(), PlotError> {
    histogram_multi(path, title, x_label, &[("", values)], bins)
}

/// Overlaid histograms of several named samples with common bins over their
/// joint range (translucent bars, legend upper right when names are given).
///
/// # Examples
///
/// ```
/// use myolattice::plot::{histogram_multi, PlotError};
/// # fn decode(p: &std::path::Path) -> (u32, u32, Vec<u8>) {
/// #     let mut r = png::Decoder::new(std::fs::File::open(p).unwrap()).read_info().unwrap();
/// #     let mut buf = vec![0; r.output_buffer_size()];
/// #     let info = r.next_frame(&mut buf).unwrap();
/// #     assert_eq!(info.color_type, png::ColorType::Rgb);
/// #     (info.width, info.height, buf)
/// # }
/// let a: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
/// let b: Vec<f64> = a.iter().map(|x| x + 0.5).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("hm.png");
/// histogram_multi(&p, "shifted", "x", &[("a", &a), ("b", &b)], 15).unwrap();
/// let (_, _, rgb) = decode(&p);
/// assert!(rgb.chunks(3).any(|px| px != [255, 255, 255]));
/// // No finite value in any sample: an error, not an empty plot.
/// let e = histogram_multi(&p, "t", "x", &[("a", &[f64::INFINITY])], 5);
/// assert!(matches!(e, Err(PlotError::NoData { .. })));
/// ```
pub fn histogram_multi(
    path: impl AsRef<Path>,
    title: &str,
    x_label: &str,
    samples: &[(&str, &[f64])],
    bins: usize,
) -> Result<(), PlotError> {
    init_font();
    let path = path.as_ref();
    let finite = |v: &&f64| v.is_finite();
    let Some((lo, hi)) = range_of(
        samples
            .iter()
            .flat_map(|s| s.1.iter().filter(finite).copied()),
    ) else {
        return Err(PlotError::NoData {
            path: path.display().to_string(),
            what: "no finite values".into(),
        });
    };
    let bins = bins.max(1);
    let width = (hi - lo) / bins as f64;
    let counts: Vec<Vec<usize>> = samples
        .iter()
        .map(|s| {
            let mut c = vec![0usize; bins];
            for v in s.1.iter().filter(finite) {
                c[(((v - lo) / width) as usize).min(bins - 1)] += 1;
            }
            c
        })
        .collect();
    let cmax = counts.iter().flatten().copied().max().unwrap_or(1).max(1) as f64;
    let e = draw_err(path);
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 26))
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(lo..hi, 0.0..cmax * 1.08)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("count")
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let alpha = if samples.len() > 1 { 0.45 } else { 0.75 };
    for (si, c) in counts.iter().enumerate() {
        let colour = PALETTE[si % PALETTE.len()];
        let anno = chart
            .draw_series(c.iter().enumerate().map(|(i, &n)| {
                let x0 = lo + i as f64 * width;
                Rectangle::new(
                    [(x0, 0.0), (x0 + width, n as f64)],
                    colour.mix(alpha).filled(),
                )
            }))
            .map_err(|x| e(x.to_string()))?;
        if !samples[si].0.is_empty() {
            anno.label(samples[si].0).legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 18, y + 6)], colour.mix(alpha).filled())
            });
        }
        chart
            .draw_series(c.iter().enumerate().map(|(i, &n)| {
                let x0 = lo + i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, n as f64)], colour.stroke_width(1))
            }))
            .map_err(|x| e(x.to_string()))?;
    }
    if samples.iter().any(|s| !s.0.is_empty()) {
        chart
            .configure_series_labels()
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|x| e(x.to_string()))?;
    }
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

/// Viridis colour map at `t ∈ [0, 1]` (9 tabulated stops, linear in between).
///
/// # Examples
///
/// ```
/// use myolattice::plot::viridis;
/// // The ends of matplotlib's viridis: dark purple #440154 to yellow #fde725.
/// assert_eq!(viridis(0.0), plotters::style::RGBColor(0x44, 0x01, 0x54));
/// assert_eq!(viridis(1.0), plotters::style::RGBColor(0xfd, 0xe7, 0x25));
/// // Clamped outside [0, 1]; NaN maps to the low end.
/// assert_eq!(viridis(2.0), viridis(1.0));
/// assert_eq!(viridis(f64::NAN), viridis(0.0));
/// // Green rises monotonically along the map.
/// let g: Vec<u8> = (0..=20).map(|i| viridis(i as f64 / 20.0).1).collect();
/// assert!(g.windows(2).all(|w| w[0] <= w[1]));
/// ```
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// Orthographic view direction for [`render_polylines`].
///
/// # Examples
///
/// ```
/// use myolattice::plot::View;
/// let v = View { azimuth_deg: 30.0, elevation_deg: 45.0 };
/// let (right, up, toward) = v.basis();
/// // An orthonormal right-handed frame; `toward` points at the viewer.
/// assert!((right.cross(&up) - toward).norm() < 1e-12);
/// assert!(right.dot(&up).abs() < 1e-12 && (toward.norm() - 1.0).abs() < 1e-12);
/// assert!((toward.z - 45f64.to_radians().sin()).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Azimuth of the viewer about the z axis, degrees from +x towards +y.
    pub azimuth_deg: f64,
    /// Elevation of the viewer above the x–y plane, degrees.
    pub elevation_deg: f64,
}

impl Default for View {
    fn default() -> Self {
        Self {
            azimuth_deg: 60.0,
            elevation_deg: 20.0,
        }
    }
}

impl View {
    /// Screen-right, screen-up and towards-viewer unit vectors.
    pub fn basis(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (sa, ca) = self.azimuth_deg.to_radians().sin_cos();
        let (se, ce) = self.elevation_deg.to_radians().sin_cos();
        let right = Vector3::new(-sa, ca, 0.0);
        let up = Vector3::new(-se * ca, -se * sa, ce);
        let toward = Vector3::new(ce * ca, ce * sa, se);
        (right, up, toward)
    }
}

/// Orthographic 3-D render of polylines (e.g. fibres), each coloured by its
/// scalar in `values` (viridis over `[min, max]`), with a colourbar titled
/// `value_label`. Coordinates are drawn in the unit of `scale` (e.g. `1e3` for
/// millimetres, named in `unit`), with equal scale on both screen axes; segments
/// are painted back to front. The image is 800 pixels high, its width follows
/// the aspect ratio of the projected data.
///
/// # Examples
///
/// ```
/// use myolattice::plot::{render_polylines, viridis, View};
/// use nalgebra::Vector3;
/// # fn decode(p: &std::path::Path) -> (u32, u32, Vec<u8>) {
/// #     let mut r = png::Decoder::new(std::fs::File::open(p).unwrap()).read_info().unwrap();
/// #     let mut buf = vec![0; r.output_buffer_size()];
/// #     let info = r.next_frame(&mut buf).unwrap();
/// #     assert_eq!(info.color_type, png::ColorType::Rgb);
/// #     (info.width, info.height, buf)
/// # }
/// // Two vertical lines seen from +x (azimuth 0, elevation 0): screen x = y, screen y = z.
/// let lines = vec![
///     vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.05)],
///     vec![Vector3::new(0.0, 0.01, 0.0), Vector3::new(0.0, 0.01, 0.05)],
/// ];
/// let view = View { azimuth_deg: 0.0, elevation_deg: 0.0 };
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("r.png");
/// render_polylines(&p, "two fibres", &lines, &[0.0, 1.0], "a", view, 1e3, "mm").unwrap();
/// let (w, h, rgb) = decode(&p);
/// assert_eq!(h, 800);
/// // Left of the 150-pixel colourbar: the low value (dark purple end of the map) is drawn
/// // at y = 0, left of the high value (yellow end) at y = 10 mm.
/// let mean_column = |c: plotters::style::RGBColor| {
///     let near = |px: &[u8]| {
///         (0..3).map(|k| (px[k] as f64 - [c.0, c.1, c.2][k] as f64).powi(2)).sum::<f64>() < 40.0f64.powi(2)
///     };
///     let cols: Vec<f64> = rgb
///         .chunks(3)
///         .enumerate()
///         .filter(|(i, px)| (*i as u32 % w) < w - 150 && near(px))
///         .map(|(i, _)| (i as u32 % w) as f64)
///         .collect();
///     assert!(cols.len() > 50, "{c:?} drawn");
///     cols.iter().sum::<f64>() / cols.len() as f64
/// };
/// assert!(mean_column(viridis(0.0)) < mean_column(viridis(1.0)));
/// // One value per polyline.
/// assert!(render_polylines(&p, "t", &lines, &[0.5], "a", view, 1e3, "mm").is_err());
/// ```
#[allow(clippy::too_many_arguments)]
pub fn render_polylines(
    path: impl AsRef<Path>,
    title: &str,
    lines: &[Vec<Vector3<f64>>],
    values: &[f64],
    value_label: &str,
    view: View,
    scale: f64,
    unit: &str,
) -> Result<(), PlotError> {
    init_font();
    let path = path.as_ref();
    let nodata = |what: &str| PlotError::NoData {
        path: path.display().to_string(),
        what: what.into(),
    };
    if lines.len() != values.len() {
        return Err(nodata("one value per polyline is required"));
    }
    let (right, up, toward) = view.basis();
    let Some((v0, v1)) = range_of(values.iter().copied()) else {
        return Err(nodata("no finite values"));
    };
    // projected segments (screen x, screen y, depth, colour)
    let mut segs: Vec<Segment> = Vec::new();
    for (line, &val) in lines.iter().zip(values) {
        if !val.is_finite() {
            continue;
        }
        let c = viridis((val - v0) / (v1 - v0));
        for w in line.windows(2) {
            if !(w[0].iter().chain(w[1].iter()).all(|x| x.is_finite())) {
                continue;
            }
            let p = |q: &Vector3<f64>| (q.dot(&right) * scale, q.dot(&up) * scale);
            let depth = 0.5 * (w[0] + w[1]).dot(&toward);
            segs.push((p(&w[0]), p(&w[1]), depth, c));
        }
    }
    if segs.is_empty() {
        return Err(nodata("no finite segments"));
    }
    segs.sort_by(|a, b| a.2.total_cmp(&b.2));
    let xs = segs.iter().flat_map(|s| [s.0 .0, s.1 .0]);
    let ys = segs.iter().flat_map(|s| [s.0 .1, s.1 .1]);
    let (mut x0, mut x1) = range_of(xs).expect("finite");
    let (mut y0, mut y1) = range_of(ys).expect("finite");
    // Canvas sized to the data's aspect (equal scale on both screen axes).
    const BAR: u32 = 150;
    const MARGIN: u32 = 16;
    const XL: u32 = 55;
    const YL: u32 = 70;
    const CAP: u32 = 50;
    let height = HEIGHT + 100;
    let ph = (height - CAP - XL - 2 * MARGIN) as f64;
    let aspect = (x1 - x0) / (y1 - y0);
    let pw_target = (ph * aspect).clamp(600.0, 1400.0);
    let width = pw_target as u32 + BAR + YL + 2 * MARGIN;
    let pw = (width - BAR - YL - 2 * MARGIN) as f64;
    let (sx, sy) = ((x1 - x0) / pw, (y1 - y0) / ph);
    if sx > sy {
        let c = 0.5 * (y0 + y1);
        y0 = c - 0.5 * sx * ph;
        y1 = c + 0.5 * sx * ph;
    } else {
        let c = 0.5 * (x0 + x1);
        x0 = c - 0.5 * sy * pw;
        x1 = c + 0.5 * sy * pw;
    }
    let e = draw_err(path);
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (main, bar) = root.split_horizontally(width - BAR);
    let mut chart = ChartBuilder::on(&main)
        .caption(title, (FONT, 24))
        .margin(MARGIN)
        .x_label_area_size(XL)
        .y_label_area_size(YL)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_desc(format!("screen x ({unit})"))
        .y_desc(format!("screen y ({unit})"))
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(
            segs.iter()
                .map(|s| PathElement::new(vec![s.0, s.1], s.3.stroke_width(2))),
        )
        .map_err(|x| e(x.to_string()))?;
    // colourbar
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(70)
        .margin_bottom(70)
        .margin_right(20)
        .y_label_area_size(70)
        .caption(value_label, (FONT, 17))
        .build_cartesian_2d(0.0..1.0, v0..v1)
        .map_err(|x| e(x.to_string()))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style((FONT, 15))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let n = 100;
    cb.draw_series((0..n).map(|i| {
        let a = v0 + (v1 - v0) * i as f64 / n as f64;
        let b = v0 + (v1 - v0) * (i + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((i as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}
