//! Convex-concave refinement after ADMM: from the point and the discrete choices ADMM found
//! (the step used in every window, the side of every obstacle), a sequence of second-order cone
//! programs (SOCPs, solved by Clarabel's interior-point method) that reaches a local optimum
//! with every constraint met to the solver's precision.
//!
//! # Why it is exact and monotone
//! With the window steps fixed, every constraint but the reachability ones is convex in the
//! trajectory: speed (`|x_{j+1} − x_j| ≤ vmax dt`, a second-order cone), the boundary (linear),
//! waypoints, co-observations and sensors (cones), and an obstacle once a separating face is
//! chosen for each straight segment (both endpoints beyond that face's line or plane: linear,
//! and the whole segment is then outside, which is the continuous safety the audit checks).
//! The reachability constraint `φ(x1, x2) ≥ 2a + 2m` is *reverse convex*: the focal minimum
//! `φ(x1, x2) = min_{p∈Z} |p − x1| + |p − x2|` is jointly convex in the foci (a partial
//! minimization of a jointly convex function over a convex set). Its linearization
//! `φ(x⁰) + ∇φ(x⁰)ᵀ(x − x⁰)` is therefore a lower bound of `φ`, and asking it to be
//! `≥ 2a + 2m` is an *inner* approximation: every solution of the SOCP is feasible for the true
//! constraint (the convex-concave procedure). The current point is feasible for the next SOCP
//! (each face is re-chosen as the most separating one at the current point), so the objective
//! never increases; the iteration stops when it decreases by less than `rel_tol`.
//!
//! # The subproblem
//! Variables `d = x − x⁰` (free points only) and a slack `σ ≥ 0` per constraint with a choice in
//! it (obstacle faces, windows, reachability), penalized by `slack_weight · σ` (an exact
//! penalty: when ADMM stopped infeasible, or a straight segment cuts an obstacle corner, the
//! first SOCPs repair it). Obstacle faces and speed limits are never made worse than at `x⁰`:
//! a row `x⁰` meets has no slack, one it misses has a slack of at most its shortfall, so `d = 0`
//! is always feasible and a round cannot buy a window's shortfall with a path through a wall. A round is accepted when the exact-penalty merit
//! `Φ + slack_weight · Σ violations` of the true constraints decreases. Objective: the
//! scenario's objective's quadratic model `gᵀd + ½ dᵀB d` (exact for `length`; for exploration a
//! step is accepted only when the true objective decreases, else the trust region halves). A
//! trust region `|d_i| ≤ Δ` keeps the linearization honest and lets far-away obstacles and
//! zones drop out of the subproblem: a segment whose obstacle is farther than `Δ√dim + m`
//! cannot reach it, an interval whose focal margin exceeds `2Δ√dim` cannot lose it.
//!
//! # The certificate
//! Some rows depend on the point `x⁰` the SOCP is built at or on the window steps (the *local*
//! rows: the linearized reachability and separation rows, the obstacle faces chosen at `x⁰`,
//! the trust region, and the co-observations, sensor observations and waypoints at a step
//! chosen in a window of more than one step); the others (speed cones, boundary, the
//! constraints of one-step windows) are the same convex constraints at every point and for
//! every choice of window steps. Let `x*` be a round's solution, with no slack, meeting every
//! true constraint, and let the local rows' multipliers vanish (`Σ_local |z_i| |a_i| ≤ 1e-6` of
//! the gradient scale, [`Socp::local_dual_bound`]). Then `x*` meets the optimality conditions
//! of the convex program `C` of the other rows alone, so it minimizes the objective over `C`
//! when the model is exact (the length objective). Every trajectory that meets the true
//! constraints, with any window steps, lies in `C`, and `x*` is one of them: `x*` is the
//! *global* minimum (over the agents the round moves), and no later round, nor ADMM, can
//! improve on it. The refinement then stops without the confirming round, and the optimizer
//! skips ADMM after a certified timed initial guess ([`Refined::certified`]). Typical case: a
//! fleet whose straight routes at constant speed already meet every constraint. It is never
//! claimed for the exploration objective (its model is inexact).
//! (A first version counted only the linearized rows as local: the certificate then held for
//! the guess's window steps only, and skipping ADMM lost up to 10 % of the objective where
//! ADMM's choice of steps was better.)

mod repair;
pub(crate) mod replan;

pub use repair::repair_windows;
pub use replan::{agents_to_replan, warm_choices};

use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::scenario::Scenario;
use crate::solve::admm::{Decomposition, PER_AGENT_MIN_VARIABLES};
use crate::solve::choices::Choices;
use crate::solve::constraints;
use crate::solve::problem::{FreePoints, Problem};
use crate::solve::progress::ProgressWindow;
use crate::solve::socp::linearization::{quadratic_model, Forced, Linearization};
use crate::solve::socp::split::{solve_split, split_program};
use crate::solve::socp::{Affine, ClarabelSolver, ConicError, ConicSolver, ConicStatus, Socp};

/// Settings of the refinement, with validated defaults.
#[derive(Clone, Debug)]
pub struct RefineSettings {
    /// Most SOCP rounds. Default 30.
    pub max_rounds: usize,
    /// Stop when a round lowers the objective by less than this fraction. Default 1e-4 (0.01 %;
    /// on the generated corpus the objectives agree with those of 1e-6 to three digits, and on
    /// the largest fleets a round takes seconds).
    pub rel_tol: f64,
    /// Penalty per metre of slack, relative to the objective's gradient scale (its largest
    /// component, or objective / world size, at least 1). Default 1e4.
    pub slack_weight: f64,
    /// Initial trust-region half-width, as a fraction of the world size. Default 0.1.
    pub trust_fraction: f64,
    /// Enforce the reachability constraints. Default true.
    pub reachability: bool,
    /// The agents whose trajectories the refinement moves (a local re-plan, see
    /// [`agents_to_replan`]); the others are constants of every SOCP. `None` (the default):
    /// every agent.
    pub moving_agents: Option<Vec<bool>>,
    /// A flag that stops the rounds after the current one (`admm::Settings::stop`). Default:
    /// none.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Whether each round's SOCP is solved whole or split per agent ([`split`](crate::solve::socp::split):
    /// one program per agent, the rows that couple agents shared out, solved in parallel).
    /// `Auto` splits from [`PER_AGENT_MIN_VARIABLES`] free variables and two moving agents,
    /// when the objective's quadratic model is exact (`length`; not `exploration`, whose
    /// capped rounds the split's smaller steps would cost objective).
    /// A split round whose coupling rows carry multipliers is only a feasible step, not the
    /// whole SOCP's: where it would end the rounds (stationary), and at a broken point where it
    /// leaves a shortfall, the round is solved whole instead, and so is every later round.
    /// Default `Auto`.
    pub decomposition: Decomposition,
}

