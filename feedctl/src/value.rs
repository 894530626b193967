//! Parameter values typed on the command line, read as YAML the way `ros2 param set` reads them,
//! and parameter values printed the way `ros2 param get` prints them.

use ros2_client::ParameterValue;
use feed_params::YamlParam;

/// Parses VALUE as `ros2 param set` does, by the workspace's one YAML typing
/// ([`feed_params::parse_param_text`]); what that refuses (text that only looks like YAML, mixed
/// lists, maps, null, integers beyond i64) is sent as the text itself, a string.
pub fn parse_value(text: &str) -> ParameterValue {
    match feed_params::parse_param_text(text) {
        Ok(YamlParam::Bool(b)) => ParameterValue::Boolean(b),
        Ok(YamlParam::Integer(i)) => ParameterValue::Integer(i),
        Ok(YamlParam::Double(d)) => ParameterValue::Double(d),
        Ok(YamlParam::String(s)) => ParameterValue::String(s),
        Ok(YamlParam::BoolArray(b)) => ParameterValue::BooleanArray(b),
        Ok(YamlParam::DoubleArray(d)) => ParameterValue::DoubleArray(d),
        Ok(YamlParam::StringArray(s)) => ParameterValue::StringArray(s),
        Err(_) => ParameterValue::String(text.to_string()),
    }
}

/// A float as Python prints it (`repr`): `1000.0`, `0.05`, `1e-06`, `nan`, `inf`.
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e16).contains(&a) {
        // Rust gives "1e-6" / "1.5e20"; Python "1e-06" / "1.5e+20".
        let s = format!("{x:e}");
        let (mant, exp) = s.split_once('e').expect("exponent form");
        let (sign, digits) = match exp.strip_prefix('-') {
            Some(d) => ('-', d),
            None => ('+', exp),
        };
        return format!("{mant}e{sign}{digits:0>2}");
    }
    let s = format!("{x}");
    if s.contains('.') {
        s
    } else {
        format!("{s}.0")
    }
}

fn py_bool(b: bool) -> &'static str {
    if b {
        "True"
    } else {
        "False"
    }
}

fn list<T>(items: &[T], f: impl Fn(&T) -> String) -> String {
    format!("[{}]", items.iter().map(f).collect::<Vec<_>>().join(", "))
}

/// `ros2 param get`'s line for a value; `None` for NOT_SET ("Parameter not set.").
pub fn get_line(v: &ParameterValue) -> Option<String> {
    Some(match v {
        ParameterValue::NotSet => return None,
        ParameterValue::Boolean(b) => format!("Boolean value is: {}", py_bool(*b)),
        ParameterValue::Integer(i) => format!("Integer value is: {i}"),
        ParameterValue::Double(d) => format!("Double value is: {}", py_float(*d)),
        ParameterValue::String(s) => format!("String value is: {s}"),
        ParameterValue::ByteArray(a) => format!("Byte values are: {}", list(a, |b| b.to_string())),
        ParameterValue::BooleanArray(a) => format!("Boolean values are: {}", list(a, |b| py_bool(*b).to_string())),
        ParameterValue::IntegerArray(a) => format!("Integer values are: {}", list(a, |i| i.to_string())),
        ParameterValue::DoubleArray(a) => format!("Double values are: {}", list(a, |d| py_float(*d))),
        ParameterValue::StringArray(a) => format!("String values are: {}", list(a, |s| format!("'{s}'"))),
    })
}

/// rcl_interfaces/msg/ParameterType as `ros2 param describe` names it.
pub fn type_name(t: u8) -> &'static str {
    match t {
        0 => "not set",
        1 => "boolean",
        2 => "integer",
        3 => "double",
        4 => "string",
        5 => "byte array",
        6 => "boolean array",
        7 => "integer array",
        8 => "double array",
        9 => "string array",
        _ => "unknown",
    }
}

