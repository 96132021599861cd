//! Criterion benchmark of the analysis on full-size frames (2452×2056): a ring
//! of 16 mm inner diameter, ~50 fibres inside it (1–3.6 mm, 2–6 px wide,
//! straight to curly), some crossing, trash specks, and background noise.
//!
//! Reports the whole analysis — on one thread (`analyze`), and with the
//! blobs inspected on two (`Analyzer::new(2)`) — and the whole-image stages
//! (threshold, labelling, ring) under criterion, then prints the median of
//! every stage as `analyze` itself times it (`timing_ms.stages`), per-blob
//! stages summed over the frame's blobs.
//!
//! Wall-clock figures on a shared machine are inflated by whatever else runs,
//! so the bench also prints a load-independent figure: the analysing
//! thread's own CPU time per frame (`CLOCK_THREAD_CPUTIME_ID`), which counts
//! only the time the thread was on a core; with two threads, the process'
//! CPU time (`CLOCK_PROCESS_CPUTIME_ID`, both threads) and the wall time per
//! frame. Every figure is printed with the load average at the time.
//!
//! `FIBREGRASP_BENCH_FRAMES=N` skips criterion and only analyses N frames
//! (after one warm-up analysis) and prints their CPU times: the mode to run
//! under `valgrind --tool=callgrind`, whose instruction counts do not depend
//! on the load at all (see the README's "Analysis speed").

use criterion::Criterion;
use fibregrasp::analysis::hysteresis::label_hysteresis_on;
use fibregrasp::analysis::label::{label, Connectivity};
use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::analysis::{analyze, ring, threshold, Analyzer};
use fibregrasp::contract::AnalysisResult;
use fibregrasp::synth::draw::{arc, draw_fibre, draw_ring};
use image::GrayImage;
use rand::{Rng, SeedableRng};

/// A full frame with `fibres` fibres inside the ring.
fn frame(seed: u64, fibres: usize) -> GrayImage {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (2452u32, 2056u32);
    let mut img = GrayImage::from_fn(w, h, |_, _| image::Luma([0]));
    for p in img.pixels_mut() {
        p[0] = 8 + rng.gen_range(0..14);
    }
    let c = [1226.0, 1028.0];
    draw_ring(&mut img, c, 727.0, 800.0, 170);
    for _ in 0..fibres {
        let len: f64 = rng.gen_range(95.0..330.0);
        let r: f64 = rng.gen_range(0.0..560.0);
        let t: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let start = [c[0] + r * t.cos(), c[1] + r * t.sin()];
        let angle = rng.gen_range(0.0..360.0);
        let bend = if rng.gen_bool(0.2) {
            rng.gen_range(-200.0..200.0)
        } else {
            rng.gen_range(-30.0..30.0)
        };
        let width = rng.gen_range(2.0..6.0);
        let value = rng.gen_range(120..230);
        draw_fibre(&mut img, &arc(start, angle, bend, len), width, value);
    }
    for _ in 0..200 {
        let p = [rng.gen_range(450.0..2000.0), rng.gen_range(300.0..1750.0)];
        let q = [
            p[0] + rng.gen_range(-6.0..6.0),
            p[1] + rng.gen_range(-6.0..6.0),
        ];
        draw_fibre(&mut img, &[p, q], rng.gen_range(1.5..4.0), 200);
    }
    img
}

/// The CPU time `clock` has counted so far (s).
fn cpu_time(clock: libc::clockid_t) -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock ids passed are
    // constants Linux supports.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime({clock}) failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The CPU time this thread has used so far (s).
fn thread_cpu_time() -> f64 {
    cpu_time(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// The 1-, 5- and 15-minute load averages, as /proc/loadavg states them.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".to_string())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Thread CPU time (ms) of each of `n` analyses, cycling through `frames`.
fn cpu_times(frames: &[GrayImage], p: &AnalysisParams, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t0 = thread_cpu_time();
            let r = analyze(&frames[k % frames.len()], p);
            let t1 = thread_cpu_time();
            std::hint::black_box(r);
            (t1 - t0) * 1e3
        })
        .collect()
}

fn print_cpu_times(mut v: Vec<f64>, load_before: &str) {
    let min = v.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "thread CPU time per frame over {} analyses: median {:.2} ms, min {:.2} ms \
         (load average {load_before} before, {} after)",
        v.len(),
        median(&mut v),
        min,
        load_average()
    );
}

