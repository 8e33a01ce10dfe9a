//! Per-layer solid counts of the thesis model, derived by hand from docs/METHOD.md stage 6.
//!
//! Notation: R_voxel = 1/(cs·1000); every length is rounded half away from zero. With
//! i = x − half, j = y − half, DC² = i² + j² (Eq. 3-14), so "DC ≤ r" is "i² + j² ≤ r²" and
//! "DC > sqrt(q)" is "i² + j² > q". N(q) is the number of lattice points (i, j) with
//! |i|, |j| ≤ half and i² + j² ≤ q. It is computed row by row: for each |i| ≤ sqrt(q),
//! w_i = floor(sqrt(q − i²)) (capped at half) gives 2·w_i + 1 points, so
//! N(q) = (2·w_0 + 1) + 2·Σ_{i≥1} (2·w_i + 1). The w lists are written out below (w_0, w_1, …).
//! None of the discs here reaches the layer border, so the cap never applies.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use gtd_mask::{dimensions, GripperMask, GripperParams, MaskModel};

/// N(q): lattice points of the `(2·half+1)²` layer with i² + j² ≤ q (brute force).
fn lattice_points_in_disc(q: i64, half: i64) -> usize {
    (-half..=half)
        .flat_map(|i| (-half..=half).map(move |j| (i, j)))
        .filter(|(i, j)| i * i + j * j <= q)
        .count()
}

#[test]
fn lattice_helper_matches_gauss_circle_problem() {
    // OEIS A057655, N(r²) for r² = 0 … 25: 1, 5, 9, 9, 13, 21, 21, 21, 25, 29, 37, 37, 37, 45,
    // 45, 45, 49, 57, 61, 61, 69, 69, 69, 69, 69, 81.
    let known = [
        1, 5, 9, 9, 13, 21, 21, 21, 25, 29, 37, 37, 37, 45, 45, 45, 49, 57, 61, 61, 69, 69, 69, 69,
        69, 81,
    ];
    for (q, &n) in known.iter().enumerate() {
        assert_eq!(lattice_points_in_disc(q as i64, 30), n, "q = {q}");
    }
    // The layer border clips: half = 1 holds only the 3×3 block.
    assert_eq!(lattice_points_in_disc(100, 1), 9);
}

#[test]
fn scar_e_at_1_cm() {
    // R_voxel = 0.1.
    // half = round((92/2 + 40 + 41)·0.1) = round(12.7) = 13, side = 27, side² = 729.
    // H = round(90·0.1) = 9; R_T = round(35.5·0.1) = round(3.55) = 4.
    // L_GM = 254 mm; H_cl = round((254 − 71)/2 · tan 5° · 0.1) = round(91.5·0.08749·0.1)
    //   = round(0.8005) = 1.
    // R_B = round((35.5 + 90·tan 10°)·0.1) = round((35.5 + 15.869)·0.1) = round(5.137) = 5.
    let params = GripperParams::scar_e();
    let dims = dimensions(&params, 0.01).unwrap();
    assert_eq!(
        (dims.side, dims.height, dims.h_cl, dims.r_t, dims.r_b),
        (27, 9, 1, 4, 5)
    );

    // Bands: cone d < 1 → d = 0; last layer d = 8; bottom 9 − 5 = 4 ≤ d < 8; body 1 ≤ d < 4.
    // d = 0, cone: R_g(0) = R_T = 4, DC ≤ 4 ⇔ i² + j² ≤ 16:
    //   w = 4, 3, 3, 2, 0 → 9 + 2·(7 + 7 + 5 + 1) = 49.
    // d = 1, 2, 3, body: 729 each.
    // Bottom, h = d + 1 − 4, R_u,i² = 2·5·h − h² = 10h − h²; solid iff i² + j² > R_u,i²:
    //   d = 4, h = 1: 9.  N(9):  w = 3, 2, 2, 0 → 7 + 2·(5 + 5 + 1) = 29 → 729 − 29 = 700.
    //   d = 5, h = 2: 16. N(16) = 49 (above) → 729 − 49 = 680.
    //   d = 6, h = 3: 21. N(21): w = 4, 4, 4, 3, 2 → 9 + 2·(9 + 9 + 7 + 5) = 69 → 660.
    //   d = 7, h = 4: 24. N(24): w = 4, 4, 4, 3, 2 (24 − 16 = 8 → 2) → 69 → 660.
    // d = 8, last layer: DC > R_B = 5 ⇔ i² + j² > 25.
    //   N(25): w = 5, 4, 4, 4, 3, 0 → 11 + 2·(9 + 9 + 9 + 7 + 1) = 81 → 729 − 81 = 648.
    let expected = [49, 729, 729, 729, 700, 680, 660, 660, 648];
    let mask = GripperMask::generate(&params, 0.01, MaskModel::Thesis, 1).unwrap();
    assert_eq!((mask.side(), mask.height(), mask.h_add()), (27, 9, 1));
    assert_eq!(mask.layer_solid_counts(), expected);
    // Cross-check of the hand counts with the brute-force helper.
    assert_eq!(lattice_points_in_disc(16, 13), 49);
    assert_eq!(729 - lattice_points_in_disc(9, 13), 700);
    assert_eq!(729 - lattice_points_in_disc(21, 13), 660);
    assert_eq!(729 - lattice_points_in_disc(24, 13), 660);
    assert_eq!(729 - lattice_points_in_disc(25, 13), 648);

    // Flat ground under a pivot: SSV = side² = 729 cells of layer 0, GSV = its 49 solid cells.
    assert_eq!(mask.flat_ground_score(), 49.0 / 729.0);
}