impl Default for RefineSettings {
    fn default() -> Self {
        Self {
            max_rounds: 30,
            rel_tol: 1e-4,
            slack_weight: 1e4,
            trust_fraction: 0.1,
            reachability: true,
            moving_agents: None,
            stop: None,
            decomposition: Decomposition::Auto,
        }
    }
}

impl RefineSettings {
    /// The defaults for `objective`: when its quadratic model is exact (length) the rounds run
    /// to the stopping test; otherwise (exploration: the model is only its length part) a few
    /// rounds (segments, feasibility, a polish).
    pub fn for_objective(objective: &dyn Objective) -> Self {
        if objective.exact_quadratic_model() {
            Self::default()
        } else {
            Self {
                max_rounds: 8,
                ..Self::default()
            }
        }
    }

    /// Checks every field; the first invalid one is the error.
    pub fn validate(&self) -> Result<(), RefineError> {
        let invalid = |field: &'static str, requirement: &'static str, value: f64| {
            Err(RefineError::Settings {
                field,
                requirement,
                value,
            })
        };
        if self.max_rounds == 0 {
            return invalid("max_rounds", "at least 1", 0.0);
        }
        if !(self.rel_tol >= 0.0 && self.rel_tol.is_finite()) {
            return invalid("rel_tol", "non-negative and finite", self.rel_tol);
        }
        if !(self.slack_weight > 0.0 && self.slack_weight.is_finite()) {
            return invalid("slack_weight", "positive and finite", self.slack_weight);
        }
        if !(self.trust_fraction > 0.0 && self.trust_fraction.is_finite()) {
            return invalid("trust_fraction", "positive and finite", self.trust_fraction);
        }
        Ok(())
    }
}

/// Most window-step candidates [`repair_windows`] tries after a refinement that stops short.
pub const REPAIR_BUDGET: usize = 40;

/// Why the refinement could not run.
#[derive(Clone, Debug, thiserror::Error)]
pub enum RefineError {
    /// The conic solver rejected the subproblem's data.
    #[error(transparent)]
    Solver(#[from] ConicError),
    /// A setting outside its domain ([`RefineSettings::validate`]).
    #[error("{field} must be {requirement}, got {value}")]
    Settings {
        /// The settings field, e.g. `max_rounds`.
        field: &'static str,
        /// What it must be.
        requirement: &'static str,
        /// The value given.
        value: f64,
    },
}

/// What the refinement did.
#[derive(Clone, Debug)]
pub struct Refined {
    /// The refined trajectories (agent-major, start and goal included).
    pub positions: Vec<Vec3>,
    /// SOCP rounds solved.
    pub rounds: usize,
    /// The objective before and after.
    pub objective_before: f64,
    /// The objective after.
    pub objective: f64,
    /// The largest violation of the refinement's (tightened) constraints at the result, in
    /// metres (a focal shortfall for reachability): zero when every constraint is met.
    pub max_slack: f64,
    /// The sum of those violations (the merit's penalty term).
    pub violation_sum: f64,
    /// Whether the stopping test was met (the last round changed the objective by less than
    /// `rel_tol`).
    pub stationary: bool,
    /// Whether the result is *certified optimal* (see the module doc, "The certificate"): the
    /// objective's model is exact, every constraint is met, and the last SOCP's rows that
    /// depend on its linearization point or on a window's chosen step carry no multiplier.
    /// Then the result is the global minimum of the objective (over the agents the refinement
    /// moves, whatever the window steps), and no further round, nor ADMM, can improve on it.
    pub certified: bool,
    /// SOCPs solved split per agent ([`RefineSettings::decomposition`]).
    pub per_agent_solves: usize,
    /// SOCPs solved whole.
    pub whole_solves: usize,
}

impl Refined {
    /// How its SOCPs were solved: `coupled` (whole), `per_agent` (every one split), `mixed`,
    /// or `None` when it solved none.
    pub fn decomposition(&self) -> Option<&'static str> {
        match (self.per_agent_solves, self.whole_solves) {
            (0, 0) => None,
            (0, _) => Some("coupled"),
            (_, 0) => Some("per_agent"),
            _ => Some("mixed"),
        }
    }
}

/// Rounds in a row at a point that breaks constraints where the model promises no decrease,
/// after which [`Refinement::rounds`] gives up.
const STALE_ROUNDS: usize = 5;

/// The window of the refinement's stall test ([`crate::solve::progress`]), rounds: at a point
/// that breaks a constraint, rounds that do not bring the largest violation down to
/// [`STALL_FRACTION`] of its best before the window end the refinement, however much they
/// lower the objective (the structure it keeps fixed cannot be met: the window repair or the
/// next start takes over). The counter-rotating rings of BENCHMARKS.md ran 28 rounds at a
/// constant 1.3e-3 m before the repair moved one meeting and cleared it.
pub const STALL_ROUNDS: usize = 5;

/// The fall the refinement's stall test asks for over [`STALL_ROUNDS`] rounds.
pub const STALL_FRACTION: f64 = 0.5;

/// The stopping tests' precision on a violation or a slack in `s`, metres: `1e-7` of the
/// world's size.
fn stopping_precision(s: &Scenario) -> f64 {
    1e-7 * s.world_size().max(1.0)
}

/// The violation of a row that couples agents above which a round is not split
/// ([`Refinement::breaks_coupled_rows`]), metres: `1e-5` of the world's size.
fn coupled_break(s: &Scenario) -> f64 {
    1e-5 * s.world_size().max(1.0)
}

