//! Recorders that keep a flight in memory (`std` only): the whole trajectory, or every k-th
//! sample, as flat row-major arrays ready to hand to numpy without copying.

use crate::closed_loop::{Flight, Recorder, Sample};
use crate::dynamics::{attitude, EulerTrig};
use crate::mixer::Layout;
use crate::params::QuadParams;
use crate::plant::rotors::{demanded_squared_speeds, signed_speeds};

/// Keeps every `every`-th sample (`k % every == 0`) of a flight.
#[derive(Debug, Clone, Default)]
pub struct TrajectoryRecorder {
    every: u64,
    pub t: Vec<f64>,
    /// `n x 12`, row-major.
    pub state: Vec<f64>,
    /// `n x 12`, row-major, `[xi_r, eta_r, xi_r_d, eta_r_d]`.
    pub reference: Vec<f64>,
    /// `n x 4`.
    pub control: Vec<f64>,
    /// `n x 3`.
    pub f_hat: Vec<f64>,
    pub w_norm: Vec<f64>,
    /// `n x 2`.
    pub attitude_command: Vec<f64>,
    /// `n x 3`.
    pub eta_r_dd: Vec<f64>,
    pub flags: Vec<u8>,
    /// `n x 6`.
    pub noise: Vec<f64>,
    /// `n x 4`: rotor speed commands (rad/s); on the ideal plant the signed speeds the
    /// command needs (negative: a negative squared speed).
    pub rotor_commands: Vec<f64>,
    /// `n x 4`: rotor speeds (rad/s); on the ideal plant equal to `rotor_commands`.
    pub rotor_speeds: Vec<f64>,
    /// The vehicle, for the ideal plant's rotor speeds.
    params: QuadParams,
}

impl TrajectoryRecorder {
    /// A recorder for `flight` keeping every `every`-th sample; memory for the whole flight
    /// is reserved up front.
    pub fn new(flight: &Flight, every: u64) -> Self {
        let every = every.max(1);
        let n = (flight.steps() / every + 1) as usize;
        Self {
            params: flight.params,
            rotor_commands: Vec::with_capacity(4 * n),
            rotor_speeds: Vec::with_capacity(4 * n),
            every,
            t: Vec::with_capacity(n),
            state: Vec::with_capacity(12 * n),
            reference: Vec::with_capacity(12 * n),
            control: Vec::with_capacity(4 * n),
            f_hat: Vec::with_capacity(3 * n),
            w_norm: Vec::with_capacity(n),
            attitude_command: Vec::with_capacity(2 * n),
            eta_r_dd: Vec::with_capacity(3 * n),
            flags: Vec::with_capacity(n),
            noise: Vec::with_capacity(6 * n),
        }
    }

    /// As [`new`](Self::new), but a reservation the allocator refuses is an error instead of
    /// an abort: nothing stays allocated and the error names the bytes asked for.
    pub fn try_new(flight: &Flight, every: u64) -> Result<Self, ReserveError> {
        let steps = flight.steps();
        let every = every.max(1);
        let too_big = ReserveError { bytes: u64::MAX };
        let n = usize::try_from(steps / every + 1).map_err(|_| too_big)?;
        let bytes = n.checked_mul(Self::BYTES_PER_SAMPLE).ok_or(too_big)?;
        let failed = |_| ReserveError {
            bytes: bytes as u64,
        };
        let mut r = Self {
            every,
            params: flight.params,
            ..Self::default()
        };
        // `bytes` did not overflow, so neither does any `width * n` below.
        r.t.try_reserve_exact(n).map_err(failed)?;
        r.state.try_reserve_exact(12 * n).map_err(failed)?;
        r.reference.try_reserve_exact(12 * n).map_err(failed)?;
        r.control.try_reserve_exact(4 * n).map_err(failed)?;
        r.f_hat.try_reserve_exact(3 * n).map_err(failed)?;
        r.w_norm.try_reserve_exact(n).map_err(failed)?;
        r.attitude_command
            .try_reserve_exact(2 * n)
            .map_err(failed)?;
        r.eta_r_dd.try_reserve_exact(3 * n).map_err(failed)?;
        r.flags.try_reserve_exact(n).map_err(failed)?;
        r.noise.try_reserve_exact(6 * n).map_err(failed)?;
        r.rotor_commands.try_reserve_exact(4 * n).map_err(failed)?;
        r.rotor_speeds.try_reserve_exact(4 * n).map_err(failed)?;
        Ok(r)
    }

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Bytes kept per recorded sample.
    pub const BYTES_PER_SAMPLE: usize = 8 * (1 + 12 + 12 + 4 + 3 + 1 + 2 + 3 + 6 + 4 + 4) + 1;
}

