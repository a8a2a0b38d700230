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
/// where the trust region can reach the face.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp) {
    let m = lin.s().security.margin;
    let faces: Vec<(Vec3, f64)> = match &lin.s().boundary {
        Boundary::Polygon(poly) => poly.halfplanes().to_vec(),
        Boundary::Box { min, max } => box_halfspaces(min, max)
            .filter(|(n, _)| n.z == 0.0 || lin.s().dim == 3)
            .collect(),
    };
    for (a, _) in lin.s().agents.iter().enumerate() {
        for step in 1..lin.s().steps {
            let p = PointRef { agent: a, step };
            if !lin.free(p) {
                continue;
            }
            let x = lin.point(p);
            for (n, d) in &faces {
                // inside: nᵀx ≤ d − m; rows only where the trust region can reach the face
                if d - m - n.dot(&x) <= lin.reach() + 1e-9 {
                    let mut e = lin.dot(n, p);
                    e.constant -= d - m;
                    socp.nonpositive(&e);
                }
            }
        }
    }
}

/// The exact violation at point `x` (not a start or goal): how far it is outside the boundary
/// shrunk by the margin (positive: violated).
pub(crate) fn violation(problem: &Problem, x: &Vec3) -> f64 {
    problem.scenario.boundary.signed_distance(x) + problem.limits.margin
}
