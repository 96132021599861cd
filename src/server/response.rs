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

use schemars::JsonSchema;
use serde::Serialize;

use super::answer::Always;
use super::requests::RequestCounts;
use crate::contract::{AnalysisResult, Status};
use crate::hub::{FrameInfo, Freshness, Hub, Published, ServiceStatus};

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

/// The document: the result's fields and `frame`, and while a grasp
/// attempt is open `attempt_open` with its targets.
#[derive(Serialize, JsonSchema)]
pub struct ResultDocument<'a> {
    /// The analysis, as the result contract fixes it.
    #[serde(flatten)]
    pub result: &'a AnalysisResult,
    /// Where the result came from: frame number, capture and publish times.
    pub frame: &'a FrameInfo,
    /// Present (and `true`) while a grasp attempt is open: the bench is
    /// working, so the scene is about to change.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub attempt_open: bool,
    /// The open attempts' targets (`track_id`), with `attempt_open`.
    #[serde(default, skip_serializing_if = "<[u64]>::is_empty")]
    pub attempt_track_ids: &'a [u64],
}

/// What a result line adds after the document, worked out per request.
#[derive(Serialize, JsonSchema)]
pub struct ResultTail<'a> {
    /// The frame's age now (ms, to 0.1), whether it is fresh, the
    /// source's state.
    #[serde(flatten)]
    pub freshness: Freshness,
    /// The configuration's `[source] kind` (`sim`, `replay`, `gige`): a
    /// client can refuse simulated or replayed frames.
    pub source_kind: &'a str,
}

/// A result line of `latest` (and, with [`Skipped`], of `subscribe`), as
/// [`Responses::render_parts`] writes it in pieces: `ok`, the
/// [`ResultDocument`], the [`ResultTail`]. The type the schema of the line
/// is derived from.
#[derive(Serialize, JsonSchema)]
pub struct ResultAnswer<'a> {
    /// Always `true`.
    pub ok: Always<true>,
    /// The result and its frame.
    #[serde(flatten)]
    pub document: ResultDocument<'a>,
    /// Its freshness and source.
    #[serde(flatten)]
    pub tail: ResultTail<'a>,
}

/// What a subscription's result line adds to a [`ResultAnswer`].
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct Skipped {
    /// Results this subscriber missed since its previous line, because it
    /// read too slowly.
    pub skipped: u64,
    /// Results it missed since it subscribed.
    pub skipped_total: u64,
}

/// `v`'s fields as JSON, without the braces: for lines spliced from pieces.
pub fn fields_of<T: Serialize>(v: &T) -> String {
    let mut s = serde_json::to_string(v).expect("results serialise");
    // An object: drop `{` and `}`.
    s.pop();
    s.remove(0);
    s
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

    /// [`status_document`](Responses::status_document) as JSON, for the
    /// page, which adds its own figures.
    pub fn status(&self) -> serde_json::Value {
        serde_json::to_value(self.status_document()).unwrap_or_default()
    }
}

/// The `status` document without `ok`: the hub's state and the server's
/// clients.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StatusDocument {
    /// The source, the frames, the timings, the attempts.
    #[serde(flatten)]
    pub service: ServiceStatus,
    /// The server's clients.
    pub clients: ClientsStatus,
}

/// The server's clients in `status` (see [`ClientCounts`]).
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ClientsStatus {
    /// Connections open now.
    pub connected: usize,
    /// Of those, subscribed.
    pub subscribers: usize,
    /// Connections refused because every place was busy with a request.
    pub refused: u64,
    /// Connections closed to make room for a newcomer.
    pub evicted: u64,
    /// Subscriptions closed for lagging.
    pub lagging: u64,
    /// Results subscribers missed because they read too slowly.
    pub subscriber_skipped: u64,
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
