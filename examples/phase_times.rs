//! Plan a scenario from the library and print where the optimizer's time went, phase by phase.
//! `cargo run --release --example phase_times -- scenarios/paper.toml`

use coplan::scenario::Scenario;
use coplan::solve::Settings;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml"));
    let scenario = Scenario::from_file(&path)?;
    let settings = Settings::for_scenario(&scenario);
    let t = std::time::Instant::now();
    let outcome = coplan::pipeline::optimize(&scenario, &settings, None, |_| {})?;
    let wall = t.elapsed().as_secs_f64();
    let p = &outcome.times;
    println!(
        "{}: {} ({} ADMM iterations, {} SOCP rounds), {:.1} ms",
        scenario.name,
        outcome.status.as_str(),
        outcome.admm_iterations(),
        outcome.refine_rounds,
        wall * 1e3
    );
    for (phase, s) in [
        ("initial guess", p.initial_guess),
        ("ADMM setup", p.setup),
        ("ADMM evaluation", p.evaluation),
        ("ADMM assembly", p.assembly),
        ("ADMM factorization", p.factorization),
        ("ADMM solve", p.solve),
        ("ADMM projection", p.projection),
        ("ADMM objective", p.objective),
        ("ADMM bookkeeping", p.bookkeeping()),
        ("refinement", p.refinement),
        ("other starts", p.other_starts),
    ] {
        println!("  {phase:<20} {:>9.2} ms", s * 1e3);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn runs() {
        super::main().unwrap();
    }
}
