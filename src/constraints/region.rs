//! C2: the workspace boundary and convex obstacles.

use super::{
    sets::{InsideRegion, TightenedSet},
    Constraint, ConstraintMap, ConstraintSet, PointRef,
};
use crate::geometry::{Vec3, Zone};

/// `D = x_j` (3 rows; in 2-D the third is the point's constant z).
pub struct Position {
    /// The point `x_j`.
    pub point: [PointRef; 1],
}

impl ConstraintMap for Position {
    fn points(&self) -> &[PointRef] {
        &self.point
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        jac.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..3 {
            value[k] = pts[0][k];
            if k < dim {
                jac[k * dim + k] = 1.0;
            }
        }
    }
}

/// C2 inside the workspace: `D = x_j`, ζ = the boundary shrunk by the margin (`tightened`),
/// the violation measured against the boundary itself (`exact`).
pub fn inside_boundary(
    point: PointRef,
    tightened: InsideRegion,
    exact: InsideRegion,
    label: String,
) -> Constraint {
    Constraint::new(
        Position { point: [point] },
        TightenedSet::new(tightened, exact),
        label,
    )
}

/// C2 outside an obstacle: `D = x_j`, ζ = this set.
pub fn outside_obstacle(point: PointRef, set: OutsideObstacle, label: String) -> Constraint {
    Constraint::new(Position { point: [point] }, set, label)
}

/// ζ = the outside of a convex obstacle grown by the margin.
///
/// The outside of a convex obstacle is the union of the halfspaces beyond its faces
/// (`nᵢᵀx ≥ dᵢ + m`), a nonconvex set. The projection keeps one face chosen (initially the most
/// separating face at the initial guess) and projects onto that halfspace:
/// `Π(p) = p + (dᵢ + m − nᵢᵀp) nᵢ` when `nᵢᵀp < dᵢ + m`. While the point is clear of the obstacle
/// the choice moves to the most separating face when it beats the chosen one by more than the
/// hysteresis. Projecting on a fixed halfspace makes the iteration behave like a convex one and
/// keeps consecutive points on the same side (so their segment clears that face too); the nearest
/// point of the whole outside would jump across thin obstacles. Degenerate: a zone without faces
/// (a point or a halfspace is never an obstacle) leaves `v` unchanged.
///
/// **Touching obstacles** (the convex parts of a non-convex polygon, or obstacles a scenario lets
/// overlap): a face whose projection would put the point within the margin of a touching
/// obstacle (a *neighbour*) is no way out, and is chosen only when every face is like that.
/// Without this rule two parts that share an edge each choose the shared edge, and the point
/// stays between them, inside the union. A chosen face that leads into a neighbour is left for
/// the best face that does not, even while the point is inside.
pub struct OutsideObstacle {
    zone: Zone,
    faces: Vec<(Vec3, f64)>,
    neighbours: std::sync::Arc<[Zone]>,
    face: usize,
    margin: f64,
    hysteresis: f64,
}

impl OutsideObstacle {
    /// The outward faces `(nᵢ, dᵢ)` of a polygon or box obstacle, and the face most separating
    /// `at` chosen.
    pub fn new(zone: Zone, at: &Vec3, margin: f64) -> Self {
        Self::with_neighbours(zone, Vec::new(), at, margin)
    }

    /// [`OutsideObstacle::new`] for an obstacle that touches or overlaps `neighbours` (shared
    /// by every constraint of the obstacle).
    pub fn with_neighbours(
        zone: Zone,
        neighbours: impl Into<std::sync::Arc<[Zone]>>,
        at: &Vec3,
        margin: f64,
    ) -> Self {
        let faces = zone.outward_faces();
        let mut o = Self {
            zone,
            faces,
            neighbours: neighbours.into(),
            face: 0,
            margin,
            hysteresis: 0.05 * margin.max(1e-3),
        };
        o.face = o.most_separating(at).0;
        o
    }

    /// The chosen face.
    pub fn face(&self) -> usize {
        self.face
    }

    /// Whether projecting `p` onto face `i` puts it within the margin of a neighbour.
    fn leads_into_neighbour(&self, p: &Vec3, i: usize) -> bool {
        let (n, d) = self.faces[i];
        let g = n.dot(p) - d;
        let q = if g < self.margin {
            p + (self.margin - g) * n
        } else {
            *p
        };
        self.neighbours
            .iter()
            .any(|z| z.signed_distance(&q) < self.margin)
    }

    /// The most separating face among those that do not lead into a neighbour (among all when
    /// every face does), and its separation.
    fn most_separating(&self, p: &Vec3) -> (usize, f64) {
        let best = |allowed: &dyn Fn(usize) -> bool| {
            self.faces
                .iter()
                .enumerate()
                .filter(|(i, _)| allowed(*i))
                .map(|(i, (n, d))| (i, n.dot(p) - d))
                .max_by(|a, b| a.1.total_cmp(&b.1))
        };
        if !self.neighbours.is_empty() {
            if let Some(b) = best(&|i| !self.leads_into_neighbour(p, i)) {
                return b;
            }
        }
        best(&|_| true).unwrap_or((0, f64::INFINITY))
    }
}

impl ConstraintSet for OutsideObstacle {
    fn project(&mut self, v: &mut [f64]) {
        if self.faces.is_empty() {
            return;
        }
        let mut p = Vec3::new(v[0], v[1], v[2]);
        let (best, sep) = self.most_separating(&p);
        let (n, d) = self.faces[self.face];
        let current = n.dot(&p) - d;
        if sep >= self.margin && sep > current + self.hysteresis {
            self.face = best;
            return;
        }
        if best != self.face
            && !self.neighbours.is_empty()
            && self.leads_into_neighbour(&p, self.face)
        {
            self.face = best;
        }
        let (n, d) = self.faces[self.face];
        let current = n.dot(&p) - d;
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
    fn is_convex(&self) -> bool {
        false
    }
}
