//! Verify trajectories that another planner produced: a plan file is only `agents` with
//! `trajectory` points; coplan derives the observations from the scenario and searches for
//! attacks. Here the "other planner" is the generator's planted plan of a `lanes` scenario.
//! `cargo run --release --example verify_plan`

use coplan::generate::{generate, Family};
use coplan::plan::PlanFile;
use coplan::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let generated = generate(Family::Lanes, 7);
    let scenario = Scenario::from_str(&generated.toml, "lanes7.toml", false)?;
    // a plan file as any planner can write it: trajectories only
    let text = generated.planted_plan_json(scenario.dt);
    let plan = PlanFile::parse(&text, "planted.json", &scenario)?;
    let report = coplan::verify::audit(&scenario, &plan, 1e-4);
    println!(
        "{} intervals, constraints ok: {}, secure: {}, worst margin {:.3} m, {} attack(s) in free space ({} in the other models)",
        report.intervals.len(),
        report.constraints_ok(),
        report.secure(),
        report.worst_margin(),
        report
            .attacks
            .iter()
            .filter(|a| a.model == coplan::verify::attack::Model::Free)
            .count(),
        report
            .attacks
            .iter()
            .filter(|a| a.model != coplan::verify::attack::Model::Free)
            .count()
    );
    if !(report.constraints_ok() && report.secure()) {
        return Err("the planted plan should verify".into());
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
