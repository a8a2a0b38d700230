//! Sets ζ that ADMM projects onto (3b). Each projection is the exact Euclidean nearest point.

use crate::geometry::{ConvexPolygon, Vec3};

/// A set you can project onto (OpEn's `Constraint`, Clarabel's cones).
pub trait ProjectableSet: Send + Sync {
    /// Replaces `v` by its nearest point in the set.
    fn project(&self, v: &mut [f64]);
    /// Euclidean distance from `v` to the set.
    fn distance(&self, v: &[f64]) -> f64 {
        let mut p = v.to_vec();
        self.project(&mut p);
        p.iter()
            .zip(v)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }
}

fn to_vec3(v: &[f64]) -> Vec3 {
    Vec3::new(
        v[0],
        v.get(1).copied().unwrap_or(0.0),
        v.get(2).copied().unwrap_or(0.0),
    )
}

fn write(v: &mut [f64], p: &Vec3) {
    for (k, x) in v.iter_mut().enumerate() {
        *x = p[k];
    }
}

/// The closed ball `{v : |v − c| ≤ r}`: `Π(v) = c + r (v − c)/|v − c|` when `|v − c| > r`, else `v`.
/// Degenerate: `r = 0` projects onto `c`.
#[derive(Clone, Debug)]
pub struct Ball {
    pub centre: Vec3,
    pub radius: f64,
}

pub fn project_onto_ball(v: &Vec3, centre: &Vec3, radius: f64) -> Vec3 {
    let d = v - centre;
    let n = d.norm();
    if n <= radius {
        *v
    } else if n == 0.0 {
        *centre
    } else {
        centre + d * (radius / n)
    }
}

impl ProjectableSet for Ball {
    fn project(&self, v: &mut [f64]) {
        let p = project_onto_ball(&to_vec3(v), &self.centre, self.radius);
        write(v, &p);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        ((to_vec3(v) - self.centre).norm() - self.radius).max(0.0)
    }
}

/// The half-line `[lower, ∞)` (scalar): `Π(v) = max(v, lower)`.
#[derive(Clone, Debug)]
pub struct HalfLine {
    pub lower: f64,
}

impl ProjectableSet for HalfLine {
    fn project(&self, v: &mut [f64]) {
        v[0] = v[0].max(self.lower);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        (self.lower - v[0]).max(0.0)
    }
}

/// The origin `{0}`: `Π(v) = 0` (the paper's (32), (53), (66)).
#[derive(Clone, Debug)]
pub struct Origin;

impl ProjectableSet for Origin {
    fn project(&self, v: &mut [f64]) {
        v.iter_mut().for_each(|x| *x = 0.0);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        v.iter().map(|x| x * x).sum::<f64>().sqrt()
    }
}

/// The inside of the workspace shrunk by a margin: a convex polygon (its edges moved inwards by
/// `margin`) or a box (`[min + m, max − m]`). Projection onto a convex polygon: the point itself
/// if inside, else the nearest point of its boundary. Degenerate: if the margin empties the
/// polygon, the unshrunk one is used.
#[derive(Clone, Debug)]
pub enum InsideRegion {
    Polygon(ConvexPolygon),
    Box { min: Vec3, max: Vec3 },
}

impl InsideRegion {
    pub fn shrunk_polygon(poly: &ConvexPolygon, margin: f64) -> Self {
        // the edge offset lives with the polygon (`ConvexPolygon::offset`)
        match poly.offset(-margin) {
            Ok(p) if margin > 0.0 => InsideRegion::Polygon(p),
            _ => InsideRegion::Polygon(poly.clone()),
        }
    }
}

impl ProjectableSet for InsideRegion {
    fn project(&self, v: &mut [f64]) {
        let p = to_vec3(v);
        let q = match self {
            InsideRegion::Polygon(poly) => {
                let q = poly.nearest_point(&p);
                Vec3::new(q.x, q.y, p.z)
            }
            InsideRegion::Box { min, max } => p.sup(min).inf(max),
        };
        write(v, &q);
    }
}
