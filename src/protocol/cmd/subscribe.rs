//! `subscribe`: one result per line as frames are analysed, until the client
//! closes or the server stops.
//!
//! First `{"ok":true,"subscribed":true,"queue":N}`, then result lines, each
//! with `"skipped"`: results this subscriber missed since its previous line
//! because it read too slowly. A slow subscriber only ever loses its own
//! results; the pipeline and other clients do not wait for it. The last
//! line, when the server stops, is `{"ok":true,"event":"shutdown",..}`.
//!
//! A result is handed to the socket only once everything written before it
//! has been acknowledged by the client's system (`TIOCOUTQ` is zero), and
//! its `age_ms` and `fresh` are worked out at that moment: no result waits
//! in the server's buffers while it ages. Until then only the newest result
//! is kept, the others skipped. A subscription that cannot take a result
//! for `server.subscriber_lag_ms` is told `lagging` and closed. What the
//! server cannot reach is what the client's own system has received and
//! the client has not yet read (at most its receive buffer): a client
//! should compare `captured_unix_ms` with its own clock.
//!
//! Further requests on the connection are answered `subscribed`: it is
//! one-way from then on.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::protocol::answer::Always;
use crate::protocol::event::ShutdownEvent;
use crate::protocol::result_line::{ResultAnswer, Skipped};

/// The request's options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Subscribe {
    /// Only the graspable objects.
    #[serde(default)]
    pub graspable_only: bool,
}

/// The subscription's first line.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct Subscribed {
    /// Always `true`.
    pub ok: Always<true>,
    /// Always `true`: result lines follow.
    pub subscribed: Always<true>,
    /// Results the server queues for this subscriber before it skips.
    pub queue: usize,
}

/// A subscription's result line: a `latest` line with what was skipped.
#[derive(Serialize, JsonSchema)]
pub struct SubscriptionResult<'a> {
    /// The result, as `latest` answers it.
    #[serde(flatten)]
    pub result: ResultAnswer<'a>,
    /// What this subscriber missed.
    #[serde(flatten)]
    pub skipped: Skipped,
}

/// Any line of a subscription but an error: the first, a result, or the
/// last when the service stops. (Errors — `lagging`, `evicted`,
/// `subscribed` — are error lines.)
#[derive(Serialize, JsonSchema)]
#[serde(untagged)]
pub enum SubscriptionLine<'a> {
    /// The first line.
    Subscribed(Subscribed),
    /// A result.
    Result(SubscriptionResult<'a>),
    /// The service stops.
    Shutdown(ShutdownEvent),
}
