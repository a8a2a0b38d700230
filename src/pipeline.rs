//! scenario → (schedule) → optimizer → plan → verifier: what `coplan plan` runs.

use crate::admm::{self, problem, Progress, Settings, Solution};
use crate::geometry::Vec3;
use crate::objective::{exploration::FieldUncertainty, length::SquaredLength, Objective, Sum};
use crate::plan::{
    point_to_vec, AgentTrajectory, LoadedPlan, PlanFile, ReachabilityInterval, RealizedObservation,
    SolverBlock, PLAN_FORMAT,
};
use crate::scenario::{Formulation, ObjectiveKind, Scenario};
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
        ObjectiveKind::Exploration => Box::new(Sum::new(vec![
            Box::new(FieldUncertainty::new(s)),
            Box::new(SquaredLength {
                weight: s.objective.length_weight,
                ..length
            }),
        ])),
    }
}

/// The plan's `reachability` block as the verifier computed it.
pub fn reachability_block(s: &Scenario, report: &Report) -> Vec<ReachabilityInterval> {
    report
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
        .collect()
}

/// A loaded plan with its `observations` and `reachability` replaced by what the verifier
/// derives from the scenario and the trajectories (what `coplan render` draws: never a stale or
/// forged block of the file).
pub fn verified_plan(s: &Scenario, loaded: &LoadedPlan, tol: f64) -> (PlanFile, Report) {
    let report = verify::audit(s, loaded, tol);
    let mut file = loaded.file.clone();
    file.reachability = reachability_block(s, &report);
    file.observations = report
        .observations
        .iter()
        .flatten()
        .filter(|o| o.by != "base")
        .map(|o| RealizedObservation {
            agent: s.agents[o.agent].name.clone(),
            by: o.by.clone(),
            step: o.step,
        })
        .collect();
    (file, report)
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
    file.reachability = reachability_block(s, &report);
    let verdict = report.verdict();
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
        refine_rounds: sol.refine_rounds,
        objective_admm: Some(sol.objective_admm).filter(|v| v.is_finite()),
        diagnosis: diagnose(s, &report),
    });
    (file, report)
}

/// Where an optimizer attempt starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// The caller's trajectories (`--init`, or the grid planner's).
    Given,
    /// The obstacle-aware routes of [`problem::initial_guess`].
    Routes,
    /// [`crate::refine::timed_initial_guess`] from the routes.
    Timed,
}

/// What blocks a plan that falls short, in words a user can act on: which constraint, which
/// agent, at what time, and what would help. Empty for a secure plan.
pub fn diagnose(s: &Scenario, report: &Report) -> Vec<String> {
    let t = |j: usize| j as f64 * s.dt;
    let mut out: Vec<String> = report
        .failures()
        .map(|c| {
            let hint = match c.kind {
                "speed" => "the agent cannot keep up: a wider window, a later or nearer waypoint, or a higher vmax would help",
                "co-observation" => "the two agents never come within observation_radius in the window: widen the window, raise observation_radius, or start them nearer",
                "sensor" => "the agent never passes within the sensor's radius in its window: widen the window or move the sensor",
                "waypoint" => "the waypoint is not reached in its window: widen the window or give it a radius",
                "obstacle" | "segment" => "the path is squeezed against an obstacle: more steps (shorter segments), a wider passage, or a smaller margin would help",
                "boundary" => "the path is pushed out of the boundary: check that the windows' meeting points are inside it",
                "claimed observation" => "the plan claims an observation the scenario does not schedule: it is not counted",
                "start" | "goal" => "the trajectory does not start or end where the scenario says",
                _ => "",
            };
            format!("{} (short by {:.2e} m): {hint}", c.label, -c.margin)
        })
        .collect();
    for i in report.intervals.iter().filter(|i| i.focal_margin <= 0.0) {
        let zone = i
            .nearest_zone
            .map(|z| s.forbidden[z].name.as_str())
            .unwrap_or("a forbidden zone");
        out.push(format!(
            "{} can reach {zone} unobserved between t = {:.2} s and t = {:.2} s (steps {}-{}, margin {:.3} m): an extra co-observation or sensor window between those times, shorter windows, or a lower vmax would close it",
            s.agents[i.agent].name,
            t(i.from_step),
            t(i.to_step),
            i.from_step,
            i.to_step,
            i.focal_margin
        ));
    }
    out
}

