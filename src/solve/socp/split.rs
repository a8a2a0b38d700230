//! The per-agent split of an SOCP: one program per block of variables (an agent's points),
//! solved in parallel, whose solutions together meet the whole program: the refinement's
//! per-agent decomposition ([`crate::solve::refine`], issue 23).
//!
//! # The split
//! The program's variables are its blocks' step columns (`block_of`), then slack columns. A
//! *unit* is one orthant row or one second-order cone's rows. A unit whose step columns all
//! lie in one block goes to that block unchanged. A unit over `K > 1` blocks (a
//! co-observation's cone, a separation row) is written once into each of its blocks `k`, with
//! block `k`'s terms and `1/K` of the unit's constants:
//! - the orthant row `Σ_k a_kᵀ v_k ≤ b` becomes `a_kᵀ v_k ≤ b/K`: the rows add up to it;
//! - the cone `s = b − Σ_k A_k v_k`, `|s_{2..}| ≤ s_1` becomes `s^k = b/K − A_k v_k`,
//!   `|s^k_{2..}| ≤ s^k_1`: the `s^k` add up to `s`, and by the triangle inequality
//!   `|s_{2..}| ≤ Σ_k |s^k_{2..}| ≤ Σ_k s^k_1 = s_1`.
//!
//! So a point that meets every block's program meets the whole one (the split is an inner
//! approximation), and `v = 0` meets the blocks' rows exactly when it meets the whole
//! program's (the constants scale alike: `b ≥ 0 ⇔ b/K ≥ 0`, `|b_e| ≤ b_t ⇔ |b_e/K| ≤ b_t/K`).
//! A co-observation `|x_i − x_j| ≤ R` between two agents becomes `|x_i − m| ≤ R/2` and
//! `|x_j − m| ≤ R/2`, with `m` the pair's midpoint at the linearization point. A slack column in
//! a split unit is copied into each of its blocks with the same cost; the merged slack is the
//! copies' sum (a bound `σ ≤ max` becomes `σ_k ≤ max/K`), so the merged point has the blocks'
//! summed objective and meets the whole program's rows.
//!
//! # When the split loses nothing
//! `ConicSolution::split_dual` is `Σ |z_i| |a_i|` over the split rows (their multipliers at the
//! blocks' optima times their rows' norms). When it vanishes, the merged point meets the whole
//! program's optimality conditions: every unsplit row keeps its block's multiplier, the split
//! units get none (they hold at the merged point, so complementary slackness holds), and the
//! objective is a sum over blocks (`P` is block-diagonal). It is then the whole program's
//! optimum, unique where `P` is positive definite on the steps. Otherwise the merged point is
//! only a feasible point of the whole program, no worse than `v = 0`; the caller decides
//! (the refinement re-solves whole where a split step would end its rounds, or leaves a
//! broken point broken). A unit of slacks alone (`σ ≥ 0`, `σ ≤ max`) is copied rather than
//! split: each copy's multiplier stands for the whole row's (the merged dual is the largest),
//! and only a local one counts in `split_dual`.
//!
//! A program is not separable (the caller solves it whole) when `P` couples two blocks, a
//! slack appears in units over different sets of blocks or in none with step columns, or a
//! step column is in no block. A unit without any column (a constant row) goes to the first
//! block.

use super::{Cone, ConicError, ConicSolution, ConicSolver, ConicStatus, Quadratic, Socp};
use rayon::prelude::*;

/// `block_of[c]` for a step column not in any block (a program with one is not separable).
pub const NO_BLOCK: u32 = u32::MAX;

