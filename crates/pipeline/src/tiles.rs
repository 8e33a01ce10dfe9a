//! Maps larger than memory: one terrain frame and voxel lattice for the whole map, square tiles
//! with halos run independently, and their interiors stitched into one detection
//! (docs/METHOD.md "Tiles").
//!
//! The flow: [`Pipeline::map_context`] (or [`MapContext::new`] with a frame computed elsewhere)
//! fixes the frame, the lattice anchor and the map's lattice extent; [`TilePlan::new`] cuts the
//! extent into tiles of `n` voxels with a halo of `h` voxels ([`Pipeline::auto_halo`] derives
//! the smallest safe halo from the config); [`Pipeline::run_tile`] runs one tile (any superset
//! of its points in, its interior out); [`Pipeline::stitch`] merges the tile results, in any
//! order, into a [`Detection`] equal to [`Pipeline::run_in_context`] on the whole map.

use std::collections::BTreeMap;

use glam::{DVec2, DVec3};
use gtd_convex::PointCurvature;
use gtd_grasp::{GraspScore, GraspScorer};
use gtd_matcher::{MatchParams, PivotScore};
use gtd_plane::{FrameDiagnostics, TerrainFrame};
use gtd_voxel::VoxelGrid;

use crate::config::Method;
use crate::run::{Clock, Detection, FrameInput, Source, StageTime, NOT_EVALUATED};
use crate::{stage_failed, Pipeline, PipelineError};

/// What every tile of one map shares: the terrain frame, the voxel lattice (anchor and the
/// map's extent on it) and the input's point counts.
#[derive(Debug, Clone, PartialEq)]
pub struct MapContext {
    /// The terrain frame of the whole map.
    pub frame: TerrainFrame,
    /// How the frame was decided.
    pub frame_diagnostics: FrameDiagnostics,
    /// Lattice anchor in the terrain frame: voxel (and downsampling leaf) `g` spans
    /// `anchor + (g + [0, 1))·voxel_size`. At most every point of the map, per axis.
    pub anchor: DVec3,
    /// Voxel size of the lattice \[m\].
    pub voxel_size: f64,
    /// Lowest lattice index of any point of the map, per axis.
    pub lo: [i64; 3],
    /// Highest lattice index of any point of the map, per axis.
    pub hi: [i64; 3],
    /// Points of the input (finite or not).
    pub input_points: usize,
    /// Non-finite input points.
    pub dropped_non_finite: usize,
}

impl MapContext {
    /// The context of a map with a given frame: one pass over the map's points (in any chunks,
    /// see [`ExtentAccumulator`]) for the anchor and the extent.
    ///
    /// # Errors
    /// [`PipelineError::Stage`] (`tiles`) when no point is finite, or the voxel size is not.
    pub fn new(
        frame: TerrainFrame,
        frame_diagnostics: FrameDiagnostics,
        voxel_size: f64,
        extent: &ExtentAccumulator,
    ) -> Result<Self, PipelineError> {
        let (Some(min), Some(max)) = (extent.min, extent.max) else {
            return Err(PipelineError::Stage {
                stage: "tiles",
                message: format!("no finite point (of {} given)", extent.points),
            });
        };
        if !(voxel_size.is_finite() && voxel_size > 0.0) {
            return Err(PipelineError::Parameter {
                name: "grid.voxel_size".into(),
                why: format!("must be a positive length, got {voxel_size}"),
            });
        }
        let anchor = min;
        let hi = lattice(anchor, voxel_size, max);
        Ok(Self {
            frame,
            frame_diagnostics,
            anchor,
            voxel_size,
            lo: [0; 3],
            hi,
            input_points: extent.points,
            dropped_non_finite: extent.non_finite,
        })
    }

    /// Lattice cell of a terrain-frame point: `floor((p − anchor)/voxel_size)` (the arithmetic of
    /// the voxel grid and the downsampling).
    pub fn lattice_of(&self, terrain: DVec3) -> [i64; 3] {
        lattice(self.anchor, self.voxel_size, terrain)
    }
}

