//! The grid co-observation schedule planner (the paper's ref. \[8\], Wardega, Tron & Li), as SAT.
//!
//! On the [`grid::Grid`], every agent moves to a 4-neighbour or waits each tick from its start
//! cell to its goal cell; two agents whose cell centres are within the observation radius observe
//! each other, a static sensor observes the cells within its radius during its window. The plan is
//! secure when, for every agent and every two consecutive observations in cells `c1`, `c2`, `Δ`
//! ticks apart, the exact focal test of [`security`] holds: `min_Z φ(c1, c2; Z) > vmax Δ tick +
//! 2 margin` (plus the start/goal offsets from their cell centres on the first and last interval).
//! It is the continuous model's test at the cell centres (docs/paper-errata.md, "Beyond the
//! paper": Euclidean, not grid steps, so that the optimizer can keep it).
//!
//! Encoding (`encode`): one-hot cells per agent and tick (sequential-counter at-most-one), move
//! clauses, optional no-collision, observation literals justified by a nearby agent or a sensor,
//! waypoints, and the arrival at the goal by tick `K` as assumptions, so that one incremental
//! solver refutes every `K` from the shortest-path lower bound until the first feasible one.
//! Security is added lazily (counterexample-guided): each model is checked with the exact test,
//! and every insecure interval adds the cut "in `c1` at `k1` and unobserved until `k1 + Δ` ⇒ in
//! a cell secure from `c1`" for every `k1` and every agent of the same speed (and its mirror
//! image from `c2`). Every cut is implied by the exact test, so "unsatisfiable" proves that no
//! secure schedule exists on the grid. The shortest arrival (the agents' longest shortest path)
//! is tried first on an instance built for it (every agent on a path that arrives in time);
//! later arrivals on the whole horizon's instance, incrementally; the cut families carry over.
//! After each round of cuts the next call is first a local repair of the last model (every
//! agent kept on its path except near its own insecure intervals, then the insecure agents
//! free, then every agent near the intervals too, then the plain call;
//! [`PlannerOptions::local_repair`]): a satisfiable repair is a model like any other, an
//! unsatisfiable one proves nothing and only widens the next call.
//! [`PlannerOptions::time_limit`] (or `decision_limit`) stops the search without an answer
//! ([`ScheduleOutcome::Stopped`]); [`SearchStatistics`] says what the search did. With `--suggest-sensors`,
//! virtual sensors `v(c, k)` (one observation of any agent in cell `c` at tick `k`) are added
//! under a cardinality bound raised from 1 until feasible. [`check`] re-verifies every returned
//! plan by brute force, independently of the encoding.
//!
//! What an answer means: "found" is a schedule secure by the exact test; "no secure schedule"
//! is proven for this grid (cell size, tick, 4-neighbour moves), this observation rule (cell
//! centres within the radius, the sensors' windows) and this horizon. A finer `[grid] cell` or
//! a longer horizon is another model and may have a schedule.

pub mod check;
mod encode;
pub mod file;
pub mod grid;
pub mod security;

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
    /// Stop after this many seconds of search ([`ScheduleOutcome::Stopped`]); none by default.
    pub time_limit: Option<f64>,
    /// Stop after this many SAT decisions over the whole search ([`ScheduleOutcome::Stopped`]):
    /// a budget that, unlike `time_limit`, stops at the same point on every machine. None by
    /// default.
    pub decision_limit: Option<u64>,
    /// Try a local repair of the last model after each round of security cuts before searching
    /// every path again (exact either way; off only to measure it). Default on.
    pub local_repair: bool,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        Self {
            suggest_sensors: false,
            max_extra_sensors: 3,
            time_limit: None,
            decision_limit: None,
            local_repair: true,
        }
    }
}

