//! An audit of a plan written independently of the optimizer: it recomputes every constraint and
//! every reachability interval from the plan file and the scenario alone (it never calls the
//! optimizer's constraint maps), and searches for undetected attacks in the free-space model
//! (the paper's): an attack exists on an interval iff some point of a forbidden zone has focal sum
//! `< vmax (t2 − t1)`, which the exact focal minimum `φ` decides.
//!
//! Three attacker models ([`attack`]): free space (the paper's, exact), around obstacles
//! (visibility graph), strict sensing (observation radius charged to the attacker); every attack
//! found comes with a witness path. Straight segments between steps that cut an obstacle are
//! reported too.

pub mod attack;
pub mod clearance;

use crate::geometry::{ReachabilityEllipse, Vec3};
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
    /// The same in the obstacle-aware model (a 3-D scenario: the free-space value).
    pub obstacle_margin: f64,
    /// The same in the strict sensing model.
    pub strict_margin: f64,
    /// Whether the obstacle-aware bounds decided (false: not secure, no witness found).
    pub obstacle_proven: bool,
    pub min_clearance: f64,
    pub nearest_zone: Option<usize>,
}

/// An undetected attack with its witness path.
#[derive(Clone, Debug)]
pub struct Attack {
    pub agent: usize,
    pub zone: usize,
    pub model: attack::Model,
    pub from_step: usize,
    pub to_step: usize,
    pub witness: attack::Witness,
}

#[derive(Clone, Debug)]
pub struct Report {
    pub checks: Vec<Check>,
    pub intervals: Vec<Interval>,
    pub attacks: Vec<Attack>,
    /// Straight segments between consecutive steps that cut an obstacle: (agent, step, obstacle).
    pub segment_crossings: Vec<(usize, usize, usize)>,
}

