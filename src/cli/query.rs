//! `fibregrasp query`: asks a running service and prints its responses as JSON lines.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::time::Duration;

use anyhow::Context as _;
use fibregrasp::server::error::ErrorCode;

use super::{CliResult, Failure};

/// Arguments of `fibregrasp query`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The service's address.
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub addr: String,
    /// What to ask.
    #[arg(value_enum)]
    pub command: What,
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
    /// `snapshot`: emphasise this object (by id).
    #[arg(long, value_name = "ID")]
    pub highlight: Option<u32>,
    /// `snapshot`: emphasise this fibre (by track_id).
    #[arg(long, value_name = "TRACK_ID")]
    pub highlight_track: Option<u64>,
    /// The server's shared token (`[server] token`), if it has one.
    #[arg(long)]
    pub token: Option<String>,
}

/// The commands `query` can send.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum What {
    /// The latest result.
    Latest,
    /// Source state and counters.
    Status,
    /// Results as they come.
    Subscribe,
    /// The analysis parameters in use.
    Params,
    /// Change analysis parameters (needs `--params`).
    SetParams,
    /// A picture of the latest frame with its overlay (needs `--out`).
    Snapshot,
}

/// The failure of an error answer (already printed), with its code when
/// it is one this build knows.
fn answered_error(doc: &serde_json::Value) -> Failure {
    Failure::Answered(serde_json::from_value::<ErrorCode>(doc["error"]["code"].clone()).ok())
}

/// Runs the subcommand; an error answer is printed and exits 1, a request
/// that cannot be made exits 2.
pub fn run(args: Args) -> CliResult {
    let mut request = serde_json::Map::new();
    let name = match args.command {
        What::Latest => "latest",
        What::Status => "status",
        What::Subscribe => "subscribe",
        What::Params => "params",
        What::SetParams => "set_params",
        What::Snapshot => "snapshot",
    };
    request.insert("cmd".into(), name.into());
    if let Some(t) = &args.token {
        request.insert("token".into(), t.clone().into());
    }
    if args.graspable_only {
        request.insert("graspable_only".into(), true.into());
    }
    if let Some(n) = args.min_seq {
        request.insert("min_seq".into(), n.into());
    }
    if let What::SetParams = args.command {
        let text = args
            .params
            .as_deref()
            .ok_or_else(|| Failure::usage("set_params needs --params '{...}'"))?;
        let change: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Failure::usage(format!("--params is not a JSON object: {e}")))?;
        request.insert("params".into(), change);
    }
    if let What::Snapshot = args.command {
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
    let stream = TcpStream::connect(&args.addr)
        .with_context(|| format!("cannot connect to {}", args.addr))?;
    stream.set_nodelay(true).ok();
    let mut writer = stream.try_clone()?;
    writeln!(writer, "{}", serde_json::Value::Object(request))?;
    let subscribing = matches!(args.command, What::Subscribe);
    if !subscribing {
        stream.set_read_timeout(Some(Duration::from_secs(60)))?;
    }
    let mut reader = BufReader::new(stream);
    let stdout = std::io::stdout();
    let mut results = 0u64;
    let mut line = String::new();
    loop {
        line.clear();
        if reader.read_line(&mut line)? == 0 {
            if !subscribing {
                return Err(
                    anyhow::anyhow!("the service closed the connection without answering").into(),
                );
            }
            return Ok(());
        }
        let mut doc: serde_json::Value =
            serde_json::from_str(&line).context("the service sent a line that is not JSON")?;
        if let (What::Snapshot, Some(path)) = (args.command, &args.out) {
            return write_snapshot(&mut doc, path);
        }
        let mut out = stdout.lock();
        out.write_all(line.as_bytes())?;
        out.flush()?;
        if doc["ok"] != serde_json::Value::Bool(true) {
            return Err(answered_error(&doc));
        }
        if !subscribing {
            return Ok(());
        }
        if doc.get("frame").is_some() {
            results += 1;
            if args.count.is_some_and(|n| results >= n) {
                return Ok(());
            }
        }
        if doc.get("event").is_some_and(|e| e == "shutdown") {
            return Ok(());
        }
    }
}

/// Writes the picture of a `snapshot` response to `path` and prints the rest
/// of the response (with `"out"`); an error answer is printed and fails.
fn write_snapshot(doc: &mut serde_json::Value, path: &std::path::Path) -> CliResult {
    use base64::Engine as _;
    if doc["ok"] != serde_json::Value::Bool(true) {
        println!("{doc}");
        return Err(answered_error(doc));
    }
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
    println!("{doc}");
    Ok(())
}
