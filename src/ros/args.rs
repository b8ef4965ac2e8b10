//! `--ros-args` parsing and ROS name resolution (pure, no DDS).
//!
//! Supported, with rcl's semantics:
//! * `-r` / `--remap [node:]from:=to`, including `__ns:=/ns` and `__node:=name`
//!   (`__name` is accepted as an alias);
//! * `-p` / `--param [node:]name:=value`, the value parsed as YAML
//!   (`true`, `3`, `0.5`, `[1, 2]`, `text`);
//! * `--params-file FILE` with the standard `node: ros__parameters:` YAML, node
//!   keys matched against the node's fully qualified name with `*` (one token)
//!   and `**` (any number of tokens) wildcards, nested dictionaries flattened
//!   with `.`; namespaces may also be nested keys (`/ns: node: ros__parameters:`);
//! * `--log-level [logger:=]LEVEL`;
//! * `--enclave`/`-e`, `--disable-rosout-logs`, `--enable-rosout-logs`,
//!   `--disable-stdout-logs`, `--enable-stdout-logs`,
//!   `--disable-external-lib-logs`: accepted and ignored (recorded in `ignored`).
//!
//! Several `--ros-args` sections may appear; each ends at `--` or at the end.
//! Overrides apply in the order they appear (a later `-p` or params file wins).
//!
//! # Examples
//!
//! ```
//! use myolattice::ros::args::{RosArgs, ParamValue};
//! let argv = ["--ros-args", "-r", "__ns:=/leg", "-r", "activation:=/emg/soleus", "-p", "state_rate:=500.0"];
//! let ra = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
//! let id = ra.node_identity("myolattice", "/").unwrap();
//! assert_eq!(id.fully_qualified(), "/leg/myolattice");
//! assert_eq!(ra.resolve_topic("activation", &id).unwrap(), "/emg/soleus");
//! assert_eq!(ra.resolve_topic("muscle_state", &id).unwrap(), "/leg/muscle_state");
//! let params = ra.parameters_for(&id).unwrap();
//! assert_eq!(params["state_rate"], ParamValue::Double(500.0));
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Errors of `--ros-args` parsing and name resolution.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{RosArgs, RosArgsError};
/// let parse = |argv: &[&str]| RosArgs::parse(argv.iter().map(|s| s.to_string()));
/// // a flag without its value names the flag and its position
/// let e = parse(&["out.csv", "--ros-args", "-p"]).unwrap_err();
/// assert_eq!(e, RosArgsError::MissingValue { flag: "-p".into(), index: 2 });
/// assert_eq!(e.to_string(), "--ros-args: '-p' needs a value (argument 2)");
/// // a rule without := names the rule
/// let e = parse(&["--ros-args", "-r", "activation"]).unwrap_err();
/// assert!(matches!(e, RosArgsError::MalformedRule { kind: "remap", .. }));
/// assert!(e.to_string().contains("'activation'"));
/// ```
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RosArgsError {
    /// A flag that needs a value came last.
    #[error("--ros-args: '{flag}' needs a value (argument {index})")]
    MissingValue {
        /// The flag.
        flag: String,
        /// Its position in the argument list (0-based).
        index: usize,
    },
    /// A flag inside `--ros-args` that is not supported.
    #[error("--ros-args: unknown argument '{arg}' (argument {index})")]
    UnknownArgument {
        /// The argument.
        arg: String,
        /// Its position in the argument list (0-based).
        index: usize,
    },
    /// A remap or parameter rule without `:=`.
    #[error("--ros-args: malformed {kind} rule '{rule}': expected [node:]name:=value")]
    MalformedRule {
        /// "remap" or "param".
        kind: &'static str,
        /// The rule text.
        rule: String,
    },
    /// A name that is not a valid ROS name.
    #[error("invalid ROS name '{name}': {reason}")]
    InvalidName {
        /// The name.
        name: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A parameter value that is not valid YAML or not a ROS parameter type.
    #[error("parameter '{name}': {reason}")]
    BadParameter {
        /// Parameter name (or file key path).
        name: String,
        /// Why.
        reason: String,
    },
    /// A params file that cannot be read or parsed.
    #[error("params file {path}: {reason}")]
    ParamsFile {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// A ROS parameter value (the types of `rcl_interfaces/msg/ParameterValue`).
///
/// # Examples
/// ```
/// use myolattice::ros::args::ParamValue;
/// // command-line values are YAML, as rcl reads them
/// assert_eq!(ParamValue::parse_yaml("a", "true").unwrap(), ParamValue::Bool(true));
/// assert_eq!(ParamValue::parse_yaml("a", "3").unwrap(), ParamValue::Integer(3));
/// assert_eq!(ParamValue::parse_yaml("a", "[0.5, 1.5]").unwrap(), ParamValue::DoubleArray(vec![0.5, 1.5]));
/// assert_eq!(ParamValue::parse_yaml("a", "soleus").unwrap().as_str(), Some("soleus"));
/// // integers read as numbers too
/// assert_eq!(ParamValue::Integer(2).as_f64(), Some(2.0));
/// assert_eq!(ParamValue::Bool(true).as_f64(), None);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// bool.
    Bool(bool),
    /// int64.
    Integer(i64),
    /// float64.
    Double(f64),
    /// string.
    String(String),
    /// bool[].
    BoolArray(Vec<bool>),
    /// int64[].
    IntegerArray(Vec<i64>),
    /// float64[].
    DoubleArray(Vec<f64>),
    /// string[].
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The value as f64 if it is a number (integers convert).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Self::Double(x) => Some(*x),
            Self::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }

    /// The value as bool.
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Self::Bool(b) => Some(*b),
            _ => None,
        }
    }

    /// The value as a string slice.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Self::String(s) => Some(s),
            _ => None,
        }
    }

    /// Parses a command-line parameter value as YAML, as rcl does.
    pub fn parse_yaml(name: &str, text: &str) -> Result<Self, RosArgsError> {
        let v: serde_json::Value = if text.trim().is_empty() {
            serde_json::Value::String(String::new())
        } else {
            serde_saphyr::from_str(text).map_err(|e| RosArgsError::BadParameter {
                name: name.to_string(),
                reason: format!("value '{text}' is not valid YAML: {e}"),
            })?
        };
        Self::from_json(name, &v)
    }

    /// Converts a parsed YAML/JSON value into a parameter value.
    pub fn from_json(name: &str, v: &serde_json::Value) -> Result<Self, RosArgsError> {
        use serde_json::Value as J;
        let bad = |reason: String| RosArgsError::BadParameter {
            name: name.to_string(),
            reason,
        };
        Ok(match v {
            J::Bool(b) => Self::Bool(*b),
            J::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Self::Integer(i)
                } else if let Some(x) = n.as_f64() {
                    Self::Double(x)
                } else {
                    return Err(bad(format!("number {n} out of range")));
                }
            }
            J::String(s) => Self::String(s.clone()),
            J::Null => return Err(bad("null is not a parameter value".into())),
            J::Object(_) => return Err(bad("a map is not a parameter value".into())),
            J::Array(items) => {
                if items.is_empty() {
                    return Err(bad(
                        "empty arrays have no type; give at least one element".into()
                    ));
                }
                if items.iter().all(|x| x.is_boolean()) {
                    Self::BoolArray(items.iter().filter_map(|x| x.as_bool()).collect())
                } else if items.iter().all(|x| x.is_i64()) {
                    Self::IntegerArray(items.iter().filter_map(|x| x.as_i64()).collect())
                } else if items.iter().all(|x| x.is_number()) {
                    Self::DoubleArray(items.iter().filter_map(|x| x.as_f64()).collect())
                } else if items.iter().all(|x| x.is_string()) {
                    Self::StringArray(
                        items
                            .iter()
                            .filter_map(|x| x.as_str().map(str::to_string))
                            .collect(),
                    )
                } else {
                    return Err(bad("array elements must all have one type".into()));
                }
            }
        })
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Integer(i) => write!(f, "{i}"),
            Self::Double(x) => write!(f, "{x}"),
            Self::String(s) => write!(f, "{s}"),
            Self::BoolArray(v) => write!(f, "{v:?}"),
            Self::IntegerArray(v) => write!(f, "{v:?}"),
            Self::DoubleArray(v) => write!(f, "{v:?}"),
            Self::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// One `-r [node:]from:=to` rule.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{RemapRule, RosArgs};
