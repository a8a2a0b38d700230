//! Shortest paths in the plane around convex polygonal obstacles, on the visibility graph.
//!
//! The shortest path between two points avoiding the interiors of convex polygons is a polyline
//! whose inner vertices are obstacle vertices; it is found by Dijkstra's algorithm on the graph
//! whose nodes are the two endpoints and every obstacle vertex, with an edge wherever the segment
//! between two nodes does not enter an obstacle's interior. Used for the obstacle-aware initial
//! guess and by the verifier's obstacle-aware model.

use super::{ConvexPolygon, Vec3};

/// Whether the open segment `(p, q)` enters the interior of `poly` (touching its boundary or
/// running along an edge does not count).
pub fn segment_enters_interior(poly: &ConvexPolygon, p: &Vec3, q: &Vec3) -> bool {
    // clip against the polygon shrunk by a hair: what is left lies in the strict interior
    let eps = 1e-12 * (1.0 + (q - p).norm());
    let halfplanes = (0..poly.vertices().len()).map(|i| {
        let (n, d) = poly.edge_halfplane(i);
        (n, d - eps)
    });
    super::polygon::clip_segment(p, q, halfplanes).is_some_and(|(t0, t1)| t1 - t0 > 1e-12)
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
    pub fn new(obstacles: &[ConvexPolygon], inflate: f64) -> Self {
        let mut nodes = Vec::new();
        let mut owner = Vec::new();
        let mut first = Vec::new();
        for (o, poly) in obstacles.iter().enumerate() {
            let v = poly.vertices();
            let k = v.len();
            let c = v.iter().fold(Vec3::zeros(), |a, b| a + b) / k as f64;
            first.push(nodes.len());
            for i in 0..k {
                let out = (v[i] - c).normalize();
                nodes.push(v[i] + inflate * out);
                owner.push(o);
            }
        }
        let mut g = Self {
            obstacles: obstacles.to_vec(),
            boxes: obstacles.iter().map(|p| p.bounding_box()).collect(),
            nodes,
            owner,
            adjacency: Vec::new(),
        };
        let n = g.nodes.len();
        g.adjacency = vec![Vec::new(); n];
        for i in 0..n {
            for j in i + 1..n {
                // two vertices of one convex obstacle see each other only along an edge (a
                // chord crosses the interior; collinear vertices are joined through the ones
                // between): O(n) pairs instead of O(n²) for a many-sided obstacle
                let (oi, oj) = (g.owner[i], g.owner[j]);
                if oi == oj {
                    let k = obstacles[oi].vertices().len();
                    let (a, b) = (i - first[oi], j - first[oi]);
                    if b != a + 1 && !(a == 0 && b == k - 1) {
                        continue;
                    }
                }
                if g.visible(&g.nodes[i], &g.nodes[j]) {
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
        let (lo, hi) = (p.inf(q), p.sup(q));
        !self
            .obstacles
            .iter()
            .zip(&self.boxes)
            .any(|(o, (blo, bhi))| {
                let apart = hi.x < blo.x || hi.y < blo.y || lo.x > bhi.x || lo.y > bhi.y;
                !apart && segment_enters_interior(o, p, q)
            })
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
