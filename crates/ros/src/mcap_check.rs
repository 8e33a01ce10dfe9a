//! Every length inside an MCAP file checked before the `mcap` crate parses it.
//!
//! `mcap` 0.26 trusts the length prefixes inside a record: a string or byte array declaring
//! 2.7 GB inside a 26-byte record makes it reserve 2.7 GB before it finds the record too short
//! (the fuzzer's 54-byte reproducer in `tests/fixtures/fuzz/`). This walk reads the
//! record framing of the MCAP format (<https://mcap.dev/spec>) without allocating from any
//! length it reads, and checks that
//! - every record fits in the file (or its chunk), and every string, byte array, map and array
//!   inside a record fits in the record;
//! - a chunk declares an uncompressed size within [`chunk_size_limit`] of its compressed size,
//!   decompresses (none, zstd, lz4) to exactly that size, and holds only well-formed schema, channel and message
//!   records;
//! - the footer's summary offsets point at record boundaries the walk saw, so the summary
//!   reader only meets checked records.
//!
//! The readers hand `mcap` only the prefix of whole checked records ([`Checked::valid_len`]), and
//! report the first problem with its byte offset once that prefix is read.

use std::fmt;

/// The 8 magic bytes at both ends of an MCAP file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Opcode (1 byte) and record length (8 bytes).
const RECORD_FRAMING: usize = 9;
/// A footer record: framing and its fixed 20-byte body.
const FOOTER_RECORD: usize = RECORD_FRAMING + 20;

const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_MESSAGE_INDEX: u8 = 0x07;
const OP_CHUNK_INDEX: u8 = 0x08;
const OP_ATTACHMENT: u8 = 0x09;
const OP_ATTACHMENT_INDEX: u8 = 0x0A;
const OP_STATISTICS: u8 = 0x0B;
const OP_METADATA: u8 = 0x0C;
const OP_METADATA_INDEX: u8 = 0x0D;
const OP_SUMMARY_OFFSET: u8 = 0x0E;
const OP_DATA_END: u8 = 0x0F;

/// The largest uncompressed size a chunk of `compressed` bytes may declare: 256 times its
/// compressed size, at least 16 MiB. Real chunks of point clouds compress 1.5–10×; the bound
/// keeps the memory a chunk can ask for proportional to the bytes that pay for it.
pub fn chunk_size_limit(compressed: u64) -> u64 {
    compressed.saturating_mul(256).max(16 << 20)
}

/// The first malformed spot of an MCAP file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Byte offset of the record (in the file; for a record inside a chunk, of the chunk).
    pub offset: u64,
    /// What is wrong, naming the record and field.
    pub what: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "malformed MCAP at byte {}: {}", self.offset, self.what)
    }
}

/// The outcome of [`check`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Checked {
    /// Length of the longest prefix made of the magic and whole checked records.
    pub valid_len: usize,
    /// The file ends with a footer and magic, and the footer's summary offsets are record
    /// boundaries: `mcap::Summary::read` meets checked records only.
    pub summary_readable: bool,
    /// The first problem, if any (then `valid_len` ends before it).
    pub problem: Option<Problem>,
}

