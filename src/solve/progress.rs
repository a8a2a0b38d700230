//! When a phase of the optimizer is over: its own progress, measured over windows of iterations
//! (ADMM, polishing) or rounds (the refinement), and the record of why ADMM's phases stopped
//! (the plan's `solver.phases`, `coplan plan -v`).
//!
//! # The stall test
//! A phase keeps the best violation it reached before the current window and the best within
//! it. At the end of a window of `len` iterations the phase has *stalled* when the window's best
//! is above `fraction` × the best before it: the violation did not fall by the fixed fraction
//! `1 − fraction` over the whole window. The first window never stalls (there is nothing before
//! it). ADMM uses windows of [`crate::solve::admm::Settings::stall_window`] iterations once its
//! window choices are locked; polishing uses [`crate::solve::admm::Settings::polish_window`],
//! and also ends at once when its
//! Gauss-Newton step is refused [`NO_STEP_LIMIT`] times in a row (every damping tried: the
//! point is a least-squares minimum of the residual, a constant primal residual with dual 0).
//! The refinement, at a point that breaks a constraint, uses windows of
//! [`crate::solve::refine::STALL_ROUNDS`] rounds: rounds that keep lowering the objective while
//! the violation stays (a window step that cannot be met) hand over to the window repair.
//!
//! Why a window and a fraction rather than "no new best for N iterations": a residual that
//! creeps down by 0.1 % every few iterations restarts a no-new-best counter for ever (the
//! counter-rotating rings of BENCHMARKS.md ran 600 ADMM iterations at 2.2e-4 m, then 300
//! polishing iterations at a constant 2.17e-4 m, before the start was dropped).

/// Polishing iterations in a row whose Gauss-Newton step is refused at every damping before
/// polishing is over (its point is then a local minimum of the feasibility residual).
pub const NO_STEP_LIMIT: usize = 3;

/// The constraint kinds, as the first word of a constraint's label: the order in which
/// [`KindViolations`] lists them.
pub const CONSTRAINT_KINDS: [&str; 8] = [
    "velocity",
    "boundary",
    "obstacle",
    "waypoints",
    "schedule",
    "sensors",
    "separation",
    "reachability",
];

/// The largest violation of each constraint kind ([`CONSTRAINT_KINDS`]; a label of another
/// kind counts in `other`), metres. Fixed size: recording it allocates nothing (ADMM records it
/// between two iterations when it hands over to polishing).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KindViolations {
    /// Per kind, in [`CONSTRAINT_KINDS`] order.
    pub by_kind: [f64; CONSTRAINT_KINDS.len()],
    /// Constraints whose label names no known kind.
    pub other: f64,
}

impl KindViolations {
    /// Records a violation `v` of the constraint labelled `label`.
    pub fn record(&mut self, label: &str, v: f64) {
        let word = label.split([' ', '[']).next().unwrap_or("");
        match CONSTRAINT_KINDS.iter().position(|k| *k == word) {
            Some(i) => self.by_kind[i] = self.by_kind[i].max(v),
            None => self.other = self.other.max(v),
        }
    }

    /// The kinds with a positive violation, largest first.
    pub fn violated(&self) -> Vec<(&'static str, f64)> {
        let mut out: Vec<(&'static str, f64)> = CONSTRAINT_KINDS
            .iter()
            .copied()
            .zip(self.by_kind)
            .chain([("other", self.other)])
            .filter(|(_, v)| *v > 0.0)
            .collect();
        out.sort_by(|a, b| b.1.total_cmp(&a.1));
        out
    }
}

/// Why a phase stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// Every constraint within the tolerance (and the dual residual small or the objective
    /// settled).
    Converged,
    /// The violation did not fall by the fixed fraction over a window (see the module doc).
    Stalled,
    /// Polishing's Gauss-Newton step was refused at every damping, [`NO_STEP_LIMIT`] times in a
    /// row.
    NoStep,
    /// The phase's iteration limit.
    IterationLimit,
    /// The wall-clock limit or a stop request.
    TimeLimit,
}

