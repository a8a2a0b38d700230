//! Floors: straight walls across the field with doors where the planted paths cross them (the
//! [`Family::Floors`](super::Family::Floors) family).
//!
//! A wall is the slab `|u − c| ≤ th/2` across the whole field (`u` the coordinate across it, `v`
//! along it). Every planted segment that comes within `th/2 + clearance` of the line `u = c`
//! blocks the `v`-range it covers inside that band, widened by the clearance on both sides; the
//! doors are the union of these ranges and the wall is built from the pieces between them. A
//! point outside the band is more than `clearance` from the wall in `u`, and a point inside it
//! is at least `clearance` from every piece in `v`, so every planted segment clears the wall by
//! the clearance: the planted plan stays feasible.
//!
//! A piece may turn at its ends into an L (one arm) or a U (two arms on the same side, a ward
//! behind a door): arms are kept only when the shape as the loader splits it still clears every
//! planted segment (checked with the same sampled distance as the other obstacles); otherwise
//! the piece stays straight.

use super::{round6, Params, Shape, World};
use crate::geometry::Vec3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// One wall across the field: `u = c` across `x` (vertical) or `y` (horizontal).
struct Wall {
    vertical: bool,
    c: f64,
    /// Half its thickness.
    h: f64,
}

impl Wall {
    /// `(u, v)` of a point.
    fn local(&self, q: &Vec3) -> (f64, f64) {
        if self.vertical {
            (q.x, q.y)
        } else {
            (q.y, q.x)
        }
    }

    /// The point at `(u, v)`, rounded as a file writes it.
    fn point(&self, u: f64, v: f64) -> [f64; 2] {
        if self.vertical {
            [round6(u), round6(v)]
        } else {
            [round6(v), round6(u)]
        }
    }

    /// The `v`-range the segment `a`–`b` covers within `band` of the line, if it enters the band.
    fn blocked(&self, a: &Vec3, b: &Vec3, band: f64) -> Option<(f64, f64)> {
        let ((ua, va), (ub, vb)) = (self.local(a), self.local(b));
        let (lo, hi) = (self.c - band, self.c + band);
        // the parameter range with u(s) in [lo, hi]
        let (s0, s1) = if (ub - ua).abs() < 1e-12 {
            if ua < lo || ua > hi {
                return None;
            }
            (0.0, 1.0)
        } else {
            let (t0, t1) = ((lo - ua) / (ub - ua), (hi - ua) / (ub - ua));
            (t0.min(t1).max(0.0), t0.max(t1).min(1.0))
        };
        if s0 > s1 {
            return None;
        }
        let (v0, v1) = (va + (vb - va) * s0, va + (vb - va) * s1);
        Some((v0.min(v1), v0.max(v1)))
    }
}

/// The complement of the union of `blocked` in `[0, len]`: the pieces of wall, each at least
/// `min_len` long.
fn pieces(mut blocked: Vec<(f64, f64)>, len: f64, min_len: f64) -> Vec<(f64, f64)> {
    blocked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut from = 0.0;
    for (lo, hi) in blocked {
        if lo > from && lo.min(len) - from >= min_len {
            out.push((from, lo.min(len)));
        }
        from = f64::max(from, hi);
    }
    if len - from >= min_len {
        out.push((from, len));
    }
    out
}

impl World {
    /// Adds `p.walls` walls with doors at the planted crossings (see the module doc).
    pub(super) fn place_walls(&mut self, p: &Params, rng: &mut ChaCha8Rng) {
        for _ in 0..p.walls {
            let vertical = rng.random_bool(0.5);
            let (across, along) = if vertical {
                (self.extent.x, self.extent.y)
            } else {
                (self.extent.y, self.extent.x)
            };
            let wall = Wall {
                vertical,
                c: rng.random_range(0.25..0.75) * across,
                h: rng.random_range(0.08..0.2),
            };
            let band = wall.h + p.clearance;
            let mut blocked = Vec::new();
            for t in &self.traj {
                for w in t.windows(2) {
                    if let Some((v0, v1)) = wall.blocked(&w[0], &w[1], band) {
                        blocked.push((v0 - p.clearance, v1 + p.clearance));
                    }
                }
            }
            for (v0, v1) in pieces(blocked, along, 0.2) {
                let shape = self.wall_piece(&wall, v0, v1, p, rng);
                self.obstacles.push(shape);
            }
        }
    }

    /// A piece of `wall` from `v0` to `v1`: with arms (L or U) when they clear the paths.
    fn wall_piece(&self, wall: &Wall, v0: f64, v1: f64, p: &Params, rng: &mut ChaCha8Rng) -> Shape {
        let (c, h) = (wall.c, wall.h);
        let th = 2.0 * h;
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let arm = rng.random_range(0.5..2.0);
        let tip = c + side * arm;
        let near = c - side * h;
        let far = c + side * h;
        let long = v1 - v0;
        let u_shape = long > 3.0 * th && rng.random_bool(0.4);
        let l_shape = long > 2.0 * th && rng.random_bool(0.6);
        let local: Option<Vec<(f64, f64)>> = if u_shape {
            Some(vec![
                (near, v0),
                (tip, v0),
                (tip, v0 + th),
                (far, v0 + th),
                (far, v1 - th),
                (tip, v1 - th),
                (tip, v1),
                (near, v1),
            ])
        } else if l_shape {
            Some(vec![
                (near, v0),
                (far, v0),
                (far, v1 - th),
                (tip, v1 - th),
                (tip, v1),
                (near, v1),
            ])
        } else {
            None
        };
        if let Some(local) = local {
            let v: Vec<[f64; 2]> = local.iter().map(|&(u, vv)| wall.point(u, vv)).collect();
            let shape = Shape::Outline(v);
            let clear = super::shape_zones(&shape)
                .iter()
                .all(|z| self.clearance_to_paths(z) >= p.clearance);
            if clear {
                return shape;
            }
        }
        let (a, b) = (wall.point(c - h, v0), wall.point(c + h, v1));
        Shape::Box(
            Vec3::new(a[0].min(b[0]), a[1].min(b[1]), 0.0),
            Vec3::new(a[0].max(b[0]), a[1].max(b[1]), 0.0),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_are_the_complement_of_the_doors() {
        let p = pieces(
            vec![(2.0, 3.0), (2.5, 4.0), (7.0, 7.1), (9.9, 11.0)],
            10.0,
            0.2,
        );
        assert_eq!(p, vec![(0.0, 2.0), (4.0, 7.0), (7.1, 9.9)]);
        // a piece shorter than the least length is dropped (the gap joins the door)
        let q = pieces(vec![(1.0, 2.0), (2.1, 3.0)], 5.0, 0.2);
        assert_eq!(q, vec![(0.0, 1.0), (3.0, 5.0)]);
    }

    #[test]
    fn a_segment_blocks_the_range_it_covers_inside_the_band() {
        let w = Wall {
            vertical: true,
            c: 5.0,
            h: 0.1,
        };
        let (a, b) = (Vec3::new(4.0, 1.0, 0.0), Vec3::new(6.0, 3.0, 0.0));
        let (v0, v1) = w.blocked(&a, &b, 0.5).expect("it crosses");
        assert!((v0 - 1.5).abs() < 1e-12 && (v1 - 2.5).abs() < 1e-12);
        let far = (Vec3::new(1.0, 1.0, 0.0), Vec3::new(2.0, 3.0, 0.0));
        assert!(w.blocked(&far.0, &far.1, 0.5).is_none());
    }
}
