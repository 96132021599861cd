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
//! of the picture, [`PictureWindow`], [`OverlayStyle`], [`label`]) and the
//! colours; the drawing is split by topic: `canvas` is the picture (or the
//! window of it) being drawn on (the background image at the picture's
//! scale, lines, discs, rectangles), `font` the bitmap face and the drawing
//! of text, `outline` the objects' outlines and grasp axes, `labels` the
//! placing of labels clear of each other, `evidence` the marks of the
//! objects' reasons, and `result` the rest of an analysis' result on the
//! canvas: ring, grasp points and legend.

use image::{GrayImage, Rgb, RgbImage};

use crate::contract::{AnalysisResult, FibreObject, Status};

mod canvas;
mod evidence;
mod font;
mod labels;
mod outline;
mod result;

use canvas::Canvas;
pub use evidence::Evidence;
use outline::Tube;

/// How to draw an overlay.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayStyle {
    /// Size of the picture relative to the image, e.g. `0.5` for the live
    /// view's half-size pictures. Clamped to `1/64..=4`.
    pub scale: f64,
    /// An object (by `id`) to emphasise, e.g. the one the bench is about to
    /// grasp: outlined wider, with a frame round it.
    pub highlight: Option<u32>,
    /// The same by `track_id`, which, unlike `id`, names the same fibre in
    /// every frame: what a viewer following one fibre asks for.
    pub highlight_track: Option<u64>,
    /// Draw the key of colours (status names and counts), top left.
    pub legend: bool,
    /// Draw each object's label next to it: `T` and its `track_id` when the
    /// result was tracked (the name that stays with the fibre), else its id;
    /// labels never cover each other nor the legend (one moved far from its
    /// object is joined to it by a line).
    pub labels: bool,
    /// Whose reason's evidence to draw (`reason.where_px`: rings round
    /// branch points, the failing stretch thickened, a line to the nearest
    /// neighbour): by default the highlighted object's, so that a fibre
    /// picked on the page or in a snapshot shows why it has its status.
    pub evidence: Evidence,
}

impl Default for OverlayStyle {
    fn default() -> Self {
        OverlayStyle {
            scale: 1.0,
            highlight: None,
            highlight_track: None,
            legend: true,
            labels: true,
            evidence: Evidence::default(),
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
/// The colour of the evidence of the objects' reasons (a hue no status has).
pub const EVIDENCE_COLOUR: Rgb<u8> = Rgb([210, 160, 255]);
/// Outline of the grasp marks and background of text, for contrast.
const SHADOW: Rgb<u8> = Rgb([0, 0, 0]);

/// A rectangle of a picture, in the picture's pixels: the part of it drawn.
///
/// [`PictureWindow::of_crop`] defines the window of a crop of the image once, for
/// whoever draws it and whoever checks it: the crop's corners scaled and
/// rounded, kept within the picture, at least one pixel each way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PictureWindow {
    /// Left edge (px from the picture's left).
    pub x: u32,
    /// Top edge (px from the picture's top).
    pub y: u32,
    /// Width (px), at least 1.
    pub width: u32,
    /// Height (px), at least 1.
    pub height: u32,
}

impl PictureWindow {
    /// The whole picture of an image of `image` (width, height) at `scale`.
    pub fn whole(image: (u32, u32), scale: f64) -> PictureWindow {
        let (width, height) = picture_size(image, scale);
        PictureWindow {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    /// The picture's pixels of the image's region `crop` `[x, y, w, h]` (in
    /// image pixels; the whole image when `None`), at `scale`.
    ///
    /// ```
    /// use fibregrasp::overlay::PictureWindow;
    /// let w = PictureWindow::of_crop((400, 300), 0.5, Some([101, 50, 3, 1]));
    /// assert_eq!((w.x, w.y, w.width, w.height), (51, 25, 1, 1));
    /// assert_eq!(PictureWindow::of_crop((400, 300), 4.0, None), PictureWindow::whole((400, 300), 4.0));
    /// ```
    pub fn of_crop(image: (u32, u32), scale: f64, crop: Option<[u32; 4]>) -> PictureWindow {
        let scale = clamp_scale(scale);
        let whole = PictureWindow::whole(image, scale);
        let Some([cx, cy, cw, ch]) = crop else {
            return whole;
        };
        let to_pic = |v: u32| (f64::from(v) * scale).round() as u32;
        let x = to_pic(cx).min(whole.width - 1);
        let y = to_pic(cy).min(whole.height - 1);
        let right = to_pic(cx.saturating_add(cw)).min(whole.width);
        let bottom = to_pic(cy.saturating_add(ch)).min(whole.height);
        PictureWindow {
            x,
            y,
            width: right.saturating_sub(x).max(1),
            height: bottom.saturating_sub(y).max(1),
        }
    }

    /// Pixels in the window.
    pub fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// This window, cut to a picture of `size`; at least one pixel.
    fn within(self, size: (u32, u32)) -> PictureWindow {
        let x = self.x.min(size.0 - 1);
        let y = self.y.min(size.1 - 1);
        PictureWindow {
            x,
            y,
            width: self.width.min(size.0 - x).max(1),
            height: self.height.min(size.1 - y).max(1),
        }
    }
}

/// The scale as the overlay draws it: within `1/64..=4`, 1 when not a number.
fn clamp_scale(scale: f64) -> f64 {
    if scale.is_finite() {
        scale.clamp(1.0 / 64.0, 4.0)
    } else {
        1.0
    }
}

/// The size of the picture of an image of `image` (width, height) at
/// `scale` (clamped as [`draw`] clamps it): each side scaled and rounded, at
/// least one pixel.
pub fn picture_size(image: (u32, u32), scale: f64) -> (u32, u32) {
    let scale = clamp_scale(scale);
    (
        canvas::scaled_len(image.0, scale),
        canvas::scaled_len(image.1, scale),
    )
}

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
