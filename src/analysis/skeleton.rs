//! Thinning to a one-pixel-wide, 8-connected skeleton (the paper's section 3.2).
//!
//! The algorithm is sequential directional thinning by *simple-point*
//! deletion: in repeated rounds the border pixels facing north, then south,
//! east and west are visited, and each is deleted at once if it is simple
//! (deleting it changes neither the number of 8-connected foreground
//! components nor of 4-connected background components: Yokoi's
//! connectivity number C8 = 1) and not an end point (it has at least two
//! neighbours). Rounds repeat until nothing is deleted.
//!
//! Why not Zhang–Suen, the usual parallel thinning: its two parallel
//! sub-iterations delete both pixels of a two-pixel-thick diagonal and whole
//! 2×2 squares, cutting fibres that are only two or three pixels wide (16 µm
//! at 11 µm/px is 1.5 px), and it leaves two-pixel "staircase" patches that
//! need another pass. Sequential simple-point deletion preserves topology by
//! construction (each deletion is of a simple point, checked against the
//! current image), and since it stops only when every remaining pixel is an
//! end point or not simple, the result has no staircase corners and no
//! 2×2 patches outside junctions. Peeling one side at a time keeps the
//! skeleton within half a pixel of the middle. The price of being sequential
//! is nil here: we visit only the blob's own pixels, a few thousand per fibre.

use image::GrayImage;

