//! The robustness benchmark over generated scenarios: plan each one as `coplan plan` would, let
//! the independent verifier judge the plan, compare the objective with the planted plan's.
//!
//! A case *succeeds* when the optimizer reports convergence, the audit finds every constraint
//! met (tolerance 1e-3 m, the outside checkers' tolerance), no straight segment cuts an
//! obstacle, and the free-space model finds no attack.
//!
//! A driver above the library, like `main`: shared by `benches/corpus.rs` and `tests/corpus.rs`
//! (each includes this file), it is not part of the library.

use coplan::generate::{Family, Generated};
use coplan::geometry::Vec3;
use coplan::pipeline;
use coplan::plan::{LoadedPlan, PlanFile, PLAN_FORMAT};
use coplan::scenario::{Formulation, Scenario};
use coplan::solve::Settings;
use std::fmt::Write as _;
use std::time::Instant;

/// The outcome of one generated scenario in one formulation.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// The generated scenario's family.
    pub family: Family,
    /// Its seed.
    pub seed: u64,
    /// The formulation used.
    pub formulation: Formulation,
    /// Secure, every constraint met, no segment through an obstacle.
    pub success: bool,
    /// What went wrong, when it did (empty on success).
    pub failure: String,
    /// Whole-process seconds: loading, optimizing, auditing.
    pub seconds: f64,
    /// ADMM plus polishing iterations.
    pub iterations: usize,
    /// The plan's objective divided by the planted plan's (both by the scenario's objective).
    pub objective_ratio: f64,
    /// Agents × steps, the scenario's size.
    pub size: usize,
}

/// The audit tolerance of the benchmark (metres): what an outside checker allows.
pub const AUDIT_TOLERANCE: f64 = 1e-3;

/// Plans `g` in `formulation` and judges the result.
pub fn run_case(g: &Generated, formulation: Formulation) -> CaseResult {
    run_case_screened(g, formulation, None)
}

/// As [`run_case`], with ADMM's screening distance set (`None`: the default).
pub fn run_case_screened(
    g: &Generated,
    formulation: Formulation,
    screening: Option<f64>,
) -> CaseResult {
    let t0 = Instant::now();
    let file = format!("{}-{}", g.family.name(), g.seed);
    let mut result = CaseResult {
        family: g.family,
        seed: g.seed,
        formulation,
        success: false,
        failure: String::new(),
        seconds: 0.0,
        iterations: 0,
        objective_ratio: f64::NAN,
        size: 0,
    };
    let mut s = match Scenario::from_str(&g.toml, &file, false) {
        Ok(s) => s,
        Err(e) => {
            result.failure = format!("generated scenario rejected: {e}");
            return result;
        }
    };
    result.size = s.agents.len() * s.steps;
    let mut settings = Settings::for_scenario(&s);
    settings.admm.formulation = formulation;
    if let Some(r) = screening {
        settings.admm.screening = r;
    }
    // the whole `coplan plan` chain: the grid planner when there is no schedule, the
    // optimizer, and its fallbacks (the grid plan's own refinement, a grid start for a given
    // schedule, smaller margins)
    let planned = match pipeline::plan(&mut s, &settings, None, AUDIT_TOLERANCE, |_| {}) {
        Ok(planned) => planned,
        Err(e) => {
            result.failure = format!("optimizer error: {e}");
            return result;
        }
    };
    let (sol, plan, report) = (&planned.solution, &planned.file, &planned.report);
    result.seconds = t0.elapsed().as_secs_f64();
    result.iterations = sol.admm_iterations();
    let planted = planted_objective(&s, &g.planted);
    // a planted plan that stands still (one agent, goal = start) has objective 0
    result.objective_ratio = if planted.abs() <= 1e-12 && sol.objective.abs() <= 1e-9 {
        1.0
    } else {
        sol.objective / planted
    };
    let block = plan
        .solver
        .as_ref()
        .expect("plan_file writes the solver block");
    let mut why = Vec::new();
    if block.status != "converged" {
        why.push(format!("status {}", block.status));
    }
    for c in report.failures() {
        why.push(format!("violated {} by {:.1e}", c.label, -c.margin));
    }
    if !report.segment_crossings.is_empty() {
        why.push(format!(
            "{} segments through obstacles",
            report.segment_crossings.len()
        ));
    }
    if !report.secure() {
        why.push(format!(
            "attackable (worst margin {:.3})",
            report.worst_margin()
        ));
    }
    result.success = why.is_empty();
    result.failure = why.join("; ");
    result
}

