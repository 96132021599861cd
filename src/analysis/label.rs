//! Connected-component labelling of a binary image (the paper's "8-connected
//! binary objects"), with per-blob area, bounding box and pixels.
//!
//! Blobs are stored as horizontal runs, not as a label image: a 2452×2056
//! frame holds a few thousand runs but five million pixels, and every later
//! stage (ring mask, trash removal, per-blob windows, clearance search) wants
//! runs anyway. The labelling is union–find over runs of consecutive rows
//! (the classic run-based two-pass algorithm); it was written here rather
//! than taken from `imageproc::region_labelling` because that returns a full
//! `u32` label image (20 MB to write and scan again per frame) and we would
//! then have to rebuild runs from it.

use image::GrayImage;
use rayon::prelude::*;

use super::row_mask;

/// Which neighbours connect two pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connectivity {
    /// Edge neighbours only (used for the background, dual to 8-connected
    /// foreground).
    Four,
    /// Edge and corner neighbours: the paper's blobs.
    Eight,
}

/// A horizontal run of foreground pixels `x0..=x1` in row `y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u32,
    /// First column.
    pub x0: u32,
    /// Last column (inclusive).
    pub x1: u32,
}

impl Run {
    /// Number of pixels.
    pub fn len(&self) -> u32 {
        self.x1 - self.x0 + 1
    }

    /// Runs are never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// One connected component.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Blob {
    /// Number of pixels.
    pub area: u32,
    /// `[x_min, y_min, x_max, y_max]`, inclusive.
    pub bbox: [u32; 4],
    /// The first pixel in raster order (top-most, then left-most): the key
    /// of the paper's step-1 order.
    pub first: [u32; 2],
    /// Indices into [`Labelling::runs`], in raster order.
    pub runs: Vec<u32>,
}

/// All runs of an image and the blobs they form.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Labelling {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Every foreground run, in raster order.
    pub runs: Vec<Run>,
    /// `runs[row_start[y]..row_start[y + 1]]` are the runs of row `y`.
    pub row_start: Vec<u32>,
    /// The blob of each run.
    pub run_blob: Vec<u32>,
    /// The blobs, in raster order of their first pixel.
    pub blobs: Vec<Blob>,
}

impl Labelling {
    /// The runs of row `y` with their blob ids.
    pub fn row(&self, y: u32) -> impl Iterator<Item = (Run, u32)> + '_ {
        let (a, b) = (
            self.row_start[y as usize] as usize,
            self.row_start[y as usize + 1] as usize,
        );
        (a..b).map(move |i| (self.runs[i], self.run_blob[i]))
    }

    /// The runs of a blob.
    pub fn blob_runs(&self, blob: usize) -> impl Iterator<Item = Run> + '_ {
        self.blobs[blob]
            .runs
            .iter()
            .map(move |&i| self.runs[i as usize])
    }

    /// The pixels `[x, y]` of a blob, in raster order.
    pub fn blob_pixels(&self, blob: usize) -> impl Iterator<Item = [u32; 2]> + '_ {
        self.blob_runs(blob)
            .flat_map(|r| (r.x0..=r.x1).map(move |x| [x, r.y]))
    }
}

/// The foreground runs (non-zero pixels) of a binary image, in raster order,
/// and the index of each row's first run (`height + 1` entries).
pub fn extract_runs(mask: &GrayImage) -> (Vec<Run>, Vec<u32>) {
    extract_runs_at(mask, 1)
}

/// The runs of pixels `>= t` of a grey image: binarisation and run
/// extraction in one pass, without writing a mask. Rows are skipped 32
/// pixels at a time where all are below `t` (most of a dark frame).
///
/// ```
/// use fibregrasp::analysis::label::{extract_runs, extract_runs_at};
/// use fibregrasp::analysis::threshold::binarize;
/// let img = image::GrayImage::from_fn(70, 3, |x, y| image::Luma([((x * 7 + y * 3) % 97) as u8]));
/// assert_eq!(extract_runs_at(&img, 60), extract_runs(&binarize(&img, 60)));
/// ```
pub fn extract_runs_at(grey: &GrayImage, t: u8) -> (Vec<Run>, Vec<u32>) {
    buffer_runs_at(
        grey.as_raw(),
        grey.width() as usize,
        grey.height() as usize,
        t,
    )
}

/// [`extract_runs_at`] on a row-major buffer of `w × h` pixels.
///
/// # Panics
/// When the buffer is not `w × h` long.
pub fn buffer_runs_at(data: &[u8], w: usize, h: usize, t: u8) -> (Vec<Run>, Vec<u32>) {
    assert_eq!(data.len(), w * h, "buffer is not {w}×{h}");
    runs_where(data, w, h, t, t, |x, y| data[y * w + x] >= t)
}

