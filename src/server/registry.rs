//! The server's places: one per connection, with what it was last seen
//! doing, so that a full server makes room for a newcomer instead of
//! refusing it (as redis drops a slow pub/sub client).
//!
//! When all `max_clients` places are taken, a newcomer still gets one:
//! the connection evicted for it is, first, the subscription that has been
//! unable to take results for longest, else the connection idle for
//! longest (a client between requests, or a subscription with nothing
//! delivered for longest). A connection in the middle of a request is
//! never evicted; only when every place is (every client waiting for an
//! answer at once) is the newcomer refused. The evicted connection is told
//! why (`evicted`) and closed; its place is counted free at once.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use tokio::sync::Notify;

use super::response::ClientCounts;

/// Why a connection was closed to make room.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Eviction {
    /// It was the connection idle for longest.
    Idle {
        /// How long it had been idle.
        for_ms: u64,
    },
    /// It was the subscription furthest behind.
    Behind {
        /// How long it had been unable to take a result.
        for_ms: u64,
    },
}

impl Eviction {
    /// The message the evicted client reads, naming the limit.
    pub fn message(self, max_clients: usize) -> String {
        match self {
            Eviction::Idle { for_ms } => format!(
                "the server serves at most {max_clients} clients and a new one came: this \
                 connection, idle for {for_ms} ms (the longest), is closed to make room"
            ),
            Eviction::Behind { for_ms } => format!(
                "the server serves at most {max_clients} clients and a new one came: this \
                 subscription, unable to take results for {for_ms} ms (the furthest behind), \
                 is closed to make room"
            ),
        }
    }
}

/// One connection's place: what the registry knows of it.
#[derive(Debug)]
pub struct Place {
    /// Its key in the registry.
    id: u64,
    /// When the registry started: the origin of the times below.
    epoch: Instant,
    /// Last sign of use (ms since `epoch`): a request read, or a result
    /// handed to a subscriber's socket; the longest idle is evicted first.
    last_active_ms: AtomicU64,
    /// Answering a request now: never evicted then, so no answer is cut.
    busy: AtomicBool,
    /// Since when (ms since `epoch`, plus one; 0: not) a subscription has
    /// had a result it could not take: the furthest behind goes first.
    behind_since_ms: AtomicU64,
    /// Set once, when the registry evicts it.
    eviction: OnceLock<Eviction>,
    /// Wakes the connection's task when it is evicted.
    wake: Notify,
}

impl Place {
    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    /// The client did something (sent a request, took a result).
    pub fn touch(&self) {
        self.last_active_ms.store(self.now_ms(), Ordering::Relaxed);
    }

    /// Whether a request is being answered (not evictable meanwhile).
    pub fn set_busy(&self, busy: bool) {
        self.busy.store(busy, Ordering::Relaxed);
        self.touch();
    }

    /// A subscription has a result it cannot take yet (`true`), or has
    /// just taken one (`false`).
    pub fn set_behind(&self, behind: bool) {
        if behind {
            let since = self.now_ms() + 1;
            let _ = self.behind_since_ms.compare_exchange(
                0,
                since,
                Ordering::Relaxed,
                Ordering::Relaxed,
            );
        } else {
            self.behind_since_ms.store(0, Ordering::Relaxed);
            self.touch();
        }
    }

    /// How long a subscription has been unable to take a result, if it is.
    pub fn behind_for(&self) -> Option<Duration> {
        match self.behind_since_ms.load(Ordering::Relaxed) {
            0 => None,
            since => Some(Duration::from_millis(
                self.now_ms().saturating_sub(since - 1),
            )),
        }
    }

    /// Waits until the registry evicts this connection, and says why.
    /// Cancel-safe.
    pub async fn evicted(&self) -> Eviction {
        loop {
            let notified = self.wake.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            if let Some(e) = self.eviction.get() {
                return *e;
            }
            notified.await;
        }
    }
}

/// Every connection's place, and the limit on them.
#[derive(Debug)]
pub struct Registry {
    /// The connections holding a place now.
    places: Mutex<HashMap<u64, Arc<Place>>>,
    /// Places at most (`server.max_clients`).
    max: usize,
    /// The next place's key.
    next_id: AtomicU64,
    /// The origin of every place's times.
    epoch: Instant,
    /// `connected` and `evicted` are counted here, where places are given
    /// and freed, so `status` agrees with the limit.
    counts: Arc<ClientCounts>,
}

/// A connection's hold on its place; frees it when dropped.
#[derive(Debug)]
pub struct Ticket {
    /// Where to give the place back.
    registry: Arc<Registry>,
    /// The place.
    place: Arc<Place>,
}

impl std::ops::Deref for Ticket {
    type Target = Place;
    fn deref(&self) -> &Place {
        &self.place
    }
}

impl Drop for Ticket {
    fn drop(&mut self) {
        self.registry.release(self.place.id);
    }
}

/// A newcomer's place, and the connection evicted to make room for it.
#[derive(Debug)]
pub struct Admission {
    /// The newcomer's place.
    pub ticket: Ticket,
    /// Evicted for it (already told), if the server was full.
    pub evicted: Option<Eviction>,
}

impl Registry {
    /// At most `max` places, counted in `counts`.
    pub fn new(max: usize, counts: Arc<ClientCounts>) -> Arc<Registry> {
        Arc::new(Registry {
            places: Mutex::new(HashMap::with_capacity(max.min(4096))),
            max: max.max(1),
            next_id: AtomicU64::new(0),
            epoch: Instant::now(),
            counts,
        })
    }

