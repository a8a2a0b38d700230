//! Plan the paper scenario from the library and print each reachability interval's margin.
//! `cargo run --release --example plan_paper`

use coplan::scenario::Scenario;
use coplan::solve::Settings;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let scenario = Scenario::from_file(&path)?;
    let settings = Settings::for_scenario(&scenario);
    let solution = coplan::pipeline::optimize(&scenario, &settings, None, |_| {})?;
    let (plan, report) = coplan::pipeline::plan_file(&scenario, &solution, &settings, 1e-4);
    println!(
        "status {:?}, {} ADMM iterations, verdict {}",
        solution.status,
        solution.admm_iterations(),
        plan.solver
            .as_ref()
            .map(|s| s.verdict.as_str())
            .unwrap_or("?")
    );
    for i in &report.intervals {
        println!(
            "{} steps {:>2}-{:>2}: free-space margin {:+.3} m",
            scenario.agents[i.agent].name, i.from_step, i.to_step, i.focal_margin
        );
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
