//! Flight metrics computed while the flight runs (docs/metrics.md), so that a batch can keep
//! metrics only and still measure every sample at the full control rate. Allocation-free.
//!
//! The definitions are those of `quadctl.metrics.compute_metrics` (numpy, over recorded
//! arrays); the Python tests hold the two to agreement. One difference is structural: the
//! steady-state window is `[duration - final_window, duration]` of the planned flight, so for a
//! flight that diverged before the window opened the steady-state metrics are NaN.

use crate::closed_loop::{Flight, Recorder, Sample};
use crate::dynamics::{EulerTrig, State};
use crate::math::{sincos_lanes, sqrt};
use crate::mixer::Layout;
use crate::params::QuadParams;
use crate::plant::rotors::{demanded_squared_speeds, signed_speeds};

/// A rotor command within this share of `omega_max` of a speed limit sits at that limit.
pub const AT_LIMIT_TOLERANCE: f64 = 1e-9;

/// The squared rotor speeds `u = [T, tau]` needs at the attitude of state `x`, bit for bit
/// [`demanded_squared_speeds`] at `EulerTrig::new(attitude(x))`: `M_b = W^-T tau` involves roll
/// and pitch only, so only their sines and cosines are computed (the same `sincos_lanes` pair
/// `EulerTrig::new` evaluates), not the yaw's.
#[inline]
pub fn demanded_squared_speeds_at(
    layout: Layout,
    u: &[f64; 4],
    x: &State,
    p: &QuadParams,
) -> [f64; 4] {
    let ([sf, st], [cf, ct]) = sincos_lanes([x[3], x[4]]);
    // `tau_to_body_moment` reads no yaw term.
    let trig = EulerTrig {
        sf,
        cf,
        st,
        ct,
        sp: f64::NAN,
        cp: f64::NAN,
    };
    demanded_squared_speeds(layout, u, &trig, p)
}

/// The largest `v` with `sqrt(v) <= x`, so that for every `v >= 0` (and NaN)
/// `v <= square_at_most(x)` is exactly `sqrt(v) <= x` (`sqrt` is correctly rounded, hence
/// monotonic): `-inf` for `x < 0` (no `v >= 0` qualifies), NaN for NaN.
fn square_at_most(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x < 0.0 {
        return f64::NEG_INFINITY;
    }
    if x == f64::INFINITY {
        return f64::INFINITY;
    }
    let mut v = x * x;
    while sqrt(v) > x {
        v = v.next_down();
    }
    while sqrt(v.next_up()) <= x {
        v = v.next_up();
    }
    v
}

/// The smallest `v >= 0` with `sqrt(v) >= x` for a finite `x > 0`, so that for every `v`
/// (and NaN) `v >= square_at_least(x)` is exactly `sqrt(v) >= x`.
fn square_at_least(x: f64) -> f64 {
    debug_assert!(x > 0.0 && x.is_finite());
    let mut v = x * x;
    while sqrt(v) < x {
        v = v.next_up();
    }
    while sqrt(v.next_down()) >= x {
        v = v.next_down();
    }
    v
}

/// What the rotor metrics compare a speed command against: the "at a limit" thresholds on the
/// speed (rad/s), and, for the ideal plant (whose speed commands are the signed square roots
/// of the demanded squared speeds, [`signed_speeds`]), the same thresholds on the squared
/// speed, so that no square root is taken per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SpeedThresholds {
    /// A command `c <= at_min` sits at the lower limit.
    at_min: f64,
    /// A command `c >= at_max` sits at the upper limit.
    at_max: f64,
    /// `signed_speeds(w) <= at_min` exactly when `w <= at_min_squared`, and
    /// `signed_speeds(w) >= at_max` exactly when `w >= at_max_squared`; `None` when the limits
    /// are not both positive and finite (not a valid vehicle), where the square roots are
    /// taken.
    squared: Option<(f64, f64)>,
}

