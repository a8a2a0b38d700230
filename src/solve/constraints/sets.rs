//! Sets ζ that ADMM projects onto (3b). Each [`ProjectableSet`] projection is the exact
//! Euclidean nearest point; [`TightenedSet`] and [`WindowedBalls`] turn them into the
//! [`ConstraintSet`]s of the constraints.

use super::{ConstraintSet, WindowChoice};
use crate::geometry::{ConvexPolygon, Vec3};

/// A set you can project onto (OpEn's `Constraint`, Clarabel's cones).
pub trait ProjectableSet: Send + Sync {
    /// Replaces `v` by its nearest point in the set.
    fn project(&self, v: &mut [f64]);
    /// Euclidean distance from `v` to the set.
    fn distance(&self, v: &[f64]) -> f64 {
        let mut p = v.to_vec();
        self.project(&mut p);
        p.iter()
            .zip(v)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }
}

fn to_vec3(v: &[f64]) -> Vec3 {
    Vec3::new(
        v[0],
        v.get(1).copied().unwrap_or(0.0),
        v.get(2).copied().unwrap_or(0.0),
    )
}

fn write(v: &mut [f64], p: &Vec3) {
    for (k, x) in v.iter_mut().enumerate() {
        *x = p[k];
    }
}

/// The closed ball `{v : |v − c| ≤ r}`: `Π(v) = c + r (v − c)/|v − c|` when `|v − c| > r`, else `v`.
/// Degenerate: `r = 0` projects onto `c`.
#[derive(Clone, Debug)]
pub struct Ball {
    /// The centre `c`.
    pub centre: Vec3,
    /// The radius `r ≥ 0`.
    pub radius: f64,
}

/// The nearest point of the closed ball `{p : |p − c| ≤ r}` to `v` (see [`Ball`]).
pub fn project_onto_ball(v: &Vec3, centre: &Vec3, radius: f64) -> Vec3 {
    let d = v - centre;
    let n = d.norm();
    if n <= radius {
        *v
    } else if n == 0.0 {
        *centre
    } else {
        centre + d * (radius / n)
    }
}

impl ProjectableSet for Ball {
    fn project(&self, v: &mut [f64]) {
        let p = project_onto_ball(&to_vec3(v), &self.centre, self.radius);
        write(v, &p);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        ((to_vec3(v) - self.centre).norm() - self.radius).max(0.0)
    }
}

/// The half-line `[lower, ∞)` (scalar): `Π(v) = max(v, lower)`.
#[derive(Clone, Debug)]
pub struct HalfLine {
    /// The lower end.
    pub lower: f64,
}

impl ProjectableSet for HalfLine {
    fn project(&self, v: &mut [f64]) {
        v[0] = v[0].max(self.lower);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        (self.lower - v[0]).max(0.0)
    }
}

/// The origin `{0}`: `Π(v) = 0` (the paper's (32), (53), (66)).
#[derive(Clone, Debug)]
pub struct Origin;

impl ProjectableSet for Origin {
    fn project(&self, v: &mut [f64]) {
        v.iter_mut().for_each(|x| *x = 0.0);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        v.iter().map(|x| x * x).sum::<f64>().sqrt()
    }
}

/// The inside of the workspace shrunk by a margin: a convex polygon (its edges moved inwards by
/// `margin`) or a box (`[min + m, max − m]`). Projection onto a convex polygon: the point itself
/// if inside, else the nearest point of its boundary. Degenerate: if the margin empties the
/// polygon, the unshrunk one is used.
#[derive(Clone, Debug)]
pub enum InsideRegion {
    /// A convex polygon (2-D, or the vertical prism over it in 3-D).
    Polygon(ConvexPolygon),
    /// An axis-aligned box.
    Box {
        /// The lower corner.
        min: Vec3,
        /// The upper corner.
        max: Vec3,
    },
}

impl InsideRegion {
    /// The polygon with its edges moved inwards by `margin` (the polygon itself if that empties
    /// it).
    pub fn shrunk_polygon(poly: &ConvexPolygon, margin: f64) -> Self {
        // the edge offset lives with the polygon (`ConvexPolygon::offset`)
        match poly.offset(-margin) {
            Ok(p) if margin > 0.0 => InsideRegion::Polygon(p),
            _ => InsideRegion::Polygon(poly.clone()),
        }
    }
}

