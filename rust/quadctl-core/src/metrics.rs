//! Flight metrics computed while the flight runs (docs/metrics.md), so that a batch can keep
//! metrics only and still measure every sample at the full control rate. Allocation-free.
//!
//! The definitions are those of `quadctl.metrics.compute_metrics` (numpy, over recorded
//! arrays); the Python tests hold the two to agreement. One difference is structural: the
//! steady-state window is `[duration - final_window, duration]` of the planned flight, so for a
//! flight that diverged before the window opened the steady-state metrics are NaN.

use crate::closed_loop::{Flight, Recorder, Sample};
use crate::math::sqrt;
use crate::mixer::Layout;
use crate::params::QuadParams;
use crate::plant::rotors::{demanded_squared_speeds, signed_speeds};

/// A rotor command within this share of `omega_max` of a speed limit sits at that limit.
pub const AT_LIMIT_TOLERANCE: f64 = 1e-9;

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

/// Sums and extremes of a 3-axis error over a set of samples (assembled from [`Sums`] and
/// [`Peaks`] when the metrics are asked for).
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

/// `m = max(m, v)` ignoring a NaN `v` (`f64::max` for an `m` that is never NaN, in one
/// instruction).
#[inline(always)]
fn raise(m: &mut f64, v: f64) {
    if v > *m {
        *m = v;
    }
}

/// Running sums of the position and attitude errors `e = [e_p, e_a]` over a set of samples:
/// `sum e_i^2` and `sum |e_i|`, each lane in the samples' order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Sums {
    n: u64,
    sq: [f64; 6],
    abs: [f64; 6],
}

impl Sums {
    #[inline(always)]
    fn add(&mut self, e: &[f64; 6]) {
        self.n += 1;
        for (i, &v) in e.iter().enumerate() {
            self.sq[i] += v * v;
            self.abs[i] += v.abs();
        }
    }
}

/// The largest `|e_i|` of `e = [e_p, e_a]` and the largest `|e_p|^2`, `|e_a|^2` over a set
/// of samples. A maximum does not depend on the order or the grouping of the samples, so each
/// sample raises the peaks of one disjoint segment only ([`MetricsRecorder::segment`]) and
/// the sets the metrics need are maxima over segments.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Peaks {
    max: [f64; 6],
    norm2: [f64; 2],
}

impl Peaks {
    #[inline(always)]
    fn add(&mut self, e: &[f64; 6], norm2: [f64; 2]) {
        for (m, &v) in self.max.iter_mut().zip(e) {
            raise(m, v.abs());
        }
        raise(&mut self.norm2[0], norm2[0]);
        raise(&mut self.norm2[1], norm2[1]);
    }

    /// The peaks of the union of `segments`.
    fn union<'a>(segments: impl Iterator<Item = &'a Peaks>) -> Peaks {
        let mut p = Peaks::default();
        for s in segments {
            for i in 0..6 {
                raise(&mut p.max[i], s.max[i]);
            }
            raise(&mut p.norm2[0], s.norm2[0]);
            raise(&mut p.norm2[1], s.norm2[1]);
        }
        p
    }
}

