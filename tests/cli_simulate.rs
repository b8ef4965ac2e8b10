//! `myolattice simulate` end to end through the binary: bag output and its
//! metadata, interruption by SIGINT/SIGTERM (the bag stays valid and closed),
//! EMG and VTK series wiring, and clear errors for bad input.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use myolattice::bag::BagReader;
use myolattice::emg::{EmgConfig, EmgRecording, Mvc};

const BIN: &str = env!("CARGO_BIN_EXE_myolattice");
const TOPICS: [&str; 5] = [
    "/control_lattice",
    "/fibre_states",
    "/muscle_state",
    "/tendon_force",
    "/activation",
];

/// Run the binary with a bounded wait (kills it and panics after `limit`).
fn run_bounded(args: &[&dyn AsRef<std::ffi::OsStr>], limit: Duration) -> Output {
    run_bounded_cpu(args, limit).0
}

/// Like [`run_bounded`], and also the CPU time (user + system) the child itself used, from
/// its own `wait4` rusage: unlike wall time it does not grow when other processes share the
/// cores, and unlike the parent's children totals it counts no other test's child.
// wait4 reaps the child (the lint sees no Child::wait on that path)
#[allow(clippy::zombie_processes)]
fn run_bounded_cpu(args: &[&dyn AsRef<std::ffi::OsStr>], limit: Duration) -> (Output, Duration) {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    let mut child = Command::new(BIN)
        .args(args.iter().map(|a| a.as_ref()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn myolattice");
    let pid = child.id() as libc::pid_t;
    let start = Instant::now();
    loop {
        let mut status = 0;
        // SAFETY: plain syscall on our own child; rusage is written by the kernel.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            let tv = |t: libc::timeval| Duration::new(t.tv_sec as u64, t.tv_usec as u32 * 1000);
            let cpu = tv(usage.ru_utime) + tv(usage.ru_stime);
            let (mut stdout, mut stderr) = (Vec::new(), Vec::new());
            child
                .stdout
                .take()
                .unwrap()
                .read_to_end(&mut stdout)
                .unwrap();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_end(&mut stderr)
                .unwrap();
            let status = std::process::ExitStatus::from_raw(status);
            return (
                Output {
                    status,
                    stdout,
                    stderr,
                },
                cpu,
            );
        }
        assert!(r == 0, "wait4 failed: {}", std::io::Error::last_os_error());
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "myolattice {:?} did not finish within {limit:?}",
                args.iter().map(|a| a.as_ref()).collect::<Vec<_>>()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `metadata.yaml` as a generic value.
fn metadata(bag: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(bag.join("metadata.yaml")).expect("metadata.yaml exists");
    let v: serde_json::Value = serde_saphyr::from_str(&s).expect("metadata.yaml parses");
    v["rosbag2_bagfile_information"].clone()
}

/// Per-topic message counts from metadata.yaml.
fn topic_counts(info: &serde_json::Value) -> Vec<(String, u64)> {
    info["topics_with_message_count"]
        .as_array()
        .expect("topics_with_message_count")
        .iter()
        .map(|t| {
            (
                t["topic_metadata"]["name"].as_str().unwrap().to_string(),
                t["message_count"].as_u64().unwrap(),
            )
        })
        .collect()
}

/// Data rows of a CSV file (header excluded).
fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect()
}

/// Checks that the bag's metadata, its MCAP content (read back with the
/// crate's reader) and state.csv agree; returns the recorded step count.
fn check_bag(bag: &Path, out: &Path) -> u64 {
    let info = metadata(bag);
    assert_eq!(info["version"].as_u64(), Some(9));
    assert_eq!(info["storage_identifier"].as_str(), Some("mcap"));
    let counts = topic_counts(&info);
    let steps = counts.iter().find(|(n, _)| n == "/muscle_state").unwrap().1;
    assert!(steps > 0, "no steps recorded");
    for topic in TOPICS {
        let c = counts
            .iter()
            .find(|(n, _)| n == topic)
            .unwrap_or_else(|| panic!("{topic} missing"))
            .1;
        assert_eq!(c, steps, "{topic}: one message per recorded step");
    }
    let total: u64 = counts.iter().map(|(_, c)| c).sum();
    assert_eq!(info["message_count"].as_u64(), Some(total));
    let reader = BagReader::open(bag).expect("bag opens");
    for topic in TOPICS {
        assert_eq!(
            reader.raw(topic).unwrap().len() as u64,
            steps,
            "{topic} in the MCAP file"
        );
    }
    // state.csv has the initial state plus one row per step.
    assert_eq!(csv_rows(&out.join("state.csv")).len() as u64, steps + 1);
    steps
}

#[test]
fn constant_with_bag_writes_outputs_and_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, bag) = (tmp.path().join("out"), tmp.path().join("bag"));
    let o = run_bounded(
        &[
            &"simulate",
            &"--duration",
            &"0.05",
            &"--constant",
            &"0.5",
            &"-o",
            &out,
            &"--bag",
            &bag,
        ],
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    for f in [
        "state.csv",
        "fibres.csv",
        "lattice.csv",
        "force.png",
        "volume_error.png",
        "pennation.png",
        "fibre_length.png",
    ] {
        let p = out.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{} missing or empty",
            p.display()
        );
    }
    let mcap: Vec<PathBuf> = std::fs::read_dir(&bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    assert_eq!(mcap.len(), 1, "one MCAP file");
    let steps = check_bag(&bag, &out);
    assert_eq!(steps, 50, "0.05 s at the default 1 ms step");
    let info = metadata(&bag);
    // five state topics per step, plus the one model_info at the start
    assert_eq!(info["message_count"].as_u64(), Some(50 * 5 + 1));
    let model_info = BagReader::open(&bag)
        .unwrap()
        .decode::<myolattice::interfaces::myolattice::ModelInfo>("/model_info")
        .unwrap();
    assert_eq!(model_info.len(), 1, "one model_info");
    assert_eq!(model_info[0].0, 0, "model_info at the bag's start");
    assert_eq!(model_info[0].1.source, "bundled:soleus");
    // The applied excitation is recorded: 0.5 for every group, every step.
    let acts = BagReader::open(&bag)
        .unwrap()
        .decode::<myolattice::interfaces::myolattice::ActivationCommand>("/activation")
        .unwrap();
    assert!(acts
        .iter()
        .all(|(_, m)| !m.excitation.is_empty() && m.excitation.iter().all(|&e| e == 0.5)));
    // Non-interactive stderr: no progress bar drawn.
    let err = text(&o.stderr);
    assert!(
        !err.contains('\u{1b}') && !err.contains("steps ("),
        "progress bar in non-interactive output: {err}"
    );
}

fn interrupted_run(signal: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let (out, bag) = (tmp.path().join("out"), tmp.path().join("bag"));
    let mut child = Command::new(BIN)
        .args([
            "simulate",
            // a run far longer than the test, interrupted after a second: past the duration
            // cap and the up-front disk estimate on purpose
            "--duration",
            "1000",
            "--max-duration",
            "1000",
            "--force",
            "--constant",
            "0.5",
            "--lattice-every",
            "0",
            "-o",
        ])
        .arg(&out)
        .arg("--bag")
        .arg(&bag)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The bag folder is created after the signal handlers are installed.
    let start = Instant::now();
    while !bag.exists() {
        if start.elapsed() > Duration::from_secs(60) || child.try_wait().unwrap().is_some() {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the run did not start its bag within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_secs(1));
    let st = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -{signal} failed");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("SIG{signal} did not stop the run within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(
        status.code(),
        Some(1),
        "left by error exit, not killed by the signal: {status:?}\n{err}"
    );
    assert!(err.contains("interrupted at t = "), "{err}");
    let steps = check_bag(&bag, &out);
    assert!(steps < 1_000_000, "stopped early");
    // The message names the time of the last recorded step.
    let t: f64 = err
        .split("interrupted at t = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (t - steps as f64 * 1e-3).abs() < 1e-3,
        "t = {t}, {steps} steps"
    );
}

#[test]
fn sigint_leaves_a_valid_closed_bag() {
    interrupted_run("INT");
}

#[test]
fn sigterm_leaves_a_valid_closed_bag() {
    interrupted_run("TERM");
}

#[test]
fn excitation_out_of_range_names_file_row_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("exc.csv");
    // Line 3 of the file (header = row 1) holds 1.5.
    std::fs::write(&csv, "time,excitation\n0.0,0.1\n0.01,1.5\n0.02,0.3\n").unwrap();
    let out = tmp.path().join("out");
    let o = run_bounded(
        &[
            &"simulate",
            &"--duration",
            &"0.02",
            &"--excitation",
            &csv,
            &"-o",
            &out,
        ],
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("exc.csv")
            && err.contains("row 3")
            && err.contains("column `excitation`")
            && err.contains("1.5"),
        "{err}"
    );
}

#[test]
fn input_sources_exactly_one() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = run_bounded(
        &[&"simulate", &"--duration", &"0.01", &"-o", &out],
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("no input source") && err.contains("--constant") && err.contains("--emg-bag"),
        "{err}"
    );
    let o = run_bounded(
        &[
            &"simulate",
            &"--duration",
            &"0.01",
            &"--constant",
            &"0.2",
            &"--emg",
            &"x.csv",
            &"-o",
            &out,
        ],
        Duration::from_secs(60),
    );
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("several input sources (--constant, --emg)"),
        "{err}"
    );
    assert!(
        !out.exists(),
        "nothing written before the arguments are checked"
    );
}

