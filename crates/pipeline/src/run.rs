//! Running the stages in order and keeping what each produced.

use std::borrow::Cow;
use std::time::Instant;

use glam::DVec3;
use gtd_convex::{CurvatureParams, PointCurvature, SurfaceClass};
use gtd_grasp::{GraspFit, GraspParams, GraspPose, GraspScore, GraspScorer};
use gtd_mask::GripperMask;
use gtd_matcher::{MatchParams, PivotScore};
use gtd_plane::{
    CloudKind, FrameDiagnostics, GtdFramePolicy, KindChoice, OrientationMode, OrientationPolicy,
    TerrainFrame,
};
use gtd_voxel::VoxelGrid;

use crate::config::{CloudKindName, Config, Criterion, CurvatureScope, Method};
use crate::{stage_failed, PipelineError};

/// Curvature of a point the `candidates` scope did not evaluate: unclassified, no neighbours.
pub const NOT_EVALUATED: PointCurvature = PointCurvature {
    normal: DVec3::NAN,
    k1: f64::NAN,
    k2: f64::NAN,
    class: SurfaceClass::Unclassified,
    neighbors: 0,
};

/// What [`Pipeline::new`] resolves once from a config, so that no run resolves it again: the
/// validated gripper, the surface scorer's geometry, the ground clearance and the curvature
/// radius in effect.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    /// The validated gripper geometry.
    pub(crate) gripper: gtd_mask::GripperParams,
    /// Method `gtd`: the surface scorer's gripper geometry, with the ring width set by the voxel
    /// size (the downsampled cloud's spacing); `None` in method `thesis`.
    pub(crate) grasp: Option<GraspParams>,
    /// The ground clearance in effect \[m\] ([`Config::ground_clearance`]).
    pub(crate) ground_clearance: f64,
    /// The curvature neighbourhood radius in effect \[m\] ([`Config::curvature_radius`]).
    pub(crate) curvature_radius: f64,
}

impl Plan {
    /// Resolves `config` (validated: [`Config::validated_gripper`] once).
    fn new(config: &Config) -> Result<Self, PipelineError> {
        let gripper = config.validated_gripper()?;
        let grasp = match config.method {
            Method::Thesis => None,
            Method::Gtd => Some(
                GraspParams::from_gripper(&gripper, config.grid.voxel_size).map_err(|e| {
                    PipelineError::Parameter {
                        name: "gripper".into(),
                        why: e.to_string(),
                    }
                })?,
            ),
        };
        Ok(Self {
            gripper,
            grasp,
            ground_clearance: config.ground_clearance()?,
            curvature_radius: config.curvature_radius(),
        })
    }
}

/// What the interpolation stage made: the surface, its grid spacing and (method `gtd`) the gap
/// bound it was held to.
struct Interpolated {
    points: Vec<DVec3>,
    spacing: f64,
    max_gap: Option<f64>,
}

/// Wall time of one stage.
#[derive(Debug, Clone, PartialEq)]
pub struct StageTime {
    /// Stage name as it appears in reports (`downsample`, `matching`, …).
    pub stage: &'static str,
    /// Milliseconds.
    pub ms: f64,
}

/// A graspable target in both frames (docs/METHOD.md stage 9).
#[derive(Debug, Clone, PartialEq)]
pub struct TargetReport {
    /// 1 = best.
    pub rank: usize,
    /// G_P of the best voxel.
    pub score: f64,
    /// Number of combined points in the cluster.
    pub members: usize,
    /// Cluster centroid, terrain frame.
    pub centroid_terrain: DVec3,
    /// Best voxel centre, terrain frame.
    pub best_terrain: DVec3,
    /// Cluster centroid, input frame.
    pub centroid_input: DVec3,
    /// Best voxel centre, input frame.
    pub best_input: DVec3,
    /// Index into [`Detection::scores`] of the best voxel.
    pub best_pivot: usize,
    /// Method `gtd`: the grasp pose at the best voxel (SPEC "Two methods" 6); `None` in method
    /// `thesis`.
    pub pose: Option<TargetPose>,
}

/// A target's grasp pose in both frames and the fit figures that ranked it (method `gtd`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetPose {
    /// Position, approach direction (unit, out of the surface into free space) and the
    /// right-handed local frame, terrain frame.
    pub terrain: GraspPose,
    /// The same pose in the input frame.
    pub input: GraspPose,
    /// The fit figures of the best voxel.
    pub fit: GraspFit,
}

