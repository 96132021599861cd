//! The analysis' objects as an annotation the person confirms or corrects:
//! what the annotation page shows on an image that has no annotation yet,
//! so that annotating a frame is mostly confirming.
//!
//! Each object becomes one fibre: its skeleton as a polyline along its
//! longest path (a cluster's skeleton branches; the person cuts it), thinned
//! to the vertices needed within [`SIMPLIFY_PX`] so that there are few to
//! look at, its status, and for a graspable one its grasp points. Every
//! fibre is marked unconfirmed (`confirmed: false`) until the person looks
//! at it; the image is not `complete` until the person says so.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use crate::annotation::{AnnotatedFibre, Annotation, Judgement, ANNOTATION_SCHEMA};
use crate::contract::{AnalysisResult, FibreObject, Status};
use crate::geom::point_segment_dist2;

/// Vertices closer than this (px) to the line through their neighbours are
/// left out of a suggested polyline: a skeleton pixel's own jitter.
pub const SIMPLIFY_PX: f64 = 1.0;

/// The annotation the analysis `result` of the image `image` (its file
/// name) suggests.
pub fn suggestion(result: &AnalysisResult, image: &str) -> Annotation {
    let fibres = result
        .objects
        .iter()
        .map(|o| AnnotatedFibre {
            id: o.id,
            polyline_px: polyline_of(o),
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
    fn a_one_pixel_skeleton_gives_a_valid_polyline() {
        let o = FibreObject::new(3, Status::TooShort, [4, 5, 6, 7], 9, vec![[5, 6]]);
        assert_eq!(polyline_of(&o), vec![[4.0, 5.0], [6.0, 7.0]]);
    }
}
