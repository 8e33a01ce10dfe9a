use super::*;
use gtd_camera::{DepthEncoding, Intrinsics, RangeLimits};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).length() <= tol
}

fn bits(points: &[DVec3]) -> Vec<[u64; 3]> {
    points
        .iter()
        .map(|p| p.to_array().map(f64::to_bits))
        .collect()
}

/// One image per camera of `rig`, all "no return" except `(col, row)` at raw depth `raw`.
fn single_pixel_images(rig: &Rig, col: u32, row: u32, raw: u16) -> Vec<DepthImage> {
    rig.cameras
        .iter()
        .map(|c| {
            let mut image =
                DepthImage::filled(c.camera.intrinsics.width, c.camera.intrinsics.height, 0)
                    .unwrap();
            image.set(col, row, raw).unwrap();
            image
        })
        .collect()
}

#[test]
fn scar_e_rig_matches_the_specified_geometry() {
    let rig = Rig::scar_e();
    assert_eq!(rig.cameras.len(), 6);
    assert_eq!(Rig::new(rig.cameras.clone()).unwrap(), rig);
    let (sin30, cos30) = (0.5, 3f64.sqrt() / 2.0);
    for (k, mounted) in rig.cameras.iter().enumerate() {
        assert_eq!(mounted.name, format!("cam{k}"));
        assert_eq!(mounted.camera, Camera::d435i());
        let yaw = (k as f64 * 60.0).to_radians();
        let (s, c) = yaw.sin_cos();
        let centre = 0.2 * DVec3::new(c, s, 0.0);
        assert!(close(mounted.pose.translation, centre, 1e-15));
        for depth in [0.3, 1.0, 1.5] {
            // The optical-axis point at depth D.
            let on_axis = mounted.pose.transform_point(DVec3::new(0.0, 0.0, depth));
            let expected = centre + depth * DVec3::new(cos30 * c, cos30 * s, -sin30);
            assert!(
                close(on_axis, expected, 1e-12),
                "camera {k}: {on_axis} vs {expected}"
            );
        }
        // Image right is robot "clockwise" (horizontal), image down has a −z component.
        let right = mounted.pose.transform_vector(DVec3::X);
        assert!(close(right, DVec3::new(s, -c, 0.0), 1e-12));
        let down = mounted.pose.transform_vector(DVec3::Y);
        assert!(close(
            down,
            DVec3::new(-sin30 * c, -sin30 * s, -cos30),
            1e-12
        ));
    }
}

#[test]
fn merged_pixel_lands_where_the_rig_says() {
    let rig = Rig::scar_e();
    let k = Camera::d435i().intrinsics;
    // Pixel (320, 180) has its centre half a pixel right of and below the optical axis.
    let images = single_pixel_images(&rig, 320, 180, 1000);
    let cloud = merge(&rig, &images).unwrap();
    assert_eq!(cloud.len(), 6);
    let (sin30, cos30) = (0.5, 3f64.sqrt() / 2.0);
    for (idx, p) in cloud.iter().enumerate() {
        let (s, c) = (idx as f64 * PI / 3.0).sin_cos();
        let forward = DVec3::new(cos30 * c, cos30 * s, -sin30);
        let right = DVec3::new(s, -c, 0.0);
        let down = forward.cross(right);
        let expected =
            0.2 * DVec3::new(c, s, 0.0) + 1.0 * forward + 0.5 / k.fu * right + 0.5 / k.fv * down;
        assert!(
            close(*p, expected, 1e-12),
            "camera {idx}: {p} vs {expected}"
        );
    }
}

#[test]
fn merge_concatenates_in_camera_order_and_is_thread_count_independent() {
    let rig = Rig::scar_e_with(0.4, 0.25);
    let images: Vec<DepthImage> = (0..6u16)
        .map(|k| {
            let data = (0..640u32 * 360)
                .map(|i| ((i % 1600) as u16 + 100 * k) % 1700)
                .collect();
            DepthImage::new(640, 360, data).unwrap()
        })
        .collect();
    let per_camera = merge_per_camera(&rig, &images).unwrap();
    let merged = merge(&rig, &images).unwrap();
    assert_eq!(merged, per_camera.concat());
    for ((mounted, image), points) in rig.cameras.iter().zip(&images).zip(&per_camera) {
        let expected: Vec<DVec3> = mounted
            .camera
            .back_project(image)
            .unwrap()
            .into_iter()
            .map(|p| mounted.pose.transform_point(p))
            .collect();
        assert_eq!(points, &expected);
    }
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let serial = one_thread.install(|| merge(&rig, &images).unwrap());
    assert_eq!(bits(&serial), bits(&merged));
}