/// Why a program cannot be split by its blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NotSeparable {
    /// The quadratic term couples columns of two blocks (or a slack column).
    #[error("the objective's quadratic term couples two blocks")]
    CoupledObjective,
    /// A slack column appears in units over different sets of blocks.
    #[error("a slack is shared by rows of different blocks")]
    SharedSlack,
    /// A block has columns but no rows (its program could be unbounded), or there is no
    /// step column at all.
    #[error("a block has no rows")]
    EmptyBlock,
    /// A step column is in no block ([`NO_BLOCK`]).
    #[error("a step column is in no block")]
    UnassignedColumn,
    /// A slack appears in no row with step columns (or in no row at all).
    #[error("a slack is in no row with step columns")]
    LooseSlack,
}

/// One block's program, and how its columns and rows map back onto the whole program's.
#[derive(Debug)]
pub struct Part {
    /// The block's program.
    pub socp: Socp,
    /// Its quadratic term.
    pub p: Quadratic,
    /// The whole program's column of each of its columns (a slack copy: the slack's column).
    pub columns: Vec<usize>,
    /// The whole program's row of each of its rows, `None` for the rows of a split unit with
    /// step columns (a copied unit of slacks alone keeps its row).
    pub rows: Vec<Option<usize>>,
    /// The rows of split units with their norms `|a_i|` (for `split_dual`).
    pub split_rows: Vec<(usize, f64)>,
}

/// A unit: rows `first..first + len`, one cone (`len` 1 for an orthant row).
#[derive(Clone, Copy)]
struct Unit {
    first: usize,
    len: usize,
    second_order: bool,
}

/// The units of `socp`, in row order.
fn units(socp: &Socp) -> Vec<Unit> {
    let mut out = Vec::with_capacity(socp.rows);
    let mut at = 0;
    for cone in &socp.cones {
        match *cone {
            Cone::Nonnegative(k) => {
                out.extend((at..at + k).map(|first| Unit {
                    first,
                    len: 1,
                    second_order: false,
                }));
                at += k;
            }
            Cone::SecondOrder(k) => {
                out.push(Unit {
                    first: at,
                    len: k,
                    second_order: true,
                });
                at += k;
            }
        }
    }
    out
}

