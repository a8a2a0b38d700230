//! The `exploration` objective: field uncertainty after a Kalman filter per cell (docs/objective.md).
//!
//! The workspace's bounding box (its `x, y` extent) is cut into square cells of edge `cell`; the
//! cells whose centre is inside the boundary and outside every obstacle carry an unknown scalar
//! field value (for 3-D scenarios the field lies on the plane `z = [objective] altitude`, the
//! world's bottom by default). Each cell has
//! an independent scalar Kalman filter with prior variance `P0`. At every step `j` (time `j dt`)
//! the variance is predicted, `P⁻ = P_{j−1} + q dt` (process noise `q` per second; not before
//! step 0), then every agent `i` measures every cell `c` within the cut-off radius `r_c` with
//! information (inverse noise variance)
//!
//! `w(d) = τ(d) / (σ0² + g d²)`, `τ(d) = (1 − d²/r_c²)²` for `d < r_c`, else 0,
//!
//! `d = |x_ij − c|`: noise grows with distance (`σ0²` = `noise_floor`, `g` = `noise_growth`) and
//! the taper `τ` makes the information vanish smoothly at the cut-off. In information form
//! `1/P_j = 1/P⁻ + Σ_i w(d_ijc)`. The objective is the A-optimal criterion, the total posterior
//! variance at the horizon, as an area: `Φ = (A_cell / P0) Σ_c P_c(T)` (m²: the area still
//! "unknown").
//!
//! Gradient by back-propagation through the recursion: `λ_T = ∂P_T/∂I_T = −P_T²`,
//! `λ_{j−1} = λ_j P_{j−1}² / (P_{j−1} + q dt)²`, and `∂Φ/∂x_ij = (A_cell/P0) Σ_c λ_j w'(d) (x_ij − c)/d`,
//! `w'(d) = τ'(d)/(σ0² + g d²) − 2 g d τ(d)/(σ0² + g d²)²`, `τ'(d) = −4 d (1 − d²/r_c²)/r_c²`.
//! The cost is proportional to agents × steps × cells within `r_c`, not to all cells.

use super::Objective;
use crate::geometry::Vec3;
use crate::scenario::{Boundary, Scenario};

/// The `exploration` objective (see the module doc).
pub struct FieldUncertainty {
    cells: Vec<Vec3>,
    /// Grid lookup: cell index (or usize::MAX) for each grid square.
    grid: Vec<usize>,
    nx: usize,
    ny: usize,
    origin: Vec3,
    cell: f64,
    prior: f64,
    q_dt: f64,
    noise_floor: f64,
    noise_growth: f64,
    cutoff: f64,
    n_agents: usize,
    steps: usize,
    scale: f64,
    /// The per-call buffers, kept between calls (allocated on the first call).
    scratch: std::sync::Mutex<Scratch>,
}

/// `w` (information per cell, and per step with process noise), `λ` (the adjoint) and `P`
/// (one cell's variance per step).
#[derive(Default)]
struct Scratch {
    w: Vec<f64>,
    lambda: Vec<f64>,
    p: Vec<f64>,
    /// The first pass's `(cell, dw/d(d) / d)` of every point near a cell, in point order, and
    /// where each point's entries end: the second pass (the gradient) reads them back instead
    /// of searching the cells again.
    near: Vec<(u32, f64)>,
    ends: Vec<usize>,
}

/// Clears `v` to `len` zeros without giving back its memory.
fn zeroed(v: &mut Vec<f64>, len: usize) -> &mut Vec<f64> {
    v.clear();
    v.resize(len, 0.0);
    v
}

/// `v` with `len` entries of any value (the caller writes every one before reading it).
fn sized(v: &mut Vec<f64>, len: usize) -> &mut Vec<f64> {
    v.resize(len, 0.0);
    v
}

