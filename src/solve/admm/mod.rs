//! The scaled ADMM of the paper's §II-B, eqs. (3a)-(3c), with a Levenberg-Marquardt x-update on a
//! sparse Cholesky factorization reused across iterations (symbolic analysis once).
//!
//! x-update (3a): one accepted LM step on `L(x) = Φ(x) + ρ/2 |D(x) − z + u|²`, solving
//! `(B + ρ JᵀJ + λ I) δ = −(∇Φ + ρ Jᵀ (D − z + u))`, `B` the objective's constant Hessian model,
//! `λ` adapted (÷3 on success, ×4 on failure). z-update (3b): `z = Π_ζ(D(x) + u)`, per constraint.
//! u-update (3c): `u += D(x) − z`. ρ by residual balancing every 10 iterations (×2 or ÷2, `u`
//! rescaled). Windowed choices are locked after `lock_after` iterations; when they change before
//! that, the reachability intervals follow and the workspace is rebuilt. A polishing phase
//! (Gauss-Newton on `min |D(x) − Π(D(x))|²`, objective dropped) runs when ADMM stops above
//! tolerance.

pub mod screening;
pub(crate) mod state;
pub(crate) mod workspace;

use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::scenario::{Formulation, Scenario};
use crate::solve::choices::{Choices, Observation};
use crate::solve::constraints::{
    admm_base_constraints, coobservation::CoObservationForm, Constraint, Realized, Realizes,
};
use crate::solve::problem::{with_endpoints, Problem};
use crate::solve::progress::{
    KindViolations, PhaseStop, ProgressWindow, StopReason, NO_STEP_LIMIT,
};
use state::{build, Carried, State};
use std::time::Instant;

/// Why the solver stopped (separate from errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverStatus {
    /// Every constraint within the tolerance and the dual residual small.
    Converged,
    /// The iteration limit (ADMM and polishing) was reached first.
    IterationLimit,
    /// The wall-clock limit was reached first.
    TimeLimit,
    /// Polishing stopped lowering the violation.
    Stalled,
}

impl SolverStatus {
    /// The status as the plan file writes it (`converged`, `iteration_limit`, ...).
    pub fn as_str(&self) -> &'static str {
        match self {
            SolverStatus::Converged => "converged",
            SolverStatus::IterationLimit => "iteration_limit",
            SolverStatus::TimeLimit => "time_limit",
            SolverStatus::Stalled => "stalled",
        }
    }
}

/// Solver settings with validated defaults.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Initial penalty ρ (constraints are in metres, so one ρ serves all). Default 10.
    pub rho: f64,
    /// Feasibility tolerance on every constraint, metres. Default 1e-4.
    pub tolerance: f64,
    /// Dual-residual tolerance. Default 1e-3.
    pub dual_tolerance: f64,
    /// ADMM iteration limit. Default 2000.
    pub max_iterations: usize,
    /// Polishing iteration limit. Default 300.
    pub max_polish_iterations: usize,
    /// Wall-clock limit, seconds. Default: none.
    pub time_limit: Option<f64>,
    /// A flag another thread (or a progress callback) sets to stop the run early: ADMM ends as
    /// at its time limit, the refinement after its round, and no retry starts. Default: none.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Lock the windowed choices after this many iterations. Default 50.
    pub lock_after: usize,
    /// Enforce the reachability constraints. Default: the scenario's `[security] reachability`.
    pub reachability: bool,
    /// The reachability map: the exact focal map or the paper's. Default: the scenario's `[security] formulation`.
    pub formulation: Formulation,
    /// Levenberg-Marquardt trials per x-update before the iteration counts as stalled
    /// (the damping grows ×4 per rejected trial). Default 8.
    pub lm_trials: usize,
    /// The window of ADMM's stall test ([`crate::solve::progress`]): once the window choices are locked,
    /// ADMM hands over to polishing when the violation has not fallen to `stall_fraction` of
    /// its best before the last `stall_window` iterations. Default 50.
    pub stall_window: usize,
    /// The fall ADMM's stall test asks for over a window, as the fraction of the best violation
    /// before it that the window must reach, in (0, 1). Default 0.5 (halved every 50
    /// iterations: from 1e-2 m to the tolerance within 350).
    pub stall_fraction: f64,
    /// Iterations without a 0.1 % lower violation (a refused step counts twice) after which ADMM
    /// hands over: converged when within the tolerance (its objective may still move: the
    /// refinement takes it to a local optimum), else to polishing (a backstop behind the
    /// window test). Default 200.
    pub feasible_patience: usize,
    /// The window of polishing's stall test, iterations. Default 10.
    pub polish_window: usize,
    /// The fall polishing's stall test asks for over a window, in (0, 1). Default 0.9 (its
    /// Gauss-Newton steps converge quadratically where the constraints can be met).
    pub polish_fraction: f64,
    /// Iterations between penalty updates (ρ doubles when the primal residual did not halve).
    /// Default 10.
    pub rho_update_period: usize,
    /// The largest ρ the penalty update reaches. Default 1e5.
    pub rho_max: f64,
    /// ρ during polishing (at least). Default 1e6.
    pub polish_rho: f64,
    /// Stop once the constraints are met (violation and primal residual within `tolerance`),
    /// the window choices are locked, and the objective changed by less than this fraction
    /// over the last [`PROGRESS_WINDOW`] iterations: the refinement takes it from there to a
    /// local optimum. 0 disables the test. Default 1e-5.
    pub objective_tolerance: f64,
    /// Screening distance, metres: ADMM carries an obstacle or reachability constraint only
    /// where the trajectories come within this distance of its obstacle or zone (see
    /// [`screening`]; the refinement and the verifier check every one). `f64::INFINITY` carries
    /// every constraint. Default: [`screening::default_distance`].
    pub screening: f64,
    /// Over-relaxation α of the z- and u-updates: `D̂ = α D + (1 − α) z_prev` takes the place
    /// of `D` in them (1: plain ADMM), in (0, 2); polishing always uses 1. Default 1: OSQP's
    /// 1.6 gave more iterations on the generated corpus (median 73 against 61, every plan still
    /// secure; BENCHMARKS.md "Scale").
    pub relaxation: f64,
    /// How the x-update's linear system is solved: coupled, per agent, or chosen from the
    /// problem ([`Decomposition`]). Default [`Decomposition::Auto`].
    pub decomposition: Decomposition,
}

