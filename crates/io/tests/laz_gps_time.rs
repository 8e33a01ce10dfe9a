//! LAZ GPS times that switch between time sequences ("flight lines"), valid and hostile.
//!
//! LASzip codes a point's GPS time against one of four remembered sequences; a point of another
//! sequence than the previous one is coded as a "switch" symbol, then as a difference in the
//! selected sequence. `laz` 0.13 decoded every switch by calling itself again, so a crafted file
//! holding millions of consecutive switches (an adaptive model makes each cost ~10⁻⁴ bits)
//! overflowed the stack and aborted the process. The vendored `laz` (vendor/laz/PATCH.md)
//! decodes switches in a loop and refuses more than 8 in one point (valid files hold at most
//! one). These tests check both: interleaved flight lines in point formats 1, 3 (the v2 GPS-time
//! coder) and 6 (the layered one) decode to exactly what was written, and crafted or fuzzed
//! switch runs are errors naming the point (and the file), in every reader.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Cursor;
use std::path::{Path, PathBuf};

use gtd_io::{CopcFile, LasStream, PointSource, ReadLimits};

const SCALE: f64 = 0.001;

/// The start times of the interleaved flight lines: every two lie in different binary exponents,
/// so no time of one line differs from a time of another by less than 2³¹ in its bit pattern:
/// a change of line is a sequence switch (or a new sequence) for the LASzip coder.
const LINE_START: [f64; 5] = [1000.0, 5.0e8, 3.7e5, 2.0e7, 100.0];

/// One point as written: raw coordinates (scaled by [`SCALE`], no offset) and GPS time.
#[derive(Debug, Clone, Copy)]
struct Written {
    raw: [i32; 3],
    gps_time: f64,
}

impl Written {
    fn xyz(&self) -> [f64; 3] {
        // The `las` transform (scale · n + offset, offset 0): what its reader computes.
        self.raw.map(|n| SCALE * f64::from(n))
    }
}

/// `n` points whose flight line changes irregularly: runs of one line, strict alternation, and
/// a fifth line that appears late, so the coder also replaces one of its four sequences. Within
/// a line the time advances by 1 or 2 × 10⁻⁵ s or stays (two returns of one pulse).
fn flight_lines(n: usize) -> Vec<Written> {
    let mut next = [0u32; 5];
    (0..n)
        .map(|i| {
            let line = match i % 13 {
                0..=3 => 0,
                4 | 6 | 8 => 1,
                5 | 7 => 2,
                9 | 10 => 3,
                _ if i > n / 2 => 4,
                _ => i % 3,
            };
            let k = next[line];
            next[line] += if i % 11 == 0 {
                0
            } else {
                1 + u32::from(i % 5 == 0)
            };
            let i32_of = |v: usize| i32::try_from(v).unwrap();
            Written {
                raw: [
                    i32_of(i) * 7 - 9000,
                    i32_of(line) * 1000 + i32_of(i % 17),
                    -i32_of(i),
                ],
                gps_time: LINE_START[line] + f64::from(k) * 1e-5,
            }
        })
        .collect()
}

/// How many points a LASzip coder must code as a switch to an earlier sequence: the time is
/// more than 2³¹ bit patterns away from the previous point's, but within that of one of the
/// other three sequences it remembers (the compressor's own rule, in laz's gps.rs / point6.rs).
fn switches_needed(points: &[Written]) -> usize {
    let bits = |t: f64| t.to_bits() as i64;
    let near = |a: i64, b: i64| i32::try_from(a.wrapping_sub(b)).is_ok();
    let mut sequences = [0i64; 4];
    let (mut last, mut next, mut switches) = (0usize, 0usize, 0usize);
    sequences[0] = bits(points[0].gps_time);
    for p in &points[1..] {
        let t = bits(p.gps_time);
        if !near(t, sequences[last]) {
            if let Some(i) = (1..4).find(|i| near(t, sequences[(last + i) & 3])) {
                last = (last + i) & 3;
                switches += 1;
            } else {
                next = (next + 1) & 3;
                last = next;
            }
        }
        sequences[last] = t;
    }
    switches
}

