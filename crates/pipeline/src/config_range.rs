//! The constraint of every config key that has one, in one table ([`CONFIG_CONSTRAINTS`]): for
//! a numeric key the closed range of the values a config accepts, and the constraint in words.
//!
//! [`Config::validate`](crate::Config::validate) checks the scalar keys of the config against
//! these ranges (the table is the bound, not a copy of it); the gripper geometry
//! (`gripper.params.*`) is checked by the mask stage's own validation, which the tests below hold
//! the table to: every value at an end of a range is accepted by a config, every value just
//! outside is refused. ROS 2 parameter descriptors (`gtd node`, `ros2 param describe`) are made
//! from it.
//!
//! The ranges are closed, as `rcl_interfaces/msg/FloatingPointRange` is: an open bound such as
//! `> 0` is given as the nearest closed one ([`POSITIVE`], the smallest positive double), and
//! the words say `> 0`. A key without an upper bound ends at the largest value of its type
//! (`f64::MAX`, `i64::MAX`); a double must be finite in any case.

use std::fmt;

/// The smallest positive double (`5e-324`, `f64::from_bits(1)`): the closed lower bound that
/// stands for `> 0`.
pub const POSITIVE: f64 = 5e-324;

/// The largest double below 90: the closed upper bound that stands for `< 90` (degrees).
const BELOW_90: f64 = 89.999_999_999_999_99;

/// The largest double below [`BELOW_90`]: a closing angle must be below the opening angle,
/// which is below 90°.
const TWO_BELOW_90: f64 = 89.999_999_999_999_97;

/// The second smallest positive double: an opening angle must exceed the closing angle, which
/// is `> 0`.
const TWO_POSITIVE: f64 = 1e-323;

/// The closed range of a numeric key's valid values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyRange {
    /// A double in `from..=to` (finite: `to = f64::MAX` is no upper bound).
    Float {
        /// Lower bound, included.
        from: f64,
        /// Upper bound, included.
        to: f64,
    },
    /// An integer in `from..=to` (`to = i64::MAX`: no upper bound but the parameter type's; a
    /// larger unsigned value of the config, which a TOML file cannot hold, is not refused).
    Integer {
        /// Lower bound, included.
        from: i64,
        /// Upper bound, included.
        to: i64,
    },
}

impl KeyRange {
    /// Whether the double `v` is in the range (never for an integer range, NaN or ±∞).
    pub fn contains_float(&self, v: f64) -> bool {
        match *self {
            KeyRange::Float { from, to } => v.is_finite() && from <= v && v <= to,
            KeyRange::Integer { .. } => false,
        }
    }

    /// Whether the integer `v` is in the range (never for a double range).
    pub fn contains_integer(&self, v: i128) -> bool {
        match *self {
            KeyRange::Integer { from, to } => {
                i128::from(from) <= v && (to == i64::MAX || v <= i128::from(to))
            }
            KeyRange::Float { .. } => false,
        }
    }
}

/// A bound as a person reads it: `0.01`, `5e-324`, `1.7976931348623157e308`.
fn bound(v: f64) -> String {
    if v == 0.0 || (1e-6..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl fmt::Display for KeyRange {
    /// `[from, to]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            KeyRange::Float { from, to } => write!(f, "[{}, {}]", bound(from), bound(to)),
            KeyRange::Integer { from, to } => write!(f, "[{from}, {to}]"),
        }
    }
}

/// One key's constraint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyConstraint {
    /// Dotted key, as in [`CONFIG_KEYS`](crate::CONFIG_KEYS).
    pub key: &'static str,
    /// The closed range of its values (numeric keys with a bound; none for a key whose only
    /// constraint is to be finite, or one that is not a number).
    pub range: Option<KeyRange>,
    /// The constraint in words: the open bound a range stands for, and what a range cannot
    /// say (a constraint between keys, a choice of names).
    pub text: &'static str,
}

const fn float(key: &'static str, from: f64, to: f64, text: &'static str) -> KeyConstraint {
    KeyConstraint {
        key,
        range: Some(KeyRange::Float { from, to }),
        text,
    }
}

const fn integer(key: &'static str, from: i64, to: i64, text: &'static str) -> KeyConstraint {
    KeyConstraint {
        key,
        range: Some(KeyRange::Integer { from, to }),
        text,
    }
}

const fn words(key: &'static str, text: &'static str) -> KeyConstraint {
    KeyConstraint {
        key,
        range: None,
        text,
    }
}

const LENGTH_MM: &str = "> 0 [mm]";
const LENGTH_M: &str = "> 0 [m]";

