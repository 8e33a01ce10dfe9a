//! Stage 9: combined criterion (graspable ∧ near a convex peak) and Euclidean target clusters.

use glam::DVec3;
use kiddo::SquaredEuclidean;
use rayon::prelude::*;

use crate::grid::Grid;
use crate::{build_tree, validate_points, ConvexError, PointCurvature};

/// Positions of the points classified as convex peaks, in input order.
///
/// `points` and `curvature` are the input and output of [`crate::compute_curvature`]; extra
/// entries of the longer slice are ignored.
///
/// # Example
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::{compute_curvature, peak_positions, CurvatureParams};
///
/// let points: Vec<DVec3> = (0..100)
///     .map(|i| DVec3::new((i % 10) as f64 * 0.01, (i / 10) as f64 * 0.01, 0.0))
///     .collect();
/// let curvature = compute_curvature(&points, &CurvatureParams::default())?;
/// assert!(peak_positions(&points, &curvature).is_empty()); // a plane has no peaks
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
pub fn peak_positions(points: &[DVec3], curvature: &[PointCurvature]) -> Vec<DVec3> {
    points
        .iter()
        .zip(curvature)
        .filter(|(_, c)| c.is_peak())
        .map(|(&p, _)| p)
        .collect()
}

/// Indices of the combined points (docs/METHOD.md stage 9, thesis Sec. 3.2.6.2, Listing 3.3): pivots with
/// G_P ≥ `threshold`, not flagged as ground, and within `distance` (Euclidean, inclusive, terrain
/// frame) of at least one convex peak. Ascending index order.
///
/// Listing 3.3 also pushes the matching peaks into its output; here only pivots are returned,
/// since the targets are built from voxels with a graspability score.
///
/// # Errors
/// [`ConvexError::LengthMismatch`] if `graspability` or `ground` differ in length from `pivots`;
/// [`ConvexError::InvalidParameter`] for a non-finite `threshold` or a negative / non-finite
/// `distance`; [`ConvexError::NonFinite`] / [`ConvexError::CoordinateOutOfRange`] for bad
/// positions or scores.
///
/// # Example
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::combined_points;
///
/// let pivots = [DVec3::ZERO, DVec3::new(0.01, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0)];
/// let graspability = [0.9, 0.5, 0.95];
/// let ground = [false, false, false];
/// let peaks = [DVec3::new(0.0, 0.01, 0.0)];
/// // Pivot 1 is not graspable enough, pivot 2 is too far from the peak.
/// assert_eq!(combined_points(&pivots, &graspability, &ground, &peaks, 0.8, 0.015)?, vec![0]);
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
pub fn combined_points(
    pivots: &[DVec3],
    graspability: &[f64],
    ground: &[bool],
    peaks: &[DVec3],
    threshold: f64,
    distance: f64,
) -> Result<Vec<usize>, ConvexError> {
    check_length("graspability", pivots.len(), graspability.len())?;
    check_length("ground", pivots.len(), ground.len())?;
    if !threshold.is_finite() {
        return Err(ConvexError::InvalidParameter {
            name: "threshold",
            reason: format!("must be finite, got {threshold}"),
        });
    }
    check_distance("distance", distance)?;
    validate_points("pivots", pivots)?;
    validate_points("peaks", peaks)?;
    validate_scores("graspability", graspability)?;
    if peaks.is_empty() {
        return Ok(Vec::new());
    }
    let tree = build_tree("peaks", peaks)?;
    let distance_squared = distance * distance;
    Ok(pivots
        .par_iter()
        .zip(graspability.par_iter().zip(ground.par_iter()))
        .enumerate()
        .filter(|&(_, (pivot, (&score, &is_ground)))| {
            score >= threshold
                && !is_ground
                && tree
                    .query(&pivot.to_array())
                    .nearest_one::<SquaredEuclidean<f64>>()
                    .execute()
                    .distance
                    <= distance_squared
        })
        .map(|(index, _)| index)
        .collect())
}