#[test]
fn merge_reports_count_and_size_mismatches() {
    let rig = Rig::scar_e();
    let images = single_pixel_images(&rig, 0, 0, 500);
    let err = merge(&rig, &images[..5]).unwrap_err();
    assert_eq!(
        err,
        MergeError::ImageCountMismatch {
            expected: 6,
            actual: 5
        }
    );
    assert!(err.to_string().contains('5') && err.to_string().contains('6'));

    let mut wrong = images.clone();
    wrong[3] = DepthImage::filled(320, 180, 500).unwrap();
    let err = merge(&rig, &wrong).unwrap_err();
    assert!(
        matches!(&err, MergeError::Camera { camera, .. } if camera == "cam3"),
        "{err}"
    );
    assert!(err.to_string().contains("cam3"));
}

#[test]
fn rig_validation() {
    assert_eq!(Rig::new(vec![]).unwrap_err(), MergeError::NoCameras);
    let mut cameras = Rig::scar_e().cameras;
    cameras[4].name = "cam1".into();
    let err = Rig::new(cameras).unwrap_err();
    assert_eq!(
        err,
        MergeError::DuplicateCameraName {
            name: "cam1".into()
        }
    );
    let mut cameras = Rig::scar_e().cameras;
    cameras[2].camera.intrinsics.fu = -1.0;
    let err = Rig::new(cameras).unwrap_err().to_string();
    assert!(err.contains("cam2") && err.contains("fu"), "{err}");
    assert!(Rig::ring(Camera::d435i(), 0, 0.5, 0.2).is_err());
    assert!(Rig::ring(Camera::d435i(), 3, f64::NAN, 0.2)
        .unwrap_err()
        .to_string()
        .contains("pitch_down_rad"));
    assert!(Rig::ring(Camera::d435i(), 3, 0.5, -0.2)
        .unwrap_err()
        .to_string()
        .contains("radius_m"));
    let ring = Rig::ring(Camera::d435i(), 6, SCAR_E_PITCH_DOWN_RAD, SCAR_E_RADIUS_M).unwrap();
    assert_eq!(ring, Rig::scar_e());
    assert_eq!(
        ring.names().collect::<Vec<_>>(),
        ["cam0", "cam1", "cam2", "cam3", "cam4", "cam5"]
    );
}

