//! C4: co-observations with time windows. ADMM: the stacked differences of the two agents'
//! window points, some block in the observation ball (one block chosen), or in the split form
//! the stacked points themselves, some pair within the radius ([`CoObservationForm`]); the
//! refinement: the
//! chosen step's difference within the tightened radius (a cone with a slack); the exact
//! violation: its length beyond that.

use super::{
    sets::{WindowedBalls, WindowedPairBalls},
    waypoint::StackedPositions,
    Constraint, ConstraintMap, PointRef, Realizes, WindowChoice,
};
use crate::geometry::Vec3;
use crate::scenario::Scenario;
use crate::solve::choices::Choices;
use crate::solve::problem::Problem;
use crate::solve::socp::linearization::{DistanceRow, Linearization};
use crate::solve::socp::Socp;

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

/// How ADMM writes a co-observation: on the agents' difference, or on their points.
///
/// The two are the same constraint. `Difference` (`D = x_a − x_b`, ζ a ball) has Jacobian rows
/// that touch both agents, so the x-update's normal matrix couples them. `Split`
/// (`D = (x_a, x_b)`, [`StackedPositions`] of the interleaved points, ζ the pair ball of [`super::sets::project_onto_pair_ball`]) has rows of
/// one agent each: with no separation constraint the normal matrix is block diagonal, one
/// block per agent, and the x-update solves the blocks apart (in parallel). This is the
/// consensus split of the per-agent decomposition: the z-update's pair is the shared window
/// variable both agents are pulled to, and only the window points cross between blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CoObservationForm {
    /// `D = [x_aj − x_bj]`, ζ a union of balls about the origin.
    #[default]
    Difference,
    /// `D = [x_aj; x_bj]`, ζ a union of pair balls.
    Split,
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
    /// The constraint, in the form `form`.
    pub fn constraint(self, label: String, form: CoObservationForm) -> Constraint {
        let first = self.points.first().map_or(0, |p| p.step);
        let constraint = match form {
            CoObservationForm::Difference => Constraint::new(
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
            ),
            CoObservationForm::Split => Constraint::new(
                // the points themselves, `a_j0, b_j0, a_j1, b_j1, …` (6 rows per step)
                StackedPositions {
                    points: self.points,
                },
                WindowedPairBalls {
                    radius: self.radius,
                    tightened: self.tightened,
                    choice: self.choice,
                },
                label,
            ),
        };
        constraint.realizing(
            Realizes::CoObservation {
                index: self.schedule,
            },
            first,
        )
    }
}

/// ADMM's C4: each scheduled co-observation at a step of its window, the initial step
/// `start`'s when given and in the window, else the window's step where the two agents are
/// nearest at `positions`; each in the form `form`.
pub(crate) fn admm_constraints(
    problem: &Problem,
    positions: &[Vec3],
    start: Option<&[usize]>,
    form: CoObservationForm,
    out: &mut Vec<Constraint>,
) {
    let s = problem.scenario;
    let n = s.steps + 1;
    for (i, c) in s.schedule.iter().enumerate() {
        let mut pts = Vec::new();
        for step in c.steps.0..=c.steps.1 {
            pts.push(PointRef {
                agent: c.agents[0],
                step,
            });
            pts.push(PointRef {
                agent: c.agents[1],
                step,
            });
        }
        let diffs: Vec<Vec3> = (0..pts.len() / 2)
            .map(|b| {
                positions[pts[2 * b].agent * n + pts[2 * b].step]
                    - positions[pts[2 * b + 1].agent * n + pts[2 * b + 1].step]
            })
            .collect();
        let chosen = super::given_block(start.map(|st| st[i]), c.steps)
            .unwrap_or_else(|| super::nearest_block(&diffs, &|b| diffs[b].norm()));
        let r = s.observation_radius;
        let observation = CoObservation {
            schedule: i,
            points: pts,
            radius: r,
            tightened: problem.limits.observation_radius,
            choice: WindowChoice::new(chosen, super::hysteresis(r)),
        };
        let label = format!(
            "schedule[{i}] {} & {}",
            s.agents[c.agents[0]].name, s.agents[c.agents[1]].name
        );
        out.push(observation.constraint(label, form));
    }
}

/// The refinement's rows: `|x_a − x_b| ≤ max(r − m, r / 2) + σ` at each co-observation's
/// chosen step.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp, ch: &Choices) {
    for (c, &step) in lin.s().schedule.iter().zip(&ch.schedule) {
        let p = PointRef {
            agent: c.agents[0],
            step,
        };
        let q = PointRef {
            agent: c.agents[1],
            step,
        };
        if lin.free(p) || lin.free(q) {
            let limit = lin.problem.limits.observation_radius;
            lin.distance_cone(socp, p, Ok(q), limit, DistanceRow::in_window(c.steps));
        }
    }
}

/// The exact violations of the co-observations at `x` under `ch`: `f(agents, e)` per entry,
/// `e` the distance at its chosen step beyond the tightened radius.
pub(crate) fn violations(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    f: &mut impl FnMut(&[usize], f64),
) {
    let s: &Scenario = problem.scenario;
    let n = s.steps + 1;
    for (c, &j) in s.schedule.iter().zip(&ch.schedule) {
        let [a, b] = c.agents;
        let e = (x[a * n + j] - x[b * n + j]).norm() - problem.limits.observation_radius;
        f(&c.agents, e);
    }
}
