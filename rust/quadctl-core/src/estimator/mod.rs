//! The state estimator a flight computer flies on: an error-state (multiplicative) extended
//! Kalman filter driven by the IMU and corrected by position fixes (docs/estimation.md, "The
//! estimator"; Sola, "Quaternion kinematics for the error-state Kalman filter", 2017; Mueller,
//! Hamer and D'Andrea, ICRA 2015, for the attitude error's covariance reset).
//!
//! - Nominal state: position `p`, velocity `v` (world, m, m/s), attitude quaternion `q` (body
//!   to world), gyro bias `b_g` (rad/s) and accelerometer bias `b_a` (m/s^2).
//! - Error state (15): `dx = [dp, dv, dtheta, db_g, db_a]`, the attitude error a rotation
//!   vector in the body frame (`q_true = q * Exp(dtheta)`).
//! - Prediction ([`Estimator::predict`]): one [`ImuSample`], the mean body rate and specific
//!   force over the period just ended, advances the state by one period `h`; the sample's white
//!   noise and the biases' random walks are the process noise.
//! - Correction ([`Estimator::correct`]): a [`PositionSample`] (position, optionally velocity,
//!   attitude or yaw) taken `age` seconds ago: the innovation is formed against the state at
//!   the sample's time, rebuilt from the present state and the IMU samples since; the sample is
//!   gated by its normalised innovation squared against a chi-square threshold.
//!
//! Fixed-size (nalgebra static matrices, a ring buffer of `N` IMU samples) and allocation-free.

pub mod chi_square;
pub mod onboard;
pub mod rotation;

pub use onboard::OnboardEstimator;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::dynamics::{EulerTrig, State};
use crate::error::{indexed_fields, CoreError};
use crate::math::{floor, sqrt};
use crate::plant::measurements::{ImuSample, PositionSample};
use rotation::Quaternion;

/// Error-state dimension.
pub const ERROR_STATES: usize = 15;
/// The most measurement components one correction has: position, velocity, attitude.
pub const MAX_MEASUREMENT: usize = 9;
/// The IMU samples an [`Estimator`] keeps by default for latency compensation: 256 periods
/// (0.51 s at 500 Hz, 0.255 s at 1000 Hz), 12 kB.
pub const DEFAULT_HISTORY: usize = 256;

/// The error covariance `P` (15 x 15), ordered `[dp, dv, dtheta, db_g, db_a]`.
pub type Covariance = SMatrix<f64, ERROR_STATES, ERROR_STATES>;
/// An error-state vector `[dp, dv, dtheta, db_g, db_a]`.
pub type ErrorVector = SVector<f64, ERROR_STATES>;
type Rows = SMatrix<f64, MAX_MEASUREMENT, ERROR_STATES>;
type Square = SMatrix<f64, MAX_MEASUREMENT, MAX_MEASUREMENT>;
type Innovation = SVector<f64, MAX_MEASUREMENT>;

const P: usize = 0;
const V: usize = 3;
const TH: usize = 6;
const BG: usize = 9;
const BA: usize = 12;

/// How a correction is gated: by the normalised innovation squared `nu^T S^-1 nu` of its `m`
/// components against the chi-square quantile of `m` degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// Refuse what a Gaussian would exceed as rarely as `n` standard deviations in one
    /// dimension: the threshold of probability `P(|N(0,1)| <= n)` (`n^2` for `m = 1`), the
    /// convention of PX4 EKF2's `EKF2_*_GATE` (in standard deviations).
    Sigma(f64),
    /// Accept a good sample with probability `p`: the threshold is the `p` quantile.
    Probability(f64),
}

/// What the estimator assumes of its sensors, and where it starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// IMU sample rate `1 / h` (Hz): one [`Estimator::predict`] per sample.
    pub rate_hz: f64,
    /// Gravity `g` (m/s^2): an IMU at rest reads `[0, 0, g]` (body z up).
    pub gravity: f64,
    /// Gyroscope white-noise density `N_g` (rad/s/sqrt(Hz)): sample standard deviation
    /// `N_g sqrt(rate_hz)`.
    pub gyro_noise: f64,
    /// Accelerometer white-noise density `N_a` (m/s^2/sqrt(Hz)).
    pub accel_noise: f64,
    /// Gyro bias random-walk density `B_g` (rad/s^2/sqrt(Hz)): `B_g sqrt(h)` a period.
    pub gyro_bias_walk: f64,
    /// Accelerometer bias random-walk density `B_a` (m/s^3/sqrt(Hz)).
    pub accel_bias_walk: f64,
    /// Standard deviation of a position fix (m, each axis).
    pub position_sd: f64,
    /// Standard deviation of a velocity fix (m/s, each axis).
    pub velocity_sd: f64,
    /// Standard deviation of an attitude fix (rad, each component of its rotation vector).
    pub attitude_sd: f64,
    /// Standard deviation of a yaw fix (rad).
    pub yaw_sd: f64,
    /// Initial standard deviations of the position (m), velocity (m/s), attitude (rad, each
    /// axis), gyro bias (rad/s) and accelerometer bias (m/s^2), `P_0` (diagonal).
    pub initial_position_sd: f64,
    pub initial_velocity_sd: f64,
    pub initial_attitude_sd: f64,
    pub gyro_bias_sd: f64,
    pub accel_bias_sd: f64,
    pub gate: Gate,
}

/// `deg` degrees in radians.
const fn radians(deg: f64) -> f64 {
    deg * core::f64::consts::PI / 180.0
}

impl Default for EstimatorConfig {
    /// The Crazyflie 2.1's Bosch BMI088 at 500 Hz with motion capture (docs/estimation.md has
    /// the sources): gyro 0.014 deg/s/sqrt(Hz), accelerometer 175 ug/sqrt(Hz), zero-rate offset
    /// 1 deg/s and zero-g offset 20 mg (the bias priors); 1 mm and 0.005 rad fixes; a 5-sigma
    /// gate.
    fn default() -> Self {
        const G0: f64 = 9.80665;
        Self {
            rate_hz: 500.0,
            gravity: 9.81,
            gyro_noise: radians(0.014),
            accel_noise: 175e-6 * G0,
            gyro_bias_walk: 1e-5,
            accel_bias_walk: 1e-4,
            position_sd: 1e-3,
            velocity_sd: 0.1,
            attitude_sd: 5e-3,
            yaw_sd: 5e-3,
            initial_position_sd: 0.1,
            initial_velocity_sd: 0.1,
            initial_attitude_sd: 0.05,
            gyro_bias_sd: radians(1.0),
            accel_bias_sd: 20e-3 * G0,
            gate: Gate::Sigma(5.0),
        }
    }
}

/// `value` finite and `> 0`, or an error naming `field` with `allowed`.
fn positive_in(field: &'static str, value: f64, allowed: &'static str) -> Result<(), CoreError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CoreError::OutOfRange {
            field,
            value,
            allowed,
        })
    }
}