/// How ADMM's x-update treats the agents.
///
/// `Coupled` writes each co-observation on the agents' difference, so the normal matrix
/// couples the two agents and is factored whole. `PerAgent` writes it on their points
/// ([`CoObservationForm::Split`]: the consensus split, the observation's pair the shared
/// variable): without separation constraints no row touches two agents, and the x-update is
/// one factorization per agent, solved in parallel. Both solve the same problem; their
/// iterates differ. `Auto` picks `PerAgent` when no separation couples the agents and the
/// problem has at least [`PER_AGENT_MIN_VARIABLES`] free variables, else `Coupled`.
///
/// Measured (BENCHMARKS.md, "Per-agent x-update"): on the generated corpus (at most a few
/// thousand variables) per-agent took 16 % more iterations and 16 % more time than coupled and
/// changed 238 of 746 objectives by more than 0.1 % (200 lower, 38 higher), every verdict the
/// same; at 30 × 160 (9,540 variables) it was 8-15 % faster on lanes and crossing; at
/// 100 × 400 it cut the factorization 5-17× (hall 36.7 → 25.9 s, lanes 14.8 → 13.4 s).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Decomposition {
    /// Chosen from the problem (see the type's doc).
    #[default]
    Auto,
    /// One factorization of the whole system.
    Coupled,
    /// One factorization per agent, the co-observations split.
    PerAgent,
}

impl Decomposition {
    /// The word the plan file's `solver.decomposition` writes (`coupled`, `per_agent`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Decomposition::Auto => "auto",
            Decomposition::Coupled => "coupled",
            Decomposition::PerAgent => "per_agent",
        }
    }

    /// The co-observation form this decomposition runs on `s` (`Auto` resolved).
    pub fn co_observation_form(&self, s: &Scenario) -> CoObservationForm {
        let per_agent = match self {
            Decomposition::Coupled => false,
            Decomposition::PerAgent => true,
            Decomposition::Auto => {
                let variables = s.agents.len() * s.steps.saturating_sub(1) * s.dim;
                s.agents.len() >= 2 && s.separation <= 0.0 && variables >= PER_AGENT_MIN_VARIABLES
            }
        };
        if per_agent {
            CoObservationForm::Split
        } else {
            CoObservationForm::Difference
        }
    }
}

/// Constraint rows above which a rebuild first returns the allocator's free pages to the
/// system (`solve::return_freed_memory`): a large workspace rebuilt tens of times otherwise
/// leaves the heap fragmented and the resident memory growing.
pub const TRIM_ABOVE_ROWS: usize = 100_000;

/// The fewest free variables (agents × (steps − 1) × dim) for which [`Decomposition::Auto`]
/// splits the x-update per agent: below it the coupled factorization is cheap and the split's
/// extra iterations cost more than the blocks save (see [`Decomposition`]).
pub const PER_AGENT_MIN_VARIABLES: usize = 8_000;

impl Settings {
    /// The defaults, with the scenario's security settings.
    pub fn for_scenario(s: &Scenario) -> Self {
        Self {
            rho: 10.0,
            tolerance: 1e-4,
            dual_tolerance: 1e-3,
            max_iterations: 2000,
            max_polish_iterations: 300,
            time_limit: None,
            stop: None,
            lock_after: 50,
            reachability: s.security.reachability,
            formulation: s.security.formulation,
            lm_trials: 8,
            stall_window: 50,
            stall_fraction: 0.5,
            feasible_patience: 200,
            polish_window: 10,
            polish_fraction: 0.9,
            rho_update_period: 10,
            rho_max: 1e5,
            polish_rho: 1e6,
            objective_tolerance: 1e-5,
            screening: screening::default_distance(s),
            relaxation: 1.0,
            decomposition: Decomposition::Auto,
        }
    }

