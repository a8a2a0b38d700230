//! The exact focal-sum formulation of reachability (docs/paper-errata.md, "Beyond the paper").
//!
//! A point `p` is outside the reachability ellipse `E(x1, x2, a)` iff `|p − x1| + |p − x2| ≥ 2a`.
//! For a convex zone `Z`, `φ(x1, x2) = min_{p ∈ Z} |p − x1| + |p − x2|`, and `Z` cannot be reached
//! undetected iff `φ ≥ 2a`. By the envelope theorem `∂φ/∂x_i = (x_i − p*)/|x_i − p*|`, with `p*`
//! the minimizer (unique unless `Z` meets the focal segment, where `φ = |x1 − x2|` and the same
//! formula holds for every `p*` on the segment).
//!
//! Minimizers used here, all exact:
//! - on a segment or line (any dimension), by *unfolding*: with `s_i` the abscissa of `x_i` along
//!   the line and `r_i` its distance to it, `f(t) = √((t − s1)² + r1²) + √((t − s2)² + r2²)` is
//!   minimized at `t = s1 + (s2 − s1) r1/(r1 + r2)` (the straight line from `(s1, r1)` to
//!   `(s2, −r2)`; in the plane this is Heron's reflection), then clamped to the segment — exact
//!   because `f` is convex;
//! - on a plane, by reflecting `x2` across it when both foci are on the same side;
//! - a polygon or box not met by the focal segment: the minimum is on the boundary, so over the
//!   edges (polygon), or the faces' interior reflection points and the twelve edges (box).

use super::{zone::Zone, FociGradient, Vec3};

/// `φ` with its minimizer and gradient.
#[derive(Clone, Copy, Debug)]
pub struct FocalSum {
    /// `φ(x1, x2) = min_{p ∈ Z} |p − x1| + |p − x2|`.
    pub phi: f64,
    /// A minimizer `p*`.
    pub nearest: Vec3,
    /// `∂φ/∂[x1; x2]` (1 × 6).
    pub gradient: FociGradient,
}

fn unit_or_zero(v: Vec3) -> Vec3 {
    let n = v.norm();
    if n > 0.0 {
        v / n
    } else {
        Vec3::zeros()
    }
}

fn focal_value(x1: &Vec3, x2: &Vec3, p: &Vec3) -> f64 {
    (p - x1).norm() + (p - x2).norm()
}

/// Builds the result for a minimizer `p` off the focal segment.
fn from_minimizer(x1: &Vec3, x2: &Vec3, p: Vec3) -> FocalSum {
    let g1 = unit_or_zero(x1 - p);
    let g2 = unit_or_zero(x2 - p);
    FocalSum {
        phi: focal_value(x1, x2, &p),
        nearest: p,
        gradient: FociGradient::from_row_slice(&[g1.x, g1.y, g1.z, g2.x, g2.y, g2.z]),
    }
}

/// The result when the zone meets the focal segment: `φ = |x1 − x2|`.
fn on_segment(x1: &Vec3, x2: &Vec3, p: Vec3) -> FocalSum {
    let g = unit_or_zero(x1 - x2);
    FocalSum {
        phi: (x1 - x2).norm(),
        nearest: p,
        gradient: FociGradient::from_row_slice(&[g.x, g.y, g.z, -g.x, -g.y, -g.z]),
    }
}

/// The minimizer of `|p − x1| + |p − x2|` over the segment `[e1, e2]` (unfolding, see above).
pub fn min_focal_on_segment(x1: &Vec3, x2: &Vec3, e1: &Vec3, e2: &Vec3) -> Vec3 {
    let d = e2 - e1;
    let len = d.norm();
    if len == 0.0 {
        return *e1;
    }
    let u = d / len;
    let s1 = (x1 - e1).dot(&u);
    let s2 = (x2 - e1).dot(&u);
    let r1 = (x1 - e1 - s1 * u).norm();
    let r2 = (x2 - e1 - s2 * u).norm();
    let t = if r1 + r2 > 0.0 {
        s1 + (s2 - s1) * r1 / (r1 + r2)
    } else {
        0.5 * (s1 + s2)
    };
    e1 + t.clamp(0.0, len) * u
}

