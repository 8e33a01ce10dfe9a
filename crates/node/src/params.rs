//! ROS 2 parameters of the node: every key of the detection [`Config`] (as `gtd config` prints
//! them, dotted: `matching.graspability_threshold`), typed by its value, over the
//! `rcl_interfaces` services `list_parameters`, `get_parameters`, `get_parameter_types`,
//! `describe_parameters`, `set_parameters` and `set_parameters_atomically`; accepted changes are
//! announced as `rcl_interfaces/msg/ParameterEvent` on `/parameter_events`.
//!
//! A set is validated as a config file is: the new value replaces the key in the current
//! config's TOML tree, the tree is read back as a [`Config`] and validated, and the
//! [`Pipeline`] is built from it; any failure is the `reason` of an unsuccessful
//! `SetParametersResult` and nothing changes. `preset` is read-only (the values in effect are
//! the parameters).
//!
//! `describe_parameters` gives each numeric key with a bound its range (a closed range, step 0,
//! from [`gtd_pipeline::CONFIG_CONSTRAINTS`], the table the config's validation checks against;
//! an open bound such as `> 0` as the nearest closed one, said so in `additional_constraints`)
//! and every constrained key its constraint in words. A set outside a declared range is refused
//! with the parameter and the range before anything else is checked, as rclcpp refuses it.
//!
//! On the wire: requests on `rq/<node>/<service>Request`, replies on
//! `rr/<node>/<service>Reply`; rmw_cyclonedds_cpp starts each sample's CDR body with a 16-byte
//! request header (the last 8 bytes of the client's GUID, a 64-bit sequence number) that the
//! reply repeats, rmw_fastrtps_cpp sends the body alone with a related sample identity and
//! expects the request's sample identity as the reply's.

use gtd_pipeline::{Config, KeyRange, Pipeline, POSITIVE};
use serde::{Deserialize, Serialize};

/// Most names or parameters answered in one request (a longer request is refused).
pub const MAX_REQUEST_ITEMS: usize = 1024;

/// `rcl_interfaces/msg/ParameterType` constants.
pub mod kind {
    /// Not set (also: an unknown name in `get_parameters`).
    pub const NOT_SET: u8 = 0;
    /// bool.
    pub const BOOL: u8 = 1;
    /// int64.
    pub const INTEGER: u8 = 2;
    /// float64.
    pub const DOUBLE: u8 = 3;
    /// string.
    pub const STRING: u8 = 4;
    /// byte[].
    pub const BYTE_ARRAY: u8 = 5;
    /// bool[].
    pub const BOOL_ARRAY: u8 = 6;
    /// int64[].
    pub const INTEGER_ARRAY: u8 = 7;
    /// float64[].
    pub const DOUBLE_ARRAY: u8 = 8;
    /// string[].
    pub const STRING_ARRAY: u8 = 9;

    /// The name rcl gives a type.
    pub fn name(t: u8) -> &'static str {
        match t {
            NOT_SET => "not set",
            BOOL => "bool",
            INTEGER => "integer",
            DOUBLE => "double",
            STRING => "string",
            BYTE_ARRAY => "byte_array",
            BOOL_ARRAY => "bool_array",
            INTEGER_ARRAY => "integer_array",
            DOUBLE_ARRAY => "double_array",
            STRING_ARRAY => "string_array",
            _ => "unknown type",
        }
    }
}

/// `rcl_interfaces/msg/ParameterValue`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParameterValue {
    /// One of [`kind`].
    #[serde(rename = "type")]
    pub kind: u8,
    /// bool.
    pub bool_value: bool,
    /// int64.
    pub integer_value: i64,
    /// float64.
    pub double_value: f64,
    /// string.
    pub string_value: String,
    /// byte[].
    #[serde(with = "serde_bytes")]
    pub byte_array_value: Vec<u8>,
    /// bool[].
    pub bool_array_value: Vec<bool>,
    /// int64[].
    pub integer_array_value: Vec<i64>,
    /// float64[].
    pub double_array_value: Vec<f64>,
    /// string[].
    pub string_array_value: Vec<String>,
}

/// `rcl_interfaces/msg/Parameter`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Parameter {
    /// Name.
    pub name: String,
    /// Value.
    pub value: ParameterValue,
}

/// `rcl_interfaces/msg/SetParametersResult`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SetParametersResult {
    /// Whether the value was accepted.
    pub successful: bool,
    /// Why not.
    pub reason: String,
}

