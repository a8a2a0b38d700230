//! The constraints of the optimizer, one file per kind, each holding every face of its kind:
//! - its ADMM constraint (paper §II-B): a map `D(x)` of a few trajectory points with its
//!   Jacobian ([`ConstraintMap`]) and a simple set ζ that `D(x)` must lie in, with a projection
//!   onto it ([`ConstraintSet`], step (3b)); a [`Constraint`] pairs the two with its label and
//!   the observation or visit it realizes; and its builder from the [`Problem`];
//! - its rows in the refinement's SOCP (`socp_rows`, and for the screened kinds the lazy
//!   `broken_rows` test), written through a [`Linearization`];
//! - its exact violation at a point (`violation`/`violations`, metres, tightened as the SOCP),
//!   which the refinement's merit, its stopping test and the warm start's choice of agents use.
//!
//! This module lists the kinds in the order their constraints, rows and violations are written
//! ([`admm_base_constraints`], `socp_rows`, `broken_rows`, `for_each_violation`): adding
//! a kind means its file and a line in each list here.
//!
//! | kind | file | D(x) | ζ | convex |
//! |---|---|---|---|---|
//! | C1 velocity | [`velocity`] | `x_{j+1} − x_j` | ball of radius `vmax dt` | yes |
//! | C2 boundary | [`boundary`] | `x_j` | inside the boundary | yes |
//! | C2 obstacle | [`obstacle`] | `x_j` | outside the obstacle | no |
//! | C3 waypoint | [`waypoint`] | `[x_j]_{j ∈ window}` | some block within the radius | no |
//! | C4 co-observation | [`coobservation`] | `[x_aj − x_bj]_{j ∈ window}`, or split: `[x_aj; x_bj]_{j ∈ window}` | some block in the observation ball, or split: some pair within the radius | no |
//! | sensor observation | [`sensor`] | `[x_j]_{j ∈ window}` | some block within the sensor's radius | no |
//! | reachability | [`reachability`] | focal `φ − 2a`, or the paper's residuals (§IV) | `[margin, ∞)` or `{0}` | yes |
//!
//! Start and goal are fixed: they are constants, not variables.

#[cfg(test)]
mod agreement;
pub mod boundary;
pub mod coobservation;
pub mod obstacle;
pub mod reachability;
pub mod sensor;
pub mod separation;
pub mod sets;
pub mod velocity;
pub mod waypoint;

use crate::geometry::Vec3;
use crate::solve::choices::Choices;
pub use crate::solve::problem::PointRef;
use crate::solve::problem::Problem;
use crate::solve::socp::{
    linearization::{Forced, Linearization},
    Socp,
};

/// A constraint map `D(x)` and its Jacobian (one per kind, see the module table). Maps are
/// immutable: everything that changes during a solve lives in the [`ConstraintSet`].
pub trait ConstraintMap: Send + Sync {
    /// The trajectory points `D` depends on.
    fn points(&self) -> &[PointRef];
    /// The number of rows of `D`.
    fn rows(&self) -> usize;
    /// Whether row `row` depends on point `points()[point]` (the Jacobian's sparsity).
    fn depends(&self, _row: usize, _point: usize) -> bool {
        true
    }
    /// Evaluates `D` at the given point positions (in `points()` order) into `value` (`rows`),
    /// and its Jacobian into `jacobian`, dense row-major `rows × (points · dim)`. Every value
    /// and every Jacobian entry is written, zeros included: the ADMM workspace evaluates into
    /// a scratch that holds another constraint's values.
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jacobian: &mut [f64]);
}

/// The set ζ that a constraint's value `D(x)` must lie in, with the projection of step (3b).
///
/// ADMM projects onto a slightly *tightened* ζ (shrunk by the security margin) so that a
/// converged plan passes the exact check; [`ConstraintSet::violation`] measures the distance
/// to the exact (untightened) set. A nonconvex ζ (a union) keeps a choice of one of its
/// convex pieces stable across iterations and projects onto that piece.
pub trait ConstraintSet: Send + Sync {
    /// Projects `v` onto the (tightened) set in place.
    fn project(&mut self, v: &mut [f64]);
    /// How far `v` is from the *untightened* set (metres), for the audit and the residuals.
    fn violation(&self, v: &[f64]) -> f64;
    /// Whether the set is convex (so that its projection is the exact nearest point).
    fn is_convex(&self) -> bool;
    /// The block chosen in a windowed set (a union of one ball per step of a window).
    fn window(&self) -> Option<&WindowChoice> {
        None
    }
    /// The window choice, mutable (to lock it).
    fn window_mut(&mut self) -> Option<&mut WindowChoice> {
        None
    }
}

