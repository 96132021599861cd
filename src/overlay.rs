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

use image::{GrayImage, Rgb, RgbImage};

use crate::contract::{AnalysisResult, FibreObject, Status};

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
        scaled_len(image.width(), scale),
        scaled_len(image.height(), scale),
    );
    let mut pic = Canvas::new(background(image, w, h), scale);

    if let Some(ring) = &result.ring {
        let (cx, cy) = pic.map(ring.center_px[0], ring.center_px[1]);
        pic.circle(cx, cy, ring.inner_radius_px * scale, pic.line, RING_COLOUR);
    }
    // Axes under the skeletons (for a straight fibre they coincide), marks on top.
    for obj in &result.objects {
        if let Some(g) = &obj.grasp {
            let [b, e] = g.points_px;
            let (p, q) = (pic.map(b[0], b[1]), pic.map(e[0], e[1]));
            pic.line(p, q, pic.line, GRASP_COLOUR);
        }
    }
    for obj in &result.objects {
        let emphasised = style.highlight == Some(obj.id)
            || (style.highlight_track.is_some() && style.highlight_track == obj.track_id);
        let width = if emphasised {
            2 * pic.line + 1
        } else {
            pic.line
        };
        draw_skeleton(&mut pic, obj, width);
        if emphasised {
            let [x0, y0, x1, y1] = obj.bbox_px.map(f64::from);
            let (a, b) = (pic.map(x0, y0), pic.map(x1, y1));
            let pad = (3 * pic.line) as f64;
            pic.rect(
                a.0 - pad,
                a.1 - pad,
                b.0 + pad,
                b.1 + pad,
                pic.line,
                HIGHLIGHT_COLOUR,
            );
        }
    }
    for obj in &result.objects {
        if let Some(g) = &obj.grasp {
            let r = (2 * pic.line + 1) as f64;
            for pt in g.points_px {
                let (x, y) = pic.map(pt[0], pt[1]);
                pic.disc(x, y, r + 1.0, SHADOW);
                pic.disc(x, y, r, GRASP_COLOUR);
            }
        }
    }
    if style.labels {
        for obj in &result.objects {
            // Centred above the skeleton's top-most pixel: nothing of the
            // object lies above it, so the label covers none of it.
            let top = obj
                .skeleton_px
                .iter()
                .min_by_key(|p| (p[1], p[0]))
                .copied()
                .unwrap_or([obj.bbox_px[0], obj.bbox_px[1]]);
            let (x, y) = pic.map(f64::from(top[0]), f64::from(top[1]));
            let text = label(obj);
            let th = pic.text_height() as f64;
            let gap = (2 * pic.dot + pic.line) as f64;
            let (tx, ty) = (x - pic.text_width(&text) as f64 / 2.0, y - th - gap);
            let colour = status_colour(obj.status);
            pic.text(tx.max(0.0) as i64, ty.max(0.0) as i64, &text, colour);
        }
    }
    if style.legend {
        draw_legend(&mut pic, result);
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

fn scaled_len(len: u32, scale: f64) -> u32 {
    ((f64::from(len) * scale).round() as u32).max(1)
}

/// The grey image as an RGB picture of `w`x`h`: box-averaged when smaller,
/// pixel-replicated when larger.
fn background(image: &GrayImage, w: u32, h: u32) -> RgbImage {
    let grey = if (w, h) == image.dimensions() {
        std::borrow::Cow::Borrowed(image)
    } else if w <= image.width() && h <= image.height() {
        std::borrow::Cow::Owned(box_shrink(image, w, h))
    } else {
        std::borrow::Cow::Owned(image::imageops::resize(
            image,
            w,
            h,
            image::imageops::FilterType::Nearest,
        ))
    };
    let rgb = grey.as_raw().iter().flat_map(|&v| [v, v, v]).collect();
    RgbImage::from_raw(w, h, rgb).expect("three bytes per pixel")
}

/// Shrinks by averaging each output pixel's box of input pixels. Written
/// here because `image`'s resampling filters are several times slower than
/// this at the live view's half size, and a box is all a preview needs.
fn box_shrink(image: &GrayImage, w: u32, h: u32) -> GrayImage {
    let (iw, ih) = (image.width() as usize, image.height() as usize);
    let (w, h) = (w as usize, h as usize);
    // Input range [edge(o), edge(o + 1)) of output pixel o; never empty.
    let edges = |n_in: usize, n_out: usize| -> Vec<usize> {
        (0..=n_out).map(|o| o * n_in / n_out).collect()
    };
    let (xe, ye) = (edges(iw, w), edges(ih, h));
    let src = image.as_raw();
    let mut out = Vec::with_capacity(w * h);
    let mut col_sums = vec![0u32; iw];
    for oy in 0..h {
        col_sums.iter_mut().for_each(|c| *c = 0);
        for row in src[ye[oy] * iw..ye[oy + 1] * iw].chunks_exact(iw) {
            for (c, &v) in col_sums.iter_mut().zip(row) {
                *c += u32::from(v);
            }
        }
        let rows = (ye[oy + 1] - ye[oy]) as u32;
        for ox in 0..w {
            let (x0, x1) = (xe[ox], xe[ox + 1]);
            let n = rows * (x1 - x0) as u32;
            let sum: u32 = col_sums[x0..x1].iter().sum();
            out.push(((sum + n / 2) / n) as u8);
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out).expect("w x h bytes")
}

fn draw_skeleton(pic: &mut Canvas, obj: &FibreObject, width: u32) {
    let colour = status_colour(obj.status);
    let mut prev: Option<(f64, f64)> = None;
    for &[x, y] in &obj.skeleton_px {
        let p = pic.map(f64::from(x), f64::from(y));
        match prev {
            // Consecutive pixels of an ordered skeleton are neighbours: join
            // them so that a scaled-up picture shows no gaps.
            Some(q)
                if (p.0 - q.0).abs() <= 1.5 * pic.scale + 0.5
                    && (p.1 - q.1).abs() <= 1.5 * pic.scale + 0.5 =>
            {
                pic.line(q, p, width, colour)
            }
            _ => pic.square(p.0, p.1, width, colour),
        }
        prev = Some(p);
    }
}

fn draw_legend(pic: &mut Canvas, result: &AnalysisResult) {
    let mut rows: Vec<(String, Rgb<u8>)> = Status::ALL
        .iter()
        .rev()
        .map(|&s| {
            let n = result.objects.iter().filter(|o| o.status == s).count();
            (format!("{} {n}", s.as_str()), status_colour(s))
        })
        .collect();
    rows.push(("grasp points".to_string(), GRASP_COLOUR));
    rows.push((
        if result.ring.is_some() {
            "ring".to_string()
        } else {
            "no ring".to_string()
        },
        RING_COLOUR,
    ));
    let u = pic.dot as i64;
    let row_h = pic.text_height() as i64 + 2 * u;
    let swatch = pic.text_height() as i64;
    let text_w = rows
        .iter()
        .map(|(t, _)| pic.text_width(t))
        .max()
        .unwrap_or(0) as i64;
    let (x0, y0) = (2 * u, 2 * u);
    let box_w = swatch + 2 * u + text_w + 4 * u;
    let box_h = row_h * rows.len() as i64 + 2 * u;
    pic.fill_rect(x0, y0, x0 + box_w, y0 + box_h, SHADOW);
    for (i, (text, colour)) in rows.iter().enumerate() {
        let y = y0 + 2 * u + i as i64 * row_h;
        pic.fill_rect(
            x0 + 2 * u,
            y,
            x0 + 2 * u + swatch - 1,
            y + swatch - 1,
            *colour,
        );
        pic.text(x0 + 3 * u + swatch, y, text, *colour);
    }
}

/// The nearest whole pixel coordinate, or `None` for a value no picture
/// could hold (not finite, or absurdly far away), so that drawing never
/// overflows.
fn whole(v: f64) -> Option<i64> {
    (v.is_finite() && v.abs() < 1e7).then(|| v.round() as i64)
}

/// A picture being drawn on, with the sizes that follow from its size.
struct Canvas {
    img: RgbImage,
    /// Image pixels to picture pixels.
    scale: f64,
    /// Width of lines (px): thin enough to leave the fibre visible beside the
    /// skeleton at full size, at least one pixel when scaled down.
    line: u32,
    /// Size of one dot of the bitmap font (px), so that text stays legible
    /// when the picture is viewed shrunk to a screen.
    dot: u32,
}

impl Canvas {
    fn new(img: RgbImage, scale: f64) -> Self {
        let short = img.width().min(img.height());
        Canvas {
            img,
            scale,
            line: (short / 512).max(1),
            dot: (short / 500).max(1),
        }
    }

    /// Image coordinates (pixel centres on whole numbers) to picture coordinates.
    fn map(&self, x: f64, y: f64) -> (f64, f64) {
        ((x + 0.5) * self.scale - 0.5, (y + 0.5) * self.scale - 0.5)
    }

    fn put(&mut self, x: i64, y: i64, c: Rgb<u8>) {
        if x >= 0 && y >= 0 && x < i64::from(self.img.width()) && y < i64::from(self.img.height()) {
            self.img.put_pixel(x as u32, y as u32, c);
        }
    }

    fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
        let (w, h) = (i64::from(self.img.width()), i64::from(self.img.height()));
        for y in y0.max(0)..=y1.min(h - 1) {
            for x in x0.max(0)..=x1.min(w - 1) {
                self.img.put_pixel(x as u32, y as u32, c);
            }
        }
    }

    /// A `size`x`size` square centred on (x, y).
    fn square(&mut self, x: f64, y: f64, size: u32, c: Rgb<u8>) {
        let (Some(cx), Some(cy)) = (whole(x), whole(y)) else {
            return;
        };
        let lo = -((size as i64 - 1) / 2);
        let hi = size as i64 / 2;
        self.fill_rect(cx + lo, cy + lo, cx + hi, cy + hi, c);
    }

    fn disc(&mut self, x: f64, y: f64, r: f64, c: Rgb<u8>) {
        let (Some(cx), Some(cy), Some(ri)) = (whole(x), whole(y), whole(r.ceil())) else {
            return;
        };
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let (px, py) = ((cx + dx) as f64, (cy + dy) as f64);
                if (px - x).powi(2) + (py - y).powi(2) <= r * r + 0.25 {
                    self.put(cx + dx, cy + dy, c);
                }
            }
        }
    }

    /// A line `width` pixels wide, stamped in half-pixel steps.
    fn line(&mut self, p: (f64, f64), q: (f64, f64), width: u32, c: Rgb<u8>) {
        let len = ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt();
        if !len.is_finite() || len > 1e6 {
            return;
        }
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            self.square(p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1), width, c);
        }
    }

    fn circle(&mut self, cx: f64, cy: f64, r: f64, width: u32, c: Rgb<u8>) {
        if !(r.is_finite() && r > 0.0 && r < 1e6) {
            return;
        }
        let steps = (std::f64::consts::TAU * r * 2.0).ceil().max(8.0) as usize;
        for i in 0..steps {
            let a = i as f64 / steps as f64 * std::f64::consts::TAU;
            self.square(cx + r * a.cos(), cy + r * a.sin(), width, c);
        }
    }

    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: u32, c: Rgb<u8>) {
        for (p, q) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            self.line(p, q, width, c);
        }
    }

    fn text_height(&self) -> u32 {
        (font::HEIGHT as u32 + 2) * self.dot
    }

    fn text_width(&self, text: &str) -> u32 {
        (text.chars().count() as u32 * (font::WIDTH as u32 + 1) + 1) * self.dot
    }

    /// `text` with its top-left corner at (x, y), on a dark box.
    fn text(&mut self, x: i64, y: i64, text: &str, c: Rgb<u8>) {
        let d = i64::from(self.dot);
        let (w, h) = (
            i64::from(self.text_width(text)),
            i64::from(self.text_height()),
        );
        self.fill_rect(x, y, x + w - 1, y + h - 1, SHADOW);
        for (i, ch) in text.chars().enumerate() {
            let gx = x + d + i as i64 * (font::WIDTH as i64 + 1) * d;
            let gy = y + d;
            for (row, bits) in font::glyph(ch).iter().enumerate() {
                for col in 0..font::WIDTH {
                    if bits & (1 << (font::WIDTH - 1 - col)) != 0 {
                        let (px, py) = (gx + col as i64 * d, gy + row as i64 * d);
                        self.fill_rect(px, py, px + d - 1, py + d - 1, c);
                    }
                }
            }
        }
    }
}