#[test]
fn scar_e_at_5_mm() {
    // R_voxel = 0.2.
    // half = round(127·0.2) = round(25.4) = 25, side = 51, side² = 2601.
    // H = round(90·0.2) = 18; R_T = round(35.5·0.2) = round(7.1) = 7.
    // H_cl = round(8.005·0.2) = round(1.601) = 2; R_B = round(51.369·0.2) = round(10.274) = 10.
    let params = GripperParams::scar_e();
    let dims = dimensions(&params, 0.005).unwrap();
    assert_eq!(
        (dims.side, dims.height, dims.h_cl, dims.r_t, dims.r_b),
        (51, 18, 2, 7, 10)
    );

    // Bands: cone d = 0, 1; body 2 ≤ d < 18 − 10 = 8; bottom 8 ≤ d < 17; last d = 17.
    // d = 0: R_g = 7, i² + j² ≤ 49: w = 7, 6, 6, 6, 5, 4, 3, 0
    //   → 15 + 2·(13 + 13 + 13 + 11 + 9 + 7 + 1) = 15 + 134 = 149.
    // d = 1: R_g = 7 + (25 − 7)·1/2 = 16, i² + j² ≤ 256:
    //   w = 16, 15, 15, 15, 15, 15, 14, 14, 13, 13, 12, 11, 10, 9, 7, 5, 0
    //   → 33 + 2·(31·5 + 29·2 + 27·2 + 25 + 23 + 21 + 19 + 15 + 11 + 1) = 33 + 2·382 = 797.
    // d = 2 … 7: body, 2601 each.
    // Bottom, h = d + 1 − 8 = 1 … 9, R_u,i² = 20h − h²; solid = 2601 − N(R_u,i²):
    //   h = 1: 19. w = 4, 4, 3, 3, 1 → 9 + 2·(9 + 7 + 7 + 3) = 61 → 2540.
    //   h = 2: 36. w = 6, 5, 5, 5, 4, 3, 0 → 13 + 2·(11 + 11 + 11 + 9 + 7 + 1) = 113 → 2488.
    //   h = 3: 51. w = 7, 7, 6, 6, 5, 5, 3, 1 → 15 + 2·(15 + 13 + 13 + 11 + 11 + 7 + 3) = 161 → 2440.
    //   h = 4: 64. w = 8, 7, 7, 7, 6, 6, 5, 3, 0 → 17 + 2·(15·3 + 13·2 + 11 + 7 + 1) = 197 → 2404.
    //   h = 5: 75. w = 8, 8, 8, 8, 7, 7, 6, 5, 3 → 17 + 2·(17·3 + 15·2 + 13 + 11 + 7) = 241 → 2360.
    //   h = 6: 84. w = 9, 9, 8, 8, 8, 7, 6, 5, 4, 1
    //     → 19 + 2·(19 + 17·3 + 15 + 13 + 11 + 9 + 3) = 19 + 242 = 261 → 2340.
    //   h = 7: 91. w = 9, 9, 9, 9, 8, 8, 7, 6, 5, 3
    //     → 19 + 2·(19·3 + 17·2 + 15 + 13 + 11 + 7) = 19 + 274 = 293 → 2308.
    //   h = 8: 96. w = 9, 9, 9, 9, 8, 8, 7, 6, 5, 3, the same as for 91 (96 − 0 → 9, 96 − 1 → 9,
    //     96 − 4 → 9, 96 − 9 = 87 → 9, 96 − 16 = 80 → 8, 96 − 25 = 71 → 8, 96 − 36 = 60 → 7,
    //     96 − 49 = 47 → 6, 96 − 64 = 32 → 5, 96 − 81 = 15 → 3) → 293 → 2308.
    //   h = 9: 99. w = 9, 9, 9, 9, 9, 8, 7, 7, 5, 4
    //     → 19 + 2·(19·4 + 17 + 15·2 + 11 + 9) = 19 + 286 = 305 → 2296.
    // d = 17: DC > 10, N(100): w = 10, 9, 9, 9, 9, 8, 8, 7, 6, 4, 0
    //   → 21 + 2·(19·4 + 17·2 + 15 + 13 + 9 + 1) = 21 + 296 = 317 → 2284.
    let expected = [
        149, 797, 2601, 2601, 2601, 2601, 2601, 2601, 2540, 2488, 2440, 2404, 2360, 2340, 2308,
        2308, 2296, 2284,
    ];
    let mask = GripperMask::generate(&params, 0.005, MaskModel::Thesis, 5).unwrap();
    assert_eq!((mask.side(), mask.height(), mask.h_add()), (51, 18, 5));
    assert_eq!(mask.layer_solid_counts(), expected);
    for (q, n) in [
        (49, 149),
        (256, 797),
        (19, 61),
        (36, 113),
        (51, 161),
        (64, 197),
        (75, 241),
    ] {
        assert_eq!(lattice_points_in_disc(q, 25), n, "q = {q}");
    }
    for (q, n) in [(84, 261), (91, 293), (96, 293), (99, 305), (100, 317)] {
        assert_eq!(lattice_points_in_disc(q, 25), n, "q = {q}");
    }
    assert_eq!(mask.flat_ground_score(), 149.0 / 2601.0);
}

