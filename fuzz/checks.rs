//! The fuzz targets' checks, shared by the libFuzzer binaries (`fuzz/fuzz_targets/*.rs`,
//! nightly) and the corpus replay test (`tests/fuzz_corpus.rs`, stable): both include
//! this file with `#[path]`. Each check takes the raw fuzz input and panics on a
//! violated property; inputs the code under test rejects are fine.
//!
//! Properties: no panic, no hang (libFuzzer's `-timeout`), no NaN or infinity in
//! anything an accepted input produces.
#![allow(dead_code)]

use myolattice::architecture::{FibreSet, LengthUnit};
use myolattice::interfaces::myolattice::ActivationCommand;
use myolattice::mechanics::{ActivationDynamics, HillFibre, HillParameters, MechanicsConfig};
use myolattice::model::MuscleModel;
use myolattice::ros::args::{
    expand_name, node_key_matches, parse_params_yaml, NodeIdentity, ParamSource, ParamValue,
    RosArgs,
};
use myolattice::ros::input::{decode_activation_cdr, ActivationInput, InputConfig};
use myolattice::ros::settings::Settings;
use std::collections::BTreeMap;
use std::path::Path;

/// A fuzz check: takes the raw input, panics on a violated property.
pub type Check = fn(&[u8]);

/// Every target's name and check, in the order `scripts/fuzz.sh` lists them.
pub const TARGETS: &[(&str, Check)] = &[
    ("model_yaml", model_yaml),
    ("model_json", model_json),
    ("fibre_csv", fibre_csv),
    ("mechanics_config", mechanics_config),
    ("hill_activation", hill_activation),
    ("ros_args", ros_args),
    ("activation_command", activation_command),
    ("kinematics_input", kinematics_input),
    ("runtime_parameters", runtime_parameters),
];

/// Reads bytes front to back; past the end every read yields zeros.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    fn take(&mut self, n: usize) -> &[u8] {
        let n = n.min(self.0.len());
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        a
    }
    fn u8(&mut self) -> u8 {
        self.take(1).first().copied().unwrap_or(0)
    }
    fn u16(&mut self) -> u16 {
        u16::from(self.u8()) | (u16::from(self.u8()) << 8)
    }
    fn f64(&mut self) -> f64 {
        let mut b = [0u8; 8];
        let s = self.take(8);
        b[..s.len()].copy_from_slice(s);
        f64::from_le_bytes(b)
    }
    /// A value that is often "interesting": raw bits (NaN, ±inf, subnormals, huge),
    /// a fraction around [0, 1], or a small integer.
    fn value(&mut self) -> f64 {
        match self.u8() % 4 {
            0 => self.f64(),
            1 => f64::from(self.u16()) / 32768.0 - 0.5,
            2 => f64::from(self.u8()) / 255.0,
            _ => f64::from(self.u8() as i8),
        }
    }
}

fn finite(what: &str, x: f64) {
    assert!(x.is_finite(), "{what} = {x} is not finite");
}

// ---------------------------------------------------------------------------
// model files

fn check_model(model: &MuscleModel) {
    let solid = &model.solid;
    for (a, k) in solid.knots().iter().enumerate() {
        for &x in k.knots() {
            finite(&format!("knot on axis {a}"), x);
        }
    }
    for p in solid.points() {
        assert!(p.iter().all(|c| c.is_finite()), "control point {p:?}");
    }
    for uvw in [[0.5, 0.5, 0.5], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]] {
        let (x, j) = solid.eval_jacobian(uvw[0], uvw[1], uvw[2]);
        assert!(x.iter().all(|c| c.is_finite()), "x{uvw:?} = {x:?}");
        assert!(j.iter().all(|c| c.is_finite()), "J{uvw:?} = {j:?}");
        let det = j.determinant();
        assert!(det.is_finite() && det > 0.0, "det J{uvw:?} = {det}");
    }
}

