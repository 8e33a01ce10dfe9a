//! Ray-interval arithmetic shared by the analytic shapes.
//!
//! Every primitive solid is a union of convex pieces; the ray meets a convex piece in one
//! parameter interval `[enter, exit]`. Intersecting intervals clips a piece (e.g. a sphere by the
//! half-space `z ≥ 0`), and merging the intervals of the pieces gives the first surface crossing
//! of the union.

use glam::DVec3;

/// A closed parameter interval along a ray; `enter > exit` means empty. Bounds may be infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Interval {
    pub enter: f64,
    pub exit: f64,
}

impl Interval {
    pub const ALL: Interval = Interval {
        enter: f64::NEG_INFINITY,
        exit: f64::INFINITY,
    };
    pub const EMPTY: Interval = Interval {
        enter: f64::INFINITY,
        exit: f64::NEG_INFINITY,
    };

    pub fn is_empty(self) -> bool {
        // NaN bounds (degenerate input) also count as empty.
        self.enter.is_nan() || self.exit.is_nan() || self.enter > self.exit
    }

    pub fn intersect(self, other: Interval) -> Interval {
        Interval {
            enter: self.enter.max(other.enter),
            exit: self.exit.min(other.exit),
        }
    }
}

/// The set `{t : a t² + b t + c ≤ 0}`, which is empty, everything, one interval, or the
/// complement of an open interval (two rays).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum QuadricSet {
    /// One interval (possibly empty or unbounded).
    One(Interval),
    /// `(−∞, low] ∪ [high, ∞)`.
    TwoRays { low: f64, high: f64 },
}

/// Relative size below which the quadratic coefficient is treated as zero.
const DEGENERATE_QUADRATIC: f64 = 1e-14;

pub(crate) fn quadric_set(a: f64, b: f64, c: f64) -> QuadricSet {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale == 0.0 {
        return QuadricSet::One(Interval::ALL);
    }
    if a.abs() <= DEGENERATE_QUADRATIC * scale {
        // Linear: b t + c ≤ 0.
        return QuadricSet::One(if b > 0.0 {
            Interval {
                enter: f64::NEG_INFINITY,
                exit: -c / b,
            }
        } else if b < 0.0 {
            Interval {
                enter: -c / b,
                exit: f64::INFINITY,
            }
        } else if c <= 0.0 {
            Interval::ALL
        } else {
            Interval::EMPTY
        });
    }
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        // No real roots: the sign of a decides whether the quadratic is always ≤ 0.
        return QuadricSet::One(if a < 0.0 {
            Interval::ALL
        } else {
            Interval::EMPTY
        });
    }
    // Numerically stable roots (no cancellation between b and the square root).
    let sqrt_d = discriminant.sqrt();
    let q = -0.5 * (b + b.signum() * sqrt_d);
    let (mut r1, mut r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    if r1 > r2 {
        std::mem::swap(&mut r1, &mut r2);
    }
    if a > 0.0 {
        QuadricSet::One(Interval {
            enter: r1,
            exit: r2,
        })
    } else {
        QuadricSet::TwoRays { low: r1, high: r2 }
    }
}

/// The ray interval inside the half-space `normal · p ≤ offset`.
pub(crate) fn half_space(origin: DVec3, dir: DVec3, normal: DVec3, offset: f64) -> Interval {
    let along = normal.dot(dir);
    let distance = offset - normal.dot(origin);
    if along == 0.0 {
        return if distance >= 0.0 {
            Interval::ALL
        } else {
            Interval::EMPTY
        };
    }
    let t = distance / along;
    if along > 0.0 {
        Interval {
            enter: f64::NEG_INFINITY,
            exit: t,
        }
    } else {
        Interval {
            enter: t,
            exit: f64::INFINITY,
        }
    }
}

