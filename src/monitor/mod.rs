//! The runtime monitor: the plan's guarantee checked while the robots move
//! (`coplan monitor`, docs/monitor.md).
//!
//! A secure plan holds only if its scheduled observations happen. The monitor reads sighting
//! reports ("at time `t` the observer saw the agent at `x`") in time order and raises an
//! [`Alarm`] as soon as one can be known:
//! - [`AlarmKind::Missed`]: a scheduled co-observation or sensor observation not confirmed by
//!   the end of its window (known at the window's end);
//! - [`AlarmKind::Reachable`]: between two consecutive confirmed sightings of an agent, at
//!   `(t1, x1)` and `(t2, x2)`, its reachability ellipse (foci `x1`, `x2`, semi-major axis
//!   `vmax (t2 − t1) / 2`) meets a forbidden zone, `min_{p ∈ Z} |p − x1| + |p − x2| ≤ vmax
//!   (t2 − t1)`: the agent could have visited the zone unnoticed (known at `t2`);
//! - [`AlarmKind::Deviation`] (when asked): a sighted position farther than a distance from the
//!   plan's position at that time (the plan between two steps is the straight segment).
//!
//! Every alarm also gives, from the agent's last confirmed sighting `(t1, x1)`, the earliest
//! time it could reach each forbidden zone: `t1 + dist(x1, Z) / vmax`.
//!
//! **What is trusted.** As in the verifier: an observer's sighting of *another* agent, at the
//! position it reports (the observer is honest; the attacker holds one robot at a time). A
//! robot's report of itself proves nothing and is ignored. A sensor's sighting counts only
//! within its radius of the sensor; a co-observation's observer vouches that the agent was
//! within its observation radius (its own position is not known to the monitor). Every agent
//! is confirmed at its start at time 0; the base (observer `base`) may confirm more, as at the
//! goal.

mod reports;

pub use reports::{
    check_header, observer_named, parse_sighting, sighting_from_fields, ReportError, REPORT_HEADER,
};

use crate::geometry::{focal::min_focal_sum, Vec3};
use crate::scenario::Scenario;
use std::fmt::Write as _;

/// Who made a sighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Observer {
    /// An agent (its index).
    Agent(usize),
    /// A sensor (its index in `[[sensors]]`).
    Sensor(usize),
    /// The base (start and goal).
    Base,
}

/// One report: at `t` seconds, `observer` saw `agent` at `position`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sighting {
    /// The time, seconds.
    pub t: f64,
    /// Who saw.
    pub observer: Observer,
    /// The agent seen (its index).
    pub agent: usize,
    /// Where it was seen (z = 0 in 2-D).
    pub position: Vec3,
}

/// What an alarm is about.
#[derive(Clone, Debug, PartialEq)]
pub enum AlarmKind {
    /// A scheduled observation not confirmed by the end of its window.
    Missed {
        /// The scenario's entry (`schedule[3] r1 & r2`, `sensor cam (sensors[0])`).
        entry: String,
        /// Who was to observe.
        observer: String,
        /// The window's end, seconds.
        window_end: f64,
    },
    /// A forbidden zone within the agent's reach between two confirmed sightings.
    Reachable {
        /// The zone's name.
        zone: String,
        /// The interval's start (the earlier sighting), seconds.
        from: f64,
        /// The interval's end (the later sighting), seconds.
        to: f64,
        /// How far inside the zone the ellipse reaches, metres: `(vmax (to − from) − φ) / 2`.
        depth: f64,
    },
    /// A sighting farther than the allowed deviation from the plan.
    Deviation {
        /// The distance from the plan's position at that time, metres.
        distance: f64,
        /// The allowed deviation, metres.
        allowed: f64,
    },
}

/// An alarm: when it became known, about which agent, what, and the time the operator has:
/// from the agent's last confirmed sighting, the earliest time it could reach each forbidden
/// zone.
#[derive(Clone, Debug, PartialEq)]
pub struct Alarm {
    /// When the alarm became known, seconds.
    pub t: f64,
    /// The agent (its index).
    pub agent: usize,
    /// What happened.
    pub kind: AlarmKind,
    /// The agent's last confirmed sighting `(t, position)` when the alarm was raised.
    pub last_confirmed: (f64, Vec3),
    /// `(zone, earliest time)` for every forbidden zone, from the last confirmed sighting.
    pub earliest_reach: Vec<(String, f64)>,
}

/// A scheduled observation the monitor waits for.
struct Expected {
    entry: String,
    observer: Observer,
    agent: usize,
    window: [f64; 2],
    confirmed: bool,
}

