//! `snapshot`: a picture of the latest analysed frame, as PNG in the JSON.
//!
//! `{"cmd":"snapshot"}` answers with the overlay (ring, fibres coloured by
//! status, grasp points and axis, ids, legend) of the newest frame:
//! `{"ok":true,"seq":..,"captured_unix_ms":..,"width":..,"height":..,
//! "format":"png","png_base64":".."}`. Options: `"scale": 0.5` (size
//! relative to the frame, 1/64..=4), `"raw": true` (the frame without the
//! drawing), `"crop": [x, y, w, h]` (a region, in frame pixels) and
//! `"highlight": ID` (emphasise one object and draw the evidence of its
//! reason; `"highlight_track": N` by its `track_id`, the same fibre in every
//! frame; an id the frame does not have is `bad_request`, naming the ids it
//! has). A picture holds at most as many
//! pixels as the frame (`bad_request` beyond, naming the limit). Pictures
//! come from the shared, rate-capped [`Pictures`](crate::pictures::Pictures):
//! asking costs the analysis nothing; the connection is one client of its
//! fair queue, and `busy` is the answer when too many pictures wait already.

use base64::Engine as _;
use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::context::{option, unknown_option, Context};
use crate::pictures::{PictureClient, PictureError, PictureRequest};
use crate::server::answer::Always;
use crate::server::connection::Connection;
use crate::server::error::{CmdError, ErrorCode};

/// The request's options (read by [`Snapshot::from_options`], which names
/// a bad one; the schema is derived from this type).
#[derive(Debug, Default, JsonSchema)]
#[schemars(deny_unknown_fields, default)]
pub struct Snapshot {
    /// Size relative to the frame.
    pub scale: Option<f64>,
    /// The frame without the overlay.
    pub raw: bool,
    /// `[x, y, w, h]` in frame pixels.
    pub crop: Option<[u32; 4]>,
    /// The object to emphasise, by `id`.
    pub highlight: Option<u32>,
    /// The object to emphasise, by `track_id`.
    pub highlight_track: Option<u64>,
}

/// What `snapshot` answers: the picture and the options it was made with.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SnapshotAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The frame's number.
    pub seq: u64,
    /// When the frame was captured (ms since the Unix epoch).
    pub captured_unix_ms: f64,
    /// The picture's width (px).
    pub width: u32,
    /// The picture's height (px).
    pub height: u32,
    /// Its size relative to the frame.
    pub scale: f64,
    /// Whether it is the frame without the drawing.
    pub raw: bool,
    /// The region `[x, y, w, h]` (frame px), when one was asked for.
    pub crop: Option<[u32; 4]>,
    /// The object emphasised, by `id`.
    pub highlight: Option<u32>,
    /// The object emphasised, by `track_id`.
    pub highlight_track: Option<u64>,
    /// Always `png`.
    pub format: PictureFormat,
    /// The PNG file, in standard base64.
    pub png_base64: String,
}

/// The pictures' file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PictureFormat {
    /// PNG.
    Png,
}

/// The options, for messages.
const OPTIONS: &[&str] = &["scale", "raw", "crop", "highlight", "highlight_track"];

impl Snapshot {
    /// Reads the options (the request without `cmd`); an error names the
    /// option that is wrong.
    pub fn from_options(options: Map<String, Value>) -> Result<Snapshot, CmdError> {
        let mut s = Snapshot::default();
        for (key, v) in options {
            match key.as_str() {
                "scale" => s.scale = option("snapshot", &key, v)?,
                "raw" => s.raw = option("snapshot", &key, v)?,
                "crop" => s.crop = option("snapshot", &key, v)?,
                "highlight" => s.highlight = option("snapshot", &key, v)?,
                "highlight_track" => s.highlight_track = option("snapshot", &key, v)?,
                other => return Err(unknown_option("snapshot", other, OPTIONS)),
            }
        }
        Ok(s)
    }

    /// The picture's options.
    pub fn request(&self) -> PictureRequest {
        PictureRequest {
            scale: self.scale,
            raw: self.raw,
            crop: self.crop,
            highlight: self.highlight,
            highlight_track: self.highlight_track,
        }
    }

    /// Answers with the picture, or `bad_request` naming the option, or
    /// `no_result`, or `busy`.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let request = self.request();
        let client = connection_client();
        let mut outcome = ctx.pictures.latest(client, &request).await;
        if matches!(outcome, Err(PictureError::NoFrame)) {
            // Like `latest`: a service just started gets a moment for its first frame.
            if ctx
                .hub
                .wait_newer(None, ctx.settings.latest_wait_timeout)
                .await
                .is_some()
            {
                outcome = ctx.pictures.latest(client, &request).await;
            }
        }
        let line = match outcome {
            Ok(p) => serde_json::to_string(&SnapshotAnswer {
                ok: Always,
                seq: p.seq,
                captured_unix_ms: p.captured_unix_ms,
                width: p.width,
                height: p.height,
                scale: p.request.scale(),
                raw: p.request.raw,
                crop: p.request.crop,
                highlight: p.request.highlight,
                highlight_track: p.request.highlight_track,
                format: PictureFormat::Png,
                png_base64: base64::engine::general_purpose::STANDARD.encode(&p.png),
            })
            .unwrap_or_default(),
            Err(PictureError::NoFrame) => CmdError::new(
                ErrorCode::NoResult,
                format!(
                    "no frame analysed yet (waited {} ms)",
                    ctx.settings.latest_wait_timeout.as_millis()
                ),
            )
            .to_line(),
            Err(e @ PictureError::BadOption { .. }) => {
                CmdError::bad_request(format!("snapshot: {e}")).to_line()
            }
            Err(e @ PictureError::Busy(_)) => {
                CmdError::new(ErrorCode::Busy, format!("snapshot: {e}")).to_line()
            }
            Err(e @ PictureError::Render(_)) => {
                CmdError::new(ErrorCode::Internal, e.to_string()).to_line()
            }
        };
        conn.write_line(&line).await
    }
}

/// This connection as a client of the pictures' queue. The server serves
/// each connection in a task of its own, one request at a time, so the
/// task's id names the connection for as long as it is open.
fn connection_client() -> PictureClient {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    tokio::task::try_id().hash(&mut h);
    PictureClient::Connection(h.finish())
}

#[cfg(test)]
mod tests {
    use super::super::Command;

    #[test]
    fn options_parse_and_bad_ones_are_named() {
        match Command::parse(r#"{"cmd":"snapshot","scale":0.5,"crop":[1,2,3,4],"raw":true}"#) {
            Ok(Command::Snapshot(s)) => {
                assert_eq!(
                    (s.scale, s.crop, s.raw),
                    (Some(0.5), Some([1, 2, 3, 4]), true)
                )
            }
            other => panic!("{other:?}"),
        }
        for (line, key) in [
            (r#"{"cmd":"snapshot","crop":[1,2,3]}"#, "`crop`"),
            (r#"{"cmd":"snapshot","crop":[-1,2,3,4]}"#, "`crop`"),
            (r#"{"cmd":"snapshot","scale":"big"}"#, "`scale`"),
            (r#"{"cmd":"snapshot","raw":1}"#, "`raw`"),
            (r#"{"cmd":"snapshot","zoom":2}"#, "`zoom`"),
        ] {
            let e = Command::parse(line).unwrap_err();
            assert_eq!(e.code, "bad_request");
            assert!(e.message.contains(key), "{line}: {e}");
        }
    }
}
