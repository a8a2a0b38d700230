//! Non-convex polygons as unions of convex parts: what lets a scenario give an L-shaped wall
//! or a U-shaped forbidden zone, and what `coplan import-map` builds maps from.
//!
//! Every constraint and every verifier model in coplan works on convex zones. A union of convex
//! parts is exact for both uses: a robot avoids the union iff it avoids every part, and a
//! reachability ellipse misses the union iff it misses every part.
//!
//! The method (Hertel & Mehlhorn, 1983):
//! 1. **Validate**: at least 3 distinct vertices, non-zero area, and a simple boundary (no two
//!    non-adjacent edges within `1e-12` of the polygon's size of each other, no edge folded
//!    back onto the previous one; checked pairwise, hence the [`MAX_DECOMPOSED_VERTICES`]
//!    limit). Collinear vertices are dropped; the result is counter-clockwise.
//! 2. **Triangulate by ear clipping**: a convex vertex whose triangle with its two neighbours
//!    contains no other vertex (boundary included) is an ear; cutting it off leaves a simple
//!    polygon with one vertex less. Every simple polygon with more than 3 vertices has two ears
//!    (Meisters' theorem), so this ends with `n − 2` triangles.
//! 3. **Merge**: remove each triangulation diagonal whose removal leaves the two pieces it
//!    separates convex at both of its ends. What remains has at most `2r + 1` parts for `r`
//!    reflex vertices (each kept diagonal is essential at one of its reflex ends, and a reflex
//!    vertex has at most two essential diagonals), at most four times the fewest possible.
//!
//! 4. **Overlap** ([`overlapping_convex_parts`], what scenarios use): every part grown by a
//!    thousandth of the polygon's size (edges moved out, corners bevelled), so that no path
//!    fits between two parts.
//!
//! Degenerate cases: an already convex polygon is returned whole (one part); vertices closer
//! than `1e-12` of the polygon's size count as repeated; a boundary that touches itself at a
//! point (two rings sharing a vertex) is refused, as a repeated vertex.

use super::polygon::ConvexPolygon;

/// How far [`overlapping_convex_parts`] grows each part, as a fraction of the polygon's
/// bounding-box diagonal.
pub const PART_OVERLAP: f64 = 1e-3;

