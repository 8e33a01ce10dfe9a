//! Tiles (docs/METHOD.md "Tiles"): a map cut into tiles with the derived halo, run tile by
//! tile and stitched, equals the untiled run in the same map context voxel for voxel and
//! target for target, for tile sizes 1.5–6 m and in any tile order; a halo smaller than the
//! derived one does not.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_pipeline::{preset, Config, Detection, MapContext, Method, Pipeline, TilePlan};
use gtd_test_support::SplitMix64;

/// A 4.6 m × 3.4 m field sampled every ~2 cm: a gentle slope, undulation, and 30 domes of
/// radius 0.08–0.22 m scattered over it (many across tile borders).
fn field(seed: u64) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(seed);
    let domes: Vec<(f64, f64, f64)> = (0..30)
        .map(|_| {
            (
                rng.range(0.2, 4.4),
                rng.range(0.2, 3.2),
                rng.range(0.08, 0.22),
            )
        })
        .collect();
    let (nx, ny) = (230, 170);
    let mut points = Vec::with_capacity(nx * ny);
    for i in 0..nx {
        for j in 0..ny {
            let x = (i as f64 + rng.uniform()) * 0.02;
            let y = (j as f64 + rng.uniform()) * 0.02;
            let top = domes
                .iter()
                .map(|&(cx, cy, r)| {
                    (r * r - (x - cx).powi(2) - (y - cy).powi(2))
                        .max(0.0)
                        .sqrt()
                })
                .fold(0.0, f64::max);
            let floor = 0.03 * x + 0.02 * (1.7 * y).sin();
            points.push(DVec3::new(x, y, floor + top + 0.001 * rng.uniform()));
        }
    }
    points
}

fn config() -> Config {
    let mut c = preset("scenario4-prescan").unwrap();
    c.method = Method::Gtd;
    c.grid.voxel_size = 0.02;
    c.ground.window = 0.2;
    c.preprocess.interpolate = false;
    c
}

fn tiled(
    p: &Pipeline,
    ctx: &MapContext,
    cloud: &[DVec3],
    tile: f64,
    halo: f64,
    reverse: bool,
) -> Detection {
    let plan = TilePlan::new(ctx, tile, halo).unwrap();
    let mut order = plan.tiles.clone();
    if reverse {
        order.reverse();
    }
    let results = order
        .iter()
        .filter_map(|&t| match p.run_tile(ctx, &plan, t, cloud) {
            Ok(r) => Some(r),
            // A tile whose box holds no point (a corner of the extent) contributes nothing.
            Err(gtd_pipeline::PipelineError::Stage { stage: "tiles", .. }) => None,
            Err(e) => panic!("tile {t:?}: {e}"),
        })
        .collect();
    p.stitch(ctx, results).unwrap()
}

/// Every difference between two detections, as text (empty when equal).
fn differences(a: &Detection, b: &Detection) -> Vec<String> {
    let mut out = Vec::new();
    if a.scores.len() != b.scores.len() {
        out.push(format!("pivots {} vs {}", a.scores.len(), b.scores.len()));
    }
    let lattice = |d: &Detection, i: usize| d.grid.lattice_index(d.scores[i].index);
    for i in 0..a.scores.len().min(b.scores.len()) {
        let (sa, sb) = (&a.scores[i], &b.scores[i]);
        if lattice(a, i) != lattice(b, i)
            || sa.ssv != sb.ssv
            || sa.gsv != sb.gsv
            || sa.graspability.to_bits() != sb.graspability.to_bits()
            || a.ground[i] != b.ground[i]
            || a.grasp.get(i) != b.grasp.get(i)
        {
            out.push(format!(
                "pivot {i} at {:?}: {sa:?} vs {sb:?} (ground {} vs {})",
                lattice(a, i),
                a.ground[i],
                b.ground[i]
            ));
        }
    }
    if a.combined != b.combined {
        out.push(format!(
            "combined {} vs {}",
            a.combined.len(),
            b.combined.len()
        ));
    }
    if a.targets != b.targets {
        out.push(format!(
            "targets {} vs {}",
            a.targets.len(),
            b.targets.len()
        ));
    }
    let bits = |d: &Detection| -> Vec<[u64; 3]> {
        d.surface_cloud
            .iter()
            .map(|p| p.to_array().map(f64::to_bits))
            .collect()
    };
    if bits(a) != bits(b) {
        out.push("surface points differ".into());
    }
    // Curvature: class and neighbour count exactly; k1, k2 to 1e-9 relative. gtd-convex sums a
    // point's neighbours in the order of its own uniform grid, anchored at the cloud's minimum,
    // so a tile's sums may differ from the untiled ones in the last bits (docs/METHOD.md
    // "Tiles"); every flag and target above is compared bit for bit.
    let (ka, kb): (Vec<_>, Vec<_>) = (
        a.curvature.iter().flatten().collect(),
        b.curvature.iter().flatten().collect(),
    );
    let close = |x: f64, y: f64| {
        x.to_bits() == y.to_bits() || (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-9)
    };
    let curvature_differs = ka.len() != kb.len()
        || ka.iter().zip(&kb).any(|(x, y)| {
            x.class != y.class
                || x.neighbors != y.neighbors
                || !close(x.k1, y.k1)
                || !close(x.k2, y.k2)
        });
    if curvature_differs {
        out.push("curvature differs".into());
    }
    if a.grid
        .iter_solid()
        .map(|c| a.grid.lattice_index(c))
        .collect::<Vec<_>>()
        != b.grid
            .iter_solid()
            .map(|c| b.grid.lattice_index(c))
            .collect::<Vec<_>>()
    {
        out.push("occupancy differs".into());
    }
    out
}

