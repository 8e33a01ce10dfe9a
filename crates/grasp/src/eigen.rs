//! Smallest eigenvector of a symmetric 3×3 matrix by cyclic Jacobi rotations (deterministic,
//! no branches on thread state; converges to machine precision in a handful of sweeps).

use glam::DVec3;

/// Eigenvector of the smallest eigenvalue of the symmetric matrix `a` (row-major), unit length,
/// and the eigenvalues sorted ascending.
pub(crate) fn smallest_eigenvector(a: [[f64; 3]; 3]) -> (DVec3, [f64; 3]) {
    let mut m = a;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = m[0][1].powi(2) + m[0][2].powi(2) + m[1][2].powi(2);
        let scale = m[0][0].powi(2) + m[1][1].powi(2) + m[2][2].powi(2);
        if off <= 1e-30 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if m[p][q] == 0.0 {
                continue;
            }
            let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // m ← Jᵀ m J with the rotation J in the (p, q) plane.
            for row in &mut m {
                let (mkp, mkq) = (row[p], row[q]);
                row[p] = c * mkp - s * mkq;
                row[q] = s * mkp + c * mkq;
            }
            let (row_p, row_q) = (m[p], m[q]);
            for k in 0..3 {
                m[p][k] = c * row_p[k] - s * row_q[k];
                m[q][k] = s * row_p[k] + c * row_q[k];
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| m[i][i].total_cmp(&m[j][j]));
    let i = order[0];
    let vec = DVec3::new(v[0][i], v[1][i], v[2][i]).normalize_or_zero();
    (
        vec,
        [
            m[order[0]][order[0]],
            m[order[1]][order[1]],
            m[order[2]][order[2]],
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_and_rotated_matrices() {
        let (v, e) = smallest_eigenvector([[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]);
        assert!((v.y.abs() - 1.0).abs() < 1e-12);
        assert_eq!(e, [1.0, 2.0, 3.0]);
        // Covariance of a plane with normal n: I − n nᵀ has eigenvalue 0 along n.
        let n = DVec3::new(1.0, 2.0, 2.0) / 3.0;
        let a = [
            [1.0 - n.x * n.x, -n.x * n.y, -n.x * n.z],
            [-n.y * n.x, 1.0 - n.y * n.y, -n.y * n.z],
            [-n.z * n.x, -n.z * n.y, 1.0 - n.z * n.z],
        ];
        let (v, e) = smallest_eigenvector(a);
        assert!((v.dot(n).abs() - 1.0).abs() < 1e-10, "{v}");
        assert!(e[0].abs() < 1e-12);
    }
}
