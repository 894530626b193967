//! Parameter tables, in the manner of generate_parameter_library: one static table per node names
//! every parameter with its type, default, allowed range, unit, description and whether it may change
//! while the node runs. Declaration, validation, rejection reasons, `describe_parameters` and the
//! README's parameter tables are all derived from that one table.
//!
//! Nothing here knows about DDS: `feed_sim` reads the same params files as the nodes.

mod args;
mod yaml;
pub mod scheduling;

pub use args::{parse_ros_args, RosArgs, RosArgsError};
pub use yaml::{
    load_params_file, load_params_file_for, parse_param_text, parse_params_yaml, parse_params_yaml_for, yaml_param, yaml_to_value,
    YamlParam,
};

use std::borrow::Cow;
use std::fmt;

/// The ROS 2 parameter types this project uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    Bool,
    Integer,
    Double,
    String,
    DoubleArray,
}

impl ParamType {
    /// The name `ros2 param describe` prints for the type.
    pub fn ros_name(self) -> &'static str {
        match self {
            ParamType::Bool => "bool",
            ParamType::Integer => "integer",
            ParamType::Double => "double",
            ParamType::String => "string",
            ParamType::DoubleArray => "double array",
        }
    }
}

/// A parameter value. `Cow` lets tables hold `const` defaults without allocating.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(Cow<'static, str>),
    DoubleArray(Cow<'static, [f64]>),
}

impl Value {
    pub fn param_type(&self) -> ParamType {
        match self {
            Value::Bool(_) => ParamType::Bool,
            Value::Integer(_) => ParamType::Integer,
            Value::Double(_) => ParamType::Double,
            Value::String(_) => ParamType::String,
            Value::DoubleArray(_) => ParamType::DoubleArray,
        }
    }
    pub fn string(s: impl Into<String>) -> Value {
        Value::String(Cow::Owned(s.into()))
    }
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Double(v) => Some(*v),
            _ => None,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Double(d) => write!(f, "{d:?}"),
            Value::String(s) => write!(f, "{s}"),
            Value::DoubleArray(a) => {
                write!(f, "[")?;
                for (i, v) in a.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{v:?}")?;
                }
                write!(f, "]")
            }
        }
    }
}

/// What values a parameter allows besides its type. Doubles are always required to be finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any finite value of the type.
    Any,
    /// A closed interval; for arrays it applies to every element.
    Double { min: f64, max: f64 },
    /// An open-below interval (min, max]: for gains and times that must be strictly positive.
    DoubleAbove { min: f64, max: f64 },
    Integer { min: i64, max: i64 },
    /// One of the listed strings.
    OneOf(&'static [&'static str]),
    /// Array length between the bounds, elements in the closed interval.
    DoubleArray { min_len: usize, max_len: usize, min: f64, max: f64 },
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Range::Any => write!(f, "any finite value"),
            Range::Double { min, max } => write!(f, "[{min:?}, {max:?}]"),
            Range::DoubleAbove { min, max } => write!(f, "({min:?}, {max:?}]"),
            Range::Integer { min, max } => write!(f, "[{min}, {max}]"),
            Range::OneOf(options) => write!(f, "one of {}", options.join(", ")),
            Range::DoubleArray { min_len, max_len, min, max } => {
                if min_len == max_len {
                    write!(f, "{min_len} values in [{min:?}, {max:?}]")
                } else {
                    write!(f, "{min_len} to {max_len} values in [{min:?}, {max:?}]")
                }
            }
        }
    }
}

/// One row of a node's parameter table.
#[derive(Clone, Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub default: Value,
    pub range: Range,
    /// SI unit, or "" for dimensionless and strings.
    pub unit: &'static str,
    pub description: &'static str,
    /// May be changed while the node runs (`ros2 param set`); otherwise read-only after start-up.
    pub runtime: bool,
}

/// The constructors every node's table is written with: one row each, changeable at run time
/// unless the name says `start_only` (read once at start-up, read-only while the node runs).
pub mod spec {
    use super::{ParamSpec, Range, Value};
    use std::borrow::Cow;