#[test]
fn outward_pose_equals_its_euler_form() {
    for (yaw, pitch) in [(0.0, 0.0), (1.0, 0.5), (-2.5, -0.3), (PI, FRAC_PI_2 - 0.01)] {
        let pose = outward_camera_pose(yaw, pitch, DVec3::new(0.1, 0.2, 0.3));
        let base = Pose::from_euler(-FRAC_PI_2, 0.0, -FRAC_PI_2, DVec3::ZERO);
        let euler = Pose::from_euler(0.0, pitch, yaw, DVec3::new(0.1, 0.2, 0.3)).compose(&base);
        for p in [DVec3::X, DVec3::Y, DVec3::Z, DVec3::new(0.3, -0.2, 1.1)] {
            assert!(close(
                pose.transform_point(p),
                euler.transform_point(p),
                1e-12
            ));
        }
        assert!((pose.rotation_matrix().determinant() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn merge_with_a_custom_camera() {
    let intrinsics = Intrinsics::new(2, 1, 1.0, 1.0, 1.0, 0.5).unwrap();
    let camera = Camera::new(
        intrinsics,
        DepthEncoding::Scale(0.01),
        RangeLimits::new(0.0, 10.0).unwrap(),
    )
    .unwrap();
    let pose = Pose::from_euler(0.0, 0.0, FRAC_PI_2, DVec3::new(1.0, 0.0, 0.0));
    let rig = Rig::new(vec![MountedCamera {
        name: "only".into(),
        camera,
        pose,
    }])
    .unwrap();
    let image = DepthImage::new(2, 1, vec![100, 200]).unwrap();
    let cloud = merge(&rig, &[image]).unwrap();
    // Optical (−0.5, 0, 1) and (1, 0, 2), rotated 90° about z, shifted by +x.
    assert!(close(cloud[0], DVec3::new(1.0, -0.5, 1.0), 1e-12));
    assert!(close(cloud[1], DVec3::new(1.0, 1.0, 2.0), 1e-12));
}

#[test]
fn retain_finite_removes_only_non_finite() {
    let mut cloud = vec![
        DVec3::new(1.0, 2.0, 3.0),
        DVec3::new(f64::NAN, 0.0, 0.0),
        DVec3::new(0.0, f64::INFINITY, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, f64::NEG_INFINITY),
    ];
    assert_eq!(retain_finite(&mut cloud), 3);
    assert_eq!(
        cloud,
        vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(-1.0, 0.0, 0.0)]
    );
    assert_eq!(retain_finite(&mut cloud), 0);
}

#[test]
fn voxel_downsample_rejects_bad_input() {
    let cloud = [DVec3::ZERO, DVec3::ONE];
    for leaf in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = voxel_downsample(&cloud, leaf).unwrap_err();
        assert!(err.to_string().contains("leaf"), "{err}");
    }
    let err = voxel_downsample(&[DVec3::ZERO, DVec3::new(0.0, f64::NAN, 0.0)], 0.1).unwrap_err();
    assert!(matches!(err, MergeError::NonFinitePoint { index: 1, .. }));
    let err = voxel_downsample(&[DVec3::ZERO, DVec3::splat(1e6)], 1e-3).unwrap_err();
    assert!(matches!(err, MergeError::GridTooLarge { .. }), "{err}");
    let err = voxel_downsample(&[DVec3::ZERO, DVec3::new(1e300, 0.0, 0.0)], 1e-3).unwrap_err();
    assert!(matches!(err, MergeError::GridTooLarge { .. }), "{err}");
    // 2^21 leaves per axis = 2^63 in total: still allowed.
    let edge = (2f64.powi(21) - 1.0) * 0.5;
    assert_eq!(
        voxel_downsample(&[DVec3::ZERO, DVec3::splat(edge)], 0.5)
            .unwrap()
            .len(),
        2
    );
    assert!(voxel_downsample(&[], 0.1).unwrap().is_empty());
}

#[test]
fn voxel_downsample_small_example() {
    let cloud = [
        DVec3::new(0.05, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.35, 0.0),
        DVec3::new(0.31, 0.0, 0.0),
        DVec3::new(0.39, 0.01, 0.0),
        DVec3::new(0.0, 0.0, 0.1),
    ];
    let out = voxel_downsample(&cloud, 0.1).unwrap();
    // Leaves (x, y, z): (0,0,0) ×2, (3,0,0) ×2, (0,3,0), (0,0,1); sorted z, then y, then x.
    let expected = [
        DVec3::new(0.025, 0.0, 0.0),
        DVec3::new(0.35, 0.005, 0.0),
        DVec3::new(0.0, 0.35, 0.0),
        DVec3::new(0.0, 0.0, 0.1),
    ];
    assert_eq!(out.len(), expected.len());
    for (got, want) in out.iter().zip(&expected) {
        assert!(close(*got, *want, 1e-15), "{got} vs {want}");
    }
    // Single-point leaves are returned bit-exactly.
    assert_eq!(out[2], cloud[2]);
    assert_eq!(out[3], cloud[5]);
}

#[test]
fn voxel_downsample_large_leaf_population_and_thread_independence() {
    // 5000 distinct points in one leaf: the integer sums exceed u64.
    let crowd: Vec<DVec3> = (0..5000)
        .map(|i| DVec3::new(0.9 + f64::from(i) * 1e-5, 0.95, 0.99))
        .collect();
    let mut cloud = crowd.clone();
    cloud.push(DVec3::ZERO);
    let out = voxel_downsample(&cloud, 1.0).unwrap();
    assert_eq!(out.len(), 1);
    let mean = (crowd.iter().copied().sum::<DVec3>() + DVec3::ZERO) / 5001.0;
    assert!(close(out[0], mean, 1e-12), "{} vs {mean}", out[0]);

    // A bigger cloud, every code path of the bucket pass, same bits on one thread and on many.
    let cloud: Vec<DVec3> = (0..50_000u32)
        .map(|i| {
            let (x, y) = (f64::from(i % 250) * 0.004, f64::from(i / 250) * 0.005);
            DVec3::new(x, y, 0.1 * (7.0 * x).sin() * (5.0 * y).cos())
        })
        .collect();
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three_threads = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    for leaf in [1e-6, 0.003, 0.01, 0.2, 2.0] {
        let serial = one_thread.install(|| voxel_downsample(&cloud, leaf).unwrap());
        let parallel = three_threads.install(|| voxel_downsample(&cloud, leaf).unwrap());
        assert_eq!(bits(&serial), bits(&parallel), "leaf {leaf}");
        let reference = reference_downsample(&cloud, leaf);
        assert_eq!(serial.len(), reference.len(), "leaf {leaf}");
        for (got, want) in serial.iter().zip(&reference) {
            assert!(close(*got, *want, 1e-12), "leaf {leaf}: {got} vs {want}");
        }
    }
}

/// Reference: group by leaf with a BTreeMap keyed (iz, iy, ix), centroid by f64 mean.
fn reference_downsample(points: &[DVec3], leaf: f64) -> Vec<DVec3> {
    let Some(first) = points.first() else {
        return vec![];
    };
    let min = points.iter().fold(*first, |m, p| m.min(*p));
    let mut groups: BTreeMap<(u64, u64, u64), Vec<DVec3>> = BTreeMap::new();
    for p in points {
        let c = ((*p - min) / leaf).floor();
        groups
            .entry((c.z as u64, c.y as u64, c.x as u64))
            .or_default()
            .push(*p);
    }
    groups
        .values()
        .map(|g| g.iter().copied().sum::<DVec3>() / g.len() as f64)
        .collect()
}

fn arb_cloud() -> impl Strategy<Value = (Vec<DVec3>, f64)> {
    let coordinate = prop_oneof![
        // Continuous values.
        -2.0f64..2.0,
        // Values on a coarse lattice, so that many points share leaves and sit on leaf borders.
        (-20i32..20).prop_map(|i| f64::from(i) * 0.05),
        // Lattice plus jitter: distinct points sharing even the tiniest leaves.
        (-20i32..20, 0.0f64..3e-5).prop_map(|(i, d)| f64::from(i) * 0.05 + d),
    ];
    let point = (coordinate.clone(), coordinate.clone(), coordinate)
        .prop_map(|(x, y, z)| DVec3::new(x, y, z));
    (
        proptest::collection::vec(point, 0..300),
        prop_oneof![
            Just(0.05),
            Just(0.1),
            0.02f64..1.0,
            Just(1e-4),
            5.0f64..50.0
        ],
    )
}

/// `merge`, `retain_finite` and `voxel_downsample` one after the other.
fn unfused(rig: &Rig, images: &[DepthImage], leaf: f64) -> MergedDownsample {
    let mut cloud = merge(rig, images).unwrap();
    let merged = cloud.len();
    let non_finite = retain_finite(&mut cloud);
    MergedDownsample {
        merged,
        non_finite,
        points: voxel_downsample(&cloud, leaf).unwrap(),
    }
}

fn patterned_images(width: u32, height: u32, cameras: u16) -> Vec<DepthImage> {
    (0..cameras)
        .map(|k| {
            let data = (0..width * height)
                .map(|i| ((i * 7 % 1600) as u16 + 100 * k) % 1700)
                .collect();
            DepthImage::new(width, height, data).unwrap()
        })
        .collect()
}

#[test]
fn fused_merge_downsample_equals_the_three_steps() {
    let rig = Rig::scar_e_with(0.4, 0.25);
    let images = patterned_images(640, 360, 6);
    for leaf in [0.01, 0.05, 0.003] {
        let expected = unfused(&rig, &images, leaf);
        let fused = merge_downsample(&rig, &images, leaf).unwrap();
        assert_eq!(fused.merged, expected.merged);
        assert_eq!(fused.non_finite, 0);
        assert_eq!(bits(&fused.points), bits(&expected.points), "leaf {leaf}");
        let one_thread = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let serial = one_thread.install(|| merge_downsample(&rig, &images, leaf).unwrap());
        assert_eq!(bits(&serial.points), bits(&expected.points));
    }
    // Bands of one row and of whole images give the same result.
    for band in [1, 640 * 7, 1 << 20] {
        let scan = ScannedRig::scan_banded(&rig, &images, band).unwrap();
        assert_eq!(
            bits(&scan.downsample(0.01).unwrap()),
            bits(&unfused(&rig, &images, 0.01).points)
        );
        let mut cloud = merge(&rig, &images).unwrap();
        retain_finite(&mut cloud);
        assert_eq!(bits(&scan.finite_points()), bits(&cloud));
    }
}

#[test]
fn fused_merge_downsample_reports_errors_like_merge() {
    let rig = Rig::scar_e();
    let images = single_pixel_images(&rig, 0, 0, 500);
    assert_eq!(
        merge_downsample(&rig, &images[..5], 0.01).unwrap_err(),
        merge(&rig, &images[..5]).unwrap_err()
    );
    let mut wrong = images.clone();
    wrong[3] = DepthImage::filled(64, 36, 500).unwrap();
    let err = merge_downsample(&rig, &wrong, 0.01).unwrap_err();
    assert_eq!(err, merge(&rig, &wrong).unwrap_err());
    assert!(matches!(err, MergeError::Camera { ref camera, .. } if camera == "cam3"));
    for leaf in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            merge_downsample(&rig, &images, leaf),
            Err(MergeError::InvalidParameter { name: "leaf", .. })
        ));
    }
    // Nothing in range: no points, nothing to downsample.
    let empty = single_pixel_images(&rig, 0, 0, 0);
    let none = merge_downsample(&rig, &empty, 0.01).unwrap();
    assert_eq!((none.merged, none.non_finite, none.points.len()), (0, 0, 0));
}

