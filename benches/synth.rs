//! Criterion benchmark of the scene renderer on full frames (2452×2056 at
//! 11 µm/px, the ring, 30 fibres plus fines and trash): the random layout,
//! the ground truth with the oracle, and the whole `render` (layout,
//! rasterising with blur and noise, truth).

use criterion::{criterion_group, criterion_main, Criterion};
use fibregrasp::synth::{generate, render, render_layout, SceneSpec};

fn spec() -> SceneSpec {
    SceneSpec {
        fibres_min: 30,
        fibres_max: 30,
        ..SceneSpec::default()
    }
}

fn bench(c: &mut Criterion) {
    let spec = spec();
    let mut g = c.benchmark_group("synth_full_frame");
    g.sample_size(10);
    g.bench_function("layout", |b| b.iter(|| generate(&spec, 7)));
    let layout = generate(&spec, 7);
    g.bench_function("render_layout (raster + truth)", |b| {
        b.iter(|| render_layout(&spec, &layout, 7, 7))
    });
    g.bench_function("render", |b| b.iter(|| render(&spec, 7)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
