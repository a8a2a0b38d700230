//! The reachability ellipse (ellipsoid) of the paper's Definition 3 and §III-B, eqs. (18)-(20),
//! and the point-to-ellipse projection of §IV-A, eqs. (21)-(30), with its differential with
//! respect to the foci (Proposition 3), derived here by the implicit function theorem.

use super::{foci_direction, FociJacobian, HouseholderRotation, Mat3, Vec3};

/// Lower bound on the minor semi-axis, relative to `a` (docs/paper-errata.md item 4).
///
/// While ADMM iterates, the velocity constraint may be violated and the foci may be farther
/// apart than `2a`, so `b = √(a² − c²)` is not real. We clamp `b ≥ B_FLOOR · a`: the ellipse then
/// degenerates continuously into a needle along the focal segment, `D(x)` stays finite and
/// continuous, and `∂b/∂x = 0` on the clamped side.
pub const B_FLOOR: f64 = 1e-6;

/// `E(x1, x2, a) = { p : |p − x1| + |p − x2| < 2a }` (Definition 3, corrected: the paper prints
/// `d(x̃ + x2)` for `d(x̃, x2)`). The region is *open*: a zone touching the boundary is allowed.
///
/// Canonical frame (18)-(20): `p^E = H (p − o)`, `p = H p^E + o`, with `o = (x1 + x2)/2`,
/// `H = H(ν_F, e_1)` and `ν_F = σ (x2 − x1)/|x2 − x1|` (the paper's (19) normalizes by `|ν_F|`; it
/// means `|ν'_F|`). The sign `σ = ±1` makes the first component of `ν_F` non-negative, so that
/// `|ν_F + e_1| ≥ √2` and `H` is well conditioned (docs/paper-errata.md item 3); the ellipse is symmetric, so
/// the sign changes nothing but the labelling of the foci. In this frame the ellipse is
/// `p^Eᵀ Q p^E < 1`, `Q = diag(a⁻², b⁻², b⁻²)` (24)-(25), with the foci at `∓σ c e_1` (the paper's
/// (23) puts `x1` at `+c e_1`, which is the image of `x2`: another sign slip).
///
/// Degenerate cases: `c = 0` (coincident foci) is a ball, `H` is taken for `ν_F = e_1` and its
/// differential is zero (by symmetry the world-frame projection does not depend on the rotation);
/// `a < c` clamps `b` (see [`B_FLOOR`]).
#[derive(Clone, Copy, Debug)]
pub struct ReachabilityEllipse {
    /// The first focus (the observed position at `t1`).
    pub x1: Vec3,
    /// The second focus (the observed position at `t2`).
    pub x2: Vec3,
    /// Semi-major axis `a = vmax (t2 − t1)/2`.
    pub a: f64,
    /// Half the focal distance, `c = |x2 − x1|/2`.
    pub c: f64,
    /// Semi-minor axis `b = √(a² − c²)`, clamped below by `B_FLOOR · a`.
    pub b: f64,
    /// Whether `b` was clamped.
    pub b_clamped: bool,
    /// The centre `o = (x1 + x2)/2`.
    pub centre: Vec3,
    /// The unit major-axis direction `ν_F` (oriented, see above).
    pub nu_f: Vec3,
    /// The orientation sign `σ`: `ν_F = σ (x2 − x1)/|x2 − x1|`.
    pub sigma: f64,
    rotation: HouseholderRotation,
    /// `M` of (14) for this ellipse, zero when `c = 0`.
    m: Mat3,
    /// Coordinates of each focus that Jacobians are computed for (2 for planar problems).
    jacobian_dim: usize,
}

