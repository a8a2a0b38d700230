//! The grid model's security test: the exact focal test at the cell centres.
//!
//! An agent observed at tick `k1` and next at tick `k2` can, undetected, be anywhere in the
//! ellipse `E = {p : |p − x1| + |p − x2| ≤ vmax (k2 − k1) τ}` with its observed positions as foci
//! (`τ` the tick). It cannot reach the forbidden zone `Z` iff `E ∩ Z = ∅`, i.e. iff the focal
//! minimum
//!
//! ```text
//! φ(x1, x2; Z) = min_{p ∈ Z} |p − x1| + |p − x2|   >   vmax (k2 − k1) τ
//! ```
//!
//! ([`crate::geometry::focal::min_focal_sum`], exact for every zone kind). The grid model puts
//! every agent at the centre `c` of its cell at every tick, and tests
//!
//! ```text
//! min_Z φ(c1, c2; Z)  >  β = vmax (k2 − k1) τ + 2 margin + e_start [k1 = 0] + e_goal [k2 = K] + tol
//! ```
//!
//! - `2 margin` (`[security] margin`) leaves the optimizer room to keep the test with the
//!   continuous trajectories.
//! - The real start and goal points need not be cell centres: `e_start = |start − c_start|`
//!   (likewise `e_goal`). φ is 1-Lipschitz in each focus, so the test at the centre with
//!   `+ e` implies the test at the real point: the first and last intervals are secure with the
//!   exact endpoints the plan file has. When the start and goal are cell centres, `e = 0` and the
//!   model is the focal test at the centres, nothing else.
//! - `tol = 1e-9 (1 + β)` keeps floating-point ties (φ = β exactly) on the insecure side.
//!
//! Two properties the planner relies on:
//! - **More observations never hurt.** Splitting an interval at an observation in cell `c` at
//!   tick `k` gives two ellipses inside the first one: a grid move covers one cell,
//!   `cell ≤ vmin τ`, so `|c1 − c| ≤ vmax (k − k1) τ` and, by the triangle inequality, every `p`
//!   with `|p − c| + |p − c2| ≤ β(k, k2)` has `|p − c1| + |p − c2| ≤ β(k1, k2)` (the slacks add
//!   the same way). The exhaustive searches in the tests may therefore use every observation that
//!   can happen, while the SAT encoding chooses.
//! - **The test is exact on the grid.** No rounding of distances, no boundary sampling: the only
//!   discretization is the grid itself (cell centres, one move per tick), which the planner's
//!   messages name.

use super::grid::Grid;
use crate::geometry::focal::min_focal_sum;
use crate::scenario::Scenario;
use std::cell::RefCell;
use std::collections::HashMap;

/// The exact focal test of one scenario on its grid (see the module docs).
pub struct FocalTest<'a> {
    s: &'a Scenario,
    g: &'a Grid,
    start_slack: Vec<f64>,
    goal_slack: Vec<f64>,
    /// `min_Z φ` per cell pair, computed once (the planner asks for the same pairs often).
    focal_cache: RefCell<HashMap<(usize, usize), f64>>,
    /// Grid moves from a cell to every cell, per cell asked for.
    moves_cache: RefCell<HashMap<usize, std::rc::Rc<Vec<usize>>>>,
}

impl<'a> FocalTest<'a> {
    /// The test for scenario `s` on grid `g` (focal minima cached as they are computed).
    pub fn new(s: &'a Scenario, g: &'a Grid) -> Self {
        let slack = |p: &crate::geometry::Vec3| (g.centre(g.cell_of(p)) - p).norm();
        Self {
            s,
            g,
            start_slack: s.agents.iter().map(|a| slack(&a.start)).collect(),
            goal_slack: s.agents.iter().map(|a| slack(&a.goal)).collect(),
            focal_cache: RefCell::new(HashMap::new()),
            moves_cache: RefCell::new(HashMap::new()),
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        self.g
    }

    /// Grid moves from `c` to every cell ([`Grid::distances`], cached).
    pub fn moves_from(&self, c: usize) -> std::rc::Rc<Vec<usize>> {
        self.moves_cache
            .borrow_mut()
            .entry(c)
            .or_insert_with(|| std::rc::Rc::new(self.g.distances(c)))
            .clone()
    }

    /// `β`: the largest focal minimum that is still insecure for agent `a` observed at ticks
    /// `k1 < k2` (before the tolerance).
    pub fn budget(&self, a: usize, k1: usize, k2: usize) -> f64 {
        let mut b =
            self.s.agents[a].vmax * (k2 - k1) as f64 * self.g.tick + 2.0 * self.s.security.margin;
        if k1 == 0 {
            b += self.start_slack[a];
        }
        if k2 == self.g.ticks {
            b += self.goal_slack[a];
        }
        b
    }

    /// `min_Z φ(centre(c1), centre(c2); Z)` over the forbidden zones (`∞` without zones).
    pub fn focal_minimum(&self, c1: usize, c2: usize) -> f64 {
        // φ is symmetric in the foci
        let key = (c1.min(c2), c1.max(c2));
        if let Some(&v) = self.focal_cache.borrow().get(&key) {
            return v;
        }
        let (x1, x2) = (self.g.centre(c1), self.g.centre(c2));
        let v = self
            .s
            .forbidden
            .iter()
            .map(|z| min_focal_sum(&z.zone, &x1, &x2).phi)
            .fold(f64::INFINITY, f64::min);
        self.focal_cache.borrow_mut().insert(key, v);
        v
    }

    /// Whether agent `a`, observed in cell `c1` at tick `k1` and next in `c2` at `k2`, cannot
    /// reach any forbidden zone in between.
    pub fn secure(&self, a: usize, (k1, c1): (usize, usize), (k2, c2): (usize, usize)) -> bool {
        let b = self.budget(a, k1, k2);
        self.focal_minimum(c1, c2) > b + 1e-9 * (1.0 + b)
    }

    /// The consecutive observation ticks of `obs` (sorted, start and end included) at which agent
    /// `a` on `path` is insecure.
    pub fn insecure_intervals(
        &self,
        a: usize,
        path: &[usize],
        obs: &[usize],
    ) -> Vec<(usize, usize)> {
        obs.windows(2)
            .filter(|w| !self.secure(a, (w[0], path[w[0]]), (w[1], path[w[1]])))
            .map(|w| (w[0], w[1]))
            .collect()
    }
}
