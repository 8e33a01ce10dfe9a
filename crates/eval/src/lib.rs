//! Evaluation of graspability maps against field tests: confusion matrix, ROC table, ROC curve,
//! trapezoidal AUC and accuracy metrics (thesis Sec. 5.2, Eq. 5-3 … 5-8, Tab. 5-1 … 5-4).
//!
//! A field test labels points of the terrain as graspable or not ([`Sample::label`]); the map
//! under test gives each labelled point a score, the graspability of the nearest evaluated
//! voxel within a radius ([`label_map_points`]). Points with no voxel in reach are *not
//! visible* (`score: None`): they are counted apart and excluded from every rate.
//!
//! Conventions, fixed here once:
//! - **Positive prediction**: `score ≥ cutoff`, compared with a tolerance of
//!   [`CUTOFF_EPSILON`] (1e-9) so that cutoffs written as decimals (0.7) behave as the exact
//!   decimal they denote — a score of `0.7` read from text is positive at cutoff `0.7` even
//!   though `0.1 * 7.0 != 0.7` in binary floating point.
//! - **Undefined rates** (a zero denominator, e.g. TPR with no positive labels) are `None`,
//!   never NaN and never silently 0.
//! - **ROC curve** ([`roc_curve`]): one point per distinct score (exact equality groups
//!   scores), swept from the highest score down, framed by (0, 0) and (1, 1); [`auc`] is the
//!   trapezoidal area under it (ties between a positive and a negative score therefore count
//!   one half, the Mann–Whitney convention).
//! - **Best cutoff** ([`best_cutoff`]): the distinct score maximising Youden's
//!   J = TPR − FPR; ties go to the *higher* cutoff, because on a climbing robot a false
//!   positive (grasping something that is not graspable) is the costlier error (Sec. 5.2.1.5).
//!
//! The thesis's own tables are reproduced by the golden test `tests/field_test.rs`; its
//! printed AUC totals (0.84 / 0.75 / 0.72) are upper step sums (ΔFPR × the larger TPR between
//! consecutive table rows), not areas under the curve — the trapezoidal areas are
//! 0.745 / 0.642 / 0.650 (see docs/METHOD.md "Evaluation").
//!
//! ```rust
//! use gtd_eval::{evaluate, Sample};
//!
//! let samples = [
//!     Sample { label: true, score: Some(0.9) },
//!     Sample { label: true, score: Some(0.7) },
//!     Sample { label: false, score: Some(0.8) },
//!     Sample { label: false, score: Some(0.2) },
//!     Sample { label: true, score: None }, // not visible in the map
//! ];
//! let eval = evaluate(&samples, 0.8)?;
//! assert_eq!(eval.not_visible, 1);
//! assert_eq!((eval.at_cutoff.tp, eval.at_cutoff.fp), (1, 1));
//! assert_eq!(eval.auc, Some(0.75));
//! # Ok::<(), gtd_eval::EvalError>(())
//! ```

use std::cmp::Ordering;
use std::collections::HashMap;

/// Tolerance of the `score ≥ cutoff` comparison: a score counts as positive when
/// `score >= cutoff - CUTOFF_EPSILON`. Scores are graspability ratios in [0, 1] printed with a
/// few decimals, so 1e-9 absorbs binary rounding without merging any real distinct values.
pub const CUTOFF_EPSILON: f64 = 1e-9;

/// The cutoffs of the thesis's ROC tables (Tab. 5-1 … 5-3): 0.1, 0.2, …, 1.0, written as the
/// nearest doubles of those decimals.
pub const THESIS_CUTOFFS: [f64; 10] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];

/// Errors of the evaluation functions; each message names the argument at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// The cutoff is NaN or infinite.
    #[error("cutoff must be finite, got {0}")]
    InvalidCutoff(f64),
    /// A visible sample carries a NaN or infinite score.
    #[error("samples[{index}].score must be finite, got {score}")]
    NonFiniteScore {
        /// Index of the offending sample.
        index: usize,
        /// The offending score.
        score: f64,
    },
    /// The lookup radius is not a positive finite number.
    #[error("radius must be positive and finite, got {0}")]
    InvalidRadius(f64),
    /// `map_positions` and `map_scores` have different lengths.
    #[error("map_positions has {positions} entries but map_scores has {scores}")]
    LengthMismatch {
        /// Length of `map_positions`.
        positions: usize,
        /// Length of `map_scores`.
        scores: usize,
    },
    /// A coordinate or score of the map or the labels is NaN or infinite.
    #[error("{field}[{index}] must be finite")]
    NonFiniteInput {
        /// Name of the argument holding the bad value (`map_positions`, `map_scores`, `labels`).
        field: &'static str,
        /// Index of the offending entry.
        index: usize,
    },
}

