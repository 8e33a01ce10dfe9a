//! Point cloud and depth image I/O for the graspable-target-detection pipeline: the input
//! stage of the thesis's Sec. 3.2 (point clouds from the SRL / ClimbLab repositories, depth
//! images of the camera model of Sec. 2.5.1, Eq. 2-12) and the output of the rendered maps of
//! Sec. 3.2.7. This crate only moves bytes; it implements no equation.
//!
//! - PCD v0.7 ([`read_pcd`], [`write_pcd`]): `ascii`, `binary` and `binary_compressed`
//!   (LZF, column-major), any field order and numeric type, organized clouds with NaN holes,
//!   `VIEWPOINT`, padding fields.
//! - PLY ([`read_ply`], [`read_ply_cloud`], [`write_ply`]): `ascii`, `binary_little_endian`,
//!   `binary_big_endian`; the vertex element as typed [`Column`]s, other elements skipped.
//! - PNG ([`read_depth_png`], [`write_depth_png`], [`write_rgb_png`]): 16-bit grayscale depth,
//!   8-bit RGB renders.
//! - LAS 1.0–1.4 and LAZ input ([`read_las`], [`read_las_file`]): f64 coordinates through the
//!   file's scale and offset.
//! - Rig files ([`rig_file`]): the TOML description of a multi-camera depth rig, parsed into
//!   a [`gtd_merge::Rig`] and written back bit-identically.
//! - COPC (a LAZ 1.4 file with an octree index) read node by node ([`CopcFile`]: the octree
//!   nodes whose cube meets a box, each node's LAZ chunk decoded on its own), and streamed
//!   whole in file order ([`CopcStream`]); the tiled runs of gtd-tiles read each tile's
//!   nodes only.
//!
//! Points cross the crate boundary as [`glam::DVec3`] in the file's units (metres for every
//! cloud of this project). Readers are hostile-input safe: they never panic, validate every
//! header value, check the byte length a header implies against the bytes present before
//! allocating, and return an [`IoError`] that names the file, header line, field or element
//! at fault.
//!
//! ```rust
//! use glam::DVec3;
//! use gtd_io::{read_cloud, write_pcd, Column, PcdFormat};
//!
//! let points = vec![DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.25, -0.5, 1.5)];
//! let mut file = Vec::new();
//! write_pcd(&mut file, &points, &[Column::u32("rgb", vec![0xff0000, 0x00ff00])], PcdFormat::Binary)?;
//! let cloud = read_cloud(&file)?;
//! assert_eq!(cloud.points, points);
//! assert_eq!(cloud.extra("rgb"), Some(&[16711680.0, 65280.0][..]));
//! # Ok::<(), gtd_io::IoError>(())
//! ```
#![forbid(unsafe_code)]

mod column;
mod copc;
mod depth_png;
mod error;
mod las;
mod lzf;
mod pcd;
mod ply;
pub mod rig_file;
mod stream;

use std::path::Path;

use glam::{DQuat, DVec3};

pub use column::{Column, ColumnData, ScalarType};
pub use copc::{
    is_copc, CopcFile, CopcInfo, CopcNode, CopcStream, VoxelKey, COPC_ENTRY_BYTES, COPC_INFO_BYTES,
    COPC_MAX_LEVEL,
};
pub use depth_png::{
    read_depth_png, read_png_dimensions, write_depth_png, write_rgb_png, MAX_IMAGE_PIXELS,
};
pub use error::{IoError, WithPath};
pub use las::{
    decoder_panic_is_handled, read_las, read_las_file, read_las_file_with, read_las_with,
    LasStream, LAS_BATCH_BYTES, LAS_BATCH_POINTS,
};
pub use lzf::LzfError;
pub use pcd::PcdStream;
pub use pcd::MAX_PCD_UNCOMPRESSED_BYTES;
pub use pcd::{
    read_pcd, read_pcd_file, write_pcd, write_pcd_with, write_pcd_with_options, PcdFormat,
    PcdWriteOptions,
};
pub use ply::{read_ply, read_ply_cloud, read_ply_file, write_ply, PlyFormat, PlyStream, PlyTable};
pub use stream::{open_point_source, PointSource};

/// The acquisition viewpoint a PCD file declares (`VIEWPOINT tx ty tz qw qx qy qz`):
/// the sensor pose in the cloud's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Viewpoint {
    /// Sensor origin in the cloud frame, metres.
    pub translation: DVec3,
    /// Sensor orientation in the cloud frame (unit quaternion).
    pub rotation: DQuat,
}

impl Default for Viewpoint {
    fn default() -> Self {
        Viewpoint {
            translation: DVec3::ZERO,
            rotation: DQuat::IDENTITY,
        }
    }
}

