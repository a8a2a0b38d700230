//! The grid co-observation schedule planner (the paper's ref. [8], Wardega, Tron & Li), as SAT.
//!
//! On the [`grid::Grid`], every agent moves to a 4-neighbour or waits each tick from its start
//! cell to its goal cell; two agents whose cell centres are within the observation radius observe
//! each other, a static sensor observes the cells within its radius during its window. The plan is
//! secure when, for every agent and every two consecutive observations in cells `c1`, `c2`, `Δ`
//! ticks apart, `min_Z φ(c1, c2) > vmax Δ tick + 2 margin` — the continuous model's focal test at
//! the cell centres (docs/paper-errata.md: Euclidean, not grid steps, so that the optimizer can keep it).
//!
//! Encoding ([`encode`]): one-hot cells per agent and tick (sequential-counter at-most-one),
//! move clauses, optional no-collision, observation literals justified by a nearby agent or a
//! sensor, "consecutive observations" literals `g(k1, k2)` and one clause per insecure cell pair,
//! waypoints, and the arrival at the goal by tick `K` as assumptions, so that one incremental
//! solver proves every `K` from the shortest-path lower bound infeasible until the first feasible
//! one. With `--suggest-sensors`, virtual sensors `v(c, k)` (one observation of any agent in cell
//! `c` at tick `k`) are added under a cardinality bound raised from 1 until feasible.
//! [`check`] re-verifies every returned plan by brute force, independently of the encoding.

pub mod check;
pub mod encode;
pub mod grid;

use crate::geometry::Vec3;
use crate::scenario::Scenario;
use grid::Grid;

/// Options of [`plan_schedule`].
#[derive(Clone, Debug)]
pub struct PlannerOptions {
    /// Search for the fewest extra sensor observations when no secure schedule exists.
    pub suggest_sensors: bool,
    /// The most extra sensor observations to try. Default 3.
    pub max_extra_sensors: usize,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        Self {
            suggest_sensors: false,
            max_extra_sensors: 3,
        }
    }
}

/// A secure grid plan.
#[derive(Clone, Debug)]
pub struct GridPlan {
    pub grid: Grid,
    /// The tick by which every agent is at its goal (the shortest secure horizon).
    pub arrival: usize,
    /// Arrival ticks proven infeasible (from the lower bound up).
    pub infeasible: Vec<usize>,
    /// Cell of every agent at every tick `0..=ticks`.
    pub paths: Vec<Vec<usize>>,
    /// Co-observations `(a, b, tick)` the schedule relies on.
    pub co_observations: Vec<(usize, usize, usize)>,
    /// Sensor observations `(agent, sensor, tick)` the schedule relies on.
    pub sensor_observations: Vec<(usize, usize, usize)>,
    /// Extra (virtual) sensor observations `(cell, tick)` that were needed, if suggested.
    pub extra_sensors: Vec<(usize, usize)>,
    pub seconds: f64,
}

/// Why no secure schedule exists.
#[derive(Clone, Debug)]
pub struct Infeasible {
    pub grid: Grid,
    /// Agents whose security alone makes the problem infeasible, with an interval `(k1, k2)` of
    /// ticks that could not be secured in a plan ignoring that agent's security.
    pub culprits: Vec<(usize, Option<(usize, usize)>)>,
    /// Arrival ticks proven infeasible.
    pub infeasible: Vec<usize>,
    pub seconds: f64,
}

pub enum ScheduleOutcome {
    Found(GridPlan),
    Infeasible(Infeasible),
}

/// Plans a secure co-observation schedule for `s` on its grid.
pub fn plan_schedule(s: &Scenario, options: &PlannerOptions) -> Result<ScheduleOutcome, String> {
    let t0 = std::time::Instant::now();
    let grid = Grid::new(s)?;
    encode::solve(s, grid, options, t0)
}

impl GridPlan {
    /// Trajectories at the scenario's time steps (agent-major, `steps + 1` each): the exact start,
    /// the cell centres at every tick, the exact goal, linear in between.
    pub fn trajectories(&self, s: &Scenario) -> Vec<Vec3> {
        let m = self.grid.steps_per_tick;
        let mut out = Vec::with_capacity(s.agents.len() * (s.steps + 1));
        for (a, agent) in s.agents.iter().enumerate() {
            let at = |k: usize| {
                if k == 0 {
                    agent.start
                } else if k == self.grid.ticks {
                    agent.goal
                } else {
                    self.grid.centre(self.paths[a][k])
                }
            };
            for j in 0..=s.steps {
                let (k, r) = (j / m, j % m);
                if r == 0 {
                    out.push(at(k));
                } else {
                    let f = r as f64 / m as f64;
                    out.push(at(k) * (1.0 - f) + at(k + 1) * f);
                }
            }
        }
        out
    }

    /// The time of a tick, seconds.
    pub fn time(&self, tick: usize) -> f64 {
        tick as f64 * self.grid.tick
    }
}

/// Puts a grid plan into the scenario for the optimizer: the co-observations become
/// `[[schedule]]` entries at their tick times, the sensor observations of sensors that list no
/// agents become planned sensor observations (scheduled sensors already constrain).
pub fn apply(s: &mut Scenario, plan: &GridPlan) {
    let m = plan.grid.steps_per_tick;
    for &(a, b, k) in &plan.co_observations {
        let t = plan.time(k);
        s.schedule.push(crate::scenario::ScheduledObservation {
            agents: [a, b],
            window: [t, t],
            steps: (k * m, k * m),
        });
    }
    for &(a, si, k) in &plan.sensor_observations {
        if s.sensors[si].agents.is_empty() {
            s.planned_sensor_observations.push((a, si, k * m));
        }
    }
}

/// The schedule file of `docs/formats.md` (`coplan-schedule/1`), with added fields.
pub fn schedule_json(s: &Scenario, plan: &GridPlan) -> serde_json::Value {
    let m = plan.grid.steps_per_tick;
    let traj = plan.trajectories(s);
    let n = s.steps + 1;
    serde_json::json!({
        "format": "coplan-schedule/1",
        "scenario": s.name,
        "cell": plan.grid.cell,
        "tick": plan.grid.tick,
        "arrival_tick": plan.arrival,
        "infeasible_arrival_ticks": plan.infeasible,
        "seconds": plan.seconds,
        "schedule": plan.co_observations.iter().map(|&(a, b, k)| serde_json::json!({"agents": [s.agents[a].name, s.agents[b].name], "window": [plan.time(k), plan.time(k)]})).collect::<Vec<_>>(),
        "sensor_observations": plan.sensor_observations.iter().map(|&(a, si, k)| serde_json::json!({"agent": s.agents[a].name, "by": format!("sensor:{si}"), "step": k * m})).collect::<Vec<_>>(),
        "extra_sensors": plan.extra_sensors.iter().map(|&(c, k)| serde_json::json!({"position": crate::plan::point_to_vec(&plan.grid.centre(c), 2), "time": plan.time(k), "radius": plan.grid.cell / 2.0})).collect::<Vec<_>>(),
        "agents": s.agents.iter().enumerate().map(|(a, ag)| serde_json::json!({"name": ag.name, "trajectory": (0..n).map(|j| crate::plan::point_to_vec(&traj[a * n + j], 2)).collect::<Vec<_>>()})).collect::<Vec<_>>(),
    })
}
