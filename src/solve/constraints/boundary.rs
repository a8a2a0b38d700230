//! C2 inside the workspace boundary: `D = x_j`, ζ = the boundary shrunk by the margin (ADMM);
//! one halfspace row per face within the trust region's reach (the refinement); the signed
//! distance to the boundary plus the margin (the exact violation).

use super::{
    sets::{InsideRegion, TightenedSet},
    Constraint, ConstraintMap, PointRef,
};
use crate::geometry::{zone::box_halfspaces, Vec3};
use crate::scenario::{Boundary, Scenario};
use crate::solve::problem::Problem;
use crate::solve::socp::{linearization::Linearization, Socp};

/// `D = x_j` (3 rows; in 2-D the third is the point's constant z).
pub struct Position {
    /// The point `x_j`.
    pub point: [PointRef; 1],
}

impl ConstraintMap for Position {
    fn points(&self) -> &[PointRef] {
        &self.point
    }
    fn rows(&self) -> usize {
        3
    }
    fn evaluate(&self, pts: &[Vec3], dim: usize, value: &mut [f64], jac: &mut [f64]) {
        jac.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..3 {
            value[k] = pts[0][k];
            if k < dim {
                jac[k * dim + k] = 1.0;
            }
        }
    }
}

/// C2 inside the workspace: `D = x_j`, ζ = the boundary shrunk by the margin (`tightened`),
/// the violation measured against the boundary itself (`exact`).
pub fn inside_boundary(
    point: PointRef,
    tightened: InsideRegion,
    exact: InsideRegion,
    label: String,
) -> Constraint {
    Constraint::new(
        Position { point: [point] },
        TightenedSet::new(tightened, exact),
        label,
    )
}

/// The boundary as ADMM projects onto it (shrunk by the margin; in 2-D not along z) and the
/// exact boundary the violation is measured against.
pub(crate) fn regions(s: &Scenario) -> (InsideRegion, InsideRegion) {
    let margin = s.security.margin;
    let exact = match &s.boundary {
        Boundary::Polygon(p) => InsideRegion::Polygon(p.clone()),
        Boundary::Box { min, max } => InsideRegion::Box {
            min: *min,
            max: *max,
        },
    };
    let tight = match &s.boundary {
        Boundary::Polygon(p) => InsideRegion::shrunk_polygon(p, margin),
        Boundary::Box { min, max } => {
            let m = Vec3::repeat(margin);
            let m = if s.dim == 2 {
                Vec3::new(margin, margin, 0.0)
            } else {
                m
            };
            InsideRegion::Box {
                min: min + m,
                max: max - m,
            }
        }
    };
    (tight, exact)
}

/// ADMM's boundary constraint of point `p` (`regions` from [`regions`]).
pub(crate) fn admm_constraint(
    problem: &Problem,
    (tight, exact): &(InsideRegion, InsideRegion),
    p: PointRef,
) -> Constraint {
    let name = &problem.scenario.agents[p.agent].name;
    inside_boundary(
        p,
        tight.clone(),
        exact.clone(),
        format!("boundary {name} step {}", p.step),
    )
}

/// The refinement's rows: `nᵀx ≤ d − m` per face of the boundary and free point, written only
/// where the point can reach the face in this round: within the trust region's reach of it,
/// and within its speed rows' reach of the agent's start and goal ([`speed_reach`]). A face
/// no reachable point can cross is implied by the speed rows and the fixed endpoints: leaving
/// it out changes neither the feasible set nor the certificate's convex program. At a
/// world-wide trust region (the timed guess) every face was in reach: towers-3d's guess at
/// 100 × 400 had 519,036 rows, 423,432 without the faces no drone can reach.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp) {
    let (s, m) = (lin.s(), lin.s().security.margin);
    let faces = faces(s);
    for a in 0..s.agents.len() {
        let (from_start, from_goal) = speed_reach(lin, a);
        let start = lin.point(PointRef { agent: a, step: 0 });
        let goal = lin.point(PointRef {
            agent: a,
            step: s.steps,
        });
        for step in 1..s.steps {
            let p = PointRef { agent: a, step };
            if !lin.free(p) {
                continue;
            }
            let x = lin.point(p);
            for (n, d) in &faces {
                // inside: nᵀx ≤ d − m
                let limit = d - m;
                if limit - n.dot(&x) > lin.reach() + 1e-9 {
                    continue;
                }
                let norm = n.norm();
                let highest = (n.dot(&start) + norm * from_start[step])
                    .min(n.dot(&goal) + norm * from_goal[step]);
                if highest < limit - 1e-6 * limit.abs().max(1.0) {
                    continue;
                }
                let mut e = lin.dot(n, p);
                e.constant -= limit;
                socp.nonpositive(&e);
            }
        }
    }
}

/// The boundary's faces `(n, d)`, inside `nᵀx ≤ d`: the outline's half-planes, or the box's
/// sides (its floor and ceiling only in 3-D).
fn faces(s: &Scenario) -> Vec<(Vec3, f64)> {
    match &s.boundary {
        Boundary::Polygon(poly) => poly.halfplanes().to_vec(),
        Boundary::Box { min, max } => box_halfspaces(min, max)
            .filter(|(n, _)| n.z == 0.0 || s.dim == 3)
            .collect(),
    }
}