#[test]
fn fused_merge_downsample_leaves_out_non_finite_points() {
    // f_u subnormal: column 1's ray slope is infinite, column 0's is 0.
    let intrinsics = Intrinsics::new(2, 3, 1e-320, 1.0, 0.5, 1.5).unwrap();
    let camera = Camera::new(
        intrinsics,
        DepthEncoding::Scale(0.01),
        RangeLimits::new(0.0, 100.0).unwrap(),
    )
    .unwrap();
    let rig = Rig::new(vec![MountedCamera {
        name: "wide".into(),
        camera,
        pose: Pose::from_euler(0.3, 0.2, 0.1, DVec3::new(1.0, 2.0, 3.0)),
    }])
    .unwrap();
    let image = DepthImage::new(2, 3, vec![100, 120, 0, 90, 130, 7]).unwrap();
    let images = [image];
    let expected = unfused(&rig, &images, 0.05);
    assert_eq!((expected.merged, expected.non_finite), (5, 3));
    assert_eq!(expected.points.len(), 2);
    assert_eq!(merge_downsample(&rig, &images, 0.05).unwrap(), expected);
}

fn arb_small_rig() -> impl Strategy<Value = (Rig, Vec<DepthImage>, f64, usize)> {
    let camera = (
        1u32..9,
        1u32..7,
        0.5f64..8.0,
        prop_oneof![Just(0.001), 0.0005f64..0.05],
    );
    let mounted = (
        camera,
        -PI..PI,
        -1.0f64..1.0,
        -1.0f64..1.0,
        proptest::collection::vec(0u16..3000, 64),
    );
    (
        proptest::collection::vec(mounted, 1..4),
        prop_oneof![Just(0.01), Just(0.05), 0.002f64..0.3],
        1usize..40,
    )
        .prop_map(|(cameras, leaf, band)| {
            let mut mounted_cameras = Vec::new();
            let mut images = Vec::new();
            for (k, ((w, h, f, scale), yaw, pitch, x, raw)) in cameras.into_iter().enumerate() {
                let intrinsics =
                    Intrinsics::new(w, h, f, f, f64::from(w) / 2.0, f64::from(h) / 2.0).unwrap();
                let camera = Camera::new(
                    intrinsics,
                    DepthEncoding::Scale(scale),
                    RangeLimits::new(0.1, 20.0).unwrap(),
                )
                .unwrap();
                mounted_cameras.push(MountedCamera {
                    name: format!("c{k}"),
                    camera,
                    pose: outward_camera_pose(yaw, pitch, DVec3::new(x, -x, 0.3)),
                });
                let data = raw.iter().cycle().take((w * h) as usize).copied().collect();
                images.push(DepthImage::new(w, h, data).unwrap());
            }
            (Rig::new(mounted_cameras).unwrap(), images, leaf, band)
        })
}

