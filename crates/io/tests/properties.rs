#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Property tests: writer → reader round trips are the identity, and no input makes a reader
//! panic (arbitrary bytes and mutations of valid files).

use glam::DVec3;
use gtd_io::{
    read_cloud, read_depth_png, read_pcd, read_ply, read_ply_cloud, write_depth_png,
    write_pcd_with, write_ply, Column, ColumnData, PcdFormat, PlyFormat, PlyTable,
};
use proptest::prelude::*;

fn finite_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        -1.0e3f32..1.0e3,
        proptest::num::f32::NORMAL | proptest::num::f32::SUBNORMAL | proptest::num::f32::ZERO,
    ]
}

fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1.0e3f64..1.0e3,
        proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
    ]
}

fn column_data(n: usize) -> impl Strategy<Value = ColumnData> {
    prop_oneof![
        proptest::collection::vec(any::<i8>(), n).prop_map(ColumnData::I8),
        proptest::collection::vec(any::<u8>(), n).prop_map(ColumnData::U8),
        proptest::collection::vec(any::<i16>(), n).prop_map(ColumnData::I16),
        proptest::collection::vec(any::<u16>(), n).prop_map(ColumnData::U16),
        proptest::collection::vec(any::<i32>(), n).prop_map(ColumnData::I32),
        proptest::collection::vec(any::<u32>(), n).prop_map(ColumnData::U32),
        proptest::collection::vec(finite_f32(), n).prop_map(ColumnData::F32),
        proptest::collection::vec(finite_f64(), n).prop_map(ColumnData::F64),
    ]
}

/// Points, extra columns named `a0`, `a1`, … and whether x y z are f64.
fn cloud_case() -> impl Strategy<Value = (Vec<DVec3>, Vec<Column>, bool)> {
    (0usize..40, 0usize..4, any::<bool>()).prop_flat_map(|(n, n_extra, xyz_f64)| {
        let coordinate = if xyz_f64 {
            finite_f64().boxed()
        } else {
            finite_f32().prop_map(f64::from).boxed()
        };
        (
            proptest::collection::vec((coordinate.clone(), coordinate.clone(), coordinate), n)
                .prop_map(|v| {
                    v.into_iter()
                        .map(|(x, y, z)| DVec3::new(x, y, z))
                        .collect::<Vec<_>>()
                }),
            proptest::collection::vec(column_data(n), n_extra).prop_map(|data| {
                data.into_iter()
                    .enumerate()
                    .map(|(i, d)| Column::new(format!("a{i}"), d))
                    .collect::<Vec<_>>()
            }),
            Just(xyz_f64),
        )
    })
}

fn pcd_format() -> impl Strategy<Value = PcdFormat> {
    prop_oneof![
        Just(PcdFormat::Ascii),
        Just(PcdFormat::Binary),
        Just(PcdFormat::BinaryCompressed)
    ]
}

fn ply_format() -> impl Strategy<Value = PlyFormat> {
    prop_oneof![Just(PlyFormat::Ascii), Just(PlyFormat::BinaryLittleEndian)]
}

fn ply_table() -> impl Strategy<Value = PlyTable> {
    (0usize..30, 1usize..6).prop_flat_map(|(n, n_columns)| {
        (
            proptest::collection::vec(column_data(n), n_columns),
            proptest::collection::vec("[ -~]{0,12}", 0..3),
        )
            .prop_map(|(data, comments)| PlyTable {
                columns: data
                    .into_iter()
                    .enumerate()
                    .map(|(i, d)| Column::new(["x", "y", "z", "red", "p4", "p5"][i], d))
                    .collect(),
                comments,
            })
    })
}

/// Applies up to a few byte edits, insertions, deletions and a truncation.
fn mutate(mut bytes: Vec<u8>, edits: &[(usize, u8, u8)], cut: Option<usize>) -> Vec<u8> {
    for &(at, value, op) in edits {
        if bytes.is_empty() {
            bytes.push(value);
            continue;
        }
        let at = at % bytes.len();
        match op % 4 {
            0 => bytes[at] = value,
            1 => bytes.insert(at, value),
            2 => {
                bytes.remove(at);
            }
            // Digits mostly land in header numbers (counts, sizes): the dangerous edits.
            _ => bytes[at] = b'0' + value % 10,
        }
    }
    if let Some(cut) = cut {
        let len = bytes.len();
        bytes.truncate(cut % (len + 1));
    }
    bytes
}

