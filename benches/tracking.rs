//! Criterion benchmark of the tracker: one frame of 55 fibres (the most a
//! frame of the well holds), drifting; turned 30° without announcement (the
//! worst case: the motion is searched); and turned with announcement.
//! Target: ≤ 1 ms per frame.
//!
//! After criterion's wall-clock figures, the same three cases are timed by
//! the thread's CPU clock, frame by frame, and their medians printed: on a
//! shared machine wall time includes the time other processes held the
//! core, CPU time does not.

use criterion::{criterion_group, BatchSize, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use fibregrasp::contract::{AnalysisResult, FibreObject, Ring, Status, Timing, SCHEMA};
use fibregrasp::track::{Rigid, StageMove, Tracker, TrackingParams};

const CENTER: [f64; 2] = [1226.0, 1028.0];

/// 55 gently curved fibres of 1–4 mm (11 µm/px) inside the ring, apart.
fn centrelines(seed: u64) -> Vec<Vec<[f64; 2]>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    while out.len() < 55 {
        let len = rng.gen_range(91.0..364.0);
        let bend: f64 = rng.gen_range(-0.8..0.8);
        let mut dir: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let r = (680.0 - len / 2.0) * rng.gen_range(0.0f64..1.0).sqrt();
        let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let mut p = [CENTER[0] + r * a.cos(), CENTER[1] + r * a.sin()];
        let mut pts = Vec::new();
        for _ in 0..(len / 2.0) as usize {
            pts.push(p);
            dir += bend * 2.0 / len;
            p = [p[0] + 2.0 * dir.cos(), p[1] + 2.0 * dir.sin()];
        }
        let clear = out.iter().all(|f| {
            f.iter().step_by(4).all(|q| {
                pts.iter()
                    .step_by(4)
                    .all(|p| (p[0] - q[0]).hypot(p[1] - q[1]) > 24.0)
            })
        });
        let inside = pts
            .iter()
            .all(|p| (p[0] - CENTER[0]).hypot(p[1] - CENTER[1]) < 700.0);
        if clear && inside {
            out.push(pts);
        }
    }
    out
}

fn frame(fibres: &[Vec<[f64; 2]>], m: &Rigid) -> AnalysisResult {
    let objects = fibres
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut px: Vec<[u32; 2]> = Vec::new();
            for w in f.windows(2) {
                let (a, b) = (m.apply(w[0]), m.apply(w[1]));
                for k in 0..8 {
                    let t = k as f64 / 8.0;
                    let p = [
                        (a[0] + t * (b[0] - a[0])).round() as u32,
                        (a[1] + t * (b[1] - a[1])).round() as u32,
                    ];
                    if px.last() != Some(&p) {
                        px.push(p);
                    }
                }
            }
            let status = [Status::Graspable, Status::NoGraspPoints, Status::TooClose][i % 3];
            let area = 3 * px.len() as u32;
            FibreObject::new(i as u32, status, [0, 0, 0, 0], area, px)
        })
        .collect();
    AnalysisResult {
        schema: SCHEMA.to_string(),
        width: 2452,
        height: 2056,
        um_per_px: 11.0,
        params: serde_json::Value::Null,
        ring: Some(Ring {
            center_px: CENTER,
            inner_radius_px: 727.0,
        }),
        objects,
        timing_ms: Timing::default(),
        width_reference: None,
    }
}

/// The three cases' frames: drifting, turned back and forth, and the
/// announced moves for the last.
struct Cases {
    drifting: Vec<AnalysisResult>,
    turned: [AnalysisResult; 2],
}

/// The announced move that brings frame `k - 1` of the turning case to frame `k`.
fn announced(k: usize) -> StageMove {
    StageMove {
        rotation_deg: if k % 2 == 1 { 30.0 } else { -30.0 },
        center_px: Some(CENTER),
        translation_px: [0.0, 0.0],
    }
}

fn cases() -> Cases {
    let fibres = centrelines(7);
    // Drift: a small back-and-forth shift, so the cycle of frames is smooth.
    let drifting: Vec<AnalysisResult> = (0..16)
        .map(|k| {
            let a = k as f64 / 16.0 * std::f64::consts::TAU;
            frame(
                &fibres,
                &Rigid {
                    angle_rad: 0.002 * a.sin(),
                    translation: [3.0 * a.sin(), 3.0 * a.cos()],
                },
            )
        })
        .collect();
    let turn = Rigid::about(30f64.to_radians(), CENTER, [0.0, 0.0]);
    let turned = [frame(&fibres, &Rigid::IDENTITY), frame(&fibres, &turn)];
    Cases { drifting, turned }
}

fn bench(c: &mut Criterion) {
    let Cases { drifting, turned } = cases();

    let mut group = c.benchmark_group("tracking_55_fibres");
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
    tracker.update(&mut drifting[0].clone(), None).unwrap();
    let mut k = 0;
    group.bench_function("drifting", |b| {
        b.iter_batched_ref(
            || {
                k += 1;
                drifting[k % drifting.len()].clone()
            },
            |r| tracker.update(r, None).unwrap(),
            BatchSize::SmallInput,
        )
    });

    // Every frame turns 30° back or forth, unannounced: the motion is searched.
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
    tracker.update(&mut turned[0].clone(), None).unwrap();
    let mut k = 0;
    group.bench_function("unannounced_30deg_turn", |b| {
        b.iter_batched_ref(
            || {
                k += 1;
                turned[k % 2].clone()
            },
            |r| {
                let s = tracker.update(r, None).unwrap();
                assert_eq!(s.started, 0, "ids lost across the turn");
                s
            },
            BatchSize::SmallInput,
        )
    });

    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
    tracker.update(&mut turned[0].clone(), None).unwrap();
    let mut k = 0;
    group.bench_function("announced_30deg_turn", |b| {
        b.iter_batched_ref(
            || {
                k += 1;
                (turned[k % 2].clone(), announced(k))
            },
            |(r, m)| tracker.update(r, Some(m)).unwrap(),
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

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

/// Median thread CPU time per frame of each case over `frames` frames.
fn cpu_time_medians(frames: usize) {
    let Cases { drifting, turned } = cases();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() * 99 / 100])
    };
    let run = |name: &str, next: &mut dyn FnMut(usize) -> (AnalysisResult, Option<StageMove>)| {
        let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
        tracker.update(&mut next(0).0, None).unwrap();
        let mut times = Vec::with_capacity(frames);
        for k in 1..=frames {
            let (mut r, m) = next(k);
            let t0 = thread_cpu_ms();
            let s = tracker.update(&mut r, m.as_ref()).unwrap();
            times.push(thread_cpu_ms() - t0);
            assert_eq!(s.started, 0, "{name}: ids lost");
        }
        let (p50, p99) = median(times);
        println!("tracking_55_fibres/{name:<24} thread CPU time per frame: median {p50:.3} ms, p99 {p99:.3} ms ({frames} frames)");
    };
    run("drifting", &mut |k| {
        (drifting[k % drifting.len()].clone(), None)
    });
    run("unannounced_30deg_turn", &mut |k| {
        (turned[k % 2].clone(), None)
    });
    run("announced_30deg_turn", &mut |k| {
        (turned[k % 2].clone(), (k > 0).then(|| announced(k)))
    });
}

criterion_group!(benches, bench);

fn main() {
    benches();
    // Under `cargo test` (no `--bench`, as criterion tells its test mode)
    // a few frames only check that it works.
    let smoke = !std::env::args().any(|a| a == "--bench");
    cpu_time_medians(if smoke { 3 } else { 500 });
    Criterion::default().configure_from_args().final_summary();
}