/// `voxel_downsample` through runs of consecutive points ([`RunEntry`]), in chunks of `chunk`.
fn downsample_by_runs(points: &[DVec3], leaf: f64, chunk: usize) -> Vec<DVec3> {
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    let (min, max) = points
        .iter()
        .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let (grid, key_bits) = leaf_grid(leaf, min, max).unwrap();
    let plan = BucketPlan::new(key_bits);
    let mut scratch = Vec::new();
    let chunks: Vec<SortedChunk<RunEntry>> = points
        .chunks(chunk)
        .map(|c| plan.sort_runs(c, &mut scratch, &grid))
        .collect();
    plan.group(&chunks, &grid)
}

#[test]
fn runs_keep_identical_leaves_and_long_runs_exact() {
    let p = DVec3::new(0.013, 0.027, -0.004);
    let q = DVec3::new(0.014, 0.021, -0.002);
    let far = DVec3::new(0.5, 0.5, 0.5);
    // A leaf of one point repeated past a run's capacity; the same with one other point in
    // the leaf (sums past u64's count bound); runs broken by other leaves.
    let cases = [
        vec![p; 5000],
        [vec![p; 5000], vec![q]].concat(),
        [
            vec![q],
            vec![p; 4097],
            vec![far; 3],
            vec![p; 10],
            vec![q; 2],
        ]
        .concat(),
        vec![p, far, p, far, p],
    ];
    for (k, cloud) in cases.iter().enumerate() {
        let expected = voxel_downsample(cloud, 0.1).unwrap();
        for chunk in [1, 7, 4096, 1 << 15] {
            assert_eq!(
                bits(&downsample_by_runs(cloud, 0.1, chunk)),
                bits(&expected),
                "case {k}, chunk {chunk}"
            );
        }
    }
    assert_eq!(downsample_by_runs(&cases[0], 0.1, 1 << 15), vec![p]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Runs of consecutive points give `voxel_downsample`'s leaves bit for bit, with every
    /// point repeated (runs of identical points) or not, in any chunking.
    #[test]
    fn runs_match_the_filter((cloud, leaf) in arb_cloud(), repeat in 1usize..4, chunk in 1usize..64) {
        let cloud: Vec<DVec3> = cloud
            .iter()
            .flat_map(|&p| std::iter::repeat_n(p, repeat))
            .collect();
        let expected = voxel_downsample(&cloud, leaf).unwrap();
        prop_assert_eq!(bits(&downsample_by_runs(&cloud, leaf, chunk)), bits(&expected));
    }

    /// The fused merge and downsampling is the three steps bit for bit, for any band size.
    #[test]
    fn fused_merge_downsample_matches_the_steps((rig, images, leaf, band) in arb_small_rig()) {
        let expected = unfused(&rig, &images, leaf);
        let scan = ScannedRig::scan_banded(&rig, &images, band).unwrap();
        prop_assert_eq!(scan.merged(), expected.merged);
        prop_assert_eq!(scan.non_finite(), expected.non_finite);
        prop_assert_eq!(bits(&scan.downsample(leaf).unwrap()), bits(&expected.points));
        let mut cloud = merge(&rig, &images).unwrap();
        retain_finite(&mut cloud);
        prop_assert_eq!(bits(&scan.finite_points()), bits(&cloud));
    }

    /// Anchored at the cloud's minimum it is the plain filter; a part of the cloud cut along
    /// leaf boundaries gives exactly the whole cloud's leaves of that part, in the same order.
    #[test]
    fn anchored_filter_agrees_on_parts((cloud, leaf) in arb_cloud(), cut in 0.0..1.0f64) {
        prop_assume!(!cloud.is_empty());
        let min = cloud.iter().fold(DVec3::splat(f64::INFINITY), |m, p| m.min(*p));
        prop_assert_eq!(bits(&voxel_downsample_anchored(&cloud, leaf, min).unwrap()), bits(&voxel_downsample(&cloud, leaf).unwrap()));
        let anchor = min - DVec3::splat(0.37 * leaf);
        let leaf_x = |p: &DVec3| ((p.x - anchor.x) / leaf) as i64;
        let whole = voxel_downsample_anchored(&cloud, leaf, anchor).unwrap();
        let max_x = cloud.iter().map(leaf_x).max().unwrap_or(0);
        let split = (cut * max_x as f64) as i64;
        let part: Vec<DVec3> = cloud.iter().copied().filter(|p| leaf_x(p) >= split).collect();
        let from_part = voxel_downsample_anchored(&part, leaf, anchor).unwrap();
        let from_whole: Vec<DVec3> = whole.iter().copied().filter(|p| leaf_x(p) >= split).collect();
        prop_assert_eq!(bits(&from_part), bits(&from_whole));
        prop_assert!(voxel_downsample_anchored(&cloud, leaf, min + DVec3::X).is_err() || cloud.iter().all(|p| p.x >= min.x + 1.0));
    }

    #[test]
    fn voxel_filter_matches_reference((cloud, leaf) in arb_cloud()) {
        let out = voxel_downsample(&cloud, leaf).unwrap();
        let reference = reference_downsample(&cloud, leaf);
        prop_assert!(out.len() <= cloud.len());
        prop_assert_eq!(out.len(), reference.len());
        for (got, want) in out.iter().zip(&reference) {
            prop_assert!(close(*got, *want, 1e-12), "{} vs {}", got, want);
        }
    }

    #[test]
    fn voxel_filter_is_order_and_duplicate_invariant((cloud, leaf) in arb_cloud(), seed in any::<u64>()) {
        let out = voxel_downsample(&cloud, leaf).unwrap();
        // Deterministic Fisher–Yates shuffle from the seed.
        let mut shuffled = cloud.clone();
        let mut state = seed | 1;
        for i in (1..shuffled.len()).rev() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            shuffled.swap(i, (state % (i as u64 + 1)) as usize);
        }
        prop_assert_eq!(bits(&voxel_downsample(&shuffled, leaf).unwrap()), bits(&out));
        let mut doubled = cloud.clone();
        doubled.extend_from_slice(&shuffled);
        prop_assert_eq!(bits(&voxel_downsample(&doubled, leaf).unwrap()), bits(&out));
        let mut tripled = doubled.clone();
        tripled.extend_from_slice(&cloud);
        prop_assert_eq!(bits(&voxel_downsample(&tripled, leaf).unwrap()), bits(&out));
    }

    #[test]
    fn voxel_filter_keeps_one_point_per_leaf_inside_it((cloud, leaf) in arb_cloud()) {
        let out = voxel_downsample(&cloud, leaf).unwrap();
        let Some(first) = cloud.first() else { return Ok(()) };
        let min = cloud.iter().fold(*first, |m, p| m.min(*p));
        let leaf_of = |p: DVec3| {
            let c = ((p - min) / leaf).floor();
            (c.z as u64, c.y as u64, c.x as u64)
        };
        let occupied: Vec<_> = cloud.iter().map(|p| leaf_of(*p)).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
        prop_assert_eq!(occupied.len(), out.len());
        // Each centroid lies in (or, within rounding, on the border of) its own leaf, in key order.
        for (p, cell) in out.iter().zip(&occupied) {
            let corner = min + DVec3::new(cell.2 as f64, cell.1 as f64, cell.0 as f64) * leaf;
            let inside = (*p - corner) / leaf;
            prop_assert!(inside.min_element() >= -1e-9 && inside.max_element() <= 1.0 + 1e-9, "{} in {:?}", p, cell);
        }
    }
}

