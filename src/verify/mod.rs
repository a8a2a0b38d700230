//! An audit of a plan written independently of the optimizer: it recomputes every constraint and
//! every reachability interval from the plan file and the scenario alone (it never calls the
//! optimizer's constraint maps), and searches for undetected attacks in the free-space model
//! (the paper's): an attack exists on an interval iff some point of a forbidden zone has focal sum
//! `< vmax (t2 − t1)`, which the exact focal minimum `φ` decides.
//!
//! Not yet built (issue 4): the obstacle-aware and strict sensing models, witness paths, segment
//! crossing checks.

pub mod clearance;

use crate::geometry::{focal::min_focal_sum, ReachabilityEllipse, Vec3};
use crate::plan::LoadedPlan;
use crate::scenario::Scenario;

/// One audited requirement.
#[derive(Clone, Debug)]
pub struct Check {
    pub kind: &'static str,
    pub label: String,
    /// Metres by which it holds (negative: violated by that much).
    pub margin: f64,
    pub ok: bool,
}

/// A reachability interval recomputed from the plan.
#[derive(Clone, Debug)]
pub struct Interval {
    pub agent: usize,
    pub from_step: usize,
    pub to_step: usize,
    pub foci: [Vec3; 2],
    pub semi_major: f64,
    /// `(φ − 2a)/2` for the tightest zone: positive means no undetected attack (free space).
    pub focal_margin: f64,
    pub min_clearance: f64,
    pub nearest_zone: Option<usize>,
}

#[derive(Clone, Debug)]
pub struct Report {
    pub checks: Vec<Check>,
    pub intervals: Vec<Interval>,
}

impl Report {
    pub fn constraints_ok(&self) -> bool {
        self.checks.iter().all(|c| c.ok)
    }
    pub fn secure(&self) -> bool {
        self.intervals.iter().all(|i| i.focal_margin >= 0.0)
    }
    pub fn worst_margin(&self) -> f64 {
        self.intervals
            .iter()
            .map(|i| i.focal_margin)
            .fold(f64::INFINITY, f64::min)
    }
    pub fn failures(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.ok)
    }
}

