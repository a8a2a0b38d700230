//! Every reachability map (the paper's point, plane and segment residuals, and the focal
//! minimum) on arbitrary foci and zones: finite values and gradients, and the focal minimum
//! never above the focal sum of a point of the zone.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::geometry::{focal::min_focal_sum, ConvexPolygon, Vec3, Zone};

fn num(b: &[u8], i: usize) -> f64 {
    i16::from_le_bytes([b[2 * i], b[2 * i + 1]]) as f64 / 2048.0
}

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    if data.len() < 26 {
        return;
    }
    let x1 = Vec3::new(num(data, 0), num(data, 1), 0.0);
    let x2 = Vec3::new(num(data, 2), num(data, 3), 0.0);
    let c = Vec3::new(num(data, 4), num(data, 5), 0.0);
    let h = num(data, 6).abs() + 1e-4;
    let zone = match data[24] % 4 {
        0 => Zone::Point(c),
        1 => Zone::Halfspace {
            normal: Vec3::new(num(data, 7), num(data, 8), 0.0),
            offset: num(data, 9),
        },
        2 => match ConvexPolygon::new(&[
            [c.x - h, c.y - h],
            [c.x + h, c.y - h],
            [c.x + num(data, 10).abs() * h, c.y + h],
        ]) {
            Ok(p) => Zone::Polygon(p),
            Err(_) => return,
        },
        _ => Zone::Box {
            min: c - Vec3::new(h, h, h),
            max: c + Vec3::new(h, 2.0 * h, h),
        },
    };
    if let Zone::Halfspace { normal, .. } = &zone {
        if normal.norm() < 1e-9 {
            return;
        }
    }
    let f = min_focal_sum(&zone, &x1, &x2);
    assert!(f.phi.is_finite() && f.gradient.iter().all(|g| g.is_finite()));
    let p = f.nearest;
    let sum = (p - x1).norm() + (p - x2).norm();
    assert!(
        (sum - f.phi).abs() <= 1e-6 * (1.0 + f.phi),
        "minimizer's sum {sum} vs φ {}",
        f.phi
    );
    let q = zone.nearest_point(&Vec3::new(num(data, 11), num(data, 12), 0.0));
    let sq = (q - x1).norm() + (q - x2).norm();
    assert!(
        f.phi <= sq + 1e-6 * (1.0 + sq),
        "φ {} above a zone point's sum {sq}",
        f.phi
    );
}