#[test]
fn voxel_downsample_is_order_invariant_across_chunks_and_paths() {
    // Several chunks of the key pass, shuffled: every bucket gets pieces from every chunk.
    let cloud: Vec<DVec3> = (0..100_000u32)
        .map(|i| {
            let (x, y) = (f64::from(i % 400) * 0.0025, f64::from(i / 400) * 0.004);
            DVec3::new(x, y, 0.05 * (9.0 * x).sin() * (4.0 * y).cos())
        })
        .collect();
    let mut shuffled = cloud.clone();
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    for i in (1..shuffled.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        shuffled.swap(i, (state % (i as u64 + 1)) as usize);
    }
    // Counting-sort buckets (0.003, 0.01), one leaf per bucket (0.5) and comparison-sorted
    // buckets (1e-4, 1e-6).
    for leaf in [1e-6, 1e-4, 0.003, 0.01, 0.5] {
        let out = voxel_downsample(&cloud, leaf).unwrap();
        assert_eq!(
            bits(&voxel_downsample(&shuffled, leaf).unwrap()),
            bits(&out),
            "leaf {leaf}"
        );
        let reference = reference_downsample(&cloud, leaf);
        assert_eq!(out.len(), reference.len(), "leaf {leaf}");
        for (got, want) in out.iter().zip(&reference) {
            assert!(close(*got, *want, 1e-12), "leaf {leaf}: {got} vs {want}");
        }
    }
}
