//! `coplan verify` on hand-built plans with known answers, every witness path checked, and a
//! randomized comparison with a sampled attacker search.
#![allow(clippy::needless_range_loop)]

use coplan::geometry::{visibility::segment_enters_interior, Vec3, Zone};
use coplan::plan::PlanFile;
use coplan::scenario::Scenario;
use coplan::verify::{attack::Model, audit, Report};
use rand::{Rng, SeedableRng};

fn scenario(body: &str) -> Scenario {
    Scenario::from_str(body, "case.toml", false).unwrap()
}

fn plan(
    s: &Scenario,
    trajectories: &[Vec<[f64; 2]>],
    observations: &[(&str, &str, usize)],
) -> coplan::plan::LoadedPlan {
    let agents: Vec<serde_json::Value> = s
        .agents
        .iter()
        .zip(trajectories)
        .map(|(a, t)| serde_json::json!({"name": a.name, "trajectory": t}))
        .collect();
    let obs: Vec<serde_json::Value> = observations
        .iter()
        .map(|(a, b, j)| serde_json::json!({"agent": a, "by": b, "step": j}))
        .collect();
    let text = serde_json::json!({"format": "coplan-plan/1", "scenario": s.name, "dt": s.dt, "agents": agents, "observations": obs}).to_string();
    PlanFile::parse(&text, "plan.json", s).unwrap()
}

fn line(from: [f64; 2], to: [f64; 2], steps: usize) -> Vec<[f64; 2]> {
    (0..=steps)
        .map(|j| {
            let t = j as f64 / steps as f64;
            [
                from[0] + (to[0] - from[0]) * t,
                from[1] + (to[1] - from[1]) * t,
            ]
        })
        .collect()
}

/// Every witness: starts at the first observation (strict: within the observer's radius), ends
/// at the second, touches the zone, never faster than vmax, and (obstacles) stays out of them.
fn check_witnesses(s: &Scenario, p: &coplan::plan::LoadedPlan, r: &Report) {
    for a in &r.attacks {
        let w = &a.witness;
        let vmax = s.agents[a.agent].vmax;
        let (t1, t2) = (a.from_step as f64 * s.dt, a.to_step as f64 * s.dt);
        assert!((w[0].0 - t1).abs() < 1e-9 && (w.last().unwrap().0 - t2).abs() < 1e-9);
        let (x1, x2) = (
            p.trajectories[a.agent][a.from_step],
            p.trajectories[a.agent][a.to_step],
        );
        let slack = if a.model == Model::Strict {
            s.observation_radius
                .max(s.sensors.iter().map(|x| x.radius).fold(0.0, f64::max))
                * 2.0
                + 1e-9
        } else {
            1e-9
        };
        assert!(
            (w[0].1 - x1).norm() <= slack,
            "{:?} starts at the observation",
            a.model
        );
        assert!(
            (w.last().unwrap().1 - x2).norm() <= slack,
            "{:?} ends at the observation",
            a.model
        );
        let zone = &s.forbidden[a.zone].zone;
        assert!(
            w.iter().any(|(_, q)| zone.distance(q) < 1e-9),
            "touches the zone"
        );
        for k in 0..w.len() - 1 {
            let (dt, d) = (w[k + 1].0 - w[k].0, (w[k + 1].1 - w[k].1).norm());
            assert!(
                dt >= -1e-12 && d <= vmax * dt * (1.0 + 1e-9) + 1e-9,
                "speed {d} in {dt}"
            );
            if a.model == Model::Obstacles {
                for o in &s.obstacles {
                    if let Zone::Polygon(poly) = &o.zone {
                        assert!(
                            !segment_enters_interior(poly, &w[k].1, &w[k + 1].1),
                            "witness enters {}",
                            o.name
                        );
                    }
                }
            }
        }
    }
}

const BASE: &str = "name = \"case\"\n[time]\nhorizon = 8.0\nsteps = 8\n[motion]\nvmax = 1.0\n[world]\nboundary = [[-2,-2],[6,-2],[6,4],[-2,4]]\n";

fn has_attack(r: &Report, model: Model) -> bool {
    r.attacks.iter().any(|a| a.model == model)
}

