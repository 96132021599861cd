//! The drawing of an analysis' result on a `Canvas`, layer by layer in
//! the order [`super::draw`] calls them: the ring's inner border, the grasp
//! axes, the skeletons coloured by status (the highlighted object thicker and
//! framed), the grasp points, the objects' labels and the legend.

use image::Rgb;

use super::canvas::Canvas;
use super::{
    label, status_colour, OverlayStyle, GRASP_COLOUR, HIGHLIGHT_COLOUR, RING_COLOUR, SHADOW,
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

/// The grasp axis of every graspable object: the line between its grasp
/// points.
pub(super) fn draw_axes(pic: &mut Canvas, result: &AnalysisResult) {
    for obj in &result.objects {
        if let Some(g) = &obj.grasp {
            let [b, e] = g.points_px;
            let (p, q) = (pic.map(b[0], b[1]), pic.map(e[0], e[1]));
            pic.line(p, q, pic.line, GRASP_COLOUR);
        }
    }
}

/// Every object's skeleton; the one `style` highlights (by id or by track)
/// drawn thicker and framed.
pub(super) fn draw_objects(pic: &mut Canvas, result: &AnalysisResult, style: &OverlayStyle) {
    for obj in &result.objects {
        let emphasised = style.highlight == Some(obj.id)
            || (style.highlight_track.is_some() && style.highlight_track == obj.track_id);
        let width = if emphasised {
            2 * pic.line + 1
        } else {
            pic.line
        };
        draw_skeleton(pic, obj, width);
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

/// Every object's [`label`] in its status' colour.
pub(super) fn draw_labels(pic: &mut Canvas, result: &AnalysisResult) {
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

/// One object's skeleton in its status' colour, `width` pixels wide.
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

/// The key of colours, top left: every status with its count, the grasp
/// points and the ring.
pub(super) fn draw_legend(pic: &mut Canvas, result: &AnalysisResult) {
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
