//! The server's wire format for results and status: what `latest`,
//! `subscribe`, `status` and the web page's `/latest.json` and
//! `/status.json` send.
//!
//! A result line is `{"ok":true, <the result document>, "frame":{..},
//! "age_ms":.., "fresh":.., "source_state":"..", "source_kind":".."
//! <extra>}`. The document is serialised once per frame (by its first
//! reader) and shared by every client: only the few bytes that change per
//! request (`age_ms`, `fresh`, ...) are formatted, and the connection writes the pieces with one
//! vectored write instead of copying a 70 kB document for every `latest`.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::SystemTime;

use super::requests::RequestCounts;
use crate::contract::Status;
use crate::hub::{Freshness, Hub, Published};
use crate::protocol::result_line::{fields_of, ResultDocument, ResultTail};
use crate::protocol::status::{ClientsStatus, StatusDocument};

/// Frames whose serialised documents are kept: the newest few, for
/// subscribers a frame or two behind.
const BODIES_KEPT: usize = 4;

/// Clients of the server, counted here so that `status` can report them.
#[derive(Debug, Default)]
pub struct ClientCounts {
    /// Connections open now.
    pub connected: AtomicUsize,
    /// Of those, subscribed.
    pub subscribers: AtomicUsize,
    /// Connections refused because `max_clients` were connected, every one
    /// in the middle of a request (none could be evicted).
    pub refused: AtomicU64,
    /// Connections closed to make room for a newcomer (`evicted`).
    pub evicted: AtomicU64,
    /// Subscriptions closed because they could not take results for
    /// `server.subscriber_lag_ms` (`lagging`).
    pub lagging: AtomicU64,
    /// Results subscribers missed because they read too slowly, all together.
    pub skipped: AtomicU64,
    /// Requests by command and answer code (shared with each connection,
    /// which counts its requests as it answers them).
    pub requests: Arc<RequestCounts>,
}

/// One frame's document serialised for the wire, without the enclosing
/// braces: every response splices `ok`, `age_ms` and `fresh` around it.
#[derive(Debug)]
struct Bodies {
    /// All objects.
    all: String,
    /// Only the graspable objects (`"graspable_only": true`).
    graspable: String,
}

impl Bodies {
    fn of(p: &Published) -> Bodies {
        let result = &*p.result;
        let all = fields_of(&ResultDocument {
            result,
            frame: &p.frame,
            attempt_open: !p.attempt_targets.is_empty(),
            attempt_track_ids: &p.attempt_targets,
        });
        let graspable = if result.objects.iter().all(|o| o.status == Status::Graspable) {
            all.clone()
        } else {
            let mut only = result.clone();
            only.objects.retain(|o| o.status == Status::Graspable);
            fields_of(&ResultDocument {
                result: &only,
                frame: &p.frame,
                attempt_open: !p.attempt_targets.is_empty(),
                attempt_track_ids: &p.attempt_targets,
            })
        };
        Bodies { all, graspable }
    }
}

/// A frame's serialised documents, made once by its first reader while the
/// others wait.
type BodySlot = Arc<OnceLock<Arc<Bodies>>>;

/// One response line for a result, in the pieces
/// [`Responses::render_parts`] makes.
#[derive(Debug)]
pub struct RenderedLine {
    /// The frame's document, serialised once and shared.
    bodies: Arc<Bodies>,
    /// Which of the two documents.
    graspable_only: bool,
    /// `age_ms`, `fresh`, `source_state`, `source_kind`, the extra fields, `}`
    /// and the newline.
    tail: String,
}

impl RenderedLine {
    /// The line's opening, the same for every result.
    const HEAD: &'static str = "{\"ok\":true,";

    /// The pieces in order; together one line, newline included.
    pub fn parts(&self) -> [&str; 3] {
        let body = if self.graspable_only {
            &self.bodies.graspable
        } else {
            &self.bodies.all
        };
        [Self::HEAD, body, &self.tail]
    }

    /// The line's length in bytes, newline included.
    pub fn len(&self) -> usize {
        self.parts().iter().map(|p| p.len()).sum()
    }

    /// Never true: a line has at least its braces.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The answers made from the hub's state: shared by the TCP server and the
/// web page, so both say the same in the same bytes.
pub struct Responses {
    /// Results, status, parameters.
    hub: Arc<Hub>,
    /// The server's clients, for `status`.
    clients: Arc<ClientCounts>,
    /// The newest frames' serialised documents, newest last: each made once,
    /// by the first reader of its frame, while the others wait for it.
    bodies: Mutex<VecDeque<(Arc<Published>, BodySlot)>>,
}

impl Responses {
    /// Answers from `hub`, counting `clients`.
    pub fn new(hub: Arc<Hub>, clients: Arc<ClientCounts>) -> Responses {
        Responses {
            hub,
            clients,
            bodies: Mutex::new(VecDeque::with_capacity(BODIES_KEPT + 1)),
        }
    }

