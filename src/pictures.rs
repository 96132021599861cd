//! Pictures of the latest frame: its overlay (or the raw frame) as PNG,
//! rendered on demand, at a capped rate, cached per frame and shared by
//! every viewer.
//!
//! Nothing is drawn while nobody asks: the pipeline only keeps the latest
//! frame's pixels beside its result (an `Arc`, no copy). A request renders
//! on tokio's blocking pool, never on the analysis thread nor on the
//! runtime's core threads, one picture at a time and at most
//! `max_render_rate` pictures a second, whoever asks. Viewers asking for the
//! same picture of the same frame share one rendering: the first one renders,
//! the others wait for it or find it in the cache.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use image::codecs::png::PngEncoder;
use image::{GrayImage, ImageEncoder};
use tokio::sync::OnceCell;

use crate::hub::{Hub, Published};
use crate::overlay::{self, OverlayStyle};

/// Smallest and largest `scale`, as the overlay draws them.
pub const SCALE_RANGE: (f64, f64) = (1.0 / 64.0, 4.0);

/// Pictures kept, all frames and options together: the current frame's few
/// variants (page size, highlighted fibre, script's crop) and the previous
/// frame's, for a viewer still fetching it.
const CACHE_ENTRIES: usize = 16;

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

    /// Checks the crop against the frame's size.
    fn validate_for(&self, width: u32, height: u32) -> Result<(), PictureError> {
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
        Ok(())
    }

    /// The cache key's part for these options: the scale by its bits, so
    /// that equal requests share a picture.
    fn key(&self) -> (u64, bool, Option<[u32; 4]>, Option<u32>, Option<u64>) {
        (
            self.scale().to_bits(),
            self.raw,
            self.crop,
            self.highlight,
            self.highlight_track,
        )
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
    /// The drawing or encoding failed (logged; the service goes on).
    #[error("the picture could not be made: {0}")]
    Render(String),
}

impl PictureError {
    fn bad(option: &'static str, message: impl Into<String>) -> Self {
        PictureError::BadOption {
            option,
            message: message.into(),
        }
    }
}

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

/// How pictures are made.
#[derive(Debug, Clone, Copy)]
pub struct PictureSettings {
    /// Pictures rendered per second at most, all viewers together (the cache
    /// answers the rest).
    pub max_render_rate: f64,
}

impl Default for PictureSettings {
    fn default() -> Self {
        PictureSettings {
            max_render_rate: 10.0,
        }
    }
}

type Slot = Arc<OnceCell<Result<Arc<Picture>, PictureError>>>;
type Key = (u64, (u64, bool, Option<[u32; 4]>, Option<u32>, Option<u64>));

/// The picture maker shared by the TCP server and the web page.
pub struct Pictures {
    /// Where the latest result and its frame come from.
    hub: Arc<Hub>,
    /// Recent pictures, newest last; a slot being filled is already here, so
    /// that a second viewer waits for the first one's rendering instead of
    /// starting its own.
    cache: Mutex<Vec<(Key, Slot)>>,
    /// When the next rendering may start. Held (a fair lock) while rendering,
    /// so renderings run one at a time, in order of request, spaced by the cap.
    next_render: tokio::sync::Mutex<Instant>,
    /// Time between two renderings: the rate cap.
    interval: Duration,
    /// Pictures rendered, for the status and the tests.
    renders: AtomicU64,
    /// Pictures served from the cache.
    hits: AtomicU64,
}

impl Pictures {
    /// A picture maker over `hub`.
    pub fn new(hub: Arc<Hub>, settings: PictureSettings) -> Self {
        let rate = if settings.max_render_rate.is_finite() && settings.max_render_rate > 0.0 {
            settings.max_render_rate
        } else {
            1.0
        };
        Pictures {
            hub,
            cache: Mutex::new(Vec::new()),
            next_render: tokio::sync::Mutex::new(Instant::now()),
            interval: Duration::from_secs_f64(1.0 / rate),
            renders: AtomicU64::new(0),
            hits: AtomicU64::new(0),
        }
    }

    /// Pictures rendered so far.
    pub fn renders(&self) -> u64 {
        self.renders.load(Ordering::Relaxed)
    }

