//! Golden test: the thesis's field test of scenario 4 (artificial rocks), Tab. 2-3, reproduces
//! its ROC tables Tab. 5-1 … 5-3 and the artificial-rocks rows of Tab. 5-4.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use gtd_eval::{auc, best_cutoff, evaluate, roc_table, Confusion, Sample, THESIS_CUTOFFS};

/// One row of Tab. 2-3: point, field test, pre-scanned, real-time raw / interpolated / combined.
type FieldRow = (u32, u8, f64, Option<f64>, Option<f64>, Option<f64>);

/// `reference/field_test_tab2-3.csv`, copied: point, field test (1 graspable), and the scores
/// of the pre-scanned, real-time raw, real-time interpolated and real-time combined (0/1)
/// maps; `None` = not visible in the real-time cases.
#[rustfmt::skip]
const FIELD_TEST: [FieldRow; 30] = [
    (1, 0, 0.4, None, None, None),
    (2, 0, 0.8, None, None, None),
    (3, 1, 0.8, Some(0.8), Some(0.7), Some(1.0)),
    (4, 1, 0.5, None, None, None),
    (5, 1, 0.9, None, None, None),
    (6, 1, 0.8, None, None, None),
    (7, 0, 0.7, None, None, None),
    (8, 1, 0.3, None, None, None),
    (9, 1, 0.4, None, None, None),
    (10, 0, 0.8, None, None, None),
    (11, 1, 0.9, Some(0.9), Some(0.9), Some(1.0)),
    (12, 1, 0.8, Some(0.8), Some(0.7), Some(1.0)),
    (13, 0, 0.6, Some(0.6), Some(0.8), Some(0.0)),
    (14, 1, 0.8, Some(0.6), Some(0.3), Some(0.0)),
    (15, 0, 0.8, Some(0.7), Some(0.3), Some(1.0)),
    (16, 0, 0.3, None, None, None),
    (17, 1, 0.8, None, None, None),
    (18, 0, 0.5, None, None, None),
    (19, 0, 0.4, Some(0.7), Some(0.5), Some(0.0)),
    (20, 0, 0.4, Some(0.8), Some(0.3), Some(0.0)),
    (21, 1, 0.6, Some(0.8), Some(0.5), Some(1.0)),
    (22, 1, 0.9, Some(0.9), Some(0.8), Some(1.0)),
    (23, 0, 0.6, Some(0.8), Some(0.8), Some(0.0)),
    (24, 1, 0.8, Some(0.6), Some(0.7), Some(1.0)),
    (25, 1, 0.5, Some(0.6), Some(0.7), Some(0.0)),
    (26, 1, 0.8, Some(0.8), Some(0.8), Some(0.0)),
    (27, 1, 0.8, None, None, None),
    (28, 1, 0.8, None, None, None),
    (29, 0, 0.5, Some(0.7), Some(0.4), Some(1.0)),
    (30, 1, 0.8, Some(0.8), Some(0.4), Some(1.0)),
];

fn column(pick: impl Fn(&FieldRow) -> Option<f64>) -> Vec<Sample> {
    FIELD_TEST
        .iter()
        .map(|row| Sample {
            label: row.1 == 1,
            score: pick(row),
        })
        .collect()
}
fn prescanned() -> Vec<Sample> {
    column(|r| Some(r.2))
}
fn realtime_raw() -> Vec<Sample> {
    column(|r| r.3)
}
fn realtime_interpolated() -> Vec<Sample> {
    column(|r| r.4)
}
fn realtime_combined() -> Vec<Sample> {
    column(|r| r.5)
}

/// One thesis ROC row: predicted positive, predicted negative, TPR, FPR (two decimals).
type ThesisRow = (usize, usize, f64, f64);

/// Tab. 5-1, pre-scanned (cutoffs 0.1 … 1.0).
const TAB_5_1: [ThesisRow; 10] = [
    (30, 0, 1.00, 1.00),
    (30, 0, 1.00, 1.00),
    (30, 0, 1.00, 1.00),
    (28, 2, 0.94, 0.92),
    (24, 6, 0.89, 0.67),
    (20, 10, 0.78, 0.50),
    (17, 13, 0.72, 0.33),
    (16, 14, 0.72, 0.25),
    (3, 27, 0.17, 0.00),
    (0, 30, 0.00, 0.00),
];
/// Tab. 5-2, real-time raw.
const TAB_5_2: [ThesisRow; 10] = [
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (12, 4, 0.70, 0.83),
    (9, 7, 0.70, 0.33),
    (2, 14, 0.20, 0.00),
    (0, 16, 0.00, 0.00),
];
/// Tab. 5-3, real-time interpolated.
const TAB_5_3: [ThesisRow; 10] = [
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (16, 0, 1.00, 1.00),
    (13, 3, 0.90, 0.67),
    (11, 5, 0.80, 0.50),
    (9, 7, 0.70, 0.33),
    (9, 7, 0.70, 0.33),
    (5, 11, 0.30, 0.33),
    (1, 15, 0.10, 0.00),
    (0, 16, 0.00, 0.00),
];

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

