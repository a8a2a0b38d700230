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

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("coplan-cli-{}-{name}", std::process::id()))
}

#[test]
fn every_subcommand_has_help_with_examples() {
    for sub in ["plan", "verify", "schedule", "render"] {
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
    let o = coplan(&["plan", &paper, "-o", "-", "-v"]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is exactly the plan");
    assert_eq!(v["format"], "coplan-plan/1");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("primal"),
        "progress went to stderr"
    );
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
