//! `fibregrasp query`: asks a running service and prints its responses as
//! JSON lines (or indented with `--pretty`, or a line of summary per result
//! with `--summary`). It sends every command of the protocol (the one list,
//! [`CommandName`], shared with the server), by the protocol's names
//! (`set_params`, `stage_move`) or the command line's (`set-params`,
//! `stage-move`).

use std::io::Write;
use std::time::Duration;

use anyhow::Context as _;
use fibregrasp::protocol::client::{self, Answer, Client};
use fibregrasp::protocol::command::CommandName;

use super::{CliResult, Failure};

/// Arguments of `fibregrasp query`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The service's address (or from `FIBREGRASP_ADDR`).
    #[arg(long, env = client::ADDR_ENV, default_value = client::DEFAULT_ADDR)]
    pub addr: String,
    /// What to ask: any command of the protocol.
    #[arg(value_parser = command_parser())]
    pub command: CommandName,
    /// `attempt-begin`, `attempt-end`: the target fibre's `track_id`.
    #[arg(value_name = "TRACK_ID")]
    pub track_id: Option<u64>,
    /// `latest`, `subscribe`: only the graspable objects.
    #[arg(long)]
    pub graspable_only: bool,
    /// `latest`: wait for a frame newer than this one.
    #[arg(long)]
    pub min_seq: Option<u64>,
    /// `subscribe`: stop after this many results (default: until interrupted).
    #[arg(long)]
    pub count: Option<u64>,
    /// `set_params`: the change, as a JSON object, e.g. '{"threshold":70}'.
    #[arg(long)]
    pub params: Option<String>,
    /// `snapshot`: write the PNG here (the response, less the picture, is printed).
    #[arg(long, value_name = "FILE.png")]
    pub out: Option<std::path::PathBuf>,
    /// `snapshot`: size relative to the frame, e.g. 0.5.
    #[arg(long)]
    pub scale: Option<f64>,
    /// `snapshot`: the frame without the overlay.
    #[arg(long)]
    pub raw: bool,
    /// `snapshot`: only this region of the frame, `x,y,w,h` in frame pixels.
    #[arg(long, value_name = "X,Y,W,H", value_delimiter = ',')]
    pub crop: Option<Vec<u32>>,
    /// `snapshot`: emphasise this object (by id), with the evidence of its reason.
    #[arg(long, value_name = "ID")]
    pub highlight: Option<u32>,
    /// `snapshot`: emphasise this fibre (by track_id), with the evidence of its reason.
    #[arg(long, value_name = "TRACK_ID")]
    pub highlight_track: Option<u64>,
    /// `track`: the fibre's `track_id`.
    #[arg(long, value_name = "TRACK_ID")]
    pub id: Option<u64>,
    /// Further options of the request, as a JSON object merged into it, e.g.
    /// `stage_move --options '{"rotation_deg":30}'`.
    #[arg(long, value_name = "JSON")]
    pub options: Option<String>,
    /// Print each response as indented JSON.
    #[arg(long, conflicts_with = "summary")]
    pub pretty: bool,
    /// Print each result as one line of summary (sequence, age, source,
    /// objects by status, the graspable ones' grasp points) instead of its JSON.
    #[arg(long)]
    pub summary: bool,
    /// The server's shared token (`[server] token`), if it has one; better
    /// from `FIBREGRASP_TOKEN`, which `ps` does not show.
    #[arg(long, env = client::TOKEN_ENV, hide_env_values = true)]
    pub token: Option<String>,
}

/// The parser of the command: every command of the protocol's one list
/// ([`CommandName`]), by its wire name (`set_params`) or the command line's
/// spelling (`set-params`).
fn command_parser() -> impl clap::builder::TypedValueParser<Value = CommandName> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser as _};
    let values = CommandName::ALL.map(|c| {
        let wire = c.as_str();
        let value = PossibleValue::new(wire).help(c.about());
        if !wire.contains('_') {
            return value;
        }
        // Made once per run, for the few names with an underscore.
        let dashed: &'static str = Box::leak(wire.replace('_', "-").into_boxed_str());
        value.alias(dashed)
    });
    PossibleValuesParser::new(values).map(|name| {
        CommandName::from_name(&name.replace('-', "_")).expect("one of the listed names")
    })
}

