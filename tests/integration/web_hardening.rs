//! The web page under abuse, over real TCP on 127.0.0.1: a thousand idle
//! connections against a process limited to 1,024 descriptors, requests
//! without the token or for another `Host`, and event streams that never
//! read — the page keeps its limits, and the service keeps serving.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::os::unix::process::CommandExt as _;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use fibregrasp::config::{RawConfig, SourceKind, WebConfig};
use fibregrasp::imageio::ImageLimits;
use fibregrasp::service::{LocalService, Service};
use fibregrasp::source::replay::ReplaySource;
use serde_json::{json, Value};

use crate::helpers::Client;
use crate::live::Scenes;

/// An HTTP answer: status, headers (lower-case names), body.
struct Answer {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Answer {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// Reads one answer's head and (by `content-length`) body; an event
/// stream's body is left unread.
fn read_answer(s: &mut TcpStream) -> std::io::Result<Answer> {
    let mut raw = Vec::new();
    let mut byte = [0u8; 1];
    while !raw.ends_with(b"\r\n\r\n") {
        if s.read(&mut byte)? == 0 {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        raw.push(byte[0]);
    }
    let head = String::from_utf8_lossy(&raw).into_owned();
    let mut lines = head.lines();
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let len = headers
        .iter()
        .find(|(n, _)| n == "content-length")
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0);
    let mut body = vec![0; len];
    s.read_exact(&mut body)?;
    Ok(Answer {
        status,
        headers,
        body,
    })
}

/// `GET path` with `Host: host` and `extra` header lines.
fn get_as(addr: SocketAddr, host: &str, path: &str, extra: &[&str]) -> Answer {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut req = format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n");
    for h in extra {
        req.push_str(h);
        req.push_str("\r\n");
    }
    req.push_str("\r\n");
    s.write_all(req.as_bytes()).unwrap();
    read_answer(&mut s).unwrap()
}

/// `GET path` under the page's own address.
fn get(addr: SocketAddr, path: &str, extra: &[&str]) -> Answer {
    get_as(addr, &addr.to_string(), path, extra)
}

/// The service in this process on a looping replay of `scenes` at `fps`,
/// with `token` and the page's `web` settings.
fn page_service(scenes: &Scenes, fps: f64, token: Option<&str>, web: WebConfig) -> LocalService {
    let source =
        ReplaySource::from_files(scenes.files.clone(), fps, false, ImageLimits::default()).unwrap();
    let mut cfg = RawConfig {
        analysis: scenes.params.clone(),
        web: WebConfig {
            enabled: true,
            ..web
        },
        ..RawConfig::default()
    };
    cfg.server.token = token.map(str::to_owned);
    Service::builder(&cfg.validate().unwrap())
        .source(SourceKind::Replay, Box::new(source))
        .without_tracking()
        .build()
        .unwrap()
        .start_local()
        .unwrap()
}

fn wait_for_frames(svc: &LocalService, n: u64) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while svc.hub.counts().analysed < n {
        assert!(
            Instant::now() < deadline,
            "no frames: {:?}",
            svc.hub.counts()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

const ROUTES: [&str; 8] = [
    "/",
    "/app.js",
    "/style.css",
    "/latest.json",
    "/status.json",
    "/snapshot.png?scale=0.25",
    "/events",
    "/metrics",
];

#[test]
fn with_a_token_every_route_needs_it_as_bearer_or_cookie_and_other_hosts_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 2, 160, 128);
    let svc = page_service(&scenes, 20.0, Some("s3cret token"), WebConfig::default());
    let web = svc.web_addr.unwrap();
    wait_for_frames(&svc, 1);

    for route in ROUTES {
        let a = get(web, route, &[]);
        assert_eq!(a.status, 401, "{route} without the token: {}", a.text());
        assert_eq!(a.header("www-authenticate"), Some("Bearer"), "{route}");
        assert!(a.text().contains("Authorization: Bearer"), "{}", a.text());
        let a = get(web, route, &["Authorization: Bearer wrong"]);
        assert_eq!(a.status, 401, "{route} with another token");
        let a = get(web, route, &["Authorization: Bearer s3cret token"]);
        assert_eq!(a.status, 200, "{route} with the token: {}", a.text());
    }

    // The page's way: the token once in the address, then the cookie.
    let a = get(web, "/?token=wrong", &[]);
    assert_eq!(a.status, 401);
    let a = get(web, "/?token=s3cret%20token", &[]);
    assert_eq!(a.status, 303, "{}", a.text());
    assert_eq!(a.header("location"), Some("/"));
    let set = a.header("set-cookie").expect("a cookie").to_string();
    assert!(
        set.contains("HttpOnly") && set.contains("SameSite=Strict"),
        "{set}"
    );
    assert!(
        !set.contains("s3cret"),
        "the token is not in the cookie as text: {set}"
    );
    let cookie = format!("Cookie: {}", set.split(';').next().unwrap());
    for route in ROUTES {
        let a = get(web, route, &[&cookie]);
        assert_eq!(a.status, 200, "{route} with the cookie: {}", a.text());
    }
    let a = get(
        web,
        "/status.json",
        &["Cookie: fibregrasp_token_1=czNjcmV0IHRva2Vu"],
    );
    assert_eq!(a.status, 401, "another port's cookie");

    // Another name for this address (DNS rebinding) is refused, token or not.
    let evil = format!("evil.example:{}", web.port());
    for route in ROUTES {
        let a = get_as(web, &evil, route, &["Authorization: Bearer s3cret token"]);
        assert_eq!(a.status, 421, "{route} for {evil}");
        let body: Value = serde_json::from_slice(&a.body).unwrap();
        assert_eq!(body["error"]["code"], "unknown_host", "{body}");
        assert!(a.text().contains("allowed_hosts"), "{}", a.text());
    }
    let a = get_as(
        web,
        &format!("localhost:{}", web.port()),
        "/status.json",
        &["Authorization: Bearer s3cret token"],
    );
    assert_eq!(a.status, 200, "localhost names the loopback page");
}

#[test]
fn without_a_token_the_routes_answer_and_only_listed_hosts_besides_their_own() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 2, 160, 128);
    let web_cfg = WebConfig {
        allowed_hosts: vec!["bench-pc.lab".into()],
        ..WebConfig::default()
    };
    let svc = page_service(&scenes, 20.0, None, web_cfg);
    let web = svc.web_addr.unwrap();
    wait_for_frames(&svc, 1);
    for route in ROUTES {
        assert_eq!(get(web, route, &[]).status, 200, "{route}");
    }
    let port = web.port();
    for (host, status) in [
        (format!("bench-pc.lab:{port}"), 200),
        (format!("BENCH-PC.lab:{port}"), 200),
        (format!("[::1]:{port}"), 200),
        (format!("evil.example:{port}"), 421),
        (format!("bench-pc.lab:{}", port.wrapping_add(1)), 421),
        ("x".to_string(), 421),
    ] {
        assert_eq!(
            get_as(web, &host, "/status.json", &[]).status,
            status,
            "{host}"
        );
    }
}