fn lattice(anchor: DVec3, cs: f64, p: DVec3) -> [i64; 3] {
    let rel = ((p - anchor) / cs).floor();
    [rel.x as i64, rel.y as i64, rel.z as i64]
}

/// The terrain-frame bounds of a map, accumulated chunk by chunk (a streamed input).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExtentAccumulator {
    min: Option<DVec3>,
    max: Option<DVec3>,
    points: usize,
    non_finite: usize,
}

impl ExtentAccumulator {
    /// Adds a chunk of input-frame points, transformed by `frame`.
    pub fn add(&mut self, frame: &TerrainFrame, points: &[DVec3]) {
        self.points += points.len();
        for &p in points {
            if !p.is_finite() {
                self.non_finite += 1;
                continue;
            }
            let t = frame.to_terrain(p);
            self.min = Some(self.min.map_or(t, |m| m.min(t)));
            self.max = Some(self.max.map_or(t, |m| m.max(t)));
        }
    }
}

/// A bounded subsample of a map for its terrain frame, fed chunk by chunk: one point per
/// cube of side `leaf` (input frame), the centroid of the points in it (summed in input
/// order). Memory: one entry per occupied cube, whatever the number of points.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSample {
    leaf: f64,
    cells: std::collections::HashMap<[i64; 3], (DVec3, u64)>,
}

impl FrameSample {
    /// Default cube side \[m\]: 5 cm keeps ~400 points per m² of map.
    pub const DEFAULT_LEAF: f64 = 0.05;

    /// An empty sample with cubes of `leaf` metres (non-positive or non-finite: the default).
    pub fn new(leaf: f64) -> Self {
        let leaf = if leaf.is_finite() && leaf > 0.0 {
            leaf
        } else {
            Self::DEFAULT_LEAF
        };
        Self {
            leaf,
            cells: std::collections::HashMap::new(),
        }
    }

    /// Adds a chunk of input-frame points (non-finite ones are skipped).
    pub fn add(&mut self, points: &[DVec3]) {
        for &p in points.iter().filter(|p| p.is_finite()) {
            let c = (p / self.leaf).floor();
            let e = self
                .cells
                .entry([c.x as i64, c.y as i64, c.z as i64])
                .or_insert((DVec3::ZERO, 0));
            e.0 += p;
            e.1 += 1;
        }
    }

    /// The sample, sorted by cube (deterministic).
    pub fn points(&self) -> Vec<DVec3> {
        let mut cells: Vec<(&[i64; 3], &(DVec3, u64))> = self.cells.iter().collect();
        cells.sort_by_key(|(k, _)| (k[2], k[1], k[0]));
        cells
            .into_iter()
            .map(|(_, (sum, n))| *sum / *n as f64)
            .collect()
    }

    /// Cubes occupied so far.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
}

/// One tile: its interior, lattice cells `[ix·n, (ix+1)·n) × [iy·n, (iy+1)·n)` in x-y (all of z),
/// and the box it reads, the interior grown by the halo and clipped to the map's extent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Tile {
    /// Tile column (x).
    pub ix: i64,
    /// Tile row (y).
    pub iy: i64,
}

/// The tiles of a map: side `n` voxels, halo `h` voxels.
#[derive(Debug, Clone, PartialEq)]
pub struct TilePlan {
    /// Tile side in voxels.
    pub side: i64,
    /// Halo in voxels.
    pub halo: i64,
    /// Every tile that meets the map's extent, row by row.
    pub tiles: Vec<Tile>,
    lo: [i64; 3],
    hi: [i64; 3],
}

