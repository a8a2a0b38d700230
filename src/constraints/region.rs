//! C2: the workspace boundary and convex obstacles.

use super::{
    sets::{InsideRegion, OutsideZone, ProjectableSet},
    ConstraintMap, PointRef,
};
use crate::geometry::Vec3;

fn identity(pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
    jac.iter_mut().for_each(|v| *v = 0.0);
    for k in 0..3 {
        value[k] = pts[0][k];
        if k < dim {
            jac[k * dim + k] = 1.0;
        }
    }
}

/// `D = x_j`, ζ = the boundary shrunk by the margin.
pub struct InsideBoundary {
    pub point: [PointRef; 1],
    pub tightened: InsideRegion,
    pub exact: InsideRegion,
    pub name: String,
}

impl ConstraintMap for InsideBoundary {
    fn points(&self) -> &[PointRef] {
        &self.point
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        identity(pts, dim, value, jac)
    }
    fn project(&mut self, v: &mut [f64]) {
        self.tightened.project(v)
    }
    fn violation(&self, v: &[f64]) -> f64 {
        self.exact.distance(v)
    }
    fn label(&self) -> String {
        self.name.clone()
    }
}

/// `D = x_j`, ζ = the outside of the obstacle grown by the margin (nonconvex).
pub struct OutsideObstacle {
    pub point: [PointRef; 1],
    pub tightened: OutsideZone,
    pub name: String,
}

impl ConstraintMap for OutsideObstacle {
    fn points(&self) -> &[PointRef] {
        &self.point
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        identity(pts, dim, value, jac)
    }
    fn project(&mut self, v: &mut [f64]) {
        self.tightened.project(v)
    }
    fn violation(&self, v: &[f64]) -> f64 {
        // inside the obstacle: the depth (points on its boundary are allowed)
        let p = Vec3::new(v[0], v[1], v[2]);
        (-self.tightened.zone.signed_distance(&p)).max(0.0)
            * if self.tightened.zone.contains(&p) {
                1.0
            } else {
                0.0
            }
    }
    fn label(&self) -> String {
        self.name.clone()
    }
}
