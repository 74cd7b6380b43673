//! The controllers: one interface ([`Controller`]) and the hierarchical structure every
//! controller of the paper shares (Figure 2): a position law gives a desired acceleration, which
//! becomes the thrust and an attitude command (eq. 25); a command filter turns the command into
//! smooth attitude references; an attitude law gives the torques. The geometric SE(3)
//! controller (`se3`), the baseline of real flight software, is a controller of its own.

mod allocation;
mod attitude_reference;
mod backstepping;
pub mod gain_rule;
mod gain_table;
mod gains;
pub mod guard;
mod hierarchical;
mod hinf;
mod intsmc;
pub mod network_size;
pub mod onboard;
pub mod output;
mod rbfnn;
mod se3;

pub use allocation::{allocate, Allocation};
pub use attitude_reference::{
    thrust_and_attitude, thrust_vector, AttitudeCommand, AttitudeRef, CommandFilter,
};
pub use backstepping::Backstepping;
pub use gain_table::{GainDefault, GainField, GainRange};
pub use gains::{Gains, NetworkInputs, GAIN_FIELDS};
pub use guard::Fault;
pub use hierarchical::{AttitudeLaw, Hierarchical, PositionLaw, Saturation};
pub use hinf::HinfAttitude;
pub use intsmc::IntSmcAttitude;
pub use network_size::{
    Centers, NoWide, RbfnnIntSmcOf, WideNetworks, WideRbfnn, MAX_NODES, NETWORK_SIZES,
    PAPER_CENTERS,
};
pub use onboard::{FlightController, Onboard, Se3AttitudeLoop};
pub use output::{check_loop_input, outer_every, AttitudeLoopKind, ControllerOptions, OutputMode};
pub use rbfnn::{RbfNetwork, RbfnnPosition, INPUTS, NODES};
pub use se3::{attitude_error, desired_rotation, euler_angles, Se3, Se3Command};

use nalgebra::Vector3;

use crate::dynamics::{EulerTrig, State};
use crate::error::CoreError;
use crate::params::QuadParams;
use crate::plant::Actuators;
use crate::trajectory::RefSample;

/// Bit of [`Diagnostics::flags`]: the arcsin argument of `phi_r` (eq. 25) was clamped.
pub const FLAG_PHI_CLAMP: u8 = 1;
/// Bit of [`Diagnostics::flags`]: the arcsin argument of `theta_r` (eq. 25) was clamped.
pub const FLAG_THETA_CLAMP: u8 = 2;
/// Bit of [`Diagnostics::flags`]: the commanded thrust was raised to its floor.
pub const FLAG_THRUST_FLOOR: u8 = 4;
/// Bit of [`Diagnostics::flags`]: the thrust vector was held to the tilt cone.
pub const FLAG_TILT_LIMIT: u8 = 8;
/// Bit of [`Diagnostics::flags`]: the thrust was clamped to what the rotors give (by the
/// thrust vector or by the allocation).
pub const FLAG_THRUST_LIMIT: u8 = 16;
/// Bit of [`Diagnostics::flags`]: the allocation scaled the roll and pitch moments down.
pub const FLAG_ATTITUDE_SATURATED: u8 = 32;
/// Bit of [`Diagnostics::flags`]: the allocation cut the yaw moment.
pub const FLAG_YAW_SATURATED: u8 = 64;
/// Every `FLAG_*` bit with its name (without the prefix), for bindings that export them.
pub const FLAGS: [(&str, u8); 7] = [
    ("PHI_CLAMP", FLAG_PHI_CLAMP),
    ("THETA_CLAMP", FLAG_THETA_CLAMP),
    ("THRUST_FLOOR", FLAG_THRUST_FLOOR),
    ("TILT_LIMIT", FLAG_TILT_LIMIT),
    ("THRUST_LIMIT", FLAG_THRUST_LIMIT),
    ("ATTITUDE_SATURATED", FLAG_ATTITUDE_SATURATED),
    ("YAW_SATURATED", FLAG_YAW_SATURATED),
];

/// What a controller reports about its last update, besides its output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Filtered attitude reference `eta_r` and its derivatives, as used by the attitude law.
    pub eta_r: Vector3<f64>,
    pub eta_r_d: Vector3<f64>,
    pub eta_r_dd: Vector3<f64>,
    /// The network's estimate `f_hat` (eq. 17); zero for controllers without one.
    pub f_hat: Vector3<f64>,
    /// Frobenius norm of the network weights after the update.
    pub w_norm: f64,
    /// The unfiltered attitude command `[phi_r, theta_r]` of eq. (25).
    pub attitude_command: [f64; 2],
    /// `FLAG_*` bits.
    pub flags: u8,
    /// Rotor speed commands (rad/s) of a controller that allocates to its vehicle's rotors;
    /// `None` for one that leaves the mixing to the flight computer.
    pub rotor_commands: Option<[f64; 4]>,
}