#[test]
fn attackable_in_free_space_and_around_obstacles() {
    let s = scenario(&format!("{BASE}[[world.forbidden]]\nname = \"z\"\npoint = [2.0, 1.0]\n[[world.obstacles]]\nname = \"rock\"\npolygon = [[4.5,2.5],[5,2.5],[5,3],[4.5,3]]\n[[agents]]\nname = \"r\"\nstart = [0, 0]\ngoal = [4, 0]\n"));
    let p = plan(&s, &[line([0.0, 0.0], [4.0, 0.0], 8)], &[]);
    let r = audit(&s, &p, 1e-4);
    assert!(r.constraints_ok());
    assert!(!r.secure() && !r.secure_around_obstacles());
    assert!(has_attack(&r, Model::Free) && has_attack(&r, Model::Obstacles));
    check_witnesses(&s, &p, &r);
}

#[test]
fn a_wall_shields_the_zone_only_in_the_obstacle_aware_model() {
    let body = "name = \"wall\"\n[time]\nhorizon = 5.0\nsteps = 10\n[motion]\nvmax = 1.0\n[world]\nboundary = [[-3,-2],[7,-2],[7,4],[-3,4]]\n[[world.obstacles]]\nname = \"wall\"\npolygon = [[-1,0.5],[5,0.5],[5,0.9],[-1,0.9]]\n[[world.forbidden]]\nname = \"z\"\npoint = [2.0, 1.4]\n[[agents]]\nname = \"r\"\nstart = [0, 0]\ngoal = [4, 0]\n";
    let s = scenario(body);
    let p = plan(&s, &[line([0.0, 0.0], [4.0, 0.0], 10)], &[]);
    let r = audit(&s, &p, 1e-4);
    assert!(!r.secure(), "the ellipse reaches the zone");
    assert!(
        r.secure_around_obstacles(),
        "but no path around the wall is short enough"
    );
    assert!(r.intervals[0].focal_margin < 0.0 && r.intervals[0].obstacle_margin > 0.0);
    check_witnesses(&s, &p, &r);
}

#[test]
fn secure_only_in_the_non_strict_model() {
    let body = "name = \"strict\"\n[time]\nhorizon = 4.0\nsteps = 4\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = 1.5\n[world]\nboundary = [[-2,-2],[3,-2],[3,3],[-2,3]]\n[[world.forbidden]]\nname = \"z\"\npoint = [0.0, 0.9]\n[[agents]]\nname = \"a\"\nstart = [0, 0]\ngoal = [0, 0]\n[[agents]]\nname = \"b\"\nstart = [0.8, 0]\ngoal = [0.8, 0]\n[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [2.0, 2.0]\n";
    let s = scenario(body);
    let p = plan(
        &s,
        &[vec![[0.0, 0.0]; 5], vec![[0.8, 0.0]; 5]],
        &[("a", "b", 2), ("b", "a", 2)],
    );
    let r = audit(&s, &p, 1e-4);
    assert!(r.constraints_ok());
    assert!(r.secure() && r.secure_around_obstacles());
    assert!(!r.secure_strict() && has_attack(&r, Model::Strict));
    check_witnesses(&s, &p, &r);
}

#[test]
fn secure_in_every_model() {
    let s = scenario(&format!("{BASE}[[world.forbidden]]\nname = \"far\"\npolygon = [[5,3],[5.5,3],[5.5,3.5],[5,3.5]]\n[[agents]]\nname = \"r\"\nstart = [0, 0]\ngoal = [1, 0]\n"));
    let mut t = vec![[0.0, 0.0]; 9];
    t[8] = [1.0, 0.0];
    for j in 1..8 {
        t[j] = [j as f64 / 8.0, 0.0];
    }
    let p = plan(&s, &[t], &[]);
    let r = audit(&s, &p, 1e-4);
    assert!(r.constraints_ok() && r.secure() && r.secure_around_obstacles() && r.secure_strict());
    assert!(r.attacks.is_empty());
}

fn two_agents(extra: &str) -> Scenario {
    scenario(&format!("{BASE}[[agents]]\nname = \"a\"\nstart = [0, 0]\ngoal = [4, 0]\n[[agents]]\nname = \"b\"\nstart = [0, 2]\ngoal = [4, 2]\n{extra}"))
}

