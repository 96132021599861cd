//! The valley division on drawn scenes as the bench sees them at their
//! worst: blur σ 1.3 px and read noise σ 7 grey levels.

use image::GrayImage;

use super::*;
use crate::analysis::analyze;
use crate::analysis::hysteresis::label_hysteresis;
use crate::analysis::params::AnalysisParams;
use crate::contract::{NoteRule, Status};
use crate::synth::{render_layout, FibreKind, FibreShape, Layout, SceneSpec};

/// A 420 × 300 frame without a ring, blurred and noisy.
fn spec() -> SceneSpec {
    SceneSpec {
        width: 420,
        height: 300,
        ring: false,
        blur_sigma_px: 1.3,
        noise_sigma: 7.0,
        ..SceneSpec::default()
    }
}

/// The fibres rendered with the noise of `seed`.
fn render(fibres: Vec<FibreShape>, seed: u64) -> GrayImage {
    let spec = spec();
    let mut layout = Layout::empty(&spec);
    layout.fibres = fibres;
    render_layout(&spec, &layout, seed, seed).image
}

/// A straight fibre from `start` at `angle_deg`, `len` px long.
fn straight(start: [f64; 2], angle_deg: f64, len: f64, width: f64, amplitude: f64) -> FibreShape {
    let (s, c) = angle_deg.to_radians().sin_cos();
    let end = [start[0] + len * c, start[1] + len * s];
    FibreShape::along(FibreKind::Straight, &[start, end], width, amplitude)
}

/// The point `t` px along and `off` px beside the line through the frame's
/// middle at `angle_deg`, starting 100 px before the middle.
fn on_line(angle_deg: f64, t: f64, off: f64) -> [f64; 2] {
    let (s, c) = angle_deg.to_radians().sin_cos();
    let (t, mid) = (t - 100.0, [210.3, 150.2]);
    [mid[0] + t * c - off * s, mid[1] + t * s + off * c]
}

/// Two fibres 35 µm (3.2 px) wide side by side with an edge-to-edge gap of
/// `gap` px: one 200 px long, the other 160 px beside its middle.
fn near_pair(angle_deg: f64, gap: f64, amplitudes: [f64; 2]) -> Vec<FibreShape> {
    pair_of_width(3.2, angle_deg, gap, amplitudes)
}

/// [`near_pair`] of fibres `w` px wide.
fn pair_of_width(w: f64, angle_deg: f64, gap: f64, amplitudes: [f64; 2]) -> Vec<FibreShape> {
    let a = on_line(angle_deg, 0.0, 0.0);
    let b = on_line(angle_deg, 20.0, w + gap);
    vec![
        straight(a, angle_deg, 200.0, w, amplitudes[0]),
        straight(b, angle_deg, 160.0, w, amplitudes[1]),
    ]
}

/// The parameters with the division on: floors a tenth of the way down,
/// lines of 150 µm.
fn on() -> AnalysisParams {
    AnalysisParams {
        valley_depth: 0.1,
        valley_min_um: 150.0,
        ..AnalysisParams::default()
    }
}

/// The rule of [`on`] at T = 60 on a background of about 14.
fn rule() -> ValleyRule {
    let pp = on().to_pixels();
    ValleyRule {
        level: 60.0,
        background: 14.0,
        depth: pp.valley_depth,
        min_len: pp.valley_min,
        min_part: pp.l_min,
        pair_max: 2.0 * pp.l_max,
    }
}

/// The blobs (at T = 60) long enough to be objects, each with the parts the
/// division makes of it (1 when left whole).
fn division(img: &GrayImage, rule: &ValleyRule) -> Vec<usize> {
    // As the analysis labels them by default: grown down to halfway from
    // the background to T (hysteresis_low = 0.5).
    let lab = label_hysteresis(img, 60, 37, Connectivity::Eight);
    let l_min = AnalysisParams::default().to_pixels().l_min;
    (0..lab.blobs.len())
        .filter(|&b| {
            let [x0, y0, x1, y1] = lab.blobs[b].bbox;
            ((x1 - x0) as f64).hypot((y1 - y0) as f64) >= l_min
        })
        .map(|b| split_blob(img, &lab, b, rule).map_or(1, |s| s.parts.len()))
        .collect()
}