    /// Requests answered from the cache so far.
    pub fn cache_hits(&self) -> u64 {
        self.hits.load(Ordering::Relaxed)
    }

    /// A picture of the latest analysed frame.
    pub async fn latest(&self, request: &PictureRequest) -> Result<Arc<Picture>, PictureError> {
        request.validate()?;
        let (published, image) = latest_pair(&self.hub).ok_or(PictureError::NoFrame)?;
        request.validate_for(image.width(), image.height())?;
        let key = (published.seq, request.key());
        let (slot, fresh) = {
            let mut cache = self.cache.lock().unwrap();
            match cache.iter().find(|(k, _)| *k == key) {
                Some((_, slot)) => (slot.clone(), false),
                None => {
                    // Pictures of frames before the previous one will not be asked for again.
                    cache.retain(|((seq, _), _)| seq + 1 >= published.seq);
                    if cache.len() >= CACHE_ENTRIES {
                        cache.remove(0);
                    }
                    let slot: Slot = Arc::default();
                    cache.push((key, slot.clone()));
                    (slot, true)
                }
            }
        };
        if !fresh {
            self.hits.fetch_add(1, Ordering::Relaxed);
        }
        slot.get_or_init(|| self.render(published, image, request.clone()))
            .await
            .clone()
    }

    /// Waits for the rate cap, then draws and encodes on the blocking pool.
    async fn render(
        &self,
        published: Arc<Published>,
        image: Arc<GrayImage>,
        request: PictureRequest,
    ) -> Result<Arc<Picture>, PictureError> {
        let mut next = self.next_render.lock().await;
        tokio::time::sleep_until((*next).into()).await;
        let seq = published.seq;
        let made = tokio::task::spawn_blocking(move || make(&published, &image, request)).await;
        *next = Instant::now() + self.interval;
        drop(next);
        self.renders.fetch_add(1, Ordering::Relaxed);
        match made {
            Ok(Ok(p)) => Ok(Arc::new(p)),
            Ok(Err(e)) => {
                tracing::error!(seq, error = %e, "picture failed");
                Err(e)
            }
            Err(e) => {
                tracing::error!(seq, error = %e, "drawing a picture panicked");
                Err(PictureError::Render(format!("drawing panicked: {e}")))
            }
        }
    }
}

/// The latest result and the pixels of the same frame. The hub stores the
/// pixels just before the result, so a reader between the two sees pixels
/// one frame ahead: it reads the result again.
fn latest_pair(hub: &Hub) -> Option<(Arc<Published>, Arc<GrayImage>)> {
    for _ in 0..100 {
        let published = hub.latest()?;
        let (seq, image) = hub.latest_image()?;
        if seq == published.seq {
            return Some((published, image));
        }
        std::thread::yield_now();
    }
    None
}

/// Draws and encodes one picture (blocking).
pub fn make(
    published: &Published,
    image: &GrayImage,
    request: PictureRequest,
) -> Result<Picture, PictureError> {
    request.validate()?;
    request.validate_for(image.width(), image.height())?;
    let scale = request.scale();
    // The picture's region in picture pixels: the crop's corners, scaled.
    let [cx, cy, cw, ch] = request
        .crop
        .unwrap_or([0, 0, image.width(), image.height()]);
    let to_pic = |v: u32| (f64::from(v) * scale).round() as u32;
    let (x0, y0) = (to_pic(cx), to_pic(cy));
    let (w, h) = (
        (to_pic(cx + cw).saturating_sub(x0)).max(1),
        (to_pic(cy + ch).saturating_sub(y0)).max(1),
    );
    let mut png = Vec::new();
    let encoder = PngEncoder::new(&mut png);
    let encoded = if request.raw {
        let region = image::imageops::crop_imm(image, cx, cy, cw, ch).to_image();
        let grey = resized(&region, w, h);
        encoder.write_image(grey.as_raw(), w, h, image::ExtendedColorType::L8)
    } else {
        let style = OverlayStyle {
            scale,
            highlight: request.highlight,
            highlight_track: request.highlight_track,
            ..OverlayStyle::default()
        };
        let full = overlay::draw(image, &published.result, &style);
        let (w, h) = (
            w.min(full.width().saturating_sub(x0)).max(1),
            h.min(full.height().saturating_sub(y0)).max(1),
        );
        let pic = if (w, h) == full.dimensions() {
            full
        } else {
            image::imageops::crop_imm(
                &full,
                x0.min(full.width() - 1),
                y0.min(full.height() - 1),
                w,
                h,
            )
            .to_image()
        };
        encoder.write_image(
            pic.as_raw(),
            pic.width(),
            pic.height(),
            image::ExtendedColorType::Rgb8,
        )
    };
    encoded.map_err(|e| PictureError::Render(e.to_string()))?;
    let (width, height) = png_size(&png).unwrap_or((w, h));
    Ok(Picture {
        seq: published.seq,
        captured_unix_ms: published.frame.captured_unix_ms,
        width,
        height,
        request,
        png,
    })
}

