//! Hostile MCAP files (the fuzzer's findings in `tests/fixtures/fuzz/`) are read under an
//! allocation limit: every reader returns (an error or a result) without asking for memory the
//! file did not pay for. A request beyond the limit aborts this test binary.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::alloc::System;
use std::path::Path;

use cap::Cap;
use gtd_ros::{decode_point_cloud_message, Flow, RosError, TimeRange};

/// Far above what these few-kilobyte files need, far below the gigabytes `mcap` 0.26 reserved
/// from their unchecked lengths.
const LIMIT: usize = 256 << 20;

#[global_allocator]
static ALLOCATOR: Cap<System> = Cap::new(System, LIMIT);

/// Every reader on one file, as the fuzz target `ros_bag` runs them.
fn read_all(path: &Path, bytes: &[u8]) -> Vec<String> {
    let mut outcomes = Vec::new();
    match gtd_ros::mcap_read::topics_of(path, bytes) {
        Ok((topics, _)) => {
            for t in topics {
                let r = gtd_ros::mcap_read::messages_of(
                    path,
                    bytes,
                    &t.name,
                    TimeRange::default(),
                    &mut 0,
                    &mut |m| {
                        let _ = decode_point_cloud_message(&m);
                        Ok::<_, RosError>(Flow::Continue)
                    },
                );
                outcomes.push(match r {
                    Ok(_) => format!("{}: read", t.name),
                    Err(e) => {
                        assert!(matches!(e, RosError::Mcap { .. }), "{e}");
                        e.to_string()
                    }
                });
            }
        }
        Err(e) => outcomes.push(e.to_string()),
    }
    outcomes
}

#[test]
fn fuzzer_findings_are_read_within_the_allocation_limit() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixtures/fuzz")
        .map(|e| e.expect("dir entry").path())
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    for path in files {
        let bytes = std::fs::read(&path).expect("read fixture");
        let outcomes = read_all(&path, &bytes);
        eprintln!("{}: {outcomes:?}", path.display());
        assert!(ALLOCATOR.allocated() < LIMIT / 2);
    }
}

#[test]
fn header_string_declaring_gigabytes_is_named_with_its_offset() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fuzz/header-string-length-2.7gb.mcap");
    let bytes = std::fs::read(&path).expect("read fixture");
    let e = gtd_ros::mcap_read::topics_of(&path, &bytes).expect_err("malformed");
    let text = e.to_string();
    assert!(
        text.contains("byte 8") && text.contains("Header") && text.contains("profile"),
        "{text}"
    );
}

#[test]
fn independent_writers_files_pass_the_check_whole() {
    // rosbags' MCAP (the fixture bag) and gtd's own writer (the round-trip tests write it).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bag_mcap/bag_mcap.mcap");
    let bytes = std::fs::read(&path).expect("read fixture");
    let checked = gtd_ros::mcap_check::check(&bytes);
    assert_eq!(checked.problem, None);
    assert_eq!(checked.valid_len, bytes.len());
    assert!(checked.summary_readable);
    assert_eq!(read_all(&path, &bytes), ["/points: read"]);
}

mod mutations {
    use super::*;
    use proptest::prelude::*;

    fn fixture() -> Vec<u8> {
        std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bag_mcap/bag_mcap.mcap"),
        )
        .expect("read fixture")
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Overwritten bytes (lengths, opcodes, offsets) and truncation: the check's prefix is
        /// whole records, and every reader returns within the allocation limit.
        #[test]
        fn mutated_bag_is_read_within_the_limit(
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
            keep in 0.0f64..=1.0,
        ) {
            let mut bytes = fixture();
            for (at, value) in edits {
                let i = at.index(bytes.len());
                bytes[i] = value;
            }
            bytes.truncate(((bytes.len() as f64) * keep) as usize);
            let checked = gtd_ros::mcap_check::check(&bytes);
            prop_assert!(checked.valid_len <= bytes.len());
            prop_assert_eq!(checked.problem.is_none(), checked.valid_len == bytes.len());
            let _ = read_all(Path::new("mutated.mcap"), &bytes);
            prop_assert!(ALLOCATOR.allocated() < LIMIT / 2);
        }
    }
}
