//! The convex decomposition of non-convex polygons against brute force: on random simple
//! polygons (star-shaped and rectilinear), the parts are convex, their areas add up to the
//! polygon's, a random point is inside the polygon (crossing-number test) exactly when it is
//! inside some part, no point is inside two parts, and there are at most `2r + 1` parts for `r`
//! reflex vertices (the Hertel-Mehlhorn bound).

use coplan::geometry::decompose::convex_parts;
use coplan::geometry::{ConvexPolygon, Vec3};
use rand::{Rng, SeedableRng};

type P2 = [f64; 2];

fn area(v: &[P2]) -> f64 {
    (0..v.len())
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

fn part_area(p: &ConvexPolygon) -> f64 {
    let v: Vec<P2> = p.vertices().iter().map(|q| [q.x, q.y]).collect();
    area(&v)
}

/// Crossing-number point-in-polygon test, independent of the decomposition.
fn inside(poly: &[P2], p: P2) -> bool {
    let mut c = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                c = !c;
            }
        }
    }
    c
}

fn distance_to_boundary(poly: &[P2], p: P2) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t =
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

fn reflex_count(poly: &[P2]) -> usize {
    let ccw = area(poly) > 0.0;
    let n = poly.len();
    (0..n)
        .filter(|&i| {
            let (a, b, c) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
            let cr = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            if ccw {
                cr < 0.0
            } else {
                cr > 0.0
            }
        })
        .count()
}

/// Vertices at sorted random angles (no gap of half a turn or more, so the origin sees every
/// edge) and random radii: simple by construction.
fn star(rng: &mut impl Rng) -> Vec<P2> {
    let n = rng.random_range(4..40);
    let angles = loop {
        let mut a: Vec<f64> = (0..n)
            .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
            .collect();
        a.sort_by(f64::total_cmp);
        a.dedup_by(|x, y| (*x - *y).abs() < 1e-3);
        let wrap = a[0] + std::f64::consts::TAU - a[a.len() - 1];
        let widest = a.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max);
        if a.len() >= 3 && widest < 0.95 * std::f64::consts::PI {
            break a;
        }
    };
    let mut v: Vec<P2> = angles
        .iter()
        .map(|&t| {
            let r = rng.random_range(0.2..3.0);
            [r * t.cos(), r * t.sin()]
        })
        .collect();
    if rng.random_bool(0.5) {
        v.reverse();
    }
    v
}

/// The outline of a random "skyline" of cells: columns of random heights on a unit grid (a
/// rectilinear polygon, as occupancy maps give, with many collinear and aligned vertices).
fn skyline(rng: &mut impl Rng) -> Vec<P2> {
    let w = rng.random_range(2..12);
    let heights: Vec<i32> = (0..w).map(|_| rng.random_range(1..6)).collect();
    let mut v: Vec<P2> = vec![[0.0, 0.0], [w as f64, 0.0]];
    for x in (0..w).rev() {
        let h = heights[x] as f64;
        v.push([(x + 1) as f64, h]);
        v.push([x as f64, h]);
    }
    // drop the repeated corners where neighbouring columns have equal height
    let mut out: Vec<P2> = Vec::new();
    for p in v {
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    if out.first() == out.last() {
        out.pop();
    }
    out
}

fn check(poly: &[P2], rng: &mut impl Rng) {
    let parts = convex_parts(poly).unwrap_or_else(|e| panic!("{e}: {poly:?}"));
    let total: f64 = parts.iter().map(part_area).sum();
    let want = area(poly).abs();
    assert!(
        (total - want).abs() <= 1e-9 * want,
        "areas {total} vs {want}"
    );
    assert!(
        parts.len() <= 2 * reflex_count(poly) + 1,
        "{} parts",
        parts.len()
    );
    let (lo, hi) = poly
        .iter()
        .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        });
    for _ in 0..400 {
        let p = [
            rng.random_range(lo[0]..hi[0]),
            rng.random_range(lo[1]..hi[1]),
        ];
        if distance_to_boundary(poly, p) < 1e-9 {
            continue;
        }
        let q = Vec3::new(p[0], p[1], 0.0);
        let strictly_in = parts
            .iter()
            .filter(|c| c.signed_distance(&q) < -1e-9)
            .count();
        let in_some = parts.iter().any(|c| c.signed_distance(&q) <= 1e-9);
        assert_eq!(inside(poly, p), in_some, "point {p:?} of {poly:?}");
        assert!(strictly_in <= 1, "point {p:?} inside {strictly_in} parts");
    }
}