impl TilePlan {
    /// Tiles of `tile` metres (rounded to whole voxels) with a halo of `halo` metres (rounded
    /// up to whole voxels) over the map of `ctx`.
    ///
    /// # Errors
    /// [`PipelineError::Parameter`] (`tile`, `halo`) for a tile under one voxel or a negative
    /// or non-finite halo.
    pub fn new(ctx: &MapContext, tile: f64, halo: f64) -> Result<Self, PipelineError> {
        let cs = ctx.voxel_size;
        let side = (tile / cs).round();
        if !(1.0..1e12).contains(&side) {
            return Err(PipelineError::Parameter {
                name: "tile".into(),
                why: format!("{tile} m is not a tile of at least one voxel ({cs} m)"),
            });
        }
        let h = (halo / cs).ceil();
        if !(0.0..1e12).contains(&h) {
            return Err(PipelineError::Parameter {
                name: "halo".into(),
                why: format!("{halo} m must be a finite length ≥ 0"),
            });
        }
        let side = side as i64;
        let first = |a: usize| ctx.lo[a].div_euclid(side);
        let last = |a: usize| ctx.hi[a].div_euclid(side);
        let tiles = (first(1)..=last(1))
            .flat_map(|iy| (first(0)..=last(0)).map(move |ix| Tile { ix, iy }))
            .collect();
        Ok(Self {
            side,
            halo: h as i64,
            tiles,
            lo: ctx.lo,
            hi: ctx.hi,
        })
    }

    /// Lattice box `[lo, hi]` (inclusive) a tile reads: its interior plus the halo, clipped to
    /// the map, all of z.
    pub fn read_box(&self, t: Tile) -> ([i64; 3], [i64; 3]) {
        let (n, h) = (self.side, self.halo);
        (
            [
                (t.ix * n - h).max(self.lo[0]),
                (t.iy * n - h).max(self.lo[1]),
                self.lo[2],
            ],
            [
                ((t.ix + 1) * n - 1 + h).min(self.hi[0]),
                ((t.iy + 1) * n - 1 + h).min(self.hi[1]),
                self.hi[2],
            ],
        )
    }

    /// The tile whose interior holds lattice cell `g` (half-open interiors: every cell has
    /// exactly one).
    pub fn owner(&self, g: [i64; 3]) -> Tile {
        Tile {
            ix: g[0].div_euclid(self.side),
            iy: g[1].div_euclid(self.side),
        }
    }

    /// Whether lattice cell `g` lies in the interior of `t`.
    pub fn in_interior(&self, t: Tile, g: [i64; 3]) -> bool {
        self.owner(g) == t
    }
}

/// One pivot of a tile's interior, with everything stitching needs.
#[derive(Debug, Clone, PartialEq)]
pub struct TilePivot {
    /// Lattice cell of the pivot voxel.
    pub lattice: [i64; 3],
    /// Matcher score (its `index` is the tile grid's, replaced when stitching).
    pub score: PivotScore,
    /// Method `gtd`: the surface score.
    pub grasp: Option<GraspScore>,
    /// Ground flag.
    pub ground: bool,
    /// Interpolated-only flag.
    pub interpolated: bool,
    /// Passed the combined criterion.
    pub combined: bool,
}

/// One surface point of a tile's interior with its curvature (when the stage ran).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TilePoint {
    /// Terrain-frame position.
    pub terrain: DVec3,
    /// Curvature ([`NOT_EVALUATED`] when not evaluated or not run).
    pub curvature: PointCurvature,
}

/// What one tile contributes to the stitched map: its interior only.
#[derive(Debug, Clone, PartialEq)]
pub struct TileResult {
    /// The tile.
    pub tile: Tile,
    /// Input points the tile read (inside its box).
    pub read_points: usize,
    /// Interior pivots, in lattice order (z, then y, then x).
    pub pivots: Vec<TilePivot>,
    /// Interior downsampled (measured) points, terrain frame.
    pub measured: Vec<DVec3>,
    /// Interior surface points (the voxelized cloud) with their curvature.
    pub surface: Vec<TilePoint>,
    /// Stage times of the tile's run.
    pub timings: Vec<StageTime>,
}

