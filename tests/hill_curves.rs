//! Integration tests of the Hill-type curves, the activation dynamics and the
//! `myolattice curves` subcommand.

use std::path::Path;
use std::process::Command;

use myolattice::mechanics::{ActivationDynamics, DeGrooteFregly2016, HillFibre, HillParameters};
use proptest::prelude::*;

/// De Groote, Kinney, Rao & Fregly 2016 (Ann Biomed Eng 44:2922), with the constants of
/// OpenSim 4.x `DeGrooteFregly2016Muscle`, written out here so the CLI is checked against the
/// paper and not against the library's own functions.
mod paper {
    /// Active force–length: three Gaussian-like terms b1·exp(−½(l−b2)²/(b3+b4·l)²).
    pub fn f_al(l: f64) -> f64 {
        const B: [[f64; 4]; 3] = [
            [
                0.8150671134243542,
                1.055033428970575,
                0.162384573599574,
                0.063303448465465,
            ],
            [
                0.433004984392647,
                0.716775413397760,
                -0.029947116970696,
                0.200356847296188,
            ],
            [0.1, 1.0, 0.353553390593274, 0.0],
        ];
        B.iter()
            .map(|[b1, b2, b3, b4]| {
                let s = b3 + b4 * l;
                b1 * (-0.5 * (l - b2) * (l - b2) / (s * s)).exp()
            })
            .sum()
    }
    /// Passive force–length: kPE = 4, e0 = 0.6, shifted to 0 at the minimum length 0.2.
    pub fn f_pe(l: f64) -> f64 {
        let (kpe, e0, lmin) = (4.0f64, 0.6, 0.2);
        let offset = (kpe * (lmin - 1.0) / e0).exp();
        ((kpe * (l - 1.0) / e0).exp() - offset) / (kpe.exp() - offset)
    }
    /// Force–velocity: d1·ln(d2·v + d3 + √((d2·v + d3)² + 1)) + d4, v in v_max·l_opt units.
    pub fn f_v(v: f64) -> f64 {
        let (d1, d2, d3, d4) = (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912);
        let x = d2 * v + d3;
        d1 * (x + (x * x + 1.0).sqrt()).ln() + d4
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_myolattice"))
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn curves_subcommand_writes_csv_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("curves");
    let status = bin()
        .args(["curves", "-o"])
        .arg(&out)
        .status()
        .expect("run myolattice");
    assert!(status.success());

    let (h, rows) = read_csv(&out.join("force_length.csv"));
    assert_eq!(h, ["l_norm", "f_al", "df_al", "f_pe", "df_pe", "int_f_pe"]);
    assert_eq!(rows.len(), 161);
    for r in &rows {
        assert!(r.iter().all(|x| x.is_finite()));
        // the curves written out here from the paper, not the library's functions
        let (al, pe) = (paper::f_al(r[0]), paper::f_pe(r[0]));
        assert!(
            (r[1] - al).abs() <= 1e-12 * al.abs().max(1e-3),
            "f_al({}) = {} vs {al}",
            r[0],
            r[1]
        );
        assert!(
            (r[3] - pe).abs() <= 1e-12 * pe.abs().max(1e-3),
            "f_pe({}) = {} vs {pe}",
            r[0],
            r[3]
        );
    }
    assert_eq!(rows[0][0], 0.2);
    assert_eq!(rows[160][0], 1.8);
    let at_one = rows.iter().find(|r| (r[0] - 1.0).abs() < 1e-12).unwrap();
    assert!((at_one[1] - 1.0).abs() < 1e-12);
    let at_07 = rows.iter().find(|r| (r[0] - 0.7).abs() < 1e-12).unwrap();
    assert!((at_07[1] - 0.684233276772).abs() < 1e-9);
    let at_15 = rows.iter().find(|r| (r[0] - 1.5).abs() < 1e-12).unwrap();
    assert!((at_15[3] - 0.513374088169).abs() < 1e-9);

    let (h, rows) = read_csv(&out.join("force_velocity.csv"));
    assert_eq!(h, ["v_norm", "f_v", "df_v", "v_inverse"]);
    assert_eq!(rows.len(), 161);
    assert_eq!((rows[0][0], rows[160][0]), (-1.0, 1.0));
    for r in &rows {
        let fv = paper::f_v(r[0]);
        assert!(
            (r[1] - fv).abs() <= 1e-12 * fv.abs().max(1e-3),
            "f_v({}) = {} vs {fv}",
            r[0],
            r[1]
        );
    }
    let at_m05 = rows.iter().find(|r| (r[0] + 0.5).abs() < 1e-12).unwrap();
    assert!((at_m05[1] - 0.234036393549).abs() < 1e-9);
    assert!(rows.windows(2).all(|w| w[1][1] > w[0][1]), "f_v increasing");

    let (h, rows) = read_csv(&out.join("activation.csv"));
    assert_eq!(h, ["t", "excitation", "activation", "da_dt"]);
    assert_eq!(rows.len(), 501);
    assert!(rows.iter().all(|r| (0.01..=1.0).contains(&r[2])));
    let peak = rows.iter().map(|r| r[2]).fold(0.0, f64::max);
    assert!(peak > 0.99, "activation reaches {peak}");

    for png in ["force_length.png", "force_velocity.png", "activation.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert!(bytes.len() > 1000, "{png} is {} bytes", bytes.len());
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png} is a PNG");
    }
}

