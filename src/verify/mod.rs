//! An audit of a plan written independently of the optimizer: it recomputes every constraint and
//! every reachability interval from the plan file and the scenario alone (it never calls the
//! optimizer's constraint maps), and searches for undetected attacks in the free-space model
//! (the paper's): an attack exists on an interval iff some point of a forbidden zone has focal sum
//! `< vmax (t2 − t1)`, which the exact focal minimum `φ` decides.
//!
//! Three attacker models ([`attack`]): free space (the paper's, exact), around obstacles
//! (visibility graph), strict sensing (observation radius charged to the attacker); every attack
//! found comes with a witness path. Straight segments between steps that cut an obstacle are
//! reported too.

pub mod attack;
pub mod clearance;
pub mod json;
pub mod observations;
mod runs;

use crate::geometry::{ReachabilityEllipse, Vec3};
use crate::plan::LoadedPlan;
use crate::scenario::Scenario;

/// One audited requirement.
#[derive(Clone, Debug)]
pub struct Check {
    /// The constraint kind, e.g. `velocity`.
    pub kind: &'static str,
    /// What was checked.
    pub label: String,
    /// Metres by which it holds (negative: violated by that much).
    pub margin: f64,
    /// Whether it holds.
    pub ok: bool,
}

/// A reachability interval recomputed from the plan.
#[derive(Clone, Debug)]
pub struct Interval {
    /// The agent's index.
    pub agent: usize,
    /// The observation step it starts at.
    pub from_step: usize,
    /// The observation step it ends at.
    pub to_step: usize,
    /// The observed positions (the ellipse's foci).
    pub foci: [Vec3; 2],
    /// The semi-major axis, metres.
    pub semi_major: f64,
    /// `(φ − 2a)/2` for the tightest zone: positive means no undetected attack (free space).
    pub focal_margin: f64,
    /// The same in the obstacle-aware model (a 3-D scenario: the free-space value).
    pub obstacle_margin: f64,
    /// The same in the strict sensing model.
    pub strict_margin: f64,
    /// Whether the obstacle-aware bounds decided (false: not secure, no witness found).
    pub obstacle_proven: bool,
    /// The ellipse's least clearance of the zones, metres (negative: overlap).
    pub min_clearance: f64,
    /// The nearest forbidden zone.
    pub nearest_zone: Option<usize>,
}

/// An undetected attack with its witness path.
#[derive(Clone, Debug)]
pub struct Attack {
    /// The agent's index.
    pub agent: usize,
    /// The zone's index.
    pub zone: usize,
    /// The sensing model it was found in.
    pub model: attack::Model,
    /// The observation step the interval starts at.
    pub from_step: usize,
    /// The observation step the interval ends at.
    pub to_step: usize,
    /// The timed witness path.
    pub witness: attack::Witness,
}

/// The straight segment of `agent` from `step` to `step + 1` cuts obstacle `obstacle`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SegmentCrossing {
    /// The agent's index.
    pub agent: usize,
    /// The segment's first step.
    pub step: usize,
    /// The obstacle's index.
    pub obstacle: usize,
}

impl SegmentCrossing {
    /// `r1 segment 3-4 cuts obstacle wall`.
    pub fn describe(&self, s: &Scenario) -> String {
        format!(
            "{} segment {}-{} cuts obstacle {}",
            s.agents[self.agent].name,
            self.step,
            self.step + 1,
            s.obstacles[self.obstacle].name
        )
    }
}

/// The verifier's findings: every check, every interval, every attack.
#[derive(Clone, Debug)]
pub struct Report {
    /// Every constraint check.
    pub checks: Vec<Check>,
    /// Every reachability interval.
    pub intervals: Vec<Interval>,
    /// Every attack found, in every model.
    pub attacks: Vec<Attack>,
    /// Straight segments between consecutive steps that cut an obstacle.
    pub segment_crossings: Vec<SegmentCrossing>,
    /// The observations counted, per agent (start and goal included), derived from the
    /// scenario and the trajectories.
    pub observations: Vec<Vec<observations::CountedObservation>>,
}

