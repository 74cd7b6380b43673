//! Episodes of a learning environment (the `quadctl.gym` environments, docs/gym.md): one
//! vehicle on the plant of a [`Flight`], flown by an outside policy that acts every
//! `decimation` control periods with a normalised action in `[-1, 1]^4`.
//!
//! The plant is the flight's ([`Flight::plant`]: rotors and motors, drag and wind, payload,
//! uncertainty), stepped by [`Plant::step`] once per control period with the flight's
//! disturbances and sensors, exactly as [`crate::closed_loop::fly`] steps it; the flight's
//! trajectory is the reference the observation and the reward measure against. An action is
//! held over its `decimation` periods and mapped ([`ActionMode`]) to:
//!
//! - `Wrench`: collective thrust `T = m g (1 + a0)` and body moments `M_b = a[1..4] * M_max`,
//!   `M_max = [d b W^2, d b W^2, 2 kappa W^2]` with `W` the top rotor speed;
//! - `Rotors`: rotor speed commands `w_min + (a + 1) / 2 (w_max - w_min)` (on the paper's ideal
//!   plant, `[T, tau]` of eq. 1 at those speeds);
//! - `Attitude`: thrust as above and the attitude set point `[a1 tilt, a2 tilt, psi_r + a3 pi]`
//!   of the paper's inner loop (`psi_r` the reference yaw), filtered by the command filter and
//!   tracked by the IntSMC attitude law (eqs. 27-32) every control period.
//!
//! On a vehicle with rotors, `[T, tau]` goes through the flight computer's saturation-aware
//! allocation ([`allocate`]: roll and pitch first, then thrust, yaw last) at the measured
//! attitude, and in the attitude mode the axes it cuts hold their integrals (anti-windup). Nothing
//! here allocates; every number comes from the inputs, so a reset with the same state and seed
//! replays an episode bit for bit.

use nalgebra::Vector3;

use crate::closed_loop::{check_envelope, Flight};
use crate::controller::{allocate, AttitudeLaw, AttitudeRef, CommandFilter, Gains, IntSmcAttitude};
use crate::disturbance::Disturbances;
use crate::dynamics::{attitude, EulerTrig, State};
use crate::error::{positive, CoreError};
use crate::math::{floor, sqrt};
use crate::mixer::mix;
use crate::noise::derive_seed;
use crate::plant::{Plant, PlantState, Sensors};
use crate::trajectory::{RefSample, Trajectory};

/// Length of an observation (see [`Episode::observe`]).
pub const OBSERVATION: usize = 19;

/// What the four components of an action command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// Collective thrust and body moments.
    Wrench,
    /// Rotor speed commands.
    Rotors,
    /// Thrust and the attitude set point of the IntSMC inner loop.
    Attitude,
}

impl ActionMode {
    /// `"wrench"`, `"rotors"` or `"attitude"`.
    pub const fn name(self) -> &'static str {
        match self {
            ActionMode::Wrench => "wrench",
            ActionMode::Rotors => "rotors",
            ActionMode::Attitude => "attitude",
        }
    }

    /// Every mode, in a stable order.
    pub const ALL: [ActionMode; 3] = [ActionMode::Wrench, ActionMode::Rotors, ActionMode::Attitude];

    /// The names of [`ALL`](Self::ALL), in order.
    pub const NAMES: [&'static str; 3] = {
        let mut out = [""; 3];
        let mut i = 0;
        while i < 3 {
            out[i] = Self::ALL[i].name();
            i += 1;
        }
        out
    };

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The mode called `name`, or an error (field `action`) listing the modes.
    pub fn named(name: &str) -> Result<Self, CoreError> {
        Self::from_name(name).ok_or(CoreError::UnknownName {
            field: "action",
            names: &Self::NAMES,
        })
    }
}

/// The weights of the reward of one policy step (see [`Episode::step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// Paid every step the vehicle is still flying.
    pub alive: f64,
    /// Per metre of position error.
    pub position: f64,
    /// Per m/s of velocity error.
    pub velocity: f64,
    /// Per radian of attitude error `|(phi, theta, psi - psi_r)|`.
    pub attitude: f64,
    /// Per rad/s of attitude-rate error.
    pub rate: f64,
    /// Per unit of `|a - a_hover|^2`.
    pub action: f64,
    /// The reward of the step that ends the episode by a crash (replaces the shaped reward).
    pub crash: f64,
}

