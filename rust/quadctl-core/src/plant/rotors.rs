//! Rotors and motors: four rotors whose speeds follow their commands through a first-order
//! lag and live between a lower and an upper limit, making thrust `b Omega^2` and yaw torque
//! `kappa Omega^2` each (eq. 1 with the vehicle's `b`, `kappa`, `d`).

use nalgebra::Vector3;

use crate::dynamics::EulerTrig;
use crate::error::{non_negative, positive, CoreError};
use crate::math::sqrt;
use crate::mixer::Layout;
use crate::params::QuadParams;

/// The vehicle's four rotors and their motors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuators {
    /// Lowest rotor speed (rad/s), e.g. an ESC's idle speed; 0 for none.
    pub omega_min: f64,
    /// Highest rotor speed (rad/s).
    pub omega_max: f64,
    /// Time constant of the motor lag `Omega_dot = (Omega_cmd - Omega) / motor_tau` (s);
    /// 0 makes each rotor follow its command at once.
    pub motor_tau: f64,
    pub layout: Layout,
}

impl Actuators {
    /// `0 <= omega_min < omega_max`, both finite; `motor_tau` finite and `>= 0`.
    pub fn validate(&self) -> Result<Self, CoreError> {
        positive("actuators.omega_max", self.omega_max)?;
        // Also false for NaN.
        if !(self.omega_min >= 0.0 && self.omega_min < self.omega_max) {
            return Err(CoreError::OutOfRange {
                field: "actuators.omega_min",
                value: self.omega_min,
                allowed: "in [0, omega_max) rad/s",
            });
        }
        non_negative("actuators.motor_tau", self.motor_tau)?;
        Ok(*self)
    }

    /// Rotor speed commands (rad/s) that make the controller's `u = [T, tau1, tau2, tau3]` at
    /// the attitude whose trig is `trig`, as a flight computer's mixer does: the body moment
    /// `M_b = W^-T tau`, the squared speeds of eq. (1) inverted for the layout, each clipped
    /// to `[omega_min^2, omega_max^2]`, then the square root.
    pub fn commands(&self, u: &[f64; 4], trig: &EulerTrig, p: &QuadParams) -> [f64; 4] {
        let w = demanded_squared_speeds(self.layout, u, trig, p);
        let (lo, hi) = (
            self.omega_min * self.omega_min,
            self.omega_max * self.omega_max,
        );
        // `max` then `min` also maps a NaN demand to the upper limit's side deterministically.
        w.map(|v| sqrt(v.max(lo).min(hi)))
    }

    /// The rotors' thrust and generalized torque `[T, tau]` at speeds `omega` (rad/s):
    /// `[T, M_b]` of eq. (1) for the layout, then `tau = W^T M_b`.
    pub fn thrust_and_tau(&self, omega: &[f64; 4], trig: &EulerTrig, p: &QuadParams) -> [f64; 4] {
        let w = omega.map(|o| o * o);
        let [t, mx, my, mz] = self.layout.wrench(&w, p);
        let tau = trig.body_moment_to_tau(&Vector3::new(mx, my, mz));
        [t, tau[0], tau[1], tau[2]]
    }

    /// `d Omega / dt` of the motor lag towards `command`; zero without lag (the speeds are set
    /// to their commands at the start of each control period instead).
    #[inline]
    pub fn speed_rates(&self, omega: &[f64; 4], command: &[f64; 4]) -> [f64; 4] {
        if self.motor_tau == 0.0 {
            return [0.0; 4];
        }
        let rate = 1.0 / self.motor_tau;
        [
            (command[0] - omega[0]) * rate,
            (command[1] - omega[1]) * rate,
            (command[2] - omega[2]) * rate,
            (command[3] - omega[3]) * rate,
        ]
    }

    /// `omega` clipped to the limits.
    #[inline]
    pub fn clip(&self, omega: &[f64; 4]) -> [f64; 4] {
        omega.map(|o| o.max(self.omega_min).min(self.omega_max))
    }

    /// Hover speed `sqrt(m g / 4 b)` of vehicle `p` (rad/s).
    pub fn hover_speed(p: &QuadParams) -> f64 {
        sqrt(p.m * p.g / (4.0 * p.b))
    }
}

/// The squared rotor speeds that `u = [T, tau]` needs at the attitude of `trig`, unclipped:
/// `M_b = W^-T tau`, then eq. (1) inverted for `layout`. A negative entry, or one above a
/// rotor's limit squared, is a command that real rotors cannot make.
pub fn demanded_squared_speeds(
    layout: Layout,
    u: &[f64; 4],
    trig: &EulerTrig,
    p: &QuadParams,
) -> [f64; 4] {
    let m_b = trig.tau_to_body_moment(&Vector3::new(u[1], u[2], u[3]));
    layout.squared_speeds(&[u[0], m_b[0], m_b[1], m_b[2]], p)
}

/// `sign(w) sqrt(|w|)` of each squared speed: the speeds a demand asks for, negative where no
/// real speed makes it (how the ideal plant reports its rotors).
pub fn signed_speeds(w: &[f64; 4]) -> [f64; 4] {
    w.map(|v| if v < 0.0 { -sqrt(-v) } else { sqrt(v) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crazyflie_like() -> (QuadParams, Actuators) {
        let v = crate::vehicle::CRAZYFLIE;
        (v.params, v.actuators.unwrap())
    }

    #[test]
    fn commands_then_rotors_give_back_the_command_when_feasible() {
        let (p, a) = crazyflie_like();
        let trig = EulerTrig::new(&Vector3::new(0.3, -0.2, 1.1));
        let u = [0.31, 2.0e-4, -1.5e-4, 3.0e-5];
        let omega = a.commands(&u, &trig, &p);
        assert!(omega.iter().all(|o| *o > 0.0 && *o < a.omega_max));
        let back = a.thrust_and_tau(&omega, &trig, &p);
        for i in 0..4 {
            assert!((back[i] - u[i]).abs() < 1e-12 * (1.0 + u[i].abs()), "{i}");
        }
    }

    #[test]
    fn infeasible_commands_are_clipped_to_the_limits() {
        let (p, a) = crazyflie_like();
        let trig = EulerTrig::new(&Vector3::zeros());
        let omega = a.commands(&[10.0, 0.0, 0.0, 0.0], &trig, &p);
        assert_eq!(omega, [a.omega_max; 4]);
        let omega = a.commands(&[0.3, 0.05, 0.0, 0.0], &trig, &p);
        assert!(omega.contains(&a.omega_min) && omega.contains(&a.omega_max));
        let hover = Actuators::hover_speed(&p);
        let omega = a.commands(&[p.m * p.g, 0.0, 0.0, 0.0], &trig, &p);
        assert!(omega.iter().all(|o| (o - hover).abs() < 1e-9));
    }

    #[test]
    fn validation_names_the_field() {
        let (_, a) = crazyflie_like();
        let bad = Actuators {
            omega_max: -1.0,
            ..a
        };
        assert_eq!(bad.validate().unwrap_err().field(), "actuators.omega_max");
        let bad = Actuators {
            omega_min: 3000.0,
            ..a
        };
        assert_eq!(bad.validate().unwrap_err().field(), "actuators.omega_min");
        let bad = Actuators {
            motor_tau: -0.01,
            ..a
        };
        assert_eq!(bad.validate().unwrap_err().field(), "actuators.motor_tau");
        assert!(a.validate().is_ok());
    }
}