impl InsideRegion {
    fn nearest(&self, p: &Vec3) -> Vec3 {
        match self {
            InsideRegion::Polygon(poly) => {
                let q = poly.nearest_point(p);
                Vec3::new(q.x, q.y, p.z)
            }
            InsideRegion::Box { min, max } => p.sup(min).inf(max),
        }
    }
}

impl ProjectableSet for InsideRegion {
    fn project(&self, v: &mut [f64]) {
        let q = self.nearest(&to_vec3(v));
        write(v, &q);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        let p = to_vec3(v);
        (self.nearest(&p) - p).norm()
    }
}

/// A convex set ζ as a constraint uses it: ADMM projects onto `tightened` (the set shrunk by
/// the security margin), and the violation is `scale ·` the distance to `exact`.
#[derive(Clone, Debug)]
pub struct TightenedSet<S> {
    /// The set projected onto.
    pub tightened: S,
    /// The set the plan must meet.
    pub exact: S,
    /// Converts the distance to `exact` into metres (1 unless `D` is not in metres).
    pub scale: f64,
}

impl<S: ProjectableSet> TightenedSet<S> {
    /// A set projected onto `tightened`, measured against `exact` in `D`'s own units.
    pub fn new(tightened: S, exact: S) -> Self {
        Self {
            tightened,
            exact,
            scale: 1.0,
        }
    }
}

impl<S: ProjectableSet> ConstraintSet for TightenedSet<S> {
    fn project(&mut self, v: &mut [f64]) {
        self.tightened.project(v)
    }
    fn violation(&self, v: &[f64]) -> f64 {
        self.scale * self.exact.distance(v)
    }
    fn is_convex(&self) -> bool {
        true
    }
}

/// The union of balls `ζ = ∪_b {v : |v_b − c| ≤ r}` over the 3-row blocks `v_b` of `v` (one
/// block per step of a window): "some step of the window is within `r` of `c`".
///
/// ζ is nonconvex. Its nearest point moves the block nearest its ball onto the ball
/// ([`project_onto_ball`]) and leaves the others. The projection moves the *chosen* block
/// ([`WindowChoice`]): that is the nearest point whenever the choice is the nearest block,
/// and it keeps the choice stable while ADMM converges (the choice moves only when another
/// block is nearer by more than the hysteresis). ADMM projects onto the ball of radius
/// `tightened`; the violation is the distance to the union of balls of radius `radius`.
/// Degenerate: `r = 0` projects the chosen block onto `c`; an empty `v` is left unchanged.
#[derive(Clone, Debug)]
pub struct WindowedBalls {
    /// The centre `c` (a waypoint or sensor position; the origin for a co-observation).
    pub centre: Vec3,
    /// The radius the plan must meet.
    pub radius: f64,
    /// The radius projected onto (`radius` shrunk by the margin).
    pub tightened: f64,
    /// The chosen block.
    pub choice: WindowChoice,
}

impl WindowedBalls {
    fn block(v: &[f64], b: usize) -> Vec3 {
        Vec3::new(v[3 * b], v[3 * b + 1], v[3 * b + 2])
    }

    /// The distance of block `b` to the ball of radius `radius` about `centre`.
    fn block_distance(v: &[f64], b: usize, centre: &Vec3, radius: f64) -> f64 {
        ((Self::block(v, b) - centre).norm() - radius).max(0.0)
    }
}

impl ConstraintSet for WindowedBalls {
    fn project(&mut self, v: &mut [f64]) {
        let blocks = v.len() / 3;
        if blocks == 0 {
            return;
        }
        let (c, r) = (self.centre, self.tightened);
        self.choice
            .update(blocks, |b| Self::block_distance(v, b, &c, r));
        let b = self.choice.chosen();
        let p = project_onto_ball(&Self::block(v, b), &self.centre, r);
        v[3 * b..3 * b + 3].copy_from_slice(p.as_slice());
    }
    fn violation(&self, v: &[f64]) -> f64 {
        (0..v.len() / 3)
            .map(|b| Self::block_distance(v, b, &self.centre, self.radius))
            .fold(f64::INFINITY, f64::min)
    }
    fn is_convex(&self) -> bool {
        false
    }
    fn window(&self) -> Option<&WindowChoice> {
        Some(&self.choice)
    }
    fn window_mut(&mut self) -> Option<&mut WindowChoice> {
        Some(&mut self.choice)
    }
}

