//! One refinement round's view of the problem: the linearization point `x⁰`, the free
//! points and their columns, the trust region and which far rows are written. Every constraint
//! kind writes its SOCP rows through it (`solve::constraints::*::socp_rows`), as affine
//! expressions of the step `d = x − x⁰`.

use super::{Affine, Quadratic, Socp};
use crate::geometry::Vec3;
use crate::scenario::Scenario;
use crate::solve::problem::{FreePoints, PointRef, Problem};
use std::collections::HashSet;

/// The refinement's view of the problem at the current point.
pub struct Linearization<'a> {
    /// The problem.
    pub problem: &'a Problem<'a>,
    /// The SOCP's variables.
    pub layout: &'a FreePoints,
    /// The linearization point (agent-major, every point).
    pub x0: &'a [Vec3],
    /// The trust region's half-width per coordinate.
    pub delta: f64,
    /// The exact penalty per unit of slack.
    pub slack_weight: f64,
    /// Obstacle, separation and reachability rows are written only where the step could break
    /// them within this distance (at most [`Linearization::reach`]), or where they are
    /// [`Forced`].
    pub near: f64,
    /// A nearer band per agent (each at most `near`), when the round knows which agents must
    /// move far: an agent's rows are written within its own band ([`Linearization::near_of`]).
    pub agent_near: Option<&'a [f64]>,
    /// The far rows a previous attempt of this round found broken.
    pub forced: &'a Forced,
}

/// What a [`Linearization::distance_cone`] is, for its slack and for the refinement's
/// certificate (its local rows, [`crate::solve::socp::Socp::local_rows`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistanceRow {
    /// A speed limit, the same at every choice: no slack where `x⁰` meets it, else a slack of
    /// at most `x⁰`'s excess (a round may shorten a step that is too long, never lengthen it,
    /// and `d = 0` meets the row: a start whose legs are too fast for their times, the meeting
    /// routes of the timed guess, still gives a feasible program).
    Speed,
    /// An observation or waypoint whose window has one step: with a slack, the same at every
    /// choice.
    AtFixedStep,
    /// An observation or waypoint at the step chosen in a longer window: with a slack, and
    /// local (another choice moves it).
    AtChosenStep,
}

impl DistanceRow {
    /// The row of a constraint whose window spans `steps` (first and last, inclusive).
    pub fn in_window(steps: (usize, usize)) -> Self {
        if steps.0 == steps.1 {
            DistanceRow::AtFixedStep
        } else {
            DistanceRow::AtChosenStep
        }
    }
}

/// Rows a round's SOCP left out (farther than [`Linearization::near`]) until its step broke
/// them: lazy constraint generation. The SOCP without them is a relaxation, so a step that
/// meets every left-out constraint is the step of the full SOCP; one that breaks some is solved
/// again with them.
#[derive(Default)]
pub struct Forced {
    /// `(obstacle, agent, j)`: the segment from step `j` to `j + 1`.
    pub obstacles: HashSet<(usize, usize, usize)>,
    /// `(first agent, second agent, j)`: their segments from step `j` to `j + 1`.
    pub separations: HashSet<(usize, usize, usize)>,
    /// `(agent, from step, zone)`.
    pub reachability: HashSet<(usize, usize, usize)>,
}

impl Forced {
    /// Whether no row is forced.
    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty() && self.separations.is_empty() && self.reachability.is_empty()
    }

    /// Adds `other`'s rows.
    pub fn extend(&mut self, other: Forced) {
        self.obstacles.extend(other.obstacles);
        self.separations.extend(other.separations);
        self.reachability.extend(other.reachability);
    }
}

impl<'a> Linearization<'a> {
    /// The linearization at `x` with a trust region of `fraction` of the world and a slack
    /// weight of 1 (tests of the rows' selection).
    #[cfg(test)]
    pub(crate) fn for_tests(
        problem: &'a Problem<'a>,
        layout: &'a FreePoints,
        x: &'a [Vec3],
        fraction: f64,
        near: f64,
        forced: &'a Forced,
    ) -> Self {
        Self {
            problem,
            layout,
            x0: x,
            delta: fraction * problem.scenario.world_size(),
            slack_weight: 1.0,
            near,
            agent_near: None,
            forced,
        }
    }

    /// The band within which agent `a`'s rows are written: its own from `agent_near`, else
    /// `near`.
    pub fn near_of(&self, a: usize) -> f64 {
        self.agent_near
            .and_then(|v| v.get(a))
            .map_or(self.near, |&v| v.min(self.near))
    }

