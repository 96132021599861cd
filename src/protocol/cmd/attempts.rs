//! `attempts`: the open grasp attempts and the recent finished ones.
//!
//! `{"cmd":"attempts"}` (option `"limit": N`, default 20, at most the 200
//! kept) answers `{"ok":true,"open":[{"attempt":..,"track_id":..,
//! "begin_seq":..,"open_s":..,"ending":..}],"recent":[<finished>, newest
//! first],"counts":{..}}`; `counts` is `status`'s `attempts`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::attempt_book::AttemptsList;
use crate::protocol::answer::Always;

/// What `attempts` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct AttemptsAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The open attempts, the recent finished ones, the counts.
    #[serde(flatten)]
    pub list: AttemptsList,
}

/// The request's options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AttemptsRequest {
    /// How many finished attempts to list.
    #[serde(default)]
    pub limit: Option<usize>,
}
