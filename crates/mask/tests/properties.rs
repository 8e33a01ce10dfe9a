//! Property tests of the mask invariants: symmetry, odd side, no panics, errors for invalid
//! parameters, CSV round trip.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use gtd_mask::{dimensions, GripperMask, GripperParams, MaskError, MaskModel};
use proptest::prelude::*;

const MODELS: [MaskModel; 3] = [
    MaskModel::Thesis,
    MaskModel::Cylindrical {
        exclude_outside: false,
    },
    MaskModel::Cylindrical {
        exclude_outside: true,
    },
];

/// Valid gripper geometries of plausible size (mm, deg).
fn valid_params() -> impl Strategy<Value = GripperParams> {
    (
        (5.0..150.0f64, 5.0..80.0f64, 5.0..80.0f64, 0.05..0.95f64),
        (1.0..20.0f64, 1.0..150.0f64, 1.0..20.0f64, 5.0..150.0f64),
        (0.5..88.0f64, 0.01..0.99f64),
    )
        .prop_map(
            |((fj, lf, ls, palm_fraction), (ds, ros, dos, hc), (theta_o, closing_fraction))| {
                let side_mm = (fj / 2.0 + lf + ls) * 2.0;
                GripperParams {
                    palm_diameter: palm_fraction * side_mm,
                    finger_joint_diameter: fj,
                    finger_length: lf,
                    spine_length: ls,
                    spine_depth: ds,
                    opening_angle_deg: theta_o,
                    closing_angle_deg: closing_fraction * theta_o,
                    opening_spine_radius: ros,
                    opening_spine_depth: dos,
                    grasp_height: hc,
                }
            },
        )
}

