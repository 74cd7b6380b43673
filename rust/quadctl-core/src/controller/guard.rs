//! The controller's guard: a checked update that refuses non-finite inputs before touching any
//! internal state, and undoes an update that would return a non-finite output or leave a
//! non-finite weight, integral or filter state behind.
//!
//! Why it is needed: one NaN in the measured state makes the network weights NaN for good, and
//! one infinite roll angle drives both IntSMC integrals to -infinity, after which the output is
//! a finite but saturated torque forever, which an "outputs are finite" check does not see.
//! [`Controller::try_update`](super::Controller::try_update) checks, in order:
//!
//! 1. the inputs `t`, `state` and `reference` ([`check_inputs`]): a non-finite value is refused
//!    before the controller is touched;
//! 2. the output `[T, tau1, tau2, tau3]` and every internal state after the update (finite
//!    inputs of absurd size can still overflow): if any is non-finite, the controller is put
//!    back exactly as it was before the call (a copy taken before the update; no heap).
//!
//! A refused update leaves the controller as if the call had not happened, so a controller that
//! skips bad samples computes, on the good ones, exactly what a controller that never saw the
//! bad ones computes. Everything here is `no_std` and allocation-free; [`Fault::code`] gives a
//! number for telemetry or a C caller.

use core::fmt;

use super::Controller;
use crate::dynamics::State;
use crate::trajectory::RefSample;

/// Names of the 12 state components, in order.
pub const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "phi", "theta", "psi", "xd", "yd", "zd", "phid", "thetad", "psid",
];
/// Names of the 12 reference components in the layout of [`RefSample::to_array`]:
/// `[xi_r, xi_r_d, xi_r_dd, psi_r, psi_r_d, psi_r_dd]`.
pub const REFERENCE_NAMES: [&str; 12] = [
    "x_r", "y_r", "z_r", "xd_r", "yd_r", "zd_r", "xdd_r", "ydd_r", "zdd_r", "psi_r", "psid_r",
    "psidd_r",
];
/// Names of the four outputs.
pub const OUTPUT_NAMES: [&str; 4] = ["T", "tau1", "tau2", "tau3"];

/// The input of an update a [`Fault::NonFiniteInput`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// The time `t`.
    Time,
    /// The measured 12-state.
    State,
    /// The reference sample, in the layout of [`RefSample::to_array`].
    Reference,
}

impl Input {
    /// `"t"`, `"state"` or `"reference"`.
    pub fn name(self) -> &'static str {
        match self {
            Input::Time => "t",
            Input::State => "state",
            Input::Reference => "reference",
        }
    }
}

/// Why a checked update was refused. The controller is left exactly as it was before the call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// An input value is NaN or infinite: `t` (index 0), `state[index]` or `reference[index]`.
    NonFiniteInput {
        input: Input,
        index: usize,
        value: f64,
    },
    /// The update would have returned a non-finite `output[index]` (`[T, tau1, tau2, tau3]`).
    NonFiniteOutput { index: usize, value: f64 },
    /// The update would have left the internal state `state` (e.g. `"network weights"`)
    /// non-finite.
    NonFiniteState { state: &'static str },
}

impl Fault {
    /// A number for the fault, for telemetry and C callers: `0x100` for `t`, `0x200 + i` for
    /// `state[i]`, `0x300 + i` for `reference[i]`, `0x400 + i` for `output[i]`, `0x500` for an
    /// internal state.
    pub fn code(&self) -> u16 {
        match *self {
            Fault::NonFiniteInput { input, index, .. } => {
                let base = match input {
                    Input::Time => 0x100,
                    Input::State => 0x200,
                    Input::Reference => 0x300,
                };
                base + index as u16
            }
            Fault::NonFiniteOutput { index, .. } => 0x400 + index as u16,
            Fault::NonFiniteState { .. } => 0x500,
        }
    }

