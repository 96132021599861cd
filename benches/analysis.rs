//! Criterion benchmark of the analysis on full-size frames (2452×2056): a ring
//! of 16 mm inner diameter, ~50 fibres inside it (1–3.6 mm, 2–6 px wide,
//! straight to curly), some crossing, trash specks, and background noise.
//!
//! Reports the whole analysis and the whole-image stages (threshold,
//! labelling, ring) under criterion, then prints the median of every stage
//! as `analyze` itself times it (`timing_ms.stages`), per-blob stages
//! summed over the frame's blobs.

use criterion::{criterion_group, criterion_main, Criterion};
use fibregrasp::analysis::draw::{arc, draw_fibre, draw_ring};
use fibregrasp::analysis::label::{label, Connectivity};
use fibregrasp::analysis::{analyze, ring, threshold};
use fibregrasp::params::AnalysisParams;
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

fn bench(c: &mut Criterion) {
    let p = AnalysisParams::default();
    let frames: Vec<GrayImage> = (0..4).map(|s| frame(s, 50)).collect();
    let r = analyze(&frames[0], &p);
    let mut counts = std::collections::BTreeMap::new();
    for o in &r.objects {
        *counts.entry(o.status.as_str()).or_insert(0) += 1;
    }
    eprintln!("frame 0: {} objects {counts:?}", r.objects.len());

    let mut g = c.benchmark_group("full_frame_50_fibres");
    g.sample_size(30);
    let mut i = 0;
    g.bench_function("analyze", |b| {
        b.iter(|| {
            i += 1;
            analyze(&frames[i % frames.len()], &p)
        })
    });
    g.bench_function("threshold", |b| {
        b.iter(|| threshold::binarize(&frames[0], 60))
    });
    let mask = threshold::binarize(&frames[0], 60);
    g.bench_function("label", |b| b.iter(|| label(&mask, Connectivity::Eight)));
    let lab = label(&mask, Connectivity::Eight);
    let px = p.to_pixels();
    g.bench_function("ring", |b| {
        b.iter(|| ring::find_region(&lab, true, px.ring_min_diameter, px.border_margin))
    });
    g.finish();

    // Median per stage as analyze() reports it.
    let mut per: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    let mut totals = Vec::new();
    for k in 0..40 {
        let r = analyze(&frames[k % frames.len()], &p);
        totals.push(r.timing_ms.total);
        for (s, v) in r.timing_ms.stages {
            per.entry(s).or_default().push(v);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    eprintln!("median per stage over 40 analyses (ms):");
    for (s, v) in per.iter_mut() {
        eprintln!("  {s:<12} {:8.3}", median(v));
    }
    eprintln!("  {:<12} {:8.3}", "total", median(&mut totals));
}

criterion_group!(benches, bench);
criterion_main!(benches);
