//! What a controller hands on, and how often its position law runs (docs/controllers.md,
//! "Outputs and loop rates").
//!
//! The paper's controllers are two loops in cascade (Figure 2): a position law that gives the
//! thrust and an attitude command, and an attitude law that gives the torques. A flight
//! computer may run only part of that cascade, when the vehicle has an attitude or rate loop of
//! its own: [`OutputMode`] says which part. The two loops may also run at different rates:
//! [`outer_every`] turns `outer_rate_hz` into the whole number of control periods between two
//! runs of the position law.

use super::ControllerKind;
use crate::error::CoreError;

/// What `Controller::update` returns, four numbers in each mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutputMode {
    /// `[T, tau1, tau2, tau3]` (N, N m): the whole cascade, the generalized torque of eq. (26).
    #[default]
    ThrustTorques,
    /// `[T, phi_r, theta_r, psi_r]` (N, rad): the position law alone, with the filtered
    /// attitude reference `eta_r` it would hand its attitude law, for a vehicle whose attitude
    /// loop is its own.
    ThrustAttitude,
    /// `[T, p_r, q_r, r_r]` (N, rad/s): the position law and the attitude law's outer loop,
    /// whose rate reference is turned into body rates, for a vehicle whose rate loop is its own.
    ThrustRates,
}

impl OutputMode {
    /// Every mode, in a stable order.
    pub const ALL: [OutputMode; 3] = [
        OutputMode::ThrustTorques,
        OutputMode::ThrustAttitude,
        OutputMode::ThrustRates,
    ];

    /// The names of [`ALL`](Self::ALL), as the Python API and the C ABI take them.
    pub const NAMES: [&'static str; 3] = ["thrust-torques", "thrust-attitude", "thrust-rates"];

    /// The mode's name: `thrust-torques`, `thrust-attitude` or `thrust-rates`.
    pub fn name(self) -> &'static str {
        match self {
            OutputMode::ThrustTorques => Self::NAMES[0],
            OutputMode::ThrustAttitude => Self::NAMES[1],
            OutputMode::ThrustRates => Self::NAMES[2],
        }
    }

    /// The mode called `name`, or an error naming the field `output` and the allowed names.
    pub fn from_name(name: &str) -> Result<Self, CoreError> {
        Self::ALL
            .iter()
            .copied()
            .find(|m| m.name() == name)
            .ok_or(CoreError::UnknownName {
                field: "output",
                names: &Self::NAMES,
            })
    }
}

impl ControllerKind {
    /// Whether the controller's structure offers `output`. Every controller offers
    /// `thrust-torques` and `thrust-attitude` (each has a position law that ends in a thrust
    /// and an attitude reference). `thrust-rates` needs an attitude law with a rate loop inside:
    /// the IntSMC double loop (its virtual control `v` of eq. 31 is an Euler-rate reference)
    /// and SE3 (`M_b = J (-kR e_R - kw e_w) + ...` is a rate loop `-kw (omega - omega_r)` on
    /// the rate reference `omega_r = R^T R_d w_d - (kR / kw) e_R`). The nonlinear H-infinity
    /// law of `bs-nlhinf` and `intbs-nlhinf` is a single loop from the attitude error and its
    /// rate straight to the torque: there is no rate reference to hand on.
    pub fn offers(self, output: OutputMode) -> bool {
        match output {
            OutputMode::ThrustTorques | OutputMode::ThrustAttitude => true,
            OutputMode::ThrustRates => {
                !matches!(self, ControllerKind::BsNlHinf | ControllerKind::IntBsNlHinf)
            }
        }
    }

    /// `Ok` if the controller offers `output` ([`offers`](Self::offers)), else an error
    /// naming the field `output`.
    pub fn check_output(self, output: OutputMode) -> Result<(), CoreError> {
        if self.offers(output) {
            Ok(())
        } else {
            Err(CoreError::Refused {
                field: "output",
                why: "thrust-rates is not offered by bs-nlhinf and intbs-nlhinf: their \
                         nonlinear H-infinity attitude law is a single loop with no rate reference \
                         (they offer thrust-torques and thrust-attitude)",
            })
        }
    }
}

