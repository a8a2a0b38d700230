//! Undetected-attack search for one interval and one forbidden zone, in three models.
//!
//! Between observations at `(t1, x1)` and `(t2, x2)` a compromised agent with speed `≤ vmax`
//! reaches exactly the points `p` with `g(x1, p) + g(p, x2) ≤ vmax (t2 − t1) = 2a`, `g` the
//! shortest-path distance. A zone `Z` is attackable iff `min_{p ∈ Z} g(x1, p) + g(p, x2) ≤ 2a`
//! (touching counts as reaching, the conservative side). The margin reported is
//! `(min − 2a)/2`: positive is secure.
//! - free space (the paper's): `g` Euclidean, the minimum is the focal `φ`, exact;
//! - obstacles: `g` around the convex polygonal obstacles (visibility graph). With `G1`, `G2` the
//!   geodesic distances from `x1`, `x2` to every obstacle vertex (and the foci themselves),
//!   `min_{u,w} G1(u) + φ(u, w) + G2(w)` is a lower bound (it ignores that `p` must be visible
//!   from `u` and `w`); a pair whose focal minimizer is visible from both gives a real path, an
//!   upper bound. Secure when the lower bound exceeds `2a`; attackable, with that path as
//!   witness, when a real path fits; otherwise the zone boundary is sampled for a real path and,
//!   failing one, the interval is reported *unproven* (counted as not secure);
//! - strict: an observation proves only that the agent was within `r` of its observer `o`, so
//!   the attacker may start anywhere in `B(o1, r1)` and end anywhere in `B(o2, r2)`: attackable
//!   iff `φ(o1, o2) ≤ 2a + r1 + r2`.

use crate::geometry::{
    focal::min_focal_sum,
    visibility::{GeodesicTree, VisibilityGraph},
    Vec3, Zone,
};

/// Which attacker model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    /// Free space: the attacker flies straight (the paper's model).
    Free,
    /// Around obstacles: the attacker's path avoids obstacles (geodesics).
    Obstacles,
    /// Strict sensing: an observation only places the agent within the observer's range.
    Strict,
}

impl Model {
    /// `free`, `obstacles` or `strict`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Model::Free => "free",
            Model::Obstacles => "obstacles",
            Model::Strict => "strict",
        }
    }
}

/// Timed points of an attack: leaves the first observation, touches the zone, is back at the
/// second observation in time, never faster than `vmax`.
pub type Witness = Vec<(f64, Vec3)>;

/// The outcome in one model.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Half the slack `(least attack path length − reach)/2`, metres: positive means secure.
    pub margin: f64,
    /// False when the obstacle-aware bounds could not decide (not secure, no witness).
    pub proven: bool,
    /// A timed attack path when the interval is not secure.
    pub witness: Option<Witness>,
}

/// Times a polyline `path` (length `≤ vmax (t2 − t1)`) at full speed from `t1`, then waits at its
/// end until `t2`.
pub fn time_path(path: &[Vec3], t1: f64, t2: f64, vmax: f64) -> Witness {
    let mut out = vec![(t1, path[0])];
    let mut t = t1;
    for w in path.windows(2) {
        t += (w[1] - w[0]).norm() / vmax;
        out.push((t.min(t2), w[1]));
    }
    if t < t2 {
        out.push((t2, *path.last().expect("non-empty")));
    }
    out
}

/// The free-space outcome of one interval: exact, from the focal minimum.
pub fn free_space(
    x1: &Vec3,
    x2: &Vec3,
    reach: f64,
    t: (f64, f64),
    vmax: f64,
    zone: &Zone,
) -> Outcome {
    let f = min_focal_sum(zone, x1, x2);
    let margin = 0.5 * (f.phi - reach);
    let witness = (margin <= 0.0).then(|| time_path(&[*x1, f.nearest, *x2], t.0, t.1, vmax));
    Outcome {
        margin,
        proven: true,
        witness,
    }
}

