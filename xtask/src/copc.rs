//! `cargo xtask copc`: COPC read by its octree, checked against independent tools
//! (docs/METHOD.md "Tiles", "COPC"). For `artificial_rocks.pcd` and its 4 × 4 copy:
//! 1. `xtask/copc/copc_interop.py write` builds an octree and writes it as COPC with the
//!    Python `copclib`, and the same points (read back by `laspy`, same order) as plain LAZ;
//! 2. gtd-io reads the COPC whole in the order laspy reads the plain LAZ, and for random
//!    boxes selects the nodes `copclib` selects (`GetNodesIntersectBox`) and finds the points
//!    `laspy.CopcReader.query` returns;
//! 3. `gtd detect X.copc.laz --tile 1.5` (octree reads) and `gtd detect X.laz --tile 1.5`
//!    (spilled) write byte-identical outputs; both runs timed under `/usr/bin/time -v`.
//!
//! `--keep DIR` writes the files to DIR and leaves them. The `gtd` binary is `$GTD_BIN`, else the release build. The Python interpreter is
//! `$GTD_COPC_PYTHON` (CI: a venv with copclib 2.6.3 and laspy
//! with lazrs), else `python3`.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use gtd_io::{CopcFile, CopcStream, PointSource, ReadLimits};

use crate::tiles::{measured, Rng};
use crate::{cargo, data_dir, run_cmd, workspace_root};

/// Coordinate scale of the written files (0.1 mm).
const SCALE: f64 = 1e-4;
/// Points per octree node above the deepest level.
const NODE_CAP: usize = 4000;
/// Output files compared between the COPC and the plain LAZ run.
const OUTPUTS: [&str; 4] = [
    "targets.csv",
    "targets.json",
    "graspability_map.ply",
    "graspable_points.csv",
];

fn python() -> PathBuf {
    std::env::var_os("GTD_COPC_PYTHON").map_or_else(|| "python3".into(), PathBuf::from)
}

fn script() -> PathBuf {
    workspace_root().join("xtask/copc/copc_interop.py")
}

/// The field repeated `n × n` times, side by side (offsets of its x-y extent plus 5 cm), as
/// the real-data tiles suite builds it.
fn repeated(points: &[DVec3], n: usize) -> Vec<DVec3> {
    let (lo, hi) = points
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    let step = hi - lo + DVec3::splat(0.05);
    let mut out = Vec::with_capacity(points.len() * n * n);
    for i in 0..n {
        for j in 0..n {
            let offset = DVec3::new(step.x * i as f64, step.y * j as f64, 0.0);
            out.extend(points.iter().map(|p| *p + offset));
        }
    }
    out
}

