//! ROS 2 name resolution: `~/x` (private), `x` (relative), `/x` (absolute), then remapping, as
//! in rcl. And the one rule that turns a link or joint name into a valid topic token.

/// A remapping rule `from:=to`, optionally only for the node named `node` (`node:from:=to`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Remap {
    pub(crate) node: Option<String>,
    pub(crate) from: String,
    pub(crate) to: String,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Names {
    pub(crate) node: String,
    /// Absolute namespace, `/` or `/a/b`.
    pub(crate) namespace: String,
    remaps: Vec<Remap>,
}

fn valid_token(t: &str) -> bool {
    !t.is_empty()
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !t.starts_with(|c: char| c.is_ascii_digit())
        && !t.contains("__")
}

/// A link or joint name as a ROS name token: every character outside `[A-Za-z0-9_]` becomes
/// `_`, runs of `_` become one, and a leading digit (or an empty result) gets a `_` in front.
/// `link 2.a` → `link_2_a`, `2nd` → `_2nd`.
pub(crate) fn token(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 1);
    for c in s.chars() {
        let c = if c.is_ascii_alphanumeric() || c == '_' {
            c
        } else {
            '_'
        };
        if !(c == '_' && out.ends_with('_')) {
            out.push(c);
        }
    }
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, '_');
    }
    out
}

impl Names {
    pub(crate) fn new(node: &str, namespace: &str, remaps: Vec<Remap>) -> Result<Names, String> {
        if !valid_token(node) {
            return Err(format!(
                "node name '{node}' is not a valid ROS name (letters, digits, single '_', not starting with a digit)"
            ));
        }
        let ns = if namespace.is_empty() {
            "/".to_string()
        } else if namespace.starts_with('/') {
            namespace.to_string()
        } else {
            format!("/{namespace}")
        };
        let ns = if ns.len() > 1 {
            ns.trim_end_matches('/').to_string()
        } else {
            ns
        };
        if ns != "/" && !ns[1..].split('/').all(valid_token) {
            return Err(format!(
                "namespace '{namespace}' is not a valid ROS namespace"
            ));
        }
        Ok(Names {
            node: node.to_string(),
            namespace: ns,
            remaps,
        })
    }

    pub(crate) fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node)
        } else {
            format!("{}/{}", self.namespace, self.node)
        }
    }

    /// The absolute form of `name` (no remapping).
    pub(crate) fn expand(&self, name: &str) -> Result<String, String> {
        let full = if let Some(rest) = name.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified())
        } else if name == "~" {
            self.fully_qualified()
        } else if name.starts_with('/') {
            name.to_string()
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        };
        if full.len() < 2 || !full[1..].split('/').all(valid_token) {
            return Err(format!("'{name}' is not a valid topic name"));
        }
        Ok(full)
    }

    /// `name` expanded, then remapped by the first matching rule (rules expand both sides).
    pub(crate) fn resolve(&self, name: &str) -> Result<String, String> {
        let full = self.expand(name)?;
        for r in &self.remaps {
            if r.node.as_deref().is_some_and(|n| n != self.node) {
                continue;
            }
            if self.expand(&r.from).is_ok_and(|f| f == full) {
                return self
                    .expand(&r.to)
                    .map_err(|e| format!("remap {}:={}: {e}", r.from, r.to));
            }
        }
        Ok(full)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_and_remapping() {
        let n = Names::new("loopdyn", "/", vec![]).unwrap();
        assert_eq!(n.resolve("~/torques").unwrap(), "/loopdyn/torques");
        assert_eq!(n.resolve("joint_states").unwrap(), "/joint_states");
        assert_eq!(n.resolve("/diagnostics").unwrap(), "/diagnostics");
        let r = vec![
            Remap {
                node: None,
                from: "joint_states".into(),
                to: "/arm/js".into(),
            },
            Remap {
                node: Some("other".into()),
                from: "~/torques".into(),
                to: "t".into(),
            },
        ];
        let n = Names::new("dyn", "/robot", r).unwrap();
        assert_eq!(n.resolve("joint_states").unwrap(), "/arm/js");
        assert_eq!(n.resolve("~/torques").unwrap(), "/robot/dyn/torques");
        assert_eq!(
            n.resolve("~/torque_sensitivity/link2/mass").unwrap(),
            "/robot/dyn/torque_sensitivity/link2/mass"
        );
        assert!(Names::new("2bad", "/", vec![]).is_err());
        assert!(n.resolve("bad name").is_err());
    }

    #[test]
    fn tokens() {
        assert_eq!(token("link2"), "link2");
        assert_eq!(token("link 2.a"), "link_2_a");
        assert_eq!(token("2nd--link"), "_2nd_link");
        assert_eq!(token("a__b"), "a_b");
        assert_eq!(token(""), "_");
    }
}