    /// Whether [`Settings::stop`] is set.
    pub fn stopped(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// Checks every field; the first invalid one is the error.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let invalid = |field, requirement, value| {
            Err(SettingsError {
                field,
                requirement,
                value,
            })
        };
        if !(self.rho > 0.0 && self.rho.is_finite()) {
            return invalid("rho", "positive and finite", self.rho);
        }
        if !(self.tolerance > 0.0) {
            return invalid("tolerance", "positive", self.tolerance);
        }
        if let Some(t) = self.time_limit {
            if !(t > 0.0) {
                return invalid("time_limit", "positive", t);
            }
        }
        if self.max_iterations == 0 {
            return invalid("max_iterations", "at least 1", 0.0);
        }
        if self.lm_trials == 0 {
            return invalid("lm_trials", "at least 1", 0.0);
        }
        if self.stall_window == 0 || self.polish_window == 0 {
            return invalid("stall_window and polish_window", "at least 1", 0.0);
        }
        for (field, v) in [
            ("stall_fraction", self.stall_fraction),
            ("polish_fraction", self.polish_fraction),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return invalid(field, "in (0, 1)", v);
            }
        }
        if self.rho_update_period == 0 {
            return invalid("rho_update_period", "at least 1", 0.0);
        }
        if !(self.objective_tolerance >= 0.0) {
            return invalid(
                "objective_tolerance",
                "non-negative",
                self.objective_tolerance,
            );
        }
        if !(self.screening > 0.0) {
            return invalid("screening", "positive (inf: no screening)", self.screening);
        }
        if !(self.relaxation > 0.0 && self.relaxation < 2.0) {
            return invalid("relaxation", "in (0, 2)", self.relaxation);
        }
        if !(self.rho_max > 0.0 && self.polish_rho > 0.0) {
            return invalid(
                "rho_max and polish_rho",
                "positive",
                self.rho_max.min(self.polish_rho),
            );
        }
        Ok(())
    }
}

/// Iterations over which [`Settings::objective_tolerance`] measures the objective's progress.
pub const PROGRESS_WINDOW: usize = 10;

/// Progress report, once per iteration.
#[derive(Clone, Debug)]
pub struct Progress {
    /// `admm` or `polish`.
    pub phase: &'static str,
    /// The iteration number, from 1.
    pub iteration: usize,
    /// Primal residual `max |D(x) − z|`.
    pub primal: f64,
    /// Dual residual `ρ max |z − z_prev|`.
    pub dual: f64,
    /// The largest constraint violation, metres.
    pub violation: f64,
    /// The penalty ρ.
    pub rho: f64,
    /// The objective's value.
    pub objective: f64,
}

/// Where a solve's time went, seconds. What the phases do not cover (the residuals, the
/// penalty update, copying) is the bookkeeping: `admm` minus the ADMM phases.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Building the constraints, the sparsity pattern and the symbolic analysis (and the
    /// rebuilds when the realized observations change).
    pub setup: f64,
    /// Evaluating the constraint maps and their Jacobians.
    pub evaluation: f64,
    /// Assembling `B + ρ JᵀJ + λ I`.
    pub assembly: f64,
    /// The numeric Cholesky factorization.
    pub factorization: f64,
    /// The triangular solves.
    pub solve: f64,
    /// The projections of the z-update.
    pub projection: f64,
    /// The objective and its gradient.
    pub objective: f64,
    /// The refinement after ADMM (its SOCPs).
    pub refinement: f64,
    /// Computing the initial guess (the timed guess solves one SOCP).
    pub initial_guess: f64,
    /// The whole ADMM solve, wall clock (setup and iterations; not the initial guess or the
    /// refinement).
    pub admm: f64,
    /// The optimizer's wall clock outside the kept start's initial guess, ADMM and refinement:
    /// the starts it tried and dropped (a timed guess whose ADMM and refinement fell short
    /// before the plain routes' start converged) and the problem's setup. The other fields are
    /// the kept start's only (set by [`crate::pipeline::optimize`]).
    pub other_starts: f64,
}

impl PhaseTimes {
    /// The time of the ADMM iterations not in a named phase (residuals, penalty updates,
    /// copies).
    pub fn bookkeeping(&self) -> f64 {
        self.admm
            - (self.setup
                + self.evaluation
                + self.assembly
                + self.factorization
                + self.solve
                + self.projection
                + self.objective)
    }
}

/// Adds the time since `t` to `acc`.
pub(crate) fn lap(acc: &mut f64, t: Instant) {
    *acc += t.elapsed().as_secs_f64();
}

/// The constraint furthest from its set at the end of a solve.
#[derive(Clone, Debug, PartialEq)]
pub struct WorstConstraint {
    /// The constraint's label, e.g. `velocity r1 step 3-4`.
    pub label: String,
    /// Its violation, metres.
    pub violation: f64,
}

