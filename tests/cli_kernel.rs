//! CLI tests of the kernel commands: eval, volume, export, and --help everywhere.

use myolattice::model::MuscleModel;
use myolattice::spline::BSplineSolid;
use nalgebra::Vector3;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_myolattice"))
}

fn block_model(dir: &std::path::Path) -> std::path::PathBuf {
    let solid = BSplineSolid::from_box(
        [4, 5, 6],
        [3, 2, 3],
        Vector3::new(0.01, 0.02, 0.03),
        Vector3::new(0.04, 0.06, 0.13),
    );
    // shear it so the Jacobian is not diagonal
    let solid = solid.map_points(|p| Vector3::new(p.x + 0.2 * p.z, p.y - 0.1 * p.x, p.z));
    let path = dir.join("block.yaml");
    MuscleModel::new("block", "posterior", solid)
        .save(&path)
        .unwrap();
    path
}

#[test]
fn every_subcommand_has_help() {
    for sub in [
        "eval", "volume", "export", "fit", "measure", "simulate", "curves", "node",
    ] {
        let out = bin().args([sub, "--help"]).output().unwrap();
        assert!(out.status.success(), "{sub} --help failed");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Usage"), "{sub}: {text}");
    }
}

#[test]
fn volume_of_a_sheared_box() {
    let dir = tempfile::tempdir().unwrap();
    let model = block_model(dir.path());
    let out = bin()
        .args(["volume", model.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: f64 = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
    // det of the shear map [[1,0,0.2],[-0.1,1,0],[0,0,1]] is 1 (+0.02·0 …): compute it
    let m = nalgebra::Matrix3::new(1.0, 0.0, 0.2, -0.1, 1.0, 0.0, 0.0, 0.0, 1.0);
    let want = 0.03 * 0.04 * 0.10 * m.determinant();
    assert!((v - want).abs() < 1e-15, "{v} vs {want}");
}

#[test]
fn eval_writes_points_and_jacobians() {
    let dir = tempfile::tempdir().unwrap();
    let model = block_model(dir.path());
    let params = dir.path().join("p.csv");
    std::fs::write(&params, "u,v,w\n0,0,0\n0.5,0.25,0.75\n1,1,1\n").unwrap();
    let out = bin()
        .args([
            "eval",
            model.to_str().unwrap(),
            "--params",
            params.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "u,v,w,x,y,z,dx_du,dx_dv,dx_dw,dy_du,dy_dv,dy_dw,dz_du,dz_dv,dz_dw"
    );
    let m = nalgebra::Matrix3::new(1.0, 0.0, 0.2, -0.1, 1.0, 0.0, 0.0, 0.0, 1.0);
    let span = nalgebra::Matrix3::from_diagonal(&Vector3::new(0.03, 0.04, 0.10));
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        assert_eq!(v.len(), 15);
        let p = Vector3::new(0.01, 0.02, 0.03) + span * Vector3::new(v[0], v[1], v[2]);
        let x = m * p;
        assert!((Vector3::new(v[3], v[4], v[5]) - x).norm() < 1e-14);
        let j = m * span;
        for r in 0..3 {
            for c in 0..3 {
                assert!((v[6 + 3 * r + c] - j[(r, c)]).abs() < 1e-13, "J[{r}][{c}]");
            }
        }
    }
}

#[test]
fn eval_errors_name_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let model = block_model(dir.path());
    let cases = [
        ("u,v\n0,0\n", "missing column `w`"),
        ("u,v,w\n0,0,0\n0.5,1.5,0\n", "row 3, column `v`"),
        ("u,v,w\n0,0,0\n0.5,abc,0\n", "row 3, column `v`"),
    ];
    for (text, want) in cases {
        let params = dir.path().join("bad.csv");
        std::fs::write(&params, text).unwrap();
        let out = bin()
            .args([
                "eval",
                model.to_str().unwrap(),
                "--params",
                params.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want) && err.contains("bad.csv"), "{err}");
    }
    // a broken model names the file and field
    let broken = dir.path().join("broken.yaml");
    let text = std::fs::read_to_string(&model).unwrap().replacen(
        "format: myolattice-model",
        "format: nope",
        1,
    );
    std::fs::write(&broken, text).unwrap();
    let out = bin()
        .args(["volume", broken.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.yaml") && err.contains("format"),
        "{err}"
    );
}

#[test]
fn export_writes_paraview_files() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("vtk/soleus");
    let out = bin()
        .args([
            "export",
            "models/soleus.yaml",
            "--vtk",
            stem.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lattice = std::fs::read_to_string(dir.path().join("vtk/soleus_lattice.vtk")).unwrap();
    assert!(lattice.starts_with("# vtk DataFile Version"));
    assert!(lattice.contains("POINTS 360"));
    let solid = std::fs::read_to_string(dir.path().join("vtk/soleus_solid.vts")).unwrap();
    assert!(
        solid.contains("<VTKFile") && solid.contains("StructuredGrid") && solid.contains("det_J")
    );
}
