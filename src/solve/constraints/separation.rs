//! `[motion] separation`: two agents at least `d` apart at a step (ADMM: their difference
//! outside the ball of radius `d`), along each segment (the refinement: one halfspace of the
//! relative segment per pair and step), and the exact violation: `d` less the relative
//! segment's distance to the origin.

use super::{Constraint, ConstraintMap, ConstraintSet, PointRef};
use crate::geometry::{polygon::closest_on_segment, Vec3};
use crate::solve::problem::Problem;
use crate::solve::socp::{
    linearization::{Forced, Linearization},
    Socp,
};

/// `D = x_{a,j} − x_{b,j}` (3 rows; the third is 0 in 2-D): the relative position of two agents
/// at one step.
pub struct AgentDifference {
    /// The points `x_{a,j}`, `x_{b,j}`.
    pub points: [PointRef; 2],
}

impl ConstraintMap for AgentDifference {
    fn points(&self) -> &[PointRef] {
        &self.points
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        let d = pts[0] - pts[1];
        let cols = 2 * dim;
        jac.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..3 {
            value[k] = if k < dim { d[k] } else { 0.0 };
            if k < dim {
                jac[k * cols + k] = 1.0;
                jac[k * cols + dim + k] = -1.0;
            }
        }
    }
}

/// ζ = `{v : |v| ≥ r}`, the outside of the open ball of radius `r` about the origin (nonconvex).
///
/// Projection: `Π(v) = v` when `|v| ≥ r`, else `r v / |v|`, the nearest point of the sphere.
/// Degenerate: at `v = 0` every point of the sphere is nearest; the projection takes `r u`
/// with `u` the last direction it saw (initially the agents' relative direction at the
/// initial guess, or the x axis when they coincide), so it is deterministic and stays in the
/// plane in 2-D.
#[derive(Clone, Debug)]
pub struct OutsideBall {
    /// The radius projected onto (the separation, slightly tightened).
    pub radius: f64,
    /// The radius the violation is measured against (the separation).
    pub exact: f64,
    direction: Vec3,
}

impl OutsideBall {
    /// The set for radius `radius` (violation against `exact ≤ radius`), its fallback direction
    /// that of `at` (any nonzero vector; the x axis when zero).
    pub fn new(radius: f64, exact: f64, at: &Vec3) -> Self {
        let n = at.norm();
        Self {
            radius,
            exact,
            direction: if n > 0.0 { at / n } else { Vec3::x() },
        }
    }
}

/// The nearest point of `{v : |v| ≥ r}` to `v` (see [`OutsideBall`]; `fallback` a unit vector
/// used at `v = 0`).
pub fn project_outside_ball(v: &Vec3, r: f64, fallback: &Vec3) -> Vec3 {
    let n = v.norm();
    if n >= r {
        *v
    } else if n == 0.0 {
        fallback * r
    } else {
        v * (r / n)
    }
}

impl ConstraintSet for OutsideBall {
    fn project(&mut self, v: &mut [f64]) {
        let p = Vec3::new(v[0], v[1], v[2]);
        let n = p.norm();
        if n > 0.0 {
            self.direction = p / n;
        }
        let q = project_outside_ball(&p, self.radius, &self.direction);
        v.copy_from_slice(q.as_slice());
    }
    fn violation(&self, v: &[f64]) -> f64 {
        (self.exact - Vec3::new(v[0], v[1], v[2]).norm()).max(0.0)
    }
    fn is_convex(&self) -> bool {
        false
    }
}

/// Agents `points[0].agent` and `points[1].agent` at least `separation` apart at their step
/// (projected onto `1.001 ×` that, so a converged plan passes the exact check), the fallback
/// direction that of `at` (their relative position at the initial guess).
pub fn separation(points: [PointRef; 2], separation: f64, at: &Vec3, label: String) -> Constraint {
    Constraint::new(
        AgentDifference { points },
        OutsideBall::new(separation * 1.001, separation, at),
        label,
    )
}

/// A separation constraint of ADMM: the step and the two agents (`first < second`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct SeparationKey {
    pub step: usize,
    pub first: usize,
    pub second: usize,
}

/// ADMM's constraint of `key` (the fallback direction their relative position at `positions`).
pub(crate) fn admm_constraint(
    problem: &Problem,
    key: SeparationKey,
    positions: &[Vec3],
) -> Constraint {
    let s = problem.scenario;
    let n = s.steps + 1;
    let at = positions[key.first * n + key.step] - positions[key.second * n + key.step];
    let point = |agent| PointRef {
        agent,
        step: key.step,
    };
    separation(
        [point(key.first), point(key.second)],
        s.separation,
        &at,
        format!(
            "separation {} {} step {}",
            s.agents[key.first].name, s.agents[key.second].name, key.step
        ),
    )
}

