//! What the tracker sees of a fibre: a few points along its skeleton, where
//! it lies, measures of its size that do not change when the scene turns,
//! and its footprint (the blob's box and area).
//!
//! The skeleton an object reports depends on its status: a cluster's or an
//! overlap's is its pruned skeleton in scan order, a single fibre's is
//! ordered along it, and the samples kept differ (48 scattered points
//! against 16 along a line). When the same blob's status flips between
//! frames (a cluster whose Feret diameter is near L_max, a crossing whose
//! branch point comes and goes) its shape can change more than a fibre
//! drifts in a frame. Its footprint does not: the box and the area are
//! the blob's pixels, whatever was decided about them
//! ([`Footprint::distance`]).

use super::motion::Rigid;
use crate::contract::FibreObject;
use crate::geom::{dist2, point_segment_dist2};

/// Skeleton points kept of a single fibre, whose skeleton is ordered: the
/// distance is taken to the polyline through them, and for a 4 mm fibre
/// (364 px, 24 px between samples) bent by up to 50° that polyline strays
/// from the skeleton by under 0.2 px.
pub const SAMPLES_ORDERED: usize = 16;
/// Skeleton points kept of a cluster, whose skeleton is not ordered: the
/// distance is taken to the nearest point, so they must lie closer together.
pub const SAMPLES_UNORDERED: usize = 48;

/// Largest difference (px) of a box edge between two frames for a blob to
/// be the same footprint: a fibre drifts well under a pixel a frame, and an
/// edge pixel comes and goes with the threshold's noise.
pub const FOOTPRINT_EDGE_PX: f64 = 2.0;

/// Largest relative difference of the area for the same footprint.
pub const FOOTPRINT_AREA: f64 = 0.1;

/// Largest turn of the scene (degrees) across which footprints are
/// compared: a box turned is not the box of the turned blob.
pub const FOOTPRINT_TURN_DEG: f64 = 0.5;

/// A blob's footprint: its bounding box (px, moved with the scene as
/// predicted) and its area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// `[x_min, y_min, x_max, y_max]`, px.
    pub bbox: [f64; 4],
    /// Pixels of the blob.
    pub area_px: f64,
}

impl Footprint {
    /// How far apart two footprints are (px): the mean difference of their
    /// box edges, when every edge is within [`FOOTPRINT_EDGE_PX`] and the
    /// areas within [`FOOTPRINT_AREA`]; else `None` (not the same blob).
    ///
    /// ```
    /// use fibregrasp::track::shape::Footprint;
    /// let a = Footprint { bbox: [862.0, 1169.0, 1101.0, 1589.0], area_px: 9000.0 };
    /// let b = Footprint { bbox: [863.0, 1169.0, 1101.0, 1590.0], area_px: 9100.0 };
    /// assert_eq!(a.distance(&b), Some(0.5));
    /// let moved = Footprint { bbox: [866.0, 1169.0, 1105.0, 1589.0], ..a };
    /// assert_eq!(a.distance(&moved), None);
    /// ```
    pub fn distance(&self, other: &Footprint) -> Option<f64> {
        let big = self.area_px.max(other.area_px);
        if (self.area_px - other.area_px).abs() > FOOTPRINT_AREA * big {
            return None;
        }
        let mut sum = 0.0;
        for k in 0..4 {
            let d = (self.bbox[k] - other.bbox[k]).abs();
            if d > FOOTPRINT_EDGE_PX {
                return None;
            }
            sum += d;
        }
        Some(sum / 4.0)
    }
}

/// A fibre as the tracker compares it.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// Up to [`SAMPLES_ORDERED`] (or [`SAMPLES_UNORDERED`]) skeleton points, pixels; for single fibres in order
    /// from one end to the other (the polyline through them is the fibre).
    pub samples: Vec<[f64; 2]>,
    /// Whether `samples` is ordered along the fibre (single fibres), so that
    /// distances are taken to the polyline rather than to the points.
    pub ordered: bool,
    /// Mean of the skeleton pixels.
    pub centroid: [f64; 2],
    /// Direction of the principal axis of the skeleton pixels, radians
    /// (meaningful modulo π).
    pub axis_rad: f64,
    /// Extent of the skeleton along its principal axis, px (turn-invariant).
    pub major_px: f64,
    /// Extent across the principal axis, px (turn-invariant).
    pub minor_px: f64,
    /// The blob's footprint, while it can be compared: `None` once the
    /// scene turned since it was seen.
    pub footprint: Option<Footprint>,
}

