//! A controller flying the simulated plant of the paper's Example 4.1 in an embedded-style
//! fixed-rate loop, paced by `quadctl_core::fixed_rate` on absolute deadlines.
//!
//! ```text
//! cargo run --release --example fixed_rate_loop -- --rate 1000 --seconds 10 \
//!     [--lockstep] [--policy skip|run-late] [--controller NAME] [--spin-us 50]
//! ```
//!
//! By default the loop follows the wall clock: it sleeps (`std::thread::sleep`) until shortly
//! before each absolute deadline and spins for the last `--spin-us` microseconds. With
//! `--lockstep` it runs in simulated time as fast as it can: the clock jumps over the idle
//! time, so execution times are real while every wait is free.
//!
//! Every tick does what a flight computer does in one period, with the plant standing in for
//! the vehicle: sample the reference, `Controller::update`, and then the disturbance and one
//! RK4 period of the plant under the new command. Slots dropped by the `skip` policy are flown
//! by the plant under the held command, as a real vehicle would.

use std::cell::Cell;
use std::hint::black_box;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use quadctl_core::closed_loop::check_envelope;
use quadctl_core::dynamics::position;
use quadctl_core::fixed_rate::{period_ns, Clock, OverrunPolicy, Pacer};
use quadctl_core::{AnyController, Controller, ControllerKind, Flight, Gains, Trajectory};

const USAGE: &str =
    "usage: fixed_rate_loop [--rate HZ] [--seconds S] [--lockstep] [--policy skip|run-late] \
                     [--controller rbfnn-intsmc|pd-intsmc|bs-nlhinf|intbs-nlhinf|se3] [--spin-us US]";

struct Args {
    rate: f64,
    seconds: f64,
    lockstep: bool,
    policy: OverrunPolicy,
    controller: ControllerKind,
    spin_us: u64,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        rate: 1000.0,
        seconds: 10.0,
        lockstep: false,
        policy: OverrunPolicy::Skip,
        controller: ControllerKind::RbfnnIntSmc,
        spin_us: 50,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let (key, inline) = match arg.split_once('=') {
            Some((k, v)) => (k.to_string(), Some(v.to_string())),
            None => (arg.clone(), None),
        };
        if key == "--lockstep" {
            a.lockstep = true;
            continue;
        }
        if key == "--help" || key == "-h" {
            return Err(String::new());
        }
        if ![
            "--rate",
            "--seconds",
            "--spin-us",
            "--policy",
            "--controller",
        ]
        .contains(&key.as_str())
        {
            return Err(format!("unknown option {key}"));
        }
        let value = match inline {
            Some(v) => v,
            None => it.next().ok_or_else(|| format!("{key} needs a value"))?,
        };
        let number = |v: &str| {
            v.parse::<f64>()
                .map_err(|_| format!("{key}: not a number: {v}"))
        };
        match key.as_str() {
            "--rate" => a.rate = number(&value)?,
            "--seconds" => a.seconds = number(&value)?,
            "--spin-us" => {
                a.spin_us = value
                    .parse()
                    .map_err(|_| format!("--spin-us: not an integer: {value}"))?
            }
            "--policy" => {
                a.policy = match value.as_str() {
                    "skip" => OverrunPolicy::Skip,
                    "run-late" => OverrunPolicy::RunLate,
                    _ => return Err(format!("--policy: expected skip or run-late, got {value}")),
                }
            }
            "--controller" => {
                a.controller = ControllerKind::from_name(&value).map_err(|e| e.to_string())?
            }
            _ => unreachable!("options are checked above"),
        }
    }
    Ok(a)
}

/// The wall clock: `Instant` from the start of the program; waits by sleeping until `spin`
/// ns before the deadline, then spinning.
struct WallClock {
    origin: Instant,
    spin: u64,
}

impl Clock for WallClock {
    fn now(&self) -> u64 {
        self.origin.elapsed().as_nanos() as u64
    }

    fn sleep_until(&self, deadline: u64) {
        loop {
            let now = self.now();
            if now >= deadline {
                return;
            }
            let left = deadline - now;
            if left > self.spin {
                std::thread::sleep(Duration::from_nanos(left - self.spin));
            } else {
                std::hint::spin_loop();
            }
        }
    }
}

/// Simulated time for `--lockstep`: real time plus all the idle time jumped over, so a wait
/// costs nothing and the work of a tick is still measured for real.
struct LockstepClock {
    origin: Instant,
    jumped: Cell<u64>,
}

impl Clock for LockstepClock {
    fn now(&self) -> u64 {
        self.origin.elapsed().as_nanos() as u64 + self.jumped.get()
    }

    fn sleep_until(&self, deadline: u64) {
        let now = self.now();
        if deadline > now {
            self.jumped.set(self.jumped.get() + (deadline - now));
        }
    }
}

/// Nearest-rank percentile of sorted data.
fn percentile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn summary(name: &str, data: &mut [u64], with_p999: bool) {
    data.sort_unstable();
    let p999 = if with_p999 {
        format!("  p99.9 {:>8}", percentile(data, 0.999))
    } else {
        String::new()
    };
    println!(
        "{name:<34} median {:>8}  p99 {:>8}{p999}  max {:>8}",
        percentile(data, 0.5),
        percentile(data, 0.99),
        data.last().copied().unwrap_or(0),
    );
}

struct Run {
    stats: quadctl_core::fixed_rate::Stats,
    update_ns: Vec<u64>,
    period_ns: Vec<u64>,
    jitter_ns: Vec<u64>,
    final_error: f64,
    max_error_after_8s: f64,
    t_end: f64,
    diverged_at: Option<f64>,
    elapsed: Duration,
}

