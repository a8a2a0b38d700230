//! Geometry of the paper: Householder rotations (§II-C), reachability ellipses (§III),
//! point-to-ellipse projection (Eberly), convex polygons and zones, and the exact focal-sum
//! distance of `docs/paper-errata.md`.
//!
//! Everything is computed in 3-D; a 2-D problem is embedded in the `z = 0` plane as in the
//! paper (§IV-A, the map `P = [I 0]`). Since every rotation used here maps that plane onto itself,
//! 2-D inputs give 2-D outputs exactly (zero `z`).

pub mod box_index;
pub mod decompose;
pub mod ellipse;
pub mod focal;
pub mod householder;
pub mod polygon;
pub mod visibility;
pub mod zone;

pub use ellipse::{EllipseProjection, ReachabilityEllipse};
pub use householder::HouseholderRotation;
pub use polygon::ConvexPolygon;
pub use zone::Zone;

/// A point or vector in the (embedded) 3-D workspace.
pub type Vec3 = nalgebra::Vector3<f64>;
/// A 3×3 matrix.
pub type Mat3 = nalgebra::Matrix3<f64>;
/// The Jacobian of a 3-vector with respect to the two foci `[x1; x2]` (3 × 6).
pub type FociJacobian = nalgebra::SMatrix<f64, 3, 6>;
/// The gradient of a scalar with respect to the two foci `[x1; x2]` (1 × 6).
pub type FociGradient = nalgebra::SMatrix<f64, 1, 6>;

/// The cross-product matrix `[v]×` of (11): `[v]× w = v × w`.
pub fn cross_matrix(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A unit direction of the 6-dimensional foci space, as the pair `(ẋ1, ẋ2)`.
pub(crate) fn foci_direction(k: usize) -> (Vec3, Vec3) {
    let mut d1 = Vec3::zeros();
    let mut d2 = Vec3::zeros();
    if k < 3 {
        d1[k] = 1.0;
    } else {
        d2[k - 3] = 1.0;
    }
    (d1, d2)
}