impl EstimatorConfig {
    /// Check every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<Self, CoreError> {
        positive_in("rate_hz", self.rate_hz, "finite and > 0 Hz")?;
        positive_in("gravity", self.gravity, "finite and > 0 m/s^2")?;
        let positives: [(&'static str, f64, &'static str); 11] = [
            (
                "gyro_noise",
                self.gyro_noise,
                "finite and > 0 rad/s/sqrt(Hz)",
            ),
            (
                "accel_noise",
                self.accel_noise,
                "finite and > 0 m/s^2/sqrt(Hz)",
            ),
            ("position_sd", self.position_sd, "finite and > 0 m"),
            ("velocity_sd", self.velocity_sd, "finite and > 0 m/s"),
            ("attitude_sd", self.attitude_sd, "finite and > 0 rad"),
            ("yaw_sd", self.yaw_sd, "finite and > 0 rad"),
            (
                "initial_position_sd",
                self.initial_position_sd,
                "finite and > 0 m",
            ),
            (
                "initial_velocity_sd",
                self.initial_velocity_sd,
                "finite and > 0 m/s",
            ),
            (
                "initial_attitude_sd",
                self.initial_attitude_sd,
                "finite and > 0 rad",
            ),
            ("gyro_bias_sd", self.gyro_bias_sd, "finite and > 0 rad/s"),
            ("accel_bias_sd", self.accel_bias_sd, "finite and > 0 m/s^2"),
        ];
        for (field, value, allowed) in positives {
            positive_in(field, value, allowed)?;
        }
        if !(self.gyro_bias_walk.is_finite() && self.gyro_bias_walk >= 0.0) {
            return Err(CoreError::OutOfRange {
                field: "gyro_bias_walk",
                value: self.gyro_bias_walk,
                allowed: "finite and >= 0 rad/s^2/sqrt(Hz)",
            });
        }
        if !(self.accel_bias_walk.is_finite() && self.accel_bias_walk >= 0.0) {
            return Err(CoreError::OutOfRange {
                field: "accel_bias_walk",
                value: self.accel_bias_walk,
                allowed: "finite and >= 0 m/s^3/sqrt(Hz)",
            });
        }
        match self.gate {
            Gate::Sigma(n) if !(n.is_finite() && n > 0.0 && n <= 30.0) => {
                Err(CoreError::OutOfRange {
                    field: "gate_sigma",
                    value: n,
                    allowed: "finite, > 0 and <= 30 standard deviations",
                })
            }
            Gate::Probability(p) if !(p > 0.0 && p < 1.0) => Err(CoreError::OutOfRange {
                field: "gate_probability",
                value: p,
                allowed: "a probability strictly between 0 and 1",
            }),
            _ => Ok(*self),
        }
    }

    /// The probability that the gate refuses a good sample, `alpha`.
    pub fn gate_tail(&self) -> f64 {
        match self.gate {
            Gate::Sigma(n) => chi_square::two_sided_tail(n),
            Gate::Probability(p) => 1.0 - p,
        }
    }

    /// `P_0`: the diagonal of the initial standard deviations squared.
    pub fn initial_covariance(&self) -> Covariance {
        let sd = [
            self.initial_position_sd,
            self.initial_velocity_sd,
            self.initial_attitude_sd,
            self.gyro_bias_sd,
            self.accel_bias_sd,
        ];
        Covariance::from_fn(|i, j| if i == j { sd[i / 3] * sd[i / 3] } else { 0.0 })
    }
}

/// What [`Estimator::correct`] did with a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correction {
    /// Whether the sample passed the gate and corrected the state.
    pub accepted: bool,
    /// Its normalised innovation squared `nu^T S^-1 nu`.
    pub nis: f64,
    /// Its number of components `m` (3 position, + 3 velocity, + 3 attitude or 1 yaw).
    pub dof: usize,
    /// The gate's threshold for `m` components.
    pub threshold: f64,
}

/// The nominal state the error state is about.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Nominal {
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: Quaternion,
    bg: Vector3<f64>,
    ba: Vector3<f64>,
}

/// One step of the kinematics over `s` seconds under the bias-corrected rate `w` and specific
/// force `f` (constant over the step): what the prediction and the error's transition share.
struct Step {
    /// `R(q Exp(w s / 2))`: the attitude at the step's middle, which turns `f` into the world.
    r_mid: Matrix3<f64>,
    /// `Exp(w s)`: the step's rotation.
    turn: Quaternion,
    /// The world acceleration `R_mid f - g e3`.
    accel: Vector3<f64>,
    f: Vector3<f64>,
    s: f64,
}

impl Step {
    fn new(q: &Quaternion, w: &Vector3<f64>, f: &Vector3<f64>, s: f64, g: f64) -> Self {
        let r_mid = rotation::matrix(&rotation::multiply(q, &rotation::exp(&(w * (0.5 * s)))));
        let accel = r_mid * f - Vector3::new(0.0, 0.0, g);
        Self {
            r_mid,
            turn: rotation::exp(&(w * s)),
            accel,
            f: *f,
            s,
        }
    }

    /// `(A_vtheta, A_vba)`: how the velocity error takes the attitude and accelerometer-bias
    /// errors over the step, `-R_mid [f]x s` and `-R_mid s` (the position's are `s / 2` of them).
    fn couplings(&self) -> (Matrix3<f64>, Matrix3<f64>) {
        (
            -self.r_mid * rotation::skew(&self.f) * self.s,
            -self.r_mid * self.s,
        )
    }

    /// The error's transition `F` over the step (dense; what [`Step::propagate`] and
    /// [`Step::undo_rows`] apply by blocks).
    #[cfg(test)]
    fn transition(&self) -> Covariance {
        let (a_vth, a_vba) = self.couplings();
        let s = self.s;
        let mut f = Covariance::identity();
        f.fixed_view_mut::<3, 3>(P, V)
            .copy_from(&(Matrix3::identity() * s));
        f.fixed_view_mut::<3, 3>(P, TH)
            .copy_from(&(a_vth * (0.5 * s)));
        f.fixed_view_mut::<3, 3>(P, BA)
            .copy_from(&(a_vba * (0.5 * s)));
        f.fixed_view_mut::<3, 3>(V, TH).copy_from(&a_vth);
        f.fixed_view_mut::<3, 3>(V, BA).copy_from(&a_vba);
        f.fixed_view_mut::<3, 3>(TH, TH)
            .copy_from(&rotation::matrix(&self.turn).transpose());
        f.fixed_view_mut::<3, 3>(TH, BG)
            .copy_from(&(Matrix3::identity() * -s));
        f
    }

    /// `F m` from `F`'s block structure: about a sixth of the dense product's arithmetic.
    fn times(&self, m: &Covariance) -> Covariance {
        let (a_vth, a_vba) = self.couplings();
        let s = self.s;
        let rows = |k: usize| m.fixed_rows::<3>(k).into_owned();
        let (mp, mv, mth, mbg, mba) = (rows(P), rows(V), rows(TH), rows(BG), rows(BA));
        let av = a_vth * mth + a_vba * mba;
        let mut out = *m;
        out.fixed_rows_mut::<3>(P)
            .copy_from(&(mp + mv * s + av * (0.5 * s)));
        out.fixed_rows_mut::<3>(V).copy_from(&(mv + av));
        out.fixed_rows_mut::<3>(TH)
            .copy_from(&(rotation::matrix(&self.turn).transpose() * mth - mbg * s));
        out
    }

    /// `F P F^T`, as `F (F P)^T` (the product is symmetric).
    fn propagate(&self, p: &Covariance) -> Covariance {
        self.times(&self.times(p).transpose())
    }

