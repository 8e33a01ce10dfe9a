//! LAS 1.0–1.4 and LAZ (LASzip-compressed LAS) input through the `las` crate: coordinates as
//! f64 through each file's scale and offset (`x = X·scale_x + offset_x`).
//!
//! Hostile files: before the `las` crate sees the bytes, the fixed public header is parsed
//! (bounded) and the point count it declares is checked against [`ReadLimits`]; an uncompressed
//! file must hold `count × record length` bytes after the point data offset, and an extended
//! VLR must fit in the file (the `las` crate would allocate its declared 64-bit length). Points
//! are then decoded in batches of at most [`LAS_BATCH_POINTS`] (and at most
//! [`LAS_BATCH_BYTES`] of records), so a LAZ header that claims more points than the file holds
//! fails at the end of the data instead of allocating its claim.
//!
//! [`LasStream`] reads the same points in chunks, any number of passes, for maps larger than
//! memory (`gtd detect BIG.laz --tile …`): the header checks above on the first 375 bytes and
//! the file's size, the LASzip VLR found among the VLRs, then raw records (LAS) or the `laz`
//! decompressor (LAZ) read from the file at the point data, x y z decoded with the `las`
//! crate's arithmetic. Memory: one batch of records (at most [`LAS_BATCH_BYTES`]).

use std::io::Cursor;
use std::path::Path;

use glam::DVec3;

use crate::{IoError, PointCloud, ReadLimits, WithPath};

/// Most points decoded per batch.
pub const LAS_BATCH_POINTS: u64 = 1 << 16;
/// Most record bytes decoded per batch (records may be up to 64 KiB long).
pub const LAS_BATCH_BYTES: u64 = 1 << 22;

/// Size of an extended VLR header (reserved, user id, record id, length, description).
const EVLR_HEADER_BYTES: u64 = 60;
/// Offset of the 64-bit record length inside an extended VLR header.
const EVLR_LENGTH_OFFSET: u64 = 20;

pub(crate) fn las_err(e: impl std::fmt::Display) -> IoError {
    IoError::Las {
        message: e.to_string(),
    }
}

