//! Initial guesses: the obstacle-aware routes through the waypoints, the routes through a
//! meeting point for every co-observation, and the timed guess (one SOCP round that puts every
//! meeting, waypoint and sensor observation at its chosen step with its reachability intervals
//! clear).

use super::choices::Choices;
use super::refine::{refine, RefineSettings};
use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::scenario::Scenario;
use crate::solve::problem::Problem;

/// The default initial trajectories: for each agent, the shortest obstacle-avoiding route (2-D,
/// visibility graph around the obstacles grown by twice the margin; straight lines in 3-D) from
/// its start through its waypoints, each reached at the middle of its window, to its goal,
/// travelled at constant speed on each leg. Without waypoints or obstacles this is the straight
/// line at constant speed.
pub fn initial_guess(problem: &Problem) -> Vec<Vec3> {
    let s = problem.scenario;
    routes(s, problem.route_graph(), waypoint_targets(s))
}

/// Per agent, its waypoints reached at the middle of their windows.
fn waypoint_targets(s: &Scenario) -> Vec<Vec<(f64, Vec3)>> {
    (0..s.agents.len())
        .map(|a| {
            s.waypoints
                .iter()
                .filter(|w| w.agent == a)
                .map(|w| (0.5 * (w.window[0] + w.window[1]), w.position))
                .collect()
        })
        .collect()
}

/// [`initial_guess`] that also goes to every meeting of `ch`: each waypoint at its chosen step,
/// and for each co-observation whose agents are out of range at its chosen step on the plain
/// routes, both agents to the middle of the shortest obstacle-avoiding path between their two
/// positions there (and each scheduled sensor observation out of range to the sensor). The
/// plain routes keep every agent on its own side of an obstacle, so two agents that must meet
/// across a long obstacle get a start that already goes around it (the local optimizer cannot
/// find that detour itself).
pub fn meeting_guess(problem: &Problem, ch: &Choices) -> Vec<Vec3> {
    let s = problem.scenario;
    let graph = problem.route_graph();
    let plain = routes(s, graph, waypoint_targets(s));
    let n = s.steps + 1;
    let at = |a: usize, j: usize| plain[a * n + j];
    let mut targets: Vec<Vec<(f64, Vec3)>> = vec![Vec::new(); s.agents.len()];
    for (w, &j) in s.waypoints.iter().zip(&ch.waypoints) {
        targets[w.agent].push((j as f64 * s.dt, w.position));
    }
    for (c, &j) in s.schedule.iter().zip(&ch.schedule) {
        let [a, b] = c.agents;
        let (p, q) = (at(a, j), at(b, j));
        if (p - q).norm() <= s.observation_radius {
            continue;
        }
        let (path, len) = graph
            .and_then(|g| g.shortest_path(&p, &q))
            .unwrap_or_else(|| (vec![p, q], (q - p).norm()));
        let meeting = point_along(&path, 0.5 * len);
        targets[a].push((j as f64 * s.dt, meeting));
        targets[b].push((j as f64 * s.dt, meeting));
    }
    for o in &ch.sensors {
        let sensor = &s.sensors[o.sensor];
        if (at(o.agent, o.step) - sensor.position).norm() > sensor.radius {
            targets[o.agent].push((o.step as f64 * s.dt, sensor.position));
        }
    }
    routes(s, graph, targets)
}

