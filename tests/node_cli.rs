//! `myolattice node` command-line behaviour that needs no DDS: interface dump and
//! start-up errors (all detected before any DDS participant is created).

use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_myolattice"));
    c.env("RUST_LOG", "error");
    c
}

#[test]
fn print_interfaces_lists_every_type_with_schemas() {
    let out = bin().args(["node", "--print-interfaces"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for t in [
        "myolattice/msg/ActivationCommand",
        "myolattice/msg/MuscleState",
        "myolattice/msg/FibreStates",
        "myolattice/msg/ControlLattice",
        "myolattice/msg/ModelInfo",
        "geometry_msgs/msg/WrenchStamped",
        "visualization_msgs/msg/MarkerArray",
        "diagnostic_msgs/msg/DiagnosticArray",
        "rosgraph_msgs/msg/Clock",
        "std_msgs/msg/Float64MultiArray",
        "sensor_msgs/msg/JointState",
    ] {
        let e = &v[t];
        assert!(
            e["schema"]
                .as_str()
                .unwrap()
                .starts_with(e["definition"].as_str().unwrap().trim_end()),
            "{t}"
        );
    }
    let ms = v["myolattice/msg/MuscleState"]["schema"].as_str().unwrap();
    assert!(ms.contains("\nMSG: std_msgs/msg/Header\n"));
    assert!(ms.contains("\nMSG: geometry_msgs/msg/Vector3\n"));
    assert!(ms.contains("\nMSG: builtin_interfaces/msg/Time\n"));
}

fn fails_with(args: &[&str], env: &[(&str, &str)], needle: &str) {
    let mut c = bin();
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure for {args:?}");
    assert!(
        err.contains(needle),
        "stderr for {args:?} lacks {needle:?}:\n{err}"
    );
}

#[test]
fn bad_ros_args_are_reported_before_dds_starts() {
    fails_with(
        &["node", "--ros-args", "--bogus"],
        &[],
        "unknown argument '--bogus'",
    );
    fails_with(&["node", "--ros-args", "-p"], &[], "'-p' needs a value");
    fails_with(
        &["node", "--ros-args", "-p", "state_rate"],
        &[],
        "malformed param rule",
    );
    fails_with(
        &["node", "--ros-args", "-p", "state_rate:=-1.0"],
        &[],
        "state_rate",
    );
    fails_with(
        &["node", "--ros-args", "-p", "marker_color:=green"],
        &[],
        "marker_color",
    );
    fails_with(
        &["node", "--ros-args", "-r", "__ns:=/bad ns"],
        &[],
        "invalid ROS name",
    );
    fails_with(
        &["node", "--ros-args", "--params-file", "/nonexistent/x.yaml"],
        &[],
        "/nonexistent/x.yaml",
    );
    fails_with(&["node", "--model", "/nonexistent/m.yaml"], &[], "m.yaml");
    fails_with(&["node"], &[("ROS_DOMAIN_ID", "999")], "ROS_DOMAIN_ID");
    fails_with(
        &["node"],
        &[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MARS")],
        "ROS_AUTOMATIC_DISCOVERY_RANGE",
    );
}

#[test]
fn bad_params_file_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("p.yaml");
    std::fs::write(&f, "/**:\n  ros__parameters:\n    state_rate: fast\n").unwrap();
    fails_with(
        &["node", "--ros-args", "--params-file", f.to_str().unwrap()],
        &[],
        "state_rate",
    );
    std::fs::write(&f, "/**: [1, 2\n").unwrap();
    fails_with(
        &["node", "--ros-args", "--params-file", f.to_str().unwrap()],
        &[],
        "p.yaml",
    );
}

#[test]
fn shipped_params_file_parses_for_any_namespace() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let f = root.join("config/myolattice.params.yaml");
    for fqn in ["/myolattice", "/leg/left/soleus"] {
        let p = myolattice::ros::args::read_params_file(&f, fqn).unwrap();
        let m: std::collections::BTreeMap<_, _> = p.into_iter().collect();
        let (values, unknown) = myolattice::ros::settings::Settings::initial_values(&m).unwrap();
        assert!(unknown.is_empty(), "{unknown:?}");
        let s = myolattice::ros::settings::Settings::from_map(&values).unwrap();
        assert_eq!(s.frame_id, "soleus");
        assert_eq!(s.state_rate, 1000.0);
    }
}
