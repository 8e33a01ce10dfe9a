//! PCD (Point Cloud Library format v0.7) reader and writer.
//!
//! The reader takes x, y, z by name in any field order and any numeric type, keeps the
//! count-1 attribute fields as `f64` columns and skips padding fields (`_` and names that do
//! not start with a letter or digit, such as `#$%&~~`). Every header value is validated and the
//! byte length a header implies is checked against the bytes actually present before anything
//! is allocated, so a hostile header cannot make the reader allocate more than a small multiple
//! of the input size.

use std::io::Write;
use std::path::Path;

use glam::{DQuat, DVec3};

use crate::column::{push_f32_ascii, push_f64_ascii};
use crate::{Column, IoError, PointCloud, ReadLimits, Viewpoint, WithPath};

/// Largest `uncompressed_size` a `binary_compressed` section may declare (4 GiB − 1 is all a
/// `u32` holds anyway; this keeps a 2 GiB ceiling on what one file can make us allocate).
pub const MAX_PCD_UNCOMPRESSED_BYTES: usize = 1 << 31;

/// LZF emits at most 264 output bytes per 3 input bytes (a maximal back reference), so a
/// payload of `c` bytes can never decompress to more than `88·c` bytes; anything larger is a
/// lie we refuse before allocating.
const LZF_MAX_EXPANSION: usize = 88;

/// Encoding of the data section a PCD writer produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PcdFormat {
    /// `DATA ascii`: one text line per point.
    Ascii,
    /// `DATA binary`: little-endian records, one per point.
    #[default]
    Binary,
    /// `DATA binary_compressed`: LZF-compressed, all values of a field after one another.
    BinaryCompressed,
}

impl PcdFormat {
    fn keyword(self) -> &'static str {
        match self {
            PcdFormat::Ascii => "ascii",
            PcdFormat::Binary => "binary",
            PcdFormat::BinaryCompressed => "binary_compressed",
        }
    }
}

/// Everything [`write_pcd_with_options`] can be told.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PcdWriteOptions {
    /// Data encoding.
    pub format: PcdFormat,
    /// Write x, y, z as `F 8` (f64) instead of the usual `F 4` (f32, rounded to nearest).
    pub xyz_f64: bool,
    /// `(width, height)` of an organized cloud; `None` writes `WIDTH n`, `HEIGHT 1`.
    pub organized: Option<(u32, u32)>,
    /// `VIEWPOINT` to declare; `None` writes the identity.
    pub viewpoint: Option<Viewpoint>,
}

// ---------------------------------------------------------------------------------------------
// Header

/// Numeric kind of a PCD field (`TYPE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Signed,
    Unsigned,
    Float,
}

/// A `TYPE`/`SIZE` combination this reader supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct PcdType {
    kind: Kind,
    size: usize,
}

impl PcdType {
    fn new(letter: &str, size: usize) -> Option<PcdType> {
        let kind = match letter {
            "F" | "f" => Kind::Float,
            "I" | "i" => Kind::Signed,
            "U" | "u" => Kind::Unsigned,
            _ => return None,
        };
        let supported = match kind {
            Kind::Float => matches!(size, 4 | 8),
            Kind::Signed | Kind::Unsigned => matches!(size, 1 | 2 | 4 | 8),
        };
        supported.then_some(PcdType { kind, size })
    }

    fn name(self) -> String {
        let letter = match self.kind {
            Kind::Signed => 'I',
            Kind::Unsigned => 'U',
            Kind::Float => 'F',
        };
        format!("{letter}{}", self.size)
    }

    /// Decodes one little-endian value; `None` if `b` is too short.
    fn decode_le(self, b: &[u8]) -> Option<f64> {
        fn arr<const N: usize>(b: &[u8]) -> Option<[u8; N]> {
            b.get(..N)?.try_into().ok()
        }
        Some(match (self.kind, self.size) {
            (Kind::Float, 4) => f64::from(f32::from_le_bytes(arr(b)?)),
            (Kind::Float, _) => f64::from_le_bytes(arr(b)?),
            (Kind::Signed, 1) => f64::from(i8::from_le_bytes(arr(b)?)),
            (Kind::Signed, 2) => f64::from(i16::from_le_bytes(arr(b)?)),
            (Kind::Signed, 4) => f64::from(i32::from_le_bytes(arr(b)?)),
            // i64/u64 have no exact f64; nearest is the best a point coordinate can get.
            (Kind::Signed, _) => i64::from_le_bytes(arr(b)?) as f64,
            (Kind::Unsigned, 1) => f64::from(b.first().copied()?),
            (Kind::Unsigned, 2) => f64::from(u16::from_le_bytes(arr(b)?)),
            (Kind::Unsigned, 4) => f64::from(u32::from_le_bytes(arr(b)?)),
            (Kind::Unsigned, _) => u64::from_le_bytes(arr(b)?) as f64,
        })
    }

    /// Parses one ASCII token as this type; `None` if it is not a valid value of it.
    fn parse_ascii(self, token: &str) -> Option<f64> {
        match self.kind {
            Kind::Float if self.size == 4 => token.parse::<f32>().ok().map(f64::from),
            Kind::Float => token.parse::<f64>().ok(),
            Kind::Signed => {
                let v = token.parse::<i64>().ok()?;
                let bits = 8 * self.size as u32;
                let fits = bits == 64 || (v >= -(1i64 << (bits - 1)) && v < (1i64 << (bits - 1)));
                fits.then_some(v as f64)
            }
            Kind::Unsigned => {
                let v = token.parse::<u64>().ok()?;
                let bits = 8 * self.size as u32;
                let fits = bits == 64 || v < (1u64 << bits);
                fits.then_some(v as f64)
            }
        }
    }
}

/// One declared field.
#[derive(Debug, Clone)]
struct Field {
    name: String,
    ty: PcdType,
    count: usize,
}

impl Field {
    /// Bytes of one point's values of this field (size × count; bounded at header parse).
    fn bytes(&self) -> usize {
        self.ty.size * self.count
    }
    /// PCL's own padding name; PCL leaves these out of `binary_compressed` data.
    fn is_pcl_padding(&self) -> bool {
        self.name == "_"
    }
}

/// Padding fields carry no data: `_` (PCL) and names that do not start with a letter or digit
/// (some writers emit `#$%&~~…` placeholders).
fn is_padding_name(name: &str) -> bool {
    !name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphanumeric())
}

/// Colour fields hold a packed `0xAARRGGBB` integer in a 4-byte slot whatever their TYPE.
fn is_packed_colour(field: &Field) -> bool {
    matches!(field.name.as_str(), "rgb" | "rgba") && field.ty.size == 4
}

/// Data section kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DataKind {
    Ascii,
    Binary,
    BinaryCompressed,
}

impl DataKind {
    fn name(self) -> &'static str {
        match self {
            DataKind::Ascii => "ascii",
            DataKind::Binary => "binary",
            DataKind::BinaryCompressed => "binary_compressed",
        }
    }
}

/// A validated header.
#[derive(Debug)]
struct Header {
    fields: Vec<Field>,
    width: u32,
    height: u32,
    points: usize,
    viewpoint: Option<Viewpoint>,
    data: DataKind,
    /// Byte offset of the data section.
    data_start: usize,
    /// Number of header lines (for data line numbers in ascii errors).
    header_lines: usize,
    /// Indices of the x, y, z fields.
    xyz: [usize; 3],
}

/// A header line split into its keyword's values, with its line number.
struct RawLine<'a> {
    line: usize,
    values: Vec<&'a str>,
}

fn header_err(line: usize, keyword: &str, message: impl Into<String>) -> IoError {
    IoError::PcdHeader {
        line,
        keyword: keyword.to_string(),
        message: message.into(),
    }
}

fn field_err(field: &str, message: impl Into<String>) -> IoError {
    IoError::PcdField {
        field: field.to_string(),
        message: message.into(),
    }
}

fn data_err(kind: DataKind, message: impl Into<String>) -> IoError {
    IoError::PcdData {
        data_kind: kind.name().to_string(),
        message: message.into(),
    }
}