/// The optimizer's result.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Every point, agent-major, `steps + 1` per agent.
    pub positions: Vec<Vec3>,
    /// How the last x-update was solved: `PerAgent` when it factored one block per agent
    /// ([`Decomposition`]), else `Coupled`.
    pub decomposition: Decomposition,
    /// The diagonal blocks the last x-update factored apart (1 when coupled).
    pub agent_blocks: usize,
    /// Rows of the stacked constraint map `D` where it stopped (the screened constraints':
    /// what an iteration's evaluation, assembly and projection visit).
    pub constraint_rows: usize,
    /// The observations the windowed constraints realized (what the plan lists).
    pub observations: Vec<Observation>,
    /// Why the solver stopped.
    pub status: SolverStatus,
    /// Iterations, polishing included.
    pub iterations: usize,
    /// Polishing iterations.
    pub polish_iterations: usize,
    /// Wall-clock time of the solve (and refinement), seconds.
    pub seconds: f64,
    /// The objective at the result.
    pub objective: f64,
    /// The largest constraint violation at the result, metres.
    pub max_violation: f64,
    /// The last primal residual.
    pub primal_residual: f64,
    /// The last dual residual.
    pub dual_residual: f64,
    /// The constraint with the largest violation and its amount.
    pub worst: Option<WorstConstraint>,
    /// The step chosen in every window (what the refinement keeps).
    pub choices: Choices,
    /// SOCP rounds of the refinement after ADMM (0 when it did not run).
    pub refine_rounds: usize,
    /// The objective ADMM (with polishing) stopped at, before the refinement.
    pub objective_admm: f64,
    /// Where the time went.
    pub times: PhaseTimes,
    /// Why ADMM's iterations stopped, with the violation per constraint kind there.
    pub admm_stop: PhaseStop,
    /// Why polishing stopped, when it ran.
    pub polish_stop: Option<PhaseStop>,
}

/// The z-update's projections of `z` (holding `D + u`), in place, in parallel over the
/// constraints.
fn project_all(st: &mut State) {
    st.ws.project(&mut st.constraints, &mut st.z);
}

/// The largest violation and its constraint (the first one on a tie, whatever the threads).
fn max_violation(st: &State) -> (f64, usize) {
    use rayon::prelude::*;
    st.constraints
        .par_iter()
        .zip(st.ws.slots.par_iter())
        .enumerate()
        .with_min_len(workspace::PARALLEL_CHUNK)
        .map(|(k, (c, slot))| (c.set.violation(&st.d[slot.offset..][..slot.rows]), k))
        .reduce(
            || (0.0, 0),
            |a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.0 > 0.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            },
        )
}

fn to_positions(s: &Scenario, x: &[f64], template: &mut [Vec3]) {
    let n = s.steps + 1;
    let dim = s.dim;
    for a in 0..s.agents.len() {
        for j in 1..s.steps {
            let c = (a * (s.steps - 1) + j - 1) * dim;
            for k in 0..dim {
                template[a * n + j][k] = x[c + k];
            }
        }
    }
}

fn to_vars(s: &Scenario, positions: &[Vec3]) -> Vec<f64> {
    let n = s.steps + 1;
    let mut x = Vec::with_capacity(s.agents.len() * (s.steps - 1) * s.dim);
    for a in 0..s.agents.len() {
        for j in 1..s.steps {
            for k in 0..s.dim {
                x.push(positions[a * n + j][k]);
            }
        }
    }
    x
}

/// `|D − z + u|²` with `D` as last evaluated.
fn augmented_residual(st: &State) -> f64 {
    st.d.iter()
        .zip(&st.z)
        .zip(&st.u)
        .map(|((d, z), u)| (d - z + u) * (d - z + u))
        .sum()
}

/// A setting outside its domain ([`Settings::validate`]).
#[derive(Clone, Debug, thiserror::Error)]
#[error("{field} must be {requirement}, got {value}")]
pub struct SettingsError {
    /// The settings field, e.g. `rho`.
    pub field: &'static str,
    /// What it must be.
    pub requirement: &'static str,
    /// The value given.
    pub value: f64,
}

