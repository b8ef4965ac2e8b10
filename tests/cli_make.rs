//! `myolattice make` end to end (issue 16, point 1): every architecture kind of
//! `config/specs/` is generated, fitted through `fit`'s path, measured back with
//! `myolattice measure`, and compared with the closed-form truths of its spec
//! (`architecture::parametric`): fibre length within 2 %, angles to both end faces
//! within 1.5° (over all fibres, and over the proximal and distal fifths where the
//! gradients are), volume within 1 %, and the requested values at both ends of the
//! gradients. Bad specs give errors naming the file, the field and the value.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
use myolattice::architecture::{fibre_length, pennation, FibreEnd};
use myolattice::mechanics::{MechanicsConfig, Muscle};
use myolattice::model::{Face, MuscleModel};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_myolattice"))
}

fn spec_path(kind: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("config/specs/{kind}.yaml"))
}

/// One row of measure's fibres.csv.
struct Row {
    region: String,
    v: f64,
    w: f64,
    length: f64,
    start_deg: f64,
    end_deg: f64,
}

fn read_measure(dir: &Path) -> (Vec<Row>, serde_json::Value) {
    let text = std::fs::read_to_string(dir.join("fibres.csv")).unwrap();
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let f = |i: usize| c[i].parse::<f64>().unwrap();
        rows.push(Row {
            region: c[0].to_string(),
            v: f(2),
            w: f(3),
            length: f(4),
            start_deg: f(5),
            end_deg: f(6),
        });
    }
    let summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    (rows, summary)
}

#[derive(Default)]
struct Acc {
    n: f64,
    len: f64,
    len_true: f64,
    s: f64,
    s_true: f64,
    e: f64,
    e_true: f64,
}

impl Acc {
    fn check(&self, what: &str) -> String {
        let n = self.n;
        assert!(n >= 10.0, "{what}: only {n} fibres");
        let (l, lt) = (self.len / n, self.len_true / n);
        let (s, st) = (self.s / n, self.s_true / n);
        let (e, et) = (self.e / n, self.e_true / n);
        let line = format!(
            "{what}: {n} fibres, length {:.3} vs {:.3} mm ({:+.3} %), U0 {s:.3} vs {st:.3}° ({:+.3}°), U1 {e:.3} vs {et:.3}° ({:+.3}°)",
            l * 1e3,
            lt * 1e3,
            (l - lt) / lt * 100.0,
            s - st,
            e - et
        );
        assert!(((l - lt) / lt).abs() < 0.02, "{line}");
        assert!((s - st).abs() < 1.5, "{line}");
        assert!((e - et).abs() < 1.5, "{line}");
        line
    }
}

/// make → measure → compare, for one shipped spec.
fn make_and_measure(kind: &str) {
    make_and_measure_file(kind, &spec_path(kind), true);
}

