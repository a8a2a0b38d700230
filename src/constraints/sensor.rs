//! Sensor observations: a scheduled agent comes within a static sensor's radius in its window.

use super::waypoint::{windowed_project, windowed_violation};
use super::{ConstraintMap, PointRef, WindowChoice};
use crate::geometry::Vec3;

/// Stacked `D = [x_j]_{j ∈ window}`, ζ = `{ some block j has |x_j − s| ≤ r_s }`; like a waypoint
/// whose radius is the sensor's (see [`super::waypoint::WaypointVisit`]).
pub struct SensorObservation {
    pub points: Vec<PointRef>,
    pub sensor: usize,
    pub position: Vec3,
    pub radius: f64,
    pub tightened: f64,
    pub choice: WindowChoice,
    pub name: String,
}

impl ConstraintMap for SensorObservation {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3 * self.points.len()
    }
    fn depends(&self, row: usize, point: usize) -> bool {
        row / 3 == point
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let cols = pts.len() * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for (b, p) in pts.iter().enumerate() {
            for k in 0..3 {
                value[3 * b + k] = p[k];
                if k < dim {
                    jac[(3 * b + k) * cols + b * dim + k] = 1.0;
                }
            }
        }
    }
    fn project(&mut self, v: &mut [f64]) {
        windowed_project(v, &self.position, self.tightened, &mut self.choice)
    }
    fn violation(&self, v: &[f64]) -> f64 {
        windowed_violation(v, &self.position, self.radius)
    }
    fn label(&self) -> String {
        self.name.clone()
    }
    fn chosen_step(&self) -> Option<usize> {
        Some(self.points[self.choice.chosen].step)
    }
    fn lock_choice(&mut self) {
        self.choice.locked = true;
    }
}
