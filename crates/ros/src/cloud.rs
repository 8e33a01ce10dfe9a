//! `sensor_msgs/msg/PointCloud2` to points and back.
//!
//! Decoding finds `x`, `y`, `z` by name at any offset (padding and extra fields such as
//! `intensity` are skipped), as `FLOAT32` or `FLOAT64`, big- or little-endian, organised
//! (`height > 1`, `row_step` may exceed `width * point_step`) or not, and drops points with a
//! non-finite coordinate. Every size is checked against the bytes present before anything is
//! allocated. Encoding writes the graspability map and the curvature map as flat clouds of
//! `FLOAT32`/`UINT8` fields with a packed `rgb` (`0x00RRGGBB` in the bits of a `FLOAT32`, the
//! RViz / PCL convention).

use std::borrow::Cow;

use glam::DVec3;

use crate::msg::{Header, PointCloud2, PointField};
use crate::RosError;

/// The points of a decoded PointCloud2.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DecodedCloud {
    /// Stamp and frame of the cloud.
    pub header: Header,
    /// The finite points in data order (row-major).
    pub points: Vec<DVec3>,
    /// Declared width.
    pub width: u32,
    /// Declared height.
    pub height: u32,
    /// Points dropped because a coordinate was NaN or infinite.
    pub dropped_non_finite: usize,
    /// Field names in declaration order.
    pub fields: Vec<String>,
    /// Whether any of x, y, z is a `FLOAT32` field (24-bit significand: callers binning
    /// coordinates finely check the precision against their resolution).
    pub f32_coordinates: bool,
}

#[derive(Debug, Clone, Copy)]
struct Coord {
    offset: usize,
    f64: bool,
}

fn find_coord(cloud: &PointCloud2, name: &str, what: &str) -> Result<Coord, RosError> {
    let err = |message: String| RosError::PointCloud {
        what: what.to_string(),
        field: name.to_string(),
        message,
    };
    let field = cloud
        .fields
        .iter()
        .find(|f| f.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
            err(format!("missing (fields: {})", names.join(" ")))
        })?;
    let size = match field.datatype {
        PointField::FLOAT32 => 4,
        PointField::FLOAT64 => 8,
        other => {
            return Err(err(format!(
                "datatype {other} is not FLOAT32 (7) or FLOAT64 (8)"
            )))
        }
    };
    if field.count == 0 {
        return Err(err("count is 0".into()));
    }
    let end = u64::from(field.offset) + size;
    if end > u64::from(cloud.point_step) {
        return Err(err(format!(
            "offset {} + {size} bytes exceeds point_step {}",
            field.offset, cloud.point_step
        )));
    }
    Ok(Coord {
        offset: field.offset as usize,
        f64: size == 8,
    })
}

#[inline]
fn read(point: &[u8], c: Coord, big_endian: bool) -> f64 {
    // `find_coord` checked `offset + size <= point_step == point.len()`.
    if c.f64 {
        let mut b = [0u8; 8];
        if let Some(s) = point.get(c.offset..c.offset + 8) {
            b.copy_from_slice(s);
        }
        if big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }
    } else {
        let mut b = [0u8; 4];
        if let Some(s) = point.get(c.offset..c.offset + 4) {
            b.copy_from_slice(s);
        }
        f64::from(if big_endian {
            f32::from_be_bytes(b)
        } else {
            f32::from_le_bytes(b)
        })
    }
}

/// Decodes the `x y z` of every point of `cloud`. `what` names the message (topic and index)
/// in errors.
pub fn decode_points(cloud: &PointCloud2, what: &str) -> Result<DecodedCloud, RosError> {
    decode_points_within(cloud, what, u64::MAX)
}

