//! A parser of ROS 2 `.msg` texts (fields, constants, types), enough to check the Rust structs
//! against the .msg files, to build rosbag2 `ros2msg` schemas and to compute type hashes.

use std::collections::{BTreeSet, HashSet};

use thiserror::Error;

use crate::type_name::split_type_name;

/// A primitive (non-nested) field type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    Bool,
    Byte,
    Char,
    Float32,
    Float64,
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    /// `string` or `string<=N` (`bound` = N).
    String { bound: Option<u64> },
    /// `wstring` or `wstring<=N`.
    WString { bound: Option<u64> },
}

impl Primitive {
    fn parse(s: &str) -> Option<Self> {
        use Primitive::*;
        Some(match s {
            "bool" => Bool,
            "byte" => Byte,
            "char" => Char,
            "float32" => Float32,
            "float64" => Float64,
            "int8" => Int8,
            "uint8" => UInt8,
            "int16" => Int16,
            "uint16" => UInt16,
            "int32" => Int32,
            "uint32" => UInt32,
            "int64" => Int64,
            "uint64" => UInt64,
            "string" => String { bound: None },
            "wstring" => WString { bound: None },
            _ => {
                let (base, bound) = s.split_once("<=")?;
                let bound = Some(bound.parse().ok()?);
                match base {
                    "string" => String { bound },
                    "wstring" => WString { bound },
                    _ => return None,
                }
            }
        })
    }

    /// The .msg spelling of the type (e.g. `float64`, `string<=8`).
    pub fn msg_name(&self) -> std::string::String {
        use Primitive::*;
        match self {
            Bool => "bool".into(),
            Byte => "byte".into(),
            Char => "char".into(),
            Float32 => "float32".into(),
            Float64 => "float64".into(),
            Int8 => "int8".into(),
            UInt8 => "uint8".into(),
            Int16 => "int16".into(),
            UInt16 => "uint16".into(),
            Int32 => "int32".into(),
            UInt32 => "uint32".into(),
            Int64 => "int64".into(),
            UInt64 => "uint64".into(),
            String { bound: None } => "string".into(),
            String { bound: Some(n) } => format!("string<={n}"),
            WString { bound: None } => "wstring".into(),
            WString { bound: Some(n) } => format!("wstring<={n}"),
        }
    }
}

/// The element type of a field.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum BaseType {
    Primitive(Primitive),
    /// Another message, fully qualified (`Header` resolves to `std_msgs`, unqualified names to
    /// the message's own package).
    Nested { package: String, name: String },
}

/// Array-ness of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArrayKind {
    Single,
    /// `T[N]`
    Fixed(u64),
    /// `T[<=N]`
    Bounded(u64),
    /// `T[]`
    Unbounded,
}

/// A field's type.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct FieldType {
    pub base: BaseType,
    pub array: ArrayKind,
}

impl FieldType {
    /// Canonical .msg spelling with nested types as `pkg/Type`, e.g. `float64[]`,
    /// `std_msgs/Header`.
    pub fn msg_name(&self) -> String {
        let base = match &self.base {
            BaseType::Primitive(p) => p.msg_name(),
            BaseType::Nested { package, name } => format!("{package}/{name}"),
        };
        match self.array {
            ArrayKind::Single => base,
            ArrayKind::Fixed(n) => format!("{base}[{n}]"),
            ArrayKind::Bounded(n) => format!("{base}[<={n}]"),
            ArrayKind::Unbounded => format!("{base}[]"),
        }
    }
}

/// A field: `TYPE name [default]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub ty: FieldType,
    pub default: Option<String>,
}

/// A constant: `TYPE NAME=value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub ty: Primitive,
    pub value: String,
}

/// A parsed .msg file.
#[derive(Debug, Clone, PartialEq)]
pub struct MsgSpec {
    pub package: String,
    /// `msg`, or `action` for the goal, result and feedback sections of an .action file.
    pub kind: String,
    pub name: String,
    pub fields: Vec<Field>,
    pub constants: Vec<Constant>,
}

/// Errors of .msg parsing and schema building.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SpecError {
    #[error("{type_name} line {line}: {reason}: {text:?}")]
    Syntax { type_name: String, line: usize, text: String, reason: &'static str },
    #[error("{type_name} line {line}: duplicate member {member:?}")]
    Duplicate { type_name: String, line: usize, member: String },
    #[error("bad type name: {0}")]
    TypeName(#[from] crate::type_name::TypeNameError),
    #[error("{type_name} depends on {dependency}, whose definition is unknown")]
    UnknownDependency { type_name: String, dependency: String },
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(f) if f.is_ascii_alphabetic())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Removes a `#` comment that is not inside a quoted string.
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '#') => return &line[..i],
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            _ => {}
        }
    }
    line
}

fn parse_type(package: &str, token: &str) -> Option<FieldType> {
    let (base, array) = match token.strip_suffix(']') {
        Some(head) => {
            let open = head.rfind('[')?;
            let inner = &head[open + 1..];
            let array = if inner.is_empty() {
                ArrayKind::Unbounded
            } else if let Some(n) = inner.strip_prefix("<=") {
                ArrayKind::Bounded(n.parse().ok()?)
            } else {
                ArrayKind::Fixed(inner.parse().ok()?)
            };
            (&head[..open], array)
        }
        None => (token, ArrayKind::Single),
    };
    let base = if let Some(p) = Primitive::parse(base) {
        BaseType::Primitive(p)
    } else if base == "Header" {
        BaseType::Nested { package: "std_msgs".into(), name: "Header".into() }
    } else if base.contains('/') {
        let t = split_type_name(base).ok()?;
        if t.kind != "msg" {
            return None;
        }
        BaseType::Nested { package: t.package.into(), name: t.name.into() }
    } else if is_identifier(base) {
        BaseType::Nested { package: package.into(), name: base.into() }
    } else {
        return None;
    };
    Some(FieldType { base, array })
}

