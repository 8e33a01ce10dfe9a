//! Pinhole camera model: turns a raw 16-bit depth image into 3-D points in the camera's optical
//! frame (SRL-GTD stage 1).
//!
//! Implements thesis Sec. 2.2 (Eq. 2-3 … 2-12) and the camera specification of Tab. 3-1:
//!
//! * [`Intrinsics`] — the discrete intrinsics `f_u, f_v, c_u, c_v` of Eq. 2-6/2-7, given directly
//!   or derived from resolution and field of view by Eq. 2-8, `f = (w/2) / tan(fov/2)`.
//! * [`DepthEncoding`] — how a raw `u16` becomes metres: `Scale` (RealSense, metres per unit) or
//!   `Normalized { near, far }` (the CoppeliaSim simulator of Sec. 3.1.5/3.1.7). Raw 0 is "no return".
//! * [`RangeLimits`] — the detection range of Tab. 3-1; depths outside it are dropped, never clamped.
//! * [`Camera::back_project`] — Eq. 2-12: `z = D`, `x = (u − c_u)·D/f_u`, `y = (v − c_v)·D/f_v`
//!   (Listing 3.1 multiplies by `f`; that is a typo and is not followed).
//! * [`Pose`] — a rigid transform `p_out = R·p_in + t` with Euler angles in the order of Eq. 3-1,
//!   `R = Rz(yaw)·Ry(pitch)·Rx(roll)`, used by the merge stage for camera → robot extrinsics.
//!
//! # Frames and pixel convention
//!
//! The optical frame is x right, y down, z forward. Pixel `(u, v)` means column `u`, row `v`, with
//! the origin at the top-left **corner** of the image: the pixel in column `i`, row `j` covers
//! `[i, i+1) × [j, j+1)` and its centre is at `(i + 0.5, j + 0.5)`. With the default principal
//! point `(w/2, h/2)` the optical axis therefore passes exactly through the image centre, and the
//! image edges `u = 0` and `u = w` lie at `∓hfov/2`, which is what Eq. 2-8 assumes.
//! [`Camera::back_project`] samples every pixel at its centre and [`Camera::project`] returns
//! continuous coordinates in the same convention (the containing pixel is `floor(u), floor(v)`,
//! see [`Camera::pixel_of`]).
//!
//! ```rust
//! use gtd_camera::{Camera, DepthImage};
//!
//! let camera = Camera::d435i();
//! // A wall 1 m in front of the camera: 1000 raw units at 1 mm per unit.
//! let image = DepthImage::new(640, 360, vec![1000; 640 * 360]).unwrap();
//! let points = camera.back_project(&image).unwrap();
//! assert_eq!(points.len(), 640 * 360);
//! assert!(points.iter().all(|p| (p.z - 1.0).abs() < 1e-12));
//! ```

use glam::{DMat3, DQuat, DVec3};
use thiserror::Error;

/// Errors of the camera model. Every message names the parameter or field at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CameraError {
    /// An image dimension (`width` or `height`) is zero.
    #[error("image {name} must be greater than 0, got {value}")]
    ZeroDimension {
        /// Which dimension: `"width"` or `"height"`.
        name: &'static str,
        /// The offending value.
        value: u32,
    },
    /// A floating-point parameter violates its requirement.
    #[error("invalid {name} = {value}: must be {requirement}")]
    InvalidParameter {
        /// Name of the parameter, e.g. `"fu"`, `"hfov_rad"`, `"scale"`, `"range.min"`.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// The data of a depth image does not hold `width · height` samples.
    #[error("depth image data has {actual} samples but width × height = {width} × {height} = {expected}")]
    DataLength {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// `width · height`.
        expected: u64,
        /// Length of the data given.
        actual: usize,
    },
    /// A depth image does not have the size of the camera it is back-projected with.
    #[error(
        "depth image is {image_width} × {image_height} but the camera intrinsics are {camera_width} × {camera_height}"
    )]
    ImageSizeMismatch {
        /// Width of the image.
        image_width: u32,
        /// Height of the image.
        image_height: u32,
        /// `Intrinsics::width` of the camera.
        camera_width: u32,
        /// `Intrinsics::height` of the camera.
        camera_height: u32,
    },
    /// A pixel address lies outside the image.
    #[error("pixel (u = {u}, v = {v}) is outside the {width} × {height} image")]
    PixelOutOfBounds {
        /// Column.
        u: u32,
        /// Row.
        v: u32,
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// A rotation quaternion is zero-length or not finite.
    #[error("rotation quaternion {quaternion:?} must be finite and non-zero")]
    InvalidQuaternion {
        /// The offending quaternion (x, y, z, w).
        quaternion: [f64; 4],
    },
    /// A translation is not finite.
    #[error("translation {translation:?} must be finite")]
    InvalidTranslation {
        /// The offending translation.
        translation: [f64; 3],
    },
}