#[test]
fn a_near_pair_one_and_three_quarters_to_three_pixels_apart_is_divided_into_its_two_fibres() {
    // Fibres of brightness within 1.5 times each other: of a dim fibre
    // 1.5 px beside one twice as bright, the bright one's flank is brighter
    // than the dim one's ridge, and no valley is left between them.
    // Not yet at 1.5 px: there some pairs at 12° and 77° stay one blob.
    for gap in [1.75, 2.0, 2.5, 3.0] {
        for (k, angle) in [0.0, 12.0, 45.0, 77.0].into_iter().enumerate() {
            for amplitudes in [[110.0, 160.0], [170.0, 120.0], [210.0, 200.0]] {
                let seed = 10 + k as u64;
                let img = render(near_pair(angle, gap, amplitudes), seed);
                // Two fibres: two blobs at the threshold, or one divided in
                // two (never one left whole).
                let got = division(&img, &rule());
                assert_eq!(
                    got.iter().sum::<usize>(),
                    2,
                    "gap {gap} px at {angle}°, {amplitudes:?}: {got:?}"
                );
            }
        }
    }
}

#[test]
fn a_thin_pair_whose_floor_the_noise_breaks_is_divided_from_its_ridges() {
    // Fibres 16 µm (1.5 px) wide, 3 px apart edge to edge: the noise breaks
    // the floor between them into lines with gaps, the two fibres stay one
    // piece around the gaps and the lines' ends, and the pieces the lines
    // do cut off are too short to be parts. From seeds on the ridges beside
    // the lines the pair is divided.
    for (angle, seed) in [(0.0, 10), (45.0, 12), (77.0, 13)] {
        let img = render(pair_of_width(1.5, angle, 3.0, [170.0, 120.0]), seed);
        assert_eq!(division(&img, &rule()), vec![2], "at {angle}°");
        let pieces_only = ValleyRule {
            pair_max: 0.0,
            ..rule()
        };
        assert_eq!(division(&img, &pieces_only), vec![1], "at {angle}°");
        // Two objects, neither graspable. At 45° one of them measures
        // 89 µm wide, more than a fibre: across the faint pair the grey
        // level stays above T between them, so the width still spans both
        // (it is `overlapping`, which is as safe).
        let r = analyze(&img, &on());
        let got: Vec<Status> = r.objects.iter().map(|o| o.status).collect();
        assert_eq!(got.len(), 2, "at {angle}°: {got:?}");
        assert!(got.contains(&Status::TooClose), "at {angle}°: {got:?}");
        assert!(!got.contains(&Status::Graspable), "at {angle}°: {got:?}");
    }
}

#[test]
fn a_divided_pair_is_two_objects_with_the_note_neither_graspable() {
    let img = render(near_pair(12.0, 2.0, [120.0, 150.0]), 3);
    let r = analyze(&img, &on());
    assert_eq!(r.objects.len(), 2, "{:?}", r.objects);
    for o in &r.objects {
        // too_close to the other: a divided part's clearance is tested
        // before its width, which still sees the other fibre across the
        // valley.
        assert_eq!(o.status, Status::TooClose, "{o:?}");
        let reason = o.reason.as_ref().unwrap();
        let note = reason
            .notes
            .iter()
            .find(|n| n.rule == NoteRule::ValleySplit);
        let note = note.unwrap_or_else(|| panic!("no valley_split note: {reason:?}"));
        assert!(
            note.message.contains("valley_min_um = 150"),
            "{}",
            note.message
        );
        // The valley runs along the pair.
        let [a, b] = [note.where_px[0], note.where_px[1]];
        assert!(crate::geom::dist(a, b) + 1.0 >= 150.0 / 11.0, "{a:?} {b:?}");
        if o.status == Status::TooClose {
            assert_eq!(
                reason.neighbour,
                Some(crate::contract::Neighbour::Object(1 - o.id))
            );
        }
    }
    // The paper's behaviour: no division, one object, never two graspable.
    let off = AnalysisParams {
        valley_depth: 0.0,
        ..on()
    };
    let r = analyze(&img, &off);
    assert_eq!(r.objects.len(), 1, "{:?}", r.objects);
    assert!(r.objects[0]
        .reason
        .as_ref()
        .unwrap()
        .notes
        .iter()
        .all(|n| n.rule != NoteRule::ValleySplit));
}

#[test]
fn crossing_fibres_are_not_divided() {
    for (k, turn) in [25.0, 40.0, 70.0].into_iter().enumerate() {
        for amplitudes in [[110.0, 160.0], [200.0, 90.0]] {
            let a = straight(on_line(10.0, 0.0, 0.0), 10.0, 200.0, 3.2, amplitudes[0]);
            let mid = on_line(10.0, 100.0, 0.0);
            let (s, c) = (10.0f64 + turn).to_radians().sin_cos();
            let start = [mid[0] - 90.0 * c, mid[1] - 90.0 * s];
            let b = straight(start, 10.0 + turn, 180.0, 3.2, amplitudes[1]);
            let img = render(vec![a, b], 20 + k as u64);
            assert_eq!(division(&img, &rule()), vec![1], "crossing at {turn}°");
            let r = analyze(&img, &on());
            let got: Vec<Status> = r.objects.iter().map(|o| o.status).collect();
            assert_eq!(got, vec![Status::Overlapping], "crossing at {turn}°");
        }
    }
}

