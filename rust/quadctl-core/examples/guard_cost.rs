//! What the controller's guard costs: `update` and `try_update` timed in alternation on the
//! same inputs, so that both see the same machine (on a shared, loaded machine two separate
//! benchmark runs differ by more than the guard costs).
//!
//! For each controller: fly Example 4.1 to 12 s, keep the controller and the next 64 inputs,
//! then in each of `--rounds` rounds time 64 `update`s and 64 `try_update`s (each from a copy
//! of the kept controller; the order alternates between rounds). Reported per update: the
//! minimum and median over rounds of each, the median of the per-round difference, and the
//! guard's checks alone (inputs and states, without the copy and the update).
//!
//! ```sh
//! cargo run --release --example guard_cost -- --rounds 20000
//! ```

use std::hint::black_box;
use std::time::Instant;

use quadctl_core::controller::guard::check_inputs;
use quadctl_core::{closed_loop::check_envelope, Trajectory};
use quadctl_core::{AnyController, Controller, ControllerKind, Flight, Gains, RefSample, State};

const SAMPLES: usize = 64;

struct Input {
    t: f64,
    s: State,
    r: RefSample,
}

/// The controller as it is at 12 s into Example 4.1, and the inputs of the next 64 periods.
fn mid_flight(kind: ControllerKind) -> (AnyController, Vec<Input>) {
    let flight = Flight::paper_4_1();
    let h = flight.period();
    let mut c = AnyController::new(kind, &flight.params, &Gains::default(), flight.rate_hz)
        .expect("valid controller");
    c.reset();
    let mut s = flight.initial_state;
    let mut kept = None;
    let mut inputs = Vec::new();
    for k in 0..12_000 + SAMPLES as u64 {
        let t = k as f64 * h;
        let r = flight.trajectory.sample(t);
        if k == 12_000 {
            kept = Some(c.clone());
        }
        if k >= 12_000 {
            inputs.push(Input { t, s, r });
        }
        let u = c.update(t, &s, &r);
        let noise = flight.disturbances.noise_at(k);
        let (force, torque) = flight.disturbances.at(t, &noise);
        s = flight.plant_step(&s, k, &u, force, torque);
        assert!(check_envelope(&s).is_none(), "Example 4.1 does not diverge");
    }
    (kept.expect("kept at 12 s"), inputs)
}

/// Nanoseconds per call of `f` over the inputs, from a fresh copy of `c`.
fn time_per_call(
    c: &AnyController,
    inputs: &[Input],
    f: impl Fn(&mut AnyController, &Input),
) -> f64 {
    let mut c = c.clone();
    let t0 = Instant::now();
    for x in inputs {
        f(&mut c, x);
    }
    t0.elapsed().as_nanos() as f64 / inputs.len() as f64
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut rounds = 20_000usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--rounds" => {
                rounds = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--rounds N")
            }
            other => panic!("unknown argument {other}; use --rounds N"),
        }
    }
    println!("ns per update, {rounds} rounds of {SAMPLES} updates each");
    println!(
        "{:14} {:>12} {:>12} {:>16} {:>16} {:>14}",
        "controller", "update min", "update med", "try_update min", "try_update med", "extra (med)"
    );
    // The paper's four controllers: SE3 cannot hold Example 4.1's disturbance steps (it has no
    // integral action), and the inputs are taken from that flight.
    for kind in ControllerKind::ALL
        .into_iter()
        .filter(|&k| k != ControllerKind::Se3)
    {
        let (c, inputs) = mid_flight(kind);
        let plain = |c: &mut AnyController, x: &Input| {
            black_box(c.update(black_box(x.t), black_box(&x.s), black_box(&x.r)));
        };
        let checked = |c: &mut AnyController, x: &Input| {
            let u = c.try_update(black_box(x.t), black_box(&x.s), black_box(&x.r));
            black_box(u.expect("mid-flight inputs are fine"));
        };
        let checks = |c: &mut AnyController, x: &Input| {
            black_box(check_inputs(black_box(x.t), black_box(&x.s), black_box(&x.r)).is_ok());
            black_box(black_box(&*c).nonfinite_state());
        };
        let (mut a, mut b, mut d, mut g) = (vec![], vec![], vec![], vec![]);
        for round in 0..rounds {
            let (ta, tb) = if round % 2 == 0 {
                let ta = time_per_call(&c, &inputs, plain);
                (ta, time_per_call(&c, &inputs, checked))
            } else {
                let tb = time_per_call(&c, &inputs, checked);
                (time_per_call(&c, &inputs, plain), tb)
            };
            a.push(ta);
            b.push(tb);
            d.push(tb - ta);
            g.push(time_per_call(&c, &inputs, checks));
        }
        let (amin, bmin) = (
            a.iter().copied().fold(f64::INFINITY, f64::min),
            b.iter().copied().fold(f64::INFINITY, f64::min),
        );
        println!(
            "{:14} {:>12.1} {:>12.1} {:>16.1} {:>16.1} {:>14.1}   (checks alone: {:.1})",
            kind.name(),
            amin,
            median(&mut a),
            bmin,
            median(&mut b),
            median(&mut d),
            median(&mut g),
        );
    }
}
