//! Convex-concave refinement after ADMM: from the point and the discrete choices ADMM found
//! (the step used in every window, the side of every obstacle), a sequence of second-order cone
//! programs (SOCPs, solved by Clarabel's interior-point method) that reaches a local optimum
//! with every constraint met to the solver's precision.
//!
//! # Why it is exact and monotone
//! With the window steps fixed, every constraint but the reachability ones is convex in the
//! trajectory: speed (`|x_{j+1} − x_j| ≤ vmax dt`, a second-order cone), the boundary (linear),
//! waypoints, co-observations and sensors (cones), and an obstacle once a separating face is
//! chosen for each straight segment (both endpoints beyond that face's line or plane: linear,
//! and the whole segment is then outside, which is the continuous safety the audit checks).
//! The reachability constraint `φ(x1, x2) ≥ 2a + 2m` is *reverse convex*: the focal minimum
//! `φ(x1, x2) = min_{p∈Z} |p − x1| + |p − x2|` is jointly convex in the foci (a partial
//! minimization of a jointly convex function over a convex set). Its linearization
//! `φ(x⁰) + ∇φ(x⁰)ᵀ(x − x⁰)` is therefore a lower bound of `φ`, and asking it to be
//! `≥ 2a + 2m` is an *inner* approximation: every solution of the SOCP is feasible for the true
//! constraint (the convex-concave procedure). The current point is feasible for the next SOCP
//! (each face is re-chosen as the most separating one at the current point), so the objective
//! never increases; the iteration stops when it decreases by less than `rel_tol`.
//!
//! # The subproblem
//! Variables `d = x − x⁰` (free points only) and a slack `σ ≥ 0` per constraint with a choice in
//! it (obstacle faces, windows, reachability), penalized by `slack_weight · σ` (an exact
//! penalty: when ADMM stopped infeasible, or a straight segment cuts an obstacle corner, the
//! first SOCPs repair it). A round is accepted when the exact-penalty merit
//! `Φ + slack_weight · Σ violations` of the true constraints decreases. Objective: the
//! scenario's objective's quadratic model `gᵀd + ½ dᵀB d` (exact for `length`; for exploration a
//! step is accepted only when the true objective decreases, else the trust region halves). A
//! trust region `|d_i| ≤ Δ` keeps the linearization honest and lets far-away obstacles and
//! zones drop out of the subproblem: a segment whose obstacle is farther than `Δ√dim + m`
//! cannot reach it, an interval whose focal margin exceeds `2Δ√dim` cannot lose it.

use crate::constraints::PointRef;
use crate::geometry::polygon::closest_on_segment;
use crate::geometry::{focal::min_focal_sum, zone::box_halfspaces, Vec3, Zone};
use crate::objective::Objective;
use crate::scenario::{Boundary, Scenario};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus as IpStatus, SupportedConeT,
};

/// Settings of the refinement, with validated defaults.
#[derive(Clone, Debug)]
pub struct RefineSettings {
    /// Most SOCP rounds. Default 30.
    pub max_rounds: usize,
    /// Stop when a round lowers the objective by less than this fraction. Default 1e-4 (0.01 %;
    /// on the generated corpus the objectives agree with those of 1e-6 to three digits, and on
    /// the largest fleets a round takes seconds).
    pub rel_tol: f64,
    /// Penalty per metre of slack, relative to the objective's gradient scale (its largest
    /// component, or objective / world size, at least 1). Default 1e4.
    pub slack_weight: f64,
    /// Initial trust-region half-width, as a fraction of the world size. Default 0.1.
    pub trust_fraction: f64,
    /// Enforce the reachability constraints. Default true.
    pub reachability: bool,
    /// The agents whose trajectories the refinement moves (a local re-plan, see
    /// [`agents_to_replan`]); the others are constants of every SOCP. `None` (the default):
    /// every agent.
    pub moving_agents: Option<Vec<bool>>,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            max_rounds: 30,
            rel_tol: 1e-4,
            slack_weight: 1e4,
            trust_fraction: 0.1,
            reachability: true,
            moving_agents: None,
        }
    }
}

/// Why the refinement could not run.
#[derive(Clone, Debug, thiserror::Error)]
pub enum RefineError {
    /// The interior-point solver rejected the subproblem's data.
    #[error("the SOCP solver rejected the subproblem: {0}")]
    Solver(String),
}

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

/// What the refinement did.
#[derive(Clone, Debug)]
pub struct Refined {
    /// The refined trajectories (agent-major, start and goal included).
    pub positions: Vec<Vec3>,
    /// SOCP rounds solved.
    pub rounds: usize,
    /// The objective before and after.
    pub objective_before: f64,
    /// The objective after.
    pub objective: f64,
    /// The largest violation of the refinement's (tightened) constraints at the result, in
    /// metres (a focal shortfall for reachability): zero when every constraint is met.
    pub max_slack: f64,
    /// The sum of those violations (the merit's penalty term).
    pub violation_sum: f64,
    /// Whether the stopping test was met (the last round changed the objective by less than
    /// `rel_tol`).
    pub stationary: bool,
}

/// A sparse SOCP under construction: `min ½ vᵀPv + qᵀv` s.t. `Av + s = b`, `s ∈ K`.
struct Socp {
    n: usize,
    rows: usize,
    ai: Vec<usize>,
    aj: Vec<usize>,
    av: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    q: Vec<f64>,
}

/// A linear expression `Σ coef · v[col] + constant`.
#[derive(Clone, Default)]
struct Affine {
    terms: Vec<(usize, f64)>,
    constant: f64,
}

impl Socp {
    fn new(n_vars: usize) -> Self {
        Socp {
            n: n_vars,
            rows: 0,
            ai: Vec::new(),
            aj: Vec::new(),
            av: Vec::new(),
            b: Vec::new(),
            cones: Vec::new(),
            q: vec![0.0; n_vars],
        }
    }

    fn slack(&mut self, weight: f64) -> usize {
        self.n += 1;
        self.q.push(weight);
        self.n - 1
    }

    fn row(&mut self, a: &[(usize, f64)], b: f64) {
        for &(j, v) in a {
            self.ai.push(self.rows);
            self.aj.push(j);
            self.av.push(v);
        }
        self.b.push(b);
        self.rows += 1;
    }

    /// `e ≤ 0`.
    fn nonpositive(&mut self, e: &Affine) {
        self.row(&e.terms, -e.constant);
        match self.cones.last_mut() {
            Some(SupportedConeT::NonnegativeConeT(k)) => *k += 1,
            _ => self.cones.push(SupportedConeT::NonnegativeConeT(1)),
        }
    }

    /// `|(e_1, …, e_k)| ≤ t`.
    fn cone(&mut self, t: &Affine, es: &[Affine]) {
        let neg = |e: &Affine| e.terms.iter().map(|&(j, v)| (j, -v)).collect::<Vec<_>>();
        self.row(&neg(t), t.constant);
        for e in es {
            self.row(&neg(e), e.constant);
        }
        self.cones
            .push(SupportedConeT::SecondOrderConeT(1 + es.len()));
    }
}

