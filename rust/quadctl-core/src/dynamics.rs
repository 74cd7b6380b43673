//! The Lagrange-Euler quadrotor: translational dynamics (eqs. 6, 12) and rotational dynamics
//! (eqs. 9, 10, 26) with the Coriolis matrix of `paper-notes.md` (Raffo/Luukkonen form).

use nalgebra::{Matrix3, SVector, Vector3};

use crate::math::{cos, sin};
use crate::params::QuadParams;

/// The 12-state `[x, y, z, phi, theta, psi, xd, yd, zd, phid, thetad, psid]`.
pub type State = SVector<f64, 12>;

/// Position `xi` of a state.
#[inline]
pub fn position(s: &State) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}
/// Euler angles `eta` of a state.
#[inline]
pub fn attitude(s: &State) -> Vector3<f64> {
    Vector3::new(s[3], s[4], s[5])
}
/// Velocity `xi_d` of a state.
#[inline]
pub fn velocity(s: &State) -> Vector3<f64> {
    Vector3::new(s[6], s[7], s[8])
}
/// Euler rates `eta_d` of a state.
#[inline]
pub fn attitude_rate(s: &State) -> Vector3<f64> {
    Vector3::new(s[9], s[10], s[11])
}

/// The third column of `R_BE` (eq. 2): the thrust direction in the earth frame.
pub fn thrust_direction(eta: &Vector3<f64>) -> Vector3<f64> {
    let (sf, cf) = (sin(eta[0]), cos(eta[0]));
    let (st, ct) = (sin(eta[1]), cos(eta[1]));
    let (sp, cp) = (sin(eta[2]), cos(eta[2]));
    Vector3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
}

/// The full rotation `R_BE` of eq. (2).
pub fn rotation_matrix(eta: &Vector3<f64>) -> Matrix3<f64> {
    let (sf, cf) = (sin(eta[0]), cos(eta[0]));
    let (st, ct) = (sin(eta[1]), cos(eta[1]));
    let (sp, cp) = (sin(eta[2]), cos(eta[2]));
    Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// The inertia matrix `M(eta)` of eq. (10) (`W^T I W`), symmetric positive definite away from
/// `theta = +-pi/2`.
pub fn mass_matrix(eta: &Vector3<f64>, p: &QuadParams) -> Matrix3<f64> {
    let (sf, cf) = (sin(eta[0]), cos(eta[0]));
    let (st, ct) = (sin(eta[1]), cos(eta[1]));
    let m13 = -p.ixx * st;
    let m22 = p.iyy * cf * cf + p.izz * sf * sf;
    let m23 = (p.iyy - p.izz) * cf * sf * ct;
    let m33 = p.ixx * st * st + p.iyy * sf * sf * ct * ct + p.izz * cf * cf * ct * ct;
    Matrix3::new(p.ixx, 0.0, m13, 0.0, m22, m23, m13, m23, m33)
}

/// The Coriolis matrix `C(eta, eta_d)` of eq. (9), in the form of `paper-notes.md`.
/// It satisfies `Mdot - 2C` skew-symmetric and `C eta_d = Mdot eta_d - 1/2 grad(eta_d^T M eta_d)`.
pub fn coriolis_matrix(eta: &Vector3<f64>, eta_d: &Vector3<f64>, p: &QuadParams) -> Matrix3<f64> {
    let (sf, cf) = (sin(eta[0]), cos(eta[0]));
    let (st, ct) = (sin(eta[1]), cos(eta[1]));
    let (fd, td, pd) = (eta_d[0], eta_d[1], eta_d[2]);
    let (ixx, iyy, izz) = (p.ixx, p.iyy, p.izz);
    let (sf2, cf2, ct2) = (sf * sf, cf * cf, ct * ct);

    let c12 =
        (iyy - izz) * (td * cf * sf + pd * sf2 * ct) + (izz - iyy) * pd * cf2 * ct - ixx * pd * ct;
    let c13 = (izz - iyy) * pd * cf * sf * ct2;
    let c21 =
        (izz - iyy) * (td * cf * sf + pd * sf2 * ct) + (iyy - izz) * pd * cf2 * ct + ixx * pd * ct;
    let c22 = (izz - iyy) * fd * cf * sf;
    let c23 = -ixx * pd * st * ct + iyy * pd * sf2 * st * ct + izz * pd * cf2 * st * ct;
    let c31 = (iyy - izz) * pd * ct2 * sf * cf - ixx * td * ct;
    let c32 = (izz - iyy) * (td * cf * sf * st + fd * sf2 * ct)
        + (iyy - izz) * fd * cf2 * ct
        + ixx * pd * st * ct
        - iyy * pd * sf2 * st * ct
        - izz * pd * cf2 * st * ct;
    let c33 =
        (iyy - izz) * fd * cf * sf * ct2 - iyy * td * sf2 * ct * st - izz * td * cf2 * ct * st
            + ixx * td * ct * st;
    Matrix3::new(0.0, c12, c13, c21, c22, c23, c31, c32, c33)
}

/// The model uncertainty of Example 4.1, `Delta_i = xi_i + xi_d_i + sin t` (m/s^2).
pub fn uncertainty(t: f64, s: &State) -> Vector3<f64> {
    let st = sin(t);
    Vector3::new(s[0] + s[6] + st, s[1] + s[7] + st, s[2] + s[8] + st)
}

/// What acts on the vehicle besides its own control over one integration step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct External {
    /// Disturbance force `D_xi` (N), subtracted as in eq. (12).
    pub force: Vector3<f64>,
    /// Disturbance torque `D_eta` (N m), subtracted as in eq. (26).
    pub torque: Vector3<f64>,
    /// Whether the uncertainty `Delta` of eq. (12) acts.
    pub uncertainty: bool,
}