/// The monitor's state (see the module doc). It keeps its own copy of the scenario and the
/// plan, so that it can live as long as the fleet runs (a robot's software, the Python
/// package).
pub struct Monitor {
    s: Scenario,
    plan: Option<Vec<Vec<Vec3>>>,
    deviation: Option<f64>,
    /// Every scheduled observation, by the end of its window.
    expected: Vec<Expected>,
    /// Each agent's scheduled observations (indices into `expected`).
    by_agent: Vec<Vec<usize>>,
    /// The first observation of `expected` whose window's end has not been passed.
    next_end: usize,
    last: Vec<(f64, Vec3)>,
    now: f64,
    alarms: usize,
}

/// Times closer than this (seconds) are the same time.
const TIME_TOLERANCE: f64 = 1e-9;

impl Monitor {
    /// A monitor of `s`; `plan` (the planned trajectories, scenario order) is needed for the
    /// deviation alarm, raised for a sighting farther than `deviation` metres from it.
    pub fn new(s: &Scenario, plan: Option<&[Vec<Vec3>]>, deviation: Option<f64>) -> Self {
        let mut expected = expected_observations(s);
        expected.sort_by(|a, b| a.window[1].total_cmp(&b.window[1]));
        let mut by_agent = vec![Vec::new(); s.agents.len()];
        for (i, e) in expected.iter().enumerate() {
            by_agent[e.agent].push(i);
        }
        Self {
            s: s.clone(),
            plan: plan.map(<[Vec<Vec3>]>::to_vec),
            deviation,
            expected,
            by_agent,
            next_end: 0,
            last: s.agents.iter().map(|a| (0.0, a.start)).collect(),
            now: 0.0,
            alarms: 0,
        }
    }

    /// Takes one sighting (in time order: an earlier time than the last is an error) and
    /// returns the alarms it makes known: windows that ended before it, then its own.
    pub fn report(&mut self, sighting: &Sighting) -> Result<Vec<Alarm>, ReportError> {
        if !(sighting.t >= self.now - TIME_TOLERANCE) {
            return Err(ReportError::OutOfOrder {
                t: sighting.t,
                after: self.now,
            });
        }
        let mut out = self.advance(sighting.t);
        let a = sighting.agent;
        if sighting.observer == Observer::Agent(a) {
            return Ok(out); // a robot's word about itself proves nothing
        }
        if sighting.agent >= self.s.agents.len() {
            return Err(ReportError::Row {
                line: 0,
                field: "agent".into(),
                message: format!("agent {} does not exist", sighting.agent),
            });
        }
        if let Observer::Sensor(k) = sighting.observer {
            let Some(sensor) = self.s.sensors.get(k) else {
                return Err(ReportError::Row {
                    line: 0,
                    field: "observer".into(),
                    message: format!("sensor {k} does not exist"),
                });
            };
            if (sighting.position - sensor.position).norm() > sensor.radius + TIME_TOLERANCE {
                return Ok(out); // out of the sensor's range: not an observation
            }
        }
        for &i in &self.by_agent[a] {
            let e = &mut self.expected[i];
            let in_window = sighting.t >= e.window[0] - TIME_TOLERANCE
                && sighting.t <= e.window[1] + TIME_TOLERANCE;
            if e.observer == sighting.observer && in_window {
                e.confirmed = true;
            }
        }
        let mut own: Vec<Alarm> = self.deviation_alarm(sighting).into_iter().collect();
        own.extend(self.reachability_alarms(a, sighting.t, sighting.position));
        self.last[a] = (sighting.t, sighting.position);
        self.alarms += own.len();
        out.extend(own);
        Ok(out)
    }

    /// The alarms known at time `t` with no new sighting: every window that ended before `t`
    /// unconfirmed (each reported once).
    pub fn advance(&mut self, t: f64) -> Vec<Alarm> {
        self.now = self.now.max(t);
        let mut out = Vec::new();
        // the windows in order of their ends: those that ended before `t` are settled
        while let Some(e) = self.expected.get(self.next_end) {
            if e.window[1] >= t - TIME_TOLERANCE {
                break;
            }
            if !e.confirmed {
                let kind = AlarmKind::Missed {
                    entry: e.entry.clone(),
                    observer: self.observer_name(e.observer),
                    window_end: e.window[1],
                };
                out.push(self.alarm(e.window[1], e.agent, kind));
            }
            self.next_end += 1;
        }
        self.alarms += out.len();
        out
    }