/// The interface every quadctl controller implements.
///
/// `update` runs once per control period (`1 / rate_hz`, fixed at construction): it reads the
/// measured 12-state and the reference sample, advances the controller's internal states by
/// one period and returns `[T, tau1, tau2, tau3]`. It never allocates.
pub trait Controller {
    /// Return to the state at construction (zero weights and integrals, filter uninitialised).
    fn reset(&mut self);
    /// One control period.
    fn update(&mut self, t: f64, state: &State, reference: &RefSample) -> [f64; 4];
    /// [`update`](Self::update) given `trig = EulerTrig::new(attitude(state))`, for a loop that
    /// has computed the sines and cosines of the measured attitude anyway (the closed loop
    /// shares them with the plant and the metrics). The same bits as `update`; the default
    /// ignores `trig`.
    #[inline]
    fn update_with_trig(
        &mut self,
        t: f64,
        state: &State,
        trig: &EulerTrig,
        reference: &RefSample,
    ) -> [f64; 4] {
        let _ = trig;
        self.update(t, state, reference)
    }
    /// [`update_with_trig`](Self::update_with_trig) of `self` at `(t, state, trig,
    /// reference)` and of `other` (another flight's controller) at `b`: the outputs of the two
    /// calls, bit for bit. The built-in hierarchical controllers run the two side by side,
    /// phase by phase, so that the processor overlaps their dependency chains
    /// (`closed_loop::fly_pair`); the default runs one after the other.
    #[inline]
    fn update_pair_with_trig(
        &mut self,
        (t, state, trig, reference): (f64, &State, &EulerTrig, &RefSample),
        other: &mut Self,
        (tb, state_b, trig_b, reference_b): (f64, &State, &EulerTrig, &RefSample),
    ) -> ([f64; 4], [f64; 4])
    where
        Self: Sized,
    {
        (
            self.update_with_trig(t, state, trig, reference),
            other.update_with_trig(tb, state_b, trig_b, reference_b),
        )
    }
    /// What the last update computed besides its output.
    fn diagnostics(&self) -> &Diagnostics;
    /// The control period `1 / rate_hz` (s) the controller was built for: every update
    /// advances its internal states by this much.
    fn period(&self) -> f64;

    /// The first internal state (network weights, an integral, a command filter) that is not
    /// finite, by name, or `None`. [`try_update`](Self::try_update) refuses an update that
    /// would leave one. The default suits a controller without internal states; a controller
    /// with states must override it.
    fn nonfinite_state(&self) -> Option<&'static str> {
        None
    }

    /// One control period, checked (module [`guard`]): a non-finite `t`, state or reference
    /// is refused before anything is touched, and an update that would return a non-finite
    /// output or leave a non-finite internal state is undone. On `Err` the controller is
    /// exactly as it was before the call (diagnostics included). Allocation-free: the undo is
    /// a copy of the controller taken on the stack before the update.
    fn try_update(
        &mut self,
        t: f64,
        state: &State,
        reference: &RefSample,
    ) -> Result<[f64; 4], Fault>
    where
        Self: Clone,
    {
        guard::checked_update(self, t, state, reference)
    }
}

/// The controllers quadctl ships, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// The paper's adaptive RBFNN position law with the double-loop IntSMC attitude law.
    RbfnnIntSmc,
    /// The same without the network (`f_hat = 0`): the PD/IntSMC baseline of Example 4.1.
    PdIntSmc,
    /// Backstepping position law with the nonlinear H-infinity attitude law (Example 4.3).
    BsNlHinf,
    /// Integral backstepping with the integral nonlinear H-infinity attitude law (ref. \[34\]).
    IntBsNlHinf,
    /// The geometric tracking controller on SE(3) of Lee, Leok and McClamroch (2010), with
    /// inertia-normalised attitude gains: the baseline of real flight software.
    Se3,
}

impl ControllerKind {
    /// Every kind, in a stable order.
    pub const ALL: [ControllerKind; 5] = [
        ControllerKind::RbfnnIntSmc,
        ControllerKind::PdIntSmc,
        ControllerKind::BsNlHinf,
        ControllerKind::IntBsNlHinf,
        ControllerKind::Se3,
    ];