/// [`decode_points`] with a point budget: a cloud whose `width × height` exceeds `max_points`
/// is refused with [`RosError::OverBudget`] before the point vector is allocated.
///
/// ```rust
/// use gtd_ros::{decode_points_within, graspability_cloud, GraspabilityPoint, RosError};
/// let p = GraspabilityPoint {
///     position: glam::DVec3::ZERO, rgb: [0; 3], graspability: 0.0, ground: false, interp: false,
/// };
/// let cloud = graspability_cloud(Default::default(), &[p, p, p]);
/// assert_eq!(decode_points_within(&cloud, "m", 3)?.points.len(), 3);
/// let err = decode_points_within(&cloud, "m", 2).unwrap_err();
/// assert!(matches!(err, RosError::OverBudget { declared: 3, limit: 2, .. }), "{err}");
/// # Ok::<(), RosError>(())
/// ```
pub fn decode_points_within(
    cloud: &PointCloud2,
    what: &str,
    max_points: u64,
) -> Result<DecodedCloud, RosError> {
    let err = |field: &str, message: String| RosError::PointCloud {
        what: what.to_string(),
        field: field.to_string(),
        message,
    };
    let (w, h, step, row_step) = (
        u64::from(cloud.width),
        u64::from(cloud.height),
        u64::from(cloud.point_step),
        u64::from(cloud.row_step),
    );
    if w * h > max_points {
        return Err(RosError::OverBudget {
            what: what.to_string(),
            declared: w * h,
            limit: max_points,
        });
    }
    let fields: Vec<String> = cloud.fields.iter().map(|f| f.name.clone()).collect();
    if w * h == 0 {
        return Ok(DecodedCloud {
            header: cloud.header.clone(),
            width: cloud.width,
            height: cloud.height,
            fields,
            ..DecodedCloud::default()
        });
    }
    let coords = [
        find_coord(cloud, "x", what)?,
        find_coord(cloud, "y", what)?,
        find_coord(cloud, "z", what)?,
    ];
    // u32 * u32 fits in u64.
    if row_step < w * step {
        return Err(err(
            "row_step",
            format!("{row_step} is less than width {w} × point_step {step}"),
        ));
    }
    // The last row only needs its points, not the full row_step.
    let needed = (h - 1)
        .checked_mul(row_step)
        .and_then(|v| v.checked_add(w * step))
        .ok_or_else(|| err("data", "height × row_step overflows".into()))?;
    if (cloud.data.len() as u64) < needed {
        return Err(err(
            "data",
            format!(
                "{} bytes, but height {h} × row_step {row_step} (width {w} × point_step {step}) needs {needed}",
                cloud.data.len()
            ),
        ));
    }
    let (step, row_step, w) = (step as usize, row_step as usize, w as usize);
    let big = cloud.is_bigendian;
    // Bounded by the data length checked above.
    let mut points = Vec::with_capacity(w * h as usize);
    let mut dropped = 0;
    for row in 0..h as usize {
        let start = row * row_step;
        let Some(row_bytes) = cloud.data.get(start..start + w * step) else {
            return Err(err("data", format!("row {row} out of range")));
        };
        for point in row_bytes.chunks_exact(step) {
            let p = DVec3::new(
                read(point, coords[0], big),
                read(point, coords[1], big),
                read(point, coords[2], big),
            );
            if p.is_finite() {
                points.push(p);
            } else {
                dropped += 1;
            }
        }
    }
    Ok(DecodedCloud {
        header: cloud.header.clone(),
        points,
        width: cloud.width,
        height: cloud.height,
        dropped_non_finite: dropped,
        fields,
        f32_coordinates: coords.iter().any(|c| !c.f64),
    })
}

/// One point of the graspability map as written to a PointCloud2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspabilityPoint {
    /// Voxel centre in the header's frame.
    pub position: DVec3,
    /// Display colour.
    pub rgb: [u8; 3],
    /// Graspability G_P in `[0, 1]`.
    pub graspability: f32,
    /// Whether the voxel is ground.
    pub ground: bool,
    /// Whether the voxel lies on interpolated surface only (method `gtd`).
    pub interp: bool,
}

/// One point of the curvature map as written to a PointCloud2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvaturePoint {
    /// Surface point in the header's frame.
    pub position: DVec3,
    /// Display colour.
    pub rgb: [u8; 3],
    /// Principal curvature k1.
    pub k1: f32,
    /// Principal curvature k2.
    pub k2: f32,
}

fn packed_rgb(rgb: [u8; 3]) -> [u8; 4] {
    let v = u32::from(rgb[0]) << 16 | u32::from(rgb[1]) << 8 | u32::from(rgb[2]);
    // The bits of the u32 as a little-endian FLOAT32 field.
    v.to_le_bytes()
}