    /// Each row `r` of `rows` replaced by `r F^-1`, from `F`'s block structure (no inverse):
    /// `x F = r` solved block column by block column.
    fn undo_rows(&self, rows: &mut Rows) {
        let (a_vth, a_vba) = self.couplings();
        let s = self.s;
        // F's attitude block is Gamma = R(Exp(w s))^T: x_theta = Gamma y as a column.
        let gamma = rotation::matrix(&self.turn).transpose();
        for i in 0..MAX_MEASUREMENT {
            let block = |k: usize| Vector3::new(rows[(i, k)], rows[(i, k + 1)], rows[(i, k + 2)]);
            // Row vectors as columns: x^T A = (A^T x)^T.
            let xp = block(P);
            let xv = block(V) - xp * s;
            let y = block(TH) - (a_vth * (0.5 * s)).transpose() * xp - a_vth.transpose() * xv;
            let xth = gamma * y;
            let xbg = block(BG) + xth * s;
            let xba = block(BA) - (a_vba * (0.5 * s)).transpose() * xp - a_vba.transpose() * xv;
            for (k, x) in [(P, xp), (V, xv), (TH, xth), (BG, xbg), (BA, xba)] {
                for c in 0..3 {
                    rows[(i, k + c)] = x[c];
                }
            }
        }
    }
}

/// The nominal state one step of `s` seconds earlier, by the step's kinematics run backwards
/// (exactly the inverse of [`Estimator::predict`]'s, in exact arithmetic).
fn step_back(x: &Nominal, imu: &ImuSample, s: f64, g: f64) -> Nominal {
    let (w, f) = corrected(imu, x);
    let q = rotation::normalized(&rotation::multiply(
        &x.q,
        &rotation::conjugate(&rotation::exp(&(w * s))),
    ));
    let step = Step::new(&q, &w, &f, s, g);
    let v = x.v - step.accel * s;
    Nominal {
        p: x.p - x.v * s + step.accel * (0.5 * s * s),
        v,
        q,
        ..*x
    }
}

/// The bias-corrected rate and specific force of `imu` under the biases of `x`.
fn corrected(imu: &ImuSample, x: &Nominal) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::from(imu.gyro) - x.bg,
        Vector3::from(imu.accel) - x.ba,
    )
}

const GYRO_FIELDS: [&str; 3] = indexed_fields!("gyro"; 0, 1, 2);
const ACCEL_FIELDS: [&str; 3] = indexed_fields!("accel"; 0, 1, 2);
const POSITION_FIELDS: [&str; 3] = indexed_fields!("position"; 0, 1, 2);
const VELOCITY_FIELDS: [&str; 3] = indexed_fields!("velocity"; 0, 1, 2);
const ATTITUDE_FIELDS: [&str; 3] = indexed_fields!("attitude"; 0, 1, 2);

/// Every component of `values` finite, or an error naming the first that is not.
fn all_finite(fields: &[&'static str; 3], values: &[f64; 3]) -> Result<(), CoreError> {
    for (field, value) in fields.iter().zip(values) {
        crate::error::finite(field, *value)?;
    }
    Ok(())
}

/// The angle `a` wrapped into `[-pi, pi)`.
fn wrap_angle(a: f64) -> f64 {
    let tau = 2.0 * core::f64::consts::PI;
    a - tau * floor((a + core::f64::consts::PI) / tau)
}

/// The Euler rates `eta_d = W(eta)^-1 omega` of the body rates `omega`, the inverse of
/// [`EulerTrig::body_rates`] (`W` of [`EulerTrig::body_rate_matrix`]).
pub fn euler_rates(trig: &EulerTrig, omega: &Vector3<f64>) -> Vector3<f64> {
    let (sf, cf, st, ct) = (trig.sf, trig.cf, trig.st, trig.ct);
    let yaw_part = (sf * omega[1] + cf * omega[2]) / ct;
    Vector3::new(
        omega[0] + st * yaw_part,
        cf * omega[1] - sf * omega[2],
        yaw_part,
    )
}

/// The error-state EKF (module docs). `N` is the number of IMU samples it keeps to compensate
/// a position fix's latency: a fix up to `(N - 1) / rate_hz` seconds old is accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimator<const N: usize = DEFAULT_HISTORY> {
    config: EstimatorConfig,
    h: f64,
    /// The gate's threshold for `m` components, at index `m`.
    thresholds: [f64; MAX_MEASUREMENT + 1],
    x: Nominal,
    p: Covariance,
    /// The last gyro sample (rad/s), for the output's Euler rates.
    last_gyro: Vector3<f64>,
    /// The last `len` IMU samples, the newest at `newest`.
    history: [ImuSample; N],
    newest: usize,
    len: usize,
    nis: f64,
}

impl<const N: usize> Estimator<N> {
    /// An estimator of `config` (checked) starting from the 12-state `initial` with zero
    /// biases and the initial covariance of `config`.
    pub fn new(config: &EstimatorConfig, initial: &State) -> Result<Self, CoreError> {
        let config = config.validate()?;
        if N < 1 {
            return Err(CoreError::Refused {
                field: "history",
                why: "the estimator keeps at least one IMU sample",
            });
        }
        let alpha = config.gate_tail();
        let mut thresholds = [0.0; MAX_MEASUREMENT + 1];
        for (m, t) in thresholds.iter_mut().enumerate().skip(1) {
            *t = chi_square::quantile_upper(alpha, m);
        }
        let mut est = Self {
            config,
            h: 1.0 / config.rate_hz,
            thresholds,
            x: Nominal {
                p: Vector3::zeros(),
                v: Vector3::zeros(),
                q: rotation::IDENTITY,
                bg: Vector3::zeros(),
                ba: Vector3::zeros(),
            },
            p: Covariance::zeros(),
            last_gyro: Vector3::zeros(),
            history: [ImuSample::default(); N],
            newest: 0,
            len: 0,
            nis: f64::NAN,
        };
        est.reset(initial)?;
        Ok(est)
    }

    /// Start again from the 12-state `initial`: zero biases, the initial covariance, no IMU
    /// history; [`state`](Self::state) returns `initial` until the next predict. A non-finite
    /// component is refused (`state[i]`), leaving the estimator as it was.
    pub fn reset(&mut self, initial: &State) -> Result<(), CoreError> {
        const FIELDS: [&str; 12] = indexed_fields!("state"; 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11);
        for (field, value) in FIELDS.iter().zip(initial.iter()) {
            crate::error::finite(field, *value)?;
        }
        let eta = Vector3::new(initial[3], initial[4], initial[5]);
        let eta_d = Vector3::new(initial[9], initial[10], initial[11]);
        self.x = Nominal {
            p: Vector3::new(initial[0], initial[1], initial[2]),
            v: Vector3::new(initial[6], initial[7], initial[8]),
            q: rotation::from_euler(&eta),
            bg: Vector3::zeros(),
            ba: Vector3::zeros(),
        };
        self.p = self.config.initial_covariance();
        self.last_gyro = EulerTrig::new(&eta).body_rates(&eta_d);
        self.len = 0;
        self.newest = 0;
        self.nis = f64::NAN;
        Ok(())
    }

    /// The configuration it runs with.
    pub fn config(&self) -> &EstimatorConfig {
        &self.config
    }

    /// The oldest fix it can take (s): `(N - 1) / rate_hz`.
    pub fn max_age(&self) -> f64 {
        (N - 1) as f64 * self.h
    }

