//! Curvature, peaks and targets on analytic surfaces sampled on regular grids.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DQuat, DVec2, DVec3};
use gtd_convex::{
    cluster_targets, combined_points, compute_curvature, peak_positions, ConvexError,
    CurvatureParams, PointCurvature, SurfaceClass,
};
use proptest::prelude::*;

/// Height field z = f(x, y) on a square grid of `half` steps either side of the origin.
fn height_field(spacing: f64, half: i32, f: impl Fn(f64, f64) -> f64) -> Vec<DVec3> {
    let mut points = Vec::new();
    for j in -half..=half {
        for i in -half..=half {
            let (x, y) = (f64::from(i) * spacing, f64::from(j) * spacing);
            points.push(DVec3::new(x, y, f(x, y)));
        }
    }
    points
}

/// Deterministic N(0, σ²) noise (xorshift64* + Box–Muller): no extra dev-dependency.
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        (bits as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gaussian(&mut self, sigma: f64) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Points whose whole neighbourhood lies inside the sampled patch (x-y distance from the border).
fn interior(points: &[DVec3], patch_half: f64, margin: f64) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let p = points[i];
            p.x.abs() <= patch_half - margin && p.y.abs() <= patch_half - margin
        })
        .collect()
}

fn params(radius: f64) -> CurvatureParams {
    CurvatureParams {
        radius,
        ..CurvatureParams::default()
    }
}

#[test]
fn sphere_cap_is_all_peaks_with_curvature_one_over_r() {
    // R ≥ 5 spacings; the neighbourhood radius is 0.4·R so the quadric's own bias (≈ r²/4R² for a
    // sphere) stays within the 5 % budget.
    for &(sphere, spacing) in &[
        (0.05f64, 0.01f64),
        (0.10, 0.02),
        (0.3, 0.02),
        (0.3, 0.01),
        (0.2, 0.005),
    ] {
        let radius = 0.4 * sphere;
        let cap_half = 0.6 * sphere;
        let half = (cap_half / spacing).round() as i32;
        let points = height_field(spacing, half, |x, y| {
            (sphere * sphere - x * x - y * y).sqrt()
        });
        // Few neighbours at R = 5 spacings: lower the floor (still above the 6 unknowns).
        let cap_params = CurvatureParams {
            min_neighbors: 9,
            ..params(radius)
        };
        let curvature = compute_curvature(&points, &cap_params).unwrap();
        let expected = 1.0 / sphere;
        let inner = interior(&points, f64::from(half) * spacing, radius);
        assert!(!inner.is_empty());
        let worst = inner
            .iter()
            .map(|&i| {
                ((curvature[i].k1 - expected)
                    .abs()
                    .max((curvature[i].k2 - expected).abs()))
                    / expected
            })
            .fold(0.0, f64::max);
        eprintln!("R {sphere} spacing {spacing}: worst relative error {worst:.4}");
        for &i in &inner {
            let c = curvature[i];
            assert_eq!(
                c.class,
                SurfaceClass::ConvexPeak,
                "R {sphere} s {spacing} point {i}: {c:?}"
            );
            assert!(
                (c.k1 - expected).abs() <= 0.05 * expected
                    && (c.k2 - expected).abs() <= 0.05 * expected,
                "R {sphere} s {spacing}: k1 {} k2 {} expected {expected}",
                c.k1,
                c.k2
            );
            // Normal of a sphere seen from above: the radial direction.
            let radial = points[i].normalize();
            assert!(
                c.normal.dot(radial) > 0.999,
                "normal {:?} radial {radial:?}",
                c.normal
            );
        }
        // Every point with enough neighbours on a dome is a peak, border points included.
        for c in &curvature {
            assert_ne!(
                c.class,
                SurfaceClass::NotPeak,
                "R {sphere} s {spacing}: {c:?}"
            );
        }
    }
}