/// The runs of the pixels `[x, y]` for which `on` holds, in raster order,
/// and the index of each row's first run. `on` must be false wherever the
/// pixel is below `floor`, and true wherever it is at or above `sure`: it
/// is asked only of the pixels between the two, and never when `sure` is
/// not above `floor`.
pub(crate) fn runs_where(
    data: &[u8],
    w: usize,
    h: usize,
    floor: u8,
    sure: u8,
    on: impl Fn(usize, usize) -> bool,
) -> (Vec<Run>, Vec<u32>) {
    let (runs, mut row_start) = band_runs(data, w, 0..h, floor, sure, on);
    row_start.push(runs.len() as u32);
    (runs, row_start)
}

/// [`runs_where`], with the rows cut into bands whose runs are found on
/// `pool`'s threads if there is one: the same runs, in the same order.
pub(crate) fn runs_where_on(
    data: &[u8],
    w: usize,
    h: usize,
    floor: u8,
    sure: u8,
    on: impl Fn(usize, usize) -> bool + Sync + Copy,
    pool: Option<&rayon::ThreadPool>,
) -> (Vec<Run>, Vec<u32>) {
    let Some(pool) = pool else {
        return runs_where(data, w, h, floor, sure, on);
    };
    // A few bands per thread, so a thread that is preempted holds up less.
    let bands = (4 * pool.current_num_threads()).clamp(1, h.max(1));
    let per = h.div_ceil(bands).max(1);
    let parts: Vec<(Vec<Run>, Vec<u32>)> = pool.install(|| {
        (0..bands)
            .into_par_iter()
            .map(|k| {
                let rows = (k * per).min(h)..((k + 1) * per).min(h);
                band_runs(data, w, rows, floor, sure, on)
            })
            .collect()
    });
    let mut runs = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
    let mut row_start = Vec::with_capacity(h + 1);
    for (band, starts) in parts {
        let offset = runs.len() as u32;
        row_start.extend(starts.iter().map(|&s| s + offset));
        runs.extend(band);
    }
    row_start.push(runs.len() as u32);
    (runs, row_start)
}

/// The runs of rows `rows` (see [`runs_where`]) and the index of each of
/// those rows' first run among them (no closing entry), read from the rows'
/// masks at `floor` and `sure` ([`row_mask`]): `on` is asked only of the
/// pixels between the two. Inlined, so that `on` is compiled into the loop
/// (2 M instructions a frame otherwise).
#[inline(always)]
fn band_runs(
    data: &[u8],
    w: usize,
    rows: std::ops::Range<usize>,
    floor: u8,
    sure: u8,
    on: impl Fn(usize, usize) -> bool,
) -> (Vec<Run>, Vec<u32>) {
    let mut runs = Vec::new();
    let mut row_start = Vec::with_capacity(rows.len());
    for y in rows {
        row_start.push(runs.len() as u32);
        let row = &data[y * w..(y + 1) * w];
        // The first column of the run still open at the word's start.
        let mut open: Option<usize> = None;
        for (k, px) in row.chunks(row_mask::WORD).enumerate() {
            let base = k * row_mask::WORD;
            let mut m = row_mask::at_least(px, floor);
            if m == 0 && open.is_none() {
                continue;
            }
            if sure > floor && m != 0 {
                let s = row_mask::at_least(px, sure);
                let mut ask = m & !s;
                m = s;
                while ask != 0 {
                    let i = ask.trailing_zeros() as usize;
                    ask &= ask - 1;
                    if on(base + i, y) {
                        m |= 1 << i;
                    }
                }
            }
            // The word's runs of set bits: `m` has none beyond `px.len()`.
            let n = px.len();
            let mut i = 0usize;
            while i < n {
                let rest = m >> i;
                match open {
                    Some(x0) => {
                        i += ((!rest).trailing_zeros() as usize).min(n - i);
                        if i < n {
                            runs.push(Run {
                                y: y as u32,
                                x0: x0 as u32,
                                x1: (base + i - 1) as u32,
                            });
                            open = None;
                        }
                    }
                    None => {
                        if rest == 0 {
                            break;
                        }
                        i += rest.trailing_zeros() as usize;
                        open = Some(base + i);
                    }
                }
            }
        }
        if let Some(x0) = open {
            runs.push(Run {
                y: y as u32,
                x0: x0 as u32,
                x1: (w - 1) as u32,
            });
        }
    }
    (runs, row_start)
}

