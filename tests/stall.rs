//! No phase waits out a stall (issue 47): on a scenario that no plan can meet (a waypoint
//! twice as far as the agent can go in its window), ADMM, polishing and the refinement each
//! stop from their own lack of progress, long before their iteration limits, and the plan
//! says which phase stopped why.

use coplan::scenario::Scenario;
use coplan::solve::Settings;

const UNREACHABLE: &str = r#"
name = "unreachable-waypoint"
[time]
horizon = 10.0
steps = 40
[motion]
vmax = 1.0
[sensing]
observation_radius = 1.0
[world]
boundary = [[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]]
[[agents]]
name = "r0"
start = [1.0, 1.0]
goal = [5.0, 1.0]
[[waypoints]]
agent = "r0"
position = [15.0, 1.0]
radius = 0.5
window = [4.0, 6.0]
"#;

#[test]
fn every_phase_of_an_infeasible_run_stops_from_its_own_progress() {
    let s = Scenario::from_str(UNREACHABLE, "unreachable.toml", false).unwrap();
    let settings = Settings::for_scenario(&s);
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    assert!(!sol.converged());
    let admm = settings.admm;
    let phases = &sol.phases;
    // both starts: ADMM, polishing, refinement
    assert_eq!(phases.len(), 6, "{phases:?}");
    for p in phases {
        assert!(
            p.reason == "stalled" || p.reason == "no_step",
            "{p:?} did not stop from its progress"
        );
        match p.phase {
            // within a few windows after the choices lock, not at the 2,000-iteration limit
            "admm" => assert!(p.count <= admm.lock_after + 4 * admm.stall_window, "{p:?}"),
            "refinement" => assert!(p.count <= 2 * coplan::solve::refine::STALL_ROUNDS, "{p:?}"),
            "polish" => {}
            other => panic!("unknown phase {other}"),
        }
        if p.phase != "refinement" {
            // the kinds that keep the violation up: the waypoint and the speed it needs
            let kinds: Vec<&str> = p.kinds.iter().map(|k| k.0).collect();
            assert!(kinds.contains(&"waypoints"), "{p:?}");
        }
    }
    // polishing ends within a few of its windows, not at its 300-iteration limit
    for pair in phases.windows(2) {
        if pair[1].phase == "polish" {
            let polish = pair[1].count - pair[0].count;
            assert!(polish <= 4 * admm.polish_window, "{pair:?}");
        }
    }
}

/// The solver block lists every attempt of `coplan plan`'s chain, the plans not kept included:
/// the optimizer's starts, then each smaller-margin retry, in order.
#[test]
fn the_solver_block_keeps_the_phases_of_every_attempt_of_the_chain() {
    let mut s = Scenario::from_str(UNREACHABLE, "unreachable.toml", false).unwrap();
    let settings = Settings::for_scenario(&s);
    let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
    assert!(!planned.secure());
    let block = planned.file.solver.as_ref().unwrap();
    let attempts: Vec<&str> = block.phases.iter().map(|p| p.attempt.as_str()).collect();
    assert_eq!(attempts.first(), Some(&"optimizer"), "{attempts:?}");
    let margins: Vec<&&str> = attempts
        .iter()
        .filter(|a| a.starts_with("margin "))
        .collect();
    assert!(!margins.is_empty(), "{attempts:?}");
    // in the chain's order: no optimizer entry after a retry's
    let first_retry = attempts
        .iter()
        .position(|a| a.starts_with("margin "))
        .unwrap();
    assert!(attempts[first_retry..].iter().all(|a| *a != "optimizer"));
}