/// What the search did: SAT calls, the counterexample rounds and the instance's size.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SearchStatistics {
    /// SAT calls made (every arrival tick tried, every counterexample round).
    pub sat_calls: usize,
    /// Calls whose model was insecure and added cuts.
    pub cut_rounds: usize,
    /// Calls of the local repair ([`PlannerOptions::local_repair`]): most of the last model
    /// kept, the agents moving only near its insecure intervals.
    pub repair_calls: usize,
    /// Local-repair calls that were unsatisfiable (each followed by a wider one or the plain
    /// call, so one more SAT call).
    pub repair_failures: usize,
    /// Variables of the final instance.
    pub variables: usize,
    /// Clauses of the final instance (the model's and the cuts, learnt ones not counted).
    pub clauses: usize,
    /// Security cut families added.
    pub cut_families: usize,
    /// Security cut clauses added.
    pub cut_clauses: usize,
    /// Conflicts the solver went through, over every call.
    pub conflicts: u64,
    /// Decisions the solver made, over every call (what [`PlannerOptions::decision_limit`]
    /// bounds).
    pub decisions: u64,
    /// Seconds spent in SAT calls.
    pub sat_seconds: f64,
    /// Seconds of the longest single call.
    pub hardest_call: f64,
}

impl SearchStatistics {
    /// The calls of `self` and then of `later` (another instance's): counts and times summed,
    /// the size `later`'s.
    pub fn followed_by(&self, later: &SearchStatistics) -> SearchStatistics {
        SearchStatistics {
            sat_calls: self.sat_calls + later.sat_calls,
            cut_rounds: self.cut_rounds + later.cut_rounds,
            repair_calls: self.repair_calls + later.repair_calls,
            repair_failures: self.repair_failures + later.repair_failures,
            conflicts: self.conflicts + later.conflicts,
            decisions: self.decisions + later.decisions,
            sat_seconds: self.sat_seconds + later.sat_seconds,
            hardest_call: self.hardest_call.max(later.hardest_call),
            ..*later
        }
    }
}

/// Agents `agents[0]` and `agents[1]` observe each other at `tick`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GridCoObservation {
    /// The two agents' indices.
    pub agents: [usize; 2],
    /// The grid tick.
    pub tick: usize,
}

/// Sensor `sensor` observes `agent` at `tick`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GridSensorObservation {
    /// The agent's index.
    pub agent: usize,
    /// The sensor's index in the scenario.
    pub sensor: usize,
    /// The grid tick.
    pub tick: usize,
}

/// A virtual sensor observation that `--suggest-sensors` found necessary: whoever is in
/// `cell` at `tick` is observed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ExtraSensor {
    /// The grid cell.
    pub cell: usize,
    /// The grid tick.
    pub tick: usize,
}

/// An agent whose security alone makes the problem infeasible: dropping its security makes the
/// rest feasible, and `interval` (first and last tick) is one it then cannot secure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Culprit {
    /// The agent's index.
    pub agent: usize,
    /// An interval between consecutive observations that is insecure without its security.
    pub interval: Option<(usize, usize)>,
}

/// A secure grid plan.
#[derive(Clone, Debug)]
pub struct GridPlan {
    /// The grid the plan lives on.
    pub grid: Grid,
    /// The tick by which every agent is at its goal (the shortest secure horizon).
    pub arrival: usize,
    /// Arrival ticks proven infeasible (from the lower bound up).
    pub infeasible: Vec<usize>,
    /// Cell of every agent at every tick `0..=ticks`.
    pub paths: Vec<Vec<usize>>,
    /// Co-observations the schedule relies on.
    pub co_observations: Vec<GridCoObservation>,
    /// Sensor observations the schedule relies on.
    pub sensor_observations: Vec<GridSensorObservation>,
    /// Extra (virtual) sensor observations that were needed, if suggested.
    pub extra_sensors: Vec<ExtraSensor>,
    /// Security cut clauses the lazy encoding added before the model was secure.
    pub security_cuts: usize,
    /// What the search did.
    pub statistics: SearchStatistics,
    /// Wall-clock time, seconds.
    pub seconds: f64,
}