/// The result of projecting a point onto the boundary of a [`ReachabilityEllipse`].
#[derive(Clone, Copy, Debug)]
pub struct EllipseProjection {
    /// The nearest boundary point, world frame.
    pub point: Vec3,
    /// The query point in the canonical frame, `q^E = H (q − o)`.
    pub query_canonical: Vec3,
    /// The nearest boundary point in the canonical frame.
    pub point_canonical: Vec3,
    /// The Lagrange multiplier `s` of (26)-(27): `q_p^E = (I + s Q)⁻¹ q^E`. Negative inside.
    pub s: f64,
    /// Whether the query lies in the open ellipse.
    pub inside: bool,
    /// Which formula produced the point (for the differential).
    branch: ProjectionBranch,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum ProjectionBranch {
    /// `q_p = S(s) q` with `F(s) = 0` (28): the generic case, including points on the axes where
    /// the same formula holds.
    Multiplier,
    /// The query is on the major axis, inside, closer to the centre than the evolute's cusp: the
    /// nearest point is off the axis, `s = −b²` and `S` is singular.
    InsideOnMajorAxis,
}

impl ReachabilityEllipse {
    /// The reachability ellipse of two observations `x1`, `x2` and semi-major axis `a > 0`.
    pub fn new(x1: Vec3, x2: Vec3, a: f64) -> Self {
        let d = x2 - x1;
        let dist = d.norm();
        let c = 0.5 * dist;
        let (nu_f, sigma) = if dist > 0.0 {
            let s = if d.x < 0.0 { -1.0 } else { 1.0 };
            (s * d / dist, s)
        } else {
            (Vec3::x(), 1.0)
        };
        let rotation = HouseholderRotation::new(&nu_f, &Vec3::x())
            .expect("nu_f has a non-negative first component, so |nu_f + e1| >= sqrt(2)");
        let b2 = a * a - c * c;
        let floor = B_FLOOR * a;
        let (b, b_clamped) = if b2 > floor * floor {
            (b2.sqrt(), false)
        } else {
            (floor, true)
        };
        let m = if dist > 0.0 {
            rotation.m_matrix(&nu_f, dist)
        } else {
            Mat3::zeros()
        };
        Self {
            x1,
            x2,
            a,
            c,
            b,
            b_clamped,
            centre: 0.5 * (x1 + x2),
            nu_f,
            sigma,
            rotation,
            m,
            jacobian_dim: 3,
        }
    }

    /// Restricts the Jacobians to the first `dim` coordinates of each focus (2 for a planar
    /// problem: the `z` columns are left zero and not computed).
    pub fn with_jacobian_dim(mut self, dim: usize) -> Self {
        self.jacobian_dim = dim.clamp(1, 3);
        self
    }

    /// The coordinates per focus that Jacobians cover.
    pub fn jacobian_dim(&self) -> usize {
        self.jacobian_dim
    }

    /// The rotation `H` of (20).
    pub fn rotation(&self) -> &Mat3 {
        self.rotation.matrix()
    }

    /// `p^E = H (p − o)`.
    pub fn to_canonical(&self, p: &Vec3) -> Vec3 {
        self.rotation() * (p - self.centre)
    }

    /// `p = H p^E + o`.
    pub fn from_canonical(&self, p: &Vec3) -> Vec3 {
        self.rotation() * p + self.centre
    }

    /// `|p − x1| + |p − x2|`.
    pub fn focal_sum(&self, p: &Vec3) -> f64 {
        (p - self.x1).norm() + (p - self.x2).norm()
    }

    /// Whether `p` lies in the open ellipse (focal sum `< 2a`).
    pub fn contains(&self, p: &Vec3) -> bool {
        self.focal_sum(p) < 2.0 * self.a
    }

    /// `E^E(p^E) = p^Eᵀ Q p^E − 1` (24): negative inside, zero on the boundary (with clamped `b`
    /// this is the needle's quadric, not the focal test).
    pub fn canonical_level(&self, p_canonical: &Vec3) -> f64 {
        let a2 = self.a * self.a;
        let b2 = self.b * self.b;
        p_canonical.x * p_canonical.x / a2
            + (p_canonical.y * p_canonical.y + p_canonical.z * p_canonical.z) / b2
            - 1.0
    }

    /// `Q⁻¹ = diag(a², b², b²)`.
    pub fn q_inverse(&self) -> Vec3 {
        Vec3::new(self.a * self.a, self.b * self.b, self.b * self.b)
    }

    /// The rate of change `ḃ` for foci rates `(ẋ1, ẋ2)`.
    ///
    /// `b² = a² − c²`, `c = |x2 − x1|/2`, so `ḃ = −(x2 − x1)ᵀ(ẋ2 − ẋ1) / (4b)`, i.e.
    /// `∂b/∂[x1; x2] = [x2 − x1, x1 − x2]ᵀ / (4b)`. The paper's (37) has the opposite sign.
    /// Zero when `b` is clamped.
    pub fn b_dot(&self, x1_dot: &Vec3, x2_dot: &Vec3) -> f64 {
        if self.b_clamped {
            0.0
        } else {
            -(self.x2 - self.x1).dot(&(x2_dot - x1_dot)) / (4.0 * self.b)
        }
    }