/// Why the optimizer could not run (as opposed to a [`SolverStatus`], which says how a run
/// that did happen ended).
#[derive(Clone, Debug, thiserror::Error)]
pub enum SolveError {
    /// The settings are invalid.
    #[error("settings: {0}")]
    Settings(#[from] SettingsError),
    /// The sparse factorization of the x-update failed (a singular or non-finite system).
    #[error("the x-update's linear system: {stage}: {detail}")]
    LinearSystem {
        /// Which step: the pattern, the symbolic or numeric factorization.
        stage: &'static str,
        /// The linear algebra library's message.
        detail: String,
    },
}

/// The window steps ADMM starts from at `positions` (agent-major, endpoints included) when
/// given no steps: each window's step nearest its set (a waypoint's or a sensor's position, the
/// partner of a co-observation), the grid planner's sensor observations at their steps.
pub fn window_steps_at(problem: &Problem, positions: &[Vec3]) -> Choices {
    state::choices(
        problem.scenario,
        &admm_base_constraints(problem, positions, None, CoObservationForm::Difference),
    )
}

/// Runs ADMM on `problem` from `initial` (agent-major points; start and goal are taken from
/// the scenario), the windows' initial steps `choices` when given (those `initial` was built
/// for) instead of each window's nearest step at `initial`.
pub fn solve(
    problem: &Problem,
    settings: &Settings,
    objective: &dyn Objective,
    initial: &[Vec3],
    choices: Option<&Choices>,
    progress: impl FnMut(&Progress) + Send,
) -> Result<Solution, SolveError> {
    // on a worker thread of rayon's pool, so that the parallel loops of an iteration queue
    // their tasks locally (the global queue allocates as it grows)
    rayon::scope(|_| solve_here(problem, settings, objective, initial, choices, progress))
}

fn solve_here(
    problem: &Problem,
    settings: &Settings,
    objective: &dyn Objective,
    initial: &[Vec3],
    choices: Option<&Choices>,
    mut progress: impl FnMut(&Progress),
) -> Result<Solution, SolveError> {
    settings.validate()?;
    let t0 = Instant::now();
    let s = problem.scenario;
    let positions = with_endpoints(s, initial);
    let mut run = Run::new(problem, settings, objective, positions, choices)?;
    if s.steps < 2 {
        // no free point: nothing to optimize
        (run.primal, run.dual) = (0.0, 0.0);
        return Ok(run.finish(SolverStatus::Converged, t0));
    }
    let status = loop {
        if let Some(status) = run.iterate(&mut progress, t0)? {
            break status;
        }
    };
    Ok(run.finish(status, t0))
}

/// The solver's state across iterations: the constraint state, the iterate, every buffer
/// (allocated once) and the counters. One method per phase of an iteration.
struct Run<'a> {
    problem: &'a Problem<'a>,
    s: &'a Scenario,
    settings: &'a Settings,
    objective: &'a dyn Objective,
    st: State,
    /// Every point (agent-major); the free ones are `x`.
    positions: Vec<Vec3>,
    x: Vec<f64>,
    /// The LM trial point, as variables and as points.
    xt: Vec<f64>,
    trial: Vec<Vec3>,
    grad: Vec<Vec3>,
    grad_trial: Vec<Vec3>,
    /// The gradient of the augmented Lagrangian in the variables.
    g: Vec<f64>,
    rhs: Vec<f64>,
    /// `D(x) − z + u`.
    r: Vec<f64>,
    z_old: Vec<f64>,
    rho: f64,
    /// The Levenberg-Marquardt damping of the x-update.
    lambda: f64,
    objective_value: f64,
    /// The objective of the last [`PROGRESS_WINDOW`] iterations (by iteration modulo the window).
    objective_history: [f64; PROGRESS_WINDOW],
    primal: f64,
    dual: f64,
    /// The primal residual at the last penalty update.
    primal_at_update: f64,
    iterations: usize,
    polish_iterations: usize,
    /// ADMM's stall test, from the iteration its window choices lock.
    admm_window: ProgressWindow,
    /// Polishing's stall test.
    polish_window: ProgressWindow,
    /// Polishing iterations in a row whose step was refused.
    refused_steps: usize,
    /// ADMM's best violation so far, and the iterations since it last fell by 0.1 % (or
    /// whose step was refused).
    best_violation: f64,
    unimproved: usize,
    polishing: bool,
    /// How ADMM's iterations ended (set when polishing starts or the run ends).
    admm_stop: Option<PhaseStop>,
    /// How polishing ended.
    polish_stop: Option<PhaseStop>,
    times: PhaseTimes,
    /// The observations the windowed constraints realized when the reachability constraints
    /// were last built.
    last_realized: Vec<Realized>,
}

/// The realized observations (co-observations and sensor observations; waypoint visits do not
/// bound an interval).
fn realized_interval_ends(constraints: &[Constraint]) -> impl Iterator<Item = Realized> + '_ {
    constraints
        .iter()
        .filter_map(Constraint::realized)
        .filter(|r| !matches!(r.what, Realizes::Waypoint { .. }))
}

impl<'a> Run<'a> {
    fn new(
        problem: &'a Problem<'a>,
        settings: &'a Settings,
        objective: &'a dyn Objective,
        positions: Vec<Vec3>,
        choices: Option<&Choices>,
    ) -> Result<Self, SolveError> {
        let t = Instant::now();
        let s = problem.scenario;
        let form = settings.decomposition.co_observation_form(s);
        let base = admm_base_constraints(problem, &positions, choices, form);
        let mut times = PhaseTimes::default();
        lap(&mut times.setup, t);
        let st = build(
            problem,
            settings,
            Carried::base(base),
            objective,
            &positions,
            &mut times,
        )?;
        let x = to_vars(s, &positions);
        let nv = x.len();
        let mut grad = vec![Vec3::zeros(); positions.len()];
        let objective_value = objective.value_gradient(&positions, &mut grad);
        Ok(Self {
            problem,
            s,
            settings,
            objective,
            last_realized: realized_interval_ends(&st.constraints).collect(),
            r: vec![0.0; st.ws.total_rows],
            z_old: st.z.clone(),
            st,
            trial: positions.clone(),
            positions,
            xt: x.clone(),
            x,
            grad_trial: grad.clone(),
            grad,
            g: vec![0.0; nv],
            rhs: vec![0.0; nv],
            rho: settings.rho,
            lambda: 1e-3 * settings.rho,
            objective_value,
            objective_history: [f64::INFINITY; PROGRESS_WINDOW],
            primal: f64::INFINITY,
            dual: f64::INFINITY,
            primal_at_update: f64::INFINITY,
            iterations: 0,
            polish_iterations: 0,
            admm_window: ProgressWindow::new(settings.stall_window, settings.stall_fraction),
            polish_window: ProgressWindow::new(settings.polish_window, settings.polish_fraction),
            refused_steps: 0,
            best_violation: f64::INFINITY,
            unimproved: 0,
            polishing: false,
            admm_stop: None,
            polish_stop: None,
            times,
        })
    }

