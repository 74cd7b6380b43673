//! The Lagrange-Euler quadrotor: translational dynamics (eqs. 6, 12) and rotational dynamics
//! (eqs. 9, 10, 26) with the Coriolis matrix of `paper-notes.md` (Raffo/Luukkonen form).

use nalgebra::{Matrix3, SVector, Vector3};

use crate::integrator::{Stage, StagedRhs};
use crate::math::{sin, sincos, sincos_lanes, sincos_shifted};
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

/// Sines and cosines of the Euler angles `eta = [phi, theta, psi]`, computed once (roll and
/// pitch as the two lanes of one vectorised `sincos`) and shared by everything that needs them: `R e3` (eq. 2), `M` (eq. 10)
/// and `C` (eq. 9). The fields are named as in docs/algorithm.md (`S. = sin`, `C. = cos`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EulerTrig {
    /// `sin(phi)`.
    pub sf: f64,
    /// `cos(phi)`.
    pub cf: f64,
    /// `sin(theta)`.
    pub st: f64,
    /// `cos(theta)`.
    pub ct: f64,
    /// `sin(psi)`.
    pub sp: f64,
    /// `cos(psi)`.
    pub cp: f64,
}

impl EulerTrig {
    /// The sines and cosines of `eta` (always inlined: it is on the critical path of every
    /// plant stage, and a call would pass the lanes through memory).
    #[inline(always)]
    pub fn new(eta: &Vector3<f64>) -> Self {
        // Roll and pitch stay small: one SSE2 pair. Yaw goes its own way.
        let ([sf, st], [cf, ct]) = sincos_lanes([eta[0], eta[1]]);
        let (sp, cp) = sincos(eta[2]);
        Self::from_lanes([sf, st, sp], [cf, ct, cp])
    }

