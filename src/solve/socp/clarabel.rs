//! The Clarabel backend of [`ConicSolver`]: the program's triplets as Clarabel's compressed
//! columns, its cones as Clarabel's, and Clarabel's status mapped onto [`ConicStatus`].

use super::{Cone, ConicError, ConicSolution, ConicSolver, ConicStatus, Quadratic, Socp};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Clarabel's interior-point method (pure Rust, its own sparse LDL), silent, at most 100
/// iterations, iterative refinement only when a run without it stops short.
/// `COPLAN_TRACE_SOCP=1` prints each solve's size, status, iterations and time (standard
/// error).
#[derive(Clone, Copy, Debug, Default)]
pub struct ClarabelSolver;

/// Clarabel's statuses in the refinement's terms.
fn status(s: SolverStatus) -> ConicStatus {
    match s {
        SolverStatus::Solved | SolverStatus::AlmostSolved => ConicStatus::Solved,
        SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::MaxIterations => ConicStatus::Stopped,
        _ => ConicStatus::Failed,
    }
}

/// Clarabel's name of a status (for traces).
fn name(s: SolverStatus) -> &'static str {
    match s {
        SolverStatus::Solved => "Solved",
        SolverStatus::AlmostSolved => "AlmostSolved",
        SolverStatus::NumericalError => "NumericalError",
        SolverStatus::InsufficientProgress => "InsufficientProgress",
        SolverStatus::MaxIterations => "MaxIterations",
        SolverStatus::PrimalInfeasible => "PrimalInfeasible",
        SolverStatus::DualInfeasible => "DualInfeasible",
        _ => "another status",
    }
}

fn cone(c: &Cone) -> SupportedConeT<f64> {
    match *c {
        Cone::Nonnegative(k) => SupportedConeT::NonnegativeConeT(k),
        Cone::SecondOrder(k) => SupportedConeT::SecondOrderConeT(k),
    }
}

impl ConicSolver for ClarabelSolver {
    /// Solves without Clarabel's iterative refinement of each KKT solve first, and again with
    /// it when that run stops short of its tolerances (numerical trouble, slow progress, the
    /// iteration limit). The second run re-solves the same solver (Clarabel starts every
    /// `solve` from its default point), so the program's matrices are dropped as soon as
    /// Clarabel holds its own copies: at 1000 drones × 400 steps they are 0.2 GB of the peak.
    ///
    /// Measured (issue 23, session 11): refinement off makes the two large SOCPs of a plan
    /// (the timed guess and the refinement's round) 25-35 % faster and a whole 30 × 160 plan
    /// 17-25 % faster on the lanes, tight-lanes, crossing and towers-3d fleets, with the same
    /// ADMM iterations; over the 748 corpus runs (both formulations) every verdict is the same
    /// and every objective within 5e-6 (exploration, whose model is inexact; the others equal).
    fn solve(&self, p: Quadratic, socp: Socp) -> Result<ConicSolution, ConicError> {
        let t = std::time::Instant::now();
        let (n, rows) = (p.n, socp.rows);
        let mut solver = {
            let pm = CscMatrix::new_from_triplets(p.n, p.n, p.i, p.j, p.v);
            let a = CscMatrix::new_from_triplets(socp.rows, socp.n, socp.ai, socp.aj, socp.av);
            let cones: Vec<SupportedConeT<f64>> = socp.cones.iter().map(cone).collect();
            let settings = DefaultSettingsBuilder::default()
                .verbose(false)
                .max_iter(100)
                .iterative_refinement_enable(false)
                .build()
                .map_err(|e| ConicError(e.to_string()))?;
            DefaultSolver::new(&pm, &socp.q, &a, &socp.b, &cones, settings)
                .map_err(|e| ConicError(e.to_string()))?
        };
        solver.solve();
        if status(solver.solution.status) == ConicStatus::Stopped {
            let mut refined = solver.settings().clone();
            refined.iterative_refinement_enable = true;
            solver
                .update_settings(refined)
                .map_err(|e| ConicError(e.to_string()))?;
            solver.solve();
        }
        let out = ConicSolution {
            status: status(solver.solution.status),
            detail: name(solver.solution.status),
            objective: solver.solution.obj_val,
            primal_residual: solver.info.res_primal,
            iterations: solver.info.iterations,
            x: std::mem::take(&mut solver.solution.x),
            z: std::mem::take(&mut solver.solution.z),
            split_dual: 0.0,
        };
        if std::env::var_os("COPLAN_TRACE_SOCP").is_some() {
            eprintln!(
                "socp: {n} variables, {rows} rows, {} nonzeros in A, {} in P: {} after {} iterations, {:.3} s",
                solver.data.A.nzval.len(),
                solver.data.P.nzval.len(),
                out.detail,
                out.iterations,
                t.elapsed().as_secs_f64()
            );
        }
        Ok(out)
    }
}