#[test]
fn tiled_equals_untiled_for_tile_sizes_from_1_5_to_6_m_in_any_order() {
    let cloud = field(7);
    let p = Pipeline::new(config()).unwrap();
    let ctx = p.map_context(&cloud).unwrap();
    let untiled = p.run_in_context(&ctx, &cloud).unwrap();
    // The field is not trivial: targets, ground and graspable pivots on it.
    assert!(
        untiled.targets.len() >= 5,
        "{} targets",
        untiled.targets.len()
    );
    assert!(untiled.ground.iter().any(|g| *g) && untiled.ground.iter().any(|g| !*g));
    let halo = p.auto_halo();
    for (tile, reverse) in [(1.5, false), (1.5, true), (2.5, false), (6.0, false)] {
        let d = tiled(&p, &ctx, &cloud, tile, halo, reverse);
        let diff = differences(&untiled, &d);
        assert!(
            diff.is_empty(),
            "tile {tile} m: {} differences, first {:?}",
            diff.len(),
            &diff[..diff.len().min(5)]
        );
    }
}

#[test]
fn a_halo_smaller_than_the_derived_one_breaks_equality() {
    let cloud = field(11);
    let p = Pipeline::new(config()).unwrap();
    let ctx = p.map_context(&cloud).unwrap();
    let untiled = p.run_in_context(&ctx, &cloud).unwrap();
    let halo = p.auto_halo();
    // A tenth of the derived halo: less than the mask's and the grasp neighbourhood's reach.
    let short = tiled(&p, &ctx, &cloud, 1.5, 0.1 * halo, false);
    assert!(!differences(&untiled, &short).is_empty());
}

#[test]
fn the_derived_halo_covers_every_stage_reach() {
    let p = Pipeline::new(config()).unwrap();
    let c = p.config();
    let halo = p.auto_halo();
    // The ground opening's reach (erosion + dilation over the window) dominates here.
    assert!(halo >= 2.0 * c.ground.window + 2.0 * c.ground_cell());
    assert!(halo >= c.curvature_radius());
    assert!(halo >= p.mask().half() as f64 * c.grid.voxel_size);
}

#[test]
fn tiles_refuse_interpolation_and_method_thesis() {
    let cloud = field(3);
    let mut c = config();
    c.preprocess.interpolate = true;
    let p = Pipeline::new(c).unwrap();
    assert!(p.map_context(&cloud).is_err());
    let mut c = config();
    c.method = Method::Thesis;
    assert!(Pipeline::new(c).unwrap().map_context(&cloud).is_err());
}

/// The frame of a bounded subsample (one centroid per 5 cm cube) is close to the full-cloud
/// frame, and a map context built on it is as good a reference: its tiles equal its untiled
/// run.
#[test]
fn the_subsample_frame_is_close_to_the_full_frame_and_tiles_agree_in_it() {
    let cloud = field(7);
    let p = Pipeline::new(config()).unwrap();
    let full = p.map_context(&cloud).unwrap();
    let mut sample = gtd_pipeline::FrameSample::new(gtd_pipeline::FrameSample::DEFAULT_LEAF);
    for chunk in cloud.chunks(4096) {
        sample.add(chunk);
    }
    assert!(sample.len() < cloud.len() / 4, "{} cubes", sample.len());
    let (frame, diagnostics) = p.frame_from_sample(&sample.points()).unwrap();
    let mut extent = gtd_pipeline::ExtentAccumulator::default();
    for chunk in cloud.chunks(4096) {
        extent.add(&frame, chunk);
    }
    let ctx = MapContext::new(frame, diagnostics, 0.02, &extent).unwrap();
    let angle = full
        .frame
        .z_axis()
        .angle_between(ctx.frame.z_axis())
        .to_degrees();
    let dz: Vec<f64> = cloud
        .iter()
        .map(|&q| ctx.frame.to_terrain(q).z - full.frame.to_terrain(q).z)
        .collect();
    let mean = dz.iter().sum::<f64>() / dz.len() as f64;
    let spread_mm = dz.iter().map(|d| (d - mean).abs()).fold(0.0, f64::max) * 1e3;
    eprintln!("subsample frame vs full: {angle:.4}° tilt, {spread_mm:.2} mm height difference across the map, {:.2} mm offset", mean * 1e3);
    assert!(angle < 0.2, "{angle}°");
    assert!(spread_mm < 10.0, "{spread_mm} mm");

    let untiled = p.run_in_context(&ctx, &cloud).unwrap();
    let d = tiled(&p, &ctx, &cloud, 2.5, p.auto_halo(), false);
    let diff = differences(&untiled, &d);
    assert!(diff.is_empty(), "{diff:?}");
}