    /// The end of the reports at time `t` (the horizon when the stream covered it): the
    /// windows that ended by then and were not confirmed.
    pub fn finish(&mut self, t: f64) -> Vec<Alarm> {
        self.advance(t + 2.0 * TIME_TOLERANCE)
    }

    /// `(confirmed, scheduled)` observations so far, and the alarms raised.
    pub fn summary(&self) -> (usize, usize, usize) {
        let confirmed = self.expected.iter().filter(|e| e.confirmed).count();
        (confirmed, self.expected.len(), self.alarms)
    }

    /// The scenario watched.
    pub fn scenario(&self) -> &Scenario {
        &self.s
    }

    /// An observer's name as reports write it.
    pub fn observer_name(&self, o: Observer) -> String {
        match o {
            Observer::Agent(a) => self.s.agents[a].name.clone(),
            Observer::Sensor(k) => format!("sensor:{k}"),
            Observer::Base => "base".into(),
        }
    }

    /// The zones the agent could have reached between its last confirmed sighting and `(t, x)`.
    fn reachability_alarms(&self, a: usize, t: f64, x: Vec3) -> Vec<Alarm> {
        let (t1, x1) = self.last[a];
        let reach = self.s.agents[a].vmax * (t - t1);
        self.s
            .forbidden
            .iter()
            .filter_map(|z| {
                let phi = min_focal_sum(&z.zone, &x1, &x).phi;
                (phi <= reach).then(|| {
                    let kind = AlarmKind::Reachable {
                        zone: z.name.clone(),
                        from: t1,
                        to: t,
                        depth: 0.5 * (reach - phi),
                    };
                    self.alarm(t, a, kind)
                })
            })
            .collect()
    }

    /// The deviation alarm of a sighting, when asked for and the plan is known.
    fn deviation_alarm(&self, sighting: &Sighting) -> Option<Alarm> {
        let (allowed, plan) = (self.deviation?, self.plan.as_ref()?);
        let planned = position_at(&plan[sighting.agent], self.s.dt, sighting.t);
        let distance = (sighting.position - planned).norm();
        (distance > allowed).then(|| {
            self.alarm(
                sighting.t,
                sighting.agent,
                AlarmKind::Deviation { distance, allowed },
            )
        })
    }

    /// An alarm at `t` about agent `a`, with its last confirmed sighting and the earliest time
    /// it could reach each zone from there.
    fn alarm(&self, t: f64, a: usize, kind: AlarmKind) -> Alarm {
        let (t1, x1) = self.last[a];
        let vmax = self.s.agents[a].vmax;
        let earliest_reach = self
            .s
            .forbidden
            .iter()
            .map(|z| (z.name.clone(), t1 + z.zone.distance(&x1) / vmax))
            .collect();
        Alarm {
            t,
            agent: a,
            kind,
            last_confirmed: (t1, x1),
            earliest_reach,
        }
    }
}

/// The planned position at time `t` (the straight segment between two steps; the ends beyond
/// the horizon).
fn position_at(trajectory: &[Vec3], dt: f64, t: f64) -> Vec3 {
    let last = trajectory.len() - 1;
    let u = (t / dt).clamp(0.0, last as f64);
    let j = (u.floor() as usize).min(last.saturating_sub(1));
    let f = u - j as f64;
    if last == 0 {
        return trajectory[0];
    }
    trajectory[j] + (trajectory[j + 1] - trajectory[j]) * f
}

/// Every scheduled observation: each co-observation twice (each agent observed by the other)
/// and each sensor's scheduled agents, with their windows in seconds.
fn expected_observations(s: &Scenario) -> Vec<Expected> {
    let mut out = Vec::new();
    for (i, c) in s.schedule.iter().enumerate() {
        let [a, b] = c.agents;
        let entry = format!("schedule[{i}] {} & {}", s.agents[a].name, s.agents[b].name);
        for (agent, observer) in [(a, b), (b, a)] {
            out.push(Expected {
                entry: entry.clone(),
                observer: Observer::Agent(observer),
                agent,
                window: [c.steps.0 as f64 * s.dt, c.steps.1 as f64 * s.dt],
                confirmed: false,
            });
        }
    }
    for (k, sensor) in s.sensors.iter().enumerate() {
        for &agent in &sensor.agents {
            out.push(Expected {
                entry: format!("sensor {} (sensors[{k}])", sensor.name),
                observer: Observer::Sensor(k),
                agent,
                window: [sensor.steps.0 as f64 * s.dt, sensor.steps.1 as f64 * s.dt],
                confirmed: false,
            });
        }
    }
    for o in &s.planned_sensor_observations {
        let t = o.step as f64 * s.dt;
        out.push(Expected {
            entry: format!(
                "planned sighting of {} by {} at step {}",
                s.agents[o.agent].name, s.sensors[o.sensor].name, o.step
            ),
            observer: Observer::Sensor(o.sensor),
            agent: o.agent,
            window: [t, t],
            confirmed: false,
        });
    }
    out
}

