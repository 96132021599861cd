//! Criterion benchmark of the analysis on full-size frames (filled in by the analysis work).
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let img = image::GrayImage::new(2452, 2056);
    let p = fibregrasp::params::AnalysisParams::default();
    c.bench_function("analyze_empty_full_frame", |b| {
        b.iter(|| fibregrasp::analysis::analyze(&img, &p))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