    /// One iteration; the status when the run ends with it.
    fn iterate(
        &mut self,
        progress: &mut impl FnMut(&Progress),
        t0: Instant,
    ) -> Result<Option<SolverStatus>, SolveError> {
        let settings = self.settings;
        if settings
            .time_limit
            .is_some_and(|l| t0.elapsed().as_secs_f64() > l)
            || settings.stopped()
        {
            return Ok(Some(self.stop_here(StopReason::TimeLimit)));
        }
        if self.iterations >= settings.max_iterations + settings.max_polish_iterations {
            return Ok(Some(self.stop_here(StopReason::IterationLimit)));
        }
        self.iterations += 1;
        if self.polishing {
            self.polish_iterations += 1;
        }
        let stepped = self.x_update()?;
        self.z_u_update();
        let (viol, _) = max_violation(&self.st);
        progress(&Progress {
            phase: if self.polishing { "polish" } else { "admm" },
            iteration: self.iterations,
            primal: self.primal,
            dual: self.dual,
            violation: viol,
            rho: self.rho,
            objective: self.objective_value,
        });
        let settled = self.objective_settled();
        if viol <= settings.tolerance
            && (self.polishing || self.primal <= settings.tolerance)
            && (self.dual <= settings.dual_tolerance || settled)
        {
            self.record_stop(StopReason::Converged, viol);
            return Ok(Some(SolverStatus::Converged));
        }
        self.follow_window_choices()?;
        self.follow_screening()?;
        if self.polishing {
            return Ok(self.polishing_over(stepped, viol));
        }
        self.adapt_penalty();
        // a new best violation (by 0.1 %) restarts the patience of `feasible_patience`
        if !stepped {
            self.unimproved += 1;
        }
        if viol < self.best_violation * 0.999 {
            self.best_violation = viol;
            self.unimproved = 0;
        } else {
            self.unimproved += 1;
        }
        let stalled = self.admm_stalled(viol);
        let patience_over = self.unimproved > settings.feasible_patience;
        if self.iterations >= settings.max_iterations || stalled || patience_over {
            let reason = if self.iterations >= settings.max_iterations {
                StopReason::IterationLimit
            } else if viol <= settings.tolerance {
                StopReason::Converged
            } else {
                StopReason::Stalled
            };
            self.record_stop(reason, viol);
            if viol <= settings.tolerance {
                return Ok(Some(SolverStatus::Converged));
            }
            self.start_polishing();
        }
        Ok(None)
    }

    /// ADMM's stall test ([`crate::solve::progress`]), from the iteration its window choices
    /// lock, while the violation is above the tolerance (within it, the objective's own
    /// settling test decides: ADMM is still lowering the objective there).
    fn admm_stalled(&mut self, viol: f64) -> bool {
        let settings = self.settings;
        if viol <= settings.tolerance {
            self.admm_window = ProgressWindow::new(settings.stall_window, settings.stall_fraction);
            return false;
        }
        self.iterations > settings.lock_after && self.admm_window.record(viol)
    }

    /// Polishing's end, if this iteration is its last: its step refused [`NO_STEP_LIMIT`]
    /// times in a row, its stall test, or its iteration limit.
    fn polishing_over(&mut self, stepped: bool, viol: f64) -> Option<SolverStatus> {
        self.refused_steps = if stepped { 0 } else { self.refused_steps + 1 };
        let window_stalled = self.polish_window.record(viol);
        let reason = if self.refused_steps >= NO_STEP_LIMIT {
            StopReason::NoStep
        } else if window_stalled {
            StopReason::Stalled
        } else if self.polish_iterations >= self.settings.max_polish_iterations {
            StopReason::IterationLimit
        } else {
            return None;
        };
        self.record_stop(reason, viol);
        Some(match reason {
            StopReason::IterationLimit => SolverStatus::IterationLimit,
            _ => SolverStatus::Stalled,
        })
    }

    /// Records why the current phase (ADMM or polishing) stopped, at violation `viol`.
    fn record_stop(&mut self, reason: StopReason, viol: f64) {
        let mut kinds = KindViolations::default();
        for (c, slot) in self.st.constraints.iter().zip(&self.st.ws.slots) {
            kinds.record(
                &c.label,
                c.set.violation(&self.st.d[slot.offset..][..slot.rows]),
            );
        }
        let stop = PhaseStop {
            phase: if self.polishing { "polish" } else { "admm" },
            reason,
            iteration: self.iterations,
            violation: viol,
            kinds,
        };
        if self.polishing {
            self.polish_stop = Some(stop);
        } else {
            self.admm_stop = Some(stop);
        }
    }

