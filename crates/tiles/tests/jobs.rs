//! A map file run tile by tile as a distributed runner does (spill files, a decoded job per
//! worker, result files written once, reused, stitched) equals the CLI's in-process streamed
//! run; a corrupt result is recomputed, a result of another input is not reused.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use glam::DVec3;
use gtd_io::{open_point_source, ReadLimits};
use gtd_pipeline::{Pipeline, TilePlan};
use gtd_test_support::SplitMix64;
use gtd_tiles::{
    collect_results, encode_result, result_name, run_job_tile, run_streamed_tiles, spill_group,
    spill_name, stream_context, TileJob, TileOutcome, TilesError,
};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-tiles-jobs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 2.4 m × 1.8 m field at ~2 cm with 8 domes, as binary PCD (f64).
fn field(path: &Path, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let domes: Vec<(f64, f64, f64)> = (0..8)
        .map(|_| {
            (
                rng.range(0.2, 2.2),
                rng.range(0.2, 1.6),
                rng.range(0.08, 0.2),
            )
        })
        .collect();
    let mut points = Vec::new();
    for i in 0..120 {
        for j in 0..90 {
            let x = (f64::from(i) + rng.uniform()) * 0.02;
            let y = (f64::from(j) + rng.uniform()) * 0.02;
            let top = domes
                .iter()
                .map(|&(cx, cy, r)| {
                    (r * r - (x - cx).powi(2) - (y - cy).powi(2))
                        .max(0.0)
                        .sqrt()
                })
                .fold(0.0, f64::max);
            points.push(DVec3::new(x, y, 0.02 * x + top + 0.001 * rng.uniform()));
        }
    }
    let mut bytes = Vec::new();
    gtd_io::write_pcd_with(&mut bytes, &points, &[], gtd_io::PcdFormat::Binary, true).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn pipeline() -> Pipeline {
    let mut c = gtd_pipeline::preset("scenario4-prescan").unwrap();
    c.grid.voxel_size = 0.02;
    c.ground.window = 0.2;
    Pipeline::new(c).unwrap()
}

/// Every output-relevant field of a stitched detection, bit for bit.
fn fingerprint(d: &gtd_pipeline::Detection) -> Vec<u64> {
    let mut v: Vec<u64> = Vec::new();
    for s in &d.scores {
        v.extend(s.index.map(|i| i as u64));
        v.extend([
            s.graspability.to_bits(),
            s.g_raw.to_bits(),
            u64::from(s.ssv),
        ]);
    }
    v.extend(d.ground.iter().map(|&g| u64::from(g)));
    v.extend(d.combined.iter().map(|&i| i as u64));
    for p in d.terrain_cloud.iter().chain(&d.surface_cloud) {
        v.extend(p.to_array().map(f64::to_bits));
    }
    for t in &d.targets {
        v.extend([t.rank as u64, t.members as u64, t.score.to_bits()]);
        v.extend(t.best_terrain.to_array().map(f64::to_bits));
    }
    for k in d.curvature.iter().flatten() {
        v.extend([k.k1.to_bits(), k.k2.to_bits(), u64::from(k.neighbors)]);
    }
    v
}

#[test]
fn jobs_on_workers_equal_the_in_process_streamed_run_and_results_are_reused() {
    let d = dir("equal");
    let cloud = d.join("field.pcd");
    field(&cloud, 3);
    let p = pipeline();
    let limits = ReadLimits::default();
    let mut source = open_point_source(&cloud, &limits).unwrap();
    let (ctx, digest) = stream_context(&p, source.as_mut()).unwrap();
    let (tile, halo) = (0.8, p.auto_halo());
    let plan = TilePlan::new(&ctx, tile, halo).unwrap();
    assert!(plan.tiles.len() >= 6, "{}", plan.tiles.len());
    let reference = run_streamed_tiles(&p, &ctx, &plan, source.as_mut(), |_, _| {}).unwrap();
    let reference = p.stitch(&ctx, reference).unwrap();
    assert!(!reference.targets.is_empty());

    // The client: the job, the spill files (two groups, as with more than SPILL_FILES tiles).
    let job = TileJob::new(p.config().clone(), &ctx, tile, halo, digest);
    let bytes = job.encode().unwrap();
    let spill = d.join("spill");
    std::fs::create_dir_all(&spill).unwrap();
    let (first, second) = plan.tiles.split_at(plan.tiles.len() / 2);
    for group in [second, first] {
        spill_group(&ctx, &plan, source.as_mut(), group, &|t| {
            spill.join(spill_name(t))
        })
        .unwrap();
    }
    // The workers, tiles in reverse order, each from the job's bytes alone.
    let work = d.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let run_all = || {
        plan.tiles
            .iter()
            .rev()
            .map(|&t| {
                let job = TileJob::decode(&bytes).unwrap();
                run_job_tile(
                    &job,
                    t,
                    &spill.join(spill_name(t)),
                    &work.join(result_name(t)),
                )
                .unwrap()
            })
            .collect::<Vec<_>>()
    };
    assert!(run_all().iter().all(|o| *o == TileOutcome::Computed));
    let stitched = p
        .stitch(&ctx, collect_results(&job, &work, &plan.tiles).unwrap())
        .unwrap();
    assert_eq!(fingerprint(&stitched), fingerprint(&reference));

    // A re-run reuses every result, even without the spill files.
    std::fs::remove_dir_all(&spill).unwrap();
    assert!(run_all().iter().all(|o| *o == TileOutcome::Reused));

    // A torn result is recomputed; a result of another input is neither reused nor collected.
    let t = plan.tiles[1];
    let path = work.join(result_name(t));
    let full = std::fs::read(&path).unwrap();
    std::fs::write(&path, &full[..full.len() / 2]).unwrap();
    assert!(matches!(
        collect_results(&job, &work, &plan.tiles),
        Err(TilesError::MissingResult { .. })
    ));
    std::fs::create_dir_all(&spill).unwrap();
    spill_group(&ctx, &plan, source.as_mut(), &[t], &|t| {
        spill.join(spill_name(t))
    })
    .unwrap();
    let o = run_job_tile(&job, t, &spill.join(spill_name(t)), &path).unwrap();
    assert_eq!(o, TileOutcome::Computed);
    // The same result (stage times aside).
    let key = job.tile_key(t).unwrap();
    let untimed = |bytes: &[u8]| {
        let mut r = gtd_tiles::decode_result(bytes, key, t).unwrap();
        if let Some(r) = r.as_mut() {
            r.timings.clear();
        }
        encode_result(key, r.as_ref(), t)
    };
    assert!(untimed(&std::fs::read(&path).unwrap()) == untimed(&full));
    let mut other = job.clone();
    other.input_digest[3] ^= 1;
    assert!(collect_results(&other, &work, &plan.tiles).is_err());
    std::fs::write(&path, encode_result([0; 16], None, t)).unwrap();
    assert!(collect_results(&job, &work, &plan.tiles).is_err());
    // No temporary is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&work)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_input_digest_follows_the_points() {
    let d = dir("digest");
    let (a, b) = (d.join("a.pcd"), d.join("b.pcd"));
    field(&a, 3);
    field(&b, 4);
    let p = pipeline();
    let limits = ReadLimits::default();
    let digest = |path: &Path| {
        let mut s = open_point_source(path, &limits).unwrap();
        stream_context(&p, s.as_mut()).unwrap().1
    };
    assert_eq!(digest(&a), digest(&a));
    assert_ne!(digest(&a), digest(&b));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_spill_file_of_a_partial_record_is_refused() {
    let d = dir("spill");
    let p = d.join("x.bin");
    std::fs::write(&p, [0u8; 25]).unwrap();
    assert!(matches!(
        gtd_tiles::read_spill(&p),
        Err(TilesError::Corrupt { .. })
    ));
    std::fs::write(&p, [0u8; 48]).unwrap();
    assert_eq!(gtd_tiles::read_spill(&p).unwrap(), vec![DVec3::ZERO; 2]);
    let _ = std::fs::remove_dir_all(&d);
}

/// Writes `points` as LAS (or LAZ) with a 0.1 mm scale; returns the points the file holds.
fn write_las(path: &Path, points: &[DVec3], laz: bool) {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(0).unwrap();
    builder.point_format.is_compressed = laz;
    let t = las::Transform {
        scale: 1e-4,
        offset: 0.0,
    };
    builder.transforms = las::Vector { x: t, y: t, z: t };
    let header = builder.into_header().unwrap();
    let mut w = las::Writer::new(std::io::Cursor::new(Vec::new()), header).unwrap();
    for p in points {
        w.write_point(las::Point {
            x: p.x,
            y: p.y,
            z: p.z,
            ..Default::default()
        })
        .unwrap();
    }
    std::fs::write(path, w.into_inner().unwrap().into_inner()).unwrap();
}

#[test]
fn a_tiled_run_of_a_streamed_las_or_laz_equals_the_pcd_tiled_run() {
    let d = dir("las");
    let pcd = d.join("field.pcd");
    field(&pcd, 5);
    let points = gtd_io::read_cloud_file(&pcd).unwrap().points;
    let p = pipeline();
    let limits = ReadLimits::default();
    let tiled = |path: &Path| {
        let mut source = open_point_source(path, &limits).unwrap();
        let (ctx, digest) = stream_context(&p, source.as_mut()).unwrap();
        let plan = TilePlan::new(&ctx, 0.8, p.auto_halo()).unwrap();
        let results = run_streamed_tiles(&p, &ctx, &plan, source.as_mut(), |_, _| {}).unwrap();
        (fingerprint(&p.stitch(&ctx, results).unwrap()), digest)
    };
    for laz in [false, true] {
        let las = d.join(if laz { "field.laz" } else { "field.las" });
        write_las(&las, &points, laz);
        // The PCD of exactly the points the LAS holds (quantized to its scale), as f64.
        let quantized = gtd_io::read_cloud_file(&las).unwrap().points;
        assert_eq!(quantized.len(), points.len());
        let same = d.join("same.pcd");
        let mut bytes = Vec::new();
        gtd_io::write_pcd_with(&mut bytes, &quantized, &[], gtd_io::PcdFormat::Binary, true)
            .unwrap();
        std::fs::write(&same, bytes).unwrap();
        let (a, da) = tiled(&las);
        let (b, db) = tiled(&same);
        assert!(
            a == b,
            "laz {laz}: the LAS tiled run differs from the PCD's"
        );
        assert_eq!(da, db, "the same points, the same digest");
        assert!(a.len() > 1000);
    }
    let _ = std::fs::remove_dir_all(&d);
}
