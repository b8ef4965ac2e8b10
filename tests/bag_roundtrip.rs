//! Bag round trips: record synthetic simulation states, read them back with
//! this crate and (when a Python with rosbags/mcap is available:
//! MYOLATTICE_PYTHON or .venv/bin/python) with rosbags and mcap-ros2-support;
//! replay a bag written by rosbags; crash safety.

#[path = "support/require.rs"]
mod require;

use std::io::Write;
use std::path::{Path, PathBuf};

use myolattice::bag::replay::TimeBase;
use myolattice::bag::{
    self, ActivationTrack, BagReader, BagWriter, Qos, RecorderConfig, SimulationRecorder,
};
use myolattice::interfaces::geometry_msgs::WrenchStamped;
use myolattice::interfaces::myolattice::{
    ActivationCommand, ControlLattice, FibreStates, MuscleState,
};
use myolattice::interfaces::std_msgs::{Float64MultiArray, MultiArrayDimension, MultiArrayLayout};
use myolattice::mechanics::{FibreState, MuscleState as SimState};
use nalgebra::Vector3;

const GROUPS: [&str; 2] = ["lateral", "medial"];

fn groups() -> Vec<String> {
    GROUPS.iter().map(|s| s.to_string()).collect()
}

/// Deterministic, irregular states (every value a non-trivial double).
fn states(n: usize) -> Vec<(SimState, Vec<f64>)> {
    let dt = 1e-3;
    (1..=n)
        .map(|s| {
            let t = s as f64 * dt;
            let e = vec![
                (0.5 + 0.5 * (7.0 * t).sin()).clamp(0.0, 1.0),
                (t * 3.3).fract(),
            ];
            let mut pts = Vec::new();
            for k in 0..4 {
                for j in 0..3 {
                    for i in 0..3 {
                        let (i, j, k) = (i as f64, j as f64, k as f64);
                        pts.push(Vector3::new(
                            0.01 * i + 1e-4 * (t * 50.0 + k).sin(),
                            0.013 * j,
                            0.07 * k / 3.0 - 1e-3 * t,
                        ));
                    }
                }
            }
            let fibres = (0..5)
                .map(|f| FibreState {
                    length: 0.037 + 1e-3 * (f as f64 + t).cos(),
                    velocity: -0.01 * (t * 10.0 + f as f64).sin(),
                    pennation: 0.5 + 0.01 * f as f64 * t,
                    excitation: e[f % 2],
                    activation: e[f % 2] * (1.0 - (-t / 0.015).exp()),
                    active_force: 12.3 * f as f64 * t.sqrt(),
                    passive_force: 0.1 / (1.0 + f as f64) * t,
                })
                .collect();
            let st = SimState {
                step: s as u64,
                time: t,
                lattice_size: [3, 3, 4],
                degrees: [2, 2, 3],
                control_points: pts,
                fibres,
                force: Vector3::new(1.0 / 3.0 * t, -200.0 * t * t, 5.5 * (t * 20.0).sin()),
                muscle_tendon_length: 0.31 - 0.01 * t,
                volume: 3.56e-4 * (1.0 + 1e-5 * t.sin()),
                rest_volume: 3.56e-4,
                volume_error: 1e-5 * t.sin(),
                kinetic_energy: 1e-7 * t,
                potential_energy: 0.01 + t * t,
            };
            (st, e)
        })
        .collect()
}

