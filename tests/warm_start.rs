//! Re-planning from an earlier plan (`coplan plan --init`, `pipeline::optimize` with `init`):
//! after a small change the refinement alone, started from the old plan, gives a secure plan
//! (no ADMM iteration); from a poor initial plan it falls back to ADMM and is still secure.

mod common;

use common::secure;
use coplan::pipeline;
use coplan::scenario::Scenario;
use coplan::solve::Settings;

fn load(name: &str, edit: impl Fn(String) -> String) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let text = edit(std::fs::read_to_string(&path).unwrap());
    Scenario::from_str(&text, name, false).unwrap()
}

#[test]
fn a_moved_goal_is_replanned_from_the_old_plan_without_admm() {
    let before = load("warehouse_waypoints.toml", |t| t);
    let settings = Settings::for_scenario(&before);
    let cold = pipeline::optimize(&before, &settings, None, |_| {}).unwrap();
    assert!(secure(&before, &cold, &settings));
    assert!(cold.admm_iterations() > 0);
    let after = load("warehouse_waypoints.toml", |t| {
        t.replacen("goal = [5.5, 7.0]", "goal = [5.0, 6.5]", 1)
    });
    assert_ne!(before.agents[1].goal, after.agents[1].goal, "the edit took");
    let warm = pipeline::optimize(&after, &settings, Some(&cold.positions), |_| {}).unwrap();
    assert_eq!(warm.admm_iterations(), 0, "the refinement alone re-planned");
    assert!(secure(&after, &warm, &settings), "the warm plan is secure");
    let n = after.steps + 1;
    assert_eq!(warm.positions[n + after.steps], after.agents[1].goal);
}

/// A poor initial plan (every agent parked at its start: far from secure and from the goals)
/// still ends secure. The warm refinement repairs it (its rows never make a step longer or an
/// obstacle deeper than the start has them, so its first program is always feasible) to a
/// local optimum near the start; with the warm path off, ADMM runs from it instead.
#[test]
fn a_poor_initial_plan_still_ends_secure() {
    let s = load("paper.toml", |t| t);
    let mut settings = Settings::for_scenario(&s);
    let n = s.steps + 1;
    let parked: Vec<_> = s
        .agents
        .iter()
        .flat_map(|a| std::iter::repeat_n(a.start, n))
        .collect();
    let sol = pipeline::optimize(&s, &settings, Some(&parked), |_| {}).unwrap();
    assert!(secure(&s, &sol, &settings));
    settings.warm_refine = false;
    let admm = pipeline::optimize(&s, &settings, Some(&parked), |_| {}).unwrap();
    assert!(admm.admm_iterations() > 0 && secure(&s, &admm, &settings));
}

/// Moving one goal of a ten-agent fleet re-plans only the agents the change touches (that
/// agent and its schedule partners): every other trajectory is the old plan's, bit for bit, and
/// the re-plan is secure by the independent verifier.
#[test]
fn a_moved_goal_moves_only_the_agents_it_touches() {
    let before = load("ten_agents.toml", |t| t);
    let settings = Settings::for_scenario(&before);
    let cold = pipeline::optimize(&before, &settings, None, |_| {}).unwrap();
    assert!(secure(&before, &cold, &settings));
    let after = load("ten_agents.toml", |t| {
        t.replacen("goal = [2.0, 9.5]", "goal = [2.3, 9.2]", 1)
    });
    let moved = after
        .agents
        .iter()
        .zip(&before.agents)
        .position(|(a, b)| a.goal != b.goal)
        .expect("the edit took");
    let unmoved = pipeline::agents_to_replan(&before, &settings, &cold.positions);
    assert!(
        !unmoved.contains(&true),
        "the old plan needs nothing moved in its own scenario"
    );
    let moving = pipeline::agents_to_replan(&after, &settings, &cold.positions);
    assert!(moving[moved] && moving.contains(&false), "{moving:?}");
    let warm = pipeline::optimize(&after, &settings, Some(&cold.positions), |_| {}).unwrap();
    assert_eq!(warm.admm_iterations(), 0, "the refinement alone re-planned");
    assert!(secure(&after, &warm, &settings), "the warm plan is secure");
    let n = after.steps + 1;
    let trajectory = |x: &[coplan::geometry::Vec3], a: usize| x[a * n..(a + 1) * n].to_vec();
    let partners: Vec<usize> = after
        .schedule
        .iter()
        .filter(|c| c.agents.contains(&moved))
        .flat_map(|c| c.agents)
        .collect();
    let mut unchanged = 0;
    for a in 0..after.agents.len() {
        let same = trajectory(&warm.positions, a) == trajectory(&cold.positions, a);
        if a == moved {
            assert!(!same, "the agent whose goal moved was re-planned");
        } else if !partners.contains(&a) {
            assert!(
                same,
                "agent {a} shares no window with agent {moved} and kept its plan"
            );
            unchanged += 1;
        }
    }
    assert!(unchanged > 0, "some agent is outside the change");
}

/// A secure plan, taken as the warm start of its own scenario, needs no agent moved: the
/// window steps the warm start picks (`coplan::solve::refine::warm_choices`) clear every interval
/// the plan's own steps cleared. Over generated scenarios of every family.
#[test]
fn a_secure_plan_restarted_on_its_own_scenario_moves_nobody() {
    use coplan::generate::{generate, Family};
    let mut checked = 0;
    for family in Family::ALL {
        for seed in 0..3 {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let settings = Settings::for_scenario(&s);
            let cold = pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
            if !secure(&s, &cold, &settings) || !settings.admm.reachability {
                continue;
            }
            let moving = pipeline::agents_to_replan(&s, &settings, &cold.positions);
            let moved: Vec<usize> = (0..s.agents.len()).filter(|&a| moving[a]).collect();
            assert!(
                moved.is_empty(),
                "{family:?} {seed}: agents {moved:?} would move"
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} secure plans checked");
}

/// A plan that meets every constraint of the scenario with the same starts and goals is kept as
/// it is: re-planning it changes nothing and runs no round.
#[test]
fn an_unbroken_plan_is_kept_as_it_is() {
    let s = load("warehouse_waypoints.toml", |t| t);
    let settings = Settings::for_scenario(&s);
    let cold = pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    assert!(secure(&s, &cold, &settings));
    let again = pipeline::optimize(&s, &settings, Some(&cold.positions), |_| {}).unwrap();
    assert_eq!(again.positions, cold.positions);
    assert_eq!((again.admm_iterations(), again.refine_rounds), (0, 0));
    assert!(again.max_violation <= settings.admm.tolerance);
    assert!(secure(&s, &again, &settings));
}
