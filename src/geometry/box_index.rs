//! A uniform grid over the `x, y` footprints of zones' bounding boxes, to find the zones near a
//! query box without visiting them all (a warehouse has hundreds of racks; a fleet of 100 robots
//! over 400 steps has 40,000 segments).
//!
//! The grid's cell is the mean footprint edge of the boxes (at least 1/1024 of the extent), so
//! that a box covers a few cells; each cell lists the boxes whose footprint overlaps it. A
//! query visits the cells the query box overlaps and returns every box whose footprint overlaps
//! the query's, sorted. Zones without a bounding box (half-spaces) are returned by every query.
//! The test is conservative in `z` (footprints only): a caller filters exactly afterwards.

use super::{Vec3, Zone};

/// The `x, y` footprints of some zones' boxes, bucketed in a uniform grid.
#[derive(Clone, Debug)]
pub struct BoxIndex {
    /// Each zone's box (`None`: unbounded, in every answer).
    boxes: Vec<Option<(Vec3, Vec3)>>,
    origin: (f64, f64),
    cell: f64,
    nx: usize,
    ny: usize,
    /// Per cell (row-major), the boxes whose footprint overlaps it.
    cells: Vec<Vec<usize>>,
    unbounded: Vec<usize>,
    /// The footprint of every box together.
    extent: (Vec3, Vec3),
}

/// A zone's bounding box (`None` for a half-space).
pub fn zone_box(z: &Zone) -> Option<(Vec3, Vec3)> {
    match z {
        Zone::Polygon(p) => Some(p.bounding_box()),
        Zone::Box { min, max } => Some((*min, *max)),
        Zone::Point(p) => Some((*p, *p)),
        Zone::Halfspace { .. } => None,
    }
}