fn require(
    ok: bool,
    name: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), CameraError> {
    if ok {
        Ok(())
    } else {
        Err(CameraError::InvalidParameter {
            name,
            value,
            requirement,
        })
    }
}

fn require_nonzero(name: &'static str, value: u32) -> Result<(), CameraError> {
    if value == 0 {
        Err(CameraError::ZeroDimension { name, value })
    } else {
        Ok(())
    }
}

/// Discrete pinhole intrinsics `K_uv` of Eq. 2-7, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width in pixels (number of columns).
    pub width: u32,
    /// Image height in pixels (number of rows).
    pub height: u32,
    /// Horizontal focal length `f_u` in pixels.
    pub fu: f64,
    /// Vertical focal length `f_v` in pixels.
    pub fv: f64,
    /// Principal point column `c_u` (pixel-corner convention, see the crate docs).
    pub cu: f64,
    /// Principal point row `c_v` (pixel-corner convention, see the crate docs).
    pub cv: f64,
}

impl Intrinsics {
    /// Intrinsics from explicit values.
    ///
    /// # Errors
    /// `width`/`height` must be > 0, `fu`/`fv` finite and > 0, `cu`/`cv` finite.
    pub fn new(
        width: u32,
        height: u32,
        fu: f64,
        fv: f64,
        cu: f64,
        cv: f64,
    ) -> Result<Self, CameraError> {
        let intrinsics = Self {
            width,
            height,
            fu,
            fv,
            cu,
            cv,
        };
        intrinsics.validate()?;
        Ok(intrinsics)
    }

    /// Intrinsics from resolution and field of view (Eq. 2-8): `f_u = (w/2)/tan(α_u/2)`,
    /// `f_v = (h/2)/tan(α_v/2)`, principal point `(w/2, h/2)` (the image centre).
    ///
    /// ```rust
    /// use gtd_camera::Intrinsics;
    /// let k = Intrinsics::from_fov(640, 360, 87f64.to_radians(), 58f64.to_radians()).unwrap();
    /// assert!((k.fu - 320.0 / (43.5f64.to_radians()).tan()).abs() < 1e-12);
    /// assert_eq!((k.cu, k.cv), (320.0, 180.0));
    /// ```
    ///
    /// # Errors
    /// `width`/`height` must be > 0 and both angles must lie in the open interval (0, π).
    pub fn from_fov(
        width: u32,
        height: u32,
        hfov_rad: f64,
        vfov_rad: f64,
    ) -> Result<Self, CameraError> {
        require_nonzero("width", width)?;
        require_nonzero("height", height)?;
        let fov_ok = |a: f64| a.is_finite() && a > 0.0 && a < std::f64::consts::PI;
        require(fov_ok(hfov_rad), "hfov_rad", hfov_rad, "in (0, π)")?;
        require(fov_ok(vfov_rad), "vfov_rad", vfov_rad, "in (0, π)")?;
        let half_w = f64::from(width) / 2.0;
        let half_h = f64::from(height) / 2.0;
        Self::new(
            width,
            height,
            half_w / (hfov_rad / 2.0).tan(),
            half_h / (vfov_rad / 2.0).tan(),
            half_w,
            half_h,
        )
    }

    /// Checks the invariants documented on [`Intrinsics::new`] (the fields are public, so a value
    /// may have been edited after construction).
    ///
    /// # Errors
    /// The first violated invariant.
    pub fn validate(&self) -> Result<(), CameraError> {
        require_nonzero("width", self.width)?;
        require_nonzero("height", self.height)?;
        require(
            self.fu.is_finite() && self.fu > 0.0,
            "fu",
            self.fu,
            "finite and > 0",
        )?;
        require(
            self.fv.is_finite() && self.fv > 0.0,
            "fv",
            self.fv,
            "finite and > 0",
        )?;
        require(self.cu.is_finite(), "cu", self.cu, "finite")?;
        require(self.cv.is_finite(), "cv", self.cv, "finite")?;
        Ok(())
    }