impl Report {
    /// Every constraint met.
    pub fn constraints_ok(&self) -> bool {
        self.checks.iter().all(|c| c.ok)
    }
    /// Every constraint met except, possibly, straight segments through obstacles.
    pub fn constraints_ok_at_steps(&self) -> bool {
        self.checks.iter().all(|c| c.ok || c.kind == "segment")
    }
    /// Secure in the free-space model (the paper's guarantee, what the optimizer enforces).
    pub fn secure(&self) -> bool {
        self.intervals.iter().all(|i| i.focal_margin > 0.0)
    }
    /// Secure around obstacles (every interval proven).
    pub fn secure_around_obstacles(&self) -> bool {
        self.intervals
            .iter()
            .all(|i| i.obstacle_margin > 0.0 && i.obstacle_proven)
    }
    /// Secure in the strict sensing model.
    pub fn secure_strict(&self) -> bool {
        self.intervals.iter().all(|i| i.strict_margin > 0.0)
    }
    /// The least margin around obstacles.
    pub fn worst_obstacle_margin(&self) -> f64 {
        self.intervals
            .iter()
            .map(|i| i.obstacle_margin)
            .fold(f64::INFINITY, f64::min)
    }
    /// The least margin in the strict model.
    pub fn worst_strict_margin(&self) -> f64 {
        self.intervals
            .iter()
            .map(|i| i.strict_margin)
            .fold(f64::INFINITY, f64::min)
    }
    /// The least free-space margin.
    pub fn worst_margin(&self) -> f64 {
        self.intervals
            .iter()
            .map(|i| i.focal_margin)
            .fold(f64::INFINITY, f64::min)
    }
    /// `violated` (some constraint fails), `secure` (free space) or `attackable`: a plan file's
    /// `solver.verdict`.
    pub fn verdict(&self) -> &'static str {
        if !self.constraints_ok() {
            "violated"
        } else if self.secure() {
            "secure"
        } else {
            "attackable"
        }
    }
    /// The largest violation of a constraint of the scenario as written, metres (0 when every
    /// check has a non-negative margin; a check without a finite margin, e.g. an observation
    /// claim no entry backs, counts as a failure but not here).
    pub fn max_violation(&self) -> f64 {
        self.checks
            .iter()
            .map(|c| -c.margin)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
    }
    /// The failed checks.
    pub fn failures(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.ok)
    }
}

/// The largest constraint tolerance an audit accepts, as a fraction of the world's diagonal.
pub const MAX_TOLERANCE: f64 = 1e-3;

/// A constraint tolerance the audit refuses (`--tol`, or the library's `tol`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{value} m is not a tolerance the audit accepts: it must be a finite number from 0 to {max:.3e} m ({MAX_TOLERANCE} of the world's diagonal); a larger one would call a plan secure that misses a meeting or cuts a wall by that much")]
pub struct ToleranceError {
    /// The tolerance given.
    pub value: f64,
    /// The largest accepted for the scenario.
    pub max: f64,
}

/// `tol` when an audit of `s` accepts it: finite, non-negative and at most [`MAX_TOLERANCE`]
/// of the world's diagonal (the audit allows every constraint that much, so an unbounded one,
/// `inf` or `1e308`, would make every plan secure).
pub fn checked_tolerance(s: &Scenario, tol: f64) -> Result<f64, ToleranceError> {
    let max = MAX_TOLERANCE * s.world_size();
    if tol.is_finite() && (0.0..=max).contains(&tol) {
        Ok(tol)
    } else {
        Err(ToleranceError { value: tol, max })
    }
}

