//! Profiling driver for `compute_curvature` on the bench terrain (103 041 points at 1 cm, default
//! parameters), e.g. `RAYON_NUM_THREADS=1 valgrind --tool=callgrind
//! target/release/examples/profile_curvature 1`. Arguments: repetitions (prints the best wall
//! time) and an optional output file with one line per point, to diff results between builds.
//! With `GTD_PROFILE_NEAR=1` it times the pipeline's restricted path instead: `points_near` of
//! the bench's "graspable" points (z > 5 mm) within 0.015 m, then `compute_curvature_at` there
//! (the output file then has one line per evaluated point).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use glam::{DVec2, DVec3};
use gtd_convex::{
    compute_curvature, compute_curvature_at, points_near, CurvatureParams, SurfaceClass,
};
use std::io::Write;

fn terrain() -> Vec<DVec3> {
    let shapes: Vec<(DVec2, f64)> = (0..4)
        .flat_map(|i| (0..4).map(move |j| (i, j)))
        .map(|(i, j)| {
            let centre = DVec2::new(-1.2 + 0.8 * f64::from(i), -1.2 + 0.8 * f64::from(j));
            (centre, 0.10 + 0.05 * f64::from((i + j) % 4))
        })
        .collect();
    let half = 160;
    let mut points = Vec::new();
    for j in -half..=half {
        for i in -half..=half {
            let xy = DVec2::new(f64::from(i), f64::from(j)) * 0.01;
            let z = shapes
                .iter()
                .map(|&(c, r)| (r * r - (xy - c).length_squared()).max(0.0).sqrt())
                .fold(0.0, f64::max);
            points.push(xy.extend(z));
        }
    }
    points
}

fn main() {
    let points = terrain();
    let reps: usize = std::env::args().nth(1).map_or(1, |s| s.parse().unwrap());
    let params = CurvatureParams::default();
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    let near = std::env::var_os("GTD_PROFILE_NEAR").is_some();
    let graspable: Vec<DVec3> = points.iter().copied().filter(|p| p.z > 0.005).collect();
    for _ in 0..reps {
        let t = std::time::Instant::now();
        out = if near {
            let queries = points_near(&points, &graspable, 0.015).unwrap();
            compute_curvature_at(&points, &queries, &params).unwrap()
        } else {
            compute_curvature(&points, &params).unwrap()
        };
        best = best.min(t.elapsed().as_secs_f64());
    }
    let peaks = out
        .iter()
        .filter(|c| c.class == SurfaceClass::ConvexPeak)
        .count();
    eprintln!(
        "{} points evaluated, {peaks} peaks, best {:.2} ms",
        out.len(),
        best * 1e3
    );
    if let Some(path) = std::env::args().nth(2) {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        for c in &out {
            writeln!(
                f,
                "{:?} {} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
                c.class, c.neighbors, c.k1, c.k2, c.normal.x, c.normal.y, c.normal.z
            )
            .unwrap();
        }
    }
}
