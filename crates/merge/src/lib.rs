//! Cloud merge: back-projects the depth images of a multi-camera rig, transforms every camera's
//! points into the robot frame and concatenates them; plus the clean-up filters that follow
//! (SRL-GTD stage 2).
//!
//! Implements thesis Sec. 3.1.8 (Eq. 3-1 … 3-4):
//!
//! * [`Rig`] — a list of [`MountedCamera`]s, each a [`Camera`] with an extrinsic [`Pose`]
//!   optical frame → robot frame. [`Rig::scar_e`] is the six-camera ring of SCAR-E (Fig. 3-8).
//! * [`merge`] — `p_R = R·p_C + t` for every point of every camera (Eq. 3-3; the thesis writes the
//!   point as a row vector, `P_C·T`), concatenated in camera order (Eq. 3-4).
//! * [`retain_finite`] — drops non-finite points.
//! * [`voxel_downsample`] — voxel-grid centroid filter (one point per occupied leaf, at the
//!   centroid of its points), the first "downsampling" step of the pipeline.
//! * [`ScannedRig`] / [`merge_downsample`] — the three in one for the real-time cycle: the
//!   images back-projected and transformed in parallel bands of rows into one buffer, counted
//!   and bounded on the way, and the bands binned straight into the downsampling as runs of
//!   same-leaf points; bit for bit `voxel_downsample` of the merged cloud's finite points.
//!
//! # Frames
//!
//! Optical frame: x right, y down, z forward. Robot frame (REP-103): x forward, y left, z up.
//! A camera at yaw `ψ` and downward pitch `θ` looks along
//! `(cos θ·cos ψ, cos θ·sin ψ, −sin θ)`; see [`outward_camera_pose`].
//!
//! ```rust
//! use gtd_camera::DepthImage;
//! use gtd_merge::{merge, voxel_downsample, Rig};
//!
//! let rig = Rig::scar_e();
//! // Every camera sees something 1 m away along every ray.
//! let images: Vec<DepthImage> =
//!     rig.cameras.iter().map(|_| DepthImage::filled(640, 360, 1000).unwrap()).collect();
//! let cloud = merge(&rig, &images).unwrap();
//! assert_eq!(cloud.len(), 6 * 640 * 360);
//! let sparse = voxel_downsample(&cloud, 0.05).unwrap();
//! assert!(sparse.len() < cloud.len());
//! ```

use glam::{DMat3, DVec3};
use gtd_camera::{Camera, CameraError, DepthImage, Pose};
use rayon::prelude::*;
use thiserror::Error;

/// Errors of the merge stage. Every message names the parameter, camera or count at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MergeError {
    /// A rig needs at least one camera.
    #[error("rig has no cameras: at least one is required")]
    NoCameras,
    /// Two cameras of a rig share a name.
    #[error("rig camera name `{name}` is used more than once")]
    DuplicateCameraName {
        /// The repeated name.
        name: String,
    },
    /// The number of images differs from the number of cameras.
    #[error("got {actual} depth images for a rig of {expected} cameras (one image per camera, in rig order)")]
    ImageCountMismatch {
        /// Number of cameras in the rig.
        expected: usize,
        /// Number of images given.
        actual: usize,
    },
    /// A camera, its pose or its image is invalid (e.g. the image has the wrong size).
    #[error("camera `{camera}`: {source}")]
    Camera {
        /// Name of the camera.
        camera: String,
        /// What is wrong.
        #[source]
        source: CameraError,
    },
    /// A rig or filter parameter is invalid.
    #[error("invalid {name} = {value}: must be {requirement}")]
    InvalidParameter {
        /// Parameter name, e.g. `"leaf"`, `"radius_m"`.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// An input point has a NaN or infinite coordinate.
    #[error("point {index} is not finite: {point:?} (call retain_finite first)")]
    NonFinitePoint {
        /// Index of the first offending point.
        index: usize,
        /// Its coordinates.
        point: [f64; 3],
    },
    /// The voxel grid over the cloud's bounding box would need too many leaves.
    #[error(
        "voxel grid of leaf {leaf} m over the cloud's bounding box needs {dims:?} = {leaves:e} leaves, more than 2^63"
    )]
    GridTooLarge {
        /// Leaf size in metres.
        leaf: f64,
        /// Leaves per axis (x, y, z), as floating point because they may not fit an integer.
        dims: [f64; 3],
        /// Total number of leaves.
        leaves: f64,
    },
    /// A point lies below the anchor of [`voxel_downsample_anchored`] on some axis.
    #[error("point {index} = {point:?} lies below the leaf grid's anchor {anchor:?}")]
    BelowAnchor {
        /// Index of the first offending point.
        index: usize,
        /// Its coordinates.
        point: [f64; 3],
        /// The anchor.
        anchor: [f64; 3],
    },
}

/// A camera with its extrinsic pose: optical frame (x right, y down, z forward) → robot frame
/// (REP-103: x forward, y left, z up), `p_R = R·p_C + t`.
#[derive(Debug, Clone, PartialEq)]
pub struct MountedCamera {
    /// Unique name within the rig.
    pub name: String,
    /// Intrinsics, encoding and range.
    pub camera: Camera,
    /// Optical → robot transform.
    pub pose: Pose,
}

/// Extrinsic pose (optical → robot frame) of a camera at `position` that looks horizontally
/// outward along yaw `yaw_rad` (about robot +z, 0 = robot +x, counter-clockwise seen from above)
/// and is tilted down by `pitch_down_rad` (positive = looking at the ground), with no roll.
///
/// The optical axes in the robot frame are, with `ψ = yaw`, `θ = pitch_down`:
/// * z (forward) `= (cos θ·cos ψ, cos θ·sin ψ, −sin θ)`,
/// * x (right)   `= (sin ψ, −cos ψ, 0)` — image rows stay horizontal,
/// * y (down)    `= z × x = (−sin θ·cos ψ, −sin θ·sin ψ, −cos θ)`.
///
/// Equivalently `R = Rz(ψ)·Ry(θ)·R₀` with `R₀ = Rz(−π/2)·Rx(−π/2)`, the optical → "x forward,
/// z up" change of axes.
///
/// ```rust
/// use gtd_merge::outward_camera_pose;
/// use glam::DVec3;
/// let pose = outward_camera_pose(0.0, 0.0, DVec3::ZERO);
/// // The optical axis of an unpitched camera at yaw 0 is robot +x; image "down" is robot −z.
/// assert!((pose.transform_vector(DVec3::Z) - DVec3::X).length() < 1e-12);
/// assert!((pose.transform_vector(DVec3::Y) + DVec3::Z).length() < 1e-12);
/// ```
pub fn outward_camera_pose(yaw_rad: f64, pitch_down_rad: f64, position: DVec3) -> Pose {
    let (sin_yaw, cos_yaw) = yaw_rad.sin_cos();
    let (sin_pitch, cos_pitch) = pitch_down_rad.sin_cos();
    let forward = DVec3::new(cos_pitch * cos_yaw, cos_pitch * sin_yaw, -sin_pitch);
    let right = DVec3::new(sin_yaw, -cos_yaw, 0.0);
    let down = forward.cross(right);
    let matrix = DMat3::from_cols(right, down, forward);
    Pose {
        translation: position,
        rotation: glam::DQuat::from_mat3(&matrix).normalize(),
    }
}