/// The SOCP's variables: the interior points of the moving agents, `dim` columns each (agent
/// after agent, in step order). The start and goal, and every point of an agent that does not
/// move, are constants.
#[derive(Clone, Debug)]
struct FreePoints {
    steps: usize,
    dim: usize,
    /// The first column of each agent's points, `None` for an agent that does not move.
    first: Vec<Option<usize>>,
    n_vars: usize,
}

impl FreePoints {
    fn new(s: &Scenario, moving: Option<&[bool]>) -> Self {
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

    /// The first column of a free point, `None` for a constant one.
    fn column(&self, p: PointRef) -> Option<usize> {
        let first = self.first[p.agent]?;
        (p.step > 0 && p.step < self.steps).then(|| first + (p.step - 1) * self.dim)
    }

    /// Every free point with its first column.
    fn columns(&self) -> impl Iterator<Item = (PointRef, usize)> + '_ {
        (0..self.first.len()).flat_map(move |agent| {
            (1..self.steps).filter_map(move |step| {
                let p = PointRef { agent, step };
                self.column(p).map(|c| (p, c))
            })
        })
    }
}

/// The refinement's view of the scenario at the current point.
struct Model<'a> {
    s: &'a Scenario,
    layout: &'a FreePoints,
    x0: &'a [Vec3],
    delta: f64,
    slack_weight: f64,
    /// Obstacle and reachability rows are written only where the step could break them within
    /// this distance (at most [`Model::reach`]), or where they are [`Forced`].
    near: f64,
    forced: &'a Forced,
}

/// Rows a round's SOCP left out (farther than [`Model::near`]) until its step broke them: lazy
/// constraint generation. The SOCP without them is a relaxation, so a step that meets every
/// left-out constraint is the step of the full SOCP; one that breaks some is solved again with
/// them.
#[derive(Default)]
struct Forced {
    /// `(obstacle, agent, j)`: the segment from step `j` to `j + 1`.
    obstacles: std::collections::HashSet<(usize, usize, usize)>,
    /// `(first agent, second agent, j)`: their segments from step `j` to `j + 1`.
    separations: std::collections::HashSet<(usize, usize, usize)>,
    /// `(agent, from step, zone)`.
    reachability: std::collections::HashSet<(usize, usize, usize)>,
}