#[test]
fn emg_csv_drives_the_excitation_the_library_computes() {
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("emg.csv");
    let fs = 2000.0;
    let mut s = String::from("soleus\n");
    for i in 0..600 {
        let t = i as f64 / fs;
        let on = if t >= 0.05 { 1.0 } else { 0.0 };
        let x = on * (2.0 * std::f64::consts::PI * 120.0 * t).sin() + 0.02;
        s.push_str(&format!("{x}\n"));
    }
    std::fs::write(&csv, s).unwrap();
    let out = tmp.path().join("out");
    let o = run_bounded(
        &[
            &"simulate",
            &"--duration",
            &"0.25",
            &"--emg",
            &csv,
            &"--emg-rate",
            &"2000",
            &"--mvc",
            &"0.5",
            &"--lattice-every",
            &"0",
            &"-o",
            &out,
        ],
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let track = EmgRecording::read_csv(&csv, Some(fs), None)
        .unwrap()
        .to_excitation(&EmgConfig {
            mvc: Mvc::Given(0.5),
            ..EmgConfig::new(fs)
        })
        .unwrap();
    // fibres.csv: time,fibre,group,length,velocity,pennation_deg,excitation,...
    let rows: Vec<(f64, f64)> = csv_rows(&out.join("fibres.csv"))
        .iter()
        .filter(|r| r[1] == "0")
        .map(|r| (r[0].parse().unwrap(), r[6].parse().unwrap()))
        .collect();
    assert_eq!(rows.len(), 251);
    // The excitation of a step is the EMG excitation at the step's start time.
    for w in rows.windows(2) {
        let (start, _) = w[0];
        let (_, e) = w[1];
        assert!(
            (e - track.at(0, start)).abs() < 1e-12,
            "t = {start}: {e} vs {}",
            track.at(0, start)
        );
    }
    let last = rows.last().unwrap().1;
    assert!(
        last > 0.5 && last <= 1.0,
        "burst of amplitude 1 at MVC 0.5 saturates: {last}"
    );
}

#[test]
fn vtk_series_and_png_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, series) = (tmp.path().join("out"), tmp.path().join("series"));
    let o = run_bounded(
        &[
            &"simulate",
            &"--duration",
            &"0.03",
            &"--constant",
            &"0.5",
            &"-o",
            &out,
            &"--vtk-series",
            &series,
            &"--frames",
            &"0.01,0.02",
            &"--colour-by",
            &"pennation",
        ],
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let pvd = std::fs::read_to_string(series.join("series.pvd")).unwrap();
    // Frames at steps 0, 10, 20, 30: a solid and a fibre file each.
    let files: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    assert_eq!(files.len(), 8, "{pvd}");
    for f in files {
        assert!(
            series.join(f).is_file(),
            "{f} listed in series.pvd but missing"
        );
    }
    for t in ["0.010", "0.020"] {
        let png = series.join(format!("frame_{t}s_pennation.png"));
        let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    }
    let o = run_bounded(
        &[
            &"simulate",
            &"--duration",
            &"0.01",
            &"--constant",
            &"0.5",
            &"-o",
            &out,
            &"--frames",
            &"0.01",
        ],
        Duration::from_secs(60),
    );
    assert!(!o.status.success() && text(&o.stderr).contains("--vtk-series"));
}

