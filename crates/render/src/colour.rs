//! Colour scales of the maps (docs/METHOD.md "Maps", thesis Sec. 3.2.7).

/// Tolerance of the class boundaries, as in `gtd-eval`: a G_P of 0.8 read from text (or
/// computed as 0.1·8) falls in the class that starts at 0.8.
pub const CLASS_EPSILON: f64 = 1e-9;

/// One discrete class of a map legend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegendClass {
    /// Inclusive lower bound of the class (G_P), minus [`CLASS_EPSILON`].
    pub lower: f64,
    /// Exclusive upper bound (the last class includes 1.0 and anything above).
    pub upper: f64,
    /// sRGB colour of the class.
    pub colour: [u8; 3],
    /// Legend text (the built-in font draws upper case, digits, `.`, `-`).
    pub label: &'static str,
}

/// The graspability scale, from red (not graspable) through orange and yellow to dark green
/// (fully graspable). Classes are 0.2 wide below 0.8; the top is split at 0.9 because 0.8 is
/// the default graspability threshold and 0.9 the stricter one of scenario 3 (Tab. 2-1), so
/// dark green means "graspable under either threshold".
pub const GRASPABILITY_CLASSES: [LegendClass; 6] = [
    LegendClass {
        lower: 0.0,
        upper: 0.2,
        colour: [178, 24, 43],
        label: "0.0-0.2",
    },
    LegendClass {
        lower: 0.2,
        upper: 0.4,
        colour: [230, 85, 13],
        label: "0.2-0.4",
    },
    LegendClass {
        lower: 0.4,
        upper: 0.6,
        colour: [253, 160, 40],
        label: "0.4-0.6",
    },
    LegendClass {
        lower: 0.6,
        upper: 0.8,
        colour: [250, 225, 60],
        label: "0.6-0.8",
    },
    LegendClass {
        lower: 0.8,
        upper: 0.9,
        colour: [90, 174, 60],
        label: "0.8-0.9",
    },
    LegendClass {
        lower: 0.9,
        upper: 1.0,
        colour: [0, 100, 30],
        label: "0.9-1.0",
    },
];

/// Colour of ground voxels (below the zero-plane threshold): white.
pub const GROUND_COLOUR: [u8; 3] = [255, 255, 255];

/// Curvature map colours indexed by `curvature_class`: 0 surface (grey), 1 convex peak
/// (blue), 2 combined criterion (dark green). Any other class draws as surface.
pub const CURVATURE_COLOURS: [[u8; 3]; 3] = [[190, 190, 190], [30, 90, 220], [0, 100, 30]];

/// Legend labels of [`CURVATURE_COLOURS`].
pub const CURVATURE_LABELS: [&str; 3] = ["SURFACE", "CONVEX PEAK", "COMBINED"];

/// Index into [`GRASPABILITY_CLASSES`] of a graspability score. Scores below 0 (and NaN)
/// fall in the first class, scores of 1 and above in the last.
#[must_use]
pub fn graspability_class(gp: f64) -> usize {
    GRASPABILITY_CLASSES
        .iter()
        .rposition(|class| gp >= class.lower - CLASS_EPSILON)
        .unwrap_or(0)
}

/// Map colour of a voxel: [`GROUND_COLOUR`] for ground, otherwise the colour of its
/// [`GRASPABILITY_CLASSES`] class.
///
/// ```rust
/// use gtd_render::graspability_colour;
/// assert_eq!(graspability_colour(0.95, false), [0, 100, 30]); // dark green
/// assert_eq!(graspability_colour(0.05, false), [178, 24, 43]); // red
/// assert_eq!(graspability_colour(0.95, true), [255, 255, 255]); // ground
/// ```
#[must_use]
pub fn graspability_colour(gp: f64, ground: bool) -> [u8; 3] {
    if ground {
        return GROUND_COLOUR;
    }
    GRASPABILITY_CLASSES
        .get(graspability_class(gp))
        .map_or(GRASPABILITY_CLASSES[0].colour, |class| class.colour)
}

/// Curvature map colour of a class (0 surface, 1 peak, 2 combined; others draw as surface).
#[must_use]
pub fn curvature_colour(curvature_class: u8) -> [u8; 3] {
    CURVATURE_COLOURS
        .get(usize::from(curvature_class))
        .copied()
        .unwrap_or(CURVATURE_COLOURS[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn class_boundaries_are_inclusive_below() {
        assert_eq!(graspability_class(0.0), 0);
        assert_eq!(graspability_class(0.199_999), 0);
        assert_eq!(graspability_class(0.2), 1);
        assert_eq!(graspability_class(0.1 * 8.0), 4); // 0.8000000000000002
        assert_eq!(graspability_class(0.8 - 1e-12), 4); // within the tolerance
        assert_eq!(graspability_class(0.9), 5);
        assert_eq!(graspability_class(1.0), 5);
        assert_eq!(graspability_class(7.0), 5);
        assert_eq!(graspability_class(-1.0), 0);
        assert_eq!(graspability_class(f64::NAN), 0);
    }

    #[test]
    fn scale_runs_red_to_dark_green() {
        let red = graspability_colour(0.0, false);
        let green = graspability_colour(1.0, false);
        assert!(red[0] > 150 && red[1] < 60, "{red:?}");
        assert!(
            green[1] > green[0] && green[1] > green[2] && green[1] < 128,
            "{green:?}"
        );
        // Classes are contiguous and distinct.
        for pair in GRASPABILITY_CLASSES.windows(2) {
            assert_eq!(pair[0].upper, pair[1].lower);
            assert_ne!(pair[0].colour, pair[1].colour);
        }
        assert!(GRASPABILITY_CLASSES
            .iter()
            .all(|c| c.colour != GROUND_COLOUR));
    }

    #[test]
    fn curvature_colours() {
        assert_eq!(curvature_colour(1), [30, 90, 220]);
        assert_eq!(curvature_colour(2), GRASPABILITY_CLASSES[5].colour);
        assert_eq!(curvature_colour(9), curvature_colour(0));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn class_is_monotone(a in -0.5f64..1.5, b in -0.5f64..1.5) {
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            prop_assert!(graspability_class(lo) <= graspability_class(hi));
            let class = &GRASPABILITY_CLASSES[graspability_class(a)];
            prop_assert!(a >= class.lower - CLASS_EPSILON || a < 0.0);
        }
    }
}
