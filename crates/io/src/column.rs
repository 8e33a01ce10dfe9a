//! Typed per-point attribute columns shared by the PCD and PLY readers and writers.

/// The scalar types PLY and PCD files store.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScalarType {
    /// Signed 8-bit integer (PLY `char`/`int8`, PCD `I 1`).
    I8,
    /// Unsigned 8-bit integer (PLY `uchar`/`uint8`, PCD `U 1`).
    U8,
    /// Signed 16-bit integer (PLY `short`/`int16`, PCD `I 2`).
    I16,
    /// Unsigned 16-bit integer (PLY `ushort`/`uint16`, PCD `U 2`).
    U16,
    /// Signed 32-bit integer (PLY `int`/`int32`, PCD `I 4`).
    I32,
    /// Unsigned 32-bit integer (PLY `uint`/`uint32`, PCD `U 4`).
    U32,
    /// 32-bit float (PLY `float`/`float32`, PCD `F 4`).
    F32,
    /// 64-bit float (PLY `double`/`float64`, PCD `F 8`).
    F64,
}

impl ScalarType {
    /// All types, in declaration order.
    pub const ALL: [ScalarType; 8] = [
        ScalarType::I8,
        ScalarType::U8,
        ScalarType::I16,
        ScalarType::U16,
        ScalarType::I32,
        ScalarType::U32,
        ScalarType::F32,
        ScalarType::F64,
    ];

    /// Size of one value in bytes.
    pub fn size(self) -> usize {
        match self {
            ScalarType::I8 | ScalarType::U8 => 1,
            ScalarType::I16 | ScalarType::U16 => 2,
            ScalarType::I32 | ScalarType::U32 | ScalarType::F32 => 4,
            ScalarType::F64 => 8,
        }
    }

    /// The classic PLY type name (`char`, `uchar`, `short`, … `double`).
    pub fn ply_name(self) -> &'static str {
        match self {
            ScalarType::I8 => "char",
            ScalarType::U8 => "uchar",
            ScalarType::I16 => "short",
            ScalarType::U16 => "ushort",
            ScalarType::I32 => "int",
            ScalarType::U32 => "uint",
            ScalarType::F32 => "float",
            ScalarType::F64 => "double",
        }
    }

    /// Parses a PLY type name, classic (`uchar`) or sized (`uint8`).
    pub fn from_ply_name(name: &str) -> Option<ScalarType> {
        Some(match name {
            "char" | "int8" => ScalarType::I8,
            "uchar" | "uint8" => ScalarType::U8,
            "short" | "int16" => ScalarType::I16,
            "ushort" | "uint16" => ScalarType::U16,
            "int" | "int32" => ScalarType::I32,
            "uint" | "uint32" => ScalarType::U32,
            "float" | "float32" => ScalarType::F32,
            "double" | "float64" => ScalarType::F64,
            _ => return None,
        })
    }

    /// The PCD `TYPE` letter (`I`, `U`, `F`) of this type; its `SIZE` is [`ScalarType::size`].
    pub fn pcd_type(self) -> char {
        match self {
            ScalarType::I8 | ScalarType::I16 | ScalarType::I32 => 'I',
            ScalarType::U8 | ScalarType::U16 | ScalarType::U32 => 'U',
            ScalarType::F32 | ScalarType::F64 => 'F',
        }
    }

    /// Whether values are integers.
    pub fn is_integer(self) -> bool {
        !matches!(self, ScalarType::F32 | ScalarType::F64)
    }
}

/// The values of one column, in their storage type.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    /// Signed 8-bit values.
    I8(Vec<i8>),
    /// Unsigned 8-bit values.
    U8(Vec<u8>),
    /// Signed 16-bit values.
    I16(Vec<i16>),
    /// Unsigned 16-bit values.
    U16(Vec<u16>),
    /// Signed 32-bit values.
    I32(Vec<i32>),
    /// Unsigned 32-bit values.
    U32(Vec<u32>),
    /// 32-bit float values.
    F32(Vec<f32>),
    /// 64-bit float values.
    F64(Vec<f64>),
}

impl ColumnData {
    /// An empty column of type `ty` with room for `capacity` values.
    pub fn with_capacity(ty: ScalarType, capacity: usize) -> ColumnData {
        match ty {
            ScalarType::I8 => ColumnData::I8(Vec::with_capacity(capacity)),
            ScalarType::U8 => ColumnData::U8(Vec::with_capacity(capacity)),
            ScalarType::I16 => ColumnData::I16(Vec::with_capacity(capacity)),
            ScalarType::U16 => ColumnData::U16(Vec::with_capacity(capacity)),
            ScalarType::I32 => ColumnData::I32(Vec::with_capacity(capacity)),
            ScalarType::U32 => ColumnData::U32(Vec::with_capacity(capacity)),
            ScalarType::F32 => ColumnData::F32(Vec::with_capacity(capacity)),
            ScalarType::F64 => ColumnData::F64(Vec::with_capacity(capacity)),
        }
    }