/// A point cloud as read from a file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// The finite points, in file order (non-finite ones are dropped).
    pub points: Vec<DVec3>,
    /// Declared width (points per row of an organized cloud; the point count otherwise).
    pub width: u32,
    /// Declared height (rows of an organized cloud; 1 otherwise).
    pub height: u32,
    /// The declared viewpoint, if the file has one.
    pub viewpoint: Option<Viewpoint>,
    /// How many points were dropped because x, y or z was NaN or infinite.
    pub dropped_non_finite: usize,
    /// Every field (PCD) or vertex property (PLY) name the file declared, in file order,
    /// padding fields included.
    pub fields: Vec<String>,
    /// Per-point attributes other than x, y, z, as `(name, values)` in file order with `values`
    /// aligned with `points` (rows of dropped points removed). PCD: every count-1 field that is
    /// not padding (`intensity`, `normal_x`, `curvature`, …); `rgb`/`rgba` hold the packed
    /// `0xAARRGGBB` integer whatever their declared TYPE. PLY: every scalar vertex property, plus
    /// a packed `rgb` built from `uchar` `red`/`green`/`blue`.
    pub extra: Vec<(String, Vec<f64>)>,
    /// Whether any of x, y, z was stored as a 32-bit float (24-bit significand: at a magnitude
    /// of 10⁶ m neighbouring values are 6 cm apart). Callers that bin coordinates finely check
    /// the precision against their resolution (see [`f32_spacing`]).
    pub f32_coordinates: bool,
}

impl PointCloud {
    /// The extra column named `name`, aligned with [`PointCloud::points`].
    pub fn extra(&self, name: &str) -> Option<&[f64]> {
        self.extra
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// Number of (finite) points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud has no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Default point budget: as many points (three `f64`, 24 bytes each) as fit in the 1 GiB the
/// voxel grid's default cell budget allows for occupancy bits, 44,739,242 points. The largest
/// cloud of this project has 1.4 M points.
pub const DEFAULT_MAX_POINTS: usize = (1 << 30) / 24;

/// Limits the readers enforce from the header, before decoding or allocating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Most points (PCD `POINTS`, PLY vertex count, depth pixels of a rig) accepted.
    pub max_points: usize,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits {
            max_points: DEFAULT_MAX_POINTS,
        }
    }
}

impl ReadLimits {
    /// Refuses `declared` (what a header says) when it exceeds [`ReadLimits::max_points`].
    ///
    /// # Errors
    /// [`IoError::OverBudget`] naming `what` and the `max_points` parameter.
    pub fn check_points(&self, what: &str, declared: u64) -> Result<(), IoError> {
        if declared > self.max_points as u64 {
            return Err(IoError::OverBudget {
                what: what.to_string(),
                declared,
                limit: self.max_points as u64,
                parameter: "max_points".into(),
            });
        }
        Ok(())
    }
}

/// Distance between neighbouring `f32` values at magnitude `magnitude` (the unit in the last
/// place): the finest position an `f32` coordinate can hold there.
///
/// ```rust
/// assert_eq!(gtd_io::f32_spacing(1.0), f64::from(f32::EPSILON));
/// assert_eq!(gtd_io::f32_spacing(4.0e6), 0.25);
/// ```
pub fn f32_spacing(magnitude: f64) -> f64 {
    let m = magnitude.abs();
    if !m.is_finite() || m < f64::from(f32::MIN_POSITIVE) {
        return f64::from(f32::MIN_POSITIVE);
    }
    // 2^(floor(log2 m) - 23)
    let exponent = m.log2().floor();
    2f64.powf(exponent - 23.0)
}

/// Strips a UTF-8 byte order mark (some Windows editors write one).
pub(crate) fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// Reads a whole file after checking that it is a regular file: a FIFO would block forever and
/// a device such as `/dev/zero` would never end, so both (and directories, sockets) are refused
/// before the file is opened, with [`IoError::NotRegularFile`] naming the file.
///
/// ```rust
/// let err = gtd_io::read_regular_file(std::path::Path::new("/dev/zero")).unwrap_err();
/// assert!(matches!(err.root(), gtd_io::IoError::NotRegularFile { .. }));
/// ```
pub fn read_regular_file(path: &Path) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    let not_regular = |meta: &std::fs::Metadata| {
        let kind = file_kind(&meta.file_type());
        IoError::NotRegularFile { kind }.with_path(path)
    };
    let meta = std::fs::metadata(path).with_path(path)?;
    if !meta.is_file() {
        return Err(not_regular(&meta));
    }
    let mut file = std::fs::File::open(path).with_path(path)?;
    // The path may have been swapped between the check and the open.
    let meta = file.metadata().with_path(path)?;
    if !meta.is_file() {
        return Err(not_regular(&meta));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.read_to_end(&mut bytes).with_path(path)?;
    Ok(bytes)
}

/// [`read_regular_file`] as UTF-8 text, a leading byte order mark removed.
///
/// # Errors
/// As [`read_regular_file`], or [`IoError::Io`] when the file is not UTF-8.
pub fn read_regular_text(path: &Path) -> Result<String, IoError> {
    let bytes = read_regular_file(path)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        IoError::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        ))
        .with_path(path)
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

fn file_kind(t: &std::fs::FileType) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO".into();
        }
        if t.is_char_device() {
            return "character device".into();
        }
        if t.is_block_device() {
            return "block device".into();
        }
        if t.is_socket() {
            return "socket".into();
        }
    }
    if t.is_dir() {
        "directory".into()
    } else {
        "not a file".into()
    }
}