impl RewardWeights {
    /// The names of the weights, in the order of [`to_array`](Self::to_array).
    pub const NAMES: [&'static str; 7] = [
        "alive", "position", "velocity", "attitude", "rate", "action", "crash",
    ];

    /// What [`EpisodeConfig::validate`] names for each weight.
    const FIELDS: [&'static str; 7] = [
        "reward.alive",
        "reward.position",
        "reward.velocity",
        "reward.attitude",
        "reward.rate",
        "reward.action",
        "reward.crash",
    ];

    /// The weights in the order of [`NAMES`](Self::NAMES).
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.alive,
            self.position,
            self.velocity,
            self.attitude,
            self.rate,
            self.action,
            self.crash,
        ]
    }

    /// Set the weight called `name` to `value`, or an error (field `reward`) listing the names.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), CoreError> {
        let weight = match name {
            "alive" => &mut self.alive,
            "position" => &mut self.position,
            "velocity" => &mut self.velocity,
            "attitude" => &mut self.attitude,
            "rate" => &mut self.rate,
            "action" => &mut self.action,
            "crash" => &mut self.crash,
            _ => {
                return Err(CoreError::UnknownName {
                    field: "reward",
                    names: &Self::NAMES,
                })
            }
        };
        *weight = value;
        Ok(())
    }
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            alive: 1.0,
            position: 1.0,
            velocity: 0.1,
            attitude: 0.1,
            rate: 0.01,
            action: 0.01,
            crash: -10.0,
        }
    }
}

/// Everything the episodes of one environment share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeConfig {
    /// The vehicle, its plant, the reference (trajectory), disturbances and sensors, the control
    /// rate and RK4 sub-steps. Its `initial_state` and `duration` are not used.
    pub flight: Flight,
    /// The gains of the inner loop of [`ActionMode::Attitude`].
    pub gains: Gains,
    pub mode: ActionMode,
    /// Control periods per policy step.
    pub decimation: u32,
    /// Policy steps after which an episode is truncated.
    pub max_steps: u64,
    /// Largest roll and pitch set point of [`ActionMode::Attitude`] (rad).
    pub max_tilt: f64,
    /// Position error (m) beyond which the episode terminates.
    pub max_position_error: f64,
    /// Roll or pitch (rad) beyond which the episode terminates.
    pub max_attitude: f64,
    pub reward: RewardWeights,
}

impl EpisodeConfig {
    pub fn validate(&self) -> Result<Self, CoreError> {
        self.flight.validate()?;
        self.gains.validate()?;
        if self.decimation == 0 {
            return Err(CoreError::Invalid {
                field: "decimation",
                reason: "must be at least 1 control period per policy step",
            });
        }
        if self.max_steps == 0 {
            return Err(CoreError::Invalid {
                field: "max_steps",
                reason: "must be at least 1",
            });
        }
        positive("max_tilt", self.max_tilt)?;
        if self.max_tilt >= 1.5 {
            return Err(CoreError::OutOfRange {
                field: "max_tilt",
                value: self.max_tilt,
                allowed: "in (0, 1.5) rad",
            });
        }
        positive("max_position_error", self.max_position_error)?;
        positive("max_attitude", self.max_attitude)?;
        for (field, v) in RewardWeights::FIELDS.iter().zip(self.reward.to_array()) {
            crate::error::finite(field, v)?;
        }
        Ok(*self)
    }

    /// Top rotor speed `W` (rad/s): the actuators', else the vehicle's `omega_max`.
    fn top_speed(&self) -> f64 {
        self.flight
            .plant
            .actuators
            .map(|a| a.omega_max)
            .unwrap_or(self.flight.params.omega_max)
    }

    /// The lowest rotor speed command (rad/s).
    fn bottom_speed(&self) -> f64 {
        self.flight
            .plant
            .actuators
            .map(|a| a.omega_min)
            .unwrap_or(0.0)
    }

    /// `M_max` of [`ActionMode::Wrench`]: `[d b W^2, d b W^2, 2 kappa W^2]` (N m).
    pub fn max_moments(&self) -> [f64; 3] {
        let p = &self.flight.params;
        let w2 = self.top_speed() * self.top_speed();
        [p.d * p.b * w2, p.d * p.b * w2, 2.0 * p.kappa * w2]
    }

