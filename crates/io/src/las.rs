//! LAS 1.0–1.4 and LAZ (LASzip-compressed LAS) input through the `las` crate: coordinates as
//! f64 through each file's scale and offset (`x = X·scale_x + offset_x`).
//!
//! Points are read in batches of [`LAS_BATCH_POINTS`], so a header that claims more points than
//! the file holds fails at the end of the data instead of allocating its claim.

use std::io::Cursor;
use std::path::Path;

use glam::DVec3;

use crate::{IoError, PointCloud};

/// Points decoded per batch.
pub const LAS_BATCH_POINTS: u64 = 1 << 16;

fn las_err(e: impl std::fmt::Display) -> IoError {
    IoError::Las {
        message: e.to_string(),
    }
}

/// Whether `bytes` start with the LAS file signature `LASF` (LAS and LAZ alike).
pub(crate) fn looks_like_las(bytes: &[u8]) -> bool {
    bytes.starts_with(b"LASF")
}

fn read_from(mut reader: las::Reader) -> Result<PointCloud, IoError> {
    let header = reader.header().clone();
    let declared = header.number_of_points();
    let mut points = Vec::new();
    let mut intensity = Vec::new();
    let mut classification = Vec::new();
    let mut dropped = 0usize;
    let mut batch = las::PointDataBuilder::new().for_header(&header).build();
    let mut read = 0u64;
    while read < declared {
        let want = (declared - read).min(LAS_BATCH_POINTS);
        let n = reader.fill_points(want, &mut batch).map_err(|e| {
            las_err(format!(
                "point {read} of the {declared} the header declares: {e}"
            ))
        })?;
        if n == 0 {
            return Err(las_err(format!(
                "the data ends after {read} of the {declared} points the header declares"
            )));
        }
        read += n;
        for point in batch.points() {
            let p = point.map_err(|e| las_err(format!("point near {read}: {e}")))?;
            let v = DVec3::new(p.x, p.y, p.z);
            if v.is_finite() {
                points.push(v);
                intensity.push(f64::from(p.intensity));
                classification.push(f64::from(u8::from(p.classification)));
            } else {
                dropped += 1;
            }
        }
    }
    let width = u32::try_from(points.len()).unwrap_or(u32::MAX);
    Ok(PointCloud {
        points,
        width,
        height: 1,
        viewpoint: None,
        dropped_non_finite: dropped,
        fields: ["x", "y", "z", "intensity", "classification"]
            .map(String::from)
            .to_vec(),
        extra: vec![
            ("intensity".into(), intensity),
            ("classification".into(), classification),
        ],
    })
}

/// Reads a LAS or LAZ file held in memory.
///
/// ```rust
/// let err = gtd_io::read_las(b"LASF but not a header".to_vec()).unwrap_err();
/// assert!(err.to_string().starts_with("LAS"), "{err}");
/// ```
pub fn read_las(bytes: Vec<u8>) -> Result<PointCloud, IoError> {
    read_from(las::Reader::new(Cursor::new(bytes)).map_err(las_err)?)
}

/// Reads a `.las` or `.laz` file; errors name the file.
pub fn read_las_file(path: &Path) -> Result<PointCloud, IoError> {
    let reader = las::Reader::from_path(path).map_err(|e| las_err(e).with_path(path))?;
    read_from(reader).map_err(|e| e.with_path(path))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    fn write(points: &[[i32; 3]], scale: f64, offset: f64, laz: bool) -> Vec<u8> {
        let mut builder = las::Builder::from((1, 4));
        builder.point_format = las::point::Format::new(0).unwrap();
        builder.point_format.is_compressed = laz;
        builder.transforms = las::Vector {
            x: las::Transform { scale, offset },
            y: las::Transform {
                scale,
                offset: -offset,
            },
            z: las::Transform { scale, offset: 0.0 },
        };
        let header = builder.into_header().unwrap();
        let mut w = las::Writer::new(Cursor::new(Vec::new()), header).unwrap();
        for p in points {
            w.write_point(las::Point {
                x: f64::from(p[0]) * scale + offset,
                y: f64::from(p[1]) * scale - offset,
                z: f64::from(p[2]) * scale,
                intensity: 7,
                ..Default::default()
            })
            .unwrap();
        }
        w.into_inner().unwrap().into_inner()
    }

    #[test]
    fn truncated_and_junk_files_are_errors() {
        let bytes = write(&[[1, 2, 3], [4, 5, 6]], 0.001, 10.0, false);
        let short = bytes[..bytes.len() - 10].to_vec();
        let e = read_las(short).unwrap_err();
        assert!(matches!(e, IoError::Las { .. }), "{e}");
        assert!(read_las(b"LASF".to_vec()).is_err());
        assert!(looks_like_las(&bytes) && !looks_like_las(b"ply\n"));
    }

    proptest! {
        /// LAS and LAZ give the points through scale and offset, in file order.
        #[test]
        fn coordinates_through_scale_and_offset(
            raw in proptest::collection::vec(proptest::array::uniform3(-100_000i32..100_000), 1..50),
            laz: bool, offset in -1000.0f64..1000.0,
        ) {
            let scale = 0.001;
            let cloud = read_las(write(&raw, scale, offset, laz)).unwrap();
            prop_assert_eq!(cloud.points.len(), raw.len());
            for (p, r) in cloud.points.iter().zip(&raw) {
                // The writer rounds (x - offset) / scale to an integer; the reader inverts it.
                prop_assert!((p.x - (f64::from(r[0]) * scale + offset)).abs() < 1e-9);
                prop_assert!((p.y - (f64::from(r[1]) * scale - offset)).abs() < 1e-9);
                prop_assert!((p.z - f64::from(r[2]) * scale).abs() < 1e-9);
            }
            prop_assert_eq!(cloud.extra("intensity").unwrap()[0], 7.0);
        }
    }
}
