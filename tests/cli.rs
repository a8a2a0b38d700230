//! The command line: help for every subcommand, every exit status, `--quiet`, and standard output
//! kept clean when the plan goes there.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn coplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args(args)
        .output()
        .unwrap()
}

fn scenario(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
        .display()
        .to_string()
}

mod common;

fn tmp(name: &str) -> PathBuf {
    common::scratch_path("cli", name)
}

#[test]
fn every_subcommand_has_help_with_examples() {
    for sub in [
        "plan", "verify", "schedule", "render", "export", "generate", "monitor",
    ] {
        let o = coplan(&[sub, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{sub}");
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("Usage:") && text.contains("Example"),
            "{sub}: {text}"
        );
    }
    assert_eq!(coplan(&["--help"]).status.code(), Some(0));
    assert_eq!(coplan(&["--version"]).status.code(), Some(0));
}

#[test]
fn exit_statuses() {
    let plan = tmp("plan.json");
    let paper = scenario("paper.toml");
    assert_eq!(
        coplan(&["plan", &paper, "-o", plan.to_str().unwrap(), "--quiet"])
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        coplan(&["verify", &paper, plan.to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );
    let bad = tmp("attackable.json");
    assert_eq!(
        coplan(&[
            "plan",
            &paper,
            "-o",
            bad.to_str().unwrap(),
            "--quiet",
            "--no-reachability"
        ])
        .status
        .code(),
        Some(3)
    );
    assert!(bad.exists(), "the plan is written even when it falls short");
    assert_eq!(
        coplan(&["verify", &paper, bad.to_str().unwrap()])
            .status
            .code(),
        Some(3)
    );
    assert_eq!(
        coplan(&["verify", &paper, "/nonexistent.json"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        coplan(&["plan", "/nonexistent.toml"]).status.code(),
        Some(2)
    );
    assert_eq!(
        coplan(&["plan", &paper, "--formulation", "magic"])
            .status
            .code(),
        Some(2)
    );
    let svg = tmp("fig.svg");
    assert_eq!(
        coplan(&[
            "render",
            &paper,
            plan.to_str().unwrap(),
            "-o",
            svg.to_str().unwrap()
        ])
        .status
        .code(),
        Some(0)
    );
    assert_eq!(
        coplan(&[
            "render",
            &paper,
            plan.to_str().unwrap(),
            "-o",
            tmp("fig.gif").to_str().unwrap()
        ])
        .status
        .code(),
        Some(2)
    );
    let sched = tmp("schedule.json");
    assert_eq!(
        coplan(&[
            "schedule",
            &scenario("paper_unscheduled.toml"),
            "-o",
            sched.to_str().unwrap()
        ])
        .status
        .code(),
        Some(0)
    );
    let lone = tmp("lone.toml");
    std::fs::write(&lone, "name = \"lone\"\n[time]\nhorizon = 20.0\nsteps = 40\n[motion]\nvmax = 0.5\n[world]\nboundary = [[0,0],[6,0],[6,6],[0,6]]\n[[world.forbidden]]\nname = \"z\"\npoint = [3.0, 2.5]\n[[agents]]\nname = \"r\"\nstart = [0.5, 0.5]\ngoal = [5.5, 0.5]\n").unwrap();
    let o = coplan(&["schedule", lone.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("r cannot be secured"));
    let o = coplan(&["schedule", lone.to_str().unwrap(), "--suggest-sensors"]);
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 extra sensor observation"));
    // a time limit that stops the search is no proof (exit 3, said so, nothing written);
    // a limit that is no positive number is bad input
    let stopped = tmp("stopped.json");
    let paper = scenario("paper_unscheduled.toml");
    let o = coplan(&[
        "schedule",
        &paper,
        "--time-limit",
        "1e-9",
        "-o",
        stopped.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stopped at the time limit") && err.contains("not a proof"),
        "{err}"
    );
    assert!(!stopped.exists());
    for bad in ["0", "-1", "nan", "inf"] {
        let o = coplan(&["schedule", &paper, &format!("--time-limit={bad}")]);
        assert_eq!(o.status.code(), Some(2), "--time-limit {bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--time-limit"));
    }
    assert_eq!(
        coplan(&[
            "plan",
            lone.to_str().unwrap(),
            "-o",
            tmp("lone.json").to_str().unwrap()
        ])
        .status
        .code(),
        Some(3)
    );
}

#[test]
fn quiet_prints_only_the_summary_and_the_plan_on_stdout_stays_json() {
    let paper = scenario("paper.toml");
    let o = coplan(&[
        "plan",
        &paper,
        "-o",
        tmp("q.json").to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.stdout.is_empty());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("secure") && err.contains("iterations"));
    // a plan that falls short: one line too (its reasons are in the plan's solver block), and
    // `why:` lines without --quiet
    let short = tmp("q-attackable.json");
    let args = [
        "plan",
        &paper,
        "-o",
        short.to_str().unwrap(),
        "--no-reachability",
    ];
    let o = coplan(&[&args[..], &["--quiet"]].concat());
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("attackable"), "{err}");
    let o = coplan(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.lines().any(|l| l.contains("why:")), "{err}");
    let o = coplan(&["plan", &paper, "-o", "-", "-v"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is exactly the plan");
    assert_eq!(v["format"], "coplan-plan/1");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("primal"), "progress went to stderr");
    // how each phase of each start ended, in the solver block and one `phase:` line each
    let phases = v["solver"]["phases"].as_array().expect("solver.phases");
    assert!(!phases.is_empty(), "{v}");
    let known = [
        "converged",
        "stalled",
        "no_step",
        "iteration_limit",
        "time_limit",
        "certified",
        "round_limit",
    ];
    for p in phases {
        let stopped = p["stopped"].as_str().unwrap_or_default();
        assert!(known.contains(&stopped), "{p}");
        assert!(["admm", "polish", "refinement"].contains(&p["phase"].as_str().unwrap()));
        let attempt = p["attempt"].as_str().unwrap_or_default();
        let chain = ["optimizer", "init", "grid_plan", "grid_schedule"];
        assert!(
            chain.contains(&attempt) || attempt.starts_with("margin "),
            "{p}"
        );
        assert!(p["violation"].as_f64().is_some_and(|x| x >= 0.0), "{p}");
    }
    let phase_lines = err.lines().filter(|l| l.starts_with("  phase: ")).count();
    assert_eq!(phase_lines, phases.len(), "{err}");
    // the paper scenario's kept start ends with a refinement that meets every constraint
    let last = phases.last().unwrap();
    assert_eq!(last["phase"], "refinement", "{last}");
    assert!(["converged", "certified"].contains(&last["stopped"].as_str().unwrap()));
    // the last line says where the time went, as the plan's solver.phase_seconds
    let time = err.lines().last().unwrap_or_default();
    assert!(time.starts_with("  time: initial guess "), "{err}");
    assert!(time.contains("dropped starts and setup"), "{time}");
}

#[test]
fn verify_prints_a_summary_by_default_and_every_check_with_verbose() {
    let plan = tmp("summary.json");
    let paper = scenario("paper.toml");
    coplan(&["plan", &paper, "-o", plan.to_str().unwrap(), "--quiet"]);
    let short = coplan(&["verify", &paper, plan.to_str().unwrap()]);
    let long = coplan(&["verify", &paper, plan.to_str().unwrap(), "--verbose"]);
    assert_eq!(short.status.code(), Some(0));
    assert_eq!(long.status.code(), Some(0));
    let (s, l) = (
        String::from_utf8_lossy(&short.stdout).to_string(),
        String::from_utf8_lossy(&long.stdout).to_string(),
    );
    assert!(s.lines().count() < l.lines().count(), "{s}\n---\n{l}");
    assert!(
        s.contains("speed") && s.contains("checked") && s.contains("intervals"),
        "{s}"
    );
    assert!(
        l.lines()
            .any(|x| x.starts_with("ok   reachability     r1 steps")),
        "{l}"
    );
}

/// `coplan export`: a CSV row per agent and step with its time, and one stamped nav_msgs/Path
/// per agent whose poses are the plan's points.
#[test]
fn export_writes_csv_rows_and_ros_paths_at_every_step() {
    let paper = scenario("paper.toml");
    let plan = tmp("export-plan.json");
    let o = coplan(&["plan", &paper, "-o", plan.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(0));
    let s = coplan::scenario::Scenario::from_file(Path::new(&paper)).unwrap();
    let loaded = coplan::plan::PlanFile::load(&plan, &s).unwrap();
    let o = coplan(&["export", &paper, plan.to_str().unwrap(), "--csv"]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "agent,t,x,y");
    assert_eq!(rows.len(), 1 + s.agents.len() * (s.steps + 1));
    let last: Vec<&str> = rows.last().unwrap().split(',').collect();
    assert_eq!(last[0], s.agents.last().unwrap().name);
    assert!((last[1].parse::<f64>().unwrap() - s.steps as f64 * s.dt).abs() < 1e-9);
    let goal = loaded.trajectories.last().unwrap().last().unwrap();
    assert!((last[2].parse::<f64>().unwrap() - goal.x).abs() < 1e-12);
    let out = tmp("paths.json");
    let o = coplan(&[
        "export",
        &paper,
        plan.to_str().unwrap(),
        "--ros-path",
        "--frame",
        "world",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let poses = v["r2"]["poses"].as_array().unwrap();
    assert_eq!(poses.len(), s.steps + 1);
    let j = 3;
    let t = j as f64 * s.dt;
    let stamp = &poses[j]["header"]["stamp"];
    let back = stamp["sec"].as_f64().unwrap() + stamp["nanosec"].as_f64().unwrap() * 1e-9;
    assert!((back - t).abs() < 1e-9);
    assert_eq!(poses[j]["header"]["frame_id"], "world");
    assert!(
        (poses[j]["pose"]["position"]["y"].as_f64().unwrap() - loaded.trajectories[1][j].y).abs()
            < 1e-12
    );
    // a bad plan file: exit 2, nothing written
    let bad = tmp("bad-plan.json");
    std::fs::write(&bad, "{\"agents\": 3}").unwrap();
    let none = tmp("none.csv");
    let o = coplan(&[
        "export",
        &paper,
        bad.to_str().unwrap(),
        "--csv",
        "-o",
        none.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!none.exists());
    for p in [plan, out, bad] {
        let _ = std::fs::remove_file(p);
    }
}

/// `--decomposition` picks how ADMM's x-update and the refinement's SOCPs run, and the plan's
/// `solver.decomposition` and `solver.refinement_decomposition` say which ran: every choice
/// gives a secure plan of the paper scenario, and `auto` keeps it coupled (three agents, 177
/// variables: below the size where the split pays).
#[test]
fn the_decomposition_option_is_reported_in_the_solver_block() {
    for (arg, expected, refinement) in [
        ("coupled", "coupled", "coupled"),
        ("per-agent", "per_agent", "per_agent"),
        ("auto", "coupled", "coupled"),
    ] {
        let out = tmp(&format!("decomposition-{arg}.json"));
        let o = coplan(&[
            "plan",
            &scenario("paper.toml"),
            "-o",
            out.to_str().unwrap(),
            "--decomposition",
            arg,
        ]);
        assert_eq!(o.status.code(), Some(0), "{arg}: {o:?}");
        let plan: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(plan["solver"]["decomposition"], expected, "{arg}");
        assert_eq!(
            plan["solver"]["refinement_decomposition"], refinement,
            "{arg}"
        );
        assert_eq!(plan["solver"]["verdict"], "secure", "{arg}");
        std::fs::remove_file(&out).ok();
    }
    let o = coplan(&["plan", &scenario("paper.toml"), "--decomposition", "blocks"]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "an unknown decomposition is bad input"
    );
}
