//! Background flattening, beyond the paper's one global threshold: the
//! background level is estimated tile by tile and the image is shifted, 32
//! columns at a time, so that every tile's background sits at the frame's
//! typical level. A slow gradient of the stray light or the vignetting of the
//! background leak then no longer moves the threshold's meaning across the
//! frame: T stays "this far above the background" everywhere.
//!
//! Each tile's level is the 25th percentile of its pixels below T in every
//! fourth row. Leaving out the pixels at or above T leaves out the fibres and
//! the ring; a low percentile is barely moved by their blurred rims (a tile
//! 40 % covered by bright pixels moves it by about half a noise σ, the median
//! by a whole one); its bias below the background's mode is the same in every
//! tile, and the reference is the same statistic (the median of the tiles'),
//! so the bias cancels. Tiles that are mostly ring (fewer than a third of
//! their pixels below T, or a level at least halfway from the reference to T)
//! are not background: they take the mean of their neighbours, repeatedly,
//! from the outside in. (Without leaving out the bright pixels, tiles along
//! the ring's inner border read a few levels high, and the fibres beside it
//! came out dimmer: on the evaluation set three more fibres were cut.)
//! Between tile centres the level is interpolated bilinearly, and the shift
//! is constant over 32 columns of a row (a step of at most about one grey
//! level on the steepest vignetting drawn).
//!
//! It is a copy of the image with an integer added per 32 columns, which
//! the compiler vectorises: on a full 2452×2056 frame the estimate reads
//! 1.3 M pixels and the shift writes 5 M, together about 1 ms. Doing it
//! inside the labelling instead would spare the copy but leave every later
//! stage (half-maximum widths, centroids, tips) to look up a local
//! background; one flat image keeps them as the paper has them.
//!
//! ```
//! use fibregrasp::analysis::background::BackgroundMap;
//! // A ramp of the background from 10 to 40 across 1024 columns.
//! let img = image::GrayImage::from_fn(1024, 64, |x, _| image::Luma([10 + (x * 30 / 1023) as u8]));
//! let map = BackgroundMap::estimate(&img, 64, 60).unwrap();
//! let flat = map.flatten(&img);
//! let (lo, hi) = flat.as_raw().iter().fold((255, 0), |(l, h), &v| (l.min(v), h.max(v)));
//! // 30 levels become at most 3: one shift per 32 columns, a level apart.
//! assert!(hi - lo <= 3, "{lo}..{hi}");
//! ```

use image::GrayImage;

/// Columns that share one shift.
const CHUNK: usize = 32;
/// Rows sampled for the estimate: one in this many.
const ROW_STEP: usize = 4;
/// The tile's percentile taken as its background level.
const PERCENTILE: f64 = 0.25;

/// The background level of an image, tile by tile.
#[derive(Debug, Clone, PartialEq)]
pub struct BackgroundMap {
    /// Tile side (px).
    tile: usize,
    /// Tiles across.
    cols: usize,
    /// Tiles down.
    rows: usize,
    /// Each tile's level, row by row, ring tiles filled from their neighbours.
    level: Vec<f64>,
    /// The typical level (median of the background tiles'): where the
    /// flattened image puts every tile's background.
    reference: f64,
}

