//! Bags written by the independent Python `rosbags` package (tests/fixtures/make_bags.py):
//! both storages, three messages (FLOAT32 with `intensity` and padding, FLOAT64 organised,
//! big-endian with NaNs), plus the error cases: missing topic, several topics, truncated MCAP,
//! bad CDR payload.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use glam::DVec3;
use gtd_ros::msg::{type_name, Header, Time};
use gtd_ros::{
    decode_point_cloud_message, Bag, DecodedCloud, Flow, McapWriter, RosDistro, RosError, TimeRange,
};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gtd-ros-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The points of the fixture's ASCII PCD (parsed here, independently of the readers).
fn pcd_points() -> Vec<DVec3> {
    let text = std::fs::read_to_string(fixture("cloud.pcd")).unwrap();
    let body = text.split("DATA ascii\n").nth(1).unwrap();
    body.lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            DVec3::new(v[0], v[1], v[2])
        })
        .collect()
}

fn clouds(bag: &Bag, topic: &str, range: TimeRange) -> Vec<(u64, DecodedCloud)> {
    let mut out = Vec::new();
    bag.for_each_message(topic, range, |m| {
        out.push((m.index, decode_point_cloud_message(&m)?));
        Ok::<_, RosError>(Flow::Continue)
    })
    .unwrap();
    out
}

#[test]
fn both_storages_and_bare_files_give_the_same_three_clouds() {
    let expected = pcd_points();
    assert_eq!(expected.len(), 1600);
    for path in [
        fixture("bag_mcap"),
        fixture("bag_sqlite"),
        fixture("bag_mcap/bag_mcap.mcap"),
        fixture("bag_sqlite/bag_sqlite.db3"),
    ] {
        assert!(gtd_ros::is_bag(&path), "{}", path.display());
        let bag = Bag::open(&path).unwrap();
        let topic = bag.pick_topic(None, type_name::POINT_CLOUD2).unwrap();
        assert_eq!(topic.name, "/points");
        assert_eq!(topic.message_count, 3);
        assert_eq!(bag.start_ns(), Some(100_250_001_000));
        let got = clouds(&bag, "/points", TimeRange::default());
        assert_eq!(got.len(), 3, "{}", path.display());
        for (k, (index, cloud)) in got.iter().enumerate() {
            assert_eq!(*index, k as u64);
            assert_eq!(cloud.points, expected, "{} message {k}", path.display());
            assert_eq!(cloud.header.frame_id, "lidar_link");
            assert_eq!(
                cloud.header.stamp,
                Time {
                    sec: 100,
                    nanosec: 250_000_000 * (k as u32 + 1)
                }
            );
        }
        assert!(got[0].1.fields.contains(&"intensity".to_string()));
        assert_eq!((got[1].1.width, got[1].1.height), (16, 100));
        assert_eq!(got[2].1.dropped_non_finite, 2);
    }
}

#[test]
fn time_range_keeps_indices_of_the_whole_topic() {
    let bag = Bag::open(&fixture("bag_sqlite")).unwrap();
    let start = bag.start_ns().unwrap();
    let got = clouds(
        &bag,
        "/points",
        TimeRange {
            start_ns: Some(start + 100_000_000),
            end_ns: Some(start + 300_000_000),
        },
    );
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), [1]);
}

fn header(sec: i32) -> Header {
    Header {
        stamp: Time { sec, nanosec: 0 },
        frame_id: "f".into(),
    }
}