/// Keywords a PCD header may hold, in their usual order.
const KEYWORDS: [&str; 10] = [
    "VERSION",
    "FIELDS",
    "SIZE",
    "TYPE",
    "COUNT",
    "WIDTH",
    "HEIGHT",
    "VIEWPOINT",
    "POINTS",
    "DATA",
];

/// Whether `bytes` starts like a PCD file (comments, then a PCD keyword).
pub(crate) fn looks_like_pcd(bytes: &[u8]) -> bool {
    for line in bytes.split(|&b| b == b'\n').take(64) {
        let Ok(text) = std::str::from_utf8(line) else {
            return false;
        };
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let keyword = text.split_whitespace().next().unwrap_or("");
        return KEYWORDS.contains(&keyword.to_ascii_uppercase().as_str()) || keyword == "COLUMNS";
    }
    false
}

fn parse_header(bytes: &[u8]) -> Result<Header, IoError> {
    let mut raw: [Option<RawLine<'_>>; 10] = Default::default();
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let data_start = loop {
        if pos >= bytes.len() {
            return Err(IoError::PcdHeaderIncomplete {
                keyword: "DATA".into(),
                message: format!(
                    "the header ends after {line_no} lines without a DATA line (truncated header?)"
                ),
            });
        }
        let rest = bytes.get(pos..).unwrap_or_default();
        let (line, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (rest.get(..n).unwrap_or_default(), pos + n + 1),
            None => (rest, bytes.len()),
        };
        line_no += 1;
        let text = std::str::from_utf8(line).map_err(|_| {
            header_err(
                line_no,
                "?",
                "not UTF-8 text (binary data before the DATA line?)",
            )
        })?;
        let unterminated = next == bytes.len() && bytes.last() != Some(&b'\n');
        pos = next;
        let text = text.trim();
        if unterminated && !text.to_ascii_uppercase().starts_with("DATA") {
            // The file stops inside a header line: report the truncation, not the fragment.
            return Err(IoError::PcdHeaderIncomplete {
                keyword: "DATA".into(),
                message: format!(
                    "the header ends inside line {line_no} without a DATA line (truncated header?)"
                ),
            });
        }
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut tokens = text.split_whitespace();
        let keyword_token = tokens.next().unwrap_or_default();
        let mut keyword = keyword_token.to_ascii_uppercase();
        if keyword == "COLUMNS" {
            // PCD v0.5 name of FIELDS.
            keyword = "FIELDS".into();
        }
        let Some(slot) = KEYWORDS.iter().position(|k| *k == keyword) else {
            return Err(header_err(
                line_no,
                keyword_token,
                format!(
                    "unknown keyword `{keyword_token}` (expected one of {})",
                    KEYWORDS.join(", ")
                ),
            ));
        };
        let entry = raw
            .get_mut(slot)
            .ok_or_else(|| header_err(line_no, &keyword, "internal"))?;
        if let Some(previous) = entry {
            return Err(header_err(
                line_no,
                &keyword,
                format!("repeated keyword (first given on line {})", previous.line),
            ));
        }
        *entry = Some(RawLine {
            line: line_no,
            values: tokens.collect(),
        });
        if keyword == "DATA" {
            break pos;
        }
    };
    let [version, fields, size, ty, count, width, height, viewpoint, points, data] = raw;

    if let Some(v) = &version {
        let value = v.values.first().copied().unwrap_or("");
        if v.values.len() != 1 || !matches!(value, ".7" | "0.7" | ".6" | "0.6" | ".5" | "0.5") {
            return Err(header_err(
                v.line,
                "VERSION",
                format!(
                    "unsupported version `{}` (expected .7 or 0.7)",
                    v.values.join(" ")
                ),
            ));
        }
    }

    let missing = |keyword: &str| IoError::PcdHeaderIncomplete {
        keyword: keyword.into(),
        message: format!("missing {keyword} line"),
    };
    let fields = fields.ok_or_else(|| missing("FIELDS"))?;
    let size = size.ok_or_else(|| missing("SIZE"))?;
    let ty = ty.ok_or_else(|| missing("TYPE"))?;
    let width = width.ok_or_else(|| missing("WIDTH"))?;
    let data = data.ok_or_else(|| missing("DATA"))?;

    let n_fields = fields.values.len();
    if n_fields == 0 {
        return Err(header_err(fields.line, "FIELDS", "no field declared"));
    }
    let check_len = |l: &RawLine<'_>, keyword: &str| {
        if l.values.len() == n_fields {
            Ok(())
        } else {
            Err(header_err(
                l.line,
                keyword,
                format!("{} values for {n_fields} fields", l.values.len()),
            ))
        }
    };
    check_len(&size, "SIZE")?;
    check_len(&ty, "TYPE")?;
    if let Some(c) = &count {
        check_len(c, "COUNT")?;
    }

    let mut parsed = Vec::with_capacity(n_fields);
    let mut point_size = 0usize;
    for (i, name) in fields.values.iter().enumerate() {
        let size_text = size.values.get(i).copied().unwrap_or_default();
        let type_text = ty.values.get(i).copied().unwrap_or_default();
        let field_size: usize = size_text.parse().map_err(|_| {
            header_err(
                size.line,
                "SIZE",
                format!("field `{name}`: `{size_text}` is not a byte size"),
            )
        })?;
        if !matches!(type_text, "F" | "I" | "U" | "f" | "i" | "u") {
            return Err(header_err(
                ty.line,
                "TYPE",
                format!("field `{name}`: unknown type `{type_text}` (expected F, I or U)"),
            ));
        }
        let pcd_type = PcdType::new(type_text, field_size).ok_or_else(|| {
            field_err(
                name,
                format!(
                    "unsupported TYPE {type_text} with SIZE {field_size} (supported: F 4/8, I and U 1/2/4/8)"
                ),
            )
        })?;
        let field_count = match &count {
            None => 1,
            Some(c) => {
                let text = c.values.get(i).copied().unwrap_or_default();
                let v: u32 = text.parse().map_err(|_| {
                    header_err(
                        c.line,
                        "COUNT",
                        format!("field `{name}`: `{text}` is not a count"),
                    )
                })?;
                if v == 0 {
                    return Err(header_err(
                        c.line,
                        "COUNT",
                        format!("field `{name}`: COUNT must be at least 1"),
                    ));
                }
                v as usize
            }
        };
        point_size = field_count
            .checked_mul(field_size)
            .and_then(|b| point_size.checked_add(b))
            .ok_or_else(|| field_err(name, "SIZE × COUNT overflows the point size"))?;
        parsed.push(Field {
            name: (*name).to_string(),
            ty: pcd_type,
            count: field_count,
        });
    }
    // A set, not a scan of the earlier fields: 10⁵ FIELDS must not take 10¹⁰ comparisons.
    let mut seen = std::collections::HashSet::with_capacity(parsed.len());
    for f in &parsed {
        if !is_padding_name(&f.name) && !seen.insert(f.name.as_str()) {
            return Err(field_err(&f.name, "declared twice in FIELDS"));
        }
    }
    let mut xyz = [0usize; 3];
    for (slot, axis) in xyz.iter_mut().zip(["x", "y", "z"]) {
        let i = parsed
            .iter()
            .position(|f| f.name == axis)
            .ok_or_else(|| field_err(axis, "missing (FIELDS must declare x, y and z)"))?;
        if parsed.get(i).is_some_and(|f| f.count != 1) {
            return Err(field_err(axis, "COUNT must be 1 for a coordinate"));
        }
        *slot = i;
    }

    let parse_u32 = |l: &RawLine<'_>, keyword: &str| -> Result<u32, IoError> {
        match l.values.as_slice() {
            [v] => v.parse::<u32>().map_err(|_| {
                header_err(
                    l.line,
                    keyword,
                    format!("`{v}` is not an integer in 0 … {}", u32::MAX),
                )
            }),
            other => Err(header_err(
                l.line,
                keyword,
                format!("expected 1 value, found {}", other.len()),
            )),
        }
    };
    let width_v = parse_u32(&width, "WIDTH")?;
    let height_v = match &height {
        Some(h) => parse_u32(h, "HEIGHT")?,
        None => 1,
    };
    let cells = u64::from(width_v) * u64::from(height_v);
    let n_points = match &points {
        None => cells,
        Some(p) => {
            let v = match p.values.as_slice() {
                [v] => v.parse::<u64>().map_err(|_| {
                    header_err(
                        p.line,
                        "POINTS",
                        format!("`{v}` is not a non-negative integer"),
                    )
                })?,
                other => {
                    return Err(header_err(
                        p.line,
                        "POINTS",
                        format!("expected 1 value, found {}", other.len()),
                    ))
                }
            };
            if v != cells {
                return Err(header_err(
                    p.line,
                    "POINTS",
                    format!(
                        "POINTS {v} differs from WIDTH × HEIGHT = {width_v} × {height_v} = {cells}"
                    ),
                ));
            }
            v
        }
    };
    let n_points = usize::try_from(n_points).map_err(|_| {
        header_err(
            points.as_ref().map_or(width.line, |p| p.line),
            "POINTS",
            "too many points for this machine",
        )
    })?;

    let viewpoint = match &viewpoint {
        None => None,
        Some(l) => Some(parse_viewpoint(l)?),
    };

    let data_kind = match data.values.as_slice() {
        [v] => match v.to_ascii_lowercase().as_str() {
            "ascii" => DataKind::Ascii,
            "binary" => DataKind::Binary,
            "binary_compressed" => DataKind::BinaryCompressed,
            _ => {
                return Err(header_err(
                    data.line,
                    "DATA",
                    format!(
                        "unknown data kind `{v}` (expected ascii, binary or binary_compressed)"
                    ),
                ))
            }
        },
        other => {
            return Err(header_err(
                data.line,
                "DATA",
                format!("expected 1 value, found {}", other.len()),
            ))
        }
    };

    Ok(Header {
        fields: parsed,
        width: width_v,
        height: height_v,
        points: n_points,
        viewpoint,
        data: data_kind,
        data_start,
        header_lines: line_no,
        xyz,
    })
}