/// A multi-camera rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// The cameras; [`merge`] takes one image per camera in this order.
    pub cameras: Vec<MountedCamera>,
}

/// Downward pitch of the SCAR-E cameras in [`Rig::scar_e`] (a rig parameter; the thesis does not
/// give it): 30°.
pub const SCAR_E_PITCH_DOWN_RAD: f64 = std::f64::consts::FRAC_PI_6;
/// Horizontal distance of the SCAR-E cameras from the body centre in metres (Sec. 3.1.8).
pub const SCAR_E_RADIUS_M: f64 = 0.20;
/// Number of SCAR-E cameras (Sec. 3.1.8).
pub const SCAR_E_CAMERA_COUNT: usize = 6;

impl Rig {
    /// A rig from mounted cameras.
    ///
    /// # Errors
    /// No cameras, a repeated name, or an invalid camera or pose (named).
    pub fn new(cameras: Vec<MountedCamera>) -> Result<Rig, MergeError> {
        if cameras.is_empty() {
            return Err(MergeError::NoCameras);
        }
        let mut names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
        names.sort_unstable();
        if let Some(pair) = names.windows(2).find(|pair| pair.first() == pair.get(1)) {
            let name = pair.first().copied().unwrap_or_default().to_owned();
            return Err(MergeError::DuplicateCameraName { name });
        }
        for mounted in &cameras {
            let named = |source| MergeError::Camera {
                camera: mounted.name.clone(),
                source,
            };
            mounted.camera.validate().map_err(named)?;
            mounted.pose.validate().map_err(named)?;
        }
        Ok(Rig { cameras })
    }

    /// The SCAR-E rig (Sec. 3.1.8, Fig. 3-8): six [`Camera::d435i`] cameras (640 × 360,
    /// 87° × 58°, 0.28 … 1.50 m) named `cam0` … `cam5`, camera `k` at yaw `k·60°`, 0.20 m from
    /// the body centre horizontally (z = 0), looking outward, pitched down 30°. For the
    /// thesis simulator's normalised depth encoding use
    /// `Rig::ring(Camera::d435i_simulated(), 6, SCAR_E_PITCH_DOWN_RAD, SCAR_E_RADIUS_M)`.
    ///
    /// ```rust
    /// let rig = gtd_merge::Rig::scar_e();
    /// assert_eq!(rig.cameras.len(), 6);
    /// assert_eq!(rig.cameras[1].name, "cam1");
    /// ```
    pub fn scar_e() -> Rig {
        Self::scar_e_with(SCAR_E_PITCH_DOWN_RAD, SCAR_E_RADIUS_M)
    }

    /// The SCAR-E ring with another downward pitch (radians) and radius (metres). Non-finite
    /// arguments give non-finite poses (use [`Rig::ring`] for a checked variant).
    pub fn scar_e_with(pitch_down_rad: f64, radius_m: f64) -> Rig {
        Rig {
            cameras: ring_cameras(
                Camera::d435i(),
                SCAR_E_CAMERA_COUNT,
                pitch_down_rad,
                radius_m,
            ),
        }
    }

    /// `count` identical cameras named `cam0` … evenly spaced in yaw (camera `k` at
    /// `k·2π/count`), each `radius_m` from the origin in the z = 0 plane, looking outward and
    /// pitched down by `pitch_down_rad` (see [`outward_camera_pose`]).
    ///
    /// # Errors
    /// `count` = 0, non-finite pitch, negative or non-finite radius, or an invalid camera.
    pub fn ring(
        camera: Camera,
        count: usize,
        pitch_down_rad: f64,
        radius_m: f64,
    ) -> Result<Rig, MergeError> {
        if !pitch_down_rad.is_finite() {
            return Err(MergeError::InvalidParameter {
                name: "pitch_down_rad",
                value: pitch_down_rad,
                requirement: "finite",
            });
        }
        if !(radius_m.is_finite() && radius_m >= 0.0) {
            return Err(MergeError::InvalidParameter {
                name: "radius_m",
                value: radius_m,
                requirement: "finite and ≥ 0",
            });
        }
        Rig::new(ring_cameras(camera, count, pitch_down_rad, radius_m))
    }

    /// The camera names in rig order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.cameras.iter().map(|c| c.name.as_str())
    }
}

fn ring_cameras(
    camera: Camera,
    count: usize,
    pitch_down_rad: f64,
    radius_m: f64,
) -> Vec<MountedCamera> {
    (0..count)
        .map(|k| {
            // Exact multiples of 60° for the six-camera ring come from k·τ/count in f64.
            let yaw = std::f64::consts::TAU * k as f64 / count as f64;
            let position = radius_m * DVec3::new(yaw.cos(), yaw.sin(), 0.0);
            MountedCamera {
                name: format!("cam{k}"),
                camera,
                pose: outward_camera_pose(yaw, pitch_down_rad, position),
            }
        })
        .collect()
}

