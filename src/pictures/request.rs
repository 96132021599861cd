//! What picture to make of the latest frame ([`PictureRequest`]), the
//! checks of its options — alone, then against the frame: the crop within
//! it, the picture's size bounded before any drawing, the highlighted
//! object present — and why no picture could be made ([`PictureError`]).

use crate::contract::AnalysisResult;
use crate::overlay::PictureWindow;

/// Smallest and largest `scale`, as the overlay draws them.
pub const SCALE_RANGE: (f64, f64) = (1.0 / 64.0, 4.0);

/// Ids a message lists at most, so that an error stays one short line.
const IDS_LISTED: usize = 12;

/// What picture to make of the latest frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PictureRequest {
    /// Size relative to the frame (1 when `None`), within [`SCALE_RANGE`].
    pub scale: Option<f64>,
    /// The frame alone, without the overlay.
    pub raw: bool,
    /// Only this region `[x, y, w, h]` of the frame, in frame pixels.
    pub crop: Option<[u32; 4]>,
    /// The object (by `id`) to emphasise.
    pub highlight: Option<u32>,
    /// The object (by `track_id`) to emphasise: the same fibre in every frame.
    pub highlight_track: Option<u64>,
}

/// The part of a cache key made of a request's options.
pub(super) type OptionsKey = (u64, bool, Option<[u32; 4]>, Option<u32>, Option<u64>);

impl PictureRequest {
    /// The scale asked for, 1 by default.
    pub fn scale(&self) -> f64 {
        self.scale.unwrap_or(1.0)
    }

    /// Checks the options that do not depend on the frame.
    pub fn validate(&self) -> Result<(), PictureError> {
        if let Some(s) = self.scale {
            if !(s.is_finite() && (SCALE_RANGE.0..=SCALE_RANGE.1).contains(&s)) {
                return Err(PictureError::bad(
                    "scale",
                    format!("must be a number within 1/64..=4, got {s}"),
                ));
            }
        }
        if let Some([_, _, w, h]) = self.crop {
            if w == 0 || h == 0 {
                return Err(PictureError::bad(
                    "crop",
                    format!("[x, y, w, h] needs a width and height of at least 1, got {w}x{h}"),
                ));
            }
        }
        if self.raw && self.highlight.is_some() {
            return Err(PictureError::bad(
                "highlight",
                "a raw frame has no overlay to highlight in",
            ));
        }
        if self.raw && self.highlight_track.is_some() {
            return Err(PictureError::bad(
                "highlight_track",
                "a raw frame has no overlay to highlight in",
            ));
        }
        Ok(())
    }

    /// The picture's pixels of the frame: the crop (or the whole frame) scaled.
    pub fn window(&self, width: u32, height: u32) -> PictureWindow {
        PictureWindow::of_crop((width, height), self.scale(), self.crop)
    }

    /// Checks the options against the frame (`width`x`height`) and its
    /// `result`, before anything is drawn: the crop lies within the frame,
    /// the picture holds no more pixels than the frame itself, and the
    /// object to highlight is in the frame. Returns the picture's window.
    pub fn validate_for(
        &self,
        width: u32,
        height: u32,
        result: &AnalysisResult,
    ) -> Result<PictureWindow, PictureError> {
        self.validate()?;
        if let Some([x, y, w, h]) = self.crop {
            let fits = u64::from(x) + u64::from(w) <= u64::from(width)
                && u64::from(y) + u64::from(h) <= u64::from(height);
            if !fits {
                return Err(PictureError::bad(
                    "crop",
                    format!("[{x}, {y}, {w}, {h}] reaches outside the {width}x{height} frame"),
                ));
            }
        }
        let window = self.window(width, height);
        let most = u64::from(width) * u64::from(height);
        if window.pixels() > most {
            return Err(PictureError::bad(
                "scale",
                format!(
                    "the picture would be {}x{} = {} pixels, more than the {most} of the \
                     {width}x{height} frame, the most a picture may hold; ask for a crop \
                     to enlarge a part",
                    window.width,
                    window.height,
                    window.pixels()
                ),
            ));
        }
        if let Some(id) = self.highlight {
            if !result.objects.iter().any(|o| o.id == id) {
                let ids = listed(result.objects.iter().map(|o| o.id.to_string()));
                return Err(PictureError::bad(
                    "highlight",
                    format!("no object {id} in this frame; its ids: {ids}"),
                ));
            }
        }
        if let Some(track) = self.highlight_track {
            if !result.objects.iter().any(|o| o.track_id == Some(track)) {
                let tracks = listed(
                    result
                        .objects
                        .iter()
                        .filter_map(|o| o.track_id)
                        .map(|t| t.to_string()),
                );
                return Err(PictureError::bad(
                    "highlight_track",
                    format!("no object of track {track} in this frame; its tracks: {tracks}"),
                ));
            }
        }
        Ok(window)
    }

    /// The cache key's part for these options: the scale by its bits, so
    /// that equal requests share a picture.
    pub(super) fn key(&self) -> OptionsKey {
        (
            self.scale().to_bits(),
            self.raw,
            self.crop,
            self.highlight,
            self.highlight_track,
        )
    }
}

/// `a, b, c`, the first [`IDS_LISTED`] of them and a count of the rest, or `none`.
fn listed(items: impl Iterator<Item = String>) -> String {
    let items: Vec<String> = items.collect();
    match items.len() {
        0 => "none".to_string(),
        n if n <= IDS_LISTED => items.join(", "),
        n => format!("{}, … ({n} in all)", items[..IDS_LISTED].join(", ")),
    }
}

/// Why no picture could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PictureError {
    /// No frame was analysed yet.
    #[error("no frame analysed yet")]
    NoFrame,
    /// An option is out of range; names it.
    #[error("`{option}`: {message}")]
    BadOption {
        /// The option, e.g. `crop`.
        option: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// Too many pictures wait to be drawn; the message names the bound met.
    #[error("{0}; try again shortly")]
    Busy(String),
    /// The drawing or encoding failed (logged; the service goes on).
    #[error("the picture could not be made: {0}")]
    Render(String),
}

impl PictureError {
    pub(super) fn bad(option: &'static str, message: impl Into<String>) -> Self {
        PictureError::BadOption {
            option,
            message: message.into(),
        }
    }
}
