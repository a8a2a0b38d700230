//! The x-update's linear algebra, allocated once: the sparsity pattern of
//! `B + ρ JᵀJ + λ I` (lower triangle, values kept in the factorization's compressed-column
//! order), its symbolic Cholesky analysis, the numeric factor's storage, the scratch memory of
//! the factorization and the solve, and per-constraint scratch. An iteration allocates nothing.

use super::{lap, PhaseTimes, SolveError};
use crate::geometry::Vec3;
use crate::solve::constraints::{Constraint, PointRef};
use crate::solve::problem::FreePoints;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymbolicCholesky};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use std::time::Instant;

/// Per-constraint bookkeeping.
pub struct ConstraintSlot {
    /// First row of this constraint in the stacked `D`.
    pub offset: usize,
    /// Rows of this constraint.
    pub rows: usize,
    /// Global column of each local Jacobian column (`usize::MAX` for fixed points).
    pub columns: Vec<usize>,
    /// For each row, the local columns it may depend on (free only).
    pub row_entries: Vec<Vec<usize>>,
    /// Value index of every `(a, b)` product, in the order the assembly visits them.
    pub targets: Vec<usize>,
}

/// The lower-triangle entries of the `n × n` normal matrix, one per product the assembly
/// adds (duplicates included), numbered in the order they are met. [`Pattern::compress`]
/// turns them into compressed columns once: a counting sort by column, then each column's
/// distinct rows sorted (no hashing, no global sort).
struct Pattern {
    n: usize,
    rows: Vec<usize>,
    cols: Vec<usize>,
}

impl Pattern {
    fn new(n: usize) -> Self {
        Self {
            n,
            rows: Vec::new(),
            cols: Vec::new(),
        }
    }

    /// The number of a new entry at `(r, c)` (or `(c, r)`: the lower triangle is kept).
    fn entry(&mut self, r: usize, c: usize) -> usize {
        let (r, c) = if r >= c { (r, c) } else { (c, r) };
        self.rows.push(r);
        self.cols.push(c);
        self.rows.len() - 1
    }

