//! The standard ROS 2 command line: `--ros-args -p name:=value --params-file FILE -r from:=to
//! -r __node:=name -r __ns:=/ns --log-level LEVEL [--]`, possibly several `--ros-args` blocks.

use crate::yaml::{parse_param_text, YamlParam};
use crate::Value;
use std::path::PathBuf;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value`, in order.
    pub params: Vec<(String, Value)>,
    /// `--params-file`, in order (applied before `-p`, as rcl does).
    pub params_files: Vec<PathBuf>,
    /// `-r [node:]from:=to` for topic and service names, with the optional node prefix.
    pub remaps: Vec<Remap>,
    /// `-r __node:=name`
    pub node_name: Option<String>,
    /// `-r __ns:=/ns`
    pub namespace: Option<String>,
    /// The last `--log-level` (kept for callers that read one level).
    pub log_level: Option<String>,
    /// Every `--log-level`, in order: `LEVEL` or `logger_name:=LEVEL` (rcl takes several).
    pub log_levels: Vec<String>,
    /// Everything outside the `--ros-args` blocks (the program's own arguments).
    pub rest: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Remap {
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("--ros-args: {0}")]
pub struct RosArgsError(pub String);

fn split_assign(s: &str, what: &str) -> Result<(String, String), RosArgsError> {
    s.split_once(":=")
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .filter(|(a, _)| !a.is_empty())
        .ok_or_else(|| RosArgsError(format!("{what} '{s}' must look like name:=value")))
}

/// Parses a full argument list (without the program name).
pub fn parse_ros_args<I: IntoIterator<Item = String>>(args: I) -> Result<RosArgs, RosArgsError> {
    let mut out = RosArgs::default();
    let mut it = args.into_iter();
    let mut in_ros = false;
    while let Some(arg) = it.next() {
        if !in_ros {
            if arg == "--ros-args" {
                in_ros = true;
            } else {
                out.rest.push(arg);
            }
            continue;
        }
        let mut next = |flag: &str| it.next().ok_or_else(|| RosArgsError(format!("{flag} needs a value")));
        match arg.as_str() {
            "--" => in_ros = false,
            "--ros-args" => {}
            "-p" | "--param" => {
                let (name, text) = split_assign(&next(&arg)?, "parameter")?;
                let value = parse_param_text(&text)
                    .and_then(YamlParam::into_value)
                    .map_err(|e| RosArgsError(format!("-p {name}: {e}")))?;
                out.params.push((name, value));
            }
            "--params-file" => out.params_files.push(PathBuf::from(next(&arg)?)),
            "-r" | "--remap" => {
                let (from, to) = split_assign(&next(&arg)?, "remap")?;
                let (node, from) = match from.split_once(':') {
                    Some((node, from)) if !from.is_empty() => (Some(node.to_string()), from.to_string()),
                    _ => (None, from),
                };
                match from.as_str() {
                    "__node" | "__name" => out.node_name = Some(to),
                    "__ns" => out.namespace = Some(to),
                    _ => out.remaps.push(Remap { node, from, to }),
                }
            }
            "--log-level" => {
                let level = next(&arg)?;
                out.log_levels.push(level.clone());
                out.log_level = Some(level);
            }
            "-e" | "--enclave" | "--log-config-file" => {
                next(&arg)?;
            }
            "--enable-rosout-logs" | "--disable-rosout-logs" | "--enable-stdout-logs"
            | "--disable-stdout-logs" | "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
            other => return Err(RosArgsError(format!("unknown argument '{other}'"))),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn full_command_line() {
        let a = parse_ros_args(args(
            "--verbose --ros-args -p controller:=mrac -p rate_hz:=500 -p poles:=[-1,-2] --params-file p.yaml \
             -r feed/command:=cmd -r __node:=fc2 -r __ns:=/arm1 -r feed_controller:a:=b --log-level debug -- tail",
        ))
        .unwrap();
        assert_eq!(a.rest, vec!["--verbose", "tail"]);
        assert_eq!(a.params[0], ("controller".into(), Value::string("mrac")));
        assert_eq!(a.params[1], ("rate_hz".into(), Value::Integer(500)));
        assert_eq!(a.params[2], ("poles".into(), Value::DoubleArray(vec![-1.0, -2.0].into())));
        assert_eq!(a.params_files, vec![PathBuf::from("p.yaml")]);
        assert_eq!(a.remaps[0], Remap { node: None, from: "feed/command".into(), to: "cmd".into() });
        assert_eq!(a.remaps[1].node.as_deref(), Some("feed_controller"));
        assert_eq!(a.node_name.as_deref(), Some("fc2"));
        assert_eq!(a.namespace.as_deref(), Some("/arm1"));
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        assert_eq!(a.log_levels, vec!["debug".to_string()]);
        let b = parse_ros_args(args("--ros-args --log-level warn --log-level rustdds:=debug")).unwrap();
        assert_eq!(b.log_levels, vec!["warn".to_string(), "rustdds:=debug".to_string()]);
    }

    #[test]
    fn errors_say_what_is_wrong() {
        assert!(parse_ros_args(args("--ros-args -p rate_hz")).unwrap_err().0.contains("name:=value"));
        assert!(parse_ros_args(args("--ros-args -p")).unwrap_err().0.contains("needs a value"));
        assert!(parse_ros_args(args("--ros-args --bogus")).unwrap_err().0.contains("unknown"));
    }
}