/// let argv = ["--ros-args", "-r", "other:activation:=/a", "-r", "myolattice:activation:=/b"];
/// let ra = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
/// assert_eq!(ra.remaps[1], RemapRule { node: Some("myolattice".into()), from: "activation".into(), to: "/b".into() });
/// // only the rule for this node applies
/// let id = ra.node_identity("myolattice", "/").unwrap();
/// assert_eq!(ra.resolve_topic("activation", &id).unwrap(), "/b");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemapRule {
    /// Node name the rule is limited to, if any.
    pub node: Option<String>,
    /// Name to match (`__ns`, `__node`, or a topic/service name).
    pub from: String,
    /// Replacement.
    pub to: String,
}

/// Where a parameter override came from, in order of appearance.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{ParamSource, ParamValue, RosArgs};
/// use std::path::PathBuf;
/// let argv = ["--ros-args", "--params-file", "p.yaml", "-p", "dt:=0.001"];
/// let ra = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
/// assert_eq!(ra.params, [
///     ParamSource::File(PathBuf::from("p.yaml")),
///     ParamSource::Rule { node: None, name: "dt".into(), value: ParamValue::Double(0.001) },
/// ]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p [node:]name:=value`.
    Rule {
        /// Node the rule is limited to.
        node: Option<String>,
        /// Parameter name.
        name: String,
        /// Value.
        value: ParamValue,
    },
    /// `--params-file FILE`.
    File(PathBuf),
}