/// Neighbour offsets in the order of the neighbourhood byte: bit 0 = E,
/// then counter-clockwise NE, N, NW, W, SW, S, SE (y grows downwards).
pub const NEIGHBOURS: [(i32, i32); 8] = [
    (1, 0),
    (1, -1),
    (0, -1),
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

/// Yokoi's 8-connectivity number of a neighbourhood byte.
const fn c8(b: u8) -> u8 {
    const fn x(b: u8, k: usize) -> u8 {
        (b >> (k % 8)) & 1
    }
    let mut c = 0u8;
    let mut k = 0;
    while k < 8 {
        let (a, b1, b2) = (1 - x(b, k), 1 - x(b, k + 1), 1 - x(b, k + 2));
        c += a - a * b1 * b2;
        k += 2;
    }
    c
}

const fn simple_table() -> [bool; 256] {
    let mut t = [false; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = c8(i as u8) == 1;
        i += 1;
    }
    t
}

/// Whether a pixel with this neighbourhood byte is simple.
pub static SIMPLE: [bool; 256] = simple_table();

/// The neighbourhood byte of pixel `i` in a buffer of width `w` (the pixel
/// must not be on the buffer's edge).
#[inline]
pub fn neighbourhood(buf: &[u8], w: usize, i: usize) -> u8 {
    // Three row slices: three bounds checks instead of eight.
    let up = &buf[i - w - 1..i - w + 2];
    let mid = &buf[i - 1..i + 2];
    let down = &buf[i + w - 1..i + w + 2];
    let s = |v: u8| (v != 0) as u8;
    s(mid[2])
        | s(up[2]) << 1
        | s(up[1]) << 2
        | s(up[0]) << 3
        | s(mid[0]) << 4
        | s(down[0]) << 5
        | s(down[1]) << 6
        | s(down[2]) << 7
}

/// Thins the set pixels of a row-major buffer in place. The buffer's first
/// and last rows and columns must be unset (a one-pixel pad).
pub fn thin_padded(buf: &mut [u8], w: usize, h: usize) {
    debug_assert_eq!(buf.len(), w * h);
    let mut pts: Vec<usize> = (0..w * h).filter(|&i| buf[i] != 0).collect();
    thin_points(buf, w, &mut pts);
}

/// Thins the listed set pixels (all set pixels of the padded buffer, in
/// increasing order; on return, the pixels still set, in the same order).
///
/// The sweeps of the module's description, visiting the same candidates in
/// the same order, with one saving: whether a pixel may be deleted depends
/// only on its 8-neighbourhood, so a pixel found not deletable is not
/// examined again until one of its neighbours is deleted (most of a thin
/// fibre's pixels are candidates in round after round and never change).
/// Property tests compare this with the plain sweeps.
pub(crate) fn thin_points(buf: &mut [u8], w: usize, pts: &mut Vec<usize>) {
    let offsets = [-(w as isize), w as isize, 1, -1];
    let around: [isize; 8] = NEIGHBOURS.map(|(dx, dy)| dx as isize + dy as isize * w as isize);
    // Found not deletable, and no neighbour deleted since.
    let mut stuck = vec![false; buf.len()];
    let mut cand = Vec::with_capacity(pts.len());
    loop {
        let mut changed = false;
        for &off in &offsets {
            // The candidates are fixed before any of them is deleted.
            // Written for every pixel and kept by the test's outcome: a
            // branch on it is mispredicted at every border pixel.
            cand.resize(pts.len(), 0);
            let mut n = 0;
            for &i in pts.iter() {
                cand[n] = i;
                n += ((buf[i] != 0) & (buf[(i as isize + off) as usize] == 0)) as usize;
            }
            cand.truncate(n);
            for &i in &cand {
                if stuck[i] {
                    continue;
                }
                let nb = neighbourhood(buf, w, i);
                if SIMPLE[nb as usize] && nb.count_ones() >= 2 {
                    buf[i] = 0;
                    changed = true;
                    for &o in &around {
                        stuck[(i as isize + o) as usize] = false;
                    }
                } else {
                    stuck[i] = true;
                }
            }
        }
        pts.retain(|&i| buf[i] != 0);
        if !changed {
            break;
        }
    }
}

/// [`thin_points`] again after the pixels `removed` were unset in a buffer
/// that was thinned (every set pixel listed in `pts`, in increasing order;
/// on return, the pixels still set). Whether a pixel may be deleted depends
/// only on its 8-neighbourhood, and thinning stopped where every candidate
/// was found not deletable: so only the pixels next to those removed may go
/// now, and the rest count as found not deletable (stuck) until a neighbour
/// goes. The same pixels go, in the same order, as in a thinning of every
/// pixel (a property test compares them); the sweeps read only the pixels
/// that may change, not the whole skeleton round after round.
pub(crate) fn rethin_near(buf: &mut [u8], w: usize, pts: &mut Vec<usize>, removed: &[usize]) {
    let around: [isize; 8] = NEIGHBOURS.map(|(dx, dy)| dx as isize + dy as isize * w as isize);
    let mut mark = vec![0u8; buf.len()];
    for &i in pts.iter() {
        mark[i] = STUCK;
    }
    let mut open = Vec::new();
    for &r in removed {
        for &o in &around {
            let j = (r as isize + o) as usize;
            if buf[j] != 0 && mark[j] & LISTED == 0 {
                mark[j] = LISTED;
                open.push(j);
            }
        }
    }
    open.sort_unstable();
    thin_open(buf, w, pts, mark, open);
}

/// Per pixel of [`thin_open`]'s marks, bits: a set pixel found not deletable
/// with no neighbour deleted since.
const STUCK: u8 = 1;
/// Deleted in the current sweep.
const DELETED_NOW: u8 = 2;
/// In one of the lists of open pixels.
const LISTED: u8 = 4;

/// The sweeps of [`thin_points`] over the open pixels alone: set, not
/// stuck, and with an unset edge neighbour (no other is a candidate in any
/// direction). `mark` holds STUCK for the stuck pixels and LISTED for those
/// in `open` (in increasing order), which are all the open ones. A stuck
/// candidate that a deletion earlier in the same sweep opens is still
/// visited in its turn, as the sweep over every candidate visits it.
fn thin_open(
    buf: &mut [u8],
    w: usize,
    pts: &mut Vec<usize>,
    mut mark: Vec<u8>,
    mut open: Vec<usize>,
) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let offsets = [-(w as isize), w as isize, 1, -1];
    let around: [isize; 8] = NEIGHBOURS.map(|(dx, dy)| dx as isize + dy as isize * w as isize);
    let mut deleted_now: Vec<usize> = Vec::new();
    // Every open pixel is listed: in `open` (in increasing order, with some
    // no longer open, weeded out once a round), in `opened` (in increasing
    // order, opened since) or in `fresh` (opened in the current sweep).
    let (mut opened, mut fresh, mut merged) = (Vec::new(), Vec::new(), Vec::new());
    let mut cand = Vec::with_capacity(open.len());
    // Candidates of this sweep that were stuck when it began and that a
    // deletion opened before their turn.
    let mut opened_ahead: BinaryHeap<Reverse<usize>> = BinaryHeap::new();
    loop {
        let mut changed = false;
        for &off in &offsets {
            if !fresh.is_empty() {
                fresh.sort_unstable();
                merged.clear();
                merge_sorted(&opened, &fresh, |i| merged.push(i));
                std::mem::swap(&mut opened, &mut merged);
                fresh.clear();
            }
            // The candidates are fixed before any of them is deleted: the
            // open pixels whose neighbour `off` is unset.
            let candidate = |i: usize| {
                buf[i] != 0 && mark[i] & STUCK == 0 && buf[(i as isize + off) as usize] == 0
            };
            cand.clear();
            merge_sorted(&open, &opened, |i| {
                if candidate(i) {
                    cand.push(i);
                }
            });
            let mut next = 0;
            loop {
                let i = match (cand.get(next), opened_ahead.peek()) {
                    (Some(&a), Some(&Reverse(b))) if b < a => {
                        opened_ahead.pop();
                        b
                    }
                    (Some(&a), _) => {
                        next += 1;
                        a
                    }
                    (None, Some(&Reverse(b))) => {
                        opened_ahead.pop();
                        b
                    }
                    (None, None) => break,
                };
                let nb = neighbourhood(buf, w, i);
                if !(SIMPLE[nb as usize] && nb.count_ones() >= 2) {
                    mark[i] |= STUCK;
                    continue;
                }
                buf[i] = 0;
                mark[i] |= DELETED_NOW;
                deleted_now.push(i);
                changed = true;
                for &o in &around {
                    let j = (i as isize + o) as usize;
                    if mark[j] & STUCK != 0 {
                        mark[j] &= !STUCK;
                        if mark[j] & LISTED == 0 {
                            mark[j] |= LISTED;
                            fresh.push(j);
                        }
                        // Still to come in this sweep, and a candidate when
                        // it began: its neighbour `off` was unset then.
                        let beyond = (j as isize + off) as usize;
                        if j > i && buf[beyond] == 0 && mark[beyond] & DELETED_NOW == 0 {
                            opened_ahead.push(Reverse(j));
                        }
                    }
                }
                // Edge neighbours that were inside are open now (they were
                // no candidates when the sweep began: `i` was set).
                for &o in &offsets {
                    let j = (i as isize + o) as usize;
                    if buf[j] != 0 && mark[j] & LISTED == 0 {
                        mark[j] |= LISTED;
                        fresh.push(j);
                    }
                }
            }
            for &i in &deleted_now {
                mark[i] &= !DELETED_NOW;
            }
            deleted_now.clear();
        }
        // Weed the lists, and take in what was opened.
        let mut keep = |i: usize| {
            let open_now = buf[i] != 0 && mark[i] & STUCK == 0;
            if !open_now {
                mark[i] &= !LISTED;
            }
            open_now
        };
        open.retain(|&i| keep(i));
        opened.retain(|&i| keep(i));
        fresh.sort_unstable();
        fresh.retain(|&i| keep(i));
        if !opened.is_empty() || !fresh.is_empty() {
            merged.clear();
            merge_sorted(&opened, &fresh, |i| merged.push(i));
            cand.clear();
            merge_sorted(&open, &merged, |i| cand.push(i));
            std::mem::swap(&mut open, &mut cand);
            opened.clear();
            fresh.clear();
        }
        if !changed {
            break;
        }
    }
    pts.retain(|&i| buf[i] != 0);
}