/// Labels the pixels `>= t` of a grey image (see [`extract_runs_at`]).
pub fn label_at(grey: &GrayImage, t: u8, conn: Connectivity) -> Labelling {
    let (runs, row_start) = extract_runs_at(grey, t);
    label_runs(grey.width(), grey.height(), runs, row_start, conn)
}

/// Labels the non-zero pixels of a binary image.
///
/// ```
/// use fibregrasp::analysis::label::{label, Connectivity};
/// // Two diagonal pixels are one blob under 8-connectivity, two under 4.
/// let img = image::GrayImage::from_raw(3, 3, vec![
///     255, 0, 0,
///     0, 255, 0,
///     0, 0, 0,
/// ]).unwrap();
/// assert_eq!(label(&img, Connectivity::Eight).blobs.len(), 1);
/// let four = label(&img, Connectivity::Four);
/// assert_eq!(four.blobs.len(), 2);
/// assert_eq!(four.blobs[1].first, [1, 1]);
/// assert_eq!(four.blobs[0].bbox, [0, 0, 0, 0]);
/// ```
pub fn label(mask: &GrayImage, conn: Connectivity) -> Labelling {
    let (runs, row_start) = extract_runs(mask);
    label_runs(mask.width(), mask.height(), runs, row_start, conn)
}