    /// The compressed-column pattern (rows sorted in each column, duplicates merged) and the
    /// compressed position of every entry met (consuming the entries: their memory is free
    /// before the factorization's analysis allocates its own).
    fn compress(self) -> (SymbolicSparseColMat<usize>, Vec<usize>) {
        let (n, m) = (self.n, self.rows.len());
        // the entries of each column, by a counting sort
        let mut start = vec![0usize; n + 1];
        for &c in &self.cols {
            start[c + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut by_col = vec![0usize; m];
        for (i, &c) in self.cols.iter().enumerate() {
            by_col[next[c]] = i;
            next[c] += 1;
        }
        // each column's distinct rows, sorted, and every entry's position among them
        let mut seen_in = vec![usize::MAX; n];
        let mut at = vec![0usize; n];
        let mut position = vec![0usize; m];
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::new();
        for c in 0..n {
            let entries = &by_col[start[c]..start[c + 1]];
            let base = row_idx.len();
            for &i in entries {
                let r = self.rows[i];
                if seen_in[r] != c {
                    seen_in[r] = c;
                    row_idx.push(r);
                }
            }
            row_idx[base..].sort_unstable();
            for (k, &r) in row_idx[base..].iter().enumerate() {
                at[r] = base + k;
            }
            for &i in entries {
                position[i] = at[self.rows[i]];
            }
            col_ptr[c + 1] = row_idx.len();
        }
        drop(self);
        drop(by_col);
        row_idx.shrink_to_fit();
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        (pattern, position)
    }
}

/// The x-update's workspace (see the module doc).
pub struct Workspace {
    /// Where the free variables live.
    pub layout: FreePoints,
    /// One slot per constraint, in the solver's order.
    pub slots: Vec<ConstraintSlot>,
    /// Rows of the stacked `D`.
    pub total_rows: usize,
    factor: LinearSolver,
    /// Matrix values in compressed-column order.
    values: Vec<f64>,
    /// Value index of each diagonal entry.
    diag: Vec<usize>,
    /// Objective Hessian model entries: (value index, coefficient).
    objective_entries: Vec<(usize, f64)>,
    /// Scratch: local D values and Jacobians.
    pub local_value: Vec<Vec<f64>>,
    /// Scratch: local Jacobians, dense row-major per constraint.
    pub local_jac: Vec<Vec<f64>>,
    /// Scratch: each constraint's points.
    local_points: Vec<Vec<Vec3>>,
    /// Scratch: each constraint's `D + u`, projected.
    pub(crate) local_z: Vec<Vec<f64>>,
    /// With per-agent blocks: each block's constraints, diagonal entries and objective
    /// entries (value indices local to the block), for the assembly and `Jᵀ r` by block in
    /// parallel. Empty when the matrix is factored whole.
    groups: Vec<BlockGroup>,
}

/// What one agent block's assembly and `Jᵀ r` touch: its constraint rows (every column of a
/// row lies in one block; a split co-observation's rows lie in two), as `(constraint, row,
/// the row's first product target)`, its diagonal entries and objective entries as value
/// indices local to the block, its value range and its column range.
struct BlockGroup {
    rows: Vec<(usize, usize, usize)>,
    diag: Vec<usize>,
    objective: Vec<(usize, f64)>,
    values: std::ops::Range<usize>,
    columns: std::ops::Range<usize>,
}

/// Constraints per parallel task: below it, a loop is cheaper than splitting.
pub(crate) const PARALLEL_CHUNK: usize = 256;

/// How the normal matrix is factored: whole, or one block per agent when no entry couples two
/// agents.
enum LinearSolver {
    /// One Cholesky factorization of the whole matrix.
    Whole(Box<Factorization>),
    /// One per agent block, in column order: the block's columns (a contiguous range, its
    /// agent's points) and their values (a contiguous range of the compressed values, since
    /// the columns are).
    PerAgent(Vec<AgentBlock>),
}

/// One agent's diagonal block of a block-diagonal normal matrix.
struct AgentBlock {
    columns: std::ops::Range<usize>,
    values: std::ops::Range<usize>,
    factor: Factorization,
}

/// Agent blocks per parallel task.
const BLOCKS_PER_TASK: usize = 2;

impl LinearSolver {
    /// Per agent when `pattern` is block diagonal over the agents' column ranges `agents`
    /// (ascending, disjoint, covering every column) and there are two blocks or more, else
    /// whole.
    fn new(
        pattern: SymbolicSparseColMat<usize>,
        agents: &[std::ops::Range<usize>],
    ) -> Result<Self, SolveError> {
        if agents.len() < 2 || !block_diagonal(&pattern, agents) {
            return Factorization::new(pattern).map(|f| Self::Whole(Box::new(f)));
        }
        let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
        let blocks = agents
            .iter()
            .map(|cols| {
                let values = col_ptr[cols.start]..col_ptr[cols.end];
                let ptr = col_ptr[cols.start..=cols.end]
                    .iter()
                    .map(|&v| v - values.start)
                    .collect();
                let rows = row_idx[values.clone()]
                    .iter()
                    .map(|&r| r - cols.start)
                    .collect();
                let size = cols.len();
                let local = SymbolicSparseColMat::new_checked(size, size, ptr, None, rows);
                Ok(AgentBlock {
                    columns: cols.clone(),
                    values,
                    factor: Factorization::new(local)?,
                })
            })
            .collect::<Result<_, SolveError>>()?;
        Ok(Self::PerAgent(blocks))
    }

    /// Factors and solves `A δ = rhs` in place: whole, or block by block in parallel (the
    /// blocks' time is counted as factorization).
    fn solve(
        &mut self,
        values: &[f64],
        rhs: &mut [f64],
        times: &mut PhaseTimes,
    ) -> Result<(), SolveError> {
        use rayon::prelude::*;
        let blocks = match self {
            Self::Whole(f) => return f.solve(values, rhs, times),
            Self::PerAgent(blocks) => blocks,
        };
        let t = Instant::now();
        // each block's right-hand side: consecutive pieces of `rhs`
        let pieces = split_by(rhs, blocks.iter().map(|b| b.columns.len()));
        blocks
            .par_iter_mut()
            .zip(pieces.into_par_iter())
            .with_min_len(BLOCKS_PER_TASK)
            .try_for_each(|(b, piece)| {
                let mut unused = PhaseTimes::default();
                b.factor
                    .solve(&values[b.values.clone()], piece, &mut unused)
            })?;
        lap(&mut times.factorization, t);
        Ok(())
    }

    /// The number of blocks factored apart (1 when whole).
    fn blocks(&self) -> usize {
        match self {
            Self::Whole(_) => 1,
            Self::PerAgent(b) => b.len(),
        }
    }
}

/// Whether every entry of the lower-triangle `pattern` lies in one of the diagonal blocks
/// `agents` (ascending column ranges covering every column).
fn block_diagonal(
    pattern: &SymbolicSparseColMat<usize>,
    agents: &[std::ops::Range<usize>],
) -> bool {
    let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
    agents.iter().all(|cols| {
        cols.clone().all(|c| {
            row_idx[col_ptr[c]..col_ptr[c + 1]]
                .iter()
                .all(|r| cols.contains(r))
        })
    })
}

/// The symbolic analysis of the normal matrix's pattern, and the memory its numeric
/// factorization and solves use.
struct Factorization {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    stack: MemBuffer,
}

fn linear_system(stage: &'static str, e: impl std::fmt::Debug) -> SolveError {
    SolveError::LinearSystem {
        stage,
        detail: format!("{e:?}"),
    }
}

impl Factorization {
    /// Analyses the pattern (AMD ordering, faer's defaults).
    fn new(pattern: SymbolicSparseColMat<usize>) -> Result<Self, SolveError> {
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|e| linear_system("symbolic Cholesky", e))?;
        let scratch = symbolic
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let stack = MemBuffer::try_new(scratch).map_err(|e| linear_system("scratch", e))?;
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(Self {
            pattern,
            symbolic,
            l_values,
            stack,
        })
    }

    /// Factors the matrix with `values` (compressed-column order) and solves `A δ = rhs` in
    /// place.
    fn solve(
        &mut self,
        values: &[f64],
        rhs: &mut [f64],
        times: &mut PhaseTimes,
    ) -> Result<(), SolveError> {
        let t = Instant::now();
        let mat = SparseColMatRef::new(self.pattern.as_ref(), values);
        let stack = MemStack::new(&mut self.stack);
        let llt = self
            .symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.l_values,
                mat,
                Side::Lower,
                Default::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(|e| linear_system("Cholesky", e))?;
        lap(&mut times.factorization, t);
        let t = Instant::now();
        let n = rhs.len();
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.stack));
        lap(&mut times.solve, t);
        Ok(())
    }
}

