//! Constraint screening: ADMM carries only the obstacle and reachability constraints that the
//! trajectories come near.
//!
//! A fleet of 100 agents over 400 steps with 10 obstacles and 12 forbidden zones has 399,000
//! obstacle constraints (one per obstacle, agent and step) and about 120,000 reachability
//! constraints (one per zone, agent and interval between observations), nearly all far from
//! their sets. A far constraint's projection is the identity and its dual stays zero, so it
//! does not move the iteration's fixed point, yet each one costs an evaluation, a projection, a
//! violation test and its share of the normal matrix in every iteration. With the screening
//! distance `r` (`Settings::screening`), a constraint is written only where
//! - **obstacle** `O`, point `x_j`: `dist(x_j, O) ≤ r + m` (the obstacle grown by the margin `m`
//!   is within `r` of the point);
//! - **reachability**, interval `(x1, x2)` with semi-major axis `a`, zone `Z`:
//!   `φ(x1, x2) − 2a − 2m ≤ 2r`, with `φ = min_{p∈Z} |p − x1| + |p − x2|` the focal sum. A point
//!   whose focal sum exceeds the ellipse's `2a + 2m` by `2δ` is at least `δ` from the
//!   margin-grown ellipse (moving a point by `δ` changes its focal sum by at most `2δ`), so the
//!   zone is then more than `r` from it.
//!
//! The screened lists are rebuilt with the workspace: when a window's choice changes, and
//! whenever some point has moved more than `r / 2` since the lists were made (`moved_far`,
//! checked every iteration at the cost of one pass over the points). Until then every
//! constraint left out is still more than `r / 2` from its set: a point that moved less than
//! `r / 2` is more than `r / 2 + m` from an obstacle it was more than `r + m` from, and an
//! interval whose ends moved less than `r / 2` each lost less than `r` of focal sum. So ADMM
//! never iterates with a left-out constraint within `r / 2` of being active, and a new
//! constraint's discrete choice (an obstacle's face) is made while its point is still clear.
//! Nothing is lost for the plan's guarantee either: the refinement and the independent
//! verifier check every constraint of the scenario, screened or not. `r = ∞` writes every
//! constraint.

use crate::geometry::{focal::min_focal_sum, Vec3};
use crate::scenario::Scenario;
use crate::solve::choices::{observation_steps_of_all, Choices};
use crate::solve::constraints::{
    obstacle::ObstacleKey,
    reachability::{self, ReachabilityKey},
    separation::SeparationKey,
};
use crate::solve::problem::Problem;

/// Scenarios with more obstacle, separation and reachability constraints than this are
/// screened by default ([`default_distance`]).
pub const SCREEN_ABOVE: usize = 20_000;

/// The default screening distance: ten steps at the fastest agent's top speed when the scenario
/// has more than [`SCREEN_ABOVE`] obstacle, separation and reachability constraints (one per
/// obstacle, agent and step; one per pair of agents and step; one per zone and interval,
/// counted as one interval per agent and two per scheduled meeting and sensor window), else
/// `∞` (every constraint). Below that size the whole
/// set costs little, and screening changes ADMM's iterates (a constraint left out no longer
/// damps its point's step): on the generated corpus of `cargo bench --bench corpus` it lost one
/// scenario of 306 that the full set solves (BENCHMARKS.md).
pub fn default_distance(s: &Scenario) -> f64 {
    let agents = s.agents.len();
    let obstacle_rows = agents * s.steps.saturating_sub(1) * s.obstacles.len();
    let sensor_windows: usize = s.sensors.iter().map(|k| k.agents.len().max(1)).sum();
    let intervals = agents + 2 * s.schedule.len() + sensor_windows;
    let pair_rows = if s.separation > 0.0 {
        agents * agents.saturating_sub(1) / 2 * s.steps.saturating_sub(1)
    } else {
        0
    };
    if obstacle_rows + pair_rows + s.forbidden.len() * intervals <= SCREEN_ABOVE {
        return f64::INFINITY;
    }
    10.0 * s.agents.iter().map(|a| a.vmax).fold(0.0, f64::max) * s.dt
}

/// The separation constraints (`[motion] separation = d > 0`) of the pairs of agents within
/// `d + 2r` of each other at a free step, in order. A pair farther apart stays more than `d + r`
/// apart while neither point moves `r / 2` ([`moved_far`]).
pub(crate) fn near_pairs(s: &Scenario, positions: &[Vec3], r: f64) -> Vec<SeparationKey> {
    let (n, d) = (s.steps + 1, s.separation);
    let mut out = Vec::new();
    if d <= 0.0 {
        return out;
    }
    for step in 1..s.steps {
        for second in 0..s.agents.len() {
            for first in 0..second {
                if (positions[first * n + step] - positions[second * n + step]).norm()
                    <= d + 2.0 * r
                {
                    out.push(SeparationKey {
                        step,
                        first,
                        second,
                    });
                }
            }
        }
    }
    out
}

