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
