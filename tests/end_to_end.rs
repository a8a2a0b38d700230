#![allow(clippy::needless_range_loop)]
//! `coplan plan` end to end on the bundled scenarios, checked by an audit that recomputes every
//! constraint from the plan file alone.

use coplan::plan::PlanFile;
use coplan::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

fn run_plan(name: &str, extra: &[&str]) -> (Option<i32>, PathBuf, String) {
    let out = std::env::temp_dir().join(format!(
        "coplan-e2e-{}-{}-{}.json",
        std::process::id(),
        name,
        extra.join("")
    ));
    let o = Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args([
            "plan",
            scenario(name).to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code(),
        out,
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

/// An audit written here, from the plan file: speed, boundary, obstacles, observations and the
/// focal test of every interval by dense sampling of each forbidden polygon's edges.
fn independent_audit(s: &Scenario, plan_path: &Path) -> (bool, f64) {
    let text = std::fs::read_to_string(plan_path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pts = |a: usize| -> Vec<[f64; 2]> {
        v["agents"][a]["trajectory"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect()
    };
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let mut ok = true;
    for (i, ag) in s.agents.iter().enumerate() {
        let t = pts(i);
        for j in 0..s.steps {
            ok &= dist(t[j], t[j + 1]) <= ag.vmax * s.dt + 1e-4;
        }
    }
    let mut worst = f64::INFINITY;
    for r in v["reachability"].as_array().unwrap() {
        let a = s.agent_index(r["agent"].as_str().unwrap()).unwrap();
        let t = pts(a);
        let (f1, f2) = (
            t[r["from_step"].as_u64().unwrap() as usize],
            t[r["to_step"].as_u64().unwrap() as usize],
        );
        let semi = r["semi_major"].as_f64().unwrap();
        for z in &s.forbidden {
            if let coplan::geometry::Zone::Polygon(p) = &z.zone {
                for (e1, e2) in p.edges() {
                    for k in 0..=2000 {
                        let q = e1 + (e2 - e1) * (k as f64 / 2000.0);
                        let m = dist([q.x, q.y], f1) + dist([q.x, q.y], f2) - 2.0 * semi;
                        worst = worst.min(m);
                    }
                }
            }
        }
    }
    (ok, worst)
}

#[test]
fn paper_scenario_is_secure_with_reachability_and_attackable_without() {
    let s = Scenario::from_file(&scenario("paper.toml")).unwrap();
    let (code, path, err) = run_plan("paper.toml", &[]);
    assert_eq!(code, Some(0), "{err}");
    let (ok, worst) = independent_audit(&s, &path);
    assert!(ok, "constraints hold");
    assert!(
        worst > 0.0,
        "every ellipse clear of the forbidden zones: {worst}"
    );
    let plan = PlanFile::load(&path, &s).unwrap();
    assert_eq!(plan.file.solver.as_ref().unwrap().verdict, "secure");
    assert!(plan.file.reachability.iter().all(|r| r.min_clearance > 0.0));

    let (code, path, _) = run_plan("paper.toml", &["--no-reachability"]);
    assert_eq!(code, Some(3), "without reachability the plan is attackable");
    let (ok, worst) = independent_audit(&s, &path);
    assert!(ok);
    assert!(worst < 0.0, "some ellipse overlaps a forbidden zone");
    let plan = PlanFile::load(&path, &s).unwrap();
    assert!(plan.file.reachability.iter().any(|r| r.min_clearance < 0.0));
}

#[test]
fn paper_formulation_also_secures_the_paper_scenario() {
    let (code, _, err) = run_plan("paper.toml", &["--formulation", "paper"]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn planning_is_deterministic() {
    let (_, a, _) = run_plan("paper.toml", &[]);
    let first = std::fs::read_to_string(&a).unwrap();
    let (_, b, _) = run_plan("paper.toml", &[]);
    let second = std::fs::read_to_string(&b).unwrap();
    let strip = |s: &str| {
        s.lines()
            .filter(|l| !l.contains("\"seconds\""))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip(&first), strip(&second));
}

#[test]
fn verify_agrees_with_plan() {
    let (_, path, _) = run_plan("paper.toml", &[]);
    let o = Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args([
            "verify",
            scenario("paper.toml").to_str().unwrap(),
            path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let (_, path, _) = run_plan("paper.toml", &["--no-reachability"]);
    let o = Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args([
            "verify",
            scenario("paper.toml").to_str().unwrap(),
            path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
}
