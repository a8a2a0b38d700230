//! The trajectory optimizer: every phase that turns a scenario (with its schedule) into
//! trajectories, over one [`Problem`] built once.
//!
//! Dependencies point down: [`problem`] and [`choices`] (the facts and the discrete
//! structure) → [`socp`] (a solver-neutral SOCP and its Clarabel backend) → [`constraints`]
//! (one file per constraint kind: its ADMM constraint, its SOCP rows, its exact violation) →
//! [`admm`] and [`refine`] (which never import each other) → [`guess`] (the timed initial guess
//! is one refinement round) → [`teams`].

pub mod admm;
pub mod choices;
pub mod constraints;
pub mod guess;
pub mod outcome;
pub mod problem;
pub mod refine;
pub mod socp;
pub mod teams;

pub use outcome::{Outcome, PlanStatus};
pub use problem::Problem;

use admm::SolveError;
use refine::RefineError;

/// Why the optimizer could not run (as opposed to a status, which says how a run that did
/// happen ended).
#[derive(Clone, Debug, thiserror::Error)]
pub enum OptimizeError {
    /// ADMM could not run (invalid settings, a failed factorization).
    #[error(transparent)]
    Admm(#[from] SolveError),
    /// The refinement's SOCP could not be set up.
    #[error("refinement: {0}")]
    Refine(#[from] RefineError),
}
