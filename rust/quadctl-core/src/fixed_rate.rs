//! Pacing of a fixed-rate control loop on absolute deadlines, for firmware and desktop alike.
//!
//! The loop runs on a grid of deadlines `d_n = d_0 + n P` (`P` the period in nanoseconds):
//! each deadline is the previous one plus the period, never "now + period", so the time an
//! update takes and the wake-up latency of the sleep do not accumulate into a drift. The grid
//! index `n` of a tick (its *slot*) gives the controller's time `t = n P`.
//!
//! [`Pacer`] holds the schedule and the statistics; a [`Clock`] gives the time and the wait,
//! so the same logic runs on a microcontroller timer, on `std::time::Instant` or on a fake
//! clock in tests. It is `no_std` and allocation-free.
//!
//! ```
//! use quadctl_core::fixed_rate::{Clock, OverrunPolicy, Pacer};
//! # use core::cell::Cell;
//! # struct Fake(Cell<u64>);
//! # impl Clock for Fake {
//! #     fn now(&self) -> u64 { self.0.get() }
//! #     fn sleep_until(&self, d: u64) { if d > self.0.get() { self.0.set(d) } }
//! # }
//! # let clock = Fake(Cell::new(0));
//! let mut pacer = Pacer::new(1_000_000, OverrunPolicy::Skip, clock.now()).unwrap();
//! for _ in 0..3 {
//!     let tick = pacer.wait(&clock); // sleeps until the tick's deadline
//!     let _t = tick.slot as f64 * 1e-3; // the controller's time
//!     // ... read the sensors, controller.update(..), write the actuators ...
//!     pacer.finish(&clock, &tick); // measures the tick and schedules the next one
//! }
//! assert_eq!(pacer.stats().ticks, 3);
//! ```
//!
//! # Overruns
//!
//! A tick *overruns* when it finishes after the deadline of the next slot. The
//! [`OverrunPolicy`] decides what happens next; both keep the original grid.

use core::ops::ControlFlow;

use crate::error::CoreError;

/// A monotonic time source with a wait, in nanoseconds from an arbitrary origin.
pub trait Clock {
    /// The current time (ns). Must never decrease.
    fn now(&self) -> u64;
    /// Return once `now() >= deadline` (at once if it already is). A real clock may return
    /// late (that lateness is the loop's jitter) but must not return early.
    fn sleep_until(&self, deadline: u64);
}

impl<C: Clock + ?Sized> Clock for &C {
    #[inline]
    fn now(&self) -> u64 {
        (**self).now()
    }
    #[inline]
    fn sleep_until(&self, deadline: u64) {
        (**self).sleep_until(deadline)
    }
}

/// What the loop does after a tick that finished after the next deadline.
///
/// Whatever the policy, the deadlines stay on the original grid `d_0 + n P`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OverrunPolicy {
    /// Drop the slots whose deadlines have passed: the next tick runs at the first deadline
    /// at or after the end of the late tick, the dropped slots are counted in
    /// [`Stats::skipped`], and no tick ever starts behind schedule. The controller then sees a
    /// gap of several periods as one period; the actuators hold the last command meanwhile.
    /// The usual choice for a flight controller: a sensor sample is never acted on late.
    Skip,
    /// Run the next tick at once, without waiting, and count it in [`Stats::late`]; keep doing
    /// so until a tick ends before the following deadline, at which point the loop is back on
    /// the grid. Every slot is run, so the controller's integrators see exactly one period per
    /// update, but the catch-up ticks act on their samples late. Under a sustained overload
    /// (every update longer than the period) the loop falls behind without bound.
    RunLate,
}

/// One tick handed out by [`Pacer::wait`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Grid index `n` of the tick: its deadline is `d_0 + n P`.
    pub slot: u64,
    /// The deadline (ns).
    pub deadline: u64,
    /// When the tick actually started (ns), `>= deadline`.
    pub start: u64,
    /// Whether the tick was run behind schedule to catch up after an overrun
    /// ([`OverrunPolicy::RunLate`] only).
    pub late: bool,
}

impl Tick {
    /// `start - deadline` (ns).
    #[inline]
    pub fn jitter(&self) -> u64 {
        self.start.saturating_sub(self.deadline)
    }
}

/// What [`Pacer::finish`] measured about one tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickReport {
    pub slot: u64,
    /// `start - deadline` (ns).
    pub jitter: u64,
    /// `end - start` (ns): the work done in the tick.
    pub exec: u64,
    pub late: bool,
    /// The tick ended after the next deadline while it was itself on schedule.
    pub overrun: bool,
    /// Slots dropped after this tick ([`OverrunPolicy::Skip`]).
    pub skipped: u64,
}