/// Everything one run produced.
#[derive(Debug, Clone)]
pub struct Detection {
    /// The method that ran.
    pub method: Method,
    /// Points handed to the run.
    pub input_points: usize,
    /// Non-finite points removed.
    pub dropped_non_finite: usize,
    /// Points after downsampling (equal to the finite count when downsampling is off).
    pub downsampled_points: usize,
    /// The terrain frame Σ_T and how it was decided.
    pub frame: TerrainFrame,
    /// Which orientation rule decided z_T, plane fit quality.
    pub frame_diagnostics: FrameDiagnostics,
    /// The downsampled cloud in the terrain frame.
    pub terrain_cloud: Vec<DVec3>,
    /// The cloud that was voxelized (interpolated, or `terrain_cloud`), terrain frame.
    pub surface_cloud: Vec<DVec3>,
    /// Interpolation grid spacing, when interpolation ran.
    pub interp_spacing: Option<f64>,
    /// Method `gtd`, when interpolation ran: the largest distance of an interpolated node from a
    /// measured point (`preprocess.interp_max_gap`, or the one derived from the cloud) \[m\].
    pub interp_max_gap: Option<f64>,
    /// The occupancy grid, terrain frame.
    pub grid: VoxelGrid,
    /// One score per pivot, in pivot order. Method `gtd`: `graspability` is the surface-based
    /// G_P of [`Detection::grasp`] (SSV, GSV and G stay the voxel matcher's, for reference).
    pub scores: Vec<PivotScore>,
    /// Method `gtd`: per pivot, the surface-based score with its pose and fit figures
    /// (gtd-grasp); empty in method `thesis`.
    pub grasp: Vec<GraspScore>,
    /// Per pivot: ground. Method `thesis`: terrain-frame z of the voxel centre below the
    /// zero-plane threshold; method `gtd`: within the clearance of the local ground surface.
    pub ground: Vec<bool>,
    /// Per pivot: the voxel holds only interpolated surface, no measured point is near it
    /// (method `gtd` with interpolation; all `false` otherwise). Such voxels never become targets.
    pub interpolated: Vec<bool>,
    /// Method `gtd`: the local ground surface the `ground` flags were taken from (terrain frame).
    pub ground_surface: Option<gtd_ground::GroundSurface>,
    /// Per point of `surface_cloud`, when the curvature stage ran (points outside the
    /// evaluated scope are [`NOT_EVALUATED`]).
    pub curvature: Option<Vec<PointCurvature>>,
    /// Points of `surface_cloud` where curvature was evaluated (with at least one neighbour).
    pub curvature_evaluated: usize,
    /// Pivot indices that passed the combined criterion (docs/METHOD.md stage 9).
    pub combined: Vec<usize>,
    /// Ranked targets, best first.
    pub targets: Vec<TargetReport>,
    /// Wall time per stage, in order.
    pub timings: Vec<StageTime>,
}

impl Detection {
    /// Voxel centre of pivot `i` in the terrain frame.
    pub fn pivot_terrain(&self, i: usize) -> Option<DVec3> {
        self.scores.get(i).map(|s| self.grid.centre(s.index))
    }
    /// Number of convex peaks found.
    pub fn peak_count(&self) -> usize {
        self.curvature.as_ref().map_or(0, |c| {
            c.iter()
                .filter(|p| p.class == SurfaceClass::ConvexPeak)
                .count()
        })
    }
    /// Pivots with G_P ≥ `threshold` that are not ground.
    pub fn graspable_count(&self, threshold: f64) -> usize {
        self.scores
            .iter()
            .zip(&self.ground)
            .filter(|(s, g)| s.graspability >= threshold && !**g)
            .count()
    }
    /// Total of the stage times, milliseconds.
    pub fn total_ms(&self) -> f64 {
        self.timings.iter().map(|t| t.ms).sum()
    }
    /// Every pivot as (voxel centre in the input frame, G_P, flagged ground), in pivot order.
    pub fn pivots_input(&self) -> Vec<(DVec3, f64, bool)> {
        self.scores
            .iter()
            .zip(&self.ground)
            .map(|(s, g)| {
                (
                    self.frame.to_input(self.grid.centre(s.index)),
                    s.graspability,
                    *g,
                )
            })
            .collect()
    }
    /// The convex peaks of the curvature stage, input frame (none when it did not run).
    pub fn convex_peaks_input(&self) -> Vec<DVec3> {
        match &self.curvature {
            Some(c) => self
                .surface_cloud
                .iter()
                .zip(c)
                .filter(|(_, k)| k.class == SurfaceClass::ConvexPeak)
                .map(|(p, _)| self.frame.to_input(*p))
                .collect(),
            None => Vec::new(),
        }
    }
    /// The targets' centroids, input frame, best target first.
    pub fn target_centroids_input(&self) -> Vec<DVec3> {
        self.targets.iter().map(|t| t.centroid_input).collect()
    }
}

/// Where a cloud came from (the rig's is in the robot frame, z up).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    Cloud,
    Rig,
}