impl Model<'_> {
    /// Coordinate `k` of point `p` as an affine expression of `d`.
    fn coord(&self, p: PointRef, k: usize) -> Affine {
        let x = self.x0[p.agent * (self.s.steps + 1) + p.step][k];
        match self.layout.column(p) {
            Some(c) => Affine {
                terms: vec![(c + k, 1.0)],
                constant: x,
            },
            None => Affine {
                terms: Vec::new(),
                constant: x,
            },
        }
    }

    fn point(&self, p: PointRef) -> Vec3 {
        self.x0[p.agent * (self.s.steps + 1) + p.step]
    }

    fn free(&self, p: PointRef) -> bool {
        self.layout.column(p).is_some()
    }

    /// `nᵀx_p` as an affine expression.
    fn dot(&self, n: &Vec3, p: PointRef) -> Affine {
        let mut e = Affine::default();
        for k in 0..self.s.dim {
            let c = self.coord(p, k);
            e.constant += n[k] * c.constant;
            e.terms.extend(c.terms.iter().map(|&(j, v)| (j, v * n[k])));
        }
        e
    }

    /// The farthest any point can move in this round: the trust region's diagonal.
    fn reach(&self) -> f64 {
        self.delta * (self.s.dim as f64).sqrt()
    }

    /// Whether the segment `j..j+1` of agent `a` gets a row for obstacle `o`: `Some(true)` when
    /// within [`Model::near`] or forced, `Some(false)` when left out though the trust region
    /// could reach it, `None` when it cannot be reached.
    fn obstacle_row(&self, o: usize, a: usize, j: usize) -> Option<bool> {
        let n = self.s.steps + 1;
        let (x, y) = (self.x0[a * n + j], self.x0[a * n + j + 1]);
        let zone = &self.s.obstacles[o].zone;
        let far = zone.distance(&x).min(zone.distance(&y)) - 0.5 * (y - x).norm();
        let m = self.s.security.margin;
        if far > self.reach() + m + 1e-9 {
            None
        } else {
            Some(far <= self.near + m + 1e-9 || self.forced.obstacles.contains(&(o, a, j)))
        }
    }

    /// The relative segment of agents `a`, `b` over step `j..j+1` at `x⁰`, its distance to the
    /// origin, and the unit normal of the halfspace `nᵀ(x_a − x_b) ≥ d` its row keeps (towards
    /// the segment's closest point; along the segment's normal when that is the origin).
    fn separation_normal(&self, a: usize, b: usize, j: usize) -> (f64, Vec3) {
        let n = self.s.steps + 1;
        let p = self.x0[a * n + j] - self.x0[b * n + j];
        let q = self.x0[a * n + j + 1] - self.x0[b * n + j + 1];
        let d = q - p;
        let c = closest_on_segment(&Vec3::zeros(), &p, &q);
        let dist = c.norm();
        // through the origin: a horizontal normal of the segment (the x axis when it is
        // vertical or a point)
        let across = Vec3::new(-d.y, d.x, 0.0);
        let normal = if dist > 1e-12 {
            c / dist
        } else if across.norm() > 1e-12 {
            across.normalize()
        } else {
            Vec3::x()
        };
        (dist, normal)
    }

    /// As [`Model::obstacle_row`], for the separation row of agents `a < b` over step `j..j+1`
    /// (each agent moves at most [`Model::reach`], so their distance by at most twice that).
    fn separation_row(&self, a: usize, b: usize, j: usize) -> Option<bool> {
        let (dist, _) = self.separation_normal(a, b, j);
        let gap = dist - self.s.separation;
        if gap > 2.0 * self.reach() + 1e-9 {
            None
        } else {
            Some(gap <= 2.0 * self.near + 1e-9 || self.forced.separations.contains(&(a, b, j)))
        }
    }

    /// `[motion] separation`: one halfspace per pair and segment, `nᵀ(x_a − x_b) ≥ d − σ` at both
    /// ends (the whole relative segment then clears the ball of radius `d`).
    fn separations(&self, socp: &mut Socp) {
        let s = self.s;
        if s.separation <= 0.0 {
            return;
        }
        for b in 0..s.agents.len() {
            for a in 0..b {
                for j in 0..s.steps {
                    if self.separation_row(a, b, j) != Some(true) {
                        continue;
                    }
                    let (_, normal) = self.separation_normal(a, b, j);
                    let slack = socp.slack(self.slack_weight);
                    for step in [j, j + 1] {
                        let (p, q) = (PointRef { agent: a, step }, PointRef { agent: b, step });
                        if !self.free(p) && !self.free(q) {
                            continue;
                        }
                        // d − nᵀx_a + nᵀx_b − σ ≤ 0
                        let mut e = self.dot(&(-normal), p);
                        let eb = self.dot(&normal, q);
                        e.constant += eb.constant + s.separation;
                        e.terms.extend(eb.terms);
                        e.terms.push((slack, -1.0));
                        socp.nonpositive(&e);
                    }
                }
            }
        }
    }

    /// The separation part of [`Model::broken_rows`].
    fn broken_separation_rows(&self, trial: &[Vec3], out: &mut Forced) {
        let (s, n) = (self.s, self.s.steps + 1);
        if s.separation <= 0.0 {
            return;
        }
        for b in 0..s.agents.len() {
            for a in 0..b {
                for j in 0..s.steps {
                    if self.separation_row(a, b, j) != Some(false) {
                        continue;
                    }
                    let (_, normal) = self.separation_normal(a, b, j);
                    let broken = [j, j + 1].iter().any(|&k| {
                        normal.dot(&(trial[a * n + k] - trial[b * n + k])) < s.separation - 1e-9
                    });
                    if broken {
                        out.separations.insert((a, b, j));
                    }
                }
            }
        }
    }

    /// As [`Model::obstacle_row`], for the reachability row of agent `a`'s interval from step
    /// `from` with focal sum `phi` (needing `need`) and zone `z`.
    fn reachability_row(&self, key: (usize, usize, usize), phi: f64, need: f64) -> Option<bool> {
        if phi - need > 2.0 * self.reach() + 1e-9 {
            None
        } else {
            Some(phi - need <= 2.0 * self.near + 1e-9 || self.forced.reachability.contains(&key))
        }
    }

    /// The left-out rows that `trial` breaks (empty: the round's step is the full SOCP's):
    /// each checked as the row it would have been (the face chosen at `x⁰` for an obstacle, the
    /// linearized focal sum for a zone), on the free points.
    fn broken_rows(&self, trial: &[Vec3], ch: &Choices, reachability: bool) -> Forced {
        let (s, n, m) = (self.s, self.s.steps + 1, self.s.security.margin);
        let mut out = Forced::default();
        for (o, obstacle) in s.obstacles.iter().enumerate() {
            let faces = obstacle.zone.outward_faces();
            for a in 0..s.agents.len() {
                for j in 0..s.steps {
                    if self.obstacle_row(o, a, j) != Some(false) {
                        continue;
                    }
                    let (x, y) = (&self.x0[a * n + j], &self.x0[a * n + j + 1]);
                    let Some((nrm, d)) = most_separating_face(&faces, x, y) else {
                        continue;
                    };
                    let broken = [j, j + 1].iter().any(|&step| {
                        self.free(PointRef { agent: a, step })
                            && nrm.dot(&trial[a * n + step]) - d < m - 1e-9
                    });
                    if broken {
                        out.obstacles.insert((o, a, j));
                    }
                }
            }
        }
        self.broken_separation_rows(trial, &mut out);
        if reachability {
            self.broken_reachability_rows(trial, ch, &mut out);
        }
        out
    }

    /// The reachability part of [`Model::broken_rows`].
    fn broken_reachability_rows(&self, trial: &[Vec3], ch: &Choices, out: &mut Forced) {
        let (s, n, m) = (self.s, self.s.steps + 1, self.s.security.margin);
        for (a, agent) in s.agents.iter().enumerate() {
            for w in observation_steps(s, ch, a).windows(2) {
                let need = agent.vmax * (w[1] - w[0]) as f64 * s.dt + 2.0 * m;
                for (zi, z) in s.forbidden.iter().enumerate() {
                    let (p, q) = (&self.x0[a * n + w[0]], &self.x0[a * n + w[1]]);
                    let f = min_focal_sum(&z.zone, p, q);
                    if self.reachability_row((a, w[0], zi), f.phi, need) != Some(false) {
                        continue;
                    }
                    let mut linear = f.phi;
                    for (i, &step) in [w[0], w[1]].iter().enumerate() {
                        if self.free(PointRef { agent: a, step }) {
                            let d = trial[a * n + step] - self.x0[a * n + step];
                            linear += (0..s.dim)
                                .map(|k| f.gradient[3 * i + k] * d[k])
                                .sum::<f64>();
                        }
                    }
                    if linear < need - 1e-9 {
                        out.reachability.insert((a, w[0], zi));
                    }
                }
            }
        }
    }

    /// `|x_p − x_q| ≤ limit (+ σ)` (q a point, or a fixed position).
    fn distance_cone(
        &self,
        socp: &mut Socp,
        p: PointRef,
        q: Result<PointRef, Vec3>,
        limit: f64,
        slack: bool,
    ) {
        let es: Vec<Affine> = (0..self.s.dim)
            .map(|k| {
                let mut e = self.coord(p, k);
                match q {
                    Ok(q) => {
                        let c = self.coord(q, k);
                        e.constant -= c.constant;
                        e.terms.extend(c.terms.iter().map(|&(j, v)| (j, -v)));
                    }
                    Err(pos) => e.constant -= pos[k],
                }
                e
            })
            .collect();
        let mut t = Affine {
            terms: Vec::new(),
            constant: limit,
        };
        if slack {
            t.terms.push((socp.slack(self.slack_weight), 1.0));
        }
        socp.cone(&t, &es);
    }

    fn velocity(&self, socp: &mut Socp) {
        for (a, agent) in self.s.agents.iter().enumerate() {
            let limit = agent.vmax * self.s.dt * (1.0 - 1e-4);
            for j in 0..self.s.steps {
                let (p, q) = (
                    PointRef {
                        agent: a,
                        step: j + 1,
                    },
                    PointRef { agent: a, step: j },
                );
                if self.free(p) || self.free(q) {
                    self.distance_cone(socp, p, Ok(q), limit, false);
                }
            }
        }
    }

    fn boundary(&self, socp: &mut Socp) {
        let m = self.s.security.margin;
        let faces: Vec<(Vec3, f64)> = match &self.s.boundary {
            Boundary::Polygon(poly) => (0..poly.vertices().len())
                .map(|i| poly.edge_halfplane(i))
                .collect(),
            Boundary::Box { min, max } => box_halfspaces(min, max)
                .filter(|(n, _)| n.z == 0.0 || self.s.dim == 3)
                .collect(),
        };
        for (a, _) in self.s.agents.iter().enumerate() {
            for step in 1..self.s.steps {
                let p = PointRef { agent: a, step };
                if !self.free(p) {
                    continue;
                }
                let x = self.point(p);
                for (n, d) in &faces {
                    // inside: nᵀx ≤ d − m; rows only where the trust region can reach the face
                    if d - m - n.dot(&x) <= self.reach() + 1e-9 {
                        let mut e = self.dot(n, p);
                        e.constant -= d - m;
                        socp.nonpositive(&e);
                    }
                }
            }
        }
    }

    /// One separating face per straight segment and obstacle (the most separating at `x⁰`).
    fn obstacles(&self, socp: &mut Socp) {
        let m = self.s.security.margin;
        for (oi, o) in self.s.obstacles.iter().enumerate() {
            let faces = o.zone.outward_faces();
            for (a, _) in self.s.agents.iter().enumerate() {
                for j in 0..self.s.steps {
                    let pts = [
                        PointRef { agent: a, step: j },
                        PointRef {
                            agent: a,
                            step: j + 1,
                        },
                    ];
                    if !pts.iter().any(|p| self.free(*p))
                        || self.obstacle_row(oi, a, j) != Some(true)
                    {
                        continue;
                    }
                    let (x, y) = (self.point(pts[0]), self.point(pts[1]));
                    let Some((n, d)) = most_separating_face(&faces, &x, &y) else {
                        continue;
                    };
                    let slack = socp.slack(self.slack_weight);
                    for p in pts.iter().filter(|p| self.free(**p)) {
                        // nᵀx ≥ d + m − σ  ⇔  −nᵀx − σ + d + m ≤ 0
                        let mut e = self.dot(&(-n), p.to_owned());
                        e.constant += d + m;
                        e.terms.push((slack, -1.0));
                        socp.nonpositive(&e);
                    }
                }
            }
        }
    }

    fn windows(&self, socp: &mut Socp, ch: &Choices) {
        let (s, m) = (self.s, self.s.security.margin);
        for (w, &step) in s.waypoints.iter().zip(&ch.waypoints) {
            let p = PointRef {
                agent: w.agent,
                step,
            };
            if self.free(p) {
                self.distance_cone(socp, p, Err(w.position), 0.5 * w.radius, true);
            }
        }
        for (c, &step) in s.schedule.iter().zip(&ch.schedule) {
            let p = PointRef {
                agent: c.agents[0],
                step,
            };
            let q = PointRef {
                agent: c.agents[1],
                step,
            };
            let r = s.observation_radius;
            if self.free(p) || self.free(q) {
                self.distance_cone(socp, p, Ok(q), (r - m).max(0.5 * r), true);
            }
        }
        for &crate::scenario::SensorObservationAt {
            agent: a,
            sensor: k,
            step,
        } in &ch.sensors
        {
            let p = PointRef { agent: a, step };
            let sen = &s.sensors[k];
            if self.free(p) {
                let limit = (sen.radius - m).max(0.5 * sen.radius);
                self.distance_cone(socp, p, Err(sen.position), limit, true);
            }
        }
    }

    /// Linearized `φ ≥ 2a + 2m` per interval and zone (an inner approximation: φ is convex).
    fn reachability(&self, socp: &mut Socp, ch: &Choices) {
        let s = self.s;
        for (a, agent) in s.agents.iter().enumerate() {
            let steps = observation_steps(s, ch, a);
            for w in steps.windows(2) {
                let (p, q) = (
                    PointRef {
                        agent: a,
                        step: w[0],
                    },
                    PointRef {
                        agent: a,
                        step: w[1],
                    },
                );
                if !self.free(p) && !self.free(q) {
                    continue;
                }
                let need = agent.vmax * (w[1] - w[0]) as f64 * s.dt + 2.0 * s.security.margin;
                for (zi, z) in s.forbidden.iter().enumerate() {
                    let f = min_focal_sum(&z.zone, &self.point(p), &self.point(q));
                    if self.reachability_row((a, w[0], zi), f.phi, need) != Some(true) {
                        continue;
                    }
                    // φ0 + g·d ≥ need − σ  ⇔  need − φ0 − g·d − σ ≤ 0
                    let mut e = Affine {
                        terms: Vec::new(),
                        constant: need - f.phi,
                    };
                    for (i, pt) in [p, q].iter().enumerate() {
                        if let Some(c) = self.layout.column(*pt) {
                            for k in 0..s.dim {
                                e.terms.push((c + k, -f.gradient[3 * i + k]));
                            }
                        }
                    }
                    e.terms.push((socp.slack(self.slack_weight), -1.0));
                    socp.nonpositive(&e);
                }
            }
        }
    }
}