/// One labelled field-test point and the score the map gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Field-test result: `true` = graspable.
    pub label: bool,
    /// Score of the map at this point (graspability in [0, 1], or a 0/1 decision);
    /// `None` = the point is not visible in the map.
    pub score: Option<f64>,
}

/// `score ≥ cutoff` with the [`CUTOFF_EPSILON`] tolerance.
fn is_positive(score: f64, cutoff: f64) -> bool {
    score >= cutoff - CUTOFF_EPSILON
}

/// `numerator / denominator`, `None` when the denominator is zero.
fn ratio(numerator: usize, denominator: usize) -> Option<f64> {
    (denominator > 0).then(|| numerator as f64 / denominator as f64)
}

/// Confusion matrix of the visible samples at one cutoff.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Confusion {
    /// Graspable, predicted graspable.
    pub tp: usize,
    /// Not graspable, predicted not graspable.
    pub tn: usize,
    /// Not graspable, predicted graspable.
    pub fp: usize,
    /// Graspable, predicted not graspable (`fn` is a keyword).
    pub fn_: usize,
}

impl Confusion {
    /// Classifies every visible sample at `cutoff` (`score ≥ cutoff − CUTOFF_EPSILON` is
    /// positive); not-visible samples are skipped. A NaN score is never ≥ anything, so it
    /// counts as a negative prediction; [`evaluate`] rejects such input up front.
    ///
    /// ```rust
    /// use gtd_eval::{Confusion, Sample};
    /// let s = [
    ///     Sample { label: true, score: Some(0.7) },
    ///     Sample { label: false, score: Some(0.5) },
    ///     Sample { label: false, score: None },
    /// ];
    /// let c = Confusion::at_cutoff(&s, 0.1 * 7.0); // 0.7000000000000001, still ≤ 0.7
    /// assert_eq!(c, Confusion { tp: 1, tn: 1, fp: 0, fn_: 0 });
    /// assert_eq!(c.acc(), Some(1.0));
    /// ```
    #[must_use]
    pub fn at_cutoff(samples: &[Sample], cutoff: f64) -> Self {
        let mut confusion = Self::default();
        for sample in samples {
            let Some(score) = sample.score else { continue };
            match (sample.label, is_positive(score, cutoff)) {
                (true, true) => confusion.tp += 1,
                (true, false) => confusion.fn_ += 1,
                (false, true) => confusion.fp += 1,
                (false, false) => confusion.tn += 1,
            }
        }
        confusion
    }

    /// Number of classified (visible) samples.
    #[must_use]
    pub fn total(&self) -> usize {
        self.tp + self.tn + self.fp + self.fn_
    }

    /// Samples predicted positive (TP + FP).
    #[must_use]
    pub fn predicted_positive(&self) -> usize {
        self.tp + self.fp
    }

    /// Samples predicted negative (TN + FN).
    #[must_use]
    pub fn predicted_negative(&self) -> usize {
        self.tn + self.fn_
    }

    /// Sensitivity, TP / (TP + FN) (Eq. 5-3); `None` without positive labels.
    #[must_use]
    pub fn tpr(&self) -> Option<f64> {
        ratio(self.tp, self.tp + self.fn_)
    }

    /// Specificity, TN / (TN + FP) (Eq. 5-4); `None` without negative labels.
    #[must_use]
    pub fn tnr(&self) -> Option<f64> {
        ratio(self.tn, self.tn + self.fp)
    }

    /// Fall-out, FP / (FP + TN) = 1 − TNR (Eq. 5-5); `None` without negative labels.
    #[must_use]
    pub fn fpr(&self) -> Option<f64> {
        ratio(self.fp, self.tn + self.fp)
    }

    /// Miss rate, FN / (TP + FN) = 1 − TPR (Eq. 5-6); `None` without positive labels.
    #[must_use]
    pub fn fnr(&self) -> Option<f64> {
        ratio(self.fn_, self.tp + self.fn_)
    }

