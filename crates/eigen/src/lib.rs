//! Eigen decomposition of symmetric 3×3 matrices — the one solver of the workspace.
//!
//! Three stages need the eigenvectors of a 3×3 scatter or covariance matrix:
//!
//! * **gtd-plane** fits the regression plane of the cloud (thesis Sec. 2.5.2, Eq. 2-13/2-14): the
//!   plane normal n_T is the eigenvector of the smallest eigenvalue of the scatter matrix, and
//!   the eigenvalue ratios flag collinear clouds;
//! * **gtd-convex** estimates a normal per point by local PCA (thesis Sec. 3.2.6, Listing 3.2,
//!   docs/METHOD.md stage 8) before fitting the quadric of the curvature;
//! * **gtd-grasp** (method `gtd`) uses the smallest eigenvector of local neighbourhoods.
//!
//! [`symmetric_eigen3`] returns all three eigenvalues in ascending order with unit, mutually
//! orthogonal eigenvectors ([`SymmetricEigen3`]); [`SymmetricEigen3::smallest`] is the common
//! "normal of a point set" case.
//!
//! # Algorithm
//! Cyclic Jacobi rotations (Numerical Recipes, Sec. 11.1) with the fixed pivot order
//! (0,1), (0,2), (1,2), at most [`MAX_SWEEPS`] sweeps, stopping when the squared off-diagonal
//! norm is below ε²·(squared diagonal norm), ε = `f64::EPSILON`. Jacobi is chosen over the
//! closed-form (trigonometric) solution because
//!
//! * its eigenvectors stay accurate to machine precision relative to the largest eigenvalue,
//!   also for repeated eigenvalues (where the closed form loses the vectors) and for the
//!   near-zero smallest eigenvalue of a flat point set;
//! * it is a fixed sequence of IEEE operations with no data-dependent ordering beyond the
//!   final sort, so the result is **bit-for-bit deterministic** on every thread and machine
//!   (the crate has no parallelism and no global state).
//!
//! The sort uses `f64::total_cmp`, so NaN input cannot panic: it yields NaN values after at
//! most [`MAX_SWEEPS`] sweeps.
//!
//! Accuracy (checked by the property tests over matrices with entries spanning 12 orders of
//! magnitude): ‖A·vᵢ − λᵢ·vᵢ‖ ≤ 1e-12·‖A‖, |‖vᵢ‖ − 1| ≤ 1e-12, |vᵢ·vⱼ| ≤ 1e-12 for i ≠ j.
//!
//! # Example
//! ```rust
//! use glam::DVec3;
//! use gtd_eigen::symmetric_eigen3;
//!
//! // Scatter matrix of a point set spread along x and y, flat in z: normal ±z.
//! let e = symmetric_eigen3([[4.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 1e-6]]);
//! assert!(e.values[0] <= e.values[1] && e.values[1] <= e.values[2]);
//! let (smallest, normal) = e.smallest();
//! assert!((smallest - 1e-6).abs() < 1e-15);
//! assert!((normal.abs() - DVec3::Z).length() < 1e-12);
//! // Eigenvalues of the upper-left block: (7 ± √5) / 2.
//! assert!((e.values[2] - (7.0 + 5f64.sqrt()) / 2.0).abs() < 1e-12);
//! ```

use glam::DVec3;

/// Eigen decomposition of a symmetric 3×3 matrix, eigenvalues in ascending order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymmetricEigen3 {
    /// Eigenvalues, ascending (`values[0] ≤ values[1] ≤ values[2]`; NaN input gives NaN).
    pub values: [f64; 3],
    /// Unit eigenvectors, mutually orthogonal; `vectors[i]` belongs to `values[i]`. The sign of
    /// each vector is whatever the rotations produced (deterministic, but not normalised to a
    /// convention: callers that need one, e.g. "towards the sky", orient it themselves).
    pub vectors: [DVec3; 3],
}

impl SymmetricEigen3 {
    /// The smallest eigenvalue and its unit eigenvector (the normal of a point set whose
    /// scatter or covariance matrix was decomposed).
    pub fn smallest(&self) -> (f64, DVec3) {
        (self.values[0], self.vectors[0])
    }
}

/// Largest number of Jacobi sweeps; 3×3 matrices converge quadratically in 4–6 sweeps, so the
/// limit is reached only for non-finite input.
pub const MAX_SWEEPS: usize = 32;