    /// The rate of change `Ḣ` for foci rates `(ẋ1, ẋ2)`: `Ḣ = H [−2 M ν̇'_F]×` (13), with
    /// `ν̇'_F = σ (ẋ2 − ẋ1)`. Zero when `c = 0`.
    pub fn rotation_dot(&self, x1_dot: &Vec3, x2_dot: &Vec3) -> Mat3 {
        self.rotation() * super::cross_matrix(&self.rotation_rate(x1_dot, x2_dot))
    }

    /// The vector `w = −2 M ν̇'_F` of (13), so that `Ḣ v = H (w × v)` without forming `Ḣ`.
    pub fn rotation_rate(&self, x1_dot: &Vec3, x2_dot: &Vec3) -> Vec3 {
        -2.0 * self.m * (self.sigma * (x2_dot - x1_dot))
    }

    /// The nearest point of the ellipse's boundary to `q` (21), by Eberly's robust method
    /// (docs/paper-errata.md item 10).
    ///
    /// In the canonical frame the ellipsoid is a spheroid about `e_1`, so the problem reduces to
    /// the 2-D ellipse with semi-axes `(a, b)` in the half-plane spanned by `e_1` and the
    /// direction of `q^E`'s perpendicular part. There, with `y = (|q_1|, |q_⊥|)` in the first
    /// quadrant:
    /// - `y_⊥ > 0, y_1 > 0`: `q_p = S(s) q`, `S = (I + sQ)⁻¹` (27), with `s` the unique root of
    ///   `F(s) = Σ d_i q_i² / (s + d_i)² − 1` (28), `d = (a², b², b²)`, on `(−b², ∞)`. `F` is
    ///   convex and decreasing there: safeguarded Halley iteration from inside the bracket
    ///   `[b (y_⊥ − b), …]` with a bisection fallback (see `eberly_root`).
    /// - `y_1 = 0` (on the minor axes): `q_p = (0, b e_⊥)`, `s = b (y_⊥ − b)`.
    /// - `y_⊥ = 0` (on the major axis): if `a y_1 < a² − b²` (inside, nearer the centre than the
    ///   evolute's cusp) the nearest point leaves the axis: `q_p,1 = a² q_1/(a² − b²)`,
    ///   `|q_p,⊥| = b √(1 − (q_p,1/a)²)`, `s = −b²`, in the direction `e_2` of the canonical frame
    ///   (the nearest point is not unique there: any perpendicular direction is); otherwise
    ///   `q_p = (±a, 0)`, `s = a (y_1 − a)`.
    pub fn project(&self, q: &Vec3) -> EllipseProjection {
        let qe = self.to_canonical(q);
        let (a, b) = (self.a, self.b);
        let y0 = qe.x.abs();
        let rho = (qe.y * qe.y + qe.z * qe.z).sqrt();
        let perp = if rho > 0.0 {
            Vec3::new(0.0, qe.y / rho, qe.z / rho)
        } else {
            Vec3::y()
        };
        let sign0 = if qe.x < 0.0 { -1.0 } else { 1.0 };
        let (x0, x1, s, branch) = if rho > 0.0 {
            if y0 > 0.0 {
                let s = eberly_root(a, b, y0, rho);
                let x0 = a * a * y0 / (a * a + s);
                // Near the major axis inside, `b² + s` cancels: take the minor coordinate from
                // the ellipse equation instead (the major one is well conditioned there).
                let x1 = if b * b + s < 1e-3 * b * b {
                    b * (1.0 - (x0 / a) * (x0 / a)).max(0.0).sqrt()
                } else {
                    b * b * rho / (b * b + s)
                };
                // Final radial polish onto the quadric (removes the last rounding).
                let lambda = 1.0 / ((x0 / a) * (x0 / a) + (x1 / b) * (x1 / b)).sqrt();
                (lambda * x0, lambda * x1, s, ProjectionBranch::Multiplier)
            } else {
                (0.0, b, b * (rho - b), ProjectionBranch::Multiplier)
            }
        } else {
            let numer0 = a * y0;
            let denom0 = a * a - b * b;
            if numer0 < denom0 {
                let xde0 = numer0 / denom0;
                (
                    a * xde0,
                    b * (1.0 - xde0 * xde0).max(0.0).sqrt(),
                    -b * b,
                    ProjectionBranch::InsideOnMajorAxis,
                )
            } else {
                (a, 0.0, a * (y0 - a), ProjectionBranch::Multiplier)
            }
        };
        let pe = Vec3::new(sign0 * x0, 0.0, 0.0) + x1 * perp;
        EllipseProjection {
            point: self.from_canonical(&pe),
            query_canonical: qe,
            point_canonical: pe,
            s,
            // the quadric test equals the focal test for a true ellipse and is cheaper
            inside: if self.b_clamped {
                self.contains(q)
            } else {
                self.canonical_level(&qe) < 0.0
            },
            branch,
        }
    }

