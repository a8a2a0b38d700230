//! scenario → (schedule) → optimizer → plan → verifier: what `coplan plan` runs.

use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::plan::{
    point_to_vec, AgentTrajectory, LoadedPlan, PlanFile, ReachabilityInterval, RealizedObservation,
    SolverBlock, PLAN_FORMAT,
};
use crate::scenario::{Formulation, Scenario};
use crate::solve::admm::{self, Progress};
use crate::solve::outcome::{Outcome, PhaseRecord, PlanStatus};
use crate::solve::problem::{with_endpoints, Problem};
use crate::solve::OptimizeError;
use crate::solve::Settings;
use crate::verify::{self, Report};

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

/// The plan's `solver` block: how the optimizer ended, and the audit's verdict and margins.
fn solver_block(s: &Scenario, sol: &Outcome, settings: &Settings, report: &Report) -> SolverBlock {
    let verdict = report.verdict();
    let worst = report.worst_margin();
    let admm = sol.admm.as_ref();
    SolverBlock {
        converged: sol.converged(),
        iterations: sol.admm_iterations(),
        seconds: sol.seconds,
        objective: sol.objective,
        max_violation: sol.max_violation,
        status: sol.status.as_str().into(),
        admm_status: admm.map(|a| a.status.as_str().into()),
        primal_residual: admm.map(|a| a.primal_residual),
        dual_residual: admm.map(|a| a.dual_residual),
        polish_iterations: admm.map_or(0, |a| a.polish_iterations),
        formulation: match settings.admm.formulation {
            crate::scenario::Formulation::Paper => "paper".into(),
            crate::scenario::Formulation::Focal => "focal".into(),
        },
        reachability: settings.admm.reachability,
        verdict: verdict.into(),
        margin_free: worst.is_finite().then_some(worst),
        margin_obstacles: Some(report.worst_obstacle_margin()).filter(|m| m.is_finite()),
        margin_strict: Some(report.worst_strict_margin()).filter(|m| m.is_finite()),
        security_margin: Some(s.security.margin),
        refine_rounds: sol.refine_rounds,
        objective_admm: admm.map(|a| a.objective).filter(|v| v.is_finite()),
        diagnosis: diagnose(s, report),
        decomposition: admm.map(|a| a.decomposition.as_str().into()),
        refinement_decomposition: sol.refine_decomposition.map(Into::into),
        start: None,
        phase_seconds: Some(crate::plan::PhaseSeconds {
            initial_guess: sol.times.initial_guess,
            admm: sol.times.admm,
            refinement: sol.times.refinement,
            other_starts: sol.times.other_starts,
        }),
        phases: sol.phases.iter().map(phase_entry).collect(),
    }
}

/// A phase record as the solver block writes it.
fn phase_entry(p: &PhaseRecord) -> crate::plan::PhaseEntry {
    let admm = p.phase != "refinement";
    crate::plan::PhaseEntry {
        attempt: String::new(),
        start: p.start.into(),
        phase: p.phase.into(),
        stopped: p.reason.into(),
        iteration: admm.then_some(p.count),
        rounds: (!admm).then_some(p.count),
        violation: p.violation,
        violation_by_kind: p.kinds.iter().map(|(k, v)| ((*k).into(), *v)).collect(),
    }
}

/// The plan file of a solution, with its reachability intervals and solver block (verdict from
/// the independent audit).
pub fn plan_file(s: &Scenario, sol: &Outcome, settings: &Settings, tol: f64) -> (PlanFile, Report) {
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
    list_counted_observations(s, &report, &mut file.observations);
    file.reachability = reachability_block(s, &report);
    file.solver = Some(solver_block(s, sol, settings, &report));
    (file, report)
}

/// Where an optimizer attempt starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// The caller's trajectories (`--init`, or the grid planner's).
    Given,
    /// The obstacle-aware routes of [`crate::solve::guess::initial_guess`].
    Routes,
    /// [`crate::solve::guess::timed_initial_guess`] from the routes.
    Timed,
}

impl Start {
    /// The solver block's word for it (`phases[].start`).
    fn as_str(self) -> &'static str {
        match self {
            Start::Given => "given",
            Start::Routes => "routes",
            Start::Timed => "timed",
        }
    }
}