/// `rcl_interfaces/srv/ListParameters` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ListParametersRequest {
    /// Only names under these prefixes (all when empty).
    pub prefixes: Vec<String>,
    /// Depth (0: unlimited), counted in `.`-separated levels.
    pub depth: u64,
}

/// `rcl_interfaces/msg/ListParametersResult`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ListParametersResult {
    /// Names.
    pub names: Vec<String>,
    /// Their prefixes.
    pub prefixes: Vec<String>,
}

/// `rcl_interfaces/srv/GetParameters` request (and `GetParameterTypes`'s).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NamesRequest {
    /// Names asked for.
    pub names: Vec<String>,
}

/// `rcl_interfaces/srv/SetParameters` request (and `SetParametersAtomically`'s).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SetParametersRequest {
    /// Values to set, each on its own.
    pub parameters: Vec<Parameter>,
}

/// `rcl_interfaces/msg/FloatingPointRange`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FloatingPointRange {
    /// Lower bound.
    pub from_value: f64,
    /// Upper bound.
    pub to_value: f64,
    /// Step (0: continuous).
    pub step: f64,
}

/// `rcl_interfaces/msg/IntegerRange`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct IntegerRange {
    /// Lower bound.
    pub from_value: i64,
    /// Upper bound.
    pub to_value: i64,
    /// Step (0: any).
    pub step: u64,
}

/// `rcl_interfaces/msg/ParameterDescriptor` (Humble and Jazzy layout).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParameterDescriptor {
    /// Name.
    pub name: String,
    /// One of [`kind`].
    #[serde(rename = "type")]
    pub kind: u8,
    /// What it is (the line `gtd config` prints above it).
    pub description: String,
    /// Constraints in words.
    pub additional_constraints: String,
    /// Whether it can be set.
    pub read_only: bool,
    /// Whether its type may change (never here).
    pub dynamic_typing: bool,
    /// At most one range: a double parameter's valid values (none: no bound).
    pub floating_point_range: Vec<FloatingPointRange>,
    /// At most one range: an integer parameter's valid values (none: no bound).
    pub integer_range: Vec<IntegerRange>,
}

/// `rcl_interfaces/msg/ParameterEvent` on `/parameter_events`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParameterEvent {
    /// When.
    pub stamp: gtd_ros::msg::Time,
    /// Fully qualified node name.
    pub node: String,
    /// Declared.
    pub new_parameters: Vec<Parameter>,
    /// Changed.
    pub changed_parameters: Vec<Parameter>,
    /// Undeclared.
    pub deleted_parameters: Vec<Parameter>,
}

/// The node's parameters: the config in effect.
#[derive(Debug, Clone)]
pub struct Parameters {
    config: Config,
    /// Dotted key and value, in `gtd config`'s order.
    values: Vec<(String, ParameterValue)>,
}

fn leaves(prefix: &str, v: &toml::Value, out: &mut Vec<(String, toml::Value)>) {
    if let toml::Value::Table(t) = v {
        for (k, child) in t {
            let name = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            leaves(&name, child, out);
        }
    } else {
        out.push((prefix.to_string(), v.clone()));
    }
}

fn to_param(v: &toml::Value) -> Option<ParameterValue> {
    let mut p = ParameterValue::default();
    match v {
        toml::Value::Boolean(b) => {
            p.kind = kind::BOOL;
            p.bool_value = *b;
        }
        toml::Value::Integer(i) => {
            p.kind = kind::INTEGER;
            p.integer_value = *i;
        }
        toml::Value::Float(f) => {
            p.kind = kind::DOUBLE;
            p.double_value = *f;
        }
        toml::Value::String(s) => {
            p.kind = kind::STRING;
            p.string_value = s.clone();
        }
        toml::Value::Array(a) => {
            if let Some(f) = a
                .iter()
                .map(toml::Value::as_float)
                .collect::<Option<Vec<_>>>()
            {
                p.kind = kind::DOUBLE_ARRAY;
                p.double_array_value = f;
            } else if let Some(i) = a
                .iter()
                .map(toml::Value::as_integer)
                .collect::<Option<Vec<_>>>()
            {
                p.kind = kind::INTEGER_ARRAY;
                p.integer_array_value = i;
            } else if let Some(s) = a
                .iter()
                .map(toml::Value::as_str)
                .collect::<Option<Vec<_>>>()
            {
                p.kind = kind::STRING_ARRAY;
                p.string_array_value = s.into_iter().map(str::to_string).collect();
            } else {
                return None;
            }
        }
        _ => return None,
    }
    Some(p)
}

