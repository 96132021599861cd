//! `fibregrasp query`: asks a running service and prints its responses as JSON lines.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::time::Duration;

use anyhow::Context as _;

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
}

/// Runs the subcommand; returns the exit code (1 if the service answered with an error).
pub fn run(args: Args) -> anyhow::Result<i32> {
    let mut request = serde_json::Map::new();
    let name = match args.command {
        What::Latest => "latest",
        What::Status => "status",
        What::Subscribe => "subscribe",
        What::Params => "params",
        What::SetParams => "set_params",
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
            .context("set_params needs --params '{...}'")?;
        let change: serde_json::Value =
            serde_json::from_str(text).context("--params is not a JSON object")?;
        request.insert("params".into(), change);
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
            anyhow::ensure!(
                subscribing,
                "the service closed the connection without answering"
            );
            return Ok(0);
        }
        let mut out = stdout.lock();
        out.write_all(line.as_bytes())?;
        out.flush()?;
        let doc: serde_json::Value =
            serde_json::from_str(&line).context("the service sent a line that is not JSON")?;
        if doc["ok"] != serde_json::Value::Bool(true) {
            return Ok(1);
        }
        if !subscribing {
            return Ok(0);
        }
        if doc.get("frame").is_some() {
            results += 1;
            if args.count.is_some_and(|n| results >= n) {
                return Ok(0);
            }
        }
        if doc.get("event").is_some_and(|e| e == "shutdown") {
            return Ok(0);
        }
    }
}