std::thread_local! {
    // Whether this thread is inside `guarded` (see [`decoder_panic_is_handled`]).
    static IN_GUARDED_DECODER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs a call into the `las` / `laz` decoders, turning a panic of theirs on malformed data
/// into an error (the fuzzer found one: `laz` 0.13 indexes a variable-size chunk table past its
/// end when the data holds more chunks than the table lists).
pub(crate) fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, IoError>) -> Result<T, IoError> {
    let outer = IN_GUARDED_DECODER.with(|flag| flag.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    IN_GUARDED_DECODER.with(|flag| flag.set(outer));
    result.unwrap_or_else(|_| {
        Err(las_err(format!(
            "{what}: malformed LAZ data (the decoder gave up on it)"
        )))
    })
}

/// Whether a panic on the current thread now would be caught by gtd-io and returned as an
/// [`IoError`] naming the file: true while `las` / `laz` decode a file's points. A program's
/// panic hook can stay quiet then, so that a malformed file gives one clear error and no
/// panic message (the `gtd` binary does).
///
/// ```rust
/// let default = std::panic::take_hook();
/// std::panic::set_hook(Box::new(move |info| {
///     if !gtd_io::decoder_panic_is_handled() {
///         default(info);
///     }
/// }));
/// assert!(!gtd_io::decoder_panic_is_handled());
/// # let _ = std::panic::take_hook();
/// ```
pub fn decoder_panic_is_handled() -> bool {
    IN_GUARDED_DECODER.with(std::cell::Cell::get)
}

/// Whether `bytes` start with the LAS file signature `LASF` (LAS and LAZ alike).
pub(crate) fn looks_like_las(bytes: &[u8]) -> bool {
    bytes.starts_with(b"LASF")
}

/// Checks what the fixed public header declares against the limits and the bytes present.
fn check_header(bytes: &[u8], limits: &ReadLimits) -> Result<(), IoError> {
    let fetch = |at: u64| {
        let a = usize::try_from(at).ok()?;
        bytes
            .get(a..a.checked_add(8)?)
            .and_then(|b| <[u8; 8]>::try_from(b).ok())
    };
    let len = bytes.len() as u64;
    let (raw, _) = check_header_in(bytes, len, &fetch, limits)?;
    if raw.point_data_record_format & 0x80 != 0 {
        let data_start = u64::from(raw.offset_to_point_data);
        let mut cursor = Cursor::new(bytes);
        let (vlr, compressor) = find_laszip_vlr_and_compressor(&mut cursor, &raw, data_start)?;
        let end = check_chunk_table(compressor, data_start, len, &fetch)?;
        check_layered_chunks(compressor, &vlr, data_start.saturating_add(8), end, &fetch)?;
    }
    Ok(())
}

/// [`check_header`] on the header bytes `prefix` of a file of `len` bytes; `fetch(at)` reads
/// the 8 bytes at offset `at` of the file (for an extended VLR's length). Returns the parsed
/// header and the point count it declares.
pub(crate) fn check_header_in(
    prefix: &[u8],
    len: u64,
    fetch: &dyn Fn(u64) -> Option<[u8; 8]>,
    limits: &ReadLimits,
) -> Result<(las::raw::Header, u64), IoError> {
    let raw =
        las::raw::Header::read_from(prefix).map_err(|e| las_err(format!("public header: {e}")))?;
    let legacy = u64::from(raw.number_of_point_records);
    let declared = raw
        .large_file
        .map_or(legacy, |l| l.number_of_point_records.max(legacy));
    limits.check_points("LAS point records", declared)?;
    let compressed = raw.point_data_record_format & 0x80 != 0;
    if !compressed {
        let record = u64::from(raw.point_data_record_length);
        let offset = u64::from(raw.offset_to_point_data);
        let needed = declared
            .checked_mul(record)
            .and_then(|n| n.checked_add(offset));
        if !needed.is_some_and(|n| n <= len) {
            return Err(las_err(format!(
                "the header declares {declared} points of {record} bytes at offset {offset}, \
                 but the file has {len} bytes"
            )));
        }
    }
    if let Some(evlr) = raw
        .evlr
        .filter(|e| e.start_of_first_evlr > 0 && e.number_of_evlrs > 0)
    {
        let start = evlr.start_of_first_evlr;
        let record_len = start
            .checked_add(EVLR_LENGTH_OFFSET)
            .and_then(fetch)
            .map(u64::from_le_bytes);
        let end = record_len.and_then(|r| start.checked_add(EVLR_HEADER_BYTES)?.checked_add(r));
        if !end.is_some_and(|e| e <= len) {
            return Err(las_err(format!(
                "the extended VLR at byte {start} does not fit in the file's {len} bytes"
            )));
        }
    }
    Ok((raw, declared))
}

fn read_from(mut reader: las::Reader, limits: &ReadLimits) -> Result<PointCloud, IoError> {
    let header = reader.header().clone();
    let declared = header.number_of_points();
    limits.check_points("LAS point records", declared)?;
    let record_len = u64::from(header.point_format().len()).max(1);
    let batch_points = (LAS_BATCH_BYTES / record_len).clamp(1, LAS_BATCH_POINTS);
    let mut points = Vec::new();
    let mut intensity = Vec::new();
    let mut classification = Vec::new();
    let mut dropped = 0usize;
    let mut batch = las::PointDataBuilder::new().for_header(&header).build();
    let mut read = 0u64;
    while read < declared {
        let want = (declared - read).min(batch_points);
        let at = format!("point {read} of the {declared} the header declares");
        let n = guarded(&at, || {
            reader
                .fill_points(want, &mut batch)
                .map_err(|e| las_err(format!("{at}: {e}")))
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
        // Integers through an f64 scale and offset.
        f32_coordinates: false,
    })
}

/// Reads a LAS or LAZ file held in memory.
///
/// ```rust
/// let err = gtd_io::read_las(b"LASF but not a header".to_vec()).unwrap_err();
/// assert!(err.to_string().starts_with("LAS"), "{err}");
/// ```
pub fn read_las(bytes: Vec<u8>) -> Result<PointCloud, IoError> {
    read_las_with(bytes, &ReadLimits::default())
}

/// [`read_las`] with explicit limits: the point count the header declares is checked against
/// `limits.max_points` before anything is decoded.
///
/// # Errors
/// [`IoError::OverBudget`] when the header declares too many points, [`IoError::Las`] for a
/// malformed or truncated file.
pub fn read_las_with(bytes: Vec<u8>, limits: &ReadLimits) -> Result<PointCloud, IoError> {
    check_header(&bytes, limits)?;
    read_from(
        guarded("LAS header", || {
            las::Reader::new(Cursor::new(bytes)).map_err(las_err)
        })?,
        limits,
    )
}

/// Reads a `.las` or `.laz` file (refusing non-regular files); errors name the file.
pub fn read_las_file(path: &Path) -> Result<PointCloud, IoError> {
    read_las_file_with(path, &ReadLimits::default())
}

/// [`read_las_file`] with explicit limits.
///
/// # Errors
/// [`IoError::NotRegularFile`], [`IoError::OverBudget`] or [`IoError::Las`], naming the file.
pub fn read_las_file_with(path: &Path, limits: &ReadLimits) -> Result<PointCloud, IoError> {
    let bytes = crate::read_regular_file(path)?;
    read_las_with(bytes, limits).with_path(path)
}

/// Opens `path` and reads its first `prefix_len` bytes (the headers a reader parses first):
/// the file, its length and those bytes.
pub(crate) fn open_with_prefix(
    path: &Path,
    prefix_len: u64,
) -> Result<(std::fs::File, u64, Vec<u8>), IoError> {
    use std::io::Read;
    let mut file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    let mut prefix = Vec::new();
    (&mut file).take(prefix_len).read_to_end(&mut prefix)?;
    Ok((file, len, prefix))
}

/// The 8 bytes at offset `at` of the file `path` (`None` past its end): the `fetch` of
/// [`check_header_in`] and the LAZ checks for a file on disk.
pub(crate) fn fetch_8(path: &Path, at: u64) -> Option<[u8; 8]> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).ok()?;
    f.seek(SeekFrom::Start(at)).ok()?;
    let mut b = [0u8; 8];
    f.read_exact(&mut b).ok()?;
    Some(b)
}

