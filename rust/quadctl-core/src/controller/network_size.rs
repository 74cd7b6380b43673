//! The size of the RBF network (the number `J` of hidden nodes of eqs. 17-18), chosen by the
//! number of its centers: the paper's 7, or 15, 31 or 63. [`Centers`] holds the centers of any
//! supported size in `Gains` (one fixed-capacity array, so that `Gains` stays `Copy` and
//! allocation-free); the network itself is generic over its size (`RbfNetwork<J, L>`), so the
//! paper's 7-node controller keeps its own layout and code, and [`WideRbfnn`] holds the larger
//! ones for [`AnyController`](super::AnyController).

use core::ops::{Deref, DerefMut};

use super::hierarchical::Hierarchical;
use super::intsmc::IntSmcAttitude;
use super::output::OutputMode;
use super::rbfnn::RbfnnPosition;
use super::{Controller, Diagnostics, Fault, Gains};
use crate::dynamics::{EulerTrig, State};
use crate::error::CoreError;
use crate::params::QuadParams;
use crate::plant::Actuators;
use crate::trajectory::RefSample;

/// The supported network sizes `J`: the paper's 7 and three larger ones, each one less than a
/// power of two so that the nodes with one padding lane fill whole SIMD pairs.
pub const NETWORK_SIZES: [usize; 4] = [7, 15, 31, 63];
/// The largest supported `J`: the capacity of [`Centers`].
pub const MAX_NODES: usize = 63;
/// The paper's centers (Example 4.1): `J = 7`, evenly spaced over `[-1.5, 1.5]`.
pub const PAPER_CENTERS: [f64; 7] = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5];
/// What an error says of a count of centers that is not a supported size.
pub const SIZES_ALLOWED: &str = "must have 7, 15, 31 or 63 values (the network's sizes J)";

/// The error of a count of centers that is not one of [`NETWORK_SIZES`].
fn size_error() -> CoreError {
    CoreError::Invalid {
        field: "gains.centers",
        reason: SIZES_ALLOWED,
    }
}

/// The centers `c_j` of eq. (18), one per hidden node: `J` of them, `J` one of
/// [`NETWORK_SIZES`]. Reads as a slice of the `J` values (and prints as their list).
#[derive(Clone, Copy)]
pub struct Centers {
    len: usize,
    values: [f64; MAX_NODES],
}

impl Centers {
    /// The paper's seven centers.
    pub const PAPER: Centers = {
        let mut values = [0.0; MAX_NODES];
        let mut j = 0;
        while j < PAPER_CENTERS.len() {
            values[j] = PAPER_CENTERS[j];
            j += 1;
        }
        Centers { len: 7, values }
    };

    /// These centers, if their count is a supported size (the one check of it), else the error
    /// naming `gains.centers` and the sizes allowed.
    pub fn from_slice(centers: &[f64]) -> Result<Self, CoreError> {
        if !NETWORK_SIZES.contains(&centers.len()) {
            return Err(size_error());
        }
        let mut values = [0.0; MAX_NODES];
        values[..centers.len()].copy_from_slice(centers);
        Ok(Self {
            len: centers.len(),
            values,
        })
    }

    /// `nodes` centers evenly spaced over the paper's `[-1.5, 1.5]`: `c_j = -1.5 + j d` with
    /// `d = 3 / (J - 1)`, the last exactly 1.5 (at 7, the paper's). Evenly spaced, they take the
    /// factored basis of eq. (18) (`rbfnn.rs`).
    pub fn evenly_spaced(nodes: usize) -> Result<Self, CoreError> {
        if !NETWORK_SIZES.contains(&nodes) {
            return Err(size_error());
        }
        let mut values = [0.0; MAX_NODES];
        let d = 3.0 / (nodes - 1) as f64;
        for (j, c) in values[..nodes].iter_mut().enumerate() {
            *c = -1.5 + j as f64 * d;
        }
        Ok(Self { len: nodes, values })
    }

    /// `J`, the number of centers.
    pub fn nodes(&self) -> usize {
        self.len
    }
}

impl core::fmt::Debug for Centers {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl Default for Centers {
    fn default() -> Self {
        Self::PAPER
    }
}

impl PartialEq for Centers {
    fn eq(&self, other: &Self) -> bool {
        self[..] == other[..]
    }
}

impl Deref for Centers {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

impl DerefMut for Centers {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.values[..self.len]
    }
}

/// The proposed controller (or PD/IntSMC) with a network of `J` nodes in `L = J + 1` lanes.
pub type RbfnnIntSmcOf<const J: usize, const L: usize> =
    Hierarchical<RbfnnPosition<J, L>, IntSmcAttitude>;

/// The proposed controller with one of the larger networks (15, 31 or 63 nodes), each inline:
/// the 7-node controller is `AnyController::Rbfnn`, untouched. (The variants differ in size, up
/// to about 4 kB at 63 nodes; boxing them would need an allocator.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum WideRbfnn {
    Nodes15(RbfnnIntSmcOf<15, 16>),
    Nodes31(RbfnnIntSmcOf<31, 32>),
    Nodes63(RbfnnIntSmcOf<63, 64>),
}

