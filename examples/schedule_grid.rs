//! The grid co-observation schedule planner alone: a scenario without `[[schedule]]`, the
//! shortest secure arrival on its grid, and the co-observations it relies on.
//! `cargo run --release --example schedule_grid`

use coplan::scenario::Scenario;
use coplan::schedule::{plan_schedule, PlannerOptions, ScheduleOutcome};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    let scenario = Scenario::from_file(&path)?;
    match plan_schedule(&scenario, &PlannerOptions::default())? {
        ScheduleOutcome::Found(plan) => {
            println!(
                "secure schedule on the {} x {} grid: all at their goals by tick {} of {} (ticks {:?} proven infeasible) in {:.3} s",
                plan.grid.nx, plan.grid.ny, plan.arrival, plan.grid.ticks, plan.infeasible, plan.seconds
            );
            let st = plan.statistics;
            println!(
                "  {} SAT calls ({} counterexample rounds), {} variables, {} clauses, {} cut clauses",
                st.sat_calls, st.cut_rounds, st.variables, st.clauses, st.cut_clauses
            );
            for o in &plan.co_observations {
                let [a, b] = o.agents;
                println!(
                    "  {} and {} meet at t = {} s",
                    scenario.agents[a].name,
                    scenario.agents[b].name,
                    plan.time(o.tick)
                );
            }
            Ok(())
        }
        ScheduleOutcome::Infeasible(why) => Err(format!(
            "no secure schedule, arrival ticks {:?} refuted",
            why.infeasible
        )
        .into()),
        // only with `PlannerOptions::time_limit`
        ScheduleOutcome::Stopped(stop) => {
            Err(format!("stopped after {:.3} s without an answer", stop.seconds).into())
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn runs() {
        super::main().unwrap();
    }
}
