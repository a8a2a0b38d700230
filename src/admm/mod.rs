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

pub(crate) mod problem;
pub(crate) mod workspace;

use crate::constraints::ConstraintMap;
use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::scenario::{Formulation, Scenario};
use problem::Observation;
use std::time::Instant;
use workspace::Workspace;

/// Why the solver stopped (separate from errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverStatus {
    Converged,
    IterationLimit,
    TimeLimit,
    Stalled,
}

impl SolverStatus {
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
    /// Lock the windowed choices after this many iterations. Default 50.
    pub lock_after: usize,
    /// Enforce the reachability constraints. Default: the scenario's `[security] reachability`.
    pub reachability: bool,
    pub formulation: Formulation,
    /// Run the convex-concave refinement ([`crate::refine`]) after ADMM. Default true.
    pub refine: bool,
    /// Start from [`crate::refine::timed_initial_guess`] (meetings, waypoints and sensor
    /// observations at balanced steps of their windows) when no initial plan is given.
    /// Default true.
    pub timed_initial_guess: bool,
}

impl Settings {
    pub fn for_scenario(s: &Scenario) -> Self {
        Self {
            rho: 10.0,
            tolerance: 1e-4,
            dual_tolerance: 1e-3,
            max_iterations: 2000,
            max_polish_iterations: 300,
            time_limit: None,
            lock_after: 50,
            reachability: s.security.reachability,
            formulation: s.security.formulation,
            refine: true,
            timed_initial_guess: true,
        }
    }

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
        Ok(())
    }
}

/// Progress report, once per iteration.
#[derive(Clone, Debug)]
pub struct Progress {
    pub phase: &'static str,
    pub iteration: usize,
    pub primal: f64,
    pub dual: f64,
    pub violation: f64,
    pub rho: f64,
    pub objective: f64,
}

/// The optimizer's result.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Every point, agent-major, `steps + 1` per agent.
    pub positions: Vec<Vec3>,
    pub observations: Vec<Observation>,
    pub status: SolverStatus,
    pub iterations: usize,
    pub polish_iterations: usize,
    pub seconds: f64,
    pub objective: f64,
    pub max_violation: f64,
    pub primal_residual: f64,
    pub dual_residual: f64,
    /// The constraint with the largest violation and its amount.
    pub worst: Option<(String, f64)>,
    /// The step chosen in every window (what the refinement keeps).
    pub choices: crate::refine::Choices,
    /// SOCP rounds of the refinement after ADMM (0 when it did not run).
    pub refine_rounds: usize,
    /// The objective ADMM (with polishing) stopped at, before the refinement.
    pub objective_admm: f64,
}

struct State {
    constraints: Vec<Box<dyn ConstraintMap>>,
    n_base: usize,
    ws: Workspace,
    d: Vec<f64>,
    z: Vec<f64>,
    u: Vec<f64>,
}

fn build(
    s: &Scenario,
    settings: &Settings,
    base: Vec<Box<dyn ConstraintMap>>,
    objective: &dyn Objective,
    positions: &[Vec3],
) -> Result<State, SolveError> {
    let n_base = base.len();
    let mut constraints = base;
    if settings.reachability {
        let obs = problem::realized_observations(s, &constraints);
        constraints.extend(problem::reachability_constraints(
            s,
            &obs,
            settings.formulation,
        ));
    }
    let ws = Workspace::new(problem::layout(s), &constraints, &objective.hessian_model())?;
    let rows = ws.total_rows;
    let mut st = State {
        constraints,
        n_base,
        ws,
        d: vec![0.0; rows],
        z: vec![0.0; rows],
        u: vec![0.0; rows],
    };
    st.ws.evaluate(&st.constraints, positions, &mut st.d);
    st.z.copy_from_slice(&st.d);
    project_all(&mut st);
    Ok(st)
}

fn project_all(st: &mut State) {
    for (k, c) in st.constraints.iter_mut().enumerate() {
        let slot = &st.ws.slots[k];
        c.project(&mut st.z[slot.offset..slot.offset + slot.rows]);
    }
}

fn max_violation(st: &State) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for (k, c) in st.constraints.iter().enumerate() {
        let slot = &st.ws.slots[k];
        let v = c.violation(&st.d[slot.offset..slot.offset + slot.rows]);
        if v > worst.0 {
            worst = (v, k);
        }
    }
    worst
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

/// Merit `Φ(x) + ρ/2 |D(x) − z + u|²` at `positions` (evaluates the constraints into `st.d`).
fn merit(
    st: &mut State,
    objective: &dyn Objective,
    positions: &[Vec3],
    grad: &mut [Vec3],
    rho: f64,
) -> f64 {
    let phi = objective.value_gradient(positions, grad);
    st.ws.evaluate(&st.constraints, positions, &mut st.d);
    let r2: f64 =
        st.d.iter()
            .zip(&st.z)
            .zip(&st.u)
            .map(|((d, z), u)| (d - z + u) * (d - z + u))
            .sum();
    phi + 0.5 * rho * r2
}