    /// Horizontal field of view in radians spanned by the image columns `[0, width]`.
    pub fn hfov(&self) -> f64 {
        (self.cu / self.fu).atan() + ((f64::from(self.width) - self.cu) / self.fu).atan()
    }

    /// Vertical field of view in radians spanned by the image rows `[0, height]`.
    pub fn vfov(&self) -> f64 {
        (self.cv / self.fv).atan() + ((f64::from(self.height) - self.cv) / self.fv).atan()
    }

    /// Number of pixels, `width · height`.
    pub fn pixel_count(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

/// How raw 16-bit depth values map to metres. Raw 0 always means "no return".
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthEncoding {
    /// `D = raw · scale` (metres per unit; RealSense uses 0.001).
    Scale(f64),
    /// `D = near + raw/65535 · (far − near)`: the CoppeliaSim depth encoding of the thesis
    /// simulator (Sec. 3.1.7; Listing 3.1 forgets the `near` offset, the equation here does not).
    Normalized {
        /// Depth of raw value 0 in metres (raw 0 itself still means "no return").
        near: f64,
        /// Depth of raw value 65535 in metres.
        far: f64,
    },
}

impl DepthEncoding {
    /// Checks the parameters: `Scale(s)` needs finite `s > 0`; `Normalized` needs finite
    /// `0 ≤ near < far`.
    ///
    /// # Errors
    /// Names `scale`, `near` or `far`.
    pub fn validate(&self) -> Result<(), CameraError> {
        match *self {
            Self::Scale(scale) => require(
                scale.is_finite() && scale > 0.0,
                "scale",
                scale,
                "finite and > 0",
            ),
            Self::Normalized { near, far } => {
                require(
                    near.is_finite() && near >= 0.0,
                    "near",
                    near,
                    "finite and ≥ 0",
                )?;
                require(
                    far.is_finite() && far > near,
                    "far",
                    far,
                    "finite and > near",
                )
            }
        }
    }

    /// Depth in metres of a raw value; `None` for raw 0 ("no return").
    ///
    /// ```rust
    /// use gtd_camera::DepthEncoding;
    /// assert_eq!(DepthEncoding::Scale(0.001).decode(1500), Some(1.5));
    /// assert_eq!(DepthEncoding::Scale(0.001).decode(0), None);
    /// let sim = DepthEncoding::Normalized { near: 0.28, far: 1.5 };
    /// assert_eq!(sim.decode(65535), Some(1.5));
    /// ```
    #[inline]
    pub fn decode(&self, raw: u16) -> Option<f64> {
        if raw == 0 {
            return None;
        }
        let raw = f64::from(raw);
        Some(match *self {
            Self::Scale(scale) => raw * scale,
            Self::Normalized { near, far } => near + raw / f64::from(u16::MAX) * (far - near),
        })
    }

    /// The raw value whose decoded depth is nearest to `depth_m`; `None` when the depth is not
    /// finite or its nearest raw value would be ≤ 0 (0 is reserved for "no return") or > 65535.
    ///
    /// ```rust
    /// use gtd_camera::DepthEncoding;
    /// assert_eq!(DepthEncoding::Scale(0.001).encode(0.5004), Some(500));
    /// assert_eq!(DepthEncoding::Scale(0.001).encode(70.0), None);
    /// ```
    pub fn encode(&self, depth_m: f64) -> Option<u16> {
        let units = match *self {
            Self::Scale(scale) => depth_m / scale,
            Self::Normalized { near, far } => (depth_m - near) / (far - near) * f64::from(u16::MAX),
        };
        let raw = units.round();
        // The range check also rejects NaN (comparisons are false) before the cast.
        if raw >= 1.0 && raw <= f64::from(u16::MAX) {
            // In range and integral, so the conversion is exact.
            Some(raw as u16)
        } else {
            None
        }
    }
}

/// The detection range `[min, max]` in metres (Tab. 3-1; D435i: 0.28 … 1.50 m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeLimits {
    /// Minimum valid depth in metres (inclusive).
    pub min: f64,
    /// Maximum valid depth in metres (inclusive).
    pub max: f64,
}

impl RangeLimits {
    /// A range `[min, max]`.
    ///
    /// # Errors
    /// Requires finite `0 ≤ min < max`; names `range.min` or `range.max`.
    pub fn new(min: f64, max: f64) -> Result<Self, CameraError> {
        let range = Self { min, max };
        range.validate()?;
        Ok(range)
    }