/// Counters and extremes over every finished tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Ticks run (finished).
    pub ticks: u64,
    /// Ticks that were on schedule (not late) and ended after the next deadline: the events
    /// that put the loop behind. Under [`OverrunPolicy::RunLate`] a catch-up tick that also ends
    /// past its next deadline prolongs the same overrun and is counted in `late` only.
    pub overruns: u64,
    /// Slots dropped by [`OverrunPolicy::Skip`].
    pub skipped: u64,
    /// Ticks run behind schedule by [`OverrunPolicy::RunLate`].
    pub late: u64,
    /// Execution time of the last tick and the worst one (ns).
    pub last_exec: u64,
    pub worst_exec: u64,
    /// Sum of the execution times (ns), for the mean.
    pub total_exec: u64,
    /// Jitter (`start - deadline`) of the last tick and the worst one (ns); late ticks included.
    pub last_jitter: u64,
    pub worst_jitter: u64,
    /// Sum of the jitters (ns), for the mean.
    pub total_jitter: u64,
}

impl Stats {
    /// Mean execution time (ns); 0 before the first tick.
    pub fn mean_exec(&self) -> f64 {
        if self.ticks == 0 {
            0.0
        } else {
            self.total_exec as f64 / self.ticks as f64
        }
    }

    /// Mean jitter (ns); 0 before the first tick.
    pub fn mean_jitter(&self) -> f64 {
        if self.ticks == 0 {
            0.0
        } else {
            self.total_jitter as f64 / self.ticks as f64
        }
    }
}

/// The period (ns) of a loop at `rate_hz`, rounded to the nanosecond.
pub fn period_ns(rate_hz: f64) -> Result<u64, CoreError> {
    let rate = crate::error::positive("rate_hz", rate_hz)?;
    let p = crate::math::round(1e9 / rate);
    if !(1.0..=1e18).contains(&p) {
        return Err(CoreError::OutOfRange {
            field: "rate_hz",
            value: rate_hz,
            allowed: "between 1e-9 Hz and 1 GHz",
        });
    }
    Ok(p as u64)
}

/// The schedule of a fixed-rate loop and its statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pacer {
    period: u64,
    policy: OverrunPolicy,
    /// Slot and deadline of the next tick.
    next_slot: u64,
    next_deadline: u64,
    /// The next tick is run behind schedule (RunLate after an overrun).
    next_late: bool,
    stats: Stats,
}

impl Pacer {
    /// A loop of period `period` ns whose slot 0 has deadline `first_deadline` (typically
    /// `clock.now()`).
    pub fn new(period: u64, policy: OverrunPolicy, first_deadline: u64) -> Result<Self, CoreError> {
        if period == 0 {
            return Err(CoreError::Invalid {
                field: "period",
                reason: "must be at least 1 ns",
            });
        }
        Ok(Self {
            period,
            policy,
            next_slot: 0,
            next_deadline: first_deadline,
            next_late: false,
            stats: Stats::default(),
        })
    }

    /// The period (ns).
    pub fn period(&self) -> u64 {
        self.period
    }

    pub fn policy(&self) -> OverrunPolicy {
        self.policy
    }

    /// Slot and deadline of the tick the next [`wait`](Self::wait) hands out.
    pub fn next(&self) -> (u64, u64) {
        (self.next_slot, self.next_deadline)
    }

    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Wait for the next deadline (not at all for a late tick) and start the tick.
    pub fn wait<C: Clock>(&mut self, clock: &C) -> Tick {
        if !self.next_late {
            clock.sleep_until(self.next_deadline);
        }
        Tick {
            slot: self.next_slot,
            deadline: self.next_deadline,
            start: clock.now(),
            late: self.next_late,
        }
    }

    /// End `tick` now: record its execution time and jitter, detect an overrun and schedule
    /// the next tick according to the policy.
    pub fn finish<C: Clock>(&mut self, clock: &C, tick: &Tick) -> TickReport {
        let end = clock.now();
        let exec = end.saturating_sub(tick.start);
        let jitter = tick.jitter();
        let st = &mut self.stats;
        st.ticks += 1;
        st.last_exec = exec;
        st.worst_exec = st.worst_exec.max(exec);
        st.total_exec = st.total_exec.saturating_add(exec);
        st.last_jitter = jitter;
        st.worst_jitter = st.worst_jitter.max(jitter);
        st.total_jitter = st.total_jitter.saturating_add(jitter);
        if tick.late {
            st.late += 1;
        }

        self.next_slot = tick.slot + 1;
        self.next_deadline = tick.deadline + self.period;
        self.next_late = false;
        let behind = end > self.next_deadline;
        let overrun = behind && !tick.late;
        if overrun {
            st.overruns += 1;
        }
        let mut skipped = 0;
        if behind {
            match self.policy {
                OverrunPolicy::Skip => {
                    // The first slot whose deadline is at or after `end`.
                    skipped = (end - self.next_deadline).div_ceil(self.period);
                    st.skipped += skipped;
                    self.next_slot += skipped;
                    self.next_deadline += skipped * self.period;
                }
                OverrunPolicy::RunLate => self.next_late = true,
            }
        }
        TickReport {
            slot: tick.slot,
            jitter,
            exec,
            late: tick.late,
            overrun,
            skipped,
        }
    }