/// `A` by rows: `(start of each row, (column, value) entries)`.
fn rows_of(socp: &Socp) -> (Vec<usize>, Vec<(usize, f64)>) {
    let mut start = vec![0usize; socp.rows + 1];
    for &i in &socp.ai {
        start[i + 1] += 1;
    }
    for i in 0..socp.rows {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut entries = vec![(0usize, 0.0); socp.ai.len()];
    for ((&i, &j), &v) in socp.ai.iter().zip(&socp.aj).zip(&socp.av) {
        entries[fill[i]] = (j, v);
        fill[i] += 1;
    }
    (start, entries)
}

/// The split's bookkeeping: each unit's blocks, and each slack's blocks (its copies).
struct Owners {
    /// Each unit's blocks, sorted: `unit_blocks[unit_start[u]..unit_start[u + 1]]`.
    unit_start: Vec<usize>,
    unit_blocks: Vec<u32>,
    /// The unit that defines each slack's blocks (`usize::MAX`: none yet).
    slack_unit: Vec<usize>,
}

impl Owners {
    fn blocks(&self, u: usize) -> &[u32] {
        &self.unit_blocks[self.unit_start[u]..self.unit_start[u + 1]]
    }

    /// Slack `s`'s blocks (those of the unit that defines it; every slack has one).
    fn slack_blocks(&self, s: usize) -> &[u32] {
        self.blocks(self.slack_unit[s])
    }

    /// Each unit's blocks from its step columns, then each slack's from the units it is in;
    /// units of slacks alone take their slacks' blocks.
    fn new(
        units: &[Unit],
        rows: &(Vec<usize>, Vec<(usize, f64)>),
        block_of: &[u32],
        n: usize,
    ) -> Result<Self, NotSeparable> {
        let nv = block_of.len();
        let first_block = block_of.iter().copied().min().unwrap_or(0);
        let (start, entries) = rows;
        let unit_entries = |u: &Unit| &entries[start[u.first]..start[u.first + u.len]];
        // the blocks of each unit's step columns
        let mut steps = Owners {
            unit_start: Vec::with_capacity(units.len() + 1),
            unit_blocks: Vec::new(),
            slack_unit: vec![usize::MAX; n - nv],
        };
        let mut scratch = Vec::new();
        for u in units {
            steps.unit_start.push(steps.unit_blocks.len());
            scratch.clear();
            let step_columns = unit_entries(u).iter().filter(|e| e.0 < nv);
            scratch.extend(step_columns.map(|e| block_of[e.0]));
            scratch.sort_unstable();
            scratch.dedup();
            steps.unit_blocks.extend_from_slice(&scratch);
        }
        steps.unit_start.push(steps.unit_blocks.len());
        // the slacks' blocks from the units with step columns
        for (k, u) in units.iter().enumerate() {
            if steps.blocks(k).is_empty() {
                continue;
            }
            for &(j, _) in unit_entries(u).iter().filter(|e| e.0 >= nv) {
                let defined = steps.slack_unit[j - nv];
                if defined == usize::MAX {
                    steps.slack_unit[j - nv] = k;
                } else if steps.blocks(defined) != steps.blocks(k) {
                    return Err(NotSeparable::SharedSlack);
                }
            }
        }
        // units of slacks alone (`σ ≥ 0`, `σ ≤ max`) take their slacks' blocks
        let mut own = Owners {
            unit_start: Vec::with_capacity(units.len() + 1),
            unit_blocks: Vec::with_capacity(steps.unit_blocks.len()),
            slack_unit: Vec::new(),
        };
        for (k, u) in units.iter().enumerate() {
            own.unit_start.push(own.unit_blocks.len());
            if !steps.blocks(k).is_empty() {
                own.unit_blocks.extend_from_slice(steps.blocks(k));
                continue;
            }
            let mut defined: Option<usize> = None;
            for &(j, _) in unit_entries(u) {
                let d = steps.slack_unit[j - nv];
                if d == usize::MAX {
                    return Err(NotSeparable::LooseSlack);
                }
                match defined {
                    Some(e) if steps.blocks(e) != steps.blocks(d) => {
                        return Err(NotSeparable::SharedSlack)
                    }
                    _ => defined = Some(d),
                }
            }
            match defined {
                Some(d) => own.unit_blocks.extend_from_slice(steps.blocks(d)),
                // a row without columns (a constant: a constraint among agents that do not
                // move) goes to the first block, which keeps its feasibility whole
                None => own.unit_blocks.push(first_block),
            }
        }
        own.unit_start.push(own.unit_blocks.len());
        // a slack in no row at all
        if steps.slack_unit.contains(&usize::MAX) {
            return Err(NotSeparable::LooseSlack);
        }
        own.slack_unit = steps.slack_unit;
        Ok(own)
    }
}

/// Splits `socp` (with quadratic term `p`) by the blocks of its step columns
/// (`block_of[c]`, `c < block_of.len()`; the later columns are slacks): one [`Part`] per block
/// that has columns, in block order (see the module doc).
pub fn split_program(
    p: &Quadratic,
    socp: &Socp,
    block_of: &[u32],
) -> Result<Vec<Part>, NotSeparable> {
    let nv = block_of.len();
    if nv == 0 {
        return Err(NotSeparable::EmptyBlock);
    }
    if block_of.contains(&NO_BLOCK) {
        return Err(NotSeparable::UnassignedColumn);
    }
    let n_blocks = block_of.iter().map(|&b| b as usize + 1).max().unwrap_or(0);
    // the quadratic term must be block-diagonal over the step columns
    for (&i, &j) in p.i.iter().zip(&p.j) {
        if i >= nv || j >= nv || block_of[i] != block_of[j] {
            return Err(NotSeparable::CoupledObjective);
        }
    }
    let units = units(socp);
    let rows = rows_of(socp);
    let own = Owners::new(&units, &rows, block_of, socp.n)?;
    let (map, columns) = ColumnMap::new(block_of, &own, n_blocks, socp.n);
    let mut parts: Vec<Part> = columns
        .into_iter()
        .map(|columns| {
            let mut socp_k = Socp::new(columns.len());
            socp_k.q = columns.iter().map(|&c| socp.q[c]).collect();
            Part {
                p: Quadratic {
                    n: columns.len(),
                    ..Default::default()
                },
                socp: socp_k,
                columns,
                rows: Vec::new(),
                split_rows: Vec::new(),
            }
        })
        .collect();
    for ((&i, &j), &v) in p.i.iter().zip(&p.j).zip(&p.v) {
        let part = &mut parts[block_of[i] as usize];
        part.p.i.push(map.local[i] as usize);
        part.p.j.push(map.local[j] as usize);
        part.p.v.push(v);
    }
    write_units(socp, &units, &rows, &own, &map, &mut parts);
    parts.retain(|part| !part.columns.is_empty());
    if parts.iter().any(|part| part.socp.rows == 0) {
        return Err(NotSeparable::EmptyBlock);
    }
    Ok(parts)
}

/// Where the whole program's columns go: each block's step columns in order, then its slack
/// copies.
struct ColumnMap<'a> {
    block_of: &'a [u32],
    /// Each step column's column in its block.
    local: Vec<u32>,
    /// Slack `s`'s copies are `copy_local[copy_first[s]..copy_first[s + 1]]`, one per block of
    /// [`Owners::slack_blocks`], in that (sorted) order.
    copy_first: Vec<usize>,
    copy_local: Vec<u32>,
}

