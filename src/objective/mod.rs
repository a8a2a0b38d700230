//! Objectives Φ(x) of the x-update (3a): `exploration` (field uncertainty, the paper's task) and
//! `length`. See `docs/objective.md` for the model and the equations.

pub mod exploration;
pub mod length;

use crate::geometry::Vec3;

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
}

/// Sum of objectives.
pub struct Sum(pub Vec<Box<dyn Objective>>);

impl Objective for Sum {
    fn value_gradient(&self, points: &[Vec3], gradient: &mut [Vec3]) -> f64 {
        gradient.iter_mut().for_each(|g| *g = Vec3::zeros());
        let mut tmp = vec![Vec3::zeros(); gradient.len()];
        let mut total = 0.0;
        for o in &self.0 {
            total += o.value_gradient(points, &mut tmp);
            for (g, t) in gradient.iter_mut().zip(&tmp) {
                *g += t;
            }
        }
        total
    }
    fn hessian_model(&self) -> Vec<(f64, usize)> {
        self.0.iter().flat_map(|o| o.hessian_model()).collect()
    }
}
