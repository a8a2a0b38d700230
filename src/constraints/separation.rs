//! `[motion] separation`: two agents at least `d` apart at a step.

use super::{Constraint, ConstraintMap, ConstraintSet, PointRef};
use crate::geometry::Vec3;

/// `D = x_{a,j} − x_{b,j}` (3 rows; the third is 0 in 2-D): the relative position of two agents
/// at one step.
pub struct AgentDifference {
    /// The points `x_{a,j}`, `x_{b,j}`.
    pub points: [PointRef; 2],
}

impl ConstraintMap for AgentDifference {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let d = pts[0] - pts[1];
        let cols = 2 * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..3 {
            value[k] = if k < dim { d[k] } else { 0.0 };
            if k < dim {
                jac[k * cols + k] = 1.0;
                jac[k * cols + dim + k] = -1.0;
            }
        }
    }
}

/// ζ = `{v : |v| ≥ r}`, the outside of the open ball of radius `r` about the origin (nonconvex).
///
/// Projection: `Π(v) = v` when `|v| ≥ r`, else `r v / |v|`, the nearest point of the sphere.
/// Degenerate: at `v = 0` every point of the sphere is nearest; the projection takes `r u`
/// with `u` the last direction it saw (initially the agents' relative direction at the
/// initial guess, or the x axis when they coincide), so it is deterministic and stays in the
/// plane in 2-D.
#[derive(Clone, Debug)]
pub struct OutsideBall {
    /// The radius projected onto (the separation, slightly tightened).
    pub radius: f64,
    /// The radius the violation is measured against (the separation).
    pub exact: f64,
    direction: Vec3,
}

impl OutsideBall {
    /// The set for radius `radius` (violation against `exact ≤ radius`), its fallback direction
    /// that of `at` (any nonzero vector; the x axis when zero).
    pub fn new(radius: f64, exact: f64, at: &Vec3) -> Self {
        let n = at.norm();
        Self {
            radius,
            exact,
            direction: if n > 0.0 { at / n } else { Vec3::x() },
        }
    }
}

/// The nearest point of `{v : |v| ≥ r}` to `v` (see [`OutsideBall`]; `fallback` a unit vector
/// used at `v = 0`).
pub fn project_outside_ball(v: &Vec3, r: f64, fallback: &Vec3) -> Vec3 {
    let n = v.norm();
    if n >= r {
        *v
    } else if n == 0.0 {
        fallback * r
    } else {
        v * (r / n)
    }
}

impl ConstraintSet for OutsideBall {
    fn project(&mut self, v: &mut [f64]) {
        let p = Vec3::new(v[0], v[1], v[2]);
        let n = p.norm();
        if n > 0.0 {
            self.direction = p / n;
        }
        let q = project_outside_ball(&p, self.radius, &self.direction);
        v.copy_from_slice(q.as_slice());
    }
    fn violation(&self, v: &[f64]) -> f64 {
        (self.exact - Vec3::new(v[0], v[1], v[2]).norm()).max(0.0)
    }
    fn is_convex(&self) -> bool {
        false
    }
}

/// Agents `points[0].agent` and `points[1].agent` at least `separation` apart at their step
/// (projected onto `1.001 ×` that, so a converged plan passes the exact check), the fallback
/// direction that of `at` (their relative position at the initial guess).
pub fn separation(points: [PointRef; 2], separation: f64, at: &Vec3, label: String) -> Constraint {
    Constraint::new(
        AgentDifference { points },
        OutsideBall::new(separation * 1.001, separation, at),
        label,
    )
}