/// The scenario's objective at the planted trajectories.
pub fn planted_objective(s: &Scenario, planted: &[Vec<Vec3>]) -> f64 {
    let objective = coplan::objective::for_scenario(s);
    let points: Vec<Vec3> = planted.concat();
    let mut grad = vec![Vec3::zeros(); points.len()];
    objective.value_gradient(&points, &mut grad)
}

/// Whether the independent verifier calls the planted plan of `g` secure with every constraint
/// met (a check of the generator itself).
pub fn planted_is_secure(g: &Generated) -> Result<bool, coplan::scenario::InputError> {
    let s = Scenario::from_str(&g.toml, "generated", false)?;
    let file = PlanFile {
        format: PLAN_FORMAT.into(),
        scenario: s.name.clone(),
        dt: s.dt,
        agents: Vec::new(),
        observations: g
            .planted_observations
            .iter()
            .map(|(a, by, step)| coplan::plan::RealizedObservation {
                agent: format!("a{a}"),
                by: by.clone(),
                step: *step,
            })
            .collect(),
        reachability: Vec::new(),
        solver: None,
    };
    let plan = LoadedPlan {
        file,
        trajectories: g.planted.clone(),
    };
    let report = coplan::verify::audit(&s, &plan, 1e-6);
    Ok(report.constraints_ok() && report.secure() && report.segment_crossings.is_empty())
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

/// The per-family table (Markdown): success rate, median and 90th-percentile time,
/// iterations, objective ratio to the planted plan.
pub fn table(results: &[CaseResult]) -> String {
    let mut out = String::from(
        "| family | formulation | cases | secure | median s | p90 s | median iterations | median objective / planted | max objective / planted |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut rows: Vec<(String, Vec<&CaseResult>)> = Vec::new();
    for f in Family::ALL.iter().map(Some).chain([None]) {
        for form in [Formulation::Focal, Formulation::Paper] {
            let sel: Vec<&CaseResult> = results
                .iter()
                .filter(|r| f.is_none_or(|f| r.family == *f) && r.formulation == form)
                .collect();
            if !sel.is_empty() {
                let name = f.map(|f| f.name()).unwrap_or("**all**");
                rows.push((name.to_string(), sel));
            }
        }
    }
    for (name, sel) in rows {
        let ok = sel.iter().filter(|r| r.success).count();
        let mut t: Vec<f64> = sel.iter().map(|r| r.seconds).collect();
        let mut it: Vec<f64> = sel.iter().map(|r| r.iterations as f64).collect();
        let mut ratio: Vec<f64> = sel
            .iter()
            .filter(|r| r.success)
            .map(|r| r.objective_ratio)
            .collect();
        let max_ratio = ratio.iter().copied().fold(f64::NAN, f64::max);
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} ({:.1} %) | {:.3} | {:.3} | {:.0} | {:.3} | {:.3} |",
            match sel[0].formulation {
                Formulation::Focal => "focal",
                Formulation::Paper => "paper",
            },
            sel.len(),
            ok,
            100.0 * ok as f64 / sel.len() as f64,
            percentile(&mut t, 0.5),
            percentile(&mut t, 0.9),
            percentile(&mut it, 0.5),
            percentile(&mut ratio, 0.5),
            max_ratio,
        );
    }
    out
}