    /// From the sines and the cosines of `[phi, theta, psi]`.
    #[inline(always)]
    pub(crate) fn from_lanes([sf, st, sp]: [f64; 3], [cf, ct, cp]: [f64; 3]) -> Self {
        Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        }
    }

    /// The sines and cosines of `eta + delta` from those of `eta` (`self`) by the angle
    /// addition formulas ([`sincos_shifted`]): an RK4 stage's attitude is the step's plus a
    /// small increment `delta = h/2 k` or `h k`. Within 2 ulps of `EulerTrig::new(eta + delta)`
    /// (of the exact sum); a component of `delta` past
    /// [`SHIFT_LIMIT`](crate::math::SHIFT_LIMIT) takes the full `sincos` of the rounded sum.
    #[inline(always)]
    pub fn shifted(&self, eta: &Vector3<f64>, delta: &Vector3<f64>) -> Self {
        let (s, c) = sincos_shifted(
            [eta[0], eta[1], eta[2]],
            [self.sf, self.st, self.sp],
            [self.cf, self.ct, self.cp],
            [delta[0], delta[1], delta[2]],
        );
        Self::from_lanes(s, c)
    }

    /// `eta_dd` of eq. (26), `M^-1 (tau - C eta_d - D_eta)`, in the equivalent Newton-Euler
    /// form (docs/algorithm.md 3): with the body rates `omega = W eta_d` and the body moment
    /// `M_b + W^-T tau` (`tau` a generalized torque, `M_b` a body moment, e.g. the rotors'),
    /// Euler's equations `I omega_dot = M - omega x (I omega)` and
    /// `eta_dd = W^-1 (omega_dot - Wdot eta_d)`, multiplied out:
    ///
    /// ```text
    /// psi_dd   = (Sphi omega_dot2 + Cphi omega_dot3 + thetad (phid + Stheta psid)) / Ctheta
    /// theta_dd = Cphi omega_dot2 - Sphi omega_dot3 - Ctheta phid psid
    /// phi_dd   = omega_dot1 + Ctheta thetad psid + Stheta psi_dd
    /// ```
    ///
    /// `W^-T` and `W^-1` share one `1 / Ctheta`. Equal to `solve3(M, tau - C eta_d)`
    /// analytically (`C eta_d` is the Coriolis vector `Mdot eta_d - 1/2 grad(eta_d^T M eta_d)`
    /// of `M = W^T I W`); about half the arithmetic. Not finite at `theta = +-pi/2`.
    #[inline(always)]
    pub fn euler_acceleration(
        &self,
        eta_d: &Vector3<f64>,
        tau: &Vector3<f64>,
        m_b: &Vector3<f64>,
        inertia: &Inertia,
    ) -> Vector3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let (fd, td, pd) = (eta_d[0], eta_d[1], eta_d[2]);
        let inv_ct = 1.0 / ct;
        // omega = W eta_d.
        let ct_pd = ct * pd;
        let w1 = fd - st * pd;
        let w2 = cf * td + sf * ct_pd;
        let w3 = cf * ct_pd - sf * td;
        // M = M_b + W^-T tau (tau_to_body_moment with the shared 1 / Ctheta).
        let q = (tau[2] + st * tau[0]) * inv_ct;
        let m1 = m_b[0] + tau[0];
        let m2 = m_b[1] + (cf * tau[1] + sf * q);
        let m3 = m_b[2] + (cf * q - sf * tau[1]);
        // Euler's equations, I omega_dot = M - omega x (I omega).
        let [i1, i2, i3] = inertia.inverse;
        let [g1, g2, g3] = inertia.gyroscopic;
        let wd1 = m1 * i1 + g1 * (w2 * w3);
        let wd2 = m2 * i2 + g2 * (w3 * w1);
        let wd3 = m3 * i3 + g3 * (w1 * w2);
        // eta_dd = W^-1 (omega_dot - Wdot eta_d).
        let psi_dd = ((sf * wd2 + cf * wd3) + td * (fd + st * pd)) * inv_ct;
        let theta_dd = (cf * wd2 - sf * wd3) - ct_pd * fd;
        let phi_dd = (wd1 + ct_pd * td) + st * psi_dd;
        Vector3::new(phi_dd, theta_dd, psi_dd)
    }

    /// The third column of `R_BE` (eq. 2): the thrust direction in the earth frame.
    #[inline]
    pub fn thrust_direction(&self) -> Vector3<f64> {
        let Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        } = *self;
        Vector3::new(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
    }

    /// The full rotation `R_BE` of eq. (2); see [`rotation_matrix`].
    #[inline]
    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        let Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        } = *self;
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

    /// `W(eta)`, which maps the Euler rates to the body rates (`omega_b = W eta_d`); see
    /// [`body_rate_matrix`].
    #[inline]
    pub fn body_rate_matrix(&self) -> Matrix3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
    }

    /// The body rates `omega_b = W(eta) eta_d` of the Euler rates `eta_d`.
    #[inline]
    pub fn body_rates(&self, eta_d: &Vector3<f64>) -> Vector3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        Vector3::new(
            eta_d[0] - st * eta_d[2],
            cf * eta_d[1] + sf * ct * eta_d[2],
            -sf * eta_d[1] + cf * ct * eta_d[2],
        )
    }

    /// The generalized torque `tau = W^T M_b` of a body moment `M_b` (eq. 26 takes `tau`);
    /// see [`body_moment_to_tau`].
    #[inline]
    pub fn body_moment_to_tau(&self, m_b: &Vector3<f64>) -> Vector3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        Vector3::new(
            m_b[0],
            cf * m_b[1] - sf * m_b[2],
            -st * m_b[0] + sf * ct * m_b[1] + cf * ct * m_b[2],
        )
    }

    /// The body moment `M_b = W^-T tau` of a generalized torque `tau`, by solving
    /// `W^T M_b = tau` in closed form: `M_b1 = tau1`, `q = (tau3 + stheta tau1) / ctheta`,
    /// `M_b2 = cphi tau2 + sphi q`, `M_b3 = -sphi tau2 + cphi q`. Not finite at
    /// `theta = +-pi/2`, where `W` is singular.
    #[inline]
    pub fn tau_to_body_moment(&self, tau: &Vector3<f64>) -> Vector3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let q = (tau[2] + st * tau[0]) / ct;
        Vector3::new(tau[0], cf * tau[1] + sf * q, -sf * tau[1] + cf * q)
    }

    /// The inertia matrix `M(eta)` of eq. (10) (`W^T I W`); see [`mass_matrix`].
    #[inline]
    pub fn mass_matrix(&self, p: &QuadParams) -> Matrix3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let m13 = -p.ixx * st;
        let m22 = p.iyy * cf * cf + p.izz * sf * sf;
        let m23 = (p.iyy - p.izz) * cf * sf * ct;
        let m33 = p.ixx * st * st + p.iyy * sf * sf * ct * ct + p.izz * cf * cf * ct * ct;
        Matrix3::new(p.ixx, 0.0, m13, 0.0, m22, m23, m13, m23, m33)
    }

    /// The Coriolis matrix `C(eta, eta_d)` of eq. (9); see [`coriolis_matrix`].
    #[inline]
    pub fn coriolis_matrix(&self, eta_d: &Vector3<f64>, p: &QuadParams) -> Matrix3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let (fd, td, pd) = (eta_d[0], eta_d[1], eta_d[2]);
        let (ixx, iyy, izz) = (p.ixx, p.iyy, p.izz);
        let (sf2, cf2, ct2) = (sf * sf, cf * cf, ct * ct);

        let c12 = (iyy - izz) * (td * cf * sf + pd * sf2 * ct) + (izz - iyy) * pd * cf2 * ct
            - ixx * pd * ct;
        let c13 = (izz - iyy) * pd * cf * sf * ct2;
        let c21 = (izz - iyy) * (td * cf * sf + pd * sf2 * ct)
            + (iyy - izz) * pd * cf2 * ct
            + ixx * pd * ct;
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

    /// The Coriolis vector `C(eta, eta_d) eta_d`: all that the plant (eq. 26) and the IntSMC
    /// law (eq. 32) need of `C`. It is [`coriolis_matrix`](Self::coriolis_matrix) times
    /// `eta_d`, multiplied out and collected, which takes half the arithmetic. With
    /// `a = Iyy - Izz`, `P = cphi sphi`, `D = cphi^2 - sphi^2`,
    /// `K = Ixx - Iyy sphi^2 - Izz cphi^2` and `C12 = a P thetad - (a D + Ixx) ctheta psid`
    /// (`C21 = -C12`):
    ///
    /// ```text
    /// (C eta_d)_1 = C12 thetad - a P ctheta^2 psid^2
    /// (C eta_d)_2 = -C12 phid - a P phid thetad - K stheta ctheta psid^2
    /// (C eta_d)_3 = ctheta phid ((a D - Ixx) thetad + 2 a P ctheta psid)
    ///               + stheta thetad (2 K ctheta psid - a P thetad)
    /// ```
    #[inline]
    pub fn coriolis_vector(&self, eta_d: &Vector3<f64>, p: &QuadParams) -> Vector3<f64> {
        let (sf, cf, st, ct) = (self.sf, self.cf, self.st, self.ct);
        let (fd, td, pd) = (eta_d[0], eta_d[1], eta_d[2]);
        let a = p.iyy - p.izz;
        let pp = cf * sf;
        let d = cf * cf - sf * sf;
        let k = p.ixx - p.iyy * sf * sf - p.izz * cf * cf;
        let c12 = a * pp * td - (a * d + p.ixx) * ct * pd;
        Vector3::new(
            c12 * td - a * pp * ct * ct * pd * pd,
            -c12 * fd - a * pp * fd * td - k * st * ct * pd * pd,
            ct * fd * ((a * d - p.ixx) * td + 2.0 * a * pp * ct * pd)
                + st * td * (2.0 * k * ct * pd - a * pp * td),
        )
    }
}