impl Shape {
    /// The shape of an analysed object, from its skeleton (or, if the
    /// skeleton is empty, the centre of its bounding box).
    pub fn of(object: &FibreObject) -> Shape {
        let b = object.bbox_px;
        let footprint = Some(Footprint {
            bbox: [b[0] as f64, b[1] as f64, b[2] as f64, b[3] as f64],
            area_px: object.area_px as f64,
        });
        let pts = &object.skeleton_px;
        if pts.is_empty() {
            let b = object.bbox_px;
            let c = [
                (b[0] as f64 + b[2] as f64) / 2.0,
                (b[1] as f64 + b[3] as f64) / 2.0,
            ];
            return Shape {
                samples: vec![c],
                ordered: false,
                centroid: c,
                axis_rad: 0.0,
                major_px: b[2].saturating_sub(b[0]) as f64,
                minor_px: b[3].saturating_sub(b[1]) as f64,
                footprint,
            };
        }
        let n = pts.len() as f64;
        let (mut sx, mut sy) = (0.0, 0.0);
        for p in pts {
            sx += p[0] as f64;
            sy += p[1] as f64;
        }
        let c = [sx / n, sy / n];
        let (mut cxx, mut cyy, mut cxy) = (0.0, 0.0, 0.0);
        for p in pts {
            let (dx, dy) = (p[0] as f64 - c[0], p[1] as f64 - c[1]);
            cxx += dx * dx;
            cyy += dy * dy;
            cxy += dx * dy;
        }
        let axis = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        let (s, co) = axis.sin_cos();
        let (mut lo, mut hi, mut lo2, mut hi2) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in pts {
            let (dx, dy) = (p[0] as f64 - c[0], p[1] as f64 - c[1]);
            let along = dx * co + dy * s;
            let across = -dx * s + dy * co;
            lo = lo.min(along);
            hi = hi.max(along);
            lo2 = lo2.min(across);
            hi2 = hi2.max(across);
        }
        let k = pts.len();
        let ordered = object.status.is_single_fibre();
        let keep = if ordered {
            SAMPLES_ORDERED
        } else {
            SAMPLES_UNORDERED
        };
        let samples = if k <= keep {
            pts.iter().map(|p| [p[0] as f64, p[1] as f64]).collect()
        } else {
            // Evenly spread indices, both ends included.
            (0..keep)
                .map(|i| {
                    let p = pts[i * (k - 1) / (keep - 1)];
                    [p[0] as f64, p[1] as f64]
                })
                .collect()
        };
        Shape {
            samples,
            ordered,
            centroid: c,
            axis_rad: axis,
            major_px: hi - lo,
            minor_px: hi2 - lo2,
            footprint,
        }
    }

    /// The shape moved by `m`.
    pub fn moved(&self, m: &Rigid) -> Shape {
        Shape {
            samples: self.samples.iter().map(|&p| m.apply(p)).collect(),
            ordered: self.ordered,
            centroid: m.apply(self.centroid),
            axis_rad: self.axis_rad + m.angle_rad,
            major_px: self.major_px,
            minor_px: self.minor_px,
            // Shifted with the scene; across a turn, not comparable.
            footprint: self
                .footprint
                .filter(|_| m.angle_deg().abs() <= FOOTPRINT_TURN_DEG)
                .map(|f| {
                    let b = f.bbox;
                    let c = [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0];
                    let to = m.apply(c);
                    let (dx, dy) = (to[0] - c[0], to[1] - c[1]);
                    Footprint {
                        bbox: [b[0] + dx, b[1] + dy, b[2] + dx, b[3] + dy],
                        area_px: f.area_px,
                    }
                }),
        }
    }

    /// How far apart the two blobs' footprints are (px), when both are
    /// known and they are the same blob's ([`Footprint::distance`]).
    pub fn footprint_distance(&self, other: &Shape) -> Option<f64> {
        self.footprint?.distance(other.footprint.as_ref()?)
    }

    /// Whether the principal axis is well defined (the skeleton is clearly
    /// longer than wide), so that the axis can suggest a rotation.
    pub fn is_elongated(&self) -> bool {
        self.major_px >= 2.0 * self.minor_px.max(2.0)
    }

    /// Whether `other` could be this fibre seen again, by size alone
    /// (extents agree within 20 %, or a few pixels for small ones).
    pub fn similar_size(&self, other: &Shape) -> bool {
        let close = |a: f64, b: f64, rel: f64| (a - b).abs() <= (rel * a.max(b)).max(6.0);
        close(self.major_px, other.major_px, 0.2) && close(self.minor_px, other.minor_px, 0.35)
    }

    /// Whether `other` could be this fibre seen again, by size and, for
    /// elongated fibres, direction (within 20°, modulo a half turn).
    pub fn looks_like(&self, other: &Shape) -> bool {
        if !self.similar_size(other) {
            return false;
        }
        if !(self.is_elongated() && other.is_elongated()) {
            return true;
        }
        let d = (self.axis_rad - other.axis_rad).rem_euclid(std::f64::consts::PI);
        d.min(std::f64::consts::PI - d) <= 20f64.to_radians()
    }

    /// Distance from `p` to the fibre: to the polyline through the samples
    /// when ordered, else to the nearest sample.
    pub fn distance_to(&self, p: [f64; 2]) -> f64 {
        let s = &self.samples;
        let d2 = if !self.ordered || s.len() < 2 {
            s.iter().map(|&q| dist2(q, p)).fold(f64::INFINITY, f64::min)
        } else {
            s.windows(2)
                .map(|w| point_segment_dist2(p, w[0], w[1]))
                .fold(f64::INFINITY, f64::min)
        };
        d2.sqrt()
    }