/// Which rounds [`Refinement::round_split_first`] tries split per agent.
struct SplitState {
    /// After a split step that met the stopping test without being the whole SOCP's optimum,
    /// the next round is solved whole (it confirms the stop or moves on).
    whole_next: bool,
    /// Set when a split round had to be solved whole (and when the SOCPs are never split):
    /// the later rounds are solved whole. A point where the split falls short once, at a
    /// broken point or where the coupled rows bind, is one where it falls short again (the
    /// hall at 100 × 400 paid a split solve a round for nothing).
    whole_from_now: bool,
}

/// How [`Refinement::rounds`] ended.
struct Stop {
    rounds: usize,
    stationary: bool,
    certified: bool,
}

/// The largest [`Socp::local_dual_bound`] (relative to the objective's gradient scale) of a
/// certified round. At a certified point the bound is at the interior-point tolerance (1e-12
/// to 3e-9 on the bench's fleets); where a linearized row binds it is 1e-1 to 1e1.
const CERTIFIED_LOCAL_DUAL: f64 = 1e-6;

/// The largest slack of a certified round, metres.
const CERTIFIED_SLACK: f64 = 1e-9;

/// The step a round's SOCP found.
struct RoundStep {
    /// Over the free variables.
    d: Vec<f64>,
    /// The largest slack.
    max_slack: f64,
    /// How much the step lowers the objective's quadratic model (`−gᵀd − ½dᵀBd`).
    model_decrease: f64,
    /// The slacks' share of the SOCP's objective (`Σ weight · σ`).
    slack_cost: f64,
    /// The local rows' share of the optimality conditions at the step
    /// ([`Socp::local_dual_bound`], with a split SOCP's split rows), relative to the
    /// objective's gradient scale.
    local_dual: f64,
    /// Whether the step is the whole SOCP's optimum: solved whole, or split with no
    /// multiplier on the rows the split shared out (`split_dual`, relative, at most
    /// [`CERTIFIED_LOCAL_DUAL`]).
    whole: bool,
}

/// The trace line of an accepted round (`COPLAN_TRACE_REFINE`), `at` the point it moved to.
fn trace_round(
    round: usize,
    started: std::time::Instant,
    at: &Current,
    step: &RoundStep,
    delta: f64,
) {
    eprintln!(
        "refine round {round}: SOCP {:.1} ms, objective {:.6}, model slack {:.1e} (cost {:.1e}), local multipliers {:.1e}, violation {:.1e}, trust {:.3}, step {:.1e}, model decrease {:.1e}",
        started.elapsed().as_secs_f64() * 1e3,
        at.value,
        step.max_slack,
        step.slack_cost,
        step.local_dual,
        at.viol.max,
        delta,
        step.d.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
        step.model_decrease
    );
}

/// The SOCP of one round: the gradient as the linear cost, the rows of every constraint
/// (`lin` decides which), the trust region `|d_i| ≤ Δ` (no rows when Δ spans the world: the
/// boundary rows bound every point then) and the slacks' `σ ≥ 0`.
fn round_program(
    lin: &Linearization,
    grad: &[Vec3],
    ch: &Choices,
    settings: &RefineSettings,
) -> Socp {
    let (s, layout, delta) = (lin.s(), lin.layout, lin.delta);
    let nv = layout.n_vars();
    let mut socp = Socp::new(nv);
    for (p, c) in layout.columns() {
        for k in 0..s.dim {
            socp.q[c + k] = grad[layout.index(p)][k];
        }
    }
    constraints::socp_rows(lin, &mut socp, ch, settings.reachability);
    let trust_rows = if delta < s.world_size() { 0..nv } else { 0..0 };
    for c in trust_rows {
        for sign in [1.0, -1.0] {
            socp.nonpositive_local(&Affine {
                terms: vec![(c, sign)],
                constant: -delta,
            });
        }
    }
    for c in nv..socp.n {
        socp.nonpositive(&Affine {
            terms: vec![(c, -1.0)],
            constant: 0.0,
        });
    }
    socp
}

/// One SOCP of [`Refinement::round`] under the rows `lin` writes.
fn solve_round(
    lin: &Linearization,
    grad: &[Vec3],
    objective: &dyn Objective,
    ch: &Choices,
    settings: &RefineSettings,
    blocks: Option<&[u32]>,
) -> Result<Option<RoundStep>, RefineError> {
    let layout = lin.layout;
    let nv = layout.n_vars();
    let socp = round_program(lin, grad, ch, settings);
    let p = quadratic_model(layout, &objective.hessian_model(), socp.n);
    let (n, rows) = (socp.n, socp.rows);
    let slack_q = socp.q[nv..].to_vec();
    let local = socp.local_rows_with_norms();
    let trace = std::env::var_os("COPLAN_TRACE_REFINE").is_some();
    let t_solve = std::time::Instant::now();
    let (sol, split) = match blocks.map(|b| split_program(&p, &socp, b)) {
        Some(Ok(parts)) => {
            drop((p, socp));
            (solve_split(&ClarabelSolver, n, rows, parts)?, true)
        }
        // not separable (a custom objective's curvature across agents): whole
        _ => (ClarabelSolver.solve(p, socp)?, false),
    };
    let usable = match sol.status {
        ConicStatus::Solved => true,
        // stopped short of the duality-gap tolerance at a primal-feasible point (on the
        // largest fleets the gap stalls at ~1e-4 of an objective whose scale is the step's
        // decrease, near zero): the step is usable, and the merit test judges it
        ConicStatus::Stopped => sol.primal_residual <= 1e-7 && sol.x.iter().all(|v| v.is_finite()),
        ConicStatus::Failed => false,
    };
    if !usable {
        if trace {
            eprintln!(
                "refine: the SOCP ({n} variables, {rows} rows) ended {} after {} iterations",
                sol.detail, sol.iterations
            );
        }
        return Ok(None);
    }
    let v = &sol.x;
    let max_slack = v[nv..].iter().copied().fold(0.0, f64::max);
    let scale = gradient_scale(grad).max(1.0);
    if split && trace {
        eprintln!(
            "refine: split SOCP in {:.3} s, split rows' multipliers {:.1e} (relative), objective {:.6e}, {} iterations at most",
            t_solve.elapsed().as_secs_f64(),
            sol.split_dual / scale,
            sol.objective,
            sol.iterations
        );
    }
    let local_dual = (Socp::local_dual_bound(&local, &sol.z) + sol.split_dual) / scale;
    // the model's objective change: the SOCP's objective less the slacks' cost
    let slack_cost: f64 = (nv..n).map(|c| slack_q[c - nv] * v[c]).sum();
    Ok(Some(RoundStep {
        d: v[..nv].to_vec(),
        max_slack,
        model_decrease: slack_cost - sol.objective,
        slack_cost,
        local_dual,
        whole: sol.split_dual / scale <= CERTIFIED_LOCAL_DUAL,
    }))
}

