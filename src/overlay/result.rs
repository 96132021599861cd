//! The drawing of an analysis' result on a `Canvas`, layer by layer in
//! the order [`super::draw`] calls them: the ring's inner border, the
//! objects outlined in their status' colour with their grasp axes (the
//! highlighted object wider and framed), the grasp points and the legend;
//! the evidence, between the objects and the grasp points, is
//! `evidence`'s, and the labels, between the grasp points and the legend,
//! are `labels`'.

use image::Rgb;

use super::canvas::Canvas;
use super::labels::Rect;
use super::outline::{Covered, Tube};
use super::style::{
    status_colour, OverlayStyle, EVIDENCE_COLOUR, GRASP_COLOUR, HIGHLIGHT_COLOUR, RING_COLOUR,
    SHADOW,
};
use crate::contract::{AnalysisResult, FibreObject, Status};

/// The inner border of the ring, if the result has one.
pub(super) fn draw_ring(pic: &mut Canvas, result: &AnalysisResult) {
    if let Some(ring) = &result.ring {
        let (cx, cy) = pic.map(ring.center_px[0], ring.center_px[1]);
        pic.circle(
            cx,
            cy,
            ring.inner_radius_px * pic.scale,
            pic.line,
            RING_COLOUR,
        );
    }
}

/// Every object's outline (see `outline`), the one `style` highlights (by
/// id or by track) with a wider band and framed, and the grasp axes where
/// they leave their fibres.
pub(super) fn draw_objects(
    pic: &mut Canvas,
    result: &AnalysisResult,
    style: &OverlayStyle,
    tubes: &[Tube],
) {
    let mut covered = Covered::new(pic);
    for (obj, tube) in result.objects.iter().zip(tubes) {
        let axis = obj.grasp.as_ref().map(|g| {
            let [b, e] = g.points_px;
            (pic.map(b[0], b[1]), pic.map(e[0], e[1]))
        });
        covered.draw(pic, tube, status_colour(obj.status), axis, GRASP_COLOUR);
        if emphasised(style, obj) {
            let [x0, y0, x1, y1] = obj.bbox_px.map(f64::from);
            let (a, b) = (pic.map(x0, y0), pic.map(x1, y1));
            // Outside the band.
            let pad = tube.outer.ceil() + f64::from(pic.line);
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
}

/// Whether `style` highlights `obj`, by its id or by its track.
pub(super) fn emphasised(style: &OverlayStyle, obj: &FibreObject) -> bool {
    style.highlight == Some(obj.id)
        || (style.highlight_track.is_some() && style.highlight_track == obj.track_id)
}

/// The grasp points, as discs outlined for contrast.
pub(super) fn draw_grasp_marks(pic: &mut Canvas, result: &AnalysisResult) {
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
}

/// The legend's rows: every status with its count, the grasp points, the
/// evidence when the picture draws some, and the ring.
fn legend_rows(result: &AnalysisResult, evidence: bool) -> Vec<(String, Rgb<u8>)> {
    let mut rows: Vec<(String, Rgb<u8>)> = Status::ALL
        .iter()
        .rev()
        .map(|&s| {
            let n = result.objects.iter().filter(|o| o.status == s).count();
            (format!("{} {n}", s.as_str()), status_colour(s))
        })
        .collect();
    rows.push(("grasp points".to_string(), GRASP_COLOUR));
    if evidence {
        rows.push(("evidence".to_string(), EVIDENCE_COLOUR));
    }
    rows.push((
        if result.ring.is_some() {
            "ring".to_string()
        } else {
            "no ring".to_string()
        },
        RING_COLOUR,
    ));
    rows
}

/// Where the legend of these rows goes, and the height of a row.
fn legend_layout(pic: &Canvas, rows: &[(String, Rgb<u8>)]) -> (Rect, i64) {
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
    let rect = Rect {
        x0,
        y0,
        x1: x0 + box_w,
        y1: y0 + box_h,
    };
    (rect, row_h)
}

/// The box the legend of `result` covers (with a row for the evidence when
/// `evidence`), for the labels to keep clear of.
pub(super) fn legend_box(pic: &Canvas, result: &AnalysisResult, evidence: bool) -> Rect {
    legend_layout(pic, &legend_rows(result, evidence)).0
}

/// The key of colours, top left: every status with its count, the grasp
/// points, the evidence when `evidence`, and the ring.
pub(super) fn draw_legend(pic: &mut Canvas, result: &AnalysisResult, evidence: bool) {
    let rows = legend_rows(result, evidence);
    let (rect, row_h) = legend_layout(pic, &rows);
    let u = pic.dot as i64;
    let swatch = pic.text_height() as i64;
    pic.fill_rect(rect.x0, rect.y0, rect.x1, rect.y1, SHADOW);
    for (i, (text, colour)) in rows.iter().enumerate() {
        let y = rect.y0 + 2 * u + i as i64 * row_h;
        pic.fill_rect(
            rect.x0 + 2 * u,
            y,
            rect.x0 + 2 * u + swatch - 1,
            y + swatch - 1,
            *colour,
        );
        pic.text(rect.x0 + 3 * u + swatch, y, text, *colour);
    }
}
