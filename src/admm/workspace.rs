//! The x-update's linear algebra, allocated once: the sparsity pattern of
//! `B + ρ JᵀJ + λ I` (lower triangle), its symbolic Cholesky analysis, and per-constraint scratch.

use super::SolveError;
use crate::constraints::{Constraint, Layout};
use crate::geometry::Vec3;
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{Conj, Mat, Side};
use std::collections::HashMap;

/// Per-constraint bookkeeping.
pub struct ConstraintSlot {
    /// First row of this constraint in the stacked `D`.
    pub offset: usize,
    pub rows: usize,
    /// Global column of each local Jacobian column (`usize::MAX` for fixed points).
    pub columns: Vec<usize>,
    /// For each row, the local columns it may depend on (free only).
    pub row_entries: Vec<Vec<usize>>,
    /// Target value index of every `(a, b)` product, in the order the assembly visits them.
    pub targets: Vec<usize>,
}

pub struct Workspace {
    pub layout: Layout,
    pub slots: Vec<ConstraintSlot>,
    pub total_rows: usize,
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    llt_symbolic: SymbolicLlt<usize>,
    /// Matrix values in pattern order.
    pub values: Vec<f64>,
    /// Value index of each diagonal entry.
    diag: Vec<usize>,
    /// Objective Hessian model entries: (value index, coefficient).
    objective_entries: Vec<(usize, f64)>,
    /// Scratch: local D values and Jacobians.
    pub local_value: Vec<Vec<f64>>,
    pub local_jac: Vec<Vec<f64>>,
}

fn linear_system(stage: &'static str, e: impl std::fmt::Debug) -> SolveError {
    SolveError::LinearSystem {
        stage,
        detail: format!("{e:?}"),
    }
}

impl Workspace {
    pub fn new(
        layout: Layout,
        constraints: &[Constraint],
        hessian_model: &[(f64, usize)],
    ) -> Result<Self, SolveError> {
        let n = layout.n_vars();
        let dim = layout.dim;
        let mut index: HashMap<(usize, usize), usize> = HashMap::new();
        let mut pairs: Vec<Pair<usize, usize>> = Vec::new();
        let slot_of = |r: usize,
                       c: usize,
                       index: &mut HashMap<(usize, usize), usize>,
                       pairs: &mut Vec<Pair<usize, usize>>|
         -> usize {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            *index.entry((r, c)).or_insert_with(|| {
                pairs.push(Pair::new(r, c));
                pairs.len() - 1
            })
        };
        let diag: Vec<usize> = (0..n)
            .map(|i| slot_of(i, i, &mut index, &mut pairs))
            .collect();
        let mut objective_entries = Vec::new();
        for &(coef, lag) in hessian_model {
            for a in 0..layout.n_agents {
                for j in 1..layout.steps {
                    let p = crate::constraints::PointRef { agent: a, step: j };
                    let q = crate::constraints::PointRef {
                        agent: a,
                        step: j + lag,
                    };
                    if let (Some(cp), Some(cq)) = (layout.column(p), layout.column(q)) {
                        for k in 0..dim {
                            objective_entries
                                .push((slot_of(cp + k, cq + k, &mut index, &mut pairs), coef));
                        }
                    }
                }
            }
        }
        let mut slots = Vec::with_capacity(constraints.len());
        let mut offset = 0;
        for c in constraints {
            let pts = c.map.points();
            let mut columns = Vec::with_capacity(pts.len() * dim);
            for p in pts {
                let base = layout.column(*p);
                for k in 0..dim {
                    columns.push(base.map(|b| b + k).unwrap_or(usize::MAX));
                }
            }
            let rows = c.map.rows();
            let mut row_entries = Vec::with_capacity(rows);
            let mut targets = Vec::new();
            for r in 0..rows {
                let entries: Vec<usize> = (0..columns.len())
                    .filter(|&l| columns[l] != usize::MAX && c.map.depends(r, l / dim))
                    .collect();
                for (ia, &la) in entries.iter().enumerate() {
                    for &lb in &entries[..=ia] {
                        targets.push(slot_of(columns[la], columns[lb], &mut index, &mut pairs));
                    }
                }
                row_entries.push(entries);
            }
            slots.push(ConstraintSlot {
                offset,
                rows,
                columns,
                row_entries,
                targets,
            });
            offset += rows;
        }
        let (symbolic, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, &pairs)
            .map_err(|e| linear_system("sparse pattern", e))?;
        let llt_symbolic = SymbolicLlt::try_new(symbolic.as_ref(), Side::Lower)
            .map_err(|e| linear_system("symbolic Cholesky", e))?;
        let local_value = constraints
            .iter()
            .map(|c| vec![0.0; c.map.rows()])
            .collect();
        let local_jac = constraints
            .iter()
            .map(|c| vec![0.0; c.map.rows() * c.map.points().len() * dim])
            .collect();
        Ok(Self {
            layout,
            slots,
            total_rows: offset,
            symbolic,
            argsort,
            llt_symbolic,
            values: vec![0.0; pairs.len()],
            diag,
            objective_entries,
            local_value,
            local_jac,
        })
    }