fn fly<C: Clock>(args: &Args, clock: &C) -> Result<Run, String> {
    let flight = Flight {
        rate_hz: args.rate,
        duration: args.seconds,
        // Example 4.1's steps that start within `--seconds`.
        disturbances: quadctl_core::disturbance::Disturbances::paper_steps().until(args.seconds),
        ..Flight::paper_4_1()
    }
    .validate()
    .map_err(|e| e.to_string())?;
    let period = period_ns(args.rate).map_err(|e| e.to_string())?;
    let n = flight.steps();
    let h = flight.period();
    let mut controller = AnyController::new(
        args.controller,
        &flight.params,
        &Gains::default(),
        args.rate,
    )
    .map_err(|e| e.to_string())?;
    controller.reset();

    let cap = n as usize;
    let (mut update_ns, mut period_ns, mut jitter_ns) = (
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
        Vec::with_capacity(cap),
    );
    let mut s = flight.initial_state;
    // The plant is at `plant_slot`; `held` is the command the actuators hold.
    let mut plant_slot = 0u64;
    let mut held = [0.0; 4];
    let mut max_error_after_8s: f64 = 0.0;
    let mut diverged_at = None;
    let started = Instant::now();
    let mut pacer =
        Pacer::new(period, args.policy, clock.now() + period).map_err(|e| e.to_string())?;

    while pacer.next().0 < n {
        let tick = pacer.wait(clock);
        // Slots dropped by the skip policy: the vehicle flew them under the held command.
        while plant_slot < tick.slot {
            let t = plant_slot as f64 * h;
            let (force, torque) = flight
                .disturbances
                .at(t, &flight.disturbances.noise_at(plant_slot));
            s = flight.plant_step(&s, plant_slot, &held, force, torque);
            plant_slot += 1;
        }
        let t = tick.slot as f64 * h;
        let r = flight.trajectory.sample(t);
        let xi = position(&s);
        let t0 = Instant::now();
        let u = black_box(controller.update(black_box(t), black_box(&s), black_box(&r)));
        update_ns.push(t0.elapsed().as_nanos() as u64);
        held = u;
        let (force, torque) = flight
            .disturbances
            .at(t, &flight.disturbances.noise_at(tick.slot));
        s = flight.plant_step(&s, tick.slot, &u, force, torque);
        plant_slot = tick.slot + 1;
        let report = pacer.finish(clock, &tick);

        period_ns.push(report.exec);
        jitter_ns.push(report.jitter);
        if t >= 8.0 {
            max_error_after_8s = max_error_after_8s.max((r.pos - xi).norm());
        }
        if check_envelope(&s).is_some() || u.iter().any(|x| !x.is_finite()) {
            diverged_at = Some(t + h);
            break;
        }
    }
    while diverged_at.is_none() && plant_slot < n {
        let t = plant_slot as f64 * h;
        let (force, torque) = flight
            .disturbances
            .at(t, &flight.disturbances.noise_at(plant_slot));
        s = flight.plant_step(&s, plant_slot, &held, force, torque);
        plant_slot += 1;
    }
    let t_end = plant_slot as f64 * h;
    let final_error = (flight.trajectory.sample(t_end).pos - position(&s)).norm();
    Ok(Run {
        stats: *pacer.stats(),
        update_ns,
        period_ns,
        jitter_ns,
        final_error,
        max_error_after_8s,
        t_end,
        diverged_at,
        elapsed: started.elapsed(),
    })
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(msg) => {
            if !msg.is_empty() {
                eprintln!("error: {msg}");
            }
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    let run = if args.lockstep {
        fly(
            &args,
            &LockstepClock {
                origin: Instant::now(),
                jumped: Cell::new(0),
            },
        )
    } else {
        fly(
            &args,
            &WallClock {
                origin: Instant::now(),
                spin: args.spin_us * 1000,
            },
        )
    };
    let mut run = match run {
        Ok(r) => r,
        Err(msg) => {
            eprintln!("error: {msg}");
            return ExitCode::from(2);
        }
    };

    let period = period_ns(args.rate).unwrap_or(0);
    let policy = match args.policy {
        OverrunPolicy::Skip => "skip",
        OverrunPolicy::RunLate => "run-late",
    };
    let clock = if args.lockstep {
        "lockstep (simulated time, idle time skipped)".to_string()
    } else {
        format!("wall clock (sleep, then spin the last {} us)", args.spin_us)
    };
    println!(
        "controller {}, {} Hz (period {} ns), {} s of flight, policy {policy}, {clock}",
        args.controller.name(),
        args.rate,
        period,
        args.seconds
    );
    let st = run.stats;
    println!(
        "slots {}: ticks {}, overruns {}, skipped {}, late {}   (ran in {:.3} s)",
        st.ticks + st.skipped,
        st.ticks,
        st.overruns,
        st.skipped,
        st.late,
        run.elapsed.as_secs_f64()
    );
    println!("times in ns:");
    summary("loop jitter (start - deadline)", &mut run.jitter_ns, false);
    summary("update alone", &mut run.update_ns, true);
    summary("whole period (ref+update+RK4)", &mut run.period_ns, true);
    match run.diverged_at {
        Some(t) => println!("flight DIVERGED at t = {t:.3} s"),
        None => {
            let after = if args.seconds > 8.0 {
                format!(", max after 8 s {:.4} m", run.max_error_after_8s)
            } else {
                String::new()
            };
            println!(
                "final position error at t = {:.3} s: {:.4} m{after}",
                run.t_end, run.final_error
            );
        }
    }
    if run.diverged_at.is_some() {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
