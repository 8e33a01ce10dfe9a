//! Convex peaks on the real scans of `../shared/data` (run by `cargo xtask realdata`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use glam::{DVec2, DVec3};
use gtd_convex::{
    cluster_targets, combined_points, compute_curvature, peak_positions, CurvatureParams,
    SurfaceClass,
};
use gtd_test_support::data_file;

/// Minimal PCD reader for this test (x, y, z as 4-byte floats; `binary` or `binary_compressed`).
/// The project's reader lives in gtd-io; this one keeps the crate's tests independent of it.
fn read_pcd_xyz(name: &str) -> Vec<DVec3> {
    let bytes = std::fs::read(data_file(name)).unwrap();
    let mut fields: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let mut points = 0usize;
    let mut offset = 0usize;
    let data_kind;
    loop {
        let end = offset + bytes[offset..].iter().position(|&b| b == b'\n').unwrap();
        let line = std::str::from_utf8(&bytes[offset..end])
            .unwrap()
            .trim()
            .to_owned();
        offset = end + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("FIELDS") => fields = words.map(str::to_owned).collect(),
            Some("SIZE") => sizes = words.map(|w| w.parse().unwrap()).collect(),
            Some("COUNT") => counts = words.map(|w| w.parse().unwrap()).collect(),
            Some("POINTS") => points = words.next().unwrap().parse().unwrap(),
            Some("DATA") => {
                data_kind = words.next().unwrap().to_owned();
                break;
            }
            _ => {}
        }
    }
    if counts.is_empty() {
        counts = vec![1; fields.len()];
    }
    let field_bytes: Vec<usize> = sizes.iter().zip(&counts).map(|(s, c)| s * c).collect();
    let column = |name: &str| fields.iter().position(|f| f == name).unwrap();
    let (ix, iy, iz) = (column("x"), column("y"), column("z"));
    assert!([ix, iy, iz].iter().all(|&i| sizes[i] == 4));
    let read_f32 = |data: &[u8], at: usize| {
        f64::from(f32::from_le_bytes(data[at..at + 4].try_into().unwrap()))
    };
    let mut out = Vec::with_capacity(points);
    match data_kind.as_str() {
        "binary" => {
            let stride: usize = field_bytes.iter().sum();
            let start = |f: usize| field_bytes[..f].iter().sum::<usize>();
            let (ox, oy, oz) = (start(ix), start(iy), start(iz));
            for p in 0..points {
                let base = offset + p * stride;
                out.push(DVec3::new(
                    read_f32(&bytes, base + ox),
                    read_f32(&bytes, base + oy),
                    read_f32(&bytes, base + oz),
                ));
            }
        }
        "binary_compressed" => {
            let word =
                |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
            let (compressed, raw) = (word(offset), word(offset + 4));
            let data = lzf::decompress(&bytes[offset + 8..offset + 8 + compressed], raw).unwrap();
            // Structure of arrays: each field's column of `points` values in turn.
            let start = |f: usize| field_bytes[..f].iter().sum::<usize>() * points;
            let (ox, oy, oz) = (start(ix), start(iy), start(iz));
            for p in 0..points {
                out.push(DVec3::new(
                    read_f32(&data, ox + 4 * p),
                    read_f32(&data, oy + 4 * p),
                    read_f32(&data, oz + 4 * p),
                ));
            }
        }
        other => panic!("unsupported PCD data kind {other}"),
    }
    out.retain(|p| p.is_finite());
    out
}

