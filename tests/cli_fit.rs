//! `myolattice fit` and `myolattice measure` end to end.

use std::process::Command;

use myolattice::architecture::synthetic::{shuffled_csv, PennateMuscle};
use myolattice::model::{Face, MuscleModel};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_myolattice"))
}

fn to_mm(csv: &str) -> String {
    let mut out = String::new();
    for (i, line) in csv.lines().enumerate() {
        if i == 0 {
            out += line;
        } else {
            let c: Vec<&str> = line.split(',').collect();
            let x: Vec<String> = c[4..]
                .iter()
                .map(|v| format!("{}", v.parse::<f64>().unwrap() * 1e3))
                .collect();
            out += &format!("{},{},{},{},{}", c[0], c[1], c[2], c[3], x.join(","));
        }
        out.push('\n');
    }
    out
}

#[test]
fn fit_then_measure_synthetic_muscle() {
    let dir = tempfile::tempdir().unwrap();
    let m = PennateMuscle::default();
    let set = m.digitise(&Default::default());
    let csv = dir.path().join("fibres_mm.csv");
    std::fs::write(&csv, to_mm(&shuffled_csv(std::slice::from_ref(&set), 5))).unwrap();
    let model = dir.path().join("muscle.yaml");
    let report = dir.path().join("fit.json");
    let out = bin()
        .args([
            "fit",
            csv.to_str().unwrap(),
            "--lattice",
            "6x6x8",
            "--degree",
            "3",
            "--units",
            "mm",
            "-o",
        ])
        .arg(&model)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("fit error: RMS"), "{stdout}");
    let loaded = MuscleModel::load(&model).unwrap();
    assert_eq!(loaded.aponeuroses, vec![Face::U0, Face::U1]);
    assert_eq!(loaded.region, "synthetic");
    assert_eq!(loaded.solid.size(), [6, 6, 8]);
    let vol = loaded.solid.volume();
    assert!((vol - m.volume()).abs() < 0.02 * m.volume());
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let rms = rep["fit_error_rms_m"].as_f64().unwrap();
    assert!(rms > 0.0 && rms < 1e-3, "{rep}");
    assert!(rep["fit_error_max_m"].as_f64().unwrap() >= rms);
    assert_eq!(rep["points"].as_u64().unwrap() as usize, set.point_count());

    let outdir = dir.path().join("measure");
    let out = bin()
        .arg("measure")
        .arg(&model)
        .args(["--fibres", "120", "-o"])
        .arg(&outdir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fibres = std::fs::read_to_string(outdir.join("fibres.csv")).unwrap();
    let mut lines = fibres.lines();
    assert_eq!(
        lines.next().unwrap(),
        "region,model,v,w,length_m,pennation_start_deg,pennation_end_deg"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 120);
    let seeds = myolattice::architecture::sobol_seeds(120);
    let mut mean_len = 0.0;
    for (r, s) in rows.iter().zip(&seeds) {
        assert_eq!(r[0], "synthetic");
        assert!((r[2].parse::<f64>().unwrap() - s[0]).abs() < 1e-12);
        assert!((r[3].parse::<f64>().unwrap() - s[1]).abs() < 1e-12);
        let (l, tl) = (r[4].parse::<f64>().unwrap(), m.truth_at(s[0], s[1]).0);
        assert!((l - tl).abs() < 0.03 * tl, "{l} vs {tl}");
        mean_len += l / 120.0;
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(outdir.join("summary.json")).unwrap())
            .unwrap();
    let st = &summary["regions"]["synthetic"]["fibre_length_m"];
    assert!((st["mean"].as_f64().unwrap() - mean_len).abs() < 1e-9);
    for k in ["mean", "sd", "min", "max"] {
        assert!(summary["regions"]["synthetic"]["pennation_start_deg"][k].is_number());
        assert!(summary["regions"]["synthetic"]["pennation_end_deg"][k].is_number());
    }
    for png in [
        "pennation_histogram.png",
        "length_vs_pennation.png",
        "fibres_3d.png",
    ] {
        let bytes = std::fs::read(outdir.join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png}");
        assert!(bytes.len() > 10_000, "{png} suspiciously small");
    }
}

#[test]
fn fit_errors_name_row_and_options() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("bad.csv");
    std::fs::write(
        &csv,
        "layer,fibre,point,x,y,z\n0,0,0,0,0,0\n0,0,1,1,0,0\n0,0,1,2,0,0\n",
    )
    .unwrap();
    let out = bin()
        .arg("fit")
        .arg(&csv)
        .arg("-o")
        .arg(dir.path().join("m.yaml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("row 4") && err.contains("duplicate"), "{err}");

    let out = bin()
        .arg("fit")
        .arg(&csv)
        .args(["--lattice", "6x6", "-o", "x.yaml"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("NUxNVxNW"));

    // two regions: --region is required and the faces can be chosen
    let m = PennateMuscle::default();
    let mut a = m.digitise(&Default::default());
    let mut b = a.clone();
    a.region = "one".into();
    b.region = "two".into();
    std::fs::write(
        &csv,
        myolattice::architecture::FibreSet::to_csv_string(&[a, b], &["two regions"]),
    )
    .unwrap();
    let model = dir.path().join("two.json");
    let out = bin()
        .arg("fit")
        .arg(&csv)
        .arg("-o")
        .arg(&model)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--region"));
    let out = bin()
        .arg("fit")
        .arg(&csv)
        .args([
            "--region",
            "two",
            "--lattice",
            "5x5x5",
            "--aponeuroses",
            "U1",
            "-o",
        ])
        .arg(&model)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let loaded = MuscleModel::load(&model).unwrap();
    assert_eq!(loaded.region, "two");
    assert_eq!(loaded.aponeuroses, vec![Face::U1]);
}

#[test]
fn measure_bundled_soleus_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["measure", "--fibres", "64", "--no-plots", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    let p = &summary["regions"]["posterior"];
    let len = p["fibre_length_m"]["mean"].as_f64().unwrap();
    assert!((0.030..=0.045).contains(&len), "{len}");
    for k in ["pennation_start_deg", "pennation_end_deg"] {
        let a = p[k]["mean"].as_f64().unwrap();
        assert!((20.0..=40.0).contains(&a), "{k} {a}");
    }
}