fn edits() -> impl Strategy<Value = (Vec<(usize, u8, u8)>, Option<usize>)> {
    (
        proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 0..6),
        any::<Option<usize>>(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn pcd_write_read_is_identity((points, extra, xyz_f64) in cloud_case(), format in pcd_format()) {
        let mut file = Vec::new();
        write_pcd_with(&mut file, &points, &extra, format, xyz_f64).unwrap();
        let cloud = read_pcd(&file).unwrap();
        prop_assert_eq!(&cloud.points, &points);
        prop_assert_eq!(cloud.width as usize, points.len());
        prop_assert_eq!(cloud.extra.len(), extra.len());
        for (c, (name, values)) in extra.iter().zip(&cloud.extra) {
            prop_assert_eq!(&c.name, name);
            prop_assert_eq!(&c.to_f64_vec(), values);
        }
    }

    #[test]
    fn ply_write_read_is_identity(table in ply_table(), format in ply_format()) {
        let mut file = Vec::new();
        write_ply(&mut file, &table, format).unwrap();
        prop_assert_eq!(read_ply(&file).unwrap(), table);
    }

    #[test]
    fn depth_png_write_read_is_identity(w in 1u32..20, h in 1u32..20, seed in any::<u16>()) {
        let data: Vec<u16> = (0..w * h).map(|i| (i as u16).wrapping_mul(seed).wrapping_add(seed)).collect();
        let mut file = Vec::new();
        write_depth_png(&mut file, w, h, &data).unwrap();
        prop_assert_eq!(read_depth_png(&file).unwrap(), (w, h, data));
    }

    #[test]
    fn readers_never_panic_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let _ = read_pcd(&bytes);
        let _ = read_ply(&bytes);
        let _ = read_cloud(&bytes);
        let _ = read_depth_png(&bytes);
        let mut pcd = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nDATA binary_compressed\n".to_vec();
        pcd.extend_from_slice(&bytes);
        let _ = read_pcd(&pcd);
        let mut ply = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty list uchar float l\nproperty float x\nend_header\n".to_vec();
        ply.extend_from_slice(&bytes);
        let _ = read_ply(&ply);
    }

    #[test]
    fn pcd_reader_never_panics_on_mutated_files(
        (points, extra, xyz_f64) in cloud_case(),
        format in pcd_format(),
        (edits, cut) in edits(),
    ) {
        let mut file = Vec::new();
        write_pcd_with(&mut file, &points, &extra, format, xyz_f64).unwrap();
        let mutated = mutate(file, &edits, cut);
        if let Ok(cloud) = read_pcd(&mutated) {
            // Whatever was accepted is self-consistent.
            prop_assert!(cloud.points.iter().all(|p| p.is_finite()));
            for (_, column) in &cloud.extra {
                prop_assert_eq!(column.len(), cloud.points.len());
            }
        }
    }

    #[test]
    fn ply_reader_never_panics_on_mutated_files(
        table in ply_table(),
        format in ply_format(),
        (edits, cut) in edits(),
    ) {
        let mut file = Vec::new();
        write_ply(&mut file, &table, format).unwrap();
        let mutated = mutate(file, &edits, cut);
        if let Ok(table) = read_ply(&mutated) {
            let n = table.len();
            prop_assert!(table.columns.iter().all(|c| c.len() == n));
        }
        let _ = read_ply_cloud(&mutated);
    }

    #[test]
    fn png_reader_never_panics_on_mutated_files(w in 1u32..16, h in 1u32..16, (edits, cut) in edits()) {
        let mut file = Vec::new();
        write_depth_png(&mut file, w, h, &vec![1234; (w * h) as usize]).unwrap();
        let _ = read_depth_png(&mutate(file, &edits, cut));
    }
}
