//! Shortest paths in the plane around convex polygonal obstacles, on the visibility graph.
//!
//! The shortest path between two points avoiding the interiors of convex polygons is a polyline
//! whose inner vertices are obstacle vertices; it is found by Dijkstra's algorithm on the graph
//! whose nodes are the two endpoints and every obstacle vertex, with an edge wherever the segment
//! between two nodes does not enter an obstacle's interior. Used for the obstacle-aware initial
//! guess and by the verifier's obstacle-aware model.

use super::polygon::closest_on_segment;
use super::{ConvexPolygon, Vec3};

/// Whether the open segment `(p, q)` enters the interior of `poly` (touching its boundary or
/// running along an edge does not count).
pub fn segment_enters_interior(poly: &ConvexPolygon, p: &Vec3, q: &Vec3) -> bool {
    // clip against the polygon shrunk by a hair: what is left lies in the strict interior
    let eps = 1e-12 * (1.0 + (q - p).norm());
    let halfplanes = poly.halfplanes().iter().map(|&(n, d)| (n, d - eps));
    super::polygon::clip_segment(p, q, halfplanes).is_some_and(|(t0, t1)| t1 - t0 > 1e-12)
}

/// Whether vertex `i` of `obstacles[o]` is a convex corner of the obstacles' union: no obstacle
/// contains it in its interior or on an edge, and the wedges of the obstacles that have it as a
/// vertex (each its interior angle there) cover less than half a turn together.
fn is_convex_corner(
    obstacles: &[ConvexPolygon],
    boxes: &[(Vec3, Vec3)],
    o: usize,
    i: usize,
) -> bool {
    use std::f64::consts::{PI, TAU};
    let v = obstacles[o].vertices()[i];
    let tol = 1e-9 * (1.0 + v.norm());
    let mut wedges: Vec<(f64, f64)> = Vec::new();
    for (q, (lo, hi)) in boxes.iter().enumerate() {
        if v.x < lo.x - tol || v.y < lo.y - tol || v.x > hi.x + tol || v.y > hi.y + tol {
            continue;
        }
        let poly = &obstacles[q];
        let vs = poly.vertices();
        let k = vs.len();
        match (0..k).find(|&j| (vs[j] - v).norm() <= tol) {
            Some(j) => {
                // counter-clockwise from the next vertex's direction to the previous one's
                let angle = |p: &Vec3| (p.y - v.y).atan2(p.x - v.x);
                let from = angle(&vs[(j + 1) % k]);
                let to = angle(&vs[(j + k - 1) % k]);
                wedges.push((from.rem_euclid(TAU), (to - from).rem_euclid(TAU)));
            }
            None => {
                let sd = poly.signed_distance(&v);
                if sd < -tol {
                    return false; // inside another obstacle
                }
                if sd <= tol {
                    // on an edge of another obstacle: the half-turn left of that edge
                    let (a, b) = poly
                        .edges()
                        .min_by(|e, f| {
                            let d =
                                |(a, b): &(Vec3, Vec3)| (closest_on_segment(&v, a, b) - v).norm();
                            d(e).total_cmp(&d(f))
                        })
                        .expect("a polygon has edges");
                    let from = (b.y - a.y).atan2(b.x - a.x);
                    wedges.push((from.rem_euclid(TAU), PI));
                }
            }
        }
    }
    // the free directions round `v`: a single sector of at most half a turn makes `v` a reflex
    // (or flat) corner, which a shortest path never bends round; two or more sectors (obstacles
    // that touch at `v`) leave a pinch a path may pass through
    let (covered, pieces) = covered_angle(&mut wedges);
    !(covered >= TAU - 1e-9 || (pieces == 1 && covered >= PI - 1e-9))
}