/// Runs the optimizer: ADMM, then the convex-concave refinement ([`crate::refine`]).
///
/// Without `init`, up to two starts are tried, the second only when the first ends short of
/// the tolerance: for the `length` objective the timed initial guess first, then the plain
/// routes; for exploration the other way round (the timed guess is a shortest-path one, a
/// poor start for covering the field). When ADMM from the first start stops short, the second
/// start's ADMM runs before the first result is refined: the refinement of a result short of
/// the tolerance (with its window repair) is the costly part, and it is spent only when the
/// second start does not converge either (on a fleet of 100 robots × 400 steps the whole plan
/// took 540 s with the repair first, 152 s without). The refinement always runs: it enforces
/// the straight segments' clearance of obstacles (ADMM constrains the steps only), repairs an ADMM result
/// short of the tolerance, and reaches the local optimum ADMM only approaches (exactly for
/// `length`; eight rounds of a trust-region polish for exploration).
///
/// A scenario whose agents form independent teams ([`crate::teams`]: no co-observation chain
/// between them, no separation, the `length` objective) is solved team by team, the teams
/// concurrently, and merged.
pub fn optimize(
    s: &Scenario,
    settings: &Settings,
    init: Option<&[Vec3]>,
    progress: impl FnMut(&Progress) + Send,
) -> Result<Solution, admm::SolveError> {
    match crate::teams::independent_teams(s) {
        Some(teams) => optimize_teams(s, settings, init, progress, &teams),
        None => optimize_together(s, settings, init, progress),
    }
}

