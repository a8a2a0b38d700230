//! Every `SolverStatus` driven on small problems with known optima.

use coplan::geometry::Vec3;
use coplan::scenario::Scenario;
use coplan::solve::admm::{solve, Settings, SolverStatus};

/// One agent from (0, 0) to (4, 0) in 8 steps: the squared-length optimum is the straight line at
/// constant speed, objective Σ |Δx|² = 8 · 0.5² = 2.
const FREE: &str = "name = \"free\"\n[time]\nhorizon = 8.0\nsteps = 8\n[motion]\nvmax = 1.0\n[objective]\nkind = \"length\"\n[world]\nboundary = [[-1,-2],[5,-2],[5,2],[-1,2]]\n[[agents]]\nname = \"a\"\nstart = [0.0, 0.0]\ngoal = [4.0, 0.0]\n";

/// The same agent with a waypoint at (2, 1.5) at t = 4 s: through the point itself the optimum
/// would be 8 · |(0.5, 0.375)|² = 3.125.
const VIA: &str = "name = \"via\"\n[time]\nhorizon = 8.0\nsteps = 8\n[motion]\nvmax = 1.0\n[objective]\nkind = \"length\"\n[world]\nboundary = [[-1,-2],[5,-2],[5,2],[-1,2]]\n[[agents]]\nname = \"a\"\nstart = [0.0, 0.0]\ngoal = [4.0, 0.0]\n[[waypoints]]\nagent = \"a\"\nposition = [2.0, 1.5]\nwindow = [4.0, 4.0]\n";

fn run(text: &str, tune: impl Fn(&mut Settings)) -> coplan::solve::admm::Solution {
    let s = Scenario::from_str(text, "case.toml", false).unwrap();
    let mut settings = Settings::for_scenario(&s);
    tune(&mut settings);
    let objective = coplan::objective::for_scenario(&s);
    // a deliberately bad start: every point at (1, -1)
    let initial = vec![Vec3::new(1.0, -1.0, 0.0); s.agents.len() * (s.steps + 1)];
    solve(
        &coplan::solve::Problem::new(&s),
        &settings,
        objective.as_ref(),
        &initial,
        None,
        |_| {},
    )
    .unwrap()
}

#[test]
fn converged_reaches_the_known_optimum() {
    let sol = run(FREE, |_| {});
    assert_eq!(sol.status, SolverStatus::Converged);
    assert!((sol.objective - 2.0).abs() < 1e-4, "{}", sol.objective);
    // ADMM stops on the dual residual (1e-3): within a few mm of the optimum, which the
    // refinement (off here) then reaches exactly
    for (j, p) in sol.positions.iter().enumerate() {
        assert!(
            (p - Vec3::new(0.5 * j as f64, 0.0, 0.0)).norm() < 1e-2,
            "step {j}: {p:?}"
        );
    }
    // over-relaxed ADMM (the option, not the default) converges too, refinement off; its dual
    // residual is met farther from the optimum (2.022 here), which the refinement closes
    let relaxed = run(FREE, |s| s.relaxation = 1.6);
    assert_eq!(relaxed.status, SolverStatus::Converged);
    assert!(relaxed.max_violation <= 1e-4);
    assert!(
        (relaxed.objective - 2.0).abs() < 0.05,
        "{}",
        relaxed.objective
    );
    let sol = run(VIA, |_| {});
    assert_eq!(sol.status, SolverStatus::Converged);
    assert!(sol.max_violation <= 1e-4);
    // the waypoint is met within its radius, so the optimum is at most the point case's 3.125
    // and above the free one's 2
    assert!((sol.positions[4] - Vec3::new(2.0, 1.5, 0.0)).norm() < 0.5);
    assert!(
        sol.objective > 2.1 && sol.objective < 3.125 + 1e-2,
        "{}",
        sol.objective
    );
}

#[test]
fn the_iteration_limit_stops_a_run_that_has_not_converged() {
    let sol = run(VIA, |s| {
        s.max_iterations = 1;
        s.max_polish_iterations = 1;
        s.tolerance = 1e-12;
        s.dual_tolerance = 1e-12;
    });
    assert_eq!(sol.status, SolverStatus::IterationLimit);
    assert_eq!(sol.iterations, 2);
}

#[test]
fn the_time_limit_stops_a_run_before_it_converges() {
    let sol = run(VIA, |s| s.time_limit = Some(1e-12));
    assert_eq!(sol.status, SolverStatus::TimeLimit);
    assert!(sol.iterations <= 1);
}

