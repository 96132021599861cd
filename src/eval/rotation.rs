//! The rotation study of the paper's section 4.2: the rotary table's turns
//! simulated by rotating the image in quarter turns, and the results mapped
//! back to the original orientation.

use image::{imageops, GrayImage};

use crate::contract::{fold_axis_deg, AnalysisResult};

/// A clockwise rotation by `quarters` × 90°.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuarterTurn {
    /// 0, 1, 2 or 3.
    pub quarters: u8,
    /// Width of the unrotated image.
    pub width: u32,
    /// Height of the unrotated image.
    pub height: u32,
}

impl QuarterTurn {
    /// The turn by `degrees` (0, 90, 180 or 270, clockwise on screen) of an
    /// image of `width` × `height`.
    pub fn new(degrees: u32, width: u32, height: u32) -> Self {
        QuarterTurn {
            quarters: ((degrees / 90) % 4) as u8,
            width,
            height,
        }
    }

    /// The rotated image (`image::imageops::rotate90/180/270`).
    pub fn rotate(&self, image: &GrayImage) -> GrayImage {
        match self.quarters {
            0 => image.clone(),
            1 => imageops::rotate90(image),
            2 => imageops::rotate180(image),
            _ => imageops::rotate270(image),
        }
    }

    /// Where a point of the rotated image lies in the original.
    ///
    /// ```
    /// use fibregrasp::eval::rotation::QuarterTurn;
    /// // rotate90 moves the original's top-left pixel to the top-right.
    /// let t = QuarterTurn::new(90, 40, 30);
    /// assert_eq!(t.back([29.0, 0.0]), [0.0, 0.0]);
    /// ```
    pub fn back(&self, p: [f64; 2]) -> [f64; 2] {
        let (w, h) = (self.width as f64, self.height as f64);
        match self.quarters {
            0 => p,
            // forward: (x, y) -> (h-1-y, x)
            1 => [p[1], h - 1.0 - p[0]],
            // forward: (x, y) -> (w-1-x, h-1-y)
            2 => [w - 1.0 - p[0], h - 1.0 - p[1]],
            // forward: (x, y) -> (y, w-1-x)
            _ => [w - 1.0 - p[1], p[0]],
        }
    }

    fn back_px(&self, p: [u32; 2]) -> [u32; 2] {
        let q = self.back([p[0] as f64, p[1] as f64]);
        [q[0].round().max(0.0) as u32, q[1].round().max(0.0) as u32]
    }

    /// The result of the rotated image, expressed in the original's
    /// coordinates: skeletons, boxes, grasp points and axes, the ring.
    pub fn map_back(&self, r: &AnalysisResult) -> AnalysisResult {
        let mut out = r.clone();
        out.width = self.width;
        out.height = self.height;
        if let Some(ring) = &mut out.ring {
            ring.center_px = self.back(ring.center_px);
        }
        for o in &mut out.objects {
            for p in &mut o.skeleton_px {
                *p = self.back_px(*p);
            }
            let a = self.back_px([o.bbox_px[0], o.bbox_px[1]]);
            let b = self.back_px([o.bbox_px[2], o.bbox_px[3]]);
            o.bbox_px = [
                a[0].min(b[0]),
                a[1].min(b[1]),
                a[0].max(b[0]),
                a[1].max(b[1]),
            ];
            if let Some(g) = &mut o.grasp {
                g.points_px = [self.back(g.points_px[0]), self.back(g.points_px[1])];
                let [p, q] = g.points_px;
                g.axis_deg = fold_axis_deg((q[1] - p[1]).atan2(q[0] - p[0]).to_degrees());
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_back_undoes_every_rotation() {
        let (w, h) = (7u32, 5u32);
        let mut img = GrayImage::new(w, h);
        img.put_pixel(2, 1, image::Luma([255]));
        for deg in [0, 90, 180, 270] {
            let t = QuarterTurn::new(deg, w, h);
            let r = t.rotate(&img);
            let (x, y) = r
                .enumerate_pixels()
                .find(|(_, _, p)| p[0] == 255)
                .map(|(x, y, _)| (x, y))
                .unwrap();
            assert_eq!(t.back([x as f64, y as f64]), [2.0, 1.0], "{deg}");
        }
    }
}
