//! The ROS 2 message types gtd reads and writes, as serde structs in field order (CDR is a
//! positional encoding: the order of the fields *is* the wire format), their `ros2msg` schema
//! texts, and the CDR encapsulation (4-byte header choosing little- or big-endian).

use std::borrow::Cow;

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::RosError;

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the epoch (or since the start
/// of simulated time).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1_000_000_000`.
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
    /// Seconds since the epoch as a float.
    pub fn as_secs_f64(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `std_msgs/msg/Header`: when and in which frame the data was taken.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// Coordinate frame of the data (`tf2` frame id).
    pub frame_id: String,
}

/// `sensor_msgs/msg/PointField`: one field of a PointCloud2 point.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    /// Field name (`x`, `intensity`, `rgb`, …).
    pub name: String,
    /// Byte offset in the point.
    pub offset: u32,
    /// One of the `PointField::*` datatype constants.
    pub datatype: u8,
    /// Number of elements (1 for a scalar).
    pub count: u32,
}

impl PointField {
    /// `INT8`.
    pub const INT8: u8 = 1;
    /// `UINT8`.
    pub const UINT8: u8 = 2;
    /// `INT16`.
    pub const INT16: u8 = 3;
    /// `UINT16`.
    pub const UINT16: u8 = 4;
    /// `INT32`.
    pub const INT32: u8 = 5;
    /// `UINT32`.
    pub const UINT32: u8 = 6;
    /// `FLOAT32`.
    pub const FLOAT32: u8 = 7;
    /// `FLOAT64`.
    pub const FLOAT64: u8 = 8;

    /// Size in bytes of one element of `datatype`, `None` for an unknown datatype.
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        match datatype {
            Self::INT8 | Self::UINT8 => Some(1),
            Self::INT16 | Self::UINT16 => Some(2),
            Self::INT32 | Self::UINT32 | Self::FLOAT32 => Some(4),
            Self::FLOAT64 => Some(8),
            _ => None,
        }
    }
}