/// What a windowed constraint realizes when its chosen block holds: the schedule's observation,
/// the waypoint's visit or the sensor's observation it stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Realizes {
    /// Waypoint `index` of the scenario's `[[waypoints]]`.
    Waypoint {
        /// Index in the scenario's waypoints.
        index: usize,
    },
    /// Co-observation `index` of the scenario's `[[schedule]]`.
    CoObservation {
        /// Index in the scenario's schedule.
        index: usize,
    },
    /// An observation of `agent` by sensor `sensor` (a window of the sensor, or a planned one).
    Sensor {
        /// The agent observed.
        agent: usize,
        /// Index in the scenario's sensors.
        sensor: usize,
    },
}

/// A realized observation or visit: what a windowed constraint stands for, at the step its
/// window choice picked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Realized {
    /// What the constraint stands for.
    pub what: Realizes,
    /// The step chosen in the window.
    pub step: usize,
}

/// One constraint of the ADMM problem (3): the map `D`, the set ζ, a label for messages and,
/// for windowed constraints, what they realize.
pub struct Constraint {
    /// `D(x)` and its Jacobian.
    pub map: Box<dyn ConstraintMap>,
    /// ζ and its projection.
    pub set: Box<dyn ConstraintSet>,
    /// A short description, e.g. `velocity r1 step 3`.
    pub label: String,
    /// For a windowed constraint: what it stands for and the step of its window's first block.
    realizes: Option<(Realizes, usize)>,
}

impl Constraint {
    /// A constraint from its map, set and label.
    pub fn new(
        map: impl ConstraintMap + 'static,
        set: impl ConstraintSet + 'static,
        label: String,
    ) -> Self {
        Self {
            map: Box::new(map),
            set: Box::new(set),
            label,
            realizes: None,
        }
    }

    /// Marks a windowed constraint as standing for `what`; block `b` of its set is the step
    /// `first_step + b`.
    pub fn realizing(mut self, what: Realizes, first_step: usize) -> Self {
        self.realizes = Some((what, first_step));
        self
    }

    /// The observation or visit this constraint realizes at its current window choice.
    pub fn realized(&self) -> Option<Realized> {
        let (what, first) = self.realizes?;
        let chosen = self.set.window().map_or(0, WindowChoice::chosen);
        Some(Realized {
            what,
            step: first + chosen,
        })
    }

    /// Stops the set's window choice from changing (no-op for sets without one).
    pub fn lock(&mut self) {
        if let Some(w) = self.set.window_mut() {
            w.lock();
        }
    }
}

/// The choice of a block in a windowed set, stable across iterations: the choice moves to
/// another block only when that block is nearer its set by more than `hysteresis`, and never
/// once locked.
#[derive(Clone, Debug)]
pub struct WindowChoice {
    chosen: usize,
    locked: bool,
    hysteresis: f64,
}

impl WindowChoice {
    /// A free choice starting at block `chosen`.
    pub fn new(chosen: usize, hysteresis: f64) -> Self {
        Self {
            chosen,
            locked: false,
            hysteresis,
        }
    }

    /// A choice locked at block `chosen` from the start.
    pub fn fixed(chosen: usize) -> Self {
        Self {
            chosen,
            locked: true,
            hysteresis: 0.0,
        }
    }

    /// The chosen block.
    pub fn chosen(&self) -> usize {
        self.chosen
    }

    /// Whether the choice is locked.
    pub fn is_locked(&self) -> bool {
        self.locked
    }

    /// Locks the choice where it is.
    pub fn lock(&mut self) {
        self.locked = true;
    }

    /// Moves the choice to the block of least `distance(b)` (`b < blocks`) when that beats the
    /// current block's distance by more than the hysteresis. Ties keep the lowest block.
    pub fn update(&mut self, blocks: usize, distance: impl Fn(usize) -> f64) {
        if self.locked || blocks == 0 {
            return;
        }
        let (mut best, mut d_best) = (0, distance(0));
        let mut d_chosen = d_best;
        for b in 1..blocks {
            let d = distance(b);
            if b == self.chosen {
                d_chosen = d;
            }
            if d < d_best {
                (best, d_best) = (b, d);
            }
        }
        if d_best < d_chosen - self.hysteresis {
            self.chosen = best;
        }
    }
}

/// The points of agent `agent` over the window `range` of steps.
pub(crate) fn window_points(agent: usize, range: (usize, usize)) -> Vec<PointRef> {
    (range.0..=range.1)
        .map(|step| PointRef { agent, step })
        .collect()
}

/// The block of a window whose point is nearest its target (`target(b)`, the first on a tie).
pub(crate) fn nearest_block(points: &[Vec3], target: &dyn Fn(usize) -> f64) -> usize {
    (0..points.len())
        .min_by(|a, b| target(*a).total_cmp(&target(*b)))
        .unwrap_or(0)
}