impl ErrorStats {
    /// The position (`lanes = 0`) or attitude (`lanes = 1`) part of `sums` and `peaks`.
    fn from_parts(sums: &Sums, peaks: &Peaks, lanes: usize) -> Self {
        let k = 3 * lanes;
        Self {
            n: sums.n,
            sq: [sums.sq[k], sums.sq[k + 1], sums.sq[k + 2]],
            abs: [sums.abs[k], sums.abs[k + 1], sums.abs[k + 2]],
            max: [peaks.max[k], peaks.max[k + 1], peaks.max[k + 2]],
            max_norm2: peaks.norm2[lanes],
        }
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

/// Recovery bookkeeping of one disturbance onset time: the window from it to the next later
/// onset, shared by every channel whose disturbance starts then.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Window {
    onset: f64,
    end: f64,
    samples: u64,
    last_outside: Option<u64>,
    last_sample_outside: bool,
}

/// A window's recovery time from its bookkeeping: 0 when no sample of it left the band,
/// infinite when its last sample is still outside, else the time from the onset to the sample
/// after the last one outside (sample `k` is at `k h`).
fn recovery_time(last_outside: Option<u64>, last_sample_outside: bool, h: f64, onset: f64) -> f64 {
    match last_outside {
        None => 0.0,
        Some(_) if last_sample_outside => f64::INFINITY,
        Some(k) => (k + 1) as f64 * h - onset,
    }
}

/// A [`Recorder`] that accumulates [`FlightMetrics`] sample by sample.
#[derive(Debug, Clone)]
pub struct MetricsRecorder {
    cfg: MetricsConfig,
    params: QuadParams,
    h: f64,
    final_start: f64,
    /// Sums over every sample, over those at or after the transient, and over the final
    /// (steady-state) window.
    all: Sums,
    after: Sums,
    last: Sums,
    /// Peaks of the four disjoint segments `after_transient + 2 * in_final_window`.
    peaks: [Peaks; 4],
    /// Squared position and attitude error norms of the last sample.
    last_pos_norm2: f64,
    last_att_norm2: f64,
    /// The distinct onset times of the disturbed channels, ascending: `windows[..n_windows]`.
    windows: [Window; 6],
    n_windows: usize,
    /// Windows whose onset the samples have reached (samples arrive in time order).
    reached: usize,
    /// The window of each disturbed channel.
    channel_window: [Option<usize>; 6],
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
        let d = &flight.disturbances;
        let mut onsets = [f64::INFINITY; 6];
        let mut n_windows = 0;
        for c in 0..6 {
            if d.magnitude[c] != 0.0 && !onsets[..n_windows].contains(&d.onset[c]) {
                onsets[n_windows] = d.onset[c];
                n_windows += 1;
            }
        }
        // Distinct values: the unstable sort (in `core`) gives the one order.
        onsets[..n_windows].sort_unstable_by(f64::total_cmp);
        let mut windows = [Window::default(); 6];
        for (i, w) in windows[..n_windows].iter_mut().enumerate() {
            // The window runs to the next strictly later onset among the active channels.
            let end = if i + 1 < n_windows {
                onsets[i + 1]
            } else {
                f64::INFINITY
            };
            *w = Window {
                onset: onsets[i],
                end,
                ..Window::default()
            };
        }
        let mut channel_window = [None; 6];
        for (c, cw) in channel_window.iter_mut().enumerate() {
            if d.magnitude[c] != 0.0 {
                *cw = onsets[..n_windows].iter().position(|&o| o == d.onset[c]);
            }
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
            all: Sums::default(),
            after: Sums::default(),
            last: Sums::default(),
            peaks: [Peaks::default(); 4],
            last_pos_norm2: f64::NAN,
            last_att_norm2: f64::NAN,
            windows,
            n_windows,
            reached: 0,
            channel_window,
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
        // Segment `i` is after the transient when `i & 1`, in the final window when `i & 2`.
        let peaks =
            |f: fn(usize) -> bool| Peaks::union((0..4).filter(|&i| f(i)).map(|i| &self.peaks[i]));
        let (all, after, last) = (
            peaks(|_| true),
            peaks(|i| i & 1 != 0),
            peaks(|i| i & 2 != 0),
        );
        let all_pos = ErrorStats::from_parts(&self.all, &all, 0);
        let all_att = ErrorStats::from_parts(&self.all, &all, 1);
        let after_pos = ErrorStats::from_parts(&self.after, &after, 0);
        let after_att = ErrorStats::from_parts(&self.after, &after, 1);
        let final_pos = ErrorStats::from_parts(&self.last, &last, 0);
        let final_att = ErrorStats::from_parts(&self.last, &last, 1);
        let mut recovery = [f64::NAN; 6];
        for (c, window) in self.channel_window.iter().enumerate() {
            let Some(w) = window.map(|i| &self.windows[i]) else {
                continue;
            };
            if w.samples == 0 {
                continue;
            }
            recovery[c] = recovery_time(w.last_outside, w.last_sample_outside, self.h, w.onset);
        }
        Totals {
            h: self.h,
            pos: [&all_pos, &after_pos, &final_pos],
            att: [&all_att, &after_att, &final_att],
            last_norm2: [self.last_pos_norm2, self.last_att_norm2],
            recovery,
            effort: self.effort,
            chatter: self.chatter,
            rotor_w_max: self.rotor_w_max,
            counts: [self.infeasible, self.negative, self.over],
            at_min: self.at_min,
            at_max: self.at_max,
        }
        .metrics()
    }
}

/// What a flight's samples add up to, from which its [`FlightMetrics`] follow: the error
/// statistics of every sample, of those after the transient and of the final window, the
/// recovery times, the control's sums and the rotor counts.
struct Totals<'a> {
    /// The control period (s).
    h: f64,
    /// Position and attitude errors: all samples, after the transient, the final window.
    pos: [&'a ErrorStats; 3],
    att: [&'a ErrorStats; 3],
    /// Squared position and attitude error norms of the last sample.
    last_norm2: [f64; 2],
    recovery: [f64; 6],
    /// `sum u_c^2` and `sum |u_c(k) - u_c(k-1)|`.
    effort: [f64; 4],
    chatter: [f64; 4],
    /// The largest non-negative squared demand (NaN if none).
    rotor_w_max: f64,
    /// Samples with an infeasible, a negative, an over-limit demand.
    counts: [u64; 3],
    at_min: [u64; 4],
    at_max: [u64; 4],
}

impl Totals<'_> {
    /// The metrics (docs/metrics.md): integrals scale by `h` once there are two samples, shares
    /// divide by the number of samples.
    fn metrics(&self) -> FlightMetrics {
        let [all_pos, after_pos, final_pos] = self.pos;
        let [all_att, after_att, final_att] = self.att;
        let h = if all_pos.n >= 2 { self.h } else { 0.0 };
        let scale = |v: [f64; 3]| [v[0] * h, v[1] * h, v[2] * h];
        let n = all_pos.n.max(1) as f64;
        let [infeasible, negative, over] = self.counts;
        FlightMetrics {
            pos: all_pos.into(),
            att: all_att.into(),
            pos_after_transient: after_pos.into(),
            att_after_transient: after_att.into(),
            pos_iae: scale(all_pos.abs),
            pos_ise: scale(all_pos.sq),
            att_iae: scale(all_att.abs),
            att_ise: scale(all_att.sq),
            steady_state_pos: final_pos.rms(),
            steady_state_pos_total: final_pos.rms_total(),
            steady_state_att: final_att.rms(),
            steady_state_att_total: final_att.rms_total(),
            final_pos_error: sqrt(self.last_norm2[0]),
            final_att_error: sqrt(self.last_norm2[1]),
            recovery: self.recovery,
            control_effort: self.effort.map(|e| e * h),
            chattering: self.chatter,
            rotor_speed_max: sqrt(self.rotor_w_max),
            rotor_infeasible_share: infeasible as f64 / n,
            rotor_negative_share: negative as f64 / n,
            rotor_over_limit_share: over as f64 / n,
            rotor_at_min_share: self.at_min.map(|c| c as f64 / n),
            rotor_at_max_share: self.at_max.map(|c| c as f64 / n),
        }
    }
}

impl Recorder for MetricsRecorder {
    fn record(&mut self, s: &Sample<'_>) {
        let w = demanded_squared_speeds(self.layout, &s.control, s.trig, &self.params);
        self.record_with_demand(s, &w);
    }
}

impl MetricsRecorder {
    /// [`record`](Recorder::record) with `w`, the squared rotor speeds the sample's command
    /// needs at the vehicle's attitude (`demanded_squared_speeds` at `s.trig` for this vehicle's
    /// layout), computed once by a caller that needs them too.
    #[inline]
    pub fn record_with_demand(&mut self, s: &Sample<'_>, w: &[f64; 4]) {
        let r = &s.reference;
        let x = s.state;
        let e = [
            r[0] - x[0],
            r[1] - x[1],
            r[2] - x[2],
            r[3] - x[3],
            r[4] - x[4],
            r[5] - x[5],
        ];
        let ep2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        let ea2 = e[3] * e[3] + e[4] * e[4] + e[5] * e[5];
        let after = s.t >= self.cfg.transient;
        let last = s.t >= self.final_start;
        self.all.add(&e);
        if after {
            self.after.add(&e);
        }
        if last {
            self.last.add(&e);
        }
        self.peaks[after as usize + 2 * last as usize].add(&e, [ep2, ea2]);
        self.last_pos_norm2 = ep2;
        self.last_att_norm2 = ea2;
        self.recovery(s, ep2);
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
        // The smallest and largest demand, NaN ignored (as `any(v < lo)` ignores it).
        let (mut lowest, mut highest) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in w.iter() {
            if v < lowest {
                lowest = v;
            }
            raise(&mut highest, v);
        }
        let negative = lowest < 0.0;
        let over = highest > self.omega_max_squared;
        self.negative += negative as u64;
        self.over += over as u64;
        self.infeasible += (negative || over || lowest < self.omega_min_squared) as u64;
        // "At a limit" within 1e-9 of the top speed: an allocation that fills a rotor's range
        // exactly lands on the limit to within rounding.
        match (&s.rotors, self.thresholds.squared) {
            (Some(r), _) => self.count_at_limits(&r.commands),
            // The ideal plant's commands are `signed_speeds(w)`: compared squared.
            (None, Some((at_min2, at_max2))) => {
                for (i, &v) in w.iter().enumerate() {
                    self.at_min[i] += (v <= at_min2) as u64;
                    self.at_max[i] += (v >= at_max2) as u64;
                }
            }
            (None, None) => self.count_at_limits(&signed_speeds(w)),
        }
        // The largest non-negative demand so far (NaN until there is one).
        if highest >= 0.0 && (self.rotor_w_max.is_nan() || highest > self.rotor_w_max) {
            self.rotor_w_max = highest;
        }
    }

