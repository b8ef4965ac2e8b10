//! The node's ROS parameters: names, defaults, validation (pure).
//!
//! [`declarations`] is the list: name, type (the default's), default, range with upper bounds,
//! whether it is start-up only, and a description. The table of all of them, with their
//! ranges, is in docs/ros-interface.md and the README, and config/myolattice.params.yaml
//! lists each with its default; tests/node_cli.rs checks both against [`declarations`].
//!
//! Every parameter can be set at start-up (`-p`, `--params-file`); all but the
//! start-up-only ones can be changed at run time through the parameter services.

use super::args::ParamValue;
use std::collections::BTreeMap;

/// Why a parameter value is refused. The message names the parameter and quotes the value
/// (cut to [`LOG_VALUE_MAX`] bytes); ROS clients receive it as the set_parameters reason.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{check, ParamError};
/// let e = check("state_rate", &ParamValue::String("fast".into())).unwrap_err();
/// assert!(matches!(e, ParamError::WrongType { .. }));
/// assert_eq!(e.to_string(), "'state_rate' must be a double (like 1000), got a string 'fast'");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// `use_sim_time` set to something else than a bool.
    #[error("use_sim_time must be a bool")]
    SimTimeNotBool,
    /// The node declares no such parameter.
    #[error("unknown parameter '{name}'")]
    Unknown {
        /// The name (cut for the log).
        name: String,
    },
    /// The value has another type than the parameter's default.
    #[error("'{name}' must be {expected} (like {like}), got {got} '{value}'")]
    WrongType {
        /// Parameter.
        name: String,
        /// The declared type ("a double" …).
        expected: &'static str,
        /// The default, as an example.
        like: String,
        /// The type given.
        got: &'static str,
        /// The value given (cut for the log).
        value: String,
    },
    /// The value is outside the parameter's range.
    #[error("'{name}' must be {range}, got '{value}'")]
    OutOfRange {
        /// Parameter.
        name: String,
        /// The range.
        range: Range,
        /// The value given (cut for the log).
        value: String,
    },
    /// A string is too short or too long.
    #[error("'{name}' must be {min_len} to {max_len} bytes long, got {len} bytes ('{value}')")]
    Length {
        /// Parameter.
        name: String,
        /// Fewest bytes.
        min_len: usize,
        /// Most bytes.
        max_len: usize,
        /// Bytes given.
        len: usize,
        /// The value given (cut for the log).
        value: String,
    },
    /// A start-up-only parameter set at run time.
    #[error("'{name}' can only be set at start-up (-p or --params-file): {why}; restart the node to change it")]
    StartupOnly {
        /// Parameter.
        name: String,
        /// Why it is read only once.
        why: &'static str,
    },
    /// `kinematics.min_angle` not below `kinematics.max_angle`.
    #[error("'kinematics.min_angle' ({min:?}) must be below 'kinematics.max_angle' ({max:?})")]
    AngleOrder {
        /// `kinematics.min_angle` (rad).
        min: f64,
        /// `kinematics.max_angle` (rad).
        max: f64,
    },
    /// A declared parameter is missing from a settings map.
    #[error("missing parameter '{name}'")]
    Missing {
        /// Parameter.
        name: String,
    },
    /// An integer parameter holds another type.
    #[error("'{name}' must be an integer")]
    NotInteger {
        /// Parameter.
        name: String,
    },
}

/// Allowed values of one parameter.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{check, declaration, ParamError, Range};
/// let Range::Double { max, min_open, .. } = declaration("state_rate").unwrap().range else { panic!() };
/// assert!(min_open); // a rate of 0 Hz is refused: (0, max]
/// assert!(check("state_rate", &ParamValue::Double(max)).is_ok());
/// let e = check("state_rate", &ParamValue::Double(2.0 * max)).unwrap_err();
/// assert!(matches!(e, ParamError::OutOfRange { range: Range::Double { .. }, .. }));
/// assert!(e.to_string().contains(&format!("must be (0, {max}]")));
/// let choices = Range::String { min_len: 0, max_len: 64, choices: &["warn", "refuse"] };
/// assert_eq!(choices.to_string(), "one of warn, refuse");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// A bool: anything goes.
    Bool,
    /// A double in `[min, max]` (`min_open`: `(min, max]`); finite.
    Double {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// Whether `min` itself is refused.
        min_open: bool,
    },
    /// An integer in `[min, max]`.
    Integer {
        /// Lower bound.
        min: i64,
        /// Upper bound.
        max: i64,
    },
    /// A string of at most `max_len` bytes (`min_len` at least), one of `choices` if not empty.
    String {
        /// Shortest length (bytes).
        min_len: usize,
        /// Longest length (bytes).
        max_len: usize,
        /// Allowed values (empty: any).
        choices: &'static [&'static str],
    },
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Range::Bool => write!(f, "true or false"),
            Range::Double { min, max, min_open } => {
                write!(f, "{}{min}, {max}]", if *min_open { "(" } else { "[" })
            }
            Range::Integer { min, max } => write!(f, "[{min}, {max}]"),
            Range::String {
                min_len,
                max_len,
                choices,
            } => {
                if choices.is_empty() {
                    write!(f, "{min_len} to {max_len} bytes")
                } else {
                    write!(f, "one of {}", choices.join(", "))
                }
            }
        }
    }
}

