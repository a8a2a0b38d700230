//! Convex-region-ellipse constraint, §IV-D.

use super::segment::{piece_in_canonical, residual_of_piece, segment_residual};
use super::ReachabilityResidual;
use crate::geometry::{ConvexPolygon, ReachabilityEllipse};

/// One segment residual per edge (counter-clockwise order). The foci-outside part of §IV-D is
/// the obstacle constraint C2 applied to the two foci (in the optimizer,
/// [`crate::solve::constraints::obstacle`]).
pub fn polygon_residuals(
    e: &ReachabilityEllipse,
    poly: &ConvexPolygon,
) -> Vec<ReachabilityResidual> {
    let mut out = Vec::with_capacity(poly.vertices().len());
    for_each_polygon_residual(e, poly, |_, r| out.push(r));
    out
}

/// [`polygon_residuals`] without allocating: `f(i, residual of edge i)` for every edge.
pub fn for_each_polygon_residual(
    e: &ReachabilityEllipse,
    poly: &ConvexPolygon,
    mut f: impl FnMut(usize, ReachabilityResidual),
) {
    // Q once for all edges, each vertex into the canonical frame once
    let q = e.q_inverse().map(|v| 1.0 / v);
    let vertices = poly.vertices();
    let Some(first) = vertices.first() else {
        return;
    };
    let first = e.to_canonical(first);
    let mut from = first;
    for (i, (a, b)) in poly.edges().enumerate() {
        let to = match vertices.get(i + 1) {
            Some(v) => e.to_canonical(v),
            None => first,
        };
        f(
            i,
            residual_of_piece(e, &a, &b, piece_in_canonical(&q, &from, &to)),
        );
        from = to;
    }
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