/// Per pivot: no voxel of its 3×3×3 neighbourhood holds a measured point, so the pivot stands
/// on interpolated surface only.
pub(crate) fn interpolated_only(
    grid: &VoxelGrid,
    scores: &[PivotScore],
    measured: &[DVec3],
    cell_budget: u64,
) -> Result<Vec<bool>, PipelineError> {
    let mut occupied = grid
        .empty_like(cell_budget)
        .map_err(stage_failed("interpolation flags"))?;
    for &p in measured {
        if let Some([i, j, k]) = grid.index_of(p) {
            occupied
                .set(i, j, k, true)
                .map_err(stage_failed("interpolation flags"))?;
        }
    }
    Ok(scores
        .iter()
        .map(|s| {
            let [i, j, k] = s.index.map(|v| v as i64);
            !(-1..=1).any(|dk| {
                (-1..=1).any(|dj| (-1..=1).any(|di| occupied.get_signed(i + di, j + dj, k + dk)))
            })
        })
        .collect())
}

/// The finite points the frame stages start from.
pub(crate) enum FrameInput<'a> {
    /// The points themselves.
    Cloud(Cow<'a, [DVec3]>),
    /// A rig's merged cloud in bands (non-finite points left out).
    Rig(gtd_merge::ScannedRig),
}

impl<'a> FrameInput<'a> {
    /// The points downsampled at `leaf` (`downsample`), or all of them.
    fn downsampled(self, downsample: bool, leaf: f64) -> Result<Vec<DVec3>, PipelineError> {
        let failed = stage_failed("downsample");
        match (self, downsample) {
            (Self::Cloud(points), true) => {
                gtd_merge::voxel_downsample(&points, leaf).map_err(failed)
            }
            (Self::Cloud(points), false) => Ok(points.into_owned()),
            (Self::Rig(scan), true) => scan.downsample(leaf).map_err(failed),
            (Self::Rig(scan), false) => Ok(scan.finite_points()),
        }
    }

    /// The points themselves (a rig's concatenated).
    fn into_points(self) -> Cow<'a, [DVec3]> {
        match self {
            Self::Cloud(points) => points,
            Self::Rig(scan) => Cow::Owned(scan.finite_points()),
        }
    }
}

/// The detector: a validated config and the gripper mask built from it.
#[derive(Debug, Clone)]
pub struct Pipeline {
    pub(crate) config: Config,
    pub(crate) mask: GripperMask,
    /// What the config resolves to, once.
    pub(crate) plan: Plan,
}

/// Method `gtd`: how far below a target's best G_P a member may score and still be chosen as
/// its best voxel for being higher (the peak of the hold).
pub const PEAK_TIE: f64 = 0.05;

pub(crate) struct Clock {
    pub(crate) timings: Vec<StageTime>,
    last: Instant,
}

impl Clock {
    pub(crate) fn new() -> Self {
        Self {
            timings: Vec::new(),
            last: Instant::now(),
        }
    }
    pub(crate) fn lap(&mut self, stage: &'static str) {
        let now = Instant::now();
        self.timings.push(StageTime {
            stage,
            ms: (now - self.last).as_secs_f64() * 1e3,
        });
        self.last = now;
    }
}

