//! The shapes benchmark (issue 47): fleets of shapes written outside the repository, each with
//! the witness plan it was built around, planned end to end as `coplan plan` plans them.
//!
//! `cargo bench --bench shapes` runs every scenario of `benches/shapes/` (each in its own
//! process, so that its peak memory is its own) and prints one tab-separated line per file:
//! the witness's verdict from the independent verifier (every file must be feasible: its
//! witness meets every constraint and is secure), then coplan's verdict, status, objective,
//! wall and CPU seconds, peak memory, ADMM iterations, refinement rounds, and how each phase
//! of each start ended (`solver.phases`). `COPLAN_SHAPES=rings-10x80,lanes-tight-30x160` runs
//! some files only; `COPLAN_SHAPES_TIMEOUT=S` (default 600) kills a case after `S` seconds.
//!
//! The files: `rings-*` (robots on counter-rotating rings round a forbidden depot, partners that
//! change every window), `swarm3d-*` (drones between towers under a ceiling, chained meetings),
//! `lanes-tight-30x160` (lanes 1.5 m apart), `aisles-100x400` (warehouse aisles between racks).

#[path = "common/cpu.rs"]
mod cpu;
use cpu::{cpu_seconds, peak_mb};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The folder of the scenarios and their witnesses.
fn folder() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/shapes")
}

/// The independent verifier's verdict on the witness of `name` (its trajectories alone: the
/// file's own claims are not trusted), or `none` when it has no witness.
fn witness_verdict(name: &str, s: &coplan::scenario::Scenario) -> String {
    let path = folder().join(format!("{name}.witness.json"));
    let Ok(text) = std::fs::read_to_string(&path) else {
        return "none".into();
    };
    let mut value: serde_json::Value = serde_json::from_str(&text).expect("the witness is JSON");
    let agents = value["agents"].take();
    let trajectories = serde_json::json!({ "agents": agents }).to_string();
    let plan = coplan::plan::PlanFile::parse(&trajectories, &path.display().to_string(), s)
        .expect("the witness's trajectories fit the scenario");
    let report = coplan::verify::audit(s, &plan, 1e-4);
    if report.constraints_ok() && report.secure() {
        "secure".into()
    } else {
        "NOT SECURE".into()
    }
}

/// One file, in this process: prints one tab-separated line.
fn run_case(name: &str) {
    let path = folder().join(format!("{name}.toml"));
    let mut s = coplan::scenario::Scenario::from_file(&path).expect("loads");
    let witness = witness_verdict(name, &s);
    let settings = coplan::solve::Settings::for_scenario(&s);
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).expect("plans");
    let (wall, cpu) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    let block = planned.file.solver.as_ref().expect("a solver block");
    let phases: Vec<String> = block
        .phases
        .iter()
        .map(|p| {
            let at = p.iteration.or(p.rounds).unwrap_or(0);
            format!("{}:{} {}@{at}", p.start, p.phase, p.stopped)
        })
        .collect();
    println!(
        "{name}\t{}\t{}\t{witness}\t{}\t{}\t{:.4}\t{wall:.2}\t{cpu:.2}\t{:.0}\t{}\t{}\t{}",
        s.agents.len(),
        s.steps,
        if planned.secure() {
            "secure"
        } else {
            "NOT SECURE"
        },
        block.status,
        block.objective,
        peak_mb(),
        block.iterations,
        block.refine_rounds,
        phases.join(", ")
    );
}

/// Runs `name` in a child process, killed after `timeout`.
fn run_in_child(name: &str, timeout: Duration) {
    let mut child = std::process::Command::new(std::env::current_exe().expect("this binary"))
        .env("COPLAN_SHAPES_CASE", name)
        .stdout(std::process::Stdio::inherit())
        .spawn()
        .expect("runs");
    let t0 = Instant::now();
    loop {
        match child.try_wait().expect("waits") {
            Some(status) if status.success() => return,
            Some(status) => {
                println!("{name}\tFAILED: {status}");
                return;
            }
            None if t0.elapsed() > timeout => {
                let _ = child.kill();
                let _ = child.wait();
                println!("{name}\tno plan within {} s (killed)", timeout.as_secs());
                return;
            }
            None => std::thread::sleep(Duration::from_millis(100)),
        }
    }
}

fn main() {
    if let Ok(name) = std::env::var("COPLAN_SHAPES_CASE") {
        run_case(&name);
        return;
    }
    let timeout = Duration::from_secs(
        std::env::var("COPLAN_SHAPES_TIMEOUT")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(600),
    );
    let only: Option<Vec<String>> = std::env::var("COPLAN_SHAPES")
        .ok()
        .map(|v| v.split(',').map(|n| n.trim().to_string()).collect());
    let mut names: Vec<String> = std::fs::read_dir(folder())
        .expect("benches/shapes")
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().to_string();
            name.strip_suffix(".toml").map(str::to_string)
        })
        .filter(|n| only.as_ref().is_none_or(|o| o.contains(n)))
        .collect();
    // smallest first: agents × steps is in the name
    names.sort_by_key(|n| {
        let size = n.rsplit('-').next().unwrap_or("");
        let mut it = size.split('x').map(|v| v.parse::<usize>().unwrap_or(0));
        (it.next().unwrap_or(0) * it.next().unwrap_or(0), n.clone())
    });
    println!("file\tagents\tsteps\twitness\tcoplan\tstatus\tobjective\twall s\tCPU s\tpeak MB\titerations\tSOCP rounds\tphases");
    for name in &names {
        run_in_child(name, timeout);
    }
}