    /// The rate of change of the projected point, world frame, for rates `(ẋ1, ẋ2)` of the foci
    /// and `q̇` of the query (the semi-major axis `a` is fixed by the schedule).
    ///
    /// Derivation (implicit function theorem; replaces the paper's (33)-(43), which mix `∂_b Q`
    /// with `s` and drop terms, docs/paper-errata.md item 6). With `q̃ = H (q − o)`, `d = (a², b², b²)`:
    /// - `q̃̇ = Ḣ (q − o) + H (q̇ − ȯ)`, `ȯ = (ẋ1 + ẋ2)/2`, `Ḣ` from (13), `ḃ` from [`Self::b_dot`];
    /// - `F(s, q̃, b) = Σ d_i q̃_i²/(s + d_i)² − 1 = 0` gives
    ///   `ṡ = −(Σ_i F_{q̃_i} q̃̇_i + F_b ḃ)/F_s`, with `F_{q̃_i} = 2 d_i q̃_i/(s + d_i)²`,
    ///   `F_s = −2 Σ d_i q̃_i²/(s + d_i)³`, `F_{d_i} = q̃_i² (s − d_i)/(s + d_i)³`, `ḋ_{2,3} = 2 b ḃ`;
    /// - `q_{p,i} = d_i q̃_i/(d_i + s)`, so `q̇_{p,i} = q̃_i (ḋ_i s − d_i ṡ)/(d_i + s)² + d_i q̃̇_i/(d_i + s)`;
    /// - `π̇ = Ḣ q_p + H q̇_p + ȯ` (30).
    ///
    /// On the inside-on-major-axis branch the formula of [`Self::project`] is differentiated
    /// directly, keeping the (arbitrary) perpendicular direction fixed in the canonical frame.
    pub fn projection_rate(
        &self,
        proj: &EllipseProjection,
        q: &Vec3,
        x1_dot: &Vec3,
        x2_dot: &Vec3,
        q_dot: &Vec3,
    ) -> Vec3 {
        let h = self.rotation();
        let h_dot = self.rotation_dot(x1_dot, x2_dot);
        let o_dot = 0.5 * (x1_dot + x2_dot);
        let b_dot = self.b_dot(x1_dot, x2_dot);
        let qt = proj.query_canonical;
        let qt_dot = h_dot * (q - self.centre) + h * (q_dot - o_dot);
        let (a, b, s) = (self.a, self.b, proj.s);
        let d = [a * a, b * b, b * b];
        let d_dot = [0.0, 2.0 * b * b_dot, 2.0 * b * b_dot];
        let qp_dot = match proj.branch {
            ProjectionBranch::Multiplier => {
                let mut f_s = 0.0;
                let mut num = 0.0;
                for i in 0..3 {
                    let den = s + d[i];
                    f_s -= 2.0 * d[i] * qt[i] * qt[i] / (den * den * den);
                    num += 2.0 * d[i] * qt[i] / (den * den) * qt_dot[i];
                    num += qt[i] * qt[i] * (s - d[i]) / (den * den * den) * d_dot[i];
                }
                let s_dot = if f_s != 0.0 { -num / f_s } else { 0.0 };
                let mut v = Vec3::zeros();
                for i in 0..3 {
                    let den = s + d[i];
                    v[i] = qt[i] * (d_dot[i] * s - d[i] * s_dot) / (den * den)
                        + d[i] * qt_dot[i] / den;
                }
                v
            }
            ProjectionBranch::InsideOnMajorAxis => {
                // p0 = k q0, k = a²/(a² − b²); p⊥ = b √(1 − (p0/a)²) along e_2.
                let c2 = a * a - b * b;
                let k = a * a / c2;
                let k_dot = a * a * 2.0 * b * b_dot / (c2 * c2);
                let p0 = k * qt.x;
                let p0_dot = k * qt_dot.x + k_dot * qt.x;
                let r = (1.0 - (p0 / a) * (p0 / a)).max(1e-300);
                let sq = r.sqrt();
                let pperp_dot = b_dot * sq - b * (p0 / (a * a)) * p0_dot / sq;
                Vec3::new(p0_dot, pperp_dot, 0.0)
            }
        };
        h_dot * proj.point_canonical + h * qp_dot + o_dot
    }

