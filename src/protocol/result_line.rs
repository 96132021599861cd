//! The result line: what `latest` answers and a subscription sends per
//! frame — `{"ok":true, <the result document>, "frame":{..}, "age_ms":..,
//! "fresh":.., "source_state":"..", "source_kind":".." <extra>}` — typed in
//! its parts, which the server serialises apart (the document once per
//! frame, the tail per request) and splices.

use schemars::JsonSchema;
use serde::Serialize;

use super::answer::Always;
use crate::contract::AnalysisResult;
use crate::hub::published::FrameInfo;
use crate::hub::Freshness;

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
/// the server's `Responses::render_parts` writes it in pieces: `ok`, the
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