/// The grey image at `w`x`h`: box-averaged when smaller, like the overlay's background.
fn resized(img: &GrayImage, w: u32, h: u32) -> GrayImage {
    if (w, h) == img.dimensions() {
        img.clone()
    } else if w <= img.width() && h <= img.height() {
        image::imageops::thumbnail(img, w, h)
    } else {
        image::imageops::resize(img, w, h, image::imageops::FilterType::Nearest)
    }
}

/// Width and height from a PNG's header.
fn png_size(png: &[u8]) -> Option<(u32, u32)> {
    let ihdr = png.get(16..24)?;
    Some((
        u32::from_be_bytes(ihdr[0..4].try_into().ok()?),
        u32::from_be_bytes(ihdr[4..8].try_into().ok()?),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hub::fixtures::published;

    fn decode(p: &Picture) -> image::DynamicImage {
        image::load_from_memory_with_format(&p.png, image::ImageFormat::Png).unwrap()
    }

    #[test]
    fn scale_and_crop_set_the_size() {
        let p = published(3, 200, 100);
        let img = GrayImage::from_pixel(200, 100, image::Luma([77]));
        let whole = make(&p, &img, PictureRequest::default()).unwrap();
        assert_eq!((whole.width, whole.height, whole.seq), (200, 100, 3));
        assert_eq!(decode(&whole).to_rgb8().dimensions(), (200, 100));
        let half = PictureRequest {
            scale: Some(0.5),
            crop: Some([20, 10, 60, 40]),
            ..Default::default()
        };
        let pic = make(&p, &img, half).unwrap();
        assert_eq!(decode(&pic).to_rgb8().dimensions(), (30, 20));
        let raw = PictureRequest {
            raw: true,
            crop: Some([150, 50, 50, 50]),
            scale: Some(2.0),
            ..Default::default()
        };
        let pic = make(&p, &img, raw).unwrap();
        let grey = decode(&pic).to_luma8();
        assert_eq!(grey.dimensions(), (100, 100));
        assert!(grey.pixels().all(|v| v[0] == 77));
    }

    #[test]
    fn bad_options_are_named() {
        let p = published(0, 50, 40);
        let img = GrayImage::new(50, 40);
        let option = |r: PictureRequest| match make(&p, &img, r).unwrap_err() {
            PictureError::BadOption { option, .. } => option,
            other => panic!("{other:?}"),
        };
        for s in [0.0, -1.0, 5.0, f64::NAN] {
            let r = PictureRequest {
                scale: Some(s),
                ..Default::default()
            };
            assert_eq!(option(r), "scale");
        }
        for crop in [[0, 0, 0, 10], [40, 0, 11, 10], [0, 39, 10, 2]] {
            let r = PictureRequest {
                crop: Some(crop),
                ..Default::default()
            };
            assert_eq!(option(r), "crop");
        }
        let r = PictureRequest {
            raw: true,
            highlight: Some(1),
            ..Default::default()
        };
        assert_eq!(option(r), "highlight");
        let r = PictureRequest {
            raw: true,
            highlight_track: Some(1),
            ..Default::default()
        };
        assert_eq!(option(r), "highlight_track");
    }
}