/// The third column of `R_BE` (eq. 2): the thrust direction in the earth frame.
pub fn thrust_direction(eta: &Vector3<f64>) -> Vector3<f64> {
    EulerTrig::new(eta).thrust_direction()
}

/// The full rotation `R_BE` of eq. (2).
pub fn rotation_matrix(eta: &Vector3<f64>) -> Matrix3<f64> {
    EulerTrig::new(eta).rotation_matrix()
}

/// `W(eta)`: the matrix that maps the Euler rates to the body rates, `omega_b = W eta_d`
/// (the inverse of eq. 3's `W_BE`). `M(eta) = W^T I W` (eq. 10), and a body moment `M_b`
/// acts on the Euler-angle coordinates as the generalized torque `tau = W^T M_b`.
pub fn body_rate_matrix(eta: &Vector3<f64>) -> Matrix3<f64> {
    EulerTrig::new(eta).body_rate_matrix()
}

/// The generalized torque `tau = W(eta)^T M_b` (what eq. 26 takes) of the body moment `M_b`
/// that rotors, mixers and geometric controllers work with.
pub fn body_moment_to_tau(eta: &Vector3<f64>, m_b: &Vector3<f64>) -> Vector3<f64> {
    EulerTrig::new(eta).body_moment_to_tau(m_b)
}

/// The body moment `M_b = W(eta)^-T tau` of the generalized torque `tau`: what a mixer must
/// make the rotors produce. Not finite at `theta = +-pi/2`.
pub fn tau_to_body_moment(eta: &Vector3<f64>, tau: &Vector3<f64>) -> Vector3<f64> {
    EulerTrig::new(eta).tau_to_body_moment(tau)
}

/// The inertia matrix `M(eta)` of eq. (10) (`W^T I W`), symmetric positive definite away from
/// `theta = +-pi/2`.
pub fn mass_matrix(eta: &Vector3<f64>, p: &QuadParams) -> Matrix3<f64> {
    EulerTrig::new(eta).mass_matrix(p)
}

/// The Coriolis matrix `C(eta, eta_d)` of eq. (9), in the form of `paper-notes.md`.
/// It satisfies `Mdot - 2C` skew-symmetric and `C eta_d = Mdot eta_d - 1/2 grad(eta_d^T M eta_d)`.
pub fn coriolis_matrix(eta: &Vector3<f64>, eta_d: &Vector3<f64>, p: &QuadParams) -> Matrix3<f64> {
    EulerTrig::new(eta).coriolis_matrix(eta_d, p)
}

/// The model uncertainty of Example 4.1, `Delta_i = xi_i + xi_d_i + sin t` (m/s^2).
pub fn uncertainty(t: f64, s: &State) -> Vector3<f64> {
    uncertainty_from_sine(sin(t), s)
}

/// [`uncertainty`] from `sin t`.
#[inline]
fn uncertainty_from_sine(sin_t: f64, s: &State) -> Vector3<f64> {
    Vector3::new(
        s[0] + s[6] + sin_t,
        s[1] + s[7] + sin_t,
        s[2] + s[8] + sin_t,
    )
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
/// `eta_dd = M^-1 (tau - C eta_d - D_eta)` (eq. 26, in its Newton-Euler form:
/// [`EulerTrig::euler_acceleration`]). `u = [T, tau1, tau2, tau3]`.
///
/// Returns a non-finite derivative at `theta = +-pi/2` (where `M` is singular); the closed
/// loop's envelope stops a flight well before that. An integrator that evaluates many stages
/// under the same `u` and `ext` should build the [`HeldInput`] once instead.
pub fn state_derivative(t: f64, s: &State, u: &[f64; 4], p: &QuadParams, ext: &External) -> State {
    HeldInput::new(u, p, ext).state_derivative(t, s, p)
}

/// What Euler's equations need of the principal inertias: `1 / I_i` and the gyroscopic
/// coefficients `(I_j - I_k) / I_i` of `omega_j omega_k` (`(i, j, k)` cyclic), computed once
/// per control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// `[1 / Ixx, 1 / Iyy, 1 / Izz]`.
    pub inverse: [f64; 3],
    /// `[(Iyy - Izz) / Ixx, (Izz - Ixx) / Iyy, (Ixx - Iyy) / Izz]`.
    pub gyroscopic: [f64; 3],
}

