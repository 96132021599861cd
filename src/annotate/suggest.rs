//! The analysis' objects as an annotation the person confirms or corrects:
//! what the annotation page shows on an image that has no annotation yet,
//! so that annotating a frame is mostly confirming.
//!
//! Each object becomes one fibre: a polyline, its status, and for a
//! graspable one its grasp points. The polyline of a single fibre (an
//! object the analysis measured, with a `length_um`) is the analysis' own
//! centreline, tip to tip: the sub-pixel centreline extended to the tips
//! that `length_um` is the length of. So a person who accepts it unchanged
//! annotates the length and curl the analysis measured, as `eval
//! --annotations` reads them from a polyline
//! ([`crate::annotation::polyline_length_and_curl`]). It is thinned only as
//! far as that reading stays the same: the fewest vertices, by
//! Douglas–Peucker at the largest of [`THIN_TOLERANCES_PX`] that keeps its
//! length within [`KEEP_LENGTH`] and its curl within [`KEEP_CURL`] of the
//! whole centreline's, or else every vertex.
//!
//! Every other object (a cluster, overlapping fibres, a fibre decided
//! before it was measured) has no such centreline: its polyline is its
//! skeleton's longest path (a cluster's skeleton branches; the person
//! cuts it), thinned to the vertices needed within [`SIMPLIFY_PX`].
//!
//! The centrelines come beside the result
//! ([`crate::analysis::analyze_with_centrelines`]), not in it: the result's
//! document is what the bench and the live page read a frame at a time, and
//! a centreline of every fibre would multiply its size for the one reader
//! that needs them. Every fibre is marked unconfirmed (`confirmed: false`)
//! until the person looks at it; the image is not `complete` until the
//! person says so.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use crate::analysis::Centrelines;
use crate::annotation::{
    polyline_length_and_curl, AnnotatedFibre, Annotation, Judgement, ANNOTATION_SCHEMA,
};
use crate::contract::{AnalysisResult, FibreObject, Status};
use crate::geom::point_segment_dist2;

/// Vertices closer than this (px) to the line through their neighbours are
/// left out of a suggested skeleton's polyline: a skeleton pixel's own
/// jitter.
pub const SIMPLIFY_PX: f64 = 1.0;

/// The tolerances (px) a single fibre's centreline is thinned with, the
/// largest tried first: the first whose polyline keeps the centreline's
/// length and curl is taken.
pub const THIN_TOLERANCES_PX: [f64; 4] = [0.1, 0.05, 0.02, 0.01];

/// The largest change of length, relative, that thinning a centreline may
/// make: a hundredth of the 0.01 % to which accepting it scores as the
/// analysis measured.
pub const KEEP_LENGTH: f64 = 1e-6;

/// The largest change of curl that thinning a centreline may make.
pub const KEEP_CURL: f64 = 1e-5;

/// The annotation the analysis `result` of the image `image` (its file
/// name) suggests, with the `centrelines` the analysis gave beside it (by
/// object id; an object without one is suggested by its skeleton).
pub fn suggestion(result: &AnalysisResult, centrelines: &Centrelines, image: &str) -> Annotation {
    let fibres = result
        .objects
        .iter()
        .map(|o| AnnotatedFibre {
            id: o.id,
            polyline_px: match centrelines.get(o.id as usize) {
                Some(Some(line)) if line.len() >= 2 && o.length_um.is_some() => thinned(line),
                _ => polyline_of(o),
            },
            status: Judgement::Object(o.status),
            grasp_px: match o.status {
                Status::Graspable => o.grasp.as_ref().map(|g| g.points_px),
                _ => None,
            },
            group: None,
            fine: None,
            confirmed: Some(false),
            extra: Default::default(),
        })
        .collect();
    Annotation {
        schema: ANNOTATION_SCHEMA.to_string(),
        image: image.to_string(),
        width: result.width,
        height: result.height,
        um_per_px: Some(result.um_per_px),
        annotator: None,
        complete: false,
        fibres,
        extra: Default::default(),
    }
}

