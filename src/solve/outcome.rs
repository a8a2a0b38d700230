//! What the optimizer returns: the final plan with its own status, objective and violation,
//! and, under their own names, the figures of the ADMM run it came from (absent when no ADMM
//! ran, as in a warm start that the refinement alone finished).
//!
//! One meaning per status: [`crate::solve::admm::SolverStatus`] says how an ADMM run ended;
//! [`PlanStatus`] says how the final plan stands against the optimizer's (tightened)
//! constraints, measured at the final plan itself.

use super::admm::{Decomposition, PhaseTimes, Solution, SolverStatus, WorstConstraint};
use super::choices::{Choices, Observation};
use super::progress::PhaseStop;
use crate::geometry::Vec3;

/// How the final plan stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanStatus {
    /// Every constraint of the optimizer (tightened by the margin) is met within the tolerance.
    Converged,
    /// Not every constraint is met: the wall-clock limit stopped the optimizer.
    TimeLimit,
    /// Not every constraint is met: ADMM ran out of iterations and nothing after it ran.
    IterationLimit,
    /// Not every constraint is met: neither ADMM nor the refinement and its repair could
    /// lower the violation further.
    Stalled,
}

impl PlanStatus {
    /// The status as the plan file writes it (`converged`, `time_limit`, ...).
    pub fn as_str(&self) -> &'static str {
        match self {
            PlanStatus::Converged => "converged",
            PlanStatus::TimeLimit => "time_limit",
            PlanStatus::IterationLimit => "iteration_limit",
            PlanStatus::Stalled => "stalled",
        }
    }

    /// How far the status is from converged (0 converged, higher worse).
    pub fn rank(&self) -> u8 {
        match self {
            PlanStatus::Converged => 0,
            PlanStatus::TimeLimit => 1,
            PlanStatus::IterationLimit => 2,
            PlanStatus::Stalled => 3,
        }
    }
}

impl From<SolverStatus> for PlanStatus {
    /// An ADMM run's status as the plan's, before anything after ADMM ran.
    fn from(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Converged => PlanStatus::Converged,
            SolverStatus::TimeLimit => PlanStatus::TimeLimit,
            SolverStatus::IterationLimit => PlanStatus::IterationLimit,
            SolverStatus::Stalled => PlanStatus::Stalled,
        }
    }
}

/// How an ADMM run ended (what [`Solution`] reports of ADMM itself).
#[derive(Clone, Debug)]
pub struct AdmmRun {
    /// Why ADMM stopped.
    pub status: SolverStatus,
    /// Iterations, polishing included.
    pub iterations: usize,
    /// Polishing iterations.
    pub polish_iterations: usize,
    /// The last primal residual `max |D(x) − z|`.
    pub primal_residual: f64,
    /// The last dual residual.
    pub dual_residual: f64,
    /// The objective where ADMM stopped.
    pub objective: f64,
    /// The largest violation of ADMM's (screened) constraints where it stopped, metres.
    pub max_violation: f64,
    /// ADMM's constraint with the largest violation there.
    pub worst: Option<WorstConstraint>,
    /// How its x-update was solved (`Coupled` or `PerAgent`).
    pub decomposition: Decomposition,
    /// The diagonal blocks its x-update factored apart (1 when coupled).
    pub agent_blocks: usize,
    /// Rows of its constraint map where it stopped (summed over independent teams).
    pub constraint_rows: usize,
}