/// One parameter's declaration.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{check_runtime, declaration, ParamDecl, ParamError, Settings};
/// let d: ParamDecl = declaration("model").unwrap();
/// assert!(d.startup_only && !d.description.is_empty());
/// // a start-up-only parameter refuses run-time sets, even of its current value
/// let (current, _) = Settings::initial_values(&Default::default()).unwrap();
/// let e = check_runtime("model", &d.default, &current).unwrap_err();
/// assert!(matches!(e, ParamError::StartupOnly { .. }));
/// assert!(e.to_string().contains("restart the node"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDecl {
    /// Name.
    pub name: &'static str,
    /// Default value (fixes the type).
    pub default: ParamValue,
    /// Whether run-time changes are refused.
    pub startup_only: bool,
    /// Allowed values.
    pub range: Range,
    /// One-line description.
    pub description: &'static str,
}

/// Longest value shown in a log line or an error message (bytes); longer ones are cut.
pub const LOG_VALUE_MAX: usize = 80;

/// A value for a log line or an error message: at most [`LOG_VALUE_MAX`] bytes of it, with the
/// full length named when it is cut.
///
/// # Examples
/// ```
/// use myolattice::ros::settings::truncate_for_log;
/// assert_eq!(truncate_for_log("short"), "short");
/// let long = "x".repeat(1_000_000);
/// let t = truncate_for_log(&long);
/// assert!(t.len() < 120 && t.ends_with("(1000000 bytes)"));
/// ```
pub fn truncate_for_log(s: &str) -> String {
    if s.len() <= LOG_VALUE_MAX {
        return s.to_string();
    }
    let mut end = LOG_VALUE_MAX;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… ({} bytes)", &s[..end], s.len())
}

fn value_for_log(v: &ParamValue) -> String {
    truncate_for_log(&v.to_string())
}

