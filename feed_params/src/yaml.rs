//! ROS 2 params-file YAML: `node_name: {ros__parameters: {...}}` sections (also `/**`, `/ns/node`),
//! nested maps flattened to dotted names as rclcpp does (`friction: {coulomb: 0.2}` is
//! `friction.coulomb`).

use crate::Value;
use serde_yaml_ng::Value as Yaml;
use std::borrow::Cow;
use std::path::Path;

/// A parameter value as ROS 2 reads it from YAML (`ros2 param set`, `-p name:=value`, params files):
/// the one typing of YAML scalars and lists in the workspace. Nodes take the kinds their tables
/// have ([`yaml_to_value`]); feedctl passes every kind on to any ROS node.
#[derive(Debug, Clone, PartialEq)]
pub enum YamlParam {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    BoolArray(Vec<bool>),
    /// A list of numbers (integers included) or the empty list.
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

/// Types one YAML value: `1000` → integer, `1000.0` / `1e3` / `.inf` → double, `true` → bool, text →
/// string, a list of numbers (or `[]`) → double array, of booleans → bool array, of strings → string
/// array. Null, maps, tags, mixed lists and integers beyond i64 are errors saying so.
pub fn yaml_param(y: &Yaml) -> Result<YamlParam, String> {
    let number = |n: &serde_yaml_ng::Number| match (n.as_i64(), n.is_f64()) {
        (Some(i), _) => Ok(YamlParam::Integer(i)),
        (None, true) => Ok(YamlParam::Double(n.as_f64().unwrap_or(f64::NAN))),
        _ => Err(format!("number {n} does not fit a 64-bit parameter")),
    };
    match y {
        Yaml::Bool(b) => Ok(YamlParam::Bool(*b)),
        Yaml::Number(n) => number(n),
        Yaml::String(s) => Ok(YamlParam::String(s.clone())),
        Yaml::Sequence(items) if items.is_empty() => Ok(YamlParam::DoubleArray(Vec::new())),
        Yaml::Sequence(items) => {
            if let Some(b) = items.iter().map(Yaml::as_bool).collect::<Option<Vec<_>>>() {
                Ok(YamlParam::BoolArray(b))
            } else if let Some(d) = items.iter().map(Yaml::as_f64).collect::<Option<Vec<_>>>() {
                Ok(YamlParam::DoubleArray(d))
            } else if let Some(s) = items.iter().map(|v| v.as_str().map(str::to_string)).collect::<Option<Vec<_>>>() {
                Ok(YamlParam::StringArray(s))
            } else {
                Err(format!("a list must hold numbers, booleans or strings, one kind only, found {items:?}"))
            }
        }
        Yaml::Null => Err("a parameter cannot be null".into()),
        other => Err(format!("unsupported parameter value {other:?}")),
    }
}

/// A value typed on a command line (`-p name:=value`, `feedctl param set`): YAML if it parses,
/// else the text itself as a string, as ROS 2's tools read it; then [`yaml_param`].
pub fn parse_param_text(text: &str) -> Result<YamlParam, String> {
    let yaml = serde_yaml_ng::from_str(text).unwrap_or_else(|_| Yaml::String(text.to_string()));
    yaml_param(&yaml)
}

impl YamlParam {
    /// Narrowed to the kinds the feed nodes' tables hold.
    pub fn into_value(self) -> Result<Value, String> {
        Ok(match self {
            YamlParam::Bool(b) => Value::Bool(b),
            YamlParam::Integer(i) => Value::Integer(i),
            YamlParam::Double(d) => Value::Double(d),
            YamlParam::String(s) => Value::string(s),
            YamlParam::DoubleArray(v) => Value::DoubleArray(Cow::Owned(v)),
            YamlParam::BoolArray(_) => return Err("arrays must hold numbers, found a list of booleans".into()),
            YamlParam::StringArray(_) => return Err("arrays must hold numbers, found a list of strings".into()),
        })
    }
}

/// [`yaml_param`], then [`YamlParam::into_value`].
pub fn yaml_to_value(y: &Yaml) -> Result<Value, String> {
    yaml_param(y)?.into_value()
}

fn flatten(prefix: &str, y: &Yaml, out: &mut Vec<(String, Value)>) -> Result<(), String> {
    match y {
        Yaml::Mapping(map) => {
            for (k, v) in map {
                let key = match k {
                    Yaml::String(s) => s.clone(),
                    other => return Err(format!("parameter names must be strings, found {other:?}")),
                };
                let name = if prefix.is_empty() { key } else { format!("{prefix}.{key}") };
                flatten(&name, v, out)?;
            }
            Ok(())
        }
        leaf => {
            let v = yaml_to_value(leaf).map_err(|e| format!("{prefix}: {e}"))?;
            out.push((prefix.to_string(), v));
            Ok(())
        }
    }
}

fn section_matches(key: &str, node: &str, namespace: &str) -> bool {
    let ns = namespace.trim_end_matches('/');
    let fq = format!("{ns}/{node}");
    key == "/**"
        || key == format!("/**/{node}")
        || key == fq
        || key.trim_start_matches('/') == fq.trim_start_matches('/')
        || (ns.is_empty() && key == node)
}

/// The parameters a params file gives the node `node` in `namespace` ("/" for the root), wildcard
/// sections first, then the node's own, in file order (later entries win when applied in order).
pub fn parse_params_yaml(text: &str, node: &str, namespace: &str) -> Result<Vec<(String, Value)>, String> {
    parse_params_yaml_for(text, node, namespace, |_| true)
}

/// As [`parse_params_yaml`], but entries of wildcard sections (`/**`) whose name `known` refuses are
/// dropped: a wildcard section serves every node of a launch, so a name only some nodes have is no
/// error for the others (rclcpp ignores them too). A node's own section stays strict, so a typo in it
/// is still reported.
pub fn parse_params_yaml_for(
    text: &str,
    node: &str,
    namespace: &str,
    known: impl Fn(&str) -> bool,
) -> Result<Vec<(String, Value)>, String> {
    let (mut wildcard, own) = parse_sections(text, node, namespace)?;
    wildcard.retain(|(name, _)| known(name));
    wildcard.extend(own);
    Ok(wildcard)
}

/// `parse_params_yaml_for` on a file, with the file's name in every error.
pub fn load_params_file_for(
    path: &Path,
    node: &str,
    namespace: &str,
    known: impl Fn(&str) -> bool,
) -> Result<Vec<(String, Value)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse_params_yaml_for(&text, node, namespace, known).map_err(|e| format!("{}: {e}", path.display()))
}

