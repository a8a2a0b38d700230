//! Reachability constraints between two consecutive observations of one agent (paper §III-IV):
//! ADMM's maps in the two formulations of `[security] formulation`; the refinement's row, the
//! focal sum linearized (an inner approximation, `φ` is convex); the exact violation, the
//! focal shortfall `2a + 2m − φ`.

use super::{
    sets::{HalfLine, Origin, ProjectableSet, TightenedSet},
    Constraint, ConstraintMap, ConstraintSet, PointRef,
};
use crate::geometry::{focal::min_focal_sum, ReachabilityEllipse, Vec3, Zone};
use crate::reachability::{plane::plane_residual, point::point_residual};
use crate::scenario::Formulation;
use crate::solve::choices::{observation_steps_of_all, Choices};
use crate::solve::problem::Problem;
use crate::solve::socp::{
    linearization::{Forced, Linearization},
    Affine, Socp,
};
use std::collections::HashMap;

/// Focal formulation: `D = φ(x_{t1}, x_{t2}) − 2a` (one row), with
/// `φ = min_{p ∈ Z} |p − x1| + |p − x2|` and its envelope gradient
/// ([`crate::geometry::focal`]). Exact: the zone is unreachable iff `D ≥ 0`.
pub struct FocalReachability {
    /// The two observed points `x_{t1}`, `x_{t2}` (the ellipse's foci).
    pub points: [PointRef; 2],
    /// The forbidden zone.
    pub zone: Zone,
    /// The semi-major axis `a = vmax (t2 − t1) / 2`.
    pub semi_major: f64,
}

impl FocalReachability {
    /// The constraint: ζ = `[2·margin, ∞)`, the violation `max(0, −D/2)` (metres: how deep the
    /// ellipse reaches into the zone, at most).
    pub fn constraint(self, margin: f64, label: String) -> Constraint {
        let mut set = TightenedSet::new(
            HalfLine {
                lower: 2.0 * margin,
            },
            HalfLine { lower: 0.0 },
        );
        set.scale = 0.5;
        Constraint::new(self, set, label)
    }
}

impl ConstraintMap for FocalReachability {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        1
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let f = min_focal_sum(&self.zone, &pts[0], &pts[1]);
        value[0] = f.phi - 2.0 * self.semi_major;
        for k in 0..dim {
            jac[k] = f.gradient[k];
            jac[dim + k] = f.gradient[3 + k];
        }
    }
}

/// Paper formulation: the stacked residuals of §IV for the ellipse grown by the margin
/// (semi-major `a + margin`), each projected onto `{0}`; plus, for halfspaces and polygons, both
/// foci outside the zone grown by the margin (docs/paper-errata.md item 9, §IV-D). 3-D boxes,
/// which have no map in the paper, use the focal row instead.
pub struct PaperReachability {
    points: [PointRef; 2],
    zone: Zone,
    semi_major: f64,
    margin: f64,
    rows: usize,
}

impl PaperReachability {
    /// The map between the observed points `points` for `zone`, with semi-major axis
    /// `semi_major` grown by `margin`.
    pub fn new(points: [PointRef; 2], zone: Zone, semi_major: f64, margin: f64) -> Self {
        let rows = match &zone {
            Zone::Point(_) => 3,
            Zone::Halfspace { .. } => 3 + 2,
            Zone::Polygon(p) => 3 * p.vertices().len() + 2,
            Zone::Box { .. } => 1,
        };
        Self {
            points,
            zone,
            semi_major,
            margin,
            rows,
        }
    }

    /// The constraint: ζ = [`PaperResidualSet`].
    pub fn constraint(self, label: String) -> Constraint {
        let set = PaperResidualSet {
            residual_rows: self.residual_rows(),
            margin: self.margin,
            focal_row: matches!(self.zone, Zone::Box { .. }),
        };
        Constraint::new(self, set, label)
    }

    /// Rows of the §IV residuals; the last rows (if any) are the two foci-outside rows.
    fn residual_rows(&self) -> usize {
        match self.zone {
            Zone::Halfspace { .. } | Zone::Polygon(_) => self.rows - 2,
            _ => self.rows,
        }
    }