/// The minimizer over the plane `nᵀp = d` of the focal sum, for foci not strictly on opposite
/// sides; `None` when the plane separates them (then the focal segment crosses it).
fn min_focal_on_plane(x1: &Vec3, x2: &Vec3, n: &Vec3, d: f64) -> Option<Vec3> {
    let n2 = n.norm_squared();
    let g1 = n.dot(x1) - d;
    let g2 = n.dot(x2) - d;
    if g1 * g2 < 0.0 {
        return None;
    }
    // Reflect x2 to the other side of the plane and intersect the segment x1 -> x2' with it.
    let x2r = x2 - 2.0 * g2 * n / n2;
    let g2r = -g2;
    let den = g1 - g2r;
    let t = if den != 0.0 { g1 / den } else { 0.0 };
    Some(x1 + t * (x2r - x1))
}

/// `φ` for any zone kind (2-D or 3-D).
pub fn min_focal_sum(zone: &Zone, x1: &Vec3, x2: &Vec3) -> FocalSum {
    match zone {
        Zone::Point(q) => from_minimizer(x1, x2, *q),
        Zone::Halfspace { normal, offset } => {
            let (g1, g2) = (normal.dot(x1) - offset, normal.dot(x2) - offset);
            if g1 >= 0.0 {
                on_segment(x1, x2, *x1)
            } else if g2 >= 0.0 {
                on_segment(x1, x2, *x2)
            } else {
                let p = min_focal_on_plane(x1, x2, normal, *offset)
                    .expect("both foci are on the same side");
                from_minimizer(x1, x2, p)
            }
        }
        Zone::Polygon(poly) => {
            let hs = poly.halfplanes().iter().copied();
            if let Some((t0, _)) = super::polygon::clip_segment(x1, x2, hs) {
                return on_segment(x1, x2, x1 + t0 * (x2 - x1));
            }
            best_of(
                x1,
                x2,
                poly.edges()
                    .map(|(a, b)| min_focal_on_segment(x1, x2, &a, &b)),
            )
        }
        Zone::Box { min, max } => {
            let hs = super::zone::box_halfspaces(min, max);
            if let Some((t0, _)) = super::polygon::clip_segment(x1, x2, hs) {
                return on_segment(x1, x2, x1 + t0 * (x2 - x1));
            }
            best_of(x1, x2, box_candidates(x1, x2, min, max).into_iter())
        }
    }
}

fn best_of(x1: &Vec3, x2: &Vec3, candidates: impl Iterator<Item = Vec3>) -> FocalSum {
    let p = candidates
        .min_by(|p, q| focal_value(x1, x2, p).total_cmp(&focal_value(x1, x2, q)))
        .expect("at least one candidate");
    from_minimizer(x1, x2, p)
}

/// Candidate minimizers on the surface of a 3-D box: each face's plane minimizer if it lies in
/// the face, and each edge's minimizer.
fn box_candidates(x1: &Vec3, x2: &Vec3, min: &Vec3, max: &Vec3) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(18);
    for axis in 0..3 {
        for &level in &[min[axis], max[axis]] {
            let mut n = Vec3::zeros();
            n[axis] = 1.0;
            if let Some(p) = min_focal_on_plane(x1, x2, &n, level) {
                let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                if p[i] >= min[i] && p[i] <= max[i] && p[j] >= min[j] && p[j] <= max[j] {
                    out.push(p);
                }
            }
        }
    }
    for axis in 0..3 {
        let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
        for &vi in &[min[i], max[i]] {
            for &vj in &[min[j], max[j]] {
                let mut e1 = Vec3::zeros();
                e1[i] = vi;
                e1[j] = vj;
                let mut e2 = e1;
                e1[axis] = min[axis];
                e2[axis] = max[axis];
                out.push(min_focal_on_segment(x1, x2, &e1, &e2));
            }
        }
    }
    out
}
