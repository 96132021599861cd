//! The per-blob passes on their own, on tiny drawn blobs: what each blob's
//! inspection decides, before the whole image's passes number the objects
//! and name the neighbours.

use image::GrayImage;

use super::*;
use crate::analysis::grasp::GraspRules;
use crate::analysis::image_passes::{binarise, label};
use crate::analysis::label::Labelling;
use crate::analysis::params::AnalysisParams;
use crate::contract::Rule;
use crate::synth::draw::{arc, draw_fibre};

/// µm per pixel of the default parameters.
const UM: f64 = 11.0;

/// A dark image with bright fibres drawn on it, each `(start, angle°,
/// length px, width px)`.
fn drawn(w: u32, h: u32, fibres: &[([f64; 2], f64, f64, f64)]) -> GrayImage {
    let mut img = GrayImage::from_pixel(w, h, image::Luma([12]));
    for &(start, angle, len, width) in fibres {
        draw_fibre(&mut img, &arc(start, angle, 0.0, len), width, 200);
    }
    img
}

/// The image's blobs labelled as the whole image's passes label them, and
/// the blob at pixel `at` inspected with the default parameters: its
/// Feret diameter decides `too_long` as the trash pass does. `divided`: the
/// blob is a part of a division along a valley.
fn inspect_at(img: &GrayImage, at: [f64; 2], divided: bool) -> (Inspected, Labelling) {
    let params = AnalysisParams::default();
    let pp = params.to_pixels();
    let bin = binarise(img, &pp, None);
    let lab = label(&bin, None);
    let parts = vec![divided; lab.blobs.len()];
    let ctx = BlobContext {
        lab: &lab,
        grey: &bin.grey,
        pp: &pp,
        background: bin.background,
        level: bin.t as f64,
        rules: GraspRules::from_params(&pp),
        um_per_px: params.um_per_px,
        params: &params,
        divided: &parts,
    };
    let b = ctx.blob_at(at[0], at[1]).expect("a blob at the point");
    let hull = geometry::blob_hull(&lab, b);
    let feret = geometry::diameter(&hull) + PIXEL_EXTENT;
    let too_long = (feret > pp.l_max).then_some(feret);
    let ins = inspect(&ctx, b, &hull, too_long, &mut Stopwatch::new());
    (ins, lab)
}

fn rule(ins: &Inspected) -> Rule {
    ins.object
        .reason
        .as_ref()
        .expect("a decided object has a reason")
        .rule
}

#[test]
fn a_lone_fibre_is_graspable_with_its_length_width_and_grasp() {
    let img = drawn(300, 200, &[([50.3, 60.2], 17.0, 200.0, 4.0)]);
    let (ins, _) = inspect_at(&img, [145.9, 89.4], false);
    let o = &ins.object;
    assert_eq!(o.status, Status::Graspable, "{:?}", o.reason);
    assert_eq!(rule(&ins), Rule::Graspable);
    let length = o.length_um.unwrap() / UM;
    assert!((length / 200.0 - 1.0).abs() < 0.02, "length {length} px");
    let width = o.width_um.unwrap() / UM;
    assert!((width - 4.0).abs() <= 1.0, "width {width} px");
    assert!(o.curl.unwrap() < 0.01);
    let g = o.grasp.as_ref().expect("a graspable object has its grasp");
    assert!(g.span_um > 0.0 && g.span_um <= o.length_um.unwrap());
    // Alone: no neighbour within d_min, no tips bridged.
    assert!(o.clearance_um.unwrap() >= 500.0);
    assert!(ins.tips.is_empty() && ins.neighbour.is_none());
    assert!(o.skeleton_px.len() > 150);
}

#[test]
fn a_fibre_too_short_for_the_grippers_is_too_short_with_its_length() {
    // 60 px = 660 µm: less than the grippers' l_min + 2·e_min.
    let img = drawn(200, 120, &[([70.2, 60.4], 0.0, 60.0, 4.0)]);
    let (ins, _) = inspect_at(&img, [100.0, 60.4], false);
    assert_eq!(ins.object.status, Status::TooShort);
    assert_eq!(rule(&ins), Rule::LengthUnderMinimum);
    // A single fibre: its measurements are reported, its grasp is not.
    let length = ins.object.length_um.unwrap();
    assert!((length / (60.0 * UM) - 1.0).abs() < 0.05, "{length} µm");
    assert!(ins.object.grasp.is_none());
}

