//! Shortest paths in the plane around convex polygonal obstacles, on the visibility graph.
//!
//! The shortest path between two points avoiding the interiors of convex polygons is a polyline
//! whose inner vertices are obstacle vertices; it is found by Dijkstra's algorithm on the graph
//! whose nodes are the two endpoints and every obstacle vertex, with an edge wherever the segment
//! between two nodes does not enter an obstacle's interior. Used for the obstacle-aware initial
//! guess and by the verifier's obstacle-aware model.
//!
//! # Many obstacles
//! The whole graph has an edge test per pair of nodes: a warehouse of 7,920 racks has about
//! 32,000 corners and 5 · 10⁸ pairs, and the graph did not fit in 19 GB (session 18). Every
//! visibility test goes through a [`BoxIndex`] of the obstacles (only those whose box meets the
//! segment's are clipped), and past [`WHOLE_GRAPH_MAX_NODES`] nodes no edge is computed ahead:
//! a shortest path is searched on the graph of the obstacles near its two ends
//! ([`VisibilityGraph::shortest_path`], exact by the ellipse argument there), and the whole
//! graph is built only when a caller asks for distances to every node
//! ([`VisibilityGraph::tree_from`], the verifier's obstacle-aware model of an interval that
//! free space does not already prove secure).

use super::box_index::BoxIndex;
use super::polygon::closest_on_segment;
use super::{ConvexPolygon, Vec3, Zone};
use std::sync::OnceLock;

