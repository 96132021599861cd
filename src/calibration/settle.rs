//! What a calibration reads of a frame, and when a stage position has
//! settled: each fibre's point in a result, and the fibres that keep still
//! over a few consecutive frames after a move, with their mean points.
//!
//! A fibre's point is the centroid of its pruned skeleton (`skeleton_px`):
//! it moves with the fibre, exists for every object, and averages a hundred
//! or more pixels, so it is sub-pixel even though each pixel is whole. Its
//! noise comes mostly from the skeleton's ends (a pixel more or less at one
//! end moves it by half a pixel along the fibre), and the mean over the
//! frames of a position takes out the part the sensor noise changes.

use crate::contract::AnalysisResult;
use crate::mat2::Mat2;

/// Skeletons shorter than this (px) are left out: their centroid jumps.
pub const MIN_SKELETON_PX: usize = 20;

/// The weight of a point along its fibre against across it: the inverse
/// ratio of their variances. Measured on the simulated camera (scenes of
/// 1024×800 px at 11 µm/px, each fibre's centroid over three frames at five
/// stage positions, against the true map): 0.35–0.45 px root mean square
/// along the fibre, 0.02–0.06 px across, so about (1/8)².
pub const ALONG_WEIGHT: f64 = 1.0 / 64.0;

/// A fibre as seen at one stage position: where, and how long.
#[derive(Debug, Clone, PartialEq)]
pub struct FibreSeen {
    /// Its point (px): the centroid of its skeleton, or the mean of those
    /// over the frames of a position.
    pub px: [f64; 2],
    /// Skeleton pixels, to tell fibres apart when matching.
    pub length_px: f64,
    /// The direction of the skeleton's principal axis (a unit vector) when
    /// the skeleton is elongated (its spread across under a tenth of its
    /// spread along), else `None`: along it the point is less sure.
    pub axis: Option<[f64; 2]>,
    /// Its `track_id` in the (first) frame, for the operator's reading.
    pub track_id: Option<u64>,
}

impl FibreSeen {
    /// How sure its point is by direction, for the fit
    /// ([`Sighting::weight`](super::fit::Sighting::weight)): 1 across the
    /// fibre, [`ALONG_WEIGHT`] along it; `ALONG_WEIGHT` every way when it is
    /// not elongated.
    pub fn weight(&self) -> Mat2 {
        match self.axis {
            Some([c, s]) => {
                let (a, n) = (ALONG_WEIGHT, 1.0);
                [
                    [a * c * c + n * s * s, (a - n) * c * s],
                    [(a - n) * c * s, a * s * s + n * c * c],
                ]
            }
            None => [[ALONG_WEIGHT, 0.0], [0.0, ALONG_WEIGHT]],
        }
    }
}

/// Whether two fibres are of about the same length (a fifth, or 4 px).
pub fn similar_length(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.2 * a.max(b) + 4.0
}

/// The fibres of a result with a skeleton long enough to follow.
pub fn fibres_of(result: &AnalysisResult) -> Vec<FibreSeen> {
    result
        .objects
        .iter()
        .filter(|o| o.skeleton_px.len() >= MIN_SKELETON_PX)
        .map(|o| {
            let n = o.skeleton_px.len() as f64;
            let (sx, sy) = o
                .skeleton_px
                .iter()
                .fold((0.0, 0.0), |(x, y), p| (x + p[0] as f64, y + p[1] as f64));
            let c = [sx / n, sy / n];
            FibreSeen {
                px: c,
                length_px: n,
                axis: elongation_axis(&o.skeleton_px, c),
                track_id: o.track_id,
            }
        })
        .collect()
}

/// The principal axis ([`crate::mat2::principal_axis`] of their scatter)
/// of `points` about their centroid `c`, when they spread along it ten
/// times more than across (variance ratio).
fn elongation_axis(points: &[[u32; 2]], c: [f64; 2]) -> Option<[f64; 2]> {
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] as f64 - c[0], p[1] as f64 - c[1]);
        xx += dx * dx;
        xy += dx * dy;
        yy += dy * dy;
    }
    let tr = xx + yy;
    let disc = ((xx - yy).powi(2) / 4.0 + xy * xy).sqrt();
    let (big, small) = (tr / 2.0 + disc, tr / 2.0 - disc);
    if !(big > 0.0 && small < 0.1 * big) {
        return None;
    }
    Some(crate::mat2::principal_axis([[xx, xy], [xy, yy]]))
}