    /// The hub the answers come from.
    pub fn hub(&self) -> &Arc<Hub> {
        &self.hub
    }

    /// The server's client counters.
    pub fn clients(&self) -> &Arc<ClientCounts> {
        &self.clients
    }

    /// `p`'s serialised documents, made now if no reader made them yet.
    fn bodies(&self, p: &Arc<Published>) -> Arc<Bodies> {
        let slot = {
            let mut kept = self.bodies.lock().unwrap();
            match kept.iter().find(|(q, _)| Arc::ptr_eq(q, p)) {
                Some((_, slot)) => slot.clone(),
                None => {
                    let slot = Arc::new(OnceLock::new());
                    kept.push_back((p.clone(), slot.clone()));
                    if kept.len() > BODIES_KEPT {
                        kept.pop_front();
                    }
                    slot
                }
            }
        };
        // Serialised outside the list's lock: readers of other frames never wait.
        slot.get_or_init(|| Arc::new(Bodies::of(p))).clone()
    }

    /// A response line for `p`: `{"ok":true, <result>, "frame":..., "age_ms":..,
    /// "fresh":.., "source_state":.., "source_kind":.. <extra>}`, without the
    /// newline. `extra` is
    /// spliced in as further fields (e.g. `"skipped":3`), without a leading comma.
    pub fn render(&self, p: &Arc<Published>, graspable_only: bool, extra: &str) -> String {
        let r = self.render_parts(p, graspable_only, extra);
        let mut line = String::with_capacity(r.len());
        for part in r.parts() {
            line.push_str(part);
        }
        line.pop(); // the newline
        line
    }

    /// The response line for `p` as [`render`](Responses::render) makes
    /// it, newline included, in pieces that share the document serialised
    /// once per frame.
    pub fn render_parts(
        &self,
        p: &Arc<Published>,
        graspable_only: bool,
        extra: &str,
    ) -> RenderedLine {
        let f = self.hub.freshness(p, SystemTime::now());
        let fields = fields_of(&ResultTail {
            freshness: Freshness {
                age_ms: (f.age_ms * 10.0).round() / 10.0,
                ..f
            },
            source_kind: self.hub.source_kind(),
        });
        let mut tail = String::with_capacity(fields.len() + extra.len() + 4);
        tail.push(',');
        tail.push_str(&fields);
        if !extra.is_empty() {
            tail.push(',');
            tail.push_str(extra);
        }
        tail.push_str("}\n");
        RenderedLine {
            bodies: self.bodies(p),
            graspable_only,
            tail,
        }
    }

    /// The `status` document (without `ok`): the hub's state and the
    /// server's clients.
    pub fn status_document(&self) -> StatusDocument {
        let c = &self.clients;
        StatusDocument {
            service: self.hub.service_status(),
            clients: ClientsStatus {
                connected: c.connected.load(Ordering::Relaxed),
                subscribers: c.subscribers.load(Ordering::Relaxed),
                refused: c.refused.load(Ordering::Relaxed),
                evicted: c.evicted.load(Ordering::Relaxed),
                lagging: c.lagging.load(Ordering::Relaxed),
                subscriber_skipped: c.skipped.load(Ordering::Relaxed),
            },
        }
    }

    /// [`status_document`](Responses::status_document) as JSON, for readers
    /// that pick fields.
    pub fn status(&self) -> serde_json::Value {
        serde_json::to_value(self.status_document()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hub::fixtures::{self, hub};

    fn published(seq: u64) -> Arc<Published> {
        Arc::new(fixtures::published(seq, 40, 30))
    }

    #[test]
    fn a_line_is_the_document_with_its_freshness_and_is_serialised_once() {
        let r = Responses::new(hub(), Arc::default());
        let p = published(5);
        let line = r.render(&p, false, "\"skipped\":0");
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["ok"], true);
        assert_eq!(v["frame"]["seq"], 5);
        assert_eq!(v["schema"], crate::contract::SCHEMA);
        // Not running yet, and captured in 1970: not fresh.
        assert_eq!(
            (v["fresh"].as_bool(), v["source_state"].as_str()),
            (Some(false), Some("starting"))
        );
        assert_eq!(v["skipped"], 0);
        assert_eq!(v["source_kind"], "test");
        let a = r.render_parts(&p, false, "");
        let b = r.render_parts(&p, true, "");
        assert!(
            Arc::ptr_eq(&a.bodies, &b.bodies),
            "one serialisation per frame"
        );
        assert_eq!(a.parts().concat().len(), a.len());
        assert!(a.parts().concat().ends_with("}\n"));
    }

    #[test]
    fn status_carries_the_clients() {
        let clients = Arc::new(ClientCounts::default());
        clients.connected.store(3, Ordering::Relaxed);
        let r = Responses::new(hub(), clients);
        let s = r.status();
        assert_eq!(s["clients"]["connected"], 3);
        assert_eq!(s["source"]["kind"], "test");
    }
}