/// The strict-sensing outcome: each focus may be anywhere within its observer's range.
pub fn strict(
    o1: (&Vec3, f64),
    o2: (&Vec3, f64),
    reach: f64,
    t: (f64, f64),
    vmax: f64,
    zone: &Zone,
    obstacles: &[crate::scenario::NamedZone],
) -> Outcome {
    // h(p) = (|o1 − p| − r1)⁺ + (|o2 − p| − r2)⁺ is the shortest attack through p; φ(o1, o2) − r1 − r2
    // is a lower bound of min h (secure when it exceeds the reach); candidates give real attacks.
    let f = min_focal_sum(zone, o1.0, o2.0);
    let lower = f.phi - o1.1 - o2.1;
    if lower > reach {
        return Outcome {
            margin: 0.5 * (lower - reach),
            proven: true,
            witness: None,
        };
    }
    let toward = |o: &Vec3, r: f64, p: &Vec3| {
        let d = p - o;
        let n = d.norm();
        if n > r {
            o + d * (r / n)
        } else {
            *p
        }
    };
    let h = |p: &Vec3| ((p - o1.0).norm() - o1.1).max(0.0) + ((p - o2.0).norm() - o2.1).max(0.0);
    let mut candidates = vec![f.nearest];
    candidates.extend(zone_samples(zone));
    let best = candidates
        .iter()
        .map(|p| (h(p), *p))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("a candidate");
    if best.0 <= reach {
        let p = best.1;
        let mut path = [toward(o1.0, o1.1, &p), p, toward(o2.0, o2.1, &p)];
        // a robot is never inside an obstacle: move an end that is to the nearest point of
        // its observer's range outside the obstacles, when the path still fits
        let ends = (
            clear_of(obstacles, path[0], o1, &p),
            clear_of(obstacles, path[2], o2, &p),
        );
        if (ends.0 - p).norm() + (p - ends.1).norm() <= reach {
            (path[0], path[2]) = ends;
        }
        Outcome {
            margin: 0.5 * (best.0 - reach),
            proven: true,
            witness: Some(time_path(&path, t.0, t.1, vmax)),
        }
    } else {
        Outcome {
            margin: 0.5 * (lower - reach),
            proven: false,
            witness: None,
        }
    }
}

/// `e` (a point of the observer's range `B(o, r)`) when it is outside every obstacle; else the
/// point nearest to `p` among `e` pushed just beyond each face of the obstacle holding it that
/// stays in the range and outside every obstacle (`e` itself when none does). The pushed points
/// are outside that obstacle (beyond one of its faces); the nearest one is the nearest point
/// of the range outside it when the obstacle's nearest face is the one crossed.
fn clear_of(
    obstacles: &[crate::scenario::NamedZone],
    e: Vec3,
    observer: (&Vec3, f64),
    p: &Vec3,
) -> Vec3 {
    let deep = |z: &Zone, q: &Vec3| z.contains(q) && z.signed_distance(q) < -1e-9;
    let inside = |q: &Vec3| obstacles.iter().any(|o| deep(&o.zone, q));
    let Some(holder) = obstacles.iter().map(|o| &o.zone).find(|z| deep(z, &e)) else {
        return e;
    };
    holder
        .outward_faces()
        .iter()
        .map(|(n, d)| e + (d - n.dot(&e) + 1e-9) * n)
        .filter(|c| (c - observer.0).norm() <= observer.1 && !inside(c))
        .min_by(|a, b| (a - p).norm().total_cmp(&(b - p).norm()))
        .unwrap_or(e)
}

/// Samples per polygon edge.
const SAMPLES: usize = 256;

/// Points of a zone's boundary to try as touch points (polygons: edges sampled).
fn zone_samples(zone: &Zone) -> Vec<Vec3> {
    match zone {
        Zone::Point(q) => vec![*q],
        Zone::Polygon(p) => p
            .edges()
            .flat_map(|(a, b)| (0..SAMPLES).map(move |k| a + (b - a) * (k as f64 / SAMPLES as f64)))
            .collect(),
        _ => Vec::new(),
    }
}

/// The attack analysis around obstacles of one interval: `x1` observed at `t.0`, `x2` at
/// `t.1`, path length budget `reach`, `free` the free-space outcome.
#[allow(clippy::too_many_arguments)]
pub fn around_obstacles(
    graph: &VisibilityGraph,
    x1: &Vec3,
    x2: &Vec3,
    reach: f64,
    t: (f64, f64),
    vmax: f64,
    zone: &Zone,
    free: &Outcome,
) -> Outcome {
    if free.margin > 0.0 {
        // geodesic ≥ Euclidean: secure in free space is secure here
        return Outcome {
            margin: free.margin,
            proven: true,
            witness: None,
        };
    }
    // Real attack paths: through a sampled boundary point (geodesics to it from both foci), or a
    // taut path x1 → … → u → w → … → x2 whose straight piece u–w crosses the zone. The minimum of
    // g1 + g2 over the zone lies on its boundary or on such a taut path; on the boundary the
    // samples are within `2δ` of it (g1 + g2 is 2-Lipschitz; δ the sample spacing), which gives
    // the lower bound.
    let trees = (graph.tree_from(x1), graph.tree_from(x2));
    let mut best = Shortest::default();
    let boundary_min = through_boundary(graph, &trees, zone, &mut best);
    through_taut_segments(graph, &trees, (x1, x2), zone, &mut best);
    let spacing = match zone {
        Zone::Polygon(p) => {
            p.edges().map(|(a, b)| (b - a).norm()).fold(0.0, f64::max) / SAMPLES as f64
        }
        _ => 0.0,
    };
    let real = best.0.as_ref().map(|b| b.0).unwrap_or(f64::INFINITY);
    let lower = (boundary_min - 2.0 * spacing).min(real);
    match best.0 {
        Some((len, path)) if len <= reach => Outcome {
            margin: 0.5 * (len - reach),
            proven: true,
            witness: Some(time_path(&path, t.0, t.1, vmax)),
        },
        _ if lower > reach => Outcome {
            margin: 0.5 * (lower - reach),
            proven: true,
            witness: None,
        },
        _ => Outcome {
            margin: 0.5 * (lower - reach),
            proven: false,
            witness: None,
        },
    }
}

