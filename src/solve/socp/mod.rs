//! A solver-neutral second-order cone program: the refinement's rows are written into a
//! [`Socp`] (its own [`Cone`] enum and sparse triplets), and any [`ConicSolver`] solves it.
//! The interior-point backend is Clarabel ([`clarabel`], with its status mapping); another
//! conic solver is one more file implementing [`ConicSolver`], and no row changes.
//!
//! The program: `min ½ vᵀPv + qᵀv` subject to `Av + s = b`, `s ∈ K`, with `K` a product of
//! nonnegative orthants and second-order cones `{(t, e) : |e| ≤ t}` in row order.

pub mod clarabel;
pub mod linearization;
pub mod split;

pub use self::clarabel::ClarabelSolver;

/// One cone of the product `K`, over the next rows in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cone {
    /// `n` rows with `s_i ≥ 0`.
    Nonnegative(usize),
    /// `n` rows with `|(s_2, …, s_n)| ≤ s_1`.
    SecondOrder(usize),
}

/// A linear expression `Σ coef · v[col] + constant`.
#[derive(Clone, Debug, Default)]
pub struct Affine {
    /// `(column, coefficient)` pairs (a column may repeat: the terms add).
    pub terms: Vec<(usize, f64)>,
    /// The constant.
    pub constant: f64,
}

/// A sparse SOCP under construction.
#[derive(Clone, Debug)]
pub struct Socp {
    /// The number of variables (the step's, then one per slack).
    pub n: usize,
    /// The number of rows of `A`.
    pub rows: usize,
    /// `A` as triplets: row indices.
    pub ai: Vec<usize>,
    /// `A` as triplets: column indices.
    pub aj: Vec<usize>,
    /// `A` as triplets: values.
    pub av: Vec<f64>,
    /// The right-hand side `b`.
    pub b: Vec<f64>,
    /// The cones over the rows, in order.
    pub cones: Vec<Cone>,
    /// The linear objective `q`.
    pub q: Vec<f64>,
    /// The rows that depend on the point the program is built at (linearized reverse-convex
    /// constraints, chosen obstacle faces, the trust region) or on a window's chosen step, for
    /// [`Socp::local_dual_bound`].
    pub local_rows: Vec<usize>,
}

impl Socp {
    /// An SOCP over `n_vars` variables with no rows and `q = 0`.
    pub fn new(n_vars: usize) -> Self {
        Socp {
            n: n_vars,
            rows: 0,
            ai: Vec::new(),
            aj: Vec::new(),
            av: Vec::new(),
            b: Vec::new(),
            cones: Vec::new(),
            q: vec![0.0; n_vars],
            local_rows: Vec::new(),
        }
    }

    /// A new slack variable costing `weight` per unit; its column.
    pub fn slack(&mut self, weight: f64) -> usize {
        self.n += 1;
        self.q.push(weight);
        self.n - 1
    }

    /// A new slack variable costing `weight` per unit and bounded by `max` (`σ ≤ max`, a local
    /// row: `max` is a shortfall at the point the program is built at); its column. A row with
    /// such a slack may repair its shortfall at `x⁰` but never deepen it.
    pub fn bounded_slack(&mut self, weight: f64, max: f64) -> usize {
        let sigma = self.slack(weight);
        self.nonpositive_local(&Affine {
            terms: vec![(sigma, 1.0)],
            constant: -max,
        });
        sigma
    }

    fn row(&mut self, a: &[(usize, f64)], b: f64) {
        for &(j, v) in a {
            self.ai.push(self.rows);
            self.aj.push(j);
            self.av.push(v);
        }
        self.b.push(b);
        self.rows += 1;
    }

    /// `e ≤ 0`.
    pub fn nonpositive(&mut self, e: &Affine) {
        self.row(&e.terms, -e.constant);
        match self.cones.last_mut() {
            Some(Cone::Nonnegative(k)) => *k += 1,
            _ => self.cones.push(Cone::Nonnegative(1)),
        }
    }

    /// `e ≤ 0`, a row that depends on the point the program is built at (see
    /// [`Socp::local_rows`]).
    pub fn nonpositive_local(&mut self, e: &Affine) {
        self.local_rows.push(self.rows);
        self.nonpositive(e);
    }

    /// The local rows ([`Socp::local_rows`]) with their norms `|a_i|`, for
    /// [`Socp::local_dual_bound`] once the program is handed to a solver.
    pub fn local_rows_with_norms(&self) -> Vec<(usize, f64)> {
        let mut sq = vec![0.0; self.rows];
        for (&i, &a) in self.ai.iter().zip(&self.av) {
            sq[i] += a * a;
        }
        self.local_rows.iter().map(|&i| (i, sq[i].sqrt())).collect()
    }

    /// `Σ_local |z_i| |a_i|` for the duals `z` of a solution (`local` from
    /// [`Socp::local_rows_with_norms`]): a bound on `|Σ_local a_iᵀ z_i|`, how far the point is
    /// from meeting the optimality conditions of the same program without its local rows.
    /// When it is zero the local rows carry no multiplier, so the point is optimal for any
    /// program that keeps the other rows and whose local rows the point meets (see
    /// [`crate::solve::refine`]'s certificate).
    pub fn local_dual_bound(local: &[(usize, f64)], z: &[f64]) -> f64 {
        local
            .iter()
            .map(|&(i, n)| z.get(i).copied().unwrap_or(f64::INFINITY).abs() * n)
            .sum()
    }

