//! A gain rule for any vehicle (docs/controllers.md, "A gain rule for any vehicle"): gains
//! derived from the vehicle's mass, inertia, rotor authority, motor time constant and the
//! control rate, not tuned per preset. The paper's vehicle (no actuators) keeps the paper's gains.

use super::{ControllerKind, ControllerOptions, Gains, NetworkInputs, OutputMode};
use crate::error::CoreError;
use crate::math::{acos, sqrt};
use crate::params::QuadParams;
use crate::plant::Actuators;

/// The loop bandwidths the rule chooses, with the reasons they are what they are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bandwidths {
    /// Attitude bandwidth `w_a` (rad/s): the smallest of the three limits below.
    pub attitude: f64,
    /// `0.8 / motor_tau`: the attitude loop stays below the motors' own pole.
    pub motor_limit: f64,
    /// `rate_hz / 25`: at least 25 control periods per radian of attitude phase
    /// (`w_a h <= 0.04`), far inside the discrete-time limits of [`Gains::check_rate`].
    pub rate_limit: f64,
    /// `sqrt(alpha_max / 0.5)`: a 0.5 rad attitude error does not ask for more angular
    /// acceleration than the rotors give about the weakest roll/pitch axis at hover.
    pub authority_limit: f64,
    /// Position bandwidth `Lambda = w_a / 5` (rad/s).
    pub position: f64,
}

/// Largest body moment about each axis (N m) that the rotors make at hover thrust: one side
/// of the rotors up to `omega_max`, the other down to `omega_min`.
pub fn moment_authority(p: &QuadParams, act: &Actuators) -> [f64; 3] {
    let (lo, hi) = (act.omega_min * act.omega_min, act.omega_max * act.omega_max);
    let hover = p.m * p.g / (4.0 * p.b);
    let room = (hi - hover).min(hover - lo).max(0.0);
    core::array::from_fn(|axis| {
        let mut unit = [0.0; 4];
        unit[axis + 1] = 1.0;
        let w = act.layout.squared_speeds(&unit, p);
        let per_newton_metre = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        room / per_newton_metre
    })
}

/// The bandwidths of [`vehicle_gains`] for vehicle `p` with rotors `act` at `rate_hz`.
pub fn bandwidths(p: &QuadParams, act: &Actuators, rate_hz: f64) -> Bandwidths {
    let motor_limit = if act.motor_tau > 0.0 {
        0.8 / act.motor_tau
    } else {
        f64::INFINITY
    };
    let rate_limit = rate_hz / 25.0;
    let m = moment_authority(p, act);
    let alpha = (m[0] / p.ixx).min(m[1] / p.iyy);
    let authority_limit = sqrt(alpha / 0.5);
    let attitude = motor_limit.min(rate_limit).min(authority_limit);
    Bandwidths {
        attitude,
        motor_limit,
        rate_limit,
        authority_limit,
        position: attitude / 5.0,
    }
}

/// `|P(0)|^2`: the squared norm of the basis at `X = 0` for 12 inputs (what the adaptation's
/// loop gain `A |P|^2` starts from).
fn basis_norm2_at_rest(g: &Gains) -> f64 {
    g.centers
        .iter()
        .map(|c| {
            let p = crate::math::exp(-12.0 * c * c / (g.sigma * g.sigma));
            p * p
        })
        .sum()
}

/// The share of the stability limit of SE3's attitude loop on lagging motors that the rule
/// flies it at (see [`se3_gains`]).
pub const SE3_MOTOR_SHARE: f64 = 0.85;