fn to_toml(p: &ParameterValue) -> Option<toml::Value> {
    use toml::Value as V;
    Some(match p.kind {
        kind::BOOL => V::Boolean(p.bool_value),
        kind::INTEGER => V::Integer(p.integer_value),
        kind::DOUBLE => V::Float(p.double_value),
        kind::STRING => V::String(p.string_value.clone()),
        kind::DOUBLE_ARRAY => V::Array(p.double_array_value.iter().map(|&f| V::Float(f)).collect()),
        kind::INTEGER_ARRAY => V::Array(
            p.integer_array_value
                .iter()
                .map(|&i| V::Integer(i))
                .collect(),
        ),
        kind::STRING_ARRAY => V::Array(
            p.string_array_value
                .iter()
                .map(|s| V::String(s.clone()))
                .collect(),
        ),
        _ => return None,
    })
}

impl Parameters {
    /// The parameters of `config`.
    pub fn new(config: Config) -> Parameters {
        let tree = toml::Value::try_from(&config).unwrap_or(toml::Value::Table(Default::default()));
        let mut flat = Vec::new();
        leaves("", &tree, &mut flat);
        let order = |name: &str| {
            gtd_pipeline::CONFIG_KEYS
                .iter()
                .position(|(k, _)| *k == name)
                .unwrap_or(usize::MAX)
        };
        flat.sort_by_key(|(k, _)| order(k));
        let values = flat
            .iter()
            .filter_map(|(k, v)| to_param(v).map(|p| (k.clone(), p)))
            .collect();
        Parameters { config, values }
    }

    /// The config in effect.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// `list_parameters`.
    pub fn list(&self, req: &ListParametersRequest) -> ListParametersResult {
        let mut out = ListParametersResult::default();
        for (name, _) in &self.values {
            let under = req.prefixes.is_empty()
                || req
                    .prefixes
                    .iter()
                    .any(|p| name == p || name.starts_with(&format!("{p}.")));
            let levels = name.split('.').count() as u64;
            if under && (req.depth == 0 || levels <= req.depth) {
                out.names.push(name.clone());
                if let Some((prefix, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == prefix) {
                        out.prefixes.push(prefix.to_string());
                    }
                }
            }
        }
        out
    }

    /// `get_parameters`: a value per name, not set for an unknown name.
    pub fn get(&self, names: &[String]) -> Vec<ParameterValue> {
        names
            .iter()
            .take(MAX_REQUEST_ITEMS)
            .map(|n| self.value(n).cloned().unwrap_or_default())
            .collect()
    }