#[test]
fn hubrobo_at_2_mm() {
    // R_voxel = 0.5.
    // half = round((28/2 + 15 + 15)·0.5) = round(22) = 22, side = 45, side² = 2025.
    // H = round(16·0.5) = 8; R_T = round(16·0.5) = 8.
    // L_GM = 88 mm; H_cl = round((88 − 32)/2 · tan 15° · 0.5) = round(28·0.26795·0.5)
    //   = round(3.751) = 4.
    // R_B = round((16 + 16·tan 30°)·0.5) = round((16 + 9.238)·0.5) = round(12.619) = 13.
    let params = GripperParams::hubrobo();
    let dims = dimensions(&params, 0.002).unwrap();
    assert_eq!(
        (dims.side, dims.height, dims.h_cl, dims.r_t, dims.r_b),
        (45, 8, 4, 8, 13)
    );

    // Bands: cone d = 0 … 3; last d = 7; H − R_B = −5, so every other layer (d = 4, 5, 6) is
    // bottom and there is no body layer at all.
    // Cone R_g(d) = 8 + (22 − 8)·d/4 = 8 + 3.5·d:
    //   d = 0: 8, i² + j² ≤ 64: w = 8, 7, 7, 7, 6, 6, 5, 3, 0
    //     → 17 + 2·(15·3 + 13·2 + 11 + 7 + 1) = 197.
    //   d = 1: 11.5, i² + j² ≤ 132.25 ⇔ ≤ 132: w = 11, 11, 11, 11, 10, 10, 9, 9, 8, 7, 5, 3
    //     → 23 + 2·(23·3 + 21·2 + 19·2 + 17 + 15 + 11 + 7) = 23 + 398 = 421.
    //   d = 2: 15, ≤ 225: w = 15, 14, 14, 14, 14, 14, 13, 13, 12, 12, 11, 10, 9, 7, 5, 0
    //     → 31 + 2·(29·5 + 27·2 + 25·2 + 23 + 21 + 19 + 15 + 11 + 1) = 31 + 678 = 709.
    //   d = 3: 18.5, ≤ 342.25 ⇔ ≤ 342:
    //     w = 18, 18, 18, 18, 18, 17, 17, 17, 16, 16, 15, 14, 14, 13, 12, 10, 9, 7, 4
    //     → 37 + 2·(37·4 + 35·3 + 33·2 + 31 + 29·2 + 27 + 25 + 21 + 19 + 15 + 9)
    //     = 37 + 2·524 = 1085.
    // Bottom, h = d + 1 − (8 − 13) = d + 6, R_u,i² = 26h − h²; solid = 2025 − N(R_u,i²):
    //   d = 4, h = 10: 160. w = 12, 12, 12, 12, 12, 11, 11, 10, 9, 8, 7, 6, 4
    //     → 25 + 2·(25·4 + 23·2 + 21 + 19 + 17 + 15 + 13 + 9) = 25 + 480 = 505 → 1520.
    //   d = 5, h = 11: 165. w = 12, 12, 12, 12, 12, 11, 11, 10, 10, 9, 8, 6, 4
    //     → 25 + 2·(25·4 + 23·2 + 21·2 + 19 + 17 + 13 + 9) = 25 + 492 = 517 → 1508.
    //   d = 6, h = 12: 168. Same w as 165 (168 − 144 = 24 → 4, 168 − 121 = 47 → 6,
    //     168 − 100 = 68 → 8, 168 − 81 = 87 → 9, 168 − 64 = 104 → 10, 168 − 49 = 119 → 10,
    //     168 − 36 = 132 → 11, …, 168 → 12) → 517 → 1508.
    // d = 7, last: DC > 13, N(169): w = 13, 12, 12, 12, 12, 12, 11, 10, 10, 9, 8, 6, 5, 0
    //   → 27 + 2·(25·5 + 23 + 21·2 + 19 + 17 + 13 + 11 + 1) = 27 + 502 = 529 → 1496.
    let expected = [197, 421, 709, 1085, 1520, 1508, 1508, 1496];
    let mask = GripperMask::generate(&params, 0.002, MaskModel::Thesis, 0).unwrap();
    assert_eq!((mask.side(), mask.height(), mask.h_add()), (45, 8, 0));
    assert_eq!(mask.layer_solid_counts(), expected);
    for (q, n) in [
        (64, 197),
        (132, 421),
        (225, 709),
        (342, 1085),
        (160, 505),
        (165, 517),
        (168, 517),
        (169, 529),
    ] {
        assert_eq!(lattice_points_in_disc(q, 22), n, "q = {q}");
    }
    assert_eq!(mask.flat_ground_score(), 197.0 / 2025.0);
}

#[test]
fn coarse_voxels_have_no_cone_layer() {
    // SCAR-E at 2 cm: R_voxel = 0.05, H_cl = round(8.005·0.05) = round(0.40) = 0: no cone.
    // half = round(6.35) = 6, side = 13, side² = 169; H = round(4.5) = 5; R_B = round(2.568) = 3.
    // d = 0, 1: body (0 ≤ d < 5 − 3 = 2): 169 each.
    // Bottom h = d + 1 − 2, R_u,i² = 6h − h²: d = 2, h = 1: 5, N(5) = 21 → 148;
    //   d = 3, h = 2: 8, N(8) = 25 → 144.
    // Last d = 4: DC > 3, N(9) = 29 → 140.
    let params = GripperParams::scar_e();
    let dims = dimensions(&params, 0.02).unwrap();
    assert_eq!((dims.side, dims.height, dims.h_cl, dims.r_b), (13, 5, 0, 3));
    let mask = GripperMask::generate(&params, 0.02, MaskModel::Thesis, 1).unwrap();
    assert_eq!(mask.layer_solid_counts(), [169, 169, 148, 144, 140]);
    // The palm layer is full: flat ground scores 1.
    assert_eq!(mask.flat_ground_score(), 1.0);
}
