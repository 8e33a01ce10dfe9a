//! Whole-pipeline invariance properties (small clouds).
//!
//! Quantization effects, documented: downsampling bins points in axis-aligned leaves of the
//! INPUT frame, so a rigid motion of the input changes which points share a leaf; the exact
//! rigid-motion property is therefore checked with downsampling off, and with it on only the
//! score distribution is compared. Voxelization happens in the terrain frame, which moves with
//! the cloud when the viewpoint and up hint move with it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DMat3, DQuat, DVec3};
use gtd_pipeline::{preset, Config, Detection, OrientationModeName, Pipeline};
use proptest::prelude::*;

/// A 0.5 m square patch with two domes, jittered lattice at ~1 cm (deterministic per seed).
fn terrain(seed: u64) -> Vec<DVec3> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pts = Vec::new();
    for i in 0..50 {
        for j in 0..50 {
            let x = i as f64 * 0.01 + (next() - 0.5) * 0.004;
            let y = j as f64 * 0.01 + (next() - 0.5) * 0.004;
            let d1 = (0.0144 - (x - 0.2).powi(2) - (y - 0.25).powi(2))
                .max(0.0)
                .sqrt();
            let d2 = 0.6
                * (0.0064 - (x - 0.38).powi(2) - (y - 0.3).powi(2))
                    .max(0.0)
                    .sqrt();
            pts.push(DVec3::new(x, y, d1.max(d2) + 0.001 * next()));
        }
    }
    pts
}

fn config(downsample: bool) -> Config {
    let mut c = preset("scenario4-prescan").unwrap();
    c.preprocess.downsample = downsample;
    c.curvature.enabled = false;
    c.matching.ground_threshold = -1.0;
    // The viewpoint rule with a viewpoint off to the side and above: well conditioned, and it
    // moves with the cloud.
    c.orientation.mode = OrientationModeName::Viewpoint;
    c.orientation.viewpoint = [0.25, -0.8, 1.2];
    c
}

fn scores(d: &Detection) -> Vec<(u64, u32, u32)> {
    d.scores
        .iter()
        .map(|s| (s.graspability.to_bits(), s.ssv, s.gsv))
        .collect()
}

fn run(c: Config, cloud: &[DVec3]) -> Detection {
    Pipeline::new(c).unwrap().run(cloud).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]

    #[test]
    fn rigid_motion_leaves_terrain_frame_scores_unchanged(
        seed in 1u64..1000,
        axis in (-1.0f64..1.0, -1.0f64..1.0, 0.2f64..1.0),
        angle in -3.0f64..3.0,
        t in (-5.0f64..5.0, -5.0f64..5.0, -2.0f64..2.0),
    ) {
        let cloud = terrain(seed);
        let rotation = DMat3::from_quat(DQuat::from_axis_angle(DVec3::from(axis).normalize(), angle));
        let translation = DVec3::from(t);
        let moved: Vec<DVec3> = cloud.iter().map(|p| rotation * *p + translation).collect();
        let base = config(false);
        let mut moved_config = base.clone();
        moved_config.orientation.viewpoint =
            (rotation * DVec3::from_array(base.orientation.viewpoint) + translation).to_array();
        let a = run(base, &cloud);
        let b = run(moved_config, &moved);
        prop_assert_eq!(a.grid.dims(), b.grid.dims());
        // The voxel counts are exact; method gtd's surface score (floating point on the moved
        // points) agrees to rounding.
        let counts = |d: &Detection| d.scores.iter().map(|s| (s.ssv, s.gsv)).collect::<Vec<_>>();
        prop_assert_eq!(counts(&a), counts(&b));
        for (sa, sb) in a.scores.iter().zip(&b.scores) {
            prop_assert!((sa.graspability - sb.graspability).abs() < 1e-6,
                "{} vs {}", sa.graspability, sb.graspability);
        }

        // With downsampling on, leaves are input-frame aligned: compare the distributions.
        let mut on = config(true);
        let a = run(on.clone(), &cloud);
        on.orientation.viewpoint = (rotation * DVec3::from_array(on.orientation.viewpoint) + translation).to_array();
        let b = run(on, &moved);
        let mean = |d: &Detection| d.scores.iter().map(|s| s.graspability).sum::<f64>() / d.scores.len() as f64;
        prop_assert!((mean(&a) - mean(&b)).abs() < 0.05, "{} vs {}", mean(&a), mean(&b));
    }

    #[test]
    fn shuffling_and_duplicating_points_change_nothing(seed in 1u64..1000, shuffle_seed in any::<u64>()) {
        let cloud = terrain(seed);
        let mut shuffled = cloud.clone();
        // Fisher-Yates with a xorshift generator.
        let mut s = shuffle_seed | 1;
        for i in (1..shuffled.len()).rev() {
            s ^= s << 13; s ^= s >> 7; s ^= s << 17;
            shuffled.swap(i, (s % (i as u64 + 1)) as usize);
        }
        let doubled: Vec<DVec3> = cloud.iter().flat_map(|p| [*p, *p]).collect();
        let a = run(config(true), &cloud);
        let b = run(config(true), &shuffled);
        let c = run(config(true), &doubled);
        prop_assert_eq!(&a.terrain_cloud, &b.terrain_cloud);
        prop_assert_eq!(scores(&a), scores(&b));
        // Voxel counts exact; method gtd's surface G_P (floating point on the downsampled
        // centroids of the doubled cloud) to rounding.
        let counts = |d: &Detection| d.scores.iter().map(|s| (s.ssv, s.gsv)).collect::<Vec<_>>();
        prop_assert_eq!(counts(&a), counts(&c));
        for (sa, sc) in a.scores.iter().zip(&c.scores) {
            prop_assert!((sa.graspability - sc.graspability).abs() < 1e-6,
                "{} vs {}", sa.graspability, sc.graspability);
        }
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let cloud = terrain(7);
    let mut c = preset("scenario4-realtime").unwrap();
    c.curvature.radius = Some(0.05);
    let pipeline = Pipeline::new(c).unwrap();
    let on = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| pipeline.run(&cloud).unwrap())
    };
    let (a, b) = (on(1), on(3));
    assert_eq!(scores(&a), scores(&b));
    assert_eq!(a.surface_cloud, b.surface_cloud);
    assert_eq!(a.combined, b.combined);
    let bits = |d: &Detection| -> Vec<u64> {
        d.curvature
            .as_ref()
            .unwrap()
            .iter()
            .flat_map(|k| [k.k1.to_bits(), k.k2.to_bits()])
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.targets, b.targets);
}

