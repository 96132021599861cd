//! The turn to render a picture, given fairly: requests wait per client
//! (a TCP connection, a web viewer's address), the client served least
//! recently goes first, a bounded number wait per client and in all, and
//! turns are spaced by the rate cap.
//!
//! So a client that keeps asking (pipelined requests, many concurrent ones
//! from one address) delays another client's picture by at most the one
//! render in progress: the other client, served less recently, is next.
//! Beyond the bounds a request is refused at once ([`Full`]) rather than
//! queued behind work nobody may wait for.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::oneshot;

/// Who asks for a picture: requests are queued per client and served in turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PictureClient {
    /// A TCP connection, by a number unique to it while it is open.
    Connection(u64),
    /// A viewer of the web page, by its address: one browser's requests,
    /// whatever connections it opens, are one client.
    Peer(IpAddr),
}

/// Why a request was refused a turn: the bound it met.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Full {
    /// This client already has its maximum waiting.
    Client(usize),
    /// The service already has its maximum waiting, all clients together.
    All(usize),
}

impl std::fmt::Display for Full {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Full::Client(n) => write!(
                f,
                "this client already has its maximum of {n} pictures waiting to be drawn"
            ),
            Full::All(n) => write!(
                f,
                "the service already has its maximum of {n} pictures waiting to be drawn"
            ),
        }
    }
}

/// Clients whose last turn is remembered; older ones count as never served.
const REMEMBERED: usize = 1024;

/// The turns to render, one at a time.
pub(super) struct RenderQueue {
    /// Who waits and who was served when.
    state: Mutex<QueueState>,
    /// Requests waiting per client at most.
    per_client: usize,
    /// Requests waiting at most, all clients together.
    total: usize,
    /// Time from the end of one turn to the start of the next: the rate cap.
    interval: Duration,
}

struct QueueState {
    /// A turn is taken (rendering, or waiting for the rate cap).
    taken: bool,
    /// When the next turn may start rendering.
    next_start: Instant,
    /// Waiting requests, in order of arrival.
    waiting: Vec<Waiter>,
    /// The number of each client's last turn; turns are numbered from 1.
    served: HashMap<PictureClient, u64>,
    /// Turns given so far.
    turns: u64,
    /// The next waiter's ticket.
    next_ticket: u64,
}

/// A request waiting for its turn.
struct Waiter {
    /// Names it, so that a request given up on leaves the queue.
    ticket: u64,
    /// Whose it is.
    client: PictureClient,
    /// Told when the turn is its.
    go: oneshot::Sender<()>,
}

/// The turn to render; the next starts when it is dropped.
pub(super) struct Turn {
    /// The queue to hand the turn on in.
    queue: Arc<RenderQueue>,
    /// When rendering may start: the rate cap.
    start: Instant,
}

impl Turn {
    /// When rendering may start (the rate cap).
    pub(super) fn start(&self) -> Instant {
        self.start
    }
}

impl Drop for Turn {
    fn drop(&mut self) {
        let mut st = self.queue.state.lock().unwrap();
        st.next_start = Instant::now() + self.queue.interval;
        self.queue.hand_on(&mut st);
    }
}

/// A request in the queue; leaves it (or hands on a turn given to it) when
/// dropped before its turn was taken up, e.g. when its client went away.
struct Waiting {
    queue: Arc<RenderQueue>,
    ticket: u64,
    go: Option<oneshot::Receiver<()>>,
}

impl Drop for Waiting {
    fn drop(&mut self) {
        let Some(mut go) = self.go.take() else {
            return;
        };
        let mut st = self.queue.state.lock().unwrap();
        // Under the lock: a turn is handed on under it too, so it is either
        // here already or this request is still in the queue.
        if go.try_recv().is_ok() {
            self.queue.hand_on(&mut st);
        } else {
            st.waiting.retain(|w| w.ticket != self.ticket);
        }
    }
}

impl RenderQueue {
    /// A queue holding at most `per_client` waiting requests of one client
    /// and `total` in all, starting turns `interval` apart.
    pub(super) fn new(per_client: usize, total: usize, interval: Duration) -> Arc<Self> {
        Arc::new(RenderQueue {
            state: Mutex::new(QueueState {
                taken: false,
                next_start: Instant::now(),
                waiting: Vec::new(),
                served: HashMap::new(),
                turns: 0,
                next_ticket: 0,
            }),
            per_client: per_client.max(1),
            total: total.max(1),
            interval,
        })
    }