impl Workspace {
    /// Drops every buffer (the factorization, the values, the per-constraint scratch): the
    /// workspace is then empty, to be replaced by the next build ([`super::state::State::release`]).
    pub(super) fn release(&mut self) {
        self.slots = Vec::new();
        self.total_rows = 0;
        self.factor = LinearSolver::PerAgent(Vec::new());
        self.values = Vec::new();
        self.diag = Vec::new();
        self.objective_entries = Vec::new();
        self.local_value = Vec::new();
        self.local_jac = Vec::new();
        self.local_points = Vec::new();
        self.local_z = Vec::new();
        self.groups = Vec::new();
    }

    /// The pattern, its analysis and the scratch for `constraints` and the objective's Hessian
    /// model (`(coefficient, lag)`: `coefficient` on the entries between the steps `j` and
    /// `j + lag` of every agent).
    pub fn new(
        layout: FreePoints,
        constraints: &[Constraint],
        hessian_model: &[(f64, usize)],
    ) -> Result<Self, SolveError> {
        let n = layout.n_vars();
        let mut pattern = Pattern::new(n);
        let mut diag: Vec<usize> = (0..n).map(|i| pattern.entry(i, i)).collect();
        let mut objective_entries = objective_entries(&layout, hessian_model, &mut pattern);
        let (mut slots, total_rows) = constraint_slots(&layout, constraints, &mut pattern);
        let (compressed, position) = pattern.compress();
        // number every value by its compressed-column position from here on
        diag.iter_mut().for_each(|i| *i = position[*i]);
        objective_entries
            .iter_mut()
            .for_each(|(i, _)| *i = position[*i]);
        for slot in &mut slots {
            slot.targets.iter_mut().for_each(|i| *i = position[*i]);
        }
        drop(position);
        let nnz = compressed.row_idx().len();
        let factor = LinearSolver::new(compressed, &agent_columns(&layout))?;
        let dim = layout.dim();
        let groups = block_groups(&factor, &slots, &diag, &objective_entries);
        Ok(Self {
            groups,
            layout,
            slots,
            total_rows,
            factor,
            values: vec![0.0; nnz],
            diag,
            objective_entries,
            local_value: constraints
                .iter()
                .map(|c| vec![0.0; c.map.rows()])
                .collect(),
            local_jac: constraints
                .iter()
                .map(|c| vec![0.0; c.map.rows() * c.map.points().len() * dim])
                .collect(),
            local_points: constraints
                .iter()
                .map(|c| vec![Vec3::zeros(); c.map.points().len()])
                .collect(),
            local_z: constraints
                .iter()
                .map(|c| vec![0.0; c.map.rows()])
                .collect(),
        })
    }

