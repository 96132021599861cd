//! Hysteresis labelling, beyond the paper's single threshold: a blob is the
//! connected set of pixels at or above a lower level `low` that holds at
//! least one pixel at or above T. Pixels ≥ T seed the objects as the paper's
//! threshold does; the lower level lets a fibre that dips below T over a few
//! pixels (a twisted stretch, a thin fibre in noise) stay one blob instead of
//! falling into pieces, while noise that never reaches T stays background.
//!
//! A pixel below T joins only where its four edge neighbours are all at or
//! above `low`: inside a dim stretch, not on a fibre's rim. Without that rule
//! every blob would grow by the half pixel or so between the levels T and
//! `low` on its blurred edge, and every clearance would shrink by as much
//! (on the evaluation set that turned a fibre 509 µm from its neighbour into
//! one closer than d_min = 500 µm, and the rotation study's grasp points
//! apart by 1.1 µm instead of 0.5). A dim stretch at least three pixels wide
//! at `low` stays joined through its core.
//!
//! With `low == T` it is exactly the paper's labelling at T. The cost is one
//! run extraction at `low` (testing the neighbours only of pixels below T), a scan of each blob's pixels until one reaches T (at
//! once for a fibre, the whole of a speck of noise), and a second union–find
//! over the seeded runs, so that the blobs are numbered by their first pixel
//! as the paper's step 1 wants.
//!
//! ```
//! use fibregrasp::analysis::hysteresis::label_hysteresis;
//! use fibregrasp::analysis::label::Connectivity;
//! // A bright bar that dips to 45 in the middle, and a dim speck at 50.
//! let row = [0, 90, 90, 45, 90, 90, 0, 0, 50, 0];
//! let img = image::GrayImage::from_fn(10, 5, |x, y| {
//!     image::Luma([if (1..4).contains(&y) { row[x as usize] } else { 0 }])
//! });
//! let at_t = label_hysteresis(&img, 60, 60, Connectivity::Eight);
//! assert_eq!(at_t.blobs.len(), 2); // the paper's: the bar in two pieces
//! let hyst = label_hysteresis(&img, 60, 40, Connectivity::Eight);
//! assert_eq!(hyst.blobs.len(), 1); // one bar; the speck never reaches T
//! assert_eq!(hyst.blobs[0].area, 13); // 4 × 3 bright, and the dim core
//! ```

use image::GrayImage;

use super::label::{label_runs, runs_where_on, Connectivity, Labelling, Run};

/// Labels the pixels `>= low` of `grey`, keeping only the blobs with a pixel
/// `>= high`. `low` above `high` is taken as `high`.
pub fn label_hysteresis(grey: &GrayImage, high: u8, low: u8, conn: Connectivity) -> Labelling {
    label_hysteresis_on(grey, high, low, conn, None)
}

/// [`label_hysteresis`], with the runs found on `pool`'s threads if given:
/// the same labelling.
pub fn label_hysteresis_on(
    grey: &GrayImage,
    high: u8,
    low: u8,
    conn: Connectivity,
    pool: Option<&rayon::ThreadPool>,
) -> Labelling {
    let (w, h) = (grey.width() as usize, grey.height() as usize);
    let data = grey.as_raw();
    if low >= high {
        let (runs, row_start) =
            runs_where_on(data, w, h, high, high, |x, y| data[y * w + x] >= high, pool);
        return label_runs(grey.width(), grey.height(), runs, row_start, conn);
    }
    let (runs, row_start) = runs_where_on(
        data,
        w,
        h,
        low,
        high,
        |x, y| on(data, w, h, x, y, high, low),
        pool,
    );
    let lab = label_runs(grey.width(), grey.height(), runs, row_start, conn);
    let seeded: Vec<bool> = lab
        .blobs
        .iter()
        .map(|b| {
            b.runs.iter().any(|&i| {
                let r = lab.runs[i as usize];
                let row = &data[r.y as usize * w..];
                row[r.x0 as usize..=r.x1 as usize]
                    .iter()
                    .any(|&v| v >= high)
            })
        })
        .collect();
    if seeded.iter().all(|&s| s) {
        return lab;
    }
    let mut runs = Vec::with_capacity(lab.runs.len());
    let mut row_start = Vec::with_capacity(h + 1);
    for y in 0..h {
        row_start.push(runs.len() as u32);
        let (a, b) = (lab.row_start[y] as usize, lab.row_start[y + 1] as usize);
        for k in a..b {
            if seeded[lab.run_blob[k] as usize] {
                runs.push(lab.runs[k]);
            }
        }
    }
    row_start.push(runs.len() as u32);
    label_runs(grey.width(), grey.height(), runs, row_start, conn)
}

