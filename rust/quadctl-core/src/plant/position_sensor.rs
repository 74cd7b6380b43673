//! A position sensor at its own rate, with latency, noise, dropouts and outliers
//! (docs/estimation.md, "Sensors"): motion capture (position, optionally the attitude) or a
//! GPS-class receiver (position and velocity, metres of noise).
//!
//! - **When**: the sensor ticks at `n / rate_hz` (`n = 0, 1, ...`); tick `n` is taken at the
//!   first control period `j` at or after it, i.e. at every `j` where
//!   `tick(j) = floor(j rate_hz / f)` (`f` the control rate, computed as
//!   `(j as f64 * rate_hz) / f`: exact when both rates are whole numbers of Hz) advances, and
//!   at `j = 0`. A rate above the control rate is refused.
//! - **Latency**: what is taken at `j` is delivered at `k = j + d`, `d = round(latency f)`,
//!   with `age = d h`: the sample delivered at `t_k` is of the true state at `t_k - age`.
//!   Taken samples wait in a fixed ring of [`MAX_PENDING`] (the most a latency can hold at the
//!   sensor's rate: `ceil((d + 1) rate_hz / f) <= MAX_PENDING`, refused beyond).
//! - **Noise**: position `+ [s_h n0, s_h n1, s_v n2]` and, for a GPS-class receiver, velocity
//!   `+ [v_h n3, v_h n4, v_v n5]` with `n_c = n(seed, S_position + j, c)`; a mocap attitude
//!   `+ s_att n(seed, S_attitude + j, c)` per ZYX Euler angle.
//! - **Dropouts**: a tick taken at `t_j = j h` inside a window `[start, end)` is lost.
//! - **Outliers**: an explicit outlier at `time` adds its `offset` to the position of the
//!   first tick at or after `time` (after the tick before it), if that one is not lost; a
//!   random one, with probability `outlier_probability` per taken sample
//!   (`uniform(seed, 6 (S_draw + j)) < p`), adds `outlier_magnitude` along the unit vector of
//!   `n(seed, S_direction + j, 0..3)`.
//!
//! The streams `S_*` are those of [`super::streams`].

use super::measurements::PositionSample;
use super::streams;
use crate::dynamics::State;
use crate::error::{indexed_fields, non_negative_in, positive, CoreError};
use crate::math::{floor, round, sqrt};
use crate::noise::{standard_normal, uniform};

/// Most explicit dropout windows a sensor has.
pub const MAX_DROPOUTS: usize = 8;
/// Most explicit outliers a sensor has.
pub const MAX_OUTLIERS: usize = 8;
/// Most samples taken and not yet delivered: what bounds the latency.
pub const MAX_PENDING: usize = 32;

/// What the sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PositionKind {
    /// Motion capture: position, and the attitude if `attitude_sd` is given.
    Mocap,
    /// A GPS-class receiver: position and velocity.
    Gps,
}

impl PositionKind {
    pub const NAMES: [&'static str; 2] = ["mocap", "gps"];

    pub fn name(self) -> &'static str {
        match self {
            PositionKind::Mocap => "mocap",
            PositionKind::Gps => "gps",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "mocap" => Some(PositionKind::Mocap),
            "gps" => Some(PositionKind::Gps),
            _ => None,
        }
    }
}

/// An explicit outlier: `offset` (m, world frame) added to the position sample of the first
/// tick at or after `time` (s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outlier {
    pub time: f64,
    pub offset: [f64; 3],
}

/// A position sensor's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionSensor {
    pub kind: PositionKind,
    /// Samples per second (Hz), at most the control rate.
    pub rate_hz: f64,
    /// How old a sample is when it is delivered (s), rounded to whole control periods.
    pub latency: f64,
    /// Position noise standard deviation in x and y (m).
    pub horizontal_sd: f64,
    /// Position noise standard deviation in z (m).
    pub vertical_sd: f64,
    /// Velocity noise standard deviation in x and y (m/s); GPS-class only (0 for mocap).
    pub velocity_horizontal_sd: f64,
    /// Velocity noise standard deviation in z (m/s); GPS-class only (0 for mocap).
    pub velocity_vertical_sd: f64,
    /// Mocap only: the attitude is measured, with this standard deviation per ZYX Euler
    /// angle (rad); `None`: position only.
    pub attitude_sd: Option<f64>,
    /// Windows `[start, end)` (s) without samples: the first `dropout_count` are used.
    pub dropouts: [[f64; 2]; MAX_DROPOUTS],
    pub dropout_count: usize,
    /// Explicit outliers: the first `outlier_count` are used.
    pub outliers: [Outlier; MAX_OUTLIERS],
    pub outlier_count: usize,
    /// Probability that a taken sample is a random outlier, in `[0, 1]`.
    pub outlier_probability: f64,
    /// How far a random outlier is off (m).
    pub outlier_magnitude: f64,
    pub seed: u64,
}

