//! Drawing a result over its image, like the paper's Fig. 5f: the grey image
//! as background, the inner border of the ring, every object outlined in the
//! colour of its status (the fibre itself left visible between the lines),
//! the grasp points and the grasp axis, the object ids and a legend, and
//! where asked, the evidence of the objects' reasons (why each has its
//! status).
//!
//! This module knows only the result contract and the image, never the
//! analysis' internals, so the same picture can be drawn from a result read
//! back from JSON. The drawing primitives are written here rather than taken
//! from a crate: they need thick lines and a text face without font files,
//! which the usual drawing crates do not offer, and they are a few lines each.
//!
//! This file holds the entry points ([`draw`], [`draw_window`] for a part
//! of the picture); `style` holds [`OverlayStyle`] and the colours, and
//! `window` the picture's size and [`PictureWindow`]. The drawing is split
//! by topic: `canvas` is the picture (or the window of it) being drawn on
//! (the background image at the picture's scale, lines, discs,
//! rectangles), `font` the bitmap face and the drawing of text, `outline`
//! the objects' outlines and grasp axes, `labels` the objects' labels
//! ([`label`]) and their placing clear of each other, `evidence` the marks
//! of the objects' reasons, and `result` the rest of an analysis' result
//! on the canvas: ring, grasp points and legend.

use image::{GrayImage, RgbImage};

use crate::contract::AnalysisResult;

mod canvas;
mod evidence;
mod font;
mod labels;
mod outline;
mod result;
mod style;
mod window;

use canvas::Canvas;
pub use labels::label;
use outline::Tube;
pub use style::{
    status_colour, Evidence, OverlayStyle, EVIDENCE_COLOUR, GRASP_COLOUR, HIGHLIGHT_COLOUR,
    RING_COLOUR,
};
use window::clamp_scale;
pub use window::{picture_size, PictureWindow};

/// Draws `result` over `image` (which it describes) and returns the picture,
/// `style.scale` times the image's size.
///
/// Coordinates outside the picture are clipped, so a result that does not
/// fit its image draws what it can rather than failing.
///
/// ```
/// use fibregrasp::overlay::{draw, OverlayStyle};
/// # let result = fibregrasp::analysis::analyze(&image::GrayImage::new(8, 8), &Default::default());
/// let img = image::GrayImage::from_pixel(40, 30, image::Luma([90]));
/// let half = OverlayStyle { scale: 0.5, legend: false, ..Default::default() };
/// let picture = draw(&img, &result, &half);
/// assert_eq!(picture.dimensions(), (20, 15));
/// assert_eq!(picture[(10, 10)].0, [90, 90, 90]);
/// ```
pub fn draw(image: &GrayImage, result: &AnalysisResult, style: &OverlayStyle) -> RgbImage {
    draw_window(
        image,
        result,
        style,
        PictureWindow::whole(image.dimensions(), style.scale),
    )
}

/// Draws only `window` of the picture [`draw`] would make: the same pixels
/// as the whole picture cropped to the window (cut to the picture if it
/// reaches outside), for work and memory in proportion to the window, not
/// to the picture. Line widths and text sizes follow from the whole
/// picture's size, as in [`draw`].
///
/// ```
/// use fibregrasp::overlay::{draw, draw_window, OverlayStyle, PictureWindow};
/// # let result = fibregrasp::analysis::analyze(&image::GrayImage::new(8, 8), &Default::default());
/// let img = image::GrayImage::from_pixel(40, 30, image::Luma([90]));
/// let big = OverlayStyle { scale: 4.0, ..Default::default() };
/// let window = PictureWindow::of_crop(img.dimensions(), big.scale, Some([10, 10, 1, 1]));
/// let tiny = draw_window(&img, &result, &big, window);
/// assert_eq!(tiny.dimensions(), (4, 4));
/// let whole = draw(&img, &result, &big);
/// assert_eq!(tiny, image::imageops::crop_imm(&whole, 40, 40, 4, 4).to_image());
/// ```
pub fn draw_window(
    image: &GrayImage,
    result: &AnalysisResult,
    style: &OverlayStyle,
    window: PictureWindow,
) -> RgbImage {
    let scale = clamp_scale(style.scale);
    let full = picture_size(image.dimensions(), scale);
    let window = window.within(full);
    let background = canvas::background(image, full.0, full.1, window);
    let mut pic = Canvas::new(background, window, full, scale);
    let tubes: Vec<Tube> = result
        .objects
        .iter()
        .map(|o| {
            let band = if result::emphasised(style, o) {
                2 * pic.line + 1
            } else {
                pic.line
            };
            Tube::of(&pic, o, result.um_per_px, band)
        })
        .collect();
    let marks = evidence::marks(&pic, result, style, &tubes);
    result::draw_ring(&mut pic, result);
    result::draw_objects(&mut pic, result, style, &tubes);
    evidence::draw(&mut pic, &marks);
    result::draw_grasp_marks(&mut pic, result);
    let keyed = !marks.is_empty();
    if style.labels {
        let legend = style
            .legend
            .then(|| result::legend_box(&pic, result, keyed));
        labels::draw_labels(&mut pic, result, &tubes, legend);
    }
    if style.legend {
        result::draw_legend(&mut pic, result, keyed);
    }
    pic.img
}

#[cfg(test)]
mod tests;
