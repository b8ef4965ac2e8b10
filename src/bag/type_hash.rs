//! RIHS01 type hashes (REP 2011), as ROS 2 Jazzy stores them in bags
//! (`type_description_hash`, MCAP channel metadata `topic_type_hash`).
//!
//! The hash is the SHA-256 of a JSON type description: the type's fields
//! (name, type id, capacities, nested type name) and those of every type it
//! references, sorted by name. Field defaults and constants do not enter it.

use sha2::{Digest, Sha256};

use crate::interfaces::MsgDef;

/// Error from parsing a `.msg` definition for hashing.
///
/// # Examples
/// ```
/// use myolattice::bag::type_hash::{rihs01, TypeHashError};
/// use myolattice::interfaces::MsgDef;
/// // line 2 has a type but no field name
/// let def = MsgDef { type_name: "demo/msg/Bad", definition: "float64 x\nint32\n", dependencies: &[] };
/// let e: TypeHashError = rihs01(&def).unwrap_err();
/// assert_eq!((e.type_name.as_str(), e.line), ("demo/msg/Bad", 2));
/// assert!(e.to_string().starts_with("demo/msg/Bad: line 2: "));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{type_name}: line {line}: {message}")]
pub struct TypeHashError {
    /// The type whose definition failed.
    pub type_name: String,
    /// 1-based line of the definition.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

struct FieldDesc {
    name: String,
    type_id: u32,
    capacity: u64,
    string_capacity: u64,
    nested: String,
}

fn base_id(t: &str) -> Option<u32> {
    Some(match t {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "float128" => 12,
        "char" => 13,
        "wchar" => 14,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// Full `pkg/msg/Type` of a field type name used inside package `pkg`.
fn resolve_nested(name: &str, pkg: &str) -> String {
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [p, "msg", t] => format!("{p}/msg/{t}"),
        [p, t] => format!("{p}/msg/{t}"),
        ["Header"] => "std_msgs/msg/Header".to_string(),
        [t] => format!("{pkg}/msg/{t}"),
        _ => name.to_string(),
    }
}

fn parse_fields(def: &MsgDef) -> Result<Vec<FieldDesc>, TypeHashError> {
    let pkg = def.package();
    let mut out = Vec::new();
    for (i, raw) in def.definition.lines().enumerate() {
        let err = |message: String| TypeHashError {
            type_name: def.type_name.to_string(),
            line: i + 1,
            message,
        };
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            return Err(err(format!("expected `type name`, got {line:?}")));
        };
        // Constants (`TYPE NAME=value` or `TYPE NAME = value`) are not fields.
        if name.contains('=') || parts.next().is_some_and(|p| p.starts_with('=')) {
            continue;
        }
        // Array suffix.
        let (elem, inc, capacity) = if let Some(open) = ty.find('[') {
            let inner = ty[open + 1..]
                .strip_suffix(']')
                .ok_or_else(|| err(format!("bad array type {ty}")))?;
            let elem = &ty[..open];
            if inner.is_empty() {
                (elem, 144, 0)
            } else if let Some(n) = inner.strip_prefix("<=") {
                (
                    elem,
                    96,
                    n.parse().map_err(|_| err(format!("bad bound in {ty}")))?,
                )
            } else {
                (
                    elem,
                    48,
                    inner
                        .parse()
                        .map_err(|_| err(format!("bad size in {ty}")))?,
                )
            }
        } else {
            (ty, 0, 0)
        };
        let (type_id, string_capacity, nested) = if let Some(n) = elem.strip_prefix("string<=") {
            (
                21,
                n.parse()
                    .map_err(|_| err(format!("bad string bound in {ty}")))?,
                String::new(),
            )
        } else if let Some(n) = elem.strip_prefix("wstring<=") {
            (
                22,
                n.parse()
                    .map_err(|_| err(format!("bad wstring bound in {ty}")))?,
                String::new(),
            )
        } else if let Some(id) = base_id(elem) {
            (id, 0, String::new())
        } else {
            (1, 0, resolve_nested(elem, pkg))
        };
        out.push(FieldDesc {
            name: name.to_string(),
            type_id: type_id + inc,
            capacity,
            string_capacity,
            nested,
        });
    }
    if out.is_empty() {
        out.push(FieldDesc {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested: String::new(),
        });
    }
    Ok(out)
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

fn struct_json(type_name: &str, fields: &[FieldDesc]) -> String {
    let f: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_str(&f.name),
                f.type_id,
                f.capacity,
                f.string_capacity,
                json_str(&f.nested)
            )
        })
        .collect();
    format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_str(type_name),
        f.join(", ")
    )
}

/// The RIHS01 hash of a message type, `RIHS01_<64 hex digits>`.
///
/// # Examples
/// ```
/// use myolattice::bag::type_hash::rihs01;
/// use myolattice::interfaces::{RosMessage, builtin_interfaces::Time};
/// // The hash Jazzy's builtin_interfaces/msg/Time has.
/// assert_eq!(
///     rihs01(Time::DEF).unwrap(),
///     "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
/// );
/// ```
pub fn rihs01(def: &MsgDef) -> Result<String, TypeHashError> {
    let mut referenced: Vec<(String, String)> = Vec::new();
    let main_fields = parse_fields(def)?;
    // Every dependency's description (all_dependencies is recursive).
    for dep in def.all_dependencies() {
        if !referenced.iter().any(|(n, _)| n == dep.type_name) {
            referenced.push((
                dep.type_name.to_string(),
                struct_json(dep.type_name, &parse_fields(dep)?),
            ));
        }
    }
    // Nested names must all be known dependencies.
    let mut check = vec![(def, main_fields)];
    for dep in def.all_dependencies() {
        check.push((dep, parse_fields(dep)?));
    }
    for (d, fields) in &check {
        for f in fields.iter().filter(|f| !f.nested.is_empty()) {
            if !referenced.iter().any(|(n, _)| *n == f.nested) {
                return Err(TypeHashError {
                    type_name: d.type_name.to_string(),
                    line: 0,
                    message: format!(
                        "field {} uses {} which is not a declared dependency",
                        f.name, f.nested
                    ),
                });
            }
        }
    }
    referenced.sort_by(|a, b| a.0.cmp(&b.0));
    let main = struct_json(def.type_name, &check[0].1);
    let refs: Vec<&str> = referenced.iter().map(|(_, j)| j.as_str()).collect();
    let json = format!(
        "{{\"type_description\": {main}, \"referenced_type_descriptions\": [{}]}}",
        refs.join(", ")
    );
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}
