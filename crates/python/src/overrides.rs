//! Keyword overrides of a preset, mapped generically onto the keys of [`gtd_pipeline::Config`].
//!
//! The config is taken through its serde representation (every field, `null` for an unset
//! option), so a key added to `Config` works here without a change: `grid.voxel_size` by its
//! dotted path, or `voxel_size` by its last component when that names exactly one key.

use gtd_pipeline::Config;
use serde_json::Value;

/// Every key of `config` as a dotted path, leaves only (values that are not tables, including
/// `null` for unset options), in serialisation order.
///
/// ```
/// let config = gtd_pipeline::preset("scenario1").unwrap();
/// let keys = gtd::overrides::keys(&config);
/// assert!(keys.contains(&"grid.voxel_size".to_string()));
/// assert!(keys.contains(&"curvature.peak_distance".to_string())); // unset, still a key
/// ```
pub fn keys(config: &Config) -> Vec<String> {
    let mut out = Vec::new();
    if let Ok(value) = serde_json::to_value(config) {
        collect_leaves(&value, "", &mut out);
    }
    out
}

fn collect_leaves(value: &Value, prefix: &str, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                let path = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                collect_leaves(v, &path, out);
            }
        }
        _ => out.push(prefix.to_string()),
    }
}

/// The dotted path `key` stands for: itself when it is a full path (`grid.voxel_size`, or a
/// top-level key such as `preset`), otherwise the one key whose last component is `key`.
///
/// # Errors
/// A message naming the parameter: unknown (listing the valid keys) or ambiguous (listing the
/// candidates).
///
/// ```
/// let config = gtd_pipeline::preset("scenario4-prescan").unwrap();
/// assert_eq!(gtd::overrides::resolve(&config, "voxel_size").unwrap(), "grid.voxel_size");
/// assert_eq!(gtd::overrides::resolve(&config, "matching.tsv").unwrap(), "matching.tsv");
/// assert!(gtd::overrides::resolve(&config, "voxelsize").is_err());
/// ```
pub fn resolve(config: &Config, key: &str) -> Result<String, String> {
    resolve_in(&keys(config), key)
}

