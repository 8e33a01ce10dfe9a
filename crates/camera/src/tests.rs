use super::*;
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).length() <= tol
}

fn mat_close(a: DMat3, b: DMat3, tol: f64) -> bool {
    a.to_cols_array()
        .iter()
        .zip(b.to_cols_array().iter())
        .all(|(x, y)| (x - y).abs() <= tol)
}

/// Eq. 3-1 expanded, written row by row as in the thesis.
fn eq_3_1(alpha: f64, beta: f64, gamma: f64) -> DMat3 {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (sg, cg) = gamma.sin_cos();
    let rows = [
        [cb * cg, sa * sb * cg - ca * sg, ca * sb * cg + sa * sg],
        [cb * sg, sa * sb * sg + ca * cg, ca * sb * sg - sa * cg],
        [-sb, sa * cb, ca * cb],
    ];
    DMat3::from_cols_array_2d(&rows).transpose()
}

fn rz(a: f64) -> DMat3 {
    let (s, c) = a.sin_cos();
    DMat3::from_cols_array_2d(&[[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).transpose()
}
fn ry(a: f64) -> DMat3 {
    let (s, c) = a.sin_cos();
    DMat3::from_cols_array_2d(&[[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]).transpose()
}
fn rx(a: f64) -> DMat3 {
    let (s, c) = a.sin_cos();
    DMat3::from_cols_array_2d(&[[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]).transpose()
}

#[test]
fn fov_to_focal_matches_eq_2_8() {
    let (hfov, vfov) = (87f64.to_radians(), 58f64.to_radians());
    let k = Intrinsics::from_fov(640, 360, hfov, vfov).unwrap();
    assert_eq!(k.fu, 640.0 / (2.0 * (hfov / 2.0).tan()));
    assert_eq!(k.fv, 360.0 / (2.0 * (vfov / 2.0).tan()));
    assert_eq!((k.cu, k.cv), (320.0, 180.0));
    assert!((k.hfov() - hfov).abs() < 1e-12);
    assert!((k.vfov() - vfov).abs() < 1e-12);
    // 90° across 200 px: f = 100 px.
    let square = Intrinsics::from_fov(200, 100, FRAC_PI_2, FRAC_PI_2).unwrap();
    assert!((square.fu - 100.0).abs() < 1e-12);
    assert!((square.fv - 50.0).abs() < 1e-12);
    // The preset uses the same formula.
    assert_eq!(Camera::d435i().intrinsics, k);
}

#[test]
fn invalid_intrinsics_are_rejected_by_name() {
    let msg = |e: CameraError| e.to_string();
    assert!(msg(Intrinsics::new(0, 10, 1.0, 1.0, 0.0, 0.0).unwrap_err()).contains("width"));
    assert!(msg(Intrinsics::new(10, 0, 1.0, 1.0, 0.0, 0.0).unwrap_err()).contains("height"));
    assert!(msg(Intrinsics::new(10, 10, 0.0, 1.0, 0.0, 0.0).unwrap_err()).contains("fu"));
    assert!(msg(Intrinsics::new(10, 10, 1.0, f64::INFINITY, 0.0, 0.0).unwrap_err()).contains("fv"));
    assert!(msg(Intrinsics::new(10, 10, 1.0, 1.0, f64::NAN, 0.0).unwrap_err()).contains("cu"));
    assert!(msg(Intrinsics::new(10, 10, 1.0, 1.0, 0.0, f64::NAN).unwrap_err()).contains("cv"));
    assert!(msg(Intrinsics::from_fov(10, 10, PI, 1.0).unwrap_err()).contains("hfov_rad"));
    assert!(msg(Intrinsics::from_fov(10, 10, 1.0, 0.0).unwrap_err()).contains("vfov_rad"));
    assert!(msg(Intrinsics::from_fov(10, 10, f64::NAN, 1.0).unwrap_err()).contains("hfov_rad"));
}

#[test]
fn invalid_encoding_and_range_are_rejected_by_name() {
    assert!(DepthEncoding::Scale(0.0)
        .validate()
        .unwrap_err()
        .to_string()
        .contains("scale"));
    assert!(DepthEncoding::Scale(f64::NAN)
        .validate()
        .unwrap_err()
        .to_string()
        .contains("scale"));
    let bad_near = DepthEncoding::Normalized {
        near: -1.0,
        far: 1.0,
    };
    assert!(bad_near
        .validate()
        .unwrap_err()
        .to_string()
        .contains("near"));
    let bad_far = DepthEncoding::Normalized {
        near: 1.0,
        far: 1.0,
    };
    assert!(bad_far.validate().unwrap_err().to_string().contains("far"));
    assert!(RangeLimits::new(-0.1, 1.0)
        .unwrap_err()
        .to_string()
        .contains("range.min"));
    assert!(RangeLimits::new(1.0, 0.5)
        .unwrap_err()
        .to_string()
        .contains("range.max"));
    assert!(RangeLimits::new(0.0, f64::INFINITY)
        .unwrap_err()
        .to_string()
        .contains("range.max"));
    let k = Camera::d435i().intrinsics;
    let err = Camera::new(k, DepthEncoding::Scale(-1.0), Camera::d435i().range).unwrap_err();
    assert!(err.to_string().contains("scale"));
}

#[test]
fn depth_image_checks_size_and_bounds() {
    assert!(DepthImage::new(0, 2, vec![])
        .unwrap_err()
        .to_string()
        .contains("width"));
    assert!(DepthImage::new(2, 0, vec![])
        .unwrap_err()
        .to_string()
        .contains("height"));
    let err = DepthImage::new(3, 2, vec![0; 5]).unwrap_err();
    assert_eq!(
        err,
        CameraError::DataLength {
            width: 3,
            height: 2,
            expected: 6,
            actual: 5
        }
    );
    let mut image = DepthImage::new(3, 2, (1..=6).collect()).unwrap();
    assert_eq!((image.width(), image.height()), (3, 2));
    assert_eq!(image.get(0, 0), Some(1));
    assert_eq!(image.get(2, 0), Some(3));
    assert_eq!(image.get(0, 1), Some(4));
    assert_eq!(image.get(3, 0), None);
    assert_eq!(image.get(0, 2), None);
    image.set(1, 1, 42).unwrap();
    assert_eq!(image.data(), &[1, 2, 3, 4, 42, 6]);
    assert!(matches!(
        image.set(3, 1, 0),
        Err(CameraError::PixelOutOfBounds { .. })
    ));
    assert_eq!(DepthImage::filled(2, 2, 7).unwrap().into_data(), vec![7; 4]);
}

#[test]
fn encodings_decode_as_specified() {
    let scale = DepthEncoding::Scale(0.001);
    assert_eq!(scale.decode(0), None);
    assert_eq!(scale.decode(1), Some(0.001));
    assert_eq!(scale.decode(280), Some(0.28));
    assert_eq!(scale.encode(0.28), Some(280));
    assert_eq!(scale.encode(0.0004), None); // rounds to raw 0 = "no return"
    assert_eq!(scale.encode(-1.0), None);
    assert_eq!(scale.encode(f64::NAN), None);
    assert_eq!(scale.encode(65.535), Some(65535));
    assert_eq!(scale.encode(65.536), None);

    let sim = DepthEncoding::Normalized {
        near: 0.28,
        far: 1.5,
    };
    assert_eq!(sim.decode(0), None);
    assert_eq!(sim.decode(65535), Some(1.5));
    let mid = sim.decode(32768).unwrap();
    assert!((mid - (0.28 + 32768.0 / 65535.0 * 1.22)).abs() < 1e-15);
    assert_eq!(sim.encode(1.5), Some(65535));
    assert_eq!(sim.encode(0.28), None); // raw 0 is reserved
    assert_eq!(sim.encode(0.2), None);
    assert_eq!(sim.encode(1.6), None);
}

#[test]
fn raw_zero_and_out_of_range_depths_yield_no_point() {
    for camera in [Camera::d435i(), Camera::d435i_simulated()] {
        let k = Intrinsics::new(6, 1, 3.0, 3.0, 3.0, 0.5).unwrap();
        let camera = Camera {
            intrinsics: k,
            ..camera
        };
        let enc = camera.encoding;
        // 0 (no return), too near, at min, inside, at max, too far (if representable).
        let depths = [
            None,
            Some(0.25),
            Some(0.28),
            Some(1.0),
            Some(1.5),
            Some(1.6),
        ];
        let raws: Vec<u16> = depths
            .iter()
            .map(|d| d.and_then(|d| enc.encode(d)).unwrap_or(0))
            .collect();
        let image = DepthImage::new(6, 1, raws.clone()).unwrap();
        let points = camera.back_project(&image).unwrap();
        let expected: Vec<f64> = raws
            .iter()
            .filter_map(|&r| enc.decode(r))
            .filter(|d| (0.28..=1.5).contains(d))
            .collect();
        assert_eq!(points.iter().map(|p| p.z).collect::<Vec<_>>(), expected);
        // Depths are never clamped: every surviving depth is a decoded raw value in range.
        assert!(
            points.len() >= 2 && points.len() <= 3,
            "{camera:?}: {points:?}"
        );
    }
}

#[test]
fn back_projection_follows_eq_2_12_at_pixel_centres() {
    let k = Intrinsics::new(4, 2, 2.0, 4.0, 2.0, 1.0).unwrap();
    let camera = Camera::new(
        k,
        DepthEncoding::Scale(0.5),
        RangeLimits::new(0.0, 100.0).unwrap(),
    )
    .unwrap();
    let image = DepthImage::new(4, 2, vec![2, 0, 0, 0, 0, 0, 0, 4]).unwrap();
    let points = camera.back_project(&image).unwrap();
    // Pixel (0, 0): centre (0.5, 0.5), D = 1; pixel (3, 1): centre (3.5, 1.5), D = 2.
    assert_eq!(
        points,
        vec![DVec3::new(-0.75, -0.125, 1.0), DVec3::new(1.5, 0.25, 2.0)]
    );
    assert_eq!(camera.pixel_of(points[0]), Some((0, 0)));
    assert_eq!(camera.pixel_of(points[1]), Some((3, 1)));
    assert_eq!(camera.pixel_of(DVec3::new(100.0, 0.0, 1.0)), None);
}

#[test]
fn back_project_rejects_wrong_image_size() {
    let camera = Camera::d435i();
    let image = DepthImage::filled(320, 180, 1000).unwrap();
    let err = camera.back_project(&image).unwrap_err();
    assert_eq!(
        err,
        CameraError::ImageSizeMismatch {
            image_width: 320,
            image_height: 180,
            camera_width: 640,
            camera_height: 360
        }
    );
}

#[test]
fn project_rejects_points_behind_or_non_finite() {
    let camera = Camera::d435i();
    assert_eq!(camera.project(DVec3::new(0.0, 0.0, 0.0)), None);
    assert_eq!(camera.project(DVec3::new(0.0, 0.0, -1.0)), None);
    assert_eq!(camera.project(DVec3::new(f64::NAN, 0.0, 1.0)), None);
    assert_eq!(camera.project(DVec3::new(0.0, 0.0, f64::INFINITY)), None);
    assert_eq!(
        camera.project(DVec3::new(0.0, 0.0, 1.0)),
        Some((320.0, 180.0))
    );
}

#[test]
fn euler_order_is_rz_ry_rx() {
    let (roll, pitch, yaw) = (0.3, -0.7, 2.1);
    let pose = Pose::from_euler(roll, pitch, yaw, DVec3::ZERO);
    let explicit = rz(yaw) * ry(pitch) * rx(roll);
    assert!(mat_close(pose.rotation_matrix(), explicit, 1e-12));
    assert!(mat_close(explicit, eq_3_1(roll, pitch, yaw), 1e-12));
    // The other order differs, so the test would catch a swap.
    assert!(!mat_close(
        pose.rotation_matrix(),
        rx(roll) * ry(pitch) * rz(yaw),
        1e-3
    ));
    // Single axes: positive pitch tips +x down, positive yaw turns +x to +y.
    let down = Pose::from_euler(0.0, FRAC_PI_2, 0.0, DVec3::ZERO).transform_point(DVec3::X);
    assert!(close(down, -DVec3::Z, 1e-12));
    let left = Pose::from_euler(0.0, 0.0, FRAC_PI_2, DVec3::ZERO).transform_point(DVec3::X);
    assert!(close(left, DVec3::Y, 1e-12));
}

#[test]
fn thesis_camera_2_example() {
    // Sec. 3.1.8: α = −π, β = 0, γ = π/3, t = (−0.173, 0.1, 0).
    let t = DVec3::new(-0.173, 0.1, 0.0);
    let pose = Pose::from_euler(-PI, 0.0, PI / 3.0, t);
    let p = DVec3::new(0.1, 0.2, 0.3);
    assert!(close(
        pose.transform_point(p),
        eq_3_1(-PI, 0.0, PI / 3.0) * p + t,
        1e-12
    ));
}

#[test]
fn quaternion_validation() {
    let t = DVec3::ZERO;
    assert!(Pose::from_quaternion(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), t).is_err());
    assert!(Pose::from_quaternion(DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0), t).is_err());
    let err =
        Pose::from_quaternion(DQuat::IDENTITY, DVec3::new(0.0, f64::INFINITY, 0.0)).unwrap_err();
    assert!(err.to_string().contains("translation"));
    let scaled = Pose::from_quaternion(DQuat::from_xyzw(0.0, 0.0, 0.0, 5.0), t).unwrap();
    assert_eq!(scaled, Pose::IDENTITY);
    assert!(
        Pose::from_rotation_matrix(DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0)), t).is_err()
    );
}

