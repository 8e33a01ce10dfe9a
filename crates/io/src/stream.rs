//! Point clouds read in chunks (docs/METHOD.md "Tiles"): a map larger than memory is read
//! pass by pass, a chunk of points at a time, so a run's memory is bounded by what it keeps,
//! not by the file. PCD (`ascii`, `binary`; `binary_compressed` decoded whole), PLY and LAS /
//! LAZ ([`crate::LasStream`]) and COPC ([`crate::CopcStream`]) stream here.

use std::path::Path;

use glam::DVec3;

use crate::{CopcStream, IoError, LasStream, PcdStream, PlyStream, ReadLimits, WithPath};

/// A source of points read in chunks, any number of passes.
///
/// ```no_run
/// use gtd_io::{open_point_source, PointSource, ReadLimits};
/// let mut source = open_point_source("map.pcd".as_ref(), &ReadLimits::default())?;
/// let mut chunk = Vec::new();
/// let mut total = 0;
/// while source.read_chunk(1 << 16, &mut chunk)? > 0 {
///     total += chunk.len();
///     chunk.clear();
/// }
/// source.rewind()?; // a second pass
/// # Ok::<(), gtd_io::IoError>(())
/// ```
pub trait PointSource: Send {
    /// Points the file declares (finite or not), when its header says.
    fn declared_points(&self) -> Option<u64>;
    /// Appends up to `max` finite points of the next chunk to `out` and returns how many;
    /// 0 at the end of the data.
    ///
    /// # Errors
    /// A truncated or malformed record, an I/O error; naming the file.
    fn read_chunk(&mut self, max: usize, out: &mut Vec<DVec3>) -> Result<usize, IoError>;
    /// Starts the next pass at the first point.
    ///
    /// # Errors
    /// An I/O error, naming the file.
    fn rewind(&mut self) -> Result<(), IoError>;
    /// Non-finite points dropped so far in this pass.
    fn dropped_non_finite(&self) -> usize;
}

/// A chunked reader of `path` by its extension (`.pcd`, `.ply`, `.las`, `.laz`; other
/// extensions by the file's magic); refuses non-regular files and counts above
/// `limits.max_points`. A COPC file ([`crate::is_copc`]) is read node by node in file order
/// ([`CopcStream`]: the same points, in the same order, as the plain LAZ reader).
///
/// # Errors
/// [`IoError::NotRegularFile`], [`IoError::UnknownFormat`]-like reader errors, header errors,
/// naming the file.
pub fn open_point_source(
    path: &Path,
    limits: &ReadLimits,
) -> Result<Box<dyn PointSource>, IoError> {
    let meta = std::fs::metadata(path).with_path(path)?;
    if !meta.is_file() {
        // The whole-file reader words the refusal; reuse it.
        crate::read_regular_file(path)?;
    }
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    enum Kind {
        Pcd,
        Ply,
        Las,
    }
    let kind = match extension.as_deref() {
        Some("ply") => Kind::Ply,
        Some("pcd") => Kind::Pcd,
        Some("las" | "laz") => Kind::Las,
        _ => {
            use std::io::Read;
            let mut magic = [0u8; 4];
            let mut f = std::fs::File::open(path).with_path(path)?;
            let n = f.read(&mut magic).with_path(path)?;
            match &magic[..n] {
                [b'p', b'l', b'y', ..] => Kind::Ply,
                m if crate::las::looks_like_las(m) => Kind::Las,
                _ => Kind::Pcd,
            }
        }
    };
    Ok(match kind {
        Kind::Ply => Box::new(PlyStream::open(path, limits)?),
        Kind::Pcd => Box::new(PcdStream::open(path, limits)?),
        Kind::Las if crate::is_copc(path)? => Box::new(CopcStream::open(path, limits)?),
        Kind::Las => Box::new(LasStream::open(path, limits)?),
    })
}