    /// `f(r, residual r)` for every §IV residual of the zone (none for a box), without
    /// allocating.
    fn for_each_residual(
        &self,
        e: &ReachabilityEllipse,
        mut f: impl FnMut(usize, crate::reachability::ReachabilityResidual),
    ) {
        match &self.zone {
            Zone::Point(q) => f(0, point_residual(e, q)),
            Zone::Halfspace { normal, offset } => f(0, plane_residual(e, normal, *offset)),
            Zone::Polygon(poly) => {
                crate::reachability::polygon::for_each_polygon_residual(e, poly, f)
            }
            Zone::Box { .. } => {}
        }
    }
}

impl ConstraintMap for PaperReachability {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        self.rows
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let cols = 2 * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        if let Zone::Box { .. } = self.zone {
            let f = min_focal_sum(&self.zone, &pts[0], &pts[1]);
            value[0] = f.phi - 2.0 * (self.semi_major + self.margin);
            for k in 0..dim {
                jac[k] = f.gradient[k];
                jac[dim + k] = f.gradient[3 + k];
            }
            return;
        }
        let e = ReachabilityEllipse::new(pts[0], pts[1], self.semi_major + self.margin)
            .with_jacobian_dim(dim);
        self.for_each_residual(&e, |r, rr| {
            for k in 0..3 {
                value[3 * r + k] = rr.value[k];
                for c in 0..dim {
                    jac[(3 * r + k) * cols + c] = rr.jacobian[(k, c)];
                    jac[(3 * r + k) * cols + dim + c] = rr.jacobian[(k, 3 + c)];
                }
            }
        });
        // foci outside: signed distance to the zone (one row per focus)
        let base = self.residual_rows();
        if base < self.rows {
            for f in 0..2 {
                let p = pts[f];
                let (sd, grad) = signed_distance_gradient(&self.zone, &p);
                value[base + f] = sd;
                for c in 0..dim {
                    jac[(base + f) * cols + f * dim + c] = grad[c];
                }
            }
        }
    }
}

/// ζ of the paper formulation: `{0}` for the §IV residual rows, `[margin, ∞)` for the two
/// foci-outside rows (the product of convex sets, projected row block by row block). For the
/// focal row of a 3-D box, `[0, ∞)`.
pub struct PaperResidualSet {
    /// Rows of the §IV residuals (the rows after them are the foci rows).
    pub residual_rows: usize,
    /// The margin the foci keep from the zone.
    pub margin: f64,
    /// The map is one focal row (`φ − 2(a + margin)`; 3-D boxes).
    pub focal_row: bool,
}

impl ConstraintSet for PaperResidualSet {
    fn project(&mut self, v: &mut [f64]) {
        if self.focal_row {
            return HalfLine { lower: 0.0 }.project(v);
        }
        let base = self.residual_rows;
        Origin.project(&mut v[..base]);
        for x in v[base..].chunks_mut(1) {
            HalfLine { lower: self.margin }.project(x);
        }
    }
    fn violation(&self, v: &[f64]) -> f64 {
        if self.focal_row {
            return (-0.5 * v[0]).max(0.0);
        }
        let base = self.residual_rows;
        let res = v[..base].iter().map(|x| x * x).sum::<f64>().sqrt();
        let foci = v[base..].iter().map(|x| (-x).max(0.0)).fold(0.0, f64::max);
        res.max(foci)
    }
    fn is_convex(&self) -> bool {
        true
    }
}

/// Signed distance of `p` to a halfspace or polygon (negative inside) and its gradient.
fn signed_distance_gradient(zone: &Zone, p: &Vec3) -> (f64, Vec3) {
    match zone {
        Zone::Halfspace { normal, offset } => (offset - normal.dot(p), -normal),
        Zone::Polygon(poly) => {
            let sd = poly.signed_distance(p);
            let q = poly.nearest_boundary_point(p);
            let d = Vec3::new(p.x - q.x, p.y - q.y, 0.0);
            let n = d.norm();
            let g = if n > 1e-15 {
                d / n * sd.signum()
            } else {
                Vec3::zeros()
            };
            (sd, g)
        }
        _ => (0.0, Vec3::zeros()),
    }
}

/// A reachability constraint of ADMM: agent, the interval's observation steps, and the zone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct ReachabilityKey {
    pub agent: usize,
    pub from: usize,
    pub to: usize,
    pub zone: usize,
}

