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
pub mod progress;
pub mod refine;
pub mod socp;
pub mod teams;

pub use outcome::{Outcome, PlanStatus};
pub use problem::Problem;

use crate::scenario::Scenario;
use admm::{SettingsError, SolveError};
use refine::RefineError;

/// The optimizer's settings: ADMM's own ([`admm::Settings`], whose tolerance, reachability
/// switch and formulation every phase uses) and which phases of the chain run, with validated
/// defaults.
#[derive(Clone, Debug)]
pub struct Settings {
    /// ADMM's settings.
    pub admm: admm::Settings,
    /// Run the convex-concave refinement ([`refine`]) after ADMM. Default true.
    pub refine: bool,
    /// With an initial plan (`coplan plan --init`), try the refinement straight from it first,
    /// ADMM only when that falls short ([`crate::pipeline::optimize`]). Default true.
    pub warm_refine: bool,
    /// Start from [`guess::timed_initial_guess`] (meetings, waypoints and sensor observations
    /// at balanced steps of their windows) when no initial plan is given. Default true.
    pub timed_initial_guess: bool,
}

impl Settings {
    /// The defaults, with the scenario's security settings.
    pub fn for_scenario(s: &Scenario) -> Self {
        Self {
            admm: admm::Settings::for_scenario(s),
            refine: true,
            warm_refine: true,
            timed_initial_guess: true,
        }
    }

    /// Checks every field; the first invalid one is the error.
    pub fn validate(&self) -> Result<(), SettingsError> {
        self.admm.validate()
    }
}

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

/// Gives the pages the allocator holds free back to the system, between two phases that each
/// allocate hundreds of megabytes on a large fleet (glibc on Linux; elsewhere nothing).
///
/// ADMM's constraints are millions of small allocations; freed, they leave glibc's heap
/// fragmented, and the refinement's SOCP that follows is then allocated beside them instead of
/// in their place. Measured on the crossing fleet at 100 × 400 (issue 23): peak resident memory
/// 594 MB without this call, 389 MB with it (the larger of the two phases' own peaks), the
/// same time. mimalloc in its place gave 456 MB there but more elsewhere (towers-3d 458 → 501
/// MB). ADMM also calls it before rebuilding a large workspace
/// (`admm::TRIM_ABOVE_ROWS`): on the hall fleet at 100 × 400 with the per-agent x-update, peak
/// 515 → 456 MB.
pub(crate) fn return_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` only returns free memory of the allocator's arenas to the system,
    // under the allocator's own locks; it reads or writes no memory of the program's.
    unsafe {
        libc::malloc_trim(0);
    }
}
