//! `myolattice fit` on real-looking digitizations (issue 13): `--lattice auto`,
//! `--report DIR`, and the diagnosis of a data set whose CVSF folds.

use std::path::Path;
use std::process::Command;

use myolattice::architecture::synthetic::{issue13_digitised, issue13_muscle};
use myolattice::architecture::FibreSet;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_myolattice"))
}

/// Writes `set` as CSV; returns the CSV rows (1-based lines, header = 1) of every
/// `(layer, fibre)` in file order.
fn write_csv(set: &FibreSet, path: &Path) -> std::collections::BTreeMap<(i64, i64), Vec<u64>> {
    let text = FibreSet::to_csv_string(std::slice::from_ref(set), &[]);
    std::fs::write(path, &text).unwrap();
    let mut rows = std::collections::BTreeMap::<(i64, i64), Vec<u64>>::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        rows.entry((c[1].parse().unwrap(), c[2].parse().unwrap()))
            .or_default()
            .push(i as u64 + 1);
    }
    rows
}

fn run(args: &[&std::ffi::OsStr]) -> (bool, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn png_size(path: &Path) -> (u32, u32, usize) {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let bytes = &buf[..info.buffer_size()];
    // number of distinct pixel values: a blank image has one
    let px = info.color_type.samples();
    let distinct: std::collections::BTreeSet<&[u8]> = bytes.chunks(px).collect();
    (info.width, info.height, distinct.len())
}

/// `--lattice auto` reports every lattice it tried, in order of size, and picks the first
/// (smallest) whose RMS distance to the CVSF is at most the noise level within the
/// condition limit; `--report DIR` writes the JSON, per-fibre residuals and both images.
#[test]
fn lattice_auto_and_report_dir_on_the_issue13_muscle() {
    let dir = tempfile::tempdir().unwrap();
    let set = issue13_digitised(13);
    let csv = dir.path().join("issue13.csv");
    let rows = write_csv(&set, &csv);
    let model = dir.path().join("m.yaml");
    let report = dir.path().join("report");
    let (ok, stdout, stderr) = run(&[
        "fit".as_ref(),
        csv.as_os_str(),
        "--lattice".as_ref(),
        "auto".as_ref(),
        "-o".as_ref(),
        model.as_os_str(),
        "--report".as_ref(),
        report.as_os_str(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("--lattice auto tried"), "{stdout}");
    assert!(stdout.contains("-> chosen"), "{stdout}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("report.json")).unwrap())
            .unwrap();
    let noise = json["noise_sd_m"].as_f64().unwrap();
    // the estimate is close to the digitizer's 0.2 mm
    assert!((noise / 0.2e-3 - 1.0).abs() < 0.3, "{noise}");
    let target = 3f64.sqrt() * noise;
    let tried = json["lattices_tried"].as_array().unwrap();
    assert!(!tried.is_empty(), "{json}");
    let chosen = tried
        .iter()
        .position(|t| t["rejected"].as_str().unwrap().is_empty())
        .expect("a lattice was accepted");
    assert_eq!(
        chosen,
        tried.len() - 1,
        "the search stops at the first accepted lattice"
    );
    let count = |t: &serde_json::Value| -> u64 {
        t["size"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .product()
    };
    for w in tried.windows(2) {
        assert!(count(&w[0]) <= count(&w[1]), "not in order of size: {json}");
    }
    for t in &tried[..chosen] {
        // every smaller lattice was rejected for a stated reason that holds
        let why = t["rejected"].as_str().unwrap();
        match (t["rms_m"].as_f64(), t["condition_number"].as_f64()) {
            (Some(rms), Some(cond)) => assert!(
                rms > target || cond > 1e6,
                "{t} rejected ({why}) though within target {target}"
            ),
            _ => assert!(!why.is_empty()),
        }
    }
    let c = &tried[chosen];
    assert!(c["rms_m"].as_f64().unwrap() <= target, "{c}");
    assert!(c["condition_number"].as_f64().unwrap() <= 1e6, "{c}");
    let size: Vec<usize> = c["size"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    let loaded = myolattice::model::MuscleModel::load(&model).unwrap();
    assert_eq!(loaded.solid.size().to_vec(), size);
    // the solid measures the muscle: volume within 2 %
    let truth = issue13_muscle().halves[0].volume().unwrap();
    let vol = loaded.solid.volume();
    assert!((vol / truth - 1.0).abs() < 0.02, "{vol} vs {truth}");

    // residuals.csv: one row per fibre, with its CSV rows and finite residuals
    let text = std::fs::read_to_string(report.join("residuals.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let body: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(body.len(), set.fibre_count());
    let mut seen = std::collections::BTreeSet::new();
    for r in &body {
        let key: (i64, i64) = (
            r[col("layer")].parse().unwrap(),
            r[col("fibre")].parse().unwrap(),
        );
        assert!(seen.insert(key), "fibre {key:?} twice");
        let file_rows = &rows[&key];
        assert_eq!(r[col("points")].parse::<usize>().unwrap(), file_rows.len());
        assert_eq!(r[col("first_row")].parse::<u64>().unwrap(), file_rows[0]);
        assert_eq!(
            r[col("last_row")].parse::<u64>().unwrap(),
            *file_rows.last().unwrap()
        );
        let rms: f64 = r[col("rms_m")].parse().unwrap();
        let max: f64 = r[col("max_m")].parse().unwrap();
        assert!(rms.is_finite() && rms > 0.0 && rms <= max + 1e-12, "{r:?}");
        // noise is 0.2 mm per coordinate: no fibre is centimetres off
        assert!(max < 5e-3, "{r:?}");
        assert!(file_rows.contains(&r[col("max_row")].parse::<u64>().unwrap()));
    }
    // the images decode, have the documented sizes and are not blank
    let (w, h, distinct) = png_size(&report.join("overlay.png"));
    assert!(w > 300 && h == myolattice::plot::HEIGHT + 100, "{w}x{h}");
    assert!(distinct > 10, "overlay has {distinct} colours");
    let (w, h, distinct) = png_size(&report.join("detj_map.png"));
    assert_eq!((w, h), (1500, 560));
    assert!(distinct > 10, "det J map has {distinct} colours");
}

/// A fibre digitized backwards folds the CVSF: the error names its layer, fibre and
/// CSV rows and suggests --noise (or removing the rows), and no model is written.
#[test]
fn folding_data_set_is_diagnosed_by_layer_fibre_and_rows() {
    let dir = tempfile::tempdir().unwrap();
    let mut set = issue13_muscle().digitised(5).remove(0);
    set.layers[2].fibres[5].points.reverse();
    let csv = dir.path().join("folded.csv");
    let rows = write_csv(&set, &csv);
    let model = dir.path().join("m.yaml");
    let (ok, stdout, stderr) = run(&[
        "fit".as_ref(),
        csv.as_os_str(),
        "-o".as_ref(),
        model.as_os_str(),
    ]);
    assert!(!ok, "{stdout}");
    assert!(!model.exists());
    assert!(
        stderr.contains("layer 2") && stderr.contains("fibre 5"),
        "{stderr}"
    );
    let named = &rows[&(2, 5)];
    assert!(
        named.iter().any(|r| stderr.contains(&format!(" {r}"))),
        "rows {named:?} not named: {stderr}"
    );
    assert!(stderr.contains("--noise"), "{stderr}");
    assert!(stderr.contains(&csv.display().to_string()), "{stderr}");
}