impl SpeedThresholds {
    fn new(omega_min: f64, omega_max: f64) -> Self {
        let tol = AT_LIMIT_TOLERANCE * omega_max;
        let (at_min, at_max) = (omega_min + tol, omega_max - tol);
        // `signed_speeds(w) <= at_min`: true for every `w < 0` (a non-positive speed), and
        // `sqrt(w) <= at_min` otherwise. `>= at_max`: false for `w < 0`, `sqrt(w) >= at_max`
        // otherwise. Both are one comparison of `w` once `at_min >= 0` and `at_max > 0`.
        let valid = at_min > 0.0 && at_min.is_finite() && at_max > 0.0 && at_max.is_finite();
        Self {
            at_min,
            at_max,
            squared: valid.then(|| (square_at_most(at_min), square_at_least(at_max))),
        }
    }
}

/// The parameters of the metrics: steady-state window (s), recovery band on the position
/// error norm (m), and the end of the initial transient (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsConfig {
    pub final_window: f64,
    pub recovery_band: f64,
    pub transient: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            final_window: 5.0,
            recovery_band: 0.05,
            transient: 5.0,
        }
    }
}

/// Sums and extremes of a 3-axis error over a set of samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ErrorStats {
    n: u64,
    sq: [f64; 3],
    abs: [f64; 3],
    max: [f64; 3],
    /// The largest squared norm; the square root is taken once, at the end (`sqrt` is
    /// correctly rounded and monotonic, so this is the largest norm exactly).
    max_norm2: f64,
}

/// `|e|^2`, summed in axis order.
#[inline]
fn norm2(e: &[f64; 3]) -> f64 {
    e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
}

impl ErrorStats {
    /// One sample `e` whose squared norm is `norm2`.
    #[inline]
    fn add(&mut self, e: &[f64; 3], norm2: f64) {
        self.n += 1;
        for (i, &v) in e.iter().enumerate() {
            self.sq[i] += v * v;
            self.abs[i] += v.abs();
            self.max[i] = self.max[i].max(v.abs());
        }
        self.max_norm2 = self.max_norm2.max(norm2);
    }

    fn rms(&self) -> [f64; 3] {
        if self.n == 0 {
            return [f64::NAN; 3];
        }
        let n = self.n as f64;
        [
            sqrt(self.sq[0] / n),
            sqrt(self.sq[1] / n),
            sqrt(self.sq[2] / n),
        ]
    }

    fn rms_total(&self) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        sqrt((self.sq[0] + self.sq[1] + self.sq[2]) / self.n as f64)
    }

    fn maxima(&self) -> ([f64; 3], f64) {
        if self.n == 0 {
            ([f64::NAN; 3], f64::NAN)
        } else {
            (self.max, sqrt(self.max_norm2))
        }
    }
}

/// RMS and maximum of an error, per axis and of its norm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorSummary {
    pub rms: [f64; 3],
    pub rms_total: f64,
    pub max: [f64; 3],
    pub max_total: f64,
}

impl From<&ErrorStats> for ErrorSummary {
    fn from(s: &ErrorStats) -> Self {
        let (max, max_total) = s.maxima();
        Self {
            rms: s.rms(),
            rms_total: s.rms_total(),
            max,
            max_total,
        }
    }
}

/// Everything `MetricsRecorder` measures (units as in docs/metrics.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightMetrics {
    pub pos: ErrorSummary,
    pub att: ErrorSummary,
    pub pos_after_transient: ErrorSummary,
    pub att_after_transient: ErrorSummary,
    pub pos_iae: [f64; 3],
    pub pos_ise: [f64; 3],
    pub att_iae: [f64; 3],
    pub att_ise: [f64; 3],
    pub steady_state_pos: [f64; 3],
    pub steady_state_pos_total: f64,
    pub steady_state_att: [f64; 3],
    pub steady_state_att_total: f64,
    pub final_pos_error: f64,
    pub final_att_error: f64,
    /// Per disturbance channel: seconds to recover into the band, `INFINITY` for never, NaN
    /// when the channel has no disturbance or the flight ended before its onset.
    pub recovery: [f64; 6],
    pub control_effort: [f64; 4],
    pub chattering: [f64; 4],
    pub rotor_speed_max: f64,
    pub rotor_infeasible_share: f64,
    pub rotor_negative_share: f64,
    pub rotor_over_limit_share: f64,
    /// Per rotor, the share of samples whose speed command sits at the lower limit
    /// (`omega_min`, or 0 on the ideal plant, where a negative demand counts too).
    pub rotor_at_min_share: [f64; 4],
    /// Per rotor, the share of samples whose speed command sits at the upper limit.
    pub rotor_at_max_share: [f64; 4],
}

