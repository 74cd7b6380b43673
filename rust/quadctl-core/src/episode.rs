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
//!
//! A flight whose sensors carry a suite ([`crate::plant::SensorSuite`]: an IMU, a position
//! sensor, an onboard estimator) has an [`Onboard`] part besides, stepped exactly as the closed
//! loop steps it: each control period `k >= 1`, once the state of `k` is in, the IMU sample of
//! the period just ended goes to the estimator, then the fix delivered at `k`; with an
//! estimator the actions are carried out on its estimate (the attitude of the allocation and of
//! the attitude mode's inner loop), as [`crate::closed_loop::fly`] flies a controller on it.
//! What the policy observes is [`ObservationMode`]'s: the state the sensors give, the
//! estimate, or the raw readings.

use nalgebra::Vector3;

use crate::closed_loop::{check_envelope, Flight};
use crate::controller::{allocate, AttitudeLaw, AttitudeRef, CommandFilter, Gains, IntSmcAttitude};
use crate::disturbance::Disturbances;
use crate::dynamics::{attitude, EulerTrig, State};
use crate::error::{positive, CoreError};
use crate::estimator::Estimator;
use crate::math::{floor, sqrt};
use crate::mixer::mix;
use crate::noise::derive_seed;
use crate::plant::{OnboardSensors, Plant, PlantState, PositionSample, Readings, Sensors};
use crate::trajectory::{RefSample, Trajectory};

/// Length of an observation of the state or of the estimate (see [`Episode::observe`]).
pub const OBSERVATION: usize = 19;

/// Length of an observation of the raw sensor readings (see [`Episode::observe`]).
pub const SENSOR_OBSERVATION: usize = 32;

/// What the policy observes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationMode {
    /// The tracking error of the state the flight's sensors give (`Sensors`: the true state,
    /// with noise and delay if the flight has them), the reference acceleration, the last
    /// action.
    State,
    /// The same, of the onboard estimator's estimate (the flight's suite must carry one).
    Estimate,
    /// The raw readings of the onboard IMU and position sensor, the reference, the last action
    /// (the flight's suite must carry both sensors).
    Sensors,
}

impl ObservationMode {
    /// `"state"`, `"estimate"` or `"sensors"`.
    pub const fn name(self) -> &'static str {
        match self {
            ObservationMode::State => "state",
            ObservationMode::Estimate => "estimate",
            ObservationMode::Sensors => "sensors",
        }
    }

    /// Every mode, in a stable order.
    pub const ALL: [ObservationMode; 3] = [
        ObservationMode::State,
        ObservationMode::Estimate,
        ObservationMode::Sensors,
    ];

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

    /// The mode called `name`, or an error (field `observe`) listing the modes.
    pub fn named(name: &str) -> Result<Self, CoreError> {
        Self::from_name(name).ok_or(CoreError::UnknownName {
            field: "observe",
            names: &Self::NAMES,
        })
    }

    /// The length of an observation.
    pub const fn size(self) -> usize {
        match self {
            ObservationMode::Sensors => SENSOR_OBSERVATION,
            _ => OBSERVATION,
        }
    }

    /// The upper bounds of the observation's components (the observation is clipped to them).
    pub fn high(self) -> &'static [f64] {
        match self {
            ObservationMode::Sensors => &SENSOR_HIGH,
            _ => &STATE_HIGH,
        }
    }

    /// The lower bounds: `-high` but for a fix's age and the new-fix flag, which are `>= 0`.
    pub fn low(self) -> &'static [f64] {
        match self {
            ObservationMode::Sensors => &SENSOR_LOW,
            _ => &STATE_LOW,
        }
    }
}

/// The bounds of the state observation: twice the flight envelope on the errors, 1000 m/s^2
/// on the reference acceleration, 1 on the action.
const STATE_HIGH: [f64; OBSERVATION] = {
    let pi = core::f64::consts::PI;
    [
        2000.0, 2000.0, 2000.0, 3.0, 3.0, pi, 200.0, 200.0, 200.0, 1000.0, 1000.0, 1000.0, 1000.0,
        1000.0, 1000.0, 1.0, 1.0, 1.0, 1.0,
    ]
};

const STATE_LOW: [f64; OBSERVATION] = negated(STATE_HIGH);

/// The oldest a position fix is shown (s); before the first fix of an episode its age is this.
pub const MAX_FIX_AGE: f64 = 1000.0;