fn assert_symmetric(mask: &GripperMask) {
    let s = mask.side() as i64;
    for d in 0..mask.height() as i64 {
        for y in 0..s {
            for x in 0..s {
                let (solid, counted) = (mask.is_solid(x, y, d), mask.is_counted(x, y, d));
                for (u, v) in [(y, x), (s - 1 - x, y), (x, s - 1 - y)] {
                    assert_eq!(
                        mask.is_solid(u, v, d),
                        solid,
                        "solid ({x},{y},{d}) vs ({u},{v},{d})"
                    );
                    assert_eq!(
                        mask.is_counted(u, v, d),
                        counted,
                        "counted ({x},{y},{d}) vs ({u},{v},{d})"
                    );
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn generated_masks_are_symmetric_and_odd(
        params in valid_params(),
        voxel_size in 0.004..0.03f64,
        h_add in 0usize..6,
        model_index in 0usize..3,
    ) {
        let model = MODELS[model_index];
        match GripperMask::generate(&params, voxel_size, model, h_add) {
            Ok(mask) => {
                let dims = dimensions(&params, voxel_size).unwrap();
                prop_assert_eq!(mask.side() % 2, 1);
                prop_assert_eq!(mask.side(), dims.side);
                prop_assert_eq!(mask.height(), dims.height);
                prop_assert_eq!(mask.h_add(), h_add);
                assert_symmetric(&mask);
                // Void layers above the pivot are never solid.
                prop_assert!(!mask.is_solid(dims.half as i64, dims.half as i64, -1));
                if model == MaskModel::Thesis {
                    prop_assert!(mask.counted_slice().iter().all(|&c| c));
                }
            }
            // Only a voxel size too coarse for this (small) gripper may be refused.
            Err(err) => prop_assert!(matches!(err, MaskError::VoxelSize(_)), "{err}"),
        }
    }

    #[test]
    fn invalid_params_always_error_naming_the_field(
        params in valid_params(),
        field in 0usize..12,
        bad_length in prop_oneof![Just(0.0), Just(-1.0), Just(f64::NAN), Just(f64::INFINITY), -1e6..0.0f64],
        bad_angle in prop_oneof![Just(90.0), Just(f64::NAN), 90.0..1e3f64],
    ) {
        let mut p = params;
        let expected = match field {
            0 => { p.palm_diameter = bad_length; "palm_diameter" }
            1 => { p.finger_joint_diameter = bad_length; "finger_joint_diameter" }
            2 => { p.finger_length = bad_length; "finger_length" }
            3 => { p.spine_length = bad_length; "spine_length" }
            4 => { p.spine_depth = bad_length; "spine_depth" }
            5 => { p.opening_spine_radius = bad_length; "opening_spine_radius" }
            6 => { p.opening_spine_depth = bad_length; "opening_spine_depth" }
            7 => { p.grasp_height = bad_length; "grasp_height" }
            8 => { p.opening_angle_deg = bad_angle; "opening_angle_deg" }
            9 => { p.closing_angle_deg = -p.closing_angle_deg; "closing_angle_deg" }
            10 => { p.closing_angle_deg = p.opening_angle_deg; "closing_angle_deg" }
            _ => { p.palm_diameter = p.mask_side_mm() * 1.5; "palm_diameter" }
        };
        let error = GripperMask::generate(&p, 0.01, MaskModel::Thesis, 1).unwrap_err();
        match &error {
            MaskError::InvalidParameter { parameter, reason } => {
                prop_assert_eq!(*parameter, expected);
                prop_assert!(reason.contains(expected), "{}", reason);
            }
            other => prop_assert!(false, "expected InvalidParameter, got {other:?}"),
        }
        prop_assert!(p.validate().is_err());
    }

    #[test]
    fn generation_never_panics(
        values in proptest::collection::vec(
            prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(0.0), Just(89.999_999), -300.0..300.0f64],
            10,
        ),
        voxel_size in prop_oneof![Just(0.0), Just(f64::NAN), Just(1e9), 0.01..0.1f64],
        model_index in 0usize..3,
    ) {
        let p = GripperParams {
            palm_diameter: values[0],
            finger_joint_diameter: values[1],
            finger_length: values[2],
            spine_length: values[3],
            spine_depth: values[4],
            opening_angle_deg: values[5],
            closing_angle_deg: values[6],
            opening_spine_radius: values[7],
            opening_spine_depth: values[8],
            grasp_height: values[9],
        };
        let result = GripperMask::generate(&p, voxel_size, MODELS[model_index], 1);
        if p.validate().is_err() {
            prop_assert!(result.is_err());
        }
        if let Ok(mask) = result {
            prop_assert_eq!(mask.side() % 2, 1);
        }
    }

    #[test]
    fn csv_round_trip_of_generated_masks(
        params in valid_params(),
        voxel_size in 0.006..0.03f64,
        h_add in 0usize..4,
        model_index in 0usize..3,
    ) {
        if let Ok(mask) = GripperMask::generate(&params, voxel_size, MODELS[model_index], h_add) {
            let back = GripperMask::from_voxel_csv(&mask.to_voxel_csv(), h_add).unwrap();
            // A voxel list does not carry the voxel size: the caller records it.
            prop_assert_eq!(back.voxel_size(), None);
            prop_assert_eq!(back.with_voxel_size(voxel_size), mask);
        }
    }

    #[test]
    fn csv_round_trip_of_arbitrary_masks(
        half in 0usize..5,
        height in 1usize..5,
        h_add in 0usize..3,
        seed_cells in proptest::collection::vec((any::<bool>(), prop::bool::weighted(0.8)), 9 * 9 * 4),
    ) {
        let side = 2 * half + 1;
        let cells = side * side * height;
        let solid: Vec<bool> = seed_cells.iter().take(cells).map(|c| c.0).collect();
        let counted: Vec<bool> = seed_cells.iter().take(cells).map(|c| c.1).collect();
        let all_counted = counted.iter().all(|&c| c);
        let mask = GripperMask::from_cells(side, height, h_add, solid, (!all_counted).then_some(counted)).unwrap();
        let csv = mask.to_voxel_csv();
        let back = GripperMask::from_voxel_csv(&csv, h_add).unwrap();
        prop_assert_eq!(&back, &mask);
        // Exporting again gives the same text.
        prop_assert_eq!(back.to_voxel_csv(), csv);
    }
}
