//! Rig files: a TOML description of a multi-camera depth rig (docs/METHOD.md stage 2, thesis Sec. 3.1.8).
//!
//! ```toml
//! [[camera]]
//! name = "cam0"
//! width = 640
//! height = 360
//! hfov_deg = 87.0             # or fu = …, fv = … (pixels); cu, cv default to width/2, height/2
//! vfov_deg = 58.0
//! encoding = "scale"          # raw · scale_m_per_unit
//! scale_m_per_unit = 0.001    # (encoding = "normalized" takes near = …, far = … instead)
//! min_range = 0.28
//! max_range = 1.5
//! translation = [0.2, 0.0, 0.0]    # optical frame origin in the robot frame [m]
//! rpy_deg = [-120.0, 0.0, -90.0]   # R = Rz(yaw)·Ry(pitch)·Rx(roll), or quaternion = [w, x, y, z]
//! image = "front.png"              # optional, default "<name>.png"
//! ```
//!
//! The pose maps the camera's optical frame (x right, y down, z forward) to the robot frame
//! (REP-103). Unknown fields are rejected; every error names the camera and the field.
//! [`rig_to_toml`] writes intrinsics in pixels and the rotation as a quaternion, so a written
//! rig parses back bit-identically.

use glam::{DQuat, DVec3};
use gtd_camera::{Camera, DepthEncoding, Intrinsics, Pose, RangeLimits};
use gtd_merge::{MountedCamera, Rig};
use serde::{Deserialize, Serialize};

/// A parsed rig file: the rig and, per camera (rig order), the depth image file it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct RigFile {
    /// The cameras with intrinsics, encoding, range and optical → robot pose.
    pub rig: Rig,
    /// Image file per camera, in rig order (`image` field, default `<name>.png`).
    pub images: Vec<String>,
}

/// The document: only `[[camera]]` tables.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigDocument {
    camera: Vec<CameraEntry>,
}

/// One `[[camera]]` table as written in the file.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraEntry {
    name: String,
    width: u32,
    height: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    fu: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    fv: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cu: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cv: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    hfov_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    vfov_deg: Option<f64>,
    encoding: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scale_m_per_unit: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    near: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    far: Option<f64>,
    min_range: f64,
    max_range: f64,
    translation: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rpy_deg: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    quaternion: Option<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    image: Option<String>,
}

/// Parses a rig file.
///
/// # Errors
/// A message naming the camera (by name, or by index when the name is missing) and the field at
/// fault: TOML syntax, unknown or missing fields, wrong types, conflicting alternatives
/// (`fu`… vs `hfov_deg`…, `rpy_deg` vs `quaternion`), an unknown `encoding`, invalid values,
/// duplicate camera names, or no camera at all.
pub fn parse_rig(text: &str) -> Result<RigFile, String> {
    let table: toml::Table = toml::from_str(text).map_err(|e| format!("rig file: {e}"))?;
    if let Some(key) = table.keys().find(|k| k.as_str() != "camera") {
        return Err(format!(
            "rig file: unknown top-level field `{key}` (only [[camera]] tables are allowed)"
        ));
    }
    let entries = match table.get("camera") {
        None => {
            return Err("rig file: no [[camera]] table: at least one camera is required".into())
        }
        Some(toml::Value::Array(entries)) => entries,
        Some(_) => return Err("rig file: `camera` must be an array of tables ([[camera]])".into()),
    };
    let mut cameras = Vec::with_capacity(entries.len());
    let mut images = Vec::with_capacity(entries.len());
    for (index, value) in entries.iter().enumerate() {
        // Name the camera in every message, even when the entry does not deserialize.
        let label = match value.get("name").and_then(toml::Value::as_str) {
            Some(name) => format!("camera `{name}`"),
            None => format!("camera #{}", index + 1),
        };
        let toml::Value::Table(fields) = value else {
            return Err(format!("{label}: must be a table ([[camera]])"));
        };
        check_field_types(fields).map_err(|e| format!("{label}: {e}"))?;
        let entry: CameraEntry = fields
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| format!("{label}: {}", e.message().trim()))?;
        let mounted = entry.to_mounted().map_err(|e| format!("{label}: {e}"))?;
        images.push(
            entry
                .image
                .clone()
                .unwrap_or_else(|| format!("{}.png", entry.name)),
        );
        cameras.push(mounted);
    }
    let rig = Rig::new(cameras).map_err(|e| format!("rig file: {e}"))?;
    Ok(RigFile { rig, images })
}