/// Recovery bookkeeping of one disturbance onset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Window {
    active: bool,
    onset: f64,
    end: f64,
    samples: u64,
    last_outside: Option<u64>,
    last_sample_outside: bool,
}

/// A [`Recorder`] that accumulates [`FlightMetrics`] sample by sample.
#[derive(Debug, Clone)]
pub struct MetricsRecorder {
    cfg: MetricsConfig,
    params: QuadParams,
    h: f64,
    final_start: f64,
    all_pos: ErrorStats,
    all_att: ErrorStats,
    after_pos: ErrorStats,
    after_att: ErrorStats,
    final_pos: ErrorStats,
    final_att: ErrorStats,
    /// Squared position and attitude error norms of the last sample.
    last_pos_norm2: f64,
    last_att_norm2: f64,
    windows: [Window; 6],
    /// The channels with a disturbance, in channel order: `windows[active[..n_active]]`.
    active: [usize; 6],
    n_active: usize,
    /// `sqrt(v) > recovery_band` exactly when `v > band_squared` (for `v >= 0`).
    band_squared: f64,
    effort: [f64; 4],
    chatter: [f64; 4],
    previous_u: Option<[f64; 4]>,
    rotor_w_max: f64,
    negative: u64,
    over: u64,
    infeasible: u64,
    /// Rotor layout and speed limits the feasibility is judged against: `omega_min^2` and
    /// `omega_max^2`.
    layout: Layout,
    omega_min_squared: f64,
    omega_max_squared: f64,
    thresholds: SpeedThresholds,
    at_min: [u64; 4],
    at_max: [u64; 4],
}

impl MetricsRecorder {
    /// Metrics of `flight` (its period, planned duration, vehicle and disturbance onsets).
    pub fn new(flight: &Flight, cfg: MetricsConfig) -> Self {
        let h = flight.period();
        let mut windows = [Window::default(); 6];
        let (mut active, mut n_active) = ([0; 6], 0);
        let d = &flight.disturbances;
        for (c, window) in windows.iter_mut().enumerate() {
            if d.magnitude[c] == 0.0 {
                continue;
            }
            active[n_active] = c;
            n_active += 1;
            let onset = d.onset[c];
            // The window runs to the next strictly later onset among the active channels.
            let mut end = f64::INFINITY;
            for j in 0..6 {
                if d.magnitude[j] != 0.0 && d.onset[j] > onset && d.onset[j] < end {
                    end = d.onset[j];
                }
            }
            *window = Window {
                active: true,
                onset,
                end,
                ..Window::default()
            };
        }
        let omega_min = flight.plant.actuators.map(|a| a.omega_min).unwrap_or(0.0);
        let omega_max = flight
            .plant
            .actuators
            .map(|a| a.omega_max)
            .unwrap_or(flight.params.omega_max);
        Self {
            cfg,
            params: flight.params,
            h,
            final_start: flight.steps() as f64 * h - cfg.final_window,
            all_pos: ErrorStats::default(),
            all_att: ErrorStats::default(),
            after_pos: ErrorStats::default(),
            after_att: ErrorStats::default(),
            final_pos: ErrorStats::default(),
            final_att: ErrorStats::default(),
            last_pos_norm2: f64::NAN,
            last_att_norm2: f64::NAN,
            windows,
            active,
            n_active,
            band_squared: square_at_most(cfg.recovery_band),
            effort: [0.0; 4],
            chatter: [0.0; 4],
            previous_u: None,
            rotor_w_max: f64::NAN,
            negative: 0,
            over: 0,
            infeasible: 0,
            layout: flight.plant.actuators.map(|a| a.layout).unwrap_or_default(),
            omega_min_squared: omega_min * omega_min,
            omega_max_squared: omega_max * omega_max,
            thresholds: SpeedThresholds::new(omega_min, omega_max),
            at_min: [0; 4],
            at_max: [0; 4],
        }
    }