/// Every parameter the node declares (besides the built-in `use_sim_time`).
///
/// # Examples
/// ```
/// use myolattice::ros::settings::{check, declarations};
/// let decls = declarations();
/// // every default is a valid value of its own parameter, and names are unique
/// for d in &decls {
///     assert_eq!(check(d.name, &d.default).as_ref(), Ok(&d.default), "{}", d.name);
/// }
/// let mut names: Vec<&str> = decls.iter().map(|d| d.name).collect();
/// names.sort();
/// names.dedup();
/// assert_eq!(names.len(), decls.len());
/// assert!(!names.contains(&"use_sim_time"));
/// ```
pub fn declarations() -> Vec<ParamDecl> {
    use ParamValue::*;
    let d = |name, default, startup_only, range, description| ParamDecl {
        name,
        default,
        startup_only,
        range,
        description,
    };
    let dbl = |min: f64, max: f64| Range::Double {
        min,
        max,
        min_open: false,
    };
    let pos = |max: f64| Range::Double {
        min: 0.0,
        max,
        min_open: true,
    };
    let int = |min: i64, max: i64| Range::Integer { min, max };
    let text = |min_len: usize, max_len: usize| Range::String {
        min_len,
        max_len,
        choices: &[],
    };
    let one_of = |choices: &'static [&'static str]| Range::String {
        min_len: 0,
        max_len: 64,
        choices,
    };
    vec![
        d(
            "frame_id",
            String("muscle".into()),
            false,
            text(1, 256),
            "frame of every stamped message",
        ),
        d(
            "state_rate",
            Double(1000.0),
            false,
            pos(10_000.0),
            "Hz, muscle_state and tendon_force",
        ),
        d("fibre_rate", Double(100.0), false, pos(10_000.0), "Hz, fibre_states"),
        d(
            "lattice_rate",
            Double(100.0),
            false,
            pos(10_000.0),
            "Hz, control_lattice",
        ),
        d(
            "marker_rate",
            Double(10.0),
            false,
            dbl(0.0, 100.0),
            "Hz, markers (0 disables)",
        ),
        d(
            "diagnostics_rate",
            Double(1.0),
            false,
            pos(100.0),
            "Hz, /diagnostics",
        ),
        d(
            "input_timeout",
            Double(0.5),
            false,
            dbl(0.0, 3600.0),
            "s without a command before input is stale",
        ),
        d(
            "stale_decay_time",
            Double(0.05),
            false,
            dbl(0.0, 60.0),
            "s, decay time constant when stale",
        ),
        d(
            "kinematics_timeout",
            Double(0.5),
            false,
            dbl(0.0, 3600.0),
            "s without a valid joint state or length before kinematics are stale",
        ),
        d(
            "kinematics_max_extrapolation",
            Double(0.02),
            false,
            dbl(0.0, 0.5),
            "s, longest extrapolation of the kinematics with their velocities",
        ),
        // Plausible kinematics. Lengths: a muscle–tendon unit spans roughly ±30 % of its rest
        // length over a joint's range of motion (soleus: MyoLeg `soleus_r` lengthrange
        // 0.2926–0.3436 m, i.e. ±8 % around its middle), so 0.5–1.5× rest refuses only the
        // impossible. Joint speeds: the fastest human joint motions (throwing, shoulder internal
        // rotation) stay below ≈ 50 rad/s (Fleisig et al. 1995, Am J Sports Med 23:233).
        d(
            "kinematics.min_length_ratio",
            Double(0.5),
            false,
            dbl(0.05, 1.0),
            "shortest accepted muscle–tendon length, times the rest length",
        ),
        d(
            "kinematics.max_length_ratio",
            Double(1.5),
            false,
            dbl(1.0, 20.0),
            "longest accepted muscle–tendon length, times the rest length",
        ),
        d(
            "kinematics.max_joint_velocity",
            Double(50.0),
            false,
            pos(1000.0),
            "rad/s, fastest accepted joint velocity",
        ),
        d(
            "kinematics.min_angle",
            Double(-std::f64::consts::PI),
            false,
            dbl(-100.0, 100.0),
            "rad, smallest accepted joint angle (validity range of the moment-arm polynomials)",
        ),
        d(
            "kinematics.max_angle",
            Double(std::f64::consts::PI),
            false,
            dbl(-100.0, 100.0),
            "rad, largest accepted joint angle (validity range of the moment-arm polynomials)",
        ),
        d(
            "kinematics.max_length_rate",
            Double(2.5),
            false,
            pos(100.0),
            "m/s, fastest accepted muscle–tendon lengthening velocity; the prescribed length never moves faster",
        ),
        d(
            "max_consecutive_faults",
            Integer(20),
            false,
            int(1, 100_000),
            "failed steps in a row, or within 1 s, each followed by a reset, before the node stops",
        ),
        d(
            "warn_interval",
            Double(1.0),
            false,
            dbl(0.01, 3600.0),
            "s between two warnings of one kind",
        ),
        d(
            "marker_color",
            String("activation".into()),
            false,
            one_of(&["activation", "pennation"]),
            "activation or pennation",
        ),
        d(
            "marker_max_fibres",
            Integer(64),
            false,
            int(1, 512),
            "fibres drawn",
        ),
        d(
            "marker_samples",
            Integer(16),
            false,
            int(2, 64),
            "points per fibre line strip",
        ),
        d("demo", Bool(false), false, Range::Bool, "built-in excitation pattern"),
        d(
            "demo_period",
            Double(4.0),
            false,
            dbl(0.1, 3600.0),
            "s, demo period",
        ),
        d("demo_max", Double(0.8), false, dbl(0.0, 1.0), "demo peak excitation"),
        d(
            "max_catchup_steps",
            Integer(50),
            false,
            int(1, 1000),
            "steps per loop pass when behind",
        ),
        d(
            "realtime_priority",
            Integer(0),
            true,
            int(0, 99),
            "SCHED_FIFO priority of the step loop (0: normal scheduling)",
        ),
        d(
            "shm.enable",
            Bool(true),
            true,
            Range::Bool,
            "iceoryx2 shared-memory output",
        ),
        d(
            "shm.max_subscribers",
            Integer(8),
            true,
            int(1, 64),
            "shared-memory consumers",
        ),
        d(
            "shm.prefix",
            String(std::string::String::new()),
            true,
            text(0, 64),
            "iceoryx2 file prefix",
        ),
        d(
            "shm.root_path",
            String(std::string::String::new()),
            true,
            text(0, 4096),
            "iceoryx2 root folder",
        ),
        d(
            "reset_service_mapping",
            String("enhanced".into()),
            true,
            one_of(&["enhanced", "cyclone", "basic"]),
            "enhanced, cyclone or basic",
        ),
        d(
            "model",
            String(std::string::String::new()),
            true,
            text(0, 4096),
            "model file; empty: --model or the bundled soleus",
        ),
        d(
            "parameters_read_only",
            Bool(false),
            true,
            Range::Bool,
            "refuse every remote set_parameters",
        ),
        d(
            "name_collision",
            String("warn".into()),
            true,
            one_of(&["warn", "refuse"]),
            "another node with this node's name on the graph at start-up: warn or refuse to start",
        ),
    ]
}

