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

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::options::{option, unknown_option};
use crate::protocol::answer::Always;
use crate::protocol::error::CmdError;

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
}