/// A partner twisted round `base` (straight along `angle_deg`, 220 px), as
/// the scene generator draws entangled pairs: crossing it again and again
/// with open eyes between, `amp` times the two half-widths to either side,
/// with a period of `period` px.
fn twisted_pair(angle_deg: f64, amp: f64, period: f64) -> Vec<FibreShape> {
    let (w_a, w_b) = (3.4, 3.0);
    let sum = (w_a + w_b) / 2.0;
    let base = straight(on_line(angle_deg, 0.0, 0.0), angle_deg, 220.0, w_a, 140.0);
    let pts: Vec<[f64; 2]> = (20..=200)
        .map(|i| {
            let t = i as f64;
            let o = amp * sum * (std::f64::consts::TAU * t / period + 0.7).sin();
            on_line(angle_deg, t, o)
        })
        .collect();
    let partner = FibreShape::along(FibreKind::Curved, &pts, w_b, 120.0);
    vec![base, partner]
}

#[test]
fn an_entangled_pair_is_not_divided() {
    // Twisted round each other, with eyes up to 3.8 px wide between the
    // crossings.
    for (k, (amp, period)) in [(1.3, 80.0), (1.8, 120.0), (2.2, 180.0)]
        .into_iter()
        .enumerate()
    {
        let img = render(twisted_pair(20.0, amp, period), 30 + k as u64);
        assert_eq!(
            division(&img, &rule()),
            vec![1],
            "twisted {amp} × {period} px"
        );
    }
    // Side by side, their edges overlapping by a pixel.
    for (k, angle) in [0.0, 33.0].into_iter().enumerate() {
        let a = straight(on_line(angle, 0.0, 0.0), angle, 200.0, 3.4, 140.0);
        let b = straight(on_line(angle, 30.0, 3.4 - 1.0), angle, 150.0, 3.4, 100.0);
        let img = render(vec![a, b], 40 + k as u64);
        assert_eq!(division(&img, &rule()), vec![1], "side by side at {angle}°");
    }
}

#[test]
fn a_single_fibre_is_not_divided_even_wide_noisy_or_dim_across() {
    for (k, angle) in [0.0, 12.0, 45.0, 60.0].into_iter().enumerate() {
        // 70 µm wide, the widest paper fibre, and as dim as the scenes make
        // fibres (22 above T at the centre).
        let wide = straight(on_line(angle, 0.0, 0.0), angle, 220.0, 6.4, 70.0);
        let img = render(vec![wide], 50 + k as u64);
        assert_eq!(division(&img, &rule()), vec![1], "wide at {angle}°");
        // Twisted edge-on for 6 px: a short deep valley across the fibre.
        let mut twisted = straight(on_line(angle, 0.0, 0.0), angle, 220.0, 3.2, 160.0);
        let n = twisted.points.len();
        for (i, a) in twisted.amplitude.iter_mut().enumerate() {
            if (n / 2..n / 2 + 6).contains(&i) {
                *a = 70.0;
            }
        }
        let img = render(vec![twisted], 60 + k as u64);
        assert_eq!(division(&img, &rule()), vec![1], "twisted at {angle}°");
    }
}

