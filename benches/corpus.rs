//! The robustness benchmark (issue 9): every family of generated scenarios with planted
//! solutions, both formulations, judged by the independent verifier.
//!
//! `cargo bench --bench corpus` runs 34 seeds per family (306 scenarios) in both formulations
//! and prints the per-family table of `BENCHMARKS.md`. `COPLAN_CORPUS_SEEDS=N` changes the seeds
//! per family, `COPLAN_CORPUS_FORMULATIONS=focal` runs one formulation,
//! `COPLAN_CORPUS_FAMILIES=walls,passage` some families, `COPLAN_CORPUS_FAILURES=1` lists every
//! failure with its reason, `COPLAN_CORPUS_CASES=path.tsv` writes one line per case (family,
//! seed, formulation, secure, objective / planted, iterations, seconds) to compare two builds.

#[path = "common/corpus.rs"]
#[allow(dead_code)] // each includer uses its part
mod corpus;
use coplan::generate::corpus;
use coplan::scenario::Formulation;
use corpus::{planted_is_secure, run_case_screened, table};

fn main() {
    let seeds: usize = std::env::var("COPLAN_CORPUS_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(34);
    let formulations: Vec<Formulation> =
        match std::env::var("COPLAN_CORPUS_FORMULATIONS").as_deref() {
            Ok("focal") => vec![Formulation::Focal],
            Ok("paper") => vec![Formulation::Paper],
            _ => vec![Formulation::Focal, Formulation::Paper],
        };
    let show_failures = std::env::var("COPLAN_CORPUS_FAILURES").is_ok();
    let screening: Option<f64> = std::env::var("COPLAN_CORPUS_SCREENING")
        .ok()
        .and_then(|v| v.parse().ok());
    let families: Option<Vec<String>> = std::env::var("COPLAN_CORPUS_FAMILIES")
        .ok()
        .map(|v| v.split(',').map(str::to_string).collect());
    let cases: Vec<_> = corpus(seeds)
        .into_iter()
        .filter(|g| {
            families
                .as_ref()
                .is_none_or(|f| f.iter().any(|n| n == g.family.name()))
        })
        .collect();
    let bad_planted = cases
        .iter()
        .filter(|g| !matches!(planted_is_secure(g), Ok(true)))
        .count();
    eprintln!(
        "{} generated scenarios; planted plans the verifier rejects: {bad_planted}",
        cases.len()
    );
    let mut results = Vec::new();
    for &f in &formulations {
        for (i, g) in cases.iter().enumerate() {
            let r = run_case_screened(g, f, screening);
            if show_failures && !r.success {
                eprintln!(
                    "FAIL {:?} {}-{} ({} agent-steps, {:.2} s): {}",
                    f,
                    g.family.name(),
                    g.seed,
                    r.size,
                    r.seconds,
                    r.failure
                );
            }
            if show_failures
                && r.success
                && r.objective_ratio.partial_cmp(&1.0) != Some(std::cmp::Ordering::Less)
                && r.objective_ratio != 1.0
            {
                eprintln!(
                    "WORSE {:?} {}-{}: objective {:.4} x the planted plan's",
                    f,
                    g.family.name(),
                    g.seed,
                    r.objective_ratio
                );
            }
            if (i + 1) % 50 == 0 {
                eprintln!("{:?}: {}/{}", f, i + 1, cases.len());
            }
            results.push(r);
        }
    }
    if let Ok(path) = std::env::var("COPLAN_CORPUS_CASES") {
        let lines: String = results
            .iter()
            .map(|r| {
                format!(
                    "{}\t{}\t{:?}\t{}\t{:.9}\t{}\t{:.3}\n",
                    r.family.name(),
                    r.seed,
                    r.formulation,
                    r.success,
                    r.objective_ratio,
                    r.iterations,
                    r.seconds
                )
            })
            .collect();
        if let Err(e) = std::fs::write(&path, lines) {
            eprintln!("cannot write {path}: {e}");
        }
    }
    println!("{}", table(&results));
}