/// Every config key with a constraint, in [`CONFIG_KEYS`](crate::CONFIG_KEYS)' order. Every
/// numeric key is listed (with `range: None` where it has no bound); a boolean key has no
/// constraint.
pub const CONFIG_CONSTRAINTS: &[KeyConstraint] = &[
    words("method", "one of \"gtd\", \"thesis\""),
    words(
        "gripper.preset",
        "one of \"scar-e\", \"hubrobo\", \"limbero\"",
    ),
    words("gripper.model", "one of \"thesis\", \"cylindrical\""),
    integer("gripper.h_add", 0, 4096, "0 to 4096 [voxels]"),
    float(
        "gripper.params.palm_diameter",
        POSITIVE,
        f64::MAX,
        "> 0 [mm], and less than the mask side (finger_joint_diameter / 2 + finger_length + spine_length) · 2",
    ),
    float(
        "gripper.params.finger_joint_diameter",
        POSITIVE,
        f64::MAX,
        LENGTH_MM,
    ),
    float("gripper.params.finger_length", POSITIVE, f64::MAX, LENGTH_MM),
    float("gripper.params.spine_length", POSITIVE, f64::MAX, LENGTH_MM),
    float("gripper.params.spine_depth", POSITIVE, f64::MAX, LENGTH_MM),
    float(
        "gripper.params.opening_angle_deg",
        TWO_POSITIVE,
        BELOW_90,
        "< 90 [deg], and greater than closing_angle_deg (> 0)",
    ),
    float(
        "gripper.params.closing_angle_deg",
        POSITIVE,
        TWO_BELOW_90,
        "> 0 [deg], and less than opening_angle_deg (< 90)",
    ),
    float(
        "gripper.params.opening_spine_radius",
        POSITIVE,
        f64::MAX,
        LENGTH_MM,
    ),
    float(
        "gripper.params.opening_spine_depth",
        POSITIVE,
        f64::MAX,
        LENGTH_MM,
    ),
    float("gripper.params.grasp_height", POSITIVE, f64::MAX, LENGTH_MM),
    float(
        "grid.voxel_size",
        POSITIVE,
        f64::MAX,
        "> 0 [m]; the gripper's mask must fit in voxels of this size (checked when the pipeline is built)",
    ),
    integer("grid.cell_budget", 1, i64::MAX, ">= 1 [cells]"),
    integer(
        "matching.tsv",
        0,
        u32::MAX as i64,
        "0 to 4294967295 [voxels]",
    ),
    float(
        "matching.graspability_threshold",
        0.0,
        1.0,
        "0 to 1",
    ),
    words("matching.ground_threshold", "finite [m]"),
    float("preprocess.interp_spacing", POSITIVE, f64::MAX, LENGTH_M),
    float("preprocess.interp_max_edge", POSITIVE, f64::MAX, LENGTH_M),
    float("preprocess.interp_max_gap", POSITIVE, f64::MAX, LENGTH_M),
    words(
        "orientation.mode",
        "one of \"auto\", \"viewpoint\", \"up\"",
    ),
    words("orientation.viewpoint", "three finite numbers [m]"),
    words("orientation.up", "three finite numbers, not all zero"),
    words("orientation.kind", "one of \"auto\", \"world\", \"sensor\""),
    float("ground.clearance", POSITIVE, f64::MAX, LENGTH_M),
    float(
        "ground.cell",
        POSITIVE,
        f64::MAX,
        "> 0 [m]; ground.window / ground.cell at most 10^6 (method gtd: checked when a frame is detected)",
    ),
    float("ground.radius", POSITIVE, f64::MAX, LENGTH_M),
    float(
        "ground.window",
        POSITIVE,
        f64::MAX,
        "> 0 [m]; ground.window / ground.cell at most 10^6 (method gtd: checked when a frame is detected)",
    ),
    float("curvature.radius", POSITIVE, f64::MAX, LENGTH_M),
    integer("curvature.min_neighbors", 0, i64::MAX, ">= 0 [points]"),
    float("curvature.k_min", 0.0, f64::MAX, ">= 0 [1/m²]"),
    float("curvature.peak_distance", POSITIVE, f64::MAX, LENGTH_M),
    float(
        "curvature.cluster_tolerance",
        POSITIVE,
        f64::MAX,
        LENGTH_M,
    ),
    words(
        "curvature.criterion",
        "one of \"combined\", \"graspability\"",
    ),
    words("curvature.scope", "one of \"all\", \"candidates\""),
];