/// The ray interval inside the axis-aligned box `[min, max]` (slab method).
pub(crate) fn aabb(origin: DVec3, dir: DVec3, min: DVec3, max: DVec3) -> Interval {
    let mut interval = Interval::ALL;
    for axis in 0..3 {
        let (o, d, lo, hi) = (origin[axis], dir[axis], min[axis], max[axis]);
        if d == 0.0 {
            if o < lo || o > hi {
                return Interval::EMPTY;
            }
            continue;
        }
        let (mut t0, mut t1) = ((lo - o) / d, (hi - o) / d);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        interval = interval.intersect(Interval {
            enter: t0,
            exit: t1,
        });
    }
    interval
}

/// The ray interval inside the ball of `radius` around `centre`.
pub(crate) fn ball(origin: DVec3, dir: DVec3, centre: DVec3, radius: f64) -> Interval {
    let offset = origin - centre;
    match quadric_set(
        dir.length_squared(),
        2.0 * offset.dot(dir),
        offset.length_squared() - radius * radius,
    ) {
        QuadricSet::One(interval) => interval,
        // a = |dir|² > 0, so two rays cannot happen; treat defensively as empty.
        QuadricSet::TwoRays { .. } => Interval::EMPTY,
    }
}

/// First surface crossing at `t > 0` of the union of convex pieces given by their intervals:
/// the entry of the first merged interval that lies ahead, or its exit when the origin is inside.
pub(crate) fn first_crossing(pieces: &mut [Interval]) -> Option<f64> {
    pieces.sort_by(|a, b| a.enter.total_cmp(&b.enter));
    let mut merged: Option<Interval> = None;
    for piece in pieces.iter().copied().filter(|p| !p.is_empty()) {
        match merged {
            Some(current) if piece.enter <= current.exit => {
                merged = Some(Interval {
                    enter: current.enter,
                    exit: current.exit.max(piece.exit),
                });
            }
            Some(current) => {
                if let Some(t) = crossing_of(current) {
                    return Some(t);
                }
                merged = Some(piece);
            }
            None => merged = Some(piece),
        }
    }
    merged.and_then(crossing_of)
}

fn crossing_of(interval: Interval) -> Option<f64> {
    if interval.enter > 0.0 && interval.enter.is_finite() {
        Some(interval.enter)
    } else if interval.exit > 0.0 && interval.exit.is_finite() {
        Some(interval.exit)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadric_cases() {
        // (t − 1)(t − 3) ≤ 0 → [1, 3].
        assert_eq!(
            quadric_set(1.0, -4.0, 3.0),
            QuadricSet::One(Interval {
                enter: 1.0,
                exit: 3.0
            })
        );
        // −(t − 1)(t − 3) ≤ 0 → two rays.
        assert_eq!(
            quadric_set(-1.0, 4.0, -3.0),
            QuadricSet::TwoRays {
                low: 1.0,
                high: 3.0
            }
        );
        assert_eq!(quadric_set(1.0, 0.0, 1.0), QuadricSet::One(Interval::EMPTY));
        assert_eq!(quadric_set(0.0, 0.0, -1.0), QuadricSet::One(Interval::ALL));
    }

    #[test]
    fn union_crossing() {
        let mut pieces = [
            Interval {
                enter: 2.0,
                exit: 4.0,
            },
            Interval {
                enter: -1.0,
                exit: 3.0,
            },
            Interval {
                enter: 6.0,
                exit: 7.0,
            },
        ];
        // Origin inside the merged [−1, 4]: the first crossing is its exit.
        assert_eq!(first_crossing(&mut pieces), Some(4.0));
        let mut behind = [Interval {
            enter: -3.0,
            exit: -1.0,
        }];
        assert_eq!(first_crossing(&mut behind), None);
    }

    #[test]
    fn aabb_slab() {
        let i = aabb(
            DVec3::new(-5.0, 0.5, 0.5),
            DVec3::X,
            DVec3::ZERO,
            DVec3::ONE,
        );
        assert_eq!(
            i,
            Interval {
                enter: 5.0,
                exit: 6.0
            }
        );
        assert!(aabb(
            DVec3::new(-5.0, 2.0, 0.5),
            DVec3::X,
            DVec3::ZERO,
            DVec3::ONE
        )
        .is_empty());
    }
}