/// Back-projects each camera's image and transforms its points into the robot frame, keeping
/// them per camera (rig order). Cameras are processed in parallel.
///
/// # Errors
/// As [`merge`].
pub fn merge_per_camera(rig: &Rig, images: &[DepthImage]) -> Result<Vec<Vec<DVec3>>, MergeError> {
    if images.len() != rig.cameras.len() {
        return Err(MergeError::ImageCountMismatch {
            expected: rig.cameras.len(),
            actual: images.len(),
        });
    }
    rig.cameras
        .par_iter()
        .zip(images.par_iter())
        .map(|(mounted, image)| {
            let named = |source| MergeError::Camera {
                camera: mounted.name.clone(),
                source,
            };
            mounted.pose.validate().map_err(named)?;
            // Back-projection and transform in one pass (the same points as transforming
            // `back_project`'s output).
            let mut points = Vec::new();
            let pose = mounted.pose;
            mounted
                .camera
                .back_project_rows(image, 0..mounted.camera.intrinsics.height, |p| {
                    points.push(pose.transform_point(p));
                })
                .map_err(named)?;
            Ok(points)
        })
        // Indexed parallel collect keeps rig order, and the first error in rig order wins.
        .collect::<Vec<Result<Vec<DVec3>, MergeError>>>()
        .into_iter()
        .collect()
}

/// Merges a rig's depth images into one robot-frame cloud: one image per camera in rig order,
/// each back-projected (Eq. 2-12), transformed `p_R = R·p_C + t` (Eq. 3-3) and concatenated in
/// camera order (Eq. 3-4). Cameras are processed in parallel; the output order is fixed.
///
/// # Errors
/// [`MergeError::ImageCountMismatch`] when `images.len()` differs from the camera count;
/// [`MergeError::Camera`] naming the camera whose image has the wrong size (or whose parameters
/// are invalid).
pub fn merge(rig: &Rig, images: &[DepthImage]) -> Result<Vec<DVec3>, MergeError> {
    let per_camera = merge_per_camera(rig, images)?;
    Ok(per_camera.concat())
}

/// What [`merge_downsample`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct MergedDownsample {
    /// Points of the merged cloud, as many as [`merge`] returns.
    pub merged: usize,
    /// Of these, the points with a non-finite coordinate (left out, as by [`retain_finite`]).
    pub non_finite: usize,
    /// The downsampled cloud: bit for bit `voxel_downsample` of the merged cloud's finite
    /// points.
    pub points: Vec<DVec3>,
}

/// Image rows per band of `band_pixels` pixels (at least one row).
fn band_rows(width: u32, band_pixels: usize) -> u32 {
    u32::try_from(band_pixels)
        .unwrap_or(u32::MAX)
        .checked_div(width)
        .unwrap_or(1)
        .max(1)
}

/// One band of image rows of one camera.
struct Band<'a> {
    mounted: &'a MountedCamera,
    image: &'a DepthImage,
    rows: std::ops::Range<u32>,
}

impl Band<'_> {
    /// Pixels in the band (an upper bound of its points).
    fn pixels(&self) -> usize {
        let width = self.mounted.camera.intrinsics.width as usize;
        width * self.rows.len()
    }

    /// Visits the band's robot-frame points in `merge`'s order (the camera was validated).
    fn for_each_point(&self, mut visit: impl FnMut(DVec3)) {
        let pose = self.mounted.pose;
        // Validated by `ScannedRig::scan` first, so this cannot fail; on failure nothing is
        // visited.
        let _ = self
            .mounted
            .camera
            .back_project_rows(self.image, self.rows.clone(), |p| {
                visit(pose.transform_point(p));
            });
    }
}

/// [`merge`], [`retain_finite`] and [`voxel_downsample`] in one, without the concatenated
/// cloud (1.4 M points, 33 MB for the SCAR-E rig) and the passes over it: [`ScannedRig::scan`],
/// then [`ScannedRig::downsample`]. The result equals `voxel_downsample(&finite, leaf)` with
/// `finite` the merged cloud after `retain_finite`, bit for bit, whatever the thread count.
///
/// ```rust
/// use gtd_camera::DepthImage;
/// use gtd_merge::{merge, merge_downsample, voxel_downsample, Rig};
///
/// let rig = Rig::scar_e();
/// let images: Vec<DepthImage> =
///     rig.cameras.iter().map(|_| DepthImage::filled(640, 360, 1000).unwrap()).collect();
/// let fused = merge_downsample(&rig, &images, 0.05).unwrap();
/// let cloud = merge(&rig, &images).unwrap();
/// assert_eq!(fused.merged, cloud.len());
/// assert_eq!(fused.points, voxel_downsample(&cloud, 0.05).unwrap());
/// ```
///
/// # Errors
/// Those of [`merge`] (checked first), then those of [`voxel_downsample`] for the finite
/// points (an invalid `leaf`, a grid of more than 2^63 leaves).
pub fn merge_downsample(
    rig: &Rig,
    images: &[DepthImage],
    leaf: f64,
) -> Result<MergedDownsample, MergeError> {
    let scan = ScannedRig::scan(rig, images)?;
    Ok(MergedDownsample {
        merged: scan.merged(),
        non_finite: scan.non_finite(),
        points: scan.downsample(leaf)?,
    })
}

/// A rig's merged cloud, held as bands of image rows with its counts and bounding box: the
/// first pass of [`merge_downsample`]. [`ScannedRig::scan`] back-projects and transforms every
/// pixel in one pass, in parallel over bands of about 2^15 pixels, keeping each band's finite
/// points and folding the bounding box on the way; [`ScannedRig::downsample`] bins the bands
/// straight into the downsampling's bucket sort (no concatenated cloud, no separate finiteness
/// and bounds passes over it). A leaf's centroid depends only on its set of points (see
/// [`voxel_downsample`]), not on how the cloud is chunked, so the bands change no bit of the
/// result.
#[derive(Debug, Clone, PartialEq)]
pub struct ScannedRig {
    /// A slot per pixel; band `b`'s points are `buffer[ranges[b]]`.
    buffer: Vec<DVec3>,
    ranges: Vec<std::ops::Range<usize>>,
    merged: usize,
    non_finite: usize,
    bounds: Option<Bounds>,
}

/// Per-axis minimum and maximum of a set of points.
type Bounds = (DVec3, DVec3);

impl ScannedRig {
    /// Validates the rig's images as [`merge`] does, then back-projects and transforms them.
    ///
    /// # Errors
    /// As [`merge`].
    pub fn scan(rig: &Rig, images: &[DepthImage]) -> Result<Self, MergeError> {
        Self::scan_banded(rig, images, CHUNK_LEN)
    }

