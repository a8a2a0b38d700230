//! The verifier's own broad phase: an agent's trajectory cut into runs of [`RUN_STEPS`] steps,
//! each with the bounding box of its points, so that a check against one obstacle visits only
//! the runs that can decide it. Without it the audit evaluated every (agent, step, obstacle)
//! triple twice, once for the worst margin and once for the segments: 23.5 M signed distances
//! for 100 drones × 400 steps among 588 towers, and billions for a warehouse of thousands of
//! racks.
//!
//! Both answers are exactly those of the full scan (a test compares them):
//! - *The worst margin* `min_j d(p_j)` with `d` the zone's signed distance: for every point `p`
//!   of a run's box `B`, `d(p) ≥ g(B) = dist(B, box(Z))` (the distance between the run's box and
//!   the zone's bounding box; in `x, y` only for a polygon, a vertical prism), because outside
//!   `Z` the signed distance is the Euclidean distance to `Z`, which contains no point nearer
//!   than its box, and inside it is `≤ 0 ≤ g`. Runs are visited by increasing `g`, and the
//!   search stops at the first run whose `g` exceeds the best value found; among equal values
//!   the first step wins, as in the scan.
//! - *Segments through an obstacle*: a segment that enters a zone meets its bounding box, and
//!   it lies in its run's box (both endpoints are points of the run), so only the runs whose
//!   box meets the zone's (`g = 0`) hold one.
//!
//! A half-space has no bounding box: its runs all have `g = −∞` (every point is evaluated).

use crate::geometry::box_index::zone_box;
use crate::geometry::{Vec3, Zone};

/// Steps per run: 16 keeps a run's box within a few top-speed steps of its points, and the
/// runs of a 400-step trajectory at 25.
pub(crate) const RUN_STEPS: usize = 16;

/// One run: points `first..=last` (the last shared with the next run) and their box.
struct Run {
    first: usize,
    last: usize,
    lo: Vec3,
    hi: Vec3,
}

/// A trajectory's runs, each with its box.
pub(crate) struct TrajectoryRuns {
    runs: Vec<Run>,
}

/// A zone with its bounding box, for [`TrajectoryRuns`]' bounds.
pub(crate) struct BoundedZone<'a> {
    zone: &'a Zone,
    bounds: Option<(Vec3, Vec3)>,
}

impl<'a> BoundedZone<'a> {
    /// `zone` and its bounding box.
    pub(crate) fn new(zone: &'a Zone) -> Self {
        Self {
            zone,
            bounds: zone_box(zone),
        }
    }

    /// A lower bound of the zone's distance from `p` (its signed distance, or the distance
    /// from any of its points): [`BoundedZone::gap`] of the point.
    pub(crate) fn distance_bound(&self, p: &Vec3) -> f64 {
        self.gap(p, p)
    }