/// A single fibre's `centreline` with the fewest vertices that keep its
/// length and curl as the scoring reads them (see the module's header).
fn thinned(centreline: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let (length, curl) = polyline_length_and_curl(centreline);
    THIN_TOLERANCES_PX
        .iter()
        .map(|&t| simplify(centreline, t))
        .find(|line| {
            let (l, c) = polyline_length_and_curl(line);
            (l - length).abs() <= KEEP_LENGTH * length && (c - curl).abs() <= KEEP_CURL
        })
        .unwrap_or_else(|| centreline.to_vec())
}

/// The object's skeleton as a polyline from one end of its longest path to
/// the other, simplified; the box's diagonal for a skeleton of one pixel.
fn polyline_of(o: &FibreObject) -> Vec<[f64; 2]> {
    let path = longest_path(&o.skeleton_px);
    if path.len() < 2 {
        let [x0, y0, x1, y1] = o.bbox_px;
        return vec![[x0 as f64, y0 as f64], [x1 as f64, y1 as f64]];
    }
    let points: Vec<[f64; 2]> = path.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
    simplify(&points, SIMPLIFY_PX)
}

/// The longest of the shortest paths between skeleton pixels (8-connected,
/// a diagonal step weighing about √2: 7 against 5), found by two searches:
/// from any pixel to the farthest, and from that one to the farthest again.
/// Exact on a tree, the skeleton of a single fibre; along the main branch of
/// a cluster.
fn longest_path(pixels: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let Some(&first) = pixels.first() else {
        return Vec::new();
    };
    let index: HashMap<[u32; 2], usize> = pixels.iter().enumerate().map(|(i, &p)| (p, i)).collect();
    let farthest = |from: usize| {
        let mut cost = vec![u64::MAX; pixels.len()];
        let mut parent = vec![usize::MAX; pixels.len()];
        let mut queue = BinaryHeap::from([Reverse((0u64, from))]);
        cost[from] = 0;
        parent[from] = from;
        while let Some(Reverse((c, i))) = queue.pop() {
            if c > cost[i] {
                continue;
            }
            let [x, y] = pixels[i];
            for (dx, dy) in (-1i64..=1).flat_map(|dy| (-1i64..=1).map(move |dx| (dx, dy))) {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if (dx, dy) == (0, 0) || nx < 0 || ny < 0 {
                    continue;
                }
                let Some(&n) = index.get(&[nx as u32, ny as u32]) else {
                    continue;
                };
                let step = if dx != 0 && dy != 0 { 7 } else { 5 };
                if c + step < cost[n] {
                    cost[n] = c + step;
                    parent[n] = i;
                    queue.push(Reverse((c + step, n)));
                }
            }
        }
        let last = (0..pixels.len())
            .filter(|&i| cost[i] != u64::MAX)
            .max_by_key(|&i| cost[i])
            .unwrap_or(from);
        (last, parent)
    };
    let (a, _) = farthest(index[&first]);
    let (b, parent) = farthest(a);
    let mut path = vec![pixels[b]];
    let mut i = b;
    while i != a {
        i = parent[i];
        path.push(pixels[i]);
    }
    path
}

