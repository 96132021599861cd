//! The web page under abuse, over real TCP on 127.0.0.1: a thousand idle
//! connections against a process limited to 1,024 descriptors, requests
//! without the token or for another `Host`, and event streams that never
//! read — the page keeps its limits, and the service keeps serving.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use fibregrasp::config::WebConfig;
use serde_json::{json, Value};

use crate::helpers::{wait_until, wait_until_every, Client, Scenes, Serve, Service};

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
fn page_service(scenes: &Scenes, fps: f64, token: Option<&str>, web: WebConfig) -> Service {
    let mut setup = scenes.setup(web);
    setup.config.server.token = token.map(str::to_owned);
    let svc = Service::replay(scenes.files.clone(), fps, false, setup);
    svc.wait_for_analysed(1, Duration::from_secs(30));
    svc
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
    let web = svc.web();

    for route in ROUTES {
        let a = get(web, route, &[]);
        assert_eq!(a.status, 401, "{route} without the token: {}", a.text());
        assert_eq!(a.header("www-authenticate"), Some("Bearer"), "{route}");
        assert!(a.text().contains("Authorization: Bearer"), "{}", a.text());
        let a = get(web, route, &["Authorization: Bearer wrong"]);
        assert_eq!(a.status, 401, "{route} with another token");
        // The scheme's name is case-insensitive, on every route.
        for scheme in ["Bearer", "bearer", "BEARER"] {
            let a = get(
                web,
                route,
                &[&format!("Authorization: {scheme} s3cret token")],
            );
            assert_eq!(a.status, 200, "{route} with `{scheme}`: {}", a.text());
        }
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
    let web = svc.web();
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
    let web = svc.web();

    // 20 streams that never read: 16 take every place, 4 more are refused.
    let mut hogs = Vec::new();
    for _ in 0..20 {
        let mut s = small_window_connect(web);
        write!(s, "GET /events HTTP/1.1\r\nHost: {web}\r\n\r\n").unwrap();
        hogs.push(s);
    }
    wait_until(
        Duration::from_secs(10),
        "the streams to take every place",
        || {
            let status: Value =
                serde_json::from_slice(&get(web, "/status.json", &[]).body).unwrap();
            match status["web"]["viewers"] == 16 {
                true => Ok(()),
                false => Err(format!("the streams took no places: {status}")),
            }
        },
    );
    let started = Instant::now();
    let mut refused = 0;
    let mut stream = wait_until_every(
        Duration::from_secs(25),
        Duration::from_millis(250),
        "a place for a new viewer",
        || {
            let mut s = TcpStream::connect(web).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            write!(s, "GET /events HTTP/1.1\r\nHost: {web}\r\n\r\n").unwrap();
            let a = read_answer(&mut s).unwrap();
            if a.status == 200 {
                return Ok(s);
            }
            assert_eq!(a.status, 503, "{}", a.text());
            assert!(a.text().contains("max_viewers"), "{}", a.text());
            refused += 1;
            Err(format!("{refused} refusals after {:?}", started.elapsed()))
        },
    );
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
    let config = format!(
        "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\n\
         [web]\nenabled = true\nlisten = \"127.0.0.1:0\"\nmax_connections = 128\n\
         header_timeout_ms = 3000\n",
        frames.to_str().unwrap()
    );
    let mut serve = Serve::builder().config(config).nofile(1024).start();
    let (tcp, web) = (serve.addr, serve.web_addr());
    let mut client = Client::connect(tcp);
    wait_until(Duration::from_secs(30), "a frame analysed", || {
        analysed(&client.ask(json!({"cmd": "status"}))) > 0
    });
    drop(client);

    // 1,100 connections that send nothing.
    let mut idle = Vec::new();
    for _ in 0..1100 {
        if let Ok(s) = TcpStream::connect_timeout(&web, Duration::from_secs(5)) {
            idle.push(s);
        }
    }
    assert!(idle.len() > 1024, "only {} connections opened", idle.len());
    let held = crate::helpers::open_descriptors(serve.child.id());
    assert!(held < 1024 - 100, "the service holds {held} descriptors");

    // The TCP server answers all along.
    let t = Instant::now();
    let status = Client::connect(tcp).ask(json!({"cmd": "status"}));
    assert_eq!(status["ok"], true, "{status}");
    let tcp_answer = t.elapsed();

    // Connections over the cap made room: the longest idle were closed
    // (they read the end), or, where every place was busy, the newcomer was
    // told 503 (its answer waiting in its socket).
    let (mut refused, mut closed) = (0, 0);
    for s in &idle {
        s.set_nonblocking(true).unwrap();
        let mut head = [0u8; 512];
        match s.peek(&mut head) {
            Ok(0) => closed += 1,
            Ok(n) => {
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
            Err(_) => {}
        }
        s.set_nonblocking(false).unwrap();
    }
    assert!(
        closed + refused > 0,
        "no connection over the cap was closed or told so"
    );

    // The page answers a new request as soon as the idle ones time out.
    let t = Instant::now();
    let mut first_answer = None;
    let page = wait_until_every(
        Duration::from_secs(15),
        Duration::from_millis(100),
        "the page to answer",
        || {
            let mut s = TcpStream::connect(web).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            // Over the cap the 503 may come (and the connection close)
            // before the request is written.
            let _ = write!(
                s,
                "GET /status.json HTTP/1.1\r\nHost: {web}\r\nConnection: close\r\n\r\n"
            );
            let a = read_answer(&mut s).map(|a| a.status).unwrap_or(0);
            first_answer.get_or_insert(a);
            match a {
                200 => Ok(t.elapsed()),
                other => Err(other),
            }
        },
    );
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
    wait_until_every(
        Duration::from_secs(20),
        Duration::from_millis(50),
        "five more frames analysed",
        || analysed(&client.ask(json!({"cmd": "status"}))) >= before + 5,
    );
    assert!(serve.running(), "the service exited");
    assert_eq!(get(web, "/status.json", &[]).status, 200);
    eprintln!(
        "descriptors held under 1,100 idle connections: {held}; {closed} closed to make \
         room, {refused} told 503; status answered in {tcp_answer:?}; the page answered {page:?} later (first try: {})",
        first_answer.unwrap_or(0)
    );
}

#[test]
fn the_page_keeps_accepting_after_running_out_of_descriptors() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    crate::helpers::scenes(&frames, 3, (160, 128));
    // A cap above what will be left of the descriptors, so that accepting
    // fails (EMFILE).
    let config = format!(
        "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\n\
         [web]\nenabled = true\nlisten = \"127.0.0.1:0\"\nmax_connections = 1000\n\
         header_timeout_ms = 60000\n",
        frames.to_str().unwrap()
    );
    let mut serve = Serve::builder().config(config).nofile(4096).start();
    let (tcp, web) = (serve.addr, serve.web_addr());
    let mut client = Client::connect(tcp);
    wait_until(Duration::from_secs(30), "a frame analysed", || {
        analysed(&client.ask(json!({"cmd": "status"}))) > 0
    });
    // The limits were sized to 4,096 descriptors at start-up; now all but
    // 40 are gone, as if taken by something else.
    crate::helpers::leave_spare_descriptors(serve.child.id(), 40);
    let idle: Vec<TcpStream> = (0..300)
        .filter_map(|_| TcpStream::connect_timeout(&web, Duration::from_secs(5)).ok())
        .collect();
    wait_until(Duration::from_secs(20), "accepting to fail", || match serve
        .log()
        .contains("the page could not accept a connection")
    {
        true => Ok(()),
        false => Err(format!(
            "{} descriptors held",
            crate::helpers::open_descriptors(serve.child.id())
        )),
    });
    drop(idle);
    // Accepting goes on: a new request is answered, the service runs on.
    wait_until_every(
        Duration::from_secs(20),
        Duration::from_millis(100),
        "the page to answer again",
        || {
            let answered = TcpStream::connect(web).ok().and_then(|mut s| {
                s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
                write!(
                    s,
                    "GET /status.json HTTP/1.1\r\nHost: {web}\r\nConnection: close\r\n\r\n"
                )
                .ok()?;
                read_answer(&mut s).ok()
            });
            answered.is_some_and(|a| a.status == 200)
        },
    );
    let before = analysed(&client.ask(json!({"cmd": "status"})));
    wait_until_every(
        Duration::from_secs(20),
        Duration::from_millis(50),
        "five more frames analysed",
        || analysed(&client.ask(json!({"cmd": "status"}))) >= before + 5,
    );
    assert!(serve.running(), "the service exited");
}