    /// Run ticks until `body` breaks: `wait`, `body(&tick)`, `finish`, and `report` with what
    /// was measured.
    pub fn run<C, B, R>(&mut self, clock: &C, mut body: B, mut report: R)
    where
        C: Clock,
        B: FnMut(&Tick) -> ControlFlow<()>,
        R: FnMut(&TickReport),
    {
        loop {
            let tick = self.wait(clock);
            let flow = body(&tick);
            let r = self.finish(clock, &tick);
            report(&r);
            if flow.is_break() {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::cell::Cell;

    const P: u64 = 1000;

    /// Time moves only when the loop sleeps or the update "works"; `latency` is added to every
    /// real wait, like an OS waking the thread late.
    struct FakeClock {
        now: Cell<u64>,
        latency: u64,
    }

    impl FakeClock {
        fn new(latency: u64) -> Self {
            Self {
                now: Cell::new(0),
                latency,
            }
        }
        fn work(&self, ns: u64) {
            self.now.set(self.now.get() + ns);
        }
    }

    impl Clock for FakeClock {
        fn now(&self) -> u64 {
            self.now.get()
        }
        fn sleep_until(&self, deadline: u64) {
            if deadline > self.now.get() {
                self.now.set(deadline + self.latency);
            }
        }
    }

    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Seen {
        slot: u64,
        start: u64,
        late: bool,
    }

    /// `ticks` ticks whose update takes `cost` ns, except every 10th (ticks 9, 19, ...) which
    /// takes 2.5 periods.
    fn fly(
        policy: OverrunPolicy,
        ticks: usize,
        cost: u64,
        latency: u64,
    ) -> (Stats, [Seen; 64], [TickReport; 64]) {
        let clock = FakeClock::new(latency);
        let mut pacer = Pacer::new(P, policy, 0).unwrap();
        let blank = Seen {
            slot: 0,
            start: 0,
            late: false,
        };
        let mut seen = [blank; 64];
        let mut reports = [TickReport {
            slot: 0,
            jitter: 0,
            exec: 0,
            late: false,
            overrun: false,
            skipped: 0,
        }; 64];
        let mut i = 0;
        let mut j = 0;
        pacer.run(
            &clock,
            |tick| {
                seen[i] = Seen {
                    slot: tick.slot,
                    start: tick.start,
                    late: tick.late,
                };
                clock.work(if i % 10 == 9 { 5 * P / 2 } else { cost });
                i += 1;
                if i == ticks {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            },
            |r| {
                reports[j] = *r;
                j += 1;
            },
        );
        assert_eq!((i, j), (ticks, ticks));
        (*pacer.stats(), seen, reports)
    }

    #[test]
    fn skip_drops_the_missed_slots_and_stays_on_the_grid() {
        let (st, seen, rep) = fly(OverrunPolicy::Skip, 30, 300, 0);
        assert_eq!((st.ticks, st.overruns, st.skipped, st.late), (30, 3, 6, 0));
        // A 2.5-period update in slot n ends at n P + 2.5 P: slots n + 1, n + 2 are dropped and
        // the loop resumes at n + 3, on the grid.
        for (i, s) in seen[..30].iter().enumerate() {
            let slot = i as u64 + 2 * (i as u64 / 10);
            assert_eq!(
                *s,
                Seen {
                    slot,
                    start: slot * P,
                    late: false
                },
                "tick {i}"
            );
        }
        for (i, r) in rep[..30].iter().enumerate() {
            let slow = i % 10 == 9;
            assert_eq!(
                (r.overrun, r.skipped),
                (slow, if slow { 2 } else { 0 }),
                "tick {i}"
            );
            assert_eq!(r.exec, if slow { 2500 } else { 300 });
            assert_eq!(r.jitter, 0);
        }
        assert_eq!(
            (st.worst_exec, st.last_exec, st.worst_jitter),
            (2500, 2500, 0)
        );
        assert_eq!(st.total_exec, 27 * 300 + 3 * 2500);
    }

    #[test]
    fn run_late_catches_up_on_the_grid() {
        let (st, seen, rep) = fly(OverrunPolicy::RunLate, 30, 300, 0);
        // Slot 9 runs 9000..11500. Slot 10 starts at once (1500 late) and ends at 11800, past
        // slot 11's deadline; slot 11 starts 800 late and ends 12100; slot 12 starts 100 late and
        // ends 12400, before 13000: slot 13 is on time again. One overrun, three late ticks.
        assert_eq!((st.ticks, st.overruns, st.skipped, st.late), (30, 3, 0, 6));
        let mut expected = [(0u64, false); 30];
        for (i, e) in expected.iter_mut().enumerate() {
            let n = i as u64;
            *e = match i % 10 {
                0 if i > 0 => (n * P + 1500, true),
                1 if i > 1 => (n * P + 800, true),
                2 if i > 2 => (n * P + 100, true),
                _ => (n * P, false),
            };
        }
        for (i, s) in seen[..30].iter().enumerate() {
            let (start, late) = expected[i];
            assert_eq!(
                *s,
                Seen {
                    slot: i as u64,
                    start,
                    late
                },
                "tick {i}"
            );
            assert_eq!(rep[i].jitter, start - i as u64 * P);
            assert_eq!(rep[i].overrun, i % 10 == 9);
            assert_eq!(rep[i].skipped, 0);
        }
        assert_eq!(
            (st.worst_jitter, st.total_jitter),
            (1500, 2 * (1500 + 800 + 100))
        );
        assert_eq!(st.worst_exec, 2500);
    }

    #[test]
    fn run_late_with_instant_updates_runs_the_missed_slots_back_to_back() {
        let (st, seen, _) = fly(OverrunPolicy::RunLate, 20, 0, 0);
        assert_eq!((st.ticks, st.overruns, st.late), (20, 2, 2));
        // Slot 9 ends at 11500: slots 10 and 11 both start then, slot 12 waits for 12000.
        assert_eq!(
            seen[10],
            Seen {
                slot: 10,
                start: 11_500,
                late: true
            }
        );
        assert_eq!(
            seen[11],
            Seen {
                slot: 11,
                start: 11_500,
                late: true
            }
        );
        assert_eq!(
            seen[12],
            Seen {
                slot: 12,
                start: 12_000,
                late: false
            }
        );
    }

    #[test]
    fn wake_up_latency_is_jitter_and_does_not_drift() {
        // Every wait returns 70 ns late (slot 0, due at once, does not wait); the deadlines stay
        // at n P all the same.
        let (st, seen, _) = fly(OverrunPolicy::Skip, 9, 300, 70);
        assert_eq!((seen[0].slot, seen[0].start), (0, 0));
        for (i, s) in seen[1..9].iter().enumerate() {
            let n = i as u64 + 1;
            assert_eq!((s.slot, s.start), (n, n * P + 70));
        }
        assert_eq!(
            (st.overruns, st.skipped, st.worst_jitter, st.last_jitter),
            (0, 0, 70, 70)
        );
        assert_eq!(st.total_jitter, 8 * 70);
        assert_eq!(st.mean_exec(), 300.0);
    }

    #[test]
    fn ending_exactly_on_the_next_deadline_is_not_an_overrun() {
        let clock = FakeClock::new(0);
        for policy in [OverrunPolicy::Skip, OverrunPolicy::RunLate] {
            clock.now.set(5000);
            let mut pacer = Pacer::new(P, policy, 5000).unwrap();
            let t = pacer.wait(&clock);
            clock.work(P);
            let r = pacer.finish(&clock, &t);
            assert!(!r.overrun && r.skipped == 0);
            assert_eq!(pacer.next(), (1, 6000));
            let t = pacer.wait(&clock);
            assert_eq!((t.start, t.late), (6000, false));
            // One nanosecond more is an overrun.
            clock.work(P + 1);
            let r = pacer.finish(&clock, &t);
            assert!(r.overrun);
            match policy {
                OverrunPolicy::Skip => assert_eq!((r.skipped, pacer.next()), (1, (3, 8000))),
                OverrunPolicy::RunLate => assert_eq!((r.skipped, pacer.next()), (0, (2, 7000))),
            }
        }
    }

    #[test]
    fn periods_from_rates() {
        assert_eq!(period_ns(1000.0).unwrap(), 1_000_000);
        assert_eq!(period_ns(3000.0).unwrap(), 333_333);
        assert_eq!(period_ns(0.0).unwrap_err().field(), "rate_hz");
        assert_eq!(period_ns(1e10).unwrap_err().field(), "rate_hz");
        assert_eq!(
            Pacer::new(0, OverrunPolicy::Skip, 0).unwrap_err().field(),
            "period"
        );
    }
}