    /// The name used by the Python API and the command line.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::RbfnnIntSmc => "rbfnn-intsmc",
            ControllerKind::PdIntSmc => "pd-intsmc",
            ControllerKind::BsNlHinf => "bs-nlhinf",
            ControllerKind::IntBsNlHinf => "intbs-nlhinf",
            ControllerKind::Se3 => "se3",
        }
    }

    pub fn from_name(name: &str) -> Result<Self, CoreError> {
        Self::ALL
            .iter()
            .copied()
            .find(|k| k.name() == name)
            .ok_or(CoreError::Refused {
                field: "controller",
                why: "unknown controller; expected one of rbfnn-intsmc, pd-intsmc, bs-nlhinf, intbs-nlhinf, se3",
            })
    }
}

/// The proposed controller (and, with `use_nn = false`, PD/IntSMC).
pub type RbfnnIntSmc = Hierarchical<RbfnnPosition, IntSmcAttitude>;
/// Backstepping (optionally integral) with nonlinear H-infinity attitude control.
pub type BacksteppingHinf = Hierarchical<Backstepping, HinfAttitude>;

/// Any shipped controller as one value: static dispatch, no heap. (The variants differ in
/// size because the network's weights live inline; boxing them would need an allocator.)
/// `Rbfnn` is the proposed controller (and PD/IntSMC) with the paper's 7 nodes; `Wide` holds
/// the larger networks ([`WideRbfnn`], by default), or nothing ([`NoWide`]): an
/// `AnyController<NoWide>` is as small as the 7-node controller, for fixed storage such as the
/// C ABI's.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyController<W = WideRbfnn> {
    Rbfnn(RbfnnIntSmc),
    Backstepping(BacksteppingHinf),
    Se3(Se3),
    Wide(W),
}

/// The controllers of the paper's 7-node network and the baselines, without the larger
/// networks: what fits fixed storage.
pub type CompactController = AnyController<NoWide>;

/// The control rate `rate_hz` (Hz) of a controller and of the flight it flies: finite and
/// `> 0`. The one check of it, for every way in (a flight, a controller, the gain rule, the C
/// ABI).
pub fn check_rate(rate_hz: f64) -> Result<f64, CoreError> {
    crate::error::positive("rate_hz", rate_hz)
}

impl CompactController {
    /// [`AnyController::for_vehicle`] into the compact controller: gains whose centers are
    /// not the 7-node network's are refused (`gains.centers`), as a larger network does not
    /// fit it.
    pub fn compact(
        kind: ControllerKind,
        params: &QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
    ) -> Result<Self, CoreError> {
        Self::compact_with_options(
            kind,
            params,
            actuators,
            gains,
            rate_hz,
            OutputMode::ThrustTorques,
            None,
        )
    }

    /// [`AnyController::with_options`] into the compact controller (the C ABI's storage).
    pub fn compact_with_options(
        kind: ControllerKind,
        params: &QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
        output: OutputMode,
        outer_rate_hz: Option<f64>,
    ) -> Result<Self, CoreError> {
        Self::build(
            kind,
            params,
            actuators,
            gains,
            rate_hz,
            output,
            outer_rate_hz,
        )
    }
}

impl AnyController {
    /// Build controller `kind` for `params` and `gains`, running at `rate_hz`, for the paper's
    /// ideal actuation (no allocation). The network's size is the count of `gains.centers`.
    pub fn new(
        kind: ControllerKind,
        params: &QuadParams,
        gains: &Gains,
        rate_hz: f64,
    ) -> Result<Self, CoreError> {
        Self::for_vehicle(kind, params, None, gains, rate_hz)
    }

    /// Build controller `kind` for the vehicle `params` with rotors `actuators` (the
    /// controller then allocates its command to them; `None`: the paper's ideal actuation).
    /// Gains that are unstable at `rate_hz` are refused ([`Gains::check_rate`]).
    pub fn for_vehicle(
        kind: ControllerKind,
        params: &QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
    ) -> Result<Self, CoreError> {
        Self::with_options(
            kind,
            params,
            actuators,
            gains,
            rate_hz,
            OutputMode::ThrustTorques,
            None,
        )
    }

    /// [`for_vehicle`](Self::for_vehicle) with the controller's `output` and the rate of its
    /// position law (`outer_rate_hz`, `None`: the control rate; it must divide `rate_hz`, see
    /// [`outer_every`]). An output the controller's structure does not offer is refused
    /// ([`ControllerKind::check_output`]); the position law's gains are checked against the
    /// outer rate. `ThrustTorques` and `None` are [`for_vehicle`](Self::for_vehicle), bit for
    /// bit.
    pub fn with_options(
        kind: ControllerKind,
        params: &QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
        output: OutputMode,
        outer_rate_hz: Option<f64>,
    ) -> Result<Self, CoreError> {
        Self::build(
            kind,
            params,
            actuators,
            gains,
            rate_hz,
            output,
            outer_rate_hz,
        )
    }
}

