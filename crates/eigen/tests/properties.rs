//! Property tests of the symmetric 3×3 eigen solver: eigen equation, orthonormality, order,
//! repeated and zero eigenvalues, permutation of the input, determinism across threads.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::{DMat3, DQuat, DVec3};
use gtd_eigen::{symmetric_eigen3, SymmetricEigen3};
use proptest::prelude::*;

/// Relative tolerance of the documented accuracy.
const TOL: f64 = 1e-12;

fn rows(m: DMat3) -> [[f64; 3]; 3] {
    // glam is column-major; for a symmetric matrix rows and columns agree.
    m.transpose().to_cols_array_2d()
}

fn norm(m: &[[f64; 3]; 3]) -> f64 {
    m.iter().flatten().map(|x| x * x).sum::<f64>().sqrt()
}

fn mul(m: &[[f64; 3]; 3], x: DVec3) -> DVec3 {
    DVec3::new(
        m[0][0] * x.x + m[0][1] * x.y + m[0][2] * x.z,
        m[1][0] * x.x + m[1][1] * x.y + m[1][2] * x.z,
        m[2][0] * x.x + m[2][1] * x.y + m[2][2] * x.z,
    )
}

/// The invariants every decomposition must satisfy.
fn check_decomposition(m: &[[f64; 3]; 3], e: &SymmetricEigen3) -> Result<(), TestCaseError> {
    let scale = norm(m).max(f64::MIN_POSITIVE);
    prop_assert!(
        e.values[0] <= e.values[1] && e.values[1] <= e.values[2],
        "not ascending: {:?}",
        e.values
    );
    for i in 0..3 {
        let x = e.vectors[i];
        prop_assert!((x.length() - 1.0).abs() < TOL, "|v{i}| = {}", x.length());
        let residual = (mul(m, x) - e.values[i] * x).length();
        prop_assert!(residual <= TOL * scale, "residual {residual}, ‖A‖ {scale}");
        for j in (i + 1)..3 {
            prop_assert!(x.dot(e.vectors[j]).abs() < TOL, "v{i}·v{j}");
        }
    }
    // V·Λ·Vᵀ reconstructs A.
    let v = DMat3::from_cols(e.vectors[0], e.vectors[1], e.vectors[2]);
    let lambda = DMat3::from_diagonal(DVec3::from_array(e.values));
    let back = rows(v * lambda * v.transpose());
    for r in 0..3 {
        for c in 0..3 {
            prop_assert!((back[r][c] - m[r][c]).abs() <= TOL * scale);
        }
    }
    Ok(())
}

fn symmetric(vals: [f64; 6], scale: f64) -> [[f64; 3]; 3] {
    let s = vals.map(|v| v * scale);
    [[s[0], s[1], s[2]], [s[1], s[3], s[4]], [s[2], s[4], s[5]]]
}

/// A random rotation from a (not necessarily unit) axis and an angle.
fn rotation(axis: [f64; 3], angle: f64) -> DMat3 {
    let axis = DVec3::from_array(axis).try_normalize().unwrap_or(DVec3::Z);
    DMat3::from_quat(DQuat::from_axis_angle(axis, angle))
}

/// R·diag(λ)·Rᵀ as rows.
fn with_spectrum(r: DMat3, lambda: [f64; 3]) -> [[f64; 3]; 3] {
    rows(r * DMat3::from_diagonal(DVec3::from_array(lambda)) * r.transpose())
}

fn permute(m: &[[f64; 3]; 3], p: [usize; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = m[p[r]][p[c]];
        }
    }
    out
}