    /// [`ScannedRig::scan`] over bands of about `band_pixels` pixels (the tests vary it).
    fn scan_banded(
        rig: &Rig,
        images: &[DepthImage],
        band_pixels: usize,
    ) -> Result<Self, MergeError> {
        if images.len() != rig.cameras.len() {
            return Err(MergeError::ImageCountMismatch {
                expected: rig.cameras.len(),
                actual: images.len(),
            });
        }
        let mut bands = Vec::new();
        for (mounted, image) in rig.cameras.iter().zip(images) {
            let named = |source| MergeError::Camera {
                camera: mounted.name.clone(),
                source,
            };
            mounted.pose.validate().map_err(named)?;
            // Validates the camera and the image size, visiting no row.
            mounted
                .camera
                .back_project_rows(image, 0..0, |_| {})
                .map_err(named)?;
            let height = mounted.camera.intrinsics.height;
            let step = band_rows(mounted.camera.intrinsics.width, band_pixels);
            let mut first = 0;
            while first < height {
                let end = first.saturating_add(step).min(height);
                bands.push(Band {
                    mounted,
                    image,
                    rows: first..end,
                });
                first = end;
            }
        }
        // One buffer of a slot per pixel, each band writing its points at the start of its
        // pixels' range: one large allocation (the kernel can back it with huge pages) instead
        // of many band-sized ones that fault in every 4 KiB page each frame.
        let mut buffer = vec![DVec3::ZERO; bands.iter().map(Band::pixels).sum()];
        let mut slices = Vec::with_capacity(bands.len());
        let mut rest = buffer.as_mut_slice();
        for band in &bands {
            let (slice, tail) = rest.split_at_mut(band.pixels().min(rest.len()));
            slices.push(slice);
            rest = tail;
        }
        let per_band: Vec<(usize, usize, Option<Bounds>)> = bands
            .par_iter()
            .zip(slices)
            .map(|(band, slots)| {
                let (mut count, mut non_finite) = (0usize, 0usize);
                let mut bounds: Option<Bounds> = None;
                band.for_each_point(|p| {
                    if !p.is_finite() {
                        non_finite += 1;
                        return;
                    }
                    if let Some(slot) = slots.get_mut(count) {
                        *slot = p;
                        count += 1;
                    }
                    bounds = Some(match bounds {
                        Some((lo, hi)) => (lo.min(p), hi.max(p)),
                        None => (p, p),
                    });
                });
                (count, non_finite, bounds)
            })
            .collect();
        let non_finite: usize = per_band.iter().map(|b| b.1).sum();
        let merged = non_finite + per_band.iter().map(|b| b.0).sum::<usize>();
        let bounds = per_band
            .iter()
            .filter_map(|b| b.2)
            .reduce(|(lo_a, hi_a), (lo_b, hi_b)| (lo_a.min(lo_b), hi_a.max(hi_b)));
        let mut start = 0;
        let ranges = bands
            .iter()
            .zip(&per_band)
            .map(|(band, &(count, _, _))| {
                let range = start..start + count;
                start += band.pixels();
                range
            })
            .collect();
        Ok(Self {
            buffer,
            ranges,
            merged,
            non_finite,
            bounds,
        })
    }

    /// The bands' points, in rig and row order.
    fn bands(&self) -> impl Iterator<Item = &[DVec3]> {
        self.ranges
            .iter()
            .map(|range| self.buffer.get(range.clone()).unwrap_or_default())
    }

    /// Points of the merged cloud, as many as [`merge`] returns.
    pub fn merged(&self) -> usize {
        self.merged
    }

    /// Of these, the points with a non-finite coordinate.
    pub fn non_finite(&self) -> usize {
        self.non_finite
    }

    /// The merged cloud's finite points in [`merge`]'s order: `merge` then [`retain_finite`].
    pub fn finite_points(&self) -> Vec<DVec3> {
        let mut points = Vec::with_capacity(self.merged - self.non_finite);
        for band in self.bands() {
            points.extend_from_slice(band);
        }
        points
    }

    /// [`voxel_downsample`] of [`ScannedRig::finite_points`], bit for bit, without collecting
    /// them: each band is one chunk of the bucket sort, and each run of consecutive points of
    /// one leaf (neighbouring pixels mostly are) enters it as one entry holding the integer
    /// sums of their offsets, which the centroid adds up exactly as it adds up points.
    ///
    /// # Errors
    /// As [`voxel_downsample`].
    pub fn downsample(&self, leaf: f64) -> Result<Vec<DVec3>, MergeError> {
        if !leaf.is_finite() || leaf <= 0.0 {
            return Err(MergeError::InvalidParameter {
                name: "leaf",
                value: leaf,
                requirement: "finite and > 0",
            });
        }
        let Some((min, max)) = self.bounds else {
            return Ok(Vec::new());
        };
        let (grid, key_bits) = leaf_grid(leaf, min, max)?;
        let plan = BucketPlan::new(key_bits);
        let bands: Vec<&[DVec3]> = self.bands().collect();
        let chunks: Vec<SortedChunk<RunEntry>> = bands
            .par_iter()
            .map_init(Vec::new, |runs, band| plan.sort_runs(band, runs, &grid))
            .collect();
        Ok(plan.group(&chunks, &grid))
    }
}

/// Removes every point with a NaN or infinite coordinate, keeping the order of the rest.
/// Returns how many were removed.
///
/// ```rust
/// use glam::DVec3;
/// let mut cloud = vec![DVec3::ONE, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::ZERO];
/// assert_eq!(gtd_merge::retain_finite(&mut cloud), 1);
/// assert_eq!(cloud, vec![DVec3::ONE, DVec3::ZERO]);
/// ```
pub fn retain_finite(points: &mut Vec<DVec3>) -> usize {
    let before = points.len();
    points.retain(|p| p.is_finite());
    before - points.len()
}

