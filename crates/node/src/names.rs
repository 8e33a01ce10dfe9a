//! ROS 2 names on DDS: topic names expanded as `rcl` does (`~` is the node, relative names
//! are under the namespace), mapped to DDS topic names (`rt/` prefix), and ROS type names
//! mapped to the DDS type names `rmw` implementations register
//! (`sensor_msgs/msg/PointCloud2` → `sensor_msgs::msg::dds_::PointCloud2_`).

use crate::NodeError;

fn bad(what: &str, name: &str, message: &str) -> NodeError {
    NodeError::Name {
        what: what.to_string(),
        name: name.to_string(),
        message: message.to_string(),
    }
}

/// Checks one token of a name: `[A-Za-z_][A-Za-z0-9_]*`.
fn check_token(what: &str, full: &str, token: &str) -> Result<(), NodeError> {
    let mut chars = token.chars();
    match chars.next() {
        None => {
            return Err(bad(
                what,
                full,
                "has an empty token (`//` or a trailing `/`)",
            ))
        }
        Some(c) if c.is_ascii_digit() => {
            return Err(bad(what, full, "has a token starting with a digit"))
        }
        _ => {}
    }
    if token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        Ok(())
    } else {
        Err(bad(
            what,
            full,
            "may contain only letters, digits, `_` and `/` separators",
        ))
    }
}

/// Checks a node name (one token).
pub fn check_node_name(name: &str) -> Result<(), NodeError> {
    check_token("node name", name, name)
}

/// Checks a namespace: `/`, or absolute tokens without a trailing `/`.
pub fn check_namespace(ns: &str) -> Result<(), NodeError> {
    if ns == "/" {
        return Ok(());
    }
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(bad("namespace", ns, "must start with `/`"));
    };
    rest.split('/')
        .try_for_each(|t| check_token("namespace", ns, t))
}

/// The fully qualified name of the topic `name` of node `node` in namespace `ns`:
/// `~` and `~/x` are under the node (`/ns/node/x`), `x` under the namespace, `/x` as is.
pub fn expand_topic(name: &str, node: &str, ns: &str) -> Result<String, NodeError> {
    check_node_name(node)?;
    check_namespace(ns)?;
    let ns_prefix = if ns == "/" { "" } else { ns };
    let full = if name == "~" {
        format!("{ns_prefix}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns_prefix}/{node}/{rest}")
    } else if name.starts_with('/') {
        name.to_string()
    } else if name.is_empty() {
        return Err(bad("topic name", name, "is empty"));
    } else {
        format!("{ns_prefix}/{name}")
    };
    full.strip_prefix('/')
        .unwrap_or(&full)
        .split('/')
        .try_for_each(|t| check_token("topic name", name, t))?;
    Ok(full)
}

/// The DDS topic name of a fully qualified ROS topic name (`/points` → `rt/points`).
pub fn dds_topic(full_name: &str) -> String {
    format!("rt{full_name}")
}

/// The DDS type name of a ROS type name `pkg/msg/Type` (`pkg::msg::dds_::Type_`).
pub fn dds_type_name(ros_type: &str) -> Result<String, NodeError> {
    let parts: Vec<&str> = ros_type.split('/').collect();
    match parts.as_slice() {
        [pkg, kind, ty] => {
            for t in [pkg, kind, ty] {
                check_token("type name", ros_type, t)?;
            }
            Ok(format!("{pkg}::{kind}::dds_::{ty}_"))
        }
        _ => Err(bad("type name", ros_type, "must be `package/msg/Type`")),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn expansion_follows_rcl() {
        assert_eq!(
            expand_topic("~/targets", "gtd", "/").unwrap(),
            "/gtd/targets"
        );
        assert_eq!(
            expand_topic("~/targets", "gtd", "/robot").unwrap(),
            "/robot/gtd/targets"
        );
        assert_eq!(expand_topic("~", "gtd", "/a/b").unwrap(), "/a/b/gtd");
        assert_eq!(expand_topic("points", "gtd", "/r").unwrap(), "/r/points");
        assert_eq!(expand_topic("/tf", "gtd", "/r").unwrap(), "/tf");
        assert_eq!(dds_topic("/gtd/targets"), "rt/gtd/targets");
    }

    #[test]
    fn bad_names_are_refused_with_the_name() {
        for (name, node, ns) in [
            ("", "gtd", "/"),
            ("/a//b", "gtd", "/"),
            ("/a/", "gtd", "/"),
            ("/1a", "gtd", "/"),
            ("/a-b", "gtd", "/"),
            ("x", "g-td", "/"),
            ("x", "gtd", "r"),
            ("x", "gtd", "/r/"),
        ] {
            let e = expand_topic(name, node, ns).unwrap_err().to_string();
            assert!(
                e.contains(name) || e.contains(node) || e.contains(ns),
                "{e}"
            );
        }
    }

    #[test]
    fn type_names_are_the_rmw_ones() {
        assert_eq!(
            dds_type_name("sensor_msgs/msg/PointCloud2").unwrap(),
            "sensor_msgs::msg::dds_::PointCloud2_"
        );
        assert_eq!(
            dds_type_name(gtd_ros::msg::type_name::TF_MESSAGE).unwrap(),
            "tf2_msgs::msg::dds_::TFMessage_"
        );
        assert!(dds_type_name("sensor_msgs/PointCloud2").is_err());
    }

    proptest! {
        /// Every expanded name is absolute, valid, ends with the given relative name, and
        /// `~` names sit under the node.
        #[test]
        fn expanded_names_are_absolute_and_valid(
            tokens in proptest::collection::vec("[a-z_][a-z0-9_]{0,6}", 1..4),
            ns_tokens in proptest::collection::vec("[a-z_][a-z0-9_]{0,6}", 0..3),
            node in "[a-z_][a-z0-9_]{0,6}",
            private in any::<bool>(),
        ) {
            let rel = tokens.join("/");
            let ns = format!("/{}", ns_tokens.join("/"));
            let name = if private { format!("~/{rel}") } else { rel.clone() };
            let full = expand_topic(&name, &node, &ns).unwrap();
            prop_assert!(full.starts_with('/'));
            let suffix = format!("/{rel}");
            prop_assert!(full.ends_with(&suffix));
            if private {
                let under_node = format!("/{node}/");
                prop_assert!(full.contains(&under_node));
            }
            // Expanding a fully qualified name is the identity.
            prop_assert_eq!(expand_topic(&full, &node, &ns).unwrap(), full.clone());
            prop_assert_eq!(dds_topic(&full), format!("rt{full}"));
        }
    }
}
