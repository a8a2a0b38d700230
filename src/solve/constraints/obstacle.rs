//! C2 outside a convex obstacle: `D = x_j`, ζ = the outside of the obstacle grown by the
//! margin, one face chosen (ADMM); each straight segment beyond its most separating face (the
//! refinement); the best separation of the segment over the faces (the exact violation).

use super::{boundary::Position, Constraint, ConstraintSet, PointRef};
use crate::geometry::{Vec3, Zone};
use crate::solve::problem::Problem;
use crate::solve::socp::{
    linearization::{Forced, Linearization},
    Socp,
};

/// An obstacle constraint of ADMM: agent, step and obstacle (ordered so, as the constraints
/// are written).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct ObstacleKey {
    pub agent: usize,
    pub step: usize,
    pub obstacle: usize,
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
    /// Each neighbour's bounding box grown by the margin (`None`: no box, always tested).
    neighbour_boxes: Vec<Option<(Vec3, Vec3)>>,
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
        let neighbours: std::sync::Arc<[Zone]> = neighbours.into();
        let grown = Vec3::new(margin, margin, margin);
        let neighbour_boxes = neighbours
            .iter()
            .map(|z| match z {
                Zone::Polygon(p) => {
                    let (lo, hi) = p.bounding_box();
                    Some((lo - grown, hi + grown))
                }
                Zone::Box { min, max } => Some((min - grown, max + grown)),
                _ => None,
            })
            .collect();
        let mut o = Self {
            zone,
            faces,
            neighbours,
            neighbour_boxes,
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
            .zip(&self.neighbour_boxes)
            .any(|(z, b)| {
                // a neighbour whose box is farther than the margin is not entered
                let far = b.is_some_and(|(lo, hi)| (0..3).any(|k| q[k] < lo[k] || q[k] > hi[k]));
                !far && z.signed_distance(&q) < self.margin
            })
    }

    /// The most separating face among those that do not lead into a neighbour (among all when
    /// every face does), and its separation.
    fn most_separating(&self, p: &Vec3) -> (usize, f64) {
        let separations = self.faces.iter().map(|(n, d)| n.dot(p) - d).enumerate();
        // the most separating face (the last of equals)
        let best = separations
            .clone()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY));
        if self.neighbours.is_empty() || !self.leads_into_neighbour(p, best.0) {
            return best;
        }
        // the faces in the same order of preference, tested for neighbours only until one is
        // allowed (a many-sided part has hundreds of faces; the first few decide)
        let mut order: Vec<(usize, f64)> = separations.collect();
        order.sort_by(|a, b| b.1.total_cmp(&a.1).then(b.0.cmp(&a.0)));
        order
            .into_iter()
            .find(|&(i, _)| !self.leads_into_neighbour(p, i))
            .unwrap_or(best)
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

/// ADMM's constraint of `key`, its face chosen at `positions`.
pub(crate) fn admm_constraint(
    problem: &Problem,
    key: ObstacleKey,
    positions: &[Vec3],
) -> Constraint {
    let s = problem.scenario;
    let (z, agent) = (&s.obstacles[key.obstacle], &s.agents[key.agent]);
    let p = PointRef {
        agent: key.agent,
        step: key.step,
    };
    outside_obstacle(
        p,
        OutsideObstacle::with_neighbours(
            z.zone.clone(),
            problem.neighbours[key.obstacle].clone(),
            &positions[problem.points.index(p)],
            s.security.margin,
        ),
        format!("obstacle {} {} step {}", z.name, agent.name, key.step),
    )
}

/// The face most separating the segment `[x, y]`: the largest `min(nᵀx − d, nᵀy − d)`.
fn most_separating_face(faces: &[(Vec3, f64)], x: &Vec3, y: &Vec3) -> Option<(Vec3, f64)> {
    faces
        .iter()
        .max_by(|f, g| {
            let sf = (f.0.dot(x) - f.1).min(f.0.dot(y) - f.1);
            let sg = (g.0.dot(x) - g.1).min(g.0.dot(y) - g.1);
            sf.total_cmp(&sg)
        })
        .copied()
}