/// Parsed `--ros-args` sections.
///
/// # Examples
/// ```
/// use myolattice::ros::args::RosArgs;
/// let argv = ["model.yaml", "--ros-args", "--log-level", "debug", "--enclave", "/e", "--", "--steps", "10"];
/// let (rest, ra) = RosArgs::split(argv.iter().map(|s| s.to_string())).unwrap();
/// // the program's own arguments stay, in order, around the ROS section
/// assert_eq!(rest, ["model.yaml", "--steps", "10"]);
/// assert_eq!(ra.log_levels, ["debug"]);
/// assert!(ra.ignored.iter().any(|a| a.contains("--enclave")));
/// assert!(ra.remaps.is_empty() && ra.params.is_empty());
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// Remap rules, in order.
    pub remaps: Vec<RemapRule>,
    /// Parameter rules and files, in order.
    pub params: Vec<ParamSource>,
    /// `--log-level` values, in order (`LEVEL` or `logger:=LEVEL`).
    pub log_levels: Vec<String>,
    /// Recognised but ignored flags (with their values).
    pub ignored: Vec<String>,
    /// Arguments outside the `--ros-args` sections.
    pub non_ros: Vec<String>,
}

/// A node's final name and namespace after `__ns`/`__node` remaps.
///
/// # Examples
/// ```
/// use myolattice::ros::args::RosArgs;
/// let argv = ["--ros-args", "-r", "__node:=soleus", "-r", "__ns:=/legs/left/"];
/// let ra = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
/// let id = ra.node_identity("myolattice", "/").unwrap();
/// // the namespace is normalised: absolute, no trailing slash
/// assert_eq!((id.name.as_str(), id.namespace.as_str()), ("soleus", "/legs/left"));
/// assert_eq!(id.fully_qualified(), "/legs/left/soleus");
/// // no remaps: the defaults
/// let none = RosArgs::default().node_identity("myolattice", "/").unwrap();
/// assert_eq!(none.fully_qualified(), "/myolattice");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// Base name, e.g. `myolattice`.
    pub name: String,
    /// Absolute namespace, `/` or `/a/b`.
    pub namespace: String,
}

impl NodeIdentity {
    /// `/ns/name`.
    pub fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }
}

fn split_rule(
    rule: &str,
    kind: &'static str,
) -> Result<(Option<String>, String, String), RosArgsError> {
    let malformed = || RosArgsError::MalformedRule {
        kind,
        rule: rule.to_string(),
    };
    let (lhs, rhs) = rule.split_once(":=").ok_or_else(malformed)?;
    // An optional "node:" prefix: a ':' in the left-hand side that is not part of ":=".
    let (node, name) = match lhs.split_once(':') {
        Some((n, rest)) => (Some(n.to_string()), rest.to_string()),
        None => (None, lhs.to_string()),
    };
    if name.is_empty() || node.as_deref() == Some("") {
        return Err(malformed());
    }
    Ok((node, name, rhs.to_string()))
}