fn dump_csv(dir: &Path, states: &[(SimState, Vec<f64>)]) {
    std::fs::create_dir_all(dir).unwrap();
    let mut ms = std::fs::File::create(dir.join("muscle_state.csv")).unwrap();
    writeln!(ms, "stamp_ns,step,time,fx,fy,fz,muscle_tendon_length,volume,rest_volume,volume_error,kinetic_energy,potential_energy").unwrap();
    let mut fb = std::fs::File::create(dir.join("fibre_states.csv")).unwrap();
    writeln!(
        fb,
        "stamp_ns,fibre,length,velocity,pennation,excitation,activation,active_force,passive_force"
    )
    .unwrap();
    let mut lt = std::fs::File::create(dir.join("lattice.csv")).unwrap();
    writeln!(lt, "stamp_ns,index,x,y,z").unwrap();
    let mut ac = std::fs::File::create(dir.join("activation.csv")).unwrap();
    writeln!(ac, "stamp_ns,group,value").unwrap();
    for (s, e) in states {
        let ns = bag::recorder::stamp_ns(s.time, 0);
        writeln!(
            ms,
            "{ns},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            s.step,
            s.time,
            s.force.x,
            s.force.y,
            s.force.z,
            s.muscle_tendon_length,
            s.volume,
            s.rest_volume,
            s.volume_error,
            s.kinetic_energy,
            s.potential_energy
        )
        .unwrap();
        for (i, f) in s.fibres.iter().enumerate() {
            writeln!(
                fb,
                "{ns},{i},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                f.length,
                f.velocity,
                f.pennation,
                f.excitation,
                f.activation,
                f.active_force,
                f.passive_force
            )
            .unwrap();
        }
        for (i, p) in s.control_points.iter().enumerate() {
            writeln!(lt, "{ns},{i},{:?},{:?},{:?}", p.x, p.y, p.z).unwrap();
        }
        for (g, v) in e.iter().enumerate() {
            writeln!(ac, "{ns},{g},{v:?}").unwrap();
        }
    }
}

fn python() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        std::env::var_os("MYOLATTICE_PYTHON").map(PathBuf::from),
        Some(root.join(".venv/bin/python")),
    ]
    .into_iter()
    .flatten()
    .find(|p| {
        p.exists()
            && std::process::Command::new(p)
                .args(["-c", "import rosbags, mcap_ros2, ruamel.yaml"])
                .output()
                .is_ok_and(|o| o.status.success())
    })
}

/// `metadata.yaml` of a bag, deserialised.
fn metadata(dir: &Path) -> bag::metadata::BagMetadata {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    serde_saphyr::from_str::<bag::metadata::MetadataFile>(&text)
        .unwrap()
        .rosbag2_bagfile_information
}

fn checker() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/test_bag_rosbags.py")
}

fn record(dir: &Path, states: &[(SimState, Vec<f64>)]) -> bag::BagSummary {
    let mut rec = SimulationRecorder::create(dir, RecorderConfig::default(), &groups()).unwrap();
    for (s, e) in states {
        rec.record(s, e).unwrap();
    }
    rec.finish().unwrap()
}

#[test]
fn recorded_states_decode_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sim");
    let st = states(250);
    let summary = record(&dir, &st);
    assert_eq!(summary.message_count, 250 * 5);
    for t in [
        "/control_lattice",
        "/fibre_states",
        "/muscle_state",
        "/tendon_force",
        "/activation",
    ] {
        assert_eq!(summary.topic_counts[t], 250, "{t}");
    }
    assert_eq!(summary.topic_counts["/model_info"], 0);
    let r = BagReader::open(&dir).unwrap();
    let topics = r.topics().unwrap();
    assert_eq!(topics.len(), 6, "{topics:?}");
    assert_eq!(
        r.topic_type("/control_lattice").unwrap(),
        "myolattice/msg/ControlLattice"
    );
    let ms: Vec<(u64, MuscleState)> = r.decode("/muscle_state").unwrap();
    let fs: Vec<(u64, FibreStates)> = r.decode("/fibre_states").unwrap();
    let lat: Vec<(u64, ControlLattice)> = r.decode("/control_lattice").unwrap();
    let wr: Vec<(u64, WrenchStamped)> = r.decode("/tendon_force").unwrap();
    let ac: Vec<(u64, ActivationCommand)> = r.decode("/activation").unwrap();
    for (i, (s, e)) in st.iter().enumerate() {
        let ns = (s.time * 1e9).round() as u64;
        assert_eq!(ms[i].0, ns);
        assert_eq!(ms[i].1.header.stamp.as_nanos() as u64, ns);
        assert_eq!(ms[i].1.header.frame_id, "muscle");
        assert_eq!(ms[i].1.step, s.step);
        assert_eq!(ms[i].1.volume, s.volume);
        assert_eq!(ms[i].1.tendon_force, s.force.norm());
        assert_eq!(
            fs[i].1.pennation,
            s.fibres.iter().map(|f| f.pennation).collect::<Vec<_>>()
        );
        assert_eq!(lat[i].1.sizes, [3, 3, 4]);
        assert_eq!(lat[i].1.points[17].z, s.control_points[17].z);
        assert_eq!(wr[i].1.wrench.force.y, s.force.y);
        assert_eq!(ac[i].1.excitation, *e);
        assert_eq!(ac[i].1.group_names, groups());
    }
    // metadata.yaml
    let meta = metadata(&dir);
    assert_eq!(meta.version, 9);
    assert_eq!(meta.storage_identifier, "mcap");
    assert_eq!(meta.message_count, 1250);
    assert_eq!(meta.relative_file_paths, ["sim_0.mcap"]);
    assert_eq!(meta.duration.nanoseconds, 249_000_000);
    assert_eq!(meta.files.len(), 1);
    assert_eq!(meta.files[0].message_count, 1250);
    let per_topic: u64 = meta
        .topics_with_message_count
        .iter()
        .map(|t| t.message_count)
        .sum();
    assert_eq!(per_topic, 1250);
    let ms_meta = meta
        .topics_with_message_count
        .iter()
        .find(|t| t.topic_metadata.name == "/muscle_state")
        .unwrap();
    assert_eq!(
        ms_meta.topic_metadata.type_name,
        "myolattice/msg/MuscleState"
    );
    let q = &ms_meta.topic_metadata.offered_qos_profiles[0];
    assert_eq!(
        (q.history.as_str(), q.depth, q.reliability.as_str()),
        ("keep_last", 5, "best_effort")
    );

    // Independent readers.
    let Some(py) = python() else {
        require::missing(
            "recorded_states_decode_exactly (python cross-check)",
            "no Python with rosbags + mcap-ros2-support (MYOLATTICE_PYTHON or .venv)",
        );
        return;
    };
    let csv = tmp.path().join("csv");
    dump_csv(&csv, &st);
    let o = std::process::Command::new(&py)
        .arg(checker())
        .args(["check", dir.to_str().unwrap(), csv.to_str().unwrap()])
        .env("MYOLATTICE_ROOT", env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("OK 250 steps"));
}