    /// The metrics of the samples seen so far.
    pub fn finish(&self) -> FlightMetrics {
        let h = if self.all_pos.n >= 2 { self.h } else { 0.0 };
        let scale = |v: [f64; 3]| [v[0] * h, v[1] * h, v[2] * h];
        let n = self.all_pos.n.max(1) as f64;
        let mut recovery = [f64::NAN; 6];
        for (c, w) in self.windows.iter().enumerate() {
            if !w.active || w.samples == 0 {
                continue;
            }
            recovery[c] = match w.last_outside {
                None => 0.0,
                Some(_) if w.last_sample_outside => f64::INFINITY,
                Some(k) => (k + 1) as f64 * self.h - w.onset,
            };
        }
        FlightMetrics {
            pos: (&self.all_pos).into(),
            att: (&self.all_att).into(),
            pos_after_transient: (&self.after_pos).into(),
            att_after_transient: (&self.after_att).into(),
            pos_iae: scale(self.all_pos.abs),
            pos_ise: scale(self.all_pos.sq),
            att_iae: scale(self.all_att.abs),
            att_ise: scale(self.all_att.sq),
            steady_state_pos: self.final_pos.rms(),
            steady_state_pos_total: self.final_pos.rms_total(),
            steady_state_att: self.final_att.rms(),
            steady_state_att_total: self.final_att.rms_total(),
            final_pos_error: sqrt(self.last_pos_norm2),
            final_att_error: sqrt(self.last_att_norm2),
            recovery,
            control_effort: [
                self.effort[0] * h,
                self.effort[1] * h,
                self.effort[2] * h,
                self.effort[3] * h,
            ],
            chattering: self.chatter,
            rotor_speed_max: sqrt(self.rotor_w_max),
            rotor_infeasible_share: self.infeasible as f64 / n,
            rotor_negative_share: self.negative as f64 / n,
            rotor_over_limit_share: self.over as f64 / n,
            rotor_at_min_share: self.at_min.map(|c| c as f64 / n),
            rotor_at_max_share: self.at_max.map(|c| c as f64 / n),
        }
    }
}

impl Recorder for MetricsRecorder {
    fn record(&mut self, s: &Sample<'_>) {
        let r = &s.reference;
        let x = s.state;
        let ep = [r[0] - x[0], r[1] - x[1], r[2] - x[2]];
        let ea = [r[3] - x[3], r[4] - x[4], r[5] - x[5]];
        let (ep2, ea2) = (norm2(&ep), norm2(&ea));
        self.all_pos.add(&ep, ep2);
        self.all_att.add(&ea, ea2);
        if s.t >= self.cfg.transient {
            self.after_pos.add(&ep, ep2);
            self.after_att.add(&ea, ea2);
        }
        if s.t >= self.final_start {
            self.final_pos.add(&ep, ep2);
            self.final_att.add(&ea, ea2);
        }
        self.last_pos_norm2 = ep2;
        self.last_att_norm2 = ea2;
        if self.n_active > 0 {
            // `|e_p| > band`, compared squared; a non-finite error counts as outside.
            let outside = ep2.is_nan() || ep2 > self.band_squared;
            for &c in &self.active[..self.n_active] {
                let w = &mut self.windows[c];
                if s.t >= w.onset && s.t < w.end {
                    w.samples += 1;
                    w.last_sample_outside = outside;
                    if outside {
                        w.last_outside = Some(s.k);
                    }
                }
            }
        }
        let u = s.control;
        for (c, &v) in u.iter().enumerate() {
            self.effort[c] += v * v;
        }
        if let Some(prev) = self.previous_u {
            for c in 0..4 {
                self.chatter[c] += (u[c] - prev[c]).abs();
            }
        }
        self.previous_u = Some(u);
        // The squared rotor speeds the command needs at the vehicle's attitude (M_b = W^-T tau).
        let w = demanded_squared_speeds_at(self.layout, &u, x, &self.params);
        let (lo, limit) = (self.omega_min_squared, self.omega_max_squared);
        let negative = w.iter().any(|&v| v < 0.0);
        let over = w.iter().any(|&v| v > limit);
        self.negative += negative as u64;
        self.over += over as u64;
        self.infeasible += (negative || over || w.iter().any(|&v| v < lo)) as u64;
        // "At a limit" within 1e-9 of the top speed: an allocation that fills a rotor's range
        // exactly lands on the limit to within rounding.
        let th = &self.thresholds;
        match (&s.rotors, th.squared) {
            (Some(r), _) => self.count_at_limits(&r.commands),
            // The ideal plant's commands are `signed_speeds(w)`: compared squared.
            (None, Some((at_min2, at_max2))) => {
                for (i, &v) in w.iter().enumerate() {
                    self.at_min[i] += (v <= at_min2) as u64;
                    self.at_max[i] += (v >= at_max2) as u64;
                }
            }
            (None, None) => self.count_at_limits(&signed_speeds(&w)),
        }
        for &v in w.iter() {
            if v >= 0.0 && (self.rotor_w_max.is_nan() || v > self.rotor_w_max) {
                self.rotor_w_max = v;
            }
        }
    }
}