    /// `|(e_1, …, e_k)| ≤ t`, rows that depend on the point the program is built at or on a
    /// choice (see [`Socp::local_rows`]).
    pub fn cone_local(&mut self, t: &Affine, es: &[Affine]) {
        self.local_rows.extend(self.rows..self.rows + 1 + es.len());
        self.cone(t, es);
    }

    /// `|(e_1, …, e_k)| ≤ t`.
    pub fn cone(&mut self, t: &Affine, es: &[Affine]) {
        let neg = |e: &Affine| e.terms.iter().map(|&(j, v)| (j, -v)).collect::<Vec<_>>();
        self.row(&neg(t), t.constant);
        for e in es {
            self.row(&neg(e), e.constant);
        }
        self.cones.push(Cone::SecondOrder(1 + es.len()));
    }

    /// How far `v` is from meeting every row (metres for the refinement's rows): the largest
    /// `max(0, −s_i)` over the orthant rows and `max(0, |e| − t)` over the cones, with
    /// `s = b − Av`. Zero when `v` is feasible.
    pub fn violation(&self, v: &[f64]) -> f64 {
        let mut s = self.b.clone();
        for ((&i, &j), &a) in self.ai.iter().zip(&self.aj).zip(&self.av) {
            s[i] -= a * v[j];
        }
        let (mut at, mut worst) = (0, 0.0_f64);
        for cone in &self.cones {
            match *cone {
                Cone::Nonnegative(k) => {
                    for si in &s[at..at + k] {
                        worst = worst.max(-si);
                    }
                    at += k;
                }
                Cone::SecondOrder(k) => {
                    let e = s[at + 1..at + k].iter().map(|x| x * x).sum::<f64>().sqrt();
                    worst = worst.max(e - s[at]);
                    at += k;
                }
            }
        }
        worst
    }
}

/// The quadratic term `P` of the objective: upper-triangle triplets of an `n × n` matrix
/// (duplicates add).
#[derive(Clone, Debug, Default)]
pub struct Quadratic {
    /// The matrix size.
    pub n: usize,
    /// Row indices.
    pub i: Vec<usize>,
    /// Column indices.
    pub j: Vec<usize>,
    /// Values.
    pub v: Vec<f64>,
}

/// How a conic solve ended, in the refinement's terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConicStatus {
    /// Solved to the solver's tolerances (or nearly: its reduced tolerances).
    Solved,
    /// Stopped short of the duality-gap tolerance (numerical trouble, slow progress or the
    /// iteration limit); the point may still be usable when primal feasible.
    Stopped,
    /// Infeasible, unbounded or otherwise unusable.
    Failed,
}

/// A conic solver's answer.
#[derive(Clone, Debug)]
pub struct ConicSolution {
    /// How it ended.
    pub status: ConicStatus,
    /// The backend's own name for the status (for traces).
    pub detail: &'static str,
    /// The primal point.
    pub x: Vec<f64>,
    /// The duals of the rows (`z ∈ K*`), in row order.
    pub z: Vec<f64>,
    /// The objective `½ xᵀPx + qᵀx`.
    pub objective: f64,
    /// The primal residual the backend reports.
    pub primal_residual: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// `Σ |z_i| |a_i|` over the rows of a per-block split's split units ([`split`]): zero
    /// when the program was solved whole, and when the split lost nothing.
    pub split_dual: f64,
}

/// Why a conic solve could not be set up.
#[derive(Clone, Debug, thiserror::Error)]
#[error("the SOCP solver rejected the subproblem: {0}")]
pub struct ConicError(pub String);

/// A solver for [`Socp`] programs.
pub trait ConicSolver: Sync {
    /// Solves `min ½ vᵀPv + qᵀv` s.t. `Av + s = b`, `s ∈ K` (the program is consumed: the
    /// backends take its arrays over).
    fn solve(&self, p: Quadratic, socp: Socp) -> Result<ConicSolution, ConicError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `min −v₀` s.t. `|(v₀, v₁)| ≤ 1`, `v₁ ≥ 0.6`: the optimum is `(0.8, 0.6)`, and the
    /// violation measure is zero there and positive outside.
    #[test]
    fn a_small_cone_program_is_solved_and_measured() {
        let mut socp = Socp::new(2);
        socp.q[0] = -1.0;
        let coord = |c| Affine {
            terms: vec![(c, 1.0)],
            constant: 0.0,
        };
        socp.cone(
            &Affine {
                terms: Vec::new(),
                constant: 1.0,
            },
            &[coord(0), coord(1)],
        );
        socp.nonpositive(&Affine {
            terms: vec![(1, -1.0)],
            constant: 0.6,
        });
        let p = Quadratic {
            n: 2,
            ..Default::default()
        };
        let sol = ClarabelSolver.solve(p, socp.clone()).unwrap();
        assert_eq!(sol.status, ConicStatus::Solved);
        assert!((sol.x[0] - 0.8).abs() < 1e-6 && (sol.x[1] - 0.6).abs() < 1e-6);
        assert!(socp.violation(&sol.x) < 1e-7);
        assert!((socp.violation(&[1.0, 0.6]) - (1.36f64.sqrt() - 1.0)).abs() < 1e-12);
        assert!((socp.violation(&[0.0, 0.5]) - 0.1).abs() < 1e-12);
    }
}