    /// The rotor layout the demanded speeds are computed for.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The recovery windows at sample `s`, whose squared position error norm is `ep2`.
    #[inline]
    fn recovery(&mut self, s: &Sample<'_>, ep2: f64) {
        while self.reached < self.n_windows && s.t >= self.windows[self.reached].onset {
            self.reached += 1;
        }
        let Some(i) = self.reached.checked_sub(1) else {
            return;
        };
        let w = &mut self.windows[i];
        if s.t >= w.onset && s.t < w.end {
            // `|e_p| > band`, compared squared; a non-finite error counts as outside.
            let outside = ep2.is_nan() || ep2 > self.band_squared;
            w.samples += 1;
            w.last_sample_outside = outside;
            if outside {
                w.last_outside = Some(s.k);
            }
        }
    }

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

    /// The recorder as the definitions read (the code before the fast path, with the summary of
    /// each set from `ErrorStats`):
    /// every set of samples keeps its own sums and `f64::max` maxima, every channel its own
    /// window, every sample its square roots (`signed_speeds`, the error norm) and the full
    /// `EulerTrig`. [`MetricsRecorder`] must give the same bits.
    mod plain {
        use crate::closed_loop::{Flight, Recorder, Sample};
        use crate::dynamics::{attitude, EulerTrig};
        use crate::math::sqrt;
        use crate::metrics::{
            recovery_time, ErrorStats, FlightMetrics, MetricsConfig, Totals, AT_LIMIT_TOLERANCE,
        };
        use crate::mixer::Layout;
        use crate::params::QuadParams;
        use crate::plant::rotors::{demanded_squared_speeds, signed_speeds};

