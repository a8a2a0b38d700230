//! The planner's grid: square cells over the workspace, a tick per move.

use super::ScheduleError;
use crate::geometry::Vec3;
use crate::scenario::{Boundary, Scenario};

/// Square cells of edge `cell`; agents move to a 4-neighbour or wait once per tick of `tick`
/// seconds (`steps_per_tick` optimizer steps).
///
/// Default cell (no `[grid] cell`): the largest multiple `m` of `vmax dt` not above the
/// observation radius, with `m` dividing `steps` — a grid move at full speed takes one tick, and
/// two agents in 4-adjacent cells (centres `cell` apart) see each other. With `[grid] cell` the
/// tick is the smallest multiple of `dt` (dividing `steps`) in which `cell` can be covered at the
/// slowest agent's speed.
///
/// A cell is free when its centre is inside the boundary and outside every obstacle by the
/// security margin; a move between two free 4-neighbours is allowed when the straight segment
/// between their centres does not enter an obstacle.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The lower-left corner of the grid.
    pub origin: Vec3,
    /// The cell edge, metres.
    pub cell: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Whether each cell is free (row-major, `y · nx + x`).
    pub free: Vec<bool>,
    /// The tick (one move per tick), seconds.
    pub tick: f64,
    /// Optimizer steps per tick.
    pub steps_per_tick: usize,
    /// Ticks in the horizon (`steps / steps_per_tick`).
    pub ticks: usize,
    /// Allowed moves from each cell (free 4-neighbours whose connecting segment is clear).
    adjacency: Vec<Vec<usize>>,
}

impl Grid {
    /// The grid of a 2-D scenario (its `[grid]` settings, or the default cell).
    pub fn new(s: &Scenario) -> Result<Self, ScheduleError> {
        if s.dim != 2 {
            return Err(ScheduleError::NotPlanar);
        }
        let vmin = s
            .agents
            .iter()
            .map(|a| a.vmax)
            .fold(f64::INFINITY, f64::min);
        let step_len = vmin * s.dt;
        // a tick is at most the whole horizon (a huge observation radius asked for more)
        let divisors = |limit: usize| {
            (1..=limit.clamp(1, s.steps.max(1)))
                .rev()
                .find(|m| s.steps % m == 0)
                .unwrap_or(1)
        };
        let (cell, m) = match s.grid.cell {
            None => {
                let m = divisors(((s.observation_radius / step_len) + 1e-9).floor() as usize);
                (step_len * m as f64, m)
            }
            Some(c) => {
                let need = ((c / step_len) - 1e-9).ceil().max(1.0) as usize;
                let m = (need..=s.steps)
                    .find(|m| s.steps % m == 0)
                    .unwrap_or(s.steps);
                (c, m)
            }
        };
        let (lo, hi) = s.boundary.bounding_box();
        // counted in floating point: a tiny cell must not overflow the product
        let nx_f = (((hi.x - lo.x) / cell) - 1e-9).ceil().max(1.0);
        let ny_f = (((hi.y - lo.y) / cell) - 1e-9).ceil().max(1.0);
        if !(nx_f * ny_f <= 200_000.0) {
            return Err(ScheduleError::TooManyCells {
                nx: nx_f,
                ny: ny_f,
                cell,
            });
        }
        let (nx, ny) = (nx_f as usize, ny_f as usize);
        let mut g = Grid {
            origin: lo,
            cell,
            nx,
            ny,
            free: vec![false; nx * ny],
            tick: m as f64 * s.dt,
            steps_per_tick: m,
            ticks: s.steps / m,
            adjacency: Vec::new(),
        };
        g.mark_free_cells(s);
        g.adjacency = g.allowed_moves(s);
        Ok(g)
    }

    /// A cell is free when its centre is inside the boundary and outside every obstacle by the
    /// security margin.
    fn mark_free_cells(&mut self, s: &Scenario) {
        for i in 0..self.len() {
            let c = self.centre(i);
            let inside = match &s.boundary {
                Boundary::Polygon(p) => p.contains(&c),
                Boundary::Box { .. } => s.boundary.contains(&c),
            };
            self.free[i] = inside
                && s.obstacles
                    .iter()
                    .all(|o| o.zone.signed_distance(&c) > s.security.margin);
        }
    }

    /// The allowed moves from each cell: free 4-neighbours whose connecting segment does not
    /// enter an obstacle.
    fn allowed_moves(&self, s: &Scenario) -> Vec<Vec<usize>> {
        let polys: Vec<&crate::geometry::ConvexPolygon> = s
            .obstacles
            .iter()
            .filter_map(|o| match &o.zone {
                crate::geometry::Zone::Polygon(p) => Some(p),
                _ => None,
            })
            .collect();
        (0..self.len())
            .map(|i| {
                if !self.free[i] {
                    return Vec::new();
                }
                self.grid_neighbours(i)
                    .into_iter()
                    .filter(|&j| {
                        self.free[j]
                            && !polys.iter().any(|p| {
                                crate::geometry::visibility::segment_enters_interior(
                                    p,
                                    &self.centre(i),
                                    &self.centre(j),
                                )
                            })
                    })
                    .collect()
            })
            .collect()
    }

    /// The number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The centre of cell `i`.
    pub fn centre(&self, i: usize) -> Vec3 {
        let (ix, iy) = (i % self.nx, i / self.nx);
        Vec3::new(
            self.origin.x + (ix as f64 + 0.5) * self.cell,
            self.origin.y + (iy as f64 + 0.5) * self.cell,
            0.0,
        )
    }

    /// The cell containing `p` (clamped to the grid).
    pub fn cell_of(&self, p: &Vec3) -> usize {
        let ix = (((p.x - self.origin.x) / self.cell).floor().max(0.0) as usize).min(self.nx - 1);
        let iy = (((p.y - self.origin.y) / self.cell).floor().max(0.0) as usize).min(self.ny - 1);
        iy * self.nx + ix
    }

    /// The cells an agent in `i` may move to in one tick (besides waiting).
    pub fn neighbours(&self, i: usize) -> &[usize] {
        &self.adjacency[i]
    }

    /// The 4-neighbours of a cell inside the grid.
    fn grid_neighbours(&self, i: usize) -> Vec<usize> {
        let (ix, iy) = (i % self.nx, i / self.nx);
        let mut out = Vec::with_capacity(4);
        if ix > 0 {
            out.push(i - 1);
        }
        if ix + 1 < self.nx {
            out.push(i + 1);
        }
        if iy > 0 {
            out.push(i - self.nx);
        }
        if iy + 1 < self.ny {
            out.push(i + self.nx);
        }
        out
    }

    /// Moves from `from` to every free cell (breadth-first; `usize::MAX` when unreachable).
    pub fn distances(&self, from: usize) -> Vec<usize> {
        let mut d = vec![usize::MAX; self.len()];
        if !self.free[from] {
            return d;
        }
        d[from] = 0;
        let mut queue = std::collections::VecDeque::from([from]);
        while let Some(u) = queue.pop_front() {
            for &v in self.neighbours(u) {
                if d[v] == usize::MAX {
                    d[v] = d[u] + 1;
                    queue.push_back(v);
                }
            }
        }
        d
    }
}
