//! The three faces of every constraint kind agree: at random points of generated scenarios,
//! ADMM's violation (the distance of `D(x)` to the exact set), the SOCP rows' residual at the
//! linearization point (every row written, slacks zero) and the exact violation the refinement
//! uses (tightened by the margin) are compared kind by kind.
//!
//! What must hold, with `E⁺ = max(E, 0)` the largest exact violation of the kind:
//! - ADMM ≤ E⁺ for every kind (ADMM measures the untightened set, per point where the exact
//!   violation is per segment; its reachability violation is half the focal shortfall, so it
//!   is doubled here), and E⁺ ≤ ADMM + the tightening for the kinds whose ADMM set is
//!   the exact set untightened (speed: `vmax dt · 1e-4`; reachability: `2m`);
//! - SOCP ≤ E⁺ + 1e-9 for every kind (a row is exact at the linearization point, or an inner
//!   bound of it: a face of the obstacle, the halfspace of a separation, the boundary's faces
//!   against its Euclidean distance), and SOCP = E⁺ for the kinds whose rows are exact there
//!   (speed, waypoints, co-observations, sensors, reachability).

use super::*;
use crate::generate::{generate, Family};
use crate::scenario::Scenario;
use crate::solve::choices::{balanced_choices, observation_steps_of_all};
use crate::solve::guess::initial_guess;
use crate::solve::problem::with_endpoints;
use rand::{Rng, SeedableRng};

/// The kinds compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Velocity,
    Boundary,
    Obstacle,
    Separation,
    Waypoint,
    CoObservation,
    Sensor,
    Reachability,
}

const KINDS: [Kind; 8] = [
    Kind::Velocity,
    Kind::Boundary,
    Kind::Obstacle,
    Kind::Separation,
    Kind::Waypoint,
    Kind::CoObservation,
    Kind::Sensor,
    Kind::Reachability,
];

/// The largest ADMM violation of `constraints` at `x`.
fn admm_violation(problem: &Problem, constraints: &[Constraint], x: &[Vec3]) -> f64 {
    let dim = problem.scenario.dim;
    constraints
        .iter()
        .map(|c| {
            let pts: Vec<Vec3> = c
                .map
                .points()
                .iter()
                .map(|p| x[problem.points.index(*p)])
                .collect();
            let mut value = vec![0.0; c.map.rows()];
            let mut jac = vec![0.0; c.map.rows() * pts.len() * dim];
            c.map.evaluate(&pts, dim, &mut value, &mut jac);
            c.set.violation(&value)
        })
        .fold(0.0, f64::max)
}

/// ADMM's constraints of `kind` at `x` (every obstacle, pair and interval, unscreened).
fn admm_constraints(problem: &Problem, kind: Kind, x: &[Vec3], ch: &Choices) -> Vec<Constraint> {
    let s = problem.scenario;
    let (agents, steps) = (s.agents.len(), s.steps);
    let mut out = Vec::new();
    match kind {
        Kind::Velocity => {
            for a in 0..agents {
                out.extend((0..steps).filter_map(|j| velocity::admm_constraint(problem, a, j)));
            }
        }
        Kind::Boundary => {
            let regions = boundary::regions(s);
            for a in 0..agents {
                for step in 1..steps {
                    let p = PointRef { agent: a, step };
                    out.push(boundary::admm_constraint(problem, &regions, p));
                }
            }
        }
        Kind::Obstacle => {
            for (agent, step, obstacle) in obstacle_keys(agents, 1..steps, s.obstacles.len()) {
                let key = obstacle::ObstacleKey {
                    agent,
                    step,
                    obstacle,
                };
                out.push(obstacle::admm_constraint(problem, key, x));
            }
        }
        Kind::Separation => {
            for step in 1..steps {
                for second in 0..agents {
                    for first in 0..second {
                        let key = separation::SeparationKey {
                            step,
                            first,
                            second,
                        };
                        out.push(separation::admm_constraint(problem, key, x));
                    }
                }
            }
        }
        Kind::Waypoint => waypoint::admm_constraints(problem, x, Some(&ch.waypoints), &mut out),
        Kind::CoObservation => {
            // both forms measure the same violation
            for form in [
                coobservation::CoObservationForm::Difference,
                coobservation::CoObservationForm::Split,
            ] {
                coobservation::admm_constraints(problem, x, Some(&ch.schedule), form, &mut out)
            }
        }
        Kind::Sensor => sensor::admm_constraints(problem, x, &mut out),
        Kind::Reachability => {
            let mut keys = Vec::new();
            for (agent, steps) in observation_steps_of_all(s, ch).iter().enumerate() {
                for w in steps.windows(2) {
                    for zone in 0..s.forbidden.len() {
                        keys.push(reachability::ReachabilityKey {
                            agent,
                            from: w[0],
                            to: w[1],
                            zone,
                        });
                    }
                }
            }
            out =
                reachability::admm_constraints(problem, &keys, crate::scenario::Formulation::Focal);
        }
    }
    out
}