/// Smallest radius the neighbour grid of [`points_near`] is built for. The grid needs a positive
/// radius, and the squared-distance test can accept (by underflow to 0) points up to ~1e-162
/// apart, so `distance = 0` still finds every point the test accepts.
const MIN_SEARCH_RADIUS: f64 = 1e-150;

/// Ascending indices of the `points` within `distance` (Euclidean, inclusive: squared distance
/// ≤ `distance²`) of at least one of the `centres`.
///
/// The pipeline uses it to find the points near graspable voxels, and then evaluates curvature
/// only there with [`crate::compute_curvature_at`]. A uniform grid over the centres (the one of
/// the curvature stage) answers each point; the result is a set, so it does not depend on the
/// rayon thread count.
///
/// # Errors
/// [`ConvexError::InvalidParameter`] for a negative / non-finite `distance`;
/// [`ConvexError::NonFinite`] / [`ConvexError::CoordinateOutOfRange`] for a bad position;
/// [`ConvexError::TooManyPoints`] beyond `u32::MAX` centres.
///
/// # Example
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::points_near;
///
/// let points = [DVec3::ZERO, DVec3::new(0.1, 0.0, 0.0), DVec3::new(0.03, 0.04, 0.0)];
/// let centres = [DVec3::ZERO];
/// assert_eq!(points_near(&points, &centres, 0.05)?, vec![0, 2]); // |p2| = 0.05 exactly
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
pub fn points_near(
    points: &[DVec3],
    centres: &[DVec3],
    distance: f64,
) -> Result<Vec<usize>, ConvexError> {
    check_distance("distance", distance)?;
    validate_points("points", points)?;
    validate_points("centres", centres)?;
    if u32::try_from(centres.len()).is_err() {
        return Err(ConvexError::TooManyPoints {
            field: "centres",
            len: centres.len(),
            max: u32::MAX as usize,
        });
    }
    if centres.is_empty() {
        return Ok(Vec::new());
    }
    let grid = Grid::new(centres, distance.max(MIN_SEARCH_RADIUS));
    let distance_squared = distance * distance;
    // Cheap reject of points far from every centre: outside the centres' bounding box grown by
    // twice the distance (generous, so that the rounding of the exact test below decides every
    // point near the limit). It also keeps each grid query within a distance of the box, where
    // the grid's clamped cell lookup is exact.
    let (low, high) = centres
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &c| {
            (lo.min(c), hi.max(c))
        });
    let reach = DVec3::splat(2.0 * distance.max(MIN_SEARCH_RADIUS));
    let (low, high) = (low - reach, high + reach);
    let sorted = grid.sorted();
    Ok(points
        .par_iter()
        .enumerate()
        .filter(|&(_, &point)| {
            if point.cmplt(low).any() || point.cmpgt(high).any() {
                return false;
            }
            // Stop at the first centre within the distance; the remaining runs are skipped.
            let mut near = false;
            grid.for_each_candidate_run(point, |slots| {
                if !near {
                    near = sorted
                        .get(slots)
                        .unwrap_or_default()
                        .iter()
                        .any(|&centre| (centre - point).length_squared() <= distance_squared);
                }
            });
            near
        })
        .map(|(index, _)| index)
        .collect())
}

/// A graspable target: one Euclidean cluster of combined points.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Mean position of the members.
    pub centroid: DVec3,
    /// Index (into the positions/scores of [`cluster_targets`]) of the member with the highest
    /// score; ties go to the lowest index.
    pub best_index: usize,
    /// Position of the best member.
    pub best: DVec3,
    /// Score (G_P) of the best member.
    pub score: f64,
    /// Number of members.
    pub members: usize,
    /// Indices of the members, ascending.
    pub member_indices: Vec<usize>,
}

