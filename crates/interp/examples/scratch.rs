#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use glam::DVec3;
use gtd_plane::{terrain_frame, OrientationPolicy};
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug)]
struct V { p: Point2<f64>, z: f64 }
impl HasPosition for V { type Scalar = f64; fn position(&self) -> Point2<f64> { self.p } }

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut b = Duration::MAX; let mut out = None;
    for _ in 0..runs { let s = Instant::now(); let r = f(); b = b.min(s.elapsed()); out = Some(r); }
    (b, out.unwrap())
}

fn hilbert(x: u32, y: u32, order: u32) -> u64 {
    let (mut x, mut y) = (x, y);
    let mut d = 0u64;
    let n = 1u32 << order; let mut s = n / 2;
    while s > 0 {
        let rx = u32::from(x & s > 0);
        let ry = u32::from(y & s > 0);
        d += u64::from(s) * u64::from(s) * u64::from((3 * rx) ^ ry);
        if ry == 0 { if rx == 1 { x = n - 1 - x; y = n - 1 - y; } std::mem::swap(&mut x, &mut y); }
        s /= 2;
    }
    d
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/artificial_rocks.pcd");
    let cloud = gtd_io::read_cloud_file(std::path::Path::new(path)).unwrap();
    let points = gtd_merge::voxel_downsample(&cloud.points, 0.01).unwrap();
    let (frame, _) = terrain_frame(&points, &OrientationPolicy::default()).unwrap();
    let terrain: Vec<DVec3> = frame.to_terrain_all(&points);
    let runs = 15;
    let verts: Vec<V> = terrain.iter().map(|q| V { p: Point2::new(q.x, q.y), z: q.z }).collect();
    let (t, sorted) = best(runs, || { let mut v = verts.clone(); v.sort_unstable_by(|a, b| a.p.x.total_cmp(&b.p.x).then(a.p.y.total_cmp(&b.p.y)).then(b.z.total_cmp(&a.z))); v.dedup_by(|l, k| l.p == k.p); v });
    println!("sort+dedup {t:?} ({} distinct)", sorted.len());
    let (t, tri) = best(runs, || DelaunayTriangulation::<V>::bulk_load(sorted.clone()).unwrap());
    println!("bulk_load {t:?} faces {}", tri.num_inner_faces());
    let (t, _) = best(5, || DelaunayTriangulation::<V>::bulk_load_stable(sorted.clone()).unwrap());
    println!("bulk_load_stable {t:?}");
    // Hilbert order incremental.
    let (lo, hi) = sorted.iter().fold(((f64::MAX, f64::MAX), (f64::MIN, f64::MIN)), |(l, h), v| ((l.0.min(v.p.x), l.1.min(v.p.y)), (h.0.max(v.p.x), h.1.max(v.p.y))));
    let (t, hil) = best(runs, || {
        let sx = 65535.0 / (hi.0 - lo.0); let sy = 65535.0 / (hi.1 - lo.1);
        let mut keyed: Vec<(u64, V)> = sorted.iter().map(|v| (hilbert(((v.p.x - lo.0) * sx) as u32, ((v.p.y - lo.1) * sy) as u32, 16), *v)).collect();
        keyed.sort_unstable_by_key(|k| k.0);
        keyed.into_iter().map(|k| k.1).collect::<Vec<_>>()
    });
    println!("hilbert sort {t:?}");
    let (t, tri2) = best(runs, || { let mut tr = DelaunayTriangulation::<V>::with_capacity(hil.len(), hil.len()*3, hil.len()*2); for v in &hil { tr.insert(*v).unwrap(); } tr });
    println!("incremental hilbert {t:?} faces {}", tri2.num_inner_faces());
    let (t, _) = best(runs, || DelaunayTriangulation::<V>::bulk_load(hil.clone()).unwrap());
    println!("bulk_load of hilbert-ordered {t:?}");
    let (t, s) = best(runs, || { let mut s = 0.0; for f in tri.inner_faces() { let [a, b, c] = f.vertices().map(|v| *v.data()); s += a.z + b.z + c.z; } s });
    println!("faces vertices {t:?} {s}");
    let (t, s) = best(runs, || { let mut s = 0.0; for f in tri2.inner_faces() { let [a, b, c] = f.vertices().map(|v| *v.data()); s += a.z + b.z + c.z; } s });
    println!("faces vertices (hilbert tri) {t:?} {s}");
}