/// Audits `plan` against `s` with tolerance `tol` (metres): every constraint, and the
/// reachability of every forbidden zone between the observations it derives itself from the
/// scenario and the trajectories (the plan's own lists are checked, never trusted).
///
/// ```
/// use coplan::{plan::PlanFile, scenario::Scenario};
/// let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
/// let s = Scenario::from_file(&dir.join("scenarios/paper.toml")).unwrap();
/// // trajectories only, as another planner would write them: straight lines
/// let agents: Vec<String> = s.agents.iter().map(|a| {
///     let points: Vec<String> = (0..=s.steps).map(|j| {
///         let p = a.start + (a.goal - a.start) * (j as f64 / s.steps as f64);
///         format!("[{}, {}]", p.x, p.y)
///     }).collect();
///     format!(r#"{{"name": "{}", "trajectory": [{}]}}"#, a.name, points.join(", "))
/// }).collect();
/// let text = format!(r#"{{"format": "coplan-plan/1", "agents": [{}]}}"#, agents.join(", "));
/// let plan = PlanFile::parse(&text, "straight.json", &s).unwrap();
/// let report = coplan::verify::audit(&s, &plan, 1e-4);
/// // straight lines at full speed leave time to slip into a protected zone unseen
/// assert!(!report.secure() && !report.attacks.is_empty());
/// ```
pub fn audit(s: &Scenario, plan: &LoadedPlan, tol: f64) -> Report {
    let tr = &plan.trajectories;
    let mut checks = Vec::new();
    // the obstacles with their boxes, for the checks that go through the trajectories' runs
    let obstacles: Vec<runs::BoundedZone> = s
        .obstacles
        .iter()
        .map(|o| runs::BoundedZone::new(&o.zone))
        .collect();
    agent_checks(s, tr, &obstacles, tol, &mut checks);
    separation_checks(s, tr, tol, &mut checks);
    waypoint_checks(s, tr, tol, &mut checks);
    // the observations counted: derived from the scenario and the trajectories, never taken
    // from the plan's claims (see `observations`)
    let observed = observations::derive(s, plan, tol, &mut checks);
    let (intervals, attacks) = reachability(s, tr, &observed, true);
    let segment_crossings = segment_checks(s, tr, &obstacles, tol, &mut checks);
    Report {
        checks,
        intervals,
        attacks,
        segment_crossings,
        observations: observed,
    }
}

/// A check with its margin (`ok` within the tolerance).
fn check(kind: &'static str, label: String, margin: f64, tol: f64) -> Check {
    Check {
        kind,
        label,
        margin,
        ok: margin >= -tol,
    }
}

/// Per agent: start, goal, speed, boundary and every obstacle, each at its worst step.
fn agent_checks(
    s: &Scenario,
    tr: &[Vec<Vec3>],
    obstacles: &[runs::BoundedZone],
    tol: f64,
    checks: &mut Vec<Check>,
) {
    let mut push = |kind: &'static str, label: String, margin: f64| {
        checks.push(check(kind, label, margin, tol));
    };
    for (a, agent) in s.agents.iter().enumerate() {
        let t = &tr[a];
        push(
            "start",
            format!("{} start", agent.name),
            -(t[0] - agent.start).norm(),
        );
        push(
            "goal",
            format!("{} goal", agent.name),
            -(t[s.steps] - agent.goal).norm(),
        );
        let mut worst_speed = (f64::INFINITY, 0);
        for j in 0..s.steps {
            let m = agent.vmax * s.dt - (t[j + 1] - t[j]).norm();
            if m < worst_speed.0 {
                worst_speed = (m, j);
            }
        }
        push(
            "speed",
            format!(
                "{} speed, worst at step {}-{}",
                agent.name,
                worst_speed.1,
                worst_speed.1 + 1
            ),
            worst_speed.0,
        );
        let mut worst_b = (f64::INFINITY, 0);
        for (j, p) in t.iter().enumerate() {
            let m = -s.boundary.signed_distance(p);
            if m < worst_b.0 {
                worst_b = (m, j);
            }
        }
        push(
            "boundary",
            format!(
                "{} inside the boundary, worst at step {}",
                agent.name, worst_b.1
            ),
            worst_b.0,
        );
        // every obstacle's worst step, through the trajectory's runs (the full scan's answer)
        let runs = runs::TrajectoryRuns::new(t);
        let mut scratch = Vec::new();
        for (z, bounded) in s.obstacles.iter().zip(obstacles) {
            let worst = runs.worst(bounded, &mut scratch, |j| {
                let p = &t[j];
                z.zone.signed_distance(p).min(if z.zone.contains(p) {
                    0.0
                } else {
                    f64::INFINITY
                })
            });
            push(
                "obstacle",
                format!(
                    "{} outside obstacle {}, worst at step {}",
                    agent.name, z.name, worst.1
                ),
                worst.0,
            );
        }
    }
}

