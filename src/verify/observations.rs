//! The observations the verifier counts, derived from the scenario and the trajectories alone.
//!
//! Every observation comes from an entry of the scenario: a `[[schedule]]` entry (its two agents
//! within `observation_radius` at a step of its window), a sensor (an agent it is scheduled to
//! watch within its radius at a step of its window) or a sensor observation the grid planner put
//! into the scenario (one exact step). One observation is counted per entry and agent, at one
//! step:
//! - the step the plan claims for that entry, when the claim is in the window and the
//!   observation holds there in the trajectories;
//! - otherwise the step of the window where it holds with the largest margin (a plan written by
//!   another planner may list trajectories alone).
//!
//! A sensor without an `agents` list schedules nobody: an agent it sees in range during its
//! window is counted as observed (the camera saw it), but nobody is required to pass.
//!
//! The plan's `observations` list is a set of claims: a claim that no entry backs at the step
//! used (an agent "observed by itself", a sensor outside its window or watching an agent it is
//! not scheduled for, agents out of range) is reported as a violated check and never counted.

use super::Check;
use crate::geometry::Vec3;
use crate::plan::LoadedPlan;
use crate::scenario::Scenario;

/// An observation the verifier counts: `agent` seen at `step` by an observer at `observer`
/// whose sensing radius is `radius` (0 for the base at start and goal).
#[derive(Clone, Debug, PartialEq)]
pub struct CountedObservation {
    /// The observed agent.
    pub agent: usize,
    /// The step.
    pub step: usize,
    /// Where the observer was.
    pub observer: Vec3,
    /// The observer's radius (what the strict model charges to the attacker).
    pub radius: f64,
    /// Who observed: an agent name, `sensor:K` or `base`.
    pub by: String,
}

/// One scheduled entry: the observed agents, who observes, the steps allowed.
struct Entry {
    label: String,
    /// Whether the scenario requires it (a sensor without an `agents` list sees whoever passes
    /// in range during its window, but requires nobody).
    required: bool,
    kind: &'static str,
    /// (observed agent, observer: `Ok(agent)` or `Err(sensor index)`)
    pairs: Vec<(usize, Result<usize, usize>)>,
    steps: (usize, usize),
}

fn entries(s: &Scenario) -> Vec<Entry> {
    let mut out = Vec::new();
    for (i, c) in s.schedule.iter().enumerate() {
        let [a, b] = c.agents;
        out.push(Entry {
            label: format!("schedule[{i}] {} & {}", s.agents[a].name, s.agents[b].name),
            kind: "co-observation",
            required: true,
            pairs: vec![(a, Ok(b)), (b, Ok(a))],
            steps: c.steps,
        });
    }
    for (k, sensor) in s.sensors.iter().enumerate() {
        let required = !sensor.agents.is_empty();
        let watched: Vec<usize> = if required {
            sensor.agents.clone()
        } else {
            (0..s.agents.len()).collect()
        };
        for a in watched {
            out.push(Entry {
                label: format!("sensors[{k}] observes {}", s.agents[a].name),
                kind: "sensor",
                required,
                pairs: vec![(a, Err(k))],
                steps: sensor.steps,
            });
        }
    }
    for &crate::scenario::SensorObservationAt {
        agent: a,
        sensor: k,
        step,
    } in &s.planned_sensor_observations
    {
        out.push(Entry {
            label: format!("sensors[{k}] observes {} (planned)", s.agents[a].name),
            kind: "sensor",
            required: true,
            pairs: vec![(a, Err(k))],
            steps: (step, step),
        });
    }
    out
}

/// Whether claim `c` names one of entry `e`'s (observed agent, observer) pairs.
fn names_a_pair_of(s: &Scenario, c: &crate::plan::RealizedObservation, e: &Entry) -> bool {
    e.pairs
        .iter()
        .any(|&(a, o)| c.agent == s.agents[a].name && c.by == observer_name(s, o))
}

fn observer_name(s: &Scenario, o: Result<usize, usize>) -> String {
    match o {
        Ok(b) => s.agents[b].name.clone(),
        Err(k) => format!("sensor:{k}"),
    }
}

/// `(position, radius)` of the observer at `step`, and the margin `radius − distance`.
fn margin_at(
    s: &Scenario,
    tr: &[Vec<Vec3>],
    a: usize,
    o: Result<usize, usize>,
    step: usize,
) -> (Vec3, f64, f64) {
    let (pos, r) = match o {
        Ok(b) => (tr[b][step], s.observation_radius),
        Err(k) => (s.sensors[k].position, s.sensors[k].radius),
    };
    (pos, r, r - (tr[a][step] - pos).norm())
}