/// Size of the largest LAS public header (1.4) read before parsing it.
pub(crate) const LAS_HEADER_MAX: u64 = 375;
/// Size of a (legacy) VLR header.
pub(crate) const VLR_HEADER_BYTES: u64 = 54;

enum LasDecoder {
    Plain(std::io::BufReader<std::fs::File>),
    Laz(Box<laz::LasZipDecompressor<'static, std::io::BufReader<std::fs::File>>>),
}

/// A LAS or LAZ file read in chunks, any number of passes ([`crate::PointSource`]): the points
/// of [`read_las_file`], in file order, bit for bit (`X·scale + offset` per axis), without
/// holding the file. The header is checked as by [`read_las_file_with`] before any point is
/// decoded; a rewind reopens the file at its point data (LAZ: a new decompressor).
pub struct LasStream {
    path: std::path::PathBuf,
    declared: u64,
    record_len: usize,
    data_start: u64,
    scale: [f64; 3],
    offset: [f64; 3],
    laz: Option<laz::LazVlr>,
    decoder: Option<LasDecoder>,
    read: u64,
    dropped: usize,
    buf: Vec<u8>,
}

impl std::fmt::Debug for LasStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LasStream")
            .field("path", &self.path)
            .field("declared", &self.declared)
            .field("compressed", &self.laz.is_some())
            .field("read", &self.read)
            .finish_non_exhaustive()
    }
}

impl LasStream {
    /// Opens `path`, checks its header against `limits` and the file's size.
    ///
    /// # Errors
    /// [`IoError::OverBudget`], [`IoError::Las`] for a malformed header or LASzip VLR, I/O
    /// errors; naming the file.
    pub fn open(path: &Path, limits: &ReadLimits) -> Result<Self, IoError> {
        Self::open_inner(path, limits).with_path(path)
    }

