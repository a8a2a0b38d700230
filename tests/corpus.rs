//! The regression subset of the robustness benchmark (issue 9): generated scenarios with
//! planted solutions, every family, both formulations. `cargo bench --bench corpus` runs the
//! full corpus (306 scenarios) and prints the table of BENCHMARKS.md.

#[path = "../benches/common/corpus.rs"]
#[allow(dead_code)] // each includer uses its part
mod corpus;
use coplan::generate::{generate, Family, Generated};
use coplan::scenario::{Formulation, Scenario};
use corpus::{planted_is_secure, run_case, CaseResult};

/// Five seeds per family (45 scenarios), disjoint from the benchmark's seeds 0..34.
fn subset() -> Vec<Generated> {
    Family::ALL
        .iter()
        .flat_map(|&f| (100..105).map(move |seed| generate(f, seed)))
        .collect()
}

#[test]
fn every_generated_scenario_loads_and_its_planted_plan_is_secure() {
    for g in subset() {
        let s = Scenario::from_str(&g.toml, "generated", false)
            .unwrap_or_else(|e| panic!("{}-{}: {e}", g.family.name(), g.seed));
        assert_eq!(g.planted.len(), s.agents.len());
        assert!(
            planted_is_secure(&g).unwrap(),
            "{}-{}: the planted plan fails the verifier",
            g.family.name(),
            g.seed
        );
    }
}

#[test]
fn the_generator_is_deterministic_and_the_seed_matters() {
    let a = generate(Family::Lanes, 7);
    assert_eq!(a.toml, generate(Family::Lanes, 7).toml);
    assert_ne!(a.toml, generate(Family::Lanes, 8).toml);
}

fn check(results: &[CaseResult], min_success: usize) {
    let failures: Vec<String> = results
        .iter()
        .filter(|r| !r.success)
        .map(|r| format!("{}-{}: {}", r.family.name(), r.seed, r.failure))
        .collect();
    assert!(
        results.len() - failures.len() >= min_success,
        "{} of {} secure; failures:\n{}",
        results.len() - failures.len(),
        results.len(),
        failures.join("\n")
    );
    for r in results.iter().filter(|r| r.success) {
        // never worse than the planted plan for the length objective (exploration has no
        // such bound: the planted plan is not built to explore)
        if r.family != Family::Exploration {
            assert!(
                r.objective_ratio <= 1.0 + 1e-6,
                "{}-{}: objective {} x the planted plan's",
                r.family.name(),
                r.seed,
                r.objective_ratio
            );
        }
    }
}

#[test]
fn the_focal_formulation_plans_the_subset_secure() {
    let results: Vec<CaseResult> = subset()
        .iter()
        .map(|g| run_case(g, Formulation::Focal))
        .collect();
    check(&results, results.len());
}

#[test]
fn the_paper_formulation_plans_the_subset_secure() {
    let results: Vec<CaseResult> = subset()
        .iter()
        .map(|g| run_case(g, Formulation::Paper))
        .collect();
    check(&results, results.len() - 2);
}