    /// The Jacobian `∂π/∂[x1; x2]` (3 × 6) of the projection of a fixed point `q`
    /// (Proposition 3), column by column from [`Self::projection_rate`].
    pub fn projection_jacobian(&self, proj: &EllipseProjection, q: &Vec3) -> FociJacobian {
        let mut j = FociJacobian::zeros();
        if proj.branch != ProjectionBranch::Multiplier {
            for k in 0..6 {
                let (d1, d2) = foci_direction(k);
                j.set_column(k, &self.projection_rate(proj, q, &d1, &d2, &Vec3::zeros()));
            }
            return j;
        }
        // The same formulas as `projection_rate`, with everything that does not depend on the
        // direction computed once, and `Ḣ v = H (w × v)` instead of forming `Ḣ`.
        let h = self.rotation();
        let qt = proj.query_canonical;
        let qp = proj.point_canonical;
        let qmo = q - self.centre;
        let (a, b, s) = (self.a, self.b, proj.s);
        let d = [a * a, b * b, b * b];
        let inv = [1.0 / (s + d[0]), 1.0 / (s + d[1]), 1.0 / (s + d[2])];
        let mut f_s = 0.0;
        let mut cq = [0.0; 3];
        let mut cb = 0.0;
        for i in 0..3 {
            f_s -= 2.0 * d[i] * qt[i] * qt[i] * inv[i] * inv[i] * inv[i];
            cq[i] = 2.0 * d[i] * qt[i] * inv[i] * inv[i];
            if i > 0 {
                cb += qt[i] * qt[i] * (s - d[i]) * inv[i] * inv[i] * inv[i] * 2.0 * b;
            }
        }
        let sep = self.x2 - self.x1;
        let inv_fs = if f_s != 0.0 { 1.0 / f_s } else { 0.0 };
        let inv_4b = if self.b_clamped { 0.0 } else { 0.25 / b };
        // q̇_p,i = α_i (ḋ_i s − d_i ṡ) + β_i q̃̇_i
        let alpha = [
            qt[0] * inv[0] * inv[0],
            qt[1] * inv[1] * inv[1],
            qt[2] * inv[2] * inv[2],
        ];
        let beta = [d[0] * inv[0], d[1] * inv[1], d[2] * inv[2]];
        let rate = |qt_dot: &Vec3, b_dot: f64| -> Vec3 {
            let num = cb * b_dot + cq[0] * qt_dot[0] + cq[1] * qt_dot[1] + cq[2] * qt_dot[2];
            let s_dot = -num * inv_fs;
            let dd = 2.0 * b * b_dot;
            Vec3::new(
                alpha[0] * (-d[0] * s_dot) + beta[0] * qt_dot[0],
                alpha[1] * (dd * s - d[1] * s_dot) + beta[1] * qt_dot[1],
                alpha[2] * (dd * s - d[2] * s_dot) + beta[2] * qt_dot[2],
            )
        };
        for k in 0..self.jacobian_dim {
            // The rate is linear in (w, ḃ, ȯ); moving x1 by e_k gives (w, ḃ, ȯ) = (+2σ M e_k,
            // +bd, e_k/2) and moving x2 gives (−2σ M e_k, −bd, e_k/2): compute the part odd in
            // the sign once and the even part (the translation) once.
            let w = self.m.column(k).into_owned() * (2.0 * self.sigma);
            let bd = sep[k] * inv_4b;
            let odd_qt = h * w.cross(&qmo);
            let odd = h * (w.cross(&qp) + rate(&odd_qt, bd));
            let even_qt = -0.5 * h.column(k).into_owned();
            let mut even = h * rate(&even_qt, 0.0);
            even[k] += 0.5;
            j.set_column(k, &(odd + even));
            j.set_column(3 + k, &(even - odd));
        }
        j
    }

    /// The Jacobian `∂π/∂q` (3 × 3) of the projection with respect to the query point.
    pub fn projection_jacobian_query(&self, proj: &EllipseProjection, q: &Vec3) -> Mat3 {
        let mut j = Mat3::zeros();
        let z = Vec3::zeros();
        for k in 0..3 {
            let mut e = Vec3::zeros();
            e[k] = 1.0;
            j.set_column(k, &self.projection_rate(proj, q, &z, &z, &e));
        }
        j
    }

