//! Builds the ADMM constraints of a scenario: C1-C4, sensor observations and the reachability
//! constraints of every interval between consecutive observations.

use super::screening::{ObstacleKey, ReachabilityKey, SeparationKey};
use crate::constraints::{
    coobservation::CoObservation,
    reachability::{FocalReachability, PaperReachability},
    region::{inside_boundary, outside_obstacle, OutsideObstacle},
    sets::InsideRegion,
    velocity::velocity_limit,
    waypoint::WindowedVisit,
    Constraint, Layout, PointRef, Realizes, WindowChoice,
};
use crate::geometry::Vec3;
use crate::scenario::{Boundary, Formulation, Scenario};

/// An observation of one agent at a step, by whom (agent name or `sensor:K`).
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    pub agent: usize,
    pub by: String,
    pub step: usize,
}

/// Consecutive observation steps of an agent (start and goal included).
pub fn observation_steps(s: &Scenario, observations: &[Observation], agent: usize) -> Vec<usize> {
    let mut steps: Vec<usize> = vec![0, s.steps];
    steps.extend(
        observations
            .iter()
            .filter(|o| o.agent == agent)
            .map(|o| o.step),
    );
    steps.sort_unstable();
    steps.dedup();
    steps
}

fn window_points(agent: usize, range: (usize, usize)) -> Vec<PointRef> {
    (range.0..=range.1)
        .map(|step| PointRef { agent, step })
        .collect()
}

fn nearest_block(points: &[Vec3], target: &dyn Fn(usize) -> f64) -> usize {
    (0..points.len())
        .min_by(|a, b| target(*a).total_cmp(&target(*b)))
        .unwrap_or(0)
}

/// The constraints every solve carries whole (C1, the boundary, C3, C4 and the sensor
/// observations; the obstacles and the reachability constraints are screened, see
/// [`super::screening`]) with the windowed ones' initial choices made from `positions`
/// (agent-major points).
pub fn base_constraints(s: &Scenario, positions: &[Vec3]) -> Vec<Constraint> {
    base_constraints_from(s, positions, None)
}

/// [`base_constraints`], the waypoints' and co-observations' initial steps taken from `start`
/// when given (the steps an initial guess was built for, e.g. the timed guess's balanced
/// steps) instead of each window's nearest step at `positions`.
pub fn base_constraints_from(
    s: &Scenario,
    positions: &[Vec3],
    start: Option<&crate::refine::Choices>,
) -> Vec<Constraint> {
    let mut out = Vec::new();
    motion_constraints(s, &mut out);
    waypoint_constraints(s, positions, start.map(|c| &c.waypoints[..]), &mut out);
    co_observation_constraints(s, positions, start.map(|c| &c.schedule[..]), &mut out);
    sensor_constraints(s, positions, &mut out);
    out
}

/// The block of `step` in the window `steps`, when given and inside it.
fn given_block(step: Option<usize>, steps: (usize, usize)) -> Option<usize> {
    step.filter(|&j| (steps.0..=steps.1).contains(&j))
        .map(|j| j - steps.0)
}

/// A window choice's hysteresis: 5 % of the radius it is about.
fn hysteresis(radius: f64) -> f64 {
    0.05 * radius
}

/// C1 (speed between consecutive steps) and C2's boundary for every agent and free step (the
/// obstacles are [`obstacle_constraint`]s, screened).
fn motion_constraints(s: &Scenario, out: &mut Vec<Constraint>) {
    let layout = layout(s);
    let margin = s.security.margin;
    let boundary_exact = match &s.boundary {
        Boundary::Polygon(p) => InsideRegion::Polygon(p.clone()),
        Boundary::Box { min, max } => InsideRegion::Box {
            min: *min,
            max: *max,
        },
    };
    let boundary_tight = match &s.boundary {
        Boundary::Polygon(p) => InsideRegion::shrunk_polygon(p, margin),
        Boundary::Box { min, max } => {
            let m = Vec3::repeat(margin);
            let m = if s.dim == 2 {
                Vec3::new(margin, margin, 0.0)
            } else {
                m
            };
            InsideRegion::Box {
                min: min + m,
                max: max - m,
            }
        }
    };
    for (a, agent) in s.agents.iter().enumerate() {
        let limit = agent.vmax * s.dt;
        for j in 0..s.steps {
            let pts = [
                PointRef { agent: a, step: j },
                PointRef {
                    agent: a,
                    step: j + 1,
                },
            ];
            if pts.iter().all(|p| layout.column(*p).is_none()) {
                continue;
            }
            out.push(velocity_limit(
                pts,
                limit,
                limit * (1.0 - 1e-4),
                format!("velocity {} step {}-{}", agent.name, j, j + 1),
            ));
        }
        for j in 1..s.steps {
            let p = PointRef { agent: a, step: j };
            out.push(inside_boundary(
                p,
                boundary_tight.clone(),
                boundary_exact.clone(),
                format!("boundary {} step {j}", agent.name),
            ));
        }
    }
}

