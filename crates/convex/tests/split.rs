//! `split_at_peaks` (method `gtd`'s one target per hold top): a partition of each target's
//! members, a target with one peak left as it was, and separate peaks split.
#![allow(clippy::unwrap_used, missing_docs)]

use glam::DVec3;
use gtd_convex::{cluster_targets, split_at_peaks};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every candidate ends in exactly one target; the score of a target is its best member's;
    /// splitting never merges; a target with a single peak is unchanged.
    #[test]
    fn split_partitions_the_members(
        pts in prop::collection::vec((-0.1f64..0.1, -0.1f64..0.1, 0.0f64..0.05, 0.0f64..1.0), 1..120),
        tol in 0.01f64..0.05,
    ) {
        let positions: Vec<DVec3> = pts.iter().map(|&(x, y, z, _)| DVec3::new(x, y, z)).collect();
        let scores: Vec<f64> = pts.iter().map(|p| p.3).collect();
        let all: Vec<usize> = (0..positions.len()).collect();
        let before = cluster_targets(&positions, &scores, &all, tol).unwrap();
        let after = split_at_peaks(before.clone(), &positions, &scores, tol / 2.0, tol).unwrap();
        let mut members: Vec<usize> = after.iter().flat_map(|t| t.member_indices.clone()).collect();
        members.sort_unstable();
        prop_assert_eq!(&members, &all);
        prop_assert!(after.len() >= before.len());
        for t in &after {
            let best = t.member_indices.iter().map(|&i| scores[i]).fold(f64::MIN, f64::max);
            prop_assert_eq!(t.score, best);
            prop_assert_eq!(t.members, t.member_indices.len());
            // Each output lies within one input target.
            prop_assert_eq!(
                before.iter().filter(|b| t.member_indices.iter().all(|i| b.member_indices.contains(i))).count(),
                1
            );
        }
        for w in after.windows(2) {
            prop_assert!(w[0].score >= w[1].score);
        }
    }
}

#[test]
fn two_holds_whose_flanks_touch_become_two_targets_and_a_rim_stays_with_its_rock() {
    // Two cones 6 cm apart (tops 2 cm high), candidates every 2 mm within 1.8 cm of each top.
    let mut positions = Vec::new();
    for cx in [0.0, 0.06] {
        for i in -9..=9 {
            for j in -9..=9 {
                let (x, y) = (cx + i as f64 * 0.002, j as f64 * 0.002);
                let r = ((x - cx).powi(2) + y * y).sqrt();
                if r <= 0.018 {
                    positions.push(DVec3::new(x, y, 0.02 - r));
                }
            }
        }
    }
    let scores = vec![1.0; positions.len()];
    let all: Vec<usize> = (0..positions.len()).collect();
    let one = cluster_targets(&positions, &scores, &all, 0.032).unwrap();
    assert_eq!(one.len(), 1);
    let two = split_at_peaks(one, &positions, &scores, 0.016, 0.032).unwrap();
    assert_eq!(two.len(), 2);
    // A rock top with a separate patch on its rim, lower and within a palm of higher members:
    // one target.
    let mut rock: Vec<DVec3> = (0..10)
        .map(|i| DVec3::new(i as f64 * 0.002, 0.0, 0.3))
        .collect();
    rock.extend((0..5).map(|i| DVec3::new(0.04 + i as f64 * 0.002, 0.0, 0.29)));
    let scores = vec![1.0; rock.len()];
    let all: Vec<usize> = (0..rock.len()).collect();
    let one = cluster_targets(&rock, &scores, &all, 0.032).unwrap();
    assert_eq!(one.len(), 1);
    let kept = split_at_peaks(one.clone(), &rock, &scores, 0.016, 0.032).unwrap();
    assert_eq!(kept.len(), 1);
    assert_eq!(kept[0].member_indices, one[0].member_indices);
}
