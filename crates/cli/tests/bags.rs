//! `gtd detect BAG` end to end on the bags written by Python `rosbags`
//! (crates/ros/tests/fixtures/make_bags.py), against the file-based run on the same cloud; and
//! LAS / LAZ written by Python `laspy` against the PCD of the same points.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gtd_ros::msg::{type_name, MarkerArray, PointCloud2, PoseArray, TfMessage, Time};
use gtd_ros::{Bag, Flow, RosError, TimeRange};
use serde_json::Value;

/// Options that give the tiny fixture cloud graspable voxels and targets.
const OPTS: [&str; 4] = ["--gripper", "scar-e", "--threshold", "0.3"];

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gtd"))
        .args(args)
        .args(OPTS)
        .arg("-q")
        .output()
        .unwrap()
}

fn ok(args: &[&str]) {
    let o = run(args);
    assert!(
        o.status.success(),
        "gtd {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn fixture(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
        .display()
        .to_string()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-bag-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn sorted_bits(v: impl IntoIterator<Item = f32>) -> Vec<u32> {
    let mut b: Vec<u32> = v.into_iter().map(f32::to_bits).collect();
    b.sort_unstable();
    b
}

/// Every payload of `topic` in the MCAP at `path`.
fn payloads(path: &Path, topic: &str) -> Vec<Vec<u8>> {
    let bag = Bag::open(path).unwrap();
    let mut out = Vec::new();
    bag.for_each_message(topic, TimeRange::default(), |m| {
        out.push(m.data.to_vec());
        Ok::<_, RosError>(Flow::Continue)
    })
    .unwrap();
    out
}

#[test]
fn bag_round_trip_matches_the_file_based_run() {
    let dir = temp("roundtrip");
    let file_out = dir.join("file");
    ok(&[
        "detect",
        &fixture("ros/tests/fixtures/cloud.pcd"),
        "-o",
        s(&file_out),
    ]);
    let map = gtd_io::read_cloud_file(&file_out.join("graspability_map.ply")).unwrap();
    let expected = sorted_bits(map.extra("graspability").unwrap().iter().map(|&g| g as f32));
    let expected_ground = sorted_bits(map.extra("ground").unwrap().iter().map(|&g| g as f32));
    let expected_interp = sorted_bits(map.extra("interp").unwrap().iter().map(|&g| g as f32));
    let targets_json = json(&file_out.join("targets.json"));
    let target_list = targets_json["targets"].as_array().unwrap().clone();
    let targets = target_list.len();
    assert!(targets > 0 && !expected.is_empty());
    let xyz = |v: &Value| {
        glam::DVec3::new(
            v["x"].as_f64().unwrap(),
            v["y"].as_f64().unwrap(),
            v["z"].as_f64().unwrap(),
        )
    };
    // Method gtd (the default) gives every target a pose.
    let poses: Vec<(glam::DVec3, glam::DVec3)> = target_list
        .iter()
        .map(|t| {
            let p = &t["pose"]["input"];
            (xyz(&p["position"]), xyz(&p["approach"]))
        })
        .collect();

    for bag in ["bag_mcap", "bag_sqlite"] {
        let out = dir.join(bag);
        let mcap = dir.join(format!("{bag}.mcap"));
        ok(&[
            "detect",
            &fixture(&format!("ros/tests/fixtures/{bag}")),
            "--mcap-out",
            s(&mcap),
            "--maps",
            "-o",
            s(&out),
        ]);
        // --maps: the usual files of the last message, identical to the file-based run.
        assert_eq!(
            std::fs::read(out.join("graspability_map.ply")).unwrap(),
            std::fs::read(file_out.join("graspability_map.ply")).unwrap(),
            "{bag}"
        );
        assert_eq!(
            json(&out.join("report.json"))["input_frame_id"],
            "lidar_link"
        );
        assert_eq!(json(&out.join("targets.json")), targets_json, "{bag}");
        let summary = json(&out.join("summary.json"));
        let messages = summary["messages"].as_array().unwrap();
        assert_eq!(messages.len(), 3, "{bag}");
        for (k, m) in messages.iter().enumerate() {
            assert_eq!(m["index"], k as u64);
            assert_eq!(m["points"], 1600);
            assert_eq!(m["targets"], targets as u64);
            assert_eq!(m["frame_id"], "lidar_link");
        }
        assert_eq!(messages[2]["non_finite_dropped"], 2);

        let maps = payloads(&mcap, "/gtd/graspability_map");
        assert_eq!(maps.len(), 3);
        for (k, bytes) in maps.iter().enumerate() {
            let cloud: PointCloud2 = gtd_ros::from_cdr(bytes, "map").unwrap();
            let g = gtd_ros::float32_field(&cloud, "graspability", "map").unwrap();
            assert_eq!(g.len(), expected.len());
            assert_eq!(sorted_bits(g), expected, "{bag} message {k}");
            // ground and interp are UINT8 fields: read them through their offsets.
            let byte_field = |name: &str| -> Vec<f32> {
                let f = cloud.fields.iter().find(|f| f.name == name).unwrap();
                assert_eq!(f.datatype, gtd_ros::msg::PointField::UINT8);
                cloud
                    .data
                    .chunks_exact(cloud.point_step as usize)
                    .map(|p| f32::from(p[f.offset as usize]))
                    .collect()
            };
            assert_eq!(sorted_bits(byte_field("ground")), expected_ground);
            assert_eq!(sorted_bits(byte_field("interp")), expected_interp);
            assert_eq!(cloud.header.frame_id, "lidar_link");
            assert_eq!(
                cloud.header.stamp,
                Time {
                    sec: 100,
                    nanosec: 250_000_000 * (k as u32 + 1)
                }
            );
        }
        for bytes in payloads(&mcap, "/gtd/targets") {
            let m: MarkerArray = gtd_ros::from_cdr_owned(&bytes, "markers").unwrap();
            assert_eq!(m.markers.len(), 1 + 3 * targets);
            assert!(m.markers.iter().all(|m| m.header.frame_id == "lidar_link"));
            // Per target: sphere, arrow, text; the arrow ends at the pose position and points
            // along -approach (the gripper closes against the pose's outward approach).
            for (t, (position, approach)) in poses.iter().enumerate() {
                let arrow = &m.markers[2 + 3 * t];
                assert_eq!(arrow.kind, gtd_ros::msg::Marker::ARROW);
                let p = |q: &gtd_ros::msg::Point| glam::DVec3::new(q.x, q.y, q.z);
                let (start, end) = (p(&arrow.points[0]), p(&arrow.points[1]));
                assert!((end - *position).length() < 1e-12, "{bag} target {t}");
                let dir = (end - start).normalize();
                assert!(
                    (dir + *approach).length() < 1e-9,
                    "{bag} target {t}: {dir} vs {approach}"
                );
            }
        }
        for bytes in payloads(&mcap, "/gtd/target_poses") {
            let p: PoseArray = gtd_ros::from_cdr_owned(&bytes, "poses").unwrap();
            assert_eq!(p.poses.len(), targets);
            for (pose, (position, approach)) in p.poses.iter().zip(&poses) {
                let q = pose.orientation;
                let q = glam::DQuat::from_xyzw(q.x, q.y, q.z, q.w);
                let pos = glam::DVec3::new(pose.position.x, pose.position.y, pose.position.z);
                assert!((pos - *position).length() < 1e-12);
                // The pose's z axis is the approach direction.
                assert!((q * glam::DVec3::Z - *approach).length() < 1e-9);
            }
        }
        let tfs = payloads(&mcap, "/tf");
        assert_eq!(tfs.len(), 3);
        let tf: TfMessage = gtd_ros::from_cdr_owned(&tfs[1], "tf").unwrap();
        assert_eq!(tf.transforms[0].header.frame_id, "lidar_link");
        assert_eq!(tf.transforms[0].child_frame_id, "gtd_terrain");
        assert_eq!(tf.transforms[0].header.stamp.nanosec, 500_000_000);
        let out_bag = Bag::open(&mcap).unwrap();
        assert_eq!(
            out_bag.topic("/gtd/targets").unwrap().type_name,
            type_name::MARKER_ARRAY
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_start_end_and_distro() {
    let dir = temp("select");
    let bag = fixture("ros/tests/fixtures/bag_mcap/bag_mcap.mcap");
    let indices = |out: &Path| -> Vec<u64> {
        json(&out.join("summary.json"))["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["index"].as_u64().unwrap())
            .collect()
    };
    ok(&["detect", &bag, "--every", "2", "-o", s(&dir.join("a"))]);
    assert_eq!(indices(&dir.join("a")), [0, 2]);
    ok(&[
        "detect",
        &bag,
        "--start",
        "0.2",
        "--end",
        "0.4",
        "-o",
        s(&dir.join("b")),
    ]);
    assert_eq!(indices(&dir.join("b")), [1]);
    for (distro, strip) in [("humble", false), ("jazzy", true)] {
        let mcap = dir.join(format!("{distro}.mcap"));
        ok(&[
            "detect",
            &bag,
            "--ros-distro",
            distro,
            "--curvature-topic",
            "--mcap-out",
            s(&mcap),
            "-o",
            s(&dir.join(distro)),
        ]);
        // The summary section keeps the schema records uncompressed.
        let bytes = std::fs::read(&mcap).unwrap();
        let has = bytes.windows(11).any(|w| w == b"ARROW_STRIP");
        assert_eq!(has, strip, "{distro}");
        assert_eq!(payloads(&mcap, "/gtd/curvature_map").len(), 3);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bag_errors_name_topic_and_message() {
    let dir = temp("errors");
    let o = run(&[
        "detect",
        &fixture("ros/tests/fixtures/bag_sqlite"),
        "--topic",
        "/lidar",
        "-o",
        s(&dir),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no topic /lidar") && e.contains("/points (3 messages)"),
        "{e}"
    );

    let o = run(&[
        "detect",
        &fixture("ros/tests/fixtures/cloud.pcd"),
        "--mcap-out",
        s(&dir.join("x.mcap")),
        "-o",
        s(&dir),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--mcap-out needs a ROS 2 bag"));

    let bytes = std::fs::read(fixture("ros/tests/fixtures/bag_mcap/bag_mcap.mcap")).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = run(&[
        "detect",
        s(&cut),
        "--topic",
        "/points",
        "-o",
        s(&dir.join("o")),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    // The fixture's one chunk is cut: nothing before it to read, the error names where.
    assert!(
        e.contains("cut.mcap") && e.contains("malformed MCAP at byte 43: Chunk record"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn las_and_laz_give_the_map_of_the_pcd() {
    let dir = temp("las");
    ok(&[
        "detect",
        &fixture("ros/tests/fixtures/cloud.pcd"),
        "-o",
        s(&dir.join("pcd")),
    ]);
    let expected = std::fs::read(dir.join("pcd/graspability_map.ply")).unwrap();
    for name in ["cloud_v12.las", "cloud_v14.las", "cloud.laz"] {
        let out = dir.join(name);
        ok(&[
            "detect",
            &fixture(&format!("io/tests/fixtures/las/{name}")),
            "-o",
            s(&out),
        ]);
        assert_eq!(
            std::fs::read(out.join("graspability_map.ply")).unwrap(),
            expected,
            "{name}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_failed_bag_run_leaves_no_mcap_and_no_outputs() {
    let dir = temp("failed");
    let bag = fixture("ros/tests/fixtures/bag_sqlite");
    let mcap = dir.join("out.mcap");
    let out = dir.join("o");
    // The point budget fails the first message, after the MCAP was staged.
    let o = run(&[
        "detect",
        &bag,
        "--max-points",
        "1000",
        "--mcap-out",
        s(&mcap),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("/points message 0") && e.contains("1600 points") && e.contains("--max-points"),
        "{e}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "{left:?}");

    // A good run commits both; --mcap-out may not name an output of -o or an input.
    ok(&[
        "detect",
        &bag,
        "--mcap-out",
        s(&mcap),
        "--maps",
        "--html",
        "-o",
        s(&out),
    ]);
    assert!(
        mcap.is_file() && out.join("summary.json").is_file() && out.join("view.html").is_file()
    );
    let o = run(&[
        "detect",
        &bag,
        "--mcap-out",
        s(&out.join("report.json")),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&[
        "detect",
        &bag,
        "--mcap-out",
        &fixture("ros/tests/fixtures/bag_sqlite/bag_sqlite.db3"),
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("would overwrite the input"));
    // A file-based run into the same folder replaces the bag run's set, summary.json included.
    ok(&[
        "detect",
        &fixture("ros/tests/fixtures/cloud.pcd"),
        "-o",
        s(&out),
    ]);
    assert!(!out.join("summary.json").exists() && !out.join("view.html").exists());
    std::fs::remove_dir_all(&dir).ok();
}
