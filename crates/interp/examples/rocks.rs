//! Times `interpolate` on a real cloud as the pipeline feeds it (1 cm downsampling, terrain
//! frame) and prints a digest of the output bits, to check that optimisations change nothing:
//! `cargo run --release -p gtd-interp --example rocks -- [file.pcd] [runs] [thesis|gtd]`
//! (`gtd`: bounded by max_gap = `GAP_SPACINGS` point spacings, as the pipeline's method `gtd`).
#![allow(clippy::unwrap_used, clippy::expect_used)]
use gtd_interp::{interpolate, InterpOptions, Interpolation};
use gtd_plane::{terrain_frame, OrientationPolicy};
use std::time::{Duration, Instant};

/// FNV-1a over every output bit (coordinates, spacing, dims, outside count).
fn digest(result: &Interpolation) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325_u64;
    let mut eat = |word: u64| {
        for byte in word.to_le_bytes() {
            hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for p in &result.points {
        eat(p.x.to_bits());
        eat(p.y.to_bits());
        eat(p.z.to_bits());
    }
    eat(result.spacing.to_bits());
    eat(result.grid_dims.0 as u64);
    eat(result.grid_dims.1 as u64);
    eat(result.nodes_outside as u64);
    eat(result.nodes_too_far as u64);
    hash
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().filter(|a| !a.is_empty()).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/artificial_rocks.pcd"
        )
        .into()
    });
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20);
    let gtd = args.next().is_some_and(|m| m == "gtd");
    let cloud = gtd_io::read_cloud_file(std::path::Path::new(&path)).expect("readable cloud");
    let points = gtd_merge::voxel_downsample(&cloud.points, 0.01).unwrap();
    let (frame, _) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
    let terrain = frame.to_terrain_all(&points);
    let mut best = Duration::MAX;
    let mut first = None;
    let mut last = None;
    for _ in 0..runs {
        let start = Instant::now();
        let options = InterpOptions {
            max_gap: gtd
                .then(|| gtd_interp::point_spacing(&terrain).map(|s| gtd_interp::GAP_SPACINGS * s))
                .flatten(),
            ..InterpOptions::default()
        };
        let result = interpolate(&terrain, &options).unwrap();
        let elapsed = start.elapsed();
        best = best.min(elapsed);
        // The pipeline calls it once per cloud: the first (cold) call is what it pays.
        first.get_or_insert(elapsed);
        last = Some(result);
    }
    let result = last.unwrap();
    println!(
        "{} -> {} points -> {} nodes ({:?}), first call {:?}, min of {runs}: {best:?}, digest {:016x}",
        cloud.points.len(),
        terrain.len(),
        result.points.len(),
        result.grid_dims,
        first.unwrap_or_default(),
        digest(&result)
    );
}