        /// `|e|^2`, summed in axis order.
        #[inline]
        fn norm2(e: &[f64; 3]) -> f64 {
            e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
        }

        /// One sample `e` whose squared norm is `norm2`, added to a set's own sums and
        /// `f64::max` maxima (the summary of the set is [`ErrorStats`]' own).
        #[inline]
        fn add(stats: &mut ErrorStats, e: &[f64; 3], norm2: f64) {
            stats.n += 1;
            for (i, &v) in e.iter().enumerate() {
                stats.sq[i] += v * v;
                stats.abs[i] += v.abs();
                stats.max[i] = stats.max[i].max(v.abs());
            }
            stats.max_norm2 = stats.max_norm2.max(norm2);
        }

        /// Recovery bookkeeping of one disturbance onset.
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        struct PlainWindow {
            active: bool,
            onset: f64,
            end: f64,
            samples: u64,
            last_outside: Option<u64>,
            last_sample_outside: bool,
        }

        /// A [`Recorder`] that accumulates [`FlightMetrics`] sample by sample.
        #[derive(Debug, Clone)]
        pub struct PlainRecorder {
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
            windows: [PlainWindow; 6],
            effort: [f64; 4],
            chatter: [f64; 4],
            previous_u: Option<[f64; 4]>,
            rotor_w_max: f64,
            negative: u64,
            over: u64,
            infeasible: u64,
            /// Rotor layout and speed limits the feasibility is judged against.
            layout: Layout,
            omega_min: f64,
            omega_max: f64,
            at_min: [u64; 4],
            at_max: [u64; 4],
        }