/// For agent `a`, how far each step's point can be from the agent's start (first vector) and
/// from its goal (second) under the round's speed rows. The row of step `j` bounds
/// `|x_{j+1} − x_j|` by `b_j = max(L, |x⁰_{j+1} − x⁰_j|)` (the limit `L`, widened to the
/// current step within the solver's precision, or the limit plus a slack of at most the
/// current excess: [`Linearization::distance_cone`]), so `|x_j − x_0| ≤ Σ_{i<j} b_i` and
/// `|x_j − x_N| ≤ Σ_{i≥j} b_i`; `x⁰` itself meets both.
fn speed_reach(lin: &Linearization, a: usize) -> (Vec<f64>, Vec<f64>) {
    let (steps, limit) = (lin.s().steps, lin.problem.step_limit(a));
    let at = |step| lin.point(PointRef { agent: a, step });
    let bounds: Vec<f64> = (0..steps)
        .map(|j| limit.max((at(j + 1) - at(j)).norm()))
        .collect();
    let mut from_start = vec![0.0; steps + 1];
    let mut from_goal = vec![0.0; steps + 1];
    for j in 0..steps {
        from_start[j + 1] = from_start[j] + bounds[j];
        from_goal[steps - j - 1] = from_goal[steps - j] + bounds[steps - j - 1];
    }
    (from_start, from_goal)
}

/// The exact violation at point `x` (not a start or goal): how far it is outside the boundary
/// shrunk by the margin (positive: violated).
pub(crate) fn violation(problem: &Problem, x: &Vec3) -> f64 {
    problem.scenario.boundary.signed_distance(x) + problem.limits.margin
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Family};
    use crate::scenario::Scenario;
    use crate::solve::problem::{FreePoints, Problem};
    use crate::solve::socp::linearization::Forced;
    use crate::solve::socp::{ClarabelSolver, ConicSolver, ConicStatus, Quadratic};
    use rand::{Rng, SeedableRng};

    /// Every face row of every free point in reach of the trust region: what `socp_rows` wrote
    /// before it left out the faces beyond the speed rows' reach.
    fn every_face_row(lin: &Linearization, socp: &mut Socp) {
        let (s, m) = (lin.s(), lin.s().security.margin);
        let faces = faces(s);
        for a in 0..s.agents.len() {
            for step in 1..s.steps {
                let p = PointRef { agent: a, step };
                for (n, d) in &faces {
                    if lin.free(p) && d - m - n.dot(&lin.point(p)) <= lin.reach() + 1e-9 {
                        let mut e = lin.dot(n, p);
                        e.constant -= d - m;
                        socp.nonpositive(&e);
                    }
                }
            }
        }
    }

    /// The speed and boundary rows alone, with a random linear objective that pushes every
    /// point toward a wall and a small proximal term, solved with the faces left out beyond
    /// the speed rows' reach and with every face: the same optimum, and the first's solution
    /// inside every face, on generated scenarios (2-D and 3-D) at their initial guesses with a
    /// world-wide trust region. Fails when the reach is halved.
    #[test]
    fn faces_beyond_the_speed_reach_change_no_optimum() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut left_out, mut compared) = (0, 0);
        for (family, seed) in (0..3).flat_map(|k| {
            [
                (Family::Corridor, k),
                (Family::Lanes, k),
                (Family::Drones3d, k),
                (Family::Patrol, k),
            ]
        }) {
            let g = generate(family, seed);
            let s = Scenario::from_str(&g.toml, "generated.toml", false).unwrap();
            let problem = Problem::new(&s);
            let x = crate::solve::guess::initial_guess(&problem);
            let layout = FreePoints::all(&s);
            let forced = Forced::default();
            let lin = Linearization::for_tests(&problem, &layout, &x, 0.999, 0.0, &forced);
            let nv = layout.n_vars();
            let push: Vec<f64> = (0..nv).map(|_| rng.random_range(-1.0..1.0)).collect();
            let solve = |all: bool| {
                let mut socp = Socp::new(nv);
                socp.q.copy_from_slice(&push);
                crate::solve::constraints::velocity::socp_rows(&lin, &mut socp);
                if all {
                    every_face_row(&lin, &mut socp);
                } else {
                    socp_rows(&lin, &mut socp);
                }
                let rows = socp.rows;
                let p = Quadratic {
                    n: socp.n,
                    i: (0..nv).collect(),
                    j: (0..nv).collect(),
                    v: vec![1e-3; nv],
                };
                let sol = ClarabelSolver.solve(p, socp).unwrap();
                assert_eq!(sol.status, ConicStatus::Solved, "{}", s.name);
                (sol, rows)
            };
            let ((pruned, few), (full, all)) = (solve(false), solve(true));
            left_out += all - few;
            compared += 1;
            let scale = full.objective.abs().max(1.0);
            assert!(
                (pruned.objective - full.objective).abs() <= 1e-6 * scale,
                "{}: {} with the faces left out, {} with all",
                s.name,
                pruned.objective,
                full.objective
            );
            let mut check = Socp::new(nv);
            every_face_row(&lin, &mut check);
            assert!(check.violation(&pruned.x) <= 1e-6, "{}", s.name);
        }
        eprintln!("{compared} programs, {left_out} face rows left out");
        assert!(left_out > 1000, "only {left_out} rows left out");
    }
}
