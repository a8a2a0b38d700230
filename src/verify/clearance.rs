//! `min_clearance` of the plan file: the distance from a reachability ellipse to a zone.

use crate::geometry::{ReachabilityEllipse, Vec3, Zone};

/// Minimizes a convex function on `[0, 1]` given as `t ↦ (f(t), f'(t))`; returns the least
/// value and where it is attained.
///
/// First the endpoints, exact by convexity: `f'(0) ≥ 0` puts the minimum at 0, `f'(1) ≤ 0` at
/// 1 (the common case here: the point of a box nearest an ellipse is mostly on an edge or a
/// corner). Otherwise Brent's method on the values (golden-section steps safeguarding
/// parabolic interpolation through the three best points; R. P. Brent, *Algorithms for
/// Minimization without Derivatives*, 1973, ch. 5), to `|t − t*| ≤ X_TOLERANCE`.
///
/// On a smooth interior minimum the parabolic steps converge superlinearly: 10-25 evaluations
/// where the plain golden-section search took 80 for the same interval (0.618^80 ≈ 2e-17);
/// the nested search over a box face, which took 6,400, mostly ends at its endpoint tests
/// (session 19: the clearance search was 45 % of verifying towers-3d at 100 × 400). The value
/// at an interior minimum is off by `O(X_TOLERANCE²)` times the curvature. Degenerate cases: a
/// constant function stops at its first endpoint test; a kink or a flat bottom inside loses
/// only the superlinear rate (Brent's safeguard: a parabolic step must move less than half the
/// step before last, so the bracket shrinks at least as fast as golden-section search over
/// every two steps).
fn minimize_convex_on_unit_interval(f: &dyn Fn(f64) -> (f64, f64)) -> (f64, f64) {
    const X_TOLERANCE: f64 = 1e-10;
    let (f0, slope0) = f(0.0);
    if slope0 >= 0.0 {
        return (f0, 0.0);
    }
    let (f1, slope1) = f(1.0);
    if slope1 <= 0.0 {
        return (f1, 1.0);
    }
    let f = |t: f64| f(t).0;
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let (mut a, mut b) = (0.0_f64, 1.0_f64);
    let mut x = a + golden * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    // `d` the last step, `e` the one before it
    let (mut d, mut e) = (0.0_f64, 0.0_f64);
    for _ in 0..200 {
        let xm = 0.5 * (a + b);
        let tol1 = f64::EPSILON * x.abs() + X_TOLERANCE / 3.0;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut parabolic = false;
        if e.abs() > tol1 {
            // the parabola through (v, fv), (w, fw), (x, fx): its vertex at x + p / q
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            // accepted only when it lies inside the bracket and moves less than half the step
            // before last (else the bracket might not shrink)
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = if x >= xm { a - x } else { b - x };
            d = golden * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    [(f0, 0.0), (f1, 1.0)]
        .into_iter()
        .fold((fx, x), |best, c| if c.0 < best.0 { c } else { best })
}

/// The distance from the ellipse `e` to `p` outside it, and its gradient in `p` (the unit
/// vector from the nearest point of `e`; zero inside).
fn distance_and_gradient(e: &ReachabilityEllipse, p: &Vec3) -> (f64, Vec3) {
    // as `distance_to`, with its one projection's point kept for the gradient
    if e.canonical_level(&e.to_canonical(p)) <= 0.0 {
        return (0.0, Vec3::zeros());
    }
    let offset = p - e.project(p).point;
    let d = offset.norm();
    if d > 0.0 {
        (d, offset / d)
    } else {
        (0.0, Vec3::zeros())
    }
}

/// Distance from the closed ellipse `e` to the zone when they are disjoint; when they overlap,
/// `−(2a − φ)/2` (`φ` the zone's focal minimum): a lower bound on how far the zone reaches into
/// the ellipse, zero exactly at contact.
///
/// Disjoint case, exact up to the search tolerance: `dist(p, E)` is convex in `p`, so its minimum
/// over a convex zone that misses `E` lies on the zone's boundary: a point (projection), a
/// halfspace (closed form: the support function, `(d_E − d_Et)` in the canonical frame), a
/// polygon's edges (a one-dimensional convex search on each), a box's faces (nested searches:
/// the inner minimum over one coordinate is convex in the other, a partial minimization of a
/// jointly convex function).
pub fn min_clearance(e: &ReachabilityEllipse, zone: &Zone, phi: f64) -> f64 {
    if phi < 2.0 * e.a {
        return -(2.0 * e.a - phi) / 2.0;
    }
    match zone {
        Zone::Point(q) => e.distance_to(q),
        Zone::Halfspace { normal, offset } => {
            let n = normal / normal.norm();
            let d = offset / normal.norm();
            let ne = e.rotation() * n;
            let support = ne.dot(&e.q_inverse().component_mul(&ne)).sqrt();
            (d - n.dot(&e.centre) - support).max(0.0)
        }
        Zone::Polygon(poly) => poly
            .edges()
            .map(|(a, b)| {
                let along = |t: f64| {
                    let (d, g) = distance_and_gradient(e, &(a + (b - a) * t));
                    (d, g.dot(&(b - a)))
                };
                minimize_convex_on_unit_interval(&along).0
            })
            .fold(f64::INFINITY, f64::min),
        Zone::Box { min, max } => {
            let mut best = f64::INFINITY;
            for axis in 0..3 {
                let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                let (mut u, mut v) = (Vec3::zeros(), Vec3::zeros());
                u[i] = max[i] - min[i];
                v[j] = max[j] - min[j];
                for &lvl in &[min[axis], max[axis]] {
                    let mut corner = *min;
                    corner[axis] = lvl;
                    let at = |t: f64, s: f64| distance_and_gradient(e, &(corner + u * t + v * s));
                    // the face's least distance along `v` at `u`-coordinate `t`, and its slope
                    // in `t` there (the envelope theorem: the partial derivative at the inner
                    // minimizer)
                    let across = |t: f64| {
                        let (d, s) = minimize_convex_on_unit_interval(&|s| {
                            let (d, g) = at(t, s);
                            (d, g.dot(&v))
                        });
                        (d, at(t, s).1.dot(&u))
                    };
                    best = best.min(minimize_convex_on_unit_interval(&across).0);
                }
            }
            best
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::focal::min_focal_sum;
    use crate::geometry::polygon::ConvexPolygon;
    use rand::{Rng, SeedableRng};

    /// The one-dimensional search finds the minimum of convex functions on `[0, 1]`, smooth,
    /// kinked, flat and monotone, against a dense sampling (which can only be higher).
    #[test]
    fn the_interval_search_finds_convex_minima() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for case in 0..300 {
            let c: f64 = rng.random_range(-0.5..1.5);
            let k: f64 = rng.random_range(0.01..10.0);
            let f = move |t: f64| match case % 5 {
                0 => k * (t - c).powi(2),
                1 => k * (t - c).abs(),
                2 => (k * (t - c)).exp() + (-(k * (t - c))).exp(),
                3 => 3.0,
                _ => (k * (t - c)).hypot(0.1),
            };
            // the derivative by central differences, as a caller without one would give it
            let h = 1e-7;
            let found =
                minimize_convex_on_unit_interval(&|t| (f(t), (f(t + h) - f(t - h)) / (2.0 * h))).0;
            let sampled = (0..=20_000)
                .map(|i| f(i as f64 / 20_000.0))
                .fold(f64::INFINITY, f64::min);
            // the sampled grid is 5e-5 apart: within k · 5e-5 (a kink) above the minimum
            assert!(
                found <= sampled + 1e-12,
                "case {case}: {found} above {sampled}"
            );
            assert!(
                found >= sampled - 5e-5 * k * 3.0 - 1e-12,
                "case {case}: {found} below the sampled {sampled}"
            );
        }
    }

    /// The clearance of random ellipses (2-D and 3-D) from boxes and polygons they miss is the
    /// least distance from the ellipse over the zone's boundary, against a dense sampling of
    /// that boundary (an upper bound, within the sample spacing of it).
    #[test]
    fn clearance_is_the_sampled_boundary_distance() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut compared = 0;
        for case in 0..200 {
            let planar = case % 2 == 0;
            let z = |rng: &mut rand::rngs::StdRng| {
                if planar {
                    0.0
                } else {
                    rng.random_range(-1.0..1.0)
                }
            };
            let x1 = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                z(&mut rng),
            );
            let x2 = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                z(&mut rng),
            );
            let a = 0.5 * (x2 - x1).norm() + rng.random_range(0.05..1.0);
            let e = ReachabilityEllipse::new(x1, x2, a);
            let c = Vec3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                0.0,
            );
            let (zone, boundary): (Zone, Vec<Vec3>) = if case % 4 < 2 {
                let h = Vec3::new(
                    rng.random_range(0.1..1.5),
                    rng.random_range(0.1..1.5),
                    rng.random_range(0.1..1.5),
                );
                let (min, max) = (c - h, c + h);
                let n = 120;
                let mut pts = Vec::new();
                for axis in 0..3 {
                    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                    for lvl in [min[axis], max[axis]] {
                        for u in 0..=n {
                            for v in 0..=n {
                                let mut p = Vec3::zeros();
                                p[axis] = lvl;
                                p[i] = min[i] + (max[i] - min[i]) * u as f64 / n as f64;
                                p[j] = min[j] + (max[j] - min[j]) * v as f64 / n as f64;
                                pts.push(p);
                            }
                        }
                    }
                }
                (Zone::Box { min, max }, pts)
            } else {
                let r = rng.random_range(0.2..1.5);
                let sides = rng.random_range(3..8);
                let vertices: Vec<[f64; 2]> = (0..sides)
                    .map(|k| {
                        let t = k as f64 * std::f64::consts::TAU / sides as f64;
                        [c.x + r * t.cos(), c.y + r * t.sin()]
                    })
                    .collect();
                let mut pts = Vec::new();
                for k in 0..sides {
                    let (p, q) = (vertices[k], vertices[(k + 1) % sides]);
                    for i in 0..=2000 {
                        let t = i as f64 / 2000.0;
                        pts.push(Vec3::new(
                            p[0] + (q[0] - p[0]) * t,
                            p[1] + (q[1] - p[1]) * t,
                            0.0,
                        ));
                    }
                }
                (
                    Zone::Polygon(ConvexPolygon::new(&vertices).expect("convex")),
                    pts,
                )
            };
            let phi = min_focal_sum(&zone, &x1, &x2).phi;
            if phi <= 2.0 * a + 1e-6 || (!planar && matches!(zone, Zone::Polygon(_))) {
                // they overlap (the clearance is the focal bound there), or a prism in 3-D
                continue;
            }
            let found = min_clearance(&e, &zone, phi);
            let sampled = boundary
                .iter()
                .map(|p| e.distance_to(p))
                .fold(f64::INFINITY, f64::min);
            // the samples are at most 3/120 of a box edge (or 1/2000 of a polygon edge) apart
            let spacing = if matches!(zone, Zone::Box { .. }) {
                3.0 * 1.5 / 120.0
            } else {
                3.0 / 2000.0
            };
            assert!(
                found <= sampled + 1e-9,
                "case {case}: {found} above the sampled {sampled}"
            );
            assert!(
                found >= sampled - spacing,
                "case {case}: {found} far below the sampled {sampled}"
            );
            compared += 1;
        }
        assert!(compared >= 60, "only {compared} disjoint cases");
    }
}
