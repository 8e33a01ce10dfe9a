//! Simulated depth cameras: renders what each camera of a rig sees of a scene.

use glam::DVec3;
use gtd_camera::{DepthImage, Pose};
use gtd_merge::{MountedCamera, Rig};
use rayon::prelude::*;

use crate::{Scene, SceneError};

/// Largest image [`render_depth`] renders per camera (pixels); larger intrinsics are refused.
pub const MAX_RENDER_PIXELS: u64 = 1 << 26;

/// The robot's pose in the world: robot (REP-103: x forward, y left, z up) → world, with Euler
/// angles `R = Rz(yaw)·Ry(pitch)·Rx(roll)` (Eq. 3-1) and the robot origin at `(x, y, z)`.
///
/// ```rust
/// use glam::DVec3;
/// let pose = gtd_scene::robot_pose(1.0, 0.0, 0.3, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
/// // The robot's forward axis points along world +y.
/// assert!((pose.transform_vector(DVec3::X) - DVec3::Y).length() < 1e-12);
/// assert_eq!(pose.transform_point(DVec3::ZERO), DVec3::new(1.0, 0.0, 0.3));
/// ```
pub fn robot_pose(x: f64, y: f64, z: f64, roll: f64, pitch: f64, yaw: f64) -> Pose {
    Pose::from_euler(roll, pitch, yaw, DVec3::new(x, y, z))
}

/// Renders one raw depth image per camera of `rig` (rig order) with the robot at `robot_pose`
/// (robot → world) in `scene`.
///
/// Each pixel `(i, j)` casts one ray through its centre `(i + 0.5, j + 0.5)` — the convention of
/// [`gtd_camera::Camera::back_project`] — from the camera's optical centre, with world pose
/// `robot_pose ∘ camera pose`. The depth is the optical-frame z of the nearest hit (pinhole
/// depth, not the ray length), so occlusion follows from the nearest hit. It is encoded with the
/// camera's own [`gtd_camera::DepthEncoding`]; raw 0 ("no return") where nothing is hit, where the
/// depth lies outside the camera's `[min, max]` range or where it cannot be encoded. Rows and
/// cameras are rendered in parallel; the result does not depend on the thread count.
///
/// Back-projecting the images with [`gtd_merge::merge`] gives the robot-frame cloud; each point
/// lies on the scene's surface up to the depth quantization (half a raw unit along the ray).
///
/// ```rust
/// use gtd_scene::{render_depth, robot_pose, Scene};
/// let scene = Scene::primitives();
/// let rig = gtd_merge::Rig::scar_e();
/// let images = render_depth(&scene, &rig, &robot_pose(0.0, -0.5, 0.3, 0.0, 0.0, 0.0)).unwrap();
/// assert_eq!(images.len(), 6);
/// let cloud = gtd_merge::merge(&rig, &images).unwrap();
/// assert!(cloud.len() > 100_000);
/// ```
///
/// # Errors
/// [`SceneError::Camera`] naming the camera whose parameters or pose are invalid,
/// [`SceneError::InvalidPose`] for a non-finite robot pose, and [`SceneError::ImageTooLarge`]
/// above [`MAX_RENDER_PIXELS`] pixels.
pub fn render_depth(
    scene: &Scene,
    rig: &Rig,
    robot_pose: &Pose,
) -> Result<Vec<DepthImage>, SceneError> {
    robot_pose
        .validate()
        .map_err(|source| SceneError::InvalidPose { source })?;
    for mounted in &rig.cameras {
        let named = |source| SceneError::Camera {
            camera: mounted.name.clone(),
            source,
        };
        mounted.camera.validate().map_err(named)?;
        mounted.pose.validate().map_err(named)?;
        let pixels = mounted.camera.intrinsics.pixel_count();
        if pixels > MAX_RENDER_PIXELS {
            return Err(SceneError::ImageTooLarge {
                camera: mounted.name.clone(),
                pixels,
                limit: MAX_RENDER_PIXELS,
            });
        }
    }
    rig.cameras
        .par_iter()
        .map(|mounted| render_camera(scene, mounted, robot_pose))
        .collect::<Vec<_>>()
        .into_iter()
        .collect()
}

fn render_camera(
    scene: &Scene,
    mounted: &MountedCamera,
    robot_pose: &Pose,
) -> Result<DepthImage, SceneError> {
    let camera = &mounted.camera;
    let k = &camera.intrinsics;
    let world_from_optical = robot_pose.compose(&mounted.pose);
    let origin = world_from_optical.translation;
    // The same per-column slopes as `Camera::back_project_into`, so a back-projected point is
    // exactly slope × decoded depth along the very ray that was cast.
    let column_slopes: Vec<f64> = (0..k.width)
        .map(|i| (f64::from(i) + 0.5 - k.cu) / k.fu)
        .collect();
    // With an optical direction of z = 1 the ray parameter is the depth, so the search can stop
    // just beyond the far end of the range.
    let search_limit = camera.range.max * (1.0 + 1e-9);
    let rows: Vec<Vec<u16>> = (0..k.height)
        .into_par_iter()
        .map(|row| {
            let row_slope = (f64::from(row) + 0.5 - k.cv) / k.fv;
            column_slopes
                .iter()
                .map(|&column_slope| {
                    // Optical direction with z = 1: the ray parameter is the pinhole depth.
                    let optical = DVec3::new(column_slope, row_slope, 1.0);
                    let dir = world_from_optical.transform_vector(optical);
                    scene
                        .intersect_target_before(origin, dir, search_limit)
                        .map(|(depth, _)| depth)
                        .filter(|&depth| camera.range.contains(depth))
                        .and_then(|depth| camera.encoding.encode(depth))
                        .unwrap_or(0)
                })
                .collect()
        })
        .collect();
    DepthImage::new(k.width, k.height, rows.concat()).map_err(|source| SceneError::Camera {
        camera: mounted.name.clone(),
        source,
    })
}
