//! Every projection of the ADMM sets lands in its set and is the nearest point (brute force on
//! random inputs), and the obstacle constraint's face projection leaves the grown obstacle.

use coplan::geometry::{ConvexPolygon, Vec3, Zone};
use coplan::solve::constraints::obstacle::OutsideObstacle;
use coplan::solve::constraints::separation::{project_outside_ball, OutsideBall};
use coplan::solve::constraints::sets::{
    project_onto_pair_ball, Ball, HalfLine, InsideRegion, Origin, PairBall, ProjectableSet,
    WindowedBalls, WindowedPairBalls,
};
use coplan::solve::constraints::{ConstraintSet, WindowChoice};
use rand::{Rng, SeedableRng};

fn rng() -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(41)
}

fn projected(set: &dyn ProjectableSet, v: &[f64]) -> Vec<f64> {
    let mut p = v.to_vec();
    set.project(&mut p);
    p
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn ball_halfline_and_origin_projections_are_nearest() {
    let mut r = rng();
    for _ in 0..2000 {
        let c = Vec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        let radius = r.random_range(0.0..2.0);
        let ball = Ball { centre: c, radius };
        let v: Vec<f64> = (0..3).map(|_| r.random_range(-4.0..4.0)).collect();
        let p = projected(&ball, &v);
        let pv = Vec3::new(p[0], p[1], p[2]);
        assert!((pv - c).norm() <= radius + 1e-12, "in the ball");
        assert!(ball.distance(&p) <= 1e-12);
        // no sampled point of the ball is nearer
        for _ in 0..200 {
            let dir = Vec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            );
            if dir.norm() > 1.0 {
                continue;
            }
            let q = c + dir * radius;
            assert!(dist(&v, q.as_slice()) >= dist(&v, &p) - 1e-12);
        }
        let lower = r.random_range(-1.0..1.0);
        let x = [r.random_range(-3.0..3.0)];
        let h = projected(&HalfLine { lower }, &x);
        assert_eq!(h[0], x[0].max(lower), "the nearest point of [lower, ∞)");
        assert_eq!(projected(&Origin, &v), vec![0.0; 3]);
    }
}

#[test]
fn inside_region_projection_is_nearest_point_of_the_polygon_or_box() {
    let mut r = rng();
    for _ in 0..500 {
        let k = r.random_range(3..8);
        let mut ang: Vec<f64> = (0..k)
            .map(|_| r.random_range(0.0..std::f64::consts::TAU))
            .collect();
        ang.sort_by(f64::total_cmp);
        let pts: Vec<[f64; 2]> = ang.iter().map(|t| [2.0 * t.cos(), 1.5 * t.sin()]).collect();
        let Ok(poly) = ConvexPolygon::new(&pts) else {
            continue;
        };
        let region = InsideRegion::Polygon(poly.clone());
        let v = [r.random_range(-4.0..4.0), r.random_range(-4.0..4.0), 0.0];
        let p = projected(&region, &v);
        let pv = Vec3::new(p[0], p[1], 0.0);
        assert!(poly.signed_distance(&pv) <= 1e-12, "in the polygon");
        // brute force: a grid over the polygon's bounding box
        let mut best = f64::INFINITY;
        for i in 0..=120 {
            for j in 0..=120 {
                let q = Vec3::new(
                    -2.0 + 4.0 * i as f64 / 120.0,
                    -1.5 + 3.0 * j as f64 / 120.0,
                    0.0,
                );
                if poly.contains(&q) {
                    best = best.min(dist(&v, q.as_slice()));
                }
            }
        }
        assert!(
            dist(&v, &p) <= best + 1e-12,
            "nearest: {} vs sampled {best}",
            dist(&v, &p)
        );
        let boxed = InsideRegion::Box {
            min: Vec3::new(-1.0, -1.0, 0.0),
            max: Vec3::new(1.0, 2.0, 3.0),
        };
        let w = [
            r.random_range(-3.0..3.0),
            r.random_range(-3.0..3.0),
            r.random_range(-3.0..3.0),
        ];
        let b = projected(&boxed, &w);
        let expected = [
            w[0].clamp(-1.0, 1.0),
            w[1].clamp(-1.0, 2.0),
            w[2].clamp(0.0, 3.0),
        ];
        assert_eq!(b, expected);
    }
}