/// A bounds-checked reader over a record body.
struct Fields<'a> {
    body: &'a [u8],
    record: &'static str,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: u64, field: &str) -> Result<&'a [u8], String> {
        let available = self.body.len();
        match usize::try_from(n) {
            Ok(n) if n <= available => {
                let (head, tail) = self.body.split_at(n);
                self.body = tail;
                Ok(head)
            }
            _ => Err(format!(
                "{} record: field `{field}` needs {n} bytes, {available} remain in the record",
                self.record
            )),
        }
    }

    fn u32(&mut self, field: &str) -> Result<u32, String> {
        let b = self.take(4, field)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self, field: &str) -> Result<u64, String> {
        let b = self.take(8, field)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    /// A string or byte array with a `u32` length prefix (also maps and arrays, whose prefix is
    /// their byte length).
    fn prefixed32(&mut self, field: &str) -> Result<&'a [u8], String> {
        let n = self.u32(field)?;
        self.take(u64::from(n), field)
    }

    fn prefixed64(&mut self, field: &str) -> Result<&'a [u8], String> {
        let n = self.u64(field)?;
        self.take(n, field)
    }

    /// A `Map<String, String>`: every key and value fits in the map.
    fn string_map(&mut self, field: &str) -> Result<(), String> {
        let mut map = Fields {
            body: self.prefixed32(field)?,
            record: self.record,
        };
        while !map.body.is_empty() {
            map.prefixed32(field)?;
            map.prefixed32(field)?;
        }
        Ok(())
    }

    /// A map or array of fixed-size entries: whole entries only.
    fn fixed_entries(&mut self, field: &str, entry: usize) -> Result<(), String> {
        let bytes = self.prefixed32(field)?;
        if bytes.len() % entry != 0 {
            return Err(format!(
                "{} record: field `{field}` is {} bytes, not whole {entry}-byte entries",
                self.record,
                bytes.len()
            ));
        }
        Ok(())
    }
}

fn record_name(op: u8) -> &'static str {
    match op {
        OP_HEADER => "Header",
        OP_FOOTER => "Footer",
        OP_SCHEMA => "Schema",
        OP_CHANNEL => "Channel",
        OP_MESSAGE => "Message",
        OP_CHUNK => "Chunk",
        OP_MESSAGE_INDEX => "MessageIndex",
        OP_CHUNK_INDEX => "ChunkIndex",
        OP_ATTACHMENT => "Attachment",
        OP_ATTACHMENT_INDEX => "AttachmentIndex",
        OP_STATISTICS => "Statistics",
        OP_METADATA => "Metadata",
        OP_METADATA_INDEX => "MetadataIndex",
        OP_SUMMARY_OFFSET => "SummaryOffset",
        OP_DATA_END => "DataEnd",
        _ => "unknown",
    }
}

/// Checks one record body; `in_chunk` allows only what a chunk may hold.
fn check_record(op: u8, body: &[u8], in_chunk: bool) -> Result<(), String> {
    let record = record_name(op);
    // Reserved and user opcodes are skipped whole anywhere; the known ones other than schema,
    // channel and message do not belong in a chunk.
    if in_chunk
        && (OP_HEADER..=OP_DATA_END).contains(&op)
        && !matches!(op, OP_SCHEMA | OP_CHANNEL | OP_MESSAGE)
    {
        return Err(format!(
            "a {record} record (opcode {op:#04x}) inside a chunk"
        ));
    }
    let mut f = Fields { body, record };
    match op {
        OP_HEADER => {
            f.prefixed32("profile")?;
            f.prefixed32("library")?;
        }
        OP_FOOTER => {
            f.take(20, "summary offsets and crc")?;
        }
        OP_SCHEMA => {
            f.take(2, "id")?;
            f.prefixed32("name")?;
            f.prefixed32("encoding")?;
            f.prefixed32("data")?;
        }
        OP_CHANNEL => {
            f.take(4, "id, schema_id")?;
            f.prefixed32("topic")?;
            f.prefixed32("message_encoding")?;
            f.string_map("metadata")?;
        }
        OP_MESSAGE => {
            f.take(22, "channel_id, sequence, log_time, publish_time")?;
        }
        OP_CHUNK => check_chunk(&mut f)?,
        OP_MESSAGE_INDEX => {
            f.take(2, "channel_id")?;
            f.fixed_entries("records", 16)?;
        }
        OP_CHUNK_INDEX => {
            f.take(32, "times, chunk_start_offset, chunk_length")?;
            f.fixed_entries("message_index_offsets", 10)?;
            f.take(8, "message_index_length")?;
            f.prefixed32("compression")?;
            f.take(16, "compressed_size, uncompressed_size")?;
        }
        OP_ATTACHMENT => {
            f.take(16, "log_time, create_time")?;
            f.prefixed32("name")?;
            f.prefixed32("media_type")?;
            f.prefixed64("data")?;
            f.take(4, "crc")?;
        }
        OP_ATTACHMENT_INDEX => {
            f.take(40, "offset, length, times, data_size")?;
            f.prefixed32("name")?;
            f.prefixed32("media_type")?;
        }
        OP_STATISTICS => {
            f.take(42, "counts and times")?;
            f.fixed_entries("channel_message_counts", 10)?;
        }
        OP_METADATA => {
            f.prefixed32("name")?;
            f.string_map("metadata")?;
        }
        OP_METADATA_INDEX => {
            f.take(16, "offset, length")?;
            f.prefixed32("name")?;
        }
        OP_SUMMARY_OFFSET => {
            f.take(17, "group_opcode, group_start, group_length")?;
        }
        OP_DATA_END => {
            f.take(4, "data_section_crc")?;
        }
        // Reserved and user opcodes: the reader skips them whole.
        _ => {}
    }
    Ok(())
}