/// [`optimize`] of independent teams: each its own scenario, solved concurrently (rayon),
/// merged in team order (deterministic: each team's solve is).
fn optimize_teams(
    s: &Scenario,
    settings: &Settings,
    init: Option<&[Vec3]>,
    progress: impl FnMut(&Progress) + Send,
    teams: &[Vec<usize>],
) -> Result<Solution, admm::SolveError> {
    use rayon::prelude::*;
    let t0 = std::time::Instant::now();
    let progress = std::sync::Mutex::new(progress);
    let parts = teams
        .par_iter()
        .map(|team| {
            let sub = crate::teams::team_scenario(s, team);
            let sub_init = init.map(|x| crate::teams::team_positions(s, team, x));
            optimize_together(&sub, settings, sub_init.as_deref(), |p| {
                if let Ok(mut report) = progress.lock() {
                    report(p);
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut sol = crate::teams::merge(s, teams, parts);
    sol.seconds = t0.elapsed().as_secs_f64();
    Ok(sol)
}

/// [`optimize`] of the whole scenario as one problem.
fn optimize_together(
    s: &Scenario,
    settings: &Settings,
    init: Option<&[Vec3]>,
    mut progress: impl FnMut(&Progress) + Send,
) -> Result<Solution, admm::SolveError> {
    let objective = objective_for(s);
    let t0 = std::time::Instant::now();
    if let (Some(init), true) = (init, settings.warm_refine && settings.refine) {
        if let Some(mut sol) = warm_start(s, settings, objective.as_ref(), init)? {
            sol.seconds = t0.elapsed().as_secs_f64();
            return Ok(sol);
        }
    }
    let starts = match (
        init.is_some(),
        settings.timed_initial_guess,
        s.objective.kind,
    ) {
        (true, _, _) => vec![Start::Given],
        (false, false, _) => vec![Start::Routes],
        (false, true, ObjectiveKind::Length) => vec![Start::Timed, Start::Routes],
        (false, true, ObjectiveKind::Exploration) => vec![Start::Routes, Start::Timed],
    };
    let objective = objective.as_ref();
    let (mut best, mut deferred): (Option<Solution>, Vec<Solution>) = (None, Vec::new());
    let n_starts = starts.len();
    for (i, start) in starts.into_iter().enumerate() {
        let mut sol = admm_from(s, settings, objective, start, init, &mut progress)?;
        // an ADMM run short of the tolerance is refined (and its windows repaired, the costly
        // part) only when no later start converges
        let short = !matches!(
            sol.status,
            admm::SolverStatus::Converged | admm::SolverStatus::TimeLimit
        );
        if short && i + 1 < n_starts {
            deferred.push(sol);
            continue;
        }
        refine_timed(s, settings, objective, &mut sol)?;
        if keep_better(&mut best, sol) {
            break;
        }
    }
    for mut sol in deferred {
        if best
            .as_ref()
            .is_some_and(|b| b.status == admm::SolverStatus::Converged)
        {
            break;
        }
        refine_timed(s, settings, objective, &mut sol)?;
        if keep_better(&mut best, sol) {
            break;
        }
    }
    let mut sol = best.expect("at least one start");
    sol.seconds = t0.elapsed().as_secs_f64();
    Ok(sol)
}

/// The initial guess of `start` and ADMM from it.
fn admm_from(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    start: Start,
    init: Option<&[Vec3]>,
    progress: &mut (impl FnMut(&Progress) + Send),
) -> Result<Solution, admm::SolveError> {
    let t_init = std::time::Instant::now();
    let (initial, choices) = match start {
        Start::Given => (init.expect("given").to_vec(), None),
        Start::Routes => (problem::initial_guess(s), None),
        Start::Timed => {
            // ADMM starts from the window steps the guess was built for
            let ch = crate::refine::balanced_choices(s);
            let guess = crate::refine::timed_initial_guess(s, &problem::meeting_guess(s, &ch), &ch);
            (guess, Some(ch))
        }
    };
    let initial_guess = t_init.elapsed().as_secs_f64();
    let mut sol = admm::solve_from(s, settings, objective, &initial, choices.as_ref(), progress)?;
    sol.times.initial_guess = initial_guess;
    Ok(sol)
}

/// [`refine_solution`], its time added to the solution's.
fn refine_timed(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    sol: &mut Solution,
) -> Result<(), admm::SolveError> {
    let t = std::time::Instant::now();
    refine_solution(s, settings, objective, sol, None)?;
    sol.times.refinement += t.elapsed().as_secs_f64();
    Ok(())
}

/// Keeps `sol` in `best` when it is better (converged over not, then the smaller violation);
/// true when the search is over (`sol` converged or hit the time limit).
fn keep_better(best: &mut Option<Solution>, sol: Solution) -> bool {
    let ok = |x: &Solution| x.status == admm::SolverStatus::Converged;
    let better = match best.as_ref() {
        None => true,
        Some(b) => {
            (ok(&sol) && !ok(b)) || (ok(&sol) == ok(b) && sol.max_violation < b.max_violation)
        }
    };
    let done = ok(&sol) || sol.status == admm::SolverStatus::TimeLimit;
    if better {
        *best = Some(sol);
    }
    done
}

/// A warm start from a plan close to the answer (a re-plan after a small change): the
/// refinement straight from `init`, with each window's step the one nearest its set at
/// `init` (what ADMM's first iteration would choose) or, where that leaves an interval
/// uncleared, the one [`crate::refine::warm_choices`] restores. First only the agents the change
/// touches move ([`agents_to_replan`]: those whose start or goal moved or whose constraints
/// `init` breaks, and their schedule partners), the others stay as they were; when that does
/// not reach the tolerance, every agent moves. When no agent is touched, `init` is the plan.
/// `None` when neither reaches the tolerance; [`optimize`] then runs ADMM from `init`.
fn warm_start(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    init: &[Vec3],
) -> Result<Option<Solution>, admm::SolveError> {
    let t = std::time::Instant::now();
    let (positions, choices, moving) = warm_point(s, settings, init);
    let n_moving = moving.iter().filter(|&&m| m).count();
    let mut grad = vec![Vec3::zeros(); positions.len()];
    let value = objective.value_gradient(&positions, &mut grad);
    let start = Solution {
        observations: problem::observations_of(s, &choices),
        positions,
        status: admm::SolverStatus::Stalled,
        iterations: 0,
        polish_iterations: 0,
        seconds: 0.0,
        objective: value,
        max_violation: f64::INFINITY,
        primal_residual: f64::INFINITY,
        dual_residual: 0.0,
        worst: None,
        choices,
        refine_rounds: 0,
        objective_admm: value,
        times: Default::default(),
    };
    let initial_guess = t.elapsed().as_secs_f64();
    if n_moving == 0 {
        // `init` meets every constraint of `s`: it is the plan (a change that only relaxes
        // the scenario is not re-optimized; a cold run does that)
        let mut sol = start;
        sol.status = admm::SolverStatus::Converged;
        sol.max_violation =
            crate::refine::max_violation(s, &sol.positions, &sol.choices, settings.reachability);
        (sol.primal_residual, sol.dual_residual) = (sol.max_violation, 0.0);
        sol.times.initial_guess = initial_guess;
        return Ok(Some(sol));
    }
    let local = (n_moving < s.agents.len()).then_some(moving);
    // the touched agents first (when not all), then every agent
    for moving in local.into_iter().map(Some).chain([None]) {
        let t = std::time::Instant::now();
        let mut sol = start.clone();
        refine_solution(s, settings, objective, &mut sol, moving)?;
        sol.times.initial_guess = initial_guess;
        sol.times.refinement = t.elapsed().as_secs_f64();
        // no ADMM ran: its residuals are the refinement's violation and zero
        (sol.primal_residual, sol.dual_residual) = (sol.max_violation, 0.0);
        if sol.status == admm::SolverStatus::Converged {
            return Ok(Some(sol));
        }
    }
    Ok(None)
}

/// The agents a re-plan from `init` (`optimize` with `init`) moves first: those whose start or
/// goal moved or whose constraints `init` breaks in `s`, and their schedule partners; the
/// others keep their trajectories unless that local re-plan falls short. All false: `init`
/// already meets every constraint of `s` with the same endpoints, and is kept as it is.
pub fn agents_to_replan(s: &Scenario, settings: &Settings, init: &[Vec3]) -> Vec<bool> {
    warm_point(s, settings, init).2
}

/// A warm start's point (`init` with the scenario's start and goal), its window steps
/// (each window's nearest step, then [`crate::refine::warm_choices`]) and the agents it moves
/// ([`crate::refine::agents_to_replan`]).
fn warm_point(
    s: &Scenario,
    settings: &Settings,
    init: &[Vec3],
) -> (Vec<Vec3>, crate::refine::Choices, Vec<bool>) {
    let positions = problem::with_endpoints(s, init);
    let choices = problem::choices(s, &problem::base_constraints(s, &positions));
    let choices = if settings.reachability {
        crate::refine::warm_choices(s, &positions, choices, settings.tolerance)
    } else {
        choices
    };
    // an agent whose start or goal is not where `init` has it is re-planned, even when the
    // new endpoint breaks no constraint (a moved goal within one step's reach)
    let n = s.steps + 1;
    let moved: Vec<bool> = (0..s.agents.len())
        .map(|a| {
            init[a * n] != positions[a * n] || init[a * n + s.steps] != positions[a * n + s.steps]
        })
        .collect();
    let moving = crate::refine::agents_to_replan(
        s,
        &positions,
        &choices,
        settings.reachability,
        settings.tolerance,
        moved,
    );
    (positions, choices, moving)
}

/// The refinement step of [`optimize`], in place.
/// `moving` restricts it to some agents (a local re-plan), `None` moves every agent.
fn refine_solution(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    sol: &mut Solution,
    moving: Option<Vec<bool>>,
) -> Result<(), admm::SolveError> {
    if !settings.refine || sol.status == admm::SolverStatus::TimeLimit {
        return Ok(());
    }
    let refine_settings = crate::refine::RefineSettings {
        reachability: settings.reachability,
        moving_agents: moving,
        ..match s.objective.kind {
            ObjectiveKind::Length => Default::default(),
            // the exploration objective's quadratic model is only its length part: a few
            // rounds (segments, feasibility, a polish), with a looser stopping test
            ObjectiveKind::Exploration => crate::refine::RefineSettings {
                max_rounds: 8,
                rel_tol: 1e-4,
                ..Default::default()
            },
        }
    };
    let mut refined =
        crate::refine::refine(s, objective, &sol.positions, &sol.choices, &refine_settings)?;
    if refined.max_slack > settings.tolerance && settings.reachability {
        let (r, ch) = crate::refine::repair_windows(
            s,
            objective,
            refined,
            &sol.choices,
            &refine_settings,
            40,
        )?;
        refined = r;
        sol.observations = problem::observations_of(s, &ch);
        sol.choices = ch;
    }
    if refined.max_slack.is_finite() {
        sol.positions = refined.positions;
        sol.objective = refined.objective;
        sol.refine_rounds = refined.rounds;
        sol.max_violation = refined.max_slack;
        sol.status = if refined.max_slack <= settings.tolerance {
            admm::SolverStatus::Converged
        } else {
            admm::SolverStatus::Stalled
        };
    }
    Ok(())
}

/// What the schedule step of `coplan plan` did.
#[derive(Clone, Debug)]
pub enum ScheduleStep {
    /// The scenario has its own `[[schedule]]`.
    Given,
    /// The grid planner found a schedule; it is now in the scenario.
    Planned(crate::schedule::GridPlan),
    /// The grid planner proved that none exists within the horizon.
    Infeasible(crate::schedule::Infeasible),
    /// The grid planner could not run (e.g. a 3-D scenario); the agents are observed at start
    /// and goal only.
    Unavailable(crate::schedule::ScheduleError),
}

/// The schedule step's outcome and the initial trajectories it proposes.
#[derive(Clone, Debug)]
pub struct ScheduleResult {
    /// What happened.
    pub step: ScheduleStep,
    /// The grid plan's trajectories (agent-major), when it found one.
    pub trajectories: Option<Vec<Vec3>>,
}

/// The schedule step of `coplan plan`: when `s` has no `[[schedule]]`, run the grid planner and
/// put its schedule into `s`.
pub fn schedule_if_needed(s: &mut Scenario) -> ScheduleResult {
    if !s.schedule.is_empty() {
        return ScheduleResult {
            step: ScheduleStep::Given,
            trajectories: None,
        };
    }
    match crate::schedule::plan_schedule(s, &Default::default()) {
        Ok(crate::schedule::ScheduleOutcome::Found(gp)) => {
            crate::schedule::apply(s, &gp);
            let trajectories = Some(gp.trajectories(s));
            ScheduleResult {
                step: ScheduleStep::Planned(gp),
                trajectories,
            }
        }
        Ok(crate::schedule::ScheduleOutcome::Infeasible(inf)) => ScheduleResult {
            step: ScheduleStep::Infeasible(inf),
            trajectories: None,
        },
        Err(e) => ScheduleResult {
            step: ScheduleStep::Unavailable(e),
            trajectories: None,
        },
    }
}

/// The overrides `coplan plan` takes on its command line and the Python package takes as
/// keywords; `None` keeps the scenario's default ([`Settings::for_scenario`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanOptions {
    /// Enforce the reachability constraints (`Some(false)`: `--no-reachability`).
    pub reachability: Option<bool>,
    /// The reachability map (`--formulation`).
    pub formulation: Option<Formulation>,
    /// Wall-clock limit of the optimizer, seconds (`--time-limit`).
    pub time_limit: Option<f64>,
    /// ADMM iteration limit (`--max-iterations`).
    pub max_iterations: Option<usize>,
    /// The screening distance, metres; infinite carries every constraint (`--screening`).
    pub screening: Option<f64>,
    /// The constraint tolerance of ADMM and the final audit, metres (`--tol`).
    pub tolerance: Option<f64>,
}

impl PlanOptions {
    /// The optimizer's settings: the scenario's defaults, then these overrides, validated.
    pub fn settings(&self, s: &Scenario) -> Result<Settings, admm::SettingsError> {
        let mut settings = Settings::for_scenario(s);
        settings.reachability = s.security.reachability && self.reachability.unwrap_or(true);
        // the balanced window steps are part of the security machinery: the baseline of
        // ref. [9] starts from the plain routes
        settings.timed_initial_guess = settings.reachability;
        settings.time_limit = self.time_limit;
        if let Some(n) = self.max_iterations {
            settings.max_iterations = n;
        }
        if let Some(r) = self.screening {
            settings.screening = r;
        }
        if let Some(t) = self.tolerance {
            settings.tolerance = t;
        }
        if let Some(f) = self.formulation {
            settings.formulation = f;
        }
        settings.validate()?;
        Ok(settings)
    }

    /// The audit's tolerance: [`PlanOptions::tolerance`] or 1e-4 m.
    pub fn audit_tolerance(&self) -> f64 {
        self.tolerance.unwrap_or(1e-4)
    }
}

/// What [`plan`] reports as it runs.
pub enum PlanEvent<'a> {
    /// The schedule step is done (the scenario now holds the grid planner's schedule, if any).
    Scheduled(&'a ScheduleStep, &'a Scenario),
    /// One optimizer iteration.
    Iteration(&'a Progress),
}

/// Everything `coplan plan` computes.
#[derive(Clone, Debug)]
pub struct Planned {
    /// What the schedule step did.
    pub schedule: ScheduleStep,
    /// The optimizer's result.
    pub solution: Solution,
    /// The plan file, with its verdict from the independent verifier.
    pub file: PlanFile,
    /// The independent verifier's report on the plan.
    pub report: Report,
}

impl Planned {
    /// Every constraint met and secure, and no proof that no secure schedule exists.
    pub fn secure(&self) -> bool {
        self.report.constraints_ok()
            && self.report.secure()
            && !matches!(self.schedule, ScheduleStep::Infeasible(_))
    }
}

/// The whole `coplan plan` pipeline: the grid planner when `s` has no `[[schedule]]` (its
/// schedule goes into `s`, its trajectories are the initial guess unless `init` is given), the
/// optimizer, the plan file and the independent verifier (constraint tolerance `tol`).
///
/// ```
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
/// let mut s = coplan::scenario::Scenario::from_file(&path)?;
/// let settings = coplan::admm::Settings::for_scenario(&s);
/// let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {})?;
/// assert!(planned.secure());
/// println!("{}", planned.file.to_json());
/// # Ok(())
/// # }
/// ```
pub fn plan(
    s: &mut Scenario,
    settings: &Settings,
    init: Option<&[Vec3]>,
    tol: f64,
    mut on: impl FnMut(PlanEvent) + Send,
) -> Result<Planned, admm::SolveError> {
    let scheduled = schedule_if_needed(s);
    on(PlanEvent::Scheduled(&scheduled.step, s));
    // the grid plan's trajectories are a coarse start for ADMM, not a plan to re-plan from
    let warm = Settings {
        warm_refine: settings.warm_refine && init.is_some(),
        ..settings.clone()
    };
    let init = init.map(<[Vec3]>::to_vec).or(scheduled.trajectories);
    let solution = optimize(s, &warm, init.as_deref(), |p| on(PlanEvent::Iteration(p)))?;
    let (file, report) = plan_file(s, &solution, settings, tol);
    Ok(Planned {
        schedule: scheduled.step,
        solution,
        file,
        report,
    })
}
