//! Convex polygons in the plane (stored as 3-D points with `z = 0`).

use super::Vec3;

/// Why a vertex list is not a usable convex polygon.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PolygonError {
    /// Fewer than three vertices (the count).
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// Two consecutive vertices coincide (their indices).
    #[error("vertices {0} and {1} coincide")]
    RepeatedVertex(usize, usize),
    /// The vertices are collinear.
    #[error("the polygon has zero area")]
    ZeroArea,
    /// The polygon turns the other way at this vertex.
    #[error("the polygon is not convex (turns the other way at vertex {0})")]
    NotConvex(usize),
    /// The boundary winds around more than once.
    #[error("the polygon intersects itself (it winds around more than once)")]
    SelfIntersecting,
}

/// A convex polygon with counter-clockwise vertices (input in either orientation is accepted).
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPolygon {
    vertices: Vec<Vec3>,
    /// Edge `i`'s outward unit normal and offset ([`ConvexPolygon::edge_halfplane`]), computed
    /// once: the distance and containment tests run millions of times on a large fleet.
    halfplanes: Vec<(Vec3, f64)>,
}

fn cross2(a: &Vec3, b: &Vec3) -> f64 {
    a.x * b.y - a.y * b.x
}

impl ConvexPolygon {
    /// Validates and orients the polygon: at least 3 distinct vertices, non-zero area, every turn
    /// in the same direction (collinear vertices are allowed) and a total turning of exactly one
    /// full turn (which rejects star-shaped, self-intersecting vertex orders).
    pub fn new(points: &[[f64; 2]]) -> Result<Self, PolygonError> {
        let n = points.len();
        if n < 3 {
            return Err(PolygonError::TooFewVertices(n));
        }
        let mut v: Vec<Vec3> = points.iter().map(|p| Vec3::new(p[0], p[1], 0.0)).collect();
        let scale = v.iter().map(|p| p.norm()).fold(1.0, f64::max);
        // repeated vertices: sorted by x, each compared with the few that follow within the
        // tolerance (O(n log n); a 10^5-vertex polygon loads at once)
        let tol = 1e-12 * scale;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| v[a].x.total_cmp(&v[b].x));
        for (k, &i) in order.iter().enumerate() {
            for &j in order[k + 1..]
                .iter()
                .take_while(|&&j| v[j].x - v[i].x <= tol)
            {
                if (v[i] - v[j]).norm() <= tol {
                    return Err(PolygonError::RepeatedVertex(i.min(j), i.max(j)));
                }
            }
        }
        let area2: f64 = (0..n).map(|i| cross2(&v[i], &v[(i + 1) % n])).sum();
        if area2.abs() <= 1e-12 * scale * scale {
            return Err(PolygonError::ZeroArea);
        }
        if area2 < 0.0 {
            v.reverse();
        }
        let mut turning = 0.0;
        for i in 0..n {
            let e0 = v[(i + 1) % n] - v[i];
            let e1 = v[(i + 2) % n] - v[(i + 1) % n];
            let cr = cross2(&e0, &e1);
            if cr < -1e-12 * e0.norm() * e1.norm() {
                return Err(PolygonError::NotConvex((i + 1) % n));
            }
            turning += cr.atan2(e0.dot(&e1));
        }
        if (turning - std::f64::consts::TAU).abs() > 1e-6 {
            return Err(PolygonError::SelfIntersecting);
        }
        let halfplanes = (0..n)
            .map(|i| unit_halfplane(&v[i], &v[(i + 1) % n]))
            .collect();
        Ok(Self {
            vertices: v,
            halfplanes,
        })
    }

    /// The axis-aligned rectangle `[min, max]` as a polygon.
    pub fn rectangle(min: [f64; 2], max: [f64; 2]) -> Result<Self, PolygonError> {
        Self::new(&[
            [min[0], min[1]],
            [max[0], min[1]],
            [max[0], max[1]],
            [min[0], max[1]],
        ])
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// The edges `(v_i, v_{i+1})`, counter-clockwise.
    pub fn edges(&self) -> impl Iterator<Item = (Vec3, Vec3)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// The polygon with every edge moved outward by `d` (inward for `d < 0`): the lines
    /// `nᵢᵀp = dᵢ + d`, consecutive ones intersected. Grown (`d > 0`) it contains the Minkowski
    /// sum with the disc of radius `d` (its corners are sharp, not rounded: conservative for a
    /// robot footprint); shrunk it is exactly the points at least `−d` inside. An error when
    /// shrinking leaves nothing.
    pub fn offset(&self, d: f64) -> Result<ConvexPolygon, PolygonError> {
        let n = self.vertices.len();
        let lines: Vec<(Vec3, f64)> = (0..n)
            .map(|i| {
                let (nrm, off) = self.edge_halfplane(i);
                (nrm, off + d)
            })
            .collect();
        let mut pts = Vec::with_capacity(n);
        for i in 0..n {
            let (n0, d0) = lines[(i + n - 1) % n];
            let (n1, d1) = lines[i];
            let det = n0.x * n1.y - n0.y * n1.x;
            // nearly collinear edges (a turn under 1e-6 rad): their lines meet at a point that
            // rounding moves along them by ~1e-16/det, enough to make the polygon turn the
            // other way there; the vertex is left out, which cuts a sliver at most 1e-6 of the
            // edges' length thick
            if det.abs() < 1e-6 {
                if n0.dot(&n1) < 0.0 {
                    // not collinear but a needle's tip (the edges turn back): its offset corner
                    // lies beyond reach of rounding; leaving it out would cut the needle off
                    return Err(PolygonError::ZeroArea);
                }
                continue;
            }
            pts.push([(d0 * n1.y - d1 * n0.y) / det, (n0.x * d1 - n1.x * d0) / det]);
        }
        let out = ConvexPolygon::new(&pts)?;
        // a shrink past the inradius turns the polygon inside out: its edges then face inward
        if d < 0.0
            && out
                .vertices
                .iter()
                .any(|v| self.signed_distance(v) > d + 1e-9 * (1.0 + d.abs()))
        {
            return Err(PolygonError::ZeroArea);
        }
        Ok(out)
    }

    /// Outward unit normal and offset of edge `i`: the polygon is `∩_i { p : n_iᵀ p ≤ d_i }`.
    pub fn edge_halfplane(&self, i: usize) -> (Vec3, f64) {
        self.halfplanes[i]
    }

    /// Every edge's [`ConvexPolygon::edge_halfplane`], in order.
    pub fn halfplanes(&self) -> &[(Vec3, f64)] {
        &self.halfplanes
    }

    /// Signed distance to the boundary: negative inside, positive outside (2-D, `z` ignored).
    ///
    /// Inside, the polygon's complement is the union of the open halfplanes `nᵢᵀx > dᵢ`, so the
    /// distance to the boundary is `minᵢ (dᵢ − nᵢᵀp)`: the signed distance is `maxᵢ gᵢ`.
    /// Outside it is the distance to [`ConvexPolygon::nearest_point`].
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        let p = Vec3::new(p.x, p.y, 0.0);
        let g = self
            .halfplanes
            .iter()
            .map(|(n, d)| n.x * p.x + n.y * p.y - d)
            .fold(f64::NEG_INFINITY, f64::max);
        if g <= 0.0 {
            g
        } else {
            (self.nearest_point(&p) - p).norm()
        }
    }

    /// Whether `p` is in the closed polygon.
    pub fn contains(&self, p: &Vec3) -> bool {
        self.halfplanes
            .iter()
            .all(|(n, d)| n.x * p.x + n.y * p.y <= *d)
    }

    /// The nearest point of the polygon's boundary to `p`.
    pub fn nearest_boundary_point(&self, p: &Vec3) -> Vec3 {
        let p = Vec3::new(p.x, p.y, 0.0);
        self.nearest_on_edges(&p, |_| true)
    }

    /// The nearest point to the plane point `p` on the edges `i` that `keep(i)` admits (at
    /// least one).
    fn nearest_on_edges(&self, p: &Vec3, keep: impl Fn(usize) -> bool) -> Vec3 {
        let mut best = (f64::INFINITY, Vec3::zeros());
        for (i, (a, b)) in self.edges().enumerate() {
            if keep(i) {
                let c = closest_on_segment(p, &a, &b);
                let d2 = (c - p).norm_squared();
                if d2 < best.0 {
                    best = (d2, c);
                }
            }
        }
        best.1
    }

    /// The nearest point of the closed polygon to `p` (`p` itself when inside).
    ///
    /// With `gᵢ = nᵢᵀp − dᵢ` (edge `i`'s outward unit normal and offset), `p` is inside when
    /// every `gᵢ ≤ 0`. Outside, the nearest point `q` lies on an edge with `gᵢ > 0`, so only
    /// those are searched: either `q` is inside edge `i` and `p − q = |p − q| nᵢ` gives
    /// `gᵢ = |p − q| > 0`, or `q` is the vertex of edges `i − 1` and `i`, `p − q = a nᵢ₋₁ + b nᵢ`
    /// with `a, b ≥ 0` not both zero, and `gᵢ₋₁ + gᵢ = (a + b)(1 + nᵢ₋₁ᵀnᵢ) > 0` (a convex
    /// polygon of non-zero area has no edge turning back by π), so one of the two edges that
    /// hold `q` has `g > 0`.
    pub fn nearest_point(&self, p: &Vec3) -> Vec3 {
        let p = Vec3::new(p.x, p.y, 0.0);
        let beyond = |i: usize| {
            let (n, d) = &self.halfplanes[i];
            n.x * p.x + n.y * p.y > *d
        };
        if !(0..self.halfplanes.len()).any(beyond) {
            return p;
        }
        self.nearest_on_edges(&p, beyond)
    }

    /// Whether the segment `[p, q]` meets the closed polygon (Cyrus-Beck clipping).
    pub fn segment_intersects(&self, p: &Vec3, q: &Vec3) -> bool {
        clip_segment(p, q, self.halfplanes.iter().copied()).is_some()
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }
}