/// Whether the segment `j..j+1` of agent `a` gets a row for obstacle `o`: `Some(true)` when
/// within [`Linearization::near`] or forced, `Some(false)` when left out though the trust
/// region could reach it, `None` when it cannot be reached.
///
/// The test is on `far = min(dist(x), dist(y)) − |y − x| / 2`, a lower bound of the segment's
/// distance to the obstacle. Most triples of a large fleet are decided without the exact
/// distance (a polygon's edges searched): the distance to the obstacle's bounding box bounds it
/// from below, the distance to one of its points from above, and the answer is the exact one
/// whenever the two bounds agree on it.
fn row(lin: &Linearization, o: usize, a: usize, j: usize) -> Option<bool> {
    let n = lin.s().steps + 1;
    let (x, y) = (lin.x0[a * n + j], lin.x0[a * n + j + 1]);
    let zone = &lin.s().obstacles[o].zone;
    let m = lin.s().security.margin;
    let (near, reach) = (lin.near_of(a) + m + 1e-9, lin.reach() + m + 1e-9);
    let half = 0.5 * (y - x).norm();
    let forced = || lin.forced.obstacles.contains(&(o, a, j));
    let decided = |far: f64| {
        if far > reach {
            None
        } else {
            Some(far <= near || forced())
        }
    };
    if let (Zone::Polygon(poly), Some((lo, hi))) =
        (zone, lin.problem.obstacle_index.bounding_box(o))
    {
        // rounding may put the box's distance a hair above the polygon's at a shared corner
        let tiny = 1e-12 * (1.0 + x.norm().max(y.norm()));
        let to_box = |p: &Vec3| (p.sup(lo).inf(hi) - p).norm();
        let lower = to_box(&x).min(to_box(&y)) - half - tiny;
        let v = &poly.vertices()[0];
        let upper = (x - v).norm().min((y - v).norm()) - half + tiny;
        if lower > reach {
            return None;
        }
        if lower > near && upper <= reach {
            return Some(forced());
        }
    }
    decided(zone.distance(&x).min(zone.distance(&y)) - half)
}

/// Calls `f(obstacle, agent, j)`, in that order, for the segments `j..j+1` the trust region
/// may bring to the obstacle: those whose obstacle's box comes within `reach + m + |y − x| / 2`
/// of the segment's box ([`Problem::obstacle_index`](crate::solve::problem::Problem)). Every
/// other triple is one [`row`] answers `None` for (its obstacle is farther than that from both
/// endpoints), so the rows are those of a scan over every obstacle, in the same order; a
/// warehouse of 800 racks visits a few dozen per segment instead of all.
#[cfg(test)]
fn for_each_reachable_segment(lin: &Linearization, f: impl FnMut(usize, usize, usize)) {
    let m = lin.s().security.margin;
    let reach = lin.reach();
    for_each_segment_near(
        lin,
        |_, x, y| reach + m + 0.5 * (y - x).norm() + 1e-9,
        &[],
        f,
    );
}

/// Calls `f(obstacle, agent, j)` in order for a superset of the rows [`row`] writes
/// (`Some(true)`): an obstacle within `near` of an endpoint (by the index), or a forced row.
fn for_each_row_to_write(lin: &Linearization, f: impl FnMut(usize, usize, usize)) {
    let m = lin.s().security.margin;
    let forced: Vec<_> = lin.forced.obstacles.iter().copied().collect();
    let near = lin.near.min(lin.reach()) + m;
    let radius = |_, x: &Vec3, y: &Vec3| near + 0.5 * (y - x).norm() + 1e-9;
    for_each_segment_near(lin, radius, &forced, f);
}