        impl PlainRecorder {
            /// Metrics of `flight` (its period, planned duration, vehicle and disturbance onsets).
            pub fn new(flight: &Flight, cfg: MetricsConfig) -> Self {
                let h = flight.period();
                let mut windows = [PlainWindow::default(); 6];
                let d = &flight.disturbances;
                for (c, window) in windows.iter_mut().enumerate() {
                    if d.magnitude[c] == 0.0 {
                        continue;
                    }
                    let onset = d.onset[c];
                    // The window runs to the next strictly later onset among the active channels.
                    let mut end = f64::INFINITY;
                    for j in 0..6 {
                        if d.magnitude[j] != 0.0 && d.onset[j] > onset && d.onset[j] < end {
                            end = d.onset[j];
                        }
                    }
                    *window = PlainWindow {
                        active: true,
                        onset,
                        end,
                        ..PlainWindow::default()
                    };
                }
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
                    effort: [0.0; 4],
                    chatter: [0.0; 4],
                    previous_u: None,
                    rotor_w_max: f64::NAN,
                    negative: 0,
                    over: 0,
                    infeasible: 0,
                    layout: flight.plant.actuators.map(|a| a.layout).unwrap_or_default(),
                    omega_min: flight.plant.actuators.map(|a| a.omega_min).unwrap_or(0.0),
                    omega_max: flight
                        .plant
                        .actuators
                        .map(|a| a.omega_max)
                        .unwrap_or(flight.params.omega_max),
                    at_min: [0; 4],
                    at_max: [0; 4],
                }
            }

            /// The metrics of the samples seen so far.
            pub fn finish(&self) -> FlightMetrics {
                let mut recovery = [f64::NAN; 6];
                for (c, w) in self.windows.iter().enumerate() {
                    if !w.active || w.samples == 0 {
                        continue;
                    }
                    recovery[c] =
                        recovery_time(w.last_outside, w.last_sample_outside, self.h, w.onset);
                }
                Totals {
                    h: self.h,
                    pos: [&self.all_pos, &self.after_pos, &self.final_pos],
                    att: [&self.all_att, &self.after_att, &self.final_att],
                    last_norm2: [self.last_pos_norm2, self.last_att_norm2],
                    recovery,
                    effort: self.effort,
                    chatter: self.chatter,
                    rotor_w_max: self.rotor_w_max,
                    counts: [self.infeasible, self.negative, self.over],
                    at_min: self.at_min,
                    at_max: self.at_max,
                }
                .metrics()
            }
        }

