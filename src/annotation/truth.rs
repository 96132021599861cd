//! Synthetic ground truth as an annotation, and an annotation as the truth
//! `eval` compares with.
//!
//! [`from_truth`] writes what a perfect annotator would: every fibre's true
//! centreline (all its vertices), the oracle's status (`not_object` where
//! the oracle says the blob is no object; a fibre across the image's border
//! as far as it is inside), its grasp points, and the blob as
//! the touch group. [`to_truth`] reads an annotation back into a
//! [`GroundTruth`] with what the scoring needs: the centreline resampled to
//! about a pixel between vertices (so that coverage is counted the same
//! way whatever the person's spacing), the status and grasp as the oracle,
//! the group as the blob, the length from the polyline, fines as marked
//! (`fine`) or else as fibres below [`FINE_BELOW_UM`]. So `eval --annotations` on a synthetic set gives
//! the figures of `eval --scenes` (a test says so). What an annotation does
//! not hold is not invented: the clearance is unknown (NaN, left out of the
//! cases' details), the curl is that of the polyline itself.

use crate::analysis::params::AnalysisParams;
use crate::analysis::polyline::Polyline;
use crate::contract::{Grasp, Status};
use crate::geom::{dist, point_segment_along};
use crate::synth::geom::min_area_rect_long_side;
use crate::synth::{FibreKind, FibreTruth, GroundTruth, Oracle, Role, TRUTH_SCHEMA};

use super::document::{AnnotatedFibre, Annotation, Judgement, ANNOTATION_SCHEMA};

/// Fibres shorter than this (µm) are fines: the paper counts the fibres of
/// 1 mm or more, and `complete` promises only those.
pub const FINE_BELOW_UM: f64 = 1000.0;

/// The annotation a perfect annotator would make of a synthetic scene whose
/// image is `image` (a file name beside the annotation).
pub fn from_truth(truth: &GroundTruth, image: &str) -> Annotation {
    let fibres = truth
        .fibres
        .iter()
        .map(|f| {
            let status = match (f.oracle.object, f.oracle.status) {
                (true, Some(s)) => Judgement::Object(s),
                _ => Judgement::NotObject,
            };
            let grasp_px = match status {
                Judgement::Object(Status::Graspable) => {
                    f.oracle.grasp.as_ref().map(|g| g.points_px)
                }
                _ => None,
            };
            AnnotatedFibre {
                id: f.id,
                polyline_px: inside_frame(&f.centreline_px, truth.width, truth.height),
                status,
                grasp_px,
                group: (f.blob_fibres > 1).then_some(f.blob),
                fine: Some(f.is_fine()),
                confirmed: None,
                extra: Default::default(),
            }
        })
        .collect();
    Annotation {
        schema: ANNOTATION_SCHEMA.to_string(),
        image: image.to_string(),
        width: truth.width,
        height: truth.height,
        um_per_px: Some(truth.um_per_px),
        annotator: Some("synth".to_string()),
        complete: true,
        fibres,
        extra: Default::default(),
    }
}

/// The ground truth an annotation stands for, to be scored with the
/// analysis parameters `params` (whose `um_per_px` is used when the
/// annotation gives none).
pub fn to_truth(a: &Annotation, params: &AnalysisParams) -> GroundTruth {
    let um = a.um_per_px.unwrap_or(params.um_per_px);
    // Fibres without a group are blobs of their own, numbered after every group.
    let first_free = a
        .fibres
        .iter()
        .filter_map(|f| f.group)
        .max()
        .map_or(0, |g| g + 1);
    let blob = |i: usize, f: &AnnotatedFibre| f.group.unwrap_or(first_free + i as u32);
    let blobs: Vec<u32> = a
        .fibres
        .iter()
        .enumerate()
        .map(|(i, f)| blob(i, f))
        .collect();
    let fibres = a
        .fibres
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let centreline = resample(&f.polyline_px);
            let line = Polyline::new(centreline.clone());
            let (length, curl) = length_and_curl(&line);
            let (object, status) = match f.status {
                Judgement::Object(s) => (true, Some(s)),
                Judgement::NotObject => (false, None),
            };
            let fine = f.fine.unwrap_or(length * um < FINE_BELOW_UM);
            let grasp = f.grasp_px.map(|points_px| grasp_on(&line, points_px, um));
            FibreTruth {
                id: f.id,
                kind: if fine {
                    FibreKind::Fine
                } else {
                    FibreKind::Curved
                },
                role: if fine { Role::Fine } else { Role::Random },
                widths_um: vec![0.0; centreline.len()],
                centreline_px: centreline,
                width_um: 0.0,
                length_um: length * um,
                feret_um: crate::synth::geom::feret_diameter(line.points()) * um,
                curl,
                inside_ring: object,
                touches_ring: false,
                touches_border: false,
                overlaps: Vec::new(),
                blob: blobs[i],
                blob_fibres: blobs.iter().filter(|&&b| b == blobs[i]).count() as u32,
                blob_feret_um: 0.0,
                clearance_um: f64::NAN,
                dim_stretches: Vec::new(),
                kinks: Vec::new(),
                signal: Vec::new(),
                oracle: Oracle {
                    object,
                    excluded: None,
                    status,
                    grasp,
                    margin_deg: None,
                },
            }
        })
        .collect();
    GroundTruth {
        schema: TRUTH_SCHEMA.to_string(),
        seed: 0,
        width: a.width,
        height: a.height,
        um_per_px: um,
        polarity: params.polarity,
        params: params.clone(),
        ring: None,
        fibres,
        specks: Vec::new(),
        near_touching: Vec::new(),
        optics: None,
    }
}