    /// `get_parameter_types`.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        self.get(names).iter().map(|v| v.kind).collect()
    }

    /// Every parameter with its value (the `new_parameters` of the first event).
    pub fn all(&self) -> Vec<Parameter> {
        self.values
            .iter()
            .map(|(name, value)| Parameter {
                name: name.clone(),
                value: value.clone(),
            })
            .collect()
    }

    /// `describe_parameters`: a descriptor per name (an unknown name: name only, type not set).
    /// A numeric key with a bound has its range ([`gtd_pipeline::CONFIG_CONSTRAINTS`], what
    /// the config's validation accepts; step 0: continuous) and every constrained key its
    /// constraint in words.
    pub fn describe(&self, names: &[String]) -> Vec<ParameterDescriptor> {
        names
            .iter()
            .take(MAX_REQUEST_ITEMS)
            .map(|n| {
                let Some(v) = self.value(n) else {
                    return ParameterDescriptor {
                        name: n.clone(),
                        ..Default::default()
                    };
                };
                let description = gtd_pipeline::CONFIG_KEYS
                    .iter()
                    .find(|(k, _)| k == n)
                    .map(|(_, d)| d.to_string())
                    .unwrap_or_default();
                let mut d = ParameterDescriptor {
                    name: n.clone(),
                    kind: v.kind,
                    description,
                    read_only: n == "preset",
                    ..Default::default()
                };
                if d.read_only {
                    d.additional_constraints =
                        "read-only: the values in effect are the other parameters".into();
                    return d;
                }
                let constraint = gtd_pipeline::key_constraint(n);
                let mut words: Vec<String> =
                    constraint.map(|c| c.text.to_string()).into_iter().collect();
                match range_of(n, v.kind) {
                    Some(KeyRange::Float { from, to }) => {
                        d.floating_point_range.push(FloatingPointRange {
                            from_value: from,
                            to_value: to,
                            step: 0.0,
                        });
                        words.extend(range_notes(from == POSITIVE, to == f64::MAX, "double"));
                    }
                    Some(KeyRange::Integer { from, to }) => {
                        d.integer_range.push(IntegerRange {
                            from_value: from,
                            to_value: to,
                            step: 0,
                        });
                        words.extend(range_notes(false, to == i64::MAX, "int64"));
                    }
                    None => {}
                }
                words.push(
                    "checked as in a config file (`gtd config`); applies from the next frame"
                        .into(),
                );
                d.additional_constraints = words.join("; ");
                d
            })
            .collect()
    }

    fn value(&self, name: &str) -> Option<&ParameterValue> {
        self.values.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    /// Validates setting `p` and returns the parameters and pipeline it gives; the error is
    /// the reason (the config in effect is untouched either way).
    pub fn with(&self, p: &Parameter) -> Result<(Parameters, Pipeline), String> {
        self.with_all(std::slice::from_ref(p))
    }

    /// [`Parameters::with`] for several at once (`set_parameters_atomically`): all or none.
    pub fn with_all(&self, ps: &[Parameter]) -> Result<(Parameters, Pipeline), String> {
        if ps.len() > MAX_REQUEST_ITEMS {
            return Err(format!(
                "more than {MAX_REQUEST_ITEMS} parameters in one request"
            ));
        }
        let mut tree = toml::Value::try_from(&self.config).map_err(|e| e.to_string())?;
        for p in ps {
            self.set_in(&mut tree, p)?;
        }
        let what = ps
            .iter()
            .map(|p| format!("`{}`", p.name))
            .collect::<Vec<_>>()
            .join(", ");
        let config: Config = tree
            .try_into()
            .map_err(|e: toml::de::Error| format!("{what}: {}", e.to_string().trim()))?;
        config.validate().map_err(|e| e.to_string())?;
        let pipeline = Pipeline::new(config.clone()).map_err(|e| e.to_string())?;
        Ok((Parameters::new(config), pipeline))
    }

    fn set_in(&self, tree: &mut toml::Value, p: &Parameter) -> Result<(), String> {
        let Some(current) = self.value(&p.name) else {
            return Err(format!(
                "parameter `{}` is not declared (see `list_parameters` or `gtd config`)",
                p.name
            ));
        };
        if p.name == "preset" {
            return Err(
                "parameter `preset` is read-only: set the values it stands for instead".into(),
            );
        }
        if p.value.kind != current.kind {
            return Err(format!(
                "wrong parameter type: `{}` is of type {}, setting it to {} is not allowed",
                p.name,
                kind::name(current.kind),
                kind::name(p.value.kind)
            ));
        }
        if let Some(reason) = out_of_range(p) {
            return Err(reason);
        }
        let new = to_toml(&p.value).ok_or_else(|| format!("`{}`: unsupported type", p.name))?;
        let mut node = tree;
        let mut parts = p.name.split('.').peekable();
        while let Some(part) = parts.next() {
            let table = node
                .as_table_mut()
                .ok_or_else(|| format!("`{}`: not a table", p.name))?;
            if parts.peek().is_none() {
                table.insert(part.to_string(), new.clone());
                break;
            }
            node = table
                .get_mut(part)
                .ok_or_else(|| format!("`{}`: no such table", p.name))?;
        }
        Ok(())
    }
}

/// The range a parameter of type `kind` declares: its key's, when the key is a number of that
/// type (a double range for a double, an integer range for an integer).
fn range_of(name: &str, kind: u8) -> Option<KeyRange> {
    match (gtd_pipeline::key_range(name)?, kind) {
        (r @ KeyRange::Float { .. }, kind::DOUBLE)
        | (r @ KeyRange::Integer { .. }, kind::INTEGER) => Some(r),
        _ => None,
    }
}

/// What an end of a range that is not the bound itself stands for (rcl ranges are closed).
fn range_notes(positive: bool, unbounded: bool, largest: &str) -> Vec<String> {
    let mut notes = Vec::new();
    if positive {
        notes.push(format!(
            "from_value {POSITIVE:e} (the smallest positive double) stands for > 0"
        ));
    }
    if unbounded {
        notes.push(format!("to_value is the largest {largest}: no upper bound"));
    }
    notes
}

