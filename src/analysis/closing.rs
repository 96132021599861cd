//! Morphological closing with a disc (the paper's "the remaining blobs are
//! morphologically closed to smooth their edges").
//!
//! The disc of radius r is the pixels with dx² + dy² ≤ r²; its half-width
//! in the row dy away from the centre is ⌊√(r² − dy²)⌋. Both operations work
//! on each row's runs of set pixels ([`RowRuns`]), not on pixels, so their
//! cost grows with the blob's outline rather than with its window: a
//! cluster's bounding box is mostly empty, and a fibre's row crosses it in
//! one or two runs.
//!
//! - Dilation: row y of the result is the union, over the rows dy away, of
//!   their runs widened by the half-width at dy (clipped to the buffer).
//! - Erosion: a pixel stays when, in every row dy away, it lies inside a run
//!   shrunk by the half-width at dy; so row y is the intersection over dy of
//!   the shrunk runs. Everything outside the buffer counts as unset.
//!
//! Both are exact (a property test compares them with the definition).
//! Buffers are row-major `u8`, 0 unset and non-zero set.

/// A binary buffer as the runs of set pixels of each row: maximal runs
/// `[x0, x1]` (inclusive), in increasing order, never touching.
///
/// ```
/// use fibregrasp::analysis::closing::RowRuns;
/// let buf = vec![1, 1, 0, 1, 0, 0, 0, 1, 1];
/// let r = RowRuns::from_buffer(&buf, 3, 3);
/// assert_eq!(r.row(0), &[[0, 1]]);
/// assert_eq!(r.row(1), &[[0, 0]]);
/// assert_eq!(r.row(2), &[[1, 2]]);
/// assert_eq!(r.to_buffer(), buf);
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RowRuns {
    /// Buffer width.
    pub w: usize,
    /// Buffer height.
    pub h: usize,
    /// Every run, row after row.
    pub runs: Vec<[u32; 2]>,
    /// `runs[row_start[y]..row_start[y + 1]]` are row y's runs (`h + 1` entries).
    pub row_start: Vec<u32>,
}

impl RowRuns {
    /// The runs of a row-major buffer of `w × h` pixels.
    pub fn from_buffer(src: &[u8], w: usize, h: usize) -> RowRuns {
        let (runs, row_start) = super::label::buffer_runs_at(src, w, h, 1);
        RowRuns {
            w,
            h,
            runs: runs.iter().map(|r| [r.x0, r.x1]).collect(),
            row_start,
        }
    }

    /// Runs given row by row as `(y, [x0, x1])`, in increasing order of `y`
    /// then `x0`, maximal (not touching) and inside `w × h` (as a blob's
    /// runs from labelling are, shifted into its window).
    ///
    /// ```
    /// use fibregrasp::analysis::closing::RowRuns;
    /// let r = RowRuns::from_row_runs(4, 3, [(0, [1, 2]), (2, [0, 0]), (2, [2, 3])]);
    /// assert_eq!(r.to_buffer(), vec![0, 1, 1, 0, 0, 0, 0, 0, 1, 0, 1, 1]);
    /// ```
    pub fn from_row_runs(
        w: usize,
        h: usize,
        rows: impl IntoIterator<Item = (usize, [u32; 2])>,
    ) -> RowRuns {
        let mut runs = Vec::new();
        let mut row_start = Vec::with_capacity(h + 1);
        for (y, run) in rows {
            assert!(
                y < h && run[0] <= run[1] && (run[1] as usize) < w,
                "run {run:?} of row {y} is not inside {w}×{h}"
            );
            assert!(
                y + 1 >= row_start.len(),
                "runs are not in increasing order of rows"
            );
            while row_start.len() <= y {
                row_start.push(runs.len() as u32);
            }
            if let Some(last) = runs.last() {
                let last: &[u32; 2] = last;
                assert!(
                    row_start[y] as usize == runs.len() || last[1] + 1 < run[0],
                    "runs of row {y} are not maximal and in increasing order"
                );
            }
            runs.push(run);
        }
        while row_start.len() <= h {
            row_start.push(runs.len() as u32);
        }
        RowRuns {
            w,
            h,
            runs,
            row_start,
        }
    }

    /// The runs of row `y`.
    pub fn row(&self, y: usize) -> &[[u32; 2]] {
        &self.runs[self.row_start[y] as usize..self.row_start[y + 1] as usize]
    }

    /// Number of set pixels.
    pub fn area(&self) -> usize {
        self.runs.iter().map(|r| (r[1] - r[0] + 1) as usize).sum()
    }

    /// The row-major buffer, 1 set and 0 unset.
    pub fn to_buffer(&self) -> Vec<u8> {
        let mut out = vec![0u8; self.w * self.h];
        for y in 0..self.h {
            let row = &mut out[y * self.w..(y + 1) * self.w];
            for r in self.row(y) {
                row[r[0] as usize..=r[1] as usize].fill(1);
            }
        }
        out
    }

    /// The set pixels' buffer indices, in increasing order.
    pub fn indices(&self) -> Vec<usize> {
        let mut v = Vec::with_capacity(self.area());
        for y in 0..self.h {
            for r in self.row(y) {
                v.extend(y * self.w + r[0] as usize..=y * self.w + r[1] as usize);
            }
        }
        v
    }
}

fn half_widths(r: u32) -> Vec<u32> {
    (0..=r)
        .map(|dy| (((r * r - dy * dy) as f64).sqrt() + 1e-9).floor() as u32)
        .collect()
}