    pub const fn double(name: &'static str, default: f64, range: Range, unit: &'static str, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::Double(default), range, unit, description, runtime: true }
    }

    /// [`double`], read once at start-up. (A `const fn` cannot take a `ParamSpec` by value to
    /// flip its flag: its `Cow` has drop glue, so the variant is a constructor of its own.)
    pub const fn double_start_only(name: &'static str, default: f64, range: Range, unit: &'static str, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::Double(default), range, unit, description, runtime: false }
    }

    pub const fn integer(name: &'static str, default: i64, min: i64, max: i64, unit: &'static str, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::Integer(default), range: Range::Integer { min, max }, unit, description, runtime: true }
    }

    /// [`integer`], read once at start-up.
    pub const fn integer_start_only(name: &'static str, default: i64, min: i64, max: i64, unit: &'static str, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::Integer(default), range: Range::Integer { min, max }, unit, description, runtime: false }
    }

    pub const fn array(name: &'static str, default: &'static [f64], range: Range, unit: &'static str, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::DoubleArray(Cow::Borrowed(default)), range, unit, description, runtime: true }
    }

    pub const fn flag(name: &'static str, default: bool, description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::Bool(default), range: Range::Any, unit: "", description, runtime: true }
    }

    pub const fn choice(name: &'static str, default: &'static str, options: &'static [&'static str], description: &'static str) -> ParamSpec {
        ParamSpec { name, default: Value::String(Cow::Borrowed(default)), range: Range::OneOf(options), unit: "", description, runtime: true }
    }
}

impl ParamSpec {
    pub fn param_type(&self) -> ParamType {
        self.default.param_type()
    }

    /// Checks a candidate value against the type and range, returning it in the parameter's own type
    /// (an integer given for a double parameter is accepted as that double, as a user typing
    /// `rate_hz:=500` expects). The error is the reason a caller sees.
    pub fn check(&self, value: &Value) -> Result<Value, String> {
        let value = match (self.param_type(), value) {
            (ParamType::Double, Value::Integer(i)) => Value::Double(*i as f64),
            (ParamType::DoubleArray, Value::Integer(i)) => {
                Value::DoubleArray(Cow::Owned(vec![*i as f64]))
            }
            (ParamType::DoubleArray, Value::Double(d)) => Value::DoubleArray(Cow::Owned(vec![*d])),
            (expected, v) if v.param_type() != expected => {
                return Err(format!(
                    "wrong type for {}: expected {}, got {} ({v})",
                    self.name,
                    expected.ros_name(),
                    v.param_type().ros_name()
                ))
            }
            (_, v) => v.clone(),
        };
        let out_of_range = || format!("{} = {value} is out of range: allowed {} {}", self.name, self.range, self.unit);
        match (&value, self.range) {
            (Value::Double(d), _) if !d.is_finite() => {
                return Err(format!("{} must be a finite number, got {d}", self.name))
            }
            (Value::DoubleArray(a), _) if a.iter().any(|d| !d.is_finite()) => {
                return Err(format!("{} must hold finite numbers, got {value}", self.name))
            }
            (Value::Double(d), Range::Double { min, max }) if !(min <= *d && *d <= max) => {
                return Err(out_of_range().trim_end().to_string())
            }
            (Value::Double(d), Range::DoubleAbove { min, max }) if !(min < *d && *d <= max) => {
                return Err(out_of_range().trim_end().to_string())
            }
            (Value::Integer(i), Range::Integer { min, max }) if !(min <= *i && *i <= max) => {
                return Err(out_of_range().trim_end().to_string())
            }
            (Value::String(s), Range::OneOf(options)) if !options.contains(&s.as_ref()) => {
                return Err(format!("{} = '{s}' is not allowed: use one of {}", self.name, options.join(", ")))
            }
            (Value::DoubleArray(a), Range::DoubleArray { min_len, max_len, min, max }) => {
                if a.len() < min_len || a.len() > max_len || a.iter().any(|d| !(min <= *d && *d <= max)) {
                    return Err(out_of_range().trim_end().to_string());
                }
            }
            _ => {}
        }
        Ok(value)
    }
}