    /// The action that holds a level hover of the vehicle as the controller knows it: zero
    /// except for [`ActionMode::Rotors`], where it is the hover speed on every rotor.
    pub fn hover_action(&self) -> [f64; 4] {
        match self.mode {
            ActionMode::Rotors => {
                let p = &self.flight.params;
                let hover = sqrt(p.m * p.g / (4.0 * p.b));
                let (lo, hi) = (self.bottom_speed(), self.top_speed());
                [2.0 * (hover - lo) / (hi - lo) - 1.0; 4]
            }
            _ => [0.0; 4],
        }
    }

    /// The period of one policy step (s).
    pub fn step_period(&self) -> f64 {
        self.decimation as f64 * self.flight.period()
    }
}

/// How one policy step ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub reward: f64,
    /// The vehicle left the flight envelope, the position error limit or the attitude limit.
    pub terminated: bool,
    /// `max_steps` policy steps were flown.
    pub truncated: bool,
}

/// One vehicle's episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    plant: Plant,
    disturbances: Disturbances,
    sensors: Sensors,
    x: PlantState,
    /// The state one control period ago (what a delayed sensor sees).
    previous: State,
    /// Control periods since the reset.
    k: u64,
    /// Policy steps since the reset.
    steps: u64,
    last_action: [f64; 4],
    inner: IntSmcAttitude,
    filters: [CommandFilter; 3],
    /// The torque axes the allocation cut in the last period: their integrals hold.
    hold: [bool; 3],
    terminated: bool,
    truncated: bool,
}

impl Episode {
    /// An episode of `cfg` (validated by the caller) at rest at the origin; call
    /// [`reset`](Self::reset) before the first step.
    pub fn new(cfg: &EpisodeConfig) -> Self {
        let g = &cfg.gains;
        let filter = CommandFilter::new(g.filter_wn, g.filter_zeta);
        Self {
            plant: cfg.flight.plant(),
            disturbances: cfg.flight.disturbances,
            sensors: cfg.flight.plant.sensors,
            x: cfg.flight.plant().initial(&State::zeros()),
            previous: State::zeros(),
            k: 0,
            steps: 0,
            last_action: cfg.hover_action(),
            inner: IntSmcAttitude::new(g),
            filters: [filter; 3],
            hold: [false; 3],
            terminated: false,
            truncated: false,
        }
    }

    /// Start a new episode from `s0`. `seed` seeds what is random in the flight (force noise,
    /// gusts, sensor noise) through [`derive_seed`], so episodes with the same `s0` and `seed`
    /// are identical.
    pub fn reset(&mut self, cfg: &EpisodeConfig, s0: &State, seed: u64) {
        let mut flight = cfg.flight;
        if let Some(n) = &mut flight.disturbances.noise {
            n.seed = derive_seed(seed, 1);
        }
        if let Some(w) = &mut flight.plant.air.wind {
            w.seed = derive_seed(seed, 2);
        }
        if let Some(n) = &mut flight.plant.sensors.noise {
            n.seed = derive_seed(seed, 3);
        }
        self.plant = flight.plant();
        self.disturbances = flight.disturbances;
        self.sensors = flight.plant.sensors;
        self.x = self.plant.initial(s0);
        self.previous = *s0;
        self.k = 0;
        self.steps = 0;
        self.last_action = cfg.hover_action();
        self.inner.reset();
        for f in &mut self.filters {
            f.reset();
        }
        self.hold = [false; 3];
        self.terminated = false;
        self.truncated = false;
    }

    /// The true state of the vehicle.
    pub fn state(&self) -> &State {
        &self.x.body
    }

    /// The rotor speeds (rad/s; zero on the ideal plant).
    pub fn rotor_speeds(&self) -> [f64; 4] {
        self.x.rotor_speeds
    }

    /// Time since the reset (s).
    pub fn time(&self, cfg: &EpisodeConfig) -> f64 {
        self.k as f64 * cfg.flight.period()
    }

    /// Whether the episode has ended (terminated or truncated) and waits for a reset.
    pub fn is_over(&self) -> bool {
        self.terminated || self.truncated
    }

    /// The last step's end: `(terminated, truncated)`.
    pub fn ended(&self) -> (bool, bool) {
        (self.terminated, self.truncated)
    }

    /// What the controller sees at the current period.
    fn measured(&self) -> State {
        if self.sensors.is_perfect() {
            self.x.body
        } else {
            self.sensors.measure(self.k, &self.x.body, &self.previous)
        }
    }

