//! Figures of `myolattice fit --report DIR`: digitized points over the fitted fibres
//! coloured by residual, and a map of the smallest det J over the parameter cube.

use std::path::Path;

use nalgebra::Vector3;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::{render_polylines, viridis, PlotError, View, FONT};

const FONT_BYTES: &[u8] = include_bytes!("DejaVuSans.ttf");

/// One fibre of the overlay: its digitized points, the fitted fibre through its
/// parameters, and its RMS residual (m).
///
/// # Examples
///
/// ```
/// use myolattice::plot::fit_report::{residual_overlay, OverlayFibre};
/// use nalgebra::Vector3;
/// // Points 0.2 mm and 0.4 mm off a straight fitted fibre: RMS = sqrt((0.2² + 0.4²) / 2) mm.
/// let fitted: Vec<_> = (0..=10).map(|i| Vector3::new(i as f64 * 0.004, 0.0, 0.0)).collect();
/// let points = vec![Vector3::new(0.01, 0.0, 2e-4), Vector3::new(0.03, 0.0, -4e-4)];
/// let residual = (points.iter().map(|p| p.z * p.z).sum::<f64>() / points.len() as f64).sqrt();
/// assert!((residual - (0.1e-6f64).sqrt()).abs() < 1e-15);
/// let fibre = OverlayFibre { points, fitted, residual };
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("overlay.png");
/// residual_overlay(&p, "fit", &[fibre.clone(), OverlayFibre { residual: 0.0, ..fibre }]).unwrap();
/// assert_eq!(&std::fs::read(&p).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
/// ```
#[derive(Debug, Clone)]
pub struct OverlayFibre {
    /// Digitized points (m).
    pub points: Vec<Vector3<f64>>,
    /// The fitted fibre (u-curve of the solid), sampled (m).
    pub fitted: Vec<Vector3<f64>>,
    /// RMS distance of the points to the solid (m).
    pub residual: f64,
}

/// Draws the fitted fibres and small crosses at the digitized points, both coloured by
/// the fibre's RMS residual (mm), in an orthographic view.
///
/// # Examples
/// ```
/// use myolattice::plot::fit_report::{residual_overlay, OverlayFibre};
/// use nalgebra::Vector3;
/// let f = |y: f64, r: f64| OverlayFibre {
///     points: vec![Vector3::new(0.0, y, 0.0), Vector3::new(0.02, y, 0.001)],
///     fitted: vec![Vector3::new(0.0, y, 0.0), Vector3::new(0.02, y, 0.0)],
///     residual: r,
/// };
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("o.png");
/// residual_overlay(&p, "fit", &[f(0.0, 1e-4), f(0.005, 3e-4)]).unwrap();
/// assert!(std::fs::metadata(&p).unwrap().len() > 1000);
/// ```
pub fn residual_overlay(
    path: impl AsRef<Path>,
    title: &str,
    fibres: &[OverlayFibre],
) -> Result<(), PlotError> {
    let mut lines = Vec::new();
    let mut values = Vec::new();
    // cross size: 1 % of the bounding-box diagonal
    let (lo, hi) = fibres.iter().flat_map(|f| &f.points).fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    let r = 0.005 * (hi - lo).norm();
    for f in fibres {
        let v = f.residual * 1e3;
        lines.push(f.fitted.clone());
        values.push(v);
        for p in &f.points {
            for e in [Vector3::x(), Vector3::y(), Vector3::z()] {
                lines.push(vec![p - e * r, p + e * r]);
                values.push(v);
            }
        }
    }
    render_polylines(
        path,
        title,
        &lines,
        &values,
        "fibre RMS residual (mm)",
        View::default(),
        1e3,
        "mm",
    )
}

/// Three panels of min det J / median over the third parameter: (u, v) minimised
/// over w, (u, w) over v, (v, w) over u. `dets` holds det J on the `n³` grid of
/// [`crate::architecture::unit_grid`] (index `i + n(j + n k)`), `median` the scale.
/// Cells with det J ≤ 0 are drawn red.
///
/// # Examples
/// ```
/// let n = 5;
/// let dets: Vec<f64> = (0..n * n * n).map(|i| 1.0 + (i % 7) as f64).collect();
/// let dir = tempfile::tempdir().unwrap();
/// let p = dir.path().join("d.png");
/// myolattice::plot::fit_report::det_map(&p, "det J", &dets, n, 4.0).unwrap();
/// assert!(std::fs::metadata(&p).unwrap().len() > 1000);
/// ```
pub fn det_map(
    path: impl AsRef<Path>,
    title: &str,
    dets: &[f64],
    n: usize,
    median: f64,
) -> Result<(), PlotError> {
    let path = path.as_ref();
    let _ = register_font(FONT, FontStyle::Normal, FONT_BYTES);
    let e = |x: String| PlotError::Draw {
        path: path.display().to_string(),
        message: x,
    };
    if dets.len() != n * n * n || n < 2 {
        return Err(PlotError::NoData {
            path: path.display().to_string(),
            what: "det J grid of the wrong size".into(),
        });
    }
    let idx = |i: usize, j: usize, k: usize| i + n * (j + n * k);
    let mut maps = vec![vec![f64::INFINITY; n * n]; 3];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let d = dets[idx(i, j, k)] / median;
                maps[0][i + n * j] = maps[0][i + n * j].min(d);
                maps[1][i + n * k] = maps[1][i + n * k].min(d);
                maps[2][j + n * k] = maps[2][j + n * k].min(d);
            }
        }
    }
    let vmax = maps
        .iter()
        .flatten()
        .copied()
        .filter(|x| x.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let root = BitMapBackend::new(path, (1500, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let root = root
        .titled(
            &format!("{title} (min det J / median; red: det J <= 0; max shown {vmax:.2})"),
            (FONT, 22),
        )
        .map_err(|x| e(x.to_string()))?;
    let panels = root.split_evenly((1, 3));
    let names = [
        ("u", "v", "min over w"),
        ("u", "w", "min over v"),
        ("v", "w", "min over u"),
    ];
    for (p, (area, (xa, ya, cap))) in panels.iter().zip(names).enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(cap, (FONT, 18))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(xa)
            .y_desc(ya)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        let h = 1.0 / (n - 1) as f64;
        let map = &maps[p];
        chart
            .draw_series((0..n * n).map(|c| {
                let (a, b) = ((c % n) as f64 * h, (c / n) as f64 * h);
                let d = map[c];
                let colour = if d > 0.0 {
                    viridis(d / vmax)
                } else {
                    RGBColor(220, 30, 30)
                };
                Rectangle::new(
                    [
                        ((a - 0.5 * h).max(0.0), (b - 0.5 * h).max(0.0)),
                        ((a + 0.5 * h).min(1.0), (b + 0.5 * h).min(1.0)),
                    ],
                    colour.filled(),
                )
            }))
            .map_err(|x| e(x.to_string()))?;
    }
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}
