//! `compute_curvature_at` against `compute_curvature`, and `points_near` against brute force.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use glam::DVec3;
use gtd_convex::{
    compute_curvature, compute_curvature_at, points_near, ConvexError, CurvatureParams,
    PointCurvature,
};
use proptest::prelude::*;

/// Deterministic pseudo-random terrain patch (xorshift): a bumpy height field with noise, plus a
/// few isolated specks (unclassified points), so that every class occurs.
fn cloud(count: usize, seed: u64) -> Vec<DVec3> {
    let mut state = seed | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut points: Vec<DVec3> = (0..count)
        .map(|_| {
            let (x, y) = (next() * 0.4 - 0.2, next() * 0.4 - 0.2);
            let z = 0.1 * (-(x * x + y * y) / 0.01).exp() + 0.002 * (next() - 0.5);
            DVec3::new(x, y, z)
        })
        .collect();
    points.push(DVec3::new(5.0, 5.0, 5.0));
    points
}

/// Everything that must be bit-identical.
fn bits(c: &PointCurvature) -> ([u64; 5], gtd_convex::SurfaceClass, u32) {
    (
        [
            c.normal.x.to_bits(),
            c.normal.y.to_bits(),
            c.normal.z.to_bits(),
            c.k1.to_bits(),
            c.k2.to_bits(),
        ],
        c.class,
        c.neighbors,
    )
}

fn brute_force_near(points: &[DVec3], centres: &[DVec3], distance: f64) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            centres
                .iter()
                .any(|&c| (c - points[i]).length_squared() <= distance * distance)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Any subset, in any order and with repeats, gives bit for bit the full result's entries,
    /// whatever the thread count.
    #[test]
    fn subset_is_bit_identical_to_full(
        count in 20usize..600,
        seed in any::<u64>(),
        radius in 0.02f64..0.15,
        picks in proptest::collection::vec(any::<prop::sample::Index>(), 0..80),
    ) {
        let points = cloud(count, seed);
        let params = CurvatureParams { radius, ..CurvatureParams::default() };
        let queries: Vec<usize> = picks.iter().map(|p| p.index(points.len())).collect();
        let full = compute_curvature(&points, &params).unwrap();
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let some = pool.install(|| compute_curvature_at(&points, &queries, &params)).unwrap();
            prop_assert_eq!(some.len(), queries.len());
            for (at, (&q, c)) in queries.iter().zip(&some).enumerate() {
                prop_assert_eq!(bits(c), bits(&full[q]), "query {} (point {})", at, q);
            }
        }
    }

    /// `points_near` is exactly the brute-force set, including centres outside the points'
    /// bounding box, repeated centres and a zero distance.
    #[test]
    fn points_near_matches_brute_force(
        raw_points in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -0.2f64..0.2), 0..300),
        raw_centres in proptest::collection::vec((-1.5f64..1.5, -1.5f64..1.5, -0.5f64..0.5), 0..40),
        distance in prop_oneof![Just(0.0), 0.0f64..0.6],
    ) {
        let points: Vec<DVec3> = raw_points.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
        let mut centres: Vec<DVec3> =
            raw_centres.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
        // Some centres on points exactly, and one repeated.
        centres.extend(points.iter().step_by(17).copied());
        if let Some(&first) = centres.first() {
            centres.push(first);
        }
        prop_assert_eq!(
            points_near(&points, &centres, distance).unwrap(),
            brute_force_near(&points, &centres, distance)
        );
    }
}

#[test]
fn subset_of_the_full_cloud_in_reverse_is_the_full_result_reversed() {
    let points = cloud(2000, 42);
    let params = CurvatureParams::default();
    let full = compute_curvature(&points, &params).unwrap();
    let reversed: Vec<usize> = (0..points.len()).rev().collect();
    let some = compute_curvature_at(&points, &reversed, &params).unwrap();
    assert!(some.iter().any(|c| c.is_peak()));
    for (c, &q) in some.iter().zip(&reversed) {
        assert_eq!(bits(c), bits(&full[q]));
    }
}

#[test]
fn empty_queries_give_an_empty_result() {
    let points = cloud(100, 7);
    let params = CurvatureParams::default();
    assert!(compute_curvature_at(&points, &[], &params)
        .unwrap()
        .is_empty());
    assert!(compute_curvature_at(&[], &[], &params).unwrap().is_empty());
}

#[test]
fn out_of_range_query_is_named() {
    let points = cloud(100, 7);
    let params = CurvatureParams::default();
    let err = compute_curvature_at(&points, &[3, points.len() + 5, 0], &params).unwrap_err();
    assert_eq!(
        err,
        ConvexError::IndexOutOfRange {
            field: "queries",
            index: points.len() + 5,
            len: points.len(),
        }
    );
    assert!(matches!(
        compute_curvature_at(&[], &[0], &params).unwrap_err(),
        ConvexError::IndexOutOfRange {
            index: 0,
            len: 0,
            ..
        }
    ));
}

#[test]
fn subset_validates_like_the_full_call() {
    let points = cloud(100, 7);
    let bad = CurvatureParams {
        radius: -1.0,
        ..CurvatureParams::default()
    };
    assert_eq!(
        compute_curvature_at(&points, &[0], &bad).unwrap_err(),
        compute_curvature(&points, &bad).unwrap_err()
    );
    let mut broken = points.clone();
    broken[10].y = f64::NAN;
    // A bad point is reported even when it is not queried: it could be a neighbour.
    assert_eq!(
        compute_curvature_at(&broken, &[0], &CurvatureParams::default()).unwrap_err(),
        ConvexError::NonFinite {
            field: "points",
            index: 10
        }
    );
}

#[test]
fn points_near_validates_its_inputs() {
    let ok = [DVec3::ZERO];
    for distance in [-0.1, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            points_near(&ok, &ok, distance).unwrap_err(),
            ConvexError::InvalidParameter {
                name: "distance",
                ..
            }
        ));
    }
    assert_eq!(
        points_near(&ok, &[DVec3::new(0.0, f64::NAN, 0.0)], 0.1).unwrap_err(),
        ConvexError::NonFinite {
            field: "centres",
            index: 0
        }
    );
    assert_eq!(
        points_near(&[DVec3::splat(2e9)], &ok, 0.1).unwrap_err(),
        ConvexError::CoordinateOutOfRange {
            field: "points",
            index: 0
        }
    );
    assert!(points_near(&ok, &[], 0.1).unwrap().is_empty());
    assert!(points_near(&[], &ok, 0.1).unwrap().is_empty());
}

#[test]
fn points_near_on_a_lattice_includes_the_exact_radius() {
    // 1 cm lattice, distance exactly 3 cm: many lattice distances hit it exactly.
    let points: Vec<DVec3> = (0..30)
        .flat_map(|i| (0..30).map(move |j| DVec3::new(f64::from(i), f64::from(j), 0.0) * 0.01))
        .collect();
    let centres = [points[0], points[465], DVec3::new(0.5, 0.1, 0.0)];
    let near = points_near(&points, &centres, 0.03).unwrap();
    assert_eq!(near, brute_force_near(&points, &centres, 0.03));
    assert!(near.contains(&3)); // (0.03, 0, 0) from the origin
}
