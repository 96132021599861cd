//! The page's viewer places: one per open event stream, at most
//! `[web] max_viewers`.
//!
//! A stream whose client does not read fills its socket; then the stream is
//! no longer asked for events and its place would be held for ever. So each
//! place notes when its stream last took an event (a reading page takes the
//! status every second), and when every place is taken, a newcomer gets the
//! place of the stream that took none for longest — if that is at least
//! [`STALLED_AFTER`] — whose connection is closed (logged with the reason).
//! Otherwise the newcomer is refused.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

/// A stream that took no event for this long (while one was due every
/// second) has a client that does not read: its place may be given away.
pub const STALLED_AFTER: Duration = Duration::from_secs(5);

/// The places and who holds them.
#[derive(Debug)]
pub struct Viewers {
    /// Most places.
    max: usize,
    /// The reference of every place's `last_taken_ms`.
    start: Instant,
    /// The open streams.
    places: Mutex<Vec<Place>>,
    /// The next place's id.
    next_id: AtomicU64,
}

/// One open stream, as the registry sees it.
#[derive(Debug)]
struct Place {
    id: u64,
    /// Milliseconds from `Viewers::start` to the last event the stream took.
    last_taken_ms: Arc<AtomicU64>,
    /// Closes the stream's connection.
    close: CancellationToken,
}

/// A place held by a stream; given back when dropped.
#[derive(Debug)]
pub struct ViewerPlace {
    viewers: Arc<Viewers>,
    id: u64,
    /// Shared with the registry, which compares it.
    last_taken_ms: Arc<AtomicU64>,
}

impl Viewers {
    /// `max` places (at least one).
    pub fn new(max: usize) -> Arc<Viewers> {
        Arc::new(Viewers {
            max: max.max(1),
            start: Instant::now(),
            places: Mutex::new(Vec::new()),
            next_id: AtomicU64::new(0),
        })
    }

    /// Most places.
    pub fn max(&self) -> usize {
        self.max
    }

    /// Places taken.
    pub fn count(&self) -> usize {
        self.lock().len()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Place>> {
        self.places.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn now_ms(&self) -> u64 {
        self.start.elapsed().as_millis() as u64
    }

    /// A place for a stream on the connection `close` closes: a free one, or
    /// the place of the longest-stalled stream; `None` when all are taken by
    /// streams that read.
    pub fn admit(self: &Arc<Self>, close: CancellationToken) -> Option<ViewerPlace> {
        self.admit_at(close, self.now_ms())
    }

    /// [`admit`](Self::admit) at `now` (ms from `start`).
    fn admit_at(self: &Arc<Self>, close: CancellationToken, now: u64) -> Option<ViewerPlace> {
        let mut places = self.lock();
        if places.len() >= self.max {
            let (i, stalled_ms) = places
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    (
                        i,
                        now.saturating_sub(p.last_taken_ms.load(Ordering::Relaxed)),
                    )
                })
                .max_by_key(|&(_, ms)| ms)?;
            if stalled_ms < STALLED_AFTER.as_millis() as u64 {
                return None;
            }
            let evicted = places.swap_remove(i);
            evicted.close.cancel();
            tracing::warn!(
                reason = "took no event",
                stalled_s = stalled_ms / 1000,
                max_viewers = self.max,
                "an event stream whose client does not read was closed to make room for a new viewer"
            );
        }
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let last_taken_ms = Arc::new(AtomicU64::new(now));
        places.push(Place {
            id,
            last_taken_ms: last_taken_ms.clone(),
            close,
        });
        Some(ViewerPlace {
            viewers: self.clone(),
            id,
            last_taken_ms,
        })
    }
}

impl ViewerPlace {
    /// The stream took an event now.
    pub fn took(&self) {
        self.took_at(self.viewers.now_ms());
    }

    fn took_at(&self, now: u64) {
        self.last_taken_ms.store(now, Ordering::Relaxed);
    }
}

impl Drop for ViewerPlace {
    fn drop(&mut self) {
        self.viewers.lock().retain(|p| p.id != self.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stalled_stream_gives_its_place_and_a_reading_one_keeps_it() {
        let v = Viewers::new(2);
        let (c1, c2) = (CancellationToken::new(), CancellationToken::new());
        let a = v.admit_at(c1.clone(), 0).unwrap();
        let b = v.admit_at(c2.clone(), 0).unwrap();
        let soon = STALLED_AFTER.as_millis() as u64 - 1;
        assert!(
            v.admit_at(CancellationToken::new(), soon).is_none(),
            "none stalled: refused"
        );
        let later = STALLED_AFTER.as_millis() as u64 + 1000;
        b.took_at(later);
        let c = v
            .admit_at(CancellationToken::new(), later)
            .expect("a's place");
        assert!(c1.is_cancelled() && !c2.is_cancelled());
        assert_eq!(v.count(), 2);
        drop(a); // its place was already given away
        assert_eq!(v.count(), 2);
        drop((b, c));
        assert_eq!(v.count(), 0);
    }
}
