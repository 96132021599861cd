//! An image file of any content and any announced size: decoded within the
//! default limits into 8-bit grey or refused with a named error, and every
//! decoded image analysed; never a panic, a hang or an allocation beyond the
//! limits (libFuzzer's `-rss_limit_mb` catches the latter).
#![no_main]

use fibregrasp::analysis::analyze;
use fibregrasp::imageio::{decode_gray, ImageLimits};
use fibregrasp::analysis::params::AnalysisParams;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = ImageLimits::default();
    match decode_gray(data, &limits) {
        Ok(img) => {
            assert!(img.width() >= 1 && img.width() <= limits.max_width);
            assert!(img.height() >= 1 && img.height() <= limits.max_height);
            let r = analyze(&img, &AnalysisParams::default());
            assert_eq!((r.width, r.height), (img.width(), img.height()));
        }
        Err(e) => {
            assert!(e.to_string().starts_with("image data: "), "{e}");
        }
    }
});
