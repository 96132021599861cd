//! When in doubt, reject (`doubt.rs`): a clearance that passes d_min by
//! less than the image can tell is not offered to the grippers, and the
//! reason says so.

use super::*;

fn reason(o: &FibreObject) -> &str {
    o.reason.as_ref().map_or("", |r| r.message.as_str())
}

#[test]
fn a_neighbour_a_fraction_of_a_pixel_beyond_d_min_is_too_close() {
    let p = params();
    let d_min = p.d_min_um / UM; // 45.5 px
    for (beyond, want) in [(0.2, Status::TooClose), (2.0, Status::Graspable)] {
        let mut img = dark(400, 300);
        draw_fibre(&mut img, &[[100.0, 100.0], [300.0, 100.0]], 4.0, 200);
        // The neighbour's edge (half its 4 px) `beyond` px past d_min.
        let y = 100.0 + d_min + beyond + 2.0;
        draw_fibre(&mut img, &[[100.0, y], [300.0, y]], 4.0, 200);
        let r = analyze(&img, &p);
        assert_eq!(
            statuses(&r),
            vec![want; 2],
            "{beyond} px beyond: {:?}",
            r.objects
        );
        if want == Status::TooClose {
            let o = &r.objects[0];
            assert!(
                o.clearance_um.unwrap() >= p.d_min_um,
                "{:?}",
                o.clearance_um
            );
            assert!(reason(o).contains("too near to be sure"), "{}", reason(o));
        }
    }
}