    fn open_inner(path: &Path, limits: &ReadLimits) -> Result<Self, IoError> {
        let (mut file, len, prefix) = open_with_prefix(path, LAS_HEADER_MAX)?;
        let fetch = |at: u64| fetch_8(path, at);
        let (raw, declared) = check_header_in(&prefix, len, &fetch, limits)?;
        let data_start = u64::from(raw.offset_to_point_data);
        if data_start > len {
            return Err(las_err(format!(
                "point data offset {data_start} beyond the file's {len} bytes"
            )));
        }
        let compressed = raw.point_data_record_format & 0x80 != 0;
        let mut record_len = usize::from(raw.point_data_record_length);
        let laz = if compressed {
            let (vlr, compressor) = find_laszip_vlr_and_compressor(&mut file, &raw, data_start)?;
            let end = check_chunk_table(compressor, data_start, len, &fetch)?;
            check_layered_chunks(compressor, &vlr, data_start.saturating_add(8), end, &fetch)?;
            record_len = usize::try_from(vlr.items_size()).unwrap_or(usize::MAX);
            Some(vlr)
        } else {
            None
        };
        if record_len < 12 || record_len > usize::from(u16::MAX) {
            return Err(las_err(format!(
                "point record of {record_len} bytes (x, y, z need 12, at most 65535)"
            )));
        }
        let mut s = Self {
            path: path.to_path_buf(),
            declared,
            record_len,
            data_start,
            scale: [raw.x_scale_factor, raw.y_scale_factor, raw.z_scale_factor],
            offset: [raw.x_offset, raw.y_offset, raw.z_offset],
            laz,
            decoder: None,
            read: 0,
            dropped: 0,
            buf: Vec::new(),
        };
        s.start()?;
        Ok(s)
    }

    fn start(&mut self) -> Result<(), IoError> {
        use std::io::{Seek, SeekFrom};
        let mut file = std::fs::File::open(&self.path)?;
        file.seek(SeekFrom::Start(self.data_start))?;
        let reader = std::io::BufReader::with_capacity(1 << 16, file);
        self.decoder = Some(match &self.laz {
            None => LasDecoder::Plain(reader),
            Some(vlr) => LasDecoder::Laz(Box::new(guarded("LAZ chunk table", || {
                laz::LasZipDecompressor::new(reader, vlr.clone()).map_err(las_err)
            })?)),
        });
        self.read = 0;
        self.dropped = 0;
        Ok(())
    }

    fn fill(&mut self, max: usize, out: &mut Vec<DVec3>) -> Result<usize, IoError> {
        use std::io::Read;
        let per_batch =
            (LAS_BATCH_BYTES as usize / self.record_len).clamp(1, LAS_BATCH_POINTS as usize);
        let mut added = 0usize;
        while added == 0 && self.read < self.declared {
            let want = (self.declared - self.read)
                .min(max.max(1) as u64)
                .min(per_batch as u64) as usize;
            self.buf.resize(want * self.record_len, 0);
            let declared = self.declared;
            let read = self.read;
            let ended = |e: std::io::Error| {
                las_err(format!(
                    "point {read} of the {declared} the header declares: {e}"
                ))
            };
            match self.decoder.as_mut() {
                Some(LasDecoder::Plain(r)) => r.read_exact(&mut self.buf).map_err(ended)?,
                Some(LasDecoder::Laz(d)) => {
                    let at = format!("point {read} of the {declared} the header declares");
                    let buf = &mut self.buf;
                    guarded(&at, || d.decompress_many(buf).map_err(ended))?
                }
                None => return Err(las_err("the stream is closed")),
            }
            self.read += want as u64;
            for rec in self.buf.chunks_exact(self.record_len) {
                let c = |a: usize| {
                    let mut b = [0u8; 4];
                    b.copy_from_slice(&rec[4 * a..4 * a + 4]);
                    // The `las` crate's transform: scale · n + offset.
                    self.scale[a] * f64::from(i32::from_le_bytes(b)) + self.offset[a]
                };
                let v = DVec3::new(c(0), c(1), c(2));
                if v.is_finite() {
                    out.push(v);
                    added += 1;
                } else {
                    self.dropped += 1;
                }
            }
        }
        Ok(added)
    }
}