/// The total angle of the union of circular intervals `(start, length)` (starts in `[0, 2π)`)
/// and the number of its pieces on the circle.
fn covered_angle(wedges: &mut [(f64, f64)]) -> (f64, usize) {
    use std::f64::consts::TAU;
    // split the ones that wrap past 2π, then merge in order of start
    let mut flat: Vec<(f64, f64)> = Vec::with_capacity(wedges.len() + 1);
    for &(a, len) in wedges.iter() {
        let b = a + len;
        if b > TAU {
            flat.push((a, TAU));
            flat.push((0.0, b - TAU));
        } else {
            flat.push((a, b));
        }
    }
    flat.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for (a, b) in flat {
        match merged.last_mut() {
            Some(last) if a <= last.1 + 1e-12 => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    let total = merged.iter().map(|(a, b)| b - a).sum();
    let mut pieces = merged.len();
    // the piece that ends at 2π and the one that starts at 0 are one
    if pieces > 1 && merged[0].0 <= 1e-12 && merged[pieces - 1].1 >= TAU - 1e-12 {
        pieces -= 1;
    }
    (total, pieces)
}

/// A visibility graph over a fixed set of obstacles, reusable for many queries.
pub struct VisibilityGraph {
    obstacles: Vec<ConvexPolygon>,
    /// Each obstacle's bounding box, for a constant-time rejection before the clip.
    boxes: Vec<(Vec3, Vec3)>,
    nodes: Vec<Vec3>,
    /// The obstacle each node belongs to.
    owner: Vec<usize>,
    /// Adjacency among obstacle vertices: (neighbour, length).
    adjacency: Vec<Vec<(usize, f64)>>,
}

impl VisibilityGraph {
    /// `inflate` pushes every vertex outwards (along its bisector) so that paths keep a small
    /// clearance; 0 gives the exact shortest paths.
    ///
    /// The nodes are the vertices where a shortest path can bend: a vertex that another
    /// obstacle covers, or where the obstacles around it fill half a turn or more (the reflex
    /// corners of a decomposed outline, the vertices shared by its convex parts, collinear
    /// vertices), is never on a shortest path (a taut string bends only round convex corners
    /// of the obstacles' union) and is left out. A star outline of 1000 vertices keeps its 500
    /// tips instead of its parts' 2000 vertices.
    pub fn new(obstacles: &[ConvexPolygon], inflate: f64) -> Self {
        let boxes: Vec<(Vec3, Vec3)> = obstacles.iter().map(|p| p.bounding_box()).collect();
        let mut nodes = Vec::new();
        let mut owner = Vec::new();
        // per node, its place among its obstacle's kept vertices and how many are kept
        let mut place: Vec<(usize, usize)> = Vec::new();
        for (o, poly) in obstacles.iter().enumerate() {
            let v = poly.vertices();
            let k = v.len();
            let c = v.iter().fold(Vec3::zeros(), |a, b| a + b) / k as f64;
            let kept: Vec<usize> = (0..k)
                .filter(|&i| is_convex_corner(obstacles, &boxes, o, i))
                .collect();
            for (rank, &i) in kept.iter().enumerate() {
                let out = (v[i] - c).normalize();
                nodes.push(v[i] + inflate * out);
                owner.push(o);
                place.push((rank, kept.len()));
            }
        }
        let mut g = Self {
            obstacles: obstacles.to_vec(),
            boxes,
            nodes,
            owner,
            adjacency: Vec::new(),
        };
        let n = g.nodes.len();
        g.adjacency = vec![Vec::new(); n];
        for i in 0..n {
            // the obstacle that blocked the last pair from `i` is tried first: most pairs of a
            // many-sided outline's corners are blocked by the same few parts
            let mut blocker = 0;
            for j in i + 1..n {
                // two corners of one convex obstacle see each other only along its boundary
                // (a chord crosses the interior): neighbours among its kept corners, O(n)
                // pairs instead of O(n²) for a many-sided obstacle
                if g.owner[i] == g.owner[j] {
                    let ((a, k), (b, _)) = (place[i], place[j]);
                    if b != a + 1 && !(a == 0 && b + 1 == k) {
                        continue;
                    }
                }
                if g.visible_trying_first(&g.nodes[i], &g.nodes[j], &mut blocker) {
                    let d = (g.nodes[i] - g.nodes[j]).norm();
                    g.adjacency[i].push((j, d));
                    g.adjacency[j].push((i, d));
                }
            }
        }
        g
    }

    /// Whether the segment `p–q` avoids the interior of every obstacle.
    pub fn visible(&self, p: &Vec3, q: &Vec3) -> bool {
        self.visible_trying_first(p, q, &mut 0)
    }

    /// [`VisibilityGraph::visible`], trying obstacle `*blocker` first; a blocking obstacle
    /// found is left in `*blocker` for the next call.
    fn visible_trying_first(&self, p: &Vec3, q: &Vec3, blocker: &mut usize) -> bool {
        let (lo, hi) = (p.inf(q), p.sup(q));
        let blocks = |k: usize| {
            let (blo, bhi) = &self.boxes[k];
            let apart = hi.x < blo.x || hi.y < blo.y || lo.x > bhi.x || lo.y > bhi.y;
            !apart && segment_enters_interior(&self.obstacles[k], p, q)
        };
        if *blocker < self.obstacles.len() && blocks(*blocker) {
            return false;
        }
        match (0..self.obstacles.len()).find(|&k| blocks(k)) {
            Some(k) => {
                *blocker = k;
                false
            }
            None => true,
        }
    }

    /// The shortest path from `a` to `b` (both included) and its length; `None` if `b` cannot
    /// be reached.
    pub fn shortest_path(&self, a: &Vec3, b: &Vec3) -> Option<(Vec<Vec3>, f64)> {
        if self.visible(a, b) {
            return Some((vec![*a, *b], (a - b).norm()));
        }
        let n = self.nodes.len();
        // node n = a, n + 1 = b
        let from_a: Vec<(usize, f64)> = (0..n)
            .filter(|&i| self.visible(a, &self.nodes[i]))
            .map(|i| (i, (a - self.nodes[i]).norm()))
            .collect();
        let to_b: Vec<Option<f64>> = (0..n)
            .map(|i| {
                self.visible(&self.nodes[i], b)
                    .then(|| (b - self.nodes[i]).norm())
            })
            .collect();
        let mut dist = vec![f64::INFINITY; n + 2];
        let mut prev = vec![usize::MAX; n + 2];
        let mut done = vec![false; n + 2];
        dist[n] = 0.0;
        while let Some(u) = (0..n + 2)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))
        {
            done[u] = true;
            if u == n + 1 {
                break;
            }
            let edges: Vec<(usize, f64)> = if u == n {
                from_a.clone()
            } else {
                let mut e = self.adjacency[u].clone();
                if let Some(d) = to_b[u] {
                    e.push((n + 1, d));
                }
                e
            };
            for (v, w) in edges {
                if dist[u] + w < dist[v] {
                    dist[v] = dist[u] + w;
                    prev[v] = u;
                }
            }
        }
        if !dist[n + 1].is_finite() {
            return None;
        }
        let mut path = vec![*b];
        let mut u = prev[n + 1];
        while u != n {
            path.push(self.nodes[u]);
            u = prev[u];
        }
        path.push(*a);
        path.reverse();
        Some((path, dist[n + 1]))
    }
}

