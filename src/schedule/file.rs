//! The schedule file `coplan schedule` writes (`coplan-schedule/1`, docs/formats.md), as serde
//! types. Keys are serialized in alphabetical order (what the file has always been).

use super::GridPlan;
use crate::plan::point_to_vec;
use crate::scenario::Scenario;
use serde::Serialize;

/// `coplan-schedule/1`, with the added fields.
#[derive(Serialize)]
pub struct ScheduleFile {
    /// Every agent's grid path as a trajectory (cell centres, `steps + 1` points).
    pub agents: Vec<AgentPath>,
    /// The tick by which every agent is at its goal.
    pub arrival_tick: usize,
    /// The cell edge, metres.
    pub cell: f64,
    /// Virtual sensor observations `--suggest-sensors` found necessary.
    pub extra_sensors: Vec<ExtraSensorEntry>,
    /// `coplan-schedule/1`.
    pub format: &'static str,
    /// Arrival ticks proven infeasible.
    pub infeasible_arrival_ticks: Vec<usize>,
    /// The scenario's name.
    pub scenario: String,
    /// The co-observations, as `[[schedule]]` entries of zero-width windows.
    pub schedule: Vec<ScheduleEntry>,
    /// The planner's wall-clock time, seconds.
    pub seconds: f64,
    /// The sensor observations the schedule relies on.
    pub sensor_observations: Vec<SensorObservationEntry>,
    /// The tick, seconds.
    pub tick: f64,
}

/// One agent's path.
#[derive(Serialize)]
pub struct AgentPath {
    /// The agent's name.
    pub name: String,
    /// Its points, `[x, y]`.
    pub trajectory: Vec<Vec<f64>>,
}

/// A co-observation.
#[derive(Serialize)]
pub struct ScheduleEntry {
    /// The two agents' names.
    pub agents: [String; 2],
    /// The time window (both ends the observation's time), seconds.
    pub window: [f64; 2],
}

/// A sensor observation.
#[derive(Serialize)]
pub struct SensorObservationEntry {
    /// The observed agent's name.
    pub agent: String,
    /// `sensor:K`.
    pub by: String,
    /// The optimizer step.
    pub step: usize,
}

/// A suggested extra sensor: a camera of radius half a cell at a cell centre, at one time.
#[derive(Serialize)]
pub struct ExtraSensorEntry {
    /// The cell centre.
    pub position: Vec<f64>,
    /// Half the cell, metres.
    pub radius: f64,
    /// The time, seconds.
    pub time: f64,
}

impl ScheduleFile {
    /// The file of `plan` for `s`.
    pub fn new(s: &Scenario, plan: &GridPlan) -> Self {
        let m = plan.grid.steps_per_tick;
        let traj = plan.trajectories(s);
        let n = s.steps + 1;
        let name = |a: usize| s.agents[a].name.clone();
        Self {
            agents: (0..s.agents.len())
                .map(|a| AgentPath {
                    name: name(a),
                    trajectory: (0..n).map(|j| point_to_vec(&traj[a * n + j], 2)).collect(),
                })
                .collect(),
            arrival_tick: plan.arrival,
            cell: plan.grid.cell,
            extra_sensors: plan
                .extra_sensors
                .iter()
                .map(|e| ExtraSensorEntry {
                    position: point_to_vec(&plan.grid.centre(e.cell), 2),
                    radius: plan.grid.cell / 2.0,
                    time: plan.time(e.tick),
                })
                .collect(),
            format: "coplan-schedule/1",
            infeasible_arrival_ticks: plan.infeasible.clone(),
            scenario: s.name.clone(),
            schedule: plan
                .co_observations
                .iter()
                .map(|o| ScheduleEntry {
                    agents: [name(o.agents[0]), name(o.agents[1])],
                    window: [plan.time(o.tick), plan.time(o.tick)],
                })
                .collect(),
            seconds: plan.seconds,
            sensor_observations: plan
                .sensor_observations
                .iter()
                .map(|o| SensorObservationEntry {
                    agent: name(o.agent),
                    by: format!("sensor:{}", o.sensor),
                    step: o.tick * m,
                })
                .collect(),
            tick: plan.grid.tick,
        }
    }
}
