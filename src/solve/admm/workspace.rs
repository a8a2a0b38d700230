//! The x-update's linear algebra, allocated once: the sparsity pattern of
//! `B + ρ JᵀJ + λ I` (lower triangle, values kept in the factorization's compressed-column
//! order), its symbolic Cholesky analysis, the numeric factor's storage, the scratch memory of
//! the factorization and the solve, and the constraints' rows. An iteration allocates nothing.
//!
//! The rows live in flat arrays ([`FlatRows`]: columns, entries and product targets as `u32`
//! and `u16` indices, Jacobians, points), constraint after constraint and row after row, and
//! every pass over them (evaluation, projection, `Jᵀ r`, assembly) reads them in that order.
//! At 100 robots × 400 steps they are far larger than the cache, so an iteration's cost is
//! the memory it streams: with one small vector per constraint and row (as before session
//! 22) the x-update read 2.5 M cache lines from memory per iteration on the lanes fleet, and
//! the flat arrays cut an iteration by a quarter (BENCHMARKS.md, "The x-update's rows in
//! flat arrays"). The Jacobians keep only each row's entries (the columns it depends on):
//! a constraint map writes its dense `rows × width` block into a per-task scratch, and the
//! evaluation copies the entries out. The dense blocks held 3.6 values for every entry
//! (fixed points, the other points of a constraint), and keeping only the entries halved the
//! assembly at 100 × 400 (BENCHMARKS.md, "Compact Jacobians").

use super::{lap, PhaseTimes, SolveError};
use crate::geometry::Vec3;
use crate::solve::constraints::{Constraint, PointRef};
use crate::solve::problem::FreePoints;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymbolicCholesky};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use std::time::Instant;

/// Per-constraint bookkeeping: its rows in the stacked `D`, the width of its dense Jacobian
/// and where its columns start in the workspace's flat arrays.
pub struct ConstraintSlot {
    /// First row of this constraint in the stacked `D`.
    pub offset: usize,
    /// Rows of this constraint.
    pub rows: usize,
    /// Local Jacobian columns: the constraint's points × `dim`.
    width: usize,
    /// Its first global column in [`Workspace`]'s `columns`.
    columns: usize,
}

/// One stacked row's place in the flat arrays: its constraint, its first local column in
/// `entries` (the row's entries end where the next row's begin) and its first product target
/// in `targets` (`e (e + 1) / 2` of them for `e` entries). `u32` keeps the row index small: a
/// fleet's rows are streamed every iteration, and at 100 robots × 400 steps they no longer fit
/// in the cache (BENCHMARKS.md, "The x-update's rows in flat arrays").
#[derive(Clone, Copy)]
struct RowLayout {
    slot: u32,
    first_entry: u32,
    first_target: u32,
}

/// A run of consecutive constraints evaluated and projected as one parallel task: its
/// constraints, and its pieces of the stacked rows, of the Jacobians' entries and of the
/// points.
struct Chunk {
    constraints: std::ops::Range<usize>,
    rows: std::ops::Range<usize>,
    entries: std::ops::Range<usize>,
    points: std::ops::Range<usize>,
    /// Room for its largest constraint's dense Jacobian, in [`Workspace`]'s `dense`.
    dense: std::ops::Range<usize>,
}

/// The evaluation's pieces of a run of chunks: stacked rows, Jacobians, points, dense
/// Jacobian scratch.
type Evaluated<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [Vec3], &'a mut [f64]);

/// The projection's pieces of a run of chunks: stacked rows, constraints.
type Projected<'a> = (&'a mut [f64], &'a mut [Constraint]);

