//! coplan: secure multi-robot trajectory planning with co-observation schedules and ellipsoidal
//! reachability constraints, after Yang & Tron. See `ARCHITECTURE.md` for the module map.
// `!(x > 0.0)` is how NaN is rejected on purpose; index loops mirror the paper's subscripts.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod admm;
pub mod constraints;
pub mod corpus;
pub mod export;
pub mod generate;
pub mod geometry;
pub mod objective;
pub mod pipeline;
pub mod plan;
pub mod reachability;
pub mod refine;
pub mod render;
pub mod scenario;
pub mod schedule;
pub mod verify;
