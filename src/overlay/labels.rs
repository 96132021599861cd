//! The objects' labels, placed so that they do not cover each other nor the
//! legend: for each object in turn, a few places round it are tried — above
//! its top-most pixel, below its bottom-most, right and left of its outer
//! pixels, then the same farther out — and the first free one is taken
//! (the least covered one when none is free). A label put farther from its
//! object than the first ring is joined to it by a leader line.
//!
//! Places are chosen from the result and the whole picture's size alone,
//! never from the window being drawn, so every window of a picture shows
//! its labels where the whole picture has them.

use image::Rgb;

use super::canvas::{whole, Canvas};
use super::outline::Tube;
use super::style::status_colour;
use crate::contract::{AnalysisResult, FibreObject};

/// Rings of places tried round an object: the first next to it, each next
/// one a label's height (or width) farther out.
const RINGS: usize = 4;

/// A rectangle of the picture, inclusive corners.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Rect {
    /// Left column.
    pub(super) x0: i64,
    /// Top row.
    pub(super) y0: i64,
    /// Right column.
    pub(super) x1: i64,
    /// Bottom row.
    pub(super) y1: i64,
}

impl Rect {
    /// The pixels both rectangles cover when each is grown by `margin`.
    fn overlap(&self, other: &Rect, margin: i64) -> i64 {
        let w = (self.x1.min(other.x1 + margin) - self.x0.max(other.x0 - margin) + 1).max(0);
        let h = (self.y1.min(other.y1 + margin) - self.y0.max(other.y0 - margin) + 1).max(0);
        w * h
    }

    /// The point of the rectangle nearest to `p`.
    fn nearest(&self, p: (f64, f64)) -> (f64, f64) {
        (
            p.0.clamp(self.x0 as f64, self.x1 as f64),
            p.1.clamp(self.y0 as f64, self.y1 as f64),
        )
    }
}

/// Where one label goes.
struct Placed {
    /// The label's box (its text's dark background).
    rect: Rect,
    /// The point of the object the label was placed from, when the label
    /// lies far enough from it to need a leader line, and where the line
    /// starts (on the outline's outer edge).
    leader: Option<((f64, f64), (f64, f64))>,
}

/// The object's outer pixels in the picture: top-most, bottom-most,
/// right-most and left-most (its bounding box's corners without a skeleton).
fn extremes(pic: &Canvas, obj: &FibreObject) -> [(f64, f64); 4] {
    let sk = &obj.skeleton_px;
    let [bx0, by0, bx1, by1] = obj.bbox_px;
    let pick = |best: Option<&[u32; 2]>, or: [u32; 2]| {
        let p = best.copied().unwrap_or(or);
        pic.map(f64::from(p[0]), f64::from(p[1]))
    };
    [
        pick(sk.iter().min_by_key(|p| (p[1], p[0])), [bx0, by0]),
        pick(
            sk.iter().max_by_key(|p| (p[1], std::cmp::Reverse(p[0]))),
            [bx0, by1],
        ),
        pick(
            sk.iter().max_by_key(|p| (p[0], std::cmp::Reverse(p[1]))),
            [bx1, by0],
        ),
        pick(sk.iter().min_by_key(|p| (p[0], p[1])), [bx0, by0]),
    ]
}

/// Places the label of `obj` (`w` x `h` px) clear of `taken`.
fn place(
    pic: &Canvas,
    obj: &FibreObject,
    tube: &Tube,
    (w, h): (i64, i64),
    taken: &[Rect],
) -> Placed {
    let [top, bottom, right, left] = extremes(pic, obj);
    let dot = i64::from(pic.dot);
    // Clear of the outline, and of the frame a highlighted object has
    // beyond it.
    let d = tube.outer.ceil() + f64::from(2 * pic.line) + dot as f64;
    let step = (h + 2 * dot) as f64;
    let (wf, hf) = (w as f64, h as f64);
    let (max_x, max_y) = (
        (i64::from(pic.full.0) - w).max(0),
        (i64::from(pic.full.1) - h).max(0),
    );
    let mut best: Option<(i64, Placed)> = None;
    for ring in 0..RINGS {
        let k = ring as f64;
        let candidates = [
            (top, (top.0 - wf / 2.0, top.1 - d - hf - k * step)),
            (bottom, (bottom.0 - wf / 2.0, bottom.1 + d + k * step)),
            (right, (right.0 + d + k * wf / 2.0, right.1 - hf / 2.0)),
            (left, (left.0 - d - wf - k * wf / 2.0, left.1 - hf / 2.0)),
        ];
        for (anchor, (x, y)) in candidates {
            let (Some(x), Some(y)) = (whole(x), whole(y)) else {
                continue;
            };
            let (x, y) = (x.clamp(0, max_x), y.clamp(0, max_y));
            let rect = Rect {
                x0: x,
                y0: y,
                x1: x + w - 1,
                y1: y + h - 1,
            };
            let near = rect.nearest(anchor);
            let far = ((near.0 - anchor.0).powi(2) + (near.1 - anchor.1).powi(2)).sqrt();
            let leader = (far > d + step / 2.0).then(|| {
                let t = (tube.outer / far).min(1.0);
                let start = (
                    anchor.0 + t * (near.0 - anchor.0),
                    anchor.1 + t * (near.1 - anchor.1),
                );
                (start, near)
            });
            let covered: i64 = taken.iter().map(|t| rect.overlap(t, dot)).sum();
            if covered == 0 {
                return Placed { rect, leader };
            }
            if best.as_ref().is_none_or(|(c, _)| covered < *c) {
                best = Some((covered, Placed { rect, leader }));
            }
        }
    }
    best.map(|(_, p)| p).unwrap_or(Placed {
        rect: Rect {
            x0: 0,
            y0: 0,
            x1: w - 1,
            y1: h - 1,
        },
        leader: None,
    })
}

/// Every object's [`label`] in its status' colour, each in a place of its
/// own (clear of `legend`, when drawn); `tubes` are the objects' outlines,
/// which the labels keep clear of.
pub(super) fn draw_labels(
    pic: &mut Canvas,
    result: &AnalysisResult,
    tubes: &[Tube],
    legend: Option<Rect>,
) {
    let mut taken: Vec<Rect> = legend.into_iter().collect();
    let mut labels: Vec<(Placed, String, Rgb<u8>)> = Vec::new();
    for (obj, tube) in result.objects.iter().zip(tubes) {
        let text = label(obj);
        let size = (
            i64::from(pic.text_width(&text)),
            i64::from(pic.text_height()),
        );
        let placed = place(pic, obj, tube, size, &taken);
        taken.push(placed.rect);
        labels.push((placed, text, status_colour(obj.status)));
    }
    // The leaders first, so that no line crosses a label's text.
    for (placed, _, colour) in &labels {
        if let Some((from, to)) = placed.leader {
            pic.line(from, to, pic.line, *colour);
        }
    }
    for (placed, text, colour) in &labels {
        pic.text(placed.rect.x0, placed.rect.y0, text, *colour);
    }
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