/// Smallest LAS point record (format 0); the first point of every LAZ chunk is stored whole.
const MIN_POINT_RECORD_BYTES: u64 = 20;

/// Checks the chunk table of a chunked LAZ file before `laz` reads it. `laz` reserves memory
/// for the chunk count the table declares (up to 2³² entries of 16 bytes) before reading any
/// entry, so a hostile count would abort the process. The table's place is found as `laz`
/// finds it (the offset at the start of the point data, else in the file's last 8 bytes); every
/// chunk holds at least its first point uncompressed, so the bytes between the point data and
/// the table bound the count. `fetch(at)` reads the 8 bytes at offset `at` of the file.
pub(crate) fn check_chunk_table(
    compressor: u16,
    data_start: u64,
    len: u64,
    fetch: &dyn Fn(u64) -> Option<[u8; 8]>,
) -> Result<u64, IoError> {
    // 1 (point-wise) has no table; only 2 and 3 (chunked) read one.
    if !matches!(compressor, 2 | 3) {
        return Ok(len);
    }
    let offset_after = |at: u64| fetch(at).map(i64::from_le_bytes);
    let start = i64::try_from(data_start).unwrap_or(i64::MAX);
    let table = match offset_after(data_start) {
        Some(at) if at > start => at,
        _ => match len.checked_sub(8).and_then(offset_after) {
            Some(at) if at > start => at,
            // No table: `laz` reads none (and refuses variable-size chunks without one).
            _ => return Ok(len),
        },
    };
    let table = table.unsigned_abs();
    // Version (u32) and chunk count (u32); a table cut short fails in `laz` before allocating.
    let Some(head) = fetch(table) else {
        return Ok(len);
    };
    let chunks = u64::from(u32::from_le_bytes([head[4], head[5], head[6], head[7]]));
    let data = table.saturating_sub(data_start.saturating_add(8));
    let most = data / MIN_POINT_RECORD_BYTES + 1;
    if chunks > most {
        return Err(las_err(format!(
            "LAZ chunk table at byte {table}: {chunks} chunks, but the {data} bytes of point \
             data before it hold at most {most}"
        )));
    }
    Ok(table.min(len))
}

/// Layers a LAZ item has in a layered (LAS 1.4, compressor 3) chunk; `None` for an item type
/// of the point-wise compressors.
fn layers_of(item: &laz::LazItem) -> Option<u64> {
    use laz::LazItemType;
    match item.item_type() {
        LazItemType::Point14 => Some(9),
        LazItemType::RGB14 | LazItemType::WavePacket14 => Some(1),
        LazItemType::RGBNIR14 => Some(2),
        LazItemType::Byte14(n) => Some(u64::from(n)),
        _ => None,
    }
}

/// Checks the layer sizes of every layered chunk from `first` up to `end` (the chunk table or
/// the end of the file) before `laz` reads them: `laz` sizes a buffer to each declared layer
/// (up to 4 GiB) before reading it. A chunk is its first point whole, a point count (u32), one
/// size (u32) per layer, then the layers; the layers must fit before `end`, and the next chunk
/// follows them. `fetch(at)` reads the 8 bytes at offset `at` (the chunk walk stops where it
/// cannot read: `laz` then fails on the short read before allocating).
pub(crate) fn check_layered_chunks(
    compressor: u16,
    vlr: &laz::LazVlr,
    first: u64,
    end: u64,
    fetch: &dyn Fn(u64) -> Option<[u8; 8]>,
) -> Result<(), IoError> {
    match oversized_layered_chunk(compressor, vlr, first, end, fetch) {
        Some(LayeredChunkOverflow { at, declared, room }) => Err(las_err(format!(
            "LAZ chunk at byte {at}: its layers declare {declared} bytes, {room} remain before \
             byte {end}"
        ))),
        None => Ok(()),
    }
}

