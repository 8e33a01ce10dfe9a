//! Hostile LAS / LAZ / COPC files (the fuzzer's findings in `tests/fixtures/fuzz/`) are read
//! under an allocation limit: every reader returns (an error or a result) without asking for
//! memory the file did not pay for. A request beyond the limit aborts this test binary.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::alloc::System;
use std::path::Path;

use cap::Cap;
use gtd_io::{CopcFile, LasStream, PointSource, ReadLimits};

/// Far above what these few-kilobyte files need, far below the gigabytes `laz` reserved from
/// their unchecked counts and sizes.
const LIMIT: usize = 256 << 20;

#[global_allocator]
static ALLOCATOR: Cap<System> = Cap::new(System, LIMIT);

/// Every reader on one file, as the fuzz target `las_reader` runs them; whether each failed.
fn read_all(path: &Path) -> [bool; 3] {
    let limits = ReadLimits::default();
    let bytes = std::fs::read(path).unwrap();
    let in_memory = gtd_io::read_las_with(bytes, &limits).is_err();
    let streamed = LasStream::open(path, &limits)
        .and_then(|mut s| {
            let mut out = Vec::new();
            while s.read_chunk(4096, &mut out)? > 0 {
                out.clear();
            }
            Ok(())
        })
        .is_err();
    let copc = CopcFile::open(path, &limits)
        .and_then(|mut f| {
            let mut out = Vec::new();
            for node in 0..f.nodes().len() {
                f.read_node(node, &mut out)?;
            }
            Ok(())
        })
        .is_err();
    [in_memory, streamed, copc]
}

#[test]
fn the_fuzzer_findings_are_errors_within_the_allocation_limit() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 2, "{files:?}");
    for path in &files {
        // Each finding is malformed for the reader that found it: the in-memory one.
        let [in_memory, _, _] = read_all(path);
        assert!(in_memory, "{} was read", path.display());
    }
}

#[test]
fn a_layer_size_beyond_the_chunk_is_refused_naming_the_chunk() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz");
    let bytes = std::fs::read(dir.join("laz-layer-size-4gib.laz")).unwrap();
    let e = gtd_io::read_las(bytes).unwrap_err().to_string();
    assert!(
        e.contains("LAZ chunk at byte") && e.contains("layers declare"),
        "{e}"
    );
}