/// The cut of the evaluation's pieces where chunk `at` begins (for [`try_for_each_part`]).
fn cut_evaluated<'a>(
    chunks: &[Chunk],
) -> impl Fn(Evaluated<'a>, usize, usize) -> (Evaluated<'a>, Evaluated<'a>) + Sync + '_ {
    move |(d, j, p, s), lo, at| {
        let (first, at) = (&chunks[lo], &chunks[at]);
        let (d0, d1) = d.split_at_mut(at.rows.start - first.rows.start);
        let (j0, j1) = j.split_at_mut(at.entries.start - first.entries.start);
        let (p0, p1) = p.split_at_mut(at.points.start - first.points.start);
        let (s0, s1) = s.split_at_mut(at.dense.start - first.dense.start);
        ((d0, j0, p0, s0), (d1, j1, p1, s1))
    }
}

/// The cut of the projection's pieces where chunk `at` begins (for [`try_for_each_part`]).
fn cut_projected<'a>(
    chunks: &[Chunk],
) -> impl Fn(Projected<'a>, usize, usize) -> (Projected<'a>, Projected<'a>) + Sync + '_ {
    move |(z, c), lo, at| {
        let (first, at) = (&chunks[lo], &chunks[at]);
        let (z0, z1) = z.split_at_mut(at.rows.start - first.rows.start);
        let (c0, c1) = c.split_at_mut(at.constraints.start - first.constraints.start);
        ((z0, c0), (z1, c1))
    }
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
    /// The rows' columns, entries, product targets and Jacobians.
    flat: FlatRows,
    /// Every constraint's points at the last evaluation, constraint after constraint.
    points: Vec<Vec3>,
    /// Each evaluation task's room for one constraint's dense Jacobian (the maps write
    /// `rows × width`; the rows keep only their entries' values).
    dense: Vec<f64>,
    /// The parallel tasks of [`Workspace::evaluate`] and the z-update's projections.
    chunks: Vec<Chunk>,
    /// With per-agent blocks: each block's rows, diagonal entries and objective entries (value
    /// indices local to the block), for the assembly and `Jᵀ r` by block in parallel. Empty
    /// when the matrix is factored whole.
    groups: Vec<BlockGroup>,
}

/// What one agent block's assembly and `Jᵀ r` touch: its stacked rows (every column of a row
/// lies in one block; a split co-observation's rows lie in two), its diagonal entries and
/// objective entries as value indices local to the block, its value range and its column
/// range.
struct BlockGroup {
    rows: Vec<u32>,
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
    /// Locked by the one task that solves the block (never contended: a lock lets the blocks
    /// be visited by index from a shared task).
    factor: std::sync::Mutex<Factorization>,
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
                    factor: std::sync::Mutex::new(Factorization::new(local)?),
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
        let blocks = match self {
            Self::Whole(f) => return f.solve(values, rhs, times),
            Self::PerAgent(blocks) => blocks,
        };
        let t = Instant::now();
        // each block's right-hand side: consecutive pieces of `rhs`
        let end = blocks.last().map_or(0, |b| b.columns.end);
        let start = |i: usize| blocks.get(i).map_or(end, |b| b.columns.start);
        let rhs = &mut rhs[start(0)..end];
        let range = (0, blocks.len());
        try_for_each_part(range, rhs, &cut_at(&start), BLOCKS_PER_TASK, &|i, piece| {
            let b = &blocks[i];
            let mut unused = PhaseTimes::default();
            let mut factor = b.factor.lock().unwrap_or_else(|e| e.into_inner());
            factor.solve(&values[b.values.clone()], piece, &mut unused)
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
        self.flat = FlatRows::empty();
        self.points = Vec::new();
        self.dense = Vec::new();
        self.chunks = Vec::new();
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
        let mut rows = constraint_rows(&layout, constraints, &mut pattern)?;
        if pattern.rows.len() > u32::MAX as usize {
            return Err(too_large("the normal matrix's products"));
        }
        let (compressed, position) = pattern.compress();
        // number every value by its compressed-column position from here on
        diag.iter_mut().for_each(|i| *i = position[*i]);
        objective_entries
            .iter_mut()
            .for_each(|(i, _)| *i = position[*i]);
        rows.flat
            .targets
            .iter_mut()
            .for_each(|i| *i = position[*i as usize] as u32);
        drop(position);
        let nnz = compressed.row_idx().len();
        let factor = LinearSolver::new(compressed, &agent_columns(&layout))?;
        let (chunks, n_points, n_dense) = chunks(&rows.slots, &rows.flat.layout, constraints);
        let mut ws = Self {
            groups: Vec::new(),
            layout,
            chunks,
            points: vec![Vec3::zeros(); n_points],
            dense: vec![0.0; n_dense],
            slots: rows.slots,
            flat: rows.flat,
            total_rows: rows.total_rows,
            factor,
            values: vec![0.0; nnz],
            diag,
            objective_entries,
        };
        ws.groups = block_groups(&ws);
        Ok(ws)
    }

    /// The flat row arrays, borrowed together.
    fn view(&self) -> RowsView<'_> {
        RowsView {
            slots: &self.slots,
            flat: &self.flat,
        }
    }

    /// Evaluates every constraint at `positions` into the stacked `d` and the Jacobians (in
    /// parallel over [`Chunk`]s of constraints; each writes only its own pieces).
    pub fn evaluate(&mut self, constraints: &[Constraint], positions: &[Vec3], d: &mut [f64]) {
        let dim = self.layout.dim();
        let n = self.layout.steps() + 1;
        let slots = &self.slots;
        let FlatRows {
            entries,
            layout,
            jacobians,
            ..
        } = &mut self.flat;
        let (entries, layout) = (&*entries, &*layout);
        let pieces = (
            &mut d[..self.total_rows],
            &mut jacobians[..],
            &mut self.points[..],
            &mut self.dense[..],
        );
        let chunks = &self.chunks;
        let cut = cut_evaluated(chunks);
        for_each_part((0, chunks.len()), pieces, &cut, 1, &|i,
                                                            (
            d,
            jacobian,
            points,
            scratch,
        )| {
            let chunk = &chunks[i];
            // each constraint's dense Jacobian, kept at its rows' entries
            let (mut row, mut point) = (0, 0);
            for k in chunk.constraints.clone() {
                let (c, slot) = (&constraints[k], &slots[k]);
                let refs = c.map.points();
                let pts = &mut points[point..point + refs.len()];
                for (q, p) in pts.iter_mut().zip(refs) {
                    *q = positions[p.agent * n + p.step];
                }
                // every map writes its whole block (`ConstraintMap::evaluate`), so the
                // scratch's values of the previous constraint need no clearing
                let dense = &mut scratch[..slot.rows * slot.width];
                c.map
                    .evaluate(pts, dim, &mut d[row..row + slot.rows], dense);
                // the constraint's rows' entries are consecutive: one layout read a row
                let rows = &layout[slot.offset + 1..=slot.offset + slot.rows];
                let mut first = layout[slot.offset].first_entry as usize;
                for (r, next) in rows.iter().enumerate() {
                    let end = next.first_entry as usize;
                    let dense_row = &dense[r * slot.width..(r + 1) * slot.width];
                    let out = &mut jacobian[first - chunk.entries.start..end - chunk.entries.start];
                    for (v, &l) in out.iter_mut().zip(&entries[first..end]) {
                        *v = dense_row[l as usize];
                    }
                    first = end;
                }
                (row, point) = (row + slot.rows, point + refs.len());
            }
        });
    }

    /// Projects every constraint's rows of `z` onto its set, in place (in parallel over
    /// [`Chunk`]s of constraints).
    pub fn project(&self, constraints: &mut [Constraint], z: &mut [f64]) {
        let slots = &self.slots;
        let pieces = (&mut z[..self.total_rows], constraints);
        let chunks = &self.chunks;
        let cut = cut_projected(chunks);
        for_each_part(
            (0, chunks.len()),
            pieces,
            &cut,
            1,
            &|i, (z, constraints)| {
                let chunk = &chunks[i];
                let mut row = 0;
                for (c, slot) in constraints
                    .iter_mut()
                    .zip(&slots[chunk.constraints.clone()])
                {
                    c.set.project(&mut z[row..row + slot.rows]);
                    row += slot.rows;
                }
            },
        );
    }

    /// The number of diagonal blocks the x-update factors apart: the moving agents when no
    /// constraint couples two of them, else 1.
    pub fn blocks(&self) -> usize {
        self.factor.blocks()
    }

    /// `Jᵀ r` accumulated into `out` (free variables), for the stacked residual `r`; block by
    /// block in parallel when the matrix is factored per agent.
    pub fn jacobian_transpose_times(&self, r: &[f64], out: &mut [f64]) {
        let view = self.view();
        if self.groups.is_empty() {
            for row in 0..self.total_rows {
                view.add_row_transpose(row, r, out, 0);
            }
            return;
        }
        let groups = &self.groups;
        let end = groups.last().map_or(0, |g| g.columns.end);
        let start = |i: usize| groups.get(i).map_or(end, |g| g.columns.start);
        let out = &mut out[start(0)..end];
        let range = (0, groups.len());
        for_each_part(range, out, &cut_at(&start), BLOCKS_PER_TASK, &|i, piece| {
            let g = &groups[i];
            for &row in &g.rows {
                view.add_row_transpose(row as usize, r, piece, g.columns.start);
            }
        });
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
        let view = RowsView {
            slots: &self.slots,
            flat: &self.flat,
        };
        if self.groups.is_empty() {
            let values = &mut self.values;
            values.iter_mut().for_each(|v| *v = 0.0);
            for &i in &self.diag {
                values[i] += lambda;
            }
            for &(i, c) in &self.objective_entries {
                values[i] += c;
            }
            for row in 0..self.total_rows {
                view.add_row_products(row, rho, values, 0);
            }
            return;
        }
        let groups = &self.groups;
        let end = groups.last().map_or(0, |g| g.values.end);
        let start = |i: usize| groups.get(i).map_or(end, |g| g.values.start);
        let values = &mut self.values[start(0)..end];
        let range = (0, groups.len());
        for_each_part(
            range,
            values,
            &cut_at(&start),
            BLOCKS_PER_TASK,
            &|i, values| {
                let g = &groups[i];
                values.iter_mut().for_each(|v| *v = 0.0);
                for &i in &g.diag {
                    values[i] += lambda;
                }
                for &(i, c) in &g.objective {
                    values[i] += c;
                }
                for &row in &g.rows {
                    view.add_row_products(row as usize, rho, values, g.values.start);
                }
            },
        );
    }
}

/// The stacked rows in flat arrays, constraint after constraint and row after row.
struct FlatRows {
    /// Every constraint's global Jacobian columns (`u32::MAX` for a fixed point's).
    columns: Vec<u32>,
    /// Every row's local columns that may be nonzero (free ones only).
    entries: Vec<u16>,
    /// Every stacked row's [`RowLayout`], and one past the last (where the entries and
    /// targets end).
    layout: Vec<RowLayout>,
    /// Value index of every `(a, b)` product of a row's entries, in the order the assembly
    /// visits them (pattern entry numbers until the pattern is compressed).
    targets: Vec<u32>,
    /// Every row's Jacobian values at its entries at the last evaluation (one per entry, in
    /// `entries`' order): the dense rows are 3-4 times longer (every column of the
    /// constraint's points, fixed ones and those a row does not depend on included), and
    /// every iteration streams these from memory two or three times.
    jacobians: Vec<f64>,
}

/// The rows and their constraints' slots, borrowed together (beside the values the assembly
/// writes).
#[derive(Clone, Copy)]
struct RowsView<'a> {
    slots: &'a [ConstraintSlot],
    flat: &'a FlatRows,
}