impl FieldUncertainty {
    /// The field's cells and the model's parameters from the scenario.
    pub fn new(s: &Scenario) -> Self {
        let o = &s.objective;
        let (lo, hi) = s.boundary.bounding_box();
        let nx = (((hi.x - lo.x) / o.cell).ceil() as usize).max(1);
        let ny = (((hi.y - lo.y) / o.cell).ceil() as usize).max(1);
        let mut cells = Vec::new();
        let mut grid = vec![usize::MAX; nx * ny];
        for iy in 0..ny {
            for ix in 0..nx {
                let c = Vec3::new(
                    lo.x + (ix as f64 + 0.5) * o.cell,
                    lo.y + (iy as f64 + 0.5) * o.cell,
                    o.altitude,
                );
                let inside = match &s.boundary {
                    Boundary::Polygon(p) => p.contains(&c),
                    Boundary::Box { .. } => true,
                };
                if inside && !s.obstacles.iter().any(|z| z.zone.contains(&c)) {
                    grid[iy * nx + ix] = cells.len();
                    cells.push(c);
                }
            }
        }
        Self {
            cells,
            grid,
            nx,
            ny,
            origin: lo,
            cell: o.cell,
            prior: o.prior_variance,
            q_dt: o.process_noise * s.dt,
            noise_floor: o.noise_floor,
            noise_growth: o.noise_growth,
            cutoff: o.cutoff,
            n_agents: s.agents.len(),
            steps: s.steps,
            scale: o.cell * o.cell / o.prior_variance,
            scratch: Default::default(),
        }
    }

    /// The number of field cells (inside the boundary, outside obstacles).
    pub fn n_cells(&self) -> usize {
        self.cells.len()
    }

    /// The cells within the cut-off of `p`, with `(index, d, w, w')`. One division per cell
    /// (`1/den`; `1/r_c²` once per call): the four divisions it took were most of the
    /// objective's cost in the paper scenario's ADMM.
    fn near(&self, p: &Vec3, mut f: impl FnMut(usize, Vec3, f64, f64)) {
        let r = self.cutoff;
        let inv_r2 = 1.0 / (r * r);
        let ix0 = (((p.x - r - self.origin.x) / self.cell).floor().max(0.0)) as usize;
        let iy0 = (((p.y - r - self.origin.y) / self.cell).floor().max(0.0)) as usize;
        let ix1 = ((((p.x + r - self.origin.x) / self.cell).ceil()).max(0.0) as usize).min(self.nx);
        let iy1 = ((((p.y + r - self.origin.y) / self.cell).ceil()).max(0.0) as usize).min(self.ny);
        if ix0 >= ix1 {
            return;
        }
        let r2 = r * r;
        for iy in iy0..iy1 {
            // a row whose centres are a cut-off away in y has no cell within it (the squared
            // distance is at least its y term; the centre's y as `new` computes it)
            let dy = p.y - (self.origin.y + (iy as f64 + 0.5) * self.cell);
            if dy * dy >= r2 {
                continue;
            }
            for &c in &self.grid[iy * self.nx..][ix0..ix1] {
                if c == usize::MAX {
                    continue;
                }
                let diff = p - self.cells[c];
                let d2 = diff.norm_squared();
                if d2 >= r2 {
                    continue;
                }
                let t = 1.0 - d2 * inv_r2;
                let tau = t * t;
                let inv_den = 1.0 / (self.noise_floor + self.noise_growth * d2);
                let w = tau * inv_den;
                // dw/d(d) / d, so that ∇_p w = (dw/dd / d) (p − c)
                let dtau_over_d = -4.0 * t * inv_r2;
                let dw_over_d = (dtau_over_d - 2.0 * self.noise_growth * w) * inv_den;
                f(c, diff, w, dw_over_d);
            }
        }
    }
}

impl FieldUncertainty {
    /// [`Objective::value_gradient`] without process noise: `P_T = 1/(1/P0 + Σ_j W_j)` and
    /// `λ_j = −P_T²` for every step, so one accumulator per cell suffices.
    fn without_process_noise(
        &self,
        points: &[Vec3],
        gradient: &mut [Vec3],
        scratch: &mut Scratch,
    ) -> f64 {
        let n_points = self.n_agents * (self.steps + 1);
        let Scratch { w, near, ends, .. } = scratch;
        let w = zeroed(w, self.cells.len());
        for p in points.iter().take(n_points) {
            self.near(p, |c, _, wv, dw| {
                w[c] += wv;
                near.push((c as u32, dw));
            });
            ends.push(near.len());
        }
        let mut total = 0.0;
        for wc in w.iter_mut() {
            let p = 1.0 / (1.0 / self.prior + *wc);
            total += p;
            *wc = -p * p; // λ_c
        }
        let mut start = 0;
        for (k, p) in points.iter().take(n_points).enumerate() {
            let mut g = Vec3::zeros();
            for &(c, dw) in &near[start..ends[k]] {
                let c = c as usize;
                g += w[c] * dw * (p - self.cells[c]);
            }
            start = ends[k];
            gradient[k] = self.scale * g;
        }
        self.scale * total
    }

