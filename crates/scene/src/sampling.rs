//! Pre-scan surface sampling: a dense, noisy point cloud of the visible terrain.
//!
//! The x-y bounding box of the scene is covered by a grid of cells of side `s = 1/√density`.
//! Each cell gets one jittered sample lifted to the top surface ([`Scene::height_at`]), so the
//! top surface receives `1/s²` points per unit of *horizontal* area.
//!
//! Steep and vertical faces, which top-down samples leave bare, are filled from the lattice of
//! cell centres: where two neighbouring centres (in x or y) differ in height by `Δh > s`,
//! `round(w·Δh/s)` points are put on the face between them at evenly spaced heights, each
//! located by bisection along the segment joining the two centres (exact for vertical faces, on
//! the surface for steep continuous ones). The weight `w = |g| / (|g_x| + |g_y|)`, with `g` the
//! discrete height gradient at the pair, corrects for a face being crossed by both x and y pairs
//! when it runs diagonally to the grid, so faces receive about `1/s²` points per unit area
//! whatever their orientation. Net effect: close to area-correct on flat ground, vertical and
//! steep faces (measured: within 3 % on a box, within 2 % on the primitive shapes); surfaces of
//! moderate slope (below 1) are sampled per horizontal area only, i.e. up to √2 sparse.
//!
//! Noise: top samples move along z, face samples along the horizontal segment direction (the
//! approximate face normal), by a Gaussian of the given sigma. Every row has its own seeded
//! random stream, so the output is identical whatever the number of threads.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::rng::SplitMix64;
use crate::{Scene, SceneError};

/// Most points [`Scene::sample_surface`] may produce; above it the call fails without building
/// the cloud.
pub const MAX_SAMPLE_POINTS: u64 = 50_000_000;

/// Stream offsets so jitter and noise draws of a row never share a stream.
const JITTER_STREAM: u64 = 0;
const NOISE_STREAM: u64 = 1 << 40;
/// Bisection stops when the bracket along the segment is shorter than this \[m\].
const FACE_BISECTION_TOLERANCE: f64 = 1e-9;

/// One grid cell: its jittered top sample and the height at its centre.
#[derive(Debug, Clone, Copy)]
struct Cell {
    sample: DVec2,
    sample_height: Option<f64>,
    centre: DVec2,
    centre_height: Option<f64>,
}

impl Scene {
    /// Samples the visible surface as a pre-scanned map would show it: about `density_per_m2`
    /// points per square metre on the top surface and on steep faces (the rule is in the
    /// `sampling` module docs), each perturbed by Gaussian noise of `noise_sigma_m`.
    /// Deterministic: the same arguments give the same points in the same order, whatever the
    /// number of threads.
    ///
    /// ```rust
    /// let scene = gtd_scene::Scene::primitives();
    /// let cloud = scene.sample_surface(2_000.0, 0.0, 1).unwrap();
    /// // 9 m² of ground plus 0.85 m² of extra surface on the shapes' sides: ~19 700 points.
    /// assert!(cloud.len() > 19_000 && cloud.len() < 20_500, "{}", cloud.len());
    /// assert_eq!(cloud, scene.sample_surface(2_000.0, 0.0, 1).unwrap());
    /// ```
    ///
    /// # Errors
    /// `density_per_m2` not finite and positive, `noise_sigma_m` not finite and ≥ 0, or more than
    /// [`MAX_SAMPLE_POINTS`] points (checked before the cloud is built).
    pub fn sample_surface(
        &self,
        density_per_m2: f64,
        noise_sigma_m: f64,
        seed: u64,
    ) -> Result<Vec<DVec3>, SceneError> {
        if !(density_per_m2.is_finite() && density_per_m2 > 0.0) {
            return Err(SceneError::InvalidParameter {
                name: "density_per_m2".into(),
                value: density_per_m2,
                reason: "must be finite and positive",
            });
        }
        if !(noise_sigma_m.is_finite() && noise_sigma_m >= 0.0) {
            return Err(SceneError::InvalidParameter {
                name: "noise_sigma_m".into(),
                value: noise_sigma_m,
                reason: "must be finite and non-negative",
            });
        }
        let spacing = density_per_m2.sqrt().recip();
        let (min, max) = self.bounds();
        let columns_f = ((max.x - min.x) / spacing).ceil().max(1.0);
        let rows_f = ((max.y - min.y) / spacing).ceil().max(1.0);
        let cells = columns_f * rows_f;
        if cells.is_nan() || cells > MAX_SAMPLE_POINTS as f64 {
            return Err(SceneError::TooManyPoints {
                requested: cells.min(u64::MAX as f64) as u64,
                limit: MAX_SAMPLE_POINTS,
            });
        }
        // Both are ≤ 5e7 here, so the conversions are exact.
        let (columns, rows) = (columns_f as usize, rows_f as usize);
        let grid = Grid {
            spacing,
            cells: (0..rows)
                .into_par_iter()
                .map(|row| self.sample_row(DVec2::new(min.x, min.y), spacing, columns, row, seed))
                .collect(),
        };

        // Count before building, so an oversized request fails without allocating it.
        let total: u64 = (0..rows)
            .into_par_iter()
            .map(|row| grid.row_point_count(row))
            .sum();
        if total > MAX_SAMPLE_POINTS {
            return Err(SceneError::TooManyPoints {
                requested: total,
                limit: MAX_SAMPLE_POINTS,
            });
        }

        let per_row: Vec<Vec<DVec3>> = (0..rows)
            .into_par_iter()
            .map(|row| self.emit_row(&grid, row, noise_sigma_m, seed))
            .collect();
        let mut cloud = Vec::with_capacity(total as usize);
        for row in per_row {
            cloud.extend(row);
        }
        Ok(cloud)
    }