/// The pieces blob `blob` falls into at `high` alone, each as its centroid
/// `[x, y]`, pieces of fewer than `min_area` pixels (noise) left out: two
/// or more mean that the hysteresis held the blob together through a dim
/// stretch, which the object's reason says. Run-based union–find over the
/// blob's stretches of pixels `>= high` ([`label_runs`], 8-connected), so it
/// costs about the blob's pixels and a row index, never its bounding box.
pub fn pieces_at(
    lab: &Labelling,
    grey: &GrayImage,
    blob: usize,
    high: u8,
    min_area: u32,
) -> Vec<[f64; 2]> {
    let pieces = labelled_at(lab, grey, blob, high);
    (0..pieces.blobs.len())
        .filter(|&p| pieces.blobs[p].area >= min_area)
        .map(|p| {
            let (mut sx, mut sy) = (0.0, 0.0);
            for r in pieces.blob_runs(p) {
                let n = r.len() as f64;
                sx += (r.x0 + r.x1) as f64 / 2.0 * n;
                sy += r.y as f64 * n;
            }
            let n = pieces.blobs[p].area as f64;
            [sx / n, sy / n]
        })
        .collect()
}

/// Blob `blob`'s pixels `>= high`, labelled again (8-connected): the pieces
/// it falls into at that level, as a labelling of their own.
pub fn labelled_at(lab: &Labelling, grey: &GrayImage, blob: usize, high: u8) -> Labelling {
    let w = grey.width() as usize;
    let data = grey.as_raw();
    // The stretches of the blob's runs at or above `high`, labelled again.
    let mut segs: Vec<Run> = Vec::new();
    for r in lab.blob_runs(blob) {
        let row = &data[r.y as usize * w..];
        let mut x = r.x0;
        while x <= r.x1 {
            if row[x as usize] < high {
                x += 1;
                continue;
            }
            let x0 = x;
            while x <= r.x1 && row[x as usize] >= high {
                x += 1;
            }
            segs.push(Run {
                y: r.y,
                x0,
                x1: x - 1,
            });
        }
    }
    let mut row_start = Vec::with_capacity(grey.height() as usize + 1);
    let mut k = 0;
    for y in 0..=grey.height() {
        while k < segs.len() && segs[k].y < y {
            k += 1;
        }
        row_start.push(k as u32);
    }
    label_runs(
        grey.width(),
        grey.height(),
        segs,
        row_start,
        Connectivity::Eight,
    )
}

