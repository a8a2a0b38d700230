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

/// An agent's observation steps under the choices (start and goal included), sorted. Loops
/// over the fleet use [`observation_steps_of_all`] or an [`ObservationIndex`]: this one reads
/// the whole schedule.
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

/// [`observation_steps`] of every agent, in one pass over the schedule and the sensor
/// observations.
pub fn observation_steps_of_all(s: &Scenario, ch: &Choices) -> Vec<Vec<usize>> {
    let index = ObservationIndex::new(s, ch);
    (0..s.agents.len()).map(|a| index.steps(s, ch, a)).collect()
}

/// Which schedule entries and which sensor observations of a [`Choices`] involve each agent,
/// built in one pass: an agent's observation steps then cost its own observations, not a scan
/// of the whole schedule. Per agent, that scan made every loop over the fleet quadratic (a
/// fleet of 1000 drones has 50,000 meetings; BENCHMARKS.md, "1000 × 400").
pub struct ObservationIndex {
    schedule: Vec<Vec<usize>>,
    sensors: Vec<Vec<usize>>,
}

impl ObservationIndex {
    /// The index of `ch`'s entries (valid for any choices with the same sensor observations'
    /// agents: only their steps may change).
    pub fn new(s: &Scenario, ch: &Choices) -> Self {
        let mut schedule = vec![Vec::new(); s.agents.len()];
        for (i, c) in s.schedule.iter().enumerate() {
            schedule[c.agents[0]].push(i);
            if c.agents[1] != c.agents[0] {
                schedule[c.agents[1]].push(i);
            }
        }
        let mut sensors = vec![Vec::new(); s.agents.len()];
        for (i, o) in ch.sensors.iter().enumerate() {
            sensors[o.agent].push(i);
        }
        Self { schedule, sensors }
    }

    /// [`observation_steps`] of agent `a` under `ch`.
    pub fn steps(&self, s: &Scenario, ch: &Choices, a: usize) -> Vec<usize> {
        let mut steps = vec![0, s.steps];
        steps.extend(self.schedule[a].iter().map(|&i| ch.schedule[i]));
        steps.extend(self.sensors[a].iter().map(|&i| ch.sensors[i].step));
        steps.sort_unstable();
        steps.dedup();
        steps
    }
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
    let index = ObservationIndex::new(s, &ch);
    let longest_gap = |ch: &Choices, a: usize| {
        index
            .steps(s, ch, a)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use rand::{Rng, SeedableRng};

    /// The index gives every agent the observation steps of the scan over the whole schedule,
    /// for random window steps and sensor steps, on every generated family (sensors, waypoints
    /// and planned sensor observations included).
    #[test]
    fn the_observation_index_gives_the_steps_of_the_schedule_scan() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut agents_checked = 0;
        for family in Family::ALL {
            for seed in 0..3 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                let mut ch = balanced_choices(&s);
                let index = ObservationIndex::new(&s, &ch);
                for _ in 0..3 {
                    for (i, c) in s.schedule.iter().enumerate() {
                        ch.schedule[i] = rng.random_range(c.steps.0..=c.steps.1);
                    }
                    for o in ch.sensors.iter_mut() {
                        o.step = rng.random_range(0..=s.steps);
                    }
                    let all = observation_steps_of_all(&s, &ch);
                    for (a, steps) in all.iter().enumerate() {
                        assert_eq!(
                            *steps,
                            observation_steps(&s, &ch, a),
                            "{} agent {a}",
                            s.name
                        );
                        assert_eq!(index.steps(&s, &ch, a), *steps);
                        agents_checked += 1;
                    }
                }
            }
        }
        assert!(agents_checked > 400, "only {agents_checked}");
    }
}