    /// The name of the component the fault is about: `"t"`, `"phi"`, `"xdd_r"`, `"T"` or the
    /// internal state.
    pub fn component(&self) -> &'static str {
        match *self {
            Fault::NonFiniteInput { input, index, .. } => match input {
                Input::Time => "t",
                Input::State => STATE_NAMES[index],
                Input::Reference => REFERENCE_NAMES[index],
            },
            Fault::NonFiniteOutput { index, .. } => OUTPUT_NAMES[index],
            Fault::NonFiniteState { state } => state,
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Fault::NonFiniteInput {
                input: Input::Time,
                value,
                ..
            } => write!(f, "t is {value}"),
            Fault::NonFiniteInput {
                input,
                index,
                value,
            } => write!(
                f,
                "{}[{index}] ({}) is {value}",
                input.name(),
                self.component()
            ),
            Fault::NonFiniteOutput { index, value } => write!(
                f,
                "the update would return a non-finite output[{index}] ({}) = {value}",
                OUTPUT_NAMES[index]
            ),
            Fault::NonFiniteState { state } => {
                write!(f, "the update would make the {state} non-finite")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for Fault {}

/// `0` if every value of `values` is finite, NaN otherwise, by one pass of arithmetic without
/// branches: `0 x` is `+-0` for a finite `x` and NaN for an infinite or NaN one, and a sum
/// with a NaN term is NaN. Two accumulators, so that the pass runs in SSE2 pairs.
#[inline(always)]
fn nonfinite_sum(values: &[f64]) -> f64 {
    let mut acc = [0.0; 2];
    let mut pairs = values.chunks_exact(2);
    for pair in &mut pairs {
        acc[0] += 0.0 * pair[0];
        acc[1] += 0.0 * pair[1];
    }
    for &v in pairs.remainder() {
        acc[0] += 0.0 * v;
    }
    acc[0] + acc[1]
}

/// The first non-finite value among `t`, `state` and `reference`, as a fault. The common
/// case (all finite) is one branch-free pass; only a refused input is searched for its index.
#[inline]
pub fn check_inputs(t: f64, state: &State, reference: &RefSample) -> Result<(), Fault> {
    let r = reference.to_array();
    let z = 0.0 * t + nonfinite_sum(state.as_slice()) + nonfinite_sum(&r);
    if z == 0.0 {
        return Ok(());
    }
    find_nonfinite_input(t, state, &r)
}

/// The search behind [`check_inputs`] once it knows that some input is not finite.
#[cold]
#[inline(never)]
fn find_nonfinite_input(t: f64, state: &State, r: &[f64; 12]) -> Result<(), Fault> {
    if !t.is_finite() {
        return Err(Fault::NonFiniteInput {
            input: Input::Time,
            index: 0,
            value: t,
        });
    }
    if let Some((index, &value)) = state.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Fault::NonFiniteInput {
            input: Input::State,
            index,
            value,
        });
    }
    if let Some((index, &value)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Fault::NonFiniteInput {
            input: Input::Reference,
            index,
            value,
        });
    }
    Ok(())
}

/// The first non-finite output, as a fault.
#[inline]
pub fn check_output(u: &[f64; 4]) -> Result<(), Fault> {
    if nonfinite_sum(u) == 0.0 {
        return Ok(());
    }
    match u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(Fault::NonFiniteOutput { index, value }),
        None => Ok(()),
    }
}

/// Whether every value of `values` is finite (one branch-free pass, see `check_inputs`).
#[inline]
pub fn all_finite(values: &[f64]) -> bool {
    nonfinite_sum(values) == 0.0
}

/// Why an update that returned `u` and left `controller` as it is must be undone, if it must:
/// a non-finite output, else a non-finite internal state.
#[inline]
pub fn refusal<C: Controller + ?Sized>(u: &[f64; 4], controller: &C) -> Option<Fault> {
    match check_output(u) {
        Err(fault) => Some(fault),
        Ok(()) => controller
            .nonfinite_state()
            .map(|state| Fault::NonFiniteState { state }),
    }
}