    /// Precision, TP / (TP + FP) (Eq. 5-7); `None` when nothing is predicted positive.
    #[must_use]
    pub fn ppv(&self) -> Option<f64> {
        ratio(self.tp, self.tp + self.fp)
    }

    /// Accuracy, (TP + TN) / all (Eq. 5-8); `None` without visible samples.
    #[must_use]
    pub fn acc(&self) -> Option<f64> {
        ratio(self.tp + self.tn, self.total())
    }
}

/// One row of an ROC table (Tab. 5-1 … 5-3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RocRow {
    /// The cutoff of this row.
    pub cutoff: f64,
    /// Visible samples with score ≥ cutoff.
    pub predicted_positive: usize,
    /// Visible samples with score < cutoff.
    pub predicted_negative: usize,
    /// True positive rate at this cutoff (`None` without positive labels).
    pub tpr: Option<f64>,
    /// False positive rate at this cutoff (`None` without negative labels).
    pub fpr: Option<f64>,
}

/// ROC table of the visible samples at the given cutoffs, one row per cutoff in the given
/// order (use [`THESIS_CUTOFFS`] for the thesis's tables).
///
/// ```rust
/// use gtd_eval::{roc_table, Sample, THESIS_CUTOFFS};
/// let s = [Sample { label: true, score: Some(0.8) }, Sample { label: false, score: Some(0.3) }];
/// let table = roc_table(&s, &THESIS_CUTOFFS);
/// assert_eq!(table.len(), 10);
/// assert_eq!(table[7].predicted_positive, 1); // cutoff 0.8
/// assert_eq!((table[7].tpr, table[7].fpr), (Some(1.0), Some(0.0)));
/// ```
#[must_use]
pub fn roc_table(samples: &[Sample], cutoffs: &[f64]) -> Vec<RocRow> {
    cutoffs
        .iter()
        .map(|&cutoff| {
            let confusion = Confusion::at_cutoff(samples, cutoff);
            RocRow {
                cutoff,
                predicted_positive: confusion.predicted_positive(),
                predicted_negative: confusion.predicted_negative(),
                tpr: confusion.tpr(),
                fpr: confusion.fpr(),
            }
        })
        .collect()
}

/// Cumulative counts when sweeping the cutoff down through the distinct scores:
/// `(score, true positives, false positives)` with everything ≥ `score` predicted positive,
/// highest score first. Also returns the totals of positive and negative labels.
fn sweep(samples: &[Sample]) -> (Vec<(f64, usize, usize)>, usize, usize) {
    let mut visible: Vec<(f64, bool)> = samples
        .iter()
        .filter_map(|s| s.score.filter(|x| !x.is_nan()).map(|x| (x, s.label)))
        .collect();
    visible.sort_by(|a, b| b.0.total_cmp(&a.0));
    let positives = visible.iter().filter(|(_, label)| *label).count();
    let negatives = visible.len() - positives;
    let mut steps: Vec<(f64, usize, usize)> = Vec::new();
    let (mut tp, mut fp) = (0, 0);
    for (i, &(score, label)) in visible.iter().enumerate() {
        if label {
            tp += 1;
        } else {
            fp += 1;
        }
        // Emit once per group of equal scores, after its last member.
        let group_ends = visible.get(i + 1).map_or(true, |next| next.0 != score);
        if group_ends {
            steps.push((score, tp, fp));
        }
    }
    (steps, positives, negatives)
}

/// The empirical ROC curve, `(fpr, tpr)` points from (0, 0) to (1, 1): one point per distinct
/// visible score, as the cutoff sweeps from the highest score down. Monotone non-decreasing in
/// both coordinates. Empty when the visible samples lack either class (the rates are undefined).
///
/// ```rust
/// use gtd_eval::{roc_curve, Sample};
/// let s = [
///     Sample { label: true, score: Some(0.9) },
///     Sample { label: false, score: Some(0.5) },
///     Sample { label: true, score: Some(0.5) },
/// ];
/// assert_eq!(roc_curve(&s), vec![(0.0, 0.0), (0.0, 0.5), (1.0, 1.0)]);
/// ```
#[must_use]
pub fn roc_curve(samples: &[Sample]) -> Vec<(f64, f64)> {
    let (steps, positives, negatives) = sweep(samples);
    if positives == 0 || negatives == 0 {
        return Vec::new();
    }
    let (p, n) = (positives as f64, negatives as f64);
    let mut curve = Vec::with_capacity(steps.len() + 2);
    curve.push((0.0, 0.0));
    curve.extend(
        steps
            .iter()
            .map(|&(_, tp, fp)| (fp as f64 / n, tp as f64 / p)),
    );
    if curve.last() != Some(&(1.0, 1.0)) {
        curve.push((1.0, 1.0));
    }
    curve
}