/// Groups the candidate points into targets (docs/METHOD.md stage 9): connected components of the graph
/// linking candidates at distance ≤ `tolerance` (single-linkage Euclidean clustering, as PCL's
/// `EuclideanClusterExtraction`; default tolerance in the pipeline = palm diameter).
///
/// `positions` and `scores` are indexed by the original pivot indices; `candidates` selects the
/// points to cluster (e.g. the output of [`combined_points`]); duplicates are ignored. Targets are
/// sorted best first: score descending, then member count descending, then best index ascending.
/// The result does not depend on the order of `candidates` or the rayon thread count.
///
/// # Errors
/// [`ConvexError::LengthMismatch`] if `scores` and `positions` differ in length;
/// [`ConvexError::IndexOutOfRange`] for a candidate beyond them; [`ConvexError::InvalidParameter`]
/// for a negative / non-finite `tolerance`; [`ConvexError::NonFinite`] /
/// [`ConvexError::CoordinateOutOfRange`] for a bad candidate position or score.
///
/// # Example
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::cluster_targets;
///
/// let positions = [
///     DVec3::new(0.0, 0.0, 0.0),
///     DVec3::new(0.02, 0.0, 0.0),
///     DVec3::new(1.0, 0.0, 0.0),
/// ];
/// let scores = [0.85, 0.95, 0.9];
/// let targets = cluster_targets(&positions, &scores, &[0, 1, 2], 0.071)?;
/// assert_eq!(targets.len(), 2);
/// assert_eq!((targets[0].best_index, targets[0].members), (1, 2));
/// assert!((targets[0].centroid.x - 0.01).abs() < 1e-12);
/// assert_eq!(targets[1].member_indices, vec![2]);
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
pub fn cluster_targets(
    positions: &[DVec3],
    scores: &[f64],
    candidates: &[usize],
    tolerance: f64,
) -> Result<Vec<Target>, ConvexError> {
    check_length("scores", positions.len(), scores.len())?;
    check_distance("tolerance", tolerance)?;
    let mut members: Vec<usize> = candidates.to_vec();
    members.sort_unstable();
    members.dedup();
    let mut member_positions = Vec::with_capacity(members.len());
    for &index in &members {
        let (Some(&position), Some(&score)) = (positions.get(index), scores.get(index)) else {
            return Err(ConvexError::IndexOutOfRange {
                field: "candidates",
                index,
                len: positions.len(),
            });
        };
        crate::validate_point("positions", index, position)?;
        if !score.is_finite() {
            return Err(ConvexError::NonFinite {
                field: "scores",
                index,
            });
        }
        member_positions.push(position);
    }
    if members.is_empty() {
        return Ok(Vec::new());
    }

    let mut forest = match grid_components(&member_positions, tolerance) {
        Some(forest) => forest,
        None => tree_components(&member_positions, tolerance)?,
    };

    // Components in order of their lowest member: deterministic labels without hashing.
    let mut label_of_root = vec![usize::MAX; members.len()];
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for local in 0..members.len() {
        let root = forest.find(local);
        let Some(label) = label_of_root.get_mut(root) else {
            continue;
        };
        if *label == usize::MAX {
            *label = clusters.len();
            clusters.push(Vec::new());
        }
        if let Some(cluster) = clusters.get_mut(*label) {
            cluster.push(local);
        }
    }

    let mut targets: Vec<Target> = clusters
        .into_iter()
        .filter_map(|locals| make_target(&locals, &members, &member_positions, scores))
        .collect();
    sort_best_first(&mut targets);
    Ok(targets)
}

