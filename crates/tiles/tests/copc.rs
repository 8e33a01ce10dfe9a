//! A tiled run over a COPC file read by its octree equals the spilled tiled run over the same
//! points as plain LAZ (same order), bit for bit; a small tile decodes a small part of the
//! file.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use glam::DVec3;
use gtd_io::{open_point_source, CopcStream, ReadLimits};
use gtd_pipeline::{Pipeline, TilePlan};
use gtd_test_support::copc::write_copc;
use gtd_test_support::SplitMix64;
use gtd_tiles::{
    copc_context, encode_result, read_copc_tile, run_copc_tiles, run_streamed_tiles,
    stream_context, CopcTileReader,
};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-tiles-copc-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `w` m × `h` m field at ~2 cm with domes, tilted (the terrain frame rotates).
fn field(w: f64, h: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = SplitMix64::new(seed);
    let domes: Vec<(f64, f64, f64)> = (0..(w * h * 2.0) as usize)
        .map(|_| {
            (
                rng.range(0.2, w - 0.2),
                rng.range(0.2, h - 0.2),
                rng.range(0.08, 0.2),
            )
        })
        .collect();
    let (nx, ny) = ((w / 0.02) as i32, (h / 0.02) as i32);
    let mut points = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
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
            points.push([
                x + 100.0,
                y - 50.0,
                0.1 * x + 0.03 * y + top + 0.001 * rng.uniform(),
            ]);
        }
    }
    points
}

fn pipeline() -> Pipeline {
    let mut c = gtd_pipeline::preset("scenario4-prescan").unwrap();
    c.grid.voxel_size = 0.02;
    c.ground.window = 0.2;
    Pipeline::new(c).unwrap()
}

/// The same integers, scale and offset as plain LAZ (LAS 1.2, format 0), in the given order.
fn write_laz(path: &Path, raw: &[[i32; 3]], scale: f64, offset: [f64; 3]) {
    let mut builder = las::Builder::from((1, 2));
    builder.point_format = las::point::Format::new(0).unwrap();
    builder.point_format.is_compressed = true;
    let t = |a: usize| las::Transform {
        scale,
        offset: offset[a],
    };
    builder.transforms = las::Vector {
        x: t(0),
        y: t(1),
        z: t(2),
    };
    let header = builder.into_header().unwrap();
    let mut w = las::Writer::new(std::io::Cursor::new(Vec::new()), header).unwrap();
    for r in raw {
        let v = |a: usize| scale * f64::from(r[a]) + offset[a];
        w.write_point(las::Point {
            x: v(0),
            y: v(1),
            z: v(2),
            ..Default::default()
        })
        .unwrap();
    }
    std::fs::write(path, w.into_inner().unwrap().into_inner()).unwrap();
}

