//! Ring detection and the region of interest (the paper's section 3.1).
//!
//! The plastic ring is the blob with the most pixels, provided its Feret
//! diameter reaches a configured minimum. Fibres touching it are 8-connected
//! to it, so they are part of that blob and never objects. The region of
//! interest is what the ring encloses: its *holes*, the 4-connected
//! components of the non-ring pixels inside its bounding box that do not
//! reach the box's edge (everything outside the ring reaches it). Fibres
//! inside are non-ring pixels, so filling the holes includes them. The
//! largest hole's border is the ring's inner border; a circle is fitted to it
//! by algebraic least squares (Kåsa 1976), refitted twice without the points
//! that lie far off (fibres touching the ring make dents in the border).
//! Fibres touching the ring are border too, and many of them pull that circle
//! inwards; beyond the paper, [`Region::refined`] measures the border again
//! on the grey image (`ring/edge.rs`), to a fraction of a pixel and robust to
//! them. The region (which blobs are inside) stays the binary one.
//!
//! Without a ring-like blob (or with `ring = false`) the region is the whole
//! frame minus a border margin, and blobs reaching into the margin are not
//! objects: they are not wholly seen.

use image::GrayImage;

use super::geometry::{blob_hull, diameter, PIXEL_EXTENT};
use super::label::{label_runs, Connectivity, Labelling, Run};

pub mod edge;

/// A circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre `[x, y]`.
    pub center: [f64; 2],
    /// Radius.
    pub radius: f64,
}

/// The region in which blobs are objects.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// Inside the ring.
    Ring {
        /// The ring's blob id.
        blob: usize,
        /// The circle fitted to the inner border: the binary border's, or
        /// after [`Region::refined`] the one measured on the grey image.
        circle: Circle,
        /// The circle inscribed in the bounding box of all the holes
        /// together: the well's, even where fibres touching the ring on both
        /// sides split it into several holes, of which the largest then
        /// gives `circle` only a part. A second start for [`Region::refined`].
        enclosure: Circle,
        /// First row of `rows`.
        y0: u32,
        /// Per row from `y0`, the sorted column intervals `(x0, x1)`
        /// (inclusive) enclosed by the ring.
        rows: Vec<Vec<(u32, u32)>>,
    },
    /// The frame minus a margin.
    Frame {
        /// Margin in pixels (at least 1, so blobs touching the border are out).
        margin: u32,
    },
}

impl Region {
    /// Whether a blob (other than the ring) is an object of this region.
    pub fn contains_blob(&self, lab: &Labelling, blob: usize) -> bool {
        let b = &lab.blobs[blob];
        match self {
            Region::Ring {
                blob: ring,
                y0,
                rows,
                ..
            } => {
                if blob == *ring || b.first[1] < *y0 {
                    return false;
                }
                // A blob not touching the ring lies wholly inside a hole or
                // wholly outside: one pixel decides.
                let Some(row) = rows.get((b.first[1] - y0) as usize) else {
                    return false;
                };
                let x = b.first[0];
                let i = row.partition_point(|&(_, x1)| x1 < x);
                i < row.len() && row[i].0 <= x
            }
            Region::Frame { margin } => {
                let m = *margin;
                let [x0, y0, x1, y1] = b.bbox;
                x0 >= m && y0 >= m && x1 + m < lab.width && y1 + m < lab.height
            }
        }
    }

    /// The fitted inner border, when there is a ring.
    pub fn circle(&self) -> Option<Circle> {
        match self {
            Region::Ring { circle, .. } => Some(*circle),
            Region::Frame { .. } => None,
        }
    }

    /// The same region with the ring's circle measured on the grey image
    /// ([`edge::refine`], from the binary border's circle, then from the
    /// enclosure's); where that finds no circle, or without a ring, the
    /// region is unchanged. Which blobs are inside does not change.
    pub fn refined(self, grey: &GrayImage, search: edge::EdgeSearch) -> Region {
        self.refined_on(grey, search, None)
    }

    /// [`Region::refined`], with the rays read on `pool`'s threads if
    /// given: the same region.
    pub(crate) fn refined_on(
        mut self,
        grey: &GrayImage,
        search: edge::EdgeSearch,
        pool: Option<&rayon::ThreadPool>,
    ) -> Region {
        if let Region::Ring {
            circle, enclosure, ..
        } = &mut self
        {
            if let Some(c) = edge::refine_on(grey, &[*circle, *enclosure], search, pool) {
                *circle = c;
            }
        }
        self
    }
}