/// Douglas–Peucker: the vertices of `points` needed so that none left out
/// lies farther than `tolerance` from the simplified line; the ends are kept.
fn simplify(points: &[[f64; 2]], tolerance: f64) -> Vec<[f64; 2]> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut spans = vec![(0, points.len() - 1)];
    let t2 = tolerance * tolerance;
    while let Some((a, b)) = spans.pop() {
        let far = (a + 1..b)
            .map(|k| (k, point_segment_dist2(points[k], points[a], points[b])))
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((k, d2)) = far {
            if d2 > t2 {
                keep[k] = true;
                spans.push((a, k));
                spans.push((k, b));
            }
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(&p, k)| k.then_some(p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bent_skeleton_becomes_its_corner_points_whatever_their_order() {
        // An L: (0,0)..(10,0) then (10,1)..(10,8), listed out of order.
        let mut pixels: Vec<[u32; 2]> = (0..=10).map(|x| [x, 0]).collect();
        pixels.extend((1..=8).map(|y| [10, y]));
        pixels.reverse();
        pixels.swap(3, 12);
        let o = FibreObject::new(0, Status::TooShort, [0, 0, 10, 8], 19, pixels);
        let line = polyline_of(&o);
        assert_eq!(line.len(), 3, "{line:?}");
        let ends = [line[0], line[2]];
        assert!(
            ends.contains(&[0.0, 0.0]) && ends.contains(&[10.0, 8.0]),
            "{line:?}"
        );
        // The corner, or the pixel before it the diagonal step leaves from.
        assert!(line[1] == [10.0, 0.0] || line[1] == [9.0, 0.0], "{line:?}");
    }

    #[test]
    fn a_branch_is_left_out_of_the_longest_path() {
        // A line of 21 pixels with a 3-pixel spur in its middle.
        let mut pixels: Vec<[u32; 2]> = (0..=20).map(|x| [x, 5]).collect();
        pixels.extend((2..=4).map(|y| [10, y]));
        let path = longest_path(&pixels);
        assert_eq!(path.len(), 21);
        assert!(path.iter().all(|p| p[1] == 5));
    }

    #[test]
    fn a_measured_fibre_is_suggested_as_its_centreline_thinned_without_changing_its_length_or_curl()
    {
        // A fibre bent as gently as most are: an arc of radius 30 000 px
        // over 300 px, a vertex every 0.5 px.
        let centreline: Vec<[f64; 2]> = (0..=600)
            .map(|k| {
                let a = k as f64 / 60_000.0;
                [30_000.0 * a.sin(), 30_000.0 * (1.0 - a.cos())]
            })
            .collect();
        let mut fibre = FibreObject::new(0, Status::Graspable, [0, 0, 300, 2], 900, vec![]);
        fibre.length_um = Some(160.0);
        let cluster = FibreObject::new(
            1,
            Status::Overlapping,
            [0, 0, 10, 10],
            50,
            vec![[0, 0], [1, 1]],
        );
        let result = AnalysisResult {
            schema: crate::contract::SCHEMA.to_string(),
            width: 400,
            height: 100,
            um_per_px: 1.0,
            params: serde_json::Value::Null,
            ring: None,
            objects: vec![fibre, cluster],
            timing_ms: Default::default(),
            width_reference: None,
        };
        let a = suggestion(&result, &vec![Some(centreline.clone()), None], "x.png");
        let line = &a.fibres[0].polyline_px;
        assert!(line.len() < centreline.len() / 4, "{} vertices", line.len());
        assert_eq!(line.first(), centreline.first());
        assert_eq!(line.last(), centreline.last());
        let (l0, c0) = polyline_length_and_curl(&centreline);
        let (l, c) = polyline_length_and_curl(line);
        assert!((l - l0).abs() <= KEEP_LENGTH * l0, "{l} vs {l0}");
        assert!((c - c0).abs() <= KEEP_CURL, "{c} vs {c0}");
        // A tight bend (radius 80 px) keeps every vertex: no thinning
        // keeps its length within KEEP_LENGTH.
        let bent: Vec<[f64; 2]> = (0..=320)
            .map(|k| {
                let a = k as f64 / 160.0;
                [100.0 + 80.0 * a.cos(), 100.0 + 80.0 * a.sin()]
            })
            .collect();
        assert_eq!(thinned(&bent), bent);
        // The object without a centreline keeps its skeleton.
        let mut skeleton = a.fibres[1].polyline_px.clone();
        skeleton.sort_by(|p, q| p.partial_cmp(q).unwrap());
        assert_eq!(skeleton, vec![[0.0, 0.0], [1.0, 1.0]]);
    }

    #[test]
    fn a_one_pixel_skeleton_gives_a_valid_polyline() {
        let o = FibreObject::new(3, Status::TooShort, [4, 5, 6, 7], 9, vec![[5, 6]]);
        assert_eq!(polyline_of(&o), vec![[4.0, 5.0], [6.0, 7.0]]);
    }
}
