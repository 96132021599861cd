//! `track`: where is fibre N now?
//!
//! `{"cmd":"track","id":7}` answers with the track's state as of the last
//! frame tracked (`seq`): `"active"` with how often it was seen, how long its
//! status has been steady and the object as seen in that frame; `"lost"` with
//! the frames since it was last seen, where it should be now and what was last
//! seen; or `"retired"` (given up; the id is never reused). An id the tracker
//! never gave out is the error `unknown_track`.

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::options::unknown_option;
use crate::protocol::answer::Always;
use crate::protocol::error::CmdError;
use crate::track::TrackState;

/// The request's options (read by [`Track::from_options`]; the schema is
/// derived from this type).
#[derive(Debug, Clone, PartialEq, Eq, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct Track {
    /// The `track_id` asked for.
    pub id: u64,
}

/// What `track` answers for a track that was started.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct TrackAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The `track_id` asked for.
    pub id: u64,
    /// The last frame tracked: the state is as of it.
    pub seq: Option<u64>,
    /// `active`, `lost` or `retired`, with what is known.
    pub track: TrackState,
}

impl Track {
    /// Reads the options (the request without `cmd`); an error names the
    /// option that is wrong or missing.
    pub fn from_options(options: Map<String, Value>) -> Result<Track, CmdError> {
        let mut id = None;
        for (key, v) in options {
            match key.as_str() {
                "id" => {
                    id = Some(serde_json::from_value::<u64>(v).map_err(|e| {
                        CmdError::bad_request(format!(
                            "track: `id` must be a track_id (a positive integer): {e}"
                        ))
                    })?)
                }
                other => return Err(unknown_option("track", other, &["id"])),
            }
        }
        match id {
            Some(id) => Ok(Track { id }),
            None => Err(CmdError::bad_request(
                "track: missing `id`, e.g. {\"cmd\":\"track\",\"id\":7}",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> Result<Track, CmdError> {
        Track::from_options(serde_json::from_str(json).unwrap())
    }

    #[test]
    fn the_id_is_required_and_named_when_wrong() {
        assert_eq!(parse(r#"{"id":7}"#), Ok(Track { id: 7 }));
        for (json, named) in [
            (r#"{}"#, "missing `id`"),
            (r#"{"id":"7"}"#, "`id`"),
            (r#"{"id":-1}"#, "`id`"),
            (r#"{"id":1.5}"#, "`id`"),
            (r#"{"id":7,"frame":2}"#, "`frame`"),
        ] {
            let e = parse(json).unwrap_err();
            assert_eq!(e.code, "bad_request", "{json}");
            assert!(e.message.contains(named), "{json}: {e}");
        }
    }
}