/// No larger network: an `AnyController<NoWide>` holds only the 7-node one and is as small
/// as it (the C ABI's storage, `quadctl-ffi`).
#[derive(Debug, Clone, Copy)]
pub enum NoWide {}

/// What `AnyController` holds besides the 7-node network: [`WideRbfnn`] or [`NoWide`].
pub trait WideNetworks: Controller + Clone + core::fmt::Debug + Sized {
    /// The proposed controller (`use_nn`) or PD/IntSMC for `J = gains.centers.nodes()` (not
    /// 7), checked gains; an error if this holder has no such size.
    fn build(
        params: QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
        use_nn: bool,
    ) -> Result<Self, CoreError>;
    /// The same controller with output `output` and its position law run every `every`
    /// periods.
    fn with_loops(self, output: OutputMode, every: u16) -> Self;
}

fn sized<const J: usize, const L: usize>(
    params: QuadParams,
    actuators: Option<Actuators>,
    gains: &Gains,
    rate_hz: f64,
    use_nn: bool,
) -> RbfnnIntSmcOf<J, L> {
    Hierarchical::new(
        params,
        actuators,
        gains,
        rate_hz,
        RbfnnPosition::<J, L>::new(gains, use_nn),
        IntSmcAttitude::new(gains),
    )
}

impl WideNetworks for WideRbfnn {
    fn build(
        params: QuadParams,
        actuators: Option<Actuators>,
        gains: &Gains,
        rate_hz: f64,
        use_nn: bool,
    ) -> Result<Self, CoreError> {
        let (p, a, g, r, u) = (params, actuators, gains, rate_hz, use_nn);
        Ok(match gains.centers.nodes() {
            15 => WideRbfnn::Nodes15(sized(p, a, g, r, u)),
            31 => WideRbfnn::Nodes31(sized(p, a, g, r, u)),
            63 => WideRbfnn::Nodes63(sized(p, a, g, r, u)),
            _ => return Err(size_error()),
        })
    }

    fn with_loops(self, output: OutputMode, every: u16) -> Self {
        match self {
            WideRbfnn::Nodes15(c) => WideRbfnn::Nodes15(c.with_loops(output, every)),
            WideRbfnn::Nodes31(c) => WideRbfnn::Nodes31(c.with_loops(output, every)),
            WideRbfnn::Nodes63(c) => WideRbfnn::Nodes63(c.with_loops(output, every)),
        }
    }
}

impl WideNetworks for NoWide {
    fn build(
        _: QuadParams,
        _: Option<Actuators>,
        _: &Gains,
        _: f64,
        _: bool,
    ) -> Result<Self, CoreError> {
        Err(CoreError::Invalid {
            field: "gains.centers",
            reason:
                "must have 7 values here: a larger network does not fit this controller's storage",
        })
    }

    fn with_loops(self, _: OutputMode, _: u16) -> Self {
        match self {}
    }
}

/// Each method on the variant, by size.
macro_rules! each {
    ($self:expr, $c:ident => $e:expr) => {
        match $self {
            WideRbfnn::Nodes15($c) => $e,
            WideRbfnn::Nodes31($c) => $e,
            WideRbfnn::Nodes63($c) => $e,
        }
    };
}

impl Controller for WideRbfnn {
    fn reset(&mut self) {
        each!(self, c => c.reset())
    }
    fn update(&mut self, t: f64, state: &State, reference: &RefSample) -> [f64; 4] {
        each!(self, c => c.update(t, state, reference))
    }
    fn update_with_trig(
        &mut self,
        t: f64,
        state: &State,
        trig: &EulerTrig,
        reference: &RefSample,
    ) -> [f64; 4] {
        each!(self, c => c.update_with_trig(t, state, trig, reference))
    }
    fn update_pair_with_trig(
        &mut self,
        a: (f64, &State, &EulerTrig, &RefSample),
        other: &mut Self,
        b: (f64, &State, &EulerTrig, &RefSample),
    ) -> ([f64; 4], [f64; 4]) {
        match (self, other) {
            (WideRbfnn::Nodes15(c), WideRbfnn::Nodes15(o)) => c.update_pair_with_trig(a, o, b),
            (WideRbfnn::Nodes31(c), WideRbfnn::Nodes31(o)) => c.update_pair_with_trig(a, o, b),
            (WideRbfnn::Nodes63(c), WideRbfnn::Nodes63(o)) => c.update_pair_with_trig(a, o, b),
            (c, o) => (
                c.update_with_trig(a.0, a.1, a.2, a.3),
                o.update_with_trig(b.0, b.1, b.2, b.3),
            ),
        }
    }
    fn try_update(
        &mut self,
        t: f64,
        state: &State,
        reference: &RefSample,
    ) -> Result<[f64; 4], Fault> {
        each!(self, c => c.try_update(t, state, reference))
    }
    fn diagnostics(&self) -> &Diagnostics {
        each!(self, c => c.diagnostics())
    }
    fn period(&self) -> f64 {
        each!(self, c => c.period())
    }
    fn nonfinite_state(&self) -> Option<&'static str> {
        each!(self, c => c.nonfinite_state())
    }
}