/// Every agent's route from its start through its `targets` (time, point; sorted here, the
/// first of equal times kept) to its goal, each leg the shortest path around the obstacles at
/// constant speed.
fn routes(
    s: &Scenario,
    graph: Option<&crate::geometry::visibility::VisibilityGraph>,
    targets: Vec<Vec<(f64, Vec3)>>,
) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(s.agents.len() * (s.steps + 1));
    for (agent, mut own) in s.agents.iter().zip(targets) {
        own.sort_by(|x, y| x.0.total_cmp(&y.0));
        own.dedup_by(|x, y| x.0 == y.0);
        own.retain(|t| t.0 > 0.0 && t.0 < s.horizon);
        let mut stops: Vec<(f64, Vec3)> = vec![(0.0, agent.start)];
        stops.extend(own);
        stops.push((s.horizon, agent.goal));
        // one polyline per leg
        let legs: Vec<(f64, f64, Vec<Vec3>, f64)> = stops
            .windows(2)
            .map(|w| {
                let (path, len) = graph
                    .and_then(|g| g.shortest_path(&w[0].1, &w[1].1))
                    .unwrap_or_else(|| (vec![w[0].1, w[1].1], (w[1].1 - w[0].1).norm()));
                (w[0].0, w[1].0, path, len)
            })
            .collect();
        for j in 0..=s.steps {
            let t = j as f64 * s.dt;
            let leg = legs
                .iter()
                .find(|l| t <= l.1 + 1e-12)
                .unwrap_or(legs.last().expect("a leg"));
            let frac = if leg.1 > leg.0 {
                ((t - leg.0) / (leg.1 - leg.0)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            out.push(point_along(&leg.2, leg.3 * frac));
        }
    }
    out
}

/// The point at arc length `d` along a polyline.
fn point_along(path: &[Vec3], mut d: f64) -> Vec3 {
    for w in path.windows(2) {
        let l = (w[1] - w[0]).norm();
        if d <= l && l > 0.0 {
            return w[0] + (w[1] - w[0]) * (d / l);
        }
        d -= l;
    }
    *path.last().expect("non-empty")
}

/// The timed initial guess, and whether it is already the answer.
#[derive(Clone, Debug)]
pub enum TimedGuess {
    /// The round's result (its trajectories, objective, violation and certificate; the
    /// certificate is about the objective the round used: the run's when that one's model is
    /// exact, else the length objective).
    Refined(crate::solve::refine::Refined),
    /// The round could not run: the trajectories it started from.
    Unrefined(Vec<Vec3>),
}

impl TimedGuess {
    /// The trajectories (agent-major).
    pub fn into_positions(self) -> Vec<Vec3> {
        match self {
            TimedGuess::Refined(r) => r.positions,
            TimedGuess::Unrefined(x) => x,
        }
    }
}

/// An initial guess that respects the time structure: from `positions` (e.g. the obstacle-aware
/// straight routes), one SOCP round under the choices `ch`, with `objective` when its model is
/// exact (so that the round may certify the answer) and the length objective otherwise: every
/// meeting, waypoint and sensor observation at its chosen step, reachable at the agents'
/// speeds, and every reachability interval of `ch` clear of the zones (slack where that is
/// impossible). Without the reachability rows (before session 7) ADMM started from a point
/// that broke them by up to 0.4 m and, on a fleet of 100 robots × 400 steps, never got
/// feasible from it (529 iterations, about 100 s, before the second start).
pub fn timed_initial_guess(
    problem: &Problem,
    positions: &[Vec3],
    ch: &Choices,
    objective: &dyn Objective,
) -> TimedGuess {
    let s = problem.scenario;
    let length = crate::objective::length::SquaredLength {
        weight: 1.0,
        n_agents: s.agents.len(),
        steps: s.steps,
    };
    let objective = if objective.exact_quadratic_model() {
        objective
    } else {
        &length
    };
    let settings = RefineSettings {
        max_rounds: 1,
        rel_tol: 1e-3,
        trust_fraction: 1.0,
        reachability: true,
        ..Default::default()
    };
    // the start and goal exactly the scenario's (a route's last point is computed, and may be
    // an ulp off): the round's certificate is about the scenario's own endpoints
    let positions = &crate::solve::problem::with_endpoints(s, positions);
    match refine(problem, objective, positions, ch, &settings) {
        Ok(r) if r.max_slack.is_finite() => TimedGuess::Refined(r),
        _ => TimedGuess::Unrefined(positions.to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::solve::choices::balanced_choices;
    use crate::solve::refine::replan::reachability_shortfall;

    /// The timed initial guess clears the reachability intervals of the window steps it was
    /// built for (its SOCP carries their rows), on generated scenarios whose planted plans
    /// show that the steps allow it: ADMM then starts without a reachability violation.
    #[test]
    fn the_timed_guess_clears_its_reachability_intervals() {
        let (mut clear, mut total) = (0, 0);
        for family in [
            Family::Lanes,
            Family::Corridor,
            Family::Patrol,
            Family::Passage,
        ] {
            for seed in 0..6 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                let problem = Problem::new(&s);
                let ch = balanced_choices(&s);
                let start = meeting_guess(&problem, &ch);
                let before: f64 = (0..s.agents.len())
                    .map(|a| reachability_shortfall(&problem, &start, &ch, a))
                    .sum();
                let objective = crate::objective::for_scenario(&s);
                let guess =
                    timed_initial_guess(&problem, &start, &ch, objective.as_ref()).into_positions();
                let after: f64 = (0..s.agents.len())
                    .map(|a| reachability_shortfall(&problem, &guess, &ch, a))
                    .sum();
                assert!(
                    after <= before + 1e-9,
                    "{family:?} {seed}: {before} -> {after}"
                );
                total += 1;
                clear += usize::from(after <= 1e-7);
            }
        }
        eprintln!("{clear} of {total} timed guesses clear every interval");
        assert!(clear * 10 >= total * 9, "only {clear} of {total} clear");
    }
}