#[test]
fn dropped_or_panicking_writer_leaves_a_valid_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("crash");
    let st = states(40);
    let r = std::panic::catch_unwind(|| {
        let mut rec =
            SimulationRecorder::create(&dir, RecorderConfig::default(), &groups()).unwrap();
        for (i, (s, e)) in st.iter().enumerate() {
            rec.record(s, e).unwrap();
            if i == 29 {
                panic!("simulated failure mid-run");
            }
        }
    });
    assert!(r.is_err());
    let reader = BagReader::open(&dir).unwrap();
    let ms: Vec<(u64, MuscleState)> = reader.decode("/muscle_state").unwrap();
    assert_eq!(ms.len(), 30);
    assert_eq!(metadata(&dir).message_count, 150);
    // The MCAP summary is there: the mcap crate finds it.
    let bytes = std::fs::read(dir.join("crash_0.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    assert_eq!(summary.stats.unwrap().message_count, 150);
}

#[test]
fn clear_errors_for_bad_paths_and_topics() {
    let tmp = tempfile::tempdir().unwrap();
    let err = BagWriter::create("/proc/myolattice-no/bag")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("/proc/myolattice-no"), "{err}");
    std::fs::write(tmp.path().join("x"), "x").unwrap();
    let err = BagWriter::create(tmp.path()).unwrap_err().to_string();
    assert!(err.contains("exists and is not empty"), "{err}");
    let mut w = BagWriter::create(tmp.path().join("b")).unwrap();
    assert!(w
        .add_topic_for::<MuscleState>("relative", &Qos::reliable(1))
        .is_err());
    let t = w
        .add_topic_for::<MuscleState>("/a", &Qos::reliable(1))
        .unwrap();
    assert!(w
        .add_topic_for::<FibreStates>("/a", &Qos::reliable(1))
        .is_err());
    w.write(t, 1, &MuscleState::default()).unwrap();
    w.finish().unwrap();
    let r = BagReader::open(tmp.path().join("b")).unwrap();
    let err = r.topic_type("/nope").unwrap_err().to_string();
    assert!(
        err.contains("no topic \"/nope\"") && err.contains("/a (myolattice/msg/MuscleState)"),
        "{err}"
    );
    let err = ActivationTrack::from_bag(&r, "/a", TimeBase::Absolute)
        .unwrap_err()
        .to_string();
    assert!(err.contains("not supported"), "{err}");
    assert!(BagReader::open(tmp.path().join("x")).is_err());
}