/// The polygon's nearest point searches only the edges `p` is beyond, and its signed distance
/// inside is the nearest edge line's: both equal the search over every edge (and a dense
/// sample of the boundary) on random polygons, with collinear vertices and needle-sharp
/// corners among them, from points inside, outside and near the boundary.
#[test]
fn polygon_nearest_point_and_signed_distance_equal_the_search_over_every_edge() {
    let mut r = rng();
    let mut outside = 0;
    for case in 0..2000 {
        let k = r.random_range(3..9);
        let mut ang: Vec<f64> = (0..k)
            .map(|_| r.random_range(0.0..std::f64::consts::TAU))
            .collect();
        ang.sort_by(f64::total_cmp);
        let (ax, ay) = (r.random_range(0.1..3.0), r.random_range(0.01..3.0));
        let mut pts: Vec<[f64; 2]> = ang.iter().map(|t| [ax * t.cos(), ay * t.sin()]).collect();
        if case % 5 == 0 {
            // a collinear vertex in the middle of the first edge
            let (a, b) = (pts[0], pts[1]);
            pts.insert(1, [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]);
        }
        let Ok(poly) = ConvexPolygon::new(&pts) else {
            continue;
        };
        let v = if case % 3 == 0 {
            // near a vertex or an edge, on either side
            let w = poly.vertices()[r.random_range(0..poly.vertices().len())];
            w + Vec3::new(
                r.random_range(-1e-3..1e-3),
                r.random_range(-1e-3..1e-3),
                0.0,
            )
        } else {
            Vec3::new(r.random_range(-5.0..5.0), r.random_range(-5.0..5.0), 0.0)
        };
        let every_edge = poly.nearest_boundary_point(&v);
        let boundary = (every_edge - v).norm();
        let sampled = poly
            .edges()
            .flat_map(|(a, b)| (0..=200).map(move |i| a + (b - a) * (i as f64 / 200.0)))
            .map(|q| (q - v).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            boundary <= sampled + 1e-12,
            "case {case}: {boundary} vs {sampled}"
        );
        let sd = poly.signed_distance(&v);
        if poly.contains(&v) {
            assert_eq!(poly.nearest_point(&v), v, "case {case}: inside");
            assert!(
                (sd + boundary).abs() <= 1e-12,
                "case {case}: {sd} vs −{boundary}"
            );
        } else {
            outside += 1;
            let q = poly.nearest_point(&v);
            assert!(
                ((q - v).norm() - boundary).abs() <= 1e-12,
                "case {case}: {} vs {boundary}",
                (q - v).norm()
            );
            assert!(
                (sd - boundary).abs() <= 1e-12,
                "case {case}: {sd} vs {boundary}"
            );
        }
    }
    assert!(outside > 500, "only {outside} outside points");
}

#[test]
fn the_obstacle_face_projection_leaves_the_grown_obstacle() {
    let mut r = rng();
    let square = ConvexPolygon::rectangle([0.0, 0.0], [1.0, 1.0]).unwrap();
    let zone = Zone::Polygon(square);
    for _ in 0..1000 {
        let at = Vec3::new(r.random_range(-2.0..3.0), r.random_range(-2.0..3.0), 0.0);
        if zone.contains(&at) {
            continue;
        }
        let margin = r.random_range(0.0..0.2);
        let mut c = OutsideObstacle::new(zone.clone(), &at, margin);
        let mut v = [r.random_range(-1.0..2.0), r.random_range(-1.0..2.0), 0.0];
        c.project(&mut v);
        let p = Vec3::new(v[0], v[1], 0.0);
        assert!(
            zone.signed_distance(&p) >= margin - 1e-12,
            "outside the grown obstacle: {}",
            zone.signed_distance(&p)
        );
        assert_eq!(c.violation(&v), 0.0);
    }
}