/// Splits targets that hold several separate peaks (method `gtd`, docs/METHOD.md "Targets"):
/// each target is re-clustered at `sub_tolerance`; a part is a *peak* when no member of the
/// target outside it lies within `peak_radius` (horizontally, in x-y) of its highest member and
/// higher (z) — the top of its own hold, not a rim or flank below the same hold's top. Every
/// other part joins the peak whose highest member is nearest its own. One peak (the usual case,
/// and always the target's highest part is one) keeps the target as it was. Heights are z of
/// `positions` (the terrain frame's up). The result is sorted as [`cluster_targets`] sorts.
///
/// Two holds a few centimetres apart whose graspable flanks touch (HubRobo's bouldering holds,
/// 6–8 cm apart, palm 32 mm) become two targets; a rock with a graspable foot stays one.
///
/// ```rust
/// use glam::DVec3;
/// use gtd_convex::{cluster_targets, split_at_peaks};
/// // Two bumps 6 cm apart whose candidates come within 2.4 cm of each other.
/// let mut positions = Vec::new();
/// for centre in [0.0, 0.06] {
///     for i in -18..=18 {
///         let x = centre + i as f64 * 0.001;
///         positions.push(DVec3::new(x, 0.0, 0.02 - (x - centre).abs()));
///     }
/// }
/// let scores = vec![1.0; positions.len()];
/// let all: Vec<usize> = (0..positions.len()).collect();
/// let one = cluster_targets(&positions, &scores, &all, 0.032)?;
/// assert_eq!(one.len(), 1);
/// let two = split_at_peaks(one, &positions, &scores, 0.016, 0.032)?;
/// assert_eq!(two.len(), 2);
/// # Ok::<(), gtd_convex::ConvexError>(())
/// ```
///
/// # Errors
/// As [`cluster_targets`] (a member index out of range, a non-finite position or score, an
/// invalid tolerance); `peak_radius` must be finite and ≥ 0.
pub fn split_at_peaks(
    targets: Vec<Target>,
    positions: &[DVec3],
    scores: &[f64],
    sub_tolerance: f64,
    peak_radius: f64,
) -> Result<Vec<Target>, ConvexError> {
    check_distance("peak_radius", peak_radius)?;
    let mut out = Vec::with_capacity(targets.len());
    for target in targets {
        let parts = cluster_targets(positions, scores, &target.member_indices, sub_tolerance)?;
        if parts.len() <= 1 {
            out.push(target);
            continue;
        }
        // cluster_targets checked every index: `at` cannot fail below.
        let at = |i: usize| positions.get(i).copied().unwrap_or(DVec3::ZERO);
        // Highest member of each part (ties: the lowest index).
        let tops: Vec<usize> = parts
            .iter()
            .map(|part| {
                part.member_indices
                    .iter()
                    .copied()
                    .fold(None, |best: Option<usize>, i| match best {
                        Some(b) if at(b).z >= at(i).z => Some(b),
                        _ => Some(i),
                    })
                    .unwrap_or(part.best_index)
            })
            .collect();
        let r2 = peak_radius * peak_radius;
        let is_peak: Vec<bool> = parts
            .iter()
            .zip(&tops)
            .map(|(part, &top)| {
                let t = at(top);
                !target.member_indices.iter().any(|&i| {
                    let q = at(i);
                    q.z > t.z
                        && (q - t).truncate().length_squared() <= r2
                        && part.member_indices.binary_search(&i).is_err()
                })
            })
            .collect();
        let peaks: Vec<usize> = (0..parts.len()).filter(|&k| is_peak[k]).collect();
        if peaks.len() <= 1 {
            out.push(target);
            continue;
        }
        let mut groups: Vec<Vec<usize>> = vec![Vec::new(); parts.len()];
        for (k, part) in parts.iter().enumerate() {
            let home = if is_peak[k] {
                k
            } else {
                let t = at(tops[k]);
                peaks
                    .iter()
                    .copied()
                    .min_by(|&a, &b| {
                        (at(tops[a]) - t)
                            .length_squared()
                            .total_cmp(&(at(tops[b]) - t).length_squared())
                            .then(a.cmp(&b))
                    })
                    .unwrap_or(k)
            };
            if let Some(group) = groups.get_mut(home) {
                group.extend_from_slice(&part.member_indices);
            }
        }
        for mut group in groups.into_iter().filter(|g| !g.is_empty()) {
            group.sort_unstable();
            let local: Vec<usize> = (0..group.len()).collect();
            let group_positions: Vec<DVec3> = group.iter().map(|&i| at(i)).collect();
            if let Some(t) = make_target(&local, &group, &group_positions, scores) {
                out.push(t);
            }
        }
    }
    sort_best_first(&mut out);
    Ok(out)
}

/// Best first: score descending, then member count descending, then best index ascending.
fn sort_best_first(targets: &mut [Target]) {
    targets.sort_by(|a, b| {
        b.score
            .total_cmp(&a.score)
            .then(b.members.cmp(&a.members))
            .then(a.best_index.cmp(&b.best_index))
    });
}

/// Cells per axis beyond which the grid keys could lose integer exactness (or the tolerance is
/// negligible against the extent): the k-d tree path is used instead.
const MAX_GRID_SPAN: f64 = 1e12;