#[test]
fn a_pair_dim_across_at_staggered_places_is_divided_along_its_fibres_or_not_at_all() {
    // Two fibres 1.5 px apart, each twisted dim below T for 6 px, one 12 px
    // further along than the other: the dim pixels and the gap between them
    // (below T too) cut the pair into two pieces that meet along an oblique
    // junction as long as `min_len`, each holding half of both fibres.
    // Divided there, both fibres would be lost; a division must run along
    // the gap, each part on one side of it.
    for (k, angle) in [0.0, 12.0, 45.0, 77.0].into_iter().enumerate() {
        for stagger in [10, 12, 14] {
            let (w, gap) = (3.2, 1.5);
            let mut pair = [
                straight(on_line(angle, 0.0, 0.0), angle, 200.0, w, 110.0),
                straight(on_line(angle, 0.0, w + gap), angle, 200.0, w, 110.0),
            ];
            for (f, at) in pair.iter_mut().zip([94, 94 + stagger]) {
                for a in &mut f.amplitude[at..at + 6] {
                    *a = 30.0;
                }
            }
            let img = render(pair.to_vec(), 80 + k as u64);
            let lab = label_hysteresis(&img, 60, 37, Connectivity::Eight);
            let (sin, cos) = angle.to_radians().sin_cos();
            let mid = on_line(angle, 0.0, (w + gap) / 2.0);
            for b in 0..lab.blobs.len() {
                let Some(split) = split_blob(&img, &lab, b, &rule()) else {
                    continue;
                };
                for (i, part) in split.parts.iter().enumerate() {
                    // Pixels of the part beside the gap's middle line, on
                    // one side and on the other.
                    let mut side = [0usize; 2];
                    for r in part {
                        for x in r.x0..=r.x1 {
                            let (dx, dy) = (x as f64 - mid[0], r.y as f64 - mid[1]);
                            side[usize::from(dy * cos - dx * sin > 0.0)] += 1;
                        }
                    }
                    let (most, all) = (side[0].max(side[1]), side[0] + side[1]);
                    assert!(
                        most as f64 >= 0.8 * all as f64,
                        "at {angle}°, stagger {stagger}: part {i} lies on both sides {side:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_division_that_leaves_a_part_shorter_than_l_min_is_none() {
    // A fibre 70 px long (770 µm, under L_min) 2.5 px beside the middle of
    // one 200 px long: it lies side by side with it along its whole length,
    // but a part that short is not a fibre the analysis keeps, so a
    // division that leaves one is taken for a fibre broken up.
    let l_min = on().to_pixels().l_min;
    for (k, angle) in [0.0, 12.0, 45.0, 77.0].into_iter().enumerate() {
        let w = 3.2;
        let pair = vec![
            straight(on_line(angle, 0.0, 0.0), angle, 200.0, w, 160.0),
            straight(on_line(angle, 65.0, w + 2.5), angle, 70.0, w, 160.0),
        ];
        let img = render(pair, 90 + k as u64);
        assert_eq!(division(&img, &rule()), vec![1], "at {angle}°");
        // With no such floor, the same pair is divided.
        let short = ValleyRule {
            min_part: 60.0,
            ..rule()
        };
        assert!(l_min > 70.0);
        assert_eq!(division(&img, &short), vec![2], "at {angle}°");
    }
}

#[test]
fn a_pair_half_a_pixel_apart_may_stay_one_object_never_graspable() {
    for (k, angle) in [0.0, 12.0, 45.0].into_iter().enumerate() {
        let img = render(near_pair(angle, 0.5, [120.0, 150.0]), 70 + k as u64);
        let r = analyze(&img, &on());
        assert!(
            r.objects.iter().all(|o| o.status != Status::Graspable),
            "{:?}",
            r.objects
        );
    }
}

#[test]
fn switched_off_nothing_is_divided() {
    let img = render(near_pair(0.0, 1.5, [110.0, 160.0]), 10);
    let off = ValleyRule {
        depth: 0.0,
        ..rule()
    };
    assert_eq!(division(&img, &off), vec![1]);
    assert_eq!(division(&img, &rule()), vec![2]);
}

/// Nothing of one frame's division is kept for the next: the result of a
/// frame is the same after other frames (with divisions, and with large
/// clusters) as on a thread that analyses it first.
#[test]
fn a_frame_analysed_after_others_on_a_thread_is_as_analysed_alone() {
    let hard = SceneSpec::hard();
    let doc = |r: crate::contract::AnalysisResult| {
        let mut v = serde_json::to_value(r).unwrap();
        v.as_object_mut().unwrap().remove("timing_ms");
        v
    };
    let last = crate::synth::render(&hard, 2001);
    let before: Vec<_> = [2000, 2002]
        .into_iter()
        .map(|seed| crate::synth::render(&hard, seed))
        .collect();
    let alone = {
        let s = last.clone();
        std::thread::spawn(move || analyze(&s.image, &s.truth.params))
            .join()
            .unwrap()
    };
    let after = std::thread::spawn(move || {
        let mut divided = 0;
        for s in &before {
            divided += analyze(&s.image, &s.truth.params)
                .objects
                .iter()
                .filter(|o| {
                    o.reason
                        .as_ref()
                        .is_some_and(|r| r.notes.iter().any(|n| n.rule == NoteRule::ValleySplit))
                })
                .count();
        }
        assert!(divided > 0, "the frames before divide nothing");
        analyze(&last.image, &last.truth.params)
    })
    .join()
    .unwrap();
    assert!(
        doc(after) == doc(alone),
        "the frame's result depends on the frames analysed before it"
    );
}