/// `ros2 param describe`'s block for one descriptor (always with the read-only flag).
pub fn describe_block(d: &ros2_client::parameters::raw::ParameterDescriptor) -> String {
    let mut out = format!("Parameter name: {}\n  Type: {}\n", d.name, type_name(d.r#type));
    if !d.description.is_empty() {
        out += &format!("  Description: {}\n", d.description);
    }
    out += "  Constraints:\n";
    out += &format!("    Read only: {}\n", d.read_only);
    if d.dynamic_typing {
        out += "    Dynamic typing: true\n";
    }
    if !d.additional_constraints.is_empty() {
        out += &format!("    Additional constraints: {}\n", d.additional_constraints);
    }
    for r in &d.integer_range {
        out += &format!("    Min value: {}\n    Max value: {}\n", r.from_value, r.to_value);
        if r.step != 0 {
            out += &format!("    Step: {}\n", r.step);
        }
    }
    for r in &d.floating_point_range {
        out += &format!("    Min value: {}\n    Max value: {}\n", py_float(r.from_value), py_float(r.to_value));
        if r.step != 0.0 {
            out += &format!("    Step: {}\n", py_float(r.step));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_types_like_ros2_param_set() {
        assert_eq!(parse_value("1000"), ParameterValue::Integer(1000));
        assert_eq!(parse_value("-3"), ParameterValue::Integer(-3));
        assert_eq!(parse_value("1000.0"), ParameterValue::Double(1000.0));
        assert_eq!(parse_value("1e-3"), ParameterValue::Double(1e-3));
        assert_eq!(parse_value("true"), ParameterValue::Boolean(true));
        assert_eq!(parse_value("false"), ParameterValue::Boolean(false));
        assert_eq!(parse_value("mrac"), ParameterValue::String("mrac".into()));
        assert_eq!(parse_value("'1000'"), ParameterValue::String("1000".into()));
        assert_eq!(parse_value("[1,2]"), ParameterValue::DoubleArray(vec![1.0, 2.0]));
        assert_eq!(parse_value("[-1, 2.5]"), ParameterValue::DoubleArray(vec![-1.0, 2.5]));
        assert_eq!(parse_value("[true, false]"), ParameterValue::BooleanArray(vec![true, false]));
        assert_eq!(parse_value("[a, b]"), ParameterValue::StringArray(vec!["a".into(), "b".into()]));
        assert_eq!(parse_value("[1, a]"), ParameterValue::String("[1, a]".into()));
        assert_eq!(parse_value("[]"), ParameterValue::DoubleArray(vec![]));
        assert_eq!(parse_value("{a: 1}"), ParameterValue::String("{a: 1}".into()));
        assert_eq!(parse_value("a: b: c"), ParameterValue::String("a: b: c".into()));
        assert_eq!(parse_value("99999999999999999999"), ParameterValue::String("99999999999999999999".into()));
        match parse_value(".inf") {
            ParameterValue::Double(d) => assert!(d.is_infinite() && d > 0.0),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn floats_print_like_python() {
        assert_eq!(py_float(1000.0), "1000.0");
        assert_eq!(py_float(0.05), "0.05");
        assert_eq!(py_float(1e-6), "1e-06");
        assert_eq!(py_float(-2.5e20), "-2.5e+20");
        assert_eq!(py_float(0.0), "0.0");
        assert_eq!(py_float(f64::NAN), "nan");
        assert_eq!(py_float(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn get_lines() {
        assert_eq!(get_line(&ParameterValue::Double(1000.0)).unwrap(), "Double value is: 1000.0");
        assert_eq!(get_line(&ParameterValue::String("mrac".into())).unwrap(), "String value is: mrac");
        assert_eq!(get_line(&ParameterValue::Boolean(true)).unwrap(), "Boolean value is: True");
        assert_eq!(get_line(&ParameterValue::DoubleArray(vec![1.0, 2.5])).unwrap(), "Double values are: [1.0, 2.5]");
        assert!(get_line(&ParameterValue::NotSet).is_none());
    }
}