    /// Evaluates every constraint at `positions` into the scratch buffers and the stacked `d`
    /// (in parallel over the constraints; each writes only its own buffers).
    pub fn evaluate(&mut self, constraints: &[Constraint], positions: &[Vec3], d: &mut [f64]) {
        use rayon::prelude::*;
        let dim = self.layout.dim();
        let n = self.layout.steps() + 1;
        constraints
            .par_iter()
            .zip(self.local_points.par_iter_mut())
            .zip(self.local_value.par_iter_mut())
            .zip(self.local_jac.par_iter_mut())
            .with_min_len(PARALLEL_CHUNK)
            .for_each(|(((c, pts), value), jac)| {
                for (q, p) in pts.iter_mut().zip(c.map.points()) {
                    *q = positions[p.agent * n + p.step];
                }
                c.map.evaluate(pts, dim, value, jac);
            });
        for (slot, value) in self.slots.iter().zip(&self.local_value) {
            d[slot.offset..slot.offset + slot.rows].copy_from_slice(value);
        }
    }

    /// The number of diagonal blocks the x-update factors apart: the moving agents when no
    /// constraint couples two of them, else 1.
    pub fn blocks(&self) -> usize {
        self.factor.blocks()
    }

    /// `Jᵀ r` accumulated into `out` (free variables), for the stacked residual `r`; block by
    /// block in parallel when the matrix is factored per agent.
    pub fn jacobian_transpose_times(&self, r: &[f64], out: &mut [f64]) {
        use rayon::prelude::*;
        if self.groups.is_empty() {
            for k in 0..self.slots.len() {
                self.add_jacobian_transpose(k, r, out, 0);
            }
            return;
        }
        let pieces = split_by(out, self.groups.iter().map(|g| g.columns.len()));
        self.groups
            .par_iter()
            .zip(pieces.into_par_iter())
            .with_min_len(BLOCKS_PER_TASK)
            .for_each(|(g, piece)| {
                for &(k, row, _) in &g.rows {
                    self.add_row_transpose(k, row, r, piece, g.columns.start);
                }
            });
    }

    /// Constraint `k`'s `Jᵀ r` added into `out`, which starts at global column `first`.
    fn add_jacobian_transpose(&self, k: usize, r: &[f64], out: &mut [f64], first: usize) {
        for row in 0..self.slots[k].rows {
            self.add_row_transpose(k, row, r, out, first);
        }
    }

    /// Row `row` of constraint `k`: its `Jᵀ r` term added into `out` (from column `first`).
    fn add_row_transpose(&self, k: usize, row: usize, r: &[f64], out: &mut [f64], first: usize) {
        let slot = &self.slots[k];
        let rv = r[slot.offset + row];
        if rv == 0.0 {
            return;
        }
        let width = slot.columns.len();
        let jac = &self.local_jac[k][row * width..(row + 1) * width];
        for &l in &slot.row_entries[row] {
            out[slot.columns[l] - first] += jac[l] * rv;
        }
    }

