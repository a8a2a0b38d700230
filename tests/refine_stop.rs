//! The refinement gives up on a structure it cannot meet: from a point that breaks a
//! constraint no step can mend under the window steps it keeps fixed, it stops after a few
//! rounds in which the model promises nothing, instead of running to its round limit.

use coplan::objective::for_scenario;
use coplan::scenario::Scenario;
use coplan::solve::choices::balanced_choices;
use coplan::solve::guess::initial_guess;
use coplan::solve::problem::Problem;
use coplan::solve::refine::{refine, RefineSettings};

/// A waypoint 6 m off an agent's straight route with a one-step window 2 s in, at 1 m/s: no
/// trajectory reaches it (6 m in 2 s would need 3 m/s), whatever the trust region.
const UNREACHABLE: &str = r#"
name = "unreachable-waypoint"
[time]
horizon = 20.0
steps = 40
[motion]
vmax = 1.0
[sensing]
observation_radius = 1.0
[world]
boundary = [[-10, -10], [30, -10], [30, 10], [-10, 10]]
[[agents]]
name = "a"
start = [0, 0]
goal = [10, 0]
[[waypoints]]
agent = "a"
position = [0.0, 6.0]
window = [2.0, 2.0]
radius = 0.1
[objective]
kind = "length"
"#;

#[test]
fn an_unmeetable_structure_stops_the_refinement_early() {
    let s = Scenario::from_str(UNREACHABLE, "unreachable.toml", false).unwrap();
    let problem = Problem::new(&s);
    let objective = for_scenario(&s);
    let x = initial_guess(&problem);
    let ch = balanced_choices(&s);
    let settings = RefineSettings::for_objective(objective.as_ref());
    let r = refine(&problem, objective.as_ref(), &x, &ch, &settings).unwrap();
    // the waypoint stays at least 6 − 2·1 − 0.1 m away
    assert!(r.max_slack > 3.0, "violation {}", r.max_slack);
    assert!(!r.certified);
    assert!(
        r.rounds < settings.max_rounds / 2,
        "{} rounds of {}",
        r.rounds,
        settings.max_rounds
    );
}