fn assert_no_peaks(name: &str, points: &[DVec3], curvature: &[PointCurvature]) {
    let peaks = peak_positions(points, curvature);
    assert!(
        peaks.is_empty(),
        "{name}: {} peaks, first {:?}",
        peaks.len(),
        peaks.first()
    );
}

#[test]
fn bowl_saddle_cylinder_and_plane_have_no_peaks() {
    for &spacing in &[0.005f64, 0.01, 0.02] {
        let half = (0.3 / spacing).round() as i32;
        let radius = 0.09;
        let bowl = height_field(spacing, half, |x, y| 0.5 - (0.25 - x * x - y * y).sqrt());
        let saddle = height_field(spacing, half, |x, y| (x * x - y * y) * 2.0);
        let cylinder = height_field(spacing, half, |x, _| (0.25 - x * x).sqrt());
        let plane = height_field(spacing, half, |x, y| 0.1 * x - 0.2 * y + 0.3);
        for (name, points) in [
            ("bowl", &bowl),
            ("saddle", &saddle),
            ("cylinder", &cylinder),
            ("plane", &plane),
        ] {
            let curvature = compute_curvature(points, &params(radius)).unwrap();
            assert_no_peaks(name, points, &curvature);
            let inner = interior(points, f64::from(half) * spacing, radius);
            for &i in &inner {
                let c = curvature[i];
                assert_eq!(c.class, SurfaceClass::NotPeak, "{name} s {spacing}: {c:?}");
                match name {
                    "bowl" => assert!(c.k1 < -1.9 && c.k2 < -1.9, "bowl {c:?}"),
                    "saddle" => assert!(c.k1 > 0.0 && c.k2 < 0.0, "saddle {c:?}"),
                    "cylinder" => {
                        assert!((c.k1 - 2.0).abs() < 0.1, "cylinder {c:?}");
                        assert!(c.k2.abs() < 0.05, "cylinder {c:?}");
                    }
                    _ => assert!(c.k1.abs() < 1e-6 && c.k2.abs() < 1e-6, "plane {c:?}"),
                }
            }
        }
    }
}

#[test]
fn noisy_plane_stays_below_the_peak_floor() {
    // σ = 1 mm noise on a 1 cm grid with the default 0.09 m radius: no peak anywhere, border
    // points included.
    let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
    let points: Vec<DVec3> = height_field(0.01, 40, |_, _| 0.0)
        .into_iter()
        .map(|p| p + DVec3::Z * noise.gaussian(0.001))
        .collect();
    let curvature = compute_curvature(&points, &CurvatureParams::default()).unwrap();
    assert_no_peaks("noisy plane", &points, &curvature);
    let inner = interior(&points, 0.40, 0.09);
    let worst = inner
        .iter()
        .map(|&i| curvature[i].gaussian().abs())
        .fold(0.0, f64::max);
    eprintln!("noisy plane: max |K| of interior points {worst:.4} 1/m²");
    assert!(
        worst < 0.25 * CurvatureParams::default().k_min,
        "max |K| {worst}"
    );
}

/// Hemispheres of radius `r` on flat ground at the given centres, 1 cm height field.
fn hemispheres(centres: &[(DVec2, f64)], half_extent: f64) -> Vec<DVec3> {
    let half = (half_extent / 0.01).round() as i32;
    height_field(0.01, half, |x, y| {
        centres
            .iter()
            .map(|&(c, r)| {
                let d2 = (DVec2::new(x, y) - c).length_squared();
                (r * r - d2).max(0.0).sqrt()
            })
            .fold(0.0, f64::max)
    })
}

