//! The grey image as the division's steps read it: pixel by pixel, with
//! zeros outside.

/// The grey image read with zeros outside.
pub(super) struct Grey<'a> {
    /// The pixels, row by row.
    pub(super) raw: &'a [u8],
    /// Width (px).
    pub(super) w: i64,
    /// Height (px).
    pub(super) h: i64,
}

impl Grey<'_> {
    /// The grey level at (x, y); 0 outside.
    #[inline]
    pub(super) fn at(&self, x: i64, y: i64) -> i32 {
        if x < 0 || y < 0 || x >= self.w || y >= self.h {
            0
        } else {
            self.raw[(y * self.w + x) as usize] as i32
        }
    }
}
