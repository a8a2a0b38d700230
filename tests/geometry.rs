#![allow(clippy::needless_range_loop)]
//! Randomized, seeded tests of the geometry of the paper: Householder rotations, the
//! point-to-ellipse projection, every Jacobian against central finite differences, and the
//! agreement of the paper's and the focal formulations with brute force.

use coplan::geometry::focal::min_focal_sum;
use coplan::geometry::{ConvexPolygon, HouseholderRotation, Mat3, ReachabilityEllipse, Vec3, Zone};
use coplan::reachability::{
    paper_clear, plane::plane_residual, point::point_residual, segment::segment_piece,
    segment::segment_residual, segment::SegmentPiece, ReachabilityResidual,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn rand_vec(r: &mut ChaCha8Rng, dim: usize, scale: f64) -> Vec3 {
    let mut v = Vec3::zeros();
    for k in 0..dim {
        v[k] = r.random_range(-scale..scale);
    }
    v
}

fn rand_unit(r: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = rand_vec(r, 3, 1.0);
        if v.norm() > 0.1 && v.norm() < 1.0 {
            return v / v.norm();
        }
    }
}

/// A random valid ellipse (a > c) in `dim` dimensions.
fn rand_ellipse(r: &mut ChaCha8Rng, dim: usize) -> ReachabilityEllipse {
    let x1 = rand_vec(r, dim, 3.0);
    let x2 = rand_vec(r, dim, 3.0);
    let c = 0.5 * (x2 - x1).norm();
    let a = c * r.random_range(1.02..2.5) + r.random_range(0.05..0.5);
    ReachabilityEllipse::new(x1, x2, a)
}

// ---------------------------------------------------------------- Householder (Prop. 1, 2)

#[test]
fn householder_is_a_proper_rotation_mapping_nu_f_to_nu_e() {
    let mut r = rng(1);
    for i in 0..2000 {
        let nu_e = if i % 2 == 0 {
            Vec3::x()
        } else {
            rand_unit(&mut r)
        };
        let nu_f = if i % 5 == 0 {
            // near −ν_E: angle between 1e-3 and 0.1 rad away from the antipode
            let perp = (rand_unit(&mut r) - nu_e * nu_e.dot(&rand_unit(&mut r))).normalize();
            let th: f64 = r.random_range(1e-3..0.1);
            (-nu_e * th.cos() + perp * th.sin()).normalize()
        } else {
            rand_unit(&mut r)
        };
        let Some(h) = HouseholderRotation::new(&nu_f, &nu_e) else {
            continue;
        };
        let m = h.matrix();
        assert!((m.transpose() * m - Mat3::identity()).norm() < 1e-12);
        assert!((m.determinant() - 1.0).abs() < 1e-12);
        assert!(
            (m * nu_f - nu_e).norm() < 1e-12,
            "H nu_f != nu_e: {}",
            (m * nu_f - nu_e).norm()
        );
        assert!((m - m.transpose()).norm() < 1e-15, "H is symmetric");
    }
}

#[test]
fn householder_differential_matches_finite_differences() {
    let mut r = rng(2);
    let nu_e = Vec3::x();
    for _ in 0..500 {
        let v = rand_vec(&mut r, 3, 2.0);
        if v.x < -0.5 * v.norm() || v.norm() < 0.3 {
            continue;
        }
        let vd = rand_vec(&mut r, 3, 1.0);
        let h_of = |w: Vec3| {
            *HouseholderRotation::new(&(w / w.norm()), &nu_e)
                .unwrap()
                .matrix()
        };
        let eps = 1e-6;
        let fd = (h_of(v + eps * vd) - h_of(v - eps * vd)) / (2.0 * eps);
        let nu = v / v.norm();
        let hr = HouseholderRotation::new(&nu, &nu_e).unwrap();
        // (13): Ḣ = H [−2 M ν̇'_F]×
        let w = -2.0 * hr.m_matrix(&nu, v.norm()) * vd;
        let analytic = hr.matrix() * coplan::geometry::cross_matrix(&w);
        assert!(
            (analytic - fd).norm() <= 1e-6 * fd.norm().max(1.0),
            "{analytic} vs {fd}"
        );
    }
}