    /// Advance one period `h` on one IMU sample (the period just ended). A non-finite
    /// component is refused with an error naming it (`gyro[1]`), leaving the estimator as it
    /// was.
    ///
    /// Nominal: `q+ = q Exp(w h)`, `a = R(q Exp(w h/2)) f - g e3`, `v+ = v + a h`,
    /// `p+ = p + v h + a h^2/2`, with `w = gyro - b_g`, `f = accel - b_a`. Covariance:
    /// `P+ = F P F^T + Q` (docs/estimation.md).
    pub fn predict(&mut self, imu: &ImuSample) -> Result<(), CoreError> {
        all_finite(&GYRO_FIELDS, &imu.gyro)?;
        all_finite(&ACCEL_FIELDS, &imu.accel)?;
        let (w, f) = corrected(imu, &self.x);
        let h = self.h;
        let step = Step::new(&self.x.q, &w, &f, h, self.config.gravity);
        let x = Nominal {
            p: self.x.p + self.x.v * h + step.accel * (0.5 * h * h),
            v: self.x.v + step.accel * h,
            q: rotation::normalized(&rotation::multiply(&self.x.q, &step.turn)),
            ..self.x
        };
        let p = symmetrized(&(step.propagate(&self.p) + self.process_noise()));
        if !(x.p.iter().chain(x.v.iter()).all(|c| c.is_finite()) && p.iter().all(|c| c.is_finite()))
        {
            return Err(CoreError::Refused {
                field: "imu",
                why: "the sample drives the estimate out of the finite numbers",
            });
        }
        self.x = x;
        self.p = p;
        self.last_gyro = Vector3::from(imu.gyro);
        self.newest = (self.newest + 1) % N;
        self.history[self.newest] = *imu;
        self.len = (self.len + 1).min(N);
        Ok(())
    }

    /// The discrete process noise `Q` of one period `h` (docs/estimation.md): the sample's
    /// white noise, of variance `N^2 / h`, held over the period, and the biases' random walks.
    fn process_noise(&self) -> Covariance {
        let h = self.h;
        let c = &self.config;
        let na2 = c.accel_noise * c.accel_noise;
        let mut q = Covariance::zeros();
        for i in 0..3 {
            q[(P + i, P + i)] = na2 * h * h * h / 4.0;
            q[(P + i, V + i)] = na2 * h * h / 2.0;
            q[(V + i, P + i)] = na2 * h * h / 2.0;
            q[(V + i, V + i)] = na2 * h;
            q[(TH + i, TH + i)] = c.gyro_noise * c.gyro_noise * h;
            q[(BG + i, BG + i)] = c.gyro_bias_walk * c.gyro_bias_walk * h;
            q[(BA + i, BA + i)] = c.accel_bias_walk * c.accel_bias_walk * h;
        }
        q
    }

    /// The IMU sample `back` periods before the newest (0: the newest).
    fn sample_back(&self, back: usize) -> &ImuSample {
        &self.history[(self.newest + N - back) % N]
    }

    /// The steps from the time `age` seconds ago to now: `full` whole periods and a first
    /// partial one of `partial` seconds (0: none). A time before the first sample since the
    /// reset is taken at the reset.
    fn steps_back(&self, age: f64) -> (usize, f64) {
        let periods = age / self.h;
        let full = floor(periods);
        let partial = (periods - full) * self.h;
        let full = full as usize;
        if full >= self.len {
            (self.len, 0.0)
        } else {
            (full, partial)
        }
    }

    /// Correct with one position fix (module docs). Returns whether it passed the gate, its
    /// NIS and the threshold. A non-finite component is refused with an error naming it
    /// (`position[0]`, `velocity[2]`, `attitude[1]`, `yaw`, `age`), and so is an `age` beyond
    /// [`max_age`](Self::max_age); either leaves the estimator as it was. `yaw` is ignored
    /// when `attitude` is given.
    pub fn correct(&mut self, sample: &PositionSample) -> Result<Correction, CoreError> {
        all_finite(&POSITION_FIELDS, &sample.position)?;
        if let Some(v) = &sample.velocity {
            all_finite(&VELOCITY_FIELDS, v)?;
        }
        if let Some(a) = &sample.attitude {
            all_finite(&ATTITUDE_FIELDS, a)?;
        } else if let Some(yaw) = sample.yaw {
            crate::error::finite("yaw", yaw)?;
        }
        crate::error::non_negative_in("age", sample.age, "finite and >= 0 s")?;
        if sample.age > self.max_age() {
            return Err(CoreError::AboveLimit {
                field: "age",
                value: sample.age,
                what: "the IMU history the estimator keeps, (N - 1) / rate_hz",
                limit: self.max_age(),
                unit: "s",
            });
        }
        let g = self.config.gravity;
        // The state when the sample was taken: the present one run back over the IMU history.
        let (full, partial) = self.steps_back(sample.age);
        let mut past = self.x;
        for back in 0..full {
            past = step_back(&past, self.sample_back(back), self.h, g);
        }
        if partial > 0.0 {
            past = step_back(&past, self.sample_back(full), partial, g);
        }
        // Innovation nu, its Jacobian at the sample's time and the noise R, component by component.
        let mut rows = Rows::zeros();
        let mut nu = Innovation::zeros();
        let mut r_diag = Innovation::repeat(1.0);
        let mut m = 0;
        let mut add = |nu_i: f64, row: &[(usize, f64)], sd: f64| {
            nu[m] = nu_i;
            for &(col, value) in row {
                rows[(m, col)] = value;
            }
            r_diag[m] = sd * sd;
            m += 1;
        };
        let c = self.config;
        for i in 0..3 {
            add(
                sample.position[i] - past.p[i],
                &[(P + i, 1.0)],
                c.position_sd,
            );
        }
        if let Some(vel) = &sample.velocity {
            for (i, z) in vel.iter().enumerate() {
                add(z - past.v[i], &[(V + i, 1.0)], c.velocity_sd);
            }
        }
        if let Some(att) = &sample.attitude {
            let q_meas = rotation::from_euler(&Vector3::from(*att));
            let e = rotation::log(&rotation::multiply(&rotation::conjugate(&past.q), &q_meas));
            for i in 0..3 {
                add(e[i], &[(TH + i, 1.0)], c.attitude_sd);
            }
        } else if let Some(yaw) = sample.yaw {
            // psi of R Exp(dtheta) to first order: [tan(theta) cos(psi), tan(theta) sin(psi), 1] R dtheta.
            let r = rotation::matrix(&past.q);
            let eta = rotation::euler_of_matrix(&r);
            let trig = EulerTrig::new(&eta);
            let world = Vector3::new(
                trig.st / trig.ct * trig.cp,
                trig.st / trig.ct * trig.sp,
                1.0,
            );
            let body = r.transpose() * world;
            add(
                wrap_angle(yaw - eta[2]),
                &[(TH, body[0]), (TH + 1, body[1]), (TH + 2, body[2])],
                c.yaw_sd,
            );
        }
        // The Jacobian with respect to the present error: H Phi^-1, Phi the transition from the
        // sample's time to now, one step at a time from the oldest.
        let mut q = past.q;
        let mut forward = |estimator: &Self, back: usize, s: f64, rows: &mut Rows| {
            let (w, f) = corrected(estimator.sample_back(back), &past);
            let step = Step::new(&q, &w, &f, s, g);
            step.undo_rows(rows);
            q = rotation::normalized(&rotation::multiply(&q, &step.turn));
        };
        if partial > 0.0 {
            forward(self, full, partial, &mut rows);
        }
        for back in (0..full).rev() {
            forward(self, back, self.h, &mut rows);
        }
        let threshold = self.thresholds[m];
        let (nis, correction) = self.update(&rows, &nu, &r_diag)?;
        self.nis = nis;
        let accepted = nis <= threshold;
        if accepted {
            let (x, p) = correction;
            self.x = x;
            self.p = p;
        }
        Ok(Correction {
            accepted,
            nis,
            dof: m,
            threshold,
        })
    }

