//! The x-update's ingredients against central finite differences: every constraint map's
//! Jacobian and the objectives' gradients.
#![allow(clippy::needless_range_loop)]

use coplan::geometry::{ConvexPolygon, Vec3, Zone};
use coplan::objective::{exploration::FieldUncertainty, length::SquaredLength, Objective};
use coplan::scenario::Scenario;
use coplan::solve::constraints::{
    boundary::Position,
    coobservation::StackedDifferences,
    reachability::{FocalReachability, PaperReachability},
    separation::AgentDifference,
    velocity::StepDifference,
    waypoint::StackedPositions,
    ConstraintMap, PointRef,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn p(agent: usize, step: usize) -> PointRef {
    PointRef { agent, step }
}

/// Checks `jacobian` of `c` at `pts` against central differences, where D is smooth.
fn check_map(c: &dyn ConstraintMap, label: &str, pts: &[Vec3], dim: usize) -> bool {
    let rows = c.rows();
    let cols = pts.len() * dim;
    let mut v = vec![0.0; rows];
    let mut j = vec![0.0; rows * cols];
    c.evaluate(pts, dim, &mut v, &mut j);
    let eps = 1e-6;
    let mut fd = vec![0.0; rows * cols];
    for col in 0..cols {
        let (pi, k) = (col / dim, col % dim);
        let mut plus = pts.to_vec();
        let mut minus = pts.to_vec();
        plus[pi][k] += eps;
        minus[pi][k] -= eps;
        let (mut vp, mut vm) = (vec![0.0; rows], vec![0.0; rows]);
        let mut scratch = vec![0.0; rows * cols];
        c.evaluate(&plus, dim, &mut vp, &mut scratch);
        c.evaluate(&minus, dim, &mut vm, &mut scratch);
        for r in 0..rows {
            fd[r * cols + col] = (vp[r] - vm[r]) / (2.0 * eps);
        }
    }
    let err: f64 = j
        .iter()
        .zip(&fd)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = fd.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(
        err <= 1e-5 * norm.max(1e-3),
        "{label}: Jacobian off by {err:.2e} (|fd| = {norm:.2e})"
    );
    norm > 0.0
}

#[test]
fn constraint_jacobians_match_finite_differences() {
    let mut r = ChaCha8Rng::seed_from_u64(11);
    let square = ConvexPolygon::new(&[[0.0, 0.0], [1.0, 0.0], [1.2, 1.0], [-0.1, 0.9]]).unwrap();
    let mut nonzero = [0usize; 4];
    for _ in 0..400 {
        let a = Vec3::new(r.random_range(-2.0..3.0), r.random_range(-2.0..3.0), 0.0);
        let b = Vec3::new(r.random_range(-2.0..3.0), r.random_range(-2.0..3.0), 0.0);
        let v = StepDifference {
            points: [p(0, 1), p(0, 2)],
        };
        check_map(&v, "velocity", &[a, b], 2);
        let sep = AgentDifference {
            points: [p(0, 1), p(1, 1)],
        };
        check_map(&sep, "separation", &[a, b], 2);
        let b3 = Vec3::new(b.x, b.y, r.random_range(0.0..2.0));
        check_map(&sep, "separation 3-D", &[Vec3::new(a.x, a.y, 1.0), b3], 3);
        let c = StackedDifferences {
            points: vec![p(0, 1), p(1, 1), p(0, 2), p(1, 2)],
        };
        check_map(&c, "coobservation", &[a, b, b, a], 2);
        // the split co-observation's map is the stacked points of both agents
        let split = StackedPositions {
            points: vec![p(0, 1), p(1, 1), p(0, 2), p(1, 2)],
        };
        check_map(&split, "coobservation split", &[a, b, b, a], 2);
        check_map(&split, "coobservation split 3-D", &[a3_of(a), b, a, b], 3);
        let w = StackedPositions {
            points: vec![p(0, 1), p(0, 2), p(0, 3)],
        };
        check_map(&w, "waypoint", &[a, b, a], 2);
        let a3 = Vec3::new(a.x, a.y, r.random_range(0.0..2.0));
        check_map(&w, "waypoint 3-D", &[a3, b, a3], 3);
        let x = Position { point: [p(0, 1)] };
        check_map(&x, "position", &[a], 2);
        check_map(&x, "position 3-D", &[a3], 3);
        let semi = 0.5 * (b - a).norm() * r.random_range(1.05..2.0) + 0.1;
        for (i, zone) in [
            Zone::Polygon(square.clone()),
            Zone::Point(Vec3::new(0.5, 0.5, 0.0)),
            Zone::Halfspace {
                normal: Vec3::new(0.6, 0.8, 0.0),
                offset: 1.0,
            },
        ]
        .into_iter()
        .enumerate()
        {
            let f = FocalReachability {
                points: [p(0, 1), p(0, 5)],
                zone: zone.clone(),
                semi_major: semi,
            };
            // the focal minimum is smooth away from polygon vertices and the focal segment
            let phi = coplan::geometry::focal::min_focal_sum(&zone, &a, &b);
            let at_vertex = square
                .vertices()
                .iter()
                .any(|v| (v - phi.nearest).norm() < 1e-3);
            if !(matches!(zone, Zone::Polygon(_)) && at_vertex)
                && (phi.phi - (a - b).norm()).abs() > 1e-3
            {
                check_map(&f, &format!("focal {i}"), &[a, b], 2);
                nonzero[0] += 1;
            }
            let pr = PaperReachability::new([p(0, 1), p(0, 5)], zone.clone(), semi, 0.0);
            // paper maps are piecewise smooth: test where a tiny move keeps every branch
            let mut v0 = vec![0.0; pr.rows()];
            let mut j0 = vec![0.0; pr.rows() * 4];
            pr.evaluate(&[a, b], 2, &mut v0, &mut j0);
            let stable = (0..4).all(|k| {
                let mut q = [a, b];
                q[k / 2][k % 2] += 1e-4;
                let mut v1 = vec![0.0; pr.rows()];
                pr.evaluate(&q, 2, &mut v1, &mut j0);
                v0.iter()
                    .zip(&v1)
                    .all(|(x, y)| (*x == 0.0) == (*y == 0.0) && (x - y).abs() < 1e-2)
            });
            let e = coplan::geometry::ReachabilityEllipse::new(a, b, semi);
            if stable && e.b > 0.1 * e.a && check_map(&pr, &format!("paper {i}"), &[a, b], 2) {
                nonzero[1 + i] += 1;
            }
        }
    }
    assert!(nonzero.iter().all(|n| *n > 20), "{nonzero:?}");
}

/// `a` lifted off the plane (a 3-D point with a nonzero height).
fn a3_of(a: Vec3) -> Vec3 {
    Vec3::new(a.x, a.y, 0.5 + 0.25 * a.x.sin())
}

fn field_scenario(process_noise: f64) -> Scenario {
    let text = format!(
        r#"name = "g"
[time]
horizon = 6.0
steps = 6
[motion]
vmax = 1.0
[world]
boundary = [[0,0],[4,0],[4,4],[0,4]]
[[world.obstacles]]
name = "o"
polygon = [[1.5,1.5],[2.0,1.5],[2.0,2.0],[1.5,2.0]]
[[agents]]
name = "a"
start = [0.5, 0.5]
goal = [3.5, 3.5]
[[agents]]
name = "b"
start = [3.5, 0.5]
goal = [0.5, 3.5]
[objective]
kind = "exploration"
cell = 0.4
process_noise = {process_noise}
cutoff = 1.5
"#
    );
    Scenario::from_str(&text, "inline.toml", false).unwrap()
}

#[test]
fn exploration_gradient_matches_finite_differences() {
    let mut r = ChaCha8Rng::seed_from_u64(12);
    for q in [0.0, 0.05] {
        let s = field_scenario(q);
        let f = FieldUncertainty::new(&s);
        assert!(f.n_cells() > 50);
        for _ in 0..20 {
            let pts: Vec<Vec3> = (0..2 * 7)
                .map(|_| Vec3::new(r.random_range(0.2..3.8), r.random_range(0.2..3.8), 0.0))
                .collect();
            let mut g = vec![Vec3::zeros(); pts.len()];
            f.value_gradient(&pts, &mut g);
            let mut scratch = g.clone();
            for i in 0..pts.len() {
                for k in 0..2 {
                    let mut pp = pts.clone();
                    let mut pm = pts.clone();
                    pp[i][k] += 1e-6;
                    pm[i][k] -= 1e-6;
                    let fd = (f.value_gradient(&pp, &mut scratch)
                        - f.value_gradient(&pm, &mut scratch))
                        / 2e-6;
                    assert!(
                        (g[i][k] - fd).abs() <= 1e-5 * fd.abs().max(1e-3),
                        "q = {q}: {} vs {fd}",
                        g[i][k]
                    );
                }
            }
        }
    }
}

#[test]
fn process_noise_makes_late_measurements_worth_more() {
    // with process noise, the same measurement late in the horizon leaves less variance
    let s = field_scenario(0.05);
    let f = FieldUncertainty::new(&s);
    let far = Vec3::new(10.0, 10.0, 0.0);
    let spot = Vec3::new(3.0, 3.0, 0.0);
    let mut early = vec![far; 14];
    let mut late = vec![far; 14];
    early[1] = spot;
    late[5] = spot;
    let mut g = vec![Vec3::zeros(); 14];
    assert!(f.value_gradient(&late, &mut g) < f.value_gradient(&early, &mut g));
}

#[test]
fn length_gradient_matches_finite_differences() {
    let o = SquaredLength {
        weight: 0.7,
        n_agents: 2,
        steps: 4,
    };
    let pts: Vec<Vec3> = (0..10)
        .map(|i| Vec3::new((i as f64).sin(), (i as f64 * 0.3).cos(), 0.0))
        .collect();
    let mut g = vec![Vec3::zeros(); 10];
    o.value_gradient(&pts, &mut g);
    let mut scratch = g.clone();
    for i in 0..10 {
        for k in 0..2 {
            let (mut pp, mut pm) = (pts.clone(), pts.clone());
            pp[i][k] += 1e-6;
            pm[i][k] -= 1e-6;
            let fd =
                (o.value_gradient(&pp, &mut scratch) - o.value_gradient(&pm, &mut scratch)) / 2e-6;
            assert!((g[i][k] - fd).abs() < 1e-6);
        }
    }
}
