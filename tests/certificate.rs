//! The refinement's optimality certificate (`solve::refine`, "The certificate"): when the timed
//! initial guess is certified, the optimizer skips ADMM and the refinement, so the claim must
//! hold: no other run may find a lower objective. Checked against ADMM and the refinement from
//! the plain routes (a different start, free to choose other window steps) on generated
//! scenarios, where the certificate fires on some and not on others.

use coplan::generate::corpus;
use coplan::pipeline::optimize;
use coplan::scenario::{ObjectiveKind, Scenario};
use coplan::solve::choices::balanced_choices;
use coplan::solve::guess;
use coplan::solve::problem::Problem;
use coplan::solve::{PlanStatus, Settings};

/// The generated scenarios with the length objective, each as the optimizer solves it: whole,
/// or team by team when it splits into independent teams.
fn length_problems(seeds: usize) -> Vec<(coplan::generate::Generated, Scenario)> {
    let mut out = Vec::new();
    for g in corpus(seeds) {
        let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
        if s.objective.kind != ObjectiveKind::Length {
            continue;
        }
        let objective = coplan::objective::for_scenario(&s);
        match coplan::solve::teams::independent_teams(&s, objective.as_ref()) {
            Some(teams) => out.extend(
                teams
                    .iter()
                    .map(|t| (g.clone(), coplan::solve::teams::team_scenario(&s, t))),
            ),
            None => out.push((g, s)),
        }
    }
    out
}

#[test]
fn a_certified_plan_is_not_beaten_by_another_start() {
    let (mut certified, mut not_certified) = (0, 0);
    for (g, s) in length_problems(8) {
        let objective = coplan::objective::for_scenario(&s);
        let problem = Problem::new(&s);
        let ch = balanced_choices(&s);
        let start = guess::meeting_guess(&problem, &ch);
        let timed = guess::timed_initial_guess(&problem, &start, &ch, objective.as_ref());
        let refined = match timed {
            guess::TimedGuess::Refined(r) if r.certified => r,
            _ => {
                not_certified += 1;
                continue;
            }
        };
        certified += 1;
        // the whole optimizer takes the certified guess as its plan
        let settings = Settings::for_scenario(&s);
        let plan = optimize(&s, &settings, None, |_| {}).unwrap();
        assert_eq!(plan.status, PlanStatus::Converged);
        assert!((plan.objective - refined.objective).abs() <= 1e-9 * refined.objective.max(1.0));
        // ADMM and the refinement from the plain routes, free to choose other window steps
        let mut other = settings.clone();
        other.timed_initial_guess = false;
        let rival = optimize(&s, &other, None, |_| {}).unwrap();
        if rival.status != PlanStatus::Converged {
            continue;
        }
        assert!(
            refined.objective <= rival.objective * (1.0 + 1e-6) + 1e-9,
            "{}-{}: certified objective {} but the routes' start found {}",
            g.family.name(),
            g.seed,
            refined.objective,
            rival.objective
        );
    }
    eprintln!("{certified} certified, {not_certified} not");
    assert!(
        certified >= 3,
        "the certificate fired on {certified} scenarios only"
    );
    assert!(
        not_certified >= 3,
        "the certificate fired on all but {not_certified}"
    );
}

#[test]
fn exploration_is_never_certified() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = Scenario::from_file(&path).unwrap();
    assert_eq!(s.objective.kind, ObjectiveKind::Exploration);
    let plan = optimize(&s, &Settings::for_scenario(&s), None, |_| {}).unwrap();
    assert!(plan.admm.is_some(), "the paper scenario skipped ADMM");
}