/// [`resolve`] against a list of dotted keys.
pub fn resolve_in(keys: &[String], key: &str) -> Result<String, String> {
    if keys.iter().any(|k| k == key) {
        return Ok(key.to_string());
    }
    if key.contains('.') {
        // A key inside an unset table (`gripper.params.palm_diameter` while `params` is null).
        if let Some(parent) = keys.iter().find(|k| key.starts_with(&format!("{k}."))) {
            return Err(format!(
                "parameter `{key}`: `{parent}` is not set; set it as a whole (a table of all \
                 its keys, or gripper=GripperParams(...) for the gripper)"
            ));
        }
        return Err(unknown(key, keys));
    }
    let matches: Vec<&String> = keys
        .iter()
        .filter(|k| k.rsplit('.').next() == Some(key))
        .collect();
    match matches.as_slice() {
        [one] => Ok((*one).clone()),
        [] => Err(unknown(key, keys)),
        many => Err(format!(
            "parameter `{key}` is ambiguous; use one of {}",
            many.iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

fn unknown(key: &str, keys: &[String]) -> String {
    format!(
        "unknown parameter `{key}`; valid parameters: {}",
        keys.join(", ")
    )
}

/// `config` with each `(key, value)` applied in order (keys as [`resolve`] accepts them), then
/// validated as the CLI validates a config.
///
/// # Errors
/// A message naming the parameter: unknown or ambiguous key, a value of the wrong type, or a
/// value out of range (the message of [`Config::validate`], as the CLI prints it).
///
/// ```
/// use serde_json::json;
/// let base = gtd_pipeline::preset("scenario4-prescan").unwrap();
/// let c = gtd::overrides::apply(base.clone(), &[("voxel_size".into(), json!(0.005))]).unwrap();
/// assert_eq!(c.grid.voxel_size, 0.005);
/// let e = gtd::overrides::apply(base, &[("voxel_size".into(), json!(-1.0))]).unwrap_err();
/// assert_eq!(e, "parameter `grid.voxel_size`: must be a positive length in metres, got -1");
/// ```
pub fn apply(config: Config, overrides: &[(String, Value)]) -> Result<Config, String> {
    let mut config = config;
    for (key, value) in overrides {
        let path = resolve(&config, key)?;
        let mut tree = serde_json::to_value(&config).map_err(|e| format!("config: {e}"))?;
        set_path(&mut tree, &path, value.clone())?;
        config = serde_json::from_value(tree).map_err(|e| format!("parameter `{path}`: {e}"))?;
    }
    config.validate().map_err(|e| e.to_string())?;
    Ok(config)
}

fn set_path(tree: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let mut node = tree;
    for part in path.split('.') {
        node = node
            .get_mut(part)
            .ok_or_else(|| format!("parameter `{path}`: no such key"))?;
    }
    *node = value;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;
    use serde_json::json;

    fn base() -> Config {
        gtd_pipeline::preset("scenario4-prescan").unwrap()
    }

    #[test]
    fn bare_and_dotted_keys_set_the_same_field() {
        let a = apply(base(), &[("h_add".into(), json!(3))]).unwrap();
        let b = apply(base(), &[("gripper.h_add".into(), json!(3))]).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.gripper.h_add, 3);
    }

    #[test]
    fn unset_option_can_be_set_and_cleared() {
        let c = apply(base(), &[("peak_distance".into(), json!(0.02))]).unwrap();
        assert_eq!(c.curvature.peak_distance, Some(0.02));
        let c = apply(c, &[("peak_distance".into(), Value::Null)]).unwrap();
        assert_eq!(c.curvature.peak_distance, None);
    }

    #[test]
    fn enums_and_arrays_take_their_serde_spelling() {
        let c = apply(
            base(),
            &[
                ("mode".into(), json!("up")),
                ("up".into(), json!([0.0, 1.0, 0.0])),
                ("criterion".into(), json!("graspability")),
            ],
        )
        .unwrap();
        assert_eq!(c.orientation.up, [0.0, 1.0, 0.0]);
        assert_eq!(c.curvature.criterion, gtd_pipeline::Criterion::Graspability);
        let e = apply(base(), &[("mode".into(), json!("sideways"))]).unwrap_err();
        assert!(
            e.starts_with("parameter `orientation.mode`: unknown variant"),
            "{e}"
        );
    }

    #[test]
    fn unknown_ambiguous_and_mistyped_keys_are_named() {
        let e = apply(base(), &[("voxelsize".into(), json!(1))]).unwrap_err();
        assert!(
            e.starts_with("unknown parameter `voxelsize`; valid parameters: curvature."),
            "{e}"
        );
        assert!(e.contains(", grid.voxel_size, "), "{e}");
        // A top-level key wins over a leaf of the same name; two leaves are ambiguous.
        assert_eq!(resolve(&base(), "preset").unwrap(), "preset");
        let keys: Vec<String> = ["a.size", "b.size", "b.other"].map(String::from).to_vec();
        let e = resolve_in(&keys, "size").unwrap_err();
        assert_eq!(
            e,
            "parameter `size` is ambiguous; use one of `a.size`, `b.size`"
        );
        assert_eq!(resolve_in(&keys, "other").unwrap(), "b.other");
        let e = apply(base(), &[("tsv".into(), json!("many"))]).unwrap_err();
        assert!(
            e.starts_with("parameter `matching.tsv`: invalid type"),
            "{e}"
        );
        let e = apply(
            base(),
            &[("gripper.params.palm_diameter".into(), json!(80))],
        )
        .unwrap_err();
        assert!(e.contains("`gripper.params` is not set"), "{e}");
    }

    #[test]
    fn gripper_params_as_a_table() {
        let params = serde_json::to_value(gtd_mask::GripperParams::hubrobo()).unwrap();
        let c = apply(base(), &[("gripper.params".into(), params)]).unwrap();
        assert_eq!(
            c.gripper_params().unwrap(),
            gtd_mask::GripperParams::hubrobo()
        );
        let c = apply(c, &[("gripper.params.palm_diameter".into(), json!(40))]).unwrap();
        assert_eq!(c.gripper_params().unwrap().palm_diameter, 40.0);
    }

    proptest! {
        /// Setting any key to the value it already has changes nothing, for every preset.
        #[test]
        fn identity_override_is_a_no_op(preset in 0..gtd_pipeline::PRESET_NAMES.len(), pick in any::<prop::sample::Index>()) {
            let config = gtd_pipeline::preset(gtd_pipeline::PRESET_NAMES[preset]).unwrap();
            let keys = keys(&config);
            let key = pick.get(&keys).clone();
            let tree = serde_json::to_value(&config).unwrap();
            let value = key.split('.').fold(&tree, |node, part| &node[part]).clone();
            prop_assert_eq!(apply(config.clone(), &[(key, value)]).unwrap(), config);
        }

        /// A bare key resolves to its own path, to the top-level key of that name, or is refused
        /// as ambiguous.
        #[test]
        fn bare_key_resolves_to_its_own_leaf(pick in any::<prop::sample::Index>()) {
            let config = base();
            let keys = keys(&config);
            let key = pick.get(&keys);
            let leaf = key.rsplit('.').next().unwrap();
            match resolve(&config, leaf) {
                Ok(path) => prop_assert!(&path == key || path == leaf, "{} -> {}", leaf, path),
                Err(e) => {
                    let quoted = format!("`{}`", key);
                    prop_assert!(e.contains("ambiguous") && e.contains(&quoted), "{}", e);
                }
            }
        }

        /// A voxel size override is either applied exactly or refused naming the parameter.
        #[test]
        fn voxel_size_applied_or_refused(v in -1.0f64..1.0) {
            match apply(base(), &[("voxel_size".into(), json!(v))]) {
                Ok(c) => prop_assert_eq!(c.grid.voxel_size, v),
                Err(e) => prop_assert!(e.starts_with("parameter `grid.voxel_size`")),
            }
        }
    }
}