/// Calls `f(obstacle, agent, j)`, in `(obstacle, agent, j)` order and once each, for every
/// obstacle the index finds within `radius(i, x⁰_i, x⁰_{i+1})` of the segment's box (`i` the
/// index of the segment's first point in `x⁰`) and for the `extra` triples.
fn for_each_segment_near(
    lin: &Linearization,
    radius: impl Fn(usize, &Vec3, &Vec3) -> f64,
    extra: &[(usize, usize, usize)],
    mut f: impl FnMut(usize, usize, usize),
) {
    let (s, n) = (lin.s(), lin.s().steps + 1);
    // per obstacle, its segments in (agent, j) order: the triples come out in order without a
    // sort of the whole list
    let mut per_obstacle: Vec<Vec<(u32, u32)>> = vec![Vec::new(); s.obstacles.len()];
    let mut near = Vec::new();
    for a in 0..s.agents.len() {
        for j in 0..s.steps {
            let (x, y) = (&lin.x0[a * n + j], &lin.x0[a * n + j + 1]);
            let r = radius(a * n + j, x, y);
            lin.problem.obstacle_index.near_segment(x, y, r, &mut near);
            for &o in &near {
                per_obstacle[o].push((a as u32, j as u32));
            }
        }
    }
    for &(o, a, j) in extra {
        per_obstacle[o].push((a as u32, j as u32));
    }
    let sorted = !extra.is_empty();
    for (o, mut segments) in per_obstacle.into_iter().enumerate() {
        if sorted {
            segments.sort_unstable();
            segments.dedup();
        }
        for (a, j) in segments {
            f(o, a as usize, j as usize);
        }
    }
}

/// Every obstacle's outward faces, computed once per call.
fn all_faces(lin: &Linearization) -> Vec<Vec<(Vec3, f64)>> {
    lin.s()
        .obstacles
        .iter()
        .map(|o| o.zone.outward_faces())
        .collect()
}

/// The refinement's rows: one separating face per straight segment and obstacle (the most
/// separating at `x⁰`), both free endpoints beyond it by the margin.
///
/// A row never lets its segment get closer to the face than it is at `x⁰`: with `s⁰` the free
/// endpoints' least separation `nᵀx⁰ − d`, a row that `x⁰` meets (`s⁰ ≥ m`) has no slack, and
/// one that it misses has a slack `σ ≤ m − s⁰` (it may repair the shortfall, not deepen it).
/// `d = 0` still meets every row. Without the bound the exact penalty could trade an
/// obstacle's depth against a window's shortfall, and a round from a start that goes round a
/// thin wall (the timed guess from the obstacle-aware routes, a door in a hospital floor) pulled
/// paths through the wall, where no later round could bring them back to its right side.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp) {
    let m = lin.s().security.margin;
    // a shortfall within the solver's precision lowers the row to x⁰ instead (a slack boxed in
    // [0, 1e-12] is degenerate for an interior-point method)
    let tiny = 1e-7 * lin.s().world_size();
    let faces = all_faces(lin);
    for_each_row_to_write(lin, |oi, a, j| {
        let pts = [
            PointRef { agent: a, step: j },
            PointRef {
                agent: a,
                step: j + 1,
            },
        ];
        if !pts.iter().any(|p| lin.free(*p)) || row(lin, oi, a, j) != Some(true) {
            return;
        }
        let (x, y) = (lin.point(pts[0]), lin.point(pts[1]));
        let Some((n, d)) = most_separating_face(&faces[oi], &x, &y) else {
            return;
        };
        let free = [(pts[0], x), (pts[1], y)].map(|(p, at)| lin.free(p).then_some((p, at)));
        let s0 = free
            .iter()
            .flatten()
            .map(|(_, at)| n.dot(at) - d)
            .fold(f64::INFINITY, f64::min);
        let shortfall = m - s0;
        let floor = if shortfall > 0.0 && shortfall <= tiny {
            s0
        } else {
            m
        };
        let slack = (shortfall > tiny).then(|| socp.bounded_slack(lin.slack_weight, shortfall));
        for (p, _) in free.into_iter().flatten() {
            // nᵀx ≥ d + m − σ  ⇔  −nᵀx − σ + d + m ≤ 0
            let mut e = lin.dot(&(-n), p);
            e.constant += d + floor;
            if let Some(sigma) = slack {
                e.terms.push((sigma, -1.0));
            }
            socp.nonpositive_local(&e);
        }
    });
}