impl<W: WideNetworks> AnyController<W> {
    /// [`AnyController::with_options`], into either holder of the larger networks.
    fn build(
        kind: ControllerKind,
        params: &QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
        output: OutputMode,
        outer_rate_hz: Option<f64>,
    ) -> Result<Self, CoreError> {
        let params = params.validate()?;
        let gains = gains.validate()?;
        let rate_hz = check_rate(rate_hz)?;
        let actuators = actuators.map(|a| a.validate()).transpose()?;
        gains.check_rate(rate_hz, kind != ControllerKind::Se3)?;
        kind.check_output(output)?;
        let every = outer_every(rate_hz, outer_rate_hz)?;
        if every > 1 {
            gains.check_outer_rate(rate_hz / f64::from(every), kind != ControllerKind::Se3)?;
        }
        Ok(match kind {
            ControllerKind::RbfnnIntSmc | ControllerKind::PdIntSmc
                if gains.centers.nodes() != NODES =>
            {
                AnyController::Wide(W::build(
                    params,
                    actuators,
                    &gains,
                    rate_hz,
                    kind == ControllerKind::RbfnnIntSmc,
                )?)
            }
            ControllerKind::RbfnnIntSmc | ControllerKind::PdIntSmc => {
                AnyController::Rbfnn(Hierarchical::new(
                    params,
                    actuators,
                    &gains,
                    rate_hz,
                    RbfnnPosition::new(&gains, kind == ControllerKind::RbfnnIntSmc),
                    IntSmcAttitude::new(&gains),
                ))
            }
            ControllerKind::BsNlHinf | ControllerKind::IntBsNlHinf => {
                let integral = kind == ControllerKind::IntBsNlHinf;
                AnyController::Backstepping(Hierarchical::new(
                    params,
                    actuators,
                    &gains,
                    rate_hz,
                    Backstepping::new(&gains, integral),
                    HinfAttitude::new(&gains, integral),
                ))
            }
            ControllerKind::Se3 => AnyController::Se3(Se3::new(params, &gains, rate_hz)),
        }
        .with_loops(output, every))
    }

    /// The same controller with output `output` and its position law run every `every`
    /// periods.
    fn with_loops(self, output: OutputMode, every: u16) -> Self {
        match self {
            AnyController::Rbfnn(c) => AnyController::Rbfnn(c.with_loops(output, every)),
            AnyController::Backstepping(c) => {
                AnyController::Backstepping(c.with_loops(output, every))
            }
            AnyController::Se3(c) => AnyController::Se3(c.with_loops(output, every)),
            AnyController::Wide(c) => AnyController::Wide(c.with_loops(output, every)),
        }
    }
}

impl<W: WideNetworks> Controller for AnyController<W> {
    fn reset(&mut self) {
        match self {
            AnyController::Rbfnn(c) => c.reset(),
            AnyController::Backstepping(c) => c.reset(),
            AnyController::Se3(c) => c.reset(),
            AnyController::Wide(c) => c.reset(),
        }
    }

    #[inline]
    fn update(&mut self, t: f64, state: &State, reference: &RefSample) -> [f64; 4] {
        match self {
            AnyController::Rbfnn(c) => c.update(t, state, reference),
            AnyController::Backstepping(c) => c.update(t, state, reference),
            AnyController::Se3(c) => c.update(t, state, reference),
            AnyController::Wide(c) => c.update(t, state, reference),
        }
    }

    #[inline]
    fn update_with_trig(
        &mut self,
        t: f64,
        state: &State,
        trig: &EulerTrig,
        reference: &RefSample,
    ) -> [f64; 4] {
        match self {
            AnyController::Rbfnn(c) => c.update_with_trig(t, state, trig, reference),
            AnyController::Backstepping(c) => c.update_with_trig(t, state, trig, reference),
            AnyController::Se3(c) => c.update_with_trig(t, state, trig, reference),
            AnyController::Wide(c) => c.update_with_trig(t, state, trig, reference),
        }
    }

