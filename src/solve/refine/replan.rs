//! Local re-plans: the window steps a warm start from an old plan keeps, which agents it has
//! to move, and what the agents that stay put break (which no round can mend).

use crate::geometry::Vec3;
use crate::solve::choices::{Choices, ObservationIndex};
use crate::solve::constraints::{for_each_violation, reachability::focal_shortfall};
use crate::solve::problem::Problem;

/// The largest violation at `x` of a constraint that involves none of the `moving` agents.
pub(super) fn fixed_violation(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    reachability: bool,
    moving: &[bool],
) -> f64 {
    let mut max = 0.0_f64;
    for_each_violation(problem, x, ch, reachability, |agents, e| {
        if !agents.iter().any(|&a| moving[a]) {
            max = max.max(e);
        }
    });
    max
}

/// The agents a re-plan from `x` has to move: every agent in `touched` (e.g. those whose start
/// or goal moved) or with a constraint `x` breaks (by more than `tol`; both agents of a
/// co-observation or a separation), and their partners in the schedule (a moved meeting moves
/// both). All false when nothing is touched and `x` meets every constraint.
pub fn agents_to_replan(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    reachability: bool,
    tol: f64,
    touched: Vec<bool>,
) -> Vec<bool> {
    let mut broken = touched;
    for_each_violation(problem, x, ch, reachability, |agents, e| {
        if e > tol {
            for &a in agents {
                broken[a] = true;
            }
        }
    });
    let mut moving = broken.clone();
    for c in &problem.scenario.schedule {
        let [a, b] = c.agents;
        if broken[a] || broken[b] {
            (moving[a], moving[b]) = (true, true);
        }
    }
    moving
}

/// The reachability shortfall of agent `a`'s intervals at `x` under `ch`: the sum over its
/// intervals and the zones of [`focal_shortfall`] where positive (zero: every interval is
/// clear).
#[cfg(test)]
pub(crate) fn reachability_shortfall(problem: &Problem, x: &[Vec3], ch: &Choices, a: usize) -> f64 {
    IntervalShortfalls::default().of_agent(
        problem,
        x,
        &crate::solve::choices::observation_steps(problem.scenario, ch, a),
        a,
    )
}

/// The shortfall of each interval `(agent, from, to)` at one point, computed once: a warm start
/// tries every step of every window, and each try changes at most two intervals of each of its
/// agents (with hundreds of intervals and zones per agent, recomputing them all took minutes on
/// a warehouse of 100 robots). The sums are taken interval by interval in order, as without the
/// cache, so the result is the same to the bit.
#[derive(Default)]
struct IntervalShortfalls {
    known: std::collections::HashMap<(usize, usize, usize), f64>,
}

impl IntervalShortfalls {
    /// The reachability shortfall of agent `a` (the sum over its intervals and the zones of
    /// [`focal_shortfall`] where positive) with the observation steps `steps`.
    fn of_agent(&mut self, problem: &Problem, x: &[Vec3], steps: &[usize], a: usize) -> f64 {
        let s = problem.scenario;
        steps
            .windows(2)
            .map(|w| {
                *self.known.entry((a, w[0], w[1])).or_insert_with(|| {
                    s.forbidden
                        .iter()
                        .map(|z| focal_shortfall(problem, x, a, (w[0], w[1]), &z.zone).max(0.0))
                        .sum::<f64>()
                })
            })
            .sum()
    }
}

/// Window steps for a warm start from `x` (a plan for a slightly different scenario): from
/// `ch` (each window's nearest step), every co-observation whose agents have an interval `x`
/// does not clear moves to the step of its window, among those where `x` meets it (to `tol`), that
/// lowers the two agents' reachability shortfall most (two passes, entries in order). A plan
/// that was secure under other window steps gets them back, so a re-plan moves only the
/// agents the change touches.
pub fn warm_choices(problem: &Problem, x: &[Vec3], mut ch: Choices, tol: f64) -> Choices {
    let s = problem.scenario;
    let n = s.steps + 1;
    let limit = problem.limits.observation_radius + tol;
    let mut known = IntervalShortfalls::default();
    let index = ObservationIndex::new(s, &ch);
    let mut shortfall: Vec<f64> = (0..s.agents.len())
        .map(|a| known.of_agent(problem, x, &index.steps(s, &ch, a), a))
        .collect();
    for _pass in 0..2 {
        for (i, c) in s.schedule.iter().enumerate() {
            let [a, b] = c.agents;
            if shortfall[a] + shortfall[b] <= 0.0 {
                continue;
            }
            let (mut best, mut best_steps) = (shortfall[a] + shortfall[b], ch.schedule[i]);
            let mut best_pair = (shortfall[a], shortfall[b]);
            for step in c.steps.0..=c.steps.1 {
                if step == best_steps || (x[a * n + step] - x[b * n + step]).norm() > limit {
                    continue;
                }
                let old = std::mem::replace(&mut ch.schedule[i], step);
                let pair = (
                    known.of_agent(problem, x, &index.steps(s, &ch, a), a),
                    known.of_agent(problem, x, &index.steps(s, &ch, b), b),
                );
                ch.schedule[i] = old;
                if pair.0 + pair.1 < best {
                    (best, best_steps, best_pair) = (pair.0 + pair.1, step, pair);
                }
            }
            ch.schedule[i] = best_steps;
            (shortfall[a], shortfall[b]) = best_pair;
        }
    }
    ch
}