/// The block of each free column under `decomposition`: its agent's index among the moving
/// agents, or `None` to solve every SOCP whole (`Auto`: fewer than
/// [`PER_AGENT_MIN_VARIABLES`] free variables, fewer than two moving agents, or an objective
/// whose quadratic model is inexact, `exact_model` false).
///
/// Why not the inexact objectives: their rounds are capped (exploration: 8), and the split's
/// inner steps make less progress a round. On the 34 corpus seeds of the exploration family,
/// the refinement split per agent (ADMM coupled) gave objectives a median 11 % higher (up to
/// 72 %); on the 340 scenarios of the other families, 338 within 0.1 % of the whole rounds'
/// and every plan secure (BENCHMARKS.md, session 23).
fn agent_blocks(
    free: &FreePoints,
    decomposition: Decomposition,
    exact_model: bool,
) -> Option<Vec<u32>> {
    // the moving agents' columns are consecutive, `per_agent` each
    let per_agent = free.steps().saturating_sub(1) * free.dim();
    let moving = free.n_vars() / per_agent.max(1);
    let split = match decomposition {
        Decomposition::Coupled => false,
        Decomposition::PerAgent => moving >= 2,
        Decomposition::Auto => {
            moving >= 2 && free.n_vars() >= PER_AGENT_MIN_VARIABLES && exact_model
        }
    };
    split.then(|| (0..free.n_vars()).map(|c| (c / per_agent) as u32).collect())
}

/// Refines `positions` (agent-major, start and goal included) under the choices `ch`.
pub fn refine(
    problem: &Problem,
    objective: &dyn Objective,
    positions: &[Vec3],
    ch: &Choices,
    settings: &RefineSettings,
) -> Result<Refined, RefineError> {
    settings.validate()?;
    let s = problem.scenario;
    let x = positions.to_vec();
    let mut grad = vec![Vec3::zeros(); x.len()];
    let value = objective.value_gradient(&x, &mut grad);
    let viol = violations(problem, &x, ch, settings.reachability);
    let settings = &penalty_scaled(s, settings, &grad, value);
    let mut out = Refined {
        positions: x.clone(),
        rounds: 0,
        objective_before: value,
        objective: value,
        max_slack: viol.max,
        violation_sum: viol.sum,
        stationary: false,
        certified: false,
        per_agent_solves: 0,
        whole_solves: 0,
    };
    if s.steps < 2 {
        out.stationary = true;
        return Ok(out);
    }
    let free = FreePoints::of_agents(s, settings.moving_agents.as_deref());
    let run = Refinement {
        problem,
        objective,
        ch,
        settings,
        // what the agents that do not move break, no round can mend: the stopping test
        // allows it
        fixed_violation: settings.moving_agents.as_deref().map_or(0.0, |moving| {
            replan::fixed_violation(problem, &x, ch, settings.reachability, moving)
        }),
        blocks: agent_blocks(
            &free,
            settings.decomposition,
            objective.exact_quadratic_model(),
        ),
        free,
        solves: Default::default(),
        trace: std::env::var_os("COPLAN_TRACE_REFINE").is_some(),
    };
    let mut at = Current {
        trial: x.clone(),
        grad_trial: grad.clone(),
        x,
        grad,
        value,
        viol,
    };
    let delta = settings.trust_fraction * s.world_size();
    let stop = run.rounds(&mut at, delta)?;
    (out.rounds, out.stationary, out.certified) = (stop.rounds, stop.stationary, stop.certified);
    out.positions = at.x;
    out.objective = at.value;
    out.max_slack = at.viol.max;
    out.violation_sum = at.viol.sum;
    (out.per_agent_solves, out.whole_solves) = run.solves.get();
    Ok(out)
}

/// What stays fixed through a refinement's rounds.
struct Refinement<'a> {
    problem: &'a Problem<'a>,
    objective: &'a dyn Objective,
    ch: &'a Choices,
    settings: &'a RefineSettings,
    free: FreePoints,
    /// The largest violation of a constraint of agents that do not move.
    fixed_violation: f64,
    /// The block (moving agent) of each free column when the SOCPs are split per agent.
    blocks: Option<Vec<u32>>,
    /// SOCPs solved so far: split per agent, whole.
    solves: std::cell::Cell<(usize, usize)>,
    trace: bool,
}

/// The refinement's current point, and the buffers of a trial step.
struct Current {
    x: Vec<Vec3>,
    grad: Vec<Vec3>,
    value: f64,
    viol: Violations,
    trial: Vec<Vec3>,
    grad_trial: Vec<Vec3>,
}

