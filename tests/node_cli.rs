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

/// Every parameter the node declares is in the shipped params file (`model` as a commented
/// line: the launch file passes it), with its default (`frame_id` is the bundled soleus's).
#[test]
fn shipped_params_file_lists_every_parameter() {
    use myolattice::ros::settings::declarations;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let f = root.join("config/myolattice.params.yaml");
    let text = std::fs::read_to_string(&f).unwrap();
    let p = myolattice::ros::args::read_params_file(&f, "/myolattice").unwrap();
    let m: std::collections::BTreeMap<_, _> = p.into_iter().collect();
    let mut missing = Vec::new();
    for d in declarations() {
        match m.get(d.name) {
            Some(v) if d.name == "frame_id" => assert_eq!(v.to_string(), "soleus"),
            Some(v) => assert_eq!(
                v, &d.default,
                "{}: the params file's value is not the default",
                d.name
            ),
            None if text.contains(&format!("# {}:", d.name)) => {}
            None => missing.push(d.name),
        }
    }
    assert!(m.contains_key("use_sim_time"));
    assert!(missing.is_empty(), "not in {}: {missing:?}", f.display());
}

/// The parameter tables of docs/ros-interface.md and the README have a row for every
/// parameter, naming its range (both bounds, the longest string, or every choice).
#[test]
fn parameter_tables_list_every_parameter_with_its_range() {
    use myolattice::ros::settings::{declarations, Range};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for doc in ["docs/ros-interface.md", "README.md"] {
        let text = std::fs::read_to_string(root.join(doc))
            .unwrap()
            .replace('−', "-");
        let mut bad = Vec::new();
        for d in declarations() {
            let key = format!("`{}`", d.name);
            // a row of the parameter table: | name | type | default | range | meaning |
            let Some(row) = text.lines().find(|l| {
                let c: Vec<&str> = l.split('|').collect();
                l.starts_with("| ")
                    && c.len() == 7
                    && c[1].contains(&key)
                    && ["bool", "double", "integer", "string"].contains(&c[2].trim())
            }) else {
                bad.push(format!("{}: no row", d.name));
                continue;
            };
            let range = row.split('|').nth(4).unwrap_or("");
            let want: Vec<String> = match d.range {
                Range::Bool => vec![],
                Range::Double { min, max, .. } => vec![format!("{min}"), format!("{max}")],
                Range::Integer { min, max } => vec![min.to_string(), max.to_string()],
                Range::String {
                    max_len,
                    choices: [],
                    ..
                } => vec![max_len.to_string()],
                Range::String { choices, .. } => choices.iter().map(|c| format!("`{c}`")).collect(),
            };
            for w in want {
                if !range.contains(&w) {
                    bad.push(format!("{}: range column {range:?} lacks {w}", d.name));
                }
            }
        }
        assert!(bad.is_empty(), "{doc}: {bad:#?}");
    }
}

/// The shared-memory joint-state magic the docs give is the one the node checks (issue 14:
/// the docs once gave the byte-reversed 0x4A4F494E545F5631).
#[test]
fn documented_joint_state_magic_is_the_checked_one() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for doc in ["docs/kinematics.md", "README.md"] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        let found: Vec<u64> = text
            .match_indices("`magic` = 0x")
            .map(|(i, m)| {
                let hex: String = text[i + m.len()..]
                    .chars()
                    .take_while(|c| c.is_ascii_hexdigit())
                    .collect();
                u64::from_str_radix(&hex, 16).unwrap()
            })
            .collect();
        assert!(!found.is_empty(), "{doc} gives no joint-state magic");
        for m in found {
            assert_eq!(m, myolattice::shm::JOINT_MAGIC, "{doc}: magic {m:#X}");
        }
    }
}