/// Appends to the plan's `observations` every observation the verifier counted that the list
/// lacks (agent and step), so that every reachability interval the plan lists ends at a listed
/// observation: a sensor without an `agents` list requires nobody, but an agent it sees in
/// range is observed there, and the verifier splits the agent's interval at that step. The
/// claims added are exactly the counted ones, so the audit's counting and verdict are the same
/// with them.
fn list_counted_observations(
    s: &Scenario,
    report: &Report,
    observations: &mut Vec<RealizedObservation>,
) {
    let mut listed: std::collections::HashSet<(String, usize)> = observations
        .iter()
        .map(|o| (o.agent.clone(), o.step))
        .collect();
    for counted in report.observations.iter().flatten() {
        let name = &s.agents[counted.agent].name;
        if counted.by != "base" && listed.insert((name.clone(), counted.step)) {
            observations.push(RealizedObservation {
                agent: name.clone(),
                by: counted.by.clone(),
                step: counted.step,
            });
        }
    }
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
                "claimed observation" => "the plan lists an observation that the scenario does not schedule or the trajectories do not realize: it is not counted",
                "start" | "goal" => "the trajectory does not start or end where the scenario says",
                _ => "",
            };
            if c.margin.is_finite() {
                format!("{} (short by {:.2e} m): {hint}", c.label, -c.margin)
            } else {
                format!("{}: {hint}", c.label)
            }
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

/// Runs the optimizer: ADMM, then the convex-concave refinement ([`crate::solve::refine`]).
///
/// Without `init`, up to two starts are tried, the second only when the first ends short of
/// the tolerance: for the `length` objective the timed initial guess first, then the plain
/// routes; for exploration the other way round (the timed guess is a shortest-path one, a
/// poor start for covering the field). When ADMM from the first start stops short, the second
/// start's ADMM runs before the first result is refined: the refinement of a result short of
/// the tolerance (with its window repair) is the costly part, and it is spent only when the
/// second start does not converge either (on a fleet of 100 robots × 400 steps the whole plan
/// took 540 s with the repair first, 152 s without). The refinement runs after every ADMM
/// run: it enforces the straight segments' clearance of obstacles (ADMM constrains the steps
/// only), repairs an ADMM result short of the tolerance, and reaches the local optimum ADMM
/// only approaches (exactly for `length`; eight rounds of a trust-region polish for
/// exploration). When the timed guess's own SOCP round certifies it optimal
/// ([`crate::solve::refine::Refined::certified`]), it is the plan, and neither ADMM nor the
/// refinement runs.
///
/// A scenario whose agents form independent teams ([`crate::solve::teams`]: no co-observation chain
/// between them, no separation, the `length` objective) is solved team by team, the teams
/// concurrently, and merged.
pub fn optimize(
    s: &Scenario,
    settings: &Settings,
    init: Option<&[Vec3]>,
    progress: impl FnMut(&Progress) + Send,
) -> Result<Outcome, OptimizeError> {
    let objective = crate::objective::for_scenario(s);
    optimize_with(s, settings, objective.as_ref(), init, progress)
}

/// [`optimize`] with the caller's objective instead of the scenario's: the same starts, the
/// refinement (its model exact when [`Objective::exact_quadratic_model`]) and the split into
/// teams (when [`Objective::for_agents`] gives each team's share).
pub fn optimize_with(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    init: Option<&[Vec3]>,
    progress: impl FnMut(&Progress) + Send,
) -> Result<Outcome, OptimizeError> {
    match crate::solve::teams::independent_teams(s, objective) {
        Some(teams) => optimize_teams(s, settings, objective, init, progress, &teams),
        None => optimize_together(s, settings, objective, init, progress),
    }
}

