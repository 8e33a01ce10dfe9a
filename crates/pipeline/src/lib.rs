//! Composes the SRL-GTD stages into one detector: point cloud (or a camera rig's depth images)
//! in, Graspability Map, Curvature Map and ranked graspable targets out.
//!
//! Stage order (docs/METHOD.md; thesis Sec. 3.2, Fig. 3-2): non-finite filter → voxel-grid
//! downsampling (leaf = voxel size) → regression plane and terrain frame → interpolation (if on)
//! → voxel grid → voxel matching → ground flag → convex peaks → combined criterion → targets.
//! The [`Pipeline`] builds the gripper mask once and can be run on many clouds; every
//! intermediate of a run is kept in the [`Detection`], with per-stage wall times.
//!
//! This crate does no file I/O: readers and writers live in `gtd-io`, the command line in
//! `gtd-cli`.
//!
//! ```
//! use glam::DVec3;
//! use gtd_pipeline::{preset, Pipeline};
//!
//! // A 0.6 m × 0.6 m flat patch with a 10 cm-radius dome in the middle, sampled at 5 mm.
//! let mut cloud = Vec::new();
//! for i in 0..120 {
//!     for j in 0..120 {
//!         let (x, y) = (i as f64 * 0.005 - 0.3, j as f64 * 0.005 - 0.3);
//!         let z = (0.01f64 - x * x - y * y).max(0.0).sqrt();
//!         cloud.push(DVec3::new(x, y, z - 1.0));
//!     }
//! }
//! let mut config = preset("scenario4-prescan").unwrap();
//! config.curvature.enabled = false;
//! let pipeline = Pipeline::new(config).unwrap();
//! let detection = pipeline.run(&cloud).unwrap();
//! assert!(!detection.scores.is_empty());
//! ```

mod config;
mod config_doc;
mod config_range;
mod run;
pub mod tiles;

pub use config::{
    gripper_defaults, preset, preset_description, CloudKindName, Config, Criterion,
    CurvatureConfig, CurvatureScope, GridConfig, GripperConfig, GripperDefaults,
    GripperParamsConfig, GroundConfig, MatchingConfig, Method, OrientationConfig, PreprocessConfig,
    DEFAULT_PRESET, GRIPPER_DEFAULT_KEYS, PRESET_GRIPPER, PRESET_NAMES, THESIS_CURVATURE_RADIUS,
};
pub use config_doc::CONFIG_KEYS;
pub use config_range::{
    key_constraint, key_range, KeyConstraint, KeyRange, CONFIG_CONSTRAINTS, POSITIVE,
};
/// The stage crates' types a [`Detection`] and a [`TileResult`] are made of, re-exported so
/// that their users (the tiles codec, a caller archiving results) name them through the
/// pipeline's API without depending on the stage crates.
pub use gtd_convex::{PointCurvature, SurfaceClass};
pub use gtd_grasp::{GraspFit, GraspPose, GraspScore};
/// The stage crates' own choice types used by [`Config`], re-exported so that callers can set
/// them without depending on the stage crates.
pub use gtd_mask::MaskModel;
pub use gtd_matcher::PivotScore;
pub use gtd_plane::OrientationMode;
pub use gtd_plane::{AxisRule, FrameDiagnostics, OrientationRule, Plane, TerrainFrame};
pub use run::{Detection, Pipeline, StageTime, TargetPose, TargetReport, NOT_EVALUATED};
pub use tiles::{ExtentAccumulator, FrameSample, MapContext, Tile, TilePlan, TileResult};

/// Errors of the pipeline: a bad parameter, or a stage that refused its input.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A config file that does not parse.
    #[error("config: {0}")]
    Config(String),
    /// A parameter outside its valid range.
    #[error("parameter `{name}`: {why}")]
    Parameter {
        /// The parameter as spelt in the TOML config.
        name: String,
        /// What is wrong with it.
        why: String,
    },
    /// A stage failed on this input (a condition the pipeline itself checks).
    #[error("{stage}: {message}")]
    Stage {
        /// Which stage.
        stage: &'static str,
        /// The stage's error.
        message: String,
    },
    /// A stage crate refused its input: its typed error is kept as the source.
    #[error("{stage}: {source}")]
    Failed {
        /// Which stage.
        stage: &'static str,
        /// The stage crate's error.
        #[source]
        source: StageError,
    },
}

/// The typed error of the stage crate that failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StageError {
    /// gtd-merge (rig merge, downsampling).
    #[error(transparent)]
    Merge(#[from] gtd_merge::MergeError),
    /// gtd-plane (plane fit, terrain frame).
    #[error(transparent)]
    Plane(#[from] gtd_plane::PlaneError),
    /// gtd-ground (the ground surface of method `gtd`).
    #[error(transparent)]
    Ground(#[from] gtd_ground::GroundError),
    /// gtd-grasp (the surface scorer of method `gtd`).
    #[error(transparent)]
    Grasp(#[from] gtd_grasp::GraspError),
    /// gtd-interp (interpolation).
    #[error(transparent)]
    Interp(#[from] gtd_interp::InterpError),
    /// gtd-voxel (occupancy grid).
    #[error(transparent)]
    Voxel(#[from] gtd_voxel::VoxelError),
    /// gtd-matcher (voxel matching).
    #[error(transparent)]
    Match(#[from] gtd_matcher::MatchError),
    /// gtd-convex (curvature, combined points, targets).
    #[error(transparent)]
    Convex(#[from] gtd_convex::ConvexError),
}

/// Wraps a stage crate's error with the stage's name, keeping it typed.
pub(crate) fn stage_failed<E: Into<StageError>>(
    stage: &'static str,
) -> impl Fn(E) -> PipelineError {
    move |e| PipelineError::Failed {
        stage,
        source: e.into(),
    }
}