/// ADMM's reachability constraint of each key, in `formulation`.
pub(crate) fn admm_constraints(
    problem: &Problem,
    keys: &[ReachabilityKey],
    formulation: Formulation,
) -> Vec<Constraint> {
    let s = problem.scenario;
    let margin = problem.limits.margin;
    keys.iter()
        .map(|k| {
            let (agent, z) = (&s.agents[k.agent], &s.forbidden[k.zone]);
            let pts = [
                PointRef {
                    agent: k.agent,
                    step: k.from,
                },
                PointRef {
                    agent: k.agent,
                    step: k.to,
                },
            ];
            let semi = agent.vmax * (k.to - k.from) as f64 * s.dt / 2.0;
            let name = format!("reachability {} {}-{} {}", agent.name, k.from, k.to, z.name);
            match formulation {
                Formulation::Focal => FocalReachability {
                    points: pts,
                    zone: z.zone.clone(),
                    semi_major: semi,
                }
                .constraint(margin, name),
                Formulation::Paper => {
                    PaperReachability::new(pts, z.zone.clone(), semi, margin).constraint(name)
                }
            }
        })
        .collect()
}

/// Whether the row of agent `a`'s interval from step `from` against zone `z` (`key`), with
/// focal sum `phi` needing `need`, is written (see [`Linearization::row_status`]; each end
/// moves at most the trust region's reach, the focal sum by at most twice that).
fn row(lin: &Linearization, key: (usize, usize, usize), phi: f64, need: f64) -> Option<bool> {
    let forced = lin.forced.reachability.contains(&key);
    lin.row_status(phi - need, 2.0, forced, lin.near_of(key.0))
}

/// The cheap lower bound `dist(x1, Z) + dist(x2, Z) ≤ φ` of the focal minimum (the focal point
/// is in `Z`), which decides most pairs without the exact minimization.
fn distance_bound(zone: &Zone, x1: &Vec3, x2: &Vec3) -> f64 {
    zone.distance(x1) + zone.distance(x2)
}

/// Whether the zone is out of the trust region's reach for an interval whose [`distance_bound`]
/// is `bound`: its row would be `None` in [`row`] (with a rounding allowance, so that the bound
/// never decides a row the exact focal sum would write). With a thousand zones (a crossing's
/// cells) the bound decides nearly every pair.
fn out_of_reach(lin: &Linearization, bound: f64, need: f64) -> bool {
    bound - need > 2.0 * lin.reach() + 1e-9 + 1e-9 * (1.0 + bound)
}

/// Whether the [`distance_bound`] already keeps the row beyond the near band, so that [`row`]
/// cannot write it unless forced (the exact focal sum, an Eberly root per pair, is then
/// skipped; the same rounding allowance as [`out_of_reach`]). With a world-wide trust region
/// (the timed guess) every pair is in reach, and the pairs grow with intervals × zones,
/// quadratic in a fleet whose zones grow with it.
fn beyond_near(lin: &Linearization, a: usize, bound: f64, need: f64) -> bool {
    bound - need > 2.0 * lin.near_of(a) + 1e-9 + 1e-9 * (1.0 + bound)
}

/// Whether a left-out row cannot be broken by a trial that moves the interval's ends by `moved`
/// (the sum of the two moves): the focal sum's gradient has a unit vector per focus, so the
/// linearized row drops by at most `moved` from `φ(x⁰) ≥ bound` (the [`distance_bound`]).
fn unbreakable(bound: f64, need: f64, moved: f64) -> bool {
    bound - moved >= need + 1e-9 * (1.0 + bound)
}

/// The forbidden zones (indices ascending, into `out`) that can have a [`distance_bound`] of
/// at most `t` for the interval with foci `x1`, `x2`: every other zone's bound exceeds `t`.
///
/// The distance to a convex zone is a convex function, so `dist(m, Z) ≤ (dist(x1, Z) +
/// dist(x2, Z)) / 2` at the midpoint `m`: a zone whose bound is at most `t` comes within `t/2`
/// of `m`, and so does its bounding box (a polygon's in `x, y`, the distance it measures). The
/// query is the box of half-width `t/2` (widened by a relative `1e-6` against rounding) around
/// `m` in the zones' box index; half-planes have no box and are always listed. With a thousand
/// zones (a warehouse's cages, a crossing's cells) and the timed guess's world-wide trust
/// region, the loops below otherwise computed two polygon distances per interval and zone in
/// every pass (a fifth of an aisles plan at 300 × 400).
pub(crate) fn zones_within(problem: &Problem, x1: &Vec3, x2: &Vec3, t: f64, out: &mut Vec<usize>) {
    let half = 0.5 * t * (1.0 + 1e-6) + 1e-6;
    let pad = Vec3::new(half, half, 0.0);
    let mid = 0.5 * (x1 + x2);
    problem
        .forbidden_index
        .overlapping(&(mid - pad), &(mid + pad), out);
}

