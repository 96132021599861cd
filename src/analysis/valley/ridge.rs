//! Seeds for a division on the ridges beside each floor line: where the cuts
//! leave the two fibres of a pair joined around a line's ends, the ridges on
//! either side still tell them apart.
//!
//! On the hard synthetic set most pairs that stayed fused were cut along
//! part of their length only: noise breaks the floor into lines with gaps
//! between them, and a line ends before the pair parts, so one piece holds
//! both fibres around the gaps and ends, and the pieces the lines did cut
//! off are too short to be parts. From seeds on both ridges the flood along
//! the brightest way ([`super::flood`]) carries each fibre's seed along its
//! own ridge, and where the floor was not found the two floods meet at the
//! darkest pixels between them: the valley.

use crate::analysis::geometry::PIXEL_EXTENT;
use crate::geom::fit_line;

use super::flood::NO_PART;
use super::rule::Line;

/// How far across a floor pixel (px) its ridge is looked for on each side:
/// the steps at which the floor test reads its ridges (2–3 px along rows and
/// columns, 1.4–2.8 along diagonals), and the pixel next to the floor.
const ACROSS: [f64; 5] = [1.0, 1.5, 2.0, 2.5, 3.0];

/// The floor pixels within this distance (px) of a floor pixel give its
/// line's local direction.
const LOCAL: f64 = 4.0;

/// Seeds on the ridges beside the floor `lines` at least `min_len` long:
/// per pixel of the blob (numbered 0..`n`), the seed it is in or
/// [`NO_PART`], and how many seeds. Each line has a seed on each side, the
/// brightest pixel within [`ACROSS`] of each of its pixels along the line's
/// local normal; `at` numbers an image pixel of the blob that may be a seed
/// (none on a cut), `grey` holds the blob's grey levels. A pixel two seeds
/// claim is in neither.
pub(super) fn seeds(
    n: usize,
    at: impl Fn(i64, i64) -> Option<usize>,
    grey: &[u8],
    lines: &[Line],
    min_len: f64,
) -> (Vec<u32>, usize) {
    let mut seed = vec![NO_PART; n];
    let mut clash = vec![false; n];
    let mut next = 0u32;
    for (px, ends) in lines {
        if crate::geom::dist(ends[0], ends[1]) + PIXEL_EXTENT < min_len {
            continue;
        }
        let pts: Vec<[f64; 2]> = px.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
        let d = crate::geom::dist(ends[0], ends[1]).max(1e-9);
        let chord = [(ends[1][0] - ends[0][0]) / d, (ends[1][1] - ends[0][1]) / d];
        for (k, p) in pts.iter().enumerate() {
            let u = local_normal(&pts, k, chord);
            for (side, s) in [(0, -1.0), (1, 1.0)] {
                let mut best: Option<usize> = None;
                for t in ACROSS {
                    let x = (p[0] + s * t * u[0]).round() as i64;
                    let y = (p[1] + s * t * u[1]).round() as i64;
                    if let Some(i) = at(x, y) {
                        if best.is_none_or(|j| grey[i] > grey[j]) {
                            best = Some(i);
                        }
                    }
                }
                if let Some(i) = best {
                    let label = next + side;
                    if seed[i] == NO_PART && !clash[i] {
                        seed[i] = label;
                    } else if seed[i] != label {
                        clash[i] = true;
                    }
                }
            }
        }
        next += 2;
    }
    for (s, &c) in seed.iter_mut().zip(&clash) {
        if c {
            *s = NO_PART;
        }
    }
    // Numbered 0.. in order of first use, the empty ones left out.
    let mut ids = vec![NO_PART; next as usize];
    let mut count = 0u32;
    for s in seed.iter_mut().filter(|s| **s != NO_PART) {
        let id = &mut ids[*s as usize];
        if *id == NO_PART {
            *id = count;
            count += 1;
        }
        *s = *id;
    }
    (seed, count as usize)
}

