//! C1: velocity limits.

use super::{
    sets::{Ball, TightenedSet},
    Constraint, ConstraintMap, PointRef,
};
use crate::geometry::Vec3;

/// `D = x_{j+1} − x_j` (3 rows; the unused third row is 0 in 2-D).
pub struct StepDifference {
    /// The points `x_j`, `x_{j+1}`.
    pub points: [PointRef; 2],
}

impl ConstraintMap for StepDifference {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let d = pts[1] - pts[0];
        let cols = 2 * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..3 {
            value[k] = if k < dim { d[k] } else { 0.0 };
            if k < dim {
                jac[k * cols + k] = -1.0;
                jac[k * cols + dim + k] = 1.0;
            }
        }
    }
}

/// C1 between `points`: `D = x_{j+1} − x_j`, ζ = the ball of radius `tightened` about the origin
/// (`vmax dt (1 − ε)`, ε a tiny tightening so that a converged plan passes the untightened
/// check), the violation measured against the ball of radius `limit = vmax dt`.
pub fn velocity_limit(
    points: [PointRef; 2],
    limit: f64,
    tightened: f64,
    label: String,
) -> Constraint {
    let ball = |radius| Ball {
        centre: Vec3::zeros(),
        radius,
    };
    Constraint::new(
        StepDifference { points },
        TightenedSet::new(ball(tightened), ball(limit)),
        label,
    )
}
