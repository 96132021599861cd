//! Benchmark of the pairs' plan (`fibregrasp::pairs::plan`) on generated
//! bench frames: the generator's defaults (2452×2056 px at 11 µm/px with
//! the ring, 4–55 fibres with fines, trash and the hard cases), each
//! analysed once beforehand with its foreground; only the plan is timed.
//! Target: ≤ 1 ms per frame on top of the analysis.
//!
//! Criterion times the plan over the whole set of frames (the mean per
//! frame is its figure divided by the frames); then every frame's plan is
//! timed alone, by the thread's CPU clock (on a shared machine wall time
//! counts the time other processes held the core), best of a few runs,
//! and the median, 95th percentile and largest over the frames are
//! printed with the load average.
//!
//! ```sh
//! cargo bench --bench pairs
//! FIBREGRASP_BENCH_FRAMES=100 cargo bench --bench pairs   # frames (seeds 1..=N); 40 by default
//! ```

use criterion::Criterion;
use fibregrasp::analysis::{analyze_with_foreground, Analysed};
use fibregrasp::calibration::Calibration;
use fibregrasp::config::PairsParams;
use fibregrasp::pairs::plan;
use fibregrasp::synth::{self, SceneSpec};

/// This thread's CPU time (ms).
fn thread_cpu_ms() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill in.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 / 1e6
}

/// The 1-, 5- and 15-minute load averages, as /proc/loadavg states them.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn frames(n: u64) -> Vec<Analysed> {
    let spec = SceneSpec::default();
    let params = spec.oracle_params();
    (1..=n)
        .map(|seed| analyze_with_foreground(&synth::render(&spec, seed).image, &params))
        .collect()
}

fn main() {
    let n: u64 = std::env::var("FIBREGRASP_BENCH_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let set = frames(n);
    let params = PairsParams::default();
    let cal = Calibration::default();
    let run = |a: &Analysed| plan(&a.result, Some(&a.foreground), &params, &cal).len();

    let mut c = Criterion::default().configure_from_args().sample_size(10);
    c.bench_function(&format!("pairs_plan/{n}_frames"), |b| {
        b.iter(|| set.iter().map(run).sum::<usize>())
    });
    c.final_summary();

    let mut times: Vec<(f64, u64)> = set
        .iter()
        .zip(1u64..)
        .map(|(a, seed)| {
            let best = (0..5)
                .map(|_| {
                    let t0 = thread_cpu_ms();
                    std::hint::black_box(run(a));
                    thread_cpu_ms() - t0
                })
                .fold(f64::INFINITY, f64::min);
            (best, seed)
        })
        .collect();
    times.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    let slowest: Vec<String> = times
        .iter()
        .rev()
        .take(3)
        .map(|(_, s)| s.to_string())
        .collect();
    println!(
        "pairs_plan: thread CPU time per frame over {n} frames (seeds 1..={n}, best of 5): \
         median {:.3} ms, p95 {:.3} ms, largest {:.3} ms (slowest seeds {}); load average {}",
        q(0.5).0,
        q(0.95).0,
        q(1.0).0,
        slowest.join(", "),
        load_average()
    );
}
