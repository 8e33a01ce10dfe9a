//! Synthetic terrain for testing SRL-GTD: analytic scenes, pre-scan surface sampling and
//! simulated depth-camera rigs.
//!
//! This crate produces the *inputs* of the pipeline. It models the test scenarios of thesis
//! Sec. 4.2 — scenario 1, the primitive shapes of Sec. 4.2.1 ([`Scene::primitives`], exactly
//! docs/METHOD.md's layout), scenario 2, slopes and bumps of Sec. 4.2.2 ([`Scene::slopes`]), and a seeded
//! field of irregular, steep rocks in the spirit of scenario 4, Sec. 4.2.4 ([`Scene::rocks`]) —
//! and the two ways the thesis acquires terrain:
//!
//! * **pre-scanned maps** — [`Scene::sample_surface`]: a dense noisy point cloud of the visible
//!   surface, steep faces included;
//! * **real-time exploration** — [`render_depth`]: the raw 16-bit depth images a camera rig
//!   (Sec. 3.1.8, e.g. [`gtd_merge::Rig::scar_e`]) would see from a robot pose, rendered with the
//!   pinhole model of Eq. 2-3 … 2-12 (depth = optical z) and each camera's depth encoding, so
//!   that [`gtd_merge::merge`] (Eq. 3-1 … 3-4) turns them back into a cloud.
//!
//! * **labelled benchmark scenes** — [`labelled_scene`]: seeded rock fields of graded sizes
//!   on tilted, undulating floors with noise and a misregistered second view, every point
//!   labelled graspable or not from the geometry (the quality benchmark, `cargo xtask quality`).
//! * **labelled bouldering-hold scenes** — [`hold_scene`]: boards tilted 0–90° carrying holds
//!   at HubRobo's or LIMBERO's scale ([`HoldGripper`]; ovoid, elongated, bar, each sized so the
//!   method's own geometry grasps it, [`hold_fits_gripper`]) and negative nubs and mounds, seen
//!   from one side by a ray-cast depth camera (far sides occluded, noise growing with the
//!   square of the depth, an optional misregistered second view), every point labelled
//!   ([`HoldLabel`]) — the per-gripper rows of `cargo xtask quality`.
//!
//! Frames: the world is z up with the ground at `z = 0`; the robot frame is REP-103 and
//! [`robot_pose`] places it in the world. Metres and radians throughout.
//!
//! Geometry: hemispheres, half capsules, cones and boxes are intersected exactly (quadrics and
//! slabs); rocks and hills by Lipschitz-bounded sphere tracing with bisection (accuracy in the
//! docs of [`MIN_STEP`]). All randomness comes from the crate's own [`SplitMix64`] generator, so
//! every output is bit-identical across machines and thread counts.
//!
//! ```rust
//! use gtd_scene::{render_depth, robot_pose, Scene};
//!
//! let scene = Scene::by_name("primitives").unwrap();
//! for line in scene.describe() {
//!     println!("{line}");
//! }
//! // Pre-scan: ~1000 points per m², 1 mm of noise.
//! let map = scene.sample_surface(1_000.0, 0.001, 42).unwrap();
//! assert!(map.len() > 9_000);
//! // Real time: what SCAR-E's six cameras see from 0.3 m above the origin.
//! let rig = gtd_merge::Rig::scar_e();
//! let pose = robot_pose(0.0, 0.0, 0.3, 0.0, 0.0, 0.0);
//! let images = render_depth(&scene, &rig, &pose).unwrap();
//! let robot_cloud = gtd_merge::merge(&rig, &images).unwrap();
//! let world_cloud: Vec<_> = robot_cloud.iter().map(|&p| pose.transform_point(p)).collect();
//! assert!(world_cloud.iter().all(|p| p.z > -0.01));
//! ```

mod geometry;
mod holds;
mod implicit;
mod labelled;
mod render;
mod rng;
mod sampling;
mod scene;
mod shapes;
mod summary;

pub use holds::{
    hold_fits_gripper, hold_scene, GripperScale, HoldCamera, HoldFeature, HoldGripper, HoldKind,
    HoldLabel, HoldScene, HoldSceneSpec, SecondView,
};
pub use implicit::{Bump, Hills, Rock, MIN_STEP};
pub use labelled::{
    labelled_scene, FeatureKind, LabelledFeature, LabelledScene, LabelledSceneSpec, SurfaceLabel,
};
pub use render::{render_depth, robot_pose, MAX_RENDER_PIXELS};
pub use rng::SplitMix64;
pub use sampling::MAX_SAMPLE_POINTS;
pub use scene::{HitTarget, Scene, SceneObject};
pub use shapes::{Cone, Cuboid, Ground, HalfCapsule, Hemisphere, Shape};
pub use summary::{format_table, shape_summaries, ShapeSummary};

use gtd_camera::CameraError;
use thiserror::Error;

/// Errors of scene construction, sampling and rendering; messages name the parameter at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SceneError {
    /// A numeric parameter is out of its domain.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter or field name, e.g. `cone.height`, `density_per_m2`.
        name: String,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// [`Scene::by_name`] got a name it does not know.
    #[error(
        "unknown scene `{name}`: expected `primitives`, `slopes` or `rocks:SEED` (SEED a u64)"
    )]
    UnknownScene {
        /// The name given.
        name: String,
    },
    /// Two objects of a scene would share a name.
    #[error("scene object name `{name}` is used more than once")]
    DuplicateName {
        /// The repeated name.
        name: String,
    },
    /// Surface sampling would exceed [`MAX_SAMPLE_POINTS`].
    #[error(
        "surface sampling would produce {requested} points, more than the limit of {limit}; lower density_per_m2"
    )]
    TooManyPoints {
        /// Points the request would produce (at least).
        requested: u64,
        /// [`MAX_SAMPLE_POINTS`].
        limit: u64,
    },
    /// A camera of the rig (intrinsics, encoding, range or mounting pose) is invalid.
    #[error("camera `{camera}`: {source}")]
    Camera {
        /// Name of the camera.
        camera: String,
        /// What is wrong.
        #[source]
        source: CameraError,
    },
    /// A camera image is larger than [`MAX_RENDER_PIXELS`].
    #[error("camera `{camera}`: image of {pixels} pixels exceeds the rendering limit of {limit}")]
    ImageTooLarge {
        /// Name of the camera.
        camera: String,
        /// Its width × height.
        pixels: u64,
        /// [`MAX_RENDER_PIXELS`].
        limit: u64,
    },
    /// The robot pose is not finite or its rotation is not a unit quaternion.
    #[error("robot_pose: {source}")]
    InvalidPose {
        /// What is wrong.
        #[source]
        source: CameraError,
    },
}
