//! Raw pixels of any width and height through the whole analysis.
//!
//! Input layout: width (2 bytes, little-endian, taken modulo 513, so 0..=512),
//! height (likewise), a flags byte choosing the parameters, then pixels. A
//! buffer of the wrong length must be refused by `GrayImage::from_raw`; the
//! pixels are then tiled to the right length and analysed. The flags pick
//! the threshold (fixed or automatic), the polarity, ring detection and the
//! scale: 11 or 22 µm per pixel, so that the paper's lengths (L_min = 1 mm)
//! fit in small images and the deep stages (thinning, pruning, the grasp
//! search) are reached.
#![no_main]

use fibregrasp::analysis::analyze;
use fibregrasp::contract::Status;
use fibregrasp::analysis::params::{AnalysisParams, Polarity, Threshold};
use image::GrayImage;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 5 {
        return;
    }
    let w = u16::from_le_bytes([data[0], data[1]]) as u32 % 513;
    let h = u16::from_le_bytes([data[2], data[3]]) as u32 % 513;
    let flags = data[4];
    let pixels = &data[5..];
    let n = (w * h) as usize;
    let exact = GrayImage::from_raw(w, h, pixels.to_vec());
    assert_eq!(exact.is_some(), pixels.len() >= n);
    let img = if pixels.is_empty() {
        GrayImage::new(w, h)
    } else {
        GrayImage::from_raw(w, h, pixels.iter().copied().cycle().take(n).collect()).unwrap()
    };

    let mut p = AnalysisParams::default();
    p.threshold = if flags & 1 == 0 {
        Threshold::Auto
    } else {
        Threshold::Fixed(20 + (flags >> 4) * 14)
    };
    p.polarity = if flags & 2 == 0 {
        Polarity::Bright
    } else {
        Polarity::Dark
    };
    p.ring = flags & 4 != 0;
    p.um_per_px = if flags & 8 == 0 { 11.0 } else { 22.0 };
    assert!(p.validate().is_ok());

    let r = analyze(&img, &p);
    assert_eq!((r.width, r.height), (w, h));
    for o in &r.objects {
        // A graspable object always says where; nothing else does.
        assert_eq!(o.status == Status::Graspable, o.grasp.is_some(), "{o:?}");
        for q in &o.skeleton_px {
            assert!(q[0] < w && q[1] < h, "skeleton pixel {q:?} outside {w}x{h}");
        }
    }
    serde_json::to_string(&r).expect("the result serialises");
});