#[test]
fn a_scheduled_observation_that_does_not_hold_or_is_not_listed_fails() {
    let s = two_agents("[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [4.0, 4.0]\n");
    let trajs = [
        line([0.0, 0.0], [4.0, 0.0], 8),
        line([0.0, 2.0], [4.0, 2.0], 8),
    ];
    // listed, but the agents are 2 m apart with radius 1
    let r = audit(&s, &plan(&s, &trajs, &[("a", "b", 4)]), 1e-4);
    assert!(r.failures().any(|c| c.kind == "co-observation"));
    // not listed at all: the verifier looks for the observation itself and finds none
    let r = audit(&s, &plan(&s, &trajs, &[]), 1e-4);
    assert!(r
        .failures()
        .any(|c| c.kind == "co-observation" && c.label.contains("never within range")));
}

/// Two agents that meet at t = 4 s (step 4) and a forbidden zone that only the long interval
/// 0-8 can reach.
fn meeting_case() -> (Scenario, [Vec<[f64; 2]>; 2]) {
    let s = two_agents("[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [3.0, 5.0]\n[[world.forbidden]]\nname = \"z\"\npoint = [2.0, -1.55]\n");
    let mut a = line([0.0, 0.0], [4.0, 0.0], 8);
    let mut b = line([0.0, 2.0], [4.0, 2.0], 8);
    a[4] = [2.0, 0.6];
    b[4] = [2.0, 1.4];
    a[3] = [1.5, 0.3];
    a[5] = [2.5, 0.3];
    b[3] = [1.5, 1.7];
    b[5] = [2.5, 1.7];
    (s, [a, b])
}

#[test]
fn a_plan_with_trajectories_alone_gets_its_observations_from_the_scenario() {
    let (s, trajs) = meeting_case();
    let r = audit(&s, &plan(&s, &trajs, &[]), 1e-4);
    assert!(r.constraints_ok(), "{:?}", r.failures().collect::<Vec<_>>());
    assert!(r.secure(), "the meeting at step 4 splits the interval");
    assert!(r.intervals.iter().any(|i| i.agent == 0 && i.to_step == 4));
}

#[test]
fn forged_observations_are_violations_and_never_counted() {
    let (s, trajs) = meeting_case();
    // without the meeting step (window moved off it) the plan is attackable...
    let s_late = two_agents("[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [7.0, 7.0]\n[[world.forbidden]]\nname = \"z\"\npoint = [2.0, -1.55]\n");
    let r = audit(&s_late, &plan(&s_late, &trajs, &[]), 1e-4);
    assert!(!r.secure() || !r.constraints_ok());
    // ...and claiming "observed by itself" at every step changes nothing but adds violations
    let forged: Vec<(&str, &str, usize)> = (1..8).map(|j| ("a", "a", j)).collect();
    let r2 = audit(&s_late, &plan(&s_late, &trajs, &forged), 1e-4);
    assert_eq!(r2.secure(), r.secure());
    assert!(r2
        .failures()
        .any(|c| c.kind == "claimed observation" && c.label.contains("not backed")));
    // a claim at the real meeting step is checked and used
    let r3 = audit(&s, &plan(&s, &trajs, &[("a", "b", 4), ("b", "a", 4)]), 1e-4);
    assert!(r3.constraints_ok() && r3.secure());
}

/// A claim of a scheduled meeting that the trajectories miss names the schedule entry it
/// claims and by how much it misses (not "not backed by the schedule", not an infinite
/// shortfall).
#[test]
fn a_missed_meeting_claim_names_its_entry_and_its_shortfall() {
    let (s, mut trajs) = meeting_case();
    // b stays 0.3 m too far at the claimed step 3 (the meeting still holds at step 4)
    trajs[1][3] = [1.5, 2.0];
    let r = audit(&s, &plan(&s, &trajs, &[("a", "b", 3)]), 1e-4);
    let claim = r
        .failures()
        .find(|c| c.kind == "claimed observation")
        .expect("the missed claim is a failure");
    assert!(
        claim.label.contains("claims schedule[0]"),
        "{}",
        claim.label
    );
    assert!(
        claim.margin.is_finite() && claim.margin < 0.0,
        "{}",
        claim.margin
    );
    let why = coplan::pipeline::diagnose(&s, &r);
    assert!(!why.iter().any(|l| l.contains("inf m")), "{why:?}");
}