// ---------------------------------------------------------------- projection

/// Checks that `q_p` is on the ellipse and no boundary sample is nearer by more than 1e-9.
fn check_projection(e: &ReachabilityEllipse, q: &Vec3, dim: usize) {
    let proj = e.project(q);
    let lvl = e.canonical_level(&proj.point_canonical);
    assert!(
        lvl.abs() <= 1e-10,
        "projection off the ellipse: level {lvl}, a={} b={} qe={:?} s={}",
        e.a,
        e.b,
        e.to_canonical(q),
        proj.s
    );
    let d = (proj.point - q).norm();
    let qe = e.to_canonical(q);
    let n = 10_000;
    let mut best = f64::INFINITY;
    if dim == 2 {
        for k in 0..n {
            let th = k as f64 * std::f64::consts::TAU / n as f64;
            let p = Vec3::new(e.a * th.cos(), e.b * th.sin(), 0.0);
            best = best.min((p - qe).norm());
        }
    } else {
        // spheroid: sample the meridian through q's perpendicular direction and others
        let rho = (qe.y * qe.y + qe.z * qe.z).sqrt();
        let (u, v) = if rho > 0.0 {
            (qe.y / rho, qe.z / rho)
        } else {
            (1.0, 0.0)
        };
        for k in 0..n {
            let th = k as f64 * std::f64::consts::TAU / n as f64;
            let p = Vec3::new(e.a * th.cos(), e.b * th.sin() * u, e.b * th.sin() * v);
            best = best.min((p - qe).norm());
        }
        for k in 0..2000 {
            let th = (k as f64 * 0.618_033_988_7).fract() * std::f64::consts::TAU;
            let ph = (k as f64 * 0.414_213_562_4).fract() * std::f64::consts::TAU;
            let p = Vec3::new(
                e.a * th.cos(),
                e.b * th.sin() * ph.cos(),
                e.b * th.sin() * ph.sin(),
            );
            best = best.min((p - qe).norm());
        }
    }
    assert!(
        d <= best + 1e-9,
        "not nearest: {d} > sample {best} (q^E = {qe:?}, a={}, b={})",
        e.a,
        e.b
    );
}

#[test]
fn projection_is_on_the_ellipse_and_nearest_2d_and_3d() {
    let mut r = rng(3);
    for dim in [2, 3] {
        for i in 0..300 {
            let mut e = rand_ellipse(&mut r, dim);
            if i % 10 == 0 {
                e = ReachabilityEllipse::new(e.x1, e.x1, e.a); // circle / sphere, c = 0
            }
            if i % 10 == 1 {
                // needle: b/a < 1e-3
                let dir = rand_vec(&mut r, dim, 1.0).normalize();
                let c = r.random_range(0.5..2.0);
                let a: f64 = c / (1.0 - 1e-7_f64).sqrt();
                let o = rand_vec(&mut r, dim, 1.0);
                e = ReachabilityEllipse::new(o - c * dir, o + c * dir, a);
                assert!(e.b / e.a < 1e-3);
            }
            let pick = i % 7;
            let q = match pick {
                0 => e.centre,                                                                // centre
                1 => e.from_canonical(&Vec3::new(r.random_range(-2.0..2.0) * e.a, 0.0, 0.0)), // major axis
                2 => e.from_canonical(&Vec3::new(0.0, r.random_range(-2.0..2.0) * e.b, 0.0)), // minor axis
                3 => e.from_canonical(&Vec3::new(
                    e.a * 0.3,
                    e.b * 0.2,
                    if dim == 3 { e.b * 0.1 } else { 0.0 },
                )), // inside
                _ => e.centre + rand_vec(&mut r, dim, 3.0 * e.a), // anywhere
            };
            check_projection(&e, &q, dim);
        }
    }
}

// ---------------------------------------------------------------- Jacobians vs finite differences

