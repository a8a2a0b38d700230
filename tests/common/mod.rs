//! Helpers shared by the integration tests (each test crate uses some of them).
#![allow(dead_code)]

use coplan::plan::PlanFile;
use coplan::scenario::Scenario;
use coplan::solve::{Outcome, Settings};
use std::path::Path;

/// Whether the independent verifier accepts `sol`'s plan file as written: every constraint met
/// and no attack.
pub fn secure(s: &Scenario, sol: &Outcome, settings: &Settings) -> bool {
    let (file, _) = coplan::pipeline::plan_file(s, sol, settings, 1e-4);
    let loaded = PlanFile::parse(&file.to_json(), "plan.json", s).unwrap();
    let report = coplan::verify::audit(s, &loaded, 1e-4);
    report.constraints_ok() && report.secure()
}

/// `coplan plan SCENARIO -o OUT --quiet` with `RAYON_NUM_THREADS=threads`, which must exit 0;
/// the plan file without its `seconds` lines (the only part that may differ between runs).
pub fn plan_with_threads(scenario: &Path, out: &Path, threads: &str) -> String {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .env("RAYON_NUM_THREADS", threads)
        .args(["plan", scenario.to_str().unwrap(), "-o"])
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{scenario:?}, {threads} threads");
    std::fs::read_to_string(out)
        .unwrap()
        .lines()
        .filter(|l| !l.contains("\"seconds\""))
        .collect::<Vec<_>>()
        .join("\n")
}
