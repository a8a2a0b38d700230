//! Independent sub-teams (issue 13, item 4): agents that never observe each other, directly or
//! through a chain of `[[schedule]]` entries, are separate problems when nothing else couples
//! them. [`optimize`](crate::pipeline::optimize) solves each team as a scenario of its own,
//! concurrently, and merges the results.
//!
//! # When a scenario splits
//! The teams are the connected components of the graph whose vertices are the agents and whose
//! edges are the co-observations. Everything else a constraint sees belongs to one agent
//! (speed, boundary, obstacles, waypoints, sensors, its reachability intervals), except
//! - `[motion] separation > 0`: every pair of agents is coupled, so the scenario does not split;
//! - an objective that couples agents ([`Objective::for_agents`] is `None`), as exploration
//!   does: the agents share one uncertainty field (covering a cell twice is worth less than
//!   once), so it does not split either. The objective says so itself: no match on its kind.
//!
//! With the `length` objective the objective is a sum over agents, so the merged plan is what
//! one solve of the whole scenario aims at; its iterates differ (ADMM's penalty adapts per
//! team), so the plans are not bit-identical to an unsplit run. The merged plan is audited
//! whole, like any other.

use crate::objective::Objective;
use crate::scenario::Scenario;
use crate::solve::admm::{Decomposition, PhaseTimes};
use crate::solve::outcome::{AdmmRun, Outcome, PlanStatus};

/// The scenario's independent teams (agent indices, ascending, teams ordered by their first
/// agent), or `None` when it does not split (one team, a separation, or an objective that
/// couples agents).
pub fn independent_teams(s: &Scenario, objective: &dyn Objective) -> Option<Vec<Vec<usize>>> {
    if s.separation > 0.0 {
        return None;
    }
    let mut root: Vec<usize> = (0..s.agents.len()).collect();
    fn find(root: &mut [usize], mut a: usize) -> usize {
        while root[a] != a {
            root[a] = root[root[a]];
            a = root[a];
        }
        a
    }
    for c in &s.schedule {
        let (a, b) = (find(&mut root, c.agents[0]), find(&mut root, c.agents[1]));
        // the smaller index is the root, so a team is named by its first agent
        root[a.max(b)] = a.min(b);
    }
    let mut teams: Vec<Vec<usize>> = Vec::new();
    let mut team_of_root = vec![usize::MAX; s.agents.len()];
    for a in 0..s.agents.len() {
        let r = find(&mut root, a);
        if team_of_root[r] == usize::MAX {
            team_of_root[r] = teams.len();
            teams.push(Vec::new());
        }
        teams[team_of_root[r]].push(a);
    }
    // an objective that couples agents cannot be solved team by team
    let separable = teams
        .iter()
        .all(|team| objective.for_agents(team).is_some());
    (teams.len() > 1 && separable).then_some(teams)
}

/// The scenario of one team: its agents (in order), their waypoints, the co-observations among
/// them, every sensor with its agent list restricted to them, and the planned sensor
/// observations of its agents; the world, the timing and the settings unchanged.
pub fn team_scenario(s: &Scenario, team: &[usize]) -> Scenario {
    let index = |a: usize| team.iter().position(|&t| t == a);
    let mut sub = s.clone();
    sub.agents = team.iter().map(|&a| s.agents[a].clone()).collect();
    sub.waypoints = s
        .waypoints
        .iter()
        .filter_map(|w| {
            index(w.agent).map(|agent| crate::scenario::Waypoint { agent, ..w.clone() })
        })
        .collect();
    sub.schedule = s
        .schedule
        .iter()
        .filter_map(|c| {
            let (a, b) = (index(c.agents[0])?, index(c.agents[1])?);
            Some(crate::scenario::ScheduledObservation {
                agents: [a, b],
                ..c.clone()
            })
        })
        .collect();
    for sensor in &mut sub.sensors {
        sensor.agents = sensor.agents.iter().filter_map(|&a| index(a)).collect();
    }
    sub.planned_sensor_observations = s
        .planned_sensor_observations
        .iter()
        .filter_map(|o| {
            index(o.agent).map(|agent| crate::scenario::SensorObservationAt { agent, ..*o })
        })
        .collect();
    sub
}

