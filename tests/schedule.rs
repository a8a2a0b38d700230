#![allow(clippy::needless_range_loop)]
//! The grid schedule planner: cases with known answers, the independent checker on every
//! returned plan, and the horizon search cross-checked with exhaustive search on small grids.

use coplan::scenario::Scenario;
use coplan::schedule::{check, grid::Grid, plan_schedule, PlannerOptions, ScheduleOutcome};
use rand::{Rng, SeedableRng};

fn scenario(text: &str) -> Scenario {
    Scenario::from_str(text, "case.toml", false).unwrap()
}

/// The independent checker accepts the plan as returned (with its extra sensors).
fn assert_valid(s: &Scenario, p: &coplan::schedule::GridPlan) {
    let bad = check::check(
        s,
        &p.grid,
        &p.paths,
        &p.co_observations,
        &p.sensor_observations,
        &p.extra_sensors,
    );
    assert!(bad.is_empty(), "{bad:?}");
}

fn found(s: &Scenario, options: &PlannerOptions) -> coplan::schedule::GridPlan {
    match plan_schedule(s, options).unwrap() {
        ScheduleOutcome::Found(p) => p,
        ScheduleOutcome::Infeasible(i) => panic!("infeasible: {:?}", i.culprits),
    }
}

const LONE: &str = "name = \"lone\"\n[time]\nhorizon = 20.0\nsteps = 40\n[motion]\nvmax = 0.5\n[world]\nboundary = [[0,0],[6,0],[6,6],[0,6]]\n[[world.forbidden]]\nname = \"z\"\npoint = [3.0, 2.5]\n[[agents]]\nname = \"r\"\nstart = [0.5, 0.5]\ngoal = [5.5, 0.5]\n";

#[test]
fn the_paper_scenario_without_schedule_has_a_secure_one_that_the_checker_accepts() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    let s = Scenario::from_file(&path).unwrap();
    let p = found(&s, &PlannerOptions::default());
    assert_eq!(
        (p.grid.nx, p.grid.ny, p.grid.cell, p.grid.tick),
        (8, 8, 1.0, 2.0)
    );
    assert_valid(&s, &p);
    assert!(
        p.sensor_observations.iter().any(|o| o.1 == 0),
        "the scheduled sensor observes r3"
    );
    // the trajectories it gives the optimizer have steps + 1 points and the exact start and goal
    let t = p.trajectories(&s);
    assert_eq!(t.len(), s.agents.len() * (s.steps + 1));
    assert_eq!(t[0], s.agents[0].start);
}

#[test]
fn a_lone_agent_cannot_be_secured_at_any_horizon_and_is_named() {
    let s = scenario(LONE);
    match plan_schedule(&s, &PlannerOptions::default()).unwrap() {
        ScheduleOutcome::Found(_) => panic!("nobody observes the agent between start and goal"),
        ScheduleOutcome::Infeasible(i) => {
            assert_eq!(i.culprits.len(), 1);
            assert_eq!(i.culprits[0].0, 0);
            assert_eq!(
                i.culprits[0].1,
                Some((0, 10)),
                "start to goal is the insecure interval"
            );
            assert_eq!(
                i.infeasible,
                (5..=10).collect::<Vec<_>>(),
                "every arrival tick from the lower bound"
            );
        }
    }
}

#[test]
fn one_extra_sensor_makes_the_lone_agent_secure_and_the_suggestion_finds_it() {
    let s = scenario(LONE);
    let p = found(
        &s,
        &PlannerOptions {
            suggest_sensors: true,
            max_extra_sensors: 3,
        },
    );
    assert_eq!(p.extra_sensors.len(), 1, "{:?}", p.extra_sensors);
    assert_valid(&s, &p);
    assert!(
        !check::check(
            &s,
            &p.grid,
            &p.paths,
            &p.co_observations,
            &p.sensor_observations,
            &[]
        )
        .is_empty(),
        "without it the plan is insecure"
    );
}