/// The most nodes whose edges [`VisibilityGraph::new`] computes ahead; above it the searches are
/// local. 2,000 nodes are 2 · 10⁶ pairs (about a second through the index); every scenario of
/// the generated corpus and the bench's fleets to 30 × 160 stays below it.
pub const WHOLE_GRAPH_MAX_NODES: usize = 2_000;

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
    index: &BoxIndex,
    o: usize,
    i: usize,
) -> bool {
    use std::f64::consts::{PI, TAU};
    let v = obstacles[o].vertices()[i];
    let tol = 1e-9 * (1.0 + v.norm());
    let mut wedges: Vec<(f64, f64)> = Vec::new();
    let mut near = Vec::new();
    let margin = Vec3::new(tol, tol, 0.0);
    index.overlapping(&(v - margin), &(v + margin), &mut near);
    for q in near {
        let (lo, hi) = &boxes[q];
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
    /// The boxes bucketed, for the obstacles near a segment.
    index: BoxIndex,
    nodes: Vec<Vec3>,
    /// The obstacle each node belongs to.
    owner: Vec<usize>,
    /// Per node, its place among its obstacle's kept corners and how many are kept.
    place: Vec<(usize, usize)>,
    /// Per obstacle, its nodes.
    nodes_of: Vec<Vec<usize>>,
    /// How far the nodes were pushed out of their corners.
    inflate: f64,
    /// Adjacency among obstacle vertices: (neighbour, length); computed ahead up to
    /// [`WHOLE_GRAPH_MAX_NODES`] nodes, else on the first [`VisibilityGraph::tree_from`].
    adjacency: OnceLock<Vec<Vec<(usize, f64)>>>,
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
        Self::with_whole_graph_up_to(obstacles, inflate, WHOLE_GRAPH_MAX_NODES)
    }

    /// [`VisibilityGraph::new`] with the edges computed ahead up to `max_nodes` nodes.
    fn with_whole_graph_up_to(obstacles: &[ConvexPolygon], inflate: f64, max_nodes: usize) -> Self {
        let boxes: Vec<(Vec3, Vec3)> = obstacles.iter().map(|p| p.bounding_box()).collect();
        let zones: Vec<Zone> = obstacles.iter().cloned().map(Zone::Polygon).collect();
        let index = BoxIndex::new(&zones);
        let mut nodes = Vec::new();
        let mut owner = Vec::new();
        let mut place: Vec<(usize, usize)> = Vec::new();
        let mut nodes_of = vec![Vec::new(); obstacles.len()];
        for (o, poly) in obstacles.iter().enumerate() {
            let v = poly.vertices();
            let k = v.len();
            let c = v.iter().fold(Vec3::zeros(), |a, b| a + b) / k as f64;
            let kept: Vec<usize> = (0..k)
                .filter(|&i| is_convex_corner(obstacles, &boxes, &index, o, i))
                .collect();
            for (rank, &i) in kept.iter().enumerate() {
                let out = (v[i] - c).normalize();
                nodes_of[o].push(nodes.len());
                nodes.push(v[i] + inflate * out);
                owner.push(o);
                place.push((rank, kept.len()));
            }
        }
        let g = Self {
            obstacles: obstacles.to_vec(),
            boxes,
            index,
            nodes,
            owner,
            place,
            nodes_of,
            inflate,
            adjacency: OnceLock::new(),
        };
        if g.nodes.len() <= max_nodes {
            g.whole_graph();
        }
        g
    }

    /// The edges among every pair of nodes (computed on the first call).
    fn whole_graph(&self) -> &[Vec<(usize, f64)>] {
        self.adjacency.get_or_init(|| {
            let all: Vec<usize> = (0..self.nodes.len()).collect();
            self.edges_among(&all)
        })
    }

    /// The edges among the nodes `among` (indices into `nodes`), as adjacency lists over
    /// positions in `among`.
    fn edges_among(&self, among: &[usize]) -> Vec<Vec<(usize, f64)>> {
        let n = among.len();
        let mut adjacency = vec![Vec::new(); n];
        let mut near = Vec::new();
        for i in 0..n {
            let ni = among[i];
            for j in i + 1..n {
                let nj = among[j];
                // two corners of one convex obstacle see each other only along its boundary
                // (a chord crosses the interior): neighbours among its kept corners, O(n)
                // pairs instead of O(n²) for a many-sided obstacle
                if self.owner[ni] == self.owner[nj] {
                    let ((a, k), (b, _)) = (self.place[ni], self.place[nj]);
                    let (a, b) = (a.min(b), a.max(b));
                    if b != a + 1 && !(a == 0 && b + 1 == k) {
                        continue;
                    }
                }
                if self.visible_with(&self.nodes[ni], &self.nodes[nj], &mut near) {
                    let d = (self.nodes[ni] - self.nodes[nj]).norm();
                    adjacency[i].push((j, d));
                    adjacency[j].push((i, d));
                }
            }
        }
        adjacency
    }

    /// Whether the segment `p–q` avoids the interior of every obstacle.
    pub fn visible(&self, p: &Vec3, q: &Vec3) -> bool {
        self.visible_with(p, q, &mut Vec::new())
    }

    /// [`VisibilityGraph::visible`], with a buffer for the obstacles near the segment.
    fn visible_with(&self, p: &Vec3, q: &Vec3, near: &mut Vec<usize>) -> bool {
        let (lo, hi) = (p.inf(q), p.sup(q));
        self.index.overlapping(&lo, &hi, near);
        !near.iter().any(|&k| {
            let (blo, bhi) = &self.boxes[k];
            let apart = hi.x < blo.x || hi.y < blo.y || lo.x > bhi.x || lo.y > bhi.y;
            !apart && segment_enters_interior(&self.obstacles[k], p, q)
        })
    }

    /// The shortest path from `a` to `b` (both included) and its length; `None` if `b` cannot
    /// be reached.
    ///
    /// With the whole graph built: Dijkstra over it. Otherwise over the nodes of the obstacles
    /// whose boxes meet a box `R` round `a` and `b`, growing `R` until the path found, of
    /// length `L`, fits: every path from `a` to `b` of length at most `L` lies in the ellipse
    /// with foci `a`, `b` and major axis `L` (the triangle inequality), and bends only round
    /// corners of obstacles that meet it; so when `R` holds that ellipse's bounding box (grown
    /// by `inflate`), the shortest path is among `R`'s nodes and the local answer is the global
    /// one. Visibility is always tested against every obstacle (through the index). When no
    /// path is found, `R` doubles until it holds every obstacle.
    pub fn shortest_path(&self, a: &Vec3, b: &Vec3) -> Option<(Vec<Vec3>, f64)> {
        if self.visible(a, b) {
            return Some((vec![*a, *b], (a - b).norm()));
        }
        if let Some(adjacency) = self.adjacency.get() {
            let all: Vec<usize> = (0..self.nodes.len()).collect();
            return self.dijkstra(a, b, &all, adjacency);
        }
        let (everything_lo, everything_hi) = self.index.extent();
        let d = (b - a).norm();
        let grow = Vec3::new(0.5 * d, 0.5 * d, 0.0);
        let (mut lo, mut hi) = (a.inf(b) - grow, a.sup(b) + grow);
        loop {
            let among = self.nodes_in(&lo, &hi);
            let adjacency = self.edges_among(&among);
            let covers_all = lo.x <= everything_lo.x
                && lo.y <= everything_lo.y
                && hi.x >= everything_hi.x
                && hi.y >= everything_hi.y;
            match self.dijkstra(a, b, &among, &adjacency) {
                Some((path, len)) => {
                    let (need_lo, need_hi) = ellipse_box(a, b, len, self.inflate);
                    if covers_all
                        || (lo.x <= need_lo.x
                            && lo.y <= need_lo.y
                            && hi.x >= need_hi.x
                            && hi.y >= need_hi.y)
                    {
                        return Some((path, len));
                    }
                    (lo, hi) = (lo.inf(&need_lo), hi.sup(&need_hi));
                }
                None if covers_all => return None,
                None => {
                    let half = 0.5 * (hi - lo);
                    (lo, hi) = (lo - half, hi + half);
                }
            }
        }
    }

    /// The nodes of the obstacles whose boxes meet `[lo, hi]`, in increasing order.
    fn nodes_in(&self, lo: &Vec3, hi: &Vec3) -> Vec<usize> {
        let mut near = Vec::new();
        self.index.overlapping(lo, hi, &mut near);
        let mut among: Vec<usize> = near
            .iter()
            .flat_map(|&o| self.nodes_of[o].iter().copied())
            .collect();
        among.sort_unstable();
        among
    }

    /// Dijkstra from `a` to `b` over the nodes `among` with their `adjacency` (over positions
    /// in `among`).
    fn dijkstra(
        &self,
        a: &Vec3,
        b: &Vec3,
        among: &[usize],
        adjacency: &[Vec<(usize, f64)>],
    ) -> Option<(Vec<Vec3>, f64)> {
        let n = among.len();
        let mut near = Vec::new();
        // position n = a, n + 1 = b
        let from_a: Vec<(usize, f64)> = (0..n)
            .filter(|&i| self.visible_with(a, &self.nodes[among[i]], &mut near))
            .map(|i| (i, (a - self.nodes[among[i]]).norm()))
            .collect();
        let to_b: Vec<Option<f64>> = (0..n)
            .map(|i| {
                let node = &self.nodes[among[i]];
                self.visible_with(node, b, &mut near)
                    .then(|| (b - node).norm())
            })
            .collect();
        let mut dist = vec![f64::INFINITY; n + 2];
        let mut prev = vec![usize::MAX; n + 2];
        let mut heap = std::collections::BinaryHeap::new();
        dist[n] = 0.0;
        heap.push(HeapEntry(n, 0.0));
        while let Some(HeapEntry(u, du)) = heap.pop() {
            if du > dist[u] {
                continue;
            }
            if u == n + 1 {
                break;
            }
            let edges = if u == n {
                &from_a[..]
            } else {
                &adjacency[u][..]
            };
            let to_goal = (u < n).then(|| to_b[u]).flatten().map(|d| (n + 1, d));
            for &(v, w) in edges.iter().chain(to_goal.iter()) {
                if du + w < dist[v] {
                    dist[v] = du + w;
                    prev[v] = u;
                    heap.push(HeapEntry(v, dist[v]));
                }
            }
        }
        if !dist[n + 1].is_finite() {
            return None;
        }
        let mut path = vec![*b];
        let mut u = prev[n + 1];
        while u != n {
            path.push(self.nodes[among[u]]);
            u = prev[u];
        }
        path.push(*a);
        path.reverse();
        Some((path, dist[n + 1]))
    }
}

