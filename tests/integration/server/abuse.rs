//! Abuse of the endpoint, over real TCP on 127.0.0.1: clients that send
//! nothing, a byte a second, 100 MB without a newline, a thousand connections
//! at once, requests without the token, an HTTP request sent to the
//! JSON-lines port (what any web page in the bench's browser can make it
//! send), and bad image files in the replay — each is handled, and a
//! well-behaved client is served all along.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::config::ServerConfig;
use fibregrasp::contract::AnalysisResult;
use image::GrayImage;
use serde_json::json;

use crate::helpers::{code, scenes, wait_until, Client, Service, Setup};

/// A client that asks `status` every 50 ms on its own thread and records
/// its slowest answer, to show that the others never hold it up.
struct Bystander {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<(u64, Duration)>,
}

impl Bystander {
    fn start(addr: SocketAddr) -> Bystander {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut c = Client::connect(addr);
            let (mut n, mut worst) = (0u64, Duration::ZERO);
            while !flag.load(Ordering::Relaxed) {
                let t = Instant::now();
                let r = c.ask(json!({"cmd": "status"}));
                assert_eq!(r["ok"], true, "{r}");
                worst = worst.max(t.elapsed());
                n += 1;
                std::thread::sleep(Duration::from_millis(50));
            }
            (n, worst)
        });
        Bystander { stop, thread }
    }

    /// Stops it and returns (answers, slowest answer).
    fn finish(self) -> (u64, Duration) {
        self.stop.store(true, Ordering::Relaxed);
        self.thread
            .join()
            .expect("the bystander was always answered")
    }
}

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

#[test]
fn silent_and_trickling_clients_are_closed_while_others_are_served() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = ServerConfig {
        idle_timeout_s: 2,
        ..Default::default()
    };
    let svc = Service::replay(
        scenes(dir.path(), 2, (320, 256)),
        20.0,
        false,
        Setup::server(cfg),
    );
    let bystander = Bystander::start(svc.addr);
    let mut silent = Client::connect(svc.addr);
    // One byte a second of a request that never ends: the line must be
    // complete within the idle timeout, so this client is closed too.
    let trickle = TcpStream::connect(svc.addr).unwrap();
    let start = Instant::now();
    let mut w = trickle.try_clone().unwrap();
    let writer = std::thread::spawn(move || {
        let mut sent = 0;
        for b in br#"{"cmd":"status","padding":"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"#.iter() {
            if w.write_all(&[*b]).is_err() {
                break;
            }
            sent += 1;
            std::thread::sleep(Duration::from_secs(1));
        }
        sent
    });
    assert_eq!(code(&silent.read()), "idle_timeout");
    assert!(silent.closed());
    let mut t = Client::from_stream(trickle);
    assert_eq!(code(&t.read()), "idle_timeout");
    assert!(t.closed());
    let took = start.elapsed();
    assert!(
        // 2 s of idle timeout; the rest is slack for a loaded machine.
        took < Duration::from_secs(10),
        "trickling client held {took:?}"
    );
    let sent = writer.join().unwrap();
    assert!(
        sent < 8,
        "the server kept reading the trickle ({sent} bytes)"
    );
    let (answers, worst) = bystander.finish();
    assert!(answers >= 10, "{answers}");
    // Not held up for the length of the others' abuse (a loaded machine
    // can delay any answer by a second or two).
    assert!(worst < Duration::from_secs(8), "slowest status {worst:?}");
    // Every place is given back (the server notices the bystander's close
    // a moment after it happened).
    wait_until(
        Duration::from_secs(20),
        "every place given back",
        || match svc.clients.connected.load(Ordering::Relaxed) {
            0 => Ok(()),
            n => Err(format!("{n} clients still counted")),
        },
    );
}

#[test]
fn a_hundred_megabytes_without_a_newline_is_discarded_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let svc = Service::replay(
        scenes(dir.path(), 2, (320, 256)),
        20.0,
        false,
        Setup::server(ServerConfig::default()),
    );
    let bystander = Bystander::start(svc.addr);
    let mut flood = Client::connect(svc.addr);
    let before = rss_kib();
    let chunk = vec![b'x'; 1 << 20];
    let mut w = flood.writer.try_clone().unwrap();
    let writer = std::thread::spawn(move || {
        for _ in 0..100 {
            w.write_all(&chunk).unwrap();
        }
        // The end of the monster line, then a real request.
        w.write_all(b"\n{\"cmd\":\"status\"}\n").unwrap();
    });
    // Told once that the line is too long ...
    assert_eq!(code(&flood.read()), "line_too_long");
    writer.join().unwrap();
    // ... and the connection goes on after the newline.
    let r = flood.read();
    assert_eq!(r["ok"], true, "{r}");
    let grown = rss_kib().saturating_sub(before);
    assert!(
        grown < 32 * 1024,
        "memory grew by {grown} KiB for a 100 MB line"
    );
    let (answers, worst) = bystander.finish();
    assert!(answers >= 1);
    // Not held up for the length of the others' abuse (a loaded machine
    // can delay any answer by a second or two).
    assert!(worst < Duration::from_secs(8), "slowest status {worst:?}");
}