    /// The EKF update of `m` components (rows beyond `m` are zero, their noise 1): the NIS and
    /// the corrected state and covariance (Joseph form, then the attitude error's reset).
    fn update(
        &self,
        rows: &Rows,
        nu: &Innovation,
        r_diag: &Innovation,
    ) -> Result<(f64, (Nominal, Covariance)), CoreError> {
        let noise = Square::from_diagonal(r_diag);
        let ph = self.p * rows.transpose();
        let s = symmetrized_square(&(rows * ph + noise));
        let not_definite = CoreError::Refused {
            field: "covariance",
            why: "the innovation covariance is not positive definite",
        };
        let chol = s.cholesky().ok_or(not_definite.clone())?;
        let nis = nu.dot(&chol.solve(nu));
        // K = P H^T S^-1, (S^-1 H P)^T with S symmetric.
        let gain = chol.solve(&ph.transpose()).transpose();
        let dx: ErrorVector = gain * nu;
        let ikh = Covariance::identity() - gain * rows;
        let mut p = ikh * self.p * ikh.transpose() + gain * noise * gain.transpose();
        let dtheta = Vector3::new(dx[TH], dx[TH + 1], dx[TH + 2]);
        // The attitude error is now about the corrected attitude: dtheta' = dtheta - dx_theta
        // to first order in the rotation, G = I - [dx_theta / 2]x on its block.
        let mut reset = Covariance::identity();
        reset
            .fixed_view_mut::<3, 3>(TH, TH)
            .copy_from(&(Matrix3::identity() - rotation::skew(&(dtheta * 0.5))));
        p = symmetrized(&(reset * p * reset.transpose()));
        let block = |k: usize| Vector3::new(dx[k], dx[k + 1], dx[k + 2]);
        let x = Nominal {
            p: self.x.p + block(P),
            v: self.x.v + block(V),
            q: rotation::normalized(&rotation::multiply(&self.x.q, &rotation::exp(&dtheta))),
            bg: self.x.bg + block(BG),
            ba: self.x.ba + block(BA),
        };
        if !(nis.is_finite() && dx.iter().all(|c| c.is_finite()) && p.iter().all(|c| c.is_finite()))
        {
            return Err(not_definite);
        }
        Ok((nis, (x, p)))
    }

    /// The 12-state the controllers take, `[x, y, z, phi, theta, psi, xd, yd, zd, phid,
    /// thetad, psid]`: the Euler rates are `W(eta)^-1 (gyro - b_g)` of the last IMU sample.
    pub fn state(&self) -> State {
        let eta = rotation::euler_of_matrix(&rotation::matrix(&self.x.q));
        let rates = euler_rates(&EulerTrig::new(&eta), &(self.last_gyro - self.x.bg));
        let x = &self.x;
        State::from_column_slice(&[
            x.p[0], x.p[1], x.p[2], eta[0], eta[1], eta[2], x.v[0], x.v[1], x.v[2], rates[0],
            rates[1], rates[2],
        ])
    }

    /// The error covariance `P`, ordered `[dp, dv, dtheta, db_g, db_a]`.
    pub fn covariance(&self) -> &Covariance {
        &self.p
    }

    /// The NIS of the last correction, accepted or not (NaN before the first).
    pub fn nis(&self) -> f64 {
        self.nis
    }

    /// The attitude quaternion `[w, x, y, z]` (body to world).
    pub fn quaternion(&self) -> Quaternion {
        self.x.q
    }

    /// The gyro bias estimate (rad/s).
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.x.bg
    }

    /// The accelerometer bias estimate (m/s^2).
    pub fn accel_bias(&self) -> Vector3<f64> {
        self.x.ba
    }

    /// The standard deviation of error component `i` (0..15), `sqrt(P_ii)`.
    pub fn sd(&self, i: usize) -> f64 {
        sqrt(self.p[(i, i)])
    }

    /// The error against the truth, `[dp, dv, dtheta, db_g, db_a]` (`q_true = q Exp(dtheta)`),
    /// given the true 12-state and the true gyro and accelerometer biases.
    pub fn error(&self, truth: &State, gyro_bias: &[f64; 3], accel_bias: &[f64; 3]) -> ErrorVector {
        let q = rotation::from_euler(&Vector3::new(truth[3], truth[4], truth[5]));
        let dth = rotation::log(&rotation::multiply(&rotation::conjugate(&self.x.q), &q));
        let parts = [
            Vector3::new(truth[0], truth[1], truth[2]) - self.x.p,
            Vector3::new(truth[6], truth[7], truth[8]) - self.x.v,
            dth,
            Vector3::from(*gyro_bias) - self.x.bg,
            Vector3::from(*accel_bias) - self.x.ba,
        ];
        ErrorVector::from_fn(|i, _| parts[i / 3][i % 3])
    }

    /// The normalised estimation error squared `e^T P^-1 e` of [`error`](Self::error): the
    /// consistency test of a Kalman filter (chi-square with 15 degrees of freedom when the
    /// filter is consistent). NaN if `P` is not positive definite.
    pub fn nees(&self, truth: &State, gyro_bias: &[f64; 3], accel_bias: &[f64; 3]) -> f64 {
        let e = self.error(truth, gyro_bias, accel_bias);
        match self.p.cholesky() {
            Some(c) => e.dot(&c.solve(&e)),
            None => f64::NAN,
        }
    }
}

/// `(A + A^T) / 2`.
fn symmetrized(a: &Covariance) -> Covariance {
    (a + a.transpose()) * 0.5
}