/// Shortest distances from one source point to every node of a [`VisibilityGraph`].
pub struct GeodesicTree {
    /// The source point.
    pub source: Vec3,
    /// Geodesic distance to each node (infinite when unreachable).
    pub dist: Vec<f64>,
    prev: Vec<usize>,
}

impl VisibilityGraph {
    /// The graph's nodes (the grown obstacles' vertices).
    pub fn nodes(&self) -> &[Vec3] {
        &self.nodes
    }

    /// Dijkstra from `a` to every node.
    pub fn tree_from(&self, a: &Vec3) -> GeodesicTree {
        let n = self.nodes.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut prev = vec![usize::MAX; n];
        let mut done = vec![false; n];
        for i in 0..n {
            if self.visible(a, &self.nodes[i]) {
                dist[i] = (a - self.nodes[i]).norm();
            }
        }
        while let Some(u) = (0..n)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))
        {
            done[u] = true;
            for &(v, w) in &self.adjacency[u] {
                if dist[u] + w < dist[v] {
                    dist[v] = dist[u] + w;
                    prev[v] = u;
                }
            }
        }
        GeodesicTree {
            source: *a,
            dist,
            prev,
        }
    }
}

impl GeodesicTree {
    /// The path from the source to node `i` (source first).
    pub fn path_to_node(&self, graph: &VisibilityGraph, i: usize) -> Vec<Vec3> {
        let mut path = vec![graph.nodes[i]];
        let mut u = self.prev[i];
        while u != usize::MAX {
            path.push(graph.nodes[u]);
            u = self.prev[u];
        }
        path.push(self.source);
        path.reverse();
        path
    }

    /// The geodesic distance from the source to any point `p` and the path (source first).
    pub fn path_to_point(&self, graph: &VisibilityGraph, p: &Vec3) -> Option<(f64, Vec<Vec3>)> {
        if graph.visible(&self.source, p) {
            return Some(((p - self.source).norm(), vec![self.source, *p]));
        }
        let best = (0..graph.nodes.len())
            .filter(|&i| self.dist[i].is_finite() && graph.visible(&graph.nodes[i], p))
            .map(|i| (i, self.dist[i] + (graph.nodes[i] - p).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let mut path = self.path_to_node(graph, best.0);
        path.push(*p);
        Some((best.1, path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goes_around_a_square() {
        let sq = ConvexPolygon::rectangle([1.0, -1.0], [2.0, 1.0]).unwrap();
        let g = VisibilityGraph::new(&[sq], 0.0);
        let (path, len) = g
            .shortest_path(&Vec3::new(0.0, 0.0, 0.0), &Vec3::new(3.0, 0.0, 0.0))
            .unwrap();
        assert_eq!(path.len(), 4);
        let expected = 2.0 * 2f64.sqrt() + 1.0;
        assert!((len - expected).abs() < 1e-12, "{len}");
    }
}