/// The nearest pair to `(p, q)` in the pair ball `P_r = {(p, q) ∈ R³ × R³ : |p − q| ≤ r}`:
/// "two points within `r` of each other", the split form of a co-observation.
///
/// With `m = (p + q)/2` and `d = p − q`, `|p|² + |q|² = 2|m|² + |d|²/2`: the squared distance
/// separates into a term in `m` and one in `d`, and `P_r` constrains only `d`. The nearest
/// pair keeps the midpoint and projects the difference onto the ball of radius `r`
/// ([`project_onto_ball`]): `d' = d r/|d|` when `|d| > r`, and `p' = m + d'/2`, `q' = m − d'/2`
/// (each point moves `(|d| − r)/2` towards the other). The distance to `P_r` is
/// `(|d| − r)⁺/√2`. Degenerate: `r = 0` puts both at the midpoint; `|d| ≤ r` (including
/// `p = q`) leaves the pair.
pub fn project_onto_pair_ball(p: &Vec3, q: &Vec3, radius: f64) -> (Vec3, Vec3) {
    let d = p - q;
    let n = d.norm();
    if n <= radius {
        return (*p, *q);
    }
    let m = (p + q) * 0.5;
    let half = d * (0.5 * radius / n);
    (m + half, m - half)
}

/// The pair ball `P_r` of [`project_onto_pair_ball`], over 6-vectors `[p; q]`.
#[derive(Clone, Debug)]
pub struct PairBall {
    /// The radius `r ≥ 0`.
    pub radius: f64,
}

impl ProjectableSet for PairBall {
    fn project(&self, v: &mut [f64]) {
        let (p, q) = (to_vec3(&v[..3]), to_vec3(&v[3..6]));
        let (p, q) = project_onto_pair_ball(&p, &q, self.radius);
        write(&mut v[..3], &p);
        write(&mut v[3..6], &q);
    }
    fn distance(&self, v: &[f64]) -> f64 {
        ((to_vec3(&v[..3]) - to_vec3(&v[3..6])).norm() - self.radius).max(0.0)
            / std::f64::consts::SQRT_2
    }
}

/// The union of pair balls `ζ = ∪_b {v : |p_b − q_b| ≤ r}` over the 6-row blocks
/// `v_b = [p_b; q_b]` of `v` (one block per step of a window): "at some step of the window the
/// two agents are within `r`", written on the two agents' points themselves rather than on
/// their difference, so that its map touches each agent's points on rows of their own (the
/// per-agent split of the x-update, [`super::coobservation::CoObservationForm::Split`]).
///
/// As [`WindowedBalls`]: nonconvex; the projection moves the *chosen* block
/// ([`WindowChoice`]) onto its pair ball ([`project_onto_pair_ball`], radius `tightened`) and
/// leaves the others, which is the nearest point whenever the chosen block is the nearest.
/// The violation is in metres of separation, as the difference form measures it:
/// `min_b (|p_b − q_b| − radius)⁺` (√2 times the Euclidean distance to the set). Degenerate:
/// an empty `v` is left unchanged.
#[derive(Clone, Debug)]
pub struct WindowedPairBalls {
    /// The radius the plan must meet.
    pub radius: f64,
    /// The radius projected onto.
    pub tightened: f64,
    /// The chosen block.
    pub choice: WindowChoice,
}

impl WindowedPairBalls {
    fn separation(v: &[f64], b: usize) -> f64 {
        (to_vec3(&v[6 * b..6 * b + 3]) - to_vec3(&v[6 * b + 3..6 * b + 6])).norm()
    }
}

impl ConstraintSet for WindowedPairBalls {
    fn project(&mut self, v: &mut [f64]) {
        let blocks = v.len() / 6;
        if blocks == 0 {
            return;
        }
        let r = self.tightened;
        // blocks compared by their separation beyond the radius, as the difference form
        // compares them (the same choices, the same hysteresis)
        self.choice
            .update(blocks, |b| (Self::separation(v, b) - r).max(0.0));
        let b = self.choice.chosen();
        PairBall { radius: r }.project(&mut v[6 * b..6 * b + 6]);
    }
    fn violation(&self, v: &[f64]) -> f64 {
        (0..v.len() / 6)
            .map(|b| (Self::separation(v, b) - self.radius).max(0.0))
            .fold(f64::INFINITY, f64::min)
    }
    fn is_convex(&self) -> bool {
        false
    }
    fn window(&self) -> Option<&WindowChoice> {
        Some(&self.choice)
    }
    fn window_mut(&mut self) -> Option<&mut WindowChoice> {
        Some(&mut self.choice)
    }
}