impl Inertia {
    /// The inertias of vehicle `p`.
    #[inline]
    pub fn new(p: &QuadParams) -> Self {
        let inverse = [1.0 / p.ixx, 1.0 / p.iyy, 1.0 / p.izz];
        Self {
            inverse,
            gyroscopic: [
                (p.iyy - p.izz) * inverse[0],
                (p.izz - p.ixx) * inverse[1],
                (p.ixx - p.iyy) * inverse[2],
            ],
        }
    }
}

/// The control and the disturbances as the plant sees them over one control period (they are
/// held constant: docs/algorithm.md 5), with the divisions by the mass and the inertias done
/// once for all the RK4 stages of the period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldInput {
    /// `T / m` (m/s^2).
    pub(crate) thrust_per_mass: f64,
    /// `D_xi / m` (m/s^2).
    pub(crate) force_per_mass: Vector3<f64>,
    /// The generalized torque `tau - D_eta` (N m).
    pub(crate) torque: Vector3<f64>,
    /// A body moment on top of `torque` (N m): the rotors', zero for the paper's plant.
    pub(crate) body_moment: Vector3<f64>,
    pub(crate) inertia: Inertia,
    pub(crate) uncertainty: bool,
}

impl HeldInput {
    /// Control `u = [T, tau1, tau2, tau3]` and what else acts (`ext`) on vehicle `p`.
    #[inline]
    pub fn new(u: &[f64; 4], p: &QuadParams, ext: &External) -> Self {
        Self {
            thrust_per_mass: u[0] / p.m,
            force_per_mass: ext.force / p.m,
            torque: Vector3::new(u[1], u[2], u[3]) - ext.torque,
            body_moment: Vector3::zeros(),
            inertia: Inertia::new(p),
            uncertainty: ext.uncertainty,
        }
    }

    /// [`state_derivative`] under this input at time `t`.
    pub fn state_derivative(&self, t: f64, s: &State, p: &QuadParams) -> State {
        let sin_t = if self.uncertainty { sin(t) } else { 0.0 };
        self.derivative_with_trig(sin_t, s, p, &EulerTrig::new(&attitude(s)))
    }

    /// The right-hand side for RK4 ([`crate::integrator::rk4_substeps_staged`]): the sines
    /// and cosines of the attitude and of `t` (the uncertainty) in full at the start of each
    /// step, by the addition formulas at the later stages ([`StageSines`]).
    #[inline(always)]
    pub fn rhs<'a>(&'a self, p: &'a QuadParams) -> RigidBodyRhs<'a> {
        RigidBodyRhs {
            held: self,
            p,
            drag: None,
            first_trig: None,
            sines: StageSines::UNSET,
        }
    }

    /// The derivative given `sin t` (used only by the uncertainty) and the sines and cosines
    /// of the attitude of `s`.
    #[inline(always)]
    pub fn derivative_with_trig(
        &self,
        sin_t: f64,
        s: &State,
        p: &QuadParams,
        trig: &EulerTrig,
    ) -> State {
        let eta_d = attitude_rate(s);
        let mut acc = trig.thrust_direction() * self.thrust_per_mass - self.force_per_mass;
        acc[2] -= p.g;
        if self.uncertainty {
            acc -= uncertainty_from_sine(sin_t, s);
        }
        let eta_dd =
            trig.euler_acceleration(&eta_d, &self.torque, &self.body_moment, &self.inertia);
        State::from_column_slice(&[
            s[6], s[7], s[8], s[9], s[10], s[11], acc[0], acc[1], acc[2], eta_dd[0], eta_dd[1],
            eta_dd[2],
        ])
    }
}

/// The sines and cosines an RK4 step needs at each of its stages: those of the attitude
/// `eta` (eq. 2's `R e3`, `W`) and `sin t` of the uncertainty (Example 4.1). A step computes
/// them in full at its start (`sincos` of the three angles and of `t`); the later stages are at
/// `eta + delta` (`delta = h/2 k` or `h k`) and `t + h/2` or `t + h`, whose sines follow from
/// the start's by the angle addition formulas ([`sincos_shifted`], to 2 ulps), the three
/// angles and the time as the four lanes of one call (two SSE2 pairs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageSines {
    /// `[phi, theta, psi, t]` at the start.
    x: [f64; 4],
    /// Their sines and cosines (`sin t = 0`, `cos t = 1` without the uncertainty).
    sin: [f64; 4],
    cos: [f64; 4],
    /// The step `dt`.
    dt: f64,
}

impl StageSines {
    /// At the start `(t, eta)` of a step of `dt`; `sin t` only `with_time`.
    #[inline(always)]
    pub fn start(t: f64, dt: f64, eta: &Vector3<f64>, with_time: bool) -> Self {
        Self::start_with(t, dt, eta, &EulerTrig::new(eta), with_time)
    }

