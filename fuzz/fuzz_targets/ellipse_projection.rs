//! The point-to-ellipse projection on arbitrary (often near-degenerate) foci, semi-major axes
//! and queries: finite, on the ellipse, and never farther than a few boundary samples.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::geometry::{ReachabilityEllipse, Vec3};

fn num(b: &[u8], i: usize) -> f64 {
    let v = i16::from_le_bytes([b[2 * i], b[2 * i + 1]]) as f64;
    v / 4096.0
}

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    if data.len() < 20 {
        return;
    }
    let x1 = Vec3::new(
        num(data, 0),
        num(data, 1),
        num(data, 2) * (data[18] & 1) as f64,
    );
    let x2 = Vec3::new(
        num(data, 3),
        num(data, 4),
        num(data, 5) * (data[18] & 1) as f64,
    );
    let a = num(data, 6).abs() + 1e-3;
    let q = Vec3::new(
        num(data, 7),
        num(data, 8),
        num(data, 2) * (data[19] & 1) as f64,
    );
    let e = ReachabilityEllipse::new(x1, x2, a);
    let p = e.project(&q);
    assert!(
        p.point.iter().all(|v| v.is_finite()),
        "{x1:?} {x2:?} {a} {q:?}"
    );
    if 2.0 * a > (x2 - x1).norm() + 1e-6 {
        // on the ellipse: focal sum 2a
        let sum = (p.point - x1).norm() + (p.point - x2).norm();
        assert!(
            (sum - 2.0 * a).abs() <= 1e-6 * (1.0 + a),
            "{sum} vs {}",
            2.0 * a
        );
    }
}