    /// Waits for `client`'s turn, or refuses at once when the queue is full.
    pub(super) async fn turn(self: &Arc<Self>, client: PictureClient) -> Result<Turn, Full> {
        let mut waiting = {
            let mut st = self.state.lock().unwrap();
            if !st.taken && st.waiting.is_empty() {
                st.taken = true;
                st.stamp(client);
                return Ok(self.taken(&st));
            }
            if st.waiting.len() >= self.total {
                return Err(Full::All(self.total));
            }
            let mine = st.waiting.iter().filter(|w| w.client == client).count();
            if mine >= self.per_client {
                return Err(Full::Client(self.per_client));
            }
            let (go, rx) = oneshot::channel();
            let ticket = st.next_ticket;
            st.next_ticket += 1;
            st.waiting.push(Waiter { ticket, client, go });
            Waiting {
                queue: self.clone(),
                ticket,
                go: Some(rx),
            }
        };
        let given = waiting.go.as_mut().expect("set above").await;
        // Taken up: nothing to hand on when `waiting` is dropped.
        waiting.go = None;
        match given {
            Ok(()) => Ok(self.taken(&self.state.lock().unwrap())),
            // The sender is only dropped unsent when the queue itself goes.
            Err(_) => Err(Full::All(self.total)),
        }
    }

    fn taken(self: &Arc<Self>, st: &QueueState) -> Turn {
        Turn {
            queue: self.clone(),
            start: st.next_start,
        }
    }

    /// Gives the turn to the waiting request of the client served least
    /// recently (the earliest of its requests), or frees it.
    fn hand_on(&self, st: &mut QueueState) {
        loop {
            let next = st
                .waiting
                .iter()
                .enumerate()
                .min_by_key(|(_, w)| (st.served.get(&w.client).copied().unwrap_or(0), w.ticket))
                .map(|(i, _)| i);
            let Some(i) = next else {
                st.taken = false;
                return;
            };
            let w = st.waiting.remove(i);
            st.stamp(w.client);
            if w.go.send(()).is_ok() {
                return;
            }
        }
    }
}

impl QueueState {
    /// Notes a turn given to `client`.
    fn stamp(&mut self, client: PictureClient) {
        self.turns += 1;
        self.served.insert(client, self.turns);
        if self.served.len() > REMEMBERED {
            let oldest = self.turns.saturating_sub(REMEMBERED as u64 / 2);
            self.served.retain(|_, t| *t > oldest);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn conn(n: u64) -> PictureClient {
        PictureClient::Connection(n)
    }

    #[tokio::test]
    async fn the_client_served_least_recently_goes_first() {
        let q = RenderQueue::new(8, 16, Duration::ZERO);
        let first = q.turn(conn(1)).await.unwrap();
        // Client 1 asks four more times, then client 2 once.
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let mut tasks = Vec::new();
        for c in [1, 1, 1, 1, 2] {
            let (queue, tx) = (q.clone(), tx.clone());
            tasks.push(tokio::spawn(async move {
                let turn = queue.turn(conn(c)).await.unwrap();
                tx.send(c).unwrap();
                drop(turn);
            }));
            // In this order.
            while q.state.lock().unwrap().waiting.len() < tasks.len() {
                tokio::task::yield_now().await;
            }
        }
        drop(first);
        for t in tasks {
            t.await.unwrap();
        }
        let order: Vec<u64> = std::iter::from_fn(|| rx.try_recv().ok()).collect();
        assert_eq!(order, vec![2, 1, 1, 1, 1]);
    }

    #[tokio::test]
    async fn beyond_the_bounds_requests_are_refused_and_leaving_frees_a_place() {
        let q = RenderQueue::new(2, 3, Duration::ZERO);
        let first = q.turn(conn(1)).await.unwrap();
        let mut waiting: Vec<_> = [1, 1, 2]
            .into_iter()
            .map(|c| {
                let q = q.clone();
                tokio::spawn(async move { q.turn(conn(c)).await.map(drop) })
            })
            .collect();
        while q.state.lock().unwrap().waiting.len() < 3 {
            tokio::task::yield_now().await;
        }
        assert_eq!(q.turn(conn(3)).await.err(), Some(Full::All(3)));
        // A client that gives up leaves the queue.
        waiting.pop().unwrap().abort();
        while q.state.lock().unwrap().waiting.len() > 2 {
            tokio::task::yield_now().await;
        }
        assert_eq!(q.turn(conn(1)).await.err(), Some(Full::Client(2)));
        assert!(Full::Client(2).to_string().contains("maximum of 2"));
        drop(first);
        for t in waiting {
            t.await.unwrap().unwrap();
        }
        // All served: the next turn is at once.
        drop(q.turn(conn(4)).await.unwrap());
        assert!(!q.state.lock().unwrap().taken);
    }
}