/// A layered chunk whose layers do not fit: where it starts, what its layers declare and the
/// bytes there are for them.
pub(crate) struct LayeredChunkOverflow {
    pub(crate) at: u64,
    pub(crate) declared: u64,
    pub(crate) room: u64,
}

/// The first chunk [`check_layered_chunks`] refuses, if any.
pub(crate) fn oversized_layered_chunk(
    compressor: u16,
    vlr: &laz::LazVlr,
    first: u64,
    end: u64,
    fetch: &dyn Fn(u64) -> Option<[u8; 8]>,
) -> Option<LayeredChunkOverflow> {
    if compressor != 3 {
        return None;
    }
    let layers = vlr.items().iter().map(layers_of).sum::<Option<u64>>()?;
    // A u32 at `at`, also the last 4 bytes of the file.
    let u32_at = |at: u64| {
        fetch(at)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .or_else(|| {
                fetch(at.checked_sub(4)?).map(|b| u32::from_le_bytes([b[4], b[5], b[6], b[7]]))
            })
    };
    let record = vlr.items_size();
    let mut at = first;
    while at < end {
        let sizes = at.saturating_add(record).saturating_add(4);
        let mut declared = 0u64;
        for layer in 0..layers {
            declared = declared.saturating_add(u64::from(u32_at(sizes.saturating_add(4 * layer))?));
        }
        let body = sizes.saturating_add(4 * layers);
        let room = end.saturating_sub(body);
        if declared > room {
            return Some(LayeredChunkOverflow { at, declared, room });
        }
        at = body + declared;
    }
    None
}

/// The LASzip VLR of a LAZ file (user id `laszip encoded`, record 22204), read from the VLRs
/// between the header and the point data.
pub(crate) fn find_laszip_vlr(
    file: &mut (impl std::io::Read + std::io::Seek),
    raw: &las::raw::Header,
    data_start: u64,
) -> Result<laz::LazVlr, IoError> {
    find_laszip_vlr_and_compressor(file, raw, data_start).map(|(vlr, _)| vlr)
}

/// [`find_laszip_vlr`], with the VLR's compressor code (its first field: 1 point-wise, 2
/// point-wise chunked, 3 layered chunked), which `laz` does not expose.
pub(crate) fn find_laszip_vlr_and_compressor(
    file: &mut (impl std::io::Read + std::io::Seek),
    raw: &las::raw::Header,
    data_start: u64,
) -> Result<(laz::LazVlr, u16), IoError> {
    use std::io::SeekFrom;
    let mut at = u64::from(raw.header_size);
    for _ in 0..raw.number_of_variable_length_records {
        if at + VLR_HEADER_BYTES > data_start {
            break;
        }
        file.seek(SeekFrom::Start(at))?;
        let mut head = [0u8; VLR_HEADER_BYTES as usize];
        file.read_exact(&mut head)?;
        let user_id = &head[2..18];
        let record_id = u16::from_le_bytes([head[18], head[19]]);
        let length = u64::from(u16::from_le_bytes([head[20], head[21]]));
        let data_at = at + VLR_HEADER_BYTES;
        if data_at + length > data_start {
            return Err(las_err(format!(
                "the VLR at byte {at} ({length} bytes) runs into the point data at {data_start}"
            )));
        }
        let id_len = user_id
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(user_id.len());
        if &user_id[..id_len] == laz::LazVlr::USER_ID.as_bytes()
            && record_id == laz::LazVlr::RECORD_ID
        {
            let mut data = vec![0u8; length as usize];
            file.read_exact(&mut data)?;
            let compressor = u16::from_le_bytes([
                data.first().copied().unwrap_or(0),
                data.get(1).copied().unwrap_or(0),
            ]);
            return laz::LazVlr::read_from(&data[..])
                .map(|vlr| (vlr, compressor))
                .map_err(|e| las_err(format!("LASzip VLR: {e}")));
        }
        at = data_at + length;
    }
    Err(las_err("a compressed point format without a LASzip VLR"))
}

impl crate::PointSource for LasStream {
    fn declared_points(&self) -> Option<u64> {
        Some(self.declared)
    }