/// Sub-leaf resolution of the centroid accumulator: a point's offset inside its leaf is
/// quantised to `leaf / 2^52` (below f64 resolution of the offset itself) and summed in integers.
/// Integer sums are associative, which makes the centroid bit-for-bit independent of input order
/// and unchanged when points are duplicated.
const FRACTION_BITS: i32 = 52;
/// Largest number of leaves a grid may have (leaf keys are `u64` linear indices).
const MAX_LEAVES: u64 = 1 << 63;
/// Fewest and most bits of the leaf-key digit that partitions the points into buckets (the top
/// bits of the key): 2^11 … 2^12 buckets keep the per-chunk scatter in cache while each chunk's
/// piece of a bucket stays long enough to read efficiently. Within these limits the digit is as
/// narrow as lets the rest of the key, the offset inside the bucket, fit [`COUNTING_BITS`].
const MIN_BUCKET_BITS: u32 = 11;
/// See [`MIN_BUCKET_BITS`].
const MAX_BUCKET_BITS: u32 = 12;
/// Bucket key offsets up to this many bits are grouped by one in-cache counting pass (≤ 2^12
/// counters); wider offsets (very fine leaves over large clouds) fall back to a comparison sort
/// of the bucket.
const COUNTING_BITS: u32 = 12;
/// Points per chunk of the key and scatter passes. A constant, so the chunking (and with it
/// every intermediate) is the same whatever the thread count.
const CHUNK_LEN: usize = 1 << 15;

/// Leaf geometry shared by the key and centroid computations (which must agree bit for bit).
struct LeafGrid {
    min: DVec3,
    leaf: f64,
    dims: [u64; 3],
}

impl LeafGrid {
    /// `(p − min)/leaf`: non-negative for every point of the cloud.
    fn scaled(&self, p: DVec3) -> DVec3 {
        (p - self.min) / self.leaf
    }

    /// Per-axis leaf index of a scaled position. Truncation is the floor here (values are ≥ 0)
    /// and avoids a libm call per coordinate; the `min` only guards against rounding.
    /// Converting through i64 takes one instruction (u64 needs several without AVX-512) and
    /// changes nothing: values ≥ 2^63 saturate to `i64::MAX` ≥ `n − 1` and are clamped anyway.
    fn cell(&self, scaled: DVec3) -> [u64; 3] {
        let [nx, ny, nz] = self.dims;
        let floor = |v: f64| (v as i64).max(0) as u64;
        [
            floor(scaled.x).min(nx - 1),
            floor(scaled.y).min(ny - 1),
            floor(scaled.z).min(nz - 1),
        ]
    }

    /// Linear leaf index, x fastest.
    fn key(&self, [ix, iy, iz]: [u64; 3]) -> u64 {
        let [nx, ny, _] = self.dims;
        ix + nx * (iy + ny * iz)
    }
}

/// Voxel-grid centroid filter: one output point per occupied leaf, at the centroid of the input
/// points in it.
///
/// The grid origin is the per-axis minimum of the cloud; a point lies in leaf
/// `floor((p − min)/leaf)` per axis. The output is sorted by leaf index, z slowest and x fastest
/// (linear index `ix + nx·(iy + ny·iz)` with `n = floor((max − min)/leaf) + 1`). The centroid is
/// accumulated in integer units of `leaf·2^-52` relative to the leaf corner, so it is exact to
/// f64 resolution and bit-for-bit independent of the input order and of duplicated points; a
/// leaf whose points are all identical (e.g. a single point) returns that point exactly. Never
/// more points out than in. Work: a parallel bounds pass, then a bucket sort on the top bits of
/// the leaf key per fixed-size chunk, then per bucket a counting sort on the rest of the key and
/// the centroids (see `downsample_by_buckets`); the result does not depend on the thread count.
///
/// ```rust
/// use glam::DVec3;
/// let cloud = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.02, 0.0, 0.0), DVec3::new(0.25, 0.0, 0.0)];
/// let out = gtd_merge::voxel_downsample(&cloud, 0.1).unwrap();
/// assert_eq!(out.len(), 2);
/// assert!((out[0] - DVec3::new(0.01, 0.0, 0.0)).length() < 1e-15);
/// assert_eq!(out[1], DVec3::new(0.25, 0.0, 0.0));
/// ```
///
/// # Errors
/// `leaf` not finite and > 0, a non-finite point (its index is named), or a grid of more than
/// 2^63 leaves.
pub fn voxel_downsample(points: &[DVec3], leaf: f64) -> Result<Vec<DVec3>, MergeError> {
    if !leaf.is_finite() || leaf <= 0.0 {
        return Err(MergeError::InvalidParameter {
            name: "leaf",
            value: leaf,
            requirement: "finite and > 0",
        });
    }
    // One parallel pass for the bounding box; NaN would slip through `min`/`max`, so
    // finiteness is checked by the same pass and located only on failure.
    let bounds = points
        .par_chunks(1 << 16)
        .filter_map(|chunk| {
            let first = *chunk.first()?;
            Some(chunk.iter().fold((first, first, true), |(lo, hi, ok), p| {
                (lo.min(*p), hi.max(*p), ok & p.is_finite())
            }))
        })
        .reduce_with(|(lo_a, hi_a, ok_a), (lo_b, hi_b, ok_b)| {
            (lo_a.min(lo_b), hi_a.max(hi_b), ok_a && ok_b)
        });
    let Some((min, max, all_finite)) = bounds else {
        return Ok(Vec::new());
    };
    if !all_finite {
        let index = points.iter().position(|p| !p.is_finite()).unwrap_or(0);
        let point = points.get(index).map_or([f64::NAN; 3], |p| p.to_array());
        return Err(MergeError::NonFinitePoint { index, point });
    }

    downsample_in(points, leaf, min, max)
}