#[test]
fn presets_round_trip_through_toml() {
    for name in gtd_pipeline::PRESET_NAMES {
        let c = preset(name).unwrap();
        let back = Config::from_toml(&c.to_toml()).unwrap();
        assert_eq!(c, back, "{name}");
    }
    assert_eq!(Config::default(), preset("scenario4-prescan").unwrap());
}

#[test]
fn config_errors_name_the_key() {
    let e = Config::from_toml("[grid]\nvoxel_size = -1.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid.voxel_size"), "{e}");
    let e = Config::from_toml("[matching]\ntvs = 3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("tvs"), "{e}");
    let e = Config::from_toml("[gripper]\npreset = \"octopus\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("octopus"), "{e}");
}

#[test]
fn flat_ground_is_flagged_and_domes_score() {
    let cloud = terrain(3);
    let mut c = config(true);
    // The zero-plane threshold and this stage order are method `thesis`'s.
    c.method = gtd_pipeline::Method::Thesis;
    c.matching.ground_threshold = -0.01;
    let d = run(c, &cloud);
    assert!(d.ground.iter().any(|g| *g));
    assert!(d.ground.iter().any(|g| !*g));
    assert!(d
        .scores
        .iter()
        .all(|s| (0.0..=1.0).contains(&s.graspability)));
    let stages: Vec<&str> = d.timings.iter().map(|t| t.stage).collect();
    assert_eq!(
        stages,
        [
            "filter",
            "downsample",
            "plane",
            "interpolate",
            "voxelize",
            "matching",
            "ground"
        ]
    );
}

#[test]
fn candidate_scope_gives_the_same_targets_as_the_full_curvature_map() {
    let cloud = terrain(11);
    let mut all = preset("scenario4-prescan").unwrap();
    all.curvature.radius = Some(0.05);
    all.matching.ground_threshold = -1.0;
    let mut near = all.clone();
    near.curvature.scope = gtd_pipeline::CurvatureScope::Candidates;
    let a = run(all, &cloud);
    let b = run(near, &cloud);
    assert!(!a.targets.is_empty());
    assert_eq!(a.combined, b.combined);
    assert_eq!(a.targets, b.targets);
    assert!(b.curvature_evaluated < a.curvature_evaluated);
    // Where the candidate scope evaluated, it agrees with the full map bit for bit.
    for (x, y) in a
        .curvature
        .as_ref()
        .unwrap()
        .iter()
        .zip(b.curvature.as_ref().unwrap())
    {
        if y.neighbors > 0 {
            assert_eq!(
                (x.k1.to_bits(), x.k2.to_bits(), x.class),
                (y.k1.to_bits(), y.k2.to_bits(), y.class)
            );
        }
    }
}
