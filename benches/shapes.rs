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
//! `COPLAN_SHAPES_GENERATED=N` instead plans N seeds of the ring generator
//! (`benches/common/rings.rs`: rings that turn opposite ways round a forbidden depot, partners
//! that change at every pass, structure drawn per seed) at each size of
//! `COPLAN_SHAPES_SIZES` (default `10x80,30x160`), and prints per size how many planted plans
//! the verifier accepts (the feasible cases), how many of those coplan plans secure, and the
//! median, 90th percentile and largest CPU and wall seconds; `COPLAN_SHAPES_FAILURES=1` lists
//! each failure, `COPLAN_SHAPES_PLANTED_ONLY=1` only counts the planted plans the verifier
//! accepts, `COPLAN_SHAPES_TOML=seed,10x80` prints one generated scenario.
//!
//! The files: `rings-*` (robots on counter-rotating rings round a forbidden depot, partners that
//! change every window), `swarm3d-*` (drones between towers under a ceiling, chained meetings),
//! `lanes-tight-30x160` (lanes 1.5 m apart), `aisles-100x400` (warehouse aisles between racks).

#[path = "common/cpu.rs"]
mod cpu;
#[path = "common/rings.rs"]
mod rings;
use cpu::{cpu_seconds, peak_mb};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The folder of the scenarios and their witnesses.
fn folder() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/shapes")
}

/// The independent verifier's verdict on `plan`: every constraint met and secure.
fn secure(s: &coplan::scenario::Scenario, plan: &coplan::plan::LoadedPlan) -> bool {
    let report = coplan::verify::audit(s, plan, 1e-4);
    report.constraints_ok() && report.secure()
}

/// `agents x steps`.
fn parse_size(v: &str) -> (usize, usize) {
    let (a, st) = v.trim().split_once('x').expect("a size AxS");
    (a.parse().expect("agents"), st.parse().expect("steps"))
}

/// The 50th and 90th percentiles and the largest of `v` (sorted in place).
fn spread(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    (
        at(0.5).unwrap_or(f64::NAN),
        at(0.9).unwrap_or(f64::NAN),
        v.last().copied().unwrap_or(f64::NAN),
    )
}

/// The generator's sweep: `seeds` seeds at each size.
fn sweep(seeds: u64, sizes: &[(usize, usize)]) {
    let failures = std::env::var_os("COPLAN_SHAPES_FAILURES").is_some();
    let planted_only = std::env::var_os("COPLAN_SHAPES_PLANTED_ONLY").is_some();
    println!("size	seeds	planted secure	coplan secure	CPU s p50/p90/max	wall s p50/p90/max");
    for &(agents, steps) in sizes {
        let (mut feasible, mut ok) = (0, 0);
        let (mut cpus, mut walls) = (Vec::new(), Vec::new());
        for seed in 0..seeds {
            let case = rings::ring_case(seed, agents, steps);
            let mut s = coplan::scenario::Scenario::from_str(&case.toml, "rings.toml", false)
                .expect("a generated scenario loads");
            let planted = coplan::plan::LoadedPlan::of_trajectories(&s, case.planted);
            if !secure(&s, &planted) {
                continue;
            }
            feasible += 1;
            if planted_only {
                continue;
            }
            let settings = coplan::solve::Settings::for_scenario(&s);
            let (t0, c0) = (Instant::now(), cpu_seconds());
            let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {});
            walls.push(t0.elapsed().as_secs_f64());
            cpus.push(cpu_seconds() - c0);
            match planned {
                Ok(p) if p.secure() => ok += 1,
                Ok(p) if failures => {
                    let status = p.file.solver.map(|b| b.status).unwrap_or_default();
                    eprintln!("FAIL seed {seed} {agents}x{steps}: {status}");
                }
                Err(e) if failures => eprintln!("FAIL seed {seed} {agents}x{steps}: {e}"),
                _ => {}
            }
        }
        let (c, w) = (spread(&mut cpus), spread(&mut walls));
        println!(
            "{agents}x{steps}	{seeds}	{feasible}	{ok} ({:.1} %)	{:.2} / {:.2} / {:.2}	{:.2} / {:.2} / {:.2}",
            100.0 * ok as f64 / feasible.max(1) as f64,
            c.0,
            c.1,
            c.2,
            w.0,
            w.1,
            w.2
        );
    }
}

/// The independent verifier's verdict on the witness of `name` (its trajectories and its
/// observation claims, which the verifier checks; its other blocks are not read), or `none`
/// when it has no witness.
fn witness_verdict(name: &str, s: &coplan::scenario::Scenario) -> String {
    let path = folder().join(format!("{name}.witness.json"));
    let Ok(text) = std::fs::read_to_string(&path) else {
        return "none".into();
    };
    let mut value: serde_json::Value = serde_json::from_str(&text).expect("the witness is JSON");
    // its trajectories and its observations (claims the verifier checks against the
    // trajectories); its reachability and solver blocks are left out
    let (agents, observations) = (value["agents"].take(), value["observations"].take());
    let trajectories = serde_json::json!({ "agents": agents, "observations": observations });
    let trajectories = trajectories.to_string();
    let plan = coplan::plan::PlanFile::parse(&trajectories, &path.display().to_string(), s)
        .expect("the witness's trajectories fit the scenario");
    if secure(s, &plan) {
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
    if let Ok(case) = std::env::var("COPLAN_SHAPES_TOML") {
        let (seed, size) = case.split_once(',').expect("seed,AxS");
        let (agents, steps) = parse_size(size);
        print!(
            "{}",
            rings::ring_case(seed.parse().expect("a seed"), agents, steps).toml
        );
        return;
    }
    if let Ok(seeds) = std::env::var("COPLAN_SHAPES_GENERATED") {
        let sizes = std::env::var("COPLAN_SHAPES_SIZES").unwrap_or_else(|_| "10x80,30x160".into());
        let sizes: Vec<_> = sizes.split(',').map(parse_size).collect();
        sweep(seeds.parse().expect("a number of seeds"), &sizes);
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