fn parse_viewpoint(l: &RawLine<'_>) -> Result<Viewpoint, IoError> {
    if l.values.len() != 7 {
        return Err(header_err(
            l.line,
            "VIEWPOINT",
            format!(
                "expected 7 values (tx ty tz qw qx qy qz), found {}",
                l.values.len()
            ),
        ));
    }
    let mut v = [0.0f64; 7];
    for (slot, text) in v.iter_mut().zip(&l.values) {
        *slot = text
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                header_err(
                    l.line,
                    "VIEWPOINT",
                    format!("`{text}` is not a finite number"),
                )
            })?;
    }
    let [tx, ty, tz, qw, qx, qy, qz] = v;
    let q = DQuat::from_xyzw(qx, qy, qz, qw);
    let norm = q.length();
    if norm.is_nan() || norm <= 1e-9 {
        return Err(header_err(
            l.line,
            "VIEWPOINT",
            "the rotation quaternion has zero length",
        ));
    }
    Ok(Viewpoint {
        translation: DVec3::new(tx, ty, tz),
        rotation: q / norm,
    })
}

// ---------------------------------------------------------------------------------------------
// Data

/// What to do with each field while decoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Axis(usize),
    /// Index into the extra columns.
    Extra(usize),
    Skip,
}

/// Accumulates decoded points and their extra values, dropping non-finite points.
struct Sink {
    roles: Vec<Role>,
    extra: Vec<(String, Vec<f64>)>,
    points: Vec<DVec3>,
    dropped: usize,
    /// Values of the point being decoded.
    xyz: [f64; 3],
    row: Vec<f64>,
}

impl Sink {
    fn new(header: &Header, capacity: usize) -> Sink {
        let mut extra = Vec::new();
        let roles = header
            .fields
            .iter()
            .enumerate()
            .map(|(i, f)| {
                if let Some(axis) = header.xyz.iter().position(|&a| a == i) {
                    Role::Axis(axis)
                } else if is_padding_name(&f.name) || f.count != 1 {
                    Role::Skip
                } else {
                    extra.push((f.name.clone(), Vec::with_capacity(capacity)));
                    Role::Extra(extra.len() - 1)
                }
            })
            .collect();
        let n_extra = extra.len();
        Sink {
            roles,
            extra,
            points: Vec::with_capacity(capacity),
            dropped: 0,
            xyz: [0.0; 3],
            row: vec![0.0; n_extra],
        }
    }

    fn role(&self, field: usize) -> Role {
        self.roles.get(field).copied().unwrap_or(Role::Skip)
    }

    fn set(&mut self, role: Role, value: f64) {
        match role {
            Role::Axis(a) => {
                if let Some(slot) = self.xyz.get_mut(a) {
                    *slot = value;
                }
            }
            Role::Extra(e) => {
                if let Some(slot) = self.row.get_mut(e) {
                    *slot = value;
                }
            }
            Role::Skip => {}
        }
    }

    fn finish_point(&mut self) {
        let p = DVec3::from_array(self.xyz);
        if p.is_finite() {
            self.points.push(p);
            for ((_, column), &v) in self.extra.iter_mut().zip(&self.row) {
                column.push(v);
            }
        } else {
            self.dropped += 1;
        }
    }
}

/// Value of a field's first element from its bytes, colour fields as their packed bits.
fn decode_field(field: &Field, b: &[u8]) -> Option<f64> {
    if is_packed_colour(field) {
        let bits: [u8; 4] = b.get(..4)?.try_into().ok()?;
        Some(f64::from(u32::from_le_bytes(bits)))
    } else {
        field.ty.decode_le(b)
    }
}

fn decode_binary(header: &Header, data: &[u8], sink: &mut Sink) -> Result<(), IoError> {
    let kind = DataKind::Binary;
    let point_size: usize = header.fields.iter().map(Field::bytes).sum();
    let needed = header
        .points
        .checked_mul(point_size)
        .ok_or_else(|| data_err(kind, "POINTS × point size overflows"))?;
    let records = data.get(..needed).ok_or_else(|| {
        data_err(
            kind,
            format!(
                "truncated: {} points × {point_size} bytes = {needed} bytes needed, {} present",
                header.points,
                data.len()
            ),
        )
    })?;
    let mut offsets = Vec::with_capacity(header.fields.len());
    let mut offset = 0usize;
    for f in &header.fields {
        offsets.push(offset);
        offset += f.bytes();
    }
    if point_size == 0 {
        return Ok(());
    }
    for record in records.chunks_exact(point_size) {
        for (i, (field, &off)) in header.fields.iter().zip(&offsets).enumerate() {
            let role = sink.role(i);
            if role == Role::Skip {
                continue;
            }
            let value = record
                .get(off..)
                .and_then(|b| decode_field(field, b))
                .ok_or_else(|| {
                    data_err(kind, format!("field `{}`: record too short", field.name))
                })?;
            sink.set(role, value);
        }
        sink.finish_point();
    }
    Ok(())
}