/// Hostile inputs (issue 14): devices, huge files and absurd sizes are refused in
/// milliseconds with exit status 1 (never an abort), naming the limit and its flag.
#[test]
fn hostile_inputs_are_refused_quickly_naming_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let zero = d.join("zero.yaml");
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let zero_csv = d.join("zero.csv");
    std::os::unix::fs::symlink("/dev/zero", &zero_csv).unwrap();
    let big = d.join("big.yaml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(1 << 30)
        .unwrap(); // sparse: 1 GB without using the disk
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/soleus.yaml");
    let out = d.join("out");
    let s = |p: &Path| p.display().to_string();
    // a lattice over the control-point cap in a file well under the size cap (the issue's
    // 200³ model: 254 MB, refused by size; 30³ = 27 000 points is 1.5 MB)
    let dense = d.join("dense.json");
    myolattice::model::MuscleModel::new(
        "dense",
        "box",
        myolattice::spline::BSplineSolid::from_box(
            [30, 30, 30],
            [3, 3, 3],
            nalgebra::Vector3::zeros(),
            nalgebra::Vector3::new(0.02, 0.02, 0.1),
        ),
    )
    .save(&dense)
    .unwrap();
    let fibres_csv = d.join("fibres.csv");
    std::fs::write(&fibres_csv, "region,fibre,x,y,z\n").unwrap();
    let fit = |lattice: &str| -> Vec<String> {
        vec![
            "fit".into(),
            s(&fibres_csv),
            "--lattice".into(),
            lattice.into(),
            "-o".into(),
            s(&d.join("fit.yaml")),
        ]
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["volume".into(), s(&zero)], "only regular files"),
        (vec!["volume".into(), s(&big)], "--max-input-mb"),
        (vec!["volume".into(), s(&dense)], "--max-control-points"),
        (
            vec![
                "fit".into(),
                s(&zero_csv),
                "-o".into(),
                s(&d.join("fit.yaml")),
            ],
            "only regular files",
        ),
        (fit("4294967296x4x4"), "--max-lattice"),
        (fit("200x200x200"), "--max-lattice"),
        (fit("60x60x60"), "--max-control-points"),
        (
            vec!["eval".into(), s(&model), "--params".into(), s(&zero_csv)],
            "only regular files",
        ),
        (
            vec![
                "simulate".into(),
                "--config".into(),
                s(&zero),
                "--constant".into(),
                "0.5".into(),
                "--duration".into(),
                "0.01".into(),
                "-o".into(),
                s(&out),
            ],
            "only regular files",
        ),
        (
            vec![
                "simulate".into(),
                "--config".into(),
                s(&big),
                "--constant".into(),
                "0.5".into(),
                "--duration".into(),
                "0.01".into(),
                "-o".into(),
                s(&out),
            ],
            "--max-input-mb",
        ),
        (
            vec![
                "simulate".into(),
                "--excitation".into(),
                s(&zero_csv),
                "--duration".into(),
                "0.01".into(),
                "-o".into(),
                s(&out),
            ],
            "only regular files",
        ),
        (
            vec![
                "simulate".into(),
                "--emg".into(),
                s(&zero_csv),
                "--emg-rate".into(),
                "1000".into(),
                "--duration".into(),
                "0.01".into(),
                "-o".into(),
                s(&out),
            ],
            "only regular files",
        ),
        (
            vec![
                "emg".into(),
                s(&zero_csv),
                "--rate".into(),
                "1000".into(),
                "-o".into(),
                s(&d.join("e.csv")),
            ],
            "only regular files",
        ),
        (
            vec![
                "export".into(),
                s(&model),
                "--vtk".into(),
                s(&d.join("x")),
                "--samples".into(),
                "100000".into(),
            ],
            "--max-grid-samples",
        ),
        (
            vec![
                "measure".into(),
                "--render-fibres".into(),
                "1000000000".into(),
                "--samples".into(),
                "1000000".into(),
                "-o".into(),
                s(&d.join("m")),
            ],
            "--max-fibres",
        ),
        (
            vec![
                "simulate".into(),
                "--duration".into(),
                "1e9".into(),
                "--constant".into(),
                "0.5".into(),
                "-o".into(),
                s(&out),
            ],
            "--max-duration",
        ),
        (
            vec![
                "curves".into(),
                "--samples".into(),
                "100000000".into(),
                "-o".into(),
                s(&d.join("c")),
            ],
            "--max-samples",
        ),
    ];
    for (args, want) in cases {
        let t0 = Instant::now();
        let a: Vec<&dyn AsRef<std::ffi::OsStr>> = args
            .iter()
            .map(|x| x as &dyn AsRef<std::ffi::OsStr>)
            .collect();
        let (o, cpu) = run_bounded_cpu(&a, Duration::from_secs(20));
        let ms = t0.elapsed().as_millis();
        let cpu_ms = cpu.as_millis();
        let err = text(&o.stderr);
        eprintln!(
            "FIGURES {args:?}: exit {:?}, {ms} ms wall, {cpu_ms} ms CPU",
            o.status.code()
        );
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: wanted '{want}' in: {err}");
        // Refused before the work: a few ms of CPU, at most about half a second for the 30³
        // JSON model, whose parse comes before its lattice check (CPU time, not wall time:
        // the suite shares two cores with other tests, and wall time is what they take).
        assert!(cpu_ms < 1000, "{args:?} used {cpu_ms} ms of CPU to refuse");
    }
}