impl Refinement<'_> {
    /// The SOCP rounds from `at` with trust region `delta`, until the stopping test, the
    /// certificate, the round limit, or three solver failures in a row.
    fn rounds(&self, at: &mut Current, mut delta: f64) -> Result<Stop, RefineError> {
        let (s, settings) = (self.problem.scenario, self.settings);
        let (mut rounds, mut failures, mut stale) = (0, 0, 0);
        let stop = |rounds, stationary, certified| Stop {
            rounds,
            stationary,
            certified,
        };
        let stopped = || {
            let flag = settings.stop.as_ref();
            flag.is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
        };
        let mut split = SplitState {
            whole_next: false,
            whole_from_now: self.blocks.is_none(),
        };
        let mut progress = ProgressWindow::starting_at(STALL_ROUNDS, STALL_FRACTION, at.viol.max);
        while rounds < settings.max_rounds && failures < 3 && !stopped() {
            rounds += 1;
            let t_round = std::time::Instant::now();
            let small = settings.rel_tol * at.value.abs().max(1e-12);
            let Some(step) = self.round_split_first(at, delta, small, &mut split)? else {
                // the interior-point solver gave up (e.g. a start that breaks a constraint
                // without slack by more than the trust region can repair): a smaller step
                failures += 1;
                delta *= 0.5;
                continue;
            };
            failures = 0;
            if self.settled(&at.viol) && step.model_decrease <= small {
                // a feasible point where the model itself promises less than the stopping
                // test's decrease: stationary (more rounds would be rejected at rounding level)
                // (certified when the SOCP's own optimum, within the interior-point
                // tolerance of this point, is, and the point meets the certificate's test)
                let at_optimum = step.model_decrease <= 1e-8 * at.value.abs().max(1.0);
                let certified = at_optimum && self.feasible(&at.viol) && self.certifies(&step);
                return Ok(stop(rounds, true, certified));
            }
            // a point that breaks constraints, where the model (the best the linearization
            // allows within the trust region) lowers the merit by nothing, round after round
            // while the region shrinks: the structure this refinement keeps fixed (window
            // steps, obstacle sides) cannot be met here (a 12-robot hall whose meetings make a
            // robot round a rack's corner at top speed, closer than the margin allows, ran 30
            // such rounds). After `STALE_ROUNDS` of them the caller tries its next start or a
            // smaller margin (stopping at the first lost 4 of the corpus's secure plans, which
            // later rounds from a moved point mended)
            if !self.settled(&at.viol) && step.model_decrease <= small {
                stale += 1;
                if stale >= STALE_ROUNDS || self.at_fixed_point(at, &step, delta) {
                    return Ok(stop(rounds, false, false));
                }
            } else {
                stale = 0;
            }
            match self.try_step(at, &step, delta, small) {
                Some(stationary) => {
                    if self.trace {
                        trace_round(rounds, t_round, at, &step, delta);
                    }
                    let certified = self.feasible(&at.viol) && self.certifies(&step);
                    if certified || (stationary && step.whole) {
                        return Ok(stop(rounds, true, certified));
                    }
                    split.whole_next = stationary;
                }
                None => {
                    // the model overestimated the decrease (a nonquadratic objective): shrink
                    delta *= 0.5;
                    if delta < 1e-6 * s.world_size() {
                        return Ok(stop(rounds, true, false));
                    }
                }
            }
            // the stall test (STALL_ROUNDS) at a broken point
            if self.settled(&at.viol) {
                progress = ProgressWindow::new(STALL_ROUNDS, STALL_FRACTION);
            } else if progress.record(at.viol.max) {
                return Ok(stop(rounds, false, false));
            }
        }
        Ok(stop(rounds, false, false))
    }

    /// One round's step, split per agent when `split` allows it ([`SplitState`]) and no row
    /// that couples agents is broken ([`Refinement::breaks_coupled_rows`]), else whole. A
    /// split step that promises less than `small` (the stopping test's decrease), or that
    /// leaves a broken point with a shortfall ([`Refinement::leaves_shortfall`]), is solved
    /// again whole, and the later rounds are solved whole.
    fn round_split_first(
        &self,
        at: &Current,
        delta: f64,
        small: f64,
        split: &mut SplitState,
    ) -> Result<Option<RoundStep>, RefineError> {
        let settled = self.settled(&at.viol);
        let try_split = !std::mem::take(&mut split.whole_next)
            && !split.whole_from_now
            && !self.breaks_coupled_rows(&at.viol);
        let solved = self.round(&at.x, &at.grad, delta, at.viol.max, try_split)?;
        let falls_short = |step: &RoundStep| {
            !step.whole && (step.model_decrease <= small || self.leaves_shortfall(settled, step))
        };
        if !solved.as_ref().is_some_and(falls_short) {
            return Ok(solved);
        }
        // the split promises (almost) nothing, or leaves a broken point broken, where the
        // whole SOCP may do better
        split.whole_from_now = true;
        self.round(&at.x, &at.grad, delta, at.viol.max, false)
    }

    /// Whether a row that couples agents (a co-observation, a separation) is broken at the
    /// point by more than `1e-5` of the world's size. The split gives each of its agents half
    /// of such a row's constants (a meeting: both within half the radius of the pair's
    /// midpoint), so it mends a missed meeting only where both agents can close half the gap;
    /// where one cannot (a rack in its way) the split step leaves a shortfall and the round is
    /// solved again whole. Measured (BENCHMARKS.md, session 24): on the 374 corpus scenarios
    /// planned with `--decomposition per-agent`, 58 of the 65 split attempts at points whose
    /// coupled rows were broken by 1e-4 to 1e-2 m fell short (49 of 135 between 1e-6 and 1e-4
    /// m), and on the scale bench's fleets the only such points were the hall's timed guesses
    /// (broken by 2.8 m), each split attempt there falling short; at the other families' split
    /// attempts no coupled row was broken.
    fn breaks_coupled_rows(&self, viol: &Violations) -> bool {
        viol.coupled > coupled_break(self.problem.scenario)
    }

    /// Whether a split `step` from a broken point (`settled` false) leaves any shortfall (a
    /// slack above the stopping tests' precision). A broken point is where the split falls
    /// short of the whole SOCP: the whole one may mend a shortfall by moving the partners of an
    /// agent, which the split holds to their halves. Measured (BENCHMARKS.md, session 23):
    /// splitting every round made the hall's failed first start at 100 × 400 run 13 rounds a
    /// team instead of 5 (22.2 s against 5.2 s; its split steps traded objective for slack and
    /// never met the stale test), and a split step that only lowered the shortfall, accepted,
    /// gave a worse timed guess (19.2 s).
    fn leaves_shortfall(&self, settled: bool, step: &RoundStep) -> bool {
        !settled && step.max_slack > stopping_precision(self.problem.scenario)
    }

    /// Whether `step`, from a point that breaks constraints, is the round map's fixed point:
    /// the SOCP's optimum is the point itself to the interior-point tolerance (the model
    /// promises no decrease of the objective, `|Δ| ≤ 1e-8` of it, nor of the largest
    /// shortfall, and the step moves no coordinate by more than `1e-4` of the trust region
    /// `delta`). The next round then solves the same SOCP from the same point and ends the
    /// same way, as would every round up to [`STALE_ROUNDS`]: stopping now gives the stale
    /// stop without the repeats (a 30-robot hall's failed first start ran three such repeats
    /// per team, 100-170 ms each; at 1000 × 400, where each is a 50 s SOCP, a 3 mm step in
    /// its 2.5 km world, just over the 1e-6 of the world first asked, kept them going).
    fn at_fixed_point(&self, at: &Current, step: &RoundStep, delta: f64) -> bool {
        let largest_move = step.d.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        step.model_decrease.abs() <= 1e-8 * at.value.abs().max(1.0)
            && step.max_slack >= at.viol.max - 1e-9
            && largest_move <= 1e-4 * delta
    }

    /// Whether `step` (taken, at a point that meets every constraint) certifies its point
    /// optimal: an exact quadratic model, no slack, and no multiplier on a local row (one that
    /// depends on the linearization point or on a window's chosen step).
    fn certifies(&self, step: &RoundStep) -> bool {
        self.objective.exact_quadratic_model()
            && step.max_slack <= CERTIFIED_SLACK
            && step.local_dual <= CERTIFIED_LOCAL_DUAL
    }

    /// Solves one SOCP round from `x0`; returns the step, or `None` when the solver did not
    /// solve it. Rows farther than a few steps of motion (or, for an agent with a constraint
    /// broken at `x0`, twice its largest violation there; `shortfall` is the largest of all)
    /// from the current point are left out until a step breaks them ([`Forced`]); after two
    /// such repairs every row the trust region can reach is written.
    fn round(
        &self,
        x0: &[Vec3],
        grad: &[Vec3],
        delta: f64,
        shortfall: f64,
        split: bool,
    ) -> Result<Option<RoundStep>, RefineError> {
        let (s, ch, settings) = (self.problem.scenario, self.ch, self.settings);
        let motion = s.agents.iter().map(|a| a.vmax).fold(0.0, f64::max) * s.dt;
        // a round that mends a shortfall `e` moves points by about `e`, so the rows within
        // twice that are written from the first attempt too: the timed guess breaks speed and
        // obstacles by metres, and its round needed a second solve for the rows its first step
        // broke (the hall at 30 × 160: two SOCPs of 62 ms a sub-team, now one of 66 ms)
        // (per agent: only the agents whose constraints are broken move that far; the others'
        // rows within a few steps of motion, as in any round: at 100 × 400 in the warehouse
        // aisles, whose racks put 20 rows a point within a band of 4.8 m, the guess's round
        // had 1.07 M rows and took 739 MB, BENCHMARKS.md)
        let base = 4.0 * motion;
        let near = base.max(2.0 * shortfall);
        let agent_near = (near > base).then(|| {
            let mut by_agent = vec![base; s.agents.len()];
            let reachability = settings.reachability;
            constraints::for_each_violation(self.problem, x0, ch, reachability, |agents, e| {
                for &a in agents {
                    by_agent[a] = by_agent[a].max(2.0 * e);
                }
            });
            by_agent
        });
        let mut forced = Forced::default();
        let mut trial = x0.to_vec();
        let reach = delta * (s.dim as f64).sqrt();
        for attempt in 0.. {
            let model = Linearization {
                problem: self.problem,
                layout: &self.free,
                x0,
                delta,
                slack_weight: settings.slack_weight,
                near: if attempt < 2 { near.min(reach) } else { reach },
                agent_near: agent_near.as_deref().filter(|_| attempt < 2),
                forced: &forced,
            };
            let blocks = self.blocks.as_deref().filter(|_| split);
            let (per_agent, whole) = self.solves.get();
            self.solves.set(if blocks.is_some() {
                (per_agent + 1, whole)
            } else {
                (per_agent, whole + 1)
            });
            let Some(step) = solve_round(&model, grad, self.objective, ch, settings, blocks)?
            else {
                return Ok(None);
            };
            if model.near >= model.reach() {
                return Ok(Some(step));
            }
            step_to(model.layout, x0, &step.d, &mut trial);
            let broken = constraints::broken_rows(&model, &trial, ch, settings.reachability);
            if broken.is_empty() {
                return Ok(Some(step));
            }
            forced.extend(broken);
        }
        unreachable!("the third attempt writes every row")
    }

    /// Whether `viol` meets every constraint (but what the agents that do not move break), to
    /// 1e-7 m: the test of the certificate.
    fn feasible(&self, viol: &Violations) -> bool {
        viol.max <= self.fixed_violation.max(1e-7)
    }

    /// Whether `viol` meets every constraint to the interior-point solver's precision, `1e-7`
    /// of the world's size (at least 1e-7 m): the stopping tests' feasibility.
    ///
    /// A row the start misses by `e` gets a slack of at most `e`, so a violation left at the
    /// solver's precision by one round is never mended by the next. On the largest problems
    /// Clarabel ends `AlmostSolved` and leaves 1-2e-7 m (a hall of 50 robots × 400 steps in a
    /// 280 m world): with the absolute 1e-7 m every later round there counted as a broken
    /// point's, and the run went on to the stale limit, three to four SOCPs of 1.5-4.6 s each
    /// past its stopping test, per sub-team.
    fn settled(&self, viol: &Violations) -> bool {
        viol.max
            <= self
                .fixed_violation
                .max(stopping_precision(self.problem.scenario))
    }

    /// Takes `step` from `at` when the exact-penalty merit on the true constraints (not the
    /// model's slack) does not increase: `Some(stationary)`, stationary when the stopping test
    /// is met; `None` (the point unchanged) when the merit rose.
    fn try_step(&self, at: &mut Current, step: &RoundStep, delta: f64, small: f64) -> Option<bool> {
        let settings = self.settings;
        step_to(&self.free, &at.x, &step.d, &mut at.trial);
        let new_value = self.objective.value_gradient(&at.trial, &mut at.grad_trial);
        let new_viol = violations(self.problem, &at.trial, self.ch, settings.reachability);
        let merit_old = at.value + settings.slack_weight * at.viol.sum;
        let merit_new = new_value + settings.slack_weight * new_viol.sum;
        if merit_new > merit_old + 1e-12 * merit_old.abs().max(1.0) {
            return None;
        }
        let decrease = merit_old - merit_new;
        // a round that mends violations lowers the merit a lot and the objective not at all:
        // when its step, optimal for the model, stayed well inside the trust region, the
        // next round has nothing left to gain either
        let objective_settled =
            (at.value - new_value).abs() <= small && step.d.iter().all(|v| v.abs() < 0.5 * delta);
        std::mem::swap(&mut at.x, &mut at.trial);
        std::mem::swap(&mut at.grad, &mut at.grad_trial);
        at.value = new_value;
        at.viol = new_viol;
        Some(self.settled(&at.viol) && (decrease.abs() <= small || objective_settled))
    }
}