impl RosArgs {
    /// Parses a full argument list (program arguments, without argv\[0\]).
    ///
    /// Arguments outside `--ros-args … [--]` sections go to [`RosArgs::non_ros`].
    pub fn parse<I: IntoIterator<Item = String>>(args: I) -> Result<Self, RosArgsError> {
        let args: Vec<String> = args.into_iter().collect();
        let mut out = Self::default();
        let mut i = 0;
        let mut in_ros = false;
        while i < args.len() {
            let a = &args[i];
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    out.non_ros.push(a.clone());
                }
                i += 1;
                continue;
            }
            let value = |i: usize| -> Result<String, RosArgsError> {
                args.get(i + 1)
                    .cloned()
                    .ok_or_else(|| RosArgsError::MissingValue {
                        flag: args[i].clone(),
                        index: i,
                    })
            };
            match a.as_str() {
                "--" => {
                    in_ros = false;
                    i += 1;
                }
                "--ros-args" => i += 1,
                "-r" | "--remap" => {
                    let (node, from, to) = split_rule(&value(i)?, "remap")?;
                    out.remaps.push(RemapRule { node, from, to });
                    i += 2;
                }
                "-p" | "--param" => {
                    let (node, name, text) = split_rule(&value(i)?, "param")?;
                    let value = ParamValue::parse_yaml(&name, &text)?;
                    out.params.push(ParamSource::Rule { node, name, value });
                    i += 2;
                }
                "--params-file" => {
                    out.params.push(ParamSource::File(PathBuf::from(value(i)?)));
                    i += 2;
                }
                "--log-level" => {
                    out.log_levels.push(value(i)?);
                    i += 2;
                }
                "-e" | "--enclave" | "--log-file-name" => {
                    out.ignored.push(format!("{a} {}", value(i)?));
                    i += 2;
                }
                "--disable-rosout-logs"
                | "--enable-rosout-logs"
                | "--disable-stdout-logs"
                | "--enable-stdout-logs"
                | "--disable-external-lib-logs"
                | "--enable-external-lib-logs" => {
                    out.ignored.push(a.clone());
                    i += 1;
                }
                other => {
                    return Err(RosArgsError::UnknownArgument {
                        arg: other.to_string(),
                        index: i,
                    })
                }
            }
        }
        Ok(out)
    }

    /// Splits `argv` (without argv\[0\]) into the non-ROS arguments and the parsed ROS ones.
    pub fn split(
        args: impl IntoIterator<Item = String>,
    ) -> Result<(Vec<String>, Self), RosArgsError> {
        let mut r = Self::parse(args)?;
        let non = std::mem::take(&mut r.non_ros);
        Ok((non, r))
    }

    fn rule_applies(rule_node: &Option<String>, node_name: &str) -> bool {
        rule_node.as_deref().is_none_or(|n| n == node_name)
    }

    /// The node's name and namespace after `__node`/`__ns` remaps (the last matching rule wins).
    pub fn node_identity(
        &self,
        default_name: &str,
        default_namespace: &str,
    ) -> Result<NodeIdentity, RosArgsError> {
        let mut name = default_name.to_string();
        for r in &self.remaps {
            if (r.from == "__node" || r.from == "__name")
                && Self::rule_applies(&r.node, default_name)
            {
                name = r.to.clone();
            }
        }
        validate_token(&name).map_err(|reason| RosArgsError::InvalidName {
            name: name.clone(),
            reason: reason.to_string(),
        })?;
        let mut namespace = default_namespace.to_string();
        for r in &self.remaps {
            if r.from == "__ns" && Self::rule_applies(&r.node, default_name) {
                namespace = r.to.clone();
            }
        }
        if !namespace.starts_with('/') {
            namespace.insert(0, '/');
        }
        while namespace.len() > 1 && namespace.ends_with('/') {
            namespace.pop();
        }
        if namespace != "/" {
            validate_absolute(&namespace)?;
        }
        Ok(NodeIdentity { name, namespace })
    }

    /// Resolves a topic or service name: expansion against the node's namespace
    /// (`~` = the node's fully qualified name), then the first matching remap rule.
    pub fn resolve_topic(&self, name: &str, node: &NodeIdentity) -> Result<String, RosArgsError> {
        let expanded = expand_name(name, node)?;
        for r in &self.remaps {
            if r.from.starts_with("__") || !Self::rule_applies(&r.node, &node.name) {
                continue;
            }
            // A malformed rule never matches (it was given by the user: report it).
            let from = expand_name(&r.from, node)?;
            if from == expanded {
                return expand_name(&r.to, node);
            }
        }
        Ok(expanded)
    }

    /// Every parameter override for this node, files and rules in order (later wins).
    pub fn parameters_for(
        &self,
        node: &NodeIdentity,
    ) -> Result<BTreeMap<String, ParamValue>, RosArgsError> {
        let mut out = BTreeMap::new();
        for p in &self.params {
            match p {
                ParamSource::Rule {
                    node: rule_node,
                    name,
                    value,
                } => {
                    if Self::rule_applies(rule_node, &node.name) {
                        out.insert(name.clone(), value.clone());
                    }
                }
                ParamSource::File(path) => {
                    for (k, v) in read_params_file(path, &node.fully_qualified())? {
                        out.insert(k, v);
                    }
                }
            }
        }
        Ok(out)
    }
}

/// Why a token of a ROS name is invalid.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
enum TokenError {
    #[error("empty token")]
    Empty,
    #[error("token '{0}' may only hold letters, digits and '_'")]
    BadChar(String),
    #[error("token '{0}' starts with a digit")]
    LeadingDigit(String),
    #[error("token '{0}' holds repeated '_'")]
    RepeatedUnderscore(String),
}

