//! Morphological closing with a disc (the paper's "the remaining blobs are
//! morphologically closed to smooth their edges").
//!
//! The disc of radius r is the pixels with dx² + dy² ≤ r². Dilation by it is
//! computed from each row's distance to the nearest set pixel: a pixel is in
//! the dilation when, for some dy, the row dy away has a set pixel within
//! ⌊√(r² − dy²)⌋ columns. That is exact and costs O(pixels · r), which for the
//! small radii used here beats a full distance transform. Erosion is the
//! dual, with everything outside the buffer counting as unset.
//!
//! Buffers are row-major `u8`, 0 unset and non-zero set.

/// Row-wise distance (in columns, capped at `cap`) to the nearest pixel for
/// which `set` holds; beyond the row's ends counts as `outside`.
fn row_distance(
    src: &[u8],
    w: usize,
    h: usize,
    cap: u8,
    set: impl Fn(u8) -> bool,
    outside: bool,
) -> Vec<u8> {
    let mut d = vec![cap; w * h];
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        let out = &mut d[y * w..(y + 1) * w];
        let mut last = if outside { 0u8 } else { cap };
        for x in 0..w {
            last = if set(row[x]) {
                0
            } else {
                last.saturating_add(1).min(cap)
            };
            out[x] = last;
        }
        let mut last = if outside { 0u8 } else { cap };
        for x in (0..w).rev() {
            last = if set(row[x]) {
                0
            } else {
                last.saturating_add(1).min(cap)
            };
            out[x] = out[x].min(last);
        }
    }
    d
}

fn half_widths(r: u32) -> Vec<u32> {
    (0..=r)
        .map(|dy| (((r * r - dy * dy) as f64).sqrt() + 1e-9).floor() as u32)
        .collect()
}

/// Dilation by the disc of radius `r`.
///
/// ```
/// use fibregrasp::analysis::closing::dilate;
/// let mut m = vec![0u8; 25];
/// m[12] = 1; // the centre of a 5×5 buffer
/// let d = dilate(&m, 5, 5, 1);
/// assert_eq!(d, vec![0,0,0,0,0, 0,0,1,0,0, 0,1,1,1,0, 0,0,1,0,0, 0,0,0,0,0]);
/// ```
pub fn dilate(src: &[u8], w: usize, h: usize, r: u32) -> Vec<u8> {
    if r == 0 {
        return src.iter().map(|&v| (v != 0) as u8).collect();
    }
    let hw = half_widths(r);
    let d = row_distance(src, w, h, r as u8 + 1, |v| v != 0, false);
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        let lo = y.saturating_sub(r as usize);
        let hi = (y + r as usize).min(h - 1);
        let orow = &mut out[y * w..(y + 1) * w];
        // Row by row so the inner loop runs over contiguous memory.
        for yy in lo..=hi {
            let lim = hw[yy.abs_diff(y)] as u8;
            let drow = &d[yy * w..(yy + 1) * w];
            for (o, &dv) in orow.iter_mut().zip(drow) {
                *o |= (dv <= lim) as u8;
            }
        }
    }
    out
}

/// Erosion by the disc of radius `r`; pixels outside the buffer are unset.
///
/// ```
/// use fibregrasp::analysis::closing::erode;
/// let m = vec![1u8; 9];
/// // Only the centre of a full 3×3 block keeps its whole cross inside.
/// assert_eq!(erode(&m, 3, 3, 1), vec![0,0,0, 0,1,0, 0,0,0]);
/// ```
pub fn erode(src: &[u8], w: usize, h: usize, r: u32) -> Vec<u8> {
    if r == 0 {
        return src.iter().map(|&v| (v != 0) as u8).collect();
    }
    let hw = half_widths(r);
    let d = row_distance(src, w, h, r as u8 + 1, |v| v == 0, true);
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        if y < r as usize || y + (r as usize) >= h {
            continue; // the disc reaches outside the buffer
        }
        let orow = &mut out[y * w..(y + 1) * w];
        orow.fill(1);
        for yy in y - r as usize..=y + r as usize {
            let lim = hw[yy.abs_diff(y)] as u8;
            let drow = &d[yy * w..(yy + 1) * w];
            for (o, &dv) in orow.iter_mut().zip(drow) {
                *o &= (dv > lim) as u8;
            }
        }
    }
    out
}

/// Closing (dilation, then erosion) by the disc of radius `r`. The buffer
/// needs a margin of at least `r + 1` unset pixels around the set ones, or
/// the dilation is clipped.
///
/// ```
/// use fibregrasp::analysis::closing::close;
/// // A pinhole in a 3×3 block is filled; the block keeps its shape.
/// let mut m = vec![0u8; 49];
/// for y in 2..5 { for x in 2..5 { m[y * 7 + x] = 1; } }
/// m[3 * 7 + 3] = 0;
/// let c = close(&m, 7, 7, 1);
/// let mut want = vec![0u8; 49];
/// for y in 2..5 { for x in 2..5 { want[y * 7 + x] = 1; } }
/// assert_eq!(c, want);
/// ```
pub fn close(src: &[u8], w: usize, h: usize, r: u32) -> Vec<u8> {
    erode(&dilate(src, w, h, r), w, h, r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(src: &[u8], w: usize, h: usize, r: i64, dilation: bool) -> Vec<u8> {
        let mut out = vec![0u8; w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut any = false;
                let mut all = true;
                for dy in -r..=r {
                    for dx in -r..=r {
                        if dx * dx + dy * dy > r * r {
                            continue;
                        }
                        let (nx, ny) = (x + dx, y + dy);
                        let v = nx >= 0
                            && ny >= 0
                            && nx < w as i64
                            && ny < h as i64
                            && src[(ny * w as i64 + nx) as usize] != 0;
                        any |= v;
                        all &= v;
                    }
                }
                out[(y * w as i64 + x) as usize] = if dilation { any } else { all } as u8;
            }
        }
        out
    }

    proptest! {
        #[test]
        fn dilation_and_erosion_equal_the_definition(
            w in 1usize..20, h in 1usize..20, r in 0u32..5, seed in any::<u64>(), p in 0.05f64..0.9
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let m: Vec<u8> = (0..w * h).map(|_| rng.gen_bool(p) as u8).collect();
            prop_assert_eq!(dilate(&m, w, h, r), brute(&m, w, h, r as i64, true));
            prop_assert_eq!(erode(&m, w, h, r), brute(&m, w, h, r as i64, false));
        }
    }
}