const DROPOUT_FIELDS: [&str; MAX_DROPOUTS] =
    indexed_fields!("sensors.position_sensor.dropouts"; 0, 1, 2, 3, 4, 5, 6, 7);
const OUTLIER_FIELDS: [&str; MAX_OUTLIERS] =
    indexed_fields!("sensors.position_sensor.outliers"; 0, 1, 2, 3, 4, 5, 6, 7);

impl PositionSensor {
    /// A Vicon/OptiTrack-class motion capture system: 100 Hz, 10 ms to the vehicle, 0.5 mm
    /// and 1 mrad of noise (docs/estimation.md gives the sources).
    pub const MOCAP: PositionSensor = PositionSensor {
        kind: PositionKind::Mocap,
        rate_hz: 100.0,
        latency: 0.01,
        horizontal_sd: 5e-4,
        vertical_sd: 5e-4,
        velocity_horizontal_sd: 0.0,
        velocity_vertical_sd: 0.0,
        attitude_sd: Some(1e-3),
        dropouts: [[0.0; 2]; MAX_DROPOUTS],
        dropout_count: 0,
        outliers: [Outlier {
            time: 0.0,
            offset: [0.0; 3],
        }; MAX_OUTLIERS],
        outlier_count: 0,
        outlier_probability: 0.0,
        outlier_magnitude: 0.0,
        seed: 0,
    };

    /// A u-blox M8/M9-class GPS receiver: 10 Hz, 110 ms delay (PX4's `EKF2_GPS_DELAY`),
    /// 1.5 m horizontal and 3 m vertical, 0.1 m/s horizontal and 0.2 m/s vertical.
    pub const GPS: PositionSensor = PositionSensor {
        kind: PositionKind::Gps,
        rate_hz: 10.0,
        latency: 0.11,
        horizontal_sd: 1.5,
        vertical_sd: 3.0,
        velocity_horizontal_sd: 0.1,
        velocity_vertical_sd: 0.2,
        attitude_sd: None,
        ..Self::MOCAP
    };

    /// The dropout windows in use.
    pub fn dropout_windows(&self) -> &[[f64; 2]] {
        &self.dropouts[..self.dropout_count.min(MAX_DROPOUTS)]
    }

    /// The explicit outliers in use.
    pub fn explicit_outliers(&self) -> &[Outlier] {
        &self.outliers[..self.outlier_count.min(MAX_OUTLIERS)]
    }

    /// This sensor with `windows` as its dropouts, or the count refused.
    pub fn with_dropouts(mut self, windows: &[[f64; 2]]) -> Result<Self, CoreError> {
        count(
            "sensors.position_sensor.dropouts",
            "windows",
            MAX_DROPOUTS,
            windows.len(),
        )?;
        self.dropouts = [[0.0; 2]; MAX_DROPOUTS];
        self.dropouts[..windows.len()].copy_from_slice(windows);
        self.dropout_count = windows.len();
        Ok(self)
    }

    /// This sensor with `outliers` as its explicit outliers, or the count refused.
    pub fn with_outliers(mut self, outliers: &[Outlier]) -> Result<Self, CoreError> {
        count(
            "sensors.position_sensor.outliers",
            "outliers",
            MAX_OUTLIERS,
            outliers.len(),
        )?;
        self.outliers = [Outlier::default(); MAX_OUTLIERS];
        self.outliers[..outliers.len()].copy_from_slice(outliers);
        self.outlier_count = outliers.len();
        Ok(self)
    }

