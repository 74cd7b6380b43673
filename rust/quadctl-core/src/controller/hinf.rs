//! The nonlinear H-infinity attitude law of Raffo et al. (the paper's comparison in Example
//! 4.3), with optional integral action (`paper-notes.md`, docs/algorithm.md 11).

use nalgebra::{Matrix3, Vector3};

use super::attitude_reference::AttitudeRef;
use super::hierarchical::AttitudeLaw;
use super::Gains;
use crate::dynamics::{attitude, attitude_rate, coriolis_matrix, mass_matrix, solve3, State};
use crate::math::sqrt;
use crate::params::QuadParams;

/// `tau = M eta_r_dd + C eta_r_d - M (K_D e_d + K_P e + K_I int e)` with `e = eta - eta_r`,
/// `k = sqrt(w2^2 + 2 w1 w3) / w1`, `X = M^-1 (C + wu^-2 I)`, `K_D = k I + X`,
/// `K_P = (w3/w1) I + k X`, `K_I = (w3/w1) X`. Without integral action `w3 = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HinfAttitude {
    w1: f64,
    w3: f64,
    k: f64,
    inv_wu2: f64,
    /// `int e dt`.
    pub integral: Vector3<f64>,
}

impl HinfAttitude {
    pub fn new(g: &Gains, integral: bool) -> Self {
        let w3 = if integral { g.hinf_w3 } else { 0.0 };
        Self {
            w1: g.hinf_w1,
            w3,
            k: sqrt(g.hinf_w2 * g.hinf_w2 + 2.0 * g.hinf_w1 * w3) / g.hinf_w1,
            inv_wu2: 1.0 / (g.hinf_wu * g.hinf_wu),
            integral: Vector3::zeros(),
        }
    }
}

impl AttitudeLaw for HinfAttitude {
    fn reset(&mut self) {
        self.integral = Vector3::zeros();
    }

    fn torque(&mut self, r: &AttitudeRef, s: &State, p: &QuadParams, h: f64) -> Vector3<f64> {
        let eta = attitude(s);
        let eta_d = attitude_rate(s);
        let e = eta - r.eta;
        let ed = eta_d - r.eta_d;
        let m = mass_matrix(&eta, p);
        let c = coriolis_matrix(&eta, &eta_d, p);
        let cw = c + Matrix3::identity() * self.inv_wu2;
        // X y = M^-1 (C + wu^-2 I) y, applied to vectors without forming M^-1.
        let x = |y: &Vector3<f64>| solve3(&m, &(cw * y));
        let ratio = self.w3 / self.w1;
        let feedback =
            ed * self.k + x(&ed) + e * ratio + x(&e) * self.k + x(&self.integral) * ratio;
        let tau = m * (r.eta_dd - feedback) + c * r.eta_d;
        self.integral += e * h;
        tau
    }
}