    #[inline]
    fn update_pair_with_trig(
        &mut self,
        a: (f64, &State, &EulerTrig, &RefSample),
        other: &mut Self,
        b: (f64, &State, &EulerTrig, &RefSample),
    ) -> ([f64; 4], [f64; 4]) {
        match (self, other) {
            (AnyController::Rbfnn(c), AnyController::Rbfnn(o)) => c.update_pair_with_trig(a, o, b),
            (AnyController::Backstepping(c), AnyController::Backstepping(o)) => {
                c.update_pair_with_trig(a, o, b)
            }
            (AnyController::Wide(c), AnyController::Wide(o)) => c.update_pair_with_trig(a, o, b),
            (c, o) => (
                c.update_with_trig(a.0, a.1, a.2, a.3),
                o.update_with_trig(b.0, b.1, b.2, b.3),
            ),
        }
    }

    /// The variant's own checked update (each saves only what it needs to undo).
    fn try_update(
        &mut self,
        t: f64,
        state: &State,
        reference: &RefSample,
    ) -> Result<[f64; 4], Fault> {
        match self {
            AnyController::Rbfnn(c) => c.try_update(t, state, reference),
            AnyController::Backstepping(c) => c.try_update(t, state, reference),
            AnyController::Se3(c) => c.try_update(t, state, reference),
            AnyController::Wide(c) => c.try_update(t, state, reference),
        }
    }

    fn diagnostics(&self) -> &Diagnostics {
        match self {
            AnyController::Rbfnn(c) => c.diagnostics(),
            AnyController::Backstepping(c) => c.diagnostics(),
            AnyController::Se3(c) => c.diagnostics(),
            AnyController::Wide(c) => c.diagnostics(),
        }
    }

    fn period(&self) -> f64 {
        match self {
            AnyController::Rbfnn(c) => c.period(),
            AnyController::Backstepping(c) => c.period(),
            AnyController::Se3(c) => c.period(),
            AnyController::Wide(c) => c.period(),
        }
    }

    fn nonfinite_state(&self) -> Option<&'static str> {
        match self {
            AnyController::Rbfnn(c) => c.nonfinite_state(),
            AnyController::Backstepping(c) => c.nonfinite_state(),
            AnyController::Se3(c) => c.nonfinite_state(),
            AnyController::Wide(c) => c.nonfinite_state(),
        }
    }
}

/// `sig_a(x) = 2 / (1 + exp(-x/a)) - 1 = tanh(x / 2a)`: the sigmoid that replaces `SGN` in
/// eqs. (31) and (32) (end of section 3.2).
#[inline]
pub fn sigmoid(x: f64, a: f64) -> f64 {
    Sigmoid::new(a).value(x)
}

/// Derivative of [`sigmoid`] with respect to `x`: `(1 - sig^2) / (2a)`.
#[inline]
pub fn sigmoid_slope(x: f64, a: f64) -> f64 {
    Sigmoid::new(a).value_and_slope(x).1
}

/// The sigmoid [`sigmoid`] of one width `a`, with `1 / 2a` computed once so that each
/// evaluation multiplies instead of dividing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigmoid {
    /// `1 / (2a)`.
    half_inv_width: f64,
}

impl Sigmoid {
    pub fn new(a: f64) -> Self {
        Self {
            half_inv_width: 0.5 / a,
        }
    }

    /// `sig_a(x) = tanh(x / 2a)`.
    #[inline]
    pub fn value(&self, x: f64) -> f64 {
        crate::math::tanh(x * self.half_inv_width)
    }

    /// `sig_a(x)` and its derivative `(1 - sig_a(x)^2) / 2a`, from one `tanh`.
    #[inline]
    pub fn value_and_slope(&self, x: f64) -> (f64, f64) {
        let s = self.value(x);
        (s, (1.0 - s * s) * self.half_inv_width)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigmoid_is_the_papers_formula() {
        for &(x, a) in &[(0.3, 10.0), (-40.0, 10.0), (123.0, 500.0), (-2.0, 500.0)] {
            let paper = 2.0 / (1.0 + crate::math::exp(-x / a)) - 1.0;
            assert!((sigmoid(x, a) - paper).abs() < 1e-15);
            let h = 1e-6;
            let fd = (sigmoid(x + h, a) - sigmoid(x - h, a)) / (2.0 * h);
            assert!((sigmoid_slope(x, a) - fd).abs() < 1e-9);
        }
    }

    #[test]
    fn names_round_trip() {
        for k in ControllerKind::ALL {
            assert_eq!(ControllerKind::from_name(k.name()).unwrap(), k);
        }
        assert_eq!(
            ControllerKind::from_name("pid").unwrap_err().field(),
            "controller"
        );
    }

    #[test]
    fn flags_are_distinct_single_bits() {
        let mut seen = 0u8;
        for (name, bit) in FLAGS {
            assert_eq!(bit.count_ones(), 1, "{name}");
            assert_eq!(seen & bit, 0, "{name} repeats a bit");
            seen |= bit;
        }
    }
}