/// The body of [`Controller::try_update`]: the checks of this module around `update`.
pub fn checked_update<C: Controller + Clone>(
    controller: &mut C,
    t: f64,
    state: &State,
    reference: &RefSample,
) -> Result<[f64; 4], Fault> {
    check_inputs(t, state, reference)?;
    let before = controller.clone();
    let u = controller.update(t, state, reference);
    match refusal(&u, controller) {
        Some(fault) => {
            *controller = before;
            Err(fault)
        }
        None => Ok(u),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{AnyController, ControllerKind, Gains};
    use crate::params::QuadParams;
    use crate::trajectory::{Harmonic, Trajectory};

    fn controller(kind: ControllerKind) -> AnyController {
        AnyController::new(kind, &QuadParams::default(), &Gains::default(), 1000.0).unwrap()
    }

    /// Mid-flight-like inputs of period `k`: a state near the circle of Example 4.1.
    fn inputs(k: u64) -> (f64, State, RefSample) {
        let t = k as f64 * 1e-3;
        let r = Harmonic::paper_4_1().sample(t);
        let mut s = State::zeros();
        for i in 0..3 {
            s[i] = r.pos[i] + 0.05 * crate::math::sin(0.7 * t + i as f64);
            s[6 + i] = r.vel[i] + 0.1 * crate::math::cos(1.3 * t + i as f64);
        }
        s[3] = 0.05 * crate::math::sin(2.0 * t);
        s[4] = -0.04 * crate::math::cos(1.7 * t);
        s[5] = r.psi[0] + 0.02;
        s[9] = 0.1 * crate::math::cos(2.0 * t);
        (t, s, r)
    }

    /// A cheap deterministic choice of about 1 % of the periods, and of what is broken.
    fn corrupt(k: u64, s: &mut State, r: &mut RefSample, t: &mut f64) -> bool {
        let h = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        if h % 100 != 7 {
            return false;
        }
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][(h % 3) as usize];
        match (h / 3) % 4 {
            0 => s[((h / 12) % 12) as usize] = bad,
            1 => r.pos[((h / 12) % 3) as usize] = bad,
            2 => r.psi[((h / 12) % 3) as usize] = bad,
            _ => *t = bad,
        }
        true
    }

    #[test]
    fn bad_samples_leave_no_trace() {
        for kind in ControllerKind::ALL {
            let mut guarded = controller(kind);
            let mut clean = controller(kind);
            let mut refused = 0;
            for k in 0..10_000 {
                let (mut t, mut s, mut r) = inputs(k);
                if corrupt(k, &mut s, &mut r, &mut t) {
                    let fault = guarded.try_update(t, &s, &r).unwrap_err();
                    assert!(matches!(fault, Fault::NonFiniteInput { .. }));
                    refused += 1;
                    continue;
                }
                let u = guarded.try_update(t, &s, &r).unwrap();
                // Bit for bit what a controller that never saw the bad samples gives.
                assert_eq!(u, clean.update(t, &s, &r), "{kind:?} at k = {k}");
                assert_eq!(guarded.diagnostics(), clean.diagnostics());
            }
            assert!((80..=120).contains(&refused), "{refused} bad samples");
            assert_eq!(guarded.nonfinite_state(), None);
        }
    }

    #[test]
    fn the_one_pass_check_is_the_value_by_value_one() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -3.5e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
        ];
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN];
        let mut seed = 5u64;
        for n in 0..=25 {
            for trial in 0..200 {
                let mut v = [0.0; 25];
                for x in v.iter_mut().take(n) {
                    *x = specials[(crate::math::test_support::lcg(&mut seed) * 7.0) as usize];
                }
                if trial % 2 == 1 && n > 0 {
                    let at = (crate::math::test_support::lcg(&mut seed) * n as f64) as usize;
                    v[at] = bad[trial / 2 % 4];
                }
                let slow = v[..n].iter().all(|x| x.is_finite());
                assert_eq!(all_finite(&v[..n]), slow, "{:?}", &v[..n]);
            }
        }
        // Every position of every input, each kind of bad value.
        let (t, s, r) = inputs(5);
        assert!(check_inputs(t, &s, &r).is_ok());
        for b in bad {
            for i in 0..12 {
                let mut s2 = s;
                s2[i] = b;
                let fault = check_inputs(t, &s2, &r).unwrap_err();
                assert_eq!(fault.code(), 0x200 + i as u16);
                let mut a = r.to_array();
                a[i] = b;
                let fault = check_inputs(t, &s, &RefSample::from_array(&a)).unwrap_err();
                assert_eq!(fault.code(), 0x300 + i as u16);
            }
            assert_eq!(check_inputs(b, &s, &r).unwrap_err().code(), 0x100);
            for i in 0..4 {
                let mut u = [1.0, -2.0, 0.0, 3.0];
                u[i] = b;
                assert_eq!(check_output(&u).unwrap_err().code(), 0x400 + i as u16);
            }
        }
        assert!(check_output(&[f64::MAX, -f64::MAX, 0.0, -0.0]).is_ok());
    }

    #[test]
    fn inputs_are_named() {
        let (t, mut s, mut r) = inputs(3);
        s[3] = f64::NAN;
        let e = check_inputs(t, &s, &r).unwrap_err();
        assert_eq!(e.to_string(), "state[3] (phi) is NaN");
        assert_eq!((e.code(), e.component()), (0x203, "phi"));
        s[3] = 0.0;
        r.acc[0] = f64::NEG_INFINITY;
        let e = check_inputs(t, &s, &r).unwrap_err();
        assert_eq!(e.to_string(), "reference[6] (xdd_r) is -inf");
        assert_eq!(e.code(), 0x306);
        r.acc[0] = 0.0;
        assert_eq!(
            check_inputs(f64::INFINITY, &s, &r).unwrap_err().to_string(),
            "t is inf"
        );
        assert!(check_inputs(t, &s, &r).is_ok());
    }

    #[test]
    fn an_update_that_would_overflow_is_undone() {
        // Finite but absurd inputs: the integrals would overflow to infinity (the output can
        // still be finite: the sigmoids saturate), or the output itself would be non-finite.
        for kind in ControllerKind::ALL {
            let mut c = controller(kind);
            for k in 0..100 {
                let (t, s, r) = inputs(k);
                c.try_update(t, &s, &r).unwrap();
            }
            let mut twin = c.clone();
            let before = format!("{c:?}");
            let (t, mut s, r) = inputs(100);
            s[3] = 1e308;
            s[9] = -1e308;
            let fault = c.try_update(t, &s, &r).unwrap_err();
            // Every field, constants and saved states alike, as before the call.
            assert_eq!(format!("{c:?}"), before, "{kind:?}");
            assert!(
                matches!(
                    fault,
                    Fault::NonFiniteOutput { .. } | Fault::NonFiniteState { .. }
                ),
                "{kind:?}: {fault:?}"
            );
            assert_eq!(c.nonfinite_state(), None);
            for k in 100..200 {
                let (t, s, r) = inputs(k);
                assert_eq!(c.try_update(t, &s, &r).unwrap(), twin.update(t, &s, &r));
            }
        }
    }

    #[test]
    fn an_integral_that_would_become_infinite_is_caught_with_a_finite_output() {
        // The failure: the sigmoids saturate, so an infinite integral still gives a
        // finite output. Start with the outer integral at the largest double; a roll error of
        // 1e296 rad adds 1e293 to it (more than half its last-place step): infinity.
        let mut c = controller(ControllerKind::RbfnnIntSmc);
        if let AnyController::Rbfnn(h) = &mut c {
            h.attitude.int_w[0] = f64::MAX;
        }
        let (t, mut s, r) = inputs(0);
        s[3] = -1e296;
        let mut unguarded = c.clone();
        let u = unguarded.update(t, &s, &r);
        assert!(u.iter().all(|x| x.is_finite()), "{u:?}");
        assert_eq!(unguarded.nonfinite_state(), Some("outer integral int_w"));
        assert_eq!(
            c.try_update(t, &s, &r),
            Err(Fault::NonFiniteState {
                state: "outer integral int_w"
            })
        );
        assert_eq!(c.nonfinite_state(), None);
        if let AnyController::Rbfnn(h) = &c {
            assert_eq!(h.attitude.int_w[0], f64::MAX);
        }
    }
}