/// `simulate` refuses a run whose estimated output does not fit the disk (unless --force),
/// and a write error names the file and removes the partial outputs.
#[test]
fn simulate_checks_the_disk_and_names_the_file_on_write_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let s = out.display().to_string();
    // 10⁵ s at 1 kHz: about 10 KB a step for the soleus, ~1 PB: never fits
    let o = run_bounded(
        &[
            &"simulate",
            &"--constant",
            &"0.5",
            &"--duration",
            &"1e5",
            &"--max-duration",
            &"1e6",
            &"-o",
            &s,
        ],
        Duration::from_secs(20),
    );
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("MB are free") && err.contains("--force"),
        "{err}"
    );
    assert!(
        !out.join("state.csv").exists(),
        "nothing written before the check"
    );
    // a full disk (/dev/full) under state.csv
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink("/dev/full", out.join("state.csv")).unwrap();
    let o = run_bounded(
        &[
            &"simulate",
            &"--constant",
            &"0.5",
            &"--duration",
            &"0.05",
            &"-o",
            &s,
        ],
        Duration::from_secs(60),
    );
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("state.csv"),
        "the failing file is named: {err}"
    );
    assert!(err.contains("removed the partial outputs"), "{err}");
    assert!(!out.join("fibres.csv").exists(), "partial outputs removed");
}

