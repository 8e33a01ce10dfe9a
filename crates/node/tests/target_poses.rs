//! One detection, one set of target poses: the live node's PoseArray equals what `gtd detect`
//! writes to targets.json and, read back from it, to an MCAP (`gtd_report::ros`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec3;
use gtd_node::mapping::{frame_outputs, grasp_targets, TERRAIN_FRAME_ID};
use gtd_node::Header;
use gtd_pipeline::{preset, Method, Pipeline};
use gtd_report::{load_map_dir, CommitMode, MapData, MapFrame, OutputDir, RunInfo};
use gtd_ros::msg::Time;
use gtd_ros::MarkerStyle;

fn header() -> Header {
    Header {
        stamp: Time {
            sec: 12,
            nanosec: 34,
        },
        frame_id: "lidar".into(),
    }
}

fn check(method: Method) {
    let mut config = preset("scenario4-prescan").unwrap();
    config.method = method;
    let pipeline = Pipeline::new(config).unwrap();
    let cloud = gtd_scene::Scene::primitives()
        .sample_surface(20_000.0, 0.0, 1)
        .unwrap();
    let d = pipeline.run(&cloud).unwrap();
    assert!(
        !d.targets.is_empty(),
        "{method:?}: the primitive scene has targets"
    );

    // targets.json, written and read back as `gtd detect` and `gtd detect BAG` do.
    let info = RunInfo {
        input_label: "primitives".into(),
        frame: MapFrame::Input,
        ..RunInfo::default()
    };
    let dir = std::env::temp_dir().join(format!(
        "gtd-node-target-poses-{}-{method:?}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let out = OutputDir::lock(&dir).unwrap();
    let data = MapData::new(&pipeline, &d, &info, false);
    out.commit(&data.outputs().unwrap(), CommitMode::Replace, &[])
        .unwrap();
    drop(out);
    let back = load_map_dir(&dir).unwrap();
    let _ = std::fs::remove_dir_all(&dir);

    let from_files = gtd_report::ros::grasp_targets(&back);
    let live = grasp_targets(&d);
    let poses = frame_outputs(&header(), &d, TERRAIN_FRAME_ID, MarkerStyle::default()).poses;
    assert_eq!(from_files.len(), live.len());
    assert_eq!(poses.poses.len(), live.len());
    for ((file, node), pose) in from_files.iter().zip(&live).zip(&poses.poses) {
        assert_eq!((file.rank, file.score), (node.rank, node.score));
        assert!(
            (file.position - node.position).length() < 1e-9,
            "{method:?} rank {}: targets.json/MCAP at {} but the node at {}",
            node.rank,
            file.position,
            node.position
        );
        assert!((file.approach - node.approach).length() < 1e-9);
        // The same rotation (a quaternion and its negative are one).
        assert!(file.orientation.dot(node.orientation).abs() > 1.0 - 1e-12);
        let p = pose.position;
        assert_eq!(DVec3::new(p.x, p.y, p.z), node.position);
        // And the file's pose where it has one (method gtd).
        let t = back
            .targets
            .iter()
            .find(|t| t.rank as u32 == node.rank)
            .unwrap();
        if let Some(pose) = &t.pose {
            assert!((DVec3::from(pose.input.position) - node.position).length() < 1e-9);
        } else {
            assert!((DVec3::from(t.input.best) - node.position).length() < 1e-9);
        }
    }
}

#[test]
fn the_node_publishes_the_poses_of_targets_json_and_the_mcap_method_gtd() {
    check(Method::Gtd);
}

#[test]
fn the_node_publishes_the_poses_of_targets_json_and_the_mcap_method_thesis() {
    check(Method::Thesis);
}