impl RowsView<'_> {
    /// Stacked row `row`'s Jacobian values (one per entry), its constraint's global columns,
    /// its entries (local columns) and its first product target.
    fn row(&self, row: usize) -> (&[f64], &[u32], &[u16], usize) {
        let flat = self.flat;
        let (at, next) = (flat.layout[row], flat.layout[row + 1]);
        let slot = &self.slots[at.slot as usize];
        let range = at.first_entry as usize..next.first_entry as usize;
        let columns = &flat.columns[slot.columns..][..slot.width];
        (
            &flat.jacobians[range.clone()],
            columns,
            &flat.entries[range],
            at.first_target as usize,
        )
    }

    /// Stacked row `row`'s `Jᵀ r` term added into `out` (from global column `first`).
    fn add_row_transpose(&self, row: usize, r: &[f64], out: &mut [f64], first: usize) {
        let rv = r[row];
        if rv == 0.0 {
            return;
        }
        let (jacobian, columns, entries, _) = self.row(row);
        for (&l, &j) in entries.iter().zip(jacobian) {
            out[columns[l as usize] as usize - first] += j * rv;
        }
    }

    /// `ρ jᵀj` of stacked row `row` added into `values`, which start at global value index
    /// `first`.
    fn add_row_products(&self, row: usize, rho: f64, values: &mut [f64], first: usize) {
        let (jacobian, _, _, mut t) = self.row(row);
        for (ia, &ja) in jacobian.iter().enumerate() {
            for &jb in &jacobian[..=ia] {
                values[self.flat.targets[t] as usize - first] += rho * ja * jb;
                t += 1;
            }
        }
    }
}

