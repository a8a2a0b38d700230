//! The convex decomposition of arbitrary vertex lists (pairs of f64 from the bytes), never a
//! panic: the exact parts never hold more area than the polygon (they do not overlap or stick
//! out), and the grown parts the loader uses cover every vertex and edge midpoint of it.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::geometry::decompose::{convex_parts, overlapping_convex_parts};
use coplan::geometry::Vec3;

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let pts: Vec<[f64; 2]> = data
        .chunks_exact(16)
        .take(64)
        .map(|c| {
            let x = f64::from_le_bytes(c[..8].try_into().unwrap());
            let y = f64::from_le_bytes(c[8..].try_into().unwrap());
            [x, y]
        })
        .filter(|p| p[0].is_finite() && p[1].is_finite() && p[0].abs() < 1e6 && p[1].abs() < 1e6)
        .collect();
    let area = |v: &[[f64; 2]]| {
        (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
            .abs()
            / 2.0
    };
    let scale = pts
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()))
        .fold(1.0, f64::max);
    if let Ok(parts) = convex_parts(&pts) {
        let total: f64 = parts
            .iter()
            .map(|p| area(&p.vertices().iter().map(|v| [v.x, v.y]).collect::<Vec<_>>()))
            .sum();
        let want = area(&pts);
        assert!(
            total <= want * (1.0 + 1e-9) + 1e-9 * scale * scale,
            "{total} vs {want}"
        );
    }
    if let Ok(grown) = overlapping_convex_parts(&pts) {
        let n = pts.len();
        for i in 0..n {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            for p in [a, [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]] {
                let q = Vec3::new(p[0], p[1], 0.0);
                let d = grown
                    .iter()
                    .map(|z| z.signed_distance(&q))
                    .fold(f64::INFINITY, f64::min);
                assert!(d <= 1e-9 * scale, "{p:?} is {d} outside every grown part");
            }
        }
    }
}