    /// Every range that does not depend on the control rate, each field named:
    /// rate finite and `> 0`, latency, standard deviations and magnitude finite and `>= 0`,
    /// probability in `[0, 1]`, dropout windows `0 <= start < end` finite, outlier times
    /// finite and `>= 0` with finite offsets, the lists within their capacity, velocity noise
    /// only for a GPS-class receiver and attitude only for motion capture.
    pub fn validate(&self) -> Result<Self, CoreError> {
        positive("sensors.position_sensor.rate_hz", self.rate_hz)?;
        non_negative_in(
            "sensors.position_sensor.latency",
            self.latency,
            "finite and >= 0 s",
        )?;
        non_negative_in(
            "sensors.position_sensor.horizontal_sd",
            self.horizontal_sd,
            "finite and >= 0 m",
        )?;
        non_negative_in(
            "sensors.position_sensor.vertical_sd",
            self.vertical_sd,
            "finite and >= 0 m",
        )?;
        non_negative_in(
            "sensors.position_sensor.velocity_horizontal_sd",
            self.velocity_horizontal_sd,
            "finite and >= 0 m/s",
        )?;
        non_negative_in(
            "sensors.position_sensor.velocity_vertical_sd",
            self.velocity_vertical_sd,
            "finite and >= 0 m/s",
        )?;
        if let Some(sd) = self.attitude_sd {
            non_negative_in(
                "sensors.position_sensor.attitude_sd",
                sd,
                "finite and >= 0 rad",
            )?;
        }
        match self.kind {
            PositionKind::Mocap => {
                for (field, v) in [
                    (
                        "sensors.position_sensor.velocity_horizontal_sd",
                        self.velocity_horizontal_sd,
                    ),
                    (
                        "sensors.position_sensor.velocity_vertical_sd",
                        self.velocity_vertical_sd,
                    ),
                ] {
                    if v != 0.0 {
                        return Err(CoreError::Refused {
                            field,
                            why: "motion capture measures no velocity: 0 unless kind = \"gps\"",
                        });
                    }
                }
            }
            PositionKind::Gps => {
                if self.attitude_sd.is_some() {
                    return Err(CoreError::Refused {
                        field: "sensors.position_sensor.attitude_sd",
                        why: "a GPS-class receiver measures no attitude: only kind = \"mocap\" has one",
                    });
                }
            }
        }
        let p = self.outlier_probability;
        if !(0.0..=1.0).contains(&p) {
            return Err(CoreError::OutOfRange {
                field: "sensors.position_sensor.outlier_probability",
                value: p,
                allowed: "in [0, 1]",
            });
        }
        non_negative_in(
            "sensors.position_sensor.outlier_magnitude",
            self.outlier_magnitude,
            "finite and >= 0 m",
        )?;
        count(
            "sensors.position_sensor.dropouts",
            "windows",
            MAX_DROPOUTS,
            self.dropout_count,
        )?;
        count(
            "sensors.position_sensor.outliers",
            "outliers",
            MAX_OUTLIERS,
            self.outlier_count,
        )?;
        for (i, [start, end]) in self.dropout_windows().iter().copied().enumerate() {
            let ok = start.is_finite() && end.is_finite() && start >= 0.0 && end > start;
            if !ok {
                return Err(CoreError::OutOfRange {
                    field: DROPOUT_FIELDS[i],
                    value: if start.is_finite() && start >= 0.0 {
                        end
                    } else {
                        start
                    },
                    allowed: "a window [start, end) with 0 <= start < end, both finite (s)",
                });
            }
        }
        for (i, o) in self.explicit_outliers().iter().enumerate() {
            non_negative_in(
                OUTLIER_FIELDS[i],
                o.time,
                "an outlier time finite and >= 0 s",
            )?;
            for v in o.offset {
                if !v.is_finite() {
                    return Err(CoreError::OutOfRange {
                        field: OUTLIER_FIELDS[i],
                        value: v,
                        allowed: "an outlier offset of finite components (m)",
                    });
                }
            }
        }
        Ok(*self)
    }

    /// The rules against the control rate `rate_hz`: the sensor's rate at most the control
    /// rate, the latency at most what [`MAX_PENDING`] samples hold at the sensor's rate.
    pub fn check_rate(&self, rate_hz: f64) -> Result<Self, CoreError> {
        if self.rate_hz > rate_hz {
            return Err(CoreError::AboveLimit {
                field: "sensors.position_sensor.rate_hz",
                value: self.rate_hz,
                what: "the control rate rate_hz",
                limit: rate_hz,
                unit: "Hz",
            });
        }
        let limit = self.max_latency_periods(rate_hz) as f64 / rate_hz;
        if self.latency > limit {
            return Err(CoreError::AboveLimit {
                field: "sensors.position_sensor.latency",
                value: self.latency,
                what: "what the sensor's 32 pending samples hold at its rate",
                limit,
                unit: "s",
            });
        }
        Ok(*self)
    }