/// `task(i, part)` for the items `lo..hi` (constraint chunks, agent blocks), each with its
/// part of `parts` (its pieces of some flat arrays): `cut(parts, lo, at)` cuts the parts of
/// the items from `lo` on where item `at`'s begin. In parallel by halves through
/// `rayon::join`, runs of at most `serial` items in order on one thread, allocating nothing;
/// the first error is returned.
fn try_for_each_part<P: Send, E: Send>(
    (lo, hi): (usize, usize),
    parts: P,
    cut: &(impl Fn(P, usize, usize) -> (P, P) + Sync),
    serial: usize,
    task: &(impl Fn(usize, P) -> Result<(), E> + Sync),
) -> Result<(), E> {
    match hi - lo {
        0 => Ok(()),
        1 => task(lo, parts),
        len => {
            let mid = lo + len / 2;
            let (a, b) = cut(parts, lo, mid);
            let left = move || try_for_each_part((lo, mid), a, cut, serial, task);
            let right = move || try_for_each_part((mid, hi), b, cut, serial, task);
            if len <= serial {
                left().and_then(|()| right())
            } else {
                let (a, b) = rayon::join(left, right);
                a.and(b)
            }
        }
    }
}

/// [`try_for_each_part`] with a task that cannot fail.
fn for_each_part<P: Send>(
    range: (usize, usize),
    parts: P,
    cut: &(impl Fn(P, usize, usize) -> (P, P) + Sync),
    serial: usize,
    task: &(impl Fn(usize, P) + Sync),
) {
    let done = try_for_each_part(range, parts, cut, serial, &|i, part| {
        task(i, part);
        Ok::<(), std::convert::Infallible>(())
    });
    done.unwrap_or_else(|never| match never {});
}