/// The forced reachability rows grouped by interval: `(agent, from step)` to its zones.
fn forced_by_interval(forced: &Forced) -> HashMap<(usize, usize), Vec<usize>> {
    let mut by_interval: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for &(a, from, zi) in &forced.reachability {
        by_interval.entry((a, from)).or_default().push(zi);
    }
    by_interval
}

/// The refinement's rows: `φ(x⁰) + ∇φᵀd ≥ 2a + 2m − σ` per interval with a free end and zone.
/// Only the zones [`zones_within`] the near band (and the forced ones) are visited: every
/// other zone's bound puts it [`beyond_near`], and it is not forced.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp, ch: &Choices) {
    let s = lin.s();
    let forced = forced_by_interval(lin.forced);
    let mut zones = Vec::new();
    for (a, steps) in observation_steps_of_all(s, ch).iter().enumerate() {
        for w in steps.windows(2) {
            let (p, q) = (
                PointRef {
                    agent: a,
                    step: w[0],
                },
                PointRef {
                    agent: a,
                    step: w[1],
                },
            );
            if !lin.free(p) && !lin.free(q) {
                continue;
            }
            let need = lin.problem.need(a, w[0], w[1]);
            let (x1, x2) = (lin.point(p), lin.point(q));
            zones_within(lin.problem, &x1, &x2, need + 2.0 * lin.near, &mut zones);
            if let Some(extra) = forced.get(&(a, w[0])) {
                zones.extend_from_slice(extra);
                zones.sort_unstable();
                zones.dedup();
            }
            for &zi in &zones {
                let z = &s.forbidden[zi];
                let bound = distance_bound(&z.zone, &x1, &x2);
                if out_of_reach(lin, bound, need)
                    || (beyond_near(lin, a, bound, need)
                        && !lin.forced.reachability.contains(&(a, w[0], zi)))
                {
                    continue;
                }
                let f = min_focal_sum(&z.zone, &x1, &x2);
                if row(lin, (a, w[0], zi), f.phi, need) != Some(true) {
                    continue;
                }
                // φ0 + g·d ≥ need − σ  ⇔  need − φ0 − g·d − σ ≤ 0
                let mut e = Affine {
                    terms: Vec::new(),
                    constant: need - f.phi,
                };
                for (i, pt) in [p, q].iter().enumerate() {
                    if let Some(c) = lin.layout.column(*pt) {
                        for k in 0..s.dim {
                            e.terms.push((c + k, -f.gradient[3 * i + k]));
                        }
                    }
                }
                e.terms.push((socp.slack(lin.slack_weight), -1.0));
                socp.nonpositive_local(&e);
            }
        }
    }
}

/// The left-out rows that `trial` breaks, each checked as the row it would have been (the
/// focal sum linearized at `x⁰`), on the free points.
/// Only the zones [`zones_within`] `need + moved` are visited: every other zone's bound makes
/// its row [`unbreakable`].
pub(crate) fn broken_rows(lin: &Linearization, trial: &[Vec3], ch: &Choices, out: &mut Forced) {
    let (s, n) = (lin.s(), lin.s().steps + 1);
    let mut zones = Vec::new();
    for (a, steps) in observation_steps_of_all(s, ch).iter().enumerate() {
        for w in steps.windows(2) {
            let need = lin.problem.need(a, w[0], w[1]);
            let moved: f64 = [w[0], w[1]]
                .iter()
                .filter(|&&step| lin.free(PointRef { agent: a, step }))
                .map(|&step| (trial[a * n + step] - lin.x0[a * n + step]).norm())
                .sum();
            let (p, q) = (&lin.x0[a * n + w[0]], &lin.x0[a * n + w[1]]);
            zones_within(lin.problem, p, q, need + moved, &mut zones);
            for &zi in &zones {
                let z = &s.forbidden[zi];
                let bound = distance_bound(&z.zone, p, q);
                if out_of_reach(lin, bound, need) || unbreakable(bound, need, moved) {
                    continue;
                }
                let f = min_focal_sum(&z.zone, p, q);
                if row(lin, (a, w[0], zi), f.phi, need) != Some(false) {
                    continue;
                }
                let mut linear = f.phi;
                for (i, &step) in [w[0], w[1]].iter().enumerate() {
                    if lin.free(PointRef { agent: a, step }) {
                        let d = trial[a * n + step] - lin.x0[a * n + step];
                        linear += (0..s.dim)
                            .map(|k| f.gradient[3 * i + k] * d[k])
                            .sum::<f64>();
                    }
                }
                if linear < need - 1e-9 {
                    out.reachability.insert((a, w[0], zi));
                }
            }
        }
    }
}

