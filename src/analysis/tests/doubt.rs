//! When in doubt, reject (`doubt.rs`): a length or a clearance that passes
//! its limit by less than the image can tell is not offered to the
//! grippers, and the reason says so.

use super::*;

fn reason(o: &FibreObject) -> &str {
    o.reason.as_ref().map_or("", |r| r.message.as_str())
}

#[test]
fn a_fibre_a_fraction_of_a_pixel_longer_than_the_grasp_needs_is_too_short() {
    let p = params();
    // l_min + 2·e_min = 1750 µm = 159.1 px.
    let room = (p.grasp_l_min_um + 2.0 * p.e_min_um) / UM;
    for (over, want) in [(0.3, Status::TooShort), (3.0, Status::Graspable)] {
        let mut img = dark(400, 300);
        draw_fibre(&mut img, &arc([100.3, 150.2], 8.0, 0.0, room + over), 4.0, 200);
        let r = analyze(&img, &p);
        assert_eq!(statuses(&r), vec![want], "{over} px over: {:?}", r.objects);
        let o = &r.objects[0];
        if want == Status::TooShort {
            assert!(o.length_um.unwrap() >= 1750.0, "{:?}", o.length_um);
            assert!(reason(o).contains("too near to be sure"), "{}", reason(o));
        }
    }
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
        assert_eq!(statuses(&r), vec![want; 2], "{beyond} px beyond: {:?}", r.objects);
        if want == Status::TooClose {
            let o = &r.objects[0];
            assert!(o.clearance_um.unwrap() >= p.d_min_um, "{:?}", o.clearance_um);
            assert!(reason(o).contains("too near to be sure"), "{}", reason(o));
        }
    }
}