#[test]
fn hemispheres_on_ground_have_symmetric_peaks_at_their_tops() {
    let shapes = [
        (DVec2::new(-0.35, 0.0), 0.10),
        (DVec2::new(0.0, 0.0), 0.15),
        (DVec2::new(0.45, 0.0), 0.20),
    ];
    let points = hemispheres(&shapes, 0.7);
    let curvature = compute_curvature(&points, &CurvatureParams::default()).unwrap();
    let peaks = peak_positions(&points, &curvature);
    for &(centre, r) in &shapes {
        let mine: Vec<DVec3> = peaks
            .iter()
            .copied()
            .filter(|p| (p.truncate() - centre).length() <= r + 0.01)
            .collect();
        let mut quadrants = [0usize; 4];
        for p in &mine {
            let d = p.truncate() - centre;
            // Points on the axes count for both sides; strict signs make the quadrants clean.
            if d.x > 0.0 && d.y > 0.0 {
                quadrants[0] += 1;
            } else if d.x < 0.0 && d.y > 0.0 {
                quadrants[1] += 1;
            } else if d.x < 0.0 && d.y < 0.0 {
                quadrants[2] += 1;
            } else if d.x > 0.0 && d.y < 0.0 {
                quadrants[3] += 1;
            }
        }
        assert!(
            quadrants.iter().all(|&q| q > 0),
            "R {r}: quadrants {quadrants:?}"
        );
        let centroid = mine.iter().copied().sum::<DVec3>() / mine.len() as f64;
        eprintln!(
            "R {r}: {} peaks, quadrants {quadrants:?}, centroid {centroid:?}",
            mine.len()
        );
        assert!(
            (centroid.truncate() - centre).length() < 0.02,
            "R {r}: peak centroid {centroid:?}"
        );
        // The top itself is a dome point with curvature near 1/R (the 0.09 m quadric over-estimates
        // small spheres, the bias grows with radius²/R²).
        let top = points
            .iter()
            .position(|p| (p.truncate() - centre).length() < 1e-9)
            .unwrap();
        let c = curvature[top];
        assert_eq!(c.class, SurfaceClass::ConvexPeak);
        assert!(c.k2 > 0.8 / r && c.k1 < 1.6 / r, "R {r}: {c:?}");
    }
    // Flat ground far from the shapes is not a peak.
    for (p, c) in points.iter().zip(&curvature) {
        let clear = shapes
            .iter()
            .all(|&(centre, r)| (p.truncate() - centre).length() > r + 0.1);
        if clear {
            assert_ne!(c.class, SurfaceClass::ConvexPeak, "{p:?}");
        }
    }
}

#[test]
fn hemispheres_yield_one_target_each_near_their_tops() {
    let shapes = [
        (DVec2::new(-0.35, 0.0), 0.10),
        (DVec2::new(0.0, 0.0), 0.15),
        (DVec2::new(0.45, 0.0), 0.20),
    ];
    let points = hemispheres(&shapes, 0.7);
    let curvature = compute_curvature(&points, &CurvatureParams::default()).unwrap();
    let peaks = peak_positions(&points, &curvature);
    // Synthetic G_P: relative height on its hemisphere (1 at the top); ground below 5 mm.
    let scores: Vec<f64> = points
        .iter()
        .map(|p| {
            shapes
                .iter()
                .map(|&(_, r)| p.z / r)
                .fold(0.0, f64::max)
                .min(1.0)
        })
        .collect();
    let scores: Vec<f64> = points
        .iter()
        .zip(&scores)
        .map(|(p, &s)| {
            let (_, r) = shapes
                .iter()
                .copied()
                .min_by(|a, b| {
                    (p.truncate() - a.0)
                        .length()
                        .total_cmp(&(p.truncate() - b.0).length())
                })
                .unwrap();
            if p.z > 0.0 {
                (p.z / r).min(1.0)
            } else {
                s
            }
        })
        .collect();
    let ground: Vec<bool> = points.iter().map(|p| p.z < 0.005).collect();
    let combined = combined_points(&points, &scores, &ground, &peaks, 0.8, 0.015).unwrap();
    assert!(combined.windows(2).all(|w| w[0] < w[1]));
    let targets = cluster_targets(&points, &scores, &combined, 0.071).unwrap();
    assert_eq!(targets.len(), shapes.len(), "{targets:#?}");
    for &(centre, r) in &shapes {
        let target = targets
            .iter()
            .find(|t| (t.centroid.truncate() - centre).length() < 0.03)
            .unwrap_or_else(|| panic!("no target within 3 cm of the top of R {r}: {targets:#?}"));
        assert!(
            (target.best.truncate() - centre).length() < 0.015,
            "R {r}: {target:?}"
        );
        assert!(target.score > 0.99);
        assert_eq!(target.members, target.member_indices.len());
        assert_eq!(points[target.best_index], target.best);
    }
    // Sorted best first.
    assert!(targets.windows(2).all(|w| w[0].score >= w[1].score));
}