/// The block of `step` in the window `steps`, when given and inside it.
pub(crate) fn given_block(step: Option<usize>, steps: (usize, usize)) -> Option<usize> {
    step.filter(|&j| (steps.0..=steps.1).contains(&j))
        .map(|j| j - steps.0)
}

/// A window choice's hysteresis: 5 % of the radius it is about.
pub(crate) fn hysteresis(radius: f64) -> f64 {
    0.05 * radius
}

/// The constraints ADMM carries whole, in order: per agent C1 (speed) and the boundary, then
/// C3 (waypoints), C4 (co-observations) and the sensor observations, the windowed ones' initial
/// steps from `start` when given (the steps an initial guess was built for), else each window's
/// nearest step at `positions` (agent-major points), the co-observations in the form `form`.
/// The obstacles, separations and reachability constraints are screened
/// (`solve::admm::screening`).
pub fn admm_base_constraints(
    problem: &Problem,
    positions: &[Vec3],
    start: Option<&Choices>,
    form: coobservation::CoObservationForm,
) -> Vec<Constraint> {
    let s = problem.scenario;
    let mut out = Vec::new();
    let regions = boundary::regions(s);
    for a in 0..s.agents.len() {
        out.extend((0..s.steps).filter_map(|j| velocity::admm_constraint(problem, a, j)));
        for step in 1..s.steps {
            let p = PointRef { agent: a, step };
            out.push(boundary::admm_constraint(problem, &regions, p));
        }
    }
    waypoint::admm_constraints(
        problem,
        positions,
        start.map(|c| &c.waypoints[..]),
        &mut out,
    );
    let schedule_start = start.map(|c| &c.schedule[..]);
    coobservation::admm_constraints(problem, positions, schedule_start, form, &mut out);
    sensor::admm_constraints(problem, positions, &mut out);
    out
}

/// Every kind's rows of one refinement round, in order (the reachability rows when
/// `reachability`).
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp, ch: &Choices, reachability: bool) {
    velocity::socp_rows(lin, socp);
    boundary::socp_rows(lin, socp);
    obstacle::socp_rows(lin, socp);
    separation::socp_rows(lin, socp);
    waypoint::socp_rows(lin, socp, ch);
    coobservation::socp_rows(lin, socp, ch);
    sensor::socp_rows(lin, socp, ch);
    if reachability {
        reachability::socp_rows(lin, socp, ch);
    }
}

/// The left-out rows that `trial` breaks (empty: the round's step is the full SOCP's), each
/// checked as the row it would have been, on the free points.
pub(crate) fn broken_rows(
    lin: &Linearization,
    trial: &[Vec3],
    ch: &Choices,
    reachability: bool,
) -> Forced {
    let mut out = Forced::default();
    obstacle::broken_rows(lin, trial, &mut out);
    separation::broken_rows(lin, trial, &mut out);
    if reachability {
        reachability::broken_rows(lin, trial, ch, &mut out);
    }
    out
}

/// Calls `f(agents, e)` for every violation `e > 0` of the optimizer's (tightened) constraints
/// at `x` under `ch`, with the agents it involves; the reachability intervals when
/// `reachability`.
pub(crate) fn for_each_violation(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    reachability: bool,
    mut f: impl FnMut(&[usize], f64),
) {
    let s = problem.scenario;
    let n = s.steps + 1;
    let at = |a: usize, j: usize| x[a * n + j];
    let mut add = |agents: &[usize], e: f64| {
        if e > 0.0 {
            f(agents, e);
        }
    };
    let mut near = Vec::new();
    for a in 0..s.agents.len() {
        for j in 0..s.steps {
            let (p, q) = (at(a, j), at(a, j + 1));
            add(&[a], velocity::violation(problem, a, &p, &q));
            if j > 0 {
                add(&[a], boundary::violation(problem, &p));
            }
            obstacle::candidates(problem, &p, &q, &mut near);
            for &o in &near {
                add(
                    &[a],
                    obstacle::violation(problem, &s.obstacles[o].zone, &p, &q),
                );
            }
        }
    }
    if s.separation > 0.0 {
        for b in 0..s.agents.len() {
            for a in 0..b {
                for j in 0..s.steps {
                    let (p, q) = (at(a, j) - at(b, j), at(a, j + 1) - at(b, j + 1));
                    add(&[a, b], separation::violation(problem, &p, &q));
                }
            }
        }
    }
    waypoint::violations(problem, x, ch, &mut add);
    coobservation::violations(problem, x, ch, &mut add);
    sensor::violations(problem, x, ch, &mut add);
    if reachability {
        reachability::violations(problem, x, ch, &mut add);
    }
}