    /// [`Run::record_stop`] before an iteration (its violation measured now); the status.
    fn stop_here(&mut self, reason: StopReason) -> SolverStatus {
        let (viol, _) = max_violation(&self.st);
        self.record_stop(reason, viol);
        match reason {
            StopReason::TimeLimit => SolverStatus::TimeLimit,
            _ => SolverStatus::IterationLimit,
        }
    }

    /// Whether the objective changed by less than `objective_tolerance` (relative) over the
    /// last [`PROGRESS_WINDOW`] iterations, with the window choices locked (records this
    /// iteration's objective).
    fn objective_settled(&mut self) -> bool {
        let slot = self.iterations % PROGRESS_WINDOW;
        let before = std::mem::replace(&mut self.objective_history[slot], self.objective_value);
        let tol = self.settings.objective_tolerance;
        !self.polishing
            && self.iterations > self.settings.lock_after + PROGRESS_WINDOW
            && (self.objective_value - before).abs() <= tol * self.objective_value.abs().max(1e-12)
    }

    /// The x-update (3a): one accepted Levenberg-Marquardt step on the augmented Lagrangian
    /// (false when none of the trials lowered it). Invariant: `st.d` and the scratch Jacobians
    /// are at `positions`, and so are `objective_value` and `grad`.
    fn x_update(&mut self) -> Result<bool, SolveError> {
        let (s, n) = (self.s, self.s.steps + 1);
        let l0 = self.objective_value + 0.5 * self.rho * augmented_residual(&self.st);
        for (i, v) in self.r.iter_mut().enumerate() {
            *v = self.st.d[i] - self.st.z[i] + self.st.u[i];
        }
        self.g.iter_mut().for_each(|v| *v = 0.0);
        self.st.ws.jacobian_transpose_times(&self.r, &mut self.g);
        for gi in self.g.iter_mut() {
            *gi *= self.rho;
        }
        for a in 0..s.agents.len() {
            for j in 1..s.steps {
                let c = (a * (s.steps - 1) + j - 1) * s.dim;
                for k in 0..s.dim {
                    self.g[c + k] += self.grad[a * n + j][k];
                }
            }
        }
        for _ in 0..self.settings.lm_trials {
            for (v, gi) in self.rhs.iter_mut().zip(&self.g) {
                *v = -gi;
            }
            self.st
                .ws
                .solve(self.rho, self.lambda, &mut self.rhs, &mut self.times)?;
            for i in 0..self.x.len() {
                self.xt[i] = self.x[i] + self.rhs[i];
            }
            to_positions(s, &self.xt, &mut self.trial);
            let t = Instant::now();
            let phi_t = if self.polishing {
                0.0
            } else {
                self.objective
                    .value_gradient(&self.trial, &mut self.grad_trial)
            };
            lap(&mut self.times.objective, t);
            let t = Instant::now();
            self.st
                .ws
                .evaluate(&self.st.constraints, &self.trial, &mut self.st.d);
            lap(&mut self.times.evaluation, t);
            let l1 = phi_t + 0.5 * self.rho * augmented_residual(&self.st);
            if l1 <= l0 {
                std::mem::swap(&mut self.x, &mut self.xt);
                self.positions.copy_from_slice(&self.trial);
                std::mem::swap(&mut self.grad, &mut self.grad_trial);
                self.objective_value = phi_t;
                self.lambda = (self.lambda / 3.0).max(1e-9);
                return Ok(true);
            }
            self.lambda *= 4.0;
            // restore the Jacobians at the current point
            let t = Instant::now();
            self.st
                .ws
                .evaluate(&self.st.constraints, &self.positions, &mut self.st.d);
            lap(&mut self.times.evaluation, t);
        }
        Ok(false)
    }

    /// The z-update (3b), projecting `D(x) + u` onto each constraint's set, the u-update (3c),
    /// and the primal and dual residuals.
    fn z_u_update(&mut self) {
        let st = &mut self.st;
        self.z_old.copy_from_slice(&st.z);
        if self.polishing {
            st.u.iter_mut().for_each(|u| *u = 0.0);
        }
        // over-relaxation (α = 1: plain ADMM); polishing keeps the plain update
        let alpha = if self.polishing {
            1.0
        } else {
            self.settings.relaxation
        };
        let relaxed = |d: f64, z_prev: f64| alpha * d + (1.0 - alpha) * z_prev;
        for i in 0..st.z.len() {
            st.z[i] = relaxed(st.d[i], self.z_old[i]) + st.u[i];
        }
        let t = Instant::now();
        project_all(st);
        lap(&mut self.times.projection, t);
        for i in 0..st.u.len() {
            st.u[i] += relaxed(st.d[i], self.z_old[i]) - st.z[i];
        }
        self.primal =
            st.d.iter()
                .zip(&st.z)
                .map(|(d, z)| (d - z).abs())
                .fold(0.0, f64::max);
        self.dual = self.rho
            * st.z
                .iter()
                .zip(&self.z_old)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
    }