fn decode_compressed(header: &Header, data: &[u8], sink: &mut Sink) -> Result<(), IoError> {
    let kind = DataKind::BinaryCompressed;
    let word = |at: usize| -> Result<usize, IoError> {
        let b: [u8; 4] = data
            .get(at..at + 4)
            .and_then(|s| s.try_into().ok())
            .ok_or_else(|| {
                data_err(
                    kind,
                    format!(
                        "truncated: {} bytes, the 8-byte size header is incomplete",
                        data.len()
                    ),
                )
            })?;
        Ok(u32::from_le_bytes(b) as usize)
    };
    let compressed_size = word(0)?;
    let uncompressed_size = word(4)?;
    let payload = data.get(8..).unwrap_or_default();
    let payload = payload.get(..compressed_size).ok_or_else(|| {
        data_err(
            kind,
            format!(
                "truncated: compressed_size {compressed_size} but only {} bytes follow",
                payload.len()
            ),
        )
    })?;

    // PCL leaves `_` padding out of compressed data; accept files with and without it.
    let size_of = |with_padding: bool| -> Option<usize> {
        let per_point: usize = header
            .fields
            .iter()
            .filter(|f| with_padding || !f.is_pcl_padding())
            .map(Field::bytes)
            .sum();
        header.points.checked_mul(per_point)
    };
    let full = size_of(true);
    let without_padding = size_of(false);
    let with_padding = if Some(uncompressed_size) == without_padding {
        false
    } else if Some(uncompressed_size) == full {
        true
    } else {
        return Err(data_err(
            kind,
            format!(
                "uncompressed_size {uncompressed_size} does not match POINTS {} × point size ({})",
                header.points,
                without_padding.map_or("overflow".to_string(), |s| s.to_string())
            ),
        ));
    };
    if uncompressed_size == 0 {
        return Ok(());
    }
    if uncompressed_size > MAX_PCD_UNCOMPRESSED_BYTES {
        return Err(data_err(
            kind,
            format!("uncompressed_size {uncompressed_size} exceeds the limit of {MAX_PCD_UNCOMPRESSED_BYTES} bytes"),
        ));
    }
    if uncompressed_size > compressed_size.saturating_mul(LZF_MAX_EXPANSION) {
        return Err(data_err(
            kind,
            format!(
                "uncompressed_size {uncompressed_size} is impossible for {compressed_size} LZF bytes (at most {LZF_MAX_EXPANSION}× expansion)"
            ),
        ));
    }
    let columns = crate::lzf::decompress(payload, uncompressed_size)
        .map_err(|e| data_err(kind, format!("corrupt LZF payload: {e}")))?;
    if columns.len() != uncompressed_size {
        return Err(data_err(
            kind,
            format!(
                "LZF payload decompresses to {} bytes, uncompressed_size says {uncompressed_size}",
                columns.len()
            ),
        ));
    }

    // Column-major: all points' values of a field, then the next field.
    let mut block_start = 0usize;
    let mut blocks = Vec::with_capacity(header.fields.len());
    for f in &header.fields {
        if !with_padding && f.is_pcl_padding() {
            blocks.push(None);
            continue;
        }
        blocks.push(Some(block_start));
        block_start += header.points * f.bytes();
    }
    for p in 0..header.points {
        for (i, (field, block)) in header.fields.iter().zip(&blocks).enumerate() {
            let role = sink.role(i);
            let Some(start) = block else { continue };
            if role == Role::Skip {
                continue;
            }
            let value = columns
                .get(start + p * field.bytes()..)
                .and_then(|b| decode_field(field, b))
                .ok_or_else(|| {
                    data_err(kind, format!("field `{}`: column too short", field.name))
                })?;
            sink.set(role, value);
        }
        sink.finish_point();
    }
    Ok(())
}

fn decode_ascii(header: &Header, data: &[u8], sink: &mut Sink) -> Result<(), IoError> {
    let kind = DataKind::Ascii;
    let mut done = 0usize;
    let total_values: usize = header.fields.iter().map(|f| f.count).sum();
    for (n, line) in data.split(|&b| b == b'\n').enumerate() {
        if done == header.points {
            break;
        }
        let line_no = header.header_lines + 1 + n;
        let text = std::str::from_utf8(line)
            .map_err(|_| data_err(kind, format!("line {line_no}: not UTF-8 text")))?;
        if text.trim().is_empty() {
            continue;
        }
        let mut tokens = text.split_whitespace();
        let mut seen = 0usize;
        for (i, field) in header.fields.iter().enumerate() {
            let role = sink.role(i);
            for element in 0..field.count {
                let token = tokens.next().ok_or_else(|| {
                    data_err(
                        kind,
                        format!("line {line_no}: {seen} values, expected {total_values}"),
                    )
                })?;
                seen += 1;
                if element > 0 || role == Role::Skip {
                    continue;
                }
                let value = if is_packed_colour(field) {
                    parse_packed_colour(field, token)
                } else {
                    field.ty.parse_ascii(token)
                }
                .ok_or_else(|| {
                    data_err(
                        kind,
                        format!(
                            "line {line_no}, field `{}`: `{token}` is not a valid {} value",
                            field.name,
                            field.ty.name()
                        ),
                    )
                })?;
                sink.set(role, value);
            }
        }
        if tokens.next().is_some() {
            return Err(data_err(
                kind,
                format!("line {line_no}: more than the {total_values} values the fields declare"),
            ));
        }
        sink.finish_point();
        done += 1;
    }
    if done < header.points {
        return Err(data_err(
            kind,
            format!("truncated: {done} of {} points present", header.points),
        ));
    }
    Ok(())
}

/// Packed colours in ASCII: an `F 4` field is the float whose bits are the colour (PCL),
/// `U 4`/`I 4` the integer itself.
fn parse_packed_colour(field: &Field, token: &str) -> Option<f64> {
    match field.ty.kind {
        Kind::Float => token.parse::<f32>().ok().map(|f| f64::from(f.to_bits())),
        Kind::Unsigned => token.parse::<u32>().ok().map(f64::from),
        Kind::Signed => token.parse::<i32>().ok().map(|v| f64::from(v as u32)),
    }
}

/// Reads a PCD file held in memory.
///
/// Accepts `DATA ascii`, `binary` and `binary_compressed`, any field order and numeric type,
/// organized clouds, comments and a missing `VERSION`. Points with a non-finite coordinate
/// (the holes of organized clouds) are dropped and counted in
/// [`PointCloud::dropped_non_finite`]. Count-1 fields other than x, y, z become
/// [`PointCloud::extra`] columns (`rgb`/`rgba` as their packed integer value); padding fields
/// and multi-value fields are skipped.
///
/// ```rust
/// let file = b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n\
///              COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n\
///              1 2 3 0.5\nnan nan nan 0\n";
/// let cloud = gtd_io::read_pcd(file)?;
/// assert_eq!(cloud.points, vec![glam::DVec3::new(1.0, 2.0, 3.0)]);
/// assert_eq!(cloud.dropped_non_finite, 1);
/// assert_eq!(cloud.extra("intensity"), Some(&[0.5][..]));
/// # Ok::<(), gtd_io::IoError>(())
/// ```
pub fn read_pcd(bytes: &[u8]) -> Result<PointCloud, IoError> {
    read_pcd_with(bytes, &ReadLimits::default())
}

/// [`read_pcd`] with explicit limits: a `POINTS` (or `WIDTH × HEIGHT`) above
/// `limits.max_points` is refused from the header, before any decoding or allocation.
///
/// # Errors
/// [`IoError::OverBudget`], or any error of [`read_pcd`].
pub fn read_pcd_with(bytes: &[u8], limits: &ReadLimits) -> Result<PointCloud, IoError> {
    let bytes = crate::strip_bom(bytes);
    let header = parse_header(bytes)?;
    limits.check_points("PCD POINTS", header.points as u64)?;
    let data = bytes.get(header.data_start..).unwrap_or_default();
    // Capacity is bounded by the input size, whatever the header claims: every kept column
    // value takes at least two bytes of input (ascii) or one (compressed).
    let kept_columns = 1 + header
        .fields
        .iter()
        .filter(|f| !is_padding_name(&f.name) && f.count == 1)
        .count();
    let capacity = header.points.min(data.len() / (2 * kept_columns) + 1);
    let f32_coordinates = header
        .xyz
        .iter()
        .filter_map(|&i| header.fields.get(i))
        .any(|f| f.ty.kind == Kind::Float && f.ty.size == 4);
    let mut sink = Sink::new(&header, capacity);
    match header.data {
        DataKind::Ascii => decode_ascii(&header, data, &mut sink)?,
        DataKind::Binary => decode_binary(&header, data, &mut sink)?,
        DataKind::BinaryCompressed => decode_compressed(&header, data, &mut sink)?,
    }
    Ok(PointCloud {
        points: sink.points,
        width: header.width,
        height: header.height,
        viewpoint: header.viewpoint,
        dropped_non_finite: sink.dropped,
        fields: header.fields.into_iter().map(|f| f.name).collect(),
        extra: sink.extra,
        f32_coordinates,
    })
}

