//! The ADMM constraint abstraction (paper §II-B): each constraint is a map `D(x)` of a few
//! trajectory points with its Jacobian ([`ConstraintMap`]), and a simple set ζ that `D(x)` must
//! lie in, with a projection onto it ([`ConstraintSet`], step (3b)). A [`Constraint`] pairs the
//! two with its label and the observation or visit it realizes.
//!
//! | kind | file | D(x) | ζ | convex |
//! |---|---|---|---|---|
//! | C1 velocity | [`velocity`] | `x_{j+1} − x_j` | ball of radius `vmax dt` | yes |
//! | C2 boundary | [`region`] | `x_j` | inside the boundary | yes |
//! | C2 obstacle | [`region`] | `x_j` | outside the obstacle | no |
//! | C3 waypoint | [`waypoint`] | `[x_j]_{j ∈ window}` | some block within the radius | no |
//! | C4 co-observation | [`coobservation`] | `[x_aj − x_bj]_{j ∈ window}` | some block in the observation ball | no |
//! | sensor observation | [`sensor`] | `[x_j]_{j ∈ window}` | some block within the sensor's radius | no |
//! | reachability | [`reachability`] | focal `φ − 2a`, or the paper's residuals (§IV) | `[margin, ∞)` or `{0}` | yes |
//!
//! Start and goal are fixed: they are constants, not variables.

pub mod coobservation;
pub mod reachability;
pub mod region;
pub mod sensor;
pub mod separation;
pub mod sets;
pub mod velocity;
pub mod waypoint;

use crate::geometry::Vec3;

/// A trajectory point: `agent` at `step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PointRef {
    /// The agent's index in the scenario.
    pub agent: usize,
    /// The time step, `0..=steps`.
    pub step: usize,
}

/// Where each agent's free points live in the stacked variable vector `x`.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Number of agents.
    pub n_agents: usize,
    /// Number of time steps (each agent has `steps + 1` points, the first and last fixed).
    pub steps: usize,
    /// Spatial dimension, 2 or 3.
    pub dim: usize,
}

impl Layout {
    /// Number of free variables: every agent's points 1..steps−1, `dim` coordinates each.
    pub fn n_vars(&self) -> usize {
        self.n_agents * (self.steps - 1) * self.dim
    }

    /// The first column of a free point, `None` for the fixed start and goal.
    pub fn column(&self, p: PointRef) -> Option<usize> {
        (p.step > 0 && p.step < self.steps)
            .then(|| (p.agent * (self.steps - 1) + p.step - 1) * self.dim)
    }
}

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
    /// and its Jacobian into `jacobian`, dense row-major `rows × (points · dim)`.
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
