//! Saturation-aware control allocation: the `[T, tau]` a controller asks for, turned into rotor
//! speed commands its vehicle's rotors can make, with the priorities flight stacks use
//! (docs/controllers.md, "Allocation"; real-vehicles.md: PX4's sequential desaturation, the
//! Crazyflie's and ArduPilot's mixers): roll and pitch first, then thrust, yaw last.

use nalgebra::Vector3;

use super::{FLAG_ATTITUDE_SATURATED, FLAG_THRUST_LIMIT, FLAG_YAW_SATURATED};
use crate::dynamics::EulerTrig;
use crate::math::sqrt;
use crate::params::QuadParams;
use crate::plant::Actuators;

/// What the rotors will make of a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// The achievable `[T, tau1, tau2, tau3]` (tau the generalized torque, `W^T M_b`).
    pub control: [f64; 4],
    /// Rotor speed commands (rad/s), within the limits.
    pub rotor_commands: [f64; 4],
    /// `FLAG_THRUST_LIMIT`, `FLAG_ATTITUDE_SATURATED`, `FLAG_YAW_SATURATED` as they acted.
    pub flags: u8,
    /// Which torque axes (roll, pitch, yaw) were cut: the anti-windup of the next period.
    pub saturated_axes: [bool; 3],
}

/// Allocate `u = [T, tau]` at the attitude of `trig` to the rotors `act` of vehicle `p`.
///
/// With `M_b = W^-T tau`, the squared speeds are linear in `[T, M_b]`:
/// `w = w_T + w_rp + w_y` (thrust, roll and pitch, yaw parts). In turn:
/// 1. if the roll/pitch part spreads the rotors wider than `[omega_min^2, omega_max^2]`, it is
///    scaled down to fit (the axis ratio kept);
/// 2. the thrust part is moved as little as possible so that every rotor fits (attitude before
///    thrust, as PX4 and the Crazyflie do);
/// 3. the yaw part is scaled by the largest factor in `[0, 1]` that keeps every rotor inside.
///
/// In line: out of line, its result came back through a stack slot that the controller's
/// path without rotors filled eight bytes at a time and read back sixteen at a time after the
/// branch (a store-forwarding stall in every update of the paper's plant).
#[inline(always)]
pub fn allocate(act: &Actuators, p: &QuadParams, u: &[f64; 4], trig: &EulerTrig) -> Allocation {
    let layout = act.layout;
    let m_b = trig.tau_to_body_moment(&Vector3::new(u[1], u[2], u[3]));
    let (lo, hi) = (act.omega_min * act.omega_min, act.omega_max * act.omega_max);
    let thrust = layout.squared_speeds(&[u[0], 0.0, 0.0, 0.0], p)[0];
    let mut rp = layout.squared_speeds(&[0.0, m_b[0], m_b[1], 0.0], p);
    let yaw = layout.squared_speeds(&[0.0, 0.0, 0.0, m_b[2]], p);
    let mut flags = 0;
    let mut axes = [false; 3];

    let (rp_min, rp_max) = min_max(&rp);
    let spread = rp_max - rp_min;
    let (mut rp_lo, mut rp_hi) = (rp_min, rp_max);
    if spread > hi - lo {
        let k = (hi - lo) / spread;
        rp = rp.map(|v| v * k);
        (rp_lo, rp_hi) = (rp_min * k, rp_max * k);
        flags |= FLAG_ATTITUDE_SATURATED;
        axes[0] = m_b[0] != 0.0;
        axes[1] = m_b[1] != 0.0;
    }
    // `max` then `min` (not `clamp`, which panics when rounding leaves the bounds a hair apart
    // after the roll/pitch part was scaled to fill the range exactly).
    let t = thrust.max(lo - rp_lo).min(hi - rp_hi);
    if t != thrust {
        flags |= FLAG_THRUST_LIMIT;
    }
    // Largest s in [0, 1] with lo <= t + rp_i + s yaw_i <= hi for every rotor.
    let mut s: f64 = 1.0;
    for (&r, &y) in rp.iter().zip(yaw.iter()) {
        let base = t + r;
        if y > 0.0 {
            s = s.min((hi - base) / y);
        } else if y < 0.0 {
            s = s.min((lo - base) / y);
        }
    }
    let s = s.max(0.0);
    if s < 1.0 {
        flags |= FLAG_YAW_SATURATED;
        axes[2] = true;
    }
    let w: [f64; 4] = core::array::from_fn(|i| (t + rp[i] + s * yaw[i]).max(lo).min(hi));
    let [thrust_made, mx, my, mz] = layout.wrench(&w, p);
    let tau = trig.body_moment_to_tau(&Vector3::new(mx, my, mz));
    Allocation {
        control: [thrust_made, tau[0], tau[1], tau[2]],
        rotor_commands: w.map(sqrt),
        flags,
        saturated_axes: axes,
    }
}