/// Audits `plan` against `s` with tolerance `tol` (metres).
pub fn audit(s: &Scenario, plan: &LoadedPlan, tol: f64) -> Report {
    let tr = &plan.trajectories;
    let mut checks = Vec::new();
    let mut push = |kind: &'static str, label: String, margin: f64| {
        checks.push(Check {
            kind,
            label,
            margin,
            ok: margin >= -tol,
        });
    };
    for (a, agent) in s.agents.iter().enumerate() {
        let t = &tr[a];
        push(
            "start",
            format!("{} start", agent.name),
            -(t[0] - agent.start).norm(),
        );
        push(
            "goal",
            format!("{} goal", agent.name),
            -(t[s.steps] - agent.goal).norm(),
        );
        let mut worst_speed = (f64::INFINITY, 0);
        for j in 0..s.steps {
            let m = agent.vmax * s.dt - (t[j + 1] - t[j]).norm();
            if m < worst_speed.0 {
                worst_speed = (m, j);
            }
        }
        push(
            "speed",
            format!(
                "{} speed, worst at step {}-{}",
                agent.name,
                worst_speed.1,
                worst_speed.1 + 1
            ),
            worst_speed.0,
        );
        let mut worst_b = (f64::INFINITY, 0);
        for (j, p) in t.iter().enumerate() {
            let m = -s.boundary.signed_distance(p);
            if m < worst_b.0 {
                worst_b = (m, j);
            }
        }
        push(
            "boundary",
            format!(
                "{} inside the boundary, worst at step {}",
                agent.name, worst_b.1
            ),
            worst_b.0,
        );
        for z in &s.obstacles {
            let mut worst = (f64::INFINITY, 0);
            for (j, p) in t.iter().enumerate() {
                let m = z.zone.signed_distance(p).min(if z.zone.contains(p) {
                    0.0
                } else {
                    f64::INFINITY
                });
                if m < worst.0 {
                    worst = (m, j);
                }
            }
            push(
                "obstacle",
                format!(
                    "{} outside obstacle {}, worst at step {}",
                    agent.name, z.name, worst.1
                ),
                worst.0,
            );
        }
    }
    for (i, w) in s.waypoints.iter().enumerate() {
        let best = (w.steps.0..=w.steps.1)
            .map(|j| w.radius - (tr[w.agent][j] - w.position).norm())
            .fold(f64::NEG_INFINITY, f64::max);
        push(
            "waypoint",
            format!("waypoints[{i}] {}", s.agents[w.agent].name),
            best,
        );
    }
    // scheduled observations: as listed in the plan, and as they hold in the trajectories
    let listed = &plan.file.observations;
    for (i, c) in s.schedule.iter().enumerate() {
        let (na, nb) = (&s.agents[c.agents[0]].name, &s.agents[c.agents[1]].name);
        let entry = listed
            .iter()
            .find(|o| &o.agent == na && &o.by == nb && o.step >= c.steps.0 && o.step <= c.steps.1);
        let margin = match entry {
            Some(o) => {
                s.observation_radius - (tr[c.agents[0]][o.step] - tr[c.agents[1]][o.step]).norm()
            }
            None => f64::NEG_INFINITY,
        };
        push(
            "co-observation",
            format!(
                "schedule[{i}] {na} & {nb}{}",
                if entry.is_none() {
                    " (not listed in the plan)"
                } else {
                    ""
                }
            ),
            margin,
        );
    }
    for (k, sensor) in s.sensors.iter().enumerate() {
        for &a in &sensor.agents {
            let by = format!("sensor:{k}");
            let entry = listed.iter().find(|o| {
                o.agent == s.agents[a].name
                    && o.by == by
                    && o.step >= sensor.steps.0
                    && o.step <= sensor.steps.1
            });
            let margin = match entry {
                Some(o) => sensor.radius - (tr[a][o.step] - sensor.position).norm(),
                None => f64::NEG_INFINITY,
            };
            push(
                "sensor",
                format!("sensors[{k}] observes {}", s.agents[a].name),
                margin,
            );
        }
    }
    // observations that the trajectories actually realize: listed ones that hold
    let mut obs_steps: Vec<Vec<usize>> = vec![vec![0, s.steps]; s.agents.len()];
    for o in listed {
        let Some(a) = s.agent_index(&o.agent) else {
            continue;
        };
        let holds = match o.by.strip_prefix("sensor:") {
            Some(k) => k
                .parse::<usize>()
                .ok()
                .and_then(|k| s.sensors.get(k))
                .map(|sen| (tr[a][o.step] - sen.position).norm() <= sen.radius + tol)
                .unwrap_or(false),
            None => s
                .agent_index(&o.by)
                .map(|b| (tr[a][o.step] - tr[b][o.step]).norm() <= s.observation_radius + tol)
                .unwrap_or(false),
        };
        if holds {
            obs_steps[a].push(o.step);
        }
    }
    let mut intervals = Vec::new();
    for (a, agent) in s.agents.iter().enumerate() {
        let steps = &mut obs_steps[a];
        steps.sort_unstable();
        steps.dedup();
        for w in steps.windows(2) {
            let (x1, x2) = (tr[a][w[0]], tr[a][w[1]]);
            let semi = agent.vmax * (w[1] - w[0]) as f64 * s.dt / 2.0;
            let mut focal_margin = f64::INFINITY;
            let mut nearest = None;
            let mut clearance = f64::INFINITY;
            for (zi, z) in s.forbidden.iter().enumerate() {
                let f = min_focal_sum(&z.zone, &x1, &x2);
                let m = 0.5 * (f.phi - 2.0 * semi);
                let e = ReachabilityEllipse::new(x1, x2, semi);
                let c = clearance::min_clearance(&e, &z.zone, f.phi);
                if m < focal_margin {
                    focal_margin = m;
                }
                if c < clearance {
                    clearance = c;
                    nearest = Some(zi);
                }
            }
            intervals.push(Interval {
                agent: a,
                from_step: w[0],
                to_step: w[1],
                foci: [x1, x2],
                semi_major: semi,
                focal_margin,
                min_clearance: clearance,
                nearest_zone: nearest,
            });
        }
    }
    Report { checks, intervals }
}
