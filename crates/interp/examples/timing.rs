//! Times `interpolate` on a uniform random cloud: `cargo run --release -p gtd-interp --example timing -- 70000`.
#![allow(clippy::unwrap_used, clippy::expect_used)]
use glam::DVec3;
use std::time::Instant;

fn main() {
    let count: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(70_000);
    let mut state = 1_u64;
    let mut uniform = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1_u64 << 53) as f64
    };
    let cloud: Vec<DVec3> = (0..count)
        .map(|_| {
            let (x, y) = (uniform() * 3.0, uniform() * 3.0);
            DVec3::new(x, y, 0.1 * (5.0 * x).sin() * (3.0 * y).cos())
        })
        .collect();
    for _ in 0..5 {
        let start = Instant::now();
        let result =
            gtd_interp::interpolate(&cloud, &gtd_interp::InterpOptions::default()).unwrap();
        println!(
            "{count} points -> {} nodes in {:?}",
            result.points.len(),
            start.elapsed()
        );
    }
}