    /// The storage type.
    pub fn scalar_type(&self) -> ScalarType {
        match self {
            ColumnData::I8(_) => ScalarType::I8,
            ColumnData::U8(_) => ScalarType::U8,
            ColumnData::I16(_) => ScalarType::I16,
            ColumnData::U16(_) => ScalarType::U16,
            ColumnData::I32(_) => ScalarType::I32,
            ColumnData::U32(_) => ScalarType::U32,
            ColumnData::F32(_) => ScalarType::F32,
            ColumnData::F64(_) => ScalarType::F64,
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            ColumnData::I8(v) => v.len(),
            ColumnData::U8(v) => v.len(),
            ColumnData::I16(v) => v.len(),
            ColumnData::U16(v) => v.len(),
            ColumnData::I32(v) => v.len(),
            ColumnData::U32(v) => v.len(),
            ColumnData::F32(v) => v.len(),
            ColumnData::F64(v) => v.len(),
        }
    }

    /// Whether the column holds no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i` widened to `f64` (exact for every type), `None` past the end.
    pub fn get_f64(&self, i: usize) -> Option<f64> {
        match self {
            ColumnData::I8(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::U8(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::I16(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::U16(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::I32(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::U32(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::F32(v) => v.get(i).map(|&x| f64::from(x)),
            ColumnData::F64(v) => v.get(i).copied(),
        }
    }

    /// All values widened to `f64`.
    pub fn to_f64_vec(&self) -> Vec<f64> {
        (0..self.len()).filter_map(|i| self.get_f64(i)).collect()
    }

    /// Appends value `i` of `self` in little-endian byte order to `out` (nothing past the end).
    pub(crate) fn push_le_bytes(&self, i: usize, out: &mut Vec<u8>) {
        match self {
            ColumnData::I8(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::U8(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::I16(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::U16(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::I32(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::U32(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::F32(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
            ColumnData::F64(v) => v.get(i).map(|x| out.extend_from_slice(&x.to_le_bytes())),
        };
    }

    /// Writes value `i` as ASCII text that parses back to the same value (nothing past the end).
    pub(crate) fn push_ascii(&self, i: usize, out: &mut String) {
        use std::fmt::Write as _;
        // Writing into a String cannot fail, hence the ignored results.
        match self {
            ColumnData::I8(v) => v.get(i).map(|x| write!(out, "{x}")),
            ColumnData::U8(v) => v.get(i).map(|x| write!(out, "{x}")),
            ColumnData::I16(v) => v.get(i).map(|x| write!(out, "{x}")),
            ColumnData::U16(v) => v.get(i).map(|x| write!(out, "{x}")),
            ColumnData::I32(v) => v.get(i).map(|x| write!(out, "{x}")),
            ColumnData::U32(v) => v.get(i).map(|x| write!(out, "{x}")),
            ColumnData::F32(v) => v.get(i).map(|&x| {
                push_f32_ascii(x, out);
                Ok(())
            }),
            ColumnData::F64(v) => v.get(i).map(|&x| {
                push_f64_ascii(x, out);
                Ok(())
            }),
        };
    }
}

/// Writes a non-finite float as `nan` / `inf` / `-inf` (the spelling PCL writes); false if finite.
fn push_non_finite(x: f64, out: &mut String) -> bool {
    if x.is_nan() {
        out.push_str("nan");
    } else if x == f64::INFINITY {
        out.push_str("inf");
    } else if x == f64::NEG_INFINITY {
        out.push_str("-inf");
    } else {
        return false;
    }
    true
}

/// Writes an `f32` with its shortest round-trip digits, so that `parse::<f32>` gives it back.
pub(crate) fn push_f32_ascii(x: f32, out: &mut String) {
    use std::fmt::Write as _;
    if !push_non_finite(f64::from(x), out) {
        if plain_notation(f64::from(x)) {
            let _ = write!(out, "{x}");
        } else {
            let _ = write!(out, "{x:e}");
        }
    }
}

/// Whether `x` prints compactly without an exponent (Rust's `Display` never uses one, which
/// would spell 1e-300 with 300 zeros).
fn plain_notation(x: f64) -> bool {
    x == 0.0 || (1e-5..1e16).contains(&x.abs())
}

/// Writes an `f64` with its shortest round-trip digits, so that `parse::<f64>` gives it back.
pub(crate) fn push_f64_ascii(x: f64, out: &mut String) {
    use std::fmt::Write as _;
    if !push_non_finite(x, out) {
        if plain_notation(x) {
            let _ = write!(out, "{x}");
        } else {
            let _ = write!(out, "{x:e}");
        }
    }
}

/// A named column of per-point (per-vertex) values.
///
/// ```rust
/// use gtd_io::{Column, ScalarType};
/// let c = Column::u8("red", vec![0, 128, 255]);
/// assert_eq!(c.len(), 3);
/// assert_eq!(c.scalar_type(), ScalarType::U8);
/// assert_eq!(c.get_f64(1), Some(128.0));
/// assert_eq!(c.get_f64(3), None);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Property / field name.
    pub name: String,
    /// The values.
    pub data: ColumnData,
}

impl Column {
    /// A column named `name` holding `data`.
    pub fn new(name: impl Into<String>, data: ColumnData) -> Column {
        Column {
            name: name.into(),
            data,
        }
    }
    /// A column of `i8` values.
    pub fn i8(name: impl Into<String>, values: Vec<i8>) -> Column {
        Column::new(name, ColumnData::I8(values))
    }
    /// A column of `u8` values.
    pub fn u8(name: impl Into<String>, values: Vec<u8>) -> Column {
        Column::new(name, ColumnData::U8(values))
    }
    /// A column of `i16` values.
    pub fn i16(name: impl Into<String>, values: Vec<i16>) -> Column {
        Column::new(name, ColumnData::I16(values))
    }
    /// A column of `u16` values.
    pub fn u16(name: impl Into<String>, values: Vec<u16>) -> Column {
        Column::new(name, ColumnData::U16(values))
    }
    /// A column of `i32` values.
    pub fn i32(name: impl Into<String>, values: Vec<i32>) -> Column {
        Column::new(name, ColumnData::I32(values))
    }
    /// A column of `u32` values.
    pub fn u32(name: impl Into<String>, values: Vec<u32>) -> Column {
        Column::new(name, ColumnData::U32(values))
    }
    /// A column of `f32` values.
    pub fn f32(name: impl Into<String>, values: Vec<f32>) -> Column {
        Column::new(name, ColumnData::F32(values))
    }
    /// A column of `f64` values.
    pub fn f64(name: impl Into<String>, values: Vec<f64>) -> Column {
        Column::new(name, ColumnData::F64(values))
    }
    /// Number of values.
    pub fn len(&self) -> usize {
        self.data.len()
    }
    /// Whether the column holds no value.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    /// The storage type.
    pub fn scalar_type(&self) -> ScalarType {
        self.data.scalar_type()
    }
    /// Value `i` widened to `f64`, `None` past the end.
    pub fn get_f64(&self, i: usize) -> Option<f64> {
        self.data.get_f64(i)
    }
    /// All values widened to `f64`.
    pub fn to_f64_vec(&self) -> Vec<f64> {
        self.data.to_f64_vec()
    }
}

impl ColumnData {
    /// Appends the value parsed from an ASCII token; false (nothing appended) if the token is
    /// not a valid value of this type (integers must be in range).
    pub(crate) fn push_ascii_token(&mut self, token: &str) -> bool {
        fn push<T: std::str::FromStr>(v: &mut Vec<T>, token: &str) -> bool {
            token.parse::<T>().map(|x| v.push(x)).is_ok()
        }
        match self {
            ColumnData::I8(v) => push(v, token),
            ColumnData::U8(v) => push(v, token),
            ColumnData::I16(v) => push(v, token),
            ColumnData::U16(v) => push(v, token),
            ColumnData::I32(v) => push(v, token),
            ColumnData::U32(v) => push(v, token),
            ColumnData::F32(v) => push(v, token),
            ColumnData::F64(v) => push(v, token),
        }
    }

    /// Appends the value stored in the first bytes of `b`; false if `b` is too short.
    pub(crate) fn push_bytes(&mut self, b: &[u8], big_endian: bool) -> bool {
        fn arr<const N: usize>(b: &[u8], big_endian: bool) -> Option<[u8; N]> {
            let mut a: [u8; N] = b.get(..N)?.try_into().ok()?;
            if big_endian {
                a.reverse();
            }
            Some(a)
        }
        let pushed = match self {
            ColumnData::I8(v) => arr(b, big_endian).map(|a| v.push(i8::from_le_bytes(a))),
            ColumnData::U8(v) => arr(b, big_endian).map(|a| v.push(u8::from_le_bytes(a))),
            ColumnData::I16(v) => arr(b, big_endian).map(|a| v.push(i16::from_le_bytes(a))),
            ColumnData::U16(v) => arr(b, big_endian).map(|a| v.push(u16::from_le_bytes(a))),
            ColumnData::I32(v) => arr(b, big_endian).map(|a| v.push(i32::from_le_bytes(a))),
            ColumnData::U32(v) => arr(b, big_endian).map(|a| v.push(u32::from_le_bytes(a))),
            ColumnData::F32(v) => arr(b, big_endian).map(|a| v.push(f32::from_le_bytes(a))),
            ColumnData::F64(v) => arr(b, big_endian).map(|a| v.push(f64::from_le_bytes(a))),
        };
        pushed.is_some()
    }
}

/// Decodes one integer of type `ty` (a PLY list count) from bytes; `None` if too short or
/// not an integer type or negative.
pub(crate) fn decode_count(ty: ScalarType, b: &[u8], big_endian: bool) -> Option<u64> {
    let mut column = ColumnData::with_capacity(ty, 1);
    if !ty.is_integer() || !column.push_bytes(b, big_endian) {
        return None;
    }
    let v = column.get_f64(0)?;
    // Integer types up to 32 bits are exact in f64.
    (v >= 0.0).then_some(v as u64)
}
