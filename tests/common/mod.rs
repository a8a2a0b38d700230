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
    without_timings(&std::fs::read_to_string(out).unwrap())
}

/// A plan file's text without its timings (`solver.seconds` and `solver.phase_seconds`), to
/// compare two runs.
pub fn without_timings(text: &str) -> String {
    let mut plan: serde_json::Value = serde_json::from_str(text).expect("a plan file");
    if let Some(solver) = plan.get_mut("solver").and_then(|s| s.as_object_mut()) {
        solver.remove("seconds");
        solver.remove("phase_seconds");
    }
    serde_json::to_string_pretty(&plan).expect("serializes")
}

/// A scratch path for this test process: `<temp>/coplan-tests/<pid>/<prefix>-<name>` (its
/// folder created). On the first call the folders of test processes that have ended are
/// removed (on Linux, where `/proc/<pid>` tells), so that test runs do not pile files up in the
/// temporary folder.
pub fn scratch_path(prefix: &str, name: &str) -> std::path::PathBuf {
    static CLEANED: std::sync::Once = std::sync::Once::new();
    let root = std::env::temp_dir().join("coplan-tests");
    CLEANED.call_once(|| remove_ended(&root));
    let dir = root.join(std::process::id().to_string());
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir.join(format!("{prefix}-{name}"))
}

/// Removes the scratch folders of ended processes under `root`.
fn remove_ended(root: &Path) {
    if !cfg!(target_os = "linux") {
        return;
    }
    for entry in std::fs::read_dir(root).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        let ended = name
            .parse::<u32>()
            .is_ok_and(|pid| pid != std::process::id() && !Path::new("/proc").join(&name).exists());
        if ended {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}
