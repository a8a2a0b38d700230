//! The optimization problem of a scenario, built once and borrowed by every phase (the timed
//! initial guess, ADMM, the refinement, the window repair, the warm start): the free points and
//! their columns, the limits as the optimizer enforces them (tightened by the margin), the need
//! of every reachability interval, the obstacles' touching neighbours and the route graph.
//!
//! Everything here is derived from the [`Scenario`] alone; a phase that needs a fact of the
//! problem asks the `Problem` instead of deriving it again.

use crate::geometry::{visibility::VisibilityGraph, Vec3, Zone};
use crate::scenario::Scenario;
use std::sync::{Arc, OnceLock};

/// A trajectory point: `agent` at `step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PointRef {
    /// The agent's index in the scenario.
    pub agent: usize,
    /// The time step, `0..=steps`.
    pub step: usize,
}

/// The optimizer's variables: the interior points (steps `1..steps−1`) of the agents that move,
/// `dim` columns each, agent after agent in step order. The start and goal, and every point of
/// an agent that does not move, are constants.
#[derive(Clone, Debug)]
pub struct FreePoints {
    steps: usize,
    dim: usize,
    /// The first column of each agent's points, `None` for an agent that does not move.
    first: Vec<Option<usize>>,
    n_vars: usize,
}

impl FreePoints {
    /// Every agent's interior points (what ADMM optimizes).
    pub fn all(s: &Scenario) -> Self {
        Self::of_agents(s, None)
    }

    /// The interior points of the agents `moving` marks (`None`: every agent), as the
    /// refinement of a local re-plan uses them.
    pub fn of_agents(s: &Scenario, moving: Option<&[bool]>) -> Self {
        let per_agent = s.steps.saturating_sub(1) * s.dim;
        let mut n_vars = 0;
        let first = (0..s.agents.len())
            .map(|a| {
                moving.is_none_or(|m| m[a]).then(|| {
                    n_vars += per_agent;
                    n_vars - per_agent
                })
            })
            .collect();
        FreePoints {
            steps: s.steps,
            dim: s.dim,
            first,
            n_vars,
        }
    }

    /// The number of agents (moving or not).
    pub fn n_agents(&self) -> usize {
        self.first.len()
    }

    /// The number of variables.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// The spatial dimension (2 or 3): the columns per point.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The scenario's steps (each agent has `steps + 1` points).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The index of a point in an agent-major list of every point (`steps + 1` per agent).
    pub fn index(&self, p: PointRef) -> usize {
        p.agent * (self.steps + 1) + p.step
    }

    /// The first column of a free point, `None` for a constant one.
    pub fn column(&self, p: PointRef) -> Option<usize> {
        let first = self.first[p.agent]?;
        (p.step > 0 && p.step < self.steps).then(|| first + (p.step - 1) * self.dim)
    }

    /// Every free point with its first column, in column order.
    pub fn columns(&self) -> impl Iterator<Item = (PointRef, usize)> + '_ {
        (0..self.first.len()).flat_map(move |agent| {
            (1..self.steps).filter_map(move |step| {
                let p = PointRef { agent, step };
                self.column(p).map(|c| (p, c))
            })
        })
    }
}

/// The limits the optimizer enforces: the scenario's, tightened so that a plan that meets
/// them passes the verifier's exact checks (by the security margin `m`, or a fraction where the
/// margin would swallow the set).
#[derive(Clone, Debug)]
pub struct Tightened {
    /// The security margin `m`, metres.
    pub margin: f64,
    /// The tightened observation radius `max(r − m, r / 2)`.
    pub observation_radius: f64,
}

impl Tightened {
    fn new(s: &Scenario) -> Self {
        let margin = s.security.margin;
        let r = s.observation_radius;
        Self {
            margin,
            observation_radius: shrunk(r, margin),
        }
    }

    /// The longest step an agent of top speed `vmax` may take in the optimizer: `vmax dt` less
    /// a relative 1e-9, for rounding (`step_length` is `vmax dt`). It was 1e-4 until issue 24:
    /// an agent that follows a grid schedule at full speed then fell 1e-4 of a cell behind per
    /// tick, and two agents meeting exactly a radius apart missed by 2e-4 m.
    pub fn step_length(step_length: f64) -> f64 {
        step_length * (1.0 - 1e-9)
    }

    /// A waypoint's tightened radius `max(r_w − m, r_w / 2)`, as a sensor's. (Until issue 24 it
    /// was `r_w / 2` whatever the margin: on patrols, whose waypoints have radii of a metre,
    /// that cost 2-4 % of the objective against an NLP solver on the scenario as written.)
    pub fn waypoint_radius(&self, radius: f64) -> f64 {
        shrunk(radius, self.margin)
    }

    /// A sensor's tightened radius `max(r_s − m, r_s / 2)`.
    pub fn sensor_radius(&self, radius: f64) -> f64 {
        shrunk(radius, self.margin)
    }
}

/// A radius `r` tightened by the margin `m`, `max(r − m, r / 2)`: by the margin, or to half
/// where the margin would swallow the set.
fn shrunk(r: f64, m: f64) -> f64 {
    (r - m).max(0.5 * r)
}

