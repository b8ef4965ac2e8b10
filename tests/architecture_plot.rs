//! The PNG helpers of `myolattice::plot` (bundled font, no system fonts).

use myolattice::plot::{
    histogram, histogram_multi, line_chart, render_polylines, scatter, viridis, PlotError, Series,
    View, HEIGHT, WIDTH,
};
use nalgebra::Vector3;

/// Width and height from the PNG's IHDR chunk.
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
    (w, h)
}

fn out_dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn line_chart_scatter_and_histograms_write_pngs() {
    let dir = out_dir();
    let a: Vec<(f64, f64)> = (0..200)
        .map(|i| (i as f64 * 0.01, (i as f64 * 0.05).sin()))
        .collect();
    let b: Vec<(f64, f64)> = (0..200)
        .map(|i| (i as f64 * 0.01, 0.5 * (i as f64 * 0.03).cos()))
        .collect();
    let series = [
        Series {
            name: "sin",
            points: &a,
        },
        Series {
            name: "cos/2",
            points: &b,
        },
    ];
    let p = dir.path().join("line.png");
    line_chart(&p, "Two curves", "time (s)", "value", &series).unwrap();
    assert_eq!(png_size(&p), (WIDTH, HEIGHT));
    let p = dir.path().join("scatter.png");
    scatter(&p, "Scatter", "x", "y", &series).unwrap();
    assert_eq!(png_size(&p), (WIDTH, HEIGHT));
    let vals: Vec<f64> = (0..1000)
        .map(|i| ((i * 7919) % 1000) as f64 / 10.0)
        .collect();
    let p = dir.path().join("hist.png");
    histogram(&p, "Histogram", "value", &vals, 20).unwrap();
    assert_eq!(png_size(&p), (WIDTH, HEIGHT));
    let p = dir.path().join("hist2.png");
    histogram_multi(&p, "Two", "value", &[("a", &vals), ("b", &vals[..500])], 25).unwrap();
    assert!(std::fs::metadata(&p).unwrap().len() > 5000);
    // non-finite points are skipped, not drawn or panicked on
    let bad = [
        (0.0, 1.0),
        (f64::NAN, 2.0),
        (1.0, f64::INFINITY),
        (2.0, 3.0),
    ];
    line_chart(
        dir.path().join("nan.png"),
        "t",
        "x",
        "y",
        &[Series {
            name: "",
            points: &bad,
        }],
    )
    .unwrap();
    // a constant series still has a valid range
    let flat = [(0.0, 1.0), (1.0, 1.0)];
    line_chart(
        dir.path().join("flat.png"),
        "t",
        "x",
        "y",
        &[Series {
            name: "flat",
            points: &flat,
        }],
    )
    .unwrap();
}

#[test]
fn nothing_to_plot_is_an_error_not_a_panic() {
    let dir = out_dir();
    let e = line_chart(
        dir.path().join("e.png"),
        "t",
        "x",
        "y",
        &[Series {
            name: "n",
            points: &[(f64::NAN, 0.0)],
        }],
    )
    .unwrap_err();
    assert!(matches!(e, PlotError::NoData { .. }));
    assert!(e.to_string().contains("e.png"));
    assert!(histogram(dir.path().join("h.png"), "t", "x", &[], 10).is_err());
    assert!(render_polylines(
        dir.path().join("r.png"),
        "t",
        &[vec![Vector3::zeros()]],
        &[],
        "v",
        View::default(),
        1.0,
        "m"
    )
    .is_err());
    // unwritable path: a draw error naming the file
    let e = line_chart(
        "/nonexistent-dir/x.png",
        "t",
        "x",
        "y",
        &[Series {
            name: "n",
            points: &[(0.0, 0.0), (1.0, 1.0)],
        }],
    )
    .unwrap_err();
    assert!(matches!(e, PlotError::Draw { .. }), "{e}");
}

#[test]
fn render_of_a_helix_bundle_keeps_equal_aspect() {
    let dir = out_dir();
    let mut lines = Vec::new();
    let mut vals = Vec::new();
    for k in 0..40 {
        let phase = k as f64 * 0.3;
        let line: Vec<Vector3<f64>> = (0..50)
            .map(|i| {
                let t = i as f64 / 49.0;
                Vector3::new(
                    0.01 * (phase + 6.0 * t).cos(),
                    0.01 * (phase + 6.0 * t).sin(),
                    0.1 * t,
                )
            })
            .collect();
        lines.push(line);
        vals.push(k as f64);
    }
    let p = dir.path().join("render.png");
    render_polylines(
        &p,
        "Helices",
        &lines,
        &vals,
        "index",
        View {
            azimuth_deg: 30.0,
            elevation_deg: 10.0,
        },
        1e3,
        "mm",
    )
    .unwrap();
    let (w, h) = png_size(&p);
    assert_eq!(h, HEIGHT + 100);
    assert!((600..=1800).contains(&w), "{w}");
    // viridis ends
    assert_eq!(viridis(0.0), plotters::style::RGBColor(68, 1, 84));
    assert_eq!(viridis(1.0), plotters::style::RGBColor(253, 231, 37));
    assert_eq!(viridis(f64::NAN), viridis(0.0));
    if let Ok(keep) = std::env::var("MYOLATTICE_KEEP_PLOTS") {
        std::fs::copy(&p, std::path::Path::new(&keep).join("render.png")).unwrap();
        line_chart(
            std::path::Path::new(&keep).join("line.png"),
            "Two curves",
            "time (s)",
            "value",
            &[Series {
                name: "sin",
                points: &(0..200)
                    .map(|i| (i as f64 * 0.01, (i as f64 * 0.05).sin()))
                    .collect::<Vec<_>>(),
            }],
        )
        .unwrap();
    }
}