/// C3: each waypoint at a step of its window.
fn waypoint_constraints(
    s: &Scenario,
    positions: &[Vec3],
    start: Option<&[usize]>,
    out: &mut Vec<Constraint>,
) {
    let n = s.steps + 1;
    for (i, w) in s.waypoints.iter().enumerate() {
        let pts = window_points(w.agent, w.steps);
        let pos: Vec<Vec3> = pts
            .iter()
            .map(|p| positions[p.agent * n + p.step])
            .collect();
        let chosen = given_block(start.map(|st| st[i]), w.steps)
            .unwrap_or_else(|| nearest_block(&pos, &|b| (pos[b] - w.position).norm()));
        let visit = WindowedVisit {
            points: pts,
            position: w.position,
            radius: w.radius,
            tightened: w.radius * 0.5,
            choice: WindowChoice::new(chosen, hysteresis(w.radius)),
        };
        out.push(visit.constraint(
            Realizes::Waypoint { index: i },
            format!("waypoints[{i}] {}", s.agents[w.agent].name),
        ));
    }
}

/// C4: each scheduled co-observation at a step of its window.
fn co_observation_constraints(
    s: &Scenario,
    positions: &[Vec3],
    start: Option<&[usize]>,
    out: &mut Vec<Constraint>,
) {
    let n = s.steps + 1;
    let margin = s.security.margin;
    for (i, c) in s.schedule.iter().enumerate() {
        let mut pts = Vec::new();
        for step in c.steps.0..=c.steps.1 {
            pts.push(PointRef {
                agent: c.agents[0],
                step,
            });
            pts.push(PointRef {
                agent: c.agents[1],
                step,
            });
        }
        let diffs: Vec<Vec3> = (0..pts.len() / 2)
            .map(|b| {
                positions[pts[2 * b].agent * n + pts[2 * b].step]
                    - positions[pts[2 * b + 1].agent * n + pts[2 * b + 1].step]
            })
            .collect();
        let chosen = given_block(start.map(|st| st[i]), c.steps)
            .unwrap_or_else(|| nearest_block(&diffs, &|b| diffs[b].norm()));
        let r = s.observation_radius;
        let observation = CoObservation {
            schedule: i,
            points: pts,
            radius: r,
            tightened: (r - margin).max(0.5 * r),
            choice: WindowChoice::new(chosen, hysteresis(r)),
        };
        out.push(observation.constraint(format!(
            "schedule[{i}] {} & {}",
            s.agents[c.agents[0]].name, s.agents[c.agents[1]].name
        )));
    }
}

