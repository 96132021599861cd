//! The picture of an image at a scale, and the part of it drawn: its size
//! and [`PictureWindow`], the rectangle of a crop.

/// A rectangle of a picture, in the picture's pixels: the part of it drawn.
///
/// [`PictureWindow::of_crop`] defines the window of a crop of the image once, for
/// whoever draws it and whoever checks it: the crop's corners scaled and
/// rounded, kept within the picture, at least one pixel each way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PictureWindow {
    /// Left edge (px from the picture's left).
    pub x: u32,
    /// Top edge (px from the picture's top).
    pub y: u32,
    /// Width (px), at least 1.
    pub width: u32,
    /// Height (px), at least 1.
    pub height: u32,
}

impl PictureWindow {
    /// The whole picture of an image of `image` (width, height) at `scale`.
    pub fn whole(image: (u32, u32), scale: f64) -> PictureWindow {
        let (width, height) = picture_size(image, scale);
        PictureWindow {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    /// The picture's pixels of the image's region `crop` `[x, y, w, h]` (in
    /// image pixels; the whole image when `None`), at `scale`.
    ///
    /// ```
    /// use fibregrasp::overlay::PictureWindow;
    /// let w = PictureWindow::of_crop((400, 300), 0.5, Some([101, 50, 3, 1]));
    /// assert_eq!((w.x, w.y, w.width, w.height), (51, 25, 1, 1));
    /// assert_eq!(PictureWindow::of_crop((400, 300), 4.0, None), PictureWindow::whole((400, 300), 4.0));
    /// ```
    pub fn of_crop(image: (u32, u32), scale: f64, crop: Option<[u32; 4]>) -> PictureWindow {
        let scale = clamp_scale(scale);
        let whole = PictureWindow::whole(image, scale);
        let Some([cx, cy, cw, ch]) = crop else {
            return whole;
        };
        let to_pic = |v: u32| (f64::from(v) * scale).round() as u32;
        let x = to_pic(cx).min(whole.width - 1);
        let y = to_pic(cy).min(whole.height - 1);
        let right = to_pic(cx.saturating_add(cw)).min(whole.width);
        let bottom = to_pic(cy.saturating_add(ch)).min(whole.height);
        PictureWindow {
            x,
            y,
            width: right.saturating_sub(x).max(1),
            height: bottom.saturating_sub(y).max(1),
        }
    }

    /// Pixels in the window.
    pub fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// This window, cut to a picture of `size`; at least one pixel.
    pub(super) fn within(self, size: (u32, u32)) -> PictureWindow {
        let x = self.x.min(size.0 - 1);
        let y = self.y.min(size.1 - 1);
        PictureWindow {
            x,
            y,
            width: self.width.min(size.0 - x).max(1),
            height: self.height.min(size.1 - y).max(1),
        }
    }
}

/// The scale as the overlay draws it: within `1/64..=4`, 1 when not a number.
pub(super) fn clamp_scale(scale: f64) -> f64 {
    if scale.is_finite() {
        scale.clamp(1.0 / 64.0, 4.0)
    } else {
        1.0
    }
}

/// The size of the picture of an image of `image` (width, height) at
/// `scale` (clamped as [`draw`](super::draw) clamps it): each side scaled
/// and rounded, at least one pixel.
pub fn picture_size(image: (u32, u32), scale: f64) -> (u32, u32) {
    let scale = clamp_scale(scale);
    (scaled_len(image.0, scale), scaled_len(image.1, scale))
}

/// A length of `len` image pixels in the picture, at least one pixel.
pub(super) fn scaled_len(len: u32, scale: f64) -> u32 {
    ((f64::from(len) * scale).round() as u32).max(1)
}