/// `[motion] separation`: every pair of agents, at its closest along the straight segments
/// between steps (both agents move linearly over the same step, so their relative position
/// sweeps the segment from `a_j − b_j` to `a_{j+1} − b_{j+1}`; the closest approach is that
/// segment's distance to the origin).
fn separation_checks(s: &Scenario, tr: &[Vec<Vec3>], tol: f64, checks: &mut Vec<Check>) {
    if s.separation <= 0.0 {
        return;
    }
    for b in 0..s.agents.len() {
        for a in 0..b {
            let mut worst = (f64::INFINITY, 0);
            for j in 0..s.steps {
                let (p, q) = (tr[a][j] - tr[b][j], tr[a][j + 1] - tr[b][j + 1]);
                let m = closest_to_origin(&p, &q) - s.separation;
                if m < worst.0 {
                    worst = (m, j);
                }
            }
            checks.push(check(
                "separation",
                format!(
                    "{} and {} at least {} m apart, closest at step {}-{}",
                    s.agents[a].name,
                    s.agents[b].name,
                    s.separation,
                    worst.1,
                    worst.1 + 1
                ),
                worst.0,
                tol,
            ));
        }
    }
}

/// The distance from the origin to the segment `[p, q]`.
fn closest_to_origin(p: &Vec3, q: &Vec3) -> f64 {
    crate::geometry::polygon::closest_on_segment(&Vec3::zeros(), p, q).norm()
}

/// Every waypoint: the best step of its window.
fn waypoint_checks(s: &Scenario, tr: &[Vec<Vec3>], tol: f64, checks: &mut Vec<Check>) {
    for (i, w) in s.waypoints.iter().enumerate() {
        let best = (w.steps.0..=w.steps.1)
            .map(|j| w.radius - (tr[w.agent][j] - w.position).norm())
            .fold(f64::NEG_INFINITY, f64::max);
        checks.push(check(
            "waypoint",
            format!("waypoints[{i}] {}", s.agents[w.agent].name),
            best,
            tol,
        ));
    }
}

/// Every interval between consecutive counted observations, in the three attacker models, with
/// the witnesses of the attacks found.
///
/// With `prune` false (tests only) every (interval, zone) pair is solved.
fn reachability(
    s: &Scenario,
    tr: &[Vec<Vec3>],
    observed: &[Vec<observations::CountedObservation>],
    prune: bool,
) -> (Vec<Interval>, Vec<Attack>) {
    let polys: Vec<crate::geometry::ConvexPolygon> = s
        .obstacles
        .iter()
        .filter_map(|z| match &z.zone {
            crate::geometry::Zone::Polygon(p) => Some(p.clone()),
            _ => None,
        })
        .collect();
    let graph =
        (s.dim == 2).then(|| crate::geometry::visibility::VisibilityGraph::new(&polys, 0.0));
    let zones: Vec<runs::BoundedZone> = s
        .forbidden
        .iter()
        .map(|z| runs::BoundedZone::new(&z.zone))
        .collect();
    let mut intervals = Vec::new();
    let mut attacks = Vec::new();
    for a in 0..s.agents.len() {
        for w in observed[a].windows(2) {
            intervals.push(assess_interval(
                s,
                tr,
                a,
                (&w[0], &w[1]),
                graph.as_ref(),
                (&zones, prune),
                &mut attacks,
            ));
        }
    }
    (intervals, attacks)
}