impl Pipeline {
    /// Validates `config` and builds the gripper mask it describes.
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] for any invalid parameter.
    pub fn new(config: Config) -> Result<Self, PipelineError> {
        let plan = Plan::new(&config)?;
        let params = plan.gripper;
        let model = config.gripper.model;
        let h_add = config.gripper.h_add;
        let mask =
            GripperMask::generate(&params, config.grid.voxel_size, model, h_add).map_err(|e| {
                let name = match &e {
                    gtd_mask::MaskError::VoxelSize(_) => "grid.voxel_size".to_string(),
                    gtd_mask::MaskError::InvalidParameter { parameter, .. } => {
                        format!("gripper.params.{parameter}")
                    }
                    _ => "gripper".to_string(),
                };
                PipelineError::Parameter {
                    name,
                    why: e.to_string(),
                }
            })?;
        Ok(Self { config, mask, plan })
    }

    /// A pipeline with a mask given directly (e.g. loaded from a voxel list); its `h_add` is
    /// replaced by the config's.
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] for any invalid parameter.
    pub fn with_mask(config: Config, mask: GripperMask) -> Result<Self, PipelineError> {
        let plan = Plan::new(&config)?;
        let h_add = config.gripper.h_add;
        let cs = config.grid.voxel_size;
        if let Some(made_for) = mask.voxel_size() {
            if (made_for - cs).abs() > 1e-9 * cs {
                return Err(PipelineError::Parameter {
                    name: "grid.voxel_size".into(),
                    why: format!("{cs} m, but the mask was made for {made_for} m voxels"),
                });
            }
        }
        Ok(Self {
            mask: mask.with_h_add(h_add).with_voxel_size(cs),
            config,
            plan,
        })
    }

    /// The effective configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The gripper mask matched against the terrain.
    pub fn mask(&self) -> &GripperMask {
        &self.mask
    }

    /// Runs the real-time case: merges the rig's depth images into one robot-frame cloud
    /// (docs/METHOD.md stages 1–2), then the stages of [`Pipeline::run`]; in method `gtd` the terrain
    /// frame uses the robot's up (+z, REP-103) and x axis. The merge time is reported as stage
    /// `merge`.
    ///
    /// # Errors
    /// Any stage's error.
    pub fn run_depth(
        &self,
        rig: &gtd_merge::Rig,
        images: &[gtd_camera::DepthImage],
    ) -> Result<Detection, PipelineError> {
        // The merged cloud is never concatenated (docs/PERFORMANCE.md, "Real-time cycle"): the
        // `merge` lap back-projects and transforms the images in bands of rows, counting and
        // bounding them on the way; `downsample` bins the bands.
        let mut clock = Clock::new();
        let scan = gtd_merge::ScannedRig::scan(rig, images).map_err(stage_failed("merge"))?;
        clock.lap("merge");
        // The scan counted the non-finite points and kept only the finite ones.
        let (merged, non_finite) = (scan.merged(), scan.non_finite());
        self.run_finite(
            merged,
            non_finite,
            Source::Rig,
            FrameInput::Rig(scan),
            clock,
        )
    }

    /// Runs every stage on a cloud in the input frame.
    ///
    /// # Errors
    /// [`PipelineError::Stage`] naming the stage that refused the input (too few points, grid
    /// over budget, …).
    pub fn run(&self, cloud: &[DVec3]) -> Result<Detection, PipelineError> {
        let clock = Clock::new();
        // Copy the input only when there is something to drop (a sensor frame is 1.4 M points).
        let finite: Cow<[DVec3]> = if cloud.iter().all(|p| p.is_finite()) {
            Cow::Borrowed(cloud)
        } else {
            let mut owned = cloud.to_vec();
            gtd_merge::retain_finite(&mut owned);
            Cow::Owned(owned)
        };
        let dropped = cloud.len() - finite.len();
        self.run_finite(
            cloud.len(),
            dropped,
            Source::Cloud,
            FrameInput::Cloud(finite),
            clock,
        )
    }

    /// Every stage from the finite points on: `input_points` were given, `dropped_non_finite`
    /// of them were not finite and are not in `finite`. `clock` started with the run.
    fn run_finite(
        &self,
        input_points: usize,
        dropped_non_finite: usize,
        source: Source,
        finite: FrameInput<'_>,
        mut clock: Clock,
    ) -> Result<Detection, PipelineError> {
        if input_points == dropped_non_finite {
            return Err(PipelineError::Stage {
                stage: "input",
                message: format!("no finite points (of {input_points} given)"),
            });
        }
        clock.lap("filter");
        let c = &self.config;
        let cs = c.grid.voxel_size;
        let (frame, frame_diagnostics, terrain_cloud) = match c.method {
            Method::Thesis => self.thesis_frame(finite, &mut clock)?,
            Method::Gtd => self.gtd_frame(finite, source, &mut clock)?,
        };
        let downsampled_points = terrain_cloud.len();

        // Method `gtd`: the ground surface and the grasp scorer's index need only the terrain
        // cloud, so they are built on the other core while the (single-threaded) interpolation
        // runs; their errors are reported where they were before (after the interpolation's,
        // the voxel grid's and the matching's). The `interpolate` lap then spans both sides,
        // `ground` is the ground flags alone and `grasp` the pivot scoring alone. Method
        // `thesis` has nothing to run beside it. (A `rayon::join` called from outside the pool
        // ran the interpolation on a worker, whose allocator arena kept ~23 MB more resident.)
        let (interpolation, (ground_surface, scorer)) = match c.method {
            Method::Thesis => (self.interpolate(&terrain_cloud), (None, None)),
            Method::Gtd => {
                // The interpolation on the calling thread (its large buffers in that thread's
                // arena, as in method `thesis`), the rest spawned into the pool beside it.
                let mut beside = (None, None);
                let interpolation = rayon::in_place_scope(|scope| {
                    scope.spawn(|_| {
                        beside = (
                            Some(self.ground_surface(&terrain_cloud)),
                            self.plan
                                .grasp
                                .map(|params| GraspScorer::new(&terrain_cloud, params)),
                        );
                    });
                    self.interpolate(&terrain_cloud)
                });
                (interpolation, beside)
            }
        };
        let (surface_cloud, interp_spacing, interp_max_gap) = match interpolation? {
            Some(i) => (i.points, Some(i.spacing), i.max_gap),
            None => (terrain_cloud.clone(), None, None),
        };
        clock.lap("interpolate");

        let grid = VoxelGrid::from_points(&surface_cloud, cs, c.grid.cell_budget)
            .map_err(stage_failed("voxel grid"))?;
        clock.lap("voxelize");

        let tsv = u32::try_from(c.matching.tsv).unwrap_or(u32::MAX);
        let mut scores = gtd_matcher::match_grid(&grid, &self.mask, &MatchParams { tsv })
            .map_err(stage_failed("matching"))?;
        clock.lap("matching");

        let (ground, ground_surface): (Vec<bool>, _) = match ground_surface {
            None => (
                scores
                    .iter()
                    .map(|s| grid.centre(s.index).z < c.matching.ground_threshold)
                    .collect(),
                None,
            ),
            Some(surface) => {
                let surface = surface?;
                let clearance = self.plan.ground_clearance;
                let flags = scores
                    .iter()
                    .map(|s| surface.height_above(grid.centre(s.index)) <= clearance)
                    .collect();
                (flags, Some(surface))
            }
        };
        clock.lap("ground");
        // Method `gtd`: score the pivots against the measured surface (gtd-grasp), not the
        // voxel layers; interpolated surface is not measured and counts as unseen.
        let grasp = match scorer {
            Some(scorer) => {
                let scorer = scorer.map_err(stage_failed("grasp"))?;
                let pivots: Vec<DVec3> = scores.iter().map(|s| grid.centre(s.index)).collect();
                // Ground pivots are not scored: G_P 0 (docs/METHOD.md, "Scoring and gripper fit").
                // Graded across the palm's reach (docs/METHOD.md, "Graded graspability").
                let grasp = scorer.score_map(&pivots, &ground);
                for (s, g) in scores.iter_mut().zip(&grasp) {
                    s.graspability = g.graspability;
                }
                clock.lap("grasp");
                grasp
            }
            None => Vec::new(),
        };

        let interpolated = match (c.method, interp_spacing) {
            (Method::Gtd, Some(_)) => {
                interpolated_only(&grid, &scores, &terrain_cloud, c.grid.cell_budget)?
            }
            _ => vec![false; scores.len()],
        };

        let mut detection = Detection {
            method: c.method,
            input_points,
            dropped_non_finite,
            downsampled_points,
            frame,
            frame_diagnostics,
            terrain_cloud,
            surface_cloud,
            interp_spacing,
            interp_max_gap,
            grid,
            scores,
            grasp,
            ground,
            interpolated,
            ground_surface,
            curvature: None,
            curvature_evaluated: 0,
            combined: Vec::new(),
            targets: Vec::new(),
            timings: Vec::new(),
        };
        clock.lap("flags");

        if c.curvature.enabled {
            self.targets(&mut detection, &mut clock)?;
        }
        detection.timings = clock.timings;
        Ok(detection)
    }

    /// The interpolation stage (when on).
    fn interpolate(&self, terrain_cloud: &[DVec3]) -> Result<Option<Interpolated>, PipelineError> {
        let c = &self.config;
        if !c.preprocess.interpolate {
            return Ok(None);
        }
        let max_gap = match c.method {
            Method::Thesis => None,
            Method::Gtd => c.preprocess.interp_max_gap.or_else(|| {
                gtd_interp::point_spacing(terrain_cloud).map(|s| gtd_interp::GAP_SPACINGS * s)
            }),
        };
        let options = gtd_interp::InterpOptions {
            spacing: c.preprocess.interp_spacing,
            max_edge: c.preprocess.interp_max_edge,
            max_gap,
            ..gtd_interp::InterpOptions::default()
        };
        let interp = gtd_interp::interpolate(terrain_cloud, &options)
            .map_err(stage_failed("interpolation"))?;
        if interp.points.is_empty() {
            return Err(PipelineError::Stage {
                stage: "interpolation",
                message: format!(
                    "no point left: no triangle is shorter than preprocess.interp_max_edge = {} m; \
                     raise it or leave it unset",
                    c.preprocess.interp_max_edge.unwrap_or(f64::INFINITY)
                ),
            });
        }
        Ok(Some(Interpolated {
            points: interp.points,
            spacing: interp.spacing,
            max_gap,
        }))
    }

    /// Method `gtd`'s local ground surface of the terrain cloud.
    fn ground_surface(
        &self,
        terrain_cloud: &[DVec3],
    ) -> Result<gtd_ground::GroundSurface, PipelineError> {
        let c = &self.config;
        gtd_ground::GroundSurface::estimate(
            terrain_cloud,
            &gtd_ground::GroundParams {
                cell: c.ground_cell(),
                radius: c.ground.radius,
                window: c.ground.window,
                ..gtd_ground::GroundParams::default()
            },
        )
        .map_err(stage_failed("ground"))
    }

    /// Method `thesis`: downsampling in the input frame, then the regression plane and the
    /// orientation rule of SPEC stage 3.
    fn thesis_frame(
        &self,
        finite: FrameInput<'_>,
        clock: &mut Clock,
    ) -> Result<(TerrainFrame, FrameDiagnostics, Vec<DVec3>), PipelineError> {
        let c = &self.config;
        let points = finite.downsampled(c.preprocess.downsample, c.grid.voxel_size)?;
        clock.lap("downsample");
        let policy = OrientationPolicy {
            mode: c.orientation.mode,
            viewpoint: DVec3::from_array(c.orientation.viewpoint),
            up: DVec3::from_array(c.orientation.up),
        };
        let (frame, diagnostics) =
            gtd_plane::terrain_frame(&points, &policy).map_err(stage_failed("plane fit"))?;
        let terrain = frame.to_terrain_all(&points);
        clock.lap("plane");
        Ok((frame, diagnostics, terrain))
    }

    /// Method `gtd` (docs/METHOD.md "Frame"): the cloud kind and the frame from every finite
    /// point, downsampling in that frame (leaves that move with the cloud), then the
    /// lower-envelope refit. The rig's cloud is downsampled first (speed; it needs no motion
    /// invariance, its frame is the robot's).
    pub(crate) fn gtd_frame(
        &self,
        finite: FrameInput<'_>,
        source: Source,
        clock: &mut Clock,
    ) -> Result<(TerrainFrame, FrameDiagnostics, Vec<DVec3>), PipelineError> {
        let c = &self.config;
        let cs = c.grid.voxel_size;
        let kind = match (source, c.orientation.mode, c.orientation.kind) {
            (_, OrientationMode::UpHint, _) | (_, OrientationMode::Auto, CloudKindName::World) => {
                KindChoice::Forced(CloudKind::World)
            }
            (_, OrientationMode::Viewpoint, _)
            | (_, OrientationMode::Auto, CloudKindName::Sensor) => {
                KindChoice::Forced(CloudKind::Sensor)
            }
            (Source::Rig, OrientationMode::Auto, CloudKindName::Auto) => {
                KindChoice::Forced(CloudKind::Robot)
            }
            (Source::Cloud, OrientationMode::Auto, CloudKindName::Auto) => KindChoice::Auto,
        };
        let policy = GtdFramePolicy {
            kind,
            viewpoint: DVec3::from_array(c.orientation.viewpoint),
            up: DVec3::from_array(c.orientation.up),
        };
        let plane_error = stage_failed::<gtd_plane::PlaneError>("plane fit");
        let (frame, mut diagnostics, terrain) = if source == Source::Rig {
            let points = finite.downsampled(c.preprocess.downsample, cs)?;
            clock.lap("downsample");
            let (frame, diagnostics) =
                gtd_plane::terrain_frame_gtd(&points, &policy).map_err(&plane_error)?;
            let terrain = frame.to_terrain_all(&points);
            clock.lap("plane");
            (frame, diagnostics, terrain)
        } else {
            let finite = finite.into_points();
            let (frame, diagnostics) =
                gtd_plane::terrain_frame_gtd(&finite, &policy).map_err(&plane_error)?;
            let terrain = frame.to_terrain_all(&finite);
            drop(finite);
            clock.lap("plane");
            let terrain =
                FrameInput::Cloud(Cow::Owned(terrain)).downsampled(c.preprocess.downsample, cs)?;
            clock.lap("downsample");
            (frame, diagnostics, terrain)
        };
        let envelope = gtd_plane::lower_envelope_plane(&terrain, DVec3::Z).map_err(&plane_error)?;
        // Turn the frame onto the envelope's normal; the points are turned in terrain
        // coordinates (not through the input frame: survey offsets would round them).
        let local = gtd_plane::tilt_rotation(envelope.plane.normal);
        let inverse = local.transpose();
        let terrain: Vec<DVec3> = terrain.iter().map(|&p| inverse * p).collect();
        let frame = TerrainFrame {
            origin: frame.origin,
            rotation: frame.rotation * local,
        };
        diagnostics.envelope = Some(envelope);
        diagnostics.tilt_from_input_z_rad = frame.z_axis().z.clamp(-1.0, 1.0).acos();
        clock.lap("envelope");
        Ok((frame, diagnostics, terrain))
    }

    pub(crate) fn targets(
        &self,
        d: &mut Detection,
        clock: &mut Clock,
    ) -> Result<(), PipelineError> {
        let c = &self.config;
        let cs = c.grid.voxel_size;
        let params = CurvatureParams {
            radius: self.plan.curvature_radius,
            min_neighbors: c.curvature.min_neighbors,
            k_min: c.curvature.k_min,
        };
        let (pivots, gp, excluded) = target_inputs(d);
        let threshold = c.matching.graspability_threshold;
        let distance = c.curvature.peak_distance.unwrap_or(1.5 * cs);
        let evaluate_at = |queries: Vec<usize>| {
            let at = gtd_convex::compute_curvature_at(&d.surface_cloud, &queries, &params)?;
            let mut full = vec![NOT_EVALUATED; d.surface_cloud.len()];
            for (q, k) in queries.iter().zip(at) {
                if let Some(slot) = full.get_mut(*q) {
                    *slot = k;
                }
            }
            Ok(full)
        };
        let curvature = match (c.curvature.scope, &d.ground_surface) {
            // Method `gtd`: the ground is flagged and never holds a target; its points are not
            // evaluated (on a rock field most of the surface).
            (CurvatureScope::All, Some(ground)) => {
                let clearance = self.plan.ground_clearance;
                let above: Vec<usize> = d
                    .surface_cloud
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| ground.height_above(**p) > clearance)
                    .map(|(i, _)| i)
                    .collect();
                evaluate_at(above)
            }
            (CurvatureScope::All, None) => gtd_convex::compute_curvature(&d.surface_cloud, &params),
            (CurvatureScope::Candidates, _) => {
                // A peak farther than `distance` from every graspable pivot cannot combine:
                // evaluate only the surface near those pivots.
                let graspable: Vec<DVec3> = (0..gp.len())
                    .filter(|&i| gp[i] >= threshold && !excluded[i])
                    .map(|i| pivots[i])
                    .collect();
                gtd_convex::points_near(&d.surface_cloud, &graspable, distance)
                    .and_then(evaluate_at)
            }
        }
        .map_err(stage_failed("curvature"))?;
        d.curvature_evaluated = curvature.iter().filter(|k| k.neighbors > 0).count();
        clock.lap("curvature");

        let peaks: Vec<DVec3> = d
            .surface_cloud
            .iter()
            .zip(&curvature)
            .filter(|(_, k)| k.class == SurfaceClass::ConvexPeak)
            .map(|(p, _)| *p)
            .collect();
        d.combined =
            gtd_convex::combined_points(&pivots, &gp, &excluded, &peaks, threshold, distance)
                .map_err(stage_failed("combined criterion"))?;
        d.curvature = Some(curvature);
        self.cluster(d)?;
        clock.lap("targets");
        Ok(())
    }

    /// Stage 9's clustering: the targets of `d.combined` (or of the graspable pivots, by the
    /// criterion), ranked, with the best voxel and its pose. Reads only the pivots, their
    /// scores, flags and grasp poses, and the frame, so it runs as well on a map stitched
    /// from tiles (docs/METHOD.md "Tiles").
    pub(crate) fn cluster(&self, d: &mut Detection) -> Result<(), PipelineError> {
        let c = &self.config;
        let (pivots, gp, excluded) = target_inputs(d);
        let threshold = c.matching.graspability_threshold;
        let candidates: Vec<usize> = match c.curvature.criterion {
            Criterion::Combined => d.combined.clone(),
            Criterion::Graspability => (0..gp.len())
                .filter(|&i| gp[i] >= threshold && !excluded[i])
                .collect(),
        };
        let palm_m = self.plan.gripper.palm_diameter / 1000.0;
        let tolerance = c.curvature.cluster_tolerance.unwrap_or(palm_m);
        let mut clusters = gtd_convex::cluster_targets(&pivots, &gp, &candidates, tolerance)
            .map_err(stage_failed("targets"))?;
        // Method `gtd`: many voxels of a hold score nearly alike (it can be grasped from a range
        // of directions); among the members within PEAK_TIE of the best G_P, the highest (terrain
        // z; ties: the higher G_P, then nearest the centroid) is the best voxel — the hold's
        // peak, where a planner puts the gripper (SPEC "Two methods" 8), not a point on its rim
        // or flank. G_P before distance: with graded G_P the voxels of one layer differ, and a
        // near-tie of distances (rounded centroid sums) must not pick between them.
        if c.method == Method::Gtd {
            // A target spanning two holds whose graspable flanks touch (HubRobo's holds, 6–8 cm
            // apart) is one target per hold top (docs/METHOD.md, "Targets").
            clusters =
                gtd_convex::split_at_peaks(clusters, &pivots, &gp, tolerance / 2.0, tolerance)
                    .map_err(stage_failed("targets"))?;
            for t in &mut clusters {
                let floor = t.score - PEAK_TIE;
                // Members in reach of the best G_P; the highest of them; its best G_P.
                let eligible: Vec<(usize, DVec3, f64)> = t
                    .member_indices
                    .iter()
                    .filter_map(|&i| Some((i, *pivots.get(i)?, *gp.get(i)?)))
                    .filter(|(_, _, g)| *g >= floor)
                    .collect();
                let top = eligible
                    .iter()
                    .map(|(_, p, _)| p.z)
                    .fold(f64::NEG_INFINITY, f64::max);
                let at_top = |p: &DVec3| p.z == top;
                let top_g = eligible
                    .iter()
                    .filter(|(_, p, _)| at_top(p))
                    .map(|(_, _, g)| *g)
                    .fold(f64::NEG_INFINITY, f64::max);
                // G_P equal to rounding (1e-9) is a tie, broken by the distance to the centroid;
                // distances equal to rounding (1e-9 m: two voxels placed symmetrically about
                // it) by the pivot's order, which does not move with the cloud.
                let peak: Vec<(usize, DVec3, f64)> = eligible
                    .iter()
                    .filter(|(_, p, g)| at_top(p) && *g >= top_g - 1e-9)
                    .copied()
                    .collect();
                let distance = |p: DVec3| (p - t.centroid).length();
                let nearest = peak
                    .iter()
                    .map(|(_, p, _)| distance(*p))
                    .fold(f64::INFINITY, f64::min);
                let best = peak
                    .iter()
                    .filter(|(_, p, _)| distance(*p) <= nearest + 1e-9)
                    .min_by_key(|(i, _, _)| *i)
                    .copied();
                if let Some((i, p, g)) = best {
                    (t.best_index, t.best, t.score) = (i, p, g);
                }
            }
            // Ranked by the best voxel's G_P (stable: equal scores keep the clustering's order).
            clusters.sort_by(|a, b| b.score.total_cmp(&a.score));
        }
        d.targets = clusters
            .into_iter()
            .enumerate()
            .map(|(rank, t)| TargetReport {
                rank: rank + 1,
                score: t.score,
                members: t.members,
                centroid_terrain: t.centroid,
                best_terrain: t.best,
                centroid_input: d.frame.to_input(t.centroid),
                best_input: d.frame.to_input(t.best),
                best_pivot: t.best_index,
                pose: d.grasp.get(t.best_index).and_then(|g| {
                    g.pose.map(|p| TargetPose {
                        terrain: p,
                        input: p.transformed(d.frame.rotation, d.frame.origin),
                        fit: g.fit,
                    })
                }),
            })
            .collect();
        Ok(())
    }
}