#[test]
fn activation_and_emg_from_a_bag() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("in");
    let mut w = BagWriter::create(&dir).unwrap();
    let a = w
        .add_topic_for::<ActivationCommand>("/activation", &Qos::reliable(10))
        .unwrap();
    let e = w
        .add_topic_for::<Float64MultiArray>("/emg", &Qos::sensor_data())
        .unwrap();
    let t0 = 1_700_000_000_000_000_000u64;
    let cmd = |names: &[&str], v: &[f64]| ActivationCommand {
        group_names: names.iter().map(|s| s.to_string()).collect(),
        excitation: v.to_vec(),
        ..Default::default()
    };
    w.write(a, t0, &cmd(&[], &[0.1])).unwrap();
    w.write(a, t0 + 20_000_000, &cmd(&["medial"], &[0.8]))
        .unwrap();
    w.write(a, t0 + 40_000_000, &cmd(&[], &[0.3, 1.7])).unwrap();
    // EMG: 2 channels, blocks of 10 samples at 1 kHz.
    for b in 0..50u64 {
        let mut data = Vec::new();
        for s in 0..10 {
            let n = (b * 10 + s) as f64;
            data.push((n * 0.3).sin());
            data.push(0.5 * (n * 0.7).cos());
        }
        let layout = MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "samples".into(),
                    size: 10,
                    stride: 20,
                },
                MultiArrayDimension {
                    label: "channels".into(),
                    size: 2,
                    stride: 2,
                },
            ],
            data_offset: 0,
        };
        w.write(e, t0 + b * 10_000_000, &Float64MultiArray { layout, data })
            .unwrap();
    }
    w.finish().unwrap();
    let r = BagReader::open(&dir).unwrap();
    let track = ActivationTrack::from_bag(&r, "/activation", TimeBase::BagStart).unwrap();
    assert_eq!(track.commands.len(), 3);
    assert!((track.commands[1].time - 0.02).abs() < 1e-12);
    let mut rp = track.replay(&groups()).unwrap();
    assert_eq!(rp.advance(0.0), &[0.1, 0.1]);
    assert_eq!(rp.advance(0.019), &[0.1, 0.1]);
    assert_eq!(rp.advance(0.02), &[0.1, 0.8]);
    assert_eq!(rp.advance(0.05), &[0.3, 1.0]); // clamped
    assert!(
        track.replay(&["one".to_string()]).is_err(),
        "2 values for 1 group"
    );
    let emg = bag::emg_from_bag(&r, "/emg", None).unwrap();
    assert_eq!(emg.channels.len(), 2);
    assert_eq!(emg.channels[0].len(), 500);
    assert_eq!(emg.channels[1][13], 0.5 * (13.0f64 * 0.7).cos());
    assert!(
        (emg.sample_rate - 1000.0).abs() < 1e-6,
        "{}",
        emg.sample_rate
    );
}