impl StopReason {
    /// The plan file's word for it.
    pub fn as_str(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::Stalled => "stalled",
            StopReason::NoStep => "no_step",
            StopReason::IterationLimit => "iteration_limit",
            StopReason::TimeLimit => "time_limit",
        }
    }
}

/// How one phase of one ADMM run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseStop {
    /// `admm` or `polish`.
    pub phase: &'static str,
    /// Why it stopped.
    pub reason: StopReason,
    /// The run's iteration count when it stopped (polishing counts on from ADMM's).
    pub iteration: usize,
    /// The largest violation there, metres.
    pub violation: f64,
    /// The largest violation per constraint kind there.
    pub kinds: KindViolations,
}

/// The stall test of the module doc over windows of `len` iterations.
#[derive(Clone, Copy, Debug)]
pub struct ProgressWindow {
    len: usize,
    fraction: f64,
    best_before: f64,
    best_in: f64,
    left: usize,
}

impl ProgressWindow {
    /// A test over windows of `len` (≥ 1) iterations that asks for a fall to `fraction` of the
    /// best before each window.
    pub fn new(len: usize, fraction: f64) -> Self {
        Self {
            len: len.max(1),
            fraction,
            best_before: f64::INFINITY,
            best_in: f64::INFINITY,
            left: len.max(1),
        }
    }

    /// [`ProgressWindow::new`] whose first window is measured against `start`, the violation
    /// before its first iteration (so that the first window can stall too).
    pub fn starting_at(len: usize, fraction: f64, start: f64) -> Self {
        Self {
            best_before: start,
            ..Self::new(len, fraction)
        }
    }

    /// Records an iteration's violation `v`; true when a window ends with it and the window's
    /// best is above `fraction` × the best before the window.
    pub fn record(&mut self, v: f64) -> bool {
        self.best_in = self.best_in.min(v);
        self.left -= 1;
        if self.left > 0 {
            return false;
        }
        let stalled =
            self.best_before.is_finite() && self.best_in > self.fraction * self.best_before;
        self.best_before = self.best_before.min(self.best_in);
        self.best_in = f64::INFINITY;
        self.left = self.len;
        stalled
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_that_does_not_fall_by_the_fraction_stalls() {
        // halving every window never stalls at fraction 0.6
        let mut w = ProgressWindow::new(10, 0.6);
        let mut v = 1.0;
        for i in 0..200 {
            if i % 10 == 0 {
                v *= 0.5;
            }
            assert!(!w.record(v), "iteration {i}");
        }
        // a creep of 0.1 % per iteration (1 % per window) stalls at the end of the next window
        let mut stalled_at = None;
        for i in 0..30 {
            v *= 0.999;
            if w.record(v) {
                stalled_at = Some(i);
                break;
            }
        }
        assert_eq!(stalled_at, Some(9));
    }

    #[test]
    fn the_first_window_never_stalls_and_kinds_are_read_from_labels() {
        let mut w = ProgressWindow::new(3, 0.5);
        assert!(!w.record(1.0) && !w.record(1.0) && !w.record(1.0));
        assert!(!w.record(1.0) && !w.record(1.0) && w.record(1.0));
        // unless it is measured against a starting violation
        let mut w = ProgressWindow::starting_at(3, 0.5, 1.0);
        assert!(!w.record(1.0) && !w.record(1.0) && w.record(0.6));
        let mut w = ProgressWindow::starting_at(3, 0.5, 1.0);
        assert!(!w.record(1.0) && !w.record(1.0) && !w.record(0.4));
        let mut k = KindViolations::default();
        k.record("velocity r1 step 3-4", 0.2);
        k.record("schedule[2] a & b", 0.5);
        k.record("velocity r2 step 0-1", 0.1);
        k.record("tether r1", 0.3);
        assert_eq!(
            k.violated(),
            vec![("schedule", 0.5), ("other", 0.3), ("velocity", 0.2)]
        );
    }
}