    /// The longest delay in control periods, `d <= MAX_PENDING f / rate_hz - 1`: a window of
    /// `d + 1` control periods then holds at most `MAX_PENDING` ticks.
    pub fn max_latency_periods(&self, rate_hz: f64) -> u64 {
        let d = floor(MAX_PENDING as f64 * rate_hz / self.rate_hz) - 1.0;
        d.max(0.0) as u64
    }

    /// The delay `d = round(latency rate_hz)` in control periods.
    pub fn delay_periods(&self, rate_hz: f64) -> u64 {
        round(self.latency * rate_hz) as u64
    }

    /// `floor(j rate / f)`: which tick control period `j` is in.
    #[inline]
    fn tick(&self, j: u64, rate_hz: f64) -> f64 {
        floor(j as f64 * self.rate_hz / rate_hz)
    }

    /// Whether the sensor takes a sample (or would, but for a dropout) at control period `j`.
    pub fn ticks_at(&self, j: u64, rate_hz: f64) -> bool {
        j == 0 || self.tick(j, rate_hz) > self.tick(j - 1, rate_hz)
    }

    /// Whether `t` is inside a dropout window.
    pub fn dropped_at(&self, t: f64) -> bool {
        self.dropout_windows()
            .iter()
            .any(|[start, end]| *start <= t && t < *end)
    }
}

fn count(field: &'static str, what: &'static str, max: usize, got: usize) -> Result<(), CoreError> {
    if got > max {
        return Err(CoreError::WrongCount {
            field,
            what,
            min: 0,
            max,
            got,
        });
    }
    Ok(())
}

/// A sample taken at control period `j`, noise and outliers applied: position, velocity,
/// attitude (the last two zero when not measured).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Taken {
    j: u64,
    values: [f64; 9],
}

/// What a position sensor keeps between periods: the samples taken and not yet delivered (a
/// fixed ring of [`MAX_PENDING`]) and the last tick (for the explicit outliers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionQueue {
    ring: [Taken; MAX_PENDING],
    head: usize,
    len: usize,
    last_tick: Option<u64>,
}

impl Default for PositionQueue {
    fn default() -> Self {
        Self {
            ring: [Taken {
                j: 0,
                values: [0.0; 9],
            }; MAX_PENDING],
            head: 0,
            len: 0,
            last_tick: None,
        }
    }
}

impl PositionQueue {
    /// Samples taken and not yet delivered.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Control period `k` of `sensor` at control rate `rate_hz`, the true state `now` at
    /// `t_k`: take a sample if the sensor ticks here (and is not in a dropout), then deliver
    /// the one taken `d` periods ago, if any.
    pub fn step(
        &mut self,
        sensor: &PositionSensor,
        k: u64,
        now: &State,
        rate_hz: f64,
    ) -> Option<PositionSample> {
        let h = 1.0 / rate_hz;
        if sensor.ticks_at(k, rate_hz) {
            let t = k as f64 * h;
            let previous = self.last_tick.map(|j| j as f64 * h);
            self.last_tick = Some(k);
            if !sensor.dropped_at(t) && self.len < MAX_PENDING {
                let values = take(sensor, k, t, previous, now);
                let tail = (self.head + self.len) % MAX_PENDING;
                self.ring[tail] = Taken { j: k, values };
                self.len += 1;
            }
        }
        let d = sensor.delay_periods(rate_hz);
        if self.len == 0 || self.ring[self.head].j + d != k {
            return None;
        }
        let Taken { values: v, .. } = self.ring[self.head];
        self.head = (self.head + 1) % MAX_PENDING;
        self.len -= 1;
        Some(PositionSample {
            position: [v[0], v[1], v[2]],
            velocity: (sensor.kind == PositionKind::Gps).then_some([v[3], v[4], v[5]]),
            attitude: sensor.attitude_sd.map(|_| [v[6], v[7], v[8]]),
            yaw: None,
            age: d as f64 * h,
        })
    }
}

