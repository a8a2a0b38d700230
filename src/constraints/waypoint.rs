//! C3: waypoints with time windows.

use super::{sets::WindowedBalls, Constraint, ConstraintMap, PointRef, Realizes, WindowChoice};
use crate::geometry::Vec3;

/// Stacked `D = [x_j]_{j ∈ window}` (3 rows per step), one point per block. Also the map of
/// sensor observations ([`super::sensor`]).
pub struct StackedPositions {
    /// The points of the window, in step order.
    pub points: Vec<PointRef>,
}

impl ConstraintMap for StackedPositions {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3 * self.points.len()
    }
    fn depends(&self, row: usize, point: usize) -> bool {
        row / 3 == point
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let cols = pts.len() * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for (b, p) in pts.iter().enumerate() {
            for k in 0..3 {
                value[3 * b + k] = p[k];
                if k < dim {
                    jac[(3 * b + k) * cols + b * dim + k] = 1.0;
                }
            }
        }
    }
}

/// A visit of `position` within `radius` at some step of a window: `D = [x_j]_{j ∈ window}`,
/// ζ = [`WindowedBalls`] about `position` (projected with radius `tightened`). `points` are
/// consecutive steps of one agent.
pub struct WindowedVisit {
    /// The window's points, consecutive steps of one agent.
    pub points: Vec<PointRef>,
    /// The waypoint's (or sensor's) position.
    pub position: Vec3,
    /// The radius the plan must meet.
    pub radius: f64,
    /// The radius projected onto.
    pub tightened: f64,
    /// The initial window choice.
    pub choice: WindowChoice,
}

impl WindowedVisit {
    /// The constraint, realizing `what`.
    pub fn constraint(self, what: Realizes, label: String) -> Constraint {
        let first = self.points.first().map_or(0, |p| p.step);
        Constraint::new(
            StackedPositions {
                points: self.points,
            },
            WindowedBalls {
                centre: self.position,
                radius: self.radius,
                tightened: self.tightened,
                choice: self.choice,
            },
            label,
        )
        .realizing(what, first)
    }
}