/// The pivots' centres, their G_P and which of them can never be targets (ground or
/// interpolated-only), as the curvature and clustering stages read them.
fn target_inputs(d: &Detection) -> (Vec<DVec3>, Vec<f64>, Vec<bool>) {
    let pivots = d.scores.iter().map(|s| d.grid.centre(s.index)).collect();
    let gp = d.scores.iter().map(|s| s.graspability).collect();
    let excluded = d
        .ground
        .iter()
        .zip(&d.interpolated)
        .map(|(&g, &i)| g || i)
        .collect();
    (pivots, gp, excluded)
}

#[cfg(test)]
mod depth_tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::config::preset;

    /// A detection as text without its timings; `Debug` prints every f64 exactly.
    fn fingerprint(mut d: Detection) -> String {
        d.timings.clear();
        format!("{d:?}")
    }

    /// `run_depth` (fused merge and downsampling) gives exactly what merging the images into
    /// one cloud and running the rig's stages on it gives, in both methods and with the
    /// downsampling off.
    #[test]
    fn run_depth_equals_the_merged_cloud_path() {
        let scene = gtd_scene::Scene::rocks(1);
        let rig = gtd_merge::Rig::scar_e();
        let pose = gtd_scene::robot_pose(0.0, 0.0, 0.35, 0.0, 0.0, 0.0);
        let images = gtd_scene::render_depth(&scene, &rig, &pose).unwrap();
        let cloud = gtd_merge::merge(&rig, &images).unwrap();
        let mut configs = Vec::new();
        for method in [Method::Gtd, Method::Thesis] {
            let mut c = preset("scenario4-realtime").unwrap();
            c.method = method;
            configs.push(c);
        }
        // Without downsampling (coarse voxels keep it quick).
        let mut c = preset("scenario4-realtime").unwrap();
        c.preprocess.downsample = false;
        c.preprocess.interpolate = false;
        c.curvature.enabled = false;
        c.grid.voxel_size = 0.03;
        configs.push(c);
        for config in configs {
            let p = Pipeline::new(config).unwrap();
            let fused = p.run_depth(&rig, &images).unwrap();
            let stages: Vec<&str> = fused.timings.iter().map(|t| t.stage).collect();
            assert_eq!(
                stages.get(..3),
                Some(&["merge", "filter", "downsample"][..])
            );
            let steps = p
                .run_finite(
                    cloud.len(),
                    0,
                    Source::Rig,
                    FrameInput::Cloud(Cow::Borrowed(&cloud)),
                    Clock::new(),
                )
                .unwrap();
            assert_eq!(fingerprint(fused), fingerprint(steps));
        }
    }
}