/// The shortest attack path found so far and its length.
#[derive(Default)]
struct Shortest(Option<(f64, Vec<Vec3>)>);

impl Shortest {
    fn length(&self) -> f64 {
        self.0.as_ref().map(|b| b.0).unwrap_or(f64::INFINITY)
    }

    fn consider(&mut self, len: f64, path: Vec<Vec3>) {
        if len < self.length() {
            self.0 = Some((len, path));
        }
    }
}

/// Paths through the sampled boundary points of the zone (geodesics from both foci); the least
/// geodesic sum over the samples.
fn through_boundary(
    graph: &VisibilityGraph,
    (g1, g2): &(GeodesicTree, GeodesicTree),
    zone: &Zone,
    best: &mut Shortest,
) -> f64 {
    let mut boundary_min = f64::INFINITY;
    for p in &zone_samples(zone) {
        if let (Some((d1, p1)), Some((d2, p2))) =
            (g1.path_to_point(graph, p), g2.path_to_point(graph, p))
        {
            boundary_min = boundary_min.min(d1 + d2);
            let mut path = p1;
            let mut back = p2;
            back.reverse();
            path.extend(back.into_iter().skip(1));
            best.consider(d1 + d2, path);
        }
    }
    boundary_min
}

/// Taut paths `x1 → … → u → w → … → x2` whose straight piece `u–w` (visible) crosses the zone.
fn through_taut_segments(
    graph: &VisibilityGraph,
    (g1, g2): &(GeodesicTree, GeodesicTree),
    (x1, x2): (&Vec3, &Vec3),
    zone: &Zone,
    best: &mut Shortest,
) {
    let nodes = graph.nodes();
    let ends = |x: &Vec3, g: &GeodesicTree| {
        let mut out: Vec<(Vec3, f64, Option<usize>)> = vec![(*x, 0.0, None)];
        out.extend(
            (0..nodes.len())
                .filter(|&i| g.dist[i].is_finite())
                .map(|i| (nodes[i], g.dist[i], Some(i))),
        );
        out
    };
    let (ends1, ends2) = (ends(x1, g1), ends(x2, g2));
    for (u, du, ui) in &ends1 {
        for (w, dw, wi) in &ends2 {
            if du + dw + (u - w).norm() >= best.length()
                || !zone.segment_intersects(u, w)
                || !graph.visible(u, w)
            {
                continue;
            }
            let mut path = match ui {
                Some(i) => g1.path_to_node(graph, *i),
                None => vec![*x1],
            };
            // the touch point: where u–w enters the zone
            let hit = (0..=1000)
                .map(|k| u + (w - u) * (k as f64 / 1000.0))
                .find(|q| zone.contains(q))
                .unwrap_or(*u);
            path.push(hit);
            let mut back = match wi {
                Some(i) => g2.path_to_node(graph, *i),
                None => vec![*x2],
            };
            back.reverse();
            path.extend(back);
            best.consider(du + dw + (u - w).norm(), path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ConvexPolygon;
    use crate::scenario::NamedZone;

    /// A strict witness never starts or ends inside an obstacle: an observer whose range covers
    /// a wall places the attacker's end on the range's part outside it.
    #[test]
    fn strict_witness_ends_outside_obstacles() {
        let wall = Zone::Polygon(ConvexPolygon::rectangle([0.0, 0.0], [1.0, 1.8]).unwrap());
        let obstacles = [NamedZone {
            name: "wall".into(),
            zone: wall.clone(),
            source: 0,
        }];
        let observer = Vec3::new(0.5, 0.5, 0.0);
        let target = Zone::Point(Vec3::new(0.5, 3.0, 0.0));
        let out = strict(
            (&observer, 1.0),
            (&observer, 1.0),
            10.0,
            (0.0, 10.0),
            1.0,
            &target,
            &obstacles,
        );
        let w = out.witness.expect("attackable");
        for (_, q) in [w[0], *w.last().unwrap()] {
            assert!(wall.signed_distance(&q) >= -1e-9, "{q:?} inside the wall");
            assert!(
                (q - observer).norm() <= 1.0 + 1e-9,
                "{q:?} outside the observer's range"
            );
        }
        let length: f64 = w.windows(2).map(|p| (p[1].1 - p[0].1).norm()).sum();
        assert!(length <= 10.0 + 1e-9);
        // without the wall the ends are the range's points nearest the target
        let free = strict(
            (&observer, 1.0),
            (&observer, 1.0),
            10.0,
            (0.0, 10.0),
            1.0,
            &target,
            &[],
        );
        let q = free.witness.unwrap()[0].1;
        assert!((q - Vec3::new(0.5, 1.5, 0.0)).norm() < 1e-12);
    }
}