#[test]
fn curves_subcommand_rejects_bad_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["curves", "--no-plots", "--passive-strain", "-1", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("passive_strain_at_one_norm_force"), "{err}");

    let out = bin()
        .args([
            "curves",
            "--no-plots",
            "--l-min",
            "1.5",
            "--l-max",
            "1.0",
            "-o",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--l-min"));
}

#[test]
fn curves_subcommand_uses_the_configured_activation() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("mech.yaml");
    std::fs::write(
        &cfg,
        "activation:\n  tau_activation: 0.005\n  smoothing_b: 10.0\n",
    )
    .unwrap();
    let run = |extra: &[&str], out: &Path| {
        let st = bin()
            .args(["curves", "--no-plots", "-o"])
            .arg(out)
            .args(extra)
            .status()
            .unwrap();
        assert!(st.success());
        read_csv(&out.join("activation.csv")).1
    };
    let fast = run(&["--config", cfg.to_str().unwrap()], &dir.path().join("a"));
    let default = run(&[], &dir.path().join("b"));
    let d = ActivationDynamics {
        tau_activation: 0.005,
        smoothing_b: 10.0,
        ..Default::default()
    };
    // same excitation, faster rise, and the exact step sequence of the configured dynamics
    assert_eq!(fast.len(), default.len());
    assert!(fast[30][2] > default[30][2] + 0.1);
    for w in fast.windows(2) {
        assert_eq!(w[1][2], d.step(w[0][2], w[0][1], 1e-3));
    }
    // a bad configuration is refused with the field named
    std::fs::write(&cfg, "activation:\n  tau_deactivation: 0\n").unwrap();
    let out = bin()
        .args(["curves", "--no-plots", "--config"])
        .arg(&cfg)
        .arg("-o")
        .arg(dir.path().join("c"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("tau_deactivation") && err.contains("mech.yaml"),
        "{err}"
    );
}

#[test]
fn hill_parameters_deserialize_with_defaults_and_reject_unknown_fields() {
    let p: HillParameters =
        serde_json::from_str(r#"{"max_isometric_force": 20.0, "optimal_length": 0.04}"#).unwrap();
    assert_eq!(p.max_contraction_velocity, 10.0);
    assert_eq!(p.damping, 0.01);
    assert_eq!(p.curves, DeGrooteFregly2016::default());
    assert!(serde_json::from_str::<HillParameters>(r#"{"max_force": 1.0}"#).is_err());
    let a: ActivationDynamics = serde_json::from_str(r#"{"tau_activation": 0.01}"#).unwrap();
    assert_eq!(a.tau_deactivation, 0.060);
    assert_eq!(a.smoothing_b, 0.1);
}

proptest! {
    #[test]
    fn activation_step_stays_in_range(
        a in prop_oneof![Just(f64::NAN), -2.0..3.0f64],
        e in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -2.0..3.0f64],
        dt in prop_oneof![Just(1e-3), 1e-6..10.0f64],
        b in prop_oneof![Just(0.1), 0.01..100.0f64],
    ) {
        let d = ActivationDynamics { smoothing_b: b, ..Default::default() };
        let out = d.step(a, e, dt);
        prop_assert!(out.is_finite());
        prop_assert!((d.min_activation..=1.0).contains(&out));
        // moves toward the (sanitised) excitation and never past it
        let a0 = if a.is_nan() { d.min_activation } else { a.clamp(d.min_activation, 1.0) };
        let e0 = d.sanitize_excitation(e);
        let (lo, hi) = if a0 < e0 { (a0, e0) } else { (e0, a0) };
        prop_assert!(out >= lo && out <= hi, "{} not in [{}, {}]", out, lo, hi);
    }

    #[test]
    fn fibre_forces_finite_and_monotone_in_velocity(
        l in 0.2..1.8f64,
        v in -1.0..1.0f64,
        a in 0.0..1.0f64,
        fmax in 0.1..1000.0f64,
        lopt in 0.005..0.2f64,
    ) {
        let fib = HillFibre::new(HillParameters {
            max_isometric_force: fmax,
            optimal_length: lopt,
            ..Default::default()
        }).unwrap();
        let vel = v * 10.0 * lopt;
        let f = fib.forces(l * lopt, vel, a);
        for x in [f.active, f.passive_elastic, f.damping, f.d_force_d_length, f.d_force_d_velocity] {
            prop_assert!(x.is_finite());
        }
        prop_assert!(f.active >= 0.0 && f.passive_elastic >= 0.0);
        prop_assert!(f.d_force_d_velocity > 0.0);
        prop_assert!(f.active <= fmax * 1.8);
        let faster = fib.forces(l * lopt, vel + 0.01 * lopt, a);
        prop_assert!(faster.total() > f.total());
    }
}