/// `sensor_msgs/msg/PointCloud2`. `data` borrows from the CDR payload when decoded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2<'a> {
    /// Stamp and frame of the cloud.
    pub header: Header,
    /// Rows (1 for an unorganised cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// The point layout.
    pub fields: Vec<PointField>,
    /// Whether the point data is big-endian.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// `height * row_step` bytes of point data.
    #[serde(borrow, with = "serde_bytes")]
    pub data: Cow<'a, [u8]>,
    /// Whether no point is invalid (NaN).
    pub is_dense: bool,
}

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion` (`x y z w` order on the wire).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl From<glam::DQuat> for Quaternion {
    fn from(q: glam::DQuat) -> Self {
        Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }
    }
}

impl From<glam::DVec3> for Point {
    fn from(v: glam::DVec3) -> Self {
        Point {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<glam::DVec3> for Vector3 {
    fn from(v: glam::DVec3) -> Self {
        Vector3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseArray {
    /// Stamp and frame of the poses.
    pub header: Header,
    /// The poses.
    pub poses: Vec<Pose>,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation of the child frame's origin in the parent frame.
    pub translation: Vector3,
    /// Rotation of the child frame in the parent frame.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// Pose of the child frame in the parent frame.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `std_msgs/msg/ColorRGBA`, components in `0..=1`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ColorRgba {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Alpha (1 opaque).
    pub a: f32,
}

/// `sensor_msgs/msg/CompressedImage` (only as the empty `texture` of a marker).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// `jpeg`, `png`, …
    pub format: String,
    /// Encoded image.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct UvCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// `visualization_msgs/msg/MeshFile`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// File content.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `visualization_msgs/msg/Marker`. Humble and Jazzy share this wire layout; Jazzy's
/// definition adds the `ARROW_STRIP` type constant (see [`RosDistro`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace.
    pub ns: String,
    /// Id, unique within `ns`.
    pub id: i32,
    /// `Marker::SPHERE`, `ARROW`, `TEXT_VIEW_FACING`, …
    #[serde(rename = "type")]
    pub kind: i32,
    /// `Marker::ADD`, `DELETE`, `DELETEALL`.
    pub action: i32,
    /// Pose.
    pub pose: Pose,
    /// Scale (arrow with points: shaft diameter, head diameter, head length).
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRgba,
    /// Lifetime, 0 forever.
    pub lifetime: Duration,
    /// Whether to re-transform into the frame every update.
    pub frame_locked: bool,
    /// Points (arrow: start and end).
    pub points: Vec<Point>,
    /// Per-point colours.
    pub colors: Vec<ColorRgba>,
    /// Texture URI.
    pub texture_resource: String,
    /// Embedded texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UvCoordinate>,
    /// Text of a `TEXT_VIEW_FACING` marker.
    pub text: String,
    /// Mesh URI.
    pub mesh_resource: String,
    /// Embedded mesh.
    pub mesh_file: MeshFile,
    /// Whether to use the mesh's materials.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// `ARROW`.
    pub const ARROW: i32 = 0;
    /// `SPHERE`.
    pub const SPHERE: i32 = 2;
    /// `TEXT_VIEW_FACING`.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// `ADD`.
    pub const ADD: i32 = 0;
    /// `DELETEALL`.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

/// The ROS 2 distribution whose message definitions the written schemas follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RosDistro {
    /// Humble Hawksbill (2022 LTS).
    Humble,
    /// Jazzy Jalisco (2024 LTS): `Marker` gains the `ARROW_STRIP=12` constant.
    #[default]
    Jazzy,
}

impl RosDistro {
    /// The lower-case name (`humble`, `jazzy`).
    pub fn name(self) -> &'static str {
        match self {
            RosDistro::Humble => "humble",
            RosDistro::Jazzy => "jazzy",
        }
    }
}

impl std::str::FromStr for RosDistro {
    type Err = RosError;
    fn from_str(s: &str) -> Result<Self, RosError> {
        match s.to_ascii_lowercase().as_str() {
            "humble" => Ok(RosDistro::Humble),
            "jazzy" => Ok(RosDistro::Jazzy),
            other => Err(RosError::Invalid {
                what: "ROS distro".into(),
                message: format!("`{other}` is not one of humble, jazzy"),
            }),
        }
    }
}

/// Type names of the messages of this module.
pub mod type_name {
    /// `sensor_msgs/msg/PointCloud2`.
    pub const POINT_CLOUD2: &str = "sensor_msgs/msg/PointCloud2";
    /// `visualization_msgs/msg/MarkerArray`.
    pub const MARKER_ARRAY: &str = "visualization_msgs/msg/MarkerArray";
    /// `geometry_msgs/msg/PoseArray`.
    pub const POSE_ARRAY: &str = "geometry_msgs/msg/PoseArray";
    /// `tf2_msgs/msg/TFMessage`.
    pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
}

const SEPARATOR: &str =
    "================================================================================\n";

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const POINT_FIELD: &str = "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n";
const POINT_CLOUD2: &str = "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n";
const XYZ: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const POSE: &str = "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n";
const POSE_ARRAY: &str = "std_msgs/Header header\ngeometry_msgs/Pose[] poses\n";
const TRANSFORM: &str = "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n";
const TRANSFORM_STAMPED: &str =
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n";
const TF_MESSAGE: &str = "geometry_msgs/TransformStamped[] transforms\n";
const COLOR: &str = "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n";
const COMPRESSED_IMAGE: &str = "std_msgs/Header header\nstring format\nuint8[] data\n";
const UV: &str = "float32 u\nfloat32 v\n";
const MESH_FILE: &str = "string filename\nuint8[] data\n";
const MARKER_ARRAY: &str = "visualization_msgs/Marker[] markers\n";
const MARKER_TYPES: &str = "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\n";
const MARKER_FIELDS: &str = "int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\nsensor_msgs/CompressedImage texture\nvisualization_msgs/UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nvisualization_msgs/MeshFile mesh_file\nbool mesh_use_embedded_materials\n";

fn with_deps(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, text) in deps {
        s.push_str(SEPARATOR);
        s.push_str("MSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(text);
    }
    s
}

/// The `ros2msg` schema text of `type_name` (the message definition followed by those of
/// every type it uses, as `ros2 bag record` writes it into MCAP), `None` for a type this crate
/// does not know.
pub fn schema_text(type_name: &str, distro: RosDistro) -> Option<String> {
    let header = [
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
    ];
    Some(match type_name {
        type_name::POINT_CLOUD2 => with_deps(
            POINT_CLOUD2,
            &[
                header[0],
                header[1],
                ("sensor_msgs/PointField", POINT_FIELD),
            ],
        ),
        type_name::POSE_ARRAY => with_deps(
            POSE_ARRAY,
            &[
                header[0],
                header[1],
                ("geometry_msgs/Pose", POSE),
                ("geometry_msgs/Point", XYZ),
                ("geometry_msgs/Quaternion", QUATERNION),
            ],
        ),
        type_name::TF_MESSAGE => with_deps(
            TF_MESSAGE,
            &[
                ("geometry_msgs/TransformStamped", TRANSFORM_STAMPED),
                header[0],
                header[1],
                ("geometry_msgs/Transform", TRANSFORM),
                ("geometry_msgs/Vector3", XYZ),
                ("geometry_msgs/Quaternion", QUATERNION),
            ],
        ),
        type_name::MARKER_ARRAY => {
            let mut marker = MARKER_TYPES.to_string();
            if distro == RosDistro::Jazzy {
                marker.push_str("int32 ARROW_STRIP=12\n");
            }
            marker.push_str(MARKER_FIELDS);
            with_deps(
                MARKER_ARRAY,
                &[
                    ("visualization_msgs/Marker", &marker),
                    header[0],
                    header[1],
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", XYZ),
                    ("geometry_msgs/Quaternion", QUATERNION),
                    ("geometry_msgs/Vector3", XYZ),
                    ("std_msgs/ColorRGBA", COLOR),
                    ("builtin_interfaces/Duration", TIME),
                    ("sensor_msgs/CompressedImage", COMPRESSED_IMAGE),
                    ("visualization_msgs/UVCoordinate", UV),
                    ("visualization_msgs/MeshFile", MESH_FILE),
                ],
            )
        }
        _ => return None,
    })
}

/// Encodes `value` as a CDR payload with its 4-byte encapsulation header (`CDR_LE`, as every
/// ROS 2 middleware on a little-endian host writes it).
pub fn to_cdr<T: Serialize>(value: &T, what: &str) -> Result<Vec<u8>, RosError> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value).map_err(|e| RosError::Cdr {
        what: what.to_string(),
        message: e.to_string(),
    })?;
    Ok(out)
}

/// Decodes a CDR payload (encapsulation header `CDR_BE` or `CDR_LE`, plain CDR) into `T`,
/// borrowing byte arrays from `bytes`. `what` names the message in the error.
pub fn from_cdr<'a, T: Deserialize<'a>>(bytes: &'a [u8], what: &str) -> Result<T, RosError> {
    let err = |message: String| RosError::Cdr {
        what: what.to_string(),
        message,
    };
    let (head, body) = match bytes.split_first_chunk::<4>() {
        Some(split) => split,
        None => {
            return Err(err(format!(
                "payload of {} bytes is shorter than the 4-byte encapsulation header",
                bytes.len()
            )))
        }
    };
    let result = match (head[0], head[1]) {
        (0, 0) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (0, 1) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (a, b) => {
            return Err(err(format!(
                "encapsulation 0x{a:02x}{b:02x} is not plain CDR (0x0000 big-endian, 0x0001 little-endian)"
            )))
        }
    };
    result.map(|(v, _)| v).map_err(|e| err(e.to_string()))
}

/// [`from_cdr`] for a type that owns its data.
pub fn from_cdr_owned<T: DeserializeOwned>(bytes: &[u8], what: &str) -> Result<T, RosError> {
    from_cdr(bytes, what)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn header_cdr_layout_is_the_ros_one() {
        let h = Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "ab".into(),
        };
        let bytes = to_cdr(&h, "header").unwrap();
        assert_eq!(
            bytes,
            [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]
        );
        let back: Header = from_cdr_owned(&bytes, "header").unwrap();
        assert_eq!(back, h);
    }

    #[test]
    fn big_endian_payloads_decode() {
        let bytes = [0, 0, 0, 0, 0, 0, 0, 7, 0, 0, 0, 9, 0, 0, 0, 1, 0];
        let h: Header = from_cdr_owned(&bytes, "header").unwrap();
        assert_eq!(h.stamp, Time { sec: 7, nanosec: 9 });
        assert_eq!(h.frame_id, "");
    }

    #[test]
    fn bad_payloads_are_errors_naming_the_message() {
        let e = from_cdr_owned::<Header>(&[0, 1], "/points message 3").unwrap_err();
        assert!(e.to_string().contains("/points message 3"), "{e}");
        let e = from_cdr_owned::<Header>(&[0, 7, 0, 0, 1], "m").unwrap_err();
        assert!(e.to_string().contains("encapsulation"), "{e}");
        // A string length far beyond the payload: an error, no allocation of it.
        let e = from_cdr_owned::<Header>(
            &[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 255, 255, 255, 255],
            "m",
        )
        .unwrap_err();
        assert!(matches!(e, RosError::Cdr { .. }), "{e}");
    }

    fn arb_header() -> impl Strategy<Value = Header> {
        (any::<i32>(), any::<u32>(), "[a-z_/]{0,12}").prop_map(|(sec, nanosec, frame_id)| Header {
            stamp: Time { sec, nanosec },
            frame_id,
        })
    }

    fn arb_cloud() -> impl Strategy<Value = PointCloud2<'static>> {
        (
            arb_header(),
            any::<(u32, u32, bool, u32, u32, bool)>(),
            proptest::collection::vec(
                ("[a-z]{1,8}", any::<u32>(), any::<u8>(), any::<u32>()),
                0..5,
            ),
            proptest::collection::vec(any::<u8>(), 0..64),
        )
            .prop_map(
                |(header, (height, width, be, step, row, dense), fields, data)| PointCloud2 {
                    header,
                    height,
                    width,
                    fields: fields
                        .into_iter()
                        .map(|(name, offset, datatype, count)| PointField {
                            name,
                            offset,
                            datatype,
                            count,
                        })
                        .collect(),
                    is_bigendian: be,
                    point_step: step,
                    row_step: row,
                    data: Cow::Owned(data),
                    is_dense: dense,
                },
            )
    }

    proptest! {
        /// Encoding then decoding gives the message back, from a little- or a big-endian
        /// payload alike.
        #[test]
        fn cdr_round_trip_both_endiannesses(cloud in arb_cloud(), text in ".{0,20}", id: i32) {
            let le = to_cdr(&cloud, "m").unwrap();
            prop_assert_eq!(&from_cdr::<PointCloud2>(&le, "m").unwrap(), &cloud);
            let mut be = vec![0u8, 0, 0, 0];
            cdr_encoding::to_writer::<_, BigEndian, _>(&mut be, &cloud).unwrap();
            prop_assert_eq!(&from_cdr::<PointCloud2>(&be, "m").unwrap(), &cloud);
            let markers = MarkerArray { markers: vec![Marker { id, text, ..Marker::default() }] };
            let bytes = to_cdr(&markers, "m").unwrap();
            prop_assert_eq!(from_cdr_owned::<MarkerArray>(&bytes, "m").unwrap(), markers);
        }

        /// Any truncation of a valid payload is an error, never a panic.
        #[test]
        fn truncated_payloads_are_errors(cloud in arb_cloud(), cut in 0usize..1000) {
            let bytes = to_cdr(&cloud, "m").unwrap();
            let cut = cut % bytes.len();
            prop_assert!(from_cdr::<PointCloud2>(&bytes[..cut], "m").is_err());
        }
    }

    #[test]
    fn schemas_name_every_dependency_once() {
        for t in [
            type_name::POINT_CLOUD2,
            type_name::MARKER_ARRAY,
            type_name::POSE_ARRAY,
            type_name::TF_MESSAGE,
        ] {
            let text = schema_text(t, RosDistro::Jazzy).unwrap();
            let deps: Vec<&str> = text
                .lines()
                .filter_map(|l| l.strip_prefix("MSG: "))
                .collect();
            let mut unique = deps.clone();
            unique.sort_unstable();
            unique.dedup();
            assert_eq!(unique.len(), deps.len(), "{t}");
            // Every non-builtin field type is defined.
            for line in text.lines() {
                let Some(ty) = line.split_whitespace().next() else {
                    continue;
                };
                let ty = ty.trim_end_matches("[]");
                if ty.contains('/') && !line.starts_with("MSG:") {
                    assert!(deps.contains(&ty), "{t}: {ty} undefined");
                }
            }
        }
        let humble = schema_text(type_name::MARKER_ARRAY, RosDistro::Humble).unwrap();
        let jazzy = schema_text(type_name::MARKER_ARRAY, RosDistro::Jazzy).unwrap();
        assert!(!humble.contains("ARROW_STRIP") && jazzy.contains("ARROW_STRIP=12"));
        assert_eq!(schema_text("std_msgs/msg/String", RosDistro::Jazzy), None);
        assert_eq!("Humble".parse::<RosDistro>().unwrap(), RosDistro::Humble);
        assert!("iron".parse::<RosDistro>().is_err());
    }
}
