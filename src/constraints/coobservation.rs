//! C4: co-observations with time windows.

use super::{sets::WindowedBalls, Constraint, ConstraintMap, PointRef, Realizes, WindowChoice};
use crate::geometry::Vec3;

/// Stacked `D = [x_{a,j} − x_{b,j}]_{j ∈ window}` (3 rows per step). Points are ordered
/// `a_j0, b_j0, a_j1, b_j1, …`.
pub struct StackedDifferences {
    /// The window's point pairs, interleaved.
    pub points: Vec<PointRef>,
}

impl ConstraintMap for StackedDifferences {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3 * self.points.len() / 2
    }
    fn depends(&self, row: usize, point: usize) -> bool {
        row / 3 == point / 2
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let cols = pts.len() * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for b in 0..pts.len() / 2 {
            let d = pts[2 * b] - pts[2 * b + 1];
            for k in 0..3 {
                value[3 * b + k] = d[k];
                if k < dim {
                    jac[(3 * b + k) * cols + 2 * b * dim + k] = 1.0;
                    jac[(3 * b + k) * cols + (2 * b + 1) * dim + k] = -1.0;
                }
            }
        }
    }
}

/// Co-observation `schedule` (index in the scenario's `[[schedule]]`) over a window:
/// `D` = [`StackedDifferences`] of `points`, ζ = [`WindowedBalls`] about the origin with the
/// observation radius `radius` (projected with `tightened`).
pub struct CoObservation {
    /// Index in the scenario's schedule.
    pub schedule: usize,
    /// The two agents' points over consecutive steps, interleaved.
    pub points: Vec<PointRef>,
    /// The observation radius.
    pub radius: f64,
    /// The radius projected onto.
    pub tightened: f64,
    /// The initial window choice.
    pub choice: WindowChoice,
}

impl CoObservation {
    /// The constraint.
    pub fn constraint(self, label: String) -> Constraint {
        let first = self.points.first().map_or(0, |p| p.step);
        Constraint::new(
            StackedDifferences {
                points: self.points,
            },
            WindowedBalls {
                centre: Vec3::zeros(),
                radius: self.radius,
                tightened: self.tightened,
                choice: self.choice,
            },
            label,
        )
        .realizing(
            Realizes::CoObservation {
                index: self.schedule,
            },
            first,
        )
    }
}
