//! One flight of Example 4.1 with the proposed controller and the metrics recorder, the
//! workload of the profiles of benches/README.md (callgrind instruction counts, `perf` shares).
//!
//! ```sh
//! cargo build --release -p quadctl-core --example profile_flight
//! valgrind --tool=callgrind target/release/examples/profile_flight     # one flight
//! REPEAT=30 target/release/examples/profile_flight                      # median and minimum
//! ```

use quadctl_core::closed_loop::{fly, Discard};
use quadctl_core::metrics::{MetricsConfig, MetricsRecorder};
use quadctl_core::{AnyController, ControllerKind, Flight, Gains};

/// One 40 s flight at 1 kHz (40,001 samples), its metrics computed and discarded.
fn one() {
    let flight = Flight::paper_4_1()
        .validate()
        .expect("Example 4.1 is valid");
    let mut c = AnyController::new(
        ControllerKind::RbfnnIntSmc,
        &flight.params,
        &Gains::default(),
        flight.rate_hz,
    )
    .expect("the paper's controller");
    let mut rec = (
        Discard,
        MetricsRecorder::new(&flight, MetricsConfig::default()),
    );
    let out = fly(&flight, &mut c, &mut rec).expect("a valid flight");
    std::hint::black_box((out, rec.1.finish()));
}

fn main() {
    // REPEAT=n: n flights, then the median and the minimum time of one.
    let n: usize = std::env::var("REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut ms: Vec<f64> = (0..n)
        .map(|_| {
            let t = std::time::Instant::now();
            one();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    if n > 1 {
        println!("median {:.2} ms  min {:.2} ms", ms[n / 2], ms[0]);
    }
}