/// [`voxel_downsample`] on the leaf grid anchored at `anchor` instead of the cloud's minimum:
/// a point lies in leaf `floor((p − anchor)/leaf)`, and each output point is the centroid of its
/// leaf, computed exactly as by [`voxel_downsample`] (so the leaf's output depends only on its
/// points, the anchor and the leaf size). Output sorted by leaf, z slowest, x fastest. Two
/// clouds that share the points of a leaf give that leaf the same output bit for bit: the
/// tiles of a large map downsample independently and agree (docs/METHOD.md "Tiles").
/// With `anchor` = the cloud's per-axis minimum this is [`voxel_downsample`].
///
/// ```rust
/// use glam::DVec3;
/// let cloud = [DVec3::new(0.02, 0.0, 0.0), DVec3::new(0.08, 0.0, 0.0), DVec3::new(0.15, 0.0, 0.0)];
/// let out = gtd_merge::voxel_downsample_anchored(&cloud, 0.1, DVec3::ZERO).unwrap();
/// assert_eq!(out.len(), 2);
/// assert!((out[0] - DVec3::new(0.05, 0.0, 0.0)).length() < 1e-15);
/// ```
///
/// # Errors
/// Those of [`voxel_downsample`], and [`MergeError::BelowAnchor`] for a point below `anchor`.
pub fn voxel_downsample_anchored(
    points: &[DVec3],
    leaf: f64,
    anchor: DVec3,
) -> Result<Vec<DVec3>, MergeError> {
    if !leaf.is_finite() || leaf <= 0.0 {
        return Err(MergeError::InvalidParameter {
            name: "leaf",
            value: leaf,
            requirement: "finite and > 0",
        });
    }
    if !anchor.is_finite() {
        return Err(MergeError::InvalidParameter {
            name: "anchor",
            value: anchor.min_element().min(anchor.max_element()),
            requirement: "finite",
        });
    }
    let mut max = anchor;
    for (index, p) in points.iter().enumerate() {
        if !p.is_finite() {
            return Err(MergeError::NonFinitePoint {
                index,
                point: p.to_array(),
            });
        }
        if p.cmplt(anchor).any() {
            return Err(MergeError::BelowAnchor {
                index,
                point: p.to_array(),
                anchor: anchor.to_array(),
            });
        }
        max = max.max(*p);
    }
    if points.is_empty() {
        return Ok(Vec::new());
    }
    downsample_in(points, leaf, anchor, max)
}

/// The leaf grid from `min` to `max` (every point inside), then the bucket downsampling.
fn downsample_in(
    points: &[DVec3],
    leaf: f64,
    min: DVec3,
    max: DVec3,
) -> Result<Vec<DVec3>, MergeError> {
    let (grid, key_bits) = leaf_grid(leaf, min, max)?;
    Ok(downsample_by_buckets(points, &grid, key_bits))
}

/// The leaf grid from `min` to `max` and the bits of its largest leaf key.
fn leaf_grid(leaf: f64, min: DVec3, max: DVec3) -> Result<(LeafGrid, u32), MergeError> {
    let dims_f = ((max - min) / leaf).floor() + DVec3::ONE;
    let leaves = dims_f.x * dims_f.y * dims_f.z;
    let too_large = || MergeError::GridTooLarge {
        leaf,
        dims: dims_f.to_array(),
        leaves,
    };
    // 2^63 as f64 is exact; NaN cannot occur (finite points, finite leaf > 0) but fails too.
    if leaves.is_nan() || leaves > MAX_LEAVES as f64 {
        return Err(too_large());
    }
    // Each factor is integral and ≤ 2^63, so the casts are exact; the product is re-checked in
    // integers because the f64 product above may have rounded down.
    let dims = [dims_f.x as u64, dims_f.y as u64, dims_f.z as u64];
    let leaf_count = dims
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n))
        .filter(|&n| n <= MAX_LEAVES)
        .ok_or_else(too_large)?;
    let grid = LeafGrid { min, leaf, dims };
    // ≤ 63, as the leaf count is ≤ 2^63.
    let key_bits = u64::BITS - (leaf_count - 1).leading_zeros();
    Ok((grid, key_bits))
}

/// A point with the low bits of its leaf key (its leaf's offset inside its bucket).
#[derive(Debug, Clone, Copy, Default)]
struct Entry {
    offset: u64,
    point: DVec3,
}

/// What the grouping step sorts: something of one leaf, with the leaf's offset in its bucket.
trait LeafItem: Copy + Default + Send + Sync {
    /// The leaf's offset inside its bucket.
    fn offset(&self) -> u64;
    /// The item with its offset set (the scatter cuts the whole key to it).
    fn with_offset(self, offset: u64) -> Self;
    /// The centroid of a leaf from all its items (non-empty).
    fn centroid(leaf: &[Self], grid: &LeafGrid) -> DVec3;
}

impl LeafItem for Entry {
    fn offset(&self) -> u64 {
        self.offset
    }
    fn with_offset(self, offset: u64) -> Self {
        Self { offset, ..self }
    }
    fn centroid(leaf: &[Self], grid: &LeafGrid) -> DVec3 {
        leaf_centroid(leaf.iter().map(|e| e.point), leaf.len(), grid)
    }
}

/// A run of consecutive points of one leaf (a rig band's neighbouring pixels), already reduced
/// to what [`leaf_centroid`] needs: their count, the integer sums of their unit offsets, the
/// first point and whether every point of the run is that point bit for bit. Integer sums are
/// associative, so summing runs instead of points changes no bit of a centroid.
#[derive(Debug, Clone, Copy, Default)]
struct RunEntry {
    offset: u64,
    head: DVec3,
    sums: [u64; 3],
    count: u32,
    identical: bool,
}

impl LeafItem for RunEntry {
    fn offset(&self) -> u64 {
        self.offset
    }
    fn with_offset(self, offset: u64) -> Self {
        Self { offset, ..self }
    }
    fn centroid(leaf: &[Self], grid: &LeafGrid) -> DVec3 {
        runs_centroid(leaf, grid)
    }
}

/// A bucket-sorted chunk of the cloud: its entries, bucket by bucket, and where each bucket
/// starts (`starts[b] .. starts[b + 1]`).
struct SortedChunk<E = Entry> {
    entries: Vec<E>,
    starts: Vec<usize>,
}

impl<E> SortedChunk<E> {
    /// The entries of bucket `bucket` (empty when out of range).
    fn bucket(&self, bucket: usize) -> &[E] {
        let range = self.starts.get(bucket).zip(self.starts.get(bucket + 1));
        range
            .and_then(|(&start, &end)| self.entries.get(start..end))
            .unwrap_or_default()
    }
}