fn validate_token(t: &str) -> Result<(), TokenError> {
    if t.is_empty() {
        return Err(TokenError::Empty);
    }
    if !t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(TokenError::BadChar(t.to_string()));
    }
    if t.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(TokenError::LeadingDigit(t.to_string()));
    }
    if t.contains("__") {
        return Err(TokenError::RepeatedUnderscore(t.to_string()));
    }
    Ok(())
}

fn validate_absolute(name: &str) -> Result<(), RosArgsError> {
    let err = |reason: String| RosArgsError::InvalidName {
        name: name.to_string(),
        reason,
    };
    let rest = name
        .strip_prefix('/')
        .ok_or_else(|| err("not absolute".into()))?;
    if rest.is_empty() {
        return Err(err("empty name".into()));
    }
    for tok in rest.split('/') {
        validate_token(tok).map_err(|e| err(e.to_string()))?;
    }
    Ok(())
}

/// Expands a (relative, private `~` or absolute) name to a fully qualified one and validates it.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{expand_name, NodeIdentity, RosArgsError};
/// let node = NodeIdentity { name: "soleus".into(), namespace: "/leg".into() };
/// assert_eq!(expand_name("muscle_state", &node).unwrap(), "/leg/muscle_state");
/// assert_eq!(expand_name("~/lattice", &node).unwrap(), "/leg/soleus/lattice");
/// assert_eq!(expand_name("/abs", &node).unwrap(), "/abs");
/// assert!(matches!(expand_name("a//b", &node), Err(RosArgsError::InvalidName { .. })));
/// ```
pub fn expand_name(name: &str, node: &NodeIdentity) -> Result<String, RosArgsError> {
    let full = if let Some(rest) = name.strip_prefix('~') {
        let rest = rest.trim_start_matches('/');
        if rest.is_empty() {
            node.fully_qualified()
        } else {
            format!("{}/{}", node.fully_qualified(), rest)
        }
    } else if name.starts_with('/') {
        name.to_string()
    } else if node.namespace == "/" {
        format!("/{name}")
    } else {
        format!("{}/{}", node.namespace, name)
    };
    validate_absolute(&full)?;
    Ok(full)
}

/// Whether a params-file node key (`/**`, `/ns/*`, `node`) matches a fully qualified node name.
///
/// # Examples
/// ```
/// use myolattice::ros::args::node_key_matches;
/// assert!(node_key_matches("/**", "/legs/left/soleus"));
/// assert!(node_key_matches("/legs/*/soleus", "/legs/left/soleus"));
/// assert!(node_key_matches("/legs/**", "/legs/left/soleus"));
/// // `*` is one token, not several
/// assert!(!node_key_matches("/legs/*", "/legs/left/soleus"));
/// assert!(!node_key_matches("/arms/**", "/legs/left/soleus"));
/// ```
pub fn node_key_matches(key: &str, fqn: &str) -> bool {
    let key = if key.starts_with('/') {
        key.to_string()
    } else {
        format!("/{key}")
    };
    let pat: Vec<&str> = key
        .trim_start_matches('/')
        .split('/')
        .filter(|s| !s.is_empty())
        .collect();
    let toks: Vec<&str> = fqn
        .trim_start_matches('/')
        .split('/')
        .filter(|s| !s.is_empty())
        .collect();
    // next[j]: whether the pattern's tail after the current token matches toks[j..]; built
    // from the last pattern token back, O(|pat|·|toks|) (plain backtracking is exponential
    // in the number of `**`).
    let n = toks.len();
    let mut next = vec![false; n + 1];
    next[n] = true;
    for p in pat.iter().rev() {
        let mut cur = vec![false; n + 1];
        for j in (0..=n).rev() {
            cur[j] = match *p {
                "**" => next[j] || (j < n && cur[j + 1]),
                "*" => j < n && next[j + 1],
                lit => j < n && lit == toks[j] && next[j + 1],
            };
        }
        next = cur;
    }
    next[0]
}