/// One scenario's optimization problem, built once ([`Problem::new`]) and borrowed by every
/// phase of the optimizer.
pub struct Problem<'a> {
    /// The scenario (validated input).
    pub scenario: &'a Scenario,
    /// Every agent's free points and their columns.
    pub points: FreePoints,
    /// The tightened limits.
    pub limits: Tightened,
    /// Per obstacle, the obstacles its constraints must not project into
    /// ([``OutsideObstacle::with_neighbours` in `solve::constraints::obstacle``]): those whose
    /// bounding boxes come within twice the margin of its own, one shared list per obstacle.
    pub neighbours: Vec<Arc<[Zone]>>,
    /// The obstacles' boxes in a grid, to visit only the obstacles near a segment.
    pub obstacle_index: crate::geometry::box_index::BoxIndex,
    /// The forbidden zones' boxes in a grid, to visit only the zones an interval's ellipse can
    /// come near ([`crate::solve::constraints::reachability`]).
    pub forbidden_index: crate::geometry::box_index::BoxIndex,
    /// The obstacles that are not axis-aligned boxes (polygons), in order: the exact violation
    /// visits them all.
    pub polygon_obstacles: Vec<usize>,
    /// The largest `1/sin(θ/2)` over the polygon obstacles' interior angles `θ`
    /// (`obstacle::separation_factor`; 1 without polygons): how
    /// much farther than its box a polygon can hold a segment within the margin.
    pub polygon_separation_factor: f64,
    /// Per agent, [`Problem::step_limit`].
    step_limits: Vec<f64>,
    route_graph: OnceLock<Option<VisibilityGraph>>,
}

impl<'a> Problem<'a> {
    /// The problem of `s`.
    pub fn new(s: &'a Scenario) -> Self {
        Self {
            scenario: s,
            points: FreePoints::all(s),
            limits: Tightened::new(s),
            neighbours: touching_obstacles(s),
            obstacle_index: crate::geometry::box_index::BoxIndex::new(
                s.obstacles.iter().map(|o| &o.zone),
            ),
            forbidden_index: crate::geometry::box_index::BoxIndex::new(
                s.forbidden.iter().map(|z| &z.zone),
            ),
            polygon_obstacles: (0..s.obstacles.len())
                .filter(|&o| !matches!(s.obstacles[o].zone, Zone::Box { .. }))
                .collect(),
            polygon_separation_factor: s
                .obstacles
                .iter()
                .filter_map(|o| match &o.zone {
                    Zone::Polygon(poly) => {
                        Some(crate::solve::constraints::obstacle::separation_factor(poly))
                    }
                    _ => None,
                })
                .fold(1.0, f64::max),
            step_limits: s
                .agents
                .iter()
                .map(|a| Tightened::step_length(a.vmax * s.dt))
                .collect(),
            route_graph: OnceLock::new(),
        }
    }

    /// What the focal sum of agent `agent`'s interval from step `from` to step `to` must reach
    /// for the interval's ellipse, grown by the margin, to clear a zone: `vmax (to − from) dt +
    /// 2m` (twice the semi-major axis, plus twice the margin).
    pub fn need(&self, agent: usize, from: usize, to: usize) -> f64 {
        let s = self.scenario;
        s.agents[agent].vmax * (to - from) as f64 * s.dt + 2.0 * self.limits.margin
    }

    /// The longest step agent `agent` may take in the optimizer's constraints.
    pub fn step_limit(&self, agent: usize) -> f64 {
        self.step_limits[agent]
    }

    /// The visibility graph the initial routes go around (2-D scenarios with polygon
    /// obstacles; built on first use).
    pub fn route_graph(&self) -> Option<&VisibilityGraph> {
        self.route_graph
            .get_or_init(|| route_graph(self.scenario))
            .as_ref()
    }
}

/// The visibility graph around the polygon obstacles grown by twice the margin (2-D only).
fn route_graph(s: &Scenario) -> Option<VisibilityGraph> {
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

/// Per obstacle, the obstacles whose bounding boxes come within twice the margin of its own.
fn touching_obstacles(s: &Scenario) -> Vec<Arc<[Zone]>> {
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
                .filter(|&j| !separated(&s.obstacles[i].zone, &s.obstacles[j].zone, reach))
                .map(|j| s.obstacles[j].zone.clone())
                .collect()
        })
        .collect()
}

/// Whether two polygon obstacles are more than `reach` apart along one of their edge normals
/// (a lower bound on their distance, so `false` may still be apart: the neighbour lists are
/// conservative). The parts of a many-sided outline have overlapping bounding boxes though
/// most of them are far apart: a star of 1000 vertices gave every part 500 neighbours.
fn separated(a: &Zone, b: &Zone, reach: f64) -> bool {
    let (Zone::Polygon(pa), Zone::Polygon(pb)) = (a, b) else {
        return false; // boxes: their bounding boxes are exact
    };
    let gap = |p: &crate::geometry::ConvexPolygon, q: &crate::geometry::ConvexPolygon| {
        p.halfplanes()
            .iter()
            .any(|(n, d)| q.vertices().iter().all(|v| n.dot(v) - d > reach))
    };
    gap(pa, pb) || gap(pb, pa)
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