    /// Euclidean distance from `p` to the closed ellipse (zero inside).
    pub fn distance_to(&self, p: &Vec3) -> f64 {
        if self.canonical_level(&self.to_canonical(p)) <= 0.0 {
            0.0
        } else {
            (self.project(p).point - p).norm()
        }
    }
}

/// Eberly's root of `F` for the 2-D ellipse with semi-axes `a ≥ b`, query `(y0, y1)` strictly in
/// the first quadrant; returns the multiplier `s` (the paper's, not Eberly's scaled `s/b²`).
///
/// In Eberly's scaling `σ = s/b²`, `r0 = (a/b)²`, `z = (y0/a, y1/b)`,
/// `G(σ) = (r0 z0/(σ + r0))² + (z1/(σ + 1))² − 1`, decreasing and convex on `(−1, ∞)`, with the
/// root in `[z1 − 1, |(r0 z0, z1)| − 1]` (outside) or `[z1 − 1, 0]` (inside); the left end is
/// raised to `|(r0 z0, z1)| − r0` when larger (also a lower bound, since `G(σ) ≥
/// (r0² z0² + z1²)/(σ + r0)² − 1`). Halley steps (Newton's with the second derivative) from the
/// left end; any step that leaves the bracket is replaced by bisection, and the loop ends when a
/// step changes `σ` by less than 1e-14 (relative) or the bracket stops shrinking.
fn eberly_root(a: f64, b: f64, y0: f64, y1: f64) -> f64 {
    let z0 = y0 / a;
    let z1 = y1 / b;
    let g = z0 * z0 + z1 * z1 - 1.0;
    if g == 0.0 {
        return 0.0;
    }
    let r0 = (a / b) * (a / b);
    let n0 = r0 * z0;
    // G(σ) ≥ (n0² + z1²)/(σ + r0)² − 1 (as r0 ≥ 1), so the root is at least √(n0² + z1²) − r0:
    // a tighter left end than Eberly's z1 − 1 when the point is far out along the major axis.
    let norm = (n0 * n0 + z1 * z1).sqrt();
    let mut lo = (z1 - 1.0).max(norm - r0);
    let mut hi = if g < 0.0 { 0.0 } else { norm - 1.0 };
    if lo > hi {
        lo = hi;
    }
    // Start from the multiplier of the radial point y/|y|_Q (on the ellipse, along the ray from
    // the centre) when that lies left of the root (G > 0 there), which is usually close to it;
    // otherwise it bounds the root from the right and Newton starts from `lo`.
    let mut sigma = lo;
    let radial = 1.0 / (z0 * z0 + z1 * z1).sqrt();
    let guess = (r0 * (1.0 / radial - 1.0)).min(1.0 / radial - 1.0);
    if guess > lo && guess < hi {
        let (g0, g1) = (n0 / (guess + r0), z1 / (guess + 1.0));
        let gg = g0 * g0 + g1 * g1 - 1.0;
        if gg > 0.0 {
            lo = guess;
            sigma = guess;
        } else if gg < 0.0 {
            hi = guess;
        } else {
            return guess * b * b;
        }
    }
    for _ in 0..200 {
        let (i0, i1) = (1.0 / (sigma + r0), 1.0 / (sigma + 1.0));
        let (r0s, r1s) = (n0 * i0, z1 * i1);
        let (q0, q1) = (r0s * r0s, r1s * r1s);
        let gs = q0 + q1 - 1.0;
        if gs > 0.0 {
            lo = sigma;
        } else if gs < 0.0 {
            hi = sigma;
        } else {
            break;
        }
        // Halley's step (G' and G'' in closed form): cubic convergence, about 4 iterations
        // where Newton takes 7; the bracket catches any overshoot.
        let d1 = -2.0 * (q0 * i0 + q1 * i1);
        let d2 = 6.0 * (q0 * i0 * i0 + q1 * i1 * i1);
        let mut next = sigma - 2.0 * gs * d1 / (2.0 * d1 * d1 - gs * d2);
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if next == sigma || next == lo || next == hi || lo >= hi {
            break;
        }
        let converged = (next - sigma).abs() <= 1e-14 * (1.0 + next.abs());
        sigma = next;
        if converged {
            break;
        }
    }
    sigma * b * b
}