/// The work of [`voxel_downsample`] once the grid is known (`key_bits` ≤ 63 bits per key). The
/// key splits into a bucket number (top bits) and the leaf's offset inside the bucket.
/// 1. Per chunk of [`CHUNK_LEN`] points, in parallel and in cache: keys, a bucket histogram,
///    and a counting-sort scatter of the points with their offsets into bucket order.
/// 2. Per bucket, in parallel and in cache: its pieces from every chunk, grouped by leaf (a
///    counting sort on the offset), one centroid per leaf.
///
/// Each point is read twice from memory (bounds, step 1) and its entry written and read once;
/// all other passes stay in cache, and every buffer is chunk- or bucket-sized, so it comes from
/// the allocator's reusable heap (a fresh cloud-sized mapping costs a page fault per 4 KiB).
/// A leaf's centroid depends only on its set of points (see [`leaf_centroid`]), never on their
/// order, so neither the chunking nor the work split can change a bit of the result.
fn downsample_by_buckets(points: &[DVec3], grid: &LeafGrid, key_bits: u32) -> Vec<DVec3> {
    let plan = BucketPlan::new(key_bits);
    // 1. Bucket-sort every chunk.
    let chunks: Vec<SortedChunk> = points
        .par_chunks(CHUNK_LEN)
        .map_init(Vec::new, |keys, chunk| plan.sort_chunk(chunk, keys, grid))
        .collect();
    // 2. Group every bucket by leaf and emit its centroids.
    plan.group(&chunks, grid)
}

/// How leaf keys of `key_bits` bits split into a bucket number (top bits) and the leaf's offset
/// inside its bucket.
struct BucketPlan {
    shift: u32,
    bucket_count: usize,
    offset_mask: u64,
}

impl BucketPlan {
    fn new(key_bits: u32) -> Self {
        let bucket_bits = key_bits
            .saturating_sub(COUNTING_BITS)
            .clamp(MIN_BUCKET_BITS, MAX_BUCKET_BITS)
            .min(key_bits);
        let shift = key_bits - bucket_bits;
        Self {
            shift,
            bucket_count: 1usize << bucket_bits,
            offset_mask: (1u64 << shift) - 1,
        }
    }

    /// Step 1 for one chunk (in cache): keys, then [`BucketPlan::scatter`] of the points with
    /// their offsets. `keys` is scratch.
    fn sort_chunk(&self, chunk: &[DVec3], keys: &mut Vec<u64>, grid: &LeafGrid) -> SortedChunk {
        keys.clear();
        keys.extend(chunk.iter().map(|p| grid.key(grid.cell(grid.scaled(*p)))));
        self.scatter(
            keys.iter().copied(),
            keys.iter()
                .zip(chunk)
                .map(|(&key, &point)| (key, Entry { offset: key, point })),
            chunk.len(),
        )
    }

    /// A bucket histogram of `keys` (the leaf keys of the `len` items, in item order), then a
    /// counting-sort scatter of the items into bucket order, each with its key cut to the
    /// offset inside its bucket.
    fn scatter<E: LeafItem>(
        &self,
        keys: impl Iterator<Item = u64>,
        items: impl Iterator<Item = (u64, E)>,
        len: usize,
    ) -> SortedChunk<E> {
        let shift = self.shift;
        let mut starts = vec![0usize; self.bucket_count + 1];
        for key in keys {
            if let Some(count) = starts.get_mut((key >> shift) as usize + 1) {
                *count += 1;
            }
        }
        for b in 1..starts.len() {
            let previous = starts.get(b - 1).copied().unwrap_or(0);
            if let Some(start) = starts.get_mut(b) {
                *start += previous;
            }
        }
        // `next[b]`: where the next entry of bucket `b` goes.
        let mut next = starts.clone();
        let mut entries = vec![E::default(); len];
        for (key, item) in items {
            if let Some(slot) = next.get_mut((key >> shift) as usize) {
                if let Some(entry) = entries.get_mut(*slot) {
                    *entry = item.with_offset(key & self.offset_mask);
                }
                *slot += 1;
            }
        }
        SortedChunk { entries, starts }
    }

    /// Step 2: group every bucket by leaf and emit its centroids; buckets in key order. Fixed
    /// groups of buckets per task (one output vector each) keep the task count moderate.
    fn group<E: LeafItem>(&self, chunks: &[SortedChunk<E>], grid: &LeafGrid) -> Vec<DVec3> {
        let per_group: Vec<Vec<DVec3>> = (0..self.bucket_count)
            .into_par_iter()
            .with_min_len(BUCKETS_PER_TASK)
            .fold_chunks(
                BUCKETS_PER_TASK,
                BucketWork::<E>::default,
                |mut work, bucket| {
                    work.add_bucket(chunks.iter().map(|c| c.bucket(bucket)), self.shift, grid);
                    work
                },
            )
            .map(|work| work.centroids)
            .collect();
        per_group.concat()
    }
}

/// Buckets per task of the grouping step: enough work per task to amortise its setup.
const BUCKETS_PER_TASK: usize = 64;

/// Output and reusable buffers of one task of the grouping step.
struct BucketWork<E> {
    centroids: Vec<DVec3>,
    counts: Vec<u32>,
    sorted: Vec<E>,
}

impl<E> Default for BucketWork<E> {
    fn default() -> Self {
        Self {
            centroids: Vec::new(),
            counts: Vec::new(),
            sorted: Vec::new(),
        }
    }
}

impl<E: LeafItem> BucketWork<E> {
    /// Appends the centroids of one bucket, given as its pieces from every chunk.
    fn add_bucket<'a>(
        &mut self,
        pieces: impl Iterator<Item = &'a [E]> + Clone,
        offset_bits: u32,
        grid: &LeafGrid,
    ) where
        E: 'a,
    {
        self.sorted.clear();
        if offset_bits <= COUNTING_BITS {
            // Counting sort by offset: groups the bucket by leaf, in key order.
            let counts = &mut self.counts;
            counts.clear();
            counts.resize(1 << offset_bits, 0);
            for entry in pieces.clone().flatten() {
                if let Some(count) = counts.get_mut(entry.offset() as usize) {
                    *count += 1;
                }
            }
            let mut len = 0u32;
            for count in counts.iter_mut() {
                (*count, len) = (len, len + *count);
            }
            self.sorted.resize(len as usize, E::default());
            for entry in pieces.flatten() {
                if let Some(next) = counts.get_mut(entry.offset() as usize) {
                    if let Some(slot) = self.sorted.get_mut(*next as usize) {
                        *slot = *entry;
                    }
                    *next += 1;
                }
            }
        } else {
            for piece in pieces {
                self.sorted.extend_from_slice(piece);
            }
            self.sorted.sort_unstable_by_key(|e| e.offset());
        }
        // The hot loop of the grouping step: one centroid per run of equal offsets.
        for leaf in self.sorted.chunk_by(|a, b| a.offset() == b.offset()) {
            let centroid = E::centroid(leaf, grid);
            self.centroids.push(centroid);
        }
    }
}