/// A LAZ file of `points` in point format `format`, written by the `las` crate.
fn write_laz(format: u8, points: &[Written]) -> Vec<u8> {
    let mut builder = las::Builder::from((1, 4));
    builder.point_format = las::point::Format::new(format).unwrap();
    builder.point_format.is_compressed = true;
    let t = las::Transform {
        scale: SCALE,
        offset: 0.0,
    };
    builder.transforms = las::Vector { x: t, y: t, z: t };
    let header = builder.into_header().unwrap();
    let mut w = las::Writer::new(Cursor::new(Vec::new()), header).unwrap();
    for p in points {
        let [x, y, z] = p.xyz();
        let color = (format == 3).then_some(las::Color::new(1, 2, 3));
        w.write_point(las::Point {
            x,
            y,
            z,
            gps_time: Some(p.gps_time),
            color,
            return_number: 1,
            number_of_returns: 1,
            ..Default::default()
        })
        .unwrap();
    }
    w.into_inner().unwrap().into_inner()
}

/// A file in the temporary folder, removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str, bytes: &[u8]) -> Self {
        let path = std::env::temp_dir().join(format!("gtd-{}-{name}", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        Self(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        std::fs::remove_file(&self.0).ok();
    }
}

fn streamed(path: &Path) -> Result<Vec<glam::DVec3>, gtd_io::IoError> {
    let mut s = LasStream::open(path, &ReadLimits::default())?;
    let mut out = Vec::new();
    while s.read_chunk(1000, &mut out)? > 0 {}
    Ok(out)
}

#[test]
fn interleaved_flight_lines_decode_to_what_was_written() {
    let points = flight_lines(3000);
    let switches = switches_needed(&points);
    assert!(switches > 1000, "the data needs only {switches} switches");
    for format in [1u8, 3, 6] {
        let bytes = write_laz(format, &points);
        // Through `las` (its reader decodes GPS times with the same laz).
        let mut reader = las::Reader::new(Cursor::new(bytes.clone())).unwrap();
        let read = reader.read_all().unwrap();
        assert_eq!(read.len(), points.len(), "format {format}");
        for (i, (got, want)) in read.points().zip(&points).enumerate() {
            let got = got.unwrap();
            assert_eq!(
                got.gps_time.map(f64::to_bits),
                Some(want.gps_time.to_bits()),
                "format {format}, point {i}"
            );
            assert_eq!(
                [got.x, got.y, got.z],
                want.xyz(),
                "format {format}, point {i}"
            );
        }
        // Through gtd-io, in memory and streamed.
        let want: Vec<glam::DVec3> = points.iter().map(|p| glam::DVec3::from(p.xyz())).collect();
        let cloud = gtd_io::read_las(bytes.clone()).unwrap();
        assert_eq!(cloud.points, want, "format {format}, in memory");
        let file = TempFile::new(&format!("flight-lines-{format}.laz"), &bytes);
        assert_eq!(
            streamed(&file.0).unwrap(),
            want,
            "format {format}, streamed"
        );
    }
}

/// The fuzzer's finding: a point format 1 LAZ (v2 GPS-time coder) whose second point's GPS time
/// is a long run of switch symbols. Before the patch every reader overflowed the stack.
#[test]
fn the_fuzzed_switch_run_is_an_error_in_every_reader() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz/laz-gps-time-switches.laz");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes[104], 0x80 | 1, "point format 1, compressed");
    let e = gtd_io::read_las_file(&path).unwrap_err();
    assert_eq!(e.path(), Some(path.as_path()), "{e}");
    let message = e.to_string();
    assert!(
        message.contains("too many sequence switches") && message.contains("point 0 of the 300"),
        "{message}"
    );
    let e = streamed(&path).unwrap_err();
    assert_eq!(e.path(), Some(path.as_path()), "{e}");
    assert!(e.to_string().contains("too many sequence switches"), "{e}");
    // Not a COPC file (LAS 1.2): refused before any point is decoded.
    assert!(CopcFile::open(&path, &ReadLimits::default()).is_err());
}