    /// `[T, tau]` and the rotor commands of `action` (in `[-1, 1]^4`) at this period.
    fn command(
        &mut self,
        cfg: &EpisodeConfig,
        action: &[f64; 4],
        seen: &State,
        psi_r: f64,
    ) -> ([f64; 4], [f64; 4]) {
        let p = &cfg.flight.params;
        let h = cfg.flight.period();
        let trig = EulerTrig::new(&attitude(seen));
        let thrust = p.m * p.g * (1.0 + action[0]);
        let u = match cfg.mode {
            ActionMode::Wrench => {
                let m = cfg.max_moments();
                let m_b = Vector3::new(action[1] * m[0], action[2] * m[1], action[3] * m[2]);
                let tau = trig.body_moment_to_tau(&m_b);
                [thrust, tau[0], tau[1], tau[2]]
            }
            ActionMode::Rotors => {
                let (lo, hi) = (cfg.bottom_speed(), cfg.top_speed());
                let speeds = action.map(|a| lo + 0.5 * (a + 1.0) * (hi - lo));
                return match &cfg.flight.plant.actuators {
                    Some(_) => ([0.0; 4], speeds),
                    None => (mix(&speeds.map(|w| w * w), p), speeds),
                };
            }
            ActionMode::Attitude => {
                let set = [
                    action[1] * cfg.max_tilt,
                    action[2] * cfg.max_tilt,
                    psi_r + action[3] * core::f64::consts::PI,
                ];
                let [phi, theta, psi] = [0, 1, 2].map(|i| self.filters[i].update(set[i], h));
                let att = AttitudeRef {
                    eta: Vector3::new(phi[0], theta[0], psi[0]),
                    eta_d: Vector3::new(phi[1], theta[1], psi[1]),
                    eta_dd: Vector3::new(phi[2], theta[2], psi[2]),
                };
                let tau = self.inner.torque(&att, seen, &trig, p, h, &self.hold);
                [thrust, tau[0], tau[1], tau[2]]
            }
        };
        match &cfg.flight.plant.actuators {
            Some(a) => {
                let out = allocate(a, p, &u, &trig);
                self.hold = out.saturated_axes;
                (out.control, out.rotor_commands)
            }
            None => (u, [0.0; 4]),
        }
    }

    /// One policy step: `action` (clipped to `[-1, 1]`) held over `decimation` control periods.
    ///
    /// The reward, on the state at the end of the step, is
    /// `alive - w_pos |e_xi| - w_vel |e_xi_d| - w_att |(phi, theta, psi_r - psi)| - w_rate
    /// |(phid, thetad, psid_r - psid)| - w_act |a - a_hover|^2`; a step that leaves the flight
    /// envelope (`closed_loop::ENVELOPE`), the position error limit or the roll/pitch limit
    /// terminates the episode with the reward `reward.crash` instead. A step on an episode that
    /// is over does nothing and returns reward 0 with its end flags.
    pub fn step(&mut self, cfg: &EpisodeConfig, action: &[f64; 4]) -> StepOutcome {
        if self.is_over() {
            return StepOutcome {
                reward: 0.0,
                terminated: self.terminated,
                truncated: self.truncated,
            };
        }
        let a = action.map(|v| v.clamp(-1.0, 1.0));
        let h = cfg.flight.period();
        let mut crashed = false;
        for _ in 0..cfg.decimation {
            let t = self.k as f64 * h;
            let seen = self.measured();
            let psi_r = match cfg.mode {
                ActionMode::Attitude => cfg.flight.trajectory.sample(t).psi[0],
                _ => 0.0,
            };
            let (u, commands) = self.command(cfg, &a, &seen, psi_r);
            if let Some(act) = &cfg.flight.plant.actuators {
                if act.motor_tau == 0.0 || self.k == 0 {
                    self.x.rotor_speeds = commands;
                }
            }
            let noise = self.disturbances.noise_at(self.k);
            let (force, torque) = self.disturbances.at(t, &noise);
            self.previous = self.x.body;
            self.x = self
                .plant
                .step(&self.x, self.k, &u, &commands, force, torque);
            self.k += 1;
            if check_envelope(&self.x.body).is_some() {
                crashed = true;
                break;
            }
        }
        self.steps += 1;
        self.last_action = a;
        let e = self.errors(cfg);
        let pos = norm3(e[0], e[1], e[2]);
        let s = &self.x.body;
        // Written so that a NaN error or angle counts as outside the limits.
        let inside = pos <= cfg.max_position_error
            && s[3].abs() <= cfg.max_attitude
            && s[4].abs() <= cfg.max_attitude;
        crashed = crashed || !inside;
        self.terminated = crashed;
        self.truncated = !crashed && self.steps >= cfg.max_steps;
        let reward = if crashed {
            cfg.reward.crash
        } else {
            let w = &cfg.reward;
            let hover = cfg.hover_action();
            let effort: f64 = (0..4).map(|i| (a[i] - hover[i]) * (a[i] - hover[i])).sum();
            w.alive
                - w.position * pos
                - w.velocity * norm3(e[6], e[7], e[8])
                - w.attitude * norm3(e[3], e[4], e[5])
                - w.rate * norm3(e[9], e[10], e[11])
                - w.action * effort
        };
        StepOutcome {
            reward,
            terminated: self.terminated,
            truncated: self.truncated,
        }
    }