/// A node's parameter table.
#[derive(Debug)]
pub struct ParamTable {
    /// The default node name, also the section name in params files.
    pub node: &'static str,
    pub params: &'static [ParamSpec],
}

impl ParamTable {
    pub fn spec(&self, name: &str) -> Option<&'static ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
    pub fn index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// The parameter table in Markdown, as the README shows it.
    pub fn markdown(&self) -> String {
        let mut out = String::from(
            "| name | type | default | range | unit | run time | description |\n|---|---|---|---|---|---|---|\n",
        );
        for p in self.params {
            let default = match &p.default {
                Value::String(s) if s.is_empty() => "\"\"".to_string(),
                Value::DoubleArray(a) if a.is_empty() => "[]".to_string(),
                v => v.to_string(),
            };
            out.push_str(&format!(
                "| `{}` | {} | `{}` | {} | {} | {} | {} |\n",
                p.name,
                p.param_type().ros_name(),
                default,
                p.range,
                if p.unit.is_empty() { "–" } else { p.unit },
                if p.runtime { "yes" } else { "no" },
                p.description
            ));
        }
        out
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParamError {
    #[error("{node} has no parameter named '{name}'")]
    Unknown { node: &'static str, name: String },
    #[error("{0}")]
    Invalid(String),
    #[error("{name} cannot be changed while the node runs (set it at start-up with -p or --params-file)")]
    ReadOnly { name: String },
}

/// The current values of one node's parameters, indexed like its table.
///
/// Changes are made on a copy and the copy is validated whole by the node's configuration builder
/// before it replaces the running one: a rejected change leaves everything as it was.
#[derive(Clone, Debug)]
pub struct ParamSet {
    table: &'static ParamTable,
    values: Vec<Value>,
}

impl ParamSet {
    pub fn defaults(table: &'static ParamTable) -> ParamSet {
        ParamSet { table, values: table.params.iter().map(|p| p.default.clone()).collect() }
    }
    pub fn table(&self) -> &'static ParamTable {
        self.table
    }
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.table.index(name).map(|i| &self.values[i])
    }
    pub fn iter(&self) -> impl Iterator<Item = (&'static ParamSpec, &Value)> {
        self.table.params.iter().zip(self.values.iter())
    }

    /// Sets one value after checking its name, type and range (not the cross-parameter rules: those
    /// are the configuration builder's).
    pub fn set(&mut self, name: &str, value: &Value) -> Result<(), ParamError> {
        let i = self
            .table
            .index(name)
            .ok_or_else(|| ParamError::Unknown { node: self.table.node, name: name.to_string() })?;
        self.values[i] = self.table.params[i].check(value).map_err(ParamError::Invalid)?;
        Ok(())
    }

    /// As `set`, for a change while running: read-only parameters are refused.
    pub fn set_at_runtime(&mut self, name: &str, value: &Value) -> Result<(), ParamError> {
        match self.table.spec(name) {
            Some(spec) if !spec.runtime => Err(ParamError::ReadOnly { name: name.to_string() }),
            _ => self.set(name, value),
        }
    }

    /// Applies every `(name, value)` in order; stops at the first error.
    pub fn set_all<'a>(&mut self, values: impl IntoIterator<Item = (&'a str, &'a Value)>) -> Result<(), ParamError> {
        for (name, value) in values {
            self.set(name, value)?;
        }
        Ok(())
    }

    fn value(&self, name: &str) -> &Value {
        match self.get(name) {
            Some(v) => v,
            None => panic!("parameter '{name}' is not in the {} table", self.table.node),
        }
    }