impl<'a> ColumnMap<'a> {
    /// The map, and each block's whole-program columns.
    fn new(
        block_of: &'a [u32],
        own: &Owners,
        n_blocks: usize,
        n: usize,
    ) -> (Self, Vec<Vec<usize>>) {
        let nv = block_of.len();
        let mut columns: Vec<Vec<usize>> = vec![Vec::new(); n_blocks];
        let mut local = vec![0u32; nv];
        for (c, &b) in block_of.iter().enumerate() {
            local[c] = columns[b as usize].len() as u32;
            columns[b as usize].push(c);
        }
        let mut copy_first = vec![0usize; n - nv + 1];
        let mut copy_local = Vec::new();
        for s in 0..n - nv {
            for &b in own.slack_blocks(s) {
                copy_local.push(columns[b as usize].len() as u32);
                columns[b as usize].push(nv + s);
            }
            copy_first[s + 1] = copy_local.len();
        }
        let map = ColumnMap {
            block_of,
            local,
            copy_first,
            copy_local,
        };
        (map, columns)
    }

    /// Whole-program column `j`'s column in block `b`, `None` for a step column of another
    /// block.
    fn in_block(&self, j: usize, b: u32, own: &Owners) -> Option<u32> {
        let nv = self.block_of.len();
        if j < nv {
            return (self.block_of[j] == b).then(|| self.local[j]);
        }
        let s = j - nv;
        let at = own
            .slack_blocks(s)
            .binary_search(&b)
            .expect("a slack's unit has this block");
        Some(self.copy_local[self.copy_first[s] + at])
    }
}