impl BackgroundMap {
    /// Estimates the background of `grey` in square tiles of `tile` px, `t`
    /// being the threshold (pixels at or above it are not background, and a
    /// tile at least halfway from the typical level to `t` is taken for
    /// ring). `None` when no tile looks like background or `tile` is 0.
    pub fn estimate(grey: &GrayImage, tile: u32, t: u8) -> Option<BackgroundMap> {
        let (w, h) = (grey.width() as usize, grey.height() as usize);
        let tile = tile as usize;
        if tile == 0 || w == 0 || h == 0 {
            return None;
        }
        let (cols, rows) = (w.div_ceil(tile), h.div_ceil(tile));
        let mut hist = vec![[0u32; 256]; cols];
        let mut level = vec![0f64; cols * rows];
        let data = grey.as_raw();
        for ty in 0..rows {
            for hh in hist.iter_mut() {
                *hh = [0; 256];
            }
            let (y0, y1) = (ty * tile, ((ty + 1) * tile).min(h));
            for y in (y0..y1).step_by(ROW_STEP) {
                let row = &data[y * w..(y + 1) * w];
                for (tx, seg) in row.chunks(tile).enumerate() {
                    let hh = &mut hist[tx];
                    for &v in seg {
                        hh[v as usize] += 1;
                    }
                }
            }
            for (tx, hh) in hist.iter().enumerate() {
                let all: u32 = hh.iter().sum();
                let below: u32 = hh[..t as usize].iter().sum();
                level[ty * cols + tx] = if 3 * below >= all && below > 0 {
                    percentile(&hh[..t as usize], PERCENTILE)
                } else {
                    f64::INFINITY
                };
            }
        }
        let mut sorted: Vec<f64> = level.iter().copied().filter(|l| l.is_finite()).collect();
        if sorted.is_empty() {
            return None;
        }
        sorted.sort_by(f64::total_cmp);
        let typical = sorted[sorted.len() / 2];
        let bound = typical + (t as f64 - typical).max(2.0) / 2.0;
        let mut valid: Vec<bool> = level.iter().map(|&l| l < bound).collect();
        let mut background: Vec<f64> = level
            .iter()
            .zip(&valid)
            .filter(|(_, &ok)| ok)
            .map(|(&l, _)| l)
            .collect();
        if background.is_empty() {
            return None;
        }
        background.sort_by(f64::total_cmp);
        let reference = background[background.len() / 2];
        fill(&mut level, &mut valid, cols, rows);
        Some(BackgroundMap {
            tile,
            cols,
            rows,
            level,
            reference,
        })
    }

    /// The background level at `[x, y]`, interpolated between tile centres.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let t = self.tile as f64;
        let u = (x / t - 0.5).clamp(0.0, (self.cols - 1) as f64);
        let v = (y / t - 0.5).clamp(0.0, (self.rows - 1) as f64);
        let (i, j) = (u.floor() as usize, v.floor() as usize);
        let (i1, j1) = ((i + 1).min(self.cols - 1), (j + 1).min(self.rows - 1));
        let (fu, fv) = (u - i as f64, v - j as f64);
        let l = |a: usize, b: usize| self.level[b * self.cols + a];
        let top = l(i, j) + fu * (l(i1, j) - l(i, j));
        let bottom = l(i, j1) + fu * (l(i1, j1) - l(i, j1));
        top + fv * (bottom - top)
    }

    /// The typical background level, where [`flatten`](Self::flatten) puts
    /// every tile's.
    pub fn reference(&self) -> f64 {
        self.reference
    }

    /// The least and greatest shift the flattening applies (grey levels):
    /// how uneven the background was.
    pub fn shift_range(&self) -> (f64, f64) {
        self.level
            .iter()
            .map(|&l| self.reference - l)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s), hi.max(s))
            })
    }

    /// The image with its background moved to the reference level.
    pub fn flatten(&self, grey: &GrayImage) -> GrayImage {
        let w = grey.width() as usize;
        let mut out = grey.as_raw().clone();
        if w == 0 {
            return grey.clone();
        }
        let mut shifts: Vec<i16> = Vec::with_capacity(w.div_ceil(CHUNK));
        for (y, row) in out.chunks_exact_mut(w).enumerate() {
            shifts.clear();
            shifts.extend((0..w.div_ceil(CHUNK)).map(|c| {
                let xc = ((c * CHUNK + CHUNK / 2).min(w - 1)) as f64;
                (self.reference - self.at(xc, y as f64)).round() as i16
            }));
            for (seg, &s) in row.chunks_mut(CHUNK).zip(&shifts) {
                if s == 0 {
                    continue;
                }
                for v in seg {
                    *v = (*v as i16 + s).clamp(0, 255) as u8;
                }
            }
        }
        GrayImage::from_raw(grey.width(), grey.height(), out).expect("same size")
    }
}

