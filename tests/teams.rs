//! Independent sub-teams (`coplan::solve::teams`): found as the connected components of the schedule
//! graph (checked against a breadth-first search on random schedules), solved one by one and
//! merged into a plan the independent verifier accepts, with each team's trajectories those of
//! its own scenario solved alone, and the same plan with 1 and 2 threads.

mod common;

use common::{plan_with_threads, secure};
use coplan::generate::{generate, Family};
use coplan::pipeline;
use coplan::scenario::Scenario;
use coplan::solve::teams::{independent_teams, team_scenario};
use coplan::solve::Settings;
use rand::{Rng, SeedableRng};

/// A generated lanes scenario with `[[schedule]]` entries replaced by `pairs`.
fn with_schedule(agents: usize, pairs: &[(usize, usize)]) -> Scenario {
    let g = generate(Family::Lanes, 3);
    let mut s = Scenario::from_str(&g.toml, "lanes.toml", false).unwrap();
    s.agents.truncate(agents);
    s.waypoints.retain(|w| w.agent < agents);
    let template = s.schedule[0].clone();
    s.schedule = pairs
        .iter()
        .map(|&(a, b)| coplan::scenario::ScheduledObservation {
            agents: [a, b],
            ..template.clone()
        })
        .collect();
    for sensor in &mut s.sensors {
        sensor.agents.retain(|&a| a < agents);
    }
    s
}

#[test]
fn teams_are_the_connected_components_of_the_schedule() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..200 {
        let agents = rng.random_range(1..=8);
        let pairs: Vec<(usize, usize)> = (0..rng.random_range(0..8))
            .filter_map(|_| {
                let (a, b) = (rng.random_range(0..agents), rng.random_range(0..agents));
                (a != b).then_some((a, b))
            })
            .collect();
        let s = with_schedule(agents, &pairs);
        // breadth-first search from each agent, the independent check
        let component = |start: usize| {
            let mut seen = vec![false; agents];
            let mut queue = vec![start];
            seen[start] = true;
            while let Some(a) = queue.pop() {
                for &(x, y) in &pairs {
                    for (p, q) in [(x, y), (y, x)] {
                        if p == a && !seen[q] {
                            seen[q] = true;
                            queue.push(q);
                        }
                    }
                }
            }
            (0..agents).filter(|&b| seen[b]).collect::<Vec<_>>()
        };
        let mut expected: Vec<Vec<usize>> = Vec::new();
        for a in 0..agents {
            let c = component(a);
            if !expected.contains(&c) {
                expected.push(c);
            }
        }
        match independent_teams(&s, coplan::objective::for_scenario(&s).as_ref()) {
            None => assert_eq!(expected.len(), 1, "{pairs:?}: {expected:?} not split"),
            Some(teams) => assert_eq!(teams, expected, "{pairs:?}"),
        }
    }
}

#[test]
fn separation_and_exploration_keep_a_scenario_whole() {
    let mut s = with_schedule(4, &[(0, 1), (2, 3)]);
    assert_eq!(
        independent_teams(&s, coplan::objective::for_scenario(&s).as_ref()),
        Some(vec![vec![0, 1], vec![2, 3]])
    );
    s.separation = 0.1;
    assert_eq!(
        independent_teams(&s, coplan::objective::for_scenario(&s).as_ref()),
        None,
        "a separation couples every pair"
    );
    let g = generate(Family::Exploration, 0);
    let mut e = Scenario::from_str(&g.toml, "exploration.toml", false).unwrap();
    e.schedule.clear();
    assert!(e.agents.len() > 1);
    assert_eq!(
        independent_teams(&e, coplan::objective::for_scenario(&e).as_ref()),
        None,
        "the agents share the uncertainty field"
    );
}

/// Generated scenarios that split: the merged plan is secure by the verifier, every team's
/// trajectories are those of its own scenario planned alone, and the objective is the sum.
#[test]
fn merged_teams_are_each_team_planned_alone() {
    let mut checked = 0;
    for (family, seed) in [
        (Family::Lanes, 3),
        (Family::Corridor, 2),
        (Family::Passage, 1),
        (Family::WideWindows, 5),
        (Family::Walls, 2),
    ] {
        let g = generate(family, seed);
        let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
        let teams = independent_teams(&s, coplan::objective::for_scenario(&s).as_ref())
            .expect("this scenario splits");
        let settings = Settings::for_scenario(&s);
        let merged = pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        assert!(secure(&s, &merged, &settings), "{family:?} {seed}");
        let n = s.steps + 1;
        let mut sum = 0.0;
        for team in &teams {
            let sub = team_scenario(&s, team);
            let alone = pipeline::optimize(&sub, &settings, None, |_| {}).unwrap();
            for (k, &a) in team.iter().enumerate() {
                assert_eq!(
                    merged.positions[a * n..(a + 1) * n],
                    alone.positions[k * n..(k + 1) * n],
                    "{family:?} {seed}: agent {a}"
                );
            }
            sum += alone.objective;
        }
        assert!((merged.objective - sum).abs() <= 1e-9 * sum.abs().max(1.0));
        checked += 1;
    }
    assert_eq!(checked, 5);
}

#[test]
fn a_split_plan_does_not_depend_on_the_thread_count() {
    let g = generate(Family::WideWindows, 5);
    let dir = common::scratch_path("teams", "plans");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("wide.toml");
    std::fs::write(&path, &g.toml).unwrap();
    let plan = |threads: &str| {
        plan_with_threads(&path, &dir.join(format!("plan-{threads}.json")), threads)
    };
    assert_eq!(plan("1"), plan("2"));
}
