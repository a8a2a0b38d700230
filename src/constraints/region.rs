//! C2: the workspace boundary and convex obstacles.

use super::{
    sets::{InsideRegion, ProjectableSet},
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

/// `D = x_j`, ζ = the outside of the obstacle grown by the margin.
///
/// The outside of a convex obstacle is the union of the halfspaces beyond its faces
/// (`nᵢᵀx ≥ dᵢ + m`), a nonconvex set. The projection keeps one face chosen (initially the most
/// separating face at the initial guess) and projects onto that halfspace:
/// `Π(p) = p + (dᵢ + m − nᵢᵀp) nᵢ` when `nᵢᵀp < dᵢ + m`. While the point is clear of the obstacle
/// the choice moves to the most separating face when it beats the chosen one by more than the
/// hysteresis. Projecting on a fixed halfspace makes the iteration behave like a convex one and
/// keeps consecutive points on the same side (so their segment clears that face too); the nearest
/// point of the whole outside would jump across thin obstacles.
pub struct OutsideObstacle {
    pub point: [PointRef; 1],
    pub zone: crate::geometry::Zone,
    pub faces: Vec<(Vec3, f64)>,
    pub face: usize,
    pub margin: f64,
    pub hysteresis: f64,
    pub name: String,
}

impl OutsideObstacle {
    /// The outward faces `(nᵢ, dᵢ)` of a polygon or box obstacle, and the face most separating
    /// `at`.
    pub fn new(
        point: PointRef,
        zone: crate::geometry::Zone,
        at: &Vec3,
        margin: f64,
        name: String,
    ) -> Self {
        use crate::geometry::Zone;
        let faces: Vec<(Vec3, f64)> = match &zone {
            Zone::Polygon(p) => (0..p.vertices().len())
                .map(|i| p.edge_halfplane(i))
                .collect(),
            Zone::Box { min, max } => crate::geometry::zone::box_halfspaces(min, max).collect(),
            _ => Vec::new(),
        };
        let mut o = Self {
            point: [point],
            zone,
            faces,
            face: 0,
            margin,
            hysteresis: 0.05 * margin.max(1e-3),
            name,
        };
        o.face = o.most_separating(at).0;
        o
    }

    fn most_separating(&self, p: &Vec3) -> (usize, f64) {
        self.faces
            .iter()
            .enumerate()
            .map(|(i, (n, d))| (i, n.dot(p) - d))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY))
    }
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
        let mut p = Vec3::new(v[0], v[1], v[2]);
        let (best, sep) = self.most_separating(&p);
        let (n, d) = self.faces[self.face];
        let current = n.dot(&p) - d;
        if sep >= self.margin && sep > current + self.hysteresis {
            self.face = best;
            return;
        }
        if current < self.margin {
            p += (self.margin - current) * n;
            v.copy_from_slice(p.as_slice());
        }
    }
    fn violation(&self, v: &[f64]) -> f64 {
        // inside the obstacle: the depth (points on its boundary are allowed)
        let p = Vec3::new(v[0], v[1], v[2]);
        if self.zone.contains(&p) {
            (-self.zone.signed_distance(&p)).max(0.0)
        } else {
            0.0
        }
    }
    fn label(&self) -> String {
        self.name.clone()
    }
}