impl Controller for NoWide {
    fn reset(&mut self) {
        match *self {}
    }
    fn update(&mut self, _: f64, _: &State, _: &RefSample) -> [f64; 4] {
        match *self {}
    }
    fn diagnostics(&self) -> &Diagnostics {
        match *self {}
    }
    fn period(&self) -> f64 {
        match *self {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{AnyController, CompactController, ControllerKind};
    use crate::Flight;

    #[test]
    fn the_count_of_centers_is_checked_once_here() {
        for n in 0..=70 {
            let values = [0.25; 70];
            let got = Centers::from_slice(&values[..n]);
            if NETWORK_SIZES.contains(&n) {
                assert_eq!(got.unwrap().nodes(), n);
            } else {
                let e = got.unwrap_err();
                assert_eq!(e.field(), "gains.centers");
                assert_eq!(
                    e.to_string(),
                    "gains.centers must have 7, 15, 31 or 63 values (the network's sizes J)"
                );
            }
            assert_eq!(
                Centers::evenly_spaced(n).is_ok(),
                NETWORK_SIZES.contains(&n)
            );
        }
        let mut g = Gains::default();
        assert_eq!(g.set_numbers("centers", &[1.0; 15]), Ok(true));
        assert_eq!(g.centers.nodes(), 15);
        assert!(g.set_numbers("centers", &[1.0; 8]).is_err());
        assert_eq!(
            g.centers.nodes(),
            15,
            "a refused count leaves the centers as they were"
        );
        assert_eq!(g.set_numbers("kv", &[1.0]), Ok(false));
    }

    #[test]
    fn evenly_spaced_centers_span_the_papers_range() {
        assert_eq!(Centers::evenly_spaced(7).unwrap(), Centers::PAPER);
        assert_eq!(&Centers::PAPER[..], &PAPER_CENTERS[..]);
        for n in NETWORK_SIZES {
            let c = Centers::evenly_spaced(n).unwrap();
            assert_eq!((c[0], c[n - 1]), (-1.5, 1.5));
            let d = (c[n - 1] - c[0]) / (n - 1) as f64;
            // Exactly `c_0 + j d`, as the factored basis asks.
            assert!(c
                .iter()
                .enumerate()
                .all(|(j, &cj)| c[0] + j as f64 * d == cj));
        }
    }

    #[test]
    fn each_size_builds_its_own_network_and_the_compact_holder_only_seven() {
        let f = Flight::paper_4_1();
        for n in NETWORK_SIZES {
            let gains = Gains {
                centers: Centers::evenly_spaced(n).unwrap(),
                ..Gains::default()
            };
            for kind in [ControllerKind::RbfnnIntSmc, ControllerKind::PdIntSmc] {
                let c = AnyController::new(kind, &f.params, &gains, 1000.0).unwrap();
                let nodes = match &c {
                    AnyController::Rbfnn(h) => h.position.net.weights.nrows(),
                    AnyController::Wide(WideRbfnn::Nodes15(h)) => h.position.net.weights.nrows(),
                    AnyController::Wide(WideRbfnn::Nodes31(h)) => h.position.net.weights.nrows(),
                    AnyController::Wide(WideRbfnn::Nodes63(h)) => h.position.net.weights.nrows(),
                    _ => 0,
                };
                assert_eq!(nodes, n);
                let compact = CompactController::compact(kind, &f.params, None, &gains, 1000.0);
                assert_eq!(compact.is_ok(), n == 7, "{n}");
            }
        }
        assert_eq!(
            core::mem::size_of::<CompactController>(),
            core::mem::size_of::<AnyController<NoWide>>()
        );
        assert!(core::mem::size_of::<CompactController>() <= 1016);
    }

    #[test]
    fn every_size_flies_the_circle_deterministically() {
        // Example 4.1 without its disturbances, 3 s, the adaptation scaled with the basis:
        // every size completes, and a flight repeated after a reset is the same.
        use crate::closed_loop::{fly, Discard};
        let mut f = Flight::paper_4_1();
        f.duration = 3.0;
        f.disturbances = Default::default();
        for n in NETWORK_SIZES {
            let gains = Gains {
                centers: Centers::evenly_spaced(n).unwrap(),
                // The adaptation scaled to the basis (docs/controllers.md, network size).
                adapt: 100.0 * 7.0 / n as f64,
                ..Gains::default()
            };
            let mut c =
                AnyController::new(ControllerKind::RbfnnIntSmc, &f.params, &gains, 1000.0).unwrap();
            let a = fly(&f, &mut c, &mut Discard).unwrap();
            c.reset();
            let b = fly(&f, &mut c, &mut Discard).unwrap();
            // (As text: the outcome holds a NaN `t_violation`.)
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{n}");
            assert_eq!(a.status, crate::closed_loop::Status::Completed, "{n}");
        }
    }
}