/// Trapezoidal area under [`roc_curve`], in [0, 1]; `None` when the visible samples lack
/// either class.
///
/// ```rust
/// use gtd_eval::{auc, Sample};
/// let perfect = [Sample { label: true, score: Some(0.9) }, Sample { label: false, score: Some(0.1) }];
/// assert_eq!(auc(&perfect), Some(1.0));
/// ```
#[must_use]
pub fn auc(samples: &[Sample]) -> Option<f64> {
    let curve = roc_curve(samples);
    if curve.is_empty() {
        return None;
    }
    let area: f64 = curve
        .windows(2)
        .map(|w| match w {
            [(x0, y0), (x1, y1)] => (x1 - x0) * (y0 + y1) / 2.0,
            _ => 0.0,
        })
        .sum();
    Some(area.clamp(0.0, 1.0))
}

/// The distinct visible score maximising Youden's J = TPR − FPR when used as cutoff; ties go
/// to the higher cutoff (fewer false positives). `None` when the visible samples lack either
/// class. J is compared exactly in integers (TP·N − FP·P), so ties are real ties.
///
/// ```rust
/// use gtd_eval::{best_cutoff, Sample};
/// let s = [
///     Sample { label: true, score: Some(0.9) },
///     Sample { label: true, score: Some(0.8) },
///     Sample { label: false, score: Some(0.6) },
///     Sample { label: true, score: Some(0.4) },
/// ];
/// assert_eq!(best_cutoff(&s), Some(0.8));
/// ```
#[must_use]
pub fn best_cutoff(samples: &[Sample]) -> Option<f64> {
    let (steps, positives, negatives) = sweep(samples);
    if positives == 0 || negatives == 0 {
        return None;
    }
    // J·P·N = TP·N − FP·P; i128 cannot overflow for usize counts.
    let scaled_j =
        |tp: usize, fp: usize| tp as i128 * negatives as i128 - fp as i128 * positives as i128;
    let mut best: Option<(f64, i128)> = None;
    // Steps run from the highest score down, so keeping the first maximum keeps the higher cutoff.
    for &(score, tp, fp) in &steps {
        let j = scaled_j(tp, fp);
        if best.map_or(true, |(_, best_j)| j > best_j) {
            best = Some((score, j));
        }
    }
    best.map(|(score, _)| score)
}

/// Everything the thesis reports for one map against one field test.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The operating cutoff of [`Evaluation::at_cutoff`].
    pub cutoff: f64,
    /// Confusion matrix at the operating cutoff (Tab. 5-4 rates via its methods).
    pub at_cutoff: Confusion,
    /// ROC table at [`THESIS_CUTOFFS`] (Tab. 5-1 … 5-3).
    pub roc: Vec<RocRow>,
    /// Full ROC curve, `(fpr, tpr)` (see [`roc_curve`]).
    pub curve: Vec<(f64, f64)>,
    /// Trapezoidal AUC (see [`auc`]).
    pub auc: Option<f64>,
    /// Youden-optimal cutoff (see [`best_cutoff`]).
    pub best_cutoff: Option<f64>,
    /// Samples with a score (classified).
    pub visible: usize,
    /// Samples without a score, excluded from every rate.
    pub not_visible: usize,
}

