//! The drawing and encoding of one picture (blocking): the overlay, or the
//! raw frame, of only the window asked for, as PNG.

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{GrayImage, ImageEncoder};

use super::picture::Picture;
use super::request::{PictureError, PictureRequest};
use crate::hub::Published;
use crate::overlay::{self, OverlayStyle};

/// Draws and encodes one picture (blocking): checks the request against the
/// frame first, then draws only the pixels asked for, so that the work and
/// memory follow the picture's size, not the scaled frame's.
pub fn make(
    published: &Published,
    image: &GrayImage,
    request: PictureRequest,
) -> Result<Picture, PictureError> {
    let window = request.validate_for(image.width(), image.height(), &published.result)?;
    let (w, h) = (window.width, window.height);
    let mut png = Vec::new();
    // The fast setting: a picture is looked at once and thrown away, so
    // encoding time matters more than bytes on a loopback or LAN link
    // (figures in docs/performance.md, `cargo bench --bench pictures`).
    let encoder =
        PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Adaptive);
    let encoded = if request.raw {
        let [cx, cy, cw, ch] = request
            .crop
            .unwrap_or([0, 0, image.width(), image.height()]);
        let region = image::imageops::crop_imm(image, cx, cy, cw, ch).to_image();
        let grey = resized(&region, w, h);
        encoder.write_image(grey.as_raw(), w, h, image::ExtendedColorType::L8)
    } else {
        let style = OverlayStyle {
            scale: request.scale(),
            highlight: request.highlight,
            highlight_track: request.highlight_track,
            ..OverlayStyle::default()
        };
        let pic = overlay::draw_window(image, &published.result, &style, window);
        encoder.write_image(
            pic.as_raw(),
            pic.width(),
            pic.height(),
            image::ExtendedColorType::Rgb8,
        )
    };
    encoded.map_err(|e| PictureError::Render(e.to_string()))?;
    let (width, height) = png_size(&png).unwrap_or((w, h));
    Ok(Picture {
        seq: published.seq,
        captured_unix_ms: published.frame.captured_unix_ms,
        width,
        height,
        request,
        png,
    })
}

/// The grey image at `w`x`h`: box-averaged when smaller, like the overlay's background.
fn resized(img: &GrayImage, w: u32, h: u32) -> GrayImage {
    if (w, h) == img.dimensions() {
        img.clone()
    } else if w <= img.width() && h <= img.height() {
        image::imageops::thumbnail(img, w, h)
    } else {
        image::imageops::resize(img, w, h, image::imageops::FilterType::Nearest)
    }
}

/// Width and height from a PNG's header.
fn png_size(png: &[u8]) -> Option<(u32, u32)> {
    let ihdr = png.get(16..24)?;
    Some((
        u32::from_be_bytes(ihdr[0..4].try_into().ok()?),
        u32::from_be_bytes(ihdr[4..8].try_into().ok()?),
    ))
}