/// Exhaustive search: every joint path (moves or waits), observations wherever they can happen,
/// the checker's security; returns the smallest arrival tick, or None.
fn brute_force(s: &Scenario, g: &Grid) -> Option<usize> {
    let n = s.agents.len();
    let k = g.ticks;
    let mut per_agent: Vec<Vec<Vec<usize>>> = Vec::new();
    for a in 0..n {
        let start = g.cell_of(&s.agents[a].start);
        let goal = g.cell_of(&s.agents[a].goal);
        let mut paths = vec![vec![start]];
        for _ in 0..k {
            let mut next = Vec::new();
            for p in &paths {
                let c = *p.last().unwrap();
                for d in std::iter::once(c).chain(g.neighbours(c)) {
                    let mut q = p.clone();
                    q.push(d);
                    next.push(q);
                }
            }
            paths = next;
        }
        paths.retain(|p| *p.last().unwrap() == goal);
        per_agent.push(paths);
    }
    let mut best: Option<usize> = None;
    let mut idx = vec![0usize; n];
    'outer: loop {
        let paths: Vec<Vec<usize>> = (0..n).map(|a| per_agent[a][idx[a]].clone()).collect();
        let mut co = Vec::new();
        for t in 1..k {
            for a in 0..n {
                for b in a + 1..n {
                    if (g.centre(paths[a][t]) - g.centre(paths[b][t])).norm()
                        <= s.observation_radius + 1e-9
                    {
                        co.push((a, b, t));
                    }
                }
            }
        }
        if check::check(s, g, &paths, &co, &[], &[]).is_empty() {
            let arrival = (0..=k)
                .find(|&t| {
                    (0..n).all(|a| (t..=k).all(|u| paths[a][u] == *paths[a].last().unwrap()))
                })
                .unwrap();
            best = Some(best.map_or(arrival, |b| b.min(arrival)));
        }
        for a in 0..n {
            idx[a] += 1;
            if idx[a] < per_agent[a].len() {
                continue 'outer;
            }
            idx[a] = 0;
        }
        break;
    }
    best
}

#[test]
fn the_horizon_search_agrees_with_exhaustive_search_on_small_grids() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
    let mut outcomes = [0usize; 2];
    for case in 0..24 {
        let zx: f64 = rng.random_range(0.2..3.8);
        let zy: f64 = rng.random_range(0.2..2.8);
        let sx = rng.random_range(0..4) as f64 + 0.5;
        let gx = rng.random_range(0..4) as f64 + 0.5;
        // below 1 m only agents in the same cell see each other
        let radius = if case % 2 == 0 { 1.0 } else { 0.6 };
        let text = format!(
            "name = \"small{case}\"\n[time]\nhorizon = 12.0\nsteps = 6\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = {radius}\n[world]\nboundary = [[0,0],[4,0],[4,3],[0,3]]\n[[world.forbidden]]\nname = \"z\"\npoint = [{zx}, {zy}]\n[[agents]]\nname = \"a\"\nstart = [{sx}, 0.5]\ngoal = [{gx}, 2.5]\n[[agents]]\nname = \"b\"\nstart = [{gx}, 0.5]\ngoal = [{sx}, 2.5]\n[grid]\ncell = 1.0\ncollisions = false\n"
        );
        let s = scenario(&text);
        let g = Grid::new(&s).unwrap();
        assert_eq!((g.nx, g.ny, g.ticks), (4, 3, 6));
        let expected = brute_force(&s, &g);
        match plan_schedule(&s, &PlannerOptions::default()).unwrap() {
            ScheduleOutcome::Found(p) => {
                assert_eq!(Some(p.arrival), expected, "case {case}");
                assert!(check::check(
                    &s,
                    &p.grid,
                    &p.paths,
                    &p.co_observations,
                    &p.sensor_observations,
                    &[]
                )
                .is_empty());
                outcomes[1] += 1;
            }
            ScheduleOutcome::Infeasible(_) => {
                assert_eq!(expected, None, "case {case}");
                outcomes[0] += 1;
            }
        }
    }
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "{outcomes:?}");
}

#[test]
fn the_paper_scenario_without_schedule_plans_end_to_end_and_verifies() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    let out = std::env::temp_dir().join(format!("coplan-unscheduled-{}.json", std::process::id()));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args([
            "plan",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args(["verify", path.to_str().unwrap(), out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(v.status.code(), Some(0));
}