fn check_chunk(f: &mut Fields<'_>) -> Result<(), String> {
    f.take(16, "message_start_time, message_end_time")?;
    let uncompressed_size = f.u64("uncompressed_size")?;
    f.take(4, "uncompressed_crc")?;
    let compression = f.prefixed32("compression")?;
    let records = f.prefixed64("records")?;
    let limit = chunk_size_limit(records.len() as u64);
    if uncompressed_size > limit {
        return Err(format!(
            "Chunk record: uncompressed_size {uncompressed_size} exceeds the limit of {limit} bytes \
             for {} compressed bytes",
            records.len()
        ));
    }
    let decompressed;
    let inner: &[u8] = match compression {
        b"" => records,
        b"zstd" => {
            // `uncompressed_size` is bounded above; one byte more detects a longer stream.
            let capacity = usize::try_from(uncompressed_size)
                .map_err(|_| "Chunk record: uncompressed_size does not fit in memory".to_string())?
                .saturating_add(1);
            decompressed = zstd::bulk::decompress(records, capacity)
                .map_err(|e| format!("Chunk record: zstd data does not decompress: {e}"))?;
            &decompressed
        }
        b"lz4" => {
            decompressed = lz4_frame(records, uncompressed_size)?;
            &decompressed
        }
        // `mcap` refuses other compressions itself (this build reads zstd, lz4 and none).
        _ => return Ok(()),
    };
    if inner.len() as u64 != uncompressed_size {
        return Err(format!(
            "Chunk record: records are {} bytes uncompressed, uncompressed_size says \
             {uncompressed_size}",
            inner.len()
        ));
    }
    let mut pos = 0;
    while pos < inner.len() {
        let (op, body, next) = frame(inner, pos)
            .map_err(|what| format!("inside a chunk, at byte {pos} of its records: {what}"))?;
        check_record(op, body, true)
            .map_err(|what| format!("inside a chunk, at byte {pos} of its records: {what}"))?;
        pos = next;
    }
    Ok(())
}

/// An LZ4 frame decompressed to at most `uncompressed_size` + 1 bytes (one more detects a
/// longer stream; the size is bounded by [`chunk_size_limit`] already).
fn lz4_frame(records: &[u8], uncompressed_size: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let capacity = usize::try_from(uncompressed_size)
        .map_err(|_| "Chunk record: uncompressed_size does not fit in memory".to_string())?;
    let decoder = lz4::Decoder::new(records)
        .map_err(|e| format!("Chunk record: lz4 data does not decompress: {e}"))?;
    let mut out = Vec::with_capacity(capacity);
    decoder
        .take(uncompressed_size.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| format!("Chunk record: lz4 data does not decompress: {e}"))?;
    Ok(out)
}