/// The cut of one array whose item `i` begins at `start(i)` (for [`try_for_each_part`]).
fn cut_at<'a, T>(
    start: &(impl Fn(usize) -> usize + Sync),
) -> impl Fn(&'a mut [T], usize, usize) -> (&'a mut [T], &'a mut [T]) + Sync + '_ {
    move |data: &'a mut [T], lo, at| data.split_at_mut(start(at) - start(lo))
}

/// The constraints cut into runs of [`PARALLEL_CHUNK`], with their pieces, and the lengths
/// of the points arena (each constraint's points, constraint after constraint) and of the
/// dense Jacobian scratch (each chunk's largest constraint's).
fn chunks(
    slots: &[ConstraintSlot],
    layout: &[RowLayout],
    constraints: &[Constraint],
) -> (Vec<Chunk>, usize, usize) {
    let mut out = Vec::with_capacity(slots.len().div_ceil(PARALLEL_CHUNK));
    let (mut row, mut point, mut dense) = (0, 0, 0);
    for first in (0..slots.len()).step_by(PARALLEL_CHUNK) {
        let run = first..(first + PARALLEL_CHUNK).min(slots.len());
        let start = (row, point, dense);
        for (slot, c) in slots[run.clone()].iter().zip(&constraints[run.clone()]) {
            row += slot.rows;
            point += c.map.points().len();
        }
        dense += slots[run.clone()]
            .iter()
            .map(|slot| slot.rows * slot.width)
            .max()
            .unwrap_or(0);
        let entry = |row: usize| layout[row].first_entry as usize;
        out.push(Chunk {
            constraints: run,
            rows: start.0..row,
            entries: entry(start.0)..entry(row),
            points: start.1..point,
            dense: start.2..dense,
        });
    }
    (out, point, dense)
}

/// The per-block groups of `ws`'s per-agent factorization (none when it is whole): each row
/// goes to the block of its free columns (a row with none, no block).
fn block_groups(ws: &Workspace) -> Vec<BlockGroup> {
    let LinearSolver::PerAgent(blocks) = &ws.factor else {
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
    let view = ws.view();
    let owners: Vec<Option<usize>> = (0..ws.total_rows)
        .map(|row| {
            let (_, columns, entries, _) = view.row(row);
            entries
                .first()
                .map(|&l| block_of_column(columns[l as usize] as usize))
        })
        .collect();
    let diag_owners: Vec<usize> = ws.diag.iter().map(|&v| block_of_value(v)).collect();
    let objective_owners: Vec<usize> = ws
        .objective_entries
        .iter()
        .map(|&(v, _)| block_of_value(v))
        .collect();
    for (row, owner) in owners.into_iter().enumerate() {
        if let Some(b) = owner {
            groups[b].rows.push(row as u32);
        }
    }
    for (&v, b) in ws.diag.iter().zip(diag_owners) {
        let start = groups[b].values.start;
        groups[b].diag.push(v - start);
    }
    for (&(v, c), b) in ws.objective_entries.iter().zip(objective_owners) {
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

/// The constraints' slots and rows, as [`constraint_rows`] lays them out.
struct ConstraintRows {
    slots: Vec<ConstraintSlot>,
    flat: FlatRows,
    total_rows: usize,
}

impl FlatRows {
    fn empty() -> Self {
        Self {
            columns: Vec::new(),
            entries: Vec::new(),
            layout: Vec::new(),
            targets: Vec::new(),
            jacobians: Vec::new(),
        }
    }
}

/// The error of an index past 32 bits: `what` has more than 2³² entries.
fn too_large(what: &'static str) -> SolveError {
    SolveError::LinearSystem {
        stage: "pattern",
        detail: format!("{what} exceed 2^32 entries"),
    }
}

/// The lengths [`constraint_rows`] fills: stacked rows, columns, entries and products.
fn row_counts(layout: &FreePoints, constraints: &[Constraint]) -> (usize, usize, usize, usize) {
    let dim = layout.dim();
    let (mut rows, mut columns, mut entries, mut targets) = (0, 0, 0, 0);
    for c in constraints {
        let points = c.map.points();
        for r in 0..c.map.rows() {
            let e = (0..points.len())
                .filter(|&i| layout.column(points[i]).is_some() && c.map.depends(r, i))
                .count()
                * dim;
            entries += e;
            targets += e * (e + 1) / 2;
        }
        rows += c.map.rows();
        columns += points.len() * dim;
    }
    (rows, columns, entries, targets)
}

/// Each constraint's slot and columns, each row's entries (the local columns it may depend
/// on) and the pattern entries of its `JᵀJ` products, constraint after constraint.
fn constraint_rows(
    layout: &FreePoints,
    constraints: &[Constraint],
    pattern: &mut Pattern,
) -> Result<ConstraintRows, SolveError> {
    let dim = layout.dim();
    if layout.n_vars() >= u32::MAX as usize || constraints.len() > u32::MAX as usize {
        return Err(too_large("the variables or constraints"));
    }
    // the arrays' exact lengths first: grown by doubling, they would briefly hold up to
    // three times their size, and a rebuild's peak is what `tests/rebuild_memory.rs` bounds
    let (n_rows, n_columns, n_entries, n_targets) = row_counts(layout, constraints);
    pattern.rows.reserve_exact(n_targets);
    pattern.cols.reserve_exact(n_targets);
    let mut slots = Vec::with_capacity(constraints.len());
    let mut columns = Vec::with_capacity(n_columns);
    let mut entries = Vec::with_capacity(n_entries);
    let mut row_layout = Vec::with_capacity(n_rows + 1);
    let mut targets = Vec::with_capacity(n_targets);
    let mut offset = 0;
    for (k, c) in constraints.iter().enumerate() {
        let first_column = columns.len();
        for p in c.map.points() {
            let base = layout.column(*p);
            columns.extend((0..dim).map(|i| base.map_or(u32::MAX, |b| (b + i) as u32)));
        }
        let own = &columns[first_column..];
        let width = own.len();
        if width > u16::MAX as usize {
            return Err(too_large("a constraint's columns"));
        }
        let rows = c.map.rows();
        for r in 0..rows {
            row_layout.push(RowLayout {
                slot: k as u32,
                first_entry: entries.len() as u32,
                first_target: targets.len() as u32,
            });
            let first = entries.len();
            entries.extend(
                (0..width)
                    .filter(|&l| own[l] != u32::MAX && c.map.depends(r, l / dim))
                    .map(|l| l as u16),
            );
            let row_entries = &entries[first..];
            for (ia, &la) in row_entries.iter().enumerate() {
                for &lb in &row_entries[..=ia] {
                    let (a, b) = (own[la as usize] as usize, own[lb as usize] as usize);
                    targets.push(pattern.entry(a, b) as u32);
                }
            }
        }
        slots.push(ConstraintSlot {
            offset,
            rows,
            width,
            columns: first_column,
        });
        offset += rows;
    }
    if entries.len() > u32::MAX as usize || targets.len() > u32::MAX as usize {
        return Err(too_large("the rows' entries"));
    }
    row_layout.push(RowLayout {
        slot: constraints.len() as u32,
        first_entry: entries.len() as u32,
        first_target: targets.len() as u32,
    });
    let jacobians = vec![0.0; entries.len()];
    Ok(ConstraintRows {
        slots,
        flat: FlatRows {
            columns,
            entries,
            layout: row_layout,
            targets,
            jacobians,
        },
        total_rows: offset,
    })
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
            let factor = b.factor.lock().unwrap();
            let local = &factor.pattern;
            for c in 0..b.columns.len() {
                let rows = &local.row_idx()[local.col_ptr()[c]..local.col_ptr()[c + 1]];
                row_idx.extend(rows.iter().map(|r| r + b.columns.start));
                col_ptr.push(row_idx.len());
            }
        }
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
    }

    /// The dense Jacobian and value of `constraints` at `positions`, each constraint evaluated
    /// on its own (the reference of [`the_flat_rows_give_the_dense_normal_matrix`]).
    fn dense_jacobian(
        s: &Scenario,
        layout: &FreePoints,
        constraints: &[Constraint],
        positions: &[Vec3],
    ) -> (Vec<Vec<f64>>, Vec<f64>) {
        let (n, dim) = (layout.n_vars(), s.dim);
        let (mut jac, mut value) = (Vec::new(), Vec::new());
        for c in constraints {
            let refs = c.map.points();
            let pts: Vec<Vec3> = refs
                .iter()
                .map(|p| positions[p.agent * (s.steps + 1) + p.step])
                .collect();
            let (m, w) = (c.map.rows(), refs.len() * dim);
            let (mut v, mut j) = (vec![0.0; m], vec![0.0; m * w]);
            c.map.evaluate(&pts, dim, &mut v, &mut j);
            for r in 0..m {
                let mut row = vec![0.0; n];
                for (i, p) in refs.iter().enumerate() {
                    if let Some(col) = layout.column(*p) {
                        for k in 0..dim {
                            row[col + k] += j[r * w + i * dim + k];
                        }
                    }
                }
                jac.push(row);
                value.push(v[r]);
            }
        }
        (jac, value)
    }

    /// The dense lower triangle of `B + ρ JᵀJ + λ I` (`B` the objective's Hessian model).
    fn dense_normal_matrix(
        layout: &FreePoints,
        jac: &[Vec<f64>],
        model: &[(f64, usize)],
        rho: f64,
        lambda: f64,
    ) -> Vec<Vec<f64>> {
        let (n, dim) = (layout.n_vars(), layout.dim());
        let mut dense = vec![vec![0.0; n]; n];
        for (i, row) in dense.iter_mut().enumerate() {
            row[i] += lambda;
        }
        for &(coef, lag) in model {
            for (p, c) in layout.columns() {
                let q = PointRef {
                    agent: p.agent,
                    step: p.step + lag,
                };
                if let Some(c2) = layout.column(q) {
                    for k in 0..dim {
                        dense[c2 + k][c + k] += coef;
                    }
                }
            }
        }
        for jr in jac {
            let nz: Vec<usize> = (0..n).filter(|&c| jr[c] != 0.0).collect();
            for &a in &nz {
                for &b in nz.iter().filter(|&&b| b <= a) {
                    dense[a][b] += rho * jr[a] * jr[b];
                }
            }
        }
        dense
    }

    /// Every constraint ADMM carries (the full state, nothing screened out) evaluated on its
    /// own into a dense Jacobian: the workspace's stacked `D`, `Jᵀ r` and normal matrix
    /// `B + ρ JᵀJ + λ I` equal the dense ones, coupled and per agent. An independent check of
    /// the flat rows' indexing (columns, entries, targets, Jacobian offsets), and of every
    /// map's `depends` (a Jacobian entry the workspace leaves out must be zero).
    /// ADMM's state for `s` from its straight routes under `decomposition` and `formulation`,
    /// every constraint carried (no screening), and the routes' positions.
    fn routes_state(
        s: &Scenario,
        problem: &Problem,
        decomposition: crate::solve::admm::Decomposition,
        formulation: crate::scenario::Formulation,
    ) -> (crate::solve::admm::state::State, Vec<Vec3>) {
        use crate::solve::admm::{state, Settings};
        let x = crate::solve::guess::initial_guess(problem);
        let positions = crate::solve::problem::with_endpoints(s, &x);
        let objective = crate::objective::for_scenario(s);
        let mut settings = Settings::for_scenario(s);
        settings.screening = f64::INFINITY;
        settings.formulation = formulation;
        let form = decomposition.co_observation_form(s);
        let base = admm_base_constraints(problem, &positions, None, form);
        let mut times = PhaseTimes::default();
        let st = state::build(
            problem,
            &settings,
            state::Carried::base(base),
            objective.as_ref(),
            &positions,
            &mut times,
        )
        .unwrap();
        (st, positions)
    }

    /// Every constraint map writes every value and every Jacobian entry of its block, zeros
    /// included (the workspace evaluates into a scratch that holds another constraint's
    /// values): evaluated into NaN-filled buffers, nothing is left NaN, for every family (with
    /// and without a separation), both co-observation forms and both reachability
    /// formulations.
    #[test]
    fn every_map_writes_its_whole_block() {
        use crate::solve::admm::Decomposition;
        let mut maps = 0;
        // no generated family keeps its agents apart: each is also checked with a separation
        for (family, separation) in Family::ALL.into_iter().flat_map(|f| [(f, 0.0), (f, 0.1)]) {
            let g = generate(family, 1);
            let mut s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            s.separation = separation;
            let problem = Problem::new(&s);
            let formulations = [
                crate::scenario::Formulation::Focal,
                crate::scenario::Formulation::Paper,
            ];
            for (decomposition, formulation) in [Decomposition::Coupled, Decomposition::PerAgent]
                .into_iter()
                .flat_map(|d| formulations.map(|f| (d, f)))
            {
                let (st, positions) = routes_state(&s, &problem, decomposition, formulation);
                let n = s.steps + 1;
                for c in &st.constraints {
                    let pts: Vec<Vec3> = c
                        .map
                        .points()
                        .iter()
                        .map(|p| positions[p.agent * n + p.step])
                        .collect();
                    let (rows, width) = (c.map.rows(), pts.len() * s.dim);
                    let (mut value, mut jac) = (vec![f64::NAN; rows], vec![f64::NAN; rows * width]);
                    c.map.evaluate(&pts, s.dim, &mut value, &mut jac);
                    assert!(
                        value.iter().chain(&jac).all(|v| !v.is_nan()),
                        "{family:?} {formulation:?}: a map left values unwritten"
                    );
                    maps += 1;
                }
            }
        }
        assert!(maps > 1000, "{maps} maps");
    }

    #[test]
    fn the_flat_rows_give_the_dense_normal_matrix() {
        use crate::solve::admm::{Decomposition, Settings};
        let tol = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
        let mut checked = 0;
        for family in Family::ALL {
            let g = generate(family, 1);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let problem = Problem::new(&s);
            let objective = crate::objective::for_scenario(&s);
            let formulation = Settings::for_scenario(&s).formulation;
            for decomposition in [Decomposition::Coupled, Decomposition::PerAgent] {
                let (st, positions) = routes_state(&s, &problem, decomposition, formulation);
                let (mut ws, constraints) = (st.ws, st.constraints);
                let (n, rows) = (ws.layout.n_vars(), ws.total_rows);
                let mut d = vec![0.0; rows];
                ws.evaluate(&constraints, &positions, &mut d);
                let (jac, value) = dense_jacobian(&s, &ws.layout, &constraints, &positions);
                assert_eq!(d, value, "{family:?} {decomposition:?}: D");
                // Jᵀ r
                let r: Vec<f64> = (0..rows).map(|i| ((i * 31) % 11) as f64 - 5.0).collect();
                let mut jt_r = vec![0.0; n];
                ws.jacobian_transpose_times(&r, &mut jt_r);
                for c in 0..n {
                    let dense: f64 = (0..rows).map(|i| jac[i][c] * r[i]).sum();
                    assert!(
                        tol(jt_r[c], dense),
                        "{family:?}: Jᵀr[{c}] {} against {dense}",
                        jt_r[c]
                    );
                }
                // B + ρ JᵀJ + λ I, entry by entry over the pattern, and nothing outside it
                let (rho, lambda) = (7.0, 0.25);
                ws.assemble(rho, lambda);
                let dense =
                    dense_normal_matrix(&ws.layout, &jac, &objective.hessian_model(), rho, lambda);
                let pattern = match &ws.factor {
                    LinearSolver::Whole(f) => f.pattern.clone(),
                    LinearSolver::PerAgent(blocks) => whole_pattern(blocks, n),
                };
                let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
                let mut seen = vec![vec![false; n]; n];
                for c in 0..n {
                    for (k, &r) in row_idx[col_ptr[c]..col_ptr[c + 1]].iter().enumerate() {
                        let got = ws.values[col_ptr[c] + k];
                        assert!(
                            tol(got, dense[r][c]),
                            "{family:?}: A[{r},{c}] {got} against {}",
                            dense[r][c]
                        );
                        seen[r][c] = true;
                    }
                }
                for a in 0..n {
                    for b in 0..=a {
                        assert!(
                            seen[a][b] || dense[a][b] == 0.0,
                            "{family:?}: A[{a},{b}] outside the pattern"
                        );
                    }
                }
                checked += 1;
            }
        }
        assert!(checked >= 20, "{checked} cases checked");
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