/// The failure of an error answer (already printed), with its code when
/// it is one this build knows.
fn answered_error(answer: &Answer) -> Failure {
    Failure::Answered(answer.refusal().and_then(|r| r.known_code()))
}

/// Runs the subcommand; an error answer is printed and exits 1, a request
/// that cannot be made exits 2.
pub fn run(args: Args) -> CliResult {
    let mut request = serde_json::Map::new();
    request.insert("cmd".into(), args.command.as_str().into());
    let name = args.command.as_str();
    if args.graspable_only {
        request.insert("graspable_only".into(), true.into());
    }
    if let Some(n) = args.min_seq {
        request.insert("min_seq".into(), n.into());
    }
    if let CommandName::SetParams = args.command {
        let text = args
            .params
            .as_deref()
            .ok_or_else(|| Failure::usage("set_params needs --params '{...}'"))?;
        let change: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Failure::usage(format!("--params is not a JSON object: {e}")))?;
        request.insert("params".into(), change);
    }
    if let CommandName::Track = args.command {
        let id = args
            .id
            .ok_or_else(|| Failure::usage("track needs --id TRACK_ID"))?;
        request.insert("id".into(), id.into());
    }
    if let CommandName::AttemptBegin | CommandName::AttemptEnd = args.command {
        let id = args.track_id.ok_or_else(|| {
            Failure::usage(format!(
                "{} needs the fibre's TRACK_ID, e.g. `query {} 7`",
                name,
                name.replace('_', "-")
            ))
        })?;
        request.insert("track_id".into(), id.into());
    } else if args.track_id.is_some() {
        return Err(Failure::usage(format!("{name} takes no TRACK_ID")));
    }
    if let CommandName::Snapshot = args.command {
        if args.out.is_none() {
            return Err(Failure::usage("snapshot needs --out FILE.png"));
        }
        if let Some(s) = args.scale {
            request.insert("scale".into(), s.into());
        }
        if args.raw {
            request.insert("raw".into(), true.into());
        }
        if let Some(c) = &args.crop {
            if c.len() != 4 {
                return Err(Failure::usage(format!(
                    "--crop needs four numbers x,y,w,h, got {}",
                    c.len()
                )));
            }
            request.insert("crop".into(), c.clone().into());
        }
        if let Some(id) = args.highlight {
            request.insert("highlight".into(), id.into());
        }
        if let Some(t) = args.highlight_track {
            request.insert("highlight_track".into(), t.into());
        }
    }
    if let Some(text) = &args.options {
        let more: serde_json::Map<String, serde_json::Value> = serde_json::from_str(text)
            .map_err(|e| Failure::usage(format!("--options is not a JSON object: {e}")))?;
        for (key, value) in more {
            if key == "cmd" {
                return Err(Failure::usage("--options cannot change `cmd`"));
            }
            request.insert(key, value);
        }
    }
    // The client adds the token, unless `--options` gave one.
    let mut client = Client::connect(&args.addr)?.with_token(args.token.clone());
    let subscribing = args.command == CommandName::Subscribe;
    if !subscribing {
        client.set_read_timeout(Some(Duration::from_secs(60)))?;
    }
    client.send(&serde_json::Value::Object(request))?;
    let stdout = std::io::stdout();
    let mut results = 0u64;
    loop {
        let Some(mut answer) = client.next_answer()? else {
            if !subscribing {
                return Err(
                    anyhow::anyhow!("the service closed the connection without answering").into(),
                );
            }
            return Ok(());
        };
        if let (CommandName::Snapshot, Some(path)) = (args.command, &args.out) {
            return write_snapshot(&mut answer, path);
        }
        let text = if args.pretty {
            format!("{}\n", serde_json::to_string_pretty(&answer.doc)?)
        } else if args.summary && answer.is_result() {
            format!("{}\n", summary(&answer.doc))
        } else {
            answer.line.clone()
        };
        if !print(&stdout, &text)? {
            // The reader went away (`| head`): nothing more to say.
            return Ok(());
        }
        if !answer.is_ok() {
            return Err(answered_error(&answer));
        }
        if !subscribing {
            return Ok(());
        }
        if answer.is_result() {
            results += 1;
            if args.count.is_some_and(|n| results >= n) {
                return Ok(());
            }
        }
        if answer.is_shutdown() {
            return Ok(());
        }
    }
}