impl Report {
    pub fn constraints_ok(&self) -> bool {
        self.checks.iter().all(|c| c.ok)
    }
    /// Secure in the free-space model (the paper's guarantee, what the optimizer enforces).
    pub fn secure(&self) -> bool {
        self.intervals.iter().all(|i| i.focal_margin > 0.0)
    }
    pub fn secure_around_obstacles(&self) -> bool {
        self.intervals
            .iter()
            .all(|i| i.obstacle_margin > 0.0 && i.obstacle_proven)
    }
    pub fn secure_strict(&self) -> bool {
        self.intervals.iter().all(|i| i.strict_margin > 0.0)
    }
    pub fn worst_obstacle_margin(&self) -> f64 {
        self.intervals
            .iter()
            .map(|i| i.obstacle_margin)
            .fold(f64::INFINITY, f64::min)
    }
    pub fn worst_strict_margin(&self) -> f64 {
        self.intervals
            .iter()
            .map(|i| i.strict_margin)
            .fold(f64::INFINITY, f64::min)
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
    // observations that the trajectories actually realize: listed ones that hold, with the
    // observer's position and radius (for the strict model; the base sees exactly)
    let mut observed: Vec<Vec<(usize, Vec3, f64)>> = (0..s.agents.len())
        .map(|a| vec![(0, tr[a][0], 0.0), (s.steps, tr[a][s.steps], 0.0)])
        .collect();
    for o in listed {
        let Some(a) = s.agent_index(&o.agent) else {
            continue;
        };
        let observer = match o.by.strip_prefix("sensor:") {
            Some(k) => k
                .parse::<usize>()
                .ok()
                .and_then(|k| s.sensors.get(k))
                .map(|sen| (sen.position, sen.radius)),
            None => s
                .agent_index(&o.by)
                .map(|b| (tr[b][o.step], s.observation_radius)),
        };
        if let Some((pos, r)) = observer {
            if (tr[a][o.step] - pos).norm() <= r + tol {
                observed[a].push((o.step, pos, r));
            }
        }
    }
    let polys: Vec<crate::geometry::ConvexPolygon> = s
        .obstacles
        .iter()
        .filter_map(|z| match &z.zone {
            crate::geometry::Zone::Polygon(p) => Some(p.clone()),
            _ => None,
        })
        .collect();
    let graph =
        (s.dim == 2).then(|| crate::geometry::visibility::VisibilityGraph::new(&polys, 0.0));
    let mut intervals = Vec::new();
    let mut attacks = Vec::new();
    for (a, agent) in s.agents.iter().enumerate() {
        let obs = &mut observed[a];
        // one entry per step, the most precise observer (smallest radius)
        obs.sort_by(|x, y| x.0.cmp(&y.0).then(x.2.total_cmp(&y.2)));
        obs.dedup_by_key(|o| o.0);
        for w in obs.windows(2) {
            let ((j1, o1, r1), (j2, o2, r2)) = (w[0], w[1]);
            let (x1, x2) = (tr[a][j1], tr[a][j2]);
            let semi = agent.vmax * (j2 - j1) as f64 * s.dt / 2.0;
            let t = (j1 as f64 * s.dt, j2 as f64 * s.dt);
            let mut iv = Interval {
                agent: a,
                from_step: j1,
                to_step: j2,
                foci: [x1, x2],
                semi_major: semi,
                focal_margin: f64::INFINITY,
                obstacle_margin: f64::INFINITY,
                strict_margin: f64::INFINITY,
                obstacle_proven: true,
                min_clearance: f64::INFINITY,
                nearest_zone: None,
            };
            for (zi, z) in s.forbidden.iter().enumerate() {
                let free = attack::free_space(&x1, &x2, 2.0 * semi, t, agent.vmax, &z.zone);
                let e = ReachabilityEllipse::new(x1, x2, semi);
                // φ = 2 margin + 2a: the focal minimum the free-space model just computed
                let c = clearance::min_clearance(&e, &z.zone, 2.0 * free.margin + 2.0 * semi);
                if c < iv.min_clearance {
                    iv.min_clearance = c;
                    iv.nearest_zone = Some(zi);
                }
                let around = match &graph {
                    Some(g) => attack::around_obstacles(
                        g,
                        &x1,
                        &x2,
                        2.0 * semi,
                        t,
                        agent.vmax,
                        &z.zone,
                        &free,
                    ),
                    None => free.clone(),
                };
                let strict =
                    attack::strict((&o1, r1), (&o2, r2), 2.0 * semi, t, agent.vmax, &z.zone);
                iv.focal_margin = iv.focal_margin.min(free.margin);
                iv.obstacle_margin = iv.obstacle_margin.min(around.margin);
                iv.obstacle_proven &= around.proven;
                iv.strict_margin = iv.strict_margin.min(strict.margin);
                for (model, out) in [
                    (attack::Model::Free, free),
                    (attack::Model::Obstacles, around),
                    (attack::Model::Strict, strict),
                ] {
                    if let Some(witness) = out.witness {
                        attacks.push(Attack {
                            agent: a,
                            zone: zi,
                            model,
                            from_step: j1,
                            to_step: j2,
                            witness,
                        });
                    }
                }
            }
            intervals.push(iv);
        }
    }
    let mut segment_crossings = Vec::new();
    for (a, t) in tr.iter().enumerate() {
        for j in 0..s.steps {
            for (k, o) in s.obstacles.iter().enumerate() {
                if segment_cuts(&o.zone, &t[j], &t[j + 1]) {
                    segment_crossings.push((a, j, k));
                }
            }
        }
    }
    Report {
        checks,
        intervals,
        attacks,
        segment_crossings,
    }
}

/// Whether the segment `[p, q]` passes through the interior of a convex obstacle.
fn segment_cuts(zone: &crate::geometry::Zone, p: &Vec3, q: &Vec3) -> bool {
    use crate::geometry::{
        polygon::clip_segment, visibility::segment_enters_interior, zone::box_halfspaces, Zone,
    };
    match zone {
        Zone::Polygon(poly) => segment_enters_interior(poly, p, q),
        Zone::Box { min, max } => {
            let eps = 1e-12 * (1.0 + (max - min).norm());
            clip_segment(p, q, box_halfspaces(min, max).map(|(n, d)| (n, d - eps)))
                .is_some_and(|(t0, t1)| t1 - t0 > 1e-12)
        }
        _ => false,
    }
}
