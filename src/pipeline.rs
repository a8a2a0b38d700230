//! scenario → (schedule) → optimizer → plan → verifier: what `coplan plan` runs.

use crate::admm::{self, problem, Progress, Settings, Solution};
use crate::geometry::Vec3;
use crate::objective::{exploration::FieldUncertainty, length::SquaredLength, Objective, Sum};
use crate::plan::{
    point_to_vec, AgentTrajectory, LoadedPlan, PlanFile, ReachabilityInterval, RealizedObservation,
    SolverBlock, PLAN_FORMAT,
};
use crate::scenario::{ObjectiveKind, Scenario};
use crate::verify::{self, Report};

/// The objective of a scenario: exploration (plus a small `length` term for smooth paths) or
/// length alone.
pub fn objective_for(s: &Scenario) -> Box<dyn Objective> {
    let length = SquaredLength {
        weight: 1.0,
        n_agents: s.agents.len(),
        steps: s.steps,
    };
    match s.objective.kind {
        ObjectiveKind::Length => Box::new(length),
        ObjectiveKind::Exploration => Box::new(Sum(vec![
            Box::new(FieldUncertainty::new(s)),
            Box::new(SquaredLength {
                weight: s.objective.length_weight,
                ..length
            }),
        ])),
    }
}

/// The plan file of a solution, with its reachability intervals and solver block (verdict from
/// the independent audit).
pub fn plan_file(
    s: &Scenario,
    sol: &Solution,
    settings: &Settings,
    tol: f64,
) -> (PlanFile, Report) {
    let n = s.steps + 1;
    let agents = s
        .agents
        .iter()
        .enumerate()
        .map(|(a, ag)| AgentTrajectory {
            name: ag.name.clone(),
            trajectory: (0..n)
                .map(|j| point_to_vec(&sol.positions[a * n + j], s.dim))
                .collect(),
        })
        .collect();
    let observations = sol
        .observations
        .iter()
        .map(|o| RealizedObservation {
            agent: s.agents[o.agent].name.clone(),
            by: o.by.clone(),
            step: o.step,
        })
        .collect();
    let mut file = PlanFile {
        format: PLAN_FORMAT.into(),
        scenario: s.name.clone(),
        dt: s.dt,
        agents,
        observations,
        reachability: Vec::new(),
        solver: None,
    };
    let loaded = LoadedPlan {
        file: file.clone(),
        trajectories: (0..s.agents.len())
            .map(|a| sol.positions[a * n..(a + 1) * n].to_vec())
            .collect(),
    };
    let report = verify::audit(s, &loaded, tol);
    file.reachability = report
        .intervals
        .iter()
        .map(|i| ReachabilityInterval {
            agent: s.agents[i.agent].name.clone(),
            from_step: i.from_step,
            to_step: i.to_step,
            foci: [
                point_to_vec(&i.foci[0], s.dim),
                point_to_vec(&i.foci[1], s.dim),
            ],
            semi_major: i.semi_major,
            min_clearance: if i.min_clearance.is_finite() {
                i.min_clearance
            } else {
                f64::MAX
            },
            nearest_zone: i.nearest_zone.map(|z| s.forbidden[z].name.clone()),
        })
        .collect();
    let verdict = if !report.constraints_ok() {
        "violated"
    } else if report.secure() {
        "secure"
    } else {
        "attackable"
    };
    let worst = report.worst_margin();
    file.solver = Some(SolverBlock {
        converged: sol.status == admm::SolverStatus::Converged,
        iterations: sol.iterations,
        seconds: sol.seconds,
        objective: sol.objective,
        max_violation: sol.max_violation,
        status: sol.status.as_str().into(),
        primal_residual: sol.primal_residual,
        dual_residual: sol.dual_residual,
        polish_iterations: sol.polish_iterations,
        formulation: match settings.formulation {
            crate::scenario::Formulation::Paper => "paper".into(),
            crate::scenario::Formulation::Focal => "focal".into(),
        },
        reachability: settings.reachability,
        verdict: verdict.into(),
        margin_free: worst.is_finite().then_some(worst),
        margin_obstacles: Some(report.worst_obstacle_margin()).filter(|m| m.is_finite()),
        margin_strict: Some(report.worst_strict_margin()).filter(|m| m.is_finite()),
    });
    (file, report)
}

/// Runs the optimizer from `init` (or [`problem::initial_guess`]).
pub fn optimize(
    s: &Scenario,
    settings: &Settings,
    init: Option<&[Vec3]>,
    progress: impl FnMut(&Progress),
) -> Result<Solution, String> {
    let objective = objective_for(s);
    let initial = match init {
        Some(p) => p.to_vec(),
        None => problem::initial_guess(s),
    };
    admm::solve(s, settings, objective.as_ref(), &initial, progress)
}