/// The sample `sensor` takes of `now` at control period `j` (time `t`), the previous tick at
/// `previous` (s): noise, then the outliers.
fn take(sensor: &PositionSensor, j: u64, t: f64, previous: Option<f64>, now: &State) -> [f64; 9] {
    let seed = sensor.seed;
    let mut v = [0.0; 9];
    v[..3].copy_from_slice(&now.as_slice()[..3]);
    let sd = [
        sensor.horizontal_sd,
        sensor.horizontal_sd,
        sensor.vertical_sd,
        sensor.velocity_horizontal_sd,
        sensor.velocity_horizontal_sd,
        sensor.velocity_vertical_sd,
    ];
    let channels = if sensor.kind == PositionKind::Gps {
        v[3..6].copy_from_slice(&now.as_slice()[6..9]);
        6
    } else {
        3
    };
    for c in 0..channels {
        if sd[c] != 0.0 {
            v[c] += sd[c] * standard_normal(seed, streams::POSITION_NOISE + j, c);
        }
    }
    if let Some(sd) = sensor.attitude_sd {
        v[6..9].copy_from_slice(&now.as_slice()[3..6]);
        if sd != 0.0 {
            for c in 0..3 {
                v[6 + c] += sd * standard_normal(seed, streams::ATTITUDE_NOISE + j, c);
            }
        }
    }
    for o in sensor.explicit_outliers() {
        if previous.is_none_or(|p| p < o.time) && o.time <= t {
            for (x, d) in v.iter_mut().zip(o.offset) {
                *x += d;
            }
        }
    }
    let p = sensor.outlier_probability;
    if p > 0.0 && uniform(seed, 6 * (streams::OUTLIER_DRAW + j)) < p {
        let n: [f64; 3] =
            core::array::from_fn(|c| standard_normal(seed, streams::OUTLIER_DIRECTION + j, c));
        let norm = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if norm > 0.0 {
            for c in 0..3 {
                v[c] += sensor.outlier_magnitude * n[c] / norm;
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A state whose position is `[k, 2k, 3k]`, attitude `[k, -k, 0.5 k] / 1000` and velocity
    /// `[-k, 0, k]`: every period tells which it is.
    fn state(k: u64) -> State {
        let x = k as f64;
        let mut s = State::zeros();
        s.as_mut_slice()[..9].copy_from_slice(&[
            x,
            2.0 * x,
            3.0 * x,
            x * 1e-3,
            -x * 1e-3,
            0.5 * x * 1e-3,
            -x,
            0.0,
            x,
        ]);
        s
    }

    fn quiet(kind: PositionKind) -> PositionSensor {
        PositionSensor {
            kind,
            horizontal_sd: 0.0,
            vertical_sd: 0.0,
            velocity_horizontal_sd: 0.0,
            velocity_vertical_sd: 0.0,
            attitude_sd: (kind == PositionKind::Mocap).then_some(0.0),
            ..PositionSensor::MOCAP
        }
    }

    /// Every (k, sample) of `sensor` over `n` periods at `rate_hz`.
    fn run(sensor: &PositionSensor, rate_hz: f64, n: u64) -> std::vec::Vec<(u64, PositionSample)> {
        let mut q = PositionQueue::default();
        (0..n)
            .filter_map(|k| q.step(sensor, k, &state(k), rate_hz).map(|s| (k, s)))
            .collect()
    }

    #[test]
    fn the_rate_gives_one_sample_a_tick() {
        let sensor = PositionSensor {
            latency: 0.0,
            ..quiet(PositionKind::Mocap)
        };
        let got = run(&sensor, 1000.0, 1000);
        assert_eq!(got.len(), 100);
        assert!(got
            .iter()
            .enumerate()
            .all(|(i, (k, _))| *k == 10 * i as u64));
        // 120 Hz at 500 Hz: ticks at the first period at or after n / 120 s.
        let sensor = PositionSensor {
            rate_hz: 120.0,
            latency: 0.0,
            ..quiet(PositionKind::Mocap)
        };
        let got = run(&sensor, 500.0, 500);
        assert_eq!(got.len(), 120);
        for (n, (k, _)) in got.iter().enumerate() {
            let want = (n as f64 * 500.0 / 120.0).ceil() as u64;
            assert_eq!(*k, want, "tick {n}");
        }
    }

    #[test]
    fn the_latency_delivers_the_state_of_round_latency_over_h_periods_ago() {
        for (latency, d) in [(0.0104, 10u64), (0.0156, 16), (0.11, 110), (0.0, 0)] {
            let sensor = PositionSensor {
                kind: PositionKind::Gps,
                latency,
                attitude_sd: None,
                ..quiet(PositionKind::Gps)
            };
            let got = run(&sensor, 1000.0, 600);
            assert!(!got.is_empty());
            for (k, s) in &got {
                let j = k - d;
                assert_eq!(
                    s.position,
                    [j as f64, 2.0 * j as f64, 3.0 * j as f64],
                    "k {k}"
                );
                assert_eq!(s.velocity, Some([-(j as f64), 0.0, j as f64]));
                assert_eq!(s.attitude, None);
                assert_eq!(s.age, d as f64 / 1000.0);
                assert_eq!(j % 10, 0, "taken on a tick");
            }
        }
        // Mocap: position and attitude, no velocity.
        let got = run(&quiet(PositionKind::Mocap), 1000.0, 100);
        let (k, s) = got[0];
        assert_eq!(k, 10);
        assert_eq!(s.position, [0.0; 3]);
        assert_eq!(s.attitude, Some([0.0; 3]));
        assert_eq!(s.velocity, None);
        assert_eq!(got[1].1.attitude, Some([10e-3, -10e-3, 5e-3]));
    }

    #[test]
    fn a_dropout_window_has_no_samples_and_an_outlier_lands_on_its_sample() {
        let sensor = quiet(PositionKind::Mocap)
            .with_dropouts(&[[0.2, 0.35]])
            .unwrap()
            .with_outliers(&[
                Outlier {
                    time: 0.405,
                    offset: [1.0, -2.0, 0.5],
                },
                Outlier {
                    time: 0.3,
                    offset: [9.0; 3],
                },
            ])
            .unwrap();
        let got = run(&sensor, 1000.0, 1000);
        let d = 10;
        for (k, s) in &got {
            let t = (k - d) as f64 / 1000.0;
            assert!(!(0.2..0.35).contains(&t), "a sample of {t} s");
            let j = (k - d) as f64;
            let offset = if (k - d) == 410 {
                [1.0, -2.0, 0.5]
            } else {
                [0.0; 3]
            };
            assert_eq!(
                s.position,
                [j + offset[0], 2.0 * j + offset[1], 3.0 * j + offset[2]],
                "k {k}"
            );
        }
        // Ticks 0, 10, ..., 980 are delivered within the 1000 periods: 99, less the 15 lost
        // (200 to 340); the outlier at 0.3 s fell in the dropout.
        assert_eq!(got.len(), 84);
    }

    #[test]
    fn the_noise_has_its_standard_deviations() {
        // 20 000 samples: the variance's relative spread is sqrt(2 / n) = 1 %, 5 % is five.
        let sensor = PositionSensor {
            rate_hz: 1000.0,
            latency: 0.0,
            seed: 9,
            ..PositionSensor::GPS
        };
        let n = 20_000u64;
        let mut q = PositionQueue::default();
        let s = State::zeros();
        let mut sq = [0.0; 6];
        for k in 0..n {
            let m = q.step(&sensor, k, &s, 1000.0).unwrap();
            let v = m.velocity.unwrap();
            for c in 0..3 {
                sq[c] += m.position[c] * m.position[c];
                sq[3 + c] += v[c] * v[c];
            }
        }
        let sd = [1.5, 1.5, 3.0, 0.1, 0.1, 0.2];
        for c in 0..6 {
            let ratio = sq[c] / n as f64 / (sd[c] * sd[c]);
            assert!(
                (ratio - 1.0).abs() < 5.0 * sqrt(2.0 / n as f64),
                "{c}: {ratio}"
            );
        }
    }

    #[test]
    fn random_outliers_come_at_their_rate_and_magnitude() {
        // p = 0.1 over 10 000 samples: 1000 expected, binomial sd 30; 150 is five of them.
        let sensor = PositionSensor {
            rate_hz: 1000.0,
            latency: 0.0,
            outlier_probability: 0.1,
            outlier_magnitude: 2.0,
            seed: 4,
            ..quiet(PositionKind::Mocap)
        };
        let mut q = PositionQueue::default();
        let s = State::zeros();
        let mut count = 0;
        for k in 0..10_000 {
            let m = q.step(&sensor, k, &s, 1000.0).unwrap();
            let r = sqrt(m.position.iter().map(|x| x * x).sum::<f64>());
            if r != 0.0 {
                assert!((r - 2.0).abs() < 1e-12);
                count += 1;
            }
        }
        assert!((count as i64 - 1000).abs() < 150, "{count}");
    }

    #[test]
    fn the_same_seed_gives_the_same_bits_and_another_seed_others() {
        let a = run(
            &PositionSensor {
                seed: 1,
                ..PositionSensor::GPS
            },
            500.0,
            2000,
        );
        assert_eq!(
            a,
            run(
                &PositionSensor {
                    seed: 1,
                    ..PositionSensor::GPS
                },
                500.0,
                2000
            )
        );
        let b = run(
            &PositionSensor {
                seed: 2,
                ..PositionSensor::GPS
            },
            500.0,
            2000,
        );
        assert_eq!(a.len(), b.len());
        assert!(a
            .iter()
            .zip(&b)
            .all(|(x, y)| x.0 == y.0 && x.1.position != y.1.position));
    }

    #[test]
    fn bad_parameters_are_refused_naming_the_field() {
        let field = |s: PositionSensor| s.validate().unwrap_err().field();
        let m = PositionSensor::MOCAP;
        assert_eq!(
            field(PositionSensor { rate_hz: 0.0, ..m }),
            "sensors.position_sensor.rate_hz"
        );
        assert_eq!(
            field(PositionSensor { latency: -0.1, ..m }),
            "sensors.position_sensor.latency"
        );
        assert_eq!(
            field(PositionSensor {
                vertical_sd: f64::NAN,
                ..m
            }),
            "sensors.position_sensor.vertical_sd"
        );
        assert_eq!(
            field(PositionSensor {
                velocity_vertical_sd: 0.1,
                ..m
            }),
            "sensors.position_sensor.velocity_vertical_sd"
        );
        assert_eq!(
            field(PositionSensor {
                attitude_sd: Some(0.1),
                ..PositionSensor::GPS
            }),
            "sensors.position_sensor.attitude_sd"
        );
        assert_eq!(
            field(PositionSensor {
                outlier_probability: 1.5,
                ..m
            }),
            "sensors.position_sensor.outlier_probability"
        );
        assert_eq!(
            field(m.with_dropouts(&[[0.0, 1.0], [2.0, 2.0]]).unwrap()),
            "sensors.position_sensor.dropouts[1]"
        );
        let bad = Outlier {
            time: 1.0,
            offset: [0.0, f64::INFINITY, 0.0],
        };
        assert_eq!(
            field(m.with_outliers(&[bad]).unwrap()),
            "sensors.position_sensor.outliers[0]"
        );
        let e = m.with_dropouts(&[[0.0, 1.0]; 9]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "sensors.position_sensor.dropouts must have between 0 and 8 windows, got 9"
        );
        // Against the control rate.
        let e = PositionSensor {
            rate_hz: 600.0,
            ..m
        }
        .check_rate(500.0)
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "sensors.position_sensor.rate_hz must be at most the control rate rate_hz (500 Hz), got 600"
        );
        // 100 Hz at 1 kHz: 32 pending samples hold 319 periods.
        assert_eq!(m.max_latency_periods(1000.0), 319);
        assert!(PositionSensor {
            latency: 0.319,
            ..m
        }
        .check_rate(1000.0)
        .is_ok());
        let e = PositionSensor { latency: 0.32, ..m }
            .check_rate(1000.0)
            .unwrap_err();
        assert_eq!(e.field(), "sensors.position_sensor.latency");
        assert!(e.to_string().contains("(0.319 s)"), "{e}");
    }

    #[test]
    fn the_longest_latency_fills_the_ring_without_losing_a_sample() {
        for (rate, sensor_rate) in [
            (1000.0, 1000.0),
            (500.0, 120.0),
            (1000.0, 300.0),
            (250.0, 7.0),
        ] {
            let sensor = PositionSensor {
                rate_hz: sensor_rate,
                ..quiet(PositionKind::Mocap)
            };
            let d = sensor.max_latency_periods(rate);
            let sensor = PositionSensor {
                latency: d as f64 / rate,
                ..sensor
            };
            assert!(sensor.check_rate(rate).is_ok());
            let n = 4 * d + 100;
            let got = run(&sensor, rate, n);
            let ticks = (0..n - d).filter(|j| sensor.ticks_at(*j, rate)).count();
            assert_eq!(got.len(), ticks, "{rate} {sensor_rate}");
        }
    }
}