#[test]
fn flat_ground_has_no_targets() {
    let mut noise = Noise(42);
    let points: Vec<DVec3> = height_field(0.01, 30, |_, _| 0.0)
        .into_iter()
        .map(|p| p + DVec3::Z * noise.gaussian(0.001))
        .collect();
    let curvature = compute_curvature(&points, &CurvatureParams::default()).unwrap();
    let peaks = peak_positions(&points, &curvature);
    // Even with every pivot fully graspable and none flagged as ground.
    let scores = vec![1.0; points.len()];
    let ground = vec![false; points.len()];
    let combined = combined_points(&points, &scores, &ground, &peaks, 0.8, 0.015).unwrap();
    assert!(cluster_targets(&points, &scores, &combined, 0.071)
        .unwrap()
        .is_empty());
}

#[test]
fn too_few_neighbours_is_unclassified() {
    // A sparse 5 cm grid: 9 points within 0.09 m at most, fewer than the default 12.
    let points = height_field(0.05, 3, |x, y| 0.2 - x * x - y * y);
    let curvature = compute_curvature(&points, &CurvatureParams::default()).unwrap();
    for c in &curvature {
        assert_eq!(c.class, SurfaceClass::Unclassified);
        assert!(c.neighbors < 12);
        assert!(c.k1.is_nan() && c.k2.is_nan() && c.normal.is_nan());
    }
    // A single isolated point and a line of points are never guessed either.
    let line: Vec<DVec3> = (0..30)
        .map(|i| DVec3::new(f64::from(i) * 0.005, 0.0, 0.0))
        .collect();
    let curvature = compute_curvature(&line, &CurvatureParams::default()).unwrap();
    assert!(curvature
        .iter()
        .all(|c| c.class == SurfaceClass::Unclassified));
    let one = compute_curvature(&[DVec3::ZERO], &CurvatureParams::default()).unwrap();
    assert_eq!(one[0].neighbors, 1);
    assert_eq!(one[0].class, SurfaceClass::Unclassified);
    assert!(compute_curvature(&[], &CurvatureParams::default())
        .unwrap()
        .is_empty());
}

#[test]
fn bad_input_is_a_typed_error() {
    let ok = [DVec3::ZERO];
    for radius in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = compute_curvature(&ok, &params(radius)).unwrap_err();
        assert!(
            matches!(err, ConvexError::InvalidParameter { name: "radius", .. }),
            "{err}"
        );
        assert!(err.to_string().contains("radius"));
    }
    let bad_k = CurvatureParams {
        k_min: -1.0,
        ..CurvatureParams::default()
    };
    assert!(compute_curvature(&ok, &bad_k)
        .unwrap_err()
        .to_string()
        .contains("k_min"));
    let err = compute_curvature(&[DVec3::ZERO, DVec3::new(0.0, f64::NAN, 0.0)], &params(0.1))
        .unwrap_err();
    assert_eq!(
        err,
        ConvexError::NonFinite {
            field: "points",
            index: 1
        }
    );
    let err = compute_curvature(&[DVec3::splat(1e300)], &params(0.1)).unwrap_err();
    assert_eq!(
        err,
        ConvexError::CoordinateOutOfRange {
            field: "points",
            index: 0
        }
    );
}

