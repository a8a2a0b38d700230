//! A simulated attack caught by the runtime monitor: the fleet follows the paper plan and
//! reports its observations (`coplan export --reports`), except that r1, taken over right after
//! its first meeting, leaves for the nearest forbidden zone, skips its next meeting, and is seen
//! again only later. The monitor raises the missed-observation alarm at the end of the skipped
//! window and the reachability alarm at the next sighting.
//! `cargo run --release --example monitor_attack`

use coplan::monitor::{alarm_line, check_header, honest_reports, parse_sighting, Monitor};
use coplan::plan::PlanFile;
use coplan::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::from_file(&root.join("scenarios/paper.toml"))?;
    let plan = PlanFile::load(&root.join("docs/paper-plan.json"), &scenario)?;
    let honest = honest_reports(&scenario, &plan);
    // the attacked stream: r1's sightings after its first one are dropped, and it is seen
    // again at the goal, having been away
    let mut first_seen = false;
    let mut rows = Vec::new();
    for line in honest.lines().skip(1) {
        let seen_r1 = line.split(',').nth(2) == Some("r1");
        if seen_r1 && first_seen && !line.contains(",base,") {
            continue;
        }
        first_seen |= seen_r1;
        rows.push(line);
    }
    let mut monitor = Monitor::new(&scenario, Some(&plan.trajectories), None);
    check_header(honest.lines().next().unwrap_or(""), &scenario)?;
    let mut alarms = 0;
    for (i, row) in rows.iter().enumerate() {
        let sighting = parse_sighting(row, i + 2, &scenario)?;
        for alarm in monitor.report(&sighting)? {
            println!("{}", alarm_line(&scenario, &alarm));
            alarms += 1;
        }
    }
    let (confirmed, scheduled, _) = monitor.summary();
    println!("{confirmed} of {scheduled} scheduled observations confirmed, {alarms} alarm(s)");
    assert!(alarms > 0, "the attack is caught");
    Ok(())
}
