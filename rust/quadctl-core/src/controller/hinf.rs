//! The nonlinear H-infinity attitude law of Raffo et al. (the paper's comparison in Example
//! 4.3), with optional integral action (`paper-notes.md`, docs/algorithm.md 11).

use nalgebra::Vector3;

use super::attitude_reference::AttitudeRef;
use super::guard::all_finite;
use super::hierarchical::AttitudeLaw;
use super::Gains;
use crate::dynamics::{attitude, attitude_rate, EulerTrig, State};
use crate::math::sqrt;
use crate::params::QuadParams;

/// `tau = M eta_r_dd + C eta_r_d - M (K_D e_d + K_P e + K_I int e)` with `e = eta - eta_r`,
/// `k = sqrt(w2^2 + 2 w1 w3) / w1`, `X = M^-1 (C + wu^-2 I)`, `K_D = k I + X`,
/// `K_P = (w3/w1) I + k X`, `K_I = (w3/w1) X`. Without integral action `w3 = 0`.
///
/// Every `X` term is multiplied by `M` again, and `M X = C + wu^-2 I`, so the law is computed
/// without solving with `M`:
/// `tau = M (eta_r_dd - k e_d - (w3/w1) e) - (C + wu^-2 I)(e_d + k e + (w3/w1) int e) + C eta_r_d`.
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
    type States = Vector3<f64>;

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
    }

    fn states(&self) -> Self::States {
        self.integral
    }

    fn restore(&mut self, states: Self::States) {
        self.integral = states;
    }

    fn nonfinite_state(&self) -> Option<&'static str> {
        (!all_finite(self.integral.as_slice())).then_some("attitude integral")
    }

    fn torque(
        &mut self,
        r: &AttitudeRef,
        s: &State,
        trig: &EulerTrig,
        p: &QuadParams,
        h: f64,
        hold: &[bool; 3],
    ) -> Vector3<f64> {
        let eta = attitude(s);
        let eta_d = attitude_rate(s);
        let e = eta - r.eta;
        let ed = eta_d - r.eta_d;
        let m = trig.mass_matrix(p);
        let c = trig.coriolis_matrix(&eta_d, p);
        let ratio = self.w3 / self.w1;
        // K_D e_d + K_P e + K_I z = (k e_d + (w3/w1) e) + X y, y = e_d + k e + (w3/w1) z.
        let direct = ed * self.k + e * ratio;
        let y = ed + e * self.k + self.integral * ratio;
        // M X y = (C + wu^-2 I) y: no solve with M.
        let mxy = c * y + y * self.inv_wu2;
        let tau = m * (r.eta_dd - direct) - mxy + c * r.eta_d;
        for i in 0..3 {
            if !hold[i] {
                self.integral[i] += e[i] * h;
            }
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::Gains;
    use nalgebra::Matrix3;

    /// The law as docs/algorithm.md writes it, with `X = M^-1 (C + wu^-2 I)` formed.
    fn documented(law: &HinfAttitude, r: &AttitudeRef, s: &State, p: &QuadParams) -> Vector3<f64> {
        let (eta, eta_d) = (attitude(s), attitude_rate(s));
        let (m, c) = (
            crate::dynamics::mass_matrix(&eta, p),
            crate::dynamics::coriolis_matrix(&eta, &eta_d, p),
        );
        let x = m.try_inverse().unwrap() * (c + Matrix3::identity() * law.inv_wu2);
        let ratio = law.w3 / law.w1;
        let k_d = Matrix3::identity() * law.k + x;
        let k_p = Matrix3::identity() * ratio + x * law.k;
        let k_i = x * ratio;
        let (e, ed) = (eta - r.eta, eta_d - r.eta_d);
        m * r.eta_dd + c * r.eta_d - m * (k_d * ed + k_p * e + k_i * law.integral)
    }

    #[test]
    fn torque_is_the_documented_law() {
        let p = QuadParams {
            iyy: 0.0052,
            ..QuadParams::default()
        };
        let mut seed = 5u64;
        let mut next = |lo: f64, hi: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        for integral in [false, true] {
            let mut law = HinfAttitude::new(&Gains::default(), integral);
            for _ in 0..200 {
                let mut s = State::zeros();
                for i in 3..6 {
                    s[i] = next(-1.2, 1.2);
                    s[i + 6] = next(-3.0, 3.0);
                }
                let r = AttitudeRef {
                    eta: Vector3::new(next(-1.0, 1.0), next(-1.0, 1.0), next(-1.0, 1.0)),
                    eta_d: Vector3::new(next(-2.0, 2.0), next(-2.0, 2.0), next(-2.0, 2.0)),
                    eta_dd: Vector3::new(next(-9.0, 9.0), next(-9.0, 9.0), next(-9.0, 9.0)),
                };
                law.integral = Vector3::new(next(-0.1, 0.1), next(-0.1, 0.1), next(-0.1, 0.1));
                let expected = documented(&law, &r, &s, &p);
                let trig = EulerTrig::new(&attitude(&s));
                let tau = law.torque(&r, &s, &trig, &p, 1e-3, &[false; 3]);
                let scale = 1.0 + expected.abs().max();
                assert!(
                    (tau - expected).abs().max() < 1e-12 * scale,
                    "{tau} vs {expected}"
                );
            }
        }
    }
}