/// Evaluates the samples at an operating `cutoff`: confusion matrix, ROC table at
/// [`THESIS_CUTOFFS`], ROC curve, AUC, best cutoff and visibility counts.
///
/// # Errors
/// [`EvalError::InvalidCutoff`] for a non-finite cutoff, [`EvalError::NonFiniteScore`] for a
/// NaN or infinite score.
///
/// ```rust
/// use gtd_eval::{evaluate, Sample};
/// let s = [Sample { label: true, score: Some(0.8) }, Sample { label: false, score: Some(0.9) }];
/// let e = evaluate(&s, 0.8)?;
/// assert_eq!(e.at_cutoff.ppv(), Some(0.5));
/// assert_eq!(e.auc, Some(0.0));
/// assert!(evaluate(&s, f64::NAN).is_err());
/// # Ok::<(), gtd_eval::EvalError>(())
/// ```
pub fn evaluate(samples: &[Sample], cutoff: f64) -> Result<Evaluation, EvalError> {
    if !cutoff.is_finite() {
        return Err(EvalError::InvalidCutoff(cutoff));
    }
    for (index, sample) in samples.iter().enumerate() {
        if let Some(score) = sample.score.filter(|s| !s.is_finite()) {
            return Err(EvalError::NonFiniteScore { index, score });
        }
    }
    let visible = samples.iter().filter(|s| s.score.is_some()).count();
    Ok(Evaluation {
        cutoff,
        at_cutoff: Confusion::at_cutoff(samples, cutoff),
        roc: roc_table(samples, &THESIS_CUTOFFS),
        curve: roc_curve(samples),
        auc: auc(samples),
        best_cutoff: best_cutoff(samples),
        visible,
        not_visible: samples.len() - visible,
    })
}

/// Grid cell of a position for the hash of [`label_map_points`]; `as` saturates, so huge
/// coordinates share an edge cell, which costs speed but never correctness (distances are
/// checked exactly).
fn cell_of(p: &[f64; 3], inv_cell: f64) -> [i64; 3] {
    p.map(|c| (c * inv_cell).floor() as i64)
}