#[test]
fn a_sensor_claimed_outside_its_window_or_for_another_agent_is_not_counted() {
    let s = two_agents("[[sensors]]\nposition = [2.0, 0.0]\nradius = 0.5\nwindow = [1.0, 1.0]\nagents = [\"a\"]\n[[world.forbidden]]\nname = \"z\"\npoint = [2.0, -1.55]\n");
    let trajs = [
        line([0.0, 0.0], [4.0, 0.0], 8),
        line([0.0, 2.0], [4.0, 2.0], 8),
    ];
    // a is at the sensor at step 4 (t = 4 s), outside the sensor's window [1, 1]
    let r = audit(&s, &plan(&s, &trajs, &[("a", "sensor:0", 4)]), 1e-4);
    assert!(r.failures().any(|c| c.kind == "claimed observation"));
    assert!(
        r.failures().any(|c| c.kind == "sensor"),
        "a is not in range at t = 1 s"
    );
    assert!(
        !r.intervals.iter().any(|i| i.to_step == 4),
        "the claim is never counted"
    );
}

#[test]
fn a_speed_violation_of_one_percent_is_caught() {
    let s = two_agents("");
    let mut t = line([0.0, 0.0], [4.0, 0.0], 8);
    t[1] = [1.01, 0.0]; // 1.01 m in 1 s at vmax 1
    let r = audit(
        &s,
        &plan(&s, &[t, line([0.0, 2.0], [4.0, 2.0], 8)], &[]),
        1e-4,
    );
    let bad: Vec<_> = r.failures().collect();
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert_eq!(bad[0].kind, "speed");
    assert!((bad[0].margin + 0.01).abs() < 1e-9);
}

#[test]
fn a_step_inside_an_obstacle_and_a_segment_cutting_a_corner() {
    let s = two_agents("[[world.obstacles]]\nname = \"box\"\npolygon = [[1.5,-0.5],[2.5,-0.5],[2.5,0.5],[1.5,0.5]]\n");
    let r = audit(
        &s,
        &plan(
            &s,
            &[
                line([0.0, 0.0], [4.0, 0.0], 8),
                line([0.0, 2.0], [4.0, 2.0], 8),
            ],
            &[],
        ),
        1e-4,
    );
    assert!(
        r.failures().any(|c| c.kind == "obstacle"),
        "step 4 at (2, 0) is inside"
    );
    // all steps outside, but the segment from (1.4, 0.3) to (1.9, 0.8) cuts the corner (1.5, 0.5)
    let mut t = vec![
        [0.0, 0.0],
        [0.7, 0.15],
        [1.4, 0.3],
        [1.9, 0.8],
        [2.6, 0.8],
        [3.0, 0.6],
        [3.4, 0.4],
        [3.7, 0.2],
        [4.0, 0.0],
    ];
    t[0] = [0.0, 0.0];
    let r = audit(
        &s,
        &plan(&s, &[t, line([0.0, 2.0], [4.0, 2.0], 8)], &[]),
        1e-4,
    );
    assert!(
        r.constraints_ok_at_steps(),
        "{:?}",
        r.failures().collect::<Vec<_>>()
    );
    assert_eq!(
        r.segment_crossings,
        vec![coplan::verify::SegmentCrossing {
            agent: 0,
            step: 2,
            obstacle: 0
        }]
    );
    // continuous safety is a constraint: the crossing is a violation
    let bad: Vec<_> = r.failures().collect();
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert_eq!(bad[0].kind, "segment");
}