/// The face most separating the segment `[x, y]`: the largest `min(nᵀx − d, nᵀy − d)`.
fn most_separating_face(faces: &[(Vec3, f64)], x: &Vec3, y: &Vec3) -> Option<(Vec3, f64)> {
    faces
        .iter()
        .max_by(|f, g| {
            let sf = (f.0.dot(x) - f.1).min(f.0.dot(y) - f.1);
            let sg = (g.0.dot(x) - g.1).min(g.0.dot(y) - g.1);
            sf.total_cmp(&sg)
        })
        .copied()
}

/// The quadratic model's matrix `B` (upper triangle, CSC) over the first `nv` variables, of an
/// objective whose model is banded per agent and coordinate.
fn hessian(layout: &FreePoints, model: &[(f64, usize)], n_total: usize) -> CscMatrix<f64> {
    let (mut i, mut j, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for (p, c) in layout.columns() {
        for &(coef, lag) in model {
            let Some(c2) = layout.column(PointRef {
                agent: p.agent,
                step: p.step + lag,
            }) else {
                continue;
            };
            for k in 0..layout.dim {
                i.push(c + k);
                j.push(c2 + k);
                v.push(coef);
            }
        }
    }
    CscMatrix::new_from_triplets(n_total, n_total, i, j, v)
}

fn objective_at(objective: &dyn Objective, x: &[Vec3], grad: &mut [Vec3]) -> f64 {
    objective.value_gradient(x, grad)
}

/// The step a round's SOCP found.
struct RoundStep {
    /// Over the free variables.
    d: Vec<f64>,
    /// The largest slack.
    max_slack: f64,
    /// How much the step lowers the objective's quadratic model (`−gᵀd − ½dᵀBd`).
    model_decrease: f64,
}

/// One SOCP of [`round`] under `model`'s rows.
fn solve_round(
    model: &Model,
    grad: &[Vec3],
    objective: &dyn Objective,
    ch: &Choices,
    settings: &RefineSettings,
) -> Result<Option<RoundStep>, RefineError> {
    let (s, layout, delta) = (model.s, model.layout, model.delta);
    let nv = layout.n_vars;
    let mut socp = Socp::new(nv);
    for (p, c) in layout.columns() {
        for k in 0..s.dim {
            socp.q[c + k] = grad[p.agent * (s.steps + 1) + p.step][k];
        }
    }
    model.velocity(&mut socp);
    model.boundary(&mut socp);
    model.obstacles(&mut socp);
    model.separations(&mut socp);
    model.windows(&mut socp, ch);
    if settings.reachability {
        model.reachability(&mut socp, ch);
    }
    // trust region |d_i| ≤ Δ (no rows when Δ spans the world: the boundary rows bound every
    // point then), slacks ≥ 0
    let trust_rows = if delta < s.world_size() { 0..nv } else { 0..0 };
    for c in trust_rows {
        for sign in [1.0, -1.0] {
            socp.nonpositive(&Affine {
                terms: vec![(c, sign)],
                constant: -delta,
            });
        }
    }
    for c in nv..socp.n {
        socp.nonpositive(&Affine {
            terms: vec![(c, -1.0)],
            constant: 0.0,
        });
    }
    let p = hessian(layout, &objective.hessian_model(), socp.n);
    let a = CscMatrix::new_from_triplets(socp.rows, socp.n, socp.ai, socp.aj, socp.av);
    let ip = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(100)
        .build()
        .map_err(|e| RefineError::Solver(e.to_string()))?;
    let mut solver = DefaultSolver::new(&p, &socp.q, &a, &socp.b, &socp.cones, ip)
        .map_err(|e| RefineError::Solver(e.to_string()))?;
    solver.solve();
    let info = &solver.info;
    match solver.solution.status {
        IpStatus::Solved | IpStatus::AlmostSolved => {}
        // stopped short of the duality-gap tolerance at a primal-feasible point (on the
        // largest fleets the gap stalls at ~1e-4 of an objective whose scale is the step's
        // decrease, near zero): the step is usable, and the merit test judges it
        IpStatus::NumericalError | IpStatus::InsufficientProgress | IpStatus::MaxIterations
            if info.res_primal <= 1e-7 && solver.solution.x.iter().all(|v| v.is_finite()) => {}
        other => {
            if std::env::var_os("COPLAN_TRACE_REFINE").is_some() {
                eprintln!(
                    "refine: the SOCP ({} variables, {} rows) ended {other:?} after {} iterations",
                    socp.n, socp.rows, info.iterations
                );
            }
            return Ok(None);
        }
    }
    let v = &solver.solution.x;
    let max_slack = v[nv..].iter().copied().fold(0.0, f64::max);
    // the model's objective change: Clarabel's objective less the slacks' cost
    let slack_cost: f64 = (nv..socp.n).map(|c| socp.q[c] * v[c]).sum();
    Ok(Some(RoundStep {
        d: v[..nv].to_vec(),
        max_slack,
        model_decrease: slack_cost - solver.solution.obj_val,
    }))
}

/// Refines `positions` (agent-major, start and goal included) under the choices `ch`.
pub fn refine(
    s: &Scenario,
    objective: &dyn Objective,
    positions: &[Vec3],
    ch: &Choices,
    settings: &RefineSettings,
) -> Result<Refined, RefineError> {
    let x = positions.to_vec();
    let mut grad = vec![Vec3::zeros(); x.len()];
    let value = objective_at(objective, &x, &mut grad);
    let viol = violations(s, &x, ch, settings.reachability);
    let settings = &penalty_scaled(s, settings, &grad, value);
    let mut out = Refined {
        positions: x.clone(),
        rounds: 0,
        objective_before: value,
        objective: value,
        max_slack: viol.max,
        violation_sum: viol.sum,
        stationary: false,
    };
    if s.steps < 2 {
        out.stationary = true;
        return Ok(out);
    }
    let run = Refinement {
        s,
        objective,
        ch,
        settings,
        free: FreePoints::new(s, settings.moving_agents.as_deref()),
        // what the agents that do not move break, no round can mend: the stopping test
        // allows it
        fixed_violation: settings.moving_agents.as_deref().map_or(0.0, |moving| {
            fixed_violation(s, &x, ch, settings.reachability, moving)
        }),
        trace: std::env::var_os("COPLAN_TRACE_REFINE").is_some(),
    };
    let mut at = Current {
        trial: x.clone(),
        grad_trial: grad.clone(),
        x,
        grad,
        value,
        viol,
    };
    let delta = settings.trust_fraction * s.world_size();
    (out.rounds, out.stationary) = run.rounds(&mut at, delta)?;
    out.positions = at.x;
    out.objective = at.value;
    out.max_slack = at.viol.max;
    out.violation_sum = at.viol.sum;
    Ok(out)
}

/// What stays fixed through a refinement's rounds.
struct Refinement<'a> {
    s: &'a Scenario,
    objective: &'a dyn Objective,
    ch: &'a Choices,
    settings: &'a RefineSettings,
    free: FreePoints,
    /// The largest violation of a constraint of agents that do not move.
    fixed_violation: f64,
    trace: bool,
}