/// SE3's gains on rotors `act` at `rate_hz`: RotorPy's (per unit inertia), slowed where the
/// motors are too slow for them. With the motor lag `1 / (tau s + 1)` on the moment, the
/// attitude loop `theta'' = -kR theta - kw theta'` has the characteristic polynomial
/// `tau s^3 + s^2 + kw s + kR`, stable only while `kw > tau kR` (Routh); a control period `h`
/// counts as more lag, `tau + h`. RotorPy's `kR = 544`, `kw = 46.64` keep that for
/// `tau + h < kw / kR = 86 ms`. Where `tau + h` is above [`SE3_MOTOR_SHARE`] of that, the
/// whole law is flown `a` times slower, `a = SE3_MOTOR_SHARE kw / (kR (tau + h))`: `kR a^2`,
/// `kw a`, `kp a^2`, `kd a`, the same damping ratios and the same ratio of the position loop
/// to the attitude loop.
pub fn se3_gains(rotorpy: Gains, act: &Actuators, rate_hz: f64) -> Gains {
    let limit = rotorpy.se3_kw / rotorpy.se3_kr;
    let lag = act.motor_tau + 1.0 / rate_hz;
    if lag <= SE3_MOTOR_SHARE * limit {
        return rotorpy;
    }
    let a = SE3_MOTOR_SHARE * limit / lag;
    Gains {
        se3_kr: a * a * rotorpy.se3_kr,
        se3_kw: a * rotorpy.se3_kw,
        se3_kp_xy: a * a * rotorpy.se3_kp_xy,
        se3_kp_z: a * a * rotorpy.se3_kp_z,
        se3_kd_xy: a * rotorpy.se3_kd_xy,
        se3_kd_z: a * rotorpy.se3_kd_z,
        ..rotorpy
    }
}

/// Gains for controller `kind` on vehicle `p` with rotors `actuators` at `rate_hz`.
///
/// Without actuators (the paper's ideal plant) these are the paper's gains. With them:
/// attitude bandwidth `w_a` from [`bandwidths`]; IntSMC `k_w = w_a`, `k_n = 2 w_a`, command
/// filter `2 w_a`; switching terms inertia-normalised (`rho_n` 5 % of the weakest moment
/// authority, `rho_w = 0.05 w_a`); position `Lambda = w_a / 5`, `K_v = 2 Lambda`; adaptation
/// `A = Lambda^2 / |P(0)|^2` (the adaptive mode at the position bandwidth),
/// e-modification `kappa = 0.1 |P(0)|^2 / Lambda` (leakage that vanishes with the error, so
/// an unknown constant force leaves no steady error), weights bounded so that `|f_hat|`
/// stays within the thrust margin `(T_max / (m g) - 1) g`, origin-free inputs; the thrust
/// vector limited to `min(35 deg, acos(1.1 m g / T_max))`. Baselines: backstepping
/// `K1 = K2 = Lambda`, `lambda = Lambda^2 / 2`; H-infinity `w2 = w_a`, `w3 = w_a^2 / 8` and
/// `wu^-2 = w_a I_min` (its torques inertia-normalised). SE3 keeps its own inertia-normalised
/// gains (RotorPy's), slowed on slow motors ([`se3_gains`]); every controller's gains carry
/// them, for the onboard attitude loop.
///
/// A vehicle whose rotors cannot hold its weight with room to steer (`4 b omega_max^2 <= 1.05
/// m g`) is refused: no gains fly it.
pub fn vehicle_gains(
    kind: ControllerKind,
    p: &QuadParams,
    actuators: Option<&Actuators>,
    rate_hz: f64,
) -> Result<Gains, CoreError> {
    let rate_hz = super::check_rate(rate_hz)?;
    let paper = Gains::default();
    let Some(act) = actuators else {
        return Ok(paper);
    };
    let thrust_max = 4.0 * p.b * act.omega_max * act.omega_max;
    if !thrust_max.is_finite() {
        return Err(CoreError::OutOfRange {
            field: "actuators.omega_max",
            value: act.omega_max,
            allowed: "such that the rotors' thrust 4 b omega_max^2 is a finite number",
        });
    }
    if thrust_max <= 1.05 * p.m * p.g {
        return Err(CoreError::OutOfRange {
            field: "actuators.omega_max",
            value: act.omega_max,
            allowed: "high enough for the rotors to lift the vehicle: 4 b omega_max^2 > 1.05 m g",
        });
    }
    // SE3's gains serve every controller's onboard attitude loop too (`attitude_loop = "se3"`).
    let paper = se3_gains(paper, act, rate_hz);
    if kind == ControllerKind::Se3 {
        return Ok(paper);
    }
    let bw = bandwidths(p, act, rate_hz);
    let wa = bw.attitude;
    let lam = bw.position;
    let moments = moment_authority(p, act);
    let weakest = moments.iter().fold(f64::INFINITY, |m, v| m.min(*v));
    let twr = thrust_max / (p.m * p.g);
    let adapt = lam * lam / basis_norm2_at_rest(&paper);
    let i_min = p.ixx.min(p.iyy).min(p.izz);
    let tilt = acos((1.1 / twr).min(1.0)).min(35.0 * core::f64::consts::PI / 180.0);
    let gains = Gains {
        lam,
        kv: 2.0 * lam,
        adapt,
        k_w: wa,
        rho_w: 0.05 * wa,
        k_n: 2.0 * wa,
        rho_n: 0.05 * weakest,
        filter_wn: 2.0 * wa,
        bs_k1: lam,
        bs_k2: lam,
        bs_lambda: 0.5 * lam * lam,
        hinf_w1: 1.0,
        hinf_w2: wa,
        hinf_w3: wa * wa / 8.0,
        hinf_wu: 1.0 / sqrt(wa * i_min),
        tilt_max: tilt.max(0.05),
        adapt_emod: 0.1 * basis_norm2_at_rest(&paper) / lam,
        w_max: ((twr - 1.0).max(0.1) * p.g) / sqrt(basis_norm2_at_rest(&paper)),
        network_inputs: NetworkInputs::Errors,
        accel_ff: 1.0,
        ..paper
    };
    // A vehicle within every range can still be too extreme for the rule (a gain overflows):
    // the vehicle is at fault, not a gain its user never wrote.
    gains.validate().map_err(|_| CoreError::Refused {
        field: "params",
        why: "the gain rule derives no valid gains for this vehicle (a derived gain is not finite or \
                 out of its range): check its mass, inertia, arm, rotor coefficients and speed limits",
    })
}

