//! PLY reader and writer (the vertex element, as a table of typed columns).
//!
//! The reader handles `ascii`, `binary_little_endian` and `binary_big_endian`, classic and
//! sized type names, and skips every other element (faces, edges, …) and list property
//! correctly. Binary reading stops after the vertex element; ASCII data is read one row per
//! line to the end, and a row with too many values or rows beyond the counts are errors.

use std::io::Write;
use std::path::Path;

use glam::DVec3;

use crate::column::{decode_count, ColumnData};
use crate::{Column, IoError, PointCloud, ReadLimits, ScalarType, WithPath};

/// Encoding of the data section a PLY writer produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyFormat {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    #[default]
    BinaryLittleEndian,
}

/// The vertex element of a PLY file: one column per scalar property.
///
/// ```rust
/// use gtd_io::{read_ply, write_ply, Column, PlyFormat, PlyTable};
/// let table = PlyTable {
///     columns: vec![
///         Column::f32("x", vec![0.0, 1.0]),
///         Column::f32("y", vec![0.0, 0.5]),
///         Column::f32("z", vec![2.0, 2.5]),
///         Column::u8("red", vec![255, 0]),
///     ],
///     comments: vec!["made by gtd".into()],
/// };
/// let mut file = Vec::new();
/// write_ply(&mut file, &table, PlyFormat::BinaryLittleEndian)?;
/// let back = read_ply(&file)?;
/// assert_eq!(back, table);
/// assert_eq!(back.column("red").and_then(|c| c.get_f64(0)), Some(255.0));
/// # Ok::<(), gtd_io::IoError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlyTable {
    /// Scalar vertex properties in file order, all of the same length.
    pub columns: Vec<Column>,
    /// `comment` lines of the header, without the keyword.
    pub comments: Vec<String>,
}

impl PlyTable {
    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }
    /// Number of vertices (length of the first column; 0 without columns).
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Column::len)
    }
    /// Whether there is no vertex.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

// ---------------------------------------------------------------------------------------------
// Header

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    LittleEndian,
    BigEndian,
}

#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, ty: ScalarType },
    List { count: ScalarType, item: ScalarType },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

impl Element {
    /// Bytes of one row if it has no list property.
    fn fixed_row_size(&self) -> Option<usize> {
        self.properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => Some(ty.size()),
                Property::List { .. } => None,
            })
            .sum()
    }

    /// Fewest bytes a binary row can take (a list with zero items still stores its count).
    fn min_row_size(&self) -> usize {
        self.properties
            .iter()
            .map(|p| match p {
                Property::Scalar { ty, .. } => ty.size(),
                Property::List { count, .. } => count.size(),
            })
            .sum()
    }
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    comments: Vec<String>,
    data_start: usize,
}

fn header_err(line: usize, message: impl Into<String>) -> IoError {
    IoError::PlyHeader {
        line,
        message: message.into(),
    }
}

fn data_err(element: &str, message: impl Into<String>) -> IoError {
    IoError::PlyData {
        element: element.to_string(),
        message: message.into(),
    }
}

/// Whether `bytes` starts with the PLY magic line.
pub(crate) fn looks_like_ply(bytes: &[u8]) -> bool {
    let bytes = crate::strip_bom(bytes);
    bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n")
}

fn parse_type(line: usize, name: &str) -> Result<ScalarType, IoError> {
    ScalarType::from_ply_name(name).ok_or_else(|| {
        header_err(
            line,
            format!("unknown property type `{name}` (expected char/int8, uchar/uint8, short/int16, ushort/uint16, int/int32, uint/uint32, float/float32, double/float64)"),
        )
    })
}