/// The byte range of the GPS-time layer of the only chunk of a point format 6 LAZ file from
/// [`write_laz`]: after the chunk table offset (8 bytes), the first point whole (30 bytes), the
/// point count and nine layer sizes (u32 each), the layers in order, GPS time last.
fn gps_layer(bytes: &[u8]) -> std::ops::Range<usize> {
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    let data_start = u32_at(96);
    let sizes_at = data_start + 8 + 30 + 4;
    let before: usize = (0..8).map(|l| u32_at(sizes_at + 4 * l)).sum();
    let start = sizes_at + 9 * 4 + before;
    start..start + u32_at(sizes_at + 4 * 8)
}

/// A layered (point format 6) file whose GPS-time layer is replaced by a million switch
/// symbols, coded with laz's own arithmetic coder and model: a few dozen bytes. Before the
/// patch this aborted the test binary (a stack overflow); now it is an error naming the point.
#[test]
fn a_crafted_layered_switch_run_is_an_error_not_a_stack_overflow() {
    let points = flight_lines(300);
    let mut bytes = write_laz(6, &points);
    let layer = gps_layer(&bytes);
    // The layer of the genuine file decodes (the range is right).
    assert_eq!(gtd_io::read_las(bytes.clone()).unwrap().len(), 300);

    // Point 1's GPS time, coded after a zero difference: the 5-symbol model, where symbols 2–4
    // switch to sequence last + 1–3 (laz point6.rs, `gps_time_no_diff`).
    let mut encoder = laz::encoders::ArithmeticEncoder::new(Vec::new());
    let mut model = laz::models::ArithmeticModelBuilder::new(5).build();
    for _ in 0..1_000_000 {
        encoder.encode_symbol(&mut model, 2).unwrap();
    }
    encoder.done().unwrap();
    let crafted = encoder.into_inner();
    assert!(
        crafted.len() <= layer.len(),
        "{} crafted bytes, a layer of {}",
        crafted.len(),
        layer.len()
    );
    // Same layer size (zeros after the coded run), so no size or table changes.
    bytes[layer.clone()].fill(0);
    bytes[layer.start..layer.start + crafted.len()].copy_from_slice(&crafted);

    let e = gtd_io::read_las(bytes.clone()).unwrap_err().to_string();
    assert!(
        e.contains("too many sequence switches") && e.contains("point 0 of the 300"),
        "{e}"
    );
    let file = TempFile::new("crafted-switches.laz", &bytes);
    let e = streamed(&file.0).unwrap_err();
    assert_eq!(e.path(), Some(file.0.as_path()), "{e}");
    assert!(e.to_string().contains("too many sequence switches"), "{e}");
    // `las` itself (gtd-io's in-memory reader runs it) reports it as invalid data.
    let mut reader = las::Reader::new(Cursor::new(bytes)).unwrap();
    let e = reader.read_all().unwrap_err().to_string();
    assert!(e.contains("too many sequence switches"), "{e}");
}

/// Points from (line, step) pairs: line `l` starts at [`LINE_START`]`[l]` and advances by
/// `step` × 10⁻⁵ s per point (0: the same time again).
fn from_steps(steps: &[(usize, u32)]) -> Vec<Written> {
    let mut next = [0u32; 5];
    steps
        .iter()
        .enumerate()
        .map(|(i, &(line, step))| {
            let k = next[line];
            next[line] += step;
            let i = i32::try_from(i).unwrap();
            Written {
                raw: [i, -3 * i, i % 100],
                gps_time: LINE_START[line] + f64::from(k) * 1e-5,
            }
        })
        .collect()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]
    /// Any interleaving of up to five flight lines decodes to the GPS times written, in the v2
    /// (format 1) and the layered (format 6) coder.
    #[test]
    fn any_interleaving_of_flight_lines_round_trips(
        steps in proptest::collection::vec((0usize..5, 0u32..3), 2..400),
        layered: bool,
    ) {
        let points = from_steps(&steps);
        let bytes = write_laz(if layered { 6 } else { 1 }, &points);
        let mut reader = las::Reader::new(Cursor::new(bytes)).unwrap();
        let read = reader.read_all().unwrap();
        let got: Vec<u64> = read
            .points()
            .map(|p| p.unwrap().gps_time.unwrap().to_bits())
            .collect();
        let want: Vec<u64> = points.iter().map(|p| p.gps_time.to_bits()).collect();
        proptest::prop_assert_eq!(got, want);
    }
}