/// A 5x7 bitmap face: digits, lower-case letters (drawn as capitals) and a
/// little punctuation — what ids and the legend need.
mod font {
    /// Glyph width in dots.
    pub const WIDTH: usize = 5;
    /// Glyph height in dots.
    pub const HEIGHT: usize = 7;

    /// Rows of a glyph, top first; bit 4 is the leftmost dot.
    pub type Glyph = [u8; HEIGHT];

    /// The glyph of `c`; unknown characters are a hollow box.
    pub fn glyph(c: char) -> Glyph {
        lookup(c).unwrap_or([0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F])
    }

    /// The glyph of `c`, if the face has one.
    pub fn lookup(c: char) -> Option<Glyph> {
        let c = c.to_ascii_uppercase();
        let rows: [&str; HEIGHT] = match c {
            ' ' => ["     "; 7],
            '0' => [
                " ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### ",
            ],
            '1' => [
                "  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### ",
            ],
            '2' => [
                " ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####",
            ],
            '3' => [
                "#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### ",
            ],
            '4' => [
                "   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # ",
            ],
            '5' => [
                "#####", "#    ", "#### ", "    #", "    #", "#   #", " ### ",
            ],
            '6' => [
                "  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### ",
            ],
            '7' => [
                "#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   ",
            ],
            '8' => [
                " ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### ",
            ],
            '9' => [
                " ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  ",
            ],
            'A' => [
                " ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #",
            ],
            'B' => [
                "#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### ",
            ],
            'C' => [
                " ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### ",
            ],
            'D' => [
                "###  ", "#  # ", "#   #", "#   #", "#   #", "#  # ", "###  ",
            ],
            'E' => [
                "#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####",
            ],
            'F' => [
                "#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    ",
            ],
            'G' => [
                " ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####",
            ],
            'H' => [
                "#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #",
            ],
            'I' => [
                " ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### ",
            ],
            'J' => [
                "  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  ",
            ],
            'K' => [
                "#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #",
            ],
            'L' => [
                "#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####",
            ],
            'M' => [
                "#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #",
            ],
            'N' => [
                "#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #",
            ],
            'O' => [
                " ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### ",
            ],
            'P' => [
                "#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    ",
            ],
            'Q' => [
                " ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #",
            ],
            'R' => [
                "#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #",
            ],
            'S' => [
                " ####", "#    ", "#    ", " ### ", "    #", "    #", "#### ",
            ],
            'T' => [
                "#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ",
            ],
            'U' => [
                "#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### ",
            ],
            'V' => [
                "#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  ",
            ],
            'W' => [
                "#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # ",
            ],
            'X' => [
                "#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #",
            ],
            'Y' => [
                "#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  ",
            ],
            'Z' => [
                "#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####",
            ],
            '_' => [
                "     ", "     ", "     ", "     ", "     ", "     ", "#####",
            ],
            '-' => [
                "     ", "     ", "     ", "#####", "     ", "     ", "     ",
            ],
            '.' => [
                "     ", "     ", "     ", "     ", "     ", " ##  ", " ##  ",
            ],
            ':' => [
                "     ", " ##  ", " ##  ", "     ", " ##  ", " ##  ", "     ",
            ],
            '/' => [
                "     ", "    #", "   # ", "  #  ", " #   ", "#    ", "     ",
            ],
            _ => return None,
        };
        let mut g = [0u8; HEIGHT];
        for (row, bits) in rows.iter().zip(g.iter_mut()) {
            *bits = row
                .bytes()
                .fold(0, |acc, b| (acc << 1) | u8::from(b == b'#'));
        }
        Some(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{Grasp, Ring, Timing, SCHEMA};

    fn object(id: u32, status: Status, skeleton: Vec<[u32; 2]>) -> FibreObject {
        let xs = skeleton.iter().map(|p| p[0]);
        let ys = skeleton.iter().map(|p| p[1]);
        let bbox = [
            xs.clone().min().unwrap(),
            ys.clone().min().unwrap(),
            xs.max().unwrap(),
            ys.max().unwrap(),
        ];
        let area = skeleton.len() as u32 * 3;
        FibreObject::new(id, status, bbox, area, skeleton)
    }

    fn horizontal(x0: u32, x1: u32, y: u32) -> Vec<[u32; 2]> {
        (x0..=x1).map(|x| [x, y]).collect()
    }

    /// A 400x300 scene: a ring, a graspable fibre with grasp points, a
    /// too-close fibre and an overlapping one.
    fn scene() -> (GrayImage, AnalysisResult) {
        let img = GrayImage::from_pixel(400, 300, image::Luma([40]));
        let mut graspable = object(0, Status::Graspable, horizontal(150, 250, 150));
        graspable.grasp = Some(Grasp {
            points_px: [[170.0, 150.0], [230.0, 150.0]],
            span_um: 660.0,
            axis_deg: 0.0,
            points_stage_um: None,
            table_rotation_deg: None,
        });
        let close = object(1, Status::TooClose, horizontal(150, 250, 200));
        let diagonal: Vec<[u32; 2]> = (0..60).map(|i| [250 + i, 60 + i]).collect();
        let overlapping = object(2, Status::Overlapping, diagonal);
        let result = AnalysisResult {
            schema: SCHEMA.to_string(),
            width: 400,
            height: 300,
            um_per_px: 11.0,
            params: serde_json::json!({}),
            ring: Some(Ring {
                center_px: [200.0, 150.0],
                inner_radius_px: 140.0,
            }),
            objects: vec![graspable, close, overlapping],
            timing_ms: Timing::default(),
        };
        (img, result)
    }

    fn px(pic: &RgbImage, x: u32, y: u32) -> Rgb<u8> {
        *pic.get_pixel(x, y)
    }

    #[test]
    fn skeletons_are_coloured_by_status() {
        let (img, result) = scene();
        let pic = draw(&img, &result, &OverlayStyle::default());
        assert_eq!(pic.dimensions(), (400, 300));
        // Away from the grasp points and the labels.
        for x in [160, 200, 245] {
            assert_eq!(px(&pic, x, 150), status_colour(Status::Graspable), "x={x}");
            assert_eq!(px(&pic, x, 200), status_colour(Status::TooClose), "x={x}");
        }
        assert_eq!(px(&pic, 280, 90), status_colour(Status::Overlapping));
        // The statuses' colours are distinct, so the picture can be read.
        let mut colours: Vec<_> = Status::ALL.iter().map(|&s| status_colour(s).0).collect();
        colours.extend([RING_COLOUR.0, GRASP_COLOUR.0]);
        let n = colours.len();
        colours.sort();
        colours.dedup();
        assert_eq!(colours.len(), n);
    }

    #[test]
    fn grasp_points_and_ring_are_drawn_background_kept() {
        let (img, result) = scene();
        let pic = draw(&img, &result, &OverlayStyle::default());
        for (x, y) in [(170, 150), (230, 150)] {
            assert_eq!(px(&pic, x, y), GRASP_COLOUR);
            // A mark, wider than the skeleton.
            assert_eq!(px(&pic, x, y - 2), GRASP_COLOUR);
        }
        // The ring's inner border: centre (200, 150), radius 140.
        for (x, y) in [(340, 150), (60, 150), (200, 10), (200, 290)] {
            assert_eq!(px(&pic, x, y), RING_COLOUR, "({x}, {y})");
        }
        // Inside the ring, away from everything: the image itself.
        assert_eq!(px(&pic, 200, 100).0, [40, 40, 40]);
        assert_eq!(px(&pic, 100, 250).0, [40, 40, 40]);
    }

    #[test]
    fn the_axis_joins_the_grasp_points_of_a_curved_fibre() {
        let (img, mut result) = scene();
        // An arc whose chord lies off the skeleton.
        let arc: Vec<[u32; 2]> = (0..=80)
            .map(|i| {
                let x = 160 + i;
                let dy = ((i as f64 - 40.0) / 40.0).powi(2) * 20.0;
                [x, (230.0 + dy) as u32]
            })
            .collect();
        let mut curved = object(0, Status::Graspable, arc);
        curved.grasp = Some(Grasp {
            points_px: [[165.0, 248.0], [235.0, 248.0]],
            span_um: 900.0,
            axis_deg: 0.0,
            points_stage_um: None,
            table_rotation_deg: None,
        });
        result.objects = vec![curved];
        let pic = draw(&img, &result, &OverlayStyle::default());
        assert_eq!(px(&pic, 200, 248), GRASP_COLOUR);
        assert_eq!(px(&pic, 200, 230), status_colour(Status::Graspable));
    }

    #[test]
    fn scale_is_respected() {
        let (img, result) = scene();
        // Without the legend, which would cover much of so small a picture.
        let half = OverlayStyle {
            scale: 0.5,
            legend: false,
            ..Default::default()
        };
        let pic = draw(&img, &result, &half);
        assert_eq!(pic.dimensions(), (200, 150));
        assert_eq!(px(&pic, 100, 75), status_colour(Status::Graspable));
        assert_eq!(px(&pic, 100, 100), status_colour(Status::TooClose));
        assert_eq!(px(&pic, 170, 75), RING_COLOUR);
        let double = OverlayStyle {
            scale: 2.0,
            ..Default::default()
        };
        let pic = draw(&img, &result, &double);
        assert_eq!(pic.dimensions(), (800, 600));
        // Neighbouring skeleton pixels are joined: no gaps at twice the size.
        for x in 330..480 {
            assert_eq!(px(&pic, x, 401), status_colour(Status::TooClose), "x={x}");
        }
    }

    #[test]
    fn the_highlighted_object_is_framed() {
        let (img, result) = scene();
        let plain = draw(&img, &result, &OverlayStyle::default());
        let style = OverlayStyle {
            highlight: Some(1),
            ..Default::default()
        };
        let pic = draw(&img, &result, &style);
        // Object 1 spans x 150..=250 at y 200; its frame lies 3 px outside.
        assert_eq!(px(&pic, 200, 197), HIGHLIGHT_COLOUR);
        assert_eq!(px(&pic, 200, 203), HIGHLIGHT_COLOUR);
        assert_eq!(px(&plain, 200, 197).0, [40, 40, 40]);
        // And drawn thicker.
        assert_eq!(px(&pic, 200, 201), status_colour(Status::TooClose));
        assert_eq!(px(&plain, 200, 201).0, [40, 40, 40]);
        // Nothing else is framed.
        assert_eq!(px(&pic, 200, 147), plain[(200, 147)]);
    }

    #[test]
    fn tracked_objects_are_labelled_and_highlighted_by_track() {
        let (img, mut result) = scene();
        let untracked = draw(&img, &result, &OverlayStyle::default());
        for (k, o) in result.objects.iter_mut().enumerate() {
            o.track_id = Some(40 + k as u64);
        }
        // Object 1 is track 41: highlighting that track frames it, as
        // highlighting its id does; another track frames nothing there.
        let by_id = draw(
            &img,
            &result,
            &OverlayStyle {
                highlight: Some(1),
                ..Default::default()
            },
        );
        let by_track = draw(
            &img,
            &result,
            &OverlayStyle {
                highlight_track: Some(41),
                ..Default::default()
            },
        );
        assert_eq!(by_track, by_id);
        assert_eq!(px(&by_track, 200, 197), HIGHLIGHT_COLOUR);
        let other = draw(
            &img,
            &result,
            &OverlayStyle {
                highlight_track: Some(1),
                ..Default::default()
            },
        );
        assert_ne!(px(&other, 200, 197), HIGHLIGHT_COLOUR);
        // The label above object 1 is now "T41", three glyphs wide instead
        // of one: status-coloured dots reach well beyond the single "1".
        let plain = draw(&img, &result, &OverlayStyle::default());
        let reach = |p: &RgbImage| {
            (185..200)
                .flat_map(|y| (120..180).map(move |x| (x, y)))
                .filter(|&(x, y)| p[(x, y)] == status_colour(Status::TooClose))
                .map(|(x, _)| x)
                .fold((u32::MAX, 0), |(lo, hi), x| (lo.min(x), hi.max(x)))
        };
        let (lo1, hi1) = reach(&untracked);
        let (lo, hi) = reach(&plain);
        assert!(hi - lo > 2 * (hi1 - lo1), "{lo}..{hi} vs {lo1}..{hi1}");
    }

    #[test]
    fn labels_and_legend_can_be_switched_off() {
        let (img, result) = scene();
        let bare = OverlayStyle {
            legend: false,
            labels: false,
            ..Default::default()
        };
        let full = draw(&img, &result, &OverlayStyle::default());
        let pic = draw(&img, &result, &bare);
        // The legend sits top left, outside the ring.
        assert_eq!(px(&pic, 5, 5).0, [40, 40, 40]);
        assert_ne!(full[(5, 5)].0, [40, 40, 40]);
        let legend_has = |c: Rgb<u8>| (0..100).any(|y| (0..100).any(|x| full[(x, y)] == c));
        for s in Status::ALL {
            assert!(legend_has(status_colour(s)), "{s}");
        }
        // Object 1's id, "1", is drawn above its top-most skeleton pixel
        // (150, 200) in its status' colour.
        let label_area = |p: &RgbImage| {
            (185..200)
                .flat_map(|y| (140..160).map(move |x| (x, y)))
                .filter(|&(x, y)| p[(x, y)] == status_colour(Status::TooClose))
                .count()
        };
        assert!(label_area(&full) >= 7, "{}", label_area(&full));
        assert_eq!(label_area(&pic), 0);
    }

    #[test]
    fn results_that_do_not_fit_the_image_are_clipped() {
        let (_, mut result) = scene();
        result
            .objects
            .push(object(9, Status::TooLong, vec![[5000, 5000], [0, 0]]));
        result.ring = Some(Ring {
            center_px: [-1e9, f64::NAN],
            inner_radius_px: f64::INFINITY,
        });
        let tiny = GrayImage::new(3, 2);
        let pic = draw(&tiny, &result, &OverlayStyle::default());
        assert_eq!(pic.dimensions(), (3, 2));
        let odd = OverlayStyle {
            scale: f64::NAN,
            ..Default::default()
        };
        assert_eq!(draw(&tiny, &result, &odd).dimensions(), (3, 2));
        let min = OverlayStyle {
            scale: 0.0,
            ..Default::default()
        };
        assert_eq!(draw(&tiny, &result, &min).dimensions(), (1, 1));
    }

    #[test]
    fn shrinking_averages_boxes() {
        let img = GrayImage::from_raw(4, 2, vec![0, 10, 20, 30, 100, 110, 120, 131]).unwrap();
        assert_eq!(box_shrink(&img, 2, 1).as_raw(), &vec![55, 75]);
        assert_eq!(box_shrink(&img, 1, 1).as_raw(), &vec![65]);
        // Uneven factors cover every input pixel once.
        let img = GrayImage::from_fn(7, 5, |x, y| image::Luma([(x * 30 + y) as u8]));
        let small = box_shrink(&img, 3, 2);
        assert_eq!(small.dimensions(), (3, 2));
        assert_eq!(small[(0, 0)].0[0], 16); // x 0..2, y 0..2: mean 15.5, rounded
        assert_eq!(small[(2, 1)].0[0], 153); // x 4..7 (mean 150), y 2..5 (mean 3)
    }

    #[test]
    fn the_face_has_every_character_the_legend_and_ids_use() {
        for s in Status::ALL {
            for c in s.as_str().chars() {
                assert!(font::lookup(c).is_some(), "{c:?}");
            }
        }
        for c in "0123456789 grasp points no ring".chars() {
            assert!(font::lookup(c).is_some(), "{c:?}");
        }
        // Distinct digits.
        let mut digits: Vec<_> = ('0'..='9').map(font::glyph).collect();
        digits.sort();
        digits.dedup();
        assert_eq!(digits.len(), 10);
        assert_eq!(font::glyph('1')[6], 0b01110);
    }
}