/// The state derivative: `xi_dd = (T/m) R e3 - g e3 - Delta - D_xi/m` (eqs. 6, 12) and
/// `eta_dd = M^-1 (tau - C eta_d - D_eta)` (eq. 26). `u = [T, tau1, tau2, tau3]`.
///
/// Returns a non-finite derivative if `M` is singular (`theta = +-pi/2`); the closed loop's
/// envelope stops a flight well before that.
pub fn state_derivative(t: f64, s: &State, u: &[f64; 4], p: &QuadParams, ext: &External) -> State {
    let eta = attitude(s);
    let eta_d = attitude_rate(s);
    let mut acc = thrust_direction(&eta) * (u[0] / p.m) - ext.force / p.m;
    acc[2] -= p.g;
    if ext.uncertainty {
        acc -= uncertainty(t, s);
    }
    let m = mass_matrix(&eta, p);
    let c = coriolis_matrix(&eta, &eta_d, p);
    let rhs = Vector3::new(u[1], u[2], u[3]) - c * eta_d - ext.torque;
    let eta_dd = solve3(&m, &rhs);
    State::from_column_slice(&[
        s[6], s[7], s[8], s[9], s[10], s[11], acc[0], acc[1], acc[2], eta_dd[0], eta_dd[1],
        eta_dd[2],
    ])
}