/// Parses params-file text for the node `fqn` (`/ns/name`); `origin` names the file in errors.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{parse_params_yaml, ParamValue, RosArgsError};
/// use std::path::Path;
/// let text = "/**:\n  ros__parameters:\n    dt: 0.001\n    shm:\n      enabled: true\nother:\n  ros__parameters:\n    dt: 0.5\n";
/// let mut p = parse_params_yaml(text, "/myolattice", Path::new("p.yaml")).unwrap();
/// p.sort_by(|a, b| a.0.cmp(&b.0));
/// // nested keys flattened with '.', the other node's section skipped
/// assert_eq!(p, [("dt".to_string(), ParamValue::Double(0.001)), ("shm.enabled".to_string(), ParamValue::Bool(true))]);
/// // an error names the file
/// let e = parse_params_yaml("[1, 2", "/myolattice", Path::new("p.yaml")).unwrap_err();
/// assert!(matches!(e, RosArgsError::ParamsFile { ref path, .. } if path == Path::new("p.yaml")));
/// ```
pub fn parse_params_yaml(
    text: &str,
    fqn: &str,
    origin: &Path,
) -> Result<Vec<(String, ParamValue)>, RosArgsError> {
    let file_err = |reason: String| RosArgsError::ParamsFile {
        path: origin.to_path_buf(),
        reason,
    };
    let root: serde_json::Value = if text.trim().is_empty() {
        serde_json::Value::Object(Default::default())
    } else {
        serde_saphyr::from_str(text).map_err(|e| file_err(format!("invalid YAML: {e}")))?
    };
    let root = root
        .as_object()
        .ok_or_else(|| file_err("top level must be a map of node names".into()))?;
    let mut out = Vec::new();
    // Walk node-name keys (possibly nested namespaces) until `ros__parameters`.
    fn walk(
        map: &serde_json::Map<String, serde_json::Value>,
        prefix: &str,
        fqn: &str,
        out: &mut Vec<(String, ParamValue)>,
        origin: &Path,
    ) -> Result<(), RosArgsError> {
        for (k, v) in map {
            if k == "ros__parameters" {
                if prefix.is_empty() {
                    return Err(RosArgsError::ParamsFile {
                        path: origin.to_path_buf(),
                        reason: "ros__parameters must be under a node name".into(),
                    });
                }
                if node_key_matches(prefix, fqn) {
                    let params = v.as_object().ok_or_else(|| RosArgsError::ParamsFile {
                        path: origin.to_path_buf(),
                        reason: format!("{prefix}: ros__parameters must be a map"),
                    })?;
                    flatten(params, "", out, origin, prefix)?;
                }
                continue;
            }
            let key = k.trim_end_matches('/');
            let path = if prefix.is_empty() {
                key.to_string()
            } else {
                format!(
                    "{}/{}",
                    prefix.trim_end_matches('/'),
                    key.trim_start_matches('/')
                )
            };
            match v.as_object() {
                Some(sub) => walk(sub, &path, fqn, out, origin)?,
                None => {
                    return Err(RosArgsError::ParamsFile {
                        path: origin.to_path_buf(),
                        reason: format!("'{path}' is not a map (missing ros__parameters?)"),
                    })
                }
            }
        }
        Ok(())
    }
    fn flatten(
        map: &serde_json::Map<String, serde_json::Value>,
        prefix: &str,
        out: &mut Vec<(String, ParamValue)>,
        origin: &Path,
        node_key: &str,
    ) -> Result<(), RosArgsError> {
        for (k, v) in map {
            let name = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                serde_json::Value::Object(sub) => flatten(sub, &name, out, origin, node_key)?,
                other => {
                    let value = ParamValue::from_json(&name, other).map_err(|e| {
                        RosArgsError::ParamsFile {
                            path: origin.to_path_buf(),
                            reason: format!("{node_key}: {e}"),
                        }
                    })?;
                    out.push((name, value));
                }
            }
        }
        Ok(())
    }
    walk(root, "", fqn, &mut out, origin)?;
    Ok(out)
}

