//! Backstepping and integral backstepping position laws (the translational part of the
//! paper's BS/NLH-infinity and IntBS/NLH-infinity comparisons; docs/algorithm.md 11).

use nalgebra::Vector3;

use super::guard::all_finite;
use super::hierarchical::PositionLaw;
use super::{Diagnostics, Gains};
use crate::dynamics::{position, velocity, State};
use crate::params::QuadParams;
use crate::trajectory::RefSample;

/// `e1 = xi_r - xi`, `alpha = xi_r_d + K1 e1 (+ lambda chi)`, `e2 = alpha - xi_d`.
/// Plain: `a = xi_r_dd + K1 (xi_r_d - xi_d) + e1 + K2 e2 + g e3`.
/// Integral: `a = xi_r_dd + (1 - K1^2 + lambda) e1 + (K1 + K2) e2 - K1 lambda chi + g e3`,
/// `chi = int e1` (Lyapunov `V = (lambda chi^2 + e1^2 + e2^2)/2`, `Vdot = -K1 e1^2 - K2 e2^2`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backstepping {
    k1: f64,
    k2: f64,
    lambda: f64,
    integral: bool,
    /// `chi = int e1 dt` (integral variant only).
    pub chi: Vector3<f64>,
}

impl Backstepping {
    pub fn new(g: &Gains, integral: bool) -> Self {
        Self {
            k1: g.bs_k1,
            k2: g.bs_k2,
            lambda: g.bs_lambda,
            integral,
            chi: Vector3::zeros(),
        }
    }
}

impl PositionLaw for Backstepping {
    type States = Vector3<f64>;

    fn reset(&mut self) {
        self.chi = Vector3::zeros();
    }

    fn states(&self) -> Self::States {
        self.chi
    }

    fn restore(&mut self, states: Self::States) {
        self.chi = states;
    }

    fn nonfinite_state(&self) -> Option<&'static str> {
        (!all_finite(self.chi.as_slice())).then_some("position integral chi")
    }

    fn desired_acceleration(
        &mut self,
        s: &State,
        r: &RefSample,
        p: &QuadParams,
        h: f64,
        hold: bool,
        _diag: &mut Diagnostics,
    ) -> Vector3<f64> {
        let e1 = r.pos - position(s);
        let mut a = if self.integral {
            let e2 = r.vel + e1 * self.k1 + self.chi * self.lambda - velocity(s);
            let a = r.acc + e1 * (1.0 - self.k1 * self.k1 + self.lambda) + e2 * (self.k1 + self.k2)
                - self.chi * (self.k1 * self.lambda);
            if !hold {
                self.chi += e1 * h;
            }
            a
        } else {
            let e2 = r.vel + e1 * self.k1 - velocity(s);
            r.acc + (r.vel - velocity(s)) * self.k1 + e1 + e2 * self.k2
        };
        a[2] += p.g;
        a
    }
}