/// Central finite differences of a foci map `f(x1, x2)` in the `dim` coordinates used.
fn fd_jacobian(
    e: &ReachabilityEllipse,
    dim: usize,
    f: &dyn Fn(&ReachabilityEllipse) -> Vec3,
) -> nalgebra::SMatrix<f64, 3, 6> {
    let eps = 1e-6;
    let mut j = nalgebra::SMatrix::<f64, 3, 6>::zeros();
    for k in 0..6 {
        if k % 3 >= dim {
            continue;
        }
        let (mut x1p, mut x2p, mut x1m, mut x2m) = (e.x1, e.x2, e.x1, e.x2);
        if k < 3 {
            x1p[k] += eps;
            x1m[k] -= eps;
        } else {
            x2p[k - 3] += eps;
            x2m[k - 3] -= eps;
        }
        let fp = f(&ReachabilityEllipse::new(x1p, x2p, e.a));
        let fm = f(&ReachabilityEllipse::new(x1m, x2m, e.a));
        j.set_column(k, &((fp - fm) / (2.0 * eps)));
    }
    j
}

fn restrict(j: &nalgebra::SMatrix<f64, 3, 6>, dim: usize) -> nalgebra::SMatrix<f64, 3, 6> {
    let mut out = *j;
    for k in 0..6 {
        if k % 3 >= dim {
            out.set_column(k, &Vec3::zeros());
        }
    }
    out
}

fn assert_close(
    analytic: &nalgebra::SMatrix<f64, 3, 6>,
    fd: &nalgebra::SMatrix<f64, 3, 6>,
    what: &str,
) {
    let err = (analytic - fd).norm();
    assert!(
        err <= 1e-5 * fd.norm().max(1e-3),
        "{what}: relative error {:.3e}\nanalytic {analytic}\nfd {fd}",
        err / fd.norm().max(1e-3)
    );
}

#[test]
fn projection_jacobian_matches_finite_differences() {
    let mut r = rng(4);
    let mut tested = 0;
    for dim in [2, 3] {
        while tested < 400 * (dim - 1) {
            let e = rand_ellipse(&mut r, dim);
            let q = e.centre + rand_vec(&mut r, dim, 2.0 * e.a);
            let qe = e.to_canonical(&q);
            // well-conditioned: away from the axes and from the evolute (|s + b²| not tiny)
            if qe.x.abs() < 0.05 * e.a || (qe.y * qe.y + qe.z * qe.z).sqrt() < 0.05 * e.b {
                continue;
            }
            let proj = e.project(&q);
            if proj.s + e.b * e.b < 0.05 * e.b * e.b || e.b < 0.05 * e.a {
                continue;
            }
            let analytic = restrict(&e.projection_jacobian(&proj, &q), dim);
            let fd = fd_jacobian(&e, dim, &|e2| e2.project(&q).point);
            assert_close(&analytic, &fd, "projection");
            // and with respect to the query point
            let jq = e.projection_jacobian_query(&proj, &q);
            for k in 0..dim {
                let mut dq = Vec3::zeros();
                dq[k] = 1e-6;
                let fdq = (e.project(&(q + dq)).point - e.project(&(q - dq)).point) / 2e-6;
                assert!((jq.column(k) - fdq).norm() <= 1e-5 * fdq.norm().max(1e-3));
            }
            tested += 1;
        }
    }
}