/// The memory of a recorder could not be reserved: `bytes` were asked for (`u64::MAX`: more
/// than the address space).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReserveError {
    pub bytes: u64,
}

impl core::fmt::Display for ReserveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.bytes == u64::MAX {
            write!(f, "the recorded arrays would not fit in the address space")
        } else {
            write!(
                f,
                "could not reserve {:.2} GB for the recorded arrays",
                self.bytes as f64 / 1e9
            )
        }
    }
}

impl std::error::Error for ReserveError {}

impl Recorder for TrajectoryRecorder {
    fn record(&mut self, s: &Sample<'_>) {
        if !s.k.is_multiple_of(self.every) {
            return;
        }
        let d = s.diagnostics;
        self.t.push(s.t);
        self.state.extend_from_slice(s.state.as_slice());
        self.reference.extend_from_slice(&s.reference);
        self.control.extend_from_slice(&s.control);
        self.f_hat.extend_from_slice(d.f_hat.as_slice());
        self.w_norm.push(d.w_norm);
        self.attitude_command.extend_from_slice(&d.attitude_command);
        self.eta_r_dd.extend_from_slice(d.eta_r_dd.as_slice());
        self.flags.push(d.flags);
        self.noise.extend_from_slice(&s.noise);
        match &s.rotors {
            Some(r) => {
                self.rotor_commands.extend_from_slice(&r.commands);
                self.rotor_speeds.extend_from_slice(&r.speeds);
            }
            None => {
                let trig = EulerTrig::new(&attitude(s.state));
                let w = demanded_squared_speeds(Layout::Plus, &s.control, &trig, &self.params);
                let speeds = signed_speeds(&w);
                self.rotor_commands.extend_from_slice(&speeds);
                self.rotor_speeds.extend_from_slice(&speeds);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flight of `steps` control periods (not validated: only its length matters here).
    fn flight_of(steps: u64) -> Flight {
        Flight {
            rate_hz: 1000.0,
            duration: steps as f64 / 1000.0,
            ..Flight::paper_4_1()
        }
    }

    #[test]
    fn try_new_reserves_what_new_reserves() {
        let (a, b) = (
            TrajectoryRecorder::new(&flight_of(1000), 3),
            TrajectoryRecorder::try_new(&flight_of(1000), 3).unwrap(),
        );
        let caps = |r: &TrajectoryRecorder| {
            [
                r.t.capacity(),
                r.state.capacity(),
                r.reference.capacity(),
                r.control.capacity(),
                r.f_hat.capacity(),
                r.w_norm.capacity(),
                r.attitude_command.capacity(),
                r.eta_r_dd.capacity(),
                r.flags.capacity(),
                r.noise.capacity(),
                r.rotor_commands.capacity(),
                r.rotor_speeds.capacity(),
            ]
        };
        assert_eq!(caps(&a), caps(&b));
        assert_eq!(b.t.capacity(), 334);
    }

    #[test]
    fn an_impossible_reservation_is_an_error() {
        // 1e8 periods is the most a flight may have, but 2^62 samples would not fit anywhere.
        let e = TrajectoryRecorder::try_new(&flight_of(1 << 62), 1).unwrap_err();
        assert!(e.bytes >= 1 << 62 || e.bytes == u64::MAX, "{e:?}");
        assert!(!e.to_string().is_empty());
        // 2^50 samples: the arithmetic fits, the allocator refuses (8 PB for `t` alone is more
        // than a 47-bit address space), and the refusal comes back as a value.
        let n = (1u64 << 50) + 1;
        let e = TrajectoryRecorder::try_new(&flight_of(1 << 50), 1).unwrap_err();
        assert_eq!(e.bytes, n * TrajectoryRecorder::BYTES_PER_SAMPLE as u64);
        assert!(e.to_string().starts_with("could not reserve"));
    }
}
