//! A small, robust eigen solver for symmetric 3×3 matrices (cyclic Jacobi).
//!
//! Jacobi rotations are unconditionally stable for symmetric matrices and, with a fixed sweep order,
//! bit-for-bit deterministic — which closed-form (trigonometric) solutions are not near repeated
//! eigenvalues, where they lose the eigenvectors.

use glam::DVec3;

/// Eigen decomposition of a symmetric 3×3 matrix, eigenvalues in ascending order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SymmetricEigen3 {
    /// Eigenvalues, ascending.
    pub values: [f64; 3],
    /// Unit eigenvectors; `vectors[i]` belongs to `values[i]`.
    pub vectors: [DVec3; 3],
}

/// Largest number of Jacobi sweeps; 3×3 matrices converge quadratically in 4–6 sweeps.
const MAX_SWEEPS: usize = 32;

/// Decomposes the symmetric matrix given by its rows `m` (only the upper triangle is read).
pub(crate) fn symmetric_eigen3(m: [[f64; 3]; 3]) -> SymmetricEigen3 {
    // Work on a symmetrised copy so a slightly asymmetric input cannot bias the result.
    let mut a = [
        [m[0][0], m[0][1], m[0][2]],
        [m[0][1], m[1][1], m[1][2]],
        [m[0][2], m[1][2], m[2][2]],
    ];
    // Columns of `v` are the eigenvectors.
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    for _ in 0..MAX_SWEEPS {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= f64::EPSILON * f64::EPSILON * diag || off == 0.0 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            rotate(&mut a, &mut v, p, q);
        }
    }

    let mut order = [0usize, 1, 2];
    // Total order on f64 keeps the sort deterministic even for NaN input.
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let column = |c: usize| DVec3::new(v[0][c], v[1][c], v[2][c]);
    SymmetricEigen3 {
        values: order.map(|i| a[i][i]),
        vectors: order.map(column),
    }
}

/// One Jacobi rotation annihilating `a[p][q]` (p < q, both < 3).
fn rotate(a: &mut [[f64; 3]; 3], v: &mut [[f64; 3]; 3], p: usize, q: usize) {
    let apq = a[p][q];
    if apq == 0.0 {
        return;
    }
    // Numerically stable choice of the rotation angle (Numerical Recipes, Sec. 11.1).
    let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
    let t = if theta.is_finite() { t } else { 0.0 };
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    for row in a.iter_mut() {
        let akp = row[p];
        let akq = row[q];
        row[p] = c * akp - s * akq;
        row[q] = s * akp + c * akq;
    }
    // Rows p and q are both read and written: indices are clearer than split borrows.
    #[allow(clippy::needless_range_loop)]
    for k in 0..3 {
        let apk = a[p][k];
        let aqk = a[q][k];
        a[p][k] = c * apk - s * aqk;
        a[q][k] = s * apk + c * aqk;
    }
    for row in v.iter_mut() {
        let vkp = row[p];
        let vkq = row[q];
        row[p] = c * vkp - s * vkq;
        row[q] = s * vkp + c * vkq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn mul(m: &[[f64; 3]; 3], x: DVec3) -> DVec3 {
        DVec3::new(
            m[0][0] * x.x + m[0][1] * x.y + m[0][2] * x.z,
            m[1][0] * x.x + m[1][1] * x.y + m[1][2] * x.z,
            m[2][0] * x.x + m[2][1] * x.y + m[2][2] * x.z,
        )
    }

    #[test]
    fn diagonal_matrix_sorted() {
        let e = symmetric_eigen3([[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]);
        assert_eq!(e.values, [1.0, 2.0, 3.0]);
        assert_eq!(e.vectors[0].abs(), DVec3::Y);
        assert_eq!(e.vectors[2].abs(), DVec3::X);
    }

    #[test]
    fn repeated_eigenvalues_keep_orthonormal_vectors() {
        let e = symmetric_eigen3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1e-9]]);
        assert!((e.values[0] - 1e-9).abs() < 1e-20);
        assert!((e.vectors[0].z.abs() - 1.0).abs() < 1e-12);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn decomposition_reconstructs(vals in proptest::array::uniform6(-10.0f64..10.0)) {
            let m = [
                [vals[0], vals[1], vals[2]],
                [vals[1], vals[3], vals[4]],
                [vals[2], vals[4], vals[5]],
            ];
            let e = symmetric_eigen3(m);
            prop_assert!(e.values[0] <= e.values[1] && e.values[1] <= e.values[2]);
            for i in 0..3 {
                let x = e.vectors[i];
                prop_assert!((x.length() - 1.0).abs() < 1e-12);
                let residual = mul(&m, x) - e.values[i] * x;
                prop_assert!(residual.length() < 1e-10, "residual {}", residual.length());
                for j in (i + 1)..3 {
                    prop_assert!(x.dot(e.vectors[j]).abs() < 1e-10);
                }
            }
        }
    }
}
