//! C3: waypoints with time windows. ADMM: the stacked window points, some block within the
//! radius (a union of balls, one block chosen); the refinement: the chosen step's point within
//! the radius tightened by the margin, `max(r − m, r / 2)` (a cone with a slack); the exact
//! violation: its distance beyond that.

use super::{sets::WindowedBalls, Constraint, ConstraintMap, PointRef, Realizes, WindowChoice};
use crate::geometry::Vec3;
use crate::solve::choices::Choices;
use crate::solve::problem::Problem;
use crate::solve::socp::linearization::{DistanceRow, Linearization};
use crate::solve::socp::Socp;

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

/// ADMM's C3: each waypoint at a step of its window, the initial step `start`'s when given
/// and in the window, else the window's step nearest the waypoint at `positions`.
pub(crate) fn admm_constraints(
    problem: &Problem,
    positions: &[Vec3],
    start: Option<&[usize]>,
    out: &mut Vec<Constraint>,
) {
    let s = problem.scenario;
    for (i, w) in s.waypoints.iter().enumerate() {
        let pts = super::window_points(w.agent, w.steps);
        let pos: Vec<Vec3> = pts
            .iter()
            .map(|p| positions[problem.points.index(*p)])
            .collect();
        let chosen = super::given_block(start.map(|st| st[i]), w.steps)
            .unwrap_or_else(|| super::nearest_block(&pos, &|b| (pos[b] - w.position).norm()));
        let visit = WindowedVisit {
            points: pts,
            position: w.position,
            radius: w.radius,
            tightened: problem.limits.waypoint_radius(w.radius),
            choice: WindowChoice::new(chosen, super::hysteresis(w.radius)),
        };
        out.push(visit.constraint(
            Realizes::Waypoint { index: i },
            format!("waypoints[{i}] {}", s.agents[w.agent].name),
        ));
    }
}

/// The refinement's rows: `|x_j − w| ≤ max(r_w − m, r_w / 2) + σ` at each waypoint's chosen
/// step.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp, ch: &Choices) {
    for (w, &step) in lin.s().waypoints.iter().zip(&ch.waypoints) {
        let p = PointRef {
            agent: w.agent,
            step,
        };
        if lin.free(p) {
            let limit = lin.problem.limits.waypoint_radius(w.radius);
            lin.distance_cone(
                socp,
                p,
                Err(w.position),
                limit,
                DistanceRow::in_window(w.steps),
            );
        }
    }
}

/// The exact violations of the waypoints at `x` under `ch`: `f(agent, e)` per waypoint, `e`
/// its chosen step's distance beyond the tightened radius.
pub(crate) fn violations(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    f: &mut impl FnMut(&[usize], f64),
) {
    let s = problem.scenario;
    let n = s.steps + 1;
    for (w, &j) in s.waypoints.iter().zip(&ch.waypoints) {
        let radius = problem.limits.waypoint_radius(w.radius);
        let e = (x[w.agent * n + j] - w.position).norm() - radius;
        f(&[w.agent], e);
    }
}