#[test]
fn point_plane_segment_jacobians_match_finite_differences() {
    let mut r = rng(5);
    let (mut n_point, mut n_plane, mut n_seg) = (0, 0, 0);
    for _ in 0..20_000 {
        let dim = if r.random_bool(0.5) { 2 } else { 3 };
        let e = rand_ellipse(&mut r, dim);
        if e.b < 0.1 * e.a {
            continue;
        }
        // point inside
        let q = e.centre + rand_vec(&mut r, dim, e.a);
        let qe = e.to_canonical(&q);
        if e.canonical_level(&qe) < -0.05
            && qe.x.abs() > 0.05 * e.a
            && (qe.y * qe.y + qe.z * qe.z).sqrt() > 0.05 * e.b
            && e.project(&q).s + e.b * e.b > 0.05 * e.b * e.b
        {
            let res = point_residual(&e, &q);
            let fd = fd_jacobian(&e, dim, &|e2| point_residual(e2, &q).value);
            assert_close(&restrict(&res.jacobian, dim), &fd, "point (31)");
            n_point += 1;
        }
        // plane through the ellipse
        let mut n = rand_vec(&mut r, dim, 1.0);
        n /= n.norm();
        let d = n.dot(&e.centre) + r.random_range(-0.8..0.8) * e.a;
        let res = plane_residual(&e, &n, d);
        if !res.is_zero() {
            // stay away from the tangency and the switch at d_E = 0
            let d_e = d - n.dot(&e.centre);
            let d_et = (e.rotation() * n)
                .dot(&e.q_inverse().component_mul(&(e.rotation() * n)))
                .sqrt();
            if d_e.abs() > 0.05 * d_et && d_e.abs() < 0.95 * d_et {
                let fd = fd_jacobian(&e, dim, &|e2| plane_residual(e2, &n, d).value);
                assert_close(&restrict(&res.jacobian, dim), &fd, "plane (51)");
                n_plane += 1;
            }
        }
        // segment (2-D)
        if dim == 2 {
            let p1 = e.centre + rand_vec(&mut r, 2, 1.5 * e.a);
            let p2 = e.centre + rand_vec(&mut r, 2, 1.5 * e.a);
            let res = segment_residual(&e, &p1, &p2);
            if !res.is_zero() {
                let piece = segment_piece(&e, &p1, &p2);
                let f = |e2: &ReachabilityEllipse| segment_residual(e2, &p1, &p2).value;
                // only where a small move of the foci keeps the same piece and branch
                let stable = (0..6).all(|k| {
                    let mut x1 = e.x1;
                    let mut x2 = e.x2;
                    if k < 3 {
                        x1[k % 3] += 1e-4
                    } else {
                        x2[k % 3] += 1e-4
                    }
                    let e2 = ReachabilityEllipse::new(x1, x2, e.a);
                    segment_piece(&e2, &p1, &p2) == piece
                        && !segment_residual(&e2, &p1, &p2).is_zero()
                });
                let well = match piece {
                    SegmentPiece::Interior => true,
                    SegmentPiece::Start | SegmentPiece::End => {
                        let p = if piece == SegmentPiece::Start { p1 } else { p2 };
                        let pe = e.to_canonical(&p);
                        pe.x.abs() > 0.05 * e.a
                            && pe.y.abs() > 0.05 * e.b
                            && e.canonical_level(&pe) < -0.05
                    }
                };
                if stable && well {
                    let d_ok = res.value.norm() > 1e-3;
                    if d_ok {
                        let fd = fd_jacobian(&e, 2, &f);
                        assert_close(&restrict(&res.jacobian, 2), &fd, "segment (64)");
                        n_seg += 1;
                    }
                }
            }
        }
    }
    assert!(
        n_point > 300 && n_plane > 300 && n_seg > 300,
        "{n_point} {n_plane} {n_seg}"
    );
}

