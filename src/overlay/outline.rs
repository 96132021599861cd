//! Objects outlined instead of painted over: a band in the status' colour
//! on either side of the fibre, as far from the skeleton as half the fibre's
//! width plus a line, so that the fibre itself — what whoever checks the
//! analysis looks at — stays visible between the two edges. The grasp axis
//! is drawn only where it leaves its fibre (along a straight fibre the grasp
//! points show it), for the same reason.
//!
//! The band is the set of pixels within `outer` of the skeleton but not
//! within `inner`: discs along the skeleton (about a pixel apart between
//! neighbouring skeleton pixels), the inner ones marked first in a
//! buffer the size of the window. Whether a pixel is in the band depends
//! only on its place in the whole picture, so a window of the picture draws
//! exactly the pixels the whole picture has there.

use image::Rgb;

use super::canvas::{whole, Canvas};
use crate::contract::FibreObject;

/// Largest half-width of a fibre in the picture (px), so that a result with
/// an absurd `area_px` or `width_um` cannot ask for huge discs.
const MAX_HALF_WIDTH: f64 = 32.0;

/// Points closer than this (px) to the previous one add nothing to a tube:
/// discs a pixel apart make edges smooth to a tenth of a pixel (for radii
/// from 1.5 px, what the thinnest tube has), at a quarter of the work of
/// half-pixel steps.
const MIN_SPACING: f64 = 1.0;

/// One object's tube in the whole picture's pixels.
pub(super) struct Tube {
    /// Points along the skeleton, in order, about a pixel apart between
    /// neighbouring skeleton pixels (filled in where a picture larger than
    /// the image spreads them).
    pub(super) points: Vec<(f64, f64)>,
    /// Radius of what is left uncovered round the skeleton: half the
    /// fibre's width plus a line's width of gap.
    pub(super) inner: f64,
    /// Radius of the band's outer edge: `inner` plus the band's width.
    pub(super) outer: f64,
}

impl Tube {
    /// The tube of `obj` in `pic`, with a band `band` pixels wide;
    /// `um_per_px` converts the object's `width_um`.
    pub(super) fn of(pic: &Canvas, obj: &FibreObject, um_per_px: f64, band: u32) -> Tube {
        let half = (width_px(obj, um_per_px) / 2.0 * pic.scale).min(MAX_HALF_WIDTH);
        let inner = half + f64::from(pic.line);
        let near = 1.5 * pic.scale + 0.5;
        let mut points: Vec<(f64, f64)> = Vec::new();
        let push = |p: (f64, f64), points: &mut Vec<(f64, f64)>| {
            if points.last().is_none_or(|q| dist(*q, p) >= MIN_SPACING) {
                points.push(p);
            }
        };
        let mut prev: Option<(f64, f64)> = None;
        for &[x, y] in &obj.skeleton_px {
            let p = pic.map(f64::from(x), f64::from(y));
            if whole(p.0).is_none() || whole(p.1).is_none() {
                prev = None;
                continue;
            }
            match prev {
                // Consecutive pixels of an ordered skeleton are neighbours:
                // fill the way between them, so that a picture larger than
                // the image shows no gaps.
                Some(q) if (p.0 - q.0).abs() <= near && (p.1 - q.1).abs() <= near => {
                    let steps = dist(q, p).ceil().max(1.0) as usize;
                    for i in 1..=steps {
                        let t = i as f64 / steps as f64;
                        push((q.0 + t * (p.0 - q.0), q.1 + t * (p.1 - q.1)), &mut points);
                    }
                }
                _ => push(p, &mut points),
            }
            prev = Some(p);
        }
        Tube {
            points,
            inner,
            outer: inner + f64::from(band),
        }
    }

    /// The extent of the tube's points `(x0, y0, x1, y1)`, radius not
    /// included; `None` without points.
    fn extent(&self) -> Option<(f64, f64, f64, f64)> {
        let first = self.points.first()?;
        Some(self.points.iter().fold(
            (first.0, first.1, first.0, first.1),
            |(x0, y0, x1, y1), p| (x0.min(p.0), y0.min(p.1), x1.max(p.0), y1.max(p.1)),
        ))
    }
}

/// The fibre's width in image pixels: its `width_um` where the analysis
/// measured one, else its area over its skeleton's length; within 1..=32.
fn width_px(obj: &FibreObject, um_per_px: f64) -> f64 {
    let measured = obj
        .width_um
        .filter(|w| w.is_finite() && *w > 0.0 && um_per_px.is_finite() && um_per_px > 0.0)
        .map(|w| w / um_per_px);
    let w =
        measured.unwrap_or_else(|| f64::from(obj.area_px) / obj.skeleton_px.len().max(1) as f64);
    if w.is_finite() {
        w.clamp(1.0, 32.0)
    } else {
        1.0
    }
}

