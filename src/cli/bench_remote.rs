//! `fibregrasp bench-server --addr HOST:PORT`: a load harness for a service
//! that is already running (e.g. `fibregrasp serve` in production shape, for
//! a soak run), where the rest of `bench-server` starts its own.
//!
//! Holds N clients on one address for a bounded time: some ask `latest` in a
//! loop, the others `subscribe` and read every result. Prints requests and
//! results per second and the latency percentiles: for `latest` the request's
//! round trip, for `subscribe` the time from the result's publication (the
//! service's `frame.published_unix_ms`) to its arrival at the client. Both
//! sides share the machine's clock, so this only means something on loopback.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Result;
use fibregrasp::protocol::client::{Client, ClientError};
use fibregrasp::stats::quantile;

use super::{CliResult, Failure};
use serde_json::Value;

/// What one client measured.
#[derive(Default)]
struct Tally {
    /// Latencies, ms.
    latencies: Vec<f64>,
    /// Responses or results that were errors or not JSON.
    errors: u64,
    /// Results a subscriber was told it skipped (it fell behind).
    skipped: u64,
    /// Whether the connection broke before the end.
    broken: bool,
}

fn unix_ms_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

fn connect(addr: SocketAddr, token: Option<String>) -> Result<Client> {
    let c = Client::connect_timeout(addr, Duration::from_secs(5))?.with_token(token);
    c.set_read_timeout(Some(Duration::from_secs(5)))?;
    Ok(c)
}

fn latest_client(mut c: Client, stop: &AtomicBool) -> Tally {
    let mut t = Tally::default();
    let request = serde_json::json!({ "cmd": "latest" });
    while !stop.load(Ordering::Relaxed) {
        let start = Instant::now();
        let answer = c.ask(&request);
        match answer {
            // "no result yet" is an answer too; only malformed ones count.
            Ok(a) if a.doc.get("ok").is_some() => {}
            Ok(_) | Err(ClientError::NotJson(_)) => t.errors += 1,
            Err(_) => {
                t.broken = true;
                break;
            }
        }
        t.latencies.push(start.elapsed().as_secs_f64() * 1e3);
    }
    t
}

fn subscribe_client(c: Client, stop: &AtomicBool) -> Tally {
    let mut t = Tally::default();
    let Ok(mut results) = c.subscribe(&serde_json::json!({ "cmd": "subscribe" })) else {
        t.broken = true;
        return t;
    };
    while !stop.load(Ordering::Relaxed) {
        let v = match results.next() {
            Some(Ok(a)) => a.doc,
            Some(Err(ClientError::Io(e)))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue; // no frame within the read timeout
            }
            Some(Err(ClientError::NotJson(_))) => {
                t.errors += 1;
                continue;
            }
            _ => {
                t.broken = true;
                break;
            }
        };
        let now = unix_ms_now();
        if v["ok"] != true {
            t.errors += 1;
            continue;
        }
        t.skipped += v["skipped"].as_u64().unwrap_or(0);
        if let Some(published) = v["frame"]["published_unix_ms"].as_f64() {
            t.latencies.push((now - published).max(0.0));
        }
    }
    t
}

fn summarise(tallies: &[Tally], seconds: f64) -> Value {
    let mut all: Vec<f64> = tallies.iter().flat_map(|t| t.latencies.clone()).collect();
    all.sort_by(f64::total_cmp);
    serde_json::json!({
        "clients": tallies.len(),
        "messages": all.len(),
        "per_second": all.len() as f64 / seconds,
        "errors": tallies.iter().map(|t| t.errors).sum::<u64>(),
        "skipped": tallies.iter().map(|t| t.skipped).sum::<u64>(),
        "broken_connections": tallies.iter().filter(|t| t.broken).count(),
        "latency_ms": {
            "p50": quantile(&all, 0.50),
            "p90": quantile(&all, 0.90),
            "p99": quantile(&all, 0.99),
            "max": all.last().copied().unwrap_or(f64::NAN),
        },
    })
}