/// Voxel-centroid downsampling at `leaf` (what the pipeline feeds this stage), sorted by voxel
/// key for a deterministic order.
fn voxel_centroids(points: &[DVec3], leaf: f64) -> Vec<DVec3> {
    let mut keyed: Vec<([i64; 3], DVec3)> = points
        .iter()
        .map(|&p| {
            let k = (p / leaf).floor();
            ([k.x as i64, k.y as i64, k.z as i64], p)
        })
        .collect();
    keyed.sort_by_key(|a| a.0);
    let mut out = Vec::new();
    let mut i = 0;
    while i < keyed.len() {
        let mut j = i;
        let mut sum = DVec3::ZERO;
        while j < keyed.len() && keyed[j].0 == keyed[i].0 {
            sum += keyed[j].1;
            j += 1;
        }
        out.push(sum / (j - i) as f64);
        i = j;
    }
    out
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn primitive_shapes_hemispheres_have_peaks_on_every_side() {
    let raw = read_pcd_xyz("primitive_shapes_scan.pcd");
    let (min, max) = raw.iter().fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &p| {
        (lo.min(p), hi.max(p))
    });
    eprintln!(
        "primitive shapes: {} points, bounds {min:?} .. {max:?}",
        raw.len()
    );
    let points = voxel_centroids(&raw, 0.01);
    let started = Instant::now();
    let curvature = compute_curvature(&points, &CurvatureParams::default()).unwrap();
    let elapsed = started.elapsed();
    let peaks = peak_positions(&points, &curvature);
    let unclassified = curvature
        .iter()
        .filter(|c| c.class == SurfaceClass::Unclassified)
        .count();
    eprintln!(
        "primitive shapes @1 cm: {} points, {} peaks, {} unclassified, curvature in {elapsed:?}",
        points.len(),
        peaks.len(),
        unclassified
    );
    // Hemispheres of radius 0.25 … 0.10 on the row y = −1 (docs/METHOD.md scenario 1); the 0.05 one is
    // smaller than the 0.09 m neighbourhood and is not required to show peaks.
    for (x, r) in [(-1.0, 0.25), (-0.5, 0.20), (0.0, 0.15), (0.5, 0.10)] {
        let centre = DVec2::new(x, -1.0);
        let mut quadrants = [0usize; 4];
        let mut sum = DVec2::ZERO;
        let mut count = 0usize;
        for p in &peaks {
            let d = p.truncate() - centre;
            if d.length() > r {
                continue;
            }
            sum += p.truncate();
            count += 1;
            quadrants[usize::from(d.x < 0.0) + 2 * usize::from(d.y < 0.0)] += 1;
        }
        eprintln!(
            "hemisphere R {r} at {centre:?}: {count} peaks, quadrants {quadrants:?}, centroid {:?}",
            sum / count.max(1) as f64
        );
        // The thesis's defect lost every side facing away from the origin: all four must show.
        assert!(
            quadrants.iter().all(|&q| q > 0),
            "R {r}: quadrants {quadrants:?}"
        );
        // The scan is one-sided (occlusion), so the peak centroid is only roughly central.
        assert!(
            (sum / count as f64 - centre).length() < 0.3 * r,
            "R {r}: peak centroid off"
        );
    }
}

#[test]
#[ignore = "needs ../shared/data; run by cargo xtask realdata"]
fn artificial_rocks_peaks_and_targets_are_deterministic() {
    let raw = read_pcd_xyz("artificial_rocks.pcd");
    let points = voxel_centroids(&raw, 0.01);
    let params = CurvatureParams::default();
    let started = Instant::now();
    let curvature = compute_curvature(&points, &params).unwrap();
    let elapsed = started.elapsed();
    let peaks = peak_positions(&points, &curvature);
    eprintln!(
        "artificial rocks @1 cm: {} points, {} peaks, curvature in {elapsed:?}",
        points.len(),
        peaks.len()
    );
    assert!(!peaks.is_empty() && peaks.len() < points.len() / 2);
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| compute_curvature(&points, &params).unwrap());
    assert!(single
        .iter()
        .zip(&curvature)
        .all(|(a, b)| a.class == b.class
            && a.k1.to_bits() == b.k1.to_bits()
            && a.k2.to_bits() == b.k2.to_bits()));
    // Every point graspable: the targets are then the clusters of the peaks themselves.
    let scores = vec![1.0; points.len()];
    let ground = vec![false; points.len()];
    let combined = combined_points(&points, &scores, &ground, &peaks, 0.8, 0.015).unwrap();
    assert!(combined.len() >= peaks.len());
    let targets = cluster_targets(&points, &scores, &combined, 0.071).unwrap();
    eprintln!("artificial rocks: {} targets", targets.len());
    assert!(!targets.is_empty());
}