#[test]
fn the_windowed_ball_projection_is_the_nearest_point_of_the_union() {
    // with no hysteresis the choice moves to the nearest block, so the projection is the
    // nearest point of the union of balls; brute force: the nearest point moving one block
    let mut r = rng();
    for _ in 0..2000 {
        let blocks = r.random_range(1..6);
        let centre = Vec3::new(r.random_range(-1.0..1.0), r.random_range(-1.0..1.0), 0.0);
        let radius = r.random_range(0.0..1.5);
        let mut set = WindowedBalls {
            centre,
            radius,
            tightened: radius,
            choice: WindowChoice::new(r.random_range(0..blocks), 0.0),
        };
        let v: Vec<f64> = (0..3 * blocks)
            .map(|k| {
                if k % 3 == 2 {
                    0.0
                } else {
                    r.random_range(-4.0..4.0)
                }
            })
            .collect();
        let mut p = v.clone();
        set.project(&mut p);
        assert!(set.violation(&p) <= 1e-12, "lands in the union");
        let best = (0..blocks)
            .map(|b| {
                let q = Vec3::new(v[3 * b], v[3 * b + 1], v[3 * b + 2]);
                ((q - centre).norm() - radius).max(0.0)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (dist(&v, &p) - best).abs() <= 1e-9,
            "nearest: moved {} where {best} suffices",
            dist(&v, &p)
        );
        // only the chosen block moved
        let moved = (0..blocks)
            .filter(|b| (0..3).any(|k| p[3 * b + k] != v[3 * b + k]))
            .count();
        assert!(moved <= 1);
        // a locked choice does not move, and projects that block
        let mut locked = WindowChoice::new(0, 0.0);
        locked.lock();
        let mut set = WindowedBalls {
            choice: locked,
            ..set
        };
        let mut q = v.clone();
        set.project(&mut q);
        assert_eq!(set.choice.chosen(), 0);
        assert!(set.choice.is_locked());
    }
}

/// The separation set `{v : |v| ≥ r}`: the projection lands in it (on the sphere when it moves
/// `v`), is no farther than any sampled point of the set, and keeps the plane in 2-D.
#[test]
fn the_outside_ball_projection_is_the_nearest_point_outside() {
    let mut r = rng();
    let mut moved = 0;
    for i in 0..2000 {
        let radius = r.random_range(0.0..2.0);
        let planar = i % 2 == 0;
        let z = |r: &mut rand_chacha::ChaCha8Rng| {
            if planar {
                0.0
            } else {
                r.random_range(-2.0..2.0)
            }
        };
        let v = Vec3::new(
            r.random_range(-2.0..2.0),
            r.random_range(-2.0..2.0),
            z(&mut r),
        );
        let p = project_outside_ball(&v, radius, &Vec3::x());
        assert!(p.norm() >= radius * (1.0 - 1e-12), "outside the ball");
        if v.norm() >= radius {
            assert_eq!(p, v, "a point outside stays");
        } else {
            moved += 1;
            assert!((p.norm() - radius).abs() <= 1e-12, "onto the sphere");
        }
        if planar {
            assert_eq!(p.z, 0.0, "stays in the plane");
        }
        for _ in 0..200 {
            let q = Vec3::new(
                r.random_range(-4.0..4.0),
                r.random_range(-4.0..4.0),
                z(&mut r),
            );
            if q.norm() >= radius {
                assert!(
                    (q - v).norm() >= (p - v).norm() - 1e-12,
                    "a nearer point outside: {q:?}"
                );
            }
        }
        // the set's projection and violation agree with the function
        let mut set = OutsideBall::new(radius, radius, &Vec3::y());
        let mut w = [v.x, v.y, v.z];
        set.project(&mut w);
        assert!((Vec3::new(w[0], w[1], w[2]) - p).norm() <= 1e-12 || v.norm() == 0.0);
        assert!(set.violation(&w) <= 1e-12);
        assert!((set.violation(&[v.x, v.y, v.z]) - (radius - v.norm()).max(0.0)).abs() <= 1e-12);
    }
    assert!(moved > 200, "only {moved} projections moved");
    // degenerate: at the origin the fallback direction decides
    assert_eq!(
        project_outside_ball(&Vec3::zeros(), 2.0, &Vec3::y()),
        Vec3::new(0.0, 2.0, 0.0)
    );
}

/// A random point of the cube `[-h, h]³` (z = 0 when `planar`).
fn random_point(r: &mut impl Rng, h: f64, planar: bool) -> Vec3 {
    let z = if planar { 0.0 } else { r.random_range(-h..h) };
    Vec3::new(r.random_range(-h..h), r.random_range(-h..h), z)
}

/// The pair ball `{(p, q) : |p − q| ≤ r}` (the split co-observation): the projection lands in
/// it, keeps the midpoint, is no farther than any sampled pair of the set (pairs near the
/// answer and pairs anywhere), and its distance is `(|p − q| − r)⁺ / √2`.
#[test]
fn the_pair_ball_projection_is_the_nearest_pair() {
    let mut r = rng();
    for trial in 0..2000 {
        let planar = trial % 2 == 0;
        let (p, q) = (
            random_point(&mut r, 3.0, planar),
            random_point(&mut r, 3.0, planar),
        );
        let radius = if trial % 10 == 0 {
            0.0
        } else {
            r.random_range(0.0..2.5)
        };
        let (pp, qq) = project_onto_pair_ball(&p, &q, radius);
        assert!((pp - qq).norm() <= radius + 1e-12, "in the set");
        assert!(((pp + qq) - (p + q)).norm() <= 1e-12, "the midpoint stays");
        if planar {
            assert!(pp.z == 0.0 && qq.z == 0.0, "stays in the plane");
        }
        let v: Vec<f64> = p.iter().chain(q.iter()).copied().collect();
        let moved = dist(&v, &[pp.as_slice(), qq.as_slice()].concat());
        let expected = ((p - q).norm() - radius).max(0.0) / std::f64::consts::SQRT_2;
        assert!(
            (moved - expected).abs() <= 1e-12,
            "{moved} against {expected}"
        );
        let set = PairBall { radius };
        assert!((set.distance(&v) - expected).abs() <= 1e-12);
        assert_eq!(projected(&set, &v), [pp.as_slice(), qq.as_slice()].concat());
        // brute force: sampled pairs of the set, near the answer and anywhere
        for k in 0..300 {
            let scale = if k % 2 == 0 { 0.3 } else { 3.0 };
            let a = pp + random_point(&mut r, scale, planar);
            let mut b = a + random_point(&mut r, 1.0, planar);
            let d = b - a;
            if d.norm() > radius {
                b = a + d * (radius / d.norm().max(1e-300));
            }
            let w = [a.as_slice(), b.as_slice()].concat();
            assert!(dist(&v, &w) >= moved - 1e-12, "a sampled pair is nearer");
        }
    }
}

/// The windowed pair balls: with no hysteresis the projection is the nearest point of the
/// union (the block nearest its pair ball moved, the others left), and the violation is the
/// difference form's (`WindowedBalls` about the origin on `p − q`) block by block.
#[test]
fn the_windowed_pair_ball_projection_is_the_nearest_point_of_the_union() {
    let mut r = rng();
    for _ in 0..2000 {
        let blocks = r.random_range(1..6);
        let radius = r.random_range(0.0..1.5);
        let mut set = WindowedPairBalls {
            radius,
            tightened: radius,
            choice: WindowChoice::new(r.random_range(0..blocks), 0.0),
        };
        let pairs: Vec<(Vec3, Vec3)> = (0..blocks)
            .map(|_| {
                (
                    random_point(&mut r, 3.0, true),
                    random_point(&mut r, 3.0, true),
                )
            })
            .collect();
        let v: Vec<f64> = pairs
            .iter()
            .flat_map(|(p, q)| p.iter().chain(q.iter()).copied().collect::<Vec<_>>())
            .collect();
        let differences: Vec<f64> = pairs
            .iter()
            .flat_map(|(p, q)| (p - q).iter().copied().collect::<Vec<_>>())
            .collect();
        let difference_form = WindowedBalls {
            centre: Vec3::zeros(),
            radius,
            tightened: radius,
            choice: WindowChoice::new(0, 0.0),
        };
        assert!((set.violation(&v) - difference_form.violation(&differences)).abs() <= 1e-12);
        let mut w = v.clone();
        set.project(&mut w);
        assert!(set.violation(&w) <= 1e-12, "lands in the union");
        let best = pairs
            .iter()
            .map(|(p, q)| ((p - q).norm() - radius).max(0.0) / std::f64::consts::SQRT_2)
            .fold(f64::INFINITY, f64::min);
        assert!(
            (dist(&v, &w) - best).abs() <= 1e-9,
            "nearest: moved {} where {best} suffices",
            dist(&v, &w)
        );
        let moved = (0..blocks)
            .filter(|b| (0..6).any(|k| w[6 * b + k] != v[6 * b + k]))
            .count();
        assert!(moved <= 1, "one block moves");
    }
}