/// Lays out `names` (with datatypes) at consecutive offsets; the point step.
fn layout(names: &[(&str, u8)]) -> (Vec<PointField>, u32) {
    let mut offset = 0;
    let fields = names
        .iter()
        .map(|&(name, datatype)| {
            let f = PointField {
                name: name.to_string(),
                offset,
                datatype,
                count: 1,
            };
            offset += PointField::datatype_size(datatype).unwrap_or(1);
            f
        })
        .collect();
    (fields, offset)
}

fn flat_cloud(
    header: Header,
    fields: Vec<PointField>,
    step: u32,
    n: usize,
    data: Vec<u8>,
) -> PointCloud2<'static> {
    let width = u32::try_from(n).unwrap_or(u32::MAX);
    PointCloud2 {
        header,
        height: 1,
        width,
        fields,
        is_bigendian: false,
        point_step: step,
        row_step: step.saturating_mul(width),
        data: Cow::Owned(data),
        is_dense: true,
    }
}

fn xyz_bytes(out: &mut Vec<u8>, p: DVec3) {
    for v in [p.x, p.y, p.z] {
        out.extend_from_slice(&(v as f32).to_le_bytes());
    }
}

/// The graspability map as a PointCloud2: fields `x y z rgb graspability` (`FLOAT32`),
/// `ground` and `interp` (`UINT8`, 1 for a ground voxel / a voxel on interpolated surface
/// only), padded to a 24-byte point.
pub fn graspability_cloud(header: Header, points: &[GraspabilityPoint]) -> PointCloud2<'static> {
    let (fields, _) = layout(&[
        ("x", PointField::FLOAT32),
        ("y", PointField::FLOAT32),
        ("z", PointField::FLOAT32),
        ("rgb", PointField::FLOAT32),
        ("graspability", PointField::FLOAT32),
        ("ground", PointField::UINT8),
        ("interp", PointField::UINT8),
    ]);
    const STEP: u32 = 24;
    let mut data = Vec::with_capacity(points.len() * STEP as usize);
    for p in points {
        xyz_bytes(&mut data, p.position);
        data.extend_from_slice(&packed_rgb(p.rgb));
        data.extend_from_slice(&p.graspability.to_le_bytes());
        data.extend_from_slice(&[u8::from(p.ground), u8::from(p.interp), 0, 0]);
    }
    flat_cloud(header, fields, STEP, points.len(), data)
}

/// The curvature map as a PointCloud2: fields `x y z rgb k1 k2`, all `FLOAT32`.
pub fn curvature_cloud(header: Header, points: &[CurvaturePoint]) -> PointCloud2<'static> {
    let (fields, step) = layout(&[
        ("x", PointField::FLOAT32),
        ("y", PointField::FLOAT32),
        ("z", PointField::FLOAT32),
        ("rgb", PointField::FLOAT32),
        ("k1", PointField::FLOAT32),
        ("k2", PointField::FLOAT32),
    ]);
    let mut data = Vec::with_capacity(points.len() * step as usize);
    for p in points {
        xyz_bytes(&mut data, p.position);
        data.extend_from_slice(&packed_rgb(p.rgb));
        data.extend_from_slice(&p.k1.to_le_bytes());
        data.extend_from_slice(&p.k2.to_le_bytes());
    }
    flat_cloud(header, fields, step, points.len(), data)
}