/// Team `team`'s share of agent-major `positions` of the whole scenario.
pub fn team_positions(
    s: &Scenario,
    team: &[usize],
    positions: &[crate::geometry::Vec3],
) -> Vec<crate::geometry::Vec3> {
    let n = s.steps + 1;
    team.iter()
        .flat_map(|&a| positions[a * n..(a + 1) * n].iter().copied())
        .collect()
}

/// One solution of the whole scenario from the teams' solutions (`parts[k]` solves
/// `team_scenario(s, &teams[k])`): trajectories and window steps put back in place, the
/// observations and the objective recomputed for the whole scenario, the status the worst of
/// the teams', counts and violations their maxima (the teams ran concurrently), phase times
/// their sums.
pub fn merge(
    s: &Scenario,
    objective: &dyn Objective,
    teams: &[Vec<usize>],
    parts: Vec<Outcome>,
) -> Outcome {
    let n = s.steps + 1;
    let mut positions = vec![crate::geometry::Vec3::zeros(); s.agents.len() * n];
    let mut choices = crate::solve::choices::Choices {
        waypoints: vec![0; s.waypoints.len()],
        schedule: vec![0; s.schedule.len()],
        sensors: Vec::new(),
    };
    for (team, part) in teams.iter().zip(&parts) {
        for (k, &a) in team.iter().enumerate() {
            positions[a * n..(a + 1) * n].copy_from_slice(&part.positions[k * n..(k + 1) * n]);
        }
        let sub_waypoints = s
            .waypoints
            .iter()
            .enumerate()
            .filter(|(_, w)| team.contains(&w.agent));
        for ((i, _), &step) in sub_waypoints.zip(&part.choices.waypoints) {
            choices.waypoints[i] = step;
        }
        let sub_schedule = s
            .schedule
            .iter()
            .enumerate()
            .filter(|(_, c)| team.contains(&c.agents[0]));
        for ((i, _), &step) in sub_schedule.zip(&part.choices.schedule) {
            choices.schedule[i] = step;
        }
        choices.sensors.extend(part.choices.sensors.iter().map(|o| {
            crate::scenario::SensorObservationAt {
                agent: team[o.agent],
                ..*o
            }
        }));
    }
    // the order of a whole solve: sensor by sensor, each in its agent list's order
    choices.sensors.sort_by_key(|o| {
        let sensor = &s.sensors[o.sensor];
        let rank = sensor
            .agents
            .iter()
            .position(|&a| a == o.agent)
            .unwrap_or(usize::MAX);
        (o.sensor, rank, o.agent, o.step)
    });
    let mut grad = vec![crate::geometry::Vec3::zeros(); positions.len()];
    let value = objective.value_gradient(&positions, &mut grad);
    let worst_part = (0..parts.len())
        .max_by(|&i, &j| parts[i].status.rank().cmp(&parts[j].status.rank()))
        .expect("two teams or more");
    let max = |f: fn(&Outcome) -> f64| parts.iter().map(f).fold(0.0, f64::max);
    let mut times = PhaseTimes::default();
    for p in &parts {
        add_times(&mut times, &p.times);
    }
    Outcome {
        observations: crate::solve::choices::observations_of(s, &choices),
        positions,
        choices,
        status: parts[worst_part].status,
        objective: value,
        max_violation: max(|p| p.max_violation),
        refine_rounds: parts.iter().map(|p| p.refine_rounds).max().unwrap_or(0),
        refine_decomposition: merge_refine_decompositions(&parts),
        seconds: max(|p| p.seconds),
        times,
        admm: merge_admm(&parts),
        phases: parts
            .iter()
            .flat_map(|p| p.phases.iter().cloned())
            .collect(),
    }
}