/// Sensor observations: each scheduled agent in range at a step of the sensor's window, and the
/// grid planner's planned observations at their steps.
fn sensor_constraints(s: &Scenario, positions: &[Vec3], out: &mut Vec<Constraint>) {
    let n = s.steps + 1;
    let margin = s.security.margin;
    for (k, sensor) in s.sensors.iter().enumerate() {
        for &a in &sensor.agents {
            let pts = window_points(a, sensor.steps);
            let pos: Vec<Vec3> = pts
                .iter()
                .map(|p| positions[p.agent * n + p.step])
                .collect();
            let chosen = nearest_block(&pos, &|b| (pos[b] - sensor.position).norm());
            let visit = WindowedVisit {
                points: pts,
                position: sensor.position,
                radius: sensor.radius,
                tightened: (sensor.radius - margin).max(0.5 * sensor.radius),
                choice: WindowChoice::new(chosen, hysteresis(sensor.radius)),
            };
            out.push(visit.constraint(
                Realizes::Sensor {
                    agent: a,
                    sensor: k,
                },
                format!("sensors[{k}] {}", s.agents[a].name),
            ));
        }
    }
    for &crate::scenario::SensorObservationAt {
        agent: a,
        sensor: k,
        step,
    } in &s.planned_sensor_observations
    {
        let sensor = &s.sensors[k];
        let visit = WindowedVisit {
            points: vec![PointRef { agent: a, step }],
            position: sensor.position,
            radius: sensor.radius,
            tightened: (sensor.radius - margin).max(0.5 * sensor.radius),
            choice: WindowChoice::fixed(0),
        };
        out.push(visit.constraint(
            Realizes::Sensor {
                agent: a,
                sensor: k,
            },
            format!("sensors[{k}] {} (planned)", s.agents[a].name),
        ));
    }
}

/// The observations realized by the windowed constraints' current choices.
pub fn realized_observations(s: &Scenario, constraints: &[Constraint]) -> Vec<Observation> {
    observations_of(s, &choices(s, constraints))
}

/// The step chosen by every windowed constraint, for the refinement (which keeps them): each
/// constraint reports what it realizes ([`Constraint::realized`]).
pub fn choices(s: &Scenario, constraints: &[Constraint]) -> crate::refine::Choices {
    let mut out = crate::refine::Choices {
        waypoints: vec![0; s.waypoints.len()],
        schedule: vec![0; s.schedule.len()],
        sensors: Vec::new(),
    };
    for r in constraints.iter().filter_map(Constraint::realized) {
        match r.what {
            Realizes::Waypoint { index } => out.waypoints[index] = r.step,
            Realizes::CoObservation { index } => out.schedule[index] = r.step,
            Realizes::Sensor { agent, sensor } => {
                out.sensors.push(crate::scenario::SensorObservationAt {
                    agent,
                    sensor,
                    step: r.step,
                })
            }
        }
    }
    out
}