#[test]
fn gimbal_lock_euler_round_trip() {
    for pitch in [FRAC_PI_2, -FRAC_PI_2] {
        let pose = Pose::from_euler(0.4, pitch, -1.1, DVec3::ZERO);
        let (r, p, y) = pose.to_euler();
        let back = Pose::from_euler(r, p, y, DVec3::ZERO);
        assert!(mat_close(
            pose.rotation_matrix(),
            back.rotation_matrix(),
            1e-6
        ));
    }
}

fn tilted_plane_case(normal: DVec3, offset: f64, encoding: DepthEncoding) {
    let camera = Camera {
        encoding,
        ..Camera::d435i()
    };
    let k = camera.intrinsics;
    let quantum = match encoding {
        DepthEncoding::Scale(s) => s,
        DepthEncoding::Normalized { near, far } => (far - near) / 65535.0,
    };
    let mut data = Vec::new();
    let mut expected_hits = 0usize;
    for row in 0..k.height {
        for col in 0..k.width {
            let ray = camera.back_project_pixel(f64::from(col) + 0.5, f64::from(row) + 0.5, 1.0);
            let depth = offset / normal.dot(ray);
            let raw = if depth > 0.0 {
                encoding.encode(depth).unwrap_or(0)
            } else {
                0
            };
            if encoding
                .decode(raw)
                .is_some_and(|d| camera.range.contains(d))
            {
                expected_hits += 1;
            }
            data.push(raw);
        }
    }
    let image = DepthImage::new(k.width, k.height, data).unwrap();
    let points = camera.back_project(&image).unwrap();
    assert_eq!(points.len(), expected_hits);
    assert!(expected_hits > 1000, "the plane must be visible");
    for p in &points {
        // Depth quantisation moves a point along its ray by ≤ quantum/2 in z.
        let ray = *p / p.z;
        let tolerance = quantum / 2.0 * normal.dot(ray).abs() + 1e-12;
        assert!(
            (normal.dot(*p) - offset).abs() <= tolerance,
            "{p} off the plane"
        );
    }
}