impl Pipeline {
    /// The halo (m) a tile needs so that its interior equals the untiled run: the largest
    /// reach of any stage that reads points around an interior voxel (docs/METHOD.md "Tiles"):
    /// - matching: (mask half-width + 1) voxels;
    /// - method `gtd` scoring: normal radius + query radius + palm radius + 1 voxel (the axis
    ///   point `o` lies within the normal radius of the pivot, the profile within the query
    ///   radius of `o`, and the spread over the palm reads scores within the palm radius);
    /// - method `gtd` ground: 2·⌈window/cell⌉·cell (erosion, then dilation) + 2 cells (the
    ///   bilinear neighbour and the cell's own width) + 1 voxel;
    /// - curvature (when on): radius + peak distance + 1 voxel (a peak within the peak
    ///   distance of an interior pivot, its neighbours within the radius of the peak).
    ///
    /// Clustering needs no halo: the stitched map clusters the combined points of every tile.
    pub fn auto_halo(&self) -> f64 {
        let c = &self.config;
        let cs = c.grid.voxel_size;
        let mut halo = (self.mask.half() as f64 + 1.0) * cs;
        if let Some(g) = &self.plan.grasp {
            // + the palm radius: the spread over the palm reads pivots that far.
            halo = halo.max(g.normal_radius + g.query_radius() + g.palm_radius + cs);
        }
        if c.method == Method::Gtd {
            let cell = c.ground_cell();
            let reach = (c.ground.window / cell).ceil().max(1.0);
            halo = halo.max(2.0 * reach * cell + 2.0 * cell + cs);
        }
        if c.curvature.enabled {
            let distance = c.curvature.peak_distance.unwrap_or(1.5 * cs);
            halo = halo.max(self.plan.curvature_radius + distance + cs);
        }
        halo
    }

    /// The context of a map held in memory: the frame exactly as [`Pipeline::run`] computes
    /// it (method `gtd`: from every finite point, then the lower-envelope refit), the lattice
    /// from the map's terrain-frame bounds.
    ///
    /// # Errors
    /// Those of the frame stages; [`PipelineError::Parameter`] (`method`) in method `thesis`
    /// (tiles are method `gtd`'s).
    pub fn map_context(&self, cloud: &[DVec3]) -> Result<MapContext, PipelineError> {
        self.check_tileable()?;
        let finite: Vec<DVec3> = cloud.iter().copied().filter(|p| p.is_finite()).collect();
        if finite.is_empty() {
            return Err(PipelineError::Stage {
                stage: "input",
                message: format!("no finite points (of {} given)", cloud.len()),
            });
        }
        let mut clock = Clock::new();
        let (frame, diagnostics, _) = self.gtd_frame(
            FrameInput::Cloud(std::borrow::Cow::Owned(finite)),
            Source::Cloud,
            &mut clock,
        )?;
        let mut extent = ExtentAccumulator::default();
        extent.add(&frame, cloud);
        MapContext::new(frame, diagnostics, self.config.grid.voxel_size, &extent)
    }

    /// The terrain frame of a map from a sample of it (e.g. [`FrameSample::points`]): the
    /// same frame rule and lower-envelope refit as [`Pipeline::run`], on the sample. Then
    /// [`MapContext::new`] with the map's extent in that frame.
    ///
    /// # Errors
    /// Those of the frame stages; [`PipelineError::Parameter`] as [`Pipeline::map_context`].
    pub fn frame_from_sample(
        &self,
        sample: &[DVec3],
    ) -> Result<(TerrainFrame, FrameDiagnostics), PipelineError> {
        self.check_tileable()?;
        if sample.is_empty() {
            return Err(PipelineError::Stage {
                stage: "input",
                message: "no finite point in the frame sample".into(),
            });
        }
        let mut clock = Clock::new();
        let (frame, diagnostics, _) = self.gtd_frame(
            FrameInput::Cloud(std::borrow::Cow::Borrowed(sample)),
            Source::Cloud,
            &mut clock,
        )?;
        Ok((frame, diagnostics))
    }

    fn check_tileable(&self) -> Result<(), PipelineError> {
        let c = &self.config;
        if c.method != Method::Gtd {
            return Err(PipelineError::Parameter {
                name: "method".into(),
                why: "tiles run method `gtd` only".into(),
            });
        }
        if c.preprocess.interpolate {
            return Err(PipelineError::Parameter {
                name: "preprocess.interpolate".into(),
                why: "tiles do not interpolate yet (the interpolation grid and spacing are \
                      per cloud); turn it off"
                    .into(),
            });
        }
        Ok(())
    }

