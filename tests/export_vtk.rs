//! Structure checks of the VTK writers (an independent parse lives in
//! tests/python/test_bag_vtk.py).

use myolattice::export::{self, vtk, ExportError};
use nalgebra::{Matrix3, Vector3};

fn affine() -> (Matrix3<f64>, Vector3<f64>) {
    let a = Matrix3::new(0.02, 0.001, 0.0, 0.0, 0.03, 0.002, 0.001, 0.0, 0.1);
    (a, Vector3::new(0.1, -0.2, 0.3))
}

fn numbers_after(text: &str, start: &str, end: &str) -> Vec<f64> {
    let s = text.find(start).expect(start) + start.len();
    let rest = &text[s..];
    let rest = &rest[rest.find('>').unwrap() + 1..];
    let e = rest.find(end).unwrap();
    rest[..e]
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

#[test]
fn lattice_legacy_and_xml_have_every_neighbour_edge() {
    let dir = tempfile::tempdir().unwrap();
    let size = [3, 4, 5];
    let (a, b) = affine();
    let mut pts = Vec::new();
    for k in 0..5 {
        for j in 0..4 {
            for i in 0..3 {
                pts.push(a * Vector3::new(i as f64, j as f64, k as f64) + b);
            }
        }
    }
    // edges: 2*4*5 + 3*3*5 + 3*4*4 = 40 + 45 + 48
    let edges = export::lattice_edges(size);
    assert_eq!(edges.len(), 133);
    for e in &edges {
        let d = pts[e[1]] - pts[e[0]];
        // every edge is exactly one lattice step
        let step = a.try_inverse().unwrap() * d;
        let n1: f64 = step.iter().map(|x| x.abs()).sum();
        assert!((n1 - 1.0).abs() < 1e-9, "edge {e:?} step {step}");
    }
    let legacy = dir.path().join("lattice.vtk");
    export::write_lattice_points_vtk(size, &pts, &legacy).unwrap();
    let text = std::fs::read_to_string(&legacy).unwrap();
    assert!(text.starts_with("# vtk DataFile Version 3.0\n"));
    assert!(text.contains("DATASET POLYDATA\nPOINTS 60 double\n"));
    assert!(text.contains("LINES 133 399\n"));
    assert!(text.contains("CELL_DATA 133\nSCALARS direction int 1\n"));
    assert!(text.contains("POINT_DATA 60\nSCALARS i int 1\n"));
    // exact round trip of coordinates
    let line = text.lines().nth(5).unwrap();
    let xyz: Vec<f64> = line.split(' ').map(|t| t.parse().unwrap()).collect();
    assert_eq!(xyz, vec![pts[0].x, pts[0].y, pts[0].z]);

    let xml = dir.path().join("lattice.vtp");
    export::write_lattice_points_vtk(size, &pts, &xml).unwrap();
    let text = std::fs::read_to_string(&xml).unwrap();
    assert!(text.contains("NumberOfPoints=\"60\""));
    assert!(text.contains("NumberOfLines=\"133\""));
    let offs = numbers_after(&text, "Name=\"offsets\"", "</DataArray>");
    assert_eq!(offs.len(), 133);
    assert_eq!(*offs.last().unwrap(), 266.0);
    let p = numbers_after(&text, "Name=\"Points\"", "</DataArray>");
    assert_eq!(p.len(), 180);
    assert_eq!(p[3 * 59 + 2], pts[59].z);
}

#[test]
fn sampled_affine_solid_has_constant_det_j() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = affine();
    let s = export::sample_grid([4, 3, 6], |u, v, w| (a * Vector3::new(u, v, w) + b, a)).unwrap();
    assert_eq!(s.points.len(), 72);
    for d in &s.det_j {
        assert!((d - a.determinant()).abs() < 1e-15);
    }
    // ordering: u fastest
    assert_eq!(s.params[1], Vector3::new(1.0 / 3.0, 0.0, 0.0));
    assert_eq!(s.params[4], Vector3::new(0.0, 0.5, 0.0));
    for (ext, marker) in [
        (
            "vtk",
            "DATASET STRUCTURED_GRID\nDIMENSIONS 4 3 6\nPOINTS 72 double\n",
        ),
        ("vts", "<StructuredGrid WholeExtent=\"0 3 0 2 0 5\">"),
        ("vtu", "NumberOfPoints=\"72\" NumberOfCells=\"30\""),
    ] {
        let p = dir.path().join(format!("solid.{ext}"));
        export::write_sampled_vtk(&s, &p).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains(marker), "{ext}: {marker}");
        assert!(text.contains("det_J"));
    }
    let text = std::fs::read_to_string(dir.path().join("solid.vtu")).unwrap();
    let conn = numbers_after(&text, "Name=\"connectivity\"", "</DataArray>");
    assert_eq!(&conn[..8], &[0.0, 1.0, 5.0, 4.0, 12.0, 13.0, 17.0, 16.0]);
}