fn parse_header(bytes: &[u8]) -> Result<Header, IoError> {
    if !looks_like_ply(bytes) {
        return Err(header_err(1, "missing the `ply` magic line"));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    // Sets, not scans: 10⁵ `element` or `property` lines must not take 10¹⁰ comparisons.
    let mut element_names: std::collections::HashSet<String> = std::collections::HashSet::new();
    let mut property_names: std::collections::HashSet<String> = std::collections::HashSet::new();
    let mut comments = Vec::new();
    let mut pos = 0usize;
    let mut line_no = 0usize;
    loop {
        let rest = bytes.get(pos..).unwrap_or_default();
        if rest.is_empty() {
            return Err(IoError::PlyHeaderIncomplete {
                message: format!(
                    "ends after {line_no} lines without `end_header` (truncated header?)"
                ),
            });
        }
        let (line, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (rest.get(..n).unwrap_or_default(), pos + n + 1),
            None => (rest, bytes.len()),
        };
        pos = next;
        line_no += 1;
        let text = std::str::from_utf8(line).map_err(|_| {
            header_err(line_no, "not UTF-8 text (binary data before `end_header`?)")
        })?;
        let text = text.strip_suffix('\r').unwrap_or(text);
        let mut tokens = text.split_whitespace();
        let keyword = tokens.next().unwrap_or("");
        match keyword {
            "ply" if line_no == 1 => {}
            "" => {}
            "comment" => {
                let rest = text.trim_start().strip_prefix("comment").unwrap_or("");
                comments.push(rest.strip_prefix(' ').unwrap_or(rest).to_string());
            }
            "obj_info" => {}
            "format" => {
                if encoding.is_some() {
                    return Err(header_err(line_no, "repeated `format` line"));
                }
                let kind = tokens.next().unwrap_or("");
                let version = tokens.next().unwrap_or("");
                encoding = Some(match kind {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::LittleEndian,
                    "binary_big_endian" => Encoding::BigEndian,
                    _ => {
                        return Err(header_err(
                            line_no,
                            format!("unknown format `{kind}` (expected ascii, binary_little_endian or binary_big_endian)"),
                        ))
                    }
                });
                if !matches!(version, "1.0" | "1") {
                    return Err(header_err(
                        line_no,
                        format!("unsupported version `{version}` (expected 1.0)"),
                    ));
                }
            }
            "element" => {
                let (Some(name), Some(count), None) = (tokens.next(), tokens.next(), tokens.next())
                else {
                    return Err(header_err(line_no, "expected `element <name> <count>`"));
                };
                let count = count
                    .parse::<u64>()
                    .ok()
                    .and_then(|c| usize::try_from(c).ok())
                    .ok_or_else(|| {
                        header_err(
                            line_no,
                            format!("element `{name}`: `{count}` is not a count"),
                        )
                    })?;
                if !element_names.insert(name.to_string()) {
                    return Err(header_err(
                        line_no,
                        format!("element `{name}` declared twice"),
                    ));
                }
                property_names.clear();
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            "property" => {
                let element = elements
                    .last_mut()
                    .ok_or_else(|| header_err(line_no, "`property` before any `element`"))?;
                let first = tokens.next().unwrap_or("");
                let property = if first == "list" {
                    let (Some(count), Some(item), Some(_name), None) =
                        (tokens.next(), tokens.next(), tokens.next(), tokens.next())
                    else {
                        return Err(header_err(
                            line_no,
                            "expected `property list <count type> <item type> <name>`",
                        ));
                    };
                    let count = parse_type(line_no, count)?;
                    if !count.is_integer() {
                        return Err(header_err(
                            line_no,
                            "a list count type must be an integer type",
                        ));
                    }
                    Property::List {
                        count,
                        item: parse_type(line_no, item)?,
                    }
                } else {
                    let (Some(name), None) = (tokens.next(), tokens.next()) else {
                        return Err(header_err(line_no, "expected `property <type> <name>`"));
                    };
                    if !property_names.insert(name.to_string()) {
                        return Err(header_err(
                            line_no,
                            format!(
                                "property `{name}` declared twice in element `{}`",
                                element.name
                            ),
                        ));
                    }
                    Property::Scalar {
                        name: name.to_string(),
                        ty: parse_type(line_no, first)?,
                    }
                };
                element.properties.push(property);
            }
            "end_header" => break,
            other => return Err(header_err(line_no, format!("unknown keyword `{other}`"))),
        }
    }
    let encoding = encoding.ok_or_else(|| IoError::PlyHeaderIncomplete {
        message: "missing `format` line".into(),
    })?;
    Ok(Header {
        encoding,
        elements,
        comments,
        data_start: pos,
    })
}

// ---------------------------------------------------------------------------------------------
// Data

/// Reads the vertex element of a PLY file held in memory.
///
/// Scalar vertex properties become typed columns in file order; list properties of the
/// vertex element and all other elements are skipped. A vertex count the data cannot hold is
/// refused before anything is allocated.
pub fn read_ply(bytes: &[u8]) -> Result<PlyTable, IoError> {
    read_ply_with(bytes, &ReadLimits::default())
}

/// [`read_ply`] with explicit limits: a vertex count above `limits.max_points` is refused from
/// the header, before any decoding or allocation.
///
/// # Errors
/// [`IoError::OverBudget`], or any error of [`read_ply`].
pub fn read_ply_with(bytes: &[u8], limits: &ReadLimits) -> Result<PlyTable, IoError> {
    let bytes = crate::strip_bom(bytes);
    let header = parse_header(bytes)?;
    let data = bytes.get(header.data_start..).unwrap_or_default();
    let vertex_index = header
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| IoError::PlyHeaderIncomplete {
            message: "no `vertex` element".into(),
        })?;
    if let Some(vertex) = header.elements.get(vertex_index) {
        limits.check_points("PLY element vertex", vertex.count as u64)?;
    }
    let columns = match header.encoding {
        Encoding::Ascii => read_ascii(&header.elements, vertex_index, data)?,
        Encoding::LittleEndian => read_binary(&header.elements, vertex_index, data, false)?,
        Encoding::BigEndian => read_binary(&header.elements, vertex_index, data, true)?,
    };
    Ok(PlyTable {
        columns,
        comments: header.comments,
    })
}

fn empty_columns(element: &Element, capacity: usize) -> Vec<Column> {
    element
        .properties
        .iter()
        .filter_map(|p| match p {
            Property::Scalar { name, ty } => Some(Column::new(
                name.clone(),
                ColumnData::with_capacity(*ty, capacity),
            )),
            Property::List { .. } => None,
        })
        .collect()
}

fn read_binary(
    elements: &[Element],
    vertex_index: usize,
    data: &[u8],
    big_endian: bool,
) -> Result<Vec<Column>, IoError> {
    let mut pos = 0usize;
    for (index, element) in elements.iter().enumerate() {
        let is_vertex = index == vertex_index;
        let remaining = data.len().saturating_sub(pos);
        let min_row = element.min_row_size();
        if min_row == 0 {
            // No property: rows occupy no byte, whatever their count.
            if is_vertex {
                return Ok(Vec::new());
            }
            continue;
        }
        let min_needed = element.count.checked_mul(min_row);
        if min_needed.map_or(true, |n| n > remaining) {
            return Err(data_err(
                &element.name,
                format!(
                    "truncated: {} rows of at least {min_row} bytes need {} bytes, {remaining} present",
                    element.count,
                    min_needed.map_or("more than usize".to_string(), |n| n.to_string())
                ),
            ));
        }
        if !is_vertex {
            if let Some(row) = element.fixed_row_size() {
                pos += element.count * row; // Checked above: fixed rows are exactly min_row.
                continue;
            }
        }
        // Capacity bounded by the check above.
        let mut columns = if is_vertex {
            empty_columns(element, element.count)
        } else {
            Vec::new()
        };
        for row in 0..element.count {
            let mut scalar = 0usize;
            for property in &element.properties {
                match property {
                    Property::Scalar { name, ty } => {
                        let bytes = data.get(pos..pos + ty.size()).ok_or_else(|| {
                            data_err(
                                &element.name,
                                format!("truncated in row {row}, property `{name}`"),
                            )
                        })?;
                        if is_vertex {
                            if let Some(c) = columns.get_mut(scalar) {
                                c.data.push_bytes(bytes, big_endian);
                            }
                        }
                        scalar += 1;
                        pos += ty.size();
                    }
                    Property::List { count, item } => {
                        let n = data
                            .get(pos..)
                            .and_then(|b| decode_count(*count, b, big_endian))
                            .ok_or_else(|| {
                                data_err(
                                    &element.name,
                                    format!("row {row}: list count truncated or negative"),
                                )
                            })?;
                        pos += count.size();
                        let skip = usize::try_from(n)
                            .ok()
                            .and_then(|n| n.checked_mul(item.size()))
                            .filter(|&s| s <= data.len().saturating_sub(pos))
                            .ok_or_else(|| data_err(&element.name, format!("row {row}: list of {n} items runs past the end of the data")))?;
                        pos += skip;
                    }
                }
            }
        }
        if is_vertex {
            return Ok(columns);
        }
    }
    Ok(Vec::new())
}

/// ASCII data is line-based: one row per line. A row with more values than its properties
/// declare is refused (it would shift every later value), and so is any row beyond the
/// declared counts.
fn read_ascii(
    elements: &[Element],
    vertex_index: usize,
    data: &[u8],
) -> Result<Vec<Column>, IoError> {
    let text = std::str::from_utf8(data).map_err(|e| {
        data_err(
            elements.first().map_or("?", |e| e.name.as_str()),
            format!("ascii data is not UTF-8 text (byte {})", e.valid_up_to()),
        )
    })?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let mut vertex_columns = Vec::new();
    for (index, element) in elements.iter().enumerate() {
        let is_vertex = index == vertex_index;
        if element.properties.is_empty() {
            continue;
        }
        // Every row takes at least two bytes (a value and a line break), so this bounds the
        // allocation by the input size.
        let capacity = element.count.min(data.len() / 2 + 1);
        let mut columns = if is_vertex {
            empty_columns(element, capacity)
        } else {
            Vec::new()
        };
        for row in 0..element.count {
            let line = lines.next().ok_or_else(|| {
                data_err(
                    &element.name,
                    format!("truncated: {row} of {} rows present", element.count),
                )
            })?;
            let mut tokens = line.split_ascii_whitespace();
            let mut scalar = 0usize;
            let mut expected = 0usize;
            for property in &element.properties {
                let mut next = |what: &str, expected: usize| {
                    tokens.next().ok_or_else(|| {
                        data_err(
                            &element.name,
                            format!("row {row}: {what} missing (the row has fewer than {expected} values)"),
                        )
                    })
                };
                match property {
                    Property::Scalar { name, ty } => {
                        expected += 1;
                        let token = next(&format!("property `{name}`"), expected)?;
                        if is_vertex {
                            if let Some(c) = columns.get_mut(scalar) {
                                if !c.data.push_ascii_token(token) {
                                    return Err(data_err(
                                        &element.name,
                                        format!("row {row}, property `{name}`: `{token}` is not a valid {}", ty.ply_name()),
                                    ));
                                }
                            }
                        }
                        scalar += 1;
                    }
                    Property::List { count, .. } => {
                        expected += 1;
                        let token = next("the list count", expected)?;
                        let n: u64 = token.parse().map_err(|_| {
                            data_err(
                                &element.name,
                                format!(
                                    "row {row}: list count `{token}` is not a non-negative {}",
                                    count.ply_name()
                                ),
                            )
                        })?;
                        for _ in 0..n {
                            expected += 1;
                            next("a list item", expected)?;
                        }
                    }
                }
            }
            let extra = tokens.count();
            if extra > 0 {
                return Err(data_err(
                    &element.name,
                    format!(
                        "row {row}: {} values, the properties declare {expected} (one row per line)",
                        expected + extra
                    ),
                ));
            }
        }
        if is_vertex {
            vertex_columns = columns;
        }
    }
    if lines.next().is_some() {
        let counts: Vec<String> = elements
            .iter()
            .map(|e| format!("{} {}", e.name, e.count))
            .collect();
        return Err(data_err(
            elements.last().map_or("?", |e| e.name.as_str()),
            format!("more rows than the header declares ({})", counts.join(", ")),
        ));
    }
    Ok(vertex_columns)
}

/// Reads a PLY file held in memory as a point cloud.
///
/// x, y, z may have any numeric type. Vertices with a non-finite coordinate are dropped and
/// counted. The other scalar properties become [`PointCloud::extra`] columns; when `red`,
/// `green` and `blue` are `uchar` and there is no `rgb` property, a packed `rgb` column
/// (`0xRRGGBB` as a number) is added too, matching what the PCD reader gives.
///
/// ```rust
/// let file = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
///              property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
///              element face 1\nproperty list uchar int vertex_indices\nend_header\n\
///              1 2 3 255 0 0\nnan 0 0 0 0 0\n3 0 1 1\n";
/// let cloud = gtd_io::read_ply_cloud(file)?;
/// assert_eq!(cloud.points, vec![glam::DVec3::new(1.0, 2.0, 3.0)]);
/// assert_eq!(cloud.dropped_non_finite, 1);
/// assert_eq!(cloud.extra("rgb"), Some(&[f64::from(0xff0000u32)][..]));
/// # Ok::<(), gtd_io::IoError>(())
/// ```
pub fn read_ply_cloud(bytes: &[u8]) -> Result<PointCloud, IoError> {
    read_ply_cloud_with(bytes, &ReadLimits::default())
}

/// [`read_ply_cloud`] with explicit limits (see [`read_ply_with`]).
///
/// # Errors
/// As [`read_ply_with`], plus missing x, y or z.
pub fn read_ply_cloud_with(bytes: &[u8], limits: &ReadLimits) -> Result<PointCloud, IoError> {
    let table = read_ply_with(bytes, limits)?;
    table_to_cloud(&table)
}

fn table_to_cloud(table: &PlyTable) -> Result<PointCloud, IoError> {
    let axis = |name: &str| {
        table.column(name).ok_or_else(|| IoError::PlyProperty {
            property: name.into(),
            message: "missing (the vertex element must have x, y and z)".into(),
        })
    };
    let (x, y, z) = (axis("x")?, axis("y")?, axis("z")?);
    let f32_coordinates = [x, y, z].iter().any(|c| c.scalar_type() == ScalarType::F32);
    let n = table.len();
    let width = u32::try_from(n).map_err(|_| IoError::PlyData {
        element: "vertex".into(),
        message: format!("{n} vertices exceed the u32 cloud width"),
    })?;
    let keep: Vec<bool> = (0..n)
        .map(|i| {
            let p = [x.get_f64(i), y.get_f64(i), z.get_f64(i)];
            p.iter().all(|v| v.is_some_and(f64::is_finite))
        })
        .collect();
    let points: Vec<DVec3> = (0..n)
        .filter(|&i| keep.get(i).copied().unwrap_or(false))
        .map(|i| {
            DVec3::new(
                x.get_f64(i).unwrap_or_default(),
                y.get_f64(i).unwrap_or_default(),
                z.get_f64(i).unwrap_or_default(),
            )
        })
        .collect();
    let kept = |c: &Column| -> Vec<f64> {
        (0..n)
            .filter(|&i| keep.get(i).copied().unwrap_or(false))
            .map(|i| c.get_f64(i).unwrap_or(f64::NAN))
            .collect()
    };
    let mut extra: Vec<(String, Vec<f64>)> = table
        .columns
        .iter()
        .filter(|c| !matches!(c.name.as_str(), "x" | "y" | "z"))
        .map(|c| (c.name.clone(), kept(c)))
        .collect();
    if table.column("rgb").is_none() {
        if let (Some(r), Some(g), Some(b)) = (
            table.column("red"),
            table.column("green"),
            table.column("blue"),
        ) {
            if [r, g, b].iter().all(|c| c.scalar_type() == ScalarType::U8) {
                let (r, g, b) = (kept(r), kept(g), kept(b));
                let packed = r
                    .iter()
                    .zip(&g)
                    .zip(&b)
                    .map(|((r, g), b)| r * 65536.0 + g * 256.0 + b)
                    .collect();
                extra.push(("rgb".into(), packed));
            }
        }
    }
    Ok(PointCloud {
        dropped_non_finite: n - points.len(),
        points,
        width,
        height: 1,
        viewpoint: None,
        fields: table.columns.iter().map(|c| c.name.clone()).collect(),
        extra,
        f32_coordinates,
    })
}

/// Reads a PLY file as a point cloud (a regular file only, see [`crate::read_regular_file`]);
/// errors name the file.
pub fn read_ply_file(path: &Path) -> Result<PointCloud, IoError> {
    let bytes = crate::read_regular_file(path)?;
    read_ply_cloud(&bytes).with_path(path)
}

/// Writes `table` as the vertex element of a PLY file.
///
/// Fails with [`IoError::InvalidArgument`] when the columns differ in length, a column name is
/// empty, contains whitespace or repeats, or a comment contains a line break.
pub fn write_ply<W: Write>(mut w: W, table: &PlyTable, format: PlyFormat) -> Result<(), IoError> {
    let n = table.len();
    for (i, c) in table.columns.iter().enumerate() {
        if c.name.is_empty()
            || c.name
                .chars()
                .any(|ch| ch.is_whitespace() || ch.is_control())
        {
            return Err(IoError::invalid(
                format!("columns[{i}]"),
                format!("column name `{}` is empty or contains whitespace", c.name),
            ));
        }
        if table.columns.iter().take(i).any(|d| d.name == c.name) {
            return Err(IoError::invalid(&c.name, "column name repeated"));
        }
        if c.len() != n {
            let first = table.columns.first().map_or("", |f| f.name.as_str());
            return Err(IoError::invalid(
                &c.name,
                format!("has {} values, column `{first}` has {n}", c.len()),
            ));
        }
    }
    let mut header = String::from("ply\n");
    header.push_str(match format {
        PlyFormat::Ascii => "format ascii 1.0\n",
        PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
    });
    for (i, comment) in table.comments.iter().enumerate() {
        if comment.contains(['\n', '\r']) {
            return Err(IoError::invalid(
                format!("comments[{i}]"),
                "contains a line break",
            ));
        }
        header.push_str("comment ");
        header.push_str(comment);
        header.push('\n');
    }
    header.push_str(&format!("element vertex {n}\n"));
    for c in &table.columns {
        header.push_str(&format!(
            "property {} {}\n",
            c.scalar_type().ply_name(),
            c.name
        ));
    }
    header.push_str("end_header\n");
    w.write_all(header.as_bytes())?;
    match format {
        PlyFormat::Ascii => {
            let mut line = String::new();
            for i in 0..n {
                line.clear();
                for (k, c) in table.columns.iter().enumerate() {
                    if k > 0 {
                        line.push(' ');
                    }
                    c.data.push_ascii(i, &mut line);
                }
                line.push('\n');
                w.write_all(line.as_bytes())?;
            }
        }
        PlyFormat::BinaryLittleEndian => {
            let mut buf = Vec::new();
            for i in 0..n {
                for c in &table.columns {
                    c.data.push_le_bytes(i, &mut buf);
                }
                if buf.len() >= 1 << 16 {
                    w.write_all(&buf)?;
                    buf.clear();
                }
            }
            w.write_all(&buf)?;
        }
    }
    w.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn all_types_table() -> PlyTable {
        PlyTable {
            columns: vec![
                Column::f32("x", vec![0.5, -1.0, 3.25]),
                Column::f64("y", vec![0.1, 1e-300, -1e300]),
                Column::f32("z", vec![f32::MIN_POSITIVE, 0.0, f32::MAX]),
                Column::i8("c", vec![-128, 0, 127]),
                Column::u8("red", vec![0, 128, 255]),
                Column::i16("s", vec![i16::MIN, 1, i16::MAX]),
                Column::u16("us", vec![0, 2, u16::MAX]),
                Column::i32("i", vec![i32::MIN, 3, i32::MAX]),
                Column::u32("ui", vec![0, 4, u32::MAX]),
            ],
            comments: vec!["first".into(), "".into(), "  spaced  words".into()],
        }
    }

    fn write(table: &PlyTable, format: PlyFormat) -> Vec<u8> {
        let mut out = Vec::new();
        write_ply(&mut out, table, format).unwrap();
        out
    }

    fn message(bytes: &[u8]) -> String {
        read_ply(bytes).unwrap_err().to_string()
    }

    fn unlimited_message(bytes: &[u8]) -> String {
        let limits = ReadLimits {
            max_points: usize::MAX,
        };
        read_ply_with(bytes, &limits).unwrap_err().to_string()
    }

    #[test]
    fn round_trip_both_formats_all_types() {
        let table = all_types_table();
        for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            assert_eq!(
                read_ply(&write(&table, format)).unwrap(),
                table,
                "{format:?}"
            );
        }
    }

    #[test]
    fn empty_table_round_trips() {
        let table = PlyTable {
            columns: vec![Column::f32("x", vec![])],
            comments: vec![],
        };
        for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            assert_eq!(read_ply(&write(&table, format)).unwrap(), table);
        }
    }

    /// A big-endian file with a face element before the vertices and one after, sized type
    /// names and a list property inside the vertex element.
    #[test]
    fn big_endian_with_other_elements_and_lists() {
        let mut file = b"ply\r\nformat binary_big_endian 1.0\r\ncomment be\r\nobj_info scanner\r\n\
element face 2\r\nproperty list uint8 int32 vertex_indices\r\nproperty uchar flags\r\n\
element vertex 2\r\nproperty float32 x\r\nproperty list uchar float32 junk\r\nproperty float64 y\r\nproperty int16 z\r\n\
element edge 1\r\nproperty int vertex1\r\nend_header\r\n"
            .to_vec();
        // Faces: 3 indices + flags, then 0 indices + flags.
        file.push(3);
        for i in [0i32, 1, 2] {
            file.extend_from_slice(&i.to_be_bytes());
        }
        file.push(9);
        file.push(0);
        file.push(9);
        for (x, junk, y, z) in [(1.5f32, 2u8, -2.0f64, 7i16), (3.0, 0, 4.0, -8)] {
            file.extend_from_slice(&x.to_be_bytes());
            file.push(junk);
            for _ in 0..junk {
                file.extend_from_slice(&1.0f32.to_be_bytes());
            }
            file.extend_from_slice(&y.to_be_bytes());
            file.extend_from_slice(&z.to_be_bytes());
        }
        file.extend_from_slice(&5i32.to_be_bytes());
        let table = read_ply(&file).unwrap();
        assert_eq!(table.comments, vec!["be"]);
        assert_eq!(
            table.column("x").unwrap().data,
            ColumnData::F32(vec![1.5, 3.0])
        );
        assert_eq!(
            table.column("y").unwrap().data,
            ColumnData::F64(vec![-2.0, 4.0])
        );
        assert_eq!(
            table.column("z").unwrap().data,
            ColumnData::I16(vec![7, -8])
        );
        let cloud = read_ply_cloud(&file).unwrap();
        assert_eq!(
            cloud.points,
            vec![DVec3::new(1.5, -2.0, 7.0), DVec3::new(3.0, 4.0, -8.0)]
        );
        assert_eq!(cloud.fields, vec!["x", "y", "z"]);
    }

    #[test]
    fn ascii_with_faces_before_vertices() {
        let file = b"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n\
element vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\nend_header\n\
4 0 1 2 3\n1 2 3 0.5\n4 5 6 -1\n";
        let cloud = read_ply_cloud(file).unwrap();
        assert_eq!(
            cloud.points,
            vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0)]
        );
        assert_eq!(cloud.extra("intensity").unwrap(), &[0.5, -1.0]);
        assert_eq!((cloud.width, cloud.height), (2, 1));
    }

    #[test]
    fn cloud_packs_rgb_and_drops_non_finite() {
        let table = PlyTable {
            columns: vec![
                Column::f32("x", vec![0.0, f32::NAN, 1.0]),
                Column::f32("y", vec![0.0; 3]),
                Column::f32("z", vec![0.0, 0.0, f32::INFINITY]),
                Column::u8("red", vec![1, 2, 3]),
                Column::u8("green", vec![4, 5, 6]),
                Column::u8("blue", vec![7, 8, 9]),
            ],
            comments: vec![],
        };
        let cloud = read_ply_cloud(&write(&table, PlyFormat::BinaryLittleEndian)).unwrap();
        assert_eq!(cloud.points, vec![DVec3::ZERO]);
        assert_eq!(cloud.dropped_non_finite, 2);
        assert_eq!(cloud.extra("red").unwrap(), &[1.0]);
        assert_eq!(cloud.extra("rgb").unwrap(), &[f64::from(0x01_04_07u32)]);
    }

    #[test]
    fn writer_rejects_unequal_columns_and_bad_names() {
        let mut table = all_types_table();
        table.columns[3] = Column::i8("c", vec![1]);
        let err = write_ply(Vec::new(), &table, PlyFormat::Ascii)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "invalid argument `c`: has 1 values, column `x` has 3");
        let mut table = all_types_table();
        table.columns[3].name = "two words".into();
        assert!(write_ply(Vec::new(), &table, PlyFormat::Ascii).is_err());
        let mut table = all_types_table();
        table.columns[3].name = "x".into();
        assert!(write_ply(Vec::new(), &table, PlyFormat::Ascii)
            .unwrap_err()
            .to_string()
            .contains("repeated"));
        let mut table = all_types_table();
        table.comments.push("a\nb".into());
        assert!(write_ply(Vec::new(), &table, PlyFormat::Ascii)
            .unwrap_err()
            .to_string()
            .contains("comments[3]"));
    }

    #[test]
    fn missing_coordinate_is_named() {
        let table = PlyTable {
            columns: vec![Column::f32("x", vec![1.0]), Column::f32("y", vec![1.0])],
            comments: vec![],
        };
        let err = read_ply_cloud(&write(&table, PlyFormat::Ascii))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("PLY vertex property `z`: missing"), "{err}");
    }

    const HEADER: &str = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n";

    #[test]
    fn header_errors_name_the_line() {
        let cases = [
            ("plx\n", "PLY header line 1: missing the `ply` magic line"),
            ("ply\nformat binary_middle_endian 1.0\nend_header\n", "PLY header line 2: unknown format"),
            ("ply\nformat ascii 2.0\nend_header\n", "PLY header line 2: unsupported version"),
            ("ply\nformat ascii 1.0\nproperty float x\nend_header\n", "PLY header line 3: `property` before any `element`"),
            ("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n", "PLY header line 3: element `vertex`"),
            ("ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n", "PLY header line 4: unknown property type `half`"),
            ("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n", "PLY header line 4: a list count type"),
            ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n", "PLY header line 5: property `x` declared twice"),
            ("ply\nformat ascii 1.0\nbogus\nend_header\n", "PLY header line 3: unknown keyword `bogus`"),
            ("ply\nformat ascii 1.0\nelement vertex 1\n", "PLY header: ends after 3 lines without `end_header`"),
            ("ply\nelement vertex 0\nend_header\n", "PLY header: missing `format` line"),
            ("ply\nformat ascii 1.0\nelement face 0\nend_header\n", "PLY header: no `vertex` element"),
        ];
        for (file, expected) in cases {
            let m = message(file.as_bytes());
            assert!(m.starts_with(expected), "{file:?}: {m}");
        }
    }

    #[test]
    fn huge_vertex_count_fails_before_allocating() {
        for count in ["4000000000", "18446744073709551615"] {
            let file = HEADER.replace("vertex 2", &format!("vertex {count}"));
            let m = message(file.as_bytes());
            assert!(m.contains("exceeds the budget"), "{m}");
            let m = unlimited_message(file.as_bytes());
            assert!(
                m.starts_with("PLY data (element `vertex`): truncated"),
                "{m}"
            );
            let ascii = file.replace("binary_little_endian", "ascii") + "1 2 3\n";
            let m = unlimited_message(ascii.as_bytes());
            assert!(
                m.starts_with("PLY data (element `vertex`): truncated"),
                "{m}"
            );
        }
        // A face element with an absurd count ahead of the vertices.
        let file = "ply\nformat binary_little_endian 1.0\nelement face 4000000000\nproperty list uchar int v\nelement vertex 0\nproperty float x\nend_header\n";
        assert!(message(file.as_bytes()).starts_with("PLY data (element `face`): truncated"));
        // Elements without properties occupy no byte, whatever their count.
        let file = "ply\nformat binary_little_endian 1.0\nelement nothing 18446744073709551615\nelement vertex 0\nproperty float x\nend_header\n";
        assert!(read_ply(file.as_bytes()).unwrap().is_empty());
    }

    #[test]
    fn truncated_and_malformed_data() {
        let mut file = HEADER.as_bytes().to_vec();
        file.extend_from_slice(&[0u8; 23]);
        assert!(message(&file).contains("24 bytes, 23 present"));

        let list = "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty list uchar int v\nproperty float x\nend_header\n";
        let mut file = list.as_bytes().to_vec();
        file.extend_from_slice(&[200, 0, 0, 0, 0, 0, 0, 0, 0]);
        assert!(
            message(&file).contains("row 0: list of 200 items runs past the end"),
            "{}",
            message(&file)
        );

        let ascii = "ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nend_header\n";
        assert!(message(format!("{ascii}256\n").as_bytes())
            .contains("row 0, property `x`: `256` is not a valid uchar"));
        assert!(message(format!("{ascii}\n").as_bytes()).contains("truncated: 0 of 1 rows present"));
        let ascii_list = "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int v\nelement vertex 0\nproperty float x\nend_header\n";
        assert!(message(format!("{ascii_list}-1\n").as_bytes()).contains("list count `-1`"));
        assert!(message(format!("{ascii_list}5 1 2\n").as_bytes())
            .contains("row 0: a list item missing"));
        assert!(message(
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nend_header\n\xff"
        )
        .contains("not UTF-8"));
    }

    #[test]
    fn file_errors_name_the_path() {
        let err = read_ply_file(Path::new("/nonexistent/x.ply")).unwrap_err();
        assert_eq!(err.path(), Some(Path::new("/nonexistent/x.ply")));
    }
}