/// `(agent, step, obstacle)` over the ranges, in order.
fn obstacle_keys(
    agents: usize,
    steps: std::ops::Range<usize>,
    obstacles: usize,
) -> Vec<(usize, usize, usize)> {
    let mut out = Vec::new();
    for a in 0..agents {
        for j in steps.clone() {
            for o in 0..obstacles {
                out.push((a, j, o));
            }
        }
    }
    out
}

/// The largest residual of `kind`'s SOCP rows at the linearization point `x` (every row).
fn socp_violation(problem: &Problem, kind: Kind, x: &[Vec3], ch: &Choices) -> f64 {
    let s = problem.scenario;
    let forced = Forced::default();
    let lin = Linearization {
        problem,
        layout: &problem.points,
        x0: x,
        delta: 1e3 * s.world_size(),
        slack_weight: 1.0,
        near: f64::INFINITY,
        agent_near: None,
        forced: &forced,
    };
    let mut socp = Socp::new(problem.points.n_vars());
    match kind {
        Kind::Velocity => velocity::socp_rows(&lin, &mut socp),
        Kind::Boundary => boundary::socp_rows(&lin, &mut socp),
        Kind::Obstacle => obstacle::socp_rows(&lin, &mut socp),
        Kind::Separation => separation::socp_rows(&lin, &mut socp),
        Kind::Waypoint => waypoint::socp_rows(&lin, &mut socp, ch),
        Kind::CoObservation => coobservation::socp_rows(&lin, &mut socp, ch),
        Kind::Sensor => sensor::socp_rows(&lin, &mut socp, ch),
        Kind::Reachability => reachability::socp_rows(&lin, &mut socp, ch),
    }
    socp.violation(&vec![0.0; socp.n])
}