    /// [`Objective::value_gradient`] with process noise: the information per cell and step,
    /// the filter's forward recursion and its adjoint per cell, then the gradient per point.
    fn with_process_noise(
        &self,
        points: &[Vec3],
        gradient: &mut [Vec3],
        scratch: &mut Scratch,
    ) -> f64 {
        let n = self.steps + 1;
        let nc = self.cells.len();
        let Scratch {
            w,
            lambda,
            p,
            near,
            ends,
        } = scratch;
        // information gathered per cell and step
        let w = zeroed(w, nc * n);
        for a in 0..self.n_agents {
            for j in 0..n {
                self.near(&points[a * n + j], |c, _, wv, dw| {
                    w[c * n + j] += wv;
                    near.push((c as u32, dw));
                });
                ends.push(near.len());
            }
        }
        let lambda = sized(lambda, nc * n);
        let total = self.filter_and_adjoint(w, lambda, sized(p, n));
        let mut start = 0;
        for a in 0..self.n_agents {
            for j in 0..n {
                let k = a * n + j;
                let mut g = Vec3::zeros();
                for &(c, dw) in &near[start..ends[k]] {
                    let c = c as usize;
                    g += lambda[c * n + j] * dw * (points[k] - self.cells[c]);
                }
                start = ends[k];
                gradient[k] = self.scale * g;
            }
        }
        self.scale * total
    }

    /// Every cell's forward recursion from the information `w` (cell-major, a step each),
    /// then the adjoint `λ_j = ∂P_T/∂W_j` into `lambda`, written only where `W_j > 0` (the
    /// gradient visits exactly the cells a point informs); `p` is one cell's variances. Returns
    /// `Σ_c P_c(T)`.
    ///
    /// With `pred_j = P_{j−1} + q`: `λ_{j−1} = λ_j (P_{j−1}/pred_j)²`. Where `W_j = 0`,
    /// `P_j = pred_j`, so `μ_j = λ_j / P_j²` stays constant across the step; where `W_j > 0`,
    /// `μ_{j−1} = μ_j (P_j/pred_j)²`. Both passes divide only at the steps with information.
    fn filter_and_adjoint(&self, w: &[f64], lambda: &mut [f64], p: &mut [f64]) -> f64 {
        let n = self.steps + 1;
        let mut total = 0.0;
        for c in 0..self.cells.len() {
            let wc = &w[c * n..(c + 1) * n];
            let mut prev = self.prior;
            for j in 0..n {
                let pred = if j == 0 { prev } else { prev + self.q_dt };
                p[j] = if wc[j] == 0.0 {
                    pred
                } else {
                    1.0 / (1.0 / pred + wc[j])
                };
                prev = p[j];
            }
            total += p[n - 1];
            let mut mu = -1.0; // μ_{n−1} = λ_{n−1} / P_{n−1}² with λ_{n−1} = −P_{n−1}²
            for j in (0..n).rev() {
                if wc[j] == 0.0 {
                    continue;
                }
                lambda[c * n + j] = mu * p[j] * p[j];
                if j > 0 {
                    let ratio = p[j] / (p[j - 1] + self.q_dt);
                    mu *= ratio * ratio;
                }
            }
        }
        total
    }
}

impl Objective for FieldUncertainty {
    fn value_gradient(&self, points: &[Vec3], gradient: &mut [Vec3]) -> f64 {
        gradient.iter_mut().for_each(|g| *g = Vec3::zeros());
        let mut guard = self.scratch.lock().unwrap_or_else(|e| e.into_inner());
        let scratch = &mut *guard;
        scratch.near.clear();
        scratch.ends.clear();
        if self.q_dt == 0.0 {
            self.without_process_noise(points, gradient, scratch)
        } else {
            self.with_process_noise(points, gradient, scratch)
        }
    }
}