/// The left-out rows that `trial` breaks, each checked as the row it would have been (the face
/// chosen at `x⁰`), on the free points.
///
/// Only obstacles near a segment that moved are tried. For a box, with `δ` the segment's
/// largest endpoint move, `L` its length at `x⁰` and `D` the distance of its endpoint `p` from
/// the box, the row's face separates `x⁰`'s endpoints by `s⁰ ≥ D/√dim − L` (the face of `p`'s
/// largest coordinate offset, less the segment's length for the other endpoint); the row moves
/// by at most `δ`, so it is broken only when `s⁰ − δ < m`, that is `D < √dim (m + δ + L)`.
/// The index's footprint distance is at most `D`, so querying it with that radius misses no
/// broken row. A polygon's most separating face separates by `s⁰ ≥ D sin(θ_min/2) − L`
/// ([`separation_factor`]; near an acute vertex far below the distance), so its radius is
/// `(m + δ + L) / sin(θ_min/2)`; one query takes the larger of the two factors (before session 19 every polygon was tried at every segment
/// the trust region could bring to it: a quarter of a 300-robot warehouse's plan). A trust
/// region that spans the world reaches every triple, and the plain scan over all of
/// them was quadratic in the fleet (a million rack-segment pairs per thousand robots).
pub(crate) fn broken_rows(lin: &Linearization, trial: &[Vec3], out: &mut Forced) {
    let (s, m) = (lin.s(), lin.s().security.margin);
    let faces = all_faces(lin);
    let moved = |i: usize| {
        [i, i + 1]
            .iter()
            .map(|&k| (trial[k] - lin.x0[k]).norm())
            .fold(0.0, f64::max)
    };
    // √dim for a box, 1/sin(θ_min/2) for a polygon (1 without polygons): one radius for
    // both, the larger (a wider query only tries more rows, each exactly)
    let factor = (s.dim as f64)
        .sqrt()
        .max(lin.problem.polygon_separation_factor);
    let reach = lin.reach();
    let radius = |i: usize, x: &Vec3, y: &Vec3| {
        let half = 0.5 * (y - x).norm();
        (factor * (m + moved(i) + 2.0 * half)).min(reach + m + half) + 1e-9
    };
    for_each_segment_near(lin, radius, &[], |o, a, j| {
        if left_out_row_broken(lin, &faces, trial, (o, a, j)) {
            out.obstacles.insert((o, a, j));
        }
    });
}

/// Whether the row of `(obstacle, agent, j)` is one the SOCP left out ([`row`] `Some(false)`)
/// and `trial` breaks it (a free endpoint short of the face chosen at `x⁰` by the margin).
fn left_out_row_broken(
    lin: &Linearization,
    faces: &[Vec<(Vec3, f64)>],
    trial: &[Vec3],
    (o, a, j): (usize, usize, usize),
) -> bool {
    let (n, m) = (lin.s().steps + 1, lin.s().security.margin);
    if row(lin, o, a, j) != Some(false) {
        return false;
    }
    let (x, y) = (&lin.x0[a * n + j], &lin.x0[a * n + j + 1]);
    let Some((nrm, d)) = most_separating_face(&faces[o], x, y) else {
        return false;
    };
    [j, j + 1].iter().any(|&step| {
        lin.free(PointRef { agent: a, step }) && nrm.dot(&trial[a * n + step]) - d < m - 1e-9
    })
}

/// The largest separation `min(nᵀp − d, nᵀq − d)` of the segment `[p, q]` over the obstacle's
/// faces (positive: the whole segment is beyond one face, so outside the obstacle).
fn best_separation(zone: &Zone, p: &Vec3, q: &Vec3) -> f64 {
    use crate::geometry::zone::box_halfspaces;
    let sep = |n: &Vec3, d: f64| (n.dot(p) - d).min(n.dot(q) - d);
    match zone {
        Zone::Polygon(poly) => poly
            .halfplanes()
            .iter()
            .map(|(n, d)| sep(n, *d))
            .fold(f64::NEG_INFINITY, f64::max),
        Zone::Box { min, max } => box_halfspaces(min, max)
            .map(|(n, d)| sep(&n, d))
            .fold(f64::NEG_INFINITY, f64::max),
        _ => f64::INFINITY,
    }
}