/// One interval between consecutive observations of agent `a`: its margins against every
/// forbidden zone in the three models; the attacks found go to `attacks`.
fn assess_interval(
    s: &Scenario,
    tr: &[Vec<Vec3>],
    a: usize,
    w: (
        &observations::CountedObservation,
        &observations::CountedObservation,
    ),
    graph: Option<&crate::geometry::visibility::VisibilityGraph>,
    (zones, prune): (&[runs::BoundedZone], bool),
    attacks: &mut Vec<Attack>,
) -> Interval {
    let agent = &s.agents[a];
    let w = [w.0, w.1];
    let (j1, o1, r1) = (w[0].step, w[0].observer, w[0].radius);
    let (j2, o2, r2) = (w[1].step, w[1].observer, w[1].radius);
    let (x1, x2) = (tr[a][j1], tr[a][j2]);
    let semi = agent.vmax * (j2 - j1) as f64 * s.dt / 2.0;
    let t = (j1 as f64 * s.dt, j2 as f64 * s.dt);
    let mut iv = Interval {
        agent: a,
        from_step: j1,
        to_step: j2,
        foci: [x1, x2],
        semi_major: semi,
        focal_margin: f64::INFINITY,
        obstacle_margin: f64::INFINITY,
        strict_margin: f64::INFINITY,
        obstacle_proven: true,
        min_clearance: f64::INFINITY,
        nearest_zone: None,
    };
    // the zones by increasing lower bound of the foci's focal sum; a zone whose bounds put
    // every model's margin above the reach and above the least margins found so far has no
    // attack and lowers no margin, and is left out (`ZoneBounds`)
    let bounds = ZoneBounds::new(zones, (&x1, &x2), (&o1, &o2));
    let mut margins = vec![0.0; s.forbidden.len()];
    let mut exact = vec![false; s.forbidden.len()];
    let mut found: Vec<(usize, [attack::Outcome; 3])> = Vec::new();
    for (free_sum, strict_sum, zi) in bounds.order {
        let z = &s.forbidden[zi];
        let lower_free = 0.5 * (free_sum - 2.0 * semi);
        let lower_strict = 0.5 * (strict_sum - r1 - r2 - 2.0 * semi);
        if prune
            && lower_free > 0.0
            && lower_strict > 0.0
            && lower_free > iv.focal_margin.max(iv.obstacle_margin)
            && lower_strict > iv.strict_margin
        {
            margins[zi] = lower_free;
            continue;
        }
        let free = attack::free_space(&x1, &x2, 2.0 * semi, t, agent.vmax, &z.zone);
        (margins[zi], exact[zi]) = (free.margin, true);
        let around = match graph {
            Some(g) => {
                attack::around_obstacles(g, &x1, &x2, 2.0 * semi, t, agent.vmax, &z.zone, &free)
            }
            None => free.clone(),
        };
        let strict = attack::strict(
            (&o1, r1),
            (&o2, r2),
            2.0 * semi,
            t,
            agent.vmax,
            &z.zone,
            &s.obstacles,
        );
        iv.focal_margin = iv.focal_margin.min(free.margin);
        iv.obstacle_margin = iv.obstacle_margin.min(around.margin);
        iv.obstacle_proven &= around.proven;
        iv.strict_margin = iv.strict_margin.min(strict.margin);
        found.push((zi, [free, around, strict]));
    }
    push_attacks((a, j1, j2), found, attacks);
    let e = ReachabilityEllipse::new(x1, x2, semi);
    (iv.min_clearance, iv.nearest_zone) = nearest_clearance(s, &e, (&x1, &x2), &margins, &exact);
    iv
}

/// The attacks of agent `a`'s interval from step `j1` to `j2`: the witnesses of each zone's
/// `[free, around obstacles, strict]` outcomes (`found`), in zone order, as a scan of every
/// zone lists them.
fn push_attacks(
    (a, j1, j2): (usize, usize, usize),
    mut found: Vec<(usize, [attack::Outcome; 3])>,
    attacks: &mut Vec<Attack>,
) {
    found.sort_by_key(|f| f.0);
    let models = [
        attack::Model::Free,
        attack::Model::Obstacles,
        attack::Model::Strict,
    ];
    for (zi, outcomes) in found {
        for (model, out) in models.into_iter().zip(outcomes) {
            if let Some(witness) = out.witness {
                attacks.push(Attack {
                    agent: a,
                    zone: zi,
                    model,
                    from_step: j1,
                    to_step: j2,
                    witness,
                });
            }
        }
    }
}