/// The level below which `q` of the histogram's counts lie (interpolated
/// within the bin, so noise of a few levels gives a smooth estimate).
fn percentile(h: &[u32], q: f64) -> f64 {
    let n: u32 = h.iter().sum();
    if n == 0 {
        return 0.0;
    }
    let target = q * n as f64;
    let mut below = 0.0;
    for (v, &c) in h.iter().enumerate() {
        let c = c as f64;
        if below + c >= target && c > 0.0 {
            return v as f64 - 0.5 + (target - below) / c;
        }
        below += c;
    }
    255.0
}

/// Gives every tile that is not background the mean of its background
/// neighbours (8-connected), ring by ring from the background inwards.
fn fill(level: &mut [f64], valid: &mut [bool], cols: usize, rows: usize) {
    loop {
        let mut next: Vec<(usize, f64)> = Vec::new();
        for j in 0..rows {
            for i in 0..cols {
                if valid[j * cols + i] {
                    continue;
                }
                let (mut sum, mut n) = (0.0, 0);
                for dj in -1i64..=1 {
                    for di in -1i64..=1 {
                        let (a, b) = (i as i64 + di, j as i64 + dj);
                        if a < 0 || b < 0 || a >= cols as i64 || b >= rows as i64 {
                            continue;
                        }
                        let k = b as usize * cols + a as usize;
                        if valid[k] {
                            sum += level[k];
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    next.push((j * cols + i, sum / n as f64));
                }
            }
        }
        if next.is_empty() {
            return;
        }
        for (k, l) in next {
            level[k] = l;
            valid[k] = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of background `bg(x, y)` plus noise-free bright bars.
    fn frame(w: u32, h: u32, bg: impl Fn(u32, u32) -> f64) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let bar = (y % 100 < 3) as u8 as f64 * 80.0;
            image::Luma([(bg(x, y) + bar).round().clamp(0.0, 255.0) as u8])
        })
    }

    #[test]
    fn a_gradient_is_flattened_and_the_fibres_keep_their_contrast() {
        let img = frame(640, 480, |x, y| 10.0 + 30.0 * (x + y) as f64 / 1120.0);
        let map = BackgroundMap::estimate(&img, 64, 60).unwrap();
        let flat = map.flatten(&img);
        for y in [50u32, 250, 450] {
            for x in [5u32, 320, 635] {
                let v = flat.get_pixel(x, y)[0] as f64;
                assert!((v - map.reference()).abs() <= 2.0, "({x}, {y}): {v}");
                // The bar above this point is 80 above the background still.
                let bar = flat.get_pixel(x, y - y % 100)[0] as f64;
                assert!((bar - v - 80.0).abs() <= 3.0, "({x}, {y}): bar {bar}");
            }
        }
        let (lo, hi) = map.shift_range();
        assert!(lo < -12.0 && hi > 12.0, "{lo}..{hi}");
    }

    #[test]
    fn tiles_of_ring_take_their_neighbours_level() {
        // The right third is ring (150), the rest background 20.
        let img = GrayImage::from_fn(300, 200, |x, _| {
            image::Luma([if x >= 200 { 150 } else { 20 }])
        });
        let map = BackgroundMap::estimate(&img, 32, 60).unwrap();
        assert!((map.reference() - 20.0).abs() < 1.0);
        assert!((map.at(280.0, 100.0) - 20.0).abs() < 1.0);
        // So the ring is left as bright as it was.
        let flat = map.flatten(&img);
        assert!(flat.get_pixel(280, 100)[0] >= 148);
    }

    #[test]
    fn an_even_background_is_left_alone() {
        let img = frame(320, 320, |_, _| 14.0);
        let map = BackgroundMap::estimate(&img, 64, 60).unwrap();
        assert_eq!(map.flatten(&img), img);
        let (lo, hi) = map.shift_range();
        assert!(lo.abs() < 0.5 && hi.abs() < 0.5, "{lo}..{hi}");
    }

    #[test]
    fn nothing_but_ring_has_no_background() {
        let img = GrayImage::from_pixel(64, 64, image::Luma([200]));
        assert!(BackgroundMap::estimate(&img, 32, 60).is_none());
        let img = GrayImage::from_pixel(64, 64, image::Luma([20]));
        assert!(BackgroundMap::estimate(&img, 0, 60).is_none());
    }
}