/// How much farther than its box a polygon may hold a segment within the margin: `1/sin(θ/2)`
/// for `θ` its smallest interior angle (1 for a degenerate polygon).
///
/// The bound: let `p` be at distance `D` from the convex polygon, `v` its nearest point. On an
/// edge's interior, that edge's face separates `p` by `D`. At a vertex of interior angle `θ`,
/// `p − v` lies in the normal cone spanned by the two adjacent faces' normals `n1`, `n2`,
/// which are `π − θ` apart, so one of them is within `(π − θ)/2` of it:
/// `max(n1ᵀ(p − v), n2ᵀ(p − v)) ≥ D cos((π − θ)/2) = D sin(θ/2)`, and that face's offset
/// passes through `v`. The other end `q` of a segment of length `L` is within `L` of `p`, so
/// the segment's best face separation is at least `D sin(θ_min/2) − L`, and the violation
/// `m − separation` is positive only within `D ≤ (m + L) / sin(θ_min/2)`. A sliver's factor is
/// large and its query covers every obstacle, the plain scan.
pub(crate) fn separation_factor(poly: &crate::geometry::ConvexPolygon) -> f64 {
    let v = poly.vertices();
    let k = v.len();
    let smallest = (0..k)
        .map(|i| {
            let (a, b) = (v[(i + k - 1) % k] - v[i], v[(i + 1) % k] - v[i]);
            let (la, lb) = (a.norm(), b.norm());
            if la > 0.0 && lb > 0.0 {
                (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0).acos()
            } else {
                std::f64::consts::PI
            }
        })
        .fold(std::f64::consts::PI, f64::min);
    // a zero angle gives +∞ (every obstacle a candidate)
    1.0 / (0.5 * smallest).sin()
}

/// The obstacles whose exact [`violation`] of the segment `[p, q]` may be positive, in order,
/// into `out` (a superset; the others' violations are not positive): the boxes whose
/// footprint comes within the margin `m` of the segment's box (a box farther than that along
/// `x` or `y` is separated by its face on that side by more than the margin), and the polygons
/// within `(m + L) · f` of it, `L` the segment's length and `f` the largest
/// [`separation_factor`] (`Problem::polygon_separation_factor`). Before session 19 every
/// polygon was a candidate of every segment: 3 · 10⁹ pairs per pass over a warehouse of 1000
/// robots × 400 steps among 7,920 racks.
pub(crate) fn candidates(problem: &Problem, p: &Vec3, q: &Vec3, out: &mut Vec<usize>) {
    let m = problem.limits.margin;
    let reach = if problem.polygon_obstacles.is_empty() {
        m
    } else {
        (m + (q - p).norm()) * problem.polygon_separation_factor
    };
    if reach.is_finite() {
        problem.obstacle_index.near_segment(p, q, reach + 1e-9, out);
    } else {
        out.clear();
        out.extend(0..problem.scenario.obstacles.len());
    }
}

