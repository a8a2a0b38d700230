//! Point-ellipse constraint, §IV-A, eqs. (21)-(33).

use super::ReachabilityResidual;
use crate::geometry::{ReachabilityEllipse, Vec3};

/// `D_p(x) = π_pE(q) − q` if `q` is inside the ellipse, `0` otherwise (31); projected onto `{0}`
/// (32). `π_pE` is the nearest boundary point ([`ReachabilityEllipse::project`]); its Jacobian
/// is Proposition 3, derived by the implicit function theorem
/// ([`ReachabilityEllipse::projection_rate`]).
///
/// "Inside" uses the canonical quadric `q^Eᵀ Q q^E < 1` (the same test the projection uses, so `D`
/// is continuous: it tends to zero as `q` reaches the boundary). Degenerate cases are those of the
/// projection: the centre and the major axis are handled there.
pub fn point_residual(e: &ReachabilityEllipse, q: &Vec3) -> ReachabilityResidual {
    let qe = e.to_canonical(q);
    if e.canonical_level(&qe) >= 0.0 {
        return ReachabilityResidual::zero();
    }
    let proj = e.project(q);
    ReachabilityResidual {
        value: proj.point - q,
        jacobian: e.projection_jacobian(&proj, q),
    }
}
