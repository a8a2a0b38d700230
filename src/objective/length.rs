//! The `length` objective: `Φ = w Σ_i Σ_j |x_{i,j+1} − x_{i,j}|²` (sum of squared step lengths).

use super::Objective;
use crate::geometry::Vec3;

/// The `length` objective: `weight · Σ_i Σ_j |x_i,j+1 − x_i,j|²` (docs/objective.md).
#[derive(Clone, Copy, Debug)]
pub struct SquaredLength {
    /// The weight.
    pub weight: f64,
    /// The number of agents.
    pub n_agents: usize,
    /// The number of steps.
    pub steps: usize,
}

impl Objective for SquaredLength {
    /// `∂Φ/∂x_{ij} = 2w (2 x_{ij} − x_{i,j−1} − x_{i,j+1})` (one-sided at the ends).
    fn value_gradient(&self, points: &[Vec3], gradient: &mut [Vec3]) -> f64 {
        let n = self.steps + 1;
        let mut v = 0.0;
        gradient.iter_mut().for_each(|g| *g = Vec3::zeros());
        for a in 0..self.n_agents {
            for j in 0..self.steps {
                let d = points[a * n + j + 1] - points[a * n + j];
                v += d.norm_squared();
                gradient[a * n + j + 1] += 2.0 * self.weight * d;
                gradient[a * n + j] -= 2.0 * self.weight * d;
            }
        }
        self.weight * v
    }
    /// Exact Hessian: `2w (2 on the diagonal, −1 between consecutive steps)` (the diagonal is
    /// `2w` at the ends, which are fixed anyway; `4w` is an upper bound there too).
    fn hessian_model(&self) -> Vec<(f64, usize)> {
        vec![(4.0 * self.weight, 0), (-2.0 * self.weight, 1)]
    }
    fn exact_quadratic_model(&self) -> bool {
        true
    }
    /// A sum over agents: the same weight over the team's agents.
    fn for_agents(&self, agents: &[usize]) -> Option<Box<dyn Objective>> {
        Some(Box::new(SquaredLength {
            n_agents: agents.len(),
            ..*self
        }))
    }
}