#[test]
fn a_tiled_copc_run_equals_the_spilled_run_of_the_same_points_as_laz() {
    let d = dir("equal");
    let w = write_copc(&field(2.4, 1.8, 7), 1e-4, 800, true).unwrap();
    let copc = d.join("field.copc.laz");
    std::fs::write(&copc, &w.bytes).unwrap();
    let laz = d.join("field.laz");
    write_laz(&laz, &w.raw, w.scale, w.offset);
    assert_eq!(
        gtd_io::read_las_file(&laz).unwrap().points,
        gtd_io::read_las_file(&copc).unwrap().points,
        "the same points in the same order"
    );
    let p = pipeline();
    let limits = ReadLimits::default();
    for tile in [0.6, 1.0] {
        let mut source = open_point_source(&laz, &limits).unwrap();
        let (ctx, digest) = stream_context(&p, source.as_mut()).unwrap();
        let plan = TilePlan::new(&ctx, tile, p.auto_halo()).unwrap();
        let spilled = run_streamed_tiles(&p, &ctx, &plan, source.as_mut(), |_, _| {}).unwrap();

        let mut stream = CopcStream::open(&copc, &limits).unwrap();
        let (cctx, cdigest, index) = copc_context(&p, &mut stream).unwrap();
        assert_eq!(cctx, ctx, "the same map context");
        assert_eq!(cdigest, digest, "the same input digest");
        assert_eq!(index.len(), w.nodes);
        let cplan = TilePlan::new(&cctx, tile, p.auto_halo()).unwrap();
        let by_octree =
            run_copc_tiles(&p, &cctx, &cplan, stream.file_mut(), &index, |_, _| {}).unwrap();
        assert_eq!(by_octree.len(), spilled.len());
        assert!(spilled.len() >= 4, "{} tiles", spilled.len());
        for (a, b) in spilled.iter().zip(&by_octree) {
            assert_eq!(a.tile, b.tile);
            assert_eq!(a.read_points, b.read_points);
            let bytes = |r: &gtd_pipeline::TileResult| {
                let mut r = r.clone();
                r.timings.clear();
                encode_result([0; 16], Some(&r), r.tile)
            };
            assert!(bytes(a) == bytes(b), "tile {:?} differs", a.tile);
        }
        let sa = p.stitch(&ctx, spilled).unwrap();
        let sb = p.stitch(&cctx, by_octree).unwrap();
        assert_eq!(sa.scores, sb.scores);
        assert_eq!(sa.targets, sb.targets);
        assert!(!sa.scores.is_empty());
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_small_tile_of_a_large_file_decodes_a_small_part_of_it() {
    let d = dir("small");
    let w = write_copc(&field(8.0, 6.0, 3), 1e-4, 500, false).unwrap();
    let copc = d.join("big.copc.laz");
    std::fs::write(&copc, &w.bytes).unwrap();
    let p = pipeline();
    let mut stream = CopcStream::open(&copc, &ReadLimits::default()).unwrap();
    let (ctx, _, index) = copc_context(&p, &mut stream).unwrap();
    let plan = TilePlan::new(&ctx, 0.5, p.auto_halo()).unwrap();
    let total = stream.file().declared_points();
    let file_points: Vec<DVec3> = w.points.iter().map(|p| DVec3::from_array(*p)).collect();
    let mut most = 0u64;
    for &t in plan.tiles.iter().step_by(7) {
        let read = read_copc_tile(&ctx, &plan, stream.file_mut(), &index, t).unwrap();
        // Exactly the file's points in the box, in file order.
        let (lo, hi) = plan.read_box(t);
        let want: Vec<DVec3> = file_points
            .iter()
            .copied()
            .filter(|&q| {
                let g = ctx.lattice_of(ctx.frame.to_terrain(q));
                (lo[0]..=hi[0]).contains(&g[0]) && (lo[1]..=hi[1]).contains(&g[1])
            })
            .collect();
        assert_eq!(read.points, want, "tile {t:?}");
        assert!(read.decoded >= read.points.len() as u64);
        most = most.max(read.decoded);
    }
    // A 0.5 m tile (with its halo) of an 8 m × 6 m map: a small share of the file's points.
    eprintln!("the largest tile read decoded {most} of the file's {total} points");
    assert!(most * 6 < total, "decoded {most} of {total}");
    let _ = std::fs::remove_dir_all(&d);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(6))]
    /// Any field, node size and tile size: every tile reads exactly the file's points in its
    /// read box, in file order.
    #[test]
    fn every_tile_reads_the_files_points_in_its_box_in_file_order(
        seed: u64, cap in 50usize..3000, tile in 0.3f64..1.5, sub_pages: bool,
    ) {
        let w = write_copc(&field(1.6, 1.2, seed), 1e-4, cap, sub_pages).unwrap();
        let d = dir(&format!("prop-{seed}-{cap}"));
        let copc = d.join("f.copc.laz");
        std::fs::write(&copc, &w.bytes).unwrap();
        let p = pipeline();
        let mut stream = CopcStream::open(&copc, &ReadLimits::default()).unwrap();
        let (ctx, _, index) = copc_context(&p, &mut stream).unwrap();
        let plan = TilePlan::new(&ctx, tile, p.auto_halo()).unwrap();
        let file_points: Vec<DVec3> = w.points.iter().map(|p| DVec3::from_array(*p)).collect();
        let mut reader = CopcTileReader::default();
        let (mut alone, mut kept) = (0, 0);
        for &t in &plan.tiles {
            let read = read_copc_tile(&ctx, &plan, stream.file_mut(), &index, t).unwrap();
            // The reader that keeps the previous tile's nodes reads the same points.
            let again = reader.read(&ctx, &plan, stream.file_mut(), &index, t).unwrap();
            proptest::prop_assert_eq!(&again.points, &read.points);
            alone += read.decoded;
            kept += again.decoded;
            let (lo, hi) = plan.read_box(t);
            let want: Vec<DVec3> = file_points
                .iter()
                .copied()
                .filter(|&q| {
                    let g = ctx.lattice_of(ctx.frame.to_terrain(q));
                    (lo[0]..=hi[0]).contains(&g[0]) && (lo[1]..=hi[1]).contains(&g[1])
                })
                .collect();
            proptest::prop_assert_eq!(read.points, want);
        }
        proptest::prop_assert!(kept <= alone);
        let _ = std::fs::remove_dir_all(&d);
    }
}