/// The number of control periods between two runs of the position law: `rate_hz /
/// outer_rate_hz`, which must be a whole number `>= 1` (`None`: the control rate, 1).
///
/// `outer_rate_hz` must be finite, `> 0` and at most `rate_hz`, and `rate_hz / outer_rate_hz`
/// within `1e-9` of a whole number; each refusal names the field `outer_rate_hz` and the rule.
pub fn outer_every(rate_hz: f64, outer_rate_hz: Option<f64>) -> Result<u16, CoreError> {
    let Some(outer) = outer_rate_hz else {
        return Ok(1);
    };
    let outer = crate::error::positive("outer_rate_hz", outer)?;
    if outer > rate_hz {
        return Err(CoreError::AboveLimit {
            field: "outer_rate_hz",
            value: outer,
            what: "the control rate rate_hz",
            limit: rate_hz,
            unit: "Hz",
        });
    }
    let ratio = rate_hz / outer;
    let whole = crate::math::round(ratio);
    if (ratio - whole).abs() > 1e-9 * whole {
        return Err(CoreError::OutOfRange {
            field: "outer_rate_hz",
            value: outer,
            allowed: "such that rate_hz / outer_rate_hz is a whole number (the position law runs \
                      every rate_hz / outer_rate_hz control periods)",
        });
    }
    if whole > f64::from(u16::MAX) {
        return Err(CoreError::OutOfRange {
            field: "outer_rate_hz",
            value: outer,
            allowed: "at least rate_hz / 65535 (the position law runs at least every 65535 \
                      control periods)",
        });
    }
    Ok(whole as u16)
}

/// The onboard attitude loops quadctl has, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeLoopKind {
    /// The attitude part of the SE3 controller ([`Se3AttitudeLoop`](super::Se3AttitudeLoop)).
    Se3,
}

impl AttitudeLoopKind {
    /// The names the Python API and the C ABI take.
    pub const NAMES: [&'static str; 1] = ["se3"];

    pub fn name(self) -> &'static str {
        match self {
            AttitudeLoopKind::Se3 => Self::NAMES[0],
        }
    }

    /// The loop called `name`, or an error naming the field `attitude_loop` and the names.
    pub fn from_name(name: &str) -> Result<Self, CoreError> {
        match name {
            "se3" => Ok(AttitudeLoopKind::Se3),
            _ => Err(CoreError::UnknownName {
                field: "attitude_loop",
                names: &Self::NAMES,
            }),
        }
    }
}

/// An onboard attitude loop takes a `thrust-attitude` or `thrust-rates` setpoint; a
/// `thrust-torques` output is refused, naming the field `attitude_loop`.
pub fn check_loop_input(input: OutputMode) -> Result<(), CoreError> {
    if input == OutputMode::ThrustTorques {
        return Err(CoreError::Refused {
            field: "attitude_loop",
            why: "an onboard attitude loop takes output thrust-attitude or thrust-rates, \
                     not thrust-torques",
        });
    }
    Ok(())
}

/// How a controller is built besides its kind, vehicle, gains and rate: what it outputs, how
/// often its position law runs and, for the vehicle side, which onboard attitude loop turns an
/// attitude or rate output into torques. `Default` is the paper's controller: `[T, tau]` with
/// both loops at the control rate and no onboard loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerOptions {
    /// What `update` returns.
    pub output: OutputMode,
    /// The position law's rate (Hz); `None`: the control rate.
    pub outer_rate_hz: Option<f64>,
    /// The onboard attitude loop that turns `output` into `[T, tau]` for the plant (`None`:
    /// the controller's output is what the caller gets).
    pub attitude_loop: Option<AttitudeLoopKind>,
}

impl ControllerOptions {
    /// Whether these are the defaults, under which every controller flies bit for bit as the
    /// paper's cascade.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The checks of options a flight flies that depend neither on the controller nor on the
    /// control rate: `outer_rate_hz` finite and > 0; a plant takes `[T, tau]`, so an `output`
    /// other than `thrust-torques` needs an onboard loop, and the loop takes `thrust-attitude`
    /// or `thrust-rates` ([`check_loop_input`]); both errors name `attitude_loop`.
    pub fn check_alone(&self) -> Result<Self, CoreError> {
        if let Some(outer) = self.outer_rate_hz {
            crate::error::positive("outer_rate_hz", outer)?;
        }
        match self.attitude_loop {
            Some(_) => check_loop_input(self.output)?,
            None if self.output != OutputMode::ThrustTorques => {
                return Err(CoreError::Refused {
                    field: "attitude_loop",
                    why: "a flight's plant takes thrust and torques: an output other than \
                             thrust-torques is flown through an onboard attitude loop (se3)",
                });
            }
            None => {}
        }
        Ok(*self)
    }