#[test]
fn random_star_polygons_decompose_exactly() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..300 {
        let poly = star(&mut rng);
        check(&poly, &mut rng);
    }
}

#[test]
fn random_rectilinear_polygons_decompose_exactly() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..300 {
        let poly = skyline(&mut rng);
        check(&poly, &mut rng);
    }
}

/// L, U and T outlines rotated at random and rounded to 1e-6 m (as scenario files carry them):
/// rounding leaves vertices almost collinear, and thin slivers between them. The grown parts
/// that the loader uses must still cover the polygon and stay within `√2 δ` of it (bevelled
/// corners; a plain offset's acute corners reach much farther).
#[test]
fn rounded_outlines_give_covering_grown_parts() {
    use coplan::geometry::decompose::{overlapping_convex_parts, PART_OVERLAP};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for case in 0..300 {
        let (w, h): (f64, f64) = (rng.random_range(0.5..3.0), rng.random_range(0.5..3.0));
        let th = rng.random_range(0.05..w.min(h) / 3.0);
        let local: Vec<P2> = match case % 3 {
            0 => vec![[0.0, 0.0], [w, 0.0], [w, th], [th, th], [th, h], [0.0, h]],
            1 => vec![
                [0.0, 0.0],
                [w, 0.0],
                [w, h],
                [w - th, h],
                [w - th, th],
                [th, th],
                [th, h],
                [0.0, h],
            ],
            _ => vec![
                [0.0, 0.0],
                [w, 0.0],
                [w, th],
                [(w + th) / 2.0, th],
                [(w + th) / 2.0, h],
                [(w - th) / 2.0, h],
                [(w - th) / 2.0, th],
                [0.0, th],
            ],
        };
        let (s, c) = rng.random_range(0.0..std::f64::consts::TAU).sin_cos();
        let (cx, cy) = (rng.random_range(0.0..10.0), rng.random_range(0.0..10.0));
        let round = |v: f64| (v * 1e6).round() / 1e6;
        let poly: Vec<P2> = local
            .iter()
            .map(|q| {
                [
                    round(cx + c * q[0] - s * q[1]),
                    round(cy + s * q[0] + c * q[1]),
                ]
            })
            .collect();
        let parts = overlapping_convex_parts(&poly).unwrap_or_else(|e| panic!("{e}: {poly:?}"));
        let (lo, hi) = poly
            .iter()
            .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            });
        let delta = PART_OVERLAP * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        for p in &parts {
            for v in p.vertices() {
                let outside = if inside(&poly, [v.x, v.y]) {
                    0.0
                } else {
                    distance_to_boundary(&poly, [v.x, v.y])
                };
                assert!(
                    outside <= 2.0 * delta * 1.01,
                    "case {case}: a vertex {outside} m out"
                );
            }
        }
        for _ in 0..300 {
            let p = [
                cx + rng.random_range(-3.5..3.5),
                cy + rng.random_range(-3.5..3.5),
            ];
            if inside(&poly, p) {
                let q = Vec3::new(p[0], p[1], 0.0);
                assert!(
                    parts.iter().any(|z| z.signed_distance(&q) <= 0.0),
                    "case {case}: {p:?} uncovered"
                );
            }
        }
    }
}