fn dist(p: (f64, f64), q: (f64, f64)) -> f64 {
    ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt()
}

/// Calls `f` for every pixel of the window (`bounds`, as
/// [`Canvas::bounds`]) within `r` of (cx, cy).
fn disc_pixels(
    (cx, cy): (f64, f64),
    r: f64,
    (bx0, by0, bx1, by1): (i64, i64, i64, i64),
    mut f: impl FnMut(i64, i64),
) {
    let (Some(x0), Some(y0), Some(x1), Some(y1)) = (
        whole((cx - r).floor()),
        whole((cy - r).floor()),
        whole((cx + r).ceil()),
        whole((cy + r).ceil()),
    ) else {
        return;
    };
    let r2 = r * r;
    for y in y0.max(by0)..=y1.min(by1 - 1) {
        let dy = y as f64 - cy;
        for x in x0.max(bx0)..=x1.min(bx1 - 1) {
            let dx = x as f64 - cx;
            if dx * dx + dy * dy <= r2 {
                f(x, y);
            }
        }
    }
}

/// The window's pixels covered by an object's inner tube: each holds the
/// stamp of the last object that covered it, so that one buffer serves
/// every object of a picture without being cleared between them.
pub(super) struct Covered {
    /// One stamp per pixel of the window, row-major.
    marks: Vec<u16>,
    /// The stamp of the object being drawn (0: none yet).
    stamp: u16,
}

impl Covered {
    /// A buffer for `pic`'s window.
    pub(super) fn new(pic: &Canvas) -> Covered {
        let (w, h) = pic.img.dimensions();
        Covered {
            marks: vec![0; w as usize * h as usize],
            stamp: 0,
        }
    }

    /// Draws `tube`'s band in `colour`, and the grasp axis `axis` (its two
    /// points, in the picture) `pic.line` wide in `axis_colour` where it lies
    /// outside the tube.
    pub(super) fn draw(
        &mut self,
        pic: &mut Canvas,
        tube: &Tube,
        colour: Rgb<u8>,
        axis: Option<((f64, f64), (f64, f64))>,
        axis_colour: Rgb<u8>,
    ) {
        if self.stamp == u16::MAX {
            self.marks.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
        let s = self.stamp;
        let bounds = pic.bounds();
        let reaches = tube.extent().is_some_and(|(x0, y0, x1, y1)| {
            let r = tube.outer + 1.0;
            x1 + r >= bounds.0 as f64
                && y1 + r >= bounds.1 as f64
                && x0 - r < bounds.2 as f64
                && y0 - r < bounds.3 as f64
        });
        if reaches {
            for &p in &tube.points {
                disc_pixels(p, tube.inner, bounds, |x, y| {
                    if let Some(i) = pic.index(x, y) {
                        self.marks[i] = s;
                    }
                });
            }
        }
        // A tube that does not reach the window covers none of it: the axis
        // is then drawn wherever it crosses the window, as in the whole.
        if let Some((p, q)) = axis {
            self.axis(pic, p, q, axis_colour);
        }
        if reaches {
            for &p in &tube.points {
                disc_pixels(p, tube.outer, bounds, |x, y| {
                    if pic.index(x, y).is_some_and(|i| self.marks[i] != s) {
                        pic.put(x, y, colour);
                    }
                });
            }
        }
    }

    /// A line from `p` to `q`, `pic.line` wide, stamped in half-pixel steps
    /// as `Canvas::line` draws, except over the current object's tube.
    fn axis(&self, pic: &mut Canvas, p: (f64, f64), q: (f64, f64), c: Rgb<u8>) {
        let len = dist(p, q);
        if !len.is_finite() || len > 1e6 {
            return;
        }
        let size = i64::from(pic.line);
        let (lo, hi) = (-((size - 1) / 2), size / 2);
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let (Some(cx), Some(cy)) = (whole(p.0 + t * (q.0 - p.0)), whole(p.1 + t * (q.1 - p.1)))
            else {
                continue;
            };
            for y in cy + lo..=cy + hi {
                for x in cx + lo..=cx + hi {
                    if pic.index(x, y).is_some_and(|i| self.marks[i] != self.stamp) {
                        pic.put(x, y, c);
                    }
                }
            }
        }
    }
}
