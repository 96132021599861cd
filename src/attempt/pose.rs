//! Where a fibre lies, as attempts compare it: its pose in one frame, and
//! its middle along its length, which moves with the fibre.

use serde::{Deserialize, Serialize};

use crate::contract::{FibreObject, Grasp, Morphology, Status};
use crate::track::Shape;

/// Where a fibre lies in one frame: what the bench needs to grasp it, and
/// what an outcome is judged against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Pose {
    /// The frame it was seen in (the source's `seq`).
    pub seq: u64,
    /// Its status in that frame.
    pub status: Status,
    /// Its pruned skeleton (px), as in the result.
    pub skeleton_px: Vec<[u32; 2]>,
    /// Its middle along its length (px; for a cluster, the mean of its
    /// skeleton pixels): displacements are measured here.
    pub centre_px: [f64; 2],
    /// Direction of its skeleton's principal axis (degrees from +x towards
    /// +y, in (−90, 90]): turns are measured on it.
    pub axis_deg: f64,
    /// Its length (µm), for single fibres.
    pub length_um: Option<f64>,
    /// Its grasp points (with stage coordinates when calibrated), when graspable.
    pub grasp: Option<Grasp>,
    /// Its morphology in that frame (curl index, kinks, widths), for
    /// single fibres: the experiment's record of what was tested. Absent
    /// in older logs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub morphology: Option<Morphology>,
}

impl Pose {
    /// The pose of `object` as seen in frame `seq`.
    pub fn of(object: &FibreObject, seq: u64) -> Pose {
        let shape = shape_of(object);
        Pose {
            seq,
            status: object.status,
            skeleton_px: object.skeleton_px.clone(),
            centre_px: shape.centroid,
            axis_deg: crate::contract::fold_axis_deg(shape.axis_rad.to_degrees()),
            length_um: object.length_um,
            grasp: object.grasp.clone(),
            morphology: object.morphology.clone(),
        }
    }
}

/// Pixels on either side of a skeleton pixel over which the fibre's local
/// direction is taken ([`middle_px`]).
const DIRECTION_REACH: usize = 3;

/// A single fibre's middle along its length (px): the mean of its ordered
/// skeleton pixels, each weighted by the length of fibre it stands for.
///
/// The plain mean of the pixels is not where the fibre lies: an 8-connected
/// skeleton has one pixel per unit of length where the fibre runs along a
/// pixel axis but one per √2 where it runs diagonally, so the plain mean of
/// a curved fibre leans towards its axis-aligned stretches, and moves (by
/// up to 8 px for a 4 mm fibre) when the fibre merely turns with the table.
/// Each pixel stands for the length of the chord through its neighbours
/// `DIRECTION_REACH` away, divided by the steps it spans. For a cluster,
/// whose pixels are not in order, the plain mean.
///
/// ```
/// use fibregrasp::attempt::middle_px;
/// use fibregrasp::contract::{FibreObject, Status};
/// // An L: 100 px along x, then 100 px diagonally, 1 px a step each way:
/// // the same number of pixels, but the diagonal leg is √2 times as long.
/// let mut px: Vec<[u32; 2]> = (0..100).map(|x| [x, 0]).collect();
/// px.extend((1..=100).map(|k| [99 + k, k]));
/// let o = FibreObject::new(0, Status::Graspable, [0, 0, 199, 100], 600, px);
/// let m = middle_px(&o);
/// // Plain mean: y = 25.25; by length, the diagonal leg weighs √2 more.
/// assert!(m[1] > 28.0 && m[1] < 31.0, "{m:?}");
/// ```
pub fn middle_px(object: &FibreObject) -> [f64; 2] {
    let px = &object.skeleton_px;
    let n = px.len();
    if !object.status.is_single_fibre() || n < 2 * DIRECTION_REACH + 1 {
        return Shape::of(object).centroid;
    }
    let at = |i: usize| [px[i][0] as f64, px[i][1] as f64];
    let (mut sum, mut weight) = ([0.0, 0.0], 0.0);
    for i in 0..n {
        let (a, b) = (
            i.saturating_sub(DIRECTION_REACH),
            (i + DIRECTION_REACH).min(n - 1),
        );
        let (p, q) = (at(a), at(b));
        let w = (q[0] - p[0]).hypot(q[1] - p[1]) / (b - a) as f64;
        let c = at(i);
        sum = [sum[0] + w * c[0], sum[1] + w * c[1]];
        weight += w;
    }
    if weight > 0.0 {
        [sum[0] / weight, sum[1] / weight]
    } else {
        Shape::of(object).centroid
    }
}

/// The shape of `object` as attempts compare it: the tracker's, centred on
/// the fibre's [`middle_px`], which moves with the fibre.
pub fn shape_of(object: &FibreObject) -> Shape {
    let mut shape = Shape::of(object);
    shape.centroid = middle_px(object);
    shape
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::Rigid;

    /// A fibre of 330 px bent through 40°, as an 8-connected skeleton, its
    /// centreline moved by `m`.
    fn curved(m: &Rigid) -> FibreObject {
        let (n, bend) = (165, 40f64.to_radians());
        let mut line = vec![[600.0, 700.0]];
        let mut dir = 0.3f64;
        for _ in 0..n {
            dir += bend / n as f64;
            let l = line[line.len() - 1];
            line.push([l[0] + 2.0 * dir.cos(), l[1] + 2.0 * dir.sin()]);
        }
        let line: Vec<[f64; 2]> = line.into_iter().map(|p| m.apply(p)).collect();
        let mut px: Vec<[u32; 2]> = Vec::new();
        for w in line.windows(2) {
            for k in 0..=8 {
                let t = k as f64 / 8.0;
                let p = [
                    (w[0][0] + t * (w[1][0] - w[0][0])).round() as u32,
                    (w[0][1] + t * (w[1][1] - w[0][1])).round() as u32,
                ];
                if px.last() != Some(&p) {
                    px.push(p);
                }
            }
        }
        FibreObject::new(
            0,
            Status::Graspable,
            [0, 0, 1200, 1200],
            3 * px.len() as u32,
            px,
        )
    }

    #[test]
    fn a_fibres_middle_turns_with_it_where_the_mean_of_its_pixels_does_not() {
        let before = curved(&Rigid::IDENTITY);
        let mut worst = [0.0f64, 0.0f64];
        for deg in [-8.0, -3.0, 5.0, 8.0, 20.0, 45.0] {
            let m = Rigid::about(f64::to_radians(deg), [700.0, 800.0], [0.0, 0.0]);
            let after = curved(&m);
            let off = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
            let middle = off(middle_px(&after), m.apply(middle_px(&before)));
            let mean = off(
                Shape::of(&after).centroid,
                m.apply(Shape::of(&before).centroid),
            );
            worst = [worst[0].max(middle), worst[1].max(mean)];
        }
        // Under half a pixel (0.13 measured), against several for the plain
        // mean (8.2).
        assert!(worst[0] < 0.5 && worst[1] > 2.0, "{worst:?}");
    }
}