    /// The untiled run given a map context: the stages of [`Pipeline::run`] with the frame,
    /// the leaf and voxel lattice and the ground cells of `ctx` (the reference a tiled run is
    /// equal to). `cloud` is in the input frame.
    ///
    /// # Errors
    /// Any stage's error.
    pub fn run_in_context(
        &self,
        ctx: &MapContext,
        cloud: &[DVec3],
    ) -> Result<Detection, PipelineError> {
        self.run_box(ctx, cloud, ctx.lo, ctx.hi, true)
    }

    /// Runs one tile of `plan`: `cloud` (input frame) holds at least every point of the tile's
    /// read box (points outside it are ignored, so the whole map or any chunk covering the box
    /// will do); the result is the tile's interior. Deterministic, and independent of which
    /// other tiles run, where, and in what order.
    ///
    /// # Errors
    /// Any stage's error.
    pub fn run_tile(
        &self,
        ctx: &MapContext,
        plan: &TilePlan,
        tile: Tile,
        cloud: &[DVec3],
    ) -> Result<TileResult, PipelineError> {
        let (lo, hi) = plan.read_box(tile);
        let d = self.run_box(ctx, cloud, lo, hi, false)?;
        let lattice_of = |index: [usize; 3]| d.grid.lattice_index(index);
        let combined: std::collections::BTreeSet<usize> = d.combined.iter().copied().collect();
        let pivots = d
            .scores
            .iter()
            .enumerate()
            .filter(|(_, s)| plan.in_interior(tile, lattice_of(s.index)))
            .map(|(i, s)| TilePivot {
                lattice: lattice_of(s.index),
                score: *s,
                grasp: d.grasp.get(i).copied(),
                ground: d.ground.get(i).copied().unwrap_or(false),
                interpolated: d.interpolated.get(i).copied().unwrap_or(false),
                combined: combined.contains(&i),
            })
            .collect();
        let inside = |p: &DVec3| plan.in_interior(tile, ctx.lattice_of(*p));
        let measured = d.terrain_cloud.iter().copied().filter(inside).collect();
        let surface = d
            .surface_cloud
            .iter()
            .enumerate()
            .filter(|(_, p)| inside(p))
            .map(|(i, &p)| TilePoint {
                terrain: p,
                curvature: d
                    .curvature
                    .as_ref()
                    .and_then(|c| c.get(i).copied())
                    .unwrap_or(NOT_EVALUATED),
            })
            .collect();
        Ok(TileResult {
            tile,
            read_points: d.input_points,
            pivots,
            measured,
            surface,
            timings: d.timings,
        })
    }