/// Reads a PCD file (a regular file only, see [`crate::read_regular_file`]); errors name the
/// file.
pub fn read_pcd_file(path: &Path) -> Result<PointCloud, IoError> {
    let bytes = crate::read_regular_file(path)?;
    read_pcd(&bytes).with_path(path)
}

// ---------------------------------------------------------------------------------------------
// Writer

/// Writes `points` with the per-point `extra` columns, x y z as `F 4`.
///
/// ```rust
/// use gtd_io::{read_pcd, write_pcd, Column, PcdFormat};
/// let points = vec![glam::DVec3::new(0.5, -1.0, 2.0), glam::DVec3::new(1.0, 0.0, 0.25)];
/// let intensity = Column::f32("intensity", vec![0.1, 0.9]);
/// let mut file = Vec::new();
/// write_pcd(&mut file, &points, &[intensity], PcdFormat::BinaryCompressed)?;
/// let cloud = read_pcd(&file)?;
/// assert_eq!(cloud.points, points);
/// assert_eq!(cloud.extra("intensity").map(|v| v.len()), Some(2));
/// # Ok::<(), gtd_io::IoError>(())
/// ```
pub fn write_pcd<W: Write>(
    w: W,
    points: &[DVec3],
    extra: &[Column],
    format: PcdFormat,
) -> Result<(), IoError> {
    write_pcd_with(w, points, extra, format, false)
}

/// As [`write_pcd`], with x y z as `F 8` when `xyz_f64` (exact round trip of any `f64`).
pub fn write_pcd_with<W: Write>(
    w: W,
    points: &[DVec3],
    extra: &[Column],
    format: PcdFormat,
    xyz_f64: bool,
) -> Result<(), IoError> {
    let options = PcdWriteOptions {
        format,
        xyz_f64,
        ..PcdWriteOptions::default()
    };
    write_pcd_with_options(w, points, extra, &options)
}

/// Writes a PCD file with every option: organized layout (points row-major, non-finite points
/// allowed as holes), viewpoint, f64 coordinates.
///
/// Fails with [`IoError::InvalidArgument`] when a column's length differs from the point
/// count, a column name is empty, contains whitespace, repeats or is `x`/`y`/`z`, or the
/// organized size does not hold exactly the points.
pub fn write_pcd_with_options<W: Write>(
    mut w: W,
    points: &[DVec3],
    extra: &[Column],
    options: &PcdWriteOptions,
) -> Result<(), IoError> {
    validate_columns(points.len(), extra)?;
    let n = points.len();
    let (width, height) = match options.organized {
        Some((wd, ht)) => {
            if u64::from(wd) * u64::from(ht) != n as u64 {
                return Err(IoError::invalid(
                    "organized",
                    format!("{wd} × {ht} does not hold the {n} points"),
                ));
            }
            (wd, ht)
        }
        None => {
            let wd = u32::try_from(n).map_err(|_| {
                IoError::invalid("points", format!("{n} points exceed WIDTH's u32 range"))
            })?;
            (wd, 1)
        }
    };
    let viewpoint = options.viewpoint.unwrap_or_default();
    if !viewpoint.translation.is_finite() || !viewpoint.rotation.is_finite() {
        return Err(IoError::invalid("viewpoint", "must be finite"));
    }

    let xyz_size = if options.xyz_f64 { 8 } else { 4 };
    let mut header =
        String::from("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z");
    for c in extra {
        header.push(' ');
        header.push_str(&c.name);
    }
    header.push_str(&format!("\nSIZE {xyz_size} {xyz_size} {xyz_size}"));
    for c in extra {
        header.push_str(&format!(" {}", c.scalar_type().size()));
    }
    header.push_str("\nTYPE F F F");
    for c in extra {
        header.push(' ');
        header.push(c.scalar_type().pcd_type());
    }
    header.push_str("\nCOUNT 1 1 1");
    for _ in extra {
        header.push_str(" 1");
    }
    header.push_str(&format!("\nWIDTH {width}\nHEIGHT {height}\nVIEWPOINT"));
    let t = viewpoint.translation;
    let q = viewpoint.rotation;
    for v in [t.x, t.y, t.z, q.w, q.x, q.y, q.z] {
        header.push(' ');
        push_f64_ascii(v, &mut header);
    }
    header.push_str(&format!(
        "\nPOINTS {n}\nDATA {}\n",
        options.format.keyword()
    ));
    w.write_all(header.as_bytes())?;

    match options.format {
        PcdFormat::Ascii => {
            let mut line = String::new();
            for (i, p) in points.iter().enumerate() {
                line.clear();
                for (k, v) in p.to_array().into_iter().enumerate() {
                    if k > 0 {
                        line.push(' ');
                    }
                    if options.xyz_f64 {
                        push_f64_ascii(v, &mut line);
                    } else {
                        push_f32_ascii(v as f32, &mut line);
                    }
                }
                for c in extra {
                    line.push(' ');
                    c.data.push_ascii(i, &mut line);
                }
                line.push('\n');
                w.write_all(line.as_bytes())?;
            }
        }
        PcdFormat::Binary => {
            let mut buf = Vec::new();
            for (i, p) in points.iter().enumerate() {
                push_xyz_le(*p, options.xyz_f64, &mut buf);
                for c in extra {
                    c.data.push_le_bytes(i, &mut buf);
                }
                if buf.len() >= 1 << 16 {
                    w.write_all(&buf)?;
                    buf.clear();
                }
            }
            w.write_all(&buf)?;
        }
        PcdFormat::BinaryCompressed => {
            let mut columns = Vec::new();
            for axis in 0..3 {
                for p in points {
                    let v = p.to_array().get(axis).copied().unwrap_or_default();
                    if options.xyz_f64 {
                        columns.extend_from_slice(&v.to_le_bytes());
                    } else {
                        columns.extend_from_slice(&(v as f32).to_le_bytes());
                    }
                }
            }
            for c in extra {
                for i in 0..n {
                    c.data.push_le_bytes(i, &mut columns);
                }
            }
            let compressed = lzf_compress(&columns);
            let too_big = |what: &str| {
                IoError::invalid(
                    "points",
                    format!("{what} exceeds the u32 size field of binary_compressed"),
                )
            };
            let uncompressed_size =
                u32::try_from(columns.len()).map_err(|_| too_big("uncompressed data"))?;
            let compressed_size =
                u32::try_from(compressed.len()).map_err(|_| too_big("compressed data"))?;
            w.write_all(&compressed_size.to_le_bytes())?;
            w.write_all(&uncompressed_size.to_le_bytes())?;
            w.write_all(&compressed)?;
        }
    }
    w.flush()?;
    Ok(())
}

fn push_xyz_le(p: DVec3, xyz_f64: bool, out: &mut Vec<u8>) {
    for v in p.to_array() {
        if xyz_f64 {
            out.extend_from_slice(&v.to_le_bytes());
        } else {
            out.extend_from_slice(&(v as f32).to_le_bytes());
        }
    }
}

/// LZF-compresses `data` (the project's own safe encoder, [`crate::lzf`]).
fn lzf_compress(data: &[u8]) -> Vec<u8> {
    crate::lzf::compress(data)
}

