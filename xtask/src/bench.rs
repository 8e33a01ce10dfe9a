//! `cargo xtask bench [--quick] [--json FILE]`: per-stage and end-to-end medians of the
//! detector (release build), each case in its own process so its peak RSS is its own.
//!
//! Times exclude file I/O and rendering: clouds are read (or depth images rendered) before the
//! timed runs; the real-time cycle times depth → merged cloud → … → targets.

use std::collections::BTreeMap;
use std::process::Command;
use std::time::Instant;

use glam::DVec3;
use gtd_pipeline::{Config, Detection, Pipeline};
use serde_json::{json, Value};

use crate::data_dir;

/// The benchmark cases: name, what it is.
pub const CASES: [(&str, &str); 9] = [
    ("rocks-prescan", "artificial_rocks.pcd, scenario4-prescan (1 cm, no interpolation), with convex stage"),
    ("rocks-interp", "artificial_rocks.pcd, scenario4-prescan + interpolation, with convex stage (issue 19 goal <= 50 ms)"),
    ("rocks-interp-thesis", "artificial_rocks.pcd, as rocks-interp in method thesis"),
    ("holds-hubrobo-2mm", "leaning_bouldering_holds.pcd, HubRobo gripper, 2 mm voxels, with convex stage (goal <= 20 ms)"),
    ("rocks-interp-noconvex", "artificial_rocks.pcd, scenario4-prescan + interpolation, without convex stage"),
    ("primitives-scenario1", "primitive_shapes_scan.pcd, scenario1 (5 mm, interpolation), with convex stage"),
    ("synthetic-1.2M", "synthetic 1.2 M-point rock field (3 m x 4 m), 1 cm, scenario4-prescan, no convex stage"),
    ("realtime-cycle", "rocks:1 scene, six 640x360 depth images (scar-e rig): depth -> ... -> targets, scenario4-realtime"),
    ("matching-only", "artificial_rocks.pcd at 1 cm, SCAR-E, H_add 1: voxel matching alone"),
];