/// The record framed at `pos`: opcode, body and the offset after it.
fn frame(bytes: &[u8], pos: usize) -> Result<(u8, &[u8], usize), String> {
    let rest = &bytes[pos..];
    if rest.len() < RECORD_FRAMING {
        return Err(format!(
            "truncated record framing ({} of {RECORD_FRAMING} bytes)",
            rest.len()
        ));
    }
    let op = rest[0];
    let mut len = [0u8; 8];
    len.copy_from_slice(&rest[1..RECORD_FRAMING]);
    let len = u64::from_le_bytes(len);
    let available = rest.len() - RECORD_FRAMING;
    match usize::try_from(len) {
        Ok(n) if n <= available => Ok((
            op,
            &rest[RECORD_FRAMING..RECORD_FRAMING + n],
            pos + RECORD_FRAMING + n,
        )),
        _ => Err(format!(
            "{} record (opcode {op:#04x}) declares {len} bytes, {available} remain",
            record_name(op)
        )),
    }
}

/// Walks the MCAP file `bytes` (see the module doc).
pub fn check(bytes: &[u8]) -> Checked {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Checked {
            valid_len: 0,
            summary_readable: false,
            problem: Some(Problem {
                offset: 0,
                what: "the file does not start with the MCAP magic".into(),
            }),
        };
    }
    let mut boundaries: Vec<u64> = Vec::new();
    let mut footer: Option<(usize, [u64; 2])> = None;
    let mut pos = MAGIC.len();
    let mut problem = None;
    while pos < bytes.len() {
        if footer.is_some() {
            if &bytes[pos..] == MAGIC {
                pos = bytes.len();
            } else {
                problem = Some(Problem {
                    offset: pos as u64,
                    what: "bytes after the footer are not the closing magic".into(),
                });
            }
            break;
        }
        let checked = frame(bytes, pos).and_then(|(op, body, next)| {
            check_record(op, body, false)?;
            Ok((op, body, next))
        });
        match checked {
            Ok((op, body, next)) => {
                boundaries.push(pos as u64);
                if op == OP_FOOTER {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&body[..8]);
                    let start = u64::from_le_bytes(a);
                    a.copy_from_slice(&body[8..16]);
                    footer = Some((pos, [start, u64::from_le_bytes(a)]));
                }
                pos = next;
            }
            Err(what) => {
                problem = Some(Problem {
                    offset: pos as u64,
                    what,
                });
                break;
            }
        }
    }
    let valid_len = match &problem {
        Some(p) => p.offset as usize,
        None => pos,
    };
    let summary_readable = problem.is_none()
        && footer.is_some_and(|(at, offsets)| {
            at + FOOTER_RECORD + MAGIC.len() == bytes.len()
                && offsets
                    .iter()
                    .all(|&o| o == 0 || boundaries.binary_search(&o).is_ok())
        });
    Checked {
        valid_len,
        summary_readable,
        problem,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(op: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![op];
        r.extend_from_slice(&(body.len() as u64).to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    fn string(s: &[u8]) -> Vec<u8> {
        let mut r = (s.len() as u32).to_le_bytes().to_vec();
        r.extend_from_slice(s);
        r
    }

    fn header() -> Vec<u8> {
        record(OP_HEADER, &[string(b"ros2"), string(b"test")].concat())
    }

    #[test]
    fn string_longer_than_its_record_is_a_problem() {
        // The fuzzer's reproducer: a header whose profile declares 0xa0bc0080 bytes.
        let mut file = MAGIC.to_vec();
        let mut body = 0xa0bc_0080u32.to_le_bytes().to_vec();
        body.extend_from_slice(&[0; 22]);
        file.extend(record(OP_HEADER, &body));
        let c = check(&file);
        assert_eq!(c.valid_len, 8);
        assert!(!c.summary_readable);
        let p = c.problem.expect("problem");
        assert_eq!(p.offset, 8);
        assert!(p.what.contains("profile"), "{}", p.what);
    }

    #[test]
    fn truncated_file_keeps_its_whole_records() {
        let mut file = MAGIC.to_vec();
        file.extend(header());
        let whole = file.len();
        file.extend(record(OP_MESSAGE, &[0; 30]));
        file.truncate(file.len() - 3);
        let c = check(&file);
        assert_eq!(c.valid_len, whole);
        assert!(c.problem.expect("problem").what.contains("Message"));
    }

    #[test]
    fn footer_offsets_must_be_record_boundaries() {
        let mut file = MAGIC.to_vec();
        file.extend(header());
        let data_end = file.len() as u64;
        file.extend(record(OP_DATA_END, &[0; 4]));
        for (summary_start, readable) in [(data_end, true), (0, true), (data_end + 1, false)] {
            let mut f = file.clone();
            let mut footer = summary_start.to_le_bytes().to_vec();
            footer.extend_from_slice(&[0; 12]);
            f.extend(record(OP_FOOTER, &footer));
            f.extend_from_slice(MAGIC);
            let c = check(&f);
            assert_eq!(c.problem, None);
            assert_eq!(c.valid_len, f.len());
            assert_eq!(
                c.summary_readable, readable,
                "summary_start {summary_start}"
            );
        }
    }

    fn chunk(compression: &[u8], records: &[u8], uncompressed_size: u64) -> Vec<u8> {
        let mut body = vec![0; 16];
        body.extend_from_slice(&uncompressed_size.to_le_bytes());
        body.extend_from_slice(&[0; 4]);
        body.extend(string(compression));
        body.extend_from_slice(&(records.len() as u64).to_le_bytes());
        body.extend_from_slice(records);
        record(OP_CHUNK, &body)
    }

    fn lz4_compress(data: &[u8]) -> Vec<u8> {
        use std::io::Write;
        let mut encoder = lz4::EncoderBuilder::new().build(Vec::new()).expect("lz4");
        encoder.write_all(data).expect("lz4");
        let (out, result) = encoder.finish();
        result.expect("lz4");
        out
    }

    #[test]
    fn unknown_opcodes_are_skipped_inside_chunks_too() {
        let inner = [record(0x80, &[1, 2, 3]), record(OP_MESSAGE, &[0; 22])].concat();
        let mut file = MAGIC.to_vec();
        file.extend(chunk(b"", &inner, inner.len() as u64));
        assert_eq!(check(&file).problem, None);
    }

    #[test]
    fn chunk_contents_are_checked_after_decompression() {
        let good = record(OP_MESSAGE, &[0; 25]);
        let mut bad_schema = vec![0, 0];
        bad_schema.extend_from_slice(&u32::MAX.to_le_bytes());
        let bad = record(OP_SCHEMA, &bad_schema);
        for (inner, ok) in [(good.clone(), true), (bad, false), (header(), false)] {
            let zstd = zstd::bulk::compress(&inner, 3).expect("compress");
            let lz4 = lz4_compress(&inner);
            for c in [
                chunk(b"", &inner, inner.len() as u64),
                chunk(b"zstd", &zstd, inner.len() as u64),
                chunk(b"lz4", &lz4, inner.len() as u64),
            ] {
                let mut file = MAGIC.to_vec();
                file.extend(c);
                assert_eq!(check(&file).problem.is_none(), ok);
            }
        }
        // A wrong uncompressed size, and one beyond the limit.
        let zstd = zstd::bulk::compress(&good, 3).expect("compress");
        let lz4 = lz4_compress(&good);
        for size in [good.len() as u64 - 1, good.len() as u64 + 1, 1 << 40] {
            for (compression, data) in [(&b"zstd"[..], &zstd), (&b"lz4"[..], &lz4)] {
                let mut file = MAGIC.to_vec();
                file.extend(chunk(compression, data, size));
                let p = check(&file).problem.expect("problem");
                assert!(p.what.contains("uncompressed"), "{}", p.what);
            }
        }
    }

    #[test]
    fn fixed_entry_maps_need_whole_entries() {
        let mut body = vec![0; 42];
        body.extend(string(&[0; 15]));
        let mut file = MAGIC.to_vec();
        file.extend(record(OP_STATISTICS, &body));
        assert!(check(&file)
            .problem
            .expect("problem")
            .what
            .contains("channel_message_counts"));
    }

    #[test]
    fn bad_magic_is_a_problem_at_zero() {
        let c = check(b"not an mcap file");
        assert_eq!(c.valid_len, 0);
        assert_eq!(c.problem.expect("problem").offset, 0);
    }
}
