//! Blobs whose status flips from frame to frame while the blob stays put,
//! as in the demo: a cluster near L_max read as `too_long` one frame and as
//! a single fibre the next (its reported skeleton one strand of it), and two
//! neighbours whose branch point comes and goes (`too_close` ↔
//! `overlapping`, the skeleton reported with the branch or without). The
//! footprint (box, area) is the same every frame; so must the id be.

use super::*;

/// A blob of fixed box and area reporting `status` and `skeleton`.
fn blob(status: Status, bbox: [u32; 4], area: u32, skeleton: Vec<[u32; 2]>) -> FibreObject {
    FibreObject::new(0, status, bbox, area, skeleton)
}

/// A straight run of skeleton pixels from `a` to `b`.
fn line(a: [i64; 2], b: [i64; 2]) -> Vec<[u32; 2]> {
    let n = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).max(1);
    (0..=n)
        .map(|k| {
            [
                (a[0] + (b[0] - a[0]) * k / n) as u32,
                (a[1] + (b[1] - a[1]) * k / n) as u32,
            ]
        })
        .collect()
}

/// Frame `k` of the case: the cluster (three strands joined at the top,
/// box `[862,1169,1101,1589]` as in the demo) read whole as `too_long` on
/// even frames and as its middle strand alone, `too_close`, on odd ones;
/// a long fibre and a short one beside it, apart (`too_close`) on even
/// frames and touching on odd ones, one blob (`overlapping`) whose skeleton
/// is both and the bridge between, in scan order.
fn frame(k: usize) -> AnalysisResult {
    let strand = line([982, 1169], [982, 1589]);
    let star: Vec<[u32; 2]> = line([862, 1169], [1101, 1169])
        .into_iter()
        .chain(line([862, 1170], [862, 1589]))
        .chain(strand.iter().copied().skip(1))
        .chain(line([1101, 1170], [1101, 1589]))
        .collect();
    let cluster = match k % 2 {
        0 => blob(Status::TooLong, [862, 1169, 1101, 1589], 9000, star),
        _ => blob(Status::TooClose, [862, 1169, 1101, 1589], 9000, strand),
    };
    let long = line([300, 600], [620, 600]);
    let short = line([430, 630], [500, 700]);
    let mut objects = match k % 2 {
        0 => vec![
            blob(Status::TooClose, [300, 600, 620, 600], 3 * 321, long),
            blob(Status::TooClose, [430, 630, 500, 700], 3 * 71, short),
        ],
        _ => {
            let mut both: Vec<[u32; 2]> = long
                .into_iter()
                .chain(line([430, 601], [430, 629]))
                .chain(short)
                .collect();
            both.sort_by_key(|p| (p[1], p[0]));
            vec![blob(
                Status::Overlapping,
                [300, 600, 620, 700],
                3 * 421,
                both,
            )]
        }
    };
    objects.insert(0, cluster);
    for (i, o) in objects.iter_mut().enumerate() {
        o.id = i as u32;
    }
    crate::contract::bench_frame(objects)
}

#[test]
fn the_frames_are_hard_for_the_skeletons_alone() {
    // What makes the case: frame to frame, the cluster's skeletons lie
    // farther apart than a fibre may drift, though its footprint is the
    // same; the touching pair's skeleton centre jumps from the long fibre's.
    let px = TrackingParams::default().to_pixels(11.0);
    let shapes = |k: usize| -> Vec<Shape> { frame(k).objects.iter().map(Shape::of).collect() };
    let (even, odd) = (shapes(0), shapes(1));
    assert!(even[0].distance(&odd[0]) > px.match_distance);
    assert_eq!(even[0].footprint_distance(&odd[0]), Some(0.0));
    let jump = (even[1].centroid[1] - odd[1].centroid[1]).abs();
    assert!(jump > 10.0, "{jump}");
}

#[test]
fn a_blob_that_stays_put_keeps_its_id_whatever_its_status_does() {
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
    let mut ids: Vec<Vec<Option<u64>>> = Vec::new();
    for k in 0..40 {
        let mut r = frame(k);
        tracker.update(&mut r, None).unwrap();
        ids.push(r.objects.iter().map(|o| o.track_id).collect());
        // Its status changed every frame: it has had it for one frame.
        if k > 0 {
            assert_eq!(r.objects[0].stable_frames, Some(1), "frame {k}");
        }
    }
    let (cluster, long, short) = (ids[0][0], ids[0][1], ids[0][2]);
    for (k, f) in ids.iter().enumerate() {
        // The cluster keeps its id; the long fibre keeps its own, touching
        // its neighbour or not; the short one gets its own back when apart.
        let want = match k % 2 {
            0 => vec![cluster, long, short],
            _ => vec![cluster, long],
        };
        assert_eq!(f, &want, "frame {k}");
    }
    assert_eq!(tracker.next_id(), 4, "no track started but the first three");
}

#[test]
fn a_track_seen_in_the_frame_before_keeps_its_fibre_against_a_lost_one() {
    // Two tracks of one fibre (one lost for a frame) at the same distance:
    // the one seen in the frame before keeps it, frame after frame, rather
    // than the lost one winning by its wider gate.
    let fibre = |dy: u32| {
        blob(
            Status::Graspable,
            [1000, 900 + dy, 1199, 900 + dy],
            600,
            (0..200).map(|x| [1000 + x, 900 + dy]).collect(),
        )
    };
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
    let mut r = crate::contract::bench_frame(vec![fibre(0)]);
    tracker.update(&mut r, None).unwrap();
    let old = r.objects[0].track_id;
    // A frame in which it is read 40 px off: a second track starts there,
    // the first is lost.
    let mut r = crate::contract::bench_frame(vec![fibre(40)]);
    tracker.update(&mut r, None).unwrap();
    let new = r.objects[0].track_id;
    assert_ne!(new, old);
    // Back between the two, as near to each: it stays with the track seen
    // in the frame before, every frame.
    for k in 0..5 {
        let mut r = crate::contract::bench_frame(vec![fibre(20)]);
        tracker.update(&mut r, None).unwrap();
        assert_eq!(r.objects[0].track_id, new, "frame {k}");
    }
}