    fn read_chunk(&mut self, max: usize, out: &mut Vec<DVec3>) -> Result<usize, IoError> {
        let path = self.path.clone();
        self.fill(max, out).with_path(&path)
    }

    fn rewind(&mut self) -> Result<(), IoError> {
        let path = self.path.clone();
        self.start().with_path(&path)
    }

    fn dropped_non_finite(&self) -> usize {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn guarded_turns_a_decoder_panic_into_an_error_and_flags_only_inside() {
        assert!(!decoder_panic_is_handled());
        let inside = guarded("points", || Ok(decoder_panic_is_handled()));
        assert!(matches!(inside, Ok(true)));
        assert!(!decoder_panic_is_handled());
        let failed: Result<(), IoError> = guarded("points 0..10", || {
            // Nested calls restore the outer state.
            let nested = guarded("inner", || Ok(()));
            assert!(nested.is_ok() && decoder_panic_is_handled());
            panic!("index out of bounds")
        });
        let message = failed.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.contains("points 0..10") && message.contains("malformed LAZ"),
            "{message}"
        );
        assert!(!decoder_panic_is_handled());
    }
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

    #[test]
    fn point_budget_and_declared_sizes_are_checked_before_decoding() {
        for laz in [false, true] {
            let bytes = write(&[[1, 2, 3], [4, 5, 6], [7, 8, 9]], 0.001, 0.0, laz);
            let three = ReadLimits { max_points: 3 };
            assert_eq!(read_las_with(bytes.clone(), &three).unwrap().len(), 3);
            let two = ReadLimits { max_points: 2 };
            let e = read_las_with(bytes, &two).unwrap_err();
            assert!(
                matches!(
                    e,
                    IoError::OverBudget {
                        declared: 3,
                        limit: 2,
                        ..
                    }
                ),
                "{e}"
            );
        }
        // An uncompressed header claiming a million points in a small file.
        let mut bytes = write(&[[1, 2, 3]], 0.001, 0.0, false);
        // Legacy point count at byte 107 and the 1.4 count at byte 247.
        bytes[107..111].copy_from_slice(&1_000_000u32.to_le_bytes());
        bytes[247..255].copy_from_slice(&1_000_000u64.to_le_bytes());
        let e = read_las(bytes).unwrap_err().to_string();
        assert!(e.contains("declares 1000000 points"), "{e}");
    }

    #[test]
    fn an_extended_vlr_longer_than_the_file_is_refused() {
        let mut bytes = write(&[[1, 2, 3]], 0.001, 0.0, false);
        let len = bytes.len() as u64;
        // LAS 1.4: start of first EVLR at byte 235, number of EVLRs at 243.
        bytes[235..243].copy_from_slice(&len.to_le_bytes());
        bytes[243..247].copy_from_slice(&1u32.to_le_bytes());
        let mut evlr = vec![0u8; 60];
        evlr[20..28].copy_from_slice(&u64::MAX.to_le_bytes());
        bytes.extend_from_slice(&evlr);
        let e = read_las(bytes).unwrap_err().to_string();
        assert!(e.contains("extended VLR"), "{e}");
    }

    /// The byte offset of the chunk table of a LAZ file from [`write`].
    fn chunk_table_at(bytes: &[u8]) -> usize {
        let data_start = u32::from_le_bytes(bytes[96..100].try_into().unwrap()) as usize;
        let at = i64::from_le_bytes(bytes[data_start..data_start + 8].try_into().unwrap());
        assert!(
            at as usize > data_start && (at as usize) + 8 <= bytes.len(),
            "{at}"
        );
        at as usize
    }