/// Reads a params file and returns the parameters that apply to node `fqn`.
///
/// # Examples
/// ```
/// use myolattice::ros::args::{read_params_file, ParamValue, RosArgs};
/// let dir = tempfile::tempdir().unwrap();
/// let file = dir.path().join("params.yaml");
/// std::fs::write(&file, "myolattice:\n  ros__parameters:\n    state_rate: 250.0\n").unwrap();
/// assert_eq!(read_params_file(&file, "/myolattice").unwrap(), [("state_rate".to_string(), ParamValue::Double(250.0))]);
/// // the same file through --ros-args, with a later -p winning
/// let argv = ["--ros-args", "--params-file", file.to_str().unwrap(), "-p", "state_rate:=100.0"];
/// let ra = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
/// let id = ra.node_identity("myolattice", "/").unwrap();
/// assert_eq!(ra.parameters_for(&id).unwrap()["state_rate"], ParamValue::Double(100.0));
/// ```
pub fn read_params_file(path: &Path, fqn: &str) -> Result<Vec<(String, ParamValue)>, RosArgsError> {
    let text = super::files::read_text(path).map_err(|e| RosArgsError::ParamsFile {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_params_yaml(&text, fqn, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(v: &[&str]) -> RosArgs {
        RosArgs::parse(v.iter().map(|s| s.to_string())).unwrap()
    }
    fn id(name: &str, ns: &str) -> NodeIdentity {
        NodeIdentity {
            name: name.into(),
            namespace: ns.into(),
        }
    }

    #[test]
    fn sections_and_non_ros_args() {
        let r = parse(&[
            "--demo",
            "--ros-args",
            "-r",
            "a:=b",
            "--",
            "--model",
            "x.yaml",
            "--ros-args",
            "-p",
            "x:=1",
        ]);
        assert_eq!(r.non_ros, vec!["--demo", "--model", "x.yaml"]);
        assert_eq!(r.remaps.len(), 1);
        assert_eq!(r.params.len(), 1);
    }

    #[test]
    fn remaps_ns_node_and_topics() {
        let r = parse(&[
            "--ros-args",
            "-r",
            "__ns:=/leg/left",
            "-r",
            "__node:=soleus",
            "-r",
            "activation:=/emg/act",
            "--remap",
            "other:fibre_states:=nope",
            "-r",
            "soleus:muscle_state:=state",
        ]);
        let me = r.node_identity("myolattice", "/").unwrap();
        assert_eq!(me, id("soleus", "/leg/left"));
        assert_eq!(me.fully_qualified(), "/leg/left/soleus");
        assert_eq!(r.resolve_topic("activation", &me).unwrap(), "/emg/act");
        assert_eq!(
            r.resolve_topic("fibre_states", &me).unwrap(),
            "/leg/left/fibre_states"
        );
        // Node-prefixed rules use the node name before __node remapping, as rcl does for __ns,
        // and the current node name for topic rules.
        assert_eq!(
            r.resolve_topic("muscle_state", &me).unwrap(),
            "/leg/left/state"
        );
        assert_eq!(
            r.resolve_topic("/diagnostics", &me).unwrap(),
            "/diagnostics"
        );
        assert_eq!(
            r.resolve_topic("~/reset", &me).unwrap(),
            "/leg/left/soleus/reset"
        );
        // Absolute remap source matches the expanded name.
        let r2 = parse(&["--ros-args", "-r", "/leg/left/muscle_state:=/x"]);
        assert_eq!(r2.resolve_topic("muscle_state", &me).unwrap(), "/x");
    }

    #[test]
    fn namespace_normalisation_and_errors() {
        let r = parse(&["--ros-args", "-r", "__ns:=leg/"]);
        assert_eq!(r.node_identity("n", "/").unwrap().namespace, "/leg");
        let r = parse(&["--ros-args", "-r", "__ns:=/bad ns"]);
        assert!(matches!(
            r.node_identity("n", "/"),
            Err(RosArgsError::InvalidName { .. })
        ));
        let r = parse(&["--ros-args", "-r", "__node:=9lives"]);
        assert!(r.node_identity("n", "/").is_err());
        assert!(expand_name("a//b", &id("n", "/")).is_err());
        assert!(expand_name("a__b", &id("n", "/")).is_err());
    }

    #[test]
    fn bad_arguments() {
        let e = RosArgs::parse(["--ros-args".to_string(), "-r".to_string()]).unwrap_err();
        assert_eq!(
            e,
            RosArgsError::MissingValue {
                flag: "-r".into(),
                index: 1
            }
        );
        let e = RosArgs::parse(["--ros-args", "--bogus"].map(String::from)).unwrap_err();
        assert!(matches!(e, RosArgsError::UnknownArgument { index: 1, .. }));
        let e = RosArgs::parse(["--ros-args", "-p", "novalue"].map(String::from)).unwrap_err();
        assert!(matches!(
            e,
            RosArgsError::MalformedRule { kind: "param", .. }
        ));
        let e = RosArgs::parse(["--ros-args", "-p", "x:=[1, a]"].map(String::from)).unwrap_err();
        assert!(matches!(e, RosArgsError::BadParameter { .. }));
    }

    #[test]
    fn param_values_are_yaml() {
        let r = parse(&[
            "--ros-args",
            "-p",
            "a:=true",
            "-p",
            "b:=3",
            "-p",
            "c:=0.5",
            "-p",
            "d:=hello",
            "-p",
            "e:=[1, 2]",
            "-p",
            "f:=[1.5, 2]",
            "-p",
            "g:=['x', yz]",
            "-p",
            "h:=[true, false]",
            "-p",
            "i:='3'",
            "-p",
            "j:=",
            "-p",
            "k:=1e3",
            "-p",
            "other:z:=1",
        ]);
        let p = r.parameters_for(&id("myolattice", "/")).unwrap();
        assert_eq!(p["a"], ParamValue::Bool(true));
        assert_eq!(p["b"], ParamValue::Integer(3));
        assert_eq!(p["c"], ParamValue::Double(0.5));
        assert_eq!(p["d"], ParamValue::String("hello".into()));
        assert_eq!(p["e"], ParamValue::IntegerArray(vec![1, 2]));
        assert_eq!(p["f"], ParamValue::DoubleArray(vec![1.5, 2.0]));
        assert_eq!(
            p["g"],
            ParamValue::StringArray(vec!["x".into(), "yz".into()])
        );
        assert_eq!(p["h"], ParamValue::BoolArray(vec![true, false]));
        assert_eq!(p["i"], ParamValue::String("3".into()));
        assert_eq!(p["j"], ParamValue::String(String::new()));
        assert_eq!(p["k"].as_f64(), Some(1000.0));
        assert!(!p.contains_key("z"));
    }

    #[test]
    fn params_file_wildcards_nesting_and_order() {
        let text = "\
/**:
  ros__parameters:
    frame_id: world
    rates:
      state: 100.0
myolattice:
  ros__parameters:
    marker_rate: 5.0
/leg:
  myolattice:
    ros__parameters:
      input_timeout: 0.25
/leg/*:
  ros__parameters:
    star: 1
/other/myolattice:
  ros__parameters:
    marker_rate: 99.0
";
        let origin = Path::new("test.yaml");
        let at_root = parse_params_yaml(text, "/myolattice", origin).unwrap();
        let m: BTreeMap<_, _> = at_root.into_iter().collect();
        assert_eq!(m["frame_id"], ParamValue::String("world".into()));
        assert_eq!(m["rates.state"], ParamValue::Double(100.0));
        assert_eq!(m["marker_rate"], ParamValue::Double(5.0));
        assert!(!m.contains_key("input_timeout"));
        let in_leg: BTreeMap<_, _> = parse_params_yaml(text, "/leg/myolattice", origin)
            .unwrap()
            .into_iter()
            .collect();
        assert!(!in_leg.contains_key("marker_rate"));
        assert_eq!(in_leg["input_timeout"], ParamValue::Double(0.25));
        assert_eq!(in_leg["star"], ParamValue::Integer(1));
        assert!(node_key_matches("/**", "/a/b/c"));
        assert!(node_key_matches("/**/c", "/a/b/c"));
        assert!(!node_key_matches("/*", "/a/b"));
        assert!(node_key_matches("/a/*", "/a/b"));
        // Errors name the file.
        let e = parse_params_yaml("node:\n  ros__parameters: 3\n", "/node", origin).unwrap_err();
        assert!(e.to_string().contains("test.yaml"), "{e}");
        let e = parse_params_yaml("[1, 2]", "/node", origin).unwrap_err();
        assert!(matches!(e, RosArgsError::ParamsFile { .. }));
        let e =
            parse_params_yaml("node: {ros__parameters: {a: null}}", "/node", origin).unwrap_err();
        assert!(e.to_string().contains("'a'"), "{e}");
    }

    #[test]
    fn node_key_wildcards_are_linear() {
        // Found while writing the fuzz checks (fuzz/regressions/ros_args/many_double_stars):
        // 16 `**` against a 24-token namespace backtracked ~1e10 times (a hang).
        let fqn = format!("/{}", vec!["a"; 24].join("/"));
        let key = format!("/{}/x", vec!["**"; 16].join("/"));
        assert!(!node_key_matches(&key, &fqn));
        let key = format!("/{}/a", vec!["**"; 16].join("/"));
        assert!(node_key_matches(&key, &fqn));
        assert!(node_key_matches("/**/**", "/a"));
        assert!(node_key_matches("/**", "/"));
        assert!(!node_key_matches("/*", "/"));
        assert!(node_key_matches("a/*/**/c", "/a/b/c"));
        assert!(!node_key_matches("a/*/**/c", "/a/c"));
        assert!(node_key_matches("/a/b", "a/b/"));
        assert!(!node_key_matches("/a/b", "/a/b/c"));
    }

    #[test]
    fn later_overrides_win() {
        let dir = std::env::temp_dir().join(format!("myolattice-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("p.yaml");
        std::fs::write(&f, "/**:\n  ros__parameters:\n    a: 1\n    b: 2\n").unwrap();
        let r = parse(&[
            "--ros-args",
            "-p",
            "a:=0",
            "--params-file",
            f.to_str().unwrap(),
            "-p",
            "b:=5",
        ]);
        let p = r.parameters_for(&id("n", "/")).unwrap();
        assert_eq!(p["a"], ParamValue::Integer(1));
        assert_eq!(p["b"], ParamValue::Integer(5));
        let r = parse(&["--ros-args", "--params-file", "/nonexistent/p.yaml"]);
        assert!(matches!(
            r.parameters_for(&id("n", "/")),
            Err(RosArgsError::ParamsFile { .. })
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