/// Writes every unit into its blocks' programs (split units with `1/K` of their constants).
fn write_units(
    socp: &Socp,
    units: &[Unit],
    (start, entries): &(Vec<usize>, Vec<(usize, f64)>),
    own: &Owners,
    map: &ColumnMap,
    parts: &mut [Part],
) {
    let nv = map.block_of.len();
    let mut is_local = vec![false; socp.rows];
    for &r in &socp.local_rows {
        is_local[r] = true;
    }
    for (u, unit) in units.iter().enumerate() {
        let blocks = own.blocks(u);
        let k_blocks = blocks.len() as f64;
        // a unit of slacks alone (`σ ≥ 0`, `σ ≤ max`) is copied, not split: each copy keeps
        // the row's multiplier (the whole program's row gets the largest), and only a local
        // one's counts in `split_dual`
        let rows_of_unit = unit.first..unit.first + unit.len;
        let slacks_only = rows_of_unit
            .clone()
            .all(|r| entries[start[r]..start[r + 1]].iter().all(|e| e.0 >= nv));
        let split = blocks.len() > 1;
        for &b in blocks {
            let part = &mut parts[b as usize];
            let first_local_row = part.socp.rows;
            for r in rows_of_unit.clone() {
                let mut norm2 = 0.0;
                for &(j, v) in &entries[start[r]..start[r + 1]] {
                    let Some(col) = map.in_block(j, b, own) else {
                        continue;
                    };
                    part.socp.ai.push(part.socp.rows);
                    part.socp.aj.push(col as usize);
                    part.socp.av.push(v);
                    norm2 += v * v;
                }
                part.socp.b.push(socp.b[r] / k_blocks);
                if split || is_local[r] {
                    part.socp.local_rows.push(part.socp.rows);
                }
                if split && (!slacks_only || is_local[r]) {
                    part.split_rows.push((part.socp.rows, norm2.sqrt()));
                }
                part.rows.push((!split || slacks_only).then_some(r));
                part.socp.rows += 1;
            }
            debug_assert_eq!(part.socp.rows, first_local_row + unit.len);
            if unit.second_order {
                part.socp.cones.push(Cone::SecondOrder(unit.len));
            } else {
                match part.socp.cones.last_mut() {
                    Some(Cone::Nonnegative(k)) => *k += 1,
                    _ => part.socp.cones.push(Cone::Nonnegative(1)),
                }
            }
        }
    }
}