#[test]
fn topic_choice_errors_list_the_topics() {
    let dir = temp("topics");
    let path = dir.join("two.mcap");
    let mut w = McapWriter::create(&path, RosDistro::Humble).unwrap();
    let cloud = gtd_ros::graspability_cloud(header(1), &[]);
    w.write("/a", type_name::POINT_CLOUD2, 1, &cloud).unwrap();
    w.write("/b", type_name::POINT_CLOUD2, 2, &cloud).unwrap();
    w.write(
        "/poses",
        type_name::POSE_ARRAY,
        2,
        &gtd_ros::target_poses(&header(1), &[]),
    )
    .unwrap();
    w.finish().unwrap();
    let bag = Bag::open(&path).unwrap();
    let e = bag
        .pick_topic(None, type_name::POINT_CLOUD2)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--topic") && e.contains("/a (1 messages)") && e.contains("/b"),
        "{e}"
    );
    let e = bag
        .pick_topic(Some("/points"), type_name::POINT_CLOUD2)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no topic /points") && e.contains("/a"), "{e}");
    let e = bag
        .pick_topic(Some("/poses"), type_name::POINT_CLOUD2)
        .unwrap_err()
        .to_string();
    assert!(e.contains("geometry_msgs/msg/PoseArray"), "{e}");
    assert_eq!(
        bag.pick_topic(Some("/b"), type_name::POINT_CLOUD2)
            .unwrap()
            .name,
        "/b"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_payload_names_topic_message_and_field() {
    let dir = temp("badcdr");
    let path = dir.join("bad.mcap");
    let mut w = McapWriter::create(&path, RosDistro::Jazzy).unwrap();
    let good = gtd_ros::graspability_cloud(header(1), &[]);
    w.write("/points", type_name::POINT_CLOUD2, 1, &good)
        .unwrap();
    w.finish().unwrap();
    // Corrupt the payload: a PoseArray on a channel declared PointCloud2 is written through
    // a second writer (the schema name is what the reader trusts).
    let path2 = dir.join("bad2.mcap");
    let mut w = McapWriter::create(&path2, RosDistro::Jazzy).unwrap();
    w.write("/points", type_name::POINT_CLOUD2, 1, &good)
        .unwrap();
    w.write(
        "/other",
        type_name::POSE_ARRAY,
        2,
        &gtd_ros::target_poses(&header(1), &[]),
    )
    .unwrap();
    w.finish().unwrap();
    let bytes = std::fs::read(&path2).unwrap();
    // Read the PoseArray's bytes as the second /points message.
    let mut payloads = Vec::new();
    gtd_ros::mcap_read::messages_of(
        &path2,
        &bytes,
        "/other",
        TimeRange::default(),
        &mut 0,
        &mut |m| {
            payloads.push(m.data.to_vec());
            Ok::<_, RosError>(Flow::Continue)
        },
    )
    .unwrap();
    let m = gtd_ros::BagMessage {
        topic: "/points",
        index: 1,
        log_time_ns: 2,
        data: &payloads[0],
    };
    let e = decode_point_cloud_message(&m).unwrap_err().to_string();
    assert!(e.contains("/points message 1") && e.contains("CDR"), "{e}");
    // A layout error names the field.
    let mut cloud = good.clone();
    cloud.width = 5;
    let data = gtd_ros::to_cdr(&cloud, "m").unwrap();
    let m = gtd_ros::BagMessage {
        topic: "/points",
        index: 7,
        log_time_ns: 0,
        data: &data,
    };
    let e = decode_point_cloud_message(&m).unwrap_err().to_string();
    assert!(
        e.contains("/points message 7") && e.contains("field `"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The fixture's three messages rewritten with the `mcap` writer, one chunk each in
/// `compression` (the rosbags fixture holds them in one uncompressed chunk).
fn one_chunk_per_message(compression: mcap::Compression) -> Vec<u8> {
    let path = fixture("bag_mcap/bag_mcap.mcap");
    let bytes = std::fs::read(&path).unwrap();
    let mut messages = Vec::new();
    gtd_ros::mcap_read::messages_of(
        &path,
        &bytes,
        "/points",
        TimeRange::default(),
        &mut 0,
        &mut |m| {
            messages.push((m.log_time_ns, m.data.to_vec()));
            Ok::<_, RosError>(Flow::Continue)
        },
    )
    .unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .chunk_size(Some(1))
        .compression(Some(compression))
        .create(&mut out)
        .unwrap();
    let schema = w
        .add_schema(type_name::POINT_CLOUD2, "ros2msg", b"")
        .unwrap();
    let channel = w
        .add_channel(schema, "/points", "cdr", &Default::default())
        .unwrap();
    for (sequence, (time, data)) in messages.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: sequence as u32,
            log_time: *time,
            publish_time: *time,
        };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    out.into_inner()
}

#[test]
fn zstd_and_lz4_chunks_decode_to_the_same_clouds() {
    let dir = temp("compressions");
    let mut clouds = Vec::new();
    for (name, compression) in [
        ("zstd", mcap::Compression::Zstd),
        ("lz4", mcap::Compression::Lz4),
    ] {
        let path = dir.join(format!("{name}.mcap"));
        std::fs::write(&path, one_chunk_per_message(compression)).unwrap();
        let mut points = Vec::new();
        Bag::open(&path)
            .unwrap()
            .for_each_message("/points", TimeRange::default(), |m| {
                points.push(decode_point_cloud_message(&m)?.points);
                Ok::<_, RosError>(Flow::Continue)
            })
            .unwrap();
        assert_eq!(points.len(), 3, "{name}");
        clouds.push(points);
    }
    assert_eq!(clouds[0], clouds[1]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn truncated_mcap_reads_its_whole_chunks_then_names_topic_and_offset() {
    let bytes = one_chunk_per_message(mcap::Compression::Zstd);
    let checked = gtd_ros::mcap_check::check(&bytes);
    assert_eq!((checked.problem, checked.summary_readable), (None, true));
    let dir = temp("truncated");
    let path = dir.join("cut.mcap");
    // Cut inside the third chunk: the first two messages are whole.
    let mut chunk_starts = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        if bytes[pos] == 0x06 {
            chunk_starts.push(pos);
        }
        pos += 9 + u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
    }
    // The writer may open with a chunk of the schema and channel.
    let last = *chunk_starts.last().unwrap();
    assert!(chunk_starts.len() >= 3, "{chunk_starts:?}");
    std::fs::write(&path, &bytes[..last + 40]).unwrap();
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.topics()[0].message_count, 2);
    let mut seen = 0;
    let e = bag
        .for_each_message("/points", TimeRange::default(), |m| {
            decode_point_cloud_message(&m)?;
            seen += 1;
            Ok::<_, RosError>(Flow::Continue)
        })
        .unwrap_err()
        .to_string();
    assert_eq!(seen, 2);
    assert!(
        e.contains("cut.mcap")
            && e.contains("topic /points after message 2")
            && e.contains("malformed MCAP at byte")
            && e.contains("Chunk record"),
        "{e}"
    );
    // A cut inside the only chunk leaves nothing to list: the error names the chunk.
    let single = std::fs::read(fixture("bag_mcap/bag_mcap.mcap")).unwrap();
    std::fs::write(&path, &single[..single.len() * 2 / 3]).unwrap();
    let e = Bag::open(&path).unwrap_err().to_string();
    assert!(
        e.contains("cut.mcap") && e.contains("malformed MCAP at byte 43: Chunk record"),
        "{e}"
    );
    // The magic alone is an empty file, not a malformed one.
    std::fs::write(&path, b"\x89MCAP0\r\n").unwrap();
    assert!(Bag::open(&path).unwrap().topics().is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn metadata_paths_may_not_leave_the_folder() {
    let dir = temp("meta");
    std::fs::write(
        dir.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: mcap\n  relative_file_paths:\n  - ../x.mcap\n",
    )
    .unwrap();
    let e = Bag::open(&dir).unwrap_err().to_string();
    assert!(e.contains("leaves the bag folder"), "{e}");
    std::fs::write(dir.join("metadata.yaml"), "not: [yaml").unwrap();
    assert!(matches!(Bag::open(&dir), Err(RosError::Bag { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mcap_parser_panic_found_by_the_fuzzer_is_an_error() {
    // A chunk whose inner record length overflows `mcap` 0.26's linear reader.
    let path = fixture("fuzz/chunk-record-length-overflow.mcap");
    let bytes = std::fs::read(&path).unwrap();
    // The check stops before `mcap` meets the chunk: nothing precedes it, an error.
    let e = gtd_ros::mcap_read::topics_of(&path, &bytes).unwrap_err();
    assert!(e.to_string().contains("Chunk record"), "{e}");
    let r = gtd_ros::mcap_read::messages_of(
        &path,
        &bytes,
        "/points",
        TimeRange::default(),
        &mut 0,
        &mut |_| Ok::<_, RosError>(Flow::Continue),
    );
    let e = r.unwrap_err();
    assert!(
        matches!(e, RosError::Mcap { .. }) && e.to_string().contains("byte 43"),
        "{e}"
    );
}

#[test]
fn storage_paths_that_are_not_regular_files_are_refused() {
    for (storage, name) in [("mcap", "data.mcap"), ("sqlite3", "data.db3")] {
        let dir = temp(&format!("nonregular-{storage}"));
        std::fs::create_dir_all(dir.join(name)).unwrap();
        std::fs::write(
            dir.join("metadata.yaml"),
            format!("rosbag2_bagfile_information:\n  storage_identifier: {storage}\n  relative_file_paths:\n  - {name}\n"),
        )
        .unwrap();
        let e = Bag::open(&dir).unwrap_err();
        assert!(
            matches!(&e, RosError::NotRegularFile { path, kind } if path.ends_with(name) && kind == "directory"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
    #[cfg(unix)]
    {
        // A device would never end.
        let bag_dir = temp("nonregular-meta-bag");
        std::os::unix::fs::symlink("/dev/zero", bag_dir.join("metadata.yaml")).unwrap();
        let e = Bag::open(&bag_dir).unwrap_err();
        assert!(
            matches!(&e, RosError::NotRegularFile { kind, .. } if kind == "character device"),
            "{e}"
        );
        std::fs::remove_dir_all(&bag_dir).ok();
    }
}

#[test]
fn point_budget_is_checked_before_decoding() {
    let bag = Bag::open(&fixture("bag_mcap")).unwrap();
    let topic = bag
        .pick_topic(None, type_name::POINT_CLOUD2)
        .unwrap()
        .name
        .clone();
    let mut seen = 0;
    bag.for_each_message(&topic, TimeRange::default(), |m| {
        let full = decode_point_cloud_message(&m)?;
        // Message 2 declares two NaN points on top of the 1600: the budget counts declared ones.
        let declared = u64::from(full.width) * u64::from(full.height);
        assert_eq!(declared, (full.points.len() + full.dropped_non_finite) as u64);
        let fits = gtd_ros::decode_point_cloud_message_within(&m, declared)?;
        assert_eq!(fits, full);
        let e = gtd_ros::decode_point_cloud_message_within(&m, declared - 1).unwrap_err();
        let index = m.index;
        assert!(
            matches!(&e, RosError::OverBudget { what, declared: d, limit }
                if *d == declared && *limit == declared - 1 && what.ends_with(&format!("message {index}"))),
            "{e}"
        );
        seen += 1;
        Ok::<_, RosError>(Flow::Continue)
    })
    .unwrap();
    assert_eq!(seen, 3);
}
