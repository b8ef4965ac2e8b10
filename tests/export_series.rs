//! VTK time series and PNG frames: from raw data on a box solid, and end to
//! end from the bundled soleus driven by EMG with a bag recorded alongside.

use myolattice::export::{ColourBy, SeriesOptions, VtkSeries};
use myolattice::mechanics::FibreState;
use myolattice::spline::BSplineSolid;
use nalgebra::Vector3;

fn numbers(text: &str, name: &str) -> Vec<f64> {
    let s = text.find(&format!("Name=\"{name}\"")).unwrap();
    let rest = &text[s..];
    let rest = &rest[rest.find('>').unwrap() + 1..];
    rest[..rest.find("</DataArray>").unwrap()]
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

#[test]
fn raw_series_writes_frames_pvd_and_pngs() {
    let tmp = tempfile::tempdir().unwrap();
    let hi = Vector3::new(0.02, 0.03, 0.1);
    let rest = BSplineSolid::from_box([4, 4, 5], [2, 2, 3], Vector3::zeros(), hi);
    let opts = SeriesOptions {
        samples: Some([4, 4, 6]),
        every: 5,
        png_times: vec![0.0105, 0.002],
        colour_by: ColourBy::Pennation,
        ..Default::default()
    };
    let mut series = VtkSeries::create(tmp.path().join("s"), &rest, opts).unwrap();
    for step in 1..=20 {
        let t = step as f64 * 1e-3;
        // uniform stretch along z by (1 + t): det J ratio = 1 + t
        let cps: Vec<_> = rest
            .points()
            .iter()
            .map(|p| Vector3::new(p.x, p.y, p.z * (1.0 + t)))
            .collect();
        let fibres: Vec<Vec<Vector3<f64>>> = (0..3)
            .map(|f| {
                (0..5)
                    .map(|s| Vector3::new(0.005 * f as f64, 0.01, 0.02 * s as f64 * (1.0 + t)))
                    .collect()
            })
            .collect();
        let states: Vec<FibreState> = (0..3)
            .map(|f| FibreState {
                pennation: 0.3 + 0.1 * f as f64,
                activation: t * 10.0,
                length: 0.08,
                ..Default::default()
            })
            .collect();
        series.observe_raw(t, &cps, &fibres, &states).unwrap();
    }
    assert_eq!(series.frame_count(), 4); // calls 1, 6, 11, 16
    assert_eq!(series.pngs().len(), 2);
    let pngs = series.pngs().to_vec();
    let pvd = series.finish().unwrap();
    let text = std::fs::read_to_string(&pvd).unwrap();
    assert_eq!(text.matches("<DataSet").count(), 8);
    assert!(
        text.contains("timestep=\"0.006\" group=\"\" part=\"0\" file=\"frames/solid_000001.vtu\"")
    );
    let vtu = std::fs::read_to_string(tmp.path().join("s/frames/solid_000003.vtu")).unwrap();
    for r in numbers(&vtu, "J_ratio") {
        assert!((r - 1.016).abs() < 1e-12, "{r}");
    }
    let vtp = std::fs::read_to_string(tmp.path().join("s/frames/fibres_000002.vtp")).unwrap();
    assert_eq!(numbers(&vtp, "pennation"), vec![0.3, 0.4, 0.5]);
    assert_eq!(numbers(&vtp, "offsets"), vec![5.0, 10.0, 15.0]);
    for p in &pngs {
        let bytes = std::fs::read(p).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{}", p.display());
    }
    assert!(pngs[0].ends_with("frame_0.002s_pennation.png"));
}