/// The exact violation of the segment `[p, q]` against `zone`: the margin less its best
/// separation (positive: the segment is not beyond one face by the margin).
pub(crate) fn violation(problem: &Problem, zone: &Zone, p: &Vec3, q: &Vec3) -> f64 {
    problem.limits.margin - best_separation(zone, p, q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::scenario::Scenario;
    use crate::solve::problem::{FreePoints, Problem};

    /// The rows the SOCP writes and the left-out rows a trial breaks, found through the
    /// obstacle index, are those of a scan over every (obstacle, agent, step) triple: on
    /// generated scenarios with boxes and polygons (2-D and 3-D; floors and drones have boxes
    /// alone, where the search is by the move's radius), at trust regions up to the world, with
    /// and without a `near` band and forced rows, for trials that move the points by a
    /// centimetre to several metres (a few far).
    /// The index search is what keeps the timed guess (its trust region spans the world) from
    /// visiting every pair, quadratic in the fleet.
    #[test]
    fn rows_found_through_the_index_are_those_of_the_full_scan() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut broken_total, mut written_total, mut boxes_only) = (0, 0, 0);
        let scenarios = (0..3)
            .flat_map(|k| {
                [
                    Family::Passage,
                    Family::Walls,
                    Family::Drones3d,
                    Family::Floors,
                ]
                .map(|f| (f, k))
            })
            .map(|(f, k)| generate(f, k).toml);
        for toml in scenarios {
            let s = Scenario::from_str(&toml, "generated.toml", false).unwrap();
            if s.obstacles.is_empty() {
                continue;
            }
            let problem = Problem::new(&s);
            boxes_only += problem.polygon_obstacles.is_empty() as usize;
            let x = crate::solve::guess::initial_guess(&problem);
            let layout = FreePoints::all(&s);
            let faces = all_faces_of(&s);
            let (n_obstacles, n_agents, steps) = (s.obstacles.len(), s.agents.len(), s.steps);
            let triples = move || {
                (0..n_obstacles).flat_map(move |o| {
                    (0..n_agents).flat_map(move |a| (0..steps).map(move |j| (o, a, j)))
                })
            };
            for (fraction, near) in [(0.05, 0.0), (0.05, 0.5), (1.0, 0.0), (1.0, 2.0)] {
                let mut forced = Forced::default();
                for t in triples() {
                    if rng.random_bool(0.002) {
                        forced.obstacles.insert(t);
                    }
                }
                let lin = Linearization::for_tests(&problem, &layout, &x, fraction, near, &forced);
                // written: a superset of the scan's rows, in order, no repeats
                let mut visited = Vec::new();
                for_each_row_to_write(&lin, |o, a, j| visited.push((o, a, j)));
                assert!(
                    visited.windows(2).all(|w| w[0] < w[1]),
                    "sorted, no repeats"
                );
                for t in triples().filter(|&(o, a, j)| row(&lin, o, a, j) == Some(true)) {
                    assert!(visited.binary_search(&t).is_ok(), "row {t:?} not written");
                    written_total += 1;
                }
                // broken: exactly the scan's
                let scale: f64 = [0.01, 0.3, 3.0][rng.random_range(0..3)];
                let trial: Vec<Vec3> = x
                    .iter()
                    .map(|p| {
                        let far = if rng.random_bool(0.01) { 10.0 } else { 1.0 };
                        let mut q = *p;
                        for k in 0..s.dim {
                            q[k] += far * scale * rng.random_range(-1.0..1.0);
                        }
                        q
                    })
                    .collect();
                let mut found = Forced::default();
                broken_rows(&lin, &trial, &mut found);
                let scanned: std::collections::HashSet<_> = triples()
                    .filter(|&t| left_out_row_broken(&lin, &faces, &trial, t))
                    .collect();
                assert_eq!(found.obstacles, scanned, "{} at trust {fraction}", s.name);
                broken_total += scanned.len();
            }
        }
        assert!(written_total > 100, "only {written_total} rows written");
        assert!(broken_total > 100, "only {broken_total} broken rows");
        assert!(
            boxes_only >= 3,
            "only {boxes_only} scenarios with boxes alone"
        );
    }

    /// Every obstacle's outward faces.
    fn all_faces_of(s: &Scenario) -> Vec<Vec<(Vec3, f64)>> {
        s.obstacles.iter().map(|o| o.zone.outward_faces()).collect()
    }

    /// The index visits every `(obstacle, agent, j)` a scan over every obstacle would give a
    /// row (`row` not `None`), at trust regions from small to the whole world, on generated
    /// scenarios with obstacles (2-D and 3-D) and on the bench's warehouse of racks.
    #[test]
    fn the_obstacle_index_misses_no_reachable_segment() {
        let mut checked = 0;
        for (family, seed) in (0..3).flat_map(|k| {
            [
                Family::Passage,
                Family::Walls,
                Family::Drones3d,
                Family::Corridor,
            ]
            .map(|f| (f, k))
        }) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            if s.obstacles.is_empty() {
                continue;
            }
            let problem = Problem::new(&s);
            let x = crate::solve::guess::initial_guess(&problem);
            let layout = FreePoints::all(&s);
            let forced = Forced::default();
            for fraction in [0.005, 0.05, 1.0] {
                let lin = Linearization {
                    problem: &problem,
                    layout: &layout,
                    x0: &x,
                    delta: fraction * s.world_size(),
                    slack_weight: 1.0,
                    near: 0.0,
                    agent_near: None,
                    forced: &forced,
                };
                let mut indexed = Vec::new();
                for_each_reachable_segment(&lin, |o, a, j| indexed.push((o, a, j)));
                let mut scanned = Vec::new();
                for o in 0..s.obstacles.len() {
                    for a in 0..s.agents.len() {
                        for j in 0..s.steps {
                            if row(&lin, o, a, j).is_some() {
                                scanned.push((o, a, j));
                            }
                        }
                    }
                }
                assert!(
                    scanned.iter().all(|t| indexed.binary_search(t).is_ok()),
                    "{family:?} {seed} at trust {fraction}: a reachable segment is not visited"
                );
                assert!(
                    indexed.windows(2).all(|w| w[0] < w[1]),
                    "sorted, no repeats"
                );
                checked += scanned.len();
            }
        }
        assert!(checked > 100, "only {checked} reachable segments");
    }

    /// `row`'s answers from the bounding box's and a vertex's distance are those of the exact
    /// test, at trust regions and near distances from small to the whole world, with forced
    /// triples, on generated scenarios whose obstacles are polygons and boxes.
    #[test]
    fn the_row_test_from_bounds_is_the_exact_one() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut polygons, mut answers) = (0, [0usize; 3]);
        for (family, seed) in (0..3).flat_map(|k| {
            [
                Family::Passage,
                Family::Walls,
                Family::Corridor,
                Family::Floors,
            ]
            .map(|f| (f, k))
        }) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let problem = Problem::new(&s);
            let mut x = crate::solve::guess::initial_guess(&problem);
            for p in &mut x {
                p.x += rng.random_range(-0.3..0.3);
                p.y += rng.random_range(-0.3..0.3);
            }
            let layout = FreePoints::all(&s);
            let mut forced = Forced::default();
            for o in 0..s.obstacles.len() {
                forced.obstacles.insert((o, 0, s.steps / 2));
            }
            for (fraction, near) in [(0.005, 0.0), (0.05, 0.3), (0.3, 0.01), (1.0, 0.5)] {
                let lin = Linearization::for_tests(&problem, &layout, &x, fraction, near, &forced);
                let (n, m) = (s.steps + 1, s.security.margin);
                for (o, obstacle) in s.obstacles.iter().enumerate() {
                    polygons += usize::from(matches!(obstacle.zone, Zone::Polygon(_)));
                    for a in 0..s.agents.len() {
                        for j in 0..s.steps {
                            let (p, q) = (x[a * n + j], x[a * n + j + 1]);
                            let zone = &obstacle.zone;
                            let far =
                                zone.distance(&p).min(zone.distance(&q)) - 0.5 * (q - p).norm();
                            let exact = if far > lin.reach() + m + 1e-9 {
                                None
                            } else {
                                Some(
                                    far <= near + m + 1e-9 || forced.obstacles.contains(&(o, a, j)),
                                )
                            };
                            assert_eq!(
                                row(&lin, o, a, j),
                                exact,
                                "{family:?} {seed} ({o}, {a}, {j})"
                            );
                            answers[exact.map_or(0, |b| 1 + usize::from(b))] += 1;
                        }
                    }
                }
            }
        }
        assert!(polygons > 20, "only {polygons} polygons");
        assert!(answers.iter().all(|&k| k > 100), "answers {answers:?}");
    }

    /// Every obstacle whose exact violation of a segment is positive is a candidate, for
    /// random segments around the obstacles of generated scenarios (boxes and polygons).
    #[test]
    fn every_violated_obstacle_is_a_candidate() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let (mut violated, mut skipped) = (0, 0);
        let families = [Family::Passage, Family::Walls, Family::Drones3d];
        for (family, seed) in (0..3).flat_map(|k| families.map(|f| (f, k))) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let problem = Problem::new(&s);
            let (lo, hi) = s.boundary.bounding_box();
            let mut out = Vec::new();
            for _ in 0..2000 {
                let z = if s.dim == 3 {
                    rng.random_range(lo.z..hi.z)
                } else {
                    0.0
                };
                let p = Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    z,
                );
                let dz = if s.dim == 3 { 0.5 } else { 0.0 };
                let step = Vec3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5) * dz,
                );
                let q = p + step;
                candidates(&problem, &p, &q, &mut out);
                for (o, obstacle) in s.obstacles.iter().enumerate() {
                    if violation(&problem, &obstacle.zone, &p, &q) > 0.0 {
                        assert!(out.contains(&o), "{family:?} {seed}: obstacle {o} missed");
                        violated += 1;
                    } else if !out.contains(&o) {
                        skipped += 1;
                    }
                }
            }
        }
        assert!(
            violated > 50 && skipped > 1000,
            "{violated} violated, {skipped} skipped"
        );
    }

    /// [`separation_factor`]'s bound: a segment of length `L` at distance `D > 0` from a
    /// convex polygon is separated by its best face by at least `D / factor − L`, on random
    /// triangles with angles down to a few degrees and random convex polygons, for segments
    /// around them; the bound is nearly attained by some (so a weaker factor fails).
    #[test]
    fn separation_factor_bounds_the_best_face_separation() {
        use crate::geometry::ConvexPolygon;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let (mut checked, mut tight) = (0, 0);
        for case in 0..400 {
            let vertices: Vec<[f64; 2]> = if case % 2 == 0 {
                // a sliver: apex angle from ~3 to ~60 degrees
                let half = rng.random_range(0.025..0.5_f64);
                let len = rng.random_range(0.5..5.0);
                let turn = rng.random_range(0.0..std::f64::consts::TAU);
                [
                    (0.0_f64, 0.0_f64),
                    (len, -len * half.tan()),
                    (len, len * half.tan()),
                ]
                .map(|(x, y)| {
                    [
                        x * turn.cos() - y * turn.sin(),
                        x * turn.sin() + y * turn.cos(),
                    ]
                })
                .to_vec()
            } else {
                let k = rng.random_range(3..9);
                let mut angles: Vec<f64> = (0..k)
                    .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
                    .collect();
                angles.sort_by(f64::total_cmp);
                angles
                    .iter()
                    .map(|t| [2.0 * t.cos(), 2.0 * t.sin()])
                    .collect()
            };
            let Ok(poly) = ConvexPolygon::new(&vertices) else {
                continue;
            };
            let factor = separation_factor(&poly);
            let zone = Zone::Polygon(poly.clone());
            for sample in 0..50 {
                let p = if case % 2 == 0 && sample % 2 == 0 {
                    // beyond the sliver's apex, near its axis: where the bound is attained
                    let axis = Vec3::new(
                        vertices[1][0] + vertices[2][0],
                        vertices[1][1] + vertices[2][1],
                        0.0,
                    )
                    .normalize();
                    let side = Vec3::new(-axis.y, axis.x, 0.0);
                    -axis * rng.random_range(0.1..3.0) + side * rng.random_range(-0.01..0.01)
                } else {
                    Vec3::new(
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-6.0..6.0),
                        0.0,
                    )
                };
                let l = if sample % 4 == 0 {
                    0.0
                } else {
                    rng.random_range(0.0..0.5)
                };
                let turn = rng.random_range(0.0..std::f64::consts::TAU);
                let q = p + Vec3::new(l * turn.cos(), l * turn.sin(), 0.0);
                if zone.segment_intersects(&p, &q) {
                    continue;
                }
                let to_segment = poly
                    .vertices()
                    .iter()
                    .map(|v| (crate::geometry::polygon::closest_on_segment(v, &p, &q) - v).norm())
                    .fold(f64::INFINITY, f64::min);
                let d = zone.distance(&p).min(zone.distance(&q)).min(to_segment);
                let bound = d / factor - (q - p).norm();
                let separation = best_separation(&zone, &p, &q);
                assert!(
                    separation >= bound - 1e-9,
                    "case {case}: separation {separation} below the bound {bound}"
                );
                checked += 1;
                tight += usize::from(l == 0.0 && separation < 1.1 * bound);
            }
        }
        assert!(
            checked > 5000 && tight > 200,
            "{checked} checked, {tight} nearly tight"
        );
    }
}
