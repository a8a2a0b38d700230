//! Convex regions: the forbidden zones ("safe zones") and obstacles of a scenario.

use super::{polygon::clip_segment, ConvexPolygon, Vec3};

/// A convex zone of the workspace.
///
/// A 2-D `box` of the scenario file becomes a [`Zone::Polygon`]; [`Zone::Box`] is the 3-D
/// axis-aligned box. A [`Zone::Halfspace`] is `{ p : nᵀp ≥ offset }` (the paper's plane, §IV-B,
/// seen as the region beyond it).
#[derive(Clone, Debug, PartialEq)]
pub enum Zone {
    /// A single point `q`.
    Point(Vec3),
    /// The halfspace `{p : nᵀp ≥ d}`.
    Halfspace {
        /// The unit normal `n`, pointing into the zone.
        normal: Vec3,
        /// The offset `d`.
        offset: f64,
    },
    /// A convex polygon (a vertical prism in 3-D).
    Polygon(ConvexPolygon),
    /// An axis-aligned box (3-D).
    Box {
        /// The lower corner.
        min: Vec3,
        /// The upper corner.
        max: Vec3,
    },
}

impl Zone {
    /// The nearest point of the closed zone to `p`.
    pub fn nearest_point(&self, p: &Vec3) -> Vec3 {
        match self {
            Zone::Point(q) => *q,
            Zone::Halfspace { normal, offset } => {
                let g = normal.dot(p) - offset;
                if g >= 0.0 {
                    *p
                } else {
                    p - g * normal / normal.norm_squared()
                }
            }
            Zone::Polygon(poly) => poly.nearest_point(p),
            Zone::Box { min, max } => p.sup(min).inf(max),
        }
    }

    /// The outward faces `(n, d)` of a polygon or box (its outside is the union of the
    /// halfspaces `nᵀx > d`); none for a point or a halfspace.
    pub fn outward_faces(&self) -> Vec<(Vec3, f64)> {
        match self {
            Zone::Polygon(p) => p.halfplanes().to_vec(),
            Zone::Box { min, max } => box_halfspaces(min, max).collect(),
            _ => Vec::new(),
        }
    }

    /// Euclidean distance from `p` to the closed zone (zero inside).
    pub fn distance(&self, p: &Vec3) -> f64 {
        (self.nearest_point(p) - p).norm()
    }

    /// Whether `p` is in the closed zone.
    pub fn contains(&self, p: &Vec3) -> bool {
        match self {
            Zone::Point(q) => p == q,
            Zone::Halfspace { normal, offset } => normal.dot(p) >= *offset,
            Zone::Polygon(poly) => poly.contains(p),
            Zone::Box { min, max } => (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]),
        }
    }

    /// Whether the segment `[p, q]` meets the closed zone.
    pub fn segment_intersects(&self, p: &Vec3, q: &Vec3) -> bool {
        match self {
            Zone::Point(z) => {
                let c = super::polygon::closest_on_segment(z, p, q);
                (c - z).norm() <= 1e-12 * (1.0 + z.norm())
            }
            Zone::Halfspace { normal, offset } => {
                normal.dot(p) >= *offset || normal.dot(q) >= *offset
            }
            Zone::Polygon(poly) => poly.segment_intersects(p, q),
            Zone::Box { min, max } => clip_segment(p, q, box_halfspaces(min, max)).is_some(),
        }
    }

    /// Signed distance: negative inside (depth), positive outside. For a point zone, the
    /// distance (never negative).
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        match self {
            Zone::Point(q) => (p - q).norm(),
            Zone::Halfspace { normal, offset } => (offset - normal.dot(p)) / normal.norm(),
            Zone::Polygon(poly) => poly.signed_distance(p),
            Zone::Box { min, max } => {
                let outside = self.distance(p);
                if outside > 0.0 {
                    outside
                } else {
                    -(0..3)
                        .map(|k| (p[k] - min[k]).min(max[k] - p[k]))
                        .fold(f64::INFINITY, f64::min)
                }
            }
        }
    }

    /// A short name of the zone kind, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Zone::Point(_) => "point",
            Zone::Halfspace { .. } => "halfspace",
            Zone::Polygon(_) => "polygon",
            Zone::Box { .. } => "box",
        }
    }
}

/// The six halfspaces `{x : nᵀx ≤ d}` of an axis-aligned box.
pub fn box_halfspaces(min: &Vec3, max: &Vec3) -> impl Iterator<Item = (Vec3, f64)> {
    let (min, max) = (*min, *max);
    (0..6).map(move |k| {
        let axis = k % 3;
        let mut n = Vec3::zeros();
        if k < 3 {
            n[axis] = 1.0;
            (n, max[axis])
        } else {
            n[axis] = -1.0;
            (n, -min[axis])
        }
    })
}