/// Reads a point cloud from bytes, recognising PLY by its `ply` magic line and PCD by its
/// header keywords.
pub fn read_cloud(bytes: &[u8]) -> Result<PointCloud, IoError> {
    read_cloud_with(bytes, &ReadLimits::default())
}

/// [`read_cloud`] with explicit limits.
///
/// # Errors
/// [`IoError::OverBudget`] when the header declares more than `limits.max_points` points, any
/// reader error otherwise.
pub fn read_cloud_with(bytes: &[u8], limits: &ReadLimits) -> Result<PointCloud, IoError> {
    let bytes = strip_bom(bytes);
    if ply::looks_like_ply(bytes) {
        ply::read_ply_cloud_with(bytes, limits)
    } else if pcd::looks_like_pcd(bytes) {
        pcd::read_pcd_with(bytes, limits)
    } else if las::looks_like_las(bytes) {
        las::read_las_with(bytes.to_vec(), limits)
    } else {
        Err(IoError::UnknownFormat {
            message: "neither a `ply` magic line nor a PCD header keyword at the start".into(),
        })
    }
}

/// Reads a `.pcd`, `.ply`, `.las` or `.laz` file (by extension, case-insensitive; by content otherwise).
/// Errors name the file.
///
/// ```rust
/// let path = std::env::temp_dir().join(format!("gtd-io-doc-{}.ply", std::process::id()));
/// let table = gtd_io::PlyTable {
///     columns: vec![
///         gtd_io::Column::f64("x", vec![1.0]),
///         gtd_io::Column::f64("y", vec![2.0]),
///         gtd_io::Column::f64("z", vec![3.0]),
///     ],
///     comments: vec![],
/// };
/// gtd_io::write_ply(std::fs::File::create(&path)?, &table, gtd_io::PlyFormat::Ascii)?;
/// let cloud = gtd_io::read_cloud_file(&path)?;
/// std::fs::remove_file(&path)?;
/// assert_eq!(cloud.points, vec![glam::DVec3::new(1.0, 2.0, 3.0)]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_cloud_file(path: &Path) -> Result<PointCloud, IoError> {
    read_cloud_file_with(path, &ReadLimits::default())
}

/// [`read_cloud_file`] with explicit limits; non-regular files are refused before opening.
///
/// # Errors
/// [`IoError::NotRegularFile`], [`IoError::OverBudget`] or any reader error, naming the file.
pub fn read_cloud_file_with(path: &Path, limits: &ReadLimits) -> Result<PointCloud, IoError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(extension.as_deref(), Some("las" | "laz")) {
        return las::read_las_file_with(path, limits);
    }
    let bytes = read_regular_file(path)?;
    let bytes = strip_bom(&bytes);
    match extension.as_deref() {
        Some("pcd") => pcd::read_pcd_with(bytes, limits),
        Some("ply") => ply::read_ply_cloud_with(bytes, limits),
        _ => read_cloud_with(bytes, limits),
    }
    .with_path(path)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn read_cloud_sniffs_the_format() {
        let pcd =
            b"# .PCD v0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n";
        assert_eq!(
            read_cloud(pcd).unwrap().points,
            vec![DVec3::new(1.0, 2.0, 3.0)]
        );
        let ply = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n";
        assert_eq!(
            read_cloud(ply).unwrap().points,
            vec![DVec3::new(1.0, 2.0, 3.0)]
        );
        assert!(matches!(
            read_cloud(b"hello"),
            Err(IoError::UnknownFormat { .. })
        ));
        assert!(matches!(
            read_cloud(b""),
            Err(IoError::UnknownFormat { .. })
        ));
    }

    #[test]
    fn read_cloud_file_by_extension_and_content() {
        let dir = std::env::temp_dir().join(format!("gtd-io-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let points = vec![DVec3::new(1.0, 2.0, 3.0)];
        let mut pcd = Vec::new();
        write_pcd(&mut pcd, &points, &[], PcdFormat::Binary).unwrap();
        for name in ["a.pcd", "a.PCD", "a.cloud"] {
            std::fs::write(dir.join(name), &pcd).unwrap();
            assert_eq!(
                read_cloud_file(&dir.join(name)).unwrap().points,
                points,
                "{name}"
            );
        }
        // A PCD named .ply is read as PLY and the error names the file.
        std::fs::write(dir.join("wrong.ply"), &pcd).unwrap();
        let err = read_cloud_file(&dir.join("wrong.ply")).unwrap_err();
        assert_eq!(err.path(), Some(dir.join("wrong.ply").as_path()));
        assert!(err.to_string().contains("PLY header line 1"), "{err}");
        std::fs::write(dir.join("junk.bin"), b"\0\0").unwrap();
        let err = read_cloud_file(&dir.join("junk.bin")).unwrap_err();
        assert!(matches!(err.root(), IoError::UnknownFormat { .. }));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn with_path_keeps_the_innermost_file() {
        let err = IoError::invalid("p", "m")
            .with_path("inner")
            .with_path("outer");
        assert_eq!(err.path(), Some(Path::new("inner")));
        assert_eq!(err.to_string(), "`inner`: invalid argument `p`: m");
    }
}