fn check_table(name: &str, samples: &[Sample], expected: &[ThesisRow; 10]) {
    let table = roc_table(samples, &THESIS_CUTOFFS);
    for (row, &(pp, pn, tpr, fpr)) in table.iter().zip(expected) {
        let got = (
            row.predicted_positive,
            row.predicted_negative,
            round2(row.tpr.unwrap()),
            round2(row.fpr.unwrap()),
        );
        assert_eq!(got, (pp, pn, tpr, fpr), "{name}, cutoff {}", row.cutoff);
    }
}

#[test]
fn roc_tables_match_thesis_tab_5_1_to_5_3() {
    check_table("Tab. 5-1 pre-scanned", &prescanned(), &TAB_5_1);
    check_table("Tab. 5-2 real-time raw", &realtime_raw(), &TAB_5_2);
    check_table(
        "Tab. 5-3 real-time interpolated",
        &realtime_interpolated(),
        &TAB_5_3,
    );
}

/// TPR, TNR, FPR, FNR, PPV, ACC in percent, two decimals (Tab. 5-4, artificial rocks).
type Tab54Row = [f64; 6];

fn percent_row(c: &Confusion) -> Tab54Row {
    [c.tpr(), c.tnr(), c.fpr(), c.fnr(), c.ppv(), c.acc()]
        .map(|r| (r.unwrap() * 10_000.0).round() / 100.0)
}

#[test]
fn operating_points_match_thesis_tab_5_4() {
    // Pre-scanned raw at 0.8. ("Pre-scanned curvature", 66.67 % / 83.33 %, has no column in
    // Tab. 2-3 and cannot be checked.)
    let c = Confusion::at_cutoff(&prescanned(), 0.8);
    assert_eq!(percent_row(&c), [72.22, 75.00, 25.00, 27.78, 81.25, 73.33]);
    // Real-time raw at 0.8.
    let c = Confusion::at_cutoff(&realtime_raw(), 0.8);
    assert_eq!(percent_row(&c), [70.00, 66.67, 33.33, 30.00, 77.78, 68.75]);
    // Real-time interpolated at its optimum 0.7.
    let c = Confusion::at_cutoff(&realtime_interpolated(), 0.7);
    assert_eq!(percent_row(&c), [70.00, 66.67, 33.33, 30.00, 77.78, 68.75]);
    // Real-time curvature (combined criterion, a 0/1 decision) at 0.5.
    let c = Confusion::at_cutoff(&realtime_combined(), 0.5);
    assert_eq!(percent_row(&c), [70.00, 66.67, 33.33, 30.00, 77.78, 68.75]);
}

#[test]
fn trapezoidal_auc_of_the_field_test() {
    // The thesis prints AUC totals 0.84 (Tab. 5-1), 0.75 (Tab. 5-2) and 0.72 (Tab. 5-3); the
    // trapezoidal areas under the empirical ROC curves of the same data are 0.7454, 0.6417
    // and 0.6500. docs/METHOD.md "Evaluation" decides for the computed values.
    let round3 = |x: f64| (x * 1000.0).round() / 1000.0;
    assert_eq!(round3(auc(&prescanned()).unwrap()), 0.745);
    assert_eq!(round3(auc(&realtime_raw()).unwrap()), 0.642);
    assert_eq!(round3(auc(&realtime_interpolated()).unwrap()), 0.650);
}

/// Where the thesis's totals come from: its per-row "AUC" column is the rectangle
/// ΔFPR × TPR of the lower cutoff between consecutive rows of the 10-cutoff table — an upper
/// step sum, not a trapezoid, and it overestimates (it ignores that the curve falls to the
/// next row's TPR). Reproducing that sum gives exactly the printed totals.
#[test]
fn thesis_auc_totals_are_upper_step_sums() {
    let upper_step_sum = |samples: &[Sample]| {
        let table = roc_table(samples, &THESIS_CUTOFFS);
        table
            .windows(2)
            .map(|w| (w[0].fpr.unwrap() - w[1].fpr.unwrap()) * w[0].tpr.unwrap())
            .sum::<f64>()
    };
    assert_eq!(round2(upper_step_sum(&prescanned())), 0.84);
    assert_eq!(round2(upper_step_sum(&realtime_raw())), 0.75);
    assert_eq!(round2(upper_step_sum(&realtime_interpolated())), 0.72);
}

#[test]
fn youden_optimum_matches_thesis_operating_points() {
    // The yellow rows of Tab. 5-1 … 5-3: 0.8, 0.8, 0.7.
    assert_eq!(best_cutoff(&prescanned()), Some(0.8));
    assert_eq!(best_cutoff(&realtime_raw()), Some(0.8));
    assert_eq!(best_cutoff(&realtime_interpolated()), Some(0.7));
}

#[test]
fn visibility_of_the_real_time_cases() {
    let e = evaluate(&realtime_raw(), 0.8).unwrap();
    assert_eq!((e.visible, e.not_visible), (16, 14));
    let e = evaluate(&prescanned(), 0.8).unwrap();
    assert_eq!((e.visible, e.not_visible), (30, 0));
    assert_eq!(e.roc.len(), THESIS_CUTOFFS.len());
    assert_eq!(e.at_cutoff.predicted_positive(), 16);
}