#[test]
fn focal_gradient_matches_finite_differences() {
    let mut r = rng(6);
    let mut tested = 0;
    for _ in 0..5000 {
        let dim = if r.random_bool(0.5) { 2 } else { 3 };
        let e = rand_ellipse(&mut r, dim);
        let zone = rand_zone(&mut r, dim, &e);
        let f = min_focal_sum(&zone, &e.x1, &e.x2);
        if (f.phi - (e.x1 - e.x2).norm()).abs() < 1e-3 {
            continue; // the zone meets the focal segment: phi = |x1 - x2|, checked elsewhere
        }
        let eps = 1e-6;
        let mut g = [0.0; 6];
        for k in 0..6 {
            if k % 3 >= dim {
                continue;
            }
            let (mut x1p, mut x2p, mut x1m, mut x2m) = (e.x1, e.x2, e.x1, e.x2);
            if k < 3 {
                x1p[k] += eps;
                x1m[k] -= eps
            } else {
                x2p[k - 3] += eps;
                x2m[k - 3] -= eps
            }
            g[k] = (min_focal_sum(&zone, &x1p, &x2p).phi - min_focal_sum(&zone, &x1m, &x2m).phi)
                / (2.0 * eps);
        }
        let gfd = nalgebra::SMatrix::<f64, 1, 6>::from_row_slice(&g);
        let mut ga = f.gradient;
        for k in 0..6 {
            if k % 3 >= dim {
                ga[k] = 0.0;
            }
        }
        // the minimizer may sit on a vertex (kink of the max over edges): skip non-smooth spots
        let rel = (ga - gfd).norm() / gfd.norm().max(1e-3);
        if rel > 1e-5 {
            let at_vertex = match &zone {
                Zone::Polygon(p) => p.vertices().iter().any(|v| (v - f.nearest).norm() < 1e-9),
                Zone::Box { min, max } => {
                    (0..3)
                        .filter(|&k| {
                            (f.nearest[k] - min[k]).abs() < 1e-9
                                || (f.nearest[k] - max[k]).abs() < 1e-9
                        })
                        .count()
                        >= 2
                }
                _ => false,
            };
            assert!(at_vertex, "focal gradient off by {rel:.2e} for {zone:?}");
            continue;
        }
        tested += 1;
    }
    assert!(tested > 2000, "{tested}");
}

// ---------------------------------------------------------------- membership

fn rand_zone(r: &mut ChaCha8Rng, dim: usize, e: &ReachabilityEllipse) -> Zone {
    let near = e.centre + rand_vec(r, dim, 2.0 * e.a);
    match r.random_range(0..4) {
        0 => Zone::Point(near),
        1 => {
            let n = rand_vec(r, dim, 1.0).normalize();
            Zone::Halfspace {
                normal: n,
                offset: n.dot(&near),
            }
        }
        _ if dim == 2 => {
            // a random convex polygon: sorted angles on a circle, or a box
            if r.random_bool(0.3) {
                let h = Vec3::new(r.random_range(0.1..1.5), r.random_range(0.1..1.5), 0.0);
                Zone::Polygon(
                    ConvexPolygon::rectangle(
                        [near.x - h.x, near.y - h.y],
                        [near.x + h.x, near.y + h.y],
                    )
                    .unwrap(),
                )
            } else {
                let k = r.random_range(3..9);
                let mut ang: Vec<f64> = (0..k)
                    .map(|_| r.random_range(0.0..std::f64::consts::TAU))
                    .collect();
                ang.sort_by(f64::total_cmp);
                let rad = r.random_range(0.2..1.5);
                let pts: Vec<[f64; 2]> = ang
                    .iter()
                    .map(|t| [near.x + rad * t.cos(), near.y + rad * t.sin()])
                    .collect();
                match ConvexPolygon::new(&pts) {
                    Ok(p) => Zone::Polygon(p),
                    Err(_) => Zone::Point(near),
                }
            }
        }
        _ => {
            let h = Vec3::new(
                r.random_range(0.1..1.5),
                r.random_range(0.1..1.5),
                r.random_range(0.1..1.5),
            );
            Zone::Box {
                min: near - h,
                max: near + h,
            }
        }
    }
}

/// Minimizes a convex function on [lo, hi]: dense samples, then ternary search around the best.
fn min_convex_1d(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let n = 64;
    let mut best = (f64::INFINITY, lo);
    for k in 0..=n {
        let t = lo + (hi - lo) * k as f64 / n as f64;
        let v = f(t);
        if v < best.0 {
            best = (v, t);
        }
    }
    let step = (hi - lo) / n as f64;
    let (mut a, mut b) = ((best.1 - step).max(lo), (best.1 + step).min(hi));
    for _ in 0..100 {
        let m1 = a + (b - a) / 3.0;
        let m2 = b - (b - a) / 3.0;
        if f(m1) < f(m2) {
            b = m2
        } else {
            a = m1
        }
    }
    best.0.min(f(0.5 * (a + b)))
}

