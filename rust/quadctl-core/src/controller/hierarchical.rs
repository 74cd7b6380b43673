//! The hierarchical structure of Figure 2: a position law, the conversion to thrust and
//! attitude command (eq. 25), the command filter, and an attitude law.

use nalgebra::Vector3;

use super::attitude_reference::{thrust_and_attitude, AttitudeRef, CommandFilter};
use super::{Controller, Diagnostics, Gains};
use crate::dynamics::{attitude, EulerTrig, State};
use crate::params::QuadParams;
use crate::trajectory::RefSample;

/// A translational law: the desired acceleration `a` (with `g e3`) the thrust must produce.
pub trait PositionLaw {
    fn reset(&mut self);
    /// The first of the law's internal states that is not finite, by name (see
    /// [`Controller::nonfinite_state`]); `None` for a law without states.
    fn nonfinite_state(&self) -> Option<&'static str> {
        None
    }
    /// One period of length `h`; may fill `f_hat` and `w_norm` of `diag`.
    fn desired_acceleration(
        &mut self,
        s: &State,
        r: &RefSample,
        p: &QuadParams,
        h: f64,
        diag: &mut Diagnostics,
    ) -> Vector3<f64>;
}

/// A rotational law: the generalized torques `tau` that track the attitude references.
pub trait AttitudeLaw {
    fn reset(&mut self);
    /// The first of the law's internal states that is not finite, by name (see
    /// [`Controller::nonfinite_state`]); `None` for a law without states.
    fn nonfinite_state(&self) -> Option<&'static str> {
        None
    }
    /// One period of length `h`; `trig` holds the sines and cosines of the measured attitude
    /// of `s` (for `M(eta)` and `C(eta, eta_d)`).
    fn torque(
        &mut self,
        r: &AttitudeRef,
        s: &State,
        trig: &EulerTrig,
        p: &QuadParams,
        h: f64,
    ) -> Vector3<f64>;
}

/// Position law `P` and attitude law `A` composed as in Figure 2.
#[derive(Debug, Clone)]
pub struct Hierarchical<P, A> {
    params: QuadParams,
    h: f64,
    thrust_min: f64,
    pub position: P,
    pub attitude: A,
    phi_filter: CommandFilter,
    theta_filter: CommandFilter,
    diag: Diagnostics,
}

impl<P: PositionLaw, A: AttitudeLaw> Hierarchical<P, A> {
    /// `params` and `gains` are assumed validated (see `AnyController::new`).
    pub fn new(params: QuadParams, gains: &Gains, rate_hz: f64, position: P, attitude: A) -> Self {
        Self {
            params,
            h: 1.0 / rate_hz,
            thrust_min: gains.thrust_min_ratio * params.m * params.g,
            position,
            attitude,
            phi_filter: CommandFilter::new(gains.filter_wn, gains.filter_zeta),
            theta_filter: CommandFilter::new(gains.filter_wn, gains.filter_zeta),
            diag: Diagnostics::default(),
        }
    }
}

impl<P: PositionLaw, A: AttitudeLaw> Controller for Hierarchical<P, A> {
    fn reset(&mut self) {
        self.position.reset();
        self.attitude.reset();
        self.phi_filter.reset();
        self.theta_filter.reset();
        self.diag = Diagnostics::default();
    }

    fn update(&mut self, _t: f64, s: &State, r: &RefSample) -> [f64; 4] {
        let mut diag = Diagnostics::default();
        let a = self
            .position
            .desired_acceleration(s, r, &self.params, self.h, &mut diag);
        // The measured attitude's sines and cosines, once, for eq. (25) and for M and C.
        let trig = EulerTrig::new(&attitude(s));
        let cmd = thrust_and_attitude(&a, &trig, &self.params, self.thrust_min);
        let phi = self.phi_filter.update(cmd.phi, self.h);
        let theta = self.theta_filter.update(cmd.theta, self.h);
        let att = AttitudeRef {
            eta: Vector3::new(phi[0], theta[0], r.psi[0]),
            eta_d: Vector3::new(phi[1], theta[1], r.psi[1]),
            eta_dd: Vector3::new(phi[2], theta[2], r.psi[2]),
        };
        let tau = self.attitude.torque(&att, s, &trig, &self.params, self.h);
        diag.eta_r = att.eta;
        diag.eta_r_d = att.eta_d;
        diag.eta_r_dd = att.eta_dd;
        diag.attitude_command = [cmd.phi, cmd.theta];
        diag.flags = cmd.flags;
        self.diag = diag;
        [cmd.thrust, tau[0], tau[1], tau[2]]
    }

    fn diagnostics(&self) -> &Diagnostics {
        &self.diag
    }

    fn period(&self) -> f64 {
        self.h
    }

    fn nonfinite_state(&self) -> Option<&'static str> {
        self.position
            .nonfinite_state()
            .or_else(|| self.attitude.nonfinite_state())
            .or_else(|| (!self.phi_filter.is_finite()).then_some("phi command filter"))
            .or_else(|| (!self.theta_filter.is_finite()).then_some("theta command filter"))
    }
}
