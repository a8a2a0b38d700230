//! `[motion] separation`: robots that must pass each other keep apart in the plan, the verifier
//! measures the closest approach along the segments (and fails a plan that comes closer), and
//! the loader refuses ends that are already too close.

use coplan::pipeline;
use coplan::plan::PlanFile;
use coplan::scenario::Scenario;
use coplan::solve::Settings;

/// Two robots swap ends along one line (the straight plan drives them through each other), a
/// third crosses their path, all with `separation` between every two.
fn crossing(separation: f64) -> String {
    format!(
        r#"
name = "crossing"
[time]
horizon = 20
steps = 40
[motion]
vmax = 1.0
separation = {separation}
[sensing]
observation_radius = 2.0
[world]
boundary = [[0, 0], [10, 0], [10, 10], [0, 10]]
[[world.forbidden]]
name = "vault"
polygon = [[4.8, 9.0], [5.2, 9.0], [5.2, 9.4], [4.8, 9.4]]
[[agents]]
name = "a"
start = [1, 5]
goal = [9, 5]
[[agents]]
name = "b"
start = [9, 5]
goal = [1, 5]
[[agents]]
name = "c"
start = [5, 1]
goal = [5, 8]
"#
    )
}

fn separation_margin(s: &Scenario, json: &str) -> f64 {
    let plan = PlanFile::parse(json, "plan.json", s).unwrap();
    let report = coplan::verify::audit(s, &plan, 1e-4);
    report
        .checks
        .iter()
        .filter(|c| c.kind == "separation")
        .map(|c| c.margin)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn robots_that_swap_ends_keep_apart() {
    let s = Scenario::from_str(&crossing(0.8), "crossing.toml", false).unwrap();
    assert_eq!(s.separation, 0.8);
    let settings = Settings::for_scenario(&s);
    let sol = pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    let (file, report) = pipeline::plan_file(&s, &sol, &settings, 1e-4);
    assert!(
        report.constraints_ok(),
        "{:?}",
        report.failures().collect::<Vec<_>>()
    );
    let json = file.to_json();
    let margin = separation_margin(&s, &json);
    assert!(margin >= -1e-4, "closest approach short by {margin}");
    // 3 pairs, one check each
    assert_eq!(
        report
            .checks
            .iter()
            .filter(|c| c.kind == "separation")
            .count(),
        3
    );
    // the same plan against a wider separation fails: the check can fail
    let wider = Scenario::from_str(&crossing(2.5), "wider.toml", false).unwrap();
    assert!(separation_margin(&wider, &json) < -0.1);
    // and the straight plan (a and b meet head-on) fails the original one
    let n = s.steps + 1;
    let straight: Vec<Vec<[f64; 2]>> = s
        .agents
        .iter()
        .map(|a| {
            (0..n)
                .map(|j| {
                    let p = a.start + (a.goal - a.start) * (j as f64 / s.steps as f64);
                    [p.x, p.y]
                })
                .collect()
        })
        .collect();
    let names: Vec<String> = s.agents.iter().map(|a| format!("\"{}\"", a.name)).collect();
    let agents: Vec<String> = names
        .iter()
        .zip(&straight)
        .map(|(name, t)| {
            format!(
                "{{\"name\": {name}, \"trajectory\": {}}}",
                serde_json::to_string(t).unwrap()
            )
        })
        .collect();
    let json = format!("{{\"format\": \"coplan-plan/1\", \"scenario\": \"crossing\", \"dt\": {}, \"agents\": [{}]}}", s.dt, agents.join(","));
    assert!(
        separation_margin(&s, &json) < -0.7,
        "head-on: the closest approach is 0"
    );
}

#[test]
fn ends_closer_than_the_separation_are_refused() {
    let text = crossing(0.8).replace("goal = [5, 8]", "goal = [8.6, 5]");
    let e = Scenario::from_str(&text, "close.toml", false).unwrap_err();
    assert_eq!(e.field, "agents[2].goal");
    assert!(
        e.message.contains("closer than motion.separation"),
        "{}",
        e.message
    );
    let negative = crossing(-1.0);
    let e = Scenario::from_str(&negative, "neg.toml", false).unwrap_err();
    assert_eq!(e.field, "motion.separation");
}

#[test]
fn a_separation_that_rules_out_co_observation_is_warned_about() {
    let text = crossing(2.0) + "[[schedule]]\nagents = [\"a\", \"c\"]\nwindow = [8, 12]\n";
    let s = Scenario::from_str(&text, "wide.toml", false).unwrap();
    let w = s.warnings();
    assert!(w.iter().any(|w| w.contains("motion.separation")), "{w:?}");
    let s = Scenario::from_str(
        &(crossing(1.0) + "[[schedule]]\nagents = [\"a\", \"c\"]\nwindow = [8, 12]\n"),
        "ok.toml",
        false,
    )
    .unwrap();
    assert!(s.warnings().iter().all(|w| !w.contains("separation")));
}