/// The settings with the exact penalty's weight scaled: the penalty must outweigh the
/// constraints' multipliers, which scale like the objective's gradient, so the weight is
/// relative to it (a 100 km world has gradients 10^5 times a 1 m one's).
fn penalty_scaled(
    s: &Scenario,
    settings: &RefineSettings,
    grad: &[Vec3],
    value: f64,
) -> RefineSettings {
    let grad_scale = gradient_scale(grad)
        .max(value.abs() / s.world_size())
        .max(1.0);
    RefineSettings {
        slack_weight: settings.slack_weight * grad_scale,
        ..settings.clone()
    }
}

/// The objective's gradient scale: its largest component.
fn gradient_scale(grad: &[Vec3]) -> f64 {
    grad.iter().map(|g| g.amax()).fold(0.0, f64::max)
}

/// `trial = x + d` on the free points (`d` over the free variables).
fn step_to(layout: &FreePoints, x: &[Vec3], d: &[f64], trial: &mut [Vec3]) {
    for (p, c) in layout.columns() {
        let i = layout.index(p);
        for k in 0..layout.dim() {
            trial[i][k] = x[i][k] + d[c + k];
        }
    }
}

/// Sum and largest of the constraints' true violations, in the refinement's units (metres; a
/// focal shortfall `2a + 2m − φ` for reachability), with the same tightening as the SOCP, and
/// the largest of those of the rows that couple agents (co-observations, separations).
struct Violations {
    sum: f64,
    max: f64,
    coupled: f64,
}

