//! Line-segment-ellipse constraint, §IV-C, eqs. (63)-(66).

use super::{plane::plane_residual, point::point_residual, ReachabilityResidual};
use crate::geometry::{ReachabilityEllipse, Vec3};

/// Where the segment's point of least quadric value lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentPiece {
    /// The endpoint `p1`.
    Start,
    /// The endpoint `p2`.
    End,
    /// Strictly inside the segment: the line's tangent interpolation point `p_L`.
    Interior,
}

/// The segment map (64) for the segment `[p1, p2]` in the plane (2-D).
///
/// `p_L` of (49) minimizes the quadric `pᵀQp` over the segment's line, so the segment meets the
/// ellipse iff `p_L` *clamped to the segment* is inside it (docs/paper-errata.md item 8: exact, not a
/// heuristic; `pᵀQp` is convex along the line). Hence
/// `D_seg = D_p(p1)` if `p_L` falls before `p1`, `D_p(p2)` if beyond `p2`, and the line's plane
/// map otherwise. The paper's (64) pairs the conditions with the wrong endpoints
/// (`(p1 − p2)ᵀ(p_L − p2) < 0` means `p_L` is beyond `p2`, where the paper uses `D(p1)`).
///
/// The clamp is computed in the canonical frame, `t* = −p̃1ᵀ Q e / eᵀ Q e`, `e = p̃2 − p̃1`, which
/// equals (49) for the line and is defined for a segment in any dimension. The line's normal is the
/// in-plane perpendicular of `p2 − p1`. Degenerate: a zero-length segment is a point.
pub fn segment_residual(e: &ReachabilityEllipse, p1: &Vec3, p2: &Vec3) -> ReachabilityResidual {
    residual_of_piece(e, p1, p2, segment_piece(e, p1, p2))
}

/// Which piece of the segment is nearest the ellipse in its own metric (the case split of (64)).
pub fn segment_piece(e: &ReachabilityEllipse, p1: &Vec3, p2: &Vec3) -> SegmentPiece {
    let q = e.q_inverse().map(|v| 1.0 / v);
    piece_in_canonical(&q, &e.to_canonical(p1), &e.to_canonical(p2))
}

/// The case split of (64) for canonical endpoints `a`, `b` and `q = diag(Q)`.
pub(crate) fn piece_in_canonical(q: &Vec3, a: &Vec3, b: &Vec3) -> SegmentPiece {
    let d = b - a;
    let den = d.dot(&q.component_mul(&d));
    if den <= 0.0 {
        return SegmentPiece::Start;
    }
    let t = -a.dot(&q.component_mul(&d)) / den;
    if t <= 0.0 {
        SegmentPiece::Start
    } else if t >= 1.0 {
        SegmentPiece::End
    } else {
        SegmentPiece::Interior
    }
}

/// The segment map for a known piece (see [`segment_residual`]).
pub(crate) fn residual_of_piece(
    e: &ReachabilityEllipse,
    p1: &Vec3,
    p2: &Vec3,
    piece: SegmentPiece,
) -> ReachabilityResidual {
    match piece {
        SegmentPiece::Start => point_residual(e, p1),
        SegmentPiece::End => point_residual(e, p2),
        SegmentPiece::Interior => {
            let dir = p2 - p1;
            let normal = Vec3::new(-dir.y, dir.x, 0.0);
            plane_residual(e, &normal, normal.dot(p1))
        }
    }
}