/// Why no secure schedule exists.
#[derive(Clone, Debug)]
pub struct Infeasible {
    /// The grid the proof is about.
    pub grid: Grid,
    /// Agents whose security alone makes the problem infeasible.
    pub culprits: Vec<Culprit>,
    /// Arrival ticks proven infeasible.
    pub infeasible: Vec<usize>,
    /// What the search did.
    pub statistics: SearchStatistics,
    /// Wall-clock time, seconds.
    pub seconds: f64,
}

/// A search stopped at [`PlannerOptions::time_limit`] or [`PlannerOptions::decision_limit`]:
/// no schedule found yet and no proof.
#[derive(Clone, Debug)]
pub struct Stopped {
    /// The grid searched.
    pub grid: Grid,
    /// Arrival ticks proven infeasible before the stop.
    pub infeasible: Vec<usize>,
    /// What the search did.
    pub statistics: SearchStatistics,
    /// Wall-clock time, seconds.
    pub seconds: f64,
}

/// What the grid planner found.
pub enum ScheduleOutcome {
    /// A secure grid plan.
    Found(GridPlan),
    /// A proof that none exists on the grid.
    Infeasible(Infeasible),
    /// The time limit came first: neither a schedule nor a proof.
    Stopped(Stopped),
}

/// Why the planner could not run on a scenario (as opposed to [`ScheduleOutcome::Infeasible`],
/// a proven answer). [`ScheduleError::field`] names the scenario field at fault.
#[derive(Clone, Debug, thiserror::Error)]
pub enum ScheduleError {
    /// A 3-D scenario.
    #[error("the grid schedule planner is 2-D; give a [[schedule]] for 3-D scenarios")]
    NotPlanar,
    #[error("{nx:.3e} x {ny:.3e} cells of {cell:e} m is more than the planner handles (200,000 cells); set a larger [grid] cell")]
    /// The grid would have too many cells.
    TooManyCells {
        /// Cells along x.
        nx: f64,
        /// Cells along y.
        ny: f64,
        /// The cell edge.
        cell: f64,
    },
    /// An agent's start or goal cell is blocked.
    #[error("agent {name}: its {what} cell (centre ({x:.3}, {y:.3})) is blocked on the grid (cell {cell} m); set a smaller [grid] cell")]
    BlockedCell {
        /// The agent's index.
        agent: usize,
        /// The agent's name.
        name: String,
        /// `start` or `goal`.
        what: &'static str,
        /// The point's x.
        x: f64,
        /// The point's y.
        y: f64,
        /// The cell edge.
        cell: f64,
    },
    #[error("agent {name} cannot reach its goal cell within the horizon on the grid")]
    /// An agent cannot reach its goal cell in the horizon.
    GoalUnreachable {
        /// The agent's index.
        agent: usize,
        /// The agent's name.
        name: String,
    },
    /// A sensor cannot observe an agent at any tick of its window.
    #[error("sensors[{sensor}] cannot observe agent {name} at any tick of its window on the grid (tick {tick} s)")]
    SensorOutOfReach {
        /// The sensor's index.
        sensor: usize,
        /// The agent's name.
        name: String,
        /// The tick, seconds.
        tick: f64,
    },
    #[error("agent {name} cannot be at its waypoint cell in its window on the grid")]
    /// An agent cannot be at its waypoint's cell in the window.
    WaypointOutOfReach {
        /// The waypoint's index.
        waypoint: usize,
        /// The agent's name.
        name: String,
    },
    /// A `[[schedule]]` entry's two agents cannot be in range at any tick of its window on
    /// the grid ([`realize_schedule`]).
    #[error("schedule[{entry}]: {} and {} cannot be in range at any tick of its window on the grid", names[0], names[1])]
    MeetingOutOfReach {
        /// The entry's index.
        entry: usize,
        /// The two agents' names.
        names: [String; 2],
    },
    /// The SAT solver failed.
    #[error("SAT solver: {0}")]
    Solver(String),
}