/// Brute-force `min_{p ∈ Z} |p − x1| + |p − x2|`, with no use of the focal module's geometry.
fn brute_focal(zone: &Zone, x1: &Vec3, x2: &Vec3) -> f64 {
    let fs = |p: Vec3| (p - x1).norm() + (p - x2).norm();
    // the focal segment, densely sampled: any sample in the zone gives |x1 - x2|
    let seg_hit = (0..=2000).any(|k| zone.contains(&(x1 + (x2 - x1) * (k as f64 / 2000.0))));
    let c2 = (x1 - x2).norm();
    let on_boundary = match zone {
        Zone::Point(q) => fs(*q),
        Zone::Halfspace { normal, offset } => {
            // the boundary plane, parametrized around the foot of x1
            let n = normal.normalize();
            let base = x1 - n * (n.dot(x1) - offset / normal.norm());
            let u = if n.x.abs() < 0.9 {
                Vec3::x()
            } else {
                Vec3::y()
            };
            let u = (u - n * n.dot(&u)).normalize();
            let w = n.cross(&u);
            let span = 20.0 + 4.0 * (x1 - x2).norm();
            if n.z == 0.0 && x1.z == 0.0 && x2.z == 0.0 && (u.z == 0.0 || w.z == 0.0) {
                let dir = if u.z == 0.0 { u } else { w };
                min_convex_1d(&|t| fs(base + dir * t), -span, span)
            } else {
                min_convex_1d(
                    &|t| min_convex_1d(&|s| fs(base + u * t + w * s), -span, span),
                    -span,
                    span,
                )
            }
        }
        Zone::Polygon(p) => p
            .edges()
            .map(|(a, b)| min_convex_1d(&|t| fs(a + (b - a) * t), 0.0, 1.0))
            .fold(f64::INFINITY, f64::min),
        Zone::Box { min, max } => {
            let mut best = f64::INFINITY;
            for axis in 0..3 {
                let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                for &lvl in &[min[axis], max[axis]] {
                    let g = |t: f64, s: f64| {
                        let mut p = Vec3::zeros();
                        p[axis] = lvl;
                        p[i] = min[i] + (max[i] - min[i]) * t;
                        p[j] = min[j] + (max[j] - min[j]) * s;
                        fs(p)
                    };
                    best = best.min(min_convex_1d(
                        &|t| min_convex_1d(&|s| g(t, s), 0.0, 1.0),
                        0.0,
                        1.0,
                    ));
                }
            }
            best
        }
    };
    if seg_hit {
        c2.min(on_boundary)
    } else {
        on_boundary
    }
}

#[test]
fn paper_focal_and_brute_force_agree_on_membership() {
    let mut r = rng(7);
    let mut agreed = 0;
    let mut counted = [0usize; 2];
    let mut i = 0;
    while agreed < 10_000 {
        i += 1;
        let dim = if i % 3 == 0 { 3 } else { 2 };
        let e = rand_ellipse(&mut r, dim);
        let zone = rand_zone(&mut r, dim, &e);
        let bf = brute_focal(&zone, &e.x1, &e.x2);
        if (bf - 2.0 * e.a).abs() < 1e-9 * (1.0 + e.a)
            || ((bf - 2.0 * e.a).abs() < 1e-6 && !matches!(zone, Zone::Point(_)))
        {
            continue; // tie (the sampled minimum is accurate to ~1e-10 only)
        }
        let brute_clear = bf >= 2.0 * e.a;
        let focal_clear = min_focal_sum(&zone, &e.x1, &e.x2).phi >= 2.0 * e.a;
        let paper = paper_clear(&e, &zone);
        assert_eq!(
            focal_clear, brute_clear,
            "focal vs brute force on {zone:?}, {e:?}: brute {bf}"
        );
        assert_eq!(
            paper, brute_clear,
            "paper vs brute force on {zone:?}, {e:?}: brute {bf}"
        );
        counted[brute_clear as usize] += 1;
        agreed += 1;
    }
    assert!(counted[0] > 1000 && counted[1] > 1000, "{counted:?}");
}

