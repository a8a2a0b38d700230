//! Plane-ellipsoid constraint, §IV-B, eqs. (44)-(62), corrected.

use super::ReachabilityResidual;
use crate::geometry::{foci_direction, FociJacobian, ReachabilityEllipse, Vec3};

/// The paper's plane map for the plane `L = { p : nᵀp = d }` (in 2-D, a line).
///
/// In the canonical frame (44)-(45): `n_E = H n`, `d_E = d − nᵀo` (with `|n| = 1`; `n` is
/// normalized here). The planes parallel to `L` tangent to the ellipse are at `±d_Et`,
/// `d_Et = √(n_Eᵀ Q⁻¹ n_E)` (46), touching at `±Q⁻¹ n_E / d_Et` (47)-(48). The tangent
/// interpolation point `p_L = d_E Q⁻¹ n_E / d_Et²` (49) is the point of `L` minimizing `pᵀQp`.
/// `L` meets the ellipse iff `|d_E| ≤ d_Et`; then (50)
/// `π = p_t − p_L = (σ d_Et − d_E) Q⁻¹ n_E / d_Et²`, `σ = sign(d_E)` (`+1` at 0),
/// and `π = 0` otherwise. The residual in the world frame is the displacement `D = H π`: the
/// paper's (51) adds `o` to it, which would make `D ≠ 0` on a clear ellipse (docs/paper-errata.md item 7).
///
/// Differential (replaces (54)-(62)): with `Ḣ` from (13), `ḃ`, `ȯ`:
/// `ṅ_E = Ḣ n`, `ḋ_E = −nᵀȯ`, `ẇ = Q̇⁻¹ n_E + Q⁻¹ ṅ_E` (`w = Q⁻¹ n_E`,
/// `Q̇⁻¹ = diag(0, 2bḃ, 2bḃ)`), `ḋ_Et = (2 ṅ_Eᵀ w + n_Eᵀ Q̇⁻¹ n_E)/(2 d_Et)`,
/// `α = (σ d_Et − d_E)/d_Et²`, `α̇ = (σ ḋ_Et − ḋ_E)/d_Et² − 2 (σ d_Et − d_E) ḋ_Et / d_Et³`,
/// `π̇ = α̇ w + α ẇ`, `Ḋ = Ḣ π + H π̇`.
///
/// Degenerate: a clamped `b` (needle) still gives `d_Et > 0` because `a > 0`.
pub fn plane_residual(e: &ReachabilityEllipse, normal: &Vec3, offset: f64) -> ReachabilityResidual {
    let scale = normal.norm();
    let n = normal / scale;
    let d = offset / scale;
    let h = e.rotation();
    let qi = e.q_inverse();
    let n_e = h * n;
    let d_e = d - n.dot(&e.centre);
    let w = qi.component_mul(&n_e);
    let d_et = n_e.dot(&w).sqrt();
    if d_e.abs() > d_et {
        return ReachabilityResidual::zero();
    }
    let sigma = if d_e >= 0.0 { 1.0 } else { -1.0 };
    let alpha = (sigma * d_et - d_e) / (d_et * d_et);
    let pi = alpha * w;
    let mut jac = FociJacobian::zeros();
    for k in (0..6).filter(|k| k % 3 < e.jacobian_dim()) {
        let (x1d, x2d) = foci_direction(k);
        // Ḣ v = H (w × v), w from (13)
        let rot = e.rotation_rate(&x1d, &x2d);
        let b_dot = e.b_dot(&x1d, &x2d);
        let o_dot = 0.5 * (x1d + x2d);
        let qi_dot = Vec3::new(0.0, 2.0 * e.b * b_dot, 2.0 * e.b * b_dot);
        let n_e_dot = h * rot.cross(&n);
        let d_e_dot = -n.dot(&o_dot);
        let w_dot = qi_dot.component_mul(&n_e) + qi.component_mul(&n_e_dot);
        let d_et_dot =
            (2.0 * n_e_dot.dot(&w) + n_e.dot(&qi_dot.component_mul(&n_e))) / (2.0 * d_et);
        let alpha_dot = (sigma * d_et_dot - d_e_dot) / (d_et * d_et)
            - 2.0 * (sigma * d_et - d_e) * d_et_dot / (d_et * d_et * d_et);
        let pi_dot = alpha_dot * w + alpha * w_dot;
        jac.set_column(k, &(h * (rot.cross(&pi) + pi_dot)));
    }
    ReachabilityResidual {
        value: h * pi,
        jacobian: jac,
    }
}

/// The tangent interpolation point `p_L` of (49), in the world frame: the point of the plane
/// `nᵀp = d` minimizing the ellipse's quadric `(p − o)ᵀ Hᵀ Q H (p − o)`.
pub fn tangent_interpolation_point(e: &ReachabilityEllipse, normal: &Vec3, offset: f64) -> Vec3 {
    let scale = normal.norm();
    let n = normal / scale;
    let n_e = e.rotation() * n;
    let w = e.q_inverse().component_mul(&n_e);
    let d_e = offset / scale - n.dot(&e.centre);
    e.from_canonical(&(d_e * w / n_e.dot(&w)))
}
