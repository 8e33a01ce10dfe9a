//! Renders a synthetic map (flat ground with domes and cones, at 1 cm voxels) to PNG images
//! and the HTML viewer, for looking at the output and for the browser check.
//!
//! `cargo run -p gtd-render --example render_demo -- OUT_DIR [SIDE_M]`
//! (SIDE_M, default 1.5: the side of the square scene; 5.5 gives ~300 000 points.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use glam::DVec3;
use gtd_render::{
    encode_png, render_oblique, render_top, viewer_html, MapKind, MapPoint, TargetMark,
    DEFAULT_LONG_SIDE_PX,
};

/// Bumps of the scene: centre x, y, radius, height, dome (true) or cone.
const BUMPS: [(f64, f64, f64, f64, bool); 6] = [
    (-0.4, -0.4, 0.25, 0.20, true),
    (0.3, -0.3, 0.15, 0.12, true),
    (-0.3, 0.35, 0.15, 0.20, false),
    (0.35, 0.4, 0.10, 0.08, true),
    (0.0, 0.0, 0.05, 0.05, true),
    (0.55, 0.0, 0.12, 0.10, false),
];

fn height(x: f64, y: f64) -> (f64, usize, f64) {
    let mut best = (0.0, usize::MAX, 0.0);
    for (k, &(cx, cy, r, h, dome)) in BUMPS.iter().enumerate() {
        let d = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt() / r;
        if d < 1.0 {
            let z = if dome {
                h * (1.0 - d * d).sqrt()
            } else {
                h * (1.0 - d)
            };
            if z > best.0 {
                best = (z, k, d);
            }
        }
    }
    best
}

fn main() {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "/tmp/gtd-render-demo".into()));
    let side: f64 = args
        .next()
        .map_or(1.5, |s| s.parse().expect("SIDE_M must be a number"));
    std::fs::create_dir_all(&out).unwrap();
    let cs = 0.01;
    let n = (side / cs).round() as i32;
    let mut points = Vec::new();
    for j in 0..n {
        for i in 0..n {
            // Tile the bump pattern over large scenes.
            let (x, y) = (
                f64::from(i) * cs - side / 2.0,
                f64::from(j) * cs - side / 2.0,
            );
            let (tx, ty) = (
                (x + 0.75).rem_euclid(1.5) - 0.75,
                (y + 0.75).rem_euclid(1.5) - 0.75,
            );
            let (z, bump, d) = height(tx, ty);
            let zq = (z / cs).round() * cs;
            let gp = if bump == usize::MAX {
                0.1 + 0.1 * ((x * 7.0).sin() * (y * 5.0).cos()).abs()
            } else {
                (1.0 - d * 0.9).clamp(0.0, 1.0)
            };
            let peak = bump != usize::MAX && d < 0.35;
            let class = if peak && gp >= 0.8 { 2 } else { u8::from(peak) };
            // Fill the column down to the neighbours' level so steep flanks stay closed.
            let lowest = [(cs, 0.0), (-cs, 0.0), (0.0, cs), (0.0, -cs)]
                .iter()
                .map(|(dx, dy)| {
                    let (u, v) = (
                        (tx + dx + 0.75).rem_euclid(1.5) - 0.75,
                        (ty + dy + 0.75).rem_euclid(1.5) - 0.75,
                    );
                    (height(u, v).0 / cs).round() * cs
                })
                .fold(zq, f64::min);
            let mut zc = zq;
            while zc >= lowest - 1e-9 {
                points.push(MapPoint {
                    terrain: DVec3::new(x, y, zc),
                    graspability: gp as f32,
                    ground: zc < 0.005,
                    curvature_class: class,
                });
                zc -= cs;
            }
        }
    }
    let mut targets: Vec<TargetMark> = BUMPS
        .iter()
        .enumerate()
        .filter(|(_, b)| b.2 >= 0.1)
        .map(|(k, &(cx, cy, _, h, _))| TargetMark {
            rank: k + 1,
            terrain: DVec3::new(cx, cy, h),
            score: 1.0 - 0.02 * k as f64,
            approach: Some(DVec3::Z),
        })
        .collect();
    targets.truncate(9);
    println!("{} points, {} targets", points.len(), targets.len());
    for (name, kind) in [
        ("graspability", MapKind::Graspability),
        ("curvature", MapKind::Curvature),
    ] {
        let top = render_top(&points, cs, &targets, kind, DEFAULT_LONG_SIDE_PX).unwrap();
        std::fs::write(
            out.join(format!("top_{name}.png")),
            encode_png(&top).unwrap(),
        )
        .unwrap();
        let oblique = render_oblique(&points, cs, &targets, kind, DEFAULT_LONG_SIDE_PX).unwrap();
        std::fs::write(
            out.join(format!("oblique_{name}.png")),
            encode_png(&oblique).unwrap(),
        )
        .unwrap();
    }
    let html = viewer_html(&points, &targets, "render demo");
    std::fs::write(out.join("viewer.html"), html).unwrap();
    println!("wrote {}", out.display());
}
