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
            let mut points = mounted.camera.back_project(image).map_err(named)?;
            for p in &mut points {
                *p = mounted.pose.transform_point(*p);
            }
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
/// Width of the leaf-key digit that partitions the points into buckets before the per-bucket
/// sort: 2^11 buckets keep the scatter's write streams and the typical bucket in cache.
const BUCKET_BITS: u32 = 11;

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
    fn cell(&self, scaled: DVec3) -> [u64; 3] {
        let [nx, ny, nz] = self.dims;
        [
            (scaled.x as u64).min(nx - 1),
            (scaled.y as u64).min(ny - 1),
            (scaled.z as u64).min(nz - 1),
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
/// more points out than in. Work: one bucket pass on the top bits of the leaf key, then small
/// in-cache sorts per bucket, in parallel (the result does not depend on the thread count).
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
    let key_bits = u64::BITS - (leaf_count - 1).leading_zeros();

    // Partition by the top key bits (a counting sort), so that every bucket holds a contiguous
    // key range and buckets are already in key order. Keys are computed twice (count, then
    // fill) rather than stored: cheaper than a cloud-sized temporary. Exact-capacity buckets
    // avoid a zero-filled cloud-sized buffer and come from the reusable heap.
    let shift = key_bits.saturating_sub(BUCKET_BITS);
    let bucket_count = 1usize << key_bits.min(BUCKET_BITS);
    let key_of = |p: &DVec3| grid.key(grid.cell(grid.scaled(*p)));
    let bucket_of = |key: u64| (key >> shift) as usize;
    let counts = points
        .par_chunks(1 << 16)
        .map(|chunk| {
            let mut counts = vec![0usize; bucket_count];
            for p in chunk {
                if let Some(count) = counts.get_mut(bucket_of(key_of(p))) {
                    *count += 1;
                }
            }
            counts
        })
        .reduce_with(|mut total, part| {
            for (t, c) in total.iter_mut().zip(part) {
                *t += c;
            }
            total
        })
        .unwrap_or_default();
    let mut buckets: Vec<Vec<Entry>> = counts.iter().map(|&n| Vec::with_capacity(n)).collect();
    for point in points {
        let key = key_of(point);
        if let Some(bucket) = buckets.get_mut(bucket_of(key)) {
            bucket.push(Entry { key, point: *point });
        }
    }
    buckets.retain(|bucket| !bucket.is_empty());

    let per_bucket: Vec<Vec<DVec3>> = buckets
        .into_par_iter()
        .map_init(Vec::new, |order, mut bucket| {
            let mut centroids = Vec::new();
            if shift == 0 {
                // Each bucket is exactly one leaf.
                centroids.push(leaf_centroid(bucket.iter().map(|e| e.point), &grid));
            } else if shift <= 32 && u32::try_from(bucket.len()).is_ok() {
                // Sorting packed `key offset in bucket << 32 | position` words is much faster
                // than sorting the 32-byte entries; the bucket itself stays in cache.
                let offset_mask = (1u64 << shift) - 1;
                order.clear();
                order.extend(
                    bucket
                        .iter()
                        .zip(0u64..)
                        .map(|(e, i)| (e.key & offset_mask) << 32 | i),
                );
                order.sort_unstable();
                for group in order.chunk_by(|a, b| a >> 32 == b >> 32) {
                    let points = group
                        .iter()
                        .filter_map(|w| bucket.get((w & u64::from(u32::MAX)) as usize));
                    centroids.push(leaf_centroid(points.map(|e| e.point), &grid));
                }
            } else {
                // Order within a leaf does not matter: the centroid is order-invariant.
                bucket.sort_unstable_by_key(|e| e.key);
                for group in bucket.chunk_by(|a, b| a.key == b.key) {
                    centroids.push(leaf_centroid(group.iter().map(|e| e.point), &grid));
                }
            }
            centroids
        })
        .collect();
    Ok(per_bucket.concat())
}

/// A point with its linear leaf key.
#[derive(Debug, Clone, Copy, Default)]
struct Entry {
    key: u64,
    point: DVec3,
}

/// Centroid of `points` (non-empty, all in one leaf; iterated twice).
fn leaf_centroid(points: impl Iterator<Item = DVec3> + Clone, grid: &LeafGrid) -> DVec3 {
    let Some(head) = points.clone().next() else {
        return DVec3::NAN;
    };
    // A leaf of identical points (a single point, or a point and its duplicates) keeps the point
    // itself, bit for bit.
    let head_bits = head.to_array().map(f64::to_bits);
    if points
        .clone()
        .all(|p| p.to_array().map(f64::to_bits) == head_bits)
    {
        return head;
    }
    let cell = grid.cell(grid.scaled(head));
    let corner = DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64);
    let unit = 2f64.powi(FRACTION_BITS);
    let mut sums = [0u128; 3];
    let mut count = 0u128;
    for point in points {
        count += 1;
        // Offset from the leaf corner in [0, 1) leaves; the subtraction is exact (the corner is
        // the truncation of the scaled value), and truncating to integer units is deterministic,
        // which is all the order/duplicate invariance needs.
        let fraction = (grid.scaled(point) - corner) * unit;
        for (sum, f) in sums.iter_mut().zip(fraction.to_array()) {
            // f < 2^52: the u64 conversion is exact after truncation (and cheaper than u128's).
            *sum += u128::from(f.max(0.0) as u64);
        }
    }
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

#[cfg(test)]
mod tests;