/// How one phase of one start ended (the solver block's `phases`, `coplan plan -v`): every
/// start the optimizer tried, the dropped ones included, in the order they ran.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseRecord {
    /// The start: `timed`, `routes` or `given` (the caller's or the grid planner's).
    pub start: &'static str,
    /// `admm`, `polish` or `refinement`.
    pub phase: &'static str,
    /// Why it stopped: ADMM and polishing as [`super::progress::StopReason::as_str`]; the
    /// refinement `certified`, `converged` (every constraint met to the tolerance),
    /// `round_limit` or `stalled` (a constraint still broken before the round limit).
    pub reason: &'static str,
    /// ADMM and polishing: the run's iteration count when it stopped; the refinement: the
    /// rounds of the refinement that gave its result (the window repair's last, when it ran).
    pub count: usize,
    /// The largest violation of the phase's constraints where it stopped, metres.
    pub violation: f64,
    /// ADMM and polishing: the largest violation per constraint kind there, the violated
    /// kinds only, largest first (empty for the refinement).
    pub kinds: Vec<(&'static str, f64)>,
}

impl PhaseRecord {
    /// The record of an ADMM phase's stop.
    pub fn of_admm(start: &'static str, stop: &PhaseStop) -> Self {
        PhaseRecord {
            start,
            phase: stop.phase,
            reason: stop.reason.as_str(),
            count: stop.iteration,
            violation: stop.violation,
            kinds: stop.kinds.violated(),
        }
    }
}

/// The optimizer's result.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Every point, agent-major, `steps + 1` per agent.
    pub positions: Vec<Vec3>,
    /// The observations the window steps realize (what the plan lists).
    pub observations: Vec<Observation>,
    /// The step chosen in every window.
    pub choices: Choices,
    /// How the final plan stands.
    pub status: PlanStatus,
    /// The objective at the final plan.
    pub objective: f64,
    /// The largest violation of the optimizer's (tightened) constraints at the final plan,
    /// metres (a focal shortfall for reachability; zero when every one is met).
    pub max_violation: f64,
    /// SOCP rounds of the refinement (0 when it did not run).
    pub refine_rounds: usize,
    /// How the refinement's SOCPs were solved ([`crate::solve::refine::Refined::decomposition`]):
    /// `coupled`, `per_agent` or `mixed`; `None` when it solved none.
    pub refine_decomposition: Option<&'static str>,
    /// Wall-clock time of the whole optimization, seconds.
    pub seconds: f64,
    /// Where the time went.
    pub times: PhaseTimes,
    /// The ADMM run the plan came from; `None` when no ADMM ran (a warm start the refinement
    /// finished, or a plan kept as it was).
    pub admm: Option<AdmmRun>,
    /// How each phase of each start the optimizer tried ended, in order (the dropped starts'
    /// included; empty when no phase ran).
    pub phases: Vec<PhaseRecord>,
}

impl Outcome {
    /// An ADMM run's result as the optimizer's, before anything after ADMM ran: its point, and
    /// its own status as the plan's (`max_violation` ADMM's until the final one is measured).
    pub fn from_admm(sol: Solution, start: &'static str) -> Self {
        let phases = std::iter::once(&sol.admm_stop)
            .chain(&sol.polish_stop)
            .map(|stop| PhaseRecord::of_admm(start, stop))
            .collect();
        Outcome {
            phases,
            status: sol.status.into(),
            positions: sol.positions,
            observations: sol.observations,
            choices: sol.choices,
            objective: sol.objective,
            max_violation: sol.max_violation,
            refine_rounds: 0,
            refine_decomposition: None,
            seconds: sol.seconds,
            times: sol.times,
            admm: Some(AdmmRun {
                status: sol.status,
                iterations: sol.iterations,
                polish_iterations: sol.polish_iterations,
                primal_residual: sol.primal_residual,
                dual_residual: sol.dual_residual,
                objective: sol.objective,
                max_violation: sol.max_violation,
                worst: sol.worst,
                decomposition: sol.decomposition,
                agent_blocks: sol.agent_blocks,
                constraint_rows: sol.constraint_rows,
            }),
        }
    }

    /// ADMM's iterations (polishing included; 0 when no ADMM ran).
    pub fn admm_iterations(&self) -> usize {
        self.admm.as_ref().map_or(0, |a| a.iterations)
    }

    /// Whether the final plan meets every constraint of the optimizer.
    pub fn converged(&self) -> bool {
        self.status == PlanStatus::Converged
    }
}