        impl Recorder for PlainRecorder {
            fn record(&mut self, s: &Sample<'_>) {
                let r = &s.reference;
                let x = s.state;
                let ep = [r[0] - x[0], r[1] - x[1], r[2] - x[2]];
                let ea = [r[3] - x[3], r[4] - x[4], r[5] - x[5]];
                let (ep2, ea2) = (norm2(&ep), norm2(&ea));
                add(&mut self.all_pos, &ep, ep2);
                add(&mut self.all_att, &ea, ea2);
                if s.t >= self.cfg.transient {
                    add(&mut self.after_pos, &ep, ep2);
                    add(&mut self.after_att, &ea, ea2);
                }
                if s.t >= self.final_start {
                    add(&mut self.final_pos, &ep, ep2);
                    add(&mut self.final_att, &ea, ea2);
                }
                self.last_pos_norm2 = ep2;
                self.last_att_norm2 = ea2;
                // A non-finite error counts as outside.
                let pos_norm = sqrt(ep2);
                let outside = pos_norm.is_nan() || pos_norm > self.cfg.recovery_band;
                for w in self.windows.iter_mut() {
                    if w.active && s.t >= w.onset && s.t < w.end {
                        w.samples += 1;
                        w.last_sample_outside = outside;
                        if outside {
                            w.last_outside = Some(s.k);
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
                let trig = EulerTrig::new(&attitude(x));
                let w = demanded_squared_speeds(self.layout, &u, &trig, &self.params);
                let (lo, limit) = (
                    self.omega_min * self.omega_min,
                    self.omega_max * self.omega_max,
                );
                let negative = w.iter().any(|&v| v < 0.0);
                let over = w.iter().any(|&v| v > limit);
                self.negative += negative as u64;
                self.over += over as u64;
                self.infeasible += (negative || over || w.iter().any(|&v| v < lo)) as u64;
                let commands = match &s.rotors {
                    Some(r) => r.commands,
                    None => signed_speeds(&w),
                };
                // "At a limit" within 1e-9 of the top speed: an allocation that fills a rotor's range
                // exactly lands on the limit to within rounding.
                let tol = AT_LIMIT_TOLERANCE * self.omega_max;
                for (i, &c) in commands.iter().enumerate() {
                    self.at_min[i] += (c <= self.omega_min + tol) as u64;
                    self.at_max[i] += (c >= self.omega_max - tol) as u64;
                }
                for &v in w.iter() {
                    if v >= 0.0 && (self.rotor_w_max.is_nan() || v > self.rotor_w_max) {
                        self.rotor_w_max = v;
                    }
                }
            }
        }
    }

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

    /// Fly `flight` with both recorders on the same samples; their metrics as text (`{:?}`
    /// prints each double's shortest round-trip form, so equal text is equal bits).
    fn fast_and_plain(flight: &Flight, cfg: MetricsConfig) -> (String, String) {
        let mut c = AnyController::for_vehicle(
            ControllerKind::RbfnnIntSmc,
            &flight.params,
            flight.plant.actuators,
            &Gains::default(),
            flight.rate_hz,
        )
        .unwrap();
        let mut rec = (
            MetricsRecorder::new(flight, cfg),
            plain::PlainRecorder::new(flight, cfg),
        );
        fly(flight, &mut c, &mut rec).unwrap();
        (
            format!("{:?}", rec.0.finish()),
            format!("{:?}", rec.1.finish()),
        )
    }

    #[test]
    fn the_fast_recorder_gives_the_plain_definitions_bit_for_bit() {
        let paper = Flight::paper_4_1();
        let v = crate::vehicle::CRAZYFLIE;
        let crazyflie = Flight {
            params: v.params,
            plant: crate::PlantConfig {
                actuators: v.actuators,
                ..Default::default()
            },
            duration: 10.0,
            disturbances: Disturbances::paper_steps().until(10.0),
            ..Flight::paper_4_1()
        };
        // The ideal plant asked for more than its rotors make: speeds at and over the limit.
        let tight = Flight {
            params: QuadParams {
                omega_max: 300.0,
                ..QuadParams::default()
            },
            duration: 12.0,
            disturbances: Disturbances::paper_steps().until(12.0),
            ..Flight::paper_4_1()
        };
        let configs = [
            MetricsConfig::default(),
            // A final window that starts before the transient ends: the sets overlap
            // without nesting.
            MetricsConfig {
                final_window: 30.0,
                recovery_band: 0.01,
                transient: 20.0,
            },
            MetricsConfig {
                final_window: 0.0,
                recovery_band: 0.0,
                transient: 0.0,
            },
            MetricsConfig {
                final_window: 100.0,
                recovery_band: f64::INFINITY,
                transient: -1.0,
            },
        ];
        let mut never_at_max = 0;
        for flight in [paper, crazyflie, tight, hover_flight(3.0)] {
            for cfg in configs {
                let (fast, plain) = fast_and_plain(&flight, cfg);
                assert_eq!(fast, plain, "{cfg:?}");
                never_at_max += fast.contains("rotor_at_max_share: [0.0, 0.0, 0.0, 0.0]") as u32;
            }
        }
        // Not every flight leaves its rotors' limits alone: the comparison saw some at a limit.
        assert!(never_at_max < 16);
    }

    #[test]
    fn a_diverging_flight_gives_the_plain_definitions_bit_for_bit() {
        let flight = Flight::paper_4_1();
        let gains = Gains {
            adapt: 1e5,
            ..Gains::default()
        };
        let mut c = AnyController::new(ControllerKind::RbfnnIntSmc, &flight.params, &gains, 1000.0)
            .unwrap();
        let cfg = MetricsConfig::default();
        let mut rec = (
            MetricsRecorder::new(&flight, cfg),
            plain::PlainRecorder::new(&flight, cfg),
        );
        let out = fly(&flight, &mut c, &mut rec).unwrap();
        assert_ne!(out.status, crate::Status::Completed);
        assert_eq!(
            format!("{:?}", rec.0.finish()),
            format!("{:?}", rec.1.finish())
        );
    }

    /// Arguments for the threshold tests: 0, tiny, subnormal, ordinary, huge and random.
    fn threshold_arguments() -> Vec<f64> {
        let mut xs = vec![
            0.0,
            5e-324,
            1e-300,
            1e-160,
            1e-9,
            0.05,
            1.0,
            1200.0,
            1.2e-6,
            1e150,
            1e200,
            f64::MAX,
        ];
        let mut seed = 7;
        for _ in 0..20_000 {
            let u = crate::math::test_support::lcg(&mut seed);
            xs.push(crate::math::exp(700.0 * (2.0 * u - 1.0)));
        }
        xs
    }

    /// `v` and its neighbours within 3 ulps (the finite ones).
    fn around(v: f64) -> impl Iterator<Item = f64> {
        let mut x = v;
        for _ in 0..3 {
            x = x.next_down();
        }
        (0..7)
            .map(move |_| {
                let out = x;
                x = x.next_up();
                out
            })
            .filter(|x| x.is_finite())
    }

    #[test]
    fn squared_thresholds_decide_as_the_square_roots_do() {
        for x in threshold_arguments() {
            let t = square_at_most(x);
            for v in around(t).chain(around(x * x)).filter(|v| *v >= 0.0) {
                assert_eq!(v <= t, sqrt(v) <= x, "x = {x:e}, v = {v:e}");
            }
            if x > 0.0 && x < f64::MAX {
                let t = square_at_least(x);
                for v in around(t).chain(around(x * x)).filter(|v| *v >= 0.0) {
                    assert_eq!(v >= t, sqrt(v) >= x, "x = {x:e}, v = {v:e}");
                }
            }
        }
        assert_eq!(square_at_most(f64::INFINITY), f64::INFINITY);
        assert_eq!(square_at_most(-1.0), f64::NEG_INFINITY);
        assert!(square_at_most(f64::NAN).is_nan());
    }

    #[test]
    fn the_ideal_plants_limits_compare_squared_as_signed_speeds_do() {
        for (omega_min, omega_max) in [(0.0, 1200.0), (0.0, 300.0), (100.0, 2618.0), (1e-3, 1.0)] {
            let th = SpeedThresholds::new(omega_min, omega_max);
            let (at_min2, at_max2) = th.squared.unwrap();
            let candidates = around(at_min2)
                .chain(around(at_max2))
                .chain(around(-at_min2))
                .chain([0.0, -0.0, -1.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN]);
            for v in candidates {
                let c = signed_speeds(&[v; 4])[0];
                assert_eq!(v <= at_min2, c <= th.at_min, "{v:e}");
                assert_eq!(v >= at_max2, c >= th.at_max, "{v:e}");
            }
        }
        assert_eq!(SpeedThresholds::new(0.0, 0.0).squared, None);
    }
}