#[test]
fn settings_outside_their_domain_are_typed_errors() {
    let s = Scenario::from_str(FREE, "case.toml", false).unwrap();
    let objective = coplan::objective::for_scenario(&s);
    for (field, tune) in [
        (
            "rho",
            (|s: &mut Settings| s.rho = -1.0) as fn(&mut Settings),
        ),
        ("lm_trials", |s: &mut Settings| s.lm_trials = 0),
        ("rho_update_period", |s: &mut Settings| {
            s.rho_update_period = 0
        }),
        ("max_iterations", |s: &mut Settings| s.max_iterations = 0),
        ("relaxation", |s: &mut Settings| s.relaxation = 2.0),
        ("relaxation", |s: &mut Settings| s.relaxation = f64::NAN),
    ] {
        let mut settings = Settings::for_scenario(&s);
        tune(&mut settings);
        let initial = vec![Vec3::zeros(); s.steps + 1];
        match solve(
            &coplan::solve::Problem::new(&s),
            &settings,
            objective.as_ref(),
            &initial,
            None,
            |_| {},
        ) {
            Err(coplan::solve::admm::SolveError::Settings(e)) => assert_eq!(e.field, field),
            other => panic!("{field}: {:?}", other.map(|s| s.status)),
        }
    }
}

/// A waypoint 5.7 m away at t = 1 s with vmax = 1 m/s: no plan meets both the speed limit and
/// the waypoint, ADMM hands over to polishing, and polishing stalls at the least violation.
#[test]
fn stalled_on_constraints_that_cannot_all_hold() {
    let text = FREE.to_string()
        + "[[waypoints]]\nagent = \"a\"\nposition = [4.0, 4.0]\nwindow = [1.0, 1.0]\n";
    let text = text.replace(
        "[[-1,-2],[5,-2],[5,2],[-1,2]]",
        "[[-1,-5],[9,-5],[9,5],[-1,5]]",
    );
    let sol = run(&text, |_| {});
    assert_eq!(sol.status, SolverStatus::Stalled);
    assert!(sol.polish_iterations > 0);
    // the speed limit and the waypoint share the gap: 5.66 m to cover, 1 m allowed
    assert!(sol.max_violation > 1.0, "{}", sol.max_violation);
}

/// `Settings::stop` (what Ctrl-C in Python sets): ADMM stops at once, as at its time limit,
/// and a flag set from the progress callback stops the run there; a run without the flag
/// converges.
#[test]
fn a_stop_flag_ends_the_run_early() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let set = Arc::new(AtomicBool::new(true));
    let sol = run(VIA, |st| st.stop = Some(set.clone()));
    assert_eq!(sol.status, SolverStatus::TimeLimit);
    assert_eq!(sol.iterations, 0);

    let s = Scenario::from_str(VIA, "case.toml", false).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let mut settings = Settings::for_scenario(&s);
    settings.stop = Some(flag.clone());
    let objective = coplan::objective::for_scenario(&s);
    let initial = vec![Vec3::new(1.0, -1.0, 0.0); s.steps + 1];
    let mut seen = 0;
    let sol = solve(
        &coplan::solve::Problem::new(&s),
        &settings,
        objective.as_ref(),
        &initial,
        None,
        |p| {
            seen = p.iteration;
            if p.iteration == 3 {
                flag.store(true, Ordering::Relaxed);
            }
        },
    )
    .unwrap();
    assert_eq!(sol.status, SolverStatus::TimeLimit);
    assert_eq!((sol.iterations, seen), (3, 3));
    assert_eq!(run(VIA, |_| {}).status, SolverStatus::Converged);

    // the whole optimizer (ADMM, the refinement, the margin retries) stops too
    let mut all = coplan::solve::Settings::for_scenario(&s);
    all.admm.stop = Some(set);
    let mut s2 = s.clone();
    let planned = coplan::pipeline::plan(&mut s2, &all, None, 1e-4, |_| {}).unwrap();
    assert_eq!(planned.solution.admm.map(|a| a.iterations), Some(0));
}

/// The optimizer's time is accounted for: the kept start's initial guess, ADMM and refinement
/// plus `other_starts` (the dropped starts and the setup) make its wall clock, on scenarios
/// planned in one piece, with one start and with two (a length objective tries the timed guess
/// first, then the routes).
#[test]
fn the_phase_times_and_the_other_starts_add_up_to_the_optimizer_time() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut checked = 0;
    for file in ["scenarios/paper.toml", "scenarios/hospital.toml"] {
        let s = coplan::scenario::Scenario::from_file(&root.join(file)).unwrap();
        let settings = coplan::solve::Settings::for_scenario(&s);
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        let t = &sol.times;
        assert!(t.other_starts >= 0.0, "{file}");
        let sum = t.initial_guess + t.admm + t.refinement + t.other_starts;
        assert!(
            (sum - sol.seconds).abs() <= 1e-9 * sol.seconds.max(1.0),
            "{file}: {sum} against {}",
            sol.seconds
        );
        checked += 1;
    }
    assert_eq!(checked, 2);
}