/// Decomposes the symmetric matrix given by its rows `m`. Only the upper triangle
/// (`m[0][0..3]`, `m[1][1..3]`, `m[2][2]`) is read, so a caller may leave the lower one zero;
/// a slightly asymmetric input cannot bias the result.
///
/// See the [crate documentation](crate) for the algorithm and its accuracy.
pub fn symmetric_eigen3(m: [[f64; 3]; 3]) -> SymmetricEigen3 {
    // Work on a symmetrised copy of the upper triangle.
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

/// One Jacobi rotation annihilating `a[p][q]` (p < q, both < 3): A ← Jᵀ·A·J, V ← V·J.
fn rotate(a: &mut [[f64; 3]; 3], v: &mut [[f64; 3]; 3], p: usize, q: usize) {
    let apq = a[p][q];
    if apq == 0.0 {
        return;
    }
    // Numerically stable choice of the rotation angle (Numerical Recipes, Sec. 11.1): t is the
    // smaller root of t² + 2θt − 1 = 0, |angle| ≤ π/4. When θ² overflows (a[p][q] negligible
    // against the diagonal gap) t rounds to 0, i.e. no rotation; a non-finite θ (NaN input)
    // also skips the rotation.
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

    fn mul(m: &[[f64; 3]; 3], x: DVec3) -> DVec3 {
        DVec3::new(
            m[0][0] * x.x + m[0][1] * x.y + m[0][2] * x.z,
            m[1][0] * x.x + m[1][1] * x.y + m[1][2] * x.z,
            m[2][0] * x.x + m[2][1] * x.y + m[2][2] * x.z,
        )
    }

    #[test]
    fn diagonal_matrix_is_sorted_exactly() {
        let e = symmetric_eigen3([[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]);
        assert_eq!(e.values, [1.0, 2.0, 3.0]);
        assert_eq!(e.vectors, [DVec3::Y, DVec3::Z, DVec3::X]);
    }

    #[test]
    fn zero_matrix_gives_zero_values_and_the_identity() {
        let e = symmetric_eigen3([[0.0; 3]; 3]);
        assert_eq!(e.values, [0.0; 3]);
        assert_eq!(e.vectors, [DVec3::X, DVec3::Y, DVec3::Z]);
    }

    #[test]
    fn known_block_matrix() {
        // [[2,1],[1,2]] has eigenvalues 1 (vector (1,−1)/√2) and 3 (vector (1,1)/√2).
        let m = [[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]];
        let e = symmetric_eigen3(m);
        for (got, want) in e.values.iter().zip([1.0, 3.0, 5.0]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(e.vectors[0].dot(DVec3::new(h, -h, 0.0)).abs() > 1.0 - 1e-14);
        assert!(e.vectors[1].dot(DVec3::new(h, h, 0.0)).abs() > 1.0 - 1e-14);
        assert!((e.vectors[2].abs() - DVec3::Z).length() < 1e-14);
        for i in 0..3 {
            assert!((mul(&m, e.vectors[i]) - e.values[i] * e.vectors[i]).length() < 1e-14);
        }
    }

    #[test]
    fn only_the_upper_triangle_is_read() {
        let upper = [[4.0, 1.0, 2.0], [0.0, 3.0, 0.5], [0.0, 0.0, 1.0]];
        let mut garbage = upper;
        garbage[1][0] = 99.0;
        garbage[2][0] = -7.0;
        garbage[2][1] = f64::NAN;
        let full = [[4.0, 1.0, 2.0], [1.0, 3.0, 0.5], [2.0, 0.5, 1.0]];
        assert_eq!(symmetric_eigen3(upper), symmetric_eigen3(full));
        assert_eq!(symmetric_eigen3(garbage), symmetric_eigen3(full));
        let e = symmetric_eigen3(full);
        assert!((e.values.iter().sum::<f64>() - 8.0).abs() < 1e-13);
    }

    #[test]
    fn repeated_eigenvalue_keeps_orthonormal_vectors() {
        let e = symmetric_eigen3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1e-9]]);
        assert!((e.values[0] - 1e-9).abs() < 1e-20);
        assert!((e.vectors[0].z.abs() - 1.0).abs() < 1e-12);
        assert_eq!(e.values[1], 1.0);
        assert_eq!(e.values[2], 1.0);
    }

    #[test]
    fn diagonal_with_a_repeated_value() {
        let e = symmetric_eigen3([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]);
        assert_eq!(e.values, [1.0, 2.0, 2.0]);
        assert_eq!(e.vectors, [DVec3::Y, DVec3::X, DVec3::Z]);
    }

    #[test]
    fn smallest_is_the_first_pair() {
        let e = symmetric_eigen3([[5.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, 0.5]]);
        assert_eq!(e.smallest(), (-2.0, DVec3::Y));
    }

    #[test]
    fn non_finite_input_terminates_without_panic() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = symmetric_eigen3([[1.0, bad, 0.0], [0.0, 2.0, 0.3], [0.0, 0.0, 3.0]]);
            assert!(e.values.iter().any(|v| !v.is_finite()), "{bad}: {e:?}");
        }
    }
}