/// A TCP socket to `addr` with a small receive buffer, set before it
/// connects (so the window it offers is small too).
fn small_window_connect(addr: SocketAddr) -> TcpStream {
    let s = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
    s.set_recv_buffer_size(4096).unwrap();
    s.connect(&addr.into()).unwrap();
    s.into()
}

#[test]
fn event_streams_that_never_read_give_their_places_to_a_new_viewer() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 4, 320, 256);
    let web_cfg = WebConfig {
        max_viewers: 16,
        ..WebConfig::default()
    };
    let svc = page_service(&scenes, 30.0, None, web_cfg);
    let web = svc.web_addr.unwrap();
    wait_for_frames(&svc, 1);

    // 20 streams that never read: 16 take every place, 4 more are refused.
    let mut hogs = Vec::new();
    for _ in 0..20 {
        let mut s = small_window_connect(web);
        write!(s, "GET /events HTTP/1.1\r\nHost: {web}\r\n\r\n").unwrap();
        hogs.push(s);
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let status: Value = serde_json::from_slice(&get(web, "/status.json", &[]).body).unwrap();
        if status["web"]["viewers"] == 16 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the streams took no places: {status}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let started = Instant::now();
    let deadline = started + Duration::from_secs(25);
    let mut refused = 0;
    let mut stream = loop {
        let mut s = TcpStream::connect(web).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        write!(s, "GET /events HTTP/1.1\r\nHost: {web}\r\n\r\n").unwrap();
        let a = read_answer(&mut s).unwrap();
        if a.status == 200 {
            break s;
        }
        assert_eq!(a.status, 503, "{}", a.text());
        assert!(a.text().contains("max_viewers"), "{}", a.text());
        refused += 1;
        assert!(
            Instant::now() < deadline,
            "no place for a new viewer after {:?} ({refused} refusals)",
            started.elapsed()
        );
        std::thread::sleep(Duration::from_millis(250));
    };
    let waited = started.elapsed();
    // The new viewer gets its events.
    let mut seen = Vec::new();
    let mut buf = [0u8; 4096];
    while !String::from_utf8_lossy(&seen).contains("event: frame") {
        let n = stream.read(&mut buf).unwrap();
        assert!(n > 0, "the new viewer's stream ended");
        seen.extend_from_slice(&buf[..n]);
    }
    let status: Value = serde_json::from_slice(&get(web, "/status.json", &[]).body).unwrap();
    let viewers = status["web"]["viewers"].as_u64().unwrap();
    assert!(viewers <= 16, "{status}");
    eprintln!("a new viewer got its place after {waited:?} ({refused} refusals first)");
    drop(hogs);
}