/// The bounds of the sensor observation ([`Episode::observe`]): the gyroscope 2000 rad/s
/// (body rates within the envelope's 500 rad/s Euler rates stay below 1000), the
/// accelerometer 1000 m/s^2, the fix's position, velocity and attitude twice the envelope
/// (yaw unwrapped: 200 rad), its age [`MAX_FIX_AGE`], the flag 1; the reference's position and
/// velocity twice the envelope, its acceleration 1000 m/s^2, its yaw 1000 rad and yaw rate
/// 1000 rad/s; the action 1.
const SENSOR_HIGH: [f64; SENSOR_OBSERVATION] = [
    2000.0,
    2000.0,
    2000.0,
    1000.0,
    1000.0,
    1000.0,
    2000.0,
    2000.0,
    2000.0,
    200.0,
    200.0,
    200.0,
    3.0,
    3.0,
    200.0,
    MAX_FIX_AGE,
    1.0,
    2000.0,
    2000.0,
    2000.0,
    200.0,
    200.0,
    200.0,
    1000.0,
    1000.0,
    1000.0,
    1000.0,
    1000.0,
    1.0,
    1.0,
    1.0,
    1.0,
];

const SENSOR_LOW: [f64; SENSOR_OBSERVATION] = {
    let mut low = negated(SENSOR_HIGH);
    low[15] = 0.0;
    low[16] = 0.0;
    low
};