#[test]
fn degenerate_inputs_stay_finite() {
    // a < c: the foci are farther apart than the reach (velocity constraint violated mid-ADMM)
    let e = ReachabilityEllipse::new(Vec3::zeros(), Vec3::new(4.0, 0.0, 0.0), 1.0);
    assert!(e.b_clamped && e.b.is_finite() && e.b > 0.0);
    for q in [
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(2.0, 1e-9, 0.0),
        Vec3::new(-1.0, 0.3, 0.0),
    ] {
        let res: ReachabilityResidual = point_residual(&e, &q);
        assert!(res.value.iter().all(|v| v.is_finite()));
        assert!(res.jacobian.iter().all(|v| v.is_finite()));
        let p = plane_residual(&e, &Vec3::new(1.0, 0.3, 0.0), 2.0);
        assert!(p
            .value
            .iter()
            .chain(p.jacobian.iter())
            .all(|v| v.is_finite()));
    }
    // x1 == x2: a circle; everything finite, projection on the circle
    let e = ReachabilityEllipse::new(Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 0.0), 2.0);
    let res = point_residual(&e, &Vec3::new(1.5, 1.0, 0.0));
    assert!((res.value - Vec3::new(1.5, 0.0, 0.0)).norm() < 1e-12);
    assert!(res.jacobian.iter().all(|v| v.is_finite()));
}

#[test]
fn planar_jacobians_equal_the_full_ones_in_the_plane() {
    let mut r = rng(8);
    for _ in 0..200 {
        let e = rand_ellipse(&mut r, 2);
        let q = e.centre + rand_vec(&mut r, 2, e.a);
        let planar = e.with_jacobian_dim(2);
        let full = point_residual(&e, &q).jacobian;
        let part = point_residual(&planar, &q).jacobian;
        let n = Vec3::new(0.3, 0.9, 0.0).normalize();
        let pf = plane_residual(&e, &n, n.dot(&e.centre) + 0.1).jacobian;
        let pp = plane_residual(&planar, &n, n.dot(&e.centre) + 0.1).jacobian;
        for k in [0, 1, 3, 4] {
            assert!((full.column(k) - part.column(k)).norm() < 1e-12);
            assert!((pf.column(k) - pp.column(k)).norm() < 1e-12);
        }
        for k in [2, 5] {
            assert_eq!(part.column(k).norm(), 0.0);
        }
    }
}

/// The shortest path's length over the visibility graph of every vertex of `obstacles` (no
/// vertex left out): the reference for [`VisibilityGraph`], which keeps only the vertices a
/// shortest path can bend round.
fn brute_force_shortest(
    g: &coplan::geometry::visibility::VisibilityGraph,
    obstacles: &[ConvexPolygon],
    a: &Vec3,
    b: &Vec3,
) -> Option<f64> {
    let mut nodes = vec![*a, *b];
    nodes.extend(obstacles.iter().flat_map(|p| p.vertices().iter().copied()));
    let n = nodes.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut done = vec![false; n];
    dist[0] = 0.0;
    while let Some(u) = (0..n)
        .filter(|&i| !done[i] && dist[i].is_finite())
        .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))
    {
        done[u] = true;
        for v in 0..n {
            if !done[v] && g.visible(&nodes[u], &nodes[v]) {
                dist[v] = dist[v].min(dist[u] + (nodes[u] - nodes[v]).norm());
            }
        }
    }
    dist[1].is_finite().then_some(dist[1])
}