/// Solves `socp` as its blocks' programs with `inner`, in parallel, and merges their
/// solutions into one over the whole program's columns and rows (the module doc): the step
/// columns from their blocks, each slack the sum of its copies, each unsplit row's dual from
/// its block (a split row's is zero, and its share is in `split_dual`), the objectives summed,
/// the worst status and the largest residual and iteration count.
pub fn solve_split<S: ConicSolver>(
    inner: &S,
    n: usize,
    rows: usize,
    parts: Vec<Part>,
) -> Result<ConicSolution, ConicError> {
    let solved: Vec<(Part, ConicSolution)> = parts
        .into_par_iter()
        .map(|mut part| {
            let socp = std::mem::replace(&mut part.socp, Socp::new(0));
            let p = std::mem::take(&mut part.p);
            inner.solve(p, socp).map(|sol| (part, sol))
        })
        .collect::<Result<_, _>>()?;
    let rank = |s: ConicStatus| match s {
        ConicStatus::Solved => 0,
        ConicStatus::Stopped => 1,
        ConicStatus::Failed => 2,
    };
    let mut out = ConicSolution {
        status: ConicStatus::Solved,
        detail: "Solved",
        x: vec![0.0; n],
        z: vec![0.0; rows],
        objective: 0.0,
        primal_residual: 0.0,
        iterations: 0,
        split_dual: 0.0,
    };
    for (part, sol) in &solved {
        if rank(sol.status) > rank(out.status) {
            (out.status, out.detail) = (sol.status, sol.detail);
        }
        out.objective += sol.objective;
        out.primal_residual = out.primal_residual.max(sol.primal_residual);
        out.iterations = out.iterations.max(sol.iterations);
        for (&c, &v) in part.columns.iter().zip(&sol.x) {
            out.x[c] += v;
        }
        for (r, &z) in part.rows.iter().zip(&sol.z) {
            if let Some(r) = *r {
                if z.abs() > out.z[r].abs() {
                    out.z[r] = z;
                }
            }
        }
        out.split_dual += part
            .split_rows
            .iter()
            .map(|&(r, norm)| sol.z[r].abs() * norm)
            .sum::<f64>();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::socp::{Affine, ClarabelSolver};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// A random program over `blocks` blocks of `per_block` columns: a strictly convex
    /// diagonal `P` per block, a random `q`, box rows on every column, orthant rows and cones
    /// over one to three blocks (about a third coupled), and slacks like the refinement's
    /// (cost, `σ ≥ 0`, some bounded), with constants that `v = 0` meets, some of them tightly.
    fn random_program(
        rng: &mut StdRng,
        blocks: usize,
        per_block: usize,
    ) -> (Quadratic, Socp, Vec<u32>) {
        let nv = blocks * per_block;
        let block_of: Vec<u32> = (0..nv).map(|c| (c / per_block) as u32).collect();
        let mut socp = Socp::new(nv);
        for q in socp.q.iter_mut() {
            *q = rng.random_range(-1.0..1.0);
        }
        let mut p = Quadratic {
            n: nv,
            ..Default::default()
        };
        for c in 0..nv {
            p.i.push(c);
            p.j.push(c);
            p.v.push(rng.random_range(0.1..2.0));
            for sign in [1.0, -1.0] {
                socp.nonpositive(&Affine {
                    terms: vec![(c, sign)],
                    constant: -1.0,
                });
            }
        }
        let shape = (blocks, per_block);
        for _ in 0..3 * blocks {
            random_orthant_row(rng, shape, &mut socp);
        }
        for _ in 0..2 * blocks {
            random_cone(rng, shape, &mut socp);
        }
        p.n = socp.n;
        (p, socp, block_of)
    }

    /// Random terms over one block, or (a third of the time) over two or three.
    fn random_terms(rng: &mut StdRng, (blocks, per_block): (usize, usize)) -> Vec<(usize, f64)> {
        let k = if blocks >= 2 && rng.random_bool(0.35) {
            rng.random_range(2..=blocks.min(3))
        } else {
            1
        };
        let first = rng.random_range(0..blocks);
        let mut terms = Vec::new();
        for b in 0..k {
            let block = (first + b) % blocks;
            for _ in 0..rng.random_range(1..=3) {
                let c = block * per_block + rng.random_range(0..per_block);
                terms.push((c, rng.random_range(-1.0..1.0)));
            }
        }
        terms
    }

    /// An orthant row that `v = 0` meets, tightly or not, some with a bounded slack (its row
    /// `σ ≤ 0.2`, local, and `σ ≥ 0`) like the refinement's.
    fn random_orthant_row(rng: &mut StdRng, shape: (usize, usize), socp: &mut Socp) {
        let mut terms = random_terms(rng, shape);
        let constant = if rng.random_bool(0.3) {
            0.0
        } else {
            -rng.random_range(0.0..0.5)
        };
        if !rng.random_bool(0.3) {
            socp.nonpositive(&Affine { terms, constant });
            return;
        }
        let sigma = socp.slack(rng.random_range(5.0..20.0));
        terms.push((sigma, -1.0));
        socp.nonpositive(&Affine {
            terms,
            constant: constant + 0.2,
        });
        socp.nonpositive_local(&Affine {
            terms: vec![(sigma, 1.0)],
            constant: -0.2,
        });
        socp.nonpositive(&Affine {
            terms: vec![(sigma, -1.0)],
            constant: 0.0,
        });
    }

    /// A cone `|e| ≤ t` that `v = 0` meets, tightly or not.
    fn random_cone(rng: &mut StdRng, shape: (usize, usize), socp: &mut Socp) {
        let es: Vec<Affine> = (0..rng.random_range(1..=3))
            .map(|_| Affine {
                terms: random_terms(rng, shape),
                constant: rng.random_range(-0.3..0.3),
            })
            .collect();
        let norm = es
            .iter()
            .map(|e| e.constant * e.constant)
            .sum::<f64>()
            .sqrt();
        let room = if rng.random_bool(0.3) {
            0.0
        } else {
            rng.random_range(0.0..0.5)
        };
        let t = Affine {
            terms: Vec::new(),
            constant: norm + room,
        };
        socp.cone(&t, &es);
    }

    fn objective_at(p: &Quadratic, socp: &Socp, x: &[f64]) -> f64 {
        let quad: f64 = (0..p.i.len())
            .map(|k| 0.5 * p.v[k] * x[p.i[k]] * x[p.j[k]])
            .sum();
        quad + socp.q.iter().zip(x).map(|(q, v)| q * v).sum::<f64>()
    }

    /// On 300 random programs the merged split solution meets the whole program's rows, its
    /// objective is the blocks' sum and no lower than the whole program's optimum (an inner
    /// approximation), and where the split rows carry no multiplier it is the whole optimum.
    /// Programs without a coupled unit split into independent blocks with the whole solution.
    #[test]
    fn the_split_solution_meets_the_whole_program_and_is_its_optimum_when_its_split_rows_are_free()
    {
        let mut rng = StdRng::seed_from_u64(2026);
        let (mut exact, mut inexact) = (0, 0);
        for case in 0..300 {
            let blocks = rng.random_range(1..=5);
            let per_block = rng.random_range(2..=6);
            let (p, socp, block_of) = random_program(&mut rng, blocks, per_block);
            let whole = ClarabelSolver.solve(p.clone(), socp.clone()).unwrap();
            assert_eq!(whole.status, ConicStatus::Solved, "case {case}: whole");
            let parts = split_program(&p, &socp, &block_of).unwrap();
            assert_eq!(parts.len(), blocks);
            let split = solve_split(&ClarabelSolver, socp.n, socp.rows, parts).unwrap();
            assert_eq!(split.status, ConicStatus::Solved, "case {case}: split");
            let violation = socp.violation(&split.x);
            assert!(
                violation <= 1e-7,
                "case {case}: the merged point breaks a row by {violation:.2e}"
            );
            let value = objective_at(&p, &socp, &split.x);
            let tol = 1e-6 * (1.0 + whole.objective.abs());
            assert!(
                (value - split.objective).abs() <= tol,
                "case {case}: objective {value} against the blocks' {}",
                split.objective
            );
            assert!(
                value >= whole.objective - tol,
                "case {case}: split {value} below the optimum {}",
                whole.objective
            );
            if split.split_dual <= 1e-7 {
                assert!(
                    (value - whole.objective).abs() <= tol,
                    "case {case}: free split rows, but {value} against {}",
                    whole.objective
                );
                exact += 1;
            } else {
                inexact += 1;
            }
        }
        // both cases are exercised
        assert!(
            exact >= 30 && inexact >= 30,
            "{exact} exact, {inexact} inexact"
        );
    }

    /// A quadratic term across two blocks cannot be split, nor a slack shared by rows of
    /// different blocks.
    #[test]
    fn coupled_curvature_and_shared_slacks_are_not_separable() {
        let block_of = [0, 0, 1, 1];
        let mut socp = Socp::new(4);
        socp.nonpositive(&Affine {
            terms: vec![(0, 1.0), (2, 1.0)],
            constant: -1.0,
        });
        let coupled = Quadratic {
            n: 4,
            i: vec![0],
            j: vec![2],
            v: vec![1.0],
        };
        assert_eq!(
            split_program(&coupled, &socp, &block_of).unwrap_err(),
            NotSeparable::CoupledObjective
        );
        let sigma = socp.slack(1.0);
        socp.nonpositive(&Affine {
            terms: vec![(0, 1.0), (sigma, -1.0)],
            constant: 0.0,
        });
        socp.nonpositive(&Affine {
            terms: vec![(2, 1.0), (sigma, -1.0)],
            constant: 0.0,
        });
        let diagonal = Quadratic {
            n: 4,
            i: vec![0, 1, 2, 3],
            j: vec![0, 1, 2, 3],
            v: vec![1.0; 4],
        };
        assert_eq!(
            split_program(&diagonal, &socp, &block_of).unwrap_err(),
            NotSeparable::SharedSlack
        );
    }

    /// A slack in no row with step columns, or a step column in no block, cannot be split;
    /// a row without columns goes to the first block present, so a constant that no point
    /// meets makes the split as infeasible as the whole program.
    #[test]
    fn loose_slacks_unassigned_columns_and_constant_rows() {
        let diagonal = Quadratic {
            n: 5,
            i: vec![0, 1, 2, 3],
            j: vec![0, 1, 2, 3],
            v: vec![1.0; 4],
        };
        let mut socp = Socp::new(4);
        for c in 0..4 {
            socp.nonpositive(&Affine {
                terms: vec![(c, 1.0)],
                constant: -1.0,
            });
        }
        let mut loose = socp.clone();
        let sigma = loose.slack(1.0);
        loose.nonpositive(&Affine {
            terms: vec![(sigma, -1.0)],
            constant: 0.0,
        });
        let blocks = [1, 1, 2, 2];
        assert_eq!(
            split_program(&diagonal, &loose, &blocks).unwrap_err(),
            NotSeparable::LooseSlack
        );
        let p4 = Quadratic {
            n: 4,
            ..diagonal.clone()
        };
        assert_eq!(
            split_program(&p4, &socp, &[1, 1, NO_BLOCK, 2]).unwrap_err(),
            NotSeparable::UnassignedColumn
        );
        // 0 ≤ −1: no point meets it
        socp.nonpositive(&Affine {
            terms: Vec::new(),
            constant: 1.0,
        });
        let whole = ClarabelSolver.solve(p4.clone(), socp.clone()).unwrap();
        let parts = split_program(&p4, &socp, &blocks).unwrap();
        assert_eq!(parts.len(), 2);
        assert_eq!(
            parts[0].socp.rows, 3,
            "the constant row is the first block's"
        );
        let split = solve_split(&ClarabelSolver, 4, socp.rows, parts).unwrap();
        assert_eq!(whole.status, ConicStatus::Failed);
        assert_eq!(split.status, ConicStatus::Failed);
    }

    /// Two agents' co-observation `|x_i − x_j| ≤ R` splits into balls of radius `R/2` about
    /// their midpoint: pulled apart, each stops on its ball.
    #[test]
    fn a_co_observation_splits_into_balls_about_the_midpoint() {
        // x_i = (0, 0) + v[0..2], x_j = (1, 0) + v[2..4], R = 2; both pulled outwards along x
        let mut socp = Socp::new(4);
        socp.q = vec![1.0, 0.0, -1.0, 0.0];
        let t = Affine {
            terms: Vec::new(),
            constant: 2.0,
        };
        let es = [
            Affine {
                terms: vec![(0, 1.0), (2, -1.0)],
                constant: -1.0,
            },
            Affine {
                terms: vec![(1, 1.0), (3, -1.0)],
                constant: 0.0,
            },
        ];
        socp.cone(&t, &es);
        let p = Quadratic {
            n: 4,
            i: vec![0, 1, 2, 3],
            j: vec![0, 1, 2, 3],
            v: vec![1e-3; 4],
        };
        let parts = split_program(&p, &socp, &[0, 0, 1, 1]).unwrap();
        let sol = solve_split(&ClarabelSolver, 4, socp.rows, parts).unwrap();
        // the midpoint is (0.5, 0): x_i reaches (−0.5, 0), x_j (1.5, 0)
        assert!(
            (sol.x[0] + 0.5).abs() < 1e-6 && (sol.x[2] - 0.5).abs() < 1e-6,
            "{:?}",
            sol.x
        );
        assert!(sol.split_dual > 0.1);
    }
}
