//! Re-planning from an earlier plan (`coplan plan --init`, `pipeline::optimize` with `init`):
//! after a small change the refinement alone, started from the old plan, gives a secure plan
//! (no ADMM iteration); from a poor initial plan it falls back to ADMM and is still secure.

use coplan::admm::Settings;
use coplan::pipeline;
use coplan::plan::PlanFile;
use coplan::scenario::Scenario;

fn load(name: &str, edit: impl Fn(String) -> String) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let text = edit(std::fs::read_to_string(&path).unwrap());
    Scenario::from_str(&text, name, false).unwrap()
}

fn secure(s: &Scenario, sol: &coplan::admm::Solution, settings: &Settings) -> bool {
    let (file, _) = pipeline::plan_file(s, sol, settings, 1e-4);
    // the independent verifier, on the plan as written
    let loaded = PlanFile::parse(&file.to_json(), "plan.json", s).unwrap();
    let report = coplan::verify::audit(s, &loaded, 1e-4);
    report.constraints_ok() && report.secure()
}

#[test]
fn a_moved_goal_is_replanned_from_the_old_plan_without_admm() {
    let before = load("warehouse_waypoints.toml", |t| t);
    let settings = Settings::for_scenario(&before);
    let cold = pipeline::optimize(&before, &settings, None, |_| {}).unwrap();
    assert!(secure(&before, &cold, &settings));
    assert!(cold.iterations > 0);
    let after = load("warehouse_waypoints.toml", |t| {
        t.replacen("goal = [5.5, 7.0]", "goal = [5.0, 6.5]", 1)
    });
    assert_ne!(before.agents[1].goal, after.agents[1].goal, "the edit took");
    let warm = pipeline::optimize(&after, &settings, Some(&cold.positions), |_| {}).unwrap();
    assert_eq!(warm.iterations, 0, "the refinement alone re-planned");
    assert!(secure(&after, &warm, &settings), "the warm plan is secure");
    let n = after.steps + 1;
    assert_eq!(warm.positions[n + after.steps], after.agents[1].goal);
}

#[test]
fn a_poor_initial_plan_falls_back_to_admm() {
    let s = load("paper.toml", |t| t);
    let mut settings = Settings::for_scenario(&s);
    // every agent parked at its start: far from secure and from the goals
    let n = s.steps + 1;
    let parked: Vec<_> = s
        .agents
        .iter()
        .flat_map(|a| std::iter::repeat_n(a.start, n))
        .collect();
    let sol = pipeline::optimize(&s, &settings, Some(&parked), |_| {}).unwrap();
    assert!(
        sol.iterations > 0,
        "the warm refinement fell short, ADMM ran"
    );
    assert!(secure(&s, &sol, &settings));
    // and without the warm path, ADMM from the same start is secure too
    settings.warm_refine = false;
    let admm = pipeline::optimize(&s, &settings, Some(&parked), |_| {}).unwrap();
    assert!(admm.iterations > 0 && secure(&s, &admm, &settings));
}