/// Writes `rig` as a rig file: intrinsics as `fu fv cu cv`, the rotation as `quaternion`, no
/// `image` fields (so images default to `<name>.png`). [`parse_rig`] reads it back exactly.
pub fn rig_to_toml(rig: &Rig) -> String {
    let document = RigDocument {
        camera: rig.cameras.iter().map(CameraEntry::from_mounted).collect(),
    };
    // Plain strings, numbers and arrays only: serialization cannot fail; fall back to a
    // message in the output rather than panicking.
    toml::to_string(&document).unwrap_or_else(|e| format!("# rig could not be written: {e}\n"))
}

impl CameraEntry {
    fn from_mounted(mounted: &MountedCamera) -> Self {
        let k = &mounted.camera.intrinsics;
        let (encoding, scale_m_per_unit, near, far) = match mounted.camera.encoding {
            DepthEncoding::Scale(scale) => ("scale", Some(scale), None, None),
            DepthEncoding::Normalized { near, far } => ("normalized", None, Some(near), Some(far)),
        };
        let q = mounted.pose.rotation;
        Self {
            name: mounted.name.clone(),
            width: k.width,
            height: k.height,
            fu: Some(k.fu),
            fv: Some(k.fv),
            cu: Some(k.cu),
            cv: Some(k.cv),
            encoding: encoding.into(),
            scale_m_per_unit,
            near,
            far,
            min_range: mounted.camera.range.min,
            max_range: mounted.camera.range.max,
            translation: mounted.pose.translation.to_array(),
            quaternion: Some([q.w, q.x, q.y, q.z]),
            ..Self::default()
        }
    }

    fn to_mounted(&self) -> Result<MountedCamera, String> {
        let intrinsics = self.intrinsics()?;
        let encoding = self.encoding()?;
        let range = RangeLimits::new(self.min_range, self.max_range)
            .map_err(|e| format!("min_range/max_range: {e}"))?;
        let camera = Camera::new(intrinsics, encoding, range).map_err(|e| e.to_string())?;
        Ok(MountedCamera {
            name: self.name.clone(),
            camera,
            pose: self.pose()?,
        })
    }

    fn intrinsics(&self) -> Result<Intrinsics, String> {
        let pinhole = [("fu", self.fu), ("fv", self.fv)];
        let fov = [("hfov_deg", self.hfov_deg), ("vfov_deg", self.vfov_deg)];
        let has_pinhole = pinhole.iter().any(|(_, v)| v.is_some());
        let has_fov = fov.iter().any(|(_, v)| v.is_some());
        let mut intrinsics = match (has_pinhole, has_fov) {
            (true, true) => {
                return Err("give either fu/fv or hfov_deg/vfov_deg, not both".into());
            }
            (false, false) => {
                return Err("missing field `fu`/`fv` (pixels) or `hfov_deg`/`vfov_deg`".into());
            }
            (true, false) => {
                let (fu, fv) = (required(&pinhole[0])?, required(&pinhole[1])?);
                let cu = self.cu.unwrap_or(f64::from(self.width) / 2.0);
                let cv = self.cv.unwrap_or(f64::from(self.height) / 2.0);
                return Intrinsics::new(self.width, self.height, fu, fv, cu, cv)
                    .map_err(|e| e.to_string());
            }
            (false, true) => {
                let (hfov, vfov) = (required(&fov[0])?, required(&fov[1])?);
                Intrinsics::from_fov(
                    self.width,
                    self.height,
                    hfov.to_radians(),
                    vfov.to_radians(),
                )
                .map_err(|e| format!("hfov_deg/vfov_deg: {e}"))?
            }
        };
        if let Some(cu) = self.cu {
            intrinsics.cu = cu;
        }
        if let Some(cv) = self.cv {
            intrinsics.cv = cv;
        }
        intrinsics.validate().map_err(|e| e.to_string())?;
        Ok(intrinsics)
    }

    fn encoding(&self) -> Result<DepthEncoding, String> {
        let encoding = match self.encoding.as_str() {
            "scale" => {
                if self.near.is_some() || self.far.is_some() {
                    return Err(
                        "encoding = \"scale\" takes `scale_m_per_unit`, not `near`/`far`".into(),
                    );
                }
                DepthEncoding::Scale(required(&("scale_m_per_unit", self.scale_m_per_unit))?)
            }
            "normalized" => {
                if self.scale_m_per_unit.is_some() {
                    return Err(
                        "encoding = \"normalized\" takes `near` and `far`, not `scale_m_per_unit`"
                            .into(),
                    );
                }
                DepthEncoding::Normalized {
                    near: required(&("near", self.near))?,
                    far: required(&("far", self.far))?,
                }
            }
            other => {
                return Err(format!(
                    "unknown encoding `{other}`: expected \"scale\" or \"normalized\""
                ));
            }
        };
        encoding.validate().map_err(|e| format!("encoding: {e}"))?;
        Ok(encoding)
    }