#[test]
fn fibres_every_thins_the_fibre_rows_and_keeps_their_values() {
    let tmp = tempfile::tempdir().unwrap();
    let (all, thin) = (tmp.path().join("all"), tmp.path().join("thin"));
    for (out, every) in [(&all, "1"), (&thin, "5")] {
        let o = run_bounded(
            &[
                &"simulate",
                &"--duration",
                &"0.02",
                &"--constant",
                &"1",
                &"--fibres-every",
                &every,
                &"-o",
                out,
            ],
            Duration::from_secs(120),
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        let stdout = text(&o.stdout);
        assert!(
            stdout.contains("real time") && stdout.contains("writing outputs took"),
            "the run reports its speed and output share: {stdout}"
        );
    }
    let (a, b) = (
        csv_rows(&all.join("fibres.csv")),
        csv_rows(&thin.join("fibres.csv")),
    );
    let fibres = a.iter().filter(|r| r[0] == a[0][0]).count();
    assert!(fibres > 1);
    // the initial state plus 20 steps, every step / every fifth step (0, 5, 10, 15, 20)
    assert_eq!(a.len(), 21 * fibres);
    assert_eq!(b.len(), 5 * fibres);
    for r in &b {
        let same = a
            .iter()
            .find(|q| q[0] == r[0] && q[1] == r[1])
            .unwrap_or_else(|| panic!("row at t = {} fibre {} not in the full file", r[0], r[1]));
        assert_eq!(same, r, "thinned rows are the full rows");
    }
    assert_eq!(
        csv_rows(&all.join("state.csv")),
        csv_rows(&thin.join("state.csv")),
        "state.csv keeps a row per step"
    );
}