/// As [`make_and_measure`] for a spec file of kind `kind`; `single_fibres` also checks the
/// one fibre at each end of the gradient (noise-free digitizations only: under noise a
/// single edge fibre's end angle scatters by about a degree, so only bin means are held).
fn make_and_measure_file(kind: &str, spec_file: &Path, single_fibres: bool) {
    let spec = MuscleSpec::load(spec_file).unwrap();
    let muscle = spec.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["make", spec_file.to_str().unwrap(), "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "make {kind}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("fibres.csv").is_file());
    let models: Vec<PathBuf> = muscle
        .compartments
        .iter()
        .map(|c| dir.path().join(format!("{}.yaml", c.region)))
        .collect();
    let mdir = dir.path().join("measure");
    let out = bin()
        .arg("measure")
        .args(&models)
        .args(["--fibres", "160", "--no-plots", "-o"])
        .arg(&mdir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "measure {kind}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (rows, summary) = read_measure(&mdir);
    let mut lines = Vec::new();
    for (c, path) in muscle.compartments.iter().zip(&models) {
        let model = MuscleModel::load(path).unwrap();
        let solid = &model.solid;
        // every measured fibre against the truth of the fibre it starts on
        let mut bins: BTreeMap<&str, Acc> = BTreeMap::new();
        for r in rows.iter().filter(|r| r.region == c.region) {
            let t = c
                .truth_at_start(&solid.eval(0.0, r.v, r.w))
                .expect("truth of a fitted fibre");
            let mut keys = vec!["all"];
            if r.v < 0.2 {
                keys.push("first fifth in v");
            } else if r.v > 0.8 {
                keys.push("last fifth in v");
            }
            for k in keys {
                let a = bins.entry(k).or_default();
                a.n += 1.0;
                a.len += r.length;
                a.len_true += t.length;
                a.s += r.start_deg;
                a.s_true += t.start.to_degrees();
                a.e += r.end_deg;
                a.e_true += t.end.to_degrees();
            }
        }
        for (k, a) in &bins {
            lines.push(a.check(&format!("{kind} {} {k}", c.region)));
        }
        // volume: measure's against the closed form
        let v = summary["regions"][&c.region]["volume_m3"].as_f64().unwrap();
        let vt = c.volume().unwrap();
        let line = format!(
            "{kind} {} volume {:.4} vs {:.4} cm^3 ({:+.3} %)",
            c.region,
            v * 1e6,
            vt * 1e6,
            (v - vt) / vt * 100.0
        );
        assert!(((v - vt) / vt).abs() < 0.01, "{line}");
        lines.push(line);
        // the requested values at both ends of the gradients (mid-width fibres), measured
        // on the fitted solid at the model's (v, w) of the spec's (v, 0.5)
        let w_model = 0.5;
        let ends: &[(f64, usize)] = if single_fibres {
            &[(0.0, 0), (1.0, 1)]
        } else {
            &[]
        };
        for &(v, idx) in ends {
            let t = c.truth_at(v, 0.5).unwrap();
            let l = fibre_length(solid, v, w_model);
            let a0 = pennation(solid, v, w_model, FibreEnd::Start)
                .unwrap()
                .to_degrees();
            let a1 = pennation(solid, v, w_model, FibreEnd::End)
                .unwrap()
                .to_degrees();
            let line = format!(
                "{kind} {} at v = {v}, mid-width: length {:.3} vs {:.3} mm, U0 {a0:.3} vs {:.3}°, U1 {a1:.3} vs {:.3}°",
                c.region,
                l * 1e3,
                t.length * 1e3,
                t.start.to_degrees(),
                t.end.to_degrees()
            );
            assert!(((l - t.length) / t.length).abs() < 0.02, "{line}");
            assert!((a0 - t.start.to_degrees()).abs() < 1.5, "{line}");
            assert!((a1 - t.end.to_degrees()).abs() < 1.5, "{line}");
            if let (Some(f), ArchitectureKind::Unipennate | ArchitectureKind::Bipennate) =
                (&spec.fibres, spec.architecture)
            {
                // on the centre line the closed form is the spec's own number
                let want_l = f.length[idx.min(f.length.len() - 1)];
                let want_a = f.pennation_deg[idx.min(f.pennation_deg.len() - 1)];
                assert!((t.length - want_l).abs() < 1e-9 * want_l, "{line}");
                assert!((t.start.to_degrees() - want_a).abs() < 1e-6, "{line}");
            }
            lines.push(line);
        }
        // the attachments: the mechanics config written for this compartment builds a muscle
        let mech = dir
            .path()
            .join("mechanics")
            .join(format!("{}.yaml", c.region));
        let text = std::fs::read_to_string(&mech).unwrap();
        let config = MechanicsConfig::from_yaml_str(&text, &mech.display().to_string()).unwrap();
        assert_eq!(config.insertion.tendon_edge, c.attachments.tendon_edge);
        assert_eq!(config.origin.v, c.attachments.origin_v);
        assert_eq!(model.origin, c.attachments.origin_face);
        Muscle::new(&model, &config).unwrap_or_else(|e| panic!("{}: {e}", mech.display()));
    }
    println!("{}", lines.join("\n"));
}

#[test]
fn make_unipennate() {
    make_and_measure("unipennate");
}

#[test]
fn make_bipennate() {
    make_and_measure("bipennate");
}

#[test]
fn make_multipennate() {
    make_and_measure("multipennate");
}

#[test]
fn make_fusiform() {
    make_and_measure("fusiform");
}

#[test]
fn make_unipennate_noisy() {
    // the same muscle digitized with 0.2 mm noise per coordinate (a careful dissection)
    let text = std::fs::read_to_string(spec_path("unipennate"))
        .unwrap()
        .replace("noise: 0.0, seed: 1", "noise: 0.0002, seed: 3");
    assert!(text.contains("noise: 0.0002"));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unipennate_noisy.yaml");
    std::fs::write(&path, text).unwrap();
    make_and_measure_file("unipennate (0.2 mm noise)", &path, false);
}

#[test]
fn attachments_follow_the_spec() {
    // the unipennate example holds the proximal half of the deep aponeurosis and pulls on
    // the superficial aponeurosis' distal edge
    let spec = MuscleSpec::load(spec_path("unipennate")).unwrap();
    let m = spec.build().unwrap();
    let a = &m.compartments[0].attachments;
    assert_eq!((a.origin_face, a.insertion_face), (Face::U0, Face::U1));
    assert_eq!(a.origin_v, [0.0, 0.5]);
    assert_eq!(a.tendon_edge, Face::V1);
    // an origin on the superficial aponeurosis swaps the faces in the model file
    let text = std::fs::read_to_string(spec_path("unipennate"))
        .unwrap()
        .replace(
            "origin: {face: U0, v: [0.0, 0.5], w: [0.0, 1.0]}",
            "origin: {face: U1, w: [0.0, 0.25]}",
        )
        .replace(
            "insertion: {tendon_edge: V1}",
            "insertion: {tendon_edge: W1}",
        );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("swapped.yaml");
    std::fs::write(&path, &text).unwrap();
    let spec = MuscleSpec::load(&path).unwrap();
    let c = &spec.build().unwrap().compartments[0];
    let out = bin()
        .arg("make")
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let model = MuscleModel::load(dir.path().join("out/unipennate.yaml")).unwrap();
    assert_eq!((model.origin, model.insertion), (Face::U1, Face::U0));
    let mech = std::fs::read_to_string(dir.path().join("out/mechanics/unipennate.yaml")).unwrap();
    let config = MechanicsConfig::from_yaml_str(&mech, "mech").unwrap();
    // the spec's w runs opposite to the model's for this compartment: mirrored
    let (w, edge) = if c.w_reversed {
        ([0.75, 1.0], Face::W0)
    } else {
        ([0.0, 0.25], Face::W1)
    };
    assert_eq!(config.origin.w, w);
    assert_eq!(config.insertion.tendon_edge, edge);
    Muscle::new(&model, &config).unwrap();
}

/// `make` on a spec text must fail with all of `want` in its error.
fn bad(name: &str, text: &str, want: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    let out = bin()
        .arg("make")
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{name}: accepted");
    assert!(
        err.contains(&path.display().to_string()),
        "{name}: no file in: {err}"
    );
    for w in want {
        assert!(err.contains(w), "{name}: no '{w}' in: {err}");
    }
    assert!(
        !dir.path().join("out").join("fibres.csv").exists(),
        "{name}: wrote output"
    );
}

const GOOD: &str = "format: myolattice-spec
version: 1
name: m
architecture: unipennate
aponeurosis: {length: 0.06, width: [0.03]}
fibres: {length: [0.04, 0.035], pennation_deg: [20, 25]}
belly: {thickness_across: [1.0, 1.0]}
digitise: {layers: 4, fibres: 5, points: 6}
fit: {lattice: [4, 4, 4], degree: 3}
";

const FUSIFORM: &str = "format: myolattice-spec
version: 1
name: f
architecture: fusiform
belly: {length: 0.1, width: [0.01, 0.02, 0.01], thickness: [0.01, 0.015, 0.01]}
";

#[test]
fn good_minimal_specs_make() {
    for (name, text) in [("good.yaml", GOOD), ("fusiform.yaml", FUSIFORM)] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = bin()
            .arg("make")
            .arg(&path)
            .arg("-o")
            .arg(dir.path().join("out"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn bad_specs_name_file_field_and_value() {
    bad(
        "unknown.yaml",
        &GOOD.replace("fibres: {", "fibres: {colour: red, "),
        &["colour"],
    );
    bad(
        "unknown_top.yaml",
        &format!("{GOOD}tendon: 3\n"),
        &["tendon"],
    );
    bad(
        "missing.yaml",
        &GOOD.replace(", pennation_deg: [20, 25]", ""),
        &["pennation_deg"],
    );
    bad(
        "missing_top.yaml",
        &GOOD.replace("architecture: unipennate\n", ""),
        &["architecture"],
    );
    bad(
        "no_fibres.yaml",
        &GOOD.replace(
            "fibres: {length: [0.04, 0.035], pennation_deg: [20, 25]}\n",
            "",
        ),
        &["fibres"],
    );
    bad(
        "negative.yaml",
        &GOOD.replace("length: [0.04, 0.035]", "length: [0.04, -0.035]"),
        &["fibres.length[1]", "-0.035"],
    );
    bad(
        "negative_apo.yaml",
        &GOOD.replace("length: 0.06", "length: -0.06"),
        &["aponeurosis.length", "-0.06"],
    );
    bad(
        "pennation90.yaml",
        &GOOD.replace("[20, 25]", "[20, 90]"),
        &["fibres.pennation_deg[1]", "90"],
    );
    bad(
        "pennation100.yaml",
        &GOOD.replace("[20, 25]", "[100, 25]"),
        &["fibres.pennation_deg[0]", "100"],
    );
    bad(
        "thickness0.yaml",
        &FUSIFORM.replace(
            "thickness: [0.01, 0.015, 0.01]",
            "thickness: [0.01, 0, 0.01]",
        ),
        &["belly.thickness[1]", "= 0"],
    );
    bad(
        "thickness_across0.yaml",
        &GOOD.replace("[1.0, 1.0]", "[0, 1.0]"),
        &["belly.thickness_across[0]", "= 0"],
    );
    bad(
        "width0.yaml",
        &GOOD.replace("width: [0.03]", "width: [0]"),
        &["aponeurosis.width[0]", "= 0"],
    );
    bad(
        "version.yaml",
        &GOOD.replace("version: 1", "version: 7"),
        &["version", "7"],
    );
    bad(
        "tag.yaml",
        &GOOD.replace("myolattice-spec", "myolattice-model"),
        &["format", "myolattice-model"],
    );
    bad(
        "wrongkind.yaml",
        &format!("{FUSIFORM}fibres: {{length: [0.04], pennation_deg: [20]}}\n"),
        &["fibres", "fusiform"],
    );
    bad(
        "kind.yaml",
        &GOOD.replace("unipennate", "tripennate"),
        &["tripennate"],
    );
    bad(
        "lattice.yaml",
        &GOOD.replace("[4, 4, 4]", "[4, 2, 4]"),
        &["fit.lattice[1]", "2"],
    );
    bad(
        "origin.yaml",
        &format!("{GOOD}attachments: {{origin: {{face: V0}}}}\n"),
        &["attachments.origin.face", "V0"],
    );
    // a geometry that cannot be built: fibres too flat for their aponeurosis
    bad(
        "flat.yaml",
        &GOOD
            .replace("[20, 25]", "[2, 60]")
            .replace("[0.04, 0.035]", "[0.3, 0.01]"),
        &["fibres"],
    );
}