#[test]
fn a_blob_longer_than_l_max_is_too_long_at_its_feret_ends() {
    // 400 px = 4.4 mm, over L_max (4 mm).
    let img = drawn(500, 100, &[([50.0, 50.0], 0.0, 400.0, 4.0)]);
    let (ins, _) = inspect_at(&img, [250.0, 50.0], false);
    let o = &ins.object;
    assert_eq!(o.status, Status::TooLong);
    assert_eq!(rule(&ins), Rule::FeretOverLMax);
    let ends = &o.reason.as_ref().unwrap().where_px;
    assert_eq!(ends.len(), 2);
    assert!(ends.iter().any(|p| p[0] < 55.0) && ends.iter().any(|p| p[0] > 445.0));
    // Not a single fibre: no measurements, but the skeleton to show.
    assert!(o.length_um.is_none() && o.width_um.is_none() && o.clearance_um.is_none());
    assert!(!o.skeleton_px.is_empty());
}

#[test]
fn crossing_fibres_overlap_at_their_branch_points() {
    let img = drawn(
        260,
        260,
        &[
            ([60.0, 60.0], 45.0, 200.0, 4.0),
            ([60.0, 200.0], -45.0, 200.0, 4.0),
        ],
    );
    let (ins, _) = inspect_at(&img, [130.7, 130.7], false);
    assert_eq!(ins.object.status, Status::Overlapping);
    assert_eq!(rule(&ins), Rule::BranchPoint);
    // The branch points are where the fibres cross.
    let at = &ins.object.reason.as_ref().unwrap().where_px;
    assert!(!at.is_empty());
    assert!(
        at.iter()
            .all(|p| crate::geom::dist(*p, [130.7, 130.7]) < 15.0),
        "{at:?}"
    );
    assert!(ins.object.length_um.is_none() && ins.object.grasp.is_none());
}

#[test]
fn a_fibre_within_d_min_of_another_is_too_close_to_that_blob() {
    // 30 px = 330 µm apart, under d_min (500 µm).
    let img = drawn(
        300,
        200,
        &[
            ([50.0, 80.0], 0.0, 200.0, 4.0),
            ([50.0, 110.0], 0.0, 200.0, 4.0),
        ],
    );
    let (ins, lab) = inspect_at(&img, [150.0, 80.0], false);
    assert_eq!(ins.object.status, Status::TooClose);
    assert_eq!(rule(&ins), Rule::ClearanceUnderDMin);
    let other = lab
        .blobs
        .iter()
        .position(|b| b.bbox[1] > 100)
        .expect("the other fibre's blob");
    assert_eq!(ins.neighbour, Some(other));
    // The clearance is the gap between the fibres' edges, about 26 px.
    let gap = ins.object.clearance_um.unwrap() / UM;
    assert!((20.0..30.0).contains(&gap), "{gap} px");
    // A single fibre: measured, not grasped.
    assert!(ins.object.length_um.is_some() && ins.object.grasp.is_none());
}

#[test]
fn a_divided_part_is_decided_by_its_clearance_before_its_shape() {
    // Crossing fibres beside a third within d_min: as a blob of its own the
    // crossing overlaps; as a part divided from its neighbour along a
    // valley, the neighbour's nearness decides it.
    let img = drawn(
        300,
        300,
        &[
            ([60.0, 60.0], 45.0, 200.0, 4.0),
            ([60.0, 200.0], -45.0, 200.0, 4.0),
            ([240.0, 40.0], 90.0, 200.0, 4.0),
        ],
    );
    let crossing = [130.7, 130.7];
    let (whole, _) = inspect_at(&img, crossing, false);
    assert_eq!(whole.object.status, Status::Overlapping);
    let (part, _) = inspect_at(&img, crossing, true);
    assert_eq!(part.object.status, Status::TooClose);
    assert!(part.neighbour.is_some());
}