/// Connected components by a sparse uniform grid of cell size ≈ tolerance/2.
///
/// Any two points of one cell are closer than the tolerance (cell diagonal ≈ 0.87·tolerance), so
/// a cell is one component at once; only pairs of cells at most two cells apart can link, and a
/// pair already in one component is skipped without looking at its points. On dense candidate
/// sets (thousands of voxels per target) this is far cheaper than one radius query per point.
/// `None` when the tolerance is zero or too small for integer cell keys.
fn grid_components(positions: &[DVec3], tolerance: f64) -> Option<DisjointSets> {
    if tolerance <= 0.0 || positions.is_empty() {
        return None;
    }
    // The 1e-9 margin keeps points three cells apart strictly beyond the tolerance even after
    // rounding of the cell coordinates.
    let cell = 0.5 * tolerance * (1.0 + 1e-9);
    let (min, max) = positions
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    // Inputs are validated finite, so the span is never NaN.
    if ((max - min) / cell).max_element() >= MAX_GRID_SPAN {
        return None;
    }
    let key = |p: DVec3| {
        let k = ((p - min) / cell).floor();
        [k.x as i64, k.y as i64, k.z as i64]
    };
    let mut sorted: Vec<([i64; 3], usize)> = positions
        .iter()
        .enumerate()
        .map(|(i, &p)| (key(p), i))
        .collect();
    sorted.sort_unstable();
    // Runs of equal keys: (key, start, end) into `sorted`.
    let mut cells: Vec<([i64; 3], usize, usize)> = Vec::new();
    for (at, &(k, _)) in sorted.iter().enumerate() {
        match cells.last_mut() {
            Some(last) if last.0 == k => last.2 = at + 1,
            _ => cells.push((k, at, at + 1)),
        }
    }
    let members_of = |start: usize, end: usize| sorted.get(start..end).unwrap_or(&[]);
    let mut forest = DisjointSets::new(positions.len());
    for &(_, start, end) in &cells {
        let mut members = members_of(start, end).iter();
        if let Some(&(_, first)) = members.next() {
            for &(_, other) in members {
                forest.union(first, other);
            }
        }
    }
    let tolerance_squared = tolerance * tolerance;
    for &(k, start, end) in &cells {
        let here = members_of(start, end);
        let Some(&(_, anchor)) = here.first() else {
            continue;
        };
        for dx in -2i64..=2 {
            for dy in -2i64..=2 {
                for dz in -2i64..=2 {
                    // Forward half of the neighbourhood: each unordered cell pair once.
                    if (dx, dy, dz) <= (0, 0, 0) {
                        continue;
                    }
                    let wanted = [k[0] + dx, k[1] + dy, k[2] + dz];
                    let Ok(found) = cells.binary_search_by(|c| c.0.cmp(&wanted)) else {
                        continue;
                    };
                    let Some(&(_, other_start, other_end)) = cells.get(found) else {
                        continue;
                    };
                    let there = members_of(other_start, other_end);
                    let Some(&(_, other_anchor)) = there.first() else {
                        continue;
                    };
                    if forest.find(anchor) == forest.find(other_anchor) {
                        continue;
                    }
                    let linked = here.iter().any(|&(_, i)| {
                        let p = positions.get(i).copied().unwrap_or(DVec3::NAN);
                        there.iter().any(|&(_, j)| {
                            positions
                                .get(j)
                                .is_some_and(|&q| p.distance_squared(q) <= tolerance_squared)
                        })
                    });
                    if linked {
                        forest.union(anchor, other_anchor);
                    }
                }
            }
        }
    }
    Some(forest)
}