/// [`optimize`] of independent teams: each its own scenario, solved concurrently (rayon),
/// merged in team order (deterministic: each team's solve is).
fn optimize_teams(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    init: Option<&[Vec3]>,
    progress: impl FnMut(&Progress) + Send,
    teams: &[Vec<usize>],
) -> Result<Outcome, OptimizeError> {
    use rayon::prelude::*;
    let t0 = std::time::Instant::now();
    let progress = std::sync::Mutex::new(progress);
    let parts = teams
        .par_iter()
        .map(|team| {
            let sub = crate::solve::teams::team_scenario(s, team);
            let sub_init = init.map(|x| crate::solve::teams::team_positions(s, team, x));
            let sub_objective = objective.for_agents(team).expect("a separable objective");
            optimize_together(
                &sub,
                settings,
                sub_objective.as_ref(),
                sub_init.as_deref(),
                |p| {
                    if let Ok(mut report) = progress.lock() {
                        report(p);
                    }
                },
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut sol = crate::solve::teams::merge(s, objective, teams, parts);
    sol.seconds = t0.elapsed().as_secs_f64();
    Ok(sol)
}

/// [`optimize`] of the whole scenario as one problem.
fn optimize_together(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    init: Option<&[Vec3]>,
    mut progress: impl FnMut(&Progress) + Send,
) -> Result<Outcome, OptimizeError> {
    let t0 = std::time::Instant::now();
    let problem = &Problem::new(s);
    if let (Some(init), true) = (init, settings.warm_refine && settings.refine) {
        if let Some(mut sol) = warm_start(problem, settings, objective, init)? {
            sol.seconds = t0.elapsed().as_secs_f64();
            return Ok(sol);
        }
    }
    // a shortest-path start suits an objective whose model is exact (length); exploration
    // covers the field better from the plain routes
    let starts = match (
        init.is_some(),
        settings.timed_initial_guess,
        objective.exact_quadratic_model(),
    ) {
        (true, _, _) => vec![Start::Given],
        (false, false, _) => vec![Start::Routes],
        (false, true, true) => vec![Start::Timed, Start::Routes],
        (false, true, false) => vec![Start::Routes, Start::Timed],
    };
    let (mut best, mut deferred): (Option<Outcome>, Vec<Outcome>) = (None, Vec::new());
    // every phase of every start, in the order they ran (the plan's `solver.phases`)
    let mut phases = Vec::new();
    let n_starts = starts.len();
    for (i, start) in starts.into_iter().enumerate() {
        let mut sol = match admm_from(problem, settings, objective, start, init, &mut progress)? {
            Attempt::Certified(mut sol) => {
                // the timed guess is the global minimum: ADMM and the refinement could not
                // improve on it
                sol.seconds = t0.elapsed().as_secs_f64();
                phases.append(&mut sol.phases);
                sol.phases = phases;
                return Ok(sol);
            }
            Attempt::Admm(sol) => sol,
        };
        phases.extend(sol.phases.iter().cloned());
        // an ADMM run short of the tolerance is refined (and its windows repaired, the costly
        // part) only when no later start converges
        let short = !matches!(sol.status, PlanStatus::Converged | PlanStatus::TimeLimit);
        if short && i + 1 < n_starts {
            deferred.push(sol);
            continue;
        }
        refine_timed(problem, settings, objective, &mut sol)?;
        phases.extend(sol.phases.last().cloned());
        if keep_better(&mut best, sol) {
            break;
        }
    }
    for mut sol in deferred {
        if best
            .as_ref()
            .is_some_and(|b| b.status == PlanStatus::Converged)
        {
            break;
        }
        refine_timed(problem, settings, objective, &mut sol)?;
        phases.extend(sol.phases.last().cloned());
        if keep_better(&mut best, sol) {
            break;
        }
    }
    let mut sol = best.expect("at least one start");
    sol.phases = phases;
    sol.seconds = t0.elapsed().as_secs_f64();
    let kept = sol.times.initial_guess + sol.times.admm + sol.times.refinement;
    sol.times.other_starts = (sol.seconds - kept).max(0.0);
    Ok(sol)
}

/// What [`admm_from`] ended with.
enum Attempt {
    /// The timed initial guess, certified optimal
    /// ([`crate::solve::refine::Refined::certified`]: the run's objective has an exact model,
    /// every constraint is met and no row that depends on the linearization point or on a
    /// window's chosen step binds): the plan, without ADMM or the refinement.
    Certified(Outcome),
    /// ADMM's result, to be refined.
    Admm(Outcome),
}

/// The certified timed guess `refined` (found under the window steps `ch`) as the optimizer's
/// result.
fn certified_outcome(
    problem: &Problem,
    ch: crate::solve::choices::Choices,
    refined: crate::solve::refine::Refined,
    initial_guess: f64,
) -> Outcome {
    let times = crate::solve::admm::PhaseTimes {
        initial_guess,
        ..Default::default()
    };
    Outcome {
        refine_decomposition: refined.decomposition(),
        observations: crate::solve::choices::observations_of(problem.scenario, &ch),
        positions: refined.positions,
        choices: ch,
        status: PlanStatus::Converged,
        objective: refined.objective,
        max_violation: refined.max_slack,
        phases: vec![PhaseRecord {
            start: Start::Timed.as_str(),
            phase: "refinement",
            reason: "certified",
            count: refined.rounds,
            violation: refined.max_slack,
            kinds: Vec::new(),
        }],
        refine_rounds: refined.rounds,
        seconds: 0.0,
        times,
        admm: None,
    }
}

/// The initial guess of `start` and ADMM from it; no ADMM when the timed guess is certified
/// optimal and the refinement is on (off, the caller asked for ADMM's answer).
fn admm_from(
    problem: &Problem,
    settings: &Settings,
    objective: &dyn Objective,
    start: Start,
    init: Option<&[Vec3]>,
    progress: &mut (impl FnMut(&Progress) + Send),
) -> Result<Attempt, OptimizeError> {
    use crate::solve::guess::{self, TimedGuess};
    let t_init = std::time::Instant::now();
    let (initial, choices) = match start {
        Start::Given => (init.expect("given").to_vec(), None),
        Start::Routes => (guess::initial_guess(problem), None),
        Start::Timed => {
            // ADMM starts from the window steps the guess was built for
            let ch = crate::solve::choices::balanced_choices(problem.scenario);
            let start = guess::meeting_guess(problem, &ch);
            let timed = guess::timed_initial_guess(problem, &start, &ch, objective);
            crate::solve::return_freed_memory();
            // (the certificate is about the guess's objective: the run's only when exact)
            match timed {
                TimedGuess::Refined(r)
                    if r.certified && settings.refine && objective.exact_quadratic_model() =>
                {
                    let t = t_init.elapsed().as_secs_f64();
                    return Ok(Attempt::Certified(certified_outcome(problem, ch, r, t)));
                }
                timed => (timed.into_positions(), Some(ch)),
            }
        }
    };
    let initial_guess = t_init.elapsed().as_secs_f64();
    let sol = admm::solve(
        problem,
        &settings.admm,
        objective,
        &initial,
        choices.as_ref(),
        progress,
    )?;
    crate::solve::return_freed_memory();
    let mut sol = Outcome::from_admm(sol, start.as_str());
    sol.times.initial_guess = initial_guess;
    Ok(Attempt::Admm(sol))
}

/// [`refine_solution`], its time added to the solution's.
fn refine_timed(
    problem: &Problem,
    settings: &Settings,
    objective: &dyn Objective,
    sol: &mut Outcome,
) -> Result<(), OptimizeError> {
    let t = std::time::Instant::now();
    refine_solution(problem, settings, objective, sol, None)?;
    sol.times.refinement += t.elapsed().as_secs_f64();
    Ok(())
}

/// Keeps `sol` in `best` when it is better (converged over not, then the smaller violation);
/// true when the search is over (`sol` converged or hit the time limit).
fn keep_better(best: &mut Option<Outcome>, sol: Outcome) -> bool {
    let ok = |x: &Outcome| x.status == PlanStatus::Converged;
    let better = match best.as_ref() {
        None => true,
        Some(b) => {
            (ok(&sol) && !ok(b)) || (ok(&sol) == ok(b) && sol.max_violation < b.max_violation)
        }
    };
    let done = ok(&sol) || sol.status == PlanStatus::TimeLimit;
    if better {
        *best = Some(sol);
    }
    done
}

/// A warm start from a plan close to the answer (a re-plan after a small change): the
/// refinement straight from `init`, with each window's step the one nearest its set at
/// `init` (what ADMM's first iteration would choose) or, where that leaves an interval
/// uncleared, the one [`crate::solve::refine::warm_choices`] restores. First only the agents the change
/// touches move ([`agents_to_replan`]: those whose start or goal moved or whose constraints
/// `init` breaks, and their schedule partners), the others stay as they were; when that does
/// not reach the tolerance, every agent moves. When no agent is touched, `init` is the plan.
/// `None` when neither reaches the tolerance; [`optimize`] then runs ADMM from `init`.
fn warm_start(
    problem: &Problem,
    settings: &Settings,
    objective: &dyn Objective,
    init: &[Vec3],
) -> Result<Option<Outcome>, OptimizeError> {
    let s = problem.scenario;
    let t = std::time::Instant::now();
    let (positions, choices, moving) = warm_point(problem, settings, init);
    let n_moving = moving.iter().filter(|&&m| m).count();
    let mut grad = vec![Vec3::zeros(); positions.len()];
    let value = objective.value_gradient(&positions, &mut grad);
    let start = Outcome {
        observations: crate::solve::choices::observations_of(s, &choices),
        positions,
        choices,
        status: PlanStatus::Stalled,
        objective: value,
        max_violation: f64::INFINITY,
        refine_rounds: 0,
        refine_decomposition: None,
        seconds: 0.0,
        times: Default::default(),
        admm: None,
        phases: Vec::new(),
    };
    let initial_guess = t.elapsed().as_secs_f64();
    if n_moving == 0 {
        // `init` meets every constraint of `s`: it is the plan (a change that only relaxes
        // the scenario is not re-optimized; a cold run does that)
        let mut sol = start;
        sol.status = PlanStatus::Converged;
        sol.max_violation = crate::solve::refine::max_violation(
            problem,
            &sol.positions,
            &sol.choices,
            settings.admm.reachability,
        );
        sol.times.initial_guess = initial_guess;
        return Ok(Some(sol));
    }
    let local = (n_moving < s.agents.len()).then_some(moving);
    // the touched agents first (when not all), then every agent
    for moving in local.into_iter().map(Some).chain([None]) {
        let t = std::time::Instant::now();
        let mut sol = start.clone();
        refine_solution(problem, settings, objective, &mut sol, moving)?;
        sol.times.initial_guess = initial_guess;
        sol.times.refinement = t.elapsed().as_secs_f64();
        if sol.status == PlanStatus::Converged {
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
    warm_point(&Problem::new(s), settings, init).2
}

/// A warm start's point (`init` with the scenario's start and goal), its window steps
/// (each window's nearest step, then [`crate::solve::refine::warm_choices`]) and the agents it moves
/// ([`crate::solve::refine::agents_to_replan`]).
fn warm_point(
    problem: &Problem,
    settings: &Settings,
    init: &[Vec3],
) -> (Vec<Vec3>, crate::solve::choices::Choices, Vec<bool>) {
    let s = problem.scenario;
    let positions = with_endpoints(s, init);
    let choices = admm::window_steps_at(problem, &positions);
    let choices = if settings.admm.reachability {
        crate::solve::refine::warm_choices(problem, &positions, choices, settings.admm.tolerance)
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
    let moving = crate::solve::refine::agents_to_replan(
        problem,
        &positions,
        &choices,
        settings.admm.reachability,
        settings.admm.tolerance,
        moved,
    );
    (positions, choices, moving)
}

/// The refinement step of [`optimize`], in place.
/// `moving` restricts it to some agents (a local re-plan), `None` moves every agent.
fn refine_solution(
    problem: &Problem,
    settings: &Settings,
    objective: &dyn Objective,
    sol: &mut Outcome,
    moving: Option<Vec<bool>>,
) -> Result<(), OptimizeError> {
    if !settings.refine || sol.status == PlanStatus::TimeLimit {
        measure_final(problem, settings, sol);
        return Ok(());
    }
    let s = problem.scenario;
    let refine_settings = crate::solve::refine::RefineSettings {
        reachability: settings.admm.reachability,
        moving_agents: moving,
        stop: settings.admm.stop.clone(),
        decomposition: settings.admm.decomposition,
        ..crate::solve::refine::RefineSettings::for_objective(objective)
    };
    let mut refined = crate::solve::refine::refine(
        problem,
        objective,
        &sol.positions,
        &sol.choices,
        &refine_settings,
    )?;
    if refined.max_slack > settings.admm.tolerance && settings.admm.reachability {
        let (r, ch) = crate::solve::refine::repair_windows(
            problem,
            objective,
            refined,
            &sol.choices,
            &refine_settings,
            crate::solve::refine::REPAIR_BUDGET,
        )?;
        refined = r;
        sol.observations = crate::solve::choices::observations_of(s, &ch);
        sol.choices = ch;
    }
    sol.phases.push(refinement_record(
        sol.phases.last().map_or("given", |p| p.start),
        &refined,
        &refine_settings,
        settings.admm.tolerance,
    ));
    if refined.max_slack.is_finite() {
        sol.refine_decomposition = refined.decomposition();
        sol.positions = refined.positions;
        sol.objective = refined.objective;
        sol.refine_rounds = refined.rounds;
        sol.max_violation = refined.max_slack;
        sol.status = if refined.max_slack <= settings.admm.tolerance {
            PlanStatus::Converged
        } else {
            PlanStatus::Stalled
        };
    } else {
        measure_final(problem, settings, sol);
    }
    Ok(())
}

/// The record of a refinement (with its window repair) of the start `start`.
fn refinement_record(
    start: &'static str,
    refined: &crate::solve::refine::Refined,
    settings: &crate::solve::refine::RefineSettings,
    tolerance: f64,
) -> PhaseRecord {
    let reason = if refined.certified {
        "certified"
    } else if refined.max_slack <= tolerance {
        "converged"
    } else if refined.rounds >= settings.max_rounds {
        "round_limit"
    } else {
        "stalled"
    };
    PhaseRecord {
        start,
        phase: "refinement",
        reason,
        count: refined.rounds,
        violation: refined.max_slack,
        kinds: Vec::new(),
    }
}

/// The final plan's own violation and status where the refinement did not measure them
/// (it did not run, or it failed): the optimizer's tightened constraints at the plan, every
/// one of them (ADMM's figure is of its screened, point-wise constraints). A plan that falls
/// short is `stalled` when ADMM thought it converged, else keeps ADMM's reason.
fn measure_final(problem: &Problem, settings: &Settings, sol: &mut Outcome) {
    sol.max_violation = crate::solve::refine::max_violation(
        problem,
        &sol.positions,
        &sol.choices,
        settings.admm.reachability,
    );
    if sol.max_violation <= settings.admm.tolerance {
        sol.status = PlanStatus::Converged;
    } else if sol.status == PlanStatus::Converged {
        sol.status = PlanStatus::Stalled;
    }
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
    /// The grid planner stopped at its time limit without an answer; the agents are observed
    /// at start and goal only.
    Stopped(crate::schedule::Stopped),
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
        Ok(crate::schedule::ScheduleOutcome::Stopped(stop)) => ScheduleResult {
            step: ScheduleStep::Stopped(stop),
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
    /// How ADMM's x-update treats the agents (`--decomposition`).
    pub decomposition: Option<admm::Decomposition>,
}

impl PlanOptions {
    /// The optimizer's settings: the scenario's defaults, then these overrides, validated.
    pub fn settings(&self, s: &Scenario) -> Result<Settings, admm::SettingsError> {
        let mut settings = Settings::for_scenario(s);
        settings.admm.reachability = s.security.reachability && self.reachability.unwrap_or(true);
        // the balanced window steps are part of the security machinery: the baseline of
        // ref. [9] starts from the plain routes
        settings.timed_initial_guess = settings.admm.reachability;
        settings.admm.time_limit = self.time_limit;
        if let Some(n) = self.max_iterations {
            settings.admm.max_iterations = n;
        }
        if let Some(r) = self.screening {
            settings.admm.screening = r;
        }
        if let Some(t) = self.tolerance {
            settings.admm.tolerance = t;
        }
        if let Some(f) = self.formulation {
            settings.admm.formulation = f;
        }
        if let Some(d) = self.decomposition {
            settings.admm.decomposition = d;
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
    pub solution: Outcome,
    /// The plan file, with its verdict from the independent verifier.
    pub file: PlanFile,
    /// The independent verifier's report on the plan.
    pub report: Report,
    /// Where the chain that gave the plan started (also the plan file's `solver.start`).
    pub start: ChainStart,
}

/// Where the chain that gave a plan started (the solver block's `start`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainStart {
    /// The optimizer's own starts (timed routes at balanced window steps, then plain routes).
    Optimizer,
    /// The caller's initial plan (`--init`).
    Init,
    /// The grid planner's plan of an unscheduled scenario.
    GridPlan,
    /// Grid paths that realize the scenario's own schedule
    /// ([`crate::schedule::realize_schedule`]).
    GridSchedule,
}

impl ChainStart {
    /// The plan file's word for it.
    pub fn as_str(self) -> &'static str {
        match self {
            ChainStart::Optimizer => "optimizer",
            ChainStart::Init => "init",
            ChainStart::GridPlan => "grid_plan",
            ChainStart::GridSchedule => "grid_schedule",
        }
    }
}

impl Planned {
    /// `self` started at `start` (its field and its solver block's `start`).
    fn started_at(mut self, start: ChainStart) -> Self {
        self.start = start;
        if let Some(block) = self.file.solver.as_mut() {
            block.start = Some(start.as_str().into());
        }
        self
    }

    /// Whether `self`, a re-plan of `other`, replaces it: secure and converged, or secure where
    /// `other` was not.
    fn better_than(&self, other: &Planned) -> bool {
        let rank = |p: &Planned| (p.secure(), p.solution.status == PlanStatus::Converged);
        rank(self) > rank(other)
    }

    /// Every constraint met and secure: the independent verifier's verdict on the plan. (The
    /// grid planner's proof that no schedule exists is about its grid, cell centres and whole
    /// ticks: a plan observed at start and goal only can still be secure, and then it is.)
    pub fn secure(&self) -> bool {
        self.report.constraints_ok() && self.report.secure()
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
/// let settings = coplan::solve::Settings::for_scenario(&s);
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
) -> Result<Planned, OptimizeError> {
    let scheduled = schedule_if_needed(s);
    on(PlanEvent::Scheduled(&scheduled.step, s));
    let t_optimizer = std::time::Instant::now();
    // the grid plan's trajectories are a coarse start for ADMM, not a plan to re-plan from
    let warm = Settings {
        warm_refine: settings.warm_refine && init.is_some(),
        ..settings.clone()
    };
    let grid = init.is_none().then_some(scheduled.trajectories).flatten();
    let init = init.map(<[Vec3]>::to_vec).or_else(|| grid.clone());
    let solution = optimize(s, &warm, init.as_deref(), |p| on(PlanEvent::Iteration(p)))?;
    let (file, report) = plan_file(s, &solution, settings, tol);
    let first = match (&grid, &init) {
        (Some(_), _) => ChainStart::GridPlan,
        (None, Some(_)) => ChainStart::Init,
        (None, None) => ChainStart::Optimizer,
    };
    let mut planned = Planned {
        schedule: scheduled.step,
        solution,
        file,
        report,
        start: first,
    }
    .started_at(first);
    let mut phases = ChainPhases::default();
    phases.record(&planned, first.as_str());
    // ADMM from the grid plan may lose a meeting the grid plan keeps (ADMM's penalty trades
    // one constraint against another; the hospital floor's three robots ended violated): the
    // refinement from the grid plan itself, whose every segment already meets the schedule,
    // then keeps it met while it shortens the paths
    let done = |p: &Planned| {
        settings.admm.stopped() || (p.solution.status == PlanStatus::Converged && p.secure())
    };
    if let (Some(grid), false) = (&grid, done(&planned)) {
        let margin = s.security.margin;
        let candidate = replan_from(s, settings, tol, &planned, margin, grid, &mut on)?;
        phases.record(&candidate, ChainStart::GridPlan.as_str());
        if candidate.better_than(&planned) {
            planned = candidate.started_at(ChainStart::GridPlan);
        }
    }
    // the scenario's own schedule, and the start at its windows' balanced steps fell short: a
    // start from grid paths that realize that schedule (a search over which side of each wall
    // and which tick of each window, which the local optimizer cannot make)
    // (not when the reachability constraints are off and the plan met the rest: insecure is
    // then the answer). Like each margin retry, the grid search and the re-plan from it get
    // `--time-limit` each.
    let cold_given = init.is_none() && matches!(planned.schedule, ScheduleStep::Given);
    let attackable_is_the_answer =
        planned.solution.status == PlanStatus::Converged && !settings.admm.reachability;
    if cold_given && !done(&planned) && !attackable_is_the_answer {
        if let Some(start) = realized_schedule_start(s, settings.admm.time_limit) {
            let margin = s.security.margin;
            let candidate = replan_from(s, settings, tol, &planned, margin, &start, &mut on)?;
            phases.record(&candidate, ChainStart::GridSchedule.as_str());
            if candidate.better_than(&planned) {
                planned = candidate.started_at(ChainStart::GridSchedule);
            }
        }
    }
    let mut planned = with_smaller_margins(s, settings, tol, planned, &mut phases, &mut on)?;
    // the plan's time is the whole chain's, every attempt included (each attempt's own is
    // its `Outcome::seconds`), and so are its phases
    if let Some(block) = planned.file.solver.as_mut() {
        block.seconds = t_optimizer.elapsed().as_secs_f64();
        block.phases = phases.0;
    }
    Ok(planned)
}

/// The SAT decisions [`plan`] gives the grid search of [`realized_schedule_start`], over every
/// cell it tries: a budget in work rather than seconds, so that whether the fallback runs to
/// an answer, and so the verdict, is the same on every machine. 5-20 s on the machine of
/// BENCHMARKS.md ("A grid start for a given schedule", 4.5-9 µs per decision); the hospital
/// floor needs 17,000, floors-8 1.2 million.
const GRID_START_DECISIONS: u64 = 2_000_000;

/// The most cell literals (agents × ticks × free cells) of a grid start's instance: past it
/// the SAT instance outgrows what a fallback should cost (floors-8's 0.23 M literals ran in a
/// 106 MiB process, BENCHMARKS.md).
const GRID_START_MAX_LITERALS: f64 = 2e6;

/// Grid paths that realize `s`'s own schedule ([`crate::schedule::realize_schedule`]) at the
/// scenario's trajectories' resolution, or `None` (3-D, too large, or nothing found within
/// [`GRID_START_DECISIONS`], or within `time_limit` seconds when given). Cells tried: the
/// scenario's `[grid] cell`, or the planner's default cell, two halvings of it not below one
/// step of the slowest agent (a default cell wider than a door closes it), and that step (a
/// tick of one step); first with the security test, then without it on the same cells.
fn realized_schedule_start(s: &Scenario, time_limit: Option<f64>) -> Option<Vec<Vec3>> {
    use crate::schedule::{grid::Grid, realize_schedule, PlannerOptions, ScheduleOutcome};
    if s.dim != 2 || s.schedule.is_empty() {
        return None;
    }
    let t0 = std::time::Instant::now();
    let default = Grid::new(s).ok()?;
    let step_len = s
        .agents
        .iter()
        .map(|a| a.vmax)
        .fold(f64::INFINITY, f64::min)
        * s.dt;
    let mut cells = vec![default.cell];
    if s.grid.cell.is_none() {
        let mut c = default.cell;
        while c * 0.5 >= step_len * (1.0 - 1e-9) && cells.len() < 3 {
            c *= 0.5;
            cells.push(c);
        }
        // last, one step per tick: the grid's time is the trajectories' own (a tick of several
        // steps rounds a window's steps and the horizon)
        if c > step_len * (1.0 + 1e-9) {
            cells.push(step_len);
        }
    }
    let mut decisions_left = GRID_START_DECISIONS;
    for secure in [true, false] {
        for &cell in &cells {
            let seconds_left = time_limit.map(|t| t - t0.elapsed().as_secs_f64());
            if decisions_left == 0 || seconds_left.is_some_and(|t| t <= 0.0) {
                return None;
            }
            let mut at_cell = s.clone();
            at_cell.grid.cell = Some(cell);
            let Ok(g) = Grid::new(&at_cell) else {
                continue;
            };
            let free = g.free.iter().filter(|&&f| f).count() as f64;
            if s.agents.len() as f64 * (g.ticks + 1) as f64 * free > GRID_START_MAX_LITERALS {
                continue;
            }
            let options = PlannerOptions {
                time_limit: seconds_left,
                decision_limit: Some(decisions_left),
                ..Default::default()
            };
            let used = match realize_schedule(&at_cell, &options, secure) {
                Ok(ScheduleOutcome::Found(gp)) => return Some(gp.trajectories(&at_cell)),
                Ok(ScheduleOutcome::Stopped(_)) => return None,
                Ok(ScheduleOutcome::Infeasible(why)) => why.statistics.decisions,
                Err(_) => 0,
            };
            decisions_left = decisions_left.saturating_sub(used);
        }
    }
    None
}

/// The margins [`plan`] retries with when the scenario's leaves no plan that meets the
/// optimizer's constraints: a tenth of it, then none (the verifier's tolerance is then the only
/// allowance, and the plan's constraints hold exactly).
fn smaller_margins(margin: f64) -> Vec<f64> {
    if margin > 0.0 {
        vec![0.1 * margin, 0.0]
    } else {
        Vec::new()
    }
}

/// `planned`, or a re-plan from it with a smaller margin when it falls short of the
/// optimizer's tightened constraints (or is insecure because of them); nothing to gain when
/// the schedule is proven impossible or the reachability constraints are off.
fn with_smaller_margins(
    s: &Scenario,
    settings: &Settings,
    tol: f64,
    mut planned: Planned,
    phases: &mut ChainPhases,
    on: &mut (impl FnMut(PlanEvent) + Send),
) -> Result<Planned, OptimizeError> {
    for margin in smaller_margins(s.security.margin) {
        let converged = planned.solution.status == PlanStatus::Converged;
        let hopeless = matches!(planned.schedule, ScheduleStep::Infeasible(_));
        let stopped = settings.admm.stopped();
        if stopped || hopeless || (converged && (planned.secure() || !settings.admm.reachability)) {
            break;
        }
        let init = &planned.solution.positions;
        let candidate = replan_from(s, settings, tol, &planned, margin, init, on)?;
        phases.record(&candidate, &format!("margin {margin:.2e}"));
        if candidate.better_than(&planned) {
            planned = candidate;
        }
    }
    Ok(planned)
}

/// The phases of every attempt of [`plan`]'s chain, in the order they ran, each labelled by
/// its attempt (`PhaseEntry::attempt`): what the kept plan's `solver.phases` lists, the
/// attempts not kept included.
#[derive(Default)]
struct ChainPhases(Vec<crate::plan::PhaseEntry>);

impl ChainPhases {
    /// Appends the phases of the attempt `planned`, labelled `attempt`.
    fn record(&mut self, planned: &Planned, attempt: &str) {
        let entries = planned.file.solver.iter().flat_map(|b| &b.phases);
        self.0.extend(entries.map(|e| crate::plan::PhaseEntry {
            attempt: attempt.into(),
            ..e.clone()
        }));
    }
}

/// A re-plan warm-started from `init` (`planned`'s trajectories, or the grid plan's) with the
/// optimizer's margin set to `margin`, judged on the scenario as written: the candidate, which
/// replaces `planned` when [`Planned::better_than`] it.
fn replan_from(
    s: &Scenario,
    settings: &Settings,
    tol: f64,
    planned: &Planned,
    margin: f64,
    init: &[Vec3],
    on: &mut (impl FnMut(PlanEvent) + Send),
) -> Result<Planned, OptimizeError> {
    let mut relaxed = s.clone();
    relaxed.security.margin = margin;
    let warm = Settings {
        warm_refine: true,
        ..settings.clone()
    };
    let solution = optimize(&relaxed, &warm, Some(init), |p| on(PlanEvent::Iteration(p)))?;
    let (mut file, report) = plan_file(s, &solution, settings, tol);
    if let Some(block) = file.solver.as_mut() {
        block.security_margin = Some(margin);
    }
    let candidate = Planned {
        schedule: planned.schedule.clone(),
        solution,
        file,
        report,
        start: planned.start,
    }
    // a margin retry keeps the start of the plan it re-plans; the grid starts say their own
    .started_at(planned.start);
    Ok(candidate)
}