/// Checks extra columns against the point count and PCD naming rules.
fn validate_columns(n: usize, extra: &[Column]) -> Result<(), IoError> {
    for (i, c) in extra.iter().enumerate() {
        if c.name.is_empty()
            || c.name
                .chars()
                .any(|ch| ch.is_whitespace() || ch.is_control())
        {
            return Err(IoError::invalid(
                format!("extra[{i}]"),
                format!("column name `{}` is empty or contains whitespace", c.name),
            ));
        }
        if is_padding_name(&c.name) {
            return Err(IoError::invalid(
                &c.name,
                "a column name must start with a letter or digit (others read back as padding)",
            ));
        }
        if matches!(c.name.as_str(), "x" | "y" | "z") {
            return Err(IoError::invalid(
                &c.name,
                "x, y and z are written from the points",
            ));
        }
        if extra.iter().take(i).any(|d| d.name == c.name) {
            return Err(IoError::invalid(&c.name, "column name repeated"));
        }
        if c.len() != n {
            return Err(IoError::invalid(
                &c.name,
                format!("has {} values for {n} points", c.len()),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::ColumnData;

    fn sample_points() -> Vec<DVec3> {
        vec![
            DVec3::new(0.5, -1.25, 2.0),
            DVec3::new(-3.0, 0.0, 1.0e-3),
            DVec3::new(1.0e6, -2.5e-7, 7.75),
        ]
    }

    fn all_type_columns() -> Vec<Column> {
        vec![
            Column::i8("a_i8", vec![-128, 0, 127]),
            Column::u8("a_u8", vec![0, 7, 255]),
            Column::i16("a_i16", vec![-32768, 1, 32767]),
            Column::u16("a_u16", vec![0, 2, 65535]),
            Column::i32("a_i32", vec![i32::MIN, 3, i32::MAX]),
            Column::u32("a_u32", vec![0, 4, u32::MAX]),
            Column::f32("intensity", vec![0.1, -2.5, f32::MAX]),
            Column::f64("curvature", vec![1.0 / 3.0, -1e-300, 1e300]),
        ]
    }

    fn write(points: &[DVec3], extra: &[Column], format: PcdFormat, xyz_f64: bool) -> Vec<u8> {
        let mut out = Vec::new();
        write_pcd_with(&mut out, points, extra, format, xyz_f64).unwrap();
        out
    }

    const FORMATS: [PcdFormat; 3] = [
        PcdFormat::Ascii,
        PcdFormat::Binary,
        PcdFormat::BinaryCompressed,
    ];

    fn message(bytes: &[u8]) -> String {
        read_pcd(bytes).unwrap_err().to_string()
    }

    fn unlimited_message(bytes: &[u8]) -> String {
        let limits = ReadLimits {
            max_points: usize::MAX,
        };
        read_pcd_with(bytes, &limits).unwrap_err().to_string()
    }

    #[test]
    fn round_trip_every_format_with_typed_extra_fields() {
        let points = sample_points();
        let extra = all_type_columns();
        for format in FORMATS {
            for xyz_f64 in [false, true] {
                let cloud = read_pcd(&write(&points, &extra, format, xyz_f64)).unwrap();
                let expected: Vec<DVec3> = if xyz_f64 {
                    points.clone()
                } else {
                    points.iter().map(|p| p.as_vec3().as_dvec3()).collect()
                };
                assert_eq!(cloud.points, expected, "{format:?} f64={xyz_f64}");
                assert_eq!(cloud.width, 3);
                assert_eq!(cloud.height, 1);
                assert_eq!(cloud.dropped_non_finite, 0);
                assert_eq!(cloud.viewpoint, Some(Viewpoint::default()));
                assert_eq!(cloud.fields.len(), 3 + extra.len());
                for c in &extra {
                    assert_eq!(
                        cloud.extra(&c.name).unwrap(),
                        c.to_f64_vec().as_slice(),
                        "{format:?} {}",
                        c.name
                    );
                }
            }
        }
    }

    #[test]
    fn f64_coordinates_are_exact_and_f32_are_rounded() {
        let points = vec![DVec3::new(0.1, 0.2, 0.3)];
        for format in FORMATS {
            let exact = read_pcd(&write(&points, &[], format, true)).unwrap();
            assert_eq!(exact.points, points);
            let rounded = read_pcd(&write(&points, &[], format, false)).unwrap();
            assert_eq!(
                rounded.points[0],
                DVec3::new(0.1f32 as f64, 0.2f32 as f64, 0.3f32 as f64)
            );
        }
    }

    #[test]
    fn empty_cloud_round_trips() {
        for format in FORMATS {
            let cloud = read_pcd(&write(
                &[],
                &[Column::f32("intensity", vec![])],
                format,
                false,
            ))
            .unwrap();
            assert!(cloud.is_empty());
            assert_eq!(cloud.extra("intensity"), Some(&[][..]));
        }
    }

    #[test]
    fn incompressible_data_is_stored_as_literal_runs() {
        // Pseudo-random bytes in the extra column defeat LZF; the fallback must still decode.
        let n = 50;
        let points: Vec<DVec3> = (0..n).map(|i| DVec3::new(f64::from(i), 0.0, 1.0)).collect();
        let mut state = 0x1234_5678u32;
        let noise: Vec<u32> = (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                state
            })
            .collect();
        let compressed = lzf_compress(
            &noise
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<_>>(),
        );
        assert!(!compressed.is_empty());
        let cloud = read_pcd(&write(
            &points,
            &[Column::u32("tag", noise.clone())],
            PcdFormat::BinaryCompressed,
            false,
        ))
        .unwrap();
        assert_eq!(cloud.points, points);
        let tags: Vec<f64> = noise.iter().map(|&v| f64::from(v)).collect();
        assert_eq!(cloud.extra("tag").unwrap(), tags.as_slice());
        // One byte is below LZF's minimum input for compression.
        assert_eq!(lzf::decompress(&lzf_compress(&[42]), 1).unwrap(), vec![42]);
    }

    #[test]
    fn organized_cloud_with_nan_holes() {
        let nan = DVec3::splat(f64::NAN);
        let points = vec![
            DVec3::new(0.0, 0.0, 1.0),
            nan,
            DVec3::new(2.0, 0.0, 1.0),
            DVec3::new(0.0, 1.0, f64::INFINITY),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(2.0, 1.0, 1.0),
        ];
        let intensity = Column::u16("intensity", vec![10, 11, 12, 13, 14, 15]);
        for format in FORMATS {
            let mut out = Vec::new();
            let options = PcdWriteOptions {
                format,
                organized: Some((3, 2)),
                ..PcdWriteOptions::default()
            };
            write_pcd_with_options(
                &mut out,
                &points,
                std::slice::from_ref(&intensity),
                &options,
            )
            .unwrap();
            let cloud = read_pcd(&out).unwrap();
            assert_eq!((cloud.width, cloud.height), (3, 2));
            assert_eq!(cloud.dropped_non_finite, 2);
            assert_eq!(cloud.points.len(), 4);
            assert_eq!(cloud.points[1], DVec3::new(2.0, 0.0, 1.0));
            assert_eq!(cloud.extra("intensity").unwrap(), &[10.0, 12.0, 14.0, 15.0]);
        }
    }

    #[test]
    fn organized_size_must_hold_the_points() {
        let options = PcdWriteOptions {
            organized: Some((2, 2)),
            ..PcdWriteOptions::default()
        };
        let err = write_pcd_with_options(Vec::new(), &sample_points(), &[], &options).unwrap_err();
        assert!(err.to_string().contains("organized"), "{err}");
    }

    #[test]
    fn writer_rejects_bad_columns() {
        let points = sample_points();
        let cases = [
            (Column::f32("short", vec![1.0]), "short"),
            (Column::f32("has space", vec![1.0; 3]), "whitespace"),
            (Column::f32("", vec![1.0; 3]), "empty"),
            (Column::f32("x", vec![1.0; 3]), "x"),
            (Column::f32("_", vec![1.0; 3]), "padding"),
        ];
        for (column, needle) in cases {
            let err = write_pcd(Vec::new(), &points, &[column], PcdFormat::Binary).unwrap_err();
            assert!(err.to_string().contains(needle), "{err}");
        }
        let twice = [Column::u8("a", vec![1; 3]), Column::u8("a", vec![1; 3])];
        let err = write_pcd(Vec::new(), &points, &twice, PcdFormat::Binary).unwrap_err();
        assert!(err.to_string().contains("repeated"), "{err}");
    }

    #[test]
    fn viewpoint_round_trips_and_is_normalised() {
        let viewpoint = Viewpoint {
            translation: DVec3::new(1.0, -2.0, 0.5),
            rotation: DQuat::from_rotation_z(0.3),
        };
        let mut out = Vec::new();
        let options = PcdWriteOptions {
            viewpoint: Some(viewpoint),
            ..PcdWriteOptions::default()
        };
        write_pcd_with_options(&mut out, &sample_points(), &[], &options).unwrap();
        let read = read_pcd(&out).unwrap().viewpoint.unwrap();
        assert_eq!(read.translation, viewpoint.translation);
        assert!(read.rotation.abs_diff_eq(viewpoint.rotation, 1e-15));

        let file =
            b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nVIEWPOINT 0 0 0 2 0 0 0\nDATA ascii\n";
        assert_eq!(
            read_pcd(file).unwrap().viewpoint,
            Some(Viewpoint::default())
        );
        let no_viewpoint = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nDATA ascii\n";
        assert_eq!(read_pcd(no_viewpoint).unwrap().viewpoint, None);
    }

    fn binary_file(
        header_fields: &str,
        sizes: &str,
        types: &str,
        counts: &str,
        n: usize,
        data: &[u8],
    ) -> Vec<u8> {
        let mut out = format!(
            "# .PCD v.7 - Point Cloud Data file format\nVERSION .7\nFIELDS {header_fields}\nSIZE {sizes}\nTYPE {types}\nCOUNT {counts}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA binary\n"
        )
        .into_bytes();
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn binary_with_padding_fields_and_permuted_order() {
        // Layout of tilted_support.pcd / realsense_octree.pcd: attributes, x y z, `_` padding.
        let mut data = Vec::new();
        for i in 0..2u8 {
            data.extend_from_slice(&f32::from_bits(0x00ff_8000 + u32::from(i)).to_le_bytes()); // rgb
            data.extend_from_slice(&(f32::from(i) + 0.5).to_le_bytes()); // z
            data.extend_from_slice(&[9, 9, 9, 9]); // _ COUNT 4
            data.extend_from_slice(&2.0f32.to_le_bytes()); // x
            data.extend_from_slice(&[7, 7]); // #$%&~~ padding
            data.extend_from_slice(&(-1.0f64).to_le_bytes()); // y as F8
        }
        let file = binary_file(
            "rgb z _ x #$%&~~ y",
            "4 4 1 4 2 8",
            "F F U F U F",
            "1 1 4 1 1 1",
            2,
            &data,
        );
        let cloud = read_pcd(&file).unwrap();
        assert_eq!(
            cloud.points,
            vec![DVec3::new(2.0, -1.0, 0.5), DVec3::new(2.0, -1.0, 1.5)]
        );
        assert_eq!(cloud.fields, vec!["rgb", "z", "_", "x", "#$%&~~", "y"]);
        assert_eq!(cloud.extra.len(), 1);
        assert_eq!(
            cloud.extra("rgb").unwrap(),
            &[f64::from(0x00ff_8000u32), f64::from(0x00ff_8001u32)]
        );
    }

    #[test]
    fn coordinates_of_integer_types() {
        let mut data = Vec::new();
        data.extend_from_slice(&(-3i16).to_le_bytes());
        data.extend_from_slice(&7u32.to_le_bytes());
        data.push(200u8);
        let file = binary_file("x y z", "2 4 1", "I U U", "1 1 1", 1, &data);
        assert_eq!(
            read_pcd(&file).unwrap().points,
            vec![DVec3::new(-3.0, 7.0, 200.0)]
        );
    }

    #[test]
    fn ascii_field_order_permutations() {
        let orders = [
            ["x", "y", "z", "intensity"],
            ["z", "intensity", "x", "y"],
            ["intensity", "y", "z", "x"],
        ];
        for order in orders {
            let value = |name: &str| match name {
                "x" => "1.5",
                "y" => "-2",
                "z" => "3e-1",
                _ => "42",
            };
            let row: Vec<&str> = order.iter().map(|n| value(n)).collect();
            let file = format!(
                "# comment\nVERSION 0.7\nFIELDS {}\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n{}\n\n{}\n",
                order.join(" "),
                row.join(" "),
                row.join("\t")
            );
            let cloud = read_pcd(file.as_bytes()).unwrap();
            let p = DVec3::new(1.5, -2.0, f64::from(0.3f32));
            assert_eq!(cloud.points, vec![p, p], "{order:?}");
            assert_eq!(cloud.extra("intensity").unwrap(), &[42.0, 42.0]);
        }
    }

    #[test]
    fn ascii_multi_count_fields_are_skipped() {
        let file = b"FIELDS x hist y z\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 3 1 1\nWIDTH 1\nDATA ascii\n1 9 9 9 2 3\n";
        let cloud = read_pcd(file).unwrap();
        assert_eq!(cloud.points, vec![DVec3::new(1.0, 2.0, 3.0)]);
        assert!(cloud.extra.is_empty());
    }

    /// A compressed file built by hand, column-major, the way PCL writes it (without `_`).
    fn compressed_file(with_padding_column: bool) -> Vec<u8> {
        let n = 3usize;
        let mut columns = Vec::new();
        for v in [1.0f32, 2.0, 3.0] {
            columns.extend_from_slice(&v.to_le_bytes()); // x
        }
        if with_padding_column {
            columns.extend_from_slice(&[0u8; 3]);
        }
        for v in [4.0f32, 5.0, 6.0] {
            columns.extend_from_slice(&v.to_le_bytes()); // y
        }
        for v in [7.0f64, 8.0, 9.0] {
            columns.extend_from_slice(&v.to_le_bytes()); // z
        }
        let payload = lzf_compress(&columns);
        let mut out = format!(
            "VERSION 0.7\nFIELDS x _ y z\nSIZE 4 1 4 8\nTYPE F U F F\nCOUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA binary_compressed\n"
        )
        .into_bytes();
        out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        out.extend_from_slice(&(columns.len() as u32).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    #[test]
    fn compressed_padding_with_and_without_pcl_convention() {
        for with_padding in [false, true] {
            let cloud = read_pcd(&compressed_file(with_padding)).unwrap();
            assert_eq!(
                cloud.points,
                vec![
                    DVec3::new(1.0, 4.0, 7.0),
                    DVec3::new(2.0, 5.0, 8.0),
                    DVec3::new(3.0, 6.0, 9.0)
                ]
            );
        }
    }

    // ----- hostile input -------------------------------------------------------------------

    const GOOD_HEADER: &str =
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n";

    fn with_line(line_no: usize, replacement: &str) -> Vec<u8> {
        let mut lines: Vec<&str> = GOOD_HEADER.lines().collect();
        lines[line_no - 1] = replacement;
        (lines.join("\n") + "\n").into_bytes()
    }

    #[test]
    fn good_header_reads() {
        assert_eq!(
            read_pcd(GOOD_HEADER.as_bytes()).unwrap().points,
            vec![DVec3::new(1.0, 2.0, 3.0)]
        );
    }

    #[test]
    fn points_must_equal_width_times_height() {
        let m = message(&with_line(9, "POINTS 2"));
        assert!(m.starts_with("PCD header line 9 (POINTS):"), "{m}");
        assert!(m.contains("WIDTH × HEIGHT"), "{m}");
    }

    #[test]
    fn header_value_errors_name_line_and_keyword() {
        let cases = [
            (
                3,
                "SIZE 4 4",
                "PCD header line 3 (SIZE): 2 values for 3 fields",
            ),
            (3, "SIZE 4 4 four", "PCD header line 3 (SIZE): field `z`"),
            (
                4,
                "TYPE F F Q",
                "PCD header line 4 (TYPE): field `z`: unknown type `Q`",
            ),
            (
                5,
                "COUNT 1 0 1",
                "PCD header line 5 (COUNT): field `y`: COUNT must be at least 1",
            ),
            (5, "COUNT 1 1 -1", "PCD header line 5 (COUNT)"),
            (6, "WIDTH -1", "PCD header line 6 (WIDTH)"),
            (6, "WIDTH 99999999999", "PCD header line 6 (WIDTH)"),
            (7, "HEIGHT 1 2", "PCD header line 7 (HEIGHT)"),
            (8, "VIEWPOINT 0 0 0 1 0 0", "PCD header line 8 (VIEWPOINT)"),
            (
                8,
                "VIEWPOINT 0 0 nan 1 0 0 0",
                "PCD header line 8 (VIEWPOINT)",
            ),
            (8, "VIEWPOINT 0 0 0 0 0 0 0", "zero length"),
            (1, "VERSION 0.8", "PCD header line 1 (VERSION): unsupported"),
            (
                10,
                "DATA binary_lzma",
                "PCD header line 10 (DATA): unknown data kind `binary_lzma`",
            ),
            (1, "COLOUR 1", "PCD header line 1 (COLOUR): unknown keyword"),
            (
                8,
                "WIDTH 1",
                "PCD header line 8 (WIDTH): repeated keyword (first given on line 6)",
            ),
        ];
        for (line, replacement, expected) in cases {
            let m = message(&with_line(line, replacement));
            assert!(m.contains(expected), "{replacement}: {m}");
        }
    }

    #[test]
    fn unsupported_type_size_combinations() {
        for (size, ty) in [("2", "F"), ("3", "I"), ("16", "U"), ("1", "F")] {
            let file =
                format!("FIELDS x y z\nSIZE 4 4 {size}\nTYPE F F {ty}\nWIDTH 0\nDATA ascii\n");
            let m = message(file.as_bytes());
            assert!(
                m.starts_with(&format!(
                    "PCD field `z`: unsupported TYPE {ty} with SIZE {size}"
                )),
                "{m}"
            );
        }
    }

    #[test]
    fn missing_coordinates_and_duplicates() {
        let m = message(b"FIELDS x y intensity\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nDATA ascii\n");
        assert!(m.starts_with("PCD field `z`: missing"), "{m}");
        let m = message(b"FIELDS x y z y\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 0\nDATA ascii\n");
        assert!(m.starts_with("PCD field `y`: declared twice"), "{m}");
        let m =
            message(b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 2\nWIDTH 0\nDATA ascii\n");
        assert!(m.starts_with("PCD field `z`: COUNT must be 1"), "{m}");
        let m = message(b"FIELDS\nSIZE\nTYPE\nWIDTH 0\nDATA ascii\n");
        assert!(m.contains("no field"), "{m}");
    }

    #[test]
    fn truncated_or_incomplete_header() {
        let m = message(&GOOD_HEADER.as_bytes()[..60]);
        assert!(
            m.starts_with("PCD header (DATA): the header ends inside line 6"),
            "{m}"
        );
        assert!(message(b"").contains("DATA"));
        let m = message(b"FIELDS x y z\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n");
        assert!(m.contains("missing SIZE"), "{m}");
        let m = message(b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n1 2 3\n");
        assert!(m.contains("missing WIDTH"), "{m}");
        let m = message(b"FIELDS x y \xff\nDATA ascii\n");
        assert!(m.contains("line 1") && m.contains("UTF-8"), "{m}");
    }

    #[test]
    fn huge_point_counts_fail_fast_without_allocating() {
        // 4·10⁹ points announced in a file of a few hundred bytes: refused from the sizes
        // alone (an allocation of the announced size would abort the test process).
        for kind in ["binary", "binary_compressed", "ascii"] {
            let mut file = format!(
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nHEIGHT 1\nPOINTS 4000000000\nDATA {kind}\n"
            )
            .into_bytes();
            if kind == "binary_compressed" {
                file.extend_from_slice(&16u32.to_le_bytes());
                file.extend_from_slice(&u32::MAX.to_le_bytes());
                file.extend_from_slice(&[0u8; 16]);
            } else {
                file.extend_from_slice(b"1 2 3\n");
            }
            // The default point budget refuses it from the header ...
            let m = message(&file);
            assert!(
                m.starts_with("PCD POINTS: 4000000000 exceeds the budget"),
                "{m}"
            );
            // ... and without a budget the byte count does.
            let m = unlimited_message(&file);
            assert!(m.starts_with(&format!("PCD data ({kind})")), "{m}");
        }
        // Organized: WIDTH × HEIGHT overflowing u32.
        let file = b"FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 4294967295\nHEIGHT 4294967295\nDATA binary\n";
        assert!(message(file).contains("exceeds the budget"));
        assert!(unlimited_message(file).contains("PCD data (binary)"));
    }

    #[test]
    fn truncated_data() {
        let points = sample_points();
        let binary = write(&points, &[], PcdFormat::Binary, false);
        let m = message(&binary[..binary.len() - 1]);
        assert!(
            m.starts_with(
                "PCD data (binary): truncated: 3 points × 12 bytes = 36 bytes needed, 35 present"
            ),
            "{m}"
        );

        let ascii = write(&points, &[], PcdFormat::Ascii, false);
        let cut = ascii.len() - 10;
        let m = message(&ascii[..cut]);
        assert!(m.starts_with("PCD data (ascii)"), "{m}");

        let compressed = write(&points, &[], PcdFormat::BinaryCompressed, false);
        let m = message(&compressed[..compressed.len() - 1]);
        assert!(m.contains("truncated: compressed_size"), "{m}");
        let header_end = compressed.len() - (compressed.len() - find_data(&compressed));
        let m = message(&compressed[..header_end + 5]);
        assert!(m.contains("8-byte size header"), "{m}");
    }

    fn find_data(file: &[u8]) -> usize {
        parse_header(file).unwrap().data_start
    }

    #[test]
    fn ascii_value_errors_name_line_and_field() {
        let file = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n1 2 3\n1 two 3\n";
        assert_eq!(
            message(file),
            "PCD data (ascii): line 7, field `y`: `two` is not a valid F4 value"
        );
        let file = b"FIELDS x y z n\nSIZE 4 4 4 1\nTYPE F F F U\nWIDTH 1\nDATA ascii\n1 2 3 256\n";
        assert!(message(file).contains("field `n`: `256` is not a valid U1 value"));
        let file = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2\n";
        assert!(message(file).contains("line 6: 2 values, expected 3"));
        let file = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3 4\n";
        assert!(message(file).contains("line 6: more than the 3 values"));
    }

    fn compressed_with_sizes(compressed: u32, uncompressed: u32, payload: &[u8]) -> Vec<u8> {
        let mut file = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n".to_vec();
        file.extend_from_slice(&compressed.to_le_bytes());
        file.extend_from_slice(&uncompressed.to_le_bytes());
        file.extend_from_slice(payload);
        file
    }

    #[test]
    fn compressed_size_mismatch_and_corruption() {
        let columns = [0u8; 24];
        let payload = lzf_compress(&columns);
        let good = compressed_with_sizes(payload.len() as u32, 24, &payload);
        assert_eq!(read_pcd(&good).unwrap().points.len(), 2);

        let m = message(&compressed_with_sizes(payload.len() as u32, 28, &payload));
        assert!(
            m.contains("uncompressed_size 28 does not match POINTS 2 × point size (24)"),
            "{m}"
        );

        // A payload that decompresses to fewer bytes than announced.
        let short = lzf_compress(&columns[..20]);
        let m = message(&compressed_with_sizes(short.len() as u32, 24, &short));
        assert!(m.contains("decompresses to 20 bytes"), "{m}");

        // A back reference before the start of the output.
        let corrupt = [0xe0u8, 0x10, 0x05];
        let m = message(&compressed_with_sizes(3, 24, &corrupt));
        assert!(m.contains("corrupt LZF payload"), "{m}");

        // Declared expansion beyond what LZF can do.
        let mut file = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA binary_compressed\n".to_vec();
        file.extend_from_slice(&4u32.to_le_bytes());
        file.extend_from_slice(&12000u32.to_le_bytes());
        file.extend_from_slice(&[0u8; 4]);
        let m = message(&file);
        assert!(m.contains("impossible for 4 LZF bytes"), "{m}");
    }

    #[test]
    fn file_errors_name_the_path() {
        let path = Path::new("/nonexistent/dir/cloud.pcd");
        let err = read_pcd_file(path).unwrap_err();
        assert_eq!(err.path(), Some(path));
        assert!(
            err.to_string()
                .starts_with("`/nonexistent/dir/cloud.pcd`: I/O error"),
            "{err}"
        );
        assert!(matches!(err.root(), IoError::Io(_)));
    }

    #[test]
    fn column_data_accessors() {
        let c = Column::new("v", ColumnData::I16(vec![-1, 2]));
        assert_eq!(c.to_f64_vec(), vec![-1.0, 2.0]);
        assert!(!c.is_empty());
    }
}