    /// Assembles `B + ρ JᵀJ + λ I` (with the current Jacobians), factors it and solves `A δ = rhs`
    /// in place.
    pub fn solve(
        &mut self,
        rho: f64,
        lambda: f64,
        rhs: &mut [f64],
        times: &mut PhaseTimes,
    ) -> Result<(), SolveError> {
        let t = Instant::now();
        self.assemble(rho, lambda);
        lap(&mut times.assembly, t);
        self.factor.solve(&self.values, rhs, times)
    }

    /// The normal matrix's values: `λ` on the diagonal, the objective's model, `ρ JᵀJ`; block
    /// by block in parallel when the matrix is factored per agent.
    fn assemble(&mut self, rho: f64, lambda: f64) {
        use rayon::prelude::*;
        if self.groups.is_empty() {
            let values = &mut self.values;
            values.iter_mut().for_each(|v| *v = 0.0);
            for &i in &self.diag {
                values[i] += lambda;
            }
            for &(i, c) in &self.objective_entries {
                values[i] += c;
            }
            for k in 0..self.slots.len() {
                add_products(&self.slots[k], &self.local_jac[k], rho, values, 0);
            }
            return;
        }
        let pieces = split_by(&mut self.values, self.groups.iter().map(|g| g.values.len()));
        let (slots, jacs) = (&self.slots, &self.local_jac);
        self.groups
            .par_iter()
            .zip(pieces.into_par_iter())
            .with_min_len(BLOCKS_PER_TASK)
            .for_each(|(g, values)| {
                values.iter_mut().for_each(|v| *v = 0.0);
                for &i in &g.diag {
                    values[i] += lambda;
                }
                for &(i, c) in &g.objective {
                    values[i] += c;
                }
                for &(k, row, t) in &g.rows {
                    add_row_products(&slots[k], &jacs[k], row, t, rho, values, g.values.start);
                }
            });
    }
}

/// `ρ JᵀJ` of one constraint added into `values`, which start at global value index `first`.
fn add_products(slot: &ConstraintSlot, jac: &[f64], rho: f64, values: &mut [f64], first: usize) {
    let mut t = 0;
    for (row, entries) in slot.row_entries.iter().enumerate() {
        add_row_products(slot, jac, row, t, rho, values, first);
        t += entries.len() * (entries.len() + 1) / 2;
    }
}

/// `ρ jᵀj` of row `row` (its products' targets from `slot.targets[t]`) added into `values`,
/// which start at global value index `first`.
fn add_row_products(
    slot: &ConstraintSlot,
    jac: &[f64],
    row: usize,
    mut t: usize,
    rho: f64,
    values: &mut [f64],
    first: usize,
) {
    let width = slot.columns.len();
    let jr = &jac[row * width..(row + 1) * width];
    let entries = &slot.row_entries[row];
    for (ia, &la) in entries.iter().enumerate() {
        for &lb in &entries[..=ia] {
            values[slot.targets[t] - first] += rho * jr[la] * jr[lb];
            t += 1;
        }
    }
}

/// `data` cut into consecutive pieces of the given lengths.
fn split_by(data: &mut [f64], lengths: impl Iterator<Item = usize>) -> Vec<&mut [f64]> {
    let mut pieces = Vec::new();
    let mut rest = data;
    for len in lengths {
        let (piece, tail) = std::mem::take(&mut rest).split_at_mut(len);
        pieces.push(piece);
        rest = tail;
    }
    pieces
}