    /// Places at most.
    pub fn max(&self) -> usize {
        self.max
    }

    /// Places taken now.
    pub fn len(&self) -> usize {
        self.places.lock().unwrap().len()
    }

    /// Whether no place is taken.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A place for a newcomer, evicting another connection if all are
    /// taken; `None` only when every place is answering a request.
    pub fn admit(self: &Arc<Self>) -> Option<Admission> {
        let mut places = self.places.lock().unwrap();
        let mut evicted = None;
        if places.len() >= self.max {
            let (id, why) = self.victim(&places)?;
            let victim = places.remove(&id).expect("the victim is listed");
            let _ = victim.eviction.set(why);
            victim.wake.notify_waiters();
            self.counts.evicted.fetch_add(1, Ordering::Relaxed);
            self.counts.connected.fetch_sub(1, Ordering::Relaxed);
            evicted = Some(why);
        }
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let place = Arc::new(Place {
            id,
            epoch: self.epoch,
            last_active_ms: AtomicU64::new(self.epoch.elapsed().as_millis() as u64),
            busy: AtomicBool::new(false),
            behind_since_ms: AtomicU64::new(0),
            eviction: OnceLock::new(),
            wake: Notify::new(),
        });
        places.insert(id, place.clone());
        self.counts.connected.fetch_add(1, Ordering::Relaxed);
        Some(Admission {
            ticket: Ticket {
                registry: self.clone(),
                place,
            },
            evicted,
        })
    }

    /// Whom to evict: the subscription behind for longest, else the
    /// connection idle for longest; never one answering a request.
    fn victim(&self, places: &HashMap<u64, Arc<Place>>) -> Option<(u64, Eviction)> {
        let now = self.epoch.elapsed().as_millis() as u64;
        let behind = places
            .values()
            .filter_map(|p| match p.behind_since_ms.load(Ordering::Relaxed) {
                0 => None,
                since => Some((since, p.id)),
            })
            .min();
        if let Some((since, id)) = behind {
            let for_ms = now.saturating_sub(since - 1);
            return Some((id, Eviction::Behind { for_ms }));
        }
        places
            .values()
            .filter(|p| !p.busy.load(Ordering::Relaxed))
            .map(|p| (p.last_active_ms.load(Ordering::Relaxed), p.id))
            .min()
            .map(|(last, id)| {
                let for_ms = now.saturating_sub(last);
                (id, Eviction::Idle { for_ms })
            })
    }

    /// Frees place `id` (if it was not evicted already).
    fn release(&self, id: u64) {
        if self.places.lock().unwrap().remove(&id).is_some() {
            self.counts.connected.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn registry(max: usize) -> Arc<Registry> {
        Registry::new(max, Arc::default())
    }

    #[test]
    fn places_are_freed_when_their_tickets_drop() {
        let r = registry(2);
        let a = r.admit().unwrap();
        let b = r.admit().unwrap();
        assert!(a.evicted.is_none() && b.evicted.is_none());
        assert_eq!(
            (r.len(), r.counts.connected.load(Ordering::Relaxed)),
            (2, 2)
        );
        drop(a);
        assert_eq!(
            (r.len(), r.counts.connected.load(Ordering::Relaxed)),
            (1, 1)
        );
        let c = r.admit().unwrap();
        assert!(c.evicted.is_none(), "a freed place is free at once");
        drop((b, c));
        assert!(r.is_empty());
    }

    #[test]
    fn a_full_registry_evicts_the_furthest_behind_then_the_longest_idle_never_the_busy() {
        let r = registry(3);
        let busy = r.admit().unwrap().ticket;
        let idle = r.admit().unwrap().ticket;
        let behind = r.admit().unwrap().ticket;
        busy.set_busy(true);
        behind.set_behind(true);
        std::thread::sleep(Duration::from_millis(5));
        idle.touch();
        let d = r.admit().unwrap();
        assert!(matches!(d.evicted, Some(Eviction::Behind { .. })), "{d:?}");
        assert!(behind.eviction.get().is_some());
        let e = r.admit().unwrap();
        assert!(matches!(e.evicted, Some(Eviction::Idle { .. })), "{e:?}");
        // `d` is now the longest idle of the unbusy ones.
        assert!(d.ticket.eviction.get().is_some() || idle.eviction.get().is_some());
        assert!(busy.eviction.get().is_none());
        assert_eq!(r.len(), 3);
        e.ticket.set_busy(true);
        let f = r.admit().unwrap();
        f.ticket.set_busy(true);
        assert!(r.admit().is_none(), "every place busy: refused");
        // Dropping an evicted connection's ticket frees nothing twice.
        drop((idle, behind));
        assert_eq!(r.len(), 3);
        assert_eq!(r.counts.evicted.load(Ordering::Relaxed), 3);
    }

    #[tokio::test]
    async fn an_evicted_connection_is_woken_with_its_reason() {
        let r = registry(1);
        let a = r.admit().unwrap().ticket;
        let waiter = {
            let place = a.place.clone();
            tokio::spawn(async move { place.evicted().await })
        };
        tokio::task::yield_now().await;
        let _b = r.admit().unwrap();
        let why = tokio::time::timeout(Duration::from_secs(5), waiter)
            .await
            .unwrap()
            .unwrap();
        assert!(matches!(why, Eviction::Idle { .. }));
        assert!(why.message(1).contains("at most 1 clients"));
    }
}
