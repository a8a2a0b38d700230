//! The runtime monitor on arbitrary report streams against the paper scenario and its plan:
//! every line is a row error (with its line number) or a sighting, never a panic; a sighting
//! earlier than the last is refused; every alarm is at a finite time no later than the latest
//! sighting (or the end given), names an agent of the scenario, and gives one earliest-reach
//! time per forbidden zone.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::monitor::{check_header, parse_sighting, Monitor, ReportError};
use coplan::plan::{LoadedPlan, PlanFile};
use coplan::scenario::Scenario;
use std::sync::OnceLock;

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// The paper scenario and its bundled plan, loaded once.
fn paper() -> &'static (Scenario, LoadedPlan) {
    static PAPER: OnceLock<(Scenario, LoadedPlan)> = OnceLock::new();
    PAPER.get_or_init(|| {
        let text = include_str!("../../scenarios/paper.toml");
        let s = Scenario::from_str(text, "paper.toml", false).expect("the paper scenario");
        let plan_text = include_str!("../../docs/paper-plan.json");
        let plan = PlanFile::parse(plan_text, "paper-plan.json", &s).expect("its plan");
        (s, plan)
    })
}

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (s, plan) = paper();
    let mut m = Monitor::new(s, Some(&plan.trajectories), Some(0.5));
    let mut lines = text.lines();
    if let Some(header) = lines.next() {
        let _ = check_header(header, s);
    }
    let mut latest = 0.0f64;
    let check_alarms = |alarms: &[coplan::monitor::Alarm], until: f64| {
        for a in alarms {
            assert!(
                a.t.is_finite() && a.t <= until + 1e-6,
                "alarm at {} after {until}",
                a.t
            );
            assert!(a.agent < s.agents.len());
            assert_eq!(a.earliest_reach.len(), s.forbidden.len());
            assert!(!coplan::monitor::alarm_line(s, a).contains('\n'));
        }
    };
    for (i, line) in lines.enumerate().take(10_000) {
        match parse_sighting(line, i + 2, s) {
            Err(ReportError::Row { line: l, .. }) => assert_eq!(l, i + 2),
            Err(e) => panic!("a row error expected: {e}"),
            Ok(sighting) => match m.report(&sighting) {
                Ok(alarms) => {
                    latest = latest.max(sighting.t);
                    check_alarms(&alarms, latest);
                }
                Err(ReportError::OutOfOrder { t, after }) => assert!(t < after),
                Err(e) => panic!("{e}"),
            },
        }
    }
    let end = latest.max(s.steps as f64 * s.dt);
    check_alarms(&m.finish(end), end);
}