/// A setting outside its domain ([`Settings::validate`]).
#[derive(Clone, Debug, thiserror::Error)]
#[error("{field} must be {requirement}, got {value}")]
pub struct SettingsError {
    pub field: &'static str,
    pub requirement: &'static str,
    pub value: f64,
}

/// Why the optimizer could not run (as opposed to a [`SolverStatus`], which says how a run
/// that did happen ended).
#[derive(Clone, Debug, thiserror::Error)]
pub enum SolveError {
    #[error("settings: {0}")]
    Settings(#[from] SettingsError),
    /// The sparse factorization of the x-update failed (a singular or non-finite system).
    #[error("the x-update's linear system: {stage}: {detail}")]
    LinearSystem { stage: &'static str, detail: String },
    #[error("refinement: {0}")]
    Refine(#[from] crate::refine::RefineError),
}

/// Runs ADMM from `initial` (agent-major points; start and goal are taken from the scenario).
pub fn solve(
    s: &Scenario,
    settings: &Settings,
    objective: &dyn Objective,
    initial: &[Vec3],
    mut progress: impl FnMut(&Progress),
) -> Result<Solution, SolveError> {
    settings.validate()?;
    let t0 = Instant::now();
    let n = s.steps + 1;
    let mut positions = initial.to_vec();
    for (a, agent) in s.agents.iter().enumerate() {
        positions[a * n] = agent.start;
        positions[a * n + s.steps] = agent.goal;
    }
    if s.steps < 2 {
        // no free point: nothing to optimize
        let base = problem::base_constraints(s, &positions);
        let mut st = build(s, settings, base, objective, &positions)?;
        let mut g = vec![Vec3::zeros(); positions.len()];
        let obj = merit(&mut st, objective, &positions, &mut g, 0.0);
        let (v, k) = max_violation(&st);
        return Ok(Solution {
            choices: problem::choices(s, &st.constraints),
            refine_rounds: 0,
            objective_admm: obj,
            observations: problem::realized_observations(s, &st.constraints),
            positions,
            status: SolverStatus::Converged,
            iterations: 0,
            polish_iterations: 0,
            seconds: t0.elapsed().as_secs_f64(),
            objective: obj,
            max_violation: v,
            primal_residual: 0.0,
            dual_residual: 0.0,
            worst: (v > 0.0).then(|| (st.constraints[k].label(), v)),
        });
    }
    let base = problem::base_constraints(s, &positions);
    let mut st = build(s, settings, base, objective, &positions)?;
    let mut x = to_vars(s, &positions);
    let nv = x.len();
    let mut rho = settings.rho;
    let mut lambda = 1e-3 * rho;
    let mut grad = vec![Vec3::zeros(); positions.len()];
    let mut rhs = vec![0.0; nv];
    let mut r = vec![0.0; st.ws.total_rows];
    let mut trial = positions.clone();
    let mut z_old = st.z.clone();
    let mut status = SolverStatus::IterationLimit;
    let (mut primal, mut dual) = (f64::INFINITY, f64::INFINITY);
    let mut iterations = 0;
    let mut polish_iterations = 0;
    let mut last_obs = problem::realized_observations(s, &st.constraints);
    let mut stall = 0usize;
    let mut best_violation = f64::INFINITY;
    let mut polishing = false;
    let total_limit = settings.max_iterations + settings.max_polish_iterations;
    let mut objective_value = objective.value_gradient(&positions, &mut grad);
    let mut grad_trial = grad.clone();
    let mut g = vec![0.0; nv];
    let mut xt = x.clone();
    let mut primal_10 = f64::INFINITY;
    while iterations < total_limit {
        if let Some(limit) = settings.time_limit {
            if t0.elapsed().as_secs_f64() > limit {
                status = SolverStatus::TimeLimit;
                break;
            }
        }
        iterations += 1;
        if polishing {
            polish_iterations += 1;
        }
        // ---- x-update (3a): one accepted LM step. Invariant: `st.d` and the scratch Jacobians
        // are at `positions`, and so are `objective_value` and `grad`.
        let l0 = objective_value + 0.5 * rho * augmented_residual(&st);
        for (i, v) in r.iter_mut().enumerate() {
            *v = st.d[i] - st.z[i] + st.u[i];
        }
        g.iter_mut().for_each(|v| *v = 0.0);
        st.ws.jacobian_transpose_times(&r, &mut g);
        for gi in g.iter_mut() {
            *gi *= rho;
        }
        for a in 0..s.agents.len() {
            for j in 1..s.steps {
                let c = (a * (s.steps - 1) + j - 1) * s.dim;
                for k in 0..s.dim {
                    g[c + k] += grad[a * n + j][k];
                }
            }
        }
        let mut accepted = false;
        for _ in 0..8 {
            for (i, v) in rhs.iter_mut().enumerate() {
                *v = -g[i];
            }
            st.ws.solve(rho, lambda, &mut rhs)?;
            for i in 0..nv {
                xt[i] = x[i] + rhs[i];
            }
            to_positions(s, &xt, &mut trial);
            let phi_t = if polishing {
                0.0
            } else {
                objective.value_gradient(&trial, &mut grad_trial)
            };
            st.ws.evaluate(&st.constraints, &trial, &mut st.d);
            let l1 = phi_t + 0.5 * rho * augmented_residual(&st);
            if l1 <= l0 {
                std::mem::swap(&mut x, &mut xt);
                positions.copy_from_slice(&trial);
                std::mem::swap(&mut grad, &mut grad_trial);
                objective_value = phi_t;
                lambda = (lambda / 3.0).max(1e-9);
                accepted = true;
                break;
            }
            lambda *= 4.0;
            // restore the Jacobians at the current point
            st.ws.evaluate(&st.constraints, &positions, &mut st.d);
        }
        if !accepted {
            stall += 1;
        }
        // ---- z-update (3b) and u-update (3c)
        z_old.copy_from_slice(&st.z);
        if polishing {
            st.u.iter_mut().for_each(|u| *u = 0.0);
        }
        for i in 0..st.z.len() {
            st.z[i] = st.d[i] + st.u[i];
        }
        project_all(&mut st);
        for i in 0..st.u.len() {
            st.u[i] += st.d[i] - st.z[i];
        }
        primal =
            st.d.iter()
                .zip(&st.z)
                .map(|(d, z)| (d - z).abs())
                .fold(0.0, f64::max);
        dual = rho
            * st.z
                .iter()
                .zip(&z_old)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        let (viol, _) = max_violation(&st);
        progress(&Progress {
            phase: if polishing { "polish" } else { "admm" },
            iteration: iterations,
            primal,
            dual,
            violation: viol,
            rho,
            objective: objective_value,
        });
        if viol <= settings.tolerance
            && dual <= settings.dual_tolerance
            && (polishing || primal <= settings.tolerance)
        {
            status = SolverStatus::Converged;
            break;
        }
        if viol < best_violation * 0.999 {
            best_violation = viol;
            stall = 0;
        } else {
            stall += 1;
        }
        // ---- windowed choices: follow them with the reachability intervals, then lock
        if iterations == settings.lock_after {
            for c in st.constraints.iter_mut() {
                c.lock_choice();
            }
        }
        if settings.reachability && iterations <= settings.lock_after {
            let obs = problem::realized_observations(s, &st.constraints);
            if obs != last_obs {
                last_obs = obs;
                let base: Vec<Box<dyn ConstraintMap>> = st.constraints.drain(..st.n_base).collect();
                let (zb, ub) = (
                    st.z[..st
                        .ws
                        .slots
                        .get(st.n_base)
                        .map(|sl| sl.offset)
                        .unwrap_or(st.z.len())]
                        .to_vec(),
                    st.u.clone(),
                );
                st = build(s, settings, base, objective, &positions)?;
                st.z[..zb.len()].copy_from_slice(&zb);
                st.u[..zb.len()].copy_from_slice(&ub[..zb.len()]);
                r = vec![0.0; st.ws.total_rows];
                z_old = st.z.clone();
            }
        }
        if !polishing {
            // ρ grows while the primal residual does not halve over 10 iterations (nonconvex
            // ADMM needs ρ large enough; lowering it on a large dual residual made it cycle)
            if iterations % 10 == 0 {
                if primal > 0.5 * primal_10 && rho < 1e5 {
                    rho *= 2.0;
                    st.u.iter_mut().for_each(|u| *u /= 2.0);
                }
                primal_10 = primal;
            }
            if iterations >= settings.max_iterations || stall > 200 {
                if viol <= settings.tolerance {
                    status = SolverStatus::Converged;
                    break;
                }
                // Polishing: Gauss-Newton on the feasibility problem min |D(x) − Π(D(x))|²
                // (objective dropped, u = 0, z re-projected every iteration): quadratic
                // convergence onto the active constraints from where ADMM stalled.
                polishing = true;
                stall = 0;
                best_violation = f64::INFINITY;
                rho = rho.max(1e6);
                objective_value = 0.0;
                grad.iter_mut().for_each(|g| *g = Vec3::zeros());
                st.u.iter_mut().for_each(|u| *u = 0.0);
            }
        }
        if polishing && polish_iterations >= settings.max_polish_iterations {
            status = if stall > 50 {
                SolverStatus::Stalled
            } else {
                SolverStatus::IterationLimit
            };
            break;
        }
    }
    st.ws.evaluate(&st.constraints, &positions, &mut st.d);
    objective_value = objective.value_gradient(&positions, &mut grad);
    let (v, k) = max_violation(&st);
    if status != SolverStatus::Converged
        && v <= settings.tolerance
        && status != SolverStatus::TimeLimit
    {
        status = SolverStatus::Converged;
    }
    Ok(Solution {
        choices: problem::choices(s, &st.constraints),
        refine_rounds: 0,
        objective_admm: objective_value,
        observations: problem::realized_observations(s, &st.constraints),
        positions,
        status,
        iterations,
        polish_iterations,
        seconds: t0.elapsed().as_secs_f64(),
        objective: objective_value,
        max_violation: v,
        primal_residual: primal,
        dual_residual: dual,
        worst: (v > 0.0).then(|| (st.constraints[k].label(), v)),
    })
}