/// What to run against the service at `addr`.
pub struct Remote {
    /// The service's address.
    pub addr: SocketAddr,
    /// Clients asking `latest` in a loop.
    pub latest: usize,
    /// Clients subscribed to every result.
    pub subscribe: usize,
    /// How long (s).
    pub seconds: f64,
    /// The server's token, if it has one.
    pub token: Option<String>,
    /// Print one JSON object instead of text.
    pub json: bool,
}

/// Runs the load; fails (exit 1) if a connection broke, after the figures.
pub fn run(a: Remote) -> CliResult {
    if a.latest > 10_000 || a.subscribe > 10_000 || a.latest + a.subscribe == 0 {
        return Err(Failure::usage(
            "--latest and --subscribe must be within 0..=10000, and not both 0",
        ));
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        return Err(Failure::usage(format!(
            "--seconds must be within (0, 3600], got {}",
            a.seconds
        )));
    }
    // Fail early and clearly if nothing listens there.
    connect(a.addr, None)?;
    let stop = Arc::new(AtomicBool::new(false));
    let token = a.token.clone();
    let spawn = |subscribe: bool| {
        let stop = stop.clone();
        let addr = a.addr;
        let token = token.clone();
        std::thread::Builder::new()
            .name(
                if subscribe {
                    "bench-sub"
                } else {
                    "bench-latest"
                }
                .into(),
            )
            .stack_size(256 * 1024)
            .spawn(move || {
                let Ok(c) = connect(addr, token) else {
                    return Tally {
                        broken: true,
                        ..Tally::default()
                    };
                };
                if subscribe {
                    subscribe_client(c, &stop)
                } else {
                    latest_client(c, &stop)
                }
            })
    };
    let mut latest = Vec::new();
    let mut subs = Vec::new();
    for _ in 0..a.latest {
        latest.push(spawn(false)?);
    }
    for _ in 0..a.subscribe {
        subs.push(spawn(true)?);
    }
    let start = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(a.seconds));
    stop.store(true, Ordering::Relaxed);
    let elapsed = start.elapsed().as_secs_f64();
    let join = |v: Vec<std::thread::JoinHandle<Tally>>| -> Vec<Tally> {
        v.into_iter()
            .map(|h| h.join().unwrap_or_default())
            .collect()
    };
    let latest = summarise(&join(latest), elapsed);
    let subscribe = summarise(&join(subs), elapsed);
    let broken = latest["broken_connections"].as_u64().unwrap_or(0)
        + subscribe["broken_connections"].as_u64().unwrap_or(0);
    if a.json {
        let doc = serde_json::json!({
            "addr": a.addr.to_string(),
            "seconds": elapsed,
            "latest": latest,
            "subscribe": subscribe,
        });
        println!("{doc}");
    } else {
        println!("{} for {elapsed:.1} s", a.addr);
        for (name, s) in [("latest", &latest), ("subscribe", &subscribe)] {
            if s["clients"] == 0 {
                continue;
            }
            let l = &s["latency_ms"];
            println!(
                "{name:>9}: {} clients, {} messages ({:.1}/s), latency ms p50 {:.2} p90 {:.2} p99 {:.2} max {:.2}; {} errors, {} skipped, {} broken connections",
                s["clients"],
                s["messages"],
                s["per_second"].as_f64().unwrap_or(0.0),
                l["p50"].as_f64().unwrap_or(f64::NAN),
                l["p90"].as_f64().unwrap_or(f64::NAN),
                l["p99"].as_f64().unwrap_or(f64::NAN),
                l["max"].as_f64().unwrap_or(f64::NAN),
                s["errors"],
                s["skipped"],
                s["broken_connections"],
            );
        }
    }
    if broken > 0 {
        // The figures above count the broken connections.
        return Err(Failure::Reported);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_quantiles_and_none_without_messages() {
        let t = Tally {
            latencies: (1..=100).map(f64::from).collect(),
            ..Tally::default()
        };
        let l = &summarise(&[t], 1.0)["latency_ms"];
        assert_eq!(
            (l["p50"].as_f64(), l["p99"].as_f64()),
            (Some(50.5), Some(99.0))
        );
        assert_eq!(l["max"].as_f64(), Some(100.0));
        assert!(summarise(&[], 1.0)["latency_ms"]["p50"].is_null());
    }
}
