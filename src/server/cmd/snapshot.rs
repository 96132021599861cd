//! `snapshot`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::snapshot`]).

use base64::Engine as _;

use super::context::Context;
use crate::pictures::{PictureClient, PictureError, PictureRequest};
use crate::protocol::answer::Always;
use crate::protocol::cmd::snapshot::{PictureFormat, Snapshot, SnapshotAnswer};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;

impl Snapshot {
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