/// The per-block groups of a per-agent factorization (none when it is whole): each
/// constraint goes to the block of its free columns (a constraint with none, no block).
fn block_groups(
    factor: &LinearSolver,
    slots: &[ConstraintSlot],
    diag: &[usize],
    objective: &[(usize, f64)],
) -> Vec<BlockGroup> {
    let LinearSolver::PerAgent(blocks) = factor else {
        return Vec::new();
    };
    let mut groups: Vec<BlockGroup> = blocks
        .iter()
        .map(|b| BlockGroup {
            rows: Vec::new(),
            diag: Vec::new(),
            objective: Vec::new(),
            values: b.values.clone(),
            columns: b.columns.clone(),
        })
        .collect();
    let block_of_column = |c: usize| groups.partition_point(|g| g.columns.end <= c);
    let block_of_value = |v: usize| groups.partition_point(|g| g.values.end <= v);
    // each row to the block of its columns (they lie in one: the matrix is block diagonal)
    let mut owned = Vec::new();
    for (k, slot) in slots.iter().enumerate() {
        let mut t = 0;
        for (row, entries) in slot.row_entries.iter().enumerate() {
            if let Some(&l) = entries.first() {
                owned.push((block_of_column(slot.columns[l]), (k, row, t)));
            }
            t += entries.len() * (entries.len() + 1) / 2;
        }
    }
    let diag_owners: Vec<usize> = diag.iter().map(|&v| block_of_value(v)).collect();
    let objective_owners: Vec<usize> = objective.iter().map(|&(v, _)| block_of_value(v)).collect();
    for (b, row) in owned {
        groups[b].rows.push(row);
    }
    for (&v, b) in diag.iter().zip(diag_owners) {
        let start = groups[b].values.start;
        groups[b].diag.push(v - start);
    }
    for (&(v, c), b) in objective.iter().zip(objective_owners) {
        let start = groups[b].values.start;
        groups[b].objective.push((v - start, c));
    }
    groups
}

/// Each moving agent's column range, in column order.
fn agent_columns(layout: &FreePoints) -> Vec<std::ops::Range<usize>> {
    let per_agent = layout.steps().saturating_sub(1) * layout.dim();
    let mut out: Vec<std::ops::Range<usize>> = (0..layout.n_agents())
        .filter_map(|agent| layout.column(PointRef { agent, step: 1 }))
        .map(|first| first..first + per_agent)
        .collect();
    out.sort_by_key(|r| r.start);
    out
}

/// The objective's Hessian model entries `(pattern entry, coefficient)`.
fn objective_entries(
    layout: &FreePoints,
    hessian_model: &[(f64, usize)],
    pattern: &mut Pattern,
) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    for &(coef, lag) in hessian_model {
        for agent in 0..layout.n_agents() {
            for j in 1..layout.steps() {
                let p = PointRef { agent, step: j };
                let q = PointRef {
                    agent,
                    step: j + lag,
                };
                if let (Some(cp), Some(cq)) = (layout.column(p), layout.column(q)) {
                    for k in 0..layout.dim() {
                        out.push((pattern.entry(cp + k, cq + k), coef));
                    }
                }
            }
        }
    }
    out
}

