//! Convex-region-ellipse constraint, §IV-D.

use super::segment::{piece_in_canonical, residual_of_piece, segment_residual};
use super::ReachabilityResidual;
use crate::geometry::{ConvexPolygon, ReachabilityEllipse};

/// One segment residual per edge (counter-clockwise order). The foci-outside part of §IV-D is
/// the obstacle constraint C2 applied to the two foci (in the optimizer,
/// [`crate::constraints::region`]).
pub fn polygon_residuals(
    e: &ReachabilityEllipse,
    poly: &ConvexPolygon,
) -> Vec<ReachabilityResidual> {
    // the vertices in the canonical frame and Q once for all edges
    let q = e.q_inverse().map(|v| 1.0 / v);
    let canonical: Vec<_> = poly.vertices().iter().map(|v| e.to_canonical(v)).collect();
    let n = canonical.len();
    poly.edges()
        .enumerate()
        .map(|(i, (a, b))| {
            residual_of_piece(
                e,
                &a,
                &b,
                piece_in_canonical(&q, &canonical[i], &canonical[(i + 1) % n]),
            )
        })
        .collect()
}

/// §IV-D: a convex polygon is clear of the ellipse iff every edge is clear and both foci are
/// outside it (an ellipse strictly inside the polygon touches no edge).
pub fn polygon_clear(e: &ReachabilityEllipse, poly: &ConvexPolygon) -> bool {
    !poly.contains(&e.x1)
        && !poly.contains(&e.x2)
        && poly
            .edges()
            .all(|(a, b)| segment_residual(e, &a, &b).is_zero())
}