/// The counted observations per agent (start and goal first) and the checks of the schedule,
/// the sensors and the plan's claims.
pub fn derive(
    s: &Scenario,
    plan: &LoadedPlan,
    tol: f64,
    checks: &mut Vec<Check>,
) -> Vec<Vec<CountedObservation>> {
    let tr = &plan.trajectories;
    let base = |a: usize, step: usize| CountedObservation {
        agent: a,
        step,
        observer: tr[a][step],
        radius: 0.0,
        by: "base".into(),
    };
    let mut counter = Counter {
        s,
        tr,
        claimed: &plan.file.observations,
        backed: vec![false; plan.file.observations.len()],
        tol,
        counted: (0..s.agents.len())
            .map(|a| vec![base(a, 0), base(a, s.steps)])
            .collect(),
    };
    let entries = entries(s);
    for e in &entries {
        counter.count(e, checks);
    }
    counter.unbacked_claims(&entries, checks);
    let mut counted = counter.counted;
    for obs in counted.iter_mut() {
        // one entry per step, the most precise observer (smallest radius)
        obs.sort_by(|x, y| x.step.cmp(&y.step).then(x.radius.total_cmp(&y.radius)));
        obs.dedup_by_key(|o| o.step);
    }
    counted
}

/// The observations counted so far, and which of the plan's claims they back.
struct Counter<'a> {
    s: &'a Scenario,
    tr: &'a [Vec<Vec3>],
    claimed: &'a [crate::plan::RealizedObservation],
    backed: Vec<bool>,
    tol: f64,
    counted: Vec<Vec<CountedObservation>>,
}

impl Counter<'_> {
    /// The entry's margin at step `j`: the worst over its pairs (a co-observation holds for
    /// both agents at once).
    fn margin(&self, e: &Entry, j: usize) -> f64 {
        e.pairs
            .iter()
            .map(|&(a, o)| margin_at(self.s, self.tr, a, o, j).2)
            .fold(f64::INFINITY, f64::min)
    }

    /// The step an entry is counted at: the first claim of it not used by an earlier entry
    /// (two entries of the same pair may have overlapping windows) where it holds, else the
    /// step of its best margin if that holds; and the best margin.
    fn step_of(&self, e: &Entry) -> (Option<usize>, f64) {
        let (s, tol) = (self.s, self.tol);
        let window = e.steps.0..=e.steps.1.min(s.steps);
        let claimed_step = self.claimed.iter().enumerate().find_map(|(i, c)| {
            let ok = !self.backed[i]
                && window.contains(&c.step)
                && self.margin(e, c.step) >= -tol
                && names_a_pair_of(s, c, e);
            ok.then_some(c.step)
        });
        let best = window.clone().max_by(|&i, &j| {
            self.margin(e, i)
                .total_cmp(&self.margin(e, j))
                .then(j.cmp(&i))
        });
        let step = claimed_step.or(best).filter(|&j| self.margin(e, j) >= -tol);
        (
            step,
            best.map(|j| self.margin(e, j)).unwrap_or(f64::NEG_INFINITY),
        )
    }

    /// Counts one schedule or sensor entry (a check when it is required), and marks the claims
    /// it backs.
    fn count(&mut self, e: &Entry, checks: &mut Vec<Check>) {
        let s = self.s;
        let (step, best_margin) = self.step_of(e);
        let Some(step) = step else {
            if e.required {
                checks.push(Check {
                    kind: e.kind,
                    label: format!("{} (never within range in its window)", e.label),
                    margin: best_margin,
                    ok: false,
                });
            }
            return;
        };
        if e.required {
            checks.push(Check {
                kind: e.kind,
                label: format!("{} at step {step}", e.label),
                margin: self.margin(e, step),
                ok: true,
            });
        }
        for &(a, o) in &e.pairs {
            let by = observer_name(s, o);
            if let Some(i) = self.claimed.iter().enumerate().position(|(i, c)| {
                !self.backed[i] && c.step == step && c.agent == s.agents[a].name && c.by == by
            }) {
                self.backed[i] = true;
            }
            let (observer, radius, _) = margin_at(s, self.tr, a, o, step);
            self.counted[a].push(CountedObservation {
                agent: a,
                step,
                observer,
                radius,
                by,
            });
        }
    }

    /// A failed check per claim of the plan that no entry backs: naming the entry it claims
    /// when there is one (its agents and window match; the observation does not hold at the
    /// claimed step, by the margin given), else saying that none schedules it.
    fn unbacked_claims(&self, entries: &[Entry], checks: &mut Vec<Check>) {
        let s = self.s;
        for (i, c) in self.claimed.iter().enumerate() {
            if self.backed[i] {
                continue;
            }
            let claimed = entries
                .iter()
                .find(|e| (e.steps.0..=e.steps.1).contains(&c.step) && names_a_pair_of(s, c, e));
            let what = format!(
                "observations[{i}] ({:?} by {:?} at step {})",
                c.agent, c.by, c.step
            );
            let (label, margin) = match claimed {
                Some(e) if c.step <= s.steps => (
                    format!(
                        "{what} claims {}, which does not hold at that step (not counted)",
                        e.label
                    ),
                    self.margin(e, c.step),
                ),
                _ => (
                    format!("{what} is not backed by the scenario's schedule or sensors"),
                    f64::NEG_INFINITY,
                ),
            };
            checks.push(Check {
                kind: "claimed observation",
                label,
                margin,
                ok: false,
            });
        }
    }
}