    /// The tracking error `reference - state` of the true state, in the state's layout, with
    /// the reference `[xi_r, (0, 0, psi_r), xi_r_d, (0, 0, psi_r_d)]` at the current time and
    /// the yaw error wrapped into `[-pi, pi)`.
    fn errors(&self, cfg: &EpisodeConfig) -> [f64; 12] {
        error_of(&self.x.body, &cfg.flight.trajectory.sample(self.time(cfg)))
    }

    /// The observation, into `out`:
    ///
    /// | index | what |
    /// |---|---|
    /// | 0-2 | position error `xi_r - xi` (m) |
    /// | 3-5 | attitude error `(0, 0, psi_r) - eta`, yaw wrapped into `[-pi, pi)` (rad) |
    /// | 6-8 | velocity error `xi_r_d - xi_d` (m/s) |
    /// | 9-11 | attitude-rate error `(0, 0, psi_r_d) - eta_d` (rad/s) |
    /// | 12-14 | the reference acceleration `xi_r_dd` (m/s^2) |
    /// | 15-18 | the last action (the hover action after a reset) |
    ///
    /// from the state the sensors give (noise, delay) at the current period; each entry is
    /// clipped to `[-bound, bound]` of [`observation_bounds`] (a non-finite one to the bound).
    pub fn observe(&self, cfg: &EpisodeConfig, out: &mut [f64; OBSERVATION]) {
        let r = cfg.flight.trajectory.sample(self.time(cfg));
        let e = error_of(&self.measured(), &r);
        out[..12].copy_from_slice(&e);
        out[12] = r.acc[0];
        out[13] = r.acc[1];
        out[14] = r.acc[2];
        out[15..].copy_from_slice(&self.last_action);
        let bounds = observation_bounds();
        for (v, b) in out.iter_mut().zip(bounds.iter()) {
            *v = if v.is_nan() { *b } else { v.clamp(-*b, *b) };
        }
    }
}

/// The bound on `|observation[i]|`: twice the flight envelope on the errors, 1000 m/s^2 on the
/// reference acceleration, 1 on the action.
pub fn observation_bounds() -> [f64; OBSERVATION] {
    let pi = core::f64::consts::PI;
    [
        2000.0, 2000.0, 2000.0, 3.0, 3.0, pi, 200.0, 200.0, 200.0, 1000.0, 1000.0, 1000.0, 1000.0,
        1000.0, 1000.0, 1.0, 1.0, 1.0, 1.0,
    ]
}

/// `reference - state` with the reference `[xi_r, (0, 0, psi_r), xi_r_d, (0, 0, psi_r_d)]`.
fn error_of(s: &State, r: &RefSample) -> [f64; 12] {
    [
        r.pos[0] - s[0],
        r.pos[1] - s[1],
        r.pos[2] - s[2],
        -s[3],
        -s[4],
        wrap_angle(r.psi[0] - s[5]),
        r.vel[0] - s[6],
        r.vel[1] - s[7],
        r.vel[2] - s[8],
        -s[9],
        -s[10],
        r.psi[1] - s[11],
    ]
}

/// `x` wrapped into `[-pi, pi)`.
pub fn wrap_angle(x: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    x - two_pi * floor(x / two_pi + 0.5)
}

