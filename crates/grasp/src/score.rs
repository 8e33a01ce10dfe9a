//! Scoring one pivot: local surface frame, sector height profile, the three fit terms.

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::grid::{Footprint, NeighbourGrid};
use crate::{GraspError, GraspParams};

/// How much better the straight approach (along the terrain's up) must score than the approach
/// along the surface normal to be chosen (docs/METHOD.md, "Approach axes").
pub const AXIS_MARGIN: f64 = 0.1;

/// How far G_P falls, at most, from the centre of a graspable feature to where the gripper
/// still closes around it (docs/METHOD.md, "Graded graspability"): G_P = free · closure ·
/// (1 − `CENTRING_DEPTH` · τ), τ ∈ [0, 1] the off-centre measure. Small enough that a feature
/// the gripper closes around fully stays above the graspability threshold 0.8.
pub const CENTRING_DEPTH: f64 = 0.15;

/// Fewest points within the normal radius for a local normal.
pub const MIN_NORMAL_POINTS: usize = 5;

/// Where and how the gripper would grasp: a right-handed orthonormal frame whose z axis is the
/// approach direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspPose {
    /// Where the palm touches the surface: on the approach axis through the pivot, at the
    /// highest measured surface within half a palm radius of the axis.
    pub position: DVec3,
    /// Unit vector out of the surface into free space (the gripper-scale surface normal, on the
    /// sky's side): the gripper moves along −`approach` to close.
    pub approach: DVec3,
    /// First tangent axis (the frame's x; the reference axis projected into the tangent plane).
    pub x_axis: DVec3,
    /// Second tangent axis, `approach × x_axis` (the frame's y).
    pub y_axis: DVec3,
}

impl GraspPose {
    /// The frame as a rotation matrix with columns (x, y, approach): local → input coordinates.
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_cols(self.x_axis, self.y_axis, self.approach)
    }

    /// The pose moved by a rigid motion `p ↦ rotation·p + translation`.
    pub fn transformed(&self, rotation: DMat3, translation: DVec3) -> Self {
        Self {
            position: rotation * self.position + translation,
            approach: rotation * self.approach,
            x_axis: rotation * self.x_axis,
            y_axis: rotation * self.y_axis,
        }
    }
}

/// The figures a score was computed from (lengths in metres, in the local frame).
///
/// Two exact shortcuts give G_P = 0 without the sector profile, and then only some figures:
/// * *no drop* — no point of the neighbourhood can lie L_S/2 below the palm: `sectors_seen = 0`,
///   `neighbours = 0`, the terms 0 and `min_drop` = an upper bound of its deepest drop;
/// * *not free* — a point (of the normal's neighbourhood, or met while walking the profile's)
///   rises 2·D_os above the palm within R_os: `free = 0`, `clearance` = that rise (a lower
///   bound), the rest as above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspFit {
    /// Free-volume term in [0, 1]: 1 when nothing rises above the palm within R_os.
    pub free: f64,
    /// Wrap term in [0, 1], the smallest over the sectors the closure judged by (every seen
    /// sector along the surface normal; the best opposite pair's along the terrain's up).
    pub wrap: f64,
    /// Contact term in [0, 1], the smallest over the same sectors.
    pub contact: f64,
    /// Height of the highest measured surface above the palm within R_os (≤ 0: free).
    pub clearance: f64,
    /// Over the same sectors, the smallest of each sector's deepest drop below the palm within
    /// R_os.
    pub min_drop: f64,
    /// Over the same sectors, the smallest contact slope of the closing spine path (degrees;
    /// 0 where a sector's spines meet nothing).
    pub min_contact_slope_deg: f64,
    /// Mean depth below the palm at which the closing spines meet the surface.
    pub mean_contact_depth: f64,
    /// Sectors with enough measured rings to be judged.
    pub sectors_seen: usize,
    /// Points in the pivot's neighbourhood (within [`GraspParams::query_radius`]).
    pub neighbours: usize,
    /// RMS distance of the normal's points from their plane (the normal fit's residual).
    pub plane_rms: f64,
}

impl GraspFit {
    const NONE: GraspFit = GraspFit {
        free: 0.0,
        wrap: 0.0,
        contact: 0.0,
        clearance: 0.0,
        min_drop: 0.0,
        min_contact_slope_deg: 0.0,
        mean_contact_depth: 0.0,
        sectors_seen: 0,
        neighbours: 0,
        plane_rms: 0.0,
    };
}

/// The score of one pivot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspScore {
    /// G_P in [0, 1]: free · closure of the better approach axis (crate docs).
    pub graspability: f64,
    /// The grasp pose; `None` when the pivot has too few points for a normal.
    pub pose: Option<GraspPose>,
    /// The fit figures.
    pub fit: GraspFit,
}