/// The exact violation of agent `a`'s interval between observations at steps `from` and `to`
/// against `zone` at `x`: the focal shortfall `2a + 2m − φ`, positive when the interval's
/// ellipse, grown by the margin, meets the zone.
///
/// Exact when positive. `φ ≥ dist(x1, Z) + dist(x2, Z)` (the focal point is in `Z`), so when
/// that bound already reaches `2a + 2m` the zone is clear and the minimization is skipped: the
/// value is then `2a + 2m` less the bound, not positive but only an upper bound of the exact
/// (negative) slack. Every caller uses the positive part (a violation, a shortfall sum); with
/// hundreds of zones (cages in a warehouse) the bound decides nearly every pair.
pub(crate) fn focal_shortfall(
    problem: &Problem,
    x: &[Vec3],
    a: usize,
    (from, to): (usize, usize),
    zone: &Zone,
) -> f64 {
    let n = problem.scenario.steps + 1;
    let (x1, x2) = (&x[a * n + from], &x[a * n + to]);
    let need = problem.need(a, from, to);
    let bound = distance_bound(zone, x1, x2);
    if bound >= need {
        return need - bound;
    }
    need - min_focal_sum(zone, x1, x2).phi
}

/// The exact violations of every interval under `ch` and zone at `x`: `f(agent, shortfall)`,
/// for the zones [`zones_within`] the interval's `need` (every other zone's shortfall is
/// negative: no violation).
pub(crate) fn violations(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    f: &mut impl FnMut(&[usize], f64),
) {
    let (s, n) = (problem.scenario, problem.scenario.steps + 1);
    let mut zones = Vec::new();
    for (a, steps) in observation_steps_of_all(s, ch).iter().enumerate() {
        for w in steps.windows(2) {
            let need = problem.need(a, w[0], w[1]);
            zones_within(
                problem,
                &x[a * n + w[0]],
                &x[a * n + w[1]],
                need,
                &mut zones,
            );
            for &zi in &zones {
                let zone = &s.forbidden[zi].zone;
                f(&[a], focal_shortfall(problem, x, a, (w[0], w[1]), zone));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::scenario::Scenario;
    use crate::solve::problem::{FreePoints, Problem};
    use crate::solve::socp::linearization::Forced;
    use rand::{Rng, SeedableRng};

    /// `zones_within` lists every zone whose distance bound is at most `t`, in ascending
    /// order without repeats, on random fields of a few hundred zones (triangles and boxes,
    /// small and large, points, a half-plane) at random foci (2-D and 3-D heights) and
    /// thresholds from centimetres to the world; and it leaves most zones out of short
    /// queries (else the index would prove nothing).
    #[test]
    fn zones_within_lists_every_zone_the_bound_keeps() {
        use crate::geometry::polygon::ConvexPolygon;
        use crate::scenario::NamedZone;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let g = generate(Family::Lanes, 0);
        let mut s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
        let (mut listed, mut kept, mut visited) = (0usize, 0usize, 0usize);
        for field in 0..6 {
            let mut zones = Vec::new();
            for _ in 0..300 {
                let c = Vec3::new(
                    rng.random_range(-50.0..50.0),
                    rng.random_range(-50.0..50.0),
                    0.0,
                );
                let size = [0.1, 1.0, 10.0][rng.random_range(0..3)];
                let zone = match rng.random_range(0..3) {
                    0 => Zone::Point(Vec3::new(c.x, c.y, rng.random_range(-2.0..2.0))),
                    1 => Zone::Box {
                        min: c - Vec3::new(size, 0.5 * size, 1.0),
                        max: c + Vec3::new(size, 0.5 * size, 1.0),
                    },
                    _ => Zone::Polygon(
                        ConvexPolygon::new(&[
                            [c.x, c.y],
                            [c.x + size, c.y + 0.2 * size],
                            [c.x + 0.3 * size, c.y + size],
                        ])
                        .unwrap(),
                    ),
                };
                zones.push(zone);
            }
            if field % 2 == 1 {
                zones.push(Zone::Halfspace {
                    normal: Vec3::new(0.6, 0.8, 0.0),
                    offset: 70.0,
                });
            }
            s.forbidden = zones
                .into_iter()
                .enumerate()
                .map(|(i, zone)| NamedZone {
                    name: format!("z{i}"),
                    zone,
                    source: i,
                })
                .collect();
            let problem = Problem::new(&s);
            let mut out = Vec::new();
            for _ in 0..300 {
                let mut point = || {
                    Vec3::new(
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-3.0..3.0),
                    )
                };
                let x1 = point();
                let x2 = x1 + (point() - x1) * [0.01, 0.1, 1.0][rng.random_range(0..3)];
                let t = [0.05, 1.0, 10.0, 300.0][rng.random_range(0..4)] + (x1 - x2).norm();
                zones_within(&problem, &x1, &x2, t, &mut out);
                assert!(out.windows(2).all(|w| w[0] < w[1]), "not ascending");
                if t < 5.0 {
                    listed += out.len();
                    visited += s.forbidden.len();
                }
                for (zi, z) in s.forbidden.iter().enumerate() {
                    if distance_bound(&z.zone, &x1, &x2) <= t {
                        kept += 1;
                        assert!(
                            out.binary_search(&zi).is_ok(),
                            "zone {zi} ({:?}) has bound {} <= {t} but is not listed",
                            z.zone,
                            distance_bound(&z.zone, &x1, &x2)
                        );
                    }
                }
            }
        }
        eprintln!("{kept} zones within the bound; short queries: {listed} listed of {visited}");
        assert!(kept > 1000, "too few zones within the bound: {kept}");
        assert!(
            listed * 10 < visited,
            "short queries list {listed} of {visited}"
        );
    }

    /// The two bounds that skip the exact focal sum never skip a row the exact test keeps: a
    /// pair `beyond_near` is not written by [`row`] unforced, and an `unbreakable` one is not
    /// broken by its linearization, at random points and moves (centimetres to metres) on
    /// generated scenarios with zones (2-D and 3-D), at trust regions up to the world. Also
    /// checks what `unbreakable` rests on: a unit vector (at most) per focus in the gradient.
    #[test]
    fn the_distance_bounds_skip_only_rows_the_exact_focal_sum_skips() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let (mut skipped_write, mut skipped_broken) = (0, 0);
        for family in [
            Family::Lanes,
            Family::Patrol,
            Family::Drones3d,
            Family::Passage,
        ] {
            for seed in 0..3 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                let problem = Problem::new(&s);
                let x = crate::solve::guess::initial_guess(&problem);
                let layout = FreePoints::all(&s);
                let forced = Forced::default();
                let n = s.steps + 1;
                for (fraction, near) in [(0.05, 0.0), (0.3, 0.5), (1.0, 2.0)] {
                    let lin =
                        Linearization::for_tests(&problem, &layout, &x, fraction, near, &forced);
                    for _ in 0..200 {
                        let a = rng.random_range(0..s.agents.len());
                        let j1 = rng.random_range(0..s.steps);
                        let j2 = rng.random_range(j1 + 1..=s.steps);
                        let need = problem.need(a, j1, j2);
                        let (x1, x2) = (x[a * n + j1], x[a * n + j2]);
                        let moved = [0.01, 0.3, 3.0][rng.random_range(0..3)];
                        for (zi, z) in s.forbidden.iter().enumerate() {
                            let f = min_focal_sum(&z.zone, &x1, &x2);
                            let steepest = (0..2)
                                .map(|i| {
                                    let g = Vec3::new(
                                        f.gradient[3 * i],
                                        f.gradient[3 * i + 1],
                                        f.gradient[3 * i + 2],
                                    );
                                    assert!(g.norm() <= 1.0 + 1e-9, "gradient {g:?}");
                                    g.norm()
                                })
                                .fold(0.0, f64::max);
                            let bound = distance_bound(&z.zone, &x1, &x2);
                            if beyond_near(&lin, a, bound, need) {
                                skipped_write += 1;
                                assert_ne!(row(&lin, (a, j1, zi), f.phi, need), Some(true));
                            }
                            if unbreakable(bound, need, moved) {
                                skipped_broken += 1;
                                // the worst moves of total length `moved`: all of it
                                // against the steeper focus's gradient
                                let worst = f.phi - moved * steepest;
                                assert!(worst >= need - 1e-9, "{} {worst} {need}", s.name);
                            }
                        }
                    }
                }
            }
        }
        assert!(
            skipped_write > 100 && skipped_broken > 100,
            "{skipped_write} {skipped_broken}"
        );
    }
}
