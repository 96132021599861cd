//! Drawing a result over its image, like the paper's Fig. 5f: the grey image
//! as background, the inner border of the ring, every object's skeleton
//! coloured by its status, the grasp points and the grasp axis, the object ids
//! and a legend.
//!
//! This module knows only the result contract and the image, never the
//! analysis' internals, so the same picture can be drawn from a result read
//! back from JSON. The drawing primitives are written here rather than taken
//! from a crate: they need thick lines and a text face without font files,
//! which the usual drawing crates do not offer, and they are a few lines each.
//!
//! This file holds the entry points ([`draw`], [`OverlayStyle`], [`label`])
//! and the colours; the drawing is split by topic: `canvas` is the picture
//! being drawn on (the background image at the picture's scale, lines,
//! discs, rectangles), `font` the bitmap face and the drawing of text, and
//! `result` the drawing of an analysis' result on the canvas: ring, axes,
//! skeletons, grasp points, labels and legend.

use image::{GrayImage, Rgb, RgbImage};

use crate::contract::{AnalysisResult, FibreObject, Status};

mod canvas;
mod font;
mod result;

use canvas::Canvas;

/// How to draw an overlay.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayStyle {
    /// Size of the picture relative to the image, e.g. `0.5` for the live
    /// view's half-size pictures. Clamped to `1/64..=4`.
    pub scale: f64,
    /// An object (by `id`) to emphasise, e.g. the one the bench is about to
    /// grasp: drawn thicker, with a frame round it.
    pub highlight: Option<u32>,
    /// The same by `track_id`, which, unlike `id`, names the same fibre in
    /// every frame: what a viewer following one fibre asks for.
    pub highlight_track: Option<u64>,
    /// Draw the key of colours (status names and counts), top left.
    pub legend: bool,
    /// Draw each object's label next to it: `T` and its `track_id` when the
    /// result was tracked (the name that stays with the fibre), else its id.
    pub labels: bool,
}

impl Default for OverlayStyle {
    fn default() -> Self {
        OverlayStyle {
            scale: 1.0,
            highlight: None,
            highlight_track: None,
            legend: true,
            labels: true,
        }
    }
}

/// The colour of an object's skeleton with this status.
pub fn status_colour(status: Status) -> Rgb<u8> {
    match status {
        Status::Graspable => Rgb([0, 230, 0]),
        Status::NoGraspPoints => Rgb([255, 230, 0]),
        Status::TooShort => Rgb([255, 140, 0]),
        Status::TooClose => Rgb([255, 0, 255]),
        Status::Overlapping => Rgb([255, 40, 40]),
        Status::TooLong => Rgb([70, 130, 255]),
    }
}

/// The colour of the ring's inner border.
pub const RING_COLOUR: Rgb<u8> = Rgb([0, 210, 255]);
/// The colour of the grasp points and the grasp axis.
pub const GRASP_COLOUR: Rgb<u8> = Rgb([255, 255, 255]);
/// The colour of the frame round the highlighted object.
pub const HIGHLIGHT_COLOUR: Rgb<u8> = Rgb([255, 255, 255]);
/// Outline of the grasp marks and background of text, for contrast.
const SHADOW: Rgb<u8> = Rgb([0, 0, 0]);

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
    let scale = if style.scale.is_finite() {
        style.scale.clamp(1.0 / 64.0, 4.0)
    } else {
        1.0
    };
    let (w, h) = (
        canvas::scaled_len(image.width(), scale),
        canvas::scaled_len(image.height(), scale),
    );
    let mut pic = Canvas::new(canvas::background(image, w, h), scale);
    result::draw_ring(&mut pic, result);
    // Axes under the skeletons (for a straight fibre they coincide), marks on top.
    result::draw_axes(&mut pic, result);
    result::draw_objects(&mut pic, result, style);
    result::draw_grasp_marks(&mut pic, result);
    if style.labels {
        result::draw_labels(&mut pic, result);
    }
    if style.legend {
        result::draw_legend(&mut pic, result);
    }
    pic.img
}

/// An object's label: `T7` for track 7, else its per-frame id.
///
/// ```
/// # let mut o: fibregrasp::contract::FibreObject = serde_json::from_str(
/// #     r#"{"id":3,"status":"graspable","bbox_px":[0,0,1,1],"area_px":2,"skeleton_px":[]}"#).unwrap();
/// assert_eq!(fibregrasp::overlay::label(&o), "3");
/// o.track_id = Some(17);
/// assert_eq!(fibregrasp::overlay::label(&o), "T17");
/// ```
pub fn label(obj: &FibreObject) -> String {
    match obj.track_id {
        Some(t) => format!("T{t}"),
        None => obj.id.to_string(),
    }
}

#[cfg(test)]
mod tests;