/// The speed goals of issue 28 ("Speed per core"): case, threads, goal for the median
/// end-to-end time \[ms\], peak RSS ceiling \[MB\] ("peak RSS does not grow": the case's peak at
/// that thread count on 2026-12-25, this machine kind, plus 5 %), and what the goal stands for.
pub const GOALS: [(&str, usize, f64, f64, &str); 5] = [
    (
        "rocks-interp",
        1,
        60.0,
        65.0,
        "artificial_rocks, SCAR-E 1 cm, interpolation: 10x the C++ reference per core",
    ),
    (
        "primitives-scenario1",
        1,
        430.0,
        213.0,
        "primitive_shapes_scan, scenario1: 10x the reference per core",
    ),
    (
        "holds-hubrobo-2mm",
        1,
        17.0,
        17.0,
        "leaning_bouldering_holds, HubRobo 2 mm: 10x the reference per core",
    ),
    (
        "synthetic-1.2M",
        1,
        60.0,
        141.0,
        "stands in for a 660 k-point real-time scan (goal 34 ms there)",
    ),
    (
        "realtime-cycle",
        2,
        30.0,
        70.0,
        "real-time rig cycle, 2 threads",
    ),
];

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(str::to_string)
        })
        .and_then(|l| {
            l.split_whitespace()
                .nth(1)
                .and_then(|k| k.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn read_cloud(file: &str) -> Result<Option<Vec<DVec3>>, String> {
    let path = data_dir().join(file);
    if !path.is_file() {
        return Ok(None);
    }
    gtd_io::read_cloud_file(&path)
        .map(|c| Some(c.points))
        .map_err(|e| e.to_string())
}

/// A deterministic rock field: `nx × ny` points at 1 cm/`density` spacing with bumps.
fn synthetic_cloud(width: f64, depth: f64, points: usize) -> Vec<DVec3> {
    let scene = gtd_scene::Scene::rocks(3);
    let area = width * depth;
    let spacing = (area / points as f64).sqrt();
    let (nx, ny) = ((width / spacing) as usize, (depth / spacing) as usize);
    let mut v = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (x, y) = (
                i as f64 * spacing - width / 2.0,
                j as f64 * spacing - depth / 2.0,
            );
            // Tile the 2 m rock field so any size is covered.
            let (tx, ty) = (
                (x + 1.0).rem_euclid(2.0) - 1.0,
                (y + 1.0).rem_euclid(2.0) - 1.0,
            );
            let z = scene.height_at(tx * 0.95, ty * 0.95).unwrap_or(0.0);
            v.push(DVec3::new(x, y, z));
        }
    }
    v
}

type Runner = Box<dyn FnMut() -> Result<Vec<(String, f64)>, String>>;

fn stage_times(d: &Detection) -> Vec<(String, f64)> {
    d.timings
        .iter()
        .map(|t| (t.stage.to_string(), t.ms))
        .collect()
}

fn pipeline_runner(config: Config, cloud: Vec<DVec3>) -> Result<Runner, String> {
    let p = Pipeline::new(config).map_err(|e| e.to_string())?;
    Ok(Box::new(move || {
        p.run(&cloud)
            .map(|d| stage_times(&d))
            .map_err(|e| e.to_string())
    }))
}

fn preset(name: &str) -> Result<Config, String> {
    gtd_pipeline::preset(name).map_err(|e| e.to_string())
}

/// Builds the runner of a case (setup outside the timed loop); `None` = input missing.
fn runner(case: &str) -> Result<Option<(Runner, Value)>, String> {
    Ok(Some(match case {
        "rocks-prescan" => {
            let Some(cloud) = read_cloud("artificial_rocks.pcd")? else {
                return Ok(None);
            };
            let n = cloud.len();
            (
                pipeline_runner(preset("scenario4-prescan")?, cloud)?,
                json!({"points": n}),
            )
        }
        "rocks-interp" | "rocks-interp-thesis" => {
            let Some(cloud) = read_cloud("artificial_rocks.pcd")? else {
                return Ok(None);
            };
            let mut c = preset("scenario4-prescan")?;
            c.preprocess.interpolate = true;
            if case == "rocks-interp-thesis" {
                c.method = gtd_pipeline::Method::Thesis;
            }
            let n = cloud.len();
            (pipeline_runner(c, cloud)?, json!({"points": n}))
        }
        "holds-hubrobo-2mm" => {
            let Some(cloud) = read_cloud("leaning_bouldering_holds.pcd")? else {
                return Ok(None);
            };
            let mut c = preset("scenario4-prescan")?;
            c.gripper.preset = "hubrobo".to_string();
            c.grid.voxel_size = 0.002;
            let n = cloud.len();
            (pipeline_runner(c, cloud)?, json!({"points": n}))
        }
        "rocks-interp-noconvex" => {
            let Some(cloud) = read_cloud("artificial_rocks.pcd")? else {
                return Ok(None);
            };
            let mut c = preset("scenario4-prescan")?;
            c.preprocess.interpolate = true;
            c.curvature.enabled = false;
            let n = cloud.len();
            (pipeline_runner(c, cloud)?, json!({"points": n}))
        }
        "primitives-scenario1" => {
            let Some(cloud) = read_cloud("primitive_shapes_scan.pcd")? else {
                return Ok(None);
            };
            let n = cloud.len();
            (
                pipeline_runner(preset("scenario1")?, cloud)?,
                json!({"points": n}),
            )
        }
        "synthetic-1.2M" => {
            let cloud = synthetic_cloud(3.0, 4.0, 1_200_000);
            let mut c = preset("scenario4-prescan")?;
            c.curvature.enabled = false;
            let n = cloud.len();
            (pipeline_runner(c, cloud)?, json!({"points": n}))
        }
        "realtime-cycle" => {
            let scene = gtd_scene::Scene::rocks(1);
            let rig = gtd_merge::Rig::scar_e();
            let pose = gtd_scene::robot_pose(0.0, 0.0, 0.35, 0.0, 0.0, 0.0);
            let images = gtd_scene::render_depth(&scene, &rig, &pose).map_err(|e| e.to_string())?;
            let p = Pipeline::new(preset("scenario4-realtime")?).map_err(|e| e.to_string())?;
            let pixels: usize = images.iter().map(|i| i.data().len()).sum();
            let run: Runner = Box::new(move || {
                p.run_depth(&rig, &images)
                    .map(|d| stage_times(&d))
                    .map_err(|e| e.to_string())
            });
            (run, json!({"cameras": 6, "pixels": pixels}))
        }
        "matching-only" => {
            let Some(cloud) = read_cloud("artificial_rocks.pcd")? else {
                return Ok(None);
            };
            let grid =
                gtd_voxel::VoxelGrid::from_points(&cloud, 0.01, gtd_voxel::DEFAULT_CELL_BUDGET)
                    .map_err(|e| e.to_string())?;
            let mask = gtd_mask::GripperMask::generate(
                &gtd_mask::GripperParams::scar_e(),
                0.01,
                gtd_mask::MaskModel::Thesis,
                1,
            )
            .map_err(|e| e.to_string())?;
            let solid = grid.solid_count();
            let params = gtd_matcher::MatchParams { tsv: 120 };
            let run: Runner = Box::new(move || {
                let t = Instant::now();
                let s =
                    gtd_matcher::match_grid(&grid, &mask, &params).map_err(|e| e.to_string())?;
                std::hint::black_box(s.len());
                Ok(vec![(
                    "matching".to_string(),
                    t.elapsed().as_secs_f64() * 1e3,
                )])
            });
            (
                run,
                json!({"solid_voxels": solid, "note": "raw world-frame points voxelized directly"}),
            )
        }
        other => return Err(format!("unknown bench case `{other}`")),
    }))
}

/// Runs one case in this process and prints its result as one JSON line.
pub fn run_case(case: &str, runs: usize) -> Result<(), String> {
    let Some((mut run, info)) = runner(case)? else {
        println!(
            "{}",
            json!({"case": case, "skipped": "input file not found in ../shared/data"})
        );
        return Ok(());
    };
    run()?; // warm-up
    let mut per_stage: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    let mut totals = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let stages = run()?;
        totals.push(t.elapsed().as_secs_f64() * 1e3);
        for (name, ms) in stages {
            if !order.contains(&name) {
                order.push(name.clone());
            }
            per_stage.entry(name).or_default().push(ms);
        }
    }
    let stat = |v: &mut Vec<f64>| {
        let (min, max) = (
            v.iter().cloned().fold(f64::INFINITY, f64::min),
            v.iter().cloned().fold(0.0, f64::max),
        );
        json!({"median": median(v), "min": min, "max": max})
    };
    let stages: Vec<Value> = order
        .iter()
        .map(|n| {
            let mut v = per_stage.get(n).cloned().unwrap_or_default();
            json!({"stage": n, "ms": stat(&mut v)})
        })
        .collect();
    println!(
        "{}",
        json!({
            "case": case, "runs": runs, "info": info, "stages": stages,
            "total_ms": stat(&mut totals), "peak_rss_mb": peak_rss_mb(),
            "threads": rayon::current_num_threads(),
        })
    );
    Ok(())
}