/// The obstacle constraints of the free points within `r` of their obstacle (grown by the
/// margin) at `positions`, in order. Only the obstacles whose boxes come within `r + m` of a
/// point (the obstacle index; a box is never farther than its obstacle) are measured: with
/// thousands of racks every point used to measure its distance to every one.
pub(crate) fn near_obstacles(problem: &Problem, positions: &[Vec3], r: f64) -> Vec<ObstacleKey> {
    let s = problem.scenario;
    let (n, m) = (s.steps + 1, s.security.margin);
    let reach = (r + m) * (1.0 + 1e-9) + 1e-9;
    let pad = Vec3::new(reach, reach, 0.0);
    let mut out = Vec::new();
    let mut candidates = Vec::new();
    for agent in 0..s.agents.len() {
        for step in 1..s.steps {
            let p = &positions[agent * n + step];
            problem
                .obstacle_index
                .overlapping(&(p - pad), &(p + pad), &mut candidates);
            for &obstacle in &candidates {
                if s.obstacles[obstacle].zone.distance(p) <= r + m {
                    out.push(ObstacleKey {
                        agent,
                        step,
                        obstacle,
                    });
                }
            }
        }
    }
    out
}

/// An interval between consecutive observations of an agent, with a free end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Interval {
    pub agent: usize,
    pub from: usize,
    pub to: usize,
}

/// The intervals between consecutive observations of every agent under `ch` with a free end,
/// in order.
pub(crate) fn intervals(problem: &Problem, ch: &Choices) -> Vec<Interval> {
    let (s, layout) = (problem.scenario, &problem.points);
    let mut out = Vec::new();
    for (agent, steps) in observation_steps_of_all(s, ch).iter().enumerate() {
        for w in steps.windows(2) {
            let free = |step| {
                layout
                    .column(crate::solve::constraints::PointRef { agent, step })
                    .is_some()
            };
            if free(w[0]) || free(w[1]) {
                out.push(Interval {
                    agent,
                    from: w[0],
                    to: w[1],
                });
            }
        }
    }
    out
}

/// Whether zone `z`'s focal sum from `x1`, `x2` is within `slack` of `need`: the cheap lower
/// bound `dist(x1, Z) + dist(x2, Z) ≤ φ` first, the focal minimum only when that does not decide.
fn focal_within(s: &Scenario, z: usize, x1: &Vec3, x2: &Vec3, need: f64, slack: f64) -> bool {
    let zone = &s.forbidden[z].zone;
    if zone.distance(x1) + zone.distance(x2) - need > slack {
        return false;
    }
    min_focal_sum(zone, x1, x2).phi - need <= slack
}

/// The reachability constraints of `intervals` whose zone is within `r` of the interval's
/// ellipse at `positions` (`need = 2a + 2m` is what the focal sum must reach), in order.
pub(crate) fn near_zones(
    problem: &Problem,
    intervals: &[Interval],
    positions: &[Vec3],
    r: f64,
) -> Vec<ReachabilityKey> {
    let s = problem.scenario;
    let n = s.steps + 1;
    let mut out = Vec::new();
    let mut zones = Vec::new();
    for &Interval { agent, from, to } in intervals {
        let need = problem.need(agent, from, to);
        let (x1, x2) = (&positions[agent * n + from], &positions[agent * n + to]);
        // the zones whose distance bound can be within `2r` of `need` (every other one fails
        // `focal_within` at its first test)
        reachability::zones_within(problem, x1, x2, need + 2.0 * r, &mut zones);
        for &zone in &zones {
            if r.is_infinite() || focal_within(s, zone, x1, x2, need, 2.0 * r) {
                out.push(ReachabilityKey {
                    agent,
                    from,
                    to,
                    zone,
                });
            }
        }
    }
    out
}