/// Each constraint's slot (rows, columns, the pattern entries of its `JᵀJ` products), and the
/// total number of rows.
fn constraint_slots(
    layout: &FreePoints,
    constraints: &[Constraint],
    pattern: &mut Pattern,
) -> (Vec<ConstraintSlot>, usize) {
    let dim = layout.dim();
    let mut slots = Vec::with_capacity(constraints.len());
    let mut offset = 0;
    for c in constraints {
        let columns: Vec<usize> = c
            .map
            .points()
            .iter()
            .flat_map(|p| {
                let base = layout.column(*p);
                (0..dim).map(move |k| base.map_or(usize::MAX, |b| b + k))
            })
            .collect();
        let rows = c.map.rows();
        let mut row_entries = Vec::with_capacity(rows);
        let mut targets = Vec::new();
        for r in 0..rows {
            let entries: Vec<usize> = (0..columns.len())
                .filter(|&l| columns[l] != usize::MAX && c.map.depends(r, l / dim))
                .collect();
            for (ia, &la) in entries.iter().enumerate() {
                for &lb in &entries[..=ia] {
                    targets.push(pattern.entry(columns[la], columns[lb]));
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
    (slots, offset)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::scenario::Scenario;
    use crate::solve::constraints::{admm_base_constraints, coobservation::CoObservationForm};
    use crate::solve::problem::Problem;

    /// The block-diagonal matrix of `blocks` as one pattern (the blocks' patterns shifted).
    fn whole_pattern(blocks: &[AgentBlock], n: usize) -> SymbolicSparseColMat<usize> {
        let (mut col_ptr, mut row_idx) = (vec![0], Vec::new());
        for b in blocks {
            let local = &b.factor.pattern;
            for c in 0..b.columns.len() {
                let rows = &local.row_idx()[local.col_ptr()[c]..local.col_ptr()[c + 1]];
                row_idx.extend(rows.iter().map(|r| r + b.columns.start));
                col_ptr.push(row_idx.len());
            }
        }
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
    }

    /// With the co-observations split, the normal matrix of every generated scenario without
    /// separations is block diagonal, one block per agent, and the per-agent solve gives the
    /// whole factorization's step; with them in difference form, a schedule couples the
    /// agents it links (fewer blocks).
    #[test]
    fn the_per_agent_solve_is_the_whole_solve() {
        let mut compared = 0;
        for family in Family::ALL {
            for seed in 0..2 {
                let g = generate(family, seed);
                let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
                if s.separation > 0.0 || s.agents.len() < 2 || s.steps < 3 {
                    continue;
                }
                let problem = Problem::new(&s);
                let x = crate::solve::guess::initial_guess(&problem);
                let positions = crate::solve::problem::with_endpoints(&s, &x);
                let model = [(2.0, 0), (-1.0, 1)];
                let split =
                    admm_base_constraints(&problem, &positions, None, CoObservationForm::Split);
                let mut ws = Workspace::new(FreePoints::all(&s), &split, &model).unwrap();
                assert_eq!(ws.blocks(), s.agents.len(), "{family:?} {seed}");
                let coupled = admm_base_constraints(
                    &problem,
                    &positions,
                    None,
                    CoObservationForm::Difference,
                );
                let coupled_ws = Workspace::new(FreePoints::all(&s), &coupled, &model).unwrap();
                if !s.schedule.is_empty() {
                    assert!(coupled_ws.blocks() < s.agents.len(), "{family:?} {seed}");
                }
                let mut d = vec![0.0; ws.total_rows];
                ws.evaluate(&split, &positions, &mut d);
                let n = ws.layout.n_vars();
                // the assembly and Jᵀ r by block equal the serial ones
                let r: Vec<f64> = (0..ws.total_rows).map(|i| (i % 7) as f64 - 3.0).collect();
                let (mut by_block, mut serial) = (vec![0.0; n], vec![0.0; n]);
                ws.jacobian_transpose_times(&r, &mut by_block);
                ws.assemble(10.0, 1e-2);
                let values_by_block = ws.values.clone();
                let groups = std::mem::take(&mut ws.groups);
                ws.jacobian_transpose_times(&r, &mut serial);
                ws.assemble(10.0, 1e-2);
                assert_eq!(by_block, serial, "{family:?} {seed}: Jᵀ r");
                assert_eq!(values_by_block, ws.values, "{family:?} {seed}: assembly");
                ws.groups = groups;
                let rhs: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
                let mut per_agent = rhs.clone();
                let mut times = PhaseTimes::default();
                ws.solve(10.0, 1e-2, &mut per_agent, &mut times).unwrap();
                let LinearSolver::PerAgent(blocks) = &ws.factor else {
                    panic!("per agent")
                };
                let pattern = whole_pattern(blocks, n);
                ws.factor = LinearSolver::Whole(Box::new(Factorization::new(pattern).unwrap()));
                let mut whole = rhs.clone();
                ws.solve(10.0, 1e-2, &mut whole, &mut times).unwrap();
                let scale = whole.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for (a, b) in per_agent.iter().zip(&whole) {
                    assert!(
                        (a - b).abs() <= 1e-9 * scale,
                        "{family:?} {seed}: {a} against {b}"
                    );
                }
                compared += 1;
            }
        }
        assert!(compared >= 10, "{compared} scenarios compared");
    }
}