#[test]
fn result_does_not_depend_on_thread_count() {
    let points = hemispheres(&[(DVec2::ZERO, 0.15)], 0.3);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| compute_curvature(&points, &CurvatureParams::default()).unwrap())
    };
    let bits = |c: &[PointCurvature]| -> Vec<[u64; 5]> {
        c.iter()
            .map(|c| {
                [
                    c.normal.x.to_bits(),
                    c.normal.y.to_bits(),
                    c.normal.z.to_bits(),
                    c.k1.to_bits(),
                    c.k2.to_bits(),
                ]
            })
            .collect()
    };
    let one = run(1);
    let three = run(3);
    assert_eq!(bits(&one), bits(&three));
    assert_eq!(
        one.iter().map(|c| c.class).collect::<Vec<_>>(),
        three.iter().map(|c| c.class).collect::<Vec<_>>()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Rotating the scene about the terrain z axis changes neither classes nor curvatures.
    #[test]
    fn invariant_under_rotation_about_z(angle in 0.0f64..std::f64::consts::TAU) {
        // 0.0905 m keeps grid distances (multiples of 1 cm) away from the radius boundary, where
        // rounding after the rotation could add or drop a neighbour.
        let params = params(0.0905);
        let points = hemispheres(&[(DVec2::new(0.02, -0.01), 0.12)], 0.25);
        let rotation = DQuat::from_rotation_z(angle);
        let rotated: Vec<DVec3> = points.iter().map(|&p| rotation * p).collect();
        let base = compute_curvature(&points, &params).unwrap();
        let turned = compute_curvature(&rotated, &params).unwrap();
        for (i, (a, b)) in base.iter().zip(&turned).enumerate() {
            prop_assert_eq!(a.neighbors, b.neighbors, "point {}", i);
            if a.class == SurfaceClass::Unclassified {
                prop_assert_eq!(b.class, SurfaceClass::Unclassified);
                continue;
            }
            let tolerance = 1e-6 * (1.0 + a.k1.abs().max(a.k2.abs()));
            prop_assert!((a.k1 - b.k1).abs() < tolerance, "point {}: {} vs {}", i, a.k1, b.k1);
            prop_assert!((a.k2 - b.k2).abs() < tolerance, "point {}: {} vs {}", i, a.k2, b.k2);
            prop_assert!((rotation * a.normal - b.normal).length() < 1e-6, "point {}", i);
            // Classes may only differ where K sits on the decision floor.
            let margin = (a.gaussian() - params.k_min).abs().min(a.k2.abs() * 1e3);
            if margin > 1e-6 {
                prop_assert_eq!(a.class, b.class, "point {}", i);
            }
        }
    }

    /// Targets do not depend on the order of the candidate list; members partition the candidates.
    #[test]
    fn targets_partition_candidates(
        raw in proptest::collection::vec((0.0f64..0.5, 0.0f64..0.5, 0.0f64..1.0), 1..60),
        tolerance in 0.0f64..0.2,
    ) {
        let positions: Vec<DVec3> = raw.iter().map(|&(x, y, _)| DVec3::new(x, y, 0.0)).collect();
        let scores: Vec<f64> = raw.iter().map(|&(_, _, s)| s).collect();
        let forward: Vec<usize> = (0..positions.len()).collect();
        let backward: Vec<usize> = forward.iter().rev().copied().collect();
        let a = cluster_targets(&positions, &scores, &forward, tolerance).unwrap();
        let b = cluster_targets(&positions, &scores, &backward, tolerance).unwrap();
        prop_assert_eq!(&a, &b);
        let mut all: Vec<usize> = a.iter().flat_map(|t| t.member_indices.iter().copied()).collect();
        all.sort_unstable();
        prop_assert_eq!(all, forward);
        for t in &a {
            for &m in &t.member_indices {
                prop_assert!(scores[m] <= t.score);
            }
            // Members of different targets are farther apart than the tolerance.
            for u in &a {
                if std::ptr::eq(t, u) { continue; }
                for &i in &t.member_indices {
                    for &j in &u.member_indices {
                        prop_assert!(positions[i].distance(positions[j]) > tolerance);
                    }
                }
            }
        }
        prop_assert!(a.windows(2).all(|w| w[0].score >= w[1].score));
    }
}
