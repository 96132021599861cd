//! The page's open connections and when bytes last moved on each, so that
//! a full listener makes room for a newcomer by closing the connection idle
//! for longest, as the TCP port does ([`crate::server::registry`]): a few
//! connections that never send anything cannot hold every place.
//!
//! A connection answering a request is never chosen, so no answer is cut;
//! only when every place is answering is the newcomer refused (`503`).

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

/// When bytes last moved on a connection, and how many of its requests are
/// being answered.
pub(super) struct Activity {
    /// The connection's start, the reference of `last_ms`.
    start: Instant,
    /// Milliseconds from `start` to the last read or write of a byte.
    last_ms: AtomicU64,
    /// Requests being answered: not to be evicted meanwhile.
    answering: AtomicUsize,
}

impl Activity {
    pub(super) fn new() -> Activity {
        Activity {
            start: Instant::now(),
            last_ms: AtomicU64::new(0),
            answering: AtomicUsize::new(0),
        }
    }

    /// A byte moved.
    pub(super) fn moved(&self) {
        let ms = self.start.elapsed().as_millis() as u64;
        self.last_ms.store(ms, Ordering::Relaxed);
    }

    /// How long nothing has moved.
    fn idle(&self) -> Duration {
        self.start.elapsed() - Duration::from_millis(self.last_ms.load(Ordering::Relaxed))
    }

    /// Completes once nothing has moved for `limit`.
    pub(super) async fn idle_for(&self, limit: Duration) {
        loop {
            let due =
                self.start + Duration::from_millis(self.last_ms.load(Ordering::Relaxed)) + limit;
            if Instant::now() >= due {
                return;
            }
            tokio::time::sleep_until(due).await;
        }
    }

    /// A request is being answered until the guard is dropped.
    pub(super) fn answering(self: &Arc<Self>) -> Answering {
        self.answering.fetch_add(1, Ordering::Relaxed);
        Answering(self.clone())
    }
}

/// A request of a connection being answered (see [`Activity::answering`]).
pub(super) struct Answering(Arc<Activity>);

impl Drop for Answering {
    fn drop(&mut self) {
        self.0.answering.fetch_sub(1, Ordering::Relaxed);
        self.0.moved();
    }
}

/// The open connections of one listener.
#[derive(Default)]
pub(super) struct Open {
    next: AtomicU64,
    by_id: Mutex<HashMap<u64, (Arc<Activity>, CancellationToken)>>,
}

impl Open {
    /// Registers a connection until the returned guard is dropped.
    pub(super) fn add(
        self: &Arc<Self>,
        activity: Arc<Activity>,
        close: CancellationToken,
    ) -> Registered {
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        self.lock().insert(id, (activity, close));
        Registered(self.clone(), id)
    }

    /// Closes the connection idle for longest that is answering nothing,
    /// and says for how long it was idle; `None` when every one is busy.
    pub(super) fn evict_longest_idle(&self) -> Option<Duration> {
        let mut by_id = self.lock();
        let (id, idle) = by_id
            .iter()
            .filter(|(_, (a, _))| a.answering.load(Ordering::Relaxed) == 0)
            .map(|(id, (a, _))| (*id, a.idle()))
            // Of two idle as long, the older.
            .max_by_key(|(id, idle)| (*idle, std::cmp::Reverse(*id)))?;
        let (_, close) = by_id.remove(&id)?;
        close.cancel();
        Some(idle)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<u64, (Arc<Activity>, CancellationToken)>> {
        self.by_id.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A connection's entry in [`Open`], removed when dropped.
pub(super) struct Registered(Arc<Open>, u64);

impl Drop for Registered {
    fn drop(&mut self) {
        self.0.lock().remove(&self.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_idle_connection_answering_nothing_is_evicted() {
        let open = Arc::new(Open::default());
        let activities = [(); 3].map(|_| Arc::new(Activity::new()));
        let tokens = [(); 3].map(|_| CancellationToken::new());
        let _old = open.add(activities[0].clone(), tokens[0].clone());
        let _busy = open.add(activities[1].clone(), tokens[1].clone());
        let answering = activities[1].answering();
        std::thread::sleep(Duration::from_millis(20));
        let _new = open.add(activities[2].clone(), tokens[2].clone());
        activities[2].moved();
        // The first is as old as the second, which is answering: it goes.
        assert!(open.evict_longest_idle().unwrap() >= Duration::from_millis(20));
        assert_eq!(
            tokens.each_ref().map(|t| t.is_cancelled()),
            [true, false, false]
        );
        // Then the newest; the one answering never, while it answers.
        assert!(open.evict_longest_idle().is_some());
        assert_eq!(
            tokens.each_ref().map(|t| t.is_cancelled()),
            [true, false, true]
        );
        assert_eq!(open.evict_longest_idle(), None);
        drop(answering);
        assert!(open.evict_longest_idle().is_some());
        assert!(tokens[1].is_cancelled());
    }
}