/// Lower bounds of an interval's focal sums over each forbidden zone: for the foci `x1, x2`,
/// `φ(x1, x2; Z) ≥ dist(x1, B) + dist(x2, B)` with `B ⊇ Z` the zone's bounding box (each term
/// of `|p − x1| + |p − x2|` is at least its point's distance to `B` for `p ∈ Z`), and the same
/// for the observers `o1, o2` of the strict model; `−∞` for a half-space. A zone whose bounds
/// give a free-space margin `(φ − 2a)/2 > 0` has no free-space attack and, its geodesics being
/// no shorter, none around obstacles (that model's margin is then the free one); a strict bound
/// `φ(o1, o2) − r1 − r2 > 2a` leaves no strict attack, with margin `(φ(o1, o2) − r1 − r2 − 2a)/2`.
/// So a zone whose bounds exceed the least margins found so far changes no margin, no verdict
/// and no attack list: the interval's answers are a scan's over every zone. Before session 19
/// every (interval, zone) pair was solved: 2 · 10⁸ exact focal sums for a warehouse of 1000
/// robots and 3,988 cages.
struct ZoneBounds {
    /// `(foci's bound, observers' bound, zone)`, by increasing foci's bound, then zone.
    order: Vec<(f64, f64, usize)>,
}

impl ZoneBounds {
    fn new(
        zones: &[runs::BoundedZone],
        (x1, x2): (&Vec3, &Vec3),
        (o1, o2): (&Vec3, &Vec3),
    ) -> Self {
        let mut order: Vec<(f64, f64, usize)> = zones
            .iter()
            .enumerate()
            .map(|(zi, z)| {
                let foci = z.distance_bound(x1) + z.distance_bound(x2);
                (foci, z.distance_bound(o1) + z.distance_bound(o2), zi)
            })
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
        Self { order }
    }
}

/// The least clearance of the ellipse `e` over the forbidden zones, and the first zone that
/// attains it. A zone's free-space margin `(φ − 2a)/2` is a lower bound of its clearance (for
/// `p` in the zone and `q` in the ellipse, `φ ≤ |p − x1| + |p − x2| ≤ 2|p − q| + 2a`), and equals
/// it when they overlap; so the zones are visited by increasing margin and the exact search
/// ([`clearance::min_clearance`]) stops once a margin exceeds the best clearance found.
///
/// `margins` holds each zone's margin where `exact`, else a lower bound of it ([`ZoneBounds`]),
/// which orders and stops the search as well; the focal minimum of such a zone is computed
/// when the search reaches it.
fn nearest_clearance(
    s: &Scenario,
    e: &ReachabilityEllipse,
    (x1, x2): (&Vec3, &Vec3),
    margins: &[f64],
    exact: &[bool],
) -> (f64, Option<usize>) {
    let mut order: Vec<usize> = (0..margins.len()).collect();
    order.sort_by(|&i, &j| margins[i].total_cmp(&margins[j]).then(i.cmp(&j)));
    let mut best = (f64::INFINITY, None);
    for zi in order {
        if margins[zi] > best.0 {
            break;
        }
        // φ = 2 margin + 2a: the focal minimum the free-space model computed
        let zone = &s.forbidden[zi].zone;
        let phi = if exact[zi] {
            2.0 * margins[zi] + 2.0 * e.a
        } else {
            crate::geometry::focal::min_focal_sum(zone, x1, x2).phi
        };
        let c = clearance::min_clearance(e, zone, phi);
        if c < best.0 || (c == best.0 && best.1.is_some_and(|b| zi < b)) {
            best = (c, Some(zi));
        }
    }
    best
}