/// Finds the ring among the blobs, or falls back to the frame.
///
/// `min_diameter` is the smallest Feret diameter (px) of a ring; `margin`
/// the frame's border margin (px) when there is none.
pub fn find_region(lab: &Labelling, detect: bool, min_diameter: f64, margin: u32) -> Region {
    let frame = Region::Frame {
        margin: margin.max(1),
    };
    if !detect {
        return frame;
    }
    let Some(ring) =
        (0..lab.blobs.len()).max_by_key(|&b| (lab.blobs[b].area, std::cmp::Reverse(b)))
    else {
        return frame;
    };
    if diameter(&blob_hull(lab, ring)) + PIXEL_EXTENT < min_diameter {
        return frame;
    }
    let [bx0, by0, bx1, by1] = lab.blobs[ring].bbox;
    let (ww, wh) = (bx1 - bx0 + 1, by1 - by0 + 1);
    // The complement of the ring within its bounding box, as runs in window
    // coordinates.
    let mut ring_rows: Vec<Vec<(u32, u32)>> = vec![Vec::new(); wh as usize];
    for r in lab.blob_runs(ring) {
        ring_rows[(r.y - by0) as usize].push((r.x0 - bx0, r.x1 - bx0));
    }
    let mut runs = Vec::new();
    let mut row_start = Vec::with_capacity(wh as usize + 1);
    for (y, row) in ring_rows.iter().enumerate() {
        row_start.push(runs.len() as u32);
        let mut x = 0u32;
        for &(a, b) in row {
            if a > x {
                runs.push(Run {
                    y: y as u32,
                    x0: x,
                    x1: a - 1,
                });
            }
            x = b + 1;
        }
        if x < ww {
            runs.push(Run {
                y: y as u32,
                x0: x,
                x1: ww - 1,
            });
        }
    }
    row_start.push(runs.len() as u32);
    let comp = label_runs(ww, wh, runs, row_start, Connectivity::Four);
    let holes: Vec<usize> = (0..comp.blobs.len())
        .filter(|&c| {
            let [x0, y0, x1, y1] = comp.blobs[c].bbox;
            x0 > 0 && y0 > 0 && x1 + 1 < ww && y1 + 1 < wh
        })
        .collect();
    let Some(&inner) = holes.iter().max_by_key(|&&c| comp.blobs[c].area) else {
        return frame;
    };
    // The inner border: the pixel edges at both ends of every run of the
    // largest hole (the ring pixel next to it is half a pixel further).
    let mut border = Vec::with_capacity(2 * comp.blobs[inner].runs.len());
    for r in comp.blob_runs(inner) {
        let y = (r.y + by0) as f64;
        border.push([(r.x0 + bx0) as f64 - 0.5, y]);
        border.push([(r.x1 + bx0) as f64 + 0.5, y]);
    }
    let Some(circle) = fit_circle_robust(&border) else {
        return frame;
    };
    let mut well = [u32::MAX, u32::MAX, 0, 0];
    for &h in &holes {
        let [x0, y0, x1, y1] = comp.blobs[h].bbox;
        well = [
            well[0].min(x0),
            well[1].min(y0),
            well[2].max(x1),
            well[3].max(y1),
        ];
    }
    let [x0, y0, x1, y1] = well.map(|v| v as f64);
    let enclosure = Circle {
        center: [bx0 as f64 + (x0 + x1) / 2.0, by0 as f64 + (y0 + y1) / 2.0],
        radius: (x1 - x0 + y1 - y0 + 2.0) / 4.0,
    };
    let mut rows: Vec<Vec<(u32, u32)>> = vec![Vec::new(); wh as usize];
    for &h in &holes {
        for r in comp.blob_runs(h) {
            rows[r.y as usize].push((r.x0 + bx0, r.x1 + bx0));
        }
    }
    for row in &mut rows {
        row.sort_unstable();
    }
    Region::Ring {
        blob: ring,
        circle,
        enclosure,
        y0: by0,
        rows,
    }
}

/// The algebraic least-squares circle (Kåsa): minimises
/// Σ (x² + y² + D·x + E·y + F)². `None` for fewer than three points or
/// collinear ones.
///
/// ```
/// use fibregrasp::analysis::ring::fit_circle;
/// let pts: Vec<[f64; 2]> = (0..12)
///     .map(|i| { let t = i as f64 * 0.5; [3.0 + 2.0 * t.cos(), -1.0 + 2.0 * t.sin()] })
///     .collect();
/// let c = fit_circle(&pts).unwrap();
/// assert!((c.center[0] - 3.0).abs() < 1e-9 && (c.center[1] + 1.0).abs() < 1e-9);
/// assert!((c.radius - 2.0).abs() < 1e-9);
/// ```
pub fn fit_circle(pts: &[[f64; 2]]) -> Option<Circle> {
    if pts.len() < 3 {
        return None;
    }
    // Centre the data for conditioning.
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let my = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz, mut sz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in pts {
        let (x, y) = (p[0] - mx, p[1] - my);
        let z = x * x + y * y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sxz += x * z;
        syz += y * z;
        sz += z;
    }
    // With centred data Σx = Σy = 0, so the normal equations split:
    // [sxx sxy; sxy syy] [D; E] = -[sxz; syz], F = -sz / n.
    let det = sxx * syy - sxy * sxy;
    if det.abs() <= 1e-12 * (sxx * syy).max(1e-300) {
        return None;
    }
    let d = -(sxz * syy - syz * sxy) / det;
    let e = -(sxx * syz - sxy * sxz) / det;
    let f = -sz / n;
    let (cx, cy) = (-d / 2.0, -e / 2.0);
    let r2 = cx * cx + cy * cy - f;
    (r2 > 0.0 && r2.is_finite()).then(|| Circle {
        center: [cx + mx, cy + my],
        radius: r2.sqrt(),
    })
}