/// The declaration of `name` (not `use_sim_time`).
///
/// # Examples
/// ```
/// use myolattice::ros::settings::{declaration, declarations, Settings};
/// let d = declaration("state_rate").unwrap();
/// assert_eq!(Some(&d), declarations().iter().find(|x| x.name == "state_rate"));
/// // the typed default is the declared one
/// assert_eq!(Some(Settings::default().state_rate), d.default.as_f64());
/// assert!(declaration("use_sim_time").is_none() && declaration("no_such").is_none());
/// ```
pub fn declaration(name: &str) -> Option<ParamDecl> {
    declarations().into_iter().find(|d| d.name == name)
}

/// Colouring of the fibre markers.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{MarkerColor, Settings};
/// let overrides = [("marker_color".to_string(), ParamValue::String("pennation".into()))].into();
/// let (map, _) = Settings::initial_values(&overrides).unwrap();
/// assert_eq!(Settings::from_map(&map).unwrap().marker_color, MarkerColor::Pennation);
/// assert_eq!(Settings::default().marker_color, MarkerColor::Activation);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerColor {
    /// By activation, blue (0) to red (1).
    Activation,
    /// By pennation angle, blue (0) to red (45°).
    Pennation,
}

/// The typed values of every parameter.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{ParamError, Settings};
/// use std::collections::BTreeMap;
/// let mut o = BTreeMap::new();
/// o.insert("state_rate".to_string(), ParamValue::Integer(500)); // an integer for a double
/// o.insert("shm.enable".to_string(), ParamValue::Bool(false));
/// o.insert("no_such".to_string(), ParamValue::Bool(true));
/// let (map, unknown) = Settings::initial_values(&o).unwrap();
/// assert_eq!(unknown, ["no_such"]); // reported, not applied
/// let s = Settings::from_map(&map).unwrap();
/// assert_eq!((s.state_rate, s.shm_enable), (500.0, false));
/// assert_eq!(s.frame_id, Settings::default().frame_id); // the rest are defaults
/// // a map without a declared parameter is refused, naming it
/// let mut partial = map.clone();
/// partial.remove("frame_id");
/// assert_eq!(Settings::from_map(&partial), Err(ParamError::Missing { name: "frame_id".into() }));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Frame of stamped messages.
    pub frame_id: String,
    /// Hz.
    pub state_rate: f64,
    /// Hz.
    pub fibre_rate: f64,
    /// Hz.
    pub lattice_rate: f64,
    /// Hz.
    pub marker_rate: f64,
    /// Hz.
    pub diagnostics_rate: f64,
    /// s.
    pub input_timeout: f64,
    /// s.
    pub stale_decay_time: f64,
    /// s.
    pub kinematics_timeout: f64,
    /// s.
    pub kinematics_max_extrapolation: f64,
    /// Shortest accepted muscle–tendon length / rest length.
    pub kinematics_min_length_ratio: f64,
    /// Longest accepted muscle–tendon length / rest length.
    pub kinematics_max_length_ratio: f64,
    /// rad/s.
    pub kinematics_max_joint_velocity: f64,
    /// rad.
    pub kinematics_min_angle: f64,
    /// rad.
    pub kinematics_max_angle: f64,
    /// m/s.
    pub kinematics_max_length_rate: f64,
    /// Failed steps in a row before a clean stop.
    pub max_consecutive_faults: usize,
    /// s.
    pub warn_interval: f64,
    /// Marker colouring.
    pub marker_color: MarkerColor,
    /// Fibres drawn.
    pub marker_max_fibres: usize,
    /// Points per fibre.
    pub marker_samples: usize,
    /// Demo pattern on.
    pub demo: bool,
    /// s.
    pub demo_period: f64,
    /// Peak demo excitation.
    pub demo_max: f64,
    /// Steps per loop pass when behind.
    pub max_catchup_steps: usize,
    /// SCHED_FIFO priority of the step loop; 0 keeps the normal scheduler.
    pub realtime_priority: usize,
    /// Shared memory on.
    pub shm_enable: bool,
    /// Shared-memory consumers.
    pub shm_max_subscribers: usize,
    /// iceoryx2 prefix.
    pub shm_prefix: String,
    /// iceoryx2 root path.
    pub shm_root_path: String,
    /// Service mapping of `~/reset`.
    pub reset_service_mapping: String,
    /// Model file from the `model` parameter (empty: none).
    pub model: String,
    /// Refuse every remote set_parameters.
    pub parameters_read_only: bool,
    /// `warn` or `refuse` when another node has this node's name.
    pub name_collision: String,
    /// Follow /clock.
    pub use_sim_time: bool,
}