/// Connected components by one k-d tree radius query per point (any tolerance, including 0).
fn tree_components(positions: &[DVec3], tolerance: f64) -> Result<DisjointSets, ConvexError> {
    let mut forest = DisjointSets::new(positions.len());
    if positions.is_empty() {
        return Ok(forest);
    }
    let tree = build_tree("positions", positions)?;
    let tolerance_squared = tolerance * tolerance;
    // Neighbour lists in parallel (ordered collect), unions in a fixed sequential order.
    let links: Vec<Vec<u32>> = positions
        .par_iter()
        .enumerate()
        .map(|(local, position)| {
            let mut found = Vec::new();
            tree.query(&position.to_array())
                .within::<SquaredEuclidean<f64>>(tolerance_squared)
                .unsorted()
                .visit(|hit| {
                    // Each undirected edge once.
                    if (hit.item as usize) > local {
                        found.push(hit.item);
                    }
                });
            found
        })
        .collect();
    for (local, neighbours) in links.iter().enumerate() {
        for &other in neighbours {
            forest.union(local, other as usize);
        }
    }
    Ok(forest)
}

/// Builds one target from the local (dense) indices of its members, ascending.
fn make_target(
    locals: &[usize],
    members: &[usize],
    member_positions: &[DVec3],
    scores: &[f64],
) -> Option<Target> {
    let mut sum = DVec3::ZERO;
    let mut best: Option<(usize, DVec3, f64)> = None;
    let mut member_indices = Vec::with_capacity(locals.len());
    for &local in locals {
        let index = *members.get(local)?;
        let position = *member_positions.get(local)?;
        let score = *scores.get(index)?;
        sum += position;
        member_indices.push(index);
        // Ascending index order: strictly greater keeps the lowest index on ties.
        if best.map_or(true, |(_, _, best_score)| score > best_score) {
            best = Some((index, position, score));
        }
    }
    let (best_index, best_position, score) = best?;
    Some(Target {
        centroid: sum / member_indices.len() as f64,
        best_index,
        best: best_position,
        score,
        members: member_indices.len(),
        member_indices,
    })
}

/// Union-find with path halving and union by size.
struct DisjointSets {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl DisjointSets {
    fn new(len: usize) -> Self {
        Self {
            parent: (0..len).collect(),
            size: vec![1; len],
        }
    }

    fn find(&mut self, mut node: usize) -> usize {
        while let Some(&parent) = self.parent.get(node) {
            if parent == node {
                break;
            }
            let grandparent = self.parent.get(parent).copied().unwrap_or(parent);
            if let Some(slot) = self.parent.get_mut(node) {
                *slot = grandparent;
            }
            node = grandparent;
        }
        node
    }

    fn union(&mut self, a: usize, b: usize) {
        let (root_a, root_b) = (self.find(a), self.find(b));
        if root_a == root_b {
            return;
        }
        let size_a = self.size.get(root_a).copied().unwrap_or(0);
        let size_b = self.size.get(root_b).copied().unwrap_or(0);
        let (large, small) = if size_a >= size_b {
            (root_a, root_b)
        } else {
            (root_b, root_a)
        };
        if let Some(slot) = self.parent.get_mut(small) {
            *slot = large;
        }
        if let Some(slot) = self.size.get_mut(large) {
            *slot = size_a + size_b;
        }
    }
}

fn check_length(field: &'static str, expected: usize, actual: usize) -> Result<(), ConvexError> {
    if expected == actual {
        Ok(())
    } else {
        Err(ConvexError::LengthMismatch {
            field,
            expected,
            actual,
        })
    }
}

fn check_distance(name: &'static str, value: f64) -> Result<(), ConvexError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConvexError::InvalidParameter {
            name,
            reason: format!("must be finite and >= 0, got {value}"),
        })
    }
}

