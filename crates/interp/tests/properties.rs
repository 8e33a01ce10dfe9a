//! Property tests of the grid interpolation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_interp::{eq_3_5_spacing, interpolate, InterpOptions, Interpolation};
use gtd_test_support::SplitMix64 as TestRng;
use proptest::prelude::*;
use std::collections::BTreeSet;
use std::time::Instant;

fn coord(p: (f64, f64)) -> robust::Coord<f64> {
    robust::Coord { x: p.0, y: p.1 }
}

/// Convex hull (counter-clockwise, collinear points removed) by the monotone chain, with exact
/// orientation tests.
fn convex_hull(points: &[DVec3]) -> Vec<(f64, f64)> {
    let mut xy: Vec<(f64, f64)> = points.iter().map(|p| (p.x, p.y)).collect();
    xy.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    xy.dedup();
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(xy.iter())
        } else {
            Box::new(xy.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && robust::orient2d(
                    coord(hull[hull.len() - 2]),
                    coord(hull[hull.len() - 1]),
                    coord(p),
                ) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Exact side of `p` relative to the CCW hull: the minimum orientation over its edges
/// (> 0 strictly inside, 0 on the boundary, < 0 outside).
fn hull_side(hull: &[(f64, f64)], p: (f64, f64)) -> f64 {
    (0..hull.len())
        .map(|k| robust::orient2d(coord(hull[k]), coord(hull[(k + 1) % hull.len()]), coord(p)))
        .fold(f64::INFINITY, f64::min)
}

fn bbox(points: &[DVec3]) -> (f64, f64, f64, f64) {
    points.iter().fold(
        (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), p| (a.min(p.x), b.min(p.y), c.max(p.x), d.max(p.y)),
    )
}

/// Checks the grid structure: counts add up, nodes are on the grid anchored at the bbox
/// minimum, inside the hull, row-major, and every node strictly inside the hull is present.
fn check_grid(input: &[DVec3], result: &Interpolation) {
    let (min_x, min_y, max_x, max_y) = bbox(input);
    let (nx, ny) = result.grid_dims;
    assert_eq!(result.points.len() + result.nodes_outside, nx * ny);
    let gs = result.spacing;
    assert!(min_x + (nx - 1) as f64 * gs <= max_x && min_x + nx as f64 * gs > max_x);
    assert!(min_y + (ny - 1) as f64 * gs <= max_y && min_y + ny as f64 * gs > max_y);
    let hull = convex_hull(input);
    let mut present = BTreeSet::new();
    let mut previous: Option<(usize, usize)> = None;
    for node in &result.points {
        let i = ((node.x - min_x) / gs).round() as usize;
        let j = ((node.y - min_y) / gs).round() as usize;
        assert_eq!(node.x, min_x + i as f64 * gs, "x off grid");
        assert_eq!(node.y, min_y + j as f64 * gs, "y off grid");
        assert!(
            hull_side(&hull, (node.x, node.y)) >= 0.0,
            "node {node} outside the hull"
        );
        assert!(node.z.is_finite());
        if let Some(prev) = previous {
            assert!((j, i) > (prev.1, prev.0), "not row-major");
        }
        previous = Some((i, j));
        present.insert((i, j));
    }
    for j in 0..ny {
        for i in 0..nx {
            let p = (min_x + i as f64 * gs, min_y + j as f64 * gs);
            if hull_side(&hull, p) > 0.0 {
                assert!(
                    present.contains(&(i, j)),
                    "node {p:?} inside the hull is missing"
                );
            }
        }
    }
}

fn random_cloud(seed: u64, count: usize, width: f64, height: f64) -> Vec<DVec3> {
    let mut rng = TestRng::new(seed);
    (0..count)
        .map(|_| {
            let x = rng.uniform() * width;
            let y = rng.uniform() * height;
            DVec3::new(x, y, 0.1 * (5.0 * x).sin() * (3.0 * y).cos())
        })
        .collect()
}

#[test]
fn spacing_follows_eq_3_5() {
    let cloud = random_cloud(1, 5000, 3.0, 2.0);
    let result = interpolate(&cloud, &InterpOptions::default()).unwrap();
    let (min_x, min_y, max_x, max_y) = bbox(&cloud);
    let (wx, wy) = (max_x - min_x, max_y - min_y);
    let literal = 1.0 / ((cloud.len() as f64 / (wx * wy)) * (5.0 / 3.0)).sqrt();
    assert!((result.spacing - literal).abs() <= 1e-12 * literal);
    assert_eq!(eq_3_5_spacing(cloud.len(), wx, wy), result.spacing);
    // The node count is then about 5/3 of the point count.
    let nodes = (result.grid_dims.0 * result.grid_dims.1) as f64;
    assert!((nodes / cloud.len() as f64 - 5.0 / 3.0).abs() < 0.05);
    check_grid(&cloud, &result);
}

#[test]
fn zero_valued_nodes_are_kept() {
    let cloud: Vec<DVec3> = random_cloud(2, 500, 1.0, 1.0)
        .into_iter()
        .map(|p| DVec3::new(p.x, p.y, 0.0))
        .chain([
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::ONE.truncate().extend(0.0),
        ])
        .collect();
    let result = interpolate(&cloud, &InterpOptions::default()).unwrap();
    // The hull is the unit square: every node is inside it and has z = 0.
    assert_eq!(result.nodes_outside, 0);
    assert!(result.points.iter().all(|p| p.z == 0.0));
    assert_eq!(result.points[0], DVec3::ZERO);
}

#[test]
fn coincident_xy_points_keep_the_highest_and_ignore_order() {
    let mut cloud = random_cloud(3, 300, 1.0, 1.0);
    let duplicates: Vec<DVec3> = cloud.iter().take(50).map(|p| *p + DVec3::Z * 0.5).collect();
    cloud.extend(duplicates);
    cloud.extend(cloud.clone()); // exact duplicates too
    let forward = interpolate(&cloud, &InterpOptions::default()).unwrap();
    cloud.reverse();
    let backward = interpolate(&cloud, &InterpOptions::default()).unwrap();
    assert_eq!(forward, backward);
    check_grid(&cloud, &forward);
    // A surface of only three distinct positions repeated still works.
    let repeated: Vec<DVec3> = (0..30)
        .map(|k| [DVec3::ZERO, DVec3::X, DVec3::Y][k % 3])
        .collect();
    let result = interpolate(&repeated, &InterpOptions::default()).unwrap();
    assert!(!result.points.is_empty());
}

#[test]
fn max_edge_drops_nodes_in_long_triangles() {
    // Two dense patches 1 m apart: without a limit the gap is bridged, with one it is not.
    let left = random_cloud(4, 2000, 0.5, 1.0);
    let right: Vec<DVec3> = random_cloud(5, 2000, 0.5, 1.0)
        .into_iter()
        .map(|p| p + DVec3::X * 1.5)
        .collect();
    let cloud: Vec<DVec3> = left.into_iter().chain(right).collect();
    let options = InterpOptions {
        spacing: Some(0.02),
        ..InterpOptions::default()
    };
    let bridged = interpolate(&cloud, &options).unwrap();
    let limited = interpolate(
        &cloud,
        &InterpOptions {
            max_edge: Some(0.1),
            ..options
        },
    )
    .unwrap();
    let in_gap = |r: &Interpolation| r.points.iter().filter(|p| p.x > 0.6 && p.x < 1.4).count();
    assert!(in_gap(&bridged) > 1000);
    assert_eq!(in_gap(&limited), 0);
    assert_eq!(bridged.grid_dims, limited.grid_dims);
    assert!(limited.nodes_outside > bridged.nodes_outside);
    // Nodes kept by the limited run are identical to the bridged run's.
    let bridged_set: BTreeSet<(u64, u64, u64)> = bridged
        .points
        .iter()
        .map(|p| (p.x.to_bits(), p.y.to_bits(), p.z.to_bits()))
        .collect();
    assert!(limited.points.iter().all(|p| bridged_set.contains(&(
        p.x.to_bits(),
        p.y.to_bits(),
        p.z.to_bits()
    ))));
    // Inside the patches the limit removes (almost) nothing.
    let inside = |r: &Interpolation| {
        r.points
            .iter()
            .filter(|p| (0.05..0.45).contains(&p.x) && (0.05..0.95).contains(&p.y))
            .count()
    };
    assert_eq!(inside(&bridged), inside(&limited));
}

#[test]
fn two_hundred_thousand_points() {
    let cloud = random_cloud(6, 200_000, 4.0, 3.0);
    let start = Instant::now();
    let result = interpolate(&cloud, &InterpOptions::default()).unwrap();
    let elapsed = start.elapsed();
    eprintln!(
        "200k points -> {} nodes ({} x {}) in {:?}",
        result.points.len(),
        result.grid_dims.0,
        result.grid_dims.1,
        elapsed
    );
    assert!(result.points.len() > 300_000);
    assert!(result.points.iter().all(|p| p.z.abs() <= 0.1 + 1e-12));
}

#[test]
fn output_is_bit_reproducible() {
    let cloud = random_cloud(7, 20_000, 2.0, 2.0);
    let a = interpolate(&cloud, &InterpOptions::default()).unwrap();
    let b = interpolate(&cloud, &InterpOptions::default()).unwrap();
    assert_eq!(a, b);
}

#[test]
fn output_does_not_depend_on_the_input_order() {
    // Distinct points (no merge step), and a lattice full of cocircular quadruples, where the
    // Delaunay triangulation is not unique and only the insertion order decides it.
    let lattice: Vec<DVec3> = (0..900)
        .map(|k| {
            let (x, y) = (f64::from(k % 30) * 0.1, f64::from(k / 30) * 0.1);
            DVec3::new(x, y, (3.0 * x).sin() * y)
        })
        .collect();
    for cloud in [random_cloud(8, 5000, 2.0, 1.0), lattice] {
        let forward = interpolate(&cloud, &InterpOptions::default()).unwrap();
        let mut shuffled = cloud.clone();
        let mut rng = TestRng::new(9);
        for i in (1..shuffled.len()).rev() {
            let j = (rng.uniform() * (i + 1) as f64) as usize;
            shuffled.swap(i, j.min(i));
        }
        assert_eq!(
            interpolate(&shuffled, &InterpOptions::default()).unwrap(),
            forward
        );
        check_grid(&cloud, &forward);
    }
}

fn arb_cloud() -> impl Strategy<Value = Vec<DVec3>> {
    prop::collection::vec(
        (-5.0..5.0_f64, -5.0..5.0_f64).prop_map(|(x, y)| DVec3::new(x, y, 0.0)),
        3..120,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn planes_are_reproduced_at_every_node(
        cloud in arb_cloud(),
        a in -3.0..3.0_f64,
        b in -3.0..3.0_f64,
        c in -3.0..3.0_f64,
        snap in prop::bool::ANY,
    ) {
        // Optionally snap to a coarse lattice to provoke duplicates and nodes on edges.
        let cloud: Vec<DVec3> = cloud
            .into_iter()
            .map(|p| if snap { (p * 2.0).round() * 0.5 } else { p })
            .map(|p| DVec3::new(p.x, p.y, a * p.x + b * p.y + c))
            .collect();
        match interpolate(&cloud, &InterpOptions::default()) {
            Ok(result) => {
                for node in &result.points {
                    let expected = a * node.x + b * node.y + c;
                    prop_assert!((node.z - expected).abs() <= 1e-9, "{node} vs {expected}");
                }
                check_grid(&cloud, &result);
            }
            Err(error) => {
                // Only degenerate inputs may fail.
                let text = error.to_string();
                prop_assert!(text.contains("collinear") || text.contains("distinct") || text.contains("zero area"), "{text}");
            }
        }
    }

    #[test]
    fn spacing_override_and_node_budget(
        cloud in arb_cloud(),
        spacing in 0.05..2.0_f64,
    ) {
        let options = InterpOptions { spacing: Some(spacing), ..InterpOptions::default() };
        if let Ok(result) = interpolate(&cloud, &options) {
            prop_assert_eq!(result.spacing, spacing);
            let nodes = result.grid_dims.0 * result.grid_dims.1;
            check_grid(&cloud, &result);
            // One node fewer than needed is refused, without allocating.
            if nodes > 1 {
                let tight = InterpOptions { max_nodes: nodes - 1, ..options };
                let refused = matches!(
                    interpolate(&cloud, &tight),
                    Err(gtd_interp::InterpError::NodeBudgetExceeded { .. })
                );
                prop_assert!(refused);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// Method `gtd`: with `max_gap`, no node lies farther than it from an input point, and a
    /// blind disc in the middle of a ring-shaped scan (a robot's own shadow) is not filled.
    #[test]
    fn max_gap_bounds_the_distance_to_measured_points(
        seed in 1u64..10_000,
        blind in 0.3f64..0.6,
        gap_spacings in 2.0f64..6.0,
    ) {
        let mut rng = TestRng::new(seed);
        let mut cloud = Vec::new();
        while cloud.len() < 3000 {
            let (x, y) = (rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0);
            if x * x + y * y >= blind * blind {
                cloud.push(DVec3::new(x, y, 0.05 * x - 0.02 * y));
            }
        }
        let spacing = gtd_interp::point_spacing(&cloud).unwrap();
        // The ring's own spacing, not inflated by the hole: ~ 2 m / sqrt(3000) = 3.7 cm.
        prop_assert!(spacing < 0.045, "{spacing}");
        let gap = gap_spacings * spacing;
        let options = InterpOptions { max_gap: Some(gap), ..InterpOptions::default() };
        let result = interpolate(&cloud, &options).unwrap();
        prop_assert!(result.nodes_too_far > 0);
        for node in &result.points {
            let nearest = cloud
                .iter()
                .map(|p| (p.x - node.x).hypot(p.y - node.y))
                .fold(f64::INFINITY, f64::min);
            prop_assert!(nearest <= gap * (1.0 + 1e-12), "node {node} is {nearest} from the data");
            // Planes are still reproduced exactly.
            prop_assert!((node.z - (0.05 * node.x - 0.02 * node.y)).abs() < 1e-12);
        }
        // Without the bound, the blind disc is filled.
        let filled = interpolate(&cloud, &InterpOptions::default()).unwrap();
        prop_assert!(filled.points.iter().any(|n| n.x.hypot(n.y) < blind - gap));
        prop_assert!(result.points.iter().all(|n| n.x.hypot(n.y) >= blind - gap));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// `max_gap` keeps exactly the nodes of the unbounded interpolation that lie within the gap
    /// of some input point (brute force over all points), with the same z bits: the corner
    /// shortcut and the binned search decide as the definition does.
    #[test]
    fn max_gap_keeps_exactly_the_near_nodes(
        seed in 1u64..10_000,
        count in 200usize..1500,
        gap in 0.01f64..0.3,
        holes in 1usize..4,
    ) {
        let mut rng = TestRng::new(seed);
        let centres: Vec<(f64, f64, f64)> = (0..holes)
            .map(|_| (rng.uniform() * 2.0, rng.uniform(), 0.1 + 0.3 * rng.uniform()))
            .collect();
        let mut cloud = Vec::new();
        while cloud.len() < count {
            let (x, y) = (rng.uniform() * 2.0, rng.uniform());
            if centres.iter().all(|&(cx, cy, r)| (x - cx).hypot(y - cy) > r) {
                cloud.push(DVec3::new(x, y, (4.0 * x).sin() * y));
            }
        }
        let unbounded = interpolate(&cloud, &InterpOptions::default()).unwrap();
        let bounded = interpolate(
            &cloud,
            &InterpOptions { max_gap: Some(gap), ..InterpOptions::default() },
        )
        .unwrap();
        let gap_sq = gap * gap;
        let expected: Vec<DVec3> = unbounded
            .points
            .iter()
            .copied()
            .filter(|n| {
                cloud.iter().any(|p| {
                    let (dx, dy) = (n.x - p.x, n.y - p.y);
                    dx * dx + dy * dy <= gap_sq
                })
            })
            .collect();
        prop_assert_eq!(bounded.nodes_too_far, unbounded.points.len() - expected.len());
        prop_assert_eq!(&bounded.points, &expected);
        prop_assert_eq!(bounded.nodes_outside, unbounded.nodes_outside + bounded.nodes_too_far);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// `point_spacing` follows its definition (distinct occupied cells of twice the Eq. 3-5
    /// spacing, counted here with a set), on compact clouds and on thin strips alike.
    #[test]
    fn point_spacing_counts_the_occupied_cells(
        seed in 1u64..10_000,
        count in 3usize..3000,
        aspect in prop::sample::select(vec![1.0, 0.3, 1e-3, 1e-7]),
    ) {
        let mut rng = TestRng::new(seed);
        let cloud: Vec<DVec3> = (0..count)
            .map(|_| DVec3::new(rng.uniform() * 2.0, rng.uniform() * 2.0 * aspect, 0.0))
            .collect();
        let (min_x, min_y, max_x, max_y) = bbox(&cloud);
        let cell = eq_3_5_spacing(cloud.len(), max_x - min_x, max_y - min_y) * 2.0;
        let cells: BTreeSet<(u64, u64)> = cloud
            .iter()
            .map(|p| (((p.x - min_x) / cell) as u64, ((p.y - min_y) / cell) as u64))
            .collect();
        let expected = (cells.len() as f64 * cell * cell / cloud.len() as f64).sqrt();
        prop_assert_eq!(gtd_interp::point_spacing(&cloud), Some(expected));
    }
}