#[test]
fn a_thousand_connections_at_once_are_served_or_evicted_and_none_refused() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let cfg = ServerConfig {
        max_clients: 256,
        ..Default::default()
    };
    let svc = Service::replay(
        scenes(dir.path(), 2, (320, 256)),
        20.0,
        false,
        Setup::server(cfg),
    );
    let mut first = Client::connect(svc.addr);
    assert_eq!(first.ask(json!({"cmd": "status"}))["ok"], true);
    // A thousand connect at once, from 20 threads.
    let addr = svc.addr;
    let threads: Vec<_> = (0..20)
        .map(|_| {
            std::thread::spawn(move || {
                (0..50)
                    .map(|_| {
                        let s = TcpStream::connect(addr).unwrap();
                        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
                        s
                    })
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    let conns: Vec<TcpStream> = threads
        .into_iter()
        .flat_map(|t| t.join().unwrap())
        .collect();
    assert_eq!(conns.len(), 1000);
    // Wait until the server has accepted every one of them: a full server
    // makes room for each newcomer by evicting the longest idle connection,
    // so the 256 newest hold the places and the other 745 (the first client
    // among them, or one of the thousand if the first asked later) are told
    // `evicted`; none is refused.
    wait_until(Duration::from_secs(30), "every connection accepted", || {
        svc.clients.evicted.load(Ordering::Relaxed) >= 745
    });
    std::thread::sleep(Duration::from_millis(500));
    // ... then an evicted client has its error waiting (read before writing:
    // writing to a closed socket could reset it and lose the error), and a
    // served one has nothing until it asks.
    let (mut served, mut evicted) = (0, 0);
    for s in std::iter::once(first.writer.try_clone().unwrap()).chain(conns) {
        s.set_nonblocking(true).unwrap();
        let mut probe = [0u8; 1];
        let waiting = matches!(s.peek(&mut probe), Ok(n) if n > 0);
        s.set_nonblocking(false).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        let mut c = Client::from_stream(s);
        if waiting {
            assert_eq!(code(&c.read()), "evicted");
            evicted += 1;
        } else {
            assert_eq!(c.ask(json!({"cmd": "status"}))["ok"], true);
            served += 1;
        }
    }
    assert_eq!(served + evicted, 1001);
    assert_eq!(served, 256, "the limit is 256");
    assert_eq!(svc.clients.evicted.load(Ordering::Relaxed), 745);
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
    drop(first);
    // Every place is free again once they have gone.
    wait_until(Duration::from_secs(10), "every place free again", || {
        svc.clients.connected.load(Ordering::Relaxed) == 0
    });
    assert_eq!(
        Client::connect(svc.addr).ask(json!({"cmd": "status"}))["ok"],
        true
    );
}

#[test]
fn with_a_token_every_request_needs_it() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = ServerConfig {
        token: Some("bench-secret".into()),
        allow_set_params: true,
        ..Default::default()
    };
    let svc = Service::replay(
        scenes(dir.path(), 2, (320, 256)),
        20.0,
        false,
        Setup::server(cfg),
    );
    let mut c = Client::connect(svc.addr);
    for cmd in ["latest", "status", "params", "subscribe"] {
        assert_eq!(code(&c.ask(json!({"cmd": cmd}))), "unauthorized", "{cmd}");
        assert_eq!(
            code(&c.ask(json!({"cmd": cmd, "token": "bench-secreT"}))),
            "unauthorized",
            "{cmd}"
        );
    }
    let change = json!({"cmd": "set_params", "params": {"threshold": 70}});
    assert_eq!(code(&c.ask(change.clone())), "unauthorized");
    assert_eq!(
        svc.hub.params().threshold,
        AnalysisParams::default().threshold
    );
    // With the token: answered, and set_params applies.
    let r = c.ask(json!({"cmd": "status", "token": "bench-secret"}));
    assert_eq!(r["ok"], true, "{r}");
    let mut with = change;
    with["token"] = "bench-secret".into();
    let r = c.ask(with);
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(
        svc.hub.params().threshold,
        fibregrasp::analysis::params::Threshold::Fixed(70)
    );
}

/// An analysis that panics on frames whose top-left pixel is 255.
fn panics_on_marked_frames(img: &GrayImage, p: &AnalysisParams) -> AnalysisResult {
    if img.get_pixel(0, 0)[0] == 255 {
        panic!("injected fault");
    }
    fibregrasp::analysis::analyze(img, p)
}

#[test]
fn bad_files_and_a_panicking_frame_are_counted_and_the_service_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = scenes(d, 3, (320, 256));
    let mut files = vec![good[0].clone()];
    // Truncated and corrupt PNGs, a zero-sized PGM, a header announcing
    // 100000x100000 pixels, and a text file.
    let png = std::fs::read(&good[1]).unwrap();
    let mut bad = Vec::new();
    for (name, bytes) in [
        ("truncated.png", png[..png.len() / 2].to_vec()),
        ("corrupt.png", {
            let mut b = png.clone();
            for v in &mut b[60..200] {
                *v ^= 0x5A;
            }
            b
        }),
        ("empty.pgm", b"P5\n0 4\n255\n".to_vec()),
        ("huge.pgm", b"P5\n100000 100000\n255\n\0\0\0".to_vec()),
        ("notes.png", b"not a picture".to_vec()),
    ] {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        bad.push(p);
    }
    files.extend(bad.iter().cloned());
    // 16-bit and colour files are converted, not refused.
    let wide = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(64, 48, |x, _| {
        image::Luma([x as u16 * 1000])
    });
    let wide_path = d.join("wide16.png");
    wide.save(&wide_path).unwrap();
    let colour = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([x as u8, y as u8, 90]));
    let colour_path = d.join("colour.png");
    colour.save(&colour_path).unwrap();
    // A frame the (test) analysis panics on.
    let mut marked = GrayImage::from_pixel(64, 48, image::Luma([20]));
    marked.put_pixel(0, 0, image::Luma([255]));
    let marked_path = d.join("marked.png");
    marked.save(&marked_path).unwrap();
    files.extend([wide_path, colour_path, marked_path, good[2].clone()]);
    let n = files.len() as u64;

    let svc = Service::replay(
        files,
        50.0,
        true,
        Setup {
            analyze: Some(panics_on_marked_frames),
            ..Setup::server(ServerConfig::default())
        },
    );
    let mut c = Client::connect(svc.addr);
    let status = wait_until(Duration::from_secs(30), "the replay to end", || {
        let s = c.ask(json!({"cmd": "status"}));
        match s["source"]["state"] == "stopped" && s["frames"]["in_flight"] == 0 {
            true => Ok(s),
            false => Err(s),
        }
    });
    let f = &status["frames"];
    let k = |name: &str| f[name].as_u64().unwrap();
    assert_eq!(k("received"), n, "{f}");
    assert_eq!(k("skipped"), bad.len() as u64, "{f}");
    assert_eq!(k("failed"), 1, "the panicking frame: {f}");
    assert_eq!(
        k("received"),
        k("analysed") + k("failed") + k("dropped") + k("skipped") + k("in_flight")
    );
    // The last frame, after the panic, was analysed and is the latest.
    let latest = c.ask(json!({"cmd": "latest"}));
    assert_eq!(latest["frame"]["seq"], n - 1, "{latest}");
}

