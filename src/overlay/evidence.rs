//! The evidence of an object's reason drawn where its `where_px` says, so
//! that the picture shows why the object has its status: a ring round each
//! branch point (and round the two points of the pair that came closest to
//! being grasp points), the stretch of the centreline that failed a width
//! test thickened, a line from the fibre's skeleton point to the nearest
//! pixel of its neighbour for `too_close` (ring and trash included), the
//! Feret diameter of a cluster, and a line across each dim stretch a note
//! says was bridged. Rules whose evidence is the whole object (a closed
//! loop, a fibre too short) or is drawn already (the grasp points) add
//! nothing.
//!
//! Marks are placed in the whole picture from the result and the objects'
//! tubes alone, never from the window being drawn, so a window shows the
//! marks the whole picture has there. Each mark is drawn over a black edge
//! a pixel wider, the edges of all marks first, so that a mark stays
//! visible over a bright fibre and no mark's edge cuts another.

use image::Rgb;

use super::canvas::Canvas;
use super::outline::Tube;
use super::result::emphasised;
use super::style::{Evidence, OverlayStyle, EVIDENCE_COLOUR, SHADOW};
use crate::contract::{AnalysisResult, FibreObject, Rule};

/// One mark, in the whole picture's pixels.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Mark {
    /// A circle of `radius` round `centre`.
    Ring {
        /// The point marked.
        centre: (f64, f64),
        /// Radius (px), outside the object's outline.
        radius: f64,
    },
    /// A stretch of the centreline, its points in order, drawn bold.
    Stretch(Vec<(f64, f64)>),
    /// A line between two points, with a dot at `to` when `dot_to` (the
    /// neighbour's nearest pixel, a Feret diameter's end), and at `from`
    /// when `dot_from`.
    Link {
        /// Where the line starts.
        from: (f64, f64),
        /// Where it ends.
        to: (f64, f64),
        /// A dot at `from`.
        dot_from: bool,
        /// A dot at `to`.
        dot_to: bool,
    },
}

/// Whether `style` draws `obj`'s evidence.
pub(super) fn shown(style: &OverlayStyle, obj: &FibreObject) -> bool {
    match style.evidence {
        Evidence::Off => false,
        Evidence::Highlighted => emphasised(style, obj),
        Evidence::Every => true,
    }
}

/// The marks of every object whose evidence `style` draws (`tubes[i]` is
/// object `i`'s outline), in the objects' order.
pub(super) fn marks(
    pic: &Canvas,
    result: &AnalysisResult,
    style: &OverlayStyle,
    tubes: &[Tube],
) -> Vec<Mark> {
    result
        .objects
        .iter()
        .zip(tubes)
        .filter(|(o, _)| shown(style, o))
        .flat_map(|(o, t)| marks_of(pic, o, t))
        .collect()
}

/// The marks of one object's reason and its notes.
pub(super) fn marks_of(pic: &Canvas, obj: &FibreObject, tube: &Tube) -> Vec<Mark> {
    let Some(why) = &obj.reason else {
        return Vec::new();
    };
    let at: Vec<(f64, f64)> = why
        .where_px
        .iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .map(|p| pic.map(p[0], p[1]))
        .collect();
    // Round a point, clear of the object's outline.
    let radius = tube.outer + f64::from(2 * pic.line) + 1.0;
    let rings = |pts: &[(f64, f64)]| {
        pts.iter()
            .map(|&centre| Mark::Ring { centre, radius })
            .collect::<Vec<_>>()
    };
    let mut marks = match why.rule {
        Rule::BranchPoint
        | Rule::AngleUnderAlphaMin
        | Rule::EndingFoldedBack
        | Rule::EndingOverEMax => rings(&at),
        Rule::DoubleWidth
        | Rule::NarrowWidth
        | Rule::WidthStep
        | Rule::WidthOverMax
        | Rule::EdgeStep => match at.as_slice() {
            [a, b, ..] => vec![Mark::Stretch(stretch(tube, *a, *b))],
            _ => Vec::new(),
        },
        Rule::ClearanceUnderDMin => match at.as_slice() {
            [from, to, ..] => vec![Mark::Link {
                from: *from,
                to: *to,
                dot_from: false,
                dot_to: true,
            }],
            _ => Vec::new(),
        },
        Rule::FeretOverLMax => match at.as_slice() {
            [from, to, ..] => vec![Mark::Link {
                from: *from,
                to: *to,
                dot_from: true,
                dot_to: true,
            }],
            _ => Vec::new(),
        },
        // The whole object, or the grasp marks already drawn.
        Rule::ClosedLoop | Rule::LengthUnderMinimum | Rule::SpanUnderLMin | Rule::Graspable => {
            Vec::new()
        }
    };
    for note in &why.notes {
        for gap in note.where_px.chunks_exact(2) {
            let (a, b) = (gap[0], gap[1]);
            if a.iter().chain(&b).all(|v| v.is_finite()) {
                marks.push(Mark::Link {
                    from: pic.map(a[0], a[1]),
                    to: pic.map(b[0], b[1]),
                    dot_from: false,
                    dot_to: false,
                });
            }
        }
    }
    marks
}

/// The points of `tube` from the one nearest to `a` to the one nearest to
/// `b` (in the skeleton's order), or the straight way between them when
/// the tube has no points.
fn stretch(tube: &Tube, a: (f64, f64), b: (f64, f64)) -> Vec<(f64, f64)> {
    let nearest = |p: (f64, f64)| {
        tube.points
            .iter()
            .enumerate()
            .min_by(|x, y| d2(*x.1, p).total_cmp(&d2(*y.1, p)))
            .map(|(i, _)| i)
    };
    match (nearest(a), nearest(b)) {
        (Some(i), Some(j)) => tube.points[i.min(j)..=i.max(j)].to_vec(),
        _ => vec![a, b],
    }
}

fn d2(p: (f64, f64), q: (f64, f64)) -> f64 {
    (p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)
}

/// Widths of the marks' strokes (px): a ring or link a little wider than
/// the outline's line, a stretch as bold as a highlighted outline.
fn strokes(pic: &Canvas) -> (u32, u32) {
    (pic.line + 1, 2 * pic.line + 1)
}

/// Draws `marks`: every mark's black edge, then every mark.
pub(super) fn draw(pic: &mut Canvas, marks: &[Mark]) {
    for (edge, colour) in [(2, SHADOW), (0, EVIDENCE_COLOUR)] {
        for m in marks {
            draw_mark(pic, m, edge, colour);
        }
    }
}

/// One mark, its strokes `edge` px wider, in `c`.
fn draw_mark(pic: &mut Canvas, m: &Mark, edge: u32, c: Rgb<u8>) {
    let (thin, bold) = strokes(pic);
    let dot = f64::from(thin) + 1.0 + f64::from(edge) / 2.0;
    match m {
        Mark::Ring { centre, radius } => {
            pic.circle(centre.0, centre.1, *radius, thin + edge, c);
        }
        Mark::Stretch(points) => {
            if let [only] = points.as_slice() {
                pic.disc(only.0, only.1, f64::from(bold + edge) / 2.0, c);
            }
            for w in points.windows(2) {
                pic.line(w[0], w[1], bold + edge, c);
            }
        }
        Mark::Link {
            from,
            to,
            dot_from,
            dot_to,
        } => {
            pic.line(*from, *to, thin + edge, c);
            for (p, yes) in [(from, dot_from), (to, dot_to)] {
                if *yes {
                    pic.disc(p.0, p.1, dot, c);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