impl BoxIndex {
    /// The index of `zones`' boxes.
    pub fn new<'a>(zones: impl IntoIterator<Item = &'a Zone>) -> Self {
        let boxes: Vec<Option<(Vec3, Vec3)>> = zones.into_iter().map(zone_box).collect();
        let bounded: Vec<&(Vec3, Vec3)> = boxes.iter().flatten().collect();
        let unbounded = (0..boxes.len()).filter(|&i| boxes[i].is_none()).collect();
        let Some(&&(lo0, hi0)) = bounded.first() else {
            return Self {
                boxes,
                origin: (0.0, 0.0),
                cell: 1.0,
                nx: 0,
                ny: 0,
                cells: Vec::new(),
                unbounded,
                extent: (Vec3::zeros(), Vec3::zeros()),
            };
        };
        let (lo, hi) = bounded
            .iter()
            .fold((lo0, hi0), |(l, h), (a, b)| (l.inf(a), h.sup(b)));
        let extent = (hi.x - lo.x).max(hi.y - lo.y).max(1e-9);
        let mean_edge = bounded
            .iter()
            .map(|(a, b)| 0.5 * ((b.x - a.x) + (b.y - a.y)))
            .sum::<f64>()
            / bounded.len() as f64;
        let cell = mean_edge.max(extent / 1024.0);
        let nx = ((hi.x - lo.x) / cell).floor() as usize + 1;
        let ny = ((hi.y - lo.y) / cell).floor() as usize + 1;
        let mut index = Self {
            boxes,
            origin: (lo.x, lo.y),
            cell,
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
            unbounded,
            extent: (lo, hi),
        };
        for i in 0..index.boxes.len() {
            if let Some((a, b)) = index.boxes[i] {
                let (x0, y0, x1, y1) = index.cell_range(&a, &b);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        index.cells[y * nx + x].push(i);
                    }
                }
            }
        }
        index
    }

    /// The cells `(x0, y0, x1, y1)` (inclusive, clamped to the grid) that `[lo, hi]` overlaps.
    fn cell_range(&self, lo: &Vec3, hi: &Vec3) -> (usize, usize, usize, usize) {
        let at = |v: f64, o: f64, n: usize| {
            (((v - o) / self.cell).floor().max(0.0) as usize).min(n.saturating_sub(1))
        };
        (
            at(lo.x, self.origin.0, self.nx),
            at(lo.y, self.origin.1, self.ny),
            at(hi.x, self.origin.0, self.nx),
            at(hi.y, self.origin.1, self.ny),
        )
    }

    /// The footprint of every bounded zone's box together (zero without one).
    pub fn extent(&self) -> (Vec3, Vec3) {
        self.extent
    }

    /// Zone `i`'s bounding box (`None`: unbounded).
    pub fn bounding_box(&self, i: usize) -> Option<&(Vec3, Vec3)> {
        self.boxes[i].as_ref()
    }

    /// The zones whose box footprint overlaps `[lo, hi]` (and every unbounded zone), sorted
    /// and without repeats, into `out` (cleared first).
    pub fn overlapping(&self, lo: &Vec3, hi: &Vec3, out: &mut Vec<usize>) {
        out.clear();
        let (elo, ehi) = self.extent;
        if self.nx > 0 && lo.x <= elo.x && lo.y <= elo.y && hi.x >= ehi.x && hi.y >= ehi.y {
            // the query covers every box
            out.extend(0..self.boxes.len());
            return;
        }
        if self.nx == 0 || lo.x > hi.x || lo.y > hi.y {
            out.extend_from_slice(&self.unbounded);
            return;
        }
        let overlaps =
            |(a, b): &(Vec3, Vec3)| a.x <= hi.x && b.x >= lo.x && a.y <= hi.y && b.y >= lo.y;
        let (x0, y0, x1, y1) = self.cell_range(lo, hi);
        if (x1 - x0 + 1) * (y1 - y0 + 1) > self.boxes.len() {
            // more cells to visit than boxes (a large query over a few small obstacles, as a
            // trust region over a fleet's lanes): the plain scan, already in order
            let boxes = self.boxes.iter().enumerate();
            out.extend(
                boxes
                    .filter(|(_, b)| b.as_ref().is_none_or(overlaps))
                    .map(|(i, _)| i),
            );
            return;
        }
        out.extend_from_slice(&self.unbounded);
        for y in y0..=y1 {
            for x in x0..=x1 {
                for &i in &self.cells[y * self.nx + x] {
                    let bounds = self.boxes[i].as_ref().expect("bucketed boxes are bounded");
                    if overlaps(bounds) {
                        out.push(i);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// The zones whose box footprint comes within `r` of the segment `[p, q]`'s box.
    pub fn near_segment(&self, p: &Vec3, q: &Vec3, r: f64, out: &mut Vec<usize>) {
        let pad = Vec3::new(r, r, 0.0);
        self.overlapping(&(p.inf(q) - pad), &(p.sup(q) + pad), out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// On random boxes, points and a half-space, every query returns exactly the zones whose
    /// footprint overlaps the query box (brute force), sorted; also on a few small boxes far
    /// apart, where most queries cover more cells than there are boxes (the plain scan).
    #[test]
    fn queries_match_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut zones = Vec::new();
        for _ in 0..300 {
            let (x, y) = (rng.random_range(-50.0..50.0), rng.random_range(-20.0..20.0));
            let (w, h) = (rng.random_range(0.1..6.0), rng.random_range(0.1..6.0));
            zones.push(Zone::Box {
                min: Vec3::new(x, y, 0.0),
                max: Vec3::new(x + w, y + h, 1.0),
            });
        }
        let unbounded = [
            Zone::Point(Vec3::new(3.0, 4.0, 0.0)),
            Zone::Halfspace {
                normal: Vec3::new(0.0, 0.0, 1.0),
                offset: 10.0,
            },
        ];
        zones.extend(unbounded.iter().cloned());
        let few: Vec<Zone> = (0..6)
            .map(|k| Zone::Box {
                min: Vec3::new(-60.0 + 20.0 * k as f64, 0.0, 0.0),
                max: Vec3::new(-59.8 + 20.0 * k as f64, 0.2, 1.0),
            })
            .chain(unbounded.iter().cloned())
            .collect();
        let mut out = Vec::new();
        for (zones, radius) in [(&zones, 8.0), (&few, 20.0)] {
            let index = BoxIndex::new(zones.iter());
            for _ in 0..500 {
                let p = Vec3::new(
                    rng.random_range(-70.0..70.0),
                    rng.random_range(-30.0..30.0),
                    0.0,
                );
                let q = p + Vec3::new(
                    rng.random_range(-5.0..5.0),
                    rng.random_range(-5.0..5.0),
                    0.0,
                );
                let r = rng.random_range(0.0..radius);
                index.near_segment(&p, &q, r, &mut out);
                let (lo, hi) = (p.inf(&q), p.sup(&q));
                let expected: Vec<usize> = (0..zones.len())
                    .filter(|&i| match zone_box(&zones[i]) {
                        None => true,
                        Some((a, b)) => {
                            a.x <= hi.x + r && b.x >= lo.x - r && a.y <= hi.y + r && b.y >= lo.y - r
                        }
                    })
                    .collect();
                assert_eq!(out, expected);
            }
            // a query over everything (a trust region spanning the world) returns every zone
            index.overlapping(&Vec3::repeat(-1e9), &Vec3::repeat(1e9), &mut out);
            assert_eq!(out, (0..zones.len()).collect::<Vec<_>>());
        }
    }
}