/// The values of the `FLOAT32` field `name` of every point, little- or big-endian as declared
/// (for reading back written maps, e.g. `graspability`).
pub fn float32_field(cloud: &PointCloud2, name: &str, what: &str) -> Result<Vec<f32>, RosError> {
    let err = |message: String| RosError::PointCloud {
        what: what.to_string(),
        field: name.to_string(),
        message,
    };
    let f = cloud
        .fields
        .iter()
        .find(|f| f.name == name)
        .ok_or_else(|| err("missing".into()))?;
    if f.datatype != PointField::FLOAT32 {
        return Err(err(format!("datatype {} is not FLOAT32", f.datatype)));
    }
    let (o, step) = (f.offset as usize, cloud.point_step as usize);
    if o + 4 > step || cloud.height > 1 && cloud.row_step as usize != step * cloud.width as usize {
        return Err(err("layout not supported for reading back".into()));
    }
    let n = cloud.width as usize * cloud.height as usize;
    if cloud.data.len() < n * step {
        return Err(err(format!(
            "data holds {} bytes, {} needed",
            cloud.data.len(),
            n * step
        )));
    }
    Ok(cloud.data[..n * step]
        .chunks_exact(step)
        .map(|p| {
            let b = [p[o], p[o + 1], p[o + 2], p[o + 3]];
            if cloud.is_bigendian {
                f32::from_be_bytes(b)
            } else {
                f32::from_le_bytes(b)
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    /// A cloud with `x y z` at the given offsets/types, `extra` bytes of padding per point.
    fn make(
        points: &[[f64; 3]],
        f64s: bool,
        big: bool,
        pad: u32,
        width: u32,
    ) -> PointCloud2<'static> {
        let size = if f64s { 8 } else { 4 };
        let dt = if f64s {
            PointField::FLOAT64
        } else {
            PointField::FLOAT32
        };
        // intensity first, then padding, then z x y (any order).
        let fields = vec![
            PointField {
                name: "intensity".into(),
                offset: 0,
                datatype: PointField::FLOAT32,
                count: 1,
            },
            PointField {
                name: "z".into(),
                offset: 4 + pad,
                datatype: dt,
                count: 1,
            },
            PointField {
                name: "x".into(),
                offset: 4 + pad + size,
                datatype: dt,
                count: 1,
            },
            PointField {
                name: "y".into(),
                offset: 4 + pad + 2 * size,
                datatype: dt,
                count: 1,
            },
        ];
        let step = 4 + pad + 3 * size + 3;
        let height = (points.len() as u32).div_ceil(width.max(1)).max(1);
        let row_step = step * width + 5;
        let mut data = vec![0xAAu8; (row_step * height) as usize];
        for (i, p) in points.iter().enumerate() {
            let (r, c) = (i as u32 / width, i as u32 % width);
            let base = (r * row_step + c * step) as usize;
            for (k, v) in [p[2], p[0], p[1]].into_iter().enumerate() {
                let at = base + (4 + pad + k as u32 * size) as usize;
                let bytes: Vec<u8> = match (f64s, big) {
                    (true, true) => v.to_be_bytes().to_vec(),
                    (true, false) => v.to_le_bytes().to_vec(),
                    (false, true) => (v as f32).to_be_bytes().to_vec(),
                    (false, false) => (v as f32).to_le_bytes().to_vec(),
                };
                data[at..at + size as usize].copy_from_slice(&bytes);
            }
        }
        PointCloud2 {
            header: Header::default(),
            height,
            width,
            fields,
            is_bigendian: big,
            point_step: step,
            row_step,
            data: Cow::Owned(data),
            is_dense: false,
        }
    }

    #[test]
    fn nan_points_are_dropped() {
        let c = make(
            &[
                [1.0, 2.0, 3.0],
                [f64::NAN, 0.0, 0.0],
                [4.0, 5.0, 6.0],
                [0.0, f64::INFINITY, 0.0],
            ],
            false,
            false,
            0,
            2,
        );
        let d = decode_points(&c, "m").unwrap();
        assert_eq!(
            d.points,
            vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0)]
        );
        assert_eq!(d.dropped_non_finite, 2);
        assert_eq!((d.width, d.height), (2, 2));
    }

    #[test]
    fn hostile_layouts_are_errors_naming_the_field() {
        let good = make(&[[1.0, 2.0, 3.0]], true, false, 2, 1);
        let mut c = good.clone();
        c.fields.retain(|f| f.name != "y");
        let e = decode_points(&c, "/points message 2")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/points message 2") && e.contains("`y`") && e.contains("missing"),
            "{e}"
        );
        let mut c = good.clone();
        c.fields[1].datatype = PointField::INT32;
        assert!(decode_points(&c, "m")
            .unwrap_err()
            .to_string()
            .contains("`z`"));
        let mut c = good.clone();
        c.fields[2].offset = c.point_step - 4;
        assert!(decode_points(&c, "m")
            .unwrap_err()
            .to_string()
            .contains("point_step"));
        let mut c = good.clone();
        c.width = u32::MAX;
        c.height = u32::MAX;
        let e = decode_points(&c, "m").unwrap_err().to_string();
        assert!(e.contains("row_step") || e.contains("data"), "{e}");
        let mut c = good.clone();
        c.row_step = u32::MAX;
        c.height = 3;
        assert!(decode_points(&c, "m")
            .unwrap_err()
            .to_string()
            .contains("`data`"));
        let mut c = good;
        c.data = Cow::Owned(c.data[..c.data.len() - 9].to_vec());
        assert!(decode_points(&c, "m")
            .unwrap_err()
            .to_string()
            .contains("`data`"));
    }

    #[test]
    fn written_maps_read_back() {
        let pts = [
            GraspabilityPoint {
                position: DVec3::new(1.0, 2.0, 3.0),
                rgb: [255, 0, 10],
                graspability: 0.5,
                ground: false,
                interp: true,
            },
            GraspabilityPoint {
                position: DVec3::new(-1.0, 0.0, 0.25),
                rgb: [0, 0, 0],
                graspability: 1.0,
                ground: true,
                interp: false,
            },
        ];
        let c = graspability_cloud(Header::default(), &pts);
        assert_eq!(c.data.len(), 48);
        assert_eq!(
            decode_points(&c, "m").unwrap().points,
            vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(-1.0, 0.0, 0.25)]
        );
        assert_eq!(
            float32_field(&c, "graspability", "m").unwrap(),
            vec![0.5, 1.0]
        );
        let rgb = float32_field(&c, "rgb", "m").unwrap();
        assert_eq!(rgb[0].to_bits(), 0xff000a);
        let ground_offset = c.fields[5].offset as usize;
        assert_eq!((c.data[ground_offset], c.data[24 + ground_offset]), (0, 1));
        assert_eq!(c.fields[6].name, "interp");
        let interp_offset = c.fields[6].offset as usize;
        assert_eq!((c.data[interp_offset], c.data[24 + interp_offset]), (1, 0));
        let k = curvature_cloud(
            Header::default(),
            &[CurvaturePoint {
                position: DVec3::X,
                rgb: [1, 2, 3],
                k1: -2.0,
                k2: 3.0,
            }],
        );
        assert_eq!(float32_field(&k, "k2", "m").unwrap(), vec![3.0]);
        assert_eq!(k.point_step, 24);
    }

    proptest! {
        /// Any layout (f32/f64, endianness, padding, organised width) decodes to the points.
        #[test]
        fn decode_recovers_the_points(
            mut pts in proptest::collection::vec(proptest::array::uniform3(-1e3f64..1e3), 1..40),
            f64s: bool, big: bool, pad in 0u32..7, seed in 0usize..100,
        ) {
            let width = 1 + seed % pts.len();
            pts.truncate(pts.len() / width * width);
            let c = make(&pts, f64s, big, pad, width as u32);
            let d = decode_points(&c, "m").unwrap();
            prop_assert_eq!(d.points.len(), pts.len());
            prop_assert_eq!(d.dropped_non_finite, 0);
            prop_assert_eq!(d.f32_coordinates, !f64s);
            for (p, q) in d.points.iter().zip(&pts) {
                let q = if f64s { DVec3::from_array(*q) } else { DVec3::new(q[0] as f32 as f64, q[1] as f32 as f64, q[2] as f32 as f64) };
                prop_assert_eq!(*p, q);
            }
        }

        /// No byte string makes the decoder panic; the data is never over-read.
        #[test]
        fn arbitrary_headers_never_panic(w in any::<u32>(), h in 0u32..5, step in any::<u32>(), row in any::<u32>(), off in any::<u32>(), len in 0usize..200) {
            let mut c = make(&[[1.0, 2.0, 3.0]], false, false, 0, 1);
            c.width = w; c.height = h; c.point_step = step; c.row_step = row;
            c.fields[2].offset = off;
            c.data = Cow::Owned(vec![0; len]);
            let _ = decode_points(&c, "m");
        }
    }
}