    /// [`start`](Self::start) given `trig`, which must be `EulerTrig::new(eta)` (computed once
    /// by a caller that needs it too: the closed loop shares it with the controller and the
    /// metrics).
    #[inline(always)]
    pub fn start_with(
        t: f64,
        dt: f64,
        eta: &Vector3<f64>,
        trig: &EulerTrig,
        with_time: bool,
    ) -> Self {
        // A sub-step of a diverging flight may start from a non-finite attitude, whose sines
        // are NaN and never compare equal.
        debug_assert!(
            *trig == EulerTrig::new(eta) || eta.iter().any(|v| !v.is_finite()),
            "trig is not that of eta"
        );
        let (st, ct) = if with_time { sincos(t) } else { (0.0, 1.0) };
        Self {
            x: [eta[0], eta[1], eta[2], if with_time { t } else { 0.0 }],
            sin: [trig.sf, trig.st, trig.sp, st],
            cos: [trig.cf, trig.ct, trig.cp, ct],
            dt,
        }
    }

    /// Before the first step (level, at rest, `t = 0`).
    pub(crate) const UNSET: Self = Self {
        x: [0.0; 4],
        sin: [0.0; 4],
        cos: [1.0; 4],
        dt: 0.0,
    };

    /// The attitude's trig at the step's start.
    #[inline(always)]
    pub fn trig(&self) -> EulerTrig {
        trig_of(&self.sin, &self.cos)
    }

    /// `sin t` at the step's start (zero without the uncertainty).
    #[inline(always)]
    pub fn sin_t(&self) -> f64 {
        self.sin[3]
    }

    /// The attitude's trig and `sin t` at `stage`, whose attitude is the start's plus `delta`
    /// (bit for bit [`EulerTrig::shifted`], and `sin` of the time by the same formulas; the
    /// time lane means nothing without the uncertainty, which then does not read it).
    #[inline(always)]
    pub fn at(&self, stage: Stage, delta: &Vector3<f64>) -> (EulerTrig, f64) {
        let dt = match stage {
            Stage::Start => 0.0,
            Stage::Half => 0.5 * self.dt,
            Stage::End => self.dt,
        };
        let (s, c) = sincos_shifted(
            self.x,
            self.sin,
            self.cos,
            [delta[0], delta[1], delta[2], dt],
        );
        (trig_of(&s, &c), s[3])
    }
}

/// The [`EulerTrig`] of the first three lanes.
#[inline(always)]
fn trig_of(s: &[f64; 4], c: &[f64; 4]) -> EulerTrig {
    EulerTrig::from_lanes([s[0], s[1], s[2]], [c[0], c[1], c[2]])
}

/// Linear drag towards the wind's velocity, `F = -D (xi_d - v_wind)` (N, earth frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    /// `diag(D)` (N s/m).
    pub coefficients: [f64; 3],
    /// `v_wind` (m/s), held over the control period.
    pub wind: Vector3<f64>,
}

impl Drag {
    /// The drag force at velocity `v`.
    #[inline(always)]
    pub fn force(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            -self.coefficients[0] * (v[0] - self.wind[0]),
            -self.coefficients[1] * (v[1] - self.wind[1]),
            -self.coefficients[2] * (v[2] - self.wind[2]),
        )
    }
}

/// The rigid body's 12-state right-hand side under a [`HeldInput`] as RK4 evaluates it
/// ([`StagedRhs`]), with linear drag if the air has it.
#[derive(Debug, Clone, Copy)]
pub struct RigidBodyRhs<'a> {
    held: &'a HeldInput,
    p: &'a QuadParams,
    /// The drag and the disturbance force `D_xi` it is added to.
    drag: Option<(Drag, Vector3<f64>)>,
    /// The attitude's sines and cosines at the first step's start, if the caller has them.
    first_trig: Option<EulerTrig>,
    sines: StageSines,
}

impl RigidBodyRhs<'_> {
    /// With `drag` acting besides the disturbance force `force` of the held input (eq. 12
    /// subtracts `D_xi`; the drag is a force on the vehicle, so it enters with the opposite
    /// sign: `D_xi = force - drag`).
    #[inline(always)]
    pub fn with_drag(self, drag: Option<Drag>, force: Vector3<f64>) -> Self {
        Self {
            drag: drag.map(|d| (d, force)),
            ..self
        }
    }

    /// With `trig = EulerTrig::new(attitude(s0))` of the state `s0` the first step starts
    /// from, so that step does not compute it again.
    #[inline(always)]
    pub fn with_first_trig(self, trig: Option<&EulerTrig>) -> Self {
        Self {
            first_trig: trig.copied(),
            ..self
        }
    }

    #[inline(always)]
    fn derivative(&self, sin_t: f64, s: &State, trig: &EulerTrig) -> State {
        match &self.drag {
            None => self.held.derivative_with_trig(sin_t, s, self.p, trig),
            Some((d, force)) => {
                let held = HeldInput {
                    force_per_mass: (force - d.force(&velocity(s))) / self.p.m,
                    ..*self.held
                };
                held.derivative_with_trig(sin_t, s, self.p, trig)
            }
        }
    }
}