    /// Evaluates every constraint at `positions` into the scratch buffers and the stacked `d`.
    pub fn evaluate(&mut self, constraints: &[Constraint], positions: &[Vec3], d: &mut [f64]) {
        let dim = self.layout.dim;
        let n = self.layout.steps + 1;
        let mut pts: Vec<Vec3> = Vec::with_capacity(16);
        for (k, c) in constraints.iter().enumerate() {
            pts.clear();
            pts.extend(
                c.map
                    .points()
                    .iter()
                    .map(|p| positions[p.agent * n + p.step]),
            );
            c.map
                .evaluate(&pts, dim, &mut self.local_value[k], &mut self.local_jac[k]);
            let off = self.slots[k].offset;
            d[off..off + self.slots[k].rows].copy_from_slice(&self.local_value[k]);
        }
    }

    /// `Jᵀ r` accumulated into `out` (free variables), for the stacked residual `r`.
    pub fn jacobian_transpose_times(&self, r: &[f64], out: &mut [f64]) {
        for (k, slot) in self.slots.iter().enumerate() {
            let width = slot.columns.len();
            let jac = &self.local_jac[k];
            for (row, entries) in slot.row_entries.iter().enumerate() {
                let rv = r[slot.offset + row];
                if rv == 0.0 {
                    continue;
                }
                for &l in entries {
                    out[slot.columns[l]] += jac[row * width + l] * rv;
                }
            }
        }
    }

    /// Assembles `B + ρ JᵀJ + λ I` (with the current Jacobians), factors it and solves `A δ = rhs`
    /// in place.
    pub fn solve(&mut self, rho: f64, lambda: f64, rhs: &mut [f64]) -> Result<(), SolveError> {
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for &i in &self.diag {
            self.values[i] += lambda;
        }
        for &(i, c) in &self.objective_entries {
            self.values[i] += c;
        }
        for (k, slot) in self.slots.iter().enumerate() {
            let width = slot.columns.len();
            let jac = &self.local_jac[k];
            let mut t = 0;
            for (row, entries) in slot.row_entries.iter().enumerate() {
                let jr = &jac[row * width..(row + 1) * width];
                for (ia, &la) in entries.iter().enumerate() {
                    for &lb in &entries[..=ia] {
                        self.values[slot.targets[t]] += rho * jr[la] * jr[lb];
                        t += 1;
                    }
                }
            }
        }
        let mat = SparseColMat::<usize, f64>::new_from_argsort(
            self.symbolic.clone(),
            &self.argsort,
            &self.values,
        )
        .map_err(|e| linear_system("assembly", e))?;
        let llt = Llt::try_new_with_symbolic(self.llt_symbolic.clone(), mat.as_ref(), Side::Lower)
            .map_err(|e| linear_system("Cholesky", e))?;
        let mut b = Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
        llt.solve_in_place_with_conj(Conj::No, b.as_mut());
        for (i, v) in rhs.iter_mut().enumerate() {
            *v = b[(i, 0)];
        }
        Ok(())
    }
}