impl Default for Settings {
    fn default() -> Self {
        let mut map = BTreeMap::new();
        for d in declarations() {
            map.insert(d.name.to_string(), d.default);
        }
        Self::from_map(&map).expect("defaults are valid")
    }
}

/// Checks one value for a declared parameter (type and range); returns the value
/// coerced to the declared type (integers are accepted for doubles). Error messages quote
/// values cut to [`LOG_VALUE_MAX`] bytes.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{check, ParamError, LOG_VALUE_MAX};
/// // integers are accepted for doubles, and come back as doubles
/// assert_eq!(check("state_rate", &ParamValue::Integer(250)), Ok(ParamValue::Double(250.0)));
/// assert!(matches!(check("no_such", &ParamValue::Bool(true)), Err(ParamError::Unknown { .. })));
/// // a huge value is quoted cut short in the message
/// let e = check("state_rate", &ParamValue::String("9".repeat(10_000))).unwrap_err();
/// assert!(e.to_string().len() < 2 * LOG_VALUE_MAX + 100);
/// ```
pub fn check(name: &str, value: &ParamValue) -> Result<ParamValue, ParamError> {
    if name == "use_sim_time" {
        return match value {
            ParamValue::Bool(_) => Ok(value.clone()),
            _ => Err(ParamError::SimTimeNotBool),
        };
    }
    let decl = declaration(name).ok_or_else(|| ParamError::Unknown {
        name: truncate_for_log(name),
    })?;
    let v = match (&decl.default, value) {
        (ParamValue::Double(_), ParamValue::Integer(i)) => ParamValue::Double(*i as f64),
        (a, b) if std::mem::discriminant(a) == std::mem::discriminant(b) => b.clone(),
        (a, b) => {
            return Err(ParamError::WrongType {
                name: name.to_string(),
                expected: type_name(a),
                like: a.to_string(),
                got: type_name(b),
                value: value_for_log(b),
            })
        }
    };
    let out_of_range = || ParamError::OutOfRange {
        name: name.to_string(),
        range: decl.range,
        value: value_for_log(&v),
    };
    match (&decl.range, &v) {
        (Range::Double { min, max, min_open }, ParamValue::Double(x)) => {
            let low_ok = if *min_open { *x > *min } else { *x >= *min };
            if !(x.is_finite() && low_ok && *x <= *max) {
                return Err(out_of_range());
            }
        }
        (Range::Integer { min, max }, ParamValue::Integer(i)) if *i < *min || *i > *max => {
            return Err(out_of_range());
        }
        (
            Range::String {
                min_len,
                max_len,
                choices,
            },
            ParamValue::String(s),
        ) => {
            if s.len() > *max_len || s.len() < *min_len {
                return Err(ParamError::Length {
                    name: name.to_string(),
                    min_len: *min_len,
                    max_len: *max_len,
                    len: s.len(),
                    value: truncate_for_log(s),
                });
            }
            if !choices.is_empty() && !choices.contains(&s.as_str()) {
                return Err(out_of_range());
            }
        }
        _ => {}
    }
    Ok(v)
}