#[test]
fn a_dense_sampled_attacker_never_beats_a_secure_verdict() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let mut secure_cases = 0;
    for case in 0..300 {
        let zx: f64 = rng.random_range(0.5..3.5);
        let zy: f64 = rng.random_range(0.5..3.5);
        let h: f64 = rng.random_range(0.1..0.6);
        let body = format!(
            "name = \"rand{case}\"\n[time]\nhorizon = 8.0\nsteps = 8\n[motion]\nvmax = 0.6\n[world]\nboundary = [[0,0],[4,0],[4,4],[0,4]]\n[[world.forbidden]]\nname = \"z\"\npolygon = [[{},{}],[{},{}],[{},{}],[{},{}]]\n[[agents]]\nname = \"r\"\nstart = [0.2, 0.2]\ngoal = [3.8, 0.2]\n",
            zx - h, zy - h, zx + h, zy - h, zx + h, zy + h, zx - h, zy + h
        );
        // a zone over the start or goal is refused at load (no plan could be secure)
        let Ok(s) = Scenario::from_str(&body, "case.toml", false) else {
            continue;
        };
        // a bowed trajectory within the speed limit: y = 0.2 + A sin(π j / 8)
        let amp: f64 = rng.random_range(0.0..0.8);
        let t: Vec<[f64; 2]> = (0..=8)
            .map(|j| {
                [
                    0.2 + 3.6 * j as f64 / 8.0,
                    0.2 + amp * (std::f64::consts::PI * j as f64 / 8.0).sin(),
                ]
            })
            .collect();
        let p = plan(&s, std::slice::from_ref(&t), &[]);
        let r = audit(&s, &p, 1e-4);
        if !r.constraints_ok() {
            continue;
        }
        check_witnesses(&s, &p, &r);
        if r.secure() {
            secure_cases += 1;
            // sampled attacker: leave x(0), touch a sampled zone point, be at x(8) by t = 8
            let (x1, x2) = (Vec3::new(0.2, 0.2, 0.0), Vec3::new(3.8, 0.2, 0.0));
            // (one interval: start to goal, 8 s at 0.6 m/s)
            for i in 0..=40 {
                for j in 0..=40 {
                    let q = Vec3::new(
                        zx - h + 2.0 * h * i as f64 / 40.0,
                        zy - h + 2.0 * h * j as f64 / 40.0,
                        0.0,
                    );
                    assert!(
                        (q - x1).norm() + (q - x2).norm() > 0.6 * 8.0,
                        "sampled attack on a secure verdict"
                    );
                }
            }
        } else {
            assert!(has_attack(&r, Model::Free));
        }
    }
    assert!(secure_cases > 30, "{secure_cases}");
}

#[test]
fn the_paper_plan_without_reachability_has_a_checked_witness_and_with_it_none() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = Scenario::from_file(&path).unwrap();
    for reachability in [false, true] {
        let mut settings = coplan::solve::Settings::for_scenario(&s);
        settings.admm.reachability = reachability;
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
        let loaded = PlanFile::parse(&file.to_json(), "plan.json", &s).unwrap();
        let r = audit(&s, &loaded, 1e-4);
        assert!(r.constraints_ok());
        assert_eq!(has_attack(&r, Model::Free), !reachability);
        assert_eq!(r.secure(), reachability);
        check_witnesses(&s, &loaded, &r);
    }
}

#[test]
fn each_interval_reports_its_nearest_zone_and_exact_clearance() {
    // the verifier visits zones by their focal margin and stops early; against the minimum
    // over every zone, computed here zone by zone
    use coplan::geometry::{focal::min_focal_sum, ReachabilityEllipse};
    use coplan::verify::clearance::min_clearance;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut checked = 0;
    for name in ["paper.toml", "ten_agents.toml", "drones3d.toml"] {
        let mut s = Scenario::from_file(&dir.join("scenarios").join(name)).unwrap();
        let settings = coplan::solve::Settings::for_scenario(&s);
        let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
        for iv in &planned.report.intervals {
            let e = ReachabilityEllipse::new(iv.foci[0], iv.foci[1], iv.semi_major);
            let all: Vec<f64> = s
                .forbidden
                .iter()
                .map(|z| {
                    let phi = min_focal_sum(&z.zone, &iv.foci[0], &iv.foci[1]).phi;
                    min_clearance(&e, &z.zone, phi)
                })
                .collect();
            let best = all.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                (iv.min_clearance - best).abs() <= 1e-9 * (1.0 + best.abs()),
                "{name}: {} against {best}",
                iv.min_clearance
            );
            let zi = iv.nearest_zone.expect("a zone");
            assert!((all[zi] - best).abs() <= 1e-9 * (1.0 + best.abs()));
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked} intervals");
}