    fn pose(&self) -> Result<Pose, String> {
        let translation = DVec3::from_array(self.translation);
        if !translation.is_finite() {
            return Err(format!(
                "translation must be finite, got {:?}",
                self.translation
            ));
        }
        match (self.rpy_deg, self.quaternion) {
            (Some(_), Some(_)) => Err("give either rpy_deg or quaternion, not both".into()),
            (None, None) => Err("missing field `rpy_deg` or `quaternion`".into()),
            (Some([roll, pitch, yaw]), None) => {
                if ![roll, pitch, yaw].iter().all(|a| a.is_finite()) {
                    return Err(format!(
                        "rpy_deg must be finite, got {:?}",
                        [roll, pitch, yaw]
                    ));
                }
                Ok(Pose::from_euler(
                    roll.to_radians(),
                    pitch.to_radians(),
                    yaw.to_radians(),
                    translation,
                ))
            }
            (None, Some([w, x, y, z])) => {
                let q = DQuat::from_xyzw(x, y, z, w);
                // A quaternion that is already unit is kept bit for bit (exact round trips);
                // anything else is normalised (or rejected when zero or non-finite).
                if q.is_finite() && (q.length() - 1.0).abs() <= 1e-12 {
                    Ok(Pose {
                        translation,
                        rotation: q,
                    })
                } else {
                    Pose::from_quaternion(q, translation).map_err(|e| format!("quaternion: {e}"))
                }
            }
        }
    }
}

/// What a field's TOML value must be.
#[derive(Clone, Copy)]
enum FieldKind {
    Text,
    Count,
    Number,
    Numbers(usize),
}

const FIELD_KINDS: &[(&str, FieldKind)] = &[
    ("name", FieldKind::Text),
    ("width", FieldKind::Count),
    ("height", FieldKind::Count),
    ("fu", FieldKind::Number),
    ("fv", FieldKind::Number),
    ("cu", FieldKind::Number),
    ("cv", FieldKind::Number),
    ("hfov_deg", FieldKind::Number),
    ("vfov_deg", FieldKind::Number),
    ("encoding", FieldKind::Text),
    ("scale_m_per_unit", FieldKind::Number),
    ("near", FieldKind::Number),
    ("far", FieldKind::Number),
    ("min_range", FieldKind::Number),
    ("max_range", FieldKind::Number),
    ("translation", FieldKind::Numbers(3)),
    ("rpy_deg", FieldKind::Numbers(3)),
    ("quaternion", FieldKind::Numbers(4)),
    ("image", FieldKind::Text),
];

/// Checks the type of every known field so the message can name it (serde's type errors do not
/// say which key they are about); unknown and missing fields are left to serde, which names them.
fn check_field_types(fields: &toml::Table) -> Result<(), String> {
    let is_number = |v: &toml::Value| matches!(v, toml::Value::Float(_) | toml::Value::Integer(_));
    for (key, value) in fields {
        let Some(&(_, kind)) = FIELD_KINDS.iter().find(|(name, _)| name == key) else {
            continue;
        };
        let (ok, expected) = match kind {
            FieldKind::Text => (value.is_str(), "a string".to_string()),
            FieldKind::Count => (
                value.as_integer().is_some_and(|i| u32::try_from(i).is_ok()),
                "an integer in 0 … 4294967295".to_string(),
            ),
            FieldKind::Number => (is_number(value), "a number".to_string()),
            FieldKind::Numbers(n) => (
                value
                    .as_array()
                    .is_some_and(|a| a.len() == n && a.iter().all(is_number)),
                format!("an array of {n} numbers"),
            ),
        };
        if !ok {
            return Err(format!("field `{key}` must be {expected}, got {value}"));
        }
    }
    Ok(())
}