impl MetricsRecorder {
    /// Count the speed commands `commands` (rad/s) that sit at a limit.
    #[inline]
    fn count_at_limits(&mut self, commands: &[f64; 4]) {
        let th = self.thresholds;
        for (i, &c) in commands.iter().enumerate() {
            self.at_min[i] += (c <= th.at_min) as u64;
            self.at_max[i] += (c >= th.at_max) as u64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::fly;
    use crate::controller::{AnyController, ControllerKind, Gains};
    use crate::disturbance::Disturbances;
    use crate::trajectory::{AnyTrajectory, Harmonic};
    use crate::State;

    fn hover_flight(duration: f64) -> Flight {
        let mut s0 = State::zeros();
        s0[2] = 1.0;
        Flight {
            params: QuadParams::default(),
            trajectory: AnyTrajectory::Harmonic(Harmonic {
                omega: 0.0,
                x: Default::default(),
                y: Default::default(),
                z: crate::trajectory::Axis::new(1.0, 0.0, 0.0, 0.0),
                psi: Default::default(),
            }),
            initial_state: s0,
            disturbances: Disturbances::default(),
            uncertainty: false,
            rate_hz: 1000.0,
            substeps: 1,
            duration,
            plant: Default::default(),
        }
    }

    #[test]
    fn hover_has_zero_error_and_hover_rotor_speeds() {
        let flight = hover_flight(2.0);
        let mut c = AnyController::new(
            ControllerKind::PdIntSmc,
            &flight.params,
            &Gains::default(),
            1000.0,
        )
        .unwrap();
        let mut m = MetricsRecorder::new(&flight, MetricsConfig::default());
        fly(&flight, &mut c, &mut m).unwrap();
        let r = m.finish();
        assert!(r.pos.max_total < 1e-12 && r.att.max_total < 1e-12);
        let p = flight.params;
        let hover = sqrt(p.m * p.g / (4.0 * p.b));
        assert!((r.rotor_speed_max - hover).abs() < 1e-6);
        assert_eq!(r.rotor_infeasible_share, 0.0);
        assert_eq!(
            (r.rotor_at_min_share, r.rotor_at_max_share),
            ([0.0; 4], [0.0; 4])
        );
        // Effort of a constant thrust m g over 2001 samples of 1 ms.
        assert!((r.control_effort[0] - (p.m * p.g).powi(2) * 2001.0 * 0.001).abs() < 1e-9);
        assert!(r.chattering[0] < 1e-12);
        assert!(r.recovery.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn a_step_is_recovered_or_never() {
        let mut flight = hover_flight(10.0);
        flight.disturbances.magnitude[0] = 5.0;
        flight.disturbances.onset[0] = 2.0;
        for (kind, recovered) in [
            (ControllerKind::RbfnnIntSmc, true),
            (ControllerKind::PdIntSmc, false),
        ] {
            let mut c =
                AnyController::new(kind, &flight.params, &Gains::default(), 1000.0).unwrap();
            let cfg = MetricsConfig {
                recovery_band: 0.02,
                ..MetricsConfig::default()
            };
            let mut m = MetricsRecorder::new(&flight, cfg);
            fly(&flight, &mut c, &mut m).unwrap();
            let rec = m.finish().recovery[0];
            assert_eq!(rec.is_finite(), recovered, "{kind:?}: {rec}");
            if recovered {
                assert!(rec > 0.0 && rec < 8.0);
            }
        }
    }
}