/// The refinement's current point, and the buffers of a trial step.
struct Current {
    x: Vec<Vec3>,
    grad: Vec<Vec3>,
    value: f64,
    viol: Violations,
    trial: Vec<Vec3>,
    grad_trial: Vec<Vec3>,
}

impl Refinement<'_> {
    /// The SOCP rounds from `at` with trust region `delta`, until the stopping test, the round
    /// limit, or three solver failures in a row: the rounds solved and whether it stopped
    /// stationary.
    fn rounds(&self, at: &mut Current, mut delta: f64) -> Result<(usize, bool), RefineError> {
        let (s, settings) = (self.s, self.settings);
        let (mut rounds, mut failures) = (0, 0);
        while rounds < settings.max_rounds && failures < 3 {
            rounds += 1;
            let t_round = std::time::Instant::now();
            let solved = self.round(&at.x, &at.grad, delta)?;
            let Some(step) = solved else {
                // the interior-point solver gave up (e.g. a start that breaks a constraint
                // without slack by more than the trust region can repair): a smaller step
                failures += 1;
                delta *= 0.5;
                continue;
            };
            failures = 0;
            let small = settings.rel_tol * at.value.abs().max(1e-12);
            if self.feasible(&at.viol) && step.model_decrease <= small {
                // a feasible point where the model itself promises less than the stopping
                // test's decrease: stationary (more rounds would be rejected at rounding level)
                return Ok((rounds, true));
            }
            match self.try_step(at, &step, delta, small) {
                Some(stationary) => {
                    if self.trace {
                        eprintln!(
                            "refine round {rounds}: SOCP {:.1} ms, objective {:.6}, model slack {:.1e}, violation {:.1e}, trust {:.3}",
                            t_round.elapsed().as_secs_f64() * 1e3,
                            at.value,
                            step.max_slack,
                            at.viol.max,
                            delta
                        );
                    }
                    if stationary {
                        return Ok((rounds, true));
                    }
                }
                None => {
                    // the model overestimated the decrease (a nonquadratic objective): shrink
                    delta *= 0.5;
                    if delta < 1e-6 * s.world_size() {
                        return Ok((rounds, true));
                    }
                }
            }
        }
        Ok((rounds, false))
    }

    /// Solves one SOCP round from `x0`; returns the step, or `None` when the solver did not
    /// solve it. Rows farther than a few steps of motion from the current point are left out
    /// until a step breaks them ([`Forced`]); after two such repairs every row the trust region
    /// can reach is written.
    fn round(
        &self,
        x0: &[Vec3],
        grad: &[Vec3],
        delta: f64,
    ) -> Result<Option<RoundStep>, RefineError> {
        let (s, ch, settings) = (self.s, self.ch, self.settings);
        let motion = s.agents.iter().map(|a| a.vmax).fold(0.0, f64::max) * s.dt;
        let mut forced = Forced::default();
        let mut trial = x0.to_vec();
        let reach = delta * (s.dim as f64).sqrt();
        for attempt in 0.. {
            let model = Model {
                s,
                layout: &self.free,
                x0,
                delta,
                slack_weight: settings.slack_weight,
                near: if attempt < 2 {
                    (4.0 * motion).min(reach)
                } else {
                    reach
                },
                forced: &forced,
            };
            let Some(step) = solve_round(&model, grad, self.objective, ch, settings)? else {
                return Ok(None);
            };
            if model.near >= model.reach() {
                return Ok(Some(step));
            }
            step_to(model.layout, x0, &step.d, &mut trial);
            let broken = model.broken_rows(&trial, ch, settings.reachability);
            if broken.obstacles.is_empty()
                && broken.separations.is_empty()
                && broken.reachability.is_empty()
            {
                return Ok(Some(step));
            }
            forced.obstacles.extend(broken.obstacles);
            forced.separations.extend(broken.separations);
            forced.reachability.extend(broken.reachability);
        }
        unreachable!("the third attempt writes every row")
    }

    /// Whether `viol` meets every constraint (but what the agents that do not move break).
    fn feasible(&self, viol: &Violations) -> bool {
        viol.max <= self.fixed_violation.max(1e-7)
    }

    /// Takes `step` from `at` when the exact-penalty merit on the true constraints (not the
    /// model's slack) does not increase: `Some(stationary)`, stationary when the stopping test
    /// is met; `None` (the point unchanged) when the merit rose.
    fn try_step(&self, at: &mut Current, step: &RoundStep, delta: f64, small: f64) -> Option<bool> {
        let (s, settings) = (self.s, self.settings);
        step_to(&self.free, &at.x, &step.d, &mut at.trial);
        let new_value = objective_at(self.objective, &at.trial, &mut at.grad_trial);
        let new_viol = violations(s, &at.trial, self.ch, settings.reachability);
        let merit_old = at.value + settings.slack_weight * at.viol.sum;
        let merit_new = new_value + settings.slack_weight * new_viol.sum;
        if merit_new > merit_old + 1e-12 * merit_old.abs().max(1.0) {
            return None;
        }
        let decrease = merit_old - merit_new;
        // a round that mends violations lowers the merit a lot and the objective not at all:
        // when its step, optimal for the model, stayed well inside the trust region, the
        // next round has nothing left to gain either
        let objective_settled =
            (at.value - new_value).abs() <= small && step.d.iter().all(|v| v.abs() < 0.5 * delta);
        std::mem::swap(&mut at.x, &mut at.trial);
        std::mem::swap(&mut at.grad, &mut at.grad_trial);
        at.value = new_value;
        at.viol = new_viol;
        Some(self.feasible(&at.viol) && (decrease.abs() <= small || objective_settled))
    }
}

