//! The discrete structure the optimizer keeps: which step of each window a waypoint,
//! co-observation or sensor observation uses ([`Choices`]), the observation steps that bound each
//! agent's reachability intervals, the observations a choice realizes, and the balanced steps of
//! a cold start (the warm start's restored steps are `solve::refine::warm_choices`).

use crate::scenario::Scenario;

/// The discrete choices ADMM made, which the refinement keeps.
#[derive(Clone, Debug)]
pub struct Choices {
    /// The step used by each waypoint, in scenario order.
    pub waypoints: Vec<usize>,
    /// The step used by each `[[schedule]]` entry.
    pub schedule: Vec<usize>,
    /// `(agent, sensor, step)` of every sensor observation (scheduled and planned).
    pub sensors: Vec<crate::scenario::SensorObservationAt>,
}

/// An agent's observation steps under the choices (start and goal included), sorted.
pub fn observation_steps(s: &Scenario, ch: &Choices, a: usize) -> Vec<usize> {
    let mut steps = vec![0, s.steps];
    steps.extend(
        s.schedule
            .iter()
            .zip(&ch.schedule)
            .filter(|(c, _)| c.agents.contains(&a))
            .map(|(_, &j)| j),
    );
    steps.extend(ch.sensors.iter().filter(|o| o.agent == a).map(|o| o.step));
    steps.sort_unstable();
    steps.dedup();
    steps
}

/// Window steps that balance each agent's observation gaps: every `[[schedule]]` entry and
/// scheduled sensor starts at its window's middle, then (three passes, entries in order) moves
/// to the step of its window that minimizes the longest gap between consecutive observations of
/// the agents it involves, weighted by their `vmax` (the reachability ellipses' size). Waypoints
/// keep their window's middle.
pub fn balanced_choices(s: &Scenario) -> Choices {
    let mid = |w: (usize, usize)| (w.0 + w.1) / 2;
    let mut ch = Choices {
        waypoints: s.waypoints.iter().map(|w| mid(w.steps)).collect(),
        schedule: s.schedule.iter().map(|c| mid(c.steps)).collect(),
        sensors: Vec::new(),
    };
    for (k, sensor) in s.sensors.iter().enumerate() {
        for &a in &sensor.agents {
            ch.sensors.push(crate::scenario::SensorObservationAt {
                agent: a,
                sensor: k,
                step: mid(sensor.steps),
            });
        }
    }
    let n_scheduled = ch.sensors.len();
    ch.sensors
        .extend(s.planned_sensor_observations.iter().copied());
    let longest_gap = |ch: &Choices, a: usize| {
        observation_steps(s, ch, a)
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0) as f64
            * s.agents[a].vmax
    };
    for _ in 0..3 {
        for i in 0..s.schedule.len() {
            let c = &s.schedule[i];
            let mut best = (f64::INFINITY, ch.schedule[i]);
            for j in c.steps.0..=c.steps.1 {
                ch.schedule[i] = j;
                let cost = longest_gap(&ch, c.agents[0]).max(longest_gap(&ch, c.agents[1]));
                if cost < best.0 {
                    best = (cost, j);
                }
            }
            ch.schedule[i] = best.1;
        }
        for i in 0..n_scheduled {
            let (a, k) = (ch.sensors[i].agent, ch.sensors[i].sensor);
            let w = s.sensors[k].steps;
            let mut best = (f64::INFINITY, ch.sensors[i].step);
            for j in w.0..=w.1 {
                ch.sensors[i].step = j;
                let cost = longest_gap(&ch, a);
                if cost < best.0 {
                    best = (cost, j);
                }
            }
            ch.sensors[i].step = best.1;
        }
    }
    ch
}

/// An observation of one agent at a step, by whom (agent name or `sensor:K`).
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The agent observed.
    pub agent: usize,
    /// Who observes it: an agent's name or `sensor:K`.
    pub by: String,
    /// The step of the observation.
    pub step: usize,
}

/// The observations the choices realize (what the plan lists).
pub fn observations_of(s: &Scenario, ch: &Choices) -> Vec<Observation> {
    let mut out = Vec::new();
    for (c, &step) in s.schedule.iter().zip(&ch.schedule) {
        let [a, b] = c.agents;
        out.push(Observation {
            agent: a,
            by: s.agents[b].name.clone(),
            step,
        });
        out.push(Observation {
            agent: b,
            by: s.agents[a].name.clone(),
            step,
        });
    }
    for &crate::scenario::SensorObservationAt {
        agent: a,
        sensor: k,
        step,
    } in &ch.sensors
    {
        out.push(Observation {
            agent: a,
            by: format!("sensor:{k}"),
            step,
        });
    }
    out
}