    /// [`check_alone`](Self::check_alone) and `outer_rate_hz` against the control rate
    /// `rate_hz` ([`outer_every`]). Whether a controller offers `output` is checked when it
    /// is built.
    pub fn check(&self, rate_hz: f64) -> Result<Self, CoreError> {
        let rate_hz = super::check_rate(rate_hz)?;
        self.check_alone()?;
        outer_every(rate_hz, self.outer_rate_hz)?;
        Ok(*self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_an_unknown_one_lists_them() {
        for m in OutputMode::ALL {
            assert_eq!(OutputMode::from_name(m.name()).unwrap(), m);
        }
        let e = OutputMode::from_name("torques").unwrap_err();
        assert_eq!(e.field(), "output");
        assert_eq!(
            e.to_string(),
            "output must be one of thrust-torques, thrust-attitude, thrust-rates"
        );
    }

    #[test]
    fn options_are_checked_against_the_rate_and_the_loop_input() {
        let ok = ControllerOptions {
            output: OutputMode::ThrustRates,
            outer_rate_hz: Some(100.0),
            attitude_loop: Some(AttitudeLoopKind::Se3),
        };
        assert_eq!(ok.check(500.0).unwrap(), ok);
        assert!(ControllerOptions::default().check(500.0).is_ok());
        let slow = ControllerOptions {
            outer_rate_hz: Some(150.0),
            ..ok
        };
        assert_eq!(slow.check(500.0).unwrap_err().field(), "outer_rate_hz");
        let torques = ControllerOptions {
            output: OutputMode::ThrustTorques,
            ..ok
        };
        assert_eq!(torques.check(500.0).unwrap_err().field(), "attitude_loop");
        let unflown = ControllerOptions {
            attitude_loop: None,
            ..ok
        };
        assert_eq!(unflown.check(500.0).unwrap_err().field(), "attitude_loop");
        assert_eq!(ok.check(f64::NAN).unwrap_err().field(), "rate_hz");
    }

    #[test]
    fn the_outer_rate_must_divide_the_control_rate() {
        assert_eq!(outer_every(500.0, None).unwrap(), 1);
        assert_eq!(outer_every(500.0, Some(500.0)).unwrap(), 1);
        assert_eq!(outer_every(500.0, Some(100.0)).unwrap(), 5);
        assert_eq!(outer_every(1000.0, Some(1000.0 / 3.0)).unwrap(), 3);
        for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            assert_eq!(
                outer_every(500.0, Some(bad)).unwrap_err().field(),
                "outer_rate_hz"
            );
        }
        let e = outer_every(500.0, Some(600.0)).unwrap_err();
        assert_eq!(e.field(), "outer_rate_hz");
        assert!(e.to_string().contains("at most the control rate"), "{e}");
        let e = outer_every(500.0, Some(150.0)).unwrap_err();
        assert_eq!(e.field(), "outer_rate_hz");
        assert!(e.to_string().contains("whole number"), "{e}");
    }

    #[test]
    fn only_the_single_loop_hinf_law_refuses_rates() {
        for k in ControllerKind::ALL {
            assert!(k.offers(OutputMode::ThrustTorques) && k.offers(OutputMode::ThrustAttitude));
            let hinf = matches!(k, ControllerKind::BsNlHinf | ControllerKind::IntBsNlHinf);
            assert_eq!(k.offers(OutputMode::ThrustRates), !hinf, "{}", k.name());
            if hinf {
                let e = k.check_output(OutputMode::ThrustRates).unwrap_err();
                assert_eq!(e.field(), "output");
                assert!(e.to_string().contains("single loop"), "{e}");
            }
        }
    }
}