/// The relative segment of agents `a`, `b` over step `j..j+1` at `x⁰`, its distance to the
/// origin, and the unit normal of the halfspace `nᵀ(x_a − x_b) ≥ d` its row keeps (towards
/// the segment's closest point; along the segment's normal when that is the origin).
fn normal(lin: &Linearization, a: usize, b: usize, j: usize) -> (f64, Vec3) {
    let n = lin.s().steps + 1;
    let p = lin.x0[a * n + j] - lin.x0[b * n + j];
    let q = lin.x0[a * n + j + 1] - lin.x0[b * n + j + 1];
    let d = q - p;
    let c = closest_on_segment(&Vec3::zeros(), &p, &q);
    let dist = c.norm();
    // through the origin: a horizontal normal of the segment (the x axis when it is
    // vertical or a point)
    let across = Vec3::new(-d.y, d.x, 0.0);
    let normal = if dist > 1e-12 {
        c / dist
    } else if across.norm() > 1e-12 {
        across.normalize()
    } else {
        Vec3::x()
    };
    (dist, normal)
}

/// Whether the separation row of agents `a < b` over step `j..j+1` is written (see
/// [`Linearization::row_status`]; each agent moves at most [`Linearization::reach`], so their
/// distance by at most twice that).
fn row(lin: &Linearization, a: usize, b: usize, j: usize) -> Option<bool> {
    let (dist, _) = normal(lin, a, b, j);
    let forced = lin.forced.separations.contains(&(a, b, j));
    let near = lin.near_of(a).max(lin.near_of(b));
    lin.row_status(dist - lin.s().separation, 2.0, forced, near)
}

/// `[motion] separation`: one halfspace per pair and segment, `nᵀ(x_a − x_b) ≥ d − σ` at both
/// ends (the whole relative segment then clears the ball of radius `d`).
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp) {
    let s = lin.s();
    if s.separation <= 0.0 {
        return;
    }
    for b in 0..s.agents.len() {
        for a in 0..b {
            for j in 0..s.steps {
                if row(lin, a, b, j) != Some(true) {
                    continue;
                }
                let (_, normal) = normal(lin, a, b, j);
                let slack = socp.slack(lin.slack_weight);
                for step in [j, j + 1] {
                    let (p, q) = (PointRef { agent: a, step }, PointRef { agent: b, step });
                    if !lin.free(p) && !lin.free(q) {
                        continue;
                    }
                    // d − nᵀx_a + nᵀx_b − σ ≤ 0
                    let mut e = lin.dot(&(-normal), p);
                    let eb = lin.dot(&normal, q);
                    e.constant += eb.constant + s.separation;
                    e.terms.extend(eb.terms);
                    e.terms.push((slack, -1.0));
                    socp.nonpositive_local(&e);
                }
            }
        }
    }
}

/// The left-out rows that `trial` breaks (the halfspace chosen at `x⁰`).
pub(crate) fn broken_rows(lin: &Linearization, trial: &[Vec3], out: &mut Forced) {
    let (s, n) = (lin.s(), lin.s().steps + 1);
    if s.separation <= 0.0 {
        return;
    }
    for b in 0..s.agents.len() {
        for a in 0..b {
            for j in 0..s.steps {
                if row(lin, a, b, j) != Some(false) {
                    continue;
                }
                let (_, normal) = normal(lin, a, b, j);
                let broken = [j, j + 1].iter().any(|&k| {
                    normal.dot(&(trial[a * n + k] - trial[b * n + k])) < s.separation - 1e-9
                });
                if broken {
                    out.separations.insert((a, b, j));
                }
            }
        }
    }
}

/// The exact violation of agents `a` and `b` over the step from `j` to `j + 1` (`p`, `q`:
/// their relative positions at the two steps): `d` less the relative segment's distance to the
/// origin.
pub(crate) fn violation(problem: &Problem, p: &Vec3, q: &Vec3) -> f64 {
    problem.scenario.separation - closest_on_segment(&Vec3::zeros(), p, q).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::scenario::Scenario;

    /// Two drones swapping heights straight through each other: the relative segment passes
    /// through the origin along z, and the separation row's normal is still a unit vector.
    #[test]
    fn a_vertical_crossing_gets_a_unit_separation_normal() {
        let g = generate(Family::Drones3d, 0);
        let text = g
            .toml
            .replacen("[motion]", "[motion]\nseparation = 0.01", 1);
        let s = Scenario::from_str(&text, "drones.toml", false).unwrap();
        assert!(s.dim == 3 && s.agents.len() >= 2 && s.separation == 0.01);
        let n = s.steps + 1;
        let problem = Problem::new(&s);
        let mut x = crate::solve::guess::initial_guess(&problem);
        let (low, high) = (Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, 1.0, 2.0));
        (x[1], x[2], x[n + 1], x[n + 2]) = (low, high, high, low);
        let forced = Forced::default();
        let model = Linearization {
            problem: &problem,
            layout: &problem.points,
            x0: &x,
            delta: 1.0,
            slack_weight: 1.0,
            near: 1.0,
            agent_near: None,
            forced: &forced,
        };
        let (dist, normal) = normal(&model, 0, 1, 1);
        assert_eq!(dist, 0.0);
        assert!((normal.norm() - 1.0).abs() < 1e-12, "{normal:?}");
    }
}