fn validate_scores(field: &'static str, scores: &[f64]) -> Result<(), ConvexError> {
    match scores.iter().position(|s| !s.is_finite()) {
        Some(index) => Err(ConvexError::NonFinite { field, index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn components(mut forest: DisjointSets, len: usize) -> Vec<usize> {
        // Canonical labels: the lowest member of each component.
        let roots: Vec<usize> = (0..len).map(|i| forest.find(i)).collect();
        (0..len)
            .map(|i| roots.iter().position(|&r| r == roots[i]).unwrap())
            .collect()
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn grid_and_tree_components_agree(
            raw in proptest::collection::vec((0.0f64..0.4, 0.0f64..0.4, 0.0f64..0.1), 1..120),
            tolerance in 0.001f64..0.15,
        ) {
            let positions: Vec<DVec3> = raw.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
            let grid = grid_components(&positions, tolerance).unwrap();
            let tree = tree_components(&positions, tolerance).unwrap();
            proptest::prop_assert_eq!(
                components(grid, positions.len()),
                components(tree, positions.len())
            );
        }
    }

    #[test]
    fn zero_tolerance_groups_identical_points() {
        let positions = [DVec3::ZERO, DVec3::X, DVec3::ZERO];
        let targets = cluster_targets(&positions, &[0.5, 0.6, 0.7], &[0, 1, 2], 0.0).unwrap();
        assert_eq!(targets.len(), 2);
        assert_eq!(targets[0].member_indices, vec![0, 2]);
        assert_eq!(targets[0].best_index, 2);
    }

    #[test]
    fn disjoint_sets_merge_chains() {
        let mut sets = DisjointSets::new(5);
        sets.union(0, 1);
        sets.union(3, 4);
        sets.union(1, 4);
        let root = sets.find(0);
        assert!([1, 3, 4].iter().all(|&i| sets.find(i) == root));
        assert_ne!(sets.find(2), root);
    }

    #[test]
    fn chain_is_one_cluster_single_linkage() {
        let positions: Vec<DVec3> = (0..10)
            .map(|i| DVec3::new(i as f64 * 0.05, 0.0, 0.0))
            .collect();
        let scores = vec![0.9; 10];
        let all: Vec<usize> = (0..10).rev().collect();
        let targets = cluster_targets(&positions, &scores, &all, 0.0501).unwrap();
        assert_eq!(targets.len(), 1);
        assert_eq!(targets[0].member_indices, (0..10).collect::<Vec<_>>());
        assert_eq!(targets[0].best_index, 0);
        let split = cluster_targets(&positions, &scores, &all, 0.049).unwrap();
        assert_eq!(split.len(), 10);
        // Equal scores and sizes: ordered by best index.
        assert!(split.windows(2).all(|w| w[0].best_index < w[1].best_index));
    }

    #[test]
    fn errors_name_the_field() {
        let p = [DVec3::ZERO];
        let err = combined_points(&p, &[0.9, 0.1], &[false], &[], 0.8, 0.01).unwrap_err();
        assert!(err.to_string().contains("graspability"), "{err}");
        let err = combined_points(&p, &[0.9], &[], &[], 0.8, 0.01).unwrap_err();
        assert!(err.to_string().contains("ground"), "{err}");
        let err = combined_points(&p, &[0.9], &[false], &[], 0.8, -1.0).unwrap_err();
        assert!(err.to_string().contains("distance"), "{err}");
        let err = combined_points(&p, &[f64::NAN], &[false], &[], 0.8, 0.1).unwrap_err();
        assert!(err.to_string().contains("graspability"), "{err}");
        let err = combined_points(&p, &[0.9], &[false], &[DVec3::NAN], 0.8, 0.1).unwrap_err();
        assert!(err.to_string().contains("peaks"), "{err}");
        let err = cluster_targets(&p, &[0.9], &[3], 0.1).unwrap_err();
        assert!(err.to_string().contains("candidates"), "{err}");
        let err = cluster_targets(&p, &[0.9], &[0], f64::NAN).unwrap_err();
        assert!(err.to_string().contains("tolerance"), "{err}");
        let err = cluster_targets(&p, &[], &[0], 0.1).unwrap_err();
        assert!(err.to_string().contains("scores"), "{err}");
    }

    #[test]
    fn ground_and_low_scores_are_excluded() {
        let pivots = [DVec3::ZERO, DVec3::X * 0.01, DVec3::X * 0.02];
        let peaks = [DVec3::X * 0.01];
        let got = combined_points(
            &pivots,
            &[0.8, 0.79, 1.0],
            &[false, false, true],
            &peaks,
            0.8,
            0.01,
        )
        .unwrap();
        assert_eq!(got, vec![0]);
        assert!(
            combined_points(&pivots, &[1.0; 3], &[false; 3], &[], 0.8, 1.0)
                .unwrap()
                .is_empty()
        );
    }
}