/// Parses a .msg text of type `package/msg/name`.
pub fn parse_msg(package: &str, name: &str, text: &str) -> Result<MsgSpec, SpecError> {
    let type_name = format!("{package}/msg/{name}");
    let mut spec = MsgSpec { package: package.into(), kind: "msg".into(), name: name.into(), fields: vec![], constants: vec![] };
    let mut seen = HashSet::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let err = |reason| SpecError::Syntax { type_name: type_name.clone(), line: line_no, text: raw.into(), reason };
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let (ty_token, rest) = line.split_once(char::is_whitespace).ok_or_else(|| err("expected `TYPE name`"))?;
        let rest = rest.trim();
        let ty = parse_type(package, ty_token).ok_or_else(|| err("unknown or malformed type"))?;
        let member;
        match rest.split_once('=') {
            Some((cname, value)) if is_identifier(cname.trim()) => {
                let BaseType::Primitive(p) = ty.base else { return Err(err("a constant must be of a primitive type")) };
                if ty.array != ArrayKind::Single {
                    return Err(err("a constant cannot be an array"));
                }
                member = cname.trim().to_string();
                spec.constants.push(Constant { name: member.clone(), ty: p, value: value.trim().into() });
            }
            _ => {
                let (fname, default) = match rest.split_once(char::is_whitespace) {
                    Some((n, d)) => (n, Some(d.trim().to_string())),
                    None => (rest, None),
                };
                if !is_identifier(fname) {
                    return Err(err("invalid field name"));
                }
                member = fname.to_string();
                spec.fields.push(Field { name: member.clone(), ty, default });
            }
        }
        if !seen.insert(member.clone()) {
            return Err(SpecError::Duplicate { type_name, line: line_no, member });
        }
    }
    Ok(spec)
}

impl MsgSpec {
    /// Parses the .msg text of `type_name` (`pkg/msg/Type` or `pkg/Type`).
    pub fn parse(type_name: &str, text: &str) -> Result<Self, SpecError> {
        let t = split_type_name(type_name)?;
        let mut spec = parse_msg(t.package, t.name, text)?;
        spec.kind = t.kind.into();
        Ok(spec)
    }

    /// The nested types this message uses directly, as `pkg/Type`, sorted and unique.
    pub fn dependencies(&self) -> BTreeSet<String> {
        self.fields
            .iter()
            .filter_map(|f| match &f.ty.base {
                BaseType::Nested { package, name } => Some(format!("{package}/{name}")),
                BaseType::Primitive(_) => None,
            })
            .collect()
    }

    /// `(name, canonical type)` of each field, in order.
    pub fn field_signature(&self) -> Vec<(String, String)> {
        self.fields.iter().map(|f| (f.name.clone(), f.ty.msg_name())).collect()
    }
}

/// Builds the rosbag2/MCAP `ros2msg` schema of `type_name` from its text `definition`, looking
/// the dependencies' texts up with `lookup` (given `pkg/Type`). Layout as rosbag2's
/// `LocalMessageDefinitionSource`: the type's text; then for each direct dependency (sorted) not
/// seen before: `"\n"`, 80 `=`, `"\nMSG: pkg/Type\n"` and its text with its own dependencies,
/// recursively.
pub fn schema_text(
    type_name: &str,
    definition: &str,
    lookup: impl Fn(&str) -> Option<&'static str>,
) -> Result<String, SpecError> {
    fn append(
        type_name: &str,
        definition: &str,
        lookup: &dyn Fn(&str) -> Option<&'static str>,
        seen: &mut HashSet<String>,
        out: &mut String,
    ) -> Result<(), SpecError> {
        let spec = MsgSpec::parse(type_name, definition)?;
        out.push_str(definition);
        for dep in spec.dependencies() {
            if seen.insert(dep.clone()) {
                let text = lookup(&dep).ok_or_else(|| SpecError::UnknownDependency {
                    type_name: type_name.to_string(),
                    dependency: dep.clone(),
                })?;
                out.push('\n');
                out.push_str(&"=".repeat(80));
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, text, lookup, seen, out)?;
            }
        }
        Ok(())
    }
    let mut out = String::new();
    let mut seen = HashSet::new();
    append(type_name, definition, &lookup, &mut seen, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_fields_constants_arrays_and_defaults() {
        let text = "# c\nuint8 A=10 # doc\nstring<=8 s \"x # y\"\nint32[3] fixed\nfloat64[<=4] b\nHeader h\nOther[] o\npkg/T t\n";
        let s = parse_msg("p", "M", text).unwrap();
        assert_eq!(s.constants, vec![Constant { name: "A".into(), ty: Primitive::UInt8, value: "10".into() }]);
        let sig: Vec<_> = s.field_signature();
        assert_eq!(
            sig,
            [("s", "string<=8"), ("fixed", "int32[3]"), ("b", "float64[<=4]"), ("h", "std_msgs/Header"), ("o", "p/Other[]"), ("t", "pkg/T")]
                .map(|(a, b)| (a.to_string(), b.to_string()))
        );
        assert_eq!(s.fields[0].default.as_deref(), Some("\"x # y\""));
        assert_eq!(s.dependencies().into_iter().collect::<Vec<_>>(), ["p/Other", "pkg/T", "std_msgs/Header"]);
    }

    #[test]
    fn rejects_bad_lines() {
        for bad in ["float64", "flo-at x", "pkg/srv/T x", "float64 9x", "int32[x] a", "uint8[] A=1", "Foo A=1", "int32 a\nint32 a"] {
            assert!(parse_msg("p", "M", bad).is_err(), "{bad:?} accepted");
        }
    }
}
