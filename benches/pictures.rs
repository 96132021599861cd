//! Criterion benchmark of a picture of a full frame (2452×2056, its
//! analysis' overlay): a one-pixel crop enlarged 4 times, drawn as the
//! window it is (`pictures::make`) and, for comparison, as the whole picture
//! at 4x cropped afterwards (what it cost before the overlay drew windows);
//! and the live view's half-size picture of the whole frame. And the cost
//! of the reasons' evidence: the overlay of the whole frame at full size
//! (what `analyze --overlay` draws) without it and with every object's
//! (`--explain`), and the page's picture with one object highlighted.
//!
//! `cargo bench --bench pictures`.

use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use fibregrasp::hub::{FrameInfo, Published};
use fibregrasp::overlay::{self, Evidence, OverlayStyle, PictureWindow};
use fibregrasp::pictures::{make, PictureRequest};
use fibregrasp::synth::{render, SceneSpec};

fn bench(c: &mut Criterion) {
    let spec = SceneSpec::default();
    let image = render(&spec, 7).image;
    let result = fibregrasp::analysis::analyze(&image, &spec.oracle_params());
    let published = Published::new(
        result,
        FrameInfo {
            seq: 1,
            captured_unix_ms: 0.0,
            published_unix_ms: 0.0,
            analysis_ms: 0.0,
            latency_ms: 0.0,
        },
    );
    let crop = [spec.width / 2, spec.height / 2, 1, 1];
    let one_pixel = PictureRequest {
        scale: Some(4.0),
        crop: Some(crop),
        ..Default::default()
    };
    let mut g = c.benchmark_group("picture_full_frame");
    g.sample_size(10);
    g.bench_function("scale 4, crop 1x1: the window", |b| {
        b.iter(|| make(&published, &image, one_pixel.clone()).unwrap())
    });
    let style = OverlayStyle {
        scale: 4.0,
        ..OverlayStyle::default()
    };
    let result = Arc::clone(&published.result);
    g.bench_function("scale 4, crop 1x1: the whole picture, cropped", |b| {
        b.iter(|| {
            let w = PictureWindow::of_crop(image.dimensions(), 4.0, Some(crop));
            let whole = overlay::draw(&image, &result, &style);
            image::imageops::crop_imm(&whole, w.x, w.y, w.width, w.height).to_image()
        })
    });
    let half = PictureRequest {
        scale: Some(0.5),
        ..Default::default()
    };
    g.bench_function("scale 0.5, whole frame", |b| {
        b.iter(|| make(&published, &image, half.clone()).unwrap())
    });
    // The object with the most evidence to draw, highlighted on the page.
    let marked = result
        .objects
        .iter()
        .max_by_key(|o| o.reason.as_ref().map_or(0, |r| r.where_px.len()))
        .map(|o| o.id);
    let lit = PictureRequest {
        highlight: marked,
        ..half.clone()
    };
    g.bench_function(
        "scale 0.5, whole frame, one highlighted with evidence",
        |b| b.iter(|| make(&published, &image, lit.clone()).unwrap()),
    );
    for (name, evidence) in [
        ("scale 1, whole frame drawn, no evidence", Evidence::Off),
        (
            "scale 1, whole frame drawn, every object's evidence",
            Evidence::Every,
        ),
    ] {
        let style = OverlayStyle {
            evidence,
            ..OverlayStyle::default()
        };
        g.bench_function(name, |b| b.iter(|| overlay::draw(&image, &result, &style)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
