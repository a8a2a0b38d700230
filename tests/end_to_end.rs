#![allow(clippy::needless_range_loop)]
//! `coplan plan` end to end on the bundled scenarios, checked by an audit that recomputes every
//! constraint from the plan file alone.

mod common;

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
    let out = common::scratch_path("e2e", &format!("{name}-{}.json", extra.join("")));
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

/// An audit written here, from the plan file and the scenario only: speed, boundary, obstacles,
/// and the focal test of every interval by dense sampling of each forbidden zone (polygon edges,
/// points, a grid on halfspace planes).
fn independent_audit(s: &Scenario, plan_path: &Path) -> (bool, f64) {
    use coplan::geometry::{Vec3, Zone};
    let text = std::fs::read_to_string(plan_path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pts = |a: usize| -> Vec<Vec3> {
        v["agents"][a]["trajectory"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                Vec3::new(
                    p[0].as_f64().unwrap(),
                    p[1].as_f64().unwrap(),
                    p.get(2).and_then(|z| z.as_f64()).unwrap_or(0.0),
                )
            })
            .collect()
    };
    let mut ok = true;
    for (i, ag) in s.agents.iter().enumerate() {
        let t = pts(i);
        assert_eq!(t.len(), s.steps + 1);
        ok &= (t[0] - ag.start).norm() < 1e-9 && (t[s.steps] - ag.goal).norm() < 1e-9;
        for j in 0..s.steps {
            ok &= (t[j + 1] - t[j]).norm() <= ag.vmax * s.dt + 1e-4;
        }
        for p in &t {
            ok &= s.boundary.signed_distance(p) < 1e-4;
            for o in &s.obstacles {
                ok &= !o.zone.contains(p) || o.zone.signed_distance(p) > -1e-4;
            }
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
        let mut test = |q: Vec3| worst = worst.min((q - f1).norm() + (q - f2).norm() - 2.0 * semi);
        for z in &s.forbidden {
            match &z.zone {
                Zone::Polygon(p) => {
                    for (e1, e2) in p.edges() {
                        for k in 0..=2000 {
                            test(e1 + (e2 - e1) * (k as f64 / 2000.0));
                        }
                    }
                }
                Zone::Point(q) => test(*q),
                Zone::Halfspace { normal, offset } => {
                    let n = normal.normalize();
                    let base = f1 - n * (n.dot(&f1) - offset);
                    let u = (if n.x.abs() < 0.9 {
                        Vec3::x()
                    } else {
                        Vec3::y()
                    } - n * n.x)
                        .normalize();
                    let u = (u - n * n.dot(&u)).normalize();
                    let w = n.cross(&u);
                    for i in -200..=200 {
                        for j in -200..=200 {
                            test(base + u * (i as f64 * 0.05) + w * (j as f64 * 0.05));
                        }
                    }
                }
                Zone::Box { .. } => panic!("no bundled scenario has a 3-D box zone"),
            }
        }
    }
    (ok, worst)
}

#[test]
fn every_bundled_scenario_plans_secure_and_passes_an_independent_audit() {
    let mut names: Vec<String> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .filter(|n| n.ends_with(".toml"))
            .collect();
    names.sort();
    assert!(names.len() >= 4, "{names:?}");
    for name in names {
        let s = Scenario::from_file(&scenario(&name)).unwrap();
        let (code, path, err) = run_plan(&name, &[]);
        assert_eq!(code, Some(0), "{name}: {err}");
        let (ok, worst) = independent_audit(&s, &path);
        assert!(ok, "{name}: constraints hold");
        assert!(
            worst > 0.0,
            "{name}: every ellipse clear of the forbidden zones: {worst}"
        );
    }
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
    // the solver block names the chain the plan came from: the optimizer's own start
    let plan = PlanFile::load(&path, &s).unwrap();
    let block = plan.file.solver.as_ref().unwrap();
    assert_eq!(block.start.as_deref(), Some("optimizer"), "{block:?}");
    let plan = PlanFile::load(&path, &s).unwrap();
    assert!(plan.file.reachability.iter().any(|r| r.min_clearance < 0.0));
}

/// The solver block's `phase_seconds` account for the optimizer's `seconds` (no speed is
/// asserted: the phases of the one team's kept start and the rest are parts of one wall clock).
#[test]
fn the_solver_block_says_where_the_time_went() {
    let s = Scenario::from_file(&scenario("paper.toml")).unwrap();
    let (code, path, err) = run_plan("paper.toml", &["--tol", "1e-4"]);
    assert_eq!(code, Some(0), "{err}");
    let plan = PlanFile::load(&path, &s).unwrap();
    let block = plan.file.solver.as_ref().unwrap();
    let p = block
        .phase_seconds
        .as_ref()
        .expect("phase_seconds is written");
    let parts = [p.initial_guess, p.admm, p.refinement, p.other_starts];
    assert!(parts.iter().all(|v| v.is_finite() && *v >= 0.0), "{p:?}");
    assert!(block.iterations > 0 && p.admm > 0.0, "ADMM ran: {p:?}");
    assert!(
        block.refine_rounds > 0 && p.refinement > 0.0,
        "the refinement ran: {p:?}"
    );
    let sum: f64 = parts.iter().sum();
    assert!(
        sum <= block.seconds + 1e-6,
        "{sum} s of phases in {} s: {p:?}",
        block.seconds
    );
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
    assert_eq!(
        common::without_timings(&first),
        common::without_timings(&second)
    );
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

#[test]
fn plans_do_not_depend_on_the_thread_count() {
    // the parallel loops over the constraints write per-constraint buffers only
    for name in ["ten_agents.toml", "drones3d.toml"] {
        let plan = |threads: &str| {
            let out = common::scratch_path("threads", &format!("{name}-{threads}.json"));
            common::plan_with_threads(&scenario(name), &out, threads)
        };
        assert_eq!(plan("1"), plan("2"), "{name}: 1 and 2 threads");
    }
}

/// Every reachability interval a plan file lists starts and ends at an observation the file
/// lists (or at the start and goal), checked by reading the file back: on the bundled
/// scenarios, on a warehouse whose aisle camera lists no agents (it requires nobody, but the
/// agents it sees in range are observed, and their intervals split there), and on a few
/// generated scenarios of every family.
#[test]
fn plan_files_list_every_observation_their_intervals_use() {
    let warehouse = std::fs::read_to_string(scenario("warehouse_waypoints.toml")).unwrap();
    let camera = "agents = [\"picker1\", \"picker2\"]\n";
    let open_camera = warehouse.replacen(
        &format!("radius = 1.5\nwindow = [4.0, 10.0]\n{camera}"),
        "radius = 1.5\nwindow = [4.0, 10.0]\n",
        1,
    );
    assert_ne!(
        open_camera, warehouse,
        "the camera's agents list was removed"
    );
    let mut cases: Vec<(String, String)> = vec![("open camera".into(), open_camera)];
    for name in ["paper.toml", "warehouse_waypoints.toml", "ten_agents.toml"] {
        cases.push((
            name.into(),
            std::fs::read_to_string(scenario(name)).unwrap(),
        ));
    }
    for g in coplan::generate::corpus(1) {
        cases.push((format!("{}-{}", g.family.name(), g.seed), g.toml));
    }
    let mut sensor_sightings = 0;
    for (name, toml) in &cases {
        let mut s = Scenario::from_str(toml, "case.toml", false).unwrap();
        coplan::pipeline::schedule_if_needed(&mut s);
        let settings = coplan::solve::Settings::for_scenario(&s);
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
        let back = PlanFile::parse(&file.to_json(), "plan.json", &s)
            .unwrap()
            .file;
        for i in &back.reachability {
            let listed = |step: usize| {
                back.observations
                    .iter()
                    .any(|o| o.agent == i.agent && o.step == step)
            };
            assert!(
                i.from_step == 0 || listed(i.from_step),
                "{name}: {}'s interval {}-{} starts at no listed observation",
                i.agent,
                i.from_step,
                i.to_step
            );
            assert!(
                i.to_step == s.steps || listed(i.to_step),
                "{name}: {}'s interval {}-{} ends at no listed observation",
                i.agent,
                i.from_step,
                i.to_step
            );
        }
        if name == "open camera" {
            sensor_sightings = back
                .observations
                .iter()
                .filter(|o| o.by == "sensor:1")
                .count();
        }
    }
    assert!(
        sensor_sightings > 0,
        "the open camera saw nobody: the case tests nothing"
    );
}