const PERMUTATIONS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Random symmetric matrices over 12 orders of magnitude.
    #[test]
    fn random_matrices_decompose(
        vals in proptest::array::uniform6(-10.0f64..10.0),
        exponent in -6i32..=6,
    ) {
        let m = symmetric(vals, 10f64.powi(exponent));
        check_decomposition(&m, &symmetric_eigen3(m))?;
    }

    /// A scatter matrix (positive semi-definite) of a nearly flat point set: the smallest
    /// eigenvector is the plane normal.
    #[test]
    fn flat_scatter_gives_the_normal(
        axis in proptest::array::uniform3(-1.0f64..1.0),
        angle in 0.0f64..std::f64::consts::TAU,
        spread in proptest::array::uniform2(0.5f64..5.0),
        thickness in 0.0f64..1e-6,
    ) {
        let r = rotation(axis, angle);
        let m = with_spectrum(r, [spread[0], spread[1], thickness]);
        let e = symmetric_eigen3(m);
        check_decomposition(&m, &e)?;
        let (value, normal) = e.smallest();
        prop_assert!((value - thickness).abs() <= TOL * norm(&m));
        let truth = r * DVec3::Z;
        prop_assert!(normal.cross(truth).length() < 1e-9, "normal {normal} vs {truth}");
    }

    /// Repeated eigenvalues (a double and a triple one) and zero eigenvalues (rank 0, 1, 2).
    #[test]
    fn repeated_and_zero_eigenvalues(
        axis in proptest::array::uniform3(-1.0f64..1.0),
        angle in 0.0f64..std::f64::consts::TAU,
        a in -5.0f64..5.0,
        b in -5.0f64..5.0,
        pattern in 0usize..5,
    ) {
        let r = rotation(axis, angle);
        let lambda = match pattern {
            0 => [a, a, b],
            1 => [a, a, a],
            2 => [0.0, 0.0, b],
            3 => [0.0, a, b],
            _ => [0.0, 0.0, 0.0],
        };
        let m = with_spectrum(r, lambda);
        let e = symmetric_eigen3(m);
        check_decomposition(&m, &e)?;
        let mut sorted = lambda;
        sorted.sort_by(f64::total_cmp);
        let scale = norm(&m).max(1.0);
        for (got, want) in e.values.iter().zip(sorted) {
            prop_assert!((got - want).abs() <= TOL * scale, "{:?} vs {sorted:?}", e.values);
        }
    }

    /// Permuting the coordinates (P·A·Pᵀ) permutes the eigenvectors and leaves the eigenvalues
    /// and their order unchanged; for well-separated eigenvalues the vectors are P·v up to sign.
    #[test]
    fn output_order_is_independent_of_the_coordinate_order(
        axis in proptest::array::uniform3(-1.0f64..1.0),
        angle in 0.0f64..std::f64::consts::TAU,
        base in -5.0f64..5.0,
        gaps in proptest::array::uniform2(0.1f64..5.0),
        p in 0usize..6,
    ) {
        let lambda = [base, base + gaps[0], base + gaps[0] + gaps[1]];
        let m = with_spectrum(rotation(axis, angle), lambda);
        let perm = PERMUTATIONS[p];
        let pm = permute(&m, perm);
        let e = symmetric_eigen3(m);
        let ep = symmetric_eigen3(pm);
        check_decomposition(&pm, &ep)?;
        for i in 0..3 {
            prop_assert!((e.values[i] - ep.values[i]).abs() <= TOL * norm(&m).max(1.0));
            // (P·v)[r] = v[perm[r]].
            let v = e.vectors[i].to_array();
            let moved = DVec3::new(v[perm[0]], v[perm[1]], v[perm[2]]);
            prop_assert!(moved.cross(ep.vectors[i]).length() < 1e-10, "vector {i}");
        }
    }

    /// Scaling the matrix scales the eigenvalues and keeps the eigenvector lines.
    #[test]
    fn scaling_scales_the_values(
        vals in proptest::array::uniform6(-10.0f64..10.0),
        exponent in -20i32..=20,
    ) {
        let m = symmetric(vals, 1.0);
        // A power of two scales every IEEE operation exactly.
        let k = 2f64.powi(exponent);
        let e = symmetric_eigen3(m);
        let ek = symmetric_eigen3(symmetric(vals, k));
        for i in 0..3 {
            prop_assert_eq!(ek.values[i], e.values[i] * k);
            prop_assert_eq!(ek.vectors[i], e.vectors[i]);
        }
    }
}

/// The same inputs on several threads give bit-identical results (no hidden state).
#[test]
fn deterministic_across_threads() {
    let inputs: Vec<[[f64; 3]; 3]> = (0..200)
        .map(|i| {
            let x = i as f64;
            symmetric(
                [
                    (x * 0.37).sin(),
                    (x * 1.1).cos() * 1e-3,
                    x.sqrt(),
                    -x * 0.01,
                    (x * 7.0).sin() * 1e-9,
                    1.0,
                ],
                1.0 + x,
            )
        })
        .collect();
    let reference: Vec<SymmetricEigen3> = inputs.iter().map(|&m| symmetric_eigen3(m)).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|t| {
                let inputs = &inputs;
                scope.spawn(move || {
                    // Each thread walks the inputs in its own order.
                    let mut out = vec![None; inputs.len()];
                    for k in 0..inputs.len() {
                        let i = (k * [1, 3, 7, 9][t] + t) % inputs.len();
                        out[i] = Some(symmetric_eigen3(inputs[i]));
                    }
                    out
                })
            })
            .collect();
        for h in handles {
            let out = h.join().unwrap();
            for (got, want) in out.iter().zip(&reference) {
                let got = got.unwrap();
                for i in 0..3 {
                    assert_eq!(got.values[i].to_bits(), want.values[i].to_bits());
                    assert_eq!(
                        got.vectors[i].to_array().map(f64::to_bits),
                        want.vectors[i].to_array().map(f64::to_bits)
                    );
                }
            }
        }
    });
}