fn min_max(v: &[f64; 4]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle;

    fn hummingbird() -> (QuadParams, Actuators) {
        let v = vehicle::HUMMINGBIRD;
        (v.params, v.actuators.unwrap())
    }

    #[test]
    fn a_feasible_command_passes_unchanged() {
        let (p, a) = hummingbird();
        let trig = EulerTrig::new(&Vector3::new(0.2, -0.1, 0.8));
        let u = [5.0, 0.05, -0.03, 0.01];
        let out = allocate(&a, &p, &u, &trig);
        assert_eq!(out.flags, 0);
        for (made, asked) in out.control.iter().zip(u.iter()) {
            assert!((made - asked).abs() < 1e-12);
        }
        assert_eq!(out.rotor_commands, a.commands(&u, &trig, &p).map(|w| w));
    }

    #[test]
    fn yaw_is_cut_before_roll_and_pitch() {
        let (p, a) = hummingbird();
        let trig = EulerTrig::new(&Vector3::zeros());
        // Hover thrust with a roll moment that fits and far more yaw than the rotors make.
        let u = [p.m * p.g, 0.2, 0.0, 2.0];
        let out = allocate(&a, &p, &u, &trig);
        assert_eq!(out.flags, FLAG_YAW_SATURATED);
        assert!((out.control[0] - u[0]).abs() < 1e-9 && (out.control[1] - u[1]).abs() < 1e-12);
        assert!(out.control[3] > 0.0 && out.control[3] < u[3]);
        assert_eq!(out.saturated_axes, [false, false, true]);
        let (lo, hi) = (a.omega_min, a.omega_max);
        assert!(out.rotor_commands.iter().all(|w| (lo..=hi).contains(w)));
        // One rotor sits at a limit: the yaw part was scaled as far as it goes.
        assert!(out
            .rotor_commands
            .iter()
            .any(|w| (w - hi).abs() < 1e-6 || (w - lo).abs() < 1e-6));
    }

    #[test]
    fn roll_and_pitch_keep_their_ratio_and_thrust_makes_room() {
        let (p, a) = hummingbird();
        let trig = EulerTrig::new(&Vector3::zeros());
        let u = [p.m * p.g, 6.0, -3.0, 0.0];
        let out = allocate(&a, &p, &u, &trig);
        assert!(out.flags & FLAG_ATTITUDE_SATURATED != 0);
        assert!((out.control[1] / out.control[2] - u[1] / u[2]).abs() < 1e-9);
        assert_eq!(out.saturated_axes, [true, true, false]);
        // Near the top: thrust is lowered so that roll fits.
        let u = [4.0 * p.b * a.omega_max * a.omega_max * 0.99, 0.8, 0.0, 0.0];
        let out = allocate(&a, &p, &u, &trig);
        assert_eq!(out.flags, FLAG_THRUST_LIMIT);
        assert!(out.control[0] < u[0] && (out.control[1] - u[1]).abs() < 1e-9);
    }
}
