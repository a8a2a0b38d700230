//! C1: velocity limits.

use super::{
    sets::{Ball, ProjectableSet},
    ConstraintMap, PointRef,
};
use crate::geometry::Vec3;

/// `D = x_{j+1} − x_j`, ζ = the ball of radius `vmax dt (1 − ε)` (ε a tiny tightening so that a
/// converged plan passes the untightened check).
pub struct Velocity {
    pub points: [PointRef; 2],
    pub limit: f64,
    pub tightened: f64,
    pub name: String,
}

impl ConstraintMap for Velocity {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let d = pts[1] - pts[0];
        let cols = 2 * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..3 {
            value[k] = if k < dim { d[k] } else { 0.0 };
            if k < dim {
                jac[k * cols + k] = -1.0;
                jac[k * cols + dim + k] = 1.0;
            }
        }
    }
    fn project(&mut self, v: &mut [f64]) {
        Ball {
            centre: Vec3::zeros(),
            radius: self.tightened,
        }
        .project(v)
    }
    fn violation(&self, v: &[f64]) -> f64 {
        (Vec3::new(v[0], v[1], v[2]).norm() - self.limit).max(0.0)
    }
    fn label(&self) -> String {
        self.name.clone()
    }
}