/// The honest report stream of a plan: for every observation the verifier counts in it (its
/// observer, the step: the plan's claimed step where the claim holds), the row
/// `t,observer,agent,x,y[,z]` with the planned position, in time order, after the header.
/// What a fleet that follows the plan reports.
pub fn honest_reports(s: &Scenario, plan: &crate::plan::LoadedPlan) -> String {
    let trajectories = &plan.trajectories;
    // the verifier's counted observations alone (not the whole audit and its attack search)
    let counted = crate::verify::observations::derive(s, plan, 1e-4, &mut Vec::new());
    // (step, observer, agent): every observation the verifier counts (one per agent and step),
    // and every claim of the plan that holds in the trajectories (two entries met at one step,
    // a meeting and a camera, are both reported)
    let mut rows: Vec<(usize, String, usize)> = Vec::new();
    for per_agent in &counted {
        for o in per_agent {
            if !(o.by == "base" && o.step == 0) {
                rows.push((o.step, o.by.clone(), o.agent));
            }
        }
    }
    for claim in &plan.file.observations {
        let agent = s.agents.iter().position(|a| a.name == claim.agent);
        if let Some(agent) =
            agent.filter(|&a| claim_holds(s, trajectories, a, &claim.by, claim.step))
        {
            rows.push((claim.step, claim.by.clone(), agent));
        }
    }
    rows.sort();
    rows.dedup();
    let mut out = String::from(REPORT_HEADER);
    if s.dim == 3 {
        out.push_str(",z");
    }
    out.push('\n');
    for (step, by, agent) in rows {
        let p = trajectories[agent][step];
        let _ = write!(
            out,
            "{},{by},{},{},{}",
            step as f64 * s.dt,
            s.agents[agent].name,
            p.x,
            p.y
        );
        if s.dim == 3 {
            let _ = write!(out, ",{}", p.z);
        }
        out.push('\n');
    }
    out
}

/// Whether the plan's claim "`by` observed `agent` at `step`" holds in the trajectories: an
/// agent within the observation radius, or a sensor within its radius.
fn claim_holds(s: &Scenario, x: &[Vec<Vec3>], agent: usize, by: &str, step: usize) -> bool {
    let Some(p) = x[agent].get(step) else {
        return false;
    };
    match observer_named(by, s) {
        Some(Observer::Agent(b)) if b != agent => {
            (p - x[b][step]).norm() <= s.observation_radius + 1e-9
        }
        Some(Observer::Sensor(k)) => {
            (p - s.sensors[k].position).norm() <= s.sensors[k].radius + 1e-9
        }
        _ => false,
    }
}

/// An alarm as the one line `coplan monitor` prints: `ALARM t=…`, the agent, what happened,
/// its last confirmed sighting and the earliest time it could reach each zone from there.
pub fn alarm_line(s: &Scenario, alarm: &Alarm) -> String {
    let name = &s.agents[alarm.agent].name;
    let what = match &alarm.kind {
        AlarmKind::Missed {
            entry,
            observer,
            window_end,
        } => format!(
            "{entry}: {name} not confirmed by {observer} by the window's end ({window_end} s)"
        ),
        AlarmKind::Reachable {
            zone,
            from,
            to,
            depth,
        } => format!(
            "{name} could have reached {zone} unnoticed between its sightings at t={from} and t={to} (the ellipse enters it by {depth:.3} m)"
        ),
        AlarmKind::Deviation { distance, allowed } => {
            format!("{name} seen {distance:.3} m from the plan (allowed {allowed} m)")
        }
    };
    let (t1, x1) = alarm.last_confirmed;
    let point = if s.dim == 3 {
        format!("({:.3}, {:.3}, {:.3})", x1.x, x1.y, x1.z)
    } else {
        format!("({:.3}, {:.3})", x1.x, x1.y)
    };
    let reach: Vec<String> = alarm
        .earliest_reach
        .iter()
        .map(|(z, t)| format!("{z} at t={t:.2}"))
        .collect();
    let reach = if reach.is_empty() {
        "no forbidden zone".to_string()
    } else {
        format!("earliest reach {}", reach.join(", "))
    };
    format!(
        "ALARM t={}: {what}; last confirmed at t={t1} {point}; {reach}",
        alarm.t
    )
}
