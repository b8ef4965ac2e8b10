//! Parameters: the ROS parameter values of [`Settings`], the validator ros2-client asks
//! before every set, and the periodic read-back of the values the node runs with.

use crate::ros::args::ParamValue;
use crate::ros::input::InputConfig;
use crate::ros::kinematics::{KinematicConfig, KinematicLimits};
use crate::ros::settings::{self, Settings};
use ros2_client::{Node, ParameterValue};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// A parameter value as ros2-client holds it.
pub(super) fn to_ros(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(x) => ParameterValue::Double(*x),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::BoolArray(a) => ParameterValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => ParameterValue::StringArray(a.clone()),
    }
}

/// A ros2-client parameter value as [`ParamValue`] (`None`: a type the node never declares).
pub(super) fn from_ros(v: &ParameterValue) -> Option<ParamValue> {
    Some(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(x) => ParamValue::Double(*x),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::BooleanArray(a) => ParamValue::BoolArray(a.clone()),
        ParameterValue::IntegerArray(a) => ParamValue::IntegerArray(a.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        ParameterValue::StringArray(a) => ParamValue::StringArray(a.clone()),
        _ => return None,
    })
}

/// The node options: `/rosout`, the declared parameters with their start-up `values`, and the
/// validator. Call the returned arm function once the node is built: from then on the
/// validator applies the run-time rules (and `read_only`).
///
/// Run-time validator (also run once on each declared start-up value): types and ranges per
/// `settings::check`; start-up-only parameters keep their start-up value. Undeclared
/// parameters are "allowed" only so that ros2-client lets an integer replace a double (its
/// own type check would refuse it); the validator refuses every undeclared name and every
/// other change of type, and [`normalise_doubles`] stores such integers back as doubles.
pub(super) fn node_options(
    values: &BTreeMap<String, ParamValue>,
    read_only: bool,
) -> (ros2_client::NodeOptions, impl FnOnce()) {
    let armed = Arc::new(AtomicBool::new(false));
    let mirror = Arc::new(Mutex::new(values.clone()));
    let armed_v = Arc::clone(&armed);
    // ros2-client's validator signature: the reason travels to the caller as text.
    let validator =
        move |name: &str, v: &ParameterValue| -> ros2_client::parameters::SetParametersResult {
            let name_shown = settings::truncate_for_log(name);
            if read_only && armed_v.load(Ordering::SeqCst) {
                return Err(format!(
                "'{name_shown}': parameters are read-only (parameters_read_only:=true at start-up)"
            ));
            }
            let pv =
                from_ros(v).ok_or_else(|| format!("'{name_shown}': unsupported parameter type"))?;
            let mut current = mirror.lock().unwrap_or_else(|e| e.into_inner());
            let checked = if armed_v.load(Ordering::SeqCst) {
                settings::check_runtime(name, &pv, &current)
            } else {
                // the start-up values, validated by ros2-client while the node is built
                settings::check(name, &pv)
            }
            .map_err(|e| e.to_string())?;
            current.insert(name.to_string(), checked);
            Ok(())
        };
    let mut opts = ros2_client::NodeOptions::new()
        .enable_rosout(true)
        .allow_undeclared_parameters(true)
        .parameter_validator(Box::new(validator));
    for (k, v) in values {
        opts = opts.declare_parameter(k, to_ros(v));
    }
    (opts, move || armed.store(true, Ordering::SeqCst))
}

/// The activation-input configuration of `s`.
pub(super) fn input_config(s: &Settings) -> InputConfig {
    InputConfig {
        timeout: s.input_timeout,
        decay_time: s.stale_decay_time,
        warn_interval: s.warn_interval,
    }
}

/// The kinematic-input configuration of `s`.
pub(super) fn kinematic_config(s: &Settings) -> KinematicConfig {
    KinematicConfig {
        timeout: s.kinematics_timeout,
        max_extrapolation: s.kinematics_max_extrapolation,
        warn_interval: s.warn_interval,
        limits: KinematicLimits {
            min_length_ratio: s.kinematics_min_length_ratio,
            max_length_ratio: s.kinematics_max_length_ratio,
            max_joint_velocity: s.kinematics_max_joint_velocity,
            min_angle: s.kinematics_min_angle,
            max_angle: s.kinematics_max_angle,
            max_length_rate: s.kinematics_max_length_rate,
        },
    }
}

/// The settings the node's parameters hold now (`None` while one is missing or invalid).
fn read_settings(node: &Node) -> Option<Settings> {
    let mut m = BTreeMap::new();
    for d in settings::declarations() {
        let v = node.get_parameter(d.name).and_then(|v| from_ros(&v))?;
        m.insert(d.name.to_string(), v);
    }
    if let Some(v) = node
        .get_parameter("use_sim_time")
        .and_then(|v| from_ros(&v))
    {
        m.insert("use_sim_time".into(), v);
    }
    Settings::from_map(&m).ok()
}

/// Stores integers given for double parameters back as doubles (ros2-client keeps the type
/// it was given; the validator already accepted the value).
fn normalise_doubles(node: &Node) {
    for d in settings::declarations() {
        if let ParamValue::Double(_) = d.default {
            if let Some(ParameterValue::Integer(i)) = node.get_parameter(d.name) {
                if let Err(e) = node.set_parameter(d.name, ParameterValue::Double(i as f64)) {
                    log::warn!("cannot store '{}' as a double: {e}", d.name);
                }
            }
        }
    }
}

/// The periodic parameter poll: with `read_only`, puts `use_sim_time` (ros2-client's own
/// parameter, which the validator is not asked about) back to its start-up value; otherwise
/// normalises integer doubles. Returns the settings when they differ from `current`.
pub(super) fn poll(node: &Node, read_only: bool, current: &Settings) -> Option<Settings> {
    if read_only {
        let start = ParameterValue::Boolean(current.use_sim_time);
        if node
            .get_parameter("use_sim_time")
            .is_some_and(|v| v != start)
        {
            log::warn!("parameters are read-only: use_sim_time set back to its start-up value");
            let _ = node.set_parameter("use_sim_time", start);
        }
    } else {
        normalise_doubles(node);
    }
    read_settings(node).filter(|new| new != current)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_through_ros() {
        for v in [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(0.25),
            ParamValue::String("soleus".into()),
            ParamValue::BoolArray(vec![true, false]),
            ParamValue::IntegerArray(vec![1, 2]),
            ParamValue::DoubleArray(vec![0.5]),
            ParamValue::StringArray(vec!["a".into()]),
        ] {
            assert_eq!(from_ros(&to_ros(&v)), Some(v));
        }
        assert_eq!(from_ros(&ParameterValue::NotSet), None);
    }

    #[test]
    fn configs_follow_the_settings() {
        let s = Settings {
            input_timeout: 0.3,
            kinematics_max_angle: 0.7,
            ..Settings::default()
        };
        assert_eq!(input_config(&s).timeout, 0.3);
        assert_eq!(kinematic_config(&s).limits.max_angle, 0.7);
        assert_eq!(kinematic_config(&s).warn_interval, s.warn_interval);
    }
}