/// The settings with the exact penalty's weight scaled: the penalty must outweigh the
/// constraints' multipliers, which scale like the objective's gradient, so the weight is
/// relative to it (a 100 km world has gradients 10^5 times a 1 m one's).
fn penalty_scaled(
    s: &Scenario,
    settings: &RefineSettings,
    grad: &[Vec3],
    value: f64,
) -> RefineSettings {
    let grad_scale = grad
        .iter()
        .map(|g| g.amax())
        .fold(value.abs() / s.world_size(), f64::max)
        .max(1.0);
    RefineSettings {
        slack_weight: settings.slack_weight * grad_scale,
        ..settings.clone()
    }
}

/// `trial = x + d` on the free points (`d` over the free variables).
fn step_to(layout: &FreePoints, x: &[Vec3], d: &[f64], trial: &mut [Vec3]) {
    let n = layout.steps + 1;
    for (p, c) in layout.columns() {
        let i = p.agent * n + p.step;
        for k in 0..layout.dim {
            trial[i][k] = x[i][k] + d[c + k];
        }
    }
}

/// The reachability intervals `(agent, from_step, to_step)` that `x` does not clear under `ch`.
fn blocking_intervals(s: &Scenario, x: &[Vec3], ch: &Choices) -> Vec<(usize, usize, usize)> {
    let n = s.steps + 1;
    let mut out = Vec::new();
    for (a, agent) in s.agents.iter().enumerate() {
        for w in observation_steps(s, ch, a).windows(2) {
            let need = agent.vmax * (w[1] - w[0]) as f64 * s.dt + 2.0 * s.security.margin;
            let short = s.forbidden.iter().any(|z| {
                min_focal_sum(&z.zone, &x[a * n + w[0]], &x[a * n + w[1]]).phi < need - 1e-7
            });
            if short {
                out.push((a, w[0], w[1]));
            }
        }
    }
    out
}

/// Window-step repair, for a refinement that stops with a reachability interval it cannot clear
/// (its length, fixed by the window steps chosen, is the problem: e.g. a meeting placed at the
/// goal step leaves the whole horizon unobserved). The co-observations and scheduled sensor
/// observations at the ends of a blocking interval are moved to other steps of their windows,
/// the candidates tried in order of the longest observation gap they leave (as
/// [`balanced_choices`] scores them), each with a few refinement rounds; a candidate is kept when
/// it lowers the sum of violations. At most `budget` candidates are tried.
pub fn repair_windows(
    s: &Scenario,
    objective: &dyn Objective,
    start: Refined,
    ch: &Choices,
    settings: &RefineSettings,
    budget: usize,
) -> Result<(Refined, Choices), RefineError> {
    let n_scheduled: usize = s.sensors.iter().map(|k| k.agents.len()).sum();
    let (mut best, mut best_ch) = (start, ch.clone());
    let mut tries = 0;
    let gap = |c: &Choices, a: usize| {
        observation_steps(s, c, a)
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    };
    while best.max_slack > 1e-7 && tries < budget {
        let mut candidates: Vec<(usize, Choices)> = Vec::new();
        for (a, j1, j2) in blocking_intervals(s, &best.positions, &best_ch) {
            for (i, c) in s.schedule.iter().enumerate() {
                let now = best_ch.schedule[i];
                if c.agents.contains(&a) && (now == j1 || now == j2) {
                    for j in (c.steps.0..=c.steps.1).filter(|&j| j != now) {
                        let mut cand = best_ch.clone();
                        cand.schedule[i] = j;
                        let score = gap(&cand, c.agents[0]).max(gap(&cand, c.agents[1]));
                        candidates.push((score, cand));
                    }
                }
            }
            for i in 0..n_scheduled {
                let (b, k, now) = {
                    let o = best_ch.sensors[i];
                    (o.agent, o.sensor, o.step)
                };
                if b == a && (now == j1 || now == j2) {
                    let w = s.sensors[k].steps;
                    for j in (w.0..=w.1).filter(|&j| j != now) {
                        let mut cand = best_ch.clone();
                        cand.sensors[i].step = j;
                        candidates.push((gap(&cand, a), cand));
                    }
                }
            }
        }
        candidates.sort_by_key(|c| c.0);
        let mut improved = false;
        for (_, cand) in candidates.into_iter().take(8) {
            if tries >= budget {
                break;
            }
            tries += 1;
            let short = RefineSettings {
                max_rounds: 6,
                ..settings.clone()
            };
            let r = refine(s, objective, &best.positions, &cand, &short)?;
            if r.violation_sum < 0.9 * best.violation_sum {
                best = r;
                best_ch = cand;
                improved = true;
                break;
            }
        }
        if !improved {
            break;
        }
    }
    if best.max_slack <= 1e-7 {
        // polish the repaired structure to a stationary point
        best = refine(s, objective, &best.positions, &best_ch, settings)?;
    }
    Ok((best, best_ch))
}

/// Sum and largest of the constraints' true violations, in the refinement's units (metres; a
/// focal shortfall `2a + 2m − φ` for reachability), with the same tightening as the SOCP.
struct Violations {
    sum: f64,
    max: f64,
}

fn violations(s: &Scenario, x: &[Vec3], ch: &Choices, reachability: bool) -> Violations {
    let mut v = Violations { sum: 0.0, max: 0.0 };
    for_each_violation(s, x, ch, reachability, |_, e| {
        v.sum += e;
        v.max = v.max.max(e);
    });
    v
}

/// The largest violation at `x` of the refinement's (tightened) constraints under `ch`, metres
/// (zero when every one is met).
pub fn max_violation(s: &Scenario, x: &[Vec3], ch: &Choices, reachability: bool) -> f64 {
    violations(s, x, ch, reachability).max
}