/// `MuscleModel::from_yaml_str`: never panics; an accepted model is finite, right-handed,
/// and its own YAML parses back to the same YAML.
pub fn model_yaml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = MuscleModel::from_yaml_str(text, "fuzz.yaml") {
        check_model(&model);
        let yaml = model.to_yaml_string();
        let again = MuscleModel::from_yaml_str(&yaml, "roundtrip.yaml")
            .expect("a model's own YAML must parse");
        assert_eq!(
            again.to_yaml_string(),
            yaml,
            "YAML round trip is not stable"
        );
    }
}

/// `MuscleModel::from_json_str`: as [`model_yaml`], the round trip through YAML.
pub fn model_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = MuscleModel::from_json_str(text, "fuzz.json") {
        check_model(&model);
        let yaml = model.to_yaml_string();
        MuscleModel::from_yaml_str(&yaml, "roundtrip.yaml").expect("a model's own YAML must parse");
    }
}

// ---------------------------------------------------------------------------
// fibre CSV

/// `FibreSet::parse_csv`: never panics; everything it accepts is finite, validates, and has
/// finite fibre lengths and bounding box (no NaN or infinity reaches the fit).
pub fn fibre_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let unit = if data.len() % 2 == 0 {
        LengthUnit::Metre
    } else {
        LengthUnit::Millimetre
    };
    if let Ok(sets) = FibreSet::parse_csv(text, "fuzz.csv", unit) {
        for set in &sets {
            set.validate().expect("an accepted fibre set validates");
            for layer in &set.layers {
                for fibre in &layer.fibres {
                    for p in &fibre.points {
                        assert!(
                            p.iter().all(|c| c.is_finite()),
                            "non-finite point accepted: {p:?}"
                        );
                    }
                    finite("fibre polyline length", fibre.polyline_length());
                }
            }
            let (lo, hi) = set.bounding_box();
            assert!(
                (hi - lo).iter().all(|c| c.is_finite() && *c >= 0.0),
                "bounding box {lo:?} .. {hi:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------
// mechanics configuration and the Hill/activation models

/// `MechanicsConfig::from_yaml_str`: never panics; an accepted configuration validates again,
/// steps its activation dynamics to a finite activation in range, and its insertion trajectory
/// interpolates to finite lengths.
pub fn mechanics_config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = MechanicsConfig::from_yaml_str(text, "fuzz.yaml") {
        cfg.validate().expect("an accepted configuration validates");
        let act = &cfg.activation;
        for (a, e) in [(0.5, 1.0), (1.0, 0.0), (act.min_activation, 1.0)] {
            let next = act.step(a, e, cfg.dt);
            assert!(
                next.is_finite() && (act.min_activation..=1.0).contains(&next),
                "step({a}, {e}, {}) = {next} with {act:?}",
                cfg.dt
            );
        }
        let tr = &cfg.insertion.trajectory;
        let mut times = vec![0.0, -1.0, 1e9, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        for (i, r) in tr.iter().enumerate() {
            times.push(r[0]);
            if i > 0 {
                times.push(0.5 * tr[i - 1][0] + 0.5 * r[0]);
            }
        }
        for t in times {
            finite(&format!("length_change_at({t})"), cfg.length_change_at(t));
        }
    }
}

/// Hill fibre and activation step with arbitrary numbers: activation stays finite in
/// `[min_activation, 1]` for any `(a, e, dt)` and any valid dynamics, including dynamics
/// a configuration file can hold; fibre forces are finite in OpenSim's domain.
pub fn hill_activation(data: &[u8]) {
    let mut d = Bytes(data);
    let (a, e, dt) = (d.f64(), d.f64(), d.f64());
    let dynamics = ActivationDynamics {
        tau_activation: 1e-3 + d.f64().abs() % 1.0,
        tau_deactivation: 1e-3 + d.f64().abs() % 1.0,
        smoothing_b: 1e-3 + d.f64().abs() % 100.0,
        min_activation: d.f64().abs() % 0.5,
        max_substep: 1e-5 + d.f64().abs() % 1e-2,
    };
    if dynamics.validate().is_ok() {
        // bound the work: very long steps take up to dt / max_substep sub-steps
        let dt = if dt.abs() < 1.0 { dt } else { dt % 1.0 };
        let out = dynamics.step(a, e, dt);
        assert!(out.is_finite(), "step({a}, {e}, {dt}) = {out}");
        assert!((dynamics.min_activation..=1.0).contains(&out));
    }

    let (l, v, act) = (d.f64(), d.f64(), d.f64());
    let params = HillParameters {
        max_isometric_force: 1e-3 + d.f64().abs() % 1e4,
        optimal_length: 1e-3 + d.f64().abs() % 1.0,
        ..Default::default()
    };
    if let (Ok(fibre), true) = (
        HillFibre::new(params),
        l.is_finite() && v.is_finite() && act.is_finite(),
    ) {
        let lopt = params.optimal_length;
        let l = lopt * (0.2 + (l.abs() % 1.6));
        let v = lopt * 10.0 * (v % 1.0);
        let act = act.abs() % 1.0;
        let f = fibre.forces(l, v, act);
        for x in [
            f.active,
            f.passive_elastic,
            f.damping,
            f.d_force_d_length,
            f.d_force_d_velocity,
        ] {
            assert!(x.is_finite(), "{f:?}");
        }
        assert!(fibre.passive_energy(l).is_finite());
    }

    // Dynamics exactly as a mechanics configuration may hold them (any values that validate)
    // with a configuration's time step (0, 0.01] s.
    let dynamics = ActivationDynamics {
        tau_activation: d.f64(),
        tau_deactivation: d.f64(),
        smoothing_b: d.f64(),
        min_activation: d.f64(),
        max_substep: d.f64(),
    };
    let dt = d.f64().abs() % 0.01;
    if dynamics.validate().is_ok() && dt > 0.0 {
        let (a, e) = (d.f64(), d.f64());
        let out = dynamics.step(a, e, dt);
        assert!(
            out.is_finite() && (dynamics.min_activation..=1.0).contains(&out),
            "step({a}, {e}, {dt}) = {out} with {dynamics:?}"
        );
    }
}

// ---------------------------------------------------------------------------
// --ros-args and params files

/// Checks the settings the node would start with: accepted means every number finite.
fn check_settings(overrides: &BTreeMap<String, ParamValue>) {
    if overrides.is_empty() {
        return; // the defaults: unit-tested in src/ros/settings.rs
    }
    let Ok((values, _unknown)) = Settings::initial_values(overrides) else {
        return;
    };
    let s = Settings::from_map(&values).expect("checked initial values make settings");
    for (name, x) in [
        ("state_rate", s.state_rate),
        ("fibre_rate", s.fibre_rate),
        ("lattice_rate", s.lattice_rate),
        ("marker_rate", s.marker_rate),
        ("diagnostics_rate", s.diagnostics_rate),
        ("input_timeout", s.input_timeout),
        ("stale_decay_time", s.stale_decay_time),
        ("warn_interval", s.warn_interval),
        ("demo_period", s.demo_period),
        ("demo_max", s.demo_max),
    ] {
        finite(name, x);
    }
}

fn check_identity(ra: &RosArgs, id: &NodeIdentity) {
    let fqn = id.fully_qualified();
    assert!(
        id.namespace.starts_with('/'),
        "namespace {:?}",
        id.namespace
    );
    assert_eq!(
        expand_name("~", id).as_deref(),
        Ok(fqn.as_str()),
        "the node's own name expands to its FQN"
    );
    let mut names: Vec<String> = [
        "activation",
        "muscle_state",
        "/diagnostics",
        "/clock",
        "~/reset",
    ]
    .map(String::from)
    .to_vec();
    names.extend(ra.remaps.iter().map(|r| r.from.clone()).take(8));
    for name in &names {
        if let Ok(t) = ra.resolve_topic(name, id) {
            assert!(t.starts_with('/') && !t.ends_with('/'), "{name} -> {t}");
            assert_eq!(
                expand_name(&t, id).as_deref(),
                Ok(t.as_str()),
                "a resolved name is fully qualified"
            );
        }
    }
    // rcl's `/**` matches every node; the node's own FQN matches itself
    assert!(node_key_matches("/**", &fqn));
    assert!(node_key_matches(&fqn, &fqn));
}

/// `--ros-args` handling. The input up to the first `\0\0` (all of it if there is none) is the
/// argument list, one argument per `\0`-separated piece; after the `\0\0` comes params-file
/// text. An input without any `\0` is also taken whole as params-file text. Checks: parse
/// and split agree, the node identity and resolved names are valid and fully qualified, and
/// the parameters from `-p` rules and from the params file give finite settings if accepted.
pub fn ros_args(data: &[u8]) {
    let (argv, params) = match data.windows(2).position(|w| w == [0, 0]) {
        Some(i) => (&data[..i], &data[i + 2..]),
        None if data.contains(&0) => (data, &[][..]),
        None => (data, data),
    };
    let tokens: Vec<String> = argv
        .split(|&b| b == 0)
        .map(|t| String::from_utf8_lossy(t).into_owned())
        .collect();

    let mut fqn = "/myolattice".to_string();
    if let Ok(ra) = RosArgs::parse(tokens.clone()) {
        let (non_ros, split) = RosArgs::split(tokens.clone()).expect("split parses like parse");
        assert_eq!(non_ros, ra.non_ros);
        assert!(split.non_ros.is_empty());
        assert_eq!(split.remaps, ra.remaps);
        assert!(non_ros.len() <= tokens.len());
        if let Ok(id) = ra.node_identity("myolattice", "/") {
            check_identity(&ra, &id);
            fqn = id.fully_qualified();
            // parameters_for without the params files (they name paths on this machine)
            let mut rules = ra.clone();
            rules.params.retain(|p| !matches!(p, ParamSource::File(_)));
            if let Ok(p) = rules.parameters_for(&id) {
                check_settings(&p);
            }
        }
        if let Some(first) = ra.non_ros.first() {
            if let Ok(id) = ra.node_identity(first, first) {
                check_identity(&ra, &id);
            }
        }
    }

    let Ok(text) = std::str::from_utf8(params) else {
        return;
    };
    if text.is_empty() {
        return;
    }
    let nodes: &[&str] = if fqn == "/myolattice" {
        &["/myolattice"]
    } else {
        &[fqn.as_str(), "/myolattice"]
    };
    for node in nodes {
        if let Ok(list) = parse_params_yaml(text, node, Path::new("fuzz.yaml")) {
            let map: BTreeMap<String, ParamValue> = list.into_iter().collect();
            check_settings(&map);
        }
    }
}

// ---------------------------------------------------------------------------
// activation commands

/// Little-endian CDR of an `ActivationCommand`, with the encapsulation header (as rclpy writes it).
pub fn encode_activation_cdr(cmd: &ActivationCommand) -> Vec<u8> {
    fn align(b: &mut Vec<u8>, n: usize) {
        while (b.len() - 4) % n != 0 {
            b.push(0);
        }
    }
    fn string(b: &mut Vec<u8>, s: &str) {
        align(b, 4);
        b.extend((s.len() as u32 + 1).to_le_bytes());
        b.extend(s.as_bytes());
        b.push(0);
    }
    let mut b = vec![0x00, 0x01, 0x00, 0x00];
    b.extend(cmd.header.stamp.sec.to_le_bytes());
    b.extend(cmd.header.stamp.nanosec.to_le_bytes());
    string(&mut b, &cmd.header.frame_id);
    align(&mut b, 4);
    b.extend((cmd.group_names.len() as u32).to_le_bytes());
    for s in &cmd.group_names {
        string(&mut b, s);
    }
    align(&mut b, 4);
    b.extend((cmd.excitation.len() as u32).to_le_bytes());
    if !cmd.excitation.is_empty() {
        align(&mut b, 8);
    }
    for x in &cmd.excitation {
        b.extend(x.to_le_bytes());
    }
    b
}

fn check_input(input: &ActivationInput) {
    let c = input.counters();
    assert_eq!(
        c.received,
        c.accepted + c.non_finite + c.wrong_length + c.unknown_group + c.undecodable,
        "every received command is accepted or rejected exactly once: {c:?}"
    );
    assert!(c.out_of_range <= c.accepted, "{c:?}");
    for &x in input.target() {
        assert!((0.0..=1.0).contains(&x), "target {:?}", input.target());
    }
}

fn check_output(out: &[f64], groups: usize) {
    assert_eq!(out.len(), groups);
    for &x in out {
        assert!(x.is_finite() && (0.0..=1.0).contains(&x), "output {out:?}");
    }
}

/// `ActivationInput` under arbitrary commands: the first bytes choose the groups and the
/// tunables, then each operation byte applies raw CDR bytes, values, a `Float64MultiArray`
/// payload, or a command built from arbitrary fields (also encoded to CDR and applied that
/// way, with the same outcome), or ticks the clock. After every operation the counters add
/// up and the targets are in [0, 1]; after every tick every output is finite and in [0, 1].
pub fn activation_command(data: &[u8]) {
    let mut d = Bytes(data);
    let head = d.u8();
    let n = 1 + usize::from(head & 3);
    let groups: Vec<String> = (0..n).map(|i| format!("g{i}")).collect();
    let config = if head & 4 == 0 {
        InputConfig {
            timeout: f64::from(d.u8()) / 100.0,
            decay_time: f64::from(d.u8()) / 1000.0,
            warn_interval: f64::from(d.u8()) / 10.0,
        }
    } else {
        InputConfig {
            timeout: d.f64(),
            decay_time: d.f64(),
            warn_interval: d.f64(),
        }
    };
    let mut input = ActivationInput::new(groups.clone(), config);
    let mut now = 0.0f64;
    let mut ops = 0;
    while !d.is_empty() && ops < 256 {
        ops += 1;
        let op = d.u8();
        match op % 8 {
            0 => {
                let len = usize::from(d.u8());
                let bytes = d.take(len).to_vec();
                let _ = input.apply_cdr(now, &bytes);
            }
            1 | 2 => {
                let cmd = command(&mut d, &groups);
                if op % 8 == 1 {
                    let _ = input.apply_values(now, &cmd.group_names, &cmd.excitation);
                } else {
                    // the same command through the CDR path decodes to itself and has the
                    // same outcome
                    let bytes = encode_activation_cdr(&cmd);
                    let back = decode_activation_cdr(&bytes).expect("our CDR decodes");
                    assert_eq!(back.header, cmd.header);
                    assert_eq!(back.group_names, cmd.group_names);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&back.excitation), bits(&cmd.excitation));
                    let mut twin = input.clone();
                    let a = input.apply_command(now, &cmd).is_ok();
                    let b = twin.apply_cdr(now, &bytes).is_ok();
                    assert_eq!(a, b, "apply_command and apply_cdr disagree on {cmd:?}");
                    assert_eq!(input.target(), twin.target());
                }
            }
            3 => {
                let k = usize::from(d.u8() % 8);
                let values: Vec<f64> = (0..k).map(|_| d.value()).collect();
                let offset = u32::from(d.u8() % 10);
                let _ = input.apply_array(now, &values, offset);
            }
            4 | 5 => {
                let dt = match d.u8() % 4 {
                    0 => d.value(),
                    _ => f64::from(d.u16()) * 1e-5,
                };
                if d.u8() % 8 == 0 {
                    now = d.value();
                } else if dt.is_finite() {
                    now += dt.max(0.0);
                }
                let out = if op % 8 == 4 {
                    input.tick(now, dt).to_vec()
                } else {
                    input.update(dt).to_vec()
                };
                check_output(&out, n);
            }
            6 => input.set_all(d.value()),
            _ => {
                if op & 0x80 == 0 {
                    input.clear();
                } else {
                    input.note_undecodable(now, "fuzz");
                }
            }
        }
        check_input(&input);
    }
    let out = input.tick(now + 1e-3, 1e-3).to_vec();
    check_output(&out, n);
    check_output(input.output(), n);
}

/// An `ActivationCommand` with fields chosen by the bytes: names mostly known groups, some
/// unknown or odd; values from [`Bytes::value`].
fn command(d: &mut Bytes, groups: &[String]) -> ActivationCommand {
    let mut cmd = ActivationCommand::default();
    cmd.header.stamp.sec = d.u16() as i16 as i32;
    cmd.header.stamp.nanosec = u32::from(d.u16()) * 15259;
    let flags = d.u8();
    let names = usize::from(flags & 7);
    let values = if flags & 8 == 0 {
        names
    } else {
        usize::from((flags >> 4) & 7)
    };
    for _ in 0..names {
        let b = d.u8();
        let name = match b % 4 {
            0..=2 => groups[usize::from(b / 4) % groups.len()].clone(),
            _ => {
                let len = usize::from(b / 16);
                String::from_utf8_lossy(d.take(len)).replace('\0', "")
            }
        };
        cmd.group_names.push(name);
    }
    cmd.excitation = (0..values).map(|_| d.value()).collect();
    cmd
}

// ---------------------------------------------------------------------------
// kinematic input (issue 14)

/// `KinematicInput` fed any sequence of joint states, lengths, shared-memory lookups,
/// steps and fault rejections: never panics, and every prescribed length is finite, inside
/// the plausible range, and moves at most `max_length_rate · dt` per step.
pub fn kinematics_input(data: &[u8]) {
    use myolattice::mechanics::{JointConfig, JointCoupling};
    let fin = |x: f64| {
        if x.is_finite() {
            x.clamp(-1e6, 1e6)
        } else {
            0.0
        }
    };
    use myolattice::ros::kinematics::{KinematicConfig, KinematicInput, KinematicLimits};
    let mut b = Bytes(data);
    let n_joints = (b.u8() % 3) as usize;
    let names = ["ankle", "knee", "hip"];
    let joints: Vec<JointConfig> = (0..n_joints)
        .map(|j| JointConfig {
            name: names[j].into(),
            // the mechanics config refuses non-finite moment arms; here they are kept finite
            moment_arm: (0..(b.u8() % 3) as usize)
                .map(|_| fin(b.value()) * 0.1)
                .collect(),
            reference_angle: fin(b.value()),
            valid_range: None,
        })
        .collect();
    let rest = 0.3;
    let limits = KinematicLimits {
        min_length_ratio: b.value(),
        max_length_ratio: 1.0 + b.value().abs(),
        max_joint_velocity: b.value().abs() * 100.0,
        min_angle: -b.value().abs() * 4.0,
        max_angle: b.value().abs() * 4.0,
        max_length_rate: b.value().abs() * 10.0,
    };
    let config = KinematicConfig {
        timeout: b.value().abs(),
        max_extrapolation: b.value().abs().min(0.5),
        warn_interval: 1.0,
        limits,
    };
    let coupling = JointCoupling::new(joints, rest);
    let mut k = KinematicInput::new(coupling, config);
    let lim = limits.sanitized();
    let (lo, hi) = k.length_range();
    let mut now = 0.0f64;
    let mut prev = k.prescribed_length();
    let mut ops = 0;
    while !b.is_empty() && ops < 500 {
        ops += 1;
        match b.u8() % 6 {
            0 => {
                let n = (b.u8() % 4) as usize;
                let ns: Vec<String> = (0..n).map(|i| names[i % 3].to_string()).collect();
                let pos: Vec<f64> = (0..n).map(|_| b.value()).collect();
                let vel: Vec<f64> = (0..(b.u8() % 4) as usize)
                    .map(|_| b.value() * 10.0)
                    .collect();
                let _ = k.apply_joint_state(now, &ns, &pos, &vel);
            }
            1 => {
                let d: Vec<f64> = (0..(b.u8() % 3) as usize)
                    .map(|_| rest + b.value())
                    .collect();
                let _ = k.apply_length(now, &d);
            }
            2 => {
                let (p, v) = (b.value(), b.value());
                let _ = k.apply_lookup(now, |_| Some((p, v)));
            }
            3 => {
                let l = rest + b.value();
                k.reject_after_fault(now, l);
                prev = k.prescribed_length();
                assert!(
                    prev.is_finite() && prev >= lo - 1e-12 && prev <= hi + 1e-12,
                    "held {prev}"
                );
            }
            _ => {
                let dt = 1e-3 * (1 + b.u8() % 4) as f64;
                now += dt * (1 + b.u8() % 50) as f64;
                if let Some(l) = k.tick_step(now, dt) {
                    finite("prescribed length", l);
                    assert!(
                        l >= lo - 1e-12 && l <= hi + 1e-12,
                        "{l} outside [{lo}, {hi}] (prev {prev}, length {:?}, limits {lim:?})",
                        k.length()
                    );
                    let step = (l - prev).abs();
                    assert!(
                        // one rounding step of slack at absurd lengths (1e15 m: ulp 2 m)
                        step <= lim.max_length_rate * dt * (1.0 + 1e-9)
                            + 4.0 * f64::EPSILON * prev.abs().max(l.abs()),
                        "moved {step} in {dt} s (from {prev} to {l}, limits {lim:?})"
                    );
                    prev = l;
                }
                for a in k.angles() {
                    finite("angle", *a);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// run-time parameter values (issue 14)

/// Any sequence of run-time parameter sets (any name, any type, any value): accepted values
/// always leave a valid `Settings` (ranges hold, nothing non-finite), refused ones change
/// nothing, and every refusal's reason is short.
pub fn runtime_parameters(data: &[u8]) {
    use myolattice::ros::args::ParamValue;
    use myolattice::ros::settings::{check_runtime, declarations};
    let mut b = Bytes(data);
    let decls = declarations();
    let (mut current, _) = Settings::initial_values(&BTreeMap::new()).expect("defaults");
    let mut ops = 0;
    while !b.is_empty() && ops < 200 {
        ops += 1;
        let name = match b.u8() % 8 {
            0 => {
                let n = (b.u8() as usize % 40) + 1;
                String::from_utf8_lossy(b.take(n)).into_owned()
            }
            1 => "use_sim_time".to_string(),
            _ => decls[b.u8() as usize % decls.len()].name.to_string(),
        };
        let value = match b.u8() % 7 {
            0 => ParamValue::Bool(b.u8() & 1 == 1),
            1 => ParamValue::Integer(b.f64().to_bits() as i64 >> (b.u8() % 64)),
            2 | 3 => ParamValue::Double(b.value() * 10f64.powi((b.u8() % 20) as i32 - 5)),
            4 => {
                let n = match b.u8() % 4 {
                    0 => 300,
                    1 => 5000,
                    _ => (b.u8() % 20) as usize,
                };
                let c = b'a' + b.u8() % 26;
                ParamValue::String(String::from_utf8_lossy(&vec![c; n]).into_owned())
            }
            5 => ParamValue::DoubleArray((0..(b.u8() % 4)).map(|_| b.value()).collect()),
            _ => {
                let n = (b.u8() as usize % 16) + 1;
                ParamValue::String(String::from_utf8_lossy(b.take(n)).into_owned())
            }
        };
        let before = current.clone();
        match check_runtime(&name, &value, &current) {
            Ok(v) => {
                current.insert(name.clone(), v);
                let s = Settings::from_map(&current).unwrap_or_else(|e| {
                    panic!("accepted {name}={value} left invalid settings: {e}")
                });
                for (what, x) in [
                    ("state_rate", s.state_rate),
                    ("diagnostics_rate", s.diagnostics_rate),
                    ("warn_interval", s.warn_interval),
                    ("demo_period", s.demo_period),
                    ("input_timeout", s.input_timeout),
                    (
                        "kinematics_max_extrapolation",
                        s.kinematics_max_extrapolation,
                    ),
                ] {
                    finite(what, x);
                }
                assert!(s.state_rate > 0.0 && s.state_rate <= 10_000.0);
                assert!(s.warn_interval >= 0.01 && s.demo_period >= 0.1);
                assert!(s.kinematics_max_extrapolation <= 0.5);
                assert!(s.marker_samples <= 64 && s.marker_max_fibres <= 512);
                assert!(s.frame_id.len() <= 256 && !s.frame_id.is_empty());
                assert!(s.kinematics_min_angle < s.kinematics_max_angle);
            }
            Err(reason) => {
                let reason = reason.to_string();
                assert_eq!(current, before, "a refused value changed nothing");
                assert!(
                    reason.len() < 600,
                    "reason of {} bytes: {reason}",
                    reason.len()
                );
            }
        }
    }
}