impl StagedRhs<12> for RigidBodyRhs<'_> {
    #[inline(always)]
    fn start(&mut self, t: f64, dt: f64, s: &State) -> State {
        let eta = attitude(s);
        self.sines = match self.first_trig.take() {
            Some(trig) => StageSines::start_with(t, dt, &eta, &trig, self.held.uncertainty),
            None => StageSines::start(t, dt, &eta, self.held.uncertainty),
        };
        self.derivative(self.sines.sin_t(), s, &self.sines.trig())
    }

    #[inline(always)]
    fn stage(&mut self, stage: Stage, s: &State, delta: &State) -> State {
        let (trig, sin_t) = self.sines.at(stage, &attitude(delta));
        self.derivative(sin_t, s, &trig)
    }
}

/// Solve `M x = r` for a symmetric positive definite 3x3 `M` in closed form,
/// `x = adj(M) r / det(M)`, from the six cofactors of the symmetric matrix (its upper triangle
/// is read) and one division. NaN if `M` is not positive definite: by Sylvester's criterion
/// its leading principal minors `m11`, `m11 m22 - m12^2` and `det M` must all be positive.
pub fn solve3(m: &Matrix3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let (m11, m12, m13) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (m22, m23, m33) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
    // Cofactors; the adjugate of a symmetric matrix is symmetric.
    let a11 = m22 * m33 - m23 * m23;
    let a12 = m13 * m23 - m12 * m33;
    let a13 = m12 * m23 - m13 * m22;
    let a22 = m11 * m33 - m13 * m13;
    let a23 = m12 * m13 - m11 * m23;
    let a33 = m11 * m22 - m12 * m12;
    let det = m11 * a11 + m12 * a12 + m13 * a13;
    // Written so that NaN entries also fail the test.
    if !(m11 > 0.0 && a33 > 0.0 && det > 0.0) {
        return Vector3::repeat(f64::NAN);
    }
    let inv_det = 1.0 / det;
    Vector3::new(
        (a11 * r[0] + a12 * r[1] + a13 * r[2]) * inv_det,
        (a12 * r[0] + a22 * r[1] + a23 * r[2]) * inv_det,
        (a13 * r[0] + a23 * r[1] + a33 * r[2]) * inv_det,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::cos;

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

    /// `[u(-a, a), u(-a, a), u(-b, b)]`: two bounded angles (or rates) and a third.
    fn random_vector(rng: &mut Lcg, a: f64, b: f64) -> Vector3<f64> {
        Vector3::new(rng.next(-a, a), rng.next(-a, a), rng.next(-b, b))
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
            let eta = random_vector(&mut rng, 1.2, 3.0);
            let w = body_rate_matrix(&eta);
            let i = Matrix3::from_diagonal(&Vector3::new(p.ixx, p.iyy, p.izz));
            let expected = w.transpose() * i * w;
            assert!((mass_matrix(&eta, &p) - expected).abs().max() < 1e-15);
        }
    }

    #[test]
    fn body_rates_are_the_rotation_rate_in_the_body_frame() {
        // The definition: [omega_b]x = R^T dR/dt along eta(t) = eta + t eta_d.
        let mut rng = Lcg(8);
        let h = 1e-6;
        for _ in 0..200 {
            let eta = random_vector(&mut rng, 1.4, 3.0);
            let eta_d = random_vector(&mut rng, 5.0, 5.0);
            let r_dot = (rotation_matrix(&(eta + eta_d * h)) - rotation_matrix(&(eta - eta_d * h)))
                / (2.0 * h);
            let skew = rotation_matrix(&eta).transpose() * r_dot;
            let omega = Vector3::new(skew[(2, 1)], skew[(0, 2)], skew[(1, 0)]);
            let w = body_rate_matrix(&eta);
            assert!(
                (w * eta_d - omega).abs().max() < 1e-8,
                "{}",
                w * eta_d - omega
            );
            assert_eq!(EulerTrig::new(&eta).body_rates(&eta_d), w * eta_d);
        }
    }

    #[test]
    fn body_moment_and_generalized_torque_round_trip() {
        let mut rng = Lcg(9);
        for _ in 0..500 {
            let eta = random_vector(&mut rng, 1.45, 3.0);
            let m_b = random_vector(&mut rng, 2.0, 2.0);
            let tau = body_moment_to_tau(&eta, &m_b);
            let w = body_rate_matrix(&eta);
            assert!((tau - w.transpose() * m_b).abs().max() < 1e-15);
            // W^-T loses about cond(W) ~ 1 / cos(theta) digits (up to ~8 here).
            let back = tau_to_body_moment(&eta, &tau);
            assert!((back - m_b).abs().max() < 1e-14, "{}", back - m_b);
            let again = body_moment_to_tau(&eta, &tau_to_body_moment(&eta, &m_b));
            assert!((again - m_b).abs().max() < 1e-14);
        }
        // The power a moment delivers is the same in both coordinates: tau . eta_d = M_b . omega_b.
        let eta = Vector3::new(0.4, -0.7, 1.9);
        let (m_b, eta_d) = (Vector3::new(0.3, -0.1, 0.05), Vector3::new(1.0, 2.0, -3.0));
        let power_euler = body_moment_to_tau(&eta, &m_b).dot(&eta_d);
        let power_body = m_b.dot(&(body_rate_matrix(&eta) * eta_d));
        assert!((power_euler - power_body).abs() < 1e-15);
    }

    #[test]
    fn mdot_minus_2c_is_skew_symmetric() {
        let p = params();
        let mut rng = Lcg(2);
        for _ in 0..200 {
            let eta = random_vector(&mut rng, 1.3, 3.0);
            let eta_d = random_vector(&mut rng, 5.0, 5.0);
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
            let eta = random_vector(&mut rng, 1.3, 3.0);
            let eta_d = random_vector(&mut rng, 5.0, 5.0);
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
    fn sincos_is_bit_identical_to_sin_and_cos() {
        let mut rng = Lcg(4);
        let special = [
            0.0, -0.0, 1e-300, 1e-9, 2e-8, -3e-8, 0.785, 0.786, 2.4, -3.9, 40.0, 1e6,
        ];
        let random = (0..2000).map(|_| rng.next(-60.0, 60.0));
        for x in special.into_iter().chain(random) {
            let (s, c) = sincos(x);
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (sin(x).to_bits(), cos(x).to_bits()),
                "{x}"
            );
        }
    }

    #[test]
    fn closed_form_solve_matches_cholesky() {
        let p = params();
        let mut rng = Lcg(5);
        for _ in 0..500 {
            let eta = random_vector(&mut rng, 1.5, 3.0);
            let r = random_vector(&mut rng, 1.0, 1.0);
            let m = mass_matrix(&eta, &p);
            let x = solve3(&m, &r);
            let expected = m.cholesky().unwrap().solve(&r);
            let scale = expected.abs().max();
            assert!(
                (x - expected).abs().max() < 1e-13 * scale,
                "{x} vs {expected}"
            );
            // Residuals of both are a few 1e-14 up to theta = 1.5 rad (cond(M) up to ~650).
            assert!((m * x - r).abs().max() < 1e-13);
        }
    }

    #[test]
    fn solve_rejects_what_is_not_positive_definite() {
        let r = Vector3::new(1.0, 2.0, 3.0);
        let indefinite = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
        let singular = Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        let mut nan = Matrix3::identity();
        nan[(2, 2)] = f64::NAN;
        for m in [indefinite, singular, nan, -Matrix3::identity()] {
            assert!(solve3(&m, &r).iter().all(|v| v.is_nan()), "{m}");
        }
        assert_eq!(solve3(&Matrix3::identity(), &r), r);
    }

    #[test]
    fn coriolis_vector_is_the_matrix_times_the_rates() {
        let p = params();
        let mut rng = Lcg(6);
        for _ in 0..500 {
            let eta = random_vector(&mut rng, 1.5, 3.0);
            let eta_d = random_vector(&mut rng, 5.0, 5.0);
            let trig = EulerTrig::new(&eta);
            let expected = coriolis_matrix(&eta, &eta_d, &p) * eta_d;
            let v = trig.coriolis_vector(&eta_d, &p);
            // Rounding only: relative to the size of the terms (|C| |eta_d| ~ I |eta_d|^2).
            let scale = p.izz * eta_d.norm_squared();
            assert!(
                (v - expected).abs().max() < 1e-14 * scale,
                "{v} vs {expected}"
            );
        }
    }

    #[test]
    fn newton_euler_is_the_lagrange_euler_form() {
        // eta_dd = W^-1 (I^-1 (W^-T tau - omega x I omega) - Wdot eta_d) and
        // M^-1 (tau - C eta_d) with M = W^T I W are the same function: to rounding.
        let p = params();
        let inertia = Inertia::new(&p);
        let mut rng = Lcg(10);
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let eta = random_vector(&mut rng, 1.3, 3.0);
            let eta_d = random_vector(&mut rng, 5.0, 5.0);
            let tau = random_vector(&mut rng, 0.5, 0.5);
            let d = random_vector(&mut rng, 0.2, 0.2);
            // Half the cases with a body moment (the rotors') instead of a generalized torque.
            let m_b = if i % 2 == 0 {
                Vector3::zeros()
            } else {
                random_vector(&mut rng, 0.5, 0.5)
            };
            let trig = EulerTrig::new(&eta);
            let got = trig.euler_acceleration(&eta_d, &(tau - d), &m_b, &inertia);
            let generalized = tau + trig.body_moment_to_tau(&m_b);
            let rhs = generalized - trig.coriolis_vector(&eta_d, &p) - d;
            let expected = solve3(&mass_matrix(&eta, &p), &rhs);
            let rel = (got - expected).abs().max() / expected.abs().max();
            worst = worst.max(rel);
            assert!(rel < 1e-12, "{got} vs {expected}: {rel:e}");
        }
        assert!(
            worst > 0.0,
            "two formulations do not round alike everywhere"
        );
        // Not finite where W is singular, as M^-1 is not.
        let trig = EulerTrig::new(&Vector3::new(0.2, core::f64::consts::FRAC_PI_2, 0.1));
        let trig = EulerTrig { ct: 0.0, ..trig };
        let v = Vector3::new(1.0, 1.0, 1.0);
        let bad = trig.euler_acceleration(&v, &v, &Vector3::zeros(), &inertia);
        assert!(bad.iter().any(|x| !x.is_finite()));
    }

    #[test]
    fn inertia_terms_are_euler_equations_coefficients() {
        let p = params();
        let i = Inertia::new(&p);
        assert_eq!(i.inverse, [1.0 / p.ixx, 1.0 / p.iyy, 1.0 / p.izz]);
        // Torque-free spin about a principal axis is steady; about x with a small y rate,
        // omega_dot_z = (Ixx - Iyy) / Izz omega_x omega_y, and at eta = 0 (W = 1,
        // Wdot eta_d = [0, 0, -phid thetad]) psi_dd = omega_dot_z + phid thetad.
        let trig = EulerTrig::new(&Vector3::zeros());
        let zero = Vector3::zeros();
        let spin = trig.euler_acceleration(&Vector3::new(0.0, 0.0, 3.0), &zero, &zero, &i);
        assert_eq!(spin, zero);
        let wobble = trig.euler_acceleration(&Vector3::new(2.0, 0.5, 0.0), &zero, &zero, &i);
        let expected_z = (p.ixx - p.iyy) / p.izz * 2.0 * 0.5 + 2.0 * 0.5;
        assert!(
            (wobble[2] - expected_z).abs() < 1e-15 * expected_z.abs(),
            "{wobble}"
        );
    }

    #[test]
    fn the_staged_right_hand_side_is_the_state_derivative() {
        let p = params();
        let ext = External {
            force: Vector3::new(0.5, -1.0, 2.0),
            torque: Vector3::new(0.1, 0.0, -0.2),
            uncertainty: true,
        };
        let u = [8.0, 0.01, -0.02, 0.005];
        let held = HeldInput::new(&u, &p, &ext);
        let mut f = held.rhs(&p);
        let mut rng = Lcg(7);
        let dt = 1e-3;
        for t in [0.0, 0.5, 1.0, 12.25, 39.999] {
            for _ in 0..200 {
                let mut s = State::zeros();
                for v in s.iter_mut() {
                    *v = rng.next(-1.0, 1.0);
                }
                s[5] = rng.next(-7.0, 7.0);
                // At the start: the same sines, the same bits.
                let k1 = f.start(t, dt, &s);
                assert_eq!(k1, state_derivative(t, &s, &u, &p, &ext), "t = {t}");
                // At a later stage: the addition formulas, to rounding.
                for (stage, offset, rates) in [(Stage::Half, 0.5 * dt, 5.0), (Stage::End, dt, 50.0)]
                {
                    let mut delta = State::zeros();
                    for v in delta.iter_mut() {
                        *v = rng.next(-rates, rates) * offset;
                    }
                    let at = s + delta;
                    let got = f.stage(stage, &at, &delta);
                    let expected = state_derivative(t + offset, &at, &u, &p, &ext);
                    let err = (got - expected).abs().max() / expected.abs().max();
                    assert!(err < 1e-13, "t = {t}, {stage:?}: {err:e}");
                }
            }
        }
    }

    #[test]
    fn stage_sines_are_the_shifted_trig_and_the_shifted_time() {
        let mut rng = Lcg(13);
        for i in 0..5000 {
            let eta = random_vector(&mut rng, 1.4, 6.0);
            let dt = [1e-3, 2e-3, 0.05][i % 3]; // the last past the polynomials' limit
            let t = rng.next(0.0, 100.0);
            let sines = StageSines::start(t, dt, &eta, true);
            assert_eq!(sines.trig(), EulerTrig::new(&eta));
            assert_eq!(sines.sin_t().to_bits(), sin(t).to_bits());
            for (stage, offset) in [(Stage::Half, 0.5 * dt), (Stage::End, dt)] {
                let delta = random_vector(&mut rng, 0.02, 0.02);
                let (trig, sin_t) = sines.at(stage, &delta);
                assert_eq!(trig, EulerTrig::new(&eta).shifted(&eta, &delta));
                let (s, c) = sincos(t);
                let ([expected], _) = sincos_shifted([t], [s], [c], [offset]);
                assert_eq!(sin_t.to_bits(), expected.to_bits());
                // And the sine of the stage's time to rounding (of t + offset: ulp(100) / 2).
                assert!((sin_t - sin(t + offset)).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn the_staged_step_is_the_plain_step_to_rounding() {
        // One implementation of RK4 for both; the plant's stages differ from the plain ones
        // only by rounding (the sines of `eta + delta` by the addition formulas).
        let p = QuadParams::default();
        let ext = External {
            uncertainty: true,
            ..External::default()
        };
        let u = [7.5, 0.002, -0.001, 0.0005];
        let held = HeldInput::new(&u, &p, &ext);
        let mut rng = Lcg(12);
        for k in 0..2000u64 {
            let mut s = State::zeros();
            for v in s.iter_mut() {
                *v = rng.next(-1.0, 1.0);
            }
            s[11] = rng.next(-20.0, 20.0); // psid up to 20 rad/s: some stages past the limit
            let (t, h) = (k as f64 * 0.02, 1e-3);
            let mut plain = |t: f64, s: &State| state_derivative(t, s, &u, &p, &ext);
            let expected = crate::integrator::rk4_substeps(&mut plain, t, &s, h, 2);
            let got = crate::integrator::rk4_substeps_staged(&mut held.rhs(&p), t, &s, h, 2);
            assert!((got - expected).abs().max() < 1e-14, "{}", got - expected);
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