    /// How far apart two fibres lie: the mean of the distances from each
    /// one's samples to the other (symmetric, so a short fibre lying along a
    /// long one is not "the same").
    ///
    /// ```
    /// use fibregrasp::contract::{FibreObject, Status};
    /// use fibregrasp::track::Shape;
    /// let fibre = |dy: u32| {
    ///     let skeleton = (0..100).map(|x| [x, dy]).collect();
    ///     FibreObject::new(0, Status::Graspable, [0, dy, 99, dy], 300, skeleton)
    /// };
    /// let d = Shape::of(&fibre(10)).distance(&Shape::of(&fibre(13)));
    /// assert!((d - 3.0).abs() < 1e-9);
    /// ```
    pub fn distance(&self, other: &Shape) -> f64 {
        self.distance_within(other, f64::INFINITY)
            .unwrap_or(f64::INFINITY)
    }

    /// [`Shape::distance`] if it is below `limit`, else `None` (found out
    /// early: most pairs compared are not the same fibre).
    pub fn distance_within(&self, other: &Shape, limit: f64) -> Option<f64> {
        let one_way = |a: &Shape, b: &Shape, budget: f64| {
            let mut sum = 0.0;
            for &p in &a.samples {
                sum += b.distance_to(p);
                if sum > budget {
                    return None;
                }
            }
            Some(sum / a.samples.len() as f64)
        };
        // 0.5·(ma + mb) < limit needs ma < 2·limit, then mb < 2·limit − ma.
        let ma = one_way(self, other, 2.0 * limit * self.samples.len() as f64)?;
        let mb = one_way(other, self, (2.0 * limit - ma) * other.samples.len() as f64)?;
        let d = 0.5 * (ma + mb);
        (d < limit).then_some(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::Status;

    fn object(status: Status, skeleton: Vec<[u32; 2]>) -> FibreObject {
        FibreObject::new(0, status, [0, 0, 0, 0], 0, skeleton)
    }

    #[test]
    fn extents_do_not_change_when_the_fibre_turns() {
        let straight = object(
            Status::Graspable,
            (0..200).map(|x| [x + 100, 300]).collect(),
        );
        // The same 200 px fibre at 45°: 142 diagonal pixel steps.
        let diagonal = object(
            Status::Graspable,
            (0..142).map(|i| [100 + i, 300 + i]).collect(),
        );
        let (a, b) = (Shape::of(&straight), Shape::of(&diagonal));
        assert!((a.major_px - 199.0).abs() < 1e-9);
        assert!((b.major_px - 141.0 * 2f64.sqrt()).abs() < 1e-6);
        assert!(a.similar_size(&b));
        assert!((b.axis_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
        assert!(a.is_elongated());
    }

    #[test]
    fn a_fibre_looks_like_itself_turned_a_little_or_half_around() {
        let a = Shape::of(&object(
            Status::Graspable,
            (0..200).map(|x| [x + 100, 300]).collect(),
        ));
        let turn = |deg: f64| a.moved(&Rigid::about(deg.to_radians(), a.centroid, [0.0, 0.0]));
        assert!(a.looks_like(&turn(15.0)));
        assert!(a.looks_like(&turn(180.0)));
        assert!(a.looks_like(&turn(-170.0)));
        assert!(!a.looks_like(&turn(40.0)));
        assert!(!a.looks_like(&turn(90.0)));
        let short = Shape::of(&object(
            Status::Graspable,
            (0..120).map(|x| [x + 100, 300]).collect(),
        ));
        assert!(!a.looks_like(&short));
    }

    #[test]
    fn samples_keep_both_ends_in_order() {
        let o = object(Status::TooClose, (0..300).map(|x| [x, 7]).collect());
        let s = Shape::of(&o);
        assert_eq!(s.samples.len(), SAMPLES_ORDERED);
        assert_eq!(s.samples[0], [0.0, 7.0]);
        assert_eq!(s.samples[SAMPLES_ORDERED - 1], [299.0, 7.0]);
        assert!(s.ordered);
        let cluster = Shape::of(&object(Status::TooLong, o.skeleton_px.clone()));
        assert!(!cluster.ordered);
        assert_eq!(cluster.samples.len(), SAMPLES_UNORDERED);
    }

    #[test]
    fn a_short_fibre_along_a_long_one_is_far_from_it() {
        let long = Shape::of(&object(
            Status::Graspable,
            (0..300).map(|x| [x, 50]).collect(),
        ));
        let short = Shape::of(&object(
            Status::Graspable,
            (0..100).map(|x| [x, 50]).collect(),
        ));
        let default_match = crate::track::TrackingParams::default()
            .to_pixels(11.0)
            .match_distance;
        assert!(long.distance(&short) > default_match);
        assert_eq!(long.distance(&long), 0.0);
    }

    #[test]
    fn an_empty_skeleton_falls_back_to_the_box() {
        let mut o = object(Status::TooLong, vec![]);
        o.bbox_px = [10, 20, 30, 60];
        let s = Shape::of(&o);
        assert_eq!(s.centroid, [20.0, 40.0]);
        assert_eq!(s.samples.len(), 1);
    }
}