#[test]
fn rosbags_written_bag_replays() {
    let Some(py) = python() else {
        require::missing(
            "rosbags_written_bag_replays",
            "no Python with rosbags (MYOLATTICE_PYTHON or .venv)",
        );
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rb");
    let cmds = r#"[[0, [], [0.0]], [10000000, ["medial"], [0.75]], [30000000, [], [0.25, 0.5]]]"#;
    let o = std::process::Command::new(&py)
        .arg(checker())
        .args(["write-input", dir.to_str().unwrap(), cmds])
        .env("MYOLATTICE_ROOT", env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = BagReader::open(&dir).unwrap();
    assert_eq!(
        r.topic_type("/activation").unwrap(),
        "myolattice/msg/ActivationCommand"
    );
    let track = ActivationTrack::from_bag(&r, "/activation", TimeBase::Absolute).unwrap();
    let mut rp = track.replay(&groups()).unwrap();
    assert_eq!(rp.advance(0.005), &[0.0, 0.0]);
    assert_eq!(rp.advance(0.015), &[0.0, 0.75]);
    assert_eq!(rp.advance(0.031), &[0.25, 0.5]);
    let raw: Vec<(u64, ActivationCommand)> = r.decode("/activation").unwrap();
    assert_eq!(raw[1].1.header.frame_id, "input");
    let emg = bag::emg_from_bag(&r, "/emg", None).unwrap();
    assert_eq!(emg.channels.len(), 1);
    assert_eq!(emg.channels[0].len(), 500);
    assert!(
        (emg.sample_rate - 1000.0).abs() < 1e-6,
        "{}",
        emg.sample_rate
    );
    for (n, v) in emg.channels[0].iter().enumerate() {
        assert!((v - (0.05 * n as f64).sin()).abs() < 1e-15);
    }
    let arr = ActivationTrack::from_bag(&r, "/activation_array", TimeBase::Absolute).unwrap();
    assert_eq!(arr.commands[2].values, vec![0.25, 0.5]);
}

#[test]
fn rihs01_hashes_equal_rosbags_values() {
    use myolattice::bag::type_hash::rihs01;
    use myolattice::interfaces::{geometry_msgs, myolattice as m, std_msgs};
    // Computed by rosbags 0.11.9 (`Typestore.hash_rihs01`, Jazzy store + msg/).
    for (def, hash) in [
        (
            &geometry_msgs::WRENCH_STAMPED_DEF,
            "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
        ),
        (
            &std_msgs::FLOAT64_MULTI_ARRAY_DEF,
            "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
        ),
        (
            &m::CONTROL_LATTICE_DEF,
            "RIHS01_769b3dbe5272e914baf6eaf0c1c491789ab326a9221668bcc190cbd3a18e3c86",
        ),
        (
            &m::MUSCLE_STATE_DEF,
            "RIHS01_40b2ff6932a2f127587e3e1e9e982f7df2ef48a580662791e90380fb51d6b15a",
        ),
    ] {
        assert_eq!(rihs01(def).unwrap(), hash, "{}", def.type_name);
    }
    for def in myolattice::interfaces::all_message_defs() {
        assert!(
            rihs01(def).unwrap().starts_with("RIHS01_"),
            "{}",
            def.type_name
        );
    }
}

/// Runs inside a private mount namespace with a 256 KiB tmpfs (see
/// `full_disk_gives_a_clear_error`); a no-op otherwise.
#[test]
fn enospc_child() {
    let Some(dir) = std::env::var_os("MYOLATTICE_ENOSPC_DIR") else {
        return;
    };
    let dir = PathBuf::from(dir).join("bag");
    let st = states(1);
    let mut rec = SimulationRecorder::create(&dir, RecorderConfig::default(), &groups()).unwrap();
    let mut err = None;
    for i in 0..100_000 {
        if let Err(e) = rec.record(&st[0].0, &st[0].1) {
            err = Some((i, e));
            break;
        }
    }
    let (i, e) = err.expect("a 256 KiB disk fills up");
    let text = e.to_string();
    println!("ENOSPC after {i} steps: {text}");
    assert!(
        text.contains("bag_0.mcap") && text.contains("No space left on device"),
        "{text}"
    );
    // Later writes fail fast with the first error, finishing reports an error too.
    let again = rec.record(&st[0].0, &st[0].1).unwrap_err().to_string();
    assert!(again.contains("earlier error"), "{again}");
    assert!(rec.finish().is_err());
    println!("CHILD OK");
}

#[test]
fn full_disk_gives_a_clear_error() {
    let exe = std::env::current_exe().unwrap();
    let mnt = tempfile::tempdir().unwrap();
    let script = format!(
        "mount -t tmpfs -o size=256k tmpfs '{m}' && exec '{exe}' --exact enospc_child --nocapture --test-threads 1",
        m = mnt.path().display(),
        exe = exe.display()
    );
    let out = std::process::Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .env("MYOLATTICE_ENOSPC_DIR", mnt.path())
        .output();
    let out = match out {
        Ok(out) => out,
        Err(e) => {
            require::missing(
                "full_disk_gives_a_clear_error",
                &format!("unshare not available: {e}"),
            );
            return;
        }
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() && !stdout.contains("running 1 test") {
        require::missing(
            "full_disk_gives_a_clear_error",
            &format!(
                "cannot mount a private tmpfs here: {}",
                String::from_utf8_lossy(&out.stderr)
            ),
        );
        return;
    }
    for l in stdout.lines().filter(|l| l.contains("ENOSPC after")) {
        eprintln!("{l}");
    }
    assert!(
        stdout.contains("CHILD OK"),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
