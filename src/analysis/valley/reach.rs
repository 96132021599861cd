//! The pixels within a reach of a region, along rows and columns: the
//! region grown by the square of side 2r + 1 around each of its pixels, kept
//! as intervals per row.
//!
//! Hand-written over the region's runs instead of a mask of its bounding
//! box: in a cluster of crossing fibres a region's box is many times its
//! pixels (a region of about 12,000 px in a box of 767 × 636 on the
//! benchmark's frame), and growing the box's mask was about 0.6 ms of that
//! cluster's division, where the runs take a few per cent of it.

/// A region grown by `r` pixels: per row, the columns within reach.
pub(super) struct Reach {
    /// The first row held.
    y0: i64,
    /// Per row from `y0`: the intervals of columns within reach, inclusive,
    /// in column order, disjoint and not adjacent.
    rows: Vec<Vec<(i64, i64)>>,
}

impl Reach {
    /// The pixels `px` (column and row, in raster order) grown by `r`: a
    /// pixel at (5, 5) grown by 1 is the 3 × 3 square around it (tested
    /// below).
    pub(super) fn of(px: impl IntoIterator<Item = (i64, i64)>, r: i64) -> Reach {
        // The region's runs: (row, first column, last column).
        let mut runs: Vec<(i64, i64, i64)> = Vec::new();
        for (x, y) in px {
            match runs.last_mut() {
                Some(run) if run.0 == y && run.2 + 1 == x => run.2 = x,
                _ => runs.push((y, x, x)),
            }
        }
        let (Some(first), Some(last)) = (runs.first(), runs.last()) else {
            return Reach {
                y0: 0,
                rows: Vec::new(),
            };
        };
        let y0 = first.0 - r;
        let mut rows = vec![Vec::new(); (last.0 + r - y0 + 1) as usize];
        for &(y, a, b) in &runs {
            for row in &mut rows[(y - r - y0) as usize..=(y + r - y0) as usize] {
                row.push((a - r, b + r));
            }
        }
        for row in &mut rows {
            row.sort_unstable();
            let mut merged: Vec<(i64, i64)> = Vec::with_capacity(row.len());
            for &(a, b) in row.iter() {
                match merged.last_mut() {
                    Some(m) if a <= m.1 + 1 => m.1 = m.1.max(b),
                    _ => merged.push((a, b)),
                }
            }
            *row = merged;
        }
        Reach { y0, rows }
    }

    /// Whether pixel (x, y) is within reach.
    #[inline]
    pub(super) fn contains(&self, x: i64, y: i64) -> bool {
        let Some(row) = usize::try_from(y - self.y0)
            .ok()
            .and_then(|k| self.rows.get(k))
        else {
            return false;
        };
        let k = row.partition_point(|&(a, _)| a <= x);
        k > 0 && row[k - 1].1 >= x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_pixel_grown_by_one_is_the_square_around_it() {
        let reach = Reach::of([(5, 5)], 1);
        for y in 2..9 {
            for x in 2..9 {
                let want = (4..=6).contains(&x) && (4..=6).contains(&y);
                assert_eq!(reach.contains(x, y), want, "({x}, {y})");
            }
        }
        assert!(!Reach::of([], 3).contains(0, 0));
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn the_runs_grown_hold_the_pixels_within_the_square_of_a_pixel(
            (w, h, mask, r) in (1usize..24, 1usize..18).prop_flat_map(|(w, h)| (
                Just(w),
                Just(h),
                prop::collection::vec(prop::bool::weighted(0.15), w * h),
                0i64..6,
            ))
        ) {
            let px: Vec<(i64, i64)> = (0..w * h)
                .filter(|&i| mask[i])
                .map(|i| ((i % w) as i64, (i / w) as i64))
                .collect();
            let reach = Reach::of(px.iter().copied(), r);
            for y in -r - 1..h as i64 + r + 1 {
                for x in -r - 1..w as i64 + r + 1 {
                    let want = px.iter().any(|&(u, v)| (u - x).abs() <= r && (v - y).abs() <= r);
                    prop_assert_eq!(reach.contains(x, y), want, "r {} at ({}, {})", r, x, y);
                }
            }
        }
    }
}