/// Process CPU time and wall time (ms) of each of `n` analyses on
/// `analyzer`'s threads, cycling through `frames`.
fn two_thread_times(
    frames: &[GrayImage],
    p: &AnalysisParams,
    analyzer: &Analyzer,
    n: usize,
) -> (Vec<f64>, Vec<f64>) {
    (0..n)
        .map(|k| {
            let (c0, t0) = (
                cpu_time(libc::CLOCK_PROCESS_CPUTIME_ID),
                std::time::Instant::now(),
            );
            let r = analyzer.analyze(&frames[k % frames.len()], p);
            let wall = t0.elapsed().as_secs_f64() * 1e3;
            let cpu = (cpu_time(libc::CLOCK_PROCESS_CPUTIME_ID) - c0) * 1e3;
            std::hint::black_box(r);
            (cpu, wall)
        })
        .unzip()
}

/// Prints the median of each stage's time, and of the whole analysis', over
/// 40 analyses by `analysis(k)`, k = 0, 1, ...
fn print_stage_medians(title: &str, analysis: impl Fn(usize) -> AnalysisResult) {
    let mut per: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    let mut totals = Vec::new();
    for k in 0..40 {
        let r = analysis(k);
        totals.push(r.timing_ms.total);
        for (s, v) in r.timing_ms.stages {
            per.entry(s).or_default().push(v);
        }
    }
    eprintln!("{title} (ms, load average {}):", load_average());
    for (s, v) in per.iter_mut() {
        eprintln!("  {s:<12} {:8.3}", median(v));
    }
    eprintln!("  {:<12} {:8.3}", "total", median(&mut totals));
}

fn frames() -> Vec<GrayImage> {
    (0..4).map(|s| frame(s, 50)).collect()
}

fn bench(c: &mut Criterion, frames: &[GrayImage]) {
    let p = AnalysisParams::default();
    let r = analyze(&frames[0], &p);
    let mut counts = std::collections::BTreeMap::new();
    for o in &r.objects {
        *counts.entry(o.status.as_str()).or_insert(0) += 1;
    }
    eprintln!("frame 0: {} objects {counts:?}", r.objects.len());
    eprintln!("load average before criterion: {}", load_average());

    let mut g = c.benchmark_group("full_frame_50_fibres");
    g.sample_size(30);
    let mut i = 0;
    g.bench_function("analyze", |b| {
        b.iter(|| {
            i += 1;
            analyze(&frames[i % frames.len()], &p)
        })
    });
    let two = Analyzer::new(2).expect("two threads");
    let mut i = 0;
    g.bench_function("analyze, 2 threads", |b| {
        b.iter(|| {
            i += 1;
            two.analyze(&frames[i % frames.len()], &p)
        })
    });
    g.bench_function("threshold", |b| {
        b.iter(|| threshold::binarize(&frames[0], 60))
    });
    let mask = threshold::binarize(&frames[0], 60);
    g.bench_function("label", |b| b.iter(|| label(&mask, Connectivity::Eight)));
    let lab = label(&mask, Connectivity::Eight);
    // The analysis' own labelling: at T, grown down to the hysteresis level.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("two threads");
    for (name, pool) in [
        ("label, hysteresis", None),
        ("label, hysteresis, 2 threads", Some(&pool)),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| label_hysteresis_on(&frames[0], 60, 40, Connectivity::Eight, pool))
        });
    }
    let px = p.to_pixels();
    g.bench_function("ring", |b| {
        b.iter(|| ring::find_region(&lab, true, px.ring_min_diameter, px.border_margin))
    });
    g.finish();
    eprintln!("load average after criterion: {}", load_average());

    // Median per stage as analyze() reports it.
    print_stage_medians("median wall time per stage over 40 analyses", |k| {
        analyze(&frames[k % frames.len()], &p)
    });

    let load = load_average();
    print_cpu_times(cpu_times(frames, &p, 40), &load);

    // The same on two threads: the whole-image stages (threshold, label,
    // ring, valley) in wall time, the per-blob ones summed over the threads.
    print_stage_medians("2 threads: median time per stage over 40 analyses", |k| {
        two.analyze(&frames[k % frames.len()], &p)
    });

    let load = load_average();
    let (mut cpu, mut wall) = two_thread_times(frames, &p, &two, 40);
    eprintln!(
        "2 threads, over 40 analyses: wall time per frame median {:.2} ms, min {:.2} ms; \
         process CPU time median {:.2} ms (load average {load} before, {} after)",
        median(&mut wall),
        wall[0],
        median(&mut cpu),
        load_average()
    );
}

fn main() {
    let frames = frames();
    if let Ok(n) = std::env::var("FIBREGRASP_BENCH_FRAMES") {
        let n: usize = n
            .parse()
            .expect("FIBREGRASP_BENCH_FRAMES must be a number of frames");
        let p = AnalysisParams::default();
        std::hint::black_box(analyze(&frames[0], &p));
        let load = load_average();
        print_cpu_times(cpu_times(&frames, &p, n.max(1)), &load);
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c, &frames);
    c.final_summary();
}