    /// Windowed choices: the reachability intervals follow them (a rebuild when the realized
    /// observations change) until they are locked after `lock_after` iterations.
    fn follow_window_choices(&mut self) -> Result<(), SolveError> {
        let settings = self.settings;
        if self.iterations == settings.lock_after {
            for c in self.st.constraints.iter_mut() {
                c.lock();
            }
        }
        if !settings.reachability || self.iterations > settings.lock_after {
            return Ok(());
        }
        // compared in place: no allocation while the choices stay
        let mut changed = false;
        let now = realized_interval_ends(&self.st.constraints);
        for (last, r) in self.last_realized.iter_mut().zip(now) {
            changed |= *last != r;
            *last = r;
        }
        if !changed {
            return Ok(());
        }
        self.rebuild()
    }

    /// The constraints screened again and the workspace rebuilt at the current point.
    fn rebuild(&mut self) -> Result<(), SolveError> {
        let large = self.st.ws.total_rows > TRIM_ABOVE_ROWS;
        let carried = self.st.carry();
        self.st.release();
        (self.r, self.z_old) = (Vec::new(), Vec::new());
        if large {
            // the last build's freed pieces go back before the next one is allocated
            crate::solve::return_freed_memory();
        }
        self.st = build(
            self.problem,
            self.settings,
            carried,
            self.objective,
            &self.positions,
            &mut self.times,
        )?;
        self.r = vec![0.0; self.st.ws.total_rows];
        self.z_old = self.st.z.clone();
        self.last_realized = realized_interval_ends(&self.st.constraints).collect();
        Ok(())
    }

    /// A rebuild when some point has moved more than half the screening distance since the
    /// constraints were screened ([`screening::moved_far`]).
    fn follow_screening(&mut self) -> Result<(), SolveError> {
        if screening::moved_far(
            &self.st.screened_at,
            &self.positions,
            self.settings.screening,
        ) {
            self.rebuild()?;
        }
        Ok(())
    }

    /// ρ doubles every `rho_update_period` iterations while the primal residual does not halve
    /// (nonconvex ADMM needs ρ large enough; lowering it on a large dual residual made it
    /// cycle), up to `rho_max`.
    fn adapt_penalty(&mut self) {
        let settings = self.settings;
        if self.iterations % settings.rho_update_period == 0 {
            if self.primal > 0.5 * self.primal_at_update && self.rho < settings.rho_max {
                self.rho *= 2.0;
                self.st.u.iter_mut().for_each(|u| *u /= 2.0);
            }
            self.primal_at_update = self.primal;
        }
    }

    /// Polishing: Gauss-Newton on the feasibility problem min |D(x) − Π(D(x))|² (objective
    /// dropped, u = 0, z re-projected every iteration): quadratic convergence onto the active
    /// constraints from where ADMM stalled.
    fn start_polishing(&mut self) {
        self.polishing = true;
        self.rho = self.rho.max(self.settings.polish_rho);
        self.objective_value = 0.0;
        self.grad.iter_mut().for_each(|g| *g = Vec3::zeros());
        self.st.u.iter_mut().for_each(|u| *u = 0.0);
    }

    /// The solution at the final point (a run that ends feasible counts as converged, unless
    /// it hit the time limit).
    fn finish(mut self, mut status: SolverStatus, t0: Instant) -> Solution {
        let (s, st) = (self.s, &mut self.st);
        st.ws.evaluate(&st.constraints, &self.positions, &mut st.d);
        let objective_value = self
            .objective
            .value_gradient(&self.positions, &mut self.grad);
        let (v, k) = max_violation(st);
        if status != SolverStatus::Converged
            && v <= self.settings.tolerance
            && status != SolverStatus::TimeLimit
        {
            status = SolverStatus::Converged;
        }
        let agent_blocks = st.ws.blocks();
        let admm_stop = self.admm_stop.unwrap_or(PhaseStop {
            phase: "admm",
            reason: StopReason::Converged,
            iteration: self.iterations,
            violation: v,
            kinds: KindViolations::default(),
        });
        Solution {
            admm_stop,
            polish_stop: self.polish_stop,
            decomposition: if agent_blocks > 1 {
                Decomposition::PerAgent
            } else {
                Decomposition::Coupled
            },
            agent_blocks,
            constraint_rows: st.ws.total_rows,
            choices: state::choices(s, &st.constraints),
            refine_rounds: 0,
            objective_admm: objective_value,
            times: PhaseTimes {
                admm: t0.elapsed().as_secs_f64(),
                ..self.times
            },
            observations: state::realized_observations(s, &st.constraints),
            positions: self.positions,
            status,
            iterations: self.iterations,
            polish_iterations: self.polish_iterations,
            seconds: t0.elapsed().as_secs_f64(),
            objective: objective_value,
            max_violation: v,
            primal_residual: self.primal,
            dual_residual: self.dual,
            worst: (v > 0.0).then(|| WorstConstraint {
                label: st.constraints[k].label.clone(),
                violation: v,
            }),
        }
    }
}