impl ScheduleError {
    /// The scenario field the error is about, as `docs/formats.md` names it (`-` for none).
    pub fn field(&self) -> String {
        match self {
            Self::NotPlanar => "world.boundary_box".into(),
            Self::TooManyCells { .. } => "grid.cell".into(),
            Self::BlockedCell { agent, what, .. } => format!("agents[{agent}].{what}"),
            Self::GoalUnreachable { agent, .. } => format!("agents[{agent}].goal"),
            Self::SensorOutOfReach { sensor, .. } => format!("sensors[{sensor}]"),
            Self::WaypointOutOfReach { waypoint, .. } => format!("waypoints[{waypoint}]"),
            Self::MeetingOutOfReach { entry, .. } => format!("schedule[{entry}]"),
            Self::Solver(_) => "-".into(),
        }
    }
}

/// Plans a secure co-observation schedule for `s` on its grid.
///
/// ```
/// use coplan::schedule::{plan_schedule, ScheduleOutcome};
/// let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
/// let s = coplan::scenario::Scenario::from_file(&dir.join("scenarios/paper_unscheduled.toml"))
///     .unwrap();
/// match plan_schedule(&s, &Default::default()).unwrap() {
///     ScheduleOutcome::Found(plan) => assert!(!plan.co_observations.is_empty()),
///     ScheduleOutcome::Infeasible(why) => panic!("refuted arrivals {:?}", why.infeasible),
///     // only with `PlannerOptions::time_limit`
///     ScheduleOutcome::Stopped(stop) => panic!("stopped after {} s", stop.seconds),
/// }
/// ```
pub fn plan_schedule(
    s: &Scenario,
    options: &PlannerOptions,
) -> Result<ScheduleOutcome, ScheduleError> {
    let t0 = std::time::Instant::now();
    let grid = Grid::new(s)?;
    encode::solve(s, grid, options, encode::Mode::Plan, t0)
}

/// Grid paths that realize `s`'s own `[[schedule]]` rather than a schedule of the planner's
/// choosing: each entry's two agents in range (cell centres within the observation radius) at
/// a tick of its window, every waypoint and listed sensor met, and, with `secure`, the
/// security test of the module docs over the observations the schedule and the sensors give
/// (no other meeting counts). The optimizer starts from these paths when its own start fails
/// (`pipeline::plan`): they already go round every wall on the side where the meetings can
/// happen in time, which a local search from routes timed at the windows' middles may not
/// find. The found plan's `co_observations` are every meeting of the model (not pruned).
/// "Infeasible" is about this grid (and, with `secure`, about its test), as for
/// [`plan_schedule`].
pub fn realize_schedule(
    s: &Scenario,
    options: &PlannerOptions,
    secure: bool,
) -> Result<ScheduleOutcome, ScheduleError> {
    let t0 = std::time::Instant::now();
    let grid = Grid::new(s)?;
    encode::solve(s, grid, options, encode::Mode::Realize { secure }, t0)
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
    for o in &plan.co_observations {
        let k = o.tick;
        let t = plan.time(k);
        s.schedule.push(crate::scenario::ScheduledObservation {
            agents: o.agents,
            window: [t, t],
            steps: (k * m, k * m),
        });
    }
    for o in &plan.sensor_observations {
        if s.sensors[o.sensor].agents.is_empty() {
            s.planned_sensor_observations
                .push(crate::scenario::SensorObservationAt {
                    agent: o.agent,
                    sensor: o.sensor,
                    step: o.tick * m,
                });
        }
    }
}

/// The schedule file of `docs/formats.md` (`coplan-schedule/1`), with added fields
/// ([`file::ScheduleFile`]).
pub fn schedule_json(s: &Scenario, plan: &GridPlan) -> file::ScheduleFile {
    file::ScheduleFile::new(s, plan)
}