/// Whether pixel `i` (column `x` of a `w × h` buffer, row `y`) is in the
/// mask: at least `high`, or at least `low` with its four edge neighbours.
#[inline]
fn on(data: &[u8], w: usize, h: usize, x: usize, y: usize, high: u8, low: u8) -> bool {
    let i = y * w + x;
    let v = data[i];
    if v >= high {
        return true;
    }
    v >= low
        && x > 0
        && x + 1 < w
        && y > 0
        && y + 1 < h
        && data[i - 1] >= low
        && data[i + 1] >= low
        && data[i - w] >= low
        && data[i + w] >= low
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The obvious hysteresis: grow the pixels ≥ high through pixels ≥ low
    /// whose four neighbours are ≥ low, by repeated dilation, then label
    /// what was reached.
    fn grown(img: &GrayImage, high: u8, low: u8) -> GrayImage {
        let (w, h) = (img.width() as i64, img.height() as i64);
        let at = |x: i64, y: i64| {
            if x < 0 || y < 0 || x >= w || y >= h {
                0
            } else {
                img.as_raw()[(y * w + x) as usize]
            }
        };
        let core = |x: i64, y: i64| {
            at(x, y) >= low
                && x > 0
                && y > 0
                && x + 1 < w
                && y + 1 < h
                && [(-1, 0), (1, 0), (0, -1), (0, 1)]
                    .iter()
                    .all(|&(dx, dy)| at(x + dx, y + dy) >= low)
        };
        let mut on: Vec<bool> = img.as_raw().iter().map(|&v| v >= high).collect();
        loop {
            let mut changed = false;
            for y in 0..h {
                for x in 0..w {
                    let i = (y * w + x) as usize;
                    if on[i] || !core(x, y) {
                        continue;
                    }
                    let near = (-1..=1).any(|dy| {
                        (-1..=1).any(|dx| {
                            let (a, b) = (x + dx, y + dy);
                            a >= 0 && b >= 0 && a < w && b < h && on[(b * w + a) as usize]
                        })
                    });
                    if near {
                        on[i] = true;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let data = on.iter().map(|&o| if o { 255 } else { 0 }).collect();
        GrayImage::from_raw(img.width(), img.height(), data).unwrap()
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn hysteresis_equals_growing_the_seeds(
            w in 1u32..80, h in 1u32..20, seed in any::<u64>(), low in 1u8..120, gap in 0u8..100
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let data: Vec<u8> = (0..w * h).map(|_| rng.gen()).collect();
            let img = GrayImage::from_raw(w, h, data).unwrap();
            let high = low.saturating_add(gap);
            let got = label_hysteresis(&img, high, low, Connectivity::Eight);
            let want = super::super::label::label(&grown(&img, high, low), Connectivity::Eight);
            prop_assert_eq!(&got, &want);
            // In bands on three threads (more bands than rows, at times):
            // the same labelling.
            static POOL: std::sync::OnceLock<rayon::ThreadPool> = std::sync::OnceLock::new();
            let pool = POOL.get_or_init(|| {
                rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap()
            });
            let banded = label_hysteresis_on(&img, high, low, Connectivity::Eight, Some(pool));
            prop_assert_eq!(banded, want);
        }
    }

    #[test]
    fn a_dim_stretch_keeps_a_thin_fibre_whole() {
        // A three-pixel-wide diagonal fibre at 80 dimmed to 50 over 6 pixels.
        let img = GrayImage::from_fn(40, 40, |x, y| {
            let on_fibre = (x as i64 - y as i64).abs() <= 2;
            let dim = (17..23).contains(&x);
            image::Luma([match (on_fibre, dim) {
                (true, true) => 50,
                (true, false) => 80,
                _ => 12,
            }])
        });
        assert_eq!(
            label_hysteresis(&img, 60, 60, Connectivity::Eight)
                .blobs
                .len(),
            2
        );
        let lab = label_hysteresis(&img, 60, 40, Connectivity::Eight);
        assert_eq!(lab.blobs.len(), 1);
        assert_eq!(lab.blobs[0].bbox, [0, 0, 39, 39]);
    }

    #[test]
    fn the_pieces_at_t_of_a_blob_held_together_are_counted() {
        // The fibre of the test above: two pieces at T, one blob below.
        let img = GrayImage::from_fn(40, 40, |x, y| {
            let on_fibre = (x as i64 - y as i64).abs() <= 2;
            image::Luma([match (on_fibre, (17..23).contains(&x)) {
                (true, true) => 50,
                (true, false) => 80,
                _ => 12,
            }])
        });
        let lab = label_hysteresis(&img, 60, 40, Connectivity::Eight);
        let pieces = pieces_at(&lab, &img, 0, 60, 4);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert!(pieces[0][0] < 17.0 && pieces[1][0] > 22.0, "{pieces:?}");
        // One noise pixel at T inside the dim stretch is no piece.
        let mut noisy = img.clone();
        noisy.put_pixel(20, 20, image::Luma([70]));
        let lab = label_hysteresis(&noisy, 60, 40, Connectivity::Eight);
        assert_eq!(pieces_at(&lab, &noisy, 0, 60, 4).len(), 2);
        let whole = label_hysteresis(&img, 45, 40, Connectivity::Eight);
        assert_eq!(pieces_at(&whole, &img, 0, 45, 4).len(), 1);
    }

    #[test]
    fn a_rim_between_the_levels_does_not_widen_the_blob() {
        // A bar at 100 with a one-pixel rim at 50 on either side.
        let img = GrayImage::from_fn(30, 9, |_, y| {
            image::Luma([match y {
                4 => 100,
                3 | 5 => 50,
                _ => 10,
            }])
        });
        let paper = label_hysteresis(&img, 60, 60, Connectivity::Eight);
        let hyst = label_hysteresis(&img, 60, 40, Connectivity::Eight);
        assert_eq!(hyst, paper);
    }
}
