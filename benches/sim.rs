//! Criterion benchmark of the simulated camera's cost per frame on full
//! frames (2452×2056 at 11 µm/px, the ring, the demo's seed): the drifting
//! scene (the default: fibres and trash drawn onto a backdrop made once,
//! noise from a shifted field) against a new scene per frame (`mode =
//! "scenes"`, a whole render). The source runs at 1000 fps, so its
//! schedule never waits and each poll is one frame's work. The drifting
//! scene draws on the calling thread; run with `RAYON_NUM_THREADS=1` for the
//! `scenes` figure on one core too.

use criterion::{criterion_group, criterion_main, Criterion};
use fibregrasp::config::{SimConfig, SimMode};
use fibregrasp::source::sim::SimSource;
use fibregrasp::source::{FrameSource, Next};

fn source(mode: SimMode) -> SimSource {
    SimSource::new(SimConfig {
        mode,
        fps: 1000.0,
        ..SimConfig::default()
    })
}

fn frame(s: &mut SimSource) -> u64 {
    match s.next() {
        Next::Frame(f) => f.seq,
        other => panic!("{other:?}"),
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_full_frame");
    g.sample_size(20);
    let mut drift = source(SimMode::Drift);
    frame(&mut drift); // the first frame builds the scene
    g.bench_function("drift", |b| b.iter(|| frame(&mut drift)));
    let mut scenes = source(SimMode::Scenes);
    g.sample_size(10);
    g.bench_function("scenes", |b| b.iter(|| frame(&mut scenes)));
    // Once per run: the layout, the backdrop and the noise field.
    g.bench_function("drift first frame", |b| {
        b.iter(|| frame(&mut source(SimMode::Drift)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