/// A service allowing `set_params`, so that a request that ran would show.
fn service_allowing_set_params(dir: &std::path::Path) -> Service {
    let files = scenes(dir, 2, (320, 256));
    let mut setup = Setup::default();
    setup.config.server.allow_set_params = true;
    let svc = Service::replay(files, 20.0, false, setup);
    svc.wait_for_results(1);
    svc
}

fn threshold(svc: &Service) -> u64 {
    let params = svc.client().ask(json!({"cmd": "params"}));
    params["params"]["threshold"]
        .as_u64()
        .unwrap_or_else(|| panic!("{params}"))
}

#[test]
fn an_http_request_to_the_json_port_is_closed_before_its_body_runs() {
    let dir = tempfile::tempdir().unwrap();
    let svc = service_allowing_set_params(dir.path());
    let before = threshold(&svc);
    let body = format!(
        "{}\n",
        json!({"cmd": "set_params", "params": {"threshold": before + 7}})
    );
    // What `curl -X POST --data-binary @body http://127.0.0.1:PORT/` and a
    // browser's no-cors `fetch` send.
    for request in [
        format!(
            "POST / HTTP/1.1\r\nHost: {}\r\nUser-Agent: curl/8.5.0\r\nAccept: */*\r\n\
             Content-Length: {}\r\nContent-Type: application/x-www-form-urlencoded\r\n\r\n{body}",
            svc.addr,
            body.len()
        ),
        format!(
            "POST /x HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: http://evil.example\r\n\
             sec-fetch-mode: no-cors\r\nContent-Type: text/plain;charset=UTF-8\r\n\
             Content-Length: {}\r\n\r\n{body}",
            body.len()
        ),
    ] {
        let mut s = TcpStream::connect(svc.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        std::io::Write::write_all(&mut s, request.as_bytes()).unwrap();
        // The server closes: at most its one error line, then the end (or a
        // reset, when the unread body was still in its buffer).
        let mut answer = Vec::new();
        let _ = s.read_to_end(&mut answer);
        let answer = String::from_utf8_lossy(&answer);
        let lines: Vec<_> = answer.lines().collect();
        assert!(lines.len() <= 1, "{answer}");
        if let Some(line) = lines.first() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            assert_eq!(code(&v), "bad_request", "{v}");
            assert!(v["error"]["message"].as_str().unwrap().contains("HTTP"));
        }
        assert_eq!(threshold(&svc), before, "the body ran: {answer}");
    }
    // The same body as a request of its own does run: the check above can fail.
    let mut c = svc.client();
    c.send_raw(body.as_bytes());
    assert_eq!(c.read()["ok"], true);
    assert_eq!(threshold(&svc), before + 7);
}