    /// Checks the invariants of [`RangeLimits::new`].
    ///
    /// # Errors
    /// Names `range.min` or `range.max`.
    pub fn validate(&self) -> Result<(), CameraError> {
        require(
            self.min.is_finite() && self.min >= 0.0,
            "range.min",
            self.min,
            "finite and ≥ 0",
        )?;
        require(
            self.max.is_finite() && self.max > self.min,
            "range.max",
            self.max,
            "finite and > range.min",
        )
    }

    /// Whether `depth` lies in `[min, max]` (false for NaN).
    #[inline]
    pub fn contains(&self, depth: f64) -> bool {
        depth >= self.min && depth <= self.max
    }
}

/// A row-major raw depth image: `data[v · width + u]` is column `u`, row `v`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DepthImage {
    width: u32,
    height: u32,
    data: Vec<u16>,
}

impl DepthImage {
    /// Wraps row-major raw data.
    ///
    /// # Errors
    /// Zero `width`/`height`, or `data.len() ≠ width · height`.
    pub fn new(width: u32, height: u32, data: Vec<u16>) -> Result<Self, CameraError> {
        require_nonzero("width", width)?;
        require_nonzero("height", height)?;
        let expected = u64::from(width) * u64::from(height);
        if u64::try_from(data.len()).ok() != Some(expected) {
            return Err(CameraError::DataLength {
                width,
                height,
                expected,
                actual: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// An image of the given size with every pixel set to `raw` (0 = no return).
    ///
    /// # Errors
    /// Zero `width`/`height`, or a pixel count that does not fit in memory addressing.
    pub fn filled(width: u32, height: u32, raw: u16) -> Result<Self, CameraError> {
        require_nonzero("width", width)?;
        require_nonzero("height", height)?;
        let expected = u64::from(width) * u64::from(height);
        let len = usize::try_from(expected).map_err(|_| CameraError::DataLength {
            width,
            height,
            expected,
            actual: usize::MAX,
        })?;
        Ok(Self {
            width,
            height,
            data: vec![raw; len],
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Row-major raw samples.
    pub fn data(&self) -> &[u16] {
        &self.data
    }

    /// Consumes the image, returning its row-major raw samples.
    pub fn into_data(self) -> Vec<u16> {
        self.data
    }

    fn offset(&self, u: u32, v: u32) -> Option<usize> {
        if u < self.width && v < self.height {
            usize::try_from(u64::from(v) * u64::from(self.width) + u64::from(u)).ok()
        } else {
            None
        }
    }

    /// Raw value at column `u`, row `v`; `None` outside the image.
    pub fn get(&self, u: u32, v: u32) -> Option<u16> {
        self.offset(u, v).and_then(|i| self.data.get(i).copied())
    }

    /// Sets the raw value at column `u`, row `v`.
    ///
    /// # Errors
    /// [`CameraError::PixelOutOfBounds`] outside the image.
    pub fn set(&mut self, u: u32, v: u32, raw: u16) -> Result<(), CameraError> {
        let (width, height) = (self.width, self.height);
        let slot = self.offset(u, v).and_then(|i| self.data.get_mut(i));
        match slot {
            Some(slot) => {
                *slot = raw;
                Ok(())
            }
            None => Err(CameraError::PixelOutOfBounds {
                u,
                v,
                width,
                height,
            }),
        }
    }
}

/// A depth camera: intrinsics, depth encoding and detection range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Raw depth → metres.
    pub encoding: DepthEncoding,
    /// Valid depth range; points outside are dropped.
    pub range: RangeLimits,
}

impl Camera {
    /// A camera from validated parts.
    ///
    /// # Errors
    /// The first invalid parameter of `intrinsics`, `encoding` or `range`.
    pub fn new(
        intrinsics: Intrinsics,
        encoding: DepthEncoding,
        range: RangeLimits,
    ) -> Result<Self, CameraError> {
        let camera = Self {
            intrinsics,
            encoding,
            range,
        };
        camera.validate()?;
        Ok(camera)
    }

    /// Checks all parts (the fields are public and may have been edited).
    ///
    /// # Errors
    /// The first invalid parameter.
    pub fn validate(&self) -> Result<(), CameraError> {
        self.intrinsics.validate()?;
        self.encoding.validate()?;
        self.range.validate()
    }

    /// Intel RealSense D435i depth stream as used on SCAR-E (Tab. 3-1): 640 × 360, 87° × 58°,
    /// principal point at the image centre, 0.28 … 1.50 m, `Scale(0.001)` (1 mm per unit, the
    /// RealSense driver's encoding).
    pub fn d435i() -> Self {
        Self::d435i_with_encoding(DepthEncoding::Scale(0.001))
    }

    /// The D435i model of the thesis's CoppeliaSim simulation (Sec. 3.1.5, 3.1.7): as
    /// [`Camera::d435i`] but with `Normalized { near: 0.28, far: 1.50 }`, i.e. the raw range
    /// 0 … 65535 spans the detection range.
    pub fn d435i_simulated() -> Self {
        Self::d435i_with_encoding(DepthEncoding::Normalized {
            near: D435I_MIN_RANGE,
            far: D435I_MAX_RANGE,
        })
    }

    fn d435i_with_encoding(encoding: DepthEncoding) -> Self {
        let (half_w, half_h) = (320.0, 180.0);
        Self {
            intrinsics: Intrinsics {
                width: 640,
                height: 360,
                fu: half_w / (87f64.to_radians() / 2.0).tan(),
                fv: half_h / (58f64.to_radians() / 2.0).tan(),
                cu: half_w,
                cv: half_h,
            },
            encoding,
            range: RangeLimits {
                min: D435I_MIN_RANGE,
                max: D435I_MAX_RANGE,
            },
        }
    }

    /// Eq. 2-12 for continuous pixel coordinates `(u, v)` (column, row; pixel-corner origin, so
    /// the centre of pixel `(i, j)` is `(i + 0.5, j + 0.5)`) at depth `depth` (metres along z):
    /// `(x, y, z) = ((u − c_u)·D/f_u, (v − c_v)·D/f_v, D)`. No range check.
    pub fn back_project_pixel(&self, u: f64, v: f64, depth: f64) -> DVec3 {
        let k = &self.intrinsics;
        DVec3::new((u - k.cu) * depth / k.fu, (v - k.cv) * depth / k.fv, depth)
    }

    /// Back-projects every pixel (sampled at its centre) in row-major order. Raw 0 ("no return")
    /// and depths outside `range` produce no point: they are dropped, never clamped.
    ///
    /// ```rust
    /// use gtd_camera::{Camera, DepthImage};
    /// let camera = Camera::d435i();
    /// let mut image = DepthImage::filled(640, 360, 0).unwrap();
    /// image.set(320, 180, 1200).unwrap(); // 1.2 m, just right of and below the optical axis
    /// image.set(0, 0, 2000).unwrap(); // 2.0 m: beyond the 1.5 m range, dropped
    /// let points = camera.back_project(&image).unwrap();
    /// assert_eq!(points.len(), 1);
    /// assert!((points[0].z - 1.2).abs() < 1e-12);
    /// ```
    ///
    /// # Errors
    /// The image size differs from the intrinsics, or the camera parameters are invalid.
    pub fn back_project(&self, image: &DepthImage) -> Result<Vec<DVec3>, CameraError> {
        let mut points = Vec::new();
        self.back_project_into(image, &mut points)?;
        Ok(points)
    }

    /// As [`Camera::back_project`], appending to `out` (lets callers reuse one allocation).
    ///
    /// # Errors
    /// As [`Camera::back_project`]; `out` is unchanged on error.
    pub fn back_project_into(
        &self,
        image: &DepthImage,
        out: &mut Vec<DVec3>,
    ) -> Result<(), CameraError> {
        self.back_project_rows(image, 0..self.intrinsics.height, |p| out.push(p))
    }

    /// Visits the points of image rows `rows` (clamped to the image) in the order of
    /// [`Camera::back_project`], without collecting them: `visit` gets exactly the points
    /// `back_project` returns for those rows, bit for bit. Lets a caller fuse the back-projection
    /// with what it does next (the merge stage transforms and bins them) over bands of rows.
    ///
    /// ```rust
    /// use gtd_camera::{Camera, DepthImage};
    /// let camera = Camera::d435i();
    /// let image = DepthImage::filled(640, 360, 1000).unwrap();
    /// let mut count = 0;
    /// camera.back_project_rows(&image, 10..12, |_| count += 1).unwrap();
    /// assert_eq!(count, 2 * 640);
    /// ```
    ///
    /// # Errors
    /// As [`Camera::back_project`]; nothing is visited on error.
    pub fn back_project_rows(
        &self,
        image: &DepthImage,
        rows: std::ops::Range<u32>,
        mut visit: impl FnMut(DVec3),
    ) -> Result<(), CameraError> {
        self.validate()?;
        let k = &self.intrinsics;
        if image.width != k.width || image.height != k.height {
            return Err(CameraError::ImageSizeMismatch {
                image_width: image.width,
                image_height: image.height,
                camera_width: k.width,
                camera_height: k.height,
            });
        }
        // Per-column and per-row ray slopes are shared by the whole image.
        let column_slope: Vec<f64> = (0..k.width)
            .map(|i| (f64::from(i) + 0.5 - k.cu) / k.fu)
            .collect();
        let width = column_slope.len();
        let first = rows.start.min(k.height);
        let end = rows.end.clamp(first, k.height);
        let skip = first as usize * width;
        let band = image
            .data
            .get(skip..end as usize * width)
            .unwrap_or_default();
        for (row, samples) in (first..end).zip(band.chunks_exact(width)) {
            let row_slope = (f64::from(row) + 0.5 - k.cv) / k.fv;
            for (&raw, &x_slope) in samples.iter().zip(&column_slope) {
                let Some(depth) = self.encoding.decode(raw) else {
                    continue;
                };
                if self.range.contains(depth) {
                    visit(DVec3::new(x_slope * depth, row_slope * depth, depth));
                }
            }
        }
        Ok(())
    }

    /// Projects an optical-frame point to continuous pixel coordinates `(u, v)` — the inverse of
    /// [`Camera::back_project_pixel`]: `u = f_u·x/z + c_u`, `v = f_v·y/z + c_v`. `None` when
    /// `z ≤ 0` or anything is non-finite. The result may lie outside the image.
    pub fn project(&self, p: DVec3) -> Option<(f64, f64)> {
        if !p.is_finite() || p.z <= 0.0 {
            return None;
        }
        let k = &self.intrinsics;
        let u = k.fu * p.x / p.z + k.cu;
        let v = k.fv * p.y / p.z + k.cv;
        (u.is_finite() && v.is_finite()).then_some((u, v))
    }

    /// The pixel `(column, row)` containing the projection of `p`, if it lies inside the image.
    pub fn pixel_of(&self, p: DVec3) -> Option<(u32, u32)> {
        let (u, v) = self.project(p)?;
        let (w, h) = (
            f64::from(self.intrinsics.width),
            f64::from(self.intrinsics.height),
        );
        if u >= 0.0 && u < w && v >= 0.0 && v < h {
            // Both are in [0, 2^32), so the truncating casts are exact floors.
            Some((u.floor() as u32, v.floor() as u32))
        } else {
            None
        }
    }
}

/// Minimum detection distance of the D435i model in metres (Tab. 3-1).
pub const D435I_MIN_RANGE: f64 = 0.28;
/// Maximum detection distance of the D435i model in metres (Tab. 3-1).
pub const D435I_MAX_RANGE: f64 = 1.50;

/// A rigid transform `p_out = R·p_in + t` (column vectors; Eq. 3-1 … 3-3 written with the point
/// on the right). For camera extrinsics, `p_in` is in the optical frame and `p_out` in the robot
/// frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation `t` (the origin of the inner frame expressed in the outer frame).
    pub translation: DVec3,
    /// Rotation `R` as a unit quaternion.
    pub rotation: DQuat,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose {
        translation: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
    };

    /// Pose from Euler angles in the order of Eq. 3-1: `R = Rz(yaw)·Ry(pitch)·Rx(roll)` (roll
    /// about x applied first, yaw about z last; right-hand rule, so positive pitch tips +x toward
    /// −z). Non-finite inputs give a non-finite pose; use [`Pose::validate`] when that matters.
    ///
    /// ```rust
    /// use gtd_camera::Pose;
    /// use glam::DVec3;
    /// let pose = Pose::from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2, DVec3::new(1.0, 0.0, 0.0));
    /// let p = pose.transform_point(DVec3::X);
    /// assert!((p - DVec3::new(1.0, 1.0, 0.0)).length() < 1e-12);
    /// ```
    pub fn from_euler(roll: f64, pitch: f64, yaw: f64, translation: DVec3) -> Pose {
        let rotation = DQuat::from_rotation_z(yaw)
            * DQuat::from_rotation_y(pitch)
            * DQuat::from_rotation_x(roll);
        Pose {
            translation,
            rotation,
        }
    }

    /// Pose from a quaternion (normalised here) and a translation.
    ///
    /// # Errors
    /// A zero-length or non-finite quaternion, or a non-finite translation.
    pub fn from_quaternion(q: DQuat, translation: DVec3) -> Result<Pose, CameraError> {
        let length = q.length();
        if !q.is_finite() || !length.is_finite() || length <= 0.0 {
            return Err(CameraError::InvalidQuaternion {
                quaternion: q.to_array(),
            });
        }
        if !translation.is_finite() {
            return Err(CameraError::InvalidTranslation {
                translation: translation.to_array(),
            });
        }
        Ok(Pose {
            translation,
            rotation: q / length,
        })
    }

    /// Pose from a rotation matrix (orthonormalised through its quaternion) and a translation.
    ///
    /// # Errors
    /// A non-finite matrix or one that yields no valid rotation, or a non-finite translation.
    pub fn from_rotation_matrix(rotation: DMat3, translation: DVec3) -> Result<Pose, CameraError> {
        let det = rotation.determinant();
        if !rotation.is_finite() || !det.is_finite() || det <= 0.0 {
            return Err(CameraError::InvalidParameter {
                name: "rotation matrix determinant",
                value: det,
                requirement: "finite and > 0 (a proper rotation)",
            });
        }
        Self::from_quaternion(DQuat::from_mat3(&rotation), translation)
    }

    /// Checks that the pose is finite with a unit quaternion (within 1e-9).
    ///
    /// # Errors
    /// [`CameraError::InvalidQuaternion`] or [`CameraError::InvalidTranslation`].
    pub fn validate(&self) -> Result<(), CameraError> {
        if !self.rotation.is_finite() || (self.rotation.length() - 1.0).abs() > 1e-9 {
            return Err(CameraError::InvalidQuaternion {
                quaternion: self.rotation.to_array(),
            });
        }
        if !self.translation.is_finite() {
            return Err(CameraError::InvalidTranslation {
                translation: self.translation.to_array(),
            });
        }
        Ok(())
    }

    /// `R·p + t`.
    #[inline]
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// `R·v` (directions are not translated).
    #[inline]
    pub fn transform_vector(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }

    /// The inverse transform: `p_in = Rᵀ·(p_out − t)`.
    pub fn inverse(&self) -> Pose {
        let rotation = self.rotation.inverse();
        Pose {
            translation: -(rotation * self.translation),
            rotation,
        }
    }

    /// `self ∘ inner`: the pose that applies `inner` first, then `self`.
    pub fn compose(&self, inner: &Pose) -> Pose {
        Pose {
            translation: self.rotation * inner.translation + self.translation,
            rotation: (self.rotation * inner.rotation).normalize(),
        }
    }

    /// The rotation as a matrix `R` (columns are the inner frame's axes in the outer frame).
    pub fn rotation_matrix(&self) -> DMat3 {
        DMat3::from_quat(self.rotation)
    }

    /// Euler angles `(roll, pitch, yaw)` with `R = Rz(yaw)·Ry(pitch)·Rx(roll)`, pitch in
    /// `[−π/2, π/2]`, roll and yaw in `(−π, π]`. At gimbal lock (|pitch| = π/2) roll is 0.
    pub fn to_euler(&self) -> (f64, f64, f64) {
        let m = self.rotation_matrix();
        // m.col(c)[r] is element (r, c); Eq. 3-1 gives m20 = −sin β, m21 = sin α cos β, ...
        let cos_pitch = m.x_axis.x.hypot(m.x_axis.y);
        let pitch = (-m.x_axis.z).atan2(cos_pitch);
        if cos_pitch > 1e-12 {
            let roll = m.y_axis.z.atan2(m.z_axis.z);
            let yaw = m.x_axis.y.atan2(m.x_axis.x);
            (roll, pitch, yaw)
        } else {
            // Only yaw ∓ roll is defined: put it all in yaw.
            let yaw = (-m.y_axis.x).atan2(m.y_axis.y);
            (0.0, pitch, yaw)
        }
    }
}

#[cfg(test)]
mod tests;