/// The fibres steady over `frames` (consecutive frames at one position):
/// those of the first frame found in every other (the nearest of similar
/// length within `2·settle_px`), none of whose points is further than
/// `settle_px` from their mean; each with that mean. `Err` with how many
/// were steady out of how many when fewer than half of the first frame's
/// fibres (or none) are: the stage, or the scene, is still moving.
pub fn steady(frames: &[Vec<FibreSeen>], settle_px: f64) -> Result<Vec<FibreSeen>, (usize, usize)> {
    let Some((first, rest)) = frames.split_first() else {
        return Err((0, 0));
    };
    let mut out = Vec::new();
    for f in first {
        let mut points = vec![f.px];
        let mut length = f.length_px;
        for frame in rest {
            let near = frame
                .iter()
                .filter(|g| similar_length(f.length_px, g.length_px))
                .map(|g| (crate::geom::dist(f.px, g.px), g))
                .filter(|(d, _)| *d <= 2.0 * settle_px)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match near {
                Some((_, g)) => {
                    points.push(g.px);
                    length += g.length_px;
                }
                None => break,
            }
        }
        if points.len() < frames.len() {
            continue;
        }
        let n = points.len() as f64;
        let mean = points
            .iter()
            .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
        if points
            .iter()
            .all(|p| crate::geom::dist(*p, mean) <= settle_px)
        {
            out.push(FibreSeen {
                px: mean,
                length_px: length / n,
                axis: f.axis,
                track_id: f.track_id,
            });
        }
    }
    if out.is_empty() || 2 * out.len() < first.len() {
        return Err((out.len(), first.len()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Status};

    fn seen(x: f64, y: f64, len: f64) -> FibreSeen {
        FibreSeen {
            px: [x, y],
            length_px: len,
            axis: None,
            track_id: None,
        }
    }

    #[test]
    fn a_fibres_point_is_its_skeletons_centroid() {
        let mut r = crate::analysis::analyze(
            &image::GrayImage::new(8, 8),
            &crate::analysis::params::AnalysisParams::default(),
        );
        let line: Vec<[u32; 2]> = (10..40).map(|x| [x, 7]).collect();
        let mut o = FibreObject::new(0, Status::TooShort, [10, 7, 39, 7], 30, line);
        o.track_id = Some(4);
        r.objects = vec![
            o,
            FibreObject::new(1, Status::TooShort, [0, 0, 3, 0], 4, vec![[0, 0], [3, 0]]),
        ];
        let f = fibres_of(&r);
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(
            (f[0].px, f[0].length_px, f[0].track_id),
            ([24.5, 7.0], 30.0, Some(4))
        );
        let axis = f[0].axis.unwrap();
        assert!(
            (axis[0].abs() - 1.0).abs() < 1e-12 && axis[1].abs() < 1e-12,
            "{axis:?}"
        );
        // Along x it is less sure than across.
        assert_eq!(f[0].weight(), [[ALONG_WEIGHT, 0.0], [0.0, 1.0]]);
    }

    #[test]
    fn still_fibres_are_steady_and_averaged() {
        let frames = vec![
            vec![seen(100.0, 100.0, 80.0), seen(300.0, 50.0, 120.0)],
            vec![seen(300.4, 50.0, 118.0), seen(100.2, 100.0, 80.0)],
            vec![seen(100.1, 99.7, 82.0), seen(299.8, 50.3, 121.0)],
        ];
        let s = steady(&frames, 1.0).unwrap();
        assert_eq!(s.len(), 2);
        assert!((s[0].px[0] - 100.1).abs() < 1e-9 && (s[0].px[1] - 99.9).abs() < 1e-9);
        assert!((s[1].px[0] - 300.066_666_666_666_7).abs() < 1e-9);
    }

    #[test]
    fn a_scene_still_moving_is_not_settled() {
        // Everything moved 5 px between the frames: the stage was moving.
        let frames = vec![
            vec![seen(100.0, 100.0, 80.0), seen(300.0, 50.0, 120.0)],
            vec![seen(105.0, 100.0, 80.0), seen(305.0, 50.0, 120.0)],
        ];
        assert_eq!(steady(&frames, 1.0), Err((0, 2)));
        // One of three still is not enough; a fibre that jitters by more
        // than settle_px is left out.
        let frames = vec![
            vec![
                seen(0.0, 0.0, 50.0),
                seen(100.0, 0.0, 50.0),
                seen(200.0, 0.0, 50.0),
            ],
            vec![
                seen(0.0, 0.0, 50.0),
                seen(102.2, 0.0, 50.0),
                seen(209.0, 0.0, 50.0),
            ],
        ];
        assert_eq!(steady(&frames, 1.0), Err((1, 3)));
        assert_eq!(steady(&[], 1.0), Err((0, 0)));
        // A fibre of another length in the same place is another fibre.
        let frames = vec![vec![seen(0.0, 0.0, 50.0)], vec![seen(0.0, 0.0, 120.0)]];
        assert_eq!(steady(&frames, 1.0), Err((0, 1)));
    }
}