/// The outward unit normal and offset of the counter-clockwise edge `[a, b]`.
fn unit_halfplane(a: &Vec3, b: &Vec3) -> (Vec3, f64) {
    let e = b - a;
    let normal = Vec3::new(e.y, -e.x, 0.0) / e.norm();
    (normal, normal.dot(a))
}

/// The nearest point of the segment `[a, b]` to `p`.
pub fn closest_on_segment(p: &Vec3, a: &Vec3, b: &Vec3) -> Vec3 {
    let d = b - a;
    let len2 = d.norm_squared();
    if len2 == 0.0 {
        return *a;
    }
    let t = ((p - a).dot(&d) / len2).clamp(0.0, 1.0);
    a + t * d
}

/// Clips the segment `[p, q]` against `∩ {x : nᵀx ≤ d}`; returns the parameter range kept.
pub fn clip_segment(
    p: &Vec3,
    q: &Vec3,
    halfspaces: impl Iterator<Item = (Vec3, f64)>,
) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    let dir = q - p;
    for (n, d) in halfspaces {
        let num = d - n.dot(p);
        let den = n.dot(&dir);
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else {
            let t = num / den;
            if den > 0.0 {
                t1 = t1.min(t);
            } else {
                t0 = t0.max(t);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_polygons() {
        assert_eq!(
            ConvexPolygon::new(&[[0.0, 0.0], [1.0, 0.0]]),
            Err(PolygonError::TooFewVertices(2))
        );
        assert!(matches!(
            ConvexPolygon::new(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
            Err(PolygonError::ZeroArea)
        ));
        assert!(matches!(
            ConvexPolygon::new(&[[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [2.0, 2.0], [0.0, 2.0]]),
            Err(PolygonError::NotConvex(_))
        ));
        // A pentagram: every turn the same way, but it winds twice.
        let star: Vec<[f64; 2]> = (0..5)
            .map(|k| {
                let a = (k as f64) * 4.0 * std::f64::consts::PI / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert_eq!(
            ConvexPolygon::new(&star),
            Err(PolygonError::SelfIntersecting)
        );
        assert!(matches!(
            ConvexPolygon::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            Err(PolygonError::RepeatedVertex(1, 2))
        ));
    }

    #[test]
    fn clockwise_input_is_reoriented() {
        let p = ConvexPolygon::new(&[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]).unwrap();
        assert!(p.contains(&Vec3::new(0.5, 0.5, 0.0)));
        assert!(!p.contains(&Vec3::new(1.5, 0.5, 0.0)));
        assert!((p.signed_distance(&Vec3::new(0.5, 0.25, 0.0)) + 0.25).abs() < 1e-15);
    }
}