fn required(field: &(&str, Option<f64>)) -> Result<f64, String> {
    field
        .1
        .ok_or_else(|| format!("missing field `{}`", field.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
[[camera]]
name = "front"
width = 640
height = 360
hfov_deg = 87.0
vfov_deg = 58.0
encoding = "scale"
scale_m_per_unit = 0.001
min_range = 0.28
max_range = 1.5
translation = [0.2, 0.0, 0.0]
rpy_deg = [-120.0, 0.0, -90.0]
image = "front_depth.png"

[[camera]]
name = "back"
width = 320
height = 240
fu = 300.0
fv = 301.0
encoding = "normalized"
near = 0.1
far = 2.0
min_range = 0.2
max_range = 1.8
translation = [-0.2, 0.0, 0.05]
quaternion = [0.0, 0.0, 0.0, 2.0]
"#;

    #[test]
    fn parses_both_forms() {
        let file = parse_rig(EXAMPLE).unwrap();
        assert_eq!(
            file.images,
            vec!["front_depth.png".to_string(), "back.png".to_string()]
        );
        let front = &file.rig.cameras[0];
        assert_eq!(
            front.camera.intrinsics,
            Intrinsics::from_fov(640, 360, 87f64.to_radians(), 58f64.to_radians()).unwrap()
        );
        assert_eq!(front.camera.encoding, DepthEncoding::Scale(0.001));
        // rpy (−120°, 0, −90°) makes the optical axis look along robot +x, 30° down.
        let forward = front.pose.transform_vector(DVec3::Z);
        let expected = DVec3::new(30f64.to_radians().cos(), 0.0, -30f64.to_radians().sin());
        assert!((forward - expected).length() < 1e-12, "{forward}");
        let back = &file.rig.cameras[1];
        assert_eq!(back.camera.intrinsics.cu, 160.0);
        assert_eq!(back.camera.intrinsics.cv, 120.0);
        assert_eq!(
            back.camera.encoding,
            DepthEncoding::Normalized {
                near: 0.1,
                far: 2.0
            }
        );
        // A non-unit quaternion is normalised.
        assert_eq!(back.pose.rotation, DQuat::from_xyzw(0.0, 0.0, 1.0, 0.0));
    }

    #[test]
    fn scar_e_round_trips_exactly() {
        for rig in [Rig::scar_e(), parse_rig(EXAMPLE).unwrap().rig] {
            let text = rig_to_toml(&rig);
            let back = parse_rig(&text).unwrap();
            assert_eq!(back.rig, rig, "{text}");
            let expected: Vec<String> = rig
                .cameras
                .iter()
                .map(|c| format!("{}.png", c.name))
                .collect();
            assert_eq!(back.images, expected);
            // Writing again gives the same text.
            assert_eq!(rig_to_toml(&back.rig), text);
        }
    }

    fn error_for(edit: impl Fn(&str) -> String) -> String {
        parse_rig(&edit(EXAMPLE)).unwrap_err()
    }

    #[test]
    fn errors_name_camera_and_field() {
        let cases: Vec<(String, &[&str])> = vec![
            (
                error_for(|t| t.replace("image = \"front_depth.png\"", "colour = 3")),
                &["front", "colour"],
            ),
            (
                error_for(|t| t.replace("fv = 301.0\n", "")),
                &["back", "fv"],
            ),
            (
                error_for(|t| t.replace("hfov_deg = 87.0", "hfov_deg = 87.0\nfu = 100.0")),
                &["front", "hfov_deg"],
            ),
            (
                error_for(|t| t.replace("encoding = \"scale\"", "encoding = \"log\"")),
                &["front", "log"],
            ),
            (
                error_for(|t| t.replace("scale_m_per_unit = 0.001", "scale_m_per_unit = -1.0")),
                &["front", "scale"],
            ),
            (
                error_for(|t| t.replace("near = 0.1\n", "")),
                &["back", "near"],
            ),
            (
                error_for(|t| t.replace("max_range = 1.8", "max_range = 0.1")),
                &["back", "max"],
            ),
            (
                error_for(|t| t.replace("rpy_deg = [-120.0, 0.0, -90.0]", "")),
                &["front", "rpy_deg"],
            ),
            (
                error_for(|t| {
                    t.replace(
                        "quaternion = [0.0, 0.0, 0.0, 2.0]",
                        "quaternion = [0.0, 0.0, 0.0, 0.0]",
                    )
                }),
                &["back", "quaternion"],
            ),
            (
                error_for(|t| t.replace("width = 320", "width = \"wide\"")),
                &["back", "width"],
            ),
            (
                error_for(|t| t.replace("width = 320", "width = 0")),
                &["back", "width"],
            ),
            (
                error_for(|t| t.replace("name = \"back\"", "name = \"front\"")),
                &["front", "more than once"],
            ),
            (
                error_for(|t| t.replace("name = \"back\"\n", "")),
                &["camera #2", "name"],
            ),
            (error_for(|t| format!("scale = 2\n{t}")), &["scale"]),
        ];
        for (message, needles) in cases {
            for needle in needles {
                assert!(
                    message.contains(needle),
                    "`{message}` should mention `{needle}`"
                );
            }
        }
        assert!(parse_rig("").unwrap_err().contains("camera"));
        assert!(parse_rig("[[camera]\n").unwrap_err().contains("rig file"));
    }
}