/// The reason a value outside its parameter's range is refused, as rclcpp checks ranges before
/// the value is applied; `None` when it is inside (or the parameter has no range).
fn out_of_range(p: &Parameter) -> Option<String> {
    let range = range_of(&p.name, p.value.kind)?;
    let (inside, value, what) = match range {
        KeyRange::Float { .. } => (
            range.contains_float(p.value.double_value),
            p.value.double_value.to_string(),
            "floating point",
        ),
        KeyRange::Integer { .. } => (
            range.contains_integer(i128::from(p.value.integer_value)),
            p.value.integer_value.to_string(),
            "integer",
        ),
    };
    if inside {
        return None;
    }
    let words = gtd_pipeline::key_constraint(&p.name)
        .and_then(|c| c.text.split(';').next())
        .map(|words| format!(" ({words})"))
        .unwrap_or_default();
    Some(format!(
        "parameter `{}` = {value} does not comply with its {what} range {range}{words}",
        p.name
    ))
}

/// The parameters a ROS 2 parameter file (`--params-file`, as `ros2 run … --ros-args
/// --params-file` reads it) gives the node `name` in namespace `ns`: the `ros__parameters` of
/// every entry naming it (`/**`, `/**/name`, `name`, `/ns/name`), in file order, nested
/// mappings joined with `.`.
///
/// ```rust
/// let yaml = "/**:\n  ros__parameters:\n    matching:\n      graspability_threshold: 0.9\n    grid.voxel_size: 0.02\n";
/// let p = gtd_node::params::from_params_file(yaml, "gtd", "/")?;
/// assert_eq!(p[0].name, "matching.graspability_threshold");
/// assert_eq!(p[1].value.double_value, 0.02);
/// # Ok::<(), String>(())
/// ```
///
/// # Errors
/// The YAML error, or the entry or parameter that is not a parameter (null, nested list).
pub fn from_params_file(text: &str, name: &str, ns: &str) -> Result<Vec<Parameter>, String> {
    use serde_yaml_ng::Value as Y;
    let doc: Y = serde_yaml_ng::from_str(text).map_err(|e| e.to_string())?;
    let Y::Mapping(top) = doc else {
        return Err("not a mapping of node names to `ros__parameters`".into());
    };
    let fqn = if ns == "/" {
        format!("/{name}")
    } else {
        format!("{ns}/{name}")
    };
    let mut out = Vec::new();
    for (key, entry) in &top {
        let Some(key) = key.as_str() else {
            return Err(format!("node key {key:?} is not a string"));
        };
        let matches = key == "/**"
            || key == fqn
            || key == fqn.trim_start_matches('/')
            || key
                .strip_prefix("/**")
                .is_some_and(|rest| rest == format!("/{name}"));
        if !matches {
            continue;
        }
        let Some(params) = entry.get("ros__parameters") else {
            return Err(format!("`{key}`: no `ros__parameters`"));
        };
        flatten_yaml("", params, &mut out).map_err(|e| format!("`{key}`: {e}"))?;
        if out.len() > MAX_REQUEST_ITEMS {
            return Err(format!("more than {MAX_REQUEST_ITEMS} parameters"));
        }
    }
    Ok(out)
}

fn flatten_yaml(
    prefix: &str,
    v: &serde_yaml_ng::Value,
    out: &mut Vec<Parameter>,
) -> Result<(), String> {
    use serde_yaml_ng::Value as Y;
    if let Y::Mapping(m) = v {
        for (k, child) in m {
            let k = match k {
                Y::String(s) => s.clone(),
                Y::Number(n) => n.to_string(),
                Y::Bool(b) => b.to_string(),
                _ => return Err(format!("key {k:?} under `{prefix}` is not a name")),
            };
            let name = if prefix.is_empty() {
                k
            } else {
                format!("{prefix}.{k}")
            };
            flatten_yaml(&name, child, out)?;
        }
        return Ok(());
    }
    let scalar = |y: &Y| -> Option<toml::Value> {
        match y {
            Y::Bool(b) => Some(toml::Value::Boolean(*b)),
            Y::Number(n) if n.is_i64() => n.as_i64().map(toml::Value::Integer),
            Y::Number(n) => n.as_f64().map(toml::Value::Float),
            Y::String(s) => Some(toml::Value::String(s.clone())),
            _ => None,
        }
    };
    let t = match v {
        Y::Sequence(items) => items
            .iter()
            .map(scalar)
            .collect::<Option<Vec<_>>>()
            .map(toml::Value::Array),
        other => scalar(other),
    };
    let Some(value) = t.as_ref().and_then(to_param) else {
        return Err(format!(
            "`{prefix}`: {v:?} is not a parameter value (bool, number, string or a list of one of them)"
        ));
    };
    out.push(Parameter {
        name: prefix.to_string(),
        value,
    });
    Ok(())
}