/// Labels runs given in raster order with their row index (as
/// [`extract_runs`] returns them).
pub fn label_runs(
    width: u32,
    height: u32,
    runs: Vec<Run>,
    row_start: Vec<u32>,
    conn: Connectivity,
) -> Labelling {
    let n = runs.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let p = parent[i as usize];
            parent[i as usize] = parent[p as usize];
            i = p;
        }
        i
    }
    // Two runs in consecutive rows touch when their column ranges overlap,
    // widened by one for corner neighbours.
    let slack = match conn {
        Connectivity::Four => 0,
        Connectivity::Eight => 1,
    };
    for y in 1..height as usize {
        let (pa, pb) = (row_start[y - 1] as usize, row_start[y] as usize);
        let (ca, cb) = (pb, row_start[y + 1] as usize);
        let (mut i, mut j) = (pa, ca);
        while i < pb && j < cb {
            let (p, c) = (runs[i], runs[j]);
            if p.x0 <= c.x1 + slack && c.x0 <= p.x1 + slack {
                let (ri, rj) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                if ri != rj {
                    // The older root wins, so a root is its blob's first run.
                    let (lo, hi) = (ri.min(rj), ri.max(rj));
                    parent[hi as usize] = lo;
                }
            }
            // Advance whichever run ends first.
            if p.x1 < c.x1 {
                i += 1;
            } else {
                j += 1;
            }
        }
    }
    let mut run_blob = vec![0u32; n];
    let mut root_blob = vec![u32::MAX; n];
    let mut blobs: Vec<Blob> = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let root = find(&mut parent, k as u32) as usize;
        if root_blob[root] == u32::MAX {
            root_blob[root] = blobs.len() as u32;
            blobs.push(Blob {
                area: 0,
                bbox: [r.x0, r.y, r.x1, r.y],
                first: [r.x0, r.y],
                runs: Vec::new(),
            });
        }
        let b = root_blob[root];
        run_blob[k] = b;
        let blob = &mut blobs[b as usize];
        blob.area += r.len();
        blob.bbox[0] = blob.bbox[0].min(r.x0);
        blob.bbox[2] = blob.bbox[2].max(r.x1);
        blob.bbox[3] = r.y;
        blob.runs.push(k as u32);
    }
    Labelling {
        width,
        height,
        runs,
        row_start,
        run_blob,
        blobs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The slow obvious labelling: flood fill from every unlabelled pixel in
    /// raster order.
    fn flood_labels(img: &GrayImage, conn: Connectivity) -> Vec<i32> {
        let (w, h) = (img.width() as i32, img.height() as i32);
        let mut lab = vec![-1i32; (w * h) as usize];
        let mut next = 0;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if img.as_raw()[i] == 0 || lab[i] >= 0 {
                    continue;
                }
                let mut stack = vec![(x, y)];
                lab[i] = next;
                while let Some((cx, cy)) = stack.pop() {
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            if (dx == 0 && dy == 0)
                                || (conn == Connectivity::Four && dx != 0 && dy != 0)
                            {
                                continue;
                            }
                            let (nx, ny) = (cx + dx, cy + dy);
                            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                                continue;
                            }
                            let j = (ny * w + nx) as usize;
                            if img.as_raw()[j] != 0 && lab[j] < 0 {
                                lab[j] = next;
                                stack.push((nx, ny));
                            }
                        }
                    }
                }
                next += 1;
            }
        }
        lab
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn runs_labelling_equals_flood_fill(
            w in 1u32..24, h in 1u32..24, seed in any::<u64>(), density in 0.1f64..0.7, eight in any::<bool>()
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let data: Vec<u8> = (0..w * h).map(|_| if rng.gen_bool(density) { 255 } else { 0 }).collect();
            let img = GrayImage::from_raw(w, h, data).unwrap();
            let conn = if eight { Connectivity::Eight } else { Connectivity::Four };
            let lab = label(&img, conn);
            let want = flood_labels(&img, conn);
            let mut got = vec![-1i32; (w * h) as usize];
            for b in 0..lab.blobs.len() {
                let mut area = 0;
                for [x, y] in lab.blob_pixels(b) {
                    got[(y * w + x) as usize] = b as i32;
                    area += 1;
                }
                prop_assert_eq!(area, lab.blobs[b].area);
                let [x0, y0, x1, y1] = lab.blobs[b].bbox;
                prop_assert!(lab.blob_pixels(b).all(|[x, y]| x >= x0 && x <= x1 && y >= y0 && y <= y1));
                prop_assert!(lab.blob_pixels(b).any(|[x, _]| x == x0));
                prop_assert!(lab.blob_pixels(b).any(|[x, _]| x == x1));
            }
            // Flood fill numbers components by first pixel in raster order, as we do.
            prop_assert_eq!(got, want);
        }
    }

    /// The obvious runs: every pixel asked in turn.
    fn runs_pixel_by_pixel(
        w: usize,
        h: usize,
        on: impl Fn(usize, usize) -> bool,
    ) -> (Vec<Run>, Vec<u32>) {
        let (mut runs, mut row_start) = (Vec::new(), Vec::new());
        for y in 0..h {
            row_start.push(runs.len() as u32);
            let mut x = 0;
            while x < w {
                if !on(x, y) {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < w && on(x, y) {
                    x += 1;
                }
                let (y, x0, x1) = (y as u32, x0 as u32, x as u32 - 1);
                runs.push(Run { y, x0, x1 });
            }
        }
        row_start.push(runs.len() as u32);
        (runs, row_start)
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        /// Rows of stretches up to 150 px long (runs across the 64-pixel
        /// words and to the row's end), of levels below, between and above
        /// the two, with `on` true for some of the pixels between.
        #[test]
        fn the_runs_from_masks_are_the_runs_pixel_by_pixel(
            w in 1usize..300, h in 1usize..6, seed in any::<u64>(),
            floor in 1u8..200, gap in 0u8..50
        ) {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let sure = floor.saturating_add(gap);
            let mut data = Vec::with_capacity(w * h);
            while data.len() < w * h {
                let len = rng.gen_range(1..150);
                let v = match rng.gen_range(0..4) {
                    0 => rng.gen_range(0..floor),
                    1 => rng.gen_range(floor..=sure),
                    2 => rng.gen_range(sure..=255),
                    _ => rng.gen(),
                };
                data.extend(std::iter::repeat_n(v, len));
            }
            data.truncate(w * h);
            for d in data.iter_mut() {
                if rng.gen_bool(0.02) {
                    *d = rng.gen();
                }
            }
            let on = |x: usize, y: usize| {
                let v = data[y * w + x];
                v >= sure || (v >= floor && !(x + 2 * y).is_multiple_of(3))
            };
            let want = runs_pixel_by_pixel(w, h, on);
            prop_assert_eq!(runs_where(&data, w, h, floor, sure, on), want.clone());
            let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
            prop_assert_eq!(runs_where_on(&data, w, h, floor, sure, on, Some(&pool)), want);
            let plain = |x: usize, y: usize| data[y * w + x] >= floor;
            let want = runs_pixel_by_pixel(w, h, plain);
            prop_assert_eq!(buffer_runs_at(&data, w, h, floor), want);
        }
    }

    #[test]
    fn u_shape_merges_late() {
        // The two arms meet only in the last row: one blob, first pixel top-left.
        let img = GrayImage::from_raw(
            5,
            3,
            vec![
                255, 0, 0, 0, 255, //
                255, 0, 0, 0, 255, //
                255, 255, 255, 255, 255,
            ],
        )
        .unwrap();
        let lab = label(&img, Connectivity::Eight);
        assert_eq!(lab.blobs.len(), 1);
        assert_eq!(lab.blobs[0].area, 9);
        assert_eq!(lab.blobs[0].bbox, [0, 0, 4, 2]);
        assert_eq!(lab.blobs[0].first, [0, 0]);
    }
}
