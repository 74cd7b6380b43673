//! From a desired acceleration to the thrust and the attitude references (eqs. 20, 25 and the
//! command filter of `paper-notes.md`), shared by every controller.

use nalgebra::Vector3;

use super::{FLAG_PHI_CLAMP, FLAG_THETA_CLAMP, FLAG_THRUST_FLOOR};
use crate::dynamics::EulerTrig;
use crate::math::{asin, cos};
use crate::params::QuadParams;

/// The thrust and unfiltered attitude command of eq. (25), with the clamp flags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeCommand {
    pub thrust: f64,
    pub phi: f64,
    pub theta: f64,
    pub flags: u8,
}

/// Eqs. (20), (11), (25): desired acceleration `a` (including `g e3`) to `T, phi_r, theta_r`.
///
/// `T = m a_z / (cos theta cos phi)` with the measured angles, floored at `thrust_min`;
/// `u1 = m a_x / T`, `u2 = m a_y / T` (the force reading of `paper-notes.md`); the arcsin
/// arguments are clamped to `[-1, 1]` and every clamp is flagged. The measured yaw rotates the
/// thrust (eq. 11), so it is the one used in (25). `trig` holds the sines and cosines of the
/// measured attitude (the controller computes them once per update for this and for `M`, `C`).
pub fn thrust_and_attitude(
    a: &Vector3<f64>,
    trig: &EulerTrig,
    p: &QuadParams,
    thrust_min: f64,
) -> AttitudeCommand {
    let mut flags = 0;
    let mut thrust = p.m * a[2] / (trig.ct * trig.cf);
    // A NaN thrust is floored too, so the division below stays finite.
    if thrust.is_nan() || thrust < thrust_min {
        thrust = thrust_min;
        flags |= FLAG_THRUST_FLOOR;
    }
    let u1 = p.m * a[0] / thrust;
    let u2 = p.m * a[1] / thrust;
    let (sp, cp) = (trig.sp, trig.cp);
    let (arg_phi, clamped) = clamp_unit(u1 * sp - u2 * cp);
    if clamped {
        flags |= FLAG_PHI_CLAMP;
    }
    let phi = asin(arg_phi);
    let (arg_theta, clamped) = clamp_unit((u1 * cp + u2 * sp) / cos(phi));
    if clamped {
        flags |= FLAG_THETA_CLAMP;
    }
    AttitudeCommand {
        thrust,
        phi,
        theta: asin(arg_theta),
        flags,
    }
}

fn clamp_unit(x: f64) -> (f64, bool) {
    if x > 1.0 {
        (1.0, true)
    } else if x < -1.0 {
        (-1.0, true)
    } else {
        (x, false)
    }
}

/// A second-order command filter `y'' = wn^2 (c - y) - 2 zeta wn y'`, advanced by
/// semi-implicit Euler once per control period (docs/algorithm.md 9.4). It turns the attitude
/// command of eq. (25), which has no closed-form derivatives, into `eta_r, eta_r_d, eta_r_dd`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandFilter {
    wn: f64,
    zeta: f64,
    y: f64,
    yd: f64,
    initialized: bool,
}

impl CommandFilter {
    pub fn new(wn: f64, zeta: f64) -> Self {
        Self {
            wn,
            zeta,
            y: 0.0,
            yd: 0.0,
            initialized: false,
        }
    }

    pub fn reset(&mut self) {
        self.y = 0.0;
        self.yd = 0.0;
        self.initialized = false;
    }

    /// Whether the filter's state `y, y'` is finite.
    pub fn is_finite(&self) -> bool {
        self.y.is_finite() && self.yd.is_finite()
    }

    /// Output `[y, y', y'']` for input `c`, then advance by `h`. The first call after a reset
    /// starts the filter at rest on its input.
    pub fn update(&mut self, c: f64, h: f64) -> [f64; 3] {
        if !self.initialized {
            self.y = c;
            self.yd = 0.0;
            self.initialized = true;
        }
        let ydd = self.wn * self.wn * (c - self.y) - 2.0 * self.zeta * self.wn * self.yd;
        let out = [self.y, self.yd, ydd];
        self.yd += h * ydd;
        self.y += h * self.yd;
        out
    }
}

/// The attitude references an attitude law tracks: `eta_r` and its two derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeRef {
    pub eta: Vector3<f64>,
    pub eta_d: Vector3<f64>,
    pub eta_dd: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{attitude, State};

    fn trig(s: &State) -> EulerTrig {
        EulerTrig::new(&attitude(s))
    }

    #[test]
    fn hover_needs_level_attitude_and_weight() {
        let p = QuadParams::default();
        let s = State::zeros();
        let cmd = thrust_and_attitude(&Vector3::new(0.0, 0.0, p.g), &trig(&s), &p, 0.1);
        assert!((cmd.thrust - p.m * p.g).abs() < 1e-12);
        assert_eq!((cmd.phi, cmd.theta, cmd.flags), (0.0, 0.0, 0));
    }

    #[test]
    fn attitude_command_reproduces_the_force_direction() {
        // At zero yaw, tilting by theta gives u1 = sin(theta) cos(phi) and u2 = -sin(phi) (eq. 11).
        let p = QuadParams::default();
        let mut s = State::zeros();
        s[5] = 0.4;
        let a = Vector3::new(1.2, -0.7, p.g + 0.5);
        let cmd = thrust_and_attitude(&a, &trig(&s), &p, 0.1);
        let eta = Vector3::new(cmd.phi, cmd.theta, s[5]);
        let dir = crate::dynamics::thrust_direction(&eta);
        // The horizontal force of the command equals m a_x, m a_y.
        assert!((cmd.thrust * dir[0] - p.m * a[0]).abs() < 1e-12);
        assert!((cmd.thrust * dir[1] - p.m * a[1]).abs() < 1e-12);
    }

    #[test]
    fn clamps_and_floors_are_flagged() {
        let p = QuadParams::default();
        let s = State::zeros();
        let cmd = thrust_and_attitude(&Vector3::new(100.0, 0.0, 0.1), &trig(&s), &p, 0.5);
        assert_eq!(cmd.flags & FLAG_THETA_CLAMP, FLAG_THETA_CLAMP);
        let cmd = thrust_and_attitude(&Vector3::new(0.0, 0.0, -3.0), &trig(&s), &p, 0.5);
        assert_eq!(cmd.flags, FLAG_THRUST_FLOOR);
        assert_eq!(cmd.thrust, 0.5);
    }

    #[test]
    fn filter_settles_on_a_step_with_unit_gain() {
        let mut f = CommandFilter::new(50.0, 1.0);
        assert_eq!(f.update(0.0, 1e-3), [0.0, 0.0, 0.0]);
        let mut out = [0.0; 3];
        for _ in 0..1000 {
            out = f.update(0.3, 1e-3);
        }
        assert!((out[0] - 0.3).abs() < 1e-9 && out[1].abs() < 1e-7);
    }
}
