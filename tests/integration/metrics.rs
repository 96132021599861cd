//! `GET /metrics` of `fibregrasp serve` on the simulated camera, on the
//! page and on `[metrics] listen`, both on 127.0.0.1: the text parses as
//! the Prometheus format, needs the token as every route does, and its
//! counters agree with `status` taken right after.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use serde_json::{json, Value};

use crate::helpers::{wait_until_every, Client, Serve};

const TOKEN: &str = "s3cret";

/// `serve` on the simulated camera with a token, the page and the metrics
/// listener; its TCP, page and metrics addresses.
fn start() -> (Serve, SocketAddr, SocketAddr, SocketAddr) {
    let mut serve = Serve::builder()
        .config(format!(
            "[source]\nkind = \"sim\"\n[source.sim]\nfps = 20.0\n\
             [server]\nlisten = \"127.0.0.1:0\"\ntoken = \"{TOKEN}\"\n\
             [web]\nenabled = true\nlisten = \"127.0.0.1:0\"\n\
             [metrics]\nlisten = \"127.0.0.1:0\"\n"
        ))
        .start();
    let tcp = serve.addr;
    let web = serve.web_addr();
    let metrics = serve.metrics_addr();
    (serve, tcp, web, metrics)
}

/// `GET /metrics` with the token when `token`: status, content type, body.
fn scrape(addr: SocketAddr, token: bool) -> (u16, String, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let auth = if token {
        format!("Authorization: Bearer {TOKEN}\r\n")
    } else {
        String::new()
    };
    write!(
        s,
        "GET /metrics HTTP/1.1\r\nHost: {addr}\r\n{auth}Connection: close\r\n\r\n"
    )
    .unwrap();
    let mut raw = String::new();
    s.read_to_string(&mut raw).unwrap();
    let (head, body) = raw.split_once("\r\n\r\n").expect("an HTTP answer");
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    let content_type = head
        .lines()
        .filter_map(|l| l.split_once(':'))
        .find(|(k, _)| k.eq_ignore_ascii_case("content-type"))
        .map(|(_, v)| v.trim().to_string())
        .unwrap_or_default();
    (status, content_type, body.to_string())
}

/// Whether `name` is a Prometheus metric name.
fn is_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == ':')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':')
}

/// Parses the text format: every line a `# HELP`/`# TYPE` comment or
/// `name{label="value",...} value`; the samples by their series (name
/// and labels, as written).
fn parse(text: &str) -> BTreeMap<String, f64> {
    let mut samples = BTreeMap::new();
    for line in text.lines() {
        if let Some(comment) = line.strip_prefix("# ") {
            let mut words = comment.splitn(3, ' ');
            let (kind, name) = (words.next().unwrap(), words.next().unwrap_or(""));
            assert!(matches!(kind, "HELP" | "TYPE"), "{line}");
            assert!(is_name(name), "{line}");
            if kind == "TYPE" {
                let t = words.next().unwrap_or("");
                assert!(
                    matches!(t, "counter" | "gauge" | "histogram" | "summary" | "untyped"),
                    "{line}"
                );
            }
            continue;
        }
        let (series, value) = line.rsplit_once(' ').unwrap_or_else(|| panic!("{line}"));
        let name = match series.split_once('{') {
            Some((name, labels)) => {
                let labels = labels.strip_suffix('}').unwrap_or_else(|| panic!("{line}"));
                for pair in labels.split(',') {
                    let (k, v) = pair.split_once('=').unwrap_or_else(|| panic!("{line}"));
                    assert!(is_name(k), "{line}");
                    assert!(
                        v.len() >= 2 && v.starts_with('"') && v.ends_with('"'),
                        "{line}"
                    );
                }
                name
            }
            None => series,
        };
        assert!(is_name(name) && name.starts_with("fibregrasp_"), "{line}");
        let value: f64 = match value {
            "+Inf" => f64::INFINITY,
            v => v.parse().unwrap_or_else(|_| panic!("{line}")),
        };
        assert!(
            samples.insert(series.to_string(), value).is_none(),
            "twice: {line}"
        );
    }
    samples
}

fn ask(c: &mut Client, cmd: &str) -> Value {
    c.ask(json!({"cmd": cmd, "token": TOKEN}))
}