// ----- a thousand idle connections against 1,024 descriptors -----

/// `fibregrasp serve --config config` with at most `nofile` descriptors:
/// the child, its TCP address and its page's.
fn serve_limited(config: &Path, nofile: u64, log: &Path) -> (Child, SocketAddr, SocketAddr) {
    let mut cmd = crate::fibregrasp();
    cmd.args(["serve", "--listen", "127.0.0.1:0", "--config"])
        .arg(config)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(log).unwrap());
    // SAFETY: only setrlimit, which is async-signal-safe, between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: nofile,
                rlim_max: nofile,
            };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = |prefix: &str| -> SocketAddr {
        let mut l = String::new();
        std::io::BufRead::read_line(&mut out, &mut l).unwrap();
        l.trim()
            .strip_prefix(prefix)
            .unwrap_or_else(|| panic!("serve printed {l:?}"))
            .trim_end_matches('/')
            .parse()
            .unwrap()
    };
    let tcp = line("listening on ");
    let page = line("live view on http://");
    (child, tcp, page)
}

fn analysed(status: &Value) -> u64 {
    status["frames"]["analysed"].as_u64().unwrap()
}

#[test]
fn a_thousand_idle_page_connections_neither_exhaust_descriptors_nor_stop_the_service() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    crate::helpers::scenes(&frames, 3, (160, 128));
    let config = dir.path().join("serve.toml");
    std::fs::write(
        &config,
        format!(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\n\
             [web]\nenabled = true\nlisten = \"127.0.0.1:0\"\nmax_connections = 128\n\
             header_timeout_ms = 3000\n",
            frames.to_str().unwrap()
        ),
    )
    .unwrap();
    let log = dir.path().join("serve.log");
    let (mut child, tcp, web) = serve_limited(&config, 1024, &log);
    let mut client = Client::connect(tcp);
    let deadline = Instant::now() + Duration::from_secs(30);
    while analysed(&client.ask(json!({"cmd": "status"}))) == 0 {
        assert!(Instant::now() < deadline, "no frame analysed");
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(client);

    // 1,100 connections that send nothing.
    let mut idle = Vec::new();
    for _ in 0..1100 {
        if let Ok(s) = TcpStream::connect_timeout(&web, Duration::from_secs(5)) {
            idle.push(s);
        }
    }
    assert!(idle.len() > 1024, "only {} connections opened", idle.len());
    let held = crate::helpers::open_descriptors(child.id());
    assert!(held < 1024 - 100, "the service holds {held} descriptors");

    // The TCP server answers all along.
    let t = Instant::now();
    let status = Client::connect(tcp).ask(json!({"cmd": "status"}));
    assert_eq!(status["ok"], true, "{status}");
    let tcp_answer = t.elapsed();

    // The connections over the cap were told so (those opened once the
    // first had timed out may have been served instead): their 503 is
    // waiting in their sockets.
    let mut refused = 0;
    for s in &idle {
        s.set_nonblocking(true).unwrap();
        let mut head = [0u8; 512];
        if let Ok(n) = s.peek(&mut head) {
            let text = String::from_utf8_lossy(&head[..n]);
            if text.starts_with("HTTP/1.1 503") {
                // 128, or fewer where the descriptor budget lowered it.
                assert!(
                    text.contains("connections ([web] max_connections)"),
                    "{text}"
                );
                refused += 1;
            }
        }
        s.set_nonblocking(false).unwrap();
    }
    assert!(refused > 0, "no connection over the cap was told so");

    // The page answers a new request as soon as the idle ones time out.
    let t = Instant::now();
    let mut first_answer = None;
    let page = loop {
        let mut s = TcpStream::connect(web).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        // Over the cap the 503 may come (and the connection close) before
        // the request is written.
        let _ = write!(
            s,
            "GET /status.json HTTP/1.1\r\nHost: {web}\r\nConnection: close\r\n\r\n"
        );
        let a = read_answer(&mut s).map(|a| a.status).unwrap_or(0);
        first_answer.get_or_insert(a);
        if a == 200 {
            break t.elapsed();
        }
        assert!(
            t.elapsed() < Duration::from_secs(15),
            "the page never answered"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    // The first idle connections were closed by the header timeout.
    let mut first = idle.remove(0);
    first
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut rest = Vec::new();
    assert!(
        first.read_to_end(&mut rest).is_ok(),
        "closed, not still open"
    );

    drop(idle);
    let mut client = Client::connect(tcp);
    let before = analysed(&client.ask(json!({"cmd": "status"})));
    let deadline = Instant::now() + Duration::from_secs(20);
    while analysed(&client.ask(json!({"cmd": "status"}))) < before + 5 {
        assert!(Instant::now() < deadline, "the service stopped analysing");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(child.try_wait().unwrap().is_none(), "the service exited");
    assert_eq!(get(web, "/status.json", &[]).status, 200);
    eprintln!(
        "descriptors held under 1,100 idle connections: {held}; {refused} told 503; status \
         answered in {tcp_answer:?}; the page answered {page:?} later (first try: {})",
        first_answer.unwrap_or(0)
    );
    let _ = child.kill();
    let _ = child.wait();
}

#[test]
fn the_page_keeps_accepting_after_running_out_of_descriptors() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    crate::helpers::scenes(&frames, 3, (160, 128));
    let config = dir.path().join("serve.toml");
    // A cap above what will be left of the descriptors, so that accepting
    // fails (EMFILE).
    std::fs::write(
        &config,
        format!(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\n\
             [web]\nenabled = true\nlisten = \"127.0.0.1:0\"\nmax_connections = 1000\n\
             header_timeout_ms = 60000\n",
            frames.to_str().unwrap()
        ),
    )
    .unwrap();
    let log = dir.path().join("serve.log");
    let (mut child, tcp, web) = serve_limited(&config, 4096, &log);
    let mut client = Client::connect(tcp);
    let deadline = Instant::now() + Duration::from_secs(30);
    while analysed(&client.ask(json!({"cmd": "status"}))) == 0 {
        assert!(Instant::now() < deadline, "no frame analysed");
        std::thread::sleep(Duration::from_millis(20));
    }
    // The limits were sized to 4,096 descriptors at start-up; now all but
    // 40 are gone, as if taken by something else.
    crate::helpers::leave_spare_descriptors(child.id(), 40);
    let idle: Vec<TcpStream> = (0..300)
        .filter_map(|_| TcpStream::connect_timeout(&web, Duration::from_secs(5)).ok())
        .collect();
    let deadline = Instant::now() + Duration::from_secs(20);
    while !std::fs::read_to_string(&log)
        .unwrap_or_default()
        .contains("the page could not accept a connection")
    {
        assert!(
            Instant::now() < deadline,
            "accepting never failed ({} descriptors held)",
            crate::helpers::open_descriptors(child.id())
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(idle);
    // Accepting goes on: a new request is answered, the service runs on.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let answered = TcpStream::connect(web).ok().and_then(|mut s| {
            s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
            write!(
                s,
                "GET /status.json HTTP/1.1\r\nHost: {web}\r\nConnection: close\r\n\r\n"
            )
            .ok()?;
            read_answer(&mut s).ok()
        });
        if answered.is_some_and(|a| a.status == 200) {
            break;
        }
        assert!(Instant::now() < deadline, "the page no longer answers");
        std::thread::sleep(Duration::from_millis(100));
    }
    let before = analysed(&client.ask(json!({"cmd": "status"})));
    let deadline = Instant::now() + Duration::from_secs(20);
    while analysed(&client.ask(json!({"cmd": "status"}))) < before + 5 {
        assert!(Instant::now() < deadline, "the service stopped analysing");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(child.try_wait().unwrap().is_none(), "the service exited");
    let _ = child.kill();
    let _ = child.wait();
}