    #[test]
    fn a_hostile_chunk_count_is_refused_before_laz_allocates_for_it() {
        let raw: Vec<[i32; 3]> = (0..3000).map(|i| [i, -i, 2 * i]).collect();
        let mut bytes = write(&raw, 0.001, 0.0, true);
        let table = chunk_table_at(&bytes);
        // The genuine table passes.
        assert_eq!(read_las(bytes.clone()).unwrap().len(), 3000);
        // 2³² − 1 chunks would make `laz` reserve 64 GiB (and abort the test binary).
        bytes[table + 4..table + 8].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read_las(bytes.clone()).unwrap_err().to_string();
        assert!(e.contains(&format!("chunk table at byte {table}")), "{e}");
        assert!(e.contains("4294967295 chunks"), "{e}");
        // The streamed reader checks it too, naming the file.
        let path = std::env::temp_dir().join(format!("gtd-las-chunks-{}.laz", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        let e = LasStream::open(&path, &ReadLimits::default())
            .map(|_| ())
            .unwrap_err();
        std::fs::remove_file(&path).ok();
        assert_eq!(e.path(), Some(path.as_path()), "{e}");
        assert!(e.to_string().contains("4294967295 chunks"), "{e}");
    }

    #[test]
    fn the_chunk_table_is_found_at_the_end_when_its_offset_was_not_written() {
        let raw: Vec<[i32; 3]> = (0..100).map(|i| [i, i, i]).collect();
        let mut bytes = write(&raw, 0.001, 0.0, true);
        let table = chunk_table_at(&bytes);
        let data_start = u32::from_le_bytes(bytes[96..100].try_into().unwrap()) as usize;
        // A streaming writer leaves −1 and appends the offset at the end, as LASzip does.
        bytes[data_start..data_start + 8].copy_from_slice(&(-1i64).to_le_bytes());
        bytes.extend_from_slice(&(table as i64).to_le_bytes());
        bytes[table + 4..table + 8].copy_from_slice(&1_000_000u32.to_le_bytes());
        let e = read_las(bytes).unwrap_err().to_string();
        assert!(e.contains("1000000 chunks"), "{e}");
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

    fn streamed(path: &Path, chunk: usize) -> Vec<DVec3> {
        use crate::PointSource;
        let mut s = LasStream::open(path, &ReadLimits::default()).unwrap();
        let mut all = Vec::new();
        for pass in 0..2 {
            let mut points = Vec::new();
            while s.read_chunk(chunk, &mut points).unwrap() > 0 {}
            assert_eq!(s.dropped_non_finite(), 0);
            if pass == 0 {
                all = points;
                s.rewind().unwrap();
            } else {
                assert_eq!(points, all, "second pass");
            }
        }
        all
    }

    #[test]
    fn a_truncated_stream_fails_at_the_end_of_the_data() {
        use crate::PointSource;
        for laz in [false, true] {
            let raw: Vec<[i32; 3]> = (0..5000).map(|i| [i, 2 * i, -i]).collect();
            let bytes = write(&raw, 0.001, 5.0, laz);
            let path =
                std::env::temp_dir().join(format!("gtd-las-cut-{}-{laz}.las", std::process::id()));
            std::fs::write(&path, &bytes[..bytes.len() * 3 / 4]).unwrap();
            let opened = LasStream::open(&path, &ReadLimits::default());
            let result = opened.and_then(|mut s| {
                let mut out = Vec::new();
                while s.read_chunk(1000, &mut out)? > 0 {}
                Ok(out.len())
            });
            std::fs::remove_file(&path).ok();
            let e = result.unwrap_err();
            assert_eq!(e.path(), Some(path.as_path()), "{e}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Streamed chunks of any size, in both passes, are the whole-file read.
        #[test]
        fn streamed_chunks_equal_the_whole_file(
            raw in proptest::collection::vec(proptest::array::uniform3(-100_000i32..100_000), 1..3000),
            laz: bool, offset in -1000.0f64..1000.0, chunk in 1usize..700,
        ) {
            let bytes = write(&raw, 0.001, offset, laz);
            let path = std::env::temp_dir().join(format!(
                "gtd-las-stream-{}-{}.las", std::process::id(), raw.len() * 7 + chunk
            ));
            std::fs::write(&path, &bytes).unwrap();
            let whole = read_las(bytes).unwrap().points;
            let got = streamed(&path, chunk);
            std::fs::remove_file(&path).ok();
            prop_assert_eq!(got, whole);
        }
    }
}