    /// Typed getters for names the node's own code knows are in its table (a wrong name is a
    /// programming error and panics; the tables' tests exercise every getter).
    pub fn f64(&self, name: &str) -> f64 {
        match self.value(name) {
            Value::Double(d) => *d,
            v => panic!("parameter '{name}' is {v:?}, not a double"),
        }
    }
    pub fn i64(&self, name: &str) -> i64 {
        match self.value(name) {
            Value::Integer(i) => *i,
            v => panic!("parameter '{name}' is {v:?}, not an integer"),
        }
    }
    pub fn bool(&self, name: &str) -> bool {
        match self.value(name) {
            Value::Bool(b) => *b,
            v => panic!("parameter '{name}' is {v:?}, not a bool"),
        }
    }
    pub fn str(&self, name: &str) -> &str {
        match self.value(name) {
            Value::String(s) => s,
            v => panic!("parameter '{name}' is {v:?}, not a string"),
        }
    }
    pub fn f64s(&self, name: &str) -> &[f64] {
        match self.value(name) {
            Value::DoubleArray(a) => a,
            v => panic!("parameter '{name}' is {v:?}, not a double array"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static TABLE: ParamTable = ParamTable {
        node: "test_node",
        params: &[
            ParamSpec {
                name: "rate_hz",
                default: Value::Double(1000.0),
                range: Range::DoubleAbove { min: 0.0, max: 20000.0 },
                unit: "Hz",
                description: "loop rate",
                runtime: false,
            },
            ParamSpec {
                name: "controller",
                default: Value::String(Cow::Borrowed("pole_placement")),
                range: Range::OneOf(&["pole_placement", "mrac"]),
                unit: "",
                description: "which law",
                runtime: true,
            },
            ParamSpec {
                name: "poles",
                default: Value::DoubleArray(Cow::Borrowed(&[-200.0, -200.0])),
                range: Range::DoubleArray { min_len: 2, max_len: 2, min: -1e6, max: 0.0 },
                unit: "rad/s",
                description: "observer poles",
                runtime: true,
            },
        ],
    };

    #[test]
    fn defaults_and_typed_getters() {
        let p = ParamSet::defaults(&TABLE);
        assert_eq!(p.f64("rate_hz"), 1000.0);
        assert_eq!(p.str("controller"), "pole_placement");
        assert_eq!(p.f64s("poles"), &[-200.0, -200.0]);
    }

    #[test]
    fn integer_given_for_double_is_accepted() {
        let mut p = ParamSet::defaults(&TABLE);
        p.set("rate_hz", &Value::Integer(500)).unwrap();
        assert_eq!(p.f64("rate_hz"), 500.0);
    }

    #[test]
    fn bad_values_are_rejected_with_reasons_and_change_nothing() {
        let mut p = ParamSet::defaults(&TABLE);
        for (name, v, needle) in [
            ("rate_hz", Value::Double(f64::NAN), "finite"),
            ("rate_hz", Value::Double(0.0), "out of range"),
            ("rate_hz", Value::string("fast"), "wrong type"),
            ("controller", Value::string("pid"), "one of pole_placement, mrac"),
            ("poles", Value::DoubleArray(vec![-1.0].into()), "2 values"),
            ("poles", Value::DoubleArray(vec![-1.0, 5.0].into()), "out of range"),
            ("nope", Value::Bool(true), "no parameter named 'nope'"),
        ] {
            let err = p.set(name, &v).unwrap_err().to_string();
            assert!(err.contains(needle), "{name}={v}: {err}");
        }
        assert_eq!(p.f64("rate_hz"), 1000.0);
        assert_eq!(p.str("controller"), "pole_placement");
    }

    #[test]
    fn read_only_parameters_refuse_runtime_changes() {
        let mut p = ParamSet::defaults(&TABLE);
        assert!(matches!(p.set_at_runtime("rate_hz", &Value::Double(10.0)), Err(ParamError::ReadOnly { .. })));
        p.set_at_runtime("controller", &Value::string("mrac")).unwrap();
        assert_eq!(p.str("controller"), "mrac");
    }

    #[test]
    fn markdown_lists_every_parameter() {
        let md = TABLE.markdown();
        for spec in TABLE.params {
            assert!(md.contains(&format!("`{}`", spec.name)));
        }
        assert!(md.contains("one of pole_placement, mrac"));
    }
}