    fn sample_row(
        &self,
        origin: DVec2,
        spacing: f64,
        columns: usize,
        row: usize,
        seed: u64,
    ) -> Vec<Cell> {
        let mut rng = SplitMix64::for_stream(seed, JITTER_STREAM + row as u64);
        (0..columns)
            .map(|column| {
                let corner = DVec2::new(column as f64, row as f64);
                let sample =
                    origin + spacing * (corner + DVec2::new(rng.next_f64(), rng.next_f64()));
                let centre = origin + spacing * (corner + DVec2::splat(0.5));
                Cell {
                    sample,
                    sample_height: self.height_at(sample.x, sample.y),
                    centre,
                    centre_height: self.height_at(centre.x, centre.y),
                }
            })
            .collect()
    }

    fn emit_row(&self, grid: &Grid, row: usize, noise_sigma_m: f64, seed: u64) -> Vec<DVec3> {
        let mut rng = SplitMix64::for_stream(seed, NOISE_STREAM + row as u64);
        let mut out = Vec::new();
        let Some(cells) = grid.cells.get(row) else {
            return out;
        };
        for (column, cell) in cells.iter().enumerate() {
            if let Some(height) = cell.sample_height {
                out.push(DVec3::new(
                    cell.sample.x,
                    cell.sample.y,
                    height + noise_sigma_m * rng.gaussian(),
                ));
            }
            for along_x in [true, false] {
                if let Some(face) = grid.face(row, column, along_x) {
                    self.fill_face(face, noise_sigma_m, &mut rng, &mut out);
                }
            }
        }
        out
    }

    /// Points on the steep face between two cell centres (see the module docs).
    fn fill_face(
        &self,
        face: Face,
        noise_sigma_m: f64,
        rng: &mut SplitMix64,
        out: &mut Vec<DVec3>,
    ) {
        let Face {
            low,
            high,
            low_height,
            high_height,
            count,
        } = face;
        let horizontal = (high - low).normalize_or_zero();
        let segment_length = low.distance(high);
        let mut bisection_steps = 0;
        while segment_length * 0.5f64.powi(bisection_steps) > FACE_BISECTION_TOLERANCE
            && bisection_steps < 64
        {
            bisection_steps += 1;
        }
        for k in 0..count {
            let z = low_height + (high_height - low_height) * (k as f64 + 0.5) / count as f64;
            // Bisection on λ ∈ [0, 1] along low → high for where the surface reaches z.
            let (mut below, mut above) = (0.0f64, 1.0f64);
            for _ in 0..bisection_steps {
                let mid = 0.5 * (below + above);
                let p = low + mid * (high - low);
                if self.height_at(p.x, p.y).is_some_and(|h| h >= z) {
                    above = mid;
                } else {
                    below = mid;
                }
            }
            let xy = low + above * (high - low) + horizontal * (noise_sigma_m * rng.gaussian());
            out.push(DVec3::new(xy.x, xy.y, z));
        }
    }
}

/// A steep face between two neighbouring cell centres.
#[derive(Debug, Clone, Copy)]
struct Face {
    low: DVec2,
    high: DVec2,
    low_height: f64,
    high_height: f64,
    count: u64,
}

struct Grid {
    spacing: f64,
    cells: Vec<Vec<Cell>>,
}

impl Grid {
    fn centre_height(&self, row: usize, column: usize) -> Option<f64> {
        self.cells
            .get(row)
            .and_then(|r| r.get(column))
            .and_then(|c| c.centre_height)
    }

    /// Height difference between two centres, 0 when either is missing.
    fn difference(&self, from: (usize, usize), to: (usize, usize)) -> f64 {
        match (
            self.centre_height(from.0, from.1),
            self.centre_height(to.0, to.1),
        ) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The face between cell `(row, column)` and its +x (`along_x`) or +y neighbour, if steep.
    fn face(&self, row: usize, column: usize, along_x: bool) -> Option<Face> {
        let a = self.cells.get(row)?.get(column)?;
        let (neighbour_row, neighbour_column) = if along_x {
            (row, column + 1)
        } else {
            (row + 1, column)
        };
        let b = self.cells.get(neighbour_row)?.get(neighbour_column)?;
        let (ha, hb) = (a.centre_height?, b.centre_height?);
        let rise = hb - ha;
        if rise.is_nan() || rise.abs() <= self.spacing {
            return None;
        }
        // Height difference across the pair, averaged over its two ends.
        let across = if along_x {
            0.5 * (self.difference((row, column), (row + 1, column))
                + self.difference((row, column + 1), (row + 1, column + 1)))
        } else {
            0.5 * (self.difference((row, column), (row, column + 1))
                + self.difference((row + 1, column), (row + 1, column + 1)))
        };
        let weight = rise.hypot(across) / (rise.abs() + across.abs());
        let points = (weight * rise.abs() / self.spacing).round();
        // Heights are bounded by the scene, so this is a small finite integer.
        let count = if points >= 1.0 && points.is_finite() {
            points as u64
        } else {
            0
        };
        if count == 0 {
            return None;
        }
        Some(if ha < hb {
            Face {
                low: a.centre,
                high: b.centre,
                low_height: ha,
                high_height: hb,
                count,
            }
        } else {
            Face {
                low: b.centre,
                high: a.centre,
                low_height: hb,
                high_height: ha,
                count,
            }
        })
    }

    fn row_point_count(&self, row: usize) -> u64 {
        let Some(cells) = self.cells.get(row) else {
            return 0;
        };
        let mut count = 0;
        for (column, cell) in cells.iter().enumerate() {
            count += u64::from(cell.sample_height.is_some());
            for along_x in [true, false] {
                count += self.face(row, column, along_x).map_or(0, |f| f.count);
            }
        }
        count
    }
}