#[test]
fn bad_inputs_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let err = export::sample_grid([1, 3, 3], |_, _, _| (Vector3::zeros(), Matrix3::identity()))
        .unwrap_err();
    assert!(matches!(err, ExportError::Samples { .. }));
    let pts = vec![Vector3::new(0.0, f64::NAN, 0.0); 8];
    let err =
        export::write_lattice_points_vtk([2, 2, 2], &pts, &dir.path().join("a.vtp")).unwrap_err();
    assert_eq!(err.to_string(), "point 0 is not finite");
    let pts = vec![Vector3::zeros(); 8];
    let err =
        export::write_lattice_points_vtk([2, 2, 2], &pts, &dir.path().join("a.obj")).unwrap_err();
    assert!(err.to_string().contains("unsupported extension"), "{err}");
    let err =
        export::write_lattice_points_vtk([2, 2, 2], &pts, std::path::Path::new("/proc/nope/a.vtk"))
            .unwrap_err();
    assert!(err.to_string().starts_with("/proc/nope"), "{err}");
}

#[test]
fn pvd_lists_frames() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run.pvd");
    let entries = vec![
        vtk::PvdEntry {
            time: 0.0,
            part: 0,
            file: "frames/solid_000000.vtu".into(),
        },
        vtk::PvdEntry {
            time: 0.5,
            part: 1,
            file: "frames/fibres_000001.vtp".into(),
        },
    ];
    vtk::write_pvd(&p, &entries).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains(
        "<DataSet timestep=\"0.5\" group=\"\" part=\"1\" file=\"frames/fibres_000001.vtp\"/>"
    ));
    assert!(!dir.path().join("run.pvd.tmp").exists());
}

#[test]
fn box_solid_det_j_is_box_volume_and_model_export_writes_both_files() {
    use myolattice::spline::BSplineSolid;
    let dir = tempfile::tempdir().unwrap();
    let hi = Vector3::new(0.02, 0.03, 0.1);
    let solid = BSplineSolid::from_box([4, 5, 6], [3, 2, 3], Vector3::zeros(), hi);
    let s = export::sample_solid(&solid, [5, 5, 7]).unwrap();
    for (d, (x, uvw)) in s.det_j.iter().zip(s.points.iter().zip(&s.params)) {
        assert!((d - 0.02 * 0.03 * 0.1).abs() < 1e-15);
        assert!((x - hi.component_mul(uvw)).norm() < 1e-14);
    }
    let files = export::write_model_vtk(&solid, None, dir.path()).unwrap();
    assert!(files.lattice.ends_with("lattice.vtp") && files.solid.ends_with("solid.vts"));
    let stem = export::write_model_vtk(&solid, None, &dir.path().join("sub/soleus")).unwrap();
    assert_eq!(stem.lattice, dir.path().join("sub/soleus_lattice.vtp"));
    assert_eq!(stem.solid, dir.path().join("sub/soleus_solid.vts"));
    assert!(stem.solid.exists());
    let text = std::fs::read_to_string(&files.lattice).unwrap();
    assert!(text.contains("NumberOfPoints=\"120\""));
    let files =
        export::write_model_vtk(&solid, Some([3, 3, 3]), &dir.path().join("m.vtk")).unwrap();
    assert!(files.lattice.ends_with("m_lattice.vtk"));
    let text = std::fs::read_to_string(&files.solid).unwrap();
    assert!(text.contains("DIMENSIONS 3 3 3"));
    if let Ok(keep) = std::env::var("MYOLATTICE_KEEP_VTK") {
        let keep = std::path::Path::new(&keep);
        let bent = solid.map_points(|p| Vector3::new(p.x + 2.0 * p.z * p.z, p.y, p.z));
        for name in ["lattice.vtp", "lattice.vtk"] {
            export::write_lattice_vtk(&bent, &keep.join(name)).unwrap();
        }
        for name in ["solid.vts", "solid.vtk", "solid.vtu"] {
            export::write_solid_vtk(&bent, [5, 6, 7], &keep.join(name)).unwrap();
        }
    }
}