fn write_bin(path: &Path, points: &[DVec3]) -> Result<(), String> {
    let mut bytes = Vec::with_capacity(points.len() * 24);
    for p in points {
        for v in p.to_array() {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

type Query = (Vec<[i64; 4]>, Vec<[i64; 3]>);

/// The integer coordinates of a decoded point.
fn ints(p: DVec3, offset: [f64; 3]) -> [i64; 3] {
    let a = p.to_array();
    [0, 1, 2].map(|k| ((a[k] - offset[k]) / SCALE).round() as i64)
}

/// Checks gtd-io against copclib and laspy on `boxes` (integer units, x-y).
fn check_queries(copc: &Path, dir: &Path, name: &str) -> Result<(), String> {
    let err = |e: gtd_io::IoError| e.to_string();
    let mut file = CopcFile::open(copc, &ReadLimits::default()).map_err(err)?;
    let las = gtd_io::read_las_file(copc).map_err(err)?;
    let (lo, hi) = las
        .points
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, h), p| {
            (l.min(*p), h.max(*p))
        });
    let offset = lo.to_array();
    let span = (hi - lo) / SCALE;
    let mut rng = Rng(11);
    let boxes: Vec<[i64; 4]> = (0..8)
        .map(|i| {
            // Boxes of 2 %–40 % of each side; the last one the whole map.
            let f = if i == 7 {
                1.0
            } else {
                0.02 + 0.38 * rng.next()
            };
            let (w, h) = (span.x * f, span.y * f);
            let (x, y) = (rng.next() * (span.x - w), rng.next() * (span.y - h));
            [x as i64, y as i64, (x + w) as i64 + 1, (y + h) as i64 + 1]
        })
        .collect();
    let boxes_json = dir.join(format!("{name}-boxes.json"));
    let out_json = dir.join(format!("{name}-queries.json"));
    std::fs::write(
        &boxes_json,
        serde_json::to_string(&boxes).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    run_cmd(Command::new(python()).arg(script()).args([
        "query".as_ref(),
        copc.as_os_str(),
        boxes_json.as_os_str(),
        out_json.as_os_str(),
    ]))?;
    let text = std::fs::read_to_string(&out_json).map_err(|e| e.to_string())?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let answers = value.as_array().ok_or("queries: not a list")?;
    let z = (f64::NEG_INFINITY, f64::INFINITY);
    for (b, answer) in boxes.iter().zip(answers) {
        let theirs: Query =
            serde_json::from_value(serde_json::json!([answer["nodes"], answer["points"]]))
                .map_err(|e| e.to_string())?;
        let bound = |k: i64, a: usize| k as f64 * SCALE + offset[a];
        let (min, max) = (
            DVec3::new(bound(b[0], 0), bound(b[1], 1), z.0),
            DVec3::new(bound(b[2], 0), bound(b[3], 1), z.1),
        );
        let chosen = file.nodes_intersecting(min, max);
        let mut keys: Vec<[i64; 4]> = chosen
            .iter()
            .map(|&i| {
                let k = file.nodes()[i].key;
                [k.level, k.x, k.y, k.z].map(i64::from)
            })
            .collect();
        keys.sort_unstable();
        if keys != theirs.0 {
            let only_mine: Vec<_> = keys.iter().filter(|k| !theirs.0.contains(k)).collect();
            let only_theirs: Vec<_> = theirs.0.iter().filter(|k| !keys.contains(k)).collect();
            let cube = |k: &[i64; 4]| {
                file.info().bounds(gtd_io::VoxelKey {
                    level: k[0] as i32,
                    x: k[1] as i32,
                    y: k[2] as i32,
                    z: k[3] as i32,
                })
            };
            return Err(format!(
                "{name}: box {b:?} ({min} .. {max}): gtd-io selects {} nodes, copclib {}; only gtd-io: {:?}, only copclib: {:?}; info {:?}",
                keys.len(),
                theirs.0.len(),
                only_mine.iter().map(|k| (k, cube(k))).collect::<Vec<_>>(),
                only_theirs.iter().map(|k| (k, cube(k))).collect::<Vec<_>>(),
                file.info()
            ));
        }
        let mut points = Vec::new();
        for &i in &chosen {
            file.read_node(i, &mut points).map_err(err)?;
        }
        let mut mine: Vec<[i64; 3]> = points
            .into_iter()
            .map(|p| ints(p, offset))
            .filter(|q| (b[0]..=b[2]).contains(&q[0]) && (b[1]..=b[3]).contains(&q[1]))
            .collect();
        mine.sort_unstable();
        if mine != theirs.1 {
            return Err(format!(
                "{name}: box {b:?}: gtd-io finds {} points, laspy {}",
                mine.len(),
                theirs.1.len()
            ));
        }
        println!(
            "copc: {name}: box {b:?}: {} nodes, {} points, as copclib and laspy",
            keys.len(),
            mine.len()
        );
    }
    Ok(())
}

/// Runs the task.
pub fn run(args: &[String]) -> Result<(), String> {
    // `--keep DIR`: write the files to DIR and leave them there.
    let keep = args
        .iter()
        .position(|a| a == "--keep")
        .map(|i| {
            args.get(i + 1)
                .map(PathBuf::from)
                .ok_or("--keep needs a folder")
        })
        .transpose()?;
    // `$GTD_BIN` (CI: the release binary built before), else the release build.
    let gtd = match std::env::var_os("GTD_BIN") {
        Some(bin) => PathBuf::from(bin),
        None => {
            run_cmd(cargo().args(["build", "--release", "-p", "gtd-cli"]))?;
            workspace_root().join("target/release/gtd")
        }
    };
    let source = data_dir().join("artificial_rocks.pcd");
    let rocks = gtd_io::read_cloud_file(&source)
        .map_err(|e| e.to_string())?
        .points;
    let dir = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("gtd-xtask-copc-{}", std::process::id()))
    });
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let config = dir.join("tiles.toml");
    std::fs::write(
        &config,
        "preset = \"scenario4-prescan\"\n[grid]\nvoxel_size = 0.02\n",
    )
    .map_err(|e| e.to_string())?;
    let result = (|| {
        for (name, points) in [("rocks", rocks.clone()), ("rocks4x4", repeated(&rocks, 4))] {
            let bin = dir.join(format!("{name}.bin"));
            write_bin(&bin, &points)?;
            let copc = dir.join(format!("{name}.copc.laz"));
            let laz = dir.join(format!("{name}.laz"));
            run_cmd(Command::new(python()).arg(script()).args([
                "write".as_ref(),
                bin.as_os_str(),
                SCALE.to_string().as_ref(),
                NODE_CAP.to_string().as_ref(),
                copc.as_os_str(),
                laz.as_os_str(),
            ]))?;
            // The whole file, node by node, in the plain LAZ file's order.
            let mut stream =
                CopcStream::open(&copc, &ReadLimits::default()).map_err(|e| e.to_string())?;
            let mut all = Vec::new();
            while stream
                .read_chunk(1 << 16, &mut all)
                .map_err(|e| e.to_string())?
                > 0
            {}
            let plain = gtd_io::read_las_file(&laz)
                .map_err(|e| e.to_string())?
                .points;
            if all != plain || all.len() != points.len() {
                return Err(format!(
                    "{name}: the COPC stream ({} points) is not the plain LAZ's {} points in order",
                    all.len(),
                    plain.len()
                ));
            }
            println!(
                "copc: {name}: {} points in {} nodes, streamed as laspy wrote them",
                all.len(),
                stream.file().nodes().len()
            );
            check_queries(&copc, &dir, name)?;
            let run = |input: &Path, out: &str| -> Result<(f64, f64), String> {
                let out = dir.join(out);
                let (input, config, out) = (
                    input.display().to_string(),
                    config.display().to_string(),
                    out.display().to_string(),
                );
                measured(
                    &gtd,
                    &[
                        "detect", &input, "--config", &config, "--tile", "1.5", "-q", "-o", &out,
                    ],
                )
            };
            let (copc_rss, copc_s) = run(&copc, &format!("{name}-copc"))?;
            let (laz_rss, laz_s) = run(&laz, &format!("{name}-laz"))?;
            for file in OUTPUTS {
                let read = |d: String| {
                    std::fs::read(dir.join(d).join(file)).map_err(|e| format!("{file}: {e}"))
                };
                if read(format!("{name}-copc"))? != read(format!("{name}-laz"))? {
                    return Err(format!(
                        "{name}: {file} differs between the COPC and the plain LAZ tiled run"
                    ));
                }
            }
            let mib = |b: f64| b / (1024.0 * 1024.0);
            println!(
                "copc: {name}: gtd detect --tile 1.5: outputs byte-identical; COPC by octree {copc_s:.1} s, peak RSS {:.0} MiB; plain LAZ spilled {laz_s:.1} s, peak RSS {:.0} MiB",
                mib(copc_rss),
                mib(laz_rss)
            );
        }
        Ok(())
    })();
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}
