//! A finished picture: what `make` hands back and the cache keeps.

use super::request::PictureRequest;

/// A finished picture: PNG bytes and what they show.
#[derive(Debug)]
pub struct Picture {
    /// The frame's sequence number.
    pub seq: u64,
    /// When the frame was captured (ms since the Unix epoch).
    pub captured_unix_ms: f64,
    /// Picture width (px).
    pub width: u32,
    /// Picture height (px).
    pub height: u32,
    /// The options it was made with.
    pub request: PictureRequest,
    /// The PNG file.
    pub png: Vec<u8>,
}
