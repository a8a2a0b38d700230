//! `min_clearance` of the plan file: the distance from a reachability ellipse to a zone.

use crate::geometry::{ReachabilityEllipse, Vec3, Zone};

/// Minimizes a convex function on `[0, 1]` by golden-section search (to ~1e-12).
fn golden(f: &dyn Fn(f64) -> f64) -> f64 {
    let g = 0.618_033_988_749_894_8;
    let (mut a, mut b) = (0.0, 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..80 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    f(0.0).min(f(1.0)).min(fc).min(fd)
}

/// Distance from the closed ellipse `e` to the zone when they are disjoint; when they overlap,
/// `−(2a − φ)/2` (`φ` the zone's focal minimum): a lower bound on how far the zone reaches into
/// the ellipse, zero exactly at contact.
///
/// Disjoint case, exact up to the search tolerance: `dist(p, E)` is convex in `p`, so its minimum
/// over a convex zone that misses `E` lies on the zone's boundary: a point (projection), a
/// halfspace (closed form: the support function, `(d_E − d_Et)` in the canonical frame), a
/// polygon's edges (golden-section search on each), a box's faces (nested search).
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
            .map(|(a, b)| golden(&|t| e.distance_to(&(a + (b - a) * t))))
            .fold(f64::INFINITY, f64::min),
        Zone::Box { min, max } => {
            let mut best = f64::INFINITY;
            for axis in 0..3 {
                let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                for &lvl in &[min[axis], max[axis]] {
                    let at = |t: f64, s: f64| {
                        let mut p = Vec3::zeros();
                        p[axis] = lvl;
                        p[i] = min[i] + (max[i] - min[i]) * t;
                        p[j] = min[j] + (max[j] - min[j]) * s;
                        e.distance_to(&p)
                    };
                    best = best.min(golden(&|t| golden(&|s| at(t, s))));
                }
            }
            best
        }
    }
}