/// The teams' ADMM runs as one: the worst status, counts, residuals and violations their
/// maxima, objectives their sums; `None` when some team ran no ADMM.
fn merge_admm(parts: &[Outcome]) -> Option<AdmmRun> {
    let runs: Vec<&AdmmRun> = parts
        .iter()
        .map(|p| p.admm.as_ref())
        .collect::<Option<_>>()?;
    let worst = runs
        .iter()
        .copied()
        .max_by_key(|r| PlanStatus::from(r.status).rank())?;
    let max = |f: fn(&AdmmRun) -> f64| runs.iter().map(|r| f(r)).fold(0.0, f64::max);
    Some(AdmmRun {
        status: worst.status,
        iterations: runs.iter().map(|r| r.iterations).max().unwrap_or(0),
        polish_iterations: runs.iter().map(|r| r.polish_iterations).max().unwrap_or(0),
        primal_residual: max(|r| r.primal_residual),
        dual_residual: max(|r| r.dual_residual),
        objective: runs.iter().map(|r| r.objective).sum(),
        max_violation: max(|r| r.max_violation),
        worst: worst.worst.clone(),
        decomposition: runs
            .iter()
            .map(|r| r.decomposition)
            .find(|d| *d == Decomposition::PerAgent)
            .unwrap_or(Decomposition::Coupled),
        agent_blocks: runs.iter().map(|r| r.agent_blocks).sum(),
        constraint_rows: runs.iter().map(|r| r.constraint_rows).sum(),
    })
}

fn add_times(total: &mut PhaseTimes, t: &PhaseTimes) {
    total.setup += t.setup;
    total.evaluation += t.evaluation;
    total.assembly += t.assembly;
    total.factorization += t.factorization;
    total.solve += t.solve;
    total.projection += t.projection;
    total.objective += t.objective;
    total.refinement += t.refinement;
    total.initial_guess += t.initial_guess;
    total.admm += t.admm;
    total.other_starts += t.other_starts;
}

/// The teams' refinement decompositions as one: the common one, or `mixed`.
fn merge_refine_decompositions(parts: &[Outcome]) -> Option<&'static str> {
    let mut seen = parts.iter().filter_map(|p| p.refine_decomposition);
    let first = seen.next()?;
    Some(if seen.all(|d| d == first) {
        first
    } else {
        "mixed"
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::solve::admm::state;
    use crate::solve::constraints::{
        admm_base_constraints, coobservation::CoObservationForm, reachability,
    };
    use crate::solve::problem::Problem;

    /// The premise of the per-agent split (ARCHITECTURE.md, "Beyond one machine"): every
    /// constraint ADMM carries touches one agent's points, except a co-observation, which
    /// touches exactly its two agents. Over generated scenarios of every family.
    #[test]
    fn only_co_observations_couple_agents() {
        let mut coupling = 0;
        for family in Family::ALL {
            for seed in 0..3 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                let problem = Problem::new(&s);
                let x = crate::solve::guess::initial_guess(&problem);
                let form = CoObservationForm::Difference;
                let mut constraints = admm_base_constraints(&problem, &x, None, form);
                let keys: Vec<_> = (0..s.agents.len())
                    .flat_map(|agent| {
                        let steps = crate::solve::choices::observation_steps(
                            &s,
                            &state::choices(&s, &constraints),
                            agent,
                        );
                        let zones = s.forbidden.len();
                        steps
                            .windows(2)
                            .flat_map(move |w| {
                                (0..zones).map(move |zone| reachability::ReachabilityKey {
                                    agent,
                                    from: w[0],
                                    to: w[1],
                                    zone,
                                })
                            })
                            .collect::<Vec<_>>()
                    })
                    .collect();
                constraints.extend(reachability::admm_constraints(
                    &problem,
                    &keys,
                    crate::scenario::Formulation::Focal,
                ));
                for c in &constraints {
                    let mut agents: Vec<usize> = c.map.points().iter().map(|p| p.agent).collect();
                    agents.sort_unstable();
                    agents.dedup();
                    if c.label.starts_with("schedule[") {
                        let i: usize = c.label["schedule[".len()..]
                            .split(']')
                            .next()
                            .unwrap()
                            .parse()
                            .unwrap();
                        let mut pair = s.schedule[i].agents.to_vec();
                        pair.sort_unstable();
                        assert_eq!(agents, pair, "{family:?} {seed}: {}", c.label);
                        coupling += 1;
                    } else {
                        assert_eq!(
                            agents.len(),
                            1,
                            "{family:?} {seed}: {} couples {agents:?}",
                            c.label
                        );
                    }
                }
            }
        }
        assert!(coupling > 0, "some co-observation was checked");
    }
}