/// A heap entry of [`VisibilityGraph::dijkstra`]: the least distance first, ties by position.
struct HeapEntry(usize, f64);

impl PartialEq for HeapEntry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}
impl Eq for HeapEntry {}
impl PartialOrd for HeapEntry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for HeapEntry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other.1.total_cmp(&self.1).then(other.0.cmp(&self.0))
    }
}

/// The bounding box of the ellipse with foci `a`, `b` and major axis `len` (2-D), grown by
/// `grow` (the nodes' offset from their corners) and a hair.
fn ellipse_box(a: &Vec3, b: &Vec3, len: f64, grow: f64) -> (Vec3, Vec3) {
    let c = 0.5 * (a + b);
    let d = b - a;
    let focal = d.norm();
    let (semi_major, semi_minor) = (0.5 * len, 0.5 * (len * len - focal * focal).max(0.0).sqrt());
    let (cos, sin) = if focal > 0.0 {
        (d.x / focal, d.y / focal)
    } else {
        (1.0, 0.0)
    };
    let hx = (semi_major * semi_major * cos * cos + semi_minor * semi_minor * sin * sin).sqrt();
    let hy = (semi_major * semi_major * sin * sin + semi_minor * semi_minor * cos * cos).sqrt();
    let slack = grow + 1e-9 * (1.0 + len);
    let h = Vec3::new(hx + slack, hy + slack, 0.0);
    (c - h, c + h)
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

    /// Dijkstra from `a` to every node (building the whole graph first when
    /// [`VisibilityGraph::new`] did not).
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
        let adjacency = self.whole_graph();
        while let Some(u) = (0..n)
            .filter(|&i| !done[i] && dist[i].is_finite())
            .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))
        {
            done[u] = true;
            for &(v, w) in &adjacency[u] {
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

    /// The local search (the graph of the obstacles near the two ends, grown until the ellipse
    /// of the path found fits) gives the whole graph's shortest lengths, on random fields of
    /// squares and triangles (touching and overlapping ones among them) with long walls, from
    /// free points to free points, with and without inflation; every path it returns is
    /// visible leg by leg. (Accepting the first local path, without the ellipse test, fails.)
    #[test]
    fn local_search_gives_the_whole_graphs_shortest_paths() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(23);
        let mut detours = 0;
        for field in 0..30 {
            let mut obstacles = Vec::new();
            for _ in 0..rng.random_range(5..60) {
                let (x, y) = (rng.random_range(0.0..30.0), rng.random_range(0.0..30.0));
                let w = rng.random_range(0.3..4.0);
                let poly = if rng.random_bool(0.7) {
                    ConvexPolygon::rectangle([x, y], [x + w, y + rng.random_range(0.3..4.0)])
                } else {
                    ConvexPolygon::new(&[[x, y], [x + w, y], [x + 0.5 * w, y + w]])
                };
                obstacles.push(poly.unwrap());
            }
            // long walls, whose detours leave the first search box
            for _ in 0..rng.random_range(1..4) {
                let (x, y) = (rng.random_range(0.0..30.0), rng.random_range(0.0..30.0));
                let wall = if rng.random_bool(0.5) {
                    ConvexPolygon::rectangle([x - 12.0, y], [x + 12.0, y + 0.3])
                } else {
                    ConvexPolygon::rectangle([x, y - 12.0], [x + 0.3, y + 12.0])
                };
                obstacles.push(wall.unwrap());
            }
            let inflate = if field % 2 == 0 { 0.0 } else { 1e-3 };
            let whole = VisibilityGraph::with_whole_graph_up_to(&obstacles, inflate, usize::MAX);
            let local = VisibilityGraph::with_whole_graph_up_to(&obstacles, inflate, 0);
            let free = |p: &Vec3| obstacles.iter().all(|o| !o.contains(p));
            for _ in 0..20 {
                let point = |rng: &mut rand::rngs::StdRng| {
                    Vec3::new(
                        rng.random_range(-2.0..32.0),
                        rng.random_range(-2.0..32.0),
                        0.0,
                    )
                };
                let (a, b) = (point(&mut rng), point(&mut rng));
                if !free(&a) || !free(&b) {
                    continue;
                }
                let expected = whole.shortest_path(&a, &b);
                let found = local.shortest_path(&a, &b);
                match (&expected, &found) {
                    (Some((_, l1)), Some((path, l2))) => {
                        assert!(
                            (l1 - l2).abs() <= 1e-9 * (1.0 + l1),
                            "field {field}: {l1} against {l2}"
                        );
                        assert!(path.windows(2).all(|w| whole.visible(&w[0], &w[1])));
                        detours += usize::from(path.len() > 2);
                    }
                    (None, None) => {}
                    _ => panic!("field {field}: {expected:?} against {found:?}"),
                }
            }
        }
        assert!(detours > 100, "only {detours} paths went round an obstacle");
    }
}