/// [`fit_circle`], refitted twice on the points within max(1.5 px,
/// 3 robust standard deviations) of the previous circle.
pub fn fit_circle_robust(pts: &[[f64; 2]]) -> Option<Circle> {
    let mut c = fit_circle(pts)?;
    let mut kept: Vec<[f64; 2]>;
    for _ in 0..2 {
        let res: Vec<f64> = pts
            .iter()
            .map(|p| ((p[0] - c.center[0]).hypot(p[1] - c.center[1]) - c.radius).abs())
            .collect();
        // The median (the upper one of an even count): the element a sort
        // would put there, without sorting the rest.
        let mut sorted = res.clone();
        let mid = sorted.len() / 2;
        let mad = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
        let tol = (3.0 * 1.4826 * mad).max(1.5);
        kept = pts
            .iter()
            .zip(&res)
            .filter(|(_, &r)| r <= tol)
            .map(|(p, _)| *p)
            .collect();
        match fit_circle(&kept) {
            Some(n) => c = n,
            None => break,
        }
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::label::label;
    use image::GrayImage;

    /// An annulus with inner radius `ri`, outer `ro`, centre `c`, plus extra pixels.
    fn ring_image(w: u32, h: u32, c: [f64; 2], ri: f64, ro: f64) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let d = (x as f64 - c[0]).hypot(y as f64 - c[1]);
            image::Luma([if d >= ri && d <= ro { 255 } else { 0 }])
        })
    }

    #[test]
    fn ring_region_holds_inside_blobs_and_not_outside_or_touching_ones() {
        let c = [60.3, 55.7];
        let mut img = ring_image(130, 120, c, 40.0, 48.0);
        // Inside, free: a bar.
        for x in 50..70 {
            img.put_pixel(x, 50, image::Luma([255]));
        }
        // Inside, touching the ring: a bar from the inner border inwards.
        for x in 21..30 {
            img.put_pixel(x, 56, image::Luma([255]));
        }
        // Outside the ring.
        for x in 2..8 {
            img.put_pixel(x, 3, image::Luma([255]));
        }
        let lab = label(&img, Connectivity::Eight);
        let region = find_region(&lab, true, 50.0, 5);
        let circle = region.circle().expect("a ring");
        assert!((circle.center[0] - c[0]).abs() < 0.3, "{circle:?}");
        assert!((circle.center[1] - c[1]).abs() < 0.3, "{circle:?}");
        assert!((circle.radius - 40.0).abs() < 0.5, "{circle:?}");
        let objects: Vec<[u32; 2]> = (0..lab.blobs.len())
            .filter(|&b| region.contains_blob(&lab, b))
            .map(|b| lab.blobs[b].first)
            .collect();
        assert_eq!(objects, vec![[50, 50]]);
    }

    #[test]
    fn without_a_ring_the_margin_decides() {
        let mut img = GrayImage::new(40, 30);
        for x in 10..20 {
            img.put_pixel(x, 10, image::Luma([255]));
        }
        for x in 1..6 {
            img.put_pixel(x, 20, image::Luma([255]));
        }
        let lab = label(&img, Connectivity::Eight);
        // Too small to be a ring.
        let region = find_region(&lab, true, 100.0, 3);
        assert_eq!(region, Region::Frame { margin: 3 });
        let inside: Vec<bool> = (0..2).map(|b| region.contains_blob(&lab, b)).collect();
        assert_eq!(inside, vec![true, false]);
        // A zero margin still excludes blobs touching the border.
        let region = find_region(&lab, false, 0.0, 0);
        assert!(region.contains_blob(&lab, 1));
    }

    #[test]
    fn a_big_blob_without_a_hole_is_not_a_ring() {
        let img = GrayImage::from_pixel(50, 50, image::Luma([255]));
        let lab = label(&img, Connectivity::Eight);
        assert!(matches!(
            find_region(&lab, true, 10.0, 2),
            Region::Frame { .. }
        ));
    }
}