/// [`convex_parts`], each part grown by `δ` = [`PART_OVERLAP`] of the polygon's size (edges
/// moved out, corners bevelled: within `√2 δ` of the part): what the scenario loader uses.
///
/// Exact parts meet along their shared edges, and a path along a shared edge touches both
/// parts without entering either: a zero-width corridor through the middle of a wall, which a
/// shortest-path search finds and a check with any tolerance accepts. Grown parts overlap, so
/// every point of a shared edge is `δ` deep in both. The union grows by `δ` to `√2 δ`, so
/// avoiding it still avoids the polygon (conservative for obstacles and for forbidden zones).
/// A convex polygon is returned whole and not grown.
pub fn overlapping_convex_parts(points: &[P2]) -> Result<Vec<ConvexPolygon>, DecomposeError> {
    let parts = convex_parts(points)?;
    if parts.len() == 1 {
        return Ok(parts);
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let delta = PART_OVERLAP * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    let grown: Vec<ConvexPolygon> = parts
        .into_iter()
        .map(|p| grown_part(&p, delta).ok_or(DecomposeError::Degenerate(0)))
        .collect::<Result<_, _>>()?;
    Ok(grown)
}

/// `part` grown by `delta`, within `√2 delta` of it and containing its Minkowski sum with the
/// disc of radius `delta`: the bevelled offset, or where rounding breaks that (a sliver), the
/// octagon hull. A plain offset would not do: its corner at an acute angle `θ` (triangulation
/// diagonals make them) reaches `delta / sin(θ/2)` out.
fn grown_part(part: &ConvexPolygon, delta: f64) -> Option<ConvexPolygon> {
    bevelled_offset(part, delta).or_else(|| octagon_hull(part, delta))
}

/// The part's edges moved out by `delta`, each corner then cut by the line at distance `delta`
/// from the vertex across its outward bisector: contains the Minkowski sum with the disc of
/// radius `delta`, within `√2 delta` of the part, few vertices. `None` where rounding breaks
/// it (nearly collinear edges of a sliver).
fn bevelled_offset(part: &ConvexPolygon, delta: f64) -> Option<ConvexPolygon> {
    let mut pts: Vec<P2> = part
        .offset(delta)
        .ok()?
        .vertices()
        .iter()
        .map(|v| [v.x, v.y])
        .collect();
    let v = part.vertices();
    let n = v.len();
    for i in 0..n {
        let (a, b, c) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
        let bisector = (b - a).normalize() - (c - b).normalize();
        if bisector.norm() < 1e-12 {
            continue;
        }
        let u = bisector.normalize();
        pts = clip_halfplane(&pts, [u.x, u.y], u.x * b.x + u.y * b.y + delta);
    }
    ConvexPolygon::new(&pts).ok()
}

/// The convex polygon `pts` cut to `{x : nᵀx ≤ c}` (Sutherland-Hodgman, one edge).
fn clip_halfplane(pts: &[P2], n: P2, c: f64) -> Vec<P2> {
    let g = |p: P2| n[0] * p[0] + n[1] * p[1] - c;
    let mut out = Vec::with_capacity(pts.len() + 1);
    for i in 0..pts.len() {
        let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
        let (gp, gq) = (g(p), g(q));
        if gp <= 0.0 {
            out.push(p);
        }
        if (gp < 0.0 && gq > 0.0) || (gp > 0.0 && gq < 0.0) {
            let t = gp / (gp - gq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    out
}

/// The hull of a regular octagon of circumradius `delta / cos(π/8)` around every vertex:
/// contains the Minkowski sum with the disc of radius `delta`, within `1.08 delta` of the
/// part, and well defined however thin the part is.
fn octagon_hull(part: &ConvexPolygon, delta: f64) -> Option<ConvexPolygon> {
    let r = delta / (std::f64::consts::PI / 8.0).cos();
    let mut pts: Vec<P2> = part
        .vertices()
        .iter()
        .flat_map(|v| {
            (0..8).map(move |k| {
                let a = std::f64::consts::FRAC_PI_4 * k as f64;
                [v.x + r * a.cos(), v.y + r * a.sin()]
            })
        })
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    ConvexPolygon::new(&convex_hull(&pts)).ok()
}

/// The convex hull of points sorted by x then y, counter-clockwise, without collinear points
/// (Andrew's monotone chain).
fn convex_hull(sorted: &[P2]) -> Vec<P2> {
    let mut hull: Vec<P2> = Vec::with_capacity(sorted.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let points: Box<dyn Iterator<Item = &P2>> = if pass == 0 {
            Box::new(sorted.iter())
        } else {
            Box::new(sorted.iter().rev())
        };
        for &p in points {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Most vertices of one polygon that is decomposed (validation is quadratic in the count).
pub const MAX_DECOMPOSED_VERTICES: usize = 2_000;

/// Why a vertex list cannot be decomposed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecomposeError {
    /// Fewer than three distinct, non-collinear vertices.
    #[error("a polygon needs at least 3 vertices that are not on one line, got {0}")]
    TooFewVertices(usize),
    /// Two vertices coincide (their indices in the input).
    #[error("vertices {0} and {1} coincide")]
    RepeatedVertex(usize, usize),
    /// The polygon's area is zero.
    #[error("the polygon has zero area")]
    ZeroArea,
    /// Two edges cross or touch (the edges' first vertices, as given).
    #[error("the polygon is not simple: edge {0}-{1} meets edge {2}-{3}")]
    NotSimple(usize, usize, usize, usize),
    /// Rounding hid every ear of a nearly degenerate polygon (the vertex left).
    #[error("the polygon is numerically degenerate near vertex {0} (no ear to cut)")]
    Degenerate(usize),
    /// More vertices than [`MAX_DECOMPOSED_VERTICES`].
    #[error(
        "{0} vertices is more than coplan decomposes in one polygon ({MAX_DECOMPOSED_VERTICES})"
    )]
    TooManyVertices(usize),
}

type P2 = [f64; 2];

fn cross(o: P2, a: P2, b: P2) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The convex parts of a simple polygon (either orientation), each counter-clockwise; one part
/// when it is convex already. See the module's documentation for the method and its bounds.
pub fn convex_parts(points: &[P2]) -> Result<Vec<ConvexPolygon>, DecomposeError> {
    let ring = validated_ring(points)?;
    if let Ok(whole) = ConvexPolygon::new(&ring) {
        return Ok(vec![whole]);
    }
    let (triangles, diagonals) = ear_clip(&ring)?;
    let pieces = merge_pieces(&ring, triangles, &diagonals);
    pieces
        .iter()
        .map(|piece| {
            let v: Vec<P2> = piece.iter().map(|&i| ring[i]).collect();
            // convex by construction; a sliver that rounding made degenerate is refused
            ConvexPolygon::new(&v).map_err(|_| DecomposeError::Degenerate(piece[0]))
        })
        .collect()
}

/// Step 1: distinct, counter-clockwise, no collinear vertices, simple.
fn validated_ring(points: &[P2]) -> Result<Vec<P2>, DecomposeError> {
    let n = points.len();
    if n > MAX_DECOMPOSED_VERTICES {
        return Err(DecomposeError::TooManyVertices(n));
    }
    if n < 3 {
        return Err(DecomposeError::TooFewVertices(n));
    }
    let scale = points
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(1.0, f64::max);
    let tol = 1e-12 * scale;
    for i in 0..n {
        for j in i + 1..n {
            let d = (points[i][0] - points[j][0]).hypot(points[i][1] - points[j][1]);
            if d <= tol {
                return Err(DecomposeError::RepeatedVertex(i, j));
            }
        }
    }
    simple_boundary(points, tol)?;
    let area2: f64 = (0..n)
        .map(|i| cross([0.0, 0.0], points[i], points[(i + 1) % n]))
        .sum();
    if area2.abs() <= 1e-12 * scale * scale {
        return Err(DecomposeError::ZeroArea);
    }
    let mut ring: Vec<P2> = points.to_vec();
    if area2 < 0.0 {
        ring.reverse();
    }
    // collinear vertices carry no shape and make degenerate ears; each is judged against its
    // neighbours as they are after the removals before it (two nearly coincident vertices at a
    // corner each look collinear with the other's neighbour)
    let mut out = ring;
    let mut i = 0;
    while out.len() >= 3 && i < out.len() {
        let n = out.len();
        let (a, b, c) = (out[(i + n - 1) % n], out[i], out[(i + 1) % n]);
        let len = (c[0] - a[0]).hypot(c[1] - a[1]);
        if cross(a, b, c).abs() > 1e-12 * scale * len {
            i += 1;
            continue;
        }
        if (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]) < 0.0 {
            // straight back: the two edges lie on each other (a spike of no width)
            return Err(DecomposeError::NotSimple(
                (i + n - 1) % n,
                i,
                i,
                (i + 1) % n,
            ));
        }
        out.remove(i);
        // the vertex before may have become collinear with the new neighbours
        i = i.saturating_sub(1);
    }
    if out.len() < 3 {
        return Err(DecomposeError::TooFewVertices(out.len()));
    }
    Ok(out)
}

/// Whether segments `p1p2` and `q1q2` share a point (touching counts).
fn segments_meet(p1: P2, p2: P2, q1: P2, q2: P2) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: P2, b: P2, p: P2, d: f64| {
        d == 0.0
            && p[0] >= a[0].min(b[0])
            && p[0] <= a[0].max(b[0])
            && p[1] >= a[1].min(b[1])
            && p[1] <= a[1].max(b[1])
    };
    on(q1, q2, p1, d1) || on(q1, q2, p2, d2) || on(p1, p2, q1, d3) || on(p1, p2, q2, d4)
}

/// The distance from `p` to the segment `ab`.
fn point_segment_distance(p: P2, a: P2, b: P2) -> f64 {
    let v = |q: P2| super::Vec3::new(q[0], q[1], 0.0);
    (v(p) - super::polygon::closest_on_segment(&v(p), &v(a), &v(b))).norm()
}

/// No two non-adjacent edges come within `tol` of each other (closer than that, rounding
/// decides whether they touch). Adjacent edges folded back onto each other are refused by
/// the collinear-vertex pass of [`validated_ring`].
fn simple_boundary(p: &[P2], tol: f64) -> Result<(), DecomposeError> {
    let n = p.len();
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        for j in i + 1..n {
            let (c, d) = (p[j], p[(j + 1) % n]);
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let meets = segments_meet(a, b, c, d)
                || point_segment_distance(a, c, d) <= tol
                || point_segment_distance(b, c, d) <= tol
                || point_segment_distance(c, a, b) <= tol
                || point_segment_distance(d, a, b) <= tol;
            if meets {
                return Err(DecomposeError::NotSimple(i, (i + 1) % n, j, (j + 1) % n));
            }
        }
    }
    Ok(())
}

/// Whether `p` lies in the closed triangle `abc` (counter-clockwise).
fn in_triangle(p: P2, a: P2, b: P2, c: P2) -> bool {
    cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
}

/// The triangles (vertex indices, counter-clockwise) and the diagonals cut.
type Triangulation = (Vec<Vec<usize>>, Vec<(usize, usize)>);

/// Step 2: ear clipping.
fn ear_clip(ring: &[P2]) -> Result<Triangulation, DecomposeError> {
    let mut left: Vec<usize> = (0..ring.len()).collect();
    let mut triangles = Vec::with_capacity(ring.len() - 2);
    let mut diagonals = Vec::with_capacity(ring.len() - 3);
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (left[(k + m - 1) % m], left[k], left[(k + 1) % m]);
            cross(ring[a], ring[b], ring[c]) > 0.0
                && left.iter().all(|&v| {
                    v == a || v == b || v == c || !in_triangle(ring[v], ring[a], ring[b], ring[c])
                })
        });
        // a simple polygon always has an ear; only rounding on a nearly degenerate one can
        // hide them all
        let Some(k) = ear else {
            return Err(DecomposeError::Degenerate(left[0]));
        };
        let (a, b, c) = (left[(k + m - 1) % m], left[k], left[(k + 1) % m]);
        triangles.push(vec![a, b, c]);
        diagonals.push((a, c));
        left.remove(k);
    }
    triangles.push(left);
    Ok((triangles, diagonals))
}

