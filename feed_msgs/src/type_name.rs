//! ROS type names: `pkg/msg/Type` (and the short `pkg/Type` of .msg files and ros2msg schemas).

use thiserror::Error;

/// A type name split into its parts. `kind` is `msg`, `srv` or `action` (`msg` when the short
/// form `pkg/Type` was given).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TypeName<'a> {
    pub package: &'a str,
    pub kind: &'a str,
    pub name: &'a str,
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TypeNameError {
    #[error("type name {0:?} is not of the form pkg/msg/Type or pkg/Type")]
    Malformed(String),
    #[error("type name {name:?}: {part:?} is not a valid name (letters, digits, '_', not starting with a digit)")]
    BadPart { name: String, part: String },
}

fn valid_part(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(f) if f.is_ascii_alphabetic())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Splits `pkg/msg/Type` or `pkg/Type` (the latter meaning `pkg/msg/Type`).
pub fn split_type_name(name: &str) -> Result<TypeName<'_>, TypeNameError> {
    let parts: Vec<&str> = name.split('/').collect();
    let t = match parts.as_slice() {
        [p, n] => TypeName { package: p, kind: "msg", name: n },
        [p, k, n] => TypeName { package: p, kind: k, name: n },
        _ => return Err(TypeNameError::Malformed(name.to_string())),
    };
    for part in [t.package, t.kind, t.name] {
        if !valid_part(part) {
            return Err(TypeNameError::BadPart { name: name.to_string(), part: part.to_string() });
        }
    }
    Ok(t)
}

impl TypeName<'_> {
    /// `pkg/msg/Type`.
    pub fn full(&self) -> String {
        format!("{}/{}/{}", self.package, self.kind, self.name)
    }
    /// `pkg/Type`, as in `MSG:` lines of ros2msg schemas.
    pub fn short(&self) -> String {
        format!("{}/{}", self.package, self.name)
    }
    /// The DDS type name, `pkg::msg::dds_::Type_`.
    pub fn dds_type_name(&self) -> String {
        format!("{}::{}::dds_::{}_", self.package, self.kind, self.name)
    }
    /// Same package, kind and name.
    pub fn same_type(&self, other: &TypeName<'_>) -> bool {
        self == other
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_long_and_short_forms() {
        let t = split_type_name("feed_msgs/msg/DriveCommand").unwrap();
        assert_eq!((t.package, t.kind, t.name), ("feed_msgs", "msg", "DriveCommand"));
        assert_eq!(t.short(), "feed_msgs/DriveCommand");
        assert_eq!(t.dds_type_name(), "feed_msgs::msg::dds_::DriveCommand_");
        let s = split_type_name("std_msgs/Header").unwrap();
        assert_eq!(s.full(), "std_msgs/msg/Header");
    }

    #[test]
    fn rejects_malformed_names() {
        assert!(matches!(split_type_name("DriveCommand"), Err(TypeNameError::Malformed(_))));
        assert!(matches!(split_type_name("a/b/c/d"), Err(TypeNameError::Malformed(_))));
        assert!(matches!(split_type_name("pkg//T"), Err(TypeNameError::BadPart { .. })));
        assert!(matches!(split_type_name("pkg/msg/9T"), Err(TypeNameError::BadPart { .. })));
    }
}