/// [`vehicle_gains`] for controller `kind` flown with `options`. Through an onboard attitude
/// loop that takes an attitude setpoint (`thrust-attitude` with `attitude_loop`), the position
/// law flies on that loop rather than on its own attitude law; SE3's loop tracks a setpoint
/// without its rate with the lag `kw / kR` (86 ms with RotorPy's gains), a bandwidth of
/// `w_loop = kR / kw`. Where that is below the rule's attitude bandwidth `w_a`, the proposed
/// controller's adaptation is placed against it, as the rule places it against `w_a`:
/// `A = (w_loop / 5)^2 / |P(0)|^2`, `kappa = 0.1 |P(0)|^2 / (w_loop / 5)`. (With the
/// adaptive mode at `w_a / 5` the Hummingbird settled into a 1 rad roll oscillation.) The
/// other controllers have no adaptive mode and keep their gains; so does every controller on
/// an output its own attitude law flies, and on the paper's vehicle.
pub fn vehicle_gains_flown(
    kind: ControllerKind,
    p: &QuadParams,
    actuators: Option<&Actuators>,
    rate_hz: f64,
    options: &ControllerOptions,
) -> Result<Gains, CoreError> {
    let g = vehicle_gains(kind, p, actuators, rate_hz)?;
    let through_setpoint_loop =
        options.output == OutputMode::ThrustAttitude && options.attitude_loop.is_some();
    if actuators.is_none() || kind != ControllerKind::RbfnnIntSmc || !through_setpoint_loop {
        return Ok(g);
    }
    let w_loop = g.se3_kr / g.se3_kw;
    if w_loop >= g.k_w {
        return Ok(g);
    }
    let lam = w_loop / 5.0;
    let p2 = basis_norm2_at_rest(&g);
    Ok(Gains {
        adapt: lam * lam / p2,
        adapt_emod: 0.1 * p2 / lam,
        ..g
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::{CRAZYFLIE, HUMMINGBIRD, PAPER, PX4_SIH, X500};

    #[test]
    fn an_extreme_vehicle_is_blamed_not_a_derived_gain() {
        let act = CRAZYFLIE.actuators.unwrap();
        let fast = Actuators {
            omega_max: 1e300,
            ..act
        };
        let e = vehicle_gains(
            ControllerKind::RbfnnIntSmc,
            &CRAZYFLIE.params,
            Some(&fast),
            500.0,
        )
        .unwrap_err();
        assert_eq!(e.field(), "actuators.omega_max");
        let strong = QuadParams {
            b: 1e300,
            ..CRAZYFLIE.params
        };
        let e = vehicle_gains(ControllerKind::RbfnnIntSmc, &strong, Some(&act), 500.0).unwrap_err();
        assert!(
            e.field().starts_with("actuators") || e.field() == "params",
            "{e}"
        );
    }

    #[test]
    fn the_paper_keeps_the_paper_gains() {
        let g = vehicle_gains(ControllerKind::RbfnnIntSmc, &PAPER.params, None, 1000.0).unwrap();
        assert_eq!(g, Gains::default());
        // Rotors that cannot lift the vehicle: refused.
        let act = CRAZYFLIE.actuators.unwrap();
        let heavy = QuadParams {
            m: 0.06,
            ..CRAZYFLIE.params
        };
        let e = vehicle_gains(ControllerKind::RbfnnIntSmc, &heavy, Some(&act), 500.0).unwrap_err();
        assert_eq!(e.field(), "actuators.omega_max");
    }

    #[test]
    fn the_rate_is_checked_for_every_vehicle() {
        for v in [PAPER, CRAZYFLIE] {
            for rate in [0.0, -500.0, f64::NAN, f64::INFINITY] {
                let e = vehicle_gains(ControllerKind::Se3, &v.params, v.actuators.as_ref(), rate)
                    .unwrap_err();
                let rule = super::super::check_rate(rate).unwrap_err();
                assert_eq!(e.to_string(), rule.to_string());
                assert_eq!(e.field(), "rate_hz");
            }
        }
    }

    #[test]
    fn bandwidths_follow_the_motors_the_rate_and_the_authority() {
        let b = bandwidths(&CRAZYFLIE.params, &CRAZYFLIE.actuators.unwrap(), 500.0);
        assert!((b.motor_limit - 0.8 / 0.072).abs() < 1e-12);
        assert_eq!(b.attitude, b.motor_limit);
        // The Hummingbird hovers at a third of its top speed: its roll authority at hover
        // (0.42 N m, 114 rad/s^2) binds before its 5 ms motors; at 250 Hz the rate does.
        let b = bandwidths(&HUMMINGBIRD.params, &HUMMINGBIRD.actuators.unwrap(), 500.0);
        assert!((b.attitude - 15.05).abs() < 0.01 && b.attitude == b.authority_limit);
        let b = bandwidths(&HUMMINGBIRD.params, &HUMMINGBIRD.actuators.unwrap(), 250.0);
        assert_eq!(b.attitude, 10.0);
        for v in [CRAZYFLIE, HUMMINGBIRD, PX4_SIH, X500] {
            let act = v.actuators.unwrap();
            let b = bandwidths(&v.params, &act, 500.0);
            assert!(
                b.attitude <= b.motor_limit && b.attitude <= b.authority_limit,
                "{}",
                v.name
            );
            let g =
                vehicle_gains(ControllerKind::RbfnnIntSmc, &v.params, Some(&act), 500.0).unwrap();
            assert!(
                g.validate().is_ok() && g.check_rate(500.0, true).is_ok(),
                "{}",
                v.name
            );
        }
    }

    #[test]
    fn se3_keeps_rotorpys_gains_unless_the_motors_are_too_slow_for_them() {
        let rotorpy = Gains::default();
        let se3 = |v: &crate::vehicle::Vehicle, tau: f64, rate: f64| {
            let act = Actuators {
                motor_tau: tau,
                ..v.actuators.unwrap()
            };
            vehicle_gains(ControllerKind::Se3, &v.params, Some(&act), rate).unwrap()
        };
        let limit = rotorpy.se3_kw / rotorpy.se3_kr;
        // The Hummingbird's 5 ms, the X500's 12.5 ms and the SIH's 50 ms motors keep
        // RotorPy's gains at 500 Hz; the Crazyflie's 72 ms are within the share alone, and
        // 1.1 ms beyond it with the 2 ms period of 500 Hz.
        for v in [HUMMINGBIRD, PX4_SIH, X500] {
            let act = v.actuators.unwrap();
            assert_eq!(se3(&v, act.motor_tau, 500.0), rotorpy, "{}", v.name);
        }
        assert_eq!(se3(&CRAZYFLIE, 0.072, 1e9), rotorpy);
        assert!(se3(&CRAZYFLIE, 0.072, 500.0).se3_kr < rotorpy.se3_kr);
        for (tau, rate) in [
            (0.9 * limit, 500.0),
            (limit, 200.0),
            (0.15, 500.0),
            (0.4, 2000.0),
        ] {
            let g = se3(&CRAZYFLIE, tau, rate);
            // The Routh margin kw / ((tau + h) kR) is 1 / SE3_MOTOR_SHARE ...
            let margin = g.se3_kw / ((tau + 1.0 / rate) * g.se3_kr);
            assert!(
                (margin * SE3_MOTOR_SHARE - 1.0).abs() < 1e-12,
                "{tau}: {margin}"
            );
            // ... at RotorPy's damping ratios, the whole law slowed by one factor.
            let same = |x: f64, y: f64| (x / y - 1.0).abs() < 1e-12;
            let a = g.se3_kw / rotorpy.se3_kw;
            assert!(a < 1.0);
            assert!(same(g.se3_kr, a * a * rotorpy.se3_kr));
            assert!(
                same(g.se3_kd_xy, a * rotorpy.se3_kd_xy) && same(g.se3_kd_z, a * rotorpy.se3_kd_z)
            );
            assert!(same(g.se3_kp_xy, a * a * rotorpy.se3_kp_xy));
            assert!(same(g.se3_kp_z, a * a * rotorpy.se3_kp_z));
            assert!(g.validate().is_ok() && g.check_rate(rate, true).is_ok());
            // Every controller's gains carry them, for its onboard attitude loop.
            let act = Actuators {
                motor_tau: tau,
                ..CRAZYFLIE.actuators.unwrap()
            };
            for kind in ControllerKind::ALL {
                let k = vehicle_gains(kind, &CRAZYFLIE.params, Some(&act), rate).unwrap();
                assert_eq!(
                    (k.se3_kr, k.se3_kw),
                    (g.se3_kr, g.se3_kw),
                    "{}",
                    kind.name()
                );
            }
        }
    }

    #[test]
    fn through_an_attitude_setpoint_loop_the_adaptation_follows_that_loop() {
        let options = |output, attitude_loop| ControllerOptions {
            output,
            outer_rate_hz: None,
            attitude_loop,
        };
        let se3_loop = Some(super::super::AttitudeLoopKind::Se3);
        let setpoint = options(OutputMode::ThrustAttitude, se3_loop);
        for v in [CRAZYFLIE, HUMMINGBIRD, PX4_SIH, X500] {
            let act = v.actuators.unwrap();
            for kind in ControllerKind::ALL {
                let plain = vehicle_gains(kind, &v.params, Some(&act), 500.0).unwrap();
                for o in [
                    ControllerOptions::default(),
                    options(OutputMode::ThrustRates, se3_loop),
                    options(OutputMode::ThrustAttitude, None),
                ] {
                    let g = vehicle_gains_flown(kind, &v.params, Some(&act), 500.0, &o).unwrap();
                    assert_eq!(g, plain, "{} {}", v.name, kind.name());
                }
                let g = vehicle_gains_flown(kind, &v.params, Some(&act), 500.0, &setpoint).unwrap();
                let w_loop = plain.se3_kr / plain.se3_kw;
                if kind != ControllerKind::RbfnnIntSmc || w_loop >= plain.k_w {
                    assert_eq!(g, plain, "{} {}", v.name, kind.name());
                    continue;
                }
                // The Hummingbird (w_a 15.05) and the X500 (14.95) against SE3's 11.66 rad/s.
                assert!(v.name == "hummingbird" || v.name == "x500", "{}", v.name);
                let mode = sqrt(g.adapt * basis_norm2_at_rest(&g));
                assert!((mode - w_loop / 5.0).abs() < 1e-12);
                assert!(
                    (sqrt(plain.adapt * basis_norm2_at_rest(&plain)) - plain.lam).abs() < 1e-12
                );
                assert_eq!(
                    Gains {
                        adapt: plain.adapt,
                        adapt_emod: plain.adapt_emod,
                        ..g
                    },
                    plain
                );
            }
        }
        let paper = vehicle_gains_flown(
            ControllerKind::RbfnnIntSmc,
            &PAPER.params,
            None,
            1000.0,
            &setpoint,
        );
        assert_eq!(paper.unwrap(), Gains::default());
    }

    #[test]
    fn moment_authority_is_what_the_rotors_make_at_hover() {
        let v = HUMMINGBIRD;
        let act = v.actuators.unwrap();
        let m = moment_authority(&v.params, &act);
        // + layout: rotor 1 up by r, rotor 3 down by r, r = min(hi - hover, hover - lo).
        let hover = v.params.m * v.params.g / (4.0 * v.params.b);
        let r = hover.min(act.omega_max * act.omega_max - hover);
        assert!((m[0] - 2.0 * v.params.d * v.params.b * r).abs() < 1e-12);
    }
}