fn symmetrized_square(a: &Square) -> Square {
    (a + a.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::noise::{derive_seed, standard_normal};

    /// Gaussian draws from the project's counter-based generator.
    struct Normals {
        seed: u64,
        count: u64,
    }

    impl Normals {
        fn new(seed: u64) -> Self {
            Self { seed, count: 0 }
        }
        fn next(&mut self) -> f64 {
            let n = standard_normal(self.seed, self.count / 6, (self.count % 6) as usize);
            self.count += 1;
            n
        }
        fn vector(&mut self, sd: f64) -> Vector3<f64> {
            Vector3::new(self.next(), self.next(), self.next()) * sd
        }
    }

    /// The truth at `t`: a helix with rolling, pitching and turning.
    #[derive(Clone, Copy)]
    struct Truth {
        p: Vector3<f64>,
        v: Vector3<f64>,
        q: Quaternion,
        omega: Vector3<f64>,
        f: Vector3<f64>,
    }

    fn truth(t: f64, g: f64) -> Truth {
        let eta = Vector3::new(
            0.2 * (1.3 * t).sin(),
            0.15 * (0.9 * t + 0.4).sin(),
            0.5 * t + 0.3 * (0.7 * t).sin(),
        );
        let eta_d = Vector3::new(
            0.26 * (1.3 * t).cos(),
            0.135 * (0.9 * t + 0.4).cos(),
            0.5 + 0.21 * (0.7 * t).cos(),
        );
        let p = Vector3::new(t.cos() - 1.0, t.sin(), 0.5 * (0.5 * t).sin());
        let v = Vector3::new(-t.sin(), t.cos(), 0.25 * (0.5 * t).cos());
        let a = Vector3::new(-t.cos(), -t.sin(), -0.125 * (0.5 * t).sin());
        let trig = EulerTrig::new(&eta);
        let r = trig.rotation_matrix();
        Truth {
            p,
            v,
            q: rotation::from_euler(&eta),
            omega: trig.body_rates(&eta_d),
            f: r.transpose() * (a + Vector3::new(0.0, 0.0, g)),
        }
    }

    /// The mean body rate and specific force over `[t0, t0 + h]` (3-point Gauss-Legendre).
    fn mean_imu(t0: f64, h: f64, g: f64) -> (Vector3<f64>, Vector3<f64>) {
        let x = (0.6f64).sqrt();
        let (mut w, mut f) = (Vector3::zeros(), Vector3::zeros());
        for (node, weight) in [(-x, 5.0 / 18.0), (0.0, 8.0 / 18.0), (x, 5.0 / 18.0)] {
            let s = truth(t0 + 0.5 * h * (1.0 + node), g);
            w += s.omega * weight;
            f += s.f * weight;
        }
        (w, f)
    }

    /// A synthetic flight: the sensors, the mocap and what is checked along the way.
    #[derive(Clone, Copy)]
    struct Setup {
        config: EstimatorConfig,
        /// The filter's assumptions when they differ from the sensors' (`config`).
        filter: Option<EstimatorConfig>,
        duration: f64,
        /// A fix every this many periods, delivered `latency` periods later.
        fix_every: usize,
        latency: usize,
        /// Whether the fix carries its age (or is passed as current).
        with_age: bool,
        with_attitude: bool,
        /// GPS-class fixes: position, velocity and yaw (no attitude).
        gps: bool,
        /// No fixes taken in `[start, end)` (s).
        dropout: Option<(f64, f64)>,
    }

    impl Default for Setup {
        fn default() -> Self {
            Self {
                config: EstimatorConfig::default(),
                filter: None,
                duration: 3.0,
                fix_every: 5,
                latency: 5,
                with_age: true,
                with_attitude: true,
                gps: false,
                dropout: None,
            }
        }
    }

    /// The error `[dp, dv, dtheta, db_g, db_a]` of the estimate against the truth.
    fn error(
        est: &Estimator,
        p: &Vector3<f64>,
        v: &Vector3<f64>,
        q: &Quaternion,
        bg: &Vector3<f64>,
        ba: &Vector3<f64>,
    ) -> ErrorVector {
        let s = est.state();
        let dth = rotation::log(&rotation::multiply(
            &rotation::conjugate(&est.quaternion()),
            q,
        ));
        let parts = [
            p - Vector3::new(s[0], s[1], s[2]),
            v - Vector3::new(s[6], s[7], s[8]),
            dth,
            bg - est.gyro_bias(),
            ba - est.accel_bias(),
        ];
        ErrorVector::from_fn(|i, _| parts[i / 3][i % 3])
    }

    /// Fly `setup` with noise `seed`; `observe(k, estimator, error)` after every period's
    /// predict and corrections. Returns what became of every fix.
    fn fly(
        seed: u64,
        setup: &Setup,
        mut observe: impl FnMut(usize, &Estimator, &ErrorVector),
    ) -> Vec<Correction> {
        let mut outcomes = Vec::new();
        let c = setup.config;
        let (h, g) = (1.0 / c.rate_hz, c.gravity);
        let mut n = Normals::new(seed);
        let t0 = truth(0.0, g);
        let mut bg = n.vector(c.gyro_bias_sd);
        let mut ba = n.vector(c.accel_bias_sd);
        let q0 = rotation::multiply(&t0.q, &rotation::exp(&n.vector(c.initial_attitude_sd)));
        let eta0 = rotation::euler_of_matrix(&rotation::matrix(&q0));
        let p0 = t0.p + n.vector(c.initial_position_sd);
        let v0 = t0.v + n.vector(c.initial_velocity_sd);
        let initial = State::from_column_slice(&[
            p0[0], p0[1], p0[2], eta0[0], eta0[1], eta0[2], v0[0], v0[1], v0[2], 0.0, 0.0, 0.0,
        ]);
        let mut est = Estimator::new(&setup.filter.unwrap_or(c), &initial).unwrap();
        let mut pending: Vec<(usize, PositionSample)> = Vec::new();
        let periods = (setup.duration * c.rate_hz).round() as usize;
        for k in 1..=periods {
            let t = k as f64 * h;
            bg += n.vector(c.gyro_bias_walk * h.sqrt());
            ba += n.vector(c.accel_bias_walk * h.sqrt());
            let (w, f) = mean_imu(t - h, h, g);
            let sd_g = c.gyro_noise * c.rate_hz.sqrt();
            let sd_a = c.accel_noise * c.rate_hz.sqrt();
            let gyro = w + bg + n.vector(sd_g);
            let accel = f + ba + n.vector(sd_a);
            est.predict(&ImuSample {
                gyro: gyro.into(),
                accel: accel.into(),
            })
            .unwrap();
            let now = truth(t, g);
            let dropped = setup.dropout.is_some_and(|(a, b)| t >= a && t < b);
            if k % setup.fix_every == 0 && !dropped {
                let pos = now.p + n.vector(c.position_sd);
                let q = rotation::multiply(&now.q, &rotation::exp(&n.vector(c.attitude_sd)));
                let att = rotation::euler_of_matrix(&rotation::matrix(&q));
                let gps = setup.gps;
                pending.push((
                    k + setup.latency,
                    PositionSample {
                        position: pos.into(),
                        attitude: setup.with_attitude.then_some(att.into()),
                        velocity: gps.then(|| (now.v + n.vector(c.velocity_sd)).into()),
                        yaw: gps.then(|| {
                            rotation::euler_of_matrix(&rotation::matrix(&now.q))[2]
                                + c.yaw_sd * n.next()
                        }),
                        age: if setup.with_age {
                            setup.latency as f64 * h
                        } else {
                            0.0
                        },
                    },
                ));
            }
            while pending.first().is_some_and(|(due, _)| *due == k) {
                let (_, sample) = pending.remove(0);
                outcomes.push(est.correct(&sample).unwrap());
            }
            let e = error(&est, &now.p, &now.v, &now.q, &bg, &ba);
            observe(k, &est, &e);
        }
        outcomes
    }

    /// `e^T P^-1 e`.
    fn nees(est: &Estimator, e: &ErrorVector) -> f64 {
        e.dot(&est.covariance().cholesky().unwrap().solve(e))
    }

    const RUNS: usize = 50;

    /// The ensemble-averaged NEES of 50 runs at the checked times (every 0.25 s from 1 s).
    fn averaged_nees(setup: &Setup) -> Vec<f64> {
        let every = (0.25 * setup.config.rate_hz) as usize;
        let first = setup.config.rate_hz as usize;
        let checks = (setup.duration * setup.config.rate_hz) as usize / every;
        let mut sums = std::vec![0.0; checks + 1];
        for run in 0..RUNS {
            fly(derive_seed(2024, run as u64), setup, |k, est, e| {
                if k >= first && k % every == 0 {
                    sums[k / every] += nees(est, e) / RUNS as f64;
                }
            });
        }
        sums.into_iter().skip(first / every).collect()
    }

    /// The two-sided 95 % interval of the average of 50 chi-square(15) variables.
    fn nees_bounds() -> (f64, f64) {
        let dof = RUNS * ERROR_STATES;
        (
            chi_square::quantile_upper(0.975, dof) / RUNS as f64,
            chi_square::quantile_upper(0.025, dof) / RUNS as f64,
        )
    }

    #[test]
    fn the_filter_is_consistent_over_50_flights() {
        // 50 flights of 3 s at 500 Hz, mocap (position and attitude) at 100 Hz, 10 ms late:
        // the ensemble-averaged NEES at every 0.25 s from 1 s, and its time average.
        let (lo, hi) = nees_bounds();
        let nees = averaged_nees(&Setup::default());
        let mean = nees.iter().sum::<f64>() / nees.len() as f64;
        let inside = nees.iter().filter(|v| (lo..=hi).contains(*v)).count();
        std::println!("NEES {nees:.2?} mean {mean:.3} bounds [{lo:.3}, {hi:.3}]");
        assert!((lo..=hi).contains(&mean), "time-averaged NEES {mean}");
        assert!(
            inside as f64 >= 0.9 * nees.len() as f64,
            "{inside} of {}",
            nees.len()
        );
    }

    #[test]
    fn an_overconfident_filter_fails_the_same_test() {
        // The check can fail: a filter that believes its IMU ten times less noisy than it is
        // (Q / 100) is outside the bounds.
        let (_, hi) = nees_bounds();
        let truth = EstimatorConfig::default();
        let setup = Setup {
            duration: 1.5,
            filter: Some(EstimatorConfig {
                gyro_noise: truth.gyro_noise / 10.0,
                accel_noise: truth.accel_noise / 10.0,
                ..truth
            }),
            ..Setup::default()
        };
        let nees = averaged_nees(&setup);
        let mean = nees.iter().sum::<f64>() / nees.len() as f64;
        std::println!("overconfident NEES {nees:.2?}");
        assert!(mean > 2.0 * hi, "time-averaged NEES {mean}");
    }

    #[test]
    fn the_gyro_bias_converges_to_the_simulated_one() {
        let setup = Setup::default();
        let prior = setup.config.gyro_bias_sd;
        let (mut sq, mut sd) = (0.0, 0.0);
        let runs = 10;
        for run in 0..runs {
            let last = (setup.duration * setup.config.rate_hz) as usize;
            fly(derive_seed(7, run), &setup, |k, est, e| {
                if k == last {
                    sq += (e[BG] * e[BG] + e[BG + 1] * e[BG + 1] + e[BG + 2] * e[BG + 2]) / 3.0;
                    sd += est.sd(BG + 2) / runs as f64;
                }
            });
        }
        let rms = (sq / runs as f64).sqrt();
        std::println!("gyro bias error rms {rms:.2e} rad/s, sd {sd:.2e}, prior {prior:.2e}");
        assert!(rms < prior / 20.0, "rms {rms}");
        assert!(sd < prior / 20.0 && rms < 2.0 * sd, "sd {sd}");
    }

    /// An estimator part-way through the default flight, at rest between fixes, and the truth.
    fn mid_flight(seed: u64, duration: f64) -> (Estimator, Setup) {
        let setup = Setup {
            duration,
            ..Setup::default()
        };
        let mut last = None;
        // Rebuild: fly, keeping the final estimator.
        fly(seed, &setup, |_, est, _| last = Some(est.clone()));
        (last.unwrap(), setup)
    }

    #[test]
    fn an_outlier_is_refused_and_moves_nothing() {
        let (mut est, setup) = mid_flight(3, 2.0);
        let now = truth(setup.duration, setup.config.gravity);
        let before = est.state();
        let mut fix = PositionSample {
            position: (now.p + Vector3::new(0.5, 0.0, 0.0)).into(),
            ..PositionSample::default()
        };
        let c = est.correct(&fix).unwrap();
        assert!(!c.accepted && c.nis > c.threshold, "{c:?}");
        let moved = (Vector3::new(est.state()[0], est.state()[1], est.state()[2])
            - Vector3::new(before[0], before[1], before[2]))
        .norm();
        assert!(moved < 5e-3, "moved {moved}");
        assert_eq!(est.state(), before);
        assert_eq!(est.nis(), c.nis);
        // The same sample without the outlier passes.
        fix.position = now.p.into();
        assert!(est.correct(&fix).unwrap().accepted);
        // Without a gate worth the name it would have been taken, and moved the estimate.
        let (mut open, _) = mid_flight(3, 2.0);
        open.thresholds = [f64::INFINITY; MAX_MEASUREMENT + 1];
        fix.position = (now.p + Vector3::new(0.5, 0.0, 0.0)).into();
        assert!(open.correct(&fix).unwrap().accepted);
        assert!((open.state()[0] - before[0]).abs() > 0.01);
    }

    #[test]
    fn a_one_second_dropout_is_flown_through() {
        let setup = Setup {
            duration: 3.5,
            dropout: Some((1.5, 2.5)),
            ..Setup::default()
        };
        let rate = setup.config.rate_hz;
        let (mut sd_before, mut sd_end, mut err_end, mut err_after) = (0.0, 0.0, 0.0, 0.0);
        let mut growing = true;
        let mut last_sd = 0.0;
        let mut nis_max: f64 = 0.0;
        fly(11, &setup, |k, est, e| {
            let t = k as f64 / rate;
            let sd = est.sd(P);
            if (1.52..2.5).contains(&t) {
                growing &= sd >= last_sd;
            }
            if (2.5..2.6).contains(&t) {
                nis_max = nis_max.max(est.nis() / est.thresholds[6]);
            }
            if k == (1.5 * rate) as usize {
                sd_before = sd;
            }
            if k == (2.5 * rate) as usize {
                sd_end = sd;
                err_end = e.fixed_rows::<3>(P).norm();
            }
            if k == (3.5 * rate) as usize {
                err_after = e.fixed_rows::<3>(P).norm();
            }
            last_sd = sd;
        });
        std::println!(
            "dropout: sd {sd_before:.2e} -> {sd_end:.2e} m, error {err_end:.2e} -> {err_after:.2e} m, \
             NIS on re-acquisition <= {nis_max:.2} of the gate"
        );
        assert!(growing, "the covariance shrank during the dropout");
        assert!(sd_end > 10.0 * sd_before);
        assert!(err_end < 3.0 * sd_end * 3f64.sqrt());
        assert!(err_after < 3e-3, "re-converged to {err_after}");
        // The first fixes after the dropout are inside the gate (no refused jump).
        assert!(nis_max < 1.0, "{nis_max}");
    }

    #[test]
    fn a_nan_sample_is_refused_without_a_trace() {
        let (est, _) = mid_flight(5, 1.0);
        let good = ImuSample {
            gyro: [0.1, -0.2, 0.3],
            accel: [0.2, 0.1, 9.7],
        };
        let mut a = est.clone();
        let mut b = est.clone();
        for (field, bad) in [
            (
                "gyro[1]",
                ImuSample {
                    gyro: [0.1, f64::NAN, 0.3],
                    ..good
                },
            ),
            (
                "accel[2]",
                ImuSample {
                    accel: [0.2, 0.1, f64::INFINITY],
                    ..good
                },
            ),
        ] {
            assert_eq!(a.predict(&bad).unwrap_err().field(), field);
            assert_eq!(a, est);
        }
        let mut fix = PositionSample::default();
        fix.position[0] = f64::NAN;
        assert_eq!(a.correct(&fix).unwrap_err().field(), "position[0]");
        fix.position[0] = 0.0;
        fix.yaw = Some(f64::NAN);
        assert_eq!(a.correct(&fix).unwrap_err().field(), "yaw");
        fix.yaw = None;
        fix.velocity = Some([0.0, 0.0, f64::NAN]);
        assert_eq!(a.correct(&fix).unwrap_err().field(), "velocity[2]");
        fix.velocity = None;
        fix.attitude = Some([0.0, f64::NAN, 0.0]);
        assert_eq!(a.correct(&fix).unwrap_err().field(), "attitude[1]");
        fix.attitude = None;
        fix.age = -0.1;
        assert_eq!(a.correct(&fix).unwrap_err().field(), "age");
        fix.age = a.max_age() * 1.01;
        let e = a.correct(&fix).unwrap_err();
        assert_eq!(e.field(), "age");
        assert!(e.to_string().contains("0.51"), "{e}");
        assert_eq!(a, est);
        // And what follows is bit for bit what would have followed without them.
        for _ in 0..10 {
            a.predict(&good).unwrap();
            b.predict(&good).unwrap();
        }
        assert_eq!(a, b);
    }

    #[test]
    fn latency_compensation_beats_taking_the_fix_as_current() {
        // Fixes 10 ms old (5 periods at 500 Hz) at 1 m/s: handled with their age, the position
        // error is several times smaller than when they are taken as current.
        let rms = |with_age: bool| {
            let setup = Setup {
                with_age,
                duration: 2.0,
                ..Setup::default()
            };
            let (mut sum, mut count) = (0.0, 0.0);
            for run in 0..5 {
                fly(derive_seed(99, run), &setup, |k, _, e| {
                    if k > 500 {
                        sum += e.fixed_rows::<3>(P).norm_squared();
                        count += 1.0;
                    }
                });
            }
            (sum / count).sqrt()
        };
        let (with, without) = (rms(true), rms(false));
        std::println!("position rms with age {with:.2e} m, as current {without:.2e} m");
        assert!(without > 5.0 * with, "{with} vs {without}");
    }

    /// GPS-class fixes: position (0.5 m), velocity (0.1 m/s) and yaw (0.05 rad) at 10 Hz,
    /// 200 ms late (100 periods).
    fn gps_setup(with_age: bool) -> Setup {
        let config = EstimatorConfig {
            position_sd: 0.5,
            velocity_sd: 0.1,
            yaw_sd: 0.05,
            initial_position_sd: 0.5,
            ..EstimatorConfig::default()
        };
        Setup {
            config,
            duration: 3.0,
            fix_every: 50,
            latency: 100,
            with_age,
            with_attitude: false,
            gps: true,
            ..Setup::default()
        }
    }

    #[test]
    fn gps_fixes_200_ms_late_are_consistent_and_compensated() {
        // The NIS of every fix from 1 s on, averaged over 10 flights, lies in the two-sided
        // 95 % interval of chi2(n 7) / n; taken as current, the same fixes leave a velocity
        // error 1.5 times larger or more.
        let mut outcomes = Vec::new();
        let (mut sq_with, mut sq_without, mut count) = (0.0, 0.0, 0.0);
        for run in 0..10 {
            let fixes = fly(derive_seed(500, run), &gps_setup(true), |k, _, e| {
                if k > 500 {
                    sq_with += e.fixed_rows::<3>(V).norm_squared();
                    count += 1.0;
                }
            });
            outcomes.extend(fixes.into_iter().skip(5));
            fly(derive_seed(500, run), &gps_setup(false), |k, _, e| {
                if k > 500 {
                    sq_without += e.fixed_rows::<3>(V).norm_squared();
                }
            });
        }
        let n = outcomes.len();
        let mean = outcomes.iter().map(|c| c.nis).sum::<f64>() / n as f64;
        let lo = chi_square::quantile_upper(0.975, 7 * n) / n as f64;
        let hi = chi_square::quantile_upper(0.025, 7 * n) / n as f64;
        let (with, without) = ((sq_with / count).sqrt(), (sq_without / count).sqrt());
        std::println!(
            "GPS: {n} fixes, mean NIS {mean:.3} in [{lo:.3}, {hi:.3}]; velocity rms {with:.3} m/s with age, \
             {without:.3} as current"
        );
        assert!(outcomes.iter().all(|c| c.dof == 7 && c.accepted));
        assert!((lo..=hi).contains(&mean), "mean NIS {mean}");
        assert!(without > 1.5 * with, "{with} vs {without}");
    }

    #[test]
    fn same_inputs_same_bits() {
        let (a, _) = mid_flight(42, 1.0);
        let (b, _) = mid_flight(42, 1.0);
        assert_eq!(a, b);
        assert_eq!(a.state().as_slice(), b.state().as_slice());
    }

    #[test]
    fn the_structured_products_are_the_dense_ones() {
        let q = rotation::from_euler(&Vector3::new(0.3, -0.2, 1.0));
        let step = Step::new(
            &q,
            &Vector3::new(0.5, -1.0, 2.0),
            &Vector3::new(1.0, 0.5, 9.0),
            0.004,
            9.81,
        );
        let m = Covariance::from_fn(|i, j| ((i * 5 + j * 3) % 13) as f64 - 6.0);
        let p = m * m.transpose();
        let f = step.transition();
        assert!((step.times(&m) - f * m).abs().max() < 1e-12);
        assert!((step.propagate(&p) - f * p * f.transpose()).abs().max() < 1e-10);
    }

    #[test]
    fn undoing_rows_inverts_the_transition() {
        let q = rotation::from_euler(&Vector3::new(0.3, -0.2, 1.0));
        let step = Step::new(
            &q,
            &Vector3::new(0.5, -1.0, 2.0),
            &Vector3::new(1.0, 0.5, 9.0),
            0.004,
            9.81,
        );
        let mut rows = Rows::from_fn(|i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        let original = rows;
        step.undo_rows(&mut rows);
        assert!((rows * step.transition() - original).abs().max() < 1e-12);
    }

    #[test]
    fn euler_rates_invert_w() {
        let trig = EulerTrig::new(&Vector3::new(0.4, -0.7, 2.0));
        let rates = Vector3::new(0.3, -1.2, 0.8);
        let back = euler_rates(&trig, &trig.body_rates(&rates));
        assert!((back - rates).abs().max() < 1e-15);
    }

    #[test]
    fn a_yaw_fix_corrects_the_heading_across_the_wrap() {
        let mut initial = State::zeros();
        initial[5] = 3.1;
        let mut est: Estimator = Estimator::new(&EstimatorConfig::default(), &initial).unwrap();
        // True heading -3.1 rad: 0.083 rad away across pi.
        let c = est
            .correct(&PositionSample {
                yaw: Some(-3.1),
                ..PositionSample::default()
            })
            .unwrap();
        assert!(c.accepted && c.dof == 4);
        let psi = est.state()[5];
        let gap = wrap_angle(psi + 3.1).abs();
        assert!(gap < 0.01, "psi {psi}");
    }

    #[test]
    fn the_config_names_the_field_out_of_range() {
        let good = EstimatorConfig::default();
        assert!(good.validate().is_ok());
        let cases = [
            (
                EstimatorConfig {
                    gyro_noise: 0.0,
                    ..good
                },
                "gyro_noise",
            ),
            (
                EstimatorConfig {
                    rate_hz: f64::NAN,
                    ..good
                },
                "rate_hz",
            ),
            (
                EstimatorConfig {
                    accel_bias_walk: -1.0,
                    ..good
                },
                "accel_bias_walk",
            ),
            (
                EstimatorConfig {
                    initial_attitude_sd: f64::INFINITY,
                    ..good
                },
                "initial_attitude_sd",
            ),
            (
                EstimatorConfig {
                    gate: Gate::Sigma(-1.0),
                    ..good
                },
                "gate_sigma",
            ),
            (
                EstimatorConfig {
                    gate: Gate::Probability(1.0),
                    ..good
                },
                "gate_probability",
            ),
        ];
        for (config, field) in cases {
            assert_eq!(config.validate().unwrap_err().field(), field);
            assert!(Estimator::<8>::new(&config, &State::zeros()).is_err());
        }
        // 5 sigma in three dimensions: the chi-square(3) quantile of probability 1 - 5.73e-7.
        let est: Estimator = Estimator::new(&good, &State::zeros()).unwrap();
        assert!((est.thresholds[1] - 25.0).abs() < 1e-9);
        assert!(
            (est.thresholds[3] - 31.8121083486).abs() < 1e-8,
            "{}",
            est.thresholds[3]
        );
    }
}