/// Issue 26, class 6: the visibility graph leaves out the vertices no shortest path bends
/// round (reflex corners of an outline, vertices inside or on other parts, collinear ones), so
/// a many-sided outline is cheap; its shortest paths equal those over every vertex, on random
/// star outlines split as the loader splits them and on squares that touch at corners; and on
/// exact parts (which meet along shared edges) it never passes between two parts.
#[test]
fn visibility_graph_paths_equal_the_paths_over_every_vertex() {
    use coplan::geometry::decompose::overlapping_convex_parts;
    exact_parts_leave_no_corridor();
    use coplan::geometry::visibility::VisibilityGraph;
    let mut r = rng(26);
    let mut compared = 0;
    for case in 0..60 {
        let obstacles: Vec<ConvexPolygon> = if case % 3 == 2 {
            // unit squares on a grid, some touching at a corner (a pinch a path may pass
            // through); none share an edge (a zero-width corridor between them is not a path
            // round their union, and the graph no longer offers it)
            let mut at: Vec<(i32, i32)> = Vec::new();
            for _ in 0..8 {
                let c = (r.random_range(0..5), r.random_range(0..5));
                if at.iter().all(|d| (c.0 - d.0).abs() + (c.1 - d.1).abs() > 1) {
                    at.push(c);
                }
            }
            at.iter()
                .map(|&(x, y)| {
                    let (x, y) = (x as f64, y as f64);
                    ConvexPolygon::rectangle([x, y], [x + 1.0, y + 1.0]).unwrap()
                })
                .collect()
        } else {
            let k = r.random_range(6..40);
            let (cx, cy) = (r.random_range(1.5..3.5), r.random_range(1.5..3.5));
            let star: Vec<[f64; 2]> = (0..k)
                .map(|i| {
                    let a =
                        std::f64::consts::TAU * (i as f64 + r.random_range(0.0..0.5)) / k as f64;
                    let rad = r.random_range(0.3..1.4);
                    [cx + rad * a.cos(), cy + rad * a.sin()]
                })
                .collect();
            // as the loader splits outlines: parts grown to overlap, so no corridor runs
            // between them (exact parts meet along shared edges: the all-vertex graph would
            // pass between them)
            overlapping_convex_parts(&star).unwrap()
        };
        let g = VisibilityGraph::new(&obstacles, 0.0);
        let all: usize = obstacles.iter().map(|p| p.vertices().len()).sum();
        assert!(g.nodes().len() <= all);
        for _ in 0..8 {
            let mut free = || loop {
                let p = Vec3::new(r.random_range(-1.0..6.0), r.random_range(-1.0..6.0), 0.0);
                if obstacles.iter().all(|o| o.signed_distance(&p) > 1e-6) {
                    return p;
                }
            };
            let (a, b) = (free(), free());
            let want = brute_force_shortest(&g, &obstacles, &a, &b);
            let got = g.shortest_path(&a, &b).map(|(_, d)| d);
            match (want, got) {
                (Some(w), Some(d)) => {
                    assert!((w - d).abs() <= 1e-9 * (1.0 + w), "case {case}: {d} vs {w}");
                    compared += 1;
                }
                (None, None) => {}
                other => panic!("case {case}: {other:?}"),
            }
        }
    }
    assert!(compared > 300, "{compared}");
}

/// A wall split into exact parts that share an edge: the shortest path goes round the wall,
/// not along the shared edge through it.
fn exact_parts_leave_no_corridor() {
    use coplan::geometry::decompose::convex_parts;
    use coplan::geometry::visibility::VisibilityGraph;
    // an L: the corner square and two arms, cut into parts that meet along edges
    let l = [
        [0.0, 0.0],
        [3.0, 0.0],
        [3.0, 1.0],
        [1.0, 1.0],
        [1.0, 3.0],
        [0.0, 3.0],
    ];
    let parts = convex_parts(&l).unwrap();
    assert!(parts.len() >= 2);
    let g = VisibilityGraph::new(&parts, 0.0);
    let (a, b) = (Vec3::new(2.0, 1.5, 0.0), Vec3::new(-0.5, -0.5, 0.0));
    let (_, d) = g.shortest_path(&a, &b).unwrap();
    // round the arm's end (3, 1), (3, 0) or over the top (1, 3), (0, 3); never through the L
    let round = (a - Vec3::new(3.0, 1.0, 0.0)).norm() + 1.0 + (Vec3::new(3.0, 0.0, 0.0) - b).norm();
    let round2 = (a - Vec3::new(1.0, 3.0, 0.0)).norm()
        + (Vec3::new(1.0, 3.0, 0.0) - Vec3::new(0.0, 3.0, 0.0)).norm()
        + (Vec3::new(0.0, 3.0, 0.0) - b).norm();
    assert!(
        (d - round.min(round2)).abs() < 1e-9,
        "{d} vs {round} / {round2}"
    );
}
