//! Objectives Φ(x) of the x-update (3a): `exploration` (field uncertainty, the paper's task) and
//! `length`. See `docs/objective.md` for the model and the equations.

pub mod exploration;
pub mod length;

use crate::geometry::Vec3;
use crate::scenario::{ObjectiveKind, Scenario};
use exploration::FieldUncertainty;
use length::SquaredLength;

/// A smooth objective over all trajectory points (agent-major, `steps + 1` per agent).
pub trait Objective: Send + Sync {
    /// Φ and its gradient with respect to every point (fixed ones included; the solver ignores
    /// those).
    fn value_gradient(&self, points: &[Vec3], gradient: &mut [Vec3]) -> f64;
    /// The constant part of a Gauss-Newton Hessian model: `(coefficient, lag)` meaning the
    /// Hessian has `coefficient` on the diagonal (lag 0) or between steps `j` and `j + lag` of
    /// one agent, identical for every coordinate.
    fn hessian_model(&self) -> Vec<(f64, usize)> {
        Vec::new()
    }
    /// Whether [`Objective::hessian_model`] is the objective's exact Hessian (a quadratic
    /// objective). Then the refinement's SOCP model is exact and it runs to its stopping test,
    /// and the timed (shortest-path) start is tried first; otherwise the refinement is a few
    /// trust-region rounds and the plain routes start first. Default false.
    fn exact_quadratic_model(&self) -> bool {
        false
    }
    /// The same objective over some of the agents only (`agents`: indices ascending, as a team
    /// scenario lists them), for a team solved as a scenario of its own; `None` when a term
    /// couples agents (a shared field), so that the scenario is not split into teams. Default
    /// `None`.
    fn for_agents(&self, agents: &[usize]) -> Option<Box<dyn Objective>> {
        let _ = agents;
        None
    }
}

/// Sum of objectives.
pub struct Sum {
    parts: Vec<Box<dyn Objective>>,
    /// One part's gradient, kept between calls (allocated on the first call).
    scratch: std::sync::Mutex<Vec<Vec3>>,
}

impl Sum {
    /// The sum of `parts`.
    pub fn new(parts: Vec<Box<dyn Objective>>) -> Self {
        Self {
            parts,
            scratch: std::sync::Mutex::new(Vec::new()),
        }
    }
}

impl Objective for Sum {
    fn value_gradient(&self, points: &[Vec3], gradient: &mut [Vec3]) -> f64 {
        gradient.iter_mut().for_each(|g| *g = Vec3::zeros());
        let mut tmp = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        tmp.resize(gradient.len(), Vec3::zeros());
        let mut total = 0.0;
        for o in &self.parts {
            total += o.value_gradient(points, &mut tmp);
            for (g, t) in gradient.iter_mut().zip(tmp.iter()) {
                *g += t;
            }
        }
        total
    }
    fn hessian_model(&self) -> Vec<(f64, usize)> {
        self.parts.iter().flat_map(|o| o.hessian_model()).collect()
    }
    fn exact_quadratic_model(&self) -> bool {
        self.parts.iter().all(|o| o.exact_quadratic_model())
    }
    fn for_agents(&self, agents: &[usize]) -> Option<Box<dyn Objective>> {
        let parts = self
            .parts
            .iter()
            .map(|o| o.for_agents(agents))
            .collect::<Option<Vec<_>>>()?;
        Some(Box::new(Sum::new(parts)))
    }
}

/// The objective of a scenario: exploration (plus a small `length` term for smooth paths) or
/// length alone.
pub fn for_scenario(s: &Scenario) -> Box<dyn Objective> {
    let length = SquaredLength {
        weight: 1.0,
        n_agents: s.agents.len(),
        steps: s.steps,
    };
    match s.objective.kind {
        ObjectiveKind::Length => Box::new(length),
        ObjectiveKind::Exploration => Box::new(Sum::new(vec![
            Box::new(FieldUncertainty::new(s)),
            Box::new(SquaredLength {
                weight: s.objective.length_weight,
                ..length
            }),
        ])),
    }
}