/// The length (px) and curl of a person's polyline `points` as the scoring
/// reads them: the length along the vertices, the curl `L / F_max − 1`
/// with F_max the long side of the smallest rectangle around them; what a
/// suggestion is held to (`annotate::suggest`).
///
/// ```
/// use fibregrasp::annotation::polyline_length_and_curl;
/// // A U: 3 px up, 4 across, 3 down; the rectangle around it is 4 × 3.
/// let (l, curl) = polyline_length_and_curl(&[[0.0, 0.0], [0.0, 3.0], [4.0, 3.0], [4.0, 0.0]]);
/// assert!((l - 10.0).abs() < 1e-9 && (curl - 1.5).abs() < 1e-9);
/// ```
pub fn polyline_length_and_curl(points: &[[f64; 2]]) -> (f64, f64) {
    length_and_curl(&Polyline::new(resample(points)))
}

/// The length and curl of a resampled polyline `line`.
fn length_and_curl(line: &Polyline) -> (f64, f64) {
    let length = line.length();
    let f_max = min_area_rect_long_side(line.points());
    let curl = if f_max > 0.0 {
        length / f_max - 1.0
    } else {
        0.0
    };
    (length, curl)
}

/// Segments up to this long (px) are kept as they are.
const KEEP_BELOW_PX: f64 = 2.0;

/// The vertices inside a `width`×`height` frame (a fibre drawn across the
/// image's border is annotated as far as it is seen).
fn inside_frame(points: &[[f64; 2]], width: u32, height: u32) -> Vec<[f64; 2]> {
    let (w, h) = (width as f64 - 0.5, height as f64 - 0.5);
    points
        .iter()
        .copied()
        .filter(|p| p[0] >= -0.5 && p[1] >= -0.5 && p[0] <= w && p[1] <= h)
        .collect()
}

/// The polyline with vertices added on every segment longer than
/// [`KEEP_BELOW_PX`], so that no two are more than 1 px apart there; a
/// polyline sampled about every pixel (as synthetic truth is) is kept as it is.
fn resample(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(points.len());
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = dist(a, b);
        let n = if d <= KEEP_BELOW_PX {
            1
        } else {
            d.ceil() as usize
        };
        for k in 0..n {
            let t = k as f64 / n as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out.extend(points.last());
    out
}

/// The person's grasp points as a contract grasp: the span is the arc
/// length between their feet on the polyline, the axis from the first to
/// the second.
fn grasp_on(line: &Polyline, points_px: [[f64; 2]; 2], um: f64) -> Grasp {
    let along = |p: [f64; 2]| {
        let pts = line.points();
        let cum = line.cumulative();
        (0..pts.len().saturating_sub(1))
            .map(|k| {
                let (d, t) = point_segment_along(p, pts[k], pts[k + 1]);
                let seg = cum[k + 1] - cum[k];
                (d, cum[k] + t.clamp(0.0, seg))
            })
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map_or(0.0, |(_, s)| s)
    };
    let [b, e] = points_px;
    let mut axis = (e[1] - b[1]).atan2(e[0] - b[0]).to_degrees();
    if axis <= -90.0 {
        axis += 180.0;
    } else if axis > 90.0 {
        axis -= 180.0;
    }
    Grasp {
        points_px,
        span_um: (along(e) - along(b)).abs() * um,
        axis_deg: axis,
        points_stage_um: None,
        table_rotation_deg: None,
    }
}