/// Solve `M x = r` for a symmetric positive definite 3x3 `M` by Cholesky; NaN if it is not.
pub fn solve3(m: &Matrix3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    match m.cholesky() {
        Some(ch) => ch.solve(r),
        None => Vector3::repeat(f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator for test states (not the noise generator).
    pub(crate) struct Lcg(u64);
    impl Lcg {
        pub(crate) fn next(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    fn params() -> QuadParams {
        // Distinct inertias so that no term of C vanishes by symmetry.
        QuadParams {
            ixx: 0.004,
            iyy: 0.0052,
            izz: 0.0084,
            ..QuadParams::default()
        }
    }

    fn mdot(eta: &Vector3<f64>, eta_d: &Vector3<f64>, p: &QuadParams) -> Matrix3<f64> {
        let h = 1e-6;
        (mass_matrix(&(eta + eta_d * h), p) - mass_matrix(&(eta - eta_d * h), p)) / (2.0 * h)
    }

    #[test]
    fn mass_matrix_is_w_transpose_i_w() {
        let p = params();
        let mut rng = Lcg(1);
        for _ in 0..50 {
            let eta = Vector3::new(
                rng.next(-1.2, 1.2),
                rng.next(-1.2, 1.2),
                rng.next(-3.0, 3.0),
            );
            // W maps Euler rates to body rates (the inverse of eq. 3's W_BE).
            let (sf, cf, st, ct) = (sin(eta[0]), cos(eta[0]), sin(eta[1]), cos(eta[1]));
            let w = Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct);
            let i = Matrix3::from_diagonal(&Vector3::new(p.ixx, p.iyy, p.izz));
            let expected = w.transpose() * i * w;
            assert!((mass_matrix(&eta, &p) - expected).abs().max() < 1e-15);
        }
    }

    #[test]
    fn mdot_minus_2c_is_skew_symmetric() {
        let p = params();
        let mut rng = Lcg(2);
        for _ in 0..200 {
            let eta = Vector3::new(
                rng.next(-1.3, 1.3),
                rng.next(-1.3, 1.3),
                rng.next(-3.0, 3.0),
            );
            let eta_d = Vector3::new(
                rng.next(-5.0, 5.0),
                rng.next(-5.0, 5.0),
                rng.next(-5.0, 5.0),
            );
            let n = mdot(&eta, &eta_d, &p) - 2.0 * coriolis_matrix(&eta, &eta_d, &p);
            let asym = (n + n.transpose()).abs().max();
            assert!(asym < 1e-8, "Mdot - 2C not skew: {asym:e}");
        }
    }

    #[test]
    fn coriolis_matches_christoffel_form() {
        let p = params();
        let mut rng = Lcg(3);
        let h = 1e-6;
        for _ in 0..200 {
            let eta = Vector3::new(
                rng.next(-1.3, 1.3),
                rng.next(-1.3, 1.3),
                rng.next(-3.0, 3.0),
            );
            let eta_d = Vector3::new(
                rng.next(-5.0, 5.0),
                rng.next(-5.0, 5.0),
                rng.next(-5.0, 5.0),
            );
            let ke = |e: &Vector3<f64>| (eta_d.transpose() * mass_matrix(e, &p) * eta_d)[0];
            let mut grad = Vector3::zeros();
            for i in 0..3 {
                let mut ep = eta;
                let mut em = eta;
                ep[i] += h;
                em[i] -= h;
                grad[i] = (ke(&ep) - ke(&em)) / (2.0 * h);
            }
            let christoffel = mdot(&eta, &eta_d, &p) * eta_d - grad * 0.5;
            let c = coriolis_matrix(&eta, &eta_d, &p) * eta_d;
            assert!(
                (c - christoffel).abs().max() < 1e-8,
                "C eta_d off by {:e}",
                (c - christoffel).abs().max()
            );
        }
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let p = QuadParams::default();
        let s = State::zeros();
        let d = state_derivative(
            0.0,
            &s,
            &[p.m * p.g, 0.0, 0.0, 0.0],
            &p,
            &External::default(),
        );
        assert!(d.abs().max() < 1e-15);
    }

    #[test]
    fn disturbances_are_subtracted() {
        let p = QuadParams::default();
        let s = State::zeros();
        let ext = External {
            force: Vector3::new(5.0, 0.0, 0.0),
            torque: Vector3::new(5.0, 0.0, 0.0),
            uncertainty: false,
        };
        let d = state_derivative(0.0, &s, &[p.m * p.g, 0.0, 0.0, 0.0], &p, &ext);
        assert!((d[6] + 5.0 / p.m).abs() < 1e-12);
        assert!((d[9] + 5.0 / p.ixx).abs() < 1e-9);
    }

    #[test]
    fn rotation_third_column_is_thrust_direction() {
        let eta = Vector3::new(0.3, -0.2, 1.1);
        let r = rotation_matrix(&eta);
        assert!((r.column(2) - thrust_direction(&eta)).abs().max() < 1e-15);
        assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-14);
    }
}
