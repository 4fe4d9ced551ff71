//! Configuration files and `--set key=value` overrides for any serde config, one parser for
//! every command (`qgail train` presets, `qgail expert` hyperparameters).
//!
//! The base configuration (a preset's defaults) is serialised to a TOML table: that table is
//! the schema. A file's table is checked key by key against it, then each override is checked
//! and applied, and only then is the result deserialised (with the failing key's path, for
//! enum values and the like). A misspelt key or a value of the wrong type therefore gives one
//! error line naming the dotted key, e.g. ``config key `ppo.clip_coef`: expected a float, got
//! the string "abc"``.

use serde::de::DeserializeOwned;
use serde::Serialize;
use thiserror::Error;
use toml::Value;

/// Errors from reading or overriding a configuration. Each names the key or file to fix.
#[derive(Debug, Error, PartialEq)]
pub enum ConfigError {
    #[error("cannot read config {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("config {path} is not valid TOML: {reason}")]
    Syntax { path: String, reason: String },
    #[error("unknown config key `{key}` (known keys here: {known})")]
    UnknownKey { key: String, known: String },
    #[error("config key `{key}`: expected {expected}, got {got}")]
    Type {
        key: String,
        expected: String,
        got: String,
    },
    #[error("config key `{key}`: {reason}")]
    Invalid { key: String, reason: String },
    #[error("bad --set `{0}`: expected key=value, e.g. --set ppo.clip_coef=0.1")]
    SetSyntax(String),
}

/// Collapse a multi-line message (TOML errors quote the source) to one line.
pub fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Parse TOML text; `origin` names it in errors.
pub fn parse_table(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    text.parse()
        .map_err(|e: toml::de::Error| ConfigError::Syntax {
            path: origin.into(),
            reason: one_line(&e.to_string()),
        })
}

/// `base` with the keys of `table` (a file's contents; may be partial) and then `sets`
/// applied, each checked against `base`'s own keys and types.
pub fn apply<T: Serialize + DeserializeOwned>(
    base: &T,
    table: toml::Table,
    sets: &[String],
) -> Result<T, ConfigError> {
    let Value::Table(schema) = Value::try_from(base).map_err(|e| ConfigError::Invalid {
        key: "?".into(),
        reason: e.to_string(),
    })?
    else {
        unreachable!("a config struct serialises to a table")
    };
    check_table(&table, &schema, "")?;
    let mut merged = schema.clone();
    merge(&mut merged, table);
    for set in sets {
        apply_set(&mut merged, &schema, set)?;
    }
    serde_path_to_error::deserialize(Value::Table(merged)).map_err(|e| {
        let key = e.path().to_string();
        let reason = one_line(&e.inner().to_string());
        match enum_mismatch(&reason) {
            Some((got, allowed)) => ConfigError::Type {
                key,
                expected: format!("one of {allowed}"),
                got: format!("the string {got:?}"),
            },
            None => ConfigError::Invalid { key, reason },
        }
    })
}

/// serde's "unknown variant `x`, expected one of `a`, `b`" as `(x, "a, b")`.
fn enum_mismatch(msg: &str) -> Option<(String, String)> {
    let rest = msg.strip_prefix("unknown variant `")?;
    let (got, rest) = rest.split_once('`')?;
    let list = rest.split_once("expected ")?.1;
    let list = list.split(" in ").next().unwrap_or(list);
    let list = list
        .trim_start_matches("one of ")
        .replace('`', "")
        .replace(" or ", ", ");
    Some((got.to_string(), list.trim().to_string()))
}

/// Recursively overwrite `into` with `from` (tables merge, everything else replaces).
fn merge(into: &mut toml::Table, from: toml::Table) {
    for (k, v) in from {
        match (into.get_mut(&k), v) {
            (Some(Value::Table(a)), Value::Table(b)) => merge(a, b),
            (_, v) => {
                into.insert(k, v);
            }
        }
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Check every key of `table` exists in `schema` with a compatible type.
fn check_table(table: &toml::Table, schema: &toml::Table, prefix: &str) -> Result<(), ConfigError> {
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
            // Arrays in a schema are homogeneous lists (layer sizes, observables, scales).
            if let Some(proto) = s.first() {
                for (i, item) in a.iter().enumerate() {
                    check_value(item, proto, &format!("{path}[{i}]"))?;
                }
            }
            Ok(())
        }
        (Value::Integer(_), Value::Integer(i)) if *i < 0 => Err(ConfigError::Type {
            key: path.into(),
            expected: "a non-negative integer".into(),
            got: describe(value),
        }),
        (Value::Integer(_), Value::Integer(_))
        | (Value::Float(_), Value::Float(_) | Value::Integer(_))
        | (Value::String(_), Value::String(_))
        | (Value::Boolean(_), Value::Boolean(_)) => Ok(()),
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
fn apply_set(table: &mut toml::Table, schema: &toml::Table, set: &str) -> Result<(), ConfigError> {
    let (key, rhs) = set
        .split_once('=')
        .ok_or_else(|| ConfigError::SetSyntax(set.into()))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(ConfigError::SetSyntax(set.into()));
    }
    let parts: Vec<&str> = key.split('.').collect();
    let (mut schema_node, mut node) = (schema, table);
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Kind {
        Fast,
        Slow,
    }

    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        rate: f64,
        steps: usize,
        kind: Kind,
    }

    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Cfg {
        name: String,
        hidden: Vec<usize>,
        inner: Inner,
    }

    fn base() -> Cfg {
        Cfg {
            name: "a".into(),
            hidden: vec![4],
            inner: Inner {
                rate: 0.5,
                steps: 3,
                kind: Kind::Fast,
            },
        }
    }

    #[test]
    fn files_and_sets_merge_into_the_base() {
        let table = parse_table("[inner]\nsteps = 9\n", "t").unwrap();
        let sets = [
            "inner.rate=1".to_string(),
            "hidden=[8, 2]".into(),
            "name=7".into(),
        ];
        let c = apply(&base(), table, &sets).unwrap();
        assert_eq!(c.inner.steps, 9);
        assert_eq!(c.inner.rate, 1.0);
        assert_eq!(c.hidden, vec![8, 2]);
        assert_eq!(c.name, "7");
        assert_eq!(c.inner.kind, Kind::Fast);
    }

    #[test]
    fn errors_name_the_dotted_key() {
        let err = |text: &str, sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            apply(&base(), parse_table(text, "t").unwrap(), &sets)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            err("", &["inner.kind=medium"]),
            "config key `inner.kind`: expected one of fast, slow, got the string \"medium\""
        );
        assert_eq!(
            err("[inner]\nrate = \"x\"\n", &[]),
            "config key `inner.rate`: expected a float, got the string \"x\""
        );
        assert_eq!(
            err("", &["inner.steps=1.5"]),
            "config key `inner.steps`: expected an integer, got the float 1.5"
        );
        assert!(err("", &["inner.nope=1"]).starts_with("unknown config key `inner.nope`"));
        assert!(err("[inner]\nrte = 1.0\n", &[]).starts_with("unknown config key `inner.rte`"));
        assert!(err("", &["inner"]).starts_with("bad --set `inner`"));
        assert!(err("", &["hidden=[-1]"]).contains("`hidden[0]`"));
        assert!(!err("", &["name.x=1"]).contains('\n'));
    }
}