/// Writes the picture of a `snapshot` response to `path` and prints the rest
/// of the response (with `"out"`); an error answer is printed and fails.
fn write_snapshot(answer: &mut Answer, path: &std::path::Path) -> CliResult {
    use base64::Engine as _;
    if !answer.is_ok() {
        print(&std::io::stdout(), &format!("{}\n", answer.doc))?;
        return Err(answered_error(answer));
    }
    let doc = &mut answer.doc;
    let b64 = doc
        .as_object_mut()
        .and_then(|o| o.remove("png_base64"))
        .context("the snapshot response has no png_base64")?;
    let png = base64::engine::general_purpose::STANDARD
        .decode(b64.as_str().unwrap_or_default())
        .context("the snapshot's png_base64 is not base64")?;
    std::fs::write(path, &png).with_context(|| format!("cannot write {}", path.display()))?;
    doc["out"] = path.display().to_string().into();
    doc["bytes"] = png.len().into();
    print(&std::io::stdout(), &format!("{doc}\n"))?;
    Ok(())
}

/// Writes `text` to standard output and flushes it: `Ok(false)` when the
/// reader has closed its end (`fibregrasp query latest | head -c 100`),
/// which ends the command quietly, as other tools on a pipe do.
fn print(stdout: &std::io::Stdout, text: &str) -> std::io::Result<bool> {
    let mut out = stdout.lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
        Err(e) => Err(e),
    }
}

/// One line for a result: its frame, age and source, its objects by status,
/// and each graspable object's label and grasp points.
///
/// ```text
/// seq 812  age 64 ms  fresh  gige  31 objects: 4 graspable, 20 too_short, 7 overlapping  T12 (1204,980)-(1290,1011)  ...
/// ```
pub fn summary(doc: &serde_json::Value) -> String {
    use std::fmt::Write as _;
    let objects = doc["objects"].as_array().map(Vec::as_slice).unwrap_or(&[]);
    let mut line = format!(
        "seq {}  age {:.0} ms  {}  {}  {} objects",
        doc["frame"]["seq"],
        doc["age_ms"].as_f64().unwrap_or(f64::NAN),
        if doc["fresh"] == true {
            "fresh"
        } else {
            "STALE"
        },
        doc["source_kind"].as_str().unwrap_or("?"),
        objects.len()
    );
    let mut by_status: Vec<(String, usize)> = Vec::new();
    for o in objects {
        let status = o["status"].as_str().unwrap_or("?").to_string();
        match by_status.iter_mut().find(|(s, _)| *s == status) {
            Some((_, n)) => *n += 1,
            None => by_status.push((status, 1)),
        }
    }
    by_status.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    let counts: Vec<String> = by_status.iter().map(|(s, n)| format!("{n} {s}")).collect();
    if !counts.is_empty() {
        let _ = write!(line, ": {}", counts.join(", "));
    }
    for o in objects.iter().filter(|o| o["status"] == "graspable") {
        let label = match o["track_id"].as_u64() {
            Some(t) => format!("T{t}"),
            None => o["id"].to_string(),
        };
        let point = |p: &serde_json::Value| {
            format!(
                "({:.0},{:.0})",
                p[0].as_f64().unwrap_or(f64::NAN),
                p[1].as_f64().unwrap_or(f64::NAN)
            )
        };
        let pts = &o["grasp"]["points_px"];
        let _ = write!(line, "  {label} {}-{}", point(&pts[0]), point(&pts[1]));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_names_the_frame_the_source_and_the_graspable_fibres() {
        let doc = serde_json::json!({
            "ok": true, "frame": {"seq": 812}, "age_ms": 64.2, "fresh": true,
            "source_kind": "gige",
            "objects": [
                {"id": 1, "status": "too_short"},
                {"id": 2, "track_id": 12, "status": "graspable",
                 "grasp": {"points_px": [[1204.4, 980.0], [1290.0, 1011.2]]}},
                {"id": 3, "status": "too_short"},
            ]
        });
        assert_eq!(
            summary(&doc),
            "seq 812  age 64 ms  fresh  gige  3 objects: 2 too_short, 1 graspable  \
             T12 (1204,980)-(1290,1011)"
        );
        let stale = serde_json::json!({"frame": {"seq": 3}, "age_ms": 9000.0, "fresh": false,
            "source_kind": "sim", "objects": []});
        assert_eq!(summary(&stale), "seq 3  age 9000 ms  STALE  sim  0 objects");
    }
}
