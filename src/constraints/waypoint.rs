//! C3: waypoints with time windows.

use super::{sets::project_onto_ball, ConstraintMap, PointRef, WindowChoice};
use crate::geometry::Vec3;

/// Stacked `D = [x_j]_{j ∈ window}` (3 rows per step), ζ = `{ some block j has |x_j − w| ≤ r }`.
///
/// ζ is a union of balls (nonconvex): the projection moves the chosen block onto its ball and
/// leaves the others, which is the nearest point of ζ when the chosen block is the nearest one;
/// the choice is kept stable ([`WindowChoice`]). Sensor observations are the same map with the
/// sensor's position and radius ([`super::sensor::SensorObservation`]).
pub struct WindowedVisit {
    pub points: Vec<PointRef>,
    pub position: Vec3,
    pub radius: f64,
    pub tightened: f64,
    pub choice: WindowChoice,
    pub name: String,
}

/// Shared by the windowed constraints: `D` is the stack of one 3-vector per point of the window,
/// each an affine function `x_j − c` of one point (or of a pair, for co-observations).
/// C3: a waypoint visit.
pub type WaypointVisit = WindowedVisit;

pub(crate) fn windowed_project(
    v: &mut [f64],
    centre: &Vec3,
    radius: f64,
    choice: &mut WindowChoice,
) {
    let blocks = v.len() / 3;
    let dist: Vec<f64> = (0..blocks)
        .map(|b| {
            ((Vec3::new(v[3 * b], v[3 * b + 1], v[3 * b + 2]) - centre).norm() - radius).max(0.0)
        })
        .collect();
    choice.update(&dist);
    let b = choice.chosen;
    let p = project_onto_ball(
        &Vec3::new(v[3 * b], v[3 * b + 1], v[3 * b + 2]),
        centre,
        radius,
    );
    v[3 * b..3 * b + 3].copy_from_slice(p.as_slice());
}

pub(crate) fn windowed_violation(v: &[f64], centre: &Vec3, radius: f64) -> f64 {
    (0..v.len() / 3)
        .map(|b| {
            ((Vec3::new(v[3 * b], v[3 * b + 1], v[3 * b + 2]) - centre).norm() - radius).max(0.0)
        })
        .fold(f64::INFINITY, f64::min)
}

impl ConstraintMap for WindowedVisit {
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
