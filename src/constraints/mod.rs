//! The ADMM constraint abstraction (paper §II-B): each constraint is a map `D(x)` of a few
//! trajectory points, its Jacobian, and a projection onto a simple set ζ (3b).
//!
//! | kind | file | D(x) | ζ |
//! |---|---|---|---|
//! | C1 velocity | [`velocity`] | `x_{j+1} − x_j` | ball of radius `vmax dt` |
//! | C2 boundary, obstacles | [`region`] | `x_j` | inside the boundary / outside the obstacle |
//! | C3 waypoint | [`waypoint`] | `[x_j]_{j ∈ window}` | some block within the radius |
//! | C4 co-observation | [`coobservation`] | `[x_aj − x_bj]_{j ∈ window}` | some block in the observation ball |
//! | sensor observation | [`sensor`] | `[x_j]_{j ∈ window}` | some block within the sensor's radius |
//! | reachability | [`reachability`] | focal `φ − 2a`, or the paper's residuals (§IV) | `[margin, ∞)` or `{0}` |
//!
//! Start and goal are fixed: they are constants, not variables.

pub mod coobservation;
pub mod reachability;
pub mod region;
pub mod sensor;
pub mod sets;
pub mod velocity;
pub mod waypoint;

use crate::geometry::Vec3;

/// A trajectory point: `agent` at `step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PointRef {
    pub agent: usize,
    pub step: usize,
}

/// Where each agent's free points live in the stacked variable vector `x`.
#[derive(Clone, Debug)]
pub struct Layout {
    pub n_agents: usize,
    pub steps: usize,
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

/// A constraint map `D(x)` with its Jacobian and the projection onto its set (one per kind, see
/// the module table).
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
    /// Projects `v` onto ζ in place (3b). A set with a choice inside keeps its choice stable.
    fn project(&mut self, v: &mut [f64]);
    /// How far `v` is from the *untightened* set (metres), for the audit and the residuals.
    fn violation(&self, v: &[f64]) -> f64;
    /// A short description, e.g. `velocity r1 step 3`.
    fn label(&self) -> String;
    /// For windowed constraints: the step chosen in the window.
    fn chosen_step(&self) -> Option<usize> {
        None
    }
    /// Stops a windowed constraint from changing its choice.
    fn lock_choice(&mut self) {}
}

/// The choice of a block in a windowed constraint, stable across iterations: the choice moves to
/// another block only when that block is nearer its set by more than `hysteresis`.
#[derive(Clone, Debug)]
pub struct WindowChoice {
    pub chosen: usize,
    pub locked: bool,
    pub hysteresis: f64,
}

impl WindowChoice {
    pub fn update(&mut self, distances: &[f64]) {
        if self.locked {
            return;
        }
        let (best, d) = distances
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("a window has a step");
        if *d < distances[self.chosen] - self.hysteresis {
            self.chosen = best;
        }
    }
}