/// Calls `f` on the union of two increasing lists, in increasing order, once
/// for a value in both.
fn merge_sorted(a: &[usize], b: &[usize], mut f: impl FnMut(usize)) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let (x, y) = (a[i], b[j]);
        f(x.min(y));
        i += (x <= y) as usize;
        j += (y <= x) as usize;
    }
    a[i..].iter().chain(&b[j..]).for_each(|&v| f(v));
}

/// The skeleton of a binary image (non-zero = foreground) as 0/255.
/// Pixels beyond the image count as background.
///
/// ```
/// use fibregrasp::analysis::skeleton::skeletonize;
/// // A 3-pixel-thick bar thins to its middle row.
/// let mut img = image::GrayImage::new(9, 5);
/// for y in 1..4 { for x in 1..8 { img.put_pixel(x, y, image::Luma([255])); } }
/// let s = skeletonize(&img);
/// let on: Vec<(u32, u32)> = s.enumerate_pixels().filter(|p| p.2[0] > 0).map(|p| (p.0, p.1)).collect();
/// assert!(on.iter().all(|&(_, y)| y == 2), "{on:?}");
/// assert!(on.len() >= 3);
/// ```
pub fn skeletonize(mask: &GrayImage) -> GrayImage {
    let (iw, ih) = (mask.width() as usize, mask.height() as usize);
    let (w, h) = (iw + 2, ih + 2);
    let mut buf = vec![0u8; w * h];
    for y in 0..ih {
        for x in 0..iw {
            buf[(y + 1) * w + x + 1] = (mask.as_raw()[y * iw + x] != 0) as u8;
        }
    }
    thin_padded(&mut buf, w, h);
    GrayImage::from_fn(mask.width(), mask.height(), |x, y| {
        image::Luma([if buf[(y as usize + 1) * w + x as usize + 1] != 0 {
            255
        } else {
            0
        }])
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::analysis::label::{label, Connectivity};
    use proptest::prelude::*;

    /// Number of 8-connected foreground and 4-connected background
    /// components (the topology thinning must keep).
    pub(crate) fn topology(img: &GrayImage) -> (usize, usize) {
        // Pad so the outside background is one component.
        let padded = GrayImage::from_fn(img.width() + 2, img.height() + 2, |x, y| {
            if x == 0 || y == 0 || x > img.width() || y > img.height() {
                image::Luma([0])
            } else {
                *img.get_pixel(x - 1, y - 1)
            }
        });
        let inv = GrayImage::from_fn(padded.width(), padded.height(), |x, y| {
            image::Luma([255 - padded.get_pixel(x, y)[0].min(1) * 255])
        });
        (
            label(&padded, Connectivity::Eight).blobs.len(),
            label(&inv, Connectivity::Four).blobs.len(),
        )
    }

    /// The image's set pixels in a buffer with a one-pixel pad (as thinning
    /// wants it), its width, and the set pixels' indices in order.
    fn padded(img: &GrayImage) -> (Vec<u8>, usize, Vec<usize>) {
        let (pw, ph) = (img.width() as usize + 2, img.height() as usize + 2);
        let mut buf = vec![0u8; pw * ph];
        for (x, y, p) in img.enumerate_pixels() {
            buf[(y as usize + 1) * pw + x as usize + 1] = (p[0] != 0) as u8;
        }
        let pts = (0..pw * ph).filter(|&i| buf[i] != 0).collect();
        (buf, pw, pts)
    }

    /// Whether [`thin_points`] leaves the pixels the plain sweeps leave.
    fn thins_as_the_plain_sweeps(img: &GrayImage) -> Result<(), TestCaseError> {
        let (mut buf, pw, mut pts) = padded(img);
        let (mut slow, mut slow_pts) = (buf.clone(), pts.clone());
        thin_points(&mut buf, pw, &mut pts);
        thin_points_by_sweeps(&mut slow, pw, &mut slow_pts);
        prop_assert_eq!(buf, slow);
        prop_assert_eq!(pts, slow_pts);
        Ok(())
    }

    fn thick_random_shape(w: u32, h: u32, seed: u64) -> GrayImage {
        thick_shape(w, h, seed, 3.5)
    }

    /// A few random segments up to `r_max` pixels in radius.
    fn thick_shape(w: u32, h: u32, seed: u64, r_max: f64) -> GrayImage {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut img = GrayImage::new(w, h);
        // A few thick random segments.
        for _ in 0..rng.gen_range(1..4) {
            let (x0, y0) = (rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64));
            let (x1, y1) = (rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64));
            let r: f64 = rng.gen_range(0.6..r_max);
            for y in 0..h {
                for x in 0..w {
                    let (px, py) = (x as f64, y as f64);
                    let (dx, dy) = (x1 - x0, y1 - y0);
                    let t = (((px - x0) * dx + (py - y0) * dy) / (dx * dx + dy * dy).max(1e-9))
                        .clamp(0.0, 1.0);
                    let d = (px - x0 - t * dx).hypot(py - y0 - t * dy);
                    if d <= r {
                        img.put_pixel(x, y, image::Luma([255]));
                    }
                }
            }
        }
        img
    }

    /// The obvious sequential thinning the fast one must equal: every round,
    /// for each direction, sweep all set pixels in increasing order, take
    /// those whose neighbour in that direction is unset, then delete each in
    /// turn if it is simple and not an end point.
    /// The neighbourhood byte straight from [`NEIGHBOURS`]: bit k is set
    /// when the k-th neighbour is.
    fn neighbourhood_by_offsets(buf: &[u8], w: usize, i: usize) -> u8 {
        let mut b = 0u8;
        for (k, &(dx, dy)) in NEIGHBOURS.iter().enumerate() {
            let j = (i as isize + dx as isize + dy as isize * w as isize) as usize;
            b |= ((buf[j] != 0) as u8) << k;
        }
        b
    }

    pub(crate) fn thin_points_by_sweeps(buf: &mut [u8], w: usize, pts: &mut Vec<usize>) {
        let offsets = [-(w as isize), w as isize, 1, -1];
        loop {
            let mut changed = false;
            for &off in &offsets {
                let cand: Vec<usize> = pts
                    .iter()
                    .copied()
                    .filter(|&i| buf[(i as isize + off) as usize] == 0)
                    .collect();
                for &i in &cand {
                    let nb = neighbourhood_by_offsets(buf, w, i);
                    if SIMPLE[nb as usize] && nb.count_ones() >= 2 {
                        buf[i] = 0;
                        changed = true;
                    }
                }
                pts.retain(|&i| buf[i] != 0);
            }
            if !changed {
                break;
            }
        }
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn thinning_equals_the_plain_sweeps(
            seed in any::<u64>(), w in 3u32..60, h in 3u32..60, noise in 0.0f64..0.4
        ) {
            use rand::{Rng, SeedableRng};
            // Thick strokes (as blobs are) and random noise (every odd shape).
            let mut img = thick_random_shape(w, h, seed);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
            for p in img.pixels_mut() {
                if rng.gen_bool(noise / 2.0) {
                    p[0] = 255 - p[0];
                }
            }
            thins_as_the_plain_sweeps(&img)?;
        }

        #[test]
        fn thinning_equals_the_plain_sweeps_on_wide_blobs(seed in any::<u64>(), r in 3.0f64..9.0) {
            // Blobs many rounds deep.
            let img = thick_shape(90, 70, seed, r);
            thins_as_the_plain_sweeps(&img)?;
        }

        #[test]
        fn thinning_again_near_removed_pixels_equals_thinning_all(
            seed in any::<u64>(), w in 3u32..70, h in 3u32..70, share in 0.0f64..0.3
        ) {
            // A thinned shape with pixels taken out (as spurs are), then
            // thinned again: near those pixels only, and all of it.
            use rand::{Rng, SeedableRng};
            let img = thick_shape(w, h, seed, 4.0);
            let (mut buf, pw, mut pts) = padded(&img);
            thin_points(&mut buf, pw, &mut pts);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5bu64);
            let removed: Vec<usize> = pts.iter().copied().filter(|_| rng.gen_bool(share)).collect();
            for &i in &removed {
                buf[i] = 0;
            }
            pts.retain(|&i| buf[i] != 0);
            let (mut all, mut all_pts) = (buf.clone(), pts.clone());
            rethin_near(&mut buf, pw, &mut pts, &removed);
            thin_points(&mut all, pw, &mut all_pts);
            prop_assert_eq!(buf, all);
            prop_assert_eq!(pts, all_pts);
        }

        #[test]
        fn skeleton_is_thin_inside_and_keeps_topology(seed in any::<u64>(), w in 3u32..40, h in 3u32..40) {
            let img = thick_random_shape(w, h, seed);
            let s = skeletonize(&img);
            // Inside the blob.
            for (x, y, p) in s.enumerate_pixels() {
                if p[0] != 0 {
                    prop_assert!(img.get_pixel(x, y)[0] != 0);
                }
            }
            // Same topology.
            prop_assert_eq!(topology(&s), topology(&img));
            // One pixel wide: every pixel is an end point or not simple, so
            // no staircase corner and no 2×2 patch is left to peel.
            let (buf, pw, _) = padded(&s);
            for i in 0..buf.len() {
                if buf[i] != 0 {
                    let nb = neighbourhood(&buf, pw, i);
                    prop_assert!(!SIMPLE[nb as usize] || nb.count_ones() < 2, "removable pixel left at {}", i);
                }
            }
        }
    }

    #[test]
    fn neighbourhood_byte_follows_the_neighbour_order() {
        let w = 5;
        for bits in 0..=255u8 {
            let mut buf = vec![0u8; 25];
            buf[12] = 1;
            for (k, &(dx, dy)) in NEIGHBOURS.iter().enumerate() {
                if bits >> k & 1 == 1 {
                    buf[((2 + dy) * 5 + 2 + dx) as usize] = 7;
                }
            }
            assert_eq!(neighbourhood(&buf, w, 12), bits);
            assert_eq!(neighbourhood_by_offsets(&buf, w, 12), bits);
        }
    }

    #[test]
    fn two_pixel_diagonal_stays_connected() {
        // A two-pixel-thick diagonal, the case Zhang–Suen erases.
        let mut img = GrayImage::new(12, 12);
        for i in 1..10 {
            img.put_pixel(i, i, image::Luma([255]));
            img.put_pixel(i + 1, i, image::Luma([255]));
        }
        let s = skeletonize(&img);
        assert_eq!(topology(&s), (1, 1));
        let n = s.pixels().filter(|p| p[0] != 0).count();
        assert!(n >= 9, "{n} pixels left");
    }

    #[test]
    fn simple_point_table_examples() {
        // An end point (one neighbour) is simple; a bridge between W and E is not.
        assert!(SIMPLE[0b0000_0001]);
        assert!(!SIMPLE[0b0001_0001]);
        // The inner corner of a staircase (N and E set) is simple.
        assert!(SIMPLE[0b0000_0101]);
        // An interior pixel is not.
        assert!(!SIMPLE[0xFF]);
        assert!(!SIMPLE[0]);
    }
}
