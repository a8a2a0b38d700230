//! C1: velocity limits. ADMM: `D = x_{j+1} − x_j` in the ball of radius `vmax dt (1 − 1e-4)`;
//! the refinement: the same ball as a second-order cone row; the exact violation: the step's
//! length beyond that radius.

use super::{
    sets::{Ball, TightenedSet},
    Constraint, ConstraintMap, PointRef,
};
use crate::geometry::Vec3;
use crate::solve::problem::{Problem, Tightened};
use crate::solve::socp::linearization::{DistanceRow, Linearization};
use crate::solve::socp::Socp;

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

/// ADMM's C1 of agent `a` from step `j` to `j + 1`; `None` when both points are constants.
pub(crate) fn admm_constraint(problem: &Problem, a: usize, j: usize) -> Option<Constraint> {
    let s = problem.scenario;
    let agent = &s.agents[a];
    let limit = agent.vmax * s.dt;
    let pts = [
        PointRef { agent: a, step: j },
        PointRef {
            agent: a,
            step: j + 1,
        },
    ];
    if pts.iter().all(|p| problem.points.column(*p).is_none()) {
        return None;
    }
    Some(velocity_limit(
        pts,
        limit,
        Tightened::step_length(limit),
        format!("velocity {} step {}-{}", agent.name, j, j + 1),
    ))
}

/// The refinement's rows: `|x_{j+1} − x_j| ≤ vmax dt (1 − 1e-4)` per step with a free end.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp) {
    for a in 0..lin.s().agents.len() {
        let limit = lin.problem.step_limit(a);
        for j in 0..lin.s().steps {
            let (p, q) = (
                PointRef {
                    agent: a,
                    step: j + 1,
                },
                PointRef { agent: a, step: j },
            );
            if lin.free(p) || lin.free(q) {
                lin.distance_cone(socp, p, Ok(q), limit, DistanceRow::Speed);
            }
        }
    }
}

/// The exact violation of the step from `p` to `q` of agent `a`: its length beyond
/// `vmax dt (1 − 1e-4)`.
pub(crate) fn violation(problem: &Problem, a: usize, p: &Vec3, q: &Vec3) -> f64 {
    (q - p).norm() - problem.step_limit(a)
}