#[test]
fn back_projected_plane_stays_on_the_plane() {
    let normal = DVec3::new(0.2, -0.5, 1.0).normalize();
    tilted_plane_case(normal, 0.9, DepthEncoding::Scale(0.001));
    tilted_plane_case(
        normal,
        0.9,
        DepthEncoding::Normalized {
            near: 0.28,
            far: 1.5,
        },
    );
    tilted_plane_case(
        DVec3::new(0.0, -0.6, 0.8),
        0.6,
        DepthEncoding::Scale(0.0001),
    );
}

fn arb_camera() -> impl Strategy<Value = Camera> {
    (
        1u32..2000,
        1u32..2000,
        0.2f64..3.0,
        0.2f64..3.0,
        -0.3f64..0.3,
        -0.3f64..0.3,
    )
        .prop_map(|(w, h, hfov, vfov, du, dv)| {
            let mut k = Intrinsics::from_fov(w, h, hfov, vfov).unwrap();
            k.cu += du * f64::from(w);
            k.cv += dv * f64::from(h);
            Camera {
                intrinsics: k,
                ..Camera::d435i()
            }
        })
}

fn arb_angle() -> impl Strategy<Value = f64> {
    -PI..PI
}

fn arb_vec() -> impl Strategy<Value = DVec3> {
    (-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn project_inverts_back_project(camera in arb_camera(), fu in 0.0f64..1.0, fv in 0.0f64..1.0, depth in 0.01f64..100.0) {
        let k = camera.intrinsics;
        let (u, v) = (fu * f64::from(k.width), fv * f64::from(k.height));
        let p = camera.back_project_pixel(u, v, depth);
        prop_assert!((p.z - depth).abs() <= 1e-12 * depth);
        let (u2, v2) = camera.project(p).unwrap();
        let scale = f64::from(k.width.max(k.height));
        prop_assert!((u2 - u).abs() <= 1e-6 * scale, "u {} vs {}", u2, u);
        prop_assert!((v2 - v).abs() <= 1e-6 * scale, "v {} vs {}", v2, v);
        let p2 = camera.back_project_pixel(u2, v2, p.z);
        prop_assert!((p2 - p).length() <= 1e-6 * p.length());
    }

    #[test]
    fn encode_inverts_decode(raw in 1u16..=u16::MAX, scale in 1e-5f64..0.01, near in 0.0f64..1.0, span in 0.1f64..10.0) {
        for enc in [DepthEncoding::Scale(scale), DepthEncoding::Normalized { near, far: near + span }] {
            let depth = enc.decode(raw).unwrap();
            prop_assert_eq!(enc.encode(depth), Some(raw));
        }
    }

    #[test]
    fn back_project_keeps_only_in_range_returns(raws in proptest::collection::vec(0u16..3000, 12)) {
        let k = Intrinsics::new(4, 3, 2.0, 2.0, 2.0, 1.5).unwrap();
        let camera = Camera { intrinsics: k, ..Camera::d435i() };
        let image = DepthImage::new(4, 3, raws.clone()).unwrap();
        let points = camera.back_project(&image).unwrap();
        let kept: Vec<u16> = raws.iter().copied().filter(|&r| (280..=1500).contains(&r)).collect();
        prop_assert_eq!(points.len(), kept.len());
        for (p, raw) in points.iter().zip(kept) {
            prop_assert_eq!(p.z, f64::from(raw) * 0.001);
        }
    }

    #[test]
    fn quaternion_path_equals_euler_path(roll in arb_angle(), pitch in arb_angle(), yaw in arb_angle(),
                                         t in arb_vec(), p in arb_vec(), scale in 0.1f64..10.0) {
        let euler = Pose::from_euler(roll, pitch, yaw, t);
        let q = (DQuat::from_rotation_z(yaw) * DQuat::from_rotation_y(pitch) * DQuat::from_rotation_x(roll)) * scale;
        let quat = Pose::from_quaternion(q, t).unwrap();
        prop_assert!(close(euler.transform_point(p), quat.transform_point(p), 1e-9));
        let explicit = rz(yaw) * ry(pitch) * rx(roll) * p + t;
        prop_assert!(close(euler.transform_point(p), explicit, 1e-9));
        let from_matrix = Pose::from_rotation_matrix(eq_3_1(roll, pitch, yaw), t).unwrap();
        prop_assert!(close(from_matrix.transform_point(p), explicit, 1e-9));
    }

    #[test]
    fn euler_round_trip(roll in arb_angle(), pitch in -1.5f64..1.5, yaw in arb_angle()) {
        let (r, p, y) = Pose::from_euler(roll, pitch, yaw, DVec3::ZERO).to_euler();
        prop_assert!((r - roll).abs() < 1e-9 && (p - pitch).abs() < 1e-9 && (y - yaw).abs() < 1e-9,
            "({}, {}, {}) vs ({}, {}, {})", r, p, y, roll, pitch, yaw);
    }

    #[test]
    fn inverse_and_compose(a in (arb_angle(), arb_angle(), arb_angle(), arb_vec()),
                           b in (arb_angle(), arb_angle(), arb_angle(), arb_vec()), p in arb_vec()) {
        let outer = Pose::from_euler(a.0, a.1, a.2, a.3);
        let inner = Pose::from_euler(b.0, b.1, b.2, b.3);
        prop_assert!(close(outer.inverse().transform_point(outer.transform_point(p)), p, 1e-9));
        let composed = outer.compose(&inner).transform_point(p);
        prop_assert!(close(composed, outer.transform_point(inner.transform_point(p)), 1e-9));
        let identity = outer.compose(&outer.inverse());
        prop_assert!(close(identity.transform_point(p), p, 1e-9));
        prop_assert!(outer.compose(&inner).validate().is_ok());
    }
}