    /// The scenario (the problem's).
    pub fn s(&self) -> &'a Scenario {
        self.problem.scenario
    }

    /// Coordinate `k` of point `p` as an affine expression of `d`.
    pub fn coord(&self, p: PointRef, k: usize) -> Affine {
        let x = self.x0[self.layout.index(p)][k];
        match self.layout.column(p) {
            Some(c) => Affine {
                terms: vec![(c + k, 1.0)],
                constant: x,
            },
            None => Affine {
                terms: Vec::new(),
                constant: x,
            },
        }
    }

    /// Point `p` at `x⁰`.
    pub fn point(&self, p: PointRef) -> Vec3 {
        self.x0[self.layout.index(p)]
    }

    /// Whether `p` is a variable of the SOCP.
    pub fn free(&self, p: PointRef) -> bool {
        self.layout.column(p).is_some()
    }

    /// `nᵀx_p` as an affine expression.
    pub fn dot(&self, n: &Vec3, p: PointRef) -> Affine {
        let mut e = Affine::default();
        for k in 0..self.s().dim {
            let c = self.coord(p, k);
            e.constant += n[k] * c.constant;
            e.terms.extend(c.terms.iter().map(|&(j, v)| (j, v * n[k])));
        }
        e
    }

    /// The farthest any point can move in this round: the trust region's diagonal.
    pub fn reach(&self) -> f64 {
        self.delta * (self.s().dim as f64).sqrt()
    }

    /// `|x_p − x_q| ≤ limit (+ σ)` (q a point, or a fixed position).
    pub fn distance_cone(
        &self,
        socp: &mut Socp,
        p: PointRef,
        q: Result<PointRef, Vec3>,
        limit: f64,
        kind: DistanceRow,
    ) {
        let es: Vec<Affine> = (0..self.s().dim)
            .map(|k| {
                let mut e = self.coord(p, k);
                match q {
                    Ok(q) => {
                        let c = self.coord(q, k);
                        e.constant -= c.constant;
                        e.terms.extend(c.terms.iter().map(|&(j, v)| (j, -v)));
                    }
                    Err(pos) => e.constant -= pos[k],
                }
                e
            })
            .collect();
        let mut t = Affine {
            terms: Vec::new(),
            constant: limit,
        };
        if kind != DistanceRow::Speed {
            t.terms.push((socp.slack(self.slack_weight), 1.0));
        } else {
            // at d = 0 every e is its constant: x⁰'s step. An excess within the solver's
            // precision widens the limit instead (a slack boxed in [0, 1e-12] is degenerate for
            // an interior-point method)
            let now = es
                .iter()
                .map(|e| e.constant * e.constant)
                .sum::<f64>()
                .sqrt();
            if now <= limit * (1.0 + 1e-7) {
                t.constant = limit.max(now);
            } else {
                t.terms
                    .push((socp.bounded_slack(self.slack_weight, now - limit), 1.0));
            }
        }
        if kind == DistanceRow::AtChosenStep {
            socp.cone_local(&t, &es);
        } else {
            socp.cone(&t, &es);
        }
    }

    /// Whether a row whose constraint is `gap` from binding, a gap that changes by at most
    /// `scale` times a point's move, is written: `Some(true)` within the band `near` (scaled;
    /// the row's agents' [`Linearization::near_of`]) or `forced`, `Some(false)` when left out
    /// though the trust region could reach it, `None` when it cannot.
    pub fn row_status(&self, gap: f64, scale: f64, forced: bool, near: f64) -> Option<bool> {
        if gap > scale * self.reach() + 1e-9 {
            None
        } else {
            Some(gap <= scale * near + 1e-9 || forced)
        }
    }
}

/// The quadratic model's matrix `B` (upper triangle) over the free variables of `layout`, of an
/// objective whose model is banded per agent and coordinate (`(coefficient, lag)` pairs), in an
/// `n_total`-variable program.
pub fn quadratic_model(layout: &FreePoints, model: &[(f64, usize)], n_total: usize) -> Quadratic {
    let (mut i, mut j, mut v) = (Vec::new(), Vec::new(), Vec::new());
    for (p, c) in layout.columns() {
        for &(coef, lag) in model {
            let Some(c2) = layout.column(PointRef {
                agent: p.agent,
                step: p.step + lag,
            }) else {
                continue;
            };
            for k in 0..layout.dim() {
                i.push(c + k);
                j.push(c2 + k);
                v.push(coef);
            }
        }
    }
    Quadratic {
        n: n_total,
        i,
        j,
        v,
    }
}
