//! The Householder rotation of the paper's Definition 1, eqs. (4)-(5), with the differential of
//! Proposition 2, eqs. (13)-(14).

use super::{cross_matrix, Mat3, Vec3};

/// `H(ν_F, ν_E) = 2 u uᵀ − I`, with `u = u'/|u'|`, `u' = ν_F + ν_E` (eqs. 4-5).
///
/// Properties (Proposition 1, checked in the tests): `HᵀH = I`, `det H = +1`, `H ν_F = ν_E`.
/// `H` is also symmetric and involutory (`H = Hᵀ = H⁻¹`), so the paper's `R`, `R⁻¹`, `H⁻¹` are
/// all this one matrix (docs/paper-errata.md item 5). Its eigenvalues are `(1, −1, −1)`: a half-turn about
/// `u`. For 2-D problems embedded in `z = 0`, `u` lies in that plane and `H e_z = −e_z`, so the
/// restriction of `H` to the plane is a *reflection* (det −1 in 2-D); harmless for ellipses, which
/// are symmetric, and never relied upon.
///
/// Degenerate case (docs/paper-errata.md item 3): `ν_F = −ν_E` gives `u' = 0` and no rotation; near it `H` is
/// ill-conditioned. [`HouseholderRotation::new`] returns `None` when `|u'| < 1e-12`; the
/// reachability ellipse avoids the case altogether by orienting `ν_F` so that `ν_F · ν_E ≥ 0`,
/// which gives `|u'| ≥ √2`.
#[derive(Clone, Copy, Debug)]
pub struct HouseholderRotation {
    u: Vec3,
    /// `|u'| = |ν_F + ν_E|`.
    u_prime_norm: f64,
    matrix: Mat3,
}

impl HouseholderRotation {
    /// The rotation taking the unit vector `nu_f` to the unit vector `nu_e` (both must be unit).
    pub fn new(nu_f: &Vec3, nu_e: &Vec3) -> Option<Self> {
        let u_prime = nu_f + nu_e;
        let u_prime_norm = u_prime.norm();
        if !(u_prime_norm >= 1e-12) {
            return None;
        }
        let u = u_prime / u_prime_norm;
        let matrix = 2.0 * u * u.transpose() - Mat3::identity();
        Some(Self {
            u,
            u_prime_norm,
            matrix,
        })
    }

    /// The matrix `H`.
    pub fn matrix(&self) -> &Mat3 {
        &self.matrix
    }

    /// The unit axis `u` of the half-turn.
    pub fn axis(&self) -> &Vec3 {
        &self.u
    }

    /// The matrix `M` of (14), for a unit `ν_F` obtained by normalizing `ν'_F` with
    /// `|ν'_F| = nu_f_prime_norm`:
    ///
    /// `M = [u]× (I − u uᵀ)(I − ν_F ν_Fᵀ) / (|u'| |ν'_F|)`, so that `Ḣ = H [−2 M ν̇'_F]×` (13).
    ///
    /// The paper writes `|ν_F|` (= 1) in the denominator of (14) and `ν̇_F` in (13); the
    /// normalization `ν_F = ν'_F/|ν'_F|` (19) makes both `ν'_F`: that is what is implemented.
    pub fn m_matrix(&self, nu_f: &Vec3, nu_f_prime_norm: f64) -> Mat3 {
        let i = Mat3::identity();
        cross_matrix(&self.u) * (i - self.u * self.u.transpose()) * (i - nu_f * nu_f.transpose())
            / (self.u_prime_norm * nu_f_prime_norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(v: Vec3) -> Vec3 {
        v / v.norm()
    }

    #[test]
    fn maps_nu_f_to_nu_e_and_is_a_rotation() {
        let e = Vec3::x();
        for v in [
            Vec3::new(0.3, -0.2, 0.9),
            Vec3::new(-1.0, 1e-3, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ] {
            let nu = unit(v);
            let h = HouseholderRotation::new(&nu, &e).unwrap();
            let m = h.matrix();
            assert!((m * nu - e).norm() < 1e-12);
            assert!((m.transpose() * m - Mat3::identity()).norm() < 1e-12);
            assert!((m.determinant() - 1.0).abs() < 1e-12);
        }
        assert!(HouseholderRotation::new(&-e, &e).is_none());
    }
}