const fn negated<const N: usize>(v: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    let mut i = 0;
    while i < N {
        out[i] = -v[i];
        i += 1;
    }
    out
}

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
    /// What the policy observes.
    pub observe: ObservationMode,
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
        let suite = self.flight.plant.sensors.suite;
        match self.observe {
            ObservationMode::State => {}
            ObservationMode::Estimate if suite.is_none_or(|s| s.estimator.is_none()) => {
                return Err(CoreError::Refused {
                    field: "observe",
                    why: "\"estimate\" needs an onboard estimator: a scenario whose sensor suite \
                             carries one (Scenario.sensor_suite.estimator, [sensors.estimator])",
                })
            }
            ObservationMode::Sensors
                if !suite.is_some_and(|s| s.imu.is_some() && s.position.is_some()) =>
            {
                return Err(CoreError::Refused {
                    field: "observe",
                    why: "\"sensors\" needs an IMU and a position sensor: a scenario whose \
                             sensor suite carries both (Scenario.sensor_suite.imu and .position, \
                             [sensors.imu] and [sensors.position_sensor])",
                })
            }
            _ => {}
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

/// The onboard part of an episode whose flight carries a sensor suite: the sensors in flight,
/// the estimator if the suite has one, and what the sensor observation shows. Kept apart from
/// [`Episode`] (it holds the estimator's IMU history, some 16 kB) so that an episode without a
/// suite stays small; [`Onboard::new`] makes it for the flights that need it, and the episode's
/// [`reset`](Episode::reset), [`step`](Episode::step) and [`observe`](Episode::observe) take it.
#[derive(Debug, Clone, PartialEq)]
pub struct Onboard {
    sensors: OnboardSensors,
    estimator: Option<Estimator>,
    /// What the sensors gave at the current period.
    readings: Readings,
    /// The estimator's state at the current period (what the actions are carried out on).
    estimate: State,
    /// The latest fix delivered since the reset and the period it was delivered at.
    fix: Option<(PositionSample, u64)>,
    /// Whether a fix was delivered during the last policy step (at the reset: at period 0).
    new_fix: bool,
}

impl Onboard {
    /// The onboard part of `cfg`'s episodes (validated), `None` for a flight without a sensor
    /// suite. [`Episode::reset`] starts it.
    pub fn new(cfg: &EpisodeConfig) -> Option<Self> {
        let suite = cfg.flight.plant.sensors.suite?;
        let g = cfg.flight.plant().params.g;
        Some(Self {
            sensors: OnboardSensors::new(&suite, cfg.flight.rate_hz, g),
            estimator: None,
            readings: Readings::default(),
            estimate: State::zeros(),
            fix: None,
            new_fix: false,
        })
    }

    /// The estimator's 12-state now, if the suite carries one.
    pub fn estimate(&self) -> Option<&State> {
        self.estimator.as_ref().map(|_| &self.estimate)
    }

    /// What the sensors gave at the current period.
    pub fn readings(&self) -> &Readings {
        &self.readings
    }

    /// Period `k`'s readings from the true state `now` and that of `k - 1`, then, as the closed
    /// loop's `InFlight::read_onboard` does, the IMU sample of the period just ended to the
    /// estimator and the fix delivered now; a sample the estimator refuses (non-finite) is
    /// skipped. Out of line, so that the control period of an episode without a suite has
    /// only the test.
    #[inline(never)]
    fn read(&mut self, k: u64, now: &State, previous: &State) {
        self.readings = self.sensors.step(k, now, previous);
        if let Some(fix) = &self.readings.position {
            self.fix = Some((*fix, k));
            self.new_fix = true;
        }
        if let Some(est) = &mut self.estimator {
            if let Some(imu) = &self.readings.imu {
                let _ = est.predict(imu);
            }
            if let Some(fix) = &self.readings.position {
                let _ = est.correct(fix);
            }
            self.estimate = est.state();
        }
    }

    /// The sensor observation at period `k` (control period `h`) against the reference `r`,
    /// into `out` ([`SENSOR_OBSERVATION`] values, before clipping).
    #[inline(never)]
    fn sensor_observation(
        &self,
        k: u64,
        h: f64,
        r: &RefSample,
        action: &[f64; 4],
        out: &mut [f64],
    ) {
        let imu = self.readings.imu.unwrap_or_default();
        out[0..3].copy_from_slice(&imu.gyro);
        out[3..6].copy_from_slice(&imu.accel);
        match &self.fix {
            Some((fix, at)) => {
                out[6..9].copy_from_slice(&fix.position);
                out[9..12].copy_from_slice(&fix.velocity.unwrap_or([0.0; 3]));
                out[12..15].copy_from_slice(&fix.attitude.unwrap_or([0.0; 3]));
                out[15] = fix.age + (k - at) as f64 * h;
            }
            None => {
                out[6..15].fill(0.0);
                out[15] = MAX_FIX_AGE;
            }
        }
        out[16] = if self.new_fix { 1.0 } else { 0.0 };
        for i in 0..3 {
            out[17 + i] = r.pos[i];
            out[20 + i] = r.vel[i];
            out[23 + i] = r.acc[i];
        }
        out[26] = r.psi[0];
        out[27] = r.psi[1];
        out[28..32].copy_from_slice(action);
    }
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
    /// gusts, sensor noise; the onboard IMU and position sensor) through [`derive_seed`]
    /// (streams 1, 2, 3; 4, 5), so episodes with the same `s0` and `seed` are identical.
    /// `onboard` is the episode's [`Onboard`] part (`Onboard::new(cfg)`), which a flight with a
    /// sensor suite must have: its sensors start anew and its estimator at `s0` (offset by the
    /// estimator's `initial_error`), and it reads period 0.
    pub fn reset(
        &mut self,
        cfg: &EpisodeConfig,
        onboard: Option<&mut Onboard>,
        s0: &State,
        seed: u64,
    ) {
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
        if let (Some(o), Some(suite)) = (onboard, &mut flight.plant.sensors.suite) {
            if let Some(imu) = &mut suite.imu {
                imu.seed = derive_seed(seed, 4);
            }
            if let Some(p) = &mut suite.position {
                p.seed = derive_seed(seed, 5);
            }
            let g = self.plant.params.g;
            o.sensors = OnboardSensors::new(suite, flight.rate_hz, g);
            // Validated with the flight (`SensorSuite::validate`), as the closed loop takes it.
            o.estimator = suite.estimator.and_then(|e| {
                let config = e.config(suite, flight.rate_hz, g).ok()?;
                e.start(&config, s0).ok()
            });
            o.fix = None;
            o.new_fix = false;
            o.estimate = *s0;
            o.read(0, s0, s0);
        }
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
    ///
    /// `onboard` (the episode's [`Onboard`], for a flight with a sensor suite) is read every
    /// control period once the new state is in, and with an estimator the action is carried out
    /// on its estimate.
    pub fn step(
        &mut self,
        cfg: &EpisodeConfig,
        mut onboard: Option<&mut Onboard>,
        action: &[f64; 4],
    ) -> StepOutcome {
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
        if let Some(o) = onboard.as_deref_mut() {
            o.new_fix = false;
        }
        for _ in 0..cfg.decimation {
            let t = self.k as f64 * h;
            let seen = match onboard.as_deref() {
                Some(Onboard {
                    estimator: Some(_),
                    estimate,
                    ..
                }) => *estimate,
                _ => self.measured(),
            };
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
            if let Some(o) = onboard.as_deref_mut() {
                o.read(self.k, &self.x.body, &self.previous);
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

    /// The position error `|xi_r - xi|` of the true state now (m).
    pub fn position_error(&self, cfg: &EpisodeConfig) -> f64 {
        let e = self.errors(cfg);
        norm3(e[0], e[1], e[2])
    }

    /// The observation of `cfg.observe` at the current period, into `out` (`cfg.observe.size()`
    /// values); `onboard` is the episode's [`Onboard`] part (needed by the estimate and the
    /// sensors). [`ObservationMode::State`] and [`ObservationMode::Estimate`]:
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
    /// with `xi`, `eta` the state the sensors give (noise, delay) at the current period, or the
    /// onboard estimator's estimate. [`ObservationMode::Sensors`]:
    ///
    /// | index | what |
    /// |---|---|
    /// | 0-2 | gyroscope of the IMU sample of the control period just ended (rad/s, body frame; 0 after a reset) |
    /// | 3-5 | accelerometer of that sample, the specific force (m/s^2, body frame; 0 after a reset) |
    /// | 6-8 | the latest position fix delivered: position (m, world frame; 0 before the first) |
    /// | 9-11 | its velocity (m/s; a GPS-class fix, else 0) |
    /// | 12-14 | its ZYX Euler attitude (rad; a mocap fix with attitude, else 0) |
    /// | 15 | its age now: how long ago it was taken (its latency plus the time since it was delivered; [`MAX_FIX_AGE`] before the first) |
    /// | 16 | 1 if a fix was delivered during the last policy step (at the reset: at period 0), else 0 |
    /// | 17-19, 20-22, 23-25 | the reference `xi_r`, `xi_r_d`, `xi_r_dd` now |
    /// | 26, 27 | the reference yaw `psi_r` and its rate `psi_r_d` |
    /// | 28-31 | the last action |
    ///
    /// Each entry is clipped to `[low, high]` of [`ObservationMode::low`] and
    /// [`ObservationMode::high`] (a NaN to the upper bound).
    pub fn observe(&self, cfg: &EpisodeConfig, onboard: Option<&Onboard>, out: &mut [f64]) {
        let r = cfg.flight.trajectory.sample(self.time(cfg));
        match (cfg.observe, onboard) {
            (ObservationMode::Sensors, Some(o)) => {
                o.sensor_observation(self.k, cfg.flight.period(), &r, &self.last_action, out)
            }
            (mode, o) => {
                let seen = match (mode, o.and_then(Onboard::estimate)) {
                    (ObservationMode::Estimate, Some(estimate)) => *estimate,
                    _ => self.measured(),
                };
                let e = error_of(&seen, &r);
                out[..12].copy_from_slice(&e);
                out[12] = r.acc[0];
                out[13] = r.acc[1];
                out[14] = r.acc[2];
                out[15..OBSERVATION].copy_from_slice(&self.last_action);
            }
        }
        let (low, high) = (cfg.observe.low(), cfg.observe.high());
        for ((v, lo), hi) in out.iter_mut().zip(low).zip(high) {
            *v = if v.is_nan() { *hi } else { v.clamp(*lo, *hi) };
        }
    }
}

/// The bound on `|observation[i]|` of the state observation: twice the flight envelope on the
/// errors, 1000 m/s^2 on the reference acceleration, 1 on the action.
pub fn observation_bounds() -> [f64; OBSERVATION] {
    STATE_HIGH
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
            observe: ObservationMode::State,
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
                ep.reset(&cfg, None, &at_rest(1.0), 7);
                let a = cfg.hover_action();
                let mut total = 0.0;
                for _ in 0..100 {
                    let out = ep.step(&cfg, None, &a);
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
        ep.reset(&cfg, None, &at_rest(1.0), 0);
        ep.step(&cfg, None, &[0.5, 0.0, 0.0, 0.0]);
        // T = 1.5 m g, level: 0.5 g up for 10 ms (the rotors start at their first command).
        let zd = ep.state()[8];
        assert!((zd - 0.5 * 9.81 * 0.01).abs() < 1e-9, "{zd}");
        ep.reset(&cfg, None, &at_rest(1.0), 0);
        ep.step(&cfg, None, &[0.0, 0.2, 0.0, 0.0]);
        let s = ep.state();
        assert!(s[9] > 1.0 && s[10].abs() < 1e-3 * s[9], "{s}");
        // Rotor speeds stay within the limits whatever the action.
        ep.step(&cfg, None, &[1.0, 1.0, -1.0, 1.0]);
        assert!(ep.rotor_speeds().iter().all(|w| (0.0..=1500.0).contains(w)));
    }

    #[test]
    fn the_attitude_mode_tracks_its_set_point_with_the_intsmc_law() {
        let cfg = hover("paper", ActionMode::Attitude).validate().unwrap();
        let mut ep = Episode::new(&cfg);
        ep.reset(&cfg, None, &at_rest(1.0), 0);
        let a = [0.0, 0.2, -0.1, 0.0]; // phi_r = 0.1 rad, theta_r = -0.05 rad
        for _ in 0..50 {
            ep.step(&cfg, None, &a);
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
        ep.reset(&cfg, None, &s0, 0);
        let mut obs = [0.0; OBSERVATION];
        ep.observe(&cfg, None, &mut obs);
        assert!((obs[2] - 0.3).abs() < 1e-12 && (obs[5] + 3.0).abs() < 1e-12);
        assert_eq!(&obs[15..], &[0.0; 4]);
        // Far from the reference: the first step terminates with the crash reward.
        ep.reset(&cfg, None, &at_rest(3.5), 0);
        let out = ep.step(&cfg, None, &[0.0; 4]);
        assert!(out.terminated && !out.truncated && out.reward == -10.0);
        assert!(ep.step(&cfg, None, &[0.0; 4]).reward == 0.0);
        // Truncated after max_steps.
        let short = EpisodeConfig {
            max_steps: 3,
            ..cfg
        };
        ep.reset(&short, None, &at_rest(1.0), 0);
        let ends: Vec<bool> = (0..3)
            .map(|_| ep.step(&short, None, &[0.0; 4]).truncated)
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
            ep.reset(&cfg, None, &at_rest(1.0), seed);
            let mut obs = [0.0; OBSERVATION];
            for i in 0..40 {
                ep.step(&cfg, None, &[0.01 * i as f64, 0.1, -0.1, 0.0]);
            }
            ep.observe(&cfg, None, &mut obs);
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

    /// The Crazyflie on the helix of `crazyflie-mocap` with its 9 g payload, its BMI088 and a
    /// 100 Hz mocap 10 ms late, and (`estimator`) the onboard estimator.
    fn on_mocap(mode: ActionMode, estimator: bool) -> EpisodeConfig {
        let mut cfg = hover("crazyflie", mode);
        cfg.flight.trajectory = AnyTrajectory::Harmonic(Harmonic {
            omega: 0.5,
            x: Axis::new(0.0, 0.0, 0.5, 0.0),
            y: Axis::new(0.0, 0.0, 0.0, 0.5),
            z: Axis::new(1.0, 0.1, 0.0, 0.0),
            psi: Axis::default(),
        });
        cfg.flight.plant.payload = 0.009;
        cfg.flight.plant.sensors.suite = Some(crate::plant::SensorSuite {
            imu: Some(crate::plant::Imu {
                gyro_bias: [0.01, -0.02, 0.005],
                ..crate::plant::Imu::BMI088
            }),
            position: Some(crate::plant::PositionSensor::MOCAP),
            estimator: estimator.then(|| crate::estimator::OnboardEstimator {
                initial_error: [0.02, -0.01, 0.0, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0],
                ..Default::default()
            }),
        });
        cfg
    }

    /// A PD on what it is given (held `decimation` periods), in the wrench mode's units.
    fn pd(s: &State, target: &State) -> [f64; 4] {
        let e = target - s;
        [
            (4.0 * e[2] + 2.0 * e[8]) / 9.81,
            0.3 * (-s[3] - 1.5 * (-e[1] * 0.3 - e[7] * 0.2)) - 0.03 * s[9],
            0.3 * (-s[4] + 1.5 * (e[0] * 0.3 + e[6] * 0.2)) - 0.03 * s[10],
            -0.2 * s[5] - 0.02 * s[11],
        ]
        .map(|v| v.clamp(-1.0, 1.0))
    }

    /// The wrench mode as a controller of the closed loop: [`pd`] on the state the loop shows
    /// (the estimate), chosen every `decimation` periods and held, carried out as
    /// [`Episode::command`] carries it out, through the allocation at the attitude seen.
    struct WrenchPd {
        cfg: EpisodeConfig,
        target: State,
        k: u64,
        action: [f64; 4],
        diag: crate::controller::Diagnostics,
    }

    impl crate::controller::Controller for WrenchPd {
        fn reset(&mut self) {
            self.k = 0;
        }
        fn update(&mut self, _t: f64, s: &State, _r: &RefSample) -> [f64; 4] {
            if self.k.is_multiple_of(self.cfg.decimation as u64) {
                self.action = pd(s, &self.target);
            }
            self.k += 1;
            let (p, a) = (&self.cfg.flight.params, &self.action);
            let trig = EulerTrig::new(&attitude(s));
            let m = self.cfg.max_moments();
            let m_b = Vector3::new(a[1] * m[0], a[2] * m[1], a[3] * m[2]);
            let tau = trig.body_moment_to_tau(&m_b);
            let u = [p.m * p.g * (1.0 + a[0]), tau[0], tau[1], tau[2]];
            let out = allocate(
                self.cfg.flight.plant.actuators.as_ref().unwrap(),
                p,
                &u,
                &trig,
            );
            self.diag.rotor_commands = Some(out.rotor_commands);
            out.control
        }
        fn diagnostics(&self) -> &crate::controller::Diagnostics {
            &self.diag
        }
        fn period(&self) -> f64 {
            self.cfg.flight.period()
        }
    }

    /// Every state of a flight.
    struct States(Vec<State>);
    impl crate::closed_loop::Recorder for States {
        fn record(&mut self, s: &crate::closed_loop::Sample<'_>) {
            self.0.push(*s.state);
        }
    }

    #[test]
    fn an_episode_on_the_estimate_flies_the_closed_loops_flight_bit_for_bit() {
        let steps = 150; // 1.5 s
        let cfg = on_mocap(ActionMode::Wrench, true).validate().unwrap();
        let mut s0 = State::zeros();
        s0[0] = 0.5;
        s0[2] = 1.0;
        let target = s0;
        let seed = 9;
        // The closed loop flies the flight with the seeds the episode derives from its seed.
        let mut flight = cfg.flight;
        flight.initial_state = s0;
        flight.duration = (steps * cfg.decimation as u64) as f64 / flight.rate_hz;
        let suite = flight.plant.sensors.suite.as_mut().unwrap();
        suite.imu.as_mut().unwrap().seed = derive_seed(seed, 4);
        suite.position.as_mut().unwrap().seed = derive_seed(seed, 5);
        let mut controller = WrenchPd {
            cfg,
            target,
            k: 0,
            action: [0.0; 4],
            diag: Default::default(),
        };
        let mut flown = States(Vec::new());
        let out = crate::closed_loop::fly(&flight, &mut controller, &mut flown).unwrap();
        assert_eq!(out.status, crate::closed_loop::Status::Completed);

        let mut ep = Episode::new(&cfg);
        let mut onboard = Onboard::new(&cfg).unwrap();
        ep.reset(&cfg, Some(&mut onboard), &s0, seed);
        let mut obs = [0.0; OBSERVATION];
        let mut tilt: f64 = 0.0;
        for i in 0..steps {
            assert_eq!(ep.state(), &flown.0[(i * 5) as usize], "step {i}");
            let estimate = *onboard.estimate().unwrap();
            let a = pd(&estimate, &target);
            let out = ep.step(&cfg, Some(&mut onboard), &a);
            assert!(!out.terminated);
            tilt = tilt.max(ep.state()[3].abs()).max(ep.state()[4].abs());
        }
        assert_eq!(ep.state(), flown.0.last().unwrap());
        // The policy moved the vehicle: the flight tests the attitude the actions are carried out at.
        assert!(tilt > 0.01, "{tilt}");
        // The estimate is what the policy saw, not the truth.
        let est = *onboard.estimate().unwrap();
        assert_ne!(est, *ep.state());
        assert!((est - ep.state()).fixed_rows::<3>(0).norm() < 5e-3);
        let cfg_e = EpisodeConfig {
            observe: ObservationMode::Estimate,
            ..cfg
        };
        ep.observe(&cfg_e, Some(&onboard), &mut obs);
        let r = cfg.flight.trajectory.sample(ep.time(&cfg));
        assert_eq!(obs[0], r.pos[0] - est[0]);
    }

    #[test]
    fn without_an_estimator_the_sensors_change_nothing_the_vehicle_does() {
        let bare = hover("crazyflie", ActionMode::Wrench).validate().unwrap();
        let cfg = on_mocap(ActionMode::Wrench, false);
        let cfg = EpisodeConfig {
            flight: Flight {
                trajectory: bare.flight.trajectory,
                plant: crate::plant::PlantConfig {
                    payload: 0.0,
                    ..cfg.flight.plant
                },
                ..cfg.flight
            },
            observe: ObservationMode::Sensors,
            ..cfg
        }
        .validate()
        .unwrap();
        let (mut a, mut b) = (Episode::new(&bare), Episode::new(&cfg));
        let mut onboard = Onboard::new(&cfg).unwrap();
        assert!(Onboard::new(&bare).is_none());
        a.reset(&bare, None, &at_rest(1.0), 3);
        b.reset(&cfg, Some(&mut onboard), &at_rest(1.0), 3);
        let mut obs = [0.0; SENSOR_OBSERVATION];
        b.observe(&cfg, Some(&onboard), &mut obs);
        assert_eq!((obs[15], obs[16]), (MAX_FIX_AGE, 0.0), "no fix yet");
        assert_eq!(&obs[0..6], &[0.0; 6], "no IMU sample at the reset");
        let mut fixes = 0;
        for i in 0..50 {
            let act = [0.01, 0.02 * (i as f64 * 0.1).sin(), 0.01, 0.0];
            let out = a.step(&bare, None, &act);
            assert_eq!(out, b.step(&cfg, Some(&mut onboard), &act));
            assert!(!out.terminated && !out.truncated, "{i}");
            assert_eq!(a.state(), b.state());
            b.observe(&cfg, Some(&onboard), &mut obs);
            // 100 Hz mocap 10 ms late, a policy at 100 Hz: a fix 10 ms old every step.
            assert_eq!((obs[15], obs[16]), (0.01, 1.0));
            fixes += obs[16] as usize;
            let fix = onboard.readings().position.unwrap();
            assert_eq!(&obs[6..9], &fix.position);
            assert_eq!(&obs[12..15], &fix.attitude.unwrap());
            assert_eq!(&obs[9..12], &[0.0; 3], "mocap: no velocity");
            assert_eq!(&obs[0..3], &onboard.readings().imu.unwrap().gyro);
            assert_eq!(&obs[28..32], &act.map(|v: f64| v.clamp(-1.0, 1.0)));
        }
        assert_eq!(fixes, 50);
        // Mocap's 0.5 mm: the fix is near where the vehicle was 10 ms ago.
        assert!((obs[6] - b.state()[0]).abs() < 0.01);
    }

    #[test]
    fn observation_modes_are_named_and_need_their_sensors() {
        assert_eq!(ObservationMode::NAMES, ["state", "estimate", "sensors"]);
        let e = ObservationMode::named("truth").unwrap_err();
        assert_eq!(e.field(), "observe");
        assert_eq!(
            e.to_string(),
            "observe must be one of state, estimate, sensors"
        );
        for mode in [ObservationMode::Estimate, ObservationMode::Sensors] {
            let bare = EpisodeConfig {
                observe: mode,
                ..hover("crazyflie", ActionMode::Wrench)
            };
            assert_eq!(bare.validate().unwrap_err().field(), "observe");
        }
        let no_estimator = EpisodeConfig {
            observe: ObservationMode::Estimate,
            ..on_mocap(ActionMode::Wrench, false)
        };
        assert_eq!(no_estimator.validate().unwrap_err().field(), "observe");
        let mut no_position = EpisodeConfig {
            observe: ObservationMode::Sensors,
            ..on_mocap(ActionMode::Wrench, false)
        };
        no_position
            .flight
            .plant
            .sensors
            .suite
            .as_mut()
            .unwrap()
            .position = None;
        assert_eq!(no_position.validate().unwrap_err().field(), "observe");
        for mode in ObservationMode::ALL {
            assert_eq!(mode.low().len(), mode.size());
            assert_eq!(mode.high().len(), mode.size());
            assert!(mode.low().iter().zip(mode.high()).all(|(l, h)| l < h));
        }
    }
}