/// The largest violation at `x` of a constraint that involves none of the `moving` agents.
fn fixed_violation(
    s: &Scenario,
    x: &[Vec3],
    ch: &Choices,
    reachability: bool,
    moving: &[bool],
) -> f64 {
    let mut max = 0.0_f64;
    for_each_violation(s, x, ch, reachability, |agents, e| {
        if !agents.iter().any(|&a| moving[a]) {
            max = max.max(e);
        }
    });
    max
}

/// The agents a re-plan from `x` has to move: every agent in `touched` (e.g. those whose start
/// or goal moved) or with a constraint `x` breaks (by more than `tol`; both agents of a
/// co-observation or a separation), and their partners in the schedule (a moved meeting moves
/// both). All false when nothing is touched and `x` meets every constraint.
pub fn agents_to_replan(
    s: &Scenario,
    x: &[Vec3],
    ch: &Choices,
    reachability: bool,
    tol: f64,
    touched: Vec<bool>,
) -> Vec<bool> {
    let mut broken = touched;
    for_each_violation(s, x, ch, reachability, |agents, e| {
        if e > tol {
            for &a in agents {
                broken[a] = true;
            }
        }
    });
    let mut moving = broken.clone();
    for c in &s.schedule {
        let [a, b] = c.agents;
        if broken[a] || broken[b] {
            (moving[a], moving[b]) = (true, true);
        }
    }
    moving
}

/// Calls `f(agents, e)` for every violation `e > 0` of the refinement's (tightened)
/// constraints at `x`, with the agents it involves.
fn for_each_violation(
    s: &Scenario,
    x: &[Vec3],
    ch: &Choices,
    reachability: bool,
    mut f: impl FnMut(&[usize], f64),
) {
    let n = s.steps + 1;
    let m = s.security.margin;
    let at = |a: usize, j: usize| x[a * n + j];
    let mut add = |agents: &[usize], e: f64| {
        if e > 0.0 {
            f(agents, e);
        }
    };
    for (a, agent) in s.agents.iter().enumerate() {
        let limit = agent.vmax * s.dt * (1.0 - 1e-4);
        for j in 0..s.steps {
            let (p, q) = (at(a, j), at(a, j + 1));
            add(&[a], (q - p).norm() - limit);
            if j > 0 {
                add(&[a], s.boundary.signed_distance(&p) + m);
            }
            for o in &s.obstacles {
                add(&[a], m - best_separation(&o.zone, &p, &q));
            }
        }
    }
    if s.separation > 0.0 {
        for b in 0..s.agents.len() {
            for a in 0..b {
                for j in 0..s.steps {
                    let (p, q) = (at(a, j) - at(b, j), at(a, j + 1) - at(b, j + 1));
                    add(&[a, b], s.separation - segment_distance_to_origin(&p, &q));
                }
            }
        }
    }
    for (w, &j) in s.waypoints.iter().zip(&ch.waypoints) {
        add(
            &[w.agent],
            (at(w.agent, j) - w.position).norm() - 0.5 * w.radius,
        );
    }
    let r = s.observation_radius;
    for (c, &j) in s.schedule.iter().zip(&ch.schedule) {
        let e = (at(c.agents[0], j) - at(c.agents[1], j)).norm() - (r - m).max(0.5 * r);
        add(&c.agents, e);
    }
    for &crate::scenario::SensorObservationAt {
        agent: a,
        sensor: k,
        step: j,
    } in &ch.sensors
    {
        let sen = &s.sensors[k];
        add(
            &[a],
            (at(a, j) - sen.position).norm() - (sen.radius - m).max(0.5 * sen.radius),
        );
    }
    if reachability {
        for a in 0..s.agents.len() {
            for w in observation_steps(s, ch, a).windows(2) {
                for z in &s.forbidden {
                    add(&[a], focal_shortfall(s, x, a, (w[0], w[1]), &z.zone));
                }
            }
        }
    }
}

/// The distance from the origin to the segment `[p, q]`.
fn segment_distance_to_origin(p: &Vec3, q: &Vec3) -> f64 {
    closest_on_segment(&Vec3::zeros(), p, q).norm()
}

/// The largest separation `min(nᵀp − d, nᵀq − d)` of the segment `[p, q]` over the obstacle's
/// faces (positive: the whole segment is beyond one face, so outside the obstacle).
fn best_separation(zone: &Zone, p: &Vec3, q: &Vec3) -> f64 {
    let sep = |n: &Vec3, d: f64| (n.dot(p) - d).min(n.dot(q) - d);
    match zone {
        Zone::Polygon(poly) => (0..poly.vertices().len())
            .map(|i| {
                let (n, d) = poly.edge_halfplane(i);
                sep(&n, d)
            })
            .fold(f64::NEG_INFINITY, f64::max),
        Zone::Box { min, max } => box_halfspaces(min, max)
            .map(|(n, d)| sep(&n, d))
            .fold(f64::NEG_INFINITY, f64::max),
        _ => f64::INFINITY,
    }
}