    /// A lower bound of the zone's signed distance over the box `[lo, hi]`: the distance
    /// between that box and the zone's (`x, y` only for a polygon); `−∞` for a half-space.
    fn gap(&self, lo: &Vec3, hi: &Vec3) -> f64 {
        let Some((zlo, zhi)) = &self.bounds else {
            return f64::NEG_INFINITY;
        };
        let axes = if matches!(self.zone, Zone::Polygon(_)) {
            2
        } else {
            3
        };
        (0..axes)
            .map(|k| (zlo[k] - hi[k]).max(lo[k] - zhi[k]).max(0.0).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

impl TrajectoryRuns {
    /// The runs of trajectory `t` (at least one point).
    pub(crate) fn new(t: &[Vec3]) -> Self {
        let last_point = t.len().saturating_sub(1);
        let runs = (0..last_point.max(1))
            .step_by(RUN_STEPS)
            .map(|first| {
                let last = (first + RUN_STEPS).min(last_point);
                let (lo, hi) = t[first..=last]
                    .iter()
                    .fold((t[first], t[first]), |(l, h), p| (l.inf(p), h.sup(p)));
                Run {
                    first,
                    last,
                    lo,
                    hi,
                }
            })
            .collect();
        Self { runs }
    }

    /// The least of `value(j)` over the points of `t` and its first step, where `value` is at
    /// least the zone's signed distance bound of [`BoundedZone::gap`] (the audit's margin: the
    /// signed distance, or less inside): `(min_j value(j), first j attaining it)`, exactly the
    /// full scan's answer. `order` is a buffer (its contents are replaced).
    pub(crate) fn worst(
        &self,
        zone: &BoundedZone,
        order: &mut Vec<(f64, usize)>,
        value: impl Fn(usize) -> f64,
    ) -> (f64, usize) {
        order.clear();
        order.extend(
            self.runs
                .iter()
                .enumerate()
                .map(|(r, run)| (zone.gap(&run.lo, &run.hi), r)),
        );
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut best = (f64::INFINITY, 0);
        for &(gap, r) in order.iter() {
            // a run whose every point is farther than the best value: so are all later ones
            // (equal values may still come from an earlier step)
            if gap > best.0 {
                break;
            }
            let run = &self.runs[r];
            for j in run.first..=run.last {
                let v = value(j);
                if v < best.0 || (v == best.0 && j < best.1) {
                    best = (v, j);
                }
            }
        }
        best
    }

    /// The segments `j → j + 1` that may enter `zone`: those of the runs whose box meets the
    /// zone's bounding box, in increasing `j`.
    pub(crate) fn segments_near<'s>(
        &'s self,
        zone: &'s BoundedZone,
    ) -> impl Iterator<Item = usize> + 's {
        self.runs
            .iter()
            .filter(|run| zone.gap(&run.lo, &run.hi) <= 0.0)
            .flat_map(|run| run.first..run.last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::polygon::ConvexPolygon;
    use rand::{Rng, SeedableRng};

    fn random_zone(rng: &mut impl Rng) -> Zone {
        let c = Vec3::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            0.0,
        );
        match rng.random_range(0..4) {
            0 => Zone::Point(c + Vec3::new(0.0, 0.0, rng.random_range(-1.0..1.0))),
            1 => {
                let h = Vec3::new(
                    rng.random_range(0.1..2.0),
                    rng.random_range(0.1..2.0),
                    rng.random_range(0.1..2.0),
                );
                Zone::Box {
                    min: c - h,
                    max: c + h,
                }
            }
            2 => {
                let n = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    0.0,
                );
                Zone::Halfspace {
                    normal: n / n.norm().max(1e-9),
                    offset: rng.random_range(2.0..8.0),
                }
            }
            _ => {
                let r = rng.random_range(0.2..2.0);
                let vertices: Vec<[f64; 2]> = (0..5)
                    .map(|k| {
                        let t = k as f64 * std::f64::consts::TAU / 5.0;
                        [c.x + r * t.cos(), c.y + r * t.sin()]
                    })
                    .collect();
                Zone::Polygon(ConvexPolygon::new(&vertices).expect("convex"))
            }
        }
    }

    /// The worst margin and the segments near a zone found through the runs are exactly the
    /// full scan's, over random walks (2-D and 3-D, lengths around the run size) and random
    /// zones of every kind; values are rounded up to a grid (never below the bound) so that
    /// ties between steps occur.
    #[test]
    fn runs_give_the_full_scans_answers() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(19);
        let mut pruned = 0;
        for case in 0..400 {
            let n = [1, 2, 16, 17, 18, 33, 100][case % 7];
            let dim3 = case % 2 == 0;
            let mut p = Vec3::new(
                rng.random_range(-6.0..6.0),
                rng.random_range(-6.0..6.0),
                0.0,
            );
            let t: Vec<Vec3> = (0..n)
                .map(|_| {
                    let step = Vec3::new(
                        rng.random_range(-0.5..0.5),
                        rng.random_range(-0.5..0.5),
                        if dim3 {
                            rng.random_range(-0.5..0.5)
                        } else {
                            0.0
                        },
                    );
                    p += step;
                    p
                })
                .collect();
            let runs = TrajectoryRuns::new(&t);
            let zone = random_zone(&mut rng);
            let bounded = BoundedZone::new(&zone);
            let value = |j: usize| (zone.signed_distance(&t[j]) * 4.0).ceil() / 4.0;
            let mut scan = (f64::INFINITY, 0);
            for j in 0..n {
                if value(j) < scan.0 {
                    scan = (value(j), j);
                }
            }
            let evaluated = std::cell::Cell::new(0);
            let found = runs.worst(&bounded, &mut Vec::new(), |j| {
                evaluated.set(evaluated.get() + 1);
                value(j)
            });
            assert_eq!(found, scan, "case {case}: {zone:?}");
            pruned += usize::from(evaluated.get() < n);
            let near: Vec<usize> = runs.segments_near(&bounded).collect();
            for j in 0..n.saturating_sub(1) {
                if zone.segment_intersects(&t[j], &t[j + 1]) {
                    assert!(near.contains(&j), "case {case}: segment {j} missed");
                }
            }
            assert!(near.windows(2).all(|w| w[0] < w[1]), "case {case}: order");
        }
        assert!(pruned > 50, "the bound pruned only {pruned} of 400 cases");
    }
}