fn violations(problem: &Problem, x: &[Vec3], ch: &Choices, reachability: bool) -> Violations {
    let mut v = Violations {
        sum: 0.0,
        max: 0.0,
        coupled: 0.0,
    };
    constraints::for_each_violation(problem, x, ch, reachability, |agents, e| {
        v.sum += e;
        v.max = v.max.max(e);
        if agents.len() > 1 {
            v.coupled = v.coupled.max(e);
        }
    });
    v
}

/// The largest violation at `x` of the refinement's (tightened) constraints under `ch`, metres
/// (zero when every one is met).
pub fn max_violation(problem: &Problem, x: &[Vec3], ch: &Choices, reachability: bool) -> f64 {
    violations(problem, x, ch, reachability).max
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};

    /// The `length` objective of weight 1 on `s`.
    fn length(s: &Scenario) -> crate::objective::length::SquaredLength {
        crate::objective::length::SquaredLength {
            weight: 1.0,
            n_agents: s.agents.len(),
            steps: s.steps,
        }
    }

    /// The SOCP with the far rows left out until they break gives the step of the SOCP with
    /// every row the trust region reaches, to the interior-point precision (lazy constraint
    /// generation is exact), from the
    /// balanced straight-route start of generated scenarios with obstacles near the paths.
    #[test]
    fn lazy_rows_give_the_full_socp_step() {
        let mut compared = 0;
        for (family, seed) in (0..4).flat_map(|k| [(Family::Passage, k), (Family::Drones3d, k)]) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let problem = Problem::new(&s);
            let x = crate::solve::guess::initial_guess(&problem);
            let ch = crate::solve::choices::balanced_choices(&s);
            let objective = length(&s);
            let mut grad = vec![Vec3::zeros(); x.len()];
            objective.value_gradient(&x, &mut grad);
            let settings = RefineSettings::default();
            let delta = settings.trust_fraction * s.world_size();
            let run = Refinement {
                problem: &problem,
                objective: &objective,
                ch: &ch,
                settings: &settings,
                free: FreePoints::all(&s),
                fixed_violation: 0.0,
                blocks: None,
                solves: Default::default(),
                trace: false,
            };
            let forced = Forced::default();
            let mut full = Linearization {
                problem: &problem,
                layout: &run.free,
                x0: &x,
                delta,
                slack_weight: settings.slack_weight,
                near: 0.0,
                agent_near: None,
                forced: &forced,
            };
            full.near = full.reach();
            let Some(full) = solve_round(&full, &grad, &objective, &ch, &settings, None).unwrap()
            else {
                continue;
            };
            // the first attempt's rows as far as a few steps of motion, then as far as twice
            // the start's largest violation
            let shortfall = violations(&problem, &x, &ch, true).max;
            for shortfall in [0.0, shortfall] {
                let Some(lazy) = run.round(&x, &grad, delta, shortfall, false).unwrap() else {
                    continue;
                };
                let (d_lazy, d_full) = (&lazy.d, &full.d);
                // the length objective is quadratic: its value at the step is the model's
                let value = |d: &[f64]| {
                    let mut trial = x.clone();
                    step_to(&FreePoints::all(&s), &x, d, &mut trial);
                    objective.value_gradient(&trial, &mut grad.clone())
                };
                let (v_lazy, v_full) = (value(d_lazy), value(d_full));
                // the SOCPs minimize the model plus the slacks' cost, so where slack remains
                // (the routes miss windows here) the objective is determined to the solver's
                // precision of the whole, not of its own value
                let slack_cost = lazy.slack_cost.max(full.slack_cost);
                assert!(
                    (v_lazy - v_full).abs() <= 1e-5 * v_full.abs() + 1e-7 * slack_cost,
                    "{family:?} {seed} (shortfall {shortfall:.2e}): objective {v_lazy} with lazy rows, {v_full} with all (slack cost {slack_cost:.3e})"
                );
                let gap = d_lazy
                    .iter()
                    .zip(d_full)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(gap < 1e-2, "{family:?} {seed}: steps differ by {gap:.2e} m");
                compared += 1;
            }
        }
        assert!(compared >= 6, "only {compared} rounds solved");
    }

    /// Seeds 0-3 of every generated family with at least two agents and two steps, as
    /// scenarios.
    fn multi_agent_cases() -> impl Iterator<Item = (crate::generate::Generated, Scenario)> {
        Family::ALL
            .iter()
            .flat_map(|&f| (0..4).map(move |k| generate(f, k)))
            .map(|g| {
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                (g, s)
            })
            .filter(|(_, s)| s.agents.len() >= 2 && s.steps >= 2)
    }

    /// On the refinement's own rounds (the balanced straight-route start of generated
    /// scenarios of every family with at least two agents), the step of the SOCP split per
    /// agent is no better than the whole SOCP's (an inner approximation: the split meets the
    /// whole program's rows), and where the split rows carry no multiplier (`whole`) it is the
    /// whole SOCP's step.
    #[test]
    fn the_per_agent_round_is_an_inner_step_and_the_whole_step_when_its_split_rows_are_free() {
        let (mut whole_steps, mut inner_steps) = (0, 0);
        for (g, s) in multi_agent_cases() {
            let (family, seed) = (g.family, g.seed);
            let problem = Problem::new(&s);
            let routes = crate::solve::guess::initial_guess(&problem);
            let planted: Vec<Vec3> = g.planted.concat();
            let ch = crate::solve::choices::balanced_choices(&s);
            let objective = length(&s);
            let free = FreePoints::all(&s);
            let blocks = agent_blocks(&free, Decomposition::PerAgent, true).unwrap();
            for x in [routes, planted] {
                let mut grad = vec![Vec3::zeros(); x.len()];
                objective.value_gradient(&x, &mut grad);
                let settings = penalty_scaled(&s, &RefineSettings::default(), &grad, 0.0);
                let forced = Forced::default();
                let mut model = Linearization {
                    problem: &problem,
                    layout: &free,
                    x0: &x,
                    delta: settings.trust_fraction * s.world_size(),
                    slack_weight: settings.slack_weight,
                    near: 0.0,
                    agent_near: None,
                    forced: &forced,
                };
                model.near = model.reach();
                let solve = |blocks| {
                    solve_round(&model, &grad, &objective, &ch, &settings, blocks).unwrap()
                };
                let (Some(whole), Some(split)) = (solve(None), solve(Some(&blocks))) else {
                    continue;
                };
                // the SOCP's objective: the model's change plus the slacks' cost
                let cost = |st: &RoundStep| st.slack_cost - st.model_decrease;
                let tol = 1e-6 * (1.0 + cost(&whole).abs() + whole.model_decrease.abs());
                assert!(
                    cost(&split) >= cost(&whole) - tol,
                    "{family:?} {seed}: the split's SOCP objective {} is below the whole's {}",
                    cost(&split),
                    cost(&whole)
                );
                assert!(whole.whole);
                if split.whole {
                    assert!(
                        (cost(&split) - cost(&whole)).abs() <= tol,
                        "{family:?} {seed}: free split rows, but objective {} against {}",
                        cost(&split),
                        cost(&whole)
                    );
                    whole_steps += 1;
                } else {
                    inner_steps += 1;
                }
            }
        }
        assert!(
            whole_steps >= 2 && inner_steps >= 20,
            "{whole_steps} whole steps, {inner_steps} inner"
        );
    }

    /// A round from a point that misses a meeting is solved whole without a split attempt;
    /// from one that meets every coupled row, per agent first.
    #[test]
    fn a_point_that_breaks_a_coupled_row_is_solved_whole_first() {
        let (mut broken, mut met) = (0, 0);
        for (g, s) in multi_agent_cases() {
            let (family, seed) = (g.family, g.seed);
            let problem = Problem::new(&s);
            let ch = crate::solve::choices::balanced_choices(&s);
            let objective = length(&s);
            let settings = RefineSettings {
                max_rounds: 1,
                decomposition: Decomposition::PerAgent,
                ..RefineSettings::default()
            };
            let routes = crate::solve::guess::initial_guess(&problem);
            let planted: Vec<Vec3> = g.planted.concat();
            for x in [routes, planted] {
                let viol = violations(&problem, &x, &ch, settings.reachability);
                let out = refine(&problem, &objective, &x, &ch, &settings).unwrap();
                if viol.coupled > coupled_break(&s) {
                    broken += 1;
                    assert_eq!(out.per_agent_solves, 0, "{family:?} {seed}: split tried");
                    assert!(out.whole_solves >= 1, "{family:?} {seed}: no solve");
                } else if viol.max == 0.0 {
                    met += 1;
                    assert!(
                        out.per_agent_solves >= 1,
                        "{family:?} {seed}: a met point's round was not split"
                    );
                }
            }
        }
        assert!(broken >= 5 && met >= 5, "{broken} broken, {met} met starts");
    }

    /// `Auto` splits a large fleet's SOCPs per agent for `length` but not for an inexact
    /// model, nor below [`PER_AGENT_MIN_VARIABLES`]; `PerAgent` splits whenever two agents
    /// move, `Coupled` never; each block is one agent's columns.
    #[test]
    fn the_refinement_decomposition_is_chosen_from_size_and_objective() {
        let g = generate(Family::Lanes, 0);
        let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
        let small = FreePoints::all(&s);
        assert!(small.n_vars() < PER_AGENT_MIN_VARIABLES);
        assert!(agent_blocks(&small, Decomposition::Auto, true).is_none());
        assert!(agent_blocks(&small, Decomposition::Coupled, true).is_none());
        let blocks = agent_blocks(&small, Decomposition::PerAgent, false).unwrap();
        let per_agent = (s.steps - 1) * s.dim;
        for (c, &b) in blocks.iter().enumerate() {
            assert_eq!(b as usize, c / per_agent);
        }
        let mut large = s.clone();
        large.steps = PER_AGENT_MIN_VARIABLES / (s.agents.len() * s.dim) + 2;
        let large = FreePoints::all(&large);
        assert!(large.n_vars() >= PER_AGENT_MIN_VARIABLES);
        assert!(agent_blocks(&large, Decomposition::Auto, true).is_some());
        assert!(agent_blocks(&large, Decomposition::Auto, false).is_none());
    }
}