/// The largest exact violation of `kind` at `x` (zero when every constraint of it is met).
fn exact_violation(problem: &Problem, kind: Kind, x: &[Vec3], ch: &Choices) -> f64 {
    let s = problem.scenario;
    let n = s.steps + 1;
    let mut worst = 0.0_f64;
    let mut add = |_: &[usize], e: f64| worst = worst.max(e);
    match kind {
        Kind::Velocity | Kind::Boundary | Kind::Obstacle => {
            for a in 0..s.agents.len() {
                for j in 0..s.steps {
                    let (p, q) = (x[a * n + j], x[a * n + j + 1]);
                    match kind {
                        Kind::Velocity => add(&[a], velocity::violation(problem, a, &p, &q)),
                        Kind::Boundary if j > 0 => add(&[a], boundary::violation(problem, &p)),
                        Kind::Obstacle => {
                            for o in &s.obstacles {
                                add(&[a], obstacle::violation(problem, &o.zone, &p, &q));
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
        Kind::Separation => {
            for b in 0..s.agents.len() {
                for a in 0..b {
                    for j in 0..s.steps {
                        let p = x[a * n + j] - x[b * n + j];
                        let q = x[a * n + j + 1] - x[b * n + j + 1];
                        add(&[a, b], separation::violation(problem, &p, &q));
                    }
                }
            }
        }
        Kind::Waypoint => waypoint::violations(problem, x, ch, &mut add),
        Kind::CoObservation => coobservation::violations(problem, x, ch, &mut add),
        Kind::Sensor => sensor::violations(problem, x, ch, &mut add),
        Kind::Reachability => reachability::violations(problem, x, ch, &mut add),
    }
    worst
}

/// How much the exact violation may exceed ADMM's (the tightening), for the kinds whose ADMM
/// set is the exact set untightened; `None` for the others.
fn tightening(problem: &Problem, kind: Kind) -> Option<f64> {
    let s = problem.scenario;
    match kind {
        Kind::Velocity => Some(
            s.agents
                .iter()
                .map(|a| a.vmax * s.dt * 1e-4)
                .fold(0.0, f64::max),
        ),
        Kind::Reachability => Some(2.0 * problem.limits.margin),
        _ => None,
    }
}

/// A generated scenario with a separation where its starts and goals allow one (so that
/// every kind has constraints), else as generated.
fn scenario(family: Family, seed: u64) -> Scenario {
    let g = generate(family, seed);
    let text = g.toml.replacen("[motion]", "[motion]\nseparation = 0.1", 1);
    Scenario::from_str(&text, "generated.toml", false)
        .or_else(|_| Scenario::from_str(&g.toml, "generated.toml", false))
        .unwrap()
}

#[test]
fn admm_socp_and_exact_violations_agree_on_every_kind() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
    let (mut compared, mut equal, mut exact_cases) = ([0usize; 8], [0usize; 8], [0usize; 8]);
    for family in Family::ALL {
        for seed in 0..3 {
            let s = scenario(family, seed);
            let problem = Problem::new(&s);
            let ch = balanced_choices(&s);
            let guess = initial_guess(&problem);
            for _ in 0..4 {
                let scale = rng.random_range(0.0..1.0) * s.agents[0].vmax * s.dt * 3.0;
                let noisy: Vec<Vec3> = guess
                    .iter()
                    .map(|p| {
                        let mut d = Vec3::new(
                            rng.random_range(-1.0..1.0),
                            rng.random_range(-1.0..1.0),
                            0.0,
                        );
                        if s.dim == 3 {
                            d.z = rng.random_range(-1.0..1.0);
                        }
                        p + d * scale
                    })
                    .collect();
                let x = with_endpoints(&s, &noisy);
                for (k, &kind) in KINDS.iter().enumerate() {
                    let exact = exact_violation(&problem, kind, &x, &ch);
                    // ADMM's reachability violation is half the focal shortfall (metres of depth)
                    let unit = if kind == Kind::Reachability { 2.0 } else { 1.0 };
                    let constraints = admm_constraints(&problem, kind, &x, &ch);
                    let admm = unit * admm_violation(&problem, &constraints, &x);
                    let socp = socp_violation(&problem, kind, &x, &ch);
                    let what = format!(
                        "{family:?} {seed} {kind:?}: admm {admm:e}, socp {socp:e}, exact {exact:e}"
                    );
                    assert!(admm <= exact + 1e-9, "{what}");
                    if let Some(t) = tightening(&problem, kind) {
                        assert!(exact <= admm + t + 1e-9, "{what}");
                    }
                    assert!(socp <= exact + 1e-9, "{what}");
                    let rows_exact =
                        !matches!(kind, Kind::Boundary | Kind::Obstacle | Kind::Separation);
                    if rows_exact {
                        assert!((socp - exact).abs() <= 1e-9 * (1.0 + exact), "{what}");
                    }
                    compared[k] += 1;
                    exact_cases[k] += usize::from(exact > 1e-9);
                    equal[k] +=
                        usize::from(exact > 1e-9 && (socp - exact).abs() <= 1e-9 * (1.0 + exact));
                }
            }
        }
    }
    for (k, kind) in KINDS.iter().enumerate() {
        eprintln!(
            "{kind:?}: {} points, {} violated, SOCP residual equal to the exact violation on {}",
            compared[k], exact_cases[k], equal[k]
        );
        // every kind was exercised with violations, and the inner bounds are tight on most
        assert!(
            exact_cases[k] >= 10,
            "{kind:?}: only {} violated points",
            exact_cases[k]
        );
        assert!(
            2 * equal[k] >= exact_cases[k],
            "{kind:?}: equal on only {} of {}",
            equal[k],
            exact_cases[k]
        );
    }
}