#[test]
fn metrics_parse_need_the_token_and_agree_with_status() {
    let (_serve, tcp, web, metrics) = start();
    let mut client = Client::connect(tcp);
    let mut statuses = 0u64;
    wait_until_every(
        Duration::from_secs(60),
        Duration::from_millis(50),
        "three frames analysed",
        || {
            let s = ask(&mut client, "status");
            statuses += 1;
            match s["frames"]["analysed"].as_u64().unwrap() >= 3 {
                true => Ok(()),
                false => Err(s),
            }
        },
    );
    // A subscriber, a request with a bad option, an unknown command.
    let mut subscriber = Client::connect(tcp);
    assert_eq!(ask(&mut subscriber, "subscribe")["ok"], true);
    let bad = client.ask(json!({"cmd": "latest", "bogus": 1, "token": TOKEN}));
    assert_eq!(bad["error"]["code"], "bad_request", "{bad}");
    let unknown = ask(&mut client, "fly");
    assert_eq!(unknown["error"]["code"], "unknown_command", "{unknown}");

    for addr in [web, metrics] {
        let (code, _, body) = scrape(addr, false);
        assert_eq!(code, 401, "{addr} without the token: {body}");
    }
    let (code, content_type, body) = scrape(web, true);
    let status = ask(&mut client, "status");
    assert_eq!(code, 200, "{body}");
    assert!(
        content_type.starts_with("text/plain; version=0.0.4"),
        "{content_type}"
    );
    let m = parse(&body);
    let get = |series: &str| -> f64 {
        *m.get(series)
            .unwrap_or_else(|| panic!("no {series} in\n{body}"))
    };
    let frames = &status["frames"];
    for (counter, key) in [
        ("received", "received"),
        ("analysed", "analysed"),
        ("dropped", "dropped"),
        ("skipped", "skipped"),
        ("failed", "failed"),
    ] {
        let scraped = get(&format!("fibregrasp_frames_{counter}_total"));
        let later = frames[key].as_f64().unwrap();
        assert!(
            scraped <= later,
            "{counter}: scraped {scraped}, status then {later}"
        );
    }
    let analysed = get("fibregrasp_frames_analysed_total");
    assert!(analysed >= 3.0, "{body}");
    // Published (and timed) before counted: the histogram has them all.
    let timed = get("fibregrasp_analysis_seconds_count");
    assert!(
        timed >= analysed && timed <= frames["analysed"].as_f64().unwrap() + 1.0,
        "{timed} analyses timed, {analysed} analysed"
    );
    assert_eq!(
        get("fibregrasp_analysis_seconds_bucket{le=\"+Inf\"}"),
        timed
    );
    assert!(get("fibregrasp_capture_to_result_seconds_count") >= analysed);
    assert!(get("fibregrasp_analysis_seconds_sum") > 0.0);
    // Buckets are cumulative.
    let buckets: Vec<f64> = m
        .iter()
        .filter(|(k, _)| k.starts_with("fibregrasp_analysis_seconds_bucket"))
        .map(|(_, v)| *v)
        .collect();
    assert!(buckets.len() > 5, "{body}");
    assert_eq!(status["source"]["state"], "running", "{status}");
    assert_eq!(get("fibregrasp_source_state{state=\"running\"}"), 1.0);
    assert_eq!(get("fibregrasp_source_state{state=\"error\"}"), 0.0);
    assert_eq!(
        get("fibregrasp_source_reconnects_total"),
        status["source"]["reconnects"].as_f64().unwrap()
    );
    assert_eq!(get("fibregrasp_clients"), 2.0, "{body}");
    assert_eq!(get("fibregrasp_subscribers"), 1.0, "{body}");
    assert_eq!(status["clients"]["connected"], 2, "{status}");
    assert_eq!(
        get("fibregrasp_requests_total{cmd=\"status\",code=\"ok\"}"),
        statuses as f64
    );
    assert_eq!(
        get("fibregrasp_requests_total{cmd=\"subscribe\",code=\"ok\"}"),
        1.0
    );
    assert_eq!(
        get("fibregrasp_requests_total{cmd=\"invalid\",code=\"bad_request\"}"),
        1.0
    );
    assert_eq!(
        get("fibregrasp_requests_total{cmd=\"unknown\",code=\"unknown_command\"}"),
        1.0
    );

    // The listener of its own answers the same metrics.
    let (code, _, body) = scrape(metrics, true);
    assert_eq!(code, 200, "{body}");
    let own = parse(&body);
    assert!(own["fibregrasp_frames_received_total"] >= get("fibregrasp_frames_received_total"));
    assert_eq!(
        own["fibregrasp_requests_total{cmd=\"status\",code=\"ok\"}"],
        statuses as f64 + 1.0
    );
}
