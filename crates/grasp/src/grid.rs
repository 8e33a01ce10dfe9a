//! A uniform 3-D grid for fixed-radius neighbour queries: points sorted by cell, a map from cell
//! to its run. Queries visit the cells in a fixed order and the points of a cell in input order,
//! so every sum over a neighbourhood is computed in the same order on every run.

use std::collections::HashMap;

use glam::DVec3;

use crate::GraspError;

/// Largest |coordinate / cell| the grid accepts (keeps cell keys far inside `i64`).
const MAX_CELL_INDEX: f64 = 1e15;
/// Cells per query radius: 2 visits 5³ cells of half the radius, a third less volume than 3³
/// cells of the full radius.
const CELLS_PER_RADIUS: i64 = 2;

#[derive(Debug, Clone)]
pub(crate) struct NeighbourGrid {
    cell: f64,
    /// Points sorted by cell key.
    sorted: Vec<DVec3>,
    /// Cell key → range in `sorted`.
    runs: HashMap<[i64; 3], (usize, usize)>,
    /// Cell key → bounding box (min, max) of its points.
    boxes: HashMap<[i64; 3], (DVec3, DVec3)>,
}

fn key(p: DVec3, cell: f64) -> Option<[i64; 3]> {
    let k = (p / cell).floor();
    if k.is_finite() && k.abs().max_element() <= MAX_CELL_INDEX {
        // In range by the check above: the casts are exact.
        Some([k.x as i64, k.y as i64, k.z as i64])
    } else {
        None
    }
}

impl NeighbourGrid {
    /// Builds the grid for queries up to `radius`, with cell edge `radius / CELLS_PER_RADIUS`
    /// (a query looks at the (2·CELLS_PER_RADIUS + 1)³ cells around its centre).
    pub(crate) fn new(points: &[DVec3], radius: f64) -> Result<Self, GraspError> {
        let radius = radius / CELLS_PER_RADIUS as f64;
        let mut keyed = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            let k = key(*p, radius).ok_or_else(|| GraspError::Points {
                index: i,
                reason: format!("coordinate {p} is not finite or too large"),
            })?;
            keyed.push((k, i));
        }
        // Within a cell, order by position (not input index), so that the visiting order, and
        // with it every floating-point sum, does not depend on the order of the input.
        keyed.sort_unstable_by(|(ka, ia), (kb, ib)| {
            let pa = points.get(*ia).copied().unwrap_or(DVec3::ZERO);
            let pb = points.get(*ib).copied().unwrap_or(DVec3::ZERO);
            ka.cmp(kb)
                .then(pa.x.total_cmp(&pb.x))
                .then(pa.y.total_cmp(&pb.y))
                .then(pa.z.total_cmp(&pb.z))
                .then(ia.cmp(ib))
        });
        let mut sorted = Vec::with_capacity(points.len());
        let mut runs = HashMap::new();
        let mut boxes = HashMap::new();
        let mut start = 0;
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for (n, (k, i)) in keyed.iter().enumerate() {
            if let Some(p) = points.get(*i) {
                sorted.push(*p);
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
            let next = keyed.get(n + 1).map(|(k2, _)| k2);
            if next != Some(k) {
                runs.insert(*k, (start, n + 1));
                boxes.insert(*k, (lo, hi));
                start = n + 1;
                (lo, hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
            }
        }
        Ok(Self {
            cell: radius,
            sorted,
            runs,
            boxes,
        })
    }

    /// A lower bound of `(q − origin)·direction` over every point q within `radius` of
    /// `centre` (from the bounding boxes of the cells in reach; +∞ when there are none).
    pub(crate) fn lower_bound_along(
        &self,
        centre: DVec3,
        radius: f64,
        origin: DVec3,
        direction: DVec3,
    ) -> f64 {
        let Some(k) = key(centre, self.cell) else {
            return f64::INFINITY;
        };
        let reach = ((radius / self.cell).ceil() as i64).clamp(0, CELLS_PER_RADIUS);
        let offset = origin.dot(direction);
        let mut bound = f64::INFINITY;
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let cell = [k[0] + dx, k[1] + dy, k[2] + dz];
                    let Some(&(lo, hi)) = self.boxes.get(&cell) else {
                        continue;
                    };
                    let a = lo * direction;
                    let b = hi * direction;
                    bound = bound.min(a.min(b).element_sum() - offset);
                }
            }
        }
        bound
    }

    /// Calls `f` on every point within `radius` (≤ the cell edge) of `centre`, inclusive, in a
    /// deterministic order. A centre outside the grid's key range visits nothing.
    pub(crate) fn for_each_within(&self, centre: DVec3, radius: f64, mut f: impl FnMut(DVec3)) {
        let Some(k) = key(centre, self.cell) else {
            return;
        };
        let r2 = radius * radius;
        let reach = ((radius / self.cell).ceil() as i64).clamp(0, CELLS_PER_RADIUS);
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let cell = [k[0] + dx, k[1] + dy, k[2] + dz];
                    let Some(&(a, b)) = self.runs.get(&cell) else {
                        continue;
                    };
                    for p in self.sorted.get(a..b).unwrap_or(&[]) {
                        if (*p - centre).length_squared() <= r2 {
                            f(*p);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_points_within_the_radius() {
        let points: Vec<DVec3> = (0..1000)
            .map(|i| {
                let f = i as f64;
                DVec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.07).sin() * 0.5)
            })
            .collect();
        let grid = NeighbourGrid::new(&points, 0.3).unwrap();
        for c in [DVec3::ZERO, DVec3::new(0.5, -0.2, 0.1), DVec3::splat(3.0)] {
            let mut found = Vec::new();
            grid.for_each_within(c, 0.3, |p| found.push(p));
            let expected = points
                .iter()
                .filter(|p| (**p - c).length_squared() <= 0.09)
                .count();
            assert_eq!(found.len(), expected);
        }
    }

    #[test]
    fn lower_bound_is_below_every_point() {
        let points: Vec<DVec3> = (0..500)
            .map(|i| {
                let f = i as f64;
                DVec3::new((f * 0.37).sin(), (f * 0.11).cos(), (f * 0.07).sin() * 0.5)
            })
            .collect();
        let grid = NeighbourGrid::new(&points, 0.4).unwrap();
        let n = DVec3::new(0.3, -0.2, 0.9).normalize();
        let o = DVec3::new(0.1, 0.2, -0.1);
        let c = DVec3::new(0.2, 0.1, 0.0);
        let bound = grid.lower_bound_along(c, 0.4, o, n);
        let mut lowest = f64::INFINITY;
        grid.for_each_within(c, 0.4, |p| lowest = lowest.min((p - o).dot(n)));
        assert!(bound <= lowest && bound.is_finite());
    }

    #[test]
    fn refuses_non_finite_points() {
        let err = NeighbourGrid::new(&[DVec3::ZERO, DVec3::NAN], 0.1).unwrap_err();
        assert!(err.to_string().contains("point 1"), "{err}");
    }
}
