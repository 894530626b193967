//! Node identity and topic/service name resolution as rcl does it: expansion of relative and `~`
//! names against the node's namespace, then the first matching `-r from:=to` rule.

use crate::error::NameError;

/// One `-r [node:]from:=to` rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Remap {
    /// Only for the node of this name, if given.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// The node's final name and namespace (after `__node:=` / `__ns:=`) and its remap rules.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeIdentity {
    name: String,
    namespace: String,
    remaps: Vec<Remap>,
}

fn check_token(token: &str, whole: &str) -> Result<(), NameError> {
    let bad = |why: &str| NameError(format!("'{whole}' is not a valid ROS name: {why}"));
    if token.is_empty() {
        return Err(bad("empty token (repeated or trailing '/')"));
    }
    if token.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(bad("a token must not start with a digit"));
    }
    if let Some(c) = token.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(bad(&format!("character '{c}' is not allowed")));
    }
    if token.contains("__") {
        return Err(bad("repeated underscores are not allowed"));
    }
    Ok(())
}

/// Checks a fully qualified name ("/a/b").
fn check_fully_qualified(name: &str) -> Result<(), NameError> {
    let rest = name
        .strip_prefix('/')
        .ok_or_else(|| NameError(format!("'{name}' is not fully qualified")))?;
    rest.split('/').try_for_each(|t| check_token(t, name))
}

impl NodeIdentity {
    /// `namespace` may be given without its leading '/' (it is added) and with a trailing '/'
    /// (it is removed); "" and "/" are the root namespace.
    pub fn new(name: &str, namespace: &str, remaps: Vec<Remap>) -> Result<NodeIdentity, NameError> {
        check_token(name, name).map_err(|e| NameError(format!("node name: {}", e.0)))?;
        let trimmed = namespace.trim_end_matches('/').trim_start_matches('/');
        let namespace = format!("/{trimmed}");
        if namespace != "/" {
            check_fully_qualified(&namespace).map_err(|e| NameError(format!("namespace: {}", e.0)))?;
        }
        Ok(NodeIdentity { name: name.to_string(), namespace, remaps })
    }

    pub fn name(&self) -> &str {
        &self.name
    }
    /// "/" or "/a/b" (no trailing slash).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }
    /// "/node" or "/a/b/node".
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }
    /// The logger name rcl uses: the namespace and name joined with dots, no leading dot.
    pub fn logger_name(&self) -> String {
        self.fully_qualified_name().trim_start_matches('/').replace('/', ".")
    }

    /// Expands a topic or service name to its fully qualified form without remapping:
    /// `x` → `/ns/x`, `/x` stays, `~/x` → `/ns/node/x`, `{node}` and `{ns}` are substituted.
    pub fn expand(&self, name: &str) -> Result<String, NameError> {
        if name.is_empty() {
            return Err(NameError("a topic name must not be empty".into()));
        }
        let ns_part = if self.namespace == "/" { "" } else { self.namespace.as_str() };
        let substituted = name
            .replace("{node}", &self.name)
            .replace("{namespace}", ns_part.trim_start_matches('/'))
            .replace("{ns}", ns_part.trim_start_matches('/'));
        let expanded = if substituted == "~" {
            self.fully_qualified_name()
        } else if let Some(rest) = substituted.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified_name())
        } else if substituted.starts_with('/') {
            substituted
        } else {
            format!("{ns_part}/{substituted}")
        };
        if expanded.contains('~') || expanded.contains('{') || expanded.contains('}') {
            return Err(NameError(format!(
                "'{name}': '~' is only allowed at the start ('~' or '~/...'), and only {{node}} and {{ns}} substitute"
            )));
        }
        check_fully_qualified(&expanded)?;
        Ok(expanded)
    }

    /// Expands `name`, then applies the first `-r from:=to` rule whose expanded `from` equals it
    /// (rules with a node prefix only apply when it is this node's name).
    pub fn resolve(&self, name: &str) -> Result<String, NameError> {
        let expanded = self.expand(name)?;
        for rule in &self.remaps {
            if rule.node.as_deref().is_some_and(|n| n != self.name) {
                continue;
            }
            let from = self
                .expand(&rule.from)
                .map_err(|e| NameError(format!("remap rule {}:={}: {}", rule.from, rule.to, e.0)))?;
            if from == expanded {
                return self
                    .expand(&rule.to)
                    .map_err(|e| NameError(format!("remap rule {}:={}: {}", rule.from, rule.to, e.0)));
            }
        }
        Ok(expanded)
    }

    /// `resolve`, as the crate's `Name` type.
    pub fn resolve_name(&self, name: &str) -> Result<ros2_client::Name, NameError> {
        let full = self.resolve(name)?;
        ros2_client::Name::parse(&full).map_err(|e| NameError(format!("'{full}': {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(node: Option<&str>, from: &str, to: &str) -> Remap {
        Remap { node: node.map(String::from), from: from.into(), to: to.into() }
    }

    #[test]
    fn expansion_in_root_and_namespace() {
        let root = NodeIdentity::new("feed_controller", "/", vec![]).unwrap();
        assert_eq!(root.resolve("feed/command").unwrap(), "/feed/command");
        assert_eq!(root.resolve("/clock").unwrap(), "/clock");
        assert_eq!(root.resolve("~/state").unwrap(), "/feed_controller/state");
        let ns = NodeIdentity::new("feed_controller", "arm1/", vec![]).unwrap();
        assert_eq!(ns.namespace(), "/arm1");
        assert_eq!(ns.resolve("feed/command").unwrap(), "/arm1/feed/command");
        assert_eq!(ns.resolve("~").unwrap(), "/arm1/feed_controller");
        assert_eq!(ns.resolve("{node}/x").unwrap(), "/arm1/feed_controller/x");
        assert_eq!(ns.logger_name(), "arm1.feed_controller");
    }

    #[test]
    fn first_matching_remap_wins_and_node_prefixes_filter() {
        let id = NodeIdentity::new(
            "fc",
            "/arm1",
            vec![
                remap(Some("other"), "feed/command", "/nope"),
                remap(None, "feed/command", "cmd"),
                remap(None, "/arm1/feed/command", "/second"),
                remap(Some("fc"), "/abs", "~/private"),
            ],
        )
        .unwrap();
        assert_eq!(id.resolve("feed/command").unwrap(), "/arm1/cmd");
        assert_eq!(id.resolve("/arm1/feed/command").unwrap(), "/arm1/cmd");
        assert_eq!(id.resolve("/abs").unwrap(), "/arm1/fc/private");
        assert_eq!(id.resolve("feed/setpoint").unwrap(), "/arm1/feed/setpoint");
    }

    #[test]
    fn bad_names_say_why() {
        assert!(NodeIdentity::new("9node", "/", vec![]).unwrap_err().0.contains("digit"));
        assert!(NodeIdentity::new("node", "/a//b", vec![]).unwrap_err().0.contains("namespace"));
        let id = NodeIdentity::new("n", "/", vec![]).unwrap();
        assert!(id.resolve("a//b").unwrap_err().0.contains("empty token"));
        assert!(id.resolve("a/b/").unwrap_err().0.contains("empty token"));
        assert!(id.resolve("a-b").unwrap_err().0.contains("'-'"));
        assert!(id.resolve("a~").is_err());
        assert!(id.resolve("").is_err());
    }
}