/// Scaling: matching + voxelizing time against solid voxels for three synthetic sizes.
fn scaling(runs: usize) -> Result<Value, String> {
    let mut rows = Vec::new();
    for (w, d) in [(1.0, 1.0), (2.0, 2.0), (4.0, 4.0)] {
        let cloud = synthetic_cloud(w, d, (w * d * 10_000.0) as usize);
        let mut c = preset("scenario4-prescan")?;
        c.curvature.enabled = false;
        let p = Pipeline::new(c).map_err(|e| e.to_string())?;
        p.run(&cloud).map_err(|e| e.to_string())?;
        let mut times = Vec::new();
        let mut solid = 0;
        for _ in 0..runs {
            let t = Instant::now();
            let det = p.run(&cloud).map_err(|e| e.to_string())?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            solid = det.grid.solid_count();
        }
        rows.push((solid as f64, median(&mut times)));
    }
    // Least-squares slope of log(time) against log(solid voxels).
    let n = rows.len() as f64;
    let (sx, sy) = rows
        .iter()
        .fold((0.0, 0.0), |(a, b), (s, t)| (a + s.ln(), b + t.ln()));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = rows.iter().fold((0.0, 0.0), |(a, b), (s, t)| {
        (a + (s.ln() - mx) * (t.ln() - my), b + (s.ln() - mx).powi(2))
    });
    Ok(json!({
        "rows": rows.iter().map(|(s, t)| json!({"solid_voxels": s, "median_ms": t})).collect::<Vec<_>>(),
        "exponent": num / den,
    }))
}

