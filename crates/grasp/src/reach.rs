//! Graded graspability across the palm's reach (docs/METHOD.md, "Graded graspability").
//!
//! The scorer judges a grasp with the palm centred exactly on a pivot. A spine gripper that
//! lands off-centre on a hold centres itself as it closes — its first spines to engage pull the
//! palm over the feature — so a planner can still use a position within the palm's radius of
//! one where the gripper closes, with less margin the farther off it is. [`spread_over_palm`]
//! gives each pivot the better of its own score and the best score within the palm radius
//! Ø_P/2, discounted linearly with the distance to 0 at Ø_P/2: G_P falls off gradually with
//! the gripper's distance from where it closes, and not by a step inside the palm's reach
//! (SPEC "Two methods" 9), while a pebble, a mound, a plane or a foot, with no closing position
//! within the palm's radius, stays at 0.

use std::collections::HashMap;

use glam::DVec3;

use crate::GraspScore;

/// Spreads `scores` (one per pivot, from [`crate::GraspScorer::score_all_except`]) over the palm
/// radius `palm_radius`: each pivot not `skip`ped gets max(its own G_P, max over pivots j within
/// `palm_radius` of G_P(j) · (1 − distance / `palm_radius`)), with the pose and fit of the
/// pivot that gave it (where the gripper goes to close). Sources are the scores as given (the
/// spread is not iterated); ties keep the pivot's own score, then the lowest index, so the
/// result does not depend on the order of evaluation. `skip` shorter than `pivots` skips
/// nothing beyond its end; a non-positive or non-finite radius leaves the scores as they are.
///
/// ```rust
/// use glam::DVec3;
/// use gtd_grasp::{spread_over_palm, GraspPose, GraspScore};
///
/// let pose = GraspPose { position: DVec3::ZERO, approach: DVec3::Z, x_axis: DVec3::X,
///                        y_axis: DVec3::Y };
/// let pivots = [DVec3::ZERO, DVec3::new(0.01, 0.0, 0.0), DVec3::new(0.05, 0.0, 0.0)];
/// let closes = GraspScore { graspability: 1.0, pose: Some(pose), ..GraspScore::NONE };
/// let mut scores = [closes, GraspScore::NONE, GraspScore::NONE];
/// spread_over_palm(&pivots, &mut scores, &[], 0.04);
/// assert!((scores[1].graspability - 0.75).abs() < 1e-12); // 1 cm off, palm radius 4 cm
/// assert_eq!(scores[1].pose, Some(pose)); // where the gripper goes to close
/// assert_eq!(scores[2].graspability, 0.0); // beyond the palm's reach
/// ```
pub fn spread_over_palm(
    pivots: &[DVec3],
    scores: &mut [GraspScore],
    skip: &[bool],
    palm_radius: f64,
) {
    if !(palm_radius.is_finite() && palm_radius > 0.0) {
        return;
    }
    let n = pivots.len().min(scores.len());
    let cell_of = |p: DVec3| {
        let k = (p / palm_radius).floor();
        // Far below i64's range, so that the neighbouring keys never overflow.
        (k.is_finite() && k.abs().max_element() <= 1e15)
            .then_some((k.x as i64, k.y as i64, k.z as i64))
    };
    let mut cells: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in pivots.iter().enumerate().take(n) {
        if let Some(key) = cell_of(*p) {
            cells.entry(key).or_default().push(i);
        }
    }
    let skipped = |i: usize| skip.get(i).copied().unwrap_or(false);
    // (value, source) per receiver; the source's score is copied at the end.
    let mut best: Vec<(f64, usize)> = (0..n)
        .map(|i| (scores.get(i).map_or(0.0, |s| s.graspability), i))
        .collect();
    for j in 0..n {
        let (Some(source), Some(p)) = (scores.get(j), pivots.get(j)) else {
            continue;
        };
        let g = source.graspability;
        if g.is_nan() || g <= 0.0 || source.pose.is_none() {
            continue;
        }
        let Some((cx, cy, cz)) = cell_of(*p) else {
            continue;
        };
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(members) = cells.get(&(cx + dx, cy + dy, cz + dz)) else {
                        continue;
                    };
                    for &i in members {
                        if i == j || skipped(i) {
                            continue;
                        }
                        let d = pivots.get(i).map_or(f64::INFINITY, |q| (*q - *p).length());
                        let value = g * (1.0 - d / palm_radius);
                        if let Some(slot) = best.get_mut(i) {
                            let better =
                                value > slot.0 || (value == slot.0 && slot.1 != i && j < slot.1);
                            if value > 0.0 && better {
                                *slot = (value, j);
                            }
                        }
                    }
                }
            }
        }
    }
    let sources: Vec<Option<GraspScore>> = best
        .iter()
        .enumerate()
        .map(|(i, (_, j))| (*j != i).then(|| scores.get(*j).copied()).flatten())
        .collect();
    for (i, source) in sources.into_iter().enumerate() {
        if let (Some(source), Some(slot), Some((value, _))) =
            (source, scores.get_mut(i), best.get(i))
        {
            *slot = GraspScore {
                graspability: *value,
                ..source
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GraspPose;

    fn scored(g: f64) -> GraspScore {
        GraspScore {
            graspability: g,
            pose: Some(GraspPose {
                position: DVec3::ZERO,
                approach: DVec3::Z,
                x_axis: DVec3::X,
                y_axis: DVec3::Y,
            }),
            ..GraspScore::NONE
        }
    }

    /// The brute-force definition, against which the cell search is checked.
    fn reference(pivots: &[DVec3], scores: &[GraspScore], skip: &[bool], r: f64) -> Vec<f64> {
        (0..pivots.len())
            .map(|i| {
                if skip.get(i).copied().unwrap_or(false) {
                    return scores[i].graspability;
                }
                let mut best = scores[i].graspability;
                for (j, s) in scores.iter().enumerate() {
                    if j != i && s.pose.is_some() && s.graspability > 0.0 {
                        let d = (pivots[i] - pivots[j]).length();
                        best = best.max(s.graspability * (1.0 - d / r));
                    }
                }
                best
            })
            .collect()
    }

    #[test]
    fn equals_the_brute_force_definition_and_skips() {
        let mut pivots = Vec::new();
        let mut scores = Vec::new();
        for i in 0..12 {
            for k in 0..12 {
                pivots.push(DVec3::new(
                    i as f64 * 0.004,
                    k as f64 * 0.004,
                    (i % 3) as f64 * 0.004,
                ));
                let g = if (i * 7 + k * 5) % 11 == 0 {
                    0.5 + (i as f64) / 30.0
                } else {
                    0.0
                };
                scores.push(if g > 0.0 { scored(g) } else { GraspScore::NONE });
            }
        }
        let skip: Vec<bool> = (0..pivots.len()).map(|i| i % 13 == 0).collect();
        let expected = reference(&pivots, &scores, &skip, 0.016);
        let mut spread = scores.clone();
        spread_over_palm(&pivots, &mut spread, &skip, 0.016);
        for (i, (s, e)) in spread.iter().zip(&expected).enumerate() {
            assert!(
                (s.graspability - e).abs() < 1e-12,
                "{i}: {} vs {e}",
                s.graspability
            );
            if skip[i] {
                assert_eq!(*s, scores[i]);
            }
            if s.graspability > 0.0 {
                assert!(s.pose.is_some());
            }
        }
        // The spread never lowers a score, and reversing the input order changes nothing.
        assert!(spread
            .iter()
            .zip(&scores)
            .all(|(a, b)| a.graspability >= b.graspability));
        let (mut rp, mut rs, rk): (Vec<_>, Vec<_>, Vec<_>) = (
            pivots.iter().rev().copied().collect(),
            scores.iter().rev().copied().collect(),
            skip.iter().rev().copied().collect(),
        );
        spread_over_palm(&rp, &mut rs, &rk, 0.016);
        rp.reverse();
        rs.reverse();
        let _ = rp;
        for (a, b) in rs.iter().zip(&spread) {
            assert_eq!(a.graspability, b.graspability);
        }
    }

    #[test]
    fn a_bad_radius_changes_nothing() {
        let pivots = [DVec3::ZERO, DVec3::X * 0.001];
        let scores = [scored(1.0), GraspScore::NONE];
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut s = scores;
            spread_over_palm(&pivots, &mut s, &[], r);
            assert_eq!(s, scores);
        }
    }
}
