//! Pictures of the latest frame: its overlay (or the raw frame) as PNG,
//! rendered on demand, at a capped rate, cached per frame and shared by
//! every viewer.
//!
//! Nothing is drawn while nobody asks: the pipeline only keeps the latest
//! frame's pixels beside its result (an `Arc`, no copy). A request is checked
//! against the frame before any work (crop, size, highlighted object), then
//! renders on tokio's blocking pool, never on the analysis thread nor on the
//! runtime's core threads, one picture at a time and at most
//! `max_render_rate` pictures a second, whoever asks, and only the pixels
//! asked for. Requests wait for their turn per client, the client served
//! least recently first, a bounded number of them (`queue`), so that one
//! client's flood delays another's picture by at most one rendering. Viewers
//! asking for the same picture of the same frame share one rendering: the
//! first one renders, the others wait for it or find it in the cache.
//!
//! The request and its checks are in `request`, the drawing and encoding in
//! `make`, the turns in `queue`, the finished picture in `picture`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use image::GrayImage;
use tokio::sync::OnceCell;

use crate::hub::{Hub, Published};

mod make;
mod picture;
mod queue;
mod request;

pub use make::make;
pub use picture::Picture;
pub use queue::PictureClient;
pub use request::{PictureError, PictureRequest, SCALE_RANGE};

use queue::RenderQueue;
use request::OptionsKey;

/// Pictures kept, all frames and options together: the current frame's few
/// variants (page size, highlighted fibre, script's crop) and the previous
/// frame's, for a viewer still fetching it.
const CACHE_ENTRIES: usize = 16;

/// Requests of one client waiting to be drawn at most: a page asks for one
/// picture at a time, a TCP connection sends one request at a time, so more
/// are a flood (of one browser's connections, say).
pub const MAX_WAITING_PER_CLIENT: usize = 4;

/// Requests waiting to be drawn at most, all clients together: beyond, a
/// request waits longer than is worth it (at 10 pictures a second, 3 s).
pub const MAX_WAITING: usize = 32;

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
type Key = (u64, OptionsKey);

/// The picture maker shared by the TCP server and the web page.
pub struct Pictures {
    /// Where the latest result and its frame come from.
    hub: Arc<Hub>,
    /// Recent pictures, newest last; a slot being filled is already here, so
    /// that a second viewer waits for the first one's rendering instead of
    /// starting its own.
    cache: Mutex<Vec<(Key, Slot)>>,
    /// The turns to render: one at a time, fairly between clients, spaced
    /// by the rate cap, a bounded number waiting.
    queue: Arc<RenderQueue>,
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
            queue: RenderQueue::new(
                MAX_WAITING_PER_CLIENT,
                MAX_WAITING,
                Duration::from_secs_f64(1.0 / rate),
            ),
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

    /// A picture of the latest analysed frame for `client`: from the cache,
    /// or rendered in `client`'s turn ([`PictureError::Busy`] when too many
    /// wait already).
    pub async fn latest(
        &self,
        client: PictureClient,
        request: &PictureRequest,
    ) -> Result<Arc<Picture>, PictureError> {
        request.validate()?;
        let (published, image) = latest_pair(&self.hub).ok_or(PictureError::NoFrame)?;
        request.validate_for(image.width(), image.height(), &published.result)?;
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
        // A refused turn leaves the slot empty: the next asker tries anew.
        slot.get_or_try_init(|| self.render(client, published, image, request.clone()))
            .await?
            .clone()
    }

    /// Waits for `client`'s turn and the rate cap, then draws and encodes on
    /// the blocking pool. `Err` only when refused a turn; a failed picture
    /// is `Ok(Err(..))`, cached like a picture.
    async fn render(
        &self,
        client: PictureClient,
        published: Arc<Published>,
        image: Arc<GrayImage>,
        request: PictureRequest,
    ) -> Result<Result<Arc<Picture>, PictureError>, PictureError> {
        let turn = self
            .queue
            .turn(client)
            .await
            .map_err(|full| PictureError::Busy(full.to_string()))?;
        tokio::time::sleep_until(turn.start().into()).await;
        let seq = published.seq;
        // The turn is held until the drawing ends, even if the asker leaves.
        let made = tokio::task::spawn_blocking(move || {
            let made = make(&published, &image, request);
            drop(turn);
            made
        })
        .await;
        self.renders.fetch_add(1, Ordering::Relaxed);
        Ok(match made {
            Ok(Ok(p)) => Ok(Arc::new(p)),
            Ok(Err(e)) => {
                tracing::error!(seq, error = %e, "picture failed");
                Err(e)
            }
            Err(e) => {
                tracing::error!(seq, error = %e, "drawing a picture panicked");
                Err(PictureError::Render(format!("drawing panicked: {e}")))
            }
        })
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

    #[test]
    fn a_highlight_must_name_an_object_of_the_frame() {
        let mut p = published(5, 100, 80);
        let mut result = (*p.result).clone();
        for (id, track) in [(0, 7), (1, 9)] {
            let mut o = crate::contract::FibreObject::new(
                id,
                crate::contract::Status::Graspable,
                [10, 10, 20, 10],
                30,
                (10..=20).map(|x| [x, 10]).collect(),
            );
            o.track_id = Some(track);
            result.objects.push(o);
        }
        p.result = Arc::new(result);
        let img = GrayImage::new(100, 80);
        let ask = |highlight, highlight_track| {
            make(
                &p,
                &img,
                PictureRequest {
                    highlight,
                    highlight_track,
                    ..Default::default()
                },
            )
        };
        assert!(ask(Some(1), None).is_ok());
        assert!(ask(None, Some(9)).is_ok());
        match ask(Some(4), None).unwrap_err() {
            PictureError::BadOption { option, message } => {
                assert_eq!(option, "highlight");
                assert!(
                    message.contains("no object 4") && message.contains("0, 1"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
        match ask(None, Some(8)).unwrap_err() {
            PictureError::BadOption { option, message } => {
                assert_eq!(option, "highlight_track");
                assert!(
                    message.contains("track 8") && message.contains("7, 9"),
                    "{message}"
                );
            }
            other => panic!("{other:?}"),
        }
        // A frame without objects says so.
        let empty = published(6, 100, 80);
        let e = make(
            &empty,
            &img,
            PictureRequest {
                highlight: Some(0),
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("its ids: none"), "{e}");
    }

    #[test]
    fn a_picture_holds_no_more_pixels_than_its_frame() {
        let p = published(0, 200, 100);
        let img = GrayImage::new(200, 100);
        let big = PictureRequest {
            scale: Some(4.0),
            ..Default::default()
        };
        match make(&p, &img, big).unwrap_err() {
            PictureError::BadOption { option, message } => {
                assert_eq!(option, "scale");
                assert!(message.contains("800x400 = 320000 pixels"), "{message}");
                assert!(message.contains("20000 of the 200x100 frame"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        // A part of it, enlarged to the frame's size, is fine.
        let part = PictureRequest {
            scale: Some(4.0),
            crop: Some([10, 10, 50, 25]),
            ..Default::default()
        };
        let pic = make(&p, &img, part).unwrap();
        assert_eq!((pic.width, pic.height), (200, 100));
    }
}