/// An agent's observation steps under the choices (start and goal included), sorted.
fn observation_steps(s: &Scenario, ch: &Choices, a: usize) -> Vec<usize> {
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

/// `2a + 2m − φ` of agent `a`'s interval between observations at steps `from` and `to`
/// against `zone` at `x`: positive when the interval's ellipse, grown by the margin, meets the
/// zone.
fn focal_shortfall(
    s: &Scenario,
    x: &[Vec3],
    a: usize,
    (from, to): (usize, usize),
    zone: &Zone,
) -> f64 {
    let n = s.steps + 1;
    let need = s.agents[a].vmax * (to - from) as f64 * s.dt + 2.0 * s.security.margin;
    need - min_focal_sum(zone, &x[a * n + from], &x[a * n + to]).phi
}

/// The reachability shortfall of agent `a`'s intervals at `x` under `ch`: the sum over its
/// intervals and the zones of [`focal_shortfall`] where positive (zero: every interval is
/// clear).
fn reachability_shortfall(s: &Scenario, x: &[Vec3], ch: &Choices, a: usize) -> f64 {
    observation_steps(s, ch, a)
        .windows(2)
        .map(|w| {
            s.forbidden
                .iter()
                .map(|z| focal_shortfall(s, x, a, (w[0], w[1]), &z.zone).max(0.0))
                .sum::<f64>()
        })
        .sum()
}

/// Window steps for a warm start from `x` (a plan for a slightly different scenario): from
/// `ch` (each window's nearest step), every co-observation whose agents have an interval `x`
/// does not clear moves to the step of its window, among those where `x` meets it (to `tol`), that
/// lowers the two agents' reachability shortfall most (two passes, entries in order). A plan
/// that was secure under other window steps gets them back, so a re-plan moves only the
/// agents the change touches.
pub fn warm_choices(s: &Scenario, x: &[Vec3], mut ch: Choices, tol: f64) -> Choices {
    let n = s.steps + 1;
    let limit = (s.observation_radius - s.security.margin).max(0.5 * s.observation_radius) + tol;
    let mut shortfall: Vec<f64> = (0..s.agents.len())
        .map(|a| reachability_shortfall(s, x, &ch, a))
        .collect();
    for _pass in 0..2 {
        for (i, c) in s.schedule.iter().enumerate() {
            let [a, b] = c.agents;
            if shortfall[a] + shortfall[b] <= 0.0 {
                continue;
            }
            let (mut best, mut best_steps) = (shortfall[a] + shortfall[b], ch.schedule[i]);
            let mut best_pair = (shortfall[a], shortfall[b]);
            for step in c.steps.0..=c.steps.1 {
                if step == best_steps || (x[a * n + step] - x[b * n + step]).norm() > limit {
                    continue;
                }
                let old = std::mem::replace(&mut ch.schedule[i], step);
                let pair = (
                    reachability_shortfall(s, x, &ch, a),
                    reachability_shortfall(s, x, &ch, b),
                );
                ch.schedule[i] = old;
                if pair.0 + pair.1 < best {
                    (best, best_steps, best_pair) = (pair.0 + pair.1, step, pair);
                }
            }
            ch.schedule[i] = best_steps;
            (shortfall[a], shortfall[b]) = best_pair;
        }
    }
    ch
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

/// An initial guess that respects the time structure: from `positions` (e.g. the obstacle-aware
/// straight routes), one SOCP round with the length objective under the choices `ch`: every
/// meeting, waypoint and sensor observation at its chosen step, reachable at the agents'
/// speeds, and every reachability interval of `ch` clear of the zones (slack where that is
/// impossible). Without the reachability rows (before session 7) ADMM started from a point
/// that broke them by up to 0.4 m and, on a fleet of 100 robots × 400 steps, never got
/// feasible from it (529 iterations, about 100 s, before the second start).
pub fn timed_initial_guess(s: &Scenario, positions: &[Vec3], ch: &Choices) -> Vec<Vec3> {
    let length = crate::objective::length::SquaredLength {
        weight: 1.0,
        n_agents: s.agents.len(),
        steps: s.steps,
    };
    let settings = RefineSettings {
        max_rounds: 1,
        rel_tol: 1e-3,
        trust_fraction: 1.0,
        reachability: true,
        ..Default::default()
    };
    match refine(s, &length, positions, ch, &settings) {
        Ok(r) if r.max_slack.is_finite() => r.positions,
        _ => positions.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};

    /// The timed initial guess clears the reachability intervals of the window steps it was
    /// built for (its SOCP carries their rows), on generated scenarios whose planted plans
    /// show that the steps allow it: ADMM then starts without a reachability violation.
    #[test]
    fn the_timed_guess_clears_its_reachability_intervals() {
        let (mut clear, mut total) = (0, 0);
        for family in [
            Family::Lanes,
            Family::Corridor,
            Family::Patrol,
            Family::Passage,
        ] {
            for seed in 0..6 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                let ch = balanced_choices(&s);
                let start = crate::admm::problem::meeting_guess(&s, &ch);
                let before: f64 = (0..s.agents.len())
                    .map(|a| reachability_shortfall(&s, &start, &ch, a))
                    .sum();
                let guess = timed_initial_guess(&s, &start, &ch);
                let after: f64 = (0..s.agents.len())
                    .map(|a| reachability_shortfall(&s, &guess, &ch, a))
                    .sum();
                assert!(
                    after <= before + 1e-9,
                    "{family:?} {seed}: {before} -> {after}"
                );
                total += 1;
                clear += usize::from(after <= 1e-7);
            }
        }
        eprintln!("{clear} of {total} timed guesses clear every interval");
        assert!(clear * 10 >= total * 9, "only {clear} of {total} clear");
    }

    /// Two drones swapping heights straight through each other: the relative segment passes
    /// through the origin along z, and the separation row's normal is still a unit vector.
    #[test]
    fn a_vertical_crossing_gets_a_unit_separation_normal() {
        let g = generate(Family::Drones3d, 0);
        let text = g
            .toml
            .replacen("[motion]", "[motion]\nseparation = 0.01", 1);
        let s = Scenario::from_str(&text, "drones.toml", false).unwrap();
        assert!(s.dim == 3 && s.agents.len() >= 2 && s.separation == 0.01);
        let n = s.steps + 1;
        let mut x = crate::admm::problem::initial_guess(&s);
        let (low, high) = (Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, 1.0, 2.0));
        (x[1], x[2], x[n + 1], x[n + 2]) = (low, high, high, low);
        let forced = Forced::default();
        let model = Model {
            s: &s,
            layout: &FreePoints::new(&s, None),
            x0: &x,
            delta: 1.0,
            slack_weight: 1.0,
            near: 1.0,
            forced: &forced,
        };
        let (dist, normal) = model.separation_normal(0, 1, 1);
        assert_eq!(dist, 0.0);
        assert!((normal.norm() - 1.0).abs() < 1e-12, "{normal:?}");
    }

    /// The SOCP with the far rows left out until they break gives the step of the SOCP with
    /// every row the trust region reaches, to the interior-point precision (lazy constraint
    /// generation is exact), from the
    /// balanced straight-route start of generated scenarios with obstacles near the paths.
    #[test]
    fn lazy_rows_give_the_full_socp_step() {
        let mut compared = 0;
        for (family, seed) in (0..4).flat_map(|k| [(Family::Passage, k), (Family::Drones3d, k)]) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let x = crate::admm::problem::initial_guess(&s);
            let ch = balanced_choices(&s);
            let objective = crate::objective::length::SquaredLength {
                weight: 1.0,
                n_agents: s.agents.len(),
                steps: s.steps,
            };
            let mut grad = vec![Vec3::zeros(); x.len()];
            objective.value_gradient(&x, &mut grad);
            let settings = RefineSettings::default();
            let delta = settings.trust_fraction * s.world_size();
            let run = Refinement {
                s: &s,
                objective: &objective,
                ch: &ch,
                settings: &settings,
                free: FreePoints::new(&s, None),
                fixed_violation: 0.0,
                trace: false,
            };
            let lazy = run.round(&x, &grad, delta).unwrap();
            let forced = Forced::default();
            let mut full = Model {
                s: &s,
                layout: &run.free,
                x0: &x,
                delta,
                slack_weight: settings.slack_weight,
                near: 0.0,
                forced: &forced,
            };
            full.near = full.reach();
            let full = solve_round(&full, &grad, &objective, &ch, &settings).unwrap();
            let (Some(lazy), Some(full)) = (lazy, full) else {
                continue;
            };
            let (d_lazy, d_full) = (lazy.d, full.d);
            // the length objective is quadratic: its value at the step is the model's
            let value = |d: &[f64]| {
                let mut trial = x.clone();
                step_to(&FreePoints::new(&s, None), &x, d, &mut trial);
                objective_at(&objective, &trial, &mut grad.clone())
            };
            let (v_lazy, v_full) = (value(&d_lazy), value(&d_full));
            assert!(
                (v_lazy - v_full).abs() <= 1e-5 * v_full.abs(),
                "{family:?} {seed}: objective {v_lazy} with lazy rows, {v_full} with all"
            );
            let gap = d_lazy
                .iter()
                .zip(&d_full)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(gap < 1e-2, "{family:?} {seed}: steps differ by {gap:.2e} m");
            compared += 1;
        }
        assert!(compared >= 6, "only {compared} rounds solved");
    }
}