impl GraspScore {
    /// No score: G_P 0, no pose (too few points for a normal, or a pivot not scored).
    pub const NONE: GraspScore = GraspScore {
        graspability: 0.0,
        pose: None,
        fit: GraspFit::NONE,
    };
}

/// Hermite smoothstep: 0 at or below `e0`, 1 at or above `e1`, C¹ in between.
pub fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    if x.is_nan() {
        return 0.0;
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Scores pivots against a fixed cloud of measured points.
#[derive(Debug, Clone)]
pub struct GraspScorer {
    params: GraspParams,
    up: DVec3,
    grid: NeighbourGrid,
    footprint: Footprint,
    /// cos and sin of `params.max_approach_tilt` (per pivot otherwise).
    tilt_limit: (f64, f64),
}

impl GraspScorer {
    /// Indexes `points` (measured surface points, terrain frame) for scoring with `params`.
    ///
    /// # Errors
    /// [`GraspError::Parameter`]/[`GraspError::Geometry`] from [`GraspParams::validate`];
    /// [`GraspError::Points`] for a non-finite or absurdly large point.
    pub fn new(points: &[DVec3], params: GraspParams) -> Result<Self, GraspError> {
        params.validate()?;
        let grid = NeighbourGrid::new(points, params.query_radius())?;
        let up = params.up.normalize();
        let footprint = Footprint::new(&grid, up);
        Ok(Self {
            params,
            up,
            grid,
            footprint,
            tilt_limit: (
                params.max_approach_tilt.cos(),
                params.max_approach_tilt.sin(),
            ),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &GraspParams {
        &self.params
    }

    /// Scores every pivot, in parallel; the result is in pivot order and does not depend on the
    /// number of threads.
    pub fn score_all(&self, pivots: &[DVec3]) -> Vec<GraspScore> {
        pivots
            .par_iter()
            .map_init(Scratch::default, |scratch, p| {
                self.score_with(*p, scratch, true)
            })
            .collect()
    }

    /// As [`GraspScorer::score_all`], but the pivots with `skip[i]` set are not scored and get
    /// [`GraspScore::NONE`] (method `gtd` skips the ground: nothing within a third of the
    /// closing height above the ground can be closed around). `skip` shorter than `pivots`
    /// skips nothing beyond its end.
    pub fn score_all_except(&self, pivots: &[DVec3], skip: &[bool]) -> Vec<GraspScore> {
        pivots
            .par_iter()
            .enumerate()
            .map_init(Scratch::default, |scratch, (i, p)| {
                if skip.get(i).copied().unwrap_or(false) {
                    GraspScore::NONE
                } else {
                    self.score_with(*p, scratch, true)
                }
            })
            .collect()
    }

    /// The map's scores: [`GraspScorer::score_all_except`], then graded across the palm's reach
    /// ([`crate::spread_over_palm`] with the palm radius) — what method `gtd` gives every pivot.
    pub fn score_map(&self, pivots: &[DVec3], skip: &[bool]) -> Vec<GraspScore> {
        let mut scores = self.score_all_except(pivots, skip);
        crate::spread_over_palm(pivots, &mut scores, skip, self.params.palm_radius);
        scores
    }

    /// Scores one pivot (a position on or within a voxel of the measured surface).
    pub fn score(&self, pivot: DVec3) -> GraspScore {
        self.score_with(pivot, &mut Scratch::default(), true)
    }

    /// As [`GraspScorer::score`] without the two exact shortcuts (see [`GraspFit`]): every
    /// figure is computed. The reference the shortcuts are tested against; G_P is the same.
    pub fn score_exhaustive(&self, pivot: DVec3) -> GraspScore {
        self.score_with(pivot, &mut Scratch::default(), false)
    }

    fn score_with(&self, pivot: DVec3, scratch: &mut Scratch, shortcuts: bool) -> GraspScore {
        let p = &self.params;
        let near = &mut scratch.near;
        near.clear();
        if !pivot.is_finite() {
            return GraspScore::NONE;
        }
        // 1. Gripper-scale normal by PCA (coordinates relative to the pivot for precision).
        self.grid.gather_within(pivot, p.normal_radius, near);
        let n_pts = near.len();
        let mut sum = DVec3::ZERO;
        // The upper triangle of Σ d dᵀ (products commute exactly: the matrix is symmetric).
        let (mut xx, mut xy, mut xz, mut yy, mut yz, mut zz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for q in near.iter() {
            let d = *q - pivot;
            sum += d;
            xx += d.x * d.x;
            xy += d.x * d.y;
            xz += d.x * d.z;
            yy += d.y * d.y;
            yz += d.y * d.z;
            zz += d.z * d.z;
        }
        let outer = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]];
        if n_pts < MIN_NORMAL_POINTS {
            return GraspScore::NONE;
        }
        let inv = 1.0 / n_pts as f64;
        let mean = sum * inv;
        let m = mean.to_array();
        let mut cov = [[0.0f64; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] = outer[i][j] * inv - m[i] * m[j];
            }
        }
        let decomposition = gtd_eigen::symmetric_eigen3(cov);
        let (mut normal, eig) = (
            decomposition.vectors[0].normalize_or_zero(),
            decomposition.values,
        );
        if normal == DVec3::ZERO {
            return GraspScore::NONE;
        }
        if normal.dot(self.up) < 0.0 {
            normal = -normal;
        }
        // A leg reaches a face steeper than the largest approach tilt only by sliding along the
        // terrain: such a normal is turned toward the up, in its own vertical plane, to that
        // tilt (continuous in the normal, so G_P stays continuous on a dome's flank).
        let (cos_max, sin_max) = self.tilt_limit;
        let up_part = normal.dot(self.up);
        if up_part < cos_max {
            let across = normal - up_part * self.up;
            normal = match across.try_normalize() {
                Some(across) => cos_max * self.up + sin_max * across,
                None => self.up,
            };
        }
        let centroid = pivot + mean;
        let major = decomposition.vectors[2];
        let plane_rms = eig[0].max(0.0).sqrt();
        let near = std::mem::take(&mut scratch.near);
        // The palm heights of both axes from one pass over the normal's points (the straight
        // approach is scored for most pivots: few reach G_P 0.9 along the normal); the same
        // figures, bit for bit, as one pass per axis.
        let up_differs = normal.dot(self.up) < 1.0 - 1e-12;
        let origin_of = |axis: DVec3| pivot - (pivot - centroid).dot(axis) * axis;
        let (origin_n, origin_u) = (origin_of(normal), origin_of(self.up));
        let [heights_n, heights_u] = if up_differs {
            self.palm_heights(&near, [(origin_n, normal), (origin_u, self.up)])
        } else {
            let [h] = self.palm_heights(&near, [(origin_n, normal)]);
            [h, h]
        };
        // 2. Two approach axes (docs/METHOD.md, "Approach axes"): the gripper-scale surface
        //    normal, and the terrain's up (the wall or floor the feature stands on). The first
        //    follows a feature's own surface; on a small hold seen from one side the visible
        //    face tilts it toward the sensor, and the gripper approaches along the wall's normal
        //    instead. G_P is the better of the two; the straight approach wins only by more than
        //    AXIS_MARGIN, so that near-ties (both often saturate at 1) keep the pose continuous
        //    under rigid motions of the cloud.
        let along_normal = self.score_axis(
            pivot,
            origin_n,
            heights_n,
            normal,
            plane_rms,
            Some(major),
            Closure::AllAround,
            scratch,
            shortcuts,
        );
        // The straight approach can win only by more than AXIS_MARGIN, and no G_P exceeds 1.
        let up_can_win = along_normal.graspability + AXIS_MARGIN < 1.0;
        let best = if up_can_win && up_differs {
            let along_up = self.score_axis(
                pivot,
                origin_u,
                heights_u,
                self.up,
                plane_rms,
                Some(major),
                Closure::OpposingPair,
                scratch,
                shortcuts,
            );
            if along_up.graspability > along_normal.graspability + AXIS_MARGIN {
                along_up
            } else {
                along_normal
            }
        } else {
            along_normal
        };
        scratch.near = near;
        best
    }

    /// The palm heights of each approach axis `(origin, axis)` over the normal's points `near`:
    /// the highest height along the axis within Ø_P/4 of it (the palm's seat) and the highest
    /// within R_os of it and the query radius of the origin (a lower bound of the clearance).
    /// One pass for all axes; `-inf` where no point qualifies.
    fn palm_heights<const N: usize>(
        &self,
        near: &[DVec3],
        axes: [(DVec3, DVec3); N],
    ) -> [PalmHeights; N] {
        let p = &self.params;
        let core_radius = p.palm_radius / 2.0;
        let core2 = core_radius * core_radius;
        let open2 = p.open_radius * p.open_radius;
        let query2 = p.query_radius() * p.query_radius();
        let mut out = [PalmHeights {
            core: f64::NEG_INFINITY,
            rise: f64::NEG_INFINITY,
        }; N];
        for q in near {
            for ((origin, axis), o) in axes.iter().zip(out.iter_mut()) {
                let v = *q - *origin;
                let h = v.dot(*axis);
                let r2 = (v - h * *axis).length_squared();
                if r2 <= core2 {
                    o.core = o.core.max(h);
                }
                if r2 <= open2 && v.length_squared() <= query2 {
                    o.rise = o.rise.max(h);
                }
            }
        }
        out
    }

    /// Scores the pivot with the approach axis `normal` (unit, sky side) through `origin` (the
    /// pivot projected onto the plane of the normal's centroid), given the axis's
    /// [`PalmHeights`]: the height profile, the three terms and the opposing-pair rule.
    #[allow(clippy::too_many_arguments)]
    fn score_axis(
        &self,
        pivot: DVec3,
        origin: DVec3,
        heights: PalmHeights,
        normal: DVec3,
        plane_rms: f64,
        reference: Option<DVec3>,
        closure: Closure,
        scratch: &mut Scratch,
        shortcuts: bool,
    ) -> GraspScore {
        let p = &self.params;
        let Scratch {
            ball,
            top,
            depth,
            sector_fit,
            chosen,
            ..
        } = scratch;
        // The sectors' reference direction: the terrain's x axis projected (the surface-normal
        // approach, as the pose's x axis), or the neighbourhood's major axis for the straight
        // approach, whose opposing pairs must not depend on how the input is turned about its
        // up (a pair is the same for either sign of it).
        let projected = |d: DVec3| (d - d.dot(normal) * normal).length();
        let reference = match reference {
            Some(major) if projected(major) > 0.1 => major,
            _ if projected(DVec3::X) > 0.1 => DVec3::X,
            _ => DVec3::Y,
        };
        let t1 = (reference - reference.dot(normal) * normal).normalize();
        let t2 = normal.cross(t1);
        let pose = GraspPose {
            position: origin,
            approach: normal,
            x_axis: t1,
            y_axis: t2,
        };

        // 2. The palm height h0: the highest of the normal's points within Ø_P/4 of the axis.
        //    The same points bound the clearance from below (those of them that the profile
        //    below gathers too: within R_os of the axis and the query radius of the origin).
        let core_radius = p.palm_radius / 2.0;
        let open2 = p.open_radius * p.open_radius;
        let PalmHeights { core, rise } = heights;
        let h0 = if core.is_finite() { core } else { 0.0 };
        // The grasp a pivot scores is the one seated on it: a pivot more than Ø_P/4 below the
        // palm (on the side wall under a hold's top, which the top's own voxels score) is not
        // where the palm sits. A rule of the method, not a shortcut: both paths apply it.
        let seat_gap = h0 - (pivot - origin).dot(normal);

        // A shortcut's score: G_P 0 exactly, the pose at the palm, the figures it computed.
        let shortcut = |fit: GraspFit| GraspScore {
            graspability: 0.0,
            pose: Some(GraspPose {
                position: origin + h0 * normal,
                ..pose
            }),
            fit,
        };
        let not_free = |rise: f64| {
            shortcut(GraspFit {
                clearance: rise - h0,
                plane_rms,
                ..GraspFit::NONE
            })
        };

        if seat_gap > core_radius {
            return shortcut(GraspFit {
                clearance: (rise - h0).max(0.0),
                plane_rms,
                ..GraspFit::NONE
            });
        }

        // Exact shortcut: surface already 2·D_os above the palm makes the free term 0.
        if shortcuts && rise - h0 >= 2.0 * p.free_tolerance {
            return not_free(rise);
        }

        // Exact shortcut: when no point of the neighbourhood can lie more than L_S/2 below the
        // palm (a bound from the grid cells' boxes), every sector's wrap term is 0, so G_P = 0
        // without the profile (most of a flat floor).
        let lowest = self
            .grid
            .lower_bound_along(origin, p.query_radius(), origin, normal);
        if shortcuts && h0 - lowest <= p.wrap_depth / 2.0 {
            return shortcut(GraspFit {
                min_drop: (h0 - lowest).max(0.0),
                plane_rms,
                ..GraspFit::NONE
            });
        }

        // 3. Sector × ring upper envelope of the height above the local plane.
        let rings = p.rings();
        let sectors = p.sectors;
        top.clear();
        top.resize(sectors * rings, f64::NEG_INFINITY);
        let sector_scale = sectors as f64 / 4.0;
        // Exact shortcut: a point 2·D_os above the palm within R_os makes the free term 0, so
        // the walk stops there (the profile holds maxima only: its order never matters).
        let mut rise = f64::NEG_INFINITY;
        let (ring_width, not_free_rise) = (p.ring_width, 2.0 * p.free_tolerance);
        // Both quotients are finite and non-negative, far below 2³¹: truncating through i32
        // (one instruction; the saturating `as usize` costs a dozen) gives the same index.
        let (last_ring, last_sector) = (rings as i32 - 1, sectors as i32 - 1);
        ball.clear();
        self.grid.gather_within(origin, p.query_radius(), ball);
        let top = top.as_mut_slice();
        let palm2 = p.palm_radius * p.palm_radius;
        let mut palm_top = f64::NEG_INFINITY;
        for q in ball.iter() {
            let v = *q - origin;
            let (h, x, y) = (v.dot(normal), v.dot(t1), v.dot(t2));
            let r2 = x * x + y * y;
            if r2 > open2 {
                continue;
            }
            if shortcuts && h - h0 >= not_free_rise {
                rise = h;
                break;
            }
            if r2 <= palm2 {
                palm_top = palm_top.max(h);
            }
            let r = r2.sqrt();
            let ring = ((r / ring_width) as i32).clamp(0, last_ring) as usize;
            let sector =
                ((diamond_angle(x, y) * sector_scale) as i32).clamp(0, last_sector) as usize;
            if let Some(cell) = top.get_mut(sector * rings + ring) {
                *cell = cell.max(h);
            }
        }
        if rise.is_finite() {
            return not_free(rise);
        }
        let clearance = top
            .iter()
            .filter(|t| t.is_finite())
            .fold(f64::NEG_INFINITY, |a, t| a.max(*t - h0));
        let clearance = if clearance.is_finite() {
            clearance
        } else {
            0.0
        };
        // The palm disc itself tolerates less than the open spines: surface D_os above the palm
        // within its radius (a flank rising under a straight approach) leaves it no seat.
        let palm_rise = if palm_top.is_finite() {
            palm_top - h0
        } else {
            0.0
        };
        let free = (1.0 - smoothstep(p.free_tolerance, 2.0 * p.free_tolerance, clearance))
            * (1.0 - smoothstep(p.free_tolerance / 2.0, p.free_tolerance, palm_rise));

        // 4. Per sector: wrap (drop within R_os) and contact (slope where the spines meet it).
        let first_outer = ((p.palm_radius / p.ring_width).floor() as usize).min(rings - 1);
        let window = ((core_radius / p.ring_width).round() as usize).max(1);
        let mut seen = 0usize;
        depth.clear();
        depth.resize(rings, 0.0);
        sector_fit.clear();
        let q2 = p.query_radius().powi(2);
        for sector in 0..sectors {
            let row = top.get(sector * rings..(sector + 1) * rings).unwrap_or(&[]);
            // Rings beyond the last measured one, when the surface had already dropped by the
            // wrap depth there, are below the neighbourhood (a steep flank leaving the query
            // ball), not unseen: they count as measured, at least as deep as the ball's edge.
            let last = row.iter().rposition(|t| t.is_finite());
            // Only a flank that reaches within L_S of the query ball's bottom can have left it;
            // a surface ending far above it (the floor in a small hold's shadow) is unseen.
            let fell_away = last.filter(|&j| {
                let r = (j as f64 + 1.0) * p.ring_width;
                let bottom = -(q2 - r * r).max(0.0).sqrt();
                j >= first_outer
                    && row
                        .get(j)
                        .is_some_and(|t| h0 - t >= p.wrap_depth && t - bottom <= p.wrap_depth)
            });
            let measured = row
                .iter()
                .skip(first_outer)
                .filter(|t| t.is_finite())
                .count()
                + fell_away.map_or(0, |j| rings - 1 - j);
            if 2 * measured < rings - first_outer {
                // Unseen (occluded or beyond the data): neutral in its pair, counted below.
                sector_fit.push(None);
                continue;
            }
            seen += 1;
            fill_profile(row, h0, depth);
            if let Some(j) = fell_away {
                let last_depth = depth.get(j).copied().unwrap_or(0.0);
                for (k, slot) in depth.iter_mut().enumerate().skip(j + 1) {
                    let r = (k as f64 + 0.5) * p.ring_width;
                    *slot = last_depth.max(h0 + (q2 - r * r).max(0.0).sqrt());
                }
            }
            // The drop counts where the surface stays below across a ring on either side (a
            // band of three rings, at least 1.5 point spacings): a gap in the upper surface of a
            // thick, noisy scan (points of its lower layer showing through) is no drop.
            let drop = (first_outer..rings)
                .filter_map(|j| {
                    let band = row.get(j.saturating_sub(1)..=(j + 1).min(rings - 1))?;
                    let high = band.iter().fold(f64::NEG_INFINITY, |a, t| a.max(*t));
                    row.get(j)
                        .is_some_and(|t| t.is_finite())
                        .then_some(h0 - high)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            let wrap = smoothstep(p.wrap_depth / 2.0, p.wrap_depth, drop);
            // The spines meet measured surface: a contact inside a wide gap of the profile (the
            // shadow behind a hold seen from one side, bridged by interpolation) is none.
            let measured_near = |j: usize| {
                let lo = j.saturating_sub(window);
                row.get(lo..=(j + window).min(rings - 1))
                    .is_some_and(|near| near.iter().any(|t| t.is_finite()))
            };
            let (contact, slope, contact_depth) = match contact_ring(p, depth) {
                Some(j) if fell_away.is_some_and(|f| j > f) || measured_near(j) => {
                    let alpha = contact_slope(depth, j, window, p.ring_width);
                    (
                        smoothstep(
                            p.min_contact_slope - p.contact_slope_ramp,
                            p.min_contact_slope + p.contact_slope_ramp,
                            alpha,
                        ),
                        alpha.to_degrees(),
                        depth.get(j).copied(),
                    )
                }
                _ => (0.0, 0.0, None),
            };
            sector_fit.push(Some(SectorFit {
                wrap,
                contact,
                drop,
                slope,
                contact_depth,
            }));
        }
        // 5. Closure (docs/METHOD.md, "Closure"). All around: every seen sector must hold (an
        //    approach along the local surface normal, which can sit anywhere on a feature).
        //    Opposing pair: spines hold where they engage the surface from two opposite sides;
        //    the best pair of opposite sectors decides, an unseen side is neutral and a pair with
        //    neither side seen is no candidate (the straight approach along the terrain's up).
        chosen.clear();
        let mut worst = match closure {
            Closure::AllAround => {
                chosen.extend(sector_fit.iter().flatten().copied());
                chosen.iter().fold(1.0f64, |a, s| a.min(s.wrap * s.contact))
            }
            Closure::OpposingPair => {
                let mut best: Option<(f64, usize, usize)> = None;
                for k in 0..sectors {
                    let opposite = (k + sectors / 2) % sectors;
                    if opposite < k {
                        continue;
                    }
                    let sides = [k, opposite].map(|i| sector_fit.get(i).copied().flatten());
                    if sides.iter().all(Option::is_none) {
                        continue;
                    }
                    let value = sides
                        .iter()
                        .flatten()
                        .fold(1.0f64, |a, s| a.min(s.wrap * s.contact));
                    // An unseen side is neutral only as a shadow, with the cloud continuing
                    // beyond it; where the data ends (the scan's border) there is no side to
                    // hold. Checked last: only for a pair that would become the best.
                    if best.is_some_and(|(v, _, _)| value <= v) {
                        continue;
                    }
                    let unseen_side = if sides[0].is_none() { k } else { opposite };
                    if sides.iter().any(Option::is_none)
                        && !self.data_beyond(origin, t1, t2, unseen_side, sectors)
                    {
                        continue;
                    }
                    best = Some((value, k, opposite));
                }
                match best {
                    Some((value, k, opposite)) => {
                        let mut sides = [k, opposite].map(|i| sector_fit.get(i).copied().flatten());
                        if k == opposite {
                            sides[1] = None;
                        }
                        chosen.extend(sides.into_iter().flatten());
                        value
                    }
                    None => 0.0,
                }
            }
        };
        let fold = |f: fn(&SectorFit) -> f64| chosen.iter().map(f).fold(f64::INFINITY, f64::min);
        let (mut wrap_min, mut contact_min) =
            (fold(|s| s.wrap).min(1.0), fold(|s| s.contact).min(1.0));
        let (drop_min, slope_min) = (fold(|s| s.drop), fold(|s| s.slope));
        let (depth_sum, depth_n) = chosen
            .iter()
            .filter_map(|s| s.contact_depth)
            .fold((0.0, 0usize), |(sum, n), d| (sum + d, n + 1));
        if seen < p.min_seen_sectors || chosen.is_empty() {
            worst = 0.0;
            wrap_min = wrap_min.min(0.0);
            contact_min = contact_min.min(0.0);
        }
        // 6. Graded graspability (SPEC "Two methods" 9): off the feature's centre the approach
        //    tilts from the terrain's up (along the surface normal) and the surface rises under
        //    the palm (either axis); τ grows linearly with both, so G_P falls gradually with the
        //    gripper's off-centre distance, down to where a term above ends the grasp.
        let tilt = normal.dot(self.up).clamp(-1.0, 1.0).acos() / p.max_approach_tilt;
        let seat = palm_rise / (p.free_tolerance / 2.0);
        let off_centre = tilt.max(seat).clamp(0.0, 1.0);
        let centring = 1.0 - CENTRING_DEPTH * off_centre;
        let graspability = (free * worst * centring).clamp(0.0, 1.0);
        GraspScore {
            graspability,
            pose: Some(GraspPose {
                position: origin + h0 * normal,
                ..pose
            }),
            fit: GraspFit {
                free,
                wrap: wrap_min,
                contact: contact_min,
                clearance,
                min_drop: if drop_min.is_finite() { drop_min } else { 0.0 },
                min_contact_slope_deg: if slope_min.is_finite() {
                    slope_min
                } else {
                    0.0
                },
                mean_contact_depth: if depth_n > 0 {
                    depth_sum / depth_n as f64
                } else {
                    0.0
                },
                sectors_seen: seen,
                neighbours: ball.len(),
                plane_rms,
            },
        }
    }

    /// Whether the cloud has points beyond sector `sector` of the frame (`t1`, `t2`) at
    /// `origin`: on the sector's centre line, 1.5–4 open radii from the axis (a shadow behind
    /// a hold ends there; the scan's border does not).
    fn data_beyond(
        &self,
        origin: DVec3,
        t1: DVec3,
        t2: DVec3,
        sector: usize,
        sectors: usize,
    ) -> bool {
        let (x, y) = diamond_direction((sector as f64 + 0.5) * 4.0 / sectors as f64);
        let Some(direction) = (x * t1 + y * t2).try_normalize() else {
            return false;
        };
        let r = self.params.open_radius;
        BEYOND_STEPS
            .iter()
            .any(|s| self.footprint.covers(origin + s * r * direction))
    }
}

/// Distances (in open radii) at which [`GraspScorer::data_beyond`] looks for the cloud.
const BEYOND_STEPS: [f64; 6] = [1.5, 2.0, 2.5, 3.0, 3.5, 4.0];

/// The direction (x, y) on the unit L1 circle at diamond angle `d` in [0, 4): the inverse of
/// [`diamond_angle`].
fn diamond_direction(d: f64) -> (f64, f64) {
    let quadrant = d.floor().clamp(0.0, 3.0);
    let f = d - quadrant;
    match quadrant as u8 {
        0 => (1.0 - f, f),
        1 => (-f, 1.0 - f),
        2 => (f - 1.0, -f),
        _ => (f, f - 1.0),
    }
}

/// The palm heights of one approach axis ([`GraspScorer::palm_heights`]).
#[derive(Debug, Clone, Copy)]
struct PalmHeights {
    /// Highest height along the axis within Ø_P/4 of it.
    core: f64,
    /// Highest height within R_os of the axis and the query radius of the origin.
    rise: f64,
}

/// How the sectors' terms combine into G_P (docs/METHOD.md, "Closure").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Closure {
    /// Every seen sector must hold: the approach along the local surface normal.
    AllAround,
    /// The best pair of opposite sectors must hold: the straight approach along the terrain's
    /// up (a pinch across a bar, a hold seen from one side).
    OpposingPair,
}

/// One sector's terms and figures.
#[derive(Debug, Clone, Copy)]
struct SectorFit {
    wrap: f64,
    contact: f64,
    drop: f64,
    slope: f64,
    contact_depth: Option<f64>,
}

/// Per-thread buffers reused across pivots (the result never depends on their history).
#[derive(Debug, Default)]
struct Scratch {
    /// The points within the normal radius of the pivot.
    near: Vec<DVec3>,
    /// Per sector: its fit, `None` where the sector is unseen.
    sector_fit: Vec<Option<SectorFit>>,
    /// The seen sectors the closure rule judged by.
    chosen: Vec<SectorFit>,
    /// The points within the query radius of the axis origin.
    ball: Vec<DVec3>,
    top: Vec<f64>,
    depth: Vec<f64>,
}

/// A monotone stand-in for the polar angle, in [0, 4): the "diamond angle" (position along the
/// unit L1 circle), much cheaper than `atan2`. Equal steps of it are sectors of 26.6° … 36.9°
/// for 12 sectors (exactly 90° quadrants for 4).
fn diamond_angle(x: f64, y: f64) -> f64 {
    let s = x.abs() + y.abs();
    if s == 0.0 {
        return 0.0;
    }
    if y >= 0.0 {
        if x >= 0.0 {
            y / s
        } else {
            1.0 - x / s
        }
    } else if x < 0.0 {
        2.0 - y / s
    } else {
        3.0 + x / s
    }
}

/// Depth below the palm per ring (positive = below), from a sector's upper envelope `row`
/// (−∞ = no point): empty rings are interpolated linearly between their measured neighbours;
/// rings before the first measured one are at the palm (0), rings after the last keep its depth.
fn fill_profile(row: &[f64], h0: f64, depth: &mut [f64]) {
    let mut last: Option<(usize, f64)> = None;
    for (j, slot) in depth.iter_mut().enumerate() {
        *slot = f64::NAN;
        if let Some(t) = row.get(j).filter(|t| t.is_finite()) {
            *slot = h0 - t;
        }
    }
    let n = depth.len();
    let mut j = 0;
    while j < n {
        if depth.get(j).is_some_and(|d| d.is_finite()) {
            last = depth.get(j).map(|d| (j, *d));
            j += 1;
            continue;
        }
        // A gap from j to the next measured ring (exclusive).
        let next = (j..n).find(|&k| depth.get(k).is_some_and(|d| d.is_finite()));
        let end = next.unwrap_or(n);
        for k in j..end {
            let value = match (last, next.and_then(|e| depth.get(e).map(|d| (e, *d)))) {
                (Some((a, da)), Some((b, db))) => da + (db - da) * (k - a) as f64 / (b - a) as f64,
                (Some((_, da)), None) => da,
                (None, _) => 0.0,
            };
            if let Some(slot) = depth.get_mut(k) {
                *slot = value;
            }
        }
        j = end;
    }
}

/// Slope angle (radians, positive = the surface falls away outwards) of the depth profile at
/// ring `j`: the least-squares line through the rings `j − window ..= j + window` (clamped to
/// the profile), so that noise and a second, misregistered layer do not decide it.
fn contact_slope(depth: &[f64], j: usize, window: usize, ring_width: f64) -> f64 {
    let lo = j.saturating_sub(window);
    let hi = (j + window).min(depth.len().saturating_sub(1));
    let n = (hi + 1).saturating_sub(lo) as f64;
    if n < 2.0 {
        return 0.0;
    }
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for (k, d) in depth.iter().enumerate().take(hi + 1).skip(lo) {
        let x = k as f64 * ring_width;
        sx += x;
        sy += d;
        sxx += x * x;
        sxy += x * d;
    }
    let denominator = n * sxx - sx * sx;
    if denominator <= 0.0 {
        return 0.0;
    }
    ((n * sxy - sx * sy) / denominator).atan()
}

/// The outermost ring (from R_os inwards to R_B) where the surface is at or above the closing
/// spine path: the first contact of the closing spines. `None`: they close without contact.
fn contact_ring(p: &GraspParams, depth: &[f64]) -> Option<usize> {
    (0..depth.len()).rev().find(|&j| {
        let r = (j as f64 + 0.5) * p.ring_width;
        r >= p.closed_radius && depth.get(j).is_some_and(|d| *d <= p.path_depth(r))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_is_monotone_and_clamped() {
        assert_eq!(smoothstep(1.0, 2.0, 0.0), 0.0);
        assert_eq!(smoothstep(1.0, 2.0, 3.0), 1.0);
        assert_eq!(smoothstep(1.0, 2.0, 1.5), 0.5);
        assert_eq!(smoothstep(1.0, 2.0, f64::NAN), 0.0);
    }

    #[test]
    fn diamond_angle_is_monotone_around_the_circle() {
        let mut last = -1.0;
        for k in 0..3600 {
            let a = k as f64 / 3600.0 * std::f64::consts::TAU;
            let d = diamond_angle(a.cos(), a.sin());
            assert!((0.0..4.0).contains(&d) && d > last, "{k}: {d} after {last}");
            last = d;
        }
    }

    #[test]
    fn diamond_direction_inverts_diamond_angle() {
        for i in 0..400 {
            let d = i as f64 / 100.0;
            let (x, y) = diamond_direction(d);
            assert!((diamond_angle(x, y) - d).abs() < 1e-12, "{d}");
        }
    }

    #[test]
    fn contact_slope_fits_a_line() {
        let depth: Vec<f64> = (0..20).map(|k| 0.5 * k as f64 * 0.01).collect();
        let alpha = contact_slope(&depth, 10, 3, 0.01);
        assert!((alpha - 0.5f64.atan()).abs() < 1e-12);
        assert_eq!(contact_slope(&depth[..1], 0, 3, 0.01), 0.0);
    }

    #[test]
    fn profile_fill_interpolates_gaps() {
        let ninf = f64::NEG_INFINITY;
        let row = [ninf, -1.0, ninf, -3.0, ninf];
        let mut depth = [0.0; 5];
        fill_profile(&row, 0.0, &mut depth);
        assert_eq!(depth, [0.0, 1.0, 2.0, 3.0, 3.0]);
    }

    #[test]
    fn too_few_points_give_no_pose() {
        let params = GraspParams::from_gripper(&gtd_mask::GripperParams::scar_e(), 0.0).unwrap();
        let scorer = GraspScorer::new(&[DVec3::ZERO, DVec3::X], params).unwrap();
        let s = scorer.score(DVec3::ZERO);
        assert_eq!(s.graspability, 0.0);
        assert!(s.pose.is_none());
        assert!(scorer.score(DVec3::NAN).pose.is_none());
    }
}