/// The unit normal of a floor line at its pixel `k`: across the principal
/// axis ([`fit_line`]) of the line's pixels within [`LOCAL`] of it, or of its `chord`
/// (the unit direction from end to end) where those are too few to tell.
fn local_normal(pts: &[[f64; 2]], k: usize, chord: [f64; 2]) -> [f64; 2] {
    let p = pts[k];
    let near = pts.iter().map(|q| [q[0] - p[0], q[1] - p[1]]);
    let near = near.filter(|[dx, dy]| dx * dx + dy * dy <= LOCAL * LOCAL);
    let u = match fit_line(near) {
        // Pointing the way of the chord from end to end, so that one side
        // of the line is one side all along it (the axis alone turns over
        // where the line passes the vertical).
        Some((_, u, m)) if m >= 3.0 => {
            if u[0] * chord[0] + u[1] * chord[1] < 0.0 {
                [-u[0], -u[1]]
            } else {
                u
            }
        }
        _ => chord,
    };
    [-u[1], u[0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seeds beside `line` in a `w × h` blob that fills its box (pixels
    /// numbered in raster order, the line's own cut), grey levels `grey`.
    fn seeds_of(
        w: usize,
        h: usize,
        line: Vec<[u32; 2]>,
        grey: impl Fn(usize, usize) -> u8,
    ) -> Vec<u32> {
        let g: Vec<u8> = (0..w * h).map(|i| grey(i % w, i / w)).collect();
        let on_line = |x: i64, y: i64| line.iter().any(|p| p[0] as i64 == x && p[1] as i64 == y);
        let at = |x: i64, y: i64| {
            ((0..w as i64).contains(&x) && (0..h as i64).contains(&y) && !on_line(x, y))
                .then_some(y as usize * w + x as usize)
        };
        let ends = [
            [line[0][0] as f64, line[0][1] as f64],
            [
                line[line.len() - 1][0] as f64,
                line[line.len() - 1][1] as f64,
            ],
        ];
        let (seed, count) = seeds(w * h, at, &g, &[(line.clone(), ends)], 10.0);
        assert_eq!(count, 2);
        seed
    }

    #[test]
    fn a_line_has_a_seed_on_each_ridge_beside_it() {
        // A floor along row 5, ridges along rows 3 and 7.
        let (w, h) = (30, 11);
        let line: Vec<[u32; 2]> = (3..27).map(|x| [x, 5]).collect();
        let seed = seeds_of(w, h, line, |_, y| if y == 3 || y == 7 { 200 } else { 90 });
        for (i, &s) in seed.iter().enumerate() {
            let y = i / w;
            if s != NO_PART {
                assert!(y == 3 || y == 7, "a seed at row {y}");
            }
        }
        let above = seed[3 * w + 10];
        let below = seed[7 * w + 10];
        assert!(above != NO_PART && below != NO_PART && above != below);
        assert!((3..27).all(|x| seed[3 * w + x] == above && seed[7 * w + x] == below));
    }

    #[test]
    fn a_line_past_the_vertical_keeps_its_sides() {
        // Nearly vertical, leaning one column over 40 rows: the principal
        // axis turns over along it, the sides must not.
        let (w, h) = (21, 44);
        let line: Vec<[u32; 2]> = (2..42).map(|y| [10 - (y >= 22) as u32, y]).collect();
        let ridge = |x: usize, y: usize| {
            let c = 10 - (y >= 22) as usize;
            if x + 2 == c || x == c + 2 {
                200
            } else {
                90
            }
        };
        let seed = seeds_of(w, h, line, ridge);
        let (left, right) = (seed[10 * w + 8], seed[10 * w + 12]);
        assert!(left != NO_PART && right != NO_PART && left != right);
        for y in 2..42 {
            let c = 10 - (y >= 22) as usize;
            assert_eq!(seed[y * w + c - 2], left, "row {y}");
            assert_eq!(seed[y * w + c + 2], right, "row {y}");
        }
    }
}