/// Straight segments between consecutive steps that cut an obstacle: a check each (the depth
/// reached) and the list of crossings.
fn segment_checks(
    s: &Scenario,
    tr: &[Vec<Vec3>],
    zones: &[runs::BoundedZone],
    tol: f64,
    checks: &mut Vec<Check>,
) -> Vec<SegmentCrossing> {
    let mut segment_crossings = Vec::new();
    for (a, t) in tr.iter().enumerate() {
        // the segments that may cut each obstacle (those of the runs whose box meets it), in
        // the full scan's order: by step, then obstacle
        let runs = runs::TrajectoryRuns::new(t);
        let mut candidates: Vec<(usize, usize)> = zones
            .iter()
            .enumerate()
            .flat_map(|(k, z)| runs.segments_near(z).map(move |j| (j, k)))
            .collect();
        candidates.sort_unstable();
        for (j, k) in candidates {
            let o = &s.obstacles[k];
            if segment_cuts(&o.zone, &t[j], &t[j + 1]) {
                segment_crossings.push(SegmentCrossing {
                    agent: a,
                    step: j,
                    obstacle: k,
                });
                // continuous safety is a constraint: the depth the segment reaches
                let depth = segment_depth(&o.zone, &t[j], &t[j + 1]);
                checks.push(Check {
                    kind: "segment",
                    label: format!(
                        "{} segment {}-{} outside obstacle {}",
                        s.agents[a].name,
                        j,
                        j + 1,
                        o.name
                    ),
                    margin: -depth,
                    ok: depth <= tol,
                });
            }
        }
    }
    segment_crossings
}

/// How deep the segment `[p, q]` reaches into a convex zone: the largest depth of 65 points
/// spread along it (metres; the depth is concave along a segment in a convex zone, so this is
/// within `|q − p|/64` of the exact value).
fn segment_depth(zone: &crate::geometry::Zone, p: &Vec3, q: &Vec3) -> f64 {
    (0..=64)
        .map(|i| -zone.signed_distance(&(p + (q - p) * (i as f64 / 64.0))))
        .fold(0.0, f64::max)
}

/// Whether the segment `[p, q]` passes through the interior of a convex obstacle.
fn segment_cuts(zone: &crate::geometry::Zone, p: &Vec3, q: &Vec3) -> bool {
    use crate::geometry::{
        polygon::clip_segment, visibility::segment_enters_interior, zone::box_halfspaces, Zone,
    };
    match zone {
        Zone::Polygon(poly) => segment_enters_interior(poly, p, q),
        Zone::Box { min, max } => {
            let eps = 1e-12 * (1.0 + (max - min).norm());
            clip_segment(p, q, box_halfspaces(min, max).map(|(n, d)| (n, d - eps)))
                .is_some_and(|(t0, t1)| t1 - t0 > 1e-12)
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};

    /// The zones left out by their bounds ([`ZoneBounds`]) change no interval (margins, proof,
    /// clearance, nearest zone) and no attack: on generated scenarios' straight-route plans
    /// (insecure, many attacks), against every (interval, zone) pair solved.
    #[test]
    fn zones_left_out_by_their_bounds_change_no_answer() {
        let (mut intervals, mut attacks, mut many_zones) = (0, 0, 0);
        for family in [
            Family::Patrol,
            Family::Passage,
            Family::Drones3d,
            Family::Lanes,
        ] {
            for seed in 0..3 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                let n = s.steps + 1;
                let problem = crate::solve::problem::Problem::new(&s);
                let x = crate::solve::guess::initial_guess(&problem);
                let tr: Vec<Vec<Vec3>> = (0..s.agents.len())
                    .map(|a| x[a * n..(a + 1) * n].to_vec())
                    .collect();
                let plan = LoadedPlan::of_trajectories(&s, tr.clone());
                let observed = observations::derive(&s, &plan, 1e-6, &mut Vec::new());
                let pruned = reachability(&s, &tr, &observed, true);
                let full = reachability(&s, &tr, &observed, false);
                assert_eq!(format!("{:?}", pruned.0), format!("{:?}", full.0));
                assert_eq!(format!("{:?}", pruned.1), format!("{:?}", full.1));
                intervals += full.0.len();
                attacks += full.1.len();
                many_zones += usize::from(s.forbidden.len() > 1);
            }
        }
        assert!(
            intervals > 100 && attacks > 20 && many_zones > 4,
            "{intervals} intervals, {attacks} attacks, {many_zones} scenarios with several zones"
        );
    }
}