/// Whether the counter-clockwise cycle `piece` turns left (or goes straight) at every vertex.
fn convex_cycle(ring: &[P2], piece: &[usize]) -> bool {
    let m = piece.len();
    (0..m).all(|k| {
        cross(
            ring[piece[(k + m - 1) % m]],
            ring[piece[k]],
            ring[piece[(k + 1) % m]],
        ) >= 0.0
    })
}

/// The cycle of `p` and `q` joined along their shared edge `a-b` (in `p` as `a → b`).
fn joined(p: &[usize], q: &[usize], a: usize, b: usize) -> Vec<usize> {
    // p rotated to start at b and end at a; q rotated to start at a and end at b
    let rot = |c: &[usize], first: usize| -> Vec<usize> {
        let s = c.iter().position(|&v| v == first).expect("shared vertex");
        c[s..].iter().chain(&c[..s]).copied().collect()
    };
    let mut out = rot(p, b);
    let q = rot(q, a);
    out.extend_from_slice(&q[1..q.len() - 1]);
    out
}

/// Whether the cycle has the directed edge `a → b`.
fn has_edge(c: &[usize], a: usize, b: usize) -> bool {
    (0..c.len()).any(|k| c[k] == a && c[(k + 1) % c.len()] == b)
}

/// Step 3: drop every diagonal whose two pieces stay convex without it.
fn merge_pieces(
    ring: &[P2],
    mut pieces: Vec<Vec<usize>>,
    diagonals: &[(usize, usize)],
) -> Vec<Vec<usize>> {
    for &(u, v) in diagonals {
        let find = |pieces: &[Vec<usize>], a, b| pieces.iter().position(|c| has_edge(c, a, b));
        let (Some(i), Some(j)) = (find(&pieces, u, v), find(&pieces, v, u)) else {
            continue;
        };
        let merged = joined(&pieces[i], &pieces[j], u, v);
        if convex_cycle(ring, &merged) {
            let (lo, hi) = (i.min(j), i.max(j));
            pieces.swap_remove(hi);
            pieces[lo] = merged;
        }
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(poly: &ConvexPolygon) -> f64 {
        let v = poly.vertices();
        (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a.x * b.y - a.y * b.x
            })
            .sum::<f64>()
            / 2.0
    }

    #[test]
    fn an_l_shape_is_two_parts_and_a_square_one() {
        let l = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        let parts = convex_parts(&l).unwrap();
        assert_eq!(parts.len(), 2);
        let total: f64 = parts.iter().map(area).sum();
        assert!((total - 3.0).abs() < 1e-12);
        let square = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        assert_eq!(convex_parts(&square).unwrap().len(), 1);
    }

    #[test]
    fn bad_polygons_are_refused() {
        let bowtie = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(matches!(
            convex_parts(&bowtie),
            Err(DecomposeError::NotSimple(..))
        ));
        let repeated = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(matches!(
            convex_parts(&repeated),
            Err(DecomposeError::RepeatedVertex(1, 2))
        ));
        let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!(convex_parts(&line).is_err());
        // a vertex on another edge: the boundary touches itself
        let touching = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 0.0]];
        assert!(matches!(
            convex_parts(&touching),
            Err(DecomposeError::NotSimple(..))
        ));
    }
}