/// The constraint of config key `key` (dotted), if it has one.
///
/// ```
/// use gtd_pipeline::{key_constraint, KeyRange};
/// let c = key_constraint("matching.graspability_threshold").unwrap();
/// assert_eq!(c.range, Some(KeyRange::Float { from: 0.0, to: 1.0 }));
/// assert!(key_constraint("preprocess.downsample").is_none());
/// ```
pub fn key_constraint(key: &str) -> Option<&'static KeyConstraint> {
    CONFIG_CONSTRAINTS.iter().find(|c| c.key == key)
}

/// The range of config key `key`, if it has one.
pub fn key_range(key: &str) -> Option<KeyRange> {
    key_constraint(key).and_then(|c| c.range)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::{preset, Config, CONFIG_KEYS};

    /// The next double above `v` (finite `v`; `f64::MAX` gives +∞).
    fn next_up(v: f64) -> f64 {
        if v == 0.0 {
            POSITIVE
        } else if v > 0.0 {
            f64::from_bits(v.to_bits() + 1)
        } else {
            f64::from_bits(v.to_bits() - 1)
        }
    }

    /// The next double below `v`.
    fn next_down(v: f64) -> f64 {
        -next_up(-v)
    }

    #[test]
    fn the_open_bounds_are_their_nearest_closed_ones() {
        assert_eq!(POSITIVE, f64::from_bits(1));
        assert_eq!(TWO_POSITIVE, next_up(POSITIVE));
        assert_eq!(BELOW_90, next_down(90.0));
        assert_eq!(TWO_BELOW_90, next_down(BELOW_90));
        assert_eq!(next_down(0.0), -POSITIVE);
        assert_eq!(next_up(f64::MAX), f64::INFINITY);
    }

    /// A config with every optional key set (every key is in its TOML tree).
    fn everything_set() -> toml::Value {
        let mut c = preset("scenario4-prescan").unwrap();
        c.gripper.params = Some(gtd_mask::GripperParams::scar_e());
        c.preprocess.interp_spacing = Some(0.004);
        c.preprocess.interp_max_edge = Some(0.5);
        c.preprocess.interp_max_gap = Some(0.03);
        c.ground.clearance = Some(0.02);
        c.ground.cell = Some(0.03);
        c.curvature.radius = Some(0.05);
        c.curvature.peak_distance = Some(0.01);
        c.curvature.cluster_tolerance = Some(0.06);
        toml::Value::try_from(&c).unwrap()
    }

    fn set(tree: &mut toml::Value, key: &str, value: toml::Value) {
        let mut node = tree;
        let mut parts = key.split('.').peekable();
        while let Some(part) = parts.next() {
            let table = node.as_table_mut().unwrap();
            if parts.peek().is_none() {
                assert!(
                    table.insert(part.into(), value).is_some(),
                    "{key} not in the tree"
                );
                return;
            }
            node = table.get_mut(part).unwrap();
        }
    }

    /// Whether a config file accepts `key = value` over `tree` (read as a config, validated).
    fn accepts(tree: &toml::Value, key: &str, value: toml::Value) -> Result<(), String> {
        let mut tree = tree.clone();
        set(&mut tree, key, value);
        let config: Config = tree.try_into().map_err(|e| e.to_string())?;
        config.validate().map_err(|e| e.to_string())
    }

    /// The other keys a key's extremes need (a constraint between keys), at their most
    /// permissive values.
    fn partners(key: &str) -> &'static [(&'static str, f64)] {
        match key {
            "gripper.params.opening_angle_deg" => &[("gripper.params.closing_angle_deg", POSITIVE)],
            "gripper.params.closing_angle_deg" => &[("gripper.params.opening_angle_deg", BELOW_90)],
            // The mask side overflows to +∞: any palm is less.
            "gripper.params.palm_diameter" => &[("gripper.params.finger_length", f64::MAX)],
            _ => &[],
        }
    }

    /// Whether `range` holds the TOML number `v`.
    fn holds(range: KeyRange, v: &toml::Value) -> bool {
        match v {
            toml::Value::Float(f) => range.contains_float(*f),
            toml::Value::Integer(i) => range.contains_integer(i128::from(*i)),
            _ => false,
        }
    }

    #[test]
    fn every_range_is_what_a_config_accepts() {
        use toml::Value as V;
        let base = everything_set();
        let mut checked = 0;
        for c in CONFIG_CONSTRAINTS {
            let Some(range) = c.range else { continue };
            let mut tree = base.clone();
            for &(k, v) in partners(c.key) {
                set(&mut tree, k, V::Float(v));
            }
            // Each end, and the nearest values beyond it (a double: also NaN).
            let (inside, outside) = match range {
                KeyRange::Float { from, to } => {
                    assert!(from <= to && from.is_finite() && to.is_finite(), "{c:?}");
                    (
                        vec![V::Float(from), V::Float(to)],
                        vec![
                            V::Float(next_down(from)),
                            V::Float(next_up(to)),
                            V::Float(f64::NAN),
                        ],
                    )
                }
                KeyRange::Integer { from, to } => {
                    assert!(from <= to, "{c:?}");
                    let beyond = [from.checked_sub(1), to.checked_add(1)];
                    (
                        vec![V::Integer(from), V::Integer(to)],
                        beyond.into_iter().flatten().map(V::Integer).collect(),
                    )
                }
            };
            for v in inside {
                assert!(holds(range, &v), "{}: {range} does not hold {v}", c.key);
                accepts(&tree, c.key, v.clone())
                    .unwrap_or_else(|e| panic!("{} = {v} refused: {e}", c.key));
            }
            for v in outside {
                assert!(!holds(range, &v), "{}: {range} holds {v}", c.key);
                assert!(
                    accepts(&tree, c.key, v.clone()).is_err(),
                    "{} = {v} accepted, outside {range}",
                    c.key
                );
            }
            checked += 1;
        }
        assert!(checked >= 25, "{checked} ranges");
    }

    #[test]
    fn numeric_keys_without_a_range_have_no_bound() {
        use toml::Value as V;
        let base = everything_set();
        let mut checked = 0;
        for c in CONFIG_CONSTRAINTS.iter().filter(|c| c.range.is_none()) {
            let value = |v: f64| match lookup(&base, c.key) {
                V::Float(_) => Some(V::Float(v)),
                V::Array(a) => Some(V::Array(
                    (0..a.len())
                        .map(|i| V::Float(if i % 2 == 0 { v } else { -v }))
                        .collect(),
                )),
                _ => None,
            };
            let Some(inf) = value(f64::INFINITY) else {
                continue;
            };
            for v in [f64::MAX, -f64::MAX, 0.5] {
                let v = value(v).unwrap();
                accepts(&base, c.key, v.clone())
                    .unwrap_or_else(|e| panic!("{} = {v} refused: {e}", c.key));
            }
            assert!(accepts(&base, c.key, inf).is_err(), "{}", c.key);
            checked += 1;
        }
        assert_eq!(checked, 3, "ground_threshold, viewpoint, up");
    }

    fn lookup<'a>(tree: &'a toml::Value, key: &str) -> &'a toml::Value {
        key.split('.').fold(tree, |v, part| {
            v.get(part)
                .unwrap_or_else(|| panic!("{key} not in the tree"))
        })
    }

    #[test]
    fn every_numeric_key_is_listed_once_in_the_keys_order() {
        let base = everything_set();
        let position = |key: &str| {
            CONFIG_KEYS
                .iter()
                .position(|(k, _)| *k == key)
                .unwrap_or_else(|| panic!("{key} is not a config key"))
        };
        let order: Vec<usize> = CONFIG_CONSTRAINTS.iter().map(|c| position(c.key)).collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "{order:?}");
        for (key, _) in CONFIG_KEYS {
            let v = lookup(&base, key);
            let numeric = match v {
                toml::Value::Integer(_) | toml::Value::Float(_) => true,
                toml::Value::Array(a) => a.iter().all(|x| x.is_float() || x.is_integer()),
                _ => false,
            };
            let c = key_constraint(key);
            if numeric {
                let c = c.unwrap_or_else(|| panic!("numeric key {key} has no constraint"));
                let integer = matches!(c.range, Some(KeyRange::Integer { .. }));
                assert!(
                    c.range.is_none() || integer == v.is_integer(),
                    "{key}: {c:?}"
                );
            }
            if let Some(c) = c {
                assert!(!c.text.is_empty() && !c.text.contains('\n'), "{key}");
            }
        }
    }

    #[test]
    fn ranges_read_as_intervals() {
        let r = |k| key_range(k).unwrap().to_string();
        assert_eq!(r("matching.graspability_threshold"), "[0, 1]");
        assert_eq!(r("grid.voxel_size"), "[5e-324, 1.7976931348623157e308]");
        assert_eq!(r("gripper.h_add"), "[0, 4096]");
        assert!(!key_range("grid.cell_budget").unwrap().contains_integer(0));
        assert!(key_range("grid.cell_budget")
            .unwrap()
            .contains_integer(i128::from(u64::MAX)));
    }
}