/// Checks a value set at run time (`current`: the values now): [`check`], plus the rules that
/// span parameters or time: start-up-only parameters refuse every run-time set (with the
/// reason), and `kinematics.min_angle` stays below `kinematics.max_angle`.
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// use myolattice::ros::settings::{check_runtime, ParamError, Settings};
/// let (current, _) = Settings::initial_values(&Default::default()).unwrap();
/// assert_eq!(check_runtime("state_rate", &ParamValue::Double(200.0), &current), Ok(ParamValue::Double(200.0)));
/// // a minimum angle above the current maximum is refused, naming both
/// let max = current["kinematics.max_angle"].as_f64().unwrap();
/// let e = check_runtime("kinematics.min_angle", &ParamValue::Double(max + 0.1), &current).unwrap_err();
/// assert!(matches!(e, ParamError::AngleOrder { .. }));
/// assert!(e.to_string().contains("'kinematics.max_angle'"));
/// ```
pub fn check_runtime(
    name: &str,
    value: &ParamValue,
    current: &BTreeMap<String, ParamValue>,
) -> Result<ParamValue, ParamError> {
    let v = check(name, value)?;
    if let Some(d) = declaration(name) {
        // refused even when the value is the current one: a "successful" reply would claim a
        // change the node cannot make
        if d.startup_only {
            return Err(ParamError::StartupOnly {
                name: name.to_string(),
                why: match name {
                    "shm.enable" | "shm.max_subscribers" | "shm.prefix" | "shm.root_path" => {
                        "the shared-memory services are created once, when the node starts"
                    }
                    "model" => "the muscle is built once, when the node starts",
                    "reset_service_mapping" => {
                        "the ~/reset service is created once, when the node starts"
                    }
                    "parameters_read_only" => "it guards the parameters themselves",
                    _ => "it is read once, when the node starts",
                },
            });
        }
    }
    let f = |n: &str| -> Option<f64> {
        if n == name {
            v.as_f64()
        } else {
            current.get(n).and_then(|x| x.as_f64())
        }
    };
    if let (Some(lo), Some(hi)) = (f("kinematics.min_angle"), f("kinematics.max_angle")) {
        if lo >= hi && (name == "kinematics.min_angle" || name == "kinematics.max_angle") {
            return Err(ParamError::AngleOrder { min: lo, max: hi });
        }
    }
    Ok(v)
}

fn type_name(v: &ParamValue) -> &'static str {
    match v {
        ParamValue::Bool(_) => "a bool",
        ParamValue::Integer(_) => "an integer",
        ParamValue::Double(_) => "a double",
        ParamValue::String(_) => "a string",
        ParamValue::BoolArray(_) => "a bool array",
        ParamValue::IntegerArray(_) => "an integer array",
        ParamValue::DoubleArray(_) => "a double array",
        ParamValue::StringArray(_) => "a string array",
    }
}

impl Settings {
    /// Typed settings from a complete name → value map (defaults filled in by the caller).
    ///
    /// # Failures
    /// [`ParamError`] for the first missing or invalid value.
    pub fn from_map(m: &BTreeMap<String, ParamValue>) -> Result<Self, ParamError> {
        let get = |n: &str| -> Result<ParamValue, ParamError> {
            let v = m.get(n).ok_or_else(|| ParamError::Missing {
                name: n.to_string(),
            })?;
            check(n, v)
        };
        let f = |n: &str| -> Result<f64, ParamError> { Ok(get(n)?.as_f64().unwrap_or_default()) };
        let i = |n: &str| -> Result<usize, ParamError> {
            match get(n)? {
                ParamValue::Integer(i) => Ok(i.max(0) as usize),
                _ => Err(ParamError::NotInteger {
                    name: n.to_string(),
                }),
            }
        };
        let s = |n: &str| -> Result<String, ParamError> {
            Ok(get(n)?.as_str().unwrap_or_default().to_string())
        };
        let b = |n: &str| -> Result<bool, ParamError> { Ok(get(n)?.as_bool().unwrap_or_default()) };
        let out = Self {
            frame_id: s("frame_id")?,
            state_rate: f("state_rate")?,
            fibre_rate: f("fibre_rate")?,
            lattice_rate: f("lattice_rate")?,
            marker_rate: f("marker_rate")?,
            diagnostics_rate: f("diagnostics_rate")?,
            input_timeout: f("input_timeout")?,
            stale_decay_time: f("stale_decay_time")?,
            kinematics_timeout: f("kinematics_timeout")?,
            kinematics_max_extrapolation: f("kinematics_max_extrapolation")?,
            kinematics_min_length_ratio: f("kinematics.min_length_ratio")?,
            kinematics_max_length_ratio: f("kinematics.max_length_ratio")?,
            kinematics_max_joint_velocity: f("kinematics.max_joint_velocity")?,
            kinematics_min_angle: f("kinematics.min_angle")?,
            kinematics_max_angle: f("kinematics.max_angle")?,
            kinematics_max_length_rate: f("kinematics.max_length_rate")?,
            max_consecutive_faults: i("max_consecutive_faults")?,
            warn_interval: f("warn_interval")?,
            marker_color: if s("marker_color")? == "pennation" {
                MarkerColor::Pennation
            } else {
                MarkerColor::Activation
            },
            marker_max_fibres: i("marker_max_fibres")?,
            marker_samples: i("marker_samples")?.max(2),
            demo: b("demo")?,
            demo_period: f("demo_period")?,
            demo_max: f("demo_max")?,
            max_catchup_steps: i("max_catchup_steps")?,
            realtime_priority: i("realtime_priority")?,
            shm_enable: b("shm.enable")?,
            shm_max_subscribers: i("shm.max_subscribers")?,
            shm_prefix: s("shm.prefix")?,
            shm_root_path: s("shm.root_path")?,
            reset_service_mapping: s("reset_service_mapping")?,
            model: s("model")?,
            parameters_read_only: b("parameters_read_only")?,
            name_collision: s("name_collision")?,
            use_sim_time: m
                .get("use_sim_time")
                .and_then(|v| v.as_bool())
                .unwrap_or(false),
        };
        if out.kinematics_min_angle >= out.kinematics_max_angle {
            return Err(ParamError::AngleOrder {
                min: out.kinematics_min_angle,
                max: out.kinematics_max_angle,
            });
        }
        Ok(out)
    }

