//! C4: co-observations with time windows.

use super::waypoint::{windowed_project, windowed_violation};
use super::{ConstraintMap, PointRef, WindowChoice};
use crate::geometry::Vec3;

/// Stacked `D = [x_{a,j} − x_{b,j}]_{j ∈ window}`, ζ = `{ some block has |·| ≤ observation_radius }`.
/// Points are ordered `a_j0, b_j0, a_j1, b_j1, …`.
pub struct CoObservation {
    pub points: Vec<PointRef>,
    pub agents: [usize; 2],
    pub radius: f64,
    pub tightened: f64,
    pub choice: WindowChoice,
    pub name: String,
}

impl ConstraintMap for CoObservation {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3 * self.points.len() / 2
    }
    fn depends(&self, row: usize, point: usize) -> bool {
        row / 3 == point / 2
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let cols = pts.len() * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for b in 0..pts.len() / 2 {
            let d = pts[2 * b] - pts[2 * b + 1];
            for k in 0..3 {
                value[3 * b + k] = d[k];
                if k < dim {
                    jac[(3 * b + k) * cols + 2 * b * dim + k] = 1.0;
                    jac[(3 * b + k) * cols + (2 * b + 1) * dim + k] = -1.0;
                }
            }
        }
    }
    fn project(&mut self, v: &mut [f64]) {
        windowed_project(v, &Vec3::zeros(), self.tightened, &mut self.choice)
    }
    fn violation(&self, v: &[f64]) -> f64 {
        windowed_violation(v, &Vec3::zeros(), self.radius)
    }
    fn label(&self) -> String {
        self.name.clone()
    }
    fn chosen_step(&self) -> Option<usize> {
        Some(self.points[2 * self.choice.chosen].step)
    }
    fn lock_choice(&mut self) {
        self.choice.locked = true;
    }
}