/// Messages per second of `gtd detect BAG --mcap-out`: a 30-message MCAP bag of the real-time
/// cycle's merged cloud (FLOAT32 PointCloud2), read, decoded, detected (scenario4-realtime)
/// and written back as map, markers, poses and TF into an in-memory MCAP.
fn ros_bag_throughput() -> Result<Value, String> {
    use gtd_ros::msg::{type_name, Header, PointCloud2, PointField, Time};
    const MESSAGES: usize = 30;
    let scene = gtd_scene::Scene::rocks(1);
    let rig = gtd_merge::Rig::scar_e();
    let pose = gtd_scene::robot_pose(0.0, 0.0, 0.35, 0.0, 0.0, 0.0);
    let images = gtd_scene::render_depth(&scene, &rig, &pose).map_err(|e| e.to_string())?;
    let mut cloud = gtd_merge::merge(&rig, &images).map_err(|e| e.to_string())?;
    cloud.retain(|p| p.is_finite());
    let data: Vec<u8> = cloud
        .iter()
        .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .flat_map(f32::to_le_bytes)
        .collect();
    let field = |name: &str, offset| PointField {
        name: name.into(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    };
    let dir = std::env::temp_dir().join(format!("gtd-bench-bag-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let bag_path = dir.join("cycle.mcap");
    let mut w = gtd_ros::McapWriter::create(&bag_path, gtd_ros::RosDistro::Jazzy)
        .map_err(|e| e.to_string())?;
    for k in 0..MESSAGES {
        let msg = PointCloud2 {
            header: Header {
                stamp: Time {
                    sec: k as i32,
                    nanosec: 0,
                },
                frame_id: "base_link".into(),
            },
            height: 1,
            width: cloud.len() as u32,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            is_bigendian: false,
            point_step: 12,
            row_step: 12 * cloud.len() as u32,
            data: std::borrow::Cow::Borrowed(&data),
            is_dense: true,
        };
        w.write(
            "/points",
            type_name::POINT_CLOUD2,
            k as u64 * 1_000_000_000,
            &msg,
        )
        .map_err(|e| e.to_string())?;
    }
    w.finish().map_err(|e| e.to_string())?;
    let p = Pipeline::new(preset("scenario4-realtime")?).map_err(|e| e.to_string())?;
    let t = Instant::now();
    let bag = gtd_ros::Bag::open(&bag_path).map_err(|e| e.to_string())?;
    let mut out = gtd_ros::McapWriter::new(
        std::io::Cursor::new(Vec::new()),
        gtd_ros::RosDistro::Jazzy,
        "bench",
    )
    .map_err(|e| e.to_string())?;
    let mut n = 0;
    bag.for_each_message("/points", gtd_ros::TimeRange::default(), |m| {
        let c = gtd_ros::decode_point_cloud_message(&m)?;
        let d = p.run(&c.points)?;
        let info = gtd_report::RunInfo {
            input_frame_id: Some(c.header.frame_id.clone()),
            ..gtd_report::RunInfo::default()
        };
        let data = gtd_report::MapData::new(&p, &d, &info, false);
        gtd_report::ros::write_messages(&mut out, &c.header, m.log_time_ns, &data, false)?;
        n += 1;
        Ok::<_, Box<dyn std::error::Error + Send + Sync>>(gtd_ros::Flow::Continue)
    })
    .map_err(|e| e.to_string())?;
    let bytes = out.finish().map_err(|e| e.to_string())?.into_inner().len();
    let s = t.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&dir).ok();
    Ok(
        json!({"messages": n, "points_per_message": cloud.len(), "seconds": s,
        "messages_per_second": n as f64 / s, "output_mcap_bytes": bytes}),
    )
}

/// `cargo xtask bench --help`.
const USAGE: &str = "\
usage: cargo xtask bench [--quick] [--json FILE]
       cargo xtask bench --case NAME [RUNS]   one case, RUNS timed runs (default 10)
       cargo xtask bench --scaling [RUNS]     end-to-end time against solid voxels
       cargo xtask bench --ros-bag            MCAP messages per second
Each case runs in its own process (release build, rayon's default threads); times exclude file
I/O and rendering. Then the speed goals of issue 28, each at its own thread count, with their
status. --quick: 3 runs per case instead of 10. --json FILE: also write the results.
Cases:";

/// Runs `case` in its own process (`bench --case`, so that its peak RSS is its own), with
/// `threads` rayon threads when given, and returns its JSON line.
fn case_in_process(
    exe: &std::path::Path,
    case: &str,
    runs: usize,
    threads: Option<usize>,
) -> Result<Value, String> {
    let mut command = Command::new(exe);
    command.args(["bench", "--case", case, &runs.to_string()]);
    if let Some(n) = threads {
        command.env("RAYON_NUM_THREADS", n.to_string());
    }
    let out = command.output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(format!(
            "bench case {case} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let line = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(line.trim()).map_err(|e| format!("{case}: {e}: {line}"))
}

/// Runs every [`GOALS`] case at its thread count (`RAYON_NUM_THREADS` of its process) and
/// prints one row per goal with its status.
fn goal_rows(exe: &std::path::Path, runs: usize) -> Result<Vec<Value>, String> {
    println!("goals (issue 28, speed per core): median end-to-end ms at the goal's threads");
    println!(
        "{:<24} {:>7} {:>10} {:>8} {:>9} {:>8}  status",
        "case", "threads", "median ms", "goal", "RSS MB", "ceiling"
    );
    let mut rows = Vec::new();
    for (case, threads, goal_ms, rss_ceiling, what) in GOALS {
        let v = case_in_process(exe, case, runs, Some(threads))?;
        if let Some(why) = v["skipped"].as_str() {
            println!("{case:<24} skipped: {why}");
            rows.push(json!({"case": case, "skipped": why}));
            continue;
        }
        let ms = v["total_ms"]["median"].as_f64().unwrap_or(f64::NAN);
        let rss = v["peak_rss_mb"].as_f64().unwrap_or(f64::NAN);
        let status = match (ms <= goal_ms, rss <= rss_ceiling) {
            (true, true) => "met".to_string(),
            (false, true) => format!("not met ({:.1}x the goal)", ms / goal_ms),
            (true, false) => "time met, RSS above its ceiling".to_string(),
            (false, false) => format!(
                "not met ({:.1}x the goal; RSS above its ceiling)",
                ms / goal_ms
            ),
        };
        println!(
            "{case:<24} {threads:>7} {ms:>10.1} {goal_ms:>8.0} {rss:>9.0} {rss_ceiling:>8.0}  {status}"
        );
        rows.push(json!({
            "case": case, "threads": threads, "median_ms": ms, "goal_ms": goal_ms,
            "peak_rss_mb": rss, "rss_ceiling_mb": rss_ceiling, "met": ms <= goal_ms && rss <= rss_ceiling,
            "what": what, "stages": v["stages"],
        }));
    }
    println!("gtd node at 10 Hz (>= 18 of 20 frames, median latency <= 150 ms): not measured by this bench");
    Ok(rows)
}

/// `cargo xtask bench`.
pub fn run(args: &[String]) -> Result<(), String> {
    if args.iter().any(|a| a == "--help" || a == "-h") {
        println!("{USAGE}");
        for (name, what) in CASES {
            println!("  {name:<24} {what}");
        }
        return Ok(());
    }
    if args.first().map(String::as_str) == Some("--ros-bag") {
        println!("{}", ros_bag_throughput()?);
        return Ok(());
    }
    if args.first().map(String::as_str) == Some("--case") {
        let case = args.get(1).ok_or("--case NAME")?;
        let runs = args.get(2).and_then(|r| r.parse().ok()).unwrap_or(10);
        return run_case(case, runs);
    }
    if args.first().map(String::as_str) == Some("--scaling") {
        let runs = args.get(1).and_then(|r| r.parse().ok()).unwrap_or(5);
        println!("{}", scaling(runs)?);
        return Ok(());
    }
    // Refuse what is not understood rather than start a long run with it ignored.
    let (mut quick, mut json_out) = (false, None);
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--quick" => quick = true,
            "--json" => json_out = Some(rest.next().ok_or("bench: --json needs a FILE")?.clone()),
            other => return Err(format!("bench: unknown argument `{other}` (see --help)")),
        }
    }
    let runs = if quick { 3 } else { 10 };
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut results = Vec::new();
    println!("gtd bench: {} runs per case after one warm-up, release build, {} threads; times exclude file I/O and rendering", runs, rayon::current_num_threads());
    println!(
        "{:<24} {:>10} {:>10} {:>10} {:>9}  per-stage medians [ms]",
        "case", "median ms", "min", "max", "RSS MB"
    );
    for (case, what) in CASES {
        let v = case_in_process(&exe, case, runs, None)?;
        if let Some(why) = v["skipped"].as_str() {
            println!("{case:<24} skipped: {why}");
        } else {
            let stages: Vec<String> = v["stages"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|s| {
                    format!(
                        "{} {:.1}",
                        s["stage"].as_str().unwrap_or("?"),
                        s["ms"]["median"].as_f64().unwrap_or(f64::NAN)
                    )
                })
                .collect();
            println!(
                "{case:<24} {:>10.1} {:>10.1} {:>10.1} {:>9.0}  {}",
                v["total_ms"]["median"].as_f64().unwrap_or(f64::NAN),
                v["total_ms"]["min"].as_f64().unwrap_or(f64::NAN),
                v["total_ms"]["max"].as_f64().unwrap_or(f64::NAN),
                v["peak_rss_mb"].as_f64().unwrap_or(f64::NAN),
                stages.join(", ")
            );
        }
        let mut v = v;
        v["what"] = json!(what);
        results.push(v);
    }
    let goals = goal_rows(&exe, runs)?;
    let out = Command::new(&exe)
        .args(["bench", "--scaling", if quick { "2" } else { "5" }])
        .output()
        .map_err(|e| e.to_string())?;
    let scaling: Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap_or(Value::Null);
    println!(
        "scaling (end-to-end without convex stage vs solid voxels): {}",
        scaling["rows"]
    );
    println!(
        "fitted exponent: {:.3}",
        scaling["exponent"].as_f64().unwrap_or(f64::NAN)
    );
    let out = Command::new(&exe)
        .args(["bench", "--ros-bag"])
        .output()
        .map_err(|e| e.to_string())?;
    let ros_bag: Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap_or(Value::Null);
    println!(
        "ros-bag (30-message MCAP of the real-time cycle's cloud, detect + MCAP out): {:.2} messages/s",
        ros_bag["messages_per_second"].as_f64().unwrap_or(f64::NAN)
    );
    if let Some(path) = json_out {
        let doc = json!({"runs": runs, "cases": results, "goals": goals, "scaling": scaling, "ros_bag": ros_bag});
        std::fs::write(
            &path,
            serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?,
        )
        .map_err(|e| format!("{path}: {e}"))?;
        println!("wrote {path}");
    }
    Ok(())
}
