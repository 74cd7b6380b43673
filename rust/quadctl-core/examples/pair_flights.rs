//! Two flights on one thread: one after the other (`fly` twice) against side by side
//! (`closed_loop::fly_pair`, what a batch's workers run), alternating, with the metrics
//! recorder (a sweep) and with none; the figures of benches/README.md, round 3. Also checks
//! that the pair's outcomes and metrics are those of the flights alone.
//!
//! ```sh
//! cargo run --release -p quadctl-core --example pair_flights            # 8 repeats, 4 rounds
//! ROUNDS=2 REPEAT=4 cargo run --release -p quadctl-core --example pair_flights
//! ```

use quadctl_core::closed_loop::{fly, fly_pair, Discard, Recorder};
use quadctl_core::metrics::{MetricsConfig, MetricsRecorder};
use quadctl_core::{AnyController, ControllerKind, Flight, Gains};
use std::time::Instant;

fn controller(f: &Flight) -> AnyController {
    AnyController::new(
        ControllerKind::RbfnnIntSmc,
        &f.params,
        &Gains::default(),
        f.rate_hz,
    )
    .expect("the paper's controller")
}

/// Milliseconds to fly `a` and `b` one after the other, or side by side, with recorders from
/// `recorder`; and a text of what they gave (outcomes and metrics) to compare.
fn two<R: Recorder>(
    a: &Flight,
    b: &Flight,
    paired: bool,
    recorder: impl Fn(&Flight) -> R,
    summary: impl Fn(&R) -> String,
) -> (f64, String) {
    let (mut ca, mut cb) = (controller(a), controller(b));
    let (mut ra, mut rb) = (recorder(a), recorder(b));
    let start = Instant::now();
    let (oa, ob) = if paired {
        let (oa, ob) = fly_pair((a, &mut ca, &mut ra), (b, &mut cb, &mut rb));
        (oa.unwrap(), ob.unwrap())
    } else {
        (
            fly(a, &mut ca, &mut ra).unwrap(),
            fly(b, &mut cb, &mut rb).unwrap(),
        )
    };
    let ms = start.elapsed().as_secs_f64() * 1e3;
    (
        ms,
        format!("{oa:?} {ob:?} {} {}", summary(&ra), summary(&rb)),
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let var = |name: &str, default: usize| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let (rounds, repeat) = (var("ROUNDS", 4), var("REPEAT", 8));
    let a = Flight::paper_4_1()
        .validate()
        .expect("Example 4.1 is valid");
    let mut b = a;
    b.initial_state[0] += 1e-3; // another flight, the same reference
    let metrics = |f: &Flight| MetricsRecorder::new(f, MetricsConfig::default());
    let metrics_text = |m: &MetricsRecorder| format!("{:?}", m.finish());
    println!("two paper-4.1 flights, medians of {repeat} alternating repeats (ms)");
    for round in 0..rounds {
        let mut t = [vec![], vec![], vec![], vec![]];
        for _ in 0..repeat {
            let (s, alone) = two(&a, &b, false, metrics, metrics_text);
            let (p, side) = two(&a, &b, true, metrics, metrics_text);
            assert_eq!(alone, side, "a pair gives what the flights give alone");
            t[0].push(s);
            t[1].push(p);
            t[2].push(two(&a, &b, false, |_| Discard, |_| String::new()).0);
            t[3].push(two(&a, &b, true, |_| Discard, |_| String::new()).0);
        }
        let [s, p, sd, pd] = t.map(median);
        println!(
            "round {round}: metrics: one after the other {s:.2}, side by side {p:.2} ({:.3}); \
             no recorder: {sd:.2}, {pd:.2} ({:.3})",
            p / s,
            pd / sd
        );
    }
}
