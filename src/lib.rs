//! coplan: secure multi-robot trajectory planning with co-observation schedules and ellipsoidal
//! reachability constraints, after Yang & Tron. See `ARCHITECTURE.md` for the module map.
//!
//! The data flow: a [`scenario::Scenario`] (validated input) → [`schedule`] (the grid
//! co-observation planner, when the scenario has no schedule) → [`solve`] (the trajectory
//! optimizer: [`solve::admm`] over the [`solve::constraints`], then [`solve::refine`]) → [`plan::PlanFile`] → [`verify`] (the independent
//! verifier, which derives the observations itself) → [`render`] (figures).
//! [`pipeline::plan`] runs the whole chain, as `coplan plan` does:
//!
//! ```
//! use coplan::{pipeline, scenario::Scenario, solve::Settings};
//! let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
//! let mut s = Scenario::from_file(&dir.join("scenarios/paper.toml")).unwrap();
//! let settings = Settings::for_scenario(&s);
//! let planned = pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
//! assert!(planned.secure());
//! // the verifier's margin: how much slack the least secure interval keeps, metres
//! assert!(planned.report.worst_margin() > 0.0);
//! ```
// `!(x > 0.0)` is how NaN is rejected on purpose; index loops mirror the paper's subscripts.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod export;
pub mod generate;
pub mod geometry;
pub mod monitor;
pub mod objective;
pub mod pipeline;
pub mod plan;
pub mod reachability;
pub mod render;
pub mod ros_map;
pub mod scenario;
pub mod schedule;
pub mod solve;
pub mod verify;
