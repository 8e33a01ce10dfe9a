//! `cargo xtask tiles [--points N] [--tile M]`: the memory bound of tiled runs
//! (docs/METHOD.md "Tiles"). Writes a synthetic field of N points (default 20 M; a jittered
//! 5 mm lattice with a slope, undulation and domes) as binary PCD to a temporary directory,
//! runs the release `gtd detect` on it untiled and with `--tile`, under `/usr/bin/time -v`, and
//! checks that the tiled run's peak RSS (VmHWM) is below the untiled run's and below the
//! documented bound. Prints points per second per core for both runs.

use std::io::{BufWriter, Write};
use std::path::Path;
use std::process::Command;

use crate::{cargo, run_cmd, workspace_root};

/// Documented bound on the tiled run's peak RSS, bytes per input point, plus a fixed part
/// (docs/METHOD.md "Tiles", "Memory"): the stitched results grow with the map's voxels.
pub const BOUND_BYTES_PER_POINT: f64 = 40.0;
/// Fixed part of the bound (binary, allocator, one tile's stages).
pub const BOUND_FIXED_BYTES: f64 = 512.0 * 1024.0 * 1024.0;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> Result<T, String> {
    match args.iter().position(|a| a == name) {
        Some(i) => args
            .get(i + 1)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| format!("{name} needs a value")),
        None => Ok(default),
    }
}

/// SplitMix64 (the tests' generator; xtask has no test-support dependency).
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Writes the field: `side × side` points at 5 mm, binary PCD with f32 x y z.
fn write_field(path: &Path, side: usize) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    let n = side * side;
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    write!(
        w,
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
    )
    .map_err(err)?;
    let spacing = 0.005;
    let extent = side as f64 * spacing;
    let mut rng = Rng(20);
    // One dome per ~2 m², on a 1.4 m lattice with jitter, radius 0.08–0.22 m.
    let cells = (extent / 1.4).ceil() as usize;
    let mut domes = Vec::new();
    for i in 0..cells {
        for j in 0..cells {
            let cx = (i as f64 + 0.2 + 0.6 * rng.next()) * 1.4;
            let cy = (j as f64 + 0.2 + 0.6 * rng.next()) * 1.4;
            domes.push((cx, cy, 0.08 + 0.14 * rng.next()));
        }
    }
    for i in 0..side {
        for j in 0..side {
            let x = (i as f64 + rng.next()) * spacing;
            let y = (j as f64 + rng.next()) * spacing;
            let (ci, cj) = ((x / 1.4) as usize, (y / 1.4) as usize);
            let top = domes
                .get(ci * cells + cj)
                .map_or(0.0, |&(cx, cy, r): &(f64, f64, f64)| {
                    (r * r - (x - cx).powi(2) - (y - cy).powi(2))
                        .max(0.0)
                        .sqrt()
                });
            let z = 0.02 * x + 0.05 * (0.3 * y).sin() + top + 0.001 * rng.next();
            for v in [x as f32, y as f32, z as f32] {
                w.write_all(&v.to_le_bytes()).map_err(err)?;
            }
        }
    }
    w.flush().map_err(err)
}

/// Runs `gtd` under `/usr/bin/time -v`: (peak RSS bytes, wall seconds).
pub(crate) fn measured(gtd: &Path, args: &[&str]) -> Result<(f64, f64), String> {
    eprintln!("xtask: running gtd {}", args.join(" "));
    let start = std::time::Instant::now();
    let out = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(gtd)
        .args(args)
        .output()
        .map_err(|e| format!("/usr/bin/time: {e}"))?;
    let wall = start.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(format!("gtd {} failed:\n{stderr}", args.join(" ")));
    }
    let kb = stderr
        .lines()
        .find_map(|l| l.trim().strip_prefix("Maximum resident set size (kbytes):"))
        .and_then(|v| v.trim().parse::<f64>().ok())
        .ok_or("no `Maximum resident set size` in /usr/bin/time's output")?;
    Ok((kb * 1024.0, wall))
}

/// Runs the task.
pub fn run(args: &[String]) -> Result<(), String> {
    let points: usize = arg(args, "--points", 20_000_000)?;
    let tile: f64 = arg(args, "--tile", 5.0)?;
    let side = (points as f64).sqrt().ceil() as usize;
    let n = side * side;
    run_cmd(cargo().args(["build", "--release", "-p", "gtd-cli"]))?;
    let gtd = workspace_root().join("target/release/gtd");
    let dir = std::env::temp_dir().join(format!("gtd-xtask-tiles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let field = dir.join("field.pcd");
    eprintln!("xtask: writing {n} points to {}", field.display());
    write_field(&field, side)?;
    let config = dir.join("tiles.toml");
    std::fs::write(
        &config,
        "preset = \"scenario4-prescan\"\n[grid]\nvoxel_size = 0.02\n",
    )
    .map_err(|e| format!("{}: {e}", config.display()))?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let p = |d: &str| dir.join(d).display().to_string();
    let (field_s, config_s) = (field.display().to_string(), config.display().to_string());
    let tile_s = tile.to_string();
    let (tiled_rss, tiled_s) = measured(
        &gtd,
        &[
            "detect",
            &field_s,
            "--config",
            &config_s,
            "--tile",
            &tile_s,
            "-q",
            "-o",
            &p("tiled"),
        ],
    )?;
    let (untiled_rss, untiled_s) = measured(
        &gtd,
        &[
            "detect",
            &field_s,
            "--config",
            &config_s,
            "-q",
            "-o",
            &p("untiled"),
        ],
    )?;
    let bound = BOUND_FIXED_BYTES + BOUND_BYTES_PER_POINT * n as f64;
    let mib = |b: f64| b / (1024.0 * 1024.0);
    println!(
        "tiles: {n} points, tile {tile} m: tiled peak RSS {:.0} MiB in {tiled_s:.1} s ({:.0} points/s/core), untiled {:.0} MiB in {untiled_s:.1} s ({:.0} points/s/core); bound {:.0} MiB",
        mib(tiled_rss),
        n as f64 / tiled_s / cores,
        mib(untiled_rss),
        n as f64 / untiled_s / cores,
        mib(bound)
    );
    let _ = std::fs::remove_dir_all(&dir);
    if tiled_rss >= untiled_rss {
        return Err("the tiled run's peak RSS is not below the untiled run's".into());
    }
    if tiled_rss > bound {
        return Err(format!(
            "the tiled run's peak RSS {:.0} MiB exceeds the bound {:.0} MiB",
            mib(tiled_rss),
            mib(bound)
        ));
    }
    Ok(())
}