    /// Merges start-up overrides into the defaults. Unknown names are returned
    /// (the caller warns and ignores them); bad values are errors.
    pub fn initial_values(
        overrides: &BTreeMap<String, ParamValue>,
    ) -> Result<(BTreeMap<String, ParamValue>, Vec<String>), ParamError> {
        let mut m: BTreeMap<String, ParamValue> = declarations()
            .into_iter()
            .map(|d| (d.name.to_string(), d.default))
            .collect();
        m.insert("use_sim_time".into(), ParamValue::Bool(false));
        let mut unknown = Vec::new();
        for (k, v) in overrides {
            if !m.contains_key(k) {
                unknown.push(k.clone());
                continue;
            }
            let v = check(k, v)?;
            m.insert(k.clone(), v);
        }
        Ok((m, unknown))
    }
}

/// The demo excitation pattern at time `t` (s): a ramp up, a hold, a ramp down and a rest, a
/// quarter of the period each (1 s at the default 4 s), repeating every `period` s, peaking at `max`.
///
/// # Examples
/// ```
/// use myolattice::ros::settings::demo_excitation;
/// let (p, max) = (4.0, 0.8);
/// // quarters of the period: ramp up, hold, ramp down, rest
/// assert_eq!(demo_excitation(0.0, p, max), 0.0);
/// assert!((demo_excitation(0.5, p, max) - max / 2.0).abs() < 1e-12);
/// assert_eq!(demo_excitation(1.5, p, max), max);
/// assert!((demo_excitation(2.5, p, max) - max / 2.0).abs() < 1e-12);
/// assert_eq!(demo_excitation(3.5, p, max), 0.0);
/// // periodic; a bad period gives 0
/// assert!((demo_excitation(0.5 + 3.0 * p, p, max) - demo_excitation(0.5, p, max)).abs() < 1e-12);
/// assert_eq!(demo_excitation(1.0, 0.0, max), 0.0);
/// ```
pub fn demo_excitation(t: f64, period: f64, max: f64) -> f64 {
    if period.is_nan() || period <= 0.0 || !t.is_finite() {
        return 0.0;
    }
    let x = (t.rem_euclid(period)) / period; // [0, 1)
    let y = if x < 0.25 {
        x / 0.25
    } else if x < 0.5 {
        1.0
    } else if x < 0.75 {
        1.0 - (x - 0.5) / 0.25
    } else {
        0.0
    };
    (max * y).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_overrides() {
        let s = Settings::default();
        assert_eq!(s.state_rate, 1000.0);
        assert_eq!(s.marker_color, MarkerColor::Activation);
        let mut o = BTreeMap::new();
        o.insert("state_rate".to_string(), ParamValue::Integer(500));
        o.insert("bogus".to_string(), ParamValue::Bool(true));
        o.insert(
            "marker_color".to_string(),
            ParamValue::String("pennation".into()),
        );
        let (m, unknown) = Settings::initial_values(&o).unwrap();
        assert_eq!(unknown, vec!["bogus".to_string()]);
        let s = Settings::from_map(&m).unwrap();
        assert_eq!(s.state_rate, 500.0);
        assert_eq!(s.marker_color, MarkerColor::Pennation);
    }

    #[test]
    fn validation() {
        assert!(check("state_rate", &ParamValue::Double(-1.0)).is_err());
        assert!(check("state_rate", &ParamValue::Double(f64::NAN)).is_err());
        assert!(check("marker_rate", &ParamValue::Double(0.0)).is_ok());
        assert!(check("state_rate", &ParamValue::String("fast".into())).is_err());
        assert!(check("demo_max", &ParamValue::Double(1.5)).is_err());
        assert!(check("marker_color", &ParamValue::String("green".into())).is_err());
        assert!(check("nope", &ParamValue::Bool(true)).is_err());
        assert!(check("use_sim_time", &ParamValue::Integer(1)).is_err());
        assert_eq!(
            check("input_timeout", &ParamValue::Integer(2)).unwrap(),
            ParamValue::Double(2.0)
        );
    }

    #[test]
    fn every_parameter_has_an_upper_bound_and_a_documented_row() {
        let doc = include_str!("../../docs/ros-interface.md");
        for d in declarations() {
            match d.range {
                Range::Double { max, .. } => assert!(max.is_finite(), "{}", d.name),
                Range::Integer { max, .. } => assert!(max < i64::MAX, "{}", d.name),
                Range::String { max_len, .. } => assert!(max_len <= 4096, "{}", d.name),
                Range::Bool => {}
            }
            assert!(
                doc.contains(&format!("`{}`", d.name)),
                "{} not in docs/ros-interface.md",
                d.name
            );
            assert!(check(d.name, &d.default).is_ok(), "default of {}", d.name);
        }
    }

    #[test]
    fn the_issues_values_are_refused_with_short_reasons() {
        use ParamValue::*;
        for (n, v) in [
            ("state_rate", Double(1e12)),
            ("diagnostics_rate", Double(1e12)),
            ("warn_interval", Double(0.0)),
            ("demo_period", Double(1e-300)),
            ("input_timeout", Double(1e308)),
            ("kinematics_timeout", Double(1e300)),
            ("kinematics_max_extrapolation", Double(1e300)),
            ("marker_samples", Integer(100_000)),
            ("frame_id", String("x".repeat(1_000_000))),
        ] {
            let e = check(n, &v).unwrap_err().to_string();
            assert!(e.len() < 300 && e.contains(n), "{n}: {e}");
        }
        assert!(check("frame_id", &String("x".repeat(256))).is_ok());
    }

    #[test]
    fn runtime_rules() {
        let (m, _) = Settings::initial_values(&BTreeMap::new()).unwrap();
        // start-up-only: refused even with the current value, with the reason
        let e = check_runtime("shm.enable", &ParamValue::Bool(true), &m).unwrap_err();
        assert!(
            matches!(&e, ParamError::StartupOnly { name, .. } if name == "shm.enable"),
            "{e:?}"
        );
        let e = e.to_string();
        assert!(e.contains("start-up") && e.contains("shared-memory"), "{e}");
        // angles stay ordered
        assert_eq!(
            check_runtime("kinematics.min_angle", &ParamValue::Double(4.0), &m),
            Err(ParamError::AngleOrder {
                min: 4.0,
                max: m["kinematics.max_angle"].as_f64().unwrap()
            })
        );
        assert!(check_runtime("kinematics.min_angle", &ParamValue::Double(-1.0), &m).is_ok());
        // integers for doubles
        assert_eq!(
            check_runtime("fibre_rate", &ParamValue::Integer(20), &m).unwrap(),
            ParamValue::Double(20.0)
        );
    }

    #[test]
    fn demo_pattern() {
        assert_eq!(demo_excitation(0.0, 4.0, 0.8), 0.0);
        assert!((demo_excitation(0.5, 4.0, 0.8) - 0.4).abs() < 1e-12);
        assert_eq!(demo_excitation(1.5, 4.0, 0.8), 0.8);
        assert_eq!(demo_excitation(3.5, 4.0, 0.8), 0.0);
        assert_eq!(demo_excitation(f64::NAN, 4.0, 0.8), 0.0);
    }
}
