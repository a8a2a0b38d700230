//! The paper's reachability constraint maps of §IV: each is a residual `D(x1, x2)` (zero iff the
//! ellipse is clear of the zone piece) with its Jacobian with respect to the foci, to be projected
//! onto `{0}` by ADMM (eqs. 32, 52-53, 65-66).
//!
//! | zone | map | file |
//! |---|---|---|
//! | point `q` | (31): `π_pE(q) − q` if `q ∈ E`, else 0 | [`point`] |
//! | plane `nᵀp = d` | (44)-(51), corrected: `H π_nE` | [`plane`] |
//! | segment `[p1, p2]` | (63)-(64): point map at the nearer end or plane map of its line | [`segment`] |
//! | convex polygon | §IV-D: every edge's segment map, and both foci outside | [`polygon`] |
//!
//! A halfspace zone `{nᵀp ≥ d}` is the plane map plus both foci outside (docs/paper-errata.md item 9). The
//! 3-D box has no map in the paper; under `formulation = "paper"` coplan uses the exact focal map
//! of [`crate::geometry::focal`] for it (see [`paper_clear`]).

pub mod plane;
pub mod point;
pub mod polygon;
pub mod segment;

use crate::geometry::{FociJacobian, ReachabilityEllipse, Vec3, Zone};

/// A residual `D(x1, x2)` and its Jacobian `∂D/∂[x1; x2]` (3 × 6; 2-D problems use the rows and
/// columns of `x` and `y`).
#[derive(Clone, Copy, Debug)]
pub struct ReachabilityResidual {
    /// The residual (zero iff the ellipse is clear of the zone piece).
    pub value: Vec3,
    /// Its Jacobian with respect to the foci.
    pub jacobian: FociJacobian,
}

impl ReachabilityResidual {
    /// The zero residual with a zero Jacobian.
    pub fn zero() -> Self {
        Self {
            value: Vec3::zeros(),
            jacobian: FociJacobian::zeros(),
        }
    }

    /// Whether the residual is zero (the piece is clear).
    pub fn is_zero(&self) -> bool {
        self.value == Vec3::zeros()
    }
}

/// Whether the ellipse is clear of the zone according to the paper's maps: every residual is zero
/// and, for halfspaces and polygons, both foci are outside the zone. 3-D boxes use the focal
/// test (the paper gives no map for them).
pub fn paper_clear(e: &ReachabilityEllipse, zone: &Zone) -> bool {
    match zone {
        Zone::Point(q) => point::point_residual(e, q).is_zero(),
        Zone::Halfspace { normal, offset } => {
            plane::plane_residual(e, normal, *offset).is_zero()
                && !zone.contains(&e.x1)
                && !zone.contains(&e.x2)
        }
        Zone::Polygon(poly) => polygon::polygon_clear(e, poly),
        Zone::Box { .. } => {
            crate::geometry::focal::min_focal_sum(zone, &e.x1, &e.x2).phi >= 2.0 * e.a
        }
    }
}
