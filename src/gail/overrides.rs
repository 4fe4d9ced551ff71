//! Checking a preset's TOML table against the schema and applying `--set key=value`
//! overrides, before anything is deserialised (see [`super::config`]): each error names the
//! dotted key.

use toml::Value;

use super::config::{ConfigError, GailConfig};

/// String keys whose values come from a fixed list (serde enums).
const ENUMS: &[(&str, &[&str])] = &[
    ("expert_algo", &["auto", "ppo", "dqn", "a3c-ppo", "grape"]),
    ("policy.kind", &["qc", "cqc", "mlp"]),
    ("disc.reward", &["neg_log_d", "logit", "log1m_d"]),
];

/// The schema: the default configuration as a TOML table.
pub(super) fn schema() -> toml::Table {
    match Value::try_from(GailConfig::default()).expect("default serialises") {
        Value::Table(t) => t,
        _ => unreachable!("a struct serialises to a table"),
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

pub(super) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Check every key of `table` exists in `schema` with a compatible type.
pub(super) fn check_table(
    table: &toml::Table,
    schema: &toml::Table,
    prefix: &str,
) -> Result<(), ConfigError> {
    for (key, value) in table {
        let path = join(prefix, key);
        let Some(expected) = schema.get(key) else {
            return Err(ConfigError::UnknownKey {
                key: path,
                known: schema.keys().cloned().collect::<Vec<_>>().join(", "),
            });
        };
        check_value(value, expected, &path)?;
    }
    Ok(())
}

fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("the string {s:?}"),
        Value::Integer(i) => format!("the integer {i}"),
        Value::Float(f) => format!("the float {f}"),
        Value::Boolean(b) => format!("the boolean {b}"),
        Value::Datetime(d) => format!("the datetime {d}"),
        Value::Array(_) => "an array".into(),
        Value::Table(_) => "a table".into(),
    }
}

fn kind_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean (true/false)",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

fn check_value(value: &Value, expected: &Value, path: &str) -> Result<(), ConfigError> {
    let mismatch = || ConfigError::Type {
        key: path.into(),
        expected: kind_name(expected).into(),
        got: describe(value),
    };
    match (expected, value) {
        (Value::Table(s), Value::Table(t)) => check_table(t, s, path),
        (Value::Array(s), Value::Array(a)) => {
            // Arrays in the schema are homogeneous lists of integers (layer sizes).
            if let Some(proto) = s.first() {
                for (i, item) in a.iter().enumerate() {
                    check_value(item, proto, &format!("{path}[{i}]"))?;
                }
            }
            Ok(())
        }
        (Value::Integer(_), Value::Integer(i)) => {
            if *i < 0 {
                Err(ConfigError::Type {
                    key: path.into(),
                    expected: "a non-negative integer".into(),
                    got: describe(value),
                })
            } else {
                Ok(())
            }
        }
        (Value::Float(_), Value::Float(_) | Value::Integer(_)) => Ok(()),
        (Value::String(_), Value::String(s)) => match ENUMS.iter().find(|(k, _)| *k == path) {
            Some((_, allowed)) if !allowed.contains(&s.as_str()) => Err(ConfigError::Type {
                key: path.into(),
                expected: format!("one of {}", allowed.join(", ")),
                got: describe(value),
            }),
            _ => Ok(()),
        },
        (Value::Boolean(_), Value::Boolean(_)) => Ok(()),
        _ => Err(mismatch()),
    }
}

/// Parse the right-hand side of `--set`: a TOML value, or a bare string.
fn parse_rhs(rhs: &str) -> Value {
    match format!("v = {rhs}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("key v"),
        Err(_) => Value::String(rhs.to_string()),
    }
}

/// Apply one `key=value` override (dotted keys address sections: `ppo.epochs=10`).
pub(super) fn apply_set(
    table: &mut toml::Table,
    schema: &toml::Table,
    set: &str,
) -> Result<(), ConfigError> {
    let (key, rhs) = set
        .split_once('=')
        .ok_or_else(|| ConfigError::SetSyntax(set.into()))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(ConfigError::SetSyntax(set.into()));
    }
    let parts: Vec<&str> = key.split('.').collect();
    let mut schema_node = schema;
    let mut node = table;
    for (i, part) in parts.iter().enumerate() {
        let path = parts[..=i].join(".");
        let Some(expected) = schema_node.get(*part) else {
            return Err(ConfigError::UnknownKey {
                key: path,
                known: schema_node.keys().cloned().collect::<Vec<_>>().join(", "),
            });
        };
        if i + 1 == parts.len() {
            let mut value = parse_rhs(rhs.trim());
            // A float key given an integer literal (`lr=1`) stays a float.
            if let (Value::Float(_), Value::Integer(n)) = (expected, &value) {
                value = Value::Float(*n as f64);
            }
            // A string key given something that parsed as another type (`env=1`) is a string.
            if matches!(expected, Value::String(_)) && !matches!(value, Value::String(_)) {
                value = Value::String(rhs.trim().to_string());
            }
            check_value(&value, expected, &path)?;
            node.insert(part.to_string(), value);
            return Ok(());
        }
        let Value::Table(sub_schema) = expected else {
            return Err(ConfigError::Type {
                key: path,
                expected: kind_name(expected).into(),
                got: "a section".into(),
            });
        };
        schema_node = sub_schema;
        let entry = node
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(toml::Table::new()));
        let Value::Table(sub) = entry else {
            unreachable!("checked against the schema")
        };
        node = sub;
    }
    Ok(())
}