/// Largest leaf population whose integer sums fit a `u64` (every unit offset is below
/// `2^FRACTION_BITS`), and so the most points a [`RunEntry`] holds.
const MAX_U64_SUM_COUNT: usize = 1 << (u64::BITS - FRACTION_BITS as u32);

/// Centroid of the `count` points of `points` (non-empty, all in one leaf; iterated twice).
fn leaf_centroid(
    points: impl Iterator<Item = DVec3> + Clone,
    count: usize,
    grid: &LeafGrid,
) -> DVec3 {
    let Some(head) = points.clone().next() else {
        return DVec3::NAN;
    };
    // A leaf of identical points (a single point, or a point and its duplicates) keeps the point
    // itself, bit for bit.
    let head_bits = head.to_array().map(f64::to_bits);
    if count == 1
        || points
            .clone()
            .all(|p| p.to_array().map(f64::to_bits) == head_bits)
    {
        return head;
    }
    let corner = cell_corner(grid.cell(grid.scaled(head)));
    let units = points.map(|point| units_in_leaf(grid.scaled(point), corner));
    centroid_from_sums(exact_sums(units, count), count, corner, grid)
}

/// The per-axis sums of `parts` — unit offsets of points, or sums of such offsets — of `count`
/// points in all. Integer sums are exact whatever their width: u64 when they cannot overflow
/// (the common case, and a cheaper add), u128 otherwise.
fn exact_sums(parts: impl Iterator<Item = [u64; 3]>, count: usize) -> [u128; 3] {
    if count <= MAX_U64_SUM_COUNT {
        let sums = parts.fold([0u64; 3], |[x, y, z], [ux, uy, uz]| {
            [x + ux, y + uy, z + uz]
        });
        sums.map(u128::from)
    } else {
        parts.fold([0u128; 3], |[x, y, z], [ux, uy, uz]| {
            [x + u128::from(ux), y + u128::from(uy), z + u128::from(uz)]
        })
    }
}

/// A leaf's corner, in leaves, from its per-axis index.
fn cell_corner(cell: [u64; 3]) -> DVec3 {
    DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64)
}

/// Offset of a scaled point from its leaf's corner in [0, 1) leaves, in integer units of
/// 2^-52. The subtraction is exact (the corner is the truncation of the scaled value), and
/// truncating to integer units is deterministic, which is all the order/duplicate invariance
/// needs. The values are below 2^52, so the conversion through i64 (one instruction, unlike
/// u64's) is exact.
fn units_in_leaf(scaled: DVec3, corner: DVec3) -> [u64; 3] {
    let unit = 2f64.powi(FRACTION_BITS);
    ((scaled - corner) * unit)
        .to_array()
        .map(|f| f.max(0.0) as i64 as u64)
}

/// The centroid of a leaf from the sums of its points' unit offsets and their count.
fn centroid_from_sums(sums: [u128; 3], count: usize, corner: DVec3, grid: &LeafGrid) -> DVec3 {
    let unit = 2f64.powi(FRACTION_BITS);
    let count = count as u128;
    // Mean in units as quotient + remainder/count: repeating every point k times multiplies the
    // sum and count by k, which leaves the quotient and the correctly rounded ratio unchanged.
    let mean = DVec3::from_array(sums.map(|s| {
        // u128 division is a slow library call; sums of small leaves fit in u64.
        let (quotient, remainder) = match (u64::try_from(s), u64::try_from(count)) {
            (Ok(s), Ok(n)) => (s / n, s % n),
            _ => ((s / count) as u64, (s % count) as u64),
        };
        (quotient as f64 + remainder as f64 / count as f64) / unit
    }));
    grid.min + (corner + mean) * grid.leaf
}

/// The centroid of a leaf given as runs ([`RunEntry`]): exactly [`leaf_centroid`] of the runs'
/// points. A leaf whose points are all one point keeps it; otherwise the runs' sums add up to
/// the points' sums (integers), whose mean is taken as by [`leaf_centroid`].
fn runs_centroid(runs: &[RunEntry], grid: &LeafGrid) -> DVec3 {
    let Some(first) = runs.first() else {
        return DVec3::NAN;
    };
    let head_bits = first.head.to_array().map(f64::to_bits);
    if runs
        .iter()
        .all(|r| r.identical && r.head.to_array().map(f64::to_bits) == head_bits)
    {
        return first.head;
    }
    let count: usize = runs.iter().map(|r| r.count as usize).sum();
    let sums = exact_sums(runs.iter().map(|r| r.sums), count);
    let corner = cell_corner(grid.cell(grid.scaled(first.head)));
    centroid_from_sums(sums, count, corner, grid)
}

impl BucketPlan {
    /// Step 1 for one band of a rig (in cache), with runs: consecutive points of one leaf
    /// (neighbouring pixels mostly are) become one [`RunEntry`], then [`BucketPlan::scatter`]
    /// of the runs. `runs` is scratch.
    fn sort_runs(
        &self,
        chunk: &[DVec3],
        runs: &mut Vec<RunEntry>,
        grid: &LeafGrid,
    ) -> SortedChunk<RunEntry> {
        runs.clear();
        let mut current: Option<RunEntry> = None;
        for &point in chunk {
            let scaled = grid.scaled(point);
            let cell = grid.cell(scaled);
            let key = grid.key(cell);
            let units = units_in_leaf(scaled, cell_corner(cell));
            if let Some(run) = current.as_mut() {
                if run.offset == key && (run.count as usize) < MAX_U64_SUM_COUNT {
                    run.sums = [
                        run.sums[0] + units[0],
                        run.sums[1] + units[1],
                        run.sums[2] + units[2],
                    ];
                    run.count += 1;
                    run.identical &=
                        point.to_array().map(f64::to_bits) == run.head.to_array().map(f64::to_bits);
                    continue;
                }
                runs.push(*run);
            }
            // `offset` holds the whole key until the scatter.
            current = Some(RunEntry {
                offset: key,
                head: point,
                sums: units,
                count: 1,
                identical: true,
            });
        }
        runs.extend(current);
        self.scatter(
            runs.iter().map(|run| run.offset),
            runs.iter().map(|run| (run.offset, *run)),
            runs.len(),
        )
    }
}

#[cfg(test)]
mod tests;