fn norm3(a: f64, b: f64, c: f64) -> f64 {
    sqrt(a * a + b * b + c * c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantConfig;
    use crate::trajectory::{AnyTrajectory, Axis, Harmonic};
    use crate::vehicle;

    /// Hover at `(0, 0, 1)` on `vehicle` at 500 Hz, policy at 100 Hz, 5 s.
    fn hover(vehicle: &str, mode: ActionMode) -> EpisodeConfig {
        let v = vehicle::preset(vehicle).unwrap();
        let point = Harmonic {
            omega: 1.0,
            x: Axis::default(),
            y: Axis::default(),
            z: Axis::new(1.0, 0.0, 0.0, 0.0),
            psi: Axis::default(),
        };
        EpisodeConfig {
            flight: Flight {
                params: v.params,
                trajectory: AnyTrajectory::Harmonic(point),
                initial_state: State::zeros(),
                disturbances: Disturbances::default(),
                uncertainty: false,
                rate_hz: 500.0,
                substeps: 1,
                duration: 5.0,
                plant: PlantConfig {
                    actuators: v.actuators,
                    ..PlantConfig::default()
                },
            },
            gains: Gains::default(),
            mode,
            decimation: 5,
            max_steps: 500,
            max_tilt: 0.5,
            max_position_error: 2.0,
            max_attitude: 1.2,
            reward: RewardWeights::default(),
        }
    }

    fn at_rest(z: f64) -> State {
        let mut s = State::zeros();
        s[2] = z;
        s
    }

    #[test]
    fn the_hover_action_holds_a_hover_in_every_mode_on_every_vehicle() {
        for name in ["paper", "crazyflie", "hummingbird", "x500"] {
            for mode in [ActionMode::Wrench, ActionMode::Rotors, ActionMode::Attitude] {
                let cfg = hover(name, mode).validate().unwrap();
                let mut ep = Episode::new(&cfg);
                ep.reset(&cfg, &at_rest(1.0), 7);
                let a = cfg.hover_action();
                let mut total = 0.0;
                for _ in 0..100 {
                    let out = ep.step(&cfg, &a);
                    assert!(!out.terminated && !out.truncated, "{name} {mode:?}");
                    total += out.reward;
                }
                // One second at hover: the vehicle stays put and earns the alive bonus.
                let drift = (ep.state() - at_rest(1.0)).norm();
                assert!(drift < 1e-6, "{name} {mode:?}: drift {drift}");
                assert!((total - 100.0).abs() < 1e-4, "{name} {mode:?}: {total}");
                assert!((ep.time(&cfg) - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn full_thrust_climbs_and_a_roll_moment_rolls_the_right_way() {
        let cfg = hover("hummingbird", ActionMode::Wrench).validate().unwrap();
        let mut ep = Episode::new(&cfg);
        ep.reset(&cfg, &at_rest(1.0), 0);
        ep.step(&cfg, &[0.5, 0.0, 0.0, 0.0]);
        // T = 1.5 m g, level: 0.5 g up for 10 ms (the rotors start at their first command).
        let zd = ep.state()[8];
        assert!((zd - 0.5 * 9.81 * 0.01).abs() < 1e-9, "{zd}");
        ep.reset(&cfg, &at_rest(1.0), 0);
        ep.step(&cfg, &[0.0, 0.2, 0.0, 0.0]);
        let s = ep.state();
        assert!(s[9] > 1.0 && s[10].abs() < 1e-3 * s[9], "{s}");
        // Rotor speeds stay within the limits whatever the action.
        ep.step(&cfg, &[1.0, 1.0, -1.0, 1.0]);
        assert!(ep.rotor_speeds().iter().all(|w| (0.0..=1500.0).contains(w)));
    }

    #[test]
    fn the_attitude_mode_tracks_its_set_point_with_the_intsmc_law() {
        let cfg = hover("paper", ActionMode::Attitude).validate().unwrap();
        let mut ep = Episode::new(&cfg);
        ep.reset(&cfg, &at_rest(1.0), 0);
        let a = [0.0, 0.2, -0.1, 0.0]; // phi_r = 0.1 rad, theta_r = -0.05 rad
        for _ in 0..50 {
            ep.step(&cfg, &a);
        }
        let s = ep.state();
        assert!(
            (s[3] - 0.1).abs() < 2e-3 && (s[4] + 0.05).abs() < 2e-3,
            "{s}"
        );
        // Tilted right (phi > 0) with thrust m g: the vehicle accelerates towards -y.
        assert!(s[7] < 0.0);
    }

    #[test]
    fn observations_and_limits() {
        let cfg = hover("crazyflie", ActionMode::Wrench).validate().unwrap();
        let mut ep = Episode::new(&cfg);
        let mut s0 = at_rest(0.7);
        s0[5] = 3.0; // psi; the yaw error wraps
        ep.reset(&cfg, &s0, 0);
        let mut obs = [0.0; OBSERVATION];
        ep.observe(&cfg, &mut obs);
        assert!((obs[2] - 0.3).abs() < 1e-12 && (obs[5] + 3.0).abs() < 1e-12);
        assert_eq!(&obs[15..], &[0.0; 4]);
        // Far from the reference: the first step terminates with the crash reward.
        ep.reset(&cfg, &at_rest(3.5), 0);
        let out = ep.step(&cfg, &[0.0; 4]);
        assert!(out.terminated && !out.truncated && out.reward == -10.0);
        assert!(ep.step(&cfg, &[0.0; 4]).reward == 0.0);
        // Truncated after max_steps.
        let short = EpisodeConfig {
            max_steps: 3,
            ..cfg
        };
        ep.reset(&short, &at_rest(1.0), 0);
        let ends: Vec<bool> = (0..3)
            .map(|_| ep.step(&short, &[0.0; 4]).truncated)
            .collect();
        assert_eq!(ends, [false, false, true]);
        assert_eq!(
            wrap_angle(3.0 * core::f64::consts::PI),
            -core::f64::consts::PI
        );
    }

    #[test]
    fn the_same_reset_replays_a_noisy_windy_episode_bit_for_bit() {
        let mut cfg = hover("hummingbird", ActionMode::Attitude);
        cfg.flight.plant.air.drag = [0.3; 3];
        cfg.flight.plant.air.wind = Some(crate::plant::Wind {
            mean: [1.0, 0.0, 0.0],
            gust_sd: [0.5; 3],
            gust_time: 1.0,
            seed: 0,
        });
        cfg.flight.plant.sensors.noise = Some(crate::plant::SensorNoise {
            sd: [0.01; 12],
            seed: 0,
        });
        let cfg = cfg.validate().unwrap();
        let run = |seed: u64| {
            let mut ep = Episode::new(&cfg);
            ep.reset(&cfg, &at_rest(1.0), seed);
            let mut obs = [0.0; OBSERVATION];
            for i in 0..40 {
                ep.step(&cfg, &[0.01 * i as f64, 0.1, -0.1, 0.0]);
            }
            ep.observe(&cfg, &mut obs);
            (*ep.state(), obs)
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5).0, run(6).0);
    }

    #[test]
    fn configurations_are_checked() {
        let cfg = hover("paper", ActionMode::Wrench);
        let bad = EpisodeConfig {
            decimation: 0,
            ..cfg
        };
        assert_eq!(bad.validate().unwrap_err().field(), "decimation");
        let bad = EpisodeConfig {
            max_tilt: 1.6,
            ..cfg
        };
        assert_eq!(bad.validate().unwrap_err().field(), "max_tilt");
        let mut bad = cfg;
        bad.reward.alive = f64::NAN;
        assert_eq!(bad.validate().unwrap_err().field(), "reward.alive");
        assert_eq!(ActionMode::from_name("rotors"), Some(ActionMode::Rotors));
        assert_eq!(ActionMode::from_name("pid"), None);
        assert_eq!(ActionMode::NAMES, ["wrench", "rotors", "attitude"]);
        let e = ActionMode::named("pid").unwrap_err();
        assert_eq!(e.field(), "action");
        assert_eq!(
            e.to_string(),
            "action must be one of wrench, rotors, attitude"
        );
    }

    #[test]
    fn reward_weights_are_set_by_name() {
        let mut w = RewardWeights::default();
        for (i, name) in RewardWeights::NAMES.iter().enumerate() {
            w.set(name, 100.0 + i as f64).unwrap();
            assert_eq!(w.to_array()[i], 100.0 + i as f64, "{name}");
            assert_eq!(RewardWeights::FIELDS[i], format!("reward.{name}"));
        }
        let e = w.set("speed", 1.0).unwrap_err();
        assert_eq!(e.field(), "reward");
        assert_eq!(
            e.to_string(),
            "reward must be one of alive, position, velocity, attitude, rate, action, crash"
        );
    }
}