/// Whether some point of `positions` is more than `r / 2` from where it was when the lists
/// were screened (`screened_at`): they must then be screened again.
pub(crate) fn moved_far(screened_at: &[Vec3], positions: &[Vec3], r: f64) -> bool {
    r.is_finite()
        && screened_at
            .iter()
            .zip(positions)
            .any(|(a, b)| (a - b).norm() > 0.5 * r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    const SCENARIO: &str = r#"
name = "screening"
[time]
horizon = 20
steps = 40
[motion]
vmax = 2
[sensing]
observation_radius = 2
[world]
boundary = [[0, 0], [30, 0], [30, 10], [0, 10]]
[[world.obstacles]]
name = "o"
polygon = [[14, 4], [16, 4], [16, 6], [14, 6]]
[[world.forbidden]]
name = "z"
polygon = [[24, 4], [25, 4], [25, 5], [24, 5]]
[[agents]]
name = "a"
start = [1, 5]
goal = [29, 5]
[[agents]]
name = "b"
start = [1, 1]
goal = [29, 1]
"#;

    fn scenario() -> Scenario {
        Scenario::from_str(SCENARIO, "screening.toml", false).unwrap()
    }

    fn straight(s: &Scenario) -> Vec<Vec3> {
        let mut x = Vec::new();
        for a in &s.agents {
            for j in 0..=s.steps {
                x.push(a.start + (a.goal - a.start) * (j as f64 / s.steps as f64));
            }
        }
        x
    }

    /// The screening through the obstacle and zone indices keeps exactly the constraints of
    /// the plain scan (every point against every obstacle, every interval against every zone),
    /// in the same order, on generated scenarios with many obstacles and zones (warehouse
    /// walls, a hospital's rooms, 3-D towers) at their straight routes moved at random, for
    /// screening distances from a step's motion to the world.
    #[test]
    fn indexed_screening_keeps_what_the_plain_scan_keeps() {
        use crate::generate::{generate, Family};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut obstacles_kept, mut zones_kept, mut scanned) = (0, 0, 0);
        for (family, seed) in (0..3).flat_map(|k| {
            [
                (Family::Walls, k),
                (Family::Floors, k),
                (Family::Drones3d, k),
                (Family::Passage, k),
            ]
        }) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let problem = Problem::new(&s);
            let (n, m) = (s.steps + 1, s.security.margin);
            let x: Vec<Vec3> = crate::solve::guess::initial_guess(&problem)
                .iter()
                .map(|p| {
                    p + Vec3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        0.0,
                    )
                })
                .collect();
            let intervals = intervals(&problem, &crate::solve::choices::balanced_choices(&s));
            for r in [0.1, 1.0, 5.0, s.world_size()] {
                let mut plain_obstacles = Vec::new();
                for agent in 0..s.agents.len() {
                    for step in 1..s.steps {
                        for (obstacle, o) in s.obstacles.iter().enumerate() {
                            if o.zone.distance(&x[agent * n + step]) <= r + m {
                                plain_obstacles.push(ObstacleKey {
                                    agent,
                                    step,
                                    obstacle,
                                });
                            }
                        }
                    }
                }
                let mut plain_zones = Vec::new();
                for &Interval { agent, from, to } in &intervals {
                    let need = problem.need(agent, from, to);
                    let (x1, x2) = (&x[agent * n + from], &x[agent * n + to]);
                    for zone in 0..s.forbidden.len() {
                        if focal_within(&s, zone, x1, x2, need, 2.0 * r) {
                            plain_zones.push(ReachabilityKey {
                                agent,
                                from,
                                to,
                                zone,
                            });
                        }
                    }
                }
                assert_eq!(
                    near_obstacles(&problem, &x, r),
                    plain_obstacles,
                    "{}",
                    s.name
                );
                assert_eq!(
                    near_zones(&problem, &intervals, &x, r),
                    plain_zones,
                    "{}",
                    s.name
                );
                obstacles_kept += plain_obstacles.len();
                zones_kept += plain_zones.len();
                scanned += (s.agents.len() * s.steps) * s.obstacles.len()
                    + intervals.len() * s.forbidden.len();
            }
        }
        eprintln!("{obstacles_kept} obstacle and {zones_kept} zone constraints of {scanned} pairs");
        assert!(obstacles_kept > 100 && zones_kept > 100);
        assert!(obstacles_kept + zones_kept < scanned);
    }

    /// Every obstacle constraint the screening leaves out is inactive where it was left out:
    /// its set contains `D(x)` (so its projection is the identity) and its violation is zero.
    #[test]
    fn left_out_obstacle_constraints_are_inactive() {
        let s = scenario();
        let x = straight(&s);
        for r in [0.5, 2.0, 5.0] {
            let kept = near_obstacles(&Problem::new(&s), &x, r);
            assert!(
                !kept.is_empty() && kept.len() < (s.steps - 1) * 2,
                "r = {r}"
            );
            let all = near_obstacles(&Problem::new(&s), &x, f64::INFINITY);
            let problem = Problem::new(&s);
            for key in all.iter().filter(|k| kept.binary_search(k).is_err()) {
                let c = crate::solve::constraints::obstacle::admm_constraint(&problem, *key, &x);
                let p = x[key.agent * (s.steps + 1) + key.step];
                let (mut v, mut jac) = ([0.0; 3], [0.0; 6]);
                c.map.evaluate(&[p], s.dim, &mut v, &mut jac);
                let mut set = c.set;
                assert_eq!(set.violation(&v), 0.0);
                let before = v;
                set.project(&mut v);
                assert_eq!(v, before, "{key:?} at r = {r}");
            }
        }
    }

    /// The focal screening test is safe: when it leaves a zone out at slack `2r`, no point of
    /// the margin-grown ellipse comes within `r` of the zone (checked on sampled ellipse points).
    #[test]
    fn left_out_zones_are_farther_than_r_from_the_ellipse() {
        let s = scenario();
        let zone = &s.forbidden[0].zone;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut left_out = 0;
        for _ in 0..400 {
            let x1 = Vec3::new(
                rng.random_range(0.0..30.0),
                rng.random_range(0.0..10.0),
                0.0,
            );
            let x2 = x1
                + Vec3::new(
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                    0.0,
                );
            let a = 0.5 * (x2 - x1).norm() + rng.random_range(0.0..2.0);
            let (m, r) = (0.1, rng.random_range(0.1..3.0));
            if focal_within(&s, 0, &x1, &x2, 2.0 * a + 2.0 * m, 2.0 * r) {
                continue;
            }
            left_out += 1;
            // points of the ellipse |p − x1| + |p − x2| = 2(a + m)
            let (c, f) = (0.5 * (x1 + x2), 0.5 * (x2 - x1).norm());
            let big = a + m;
            let small = (big * big - f * f).max(0.0).sqrt();
            let u = if f > 0.0 {
                (x2 - x1) / (2.0 * f)
            } else {
                Vec3::x()
            };
            let v = Vec3::new(-u.y, u.x, 0.0);
            for k in 0..360 {
                let t = k as f64 * std::f64::consts::TAU / 360.0;
                let p = c + big * t.cos() * u + small * t.sin() * v;
                assert!(
                    zone.distance(&p) > r - 1e-9,
                    "ellipse point {p:?} within {r} of the zone"
                );
            }
        }
        assert!(left_out > 50, "the test exercised only {left_out} cases");
    }

    /// While no point moved more than `r / 2` ([`moved_far`] false), every left-out
    /// constraint is still more than `r / 2` from its set: random moves of the straight plan.
    #[test]
    fn small_moves_keep_left_out_constraints_clear() {
        let s = scenario();
        let problem = Problem::new(&s);
        let x = straight(&s);
        let n = s.steps + 1;
        let intervals: Vec<Interval> = (0..2)
            .flat_map(|agent| {
                (0..s.steps / 4).map(move |k| Interval {
                    agent,
                    from: 4 * k,
                    to: 4 * k + 4,
                })
            })
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let m = s.security.margin;
        let mut checked = 0;
        for _ in 0..200 {
            let r = rng.random_range(0.2..4.0);
            let (obstacles, zones) = (
                near_obstacles(&Problem::new(&s), &x, r),
                near_zones(&problem, &intervals, &x, r),
            );
            let moved: Vec<Vec3> = x
                .iter()
                .map(|p| {
                    let d = Vec3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        0.0,
                    );
                    p + d.normalize() * rng.random_range(0.0..0.5 * r)
                })
                .collect();
            assert!(!moved_far(&x, &moved, r));
            for k in near_obstacles(&problem, &moved, f64::INFINITY) {
                if obstacles.binary_search(&k).is_err() {
                    let p = moved[k.agent * n + k.step];
                    assert!(s.obstacles[k.obstacle].zone.distance(&p) > 0.5 * r + m);
                    checked += 1;
                }
            }
            for k in near_zones(&problem, &intervals, &moved, f64::INFINITY) {
                if zones.binary_search(&k).is_err() {
                    let (x1, x2) = (moved[k.agent * n + k.from], moved[k.agent * n + k.to]);
                    let need = s.agents[k.agent].vmax * (k.to - k.from) as f64 * s.dt + 2.0 * m;
                    assert!(min_focal_sum(&s.forbidden[k.zone].zone, &x1, &x2).phi - need > r);
                    checked += 1;
                }
            }
        }
        assert!(
            checked > 1000,
            "only {checked} left-out constraints checked"
        );
    }
}