/// The observations the choices realize (what the plan lists).
pub fn observations_of(s: &Scenario, ch: &crate::refine::Choices) -> Vec<Observation> {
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

/// Per obstacle, the obstacles whose bounding boxes come within twice the margin of its own:
/// the neighbours its constraints must not project into (`OutsideObstacle::with_neighbours`).
/// Made once per constraint build and shared by every constraint of an obstacle.
pub(crate) fn touching_obstacles(s: &Scenario) -> Vec<std::sync::Arc<[crate::geometry::Zone]>> {
    use crate::geometry::Zone;
    let bounds = |z: &Zone| match z {
        Zone::Polygon(p) => Some(p.bounding_box()),
        Zone::Box { min, max } => Some((*min, *max)),
        Zone::Point(_) | Zone::Halfspace { .. } => None,
    };
    let boxes: Vec<_> = s.obstacles.iter().map(|z| bounds(&z.zone)).collect();
    let reach = 2.0 * s.security.margin;
    let near = |(lo, hi): (Vec3, Vec3), (l, h): (Vec3, Vec3)| {
        (0..3).all(|k| l[k] <= hi[k] + reach && h[k] >= lo[k] - reach)
    };
    (0..s.obstacles.len())
        .map(|i| {
            let Some(own) = boxes[i] else {
                return Vec::new().into();
            };
            (0..s.obstacles.len())
                .filter(|&j| j != i && boxes[j].is_some_and(|b| near(own, b)))
                .map(|j| s.obstacles[j].zone.clone())
                .collect()
        })
        .collect()
}

/// C2 outside an obstacle: the constraint of `key`, its face chosen at `positions`;
/// `neighbours` from [`touching_obstacles`].
pub(crate) fn obstacle_constraint(
    s: &Scenario,
    key: ObstacleKey,
    positions: &[Vec3],
    neighbours: &[std::sync::Arc<[crate::geometry::Zone]>],
) -> Constraint {
    let (z, agent) = (&s.obstacles[key.obstacle], &s.agents[key.agent]);
    let at = &positions[key.agent * (s.steps + 1) + key.step];
    outside_obstacle(
        PointRef {
            agent: key.agent,
            step: key.step,
        },
        OutsideObstacle::with_neighbours(
            z.zone.clone(),
            neighbours[key.obstacle].clone(),
            at,
            s.security.margin,
        ),
        format!("obstacle {} {} step {}", z.name, agent.name, key.step),
    )
}

/// `[motion] separation` between the two agents of `key` at its step (the fallback direction
/// their relative position at `positions`).
pub(crate) fn separation_constraint(
    s: &Scenario,
    key: SeparationKey,
    positions: &[Vec3],
) -> Constraint {
    let n = s.steps + 1;
    let at = positions[key.first * n + key.step] - positions[key.second * n + key.step];
    let point = |agent| PointRef {
        agent,
        step: key.step,
    };
    crate::constraints::separation::separation(
        [point(key.first), point(key.second)],
        s.separation,
        &at,
        format!(
            "separation {} {} step {}",
            s.agents[key.first].name, s.agents[key.second].name, key.step
        ),
    )
}

/// The reachability constraint of each key (an interval of an agent and a zone).
pub(crate) fn reachability_constraints(
    s: &Scenario,
    keys: &[ReachabilityKey],
    formulation: Formulation,
) -> Vec<Constraint> {
    let margin = s.security.margin;
    keys.iter()
        .map(|k| {
            let (agent, z) = (&s.agents[k.agent], &s.forbidden[k.zone]);
            let pts = [
                PointRef {
                    agent: k.agent,
                    step: k.from,
                },
                PointRef {
                    agent: k.agent,
                    step: k.to,
                },
            ];
            let semi = agent.vmax * (k.to - k.from) as f64 * s.dt / 2.0;
            let name = format!("reachability {} {}-{} {}", agent.name, k.from, k.to, z.name);
            match formulation {
                Formulation::Focal => FocalReachability {
                    points: pts,
                    zone: z.zone.clone(),
                    semi_major: semi,
                }
                .constraint(margin, name),
                Formulation::Paper => {
                    PaperReachability::new(pts, z.zone.clone(), semi, margin).constraint(name)
                }
            }
        })
        .collect()
}

/// `positions` (agent-major) with every agent's first and last point at its start and goal.
pub fn with_endpoints(s: &Scenario, positions: &[Vec3]) -> Vec<Vec3> {
    let n = s.steps + 1;
    let mut out = positions.to_vec();
    for (a, agent) in s.agents.iter().enumerate() {
        out[a * n] = agent.start;
        out[a * n + s.steps] = agent.goal;
    }
    out
}

pub fn layout(s: &Scenario) -> Layout {
    Layout {
        n_agents: s.agents.len(),
        steps: s.steps,
        dim: s.dim,
    }
}

/// The default initial trajectories: for each agent, the shortest obstacle-avoiding route (2-D,
/// visibility graph around the obstacles grown by twice the margin; straight lines in 3-D) from
/// its start through its waypoints, each reached at the middle of its window, to its goal,
/// travelled at constant speed on each leg. Without waypoints or obstacles this is the straight
/// line at constant speed.
pub fn initial_guess(s: &Scenario) -> Vec<Vec3> {
    routes(s, route_graph(s).as_ref(), waypoint_targets(s))
}

/// Per agent, its waypoints reached at the middle of their windows.
fn waypoint_targets(s: &Scenario) -> Vec<Vec<(f64, Vec3)>> {
    (0..s.agents.len())
        .map(|a| {
            s.waypoints
                .iter()
                .filter(|w| w.agent == a)
                .map(|w| (0.5 * (w.window[0] + w.window[1]), w.position))
                .collect()
        })
        .collect()
}

/// [`initial_guess`] that also goes to every meeting of `ch`: each waypoint at its chosen step,
/// and for each co-observation whose agents are out of range at its chosen step on the plain
/// routes, both agents to the middle of the shortest obstacle-avoiding path between their two
/// positions there (and each scheduled sensor observation out of range to the sensor). The
/// plain routes keep every agent on its own side of an obstacle, so two agents that must meet
/// across a long obstacle get a start that already goes around it (the local optimizer cannot
/// find that detour itself).
pub fn meeting_guess(s: &Scenario, ch: &crate::refine::Choices) -> Vec<Vec3> {
    let graph = route_graph(s);
    let plain = routes(s, graph.as_ref(), waypoint_targets(s));
    let n = s.steps + 1;
    let at = |a: usize, j: usize| plain[a * n + j];
    let mut targets: Vec<Vec<(f64, Vec3)>> = vec![Vec::new(); s.agents.len()];
    for (w, &j) in s.waypoints.iter().zip(&ch.waypoints) {
        targets[w.agent].push((j as f64 * s.dt, w.position));
    }
    for (c, &j) in s.schedule.iter().zip(&ch.schedule) {
        let [a, b] = c.agents;
        let (p, q) = (at(a, j), at(b, j));
        if (p - q).norm() <= s.observation_radius {
            continue;
        }
        let (path, len) = graph
            .as_ref()
            .and_then(|g| g.shortest_path(&p, &q))
            .unwrap_or_else(|| (vec![p, q], (q - p).norm()));
        let meeting = point_along(&path, 0.5 * len);
        targets[a].push((j as f64 * s.dt, meeting));
        targets[b].push((j as f64 * s.dt, meeting));
    }
    for o in &ch.sensors {
        let sensor = &s.sensors[o.sensor];
        if (at(o.agent, o.step) - sensor.position).norm() > sensor.radius {
            targets[o.agent].push((o.step as f64 * s.dt, sensor.position));
        }
    }
    routes(s, graph.as_ref(), targets)
}

/// The visibility graph the routes go around (2-D scenarios with polygon obstacles).
fn route_graph(s: &Scenario) -> Option<crate::geometry::visibility::VisibilityGraph> {
    use crate::geometry::{visibility::VisibilityGraph, Zone};
    let polys: Vec<crate::geometry::ConvexPolygon> = s
        .obstacles
        .iter()
        .filter_map(|z| match &z.zone {
            Zone::Polygon(p) => Some(p.clone()),
            _ => None,
        })
        .collect();
    (s.dim == 2 && !polys.is_empty())
        .then(|| VisibilityGraph::new(&polys, 2.0 * s.security.margin + 1e-6))
}

/// Every agent's route from its start through its `targets` (time, point; sorted here, the
/// first of equal times kept) to its goal, each leg the shortest path around the obstacles at
/// constant speed.
fn routes(
    s: &Scenario,
    graph: Option<&crate::geometry::visibility::VisibilityGraph>,
    targets: Vec<Vec<(f64, Vec3)>>,
) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(s.agents.len() * (s.steps + 1));
    for (agent, mut own) in s.agents.iter().zip(targets) {
        own.sort_by(|x, y| x.0.total_cmp(&y.0));
        own.dedup_by(|x, y| x.0 == y.0);
        own.retain(|t| t.0 > 0.0 && t.0 < s.horizon);
        let mut stops: Vec<(f64, Vec3)> = vec![(0.0, agent.start)];
        stops.extend(own);
        stops.push((s.horizon, agent.goal));
        // one polyline per leg
        let legs: Vec<(f64, f64, Vec<Vec3>, f64)> = stops
            .windows(2)
            .map(|w| {
                let (path, len) = graph
                    .and_then(|g| g.shortest_path(&w[0].1, &w[1].1))
                    .unwrap_or_else(|| (vec![w[0].1, w[1].1], (w[1].1 - w[0].1).norm()));
                (w[0].0, w[1].0, path, len)
            })
            .collect();
        for j in 0..=s.steps {
            let t = j as f64 * s.dt;
            let leg = legs
                .iter()
                .find(|l| t <= l.1 + 1e-12)
                .unwrap_or(legs.last().expect("a leg"));
            let frac = if leg.1 > leg.0 {
                ((t - leg.0) / (leg.1 - leg.0)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            out.push(point_along(&leg.2, leg.3 * frac));
        }
    }
    out
}

/// The point at arc length `d` along a polyline.
fn point_along(path: &[Vec3], mut d: f64) -> Vec3 {
    for w in path.windows(2) {
        let l = (w[1] - w[0]).norm();
        if d <= l && l > 0.0 {
            return w[0] + (w[1] - w[0]) * (d / l);
        }
        d -= l;
    }
    *path.last().expect("non-empty")
}