/// Dilation of runs by the disc of radius `r`.
pub fn dilate_runs(src: &RowRuns, r: u32) -> RowRuns {
    let (w, h) = (src.w, src.h);
    if r == 0 || w == 0 {
        return src.clone();
    }
    let hw = half_widths(r);
    let r = r as usize;
    let mut runs = Vec::with_capacity(src.runs.len() + 2 * r);
    let mut row_start = Vec::with_capacity(h + 1);
    let mut widened: Vec<[u32; 2]> = Vec::new();
    let max_x = w as u32 - 1;
    for y in 0..h {
        row_start.push(runs.len() as u32);
        widened.clear();
        for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
            let k = hw[yy.abs_diff(y)];
            widened.extend(
                src.row(yy)
                    .iter()
                    .map(|&[a, b]| [a.saturating_sub(k), (b + k).min(max_x)]),
            );
        }
        if widened.is_empty() {
            continue;
        }
        widened.sort_unstable_by_key(|v| v[0]);
        let mut cur = widened[0];
        for &[a, b] in &widened[1..] {
            if a <= cur[1] + 1 {
                cur[1] = cur[1].max(b);
            } else {
                runs.push(cur);
                cur = [a, b];
            }
        }
        runs.push(cur);
    }
    row_start.push(runs.len() as u32);
    RowRuns {
        w,
        h,
        runs,
        row_start,
    }
}

/// The runs shrunk by `k` at both ends (those that survive).
fn shrunk(row: &[[u32; 2]], k: u32) -> impl Iterator<Item = [u32; 2]> + '_ {
    row.iter()
        .filter(move |v| v[1] - v[0] >= 2 * k)
        .map(move |&[a, b]| [a + k, b - k])
}

/// Erosion of runs by the disc of radius `r`; pixels outside the buffer are
/// unset.
pub fn erode_runs(src: &RowRuns, r: u32) -> RowRuns {
    let (w, h) = (src.w, src.h);
    if r == 0 {
        return src.clone();
    }
    let hw = half_widths(r);
    let r = r as usize;
    let mut runs = Vec::with_capacity(src.runs.len());
    let mut row_start = Vec::with_capacity(h + 1);
    let (mut cur, mut next): (Vec<[u32; 2]>, Vec<[u32; 2]>) = (Vec::new(), Vec::new());
    for y in 0..h {
        row_start.push(runs.len() as u32);
        if y < r || y + r >= h {
            continue; // the disc reaches outside the buffer
        }
        cur.clear();
        cur.extend(shrunk(src.row(y - r), hw[r]));
        for yy in y - r + 1..=y + r {
            if cur.is_empty() {
                break;
            }
            // Intersect two increasing lists of disjoint runs.
            next.clear();
            let mut other = shrunk(src.row(yy), hw[yy.abs_diff(y)]).peekable();
            let mut i = 0;
            while i < cur.len() {
                let Some(&o) = other.peek() else { break };
                let c = cur[i];
                let (a, b) = (c[0].max(o[0]), c[1].min(o[1]));
                if a <= b {
                    next.push([a, b]);
                }
                if c[1] < o[1] {
                    i += 1;
                } else {
                    other.next();
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        runs.extend_from_slice(&cur);
    }
    row_start.push(runs.len() as u32);
    RowRuns {
        w,
        h,
        runs,
        row_start,
    }
}

/// Closing of runs (dilation, then erosion) by the disc of radius `r`; the
/// same margin as for [`close`] applies.
pub fn close_runs(src: &RowRuns, r: u32) -> RowRuns {
    erode_runs(&dilate_runs(src, r), r)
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
    dilate_runs(&RowRuns::from_buffer(src, w, h), r).to_buffer()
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
    erode_runs(&RowRuns::from_buffer(src, w, h), r).to_buffer()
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
    close_runs(&RowRuns::from_buffer(src, w, h), r).to_buffer()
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
        #![proptest_config(crate::property_cases::config(256))]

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

        #[test]
        fn closing_equals_the_definition_on_sparse_shapes(
            w in 1usize..70, h in 1usize..40, r in 0u32..6, seed in any::<u64>(), p in 0.0f64..0.3
        ) {
            // Sparse speckle plus a few bars: several runs per row, gaps of
            // every width, runs touching the buffer's edges.
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut m: Vec<u8> = (0..w * h).map(|_| rng.gen_bool(p) as u8).collect();
            for _ in 0..rng.gen_range(0..4) {
                let (y, x0) = (rng.gen_range(0..h), rng.gen_range(0..w));
                let x1 = rng.gen_range(x0..w);
                let t = rng.gen_range(1..4).min(h - y);
                for yy in y..y + t {
                    m[yy * w + x0..=yy * w + x1].fill(1);
                }
            }
            let from_buf = RowRuns::from_buffer(&m, w, h);
            let rows: Vec<(usize, [u32; 2])> = (0..h)
                .flat_map(|y| from_buf.row(y).iter().map(move |&r| (y, r)))
                .collect();
            prop_assert_eq!(&RowRuns::from_row_runs(w, h, rows), &from_buf);
            let want = brute(&brute(&m, w, h, r as i64, true), w, h, r as i64, false);
            let runs = close_runs(&RowRuns::from_buffer(&m, w, h), r);
            // Maximal runs: the same set always has the same runs.
            prop_assert_eq!(&runs, &RowRuns::from_buffer(&want, w, h));
            prop_assert_eq!(close(&m, w, h, r), want.clone());
            let idx: Vec<usize> = (0..w * h).filter(|&i| want[i] != 0).collect();
            prop_assert_eq!(runs.indices(), idx);
            prop_assert_eq!(runs.area(), want.iter().filter(|&&v| v != 0).count());
        }
    }
}