impl Parameters {
    /// [`Parameters::with_all`] for the values of a parameter file: an integer where the
    /// parameter is a double (or integers for a double array) is taken as that double, as a
    /// YAML writer gives `1` for `1.0`.
    pub fn with_file_values(&self, ps: &[Parameter]) -> Result<(Parameters, Pipeline), String> {
        let coerced: Vec<Parameter> = ps
            .iter()
            .map(|p| {
                let mut p = p.clone();
                match (self.value(&p.name).map(|v| v.kind), p.value.kind) {
                    (Some(kind::DOUBLE), kind::INTEGER) => {
                        p.value.kind = kind::DOUBLE;
                        p.value.double_value = p.value.integer_value as f64;
                    }
                    (Some(kind::DOUBLE_ARRAY), kind::INTEGER_ARRAY) => {
                        p.value.kind = kind::DOUBLE_ARRAY;
                        p.value.double_array_value = p
                            .value
                            .integer_array_value
                            .iter()
                            .map(|&i| i as f64)
                            .collect();
                    }
                    _ => {}
                }
                p
            })
            .collect();
        self.with_all(&coerced)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn params() -> Parameters {
        Parameters::new(gtd_pipeline::preset("scenario4-prescan").unwrap())
    }

    fn double(name: &str, v: f64) -> Parameter {
        Parameter {
            name: name.into(),
            value: ParameterValue {
                kind: kind::DOUBLE,
                double_value: v,
                ..Default::default()
            },
        }
    }

    #[test]
    fn every_config_key_set_is_a_typed_parameter() {
        let p = params();
        let names = p.list(&ListParametersRequest::default()).names;
        assert!(names.len() > 20, "{names:?}");
        for n in &names {
            assert!(
                gtd_pipeline::CONFIG_KEYS.iter().any(|(k, _)| k == n),
                "{n} is not a config key"
            );
        }
        let v = p.get(&["matching.graspability_threshold".into(), "nope".into()]);
        assert_eq!(v[0].kind, kind::DOUBLE);
        assert_eq!(v[0].double_value, 0.8);
        assert_eq!(v[1].kind, kind::NOT_SET);
        assert_eq!(p.types(&["matching.tsv".into()]), vec![kind::INTEGER]);
    }

    #[test]
    fn sets_are_validated_like_a_config_file() {
        let p = params();
        let (q, _) = p
            .with(&double("matching.graspability_threshold", 0.9))
            .unwrap();
        assert_eq!(q.config().matching.graspability_threshold, 0.9);
        let e = p.with(&double("grid.voxel_size", -1.0)).unwrap_err();
        assert!(e.contains("voxel_size"), "{e}");
        let e = p.with(&double("nope", 1.0)).unwrap_err();
        assert!(e.contains("not declared"), "{e}");
        let e = p.with(&double("matching.tsv", 1.0)).unwrap_err();
        assert!(e.contains("wrong parameter type"), "{e}");
        let mut s = double("preset", 0.0);
        s.value.kind = kind::STRING;
        assert!(p.with(&s).unwrap_err().contains("read-only"));
        assert_eq!(p.config().matching.graspability_threshold, 0.8);
        // All or none.
        let e = p
            .with_all(&[
                double("matching.graspability_threshold", 0.9),
                double("grid.voxel_size", -1.0),
            ])
            .unwrap_err();
        assert!(e.contains("voxel_size"), "{e}");
        let d = p.describe(&["preset".into(), "grid.voxel_size".into(), "x".into()]);
        assert!(d[0].read_only && !d[1].read_only);
        assert_eq!(d[1].kind, kind::DOUBLE);
        assert!(d[1].description.contains("m"), "{:?}", d[1]);
        assert_eq!(d[2].kind, kind::NOT_SET);
    }

    fn integer(name: &str, v: i64) -> Parameter {
        Parameter {
            name: name.into(),
            value: ParameterValue {
                kind: kind::INTEGER,
                integer_value: v,
                ..Default::default()
            },
        }
    }

    /// The parameters with every optional key set (the gripper geometry too).
    fn all_keys() -> Parameters {
        let mut c = gtd_pipeline::preset("scenario4-prescan").unwrap();
        c.gripper.params = Some(c.gripper_params().unwrap());
        c.preprocess.interp_spacing = Some(0.004);
        c.preprocess.interp_max_edge = Some(0.5);
        c.preprocess.interp_max_gap = Some(0.03);
        c.ground.clearance = Some(0.02);
        c.ground.cell = Some(0.03);
        c.curvature.radius = Some(0.05);
        c.curvature.peak_distance = Some(0.01);
        c.curvature.cluster_tolerance = Some(0.06);
        Parameters::new(c)
    }

    #[test]
    fn descriptors_carry_the_config_ranges() {
        let p = params();
        let names: Vec<String> = [
            "matching.graspability_threshold",
            "grid.voxel_size",
            "matching.tsv",
            "matching.ground_threshold",
            "orientation.up",
            "method",
            "preprocess.downsample",
        ]
        .map(String::from)
        .into();
        let d = p.describe(&names);
        let threshold = &d[0];
        assert_eq!(
            threshold.floating_point_range,
            [FloatingPointRange {
                from_value: 0.0,
                to_value: 1.0,
                step: 0.0
            }]
        );
        assert!(threshold.integer_range.is_empty() && !threshold.read_only);
        let voxel = &d[1].floating_point_range[0];
        assert_eq!((voxel.from_value, voxel.to_value), (POSITIVE, f64::MAX));
        assert!(
            d[1].additional_constraints.starts_with("> 0 [m]")
                && d[1].additional_constraints.contains("stands for > 0")
                && d[1].additional_constraints.contains("no upper bound"),
            "{:?}",
            d[1]
        );
        assert_eq!(
            d[2].integer_range,
            [IntegerRange {
                from_value: 0,
                to_value: u32::MAX as i64,
                step: 0
            }]
        );
        assert!(d[2].floating_point_range.is_empty());
        for free in &d[3..] {
            assert!(
                free.floating_point_range.is_empty() && free.integer_range.is_empty(),
                "{free:?}"
            );
        }
        assert!(
            d[3].additional_constraints.starts_with("finite"),
            "{:?}",
            d[3]
        );
        assert!(
            d[4].additional_constraints.contains("not all zero"),
            "{:?}",
            d[4]
        );
        assert!(
            d[5].additional_constraints.contains("\"thesis\""),
            "{:?}",
            d[5]
        );
        assert!(d[6]
            .additional_constraints
            .starts_with("checked as in a config file"));
        // Every declared range is the table's, typed as its parameter.
        let all = all_keys();
        let every = all.list(&ListParametersRequest::default()).names;
        let mut ranges = 0;
        for d in all.describe(&every) {
            let range = gtd_pipeline::key_range(&d.name);
            match (range, d.kind) {
                (Some(KeyRange::Float { from, to }), kind::DOUBLE) => {
                    let r = &d.floating_point_range;
                    assert!(r.len() == 1 && r[0].from_value == from && r[0].to_value == to);
                    assert!(r[0].step == 0.0 && d.integer_range.is_empty(), "{d:?}");
                    ranges += 1;
                }
                (Some(KeyRange::Integer { from, to }), kind::INTEGER) => {
                    let r = &d.integer_range;
                    assert!(r.len() == 1 && r[0].from_value == from && r[0].to_value == to);
                    assert!(r[0].step == 0 && d.floating_point_range.is_empty(), "{d:?}");
                    ranges += 1;
                }
                (None, _) => {
                    assert!(d.floating_point_range.is_empty() && d.integer_range.is_empty())
                }
                other => panic!("{}: range {other:?} for a {}", d.name, kind::name(d.kind)),
            }
        }
        assert!(ranges >= 25, "{ranges} parameters with a range");
    }

    #[test]
    fn a_set_outside_a_range_is_refused_naming_the_range() {
        let p = params();
        let e = p
            .with(&double("matching.graspability_threshold", 1.5))
            .unwrap_err();
        assert_eq!(
            e,
            "parameter `matching.graspability_threshold` = 1.5 does not comply with its \
             floating point range [0, 1] (0 to 1)"
        );
        let e = p
            .with(&double("matching.graspability_threshold", f64::NAN))
            .unwrap_err();
        assert!(e.contains("= NaN does not comply"), "{e}");
        let e = p.with(&integer("matching.tsv", -1)).unwrap_err();
        assert!(e.contains("`matching.tsv` = -1") && e.contains("integer range [0, 4294967295]"));
        let e = p.with(&double("grid.voxel_size", 0.0)).unwrap_err();
        assert!(
            e.contains("[5e-324, 1.7976931348623157e308] (> 0 [m]"),
            "{e}"
        );
        // Never half-applied: with a valid change beside it, nothing changes.
        let e = p
            .with_all(&[
                integer("matching.tsv", 100),
                double("matching.graspability_threshold", -0.1),
            ])
            .unwrap_err();
        assert!(
            e.contains("graspability_threshold") && e.contains("[0, 1]"),
            "{e}"
        );
        assert_eq!(p.config().matching.tsv, 120);
        // Within the range but refused by the rest of the validation: its reason.
        let e = p.with(&double("grid.voxel_size", 1e-300)).unwrap_err();
        assert!(!e.contains("range") && e.contains("voxel"), "{e}");
        // The ends of a range are accepted where the rest of the config allows them.
        let (q, _) = p
            .with(&double("matching.graspability_threshold", 1.0))
            .unwrap();
        assert_eq!(q.config().matching.graspability_threshold, 1.0);
        assert!(p
            .with(&double("matching.graspability_threshold", 0.0))
            .is_ok());
        assert!(p.with(&integer("gripper.h_add", 0)).is_ok());
        let e = p.with(&integer("gripper.h_add", 4097)).unwrap_err();
        assert!(e.contains("[0, 4096]"), "{e}");
        // Every range of every parameter: the nearest value beyond each end is refused with
        // the range as its reason.
        let all = all_keys();
        let every = all.list(&ListParametersRequest::default()).names;
        for d in all.describe(&every) {
            let beyond: Vec<Parameter> =
                match (d.floating_point_range.first(), d.integer_range.first()) {
                    (Some(r), _) => [below(r.from_value), above(r.to_value)]
                        .iter()
                        .map(|&v| double(&d.name, v))
                        .collect(),
                    (_, Some(r)) => [r.from_value.checked_sub(1), r.to_value.checked_add(1)]
                        .into_iter()
                        .flatten()
                        .map(|v| integer(&d.name, v))
                        .collect(),
                    _ => continue,
                };
            for b in beyond {
                let e = all.with(&b).unwrap_err();
                assert!(
                    e.starts_with(&format!("parameter `{}` = ", d.name)) && e.contains("range ["),
                    "{e}"
                );
            }
        }
        // A parameter file is held to the ranges too.
        let file = from_params_file(
            "/**:\n  ros__parameters:\n    matching.graspability_threshold: 2\n",
            "gtd",
            "/",
        )
        .unwrap();
        let e = p.with_file_values(&file).unwrap_err();
        assert!(e.contains("range [0, 1]"), "{e}");
    }

    /// The next double below `v` (finite), and above.
    fn below(v: f64) -> f64 {
        -above(-v)
    }

    fn above(v: f64) -> f64 {
        if v == 0.0 {
            f64::from_bits(1)
        } else if v > 0.0 {
            f64::from_bits(v.to_bits() + 1)
        } else {
            f64::from_bits(v.to_bits() - 1)
        }
    }

    #[test]
    fn params_files_are_read_as_ros_does() {
        let yaml = "\
/**:
  ros__parameters:
    matching:
      graspability_threshold: 0.9
/robot/gtd:
  ros__parameters:
    ground.radius: 2
    orientation.up: [0, 0, 1]
other_node:
  ros__parameters:
    matching.tsv: 5
";
        let ps = from_params_file(yaml, "gtd", "/robot").unwrap();
        let names: Vec<&str> = ps.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "matching.graspability_threshold",
                "ground.radius",
                "orientation.up"
            ]
        );
        let (q, _) = params().with_file_values(&ps).unwrap();
        assert_eq!(q.config().matching.graspability_threshold, 0.9);
        assert_eq!(q.config().ground.radius, 2.0);
        assert_eq!(q.config().matching.tsv, 120);
        assert_eq!(from_params_file(yaml, "gtd", "/").unwrap().len(), 1);
        for bad in [
            "[1, 2]",
            "/**: {}",
            "/**:\n  ros__parameters:\n    a: [[1]]",
            "/**: [",
        ] {
            assert!(from_params_file(bad, "gtd", "/").is_err(), "{bad}");
        }
        let bad_value = from_params_file(
            "/**:\n  ros__parameters:\n    grid.voxel_size: -1.0\n",
            "gtd",
            "/",
        )
        .unwrap();
        assert!(params()
            .with_file_values(&bad_value)
            .unwrap_err()
            .contains("voxel_size"));
    }
}