/// Scores labelled field-test positions by the nearest map point (e.g. evaluated voxel
/// centres with their G_P) within `radius`; a label with no map point in reach gets
/// `score: None` (not visible). Equidistant map points resolve to the lowest index, so the
/// result is deterministic. Uses a uniform grid hash with cell = radius (27 cells per query).
///
/// # Errors
/// [`EvalError::InvalidRadius`], [`EvalError::LengthMismatch`] between positions and scores,
/// [`EvalError::NonFiniteInput`] naming the argument with a NaN/infinite value.
///
/// ```rust
/// use gtd_eval::label_map_points;
/// let map = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]];
/// let scores = [0.9, 0.2];
/// let labels = [([0.09, 0.0, 0.0], true), ([5.0, 5.0, 5.0], false)];
/// let samples = label_map_points(&map, &scores, &labels, 0.05)?;
/// assert_eq!(samples[0].score, Some(0.2));
/// assert_eq!(samples[1].score, None);
/// # Ok::<(), gtd_eval::EvalError>(())
/// ```
pub fn label_map_points(
    map_positions: &[[f64; 3]],
    map_scores: &[f64],
    labels: &[([f64; 3], bool)],
    radius: f64,
) -> Result<Vec<Sample>, EvalError> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(EvalError::InvalidRadius(radius));
    }
    if map_positions.len() != map_scores.len() {
        return Err(EvalError::LengthMismatch {
            positions: map_positions.len(),
            scores: map_scores.len(),
        });
    }
    let finite3 = |p: &[f64; 3]| p.iter().all(|c| c.is_finite());
    if let Some(index) = map_positions.iter().position(|p| !finite3(p)) {
        return Err(EvalError::NonFiniteInput {
            field: "map_positions",
            index,
        });
    }
    if let Some(index) = map_scores.iter().position(|s| !s.is_finite()) {
        return Err(EvalError::NonFiniteInput {
            field: "map_scores",
            index,
        });
    }
    if let Some(index) = labels.iter().position(|(p, _)| !finite3(p)) {
        return Err(EvalError::NonFiniteInput {
            field: "labels",
            index,
        });
    }

    let inv_cell = 1.0 / radius;
    // Lookup only: the map's iteration order never reaches the output. Indices within a cell
    // are ascending because points are inserted in index order.
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (index, p) in map_positions.iter().enumerate() {
        grid.entry(cell_of(p, inv_cell)).or_default().push(index);
    }
    let radius_sq = radius * radius;
    let dist_sq = |a: &[f64; 3], b: &[f64; 3]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
    };

    let samples = labels
        .iter()
        .map(|(position, label)| {
            let centre = cell_of(position, inv_cell);
            let mut nearest: Option<(f64, usize)> = None;
            for dx in -1..=1i64 {
                for dy in -1..=1i64 {
                    for dz in -1..=1i64 {
                        let cell = [
                            centre[0].saturating_add(dx),
                            centre[1].saturating_add(dy),
                            centre[2].saturating_add(dz),
                        ];
                        let Some(members) = grid.get(&cell) else {
                            continue;
                        };
                        for &index in members {
                            let Some(p) = map_positions.get(index) else {
                                continue;
                            };
                            let d = dist_sq(p, position);
                            if d > radius_sq {
                                continue;
                            }
                            let closer = nearest.map_or(true, |(best_d, best_i)| {
                                match d.total_cmp(&best_d) {
                                    Ordering::Less => true,
                                    Ordering::Equal => index < best_i,
                                    Ordering::Greater => false,
                                }
                            });
                            if closer {
                                nearest = Some((d, index));
                            }
                        }
                    }
                }
            }
            Sample {
                label: *label,
                score: nearest.and_then(|(_, index)| map_scores.get(index).copied()),
            }
        })
        .collect();
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn s(label: bool, score: f64) -> Sample {
        Sample {
            label,
            score: Some(score),
        }
    }

    #[test]
    fn rates_are_none_when_undefined() {
        let c = Confusion::at_cutoff(&[s(false, 0.2)], 0.5);
        assert_eq!(
            c,
            Confusion {
                tp: 0,
                tn: 1,
                fp: 0,
                fn_: 0
            }
        );
        assert_eq!(c.tpr(), None);
        assert_eq!(c.fnr(), None);
        assert_eq!(c.ppv(), None);
        assert_eq!(c.tnr(), Some(1.0));
        assert_eq!(c.fpr(), Some(0.0));
        assert_eq!(c.acc(), Some(1.0));
        assert_eq!(Confusion::default().acc(), None);
    }

    #[test]
    fn cutoff_tolerates_decimal_rounding() {
        // 0.1 * 7 = 0.7000000000000001 > 0.7: without the tolerance 0.7 would be negative.
        assert!(is_positive(0.7, 0.1 * 7.0));
        assert!(!is_positive(0.699_999, 0.7));
        assert_eq!(Confusion::at_cutoff(&[s(true, 0.3)], 0.1 + 0.2).tp, 1);
    }

    #[test]
    fn not_visible_is_excluded() {
        let samples = [
            s(true, 0.9),
            Sample {
                label: true,
                score: None,
            },
            s(false, 0.1),
        ];
        let e = evaluate(&samples, 0.5).unwrap();
        assert_eq!((e.visible, e.not_visible), (2, 1));
        assert_eq!(e.at_cutoff.total(), 2);
        assert_eq!(e.auc, Some(1.0));
    }

    #[test]
    fn ties_count_half_in_auc() {
        assert_eq!(auc(&[s(true, 0.5), s(false, 0.5)]), Some(0.5));
    }

    #[test]
    fn single_class_has_no_curve() {
        let samples = [s(true, 0.5), s(true, 0.7)];
        assert!(roc_curve(&samples).is_empty());
        assert_eq!(auc(&samples), None);
        assert_eq!(best_cutoff(&samples), None);
    }

    #[test]
    fn best_cutoff_tie_takes_higher() {
        // J at 0.9: 1/2 - 0 = 0.5; at 0.5: 1 - 1/2 = 0.5 → tie → 0.9.
        let samples = [s(true, 0.9), s(false, 0.5), s(true, 0.5), s(false, 0.1)];
        assert_eq!(best_cutoff(&samples), Some(0.9));
    }

    #[test]
    fn evaluate_rejects_bad_input() {
        assert_eq!(
            evaluate(&[], f64::INFINITY),
            Err(EvalError::InvalidCutoff(f64::INFINITY))
        );
        let err = evaluate(&[s(true, 0.1), s(true, f64::NAN)], 0.5).unwrap_err();
        assert!(matches!(err, EvalError::NonFiniteScore { index: 1, .. }));
        assert!(err.to_string().contains("samples[1].score"));
    }

    #[test]
    fn lookup_rejects_bad_input() {
        let labels = [([0.0; 3], true)];
        assert_eq!(
            label_map_points(&[], &[], &labels, 0.0),
            Err(EvalError::InvalidRadius(0.0))
        );
        assert_eq!(
            label_map_points(&[[0.0; 3]], &[], &labels, 1.0),
            Err(EvalError::LengthMismatch {
                positions: 1,
                scores: 0
            })
        );
        let err = label_map_points(&[[0.0, f64::NAN, 0.0]], &[1.0], &labels, 1.0).unwrap_err();
        assert!(err.to_string().contains("map_positions[0]"));
        let err =
            label_map_points(&[[0.0; 3]], &[1.0], &[([f64::INFINITY; 3], true)], 1.0).unwrap_err();
        assert!(err.to_string().contains("labels[0]"));
    }

    #[test]
    fn lookup_equidistant_takes_lowest_index() {
        let map = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]];
        let out = label_map_points(&map, &[0.3, 0.6], &[([0.0; 3], false)], 1.0).unwrap();
        assert_eq!(out[0].score, Some(0.3));
    }

    fn brute_force(map: &[[f64; 3]], scores: &[f64], p: &[f64; 3], r: f64) -> Option<f64> {
        let mut best: Option<(f64, usize)> = None;
        for (i, q) in map.iter().enumerate() {
            let d = (0..3).map(|k| (q[k] - p[k]).powi(2)).sum::<f64>();
            if d <= r * r && best.map_or(true, |(bd, _)| d < bd) {
                best = Some((d, i));
            }
        }
        best.map(|(_, i)| scores[i])
    }

    fn arb_samples() -> impl Strategy<Value = Vec<Sample>> {
        prop::collection::vec(
            (
                any::<bool>(),
                prop::option::weighted(0.8, (0u8..=10).prop_map(|k| f64::from(k) / 10.0)),
            )
                .prop_map(|(label, score)| Sample { label, score }),
            0..40,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn confusion_counts_sum_to_visible(samples in arb_samples(), cutoff in 0.0f64..1.1) {
            let c = Confusion::at_cutoff(&samples, cutoff);
            let visible = samples.iter().filter(|s| s.score.is_some()).count();
            prop_assert_eq!(c.total(), visible);
            prop_assert_eq!(c.predicted_positive() + c.predicted_negative(), visible);
            if let (Some(t), Some(f)) = (c.tpr(), c.fnr()) { prop_assert!((t + f - 1.0).abs() < 1e-12); }
            if let (Some(t), Some(f)) = (c.tnr(), c.fpr()) { prop_assert!((t + f - 1.0).abs() < 1e-12); }
        }

        #[test]
        fn auc_in_unit_interval_and_roc_monotone(samples in arb_samples()) {
            let curve = roc_curve(&samples);
            for w in curve.windows(2) {
                prop_assert!(w[1].0 >= w[0].0 && w[1].1 >= w[0].1, "not monotone: {:?}", curve);
            }
            if let Some(a) = auc(&samples) {
                prop_assert!((0.0..=1.0).contains(&a));
                prop_assert_eq!(curve.first(), Some(&(0.0, 0.0)));
                prop_assert_eq!(curve.last(), Some(&(1.0, 1.0)));
            }
        }

        #[test]
        fn auc_equals_pairwise_probability(samples in arb_samples()) {
            // Mann–Whitney: AUC = P(score_pos > score_neg) + ½ P(equal).
            let pos: Vec<f64> = samples.iter().filter(|s| s.label).filter_map(|s| s.score).collect();
            let neg: Vec<f64> = samples.iter().filter(|s| !s.label).filter_map(|s| s.score).collect();
            if let Some(a) = auc(&samples) {
                let mut wins = 0.0;
                for p in &pos { for n in &neg {
                    wins += if p > n { 1.0 } else if p == n { 0.5 } else { 0.0 };
                } }
                prop_assert!((a - wins / (pos.len() * neg.len()) as f64).abs() < 1e-9);
            }
        }

        #[test]
        fn roc_table_rates_fall_with_cutoff(samples in arb_samples()) {
            let table = roc_table(&samples, &THESIS_CUTOFFS);
            for w in table.windows(2) {
                prop_assert!(w[1].predicted_positive <= w[0].predicted_positive);
                prop_assert!(w[1].tpr <= w[0].tpr && w[1].fpr <= w[0].fpr);
            }
        }

        #[test]
        fn lookup_matches_brute_force(
            map in prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 0..60),
            labels in prop::collection::vec((prop::array::uniform3(-1.2f64..1.2), any::<bool>()), 0..20),
            radius in 0.05f64..0.8,
        ) {
            let scores: Vec<f64> = (0..map.len()).map(|i| i as f64 / 64.0).collect();
            let out = label_map_points(&map, &scores, &labels, radius).unwrap();
            prop_assert_eq!(out.len(), labels.len());
            for (sample, (p, label)) in out.iter().zip(&labels) {
                prop_assert_eq!(sample.label, *label);
                prop_assert_eq!(sample.score, brute_force(&map, &scores, p, radius));
            }
        }
    }
}