    /// Merges tile results (any order; each tile once) into one detection: pivots and points
    /// in lattice order, then stage 9's clustering over every tile's combined points, so
    /// targets across tile borders are found once, as in the untiled run.
    ///
    /// # Errors
    /// [`PipelineError::Stage`] (`tiles`) for a tile given twice; the voxel grid's and the
    /// clustering's errors.
    pub fn stitch(
        &self,
        ctx: &MapContext,
        results: Vec<TileResult>,
    ) -> Result<Detection, PipelineError> {
        let c = &self.config;
        let mut by_tile = BTreeMap::new();
        for r in results {
            let tile = r.tile;
            if by_tile.insert(tile, r).is_some() {
                return Err(PipelineError::Stage {
                    stage: "tiles",
                    message: format!("tile ({}, {}) given twice", tile.ix, tile.iy),
                });
            }
        }
        let mut pivots: Vec<TilePivot> = Vec::new();
        let mut measured: Vec<DVec3> = Vec::new();
        let mut surface: Vec<TilePoint> = Vec::new();
        let mut timings: BTreeMap<&'static str, (usize, f64)> = BTreeMap::new();
        let mut read_points = 0usize;
        for (_, r) in by_tile {
            pivots.extend(r.pivots);
            measured.extend(r.measured);
            surface.extend(r.surface);
            read_points += r.read_points;
            for (order, t) in r.timings.iter().enumerate() {
                let e = timings.entry(t.stage).or_insert((order, 0.0));
                e.1 += t.ms;
            }
        }
        let key = |g: [i64; 3]| (g[2], g[1], g[0]);
        pivots.sort_by_key(|p| key(p.lattice));
        let point_key = |p: &DVec3| {
            let g = ctx.lattice_of(*p);
            (key(g), p.to_array().map(f64::to_bits))
        };
        measured.sort_by_key(point_key);
        surface.sort_by_key(|p| point_key(&p.terrain));
        let _ = read_points;

        let surface_cloud: Vec<DVec3> = surface.iter().map(|p| p.terrain).collect();
        let grid = VoxelGrid::from_points_in(
            &surface_cloud,
            c.grid.voxel_size,
            c.grid.cell_budget,
            ctx.anchor,
            ctx.lo,
            ctx.hi,
        )
        .map_err(stage_failed("voxel grid"))?;
        let offset = grid.offset();
        let mut scores = Vec::with_capacity(pivots.len());
        let mut grasp = Vec::new();
        let mut ground = Vec::with_capacity(pivots.len());
        let mut interpolated = Vec::with_capacity(pivots.len());
        let mut combined = Vec::new();
        for (i, p) in pivots.iter().enumerate() {
            let mut s = p.score;
            s.index = [0, 1, 2].map(|a| (p.lattice[a] - offset[a]).max(0) as usize);
            scores.push(s);
            if let Some(g) = p.grasp {
                grasp.push(g);
            }
            ground.push(p.ground);
            interpolated.push(p.interpolated);
            if p.combined {
                combined.push(i);
            }
        }
        let curvature = c
            .curvature
            .enabled
            .then(|| surface.iter().map(|p| p.curvature).collect::<Vec<_>>());
        let mut ordered: Vec<(usize, f64, &'static str)> =
            timings.into_iter().map(|(s, (o, ms))| (o, ms, s)).collect();
        ordered.sort_by(|a, b| a.0.cmp(&b.0).then(a.2.cmp(b.2)));
        let mut d = Detection {
            method: c.method,
            input_points: ctx.input_points,
            dropped_non_finite: ctx.dropped_non_finite,
            downsampled_points: measured.len(),
            frame: ctx.frame,
            frame_diagnostics: ctx.frame_diagnostics,
            terrain_cloud: measured,
            surface_cloud,
            interp_spacing: None,
            interp_max_gap: None,
            grid,
            scores,
            grasp,
            ground,
            interpolated,
            ground_surface: None,
            curvature_evaluated: curvature
                .as_ref()
                .map_or(0, |k| k.iter().filter(|k| k.neighbors > 0).count()),
            curvature,
            combined,
            targets: Vec::new(),
            timings: Vec::new(),
        };
        let start = std::time::Instant::now();
        if c.curvature.enabled {
            self.cluster(&mut d)?;
        }
        d.timings = ordered
            .into_iter()
            .map(|(_, ms, stage)| StageTime { stage, ms })
            .collect();
        d.timings.push(StageTime {
            stage: "stitch",
            ms: start.elapsed().as_secs_f64() * 1e3,
        });
        Ok(d)
    }

    /// The stages on the points of `cloud` inside the lattice box `[lo, hi]` (x-y; z whole).
    fn run_box(
        &self,
        ctx: &MapContext,
        cloud: &[DVec3],
        lo: [i64; 3],
        hi: [i64; 3],
        whole: bool,
    ) -> Result<Detection, PipelineError> {
        self.check_tileable()?;
        let c = &self.config;
        let cs = c.grid.voxel_size;
        if (cs - ctx.voxel_size).abs() > 1e-12 * cs {
            return Err(PipelineError::Parameter {
                name: "grid.voxel_size".into(),
                why: format!(
                    "{cs} m, but the map context's lattice is {} m",
                    ctx.voxel_size
                ),
            });
        }
        let mut clock = Clock::new();
        let mut dropped = 0usize;
        let mut terrain = Vec::new();
        for &p in cloud {
            if !p.is_finite() {
                dropped += 1;
                continue;
            }
            let t = ctx.frame.to_terrain(p);
            let g = ctx.lattice_of(t);
            if g[0] >= lo[0] && g[0] <= hi[0] && g[1] >= lo[1] && g[1] <= hi[1] {
                terrain.push(t);
            }
        }
        let read = terrain.len();
        if terrain.is_empty() {
            return Err(PipelineError::Stage {
                stage: "tiles",
                message: format!("no point in the lattice box {lo:?}..={hi:?}"),
            });
        }
        clock.lap("filter");
        let terrain = if c.preprocess.downsample {
            gtd_merge::voxel_downsample_anchored(&terrain, cs, ctx.anchor)
                .map_err(stage_failed("downsample"))?
        } else {
            terrain
        };
        clock.lap("downsample");
        let grid = VoxelGrid::from_points_in(&terrain, cs, c.grid.cell_budget, ctx.anchor, lo, hi)
            .map_err(stage_failed("voxel grid"))?;
        clock.lap("voxelize");
        let tsv = u32::try_from(c.matching.tsv).unwrap_or(u32::MAX);
        let mut scores = gtd_matcher::match_grid(&grid, &self.mask, &MatchParams { tsv })
            .map_err(stage_failed("matching"))?;
        clock.lap("matching");
        // Ground cells on their own lattice (anchor = the voxel lattice's), over the box.
        let cell = c.ground_cell();
        let cell_lo = |v: i64| ((v as f64 * cs) / cell).floor() as i64;
        let cell_hi = |v: i64| (((v + 1) as f64 * cs) / cell).ceil() as i64 - 1;
        let surface = gtd_ground::GroundSurface::estimate_in(
            &terrain,
            &gtd_ground::GroundParams {
                cell,
                radius: c.ground.radius,
                window: c.ground.window,
                ..gtd_ground::GroundParams::default()
            },
            DVec2::new(ctx.anchor.x, ctx.anchor.y),
            [cell_lo(lo[0]), cell_lo(lo[1])],
            [cell_hi(hi[0]), cell_hi(hi[1])],
        )
        .map_err(stage_failed("ground"))?;
        let clearance = self.plan.ground_clearance;
        let ground: Vec<bool> = scores
            .iter()
            .map(|s| surface.height_above(grid.centre(s.index)) <= clearance)
            .collect();
        clock.lap("ground");
        let grasp = match self.plan.grasp {
            Some(params) => {
                let scorer = GraspScorer::new(&terrain, params).map_err(stage_failed("grasp"))?;
                let pivots: Vec<DVec3> = scores.iter().map(|s| grid.centre(s.index)).collect();
                // Ground pivots are not scored, as in `Pipeline::run`.
                // Graded across the palm's reach (docs/METHOD.md, "Graded graspability").
                let grasp = scorer.score_map(&pivots, &ground);
                for (s, g) in scores.iter_mut().zip(&grasp) {
                    s.graspability = g.graspability;
                }
                grasp
            }
            None => Vec::new(),
        };
        clock.lap("grasp");
        let interpolated = vec![false; scores.len()];
        let mut detection = Detection {
            method: c.method,
            input_points: if whole { ctx.input_points } else { read },
            dropped_non_finite: if whole {
                ctx.dropped_non_finite
            } else {
                dropped
            },
            downsampled_points: terrain.len(),
            frame: ctx.frame,
            frame_diagnostics: ctx.frame_diagnostics,
            surface_cloud: terrain.clone(),
            terrain_cloud: terrain,
            interp_spacing: None,
            interp_max_gap: None,
            grid,
            scores,
            grasp,
            ground,
            interpolated,
            ground_surface: Some(surface),
            curvature: None,
            curvature_evaluated: 0,
            combined: Vec::new(),
            targets: Vec::new(),
            timings: Vec::new(),
        };
        if c.curvature.enabled {
            self.targets(&mut detection, &mut clock)?;
        }
        detection.timings = clock.timings;
        Ok(detection)
    }
}