type Entries = Vec<(String, Value)>;

fn parse_sections(text: &str, node: &str, namespace: &str) -> Result<(Entries, Entries), String> {
    let doc: Yaml = serde_yaml_ng::from_str(text).map_err(|e| format!("not valid YAML: {e}"))?;
    let Yaml::Mapping(sections) = doc else {
        return Err("a params file is a mapping of node names to {ros__parameters: ...}".into());
    };
    let mut wildcard = Vec::new();
    let mut own = Vec::new();
    for (key, body) in &sections {
        let Yaml::String(key) = key else { continue };
        if !section_matches(key, node, namespace) {
            continue;
        }
        let Some(params) = body.get("ros__parameters") else {
            return Err(format!("section '{key}' has no ros__parameters"));
        };
        let target = if key.starts_with("/**") { &mut wildcard } else { &mut own };
        flatten("", params, target).map_err(|e| format!("section '{key}': {e}"))?;
    }
    Ok((wildcard, own))
}

/// `parse_params_yaml` on a file, with the file's name in every error.
pub fn load_params_file(path: &Path, node: &str, namespace: &str) -> Result<Vec<(String, Value)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse_params_yaml(&text, node, namespace).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
/**:
  ros__parameters:
    rate_hz: 2000
feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: relative_degree_3
    observer.poles: [-200, -200.5]
feed_plant_sim:
  ros__parameters:
    friction: {coulomb: 0.0}
"#;

    #[test]
    fn sections_are_selected_and_flattened() {
        let p = parse_params_yaml(FILE, "feed_controller", "/").unwrap();
        assert_eq!(
            p,
            vec![
                ("rate_hz".to_string(), Value::Integer(2000)),
                ("controller".to_string(), Value::string("mrac")),
                ("mrac.structure".to_string(), Value::string("relative_degree_3")),
                ("observer.poles".to_string(), Value::DoubleArray(vec![-200.0, -200.5].into())),
            ]
        );
        let p = parse_params_yaml(FILE, "feed_plant_sim", "/").unwrap();
        assert_eq!(p[1], ("friction.coulomb".to_string(), Value::Double(0.0)));
    }

    #[test]
    fn namespaced_sections() {
        let f = "/arm1/feed_controller:\n  ros__parameters:\n    rate_hz: 500.0\n";
        assert_eq!(parse_params_yaml(f, "feed_controller", "/arm1").unwrap().len(), 1);
        assert!(parse_params_yaml(f, "feed_controller", "/").unwrap().is_empty());
    }

    #[test]
    fn wildcard_names_a_node_lacks_are_dropped_its_own_are_not() {
        let f = "/**:\n  ros__parameters:\n    use_sim_time: true\n    rate_hz: 500.0\nn:\n  ros__parameters:\n    typo: 1\n";
        let p = parse_params_yaml_for(f, "n", "/", |name| name == "use_sim_time" || name == "typo").unwrap();
        assert_eq!(p.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(), vec!["use_sim_time", "typo"]);
    }

    #[test]
    fn malformed_files_say_why() {
        assert!(parse_params_yaml("[1, 2", "n", "/").unwrap_err().contains("YAML"));
        assert!(parse_params_yaml("n: {x: 1}", "n", "/").unwrap_err().contains("ros__parameters"));
        assert!(parse_params_yaml("n: {ros__parameters: {a: [x]}}", "n", "/").unwrap_err().contains("numbers"));
    }
}
